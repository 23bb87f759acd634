//! The daemon with `daemon.controller = "nmpc"` end to end: `walkgen demo` (the daemon, the
//! fake robot and the teleop as separate processes over real iceoryx2) walking forward and
//! stopping on the NMPC's references, its recording replayed bit for bit, and the start-up
//! refusals of a robot the point mass cannot stand for, each naming its key.

use std::process::Command;

use crate::e2e::{demo_with, scenario};
use crate::live::{Live, repo};

/// The `com_z` column of the demo's `trajectory.csv` (the references' CoM height).
fn com_heights(live: &Live) -> Vec<f64> {
    let text = std::fs::read_to_string(live.dir.join("demo/trajectory.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "com_z").unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn the_nmpc_daemon_walks_the_fake_robot_forward_in_3d() {
    // The shipped setup for HRP-2 (README "The NMPC in the daemon").
    let live = Live::new("nmpc");
    let path = scenario(
        &live.dir,
        "walk.toml",
        "duration_s = 9.0\n[[command]]\nt_s = 0.5\nvx = 0.2\n[[command]]\nt_s = 5.5\nvx = 0.0\n",
    );
    let s = demo_with(&live, &repo().join("config/nmpc.toml"), &path);
    assert_eq!(s["fallen"], false, "{s}");
    assert_eq!(s["violations"], 0, "{s}");
    assert_eq!(s["qp_failures"], 0, "{s}");
    assert_eq!(s["final"]["support"], "DS", "{s}");
    assert!(s["steps"].as_u64().unwrap() >= 5, "{s}");
    // The CoP at each feedback lies inside its own support, shrunk by cop_margin_m.
    let margin = s["min_cop_margin_m"].as_f64().unwrap();
    assert!(margin > 0.0, "min_cop_margin_m {margin}: {s}");
    // 0.2 m/s for 5 s, with the 0.4 s start and the closing step.
    let x = s["final"]["com_m"][0].as_f64().unwrap();
    let y = s["final"]["com_m"][1].as_f64().unwrap();
    assert!(
        (0.7..1.4).contains(&x) && y.abs() < 0.05,
        "ended at ({x}, {y})"
    );
    // The CoM height is the NMPC's: it varies, within bounds around the leg length.
    let z = com_heights(&live);
    let (lo, hi) = z
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    assert!(hi - lo > 2e-3, "com_z {lo}..{hi} does not vary");
    assert!(lo > 0.78 && hi < 0.83, "com_z {lo}..{hi}");
    let daemon = live.report("demo/daemon-report.json");
    assert_eq!(daemon["exit"], "stopped", "{daemon}");
    for key in ["qp_failures", "cop_corrections", "fault_stops"] {
        assert_eq!(daemon[key], 0, "{key}: {daemon}");
    }
    // The feedback phase is timed: solve_us is the core's time at the feedback ticks.
    let solve = &daemon["solve_us"];
    assert!(solve["p50"].as_f64().unwrap() > 0.0, "solve_us {solve}");
    for key in ["rejected", "jumped", "timeouts"] {
        assert_eq!(daemon["states"][key], 0, "states.{key}: {daemon}");
    }
    // The recording replays: the NMPC's ticks are a pure function of the recorded inputs.
    let replay = Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .arg("replay")
        .arg(live.dir.join("demo/daemon.mcap"))
        .output()
        .unwrap();
    assert!(
        replay.status.success(),
        "{}",
        String::from_utf8_lossy(&replay.stderr)
    );
}

/// A daemon with `controller = "nmpc"` refuses at start, naming the key, a contact rectangle
/// larger than the robot's CoP rectangle and a leg length far from its CoM height.
#[test]
fn the_nmpc_daemon_refuses_a_robot_it_cannot_stand_for() {
    for (extra, key) in [
        (
            "foot_length_m = 0.2\nfoot_width_m = 0.078\n",
            "nmpc.foot_length_m",
        ),
        (
            "foot_length_m = 0.148\nfoot_width_m = 0.078\nleg_length_m = 1.0\n",
            "nmpc.leg_length_m",
        ),
    ] {
        let mut live = Live::new("nmpcbad");
        live.use_config(&format!("[daemon]\ncontroller = \"nmpc\"\n[nmpc]\n{extra}"));
        let mut args = vec!["daemon".to_string()];
        args.extend(live.common());
        let out = Command::new(env!("CARGO_BIN_EXE_walkgen"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{extra}: {stderr}");
        assert!(stderr.contains(key), "{extra}: {stderr}");
    }
}
