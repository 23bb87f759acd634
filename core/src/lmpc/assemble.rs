//! Cost (2.47), (2.54)-(2.56) and constraints (2.25), (2.6), (2.61), (2.62), with the CoM
//! reachability (3.8)-(3.9) and the toes (3.13), of the LMPC as a
//! dense [`QpProblem`]. The variable vector is `u = [jerk_x (N), P_x (m), jerk_y (N), P_y (m)]`
//! (2.53); the Hessian is block diagonal with the same block `Q'` for x and y (2.54).

use nalgebra::{DMatrix, DVector, Dim, Matrix, Storage};

use super::blends::BlendCache;
use super::legs::{LegScratch, LegTerm};
use super::toes::{LiftOffRow, LmpcToes, lift_off_row};
use super::{Lmpc, LmpcInput, LmpcQp, Region, ResolvedAnchor, WorldShapes, shape_polygon};
use crate::gait::Anchor;
use crate::geometry::{ConvexPolygon, Vec2, Weighted, rotate};
use crate::model::{AxisState, GRAVITY_M_S2};
use crate::qp::{QpProblem, RowKey};

/// Intermediates of the cost (2.54)-(2.56), sized once for a horizon of N samples.
#[derive(Debug, Clone)]
pub(super) struct CostScratch {
    /// `W U_z`: the CoP rows of the jerks, each weighted by its sample's centring weight
    /// (N x N).
    weighted_u_z: DMatrix<f64>,
    /// The centring weight of each sample (the diagonal of `W`).
    weights: Vec<f64>,
    /// A constant part over the horizon (N): the velocity error of the free motion (2.26), or
    /// the CoP of the free motion minus its reference (2.28).
    residual: DVector<f64>,
    /// One row over the jerks (N): a mean-velocity window (2.29) or the capture point (2.6).
    row: DVector<f64>,
}

impl CostScratch {
    /// Room for a horizon of `horizon` samples.
    pub(super) fn new(horizon: usize) -> Self {
        Self {
            weighted_u_z: DMatrix::zeros(horizon, horizon),
            weights: Vec::with_capacity(horizon),
            residual: DVector::zeros(horizon),
            row: DVector::zeros(horizon),
        }
    }
}

/// Makes `m` a zero matrix of `rows` x `cols` in its own storage, which allocates nothing
/// within its capacity (nalgebra's `resize` reallocates when the size changes).
fn zeroed_matrix(m: &mut DMatrix<f64>, rows: usize, cols: usize) {
    let mut data: Vec<f64> = std::mem::replace(m, DMatrix::zeros(0, 0)).data.into();
    data.clear();
    data.resize(rows * cols, 0.0);
    *m = DMatrix::from_vec(rows, cols, data);
}

/// Makes `v` a zero vector of length `len` in its own storage (see [`zeroed_matrix`]).
pub(super) fn zeroed_vector(v: &mut DVector<f64>, len: usize) {
    let mut data: Vec<f64> = std::mem::replace(v, DVector::zeros(0)).data.into();
    data.clear();
    data.resize(len, 0.0);
    *v = DVector::from_vec(data);
}

/// Writes the QP of `input` into `qp.problem`, from the step anchors and regions already in
/// `qp`; `reachability`: with the CoM reachability rows (3.8)-(3.9) when the robot has
/// polyhedra.
pub(super) fn problem(lmpc: &Lmpc, input: &LmpcInput, qp: &mut LmpcQp, reachability: bool) {
    let n = input.model.horizon;
    let m = qp.step_vars;
    let block = n + m;
    let LmpcQp {
        problem,
        step_anchors: steps,
        regions,
        region_now,
        world,
        cost: scratch,
        transfer,
        legs,
        ..
    } = qp;
    let world: &WorldShapes = world;
    // The three-mass model's leg terms (3.43), `None` for the point mass.
    let legs: Option<&LegScratch> = lmpc.leg_coefficient_s2.map(|_| &*legs);
    zeroed_matrix(&mut problem.hessian, 2 * block, 2 * block);
    zeroed_vector(&mut problem.gradient, 2 * block);
    cost(lmpc, input, m, (regions, legs), scratch, problem);
    // The y block of the Hessian is the x block (2.54).
    let (x_cols, mut y_cols) = problem
        .hessian
        .columns_range_pair_mut(0..block, block..2 * block);
    y_cols
        .rows_mut(block, block)
        .copy_from(&x_cols.rows(0, block));

    let mut rows = Rows::take(problem, 2 * block);
    cop_rows(lmpc, input, (n, m), (regions, legs), world, &mut rows);
    transfer_rows(
        lmpc,
        input,
        (n, m),
        (region_now, regions, legs),
        world,
        transfer,
        &mut rows,
    );
    step_rows(lmpc, input, steps, n, m, &mut rows);
    if let (Some(v_max), Some(swing)) = (lmpc.swing_speed_max_m_s, input.swing) {
        swing_speed_rows(input, steps, n, m, v_max, swing, &mut rows);
    }
    if let (Some(polyhedra), true) = (&lmpc.com_reachability, reachability) {
        reachability_rows(lmpc, input, polyhedra, steps, (n, m), &mut rows);
    }
    if lmpc.terminal_capture_point {
        capture_point_rows(
            lmpc,
            input,
            n,
            m,
            regions,
            world,
            &mut scratch.row,
            &mut rows,
        );
    }
    rows.finish(problem);
}

