//! The visual-servo client of thesis 2.10 (`scripts/visual_servo.py`, official iceoryx2
//! bindings) driving the live daemon and fake robot (the shipped configuration: the
//! realistic tracker) towards a target, with and without the sway correction (2.70)-(2.71).
//! Checks where the robot ends and what the correction removes from the command, not timing.
//!
//! Ignored by default: it needs the iceoryx2 0.10.0 Python bindings. Asked for (`.ci/run`
//! installs them and runs it so), it fails, never skips, when `python3` cannot import them:
//! `cargo test --profile test-opt --test processes -- --ignored visual_servo`.

use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

use crate::live::{Live, repo, wait_for};

/// How far from the desired camera pose the robot may stand at the end (the client's
/// convergence tolerance is 2 cm on the sway-period mean; the stop adds its own travel).
const END_POSITION_M: f64 = 0.05;
const END_YAW_DEG: f64 = 3.0;
/// The client's own limit on converging; the process gets a little more.
const SERVO_TIMEOUT_S: u64 = 50;

fn require_bindings() {
    match crate::live::python_package("import iceoryx2", "iceoryx2") {
        Ok(v) if v == "0.10.0" => {}
        Ok(v) => panic!("python3 imports iceoryx2 {v}, the test needs 0.10.0"),
        Err(e) => panic!(
            "python3 cannot import the iceoryx2 Python bindings, which this test needs: \
             python3 -m pip install iceoryx2==0.10.0\n{e}"
        ),
    }
}

/// Runs the client to `target` until it reports standing at it; returns its summary.
fn servo(live: &mut Live, target: [f64; 3], extra: &[&str], log: &str) -> Value {
    let summary = live.path(&format!("{log}.json"));
    let stderr = std::fs::File::create(live.dir.join(format!("{log}.log"))).unwrap();
    let ipc_root = live.settings.root_path.clone().unwrap();
    let child = Command::new("python3")
        .arg(repo().join("scripts/visual_servo.py"))
        .args(["--domain", &live.settings.domain])
        .arg("--ipc-root")
        .arg(&ipc_root)
        .arg("--target")
        .args(target.map(|v| v.to_string()))
        .args(["--timeout-s", &SERVO_TIMEOUT_S.to_string()])
        .args(["--summary", &summary])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("spawn python3 scripts/visual_servo.py");
    live.children.push(child);
    let i = live.children.len() - 1;
    let status = wait_for(
        &mut live.children[i],
        Duration::from_secs(SERVO_TIMEOUT_S + 15),
    );
    assert!(
        status.success(),
        "visual_servo.py {extra:?} exited with {status}:\n{}\n--- daemon ---\n{}\n--- fake robot ---\n{}",
        live.log(log),
        live.log("daemon"),
        live.log("fake-robot")
    );
    let text = std::fs::read_to_string(&summary).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn f64_at(v: &Value, path: &[&str]) -> f64 {
    let mut at = v;
    for key in path {
        at = &at[*key];
    }
    at.as_f64()
        .unwrap_or_else(|| panic!("{path:?} missing in {v}"))
}

fn assert_standing_at_target(live: &Live, summary: &Value) {
    let robot = live.log("fake-robot");
    assert_eq!(
        summary["mode"], "STANDING",
        "{summary}\n--- fake robot ---\n{robot}"
    );
    let position = f64_at(summary, &["final_error_standing", "position_m"]);
    let yaw = f64_at(summary, &["final_error_standing", "yaw_deg"]);
    assert!(
        position <= END_POSITION_M && yaw <= END_YAW_DEG,
        "ends {position:.3} m and {yaw:.2} deg from the desired camera pose: {summary}\n--- fake robot ---\n{robot}"
    );
}

#[test]
#[ignore = "needs the iceoryx2 0.10.0 Python bindings (python3 -m pip install iceoryx2==0.10.0); \
            run: cargo test --profile test-opt --test processes -- --ignored visual_servo"]
fn the_visual_servo_brings_the_robot_to_its_target_with_and_without_the_sway_correction() {
    require_bindings();
    // Alone: with the other live tests' processes on the two cores (load 7-8) the classical
    // run fell at its stop in 3 of 5 runs (see the README's visual servo section).
    let mut live = Live::alone("vservo");
    live.start(&["daemon"], "daemon");
    live.start(&["fake-robot"], "fake-robot");

    // Ahead, to the left and turned, from where the robot stands: it walks forward and
    // sideways and turns, the same way twice.
    let target = [1.2, 0.3, 0.3];
    let corrected = servo(&mut live, target, &["--relative"], "corrected");
    assert_standing_at_target(&live, &corrected);
    // The classical law (2.65), on the same relative path.
    let classical = servo(
        &mut live,
        target,
        &["--relative", "--no-sway-correction"],
        "classical",
    );
    assert_standing_at_target(&live, &classical);

    // What the correction is for: the lateral command no longer chases the sway.
    let lateral_command = |s: &Value| {
        s["residual"]["command_peak_to_peak_m_s"][1]
            .as_f64()
            .unwrap_or_else(|| panic!("no residual in {s}"))
    };
    let (with, without) = (lateral_command(&corrected), lateral_command(&classical));
    eprintln!("lateral command peak to peak: {with:.4} m/s corrected, {without:.4} classical");
    assert!(
        with < 0.5 * without,
        "the sway correction should remove most of the lateral command's oscillation: \
         {with:.4} m/s with it, {without:.4} m/s without"
    );
}

#[test]
#[ignore = "needs the iceoryx2 0.10.0 Python bindings (python3 -m pip install iceoryx2==0.10.0); \
            run: cargo test --profile test-opt --test processes -- --ignored visual_servo"]
fn the_visual_servos_interaction_matrix_and_law_hold_numerically() {
    require_bindings();
    let out = Command::new("python3")
        .arg(repo().join("scripts/visual_servo.py"))
        .arg("--self-check")
        .stdin(Stdio::null())
        .output()
        .expect("run python3 scripts/visual_servo.py --self-check");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "(2.64) or (2.65) does not hold in scripts/visual_servo.py: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let check: Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    assert_eq!(check["ok"], true, "{check}");
}
