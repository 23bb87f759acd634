//! The support polygon of the feet (2.5.1): the stance sole in single support, the convex hull
//! of both soles in double support, in the world frame. The one implementation used by the
//! LMPC (the hull of both shrunk soles when standing), the daemon's CoP guard, the fake robot
//! (real soles, and its one-step capture regions) and the simulator's checks. Built in buffers
//! reserved at construction: after [`SupportPolygon::new`] nothing allocates.

use crate::geometry::{ConvexPolygon, HullScratch, Pose2, Vec2};
use crate::robot::{Foot, Robot};

/// How far outside its support polygon a CoP may be before it counts as outside, metres
/// (rounding of the QP solution and of the hull).
pub const COP_TOLERANCE_M: f64 = 1e-6;

/// A region given in each foot's frame (a sole, or any region that moves with its foot) and
/// the buffers to place it in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct SupportPolygon {
    /// The region of each foot in its own frame (index [`Foot::index`]).
    regions: [ConvexPolygon; 2],
    /// The last polygon built by [`Self::set`], world frame.
    polygon: ConvexPolygon,
    points: Vec<Vec2>,
    scratch: HullScratch,
}

impl SupportPolygon {
    /// The support polygon of `robot`'s soles, each shrunk by `margin_m` (0: the real soles).
    pub fn of_soles(robot: &Robot, margin_m: f64) -> Self {
        Self::new([Foot::Left, Foot::Right].map(|f| robot.sole.polygon(f, margin_m)))
    }

    /// The support polygon of the per-foot `regions` (index [`Foot::index`], each in its
    /// foot's frame).
    pub fn new(regions: [ConvexPolygon; 2]) -> Self {
        let corners: usize = regions.iter().map(|r| r.vertices().len()).sum();
        let mut points = Vec::with_capacity(corners);
        points.extend(regions.iter().flat_map(|r| r.vertices().iter().copied()));
        // A polygon with room for the hull of all corners reserves its storage once.
        let polygon = ConvexPolygon::hull(&points).unwrap_or_else(|| regions[0].clone());
        Self {
            regions,
            polygon,
            points,
            scratch: HullScratch::with_capacity(corners),
        }
    }

    /// The region of `foot` in its own frame.
    pub fn region(&self, foot: Foot) -> &ConvexPolygon {
        &self.regions[foot.index()]
    }

    /// Builds the support polygon in the world frame for the feet at `feet` (index
    /// [`Foot::index`]): the region of `stance` alone, or with `None` the hull of both regions
    /// (should the hull be degenerate, which two real soles never are, the left region).
    pub fn set(&mut self, stance: Option<Foot>, feet: &[Pose2; 2]) -> &ConvexPolygon {
        if let Some(foot) = stance {
            let i = foot.index();
            self.polygon.set_to_world(&self.regions[i], &feet[i]);
            return &self.polygon;
        }
        self.points.clear();
        for (region, pose) in self.regions.iter().zip(feet) {
            self.points
                .extend(region.vertices().iter().map(|v| pose.to_world(*v)));
        }
        if !self.polygon.set_hull(&self.points, &mut self.scratch) {
            self.polygon.set_to_world(&self.regions[0], &feet[0]);
        }
        &self.polygon
    }

    /// The polygon of the last [`Self::set`].
    pub fn polygon(&self) -> &ConvexPolygon {
        &self.polygon
    }

    /// Signed distance of `p` (world frame) to the support polygon of `stance` and `feet`, as
    /// [`ConvexPolygon::signed_distance`] (positive inside). In single support it is measured
    /// in the stance foot's frame, without building the world polygon.
    pub fn signed_distance_m(&mut self, stance: Option<Foot>, feet: &[Pose2; 2], p: Vec2) -> f64 {
        match stance {
            Some(foot) => {
                let i = foot.index();
                self.regions[i].signed_distance(feet[i].to_local(p))
            }
            None => self.set(None, feet).signed_distance(p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(half_m: f64) -> ConvexPolygon {
        ConvexPolygon::rectangle(Vec2::zeros(), half_m, half_m)
    }

    #[test]
    fn single_support_is_the_stance_region_placed_in_the_world() {
        let mut s = SupportPolygon::new([square(0.1), square(0.05)]);
        let feet = [Pose2::new(0.0, 0.1, 0.0), Pose2::new(0.0, -0.1, 0.0)];
        let right = s.set(Some(Foot::Right), &feet).clone();
        assert!(right.contains(Vec2::new(0.0, -0.1), 0.0));
        assert!(!right.contains(Vec2::new(0.0, -0.04), 1e-9));
        let inside = s.signed_distance_m(Some(Foot::Right), &feet, Vec2::new(0.0, -0.1));
        assert!((inside - 0.05).abs() < 1e-12, "{inside}");
    }

    #[test]
    fn double_support_is_the_hull_of_both_regions() {
        let mut s = SupportPolygon::new([square(0.1), square(0.1)]);
        let feet = [Pose2::new(0.0, 0.15, 0.0), Pose2::new(0.0, -0.15, 0.0)];
        let hull = s.set(None, &feet);
        assert_eq!(hull.vertices().len(), 4);
        // Between the feet, outside either sole but inside their hull.
        assert!(hull.contains(Vec2::zeros(), 0.0));
        let d = s.signed_distance_m(None, &feet, Vec2::new(0.0, 0.0));
        assert!((d - 0.1).abs() < 1e-12, "{d}");
        let d = s.signed_distance_m(None, &feet, Vec2::new(0.3, 0.0));
        assert!((d + 0.2).abs() < 1e-12, "{d}");
    }
}
