use nalgebra::{DMatrix, DVector};

use super::*;
use crate::qp::ClarabelSolver;

fn qp(h: DMatrix<f64>, g: &[f64], a: DMatrix<f64>, b: &[f64]) -> QpProblem {
    let keys = (0..b.len() as u64).collect();
    QpProblem::new(
        h,
        DVector::from_row_slice(g),
        &a,
        DVector::from_row_slice(b),
        keys,
    )
}

fn solver() -> ActiveSetSolver {
    ActiveSetSolver::new(ActiveSetSettings {
        max_variables: 8,
        max_constraints: 16,
        cache_slots: 4,
        ..ActiveSetSettings::default()
    })
}

#[test]
fn projects_onto_a_half_plane() {
    // minimize (x0 - 1)^2 + (x1 - 2)^2 s.t. x0 + x1 <= 1: the projection (0, 1).
    let p = qp(
        DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 2.0]),
        &[-2.0, -4.0],
        DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        &[1.0],
    );
    let mut x = DVector::zeros(2);
    let r = solver().solve_into(&p, &mut x).unwrap();
    assert!((x[0]).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12, "{x}");
    assert!((r.objective - p.objective(&x)).abs() < 1e-12);
}

#[test]
fn drops_a_row_whose_multiplier_would_turn_negative() {
    // minimize |x - (2, 0)|^2 s.t. x1 <= 1, x0 + x1 <= 1, x0 - x1 <= 1: solution (1, 0), where
    // the first rows added in the most-violated order are not all active at the end.
    let p = qp(
        DMatrix::identity(2, 2) * 2.0,
        &[-4.0, 0.0],
        DMatrix::from_row_slice(3, 2, &[0.0, 1.0, 1.0, 1.0, 1.0, -1.0]),
        &[1.0, 1.0, 1.0],
    );
    let mut x = DVector::zeros(2);
    solver().solve_into(&p, &mut x).unwrap();
    assert!((x[0] - 1.0).abs() < 1e-12 && x[1].abs() < 1e-12, "{x}");
}

#[test]
fn reports_infeasibility() {
    let p = qp(
        DMatrix::identity(1, 1),
        &[0.0],
        DMatrix::from_row_slice(2, 1, &[1.0, -1.0]),
        &[-1.0, -1.0],
    );
    let err = solver().solve_into(&p, &mut DVector::zeros(1)).unwrap_err();
    assert!(matches!(err, QpError::Infeasible { .. }), "{err:?}");
}

#[test]
fn rejects_a_non_convex_hessian() {
    let p = qp(
        DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]),
        &[0.0, 0.0],
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
        &[1.0],
    );
    let err = solver().solve_into(&p, &mut DVector::zeros(2)).unwrap_err();
    assert!(
        matches!(err, QpError::NotConvex { pivot: 1, .. }),
        "{err:?}"
    );
}

#[test]
fn solves_a_semi_definite_problem_by_proximal_iterations() {
    // minimize (x0 - x1 - 1)^2 s.t. x1 >= 0.5, x0 <= 1: the optimum is x0 - x1 = 0.5 (value
    // 0.25) at x0 = 1, x1 = 0.5, the only point of the optimal set that is feasible.
    let p = qp(
        DMatrix::from_row_slice(2, 2, &[2.0, -2.0, -2.0, 2.0]),
        &[-2.0, 2.0],
        DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0]),
        &[-0.5, 1.0],
    );
    let mut x = DVector::zeros(2);
    let r = solver().solve_into(&p, &mut x).unwrap();
    assert!((r.objective + 1.0 - 0.25).abs() < 1e-9, "{}", r.objective);
    assert!(p.max_violation(&x) < 1e-9);
    assert!(
        (x[0] - 1.0).abs() < 1e-6 && (x[1] - 0.5).abs() < 1e-6,
        "{x}"
    );
}

/// A random strictly convex QP that is feasible (the rows hold at a random interior point).
fn random_qp(seed: u64, n: usize, m: usize) -> QpProblem {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let b_mat = DMatrix::from_fn(n, n, |_, _| next());
    let h = b_mat.transpose() * &b_mat + DMatrix::identity(n, n) * 0.1;
    let g: Vec<f64> = (0..n).map(|_| 10.0 * next()).collect();
    let a = DMatrix::from_fn(m, n, |_, _| next());
    let x_in = DVector::from_fn(n, |_, _| 0.2 * next());
    let slack: Vec<f64> = (0..m).map(|_| 0.5 * (next() + 1.0)).collect();
    let b: Vec<f64> = (0..m).map(|i| (a.row(i) * &x_in)[0] + slack[i]).collect();
    qp(h, &g, a, &b)
}

