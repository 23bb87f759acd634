//! The three-point-mass LMPC (App. C, (3.28)-(3.44)) inside the controller: with massless legs
//! its QPs are the point-mass QPs exactly; with HRP-2's legs the CoP its rows constrain and its
//! cost centres is the CoP formula (3.28) evaluated on the waist and feet of the plan, to 1e-9.

use nalgebra::DVector;

use super::*;
use crate::lmpc::anchor_position;
use crate::model::AxisState;
use crate::qp::SolverKind;
use crate::swing::Quintic;
use crate::three_mass::ThreeMass;

fn hrp2() -> Robot {
    Robot::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../robots/hrp2.toml"
    )))
    .expect("robot loads")
}

fn three_mass(robot: &Robot, leg_mass_kg: f64, leg_height_m: f64) -> Robot {
    let mut r = robot.clone();
    r.model = CopModel::ThreeMass(ThreeMass {
        waist_mass_kg: robot.mass_kg - 2.0 * leg_mass_kg,
        leg_mass_kg,
        leg_height_m,
    });
    r
}

/// The HRP-2 robot file's three-mass model (its default masses from the URDF).
fn hrp2_three_mass() -> Robot {
    let robot = hrp2();
    let mut file = crate::robot::RobotFile::read(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../robots/hrp2.toml"
    )))
    .expect("reads");
    file.model.kind = crate::robot::ModelKind::ThreeMass;
    let r = file.resolve().expect("resolves");
    assert_ne!(r.model, robot.model);
    r
}

/// Walks `ctrl` on its own plan (0.3 m/s from 0.5 s, stop at 3 s), replanning at every tick,
/// and calls `each(ctrl, tick, com)` after every replan.
fn walk(
    robot: &Robot,
    ctrl: &mut WalkingController,
    ticks: u64,
    mut each: impl FnMut(&WalkingController, u64, LipmState),
) {
    let (variables, rows) = lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    for tick in 0..ticks {
        ctrl.advance(tick);
        let com = ctrl.reference(tick).com;
        let command = if (100..600).contains(&tick) {
            TrunkVelocity {
                vx_m_s: 0.3,
                ..TrunkVelocity::default()
            }
        } else {
            TrunkVelocity::default()
        };
        ctrl.replan(tick, com, command, solver.as_mut())
            .unwrap_or_else(|e| panic!("tick {tick}: {e}"));
        each(ctrl, tick, com);
    }
}

#[test]
fn massless_legs_give_the_point_mass_qp_exactly() {
    let robot = hrp2();
    let massless = three_mass(&robot, 0.0, 0.2);
    let (com, l, r) = initial_configuration(&robot);
    let mut point = WalkingController::new(&robot, robot.weights, com, l, r);
    let mut three = WalkingController::new(&massless, robot.weights, com, l, r);
    let mut problems = Vec::new();
    walk(&robot, &mut point, 900, |c, tick, _| {
        problems.push((c.qp.problem.clone(), c.reference(tick).cop_m));
    });
    let mut compared = 0;
    walk(&massless, &mut three, 900, |c, tick, _| {
        let (p, cop) = &problems[tick as usize];
        let q = &c.qp.problem;
        assert_eq!(q.hessian, p.hessian, "tick {tick}: Hessian");
        assert_eq!(q.gradient, p.gradient, "tick {tick}: gradient");
        assert_eq!(q.constraint_rows, p.constraint_rows, "tick {tick}: rows");
        assert_eq!(q.upper, p.upper, "tick {tick}: bounds");
        assert_eq!(q.row_keys, p.row_keys, "tick {tick}: keys");
        assert_eq!(c.reference(tick).cop_m, *cop, "tick {tick}: reference CoP");
        compared += 1;
    });
    assert_eq!(compared, 900);
}

