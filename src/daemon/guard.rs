//! The last check before a reference is published: its CoP must lie inside the real support
//! polygon it names (the stance sole in single support, the hull of both soles in double
//! support). A CoP outside (a plan gone wrong, an expired plan) is projected onto the polygon
//! and the CoM acceleration recomputed from it by (2.39), so that the published reference is
//! still a LIPM state the tracker can realize. Allocation-free after construction.

use crate::geometry::{ConvexPolygon, Pose2, Vec2};
use crate::model::GRAVITY_M_S2;
use crate::msg::{FootReference, WalkingReference, foot};
use crate::robot::{Foot, Robot};
use crate::support::{COP_TOLERANCE_M, SupportPolygon};

/// The CoP check of the daemon.
#[derive(Debug, Clone)]
pub struct CopGuard {
    /// The real soles (no safety margin).
    support: SupportPolygon,
    com_height_m: f64,
}

fn pose(f: &FootReference) -> Pose2 {
    Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad)
}

impl CopGuard {
    /// The guard for `robot`'s soles (no safety margin).
    pub fn new(robot: &Robot) -> Self {
        Self {
            support: SupportPolygon::of_soles(robot, 0.0),
            com_height_m: robot.com_height_m,
        }
    }

    /// Signed distance of the reference's CoP to its support polygon (positive inside), m.
    pub fn margin_m(&mut self, r: &WalkingReference) -> f64 {
        self.set_polygon(r)
            .signed_distance(Vec2::new(r.cop_m[0], r.cop_m[1]))
    }

    /// Projects the CoP of `r` onto its support polygon when it lies outside, recomputing the
    /// CoM acceleration (2.39). Returns true when it corrected `r`.
    pub fn enforce(&mut self, r: &mut WalkingReference) -> bool {
        let cop = Vec2::new(r.cop_m[0], r.cop_m[1]);
        if self.margin_m(r) >= -COP_TOLERANCE_M {
            return false;
        }
        let inside = self.support.polygon().closest_point(cop);
        r.cop_m = [inside.x, inside.y];
        let g_h = GRAVITY_M_S2 / self.com_height_m;
        for axis in 0..2 {
            r.com_acceleration_m_s2[axis] = g_h * (r.com_position_m[axis] - r.cop_m[axis]);
        }
        true
    }

    /// Sets the CoP of `r` to `cop_m`, or to its closest point of the support polygon `r`
    /// names when outside; the CoM acceleration is left as it is (a commanded CoP that leads
    /// the planned one, which the acceleration follows).
    pub fn clamp_cop(&mut self, r: &mut WalkingReference, cop_m: Vec2) {
        let inside = self.set_polygon(r).closest_point(cop_m);
        r.cop_m = [inside.x, inside.y];
    }

    /// The support polygon `r` names, world frame.
    fn set_polygon(&mut self, r: &WalkingReference) -> &ConvexPolygon {
        let feet = [pose(&r.left_foot), pose(&r.right_foot)];
        let stance = match r.support {
            foot::LEFT => Some(Foot::Left),
            foot::RIGHT => Some(Foot::Right),
            _ => None,
        };
        self.support.set(stance, &feet)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;

    fn robot() -> Robot {
        Robot::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/robots/hrp2.toml"
        )))
        .unwrap()
    }

    fn standing(robot: &Robot) -> WalkingReference {
        let mut r = WalkingReference::zeroed();
        let half = 0.5 * robot.feet_distance_m;
        r.left_foot.position_m = [0.0, half, 0.0];
        r.right_foot.position_m = [0.0, -half, 0.0];
        r.com_position_m = [0.0, 0.0, robot.com_height_m];
        r.support = foot::BOTH;
        r
    }

    #[test]
    fn a_cop_inside_is_left_alone() {
        let robot = robot();
        let mut g = CopGuard::new(&robot);
        let mut r = standing(&robot);
        r.cop_m = [0.05, 0.1];
        let before = r;
        assert!(!g.enforce(&mut r));
        assert_eq!(r, before);
    }

    #[test]
    fn a_cop_outside_is_projected_and_the_acceleration_follows() {
        let robot = robot();
        let mut g = CopGuard::new(&robot);
        let mut r = standing(&robot);
        r.support = foot::LEFT;
        r.cop_m = [0.0, -0.1];
        assert!(g.enforce(&mut r));
        assert!(g.margin_m(&r) >= -1e-9, "{:?}", r.cop_m);
        let h_g = robot.com_height_m / GRAVITY_M_S2;
        for axis in 0..2 {
            let cop = r.com_position_m[axis] - h_g * r.com_acceleration_m_s2[axis];
            assert!((cop - r.cop_m[axis]).abs() < 1e-12);
        }
        // The left sole is at y = +half: the projection lands on its inner edge.
        assert!(r.cop_m[1] > 0.0);
    }
}
