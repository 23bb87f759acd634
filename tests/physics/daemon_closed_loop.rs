//! The daemon's pure core closed-loop with the fake robot's pure core, through the wire
//! messages but without IPC: every tick the core gets the newest command and the robot's
//! estimate, and the robot tracks the reference the core published (the loop of
//! `walkgen sim --plant tracker`, `walkgen::sim::run_tracked`; the matrix against the
//! realistic tracker is in `tracker_matrix.rs`).

use crate::common;

use walkgen::controller;
use walkgen::daemon::{CoreSettings, DaemonCore, Feedback, TickInputs};
use walkgen::fake_robot::{FakeRobotSettings, NoiseSettings, StabilizerSettings};
use walkgen::msg;
use walkgen::qp::SolverKind;
use walkgen::robot::Robot;
use walkgen::sim::scenario::{CommandEntry, PushEntry};
use walkgen::sim::{Scenario, TrackerSetup, run_tracked};

struct Run {
    robot_stats: walkgen::fake_robot::FakeRobotStats,
    final_com_m: [f64; 2],
    qp_failures: u64,
    cop_corrections: u64,
    steps: u64,
    standing: bool,
    /// Largest distance of the plant's true CoM to the reference CoM at the end of a tick,
    /// until the plant fell (the run stops there), m.
    max_tracking_error_m: f64,
}

fn closed_loop(
    robot: &Robot,
    settings: FakeRobotSettings,
    feedback: Feedback,
    every_tick: bool,
    command: impl Fn(f64) -> controller::TrunkVelocity,
    duration_s: f64,
) -> Run {
    closed_loop_pushed(
        robot, settings, feedback, every_tick, command, duration_s, None,
    )
}

fn closed_loop_pushed(
    robot: &Robot,
    settings: FakeRobotSettings,
    feedback: Feedback,
    every_tick: bool,
    command: impl Fn(f64) -> controller::TrunkVelocity,
    duration_s: f64,
    push: Option<(f64, walkgen::geometry::Vec2)>,
) -> Run {
    closed_loop_compensated(
        robot, settings, feedback, every_tick, command, duration_s, push, 0.0,
    )
}

/// The loop with the daemon's CoP lead for a tracker lag of `tracker_cop_lag_s`: the loop of
/// `walkgen sim --plant tracker` ([`walkgen::sim::run_tracked`]), the command function
/// sampled at every tick into the scenario's commands (the daemon undoes no velocity filter).
#[allow(clippy::too_many_arguments)]
fn closed_loop_compensated(
    robot: &Robot,
    settings: FakeRobotSettings,
    feedback: Feedback,
    every_tick: bool,
    command: impl Fn(f64) -> controller::TrunkVelocity,
    duration_s: f64,
    push: Option<(f64, walkgen::geometry::Vec2)>,
    tracker_cop_lag_s: f64,
) -> Run {
    let dt = robot.timing.control_period_s;
    let mut commands: Vec<CommandEntry> = Vec::new();
    for tick in 0..=(duration_s / dt).round() as u64 {
        let t_s = tick as f64 * dt;
        let c = command(t_s);
        let entry = CommandEntry {
            t_s,
            vx: c.vx_m_s,
            vy: c.vy_m_s,
            wz: c.wz_rad_s,
        };
        if commands
            .last()
            .is_none_or(|l| (l.vx, l.vy, l.wz) != (entry.vx, entry.vy, entry.wz))
        {
            commands.push(entry);
        }
    }
    let scenario = Scenario {
        duration_s,
        robot: None,
        horizon_samples: None,
        solver: SolverKind::ActiveSet,
        replan_every_tick: every_tick,
        weights: Default::default(),
        command: commands,
        push: push
            .map(|(t_s, dv)| PushEntry {
                t_s,
                dvx: dv.x,
                dvy: dv.y,
            })
            .into_iter()
            .collect(),
        plan: Vec::new(),
        goal: Vec::new(),
        feedback,
        tracker_cop_lag_s: Some(tracker_cop_lag_s),
        state_velocity_filter: Some(0.0),
        constraints: Default::default(),
        plant: None,
        nmpc: None,
        terrain: Vec::new(),
        vertical: Default::default(),
    };
    let setup = TrackerSetup {
        core: CoreSettings {
            feedback,
            replan_every_tick: every_tick,
            tracker_cop_lag_s,
            ..CoreSettings::defaults(robot)
        },
        plant: settings,
    };
    let mut solver = scenario.build_solver(robot);
    let run = run_tracked(
        &scenario,
        robot,
        &setup,
        None,
        solver.as_mut(),
        &mut |_, _| {},
    );
    let last = run.sim.rows.last().expect("no row");
    Run {
        robot_stats: run.plant,
        final_com_m: [last.com_m[0], last.com_m[1]],
        qp_failures: run.core.qp_failures,
        cop_corrections: run.core.cop_corrections,
        steps: run.core.steps,
        standing: run.mode == msg::mode::STANDING,
        max_tracking_error_m: run.tracking.max_m,
    }
}

