//! `vertical`: the CoM's vertical motion over time under a height profile (chapter 3, (3.16)):
//! the height `c^z` and the vertical velocity `ċ^z`, over the same support-phase time axis as
//! the other time figures. Written only when the height varies.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::{
    DrawResult, TimeFigure, TimePanel, build_chart, draw_legend, draw_mesh, draw_solid,
    quietest_corner,
};
use super::data::{Lines, Span, caption, finite_lines, lines_span};
use super::style::COM_RED;
use super::{PlotError, PlotInput};

/// One panel of the vertical figure: the height or the vertical velocity.
pub(super) struct VerticalPanel {
    y_desc: &'static str,
    label: &'static str,
    com: Lines,
    y: Span,
}

/// The prepared vertical figure: height and vertical velocity panels.
pub(super) type VerticalFigure = TimeFigure<VerticalPanel>;

impl VerticalFigure {
    /// The figure of `input`, or `None` when its CoM height is constant (chapter 2).
    pub(super) fn prepare(input: &PlotInput) -> Result<Option<VerticalFigure>, PlotError> {
        let rows = input.rows;
        let varies = rows.windows(2).any(|w| w[0].com_m[2] != w[1].com_m[2]);
        if !varies {
            return Ok(None);
        }
        let no_data = || PlotError::NoData {
            figure: VerticalPanel::FIGURE,
        };
        let t = Span::of(rows.iter().map(|r| r.t_s)).ok_or_else(no_data)?;
        let panel = |y_desc, label, value: fn(&crate::sim::record::TrajectoryRow) -> f64| {
            let com = finite_lines(rows.iter().map(|r| (r.t_s, value(r))));
            let y = lines_span(&com).1?;
            Some(VerticalPanel {
                y_desc,
                label,
                com,
                y: y.padded(0.08, 0.005),
            })
        };
        let height = panel("c^z [m]", "CoM height", |r| r.com_m[2]).ok_or_else(no_data)?;
        let speed = panel("c'^z [m/s]", "vertical CoM velocity", |r| r.com_vel_m_s[2])
            .ok_or_else(no_data)?;
        Ok(Some(VerticalFigure {
            caption: caption(input.title, "CoM height profile"),
            t: t.padded(0.0, 0.5),
            panels: [height, speed],
        }))
    }
}

impl TimePanel for VerticalPanel {
    const FIGURE: &'static str = "vertical";

    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB> {
        let mut chart = build_chart(area, t, self.y)?;
        draw_mesh(&mut chart, x_desc, self.y_desc)?;
        draw_solid(&mut chart, &self.com, COM_RED.stroke_width(2), self.label)?;
        draw_legend(&mut chart, quietest_corner(self.com.iter(), t, self.y))
    }
}
