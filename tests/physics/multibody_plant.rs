//! The closed loop on the multi-body plant (`walkgen sim --plant multibody`): the daemon's
//! core, the realistic tracker, and the whole HRP-2 of the URDF as the plant's body. Every
//! shipped scenario walks on it with every reference realizable by the legs; the CoP the
//! legs add (the multi-body gap) changes the walk, and the point-mass plan's realized CoP
//! leaves the real soles where the legs swing fastest (thesis App. C). With toes, the heels'
//! lifts stay smooth in closed loop.

use walkgen::fake_robot::{PlantBody, WholeBody};
use walkgen::robot::{Robot, RobotFile};
use walkgen::sim::{Scenario, TrackedRun, TrackerSetup, run_tracked};

use crate::common;

/// Runs `scenario` on the realistic tracker plant with the body `body`.
fn run(scenario: &Scenario, body: PlantBody) -> TrackedRun {
    run_robot("robots/hrp2.toml", scenario, body)
}

/// Runs `scenario` with the robot file `robot` (relative to the repository) on the realistic
/// tracker plant with the body `body`.
fn run_robot(robot: &str, scenario: &Scenario, body: PlantBody) -> TrackedRun {
    let robot_path = common::root().join(robot);
    let robot = Robot::load(&robot_path).expect("robot loads");
    let mut setup = TrackerSetup::of(scenario, &robot).expect("tracker setup");
    setup.plant.body = body;
    let whole_body =
        WholeBody::for_settings(&setup.plant, &robot_path, &robot).expect("the URDF loads");
    let mut solver = scenario.build_solver(&robot);
    run_tracked(
        scenario,
        &robot,
        &setup,
        whole_body,
        solver.as_mut(),
        &mut |_, _| {},
    )
}

fn shipped(name: &str) -> Scenario {
    let path = common::root().join("scenarios").join(name);
    Scenario::load(&path).expect("scenario loads")
}

#[test]
fn every_shipped_scenario_walks_on_the_multibody_plant() {
    let mut names: Vec<String> = std::fs::read_dir(common::root().join("scenarios"))
        .expect("scenarios")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 9, "{names:?}");
    for name in &names {
        let run = run(&shipped(name), PlantBody::MultiBody);
        let p = &run.plant;
        eprintln!(
            "{name}: {} steps, gap max {:.4} m, {} realized CoP violations (min margin {:.4} m)",
            run.sim.footsteps.len(),
            p.max_gap_m,
            p.realized_cop_violations,
            p.min_realized_cop_margin_m
        );
        assert!(!p.fallen, "{name}: fell {:?}", p.fall);
        assert!(
            run.sim.qp_failures.is_empty(),
            "{name}: {:?}",
            run.sim.qp_failures
        );
        assert_eq!(
            p.unrealizable_references, 0,
            "{name}: {:?}",
            p.first_unrealizable
        );
        assert!(run.references_finite, "{name}");
        // Walking moves the CoP by centimetres, not more (HRP-2's legs are 30 % of its mass).
        assert!(p.max_gap_m < 0.06, "{name}: gap {} m", p.max_gap_m);
        // Every tick has its joint row; the torques start at the third.
        let joints = run.joints.as_ref().expect("a joint trajectory");
        assert_eq!(joints.names.len(), 20, "{name}");
        assert_eq!(joints.t_s.len(), run.sim.rows.len(), "{name}");
        assert!(joints.realized.iter().all(|r| *r), "{name}");
        assert_eq!(joints.torque_t_s.len() + 2, joints.t_s.len(), "{name}");
    }
}

