//! The optimal control problem (4.38)-(4.43) as a nonlinear least-squares problem in the forces
//! alone (single shooting), and its Gauss-Newton linearization.
//!
//! The cost is `1/2 ||R(s_0, U)||^2` with, for each interval `i = 0..N-1` of the horizon (force
//! `u_i` on the support foot `p_i` of that interval, state `s_{i+1}` at its end), eight rows:
//!
//! ```text
//! sqrt(2)         (||c_{i+1} - p_i|| - l0)                                      (4.35)
//! sqrt(beta)      (c''(s_{i+1}, u_i) - (k/m)(l_s/||c_{i+1} - p_i|| - 1)(c_{i+1} - p_i) - g_vec)
//!                                                           (4.43), l_s = l0 + m g / k
//! sqrt(alpha) / m (u_i - u_{i-1})                                               (4.36)
//! ```
//!
//! and three terminal rows `sqrt(gamma) (c_N - p_{N-1} - c0)`, `c0 = (0, 0, l0)` (4.37), so that
//! `1/2 ||R||^2` is (4.38)-(4.39) plus the SLIP term, in the reading of the next two sections.
//! `u_{-1}` is the force applied in the previous sample (known). The leg and SLIP terms are
//! evaluated at the end of each interval, with the force of that interval (the left limit of
//! the piecewise-constant `c''`): every stage row then depends on `(s_{i+1}, u_i)` alone.
//!
//! # The force-rate term (4.36) on the forces per unit mass
//!
//! The thesis calls (4.36) a "weakly weighted 'inertial' term on the derivative of the forces"
//! that smoothens the CoM trajectory "(cf. Chapter 2)", whose jerk term (2.27) has the same
//! `alpha = 1e-6`. Every other term of (4.38)-(4.43) is kinematic (m^2, (m/s^2)^2); the force
//! units are not stated. Applied to the forces in N, `alpha = 1e-6` is not weak: on the
//! stairs without SLIP its cost is 10 times the leg-length term's (2.1e-2 against 2.2e-3,
//! summed over the samples), it spreads every change of support over three samples, and the
//! force sum peaks at only 509-512 N (4 % over `m g`) at every change, the stairs included,
//! where the thesis' Fig. 4.4 shows "pronounced peaks between single support phases", the
//! largest on the stairs. Applied, as chapter 2's jerk, to the acceleration each corner gives
//! the mass, `u / m` (m/s^2; its difference over a sample is the jerk times `T`), it no longer
//! dominates (6.2e-5 against 6.3e-5, the leg-length cost 35 times smaller) and the peaks are
//! those of a rigid leg redirected at each change: 524-530 N on the flat, 691-695 N onto the
//! 4 cm steps. That is the reading here: the row is `sqrt(alpha) (u_i - u_{i-1}) / m`.
//!
//! # The SLIP term (4.42)-(4.43): a spring that carries the weight at `l0`
//!
//! As printed, the spring's rest length is `l0`: at rest (`c'' = 0`) the residual vanishes only
//! when `(k/m)(l0/||d|| - 1) ||d|| = g`, a leg compressed by `m g / k` = 0.245 m (25 % of `l0`)
//! for the thesis' m 50 kg and k 2000 kg/s^2. Against the leg-length term the optimum of
//! `dl^2 + (beta/2)(g - (k/m) dl)^2` is `dl` = 0.238 m: the SLIP term, "weakly weighted" in the
//! text, would overrule "the dominant leg-length term" (4.3.1) and the CoM would walk 0.27 m
//! low (measured: 0.72-0.73 m above the foot), dropping there in a first-step transient whose
//! force (771 N) is the largest of the walk, not "smaller for the entire simulation" (4.3.2).
//! Both statements hold when the spring carries the weight at the nominal length: its rest
//! length is `l_s = l0 + m g / k`, so that at `||d|| = l0` the spring's acceleration is
//! `g d / l0` (the rigid inverted pendulum's, for any leg direction) and it deviates from it by
//! `(k/m)(l0 - ||d||)` along the leg. Written without `l_s`, the spring term is
//! `(k/m)(l0/||d|| - 1) d + g d/||d||`, defined for every `k >= 0`. The leg is the thesis'
//! `c - p` from the sole centre, as in (4.35). With it and the force rate above, the force
//! peaks between single supports are smaller with SLIP at every change (494-501 N on the flat,
//! 531-556 N onto the steps, against 524-695 N), the CoM stays near `l0` (step profile
//! 0.990-1.001 m), lowest in the middle of the step (the sinusoidal profile). Comparing the spring with the force's
//! deviation from `m g` instead (dropping `g_vec`: the spring carries no weight sideways)
//! gives the same peaks within 2 N. With the printed rest length the peaks after the first
//! step are smaller too (490-628 N) but the CoM walks 0.27 m low after the 771 N transient;
//! with the force rate on N, the new spring gives 495-553 N against 509-512 N: larger on the
//! stairs (the figure's claim fails).
//!
//! Condensing: `d s_{i+1} / d u_j = Phi_i ... Phi_{j+1} Psi_j` with `Phi`, `Psi` the integrator's
//! Jacobians; each stage's row block is chained backwards over fixed-size matrices, so a
//! linearization allocates nothing.