/// Adds `Q'` (2.55) to the x block of the (zero) Hessian of `problem` and writes the linear
/// terms for x and y (2.56) into its gradient. With the three-mass model (`legs`) the CoP of
/// the centring term (2.28) is (3.44): its leg terms add to the residual and to the footstep
/// columns.
fn cost(
    lmpc: &Lmpc,
    input: &LmpcInput,
    m: usize,
    (regions, legs): (&[Region], Option<&LegScratch>),
    scratch: &mut CostScratch,
    problem: &mut QpProblem,
) {
    let md = input.model;
    let n = md.horizon;
    let w = input.weights;
    let block = n + m;
    let states = [input.state_x, input.state_y];
    let vref = |k: usize, axis: usize| input.velocity_ref[k][axis];
    let hessian = &mut problem.hessian;
    let gradient = &mut problem.gradient;
    let CostScratch {
        weighted_u_z,
        weights,
        residual,
        row,
    } = scratch;

    // Instantaneous velocity (2.26): w |U_v u + S_v c - v_ref|^2.
    if w.velocity != 0.0 {
        hessian
            .view_mut((0, 0), (n, n))
            .gemm_tr(w.velocity, &md.u_v, &md.u_v, 1.0);
        for (axis, state) in states.iter().enumerate() {
            residual.gemv(1.0, &md.s_v, state, 0.0);
            for k in 0..n {
                residual[k] -= vref(k, axis);
            }
            gradient
                .rows_mut(axis * block, n)
                .gemv_tr(w.velocity, &md.u_v, residual, 1.0);
        }
    }
    // Jerk (2.27).
    for i in 0..n {
        hessian[(i, i)] += w.jerk;
    }
    // CoP centring (2.28): residual = [U_z, -V] u + (S_z c - offset - reference), weighted
    // per sample (more while standing, see `CostWeights::standing_cop_centering`), where the
    // selection V-bar (2.51) is 1 where sample k's anchor is footstep variable j.
    weights.clear();
    weights.extend(regions.iter().map(|r| {
        if r.shape.standing() {
            w.cop_centering.max(w.standing_cop_centering)
        } else {
            w.cop_centering
        }
    }));
    if weights.iter().any(|&wk| wk != 0.0) {
        weighted_u_z.copy_from(&md.u_z);
        for (k, &wk) in weights.iter().enumerate() {
            weighted_u_z.row_mut(k).scale_mut(wk);
        }
        // U_z' W U_z, then the -U_z' W V and V' W V blocks.
        hessian
            .view_mut((0, 0), (n, n))
            .gemm_tr(1.0, &md.u_z, weighted_u_z, 1.0);
        for (k, r) in regions.iter().enumerate() {
            if let Some(j) = r.anchor.var {
                for i in 0..n {
                    hessian[(i, n + j)] -= weighted_u_z[(k, i)];
                    hessian[(n + j, i)] -= weighted_u_z[(k, i)];
                }
                hessian[(n + j, n + j)] += weights[k];
            }
        }
        if let Some(legs) = legs {
            leg_centering_hessian(n, regions, &legs.cop[1..], weights, weighted_u_z, hessian);
        }
        for (axis, state) in states.iter().enumerate() {
            residual.gemv(1.0, &md.s_z, state, 0.0);
            for (k, r) in regions.iter().enumerate() {
                let reference = r.anchor.offset_m + rotate(r.reference_local_m, r.anchor.yaw_rad);
                residual[k] -= reference[axis];
            }
            if let Some(legs) = legs {
                for (k, term) in legs.cop[1..].iter().enumerate() {
                    residual[k] += term.constant_m[axis];
                    for &(j, c) in term.vars() {
                        gradient[axis * block + n + j] += weights[k] * c * residual[k];
                    }
                }
            }
            gradient
                .rows_mut(axis * block, n)
                .gemv_tr(1.0, weighted_u_z, residual, 1.0);
            for (k, r) in regions.iter().enumerate() {
                if let Some(j) = r.anchor.var {
                    gradient[axis * block + n + j] -= weights[k] * residual[k];
                }
            }
        }
    }
    // Mean velocity over two steps (2.29), windows of K samples (the whole horizon if shorter).
    if w.mean_velocity != 0.0 {
        let k_win = ((2.0 * lmpc.step_period_s / md.sample_period_s).round() as usize).clamp(1, n);
        for start in 0..=(n - k_win) {
            let end = start + k_win; // samples are 1-based here: c_start .. c_end
            let dt = md.sample_time_s(end - 1)
                - if start == 0 {
                    0.0
                } else {
                    md.sample_time_s(start - 1)
                };
            // The window's mean velocity from the jerks (the footsteps do not enter it).
            for i in 0..n {
                row[i] = md.u_p[(end - 1, i)] / dt;
                if start > 0 {
                    row[i] -= md.u_p[(start - 1, i)] / dt;
                }
            }
            hessian
                .view_mut((0, 0), (n, n))
                .ger(w.mean_velocity, row, row, 1.0);
            for (axis, state) in states.iter().enumerate() {
                let c_end = (md.s_p.row(end - 1) * state)[0];
                let c_start = if start == 0 {
                    state[0]
                } else {
                    (md.s_p.row(start - 1) * state)[0]
                };
                let r = (c_end - c_start) / dt - vref(end - 1, axis);
                gradient
                    .rows_mut(axis * block, n)
                    .axpy(r * w.mean_velocity, row, 1.0);
            }
        }
    }
}

