//! The layers of the realistic plant, each on its own: the CoP lag, the saturation at the
//! soles, the stabilizer and its pole placement, the estimate delay, the velocity filter and
//! the emergency fall. Every test asserts physics on the fake robot's own clock.

use super::*;
use crate::controller::FootState;
use crate::geometry::Pose2;
use crate::model::GRAVITY_M_S2;
use crate::support::SupportPolygon;
use nalgebra::Matrix3;

const DT: f64 = 0.005;

fn hrp2() -> Robot {
    Robot::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../robots/hrp2.toml"
    )))
    .expect("robot loads")
}

fn omega(robot: &Robot) -> f64 {
    (GRAVITY_M_S2 / robot.com_height_m).sqrt()
}

/// The ideal plant without noise.
fn ideal() -> FakeRobotSettings {
    FakeRobotSettings {
        noise: NoiseSettings::none(),
        ..FakeRobotSettings::default()
    }
}

fn foot(x_m: f64, y_m: f64) -> FootState {
    FootState {
        pose: Pose2::new(x_m, y_m, 0.0),
        height_m: 0.0,
        velocity_m_s: Vec2::zeros(),
    }
}

/// Feet at `(0, +-d/2)`, CoP at `cop_m`, the CoM referenced at rest at `com_m` when given.
fn reference(
    robot: &Robot,
    support: TrackedSupport,
    cop_m: Vec2,
    com_m: Option<Vec2>,
) -> TrackedReference {
    let d = 0.5 * robot.feet_distance_m;
    TrackedReference {
        cop_m,
        left: foot(0.0, d),
        right: foot(0.0, -d),
        support,
        trunk_yaw_rad: 0.0,
        com: com_m.map(|c| LipmState::at_rest(c.x, c.y)),
        com_z: None,
    }
}

/// Front edge of the soles (feet at x = 0), metres.
fn toe_m(robot: &Robot) -> f64 {
    robot.sole.center_offset_m.x + 0.5 * robot.sole.length_m
}

#[test]
fn the_lagged_cop_reaches_63_percent_of_a_step_after_one_time_constant() {
    let robot = hrp2();
    // tau + dt/2 = 10 ticks: the command ramps over the first tick, so the response of the
    // lag is that of a step delayed by half a tick (to 4e-4).
    let tau = 0.0475;
    let settings = FakeRobotSettings {
        cop_lag_s: tau,
        ..ideal()
    };
    let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, 0.0));
    let step_m = 0.02;
    let r = reference(&robot, TrackedSupport::Double, Vec2::new(step_m, 0.0), None);
    for k in 1..=40 {
        fake.step(&r, DT);
        let t = k as f64 * DT;
        // The lag of a ramp over [0, dt] then held: 1 - (tau/dt)(exp(dt/tau) - 1) exp(-t/tau).
        let exact = 1.0 - (tau / DT) * ((DT / tau).exp() - 1.0) * (-t / tau).exp();
        let fraction = fake.cop_m().x / step_m;
        assert!(
            (fraction - exact).abs() < 1e-9,
            "tick {k}: {fraction} vs {exact}"
        );
        if k == 10 {
            assert!(
                (fraction - (1.0 - (-1.0f64).exp())).abs() < 1e-3,
                "{fraction}"
            );
        }
        assert_eq!(fake.cop_m().y, 0.0);
    }
    assert_eq!(fake.stats().cop_saturations, 0);
}

