//! The active-set solver against Clarabel on the QPs the LMPC really produces (every replan of
//! every shipped scenario, at every MPC sample and at every tick) and on random problems of the
//! same shape: same optimum, feasible, same first-sample CoP; infeasible problems reported.

use crate::common;

use nalgebra::{DMatrix, DVector};
use walkgen::model::LipmPreview;
use walkgen::qp::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSolver, FALLBACK_TOLERANCE, QpError, QpProblem,
    QpSolver, kkt_certificate,
};
use walkgen::robot::Robot;
use walkgen::sim::Scenario;
use walkgen::sim::qp_log::record_qps;

/// Tolerance of the reference Clarabel runs (tighter than its 1e-8 default).
const REFERENCE_TOLERANCE: f64 = 1e-11;

fn record(name: &str, every_tick: bool) -> (Robot, Vec<QpProblem>) {
    let path = common::root().join("scenarios").join(name);
    let mut scenario = Scenario::load(&path).expect("scenario loads");
    scenario.replan_every_tick = every_tick;
    let robot = Robot::load(&scenario.robot_path(&path, None)).expect("robot loads");
    let mut reference = ClarabelSolver::with_tolerance(REFERENCE_TOLERANCE);
    let problems = record_qps(&scenario, &robot, &mut reference);
    (robot, problems)
}

/// Worst differences over a QP sequence.
#[derive(Debug, Default)]
struct Worst {
    relative_objective: f64,
    violation: f64,
    first_cop_m: f64,
    count: usize,
    warm: usize,
    /// QPs whose reference could not be polished to an exact optimum.
    unpolished: usize,
    /// Of those, polished points dropped for lying above Clarabel's objective.
    polish_rejected: usize,
}

/// Solves every QP of `problems` in order with a warm-started and a cold active-set solver and
/// with the reference, and returns the worst differences.
fn compare(robot: &Robot, problems: &[QpProblem]) -> Worst {
    let horizon = robot.timing.horizon_samples;
    // |d CoP_1 / d jerk_0| is largest for a full first interval: a bound for shorter ones.
    let model = LipmPreview::new(
        robot.com_height_m,
        robot.timing.sample_period_s,
        horizon,
        robot.timing.sample_period_s,
    );
    let cop_per_jerk = model.u_z[(0, 0)].abs();
    let mut warm = ActiveSetSolver::new(ActiveSetSettings::default());
    let mut cold = ActiveSetSolver::new(ActiveSetSettings {
        warm_start: false,
        ..ActiveSetSettings::default()
    });
    let mut reference = ClarabelSolver::with_tolerance(REFERENCE_TOLERANCE);
    let mut worst = Worst::default();
    let (mut xw, mut xc, mut xr) = (DVector::zeros(0), DVector::zeros(0), DVector::zeros(0));
    for (k, qp) in problems.iter().enumerate() {
        let rw = warm
            .solve(qp, &mut xw)
            .unwrap_or_else(|e| panic!("QP {k}: {e}"));
        cold.solve(qp, &mut xc)
            .unwrap_or_else(|e| panic!("QP {k} cold: {e}"));
        let rr = reference.solve(qp, &mut xr).expect("reference solves");
        // A polished point above Clarabel's own objective is no optimum: its KKT system was
        // too ill-conditioned for the SVD (nearly parallel rows, such as the CoP rows between
        // two supports beside those of the samples), and it is not used as the reference.
        let raw_polish = polish(qp, &xr);
        let polished = raw_polish
            .clone()
            .filter(|p| qp.objective(p) <= rr.objective + 1e-10 * rr.objective.abs().max(1.0));
        worst.polish_rejected += usize::from(raw_polish.is_some() && polished.is_none());
        let exact_reference = polished.is_some();
        let rr_objective = match polished {
            Some(p) => {
                xr = p;
                qp.objective(&xr).min(rr.objective)
            }
            None => rr.objective,
        };
        let n = qp.num_variables();
        let steps = n / 2 - horizon;
        let y0 = horizon + steps;
        let rel = (rw.objective - rr_objective).abs() / rr_objective.abs().max(1e-6);
        let cop = cop_per_jerk * (xw[0] - xr[0]).abs().max((xw[y0] - xr[y0]).abs());
        let cop_cold = cop_per_jerk * (xw[0] - xc[0]).abs().max((xw[y0] - xc[y0]).abs());
        // The Gram path solves the face system through M M', which costs digits on nearly
        // dependent active rows: the warm and cold solutions agree to 1e-8 m, not to rounding.
        assert!(
            cop_cold < 1e-8,
            "QP {k}: warm and cold differ by {cop_cold} m"
        );
        worst.relative_objective = worst.relative_objective.max(rel);
        worst.violation = worst.violation.max(qp.max_violation(&xw));
        if exact_reference {
            worst.first_cop_m = worst.first_cop_m.max(cop);
        } else {
            // Clarabel's point could not be polished (a degenerate active set): its point is
            // only within its gap of the optimum, so only the objective is compared, and ours
            // must not be worse by more than 1e-8 (relative; the requirement is 1e-7).
            assert!(
                rw.objective <= rr_objective + 1e-8 * rr_objective.abs().max(1.0),
                "QP {k}: {} above the reference {}",
                rw.objective,
                rr_objective
            );
            worst.unpolished += 1;
        }
        worst.count += 1;
        worst.warm += usize::from(rw.warm_started);
    }
    worst
}