/// The Hessian of the leg terms of the CoP centring (2.28) under the three-mass model (3.44):
/// with the CoP residual of sample `k` equal to `U_z[k] u - P_anchor + Σ_j l_kj P_j + ...`,
/// the products of the leg columns `l_kj` with the jerks, the anchor and themselves.
fn leg_centering_hessian(
    n: usize,
    regions: &[Region],
    cop_terms: &[LegTerm],
    weights: &[f64],
    weighted_u_z: &DMatrix<f64>,
    hessian: &mut DMatrix<f64>,
) {
    for (k, (r, term)) in regions.iter().zip(cop_terms).enumerate() {
        let wk = weights[k];
        for &(j, c) in term.vars() {
            for i in 0..n {
                hessian[(i, n + j)] += c * weighted_u_z[(k, i)];
                hessian[(n + j, i)] += c * weighted_u_z[(k, i)];
            }
            if let Some(a) = r.anchor.var {
                hessian[(n + a, n + j)] -= wk * c;
                hessian[(n + j, n + a)] -= wk * c;
            }
            for &(j2, c2) in term.vars() {
                hessian[(n + j, n + j2)] += wk * c * c2;
            }
        }
    }
}

/// What a constraint row stands for, part of its [`RowKey`].
#[derive(Debug, Clone, Copy)]
enum RowKind {
    /// An edge of the CoP region at a sample (2.61).
    Cop = 0,
    /// An edge of a step's kinematic polygon (2.62).
    Step = 1,
    /// An edge of the swing-speed octagon (2.25).
    SwingSpeed = 2,
    /// An edge of the terminal capture-point region (2.6).
    CapturePoint = 3,
    /// An edge of the support an interval starts in, for the CoP's first inner control point
    /// while it moves to the next support.
    TransferStart = 4,
    /// An edge of the support that interval ends in, for the second inner control point.
    TransferEnd = 5,
    /// A face of the trailing foot's CoM reachability polyhedron at a lift-off (3.9).
    ReachLiftOff = 6,
    /// A face of the landing foot's CoM reachability polyhedron at a touchdown (3.8).
    ReachTouchdown = 7,
    /// A face of the trailing foot's polyhedron at a lift-off, moved by its toe (3.13).
    ToeLiftOff = 8,
}

/// The identity of a row across replans: its kind, the absolute tick it belongs to (the
/// sample's tick, or the step's touchdown tick) and the edge index. Rows of the same sample or
/// step keep their key while the horizon recedes, which is what the solver's warm start needs.
fn row_key(kind: RowKind, tick: u64, edge: usize) -> RowKey {
    (tick << 10) | ((kind as u64) << 6) | (edge as u64 & 0x3f)
}

