//! A dense dual active-set QP solver written for the receding horizon of the LMPC (thesis
//! 2.5.2), from Goldfarb and Idnani (1983) and Arnström, Bemporad and Axehill (DAQP, 2022):
//! - it starts from the unconstrained minimum `-H^-1 q` (or from the previous active set) and
//!   adds the most violated row at each step, dropping rows so the multipliers stay
//!   non-negative;
//! - the fast path ([`gram`]) keeps the Cholesky factor of the Gram matrix of the active rows
//!   in the metric of `H^-1`, which a warm start builds in one pass; the orthogonal
//!   factorization of Goldfarb and Idnani ([`working_set`]) takes over on nearly dependent rows,
//!   to confirm infeasibility, and for semi-definite Hessians;
//! - the inverse Cholesky factor of `H` comes from a cache keyed by the Hessian ([`factor`]),
//!   so a Hessian seen before (the same gait phase) costs no factorization;
//! - the slacks of all rows, recomputed from `x` after every addition and the largest part of
//!   a cold solve's time, are formed in a cold solve by the columns of `A`, each over the rows
//!   it acts on, and in a warm one (a few passes, too few to pay for transposing `A`) by row
//!   products over the chunks of each row that hold a non-zero ([`support`]; the LMPC's rows
//!   are sparse, and a jerk only acts on the later samples);
//! - the warm start takes the rows of the new problem whose [`RowKey`] was active in the
//!   previous solution (the same edge of the same absolute sample, so the horizon's shift by
//!   one sample needs no relabelling); a dual method stays correct from any such start, a good
//!   guess only saves iterations, and a warm start that fails is retried cold, unless it
//!   proved the QP infeasible (a verdict that holds from any start); after a failure the
//!   last solution's active rows stay the next warm start;
//! - a semi-definite Hessian (a footstep that no cost term sees) is handled by proximal
//!   iterations on the zero pivots;
//! - all storage is allocated at construction for the configured dimensions: a solve within
//!   them allocates nothing.

mod factor;
mod gram;
mod kernels;
mod support;
mod working_set;

use std::cell::Cell;

use nalgebra::DVector;

use self::factor::{Factor, FactorCache};
use self::gram::{GramDual, GramInput, Outcome};
use self::kernels::{all_finite, axpy, dot, inverse_norm, most_violated};
use self::support::ColumnSlacks;
use self::working_set::WorkingSet;
use super::{QpError, QpProblem, QpSolver, RowKey, SolveReport};

/// A row whose normal keeps less than this fraction of its length outside the span of the
/// active normals counts as linearly dependent on them.
const DEPENDENT: f64 = 1e-10;
/// Dual direction entries below this (relative to the largest) count as zero.
const ZERO_DIRECTION: f64 = 1e-12;

/// Proximal iterations stop when the centre moves less than this fraction of its size.
const PROXIMAL_STALL: f64 = 1e-9;

/// Settings of the [`ActiveSetSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSetSettings {
    /// Additions plus removals allowed to each method (the Gram path, then the orthogonal one)
    /// in one attempt (warm, then cold); the proximal iterations of a semi-definite Hessian
    /// each get this many.
    pub max_iterations: u32,
    /// Largest accepted violation at the solution, as a distance: `(a_i x - b_i) / |a_i|`, in
    /// the units of `x` (so that scaling a row and its bound changes nothing).
    pub primal_tolerance: f64,
    /// Start from the previous problem's active set.
    pub warm_start: bool,
    /// Hessian factors kept. A walk with replans every tick meets about 540 distinct Hessians
    /// in its start, its stop and its steady gait (the thesis scenario); after that every
    /// Hessian is a hit. Each slot holds two packed triangles of `max_variables`.
    pub cache_slots: usize,
    /// Variables provisioned at construction (larger problems grow the storage once).
    pub max_variables: usize,
    /// Constraint rows provisioned at construction.
    pub max_constraints: usize,
    /// Proximal iterations allowed for a semi-definite Hessian.
    pub max_proximal_iterations: u32,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self {
            max_iterations: 500,
            primal_tolerance: 1e-9,
            warm_start: true,
            cache_slots: 1024,
            max_variables: 40,
            max_constraints: 160,
            max_proximal_iterations: 200,
        }
    }
}

