//! `walkgen sim --export-qps DIR`: every QP of a run, with our solution, as JSON lines in
//! `DIR/qps.jsonl` (one object per QP, in the order of the run; the keys are documented in
//! docs/formats.md, "QP export"), so that anyone can check our solver with theirs. Python loads
//! it with `json` alone (`numpy` for the matrices is optional); `scripts/check_qps.py` solves
//! each QP again with DAQP and compares. The bench's export (`WALKGEN_EXPORT_QPS`,
//! `benches/qp_replan.rs`) writes the problem keys of the same layout.

use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use super::output::OutputError;
use super::qp_log::SolvedQp;
use crate::qp::QpProblem;

/// The file written into the export folder.
pub const QPS_FILE: &str = "qps.jsonl";

/// The problem's keys of one line: `n`, `m`, `H_colmajor`, `f`, `A_rowmajor`, `b`,
/// `row_keys`.
pub fn problem_json(qp: &QpProblem) -> Value {
    // `constraint_rows` holds A' column-major, which is A row-major.
    json!({
        "n": qp.num_variables(),
        "m": qp.num_constraints(),
        "H_colmajor": qp.hessian.as_slice(),
        "f": qp.gradient.as_slice(),
        "A_rowmajor": qp.constraint_rows.as_slice(),
        "b": qp.upper.as_slice(),
        "row_keys": qp.row_keys,
    })
}

/// One line of `qps.jsonl`: the problem's keys, `index`, `solver`, and either the solution
/// (`x`, `objective`, `iterations`, `warm_started`, `fell_back`, and, when the solver gives
/// them, `active`, `multipliers` and `certificate`) or `error`.
pub fn solved_json(index: usize, solved: &SolvedQp) -> Value {
    let mut line = problem_json(&solved.problem);
    let Value::Object(fields) = &mut line else {
        unreachable!("problem_json builds an object");
    };
    fields.insert("index".into(), json!(index));
    fields.insert("solver".into(), json!(solved.solver));
    match &solved.outcome {
        Ok(solution) => {
            fields.insert("x".into(), json!(solution.x.as_slice()));
            fields.insert("objective".into(), json!(solution.report.objective));
            fields.insert("iterations".into(), json!(solution.report.iterations));
            fields.insert("warm_started".into(), json!(solution.report.warm_started));
            fields.insert("fell_back".into(), json!(solution.report.fell_back));
            if let Some(dual) = &solution.dual {
                fields.insert("active".into(), json!(dual.active));
                fields.insert("multipliers".into(), json!(dual.multipliers));
            }
            if let Some(c) = solved.certificate() {
                fields.insert(
                    "certificate".into(),
                    json!({
                        "stationarity": c.stationarity,
                        "primal_infeasibility": c.primal_infeasibility,
                        "complementarity": c.complementarity,
                        "negative_multiplier": c.negative_multiplier,
                    }),
                );
            }
        }
        Err(e) => {
            fields.insert("error".into(), json!(e.to_string()));
        }
    }
    line
}

/// `qps.jsonl` being written, one line per QP.
pub struct QpExport {
    path: PathBuf,
    out: BufWriter<File>,
    written: usize,
    /// The first write error (later lines are not attempted).
    failed: Option<std::io::Error>,
}

impl QpExport {
    /// Creates `dir` if needed and `dir/qps.jsonl` (truncated).
    pub fn create(dir: &Path) -> Result<Self, OutputError> {
        let path = dir.join(QPS_FILE);
        let file = std::fs::create_dir_all(dir)
            .and_then(|()| File::create(&path))
            .map_err(|source| OutputError {
                path: path.clone(),
                source,
            })?;
        Ok(Self {
            path,
            out: BufWriter::new(file),
            written: 0,
            failed: None,
        })
    }

    /// Appends one QP (an error is kept for [`Self::finish`]).
    pub fn write(&mut self, solved: &SolvedQp) {
        if self.failed.is_some() {
            return;
        }
        match writeln!(self.out, "{}", solved_json(self.written, solved)) {
            Ok(()) => self.written += 1,
            Err(e) => self.failed = Some(e),
        }
    }

    /// Flushes the file; returns its path and the number of QPs written, or the first error.
    pub fn finish(mut self) -> Result<(PathBuf, usize), OutputError> {
        let flushed = match self.failed.take() {
            Some(e) => Err(e),
            None => self.out.flush(),
        };
        match flushed {
            Ok(()) => Ok((self.path, self.written)),
            Err(source) => Err(OutputError {
                path: self.path,
                source,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};

    use super::*;
    use crate::qp::{ActiveSetSettings, ActiveSetSolver, QpSolver};
    use crate::sim::qp_log::ObservedSolver;

    #[test]
    fn a_line_holds_the_problem_the_solution_and_its_certificate() {
        // minimize (x0 - 1)^2 + (x1 - 2)^2 s.t. -10 <= x0 + x1 <= 1: x = (0, 1),
        // lambda = (2, 0).
        let qp = QpProblem::new(
            DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 2.0]),
            DVector::from_row_slice(&[-2.0, -4.0]),
            &DMatrix::from_row_slice(2, 2, &[1.0, 1.0, -1.0, -1.0]),
            DVector::from_row_slice(&[1.0, 10.0]),
            vec![7, u64::MAX],
        );
        let mut lines = Vec::new();
        let mut keep = |s: SolvedQp| lines.push(solved_json(lines.len(), &s));
        let mut solver = ActiveSetSolver::new(ActiveSetSettings::default());
        let mut observed = ObservedSolver::new(&mut solver, &mut keep);
        observed.solve(&qp, &mut DVector::zeros(2)).unwrap();
        // Contradictory rows: the error is written instead.
        let mut bad = qp.clone();
        bad.upper[0] = -20.0;
        observed.solve(&bad, &mut DVector::zeros(2)).unwrap_err();
        let text: Vec<String> = lines.iter().map(Value::to_string).collect();
        let ok: Value = serde_json::from_str(&text[0]).unwrap();
        assert_eq!(ok["index"], 0);
        assert_eq!(ok["solver"], "active-set");
        assert_eq!(ok["A_rowmajor"], json!([1.0, 1.0, -1.0, -1.0]));
        assert_eq!(ok["row_keys"], json!([7, u64::MAX]));
        assert_eq!(ok["active"], json!([0]));
        let x = ok["x"].as_array().unwrap();
        assert!(x[0].as_f64().unwrap().abs() < 1e-12);
        let lambda = ok["multipliers"][0].as_f64().unwrap();
        assert!((lambda - 2.0).abs() < 1e-12, "{lambda}");
        assert_eq!(ok["multipliers"][1], 0.0);
        assert!(ok["certificate"]["stationarity"].as_f64().unwrap() < 1e-15);
        let failed: Value = serde_json::from_str(&text[1]).unwrap();
        assert!(failed.get("x").is_none());
        assert!(failed["error"].as_str().unwrap().contains("infeasible"));
    }
}
