//! The Clarabel interior-point path: exact sparsity pattern, presolve off, and solver objects
//! reused through `update_P/q/A/b` (Clarabel 0.11 has no warm start: every solve starts from
//! its own initial iterate). The pattern changes with the gait phase (which samples belong to
//! which step) and with foot rotations, and repeats with the gait, so one solver object is
//! kept per pattern seen, up to [`MAX_CACHED_PATTERNS`]. A row whose bound exceeds 1 is divided
//! by it before Clarabel sees it, so that far "no bound" rows (1e8) neither stall the solver
//! nor loosen its tolerances.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

use super::{QpError, QpProblem, QpSolver, SolveReport};

/// Clarabel's own default gap and feasibility tolerance.
pub const DEFAULT_TOLERANCE: f64 = 1e-8;

/// The tolerance of the fallback behind the active-set solver: tighter than Clarabel's
/// default, as it stands in for an exact solver (at 1e-8 its point lies up to 1e-2 off the
/// optimum along the flat jerk directions, at 1e-10 about 1e-3).
pub const FALLBACK_TOLERANCE: f64 = 1e-10;

/// Most solver objects kept (least recently used dropped first).
pub const MAX_CACHED_PATTERNS: usize = 64;

/// Clarabel, with one solver object kept per sparsity pattern.
pub struct ClarabelSolver {
    /// Gap and feasibility tolerance.
    tolerance: f64,
    /// Cached solvers, most recently used last.
    cached: Vec<Cached>,
    rebuilds: u64,
    reuses: u64,
    /// `1 / max(1, |b_i|)` of the rows of the last QP.
    row_scale: Vec<f64>,
    /// The multipliers of the last solution, in the units of the QP's rows.
    multipliers: Vec<f64>,
    /// True when the last solve succeeded.
    solved: bool,
}

struct Cached {
    solver: DefaultSolver<f64>,
    p_pattern: Pattern,
    a_pattern: Pattern,
}

#[derive(PartialEq)]
struct Pattern {
    rows: usize,
    cols: usize,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
}

impl Default for ClarabelSolver {
    fn default() -> Self {
        Self::new()
    }
}

impl ClarabelSolver {
    /// A solver with no cached problem yet.
    pub fn new() -> Self {
        Self::with_tolerance(DEFAULT_TOLERANCE)
    }

    /// A solver stopping at absolute and relative gap and feasibility `tolerance` (Clarabel's
    /// default is 1e-8; the equivalence tests use a tighter one as the reference).
    pub fn with_tolerance(tolerance: f64) -> Self {
        Self {
            tolerance,
            cached: Vec::new(),
            rebuilds: 0,
            reuses: 0,
            row_scale: Vec::new(),
            multipliers: Vec::new(),
            solved: false,
        }
    }

    /// How many solves built a new Clarabel object and how many reused one.
    pub fn reuse_counts(&self) -> (u64, u64) {
        (self.rebuilds, self.reuses)
    }

    fn settings(&self) -> DefaultSettings<f64> {
        DefaultSettings {
            verbose: false,
            presolve_enable: false,
            tol_gap_abs: self.tolerance,
            tol_gap_rel: self.tolerance,
            tol_feas: self.tolerance,
            ..DefaultSettings::default()
        }
    }
}

