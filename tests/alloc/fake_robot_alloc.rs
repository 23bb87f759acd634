//! The fake robot allocates nothing per step: a counting global allocator watches it track
//! the references of a real walk (standing, single and double supports, touchdowns, a push),
//! with the point-mass body and with the multi-body one (leg IK, inverse dynamics, the gap);
//! at the constant height and under a height profile (chapter 3: the pendulum's `omega^2`
//! follows the referenced height, its transition recomputed at every step).

use crate::alloc_counter::armed;
use walkgen::controller::initial_configuration;
use walkgen::controller::{TrunkVelocity, WalkingController};
use walkgen::fake_robot::{FakeRobot, FakeRobotSettings, PlantBody, TrackedReference, WholeBody};
use walkgen::geometry::Vec2;
use walkgen::qp::SolverKind;
use walkgen::robot::RobotFile;
use walkgen::vertical::VerticalFile;

#[test]
fn stepping_allocates_nothing_after_construction() {
    stepping_allocates_nothing(VerticalFile::default());
}

#[test]
fn stepping_under_a_height_profile_allocates_nothing() {
    stepping_allocates_nothing(VerticalFile {
        double_support_height_m: Some(0.80),
        single_support_height_m: Some(0.85),
        redirection_speed_m_s: Some(0.1),
    });
}

fn stepping_allocates_nothing(vertical: VerticalFile) {
    let robot_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml");
    let mut file = RobotFile::read(&robot_path).expect("robot reads");
    file.vertical = vertical;
    let robot = file.resolve().expect("robot loads");
    let (com0, left0, right0) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com0, left0, right0);
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let dt = robot.timing.control_period_s;
    let walk = TrunkVelocity {
        vx_m_s: 0.2,
        ..TrunkVelocity::default()
    };
    // The open-loop references of a walk (the controller's own plan as feedback).
    let references: Vec<TrackedReference> = (0..1200u64)
        .map(|tick| {
            ctrl.advance(tick);
            if tick % ctrl.ticks_per_sample() == 0 {
                let com = ctrl.reference(tick).com;
                let command = if tick < 800 {
                    walk
                } else {
                    TrunkVelocity::default()
                };
                ctrl.replan(tick, com, command, solver.as_mut())
                    .expect("solves");
            }
            TrackedReference::from(&ctrl.reference(tick + 1))
        })
        .collect();

    // The ideal plant, and the realistic one (lag, saturation, stabilizer, delay, filter),
    // each with either body.
    let multibody = |s: FakeRobotSettings| FakeRobotSettings {
        body: PlantBody::MultiBody,
        ..s
    };
    for settings in [
        FakeRobotSettings::default(),
        FakeRobotSettings::realistic(),
        multibody(FakeRobotSettings::default()),
        multibody(FakeRobotSettings::realistic()),
    ] {
        let mut fake = FakeRobot::new(&robot, settings, com0);
        if let Some(whole_body) =
            WholeBody::for_settings(&settings, &robot_path, &robot).expect("the URDF loads")
        {
            fake = fake.with_whole_body(whole_body);
        }
        let ((), allocations) = armed(|| {
            for (k, reference) in references.iter().enumerate() {
                if k == 600 {
                    fake.push(Vec2::new(0.0, 0.05));
                }
                fake.step(reference, dt);
            }
        });
        let stats = fake.stats();
        // (Open loop, a plant without the stabilizer can drift off the plan and fall after a
        // touchdown or more: the multi-body robot's last references are unrealizable, which
        // is reported without allocating too, and then it lies on the ground.)
        let stepped = stats.touchdowns >= 4 || (stats.fallen && stats.touchdowns >= 1);
        assert!(stepped, "the walk stepped: {stats:?}");
        assert_eq!(
            stats.max_gap_m > 0.0,
            settings.body == PlantBody::MultiBody,
            "{stats:?}"
        );
        assert_eq!(
            allocations,
            0,
            "allocations over {} steps with {settings:?}",
            references.len()
        );
    }
}
