//! The QPs a run produces, in order: [`record_qps`] runs a scenario with a solver and keeps a
//! copy of every QP handed to it, and [`record_solved_qps`] keeps what the solver made of each
//! as well (point, report, multipliers and active set). The solver benchmarks and the solver
//! equivalence tests replay these sequences; [`ObservedSolver`] hands each one to a callback
//! as it is solved, which is how `walkgen sim --export-qps` writes them (see
//! [`super::qp_export`]).

use nalgebra::DVector;

use super::runner::run;
use super::scenario::Scenario;
use crate::qp::{KktCertificate, QpError, QpProblem, QpSolver, SolveReport, kkt_certificate};
use crate::robot::Robot;

/// One QP of a run and what the solver made of it.
#[derive(Debug, Clone)]
pub struct SolvedQp {
    /// The problem.
    pub problem: QpProblem,
    /// The solver's name ([`QpSolver::name`]).
    pub solver: &'static str,
    /// The solution, or why there is none.
    pub outcome: Result<QpSolution, QpError>,
}

/// A solver's answer to one QP.
#[derive(Debug, Clone)]
pub struct QpSolution {
    /// The point.
    pub x: DVector<f64>,
    /// The solver's report.
    pub report: SolveReport,
    /// The dual solution, when the solver gives one ([`QpSolver::dual_solution`]).
    pub dual: Option<DualSolution>,
}

/// Multipliers and active set of a solution.
#[derive(Debug, Clone, PartialEq)]
pub struct DualSolution {
    /// One multiplier per row, zero off the active set.
    pub multipliers: Vec<f64>,
    /// The active rows, in the solver's order (empty for an interior-point solver).
    pub active: Vec<usize>,
}

impl SolvedQp {
    /// The KKT certificate of the solution, when there is one with multipliers.
    pub fn certificate(&self) -> Option<KktCertificate> {
        let solution = self.outcome.as_ref().ok()?;
        let dual = solution.dual.as_ref()?;
        Some(kkt_certificate(
            &self.problem,
            solution.x.as_slice(),
            &dual.multipliers,
        ))
    }
}

/// A solver that hands every QP, with the outcome of `inner` on it, to a callback.
pub struct ObservedSolver<'a> {
    inner: &'a mut dyn QpSolver,
    observer: &'a mut dyn FnMut(SolvedQp),
}

impl<'a> ObservedSolver<'a> {
    /// `inner`, with `observer` called after each solve.
    pub fn new(inner: &'a mut dyn QpSolver, observer: &'a mut dyn FnMut(SolvedQp)) -> Self {
        Self { inner, observer }
    }
}

impl QpSolver for ObservedSolver<'_> {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        let outcome = self.inner.solve(qp, x);
        self.observe(qp, x, outcome)
    }

    fn solve_or_infeasible(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
    ) -> Result<SolveReport, QpError> {
        let outcome = self.inner.solve_or_infeasible(qp, x);
        self.observe(qp, x, outcome)
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn dual_solution(&self, multipliers: &mut [f64], active: &mut Vec<usize>) -> bool {
        self.inner.dual_solution(multipliers, active)
    }
}

impl ObservedSolver<'_> {
    /// Hands the solve of `qp` and its `outcome` to the observer; returns the outcome.
    fn observe(
        &mut self,
        qp: &QpProblem,
        x: &DVector<f64>,
        outcome: Result<SolveReport, QpError>,
    ) -> Result<SolveReport, QpError> {
        let solved = outcome.clone().map(|report| {
            let mut multipliers = vec![0.0; qp.num_constraints()];
            let mut active = Vec::new();
            let dual = self
                .inner
                .dual_solution(&mut multipliers, &mut active)
                .then_some(DualSolution {
                    multipliers,
                    active,
                });
            QpSolution {
                x: x.clone(),
                report,
                dual,
            }
        });
        (self.observer)(SolvedQp {
            problem: qp.clone(),
            solver: self.inner.name(),
            outcome: solved,
        });
        outcome
    }
}

/// Runs `scenario` on `robot` with `solver` (which closes the loop) and returns every QP of
/// the run with its outcome, in order.
pub fn record_solved_qps(
    scenario: &Scenario,
    robot: &Robot,
    solver: &mut dyn QpSolver,
) -> Vec<SolvedQp> {
    let mut solved = Vec::new();
    let mut keep = |qp: SolvedQp| solved.push(qp);
    let mut observed = ObservedSolver::new(solver, &mut keep);
    run(scenario, robot, &mut observed, &mut |_, _| {});
    solved
}

/// Runs `scenario` on `robot` with `solver` (which closes the loop) and returns every QP of
/// the run, in order.
pub fn record_qps(scenario: &Scenario, robot: &Robot, solver: &mut dyn QpSolver) -> Vec<QpProblem> {
    record_solved_qps(scenario, robot, solver)
        .into_iter()
        .map(|s| s.problem)
        .collect()
}