/// Accumulates inequality rows `a u <= b` and their keys, in the storage of a [`QpProblem`]
/// taken out of it for the time of the assembly.
struct Rows {
    width: usize,
    coefficients: Vec<f64>,
    upper: Vec<f64>,
    keys: Vec<RowKey>,
}

impl Rows {
    /// Takes the row storage of `problem`, emptied, for rows of `width`.
    fn take(problem: &mut QpProblem, width: usize) -> Self {
        let mut coefficients: Vec<f64> =
            std::mem::replace(&mut problem.constraint_rows, DMatrix::zeros(0, 0))
                .data
                .into();
        let mut upper: Vec<f64> = std::mem::replace(&mut problem.upper, DVector::zeros(0))
            .data
            .into();
        let mut keys = std::mem::take(&mut problem.row_keys);
        coefficients.clear();
        upper.clear();
        keys.clear();
        Self {
            width,
            coefficients,
            upper,
            keys,
        }
    }

    /// Appends a zero row with bound `upper` and `key`, and returns it to be filled.
    fn push(&mut self, upper: f64, key: RowKey) -> &mut [f64] {
        let start = self.coefficients.len();
        self.coefficients.resize(start + self.width, 0.0);
        self.upper.push(upper);
        self.keys.push(key);
        &mut self.coefficients[start..]
    }

    /// Puts the rows back into `problem`.
    fn finish(self, problem: &mut QpProblem) {
        let count = self.upper.len();
        // Row-major A is column-major A': no transposition.
        problem.constraint_rows = DMatrix::from_vec(self.width, count, self.coefficients);
        problem.upper = DVector::from_vec(self.upper);
        problem.row_keys = self.keys;
    }
}

/// Writes `normal . (point - anchor) <= offset` for every edge of `region` (2.61), where
/// `point = [coef . jerk_x + c_x, coef . jerk_y + c_y] + Σ_j l_j P_j` (`(j, l_j)` in
/// `leg_vars`: the three-mass model's footstep terms, (3.44)) and the normals are rotated by
/// the anchor's yaw.
#[allow(clippy::too_many_arguments)]
fn region_rows<R: Dim, C: Dim, S: Storage<f64, R, C>>(
    n: usize,
    m: usize,
    coef: &Matrix<f64, R, C, S>,
    constant: Vec2,
    leg_vars: &[(usize, f64)],
    (region, polygon): (&Region, &ConvexPolygon),
    (kind, tick): (RowKind, u64),
    rows: &mut Rows,
) {
    let block = n + m;
    let anchor = &region.anchor;
    for (edge, h) in polygon.half_planes().enumerate() {
        let normal = rotate(h.normal, anchor.yaw_rad);
        let rhs = h.offset - normal.dot(&constant) + normal.dot(&anchor.offset_m);
        let row = rows.push(rhs, row_key(kind, tick, edge));
        for (i, c) in coef.iter().enumerate() {
            row[i] = c * normal.x;
            row[block + i] = c * normal.y;
        }
        if let Some(j) = anchor.var {
            row[n + j] -= normal.x;
            row[block + n + j] -= normal.y;
        }
        for &(j, l) in leg_vars {
            row[n + j] += l * normal.x;
            row[block + n + j] += l * normal.y;
        }
    }
}

/// CoP inside the support region at every sample (2.58)-(2.61); with the three-mass model
/// (`legs`) the CoP of (3.44).
fn cop_rows(
    lmpc: &Lmpc,
    input: &LmpcInput,
    (n, m): (usize, usize),
    (regions, legs): (&[Region], Option<&LegScratch>),
    world: &WorldShapes,
    rows: &mut Rows,
) {
    let md = input.model;
    for (k, region) in regions.iter().enumerate() {
        let coef = md.u_z.row(k);
        let mut constant = Vec2::new(
            (md.s_z.row(k) * input.state_x)[0],
            (md.s_z.row(k) * input.state_y)[0],
        );
        let leg = legs.map_or(&LegTerm::ZERO, |l| &l.cop[k + 1]);
        if legs.is_some() {
            constant += leg.constant_m;
        }
        let tick = input.sample_ticks[k];
        let polygon = shape_polygon(lmpc, world, region.shape);
        region_rows(
            n,
            m,
            &coef,
            constant,
            leg.vars(),
            (region, polygon),
            (RowKind::Cop, tick),
            rows,
        );
    }
}

