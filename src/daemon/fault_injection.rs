//! Test-only solver faults: `walkgen daemon --fail-qp-solves FROM:COUNT[:KIND]` wraps the
//! daemon's solver so that solves number FROM to FROM + COUNT - 1 (counted from 0 since
//! start) fail with KIND (`infeasible`, the default, `iteration-limit` or `numerical`)
//! without calling the solver. It exists for the fault-injection suite (`tests/processes/faults.rs`),
//! which must make a real daemon process meet a failing QP; the daemon logs a warning at
//! start when it is on. A real solver reaches the same code path with the same errors.

use nalgebra::DVector;

use crate::qp::{QpError, QpProblem, QpSolver, SolveReport};

/// Which error an injected fault returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// [`QpError::Infeasible`].
    Infeasible,
    /// [`QpError::IterationLimit`].
    IterationLimit,
    /// [`QpError::Numerical`].
    Numerical,
}

/// A window of failing solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QpFaults {
    /// Index of the first failing solve (0: the first solve after start).
    pub from_solve: u64,
    /// Number of consecutive failing solves.
    pub count: u64,
    /// The error they return.
    pub kind: FaultKind,
}

impl std::fmt::Display for QpFaults {
    /// `FROM:COUNT:KIND`, which [`std::str::FromStr`] parses back.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = match self.kind {
            FaultKind::Infeasible => "infeasible",
            FaultKind::IterationLimit => "iteration-limit",
            FaultKind::Numerical => "numerical",
        };
        write!(f, "{}:{}:{kind}", self.from_solve, self.count)
    }
}

impl std::str::FromStr for QpFaults {
    type Err = String;

    /// Parses `FROM:COUNT` or `FROM:COUNT:KIND`.
    fn from_str(s: &str) -> Result<Self, String> {
        let mut parts = s.split(':');
        let number = |p: Option<&str>, what: &str| {
            p.ok_or_else(|| format!("`{s}`: missing {what} (expected FROM:COUNT[:KIND])"))?
                .parse::<u64>()
                .map_err(|e| format!("`{s}`: {what} is not a whole number: {e}"))
        };
        let from_solve = number(parts.next(), "FROM")?;
        let count = number(parts.next(), "COUNT")?;
        let kind = match parts.next() {
            None | Some("infeasible") => FaultKind::Infeasible,
            Some("iteration-limit") => FaultKind::IterationLimit,
            Some("numerical") => FaultKind::Numerical,
            Some(other) => {
                return Err(format!(
                    "`{s}`: unknown KIND `{other}` (infeasible, iteration-limit or numerical)"
                ));
            }
        };
        if parts.next().is_some() {
            return Err(format!(
                "`{s}`: too many fields (expected FROM:COUNT[:KIND])"
            ));
        }
        Ok(Self {
            from_solve,
            count,
            kind,
        })
    }
}

/// A solver that fails inside the window of [`QpFaults`] and delegates otherwise.
pub struct FaultySolver {
    inner: Box<dyn QpSolver>,
    faults: QpFaults,
    solves: u64,
    /// The last solve was an injected failure (it has no dual solution).
    last_injected: bool,
}

impl FaultySolver {
    /// Wraps `inner`.
    pub fn new(inner: Box<dyn QpSolver>, faults: QpFaults) -> Self {
        Self {
            inner,
            faults,
            solves: 0,
            last_injected: false,
        }
    }
}

impl QpSolver for FaultySolver {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        self.inject(qp)?;
        self.inner.solve(qp, x)
    }

    fn solve_or_infeasible(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
    ) -> Result<SolveReport, QpError> {
        self.inject(qp)?;
        self.inner.solve_or_infeasible(qp, x)
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn dual_solution(&self, multipliers: &mut [f64], active: &mut Vec<usize>) -> bool {
        !self.last_injected && self.inner.dual_solution(multipliers, active)
    }
}

impl FaultySolver {
    /// Counts the solve; the injected fault when this solve is one to fail.
    fn inject(&mut self, qp: &QpProblem) -> Result<(), QpError> {
        let index = self.solves;
        self.solves += 1;
        let f = &self.faults;
        self.last_injected = (f.from_solve..f.from_solve.saturating_add(f.count)).contains(&index);
        if self.last_injected {
            return Err(match f.kind {
                FaultKind::Infeasible => QpError::Infeasible {
                    rows: qp.num_constraints(),
                    vars: qp.num_variables(),
                },
                FaultKind::IterationLimit => QpError::IterationLimit { iterations: 0 },
                FaultKind::Numerical => QpError::Numerical {
                    what: "injected fault",
                },
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_window_and_names_what_is_wrong() {
        assert_eq!(
            "400:60".parse::<QpFaults>(),
            Ok(QpFaults {
                from_solve: 400,
                count: 60,
                kind: FaultKind::Infeasible
            })
        );
        assert_eq!(
            "1:2:iteration-limit".parse::<QpFaults>().map(|f| f.kind),
            Ok(FaultKind::IterationLimit)
        );
        assert!("400".parse::<QpFaults>().unwrap_err().contains("COUNT"));
        assert!("x:1".parse::<QpFaults>().unwrap_err().contains("FROM"));
        assert!("1:1:boom".parse::<QpFaults>().unwrap_err().contains("boom"));
    }
}