/// Counters of an [`ActiveSetSolver`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ActiveSetStats {
    /// Successful solves.
    pub solves: u64,
    /// Solves that started from a non-empty previous active set.
    pub warm_starts: u64,
    /// Warm starts that failed and were retried cold.
    pub cold_retries: u64,
    /// Hessian factor cache hits and misses.
    pub cache_hits: u64,
    /// Hessian factorizations computed.
    pub cache_misses: u64,
    /// Solves whose dimensions exceeded the provisioned storage (which then grew).
    pub grown: u64,
    /// Solves the Gram path left to the orthogonal (Goldfarb-Idnani) method: a dependent or
    /// nearly dependent active row, infeasibility to confirm, or a semi-definite Hessian.
    pub orthogonal: u64,
}

/// Vectors of one solve.
#[derive(Debug, Clone)]
struct Workspace {
    x: Vec<f64>,
    slack: Vec<f64>,
    /// `1 / |a_i|` of the rows asked so far in this solve (0: not computed).
    inv_norm: Vec<Cell<f64>>,
    normal: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    dual: Vec<f64>,
    w: Vec<f64>,
    c: Vec<f64>,
    gradient: Vec<f64>,
    prox_center: Vec<f64>,
    active: Vec<bool>,
    candidates: Vec<usize>,
    support: ColumnSlacks,
    gram: GramDual,
}

impl Workspace {
    fn new(n: usize, m: usize) -> Self {
        let v = |len: usize| Vec::with_capacity(len);
        Self {
            x: v(n),
            slack: v(m),
            inv_norm: Vec::with_capacity(m),
            normal: v(n),
            d: v(n),
            z: v(n),
            dual: v(n),
            w: v(n),
            c: v(n),
            gradient: v(n),
            prox_center: v(n),
            active: Vec::with_capacity(m),
            candidates: Vec::with_capacity(n),
            support: ColumnSlacks::with_capacity(n, m),
            gram: GramDual::with_capacity(n),
        }
    }

    /// The (variables, rows) this workspace holds without allocating.
    fn capacity(&self) -> (usize, usize) {
        (
            self.x.capacity().min(self.candidates.capacity()),
            self.slack.capacity(),
        )
    }

    fn fits(&self, n: usize, m: usize) -> bool {
        self.x.capacity() >= n && self.slack.capacity() >= m && self.candidates.capacity() >= n
    }

    fn size(&mut self, n: usize, m: usize) {
        for v in [
            &mut self.x,
            &mut self.normal,
            &mut self.d,
            &mut self.z,
            &mut self.dual,
            &mut self.w,
            &mut self.c,
            &mut self.gradient,
        ] {
            v.resize(n, 0.0);
        }
        self.slack.resize(m, 0.0);
        self.inv_norm.resize(m, Cell::new(0.0));
        self.inv_norm.iter().for_each(|v| v.set(0.0));
        self.active.resize(m, false);
    }
}

/// The dense dual active-set solver.
#[derive(Debug, Clone)]
pub struct ActiveSetSolver {
    settings: ActiveSetSettings,
    cache: FactorCache,
    set: WorkingSet,
    work: Workspace,
    /// Keys of the previous solution's active rows.
    warm_keys: Vec<RowKey>,
    /// Dimension of the previous solution (its point seeds the proximal iterations).
    previous_n: usize,
    /// Rows of the last QP when it was solved (its active set and multipliers are in `set`);
    /// `None` after a failed solve.
    solved_rows: Option<usize>,
    stats: ActiveSetStats,
}

/// What one attempt produced.
struct Attempt {
    iterations: u32,
    /// True when the Gram path left the problem to the orthogonal method.
    orthogonal: bool,
    /// The objective, when the path computed it on the way.
    objective: Option<f64>,
}

impl ActiveSetSolver {
    /// A solver with all storage for `settings.max_variables` and `settings.max_constraints`
    /// allocated now.
    pub fn new(settings: ActiveSetSettings) -> Self {
        let (n, m) = (settings.max_variables, settings.max_constraints);
        Self {
            settings,
            cache: FactorCache::new(settings.cache_slots, n),
            set: WorkingSet::with_capacity(n),
            work: Workspace::new(n, m),
            warm_keys: Vec::with_capacity(n),
            previous_n: 0,
            solved_rows: None,
            stats: ActiveSetStats::default(),
        }
    }

    /// The settings.
    pub fn settings(&self) -> &ActiveSetSettings {
        &self.settings
    }

    /// Counters so far.
    pub fn stats(&self) -> ActiveSetStats {
        let (hits, misses) = self.cache.counts();
        ActiveSetStats {
            cache_hits: hits,
            cache_misses: misses,
            ..self.stats
        }
    }

    /// Forgets the previous active set: the next solve starts cold.
    pub fn forget_active_set(&mut self) {
        self.warm_keys.clear();
        self.previous_n = 0;
    }

