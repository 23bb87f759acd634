//! The real walking controller closed-loop with the fake robot as its plant: the controller
//! replans every MPC sample from the fake robot's noisy estimate, and the fake robot tracks
//! the references with its CoP lag and checks them against its real soles.

use walkgen::controller::initial_configuration;
use walkgen::controller::{LipmState, TrunkVelocity, WalkingController};
use walkgen::fake_robot::{
    FakeRobot, FakeRobotSettings, FakeRobotStats, TrackedReference, TrackedSupport,
};
use walkgen::geometry::Vec2;
use walkgen::qp::SolverKind;
use walkgen::robot::Robot;

/// What a closed-loop run produced.
struct Outcome {
    stats: FakeRobotStats,
    /// Replans whose QP failed.
    qp_failures: usize,
    initial: LipmState,
    /// True state at the end.
    last: LipmState,
    /// Support of the last reference.
    last_support: TrackedSupport,
    /// Largest |CoM - reference CoM| over the run, metres.
    max_tracking_error_m: f64,
}

fn hrp2() -> Robot {
    Robot::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml"))
        .expect("robot loads")
}

/// Walks at `command` from 0.5 s to `stop_s`, stands until `duration_s`, with `push` (time,
/// velocity increment) applied once.
fn run(
    settings: FakeRobotSettings,
    command: TrunkVelocity,
    stop_s: f64,
    duration_s: f64,
    push: Option<(f64, Vec2)>,
) -> Outcome {
    let robot = hrp2();
    let (com0, left0, right0) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com0, left0, right0);
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let mut fake = FakeRobot::new(&robot, settings, com0);
    let dt = robot.timing.control_period_s;
    let per_sample = ctrl.ticks_per_sample();
    let push = push.map(|(t, dv)| ((t / dt).round() as u64, dv));
    let mut estimate = com0;
    let mut qp_failures = 0;
    let mut max_tracking_error_m: f64 = 0.0;
    let mut last_support = TrackedSupport::Double;
    for tick in 0..=(duration_s / dt).round() as u64 {
        let t_s = tick as f64 * dt;
        if let Some((_, dv)) = push.filter(|(at, _)| *at == tick) {
            fake.push(dv);
        }
        ctrl.advance(tick);
        if tick % per_sample == 0 {
            let walking = (0.5..stop_s).contains(&t_s);
            let c = if walking {
                command
            } else {
                TrunkVelocity::default()
            };
            qp_failures += usize::from(ctrl.replan(tick, estimate, c, solver.as_mut()).is_err());
        }
        // As the daemon publishes it: the plan at the end of this tick, the target the
        // tracker is to reach by the next one.
        let reference = TrackedReference::from(&ctrl.reference(tick + 1));
        last_support = reference.support;
        let planned = reference.com.expect("the controller sends its CoM");
        let truth = fake.true_state();
        let error = Vec2::new(truth.x[0] - planned.x[0], truth.y[0] - planned.y[0]).norm();
        max_tracking_error_m = max_tracking_error_m.max(error);
        estimate = fake.step(&reference, dt).com;
    }
    Outcome {
        stats: fake.stats(),
        qp_failures,
        initial: com0,
        last: fake.true_state(),
        last_support,
        max_tracking_error_m,
    }
}

fn forward(vx_m_s: f64) -> TrunkVelocity {
    TrunkVelocity {
        vx_m_s,
        ..TrunkVelocity::default()
    }
}

/// No violation, no fall, every replan solved, and the robot ends standing at rest.
fn assert_clean_walk_ending_standing(o: &Outcome, what: &str) {
    let s = &o.stats;
    assert_eq!(s.cop_violations, 0, "{what}: {:?}", s.first_violation);
    assert_eq!(s.unreachable_steps, 0, "{what}: {:?}", s.first_violation);
    assert!(!s.fallen, "{what}: {:?}", s.first_violation);
    assert_eq!(o.qp_failures, 0, "{what}");
    assert!(s.touchdowns >= 5, "{what}: {} touchdowns", s.touchdowns);
    assert_eq!(
        o.last_support,
        TrackedSupport::Double,
        "{what}: ends in double support"
    );
    let speed = o.last.x[1].hypot(o.last.y[1]);
    assert!(speed < 0.01, "{what}: ends at rest, not at {speed} m/s");
}

