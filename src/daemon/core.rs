//! The daemon's pure core: one control tick as a function of the tick index, the wake-up stamp
//! and the newest inputs. It owns the walking controller, picks the QP's initial state
//! (measured or model), decides when to replan, brings the robot to a stop on request, and
//! fills the outgoing [`WalkingReference`] in place. It reads no clock, does no I/O, and
//! allocates nothing after [`DaemonCore::new`].

use serde::Deserialize;

use crate::controller::{ComState, VelocityCommand, WalkingController};
use crate::gait::SupportPhase;
use crate::msg::{
    self, REFERENCE_FELL_BACK, REFERENCE_FROM_MODEL, REFERENCE_PLAN_STALE, REFERENCE_REPLANNED,
    REFERENCE_STOPPING, WalkingReference, error_code, mode,
};
use crate::qp::{QpError, QpSolver};
use crate::robot::{CostWeights, Robot};
use crate::sim::runner::initial_configuration;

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
    /// A measured state stamped more than this before the tick's wake-up is not used (the
    /// plan's own state is), e.g. while the robot side restarts. Stamps of both processes are
    /// `CLOCK_MONOTONIC` of the same machine.
    pub state_stale_ns: u64,
}

/// The inputs of one tick: the newest message of each topic received since the last tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickInputs {
    /// The newest velocity command, if one arrived.
    pub command: Option<msg::VelocityCommand>,
    /// The newest CoM state, if one arrived.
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
    /// Commands or states rejected (non-finite fields).
    pub rejected_inputs: u64,
    /// Footsteps landed.
    pub steps: u64,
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
    com_height_m: f64,
    last_tick: Option<u64>,
    tick_s: f64,
    command: VelocityCommand,
    state: Option<msg::ComState>,
    stop_requested: bool,
    plan_stale: bool,
    counters: CoreCounters,
    last_error: u32,
    reference: WalkingReference,
}

fn finite_command(c: &msg::VelocityCommand) -> bool {
    c.vx_m_s.is_finite() && c.vy_m_s.is_finite() && c.wz_rad_s.is_finite()
}

fn finite_state(s: &msg::ComState) -> bool {
    s.position_m
        .iter()
        .chain(&s.velocity_m_s)
        .chain(&s.acceleration_m_s2)
        .all(|v| v.is_finite())
}