    /// The active rows of the last successful solve and their multipliers (in the order the
    /// solver holds them), or `None` when the last solve failed or there was none.
    pub fn active_set(&self) -> Option<(&[usize], &[f64])> {
        self.solved_rows?;
        let q = self.set.q;
        Some((&self.set.rows[..q], &self.set.lambda[..q]))
    }

    /// Solves `qp` into `x`. Allocates nothing when the problem fits the provisioned
    /// dimensions and `x` already has length n.
    pub fn solve_into(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
    ) -> Result<SolveReport, QpError> {
        let (n, m) = (qp.num_variables(), qp.num_constraints());
        self.solved_rows = None;
        if qp.hessian.shape() != (n, n) || qp.constraint_rows.shape() != (n, m) {
            return Err(QpError::SolverFailure {
                reason: format!(
                    "inconsistent QP dimensions: H {:?}, q {n}, A' {:?}, b {m}",
                    qp.hessian.shape(),
                    qp.constraint_rows.shape()
                ),
            });
        }
        // The Hessian is checked when it is factored (a non-finite one never matches a cached
        // one), the vectors here, and the constraint rows through the slacks: with a finite
        // point and finite bounds, every slack `a_i x - b_i` is finite exactly when the rows
        // are (an infinity times a zero is a NaN), and both methods check every slack.
        for (part, values) in [
            ("gradient", qp.gradient.as_slice()),
            ("upper", qp.upper.as_slice()),
        ] {
            if !all_finite(values) {
                return Err(QpError::NonFinite { part });
            }
        }
        if !self.work.fits(n, m) {
            // Grow to the largest dimensions seen; the factors are kept unless n grows.
            self.stats.grown += 1;
            let (n_cap, m_cap) = self.work.capacity();
            self.work = Workspace::new(n.max(n_cap), m.max(m_cap));
            if n > n_cap {
                self.set = WorkingSet::with_capacity(n);
                self.warm_keys.reserve(n);
                self.cache = FactorCache::new(self.settings.cache_slots, n);
            }
        }
        self.work.size(n, m);
        let factor = self.cache.get(qp.hessian.as_slice(), n)?;

        // Warm candidates: the rows of this problem carrying the previous active keys.
        let work = &mut self.work;
        work.candidates.clear();
        if self.settings.warm_start && qp.row_keys.len() == m {
            // Keys keep roughly their order between problems: search on from the last match.
            let mut cursor = 0;
            for key in &self.warm_keys {
                let found = qp.row_keys[cursor..]
                    .iter()
                    .position(|k| k == key)
                    .map(|i| i + cursor)
                    .or_else(|| qp.row_keys[..cursor].iter().position(|k| k == key));
                if let Some(i) = found {
                    work.candidates.push(i);
                    cursor = i + 1;
                }
            }
        }
        let warm = !work.candidates.is_empty();
        work.support.reset(warm);
        if warm {
            self.stats.warm_starts += 1;
        }
        // Proximal iterations start from the previous solution when it has this size.
        if factor.is_proximal {
            work.prox_center.clear();
            if self.previous_n == n {
                work.prox_center.extend_from_slice(&work.x);
            } else {
                work.prox_center.resize(n, 0.0);
            }
        }

        let settings = self.settings;
        let mut kept_warm = warm;
        let result = match solve_proximal(&settings, factor, qp, &mut self.set, work) {
            // An infeasibility verdict needs no cold retry: the row that cannot enter is a
            // combination of active rows, all tight, with non-positive weights, so no point
            // meeting them meets it, however the working set was reached.
            Err(e) if warm && !matches!(e, QpError::Infeasible { .. }) => {
                self.stats.cold_retries += 1;
                kept_warm = false;
                work.candidates.clear();
                if factor.is_proximal {
                    work.prox_center.iter_mut().for_each(|v| *v = 0.0);
                }
                solve_proximal(&settings, factor, qp, &mut self.set, work)
            }
            other => other,
        };
        let attempt = match result {
            Ok(a) => a,
            Err(e) => {
                // The last solution's active keys stay the next warm start: the QP that
                // follows a failed one (the replan made without the rows that made it
                // infeasible) is most like the last one solved.
                self.previous_n = 0;
                if matches!(e, QpError::Numerical { .. })
                    && !all_finite(qp.constraint_rows.as_slice())
                {
                    return Err(QpError::NonFinite {
                        part: "constraints",
                    });
                }
                return Err(e);
            }
        };

        if !all_finite(&work.x) {
            self.forget_active_set();
            return Err(QpError::Numerical {
                what: "the solution is not finite",
            });
        }
        self.warm_keys.clear();
        if qp.row_keys.len() == m {
            for &row in &self.set.rows[..self.set.q] {
                self.warm_keys.push(qp.row_keys[row]);
            }
        }
        self.previous_n = n;
        self.solved_rows = Some(m);
        self.stats.solves += 1;
        self.stats.orthogonal += u64::from(attempt.orthogonal);
        if x.len() != n {
            *x = DVector::zeros(n);
        }
        x.as_mut_slice().copy_from_slice(&work.x);
        Ok(SolveReport {
            objective: attempt.objective.unwrap_or_else(|| objective(qp, &work.x)),
            iterations: attempt.iterations,
            warm_started: kept_warm,
            fell_back: false,
        })
    }
}

