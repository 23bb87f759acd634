//! A fake robot standing in for HRP-2 and its whole-body tracker, pure like the controller:
//! time is a parameter, nothing is read or written, and a step allocates nothing. For each
//! [`TrackedReference`] it receives (one per control tick) it integrates its own linear
//! inverted pendulum over the tick and returns its state estimate. The plant is layered, each
//! layer switched by its settings ([`FakeRobotSettings`]; the default is the ideal plant,
//! [`FakeRobotSettings::realistic`] the tracker of a real HRP-2):
//! 1. **Stabilizer** ([`StabilizerSettings`]): the commanded CoP is the referenced one plus a
//!    PI(D) feedback on the error of the true capture point (DCM) to the referenced one,
//!    gains placed for the CoP lag.
//! 2. **CoP response**: the commanded CoP is clamped to the real support polygon
//!    ([`FakeRobotSettings::saturate_cop`]; the clamp is counted in
//!    [`FakeRobotStats::cop_saturations`]), then the actual CoP follows it with a first-order
//!    lag ([`FakeRobotSettings::cop_lag_s`]). The clamp acts on the command, before the lag
//!    (the tracker cannot command a CoP outside its feet), so the lag, which integrates the
//!    ramp of the clamped commands exactly (the matrix exponential of `lipm.rs`), keeps the
//!    actual CoP inside: the polygon is convex and the lagged CoP a convex combination of its
//!    start and of the commands.
//! 3. **Sensing**: the true state plus seeded Gaussian noise, the velocity low-pass filtered
//!    ([`FakeRobotSettings::velocity_filter`]), published
//!    [`FakeRobotSettings::estimate_delay_ticks`] ticks late. The acceleration is the
//!    pendulum's, `c'' = omega^2 (c - p)` with the actual CoP `p`.
//!
//! 4. **Body** ([`FakeRobotSettings::body`]): a point mass, or the multi-body robot of the
//!    URDF ([`WholeBody`], attached with [`FakeRobot::with_whole_body`]): its legs follow the
//!    reference's soles and its waist the true CoM, and the CoP their motion adds to the
//!    LIPM's (the multi-body gap, thesis App. C) acts on the CoM.
//!
//! Pushes are instantaneous CoM velocity increments.
//!
//! It also checks what it is asked to do against its real geometry and counts violations in
//! [`FakeRobotStats`]:
//! - **CoP**: the referenced CoP must lie in the real support polygon (no safety margin): the
//!   stance sole at its referenced pose in single support, the convex hull of both soles in
//!   double support; tolerance [`COP_TOLERANCE_M`] (of [`crate::support`]).
//! - **Realized CoP** (multi-body body only): the CoP the whole robot needs on the ground to
//!   realize the reference, its planned CoP plus the multi-body gap beyond the planner's CoP
//!   model (the whole gap for a point-mass plan; [`WholeBody`]), must lie in the same
//!   polygon, with the toe plate in place of the sole of a foot whose heel is lifted (a robot
//!   with toes, [`ToeFlexion`]); and the legs must realize every reference (reach and URDF joint limits),
//!   else the reference is *unrealizable*.
//! - **Steps**: at each touchdown (single support ends), the landed ankle, expressed in the frame
//!   of the foot that carried the swing, must lie in the kinematic step polygon (tolerance
//!   [`STEP_TOLERANCE_M`]) and the angle between the feet within the robot's limit (tolerance
//!   [`STEP_YAW_TOLERANCE_RAD`]).
//! - **Fallen**, by either criterion ([`FallReason`]), latched:
//!   - [`FallReason::CapturePoint`]: its (true) instantaneous capture point
//!     `xi = c + c'/omega` leaves the *one-step capture region*: the convex hull of the
//!     current support polygon and of every placement of the swing sole in the kinematic step
//!     polygon (in double support, of both feet's regions: either foot may step). The capture
//!     point obeys `xi' = omega (xi - p)`, so once it is outside a convex region that contains
//!     every CoP the robot can realize now and after its next step, it moves away from that
//!     region for ever: no single step, however fast, can stop the robot. (The capture point
//!     leaving the stance sole is not a fall: it does so at every step of normal dynamic
//!     walking.) The yaw of the swing foot relative to the stance foot (at most a few degrees)
//!     is ignored in the region. Tolerance [`CAPTURE_TOLERANCE_M`].
//!   - [`FallReason::CopHeldAtBorder`], hrpsys-base's emergency check: the actual CoP has been
//!     within [`FakeRobotSettings::cop_check_margin_m`] of the border of the support (or
//!     beyond it) while the commanded CoP was outside, for longer than
//!     [`FakeRobotSettings::cop_hold_fall_s`]: the feet are tipping.

