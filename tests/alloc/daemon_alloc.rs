//! The daemon's tick allocates nothing of its own: the whole tick body (receive the newest
//! command and state from iceoryx2, replan, interpolate, publish the reference, update the
//! statistics, publish the status) and the state-driven loop's wait for the state, over
//! thousands of ticks of a walk, on real iceoryx2 ports, with a footstep plan and a goal
//! received and walked on the way; and the same walk recorded (`--record`: the entries
//! pushed into the ring, a real logger thread writing MCAP), which adds nothing.
//! Counted with a global allocator that counts only on this thread while armed.
//!
//! iceoryx2 0.10 allocates one small `Rc` per loaned sample (the sample's shared state,
//! `iceoryx2/src/port/details/chunk_mut_shared_state.rs`), freed at the send: the test
//! requires the count to be exactly one per sample published, and zero for the pure core.

use std::num::NonZeroU64;
use std::path::PathBuf;

use crate::alloc_counter::armed;
use walkgen::controller;
use walkgen::daemon::{CoreSettings, DaemonCore, DaemonCycle, DaemonPorts, Feedback};
use walkgen::fake_robot::TrackedReference;
use walkgen::footstep_plan::{Foothold, FootstepPlan, PlanEnd, PlanFrame};
use walkgen::ipc::{Ipc, IpcSettings, Waking, remove_domain};
use walkgen::msg;
use walkgen::qp::SolverKind;
use walkgen::robot::Robot;
use walkgen::rt::PeriodicSchedule;

#[test]
fn a_daemon_tick_allocates_nothing() {
    drop(daemon_walk(Recording::Off));
}

/// A logger that never drains (a stalled disk): the tick drops what the ring cannot hold,
/// counts it in the status (`record_dropped`), and still allocates nothing and never waits.
#[test]
fn a_stalled_recording_drops_and_counts_without_allocating() {
    drop(daemon_walk(Recording::Stalled));
}

enum Recording<'a> {
    Off,
    /// Into this MCAP file, with this configuration file.
    File(&'a std::path::Path, &'a std::path::Path),
    /// Into a ring of 256 entries nobody drains.
    Stalled,
}

