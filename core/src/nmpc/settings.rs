//! The parameters of the 3D NMPC of chapter 4 and its errors.
//!
//! The thesis states m, l0, N, alpha, gamma, k and beta (4.3.1, 4.3.2); it does not state the
//! sampling period, the force bound `u_max` of (4.41), the contact points or the integrator of
//! (4.33). The defaults below take the stated values and choose the others (each field says
//! why).

use serde::Deserialize;

use crate::qp::QpError;

/// Settings of the [`Nmpc`](super::Nmpc) and of its model. Also the `[nmpc]` table of the
/// daemon's configuration file (every key optional, these defaults; unknown keys refused).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NmpcSettings {
    /// Mass of the CoM particle `m`, kg (thesis: 50 kg).
    pub mass_kg: f64,
    /// Gravity magnitude, m/s^2 (acting along -z: the thesis' signed `g` is `-gravity`).
    pub gravity_mps2: f64,
    /// Nominal leg length `l0`, m (thesis: 1 m).
    pub leg_length_m: f64,
    /// Horizon length `N`, samples (thesis: 10).
    pub horizon: usize,
    /// Sampling period `T`, s. Not stated in chapter 4; 0.1 s is chapter 2's period, gives the
    /// thesis' 1 s horizon with N = 10 and puts a support change (every 0.8 s) on a sample.
    pub sampling_period_s: f64,
    /// RK4 sub-steps per sample of the prediction model (4.33). Not stated in the thesis. The
    /// horizontal dynamics have the time-varying rate `sum f / (m (c^z - p^z))`, about 10 s^-2,
    /// so one RK4 step of 0.1 s already has a relative local error of about `(omega T)^5 / 120
    /// = 3e-5`; two sub-steps (50 ms) bring it under 1e-6 and cost little.
    pub integrator_substeps: usize,
    /// Force-rate weight `alpha` of (4.36) (thesis: 1e-6), on the forces per unit mass `u / m`
    /// (s^4/m^2), as chapter 2's jerk weight (2.27); on the forces in N it would not be weak
    /// (the reading and its numbers: [`super::ocp`]).
    pub force_rate_weight: f64,
    /// SLIP weight `beta` of (4.43) (thesis: 4e-2); 0 switches the SLIP term off (4.3.1).
    pub slip_weight: f64,
    /// SLIP stiffness `k` of (4.42), kg/s^2 (thesis: 2000). The spring's rest length is
    /// `l0 + m g / k`: it carries the weight at the nominal leg length ([`super::ocp`]).
    pub slip_stiffness: f64,
    /// Terminal weight `gamma` of (4.37) (thesis: 1e3).
    pub terminal_weight: f64,
    /// Upper bound `u_max` of (4.41) on each contact point's vertical force, N. Not stated (the
    /// thesis writes infinity in (4.34)). The default `m g` per corner lets the four corners
    /// carry four times the body weight, well above the 1.2-1.5 of walking, while keeping the QP
    /// bounded.
    pub max_force_n: f64,
    /// Sole length along x, m (thesis: 20 cm). The contact points are its four corners.
    pub foot_length_m: f64,
    /// Sole width along y, m (thesis: 10 cm).
    pub foot_width_m: f64,
    /// Smallest admitted CoM height above the support's contact plane, `c^z - p^z`, m: the
    /// denominator of (4.31)-(4.32). A state or an iterate below it is an error.
    pub min_com_height_m: f64,
    /// SQP iterations per sample: 1 is the real-time iteration, 2 is the thesis' choice.
    pub sqp_iterations: usize,
    /// Levenberg-Marquardt term `mu I` added to the Gauss-Newton Hessian `J' J`. The force
    /// combination that moves neither the total force nor the CoP (the "twist" of the four
    /// corners) is seen only by the force-rate term, whose curvature is `alpha / m^2` (4e-10
    /// for the thesis' values); `mu` = 1e-12 keeps the Hessian's smallest eigenvalue away from
    /// zero without changing the step measurably. A `mu` near `alpha / m^2` damps the steps:
    /// with 1e-8 the real-time iteration strays 61 mm from the converged SQP on the stairs
    /// (1.1 mm with 1e-12).
    pub levenberg_marquardt: f64,
    /// Start each QP from the previous one's active bounds (keyed by absolute sample, so the
    /// shift carries them over); false solves every QP cold.
    pub qp_warm_start: bool,
}

