//! `walkgen sim` (and `walkgen teleop --plan/--goal`, `walkgen sweep`) as a user runs it: output files and
//! their columns, errors on bad files (a clear message and a non-zero exit, never a panic),
//! and reproducible output.

use std::path::Path;
use std::process::{Command, Output};

use crate::live::{repo, scratch};

/// Runs `walkgen sim`, holding the machine shared: a simulation keeps a core busy, and the
/// fault suite, which runs alone, must not share the machine with it (starved, its robot's
/// states arrive stale).
fn sim(scenario: &Path, robot: Option<&Path>, out: &Path) -> Output {
    let _machine = crate::live::shared();
    let _machine = crate::live::shared();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_walkgen"));
    cmd.current_dir(repo())
        .arg("sim")
        .arg("--scenario")
        .arg(scenario)
        .arg("--out")
        .arg(out);
    if let Some(r) = robot {
        cmd.arg("--robot").arg(r);
    }
    cmd.output().unwrap()
}

fn without_solve_us(csv: &str) -> String {
    csv.lines()
        .map(|l| l.rsplit_once(',').map(|(a, _)| a).unwrap_or(l))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn sim_writes_the_documented_files_reproducibly() {
    let scenario = repo().join("scenarios/start-stop.toml");
    let (a, b) = (scratch("cli_a"), scratch("cli_b"));
    for dir in [&a, &b] {
        let out = sim(&scenario, None, dir);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let traj = std::fs::read_to_string(a.join("trajectory.csv")).unwrap();
    assert_eq!(
        traj.lines().next().unwrap(),
        "t_s,com_x,com_y,com_z,com_vx,com_vy,com_vz,com_ax,com_ay,com_az,cop_x,cop_y,lf_x,lf_y,lf_z,lf_yaw,rf_x,rf_y,rf_z,rf_yaw,trunk_yaw,support,ref_vx,ref_vy,ref_wz,solve_us"
    );
    // One row per 5 ms over 18 s, plus the header.
    assert_eq!(traj.lines().count(), 1 + 3601);
    // solve_us is set on replan rows: every row, replanning every tick by default.
    let second: Vec<&str> = traj.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(second.len(), 26);
    assert!(!second.last().unwrap().is_empty());
    let steps = std::fs::read_to_string(a.join("footsteps.csv")).unwrap();
    assert!(steps.starts_with("index,foot,t_touchdown_s,x,y,yaw\n0,LEFT,0,"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    for key in [
        "steps",
        "qp_failures",
        "fallbacks",
        "min_cop_margin_m",
        "solve_us",
        "robot",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(summary["robot"]["cop_margin_m"], 0.03);
    // The figures, with the plots feature (default); without it, none.
    for f in ["top_view", "speed", "cop"] {
        for ext in ["svg", "png"] {
            let figure = a.join(format!("{f}.{ext}"));
            if cfg!(feature = "plots") {
                assert!(figure.metadata().unwrap().len() > 1000, "{figure:?}");
            } else {
                assert!(!figure.exists(), "{figure:?} without the plots feature");
            }
        }
    }
    // Bit-identical except the measured solve time.
    let traj_b = std::fs::read_to_string(b.join("trajectory.csv")).unwrap();
    assert_eq!(without_solve_us(&traj), without_solve_us(&traj_b));
    assert_eq!(
        steps,
        std::fs::read_to_string(b.join("footsteps.csv")).unwrap()
    );
}

fn expect_failure(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "should fail");
    assert_eq!(
        out.status.code(),
        Some(1),
        "clean exit, not a panic: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks {n:?}: {stderr}");
    }
}

#[test]
fn bad_scenarios_fail_with_the_key_named() {
    let dir = scratch("cli_bad");
    let good = std::fs::read_to_string(repo().join("scenarios/thesis-2.3.1.toml")).unwrap();
    for (name, text, needles) in [
        (
            "unknown.toml",
            good.replace("dvy = 0.15", "dvw = 0.15"),
            vec!["unknown.toml", "dvw"],
        ),
        (
            "nan.toml",
            good.replace("vx = 0.3", "vx = nan"),
            vec!["nan.toml", "command[0].vx"],
        ),
        (
            "syntax.toml",
            good.replace("duration_s = 20.0", "duration_s = "),
            vec!["syntax.toml"],
        ),
        (
            "missing.toml",
            good.replace("duration_s = 20.0", ""),
            vec!["missing.toml", "duration_s"],
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        expect_failure(&sim(&path, None, &dir.join("out")), &needles);
    }
    expect_failure(
        &sim(&dir.join("absent.toml"), None, &dir.join("out")),
        &["absent.toml"],
    );
}

#[test]
fn bad_robot_files_fail_with_the_key_named() {
    let dir = scratch("cli_bad_robot");
    std::fs::copy(repo().join("robots/hrp2.urdf"), dir.join("hrp2.urdf")).unwrap();
    let good = std::fs::read_to_string(repo().join("robots/hrp2.toml")).unwrap();
    let robot = dir.join("robot.toml");
    std::fs::write(
        &robot,
        good.replace("cop_margin_m = 0.03", "cop_margin_m = -0.01"),
    )
    .unwrap();
    let scenario = repo().join("scenarios/start-stop.toml");
    expect_failure(
        &sim(&scenario, Some(&robot), &dir.join("out")),
        &["robot.toml", "cop_margin_m"],
    );
    std::fs::write(&robot, good.replace("l_sole", "l_sole_typo")).unwrap();
    expect_failure(
        &sim(&scenario, Some(&robot), &dir.join("out")),
        &["robot.toml", "l_sole_typo"],
    );
}

#[test]
fn teleop_refuses_a_bad_plan_file_or_goal_before_joining_iceoryx2() {
    let dir = scratch("cli_bad_plan");
    let plan = dir.join("plan.toml");
    let teleop = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_walkgen"))
            .current_dir(repo())
            .arg("teleop")
            .args(args)
            // A domain of its own: nothing of this test may reach a running daemon.
            .args(["--domain", "wgcli_bad_plan_", "--ipc-root"])
            .arg(dir.join("iox"))
            .output()
            .unwrap()
    };
    let path = plan.display().to_string();
    for (text, needles) in [
        (
            "[[plan]]\nfootholds = [{ foot = \"left\", x = nan, y = 0.2 }]\n",
            vec!["plan.toml", "plan[0].footholds[0].x"],
        ),
        (
            "[[plan]]\nfootholds = [{ foot = \"middle\", x = 0.1, y = 0.2 }]\n",
            vec!["plan.toml", "middle"],
        ),
        (
            "[[plan]]\nt_s = 1.0\nfootholds = []\n",
            vec!["plan[0].footholds"],
        ),
    ] {
        std::fs::write(&plan, text).unwrap();
        expect_failure(&teleop(&["--plan", &path]), &needles);
    }
    expect_failure(&teleop(&["--goal", "1.0", "nan", "0.0"]), &["--goal"]);
    // Nothing was created on the private domain: the bad input stopped it first.
    assert!(!dir.join("iox").exists());
}

/// Runs `walkgen identify` (holding the machine shared, as [`sim`]).
fn identify(scenario: &Path, out: &Path) -> Output {
    let _machine = crate::live::shared();
    Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .current_dir(repo())
        .arg("identify")
        .arg("--scenario")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn identify_writes_a_model_snippet_and_refuses_a_standing_scenario() {
    let dir = scratch("cli_identify");
    let out = identify(&repo().join("scenarios/start-stop.toml"), &dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for needle in [
        "point mass",
        "before (robot file)",
        "after (identified)",
        "[model]",
    ] {
        assert!(stdout.contains(needle), "`{needle}` missing in:\n{stdout}");
    }
    let snippet = std::fs::read_to_string(dir.join("identified.toml")).unwrap();
    assert!(stdout.ends_with(&format!("{snippet}\n")), "{stdout}");
    let table: toml::Table = snippet.parse().unwrap();
    let model = table["model"].as_table().unwrap();
    assert_eq!(model["kind"].as_str(), Some("three-mass"));
    let (w, l) = (
        model["waist_mass_kg"].as_float().unwrap(),
        model["leg_mass_kg"].as_float().unwrap(),
    );
    assert!((w + 2.0 * l - 58.0).abs() < 1e-9, "{w} + 2 x {l}");

    let standing = dir.join("standing.toml");
    std::fs::write(
        &standing,
        "duration_s = 2.0\nrobot = \"robots/hrp2.toml\"\n",
    )
    .unwrap();
    let out = identify(&standing, &dir.join("standing"));
    expect_failure(&out, &["standing.toml", "does not walk"]);
    assert!(!dir.join("standing/identified.toml").exists());
}

fn sweep(grid: &Path, out: &Path, jobs: &str) -> Output {
    let _machine = crate::live::shared();
    Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .current_dir(repo())
        .args(["sweep", "--jobs", jobs, "--grid"])
        .arg(grid)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn sweep_writes_its_csv_with_progress_and_refuses_a_bad_grid_by_key() {
    let dir = scratch("cli_sweep");
    let small = repo().join("scenarios/sweep/small.toml");
    let out = sweep(&small, &dir.join("out"), "2");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("4 / 4 runs"),
        "progress on stderr: {stderr}"
    );
    let csv = std::fs::read_to_string(dir.join("out/sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "a header and 4 runs: {csv}");
    assert!(csv.starts_with("scheme,profile,"), "{csv}");
    let minima = std::fs::read_to_string(dir.join("out/sweep_minima.csv")).unwrap();
    assert_eq!(
        minima.lines().count(),
        5,
        "a header and 2 schemes x 2 speeds: {minima}"
    );
    assert!(
        minima.starts_with("scheme,reference_speed_m_s,realizable_runs,"),
        "{minima}"
    );

    // The small grid with its robot files named by absolute paths, so it runs from `dir`.
    let robot = repo().join("robots/hrp2.toml");
    let good = std::fs::read_to_string(&small)
        .unwrap()
        .replace("../../robots/hrp2.toml", &robot.display().to_string());
    for (name, text, needles) in [
        (
            "unknown.toml",
            good.replace("walk_duration_s", "walk_time_s"),
            vec!["unknown.toml", "walk_time_s"],
        ),
        (
            "speeds.toml",
            good.replace("[0.1, 0.3]", "[0.1, -0.3]"),
            vec!["speeds.toml", "speeds_m_s[1]"],
        ),
        (
            "robot.toml",
            good.replace("hrp2.toml", "absent.toml"),
            vec!["robot.toml", "scheme[0].robot"],
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        expect_failure(&sweep(&path, &dir.join("bad"), "1"), &needles);
    }
    assert!(!dir.join("bad/sweep.csv").exists());
    let out = sweep(&small, &dir.join("zero"), "0");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--jobs"));
}
