//! The multi-body HRP-2 following a walk of the LMPC (open loop: the controller's own plan as
//! feedback): every reference of a 0.2 m/s walk and its stop is realizable by the legs, the
//! realized CoP stays near the planned point-mass CoP while standing and leaves it when the
//! legs swing (thesis App. C: the LIPM's CoP is not the multi-body robot's).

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

#[test]
fn the_multibody_robot_follows_a_walk_and_its_cop_leaves_the_planned_one() {
    let path = common::root().join("robots/hrp2.toml");
    let robot = Robot::load(&path).expect("robot loads");
    let file = RobotFile::read(&path).expect("robot file reads");
    let model = MultiBody::load(
        &file.urdf_path(),
        Some([&file.left_sole_link, &file.right_sole_link]),
    )
    .expect("URDF builds");
    let half_sitting = model.configuration(&file.half_sitting).expect("joints");

    let (com0, left0, right0) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com0, left0, right0);
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let dt = robot.timing.control_period_s;
    let mut follower = ReferenceFollower::new(&model, &half_sitting, dt, WaistIteration::default());
    let walk = TrunkVelocity {
        vx_m_s: 0.2,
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
            .unwrap_or_else(|e| panic!("tick {tick}: unrealizable reference: {e}"));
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
    let (standing, walking) = (rms(standing, n_standing), rms(walking, n_walking));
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
