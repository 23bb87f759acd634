//! The LMPC in closed loop with the simulated LIPM: physics and behaviour on the shipped
//! scenarios (thesis Section 2.3.1 and its variants, rotation, start-stop) and on scenarios
//! written here.

use crate::common::*;
use walkgen::qp::ClarabelSolver;
use walkgen::robot::Foot;
use walkgen::sim::run;

const DT: f64 = 0.005;

fn push_ticks(s: &walkgen::sim::Scenario) -> Vec<usize> {
    s.push
        .iter()
        .map(|p| (p.t_s / DT).round() as usize)
        .collect()
}

fn check_all(name: &str) -> walkgen::sim::SimResult {
    let (scenario, robot, r) = run_shipped(name);
    assert!(
        r.qp_failures.is_empty(),
        "{name}: QP failures {:?}",
        r.qp_failures
    );
    check_cop(&robot, &r, 20);
    check_dynamics(&robot, &r, &push_ticks(&scenario));
    check_feet(&robot, &r);
    check_ends_standing(&robot, &r);
    r
}

#[test]
fn thesis_scenario_tracks_forward_speed_absorbs_the_push_and_stops() {
    let r = check_all("thesis-2.3.1.toml");
    // Steady forward speed over whole steps (three steps each), before and after the
    // sideways phase.
    for (t0, t1) in [(3.2, 5.6), (13.6, 16.0)] {
        let v = mean_velocity(&r, DT, t0, t1);
        assert!(
            (v.x - 0.3).abs() < 0.05 * 0.3,
            "forward speed {} over [{t0}, {t1}]",
            v.x
        );
    }
    // The push to the left at 2.4 s (start of a single support on the left leg) is absorbed
    // without a QP failure (checked above): the lateral drift stays bounded and the robot is
    // back on its forward course within three steps.
    let drift = r
        .rows
        .iter()
        .filter(|row| row.t_s > 2.4 && row.t_s < 6.0)
        .map(|row| row.com_m[1].abs())
        .fold(0.0, f64::max);
    assert!(drift < 0.1, "lateral drift {drift}");
    let (_, _, no_push) = run_text(
        &std::fs::read_to_string(root().join("scenarios/thesis-2.3.1.toml"))
            .unwrap()
            .split("[[push]]")
            .next()
            .unwrap()
            .replace("robot = \"robots/hrp2.toml\"", ""),
    );
    let pushed_y = row_at(&r, DT, 2.45).com_vel_m_s[1];
    let nominal_y = row_at(&no_push, DT, 2.45).com_vel_m_s[1];
    assert!(
        pushed_y > nominal_y + 0.05,
        "the push acted: {pushed_y} vs {nominal_y}"
    );
    assert!(r.footsteps.len() >= 22);
}

#[test]
fn sideways_walk_is_slower_with_instantaneous_velocity_than_with_mean_velocity() {
    let (_, _, inst) = run_shipped("fig-2.4-cop-centering.toml");
    let mean = check_all("fig-2.5-mean-velocity.toml");
    // Whole steps of the sideways phase (command -0.2 m/s from 6 s to 12 s).
    let v_inst = mean_velocity(&inst, DT, 7.2, 12.0).y;
    let v_mean = mean_velocity(&mean, DT, 7.2, 12.0).y;
    // With the instantaneous cost the mean lateral speed falls well short of the reference.
    assert!(
        v_inst < 0.0 && v_inst > -0.2 * 0.6,
        "instantaneous: {v_inst}"
    );
    // The step polygon caps a sideways walk at (0.40 - 0.20) / 1.6 = 0.125 m/s; the mean
    // velocity term reaches that cap.
    let cap = (0.40 - 0.20) / 1.6;
    assert!(v_mean < -0.9 * cap, "mean velocity: {v_mean}");
    assert!(v_mean < v_inst - 0.03);
}

