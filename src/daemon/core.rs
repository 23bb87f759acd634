//! The daemon's pure core: one control tick as a function of the tick index, the wake-up stamp
//! and the inputs received since the last tick. It owns the walking controller, the input
//! policies ([`super::command`], [`super::state`]) and their watchdogs, picks the QP's initial
//! state (measured or model), decides when to replan, keeps the previous plan (shifted in
//! time) while replans fail and stops the robot if they keep failing, brings the robot to a
//! stop on request, and fills the outgoing [`WalkingReference`] in place after the CoP check
//! of [`super::guard`]. It reads no clock, does no I/O, and allocates nothing after
//! [`DaemonCore::new`].
//!
//! With `daemon.controller = "nmpc"` ([`DaemonCore::with_nmpc`], the submodule `nmpc`) the
//! NMPC of chapter 4 plans instead of the walking controller, around the same input policies,
//! watchdogs and last checks.
//!
//! The guard: when the capture point of the state the QP starts from leaves the one-step
//! capture region of the current support, when replans have failed for the whole horizon, or
//! when a reference fails the last check before publishing, the core enters
//! [`mode::FAULT`] with a [`fault_reason`]: it stops replanning and publishes the frozen
//! reference ([`CopGuard::freeze`], flag [`REFERENCE_FAULT`]) until a measured state stands
//! at rest with its capture point inside the feet for [`RECOVER_TICKS`] ticks, or a command
//! carries [`msg::COMMAND_RESET_FAULT`]; it then stands its controller up again at that state.
//!
//! Footstep plans and goal poses ([`super::plan_input`]): one that passes the message policy
//! is handed to the controller at the next tick, after the gait has advanced to it, unless the
//! core imposes a stop; taken, it drives the walk ([`msg::command_source`] `PLAN` or `GOAL`).
//! Its first replan settles it: solved, it is accepted and the velocity command gives way
//! (zeroed: the stream must ask again); infeasible, the controller restores what was in force
//! and it is refused (`UNWALKABLE`). A valid command
//! with [`msg::COMMAND_OVERRIDE_PLAN`] cancels the plan or goal in force; one without never
//! does. Every imposed stop (a stop request, a lost state, failing replans, the guard's fault,
//! and so its reset) drops the plan or goal; when the controller drops a finished plan the
//! source is the velocity command again.

mod nmpc;

use serde::Deserialize;

use super::settings::DaemonSettings;
use crate::controller::{LipmState, TrunkVelocity, WalkingController, initial_configuration};
use crate::fake_robot::TrackedSupport;
use crate::gait::SupportPhase;
use crate::geometry::{Pose2, Vec2};
use crate::msg::{
    self, REFERENCE_COMMAND_TIMEOUT, REFERENCE_COP_CORRECTED, REFERENCE_FAULT,
    REFERENCE_FAULT_STOP, REFERENCE_FELL_BACK, REFERENCE_FROM_MODEL, REFERENCE_PLAN_EXPIRED,
    REFERENCE_PLAN_STALE, REFERENCE_REACH_RELAXED, REFERENCE_REPLANNED, REFERENCE_STATE_LOST,
    REFERENCE_STOPPING, WalkingReference, error_code, fault_reason, mode,
};
use crate::qp::{QpError, QpSolver};
use crate::robot::{CommandLimits, CostWeights, Robot};

use super::command::{CommandCounters, CommandInput, CommandVerdict};
use super::guard::{CAPTURE_TOLERANCE_M, CopGuard};
use super::plan_input::{PlanCounters, PlanInput, PlanVerdict, Request, RequestKind};
use crate::msg::convert::RejectionCode;
use crate::msg::{command_source, plan_rejection};

/// Consecutive ticks a measured state must stand at rest on the feet before the guard's fault
/// ends (0.1 s at 5 ms).
pub const RECOVER_TICKS: u32 = 20;
/// A standing robot whose CoM moves slower than this, planned and (with measured feedback)
/// measured, has settled: a requested stop is complete ([`DaemonCore::stopped`]), m/s. At the
/// first standing reference of a stop from 0.3 m/s the CoM still moves 54-59 mm/s sideways.
pub const SETTLED_SPEED_M_S: f64 = 0.005;
use super::state::{StateCounters, StateInput, StateLimits, StateVerdict, VelocityUnfilter, carry};

/// Where the QP's initial state comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Feedback {
    /// Position and velocity from the newest estimated CoM state on `com_state`, the
    /// acceleration (the CoP, the plan's input) from the plan; the internal model until a
    /// state arrives.
    #[default]
    Measured,
    /// The controller's own plan, ignoring the estimate (open loop, as in the thesis'
    /// simulations).
    Model,
}

