//! `top_view`, Fig. 2.2 (left) of Herdt's thesis: the walk seen from above at equal axis scale,
//! with the footprints (the sole at every foot placement, the two initial feet included), the
//! footholds of the footstep plans taken (dashed, blue), the ankle paths, the CoP path and the
//! CoM path. The figure's height follows the aspect of the
//! walk, within bounds.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::{
    DrawResult, build_chart, draw_dashed, draw_legend, draw_mesh, draw_solid, quietest_corner,
};
use super::data::{
    Lines, Point, Span, caption, finite_lines, lines_span, sole_in_world, union_all,
};
use super::style::{
    ANKLE_GREY, CAPTION_FONT_SIZE, CAPTION_HEIGHT_ESTIMATE, COM_RED, FIGURE_SIZE, FONT,
    FOOTPRINT_GREY, MARGIN, REFERENCE_BLUE, TOP_VIEW_HEIGHT, X_LABEL_AREA, Y_LABEL_AREA,
};
use super::{Figure, PlotError, PlotInput};
use crate::geometry::Pose2;
use crate::robot::Foot;
use crate::robot::SoleGeometry;

/// The prepared top view.
pub(super) struct TopView {
    caption: String,
    /// Closed outlines of the footprints.
    footprints: Lines,
    /// Closed outlines of the planned footholds.
    planned: Lines,
    left_ankle: Lines,
    right_ankle: Lines,
    cop: Lines,
    com: Lines,
    /// Padded data extent (before equalizing the scale).
    x: Span,
    y: Span,
}

impl TopView {
    /// Collects the footprints and paths.
    pub(super) fn prepare(input: &PlotInput) -> Result<TopView, PlotError> {
        let rows = input.rows;
        let footprints: Lines = input
            .footsteps
            .iter()
            .flat_map(|f| footprint_outline(&input.sole, f.foot, (f.x_m, f.y_m, f.yaw_rad)))
            .collect();
        let planned: Lines = input
            .planned
            .iter()
            .flat_map(|f| footprint_outline(&input.sole, f.foot, (f.x_m, f.y_m, f.yaw_rad)))
            .collect();
        let left_ankle = finite_lines(rows.iter().map(|r| (r.left.x_m, r.left.y_m)));
        let right_ankle = finite_lines(rows.iter().map(|r| (r.right.x_m, r.right.y_m)));
        let cop = finite_lines(rows.iter().map(|r| (r.cop_m[0], r.cop_m[1])));
        let com = finite_lines(rows.iter().map(|r| (r.com_m[0], r.com_m[1])));
        let spans: Vec<_> = [&footprints, &planned, &left_ankle, &right_ankle, &cop, &com]
            .into_iter()
            .map(|l| lines_span(l))
            .collect();
        let x = union_all(spans.iter().map(|s| s.0));
        let y = union_all(spans.iter().map(|s| s.1));
        let (Some(x), Some(y)) = (x, y) else {
            return Err(PlotError::NoData { figure: Self::STEM });
        };
        Ok(TopView {
            caption: caption(input.title, "top view"),
            footprints,
            planned,
            left_ankle,
            right_ankle,
            cop,
            com,
            x: x.padded(0.04, 0.1),
            y: y.padded(0.04, 0.1),
        })
    }
}

/// The closed outline of the sole of `foot` at `(x, y, yaw)`; `None` when the pose is not
/// finite.
fn footprint_outline(
    sole: &SoleGeometry,
    foot: Foot,
    (x_m, y_m, yaw_rad): (f64, f64, f64),
) -> Option<Vec<Point>> {
    if !(x_m.is_finite() && y_m.is_finite() && yaw_rad.is_finite()) {
        return None;
    }
    let pose = Pose2::new(x_m, y_m, yaw_rad);
    let polygon = sole_in_world(sole, foot, &pose);
    let vertices = polygon.vertices();
    let mut outline: Vec<Point> = vertices.iter().map(|v| (v.x, v.y)).collect();
    outline.extend(vertices.first().map(|v| (v.x, v.y)));
    Some(outline)
}

/// Widens `x` or `y` about its centre so that one metre spans as many pixels along x as along
/// y on a plotting area of `px` pixels (width, height).
pub(super) fn equal_scale(x: Span, y: Span, px: (f64, f64)) -> (Span, Span) {
    let metres_per_pixel = (x.width() / px.0).max(y.width() / px.1);
    (
        x.centred(metres_per_pixel * px.0),
        y.centred(metres_per_pixel * px.1),
    )
}

