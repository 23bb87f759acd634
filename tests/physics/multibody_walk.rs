//! The multi-body HRP-2 following a walk of the LMPC (open loop: the controller's own plan as
//! feedback): every reference of a 0.2 m/s walk and its stop is realizable by the legs, the
//! realized CoP stays near the planned point-mass CoP while standing and leaves it when the
//! legs swing (thesis App. C: the LIPM's CoP is not the multi-body robot's).
//! With the three-mass LMPC (App. C, (3.28)-(3.44)) the planned CoP is nearer the realized one.

use walkgen::multibody::MultiBody;
use walkgen::robot::{Robot, RobotFile};
use walkgen::sim::open_loop::{OpenLoopCopGap, open_loop_cop_gap};

use crate::common;

/// Realized minus planned CoP of a walk at `vx`: RMS (x, y) standing (the first second) and
/// walking, and the largest while walking, metres.
struct CopGap {
    standing: [f64; 2],
    walking: [f64; 2],
    worst: [f64; 2],
}

/// The multi-body HRP-2 following the plan of the LMPC of `robot` (its own plan as feedback)
/// through a walk at `vx` m/s and its stop (`walkgen::sim::open_loop`); an error names the
/// first reference the legs cannot realize.
fn cop_gap(robot: &Robot, vx: f64) -> Result<CopGap, String> {
    let path = common::root().join("robots/hrp2.toml");
    let file = RobotFile::read(&path).expect("robot file reads");
    let model = MultiBody::load(
        &file.urdf_path(),
        Some([&file.left_sole_link, &file.right_sole_link]),
    )
    .expect("URDF builds");
    let half_sitting = model.configuration(&file.half_sitting).expect("joints");
    let gap: OpenLoopCopGap = open_loop_cop_gap(robot, &model, &half_sitting, vx)?;
    if let Some((t, e)) = gap.first_unrealizable {
        return Err(format!("{t:.3} s: unrealizable reference: {e}"));
    }
    Ok(CopGap {
        standing: gap.standing_rms_m,
        walking: gap.walking_rms_m,
        worst: gap.walking_max_m,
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
