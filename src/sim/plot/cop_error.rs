//! `cop_error`: App. C's claim as a figure, the RMS of the planned minus the realized CoP
//! against the walking speed, x and y panels, one line per CoP model and robot
//! (`examples/cop_error_vs_speed.rs`, README "The three-point-mass model").

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::{DrawResult, build_chart, draw_dashed, draw_legend, draw_mesh, draw_solid};
use super::data::{Lines, Span, caption, finite_lines, lines_span, union_all};
use super::style::{CAPTION_FONT_SIZE, FIGURE_SIZE, FONT};
use super::{Figure, PlotError, write_figure};

/// One line of the figure: a model on a robot.
#[derive(Debug, Clone, Copy)]
pub struct CopErrorSeries<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// `(speed m/s, [RMS x, RMS y] metres)`, in speed order; a NaN breaks the line (a walk
    /// that could not be measured).
    pub points: &'a [(f64, [f64; 2])],
    /// Colour index (one colour per CoP model).
    pub colour: usize,
    /// Dashed (a second robot) rather than solid.
    pub dashed: bool,
}

const COLOURS: [RGBColor; 3] = [
    RGBColor(220, 30, 30),
    RGBColor(30, 60, 220),
    RGBColor(0, 150, 0),
];

struct Panel {
    y_desc: &'static str,
    lines: Vec<(Lines, usize, bool, String)>,
    y: Span,
}

struct CopErrorFigure {
    caption: String,
    speed: Span,
    panels: [Panel; 2],
}

/// Writes `cop_error.svg` and `cop_error.png` into `dir` (created if missing); `title` goes in
/// front of the caption.
pub fn write_cop_error_plot(
    dir: &Path,
    title: &str,
    series: &[CopErrorSeries],
) -> Result<[PathBuf; 2], PlotError> {
    super::style::register_font();
    let no_data = || PlotError::NoData {
        figure: "cop_error",
    };
    let speed =
        Span::of(series.iter().flat_map(|s| s.points.iter().map(|p| p.0))).ok_or_else(no_data)?;
    let panel = |k: usize, y_desc| {
        let lines: Vec<_> = series
            .iter()
            .map(|s| {
                let line = finite_lines(s.points.iter().map(|(v, e)| (*v, 1e3 * e[k])));
                (line, s.colour, s.dashed, s.label.to_string())
            })
            .collect();
        let y = union_all(lines.iter().map(|l| lines_span(&l.0).1))?;
        Some(Panel {
            y_desc,
            lines,
            y: Span {
                lo: 0.0,
                hi: y.hi * 1.08,
            },
        })
    };
    let figure = CopErrorFigure {
        caption: caption(title, "planned minus realized CoP, RMS"),
        speed: speed.padded(0.03, 0.01),
        panels: [
            panel(0, "RMS x [mm]").ok_or_else(no_data)?,
            panel(1, "RMS y [mm]").ok_or_else(no_data)?,
        ],
    };
    std::fs::create_dir_all(dir).map_err(|source| PlotError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    write_figure(dir, &figure)
}

impl Figure for CopErrorFigure {
    const STEM: &'static str = "cop_error";

    fn size(&self) -> (u32, u32) {
        FIGURE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let area = root.titled(&self.caption, (FONT, CAPTION_FONT_SIZE))?;
        let areas = area.split_evenly((2, 1));
        for (i, (area, panel)) in areas.iter().zip(&self.panels).enumerate() {
            let mut chart = build_chart(area, self.speed, panel.y)?;
            let x_desc = if i == 1 { "speed [m/s]" } else { "" };
            draw_mesh(&mut chart, x_desc, panel.y_desc)?;
            for (line, colour, dashed, label) in &panel.lines {
                let style = COLOURS[colour % COLOURS.len()].stroke_width(2);
                if *dashed {
                    draw_dashed(&mut chart, line, style, label)?;
                } else {
                    draw_solid(&mut chart, line, style, label)?;
                }
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}