mod lipm;
mod noise;
mod reference;
mod settings;
mod support;
mod toe_flexion;
mod whole_body;

pub use reference::{TrackedReference, TrackedSupport};
pub use settings::{
    FakeRobotSettings, FakeRobotSettingsError, MAX_ESTIMATE_DELAY_TICKS, NoiseSettings, PlantBody,
    StabilizerGains, StabilizerSettings,
};
pub use support::{StepCheck, SupportGeometry};
pub use toe_flexion::ToeFlexion;
pub use whole_body::{Followed, WholeBody};

use crate::controller::LipmState;
use crate::geometry::{Pose2, Vec2};
use crate::multibody::WaistError;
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
/// How long a robot falls after its fall criterion fires before it lies on the ground (a
/// 0.8 m pendulum leaving its feet takes about this long to reach the ground), seconds.
pub const FALL_TO_GROUND_S: f64 = 0.5;

/// What the robot's state estimator reports after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatedState {
    /// Time the estimate describes, seconds since the robot was built: the end of the step,
    /// or with a delay of `d` ticks the end of the step `d` steps before (0 for the initial
    /// state).
    pub time_s: f64,
    /// Estimated CoM state: true state plus noise, the velocity filtered.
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
    /// The actual CoP was held at the border of the support while the commanded one was
    /// outside, for longer than the set time.
    CopHeldAtBorder {
        /// The actual CoP, world frame, metres.
        cop_m: Vec2,
        /// The commanded CoP (reference plus stabilizer, before the saturation), metres.
        commanded_cop_m: Vec2,
        /// How long it has been held, seconds.
        held_s: f64,
    },
    /// The CoP the multi-body robot needs for the reference (planned plus gap) left the real
    /// support polygon.
    RealizedCopOutsideSupport {
        /// The realized CoP, world frame, metres.
        cop_m: Vec2,
        /// Its signed distance to the support polygon (negative), metres.
        margin_m: f64,
    },
    /// The legs cannot realize the reference (out of reach, or a joint beyond its limits).
    UnrealizableReference {
        /// Why.
        error: WaistError,
    },
    /// The capture point left the one-step capture region.
    Fallen {
        /// The true capture point, world frame, metres.
        capture_point_m: Vec2,
        /// Its signed distance to the capture region (negative), metres.
        margin_m: f64,
    },
}

/// Which fall criterion fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FallReason {
    /// The capture point left the one-step capture region.
    CapturePoint,
    /// The CoP was held at the border of the support while the commanded one was outside.
    CopHeldAtBorder,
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
    /// Ticks at which the commanded CoP was outside the real support polygon and was clamped
    /// to it (with [`FakeRobotSettings::saturate_cop`] only).
    pub cop_saturations: u64,
    /// True once a fall criterion has fired (latched).
    pub fallen: bool,
    /// Which criterion fired first.
    pub fall_reason: Option<FallReason>,
    /// The fall itself (its time and details), whatever violation came before it.
    pub fall: Option<Violation>,
    /// When it did, on the fake robot's clock (seconds of references tracked).
    pub fell_at_s: Option<f64>,
    /// The first violation of any kind.
    pub first_violation: Option<Violation>,
    /// References whose realized CoP (planned plus the multi-body gap beyond the planner's
    /// model, [`WholeBody::model_gap_m`]) was outside the real support polygon (multi-body
    /// body only).
    pub realized_cop_violations: u64,
    /// References the legs could not realize (multi-body body only).
    pub unrealizable_references: u64,
    /// The first of them: the time of its reference (start of its step), seconds, and why.
    pub first_unrealizable: Option<(f64, WaistError)>,
    /// Largest multi-body gap, metres (0 for a point mass).
    pub max_gap_m: f64,
    /// Smallest signed distance of a realized CoP to its support polygon, metres (infinite
    /// for a point mass).
    pub min_realized_cop_margin_m: f64,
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
            cop_saturations: 0,
            fallen: false,
            fall_reason: None,
            fall: None,
            fell_at_s: None,
            first_violation: None,
            realized_cop_violations: 0,
            unrealizable_references: 0,
            first_unrealizable: None,
            max_gap_m: 0.0,
            min_realized_cop_margin_m: f64::INFINITY,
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
    settings: FakeRobotSettings,
    /// The stabilizer's gains, computed once.
    gains: StabilizerGains,
    /// The stabilizer's forgotten integral of the DCM error, metre-seconds.
    integral_m_s: Vec2,
    /// Capture point of the last reference (the target for now), metres.
    reference_capture_m: Option<Vec2>,
    /// The robot's control period, s.
    control_period_s: f64,
    /// How long the actual CoP has been held at the border with the command outside, s.
    held_at_border_s: f64,
    /// The filtered velocity of the estimate, m/s.
    filtered_velocity_m_s: Vec2,
    /// The last estimates (time, state), a ring indexed by the number written.
    history: [(f64, LipmState); HISTORY],
    /// Estimates written into `history` (the initial state is the first).
    written: usize,
    /// The multi-body layer, when attached.
    whole_body: Option<WholeBody>,
    /// Fallen and on the ground: at rest where it lies, tracking nothing.
    on_the_ground: bool,
    /// The length of the previous step, s (the interval the multi-body layer differences over).
    previous_dt_s: f64,
}