#[test]
fn the_saturated_cop_stays_inside_the_real_sole_and_each_clamp_is_counted() {
    let robot = hrp2();
    let mut soles = SupportPolygon::of_soles(&robot, 0.0);
    let d = 0.5 * robot.feet_distance_m;
    let feet = [Pose2::new(0.0, d, 0.0), Pose2::new(0.0, -d, 0.0)];
    for lag in [0.0, 0.05] {
        let settings = FakeRobotSettings {
            cop_lag_s: lag,
            saturate_cop: true,
            ..ideal()
        };
        let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, d));
        // Standing with the CoP between the feet (outside either sole), then single support
        // on the left foot with the CoP 3 cm in front of its toe for 10 ticks: the CoP is
        // carried into the sole at the lift-off and held at its front edge.
        let between = reference(&robot, TrackedSupport::Double, Vec2::zeros(), None);
        for _ in 0..5 {
            fake.step(&between, DT);
        }
        assert_eq!(fake.stats().cop_saturations, 0);
        let ahead = Vec2::new(toe_m(&robot) + 0.03, d);
        let single = reference(&robot, TrackedSupport::SingleLeft, ahead, None);
        for k in 1..=10 {
            fake.step(&single, DT);
            let margin = soles.signed_distance_m(Some(Foot::Left), &feet, fake.cop_m());
            assert!(margin >= -1e-9, "lag {lag}, tick {k}: {margin}");
            assert_eq!(fake.stats().cop_saturations, k);
        }
        if lag == 0.0 {
            assert!((fake.cop_m() - Vec2::new(toe_m(&robot), d)).norm() < 1e-12);
        } else {
            assert!(
                fake.cop_m().x > 0.0,
                "moving to the toe: {:?}",
                fake.cop_m()
            );
        }
        assert_eq!(
            fake.stats().cop_violations,
            10,
            "the referenced CoP is still a violation"
        );
        // Back between the feet, standing: inside the hull, no clamp.
        fake.step(&between, DT);
        assert_eq!(fake.stats().cop_saturations, 10);
        // Without the saturation the CoP follows the command out of the sole.
        let mut open = FakeRobot::new(
            &robot,
            FakeRobotSettings {
                cop_lag_s: lag,
                ..ideal()
            },
            LipmState::at_rest(0.0, d),
        );
        // (Until it falls: then it lies on the ground.)
        let margin = (0..40)
            .map(|_| {
                open.step(&single, DT);
                soles.signed_distance_m(Some(Foot::Left), &feet, open.cop_m())
            })
            .fold(f64::INFINITY, f64::min);
        assert!(margin < -1e-3, "lag {lag}: {margin}");
        assert_eq!(open.stats().cop_saturations, 0);
    }
}

/// The closed loop of the DCM error `e`, its integral `I` and the CoP error `e_p` under the
/// stabilizer's law `u = k_zp e + k_zi I + k_zd omega (e - e_p)` and a lag of rate `omega_z`:
/// `I' = e`, `e' = omega (e - e_p)`, `e_p' = omega_z (u - e_p)`.
fn closed_loop(g: StabilizerGains, omega: f64, omega_z: f64) -> Matrix3<f64> {
    let u = [g.k_zi, g.k_zp + omega * g.k_zd, -omega * g.k_zd];
    #[rustfmt::skip]
    let m = Matrix3::new(
        0.0, 1.0, 0.0,
        0.0, omega, -omega,
        omega_z * u[0], omega_z * u[1], omega_z * (u[2] - 1.0),
    );
    m
}

#[test]
fn the_pole_placement_gives_the_closed_loop_the_requested_eigenvalues() {
    let robot = hrp2();
    let w = omega(&robot);
    for (poles, omega_z) in [
        ([-10.0, -5.0, -1.0], 10.0),
        ([-10.0, -5.0, -1.0], 20.0),
        ([-8.0, -4.0, -3.0], 25.0),
    ] {
        let g = StabilizerGains::placed(poles, w, omega_z);
        let mut eig: Vec<_> = closed_loop(g, w, omega_z)
            .complex_eigenvalues()
            .iter()
            .copied()
            .collect();
        eig.sort_by(|a, b| a.re.total_cmp(&b.re));
        for (e, p) in eig.iter().zip(poles) {
            assert!(
                (e.re - p).abs() < 1e-6 && e.im.abs() < 1e-6,
                "{poles:?}: {eig:?}"
            );
        }
    }
    // HRP-2 (h = 0.814 m, omega = 3.4715 /s) with the defaults: k_zp 2.872, k_zi 1.440,
    // k_zd 0.273, i.e. mc_rtc's K_p 6.5, K_i 50 (T_i 10 s), K_d 0.947.
    let g = StabilizerSettings::on().gains(w);
    let [kp, ki, kd] = g.dcm_gains(w, 10.0);
    eprintln!("HRP-2 omega {w:.4}: {g:?}; DCM gains K_p {kp:.3} K_i {ki:.3} K_d {kd:.3}");
    assert!(
        (g.k_zp - 2.8724).abs() < 1e-4 && (g.k_zi - 1.4403).abs() < 1e-4,
        "{g:?}"
    );
    assert!((g.k_zd - 0.2728).abs() < 1e-4, "{g:?}");
    // K_p = (alpha beta + beta gamma + gamma alpha) / omega_z and K_i = -alpha beta gamma T_i
    // / omega_z: omega drops out of both.
    assert!(
        (kp - 6.5).abs() < 1e-9 && (ki - 50.0).abs() < 1e-9,
        "{kp} {ki}"
    );
}