/// What the core needs to know beyond the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoreSettings {
    /// State feedback.
    pub feedback: Feedback,
    /// Replan at every control tick (true) or at every MPC sample (false).
    pub replan_every_tick: bool,
    /// Cost weights.
    pub weights: CostWeights,
    /// A state stamped farther than this from the tick's wake-up (before or after) is
    /// rejected, and an accepted one older than this is not used (the plan's own state is),
    /// e.g. while the robot side restarts. Stamps of both processes are `CLOCK_MONOTONIC` of
    /// the same machine, ns.
    pub state_stale_ns: u64,
    /// With measured feedback, no accepted state for this long stops the robot, ns.
    pub state_timeout_ns: u64,
    /// A state farther than this from the model's prediction is rejected, m.
    pub state_max_jump_m: f64,
    /// No valid command for this long stops the robot, ns.
    pub command_timeout_ns: u64,
    /// A command stamped farther than this from the tick it is received at (before or
    /// after) is rejected, ns.
    pub command_stale_ns: u64,
    /// Replans failing for this long stop the robot, ns.
    pub qp_fault_stop_ns: u64,
    /// Range and rate limits of the velocity command.
    pub command_limits: CommandLimits,
    /// The tracker's CoP lag the published CoP leads by, s (`daemon.tracker_cop_lag_s`).
    pub tracker_cop_lag_s: f64,
    /// The weight of the robot estimator's velocity filter the daemon undoes
    /// (`daemon.state_velocity_filter`, [`VelocityUnfilter`]).
    pub state_velocity_filter: f64,
}

impl CoreSettings {
    /// The settings of `[daemon]` with `robot`'s weights and command limits.
    pub fn from_config(d: &DaemonSettings, robot: &Robot) -> Self {
        Self {
            feedback: d.feedback,
            replan_every_tick: d.replan_every_tick,
            weights: robot.weights,
            state_stale_ns: d.state_stale_ms * 1_000_000,
            state_timeout_ns: d.state_timeout_ms * 1_000_000,
            state_max_jump_m: d.state_max_jump_m,
            command_timeout_ns: d.command_timeout_ms * 1_000_000,
            command_stale_ns: d.command_stale_ms * 1_000_000,
            qp_fault_stop_ns: d.qp_fault_stop_ms * 1_000_000,
            command_limits: robot.command_limits,
            tracker_cop_lag_s: d.tracker_cop_lag_s,
            state_velocity_filter: d.state_velocity_filter,
        }
    }

    /// The defaults of `config/walkgen.toml` for `robot`.
    pub fn defaults(robot: &Robot) -> Self {
        Self::from_config(&DaemonSettings::default(), robot)
    }
}

/// Inputs handed to [`DaemonCore::tick`] directly (the daemon's cycle offers every received
/// sample with [`DaemonCore::offer_command`] and [`DaemonCore::offer_state`] instead and
/// passes none here).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickInputs {
    /// A velocity command, offered as from publisher 0.
    pub command: Option<msg::VelocityCommand>,
    /// A CoM state, offered as from publisher 0.
    pub state: Option<msg::ComState>,
}

/// Counters the status topic reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CoreCounters {
    /// Ticks run.
    pub ticks: u64,
    /// Replans done.
    pub replans: u64,
    /// Replans whose QP failed.
    pub qp_failures: u64,
    /// Replans solved by the fallback solver.
    pub fallbacks: u64,
    /// Replans whose QP with the CoM reachability rows was infeasible and that were made
    /// without them ([`REFERENCE_REACH_RELAXED`]).
    pub reachability_relaxed: u64,
    /// Stops that took one step more because their final step would have stood with the
    /// capture point outside the feet ([`WalkingController::stops_extended`]).
    pub stops_extended: u64,
    /// Footsteps landed.
    pub steps: u64,
    /// References whose CoP was projected onto the support polygon before publishing.
    pub cop_corrections: u64,
    /// Times replans failed for `qp_fault_stop_ns` and the robot was stopped.
    pub fault_stops: u64,
    /// Times the guard entered [`mode::FAULT`].
    pub guard_faults: u64,
    /// References that failed the last check before publishing and were replaced by the
    /// frozen reference.
    pub references_rejected: u64,
    /// The command input's counters.
    pub commands: CommandCounters,
    /// The state input's counters.
    pub states: StateCounters,
    /// The plan input's counters.
    pub plans: PlanCounters,
}

/// What one tick did.
#[derive(Debug, Clone, PartialEq)]
pub struct TickReport {
    /// A QP was solved (or attempted) at this tick.
    pub replanned: bool,
    /// The QP error of this tick's replan, if it failed.
    pub qp_error: Option<QpError>,
}