/// With `--record`: the tick's entries go through the ring to a real logger thread writing
/// an MCAP file, at no allocation on the tick; nothing is dropped, and the recording replays
/// bit for bit.
#[test]
fn a_recorded_daemon_tick_allocates_nothing_more_and_replays() {
    let dir = std::env::temp_dir().join(format!("wgar{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = dir.join("walkgen.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {:?}\n[daemon]\nreplan_every_tick = true\n[record]\nqueue_entries = 20000\n",
            root.join("robots/hrp2.toml").display().to_string()
        ),
    )
    .unwrap();
    let mcap = dir.join("tick.mcap");
    let report = daemon_walk(Recording::File(&config, &mcap))
        .unwrap()
        .finish();
    assert_eq!((report.dropped, &report.error), (0, &None));
    assert!(report.entries > 2400, "{report:?}");
    let outcome =
        walkgen::record::replay::replay(&mcap, &walkgen::record::replay::ReplayOptions::default())
            .unwrap();
    assert_eq!(outcome.mismatch, None);
    assert_eq!(outcome.compared, 2400);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The walk of the tests above: 2400 ticks on real iceoryx2 ports, every tick counted;
/// with `recording` (the configuration file and the MCAP file), recorded.
fn daemon_walk(recording: Recording) -> Option<walkgen::record::RecorderHandle> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let robot = Robot::load(&root.join("robots/hrp2.toml")).unwrap();
    let name = match recording {
        Recording::Off => "",
        Recording::File(..) => "r",
        Recording::Stalled => "s",
    };
    let settings = IpcSettings {
        domain: format!("wga{}{name}_", std::process::id()),
        service_prefix: "walkgen".into(),
        root_path: Some(std::env::temp_dir().join(format!("wga{}{name}_root", std::process::id()))),
    };
    struct Cleanup(IpcSettings);
    impl Drop for Cleanup {
        fn drop(&mut self) {
            remove_domain(&self.0);
        }
    }
    let _cleanup = Cleanup(settings.clone());
    let ipc = Ipc::join(&settings, "daemon").unwrap();
    let peer = Ipc::join(&settings, "peer").unwrap();
    let commands = peer.command_sender().unwrap();
    let states = peer.state_sender().unwrap();
    let references = peer.reference_receiver().unwrap();
    let plans = peer.plan_sender().unwrap();
    let goals = peer.goal_sender().unwrap();

    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let core = DaemonCore::new(
        &robot,
        CoreSettings {
            feedback: Feedback::Measured,
            replan_every_tick: true,
            ..CoreSettings::defaults(&robot)
        },
    );
    let mut cycle = DaemonCycle::new(
        core,
        SolverKind::ActiveSet.build(variables, rows),
        DaemonPorts::open(&ipc, Waking::Notified).unwrap(),
        20,
    );
    // The description goes out with every status, as in the daemon.
    cycle.set_robot_description(walkgen::msg::RobotDescription::of(&robot));
    let mut stalled = None;
    if let Recording::Stalled = recording {
        let (sink, consumer, _) = walkgen::record::writer::ring(256);
        cycle.record_into(sink, rows);
        stalled = Some(consumer);
    }
    let file = match recording {
        Recording::File(config, mcap) => Some((config, mcap)),
        _ => None,
    };
    let recorder = file.map(|(config_path, mcap)| {
        let config = walkgen::config::WalkgenConfig::load(config_path).unwrap();
        assert_eq!(
            CoreSettings::from_config(&config.daemon, &robot),
            CoreSettings {
                feedback: Feedback::Measured,
                replan_every_tick: true,
                ..CoreSettings::defaults(&robot)
            }
        );
        let session = walkgen::record::Session::read(
            config_path,
            &config.robot,
            config.daemon.solver,
            None,
            msg::RobotDescription::of(&robot),
            5_000_000,
        )
        .unwrap();
        let (sink, handle) = walkgen::record::writer::start(mcap, &config.record, session).unwrap();
        cycle.record_into(sink, rows);
        handle
    });
    let period_ns = 5_000_000;
    let t0 = 1_000_000_000;
    let mut schedule = PeriodicSchedule::new(NonZeroU64::new(period_ns).unwrap(), t0);
    let mut cpu_ns = 0;
    let mut cpu_clock = move || {
        cpu_ns += 1_000;
        cpu_ns
    };
    let command_at = |t_s: f64| controller::TrunkVelocity {
        vx_m_s: if (0.5..8.0).contains(&t_s) { 0.25 } else { 0.0 },
        vy_m_s: 0.0,
        wz_rad_s: if (3.0..6.0).contains(&t_s) { 0.2 } else { 0.0 },
    };
    let mut total = 0;
    let mut samples = 0;
    let mut seen_steps = 0;
    let mut last_x = 0.0;
    let ticks = 2400; // 12 s: start, walk, turn, stop, stand
    for k in 0..ticks {
        // The peers publish outside the counted window: commands at 50 Hz, a state per tick
        // (a perfect tracker: the last reference's CoM).
        let now_ns = t0 + k * period_ns;
        let t_s = k as f64 * 0.005;
        if k % 4 == 0 {
            commands
                .send(&msg::VelocityCommand::new(k + 1, now_ns, command_at(t_s)))
                .unwrap();
        }
        // A footstep plan while walking, a goal while stopping.
        if k == 1300 {
            plans.send(&plan_message(cycle.core(), now_ns)).unwrap();
        }
        if k == 1900 {
            let goal = walkgen::geometry::Pose2::new(0.3, 0.0, 0.0);
            let g = msg::GoalPose::new(1, now_ns, goal, PlanFrame::Support);
            goals.send(&g).unwrap();
        }
        let mut state_sent = false;
        if let Some(r) = references.latest().unwrap() {
            state_sent = true;
            let com = TrackedReference::from(&r).com.unwrap();
            states
                .send(&msg::ComState::new(
                    k + 1,
                    now_ns,
                    msg::COM_STATE_VALID,
                    &com,
                    0.814,
                ))
                .unwrap();
            seen_steps = r.step_index;
            last_x = r.com_position_m[0];
        }
        // Jitter the wake-up a little, and overrun once.
        let late = if k == 1500 {
            2 * period_ns + 10
        } else {
            (k % 7) * 1000
        };
        let wake = schedule.on_wake(schedule.next_target_ns() + late);
        let before = cycle.counters();
        // With `daemon.tick = "state"` the loop also waits for the state's notification and
        // forgets the early ones: counted too (the wait returns at once, a state is pending).
        let (arrived, allocations) = armed(|| {
            let arrived = state_sent
                && cycle.wait_for_state_until(walkgen::rt::monotonic_now_ns() + 10_000_000_000);
            cycle.forget_state_notifications();
            cycle.run(&wake, now_ns, &mut cpu_clock);
            arrived
        });
        assert_eq!(arrived, state_sent, "tick {k}");
        let after = cycle.counters();
        if k >= 10 {
            total += allocations;
            samples += after.published - before.published + after.status_published
                - before.status_published
                + after.descriptions_published
                - before.descriptions_published;
        }
    }
    assert_eq!(
        total,
        samples,
        "allocations in {} ticks, {samples} samples published",
        ticks - 10
    );
    // And the counter counts: a Vec in the armed window is seen.
    let (v, n) = armed(|| vec![1u8; 16]);
    assert!(n >= 1 && v.len() == 16);
    // It did walk: steps landed, the robot moved forward, no QP failed.
    let counters = cycle.core().counters();
    assert!(seen_steps >= 8, "{seen_steps} steps");
    assert!(last_x > 1.0, "walked {last_x} m");
    assert_eq!(counters.qp_failures, 0);
    assert!(cycle.counters().overruns >= 2);
    assert_eq!(
        (counters.plans.plans_accepted, counters.plans.goals_accepted),
        (1, 1),
        "{:?}",
        cycle.core().plan_rejection()
    );
    let dropped = cycle.record_drops();
    assert_eq!(cycle.status(0).record_dropped as u64, dropped);
    match stalled {
        Some(ring) => {
            assert_eq!(ring.slots(), 256);
            assert!(dropped > 5000, "{dropped} dropped");
        }
        None => assert_eq!(dropped, 0),
    }
    recorder
}

