//! `[daemon]` of the configuration file: the settings of the pattern generator process and
//! their validation (each error names its dotted key).

use serde::Deserialize;

use crate::qp::SolverKind;

use super::core::Feedback;

/// What starts a tick of the daemon (`daemon.tick`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TickSource {
    /// The daemon's own absolute 5 ms clock: a state waits for the next tick (up to a period).
    #[default]
    Clock,
    /// The arrival of a `com_state`, on the same absolute grid (at most one tick per period,
    /// `rt::StateTickSchedule`); without a state within half a period after a tick's target
    /// (1.5 periods after the previous tick) the tick runs on the clock and is counted
    /// (`clock_fallback_ticks`). For a robot whose tracker's cycle is the clock.
    State,
}

/// Which controller plans the walk (`daemon.controller`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The LMPC of chapter 2 (footsteps chosen by its QP, `[model]` and `[vertical]` of the
    /// robot file).
    #[default]
    Lmpc,
    /// The 3D NMPC of chapter 4 with the settings of `[nmpc]`, on footsteps given by the
    /// fixed rule of `walkgen_core::nmpc::cadence` (docs/processes.md).
    Nmpc,
}

/// `[daemon]`: the pattern generator process.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DaemonSettings {
    /// The controller: `"lmpc"` or `"nmpc"`.
    pub controller: ControllerKind,
    /// Where the QP's initial state comes from: `"measured"` or `"model"`.
    pub feedback: Feedback,
    /// What starts a tick: `"clock"` or `"state"`.
    pub tick: TickSource,
    /// Replan at every 5 ms tick (true) or at every 100 ms MPC sample (false).
    pub replan_every_tick: bool,
    /// QP solver: `"active-set"` or `"clarabel"`.
    pub solver: SolverKind,
    /// Period of the `status` topic, ms.
    pub status_period_ms: u64,
    /// A measured CoM state older than this is not used; the QP starts from the plan's own
    /// state until a fresh one arrives (the robot side restarting, a lost sample), ms.
    pub state_stale_ms: u64,
    /// Upper bound on the graceful stop after SIGINT/SIGTERM, s; past it the daemon exits
    /// anyway (with status 1).
    pub stop_timeout_s: f64,
    /// Without a valid command for this long after one asking to move, the robot is brought
    /// to a stop (it stands in double support); walking resumes with the next valid command,
    /// ms. Silence after a zero command (a teleop that ended) is no timeout.
    pub command_timeout_ms: u64,
    /// A velocity command stamped farther than this from the tick that receives it (before
    /// or after) is rejected as stale, ms: a command sent long ago must not win a tick.
    pub command_stale_ms: u64,
    /// With `feedback = "measured"`: without a valid CoM state for this long the robot is
    /// brought to a stop, ms. States are then taken whatever their distance to the model (it
    /// has drifted meanwhile) until a replan from one succeeds.
    pub state_timeout_ms: u64,
    /// A CoM state farther than this from the model's prediction (position, horizontal) is
    /// rejected, m.
    pub state_max_jump_m: f64,
    /// When every replan has failed for this long (the previous plan, shifted in time, is
    /// published meanwhile), the robot is brought to a stop; ms, below the horizon.
    pub qp_fault_stop_ms: u64,
    /// Time constant of the first-order lag with which the robot's tracker realizes the
    /// commanded CoP (its ZMP response), s; the published CoP leads the planned one by it
    /// (`controller::Reference::cop_leading_by`), clamped to the support polygon, so that the
    /// lagging tracker realizes the plan. 0: the CoP is published as planned (a tracker that
    /// realizes it at once: the ideal fake robot).
    pub tracker_cop_lag_s: f64,
    /// The weight `a` of the low-pass filter `v = a v_prev + (1 - a) v_new` that the robot's
    /// estimator applies to the CoM velocity of `com_state` once per tick, in [0, 1): the
    /// daemon undoes it before using the state (`daemon::state::VelocityUnfilter`). 0: the
    /// velocity is taken as published.
    pub state_velocity_filter: f64,
}

impl Default for DaemonSettings {
    fn default() -> Self {
        Self {
            controller: ControllerKind::Lmpc,
            feedback: Feedback::Measured,
            tick: TickSource::Clock,
            replan_every_tick: true,
            solver: SolverKind::ActiveSet,
            status_period_ms: 100,
            state_stale_ms: 20,
            stop_timeout_s: 10.0,
            command_timeout_ms: 500,
            command_stale_ms: 100,
            state_timeout_ms: 200,
            state_max_jump_m: 0.05,
            qp_fault_stop_ms: 200,
            tracker_cop_lag_s: 0.0,
            state_velocity_filter: 0.0,
        }
    }
}

impl DaemonSettings {
    /// Checks every range; on failure says which dotted key (`daemon.*`) is wrong and why.
    pub fn validate(&self) -> Result<(), String> {
        let invalid = |key: &str, reason: String| Err(format!("key `{key}`: {reason}"));
        let d = self;
        if !(1..=10_000).contains(&d.status_period_ms) {
            return invalid(
                "daemon.status_period_ms",
                format!("must be in [1, 10000] ms, got {}", d.status_period_ms),
            );
        }
        if !(1..=10_000).contains(&d.state_stale_ms) {
            return invalid(
                "daemon.state_stale_ms",
                format!("must be in [1, 10000] ms, got {}", d.state_stale_ms),
            );
        }
        if !d.stop_timeout_s.is_finite() || !(1.0..=600.0).contains(&d.stop_timeout_s) {
            return invalid(
                "daemon.stop_timeout_s",
                format!(
                    "must be in [1, 600] s (a stop takes a few steps), got {}",
                    d.stop_timeout_s
                ),
            );
        }
        if !(10..=60_000).contains(&d.command_timeout_ms) {
            return invalid(
                "daemon.command_timeout_ms",
                format!("must be in [10, 60000] ms, got {}", d.command_timeout_ms),
            );
        }
        if !(10..=10_000).contains(&d.command_stale_ms) {
            return invalid(
                "daemon.command_stale_ms",
                format!("must be in [10, 10000] ms, got {}", d.command_stale_ms),
            );
        }
        if d.state_timeout_ms < d.state_stale_ms || d.state_timeout_ms > 10_000 {
            return invalid(
                "daemon.state_timeout_ms",
                format!(
                    "must be in [daemon.state_stale_ms ({}), 10000] ms, got {}",
                    d.state_stale_ms, d.state_timeout_ms
                ),
            );
        }
        if !d.state_max_jump_m.is_finite() || !(0.001..=1.0).contains(&d.state_max_jump_m) {
            return invalid(
                "daemon.state_max_jump_m",
                format!("must be in [0.001, 1] m, got {}", d.state_max_jump_m),
            );
        }
        if !(5..=1_000).contains(&d.qp_fault_stop_ms) {
            return invalid(
                "daemon.qp_fault_stop_ms",
                format!(
                    "must be in [5, 1000] ms (less than the horizon), got {}",
                    d.qp_fault_stop_ms
                ),
            );
        }
        if !self.tracker_cop_lag_s.is_finite() || !(0.0..=0.2).contains(&self.tracker_cop_lag_s) {
            return invalid(
                "daemon.tracker_cop_lag_s",
                format!("must be in [0, 0.2] s, got {}", self.tracker_cop_lag_s),
            );
        }
        let a = self.state_velocity_filter;
        if !a.is_finite() || !(0.0..0.99).contains(&a) {
            return invalid(
                "daemon.state_velocity_filter",
                format!("must be in [0, 0.99), got {a}"),
            );
        }
        Ok(())
    }
}
