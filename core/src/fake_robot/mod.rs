//! A fake robot standing in for HRP-2 and its whole-body tracker, pure like the controller:
//! time is a parameter, nothing is read or written, and a step allocates nothing. For each
//! [`TrackedReference`] it receives (one per control tick) it integrates its own linear
//! inverted pendulum over the tick, the actual CoP following the referenced one with a
//! first-order lag ([`FakeRobotSettings::cop_lag_s`]), and returns its state estimate: the
//! true CoM state plus seeded Gaussian noise. Pushes are instantaneous CoM velocity increments.
//!
//! It also checks what it is asked to do against its real geometry and counts violations in
//! [`FakeRobotStats`]:
//! - **CoP**: the referenced CoP must lie in the real support polygon (no safety margin): the
//!   stance sole at its referenced pose in single support, the convex hull of both soles in
//!   double support; tolerance [`COP_TOLERANCE_M`] (of [`crate::support`]).
//! - **Steps**: at each touchdown (single support ends), the landed ankle, expressed in the frame
//!   of the foot that carried the swing, must lie in the kinematic step polygon (tolerance
//!   [`STEP_TOLERANCE_M`]) and the angle between the feet within the robot's limit (tolerance
//!   [`STEP_YAW_TOLERANCE_RAD`]).
//! - **Fallen**: the robot has fallen once its (true) instantaneous capture point
//!   `xi = c + c'/omega` leaves the *one-step capture region*: the convex hull of the current
//!   support polygon and of every placement of the swing sole in the kinematic step polygon
//!   (in double support, of both feet's regions: either foot may step). The capture point
//!   obeys `xi' = omega (xi - p)`, so once it is outside a convex region that contains every
//!   CoP the robot can realize now and after its next step, it moves away from that region for
//!   ever: no single step, however fast, can stop the robot. (The capture point leaving the
//!   stance sole is not a fall: it does so at every step of normal dynamic walking.) The yaw of
//!   the swing foot relative to the stance foot (at most a few degrees) is ignored in the
//!   region. Tolerance [`CAPTURE_TOLERANCE_M`]; `fallen` is latched.

mod lipm;
mod noise;
mod reference;
mod settings;
mod support;

pub use reference::{TrackedReference, TrackedSupport};
pub use settings::{FakeRobotSettings, FakeRobotSettingsError, NoiseSettings};
pub use support::{StepCheck, SupportGeometry};

use crate::controller::LipmState;
use crate::geometry::{Pose2, Vec2};
use crate::robot::{Foot, Robot};
use crate::support::COP_TOLERANCE_M;

use lipm::LaggedLipm;
use noise::GaussianNoise;

/// How far outside the kinematic polygon a landed foot may be before it counts, metres.
pub const STEP_TOLERANCE_M: f64 = 1e-6;
/// How far beyond the feet-angle limit a landed foot may turn before it counts, radians.
pub const STEP_YAW_TOLERANCE_RAD: f64 = 1e-6;
/// How far outside the one-step capture region the capture point may be before the robot has
/// fallen, metres.
pub const CAPTURE_TOLERANCE_M: f64 = 1e-6;

/// What the robot's state estimator reports after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatedState {
    /// Time at the end of the step, seconds since the robot was built.
    pub time_s: f64,
    /// Estimated CoM state: true state plus noise.
    pub com: LipmState,
}

/// What went wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ViolationKind {
    /// The referenced CoP left the real support polygon.
    CopOutsideSupport {
        /// The referenced CoP, world frame, metres.
        cop_m: Vec2,
        /// Its signed distance to the support polygon (negative), metres.
        margin_m: f64,
    },
    /// A foot landed outside the kinematic step polygon or beyond the feet-angle limit.
    UnreachableStep {
        /// The foot that landed.
        foot: Foot,
        /// Where it landed relative to the support foot.
        check: StepCheck,
    },
    /// The capture point left the one-step capture region.
    Fallen {
        /// The true capture point, world frame, metres.
        capture_point_m: Vec2,
        /// Its signed distance to the capture region (negative), metres.
        margin_m: f64,
    },
}

/// A violation and when it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// Time of the reference at fault (start of its step), seconds.
    pub time_s: f64,
    /// What.
    pub kind: ViolationKind,
}

/// Counters of the checks since the robot was built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FakeRobotStats {
    /// Steps taken (references received).
    pub steps: u64,
    /// References whose CoP was outside the real support polygon.
    pub cop_violations: u64,
    /// Touchdowns seen.
    pub touchdowns: u64,
    /// Touchdowns outside the kinematic step polygon or the feet-angle limit.
    pub unreachable_steps: u64,
    /// True once the capture point has left the one-step capture region (latched).
    pub fallen: bool,
    /// When it did, on the fake robot's clock (seconds of references tracked).
    pub fell_at_s: Option<f64>,
    /// The first violation of any kind.
    pub first_violation: Option<Violation>,
    /// Smallest signed distance of a referenced CoP to its support polygon, metres.
    pub min_cop_margin_m: f64,
    /// Smallest signed distance of a landed foot to the step polygon, metres.
    pub min_step_margin_m: f64,
    /// Smallest signed distance of the capture point to the capture region, metres.
    pub min_capture_margin_m: f64,
}

impl FakeRobotStats {
    fn new() -> Self {
        Self {
            steps: 0,
            cop_violations: 0,
            touchdowns: 0,
            unreachable_steps: 0,
            fallen: false,
            fell_at_s: None,
            first_violation: None,
            min_cop_margin_m: f64::INFINITY,
            min_step_margin_m: f64::INFINITY,
            min_capture_margin_m: f64::INFINITY,
        }
    }

    fn record(&mut self, time_s: f64, kind: ViolationKind) {
        self.first_violation
            .get_or_insert(Violation { time_s, kind });
    }
}

