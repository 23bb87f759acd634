//! `cop`: CoP and CoM, x and y over time, over bands that show the support phase and the
//! extent of the support polygon (the sole of the support foot, both soles in double support),
//! so the CoP can be seen inside the foot.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::{
    DrawResult, TimeFigure, TimePanel, build_chart, draw_filled, draw_legend, draw_mesh,
    draw_solid, quietest_corner,
};
use super::data::{
    Lines, Point, Span, caption, finite_lines, lines_span, sole_in_world, union_all,
};
use super::style::{BAND_ALPHA, COM_RED, DOUBLE_BAND, LEFT_BAND, RIGHT_BAND};
use super::{PlotError, PlotInput};
use crate::geometry::{Pose2, Vec2};
use crate::robot::{Foot, SoleGeometry};
use crate::sim::record::{FootPose, SupportLabel, TrajectoryRow};

/// A band over time: the extent along one axis of the support polygon during one support
/// phase, as a closed polygon in (t, value).
struct Band {
    support: SupportLabel,
    outline: Vec<Point>,
}

/// One panel of the CoP figure (one horizontal axis).
pub(super) struct CopPanel {
    y_desc: &'static str,
    bands: Vec<Band>,
    cop: Lines,
    com: Lines,
    y: Span,
}

/// The prepared CoP figure: x and y panels.
pub(super) type CopFigure = TimeFigure<CopPanel>;

impl CopFigure {
    /// Collects CoP, CoM and support bands.
    pub(super) fn prepare(input: &PlotInput) -> Result<CopFigure, PlotError> {
        let no_data = || PlotError::NoData {
            figure: CopPanel::FIGURE,
        };
        let t = Span::of(input.rows.iter().map(|r| r.t_s)).ok_or_else(no_data)?;
        let extents: Vec<Option<[Span; 2]>> = input
            .rows
            .iter()
            .map(|r| support_extent(&input.sole, r))
            .collect();
        let x = CopPanel::prepare(input.rows, &extents, 0, "x [m]").ok_or_else(no_data)?;
        let y = CopPanel::prepare(input.rows, &extents, 1, "y [m]").ok_or_else(no_data)?;
        Ok(CopFigure {
            caption: caption(input.title, "CoP and CoM over time, support polygon shaded"),
            t: t.padded(0.0, 0.5),
            panels: [x, y],
        })
    }
}

impl CopPanel {
    /// The panel of axis `k` (0: x, 1: y); `None` when no value is finite.
    fn prepare(
        rows: &[TrajectoryRow],
        extents: &[Option<[Span; 2]>],
        k: usize,
        y_desc: &'static str,
    ) -> Option<CopPanel> {
        let cop = finite_lines(rows.iter().map(|r| (r.t_s, r.cop_m[k])));
        let com = finite_lines(rows.iter().map(|r| (r.t_s, r.com_m[k])));
        let bands = support_bands(rows, extents, k);
        let band_span = Span::of(bands.iter().flat_map(|b| b.outline.iter().map(|p| p.1)));
        let y = union_all([lines_span(&cop).1, lines_span(&com).1, band_span])?;
        Some(CopPanel {
            y_desc,
            bands,
            cop,
            com,
            y: y.padded(0.06, 0.05),
        })
    }
}

/// The world pose of a recorded foot.
fn foot_pose(pose: &FootPose) -> Pose2 {
    Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad)
}

/// The extent along x and y of the support polygon of a row: the sole of the support foot, or
/// both soles in double support. `None` when a pose is not finite.
fn support_extent(sole: &SoleGeometry, row: &TrajectoryRow) -> Option<[Span; 2]> {
    let feet: &[(Foot, &FootPose)] = match row.support {
        SupportLabel::Left => &[(Foot::Left, &row.left)],
        SupportLabel::Right => &[(Foot::Right, &row.right)],
        SupportLabel::Double => &[(Foot::Left, &row.left), (Foot::Right, &row.right)],
    };
    let mut vertices: Vec<Vec2> = Vec::with_capacity(8);
    for (foot, pose) in feet {
        let polygon = sole_in_world(sole, *foot, &foot_pose(pose));
        vertices.extend_from_slice(polygon.vertices());
    }
    if vertices
        .iter()
        .any(|v| !(v.x.is_finite() && v.y.is_finite()))
    {
        return None;
    }
    Some([
        Span::of(vertices.iter().map(|v| v.x))?,
        Span::of(vertices.iter().map(|v| v.y))?,
    ])
}

/// The support bands along axis `k`: one per run of rows with the same support label and a
/// finite extent. A band reaches the time of the next row, so that bands do not leave gaps.
fn support_bands(rows: &[TrajectoryRow], extents: &[Option<[Span; 2]>], k: usize) -> Vec<Band> {
    let mut bands = Vec::new();
    let mut samples: Vec<(f64, Span)> = Vec::new();
    let mut current: Option<SupportLabel> = None;
    for (row, extent) in rows.iter().zip(extents) {
        let extent = extent.filter(|_| row.t_s.is_finite()).map(|e| e[k]);
        let label = extent.map(|_| row.support);
        if label != current {
            // The finished band reaches the first row of the band that starts here.
            if let (Some(_), Some(&(_, last))) = (label, samples.last()) {
                samples.push((row.t_s, last));
            }
            bands.extend(close_band(current, &mut samples));
            current = label;
        }
        if let Some(e) = extent {
            samples.push((row.t_s, e));
        }
    }
    bands.extend(close_band(current, &mut samples));
    bands
}

/// Turns the collected samples of a band into its outline and clears them.
fn close_band(support: Option<SupportLabel>, samples: &mut Vec<(f64, Span)>) -> Option<Band> {
    let taken = std::mem::take(samples);
    let support = support?;
    if taken.is_empty() {
        return None;
    }
    let upper = taken.iter().map(|(t, s)| (*t, s.hi));
    let lower = taken.iter().rev().map(|(t, s)| (*t, s.lo));
    Some(Band {
        support,
        outline: upper.chain(lower).collect(),
    })
}

/// Fill colour and legend text of a support phase.
fn band_style(support: SupportLabel) -> (ShapeStyle, &'static str) {
    let (color, label) = match support {
        SupportLabel::Left => (LEFT_BAND, "left support (sole extent)"),
        SupportLabel::Right => (RIGHT_BAND, "right support (sole extent)"),
        SupportLabel::Double => (DOUBLE_BAND, "double support (both soles)"),
    };
    (color.mix(BAND_ALPHA).filled(), label)
}

impl TimePanel for CopPanel {
    const FIGURE: &'static str = "cop";

    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB> {
        let mut chart = build_chart(area, t, self.y)?;
        draw_mesh(&mut chart, x_desc, self.y_desc)?;
        for support in [
            SupportLabel::Double,
            SupportLabel::Left,
            SupportLabel::Right,
        ] {
            let outlines: Vec<&Vec<Point>> = self
                .bands
                .iter()
                .filter(|b| b.support == support)
                .map(|b| &b.outline)
                .collect();
            let (style, label) = band_style(support);
            draw_filled(&mut chart, &outlines, style, label)?;
        }
        draw_solid(&mut chart, &self.cop, BLACK.stroke_width(1), "CoP")?;
        draw_solid(&mut chart, &self.com, COM_RED.stroke_width(2), "CoM")?;
        let all = [&self.cop, &self.com];
        draw_legend(
            &mut chart,
            quietest_corner(all.into_iter().flatten(), t, self.y),
        )
    }
}
