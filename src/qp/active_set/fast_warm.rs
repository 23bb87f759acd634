//! The fast path of a warm start: when the previous active set is still the optimal one (the
//! common case when replanning every tick), the solution is the minimum with those rows as
//! equalities, and it can be checked without building the factorization of the working set.
//!
//! With `U = L^-T` (so `x = U w` turns the cost into `1/2 |w|^2 + c' w`, `c = U' q`) and the
//! active rows `M = A_W U`, the equality-constrained minimum is
//! `lambda = -(M M')^-1 (b_W + M c)`, `w = -c - M' lambda`. It is accepted only when every
//! multiplier is non-negative, the active rows hold to a tight residual and no other row is
//! violated: then it satisfies the optimality conditions, and it is the solution. Anything else
//! (a multiplier below zero, a violated row, nearly dependent rows) returns `None` and the full
//! dual method runs.

use super::factor::Factor;
use super::working_set::{WorkingSet, axpy, dot};
use crate::qp::QpProblem;

/// Storage of the fast path.
#[derive(Debug, Clone)]
pub(super) struct FastWarm {
    /// Rows of `M`, each of length n, contiguous.
    rows: Vec<f64>,
    /// Cholesky factor of `M M'` (lower, column-major, stride = capacity).
    gram: Vec<f64>,
    lambda: Vec<f64>,
    c: Vec<f64>,
    w: Vec<f64>,
    normal: Vec<f64>,
}

impl FastWarm {
    pub fn with_capacity(n: usize) -> Self {
        Self {
            rows: Vec::with_capacity(n * n),
            gram: Vec::with_capacity(n * n),
            lambda: Vec::with_capacity(n),
            c: Vec::with_capacity(n),
            w: Vec::with_capacity(n),
            normal: Vec::with_capacity(n),
        }
    }

    /// Tries the rows `candidates` (distinct, at most n; `rows_a` is `A` row-major) as the optimal active set. On success
    /// writes the point into `x`, the slacks into `slack` and the set into `set`.
    #[allow(clippy::too_many_arguments)]
    pub fn try_solve(
        &mut self,
        factor: &Factor,
        qp: &QpProblem,
        rows_a: &[f64],
        candidates: &[usize],
        tolerance: f64,
        x: &mut [f64],
        slack: &mut [f64],
        set: &mut WorkingSet,
    ) -> bool {
        let (n, m) = (qp.num_variables(), qp.num_constraints());
        let q = candidates.len();
        if q == 0 || q > n {
            return false;
        }
        let u = &factor.inv_chol_t;
        let a = qp.constraints.as_slice();
        let b = qp.upper.as_slice();
        self.rows.resize(q * n, 0.0);
        self.gram.resize(q * q, 0.0);
        self.lambda.resize(q, 0.0);
        self.c.resize(n, 0.0);
        self.w.resize(n, 0.0);
        self.normal.resize(n, 0.0);
        // M rows: (U' a_i)_c = sum_{r <= c} U[r, c] a_i[r] (U is upper triangular).
        for (k, &row) in candidates.iter().enumerate() {
            self.normal.copy_from_slice(&rows_a[row * n..(row + 1) * n]);
            let out = &mut self.rows[k * n..(k + 1) * n];
            for (col, v) in out.iter_mut().enumerate() {
                *v = dot(&u[col * n..col * n + col + 1], &self.normal[..col + 1]);
            }
        }
        // Cholesky of the Gram matrix M M', row by row.
        for i in 0..q {
            for j in 0..=i {
                let mut s = dot(
                    &self.rows[i * n..(i + 1) * n],
                    &self.rows[j * n..(j + 1) * n],
                );
                for k in 0..j {
                    s -= self.gram[k * q + i] * self.gram[k * q + j];
                }
                if i == j {
                    // Nearly dependent rows: leave them to the full method.
                    let norm = dot(
                        &self.rows[i * n..(i + 1) * n],
                        &self.rows[i * n..(i + 1) * n],
                    );
                    if s <= 1e-10 * norm {
                        return false;
                    }
                    self.gram[i * q + i] = s.sqrt();
                } else {
                    self.gram[j * q + i] = s / self.gram[j * q + j];
                }
            }
        }
        // c = U' q.
        let g = qp.gradient.as_slice();
        for col in 0..n {
            self.c[col] = dot(&u[col * n..col * n + col + 1], &g[..col + 1]);
        }
        // lambda = -(M M')^-1 (b_W + M c).
        for (k, &row) in candidates.iter().enumerate() {
            self.lambda[k] = -(b[row] + dot(&self.rows[k * n..(k + 1) * n], &self.c));
        }
        for i in 0..q {
            let mut s = self.lambda[i];
            for k in 0..i {
                s -= self.gram[k * q + i] * self.lambda[k];
            }
            self.lambda[i] = s / self.gram[i * q + i];
        }
        for i in (0..q).rev() {
            let mut s = self.lambda[i];
            for k in (i + 1)..q {
                s -= self.gram[i * q + k] * self.lambda[k];
            }
            self.lambda[i] = s / self.gram[i * q + i];
        }
        if self.lambda.iter().any(|&l| l < 0.0) {
            return false;
        }
        // w = -c - M' lambda, x = U w.
        for (wi, ci) in self.w.iter_mut().zip(&self.c) {
            *wi = -ci;
        }
        for k in 0..q {
            axpy(-self.lambda[k], &self.rows[k * n..(k + 1) * n], &mut self.w);
        }
        x.iter_mut().for_each(|v| *v = 0.0);
        for col in 0..n {
            axpy(
                self.w[col],
                &u[col * n..col * n + col + 1],
                &mut x[..col + 1],
            );
        }
        // Every row: the active ones hold, the others are satisfied.
        slack.copy_from_slice(b);
        slack.iter_mut().for_each(|v| *v = -*v);
        for (col, &xc) in x.iter().enumerate() {
            axpy(xc, &a[col * m..(col + 1) * m], slack);
        }
        if slack.iter().any(|&s| s > tolerance) {
            return false;
        }
        if candidates.iter().any(|&row| slack[row] < -tolerance) {
            return false;
        }
        set.assign(n, candidates, &self.lambda);
        true
    }
}
