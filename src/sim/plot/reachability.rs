//! `reachability_sagittal`, Fig. 3.2 of Herdt's thesis: a sagittal cut of a sole's CoM
//! reachability polyhedron (the outline) over the comfortable CoM positions sampled near that
//! plane (dots) and the half-sitting CoM, at equal axis scale, in the sole's frame.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::{DrawResult, build_chart, draw_legend, draw_mesh, draw_solid, quietest_corner};
use super::data::{Lines, Point, Span, caption, lines_span, union_all};
use super::style::{ANKLE_GREY, CAPTION_FONT_SIZE, COM_RED, FIGURE_SIZE, FONT, REFERENCE_BLUE};
use super::top_view::{equal_scale, plotting_extent};
use super::{Figure, PlotError};

/// What the sagittal figure is drawn from (the sole's frame, metres).
#[derive(Debug, Clone, Copy)]
pub struct ReachabilityPlotInput<'a> {
    /// The comfortable CoMs near the cutting plane, `(x, z)`.
    pub samples: &'a [Point],
    /// The cut of the polyhedron, `(x, z)` vertices in order.
    pub cut: &'a [Point],
    /// The half-sitting CoM, `(x, z)`.
    pub half_sitting: Point,
    /// Caption title (for example the sole and the plane).
    pub title: &'a str,
}

/// The prepared figure.
pub(super) struct ReachabilityFigure {
    caption: String,
    samples: Lines,
    outline: Lines,
    half_sitting: Lines,
    x: Span,
    z: Span,
}

impl ReachabilityFigure {
    pub(super) fn prepare(input: &ReachabilityPlotInput) -> Result<Self, PlotError> {
        let finite = |p: &&Point| p.0.is_finite() && p.1.is_finite();
        let samples: Lines = input
            .samples
            .iter()
            .filter(finite)
            .map(|p| vec![*p])
            .collect();
        let mut outline: Vec<Point> = input.cut.iter().filter(finite).copied().collect();
        if let Some(first) = outline.first().copied() {
            outline.push(first);
        }
        let outline = vec![outline];
        let half_sitting = vec![vec![input.half_sitting]];
        let spans: Vec<_> = [&samples, &outline, &half_sitting]
            .into_iter()
            .map(|l| lines_span(l))
            .collect();
        let x = union_all(spans.iter().map(|s| s.0));
        let z = union_all(spans.iter().map(|s| s.1));
        let (Some(x), Some(z)) = (x, z) else {
            return Err(PlotError::NoData { figure: Self::STEM });
        };
        Ok(ReachabilityFigure {
            caption: caption(input.title, "CoM reachability, sagittal cut"),
            samples,
            outline,
            half_sitting,
            x: x.padded(0.05, 0.05),
            z: z.padded(0.05, 0.05),
        })
    }
}

impl Figure for ReachabilityFigure {
    const STEM: &'static str = "reachability_sagittal";

    fn size(&self) -> (u32, u32) {
        FIGURE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let area = root.titled(&self.caption, (FONT, CAPTION_FONT_SIZE))?;
        let (x, z) = equal_scale(self.x, self.z, plotting_extent(&area)?);
        let mut chart = build_chart(&area, x, z)?;
        draw_mesh(&mut chart, "x in the sole frame [m]", "z [m]")?;
        draw_solid(
            &mut chart,
            &self.samples,
            ANKLE_GREY.stroke_width(1),
            "comfortable CoMs near the plane",
        )?;
        draw_solid(
            &mut chart,
            &self.outline,
            REFERENCE_BLUE.stroke_width(2),
            "polyhedron",
        )?;
        draw_solid(
            &mut chart,
            &self.half_sitting,
            COM_RED.stroke_width(3),
            "half-sitting CoM",
        )?;
        let all = [&self.samples, &self.outline, &self.half_sitting];
        draw_legend(&mut chart, quietest_corner(all.into_iter().flatten(), x, z))
    }
}