#[test]
fn the_controller_walks_forward_and_stops_on_the_fake_robot() {
    let (vx, stop_s) = (0.3, 8.5);
    let o = run(
        FakeRobotSettings::default(),
        forward(vx),
        stop_s,
        13.0,
        None,
    );
    assert_clean_walk_ending_standing(&o, "forward walk");
    let walked_m = o.last.x[0] - o.initial.x[0];
    let commanded_m = vx * (stop_s - 0.5);
    eprintln!(
        "forward walk: {walked_m:.3} m for {commanded_m:.3} m commanded, min CoP margin {:.4} m, \
         min step margin {:.4} m, min capture margin {:.4} m, max tracking error {:.4} m",
        o.stats.min_cop_margin_m,
        o.stats.min_step_margin_m,
        o.stats.min_capture_margin_m,
        o.max_tracking_error_m
    );
    assert!(
        (walked_m - commanded_m).abs() < 0.15 * commanded_m,
        "walked {walked_m} m"
    );
    assert!(
        (o.last.y[0] - o.initial.y[0]).abs() < 0.05,
        "no lateral drift: {}",
        o.last.y[0]
    );
    // The CoP stays inside the real soles by at least part of the 3 cm safety margin.
    assert!(
        o.stats.min_cop_margin_m > 0.0,
        "{}",
        o.stats.min_cop_margin_m
    );
}

#[test]
fn a_lateral_push_while_walking_is_absorbed() {
    let push = (3.05, Vec2::new(0.0, 0.1));
    let o = run(
        FakeRobotSettings::default(),
        forward(0.2),
        7.0,
        11.0,
        Some(push),
    );
    assert_clean_walk_ending_standing(&o, "push");
    let calm = run(FakeRobotSettings::default(), forward(0.2), 7.0, 11.0, None);
    eprintln!(
        "push: final y {:.3} m (unpushed {:.3} m), min capture margin {:.4} m (unpushed {:.4} m), \
         max tracking error {:.4} m",
        o.last.y[0],
        calm.last.y[0],
        o.stats.min_capture_margin_m,
        calm.stats.min_capture_margin_m,
        o.max_tracking_error_m
    );
    assert!(
        o.stats.min_capture_margin_m < calm.stats.min_capture_margin_m,
        "the push brought the capture point closer to the edge of the capture region"
    );
    assert!(
        o.last.y[0] - calm.last.y[0] > 0.05,
        "the push to the left moved the walk to the left"
    );
}

#[test]
fn an_unrecoverable_push_while_walking_fells_the_robot() {
    let push = (3.05, Vec2::new(0.0, 1.5));
    let o = run(
        FakeRobotSettings::default(),
        forward(0.2),
        7.0,
        5.0,
        Some(push),
    );
    assert!(o.stats.fallen);
    let first = o.stats.first_violation.expect("the fall is recorded");
    assert!(
        first.time_s >= 3.05 - 1e-9,
        "nothing before the push: {first:?}"
    );
}

#[test]
fn a_one_millisecond_tracker_lag_and_other_noise_seeds_are_tolerated() {
    // At 0.3 m/s the start overshoots to ~0.45 m/s with the CoP on the front of the safety
    // margin; 2 ms of lag already fells the robot for one seed in eight (measured), 1 ms none.
    for seed in 1..=4 {
        let settings = FakeRobotSettings {
            cop_lag_s: 0.001,
            seed,
            ..FakeRobotSettings::default()
        };
        let o = run(settings, forward(0.3), 5.0, 9.0, None);
        eprintln!(
            "lag 1 ms, seed {seed}: min CoP margin {:.4} m, min capture margin {:.4} m, max \
             tracking error {:.4} m",
            o.stats.min_cop_margin_m, o.stats.min_capture_margin_m, o.max_tracking_error_m
        );
        assert_clean_walk_ending_standing(&o, &format!("lag 1 ms, seed {seed}"));
    }
}
