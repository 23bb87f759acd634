//! The fake robot allocates nothing per step: a counting global allocator watches it track
//! the references of a real walk (standing, single and double supports, touchdowns, a push).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use walkgen::controller::{VelocityCommand, WalkingController};
use walkgen::fake_robot::{FakeRobot, FakeRobotSettings, TrackedReference};
use walkgen::geometry::Vec2;
use walkgen::qp::SolverKind;
use walkgen::robot::Robot;
use walkgen::sim::runner::initial_configuration;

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
fn stepping_allocates_nothing_after_construction() {
    let robot =
        Robot::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml"))
            .expect("robot loads");
    let (com0, left0, right0) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com0, left0, right0);
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let dt = robot.timing.control_period_s;
    let walk = VelocityCommand {
        vx_m_s: 0.2,
        ..VelocityCommand::default()
    };
    // The open-loop references of a walk (the controller's own plan as feedback).
    let references: Vec<TrackedReference> = (0..1200u64)
        .map(|tick| {
            ctrl.advance(tick);
            if tick % ctrl.ticks_per_sample() == 0 {
                let com = ctrl.reference(tick).com;
                let command = if tick < 800 {
                    walk
                } else {
                    VelocityCommand::default()
                };
                ctrl.replan(tick, com, command, solver.as_mut())
                    .expect("solves");
            }
            TrackedReference::from(&ctrl.reference(tick))
        })
        .collect();

    let mut fake = FakeRobot::new(&robot, FakeRobotSettings::default(), com0);
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for (k, reference) in references.iter().enumerate() {
        if k == 600 {
            fake.push(Vec2::new(0.0, 0.05));
        }
        fake.step(reference, dt);
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    let stats = fake.stats();
    assert!(stats.touchdowns >= 4, "the walk stepped: {stats:?}");
    assert_eq!(
        allocations,
        0,
        "allocations over {} steps",
        references.len()
    );
}
