//! walkgen: a real-time walking pattern generator for humanoid robots.
//!
//! The linear model predictive controller (LMPC) of A. Herdt, *Model predictive control of a
//! humanoid robot* (2012), chapter 2: a velocity command (vx, vy, yaw rate) becomes CoM, CoP
//! and footstep references. The core (`model`, `gait`, `orientation`, `lmpc`, `qp`, `swing`,
//! `controller`, the `daemon` core and the `fake_robot` that stands in for the real one) is pure:
//! every function takes time as a parameter and does no I/O. The edges read files, talk over
//! iceoryx2 ([`ipc`], messages in [`msg`]) and run the periodic loop ([`rt`]: clock, schedule,
//! real-time setup, statistics): `sim`, `daemon::run`, `fake_robot::process`, `teleop`, `demo`
//! and the CLI in `main.rs`.
//!
//! Where to start reading: [`lmpc`] assembles the QP of (2.47)-(2.63) from a [`gait`] preview and
//! an [`orientation`] preview; [`controller`] runs it in a receding horizon and interpolates at
//! the control period.
#![warn(missing_docs)]

pub mod config;
pub mod controller;
pub mod daemon;
pub mod demo;
pub mod fake_robot;
pub mod gait;
pub mod geometry;
pub mod ipc;
pub mod lmpc;
pub mod model;
pub mod msg;
pub mod orientation;
pub mod qp;
pub mod robot;
pub mod rt;
pub mod sim;
pub mod swing;
pub mod teleop;
