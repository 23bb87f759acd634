//! The daemon's reactions to faults, on its pure core closed-loop with the fake robot's pure
//! core as the realistic tracker of the shipped configuration, the daemon configured for it
//! (no IPC, simulated clock): failing replans of each kind, for less than the fault-stop
//! delay, for more, and for longer than the horizon; silent command and state topics. Every
//! reference published is checked: its CoP inside its support polygon (the daemon's guard),
//! and the robot never falls, but for failures longer than the horizon, after which a robot
//! that fell says so (`COM_STATE_FALLEN`) and the daemon stays in its fault.

use walkgen::controller;
use walkgen::controller::initial_configuration;
use walkgen::daemon::fault_injection::{FaultKind, FaultySolver, QpFaults};
use walkgen::daemon::{CoreSettings, DaemonCore, TickInputs};
use walkgen::fake_robot::{FakeRobot, FakeRobotSettings, FakeRobotStats, TrackedReference};
use walkgen::msg::{self, error_code};
use walkgen::qp::{QpSolver, SolverKind};
use walkgen::robot::Robot;

const TICK_NS: u64 = 5_000_000;

fn robot() -> Robot {
    Robot::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml")).unwrap()
}

/// The plant: the realistic tracker ([`FakeRobotSettings::realistic`]).
fn plant() -> FakeRobotSettings {
    FakeRobotSettings::realistic()
}

/// The daemon's core configured for [`plant`], as the shipped file is.
fn core_settings(robot: &Robot) -> CoreSettings {
    CoreSettings {
        tracker_cop_lag_s: plant().cop_lag_s,
        state_velocity_filter: plant().velocity_filter,
        ..CoreSettings::defaults(robot)
    }
}

/// What the loop saw.
#[derive(Debug, Default)]
struct Seen {
    /// Ticks whose reference carried each flag bit (index = bit).
    flag_ticks: [u64; 16],
    /// Tick of the first reference with each bit.
    first_tick: [Option<u64>; 16],
    /// The phase of every tick's reference.
    phases: Vec<u32>,
    last_errors: Vec<u32>,
    stats: Option<FakeRobotStats>,
    counters: Option<walkgen::daemon::CoreCounters>,
    modes: Vec<u32>,
    /// The guard's fault in force after each tick.
    faults: Vec<Option<u32>>,
    /// Whether each tick attempted a replan (solved or failed).
    replan_attempts: Vec<bool>,
}

/// Runs `duration_s` of 5 ms ticks: `command(t)` is published when `Some`, the robot's state
/// reaches the daemon unless `state_lost(t)`.
fn run(
    robot: &Robot,
    solver: &mut dyn QpSolver,
    command: impl Fn(f64) -> Option<f64>,
    state_lost: impl Fn(f64) -> bool,
    duration_s: f64,
) -> Seen {
    let mut core = DaemonCore::new(robot, core_settings(robot));
    let (com0, _, _) = initial_configuration(robot);
    let mut body = FakeRobot::new(robot, plant(), com0);
    let mut state = msg::ComState::new(1, 0, msg::COM_STATE_VALID, &com0, robot.com_height_m);
    let mut seen = Seen::default();
    let ticks = (duration_s / 0.005).round() as u64;
    for tick in 0..ticks {
        let t_s = tick as f64 * 0.005;
        let stamp = tick * TICK_NS;
        let c = command(t_s).map(|vx| {
            let v = controller::TrunkVelocity {
                vx_m_s: vx,
                ..Default::default()
            };
            msg::VelocityCommand::new(tick + 1, stamp, v)
        });
        let inputs = TickInputs {
            command: c,
            state: (!state_lost(t_s)).then_some(state),
        };
        let report = core.tick(tick, stamp, &inputs, solver);
        seen.replan_attempts
            .push(report.replanned || report.qp_error.is_some());
        let r = *core.reference();
        for bit in 0..16 {
            if r.flags & (1 << bit) != 0 {
                seen.flag_ticks[bit] += 1;
                seen.first_tick[bit].get_or_insert(tick);
            }
        }
        seen.phases.push(r.phase);
        seen.modes.push(core.mode());
        seen.faults.push(core.fault());
        seen.last_errors.push(core.last_error());
        let estimate = body.step(&TrackedReference::from(&r), 0.005);
        // As `walkgen fake-robot` publishes it: a fallen robot says so.
        let fallen = if body.stats().fallen {
            msg::COM_STATE_FALLEN
        } else {
            0
        };
        state = msg::ComState::new(
            tick + 2,
            stamp + TICK_NS,
            msg::COM_STATE_VALID | fallen,
            &estimate.com,
            robot.com_height_m,
        );
    }
    seen.stats = Some(body.stats());
    seen.counters = Some(core.counters());
    seen
}

