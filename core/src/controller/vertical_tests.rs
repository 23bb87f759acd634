//! The vertical CoM motion of chapter 3 inside the controller: with the flat profile the
//! controller is chapter 2's exactly; under a varying profile the CoP rows of every QP are
//! the time-variant LIPM (3.5) at the profile's height of each sample, every 5 ms reference
//! obeys `cop = com - c^z / (c̈^z + g) com_acc`, and the profile in the references is lowest
//! in double support, highest in single support and continuous from tick to tick.

use super::*;
use crate::gait::SupportPhase;
use crate::qp::SolverKind;
use crate::vertical::{VerticalFile, VerticalProfile};

fn hrp2() -> Robot {
    Robot::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../robots/hrp2.toml"
    )))
    .expect("robot loads")
}

/// HRP-2 with a profile between 0.80 m (redirection instants) and 0.85 m (mid single
/// support), redirected at 0.1 m/s: the largest speed of (3.16).
fn hrp2_vertical() -> Robot {
    let mut robot = hrp2();
    let ticks = GaitTicks::from_timing(&robot.timing).support_ticks();
    robot.vertical = VerticalFile {
        double_support_height_m: Some(0.80),
        single_support_height_m: Some(0.85),
        redirection_speed_m_s: Some(0.1),
    }
    .resolve(robot.com_height_m, &ticks, robot.timing.control_period_s)
    .expect("profile resolves");
    robot
}

/// Walks `ctrl` on its own plan (0.3 m/s from 0.5 s to 5 s, then a stop), replanning at every
/// tick; `each(ctrl, tick, com, before)` after every replan, `before` the vertical state at
/// `tick` under the plan in force before it.
fn walk_with_before(
    robot: &Robot,
    ctrl: &mut WalkingController,
    ticks: u64,
    mut each: impl FnMut(&WalkingController, u64, LipmState, VerticalState),
) {
    let (variables, rows) = lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    for tick in 0..ticks {
        ctrl.advance(tick);
        let com = ctrl.reference(tick).com;
        let before = ctrl.com_z(tick);
        let command = if (100..1000).contains(&tick) {
            TrunkVelocity {
                vx_m_s: 0.3,
                ..TrunkVelocity::default()
            }
        } else {
            TrunkVelocity::default()
        };
        ctrl.replan(tick, com, command, solver.as_mut())
            .unwrap_or_else(|e| panic!("tick {tick}: {e}"));
        each(ctrl, tick, com, before);
    }
}

/// [`walk_with_before`] without the state before the replan.
fn walk(
    robot: &Robot,
    ctrl: &mut WalkingController,
    ticks: u64,
    mut each: impl FnMut(&WalkingController, u64, LipmState),
) {
    walk_with_before(robot, ctrl, ticks, |c, tick, com, _| each(c, tick, com));
}

#[test]
fn the_flat_profile_is_chapter_2_bit_for_bit() {
    let robot = hrp2();
    assert!(robot.vertical.is_flat(robot.com_height_m));
    // The same profile written out in full, through the time-variant path's resolution.
    let ticks = GaitTicks::from_timing(&robot.timing).support_ticks();
    let explicit = VerticalFile {
        double_support_height_m: Some(robot.com_height_m),
        single_support_height_m: Some(robot.com_height_m),
        redirection_speed_m_s: Some(0.0),
    }
    .resolve(robot.com_height_m, &ticks, robot.timing.control_period_s)
    .unwrap();
    assert_eq!(explicit, VerticalProfile::flat(robot.com_height_m));
    let (com, l, r) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com, l, r);
    let h = robot.com_height_m;
    walk(&robot, &mut ctrl, 400, |c, tick, _| {
        let reference = c.reference(tick);
        assert_eq!(reference.com_z, VerticalState::at_rest(h));
        assert!(c.height_knots().is_empty());
        let p = Vec2::new(cop(&reference.com.x, h), cop(&reference.com.y, h));
        assert_eq!(reference.cop_m, p, "tick {tick}");
    });
}

