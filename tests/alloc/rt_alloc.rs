//! The hot-loop pieces of `walkgen::rt` allocate nothing after construction: a counting global
//! allocator watches the schedule, the clock and the statistics.
//!
//! Each thread counts its own allocations, and only while it is "armed", so the test harness and
//! the other tests, which run in parallel threads, do not disturb the count.

use std::num::NonZeroU64;

use crate::alloc_counter;
use walkgen::rt::{
    LatencyHistogram, PeriodicSchedule, STATUS_WINDOW_LEN, SlidingWindow, monotonic_now_ns,
    sleep_until_ns,
};

/// Allocations made by this thread while running `f`.
fn allocations_in(f: impl FnOnce()) -> u64 {
    alloc_counter::armed(f).1
}

#[test]
fn the_counter_sees_allocations() {
    let n = allocations_in(|| {
        let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(10));
        drop(v);
    });
    assert_eq!(n, 1);
}

#[test]
fn statistics_allocate_nothing_after_construction() {
    // Boxed: the window is 2 * 400 * 4 bytes, the histogram allocates its bins here.
    let mut window = Box::new(SlidingWindow::<STATUS_WINDOW_LEN>::new());
    let mut histogram = LatencyHistogram::new();
    let n = allocations_in(|| {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut checksum = 0u64;
        for i in 0..100_000u64 {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            let sample_ns = (seed >> 33) % 20_000_000;
            window.record_ns(sample_ns);
            histogram.record_ns(sample_ns);
            // A status message every 20 ticks (10 Hz at 5 ms).
            if i % 20 == 0 {
                checksum ^= window.summary().unwrap().p99_ns;
            }
        }
        let run = histogram.summary().unwrap();
        checksum ^= run.p50_ns ^ run.p99_ns ^ run.max_ns;
        checksum ^= histogram.percentile_ns(99.9).unwrap();
        std::hint::black_box(checksum);
    });
    assert_eq!(n, 0, "allocations in 100000 records and 5000 summaries");
    assert_eq!(histogram.count(), 100_000);
}

#[test]
fn schedule_clock_and_sleep_allocate_nothing() {
    let mut schedule = PeriodicSchedule::new(NonZeroU64::new(5_000_000).unwrap(), 0);
    let n = allocations_in(|| {
        let mut ticks = 0u64;
        for _ in 0..100_000 {
            let now_ns = monotonic_now_ns();
            ticks = ticks.wrapping_add(schedule.on_wake(now_ns).tick_index);
        }
        // A target already passed: returns at once, through the same syscall path.
        for _ in 0..100 {
            sleep_until_ns(monotonic_now_ns()).unwrap();
        }
        std::hint::black_box(ticks);
    });
    assert_eq!(n, 0);
}