#[test]
fn the_legs_move_the_cop_of_a_walk_and_the_loop_absorbs_it() {
    let scenario = shipped("thesis-2.3.1.toml");
    let (point, whole) = (
        run(&scenario, PlantBody::Lipm),
        run(&scenario, PlantBody::MultiBody),
    );
    assert!(point.joints.is_none() && point.plant.max_gap_m == 0.0);
    assert_eq!(point.plant.realized_cop_violations, 0);
    // The same commands, another body: the CoM paths part by millimetres ...
    let apart_m = point
        .sim
        .rows
        .iter()
        .zip(&whole.sim.rows)
        .map(|(a, b)| (a.com_m[0] - b.com_m[0]).hypot(a.com_m[1] - b.com_m[1]))
        .fold(0.0f64, f64::max);
    assert!(apart_m > 0.001, "the gap does not act: {apart_m} m");
    // ... and the daemon's feedback keeps the robot on its plan.
    assert!(
        whole.tracking.max_m < 0.02,
        "tracking error {:?}",
        whole.tracking
    );
    assert_eq!(whole.sim.footsteps.len(), point.sim.footsteps.len());
    // While walking at 0.3 m/s, the swinging legs move the CoP forwards and backwards by more
    // than a centimetre: the point-mass plan's CoP, 2 cm inside the soles, is not the one the
    // robot needs, which leaves the soles (App. C).
    let gaps: Vec<[f64; 2]> = whole.joints.as_ref().expect("joints").gap_m.clone();
    let walking = &gaps[(3.0 / 0.005) as usize..(6.0 / 0.005) as usize];
    let rms_x = (walking.iter().map(|g| g[0] * g[0]).sum::<f64>() / walking.len() as f64).sqrt();
    assert!((0.005..0.04).contains(&rms_x), "gap RMS x {rms_x} m");
    assert!(
        whole.plant.realized_cop_violations > 0 && whole.plant.min_realized_cop_margin_m < -0.005,
        "{:?}",
        whole.plant
    );
}

/// Runs `scenario` on the multi-body plant with the LMPC's CoP model `kind` (the robot
/// file's, `walkgen sim --plant multibody --model KIND`).
fn run_model(scenario: &Scenario, kind: walkgen::robot::ModelKind) -> TrackedRun {
    run_robot_file(scenario, |file| file.model.kind = kind)
}

/// Runs `scenario` on the multi-body plant with the shipped robot file changed by `edit`.
fn run_robot_file(scenario: &Scenario, edit: impl FnOnce(&mut RobotFile)) -> TrackedRun {
    let robot_path = common::root().join("robots/hrp2.toml");
    let mut file = RobotFile::read(&robot_path).expect("robot file reads");
    edit(&mut file);
    let robot = file.resolve().expect("robot resolves");
    let mut setup = TrackerSetup::of(scenario, &robot).expect("tracker setup");
    setup.plant.body = PlantBody::MultiBody;
    let whole_body = WholeBody::load(&robot_path, &robot).expect("the URDF loads");
    let mut solver = scenario.build_solver(&robot);
    run_tracked(
        scenario,
        &robot,
        &setup,
        Some(whole_body),
        solver.as_mut(),
        &mut |_, _| {},
    )
}

#[test]
fn with_the_polyhedra_a_replan_they_leave_infeasible_is_made_without_them() {
    // 0.3 m/s, ramped. The legs' CoP gap moves the plant's CoM ahead of the plan, and the
    // measured state leaves some lift-offs with no CoP on the soles that keeps the CoM within
    // the trailing leg's comfortable reach (the front faces of its polyhedron, 3.9). Held
    // hard, those QPs failed: 140 failures from 1.94 s, the previous plan held, the walk
    // stalled to 0.16 m/s. Made without the rows for those replans, it walks as chapter 2.
    let path = common::root().join("scenarios/inline.toml");
    let scenario = Scenario::parse(&common::ramped_walk_text(0.3), &path).expect("parses");
    let chapter_2 = run_robot_file(&scenario, |_| {});
    let polyhedra = run_robot_file(&scenario, |file| {
        file.constraints.com_reachability = true;
    });
    let mut speeds = Vec::new();
    for (name, run) in [("chapter 2", &chapter_2), ("polyhedra", &polyhedra)] {
        let p = &run.plant;
        let v = common::mean_velocity(&run.sim, 0.005, 4.0, 8.0);
        eprintln!(
            "0.3 m/s, multi-body plant, {name}: {} replans without the reachability rows, {} steps, {:.3} m/s, {} unrealizable references",
            run.core.reachability_relaxed,
            run.sim.footsteps.len(),
            v.x,
            p.unrealizable_references
        );
        assert!(!p.fallen, "{name}: fell: {:?}", p.fall);
        assert!(
            run.sim.qp_failures.is_empty(),
            "{name}: {:?}",
            run.sim.qp_failures
        );
        assert_eq!(p.unrealizable_references, 0, "{name}");
        speeds.push(v.x);
    }
    assert_eq!(chapter_2.core.reachability_relaxed, 0);
    // The scenario exercises the relaxation: without it, these replans fail.
    assert!(polyhedra.core.reachability_relaxed > 0);
    assert!(
        (speeds[1] - speeds[0]).abs() < 0.05 * speeds[0],
        "walked at {speeds:?} m/s"
    );
}

