//! `summary.json` of `walkgen demo`: every key of `walkgen sim`'s summary, computed from what
//! the tracker side received, plus the figures of the live run.

use serde::Serialize;

use crate::daemon::DaemonReport;
use crate::daemon::Feedback;
use crate::fake_robot::process::FakeRobotReport;
use crate::report::PercentilesUs as Timing;
use crate::robot::Robot;
use crate::sim::summary::{Summary, shown};
use crate::sim::{Scenario, SimResult};

use super::recorder::Recorder;

/// Contents of the demo's `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoSummary {
    /// The keys of `walkgen sim`'s summary (`qp_failures` and `fallbacks` as the daemon
    /// counted them; `qp_failure_details` is empty, the daemon logs them).
    #[serde(flatten)]
    pub base: Summary,
    /// The fake robot's capture point left its one-step capture region.
    pub fallen: bool,
    /// CoP references outside the real sole plus unreachable touchdowns, as the fake robot
    /// counted them.
    pub violations: u64,
    /// Pushes the fake robot applied.
    pub pushes: u64,
    /// The fake robot's view: from publishing a state to receiving the reference computed
    /// from it (with `daemon.tick = "clock"` it includes the wait for the daemon's next
    /// tick), µs; `null` with
    /// `daemon.feedback = "model"`, where no reference is computed from a state.
    pub ipc_latency_us: Option<Timing>,
    /// From the daemon's tick wake-up to the fake robot receiving that reference, µs.
    pub reference_delivery_us: Timing,
    /// Wake-up lateness of the daemon's ticks, µs.
    pub tick_lateness_us: Timing,
    /// Whole-tick CPU time of the daemon, µs.
    pub tick_time_us: Timing,
    /// Ticks the daemon missed (overruns).
    pub overruns: u64,
    /// What started the daemon's ticks (`daemon.tick`): `"clock"` or `"state"`.
    pub tick: String,
    /// With `daemon.tick = "state"`: ticks the daemon ran on the clock for want of a state.
    pub clock_fallback_ticks: u64,
    /// Ticks missing in the references the demo received.
    pub missing_reference_ticks: u64,
    /// The daemon's real-time setup.
    pub rt_setup: Vec<String>,
}

impl DemoSummary {
    /// Builds the summary of a demo run.
    pub fn new(
        scenario_name: &str,
        scenario: &Scenario,
        robot: &Robot,
        recorder: &Recorder,
        daemon: &DaemonReport,
        fake: &FakeRobotReport,
        feedback: Feedback,
    ) -> Self {
        let result = SimResult {
            rows: recorder.rows.clone(),
            footsteps: recorder.footsteps.clone(),
            planned_footholds: Vec::new(),
            steering_rejections: Vec::new(),
            horizon_means: Vec::new(),
            qp_failures: Vec::new(),
            solve_us: recorder.solve_us.clone(),
            planned_first_step: Vec::new(),
            fallbacks: daemon.fallbacks as usize,
            reachability_relaxed: daemon.reachability_relaxed as usize,
            min_cop_margin_m: recorder.min_cop_margin_m,
            min_capture_margin_m: fake.min_capture_margin_m,
            fell_at_s: fake.fell_at_s,
            weights: robot.weights,
        };
        let mut base = Summary::new(scenario_name, scenario.duration_s, "daemon", robot, &result);
        base.qp_failures = daemon.qp_failures as usize;
        base.solve_us = daemon.solve_us;
        Self {
            base,
            fallen: fake.fallen,
            violations: fake.violations,
            pushes: fake.pushes,
            ipc_latency_us: (feedback == Feedback::Measured).then_some(fake.ipc_latency_us),
            reference_delivery_us: fake.reference_delivery_us,
            tick_lateness_us: daemon.tick_lateness_us,
            tick_time_us: daemon.tick_time_us,
            overruns: daemon.overruns,
            tick: daemon.tick.clone(),
            clock_fallback_ticks: daemon.clock_fallback_ticks,
            missing_reference_ticks: recorder.missing_ticks,
            rt_setup: daemon.rt_setup.clone(),
        }
    }

    /// The line printed at the end of a demo.
    pub fn one_line(&self) -> String {
        let b = &self.base;
        format!(
            "demo: {} steps, final CoM ({:.3}, {:.3}) m, fallen {}, violations {}, QP failures {}, min CoP margin {:.4} m, ipc latency {}, tick lateness p50 {:.0} / p99 {:.0} / max {:.0} us, overruns {}, tick on the {} ({} on the clock)",
            b.steps,
            shown(b.final_state.com_m[0], 3),
            shown(b.final_state.com_m[1], 3),
            self.fallen,
            self.violations,
            b.qp_failures,
            shown(b.min_cop_margin_m, 4),
            self.ipc_latency_us.map_or(
                "n/a (no reference from a state: feedback = model)".to_string(),
                |l| format!("p50 {:.0} / p99 {:.0} / max {:.0} us", l.p50, l.p99, l.max)
            ),
            self.tick_lateness_us.p50,
            self.tick_lateness_us.p99,
            self.tick_lateness_us.max,
            self.overruns,
            self.tick,
            self.clock_fallback_ticks,
        )
    }
}
