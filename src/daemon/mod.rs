//! `walkgen daemon`, the pattern generator as a service: [`core`] is the pure tick (inputs in,
//! reference out), [`cycle`] wraps it with the iceoryx2 ports and timing statistics, [`run`]
//! is the fixed-period loop with its start-up and shutdown, [`signals`] the SIGINT/SIGTERM
//! handling.

pub mod core;
pub mod cycle;
pub mod run;
pub mod signals;

pub use core::{CoreSettings, DaemonCore, Feedback, TickInputs};
pub use cycle::{DaemonCycle, DaemonPorts};
pub use run::{DaemonExit, DaemonReport, percentiles_us, run};
