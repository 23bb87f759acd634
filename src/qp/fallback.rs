//! A primary solver with a fallback: the real-time path runs the active-set solver and hands a
//! QP it cannot solve (iteration cap, infeasibility, a non-convex or unfactorable Hessian) to
//! Clarabel, counting each hand-over. A QP the fallback cannot solve either is reported with the
//! fallback's error.

use nalgebra::DVector;

use super::{QpError, QpProblem, QpSolver, SolveReport};

/// Runs `primary`, then `fallback` when `primary` fails.
pub struct FallbackSolver<P, F> {
    primary: P,
    fallback: F,
    fallbacks: u64,
    last_primary_error: Option<QpError>,
}

impl<P: QpSolver, F: QpSolver> FallbackSolver<P, F> {
    /// Combines two solvers.
    pub fn new(primary: P, fallback: F) -> Self {
        Self {
            primary,
            fallback,
            fallbacks: 0,
            last_primary_error: None,
        }
    }

    /// How many QPs went to the fallback.
    pub fn fallbacks(&self) -> u64 {
        self.fallbacks
    }

    /// The primary's error on the last QP it failed.
    pub fn last_primary_error(&self) -> Option<&QpError> {
        self.last_primary_error.as_ref()
    }

    /// The primary solver.
    pub fn primary(&self) -> &P {
        &self.primary
    }
}

impl<P: QpSolver, F: QpSolver> QpSolver for FallbackSolver<P, F> {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        match self.primary.solve(qp, x) {
            Ok(report) => Ok(report),
            Err(e) => {
                self.fallbacks += 1;
                self.last_primary_error = Some(e);
                let report = self.fallback.solve(qp, x)?;
                Ok(SolveReport {
                    fell_back: true,
                    ..report
                })
            }
        }
    }

    fn name(&self) -> &'static str {
        self.primary.name()
    }
}
