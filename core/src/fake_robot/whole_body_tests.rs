//! The multi-body body of the fake robot on `robots/hrp2.toml`: standing it is the point
//! mass, a swinging leg moves the CoP the way its acceleration says, a push is no contact
//! CoP, an unreachable foot is reported and the gap acts on the pendulum as a shifted CoP.

use std::path::{Path, PathBuf};

use super::lipm::LaggedLipm;
use super::*;
use crate::controller::{FootState, initial_configuration};
use crate::multibody::IkError;

const DT: f64 = 0.005;

fn robot_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/hrp2.toml")
}

fn hrp2() -> Robot {
    Robot::load(&robot_file()).expect("robot loads")
}

fn ideal() -> FakeRobotSettings {
    FakeRobotSettings {
        noise: NoiseSettings::none(),
        body: PlantBody::MultiBody,
        ..FakeRobotSettings::default()
    }
}

fn multibody(robot: &Robot, initial: LipmState) -> FakeRobot {
    let settings = ideal();
    let whole_body = WholeBody::for_settings(&settings, &robot_file(), robot)
        .expect("the multi-body robot loads")
        .expect("asked for");
    FakeRobot::new(robot, settings, initial).with_whole_body(whole_body)
}

fn foot(pose: Pose2, height_m: f64) -> FootState {
    FootState {
        pose,
        height_m,
        velocity_m_s: Vec2::zeros(),
    }
}

/// Standing in half-sitting with the CoP under the CoM.
fn standing(robot: &Robot) -> (LipmState, TrackedReference) {
    let (com, left, right) = initial_configuration(robot);
    let reference = TrackedReference {
        cop_m: Vec2::new(com.x[0], com.y[0]),
        left: foot(left, 0.0),
        right: foot(right, 0.0),
        support: TrackedSupport::Double,
        trunk_yaw_rad: 0.0,
        com: Some(com),
        com_z: None,
    };
    (com, reference)
}

#[test]
fn standing_still_the_multibody_body_is_the_point_mass() {
    let robot = hrp2();
    let (com, reference) = standing(&robot);
    let mut point = FakeRobot::new(
        &robot,
        FakeRobotSettings {
            body: PlantBody::Lipm,
            ..ideal()
        },
        com,
    );
    let mut body = multibody(&robot, com);
    for tick in 0..200 {
        point.step(&reference, DT);
        body.step(&reference, DT);
        let gap = body.whole_body().expect("attached").gap_m();
        // The waist iteration's tolerance (1e-10 m) differentiated twice at 5 ms.
        assert!(gap.norm() < 1e-6, "tick {tick}: gap {gap:?}");
    }
    let (a, b) = (point.true_state(), body.true_state());
    // The first ticks' 1e-8 m gap, grown by the pendulum's instability over a second.
    assert!(
        (a.x - b.x).norm() < 1e-7 && (a.y - b.y).norm() < 1e-7,
        "{a:?} vs {b:?}"
    );
    let s = body.stats();
    assert_eq!(
        (
            s.unrealizable_references,
            s.realized_cop_violations,
            s.cop_violations
        ),
        (0, 0, 0)
    );
    assert!(s.min_realized_cop_margin_m > 0.0);
}

#[test]
fn a_swinging_leg_moves_the_realized_cop_with_its_acceleration() {
    let robot = hrp2();
    let (_, mut reference) = standing(&robot);
    // Single support on the left foot, the CoM above its ankle, the right foot lifted 5 cm
    // and swung back and forth: x = A sin(w t).
    let left = reference.left.pose;
    let com = LipmState::at_rest(left.position_m.x, left.position_m.y);
    reference.support = TrackedSupport::SingleLeft;
    reference.cop_m = left.position_m;
    reference.com = Some(com);
    let right = reference.right.pose;
    let mut body = multibody(&robot, com);
    let (amplitude_m, w) = (0.08, 2.0 * std::f64::consts::PI * 2.0);
    let (mut gaps, mut accelerations) = (Vec::new(), Vec::new());
    for k in 0..200 {
        let t = k as f64 * DT;
        let x = right.position_m.x + amplitude_m * (w * t).sin();
        reference.right = foot(Pose2::new(x, right.position_m.y, 0.0), 0.05);
        body.step(&reference, DT);
        // From the third tick the gap describes the tick before.
        if k >= 2 {
            gaps.push(body.whole_body().expect("attached").gap_m().x);
            let t_before = t - DT;
            accelerations.push(-amplitude_m * w * w * (w * t_before).sin());
        }
    }
    let s = body.stats();
    assert_eq!(s.unrealizable_references, 0, "{:?}", s.first_unrealizable);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (mg, ma) = (mean(&gaps), mean(&accelerations));
    let cov: f64 = gaps
        .iter()
        .zip(&accelerations)
        .map(|(g, a)| (g - mg) * (a - ma))
        .sum();
    let var = |v: &[f64], m: f64| v.iter().map(|x| (x - m) * (x - m)).sum::<f64>();
    let correlation = cov / (var(&gaps, mg) * var(&accelerations, ma)).sqrt();
    let largest = gaps.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    // The leg below the CoM accelerating forwards, and its forward rotation (about -y), both
    // push the CoP forwards: the gap follows the foot's acceleration (12.6 m/s^2 at most).
    assert!(correlation > 0.95, "correlation {correlation}");
    assert!((0.005..0.1).contains(&largest), "largest gap {largest} m");
    assert_eq!(s.max_gap_m, s.max_gap_m.max(largest));
}

