//! One control tick with its I/O: pass every command, state, footstep plan and goal received
//! since the last tick through the core's input policies, run the [`DaemonCore`], publish the reference, keep the
//! timing statistics and publish the status when due. Everything here is preallocated and
//! nothing formats or waits (receiving and sending on iceoryx2 are non-blocking). The one allocation left is iceoryx2's: in 0.10 every
//! loaned sample allocates a small `Rc` for its shared state
//! (`port/details/chunk_mut_shared_state.rs`), freed when the sample is sent; see
//! `tests/alloc/daemon_alloc.rs`.

use crate::ipc::{Ipc, IpcError, Receiver, Sender, Topic, Waking};
use crate::msg::{self, DaemonStatus, MESSAGE_VERSION, WalkingReference, WindowStats};
use crate::qp::{QpError, QpProblem, QpSolver, SolveReport};
use crate::record::{Entry, QpStats, Received, RecordSink, TickRecord};
use crate::rt::{LatencyHistogram, Percentiles, STATUS_WINDOW_LEN, SlidingWindow, Wake};
use nalgebra::DVector;

use super::core::{DaemonCore, TickInputs};
use super::settings::ControllerKind;
use super::stages::{Laps, Stage, StageTiming};

/// The daemon's ports.
pub struct DaemonPorts {
    commands: Receiver<msg::VelocityCommand>,
    states: Receiver<msg::ComState>,
    plans: Receiver<msg::FootstepPlan>,
    goals: Receiver<msg::GoalPose>,
    references: Sender<WalkingReference>,
    status: Sender<DaemonStatus>,
    robot: Sender<msg::RobotDescription>,
}

impl DaemonPorts {
    /// Opens the seven topics of the daemon. The commands, plans and goals are polled (the
    /// daemon never waits for one); the states are too unless they start the ticks (`states`:
    /// [`Waking::Notified`] with `daemon.tick = "state"`).
    pub fn open(ipc: &Ipc, states: Waking) -> Result<Self, IpcError> {
        Ok(Self {
            commands: ipc.polled_receiver(Topic::CmdVel)?,
            plans: ipc.plan_receiver()?,
            goals: ipc.goal_receiver()?,
            states: match states {
                Waking::Notified => ipc.state_receiver()?,
                Waking::Polled => ipc.polled_receiver(Topic::ComState)?,
            },
            references: ipc.reference_sender()?,
            status: ipc.status_sender()?,
            robot: ipc.robot_sender()?,
        })
    }

    /// Drops the commands queued before the loop runs (a teleop started first, while the
    /// daemon waited for the robot's state): older than `daemon.command_stale_ms` by the first
    /// tick, they would be counted as rejected. Returns how many.
    pub fn discard_queued_commands(&self) -> usize {
        self.commands.drain(|_| {}).unwrap_or(0)
    }

    /// Waits up to `timeout` for a valid CoM state (the robot side publishes while idle) and
    /// returns its horizontal position: where a starting daemon should stand.
    pub fn wait_for_state(&self, timeout: std::time::Duration) -> Option<crate::geometry::Vec2> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let mut newest = None;
            let _ = self.states.drain(|s| {
                let finite = s.position_m.iter().all(|v| v.is_finite());
                if finite && s.flags & msg::COM_STATE_VALID != 0 {
                    newest = Some(crate::geometry::Vec2::new(s.position_m[0], s.position_m[1]));
                }
            });
            if newest.is_some() {
                return newest;
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return None;
            }
            self.states.wait(left);
        }
    }
}

/// A solver wrapper that measures each solve on the monotonic clock and, when the tick is
/// recorded, keeps its statistics (the active set read into preallocated buffers).
struct TimedSolver<'a> {
    inner: &'a mut dyn QpSolver,
    last_ns: Option<u64>,
    stats: QpStats,
    /// `Some` when recording: multipliers (one per row of the largest QP) and active rows.
    dual: Option<(&'a mut Vec<f64>, &'a mut Vec<usize>)>,
}

