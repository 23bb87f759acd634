//! Quadratic programs of the LMPC, independent of any solver:
//! minimize `1/2 x' H x + q' x` subject to `A x <= b` (2.52), with a dense `H` and `A`.
//! [`QpSolver`] is what a solver implements. Two implementations:
//! - [`ActiveSetSolver`]: the real-time path, a dense dual active-set method (Goldfarb and
//!   Idnani 1983) with a Hessian factor cache and a warm start from the previous active set;
//! - [`ClarabelSolver`]: the interior-point reference (no warm start; reused through
//!   `update_*` when the sparsity pattern repeats).
//!
//! [`FallbackSolver`] runs the first and hands a replan it cannot solve to the second;
//! [`SolverKind`] is the configuration choice between them. [`kkt_certificate`] checks any
//! solution against the optimality conditions, independently of the solver.

mod active_set;
mod certificate;
mod clarabel;
mod fallback;
mod kind;

pub use self::active_set::{ActiveSetSettings, ActiveSetSolver, ActiveSetStats};
pub use self::certificate::{KktCertificate, kkt_certificate};
pub use self::clarabel::{ClarabelSolver, FALLBACK_TOLERANCE};
pub use self::fallback::FallbackSolver;
pub use self::kind::SolverKind;

use nalgebra::{DMatrix, DVector};

/// Identity of a constraint row across consecutive QPs of a receding horizon: two rows with the
/// same key in two problems stand for the same physical constraint (the same edge of the same
/// support at the same absolute sample, for instance). Solvers use it to warm-start.
pub type RowKey = u64;

/// A dense convex QP: minimize `1/2 x' H x + q' x` subject to `A x <= b`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpProblem {
    /// Hessian `H` (symmetric positive semi-definite), n x n; the active-set solver reads only
    /// its lower triangle.
    pub hessian: DMatrix<f64>,
    /// Linear term `q`, n.
    pub gradient: DVector<f64>,
    /// The constraint matrix stored by rows: `A'`, n x m, so that column i is row i of `A`,
    /// contiguous (the LMPC writes rows, and the active-set solver reads them).
    pub constraint_rows: DMatrix<f64>,
    /// Upper bounds `b`, m.
    pub upper: DVector<f64>,
    /// One [`RowKey`] per row of `A`, or empty when rows have no identity (no warm start).
    pub row_keys: Vec<RowKey>,
}

impl QpProblem {
    /// A problem from `A` given as an m x n matrix (stored transposed).
    pub fn new(
        hessian: DMatrix<f64>,
        gradient: DVector<f64>,
        constraints: &DMatrix<f64>,
        upper: DVector<f64>,
        row_keys: Vec<RowKey>,
    ) -> Self {
        Self {
            hessian,
            gradient,
            constraint_rows: constraints.transpose(),
            upper,
            row_keys,
        }
    }

    /// `A`, m x n (a copy).
    pub fn constraints(&self) -> DMatrix<f64> {
        self.constraint_rows.transpose()
    }

    /// Number of variables.
    pub fn num_variables(&self) -> usize {
        self.gradient.len()
    }

    /// Number of inequality rows.
    pub fn num_constraints(&self) -> usize {
        self.upper.len()
    }

    /// Objective value at `x`.
    pub fn objective(&self, x: &DVector<f64>) -> f64 {
        0.5 * (x.transpose() * &self.hessian * x)[0] + self.gradient.dot(x)
    }

    /// This problem with the variable bounds `-bound_abs <= x_j <= bound_abs` appended as two
    /// rows per variable (`x_j <= bound_abs`, then `-x_j <= bound_abs`), keyed `u64::MAX - 2j`
    /// and `u64::MAX - 2j - 1`: jrl-walkgen's form of the same QP, where "no bound" is 1e8.
    pub fn with_variable_bounds(&self, bound_abs: f64) -> Self {
        let (n, m) = (self.num_variables(), self.num_constraints());
        let mut rows = DMatrix::zeros(n, m + 2 * n);
        rows.view_mut((0, 0), (n, m))
            .copy_from(&self.constraint_rows);
        let mut upper = DVector::zeros(m + 2 * n);
        upper.rows_mut(0, m).copy_from(&self.upper);
        let mut keys = self.row_keys.clone();
        for j in 0..n {
            rows[(j, m + 2 * j)] = 1.0;
            rows[(j, m + 2 * j + 1)] = -1.0;
            upper[m + 2 * j] = bound_abs;
            upper[m + 2 * j + 1] = bound_abs;
            if !self.row_keys.is_empty() {
                keys.extend([u64::MAX - 2 * j as u64, u64::MAX - 2 * j as u64 - 1]);
            }
        }
        Self {
            constraint_rows: rows,
            upper,
            row_keys: keys,
            ..self.clone()
        }
    }