#[test]
fn the_plant_with_the_design_lag_decays_at_the_slowest_placed_pole() {
    // The fake robot with the lag the gains are placed for (omega_z 10 /s) and no forgetting:
    // after the fast modes have died out, a DCM error decays as exp(-t), the pole at -1.
    let robot = hrp2();
    let settings = FakeRobotSettings {
        cop_lag_s: 0.1,
        stabilizer: StabilizerSettings {
            integral_time_s: 1e9,
            ..StabilizerSettings::on()
        },
        ..ideal()
    };
    let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, 0.0));
    let r = reference(
        &robot,
        TrackedSupport::Double,
        Vec2::zeros(),
        Some(Vec2::zeros()),
    );
    fake.step(&r, DT);
    fake.push(Vec2::new(0.02, 0.0));
    let error_at = |fake: &mut FakeRobot, ticks: usize| {
        for _ in 0..ticks {
            fake.step(&r, DT);
        }
        fake.capture_point_m().x
    };
    let e2 = error_at(&mut fake, 400);
    let e3 = error_at(&mut fake, 200);
    let rate = (e3 / e2).ln();
    assert!(
        (rate + 1.0).abs() < 0.05,
        "decay rate {rate} /s ({e2}, {e3})"
    );
    assert!(!fake.stats().fallen);
}

#[test]
fn the_stabilizer_brings_a_dcm_error_back_and_without_it_the_error_diverges() {
    let robot = hrp2();
    let w = omega(&robot);
    let r = reference(
        &robot,
        TrackedSupport::Double,
        Vec2::zeros(),
        Some(Vec2::zeros()),
    );
    let push_m_s = 0.05;
    let run = |stabilizer: StabilizerSettings| {
        let settings = FakeRobotSettings {
            stabilizer,
            ..FakeRobotSettings::realistic()
        };
        let settings = FakeRobotSettings {
            noise: NoiseSettings::none(),
            ..settings
        };
        let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, 0.0));
        fake.step(&r, DT);
        fake.push(Vec2::new(push_m_s, 0.0));
        let errors: Vec<f64> = (0..1000)
            .map(|_| {
                fake.step(&r, DT);
                fake.capture_point_m().norm()
            })
            .collect();
        (errors, fake.stats())
    };
    let initial = push_m_s / w;
    let (on, stats) = run(StabilizerSettings::on());
    assert!(on.iter().all(|e| *e < 1.5 * initial), "bounded");
    assert!(
        on[999] < 0.05 * initial,
        "after 5 s: {} of {initial}",
        on[999]
    );
    assert!(!stats.fallen && stats.cop_saturations == 0, "{stats:?}");
    let (off, stats) = run(StabilizerSettings::default());
    // The open pendulum: the error grows as exp(omega t), 30 times in 1 s, until the capture
    // point leaves the feet and the robot falls, within the second.
    let largest = off.iter().copied().fold(0.0, f64::max);
    assert!(largest > 5.0 * initial, "{largest} of {initial}");
    assert!(stats.fell_at_s.is_some_and(|t| t < 1.0), "{stats:?}");
    // Gains all zero is the open plant too.
    let zero = StabilizerSettings {
        k_zp: Some(0.0),
        k_zi: Some(0.0),
        k_zd: Some(0.0),
        ..StabilizerSettings::on()
    };
    assert_eq!(run(zero).0, off);
}

