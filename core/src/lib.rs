//! walkgen-core: the pure core of walkgen, a walking pattern generator for humanoid robots.
//!
//! The linear model predictive controller (LMPC) of A. Herdt, *Model predictive control of a
//! humanoid robot* (2012), chapter 2: a velocity command (vx, vy, yaw rate) becomes CoM, CoP
//! and footstep references. Everything here is a pure function of its inputs: time is a
//! parameter (a control tick), nothing reads a clock, talks to another process or writes a
//! file; only [`robot`] reads the robot files, once, at load. This crate depends on no IPC,
//! plotting, command-line or logging crate, so a control loop of one's own (an mc_rtc
//! controller, a ROS 2 node, a binding) can embed the LMPC with it alone; the `walkgen` crate
//! adds the daemon, the messages, the real-time loop, the simulator and the CLI around it.
//!
//! Layers, bottom up (a module imports only from those before it; `docs/architecture.md`):
//! - [`geometry`]: 2D poses and convex polygons; [`model`]: the LIPM and its preview matrices
//!   (2.7)-(2.12), time-variant under a height profile (3.5); [`vertical`]: the CoM height
//!   profile of chapter 3 (3.16); [`three_mass`]: the CoP of the three-point-mass model of App. C (3.28);
//!   [`robot`]: the robot file and its URDF, resolved into a [`robot::Robot`];
//!   [`multibody`]: the URDF's joint tree as a moving robot (FK, leg IK, RNEA, realized CoP);
//!   [`identify`]: the three masses fitted to the realized CoP by least squares (3.29)-(3.32);
//! - [`support`]: the support polygon of the feet; [`gait`]: the support-phase state machine
//!   and its preview (2.5); [`swing`]: the swing-foot polynomials; [`orientation`]: the trunk
//!   and foot yaw preview (2.4, 2.9.5);
//! - [`qp`]: the QP, the warm-started active-set solver and Clarabel; [`lmpc`]: the QP of
//!   (2.47)-(2.63) assembled from a gait and an orientation preview;
//! - [`controller`]: the receding horizon over control ticks; [`fake_robot`]: the physics of the
//!   robot that stands in for HRP-2 and its tracker.
//! - [`nmpc`]: chapter 4's 3D nonlinear MPC (a point mass driven by the vertical forces at the
//!   sole's corners) by Gauss-Newton real-time iterations on the [`qp`] solver, and its walk
//!   over given footsteps and terrain.
//!
//! Where to start reading: [`lmpc`] assembles the QP from a [`gait`] preview and an
//! [`orientation`] preview; [`controller`] runs it in a receding horizon and interpolates at
//! the control period; `examples/one_replan.rs` (in the `walkgen` crate) builds and solves one.
#![warn(missing_docs)]

pub mod controller;
pub mod fake_robot;
pub mod footstep_plan;
pub mod gait;
pub mod geometry;
pub mod goal;
pub mod identify;
pub mod lmpc;
pub mod model;
pub mod multibody;
pub mod nmpc;
pub mod orientation;
pub mod qp;
pub mod robot;
pub mod support;
pub mod swing;
pub mod three_mass;
pub mod vertical;
