//! `walkgen sim --controller nmpc`'s library side: the shipped stair scenario loads into the
//! walk of 4.3 (footsteps, terrain, the thesis' two SQP iterations), walks it, and its
//! `trajectory.csv` holds the documented columns, the forces summing to `f_sum`; bad terrain
//! and bad keys are refused by name.

use std::path::Path;

use walkgen::sim::Scenario;
use walkgen::sim::nmpc::{NMPC_TRAJECTORY_HEADER, run, trajectory_csv};

use crate::common::root;

#[test]
fn the_stair_scenario_walks_and_writes_the_forces() {
    let path = root().join("scenarios/nmpc/fig-4.3-stairs.toml");
    let scenario = Scenario::load(&path).unwrap();
    let walk = scenario.nmpc_walk().unwrap();
    assert_eq!(walk.settings.sqp_iterations, 2);
    let heights: Vec<f64> = walk.sequence.feet.iter().map(|f| f.center.z).collect();
    assert_eq!(
        heights,
        [0.0, 0.0, 0.04, 0.08, 0.10, 0.10, 0.10, 0.10, 0.10, 0.10]
    );
    let out = run(&walk, scenario.duration_s).unwrap();
    assert_eq!(out.rows.len(), 96 * 20);
    assert!(out.without_slip.is_some());
    let csv = trajectory_csv(&out.rows);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header,
        NMPC_TRAJECTORY_HEADER.split(',').collect::<Vec<_>>()
    );
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (z, sum) = (col("com_z"), col("f_sum"));
    let corners = [
        col("f_front_left"),
        col("f_front_right"),
        col("f_rear_right"),
        col("f_rear_left"),
    ];
    let mut rows = 0;
    let mut last_z = 0.0;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), header.len());
        let total: f64 = corners.iter().map(|&c| v[c]).sum();
        assert!((total - v[sum]).abs() < 1e-9 * (1.0 + v[sum]));
        last_z = v[z];
        rows += 1;
    }
    assert_eq!(rows, out.rows.len());
    // Both walks climbed the 10 cm and stand at l0 above the last foot (with SLIP the spring
    // carries the weight at l0: README "The 3D NMPC").
    let plain = out.without_slip.unwrap();
    let end = plain.last().unwrap();
    assert!((end.state[2] - 1.10).abs() < 2e-3, "{}", end.state[2]);
    assert!((last_z - 1.10).abs() < 3e-3, "{last_z}");
}

#[test]
fn bad_terrain_and_bad_keys_are_refused_by_name() {
    let path = Path::new("inline.toml");
    let cases = [
        (
            "duration_s = 2.0\n[nmpc]\nsteps = 4\n[[terrain]]\nfrom_step = 2\nheight_m = 0.9\n",
            "terrain[0].height_m",
        ),
        (
            "duration_s = 2.0\n[nmpc]\nsteps = 4\n[[terrain]]\nfrom_step = 4\nheight_m = 0.1\n",
            "terrain[0].from_step",
        ),
        (
            "duration_s = 2.0\n[nmpc]\nsqp_iterations = 0\n",
            "nmpc.sqp_iterations",
        ),
        (
            "duration_s = 2.0\n[nmpc]\nstep_period_s = 0.75\n",
            "nmpc.step_period_s",
        ),
    ];
    for (text, key) in cases {
        let err = Scenario::parse(text, path).unwrap_err().to_string();
        assert!(err.contains(&format!("`{key}`")), "{key}: {err}");
    }
    let err = Scenario::parse("duration_s = 2.0\n[nmpc]\nstairs = 3\n", path)
        .unwrap_err()
        .to_string();
    assert!(err.contains("stairs"), "{err}");
}

#[test]
fn walkgen_sim_controller_nmpc_writes_the_csv_files_and_figures() {
    let out = std::env::temp_dir().join(format!("walkgen-nmpc-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .current_dir(root())
        .args(["sim", "--controller", "nmpc", "--scenario"])
        .arg("scenarios/nmpc/fig-4.3-stairs.toml")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("10 footsteps"), "{stdout}");
    let mut files = vec!["trajectory.csv", "trajectory_no_slip.csv"];
    if cfg!(feature = "plots") {
        files.extend([
            "com_height.svg",
            "com_height.png",
            "force_sum.svg",
            "force_sum.png",
        ]);
    }
    for f in files {
        let meta = std::fs::metadata(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(meta.len() > 1000, "{f}: {} bytes", meta.len());
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_lmpc_option_with_the_nmpc_controller_is_refused_by_name() {
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .current_dir(root())
        .args([
            "sim",
            "--controller",
            "nmpc",
            "--plant",
            "multibody",
            "--scenario",
        ])
        .arg("scenarios/nmpc/fig-4.3-stairs.toml")
        .args(["--out", "/nonexistent/walkgen-nmpc-refused"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        stderr.contains("--plant applies to --controller lmpc only"),
        "{stderr}"
    );
}