/// Entries of the estimate delay ring.
const HISTORY: usize = MAX_ESTIMATE_DELAY_TICKS as usize + 1;

impl FakeRobot {
    /// A robot with the geometry and CoM height of `robot` in the CoM state `initial`.
    /// `settings` must have passed [`FakeRobotSettings::validate`].
    pub fn new(robot: &Robot, settings: FakeRobotSettings, initial: LipmState) -> Self {
        let body = LaggedLipm::new(robot.com_height_m, settings.cop_lag_s, &initial);
        let gains = settings.stabilizer.gains(body.omega_s());
        Self {
            body,
            geometry: SupportGeometry::new(robot),
            noise: settings.noise,
            rng: GaussianNoise::new(settings.seed),
            time_s: 0.0,
            previous_support: None,
            stats: FakeRobotStats::new(),
            settings,
            gains,
            integral_m_s: Vec2::zeros(),
            reference_capture_m: None,
            control_period_s: robot.timing.control_period_s,
            previous_dt_s: robot.timing.control_period_s,
            held_at_border_s: 0.0,
            filtered_velocity_m_s: Vec2::new(initial.x[1], initial.y[1]),
            history: [(0.0, initial); HISTORY],
            written: 1,
            whole_body: None,
            on_the_ground: false,
        }
    }

    /// The same robot with the multi-body body `whole_body` (the one of
    /// [`PlantBody::MultiBody`]): from its first step the legs follow the references and the
    /// multi-body gap acts on the CoM.
    pub fn with_whole_body(mut self, whole_body: WholeBody) -> Self {
        self.whole_body = Some(whole_body);
        self
    }

    /// The multi-body layer, when attached (its joint positions and torques).
    pub fn whole_body(&self) -> Option<&WholeBody> {
        self.whole_body.as_ref()
    }

    /// The gains of the stabilizer in force (zero when it is off).
    pub fn stabilizer_gains(&self) -> StabilizerGains {
        self.gains
    }

    /// Adds `dv_m_s` (world frame) to the CoM velocity, at once (nothing once it lies on the
    /// ground).
    pub fn push(&mut self, dv_m_s: Vec2) {
        if self.on_the_ground {
            return;
        }
        self.body.push(dv_m_s);
        if let Some(whole_body) = self.whole_body.as_mut().filter(|_| dv_m_s != Vec2::zeros()) {
            whole_body.pushed();
        }
    }

    /// The next [`FakeRobot::step`] is not given the reference one period after the previous
    /// one (the same again, none newer having come, or a later one): the multi-body layer does
    /// not take the soles' stop or jump for an acceleration.
    pub fn reference_held(&mut self) {
        if let Some(whole_body) = self.whole_body.as_mut() {
            whole_body.reference_held();
        }
    }

