//! Per-replan QP solve time on the QP sequences the LMPC really produces, every solver on the
//! same sequence in the same run (so ratios are meaningful on a noisy machine):
//! - **clarabel-cold**: a fresh Clarabel object per QP;
//! - **clarabel-reused**: one `ClarabelSolver` (objects reused through `update_*` per pattern);
//! - **active-set-cold**: the active-set solver without warm start (Hessian factor cache on);
//! - **active-set-warm**: the active-set solver warm-started from the previous active set,
//!   its Hessian factor cache empty at the start of the sequence (every new Hessian of the
//!   walk is factored inside the timed solve);
//! - **active-set-primed**: the same after one untimed pass over the sequence, so every
//!   Hessian is in the cache, as in a daemon that has already started and stopped once.
//!
//! Sequences: the thesis scenario (2.3.1) and the rotation scenario, recorded once each with
//! replans every 100 ms sample and every 5 ms tick. Each mode solves each sequence in order
//! (warm starts see the real predecessor), [`REPEATS`] rounds, modes interleaved, samples
//! pooled; each QP is read once before its solve is timed, as it is in cache when the LMPC has
//! just built it. Then the whole controller tick (advance, replan, interpolate) with replans every
//! tick, with the point-mass LMPC, with the three-point-mass one (App. C) and under a CoM
//! height profile (chapter 3, the time-variant CoP rows (3.5)), and the whole
//! daemon core tick on the realistic tracker, p50 / p99 / max.
//!
//! `cargo bench --bench qp_replan -- ticks` prints the tick tables only.
//!
//! `cargo bench --bench qp_replan -- cold` prints only the cold active-set solves of the tick
//! sequences, as written by the LMPC and in jrl-walkgen's form (every variable bounded by
//! `+-1e8`, its "no bound": [`QpProblem::with_variable_bounds`]), one line per sequence
//! (`cold NAME QPs fail p50_us p99_us max_us iter`): `scripts/daqp_reference.py --against`
//! alternates it with DAQP on the same QPs.
//!
//! With `WALKGEN_EXPORT_QPS=DIR` the sequences are also written as JSON lines for
//! `scripts/daqp_reference.py` (DAQP's own time on the same QPs).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::DVector;
use walkgen::controller::WalkingController;
use walkgen::controller::initial_configuration;
use walkgen::daemon::{DaemonCore, TickInputs};
use walkgen::fake_robot::{FakeRobot, TrackedReference};
use walkgen::msg::{COM_STATE_VALID, ComState, VelocityCommand};
use walkgen::qp::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSolver, QpError, QpProblem, QpSolver, SolveReport,
};
use walkgen::robot::{ModelKind, Robot, RobotFile};
use walkgen::sim::plant::LipmPlant;
use walkgen::sim::qp_export::problem_json;
use walkgen::sim::qp_log::record_qps;
use walkgen::sim::{Scenario, TrackerSetup};
use walkgen::vertical::VerticalFile;

const SCENARIOS: [&str; 2] = ["scenarios/thesis-2.3.1.toml", "scenarios/rotation.toml"];
const REPEATS: usize = 3;
const COMMAND: &str = "cargo bench --bench qp_replan";

/// A fresh Clarabel object per QP.
struct ColdClarabel;

impl QpSolver for ColdClarabel {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        ClarabelSolver::new().solve(qp, x)
    }

    fn name(&self) -> &'static str {
        "clarabel-cold"
    }
}

#[derive(Default)]
struct Pool {
    us: Vec<f64>,
    iterations: u64,
    failures: usize,
}

impl Pool {
    fn quantile(&self, p: f64) -> f64 {
        let mut v = self.us.clone();
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_by(f64::total_cmp);
        v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
    }

    fn max(&self) -> f64 {
        self.us.iter().copied().fold(f64::NAN, f64::max)
    }

    fn mean_iterations(&self) -> f64 {
        self.iterations as f64 / self.us.len().max(1) as f64
    }
}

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

fn load(path: &Path) -> (Scenario, Robot) {
    let scenario = Scenario::load(path).expect("scenario loads");
    let robot = Robot::load(&scenario.robot_path(path, None)).expect("robot loads");
    (scenario, robot)
}

