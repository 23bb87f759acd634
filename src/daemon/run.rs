//! `walkgen daemon`: start-up (robot, solver, ports, real-time setup), the fixed-period loop
//! on an absolute grid (started by the clock or by the robot's state, `daemon.tick`), the
//! graceful stop on SIGINT/SIGTERM, and the report at exit. Logs are
//! written before and after the loop, never inside it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::WalkgenConfig;
use crate::ipc::{Ipc, Waking};
use crate::msg::fault_reason;
use crate::report::{self, PercentilesUs};
use crate::robot::Robot;
use crate::rt::{
    self, PeriodicSchedule, StateTickSchedule, TickTrigger, monotonic_now_ns, sleep_until_ns,
};

use crate::record::{RecorderReport, Session};

use super::command::CommandCounters;
use super::core::{CoreSettings, DaemonCore, Feedback};
use super::cycle::{DaemonCycle, DaemonPorts};
use super::fault_injection::{FaultySolver, QpFaults};
use super::settings::{ControllerKind, TickSource};
use super::signals;
use super::stages::StagesUs;
use super::state::StateCounters;

/// How long a starting daemon waits for the robot's CoM state to stand where the robot is.
const STATE_WAIT: std::time::Duration = std::time::Duration::from_millis(300);
/// With `daemon.tick = "state"`, how long the loop waits for a state to set its grid's phase:
/// longer than the 100 ms at which a fake robot without a daemon publishes.
const STATE_PHASE_WAIT: std::time::Duration = std::time::Duration::from_millis(150);

/// How the daemon ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DaemonExit {
    /// Stopped in double support after a signal, the CoM settled.
    Stopped,
    /// The stop did not complete within `daemon.stop_timeout_s`.
    StopTimedOut,
    /// The signal came while the robot said it had fallen (`fault_reason::ROBOT_FALLEN`):
    /// there is no walk to stop, so the daemon exits at once.
    RobotFallen,
}

/// The daemon's report (`--report FILE`, JSON), written at exit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DaemonReport {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks missed by overruns.
    pub overruns: u64,
    /// What started the ticks (`daemon.tick`): `"clock"` or `"state"`.
    pub tick: String,
    /// With `daemon.tick = "state"`: ticks run on the clock because no state arrived within
    /// half a period after their target (0 with `"clock"`).
    pub clock_fallback_ticks: u64,
    /// Replans.
    pub replans: u64,
    /// Failed replans.
    pub qp_failures: u64,
    /// Replans solved by the fallback solver.
    pub fallbacks: u64,
    /// Replans made without the CoM reachability rows, which left their QP infeasible.
    pub reachability_relaxed: u64,
    /// Stops that took one step more because their final step would have stood with the
    /// capture point outside the feet.
    #[serde(default)]
    pub stops_extended: u64,
    /// Velocity commands rejected, clamped, ignored, and command timeouts.
    pub commands: CommandCounters,
    /// CoM states rejected (non-finite, jump, stale) and state timeouts.
    pub states: StateCounters,
    /// References whose CoP was projected onto the support polygon.
    pub cop_corrections: u64,
    /// Stops caused by failing replans.
    pub fault_stops: u64,
    /// Footsteps landed.
    pub steps: u64,
    /// iceoryx2 send/receive failures.
    pub ipc_errors: u64,
    /// Wake-up lateness.
    pub tick_lateness_us: PercentilesUs,
    /// Whole-tick CPU time (read, replan, interpolate, publish).
    pub tick_time_us: PercentilesUs,
    /// QP solve time.
    pub solve_us: PercentilesUs,
    /// Wall time of each stage of the tick, and of the whole tick (its start to the status's
    /// end; preemption included).
    #[serde(default)]
    pub tick_stages_us: StagesUs,
    /// Real-time setup, one line per step.
    pub rt_setup: Vec<String>,
    /// `"stopped"`, `"stop-timed-out"` or `"robot-fallen"`.
    pub exit: String,
    /// The recording (`--record`), when on: segments, entries written and dropped.
    #[serde(default)]
    pub record: Option<RecorderReport>,
}