#[test]
fn agrees_with_clarabel_on_random_problems() {
    let mut ours = solver();
    let mut reference = ClarabelSolver::new();
    for seed in 0..200 {
        let p = random_qp(seed, 6, 12);
        let mut x = DVector::zeros(6);
        let mut x_ref = DVector::zeros(6);
        let r = ours.solve_into(&p, &mut x).unwrap();
        let r_ref = reference.solve(&p, &mut x_ref).unwrap();
        let rel = (r.objective - r_ref.objective).abs() / r_ref.objective.abs().max(1.0);
        assert!(
            rel < 1e-7,
            "seed {seed}: {} vs {}",
            r.objective,
            r_ref.objective
        );
        assert!(p.max_violation(&x) < 1e-9, "seed {seed}");
        // Clarabel stops at a 1e-8 gap, so its point is only close; ours is exact: never worse.
        assert!(r.objective <= r_ref.objective + 1e-9 * r_ref.objective.abs().max(1.0));
        assert!((&x - &x_ref).amax() < 1e-4, "seed {seed}");
    }
}

#[test]
fn warm_and_cold_starts_reach_the_same_point() {
    let mut warm = solver();
    let mut cold = ActiveSetSolver::new(ActiveSetSettings {
        warm_start: false,
        ..*warm.settings()
    });
    // A sequence of nearby problems, as in a receding horizon.
    let base = random_qp(7, 6, 12);
    for k in 0..50 {
        let mut p = base.clone();
        p.gradient[0] += 0.3 * (k as f64 * 0.37).sin();
        p.upper[3] += 0.1 * (k as f64 * 0.21).cos();
        let (mut xw, mut xc) = (DVector::zeros(6), DVector::zeros(6));
        let rw = warm.solve_into(&p, &mut xw).unwrap();
        cold.solve_into(&p, &mut xc).unwrap();
        assert!((&xw - &xc).amax() < 1e-10, "step {k}");
        if k > 0 {
            assert!(rw.warm_started);
        }
    }
    assert!(warm.stats().warm_starts >= 49);
    assert_eq!(warm.stats().cache_misses, 1);
}

#[test]
fn non_finite_data_is_refused_and_names_the_part() {
    let base = random_qp(3, 4, 6);
    for (part, poison) in [
        ("gradient", 0usize),
        ("upper", 1),
        ("constraints", 2),
        ("hessian", 3),
    ] {
        for bad in [f64::NAN, f64::INFINITY] {
            let mut p = base.clone();
            match poison {
                0 => p.gradient[2] = bad,
                1 => p.upper[5] = bad,
                2 => p.constraint_rows[(1, 3)] = bad,
                _ => p.hessian[(2, 2)] = bad,
            }
            let mut x = DVector::zeros(4);
            for err in [
                solver().solve_into(&p, &mut x).unwrap_err(),
                ClarabelSolver::new().solve(&p, &mut x).unwrap_err(),
            ] {
                assert_eq!(err, QpError::NonFinite { part }, "{part} = {bad}");
            }
        }
    }
}

/// A huge unconstrained minimum (curvature 1e-6 along x0) used to leave the orthogonal method's
/// point off its active row by eps times that size.
#[test]
fn active_rows_hold_to_the_tolerance_with_a_far_unconstrained_minimum() {
    let mut s = solver();
    for k in 0..200 {
        let k = f64::from(k);
        let p = qp(
            DMatrix::from_row_slice(2, 2, &[1e-6, 0.0, 0.0, 1.0]),
            &[50.0 + 0.37 * k, 1.0],
            DMatrix::from_row_slice(1, 2, &[-1.0, -0.3]),
            &[0.1 + 0.013 * k],
        );
        let mut x = DVector::zeros(2);
        s.solve_into(&p, &mut x).unwrap();
        assert!(
            p.max_violation(&x) <= 1e-9,
            "k = {k}: {}",
            p.max_violation(&x)
        );
    }
}