fn bit(flag: u32) -> usize {
    flag.trailing_zeros() as usize
}

fn walk(t_s: f64) -> Option<f64> {
    Some(if (0.5..7.0).contains(&t_s) { 0.2 } else { 0.0 })
}

fn active_set(robot: &Robot) -> Box<dyn QpSolver> {
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    SolverKind::ActiveSet.build(variables, rows)
}

fn faulty(from_s: f64, count: u64, kind: FaultKind, robot: &Robot) -> FaultySolver {
    FaultySolver::new(
        active_set(robot),
        QpFaults {
            from_solve: (from_s / 0.005) as u64,
            count,
            kind,
        },
    )
}

fn assert_safe(seen: &Seen, what: &str) {
    let s = seen.stats.unwrap();
    assert!(!s.fallen, "{what}: fell: {s:?}");
    assert_eq!(s.cop_violations, 0, "{what}: {s:?}");
    assert!(s.min_cop_margin_m > -1e-6, "{what}: {s:?}");
}

#[test]
fn short_qp_failures_publish_the_shifted_plan_and_walk_on() {
    let robot = robot();
    for (kind, code) in [
        (FaultKind::Infeasible, error_code::QP_INFEASIBLE),
        (FaultKind::IterationLimit, error_code::QP_ITERATION_LIMIT),
        (FaultKind::Numerical, error_code::QP_SOLVER_FAILURE),
    ] {
        // 20 failing replans (100 ms) in the middle of the walk, less than qp_fault_stop_ms.
        let mut solver = faulty(3.0, 20, kind, &robot);
        let seen = run(&robot, &mut solver, walk, |_| false, 10.0);
        let c = seen.counters.unwrap();
        assert_eq!((c.qp_failures, c.fault_stops), (20, 0), "{kind:?}");
        assert_eq!(
            seen.flag_ticks[bit(msg::REFERENCE_PLAN_STALE)],
            20,
            "{kind:?}"
        );
        assert_eq!(
            seen.flag_ticks[bit(msg::REFERENCE_FAULT_STOP)],
            0,
            "{kind:?}"
        );
        assert!(
            seen.last_errors.contains(&code),
            "{kind:?}: no error code {code}"
        );
        assert!(seen.modes.contains(&msg::mode::PLAN_STALE), "{kind:?}");
        assert_safe(&seen, &format!("{kind:?}"));
        assert!(c.steps >= 10, "{kind:?}: {} steps", c.steps);
        assert_eq!(*seen.phases.last().unwrap(), msg::phase::STANDING);
    }
}