#[test]
fn weight_variants_of_figs_2_2_and_2_3_stay_feasible() {
    check_all("fig-2.2-velocity-only.toml");
    check_all("fig-2.3-jerk.toml");
}

#[test]
fn rotation_turns_the_feet_and_trunk_within_limits() {
    let r = check_all("rotation.toml");
    let last = r.rows.last().unwrap();
    // 10 s at 0.1 rad/s commanded, with ramps: about one radian.
    assert!(last.trunk_yaw_rad > 0.7, "turned {}", last.trunk_yaw_rad);
    assert!((last.left.yaw_rad - last.trunk_yaw_rad).abs() < 0.1);
}

#[test]
fn toes_apart_may_open_wider_and_the_robot_turns_faster() {
    // With jrl-walkgen's 5 degrees both ways (set in the robot), turning is capped at 10
    // degrees per two 0.8 s steps (0.109 rad/s). Allowing the toes to open by 20 degrees
    // lifts the cap to 25 degrees per two steps, 0.27 rad/s; a 0.25 rad/s command is then
    // followed, the landings alternating toes apart and toes together. (The robot file's
    // default, the collision-free angles, allows more: `turning.rs`.)
    let text = r#"
duration_s = 16.0
[[command]]
t_s = 0.8
vx = 0.1
wz = 0.25
[[command]]
t_s = 11.0
"#;
    let turned = |opening_deg: Option<f64>| {
        let path = root().join("scenarios").join("inline.toml");
        let scenario = walkgen::sim::Scenario::parse(text, &path).expect("scenario parses");
        let mut robot = walkgen::robot::Robot::load(&root().join("robots/hrp2.toml")).unwrap();
        robot.max_feet_angle_rad = 5f64.to_radians();
        robot.max_feet_opening_rad = opening_deg.unwrap_or(5.0).to_radians();
        let r = run(
            &scenario,
            &robot,
            scenario.build_solver(&robot).as_mut(),
            &mut |_, _| {},
        );
        assert!(r.qp_failures.is_empty(), "{:?}", r.qp_failures);
        check_cop(&robot, &r, 20);
        check_feet(&robot, &r);
        check_ends_standing(&robot, &r);
        let widest = r
            .rows
            .iter()
            .map(|row| row.left.yaw_rad - row.right.yaw_rad)
            .fold(f64::NEG_INFINITY, f64::max);
        (
            row_at(&r, DT, 11.0).trunk_yaw_rad - row_at(&r, DT, 4.0).trunk_yaw_rad,
            widest,
        )
    };
    let (symmetric, widest_symmetric) = turned(None);
    let (open, widest_open) = turned(Some(20.0));
    println!("turned over 7 s: {symmetric:.3} rad (5/5 deg), {open:.3} rad (5/20 deg)");
    assert!(
        symmetric / 7.0 < 0.115,
        "symmetric rate {}",
        symmetric / 7.0
    );
    assert!(open / 7.0 > 0.2, "open rate {}", open / 7.0);
    assert!(widest_symmetric <= 5f64.to_radians() + 1e-9);
    assert!(
        widest_open > 10f64.to_radians(),
        "toes opened {widest_open} rad"
    );
}

#[test]
fn start_stop_stands_between_walks() {
    let r = check_all("start-stop.toml");
    let standing = row_at(&r, DT, 8.5);
    assert_eq!(standing.support, walkgen::sim::record::SupportLabel::Double);
    // The lateral sway of the stop decays over a few seconds (CoP centring while standing).
    assert!(standing.com_vel_m_s[0].hypot(standing.com_vel_m_s[1]) < 1e-2);
    let v = mean_velocity(&r, DT, 11.0, 14.0);
    // The instantaneous-velocity cost reaches only a fraction of a sideways reference.
    assert!(v.y > 0.01, "sideways walk to the left: {}", v.y);
}

