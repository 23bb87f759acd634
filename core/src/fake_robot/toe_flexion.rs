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

use std::f64::consts::PI;

use crate::geometry::rotate;
use crate::robot::{Foot, Robot, Toes};

use super::{TrackedReference, TrackedSupport};

/// The toe angles of the plant's feet along a stream of references. Allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToeFlexion {
    toes: Toes,
    release_ticks: u32,
    /// The toe angles `[left, right]` of the last reference, radians.
    angle_rad: [f64; 2],
    /// Per foot in the air: the angle it lifted off with, and the ticks since.
    lifted: [Option<(f64, u32)>; 2],
}

impl ToeFlexion {
    /// Both feet flat; a lifted foot lays its heel down over `release_ticks` (at least 1).
    pub fn new(toes: Toes, release_ticks: u32) -> ToeFlexion {
        ToeFlexion {
            toes,
            release_ticks: release_ticks.max(1),
            angle_rad: [0.0; 2],
            lifted: [None; 2],
        }
    }

    /// The toes of `robot` (`None` without `[toes]`): a lifted heel is laid down over half a
    /// single support.
    pub fn of_robot(robot: &Robot) -> Option<ToeFlexion> {
        let release_s = 0.5 * robot.timing.single_support_s;
        let release_ticks = (release_s / robot.timing.control_period_s).round() as u32;
        robot.toes.map(|toes| ToeFlexion::new(toes, release_ticks))
    }

    /// The toe angles `[left, right]` of the last reference, radians.
    pub fn angles_rad(&self) -> [f64; 2] {
        self.angle_rad
    }

    /// The toe angles `[left, right]` for the next tick's `reference`, radians (module doc).
    pub fn push(&mut self, reference: &TrackedReference) -> [f64; 2] {
        for foot in [Foot::Left, Foot::Right] {
            let i = foot.index();
            let pose = reference.foot_pose(foot);
            let cop_x_m = rotate(reference.cop_m - pose.position_m, -pose.yaw_rad).x;
            let law_rad = self.toes.angle_rad(cop_x_m, self.toes.max_angle_rad);
            let stance = reference.support.stance();
            self.angle_rad[i] = match (reference.support, stance == Some(foot)) {
                (TrackedSupport::Double, _) => {
                    self.lifted[i] = None;
                    law_rad.min(self.angle_rad[i])
                }
                (_, true) => {
                    self.lifted[i] = None;
                    law_rad
                }
                (_, false) => {
                    let (from_rad, ticks) = self.lifted[i].unwrap_or((self.angle_rad[i], 0));
                    let ticks = ticks.saturating_add(1);
                    self.lifted[i] = Some((from_rad, ticks));
                    let s = (f64::from(ticks) / f64::from(self.release_ticks)).min(1.0);
                    from_rad * 0.5 * (1.0 + (PI * s).cos())
                }
            };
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
        let mut flex = ToeFlexion::new(t, 10);
        // Single support on the left, CoP behind, at and past the toe joint (0.36 m).
        for (x, want) in [
            (0.30, 0.0),
            (0.36, 0.0),
            (0.40, t.stiffness_rad_per_m * 0.04),
        ] {
            let got = flex.push(&reference(x, TrackedSupport::SingleLeft));
            assert!((got[0] - want).abs() < 1e-12, "{x}: {got:?}");
            assert!((got[0] - t.linear_angle_rad(x - 0.3).max(0.0)).abs() < 1e-12);
        }
        // Beyond the front: the largest angle.
        let got = flex.push(&reference(0.5, TrackedSupport::SingleLeft));
        assert_eq!(got[0], t.max_angle_rad);
        let held = flex.push(&reference(0.40, TrackedSupport::SingleLeft))[0];
        // Double support: the CoP moves on, the angle is held; back behind, the heel is down.
        assert_eq!(flex.push(&reference(0.45, TrackedSupport::Double))[0], held);
        assert_eq!(
            flex.push(&reference(0.38, TrackedSupport::Double))[0],
            t.linear_angle_rad(0.08)
        );
        // The left foot swings: from its angle to flat over 10 ticks, never rising.
        let from = flex.angles_rad()[0];
        let mut last = from;
        for k in 1..=12 {
            let got = flex.push(&reference(0.38, TrackedSupport::SingleRight))[0];
            assert!(got <= last && got >= 0.0, "{k}: {got} after {last}");
            last = got;
        }
        assert_eq!(last, 0.0);
        assert!(from > 0.0);
        // The right foot, stance with the CoP 0.08 m ahead of its ankle: the law.
        assert!((flex.angles_rad()[1] - t.linear_angle_rad(0.08)).abs() < 1e-12);
    }
}