impl QpSolver for TimedSolver<'_> {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        self.timed(qp, x, |s, qp, x| s.solve(qp, x))
    }

    fn solve_or_infeasible(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
    ) -> Result<SolveReport, QpError> {
        self.timed(qp, x, |s, qp, x| s.solve_or_infeasible(qp, x))
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }
}

impl TimedSolver<'_> {
    /// Runs `solve` on the inner solver, timing it and keeping its statistics.
    fn timed(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
        solve: impl FnOnce(
            &mut dyn QpSolver,
            &QpProblem,
            &mut DVector<f64>,
        ) -> Result<SolveReport, QpError>,
    ) -> Result<SolveReport, QpError> {
        let start = crate::rt::monotonic_now_ns();
        let out = solve(self.inner, qp, x);
        let ns = crate::rt::monotonic_now_ns().saturating_sub(start);
        self.last_ns = Some(ns);
        if let Some((multipliers, active)) = &mut self.dual {
            let rows = qp.num_constraints();
            let mut stats = QpStats {
                solved: true,
                ok: out.is_ok(),
                rows: rows as u32,
                variables: qp.num_variables() as u32,
                solve_ns: ns,
                active_set: -1,
                ..QpStats::default()
            };
            match &out {
                Ok(report) => {
                    stats.iterations = report.iterations;
                    stats.warm_started = report.warm_started;
                    stats.fell_back = report.fell_back;
                    if rows <= multipliers.len()
                        && self.inner.dual_solution(&mut multipliers[..rows], active)
                    {
                        stats.active_set = active.len() as i32;
                    }
                }
                Err(e) => stats.error_code = super::core::error_code_of(e),
            }
            self.stats = stats;
        }
        out
    }
}

/// Whole-run timing, for the report written at exit.
#[derive(Debug, Clone, Default)]
pub struct RunTiming {
    /// Wake-up lateness of every tick.
    pub lateness: LatencyHistogram,
    /// CPU time of every tick (read, replan, interpolate, publish; time preempted excluded).
    pub tick_time: LatencyHistogram,
    /// Every QP solve.
    pub solve: LatencyHistogram,
    /// Each stage of every tick, and the tick's wall time.
    pub stages: StageTiming,
}

/// Counters of the edge (the core keeps its own).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EdgeCounters {
    /// Ticks missed by overruns.
    pub overruns: u64,
    /// Failed receives or sends on iceoryx2.
    pub ipc_errors: u64,
    /// References published.
    pub published: u64,
    /// Status messages published.
    pub status_published: u64,
    /// Robot descriptions published (one with each status once it is set).
    pub descriptions_published: u64,
    /// With `daemon.tick = "state"`: ticks the watchdog ran on the clock because no state
    /// arrived within half a period after their target.
    pub clock_fallback_ticks: u64,
}

/// The tick body and its state.
pub struct DaemonCycle {
    core: DaemonCore,
    solver: Box<dyn QpSolver>,
    ports: DaemonPorts,
    status_every_ticks: u64,
    rt_setup_bits: u32,
    lateness_window: SlidingWindow<STATUS_WINDOW_LEN>,
    tick_window: SlidingWindow<STATUS_WINDOW_LEN>,
    solve_window: SlidingWindow<STATUS_WINDOW_LEN>,
    timing: RunTiming,
    counters: EdgeCounters,
    status_seq: u64,
    /// Published with each status once set.
    description: Option<msg::RobotDescription>,
    next_status_tick: u64,
    last_error: Option<QpError>,
    /// The recording's ring, when on.
    recorder: Option<RecordSink>,
    /// The active set's buffers for the recording (sized for the largest QP).
    multipliers: Vec<f64>,
    active: Vec<usize>,
}

fn window_stats(p: Option<Percentiles>) -> WindowStats {
    p.map_or(WindowStats::default(), |p| WindowStats {
        p50_us: p.p50_ns as f64 * 1e-3,
        p99_us: p.p99_ns as f64 * 1e-3,
        max_us: p.max_ns as f64 * 1e-3,
    })
}