impl QpSolver for ActiveSetSolver {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        self.solve_into(qp, x)
    }

    fn name(&self) -> &'static str {
        "active-set"
    }

    fn dual_solution(&self, multipliers: &mut [f64], active: &mut Vec<usize>) -> bool {
        let Some((rows, lambda)) = self.active_set() else {
            return false;
        };
        if Some(multipliers.len()) != self.solved_rows {
            return false;
        }
        multipliers.iter_mut().for_each(|v| *v = 0.0);
        active.clear();
        for (&row, &l) in rows.iter().zip(lambda) {
            multipliers[row] = l;
            active.push(row);
        }
        true
    }
}

/// `1/2 x' H x + q' x` without allocating.
/// `1/2 x' H x + q' x` from the lower triangle of `H` (the only part the solver reads).
fn objective(qp: &QpProblem, x: &[f64]) -> f64 {
    let n = x.len();
    let h = qp.hessian.as_slice();
    let mut quad = 0.0;
    for c in 0..n {
        let below = dot(&h[c * n + c + 1..(c + 1) * n], &x[c + 1..n]);
        quad += x[c] * (0.5 * h[c * n + c] * x[c] + below);
    }
    quad + dot(qp.gradient.as_slice(), x)
}

/// Solves `qp`, with proximal iterations when the factor has zero pivots: each iteration
/// minimizes the objective plus `1/2 (x - c)' diag(e) (x - c)` and moves the centre `c` to
/// its solution, until the centre stops moving.
fn solve_proximal(
    settings: &ActiveSetSettings,
    factor: &Factor,
    qp: &QpProblem,
    set: &mut WorkingSet,
    work: &mut Workspace,
) -> Result<Attempt, QpError> {
    let n = qp.num_variables();
    work.gradient.copy_from_slice(qp.gradient.as_slice());
    if !factor.is_proximal {
        let Workspace {
            gram,
            candidates,
            x,
            slack,
            active,
            inv_norm,
            support,
            ..
        } = work;
        let input = GramInput {
            candidates,
            inv_norm,
            max_iterations: settings.max_iterations,
            primal_tolerance: settings.primal_tolerance,
        };
        if let Outcome::Solved {
            iterations,
            objective,
        } = gram.solve(factor, qp, &input, x, (slack, support), active, set)
        {
            return Ok(Attempt {
                iterations,
                orthogonal: false,
                objective: Some(objective),
            });
        }
        let mut attempt = solve_once(settings, factor, qp, set, work)?;
        attempt.orthogonal = true;
        return Ok(attempt);
    }
    let mut total = 0;
    for _ in 0..settings.max_proximal_iterations {
        for i in 0..n {
            work.gradient[i] = qp.gradient[i] - factor.proximal[i] * work.prox_center[i];
        }
        total += solve_once(settings, factor, qp, set, work)?.iterations;
        let mut moved: f64 = 0.0;
        let mut size: f64 = 1.0;
        for i in 0..n {
            if factor.proximal[i] > 0.0 {
                moved = moved.max((work.x[i] - work.prox_center[i]).abs());
                size = size.max(work.x[i].abs());
            }
            work.prox_center[i] = work.x[i];
        }
        // The next iteration starts from this one's active set.
        work.candidates.clear();
        work.candidates.extend_from_slice(&set.rows[..set.q]);
        // A move of `d` means a reduced gradient of `e d` along a direction the cost does not
        // see: below 1e-9 of the point's size it is rounding, not progress.
        if moved <= PROXIMAL_STALL * size {
            return Ok(Attempt {
                iterations: total,
                orthogonal: true,
                objective: None,
            });
        }
    }
    Err(QpError::IterationLimit { iterations: total })
}

