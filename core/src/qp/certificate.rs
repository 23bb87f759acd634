//! A KKT certificate: how far a point and multipliers are from satisfying the optimality
//! conditions of a [`QpProblem`], so that any solution (ours, Clarabel's, another solver's) can
//! be checked without trusting the solver that produced it.
//!
//! For `min 1/2 x' H x + q' x` subject to `A x <= b` (rows `a_i`, no equality rows: the LMPC
//! has none), a point `x` with multipliers `lambda` is optimal exactly when
//! - stationarity: `H x + q + A' lambda = 0`;
//! - primal feasibility: `A x - b <= 0`;
//! - complementarity: `lambda_i (a_i x - b_i) = 0` for every row;
//! - dual feasibility: `lambda >= 0`.
//!
//! Each residual is divided by the size of the terms it is computed from, so that it reads as a
//! relative error (about 1e-16 means rounding) and does not change when the objective is
//! scaled, when a row `(a_i, b_i)` is scaled by a positive factor (its multiplier then scales
//! by the inverse), or when the units of `b` change. With `|.|` the infinity norm, `|a_i|_1`
//! the 1-norm of row i and `s_i = a_i x - b_i`:
//! - `g = |H| |x| + |q| + max_j sum_i |a_ij| |lambda_i|` (the gradient scale; `|H|` is the
//!   induced infinity norm, the largest absolute row sum);
//! - stationarity `= |H x + q + A' lambda| / g`;
//! - primal feasibility `= max_i max(s_i, 0) / (|a_i|_1 |x| + |b_i|)`;
//! - complementarity `= max_i |lambda_i s_i| / e`, with the objective scale
//!   `e = |H| |x|^2 + |q| |x| + sum_i |lambda_i| (|a_i|_1 |x| + |b_i|)`;
//! - negative multiplier `= max_i max(-lambda_i, 0) |a_i|_1 / g`.
//!
//! A zero scale (all terms zero) gives a zero residual. The computation allocates nothing.

use super::QpProblem;

/// The four scale-free KKT residuals of a point and multipliers (see the module docs for the
/// scaling). All are non-negative; zero is exact optimality.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KktCertificate {
    /// `|H x + q + A' lambda|` relative to the gradient scale.
    pub stationarity: f64,
    /// The largest violation `max(a_i x - b_i, 0)`, relative to the size of `a_i x` and `b_i`.
    pub primal_infeasibility: f64,
    /// The largest `|lambda_i (a_i x - b_i)|`, relative to the objective scale.
    pub complementarity: f64,
    /// The most negative multiplier `max(-lambda_i, 0)`, times `|a_i|_1`, relative to the
    /// gradient scale.
    pub negative_multiplier: f64,
}

impl KktCertificate {
    /// The largest of the four residuals.
    pub fn worst(&self) -> f64 {
        self.stationarity
            .max(self.primal_infeasibility)
            .max(self.complementarity)
            .max(self.negative_multiplier)
    }

    /// The componentwise maximum of two certificates (the worst over a sequence of solves).
    pub fn max(self, other: Self) -> Self {
        Self {
            stationarity: self.stationarity.max(other.stationarity),
            primal_infeasibility: self.primal_infeasibility.max(other.primal_infeasibility),
            complementarity: self.complementarity.max(other.complementarity),
            negative_multiplier: self.negative_multiplier.max(other.negative_multiplier),
        }
    }
}

/// `numerator / scale`, zero when both are zero.
fn relative(numerator: f64, scale: f64) -> f64 {
    if numerator == 0.0 {
        0.0
    } else {
        numerator / scale
    }
}

