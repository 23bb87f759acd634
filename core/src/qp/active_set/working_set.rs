//! The working set of the dual method and its factorization, after Goldfarb and Idnani (1983):
//! with `N` the matrix whose columns are the normals of the active rows and `H = L L'`, the
//! solver keeps an orthogonal-times-triangular `J = L^-T Q` and an upper-triangular `R` with
//! `J' N = [R; 0]`. The first `q` columns of `J` span the active normals (in the metric of
//! `H^-1`), the remaining ones their complement. Adding a row appends a column to `R` after
//! Givens rotations of `J`; removing one restores `R` to triangular form with rotations.
//! Storage is allocated once, for the largest dimension seen.

use super::factor::Factor;
use super::kernels::{axpy, dot};

/// `J`, `R`, the active rows and their multipliers.
#[derive(Debug, Clone)]
pub(super) struct WorkingSet {
    /// Problem dimension.
    pub n: usize,
    /// Active rows.
    pub q: usize,
    /// `J`, n x n, column-major.
    pub j: Vec<f64>,
    /// `R`, upper triangular in its leading q x q block, column-major with stride n.
    pub r: Vec<f64>,
    /// Row index (in the constraint matrix) of each active row.
    pub rows: Vec<usize>,
    /// Multiplier of each active row.
    pub lambda: Vec<f64>,
}

/// A Givens rotation `[c s; -s c]` that maps `(a, b)` to `(hypot(a, b), 0)`.
fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let h = a.hypot(b);
    if h == 0.0 {
        (1.0, 0.0, 0.0)
    } else {
        (a / h, b / h, h)
    }
}

impl WorkingSet {
    pub fn with_capacity(n: usize) -> Self {
        Self {
            n: 0,
            q: 0,
            j: Vec::with_capacity(n * n),
            r: Vec::with_capacity(n * n),
            rows: Vec::with_capacity(n),
            lambda: Vec::with_capacity(n),
        }
    }

    /// Empties the set and sets `J` to `L^-T` of `factor`.
    pub fn reset(&mut self, factor: &Factor, n: usize) {
        self.n = n;
        self.q = 0;
        if self.j.len() != n * n {
            self.j.resize(n * n, 0.0);
        }
        factor.dense_inverse_t(&mut self.j);
        if self.r.len() != n * n {
            self.r.resize(n * n, 0.0);
        }
        if self.rows.len() != n {
            self.rows.resize(n, 0);
            self.lambda.resize(n, 0.0);
        }
    }

    /// Records `rows` with multipliers `lambda` as the active set without factoring it (the
    /// fast warm path found them optimal; `J` and `R` are not valid afterwards).
    pub fn assign(&mut self, n: usize, rows: &[usize], lambda: &[f64]) {
        self.n = n;
        if self.rows.len() < n {
            self.rows.resize(n, 0);
            self.lambda.resize(n, 0.0);
        }
        self.q = rows.len();
        self.rows[..rows.len()].copy_from_slice(rows);
        self.lambda[..rows.len()].copy_from_slice(lambda);
    }

    /// `d = J' a`.
    pub fn transform(&self, a: &[f64], d: &mut [f64]) {
        let n = self.n;
        for (c, dc) in d.iter_mut().enumerate().take(n) {
            *dc = dot(&self.j[c * n..(c + 1) * n], a);
        }
    }

    /// Squared norm of the part of `d` outside the active span.
    pub fn free_norm_sq(&self, d: &[f64]) -> f64 {
        d[self.q..self.n].iter().map(|v| v * v).sum()
    }

    /// `z = J2 d2`: the primal direction that moves along the normal `a` (with `d = J' a`)
    /// while keeping every active row active.
    pub fn primal_direction(&self, d: &[f64], z: &mut [f64]) {
        let (n, q) = (self.n, self.q);
        z[..n].iter_mut().for_each(|v| *v = 0.0);
        for (c, &dc) in d[..n].iter().enumerate().skip(q) {
            axpy(dc, &self.j[c * n..(c + 1) * n], &mut z[..n]);
        }
    }

