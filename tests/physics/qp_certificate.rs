//! The KKT certificate of every solve (issue 14, item 2): on every QP of every shipped scenario
//! and of seeded random walks, the active-set solver closing the loop, its point and
//! multipliers satisfy stationarity, primal feasibility, complementarity and the multiplier
//! signs to 1e-9 in the scale-free terms of `walkgen::qp::kkt_certificate`. Clarabel's
//! certificates on the same QPs are printed beside them (its interior point stops at a gap).

use crate::common;

use nalgebra::DVector;
use walkgen::qp::{ClarabelSolver, KktCertificate, QpSolver, kkt_certificate};
use walkgen::robot::Robot;
use walkgen::sim::Scenario;
use walkgen::sim::qp_log::record_solved_qps;

/// The bound on every residual of every certificate of the active-set solver.
const CERTIFIED: f64 = 1e-9;

/// The worst certificates of one run.
#[derive(Debug, Default)]
struct Worst {
    qps: usize,
    active_set: KktCertificate,
    /// Clarabel (default settings) on the same QPs, for comparison only.
    clarabel: KktCertificate,
}

/// Runs `scenario` with its own solver (the active-set one, falling back to Clarabel) and
/// checks the certificate of every solve.
fn certify(scenario: &Scenario, robot: &Robot, what: &str, with_clarabel: bool) -> Worst {
    let mut solver = scenario.build_solver(robot);
    let solved = record_solved_qps(scenario, robot, solver.as_mut());
    let mut worst = Worst::default();
    let mut clarabel = ClarabelSolver::new();
    let (mut x, mut multipliers, mut active) = (DVector::zeros(0), Vec::new(), Vec::new());
    for (k, s) in solved.iter().enumerate() {
        let solution = s
            .outcome
            .as_ref()
            .unwrap_or_else(|e| panic!("{what}: QP {k}: {e}"));
        assert!(!solution.report.fell_back, "{what}: QP {k} fell back");
        let dual = solution
            .dual
            .as_ref()
            .expect("the active-set solver gives multipliers");
        assert!(
            dual.active.iter().all(|&i| i < s.problem.num_constraints()),
            "{what}: QP {k}: active rows {:?}",
            dual.active
        );
        let c = s.certificate().expect("a certificate");
        assert!(c.worst() < CERTIFIED, "{what}: QP {k}: {c:?}");
        worst.active_set = worst.active_set.max(c);
        if with_clarabel {
            clarabel.solve(&s.problem, &mut x).expect("clarabel solves");
            multipliers.resize(s.problem.num_constraints(), 0.0);
            assert!(clarabel.dual_solution(&mut multipliers, &mut active));
            worst.clarabel =
                worst
                    .clarabel
                    .max(kkt_certificate(&s.problem, x.as_slice(), &multipliers));
        }
        worst.qps += 1;
    }
    println!("{what}: {worst:?}");
    assert!(worst.qps > 100, "{what}: only {} QPs", worst.qps);
    worst
}

fn shipped(name: &str, every_tick: bool) -> (Scenario, Robot) {
    let path = common::root().join("scenarios").join(name);
    let mut scenario = Scenario::load(&path).expect("scenario loads");
    scenario.replan_every_tick = every_tick;
    let robot = Robot::load(&scenario.robot_path(&path, None)).expect("robot loads");
    (scenario, robot)
}

#[test]
fn every_solve_of_every_shipped_scenario_is_certified() {
    let mut all = KktCertificate::default();
    for name in common::shipped_scenarios() {
        let (scenario, robot) = shipped(&name, false);
        all = all.max(certify(&scenario, &robot, &name, true).active_set);
    }
    println!("worst over the shipped scenarios: {all:?}");
}

#[test]
fn every_solve_of_the_thesis_scenario_replanned_every_tick_is_certified() {
    let (scenario, robot) = shipped("thesis-2.3.1.toml", true);
    certify(&scenario, &robot, "thesis-2.3.1 every tick", false);
}

#[test]
fn every_solve_of_seeded_random_walks_is_certified() {
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).expect("robot loads");
    for seed in 1..=3 {
        for every_tick in [false, true] {
            let mut scenario = common::random_walk(seed);
            scenario.replan_every_tick = every_tick;
            let what = format!("random walk {seed} (every tick: {every_tick})");
            certify(&scenario, &robot, &what, false);
        }
    }
}
