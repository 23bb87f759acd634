//! The last check before a reference is published: its CoP must lie inside the real support
//! polygon it names (the stance sole in single support, the hull of both soles in double
//! support). A CoP outside (a plan gone wrong, an expired plan) is projected onto the polygon
//! and the CoM acceleration recomputed from it by (2.39), so that the published reference is
//! still a LIPM state the tracker can realize. Allocation-free after construction.
//!
//! It also holds the rest of the daemon's guard ([`super::core`] decides when to use them):
//! the capture check of the state the QP starts from (the fake robot's fall criterion,
//! [`SupportGeometry::capture_margin_m`]), the last check of a reference before it is published
//! ([`CopGuard::sane`]: finite, near the feet, no absurd speed), the frozen reference of the
//! fault ([`CopGuard::freeze`]) and the standing check that ends it ([`CopGuard::standing`]).

use crate::controller::LipmState;
use crate::fake_robot::{SupportGeometry, TrackedSupport};
use crate::geometry::{ConvexPolygon, Pose2, Vec2};
use crate::model::GRAVITY_M_S2;
use crate::msg::{FootReference, MAX_PLANNED_FOOTSTEPS, PlannedFootstep, WalkingReference, foot};
use crate::robot::{Foot, Robot};
use crate::support::{COP_TOLERANCE_M, SupportPolygon};

/// How far outside the one-step capture region the capture point of the QP's initial state
/// may be before the guard faults, m (a margin for the estimator's noise; the fake robot
/// counts a fall at 1e-6 m on its true state).
pub const CAPTURE_TOLERANCE_M: f64 = 0.01;
/// The farthest a published CoM may be from either foot (horizontally), m.
pub const MAX_COM_FOOT_DISTANCE_M: f64 = 2.0;
/// The largest published CoM speed, m/s.
pub const MAX_COM_SPEED_M_S: f64 = 5.0;
/// The largest published CoM acceleration, m/s^2.
pub const MAX_COM_ACCELERATION_M_S2: f64 = 50.0;
/// The largest CoM step between two consecutive published references, per control tick
/// between them, m.
pub const MAX_COM_STEP_M: f64 = 0.05;
/// A measured CoM slower than this is at rest (the fault ends once it stays so), m/s.
pub const REST_SPEED_M_S: f64 = 0.05;

/// The CoP check of the daemon, and the rest of its guard.
#[derive(Debug, Clone)]
pub struct CopGuard {
    /// The real soles (no safety margin).
    support: SupportPolygon,
    /// The fake robot's geometry: its one-step capture regions.
    geometry: SupportGeometry,
    com_height_m: f64,
    omega_s: f64,
}

fn pose(f: &FootReference) -> Pose2 {
    Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad)
}

impl CopGuard {
    /// The guard for `robot`'s soles (no safety margin).
    pub fn new(robot: &Robot) -> Self {
        Self {
            support: SupportPolygon::of_soles(robot, 0.0),
            geometry: SupportGeometry::new(robot),
            com_height_m: robot.com_height_m,
            omega_s: (GRAVITY_M_S2 / robot.com_height_m).sqrt(),
        }
    }

    /// The instantaneous capture point `c + c'/omega` of `com`.
    pub fn capture_point_m(&self, com: &LipmState) -> Vec2 {
        com.capture_point_m(self.omega_s)
    }

    /// Signed distance of the capture point of `com` to the one-step capture region of
    /// `support` on `feet` (positive inside): the fake robot's fall criterion. NaN when `com`
    /// is not finite.
    pub fn capture_margin_m(
        &mut self,
        support: TrackedSupport,
        feet: [Pose2; 2],
        com: &LipmState,
    ) -> f64 {
        let xi = self.capture_point_m(com);
        self.geometry.capture_margin_m(support, feet, xi)
    }

    /// True when `com` stands on `feet`: slower than [`REST_SPEED_M_S`], its capture point
    /// inside the hull of both soles.
    pub fn standing(&mut self, feet: [Pose2; 2], com: &LipmState) -> bool {
        let speed = com.x[1].hypot(com.y[1]);
        let xi = self.capture_point_m(com);
        speed < REST_SPEED_M_S && self.support.signed_distance_m(None, &feet, xi) >= 0.0
    }

