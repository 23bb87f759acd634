//! The plant's toes (thesis 3.3, (3.10)): how far the multi-body robot lifts each heel about
//! its toe joint, from the CoP of each tick's reference ([`ToeFlexion`]).
//!
//! - A **stance foot** in single support follows the compliant toe law (3.10): flat while the
//!   CoP is behind the toe joint, the heel lifted by `K (z^x - p_T^x)` once it passes it
//!   ([`Toes::angle_rad`], `z^x` the CoP ahead of the ankle in the foot frame), at most the
//!   largest angle.
//! - In **double support** a foot holds its angle but never beyond the law: the trailing foot
//!   keeps the angle it ended its single support with while the CoP moves on to the leading
//!   foot (the LMPC's toe rows (3.13) assume the angle held through the double support,
//!   [`crate::robot::toes`]); the heel comes down as soon as the law asks for less (the CoP
//!   back behind the joint, as when the robot stops with the feet side by side).
//! - A **swinging foot** lifts off from its toe with the angle it had and lays the heel back
//!   in line with the toe over `release_ticks` (a half cosine, no jump in the ankle's motion),
//!   so that it lands flat.
//!
//! Those rules give the *target* angle. It has kinks (the CoP crossing the toe joint, the hold
//! at a lift-off) and, where a double support hands over to a single support with the CoP
//! already past the toe joint, a jump; the heel's acceleration would be a spike the realized
//! CoP shows (measured: up to 1.2 m off the plan). The toe is a compliant joint (3.10), so the
//! angle the plant takes follows the target as a critically damped second-order system of
//! natural frequency [`TOE_OMEGA_RAD_S`] (backward Euler at the control period, no overshoot):
//! it lags the target by about `2 / omega` (0.02 s) while the CoP moves along the toe.

use std::f64::consts::PI;

use crate::geometry::rotate;
use crate::robot::{Foot, Robot, Toes};

use super::{TrackedReference, TrackedSupport};

/// Natural frequency of the compliant toe's response to its target angle, rad/s (module doc):
/// chosen.
pub const TOE_OMEGA_RAD_S: f64 = 100.0;

/// The toe angles of the plant's feet along a stream of references. Allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToeFlexion {
    toes: Toes,
    release_ticks: u32,
    control_period_s: f64,
    /// The target angles `[left, right]` of the last reference, radians.
    target_rad: [f64; 2],
    /// The angles `[left, right]` and their rates, the target's second-order response.
    angle_rad: [f64; 2],
    rate_rad_s: [f64; 2],
    /// Per foot in the air: the angle it lifted off with, and the ticks since.
    lifted: [Option<(f64, u32)>; 2],
}

impl ToeFlexion {
    /// Both feet flat; a lifted foot lays its heel down over `release_ticks` (at least 1); one
    /// push per `control_period_s`.
    pub fn new(toes: Toes, release_ticks: u32, control_period_s: f64) -> ToeFlexion {
        ToeFlexion {
            toes,
            release_ticks: release_ticks.max(1),
            control_period_s,
            target_rad: [0.0; 2],
            angle_rad: [0.0; 2],
            rate_rad_s: [0.0; 2],
            lifted: [None; 2],
        }
    }

    /// The toes of `robot` (`None` without `[toes]`): a lifted heel is laid down over half a
    /// single support.
    pub fn of_robot(robot: &Robot) -> Option<ToeFlexion> {
        let release_s = 0.5 * robot.timing.single_support_s;
        let release_ticks = (release_s / robot.timing.control_period_s).round() as u32;
        robot
            .toes
            .map(|toes| ToeFlexion::new(toes, release_ticks, robot.timing.control_period_s))
    }

    /// The toe angles `[left, right]` of the last reference, radians.
    pub fn angles_rad(&self) -> [f64; 2] {
        self.angle_rad
    }

    /// The target angles `[left, right]` of the last reference (the rules of the module doc
    /// before the compliant response), radians.
    pub fn target_angles_rad(&self) -> [f64; 2] {
        self.target_rad
    }

