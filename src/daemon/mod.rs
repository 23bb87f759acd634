//! `walkgen daemon`, the pattern generator as a service: [`core`] is the pure tick (inputs in,
//! reference out) with its input policies [`command`], [`plan_input`] and [`state`] and the last check
//! [`guard`], and its settings [`settings`] (`[daemon]` of the configuration file); [`cycle`] wraps it with the iceoryx2 ports and timing statistics, [`run()`] is the
//! fixed-period loop with its start-up and shutdown, [`signals`] the SIGINT/SIGTERM handling, [`stages`] the tick's stages timed for the report,
//! [`fault_injection`] the test-only solver faults of `walkgen daemon --fail-qp-solves`.

pub mod command;
pub mod core;
pub mod cycle;
pub mod fault_injection;
pub mod guard;
pub mod plan_input;
#[cfg(test)]
mod plan_tests;
pub mod run;
pub mod settings;
pub mod signals;
pub mod stages;
pub mod state;

pub use command::{CommandCounters, CommandVerdict};
pub use core::{CoreCounters, CoreSettings, DaemonCore, Feedback, SETTLED_SPEED_M_S, TickInputs};
pub use cycle::{DaemonCycle, DaemonPorts};
pub use plan_input::{PlanCounters, PlanVerdict};
pub use run::{DaemonExit, DaemonReport, RecordRequest, run};
pub use settings::{ControllerKind, DaemonSettings, TickSource};
pub use state::{StateCounters, StateVerdict};