/// The daemon's controller state between ticks.
#[derive(Debug)]
pub struct DaemonCore {
    ctrl: WalkingController,
    settings: CoreSettings,
    last_tick: Option<u64>,
    tick_s: f64,
    commands: CommandInput,
    states: StateInput,
    plans: PlanInput,
    /// What the robot walks by, a [`command_source`] value.
    source: u32,
    /// A plan or goal taken and not yet through its first replan: its kind and the command
    /// source before it.
    tentative: Option<(RequestKind, u32)>,
    unfilter: VelocityUnfilter,
    guard: CopGuard,
    stop_requested: bool,
    plan_stale: bool,
    /// Since when every replan has failed.
    failing_since_ns: Option<u64>,
    fault_stop: bool,
    counters: CoreCounters,
    last_error: u32,
    reference: WalkingReference,
    /// The guard's fault in force, a [`fault_reason`] value.
    fault: Option<u32>,
    /// The reason of the last fault ([`fault_reason::NONE`] before the first).
    fault_reason: u32,
    /// The reference published while in fault.
    frozen: WalkingReference,
    /// The last reference that passed the last check (or the frozen one, in fault).
    last_good: WalkingReference,
    /// Consecutive ticks of a measured state standing at rest during the fault.
    rest_ticks: u32,
    /// A valid command asked to leave the fault.
    reset_requested: bool,
    /// At the last tick the CoM moved slower than [`SETTLED_SPEED_M_S`], in the published
    /// reference and in the state the QP started from.
    settled: bool,
    /// With `daemon.controller = "nmpc"`: the NMPC that plans instead of the LMPC
    /// ([`DaemonCore::with_nmpc`]); the walking controller then only stands at the start.
    nmpc: Option<Box<crate::nmpc::TickedNmpc>>,
    /// The touchdown tick of the NMPC's step in flight, to count it when it lands.
    nmpc_land_tick: Option<u64>,
}

/// The [`error_code`] of a QP failure.
pub(crate) fn error_code_of(e: &QpError) -> u32 {
    match e {
        QpError::Infeasible { .. } => error_code::QP_INFEASIBLE,
        QpError::IterationLimit { .. } => error_code::QP_ITERATION_LIMIT,
        QpError::NonFinite { .. } => error_code::QP_NON_FINITE,
        _ => error_code::QP_SOLVER_FAILURE,
    }
}

impl DaemonCore {
    /// A core standing in the robot's half-sitting configuration.
    pub fn new(robot: &Robot, settings: CoreSettings) -> Self {
        Self::standing_at(robot, settings, None)
    }

    /// A core standing in half-sitting with the CoM at `com_xy_m` (the half-sitting CoM when
    /// `None`), feet placed around it along the world x axis: a daemon restarted next to a
    /// robot that stands where the previous one left it.
    pub fn standing_at(robot: &Robot, settings: CoreSettings, com_xy_m: Option<Vec2>) -> Self {
        let (mut com, left, right) = initial_configuration(robot);
        let shift = com_xy_m.map_or(Vec2::zeros(), |p| p - Vec2::new(com.x[0], com.y[0]));
        com.x[0] += shift.x;
        com.y[0] += shift.y;
        let moved = |f: Pose2| {
            Pose2::new(
                f.position_m.x + shift.x,
                f.position_m.y + shift.y,
                f.yaw_rad,
            )
        };
        let ctrl = WalkingController::new(robot, settings.weights, com, moved(left), moved(right));
        let mut standing = WalkingReference::zeroed();
        standing.fill(
            &ctrl.reference(0),
            ctrl.planned_footsteps(0, robot.timing.control_period_s),
        );
        Self {
            ctrl,
            settings,
            tick_s: robot.timing.control_period_s,
            last_tick: None,
            commands: CommandInput::new(
                settings.command_limits,
                settings.command_timeout_ns,
                settings.command_stale_ns,
            ),
            plans: PlanInput::new(settings.command_stale_ns),
            source: command_source::VELOCITY,
            tentative: None,
            states: StateInput::new(StateLimits {
                watch: settings.feedback == Feedback::Measured,
                stale_ns: settings.state_stale_ns,
                timeout_ns: settings.state_timeout_ns,
                max_jump_m: settings.state_max_jump_m,
            }),
            unfilter: VelocityUnfilter::new(settings.state_velocity_filter),
            guard: CopGuard::new(robot),
            stop_requested: false,
            plan_stale: false,
            failing_since_ns: None,
            fault_stop: false,
            counters: CoreCounters::default(),
            last_error: error_code::NONE,
            reference: WalkingReference::zeroed(),
            fault: None,
            fault_reason: fault_reason::NONE,
            frozen: standing,
            last_good: standing,
            rest_ticks: 0,
            reset_requested: false,
            settled: true,
            nmpc: None,
            nmpc_land_tick: None,
        }
    }

    /// The guard's fault in force, a [`fault_reason`] value (`None` outside [`mode::FAULT`]).
    pub fn fault(&self) -> Option<u32> {
        self.fault
    }

    /// The reason of the fault in force, or of the last one ([`fault_reason::NONE`] before
    /// the first): [`msg::DaemonStatus::fault_reason`].
    pub fn fault_reason(&self) -> u32 {
        self.fault_reason
    }

