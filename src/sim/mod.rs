//! The offline simulator behind `walkgen sim`: a scenario file (commands and pushes over time)
//! drives the walk on a simulated clock, and the run is written as CSV, a JSON summary and
//! plots. Three plants (`--plant`):
//! - **ideal** (the default, the thesis' simulations): the
//!   [`crate::controller::WalkingController`] alone, its CoM integrating the planned jerk
//!   exactly (the controller's own model), replanned from that state;
//! - **tracker**: the daemon's core closed with the fake robot's realistic plant (lag,
//!   saturation, stabilizer, sensing delay and noise), the loop of the real processes;
//! - **multibody**: the tracker plant whose body is the multi-body robot of the URDF
//!   ([`crate::fake_robot::WholeBody`]): the CoP its legs add acts on the CoM.
//!
//! - `scenario.rs`: the scenario format and its validation.
//! - `plant.rs`: the ideal plant (the LIPM itself, plus pushes).
//! - `runner.rs`: the simulation loop on the ideal plant.
//! - `tracked.rs`: the simulation loop on the tracker plant; `joints.rs`: the joint
//!   trajectories of the multi-body plant.
//! - `qp_log.rs`: the QP sequence of a run, for solver benchmarks and tests;
//!   `qp_export.rs`: written to a file with our solutions (`--export-qps`).
//! - `push_response.rs`: how fast a push changes the plan, replanning every tick or sample.
//! - `record.rs`: the rows it records; `output.rs`: CSV and JSON files; `plot/`: figures, with
//!   the `plots` cargo feature (on by default).

pub mod joints;
pub mod output;
pub mod plan_check;
pub mod plant;
#[cfg(feature = "plots")]
pub mod plot;
pub mod push_response;
pub mod qp_export;
pub mod qp_log;
pub mod record;
pub mod runner;
pub mod scenario;
mod steering;
pub mod summary;
pub mod tracked;

pub use runner::{SimResult, run};
pub use scenario::{Scenario, ScenarioError};
pub use tracked::{TrackedRun, TrackerSetup, TrackingError, run_tracked};

/// Printed once by `walkgen sim` and `walkgen demo`, after the files they wrote, when built
/// without the `plots` feature.
#[cfg(not(feature = "plots"))]
pub const PLOTS_NOT_BUILT: &str = "no plots: this walkgen was built without the `plots` feature";
