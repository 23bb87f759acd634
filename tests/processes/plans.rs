//! Footstep plans over iceoryx2, end to end: `walkgen daemon` and `walkgen fake-robot` (the
//! shipped configuration: the realistic tracker, measured feedback) and `walkgen teleop
//! --plan FILE` as separate processes. The feet of the `reference` topic after each
//! touchdown land on the plan's footholds within 1e-6 m, the daemon's `status` counts the
//! plan taken, and a plan with a foothold outside the step polygon is refused with its reason
//! and index (the teleop exits with an error naming it) while the robot keeps standing; then
//! `walkgen teleop --goal X Y YAW --relative` brings the robot to stand on the goal.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::live::{Live, wait_for};
use walkgen::geometry::Pose2;
use walkgen::ipc::Ipc;
use walkgen::msg::{self, command_source, mode, plan_rejection};

/// Runs `walkgen teleop ARGS` to its end (at most `timeout`) while recording the feet of
/// every reference at a touchdown; returns its success, its output and the touchdowns.
fn teleop_recording(
    live: &Live,
    references: &walkgen::ipc::Receiver<msg::WalkingReference>,
    args: &[&str],
    timeout: Duration,
) -> (bool, String, Vec<msg::WalkingReference>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .arg("teleop")
        .args(args)
        .args(live.common())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let mut touchdowns = Vec::new();
    let mut last_step = None;
    while child.try_wait().unwrap().is_none() && start.elapsed() < timeout {
        references.wait(Duration::from_millis(20));
        references
            .drain(|r| {
                if last_step.is_some_and(|s| r.step_index > s) {
                    touchdowns.push(*r);
                }
                last_step = Some(r.step_index);
            })
            .unwrap();
    }
    let status = wait_for(&mut child, Duration::from_secs(1));
    let out = child.wait_with_output().unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (status.success(), text, touchdowns)
}

/// The next reference published.
fn fresh_reference(rx: &walkgen::ipc::Receiver<msg::WalkingReference>) -> msg::WalkingReference {
    let start = Instant::now();
    let mut newest = None;
    while newest.is_none() && start.elapsed() < Duration::from_secs(2) {
        rx.wait(Duration::from_millis(50));
        newest = rx.latest().unwrap();
    }
    newest.expect("no reference")
}

fn latest_status(rx: &walkgen::ipc::Receiver<msg::DaemonStatus>) -> msg::DaemonStatus {
    let start = Instant::now();
    let mut newest = None;
    while newest.is_none() && start.elapsed() < Duration::from_secs(2) {
        rx.wait(Duration::from_millis(50));
        newest = rx.latest().unwrap().or(newest);
    }
    newest.expect("no status")
}