/// A plan of six footholds from the next footstep that can still change, in the frame of its
/// support foot, ending with [`PlanEnd::Continue`]: the strides of the 0.25 m/s walk it
/// takes over (a plan that brakes harder than the robot can is no concern of this test).
fn plan_message(core: &DaemonCore, now_ns: u64) -> msg::FootstepPlan {
    let first = core.controller().next_free_step().foot.unwrap();
    let mut plan = FootstepPlan::new(PlanEnd::Continue);
    for i in 0..6 {
        let foot = if i % 2 == 0 { first } else { first.other() };
        let y = if foot == first {
            first.side_sign() * 0.22
        } else {
            0.0
        };
        let pose = walkgen::geometry::Pose2::new(0.2 * (i + 1) as f64, y, 0.0);
        plan.push(Foothold { foot, pose }).unwrap();
    }
    msg::FootstepPlan::new(1, now_ns, &plan, PlanFrame::Support, None)
}

#[test]
fn the_pure_core_tick_allocates_nothing() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    pure_core_tick(Robot::load(&root.join("robots/hrp2.toml")).unwrap());
}

/// The same under a height profile (chapter 3): the reference's vertical motion, the lead of
/// its CoP with the ratio's rate (3.5).
#[test]
fn the_pure_core_tick_under_a_height_profile_allocates_nothing() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut file = walkgen::robot::RobotFile::read(&root.join("robots/hrp2.toml")).unwrap();
    file.vertical = walkgen::vertical::VerticalFile {
        double_support_height_m: Some(0.80),
        single_support_height_m: Some(0.85),
        redirection_speed_m_s: Some(0.1),
    };
    let robot = file.resolve().unwrap();
    assert!(!robot.vertical.is_flat(robot.com_height_m));
    pure_core_tick(robot);
}

fn pure_core_tick(robot: Robot) {
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let mut core = DaemonCore::new(
        &robot,
        CoreSettings {
            feedback: Feedback::Measured,
            replan_every_tick: true,
            ..CoreSettings::defaults(&robot)
        },
    );
    let mut total = 0;
    let mut state: Option<msg::ComState> = None;
    for k in 0..2400u64 {
        let stamp = 1_000_000_000 + k * 5_000_000;
        let t_s = k as f64 * 0.005;
        let command = controller::TrunkVelocity {
            vx_m_s: if (0.5..8.0).contains(&t_s) { 0.25 } else { 0.0 },
            vy_m_s: if (8.0..9.0).contains(&t_s) { 0.1 } else { 0.0 },
            wz_rad_s: if (3.0..6.0).contains(&t_s) { 0.2 } else { 0.0 },
        };
        let inputs = walkgen::daemon::TickInputs {
            command: Some(msg::VelocityCommand::new(k + 1, stamp, command)),
            state,
        };
        let plan = (k == 1300).then(|| plan_message(&core, stamp));
        let goal = (k == 1900).then(|| {
            let goal = walkgen::geometry::Pose2::new(0.3, 0.0, 0.0);
            msg::GoalPose::new(1, stamp, goal, PlanFrame::Support)
        });
        let (report, n) = armed(|| {
            if let Some(p) = &plan {
                core.offer_plan(1, p, stamp);
            }
            if let Some(g) = &goal {
                core.offer_goal(1, g, stamp);
            }
            core.tick(k, stamp, &inputs, solver.as_mut())
        });
        assert!(report.qp_error.is_none());
        if k >= 10 {
            total += n;
        }
        let com = TrackedReference::from(core.reference()).com.unwrap();
        state = Some(msg::ComState::new(k + 2, stamp + 5_000_000, 1, &com, 0.814));
    }
    assert_eq!(total, 0);
    assert!(core.counters().steps >= 10);
    let plans = core.counters().plans;
    assert_eq!(
        (plans.plans_accepted, plans.goals_accepted),
        (1, 1),
        "{:?}",
        core.plan_rejection()
    );
}