#[test]
fn the_estimate_is_the_state_after_the_previous_tick() {
    let robot = hrp2();
    let settings = FakeRobotSettings {
        cop_lag_s: 0.02,
        estimate_delay_ticks: 1,
        ..ideal()
    };
    let initial = LipmState::at_rest(0.0, 0.0);
    let mut fake = FakeRobot::new(&robot, settings, initial);
    let mut previous = (0.0, initial);
    for k in 0..50 {
        if k == 10 {
            fake.push(Vec2::new(0.1, -0.05));
        }
        let x = 0.002 * k as f64;
        let r = reference(&robot, TrackedSupport::Double, Vec2::new(x, 0.0), None);
        let estimate = fake.step(&r, DT);
        assert_eq!((estimate.time_s, estimate.com), previous, "tick {k}");
        previous = (fake.time_s(), fake.true_state());
    }
    // Two ticks late: the state of two steps before.
    let settings = FakeRobotSettings {
        estimate_delay_ticks: 2,
        ..settings
    };
    let mut fake = FakeRobot::new(&robot, settings, initial);
    let r = reference(&robot, TrackedSupport::Double, Vec2::new(0.01, 0.0), None);
    let mut truth = vec![initial];
    for k in 0..10 {
        let estimate = fake.step(&r, DT);
        truth.push(fake.true_state());
        assert_eq!(
            estimate.com,
            truth[(k + 1usize).saturating_sub(2)],
            "tick {k}"
        );
    }
}

#[test]
fn the_velocity_filter_follows_a_velocity_step_as_its_recursion() {
    let robot = hrp2();
    let settings = FakeRobotSettings {
        velocity_filter: 0.9,
        ..ideal()
    };
    let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, 0.0));
    // The push is a step of the true velocity, which then stays constant: the referenced CoP
    // moves under the CoM (the pendulum is not accelerated).
    fake.push(Vec2::new(0.1, 0.0));
    let mut filtered = 0.0;
    for k in 1..=60 {
        let cop = Vec2::new(0.1 * k as f64 * DT, 0.0);
        let estimate = fake.step(&reference(&robot, TrackedSupport::Double, cop, None), DT);
        let truth = fake.true_state();
        filtered = 0.9 * filtered + 0.1 * truth.x[1];
        assert!((estimate.com.x[1] - filtered).abs() < 1e-15, "tick {k}");
        // Position and acceleration are not filtered.
        assert_eq!(
            (estimate.com.x[0], estimate.com.x[2]),
            (truth.x[0], truth.x[2])
        );
        // The step response 1 - 0.9^k.
        assert!((truth.x[1] - 0.1).abs() < 1e-12);
        let step = 1.0 - 0.9f64.powi(k);
        assert!(
            (estimate.com.x[1] / truth.x[1] - step).abs() < 1e-9,
            "tick {k}: {} vs {step}",
            estimate.com.x[1] / truth.x[1]
        );
    }
    // At a 5 ms tick, 22 ticks (0.11 s) to 90 %.
    assert!(filtered > 0.09);
}

#[test]
fn the_acceleration_published_is_the_pendulum_one_at_the_actual_cop() {
    let robot = hrp2();
    let w2 = GRAVITY_M_S2 / robot.com_height_m;
    let mut fake = FakeRobot::new(
        &robot,
        FakeRobotSettings::realistic(),
        LipmState::at_rest(0.0, 0.0),
    );
    let r = reference(
        &robot,
        TrackedSupport::Double,
        Vec2::new(0.03, 0.01),
        Some(Vec2::zeros()),
    );
    for _ in 0..20 {
        fake.step(&r, DT);
        let s = fake.true_state();
        let p = fake.cop_m();
        assert!((s.x[2] - w2 * (s.x[0] - p.x)).abs() < 1e-12);
        assert!((s.y[2] - w2 * (s.y[0] - p.y)).abs() < 1e-12);
    }
}