    /// The last check before publishing `r`: every field finite, the CoM within
    /// [`MAX_COM_FOOT_DISTANCE_M`] of each foot, its speed and acceleration below
    /// [`MAX_COM_SPEED_M_S`] and [`MAX_COM_ACCELERATION_M_S2`], and, when `previous` is given
    /// (the reference published `ticks` ticks before), its position within
    /// [`MAX_COM_STEP_M`] per tick of the previous one.
    pub fn sane(&self, r: &WalkingReference, previous: Option<(&WalkingReference, u64)>) -> bool {
        let feet_finite = |f: &FootReference| {
            f.position_m
                .iter()
                .chain(&f.velocity_m_s)
                .all(|v| v.is_finite())
                && f.yaw_rad.is_finite()
        };
        let step_finite = |s: &PlannedFootstep| {
            s.position_m.iter().all(|v| v.is_finite())
                && s.yaw_rad.is_finite()
                && s.touchdown_in_s.is_finite()
        };
        let finite = r
            .com_position_m
            .iter()
            .chain(&r.com_velocity_m_s)
            .chain(&r.com_acceleration_m_s2)
            .chain(&r.cop_m)
            .all(|v| v.is_finite())
            && r.trunk_yaw_rad.is_finite()
            && r.trunk_yaw_rate_rad_s.is_finite()
            && feet_finite(&r.left_foot)
            && feet_finite(&r.right_foot)
            && r.footsteps.iter().all(step_finite);
        if !finite {
            return false;
        }
        let c = &r.com_position_m;
        let near = |f: &FootReference| {
            (c[0] - f.position_m[0]).hypot(c[1] - f.position_m[1]) <= MAX_COM_FOOT_DISTANCE_M
        };
        let v = &r.com_velocity_m_s;
        let a = &r.com_acceleration_m_s2;
        let continuous = previous.is_none_or(|(p, ticks)| {
            let p = &p.com_position_m;
            (c[0] - p[0]).hypot(c[1] - p[1]) <= MAX_COM_STEP_M * ticks.max(1) as f64
        });
        near(&r.left_foot)
            && near(&r.right_foot)
            && v[0].hypot(v[1]) <= MAX_COM_SPEED_M_S
            && a[0].hypot(a[1]) <= MAX_COM_ACCELERATION_M_S2
            && continuous
    }

    /// The frozen reference of the fault, from the last good reference `r`: its CoM position
    /// with zero velocity and acceleration, the CoP at the CoM's ground projection clamped
    /// into the support `r` names, the feet where they are with zero velocity, the trunk
    /// still, no footstep planned. A posture to hold, not a LIPM state.
    pub fn freeze(&mut self, r: &WalkingReference) -> WalkingReference {
        let mut f = *r;
        f.com_velocity_m_s = [0.0; 3];
        f.com_acceleration_m_s2 = [0.0; 3];
        f.com_mean_velocity_m_s = [0.0; 2];
        f.com_sway_velocity_m_s = [0.0; 2];
        f.cop_m = [f.com_position_m[0], f.com_position_m[1]];
        f.trunk_yaw_rate_rad_s = 0.0;
        f.left_foot.velocity_m_s = [0.0; 3];
        f.right_foot.velocity_m_s = [0.0; 3];
        f.footstep_count = 0;
        f.footsteps = [PlannedFootstep::default(); MAX_PLANNED_FOOTSTEPS];
        f.solve_us = 0.0;
        let cop = Vec2::new(f.cop_m[0], f.cop_m[1]);
        if self.margin_m(&f) < 0.0 {
            let inside = self.support.polygon().closest_point(cop);
            f.cop_m = [inside.x, inside.y];
        }
        f
    }

