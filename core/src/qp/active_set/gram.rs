//! The fast path of the dual method: the active-set iteration run on the dual problem with the
//! Cholesky factor of the Gram matrix of the active rows, in the spirit of DAQP (Arnström,
//! Bemporad and Axehill 2022), instead of the orthogonal factorization of [`super::working_set`].
//!
//! With `U = L^-T` the substitution `x = U w` turns the problem into
//! `min 1/2 |w|^2 + c' w` (`c = U' q`) subject to `M w <= b`, `M = A U`. Its dual in the
//! multipliers `lambda >= 0` has the Hessian `M M'`; for a working set `W` the stationary point
//! of the dual on the face `lambda_i = 0, i not in W` solves `M_W M_W' lambda = -(b_W + M_W c)`
//! and the primal point is `w = -c - M_W' lambda`. The iteration is a primal active-set method
//! on the dual: a face point with a negative multiplier is left by a step to the boundary
//! (dropping the blocking row); a dual-feasible one is optimal when no row is violated, else
//! the most violated row joins `W` (its multiplier starts at zero). A row whose `m_j` lies in
//! the span of the active ones is joined by moving multiplier onto it until an active one
//! reaches zero (none: the problem is infeasible).
//!
//! A warm start factors the previous active set at once, which costs about `q` rows of `U' a`
//! rather than `q` rotations of all of `J`; this is what makes replanning every tick cheap.
//! The Gram matrix squares the conditioning of the active rows: whenever a pivot is too small
//! or the iteration misbehaves the caller falls back to the orthogonal method.

use std::cell::Cell;

use super::factor::Factor;
use super::kernels::{axpy, dot, inverse_norm, most_violated};
use super::support::ColumnSlacks;
use super::working_set::WorkingSet;
use crate::qp::QpProblem;

/// A Gram pivot below this fraction of `|m_j|^2` marks `m_j` as dependent on the active rows.
const DEPENDENT: f64 = 1e-12;

/// How a Gram-path solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Outcome {
    /// Optimal after `iterations` additions and removals, with the objective value.
    Solved {
        /// Additions and removals.
        iterations: u32,
        /// `1/2 x' H x + q' x` at the solution.
        objective: f64,
    },
    /// Infeasibility was detected, or the iteration misbehaved: let the orthogonal method
    /// decide.
    Undecided,
}

/// Storage of the Gram path.
#[derive(Debug, Clone)]
pub(super) struct GramDual {
    /// `m_i = U' a_i` of the active rows, row i at `i * n`.
    m_rows: Vec<f64>,
    /// The range of `m_i` outside which it is zero.
    m_range: Vec<(usize, usize)>,
    /// `m_i . c` of the active rows.
    m_c: Vec<f64>,
    /// Cholesky factor of `M_W M_W'`, lower triangular, row-major with stride n.
    chol: Vec<f64>,
    /// `1 / L[i, i]`, so the triangular solves multiply instead of dividing.
    inv_diag: Vec<f64>,
    rows: Vec<usize>,
    lambda: Vec<f64>,
    target: Vec<f64>,
    /// `L^-1 (-(b_W + M_W c))`, valid in its first `forward_done` entries.
    forward: Vec<f64>,
    forward_done: usize,
    scratch: Vec<f64>,
    c: Vec<f64>,
    w: Vec<f64>,
    q: usize,
    n: usize,
}

/// What a solve needs besides the problem: the warm candidates and the settings' numbers.
pub(super) struct GramInput<'a> {
    pub candidates: &'a [usize],
    /// The memo of [`inverse_norm`]: the tolerance applies to distances, not to raw slacks.
    pub inv_norm: &'a [Cell<f64>],
    pub max_iterations: u32,
    pub primal_tolerance: f64,
}

impl GramDual {
    pub fn with_capacity(n: usize) -> Self {
        let v = |len: usize| Vec::with_capacity(len);
        Self {
            m_rows: v(n * n),
            m_range: Vec::with_capacity(n),
            m_c: v(n),
            chol: v(n * n),
            inv_diag: v(n),
            rows: Vec::with_capacity(n),
            lambda: v(n),
            target: v(n),
            forward: v(n),
            forward_done: 0,
            scratch: v(n),
            c: v(n),
            w: v(n),
            q: 0,
            n: 0,
        }
    }