/// The CoP between two samples in different supports: inside the hull of both.
///
/// The thesis constrains the CoP at the samples only (2.58); inside single support the margin
/// covers the path between two samples, but where the CoP moves from one foot to the next it
/// could cut across the outside of their hull. Under a constant jerk `u` over an interval of
/// length `tau` the CoP `z = c - (h/g) c''` is a cubic, whose Bezier control points are
/// `P0 = z_s`, `P1 = z_s + (tau/3) z'_s`, `P2 = z_e - (tau/3) z'_e` and `P3 = z_e`, with
/// `z' = c' - (h/g) u`; the curve lies in the hull of its control points. `P0` and `P3` are
/// constrained at the samples, to the start region `A` and the end region `B`. `P1` is kept
/// in the blend `(2/3) A + (1/3) B` and `P2` in `(1/3) A + (2/3) B` (Minkowski sums, which lie
/// in the hull of `A` and `B` and hold the points a third and two thirds of the way along a
/// straight transfer). With the footsteps as variables both stay linear: a point of
/// `w A' + (1 - w) B'`, where `A' = A + p_A`, is `q` with `q - w p_A - (1 - w) p_B` in the
/// fixed polygon `w A + (1 - w) B`.
///
/// With the three-mass model the CoP is `z = c - (h_w/g) c'' + κ Σ f''` (3.44), and the foot
/// accelerations are cubics on each interval (one quintic (3.33) covers it: lift-off and
/// touchdown fall on samples), so `z` is still a cubic there: the same control points hold
/// with the leg terms of `z` and `z'` added. They are written for every interval in which a
/// foot swings, in one support as well (`A = B`), since a QP that sees the CoP only at the
/// samples learns to swing the foot hard between them: re-aiming a landing shortly before
/// touchdown gives foot accelerations of order `Δp / T^2` that move the CoP by centimetres
/// between two samples, the peaks of footnote 3.
fn transfer_rows(
    lmpc: &Lmpc,
    input: &LmpcInput,
    (n, m): (usize, usize),
    (region_now, regions, legs): (&Region, &[Region], Option<&LegScratch>),
    world: &WorldShapes,
    scratch: &mut TransferScratch,
    rows: &mut Rows,
) {
    let md = input.model;
    let row_of = |mat: &DMatrix<f64>, k: usize, state: &AxisState| (mat.row(k) * state)[0];
    for i in 0..n {
        let start = if i == 0 { region_now } else { &regions[i - 1] };
        let end = &regions[i];
        // While a foot swings, the three-mass CoP moves with its acceleration between the
        // samples too (footnote 3 of 3.7.4): its path is kept inside the support as well.
        let swinging = legs.is_some_and(|l| l.moves(i));
        if start.anchor == end.anchor && start.shape == end.shape && !swinging {
            continue;
        }
        let tau = md.sample_time_s(i) - if i == 0 { 0.0 } else { md.sample_time_s(i - 1) };
        let tick = input.sample_ticks[i];
        let pair = [
            (start, shape_polygon(lmpc, world, start.shape)),
            (end, shape_polygon(lmpc, world, end.shape)),
        ];
        // The ratio c^z/(c̈^z + g) of (3.5) at the start and the end of the interval (h/g
        // under chapter 2's constant height). Under a height profile the CoP between the
        // samples is no longer exactly a cubic; the control points take each end's ratio
        // and leave out its rate (a term `ratio' c''`), as the thesis constrains the CoP at
        // the samples only (2.58).
        let (h_start, h_end) = (md.cop_ratio_s2[i], md.cop_ratio_s2[i + 1]);
        let coef = &mut scratch.coef;
        // P1 = z_s + (tau/3) v_s - (tau h / 3g) u_i.
        let constant = if i == 0 {
            let p1 = |s: &AxisState| s[0] - h_start * s[2] + tau / 3.0 * s[1];
            coef.fill(0.0);
            Vec2::new(p1(&input.state_x), p1(&input.state_y))
        } else {
            for j in 0..n {
                coef[j] = md.u_z[(i - 1, j)] + tau / 3.0 * md.u_v[(i - 1, j)];
            }
            let p1 =
                |s: &AxisState| row_of(&md.s_z, i - 1, s) + tau / 3.0 * row_of(&md.s_v, i - 1, s);
            Vec2::new(p1(&input.state_x), p1(&input.state_y))
        };
        coef[i] -= tau * h_start / 3.0;
        // The leg terms of P1 (point i is the start of interval i).
        let leg = legs.map_or(LegTerm::ZERO, |l| {
            LegTerm::combine(&l.cop[i], 1.0, &l.rate_after[i], tau / 3.0)
        });
        let constant = if legs.is_some() {
            constant + leg.constant_m
        } else {
            constant
        };
        blend_rows(
            (n, m),
            (constant, leg.vars()),
            pair,
            2.0 / 3.0,
            (RowKind::TransferStart, tick),
            scratch,
            rows,
        );
        // P2 = z_e - (tau/3) v_e + (tau h / 3g) u_i.
        let coef = &mut scratch.coef;
        for j in 0..n {
            coef[j] = md.u_z[(i, j)] - tau / 3.0 * md.u_v[(i, j)];
        }
        coef[i] += tau * h_end / 3.0;
        let p2 = |s: &AxisState| row_of(&md.s_z, i, s) - tau / 3.0 * row_of(&md.s_v, i, s);
        let constant = Vec2::new(p2(&input.state_x), p2(&input.state_y));
        let leg = legs.map_or(LegTerm::ZERO, |l| {
            LegTerm::combine(&l.cop[i + 1], 1.0, &l.rate_before[i + 1], -tau / 3.0)
        });
        let constant = if legs.is_some() {
            constant + leg.constant_m
        } else {
            constant
        };
        blend_rows(
            (n, m),
            (constant, leg.vars()),
            pair,
            1.0 / 3.0,
            (RowKind::TransferEnd, tick),
            scratch,
            rows,
        );
    }
}

