//! The walk against a real robot's tracker (`walkgen sim --plant tracker`: the daemon's core
//! closed with the fake robot's realistic plant): the matrix of CoP lags 0 to 0.06 s, feedback
//! modes and stabilizer on the thesis scenario of 2.3.1 and on three seeded random walks with
//! commands and pushes, and pushes at ten phases of a step. The daemon is configured for its
//! robot in every row: its CoP lead is the plant's lag and it undoes the estimator's velocity
//! filter (the plant's own settings otherwise are those of `FakeRobotSettings::realistic`).

use crate::common;

use walkgen::daemon::Feedback;
use walkgen::fake_robot::FakeRobotSettings;
use walkgen::msg;
use walkgen::robot::Robot;
use walkgen::sim::{Scenario, TrackedRun, TrackerSetup, run_tracked};

/// The lags of the matrix, seconds.
const LAGS_S: [f64; 7] = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06];
/// Largest distance of the plant's CoM to the reference's accepted in any row, metres.
const MAX_TRACKING_ERROR_M: f64 = 0.05;

/// A closed-loop configuration: the feedback mode and whether the tracker stabilizes.
#[derive(Debug, Clone, Copy)]
struct Mode {
    feedback: Feedback,
    stabilizer: bool,
}

/// The modes the issue asks for: open loop needs the robot's stabilizer; the measured loop
/// walks with it and without it.
const MODES: [Mode; 3] = [
    Mode {
        feedback: Feedback::Model,
        stabilizer: true,
    },
    Mode {
        feedback: Feedback::Measured,
        stabilizer: true,
    },
    Mode {
        feedback: Feedback::Measured,
        stabilizer: false,
    },
];

fn robot() -> Robot {
    Robot::load(&common::root().join("robots/hrp2.toml")).unwrap()
}

/// The realistic tracker with `lag_s` and the stabilizer on or off, and the daemon configured
/// for it.
fn setup(scenario: &Scenario, robot: &Robot, lag_s: f64, mode: Mode) -> TrackerSetup {
    let mut s = TrackerSetup::of(scenario, robot).unwrap();
    let realistic = FakeRobotSettings::realistic();
    s.plant = FakeRobotSettings {
        cop_lag_s: lag_s,
        stabilizer: walkgen::fake_robot::StabilizerSettings {
            enabled: mode.stabilizer,
            ..realistic.stabilizer
        },
        ..realistic
    };
    s.core.feedback = mode.feedback;
    s.core.tracker_cop_lag_s = lag_s;
    s.core.state_velocity_filter = realistic.velocity_filter;
    s
}

fn run(scenario: &Scenario, robot: &Robot, setup: &TrackerSetup) -> TrackedRun {
    let mut solver = scenario.build_solver(robot);
    run_tracked(
        scenario,
        robot,
        setup,
        None,
        solver.as_mut(),
        &mut |_, _| {},
    )
}

/// The thesis scenario, 3 s longer: the daemon ramps the last command down before the stop.
fn thesis() -> Scenario {
    let path = common::root().join("scenarios/thesis-2.3.1.toml");
    let mut s = Scenario::load(&path).unwrap();
    s.duration_s += 3.0;
    s
}

/// What every row must show: no fall, no violation, no QP failure, no guard reaction, the
/// realized CoP inside the real soles at every tick, the CoM tracked, standing at the end.
fn check(run: &TrackedRun, what: &str) {
    common::check_tracked_walk(run, what);
    assert!(
        run.tracking.max_m < MAX_TRACKING_ERROR_M,
        "{what}: tracking error {:?}",
        run.tracking
    );
    assert_eq!(
        run.mode,
        msg::mode::STANDING,
        "{what}: not standing at the end"
    );
    assert!(
        run.sim.footsteps.len() > 8,
        "{what}: {} footsteps",
        run.sim.footsteps.len()
    );
}

fn matrix(scenario: &Scenario, name: &str) {
    let robot = robot();
    for mode in MODES {
        for lag_s in LAGS_S {
            let setup = setup(scenario, &robot, lag_s, mode);
            let run = run(scenario, &robot, &setup);
            check(&run, &format!("{name}, lag {lag_s} s, {mode:?}"));
        }
    }
}

#[test]
fn the_thesis_scenario_walks_at_every_lag_in_every_mode() {
    matrix(&thesis(), "thesis 2.3.1");
}

#[test]
fn seeded_random_walk_1_walks_at_every_lag_in_every_mode() {
    matrix(&common::random_walk(1), "random walk 1");
}

#[test]
fn seeded_random_walk_2_walks_at_every_lag_in_every_mode() {
    matrix(&common::random_walk(2), "random walk 2");
}

#[test]
fn seeded_random_walk_3_walks_at_every_lag_in_every_mode() {
    matrix(&common::random_walk(3), "random walk 3");
}

/// A 0.2 m/s walk from 0.5 s to 6 s with one push `(dvx, dvy)` at `t_s`.
fn pushed_walk(t_s: f64, dv: (f64, f64)) -> Scenario {
    let text = format!(
        "duration_s = 10.0\n[[command]]\nt_s = 0.5\nvx = 0.2\n[[command]]\nt_s = 6.0\n\
         [[push]]\nt_s = {t_s}\ndvx = {}\ndvy = {}\n",
        dv.0, dv.1
    );
    Scenario::parse(&text, std::path::Path::new("pushed-walk")).unwrap()
}

#[test]
fn pushes_at_ten_phases_of_a_step_are_absorbed_or_reported_on_the_realistic_plant() {
    // At ten instants spread over a step (0.8 s) of a 0.2 m/s walk, on the realistic tracker
    // (lag 0.05 s) in both modes that hold it. With measured feedback the daemon replans the
    // steps: 0.05 m/s sideways either way and 0.1 m/s forward are absorbed. With model
    // feedback only the tracker's stabilizer reacts, within the soles, and the plan's steps
    // stay where they were: a push is absorbed or the plant reports the fall. And 0.15 m/s
    // sideways, beyond what some phases can take, is absorbed or reported in both. Never a
    // silent divergence: a run that does not fall passes every check of the matrix.
    let robot = robot();
    let mut outcomes = Vec::new();
    for mode in &MODES[..2] {
        for (dv, must_absorb) in [
            ((0.0, 0.05), true),
            ((0.0, -0.05), true),
            ((0.1, 0.0), true),
            ((0.0, 0.15), false),
            ((0.0, -0.15), false),
        ] {
            let mut fell = 0;
            for i in 0..10 {
                let t_s = 2.0 + i as f64 * 0.08;
                let scenario = pushed_walk(t_s, dv);
                let run = run(&scenario, &robot, &setup(&scenario, &robot, 0.05, *mode));
                let what = format!("{mode:?}, push {dv:?} at {t_s} s");
                let must_absorb = must_absorb && mode.feedback == Feedback::Measured;
                if must_absorb || !run.plant.fallen {
                    check(&run, &what);
                } else {
                    fell += 1;
                    assert!(run.plant.fall_reason.is_some(), "{what}");
                    // The run stops at the tick the plant fell (its clock counts the tick).
                    let stopped_s = run.sim.fell_at_s.expect("the run did not stop");
                    let fell_s = run.plant.fell_at_s.unwrap();
                    assert!((fell_s - 0.005 - stopped_s).abs() < 1e-9, "{what}");
                    assert!(run.references_finite, "{what}");
                }
            }
            outcomes.push(format!("{mode:?} {dv:?}: {fell}/10 fell"));
        }
    }
    eprintln!("{}", outcomes.join("\n"));
}
