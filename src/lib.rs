//! walkgen: a real-time walking pattern generator for humanoid robots.
//!
//! The linear model predictive controller (LMPC) of A. Herdt, *Model predictive control of a
//! humanoid robot* (2012), chapter 2, lives in the pure core crate `walkgen-core`, re-exported
//! here module by module (`controller`, `footstep_plan`, `gait`, `geometry`, `goal`, `lmpc`,
//! `model`, `orientation`, `qp`, `robot`, `support`, `swing`, and the physics of the
//! `fake_robot`). This crate is the edge around it: the daemon ([`daemon`]: its pure tick in `daemon::core`, its loop in
//! `daemon::run`), the wire messages ([`msg`]) and their iceoryx2 ports ([`ipc`]), the periodic
//! loop ([`rt`]: clock, schedule, real-time setup, statistics), the offline simulator
//! ([`sim`]) and its parallel grid of walks ([`sweep`], thesis 3.4), the fake robot's process, the teleop, the demo and the CLI in `main.rs`.
//!
//! Where to start reading: `walkgen_core::lmpc` assembles the QP of (2.47)-(2.63);
//! `docs/architecture.md` draws the layers and one tick's data flow.
//!
//! Cargo feature `plots` (on by default): the figures of `walkgen sim` and `walkgen demo`
//! (`sim::plot`, on plotters). `--no-default-features` builds everything else, the daemon
//! included, without any plotting code.
#![warn(missing_docs)]

pub use walkgen_core::{
    controller, footstep_plan, gait, geometry, goal, identify, lmpc, model, multibody, nmpc,
    orientation, qp, robot, support, swing, three_mass, vertical,
};

pub mod config;
pub mod daemon;
pub mod demo;
pub mod fake_robot;
pub mod ipc;
pub mod msg;
pub mod plan_spec;
pub mod polyhedra;
pub mod record;
pub mod report;
pub mod rt;
pub mod sim;
pub mod sweep;
pub mod teleop;
pub mod view;