    /// Signed distance of the reference's CoP to its support polygon (positive inside), m.
    pub fn margin_m(&mut self, r: &WalkingReference) -> f64 {
        self.set_polygon(r)
            .signed_distance(Vec2::new(r.cop_m[0], r.cop_m[1]))
    }

    /// Projects the CoP of `r` onto its support polygon when it lies outside, recomputing the
    /// CoM acceleration (2.39), (3.5). Returns true when it corrected `r`.
    pub fn enforce(&mut self, r: &mut WalkingReference) -> bool {
        let cop = Vec2::new(r.cop_m[0], r.cop_m[1]);
        if self.margin_m(r) >= -COP_TOLERANCE_M {
            return false;
        }
        let inside = self.support.polygon().closest_point(cop);
        r.cop_m = [inside.x, inside.y];
        // omega^2 of the reference's own height: g/h (2.39), or (c̈^z + g)/c^z under a height
        // profile (3.5).
        let g_h = if r.com_position_m[2] > 0.0 {
            (r.com_acceleration_m_s2[2] + GRAVITY_M_S2) / r.com_position_m[2]
        } else {
            GRAVITY_M_S2 / self.com_height_m
        };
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

    #[test]
    fn the_last_check_refuses_non_finite_far_fast_and_jumping_references() {
        let robot = robot();
        let g = CopGuard::new(&robot);
        let r = standing(&robot);
        assert!(g.sane(&r, None));
        assert!(g.sane(&r, Some((&r, 1))));
        let with = |f: &dyn Fn(&mut WalkingReference)| {
            let mut bad = r;
            f(&mut bad);
            bad
        };
        for bad in [
            with(&|b| b.com_position_m[0] = f64::NAN),
            with(&|b| b.left_foot.yaw_rad = f64::INFINITY),
            with(&|b| b.footsteps[7].touchdown_in_s = f64::NAN),
            with(&|b| b.com_position_m[1] = 2.5),
            with(&|b| b.com_velocity_m_s[0] = 6.0),
            with(&|b| b.com_acceleration_m_s2[1] = -60.0),
        ] {
            assert!(!g.sane(&bad, None), "{bad:?}");
        }
        let moved = with(&|b| b.com_position_m[0] += 0.08);
        assert!(g.sane(&moved, None));
        assert!(!g.sane(&moved, Some((&r, 1))));
        assert!(g.sane(&moved, Some((&r, 2))), "two ticks apart");
    }

    #[test]
    fn the_frozen_reference_is_at_rest_with_its_cop_inside_its_support() {
        let robot = robot();
        let mut g = CopGuard::new(&robot);
        let mut r = standing(&robot);
        r.support = foot::LEFT;
        r.com_position_m = [0.1, 0.0, robot.com_height_m];
        r.com_velocity_m_s = [0.3, -0.2, 0.0];
        r.com_acceleration_m_s2 = [1.0, 2.0, 0.0];
        r.footstep_count = 2;
        r.footsteps[0].position_m = [0.2, -0.1];
        let f = g.freeze(&r);
        assert_eq!(f.com_position_m, r.com_position_m);
        assert_eq!(f.com_velocity_m_s, [0.0; 3]);
        assert_eq!(f.com_acceleration_m_s2, [0.0; 3]);
        assert_eq!(f.footstep_count, 0);
        assert_eq!(f.footsteps[0], PlannedFootstep::default());
        assert!(g.margin_m(&f) >= -1e-12, "{:?}", f.cop_m);
        // The CoM (between the feet) projects outside the left sole: clamped onto its edge.
        assert!(f.cop_m[1] > 0.0 && (f.cop_m[0] - 0.1).abs() < 0.2);
        // Standing: at rest with the capture point between the feet; not when moving.
        let feet = [pose(&r.left_foot), pose(&r.right_foot)];
        assert!(g.standing(feet, &LipmState::at_rest(0.0, 0.0)));
        let mut moving = LipmState::at_rest(0.0, 0.0);
        moving.x[1] = 0.1;
        assert!(!g.standing(feet, &moving));
        assert!(!g.standing(feet, &LipmState::at_rest(0.5, 0.0)));
    }
}