/// Storage of [`transfer_rows`]: a control point's row over the jerks, and the blended
/// polygons, kept from one replan to the next.
#[derive(Debug, Clone)]
pub(super) struct TransferScratch {
    coef: DVector<f64>,
    blends: BlendCache,
}

impl TransferScratch {
    /// Room for a horizon of `horizon` samples and blends of polygons of up to 8 vertices.
    pub(super) fn new(horizon: usize) -> Self {
        Self {
            coef: DVector::zeros(horizon),
            blends: BlendCache::new(8),
        }
    }
}

/// Rows keeping `point = [coef . jerk_x + c_x, coef . jerk_y + c_y] + Σ_j l_j P_j` (`coef` in
/// `scratch`, `(j, l_j)` in `leg_vars`) inside `w A + (1 - w) B` for the regions `(A, B)` of
/// `pair`, each at its anchor.
fn blend_rows(
    (n, m): (usize, usize),
    (constant, leg_vars): (Vec2, &[(usize, f64)]),
    pair: [(&Region, &ConvexPolygon); 2],
    w: f64,
    (kind, tick): (RowKind, u64),
    scratch: &mut TransferScratch,
    rows: &mut Rows,
) {
    let TransferScratch { coef, blends } = scratch;
    let [(a, pa), (b, pb)] = pair;
    let term = |region: &Region, polygon, weight| Weighted {
        polygon,
        yaw_rad: region.anchor.yaw_rad,
        weight,
    };
    // Both polygons have positive area, so their blend does: this never skips.
    let Some(polygon) = blends.blend([term(a, pa, w), term(b, pb, 1.0 - w)]) else {
        return;
    };
    let block = n + m;
    let offset = w * a.anchor.offset_m + (1.0 - w) * b.anchor.offset_m;
    for (edge, h) in polygon.half_planes().enumerate() {
        let normal = h.normal;
        let rhs = h.offset - normal.dot(&constant) + normal.dot(&offset);
        let row = rows.push(rhs, row_key(kind, tick, edge));
        for (i, c) in coef.rows(0, n).iter().enumerate() {
            row[i] = c * normal.x;
            row[block + i] = c * normal.y;
        }
        for (anchor, weight) in [(&a.anchor, w), (&b.anchor, 1.0 - w)] {
            if let Some(j) = anchor.var {
                row[n + j] -= weight * normal.x;
                row[block + n + j] -= weight * normal.y;
            }
        }
        for &(j, l) in leg_vars {
            row[n + j] += l * normal.x;
            row[block + n + j] += l * normal.y;
        }
    }
}

/// Each optimized footstep inside the kinematic polygon of the foot before it (2.62).
fn step_rows(
    lmpc: &Lmpc,
    input: &LmpcInput,
    steps: &[ResolvedAnchor],
    n: usize,
    m: usize,
    rows: &mut Rows,
) {
    let block = n + m;
    for (j, step) in input.gait.steps.iter().enumerate() {
        let Some(var) = steps[j].var.filter(|_| !step.aligned_stop) else {
            continue;
        };
        let previous = Lmpc::resolve(input, step.previous, steps);
        let polygon = lmpc.step_polygon(step.foot.other());
        for (edge, h) in polygon.half_planes().enumerate() {
            let normal = rotate(h.normal, previous.yaw_rad);
            let row = rows.push(
                h.offset + normal.dot(&previous.offset_m),
                row_key(RowKind::Step, step.land_tick, edge),
            );
            row[n + var] += normal.x;
            row[block + n + var] += normal.y;
            if let Some(p) = previous.var {
                row[n + p] -= normal.x;
                row[block + n + p] -= normal.y;
            }
        }
    }
}