#[test]
fn the_guards_fault_allocates_nothing() {
    // A state that runs away (the guard faults), then one at rest on the feet (it recovers
    // by itself), then a runaway again and a reset command: every tick of the fault path,
    // entering, frozen, leaving, armed.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let robot = Robot::load(&root.join("robots/hrp2.toml")).unwrap();
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let mut core = DaemonCore::new(&robot, CoreSettings::defaults(&robot));
    let (rest, _, _) = controller::initial_configuration(&robot);
    let mut total = 0;
    let mut faults = 0;
    for k in 0..1200u64 {
        let stamp = 1_000_000_000 + k * 5_000_000;
        let t_s = k as f64 * 0.005;
        let mut com = rest;
        if (1.0..2.0).contains(&t_s) || (3.0..3.5).contains(&t_s) {
            com.y[1] = 1.5;
        }
        let mut command =
            msg::VelocityCommand::new(k + 1, stamp, controller::TrunkVelocity::default());
        if k == 720 {
            command.flags = msg::COMMAND_RESET_FAULT;
        }
        let inputs = walkgen::daemon::TickInputs {
            command: Some(command),
            state: Some(msg::ComState::new(k + 1, stamp, 1, &com, 0.814)),
        };
        let (_, n) = armed(|| core.tick(k, stamp, &inputs, solver.as_mut()));
        if k >= 10 {
            total += n;
        }
        faults += u64::from(core.mode() == msg::mode::FAULT);
    }
    assert_eq!(total, 0);
    assert!(faults > 0 && core.mode() != msg::mode::FAULT);
    assert!(core.counters().guard_faults >= 2, "{:?}", core.counters());
}

/// The 3D state of reference `r` as the robot's next `com_state` (a perfect tracker).
fn reference_state(r: &msg::WalkingReference, seq: u64, stamp_ns: u64) -> msg::ComState {
    let com = TrackedReference::from(r).com.unwrap();
    let mut s = msg::ComState::new(seq, stamp_ns, 1, &com, r.com_position_m[2]);
    s.velocity_m_s[2] = r.com_velocity_m_s[2];
    s
}

/// The daemon's core planning with the NMPC on HRP-2, and the (unused) LMPC solver.
fn hrp2_nmpc_core() -> (DaemonCore, Box<dyn walkgen::qp::QpSolver>) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let robot = Robot::load(&root.join("robots/hrp2.toml")).unwrap();
    let core = DaemonCore::new(&robot, CoreSettings::defaults(&robot))
        .with_nmpc(&robot, hrp2_nmpc())
        .unwrap();
    (core, SolverKind::ActiveSet.build(1, 1))
}

/// The NMPC's settings for HRP-2 (its mass, CoM height and CoP rectangle), as in the README.
fn hrp2_nmpc() -> walkgen::nmpc::NmpcSettings {
    walkgen::nmpc::NmpcSettings {
        mass_kg: 58.0,
        leg_length_m: 0.814,
        slip_weight: 0.0,
        foot_length_m: 0.148,
        foot_width_m: 0.078,
        ..walkgen::nmpc::NmpcSettings::default()
    }
}

