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
//! already past the toe joint, a jump; and in closed loop the reference's CoP is no smooth
//! signal: each replan starts from the measured state, whose acceleration holds the legs'
//! CoP gap, so the referenced CoP can swing across the whole toe within a sample (measured on
//! the multi-body plant at 0.1 m/s: from 0.06 to 0.135 m and back to -0.02 m ahead of the
//! ankle in 0.1 s, the target from 0 to 45 degrees and back). A heel that followed it would
//! accelerate the leg and the waist hard enough for their realized CoP to leave the soles
//! (measured: 1.3 m off the plan, hip-pitch torques of 400 N m, and (3.18) 10 to 40 times
//! that of the same walk without toes), and through the gap the heel's motion feeds back into
//! the next replan's CoP. The toe is a compliant joint (3.10) with a motor's limits, so the
//! angle the plant takes follows the target as a critically damped second-order system
//! (backward Euler at the control period, no overshoot) of natural frequency
//! [`TOE_OMEGA_RAD_S`], its rate bounded by the toe joint's URDF speed limit
//! ([`Toes::max_rate_rad_s`]) and its acceleration by [`TOE_MAX_ACCELERATION_RAD_S2`]:
//! - `omega = 20 rad/s` makes the angle lag the target by `2 / omega`, one LMPC sample
//!   (0.1 s): the toe follows the CoP the LMPC plans sample by sample ((3.12) holds at the toe
//!   sample), not the tick-to-tick swings of its closed-loop reference;
//! - the acceleration bound keeps the heel's back (0.14 m behind the toe joint) below
//!   `40 x 0.14 = 5.6 m/s^2`, of the order of the swing foot's (a rest-to-rest quintic over
//!   0.7 s peaks at `5.77 d / T^2`, 3.5 m/s^2 for a 0.3 m step, 8.2 m/s^2 for 0.7 m);
//! - the URDF of `robots/hrp2-toes.urdf` gives the toe joint 4 rad/s.

use std::f64::consts::PI;

use crate::geometry::rotate;
use crate::robot::{Foot, Robot, Toes};

use super::{TrackedReference, TrackedSupport};

/// Natural frequency of the compliant toe's response to its target angle, rad/s (module doc):
/// a lag of `2 / omega`, one LMPC sample of 0.1 s.
pub const TOE_OMEGA_RAD_S: f64 = 20.0;

/// The largest angular acceleration of the toe joint, rad/s^2 (module doc: the heel's back
/// accelerates no more than a swing foot does).
pub const TOE_MAX_ACCELERATION_RAD_S2: f64 = 40.0;

/// A toe angle above which the heel is lifted, radians: its back (0.14 m behind the toe
/// joint) 1.4 mm off the ground, the foot on its toe plate alone.
pub const HEEL_LIFTED_RAD: f64 = 0.01;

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

    /// Whether each heel `[left, right]` is lifted (its angle above `HEEL_LIFTED_RAD`, 0.01 rad).
    pub fn heels_lifted(&self) -> [bool; 2] {
        self.angle_rad.map(|a| a > HEEL_LIFTED_RAD)
    }

    /// The rates `[left, right]` of the angles of the last reference, rad/s.
    pub fn rates_rad_s(&self) -> [f64; 2] {
        self.rate_rad_s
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
            self.respond(i);
        }
        self.angle_rad
    }

    /// One control period of foot `i`'s angle towards its target: the backward Euler step of
    /// `phi'' = w^2 (target - phi) - 2 w phi'`, its rate change bounded by the largest
    /// acceleration and its rate by the joint's speed limit; the joint stops at the ends of
    /// its travel (flat, or the largest angle).
    fn respond(&mut self, i: usize) {
        let (w, dt) = (TOE_OMEGA_RAD_S, self.control_period_s);
        let previous = self.rate_rad_s[i];
        let step = dt * TOE_MAX_ACCELERATION_RAD_S2;
        let max_rate = self.toes.max_rate_rad_s;
        let rate = ((previous + dt * w * w * (self.target_rad[i] - self.angle_rad[i]))
            / (1.0 + 2.0 * w * dt + w * w * dt * dt))
            .clamp(previous - step, previous + step)
            .clamp(-max_rate, max_rate);
        let angle = self.angle_rad[i] + dt * rate;
        let max_angle = self.toes.max_angle_rad;
        self.rate_rad_s[i] = if (0.0..=max_angle).contains(&angle) {
            rate
        } else {
            0.0
        };
        self.angle_rad[i] = angle.clamp(0.0, max_angle);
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
            max_rate_rad_s: 4.0,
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
        // The plant's angle follows the target, within 1e-6 rad in 1 s.
        let mut last = 0.0;
        for _ in 0..200 {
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

    /// A CoP that swings across the toe within a sample (the closed loop's reference, module
    /// doc) moves the target by up to 45 degrees per tick; the heel follows no faster than the
    /// joint's speed limit, with no acceleration beyond the bound, and settles on the law.
    #[test]
    fn the_heel_lifts_no_faster_than_the_joint_allows() {
        let t = toes();
        let dt = 0.005;
        let mut flex = ToeFlexion::new(t, 10, dt);
        let (mut rate, mut peak_rate) = (0.0_f64, 0.0_f64);
        for k in 0..400 {
            // 0.1 s swings between the ankle and the toe's front, then the front held.
            let x = if k < 200 && (k / 10) % 2 == 1 {
                0.30
            } else {
                0.435
            };
            flex.push(&reference(x, TrackedSupport::SingleLeft));
            let r = flex.rates_rad_s()[0];
            assert!(
                (r - rate).abs() <= TOE_MAX_ACCELERATION_RAD_S2 * dt + 1e-12,
                "{k}: {rate} -> {r}"
            );
            assert!(r.abs() <= t.max_rate_rad_s + 1e-12, "{k}: {r}");
            (rate, peak_rate) = (r, peak_rate.max(r.abs()));
        }
        assert!(peak_rate > 0.4 * t.max_rate_rad_s, "{peak_rate}");
        let settled = flex.angles_rad()[0];
        assert!((settled - t.max_angle_rad).abs() < 1e-6, "{settled}");
    }
}
