//! `config/walkgen.toml`: the shipped file loads, and a bad key or value stops every process at
//! start with the file and the key named.

use std::path::{Path, PathBuf};
use std::process::Command;

use walkgen::config::WalkgenConfig;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn parse(text: &str) -> Result<WalkgenConfig, String> {
    WalkgenConfig::parse(text, Path::new("/etc/walkgen/test.toml")).map_err(|e| e.to_string())
}

#[test]
fn the_shipped_config_loads_with_its_documented_defaults() {
    let c = WalkgenConfig::load(&repo().join("config/walkgen.toml")).unwrap();
    let d = WalkgenConfig::default();
    // The shipped file is the defaults but for the plant: the realistic tracker of a real
    // HRP-2 (FakeRobotSettings::realistic()) with the whole robot of the URDF as its body, and
    // the daemon configured for it: the lead for its CoP lag, its estimator's velocity filter
    // undone; the code's defaults are the ideal plant.
    assert_eq!(
        c.fake_robot,
        walkgen::fake_robot::FakeRobotSettings {
            body: walkgen::fake_robot::PlantBody::MultiBody,
            ..walkgen::fake_robot::FakeRobotSettings::realistic()
        }
    );
    assert_eq!(c.daemon.tracker_cop_lag_s, c.fake_robot.cop_lag_s);
    assert_eq!(c.daemon.state_velocity_filter, c.fake_robot.velocity_filter);
    assert_eq!(d.daemon.tracker_cop_lag_s, 0.0);
    let ideal_daemon = walkgen::daemon::DaemonSettings {
        tracker_cop_lag_s: 0.0,
        state_velocity_filter: 0.0,
        ..c.daemon.clone()
    };
    assert_eq!(ideal_daemon, d.daemon);
    assert_eq!(c.rt, d.rt);
    assert_eq!(c.ipc, d.ipc);
    assert_eq!(c.record, d.record);
    // The tracker's stand-in runs real-time, one priority below the daemon; by default nothing.
    assert_eq!(d.fake_robot_rt, None);
    assert_eq!(
        c.fake_robot_rt.and_then(|rt| rt.fifo_priority),
        d.rt.fifo_priority.map(|p| p - 1)
    );
    assert!(c.robot.ends_with("robots/hrp2.toml") && c.robot.exists());
    // An empty file is the defaults, the robot relative to the file's folder.
    let e = parse("").unwrap();
    assert_eq!(e.robot, Path::new("/etc/walkgen/../robots/hrp2.toml"));
}

#[test]
fn each_bad_key_or_value_is_named() {
    for (text, key) in [
        ("[daemon]\nreplan_every_tik = true\n", "replan_every_tik"),
        ("[daemon]\nfeedback = \"estimated\"\n", "feedback"),
        ("[daemon]\ntick = \"sensor\"\n", "tick"),
        (
            "[daemon]\nstatus_period_ms = 0\n",
            "daemon.status_period_ms",
        ),
        ("[daemon]\nstate_stale_ms = 0\n", "daemon.state_stale_ms"),
        (
            "[daemon]\ntracker_cop_lag_s = 0.5\n",
            "daemon.tracker_cop_lag_s",
        ),
        ("[daemon]\nstop_timeout_s = -1.0\n", "daemon.stop_timeout_s"),
        (
            "[daemon]\nstate_velocity_filter = 1.0\n",
            "daemon.state_velocity_filter",
        ),
        (
            "[daemon]\ncommand_timeout_ms = 0\n",
            "daemon.command_timeout_ms",
        ),
        (
            "[daemon]\ncommand_stale_ms = 5\n",
            "daemon.command_stale_ms",
        ),
        (
            "[daemon]\nstate_stale_ms = 50\nstate_timeout_ms = 40\n",
            "daemon.state_timeout_ms",
        ),
        (
            "[daemon]\nstate_max_jump_m = nan\n",
            "daemon.state_max_jump_m",
        ),
        (
            "[daemon]\nstate_max_jump_m = 3.0\n",
            "daemon.state_max_jump_m",
        ),
        (
            "[daemon]\nqp_fault_stop_ms = 5000\n",
            "daemon.qp_fault_stop_ms",
        ),
        ("[daemon]\ncommand_timeout_ms = -5\n", "command_timeout_ms"),
        ("[daemon]\nsolver = \"osqp\"\n", "solver"),
        ("[rt]\nfifo_priority = 120\n", "rt.fifo_priority"),
        (
            "[fake_robot_rt]\nfifo_priority = 0\n",
            "fake_robot_rt.fifo_priority",
        ),
        (
            "[fake_robot_rt]\ntimer_slack_ns = 0\n",
            "fake_robot_rt.timer_slack_ns",
        ),
        ("[fake_robot_rt]\npriority = 40\n", "priority"),
        ("[ipc]\ndomain = \"a/b\"\n", "ipc.domain"),
        ("[ipc]\nservice_prefix = \"\"\n", "ipc.service_prefix"),
        ("[fake_robot]\ncop_lag_s = -0.1\n", "fake_robot.cop_lag_s"),
        (
            "[fake_robot.noise]\nvelocity_std_m_s = nan\n",
            "fake_robot.noise.velocity_std_m_s",
        ),
        (
            "[fake_robot.stabilizer]\nintegral_time_s = -2.0\n",
            "fake_robot.stabilizer.integral_time_s",
        ),
        (
            "[fake_robot]\nvelocity_filter = 1.5\n",
            "fake_robot.velocity_filter",
        ),
        ("[record]\nqueue_entries = 10\n", "record.queue_entries"),
        ("[record]\nsegment_max_mb = 0\n", "record.segment_max_mb"),
        ("[record]\nsegment_max_s = 0\n", "record.segment_max_s"),
        (
            "[record]\nscene_every_ticks = 0\n",
            "record.scene_every_ticks",
        ),
        ("[record]\ncompression = \"lz4\"\n", "compression"),
        ("[record]\nsegment_s = 5\n", "segment_s"),
        ("[daemon]\ncontroller = \"mpc\"\n", "controller"),
        ("[nmpc]\nhorizon = 0\n", "nmpc.horizon"),
        ("[nmpc]\nslip_weight = -1.0\n", "nmpc.slip_weight"),
        ("[nmpc]\nsteps = 4\n", "steps"),
        ("[telemetry]\nport = 1\n", "telemetry"),
        ("robot = 3\n", "robot"),
    ] {
        let e = parse(text).expect_err(text);
        assert!(e.contains(key), "{text:?}: {e}");
        assert!(e.contains("/etc/walkgen/test.toml"), "{e}");
    }
}

