//! Cost (2.47), (2.54)-(2.56) and constraints (2.25), (2.6), (2.61), (2.62) of the LMPC as a
//! dense [`QpProblem`]. The variable vector is `u = [jerk_x (N), P_x (m), jerk_y (N), P_y (m)]`
//! (2.53); the Hessian is block diagonal with the same block `Q'` for x and y (2.54).

use nalgebra::{DMatrix, DVector, Dyn, Matrix, RowDVector, Storage, U1};

use super::{Lmpc, LmpcInput, Region, ResolvedAnchor};
use crate::geometry::{Vec2, rotate};
use crate::model::GRAVITY_M_S2;
use crate::qp::{QpProblem, RowKey};

/// Builds the QP.
pub(super) fn problem(
    lmpc: &Lmpc,
    input: &LmpcInput,
    steps: &[ResolvedAnchor],
    m: usize,
    regions: &[Region],
) -> QpProblem {
    let n = input.model.horizon;
    let block = n + m;
    let (q_block, q_x, q_y) = cost(lmpc, input, m, regions);
    let mut hessian = DMatrix::zeros(2 * block, 2 * block);
    hessian.view_mut((0, 0), (block, block)).copy_from(&q_block);
    hessian
        .view_mut((block, block), (block, block))
        .copy_from(&q_block);
    let mut gradient = DVector::zeros(2 * block);
    gradient.rows_mut(0, block).copy_from(&q_x);
    gradient.rows_mut(block, block).copy_from(&q_y);

    // At most 8 edges per sample region, 8 per step polygon, 16 optional rows.
    let mut rows = Rows::with_capacity(2 * block, 8 * regions.len() + 8 * steps.len() + 16);
    cop_rows(input, n, m, regions, &mut rows);
    step_rows(lmpc, input, steps, n, m, &mut rows);
    if let (Some(v_max), Some(swing)) = (lmpc.swing_speed_max_m_s, input.swing) {
        swing_speed_rows(input, steps, n, m, v_max, swing, &mut rows);
    }
    if lmpc.terminal_capture_point {
        capture_point_rows(lmpc, input, n, m, regions, &mut rows);
    }
    let (constraint_rows, upper, row_keys) = rows.finish();
    QpProblem {
        hessian,
        gradient,
        constraint_rows,
        upper,
        row_keys,
    }
}

/// Selection matrix V-bar (2.51): 1 where sample k's anchor is footstep variable j.
fn selection(regions: &[Region], m: usize) -> DMatrix<f64> {
    let mut v = DMatrix::zeros(regions.len(), m);
    for (k, r) in regions.iter().enumerate() {
        if let Some(j) = r.anchor.var {
            v[(k, j)] = 1.0;
        }
    }
    v
}

/// Returns `Q'` (2.55) and the linear terms for x and y (2.56).
fn cost(
    lmpc: &Lmpc,
    input: &LmpcInput,
    m: usize,
    regions: &[Region],
) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
    let md = input.model;
    let n = md.horizon;
    let w = input.weights;
    let block = n + m;
    let mut q_block = DMatrix::zeros(block, block);
    let mut lin = [DVector::zeros(block), DVector::zeros(block)];
    let states = [input.state_x, input.state_y];
    let vref: [DVector<f64>; 2] = [
        DVector::from_iterator(n, input.velocity_ref.iter().map(|v| v.x)),
        DVector::from_iterator(n, input.velocity_ref.iter().map(|v| v.y)),
    ];

    // Instantaneous velocity (2.26).
    if w.velocity != 0.0 {
        let mut jj = q_block.view_mut((0, 0), (n, n));
        jj += md.u_v.transpose() * &md.u_v * w.velocity;
        for axis in 0..2 {
            let r = &md.s_v * states[axis] - &vref[axis];
            let mut l = lin[axis].rows_mut(0, n);
            l += md.u_v.transpose() * r * w.velocity;
        }
    }
    // Jerk (2.27).
    for i in 0..n {
        q_block[(i, i)] += w.jerk;
    }
    // CoP centring (2.28): residual = [U_z, -V] u + (S_z c - offset - reference), weighted
    // per sample (more while standing, see `CostWeights::standing_cop_centering`).
    let sample_weight = |r: &Region| {
        if r.standing {
            w.cop_centering.max(w.standing_cop_centering)
        } else {
            w.cop_centering
        }
    };
    if regions.iter().any(|r| sample_weight(r) != 0.0) {
        let v = selection(regions, m);
        let mut g = DMatrix::zeros(n, block);
        g.view_mut((0, 0), (n, n)).copy_from(&md.u_z);
        g.view_mut((0, n), (n, m)).copy_from(&(-&v));
        let weights = DVector::from_iterator(n, regions.iter().map(sample_weight));
        let wg = DMatrix::from_diagonal(&weights) * &g;
        q_block += g.transpose() * &wg;
        for axis in 0..2 {
            let mut c = &md.s_z * states[axis];
            for (k, r) in regions.iter().enumerate() {
                let reference = r.anchor.offset_m + rotate(r.reference_local_m, r.anchor.yaw_rad);
                c[k] -= reference[axis];
            }
            lin[axis] += wg.transpose() * c;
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
            let mut g = RowDVector::zeros(block);
            g.columns_mut(0, n).copy_from(&(md.u_p.row(end - 1) / dt));
            if start > 0 {
                let mut head = g.columns_mut(0, n);
                head -= md.u_p.row(start - 1) / dt;
            }
            q_block += g.transpose() * &g * w.mean_velocity;
            for axis in 0..2 {
                let c_end = (md.s_p.row(end - 1) * states[axis])[0];
                let c_start = if start == 0 {
                    states[axis][0]
                } else {
                    (md.s_p.row(start - 1) * states[axis])[0]
                };
                let r = (c_end - c_start) / dt - vref[axis][end - 1];
                lin[axis] += g.transpose() * (r * w.mean_velocity);
            }
        }
    }
    let [q_x, q_y] = lin;
    (q_block, q_x, q_y)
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
}