#[test]
fn at_0_15_m_s_the_three_mass_plan_keeps_the_realized_cop_on_the_soles() {
    // The test, as measured: stand 1 s, 0.15 m/s forward (the daemon ramps it) for
    // 8 s, stop. The point-mass plan's realized CoP (planned plus the multi-body gap) leaves
    // the real soles (2 ticks, by 1.0 cm); the three-mass plan's (planned plus the gap its
    // model misses, `WholeBody::model_gap_m`) stays 0.6 mm inside. From 0.2 m/s on both plans
    // leave them, the three-mass one by under a millimetre (README, "The three-point-mass
    // model").
    let text = "duration_s = 12.0\n[[command]]\nt_s = 1.0\nvx = 0.15\n\
                [[command]]\nt_s = 9.0\nvx = 0.0\n";
    let scenario = Scenario::parse(text, &common::root().join("scenarios/inline.toml"))
        .expect("scenario parses");
    let point = run_model(&scenario, walkgen::robot::ModelKind::PointMass);
    let three = run_model(&scenario, walkgen::robot::ModelKind::ThreeMass);
    for (name, run) in [("point mass", &point), ("three masses", &three)] {
        let p = &run.plant;
        eprintln!(
            "0.15 m/s, {name}: {} steps, {} realized CoP violations, min margin {:.4} m",
            run.sim.footsteps.len(),
            p.realized_cop_violations,
            p.min_realized_cop_margin_m
        );
        assert!(!p.fallen && run.sim.qp_failures.is_empty(), "{name}");
        assert_eq!(p.unrealizable_references, 0, "{name}");
        assert!(run.sim.footsteps.len() > 8, "{name}");
    }
    assert!(point.plant.realized_cop_violations > 0);
    assert!(point.plant.min_realized_cop_margin_m < -0.005);
    assert_eq!(three.plant.realized_cop_violations, 0);
    assert!(three.plant.min_realized_cop_margin_m > 0.0);
}

