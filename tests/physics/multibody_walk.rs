//! The multi-body HRP-2 following a walk of the LMPC (open loop: the controller's own plan as
//! feedback): every reference of a 0.2 m/s walk and its stop is realizable by the legs, the
//! realized CoP stays near the planned point-mass CoP while standing and leaves it when the
//! legs swing (thesis App. C: the LIPM's CoP is not the multi-body robot's).
//! With the three-mass LMPC (App. C, (3.28)-(3.44)) the planned CoP is nearer the realized one,
//! and the realized CoP stays on the real soles at a speed where the point-mass plan's leaves
//! them.

use walkgen::multibody::MultiBody;
use walkgen::robot::{ModelKind, Robot, RobotFile};
use walkgen::sim::open_loop::{OpenLoopCopGap, OpenLoopWalk, open_loop_cop_gap, raised_limits};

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
    let gap: OpenLoopCopGap =
        open_loop_cop_gap(robot, &model, &half_sitting, OpenLoopWalk::stepped(vx))?;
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

#[test]
fn the_three_mass_plan_keeps_the_realized_cop_on_the_soles_where_the_point_mass_plan_leaves_them() {
    // The test, open loop: the realized CoP of the multi-body robot following the
    // plan is the CoP the ground must exert for the plan to happen. On the shipped HRP-2 up to
    // 0.25 m/s (the legs' reach) neither plan's leaves the real soles, and the three-mass
    // plan gains margin (measured: 8.7 mm at 0.1 m/s to 15.3 mm at 0.25 m/s). With the limits
    // raised (CoM 0.74 m, steps up to 0.5 m) the point-mass plan's leaves them at 0.45 m/s
    // (3 ticks, by 2.2 mm), the three-mass plan's keeps 2 cm.
    let path = common::root().join("robots/hrp2.toml");
    let file = RobotFile::read(&path).expect("robot file reads");
    let model = MultiBody::load(
        &file.urdf_path(),
        Some([&file.left_sole_link, &file.right_sole_link]),
    )
    .expect("URDF builds");
    let half_sitting = model.configuration(&file.half_sitting).expect("joints");
    let both = |file: &RobotFile, vx: f64| {
        [ModelKind::PointMass, ModelKind::ThreeMass].map(|kind| {
            let mut f = file.clone();
            f.model.kind = kind;
            let robot = f.resolve().expect("resolves");
            let gap = open_loop_cop_gap(&robot, &model, &half_sitting, OpenLoopWalk::stepped(vx))
                .unwrap_or_else(|e| panic!("{kind:?}, {vx} m/s: {e}"));
            eprintln!(
                "{kind:?}, CoM {} m, {vx} m/s: realized CoP margin to the soles {:.4} m, {} ticks outside, {} unrealizable",
                f.com_height_m, gap.min_sole_margin_m, gap.outside_soles_ticks, gap.unrealizable_ticks
            );
            assert_eq!(gap.unrealizable_ticks, 0, "{kind:?}, {vx} m/s");
            gap
        })
    };
    for vx in [0.1, 0.25] {
        let [point, three] = both(&file, vx);
        assert_eq!(
            (point.outside_soles_ticks, three.outside_soles_ticks),
            (0, 0)
        );
        assert!(
            three.min_sole_margin_m > point.min_sole_margin_m + 0.005,
            "{vx} m/s: {} vs {}",
            three.min_sole_margin_m,
            point.min_sole_margin_m
        );
    }
    let [point, three] = both(&raised_limits(&file), 0.45);
    assert!(point.outside_soles_ticks > 0, "{point:?}");
    assert_eq!(three.outside_soles_ticks, 0);
    assert!(three.min_sole_margin_m > 0.01, "{three:?}");
}
