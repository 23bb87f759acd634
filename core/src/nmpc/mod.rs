//! The 3D nonlinear MPC of chapter 4: a point mass whose controls are the vertical forces at
//! the contact points of the support foot (4.30)-(4.34), the leg-length, force-rate, terminal
//! and SLIP cost of (4.35)-(4.43), solved by Gauss-Newton real-time iterations (4.1).
//!
//! - [`settings`]: the parameters (the thesis' values as defaults, the unstated ones chosen and
//!   justified there) and [`NmpcError`];
//! - [`model`]: the point mass, the corrected dynamics (the derivation of the typo's fix is in
//!   its docs), the sole corners as contact points and the RK4 integrator of (4.33), with their
//!   Jacobians;
//! - [`ocp`]: the cost as least-squares residuals and their condensed linearization;
//! - [`rti`]: the real-time iteration ([`Nmpc`]: preparation, feedback, shift) and a converged
//!   SQP for reference;
//! - [`walk`](mod@walk): the footstep sequence and terrain of 4.3 (the stairs), the 3D point-mass plant
//!   and the closed loop that walks them;
//! - [`cadence`]: the daemon's footsteps, from the velocity command by a fixed rule;
//! - [`ticked`]: the real-time iteration on the daemon's control tick (feedback at each
//!   sample, the reference of every tick from the model, preparation after publishing).
//!
//! Symbols: `s = (c, c')` the state; `u_i` the four corner forces of interval `i` (stacked: `U`);
//! `p_i` the support's sole centre in interval `i`, `p^z` its ground height; `h = c^z - p^z`.
//! The support changes at the sample boundaries and the 100 ms double support is not sampled,
//! as in the thesis ("neglected by sampling only inside single support phases", 4.3.1).

pub mod cadence;
pub mod model;
pub mod ocp;
pub mod rti;
pub mod settings;
pub mod ticked;
pub mod walk;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod ticked_tests;

pub use self::cadence::{Cadence, CadencePhase};
pub use self::model::{CONTACTS, Foot, Forces, PointMass, State};
pub use self::rti::{ConvergedReport, FeedbackReport, Nmpc};
pub use self::settings::{NmpcError, NmpcSettings};
pub use self::ticked::{Standing, TickedNmpc};
pub use self::walk::{FootstepSequence, PointMassPlant, WalkRow, walk};