/// The identity of a row across replans: its kind, the absolute tick it belongs to (the
/// sample's tick, or the step's touchdown tick) and the edge index. Rows of the same sample or
/// step keep their key while the horizon recedes, which is what the solver's warm start needs.
fn row_key(kind: RowKind, tick: u64, edge: usize) -> RowKey {
    (tick << 10) | ((kind as u64) << 6) | (edge as u64 & 0x3f)
}

/// Accumulates inequality rows `a u <= b` and their keys.
struct Rows {
    width: usize,
    coefficients: Vec<f64>,
    upper: Vec<f64>,
    keys: Vec<RowKey>,
}

impl Rows {
    /// Room for `rows` rows of `width` (more grow the buffers).
    fn with_capacity(width: usize, rows: usize) -> Self {
        Self {
            width,
            coefficients: Vec::with_capacity(width * rows),
            upper: Vec::with_capacity(rows),
            keys: Vec::with_capacity(rows),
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

    fn finish(self) -> (DMatrix<f64>, DVector<f64>, Vec<RowKey>) {
        let count = self.upper.len();
        (
            // Row-major A is column-major A': no transposition.
            DMatrix::from_vec(self.width, count, self.coefficients),
            DVector::from_vec(self.upper),
            self.keys,
        )
    }
}

/// Writes `normal . (point - anchor) <= offset` for every edge of `region` (2.61), where
/// `point = [coef . jerk_x + c_x, coef . jerk_y + c_y]` and the normals are rotated by the
/// anchor's yaw.
fn region_rows<C: Storage<f64, U1, Dyn>>(
    n: usize,
    m: usize,
    coef: &Matrix<f64, U1, Dyn, C>,
    constant: Vec2,
    region: &Region,
    (kind, tick): (RowKind, u64),
    rows: &mut Rows,
) {
    let block = n + m;
    let anchor = &region.anchor;
    for (edge, h) in region.polygon.half_planes().enumerate() {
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
    }
}

/// CoP inside the support region at every sample (2.58)-(2.61).
fn cop_rows(input: &LmpcInput, n: usize, m: usize, regions: &[Region], rows: &mut Rows) {
    let md = input.model;
    for (k, region) in regions.iter().enumerate() {
        let coef = md.u_z.row(k);
        let constant = Vec2::new(
            (md.s_z.row(k) * input.state_x)[0],
            (md.s_z.row(k) * input.state_y)[0],
        );
        let tick = input.sample_ticks[k];
        region_rows(n, m, &coef, constant, region, (RowKind::Cop, tick), rows);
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

/// The capture point at the end of the horizon inside the last support region (2.6).
fn capture_point_rows(
    lmpc: &Lmpc,
    input: &LmpcInput,
    n: usize,
    m: usize,
    regions: &[Region],
    rows: &mut Rows,
) {
    let Some(region) = regions.last() else {
        return;
    };
    let md = input.model;
    let omega = (GRAVITY_M_S2 / lmpc.com_height_m).sqrt();
    let k = n - 1;
    let coef = md.u_p.row(k) + md.u_v.row(k) / omega;
    let s = md.s_p.row(k) + md.s_v.row(k) / omega;
    let constant = Vec2::new((&s * input.state_x)[0], (&s * input.state_y)[0]);
    let tick = input.sample_ticks[k];
    region_rows(
        n,
        m,
        &coef,
        constant,
        region,
        (RowKind::CapturePoint, tick),
        rows,
    );
}