/// Clarabel stops at a small duality gap, which leaves its point off the optimum along the
/// flat jerk directions by more than 1e-6 m of CoP. The exact optimum is recovered from
/// Clarabel's active set (rows within 1e-7 of their bound): the KKT system of the problem with
/// those rows as equalities, solved by SVD. It is accepted when it is feasible and its
/// multipliers are non-negative, i.e. when it is the optimum; otherwise Clarabel's point stays.
fn polish(qp: &QpProblem, x: &DVector<f64>) -> Option<DVector<f64>> {
    [1e-7, 1e-6, 1e-5, 1e-4]
        .into_iter()
        .find_map(|near| polish_with(qp, x, near))
}

fn polish_with(qp: &QpProblem, x: &DVector<f64>, near: f64) -> Option<DVector<f64>> {
    let a = qp.constraints();
    let slack = &a * x - &qp.upper;
    // Near-active rows, keeping a linearly independent subset (Gram-Schmidt, most active
    // first) so that the multipliers are unique.
    let mut candidates: Vec<usize> = (0..qp.num_constraints())
        .filter(|&i| slack[i] > -near)
        .collect();
    candidates.sort_by(|&a, &b| slack[b].total_cmp(&slack[a]));
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let mut active = Vec::new();
    for i in candidates {
        let row = a.row(i).transpose();
        let mut v = row.clone();
        for e in &basis {
            v -= e * e.dot(&v);
        }
        if v.norm() > 1e-9 * row.norm() {
            basis.push(v.normalize());
            active.push(i);
        }
    }
    let n = qp.num_variables();
    // Rows that only looked active (negative multiplier) are dropped one at a time.
    for _ in 0..=active.len() {
        let q = active.len();
        let mut kkt = DMatrix::zeros(n + q, n + q);
        let mut rhs = DVector::zeros(n + q);
        kkt.view_mut((0, 0), (n, n)).copy_from(&qp.hessian);
        for (k, &i) in active.iter().enumerate() {
            for c in 0..n {
                kkt[(n + k, c)] = a[(i, c)];
                kkt[(c, n + k)] = a[(i, c)];
            }
            rhs[n + k] = qp.upper[i];
        }
        rhs.rows_mut(0, n).copy_from(&(-&qp.gradient));
        let svd = kkt.clone().svd(true, true);
        let mut sol = svd.solve(&rhs, 1e-12).ok()?;
        // Iterative refinement: the KKT matrix of nearly parallel active rows is
        // ill-conditioned, and one SVD solve leaves the point off along the flat jerk
        // directions (by 1e-2 of jerk, 1e-9 of objective, on the mean-velocity scenario).
        for _ in 0..3 {
            let residual = &rhs - &kkt * &sol;
            sol += svd.solve(&residual, 1e-12).ok()?;
        }
        let most_negative = (0..q).min_by(|&a, &b| sol[n + a].total_cmp(&sol[n + b]));
        match most_negative {
            Some(k) if sol[n + k] < -1e-9 => {
                active.remove(k);
            }
            _ => {
                let polished = sol.rows(0, n).into_owned();
                return (qp.max_violation(&polished) < 1e-9).then_some(polished);
            }
        }
    }
    None
}

fn check_scenario(name: &str, every_tick: bool) {
    let (robot, problems) = record(name, every_tick);
    let w = compare(&robot, &problems);
    println!("{name} (every tick: {every_tick}): {w:?}");
    assert!(w.count > 100, "{name}: only {} QPs", w.count);
    assert!(w.relative_objective < 1e-7, "{name}: {w:?}");
    assert!(w.violation < 1e-7, "{name}: {w:?}");
    assert!(w.first_cop_m < 1e-6, "{name}: {w:?}");
    // The CoP comparison must not be vacuous: most references are exact optima, and the
    // objective filter on the polish rarely acts.
    assert!(w.unpolished * 4 <= w.count * 3, "{name}: {w:?}");
    assert!(w.polish_rejected * 20 <= w.count, "{name}: {w:?}");
}