/// Two opposite rows forcing x0 = -0.1 with the same far unconstrained minimum: feasible.
#[test]
fn an_equality_from_two_opposite_rows_is_not_reported_infeasible() {
    let p = qp(
        DMatrix::from_row_slice(2, 2, &[1e-6, 0.0, 0.0, 1.0]),
        &[100.0, 0.0],
        DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 0.0]),
        &[-0.1, 0.1],
    );
    let mut x = DVector::zeros(2);
    solver().solve_into(&p, &mut x).unwrap();
    assert!((x[0] + 0.1).abs() < 1e-12 && x[1].abs() < 1e-12, "{x}");
}

/// Problems alternating between a wide and a tall shape grow the storage once per dimension,
/// not at every solve.
#[test]
fn storage_grows_to_the_largest_dimensions_once() {
    let mut s = ActiveSetSolver::new(ActiveSetSettings {
        max_variables: 4,
        max_constraints: 4,
        cache_slots: 4,
        ..ActiveSetSettings::default()
    });
    let (wide, tall) = (random_qp(1, 6, 2), random_qp(2, 3, 3));
    for _ in 0..5 {
        for p in [&wide, &tall] {
            let mut x = DVector::zeros(p.num_variables());
            s.solve_into(p, &mut x).unwrap();
        }
    }
    assert_eq!(s.stats().grown, 1);
}

/// The worst KKT residual of the last solve of `s`, which produced `x` for `p`.
fn kkt_worst(s: &ActiveSetSolver, p: &QpProblem, x: &DVector<f64>) -> f64 {
    let mut lambda = vec![0.0; p.num_constraints()];
    assert!(s.dual_solution(&mut lambda, &mut Vec::new()));
    crate::qp::kkt_certificate(p, x.as_slice(), &lambda).worst()
}

/// A box `lo <= x <= hi` on the chosen variables as rows with one non-zero each (the slacks
/// then see one column each), after the rows of `p`.
fn with_box(p: &QpProblem, vars: &[usize], lo: f64, hi: f64) -> QpProblem {
    let m = p.num_constraints();
    let mut a = p.constraints().resize_vertically(m + 2 * vars.len(), 0.0);
    let mut b: Vec<f64> = p.upper.iter().copied().collect();
    for (k, &j) in vars.iter().enumerate() {
        a[(m + 2 * k, j)] = 1.0;
        a[(m + 2 * k + 1, j)] = -1.0;
        b.extend([hi, -lo]);
    }
    qp(p.hessian.clone(), p.gradient.as_slice(), a, &b)
}

/// Bounds alone, on every variable of problems wide enough for several chunks and a tail, with
/// a gradient that pushes many of them active: KKT to rounding, Clarabel's objective.
#[test]
fn bounds_only_problems_satisfy_the_kkt_conditions() {
    let mut s = solver_for(20, 80);
    let all: Vec<usize> = (0..20).collect();
    for seed in 0..40 {
        let base = random_qp(100 + seed, 20, 0);
        let p = with_box(&base, &all, -0.3, 0.2);
        let mut x = DVector::zeros(20);
        let r = s.solve_into(&p, &mut x).unwrap();
        assert!(kkt_worst(&s, &p, &x) < 1e-12, "seed {seed}");
        assert!(
            r.iterations > 1,
            "seed {seed}: the column slacks were not used"
        );
        let mut x_ref = DVector::zeros(20);
        let r_ref = ClarabelSolver::new().solve(&p, &mut x_ref).unwrap();
        assert!(r.objective <= r_ref.objective + 1e-9 * r_ref.objective.abs().max(1.0));
    }
}

/// A bound and general rows on the same variable, and the same bound twice (once scaled, so
/// dependent on the first): KKT to rounding.
#[test]
fn a_bound_and_a_row_on_the_same_variable_satisfy_the_kkt_conditions() {
    let mut s = solver_for(20, 80);
    for seed in 0..40 {
        let base = random_qp(200 + seed, 20, 6);
        let mut p = with_box(&base, &[3, 12, 19], -0.05, 0.05);
        let m = p.num_constraints();
        // 2 x3 <= 0.1 (the bound again) and x3 + x12 <= 0.02.
        let mut a = p.constraints().resize_vertically(m + 2, 0.0);
        a[(m, 3)] = 2.0;
        a[(m + 1, 3)] = 1.0;
        a[(m + 1, 12)] = 1.0;
        let mut b: Vec<f64> = p.upper.iter().copied().collect();
        b.extend([0.1, 0.02]);
        p = qp(p.hessian.clone(), p.gradient.as_slice(), a, &b);
        let mut x = DVector::zeros(20);
        s.solve_into(&p, &mut x).unwrap();
        assert!(kkt_worst(&s, &p, &x) < 1e-12, "seed {seed}");
    }
}