fn record(path: &Path, every_tick: bool) -> Vec<QpProblem> {
    let (mut scenario, robot) = load(path);
    scenario.replan_every_tick = every_tick;
    record_qps(&scenario, &robot, scenario.build_solver(&robot).as_mut())
}

fn time_sequence(solver: &mut dyn QpSolver, problems: &[QpProblem], pool: &mut Pool) {
    let mut x = DVector::zeros(0);
    for qp in problems {
        // The LMPC hands the solver a QP it has just written, so its data is in cache: read it
        // once before timing, as the controller's assembly would have.
        touch(qp);
        let start = Instant::now();
        let out = solver.solve(qp, &mut x);
        let us = start.elapsed().as_secs_f64() * 1e6;
        match out {
            Ok(r) => {
                pool.us.push(us);
                pool.iterations += u64::from(r.iterations);
            }
            Err(_) => pool.failures += 1,
        }
    }
}

fn touch(qp: &QpProblem) {
    let sum: f64 = qp.hessian.iter().sum::<f64>()
        + qp.gradient.iter().sum::<f64>()
        + qp.constraint_rows.iter().sum::<f64>()
        + qp.upper.iter().sum::<f64>();
    std::hint::black_box(sum);
}

const MODES: [&str; 5] = [
    "clarabel-cold",
    "clarabel-reused",
    "active-set-cold",
    "active-set-warm",
    "active-set-primed",
];

fn solver_for(mode: &str) -> Box<dyn QpSolver> {
    match mode {
        "clarabel-cold" => Box::new(ColdClarabel),
        "clarabel-reused" => Box::new(ClarabelSolver::new()),
        "active-set-cold" => Box::new(ActiveSetSolver::new(ActiveSetSettings {
            warm_start: false,
            ..ActiveSetSettings::default()
        })),
        _ => Box::new(ActiveSetSolver::new(ActiveSetSettings::default())),
    }
}

/// Whole controller tick (advance, replan every tick, reference) on the scenario.
fn tick_times(path: &Path) -> Pool {
    let (scenario, robot) = load(path);
    controller_tick_times(&scenario, &robot)
}

/// [`tick_times`] with the three-point-mass LMPC (App. C, (3.28)-(3.44)): the scenario's robot
/// file with `[model] kind = "three-mass"` and its default (URDF) masses.
fn three_mass_tick_times(path: &Path) -> Pool {
    let scenario = Scenario::load(path).expect("scenario loads");
    let mut file = RobotFile::read(&scenario.robot_path(path, None)).expect("robot file reads");
    file.model.kind = ModelKind::ThreeMass;
    let robot = file.resolve().expect("robot resolves");
    controller_tick_times(&scenario, &robot)
}

/// [`tick_times`] under a CoM height profile (chapter 3, (3.16)): the scenario's robot file with
/// the `[vertical]` extremes of (3.16), so that every replan fixes the profile and rewrites the
/// time-variant CoP rows (3.5).
fn vertical_tick_times(path: &Path) -> Pool {
    let scenario = Scenario::load(path).expect("scenario loads");
    let mut file = RobotFile::read(&scenario.robot_path(path, None)).expect("robot file reads");
    file.vertical = VerticalFile {
        double_support_height_m: Some(0.80),
        single_support_height_m: Some(0.85),
        redirection_speed_m_s: Some(0.1),
    };
    let robot = file.resolve().expect("robot resolves");
    controller_tick_times(&scenario, &robot)
}

/// The whole controller tick of `robot` on `scenario` (the plant follows the reference's jerk).
fn controller_tick_times(scenario: &Scenario, robot: &Robot) -> Pool {
    let weights = scenario.weights.apply(robot.weights);
    let (com, left, right) = initial_configuration(robot);
    let mut ctrl = WalkingController::new(robot, weights, com, left, right);
    let mut plant = LipmPlant::new(com);
    let mut solver = scenario.build_solver(robot);
    let dt = robot.timing.control_period_s;
    let ticks = (scenario.duration_s / dt).round() as u64;
    let mut pool = Pool::default();
    for tick in 0..=ticks {
        plant.push(scenario.pushes_at(tick, dt));
        let command = scenario.command_at(tick as f64 * dt);
        let start = Instant::now();
        ctrl.advance(tick);
        let ok = ctrl
            .replan(tick, plant.state(), command, solver.as_mut())
            .is_ok();
        let reference = ctrl.reference(tick);
        pool.us.push(start.elapsed().as_secs_f64() * 1e6);
        pool.failures += usize::from(!ok);
        plant.step(reference.jerk_m_s3, dt);
    }
    pool
}