#[test]
fn same_optimum_on_every_shipped_scenario_replanned_every_sample() {
    for name in crate::common::shipped_scenarios() {
        check_scenario(&name, false);
    }
}

#[test]
fn same_optimum_on_the_thesis_scenario_replanned_every_tick() {
    check_scenario("thesis-2.3.1.toml", true);
}

/// A small deterministic generator (splitmix64), uniform in [-1, 1).
struct Random(u64);

impl Random {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

#[test]
fn same_optimum_on_random_feasible_problems_of_the_lmpc_shape() {
    // The real Hessians and constraint matrices of the thesis and rotation scenarios, with
    // random linear terms and random bounds that hold at a random point near the real optimum
    // (some with zero slack, so that degenerate active sets occur).
    let mut random = Random(2012);
    let mut problems = Vec::new();
    let mut robot = None;
    for name in ["thesis-2.3.1.toml", "rotation.toml"] {
        let (r, recorded) = record(name, false);
        robot = Some(r);
        let mut reference = ClarabelSolver::new();
        for base in recorded.iter().step_by(2) {
            let mut x = DVector::zeros(0);
            reference.solve(base, &mut x).expect("recorded QP solves");
            for _ in 0..10 {
                let mut qp = base.clone();
                let point = x.map(|v| v + 0.02 * random.next());
                let rows = qp.constraint_rows.tr_mul(&point);
                for i in 0..qp.num_constraints() {
                    let slack = 0.01 * (random.next() + 1.0);
                    qp.upper[i] = rows[i] + if random.next() > 0.8 { 0.0 } else { slack };
                }
                for v in qp.gradient.iter_mut() {
                    *v *= 1.0 + 0.5 * random.next();
                    *v += 0.01 * random.next();
                }
                problems.push(qp);
            }
        }
    }
    let robot = robot.expect("scenarios ran");
    let w = compare(&robot, &problems);
    println!("random: {w:?}");
    assert!(problems.len() >= 2000, "{} problems", problems.len());
    assert!(w.relative_objective < 1e-7, "{w:?}");
    assert!(w.violation < 1e-7, "{w:?}");
    assert!(w.first_cop_m < 1e-6, "{w:?}");
    assert!(w.unpolished * 4 <= w.count * 3, "{w:?}");
}

#[test]
fn infeasible_problems_are_reported_as_infeasible() {
    let (_, recorded) = record("thesis-2.3.1.toml", false);
    let mut active_set = ActiveSetSolver::new(ActiveSetSettings::default());
    let mut reference = ClarabelSolver::new();
    let mut checked = 0;
    for base in recorded.iter().step_by(10) {
        // A contradiction inside the real rows: the first row bounded below by more than its
        // own upper bound (`a x <= b` and `-a x <= -b - 0.01`).
        let mut qp = base.clone();
        let m = qp.num_constraints();
        let n = qp.num_variables();
        let mut rows = qp.constraint_rows.clone().insert_column(m, 0.0);
        for c in 0..n {
            rows[(c, m)] = -qp.constraint_rows[(c, 0)];
        }
        qp.constraint_rows = rows;
        qp.upper = qp.upper.clone().insert_row(m, -qp.upper[0] - 0.01);
        qp.row_keys.push(u64::MAX);
        let mut x = DVector::zeros(n);
        let ours = active_set.solve(&qp, &mut x).unwrap_err();
        let theirs = reference.solve(&qp, &mut x).unwrap_err();
        assert!(matches!(ours, QpError::Infeasible { .. }), "{ours:?}");
        assert!(matches!(theirs, QpError::Infeasible { .. }), "{theirs:?}");
        checked += 1;
    }
    assert!(checked > 10);
}

/// `qp` with row i and its bound scaled by `scale(i)`.
fn row_scaled(qp: &QpProblem, scale: impl Fn(usize) -> f64) -> QpProblem {
    let mut out = qp.clone();
    for i in 0..qp.num_constraints() {
        let s = scale(i);
        out.constraint_rows.column_mut(i).scale_mut(s);
        out.upper[i] *= s;
    }
    out
}

/// The badly scaled variants of the issue (jrl-walkgen writes "no bound" as +-1e8; rows of
/// mixed units) on the real QPs of the thesis scenario: the fallback (Clarabel at the
/// fallback's tolerance) solves every one the active-set solver solves, to the same objective,
/// with a certified point. Before its rows were
/// normalized, 30 of these 41 bounded QPs ended in `InsufficientProgress`.
#[test]
fn the_fallback_solves_the_badly_scaled_variants_the_fast_path_solves() {
    let (_, recorded) = record("thesis-2.3.1.toml", false);
    let mut random = Random(14);
    let mut checked = 0;
    for (k, base) in recorded.iter().enumerate().step_by(5) {
        let scales: Vec<f64> = (0..base.num_constraints())
            .map(|_| 10f64.powf(3.0 * random.next()))
            .collect();
        for (what, qp) in [
            ("plain", base.clone()),
            ("scaled rows", row_scaled(base, |i| scales[i])),
            ("bounds of 1e8", base.with_variable_bounds(1e8)),
        ] {
            let mut exact = ActiveSetSolver::new(ActiveSetSettings::default());
            let mut x_exact = DVector::zeros(0);
            let ours = exact
                .solve(&qp, &mut x_exact)
                .unwrap_or_else(|e| panic!("QP {k}, {what}: active set: {e}"));
            let mut fallback = ClarabelSolver::with_tolerance(FALLBACK_TOLERANCE);
            let mut x = DVector::zeros(0);
            let theirs = fallback
                .solve(&qp, &mut x)
                .unwrap_or_else(|e| panic!("QP {k}, {what}: fallback: {e}"));
            let rel = (theirs.objective - ours.objective).abs() / ours.objective.abs().max(1e-6);
            assert!(rel < 1e-9, "QP {k}, {what}: objective off by {rel:e}");
            let mut lambda = vec![0.0; qp.num_constraints()];
            assert!(fallback.dual_solution(&mut lambda, &mut Vec::new()));
            let c = kkt_certificate(&qp, x.as_slice(), &lambda);
            assert!(
                c.stationarity.max(c.primal_infeasibility) < 1e-9,
                "QP {k}, {what}: {c:?}"
            );
            // Along the flat jerk directions an interior point stops short of the optimum:
            // 1e-2 of jerk (m/s^3) at Clarabel's default tolerance, below 1e-2 here.
            let off = (&x - &x_exact).amax();
            assert!(off < 1e-2, "QP {k}, {what}: x off by {off:e}");
        }
        checked += 1;
    }
    assert!(checked > 30);
}

/// The fast path's acceptance test does not depend on the units of the rows: with every row
/// and its bound scaled (by 1000, by 1e-3, by random factors of 1e-3 to 1e3), the warm-started
/// solver takes the Gram path as often as on the QPs as assembled, reaches the same point, and
/// its certificate holds.
#[test]
fn row_scaling_keeps_the_fast_path_and_the_optimum() {
    let (_, recorded) = record("thesis-2.3.1.toml", true);
    let mut random = Random(1000);
    let factors: Vec<f64> = (0..256).map(|_| 10f64.powf(3.0 * random.next())).collect();
    let solve_all = |scale: &dyn Fn(usize) -> f64| {
        let mut solver = ActiveSetSolver::new(ActiveSetSettings::default());
        let mut x = DVector::zeros(0);
        let mut points = Vec::new();
        let mut worst: f64 = 0.0;
        for (k, base) in recorded.iter().enumerate() {
            let qp = row_scaled(base, scale);
            solver
                .solve(&qp, &mut x)
                .unwrap_or_else(|e| panic!("QP {k}: {e}"));
            let mut lambda = vec![0.0; qp.num_constraints()];
            assert!(solver.dual_solution(&mut lambda, &mut Vec::new()));
            worst = worst.max(kkt_certificate(&qp, x.as_slice(), &lambda).worst());
            points.push(x.clone());
        }
        (solver.stats().orthogonal, points, worst)
    };
    let (baseline, reference, certificate) = solve_all(&|_| 1.0);
    println!(
        "as assembled: {baseline} of {} to the orthogonal method, certificate {certificate:e}",
        recorded.len()
    );
    for (what, scale) in [
        ("x 1000", &(|_| 1000.0) as &dyn Fn(usize) -> f64),
        ("x 1e-3", &|_| 1e-3),
        ("random", &|i| factors[i % factors.len()]),
    ] {
        let (orthogonal, points, certificate) = solve_all(scale);
        let moved = points
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).amax() / b.amax().max(1.0))
            .fold(0.0_f64, f64::max);
        println!(
            "{what}: {orthogonal} to the orthogonal method, x moved {moved:e}, certificate {certificate:e}"
        );
        assert!(
            orthogonal <= baseline + recorded.len() as u64 / 100,
            "{what}: {orthogonal} solves left the fast path (as assembled: {baseline})"
        );
        // (within the tolerance of the acceptance test, along the flat jerk directions)
        assert!(moved < 5e-8, "{what}: x moved by {moved:e}");
        assert!(certificate < 1e-9, "{what}: certificate {certificate:e}");
    }
}

