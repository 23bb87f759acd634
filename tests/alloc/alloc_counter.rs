//! The counting global allocator of the allocation tests: each thread counts its own `alloc`,
//! `alloc_zeroed` and `realloc` calls, and only while it is armed, so the test harness and the
//! other tests of the binary, running in parallel threads, do not disturb a count. The
//! binary registers it once, in `main.rs`:
//! `#[global_allocator] static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Forwards to the system allocator, counting.
pub struct Counting;

thread_local! {
    // const-initialised and without Drop: using them never allocates, even inside the
    // allocator.
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    if ARMED.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

// SAFETY: every call is forwarded unchanged to `System`; counting touches only thread-locals
// that never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` armed on this thread; returns its result and the allocations it made.
pub fn armed<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let was = ARMED.with(|a| a.replace(true));
    let before = ALLOCATIONS.with(Cell::get);
    let r = f();
    let n = ALLOCATIONS.with(Cell::get) - before;
    ARMED.with(|a| a.set(was));
    (r, n)
}

/// Runs `f` with counting paused (inside an [`armed`] section, for the caller's own
/// allocations that are not under test).
#[allow(dead_code)]
pub fn unarmed<R>(f: impl FnOnce() -> R) -> R {
    let was = ARMED.with(|a| a.replace(false));
    let r = f();
    ARMED.with(|a| a.set(was));
    r
}
