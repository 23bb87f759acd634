//! The active-set solver allocates nothing after construction: a counting global allocator
//! watches thousands of real LMPC solves (the thesis scenario, replanned every tick).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::DVector;
use walkgen::qp::{ActiveSetSettings, ActiveSetSolver, ClarabelSolver, QpProblem};
use walkgen::robot::Robot;
use walkgen::sim::Scenario;
use walkgen::sim::qp_log::record_qps;

/// Counts every allocation and reallocation made by this test binary.
struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for qp in &problems {
        if x.len() != qp.num_variables() {
            // Resizing the caller's vector is the caller's allocation, not the solver's.
            let pause = ALLOCATIONS.load(Ordering::Relaxed);
            x = DVector::zeros(qp.num_variables());
            ALLOCATIONS.store(pause, Ordering::Relaxed);
        }
        let report = solver.solve_into(qp, &mut x).expect("solves");
        warm += usize::from(report.warm_started);
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    // The counter sees allocations (so a zero below means something).
    let probe = std::hint::black_box(vec![0u8; 64]);
    assert!(ALLOCATIONS.load(Ordering::Relaxed) > before + allocations);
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