#[test]
fn failures_longer_than_the_fault_stop_delay_stop_the_robot_then_it_walks_on() {
    let robot = robot();
    // 100 failing replans (0.5 s) from 3 s: the stop begins 0.2 s into them.
    let mut solver = faulty(3.0, 100, FaultKind::Infeasible, &robot);
    let seen = run(
        &robot,
        &mut solver,
        |t| Some(if t >= 0.5 { 0.2 } else { 0.0 }),
        |_| false,
        12.0,
    );
    let c = seen.counters.unwrap();
    assert_eq!((c.qp_failures, c.fault_stops), (100, 1));
    let first_stop = seen.first_tick[bit(msg::REFERENCE_FAULT_STOP)].unwrap();
    assert_eq!(
        first_stop,
        600 + 40,
        "the fault stop starts qp_fault_stop_ms after the first failure"
    );
    // It stood in double support after the stop, then walked on under the same command.
    let stood = (first_stop as usize..seen.phases.len())
        .find(|&i| seen.phases[i] == msg::phase::STANDING)
        .expect("never stood after the fault stop");
    assert!(
        seen.phases[stood..].contains(&msg::phase::SINGLE),
        "never walked again after the fault stop"
    );
    assert_safe(&seen, "fault stop");
}

#[test]
fn failures_past_the_horizon_end_in_the_guards_fault_and_never_publish_a_cop_outside_the_support() {
    let robot = robot();
    // 2 s of failures while walking: the plan in force (1.6 s) runs out, and the guard
    // faults (no plan is left) instead of continuing the plan's last state for ever.
    let mut solver = faulty(3.0, 400, FaultKind::Infeasible, &robot);
    let seen = run(&robot, &mut solver, walk, |_| false, 10.0);
    let c = seen.counters.unwrap();
    assert_eq!(
        seen.flag_ticks[bit(msg::REFERENCE_PLAN_EXPIRED)],
        1,
        "{:?}",
        seen.flag_ticks
    );
    let expired = seen.first_tick[bit(msg::REFERENCE_PLAN_EXPIRED)].unwrap() as usize;
    assert_eq!(
        seen.faults[expired],
        Some(msg::fault_reason::REPLANS_FAILING)
    );
    assert_eq!(seen.modes[expired], msg::mode::FAULT);
    assert_eq!(seen.last_errors[expired], error_code::GUARD_FAULT);
    // No replan in fault: a tick that starts and ends in the fault attempts none.
    assert!(c.guard_faults >= 1, "{c:?}");
    let replanned_in_fault: Vec<usize> = (1..seen.faults.len())
        .filter(|&t| seen.faults[t - 1].is_some() && seen.faults[t].is_some())
        .filter(|&t| seen.replan_attempts[t])
        .collect();
    assert!(
        replanned_in_fault.is_empty(),
        "replans attempted in the fault at ticks {replanned_in_fault:?}"
    );
    assert!(
        seen.flag_ticks[bit(msg::REFERENCE_FAULT)] > 0,
        "{:?}",
        seen.flag_ticks
    );
    // The guard saw to it that every published CoP is inside its polygon (the fake robot's
    // check on the real soles), whatever the robot does meanwhile, and said so each time.
    let s = seen.stats.unwrap();
    assert_eq!(s.cop_violations, 0, "{s:?}");
    assert_eq!(
        seen.flag_ticks[bit(msg::REFERENCE_COP_CORRECTED)],
        c.cop_corrections
    );
    // Two seconds without a plan can topple the robot; one that says it fell keeps the daemon
    // in its fault.
    if s.fallen {
        assert_eq!(seen.modes.last(), Some(&msg::mode::FAULT));
    }
    eprintln!(
        "2 s of QP failures: {} QP failures, {} ticks in fault, {} CoP corrections, fallen {}, \
         {} steps",
        c.qp_failures,
        seen.flag_ticks[bit(msg::REFERENCE_FAULT)],
        c.cop_corrections,
        s.fallen,
        c.steps
    );
}