    /// Asks for a stop: from now on the command is zero; [`Self::stopped`] tells when the
    /// robot stands in double support.
    pub fn request_stop(&mut self) {
        self.stop_requested = true;
        self.drop_plan(plan_rejection::STOP_IN_FORCE);
    }

    /// Drops the plan or goal in force: the velocity command drives again. One taken at this
    /// tick and not yet through its first replan is refused for `why`.
    fn drop_plan(&mut self, why: u32) {
        if let Some((kind, _)) = self.tentative.take() {
            self.plans.count_rejected(kind, RejectionCode::of(why));
            self.last_error = kind.error_code();
        }
        self.ctrl.clear_footstep_plan();
        self.source = command_source::VELOCITY;
    }

    /// The velocity the last reference walks at, in the trunk frame: its mean CoM velocity
    /// over the sway rotated by the trunk yaw, and the trunk's yaw rate.
    fn walking_velocity(&self) -> TrunkVelocity {
        let r = &self.reference;
        let v = crate::geometry::rotate(
            Vec2::new(r.com_mean_velocity_m_s[0], r.com_mean_velocity_m_s[1]),
            -r.trunk_yaw_rad,
        );
        TrunkVelocity {
            vx_m_s: v.x,
            vy_m_s: v.y,
            wz_rad_s: r.trunk_yaw_rate_rad_s,
        }
    }

    /// What the robot walks by: a [`command_source`] value.
    pub fn command_source(&self) -> u32 {
        self.source
    }

    /// The reason of the last refused plan or goal ([`plan_rejection::NONE`] before the
    /// first) and the foothold at fault.
    pub fn plan_rejection(&self) -> RejectionCode {
        self.plans.last_rejection()
    }

    /// Which controller plans: the NMPC after [`Self::with_nmpc`], the LMPC otherwise.
    pub fn controller_kind(&self) -> super::settings::ControllerKind {
        match self.nmpc {
            Some(_) => super::settings::ControllerKind::Nmpc,
            None => super::settings::ControllerKind::Lmpc,
        }
    }

    /// The controller, to read the plan or goal in force and the feet.
    pub fn controller(&self) -> &WalkingController {
        &self.ctrl
    }

    /// True once a requested stop is complete: standing, feet aligned, no step planned, and
    /// the CoM settled: at the last tick its planned speed and, when the QP started from a
    /// measured state, its measured speed were below [`SETTLED_SPEED_M_S`].
    pub fn stopped(&self) -> bool {
        // A frozen posture after a fall is no completed stop: the daemon then exits on its
        // stop timeout, with a failure.
        self.fault.is_none() && self.stop_requested && self.is_standing() && self.settled
    }

    fn is_standing(&self) -> bool {
        match &self.nmpc {
            Some(n) => n.standing(),
            None => matches!(self.ctrl.phase(), SupportPhase::Standing),
        }
    }

    /// The command in force: clamped and ramped, zero while a stop is in force.
    pub fn command(&self) -> TrunkVelocity {
        self.commands.in_force()
    }

    /// True while something brings the robot to a stop: a stop request, a command or state
    /// timeout, or failing replans.
    fn stop_in_force(&self) -> bool {
        self.imposed_stop() || self.commands.timed_out()
    }

    /// True while the daemon itself stops the robot (the command is zeroed at once): a stop
    /// request, a lost state, or failing replans.
    fn imposed_stop(&self) -> bool {
        self.stop_requested || self.states.lost() || self.fault_stop || self.fault.is_some()
    }

    /// Counters so far.
    pub fn counters(&self) -> CoreCounters {
        CoreCounters {
            commands: self.commands.counters(),
            states: self.states.counters(),
            plans: self.plans.counters(),
            stops_extended: self.ctrl.stops_extended(),
            ..self.counters
        }
    }

    /// Takes one received velocity command from `publisher` (an iceoryx2 publisher id, or
    /// any number identifying the sender) at the tick woken at `now_ns`; see
    /// [`super::command`] for the policy.
    pub fn offer_command(
        &mut self,
        publisher: u128,
        c: &msg::VelocityCommand,
        now_ns: u64,
    ) -> CommandVerdict {
        let verdict = self.commands.offer(publisher, c, now_ns);
        match verdict {
            CommandVerdict::NonFinite => self.last_error = error_code::COMMAND_REJECTED,
            CommandVerdict::Stale => self.last_error = error_code::COMMAND_STALE,
            CommandVerdict::OutOfSequence => self.last_error = error_code::COMMAND_IGNORED,
            CommandVerdict::Clamped => self.last_error = error_code::COMMAND_CLAMPED,
            CommandVerdict::Accepted => {}
        }
        let valid = matches!(verdict, CommandVerdict::Accepted | CommandVerdict::Clamped);
        if valid && c.flags & msg::COMMAND_RESET_FAULT != 0 && self.fault.is_some() {
            self.reset_requested = true;
        }
        if valid && c.flags & msg::COMMAND_OVERRIDE_PLAN != 0 {
            // The override also cancels a plan or goal waiting for the tick.
            if let Some(kind) = self.plans.cancel_pending() {
                self.last_error = kind.error_code();
            }
            if self.ctrl.footstep_plan().is_some() {
                self.commands.resume_from(self.walking_velocity());
            }
            self.drop_plan(plan_rejection::SUPERSEDED);
        }
        verdict
    }

