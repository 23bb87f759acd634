//! The figures of `walkgen sim --controller nmpc` (chapter 4 of Herdt's thesis):
//! - `com_height`: Fig. 4.3, the CoM height over the steps (with the ground height of the
//!   support), and the leg length `||c - p||` against its nominal `l0`; the walk without SLIP
//!   (Fig. 4.3's own, 4.3.1) dashed black when it was run;
//! - `force_sum`: Fig. 4.4, the sum of the vertical contact forces with the SLIP term (solid
//!   red) and without it (dashed black), and the CoM height of both walks.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use walkgen_core::nmpc::WalkRow;

use super::chart::{
    DrawResult, TimeFigure, TimePanel, build_chart, draw_dashed, draw_legend, draw_mesh,
    draw_solid, quietest_corner,
};
use super::data::{Lines, Span, caption, finite_lines, lines_span, union_all};
use super::style::{COM_RED, FOOTPRINT_GREY, REFERENCE_BLUE};
use super::{PlotError, write_figure};

/// What the NMPC figures are drawn from.
#[derive(Debug, Clone, Copy)]
pub struct NmpcPlotInput<'a> {
    /// The walk, one row per plant period.
    pub rows: &'a [WalkRow],
    /// The same walk without the SLIP term, if run.
    pub without_slip: Option<&'a [WalkRow]>,
    /// The nominal leg length `l0`, m.
    pub leg_length_m: f64,
    /// Title put in front of the captions.
    pub title: &'a str,
}

/// One series of a panel.
struct Series {
    lines: Lines,
    style: ShapeStyle,
    dashed: bool,
    label: &'static str,
}

/// A panel of series over time.
struct Panel {
    y_desc: &'static str,
    series: Vec<Series>,
    y: Span,
}

impl Panel {
    fn new(y_desc: &'static str, series: Vec<Series>) -> Option<Panel> {
        let y = union_all(series.iter().map(|s| lines_span(&s.lines).1))?;
        Some(Panel {
            y_desc,
            series,
            y: y.padded(0.08, 0.005),
        })
    }

    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB> {
        let mut chart = build_chart(area, t, self.y)?;
        draw_mesh(&mut chart, x_desc, self.y_desc)?;
        for s in &self.series {
            if s.dashed {
                draw_dashed(&mut chart, &s.lines, s.style, s.label)?;
            } else {
                draw_solid(&mut chart, &s.lines, s.style, s.label)?;
            }
        }
        let corner = quietest_corner(self.series.iter().flat_map(|s| &s.lines), t, self.y);
        draw_legend(&mut chart, corner)
    }
}

/// A panel of Fig. 4.3.
struct HeightPanel(Panel);
/// A panel of Fig. 4.4.
struct ForcePanel(Panel);

impl TimePanel for HeightPanel {
    const FIGURE: &'static str = "com_height";

    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB> {
        self.0.draw(area, t, x_desc)
    }
}

impl TimePanel for ForcePanel {
    const FIGURE: &'static str = "force_sum";

    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB> {
        self.0.draw(area, t, x_desc)
    }
}

fn series(
    rows: &[WalkRow],
    value: impl Fn(&WalkRow) -> f64,
    style: ShapeStyle,
    dashed: bool,
    label: &'static str,
) -> Series {
    Series {
        lines: finite_lines(rows.iter().map(|r| (r.time_s, value(r)))),
        style,
        dashed,
        label,
    }
}

fn leg(r: &WalkRow) -> f64 {
    (r.state.fixed_rows::<3>(0) - r.foot.center).norm()
}

/// Writes `com_height` and `force_sum` (SVG and PNG) into `dir`; returns the paths.
pub fn write_nmpc_plots(dir: &Path, input: &NmpcPlotInput) -> Result<Vec<PathBuf>, PlotError> {
    super::style::register_font();
    let t = Span::of(input.rows.iter().map(|r| r.time_s))
        .ok_or(PlotError::NoData {
            figure: HeightPanel::FIGURE,
        })?
        .padded(0.0, 0.5);
    let red = COM_RED.stroke_width(2);
    let black = BLACK.stroke_width(2);
    let grey = FOOTPRINT_GREY.stroke_width(2);
    let blue = REFERENCE_BLUE.stroke_width(1);
    let l0 = input.leg_length_m;
    let no_data = |figure| PlotError::NoData { figure };

    let mut heights = vec![
        series(
            input.rows,
            |r| r.state[2],
            red,
            false,
            "CoM height (scenario)",
        ),
        series(
            input.rows,
            |r| r.foot.center.z,
            grey,
            false,
            "support ground",
        ),
    ];
    let mut lengths = vec![
        series(input.rows, leg, red, false, "||c - p|| (scenario)"),
        series(input.rows, |_| l0, blue, true, "l0"),
    ];
    if let Some(plain) = input.without_slip {
        heights.push(series(plain, |r| r.state[2], black, true, "without SLIP"));
        lengths.push(series(plain, leg, black, true, "without SLIP"));
    }
    let height = Panel::new("height [m]", heights);
    let legs = Panel::new("leg length [m]", lengths);
    let (Some(height), Some(legs)) = (height, legs) else {
        return Err(no_data(HeightPanel::FIGURE));
    };
    let com_height = TimeFigure {
        caption: caption(input.title, "CoM height (Fig. 4.3)"),
        t,
        panels: [HeightPanel(height), HeightPanel(legs)],
    };

    let mut forces = vec![series(
        input.rows,
        |r| r.force_sum,
        red,
        false,
        "with SLIP (scenario)",
    )];
    let mut heights = vec![series(
        input.rows,
        |r| r.state[2],
        red,
        false,
        "with SLIP (scenario)",
    )];
    if let Some(plain) = input.without_slip {
        forces.push(series(plain, |r| r.force_sum, black, true, "without SLIP"));
        heights.push(series(plain, |r| r.state[2], black, true, "without SLIP"));
    }
    let (Some(forces), Some(heights)) = (
        Panel::new("sum of vertical forces [N]", forces),
        Panel::new("CoM height [m]", heights),
    ) else {
        return Err(no_data(ForcePanel::FIGURE));
    };
    let force_sum = TimeFigure {
        caption: caption(input.title, "vertical contact forces (Fig. 4.4)"),
        t,
        panels: [ForcePanel(forces), ForcePanel(heights)],
    };

    std::fs::create_dir_all(dir).map_err(|source| PlotError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::with_capacity(4);
    written.extend(write_figure(dir, &com_height)?);
    written.extend(write_figure(dir, &force_sum)?);
    Ok(written)
}