/// The pixel extent (width, height) of the plotting area the chart layout leaves on `area`.
pub(super) fn plotting_extent<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
) -> Result<(f64, f64), DrawingAreaErrorKind<DB::ErrorType>> {
    let probe = build_chart(area, Span { lo: 0.0, hi: 1.0 }, Span { lo: 0.0, hi: 1.0 })?;
    let px = probe.plotting_area().get_x_axis_pixel_range();
    let py = probe.plotting_area().get_y_axis_pixel_range();
    let w = f64::from((px.end - px.start).abs().max(1));
    let h = f64::from((py.end - py.start).abs().max(1));
    Ok((w, h))
}

impl Figure for TopView {
    const STEM: &'static str = "top_view";

    /// The width is fixed; the height follows the aspect of the walk, within bounds.
    fn size(&self) -> (u32, u32) {
        let width = FIGURE_SIZE.0;
        let plot_w = f64::from(width - 2 * MARGIN - Y_LABEL_AREA);
        let overhead_h = f64::from(2 * MARGIN + X_LABEL_AREA + CAPTION_HEIGHT_ESTIMATE);
        let wanted = overhead_h + plot_w * self.y.width() / self.x.width();
        let height = wanted.clamp(f64::from(TOP_VIEW_HEIGHT.0), f64::from(TOP_VIEW_HEIGHT.1));
        (width, height.round() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let area = root.titled(&self.caption, (FONT, CAPTION_FONT_SIZE))?;
        let (x, y) = equal_scale(self.x, self.y, plotting_extent(&area)?);
        let mut chart = build_chart(&area, x, y)?;
        draw_mesh(&mut chart, "x [m]", "y [m]")?;
        draw_solid(
            &mut chart,
            &self.footprints,
            FOOTPRINT_GREY.stroke_width(1),
            "footprints",
        )?;
        draw_dashed(
            &mut chart,
            &self.planned,
            REFERENCE_BLUE.stroke_width(1),
            "planned footholds",
        )?;
        let ankle = ANKLE_GREY.stroke_width(1);
        draw_dashed(&mut chart, &self.left_ankle, ankle, "ankle paths")?;
        draw_dashed(&mut chart, &self.right_ankle, ankle, "")?;
        draw_solid(&mut chart, &self.cop, BLACK.stroke_width(1), "CoP")?;
        draw_solid(&mut chart, &self.com, COM_RED.stroke_width(2), "CoM")?;
        let all = [
            &self.footprints,
            &self.planned,
            &self.left_ankle,
            &self.right_ankle,
            &self.cop,
            &self.com,
        ];
        draw_legend(&mut chart, quietest_corner(all.into_iter().flatten(), x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_scale_gives_same_metres_per_pixel() {
        let x = Span { lo: 0.0, hi: 3.0 };
        let y = Span { lo: -0.2, hi: 0.2 };
        let px = (900.0, 400.0);
        let (ex, ey) = equal_scale(x, y, px);
        assert!((ex.width() / px.0 - ey.width() / px.1).abs() < 1e-12);
        assert_eq!(ex, x);
        assert!((0.5 * (ey.lo + ey.hi)).abs() < 1e-12);
    }

    /// Pixels per metre along x and along y of a top-view chart over `x` and `y`.
    fn pixels_per_metre(size: (u32, u32), x: Span, y: Span) -> (i32, i32) {
        let mut svg = String::new();
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        let extent = plotting_extent(&root).expect("probe chart");
        let (x, y) = equal_scale(x, y, extent);
        let chart = build_chart(&root, x, y).expect("chart");
        let o = chart.backend_coord(&(x.lo, y.lo));
        let ex = chart.backend_coord(&(x.lo + 0.5, y.lo));
        let ey = chart.backend_coord(&(x.lo, y.lo + 0.5));
        (2 * (ex.0 - o.0), 2 * (o.1 - ey.1))
    }

    #[test]
    fn top_view_chart_has_equal_axis_scale() {
        let long = (Span { lo: -0.2, hi: 3.0 }, Span { lo: -0.3, hi: 0.3 });
        let wide = (Span { lo: -0.5, hi: 0.5 }, Span { lo: -1.0, hi: 2.0 });
        for (x, y) in [long, wide] {
            for size in [(1000, 500), (1000, 900)] {
                let (sx, sy) = pixels_per_metre(size, x, y);
                assert!((sx - sy).abs() <= 2, "{sx} px/m along x, {sy} along y");
            }
        }
    }
}