#[test]
fn a_silent_command_topic_stops_the_robot_and_the_next_command_resumes() {
    let robot = robot();
    let mut solver = active_set(&robot);
    // Commands until 3 s, silence until 7 s, commands again.
    let seen = run(
        &robot,
        solver.as_mut(),
        |t| (!(3.0..7.0).contains(&t)).then_some(if t < 10.0 { 0.2 } else { 0.0 }),
        |_| false,
        14.0,
    );
    let c = seen.counters.unwrap();
    assert_eq!(c.commands.timeouts, 1);
    let timeout = seen.first_tick[bit(msg::REFERENCE_COMMAND_TIMEOUT)].unwrap();
    assert_eq!(
        timeout, 700,
        "fires command_timeout_ms after the last command"
    );
    let silent_end = 1400;
    assert_eq!(
        seen.phases[silent_end - 1],
        msg::phase::STANDING,
        "not standing before 7 s"
    );
    assert!(
        seen.phases[silent_end..].contains(&msg::phase::SINGLE),
        "no walk after 7 s"
    );
    assert_safe(&seen, "command timeout");
}

#[test]
fn a_silent_state_topic_stops_the_robot_and_states_coming_back_resume_the_walk() {
    let robot = robot();
    let mut solver = active_set(&robot);
    let seen = run(
        &robot,
        solver.as_mut(),
        |t| Some(if (0.5..9.0).contains(&t) { 0.2 } else { 0.0 }),
        |t| (3.0..3.5).contains(&t),
        13.0,
    );
    let c = seen.counters.unwrap();
    assert_eq!(c.states.timeouts, 1);
    // Stale after 20 ms, lost after 200 ms.
    let model = seen.first_tick[bit(msg::REFERENCE_FROM_MODEL)].unwrap();
    let lost = seen.first_tick[bit(msg::REFERENCE_STATE_LOST)].unwrap();
    assert!((600..=606).contains(&model), "{model}");
    assert!((640..=642).contains(&lost), "{lost}");
    // The flag clears when states come back at 3.5 s; the robot then walks on.
    assert!(seen.flag_ticks[bit(msg::REFERENCE_STATE_LOST)] <= 62);
    assert!(seen.phases[800..].contains(&msg::phase::SINGLE));
    assert_eq!(*seen.phases.last().unwrap(), msg::phase::STANDING);
    assert_safe(&seen, "state timeout");
}

#[test]
fn an_overrun_keeps_the_reference_continuous() {
    // Ticks 1001..=1020 are skipped (a 100 ms stall of the daemon and of the robot's
    // estimator): the tracker holds the last reference every 5 ms and the robot moves on, but
    // no state is published, so the newest state is from before the stall. With a staleness
    // limit above the stall that state is used, carried to the tick along the plan's
    // acceleration, and the references stay continuous, after the stall too, when the fresh
    // states show where the robot went meanwhile.
    let robot = robot();
    let mut solver = active_set(&robot);
    let settings = CoreSettings {
        state_stale_ns: 150_000_000,
        ..core_settings(&robot)
    };
    let mut core = DaemonCore::new(&robot, settings);
    let (com0, _, _) = initial_configuration(&robot);
    let mut body = FakeRobot::new(&robot, plant(), com0);
    let mut state = msg::ComState::new(1, 0, msg::COM_STATE_VALID, &com0, robot.com_height_m);
    let mut previous: Option<msg::WalkingReference> = None;
    let mut worst = (0.0, 0);
    let stall = 1001..=1020u64;
    for tick in 0..2000u64 {
        if stall.contains(&tick) {
            let held = previous.expect("a reference before the stall");
            body.step(&TrackedReference::from(&held), 0.005);
            continue;
        }
        let stamp = tick * TICK_NS;
        let v = controller::TrunkVelocity {
            vx_m_s: 0.2,
            ..Default::default()
        };
        let inputs = TickInputs {
            command: Some(msg::VelocityCommand::new(tick + 1, stamp, v)),
            state: Some(state),
        };
        core.tick(tick, stamp, &inputs, solver.as_mut());
        let r = *core.reference();
        if let Some(p) = previous {
            let dt = (r.tick - p.tick) as f64 * 0.005;
            let e = |i: usize| {
                r.com_position_m[i]
                    - (p.com_position_m[i]
                        + p.com_velocity_m_s[i] * dt
                        + 0.5 * p.com_acceleration_m_s2[i] * dt * dt)
            };
            let step = e(0).hypot(e(1));
            if tick == 1021 {
                assert_eq!(
                    r.flags & msg::REFERENCE_FROM_MODEL,
                    0,
                    "the state was not used"
                );
            }
            if step > worst.0 {
                worst = (step, r.tick);
            }
        }
        previous = Some(r);
        let estimate = body.step(&TrackedReference::from(&r), 0.005);
        state = msg::ComState::new(
            tick + 2,
            stamp + TICK_NS,
            msg::COM_STATE_VALID,
            &estimate.com,
            robot.com_height_m,
        );
    }
    assert!(worst.0 < 5e-3, "the reference jumped {worst:?}");
    let s = body.stats();
    assert!(!s.fallen && s.cop_violations == 0, "{s:?}");
}

