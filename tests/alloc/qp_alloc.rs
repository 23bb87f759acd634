//! The active-set solver allocates nothing after construction: a counting global allocator
//! watches thousands of real LMPC solves (the thesis scenario, replanned every tick).

use nalgebra::DVector;

use crate::alloc_counter::{armed, unarmed};
use crate::common;
use walkgen::qp::{ActiveSetSettings, ActiveSetSolver, ClarabelSolver, QpProblem};
use walkgen::robot::Robot;
use walkgen::sim::Scenario;
use walkgen::sim::qp_log::record_qps;

#[test]
fn solving_allocates_nothing_after_construction() {
    let path = common::root().join("scenarios/thesis-2.3.1.toml");
    let mut scenario = Scenario::load(&path).unwrap();
    scenario.replan_every_tick = true;
    let robot = Robot::load(&scenario.robot_path(&path, None)).unwrap();
    let problems = record_qps(&scenario, &robot, &mut ClarabelSolver::new());
    let n_max = problems.iter().map(QpProblem::num_variables).max().unwrap();

    let mut solver = ActiveSetSolver::new(ActiveSetSettings::default());
    let mut x = DVector::zeros(n_max);
    let mut warm = 0;
    let ((), allocations) = armed(|| {
        for qp in &problems {
            if x.len() != qp.num_variables() {
                // Resizing the caller's vector is the caller's allocation, not the solver's.
                unarmed(|| x = DVector::zeros(qp.num_variables()));
            }
            let report = solver.solve_into(qp, &mut x).expect("solves");
            warm += usize::from(report.warm_started);
        }
    });
    // The counter sees allocations (so a zero below means something).
    let (probe, seen) = armed(|| std::hint::black_box(vec![0u8; 64]));
    assert!(seen >= 1);
    drop(probe);
    assert!(problems.len() > 3000, "{} QPs", problems.len());
    assert!(warm > problems.len() / 2, "{warm} warm starts");
    let stats = solver.stats();
    assert!(stats.cache_misses > 10, "{stats:?}");
    assert_eq!(stats.grown, 0);
    assert_eq!(
        allocations,
        0,
        "{allocations} allocations over {} solves",
        problems.len()
    );
}