    /// Checks `reference`, tracks it for `dt_s` and returns the state estimate at the end (or,
    /// with a delay, the one of [`FakeRobotSettings::estimate_delay_ticks`] steps before).
    /// A fallen robot goes on falling for [`FALL_TO_GROUND_S`], then lies where it is: it
    /// tracks nothing and its CoM stays at rest.
    pub fn step(&mut self, reference: &TrackedReference, dt_s: f64) -> EstimatedState {
        self.hit_the_ground();
        if self.on_the_ground {
            self.time_s += dt_s;
            self.stats.steps += 1;
            return self.sense();
        }
        let t = self.time_s;
        let feet = [reference.left.pose, reference.right.pose];
        self.check_cop(t, reference, feet);
        self.check_touchdown(t, reference);
        self.follow_whole_body(t, reference, feet);
        self.previous_dt_s = dt_s;
        let commanded_m = reference.cop_m + self.stabilizer(reference, dt_s);
        let commanded_margin_m =
            self.geometry
                .support_margin_m(reference.support, feet, commanded_m);
        let commanded_outside = commanded_margin_m < -COP_TOLERANCE_M;
        let mut target_m = commanded_m;
        if self.settings.saturate_cop {
            let polygon = self.geometry.support_polygon(reference.support, feet);
            target_m = polygon.closest_point(commanded_m);
            // After a support change the actual CoP and the start of the ramp may be outside
            // the new polygon: carried into it (the lifted foot carries nothing).
            let cop = polygon.closest_point(self.body.cop_m());
            let start = polygon.closest_point(self.body.cop_reference_m());
            self.body.set_cops(cop, start);
            if commanded_outside {
                self.stats.cop_saturations += 1;
            }
        }
        if let Some(z) = reference.com_z {
            // The planned vertical motion: the pendulum of (3.5).
            self.body.set_omega2(z.omega2_s2());
        }
        self.body.step(target_m, dt_s);
        let omega = self.body.omega_s();
        self.reference_capture_m = reference.com.map(|c| c.capture_point_m(omega));
        self.time_s += dt_s;
        self.stats.steps += 1;
        self.check_cop_held(t, reference, feet, commanded_m, commanded_outside, dt_s);
        let xi = self.body.capture_point_m();
        let margin_m = self.geometry.capture_margin_m(reference.support, feet, xi);
        self.stats.min_capture_margin_m = self.stats.min_capture_margin_m.min(margin_m);
        if margin_m < -CAPTURE_TOLERANCE_M {
            let kind = ViolationKind::Fallen {
                capture_point_m: xi,
                margin_m,
            };
            self.fall(t, FallReason::CapturePoint, kind);
        }
        self.sense()
    }

    /// The multi-body layer's step: the legs realize the true CoM and the reference's soles,
    /// the gap goes to the pendulum, and the CoP the reference needs on the ground is checked.
    fn follow_whole_body(&mut self, t: f64, reference: &TrackedReference, feet: [Pose2; 2]) {
        let Some(whole_body) = self.whole_body.as_mut() else {
            return;
        };
        let com = self.body.state();
        let com_m = Vec2::new(com.x[0], com.y[0]);
        match whole_body.follow(com_m, reference, self.previous_dt_s) {
            Followed::Unrealizable(error) => {
                self.stats.unrealizable_references += 1;
                self.stats.first_unrealizable.get_or_insert((t, error));
                self.stats
                    .record(t, ViolationKind::UnrealizableReference { error });
            }
            Followed::Realized(_) => {}
        }
        let gap_m = whole_body.gap_m();
        self.body.set_gap(gap_m);
        self.stats.max_gap_m = self.stats.max_gap_m.max(gap_m.norm());
        // The planned CoP holds the planner's model of the legs: add what it misses.
        // A lifted heel stands on its toe plate alone.
        let cop_m = reference.cop_m + whole_body.model_gap_m();
        let lifted = whole_body.heels_lifted();
        let margin_m = self
            .geometry
            .standing_margin_m(reference.support, feet, lifted, cop_m);
        self.stats.min_realized_cop_margin_m = self.stats.min_realized_cop_margin_m.min(margin_m);
        if margin_m < -COP_TOLERANCE_M {
            self.stats.realized_cop_violations += 1;
            self.stats.record(
                t,
                ViolationKind::RealizedCopOutsideSupport { cop_m, margin_m },
            );
        }
    }