    /// Takes one received footstep plan from `publisher` at the tick woken at `now_ns`
    /// (before [`Self::tick`] of that tick); see [`super::plan_input`] for the policy. A plan
    /// that passes it goes to the controller in that tick, which may still refuse it
    /// ([`Self::plan_rejection`], the counters).
    pub fn offer_plan(
        &mut self,
        publisher: u128,
        m: &msg::FootstepPlan,
        now_ns: u64,
    ) -> PlanVerdict {
        let verdict = self.plans.offer_plan(publisher, m, now_ns);
        self.note_plan_verdict(verdict, RequestKind::Plan);
        verdict
    }

    /// Takes one received goal pose, as [`Self::offer_plan`] a plan.
    pub fn offer_goal(&mut self, publisher: u128, m: &msg::GoalPose, now_ns: u64) -> PlanVerdict {
        let verdict = self.plans.offer_goal(publisher, m, now_ns);
        self.note_plan_verdict(verdict, RequestKind::Goal);
        verdict
    }

    fn note_plan_verdict(&mut self, verdict: PlanVerdict, kind: RequestKind) {
        match verdict {
            PlanVerdict::Rejected(_) => self.last_error = kind.error_code(),
            PlanVerdict::Superseding { replaced } => self.last_error = replaced.error_code(),
            PlanVerdict::Pending => {}
        }
    }

    /// Hands the plan or goal waiting for this tick to the controller (the gait advanced to
    /// `tick`), unless the core imposes a stop.
    fn take_plan_request(&mut self, tick: u64) {
        let Some(request) = self.plans.take_pending() else {
            return;
        };
        let kind = request.kind();
        let outcome = if self.nmpc.is_some() {
            Err(RejectionCode::of(plan_rejection::CONTROLLER_UNSUPPORTED))
        } else if self.imposed_stop() {
            Err(RejectionCode::of(plan_rejection::STOP_IN_FORCE))
        } else {
            match request {
                Request::Plan(p) => self
                    .ctrl
                    .set_footstep_plan(&p.plan, p.frame, p.first_step)
                    .map_err(|e| RejectionCode::from(&e)),
                Request::Goal { pose, frame } => self
                    .ctrl
                    .set_goal(tick, pose, frame)
                    .map_err(|e| RejectionCode::from(&e)),
            }
        };
        match outcome {
            Ok(()) => {
                // Taken until its first replan says whether the LMPC can walk it
                // ([`Self::settle_plan_request`]); one taken before and not yet replanned
                // under is replaced unreplanned.
                let mut previous = self.source;
                if let Some((old, before)) = self.tentative.take() {
                    self.plans
                        .count_rejected(old, RejectionCode::of(plan_rejection::SUPERSEDED));
                    previous = before;
                }
                self.tentative = Some((kind, previous));
                self.source = kind.source();
            }
            Err(why) => {
                self.plans.count_rejected(kind, why);
                self.last_error = kind.error_code();
            }
        }
    }

    /// After a replan: the plan or goal taken before it is accepted (counted, the velocity
    /// command gives way), or, when its first QP failed, refused ([`plan_rejection::UNWALKABLE`]):
    /// the controller then restored what was in force before, and so is the command source.
    fn settle_plan_request(&mut self) {
        let late = self.ctrl.take_plan_rejection();
        let Some((kind, previous)) = self.tentative.take() else {
            return;
        };
        match late {
            Some(why) => {
                self.plans.count_rejected(kind, RejectionCode::from(&why));
                self.last_error = kind.error_code();
                self.source = previous;
            }
            None => {
                self.plans.count_accepted(kind);
                self.commands.yield_to_plan();
            }
        }
    }

