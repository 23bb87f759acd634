//! The allocation tests, one binary with one counting global allocator
//! ([`alloc_counter::Counting`]): the QP solver, the walking controller, the fake robot, the
//! multi-body model (FK, leg IK, RNEA, realized CoP), the daemon's tick and the real-time
//! pieces allocate nothing after construction. The counter counts per thread and only while
//! that thread is armed, so the tests of this binary run in parallel threads without seeing
//! each other's allocations (none of them looks at anything process-wide).
//!
//! Run: `cargo test --profile test-opt --test alloc`.

#[path = "../common/mod.rs"]
mod common;

mod alloc_counter;

mod controller_alloc;
mod daemon_alloc;
mod fake_robot_alloc;
mod multibody_alloc;
mod qp_alloc;
mod rt_alloc;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;