fn error_code_of(e: &QpError) -> u32 {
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
        let (com, left, right) = initial_configuration(robot);
        Self {
            ctrl: WalkingController::new(robot, settings.weights, com, left, right),
            settings,
            com_height_m: robot.com_height_m,
            tick_s: robot.timing.control_period_s,
            last_tick: None,
            command: VelocityCommand::default(),
            state: None,
            stop_requested: false,
            plan_stale: false,
            counters: CoreCounters::default(),
            last_error: error_code::NONE,
            reference: WalkingReference::zeroed(),
        }
    }

    /// Asks for a stop: from now on the command is zero; [`Self::stopped`] tells when the robot
    /// stands in double support.
    pub fn request_stop(&mut self) {
        self.stop_requested = true;
    }

    /// True once a requested stop is complete: standing, feet aligned, no step planned.
    pub fn stopped(&self) -> bool {
        self.stop_requested && self.is_standing()
    }

    fn is_standing(&self) -> bool {
        matches!(self.ctrl.phase(), SupportPhase::Standing)
    }

    /// The command in force (zero after a stop request).
    pub fn command(&self) -> VelocityCommand {
        if self.stop_requested {
            VelocityCommand::default()
        } else {
            self.command
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> CoreCounters {
        self.counters
    }

    /// Code of the last error ([`error_code`]).
    pub fn last_error(&self) -> u32 {
        self.last_error
    }

    /// The [`mode`] for the status topic.
    pub fn mode(&self) -> u32 {
        if self.plan_stale {
            mode::FAULT
        } else if self.is_standing() {
            mode::STANDING
        } else if self.command().is_walking() {
            mode::WALKING
        } else {
            mode::STOPPING
        }
    }

    /// The reference of the last tick.
    pub fn reference(&self) -> &WalkingReference {
        &self.reference
    }

    /// Runs control tick `tick` woken at `stamp_ns`: takes the inputs, replans when due with
    /// `solver`, interpolates, and fills [`Self::reference`] (its `seq` and `solve_us` are the caller's to set).
    /// Ticks must increase; ticks skipped since the last call only advance the gait.
    pub fn tick(
        &mut self,
        tick: u64,
        stamp_ns: u64,
        inputs: &TickInputs,
        solver: &mut dyn QpSolver,
    ) -> TickReport {
        self.counters.ticks += 1;
        if let Some(c) = inputs.command {
            if finite_command(&c) {
                self.command = c.command();
            } else {
                self.counters.rejected_inputs += 1;
                self.last_error = error_code::COMMAND_REJECTED;
            }
        }
        if let Some(s) = inputs.state {
            if finite_state(&s) {
                self.state = Some(s);
            } else {
                self.counters.rejected_inputs += 1;
                self.last_error = error_code::STATE_REJECTED;
            }
        }
        // Ticks skipped by an overrun still advance the gait, one by one, so that no lift-off
        // or touchdown is lost.
        let first = self.last_tick.map_or(tick, |t| (t + 1).min(tick));
        for t in first..=tick {
            if self.ctrl.advance(t).is_some() {
                self.counters.steps += 1;
            }
        }
        self.last_tick = Some(tick);
        let mut flags = 0;
        let fresh = self
            .state
            .filter(|s| stamp_ns.saturating_sub(s.stamp_ns) <= self.settings.state_stale_ns);
        let (start, state_stamp_ns, state_seq) = match (self.settings.feedback, fresh) {
            (Feedback::Measured, Some(s)) => {
                // Position and velocity are measured; the acceleration, that is the CoP (2.39),
                // is the plan's own input and stays continuous with it. The state is carried
                // from the time it is valid at (its stamp) to this tick's, along that
                // acceleration: a late or missing sample costs an extrapolation, not a jump.
                let mut measured = s.horizontal();
                let model = self.model_state(tick);
                let age_s = stamp_ns.saturating_sub(s.stamp_ns) as f64 * 1e-9;
                for (axis, plan) in [(&mut measured.x, &model.x), (&mut measured.y, &model.y)] {
                    let a = plan[2];
                    axis[0] += axis[1] * age_s + 0.5 * a * age_s * age_s;
                    axis[1] += a * age_s;
                    axis[2] = a;
                }
                (measured, s.stamp_ns, s.seq)
            }
            _ => {
                flags |= REFERENCE_FROM_MODEL;
                (self.model_state(tick), 0, 0)
            }
        };
        let mut report = TickReport {
            replanned: false,
            qp_error: None,
        };
        // Every tick, or at each MPC sample, including one an overrun skipped.
        let per = self.ctrl.ticks_per_sample();
        if self.settings.replan_every_tick || (first..=tick).any(|t| t.is_multiple_of(per)) {
            report.replanned = true;
            self.counters.replans += 1;
            flags |= REFERENCE_REPLANNED;
            match self.ctrl.replan(tick, start, self.command(), solver) {
                Ok(info) => {
                    self.plan_stale = false;
                    if info.fell_back {
                        self.counters.fallbacks += 1;
                        flags |= REFERENCE_FELL_BACK;
                    }
                }
                Err(e) => {
                    self.plan_stale = true;
                    self.counters.qp_failures += 1;
                    self.last_error = error_code_of(&e);
                    report.qp_error = Some(e);
                }
            }
        }
        if self.plan_stale {
            flags |= REFERENCE_PLAN_STALE;
        }
        if self.stop_requested {
            flags |= REFERENCE_STOPPING;
        }
        // The reference is the plan at the end of this tick: the state the tracker is to
        // reach by the next one (the plan at `tick` itself is where the robot already is).
        let reference = self.ctrl.reference(tick + 1);
        let steps = self.ctrl.planned_footsteps(tick, self.tick_s);
        let out = &mut self.reference;
        out.fill(&reference, self.com_height_m, steps);
        out.seq = 0;
        out.solve_us = 0.0;
        out.stamp_ns = stamp_ns;
        out.tick = tick;
        out.state_stamp_ns = state_stamp_ns;
        out.state_seq = state_seq;
        out.flags = flags;
        out.step_index = self.counters.steps as u32;
        report
    }

    /// The CoM state the current plan predicts at `tick` (the initial state until a plan
    /// exists).
    fn model_state(&self, tick: u64) -> ComState {
        self.ctrl.planned_com(tick)
    }
}