    /// Takes one received CoM state from `publisher` (its iceoryx2 publisher id) at tick
    /// `tick` woken at `now_ns` (before [`Self::tick`] of that tick); see [`super::state`] for
    /// the policy.
    pub fn offer_state(
        &mut self,
        publisher: u128,
        s: &msg::ComState,
        tick: u64,
        now_ns: u64,
    ) -> StateVerdict {
        let s = &self.unfilter.apply(publisher, s);
        let model = self.model_state(tick);
        let carried = carry(s, now_ns, &model);
        // In fault the model is parked: any finite, fresh state is taken (the recovery check
        // needs the robot wherever it is).
        let in_fault = self.fault.is_some();
        let verdict = self.states.offer(s, now_ns, || {
            if in_fault {
                0.0
            } else {
                (carried.x[0] - model.x[0]).hypot(carried.y[0] - model.y[0])
            }
        });
        // A robot that says it fell is lost whatever the feedback mode and whatever else is
        // wrong with its state (a falling CoM is far from the model, an estimator may also
        // clear VALID): the walk stops, or the fault in force says why from now on.
        if s.flags & msg::COM_STATE_FALLEN != 0 && self.states.readable(s, now_ns) {
            match self.fault {
                None => self.enter_fault(fault_reason::ROBOT_FALLEN),
                Some(_) => {
                    self.fault = Some(fault_reason::ROBOT_FALLEN);
                    self.fault_reason = fault_reason::ROBOT_FALLEN;
                }
            }
        }
        match verdict {
            StateVerdict::NonFinite | StateVerdict::Invalid => {
                self.last_error = error_code::STATE_REJECTED
            }
            StateVerdict::Stale => self.last_error = error_code::STATE_STALE,
            StateVerdict::Jump => self.last_error = error_code::STATE_JUMP,
            StateVerdict::Accepted | StateVerdict::Reacquired => {}
        }
        verdict
    }

    /// Code of the last error ([`error_code`]).
    pub fn last_error(&self) -> u32 {
        self.last_error
    }

    /// The [`mode`] for the status topic: [`mode::WALKING`] while a plan or goal in force is
    /// walked, or a non-zero command without a stop in force.
    pub fn mode(&self) -> u32 {
        let walking = if self.ctrl.footstep_plan().is_some() {
            !self.imposed_stop()
        } else {
            self.command().is_walking() && !self.stop_in_force()
        };
        if self.fault.is_some() {
            mode::FAULT
        } else if self.plan_stale {
            mode::PLAN_STALE
        } else if self.is_standing() {
            mode::STANDING
        } else if walking {
            mode::WALKING
        } else {
            mode::STOPPING
        }
    }

    /// The reference of the last tick.
    pub fn reference(&self) -> &WalkingReference {
        &self.reference
    }