#[test]
fn unseen_scenario_backwards_diagonal_with_pushes() {
    let text = r#"
duration_s = 14.0
[[command]]
t_s = 0.5
vx = -0.15
vy = 0.05
wz = -0.05
[[command]]
t_s = 9.0
[[push]]
t_s = 3.2
dvx = -0.1
dvy = -0.1
[[push]]
t_s = 6.0
dvx = 0.12
"#;
    let (scenario, robot, r) = run_text(text);
    assert!(r.qp_failures.is_empty(), "{:?}", r.qp_failures);
    check_cop(&robot, &r, 20);
    check_dynamics(&robot, &r, &push_ticks(&scenario));
    check_feet(&robot, &r);
    check_ends_standing(&robot, &r);
    let last = r.rows.last().unwrap();
    assert!(last.com_m[0] < -0.3, "walked backwards: {}", last.com_m[0]);
}

#[test]
fn double_support_cop_path_stays_inside_the_shrunk_hull() {
    // An unseen walk (random commands and a push) on which the CoP, constrained at the samples
    // only, cut 0.3 mm across the outside of the shrunk hull of both soles during a double
    // support (at 6.42 s). The control-point rows between supports keep the whole path inside;
    // `check_cop` checks the hull at every 5 ms row.
    let text = r#"
duration_s = 16.0
[[command]]
t_s = 4.06
vx = 0.170
vy = -0.079
[[command]]
t_s = 6.07
vx = -0.086
vy = 0.073
[[command]]
t_s = 7.83
vx = 0.252
vy = 0.092
[[command]]
t_s = 10.62
vx = 0.167
vy = 0.146
[[command]]
t_s = 12.5
[[push]]
t_s = 6.2
dvx = 0.003
dvy = -0.066
"#;
    let (scenario, robot, r) = run_text(text);
    assert!(r.qp_failures.is_empty(), "{:?}", r.qp_failures);
    check_cop(&robot, &r, 20);
    check_dynamics(&robot, &r, &push_ticks(&scenario));
    check_feet(&robot, &r);
    check_ends_standing(&robot, &r);
}

#[test]
fn a_stronger_thesis_push_is_taken_by_the_left_step_at_the_end_of_step_4() {
    // Section 2.3.1: pushed left at the start of a single support on the left leg, the robot
    // cannot move that leg, nor the right one further left than the smallest foot distance,
    // "so it is only at the end of step 4 that the left leg can be moved to the left". Up to
    // about 0.21 m/s the ankles absorb the push and no footstep moves; just below the fall
    // limit the left foot steps out at 3.9 s, as in the thesis. The band is narrow (the
    // capture point diverges by exp(0.7 omega) = 11 during the right single support), so
    // it is searched for rather than hard-coded; `scripts/push_envelope.py` bisects it.
    let base = std::fs::read_to_string(root().join("scenarios/thesis-2.3.1.toml"))
        .unwrap()
        .replace("robot = \"robots/hrp2.toml\"", "");
    let left_landing_y = |r: &walkgen::sim::SimResult| {
        r.footsteps
            .iter()
            .find(|f| f.foot == Foot::Left && (f.t_touchdown_s - 3.9).abs() < 1e-6)
            .map(|f| f.y_m)
    };
    let (_, _, calm) = run_text(&base.replace("dvy = 0.15", "dvy = 0.0"));
    let nominal_y = left_landing_y(&calm).expect("a left landing at 3.9 s");
    let pushed = |dvy: f64| run_text(&base.replace("dvy = 0.15", &format!("dvy = {dvy}")));
    // The shipped push is taken by the ankles.
    let (_, robot, shipped) = pushed(0.15);
    check_cop(&robot, &shipped, 20);
    let out = left_landing_y(&shipped).expect("a left landing at 3.9 s") - nominal_y;
    assert!(
        out.abs() < 1e-4,
        "the shipped push moved the step by {out} m"
    );
    // Bisect the fall limit to 1 mm/s; just below it the capture point is far beyond the left
    // sole at 3.9 s, so the left foot must step out.
    let (mut survives, mut falls) = (0.15, 0.4);
    assert!(
        pushed(falls).2.fell_at_s.is_some(),
        "0.4 m/s is beyond recovery"
    );
    while falls - survives > 1e-3 {
        let mid = 0.5 * (survives + falls);
        if pushed(mid).2.fell_at_s.is_some() {
            falls = mid;
        } else {
            survives = mid;
        }
    }
    let (_, robot, r) = pushed(survives);
    assert!(r.qp_failures.is_empty(), "{:?}", r.qp_failures);
    check_cop(&robot, &r, 20);
    check_feet(&robot, &r);
    let out = left_landing_y(&r).expect("a left landing at 3.9 s") - nominal_y;
    println!(
        "fall limit {survives:.4}-{falls:.4} m/s; at {survives:.4} the left step at 3.9 s is {out:.3} m further out"
    );
    assert!(out > 0.1, "the left step moved out by {out} m only");
}

