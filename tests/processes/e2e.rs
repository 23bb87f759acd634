//! End-to-end: the real `walkgen` binaries as separate processes over real iceoryx2 services,
//! each test on its own domain (shared memory and root path removed afterwards, even on
//! failure), bounded in time, with no timing assertions.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::live::{Live, repo, signal, wait_for, watch_references};
use walkgen::ipc::Ipc;
use walkgen::msg;

pub(crate) fn scenario(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn demo(live: &Live, scenario_path: &str) -> serde_json::Value {
    demo_with(live, &repo().join("config/walkgen.toml"), scenario_path)
}

pub(crate) fn demo_with(live: &Live, config: &Path, scenario_path: &str) -> serde_json::Value {
    let out = live.dir.join("demo");
    let status = Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .args(["demo", "--config"])
        .arg(config)
        .args(["--scenario", scenario_path, "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    let logs: String = ["daemon", "fake-robot", "teleop"]
        .iter()
        .map(|n| std::fs::read_to_string(out.join(format!("{n}.log"))).unwrap_or_default())
        .collect();
    assert!(status.success(), "walkgen demo failed: {status}\n{logs}");
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let rows = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(rows.lines().count() > 1000, "too few trajectory rows");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn the_demo_walks_the_commanded_distance_without_violation() {
    let live = Live::new("walk");
    let path = scenario(
        &live.dir,
        "walk.toml",
        "duration_s = 9.0\n[[command]]\nt_s = 0.5\nvx = 0.3\n[[command]]\nt_s = 5.5\nvx = 0.0\n",
    );
    let s = demo(&live, &path);
    assert_eq!(s["fallen"], false, "{s}");
    assert_eq!(s["violations"], 0, "{s}");
    assert_eq!(s["qp_failures"], 0, "{s}");
    assert_eq!(s["final"]["support"], "DS", "{s}");
    // It ends once the robot stands still, not at the scenario's end.
    let speed = s["final"]["com_speed_m_s"].as_f64().unwrap();
    assert!(speed < walkgen::daemon::SETTLED_SPEED_M_S, "{s}");
    // 0.3 m/s for 5 s, with the start and the stop (the offline run of the same command
    // walks 1.45 m).
    let x = s["final"]["com_m"][0].as_f64().unwrap();
    let y = s["final"]["com_m"][1].as_f64().unwrap();
    assert!(
        (1.15..1.8).contains(&x) && y.abs() < 0.05,
        "ended at ({x}, {y})"
    );
    assert!(s["steps"].as_u64().unwrap() >= 6, "{s}");
    // The recorded CoP is the commanded one: it leads the plan by the tracker's lag
    // (`daemon.tracker_cop_lag_s`) and may use the safety margin, never more than the sole.
    let margin = s["robot"]["cop_margin_m"].as_f64().unwrap();
    assert!(
        s["min_cop_margin_m"].as_f64().unwrap() > -margin - 1e-6,
        "{s}"
    );
    assert!(s["ipc_latency_us"]["p50"].as_f64().unwrap() > 0.0, "{s}");
    assert_eq!(
        (&s["tick"], &s["clock_fallback_ticks"]),
        (&"clock".into(), &0.into())
    );
}

#[test]
fn the_demo_runs_open_loop_with_model_feedback() {
    // The way pattern generators run on HRP-2: the plan's own state, the robot's stabilizer
    // closing the loop. No reference comes from a state, so there is no state latency.
    let live = Live::new("model");
    let config = live.dir.join("model.toml");
    std::fs::write(
        &config,
        format!(
            "robot = {:?}\n[daemon]\nfeedback = \"model\"\ntracker_cop_lag_s = 0.05\n\
             [fake_robot]\ncop_lag_s = 0.05\n[fake_robot.stabilizer]\nenabled = true\n",
            repo().join("robots/hrp2.toml").display().to_string()
        ),
    )
    .unwrap();
    let path = scenario(
        &live.dir,
        "walk.toml",
        "duration_s = 7.0\n[[command]]\nt_s = 0.5\nvx = 0.3\n[[command]]\nt_s = 3.5\nvx = 0.0\n",
    );
    let s = demo_with(&live, &config, &path);
    assert_eq!(s["fallen"], false, "{s}");
    assert_eq!(s["violations"], 0, "{s}");
    assert_eq!(s["qp_failures"], 0, "{s}");
    assert!(s["steps"].as_u64().unwrap() >= 4, "{s}");
    assert!(s["ipc_latency_us"].is_null(), "{s}");
}

#[test]
fn the_demo_walks_with_the_tick_started_by_the_robot_state() {
    // The shipped configuration with `daemon.tick = "state"`: the daemon ticks on the fake
    // robot's states (its own 5 ms clock), the clock only as a watchdog.
    let live = Live::new("statetick");
    let shipped = std::fs::read_to_string(repo().join("config/walkgen.toml")).unwrap();
    let text = shipped
        .replacen(
            "robot = \"../robots/hrp2.toml\"",
            &format!(
                "robot = {:?}",
                repo().join("robots/hrp2.toml").display().to_string()
            ),
            1,
        )
        .replacen("tick = \"clock\"", "tick = \"state\"", 1);
    assert!(
        text.contains("tick = \"state\""),
        "the shipped file changed"
    );
    let config = live.dir.join("state.toml");
    std::fs::write(&config, text).unwrap();
    let path = scenario(
        &live.dir,
        "walk.toml",
        "duration_s = 7.0\n[[command]]\nt_s = 0.5\nvx = 0.3\n[[command]]\nt_s = 3.5\nvx = 0.0\n",
    );
    let s = demo_with(&live, &config, &path);
    assert_eq!(s["tick"], "state", "{s}");
    assert_eq!(s["fallen"], false, "{s}");
    assert_eq!(s["violations"], 0, "{s}");
    assert_eq!(s["qp_failures"], 0, "{s}");
    assert_eq!(s["final"]["support"], "DS", "{s}");
    assert!(s["steps"].as_u64().unwrap() >= 4, "{s}");
    let x = s["final"]["com_m"][0].as_f64().unwrap();
    assert!((0.6..1.3).contains(&x), "ended at x {x}");
    // Every reference is computed from a state: the watchdog fires only when the robot (a
    // SCHED_OTHER process) misses its cycle, a handful of ticks at most on a loaded machine.
    let daemon = live.report("demo/daemon-report.json");
    let ticks = daemon["ticks"].as_u64().unwrap();
    let fallbacks = s["clock_fallback_ticks"].as_u64().unwrap();
    assert!(
        fallbacks * 20 < ticks,
        "{fallbacks} clock ticks of {ticks}\n{s}"
    );
    assert_eq!(daemon["clock_fallback_ticks"].as_u64(), Some(fallbacks));
    // The tick's stages: each is a part of some tick, so none lasts longer than the longest
    // tick; the core tick (which replans) takes time, and the status ran on some ticks.
    let stages = &daemon["tick_stages_us"];
    let us = |stage: &str, key: &str| stages[stage][key].as_f64().unwrap();
    for stage in [
        "commands",
        "states",
        "plans",
        "goals",
        "core",
        "reference",
        "notify",
        "after_publish",
        "status",
    ] {
        assert!(
            us(stage, "max") <= us("wall", "max") + 1.0,
            "{stage} longer than the longest tick: {stages}"
        );
    }
    assert!(us("core", "p50") >= 1.0, "{stages}");
    assert!(us("status", "max") > 0.0, "{stages}");
    assert!(us("wall", "p50") >= us("core", "p50"), "{stages}");
    let robot = live.report("demo/fake-robot-report.json");
    assert!(
        robot["ipc_latency_us"]["p50"].as_f64().unwrap() > 0.0,
        "{robot}"
    );
}

#[test]
fn the_demo_absorbs_a_push_by_stepping() {
    let live = Live::new("push");
    let path = scenario(
        &live.dir,
        "push.toml",
        "duration_s = 9.0\n[[command]]\nt_s = 0.5\nvx = 0.2\n[[command]]\nt_s = 6.0\nvx = 0.0\n\
         [[push]]\nt_s = 3.0\ndvy = 0.05\n",
    );
    let s = demo(&live, &path);
    assert_eq!(s["pushes"], 1, "{s}");
    assert_eq!(s["fallen"], false, "{s}");
    assert_eq!(s["violations"], 0, "{s}");
    assert_eq!(s["final"]["support"], "DS", "{s}");
    // Pushed to the left, the robot ends left of its straight line (unpushed it ends within
    // 1 cm of y = 0).
    let y = s["final"]["com_m"][1].as_f64().unwrap();
    assert!(y > 0.015, "final lateral position {y}");
}

#[test]
fn a_robot_pushed_over_lies_where_it_fell_and_the_demo_reports_the_fall() {
    let live = Live::new("fall");
    let path = scenario(
        &live.dir,
        "fall.toml",
        "duration_s = 6.0\n[[command]]\nt_s = 0.5\nvx = 0.2\n[[push]]\nt_s = 3.0\ndvy = 1.5\n",
    );
    // The demo exits 0: the fall is the run's result.
    let s = demo(&live, &path);
    assert_eq!(s["fallen"], true, "{s}");
    let fell_at_s = s["fell_at_s"].as_f64().expect("fell_at_s");
    assert!((3.0..3.5).contains(&fell_at_s), "{s}");
    let read = |name: &str| -> serde_json::Value {
        let text = std::fs::read_to_string(live.dir.join("demo").join(name)).unwrap();
        serde_json::from_str(&text).unwrap()
    };
    // The daemon, in fault, exits at the stop request without waiting for a stop.
    let daemon = read("daemon-report.json");
    assert_eq!(daemon["exit"], "robot-fallen", "{daemon}");
    // Lying where it reached the ground (0.5 s after its fall, at 1-2 m/s): 3 s later its CoM
    // has not run away (it diverged to 1e55 m when the pendulum went on after the fall).
    let robot = read("fake-robot-report.json");
    let com: Vec<f64> = robot["final_com_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(com[0].abs() < 2.0 && com[1].abs() < 2.0, "{robot}");
}

#[test]
fn a_killed_fake_robot_is_replaced_and_the_walk_goes_on() {
    let mut live = Live::new("kill");
    let ipc = Ipc::join(&live.settings, "e2e").unwrap();
    let refs = ipc.reference_receiver().unwrap();
    let daemon = live.start(&["daemon", "--report", &live.path("daemon.json")], "daemon");
    let first = live.start(&["fake-robot"], "robot1");
    let teleop = live.start(&["teleop", "--vx", "0.2", "--duration-s", "60"], "teleop");
    // Walk until a few steps have landed.
    let r = watch_references(&refs, Duration::from_secs(30), |r| r.step_index >= 3)
        .expect("no reference");
    assert!(
        r.step_index >= 3,
        "not walking: {r:?}\n{}",
        live.log("daemon")
    );
    live.kill(first);
    let x_at_kill = r.com_position_m[0];
    let second = live.start(
        &["fake-robot", "--report", &live.path("robot2.json")],
        "robot2",
    );
    let r = watch_references(&refs, Duration::from_secs(30), |r| {
        r.step_index >= 7 && r.state_seq > 0 && r.flags & msg::REFERENCE_FROM_MODEL == 0
    })
    .expect("no reference after the restart");
    assert!(r.step_index >= 7, "the walk stopped: {r:?}");
    assert!(r.com_position_m[0] > x_at_kill + 0.3, "{r:?}");
    assert!(
        live.log("robot2")
            .contains("starting from its newest reference"),
        "{}",
        live.log("robot2")
    );
    assert!(live.terminate(teleop, Duration::from_secs(10)).success());
    assert!(live.terminate(daemon, Duration::from_secs(20)).success());
    assert!(live.terminate(second, Duration::from_secs(10)).success());
    let report = live.report("robot2.json");
    assert_eq!(report["fallen"], false, "{report}");
    assert_eq!(report["violations"], 0, "{report}");
    assert!(report["touchdowns"].as_u64().unwrap() >= 3, "{report}");
}

#[test]
fn sigterm_while_walking_stops_in_double_support_then_exits_0() {
    let mut live = Live::new("term");
    let ipc = Ipc::join(&live.settings, "e2e").unwrap();
    let refs = ipc.reference_receiver().unwrap();
    let states = ipc.state_receiver().unwrap();
    let daemon = live.start(&["daemon", "--report", &live.path("daemon.json")], "daemon");
    let robot = live.start(
        &["fake-robot", "--report", &live.path("robot.json")],
        "robot",
    );
    let teleop = live.start(&["teleop", "--vx", "0.3", "--duration-s", "60"], "teleop");
    let r = watch_references(&refs, Duration::from_secs(30), |r| {
        r.phase == msg::phase::SINGLE && r.step_index >= 2
    })
    .expect("no reference");
    assert_eq!(r.phase, msg::phase::SINGLE, "not walking");
    // The teleop keeps commanding 0.3 m/s: the stop comes from the signal alone.
    signal(&live.children[daemon], libc::SIGTERM);
    let last = watch_references(&refs, Duration::from_secs(20), |r| {
        r.phase == msg::phase::STANDING && r.flags & msg::REFERENCE_STOPPING != 0
    })
    .expect("no reference after SIGTERM");
    assert_eq!(last.phase, msg::phase::STANDING, "{last:?}");
    assert!(last.flags & msg::REFERENCE_STOPPING != 0);
    assert!(last.step_index > r.step_index, "no stopping steps");
    // It exits once the CoM has settled, not at the first standing reference (where it still
    // moved 54-59 mm/s sideways): the last reference and the last state before the exit are
    // at rest.
    let speed = |v: [f64; 3]| v[0].hypot(v[1]);
    let (mut final_ref, mut final_state) = (last, None);
    let start = Instant::now();
    let status = loop {
        refs.wait(Duration::from_millis(20));
        refs.drain(|r| final_ref = *r).unwrap();
        states.drain(|s| final_state = Some(*s)).unwrap();
        if let Some(status) = live.children[daemon].try_wait().unwrap() {
            break status;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the daemon did not exit"
        );
    };
    assert!(status.success(), "{status}\n{}", live.log("daemon"));
    assert_eq!(final_ref.phase, msg::phase::STANDING, "{final_ref:?}");
    assert!(
        speed(final_ref.com_velocity_m_s) < 0.005,
        "exited with the planned CoM at {:?} m/s",
        final_ref.com_velocity_m_s
    );
    assert!(
        speed(last.com_velocity_m_s) > speed(final_ref.com_velocity_m_s),
        "{last:?}"
    );
    let final_state = final_state.expect("no CoM state");
    // The published velocity is the estimator's, filtered and noisy (1 mm/s).
    assert!(
        speed(final_state.velocity_m_s) < 0.01,
        "exited with the measured CoM at {:?} m/s",
        final_state.velocity_m_s
    );
    let daemon_report = live.report("daemon.json");
    assert_eq!(daemon_report["exit"], "stopped");
    assert_eq!(daemon_report["cop_corrections"], 0, "{daemon_report}");
    // The teleop's commands queued while the daemon started are dropped, not counted stale.
    assert_eq!(daemon_report["commands"]["stale"], 0, "{daemon_report}");
    assert!(live.terminate(teleop, Duration::from_secs(10)).success());
    assert!(live.terminate(robot, Duration::from_secs(10)).success());
    let report = live.report("robot.json");
    assert_eq!(report["fallen"], false, "{report}");
    assert_eq!(report["violations"], 0, "{report}");
    // Their stderr went to files: plain text, no colour escapes.
    for log in ["daemon", "robot"] {
        let text = live.log(log);
        assert!(!text.is_empty(), "{log}.log is empty");
        assert!(!text.contains('\x1b'), "ANSI escapes in {log}.log:\n{text}");
    }
}

#[test]
fn the_keyboard_teleop_publishes_what_is_typed() {
    // A real terminal: `script` (util-linux) runs the teleop on a pseudo-terminal and types.
    let live = Live::new("keys");
    let ipc = Ipc::join(&live.settings, "e2e").unwrap();
    let commands = ipc.command_receiver().unwrap();
    let teleop = format!(
        "{} teleop {}",
        env!("CARGO_BIN_EXE_walkgen"),
        live.common().join(" ")
    );
    let mut child = Command::new("script")
        .args(["-qfc", &teleop, "/dev/null"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("script(1) from util-linux");
    let mut keys = child.stdin.take().unwrap();
    let mut seen = Vec::new();
    let mut type_and_collect = |bytes: &[u8], seen: &mut Vec<msg::VelocityCommand>| {
        use std::io::Write;
        keys.write_all(bytes).unwrap();
        keys.flush().unwrap();
        let start = Instant::now();
        while start.elapsed() < Duration::from_millis(700) {
            commands.wait(Duration::from_millis(50));
            commands.drain(|c| seen.push(*c)).unwrap();
        }
    };
    type_and_collect(b"", &mut seen); // the teleop starts
    type_and_collect(b"ww", &mut seen);
    type_and_collect(b"\x1b[D", &mut seen); // left arrow: turn left
    type_and_collect(b"x", &mut seen);
    let status = wait_for(&mut child, Duration::from_secs(10));
    assert!(status.success(), "{status}");
    // Its live line (the terminal's output, a few kB) says that no daemon answers: none runs.
    let mut screen = String::new();
    std::io::Read::read_to_string(&mut child.stdout.take().unwrap(), &mut screen).unwrap();
    assert!(screen.contains("sent vx +0.10 m/s"), "{screen}");
    assert!(screen.contains("no daemon answers"), "{screen}");
    let has = |vx: f64, wz: f64| {
        seen.iter()
            .any(|c| (c.vx_m_s - vx).abs() < 1e-9 && (c.wz_rad_s - wz).abs() < 1e-9)
    };
    assert!(has(0.10, 0.0), "no vx 0.1 after 'ww': {seen:?}");
    assert!(has(0.10, 0.1), "no turn after the left arrow");
    let last = seen.last().expect("no command");
    assert_eq!((last.vx_m_s, last.vy_m_s, last.wz_rad_s), (0.0, 0.0, 0.0));
    assert!(seen.windows(2).all(|w| w[1].seq > w[0].seq));
}

#[test]
fn a_timed_teleop_ends_with_a_zero_command_not_a_command_timeout() {
    let mut live = Live::new("tele");
    let ipc = Ipc::join(&live.settings, "e2e").unwrap();
    let refs = ipc.reference_receiver().unwrap();
    let status = ipc.status_receiver().unwrap();
    let daemon = live.start(&["daemon"], "daemon");
    let robot = live.start(&["fake-robot"], "robot");
    let teleop = live.start(&["teleop", "--vx", "0.2", "--duration-s", "3"], "teleop");
    let r = watch_references(&refs, Duration::from_secs(30), |r| r.step_index >= 2)
        .expect("no reference");
    assert!(r.step_index >= 2, "not walking: {r:?}");
    let exit = wait_for(&mut live.children[teleop], Duration::from_secs(20));
    assert!(exit.success(), "{exit}\n{}", live.log("teleop"));
    // The robot stops on the teleop's zero command, then stands past the command timeout
    // (500 ms) without the timeout firing: the teleop said stop, it did not go silent.
    let (mut flagged, mut last) = (0, None);
    let mut standing_since = None;
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(20) {
        refs.wait(Duration::from_millis(20));
        refs.drain(|r| flagged += (r.flags & msg::REFERENCE_COMMAND_TIMEOUT != 0) as u32)
            .unwrap();
        status.drain(|s| last = Some(*s)).unwrap();
        let standing = last.is_some_and(|s| s.mode == msg::mode::STANDING);
        match (standing, standing_since) {
            (true, None) => standing_since = Some(Instant::now()),
            (false, _) => standing_since = None,
            _ => {}
        }
        if standing_since.is_some_and(|t| t.elapsed() > Duration::from_millis(1500)) {
            break;
        }
    }
    let last = last.expect("no status");
    assert_eq!(last.mode, msg::mode::STANDING, "{last:?}");
    assert_eq!(last.command_timeouts, 0, "{last:?}");
    assert_ne!(
        last.last_error,
        msg::error_code::COMMAND_TIMEOUT,
        "{last:?}"
    );
    assert_eq!(flagged, 0, "references flagged REFERENCE_COMMAND_TIMEOUT");
    assert!(live.terminate(daemon, Duration::from_secs(20)).success());
    assert!(live.terminate(robot, Duration::from_secs(10)).success());
}

#[test]
fn a_late_subscriber_gets_the_robot_description() {
    // A tracker that starts after the daemon learns the robot's facts from `robot` within a
    // status period: the LIPM constants, the soles and the command limits of the robot file.
    let mut live = Live::new("robotdesc");
    live.use_config("[daemon]\nfeedback = \"model\"\n");
    let daemon = live.start(&["daemon"], "daemon");
    std::thread::sleep(Duration::from_millis(500));
    let ipc = Ipc::join(&live.settings, "late-tracker").unwrap();
    let rx = ipc.robot_receiver().unwrap();
    let start = Instant::now();
    let mut got = None;
    while got.is_none() && start.elapsed() < Duration::from_secs(5) {
        rx.wait(Duration::from_millis(50));
        rx.drain(|d| got = Some(*d)).unwrap();
    }
    let d = got.unwrap_or_else(|| panic!("no robot description\n{}", live.log("daemon")));
    let robot = walkgen::robot::Robot::load(&repo().join("robots/hrp2.toml")).unwrap();
    assert_eq!(
        d,
        msg::RobotDescription {
            seq: d.seq,
            stamp_ns: d.stamp_ns,
            ..msg::RobotDescription::of(&robot)
        }
    );
    assert_eq!(
        (d.version, d.gravity_m_s2, d.com_height_m),
        (msg::MESSAGE_VERSION, 9.81, 0.814)
    );
    assert!(d.seq >= 1 && d.stamp_ns > 0);
    assert_eq!((d.sole_length_m, d.sole_width_m), (0.2172, 0.138));
    assert!(live.terminate(daemon, Duration::from_secs(10)).success());
}

/// A foot placement of `footsteps.csv`: x, y, yaw.
type Placement = (f64, f64, f64);

/// The first two and the last two foot placements of a demo's `footsteps.csv`.
fn first_and_last_feet(live: &Live) -> ([Placement; 2], [Placement; 2]) {
    let text = std::fs::read_to_string(live.dir.join("demo/footsteps.csv")).unwrap();
    let rows: Vec<Placement> = text
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').skip(3).map(|v| v.parse().unwrap()).collect();
            (c[0], c[1], c[2])
        })
        .collect();
    let n = rows.len();
    ([rows[0], rows[1]], [rows[n - 2], rows[n - 1]])
}

#[test]
fn the_demo_sends_a_scenarios_goal_and_a_command_entry_overrides_its_plan() {
    // A goal relative to the stance: the robot ends standing on it, exactly.
    let live = Live::new("goal");
    let path = scenario(
        &live.dir,
        "goal.toml",
        "duration_s = 9.0\n[[goal]]\nt_s = 0.5\nframe = \"support\"\nx = 0.6\ny = 0.2\nyaw = 0.3\n",
    );
    let s = demo(&live, &path);
    assert_eq!(
        (&s["fallen"], &s["violations"]),
        (&false.into(), &0.into()),
        "{s}"
    );
    let (start, end) = first_and_last_feet(&live);
    let mid = |f: [Placement; 2]| ((f[0].0 + f[1].0) / 2.0, (f[0].1 + f[1].1) / 2.0);
    let (s0, s1) = (mid(start), mid(end));
    let err_m = (s1.0 - s0.0 - 0.6).hypot(s1.1 - s0.1 - 0.2);
    assert!(err_m < 0.01, "stance {s1:?} from {s0:?}: {err_m} m off");
    assert!((end[0].2 - 0.3).abs() < 1e-6 && (end[1].2 - 0.3).abs() < 1e-6);

    // A long sideways plan, then a command entry: it carries the override, the plan is
    // cancelled, and the robot walks forward instead.
    let live = Live::new("override");
    let footholds: Vec<String> = (0..10)
        .map(|i| {
            let (foot, y) = if i % 2 == 0 {
                ("left", 0.32 + 0.05 * i as f64)
            } else {
                ("right", 0.1 + 0.05 * (i - 1) as f64)
            };
            format!("{{ foot = \"{foot}\", x = 0.0, y = {y} }}")
        })
        .collect();
    let path = scenario(
        &live.dir,
        "override.toml",
        &format!(
            "duration_s = 9.0\n[[command]]\nt_s = 3.0\nvx = 0.3\n[[command]]\nt_s = 6.0\nvx = 0.0\n\
             [[plan]]\nt_s = 0.5\nframe = \"support\"\nfootholds = [{}]\n",
            footholds.join(", ")
        ),
    );
    let s = demo(&live, &path);
    assert_eq!(
        (&s["fallen"], &s["violations"]),
        (&false.into(), &0.into()),
        "{s}"
    );
    let x = s["final"]["com_m"][0].as_f64().unwrap();
    let y = s["final"]["com_m"][1].as_f64().unwrap();
    // The plan alone ends half a metre to the left, without moving forward.
    assert!(
        x > 0.4,
        "the command did not take over: ended at ({x}, {y})"
    );
    assert!(y < 0.2, "the plan was not cancelled: ended at ({x}, {y})");
}