/// Where `walkgen daemon` records (`--record FILE` or `record.path`).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordRequest {
    /// The first segment's file.
    pub path: std::path::PathBuf,
    /// The configuration file the daemon read (attached to the recording).
    pub config_path: std::path::PathBuf,
}

/// Runs the daemon until a signal and the stop that follows; writes `report` if given, and
/// records into `record` if given. `qp_faults` makes a window of solves fail (the
/// fault-injection suite only).
pub fn run(
    config: &WalkgenConfig,
    report: Option<&Path>,
    qp_faults: Option<QpFaults>,
    record: Option<&RecordRequest>,
) -> Result<DaemonExit, String> {
    let robot = Robot::load(&config.robot).map_err(|e| e.to_string())?;
    let period_ms = robot.timing.control_period_s * 1e3;
    if (config.daemon.state_stale_ms as f64) < 2.0 * period_ms {
        return Err(format!(
            "key `daemon.state_stale_ms`: {} ms is shorter than two control periods of {} \
             ({period_ms} ms each): every measured state would be stale",
            config.daemon.state_stale_ms,
            config.robot.display()
        ));
    }
    let (variables, rows) = crate::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = config.daemon.solver.build(variables, rows);
    if let Some(faults) = qp_faults {
        tracing::warn!(
            from_solve = faults.from_solve,
            count = faults.count,
            kind = ?faults.kind,
            "fault injection: these QP solves will fail"
        );
        solver = Box::new(FaultySolver::new(solver, faults));
    }
    let d = &config.daemon;
    let settings = CoreSettings::from_config(d, &robot);
    let ipc = Ipc::join(&config.ipc, "walkgen-daemon").map_err(|e| e.to_string())?;
    let states = match config.daemon.tick {
        TickSource::Clock => Waking::Polled,
        TickSource::State => Waking::Notified,
    };
    let ports = DaemonPorts::open(&ipc, states).map_err(|e| e.to_string())?;
    // A restarted daemon starts standing where the robot is, not at the origin.
    let standing_at = match d.feedback {
        Feedback::Measured => ports.wait_for_state(STATE_WAIT),
        Feedback::Model => None,
    };
    match standing_at {
        Some(p) => tracing::info!(
            x_m = p.x,
            y_m = p.y,
            "the robot publishes its state: starting standing under its CoM"
        ),
        None => tracing::info!("no CoM state yet: starting standing in half-sitting at the origin"),
    }
    let mut core = DaemonCore::standing_at(&robot, settings, standing_at);
    if config.daemon.controller == ControllerKind::Nmpc {
        core = core.with_nmpc(&robot, config.nmpc)?;
        tracing::info!(
            horizon = config.nmpc.horizon,
            sampling_period_s = config.nmpc.sampling_period_s,
            sqp_iterations = config.nmpc.sqp_iterations,
            "the NMPC plans (daemon.controller = \"nmpc\"): footsteps from the velocity command"
        );
    }
    signals::install().map_err(|e| format!("cannot install the signal handlers: {e}"))?;
    let period_ns = (robot.timing.control_period_s * 1e9).round() as u64;
    let status_every = (config.daemon.status_period_ms * 1_000_000).div_ceil(period_ns);
    let mut cycle = DaemonCycle::new(core, solver, ports, status_every);
    let recorder = match record {
        Some(request) => {
            let mut session = Session::read(
                &request.config_path,
                &config.robot,
                config.daemon.solver,
                qp_faults.map(|f| f.to_string()),
                crate::msg::RobotDescription::of(&robot),
                period_ns,
            )?;
            session.standing_at_m = standing_at.map(|p| [p.x, p.y]);
            let (sink, handle) =
                crate::record::writer::start(&request.path, &config.record, session)?;
            cycle.record_into(sink, rows);
            tracing::info!(path = %request.path.display(), "recording");
            Some(handle)
        }
        None => None,
    };

    prefault_stack();
    let outcome = rt::apply(&config.rt);
    for warning in outcome.warnings() {
        tracing::warn!("real-time setup: {warning}");
    }
    cycle.set_rt_setup_bits(outcome.to_bits());
    cycle.set_robot_description(crate::msg::RobotDescription::of(&robot));
    tracing::info!(
        robot = %config.robot.display(),
        domain = %config.ipc.domain,
        service_prefix = %config.ipc.service_prefix,
        controller = ?config.daemon.controller,
        feedback = ?config.daemon.feedback,
        tick = ?config.daemon.tick,
        replan_every_tick = config.daemon.replan_every_tick,
        solver = ?config.daemon.solver,
        period_ms = period_ns as f64 * 1e-6,
        "walkgen daemon running"
    );

    let discarded = cycle.discard_queued_commands();
    if discarded > 0 {
        tracing::info!(discarded, "dropped the commands queued before the start");
    }
    let exit = match config.daemon.tick {
        TickSource::Clock => clock_loop(&mut cycle, period_ns, config.daemon.stop_timeout_s),
        TickSource::State => state_loop(&mut cycle, period_ns, config.daemon.stop_timeout_s),
    };

    let record_report = recorder.map(|r| r.finish());
    if let Some(r) = &record_report {
        match &r.error {
            None => tracing::info!(
                entries = r.entries,
                dropped = r.dropped,
                segments = r.segments.len(),
                bytes = r.bytes,
                "recording finished"
            ),
            Some(e) => tracing::error!(entries = r.entries, "recording failed: {e}"),
        }
    }
    let core = cycle.core().counters();
    let edge = cycle.counters();
    match exit {
        DaemonExit::Stopped => tracing::info!(
            ticks = core.ticks,
            overruns = edge.overruns,
            qp_failures = core.qp_failures,
            "stopped in double support"
        ),
        DaemonExit::StopTimedOut => tracing::error!(
            timeout_s = config.daemon.stop_timeout_s,
            "the robot did not come to a stop in time; exiting anyway"
        ),
        DaemonExit::RobotFallen => {
            tracing::error!("the robot has fallen (fault ROBOT_FALLEN): nothing to stop; exiting")
        }
    }
    if let Some(e) = cycle.last_qp_error() {
        tracing::warn!("last QP failure: {e}");
    }
    if let Some(path) = report {
        let t = cycle.timing();
        let report = DaemonReport {
            ticks: core.ticks,
            overruns: edge.overruns,
            tick: match config.daemon.tick {
                TickSource::Clock => "clock",
                TickSource::State => "state",
            }
            .into(),
            clock_fallback_ticks: edge.clock_fallback_ticks,
            replans: core.replans,
            qp_failures: core.qp_failures,
            fallbacks: core.fallbacks,
            reachability_relaxed: core.reachability_relaxed,
            stops_extended: core.stops_extended,
            commands: core.commands,
            states: core.states,
            cop_corrections: core.cop_corrections,
            fault_stops: core.fault_stops,
            steps: core.steps,
            ipc_errors: edge.ipc_errors,
            tick_lateness_us: PercentilesUs::of_histogram(&t.lateness),
            tick_time_us: PercentilesUs::of_histogram(&t.tick_time),
            solve_us: PercentilesUs::of_histogram(&t.solve),
            tick_stages_us: StagesUs::of(&t.stages),
            rt_setup: rt::RtStep::ALL
                .iter()
                .map(|&s| format!("{}: {:?}", s.name(), outcome.step(s)))
                .collect(),
            exit: match exit {
                DaemonExit::Stopped => "stopped",
                DaemonExit::StopTimedOut => "stop-timed-out",
                DaemonExit::RobotFallen => "robot-fallen",
            }
            .into(),
            record: record_report,
        };
        report::write_json(path, &report)?;
    }
    Ok(exit)
}

