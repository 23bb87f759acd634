//! `walkgen sim --export-qps DIR` as a user runs it: `DIR/qps.jsonl` holds one line per QP of
//! the run with the documented keys (docs/formats.md, "QP export") and certified solutions;
//! and, checked from outside with an independent solver, `scripts/check_qps.py` solves every
//! exported QP again with DAQP and finds our point.
//!
//! The DAQP check is ignored by default: it needs DAQP's Python package
//! (`python3 -m pip install daqp==0.11.0 numpy`). Asked for (`.ci/run` installs the package and
//! runs it so), it fails, never skips, when `python3` cannot import it:
//! `cargo test --profile test-opt --test processes -- --ignored qp_export_python`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use serde_json::Value;

use crate::live::{repo, scratch};

/// The bound on every residual of an exported certificate.
const CERTIFIED: f64 = 1e-9;

/// Runs `walkgen sim` on `scenario`, replanning every 100 ms sample (every tick would write
/// 20 times as many QPs), with `--export-qps dir/qps`, holding the machine shared (see
/// `cli.rs`). Returns the folder of the export.
fn export(scenario: &str, dir: &Path) -> PathBuf {
    let qps = dir.join("qps");
    let out: Output = {
        let _machine = crate::live::shared();
        Command::new(env!("CARGO_BIN_EXE_walkgen"))
            .current_dir(repo())
            .arg("sim")
            .arg("--scenario")
            .arg(repo().join("scenarios").join(scenario))
            .args(["--replan-every-tick", "false"])
            .arg("--out")
            .arg(dir.join("out"))
            .arg("--export-qps")
            .arg(&qps)
            .output()
            .unwrap()
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("qps.jsonl"), "{stdout}");
    qps
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|e| e.as_f64().unwrap())
        .collect()
}

#[test]
fn sim_exports_every_qp_with_its_solution_and_certificate() {
    let dir = scratch("qp_export_keys");
    let qps = export("push.toml", &dir);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    let text = std::fs::read_to_string(qps.join("qps.jsonl")).unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let solved = summary["replans"].as_u64().unwrap() as usize;
    assert_eq!(
        lines.len(),
        solved + summary["qp_failures"].as_u64().unwrap() as usize
    );
    assert!(lines.len() > 100, "{} QPs", lines.len());
    for (k, qp) in lines.iter().enumerate() {
        assert_eq!(qp["index"], k);
        assert_eq!(qp["solver"], "active-set");
        let (n, m) = (
            qp["n"].as_u64().unwrap() as usize,
            qp["m"].as_u64().unwrap() as usize,
        );
        assert_eq!(floats(&qp["H_colmajor"]).len(), n * n);
        assert_eq!(floats(&qp["A_rowmajor"]).len(), m * n);
        for (key, len) in [("f", n), ("b", m), ("x", n), ("multipliers", m)] {
            assert_eq!(floats(&qp[key]).len(), len, "QP {k}: {key}");
        }
        assert_eq!(qp["row_keys"].as_array().unwrap().len(), m);
        let active = qp["active"].as_array().unwrap();
        assert!(active.iter().all(|i| (i.as_u64().unwrap() as usize) < m));
        let lambda = floats(&qp["multipliers"]);
        assert!(lambda.iter().all(|&l| l >= 0.0), "QP {k}: {lambda:?}");
        for residual in [
            "stationarity",
            "primal_infeasibility",
            "complementarity",
            "negative_multiplier",
        ] {
            let value = qp["certificate"][residual].as_f64().unwrap();
            assert!(value < CERTIFIED, "QP {k}: {residual} {value:e}");
        }
    }
}

#[test]
#[ignore = "needs DAQP's Python package: python3 -m pip install daqp==0.11.0 numpy (.ci/run installs it and runs this test by name)"]
fn qp_export_python_daqp_finds_our_optimum() {
    let version = crate::live::python_package("import daqp, numpy", "daqp").unwrap_or_else(|e| {
        panic!(
            "qp_export_python needs daqp and numpy (python3 -m pip install daqp==0.11.0 numpy): {e}"
        )
    });
    println!("daqp {version}");
    let mut worst_x: f64 = 0.0;
    for scenario in ["thesis-2.3.1.toml", "rotation.toml", "push.toml"] {
        let dir = scratch(&format!("qp_export_python_{scenario}"));
        let qps = export(scenario, &dir);
        let out = Command::new("python3")
            .arg(repo().join("scripts/check_qps.py"))
            .arg(&qps)
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        println!("{scenario}: {stdout}");
        assert!(out.status.success(), "{scenario}: {stdout}{stderr}");
        let report: Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
        assert_eq!(report["daqp_failures"], 0, "{scenario}: {report}");
        assert!(report["solved"].as_u64().unwrap() > 100, "{report}");
        let x = report["worst_x_relative"].as_f64().unwrap();
        assert!(x < 1e-6, "{scenario}: {report}");
        for residual in report["worst_certificate"].as_object().unwrap().values() {
            assert!(
                residual.as_f64().unwrap() < CERTIFIED,
                "{scenario}: {report}"
            );
        }
        worst_x = worst_x.max(x);
    }
    println!("worst x difference to DAQP (relative): {worst_x:e}");
}