fn forward(t_s: f64) -> controller::TrunkVelocity {
    controller::TrunkVelocity {
        vx_m_s: if (1.0..7.0).contains(&t_s) { 0.3 } else { 0.0 },
        ..Default::default()
    }
}

fn check(run: &Run, what: &str) {
    let s = &run.robot_stats;
    assert!(!s.fallen, "{what}: fell: {s:?}");
    assert_eq!(s.cop_violations + s.unreachable_steps, 0, "{what}: {s:?}");
    assert_eq!(run.qp_failures, 0, "{what}");
    assert_eq!(
        run.cop_corrections, 0,
        "{what}: the guard corrected the plan"
    );
    assert!(run.steps >= 7, "{what}: only {} steps", run.steps);
    // 0.3 m/s for 6 s, with the start and the stop: between 1.4 and 2.0 m.
    assert!(
        (1.4..2.0).contains(&run.final_com_m[0]) && run.final_com_m[1].abs() < 0.05,
        "{what}: ended at {:?}",
        run.final_com_m
    );
    assert!(run.standing, "{what}: not standing at the end");
}

#[test]
fn measured_feedback_every_tick_walks_without_violation() {
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    for (lag, noise) in [
        (0.0, NoiseSettings::none()),
        (0.01, NoiseSettings::none()),
        (0.0, NoiseSettings::default()),
        (0.005, NoiseSettings::default()),
    ] {
        let settings = FakeRobotSettings {
            cop_lag_s: lag,
            noise,
            seed: 7,
            ..FakeRobotSettings::default()
        };
        let run = closed_loop(&robot, settings, Feedback::Measured, true, forward, 10.0);
        check(&run, &format!("lag {lag} s, noise {noise:?}"));
    }
}

#[test]
fn model_feedback_and_sample_replanning_walk_too() {
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    let settings = FakeRobotSettings {
        cop_lag_s: 0.0,
        noise: NoiseSettings::default(),
        seed: 1,
        ..FakeRobotSettings::default()
    };
    let run = closed_loop(&robot, settings, Feedback::Measured, false, forward, 10.0);
    check(&run, "replanning every 100 ms");
    // Open loop: the daemon ignores the estimate, so the robot's own stabilizer must track
    // the plan (a lagging, noisy robot).
    // The capture-point gain of 3 the fake robot's proportional stabilizer had before the
    // pole-placed one: k_zp alone.
    let stabilized = FakeRobotSettings {
        stabilizer: StabilizerSettings {
            k_zp: Some(3.0),
            k_zi: Some(0.0),
            k_zd: Some(0.0),
            ..StabilizerSettings::on()
        },
        cop_lag_s: 0.01,
        ..settings
    };
    let run = closed_loop(&robot, stabilized, Feedback::Model, true, forward, 10.0);
    check(&run, "model feedback, stabilized robot");
}

#[test]
fn open_loop_without_a_stabilizer_is_not_hidden() {
    // With model feedback the daemon ignores the robot: without a stabilizer the open-loop
    // pendulum drifts from the plan, and the fake robot must report it, not pass silently.
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    let settings = FakeRobotSettings {
        cop_lag_s: 0.01,
        noise: NoiseSettings::none(),
        seed: 1,
        ..FakeRobotSettings::default()
    };
    let run = closed_loop(&robot, settings, Feedback::Model, true, forward, 10.0);
    let s = &run.robot_stats;
    assert!(
        s.fallen || s.cop_violations > 0 || (run.final_com_m[0] - 1.7).abs() > 0.05,
        "{s:?} {:?}",
        run.final_com_m
    );
}

