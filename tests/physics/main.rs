//! The pure physics tests, one binary: the simulator, the QP solvers, the robot files, the
//! plots, the fake robot, the daemon's core in closed loop and under faults, the wire layout,
//! all in this process on a simulated clock; that the core crate stands alone (`cargo tree`,
//! `cargo check` in a target dir of its own); and the digests of `walkgen sim`'s outputs on
//! every shipped scenario (an offline child process, no IPC, no wall-clock timing in what it
//! checks). Nothing here is timing-sensitive, so the tests share the cores freely.
//!
//! Run: `cargo test --profile test-opt --test physics` (one module: add its name as a filter,
//! e.g. `-- sim_physics`).

#[path = "../common/mod.rs"]
mod common;

mod core_alone;
mod daemon_closed_loop;
mod daemon_faults;
mod daemon_guard;
mod fake_robot;
mod footstep_plans;
mod identify;
mod msg_layout;
mod multibody_plant;
mod multibody_walk;
mod nmpc_daemon;
mod nmpc_sim;
mod plots;
mod qp_certificate;
mod qp_equivalence;
mod reachability;
mod robot_files;
mod sim_digests;
mod sim_physics;
mod sway;
mod sweep;
mod three_mass;
mod toes;
mod tracker_matrix;
mod turning;
mod vertical;
