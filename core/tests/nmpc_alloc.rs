//! The NMPC allocates nothing after construction: a counting global allocator watches the
//! preparation, feedback and shift of every sample of the stair walk of 4.3, with 1 and 2 SQP
//! iterations, and the plant's steps.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use walkgen_core::nmpc::walk::initial_state;
use walkgen_core::nmpc::{FootstepSequence, Nmpc, NmpcSettings, PointMassPlant};

/// Forwards to the system allocator, counting while armed (this binary has one test, so a
/// process-wide count is not disturbed by other tests).
struct Counting;

static ARMED: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call is forwarded unchanged to `System`; counting touches only atomics.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn armed<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    ARMED.store(true, Ordering::Relaxed);
    let r = f();
    ARMED.store(false, Ordering::Relaxed);
    (r, ALLOCATIONS.load(Ordering::Relaxed) - before)
}

#[test]
fn a_sample_allocates_nothing_after_construction() {
    // The counter sees allocations (so a zero below means something).
    let (probe, seen) = armed(|| std::hint::black_box(vec![0u8; 64]));
    assert!(seen >= 1);
    drop(probe);
    for sqp_iterations in [1, 2] {
        let settings = NmpcSettings {
            sqp_iterations,
            ..NmpcSettings::default()
        };
        let seq = FootstepSequence::thesis_stairs(8, &settings).unwrap();
        let s0 = initial_state(&seq, &settings);
        let mut nmpc = Nmpc::new(settings).unwrap();
        let mut plant = PointMassPlant::new(*nmpc.model(), s0);
        let mut feet = Vec::with_capacity(settings.horizon);
        let mut predicted = s0;
        let mut qp_iterations = 0;
        let ((), allocations) = armed(|| {
            for k in 0..seq.samples() {
                seq.fill(k, settings.horizon, &mut feet);
                nmpc.prepare(&predicted, &feet).unwrap();
                let report = nmpc.feedback(&plant.state).unwrap();
                qp_iterations += report.qp_iterations;
                for _ in 0..20 {
                    plant.advance(&report.forces, &feet[0], 0.005).unwrap();
                }
                predicted = nmpc.shift().unwrap().unwrap();
            }
        });
        assert!(qp_iterations > 0);
        assert_eq!(allocations, 0, "sqp_iterations {sqp_iterations}");
    }
}