#[test]
fn a_push_beyond_recovery_is_reported_as_a_fall_and_ends_the_run() {
    // 0.35 m/s to the left at 2.4 s, the start of a single support on the left leg: the right
    // foot cannot land left of the minimum foot distance and the left one moves again only at
    // 3.9 s, so no plan recovers (measured limit: about 0.215 m/s). The QP itself stays
    // feasible: the CoP rows alone can always be met.
    let text = std::fs::read_to_string(root().join("scenarios/thesis-2.3.1.toml"))
        .unwrap()
        .replace("dvy = 0.15", "dvy = 0.35")
        .replace("robot = \"robots/hrp2.toml\"", "");
    let (_, _, r) = run_text(&text);
    let fell = r.fell_at_s.expect("the robot falls");
    assert!(fell > 2.4 && fell < 4.0, "fell at {fell}");
    assert!(r.min_capture_margin_m < 0.0);
    // The run stops at the fall, before the pendulum runs away.
    let last = r.rows.last().unwrap();
    assert!((last.t_s - fell).abs() < 1e-9);
    assert!(last.com_m[1].abs() < 0.5, "{:?}", last.com_m);
}

#[test]
fn same_inputs_give_bit_identical_outputs() {
    let (scenario, robot, a) = run_shipped("thesis-2.3.1.toml");
    let b = run(
        &scenario,
        &robot,
        scenario.build_solver(&robot).as_mut(),
        &mut |_, _| {},
    );
    assert_eq!(a.rows.len(), b.rows.len());
    for (x, y) in a.rows.iter().zip(&b.rows) {
        let mut y = *y;
        y.solve_us = x.solve_us; // measured wall time, the only non-deterministic column
        assert_eq!(*x, y);
    }
    assert_eq!(a.footsteps, b.footsteps);
}

/// The default run (active set, replans every tick) against Clarabel at a 1e-13 gap, the
/// tightest at which it still converges on these QPs. Rotation (1.1e-6 m) and fig-2.5
/// (9e-6 m, N = 32, many degenerate active rows) differ by more: there Clarabel's points are
/// measurably off the optimum (`tests/physics/qp_equivalence.rs` finds the active set's
/// objective lower on those QPs), so they cannot serve as a 1e-6 reference.
#[test]
fn active_set_and_clarabel_runs_agree() {
    for name in ["thesis-2.3.1.toml", "start-stop.toml"] {
        let (mut scenario, robot, a) = run_shipped(name);
        assert_eq!(scenario.solver, walkgen::qp::SolverKind::ActiveSet);
        scenario.solver = walkgen::qp::SolverKind::Clarabel;
        let b = run(
            &scenario,
            &robot,
            &mut ClarabelSolver::with_tolerance(1e-13),
            &mut |_, _| {},
        );
        let mut worst: f64 = 0.0;
        let mut where_ = 0.0;
        for (x, y) in a.rows.iter().zip(&b.rows) {
            for (u, v) in [
                (x.com_m[0], y.com_m[0]),
                (x.com_m[1], y.com_m[1]),
                (x.cop_m[0], y.cop_m[0]),
                (x.cop_m[1], y.cop_m[1]),
                (x.left.x_m, y.left.x_m),
                (x.left.y_m, y.left.y_m),
                (x.right.x_m, y.right.x_m),
                (x.right.y_m, y.right.y_m),
            ] {
                if (u - v).abs() > worst {
                    where_ = x.t_s;
                }
                worst = worst.max((u - v).abs());
            }
        }
        println!("{name}: largest difference {worst:e} m at {where_} s");
        assert!(worst < 1e-6, "{name}: {worst:e}");
    }
}