impl Default for NmpcSettings {
    fn default() -> Self {
        Self {
            mass_kg: 50.0,
            gravity_mps2: 9.81,
            leg_length_m: 1.0,
            horizon: 10,
            sampling_period_s: 0.1,
            integrator_substeps: 2,
            force_rate_weight: 1e-6,
            slip_weight: 4e-2,
            slip_stiffness: 2000.0,
            terminal_weight: 1e3,
            max_force_n: 50.0 * 9.81,
            foot_length_m: 0.2,
            foot_width_m: 0.1,
            min_com_height_m: 0.3,
            sqp_iterations: 1,
            levenberg_marquardt: 1e-12,
            qp_warm_start: true,
        }
    }
}

impl NmpcSettings {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), NmpcError> {
        let positive = [
            ("mass_kg", self.mass_kg),
            ("gravity_mps2", self.gravity_mps2),
            ("leg_length_m", self.leg_length_m),
            ("sampling_period_s", self.sampling_period_s),
            ("max_force_n", self.max_force_n),
            ("foot_length_m", self.foot_length_m),
            ("foot_width_m", self.foot_width_m),
            ("min_com_height_m", self.min_com_height_m),
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(NmpcError::InvalidSetting {
                    key,
                    reason: "must be finite and > 0",
                });
            }
        }
        let non_negative = [
            ("force_rate_weight", self.force_rate_weight),
            ("slip_weight", self.slip_weight),
            ("slip_stiffness", self.slip_stiffness),
            ("terminal_weight", self.terminal_weight),
            ("levenberg_marquardt", self.levenberg_marquardt),
        ];
        for (key, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(NmpcError::InvalidSetting {
                    key,
                    reason: "must be finite and >= 0",
                });
            }
        }
        let counts = [
            ("horizon", self.horizon, 1, 200),
            ("integrator_substeps", self.integrator_substeps, 1, 1000),
            ("sqp_iterations", self.sqp_iterations, 1, 100),
        ];
        for (key, value, low, high) in counts {
            if value < low || value > high {
                return Err(NmpcError::InvalidSetting {
                    key,
                    reason: "out of range (horizon 1..=200, integrator_substeps 1..=1000, sqp_iterations 1..=100)",
                });
            }
        }
        if self.min_com_height_m >= self.leg_length_m {
            return Err(NmpcError::InvalidSetting {
                key: "min_com_height_m",
                reason: "must be below leg_length_m",
            });
        }
        if self.force_rate_weight + self.levenberg_marquardt <= 0.0 {
            return Err(NmpcError::InvalidSetting {
                key: "levenberg_marquardt",
                reason: "must be > 0 when force_rate_weight is 0 (the Hessian would be singular)",
            });
        }
        Ok(())
    }
}

/// Why the NMPC, its model or its plant gave no result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NmpcError {
    /// A setting is out of its domain.
    #[error("invalid NMPC setting `{key}`: {reason}")]
    InvalidSetting {
        /// The field's name.
        key: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A state, a force or a foot position holds a NaN or an infinity.
    #[error("NMPC input is not finite: {what}")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// The CoM is too close to (or below) the plane of the support's contact points: the
    /// denominator `c^z - p^z` of (4.31)-(4.32) would be (nearly) zero or negative.
    #[error("CoM height above the support {height_m:.4} m is below the minimum {min_m} m")]
    ComTooLow {
        /// `c^z - p^z`, m.
        height_m: f64,
        /// The settings' `min_com_height_m`.
        min_m: f64,
    },
    /// The CoM coincides with the foot point: the leg direction `(c - p)/||c - p||` of (4.35)
    /// and (4.43) is undefined.
    #[error("CoM at the foot point: the leg length {length_m:e} m has no direction")]
    DegenerateLeg {
        /// `||c - p||`, m.
        length_m: f64,
    },
    /// Fewer supports than the horizon's samples were given.
    #[error("{given} supports given for a horizon of {horizon} samples")]
    ShortSupports {
        /// Supports given.
        given: usize,
        /// Samples needed.
        horizon: usize,
    },
    /// [`Nmpc::feedback`](super::Nmpc::feedback) was called without a pending
    /// [`Nmpc::prepare`](super::Nmpc::prepare).
    #[error("NMPC feedback without a prepared linearization")]
    NotPrepared,
    /// The QP of an SQP iteration failed.
    #[error("NMPC QP failed: {0}")]
    Qp(#[from] QpError),
}