#[test]
fn commands_between_two_samples_walk_the_thesis_scenario_cleanly() {
    // A live teleop changes the command at any tick, not on the 100 ms grid of the scenario
    // file: the gait must still change phase on MPC samples, or the CoP leaves the sole
    // between two constrained samples.
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    let scenario =
        walkgen::sim::Scenario::load(&common::root().join("scenarios/thesis-2.3.1.toml")).unwrap();
    let run = closed_loop(
        &robot,
        FakeRobotSettings::default(),
        Feedback::Measured,
        true,
        |t| scenario.command_at(t - 0.033),
        // The daemon ramps the last command (0.3 m/s) down at 0.25 m/s^2 before the two steps
        // of the stop: 1.2 s more than the scenario file allows for.
        scenario.duration_s + 2.0,
    );
    let s = &run.robot_stats;
    assert!(
        !s.fallen && s.cop_violations + s.unreachable_steps == 0,
        "{s:?}"
    );
    assert_eq!(run.qp_failures, 0);
    assert!(s.min_cop_margin_m > 0.02, "{s:?}");
    assert!(run.steps >= 20 && run.standing, "{} steps", run.steps);
}

#[test]
fn pushes_at_every_phase_of_a_step_are_absorbed() {
    // 0.05 m/s sideways either way and 0.1 m/s forward, at ten instants spread over a step
    // (0.8 s) of a 0.2 m/s walk. (A 0.1 m/s push to the left early in a right single support
    // is not recoverable within HRP-2's step polygon: the robot falls, and the fake robot
    // says so.)
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    for dv in [(0.0, 0.05), (0.0, -0.05), (0.1, 0.0)] {
        for i in 0..10 {
            let t = 2.0 + i as f64 * 0.08;
            let run = closed_loop_pushed(
                &robot,
                FakeRobotSettings::default(),
                Feedback::Measured,
                true,
                |t| controller::TrunkVelocity {
                    vx_m_s: if (0.5..6.0).contains(&t) { 0.2 } else { 0.0 },
                    ..Default::default()
                },
                9.0,
                Some((t, walkgen::geometry::Vec2::new(dv.0, dv.1))),
            );
            let s = &run.robot_stats;
            assert!(
                !s.fallen && s.cop_violations + s.unreachable_steps == 0 && run.standing,
                "push {dv:?} at {t} s: {s:?}"
            );
        }
    }
}

#[test]
fn an_overrun_over_a_sample_does_not_swallow_its_replan() {
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let mut core = DaemonCore::new(
        &robot,
        CoreSettings {
            feedback: Feedback::Model,
            replan_every_tick: false,
            ..CoreSettings::defaults(&robot)
        },
    );
    let inputs = TickInputs::default();
    for tick in [0, 1, 19] {
        core.tick(tick, tick * 5_000_000, &inputs, solver.as_mut());
    }
    assert_eq!(core.counters().replans, 1);
    // Ticks 20 (a sample) and 21 are skipped: tick 22 replans in their place.
    core.tick(22, 22 * 5_000_000, &inputs, solver.as_mut());
    assert_eq!(core.counters().replans, 2);
    core.tick(23, 23 * 5_000_000, &inputs, solver.as_mut());
    assert_eq!(core.counters().replans, 2);
}

/// A tracker whose CoP lags: without the daemon's lead the measured loop falls from 0.05 s of
/// lag (the lag is outside the LMPC's model, and replanning every tick from the measured state
/// leaves it uncorrected); with the lead of `daemon.tracker_cop_lag_s = 0.05` it walks, without
/// a violation or a guard correction, against lags from 0.05 to 0.08 s (the lead tolerates a
/// lag it underestimates by that much), with the default noise. Measured beyond: against
/// 0.04 s and 0.03 s it walks but stops 0.05 and 0.11 m off the feet's middle (a lead that
/// overestimates the lag overshoots sideways), against 0.1 s it falls.
#[test]
fn measured_feedback_walks_on_a_lagging_tracker_with_the_cop_lead() {
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    let settings = |lag: f64| FakeRobotSettings {
        cop_lag_s: lag,
        noise: NoiseSettings::default(),
        seed: 7,
        ..FakeRobotSettings::default()
    };
    let uncompensated = closed_loop(
        &robot,
        settings(0.05),
        Feedback::Measured,
        true,
        forward,
        10.0,
    );
    assert!(
        uncompensated.robot_stats.fallen,
        "the 0.05 s lag no longer needs the lead: {:?}",
        uncompensated.robot_stats
    );
    for lag in [0.05, 0.06, 0.08] {
        let run = closed_loop_compensated(
            &robot,
            settings(lag),
            Feedback::Measured,
            true,
            forward,
            10.0,
            None,
            0.05,
        );
        check(&run, &format!("tracker lag {lag} s, lead 0.05 s"));
    }
    // The realistic tracker (saturation, pole-placed DCM stabilizer, one tick of delay, the
    // velocity filter, lag 0.05 s) with the lead, as the shipped configuration runs them, in
    // both feedback modes.
    for feedback in [Feedback::Measured, Feedback::Model] {
        let realistic = FakeRobotSettings {
            seed: 7,
            ..FakeRobotSettings::realistic()
        };
        let run =
            closed_loop_compensated(&robot, realistic, feedback, true, forward, 10.0, None, 0.05);
        check(
            &run,
            &format!("realistic tracker, lead 0.05 s, {feedback:?} feedback"),
        );
    }
}

