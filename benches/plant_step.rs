//! The fake robot's step on the realistic tracker, with the point-mass body (the baseline)
//! and with the multi-body body (waist iteration and leg IK, central differences, inverse
//! dynamics, the two CoPs), in the same run: the references of a closed-loop walk of the
//! daemon's core on each scenario are recorded once, then both bodies step through them,
//! bodies interleaved, [`ROUNDS`] rounds, samples pooled; p50 / p99 / max in microseconds.

use std::path::PathBuf;
use std::time::Instant;

use walkgen::controller::initial_configuration;
use walkgen::daemon::{DaemonCore, TickInputs};
use walkgen::fake_robot::{FakeRobot, FakeRobotSettings, PlantBody, TrackedReference, WholeBody};
use walkgen::msg::{COM_STATE_VALID, ComState, VelocityCommand};
use walkgen::robot::Robot;
use walkgen::sim::{Scenario, TrackerSetup};

const SCENARIOS: [&str; 2] = ["scenarios/thesis-2.3.1.toml", "scenarios/rotation.toml"];
const ROUNDS: usize = 5;
const COMMAND: &str = "cargo bench --bench plant_step";

/// The references the daemon's core publishes on `scenario` closed with the point-mass
/// tracker plant.
fn references(scenario: &Scenario, robot: &Robot) -> Vec<TrackedReference> {
    let setup = TrackerSetup::of(scenario, robot).expect("the scenario's tracker setup");
    let mut core = DaemonCore::new(robot, setup.core);
    let (com, _, _) = initial_configuration(robot);
    let mut body = FakeRobot::new(robot, setup.plant, com);
    let mut solver = scenario.build_solver(robot);
    let dt = robot.timing.control_period_s;
    let h = robot.com_height_m;
    let stamp = |tick: u64| 1_000 + (tick as f64 * dt * 1e9).round() as u64;
    let mut state = ComState::new(1, stamp(0), COM_STATE_VALID, &com, h);
    let mut out = Vec::new();
    for tick in 0..=(scenario.duration_s / dt).round() as u64 {
        let inputs = TickInputs {
            command: Some(VelocityCommand::new(
                tick + 1,
                stamp(tick),
                scenario.command_at(tick as f64 * dt),
            )),
            state: Some(state),
        };
        core.tick(tick, stamp(tick), &inputs, solver.as_mut());
        let reference = TrackedReference::from(core.reference());
        let estimate = body.step(&reference, dt);
        state = ComState::new(tick + 2, stamp(tick + 1), COM_STATE_VALID, &estimate.com, h);
        out.push(reference);
    }
    out
}

fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    println!("# walkgen: one fake-robot step (5 ms of plant), point-mass vs multi-body body");
    println!("# reproduce: {COMMAND}");
    println!("# {ROUNDS} rounds, bodies interleaved, samples pooled; times in microseconds");
    println!();
    println!(
        "{:<28} {:<10} {:>6} {:>9} {:>9} {:>9}",
        "scenario", "body", "steps", "p50_us", "p99_us", "max_us"
    );
    for rel in SCENARIOS {
        let path = root.join(rel);
        let scenario = Scenario::load(&path).expect("scenario loads");
        let robot_path = scenario.robot_path(&path, None);
        let robot = Robot::load(&robot_path).expect("robot loads");
        let refs = references(&scenario, &robot);
        let dt = robot.timing.control_period_s;
        let (com, _, _) = initial_configuration(&robot);
        let bodies = [PlantBody::Lipm, PlantBody::MultiBody];
        let mut samples: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        for _ in 0..ROUNDS {
            for (body, pool) in bodies.iter().zip(samples.iter_mut()) {
                let settings = FakeRobotSettings {
                    body: *body,
                    ..FakeRobotSettings::realistic()
                };
                let mut fake = FakeRobot::new(&robot, settings, com);
                if let Some(w) =
                    WholeBody::for_settings(&settings, &robot_path, &robot).expect("the URDF loads")
                {
                    fake = fake.with_whole_body(w);
                }
                for r in &refs {
                    let start = Instant::now();
                    fake.step(r, dt);
                    pool.push(start.elapsed().as_secs_f64() * 1e6);
                }
            }
        }
        for (body, pool) in bodies.iter().zip(samples.iter_mut()) {
            pool.sort_by(f64::total_cmp);
            println!(
                "{:<28} {:<10} {:>6} {:>9.2} {:>9.2} {:>9.2}",
                rel,
                format!("{body:?}"),
                pool.len(),
                quantile(pool, 0.5),
                quantile(pool, 0.99),
                pool.last().copied().unwrap_or(f64::NAN)
            );
        }
    }
}
