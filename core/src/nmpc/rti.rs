//! The Gauss-Newton real-time iteration (Diehl et al. 2005; thesis 4.1) on the project's
//! active-set QP solver.
//!
//! Each sample:
//! 1. **preparation** ([`Nmpc::prepare`], before the state is measured): simulate the horizon
//!    from the predicted state `s̄_0` under the shifted previous solution `U`, linearize the
//!    residuals (`R`, `J_u`, `J_s`, [`super::ocp`]) and form the Gauss-Newton Hessian
//!    `H = J_u' J_u + mu I` (`mu`: [`NmpcSettings::levenberg_marquardt`]);
//! 2. **feedback** ([`Nmpc::feedback`], once the state `s_0` is known): the initial-value
//!    embedding `R + J_s (s_0 - s̄_0)` gives the gradient `q = J_u' (R + J_s (s_0 - s̄_0))`,
//!    and one QP in the force step `d` with the bounds (4.41) as rows
//!    `-U <= d <= u_max - U` is solved; `U += d`. With
//!    [`NmpcSettings::sqp_iterations`] > 1, each further iteration relinearizes at `s_0` and
//!    solves again (2 is the thesis' setting);
//! 3. **shift** ([`Nmpc::shift`]): after `u_0` is applied, `U` moves one interval forward (the
//!    last interval repeated) and the state after `u_0` is predicted for the next preparation.
//!
//! [`Nmpc::solve_converged`] iterates Gauss-Newton steps with a backtracking line search to
//! convergence: the reference the RTI is compared with.
//!
//! All buffers are allocated in [`Nmpc::new`]; a sample within the horizon allocates nothing.

use nalgebra::{DMatrix, DVector};

use super::model::{CONTACTS, Foot, Forces, PointMass, State};
use super::ocp::{Linearization, STAGE_ROWS, TERMINAL_ROWS, Weights};
use super::settings::{NmpcError, NmpcSettings};
use crate::qp::{ActiveSetSettings, ActiveSetSolver, QpProblem};

/// What one feedback reported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackReport {
    /// The force to apply now, `u_0`.
    pub forces: Forces,
    /// SQP iterations done (the settings' `sqp_iterations`).
    pub sqp_iterations: usize,
    /// QP solver iterations, summed over the SQP iterations.
    pub qp_iterations: u32,
    /// True when the first QP started from the previous active set.
    pub warm_started: bool,
    /// The largest force step `max |d|` of the last SQP iteration, N.
    pub last_step_n: f64,
}

/// What [`Nmpc::solve_converged`] reported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergedReport {
    /// Gauss-Newton iterations done.
    pub iterations: usize,
    /// The cost `1/2 ||R||^2` at the solution.
    pub cost: f64,
    /// The last accepted step, `max |t d|`, N.
    pub last_step_n: f64,
    /// True when the step fell below the tolerance before the iteration cap.
    pub converged: bool,
}

/// The initial guess of each corner: the weight shared by the four, within `u_max`, N.
fn weight_share(settings: &NmpcSettings) -> f64 {
    (settings.mass_kg * settings.gravity_mps2 / CONTACTS as f64).min(settings.max_force_n)
}

/// The 3D NMPC of chapter 4.3 solved by real-time iterations.
#[derive(Debug, Clone)]
pub struct Nmpc {
    settings: NmpcSettings,
    model: PointMass,
    weights: Weights,
    lin: Linearization,
    /// For the line search of [`Nmpc::solve_converged`] (residuals only).
    trial: Linearization,
    qp: QpProblem,
    solver: ActiveSetSolver,
    /// The stacked forces `U`, `CONTACTS N`.
    u: DVector<f64>,
    step: DVector<f64>,
    candidate: DVector<f64>,
    /// `R + J_s (s_0 - s̄_0)`.
    embedded: DVector<f64>,
    /// The force applied in the previous sample, `u_{-1}` of (4.36).
    before: Forces,
    /// The supports of the prepared linearization.
    feet: Vec<Foot>,
    /// `s̄_0` of the prepared linearization, `None` when none is prepared.
    prepared: Option<State>,
    /// The state inserted by the last feedback.
    last_state: Option<State>,
    /// Absolute index of the horizon's first sample (the QP row keys).
    sample: u64,
}