/// One dual active-set run from the rows in `work.candidates` (empty: cold start), with the
/// gradient in `work.gradient`.
fn solve_once(
    settings: &ActiveSetSettings,
    factor: &Factor,
    qp: &QpProblem,
    set: &mut WorkingSet,
    work: &mut Workspace,
) -> Result<Attempt, QpError> {
    let (n, m) = (qp.num_variables(), qp.num_constraints());
    let a = qp.constraint_rows.as_slice();
    let b = qp.upper.as_slice();
    let gather = |row: usize, out: &mut [f64]| {
        out.copy_from_slice(&a[row * n..(row + 1) * n]);
    };
    set.reset(factor, n);
    work.active.iter_mut().for_each(|v| *v = false);
    let mut iterations: u32 = 0;

    // Factor the warm candidates (skipping dependent ones).
    for k in 0..work.candidates.len() {
        let row = work.candidates[k];
        if work.active[row] {
            continue;
        }
        gather(row, &mut work.normal);
        set.transform(&work.normal, &mut work.d);
        let total: f64 = work.d.iter().map(|v| v * v).sum();
        if set.free_norm_sq(&work.d) > DEPENDENT * DEPENDENT * total {
            set.add(row, 0.0, &mut work.d);
            work.active[row] = true;
        }
    }
    // The minimum with the working set as equalities; rows with negative multipliers go.
    loop {
        let q = set.q;
        set.transform(&work.gradient, &mut work.c);
        for i in 0..q {
            work.w[i] = b[set.rows[i]];
        }
        set.solve_rt(&mut work.w);
        for i in 0..q {
            work.dual[i] = -(work.w[i] + work.c[i]);
        }
        set.solve_r(&mut work.dual);
        let worst = (0..q).min_by(|&i, &k| work.dual[i].total_cmp(&work.dual[k]));
        match worst {
            Some(k) if work.dual[k] < 0.0 => {
                work.active[set.rows[k]] = false;
                set.remove(k);
                iterations += 1;
            }
            _ => {
                set.lambda[..q].copy_from_slice(&work.dual[..q]);
                work.x.iter_mut().for_each(|v| *v = 0.0);
                for col in 0..n {
                    let coef = if col < q { work.w[col] } else { -work.c[col] };
                    axpy(coef, &set.j[col * n..(col + 1) * n], &mut work.x);
                }
                break;
            }
        }
    }

    loop {
        // The most violated row (by its distance, whatever its scale).
        work.support.slacks(a, b, &work.x, &mut work.slack);
        let add = most_violated(&work.slack, &work.active, settings.primal_tolerance, |i| {
            inverse_norm(a, n, i, &work.inv_norm)
        })
        .map_err(|_| QpError::Numerical {
            what: "a constraint slack is not finite",
        })?;
        let Some(row) = add else {
            return Ok(Attempt {
                iterations,
                orthogonal: true,
                objective: None,
            });
        };
        let mut violation = work.slack[row];
        let mut multiplier = 0.0;
        gather(row, &mut work.normal);
        loop {
            if iterations >= settings.max_iterations {
                return Err(QpError::IterationLimit { iterations });
            }
            iterations += 1;
            let q = set.q;
            set.transform(&work.normal, &mut work.d);
            let total: f64 = work.d.iter().map(|v| v * v).sum();
            let free = set.free_norm_sq(&work.d);
            let dependent = free <= DEPENDENT * DEPENDENT * total;
            work.dual[..q].copy_from_slice(&work.d[..q]);
            set.solve_r(&mut work.dual);
            let largest = work.dual[..q].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            let mut partial = f64::INFINITY;
            let mut blocking = 0;
            for i in 0..q {
                if work.dual[i] > ZERO_DIRECTION * largest.max(1.0) {
                    let t = set.lambda[i] / work.dual[i];
                    if t < partial {
                        partial = t;
                        blocking = i;
                    }
                }
            }
            let full = if dependent {
                f64::INFINITY
            } else {
                violation / free
            };
            if !partial.is_finite() && !full.is_finite() {
                return Err(QpError::Infeasible { rows: m, vars: n });
            }
            let step = partial.min(full);
            if !dependent {
                set.primal_direction(&work.d, &mut work.z);
                axpy(-step, &work.z, &mut work.x);
            }
            for i in 0..q {
                set.lambda[i] = (set.lambda[i] - step * work.dual[i]).max(0.0);
            }
            multiplier += step;
            if full <= partial {
                set.add(row, multiplier, &mut work.d);
                work.active[row] = true;
                set.project_onto_active(a, b, &mut work.x, &mut work.w);
                break;
            }
            work.active[set.rows[blocking]] = false;
            set.remove(blocking);
            violation = dot(&work.normal, &work.x) - b[row];
        }
    }
}

#[cfg(test)]
mod tests;