impl DaemonCycle {
    /// A cycle over `core`, solving with `solver`, publishing the status every
    /// `status_every_ticks` ticks.
    pub fn new(
        core: DaemonCore,
        solver: Box<dyn QpSolver>,
        ports: DaemonPorts,
        status_every_ticks: u64,
    ) -> Self {
        Self {
            core,
            solver,
            ports,
            status_every_ticks: status_every_ticks.max(1),
            rt_setup_bits: 0,
            lateness_window: SlidingWindow::new(),
            tick_window: SlidingWindow::new(),
            solve_window: SlidingWindow::new(),
            timing: RunTiming::default(),
            counters: EdgeCounters::default(),
            status_seq: 0,
            description: None,
            next_status_tick: 0,
            last_error: None,
            recorder: None,
            multipliers: Vec::new(),
            active: Vec::new(),
        }
    }

    /// Records every tick from now on into `sink` (QPs of at most `max_rows` rows).
    pub fn record_into(&mut self, sink: RecordSink, max_rows: usize) {
        self.recorder = Some(sink);
        self.multipliers = vec![0.0; max_rows];
        self.active = Vec::with_capacity(max_rows);
    }

    /// Entries the recording dropped (its ring full); 0 when not recording.
    pub fn record_drops(&self) -> u64 {
        self.recorder.as_ref().map_or(0, RecordSink::dropped)
    }

    /// Asks the core for a stop (a signal) after tick `after_tick`, recorded.
    pub fn request_stop(&mut self, after_tick: u64) {
        self.core.request_stop();
        if let Some(r) = &mut self.recorder {
            r.push(Entry::StopRequested { after_tick });
        }
    }

    /// Drops the commands queued before the first tick ([`DaemonPorts::discard_queued_commands`]).
    pub fn discard_queued_commands(&self) -> usize {
        self.ports.discard_queued_commands()
    }

    /// Sleeps until a `com_state` is notified (true) or the absolute time `deadline_ns`
    /// passes (false); the state stays queued for the tick. Allocation-free.
    pub fn wait_for_state_until(&self, deadline_ns: u64) -> bool {
        self.ports.states.wait_until_ns(deadline_ns)
    }

    /// Forgets the `com_state` notifications so far (the states stay queued for the next
    /// tick): states that came before a tick's window must not start it.
    pub fn forget_state_notifications(&self) {
        self.ports.states.forget_notifications();
    }

    /// Counts a tick that the state-driven loop's watchdog runs on the clock.
    pub fn count_clock_fallback(&mut self) {
        self.counters.clock_fallback_ticks += 1;
    }

    /// Records the real-time setup outcome for the status topic.
    pub fn set_rt_setup_bits(&mut self, bits: u32) {
        self.rt_setup_bits = bits;
    }

    /// The core.
    pub fn core(&self) -> &DaemonCore {
        &self.core
    }

    /// The core, to request a stop.
    pub fn core_mut(&mut self) -> &mut DaemonCore {
        &mut self.core
    }

    /// Whole-run timing.
    pub fn timing(&self) -> &RunTiming {
        &self.timing
    }

    /// Edge counters.
    pub fn counters(&self) -> EdgeCounters {
        self.counters
    }

    /// The last QP error (for the log after the loop).
    pub fn last_qp_error(&self) -> Option<&QpError> {
        self.last_error.as_ref()
    }