    /// Solves `qp` from `input.candidates`; on success writes the point into `x`, the slacks
    /// into `slack` (computed through `support`), the active flags into `active` and the set
    /// into `set`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        factor: &Factor,
        qp: &QpProblem,
        input: &GramInput,
        x: &mut [f64],
        (slack, support): (&mut [f64], &mut ColumnSlacks),
        active: &mut [bool],
        set: &mut WorkingSet,
    ) -> Outcome {
        let n = qp.num_variables();
        self.n = n;
        self.q = 0;
        self.forward_done = 0;
        for v in [&mut self.m_rows, &mut self.chol] {
            v.resize(n * n, 0.0);
        }
        for v in [
            &mut self.m_c,
            &mut self.inv_diag,
            &mut self.lambda,
            &mut self.target,
            &mut self.forward,
            &mut self.scratch,
            &mut self.c,
            &mut self.w,
        ] {
            v.resize(n, 0.0);
        }
        self.rows.resize(n, 0);
        self.m_range.resize(n, (0, 0));
        let g = qp.gradient.as_slice();
        let a = qp.constraint_rows.as_slice();
        let b = qp.upper.as_slice();
        factor.apply_inverse(g, &mut self.c);
        active.iter_mut().for_each(|v| *v = false);
        for &row in input.candidates {
            if !active[row] && self.append(factor, a, row, 0.0) {
                active[row] = true;
            }
        }
        let mut iterations: u32 = 0;
        let mut just_added: Option<usize> = None;
        loop {
            if iterations > input.max_iterations {
                return Outcome::Undecided;
            }
            // Face-stationary multipliers; a negative one: step to the boundary and drop.
            self.face_multipliers(b);
            let q = self.q;
            let scale = self.target[..q].iter().fold(1.0_f64, |s, v| s.max(v.abs()));
            let mut step = f64::INFINITY;
            let mut blocking = None;
            for i in 0..q {
                if self.target[i] < -1e-14 * scale {
                    let t = self.lambda[i] / (self.lambda[i] - self.target[i]);
                    if t < step {
                        step = t;
                        blocking = Some(i);
                    }
                }
            }
            if let Some(k) = blocking {
                if just_added == Some(k) {
                    // The row just added would leave again at once: rounding, not progress.
                    return Outcome::Undecided;
                }
                for i in 0..q {
                    self.lambda[i] =
                        (self.lambda[i] + step * (self.target[i] - self.lambda[i])).max(0.0);
                }
                active[self.rows[k]] = false;
                self.remove(k);
                iterations += 1;
                just_added = None;
                continue;
            }
            for i in 0..q {
                self.lambda[i] = self.target[i].max(0.0);
            }
            // The primal point; the face system is solved through M M', so the active rows are
            // checked and the multipliers refined (up to twice) when they do not hold tightly.
            let mut refinements = 0;
            loop {
                self.primal(factor, (a, b), x, slack, support);
                let residual = (0..q).fold(0.0_f64, |r, i| {
                    let row = self.rows[i];
                    r.max(slack[row].abs() * inverse_norm(a, n, row, input.inv_norm))
                });
                if residual <= 0.1 * input.primal_tolerance {
                    break;
                }
                if refinements == 2 {
                    return Outcome::Undecided;
                }
                refinements += 1;
                for i in 0..q {
                    self.scratch[i] = slack[self.rows[i]];
                }
                solve_gram(
                    &self.chol,
                    &self.inv_diag,
                    self.n,
                    self.q,
                    &mut self.scratch,
                );
                for i in 0..q {
                    self.lambda[i] = (self.lambda[i] + self.scratch[i]).max(0.0);
                }
            }
            let violated = most_violated(slack, active, input.primal_tolerance, |i| {
                inverse_norm(a, n, i, input.inv_norm)
            });
            // Non-finite data or arithmetic: the orthogonal method reports it.
            let Ok(violated) = violated else {
                return Outcome::Undecided;
            };
            let Some(row) = violated else {
                set.assign(n, &self.rows[..q], &self.lambda[..q]);
                // 1/2 x'Hx + q'x = 1/2 |w|^2 + c'w.
                let objective =
                    0.5 * dot(&self.w[..n], &self.w[..n]) + dot(&self.c[..n], &self.w[..n]);
                return Outcome::Solved {
                    iterations,
                    objective,
                };
            };
            iterations += 1;
            if self.q < n && self.append(factor, a, row, 0.0) {
                active[row] = true;
                just_added = Some(self.q - 1);
                continue;
            }
            // Dependent: m_j = M_W' p. Move multiplier onto the new row until an active one
            // reaches zero, drop it, and join the new row.
            let Some(()) = self.dependent_exchange(factor, a, row, active) else {
                return Outcome::Undecided;
            };
            just_added = Some(self.q - 1);
        }
    }

    /// Computes `m = U' a_row = L^-1 a_row` into slot q of `m_rows` and appends it to the
    /// factor if independent. Returns false (and appends nothing) when dependent.
    fn append(&mut self, factor: &Factor, a: &[f64], row: usize, lambda: f64) -> bool {
        let (n, q) = (self.n, self.q);
        if q >= n {
            return false;
        }
        let a_row = &a[row * n..(row + 1) * n];
        {
            let (done, rest) = self.m_rows.split_at_mut(q * n);
            let m_new = &mut rest[..n];
            let (lo, hi) = factor.apply_inverse(a_row, m_new);
            self.m_range[q] = (lo, hi);
            // l = L^-1 (M_W m_new), written into the new factor row.
            let (chol_done, chol_rest) = self.chol.split_at_mut(q * n);
            let l = &mut chol_rest[..n];
            for i in 0..q {
                let (a_lo, a_hi) = self.m_range[i];
                let (s0, s1) = (a_lo.max(lo), a_hi.min(hi));
                let g = if s0 < s1 {
                    dot(&done[i * n + s0..i * n + s1], &m_new[s0..s1])
                } else {
                    0.0
                };
                l[i] = (g - dot(&chol_done[i * n..i * n + i], &l[..i])) * self.inv_diag[i];
            }
            let norm = dot(&m_new[lo..hi], &m_new[lo..hi]);
            let d = norm - dot(&l[..q], &l[..q]);
            // (also rejects a NaN pivot)
            if d.is_nan() || d <= DEPENDENT * norm {
                return false;
            }
            l[q] = d.sqrt();
            self.inv_diag[q] = 1.0 / l[q];
            self.m_c[q] = dot(&m_new[lo..hi], &self.c[lo..hi]);
        }
        self.rows[q] = row;
        self.lambda[q] = lambda;
        self.q += 1;
        true
    }

    /// `w = -c - M_W' lambda`, `x = U w` and the slacks `A x - b`.
    fn primal(
        &mut self,
        factor: &Factor,
        (a, b): (&[f64], &[f64]),
        x: &mut [f64],
        slack: &mut [f64],
        support: &mut ColumnSlacks,
    ) {
        let (n, q) = (self.n, self.q);
        for (wi, ci) in self.w[..n].iter_mut().zip(&self.c) {
            *wi = -ci;
        }
        for i in 0..q {
            let (lo, hi) = self.m_range[i];
            axpy(
                -self.lambda[i],
                &self.m_rows[i * n + lo..i * n + hi],
                &mut self.w[lo..hi],
            );
        }
        factor.apply_inverse_t(&self.w, x);
        support.slacks(a, b, x, slack);
    }

    /// The stationary multipliers of the face `W` into `target`:
    /// `M_W M_W' t = -(b_W + M_W c)`.
    /// The forward substitution `L y = -(b_W + M_W c)` is kept between iterations: an
    /// appended row extends it by one entry, a removal at k invalidates it from k (as DAQP does
    /// with its LDL' factor); only the back substitution is redone in full.
    fn face_multipliers(&mut self, b: &[f64]) {
        let (n, q) = (self.n, self.q);
        for i in self.forward_done..q {
            self.forward[i] = -(b[self.rows[i]] + self.m_c[i]);
            self.forward[i] = (self.forward[i]
                - dot(&self.chol[i * n..i * n + i], &self.forward[..i]))
                * self.inv_diag[i];
        }
        self.forward_done = q;
        self.target[..q].copy_from_slice(&self.forward[..q]);
        backward(&self.chol, &self.inv_diag, n, q, &mut self.target);
    }

    /// Joins a dependent `row`: with `m_row = M_W' p` (p from the factor), the multipliers move
    /// by `-t p` while the new one grows by `t`, until the first active row with `p_i > 0`
    /// reaches zero; that row leaves and `row` joins. `None` when no `p_i > 0` (infeasible, to
    /// be confirmed by the orthogonal method) or when `row` stays dependent.
    fn dependent_exchange(
        &mut self,
        factor: &Factor,
        a: &[f64],
        row: usize,
        active: &mut [bool],
    ) -> Option<()> {
        let (n, q) = (self.n, self.q);
        // p = (M_W M_W')^-1 M_W m_row, via the factor: L L' p = M_W m_row.
        factor.apply_inverse(&a[row * n..(row + 1) * n], &mut self.w);
        for i in 0..q {
            self.scratch[i] = dot(&self.m_rows[i * n..(i + 1) * n], &self.w[..n]);
        }
        solve_gram(&self.chol, &self.inv_diag, n, q, &mut self.scratch);
        let scale = self.scratch[..q]
            .iter()
            .fold(0.0_f64, |s, v| s.max(v.abs()));
        let mut step = f64::INFINITY;
        let mut blocking = None;
        for i in 0..q {
            if self.scratch[i] > 1e-12 * scale.max(1e-300) {
                let t = self.lambda[i] / self.scratch[i];
                if t < step {
                    step = t;
                    blocking = Some(i);
                }
            }
        }
        let k = blocking?;
        for i in 0..q {
            self.lambda[i] = (self.lambda[i] - step * self.scratch[i]).max(0.0);
        }
        active[self.rows[k]] = false;
        self.remove(k);
        if !self.append(factor, a, row, step) {
            return None;
        }
        active[row] = true;
        Some(())
    }

    /// Removes active row `k`: rows below move up without column k, and the trailing block of
    /// the factor takes the rank-one update with the removed column.
    fn remove(&mut self, k: usize) {
        let (n, q) = (self.n, self.q);
        self.forward_done = self.forward_done.min(k);
        let v = &mut self.scratch;
        for i in (k + 1)..q {
            v[i - k - 1] = self.chol[i * n + k];
        }
        for i in (k + 1)..q {
            let (head, tail) = self.chol.split_at_mut(i * n);
            let src = &tail[..i + 1];
            let dst = &mut head[(i - 1) * n..(i - 1) * n + i];
            dst[..k].copy_from_slice(&src[..k]);
            dst[k..i].copy_from_slice(&src[k + 1..i + 1]);
            let (mh, mt) = self.m_rows.split_at_mut(i * n);
            mh[(i - 1) * n..i * n].copy_from_slice(&mt[..n]);
            self.m_range[i - 1] = self.m_range[i];
            self.m_c[i - 1] = self.m_c[i];
            self.rows[i - 1] = self.rows[i];
            self.lambda[i - 1] = self.lambda[i];
        }
        let p = q - 1;
        for j in k..p {
            let ljj = self.chol[j * n + j];
            let vj = v[j - k];
            let r = ljj.hypot(vj);
            let (c, s) = (r / ljj, vj / ljj);
            self.chol[j * n + j] = r;
            self.inv_diag[j] = 1.0 / r;
            for i in (j + 1)..p {
                let lij = (self.chol[i * n + j] + s * v[i - k]) / c;
                self.chol[i * n + j] = lij;
                v[i - k] = c * v[i - k] - s * lij;
            }
        }
        self.q = p;
    }
}

/// Solves `L L' y = v` in place for the first `q` entries of `v`, with `L` the lower-triangular
/// `chol` (row-major, stride `n`) and `inv_diag` the inverses of its diagonal.
fn solve_gram(chol: &[f64], inv_diag: &[f64], n: usize, q: usize, v: &mut [f64]) {
    for i in 0..q {
        v[i] = (v[i] - dot(&chol[i * n..i * n + i], &v[..i])) * inv_diag[i];
    }
    backward(chol, inv_diag, n, q, v);
}

/// Solves `L' y = v` in place (the second half of [`solve_gram`]).
fn backward(chol: &[f64], inv_diag: &[f64], n: usize, q: usize, v: &mut [f64]) {
    for i in (0..q).rev() {
        v[i] *= inv_diag[i];
        let vi = v[i];
        axpy(-vi, &chol[i * n..i * n + i], &mut v[..i]);
    }
}