/// Contradicting bounds on one variable (x5 <= -1 and x5 >= 1) among feasible rows.
#[test]
fn infeasible_bounds_are_reported() {
    let base = random_qp(300, 20, 6);
    let mut p = with_box(&base, &[5], 1.0, -1.0);
    assert_eq!(p.upper[p.num_constraints() - 2], -1.0);
    let err = solver_for(20, 80)
        .solve_into(&p, &mut DVector::zeros(20))
        .unwrap_err();
    assert!(matches!(err, QpError::Infeasible { .. }), "{err:?}");
    // The same with the bounds first.
    p = with_box(&random_qp(301, 20, 0), &[5], 1.0, -1.0);
    let err = solver_for(20, 80)
        .solve_into(&p, &mut DVector::zeros(20))
        .unwrap_err();
    assert!(matches!(err, QpError::Infeasible { .. }), "{err:?}");
}

/// A warm start that proves a QP infeasible is not retried cold, and the QP after it (the
/// replan made without the rows that made it infeasible) starts warm from the last solution.
#[test]
fn after_an_infeasible_qp_the_next_starts_warm_from_the_last_solution() {
    let base = random_qp(300, 20, 6);
    let mut s = solver_for(20, 80);
    let mut x = DVector::zeros(20);
    let first = s.solve_into(&base, &mut x).unwrap();
    assert!(!first.warm_started);
    let mut bad = with_box(&base, &[5], 1.0, -1.0);
    bad.row_keys = (0..bad.num_constraints() as u64).collect();
    let err = s.solve_into(&bad, &mut x).unwrap_err();
    assert!(matches!(err, QpError::Infeasible { .. }), "{err:?}");
    assert_eq!(s.stats().cold_retries, 0, "{:?}", s.stats());
    let (mut again, mut cold) = (DVector::zeros(20), DVector::zeros(20));
    let next = s.solve_into(&base, &mut again).unwrap();
    assert!(next.warm_started);
    assert!(
        next.iterations < first.iterations,
        "{next:?} after {first:?}"
    );
    solver_for(20, 80).solve_into(&base, &mut cold).unwrap();
    assert!((&again - &cold).amax() < 1e-10);
}

/// A receding sequence of box-constrained problems: the warm start takes the active bounds of
/// the previous solution, reaches the cold start's point, and satisfies the KKT conditions.
#[test]
fn warm_starts_with_bounds_active_reach_the_cold_point() {
    let mut warm = solver_for(20, 80);
    let mut cold = ActiveSetSolver::new(ActiveSetSettings {
        warm_start: false,
        ..*warm.settings()
    });
    let base = with_box(
        &random_qp(400, 20, 4),
        &(0..20).collect::<Vec<_>>(),
        -0.1,
        0.1,
    );
    for k in 0..30 {
        let mut p = base.clone();
        let t = f64::from(k);
        for j in 0..20 {
            p.gradient[j] += 2.0 * (0.3 * t + j as f64).sin();
        }
        let (mut xw, mut xc) = (DVector::zeros(20), DVector::zeros(20));
        let rw = warm.solve_into(&p, &mut xw).unwrap();
        cold.solve_into(&p, &mut xc).unwrap();
        assert!((&xw - &xc).amax() < 1e-10, "step {k}");
        assert!(kkt_worst(&warm, &p, &xw) < 1e-12, "step {k}");
        let (active, _) = warm.active_set().unwrap();
        assert!(active.len() > 3, "step {k}: {} active", active.len());
        if k > 0 {
            assert!(rw.warm_started, "step {k}");
        }
    }
}

fn solver_for(n: usize, m: usize) -> ActiveSetSolver {
    ActiveSetSolver::new(ActiveSetSettings {
        max_variables: n,
        max_constraints: m,
        cache_slots: 4,
        ..ActiveSetSettings::default()
    })
}