    /// Runs control tick `tick` woken at `stamp_ns`: takes `inputs` (on top of the samples
    /// offered since the last tick), runs the watchdogs, replans when due with `solver`,
    /// interpolates, checks the CoP, and fills [`Self::reference`] (its `seq` and `solve_us`
    /// are the caller's to set). Ticks must increase; ticks skipped since the last call only
    /// advance the gait.
    pub fn tick(
        &mut self,
        tick: u64,
        stamp_ns: u64,
        inputs: &TickInputs,
        solver: &mut dyn QpSolver,
    ) -> TickReport {
        self.counters.ticks += 1;
        if let Some(c) = inputs.command {
            self.offer_command(0, &c, stamp_ns);
        }
        if let Some(s) = inputs.state {
            self.offer_state(0, &s, tick, stamp_ns);
        }
        // Ticks skipped by an overrun still advance the gait, one by one, so that no lift-off
        // or touchdown is lost.
        // In fault the controller is parked: its gait does not advance.
        let first = self.last_tick.map_or(tick, |t| (t + 1).min(tick));
        let previous_tick = self.last_tick;
        if self.fault.is_none() && self.nmpc.is_none() {
            for t in first..=tick {
                if self.ctrl.advance(t).is_some() {
                    self.counters.steps += 1;
                }
            }
        }
        self.last_tick = Some(tick);

        // Watchdogs, then the command in force.
        let measured = self.settings.feedback == Feedback::Measured;
        if self.states.update(stamp_ns) {
            self.last_error = error_code::STATE_TIMEOUT;
        }
        if self.commands.update(stamp_ns, self.imposed_stop()) {
            self.last_error = error_code::COMMAND_TIMEOUT;
        }
        // An imposed stop drops the plan in force; otherwise a plan received since the last
        // tick is handed over now, on the gait as it stands at this tick.
        if self.imposed_stop() && self.source != command_source::VELOCITY {
            self.drop_plan(plan_rejection::STOP_IN_FORCE);
        }
        self.take_plan_request(tick);
        let mut report = TickReport {
            replanned: false,
            qp_error: None,
        };
        if self.nmpc.is_some() {
            return self.tick_nmpc(tick, stamp_ns, previous_tick);
        }
        // The guard's fault: frozen until the robot stands again or a reset.
        let mut resumed = false;
        if self.fault.is_some() {
            if !self.try_leave_fault(stamp_ns) {
                self.publish_frozen(tick, stamp_ns);
                return report;
            }
            resumed = true;
            // The controller stands again at this tick: its gait starts here.
            self.ctrl.advance(tick);
        }
        let command = self.commands.in_force();

        let mut flags = 0;
        let fresh = self.states.fresh(stamp_ns).filter(|_| measured);
        let (start, state_stamp_ns, state_seq) = match fresh {
            // Position and velocity are measured; the acceleration, that is the CoP (2.39),
            // is the plan's own input and stays continuous with it.
            Some(s) => (
                carry(&s, stamp_ns, &self.model_state(tick)),
                s.stamp_ns,
                s.seq,
            ),
            None => {
                flags |= REFERENCE_FROM_MODEL;
                (self.model_state(tick), 0, 0)
            }
        };
        // The capture point of the state the QP starts from, against the one-step capture
        // region of the current support: outside, no step can stop the robot.
        let support = TrackedSupport::from(self.ctrl.phase());
        let feet = [
            self.ctrl.foot_pose(crate::robot::Foot::Left),
            self.ctrl.foot_pose(crate::robot::Foot::Right),
        ];
        let margin_m = self.guard.capture_margin_m(support, feet, &start);
        if margin_m.is_nan() || margin_m < -CAPTURE_TOLERANCE_M {
            self.enter_fault(fault_reason::CAPTURE_POINT_UNREACHABLE);
            self.publish_frozen(tick, stamp_ns);
            return report;
        }
        // Every tick, or at each MPC sample, including one an overrun skipped.
        let per = self.ctrl.ticks_per_sample();
        if self.settings.replan_every_tick || (first..=tick).any(|t| t.is_multiple_of(per)) {
            report.replanned = true;
            self.counters.replans += 1;
            flags |= REFERENCE_REPLANNED;
            match self.ctrl.replan(tick, start, command, solver) {
                Ok(info) => {
                    self.plan_stale = false;
                    self.failing_since_ns = None;
                    if fresh.is_some() {
                        self.states.confirm();
                    }
                    if self.fault_stop && self.is_standing() {
                        self.fault_stop = false;
                    }
                    if info.fell_back {
                        self.counters.fallbacks += 1;
                        flags |= REFERENCE_FELL_BACK;
                    }
                    if info.reachability_relaxed {
                        self.counters.reachability_relaxed += 1;
                        flags |= REFERENCE_REACH_RELAXED;
                    }
                }
                Err(e) => {
                    // The previous plan stays in force, evaluated at later ticks: shifted in
                    // time, valid for its horizon.
                    self.plan_stale = true;
                    self.counters.qp_failures += 1;
                    self.last_error = error_code_of(&e);
                    let since_ns = *self.failing_since_ns.get_or_insert(stamp_ns);
                    if !self.fault_stop
                        && stamp_ns.saturating_sub(since_ns) >= self.settings.qp_fault_stop_ns
                    {
                        self.fault_stop = true;
                        self.counters.fault_stops += 1;
                        self.last_error = error_code::FAULT_STOP;
                    }
                    report.qp_error = Some(e);
                }
            }
            self.settle_plan_request();
        }
        if self.plan_stale {
            flags |= REFERENCE_PLAN_STALE;
            if self.ctrl.plan_expired(tick + 1) {
                // Replans failed for the whole horizon: no plan is left to walk on.
                self.enter_fault(fault_reason::REPLANS_FAILING);
                self.publish_frozen(tick, stamp_ns);
                self.reference.flags |= REFERENCE_PLAN_STALE | REFERENCE_PLAN_EXPIRED;
                return report;
            }
        }
        flags |= self.watchdog_flags();
        if self.fault_stop {
            flags |= REFERENCE_FAULT_STOP;
        }
        // The reference is the plan at the end of this tick: the state the tracker is to
        // reach by the next one (the plan at `tick` itself is where the robot already is).
        // A finished plan is dropped by the controller at its replan.
        if self.ctrl.footstep_plan().is_none() {
            self.source = command_source::VELOCITY;
        }
        let reference = self.ctrl.reference(tick + 1);
        let steps = self.ctrl.planned_footsteps(tick, self.tick_s);
        let out = &mut self.reference;
        out.fill(&reference, steps);
        if self.guard.enforce(out) {
            flags |= REFERENCE_COP_CORRECTED;
            self.counters.cop_corrections += 1;
            self.last_error = error_code::COP_CORRECTED;
        }
        // The CoP a lagging tracker must be commanded to realize the (checked) plan: it leads
        // the plan's, saturated at the support polygon as the tracker's is.
        let lag_s = self.settings.tracker_cop_lag_s;
        if lag_s > 0.0 {
            let planned = Vec2::new(out.cop_m[0], out.cop_m[1]);
            let led = reference.cop_leading_by(lag_s) - reference.cop_m;
            self.guard.clamp_cop(out, planned + led);
        }
        out.seq = 0;
        out.solve_us = 0.0;
        out.stamp_ns = stamp_ns;
        out.tick = tick;
        out.state_stamp_ns = state_stamp_ns;
        out.state_seq = state_seq;
        out.flags = flags;
        out.step_index = self.counters.steps as u32;
        let speed_m_s = |v: [f64; 2]| v[0].hypot(v[1]);
        let planned_m_s = speed_m_s([out.com_velocity_m_s[0], out.com_velocity_m_s[1]]);
        let measured_m_s = fresh.map_or(0.0, |_| speed_m_s([start.x[1], start.y[1]]));
        self.settled = planned_m_s.max(measured_m_s) < SETTLED_SPEED_M_S;
        // The last check: a non-finite or absurd reference is never published. The reference
        // restarts at the measured state on leaving a fault (no continuity check then).
        let previous = previous_tick
            .filter(|_| !resumed)
            .map(|t| (&self.last_good, tick.saturating_sub(t)));
        if self.guard.sane(&self.reference, previous) {
            self.last_good = self.reference;
        } else {
            self.counters.references_rejected += 1;
            self.enter_fault(fault_reason::STATE_DIVERGED);
            self.publish_frozen(tick, stamp_ns);
        }
        report
    }

