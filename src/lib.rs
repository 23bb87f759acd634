//! walkgen: a real-time walking pattern generator for humanoid robots.
//!
//! The linear model predictive controller (LMPC) of A. Herdt, *Model predictive control of a
//! humanoid robot* (2012), chapter 2: a velocity command (vx, vy, yaw rate) becomes CoM, CoP
//! and footstep references. The core (`model`, `gait`, `orientation`, `lmpc`, `qp`, `swing`,
//! `controller`) is pure: every function takes time as a parameter and does no I/O. The edges
//! (`sim`, the CLI in `main.rs`) read files and write results; [`rt`] holds the clock, schedule,
//! real-time setup and statistics of the daemon's periodic loop.
//!
//! Where to start reading: [`lmpc`] assembles the QP of (2.47)-(2.63) from a [`gait`] preview and
//! an [`orientation`] preview; [`controller`] runs it in a receding horizon and interpolates at
//! the control period.
#![warn(missing_docs)]

pub mod controller;
pub mod gait;
pub mod geometry;
pub mod lmpc;
pub mod model;
pub mod orientation;
pub mod qp;
pub mod robot;
pub mod rt;
pub mod sim;
pub mod swing;
