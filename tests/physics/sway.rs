//! The sway of the walk as the reference publishes it (thesis (2.67)-(2.70)): the mean CoM
//! velocity of the plan and the sway velocity around it. Checked against the trajectory the
//! controller actually walks (on its own model, replanning every tick): the mean is the
//! velocity of the walk over one sway period, the sway averages out over that period, and
//! sideways it is the walk's whole lateral motion.

use walkgen::controller::{Reference, TrunkVelocity, WalkingController, initial_configuration};
use walkgen::geometry::Vec2;
use walkgen::qp::SolverKind;
use walkgen::robot::Robot;

/// Forward command, m/s.
const FORWARD_M_S: f64 = 0.2;
/// The walk is steady from here (the start and its ramp are over), s.
const STEADY_FROM_S: f64 = 5.0;
/// Duration of the run, s.
const DURATION_S: f64 = 14.0;

fn hrp2() -> Robot {
    Robot::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml"))
        .expect("robot loads")
}

/// The references of a walk at `command` from 0.5 s, the CoM closed on the plan.
fn walk(robot: &Robot, command: TrunkVelocity) -> Vec<Reference> {
    let (com0, left0, right0) = initial_configuration(robot);
    let mut ctrl = WalkingController::new(robot, robot.weights, com0, left0, right0);
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let dt = robot.timing.control_period_s;
    let mut com = com0;
    let mut out = Vec::new();
    for tick in 0..=(DURATION_S / dt).round() as u64 {
        ctrl.advance(tick);
        let c = if tick as f64 * dt >= 0.5 {
            command
        } else {
            TrunkVelocity::default()
        };
        ctrl.replan(tick, com, c, solver.as_mut())
            .expect("the QP solves");
        let reference = ctrl.reference(tick + 1);
        com = reference.com;
        out.push(reference);
    }
    out
}

fn position(r: &Reference) -> Vec2 {
    Vec2::new(r.com.x[0], r.com.y[0])
}

fn velocity(r: &Reference) -> Vec2 {
    Vec2::new(r.com.x[1], r.com.y[1])
}

#[test]
fn the_mean_velocity_is_the_walks_velocity_over_one_sway_period_and_the_sway_averages_out() {
    let robot = hrp2();
    let t = &robot.timing;
    let dt = t.control_period_s;
    let period_ticks = (2.0 * (t.single_support_s + t.double_support_s) / dt).round() as usize;
    let refs = walk(
        &robot,
        TrunkVelocity {
            vx_m_s: FORWARD_M_S,
            ..TrunkVelocity::default()
        },
    );

    // Standing before the command: no motion in the plan, no sway.
    for r in &refs[..(0.4 / dt) as usize] {
        assert!(
            r.mean_velocity_m_s.norm() < 1e-3 && velocity(r).norm() < 1e-3,
            "standing, the mean {:?} and the velocity {:?} should be zero",
            r.mean_velocity_m_s,
            velocity(r)
        );
    }

    let steady = (STEADY_FROM_S / dt) as usize;
    let (mut worst_mean_m_s, mut sway_peak_y_m_s): (f64, f64) = (0.0, 0.0);
    for k in steady..refs.len() - period_ticks {
        // What the robot then walks over the next sway period, from the references.
        let walked =
            (position(&refs[k + period_ticks]) - position(&refs[k])) / (period_ticks as f64 * dt);
        worst_mean_m_s = worst_mean_m_s.max((refs[k].mean_velocity_m_s - walked).norm());
        if k % 40 == 0 {
            eprintln!(
                "{:.2} mean {:?} walked {:?}",
                k as f64 * dt,
                refs[k].mean_velocity_m_s,
                walked
            );
        }
        let sway = velocity(&refs[k]) - refs[k].mean_velocity_m_s;
        sway_peak_y_m_s = sway_peak_y_m_s.max(sway.y.abs());
        // The sway integrated over one period: the displacement the mean leaves out.
        let swayed: Vec2 = refs[k..k + period_ticks]
            .iter()
            .map(|r| (velocity(r) - r.mean_velocity_m_s) * dt)
            .sum();
        assert!(
            swayed.norm() < 0.01,
            "the sway at {:.2} s does not average out over one period: {swayed:?} m",
            k as f64 * dt
        );
    }
    eprintln!(
        "mean velocity vs walked: worst {worst_mean_m_s:.4} m/s; lateral sway peak \
         {sway_peak_y_m_s:.3} m/s"
    );
    assert!(
        worst_mean_m_s < 0.005,
        "the published mean differs from the walked mean velocity by {worst_mean_m_s} m/s"
    );
    // Forward walking: the lateral motion is all sway, and there is some.
    let mean_y = refs[steady..]
        .iter()
        .map(|r| r.mean_velocity_m_s.y.abs())
        .fold(0.0, f64::max);
    assert!(
        mean_y < 0.01,
        "lateral mean velocity {mean_y} m/s walking forward"
    );
    assert!(
        sway_peak_y_m_s > 0.05,
        "a forward walk sways sideways: peak {sway_peak_y_m_s} m/s"
    );
}