/// After a signal: run until the core reports the stop complete (standing, the CoM settled)
/// or `stop_timeout_s` passed, or at once when the robot has fallen. `stop_deadline_ns` is set
/// at the first tick after the signal.
fn stop_progress(
    cycle: &mut DaemonCycle,
    tick: u64,
    now_ns: u64,
    stop_timeout_s: f64,
    stop_deadline_ns: &mut Option<u64>,
) -> Option<DaemonExit> {
    if signals::stop_requested() && stop_deadline_ns.is_none() {
        cycle.request_stop(tick);
        *stop_deadline_ns = Some(now_ns + (stop_timeout_s * 1e9) as u64);
    }
    if cycle.core().stopped() {
        return Some(DaemonExit::Stopped);
    }
    if stop_deadline_ns.is_some() && cycle.core().fault() == Some(fault_reason::ROBOT_FALLEN) {
        return Some(DaemonExit::RobotFallen);
    }
    if stop_deadline_ns.is_some_and(|d| now_ns >= d) {
        return Some(DaemonExit::StopTimedOut);
    }
    None
}

/// `daemon.tick = "clock"`: sleep to the absolute target, run the tick, repeat, until
/// [`stop_progress`] ends it.
fn clock_loop(cycle: &mut DaemonCycle, period_ns: u64, stop_timeout_s: f64) -> DaemonExit {
    let period = std::num::NonZeroU64::new(period_ns).unwrap_or(std::num::NonZeroU64::MIN);
    let mut schedule = PeriodicSchedule::new(period, monotonic_now_ns() + period_ns);
    let mut stop_deadline_ns: Option<u64> = None;
    let mut cpu_clock = rt::thread_cpu_now_ns;
    loop {
        // An absolute sleep: EINTR is retried with the same target inside.
        let _ = sleep_until_ns(schedule.next_target_ns());
        let now_ns = monotonic_now_ns();
        let wake = schedule.on_wake(now_ns);
        cycle.run(&wake, now_ns, &mut cpu_clock);
        let tick = wake.tick_index;
        if let Some(exit) =
            stop_progress(cycle, tick, now_ns, stop_timeout_s, &mut stop_deadline_ns)
        {
            return exit;
        }
    }
}