/// The CoP (3.28) at every sample of the QP of `ctrl`'s last replan (at `tick` from `com`) for
/// the variables `u`: the CoM from the jerks, the feet along their swing polynomials
/// (3.33)-(3.42) to the landings of `u`, the waist `(M c - m_l (f_l + f_r)) / m_w`.
fn formula_cop(ctrl: &WalkingController, tick: u64, com: LipmState, u: &DVector<f64>) -> Vec<Vec2> {
    let CopModel::ThreeMass(masses) = ctrl.cop_model else {
        panic!("three-mass controller expected");
    };
    let qp = &ctrl.qp;
    let (n, m) = (qp.horizon, qp.step_vars);
    let dt = ctrl.tick_s;
    let buf = &ctrl.buffers;
    let first_ticks = buf.sample_ticks[0] - tick;
    let steps: Vec<Vec2> = qp
        .step_anchors
        .iter()
        .map(|a| anchor_position(a, u, n, m))
        .collect();
    // Swing segments: (foot, start tick, land tick, x and y quintics); rest positions.
    let mut segments = Vec::new();
    let mut last = [ctrl.feet[0].position_m, ctrl.feet[1].position_m];
    let mut rests: Vec<(Foot, u64, Vec2)> =
        vec![(Foot::Left, 0, last[0]), (Foot::Right, 0, last[1])];
    for (j, step) in buf.gait.steps.iter().enumerate() {
        let f = step.foot.index();
        let target = steps[j];
        match ctrl.swing.filter(|_| j == 0 && step.lift_tick <= tick) {
            Some(sw) => {
                let t = (tick - sw.start_tick) as f64 * dt;
                let d = (step.land_tick - tick) as f64 * dt;
                let (x0, vx, ax) = sw.x.eval(t);
                let (y0, vy, ay) = sw.y.eval(t);
                segments.push((
                    step.foot,
                    tick,
                    step.land_tick,
                    Quintic::to_rest(x0, vx, ax, target.x, d),
                    Quintic::to_rest(y0, vy, ay, target.y, d),
                ));
            }
            None => {
                let d = (step.land_tick - step.lift_tick) as f64 * dt;
                segments.push((
                    step.foot,
                    step.lift_tick,
                    step.land_tick,
                    Quintic::to_rest(last[f].x, 0.0, 0.0, target.x, d),
                    Quintic::to_rest(last[f].y, 0.0, 0.0, target.y, d),
                ));
            }
        }
        last[f] = target;
        rests.push((step.foot, step.land_tick, target));
    }
    let foot_at = |foot: Foot, s: u64| -> (Vec2, Vec2) {
        for (f, start, land, qx, qy) in &segments {
            if *f == foot && *start <= s && s <= *land {
                let t = (s - start) as f64 * dt;
                let (x, _, ax) = qx.eval(t);
                let (y, _, ay) = qy.eval(t);
                return (Vec2::new(x, y), Vec2::new(ax, ay));
            }
        }
        let p = rests
            .iter()
            .rev()
            .find(|(f, since, _)| *f == foot && *since <= s)
            .map_or(Vec2::zeros(), |r| r.2);
        (p, Vec2::zeros())
    };
    let h_w = masses.waist_height_m(ctrl.com_height_m);
    let (mw, ml, total) = (masses.waist_mass_kg, masses.leg_mass_kg, masses.mass_kg());
    let mut state = com;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let len = if k == 0 {
            first_ticks
        } else {
            ctrl.ticks.per_sample
        } as f64
            * dt;
        state = LipmState {
            x: integrate(&state.x, u[k], len),
            y: integrate(&state.y, u[n + m + k], len),
        };
        let s = buf.sample_ticks[k];
        let (pl, al) = foot_at(Foot::Left, s);
        let (pr, ar) = foot_at(Foot::Right, s);
        let axis = |c: &AxisState, i: usize| {
            let waist = AxisState::new(
                (total * c[0] - ml * (pl[i] + pr[i])) / mw,
                0.0,
                (total * c[2] - ml * (al[i] + ar[i])) / mw,
            );
            masses.cop_of_masses(&waist, h_w, [(pl[i], al[i]), (pr[i], ar[i])])
        };
        out.push(Vec2::new(axis(&state.x, 0), axis(&state.y, 1)));
    }
    out
}