#[test]
fn a_push_is_no_contact_cop_and_the_gap_is_held_across_it() {
    let robot = hrp2();
    let (com, reference) = standing(&robot);
    let mut body = multibody(&robot, com);
    for _ in 0..10 {
        body.step(&reference, DT);
    }
    // 0.3 m/s at once: across the push a central difference sees 60 m/s^2, which the ground
    // does not exert (a gap of about 0.3 m if it were taken for one). What remains is the
    // gap of a robot whose CoM moves over its fixed feet at 0.3 m/s: its legs turn, and the
    // centripetal accelerations of their links (about v^2 / l = 0.15 m/s^2) move the CoP by
    // 1 to 4 mm.
    body.push(Vec2::new(0.3, 0.0));
    for tick in 0..20 {
        body.step(&reference, DT);
        let gap = body.whole_body().expect("attached").gap_m();
        assert!(
            gap.norm() < 0.005,
            "tick {tick} after the push: gap {gap:?}"
        );
    }
}

#[test]
fn a_skipped_tick_is_no_contact_cop_and_the_gap_is_held_across_it() {
    let robot = hrp2();
    let (com, reference) = standing(&robot);
    let mut body = multibody(&robot, com);
    body.push(Vec2::new(0.2, 0.0));
    for _ in 0..10 {
        body.step(&reference, DT);
    }
    // The tracker missed two ticks: one step of three periods. Taken as fixed 5 ms steps the
    // CoM moving at 0.2 m/s would be seen accelerating by 2 v / dt = 80 m/s^2 (a gap of
    // metres); held across, the gap stays that of the turning legs.
    body.step(&reference, 3.0 * DT);
    for tick in 0..20 {
        body.step(&reference, DT);
        let gap = body.whole_body().expect("attached").gap_m();
        assert!(
            gap.norm() < 0.005,
            "tick {tick} after the skipped ticks: gap {gap:?}"
        );
    }
}

#[test]
fn a_held_reference_is_no_contact_cop_and_the_gap_is_held_across_it() {
    let robot = hrp2();
    let (_, mut reference) = standing(&robot);
    // Single support on the left foot, the right foot lifted and moved forwards at a constant
    // 0.5 m/s: no acceleration, no gap. A tracker holding the reference one period stops the
    // sole and then jumps it two periods: +-0.5 / 0.005 = 100 m/s^2 on a leg of 10 kg, a gap
    // of decimetres if it were taken for one.
    let left = reference.left.pose;
    let com = LipmState::at_rest(left.position_m.x, left.position_m.y);
    reference.support = TrackedSupport::SingleLeft;
    reference.cop_m = left.position_m;
    reference.com = Some(com);
    let right = reference.right.pose;
    let mut body = multibody(&robot, com);
    for k in 0..30 {
        let x = right.position_m.x + 0.5 * k as f64 * DT;
        if k == 12 {
            body.reference_held();
        } else {
            reference.right = foot(Pose2::new(x, right.position_m.y, 0.0), 0.05);
        }
        body.step(&reference, DT);
        let gap = body.whole_body().expect("attached").gap_m();
        assert!(gap.norm() < 0.002, "tick {k}: gap {gap:?}");
    }
}

