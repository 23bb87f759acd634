//! A primary solver with a fallback: the real-time path runs the active-set solver and hands a
//! QP it cannot solve (iteration cap, infeasibility, a non-convex or unfactorable Hessian) to
//! Clarabel, counting each hand-over. A QP the fallback cannot solve either is reported with the
//! fallback's error; a QP with non-finite data is reported at once.

use nalgebra::DVector;

use super::{QpError, QpProblem, QpSolver, SolveReport};

/// Runs `primary`, then `fallback` when `primary` fails.
pub struct FallbackSolver<P, F> {
    primary: P,
    fallback: F,
    fallbacks: u64,
    last_primary_error: Option<QpError>,
    /// True when the fallback solved the last QP.
    last_by_fallback: bool,
}

impl<P: QpSolver, F: QpSolver> FallbackSolver<P, F> {
    /// Combines two solvers.
    pub fn new(primary: P, fallback: F) -> Self {
        Self {
            primary,
            fallback,
            fallbacks: 0,
            last_primary_error: None,
            last_by_fallback: false,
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
}

impl<P: QpSolver, F: QpSolver> QpSolver for FallbackSolver<P, F> {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        self.solve_handing_on(qp, x, true)
    }

    fn solve_or_infeasible(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
    ) -> Result<SolveReport, QpError> {
        self.solve_handing_on(qp, x, false)
    }

    fn name(&self) -> &'static str {
        self.primary.name()
    }

    fn dual_solution(&self, multipliers: &mut [f64], active: &mut Vec<usize>) -> bool {
        if self.last_by_fallback {
            self.fallback.dual_solution(multipliers, active)
        } else {
            self.primary.dual_solution(multipliers, active)
        }
    }
}

impl<P: QpSolver, F: QpSolver> FallbackSolver<P, F> {
    /// Runs the primary, then the fallback on its failure; an infeasible verdict is handed on
    /// only when `infeasible_to_fallback`.
    fn solve_handing_on(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
        infeasible_to_fallback: bool,
    ) -> Result<SolveReport, QpError> {
        self.last_by_fallback = false;
        match self.primary.solve(qp, x) {
            Ok(report) => Ok(report),
            // Bad data is bad for every solver: report it, do not hand it on.
            Err(e @ QpError::NonFinite { .. }) => Err(e),
            Err(e @ QpError::Infeasible { .. }) if !infeasible_to_fallback => {
                self.last_primary_error = Some(e.clone());
                Err(e)
            }
            Err(e) => {
                self.fallbacks += 1;
                self.last_primary_error = Some(e);
                self.last_by_fallback = true;
                let report = self.fallback.solve(qp, x)?;
                Ok(SolveReport {
                    fell_back: true,
                    ..report
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;

    use super::*;
    use crate::qp::{ActiveSetSettings, ActiveSetSolver, ClarabelSolver};

    fn solver() -> FallbackSolver<ActiveSetSolver, ClarabelSolver> {
        FallbackSolver::new(
            ActiveSetSolver::new(ActiveSetSettings::default()),
            ClarabelSolver::new(),
        )
    }

    fn box_qp(upper: [f64; 2]) -> QpProblem {
        // minimize x^2 s.t. x <= u0, -x <= u1
        QpProblem::new(
            DMatrix::identity(1, 1) * 2.0,
            DVector::zeros(1),
            &DMatrix::from_row_slice(2, 1, &[1.0, -1.0]),
            DVector::from_row_slice(&upper),
            vec![0, 1],
        )
    }

    #[test]
    fn infeasible_problems_go_to_the_fallback_and_are_counted() {
        let mut s = solver();
        let mut x = DVector::zeros(1);
        s.solve(&box_qp([1.0, 1.0]), &mut x).unwrap();
        assert_eq!(s.fallbacks(), 0);
        let err = s.solve(&box_qp([-1.0, -1.0]), &mut x).unwrap_err();
        assert!(matches!(err, QpError::Infeasible { .. }), "{err:?}");
        assert_eq!(s.fallbacks(), 1);
        assert!(matches!(
            s.last_primary_error(),
            Some(QpError::Infeasible { .. })
        ));
    }

    /// A caller with its own remedy gets the fast path's infeasible verdict, and the
    /// fallback is not run; a feasible QP is solved as by `solve`.
    #[test]
    fn an_infeasible_verdict_is_kept_for_a_caller_with_a_remedy() {
        let mut s = solver();
        let mut x = DVector::zeros(1);
        let err = s
            .solve_or_infeasible(&box_qp([-1.0, -1.0]), &mut x)
            .unwrap_err();
        assert!(matches!(err, QpError::Infeasible { .. }), "{err:?}");
        assert_eq!(s.fallbacks(), 0);
        assert!(matches!(
            s.last_primary_error(),
            Some(QpError::Infeasible { .. })
        ));
        let report = s.solve_or_infeasible(&box_qp([1.0, 1.0]), &mut x).unwrap();
        assert!(!report.fell_back);
        assert_eq!(x[0], 0.0);
    }

    #[test]
    fn non_finite_data_is_not_handed_on() {
        let mut s = solver();
        let err = s
            .solve(&box_qp([f64::NAN, 1.0]), &mut DVector::zeros(1))
            .unwrap_err();
        assert_eq!(err, QpError::NonFinite { part: "upper" });
        assert_eq!(s.fallbacks(), 0);
    }
}