    /// The toe angles `[left, right]` for the next tick's `reference`, radians (module doc).
    pub fn push(&mut self, reference: &TrackedReference) -> [f64; 2] {
        for foot in [Foot::Left, Foot::Right] {
            let i = foot.index();
            let pose = reference.foot_pose(foot);
            let cop_x_m = rotate(reference.cop_m - pose.position_m, -pose.yaw_rad).x;
            let law_rad = self.toes.angle_rad(cop_x_m, self.toes.max_angle_rad);
            let stance = reference.support.stance();
            self.target_rad[i] = match (reference.support, stance == Some(foot)) {
                (TrackedSupport::Double, _) => {
                    self.lifted[i] = None;
                    law_rad.min(self.target_rad[i])
                }
                (_, true) => {
                    self.lifted[i] = None;
                    law_rad
                }
                (_, false) => {
                    let (from_rad, ticks) = self.lifted[i].unwrap_or((self.target_rad[i], 0));
                    let ticks = ticks.saturating_add(1);
                    self.lifted[i] = Some((from_rad, ticks));
                    let s = (f64::from(ticks) / f64::from(self.release_ticks)).min(1.0);
                    from_rad * 0.5 * (1.0 + (PI * s).cos())
                }
            };
            // Backward Euler of `phi'' = w^2 (target - phi) - 2 w phi'`.
            let (w, dt) = (TOE_OMEGA_RAD_S, self.control_period_s);
            let rate = (self.rate_rad_s[i] + dt * w * w * (self.target_rad[i] - self.angle_rad[i]))
                / (1.0 + 2.0 * w * dt + w * w * dt * dt);
            self.rate_rad_s[i] = rate;
            self.angle_rad[i] = (self.angle_rad[i] + dt * rate).clamp(0.0, self.toes.max_angle_rad);
        }
        self.angle_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::FootState;
    use crate::geometry::{Pose2, Vec2};

    fn toes() -> Toes {
        Toes {
            joint_x_m: 0.06,
            front_m: 0.135,
            max_angle_rad: std::f64::consts::FRAC_PI_4,
            stiffness_rad_per_m: std::f64::consts::FRAC_PI_4 / 0.075,
            ankle_gradient_m_per_rad: [0.0, 0.0],
        }
    }

    fn reference(cop_x_m: f64, support: TrackedSupport) -> TrackedReference {
        let foot = |y: f64, yaw_rad: f64| FootState {
            pose: Pose2 {
                position_m: Vec2::new(0.3, y),
                yaw_rad,
            },
            height_m: 0.0,
            velocity_m_s: Vec2::zeros(),
        };
        TrackedReference {
            cop_m: Vec2::new(cop_x_m, 0.1),
            left: foot(0.1, 0.0),
            right: foot(-0.1, 0.0),
            support,
            trunk_yaw_rad: 0.0,
            com: None,
            com_z: None,
        }
    }

    #[test]
    fn the_stance_heel_lifts_by_the_law_the_trailing_one_holds_the_swing_one_lays_down() {
        let t = toes();
        let mut flex = ToeFlexion::new(t, 10, 0.005);
        let push = |flex: &mut ToeFlexion, x: f64, support| {
            flex.push(&reference(x, support));
            flex.target_angles_rad()
        };
        // Single support on the left, CoP behind, at and past the toe joint (0.36 m).
        for (x, want) in [
            (0.30, 0.0),
            (0.36, 0.0),
            (0.40, t.stiffness_rad_per_m * 0.04),
        ] {
            let got = push(&mut flex, x, TrackedSupport::SingleLeft);
            assert!((got[0] - want).abs() < 1e-12, "{x}: {got:?}");
            assert!((got[0] - t.linear_angle_rad(x - 0.3).max(0.0)).abs() < 1e-12);
        }
        // Beyond the front: the largest angle.
        let got = push(&mut flex, 0.5, TrackedSupport::SingleLeft);
        assert_eq!(got[0], t.max_angle_rad);
        let held = push(&mut flex, 0.40, TrackedSupport::SingleLeft)[0];
        // Double support: the CoP moves on, the angle is held; back behind, the heel is down.
        assert_eq!(push(&mut flex, 0.45, TrackedSupport::Double)[0], held);
        let down = push(&mut flex, 0.38, TrackedSupport::Double)[0];
        assert!((down - t.linear_angle_rad(0.08)).abs() < 1e-12, "{down}");
        // The plant's angle follows the target, within 1e-6 rad in 0.3 s.
        let mut last = 0.0;
        for _ in 0..60 {
            last = flex.push(&reference(0.38, TrackedSupport::Double))[0];
            assert!((0.0..=t.max_angle_rad).contains(&last), "{last}");
        }
        assert!((last - down).abs() < 1e-6, "{last} vs {down}");
        // The left foot swings: from its angle to flat over 10 ticks, never rising.
        let from = flex.target_angles_rad()[0];
        let mut last = from;
        for k in 1..=12 {
            let got = push(&mut flex, 0.38, TrackedSupport::SingleRight)[0];
            assert!(got <= last && got >= 0.0, "{k}: {got} after {last}");
            last = got;
        }
        assert_eq!(last, 0.0);
        assert!(from > 0.0);
        // The right foot, stance with the CoP 0.08 m ahead of its ankle: the law.
        assert!((flex.target_angles_rad()[1] - t.linear_angle_rad(0.08)).abs() < 1e-12);
    }
}
