//! Behaviour of the fake robot on hand-made references (the closed loop with the controller is
//! in `tests/physics/fake_robot.rs`).

use super::*;
use crate::controller::FootState;
use crate::geometry::Pose2;

const DT: f64 = 0.005;

fn hrp2() -> Robot {
    Robot::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../robots/hrp2.toml"
    )))
    .expect("robot loads")
}

fn quiet(cop_lag_s: f64) -> FakeRobotSettings {
    FakeRobotSettings {
        cop_lag_s,
        noise: NoiseSettings::none(),
        ..FakeRobotSettings::default()
    }
}

fn foot(x_m: f64, y_m: f64, yaw_rad: f64) -> FootState {
    FootState {
        pose: Pose2::new(x_m, y_m, yaw_rad),
        height_m: 0.0,
        velocity_m_s: Vec2::zeros(),
    }
}

/// Standing on feet at `(0, +-d/2)`, CoP at `cop_m`.
fn standing(robot: &Robot, cop_m: Vec2) -> TrackedReference {
    let d = 0.5 * robot.feet_distance_m;
    TrackedReference {
        cop_m,
        left: foot(0.0, d, 0.0),
        right: foot(0.0, -d, 0.0),
        support: TrackedSupport::Double,
        trunk_yaw_rad: 0.0,
        com: None,
        com_z: None,
    }
}

#[test]
fn the_actual_cop_lags_a_ramp_by_the_time_constant() {
    let robot = hrp2();
    for lag in [0.0, 0.01, 0.03] {
        let mut fake = FakeRobot::new(&robot, quiet(lag), LipmState::at_rest(0.0, 0.0));
        let rate_m_s = 0.1;
        let mut reference = standing(&robot, Vec2::zeros());
        for k in 0..100 {
            reference.cop_m = Vec2::new(rate_m_s * k as f64 * DT, 0.0);
            fake.step(&reference, DT);
        }
        // The reference ramps between ticks, so after many time constants a first-order
        // lag trails it by exactly tau.
        let delay_s = (reference.cop_m.x - fake.cop_m().x) / rate_m_s;
        if lag == 0.0 {
            assert_eq!(fake.cop_m(), reference.cop_m);
        } else {
            assert!((delay_s - lag).abs() < 1e-6, "lag {lag}: {delay_s}");
        }
        assert_eq!(fake.stats().cop_violations, 0);
    }
}

#[test]
fn noise_is_reproducible_for_a_seed_and_has_the_set_spread() {
    let robot = hrp2();
    let run = |seed: u64| {
        let settings = FakeRobotSettings {
            seed,
            ..FakeRobotSettings::default()
        };
        let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, 0.0));
        let reference = standing(&robot, Vec2::zeros());
        (0..4000)
            .map(|_| {
                let e = fake.step(&reference, DT);
                (e.com, fake.true_state())
            })
            .collect::<Vec<_>>()
    };
    let (a, b, c) = (run(1), run(1), run(2));
    assert_eq!(a, b, "same seed, same estimates");
    assert!(
        a.iter().zip(&c).all(|(x, y)| x.0 != y.0),
        "another seed, other noise"
    );
    assert_eq!(
        a.iter().map(|s| s.1).collect::<Vec<_>>(),
        c.iter().map(|s| s.1).collect::<Vec<_>>(),
        "the noise does not act on the true state"
    );
    let stds = NoiseSettings::default();
    for (i, expected) in [
        stds.position_std_m,
        stds.velocity_std_m_s,
        stds.acceleration_std_m_s2,
    ]
    .into_iter()
    .enumerate()
    {
        let errors: Vec<f64> = a.iter().map(|(m, t)| m.y[i] - t.y[i]).collect();
        let n = errors.len() as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
        // 4000 draws: relative standard error of the spread 1.1 %.
        assert!(
            (std / expected - 1.0).abs() < 0.05,
            "component {i}: {std} vs {expected}"
        );
        assert!(
            mean.abs() < 4.0 * expected / n.sqrt(),
            "component {i}: mean {mean}"
        );
    }
}