    /// Solves `R' w = rhs` (forward substitution) in place.
    pub fn solve_rt(&self, w: &mut [f64]) {
        let n = self.n;
        for i in 0..self.q {
            let v = w[i] - dot(&self.r[i * n..i * n + i], &w[..i]);
            w[i] = v / self.r[i * n + i];
        }
    }

    /// Solves `R w = rhs` (back substitution, by columns) in place.
    pub fn solve_r(&self, w: &mut [f64]) {
        let n = self.n;
        for i in (0..self.q).rev() {
            w[i] /= self.r[i * n + i];
            let wi = w[i];
            axpy(-wi, &self.r[i * n..i * n + i], &mut w[..i]);
        }
    }

    /// Moves `x` (by the smallest step in the metric of `H`) so that every active row holds
    /// exactly: `x -= J1 R^-T (A_W x - b_W)`. Steps accumulate rounding proportional to the
    /// size of the unconstrained minimum, which this removes. `rows_a` is `A` by rows; `r` is
    /// scratch of length at least q.
    pub fn project_onto_active(&self, rows_a: &[f64], b: &[f64], x: &mut [f64], r: &mut [f64]) {
        let (n, q) = (self.n, self.q);
        for (ri, &row) in r[..q].iter_mut().zip(&self.rows[..q]) {
            *ri = dot(&rows_a[row * n..(row + 1) * n], x) - b[row];
        }
        self.solve_rt(&mut r[..q]);
        for (i, &ri) in r[..q].iter().enumerate() {
            axpy(-ri, &self.j[i * n..(i + 1) * n], &mut x[..n]);
        }
    }

    /// Appends `row` with multiplier `lambda`, given `d = J' a` of its normal (overwritten).
    /// The caller has checked that the normal is independent of the active ones.
    pub fn add(&mut self, row: usize, lambda: f64, d: &mut [f64]) {
        let (n, q) = (self.n, self.q);
        for i in ((q + 1)..n).rev() {
            if d[i] == 0.0 {
                continue;
            }
            let (c, s, h) = givens(d[i - 1], d[i]);
            d[i - 1] = h;
            d[i] = 0.0;
            self.rotate_columns(i - 1, c, s);
        }
        self.r[q * n..q * n + q + 1].copy_from_slice(&d[..q + 1]);
        self.rows[q] = row;
        self.lambda[q] = lambda;
        self.q += 1;
    }

    /// Removes the active row at position `k` (0-based in the working set).
    pub fn remove(&mut self, k: usize) {
        let (n, q) = (self.n, self.q);
        for i in k..q - 1 {
            self.rows[i] = self.rows[i + 1];
            self.lambda[i] = self.lambda[i + 1];
            // Column i + 1 of R (rows 0..=i+1) moves to column i.
            let (head, tail) = self.r.split_at_mut((i + 1) * n);
            head[i * n..i * n + i + 2].copy_from_slice(&tail[..i + 2]);
        }
        // Column i now has a sub-diagonal entry at row i + 1 for i in k..q-1.
        for i in k..q - 1 {
            let (c, s, h) = givens(self.r[i * n + i], self.r[i * n + i + 1]);
            self.r[i * n + i] = h;
            self.r[i * n + i + 1] = 0.0;
            for col in (i + 1)..(q - 1) {
                let a = self.r[col * n + i];
                let b = self.r[col * n + i + 1];
                self.r[col * n + i] = c * a + s * b;
                self.r[col * n + i + 1] = -s * a + c * b;
            }
            self.rotate_columns(i, c, s);
        }
        self.q -= 1;
    }

    /// `J[:, i], J[:, i+1] <- c J_i + s J_{i+1}, -s J_i + c J_{i+1}`.
    fn rotate_columns(&mut self, i: usize, c: f64, s: f64) {
        let n = self.n;
        let (left, right) = self.j.split_at_mut((i + 1) * n);
        let a = &mut left[i * n..];
        let b = &mut right[..n];
        for (x, y) in a.iter_mut().zip(b.iter_mut()) {
            let (u, v) = (*x, *y);
            *x = c * u + s * v;
            *y = -s * u + c * v;
        }
    }
}