/// `daemon.controller = "nmpc"` refuses, naming the key, each option only the LMPC has; the
/// same options pass with the LMPC, and the NMPC's own keys load.
#[test]
fn an_nmpc_config_with_an_lmpc_only_option_is_refused_by_name() {
    let nmpc = "[daemon]\ncontroller = \"nmpc\"\n";
    for (extra, key) in [
        ("solver = \"clarabel\"\n", "daemon.solver"),
        ("replan_every_tick = false\n", "daemon.replan_every_tick"),
        ("tracker_cop_lag_s = 0.05\n", "daemon.tracker_cop_lag_s"),
        ("[fake_robot]\nbody = \"multibody\"\n", "fake_robot.body"),
    ] {
        let text = format!("{nmpc}{extra}");
        let e = parse(&text).expect_err(&text);
        assert!(e.contains(key) && e.contains("nmpc"), "{text:?}: {e}");
        parse(&format!("[daemon]\ncontroller = \"lmpc\"\n{extra}")).unwrap();
    }
    let c = parse(&format!(
        "{nmpc}[nmpc]\nleg_length_m = 0.814\nsqp_iterations = 2\n"
    ))
    .unwrap();
    assert_eq!(c.daemon.controller, walkgen::daemon::ControllerKind::Nmpc);
    assert_eq!(c.nmpc.leg_length_m, 0.814);
    assert_eq!(c.nmpc.sqp_iterations, 2);
    assert_eq!(
        c.nmpc.horizon,
        walkgen::nmpc::NmpcSettings::default().horizon
    );
    assert_eq!(
        WalkgenConfig::default().daemon.controller,
        walkgen::daemon::ControllerKind::Lmpc
    );
}

#[test]
fn every_process_refuses_a_bad_config_at_start() {
    // Processes: not beside the fault suite, which runs alone.
    let _machine = crate::live::shared();
    let _machine = crate::live::shared();
    let dir = std::env::temp_dir().join(format!("wgcfg{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[daemon]\nstatus_period_ms = 0\n").unwrap();
    for sub in ["daemon", "fake-robot", "teleop"] {
        let out = Command::new(env!("CARGO_BIN_EXE_walkgen"))
            .args([sub, "--config"])
            .arg(&bad)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{sub}: {stderr}");
        assert!(
            stderr.contains("daemon.status_period_ms"),
            "{sub}: {stderr}"
        );
        assert!(stderr.contains("bad.toml"), "{sub}: {stderr}");
    }
    let missing = Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .args(["daemon", "--config"])
        .arg(dir.join("none.toml"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("none.toml"));
    let _ = std::fs::remove_dir_all(&dir);
}
