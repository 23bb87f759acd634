//! The daemon's NMPC on its own: the footstep rule, and the closed loop of the ticked
//! real-time iteration on the 3D point-mass plant.

use nalgebra::{Vector2, Vector3};

use super::cadence::{Cadence, CadencePhase, StepReach};
use super::model::State;
use super::settings::NmpcSettings;
use super::ticked::{START_SAMPLES, Standing, TickedNmpc};
use super::walk::PointMassPlant;
use crate::gait::SupportPhase;
use crate::geometry::{ConvexPolygon, Vec2};
use crate::robot::Foot as Side;

const TICK_S: f64 = 0.005;

/// HRP-2's numbers: 0.19 m between the ankles, the CoM 0.814 m up, the CoP rectangle of its
/// soles within their margin; no SLIP term (as written it sinks the CoM by `m g / k`, README
/// "The 3D NMPC").
fn settings() -> NmpcSettings {
    NmpcSettings {
        mass_kg: 58.0,
        leg_length_m: 0.814,
        slip_weight: 0.0,
        foot_length_m: 0.148,
        foot_width_m: 0.078,
        ..NmpcSettings::default()
    }
}

fn standing() -> Standing {
    Standing {
        left_m: Vec2::new(0.0, 0.095),
        right_m: Vec2::new(0.0, -0.095),
        com_m: Vector3::new(0.0, 0.0, 0.814),
    }
}

/// HRP-2's step polygons (robots/hrp2.toml): the landing at least 0.20 m across the stance
/// foot.
fn reach() -> StepReach {
    let left = ConvexPolygon::from_ccw(
        [
            (-0.28, -0.20),
            (-0.20, -0.30),
            (0.0, -0.40),
            (0.20, -0.30),
            (0.28, -0.20),
        ]
        .map(|(x, y)| Vec2::new(x, y))
        .to_vec(),
    )
    .unwrap();
    let right = left.mirrored_y();
    [left, right]
}

fn cadence() -> Cadence {
    let s = standing();
    Cadence::standing(s.left_m, s.right_m, 8, START_SAMPLES, 0.1, 0.148, 0.078)
}

#[test]
fn standing_support_is_the_rectangle_around_both_soles() {
    let c = cadence();
    let f = c.support();
    assert_eq!(f.center, Vector3::new(0.0, 0.0, 0.0));
    let h = f.half_size_m.unwrap();
    assert!((h.x - 0.074).abs() < 1e-12 && (h.y - (0.095 + 0.039)).abs() < 1e-12);
}

#[test]
fn a_forward_command_steps_the_feet_forward_by_the_rule() {
    let mut c = cadence();
    let v = Vector2::new(0.2, 0.0);
    c.advance(1, v, &reach());
    assert!(matches!(
        c.phase(),
        CadencePhase::Starting {
            support: Side::Left,
            lift_sample
        } if lift_sample == 1 + START_SAMPLES
    ));
    c.advance(1 + START_SAMPLES, v, &reach());
    let CadencePhase::Single { target, .. } = c.phase() else {
        panic!("{:?}", c.phase());
    };
    // The right foot lands 0.2 m/s x 0.8 s ahead of the left one, the feet distance (0.19 m)
    // beside it projected onto the step polygon, whose inner edge is 0.20 m across.
    assert!((target - Vector3::new(0.16, -0.105, 0.0)).norm() < 1e-12);
    c.advance(1 + START_SAMPLES + 8, v, &reach());
    assert!((c.foot(Side::Right) - Vector3::new(0.16, -0.105, 0.0)).norm() < 1e-12);
    let CadencePhase::Single {
        support, target, ..
    } = c.phase()
    else {
        panic!("{:?}", c.phase());
    };
    assert_eq!(support, Side::Right);
    assert!((target - Vector3::new(0.32, 0.095, 0.0)).norm() < 1e-12);
    // A zero command: the step in flight lands, then the closing step, then standing.
    let zero = Vector2::zeros();
    c.advance(1 + START_SAMPLES + 16, zero, &reach());
    let CadencePhase::Single {
        target, closing, ..
    } = c.phase()
    else {
        panic!("{:?}", c.phase());
    };
    assert!(closing && (target - Vector3::new(0.32, -0.105, 0.0)).norm() < 1e-12);
    c.advance(1 + START_SAMPLES + 24, zero, &reach());
    assert_eq!(c.phase(), CadencePhase::Standing);
}

