//! Panels stacked over one shared x axis that is not time (a speed), one line per series,
//! its colour from a palette and solid or dashed, the legend in the upper right: the
//! drawing of `cop_error` and of the sweep's figures (`sweep.rs`).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::{
    DrawResult, build_chart, draw_dashed, draw_legend, draw_mesh, draw_points, draw_solid,
};
use super::data::{Lines, Span, finite_lines, lines_span, union_all};
use super::style::{CAPTION_FONT_SIZE, FONT};

/// The palette of the series, by colour index (repeated beyond its length).
const COLOURS: [RGBColor; 6] = [
    RGBColor(220, 30, 30),
    RGBColor(30, 60, 220),
    RGBColor(0, 150, 0),
    RGBColor(200, 120, 0),
    RGBColor(140, 0, 160),
    RGBColor(0, 150, 160),
];

/// One line of a panel.
pub(super) struct PanelLine {
    /// The polylines (broken at non-finite values).
    pub(super) lines: Lines,
    /// Colour index.
    pub(super) colour: usize,
    /// Dashed rather than solid.
    pub(super) dashed: bool,
    /// Its points unjoined, as circles (then `dashed` does not matter).
    pub(super) points_only: bool,
    /// Legend entry.
    pub(super) label: String,
}

impl PanelLine {
    /// The line through `points` (a non-finite value breaks it).
    pub(super) fn of(
        points: impl IntoIterator<Item = (f64, f64)>,
        colour: usize,
        dashed: bool,
        label: &str,
    ) -> Self {
        Self {
            lines: finite_lines(points),
            colour,
            dashed,
            points_only: false,
            label: label.to_string(),
        }
    }

    /// `points` as unjoined circles (a non-finite value is left out).
    pub(super) fn points(
        points: impl IntoIterator<Item = (f64, f64)>,
        colour: usize,
        label: &str,
    ) -> Self {
        Self {
            points_only: true,
            ..Self::of(points, colour, false, label)
        }
    }
}

/// One panel: its lines and its y axis.
pub(super) struct Panel {
    /// The y axis description.
    pub(super) y_desc: &'static str,
    /// The lines.
    pub(super) lines: Vec<PanelLine>,
    /// The y range.
    pub(super) y: Span,
}

impl Panel {
    /// A panel of `lines` whose y axis runs from 0 to 8 % above the highest point; `None`
    /// when no line has a finite point.
    pub(super) fn from_zero(y_desc: &'static str, lines: Vec<PanelLine>) -> Option<Self> {
        let y = union_all(lines.iter().map(|l| lines_span(&l.lines).1))?;
        Some(Self {
            y_desc,
            lines,
            y: Span {
                lo: 0.0_f64.min(y.lo),
                hi: y.hi * 1.08,
            },
        })
    }
}

/// Panels stacked over one x axis.
pub(super) struct Panels {
    /// The caption.
    pub(super) caption: String,
    /// The x range.
    pub(super) x: Span,
    /// The x axis description, under the last panel.
    pub(super) x_desc: &'static str,
    /// Top to bottom.
    pub(super) panels: Vec<Panel>,
}

impl Panels {
    /// Draws the panels on `root`.
    pub(super) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let area = root.titled(&self.caption, (FONT, CAPTION_FONT_SIZE))?;
        let areas = area.split_evenly((self.panels.len().max(1), 1));
        let last = self.panels.len().saturating_sub(1);
        for (i, (area, panel)) in areas.iter().zip(&self.panels).enumerate() {
            let mut chart = build_chart(area, self.x, panel.y)?;
            let x_desc = if i == last { self.x_desc } else { "" };
            draw_mesh(&mut chart, x_desc, panel.y_desc)?;
            for line in &panel.lines {
                let style = COLOURS[line.colour % COLOURS.len()].stroke_width(2);
                if line.points_only {
                    draw_points(&mut chart, &line.lines, style, &line.label)?;
                } else if line.dashed {
                    draw_dashed(&mut chart, &line.lines, style, &line.label)?;
                } else {
                    draw_solid(&mut chart, &line.lines, style, &line.label)?;
                }
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}
