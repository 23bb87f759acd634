//! `speed`, Fig. 2.2 (right) / Fig. 2.5 of Herdt's thesis: forward and lateral CoM speed over
//! time, the mean velocity over the horizon of every replan (a staircase) and the reference
//! (turned from the trunk frame into the world frame).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::{
    DrawResult, TimeFigure, TimePanel, build_chart, draw_dashed, draw_legend, draw_mesh,
    draw_solid, quietest_corner,
};
use super::data::{Lines, Point, Span, caption, finite_lines, lines_span, union_all};
use super::style::{COM_RED, MEAN_GREEN, REFERENCE_BLUE};
use super::{PlotError, PlotInput};
use crate::geometry::{Vec2, rotate};
use crate::sim::record::{HorizonMean, TrajectoryRow};

/// One panel of the speed figure (one horizontal axis).
pub(super) struct SpeedPanel {
    y_desc: &'static str,
    com: Lines,
    mean: Lines,
    reference: Lines,
    y: Span,
}

/// The prepared speed figure: forward (x) and lateral (y) panels.
pub(super) type SpeedFigure = TimeFigure<SpeedPanel>;

impl SpeedFigure {
    /// Collects the CoM velocity, the horizon means and the world-frame reference.
    pub(super) fn prepare(input: &PlotInput) -> Result<SpeedFigure, PlotError> {
        let no_data = || PlotError::NoData {
            figure: SpeedPanel::FIGURE,
        };
        let t = Span::of(input.rows.iter().map(|r| r.t_s)).ok_or_else(no_data)?;
        let x = SpeedPanel::prepare(input, 0, t, "v_x [m/s]").ok_or_else(no_data)?;
        let y = SpeedPanel::prepare(input, 1, t, "v_y [m/s]").ok_or_else(no_data)?;
        Ok(SpeedFigure {
            caption: caption(input.title, "CoM speed"),
            t: t.padded(0.0, 0.5),
            panels: [x, y],
        })
    }
}

impl SpeedPanel {
    /// The panel of axis `k` (0: x, 1: y); `None` when no value is finite.
    fn prepare(input: &PlotInput, k: usize, t: Span, y_desc: &'static str) -> Option<SpeedPanel> {
        let rows = input.rows;
        let com = finite_lines(rows.iter().map(|r| (r.t_s, r.com_vel_m_s[k])));
        let reference = finite_lines(rows.iter().map(|r| (r.t_s, reference_world(r)[k])));
        let mean = finite_lines(horizon_mean_steps(input.horizon_means, k, t.hi));
        let y = union_all([&com, &mean, &reference].map(|l| lines_span(l).1))?;
        Some(SpeedPanel {
            y_desc,
            com,
            mean,
            reference,
            y: y.padded(0.08, 0.05),
        })
    }
}

/// The reference velocity of a row in the world frame: R(trunk yaw) * (vx, vy).
fn reference_world(row: &TrajectoryRow) -> Vec2 {
    rotate(Vec2::new(row.command[0], row.command[1]), row.trunk_yaw_rad)
}

/// The horizon means of axis `k` as a staircase: each mean holds from its replan to the next
/// one, the last until `t_end`.
fn horizon_mean_steps(means: &[HorizonMean], k: usize, t_end: f64) -> Vec<Point> {
    let last_end = means.last().map_or(t_end, |m| t_end.max(m.t_s));
    let ends = means.iter().skip(1).map(|m| m.t_s).chain([last_end]);
    means
        .iter()
        .zip(ends)
        .flat_map(|(m, end)| [(m.t_s, m.vel_m_s[k]), (end, m.vel_m_s[k])])
        .collect()
}

impl TimePanel for SpeedPanel {
    const FIGURE: &'static str = "speed";

    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB> {
        let mut chart = build_chart(area, t, self.y)?;
        draw_mesh(&mut chart, x_desc, self.y_desc)?;
        draw_solid(
            &mut chart,
            &self.com,
            COM_RED.stroke_width(2),
            "CoM velocity",
        )?;
        draw_solid(
            &mut chart,
            &self.mean,
            MEAN_GREEN.stroke_width(2),
            "mean over horizon",
        )?;
        let reference = REFERENCE_BLUE.stroke_width(2);
        draw_dashed(&mut chart, &self.reference, reference, "reference")?;
        let all = [&self.com, &self.mean, &self.reference];
        draw_legend(
            &mut chart,
            quietest_corner(all.into_iter().flatten(), t, self.y),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizon_means_form_a_staircase() {
        let means = [
            HorizonMean {
                t_s: 0.0,
                vel_m_s: [0.1, 0.0],
            },
            HorizonMean {
                t_s: 0.1,
                vel_m_s: [0.2, 0.0],
            },
        ];
        let steps = horizon_mean_steps(&means, 0, 0.5);
        assert_eq!(steps, vec![(0.0, 0.1), (0.1, 0.1), (0.1, 0.2), (0.5, 0.2)]);
    }
}