impl Nmpc {
    /// A controller with all its storage; the initial guess is the weight shared by the four
    /// corners, `m g / 4` each, at every interval (also as `u_{-1}`).
    pub fn new(settings: NmpcSettings) -> Result<Self, NmpcError> {
        settings.validate()?;
        let n = settings.horizon;
        let nu = CONTACTS * n;
        let mut rows = DMatrix::zeros(nu, 2 * nu);
        for i in 0..nu {
            rows[(i, i)] = 1.0;
            rows[(i, nu + i)] = -1.0;
        }
        let qp = QpProblem {
            hessian: DMatrix::zeros(nu, nu),
            gradient: DVector::zeros(nu),
            constraint_rows: rows,
            upper: DVector::zeros(2 * nu),
            row_keys: vec![0; 2 * nu],
        };
        let solver = ActiveSetSolver::new(ActiveSetSettings {
            max_variables: nu,
            max_constraints: 2 * nu,
            // Every Hessian is new (it depends on the state): one slot.
            cache_slots: 1,
            warm_start: settings.qp_warm_start,
            ..ActiveSetSettings::default()
        });
        let share = weight_share(&settings);
        Ok(Self {
            model: PointMass::new(&settings),
            weights: Weights::new(&settings),
            lin: Linearization::new(n),
            trial: Linearization::new(n),
            qp,
            solver,
            u: DVector::from_element(nu, share),
            step: DVector::zeros(nu),
            candidate: DVector::zeros(nu),
            embedded: DVector::zeros(STAGE_ROWS * n + TERMINAL_ROWS),
            before: Forces::from_element(share),
            feet: Vec::with_capacity(n),
            prepared: None,
            last_state: None,
            sample: 0,
            settings,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NmpcSettings {
        &self.settings
    }

    /// The model.
    pub fn model(&self) -> &PointMass {
        &self.model
    }

    /// The stacked forces `U` of the last solution (or the current guess).
    pub fn forces(&self) -> &DVector<f64> {
        &self.u
    }

    /// The forces of interval `i` of the current solution.
    pub fn interval_forces(&self, i: usize) -> Forces {
        Linearization::forces(&self.u, i)
    }

    /// The predicted states `s_0..s_N` of the last linearization (in a feedback with several
    /// SQP iterations, of the last one; before the final step was added).
    pub fn predicted_states(&self) -> &[State] {
        &self.lin.states
    }

    /// The last linearization (residual and Jacobians), for inspection and tests.
    pub fn linearization(&self) -> &Linearization {
        &self.lin
    }

    /// The QP of the last SQP iteration.
    pub fn qp(&self) -> &QpProblem {
        &self.qp
    }

    /// Sets the whole guess `U` to `forces` at every interval, and `u_{-1}` too (a start from
    /// rest, for instance).
    pub fn set_guess(&mut self, forces: &Forces) {
        for i in 0..self.settings.horizon {
            self.u.rows_mut(CONTACTS * i, CONTACTS).copy_from(forces);
        }
        self.before = *forces;
        self.prepared = None;
    }

    /// Back to the guess of [`Self::new`] (the weight shared by the corners at every interval
    /// and as `u_{-1}`), nothing prepared nor fed back: a start from rest after a fault. The
    /// QP's row keys keep counting samples, so no stale active set is taken for warm.
    pub fn restart(&mut self) {
        self.set_guess(&Forces::from_element(weight_share(&self.settings)));
        self.last_state = None;
    }

    /// The cost `1/2 ||R||^2` of the current guess from `state` over `feet` (nothing is kept).
    pub fn cost(&mut self, state: &State, feet: &[Foot]) -> Result<f64, NmpcError> {
        self.check_state(state, feet)?;
        self.trial.evaluate(
            &self.model,
            &self.settings,
            &self.weights,
            state,
            &self.u,
            &self.before,
            feet,
            false,
        )
    }

    /// Preparation phase: linearizes around the current guess (after [`Self::shift`], the
    /// shifted previous solution) from the predicted state, over the supports of the horizon's
    /// intervals (`feet[i]` for interval `i`; the first `N` are used).
    pub fn prepare(&mut self, predicted: &State, feet: &[Foot]) -> Result<(), NmpcError> {
        self.prepared = None;
        self.check_state(predicted, feet)?;
        self.set_feet(feet);
        self.linearize(predicted)?;
        self.prepared = Some(*predicted);
        Ok(())
    }

    /// Feedback phase: inserts the measured state and solves the QP (then, for
    /// `sqp_iterations` > 1, relinearizes at the state and solves again). Needs a pending
    /// [`Self::prepare`]. Returns `u_0`.
    pub fn feedback(&mut self, state: &State) -> Result<FeedbackReport, NmpcError> {
        let Some(predicted) = self.prepared else {
            return Err(NmpcError::NotPrepared);
        };
        self.check_state(state, &self.feet)?;
        self.prepared = None;
        let mut report = FeedbackReport {
            forces: Forces::zeros(),
            sqp_iterations: 0,
            qp_iterations: 0,
            warm_started: false,
            last_step_n: 0.0,
        };
        let delta = state - predicted;
        for iteration in 0..self.settings.sqp_iterations {
            if iteration > 0 {
                self.linearize(state)?;
            }
            // Initial-value embedding: only the first iteration was linearized elsewhere.
            self.embedded.copy_from(&self.lin.residual);
            if iteration == 0 {
                self.embedded.gemv(1.0, &self.lin.jac_s, &delta, 1.0);
            }
            let qp_report = self.solve_step()?;
            if iteration == 0 {
                report.warm_started = qp_report.0;
            }
            report.qp_iterations += qp_report.1;
            self.u += &self.step;
            self.clamp();
            report.sqp_iterations += 1;
            report.last_step_n = self.step.amax();
        }
        report.forces = self.interval_forces(0);
        self.last_state = Some(*state);
        Ok(report)
    }

    /// After `u_0` is applied: moves `U` one interval forward (repeating the last interval),
    /// makes `u_0` the next `u_{-1}`, and returns the state predicted one sample after the last
    /// feedback's state (the next preparation's `s̄_0`), or `None` before any feedback.
    pub fn shift(&mut self) -> Result<Option<State>, NmpcError> {
        let n = self.settings.horizon;
        self.before = self.interval_forces(0);
        let slice = self.u.as_mut_slice();
        slice.copy_within(CONTACTS.., 0);
        let last = CONTACTS * (n - 1);
        if n > 1 {
            slice.copy_within(last - CONTACTS..last, last);
        }
        self.sample += 1;
        self.prepared = None;
        let Some(state) = self.last_state.take() else {
            return Ok(None);
        };
        let foot = self.feet[0];
        self.model
            .integrate(
                &state,
                &self.before,
                &foot,
                self.settings.sampling_period_s,
                self.settings.integrator_substeps,
            )
            .map(Some)
    }

    /// Gauss-Newton iterations at `state` with a backtracking line search on `1/2 ||R||^2`
    /// (the step halved until the cost decreases, at most 30 times), from the current guess,
    /// until the largest accepted force step is below `tolerance_n` or `max_iterations` are
    /// done. Leaves the solution as the guess (no shift).
    pub fn solve_converged(
        &mut self,
        state: &State,
        feet: &[Foot],
        max_iterations: usize,
        tolerance_n: f64,
    ) -> Result<ConvergedReport, NmpcError> {
        self.check_state(state, feet)?;
        self.set_feet(feet);
        self.prepared = None;
        let mut report = ConvergedReport {
            iterations: 0,
            cost: f64::INFINITY,
            last_step_n: f64::INFINITY,
            converged: false,
        };
        for _ in 0..max_iterations {
            let cost = self.linearize(state)?;
            self.embedded.copy_from(&self.lin.residual);
            self.solve_step()?;
            let mut t = 1.0;
            let mut accepted = None;
            for _ in 0..30 {
                self.candidate.copy_from(&self.u);
                self.candidate.axpy(t, &self.step, 1.0);
                let trial = self.trial.evaluate(
                    &self.model,
                    &self.settings,
                    &self.weights,
                    state,
                    &self.candidate,
                    &self.before,
                    &self.feet,
                    false,
                );
                if let Ok(c) = trial
                    && c <= cost
                {
                    accepted = Some(c);
                    break;
                }
                t *= 0.5;
            }
            report.iterations += 1;
            let Some(c) = accepted else {
                report.cost = cost;
                report.last_step_n = 0.0;
                report.converged = true;
                break;
            };
            std::mem::swap(&mut self.u, &mut self.candidate);
            self.clamp();
            report.cost = c;
            report.last_step_n = t * self.step.amax();
            if report.last_step_n < tolerance_n {
                report.converged = true;
                break;
            }
        }
        self.last_state = Some(*state);
        Ok(report)
    }

    /// Checks a state against the first support: finite, above the contact plane.
    fn check_state(&self, state: &State, feet: &[Foot]) -> Result<(), NmpcError> {
        if !state.iter().all(|v| v.is_finite()) {
            return Err(NmpcError::NonFinite { what: "state" });
        }
        let n = self.settings.horizon;
        if feet.len() < n {
            return Err(NmpcError::ShortSupports {
                given: feet.len(),
                horizon: n,
            });
        }
        if !feet[..n]
            .iter()
            .all(|f| f.center.iter().all(|v| v.is_finite()))
        {
            return Err(NmpcError::NonFinite { what: "foot" });
        }
        let height = state[2] - feet[0].center.z;
        if height < self.settings.min_com_height_m {
            return Err(NmpcError::ComTooLow {
                height_m: height,
                min_m: self.settings.min_com_height_m,
            });
        }
        Ok(())
    }

    /// Keeps the first `N` supports (checked by [`Self::check_state`]).
    fn set_feet(&mut self, feet: &[Foot]) {
        self.feet.clear();
        self.feet.extend_from_slice(&feet[..self.settings.horizon]);
    }

    /// Simulates and linearizes at `(state, U)` over the kept supports, forms `H`; returns the
    /// cost.
    fn linearize(&mut self, state: &State) -> Result<f64, NmpcError> {
        let cost = self.lin.evaluate(
            &self.model,
            &self.settings,
            &self.weights,
            state,
            &self.u,
            &self.before,
            &self.feet,
            true,
        )?;
        // H = J_u' J_u + mu I (Gauss-Newton with a Levenberg-Marquardt term).
        self.qp
            .hessian
            .gemm_tr(1.0, &self.lin.jac_u, &self.lin.jac_u, 0.0);
        for i in 0..self.qp.hessian.nrows() {
            self.qp.hessian[(i, i)] += self.settings.levenberg_marquardt;
        }
        Ok(cost)
    }

    /// Solves the QP in the step `d` for the residual in `embedded`; returns (warm, iterations).
    fn solve_step(&mut self) -> Result<(bool, u32), NmpcError> {
        let nu = self.u.len();
        self.qp
            .gradient
            .gemv_tr(1.0, &self.lin.jac_u, &self.embedded, 0.0);
        let umax = self.settings.max_force_n;
        for i in 0..nu {
            // Rows d_i <= u_max - U_i and -d_i <= U_i (4.41), keyed by absolute sample, contact
            // and side, so the active bounds of a sample carry over the shift.
            self.qp.upper[i] = umax - self.u[i];
            self.qp.upper[nu + i] = self.u[i];
            let key =
                (self.sample + (i / CONTACTS) as u64) * CONTACTS as u64 + (i % CONTACTS) as u64;
            self.qp.row_keys[i] = 2 * key;
            self.qp.row_keys[nu + i] = 2 * key + 1;
        }
        let report = self.solver.solve_into(&self.qp, &mut self.step)?;
        Ok((report.warm_started, report.iterations))
    }

    /// Projects `U` on the box (4.41): removes the rounding of `U + d` at an active bound.
    fn clamp(&mut self) {
        let umax = self.settings.max_force_n;
        self.u.iter_mut().for_each(|v| *v = v.clamp(0.0, umax));
    }
}