/// The daemon's whole pure tick ([`DaemonCore::tick`]: input policies, watchdogs, advance,
/// replan every tick, guard, CoP lead, the wire reference) closed with the realistic fake
/// robot as in `walkgen sim --plant tracker`, measured feedback; the IPC is not in it.
fn core_tick_times(path: &Path) -> Pool {
    let (scenario, robot) = load(path);
    let setup = TrackerSetup::of(&scenario, &robot).expect("the scenario's tracker setup");
    let mut core = DaemonCore::new(&robot, setup.core);
    let (com, _, _) = initial_configuration(&robot);
    let mut body = FakeRobot::new(&robot, setup.plant, com);
    let mut solver = scenario.build_solver(&robot);
    let dt = robot.timing.control_period_s;
    let h = robot.com_height_m;
    let stamp = |tick: u64| 1_000 + (tick as f64 * dt * 1e9).round() as u64;
    let mut state = ComState::new(1, stamp(0), COM_STATE_VALID, &com, h);
    let mut pool = Pool::default();
    for tick in 0..=(scenario.duration_s / dt).round() as u64 {
        body.push(scenario.pushes_at(tick, dt));
        let command = scenario.command_at(tick as f64 * dt);
        let inputs = TickInputs {
            command: Some(VelocityCommand::new(tick + 1, stamp(tick), command)),
            state: Some(state),
        };
        let start = Instant::now();
        let report = core.tick(tick, stamp(tick), &inputs, solver.as_mut());
        let reference = *core.reference();
        pool.us.push(start.elapsed().as_secs_f64() * 1e6);
        pool.failures += usize::from(report.qp_error.is_some());
        let estimate = body.step(&TrackedReference::from(&reference), dt);
        state = ComState::new(tick + 2, stamp(tick + 1), COM_STATE_VALID, &estimate.com, h);
    }
    pool
}

/// A tick table: its title, its row label and what it times.
type TickTable = (&'static str, &'static str, fn(&Path) -> Pool);

fn export(dir: &Path, name: &str, problems: &[QpProblem]) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = dir.join(format!("{name}.jsonl"));
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path)?);
    for qp in problems {
        writeln!(out, "{}", problem_json(qp))?;
    }
    Ok(path)
}

/// jrl-walkgen's "no bound" on every variable, in the form `-BOUND <= x_j <= BOUND`.
const PEER_BOUND: f64 = 1e8;

/// Writes `problems` as `NAME.jsonl` into the export folder, if one is set.
fn export_named(export_dir: Option<&Path>, name: &str, problems: &[QpProblem]) {
    if let Some(dir) = export_dir {
        match export(dir, name, problems) {
            Ok(p) => eprintln!("exported {}", p.display()),
            Err(e) => eprintln!("export failed: {e}"),
        }
    }
}