#[test]
fn optional_constraints_keep_the_thesis_walk_feasible() {
    let (scenario, mut robot, plain) = run_shipped("thesis-2.3.1.toml");
    robot.constraints.terminal_capture_point = true;
    robot.constraints.swing_speed_max_m_s = Some(1.0);
    let r = run(
        &scenario,
        &robot,
        &mut ClarabelSolver::new(),
        &mut |_, _| {},
    );
    assert!(r.qp_failures.is_empty(), "{:?}", r.qp_failures);
    check_cop(&robot, &r, 20);
    check_feet(&robot, &r);
    // The swing-speed bound (2.25): each landing within reach of the foot at every replan.
    for w in r.rows.windows(2) {
        for (a, b) in [(w[0].left, w[1].left), (w[0].right, w[1].right)] {
            let speed = (b.x_m - a.x_m).hypot(b.y_m - a.y_m) / DT;
            assert!(speed < 3.0, "t = {}: foot speed {speed}", w[1].t_s);
        }
    }
    // The terminal capture point changes the plan.
    assert_ne!(plain.rows[600].com_m, r.rows[600].com_m);
}

#[test]
fn a_lateral_push_is_absorbed_by_stepping() {
    let (scenario, robot, r) = run_shipped("push.toml");
    assert!(r.qp_failures.is_empty(), "{:?}", r.qp_failures);
    // Between the push (3.05 s) and the next 100 ms replan the plan runs open loop from the
    // pushed state, so the CoP may use part of the safety margin, never more.
    assert!(
        r.min_cop_margin_m > -robot.cop_margin_m,
        "{}",
        r.min_cop_margin_m
    );
    check_dynamics(&robot, &r, &push_ticks(&scenario));
    check_feet(&robot, &r);
    check_ends_standing(&robot, &r);
    // The push (0.10 m/s to the left during right support) moves the next left step outwards
    // compared with the push-free walk, at once when replanning every tick.
    let responses = walkgen::sim::push_response::measure(&scenario, &robot);
    let every_sample = responses[0].every_sample;
    println!("{responses:?}");
    assert!(
        every_sample
            .first_footstep_change_s
            .is_some_and(|t| t <= 0.1)
    );
    assert!(every_sample.com_deviation_m < 0.5, "{every_sample:?}");
    let last = r.rows.last().unwrap();
    assert!(last.com_vel_m_s[1].abs() < 0.05);
    // The left foot, swinging when the push comes, lands well out to the left: the push is
    // taken by a step, not by the ankle alone.
    let (_, _, no_push) = run_text(
        &std::fs::read_to_string(root().join("scenarios/push.toml"))
            .unwrap()
            .split("[[push]]")
            .next()
            .unwrap()
            .replace("robot = \"robots/hrp2.toml\"", ""),
    );
    let landing_after = |run: &walkgen::sim::SimResult| {
        run.footsteps
            .iter()
            .find(|f| f.foot == Foot::Left && f.t_touchdown_s > 3.05)
            .map(|f| f.y_m)
            .expect("a left landing after the push")
    };
    let outward = landing_after(&r) - landing_after(&no_push);
    assert!(outward > 0.05, "the left step moved out by {outward} m");
}