/// Start and stop with our HRP-2 with toes (`robots/hrp2-toes.toml`) on the multi-body plant:
/// in closed loop each replan's CoP starts from the measured state, whose acceleration holds
/// the legs' CoP gap, and the referenced CoP swings across the toe within a sample. A heel
/// that followed it (the toe law at 100 rad/s, unbounded) accelerated the legs and the waist
/// so hard that their realized CoP left the soles by up to 0.94 m (122 ticks) and the joint
/// torques spiked to hundreds of N m (then of legs hanging from the waist). The toe joint's
/// speed and acceleration limits (`ToeFlexion`) keep the gap of the lifts to a few
/// centimetres, and the torques, now with the stance leg carrying the body, within 20 % of
/// the same walk's without toes (83.5 against 80.2 N m peak); the realized CoP, checked
/// against the toe plate while a heel is up, leaves it by at most 7 cm.
#[test]
fn with_toes_the_heel_lifts_stay_smooth_in_closed_loop() {
    let run = run_robot(
        "robots/hrp2-toes.toml",
        &shipped("start-stop.toml"),
        PlantBody::MultiBody,
    );
    let p = &run.plant;
    let joints = run
        .joints
        .as_ref()
        .expect("the multi-body body records its joints");
    let peak_torque_n_m = joints
        .torques_n_m
        .iter()
        .fold(0.0_f64, |m, t| m.max(t.abs()));
    // The same walk without toes: the torques of a stance leg carrying the body.
    let flat = run_robot(
        "robots/hrp2.toml",
        &shipped("start-stop.toml"),
        PlantBody::MultiBody,
    );
    let flat_peak_n_m = flat
        .joints
        .as_ref()
        .expect("the multi-body body records its joints")
        .torques_n_m
        .iter()
        .fold(0.0_f64, |m, t| m.max(t.abs()));
    eprintln!(
        "toes, start-stop: gap up to {:.4} m, {} realized-CoP violations (min margin {:.4} m), \
         peak joint torque {peak_torque_n_m:.1} N m (without toes {flat_peak_n_m:.1} N m)",
        p.max_gap_m, p.realized_cop_violations, p.min_realized_cop_margin_m
    );
    assert!(!p.fallen, "{:?}", p.fall);
    assert_eq!(p.unrealizable_references, 0, "{:?}", p.first_unrealizable);
    assert!(run.sim.qp_failures.is_empty(), "{:?}", run.sim.qp_failures);
    assert!(p.max_gap_m < 0.05, "the gap reached {} m", p.max_gap_m);
    assert!(
        peak_torque_n_m < 1.2 * flat_peak_n_m,
        "{peak_torque_n_m} N m against {flat_peak_n_m} N m without toes"
    );
    assert!(
        p.min_realized_cop_margin_m > -0.08,
        "the realized CoP left the support by {} m",
        -p.min_realized_cop_margin_m
    );
}

/// A stop's final step lands beside the stance foot, not optimized (thesis 2.5.3). Pushed
/// backwards while it is in the air, the robot would stand with its capture point behind the
/// heels and fall in the double support (it does without `controller/stop.rs`: a 0.25 m/s push
/// falls at 6.5 s, 0.3 m/s at 6.2 s); the stop takes one step more instead, that step lands
/// behind, and the robot stands. A small push leaves the stop as it was.
#[test]
fn a_stop_pushed_back_during_its_final_step_takes_one_step_more_and_stands() {
    let walk = |push_m_s: f64| {
        let text = format!(
            "duration_s = 10.0\n[[command]]\nt_s = 0.5\nvx = 0.2\n[[command]]\nt_s = 4.0\nvx = 0.0\n\
             [[push]]\nt_s = 5.4\ndvx = {push_m_s}\n"
        );
        let scenario = Scenario::parse(&text, &common::root().join("stop.toml")).expect("parses");
        run(&scenario, PlantBody::MultiBody)
    };
    let small = walk(-0.1);
    assert!(!small.plant.fallen, "{:?}", small.plant);
    assert_eq!(small.core.stops_extended, 0);
    let steps = small.sim.footsteps.len();
    // The final step (the right foot, 5.3 s to 6.0 s) lands beside the left one.
    let last = small.sim.footsteps[steps - 1];
    let before = small.sim.footsteps[steps - 2];
    assert!((last.x_m - before.x_m).abs() < 1e-6, "{last:?} {before:?}");
    for push_m_s in [-0.25, -0.3] {
        let run = walk(push_m_s);
        let p = &run.plant;
        assert!(!p.fallen, "{push_m_s} m/s: {p:?}");
        assert_eq!(run.core.stops_extended, 1, "{push_m_s} m/s");
        assert_eq!(run.sim.footsteps.len(), steps + 1, "{push_m_s} m/s");
        // The step taken in place of the final one lands behind, where it catches the CoM.
        let caught = run.sim.footsteps[steps - 1];
        assert!(caught.x_m < last.x_m - 0.05, "{push_m_s} m/s: {caught:?}");
        assert_eq!(run.mode, walkgen::msg::mode::STANDING, "{push_m_s} m/s");
        assert_eq!(p.unrealizable_references, 0, "{push_m_s} m/s: {p:?}");
    }
}