#[test]
fn an_unreachable_foot_is_an_unrealizable_reference_and_the_robot_goes_on() {
    let robot = hrp2();
    let (com, reference) = standing(&robot);
    let mut body = multibody(&robot, com);
    for _ in 0..5 {
        body.step(&reference, DT);
    }
    let mut far = reference;
    far.right.pose.position_m.y -= 1.0;
    body.step(&far, DT);
    let s = body.stats();
    assert_eq!(s.unrealizable_references, 1);
    let Some((t_s, WaistError::Ik(IkError::OutOfReach { leg, .. }))) = s.first_unrealizable else {
        panic!("{:?}", s.first_unrealizable)
    };
    assert_eq!(leg, Foot::Right);
    assert!((t_s - 5.0 * DT).abs() < 1e-12, "{t_s}");
    assert!(matches!(
        s.first_violation.map(|v| v.kind),
        Some(ViolationKind::UnrealizableReference { .. })
    ));
    // Back to a reachable reference: realized again, and counted once.
    for _ in 0..5 {
        body.step(&reference, DT);
    }
    assert_eq!(body.stats().unrealizable_references, 1);
    assert!(matches!(
        body.whole_body().expect("attached").last_followed(),
        Followed::Realized(Some(_))
    ));
    assert!(body.true_state().x.iter().all(|v| v.is_finite()));
}

#[test]
fn the_gap_acts_on_the_pendulum_as_a_cop_shifted_by_it() {
    // c'' = w^2 (c - (p - gap)): the pendulum with the gap equals the one whose CoP is shifted
    // by -gap, with and without the lag.
    for lag_s in [0.0, 0.05] {
        let initial = LipmState::at_rest(0.01, -0.02);
        let gap = Vec2::new(0.004, -0.003);
        let (mut with_gap, mut shifted) = (
            LaggedLipm::new(0.814, lag_s, &initial),
            LaggedLipm::new(0.814, lag_s, &initial),
        );
        with_gap.set_gap(gap);
        shifted.set_cops(shifted.cop_m() - gap, shifted.cop_reference_m() - gap);
        for k in 0..100 {
            let cop = Vec2::new(0.002 * k as f64, -0.001 * k as f64);
            with_gap.step(cop, DT);
            shifted.step(cop - gap, DT);
        }
        let (a, b) = (with_gap.state(), shifted.state());
        assert!(
            (a.x - b.x).norm() < 1e-12 && (a.y - b.y).norm() < 1e-12,
            "lag {lag_s}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn the_realized_cop_check_adds_only_what_the_planners_model_misses() {
    // The swing of `a_swinging_leg_moves_the_realized_cop_with_its_acceleration`, planned by
    // a point mass and by the three masses: for the point mass the model gap is the gap; the
    // three-mass model predicts most of it, so its plan's CoP (which holds that prediction)
    // gets only the rest added in the realized-CoP check.
    let mut file = crate::robot::RobotFile::read(&robot_file()).expect("reads");
    file.model.kind = crate::robot::ModelKind::ThreeMass;
    let three = file.resolve().expect("resolves");
    let (mut gap_sq, mut model_sq) = ([0.0; 2], [0.0; 2]);
    for (i, robot) in [hrp2(), three].iter().enumerate() {
        let (_, mut reference) = standing(robot);
        let left = reference.left.pose;
        let com = LipmState::at_rest(left.position_m.x, left.position_m.y);
        reference.support = TrackedSupport::SingleLeft;
        reference.cop_m = left.position_m;
        reference.com = Some(com);
        let right = reference.right.pose;
        let mut body = multibody(robot, com);
        let w = 2.0 * std::f64::consts::PI * 2.0;
        for k in 0..200 {
            let x = right.position_m.x + 0.08 * (w * k as f64 * DT).sin();
            reference.right = foot(Pose2::new(x, right.position_m.y, 0.0), 0.05);
            body.step(&reference, DT);
            let whole = body.whole_body().expect("attached");
            let (gap, model) = (whole.gap_m(), whole.model_gap_m());
            if i == 0 {
                assert_eq!(
                    gap, model,
                    "tick {k}: the point mass's model gap is the gap"
                );
            }
            gap_sq[i] += gap.norm_squared();
            model_sq[i] += model.norm_squared();
        }
    }
    assert!(gap_sq[1] > 0.0 && (gap_sq[1] - gap_sq[0]).abs() < 1e-9 * gap_sq[0]);
    assert!(
        model_sq[1] < 0.25 * gap_sq[1],
        "three masses: model gap {} against gap {} (sums of squares)",
        model_sq[1],
        gap_sq[1]
    );
}