use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector3};

use super::model::{CONTACTS, Foot, ForceJacobian, Forces, PointMass, State, StateJacobian};
use super::settings::{NmpcError, NmpcSettings};

/// Residual rows per interval: leg length, SLIP (3), force rate (4).
pub const STAGE_ROWS: usize = 1 + 3 + CONTACTS;
/// Terminal rows.
pub const TERMINAL_ROWS: usize = 3;

/// Smallest leg length `||c - p||` accepted, m.
const MIN_LEG: f64 = 1e-9;

/// The square roots of the weights (the cost is `1/2 ||R||^2`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    leg: f64,
    slip: f64,
    rate: f64,
    terminal: f64,
    stiffness_per_mass: f64,
    leg_length: f64,
    gravity: f64,
}

impl Weights {
    /// From the settings.
    pub fn new(s: &NmpcSettings) -> Self {
        Self {
            leg: 2f64.sqrt(),
            slip: s.slip_weight.sqrt(),
            rate: s.force_rate_weight.sqrt() / s.mass_kg,
            terminal: s.terminal_weight.sqrt(),
            stiffness_per_mass: s.slip_stiffness / s.mass_kg,
            leg_length: s.leg_length_m,
            gravity: s.gravity_mps2,
        }
    }
}

/// One interval's rows and their Jacobians with respect to `s_{i+1}`, `u_i` and `u_{i-1}`
/// (the last is `-sqrt(alpha) I` on the rate rows, constant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageRows {
    /// The residuals.
    pub r: SVector<f64, STAGE_ROWS>,
    /// `d r / d s_{i+1}`.
    pub ds: SMatrix<f64, STAGE_ROWS, 6>,
    /// `d r / d u_i`.
    pub du: SMatrix<f64, STAGE_ROWS, CONTACTS>,
}