/// The structural non-zeros of a dense matrix as CSC, optionally keeping only the upper
/// triangle.
fn to_csc(m: &DMatrix<f64>, upper_only: bool) -> (CscMatrix<f64>, Pattern) {
    let (rows, cols) = m.shape();
    let mut colptr = Vec::with_capacity(cols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for c in 0..cols {
        let last_row = if upper_only { c + 1 } else { rows };
        for r in 0..last_row {
            let v = m[(r, c)];
            if v != 0.0 {
                rowval.push(r);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    let pattern = Pattern {
        rows,
        cols,
        colptr: colptr.clone(),
        rowval: rowval.clone(),
    };
    (CscMatrix::new(rows, cols, colptr, rowval, nzval), pattern)
}

/// How one Clarabel solve ended.
enum Ended {
    /// Solved (or almost): the point and the multipliers of the normalized rows.
    Solved {
        x: Vec<f64>,
        z: Vec<f64>,
        iterations: u32,
    },
    /// Any other status.
    Failed(SolverStatus, u32),
}

/// The end of a solve of `solver`.
fn ended(solver: &DefaultSolver<f64>) -> Ended {
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ended::Solved {
            x: sol.x.clone(),
            z: sol.z.clone(),
            iterations: sol.iterations,
        },
        other => Ended::Failed(other, sol.iterations),
    }
}

impl ClarabelSolver {
    /// Solves with the cached object of this pattern (updated in place) or a new one.
    fn solve_cached(
        &mut self,
        (p, p_pattern): (CscMatrix<f64>, Pattern),
        (a, a_pattern): (CscMatrix<f64>, Pattern),
        q: &Vec<f64>,
        b: &Vec<f64>,
    ) -> Result<Ended, QpError> {
        let hit = self
            .cached
            .iter()
            .position(|c| c.p_pattern == p_pattern && c.a_pattern == a_pattern);
        // A cached object whose data update is refused is dropped and rebuilt.
        let reused = hit.is_some_and(|i| {
            let mut cached = self.cached.remove(i);
            let updated = cached
                .solver
                .update_P(&p.nzval)
                .and_then(|_| cached.solver.update_A(&a.nzval))
                .and_then(|_| cached.solver.update_q(q))
                .and_then(|_| cached.solver.update_b(b))
                .is_ok();
            if updated {
                self.cached.push(cached);
            }
            updated
        });
        if reused {
            self.reuses += 1;
        } else {
            let solver = build(&p, q, &a, b, self.settings())?;
            if self.cached.len() >= MAX_CACHED_PATTERNS {
                self.cached.remove(0);
            }
            self.cached.push(Cached {
                solver,
                p_pattern,
                a_pattern,
            });
            self.rebuilds += 1;
        }
        let cached = self
            .cached
            .last_mut()
            .ok_or_else(|| QpError::SolverFailure {
                reason: "no solver".into(),
            })?;
        cached.solver.solve();
        Ok(ended(&cached.solver))
    }
}

/// A Clarabel object for `min 1/2 x' P x + q' x` subject to `A x <= b`.
fn build(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    settings: DefaultSettings<f64>,
) -> Result<DefaultSolver<f64>, QpError> {
    let cones: [SupportedConeT<f64>; 1] = [NonnegativeConeT(b.len())];
    DefaultSolver::new(p, q, a, b, &cones, settings).map_err(|e| QpError::SolverFailure {
        reason: format!("setup: {e}"),
    })
}

impl QpSolver for ClarabelSolver {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        self.solved = false;
        for (part, values) in [
            ("gradient", qp.gradient.as_slice()),
            ("upper", qp.upper.as_slice()),
            ("constraints", qp.constraint_rows.as_slice()),
            ("hessian", qp.hessian.as_slice()),
        ] {
            if values.iter().any(|v| !v.is_finite()) {
                return Err(QpError::NonFinite { part });
            }
        }
        // A row whose bound exceeds 1 in size is divided by it (bounds at most 1): a far "no
        // bound" (1e8, as jrl-walkgen writes them) then no longer dominates the data. With it,
        // equilibration stalled (`InsufficientProgress` after one iteration), and the
        // feasibility tolerance, relative to the largest bound, let x drift. Dividing every row
        // by its norm as well was measured worse on the LMPC's own QPs at tight tolerances (the
        // thesis run at 1e-13: 7 `AlmostSolved` and 9.6e-5 m off the active-set run, against 1
        // and 3.1e-7 m).
        self.row_scale.clear();
        self.row_scale
            .extend(qp.upper.iter().map(|b| 1.0 / b.abs().max(1.0)));
        let mut rows = qp.constraint_rows.clone();
        for (mut row, &s) in rows.column_iter_mut().zip(&self.row_scale) {
            row.scale_mut(s);
        }
        let b: Vec<f64> = qp
            .upper
            .iter()
            .zip(&self.row_scale)
            .map(|(v, s)| v * s)
            .collect();
        let q: Vec<f64> = qp.gradient.iter().copied().collect();
        let (p, p_pattern) = to_csc(&qp.hessian, true);
        let (a, a_pattern) = to_csc(&rows.transpose(), false);
        let end = self.solve_cached((p, p_pattern), (a, a_pattern), &q, &b)?;
        match end {
            Ended::Solved {
                x: point,
                z,
                iterations,
            } => {
                *x = DVector::from_vec(point);
                self.multipliers.clear();
                self.multipliers
                    .extend(z.iter().zip(&self.row_scale).map(|(z, s)| z * s));
                self.solved = true;
                Ok(SolveReport {
                    objective: qp.objective(x),
                    iterations,
                    warm_started: false,
                    fell_back: false,
                })
            }
            Ended::Failed(
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible,
                _,
            ) => Err(QpError::Infeasible {
                rows: qp.num_constraints(),
                vars: qp.num_variables(),
            }),
            Ended::Failed(SolverStatus::MaxIterations, iterations) => {
                Err(QpError::IterationLimit { iterations })
            }
            Ended::Failed(other, _) => Err(QpError::SolverFailure {
                reason: format!("{other:?}"),
            }),
        }
    }

    fn name(&self) -> &'static str {
        "clarabel"
    }

    /// Clarabel's `z` (`A x + s = b`, `s >= 0`, `z >= 0`, `P x + q + A' z = 0`: the same sign
    /// convention), scaled back from the normalized rows; an interior point has no active set.
    fn dual_solution(&self, multipliers: &mut [f64], active: &mut Vec<usize>) -> bool {
        if !self.solved || self.multipliers.len() != multipliers.len() {
            return false;
        }
        multipliers.copy_from_slice(&self.multipliers);
        active.clear();
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small_qp(shift: f64) -> QpProblem {
        // minimize (x0 - 1)^2 + (x1 - 2)^2  s.t. x0 + x1 <= 1 + shift
        QpProblem::new(
            DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 2.0]),
            DVector::from_row_slice(&[-2.0, -4.0]),
            &DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
            DVector::from_row_slice(&[1.0 + shift]),
            Vec::new(),
        )
    }

    #[test]
    fn solves_and_reuses_the_solver_for_the_same_pattern() {
        let mut s = ClarabelSolver::new();
        let mut a = DVector::zeros(2);
        s.solve(&small_qp(0.0), &mut a).unwrap();
        // Projection of (1, 2) onto x0 + x1 <= 1 is (0, 1).
        assert!((a[0] - 0.0).abs() < 1e-6 && (a[1] - 1.0).abs() < 1e-6);
        let mut b = DVector::zeros(2);
        s.solve(&small_qp(1.0), &mut b).unwrap();
        assert!((b[0] - 0.5).abs() < 1e-6 && (b[1] - 1.5).abs() < 1e-6);
        assert_eq!(s.reuse_counts(), (1, 1));
    }

    #[test]
    fn reports_infeasibility() {
        let qp = QpProblem::new(
            DMatrix::identity(1, 1),
            DVector::zeros(1),
            &DMatrix::from_row_slice(2, 1, &[1.0, -1.0]),
            DVector::from_row_slice(&[-1.0, -1.0]),
            Vec::new(),
        );
        let err = ClarabelSolver::new()
            .solve(&qp, &mut DVector::zeros(1))
            .unwrap_err();
        assert!(matches!(err, QpError::Infeasible { .. }));
    }
}