    /// Runs the tick of `wake`, woken at `now_ns`; `cpu_clock` reads the thread's CPU time
    /// (the real one in the daemon, a simulated one in tests) for the tick's CPU time.
    pub fn run(&mut self, wake: &Wake, now_ns: u64, cpu_clock: &mut dyn FnMut() -> u64) {
        let cpu_start_ns = cpu_clock();
        let mut laps = Laps::start(crate::rt::monotonic_now_ns());
        self.counters.overruns += wake.skipped_ticks;
        // Every received sample goes through the core's input policy (so that every bad one
        // is counted), not only the newest.
        let core = &mut self.core;
        let recorder = &mut self.recorder;
        let tick = wake.tick_index;
        if self
            .ports
            .commands
            .drain_from(|publisher, c| {
                let verdict = core.offer_command(publisher, c, now_ns);
                if let Some(r) = recorder {
                    r.push(Entry::Command(Received {
                        tick,
                        now_ns,
                        publisher,
                        msg: *c,
                        verdict: Some(verdict),
                    }));
                }
            })
            .is_err()
        {
            self.counters.ipc_errors += 1;
        }
        laps.lap(
            &mut self.timing.stages,
            Stage::Commands,
            crate::rt::monotonic_now_ns(),
        );
        if self
            .ports
            .states
            .drain_from(|publisher, s| {
                let verdict = core.offer_state(publisher, s, tick, now_ns);
                if let Some(r) = recorder {
                    r.push(Entry::State(Received {
                        tick,
                        now_ns,
                        publisher,
                        msg: *s,
                        verdict: Some(verdict),
                    }));
                }
            })
            .is_err()
        {
            self.counters.ipc_errors += 1;
        }
        laps.lap(
            &mut self.timing.stages,
            Stage::States,
            crate::rt::monotonic_now_ns(),
        );
        if self
            .ports
            .plans
            .drain_from(|publisher, p| {
                let verdict = core.offer_plan(publisher, p, now_ns);
                if let Some(r) = recorder {
                    r.push(Entry::Plan(Received {
                        tick,
                        now_ns,
                        publisher,
                        msg: *p,
                        verdict,
                    }));
                }
            })
            .is_err()
        {
            self.counters.ipc_errors += 1;
        }
        laps.lap(
            &mut self.timing.stages,
            Stage::Plans,
            crate::rt::monotonic_now_ns(),
        );
        if self
            .ports
            .goals
            .drain_from(|publisher, g| {
                let verdict = core.offer_goal(publisher, g, now_ns);
                if let Some(r) = recorder {
                    r.push(Entry::Goal(Received {
                        tick,
                        now_ns,
                        publisher,
                        msg: *g,
                        verdict,
                    }));
                }
            })
            .is_err()
        {
            self.counters.ipc_errors += 1;
        }
        let inputs = TickInputs::default();
        let tick_start_ns = crate::rt::monotonic_now_ns();
        laps.lap(&mut self.timing.stages, Stage::Goals, tick_start_ns);
        let mut timed = TimedSolver {
            inner: self.solver.as_mut(),
            last_ns: None,
            stats: QpStats::default(),
            dual: self
                .recorder
                .is_some()
                .then_some((&mut self.multipliers, &mut self.active)),
        };
        let report = self.core.tick(wake.tick_index, now_ns, &inputs, &mut timed);
        let core_end_ns = crate::rt::monotonic_now_ns();
        laps.lap(&mut self.timing.stages, Stage::Core, core_end_ns);
        let core_ns = core_end_ns.saturating_sub(tick_start_ns);
        // The NMPC solves its QP with its own solver, inside its feedback phase: its solve
        // time is the core's time at the feedback tick (the feedback, plus that tick's model
        // step and checks).
        let nmpc_feedback = report.replanned && self.core.controller_kind() == ControllerKind::Nmpc;
        let solve_ns = timed.last_ns.or(nmpc_feedback.then_some(core_ns));
        let qp_stats = timed.stats;
        if let Some(e) = report.qp_error {
            self.last_error = Some(e);
        }
        let mut reference = *self.core.reference();
        self.counters.published += 1;
        reference.seq = self.counters.published;
        if let Some(ns) = solve_ns {
            reference.solve_us = ns as f64 * 1e-3;
            self.solve_window.record_ns(ns);
            self.timing.solve.record_ns(ns);
        }
        if self.ports.references.publish(&reference).is_err() {
            self.counters.ipc_errors += 1;
        }
        laps.lap(
            &mut self.timing.stages,
            Stage::Reference,
            crate::rt::monotonic_now_ns(),
        );
        if self.ports.references.notify().is_err() {
            self.counters.ipc_errors += 1;
        }
        laps.lap(
            &mut self.timing.stages,
            Stage::Notify,
            crate::rt::monotonic_now_ns(),
        );
        // The NMPC's preparation of its next sample, once the reference is out.
        self.core.after_publish();
        // With a recording, its push counts in the tick's CPU time (the entry carries the
        // time up to the publish).
        if self.recorder.is_some() {
            let cpu_ns = cpu_clock().saturating_sub(cpu_start_ns);
            let mode = self.core.mode();
            if let Some(r) = &mut self.recorder {
                r.push(Entry::Tick(TickRecord {
                    tick: wake.tick_index,
                    now_ns,
                    late_ns: wake.late_ns(),
                    skipped_ticks: wake.skipped_ticks,
                    cpu_ns,
                    mode,
                    reference,
                    qp: qp_stats,
                }));
            }
        }
        let tick_ns = cpu_clock().saturating_sub(cpu_start_ns);
        self.tick_window.record_ns(tick_ns);
        self.timing.tick_time.record_ns(tick_ns);
        self.lateness_window.record_ns(wake.late_ns());
        self.timing.lateness.record_ns(wake.late_ns());
        laps.lap(
            &mut self.timing.stages,
            Stage::AfterPublish,
            crate::rt::monotonic_now_ns(),
        );
        if wake.tick_index >= self.next_status_tick {
            self.next_status_tick = wake.tick_index + self.status_every_ticks;
            self.publish_status(now_ns);
            laps.lap(
                &mut self.timing.stages,
                Stage::Status,
                crate::rt::monotonic_now_ns(),
            );
        }
        laps.finish(&mut self.timing.stages, crate::rt::monotonic_now_ns());
    }

