//! The multi-body HRP-2 following a walk of the LMPC (open loop: the controller's own plan as
//! feedback): every reference of a 0.2 m/s walk and its stop is realizable by the legs, the
//! realized CoP stays near the planned point-mass CoP while standing and leaves it when the
//! legs swing (thesis App. C: the LIPM's CoP is not the multi-body robot's).
//! With the three-mass LMPC (App. C, (3.28)-(3.44)) the planned CoP is nearer the realized one.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use walkgen::controller::{FootState, TrunkVelocity, WalkingController, initial_configuration};
use walkgen::multibody::{MultiBody, ReferenceFollower, WaistIteration, WholeBodyReference};
use walkgen::qp::SolverKind;
use walkgen::robot::{Robot, RobotFile};

use crate::common;

fn sole(foot: &FootState) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(
            foot.pose.position_m.x,
            foot.pose.position_m.y,
            foot.height_m,
        ),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), foot.pose.yaw_rad),
    )
}

/// Realized minus planned CoP of a walk at `vx`: RMS (x, y) standing (the first second) and
/// walking, and the largest while walking, metres.
struct CopGap {
    standing: [f64; 2],
    walking: [f64; 2],
    worst: [f64; 2],
}

/// The multi-body HRP-2 following the plan of the LMPC of `robot` (its own plan as feedback)
/// through a walk at `vx` m/s and its stop.
fn cop_gap(robot: &Robot, vx: f64) -> Result<CopGap, String> {
    let path = common::root().join("robots/hrp2.toml");
    let file = RobotFile::read(&path).expect("robot file reads");
    let model = MultiBody::load(
        &file.urdf_path(),
        Some([&file.left_sole_link, &file.right_sole_link]),
    )
    .expect("URDF builds");
    let half_sitting = model.configuration(&file.half_sitting).expect("joints");

    let (com0, left0, right0) = initial_configuration(robot);
    let mut ctrl = WalkingController::new(robot, robot.weights, com0, left0, right0);
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let dt = robot.timing.control_period_s;
    let mut follower = ReferenceFollower::new(&model, &half_sitting, dt, WaistIteration::default());
    let walk = TrunkVelocity {
        vx_m_s: vx,
        ..TrunkVelocity::default()
    };
    // Stand 1 s, walk 8 s, stop.
    let (stand_ticks, walk_ticks, ticks) = (200u64, 1800u64, 2600u64);
    let mut planned = Vec::new();
    // Squared CoP differences (x, y) while standing (the first second) and while walking.
    let (mut standing, mut walking) = ([0.0f64; 2], [0.0f64; 2]);
    let (mut n_standing, mut n_walking) = (0usize, 0usize);
    let mut worst = [0.0f64; 2];
    for tick in 0..ticks {
        ctrl.advance(tick);
        if tick % ctrl.ticks_per_sample() == 0 {
            let com = ctrl.reference(tick).com;
            let command = if (stand_ticks..walk_ticks).contains(&tick) {
                walk
            } else {
                TrunkVelocity::default()
            };
            ctrl.replan(tick, com, command, solver.as_mut())
                .expect("solves");
        }
        let r = ctrl.reference(tick);
        planned.push(r.cop_m);
        let reference = WholeBodyReference {
            com_m: Vector3::new(r.com.x[0], r.com.y[0], robot.com_height_m),
            waist_yaw_rad: r.trunk_yaw_rad,
            soles: [sole(&r.left), sole(&r.right)],
        };
        let followed = follower
            .push(&model, &reference)
            .map_err(|e| format!("tick {tick}: unrealizable reference: {e}"))?;
        let Some(followed) = followed else { continue };
        // The follower answers for the tick before.
        let plan = planned[tick as usize - 1];
        let cop = followed.realized_cop_m.expect("pressure");
        let d = [cop[0] - plan.x, cop[1] - plan.y];
        let standing_still = tick <= stand_ticks;
        let (sum, n) = if standing_still {
            (&mut standing, &mut n_standing)
        } else {
            (&mut walking, &mut n_walking)
        };
        for k in 0..2 {
            sum[k] += d[k] * d[k];
            if !standing_still {
                worst[k] = worst[k].max(d[k].abs());
            }
        }
        *n += 1;
    }
    let rms = |s: [f64; 2], n: usize| s.map(|v| (v / n as f64).sqrt());
    Ok(CopGap {
        standing: rms(standing, n_standing),
        walking: rms(walking, n_walking),
        worst,
    })
}

#[test]
fn the_multibody_robot_follows_a_walk_and_its_cop_leaves_the_planned_one() {
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).expect("robot loads");
    let CopGap {
        standing,
        walking,
        worst,
    } = cop_gap(&robot, 0.2).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "realized - planned CoP, RMS (x, y): standing {standing:?} m, walking {walking:?} m, \
         max walking {worst:?} m"
    );
    // Standing still, both CoPs are under the CoM (the plan's standing CoM still creeps by
    // micrometres).
    assert!(standing[0] < 1e-5 && standing[1] < 1e-5, "{standing:?}");
    // Walking, the swinging legs move the realized CoP away from the planned one.
    assert!(walking[0].max(walking[1]) > 0.002, "{walking:?}");
}

#[test]
fn the_three_mass_plan_is_closer_to_the_realized_cop_than_the_point_mass_plan() {
    // App. C's claim on our robot: the three-mass LMPC (default masses from the URDF,
    // robot file `[model] kind = "three-mass"`) plans a CoP nearer the one the multi-body robot
    // realizes. From 0.28 m/s on, the follower cannot realize either plan (the trailing leg
    // reaches its 0.6 m at the CoM height of 0.814 m), so 0.4 m/s is out of this test's reach.
    let point = Robot::load(&common::root().join("robots/hrp2.toml")).expect("robot loads");
    let three = crate::three_mass::three_mass_robot();
    for vx in [0.1, 0.2, 0.25] {
        let p = cop_gap(&point, vx).unwrap_or_else(|e| panic!("point mass, {vx} m/s: {e}"));
        let t = cop_gap(&three, vx).unwrap_or_else(|e| panic!("three masses, {vx} m/s: {e}"));
        eprintln!(
            "{vx} m/s, realized - planned CoP, walking RMS (x, y): point mass {:?} m (max {:?}), \
             three masses {:?} m (max {:?})",
            p.walking, p.worst, t.walking, t.worst
        );
        // Measured: x 0.64 / 0.48 / 0.48 and y 0.31 of the point mass's RMS.
        assert!(
            t.walking[0] < 0.75 * p.walking[0],
            "{vx} m/s, x: {:?} vs {:?}",
            t.walking,
            p.walking
        );
        assert!(
            t.walking[1] < 0.5 * p.walking[1],
            "{vx} m/s, y: {:?} vs {:?}",
            t.walking,
            p.walking
        );
    }
}