/// `daemon.tick = "state"`: each tick runs when a `com_state` arrives inside its window, or on
/// the clock at the window's end (counted), on the absolute grid of [`StateTickSchedule`]. The
/// grid's phase is the arrival of the first state (waited for up to [`STATE_PHASE_WAIT`];
/// without one, one period from now), so that the robot's states arrive in the middle of
/// their windows.
fn state_loop(cycle: &mut DaemonCycle, period_ns: u64, stop_timeout_s: f64) -> DaemonExit {
    let period = std::num::NonZeroU64::new(period_ns).unwrap_or(std::num::NonZeroU64::MIN);
    cycle.forget_state_notifications();
    let wait_ns = STATE_PHASE_WAIT.as_nanos() as u64;
    let mut first_state = cycle.wait_for_state_until(monotonic_now_ns() + wait_ns);
    let start_ns = monotonic_now_ns();
    let first_target_ns = start_ns + if first_state { 0 } else { period_ns };
    let mut schedule = StateTickSchedule::new(period, first_target_ns);
    let mut stop_deadline_ns: Option<u64> = None;
    let mut cpu_clock = rt::thread_cpu_now_ns;
    loop {
        // The first state, already waited for, runs tick 0 at once.
        let arrived = std::mem::take(&mut first_state) || {
            let opens_ns = schedule.window_opens_ns();
            if monotonic_now_ns() < opens_ns {
                let _ = sleep_until_ns(opens_ns);
                // States that came before the window wait for the tick; they do not start it.
                cycle.forget_state_notifications();
            }
            cycle.wait_for_state_until(schedule.deadline_ns())
        };
        let now_ns = monotonic_now_ns();
        let woken = if arrived {
            schedule.on_state(now_ns)
        } else {
            Some(schedule.on_deadline(now_ns))
        };
        // `None`: only for a state before the window, which the sleep above rules out.
        let Some(woken) = woken else { continue };
        if woken.trigger == TickTrigger::Clock {
            cycle.count_clock_fallback();
        }
        cycle.run(&woken.wake, now_ns, &mut cpu_clock);
        let tick = woken.wake.tick_index;
        if let Some(exit) =
            stop_progress(cycle, tick, now_ns, stop_timeout_s, &mut stop_deadline_ns)
        {
            return exit;
        }
    }
}

/// Touches the stack the loop will use, so that its pages are mapped (and locked by
/// `mlockall`) before the first tick.
fn prefault_stack() {
    let mut buf = [0u8; 256 * 1024];
    for i in (0..buf.len()).step_by(4096) {
        // SAFETY: a volatile write inside a local array, to keep the touch from being
        // optimized away.
        unsafe { std::ptr::write_volatile(&mut buf[i], 1) };
    }
    std::hint::black_box(&buf);
}