    /// Largest violation `max(A x - b, 0)` at `x`.
    pub fn max_violation(&self, x: &DVector<f64>) -> f64 {
        let r = self.constraint_rows.tr_mul(x) - &self.upper;
        r.iter().fold(0.0, |m: f64, v| m.max(*v))
    }
}

/// What a successful solve reports (the point itself is written into the caller's vector).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// The objective value at the solution.
    pub objective: f64,
    /// Solver iterations (interior-point iterations, or active-set additions and removals).
    pub iterations: u32,
    /// True when the solve started from the previous problem's active set (and did not have to
    /// be retried cold).
    pub warm_started: bool,
    /// True when the primary solver failed and the fallback solved this problem.
    pub fell_back: bool,
}

/// Why a QP gave no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// The constraints admit no point: the requested motion is not feasible.
    #[error("QP infeasible ({rows} constraints, {vars} variables)")]
    Infeasible {
        /// Constraint rows.
        rows: usize,
        /// Variables.
        vars: usize,
    },
    /// The solver stopped on its iteration cap.
    #[error("QP solver hit its iteration limit after {iterations} iterations")]
    IterationLimit {
        /// Iterations done.
        iterations: u32,
    },
    /// The Hessian is not positive semi-definite (a pivot of its Cholesky factorization is
    /// negative), so the problem is not convex.
    #[error("QP Hessian is not positive semi-definite (Cholesky pivot {pivot} is {value:e})")]
    NotConvex {
        /// Index of the failing pivot.
        pivot: usize,
        /// Its value.
        value: f64,
    },
    /// The data holds a NaN or an infinity (in the named part: `hessian`, `gradient`,
    /// `constraints` or `upper`; an infinite bound is refused too: drop the row instead), so
    /// no solver is asked.
    #[error("QP data is not finite: {part} holds a NaN or an infinity")]
    NonFinite {
        /// Which part of the problem.
        part: &'static str,
    },
    /// The solver's arithmetic broke down (what it found is named), e.g. a point that is not
    /// finite; the fallback solver may still succeed.
    #[error("QP solver broke down numerically: {what}")]
    Numerical {
        /// What went wrong.
        what: &'static str,
    },
    /// The solver failed numerically or rejected the data.
    #[error("QP solver failed: {reason}")]
    SolverFailure {
        /// What the solver reported.
        reason: String,
    },
}

/// A QP solver.
pub trait QpSolver {
    /// Solves `qp` and writes the optimal point into `x` (resized to `n` if needed).
    /// Implementations may keep state between calls (factorizations, patterns, active sets).
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError>;

    /// As [`Self::solve`], for a caller with its own remedy for an infeasible QP (the replan
    /// made again without the CoM reachability rows): a solver with a fallback returns its
    /// fast path's [`QpError::Infeasible`] as it is, rather than handing the QP to a slower
    /// solver to confirm it. Every other failure goes to the fallback as in `solve`.
    fn solve_or_infeasible(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
    ) -> Result<SolveReport, QpError> {
        self.solve(qp, x)
    }

    /// A short name for logs and summaries.
    fn name(&self) -> &'static str;

    /// The dual solution of the last successful solve: writes its multipliers into
    /// `multipliers` (one per row, `lambda >= 0` with `H x + q + A' lambda = 0`; zero on rows
    /// off the active set) and the indices of its active rows into `active` (cleared first; an
    /// interior-point solver has no active set and leaves it empty). Returns false, writing
    /// nothing, when the solver keeps no multipliers, when the last solve failed, or when
    /// `multipliers` does not have one entry per row of that QP. Not for the real-time path:
    /// `active` may grow.
    fn dual_solution(&self, multipliers: &mut [f64], active: &mut Vec<usize>) -> bool {
        let _ = (multipliers, active);
        false
    }
}
