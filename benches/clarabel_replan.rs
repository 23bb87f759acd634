//! Per-replan QP time of the Clarabel path over whole simulated scenarios.
//!
//! Run with `cargo bench --bench clarabel_replan` (a plain `harness = false` binary, built
//! with the release profile by `cargo bench`).
//!
//! For every scenario below that exists, the whole scenario is simulated with
//! [`walkgen::sim::run`] in two modes:
//!
//! - **reused**: one [`ClarabelSolver`] for the whole run, so its cached Clarabel object is
//!   reused through `update_*` while the sparsity pattern repeats;
//! - **cold**: a [`ColdClarabel`] wrapper that builds a fresh [`ClarabelSolver`] for every
//!   solve. The construction is inside the timing because the runner times the whole
//!   [`QpSolver::solve`] call.
//!
//! `SimResult::solve_us` holds the wall time of every successful replan. Each mode runs
//! [`REPEATS`] times, interleaved (reused, cold, reused, cold, ...) so slow drifts of the
//! machine hit both modes alike; the samples of the repeats are pooled. The table gives the
//! number of replans, p50, p99 and max in microseconds, the cold/reused ratio at p50 and p99,
//! and the `(rebuilds, reuses)` counts of [`ClarabelSolver::reuse_counts`] summed over the
//! repeats. Timing is informative only: nothing here asserts on it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use walkgen::qp::{ClarabelSolver, QpError, QpProblem, QpSolution, QpSolver};
use walkgen::robot::Robot;
use walkgen::sim::{Scenario, run};

/// The scenario files, relative to the crate root.
const SCENARIOS: [&str; 2] = ["scenarios/thesis-2.3.1.toml", "scenarios/rotation.toml"];

/// Runs per mode and scenario.
const REPEATS: usize = 3;

/// The command that reproduces this output.
const COMMAND: &str = "cargo bench --bench clarabel_replan";

/// A [`QpSolver`] that builds a fresh [`ClarabelSolver`] for every solve: the cold baseline,
/// which never reuses a Clarabel object.
#[derive(Default)]
struct ColdClarabel {
    rebuilds: u64,
    reuses: u64,
}

impl QpSolver for ColdClarabel {
    fn solve(&mut self, qp: &QpProblem) -> Result<QpSolution, QpError> {
        let mut fresh = ClarabelSolver::new();
        let out = fresh.solve(qp);
        let (rebuilds, reuses) = fresh.reuse_counts();
        self.rebuilds += rebuilds;
        self.reuses += reuses;
        out
    }

    fn name(&self) -> &'static str {
        "clarabel-cold"
    }
}

/// Pooled samples of one mode on one scenario.
#[derive(Default)]
struct Pool {
    solve_us: Vec<f64>,
    failures: usize,
    rebuilds: u64,
    reuses: u64,
}

impl Pool {
    /// The `p`-quantile (0..=1) by nearest rank; NaN when empty.
    fn quantile(&self, p: f64) -> f64 {
        let mut v = self.solve_us.clone();
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_by(f64::total_cmp);
        let rank = (p * v.len() as f64).ceil() as usize;
        v[rank.clamp(1, v.len()) - 1]
    }

    fn max(&self) -> f64 {
        self.solve_us
            .iter()
            .copied()
            .fold(f64::NAN, |m: f64, x| m.max(x))
    }
}

/// The CPU model from `/proc/cpuinfo`, or "unknown".
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// What `nproc` prints: the CPUs this process may run on.
fn nproc() -> String {
    std::thread::available_parallelism()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "unknown".into())
}

fn main() {
    // `cargo bench` runs from the crate root; the manifest dir makes it independent of that.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    println!("# walkgen: Clarabel per-replan QP time, reused solver vs cold (fresh per solve)");
    println!("# reproduce: {COMMAND}");
    println!("# machine:   {} (nproc {})", cpu_model(), nproc());
    println!(
        "# {REPEATS} runs per mode, interleaved reused/cold, samples pooled; times in microseconds"
    );
    println!();

    let mut table = Vec::new();
    for rel in SCENARIOS {
        let path = root.join(rel);
        if !path.exists() {
            println!("note: {rel} does not exist, skipped");
            continue;
        }
        match bench_scenario(&path) {
            Ok((reused, cold)) => table.push((rel, reused, cold)),
            Err(e) => println!("note: {rel} skipped: {e}"),
        }
    }
    println!();
    print_table(&table);
}

/// Runs both modes [`REPEATS`] times, interleaved, and pools their samples.
fn bench_scenario(path: &Path) -> Result<(Pool, Pool), String> {
    let scenario = Scenario::load(path).map_err(|e| e.to_string())?;
    let robot_path = scenario.robot_path(path, None);
    let robot = Robot::load(&robot_path).map_err(|e| format!("{}: {e}", robot_path.display()))?;
    let mut reused = Pool::default();
    let mut cold = Pool::default();
    for _ in 0..REPEATS {
        let started = Instant::now();
        let mut solver = ClarabelSolver::new();
        let result = run(&scenario, &robot, &mut solver, &mut |_, _| {});
        let (rebuilds, reuses) = solver.reuse_counts();
        reused.solve_us.extend_from_slice(&result.solve_us);
        reused.failures += result.qp_failures.len();
        reused.rebuilds += rebuilds;
        reused.reuses += reuses;
        let reused_s = started.elapsed().as_secs_f64();

        let started = Instant::now();
        let mut solver = ColdClarabel::default();
        let result = run(&scenario, &robot, &mut solver, &mut |_, _| {});
        cold.solve_us.extend_from_slice(&result.solve_us);
        cold.failures += result.qp_failures.len();
        cold.rebuilds += solver.rebuilds;
        cold.reuses += solver.reuses;
        eprintln!(
            "{}: reused run {:.2} s, cold run {:.2} s",
            path.display(),
            reused_s,
            started.elapsed().as_secs_f64()
        );
    }
    Ok((reused, cold))
}

fn print_table(table: &[(&str, Pool, Pool)]) {
    println!(
        "{:<30} {:<7} {:>8} {:>9} {:>9} {:>9} {:>9}  {:>10} {:>10}",
        "scenario",
        "mode",
        "replans",
        "failures",
        "p50_us",
        "p99_us",
        "max_us",
        "rebuilds",
        "reuses"
    );
    for (rel, reused, cold) in table {
        for (mode, pool) in [("reused", reused), ("cold", cold)] {
            println!(
                "{:<30} {:<7} {:>8} {:>9} {:>9.1} {:>9.1} {:>9.1}  {:>10} {:>10}",
                rel,
                mode,
                pool.solve_us.len(),
                pool.failures,
                pool.quantile(0.50),
                pool.quantile(0.99),
                pool.max(),
                pool.rebuilds,
                pool.reuses
            );
        }
        println!(
            "{:<30} {:<7} cold/reused: p50 {:.2}x, p99 {:.2}x",
            rel,
            "ratio",
            cold.quantile(0.50) / reused.quantile(0.50),
            cold.quantile(0.99) / reused.quantile(0.99)
        );
    }
    println!();
    println!(
        "replans and failures: totals over the {REPEATS} pooled runs (failures are not in the \
         times); rebuilds/reuses: ClarabelSolver::reuse_counts() summed over the runs."
    );
}
