//! The cost of a replan the CoM reachability polyhedra (3.8)-(3.9) leave infeasible, made again
//! without their rows (`walkgen::lmpc::Lmpc::build_relaxed`), against the replans around it.
//!
//! A walk at 0.2 m/s (after 1 s standing) on HRP-2 with `[constraints] com_reachability` on the LIPM plant, its
//! estimated CoM put 0.1 m ahead of the plant's for 3 s (as the multi-body plant's CoP gap
//! does), so that the lift-off rows (3.9) cannot hold on about a third of the ticks. Two modes,
//! interleaved, [`ROUNDS`] rounds, samples pooled:
//! - **remedy**: the infeasible verdict of the active set is taken as it is (today's
//!   `QpSolver::solve_or_infeasible`), then the relaxed QP is built and solved;
//! - **confirmed**: the same solver with that verdict first handed to Clarabel to confirm
//!   it, as before (the baseline).
//!
//! Whole controller tick (advance, replan, reference), p50 / p99 / max in microseconds, split
//! into relaxed ticks and the others.

use std::path::PathBuf;
use std::time::Instant;

use nalgebra::DVector;
use walkgen::controller::{TrunkVelocity, WalkingController, initial_configuration};
use walkgen::lmpc::qp_size_bounds;
use walkgen::qp::{QpError, QpProblem, QpSolver, SolveReport, SolverKind};
use walkgen::robot::RobotFile;
use walkgen::rt::LatencyHistogram;
use walkgen::sim::plant::LipmPlant;

const ROUNDS: usize = 5;
const TICKS: u64 = 1600;
/// Ticks standing before the forward command.
const STAND_TICKS: u64 = 200;
/// Ticks with the estimate ahead of the plant.
const AHEAD_TICKS: std::ops::Range<u64> = 600..1200;
const AHEAD_M: f64 = 0.1;
const COMMAND: &str = "cargo bench --bench relaxed_replan";

/// The real-time solver with the default [`QpSolver::solve_or_infeasible`]: an infeasible
/// verdict goes to the fallback, as before the remedy kept it.
struct Confirmed(Box<dyn QpSolver>);

impl QpSolver for Confirmed {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        self.0.solve(qp, x)
    }

    fn name(&self) -> &'static str {
        "confirmed"
    }
}

/// Tick times of one walk: (relaxed ticks, the others).
fn walk(file: &RobotFile, confirm: bool, times: &mut [LatencyHistogram; 2]) {
    let robot = file.resolve().expect("robot loads");
    let (com, left, right) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com, left, right);
    let (variables, rows) = qp_size_bounds(&robot, robot.timing.horizon_samples);
    let fast = SolverKind::ActiveSet.build(variables, rows);
    let mut solver: Box<dyn QpSolver> = if confirm {
        Box::new(Confirmed(fast))
    } else {
        fast
    };
    let mut plant = LipmPlant::new(com);
    let dt = robot.timing.control_period_s;
    for tick in 0..TICKS {
        let mut estimate = plant.state();
        if AHEAD_TICKS.contains(&tick) {
            estimate.x[0] += AHEAD_M;
        }
        let command = TrunkVelocity {
            vx_m_s: if tick < STAND_TICKS { 0.0 } else { 0.2 },
            vy_m_s: 0.0,
            wz_rad_s: 0.0,
        };
        let start = Instant::now();
        ctrl.advance(tick);
        let relaxed = ctrl
            .replan(tick, estimate, command, solver.as_mut())
            .unwrap_or_else(|e| panic!("tick {tick}: {e:?}"))
            .reachability_relaxed;
        let reference = ctrl.reference(tick);
        times[usize::from(!relaxed)].record_ns(start.elapsed().as_nanos() as u64);
        plant.step(reference.jerk_m_s3, dt);
    }
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut file = RobotFile::read(&root.join("robots/hrp2.toml")).expect("reads");
    file.constraints.com_reachability = true;
    println!("# walkgen: a replan made without the CoM reachability rows (3.8)-(3.9)");
    println!("# reproduce: {COMMAND}");
    println!("# {ROUNDS} rounds, modes interleaved, samples pooled; whole tick, microseconds");
    println!();
    println!(
        "{:<10} {:<8} {:>6} {:>9} {:>9} {:>9}",
        "mode", "ticks", "count", "p50_us", "p99_us", "max_us"
    );
    let modes = [("remedy", false), ("confirmed", true)];
    let mut pools: Vec<[LatencyHistogram; 2]> = modes.iter().map(|_| Default::default()).collect();
    for _ in 0..ROUNDS {
        for ((_, confirm), times) in modes.iter().zip(pools.iter_mut()) {
            walk(&file, *confirm, times);
        }
    }
    for ((mode, _), times) in modes.iter().zip(&pools) {
        for (class, h) in ["relaxed", "others"].iter().zip(times) {
            let us = |p: f64| h.percentile_ns(p).map_or(f64::NAN, |ns| ns as f64 / 1e3);
            println!(
                "{mode:<10} {class:<8} {:>6} {:>9.1} {:>9.1} {:>9.1}",
                h.count(),
                us(50.0),
                us(99.0),
                us(100.0)
            );
        }
    }
}