/// The rows of interval `i` (module docs).
pub fn stage_rows(
    model: &PointMass,
    w: &Weights,
    end: &State,
    force: &Forces,
    before: &Forces,
    foot: &Foot,
) -> Result<StageRows, NmpcError> {
    let d: Vector3<f64> = end.fixed_rows::<3>(0) - foot.center;
    let n = d.norm();
    // `n < MIN_LEG` is false for a NaN: test the accepted range instead.
    if n.is_nan() || n < MIN_LEG {
        return Err(NmpcError::DegenerateLeg { length_m: n });
    }
    let (rate, a, b) = model.derivative(end, force, foot)?;
    let acc: Vector3<f64> = rate.fixed_rows::<3>(3).into_owned();
    let mut r = SVector::<f64, STAGE_ROWS>::zeros();
    let mut ds = SMatrix::<f64, STAGE_ROWS, 6>::zeros();
    let mut du = SMatrix::<f64, STAGE_ROWS, CONTACTS>::zeros();

    // (4.35): d ||d|| / d c = d / ||d||.
    r[0] = w.leg * (n - w.leg_length);
    for j in 0..3 {
        ds[(0, j)] = w.leg * d[j] / n;
    }

    // (4.43) with the rest length l0 + m g / k (module docs): spring = s d with
    // s = (k/m)(l0/n - 1) + g/n, d spring / d c = s I - ((k/m) l0 + g) d d' / n^3.
    let scale = w.stiffness_per_mass * (w.leg_length / n - 1.0) + w.gravity / n;
    let spring = d * scale;
    let g_vec = Vector3::new(0.0, 0.0, -w.gravity);
    let slip = (acc - spring - g_vec) * w.slip;
    r.fixed_rows_mut::<3>(1).copy_from(&slip);
    let dd = d * d.transpose() * ((w.stiffness_per_mass * w.leg_length + w.gravity) / (n * n * n));
    let dspring = SMatrix::<f64, 3, 3>::identity() * scale - dd;
    let mut dslip = a.fixed_rows::<3>(3).into_owned();
    dslip
        .fixed_columns_mut::<3>(0)
        .zip_apply(&dspring, |x, y| *x -= y);
    ds.fixed_rows_mut::<3>(1).copy_from(&(dslip * w.slip));
    du.fixed_rows_mut::<3>(1)
        .copy_from(&(b.fixed_rows::<3>(3) * w.slip));

    // (4.36).
    let rate = (force - before) * w.rate;
    r.fixed_rows_mut::<CONTACTS>(4).copy_from(&rate);
    for k in 0..CONTACTS {
        du[(4 + k, k)] = w.rate;
    }
    Ok(StageRows { r, ds, du })
}

/// The terminal rows (4.37) and their Jacobian with respect to `s_N`.
pub fn terminal_rows(
    w: &Weights,
    end: &State,
    foot: &Foot,
) -> (SVector<f64, TERMINAL_ROWS>, SMatrix<f64, TERMINAL_ROWS, 6>) {
    let c0 = Vector3::new(0.0, 0.0, w.leg_length);
    let r = (end.fixed_rows::<3>(0) - foot.center - c0) * w.terminal;
    let mut ds = SMatrix::<f64, TERMINAL_ROWS, 6>::zeros();
    for j in 0..3 {
        ds[(j, j)] = w.terminal;
    }
    (r, ds)
}

/// The Gauss-Newton linearization of the condensed problem at `(s_0, U)`: the residual `R`, its
/// Jacobians `J_u = dR/dU` and `J_s = dR/ds_0`, and the predicted states. All buffers are
/// allocated at construction.
#[derive(Debug, Clone)]
pub struct Linearization {
    /// `s_0 .. s_N`.
    pub states: Vec<State>,
    /// `d s_{i+1} / d s_i` of each interval.
    phis: Vec<StateJacobian>,
    /// `d s_{i+1} / d u_i` of each interval.
    psis: Vec<ForceJacobian>,
    /// `R`, `STAGE_ROWS N + TERMINAL_ROWS`.
    pub residual: DVector<f64>,
    /// `dR/dU`, rows x `CONTACTS N`.
    pub jac_u: DMatrix<f64>,
    /// `dR/ds_0`, rows x 6.
    pub jac_s: DMatrix<f64>,
}

impl Linearization {
    /// Buffers for a horizon of `n` intervals.
    pub fn new(n: usize) -> Self {
        let rows = STAGE_ROWS * n + TERMINAL_ROWS;
        Self {
            states: vec![State::zeros(); n + 1],
            phis: vec![StateJacobian::zeros(); n],
            psis: vec![ForceJacobian::zeros(); n],
            residual: DVector::zeros(rows),
            jac_u: DMatrix::zeros(rows, CONTACTS * n),
            jac_s: DMatrix::zeros(rows, 6),
        }
    }