/// The CoM within reach of the legs at the ends of every single support ((3.8)-(3.9)): at each
/// touchdown inside the landing foot's polyhedron (3.8), at each lift-off inside the polyhedron
/// of the foot lifting (3.9), its previous landing or its pose now. These are the instants a
/// leg is stretched most: the leading leg as it lands, the trailing one as it leaves. The
/// thesis writes them at the last and the first sample of the single support; its lift-off and
/// touchdown fall on samples, the support changes, so the rows sit there. A face is
/// `n . R(yaw)' (c - p) <= b` in the foot's frame; with the CoM height `h` above the flat
/// ground fixed before the QP (chapter 2's constant height, or the height profile's `c^z` at
/// the row's sample under chapter 3's (3.16)), the vertical part moves to the bound:
/// `R(yaw) n_xy . (c - p) <= b - n_z h`, linear in the jerks and the footstep variables. With
/// toes, a lift-off's polyhedron moves with the lifted heel's ankle (3.13), [`super::toes`].
fn reachability_rows(
    lmpc: &Lmpc,
    input: &LmpcInput,
    polyhedra: &[Vec<super::ReachabilityFace>; 2],
    steps: &[ResolvedAnchor],
    (n, m): (usize, usize),
    rows: &mut Rows,
) {
    let ticks = input.sample_ticks;
    for (j, step) in input.gait.steps.iter().enumerate() {
        let faces = &polyhedra[step.foot.index()];
        // Touchdown: the last sample at or before it, if the horizon reaches it.
        if let Some(k) = ticks.iter().rposition(|&t| t <= step.land_tick)
            && ticks.last().is_some_and(|&t| t >= step.land_tick)
        {
            let landing = steps[j];
            let key = (RowKind::ReachTouchdown, step.land_tick);
            com_in_polyhedron(lmpc, input, (n, m), (k, None), &landing, faces, key, rows);
        }
        // Lift-off, if still to come.
        let toes = lmpc.toes.as_ref();
        let Some(row) = lift_off_row(input, step.foot, step.lift_tick, toes.is_some()) else {
            continue;
        };
        let before = input.gait.steps[..j]
            .iter()
            .rposition(|s| s.foot == step.foot)
            .map_or(Anchor::Known(step.foot), Anchor::Step);
        let trailing = Lmpc::resolve(input, before, steps);
        let (sample, kind) = match (row, toes) {
            (LiftOffRow::Toe { k, toe }, Some(toes)) => {
                ((k, Some((toe, toes))), RowKind::ToeLiftOff)
            }
            (LiftOffRow::Plain { k } | LiftOffRow::Toe { k, .. }, _) => {
                ((k, None), RowKind::ReachLiftOff)
            }
        };
        let key = (kind, step.lift_tick);
        com_in_polyhedron(lmpc, input, (n, m), sample, &trailing, faces, key, rows);
    }
}