#[test]
fn every_row_of_every_qp_is_the_time_variant_lipm_of_3_5() {
    let robot = hrp2_vertical();
    let (com, l, r) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com, l, r);
    let n = robot.timing.horizon_samples;
    let (mut lowest, mut highest) = (f64::INFINITY, 0.0_f64);
    let mut checked = 0;
    walk(&robot, &mut ctrl, 1600, |c, tick, com| {
        let model = c.buffers.ltv_model.as_ref().expect("time-variant");
        let plan = &c.plan;
        for k in 0..n {
            let sample_tick = c.buffers.sample_ticks[k];
            // The QP's CoP at sample k: S_z c + U_z jerks of the solution.
            let z = (model.s_z.row(k) * com.x)[0] + (model.u_z.row(k) * &plan.plan.jerk_x)[0];
            // The plan's CoM there, and the profile in force's height and acceleration.
            let state = plan.boundaries[k + 1];
            let vz = c.com_z(sample_tick);
            let ratio = vz.position_m / (vz.acceleration_m_s2 + GRAVITY_M_S2);
            let expected = state.x[0] - ratio * state.x[2];
            assert!(
                (z - expected).abs() < 1e-9,
                "tick {tick}, sample {k}: {z} vs {expected}"
            );
            lowest = lowest.min(ratio);
            highest = highest.max(ratio);
            checked += 1;
        }
    });
    assert_eq!(checked, 1600 * n);
    // The ratio really varied (h/g = 0.0830 for the flat 0.814 m).
    assert!(highest - lowest > 0.005, "{lowest} to {highest}");
}

#[test]
fn every_5_ms_reference_obeys_3_5_and_the_profile_is_lowest_in_double_support() {
    let robot = hrp2_vertical();
    let (com, l, r) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com, l, r);
    let dt = robot.timing.control_period_s;
    let mut previous: Option<VerticalState> = None;
    let (mut ds, mut ss) = ((f64::INFINITY, 0.0_f64), (f64::INFINITY, 0.0_f64));
    let mut refixed = 0;
    walk_with_before(&robot, &mut ctrl, 1600, |c, tick, _, before| {
        let reference = c.reference(tick);
        let z = reference.com_z;
        // Fixing the profile anew at this replan left the present where the plan before had
        // it (the start, at 0.5 s, is the one change of the gait's future that moves it: the
        // standing robot had no ramp before).
        if tick > 100 {
            assert!(
                (z.position_m - before.position_m).abs() < 1e-12
                    && (z.velocity_m_s - before.velocity_m_s).abs() < 1e-12
                    && (z.acceleration_m_s2 - before.acceleration_m_s2).abs() < 1e-9,
                "tick {tick}: {before:?} -> {z:?}"
            );
            refixed += 1;
        }
        let ratio = z.position_m / (z.acceleration_m_s2 + GRAVITY_M_S2);
        for (cop, s) in [
            (reference.cop_m.x, &reference.com.x),
            (reference.cop_m.y, &reference.com.y),
        ] {
            assert!((cop - (s[0] - ratio * s[2])).abs() < 1e-6, "tick {tick}");
        }
        // Continuous from tick to tick: the position moves as the integral of the velocity
        // over a tick (the corrected trapezoid rule, exact for cubics; the jerk jumps at the
        // redirection instants), the velocity and acceleration by bounded steps.
        if let Some(p) = previous {
            let dp = z.position_m - p.position_m;
            let da = z.acceleration_m_s2 - p.acceleration_m_s2;
            assert!(
                (dp - 0.5 * (z.velocity_m_s + p.velocity_m_s) * dt + da * dt * dt / 12.0).abs()
                    < 1e-6,
                "tick {tick}: {p:?} -> {z:?}"
            );
            assert!(
                (z.velocity_m_s - p.velocity_m_s).abs() < 10.0 * dt,
                "tick {tick}: {p:?} -> {z:?}"
            );
            // The steepest quintic, the settling after the final touchdown (0.1 m/s to rest
            // in 0.1 s), starts with a jerk of 360 m/s^3: 1.8 m/s^2 per tick.
            assert!(
                (z.acceleration_m_s2 - p.acceleration_m_s2).abs() < 2.5,
                "tick {tick}: {p:?} -> {z:?}"
            );
        }
        previous = Some(z);
        let walking = matches!(
            reference.phase,
            SupportPhase::Double { .. } | SupportPhase::Single { .. }
        );
        let band = match reference.phase {
            SupportPhase::Single { .. } => &mut ss,
            _ if walking => &mut ds,
            _ => return,
        };
        band.0 = band.0.min(z.position_m);
        band.1 = band.1.max(z.position_m);
    });
    assert_eq!(refixed, 1600 - 101);
    assert!(ds.0 < ss.0 && ds.1 <= ss.1, "DS {ds:?}, SS {ss:?}");
    assert!((ss.1 - 0.85).abs() < 1e-9, "{ss:?}");
    assert!(ds.0 < 0.80, "{ds:?}");
}

#[test]
fn a_stop_settles_at_rest_at_the_double_support_height() {
    let robot = hrp2_vertical();
    let (com, l, r) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com, l, r);
    let mut last = None;
    walk(&robot, &mut ctrl, 2000, |c, tick, _| {
        last = Some(c.reference(tick))
    });
    let last = last.unwrap();
    assert_eq!(last.phase, SupportPhase::Standing);
    assert_eq!(last.com_z, VerticalState::at_rest(0.80));
}