/// jrl-walkgen's form of the LMPC's QPs (every variable bounded by +-1e8, its "no bound"): the
/// active-set solver, cold and warm-started along the sequence, finds bit for bit the point it
/// finds without the bounds (they are never active, and are handled apart from the other rows);
/// with the jerks bounded tightly enough to bind (0.8 of the largest unbounded jerk, the
/// footsteps left at 1e8), the point is certified to 1e-9 and bounds are active, or the QP is
/// infeasible for Clarabel too (most are feasible).
#[test]
fn variable_bounds_of_the_peer_form_change_nothing_and_tight_ones_are_certified() {
    let (robot, recorded) = record("rotation.toml", false);
    let horizon = robot.timing.horizon_samples;
    for warm_start in [false, true] {
        let settings = ActiveSetSettings {
            warm_start,
            ..ActiveSetSettings::default()
        };
        let (mut plain, mut bounded, mut tight) = (
            ActiveSetSolver::new(settings),
            ActiveSetSolver::new(settings),
            ActiveSetSolver::new(settings),
        );
        let (mut active_bounds, mut certified) = (0, 0);
        for (k, qp) in recorded.iter().enumerate() {
            let (n, m) = (qp.num_variables(), qp.num_constraints());
            let mut x = DVector::zeros(n);
            plain.solve(qp, &mut x).unwrap();
            let mut x_bounded = DVector::zeros(n);
            bounded
                .solve(&qp.with_variable_bounds(1e8), &mut x_bounded)
                .unwrap();
            for j in 0..n {
                assert_eq!(
                    x[j].to_bits(),
                    x_bounded[j].to_bits(),
                    "QP {k} (warm {warm_start}): x[{j}] {} with the bounds, {} without",
                    x_bounded[j],
                    x[j]
                );
            }
            // u = [jerk_x (N), P_x, jerk_y (N), P_y] (2.53): the jerks bounded below their
            // unbounded optimum.
            let is_jerk = |j: usize| j < horizon || (n / 2..n / 2 + horizon).contains(&j);
            let largest_jerk = (0..n)
                .filter(|&j| is_jerk(j))
                .fold(0.0_f64, |a, j| a.max(x[j].abs()));
            let mut tight_qp = qp.with_variable_bounds(1e8);
            for j in (0..n).filter(|&j| is_jerk(j)) {
                tight_qp.upper[m + 2 * j] = 0.8 * largest_jerk;
                tight_qp.upper[m + 2 * j + 1] = 0.8 * largest_jerk;
            }
            let mut x_tight = DVector::zeros(n);
            match tight.solve(&tight_qp, &mut x_tight) {
                Ok(_) => certified += 1,
                Err(QpError::Infeasible { .. }) => {
                    // The jerks cannot be that small under the CoP rows: Clarabel agrees.
                    let theirs = ClarabelSolver::new()
                        .solve(&tight_qp, &mut DVector::zeros(n))
                        .unwrap_err();
                    assert!(
                        matches!(theirs, QpError::Infeasible { .. }),
                        "QP {k} (warm {warm_start}): infeasible for us, {theirs:?} for Clarabel"
                    );
                    continue;
                }
                Err(e) => panic!("QP {k} (warm {warm_start}), tight bounds: {e}"),
            }
            let mut lambda = vec![0.0; tight_qp.num_constraints()];
            let mut active = Vec::new();
            assert!(tight.dual_solution(&mut lambda, &mut active));
            let c = kkt_certificate(&tight_qp, x_tight.as_slice(), &lambda);
            assert!(
                c.worst() < 1e-9,
                "QP {k} (warm {warm_start}), tight bounds: {c:?}"
            );
            active_bounds += active.iter().filter(|&&row| row >= m).count();
        }
        assert!(
            2 * certified > recorded.len() && active_bounds > certified,
            "{certified} of {} QPs feasible with tight bounds, {active_bounds} active bounds",
            recorded.len()
        );
    }
}