    /// The status message as of now.
    pub fn status(&mut self, stamp_ns: u64) -> DaemonStatus {
        let c = self.core.counters();
        let command = self.core.command();
        let rejection = self.core.plan_rejection();
        DaemonStatus {
            version: MESSAGE_VERSION,
            mode: self.core.mode(),
            seq: self.status_seq,
            stamp_ns,
            ticks: c.ticks,
            overruns: self.counters.overruns,
            qp_failures: c.qp_failures,
            fallbacks: c.fallbacks,
            commands_rejected: c.commands.rejected + c.commands.stale,
            commands_clamped: c.commands.clamped,
            commands_ignored: c.commands.ignored,
            command_timeouts: c.commands.timeouts,
            states_rejected: c.states.rejected,
            states_jumped: c.states.jumped,
            states_stale: c.states.stale,
            state_timeouts: c.states.timeouts,
            cop_corrections: c.cop_corrections,
            fault_stops: c.fault_stops,
            solve_time: window_stats(self.solve_window.summary()),
            tick_time: window_stats(self.tick_window.summary()),
            tick_lateness: window_stats(self.lateness_window.summary()),
            rt_setup: self.rt_setup_bits,
            last_error: self.core.last_error(),
            reference_flags: self.core.reference().flags,
            fault_reason: self.core.fault_reason(),
            command: [command.vx_m_s, command.vy_m_s, command.wz_rad_s],
            guard_faults: c.guard_faults,
            references_rejected: c.references_rejected,
            clock_fallback_ticks: self.counters.clock_fallback_ticks,
            plans_accepted: c.plans.plans_accepted,
            plans_rejected: c.plans.plans_rejected,
            goals_accepted: c.plans.goals_accepted,
            goals_rejected: c.plans.goals_rejected,
            plan_rejection: rejection.code,
            plan_rejection_index: rejection.wire_index(),
            command_source: self.core.command_source(),
            record_dropped: u32::try_from(self.record_drops()).unwrap_or(u32::MAX),
        }
    }

    /// Publishes `description` (its `seq` and `stamp_ns` set here) with every status from
    /// now on, on the `robot` topic.
    pub fn set_robot_description(&mut self, description: msg::RobotDescription) {
        self.description = Some(description);
    }

    fn publish_status(&mut self, stamp_ns: u64) {
        self.status_seq += 1;
        self.counters.status_published += 1;
        let status = self.status(stamp_ns);
        if self.ports.status.send(&status).is_err() {
            self.counters.ipc_errors += 1;
        }
        if let Some(r) = &mut self.recorder {
            r.push(Entry::Status(status));
        }
        if let Some(d) = &mut self.description {
            d.seq = self.status_seq;
            d.stamp_ns = stamp_ns;
            self.counters.descriptions_published += 1;
            if self.ports.robot.send(d).is_err() {
                self.counters.ipc_errors += 1;
            }
        }
    }
}
