//! The solver choice of a configuration file or a command line (`solver = "active-set"`).

use serde::Deserialize;

use super::clarabel::FALLBACK_TOLERANCE;
use super::{ActiveSetSettings, ActiveSetSolver, ClarabelSolver, FallbackSolver, QpSolver};

/// Which QP solver the LMPC uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// The warm-started dual active-set solver, falling back to Clarabel for a QP it cannot
    /// solve (iteration cap, infeasibility, a Hessian it cannot factor).
    #[default]
    ActiveSet,
    /// Clarabel alone.
    Clarabel,
}

impl SolverKind {
    /// Builds the solver for QPs of at most `max_variables` variables and `max_constraints`
    /// rows (the active-set solver allocates its storage for them now).
    pub fn build(self, max_variables: usize, max_constraints: usize) -> Box<dyn QpSolver> {
        match self {
            Self::ActiveSet => Box::new(FallbackSolver::new(
                ActiveSetSolver::new(ActiveSetSettings {
                    max_variables,
                    max_constraints,
                    ..ActiveSetSettings::default()
                }),
                ClarabelSolver::with_tolerance(FALLBACK_TOLERANCE),
            )),
            Self::Clarabel => Box::new(ClarabelSolver::new()),
        }
    }
}