/// The KKT certificate of `x` with `multipliers` (one per row of `qp`, zero for inactive rows)
/// on `qp`. The whole of `H` is read (both triangles).
///
/// # Panics
/// When `x` does not have `n` entries or `multipliers` does not have `m`.
pub fn kkt_certificate(qp: &QpProblem, x: &[f64], multipliers: &[f64]) -> KktCertificate {
    let (n, m) = (qp.num_variables(), qp.num_constraints());
    assert_eq!(
        x.len(),
        n,
        "x has {} entries, the QP {n} variables",
        x.len()
    );
    assert_eq!(
        multipliers.len(),
        m,
        "{} multipliers for {m} rows",
        multipliers.len()
    );
    let h = qp.hessian.as_slice();
    let rows = qp.constraint_rows.as_slice();
    let b = qp.upper.as_slice();
    let norm = |v: &[f64]| v.iter().fold(0.0_f64, |s, e| s.max(e.abs()));
    let x_norm = norm(x);
    let q_norm = norm(qp.gradient.as_slice());
    // H is symmetric: its row sums are its column sums, contiguous in column-major storage.
    let h_norm = (0..n).fold(0.0_f64, |s, c| {
        s.max(h[c * n..(c + 1) * n].iter().map(|v| v.abs()).sum())
    });

    // Component j of H x + q + A' lambda, and of sum_i |a_ij| |lambda_i|.
    let mut residual: f64 = 0.0;
    let mut multiplier_norm: f64 = 0.0;
    for j in 0..n {
        // Row j of H is column j (symmetry).
        let mut r = qp.gradient[j];
        for (hv, xv) in h[j * n..(j + 1) * n].iter().zip(x) {
            r += hv * xv;
        }
        let mut size = 0.0;
        for (i, &l) in multipliers.iter().enumerate() {
            let a = rows[i * n + j];
            r += a * l;
            size += (a * l).abs();
        }
        residual = residual.max(r.abs());
        multiplier_norm = multiplier_norm.max(size);
    }
    let gradient_scale = h_norm * x_norm + q_norm + multiplier_norm;

    let mut primal: f64 = 0.0;
    let mut complementarity: f64 = 0.0;
    let mut negative: f64 = 0.0;
    let mut objective_scale = h_norm * x_norm * x_norm + q_norm * x_norm;
    for (i, &l) in multipliers.iter().enumerate() {
        let a = &rows[i * n..(i + 1) * n];
        let a_norm: f64 = a.iter().map(|v| v.abs()).sum();
        let s = a.iter().zip(x).map(|(av, xv)| av * xv).sum::<f64>() - b[i];
        let row_scale = a_norm * x_norm + b[i].abs();
        primal = primal.max(relative(s.max(0.0), row_scale));
        complementarity = complementarity.max((l * s).abs());
        negative = negative.max((-l).max(0.0) * a_norm);
        objective_scale += l.abs() * row_scale;
    }
    KktCertificate {
        stationarity: relative(residual, gradient_scale),
        primal_infeasibility: primal,
        complementarity: relative(complementarity, objective_scale),
        negative_multiplier: relative(negative, gradient_scale),
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};

    use super::*;

    /// minimize (x0 - 1)^2 + (x1 - 2)^2 s.t. x0 + x1 <= 1, -x0 <= 10: optimum (0, 1) with
    /// multipliers (2, 0).
    fn qp(row_scale: f64, objective_scale: f64) -> QpProblem {
        QpProblem::new(
            DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 2.0]) * objective_scale,
            DVector::from_row_slice(&[-2.0, -4.0]) * objective_scale,
            &(DMatrix::from_row_slice(2, 2, &[1.0, 1.0, -1.0, 0.0]) * row_scale),
            DVector::from_row_slice(&[1.0, 10.0]) * row_scale,
            Vec::new(),
        )
    }

    #[test]
    fn the_optimum_has_a_zero_certificate() {
        let c = kkt_certificate(&qp(1.0, 1.0), &[0.0, 1.0], &[2.0, 0.0]);
        assert_eq!(c, KktCertificate::default());
        assert_eq!(c.worst(), 0.0);
    }

    #[test]
    fn each_condition_is_measured() {
        let p = qp(1.0, 1.0);
        // Off the optimum along the active row: stationarity only.
        let c = kkt_certificate(&p, &[0.5, 0.5], &[2.0, 0.0]);
        assert!(c.stationarity > 0.1, "{c:?}");
        assert_eq!(c.primal_infeasibility, 0.0);
        // Outside the first row by 0.5: primal feasibility and complementarity.
        let c = kkt_certificate(&p, &[0.5, 1.0], &[2.0, 0.0]);
        assert!((c.primal_infeasibility - 0.5 / 3.0).abs() < 1e-15, "{c:?}");
        assert!(c.complementarity > 0.0);
        // A multiplier on a slack row: complementarity; a negative one: its sign.
        let c = kkt_certificate(&p, &[0.0, 1.0], &[2.0, 1.0]);
        assert!(c.complementarity > 0.1 && c.stationarity > 0.0, "{c:?}");
        let c = kkt_certificate(&p, &[0.0, 1.0], &[2.0, -1.0]);
        assert!(c.negative_multiplier > 0.1, "{c:?}");
        assert_eq!(c.worst(), c.complementarity);
    }

    #[test]
    fn scaling_rows_or_the_objective_changes_nothing() {
        let base = kkt_certificate(&qp(1.0, 1.0), &[0.1, 0.95], &[1.5, 0.25]);
        for (rows, objective) in [(1000.0, 1.0), (1e-3, 1.0), (1.0, 1e6), (64.0, 1e-4)] {
            // Multipliers scale with the objective and against the rows.
            let l = [1.5 * objective / rows, 0.25 * objective / rows];
            let c = kkt_certificate(&qp(rows, objective), &[0.1, 0.95], &l);
            for (a, b) in [
                (c.stationarity, base.stationarity),
                (c.primal_infeasibility, base.primal_infeasibility),
                (c.complementarity, base.complementarity),
                (c.negative_multiplier, base.negative_multiplier),
            ] {
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1e-300),
                    "{c:?} vs {base:?}"
                );
            }
        }
    }
}