/// `-- cold`: the cold active-set solves of the tick sequences, as the LMPC writes them and
/// with jrl-walkgen's `+-1e8` variable bounds, [`REPEATS`] rounds, sequences interleaved; the
/// export holds the first form only.
fn cold_table(root: &Path, export_dir: Option<&Path>) {
    let mut sequences = Vec::new();
    for rel in SCENARIOS {
        let problems = record(&root.join(rel), true);
        let stem = Path::new(rel).file_stem().unwrap().to_string_lossy();
        let bounded: Vec<QpProblem> = problems
            .iter()
            .map(|qp| qp.with_variable_bounds(PEER_BOUND))
            .collect();
        // The bounded form is not exported: it is the exported QP and `+-1e8` on every
        // variable, which the script hands DAQP as simple bounds.
        export_named(export_dir, &format!("{stem}-tick"), &problems);
        sequences.push((format!("{stem}-tick"), problems));
        sequences.push((format!("{stem}-tick-bounds1e8"), bounded));
    }
    let mut pools: Vec<Pool> = sequences.iter().map(|_| Pool::default()).collect();
    for _ in 0..REPEATS {
        for ((_, problems), pool) in sequences.iter().zip(pools.iter_mut()) {
            time_sequence(solver_for("active-set-cold").as_mut(), problems, pool);
        }
    }
    for ((name, problems), pool) in sequences.iter().zip(&pools) {
        println!(
            "cold {name} {} {} {:.2} {:.2} {:.2} {:.1}",
            problems.len(),
            pool.failures,
            pool.quantile(0.5),
            pool.quantile(0.99),
            pool.max(),
            pool.mean_iterations()
        );
    }
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let export_dir = std::env::var_os("WALKGEN_EXPORT_QPS").map(PathBuf::from);
    if std::env::args().any(|a| a == "cold") {
        cold_table(&root, export_dir.as_deref());
        return;
    }
    println!("# walkgen: per-replan QP solve time, all solvers on the same QP sequences");
    println!("# reproduce: {COMMAND}");
    println!(
        "# machine:   {} (nproc {})",
        cpu_model(),
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!("# {REPEATS} rounds, modes interleaved, samples pooled; times in microseconds");
    println!();
    println!(
        "{:<28} {:<7} {:<16} {:>6} {:>5} {:>9} {:>9} {:>9} {:>7}",
        "scenario", "replan", "mode", "QPs", "fail", "p50_us", "p99_us", "max_us", "iter"
    );
    // `cargo bench --bench qp_replan -- ticks`: the tick tables only.
    let solvers = !std::env::args().any(|a| a == "ticks");
    for rel in SCENARIOS.iter().filter(|_| solvers) {
        let path = root.join(rel);
        for every_tick in [false, true] {
            let problems = record(&path, every_tick);
            let replan = if every_tick { "tick" } else { "sample" };
            let stem = Path::new(rel).file_stem().unwrap().to_string_lossy();
            export_named(
                export_dir.as_deref(),
                &format!("{stem}-{replan}"),
                &problems,
            );
            let mut pools: Vec<Pool> = MODES.iter().map(|_| Pool::default()).collect();
            for _ in 0..REPEATS {
                for (mode, pool) in MODES.iter().zip(pools.iter_mut()) {
                    let mut solver = solver_for(mode);
                    if *mode == "active-set-primed" {
                        // The factor cache has seen this walk before (as after one start and
                        // stop of the daemon): one untimed pass.
                        time_sequence(solver.as_mut(), &problems, &mut Pool::default());
                    }
                    time_sequence(solver.as_mut(), &problems, pool);
                }
            }
            for (mode, pool) in MODES.iter().zip(&pools) {
                println!(
                    "{:<28} {:<7} {:<16} {:>6} {:>5} {:>9.1} {:>9.1} {:>9.1} {:>7.1}",
                    rel,
                    replan,
                    mode,
                    problems.len(),
                    pool.failures,
                    pool.quantile(0.5),
                    pool.quantile(0.99),
                    pool.max(),
                    pool.mean_iterations()
                );
            }
            println!(
                "{:<28} {:<7} ratio clarabel-reused / active-set-warm: p50 {:.0}x, p99 {:.0}x",
                rel,
                replan,
                pools[1].quantile(0.5) / pools[3].quantile(0.5),
                pools[1].quantile(0.99) / pools[3].quantile(0.99)
            );
        }
    }
    let tables: [TickTable; 4] = [
        (
            "whole controller tick (advance + replan every tick + reference), scenario solver",
            "tick",
            tick_times,
        ),
        (
            "whole controller tick as above, three-point-mass LMPC ([model] kind = \"three-mass\")",
            "3-mass",
            three_mass_tick_times,
        ),
        (
            "whole controller tick as above, under a CoM height profile ([vertical] 0.80 / 0.85 m, 0.1 m/s)",
            "ltv",
            vertical_tick_times,
        ),
        (
            "whole daemon core tick (policies, advance, replan every tick, guard, wire reference; no IPC), realistic tracker",
            "core",
            core_tick_times,
        ),
    ];
    for (title, label, times) in tables {
        println!();
        println!("# {title}");
        for rel in SCENARIOS {
            let pool = times(&root.join(rel));
            println!(
                "{:<28} {label:<7} {:>6} ticks, {} failed replans: p50 {:.1} us, p99 {:.1} us, max {:.1} us",
                rel,
                pool.us.len(),
                pool.failures,
                pool.quantile(0.5),
                pool.quantile(0.99),
                pool.max()
            );
        }
    }
}