    /// Intervals of the horizon.
    pub fn horizon(&self) -> usize {
        self.phis.len()
    }

    /// The forces of interval `i` in the stacked `u`.
    pub fn forces(u: &DVector<f64>, i: usize) -> Forces {
        Forces::from_column_slice(&u.as_slice()[CONTACTS * i..CONTACTS * (i + 1)])
    }

    /// Simulates from `s0` under `u`, then evaluates `R` and, when `jacobians`, `J_u` and `J_s`.
    /// Returns the cost `1/2 ||R||^2`.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        model: &PointMass,
        settings: &NmpcSettings,
        w: &Weights,
        s0: &State,
        u: &DVector<f64>,
        before: &Forces,
        feet: &[Foot],
        jacobians: bool,
    ) -> Result<f64, NmpcError> {
        let n = self.horizon();
        if feet.len() < n {
            return Err(NmpcError::ShortSupports {
                given: feet.len(),
                horizon: n,
            });
        }
        let (t, sub) = (settings.sampling_period_s, settings.integrator_substeps);
        // Forward simulation (4.33).
        self.states[0] = *s0;
        for (i, foot) in feet.iter().take(n).enumerate() {
            let f = Self::forces(u, i);
            if jacobians {
                let (next, phi, psi) =
                    model.integrate_with_jacobians(&self.states[i], &f, foot, t, sub)?;
                self.states[i + 1] = next;
                self.phis[i] = phi;
                self.psis[i] = psi;
            } else {
                self.states[i + 1] = model.integrate(&self.states[i], &f, foot, t, sub)?;
            }
        }
        if jacobians {
            self.jac_u.fill(0.0);
        }
        // Stage rows.
        for (i, foot) in feet.iter().take(n).enumerate() {
            let f = Self::forces(u, i);
            let prev = if i == 0 {
                *before
            } else {
                Self::forces(u, i - 1)
            };
            let rows = stage_rows(model, w, &self.states[i + 1], &f, &prev, foot)?;
            let r0 = STAGE_ROWS * i;
            self.residual.rows_mut(r0, STAGE_ROWS).copy_from(&rows.r);
            if jacobians {
                self.chain(r0, i, &rows.ds);
                let mut block = self
                    .jac_u
                    .fixed_view_mut::<STAGE_ROWS, CONTACTS>(r0, CONTACTS * i);
                block += rows.du;
                if i > 0 {
                    for k in 0..CONTACTS {
                        self.jac_u[(r0 + 4 + k, CONTACTS * (i - 1) + k)] -= w.rate;
                    }
                }
            }
        }
        // Terminal rows.
        let (r, ds) = terminal_rows(w, &self.states[n], &feet[n - 1]);
        let r0 = STAGE_ROWS * n;
        self.residual.rows_mut(r0, TERMINAL_ROWS).copy_from(&r);
        if jacobians {
            self.chain(r0, n - 1, &ds);
        }
        if !self.residual.iter().all(|v| v.is_finite()) {
            return Err(NmpcError::NonFinite { what: "residual" });
        }
        Ok(0.5 * self.residual.norm_squared())
    }

    /// Writes `G dS_{last+1}/dU` into `J_u` and `G dS_{last+1}/ds_0` into `J_s` at row `r0`,
    /// chaining `G` backwards over the intervals.
    fn chain<const R: usize>(&mut self, r0: usize, last: usize, g: &SMatrix<f64, R, 6>) {
        let mut g = *g;
        for j in (0..=last).rev() {
            let block = g * self.psis[j];
            self.jac_u
                .fixed_view_mut::<R, CONTACTS>(r0, CONTACTS * j)
                .copy_from(&block);
            g *= self.phis[j];
        }
        self.jac_s.fixed_view_mut::<R, 6>(r0, 0).copy_from(&g);
    }
}
