//! Quadratic programs of the LMPC, independent of any solver:
//! minimize `1/2 x' H x + q' x` subject to `A x <= b` (2.52), with a dense `H` and `A`.
//! [`QpSolver`] is what a solver implements; [`ClarabelSolver`] is the interior-point
//! reference (no warm start; reused through `update_*` when the sparsity pattern repeats).

mod clarabel;

pub use self::clarabel::ClarabelSolver;

use nalgebra::{DMatrix, DVector};

/// A dense convex QP: minimize `1/2 x' H x + q' x` subject to `A x <= b`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpProblem {
    /// Hessian `H` (symmetric positive semi-definite), n x n.
    pub hessian: DMatrix<f64>,
    /// Linear term `q`, n.
    pub gradient: DVector<f64>,
    /// Constraint matrix `A`, m x n.
    pub constraints: DMatrix<f64>,
    /// Upper bounds `b`, m.
    pub upper: DVector<f64>,
}

impl QpProblem {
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

    /// Largest violation `max(A x - b, 0)` at `x`.
    pub fn max_violation(&self, x: &DVector<f64>) -> f64 {
        let r = &self.constraints * x - &self.upper;
        r.iter().fold(0.0, |m: f64, v| m.max(*v))
    }
}

/// A solution of a [`QpProblem`].
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    /// The optimal point.
    pub x: DVector<f64>,
    /// The objective value at `x`.
    pub objective: f64,
    /// Solver iterations.
    pub iterations: u32,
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
    /// The solver failed numerically or rejected the data.
    #[error("QP solver failed: {reason}")]
    SolverFailure {
        /// What the solver reported.
        reason: String,
    },
}

/// A QP solver.
pub trait QpSolver {
    /// Solves `qp`. Implementations may keep state between calls (factorizations, patterns).
    fn solve(&mut self, qp: &QpProblem) -> Result<QpSolution, QpError>;

    /// A short name for logs and summaries.
    fn name(&self) -> &'static str;
}