#[test]
fn the_rows_constrain_the_three_mass_cop_of_the_plan() {
    let robot = hrp2_three_mass();
    let (com, l, r) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com, l, r);
    let (mut worst, mut checked, mut in_air) = (0.0f64, 0usize, 0usize);
    let mut largest_leg_term = 0.0f64;
    walk(&robot, &mut ctrl, 900, |c, tick, com| {
        let qp = &c.qp;
        let u = qp.solution();
        let z = formula_cop(c, tick, com, u);
        let (n, m) = (qp.horizon, qp.step_vars);
        // The CoP rows come first: the edges of each sample's region, in order.
        let mut row = 0;
        for (k, region) in qp.regions.iter().enumerate() {
            let anchor = anchor_position(&region.anchor, u, n, m);
            for h in c.lmpc.region_polygon(qp, region).half_planes() {
                let normal = crate::geometry::rotate(h.normal, region.anchor.yaw_rad);
                let lhs = qp.problem.constraint_rows.column(row).dot(u) - qp.problem.upper[row];
                let expected = normal.dot(&(z[k] - anchor)) - h.offset;
                worst = worst.max((lhs - expected).abs());
                row += 1;
                checked += 1;
            }
            // How far the three masses' CoP is from the point mass's on this plan.
            let s = c.plan.boundaries[k + 1];
            let point = Vec2::new(cop(&s.x, c.com_height_m), cop(&s.y, c.com_height_m));
            largest_leg_term = largest_leg_term.max((z[k] - point).norm());
        }
        in_air += usize::from(c.swinging_foot().is_some());
    });
    assert!(
        checked > 50_000 && in_air > 300,
        "{checked} rows, {in_air} in the air"
    );
    eprintln!(
        "rows vs (3.28): {worst:e} over {checked} rows; leg term up to {largest_leg_term:.4} m"
    );
    assert!(worst < 1e-9, "rows vs (3.28): {worst:e}");
    // The legs matter: the test is not the point mass's.
    assert!(largest_leg_term > 5e-3, "leg term {largest_leg_term}");
}

#[test]
fn the_cop_centring_cost_is_that_of_the_three_mass_cop() {
    let robot = hrp2_three_mass();
    let (com, l, r) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com, l, r);
    let mut snapshots = Vec::new();
    walk(&robot, &mut ctrl, 700, |c, tick, com| {
        if tick % 37 == 0 && tick > 150 {
            snapshots.push((c.clone(), tick, com));
        }
    });
    // Only the centring term and the jerk: J(u) = 1/2 sum_k w |z_k(u) - r_k|^2 + 1/2 a |jerk|^2.
    let weights = CostWeights {
        velocity: 0.0,
        jerk: 1e-3,
        cop_centering: 1.0,
        mean_velocity: 0.0,
        standing_cop_centering: 1.0,
    };
    let mut seed = 7u64;
    let mut random = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut compared = 0;
    for (mut c, tick, com) in snapshots {
        c.weights = weights;
        let first_ticks = c.buffers.sample_ticks[0] - tick;
        c.build_qp(tick, first_ticks, com, true);
        let qp = &c.qp;
        let (n, m) = (qp.horizon, qp.step_vars);
        let refs: Vec<Vec2> = qp
            .regions
            .iter()
            .map(|r| {
                r.anchor.offset_m + crate::geometry::rotate(r.reference_local_m, r.anchor.yaw_rad)
            })
            .collect();
        let cost = |u: &DVector<f64>| {
            let z = formula_cop(&c, tick, com, u);
            let mut j = 0.0;
            for k in 0..n {
                let var =
                    |a: &crate::lmpc::ResolvedAnchor| anchor_position(a, u, n, m) - a.offset_m;
                // The reference moves with its anchor's variable.
                let reference = refs[k] + var(&qp.regions[k].anchor);
                j += 0.5 * (z[k] - reference).norm_squared();
                j += 0.5 * weights.jerk * (u[k] * u[k] + u[n + m + k] * u[n + m + k]);
            }
            j
        };
        let quadratic =
            |u: &DVector<f64>| 0.5 * u.dot(&(&qp.problem.hessian * u)) + qp.problem.gradient.dot(u);
        let size = qp.problem.num_variables();
        let u1 = DVector::from_fn(size, |_, _| random());
        let u2 = DVector::from_fn(size, |_, _| random());
        let (dq, dj) = (quadratic(&u1) - quadratic(&u2), cost(&u1) - cost(&u2));
        assert!(
            (dq - dj).abs() < 1e-9 * (1.0 + dj.abs()),
            "tick {tick}: QP cost difference {dq} vs (3.28) {dj}"
        );
        compared += 1;
    }
    assert!(compared >= 10, "{compared}");
}