/// The fake robot.
#[derive(Debug, Clone)]
pub struct FakeRobot {
    body: LaggedLipm,
    geometry: SupportGeometry,
    noise: NoiseSettings,
    rng: GaussianNoise,
    time_s: f64,
    previous_support: Option<TrackedSupport>,
    stats: FakeRobotStats,
    stabilizer_gain: f64,
    /// Capture point of the last reference (the target for now), metres.
    reference_capture_m: Option<Vec2>,
    /// The robot's control period, s.
    control_period_s: f64,
}

impl FakeRobot {
    /// A robot with the geometry and CoM height of `robot` in the CoM state `initial`.
    /// `settings` must have passed [`FakeRobotSettings::validate`].
    pub fn new(robot: &Robot, settings: FakeRobotSettings, initial: LipmState) -> Self {
        Self {
            body: LaggedLipm::new(robot.com_height_m, settings.cop_lag_s, &initial),
            geometry: SupportGeometry::new(robot),
            noise: settings.noise,
            rng: GaussianNoise::new(settings.seed),
            time_s: 0.0,
            previous_support: None,
            stats: FakeRobotStats::new(),
            stabilizer_gain: settings.stabilizer_gain,
            reference_capture_m: None,
            control_period_s: robot.timing.control_period_s,
        }
    }

    /// Adds `dv_m_s` (world frame) to the CoM velocity, at once.
    pub fn push(&mut self, dv_m_s: Vec2) {
        self.body.push(dv_m_s);
    }

    /// Checks `reference`, tracks it for `dt_s` and returns the state estimate at the end.
    pub fn step(&mut self, reference: &TrackedReference, dt_s: f64) -> EstimatedState {
        let t = self.time_s;
        let feet = [reference.left.pose, reference.right.pose];
        self.check_cop(t, reference, feet);
        self.check_touchdown(t, reference);
        let mut cop_m = reference.cop_m;
        // The last reference's capture point is the target for now only when no reference
        // was missed in between.
        if let Some(xi_ref) = self.reference_capture_m
            && self.stabilizer_gain > 0.0
            && dt_s <= 1.5 * self.control_period_s
        {
            cop_m += (self.body.capture_point_m() - xi_ref) * self.stabilizer_gain;
        }
        self.body.step(cop_m, dt_s);
        let omega = self.body.omega_s();
        self.reference_capture_m = reference
            .com
            .map(|c| Vec2::new(c.x[0] + c.x[1] / omega, c.y[0] + c.y[1] / omega));
        self.time_s += dt_s;
        self.stats.steps += 1;
        let xi = self.body.capture_point_m();
        let margin_m = self.geometry.capture_margin_m(reference.support, feet, xi);
        self.stats.min_capture_margin_m = self.stats.min_capture_margin_m.min(margin_m);
        if margin_m < -CAPTURE_TOLERANCE_M && !self.stats.fallen {
            self.stats.fallen = true;
            self.stats.fell_at_s = Some(self.time_s);
            let kind = ViolationKind::Fallen {
                capture_point_m: xi,
                margin_m,
            };
            self.stats.record(t, kind);
        }
        EstimatedState {
            time_s: self.time_s,
            com: self.measure(),
        }
    }

    fn check_cop(&mut self, t: f64, reference: &TrackedReference, feet: [Pose2; 2]) {
        let cop_m = reference.cop_m;
        let margin_m = self
            .geometry
            .support_margin_m(reference.support, feet, cop_m);
        self.stats.min_cop_margin_m = self.stats.min_cop_margin_m.min(margin_m);
        if margin_m < -COP_TOLERANCE_M {
            self.stats.cop_violations += 1;
            self.stats
                .record(t, ViolationKind::CopOutsideSupport { cop_m, margin_m });
        }
    }

    /// A touchdown is the end of a single support: the swing foot has landed.
    fn check_touchdown(&mut self, t: f64, reference: &TrackedReference) {
        let previous = self.previous_support.replace(reference.support);
        let Some(stance) = previous
            .filter(|p| *p != reference.support)
            .and_then(TrackedSupport::stance)
        else {
            return;
        };
        let foot = stance.other();
        let check = self.geometry.check_step(
            stance,
            &reference.foot_pose(stance),
            &reference.foot_pose(foot),
        );
        self.stats.touchdowns += 1;
        self.stats.min_step_margin_m = self.stats.min_step_margin_m.min(check.margin_m);
        if check.margin_m < -STEP_TOLERANCE_M || check.yaw_margin_rad < -STEP_YAW_TOLERANCE_RAD {
            self.stats.unreachable_steps += 1;
            self.stats
                .record(t, ViolationKind::UnreachableStep { foot, check });
        }
    }

    /// The true state plus noise, six normal draws per call.
    fn measure(&mut self) -> LipmState {
        let mut com = self.body.state();
        let n = self.noise;
        let stds = [
            n.position_std_m,
            n.velocity_std_m_s,
            n.acceleration_std_m_s2,
        ];
        for axis in [&mut com.x, &mut com.y] {
            for (value, std) in axis.iter_mut().zip(stds) {
                *value += std * self.rng.standard_normal();
            }
        }
        com
    }

    /// The true CoM state (no noise).
    pub fn true_state(&self) -> LipmState {
        self.body.state()
    }

    /// The actual CoP, world frame, metres.
    pub fn cop_m(&self) -> Vec2 {
        self.body.cop_m()
    }

    /// The true instantaneous capture point, world frame, metres.
    pub fn capture_point_m(&self) -> Vec2 {
        self.body.capture_point_m()
    }

    /// Time since the robot was built, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The counters of the checks.
    pub fn stats(&self) -> FakeRobotStats {
        self.stats
    }
}

#[cfg(test)]
mod tests;
