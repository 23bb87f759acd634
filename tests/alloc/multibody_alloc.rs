//! The multi-body model allocates nothing after construction: one tick of a walk-like motion
//! (the waist for a CoM reference by leg IK and FK, inverse dynamics, the realized CoP), run
//! for 1000 ticks under the counting allocator, then the same through the reference follower
//! (which adds the central differences).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::alloc_counter::armed;
use crate::common;
use walkgen::controller::FootState;
use walkgen::fake_robot::{ToeFlexion, TrackedReference, TrackedSupport};
use walkgen::geometry::{Pose2, Vec2};
use walkgen::multibody::{
    MultiBody, MultiBodyState, ReferenceFollower, RootMotion, WaistIteration, WholeBodyReference,
};
use walkgen::robot::{Foot, RobotFile};

#[test]
fn a_multibody_tick_allocates_nothing() {
    let file = RobotFile::read(&common::root().join("robots/hrp2.toml")).unwrap();
    let model = MultiBody::load(
        &file.urdf_path(),
        Some([&file.left_sole_link, &file.right_sole_link]),
    )
    .unwrap();
    let mut q = model.configuration(&file.half_sitting).unwrap();
    let n = model.dof();
    let (qd, qdd) = (vec![0.1; n], vec![-0.2; n]);
    let mut tau = vec![0.0; n];
    let mut state = MultiBodyState::new(&model);
    model.forward_kinematics(&Isometry3::identity(), &q, &mut state);
    let soles =
        [Foot::Left, Foot::Right].map(|f| state.links[model.leg(f).unwrap().sole_link].pose);
    let com0 = model.com_m(&state);

    let ((checksum, ticks), allocations) = armed(|| {
        let mut checksum = 0.0;
        let mut ticks = 0;
        for tick in 0..1000 {
            let phase = tick as f64 * 0.005 * std::f64::consts::TAU;
            let com = com0 + Vector3::new(0.0, 0.03 * phase.sin(), 0.0);
            let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.05 * phase.cos());
            let waist = model
                .waist_for_com(
                    &com,
                    &yaw,
                    [Some(&soles[0]), Some(&soles[1])],
                    &mut q,
                    &mut state,
                    WaistIteration::default(),
                )
                .expect("reachable");
            let root = RootMotion::at_rest(waist);
            let wrench = model.inverse_dynamics(&root, &q, &qd, &qdd, &mut state, &mut tau);
            let cop = model.realized_cop_m(&state, 0.0).expect("pressure");
            let cop_wrench = wrench.cop_m(0.0).expect("pressure");
            checksum += cop[1] + cop_wrench[1] + tau[0];
            ticks += 1;
        }
        (checksum, ticks)
    });
    // The counter sees allocations (so a zero below means something).
    let (probe, seen) = armed(|| std::hint::black_box(vec![0u8; 64]));
    assert!(seen >= 1);
    drop(probe);
    assert!(checksum.is_finite());
    assert_eq!(ticks, 1000);
    assert_eq!(allocations, 0, "{allocations} allocations in {ticks} ticks");

    // The reference follower (IK, central differences, RNEA, CoP) on the same motion.
    let mut follower = ReferenceFollower::new(&model, &q, 0.005, WaistIteration::default());
    let (followed, allocations) = armed(|| {
        let mut followed = 0;
        for tick in 0..1000 {
            let phase = tick as f64 * 0.005 * std::f64::consts::TAU;
            let reference = WholeBodyReference {
                com_m: com0 + Vector3::new(0.0, 0.03 * phase.sin(), 0.0),
                waist_yaw_rad: 0.05 * phase.cos(),
                soles,
                toe_rad: [0.0; 2],
                in_contact: [true; 2],
            };
            let tick = follower.push(&model, &reference).expect("reachable");
            followed += usize::from(tick.and_then(|t| t.realized_cop_m).is_some());
        }
        followed
    });
    assert_eq!(followed, 998);
    assert_eq!(allocations, 0, "{allocations} allocations in the follower");
}

/// Our HRP-2 with toes (`robots/hrp2-toes.toml`): the plant's toe law ([`ToeFlexion`]) and the
/// follower lifting both heels about their toe joints allocate nothing either.
#[test]
fn a_multibody_tick_with_toes_allocates_nothing() {
    let file = RobotFile::read(&common::root().join("robots/hrp2-toes.toml")).unwrap();
    let robot = file.resolve().unwrap();
    let (model, q) = MultiBody::of_robot_file(&file).unwrap();
    let mut state = MultiBodyState::new(&model);
    model.forward_kinematics(&Isometry3::identity(), &q, &mut state);
    let legs = [Foot::Left, Foot::Right].map(|f| model.leg(f).unwrap());
    assert!(legs.iter().all(|l| l.toe.is_some()), "toe joints");
    let soles = legs.map(|l| state.links[l.sole_link].pose);
    let com0 = model.com_m(&state);
    let mut toes = ToeFlexion::of_robot(&robot).expect("[toes]");
    let foot = |f: Foot| {
        let p = soles[f.index()].translation.vector;
        FootState {
            pose: Pose2 {
                position_m: Vec2::new(p.x, p.y),
                yaw_rad: 0.0,
            },
            height_m: 0.0,
            velocity_m_s: Vec2::zeros(),
        }
    };
    let mut follower = ReferenceFollower::new(&model, &q, 0.005, WaistIteration::default());
    let ((followed, lifted), allocations) = armed(|| {
        let (mut followed, mut lifted) = (0, 0);
        for tick in 0..1000 {
            let phase = tick as f64 * 0.005 * std::f64::consts::TAU;
            // The CoP sweeps along the left foot in single support, past its toe joint and back.
            let left = foot(Foot::Left);
            let tracked = TrackedReference {
                cop_m: left.pose.position_m + Vec2::new(0.05 + 0.05 * phase.sin(), 0.0),
                left,
                right: foot(Foot::Right),
                support: TrackedSupport::SingleLeft,
                trunk_yaw_rad: 0.0,
                com: None,
                com_z: None,
            };
            let toe_rad = toes.push(&tracked);
            lifted += usize::from(toe_rad[0] > 0.0);
            let reference = WholeBodyReference {
                com_m: com0 + Vector3::new(0.02 * phase.sin(), 0.0, 0.0),
                waist_yaw_rad: 0.0,
                soles,
                toe_rad: toe_rad.map(|t| t.max(0.2 * (0.5 + 0.5 * phase.sin()))),
                in_contact: tracked.support.in_contact(),
            };
            let tick = follower.push(&model, &reference).expect("reachable");
            followed += usize::from(tick.and_then(|t| t.realized_cop_m).is_some());
        }
        (followed, lifted)
    });
    assert_eq!(followed, 998);
    assert!(lifted > 200, "the left heel lifted in {lifted} ticks");
    assert_eq!(allocations, 0, "{allocations} allocations with toes");
}