#[test]
fn the_emergency_fall_fires_after_the_set_time_at_the_border_and_not_before() {
    let robot = hrp2();
    let d = 0.5 * robot.feet_distance_m;
    let settings = FakeRobotSettings {
        saturate_cop: true,
        ..ideal()
    };
    assert_eq!(settings.cop_hold_fall_s, 0.1);
    let ahead = Vec2::new(toe_m(&robot) + 0.03, d);
    let inside = Vec2::new(0.0, d);
    let single = |cop| reference(&robot, TrackedSupport::SingleLeft, cop, None);
    let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, d));
    // 0.1 s held at the toe: not yet.
    for _ in 0..20 {
        fake.step(&single(ahead), DT);
    }
    assert!(!fake.stats().fallen, "{:?}", fake.stats());
    fake.step(&single(ahead), DT);
    let stats = fake.stats();
    assert!(stats.fallen);
    assert_eq!(stats.fall_reason, Some(FallReason::CopHeldAtBorder));
    assert!(
        (stats.fell_at_s.expect("fell") - 21.0 * DT).abs() < 1e-12,
        "{stats:?}"
    );
    match stats.first_violation.map(|v| v.kind) {
        Some(ViolationKind::CopOutsideSupport { .. }) => {}
        other => panic!("the referenced CoP was the first violation: {other:?}"),
    }
    match stats.fall.map(|v| v.kind) {
        Some(ViolationKind::CopHeldAtBorder {
            cop_m,
            commanded_cop_m,
            held_s,
        }) => {
            assert!((cop_m - Vec2::new(toe_m(&robot), d)).norm() < 1e-12);
            assert_eq!(commanded_cop_m, ahead);
            assert!((held_s - 21.0 * DT).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    assert!(
        stats.min_capture_margin_m > 0.0,
        "the capture point did not fire: {stats:?}"
    );
    // A command back inside resets the time held.
    let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, d));
    for cop in [ahead; 15].into_iter().chain([inside]).chain([ahead; 15]) {
        fake.step(&single(cop), DT);
    }
    assert!(!fake.stats().fallen, "{:?}", fake.stats());
    // Off with a hold time of 0; a longer hold time waits longer.
    for (hold_s, falls_after) in [(0.0, None), (0.05, Some(11)), (0.2, Some(41))] {
        let settings = FakeRobotSettings {
            cop_hold_fall_s: hold_s,
            ..settings
        };
        let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, d));
        let mut fell = None;
        for k in 1..=45 {
            fake.step(&single(ahead), DT);
            if fake.stats().fallen && fell.is_none() {
                fell = Some(k);
            }
        }
        assert_eq!(fell, falls_after, "hold {hold_s}");
    }
    // The CoP inside its sole but near the border, with the command inside: no fall.
    let near = Vec2::new(toe_m(&robot) - 0.01, d);
    let mut fake = FakeRobot::new(&robot, settings, LipmState::at_rest(0.0, d));
    for _ in 0..40 {
        fake.step(&single(near), DT);
    }
    assert!(!fake.stats().fallen);
}

#[test]
fn a_capture_point_fall_says_so() {
    let robot = hrp2();
    let mut fake = FakeRobot::new(
        &robot,
        FakeRobotSettings::realistic(),
        LipmState::at_rest(0.0, 0.0),
    );
    let r = reference(&robot, TrackedSupport::Double, Vec2::zeros(), None);
    fake.push(Vec2::new(0.0, 1.5));
    fake.step(&r, DT);
    assert_eq!(fake.stats().fall_reason, Some(FallReason::CapturePoint));
    assert!(matches!(
        fake.stats().fall.map(|v| v.kind),
        Some(ViolationKind::Fallen { .. })
    ));
}