/// The rows `R(yaw) n_xy . (c_k - p) <= b - n_z h_k` of every face for the CoM at sample
/// `k` (at the height `h_k` of the profile there, else the constant one) and the foot at
/// `foot`. With a toe sample `(k', toes)` the polyhedron moves by the ankle's motion `g phi`
/// (3.13), `phi = K (z^x - p_T^x)` (3.12) of the CoP `z` at `k'` in the foot's frame: the face
/// row gains `- s e . (z_k' - p)` with `s = K (n . g)` and `e` the foot's forward axis, and
/// `s p_T^x` leaves the bound.
#[allow(clippy::too_many_arguments)]
fn com_in_polyhedron(
    lmpc: &Lmpc,
    input: &LmpcInput,
    (n, m): (usize, usize),
    (k, toe): (usize, Option<(usize, &LmpcToes)>),
    foot: &ResolvedAnchor,
    faces: &[super::ReachabilityFace],
    (kind, tick): (RowKind, u64),
    rows: &mut Rows,
) {
    let block = n + m;
    let md = input.model;
    let free = Vec2::new(
        (md.s_p.row(k) * input.state_x)[0],
        (md.s_p.row(k) * input.state_y)[0],
    );
    let height_m = input
        .sample_com_heights_m
        .get(k)
        .copied()
        .unwrap_or(lmpc.com_height_m);
    let forward = rotate(Vec2::x(), foot.yaw_rad);
    for (edge, face) in faces.iter().enumerate() {
        let normal = rotate(face.normal_xy, foot.yaw_rad);
        let mut rhs = face.offset_m - face.normal_z * height_m - normal.dot(&free)
            + normal.dot(&foot.offset_m);
        // The toe term: `-s e . z_k'` on the jerks, `+s e` on the foot, the rest in the bound.
        let toe_term = toe.map(|(k_toe, toes)| {
            let t = &toes.toes;
            let [g_x, g_z] = t.ankle_gradient_m_per_rad;
            let s = t.stiffness_rad_per_m * (face.normal_xy.x * g_x + face.normal_z * g_z);
            let free_cop = Vec2::new(
                (md.s_z.row(k_toe) * input.state_x)[0],
                (md.s_z.row(k_toe) * input.state_y)[0],
            );
            rhs += s * forward.dot(&free_cop) - s * forward.dot(&foot.offset_m) - s * t.joint_x_m;
            (k_toe, s * forward)
        });
        let row = rows.push(rhs, row_key(kind, tick, edge));
        for i in 0..n {
            let c = md.u_p[(k, i)];
            row[i] = c * normal.x;
            row[block + i] = c * normal.y;
        }
        let mut foot_coefficient = -normal;
        if let Some((k_toe, se)) = toe_term {
            for i in 0..n {
                let c = md.u_z[(k_toe, i)];
                row[i] -= c * se.x;
                row[block + i] -= c * se.y;
            }
            foot_coefficient += se;
        }
        if let Some(v) = foot.var {
            row[n + v] += foot_coefficient.x;
            row[block + n + v] += foot_coefficient.y;
        }
    }
}

/// The first footstep within reach of the swing foot's maximum speed (2.25), as an octagon
/// inscribed in the disc of radius `v_max * time_to_land`.
fn swing_speed_rows(
    input: &LmpcInput,
    steps: &[ResolvedAnchor],
    n: usize,
    m: usize,
    v_max: f64,
    swing: super::SwingInAir,
    rows: &mut Rows,
) {
    let Some(first) = steps.first() else {
        return;
    };
    let Some(var) = first.var else {
        return;
    };
    let block = n + m;
    let land_tick = input.gait.steps.first().map_or(0, |s| s.land_tick);
    let radius = v_max * swing.time_to_land_s.max(0.0);
    let apothem = radius * (std::f64::consts::PI / 8.0).cos();
    for i in 0..8 {
        let angle = i as f64 * std::f64::consts::PI / 4.0;
        let normal = Vec2::new(angle.cos(), angle.sin());
        let row = rows.push(
            apothem + normal.dot(&swing.position_m) - normal.dot(&first.offset_m),
            row_key(RowKind::SwingSpeed, land_tick, i),
        );
        row[n + var] = normal.x;
        row[block + n + var] = normal.y;
    }
}

/// The capture point at the end of the horizon inside the last support region (2.6); `coef`
/// holds its row over the jerks.
#[allow(clippy::too_many_arguments)]
fn capture_point_rows(
    lmpc: &Lmpc,
    input: &LmpcInput,
    n: usize,
    m: usize,
    regions: &[Region],
    world: &WorldShapes,
    coef: &mut DVector<f64>,
    rows: &mut Rows,
) {
    let Some(region) = regions.last() else {
        return;
    };
    let md = input.model;
    // omega = sqrt(g/h) (2.6), or sqrt((c̈^z + g)/c^z) at the last sample under a height
    // profile (3.5).
    let omega = input
        .terminal_com_z
        .map_or((GRAVITY_M_S2 / lmpc.com_height_m).sqrt(), |z| {
            z.omega2_s2().sqrt()
        });
    let k = n - 1;
    for i in 0..n {
        coef[i] = md.u_p[(k, i)] + md.u_v[(k, i)] / omega;
    }
    // The capture point of the free motion: (S_p + S_v / omega) c, row k.
    let free = |state: &AxisState| {
        (0..3)
            .map(|i| (md.s_p[(k, i)] + md.s_v[(k, i)] / omega) * state[i])
            .sum::<f64>()
    };
    let constant = Vec2::new(free(&input.state_x), free(&input.state_y));
    let tick = input.sample_ticks[k];
    let polygon = shape_polygon(lmpc, world, region.shape);
    region_rows(
        n,
        m,
        coef,
        constant,
        &[],
        (region, polygon),
        (RowKind::CapturePoint, tick),
        rows,
    );
}
