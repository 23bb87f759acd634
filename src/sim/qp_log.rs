//! The QPs a run produces, in order: [`record_qps`] runs a scenario with a solver and keeps a
//! copy of every QP handed to it. The solver benchmarks and the solver equivalence tests replay
//! these sequences, and a researcher can export them (see `benches/qp_replan.rs`).

use nalgebra::DVector;

use super::runner::run;
use super::scenario::Scenario;
use crate::qp::{QpError, QpProblem, QpSolver, SolveReport};
use crate::robot::Robot;

/// A solver that keeps every QP it is given and passes it on.
struct Recording<'a> {
    inner: &'a mut dyn QpSolver,
    problems: Vec<QpProblem>,
}

impl QpSolver for Recording<'_> {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        self.problems.push(qp.clone());
        self.inner.solve(qp, x)
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }
}

/// Runs `scenario` on `robot` with `solver` (which closes the loop) and returns every QP of
/// the run, in order.
pub fn record_qps(scenario: &Scenario, robot: &Robot, solver: &mut dyn QpSolver) -> Vec<QpProblem> {
    let mut recording = Recording {
        inner: solver,
        problems: Vec::new(),
    };
    run(scenario, robot, &mut recording, &mut |_, _| {});
    recording.problems
}