#[test]
fn a_cop_outside_the_real_support_is_counted_once_per_reference() {
    let robot = hrp2();
    let mut fake = FakeRobot::new(&robot, quiet(0.0), LipmState::at_rest(0.0, 0.0));
    // Between the feet: inside the double-support hull.
    fake.step(&standing(&robot, Vec2::zeros()), DT);
    assert_eq!(fake.stats().cop_violations, 0);
    // The same point in single support on the left foot is outside its sole.
    let mut single = standing(&robot, Vec2::zeros());
    single.support = TrackedSupport::SingleLeft;
    fake.step(&single, DT);
    // In front of the toes, standing: 1 cm beyond the front edge of the soles.
    let front_m = robot.sole.center_offset_m.x + 0.5 * robot.sole.length_m;
    fake.step(&standing(&robot, Vec2::new(front_m + 0.01, 0.0)), DT);
    // On the front edge: inside within the tolerance.
    fake.step(&standing(&robot, Vec2::new(front_m, 0.0)), DT);
    let stats = fake.stats();
    assert_eq!(stats.cop_violations, 2);
    // From between the feet to the inner edge of the left sole.
    let inner_m =
        0.5 * robot.feet_distance_m + robot.sole.center_offset_m.y - 0.5 * robot.sole.width_m;
    assert!((stats.min_cop_margin_m + inner_m.max(0.01)).abs() < 1e-9);
    match stats.first_violation {
        Some(Violation {
            time_s,
            kind: ViolationKind::CopOutsideSupport { cop_m, margin_m },
        }) => {
            assert_eq!(time_s, DT);
            assert_eq!(cop_m, Vec2::zeros());
            assert!((margin_m + inner_m).abs() < 1e-9, "{margin_m}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_landing_outside_the_step_polygon_or_turned_too_far_is_unreachable() {
    let robot = hrp2();
    let d = robot.feet_distance_m;
    // Landings of the right foot, the left one at (0, d/2): 0.25 m to its right is inside the
    // step polygon (0.2 to 0.4 m), d = 0.19 m (side by side in half-sitting) is not.
    let y = 0.5 * d - 0.25;
    let cases = [
        (Pose2::new(0.2, y, 0.0), false),
        (Pose2::new(0.0, -0.5 * d, 0.0), true),
        (Pose2::new(0.5, y, 0.0), true),
        (Pose2::new(0.0, 0.5 * d - 0.1, 0.0), true),
        (Pose2::new(0.1, y, robot.max_feet_angle_rad - 1e-3), false),
        (Pose2::new(0.1, y, robot.max_feet_angle_rad + 1e-3), true),
    ];
    for (landing, unreachable) in cases {
        let mut fake = FakeRobot::new(&robot, quiet(0.0), LipmState::at_rest(0.0, 0.0));
        let mut r = standing(&robot, Vec2::new(0.0, 0.5 * d));
        r.support = TrackedSupport::SingleLeft;
        r.right.height_m = 0.05;
        fake.step(&r, DT);
        fake.step(&r, DT);
        r.support = TrackedSupport::Double;
        r.right = FootState {
            pose: landing,
            ..r.left
        };
        fake.step(&r, DT);
        fake.step(&r, DT);
        let stats = fake.stats();
        assert_eq!(stats.touchdowns, 1, "{landing:?}");
        assert_eq!(
            stats.unreachable_steps,
            u64::from(unreachable),
            "{landing:?}"
        );
        if unreachable {
            let Some(Violation {
                time_s,
                kind: ViolationKind::UnreachableStep { foot, check },
            }) = stats.first_violation
            else {
                panic!("{:?}", stats.first_violation);
            };
            assert_eq!((time_s, foot), (2.0 * DT, Foot::Right));
            let relative = landing.position_m - Vec2::new(0.0, 0.5 * d);
            assert!((check.relative_m - relative).norm() < 1e-12);
        }
    }
}

#[test]
fn a_sideways_push_of_1_5_m_s_fells_the_robot_and_the_fall_is_latched() {
    let robot = hrp2();
    let mut fake = FakeRobot::new(&robot, quiet(0.0), LipmState::at_rest(0.0, 0.0));
    let r = standing(&robot, Vec2::zeros());
    fake.step(&r, DT);
    fake.push(Vec2::new(0.0, 1.5));
    fake.step(&r, DT);
    let stats = fake.stats();
    assert!(stats.fallen);
    assert!(matches!(
        stats.first_violation,
        Some(Violation {
            kind: ViolationKind::Fallen { .. },
            ..
        })
    ));
    // Pushed back towards the feet, it stays fallen.
    let state = fake.true_state();
    fake.push(Vec2::new(-state.x[1], -state.y[1]));
    for _ in 0..10 {
        fake.step(&r, DT);
    }
    assert!(fake.stats().fallen);
    assert_eq!(fake.stats().first_violation, stats.first_violation);
}

#[test]
fn a_fallen_robot_lies_where_it_reaches_the_ground_whatever_it_is_asked_to_track() {
    let robot = hrp2();
    let mut fake = FakeRobot::new(&robot, quiet(0.05), LipmState::at_rest(0.0, 0.0));
    let r = standing(&robot, Vec2::zeros());
    fake.step(&r, DT);
    fake.push(Vec2::new(0.0, 1.5));
    fake.step(&r, DT);
    let fell_at_s = fake.stats().fell_at_s.expect("fallen");
    // Falling for FALL_TO_GROUND_S: the pendulum goes on.
    let falling = (fell_at_s / DT).round() as usize;
    let ground = falling + (FALL_TO_GROUND_S / DT).round() as usize;
    for _ in falling..ground {
        fake.step(&r, DT);
    }
    let lying = fake.true_state();
    assert!(lying.y[0] > 0.5 * FALL_TO_GROUND_S * 1.5, "{lying:?}");
    // 10 s of references and pushes later: where it reached the ground, at rest.
    let elsewhere = standing(&robot, Vec2::new(0.3, -0.2));
    let first = fake.step(&elsewhere, DT).com;
    assert_eq!([first.x[1], first.y[1], first.x[2], first.y[2]], [0.0; 4]);
    assert_eq!([first.x[0], first.y[0]], [lying.x[0], lying.y[0]]);
    for k in 0..2000 {
        if k % 100 == 0 {
            fake.push(Vec2::new(1.0, 1.0));
        }
        assert_eq!(fake.step(&elsewhere, DT).com, first, "step {k}");
    }
    assert_eq!(fake.stats().steps as usize, ground + 2001);
}

#[test]
fn a_small_push_is_no_fall_but_drifting_without_steps_is() {
    let robot = hrp2();
    let mut fake = FakeRobot::new(&robot, quiet(0.0), LipmState::at_rest(0.0, 0.0));
    let r = standing(&robot, Vec2::zeros());
    fake.push(Vec2::new(0.1, 0.0));
    // The references keep the CoP under the feet and never step: the CoM drifts forwards.
    let mut fell_at_s = None;
    for _ in 0..400 {
        fake.step(&r, DT);
        if fake.stats().fallen && fell_at_s.is_none() {
            fell_at_s = Some(fake.time_s());
        }
    }
    let fell_at_s = fell_at_s.expect("the drifting robot falls");
    // xi(t) = xi0 exp(omega t), xi0 = 0.1 / omega; it falls when xi passes the front of the
    // farthest sole reachable in one step (step polygon front x plus the sole's front).
    let omega = (crate::model::GRAVITY_M_S2 / robot.com_height_m).sqrt();
    let front_m = robot
        .step_polygon(Foot::Left)
        .vertices()
        .iter()
        .map(|v| v.x)
        .fold(f64::NEG_INFINITY, f64::max)
        + robot.sole.center_offset_m.x
        + 0.5 * robot.sole.length_m;
    let expected_s = (front_m / (0.1 / omega)).ln() / omega;
    assert!(
        (fell_at_s - expected_s).abs() <= DT,
        "{fell_at_s} vs {expected_s}"
    );
    assert!(fell_at_s > 0.5, "a small push is not an immediate fall");
}