    /// Enters the guard's fault for `reason`: freezes the last good reference.
    fn enter_fault(&mut self, reason: u32) {
        self.drop_plan(plan_rejection::STOP_IN_FORCE);
        self.fault = Some(reason);
        self.fault_reason = reason;
        self.counters.guard_faults += 1;
        self.last_error = error_code::GUARD_FAULT;
        self.rest_ticks = 0;
        self.reset_requested = false;
        self.frozen = self.guard.freeze(&self.last_good);
    }

    /// The reference flags of the stop request and the input watchdogs.
    fn watchdog_flags(&self) -> u32 {
        let mut flags = 0;
        for (on, bit) in [
            (self.stop_requested, REFERENCE_STOPPING),
            (self.commands.timed_out(), REFERENCE_COMMAND_TIMEOUT),
            (self.states.lost(), REFERENCE_STATE_LOST),
        ] {
            if on {
                flags |= bit;
            }
        }
        flags
    }

    /// Publishes the frozen reference at `tick`.
    fn publish_frozen(&mut self, tick: u64, stamp_ns: u64) {
        let flags = REFERENCE_FAULT | self.watchdog_flags();
        let out = &mut self.reference;
        *out = self.frozen;
        out.stamp_ns = stamp_ns;
        out.tick = tick;
        out.state_stamp_ns = 0;
        out.state_seq = 0;
        out.seq = 0;
        out.solve_us = 0.0;
        out.flags = flags;
        out.step_index = self.counters.steps as u32;
        // The frozen reference is at rest.
        self.settled = true;
        self.last_good = self.frozen;
    }

    /// Leaves the fault when a reset was asked for or a measured state has stood at rest on
    /// the frozen feet for [`RECOVER_TICKS`] ticks: stands the controller up again there.
    fn try_leave_fault(&mut self, stamp_ns: u64) -> bool {
        let f = &self.frozen;
        let pose = |r: &msg::FootReference| Pose2::new(r.position_m[0], r.position_m[1], r.yaw_rad);
        let feet = [pose(&f.left_foot), pose(&f.right_foot)];
        // A robot that still says it has fallen is not standing, wherever its CoM is.
        let up = |s: &msg::ComState| s.flags & msg::COM_STATE_FALLEN == 0;
        let measured = self.states.fresh(stamp_ns).filter(up).map(|s| LipmState {
            x: [s.position_m[0], s.velocity_m_s[0], s.acceleration_m_s2[0]].into(),
            y: [s.position_m[1], s.velocity_m_s[1], s.acceleration_m_s2[1]].into(),
        });
        match measured {
            Some(com) if self.guard.standing(feet, &com) => self.rest_ticks += 1,
            _ => self.rest_ticks = 0,
        }
        // A reset is refused while the robot still says it has fallen.
        let fallen = self
            .states
            .fresh(stamp_ns)
            .is_some_and(|s| s.flags & msg::COM_STATE_FALLEN != 0);
        let reset = std::mem::take(&mut self.reset_requested) && !fallen;
        if !reset && self.rest_ticks < RECOVER_TICKS {
            return false;
        }
        let at = measured.map_or([f.com_position_m[0], f.com_position_m[1]], |c| {
            [c.x[0], c.y[0]]
        });
        self.ctrl
            .reset_standing(LipmState::at_rest(at[0], at[1]), feet[0], feet[1]);
        if let Some(n) = self.nmpc.as_mut() {
            // The NMPC stands again at the state's height too (the frozen one without it).
            let z = self
                .states
                .fresh(stamp_ns)
                .filter(up)
                .map_or(f.com_position_m[2], |s| s.position_m[2]);
            n.restart_standing(crate::nmpc::Standing {
                left_m: feet[0].position_m,
                right_m: feet[1].position_m,
                com_m: nalgebra::Vector3::new(at[0], at[1], z),
            });
        }
        self.fault = None;
        self.rest_ticks = 0;
        self.plan_stale = false;
        self.failing_since_ns = None;
        self.fault_stop = false;
        self.states.confirm();
        true
    }

    /// The CoM state the current plan predicts at `tick` (the initial state until a plan
    /// exists).
    fn model_state(&self, tick: u64) -> LipmState {
        match &self.nmpc {
            Some(n) => n.planned_com(),
            None => self.ctrl.planned_com(tick),
        }
    }
}