#[test]
#[ignore = "a probe of the controller against the realistic plant: prints, asserts nothing"]
fn probe_falls_and_tracking_error_on_the_realistic_plant_by_lag_feedback_and_stabilizer() {
    // `cargo test --release --test physics probe_falls -- --ignored --nocapture`
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    println!(
        "10 s, 0.3 m/s forward from 1 to 7 s, FakeRobotSettings::realistic() (seed 7) but the lag"
    );
    println!(
        "| lag s | feedback | stabilizer | fell | reason | at s | max tracking error m | CoP sat. | CoP viol. | QP fail. | steps | final x m |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for lag in [0.0, 0.02, 0.04, 0.05, 0.06] {
        for feedback in [Feedback::Measured, Feedback::Model] {
            for stabilizer in [true, false] {
                let settings = FakeRobotSettings {
                    cop_lag_s: lag,
                    stabilizer: StabilizerSettings {
                        enabled: stabilizer,
                        ..StabilizerSettings::default()
                    },
                    seed: 7,
                    ..FakeRobotSettings::realistic()
                };
                let run = closed_loop(&robot, settings, feedback, true, forward, 10.0);
                let s = &run.robot_stats;
                println!(
                    "| {lag} | {feedback:?} | {} | {} | {} | {} | {:.4} | {} | {} | {} | {} | {:.3} |",
                    if stabilizer { "on" } else { "off" },
                    if s.fallen { "FELL" } else { "no" },
                    s.fall_reason.map_or("-".to_string(), |r| format!("{r:?}")),
                    s.fell_at_s.map_or("-".to_string(), |t| format!("{t:.3}")),
                    run.max_tracking_error_m,
                    s.cop_saturations,
                    s.cop_violations,
                    run.qp_failures,
                    run.steps,
                    run.final_com_m[0],
                );
            }
        }
    }
}

#[test]
#[ignore = "a probe of the controller against the sensing layers: prints, asserts nothing"]
fn probe_which_sensing_layer_fells_measured_feedback_without_a_stabilizer() {
    // `cargo test --release --test physics probe_which -- --ignored --nocapture`
    let robot = Robot::load(&common::root().join("robots/hrp2.toml")).unwrap();
    println!("10 s, 0.3 m/s, measured feedback, no stabilizer, saturation on, noise (seed 7)");
    println!("| lag s | delay ticks | velocity filter | fell | at s | max tracking error m |");
    println!("|---|---|---|---|---|---|");
    for lag in [0.0, 0.02, 0.04, 0.05, 0.06] {
        for (delay, filter) in [(0, 0.0), (1, 0.0), (0, 0.9), (1, 0.9)] {
            let settings = FakeRobotSettings {
                cop_lag_s: lag,
                saturate_cop: true,
                estimate_delay_ticks: delay,
                velocity_filter: filter,
                seed: 7,
                ..FakeRobotSettings::default()
            };
            let run = closed_loop(&robot, settings, Feedback::Measured, true, forward, 10.0);
            let s = &run.robot_stats;
            println!(
                "| {lag} | {delay} | {filter} | {} | {} | {:.4} |",
                if s.fallen { "FELL" } else { "no" },
                s.fell_at_s.map_or("-".to_string(), |t| format!("{t:.3}")),
                run.max_tracking_error_m,
            );
        }
    }
}