/// With `daemon.controller = "nmpc"`: the tick (its feedback at each sample's first tick) and
/// the preparation after publishing allocate nothing, over a walk forward and its stop, with
/// the reference's 3D state fed back; a footstep plan offered on the way is refused
/// (`CONTROLLER_UNSUPPORTED`).
#[test]
fn the_pure_core_nmpc_tick_allocates_nothing() {
    let (mut core, mut solver) = hrp2_nmpc_core();
    let mut total = 0;
    let mut state: Option<msg::ComState> = None;
    for k in 0..2400u64 {
        let stamp = 1_000_000_000 + k * 5_000_000;
        let t_s = k as f64 * 0.005;
        let command = controller::TrunkVelocity {
            vx_m_s: if (0.5..8.0).contains(&t_s) { 0.2 } else { 0.0 },
            vy_m_s: 0.0,
            wz_rad_s: 0.0,
        };
        let inputs = walkgen::daemon::TickInputs {
            command: Some(msg::VelocityCommand::new(k + 1, stamp, command)),
            state,
        };
        let plan = (k == 1300).then(|| two_step_plan(stamp));
        let (report, n) = armed(|| {
            if let Some(p) = &plan {
                core.offer_plan(1, p, stamp);
            }
            let report = core.tick(k, stamp, &inputs, solver.as_mut());
            core.after_publish();
            report
        });
        assert!(
            report.qp_error.is_none() && core.fault().is_none(),
            "tick {k}"
        );
        total += n;
        state = Some(reference_state(core.reference(), k + 2, stamp + 5_000_000));
    }
    assert_eq!(total, 0);
    let c = core.counters();
    assert!(c.steps >= 8, "{c:?}");
    assert_eq!(c.replans, 2400 / 20);
    assert_eq!(c.plans.plans_rejected, 1);
    assert_eq!(
        core.plan_rejection().code,
        msg::plan_rejection::CONTROLLER_UNSUPPORTED
    );
    assert!(
        core.reference().com_position_m[0] > 1.0,
        "{:?}",
        core.reference().com_position_m
    );
}

/// With the NMPC, the fault path: a robot that says it fell (the guard faults), then stands
/// at rest on the frozen feet (the fault ends, the NMPC restarts standing there) and walks
/// again; every tick, and every preparation after it, armed.
#[test]
fn the_nmpc_fault_and_its_recovery_allocate_nothing() {
    let (mut core, mut solver) = hrp2_nmpc_core();
    let mut total = 0;
    let mut state: Option<msg::ComState> = None;
    let mut frozen = None;
    for k in 0..1400u64 {
        let stamp = 1_000_000_000 + k * 5_000_000;
        let t_s = k as f64 * 0.005;
        let command = controller::TrunkVelocity {
            vx_m_s: 0.2,
            vy_m_s: 0.0,
            wz_rad_s: 0.0,
        };
        if let Some(s) = state.as_mut() {
            if (3.0..3.05).contains(&t_s) {
                s.flags |= msg::COM_STATE_FALLEN;
            }
            if (3.05..3.4).contains(&t_s) {
                let f: &msg::WalkingReference = frozen.get_or_insert(*core.reference());
                let rest = controller::LipmState::at_rest(f.cop_m[0], f.cop_m[1]);
                *s = msg::ComState::new(s.seq, stamp, 1, &rest, f.com_position_m[2]);
            }
        }
        let inputs = walkgen::daemon::TickInputs {
            command: Some(msg::VelocityCommand::new(k + 1, stamp, command)),
            state,
        };
        let (_, n) = armed(|| {
            core.tick(k, stamp, &inputs, solver.as_mut());
            core.after_publish();
        });
        if k >= 10 {
            total += n;
        }
        state = Some(reference_state(core.reference(), k + 2, stamp + 5_000_000));
    }
    assert_eq!(total, 0);
    let c = core.counters();
    assert_eq!(c.guard_faults, 1, "{c:?}");
    assert_ne!(core.mode(), msg::mode::FAULT);
    assert!(c.steps >= 6, "{c:?}");
}

/// Two footholds ahead in the support frame, well formed (the NMPC refuses any plan).
fn two_step_plan(now_ns: u64) -> msg::FootstepPlan {
    let mut plan = FootstepPlan::new(PlanEnd::Stop);
    for (i, foot) in [walkgen::robot::Foot::Right, walkgen::robot::Foot::Left]
        .into_iter()
        .enumerate()
    {
        let pose = walkgen::geometry::Pose2::new(0.1 * (i + 1) as f64, 0.0, 0.0);
        plan.push(Foothold { foot, pose }).unwrap();
    }
    msg::FootstepPlan::new(1, now_ns, &plan, PlanFrame::Support, None)
}