#[test]
fn a_plan_sent_over_iceoryx2_is_walked_onto_its_footholds_and_a_bad_one_refused() {
    let mut live = Live::new("plans");
    let daemon = live.start(&["daemon"], "daemon");
    live.start(&["fake-robot"], "fake-robot");
    let ipc = Ipc::join(&live.settings, "test-plans").unwrap();
    let references = ipc.reference_receiver().unwrap();
    let status = ipc.status_receiver().unwrap();
    // The robot stands: the right foot the plan is given from.
    let mut standing = None;
    let start = Instant::now();
    while standing.is_none() && start.elapsed() < Duration::from_secs(20) {
        references.wait(Duration::from_millis(50));
        standing = references.latest().unwrap();
    }
    let standing = standing.unwrap_or_else(|| panic!("no reference\n{}", live.log("daemon")));
    let right = Pose2::new(
        standing.right_foot.position_m[0],
        standing.right_foot.position_m[1],
        standing.right_foot.yaw_rad,
    );
    // Left first, from the right foot's frame: three strides and a stop side by side.
    let local = [
        (msg::foot::LEFT, 0.1, 0.22, 0.0),
        (msg::foot::RIGHT, 0.2, 0.0, 0.05),
        (msg::foot::LEFT, 0.3, 0.22, 0.05),
        (msg::foot::RIGHT, 0.3, 0.0, 0.05),
    ];
    let footholds: Vec<String> = local
        .iter()
        .map(|&(foot, x, y, yaw)| {
            let name = if foot == msg::foot::LEFT {
                "left"
            } else {
                "right"
            };
            format!("{{ foot = \"{name}\", x = {x}, y = {y}, yaw = {yaw} }}")
        })
        .collect();
    let plan = live.path("plan.toml");
    std::fs::write(
        &plan,
        format!(
            "[[plan]]\nt_s = 0.2\nframe = \"support\"\nfootholds = [\n  {}\n]\n",
            footholds.join(",\n  ")
        ),
    )
    .unwrap();
    let (ok, out, touchdowns) = teleop_recording(
        &live,
        &references,
        &["--plan", &plan, "--duration-s", "30"],
        Duration::from_secs(40),
    );
    assert!(ok, "teleop --plan failed:\n{out}\n{}", live.log("daemon"));
    assert!(out.contains("source PLAN"), "{out}");
    assert_eq!(touchdowns.len(), local.len(), "{out}");
    for (r, &(foot, x, y, yaw)) in touchdowns.iter().zip(&local) {
        let expected = Pose2 {
            position_m: right.to_world(walkgen::geometry::Vec2::new(x, y)),
            yaw_rad: right.yaw_rad + yaw,
        };
        let f = if foot == msg::foot::LEFT {
            &r.left_foot
        } else {
            &r.right_foot
        };
        let err_m = (f.position_m[0] - expected.position_m.x)
            .hypot(f.position_m[1] - expected.position_m.y);
        assert!(
            err_m < 1e-6 && (f.yaw_rad - expected.yaw_rad).abs() < 1e-6,
            "footstep {}: {:?} vs {expected:?} ({err_m} m)",
            r.step_index,
            f.position_m
        );
    }
    let s = latest_status(&status);
    assert_eq!(
        (s.plans_accepted, s.plans_rejected, s.mode, s.command_source),
        (1, 0, mode::STANDING, command_source::VELOCITY),
        "{s:?}"
    );
    assert_eq!(
        (s.cop_corrections, s.qp_failures, s.guard_faults),
        (0, 0, 0)
    );

    // A foothold outside the step polygon: refused with its reason and index, and said so.
    std::fs::write(
        &plan,
        "[[plan]]\nframe = \"support\"\nfootholds = [\n  \
         { foot = \"left\", x = 0.1, y = 0.22 },\n  { foot = \"right\", x = 0.9, y = 0.0 },\n]\n",
    )
    .unwrap();
    let (ok, out, touchdowns) = teleop_recording(
        &live,
        &references,
        &["--plan", &plan, "--duration-s", "10"],
        Duration::from_secs(20),
    );
    assert!(!ok, "a refused plan must fail the teleop:\n{out}");
    assert!(out.contains("OUTSIDE_STEP_POLYGON at foothold 1"), "{out}");
    assert!(touchdowns.is_empty());
    let s = latest_status(&status);
    assert_eq!(
        (
            s.plans_accepted,
            s.plans_rejected,
            s.plan_rejection,
            s.plan_rejection_index,
            s.last_error
        ),
        (
            1,
            1,
            plan_rejection::OUTSIDE_STEP_POLYGON,
            1,
            msg::error_code::PLAN_REJECTED
        ),
        "{s:?}"
    );
    assert_eq!(s.mode, mode::STANDING);

    // A goal relative to the stance: `teleop --goal` ends once the robot stands on it.
    let feet = |r: &msg::WalkingReference| {
        [&r.left_foot, &r.right_foot]
            .map(|f| Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad))
    };
    let [l, r] = feet(&fresh_reference(&references));
    let stance = walkgen::goal::stance_between(&l, &r);
    let (ok, out, _) = teleop_recording(
        &live,
        &references,
        &[
            "--goal",
            "0.3",
            "0.1",
            "0.2",
            "--relative",
            "--duration-s",
            "30",
        ],
        Duration::from_secs(40),
    );
    assert!(ok, "teleop --goal failed:\n{out}\n{}", live.log("daemon"));
    assert!(out.contains("source GOAL"), "{out}");
    let [l, r] = feet(&fresh_reference(&references));
    let reached = walkgen::goal::stance_between(&l, &r);
    let goal = Pose2 {
        position_m: stance.to_world(walkgen::geometry::Vec2::new(0.3, 0.1)),
        yaw_rad: stance.yaw_rad + 0.2,
    };
    let err_m = (reached.position_m - goal.position_m).norm();
    assert!(err_m < 0.02, "stance {err_m} m from the goal\n{out}");
    assert!((reached.yaw_rad - goal.yaw_rad).abs() < 2f64.to_radians());
    let s = latest_status(&status);
    assert_eq!((s.goals_accepted, s.goals_rejected), (1, 0), "{s:?}");
    let exit = live.terminate(daemon, Duration::from_secs(15));
    assert!(exit.success(), "{}", live.log("daemon"));
}
