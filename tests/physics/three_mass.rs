//! The three-point-mass LMPC (App. C, (3.28)-(3.44); robot file `[model] kind =
//! "three-mass"`) in closed loop: on the simulator's ideal plant and on the realistic tracker
//! plant it walks at 0.2 and 0.4 m/s (the daemon's clamp, 0.35 m/s, applied) and stops without a
//! QP failure, a fall or a CoP outside the support (the simulator's CoP being the model's, the
//! tracker's the plant's own).

use crate::common;

use walkgen::robot::{ModelKind, Robot, RobotFile};
use walkgen::sim::{Scenario, run};
use walkgen::three_mass::CopModel;

/// The shipped HRP-2 with the three-mass model and its default (URDF) masses.
pub fn three_mass_robot() -> Robot {
    let mut file = RobotFile::read(&common::root().join("robots/hrp2.toml")).expect("reads");
    file.model.kind = ModelKind::ThreeMass;
    let robot = file.resolve().expect("resolves");
    assert!(matches!(robot.model, CopModel::ThreeMass(_)));
    robot
}

/// [`common::ramped_walk_text`] at `vx`.
fn walk(vx: f64) -> Scenario {
    let path = common::root().join("scenarios/inline.toml");
    Scenario::parse(&common::ramped_walk_text(vx), &path).expect("parses")
}

#[test]
fn the_three_mass_lmpc_walks_on_the_ideal_plant() {
    let robot = three_mass_robot();
    for commanded in [0.2f64, 0.4] {
        // The command as the daemon passes it (`command_limits.max_forward_m_s`, 0.35 m/s: the
        // step polygon's reach per step). Stepped to 0.4 m/s unclamped, the walk is beyond the robot: the
        // point-mass LMPC's capture point leaves the support at 3.23 s (by 0.5 mm), the
        // three-mass one's at 3.11 s (by 0.2 mm).
        let vx = commanded.min(robot.command_limits.max_forward_m_s);
        let scenario = walk(vx);
        let mut solver = scenario.build_solver(&robot);
        let r = run(&scenario, &robot, solver.as_mut(), &mut |_, _| {});
        assert!(r.qp_failures.is_empty(), "{vx} m/s: {:?}", r.qp_failures);
        // No fall; the model's CoP inside the support at every tick and inside the shrunk
        // sole at every sample.
        common::check_cop(&robot, &r, 20);
        common::check_feet(&robot, &r);
        common::check_ends_standing(&robot, &r);
        let v = common::mean_velocity(&r, 0.005, 4.0, 8.0);
        eprintln!(
            "three-mass, ideal plant, {vx} m/s: mean speed {:.3} m/s, {} steps, min CoP margin {:.4} m",
            v.x,
            r.footsteps.len(),
            r.min_cop_margin_m
        );
        assert!(
            r.footsteps.len() > 8,
            "{vx} m/s: {} steps",
            r.footsteps.len()
        );
        assert!(v.x > 0.5 * vx.min(0.35), "{vx} m/s: walked at {v:?}");
    }
}

#[test]
fn the_three_mass_lmpc_walks_on_the_tracker_plant() {
    let robot = three_mass_robot();
    for vx in [0.2, 0.4] {
        let scenario = walk(vx);
        let run = common::run_on_tracker(&scenario, &robot);
        common::check_tracked_walk(&run, &format!("{vx} m/s"));
        eprintln!(
            "three-mass, tracker plant, {vx} m/s: {} steps, realized CoP margin {:.4} m, tracking {:?}",
            run.sim.footsteps.len(),
            run.sim.min_cop_margin_m,
            run.tracking
        );
        assert!(run.sim.footsteps.len() > 8, "{vx} m/s");
        assert_eq!(
            run.mode,
            walkgen::msg::mode::STANDING,
            "{vx} m/s: not standing"
        );
    }
}