#[test]
fn a_lateral_command_widens_only_the_outward_step() {
    let mut c = cadence();
    let v = Vector2::new(0.0, 0.1);
    c.advance(1 + START_SAMPLES, v, &reach());
    // Going left: the right foot carries first, the left foot steps out by 2 x 0.1 x 0.8 m.
    let CadencePhase::Single {
        support, target, ..
    } = c.phase()
    else {
        panic!("{:?}", c.phase());
    };
    assert_eq!(support, Side::Right);
    assert!((target.y - (-0.095 + 0.19 + 0.16)).abs() < 1e-12);
    c.advance(1 + START_SAMPLES + 8, v, &reach());
    let CadencePhase::Single { target, .. } = c.phase() else {
        panic!("{:?}", c.phase());
    };
    assert!((target.y - (0.255 - 0.20)).abs() < 1e-12);
}

/// The ticked NMPC walks the plant (the same point mass, integrated every tick under the
/// forces it holds, its state fed back at each sample) forward at 0.2 m/s: the CoM advances
/// as the footsteps do, its height varies within bounds, every CoP lies in its support, and
/// no tick of a sample but its first solves a QP.
#[test]
fn the_ticked_nmpc_walks_the_point_mass_forward() {
    let mut nmpc = TickedNmpc::new(settings(), standing(), TICK_S, 0.05, reach()).unwrap();
    let s0 = standing().com_m;
    let mut plant = PointMassPlant::new(
        super::model::PointMass::new(&settings()),
        State::new(s0.x, s0.y, s0.z, 0.0, 0.0, 0.0),
    );
    nmpc.set_command(Vector2::new(0.2, 0.0));
    let (mut z_min, mut z_max) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut feedbacks = 0;
    let mut singles = 0;
    let ticks = 1600; // 8 s
    for tick in 0..ticks {
        let state = plant.state;
        let (reference, report) = nmpc.tick(tick, Some(&state)).unwrap();
        if report.is_some() {
            feedbacks += 1;
        }
        nmpc.prepare().unwrap();
        // The plant under the forces the NMPC holds (its CoP and total force).
        let (forces, support) = (nmpc.forces_in_force(), nmpc.support_in_force());
        plant.advance(&forces, &support, TICK_S).unwrap();
        let c = reference.com_z.position_m;
        z_min = z_min.min(c);
        z_max = z_max.max(c);
        // The CoP lies on the soles the reference names: the stance sole, or between both.
        let (l, r) = (
            reference.left.pose.position_m,
            reference.right.pose.position_m,
        );
        let (lo, hi) = match reference.phase {
            SupportPhase::Single { support, .. } => {
                singles += 1;
                let p = if support == Side::Left { l } else { r };
                (p, p)
            }
            _ => (l.inf(&r), l.sup(&r)),
        };
        let half = Vec2::new(0.074, 0.039);
        let cop = reference.cop_m;
        assert!(
            cop.x >= lo.x - half.x - 1e-9
                && cop.x <= hi.x + half.x + 1e-9
                && cop.y >= lo.y - half.y - 1e-9
                && cop.y <= hi.y + half.y + 1e-9,
            "tick {tick}: CoP {cop:?} off the soles {l:?} {r:?} ({:?})",
            reference.phase
        );
    }
    assert_eq!(feedbacks, ticks / 20);
    assert!(singles > 1000, "{singles} single-support ticks");
    let end = plant.state;
    // 8 s at 0.2 m/s after 0.5 s of start: about 1.4 m.
    assert!(end[0] > 1.0 && end[0] < 1.8, "CoM x {}", end[0]);
    assert!(end[1].abs() < 0.1, "CoM y {}", end[1]);
    assert!(
        z_max - z_min > 1e-3,
        "the height does not vary: {z_min}..{z_max}"
    );
    assert!(z_min > 0.7 && z_max < 0.9, "height {z_min}..{z_max}");
}