#[test]
fn a_requested_stop_completes_once_the_com_has_settled() {
    // Walking at 0.3 m/s, a stop is requested in single support (SIGTERM in the daemon): the
    // stop is complete only once the standing CoM has settled, planned and measured, not at
    // the first standing reference (where it still moved 54-59 mm/s sideways).
    let robot = robot();
    let mut solver = active_set(&robot);
    let mut core = DaemonCore::new(&robot, core_settings(&robot));
    let (com0, _, _) = initial_configuration(&robot);
    let mut body = FakeRobot::new(&robot, plant(), com0);
    let mut state = msg::ComState::new(1, 0, msg::COM_STATE_VALID, &com0, robot.com_height_m);
    let speed = |v: [f64; 3]| v[0].hypot(v[1]);
    let (mut first_standing, mut stopped) = (None, None);
    for tick in 0..4000u64 {
        let stamp = tick * TICK_NS;
        let v = controller::TrunkVelocity {
            vx_m_s: 0.3,
            ..Default::default()
        };
        if tick == 600 {
            core.request_stop();
        }
        let inputs = TickInputs {
            command: Some(msg::VelocityCommand::new(tick + 1, stamp, v)),
            state: Some(state),
        };
        core.tick(tick, stamp, &inputs, solver.as_mut());
        let r = *core.reference();
        let estimate = body.step(&TrackedReference::from(&r), 0.005);
        state = msg::ComState::new(
            tick + 2,
            stamp + TICK_NS,
            msg::COM_STATE_VALID,
            &estimate.com,
            robot.com_height_m,
        );
        if tick > 600 && r.phase == msg::phase::STANDING && first_standing.is_none() {
            first_standing = Some((tick, speed(r.com_velocity_m_s)));
        }
        if core.stopped() {
            let measured = speed(state.velocity_m_s);
            stopped = Some((tick, speed(r.com_velocity_m_s), measured));
            break;
        }
    }
    let (standing_tick, standing_m_s) = first_standing.expect("never stood");
    let (tick, planned_m_s, measured_m_s) = stopped.expect("the stop never completed");
    assert!(
        standing_m_s > 0.02,
        "the CoM was already at rest at the first standing reference: {standing_m_s} m/s"
    );
    assert!(
        tick > standing_tick,
        "stopped at the first standing reference"
    );
    assert!(
        planned_m_s < walkgen::daemon::SETTLED_SPEED_M_S,
        "{planned_m_s}"
    );
    assert!(measured_m_s < 0.01, "{measured_m_s}");
    // Bounded well within daemon.stop_timeout_s (10 s after the request).
    assert!(tick - 600 < 2000, "the stop took {} ticks", tick - 600);
    eprintln!(
        "first standing at tick {standing_tick} ({:.1} mm/s), settled at tick {tick} \
         (planned {:.2} mm/s, measured {:.2} mm/s)",
        standing_m_s * 1e3,
        planned_m_s * 1e3,
        measured_m_s * 1e3
    );
}