    /// The stabilizer's correction of the referenced CoP for this step (zero when it is off,
    /// before the first reference with a CoM, and after a missed reference: the last
    /// reference's capture point is the target for now only when none was missed).
    fn stabilizer(&mut self, reference: &TrackedReference, dt_s: f64) -> Vec2 {
        let Some(xi_ref) = self.reference_capture_m else {
            return Vec2::zeros();
        };
        if self.gains.is_zero() || dt_s > 1.5 * self.control_period_s {
            return Vec2::zeros();
        }
        let g = self.gains;
        let omega = self.body.omega_s();
        let error_m = self.body.capture_point_m() - xi_ref;
        // The forgotten integral I' = e - I / T_i, exact for the error held over the step.
        let t_i = self.settings.stabilizer.integral_time_s;
        let decay = (-dt_s / t_i).exp();
        self.integral_m_s = self.integral_m_s * decay + error_m * (t_i * (1.0 - decay));
        // The DCM error's rate from the pendulum, with the actual (measured) CoP.
        let rate_m_s = (error_m - (self.body.cop_m() - reference.cop_m)) * omega;
        error_m * g.k_zp + self.integral_m_s * g.k_zi + rate_m_s * g.k_zd
    }

    /// The emergency fall criterion: the actual CoP held at the border while the commanded one
    /// is outside, for longer than the set time.
    fn check_cop_held(
        &mut self,
        t: f64,
        reference: &TrackedReference,
        feet: [Pose2; 2],
        commanded_m: Vec2,
        commanded_outside: bool,
        dt_s: f64,
    ) {
        let hold_s = self.settings.cop_hold_fall_s;
        if hold_s <= 0.0 {
            return;
        }
        let cop_m = self.body.cop_m();
        let at_border = self
            .geometry
            .support_margin_m(reference.support, feet, cop_m)
            < self.settings.cop_check_margin_m;
        if !(commanded_outside && at_border) {
            self.held_at_border_s = 0.0;
            return;
        }
        self.held_at_border_s += dt_s;
        // The held time is a sum of steps: 1e-9 s absorbs its rounding.
        if self.held_at_border_s > hold_s + 1e-9 {
            let kind = ViolationKind::CopHeldAtBorder {
                cop_m,
                commanded_cop_m: commanded_m,
                held_s: self.held_at_border_s,
            };
            self.fall(t, FallReason::CopHeldAtBorder, kind);
        }
    }

    /// Latches a fall (the first criterion to fire is kept).
    fn fall(&mut self, t: f64, reason: FallReason, kind: ViolationKind) {
        if self.stats.fallen {
            return;
        }
        self.stats.fallen = true;
        self.stats.fall_reason = Some(reason);
        self.stats.fell_at_s = Some(self.time_s);
        self.stats.fall = Some(Violation { time_s: t, kind });
        self.stats.record(t, kind);
    }

    /// [`FALL_TO_GROUND_S`] after a fall the body comes to rest on the ground (the time is a
    /// sum of steps: 1e-9 s absorbs its rounding).
    fn hit_the_ground(&mut self) {
        let fell = self.stats.fell_at_s;
        if !self.on_the_ground && fell.is_some_and(|t| self.time_s - t >= FALL_TO_GROUND_S - 1e-9) {
            self.body.lie_down();
            self.on_the_ground = true;
        }
    }

    /// The estimate of this step: noise, the velocity filter, then the delay.
    fn sense(&mut self) -> EstimatedState {
        let mut com = self.measure();
        let a = self.settings.velocity_filter;
        if a > 0.0 {
            let v = Vec2::new(com.x[1], com.y[1]);
            self.filtered_velocity_m_s = self.filtered_velocity_m_s * a + v * (1.0 - a);
            com.x[1] = self.filtered_velocity_m_s.x;
            com.y[1] = self.filtered_velocity_m_s.y;
        }
        self.history[self.written % HISTORY] = (self.time_s, com);
        self.written += 1;
        let delay = self.settings.estimate_delay_ticks as usize;
        let (time_s, com) = self.history[(self.written - 1).saturating_sub(delay) % HISTORY];
        EstimatedState { time_s, com }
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
mod layer_tests;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod whole_body_tests;
