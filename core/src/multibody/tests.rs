//! Tests of the multi-body model on `robots/hrp2.urdf`: FK against the URDF summary, the leg
//! IK round trip and its failures, the waist/CoM iteration, the RNEA against independent
//! computations (a rigid body in closed form, the work-energy balance, the potential energy's
//! gradient) and the realized CoP against the RNEA root wrench.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::*;
use crate::robot::{Robot, RobotFile, UrdfSummary};

pub(super) fn robot_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots")
}

pub(super) struct Hrp2 {
    pub(super) model: MultiBody,
    pub(super) half_sitting: Vec<f64>,
    pub(super) file: RobotFile,
}

pub(super) fn hrp2() -> Hrp2 {
    let file = RobotFile::read(&robot_dir().join("hrp2.toml")).expect("hrp2.toml reads");
    let model = MultiBody::load(
        &file.urdf_path(),
        Some([&file.left_sole_link, &file.right_sole_link]),
    )
    .expect("hrp2.urdf builds");
    let half_sitting = model
        .configuration(&file.half_sitting)
        .expect("half-sitting joints exist");
    Hrp2 {
        model,
        half_sitting,
        file,
    }
}

/// splitmix64: a seeded generator, so every run samples the same poses.
pub(super) struct Rng(pub(super) u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(super) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    pub(super) fn vector(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(
            self.uniform(-scale, scale),
            self.uniform(-scale, scale),
            self.uniform(-scale, scale),
        )
    }
}

fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let dr = (a.rotation.inverse() * b.rotation).angle();
    dp.max(dr)
}

#[test]
fn forward_kinematics_matches_the_urdf_summary() {
    let h = hrp2();
    let summary = UrdfSummary::load(&h.file.urdf_path(), &h.file.half_sitting).expect("loads");
    let mut state = MultiBodyState::new(&h.model);
    h.model
        .forward_kinematics(&Isometry3::identity(), &h.half_sitting, &mut state);
    assert_eq!(h.model.joint_names(), summary.movable_joints.as_slice());
    for (link, s) in h.model.links().iter().zip(&state.links) {
        let frame = summary.frame(&link.name).expect("same links");
        assert!(pose_error(frame, &s.pose) < 1e-12, "{}", link.name);
    }
    assert!((h.model.mass_kg() - summary.mass_kg).abs() < 1e-12);
    let com = h.model.com_m(&state);
    assert!((com - Vector3::from(summary.com_m)).norm() < 1e-12);
}

#[test]
fn half_sitting_reproduces_the_waist_height_and_the_robot_files_com() {
    let h = hrp2();
    let robot = Robot::load(&robot_dir().join("hrp2.toml")).expect("robot loads");
    let mut state = MultiBodyState::new(&h.model);
    h.model
        .forward_kinematics(&Isometry3::identity(), &h.half_sitting, &mut state);
    let soles = [Foot::Left, Foot::Right].map(|f| {
        state.links[h.model.leg(f).expect("legs").sole_link]
            .pose
            .translation
            .vector
    });
    // The URDF's waist height in half-sitting: 0.105 + 0.3 cos(26°) + 0.3 cos(24°).
    for sole in soles {
        assert!(
            (-sole.z - 0.648702).abs() < 1e-6,
            "waist height {}",
            -sole.z
        );
    }
    let midpoint = 0.5 * (soles[0] + soles[1]);
    let com = h.model.com_m(&state) - midpoint;
    for k in 0..3 {
        assert!(
            (com[k] - robot.half_sitting_com_m[k]).abs() < 1e-12,
            "CoM {com:?} vs {:?}",
            robot.half_sitting_com_m
        );
    }
    // And the IK of the half-sitting soles returns the half-sitting legs.
    for foot in [Foot::Left, Foot::Right] {
        let leg = h.model.leg(foot).expect("legs");
        let sole = state.links[leg.sole_link].pose;
        let angles = h
            .model
            .leg_ik(foot, &Isometry3::identity(), &sole)
            .expect("half-sitting is reachable");
        let expected = leg.read(&h.half_sitting);
        for k in 0..6 {
            assert!(
                (angles[k] - expected[k]).abs() < 1e-9,
                "{foot:?} {angles:?}"
            );
        }
    }
}

// The URDF's limits are six-digit literals close to pi/4 and pi/6.
#[allow(clippy::approx_constant)]
#[test]
fn leg_chains_and_limits_come_from_the_urdf() {
    let h = hrp2();
    let left = h.model.leg(Foot::Left).expect("legs");
    let right = h.model.leg(Foot::Right).expect("legs");
    assert_eq!(left.hip_offset_m, Vector3::new(0.0, 0.095, 0.0));
    assert_eq!(right.hip_offset_m, Vector3::new(0.0, -0.095, 0.0));
    assert_eq!((left.thigh_m, left.shank_m), (0.3, 0.3));
    assert!(
        (left.sole_in_ankle.translation.vector - Vector3::new(0.0, 0.0, -0.105)).norm() < 1e-15
    );
    // hrp2.urdf: l_hip_y [-0.523599, 0.785398], r_hip_y mirrored, knees [0, 2.61799].
    assert_eq!(
        (left.limits[0].lower_rad, left.limits[0].upper_rad),
        (-0.523599, 0.785398)
    );
    assert_eq!(
        (right.limits[0].lower_rad, right.limits[0].upper_rad),
        (-0.785398, 0.523599)
    );
    assert_eq!(
        (left.limits[3].lower_rad, left.limits[3].upper_rad),
        (0.0, 2.61799)
    );
}

/// Random leg angles inside the URDF limits (0.02 rad inside), a random waist pose, the sole
/// pose by FK: IK must find it, FK of the IK must give it back to 1e-9, and the angles must be
/// the sampled ones (the closed form's branch is the one inside the limits).
#[test]
fn fk_of_ik_is_identity_on_random_reachable_poses() {
    let h = hrp2();
    let mut rng = Rng(15);
    let mut state = MultiBodyState::new(&h.model);
    let mut q = h.half_sitting.clone();
    let samples = 2000;
    let mut worst_pose = 0.0f64;
    let mut worst_angle = 0.0f64;
    for _ in 0..samples {
        let waist = Isometry3::from_parts(
            Translation3::from(rng.vector(1.0)),
            UnitQuaternion::from_scaled_axis(rng.vector(1.0)),
        );
        for foot in [Foot::Left, Foot::Right] {
            let leg = h.model.leg(foot).expect("legs");
            let sampled = leg
                .limits
                .map(|l| rng.uniform(l.lower_rad + 0.02, l.upper_rad - 0.02));
            leg.write(&sampled, &mut q);
            h.model.forward_kinematics(&waist, &q, &mut state);
            let sole = state.links[leg.sole_link].pose;
            let angles = h.model.leg_ik(foot, &waist, &sole).expect("reachable");
            leg.write(&angles, &mut q);
            h.model.forward_kinematics(&waist, &q, &mut state);
            worst_pose = worst_pose.max(pose_error(&state.links[leg.sole_link].pose, &sole));
            for k in 0..6 {
                worst_angle = worst_angle.max((angles[k] - sampled[k]).abs());
            }
        }
    }
    eprintln!(
        "FK(IK) over {samples} x 2 legs: worst pose error {worst_pose:e}, worst angle error {worst_angle:e}"
    );
    assert!(worst_pose < 1e-9, "worst FK(IK) error {worst_pose:e}");
    assert!(worst_angle < 1e-6, "worst angle error {worst_angle:e}");
}

#[test]
fn an_ankle_out_of_reach_is_reported() {
    let h = hrp2();
    let waist = Isometry3::identity();
    // The hip is at y = 0.095; the ankle 0.105 above the sole. Sole 0.75 m below the hip: the
    // ankle is 0.645 m away, beyond 0.6.
    let sole = Isometry3::translation(0.0, 0.095, -0.75);
    match h.model.leg_ik(Foot::Left, &waist, &sole) {
        Err(IkError::OutOfReach {
            leg: Foot::Left,
            distance_m,
            reach_m,
        }) => {
            assert!((distance_m - 0.645).abs() < 1e-12);
            assert!((reach_m - 0.6).abs() < 1e-12);
        }
        other => panic!("expected out of reach, got {other:?}"),
    }
    // Exactly stretched is still reachable, with the knee at its limit 0.
    let sole = Isometry3::translation(0.0, -0.095, -0.705);
    let angles = h
        .model
        .leg_ik(Foot::Right, &waist, &sole)
        .expect("stretched");
    assert!(angles[3].abs() < 1e-6, "knee {}", angles[3]);
}

#[allow(clippy::approx_constant)]
#[test]
fn joint_limits_are_reported_not_clamped() {
    let h = hrp2();
    let waist = Isometry3::identity();
    // A left foot yawed by 1 rad needs the hip yaw at 1 rad, beyond its 0.785398.
    let sole = Isometry3::from_parts(
        Translation3::new(0.0, 0.095, -0.62),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0),
    );
    match h.model.leg_ik(Foot::Left, &waist, &sole) {
        Err(IkError::JointLimit {
            leg: Foot::Left,
            joint: LegJoint::HipYaw,
            angle_rad,
            upper_rad,
            ..
        }) => {
            assert!((angle_rad - 1.0).abs() < 1e-9);
            assert_eq!(upper_rad, 0.785398);
        }
        other => panic!("expected the hip-yaw limit, got {other:?}"),
    }
    // The right hip yaw's range is the mirror, [-0.785398, 0.523599]: a right foot yawed
    // outwards by 0.7 rad is inside it.
    let sole = Isometry3::from_parts(
        Translation3::new(0.0, -0.095, -0.62),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -0.7),
    );
    assert!(h.model.leg_ik(Foot::Right, &waist, &sole).is_ok());
    // The ankle 0.12 m under the hip: the knee would bend to acos(-0.92) = 2.74 rad, beyond
    // its 2.61799.
    let sole = Isometry3::translation(0.0, 0.095, -0.225);
    match h.model.leg_ik(Foot::Left, &waist, &sole) {
        Err(IkError::JointLimit {
            joint: LegJoint::Knee,
            angle_rad,
            ..
        }) => assert!((angle_rad - (-0.92f64).acos()).abs() < 1e-9),
        other => panic!("expected the knee limit, got {other:?}"),
    }
}

#[test]
fn the_waist_iteration_realizes_the_com_reference_with_the_feet_in_place() {
    let h = hrp2();
    let mut state = MultiBodyState::new(&h.model);
    h.model
        .forward_kinematics(&Isometry3::identity(), &h.half_sitting, &mut state);
    let soles = [Foot::Left, Foot::Right]
        .map(|f| state.links[h.model.leg(f).expect("legs").sole_link].pose);
    let com_ref = h.model.com_m(&state) + Vector3::new(0.03, -0.04, -0.02);
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.1);
    let mut q = h.half_sitting.clone();
    // A CoM 5.4 cm off half-sitting: within 10 iterations (the error shrinks ninefold each).
    let waist = h
        .model
        .waist_for_com(
            &com_ref,
            &rotation,
            [Some(&soles[0]), Some(&soles[1])],
            &mut q,
            &mut state,
            WaistIteration {
                tolerance_m: 1e-10,
                max_iterations: 10,
            },
        )
        .expect("converges");
    assert!((h.model.com_m(&state) - com_ref).norm() < 1e-10);
    assert!((waist.rotation.inverse() * rotation).angle() < 1e-15);
    for foot in [Foot::Left, Foot::Right] {
        let leg = h.model.leg(foot).expect("legs");
        let e = pose_error(&state.links[leg.sole_link].pose, &soles[foot.index()]);
        assert!(e < 1e-9, "{foot:?} sole moved by {e:e}");
    }
    // Arms and chest stay in half-sitting.
    for (i, name) in h.model.joint_names().iter().enumerate() {
        if !name.contains("hip") && !name.contains("knee") && !name.contains("ankle") {
            assert_eq!(q[i], h.half_sitting[i], "{name}");
        }
    }
    // An unreachable reference is an IK error, not a clamped pose.
    let too_high = com_ref + Vector3::new(0.0, 0.0, 0.2);
    let result = h.model.waist_for_com(
        &too_high,
        &rotation,
        [Some(&soles[0]), Some(&soles[1])],
        &mut q,
        &mut state,
        WaistIteration::default(),
    );
    assert!(
        matches!(result, Err(WaistError::Ik(IkError::OutOfReach { .. }))),
        "{result:?}"
    );
}

/// `exp([phi])` (rotation vector) and the left Jacobian of SO(3), for the root's trajectory
/// `R(t) = exp([w t + dw t^2 / 2]) R0`, whose world angular velocity is `J_l(phi) phi_dot`.
fn left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = phi.norm_squared();
    let k = phi.cross_matrix();
    // Series: the rotations of these tests are below 1e-3 rad.
    Matrix3::identity() + (0.5 - t2 / 24.0) * k + (1.0 / 6.0 - t2 / 120.0) * k * k
}

/// A motion of the whole robot: constant joint and root accelerations from a random state.
struct Trajectory {
    q0: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    root0: Isometry3<f64>,
    v: Vector3<f64>,
    a: Vector3<f64>,
    w: Vector3<f64>,
    dw: Vector3<f64>,
}

impl Trajectory {
    fn random(h: &Hrp2, rng: &mut Rng, floating: bool) -> Trajectory {
        let n = h.model.dof();
        let q0 = (0..n)
            .map(|i| {
                let l = h.model.limits()[i];
                rng.uniform(l.lower_rad.max(-1.0), l.upper_rad.min(1.0))
            })
            .collect();
        let s = if floating { 1.0 } else { 0.0 };
        Trajectory {
            q0,
            qd: (0..n).map(|_| rng.uniform(-2.0, 2.0)).collect(),
            qdd: (0..n).map(|_| rng.uniform(-5.0, 5.0)).collect(),
            root0: Isometry3::from_parts(
                Translation3::from(rng.vector(0.5) + Vector3::new(0.0, 0.0, 0.65)),
                UnitQuaternion::from_scaled_axis(rng.vector(0.3)),
            ),
            v: s * rng.vector(0.5),
            a: s * rng.vector(1.0),
            w: s * rng.vector(1.0),
            dw: s * rng.vector(2.0),
        }
    }

    /// `(root, q, qd)` at time `t`, and the constant accelerations.
    fn at(&self, t: f64, q: &mut [f64], qd: &mut [f64]) -> RootMotion {
        for i in 0..q.len() {
            q[i] = self.q0[i] + self.qd[i] * t + 0.5 * self.qdd[i] * t * t;
            qd[i] = self.qd[i] + self.qdd[i] * t;
        }
        let phi = self.w * t + 0.5 * self.dw * t * t;
        let phi_dot = self.w + self.dw * t;
        let pose = Isometry3::from_parts(
            Translation3::from(self.root0.translation.vector + self.v * t + 0.5 * self.a * t * t),
            UnitQuaternion::from_scaled_axis(phi) * self.root0.rotation,
        );
        RootMotion {
            pose,
            linear_velocity_m_s: self.v + self.a * t,
            angular_velocity_rad_s: left_jacobian(&phi) * phi_dot,
            linear_acceleration_m_s2: self.a,
            // d/dt (J_l(phi) phi_dot) at t = 0 is dw (the Jacobian's derivative is [phi_dot]/2
            // applied to phi_dot, zero); the tests evaluate accelerations at t = 0 only.
            angular_acceleration_rad_s2: self.dw,
        }
    }
}

fn energy_j(model: &MultiBody, state: &MultiBodyState) -> f64 {
    model
        .links()
        .iter()
        .zip(&state.links)
        .map(|(l, s)| {
            let r = s.pose.rotation.to_rotation_matrix();
            let inertia = r.matrix() * l.inertia_local_kg_m2 * r.matrix().transpose();
            let w = s.angular_velocity_rad_s;
            0.5 * l.mass_kg * s.com_velocity_m_s.norm_squared()
                + 0.5 * w.dot(&(inertia * w))
                + l.mass_kg * GRAVITY_M_S2 * s.com_m.z
        })
        .sum()
}

/// The motion pass's link velocities and accelerations are the time derivatives of the FK
/// positions and rotations (central differences).
#[test]
fn link_velocities_and_accelerations_are_derivatives_of_the_positions() {
    let h = hrp2();
    let mut rng = Rng(7);
    let n = h.model.dof();
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    let mut states = [0, 1, 2].map(|_| MultiBodyState::new(&h.model));
    let dt = 1e-4;
    for _ in 0..5 {
        let traj = Trajectory::random(&h, &mut rng, true);
        for (k, t) in [-dt, 0.0, dt].into_iter().enumerate() {
            let root = traj.at(t, &mut q, &mut qd);
            h.model.motion(&root, &q, &qd, &traj.qdd, &mut states[k]);
        }
        for i in 0..h.model.links().len() {
            let [m, c, p] = [0, 1, 2].map(|k| states[k].links[i]);
            let v_fd = (p.com_m - m.com_m) / (2.0 * dt);
            let a_fd = (p.com_m - 2.0 * c.com_m + m.com_m) / (dt * dt);
            let w_fd = (p.pose.rotation * m.pose.rotation.inverse()).scaled_axis() / (2.0 * dt);
            assert!(
                (c.com_velocity_m_s - v_fd).norm() < 1e-6,
                "link {i} velocity"
            );
            assert!(
                (c.com_acceleration_m_s2 - a_fd).norm() < 1e-4,
                "link {i} acceleration"
            );
            assert!(
                (c.angular_velocity_rad_s - w_fd).norm() < 1e-6,
                "link {i} angular velocity"
            );
        }
    }
}

/// A single free rigid body: the root wrench is Newton-Euler in closed form.
#[test]
fn rnea_of_a_single_rigid_body_is_newton_euler() {
    let urdf = r#"<robot name="body"><link name="body"><inertial>
        <origin xyz="0.1 -0.05 0.2" rpy="0.3 -0.2 0.5"/><mass value="3.5"/>
        <inertia ixx="0.3" ixy="0.01" ixz="-0.02" iyy="0.2" iyz="0.03" izz="0.4"/>
        </inertial></link></robot>"#;
    let robot = urdf_rs::read_from_string(urdf).expect("parses");
    let model = MultiBody::from_robot(&robot, None, Path::new("body.urdf")).expect("builds");
    let mut state = MultiBodyState::new(&model);
    let mut rng = Rng(3);
    let m = 3.5;
    let inertial = Isometry3::from_parts(
        Translation3::new(0.1, -0.05, 0.2),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
    );
    let inertia_principal = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.4);
    for _ in 0..20 {
        let root = RootMotion {
            pose: Isometry3::from_parts(
                Translation3::from(rng.vector(1.0)),
                UnitQuaternion::from_scaled_axis(rng.vector(2.0)),
            ),
            linear_velocity_m_s: rng.vector(1.0),
            angular_velocity_rad_s: rng.vector(3.0),
            linear_acceleration_m_s2: rng.vector(3.0),
            angular_acceleration_rad_s2: rng.vector(5.0),
        };
        let wrench = model.inverse_dynamics(&root, &[], &[], &[], &mut state, &mut []);
        let body = root.pose * inertial;
        let r = body.translation.vector - root.pose.translation.vector;
        let (w, dw) = (
            root.angular_velocity_rad_s,
            root.angular_acceleration_rad_s2,
        );
        let a_c = root.linear_acceleration_m_s2 + dw.cross(&r) + w.cross(&w.cross(&r));
        let f = m * (a_c + Vector3::new(0.0, 0.0, GRAVITY_M_S2));
        let rot = body.rotation.to_rotation_matrix();
        let inertia = rot.matrix() * inertia_principal * rot.matrix().transpose();
        let n = body.translation.vector.cross(&f) + inertia * dw + w.cross(&(inertia * w));
        assert!((wrench.force_n - f).norm() < 1e-12);
        assert!((wrench.moment_n_m - n).norm() < 1e-12);
    }
}

/// The work-energy balance on the floating HRP-2: the power of the joint torques and of the
/// root wrench equals the rate of the kinetic plus potential energy (central difference).
#[test]
fn rnea_power_equals_the_rate_of_energy() {
    let h = hrp2();
    let mut rng = Rng(11);
    let n = h.model.dof();
    let (mut q, mut qd, mut tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut state = MultiBodyState::new(&h.model);
    let dt = 1e-5;
    for floating in [false, true] {
        for _ in 0..10 {
            let traj = Trajectory::random(&h, &mut rng, floating);
            let mut energy = [0.0; 2];
            for (k, t) in [-dt, dt].into_iter().enumerate() {
                let root = traj.at(t, &mut q, &mut qd);
                h.model.motion(&root, &q, &qd, &traj.qdd, &mut state);
                energy[k] = energy_j(&h.model, &state);
            }
            let root = traj.at(0.0, &mut q, &mut qd);
            let wrench = h
                .model
                .inverse_dynamics(&root, &q, &qd, &traj.qdd, &mut state, &mut tau);
            let root_moment =
                wrench.moment_n_m - root.pose.translation.vector.cross(&wrench.force_n);
            let power: f64 = tau.iter().zip(&qd).map(|(t, v)| t * v).sum::<f64>()
                + wrench.force_n.dot(&root.linear_velocity_m_s)
                + root_moment.dot(&root.angular_velocity_rad_s);
            let rate = (energy[1] - energy[0]) / (2.0 * dt);
            eprintln!("floating {floating}: power {power:.9} W, dE/dt {rate:.9} W");
            assert!(
                (power - rate).abs() < 1e-7 * (1.0 + power.abs()),
                "floating {floating}: power {power} W, dE/dt {rate} W"
            );
        }
    }
}

/// Static torques of half-sitting (root fixed) are the gradient of the potential energy, and
/// the root wrench carries the robot's weight at its CoM.
#[test]
fn gravity_torques_of_half_sitting_are_the_potential_gradient() {
    let h = hrp2();
    let n = h.model.dof();
    let mut state = MultiBodyState::new(&h.model);
    let mut tau = vec![0.0; n];
    let zeros = vec![0.0; n];
    let root = RootMotion::at_rest(Isometry3::translation(0.0, 0.0, 0.648702));
    let wrench =
        h.model
            .inverse_dynamics(&root, &h.half_sitting, &zeros, &zeros, &mut state, &mut tau);
    let com = h.model.com_m(&state);
    let weight = h.model.mass_kg() * GRAVITY_M_S2;
    assert!((wrench.force_n - Vector3::new(0.0, 0.0, weight)).norm() < 1e-9);
    let cop = wrench.cop_m(0.0).expect("pressure");
    assert!((cop[0] - com.x).abs() < 1e-12 && (cop[1] - com.y).abs() < 1e-12);
    let potential = |q: &[f64], state: &mut MultiBodyState| {
        h.model.forward_kinematics(&root.pose, q, state);
        h.model.mass_kg() * GRAVITY_M_S2 * h.model.com_m(state).z
    };
    let step = 1e-6;
    let mut q = h.half_sitting.clone();
    let mut largest = 0.0f64;
    let mut worst = 0.0f64;
    for j in 0..n {
        q[j] = h.half_sitting[j] + step;
        let up = potential(&q, &mut state);
        q[j] = h.half_sitting[j] - step;
        let down = potential(&q, &mut state);
        q[j] = h.half_sitting[j];
        let gradient = (up - down) / (2.0 * step);
        assert!(
            (tau[j] - gradient).abs() < 1e-6,
            "{}: RNEA {} N m, dV/dq {gradient} N m",
            h.model.joint_names()[j],
            tau[j]
        );
        largest = largest.max(tau[j].abs());
        worst = worst.max((tau[j] - gradient).abs());
    }
    eprintln!("static torques: largest {largest} N m, worst gap to dV/dq {worst:e} N m");
    // Not all zero: the bent knees and the forward arms hold real torques.
    assert!(largest > 1.0, "largest static torque {largest} N m");
}

/// The realized CoP from the momentum rates equals the CoP of the RNEA root wrench, on the
/// ground and on a raised plane, over random motions of the floating robot.
#[test]
fn momentum_rate_cop_equals_the_root_wrench_cop() {
    let h = hrp2();
    let mut rng = Rng(21);
    let n = h.model.dof();
    let (mut q, mut qd, mut tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut state = MultiBodyState::new(&h.model);
    let mut largest_gap = 0.0f64;
    let mut worst = 0.0f64;
    for _ in 0..50 {
        let traj = Trajectory::random(&h, &mut rng, true);
        let root = traj.at(0.0, &mut q, &mut qd);
        let wrench = h
            .model
            .inverse_dynamics(&root, &q, &qd, &traj.qdd, &mut state, &mut tau);
        for ground in [0.0, 0.1] {
            let from_wrench = wrench.cop_m(ground).expect("pressure");
            let from_momentum = h.model.realized_cop_m(&state, ground).expect("pressure");
            for k in 0..2 {
                worst = worst.max((from_wrench[k] - from_momentum[k]).abs());
                assert!((from_wrench[k] - from_momentum[k]).abs() < 1e-9);
            }
            let com = h.model.com_m(&state);
            largest_gap = largest_gap.max((from_momentum[0] - com.x).abs());
        }
    }
    eprintln!("CoP: wrench vs momentum worst {worst:e} m, largest CoP-CoM gap {largest_gap} m");
    // The motions are not trivial: the CoP leaves the CoM's projection.
    assert!(largest_gap > 0.01, "largest CoP-CoM gap {largest_gap} m");
}

#[test]
fn the_cop_of_a_robot_standing_still_is_its_com_projection() {
    let h = hrp2();
    let n = h.model.dof();
    let mut state = MultiBodyState::new(&h.model);
    let zeros = vec![0.0; n];
    let mut tau = vec![0.0; n];
    let mut q = h.half_sitting.clone();
    // Half-sitting, then leaning: the CoM 3 cm forward and 5 cm left over the same feet.
    let mut soles = [Isometry3::identity(); 2];
    h.model
        .forward_kinematics(&Isometry3::translation(0.0, 0.0, 0.648702), &q, &mut state);
    for foot in [Foot::Left, Foot::Right] {
        soles[foot.index()] = state.links[h.model.leg(foot).expect("legs").sole_link].pose;
    }
    let com0 = h.model.com_m(&state);
    for shift in [Vector3::zeros(), Vector3::new(0.03, 0.05, -0.01)] {
        let waist = h
            .model
            .waist_for_com(
                &(com0 + shift),
                &UnitQuaternion::identity(),
                [Some(&soles[0]), Some(&soles[1])],
                &mut q,
                &mut state,
                WaistIteration {
                    tolerance_m: 1e-12,
                    max_iterations: 50,
                },
            )
            .expect("converges");
        let root = RootMotion::at_rest(waist);
        let wrench = h
            .model
            .inverse_dynamics(&root, &q, &zeros, &zeros, &mut state, &mut tau);
        let com = h.model.com_m(&state);
        let realized = h.model.realized_cop_m(&state, 0.0).expect("pressure");
        let from_wrench = wrench.cop_m(0.0).expect("pressure");
        for k in 0..2 {
            assert!((realized[k] - com[k]).abs() < 1e-12);
            assert!((from_wrench[k] - com[k]).abs() < 1e-12);
        }
    }
}

/// An exactly known motion (waist translating and yawing, legs swinging, arms held), turned
/// into references by FK: the follower recovers the configuration, and its realized CoP (by
/// central differences) converges to the exact one (analytic derivatives) at second order.
#[test]
fn the_follower_recovers_a_known_motion_and_its_cop_at_second_order() {
    let h = hrp2();
    let n = h.model.dof();
    let legs: Vec<usize> = [Foot::Left, Foot::Right]
        .iter()
        .flat_map(|f| h.model.leg(*f).expect("legs").q_indices)
        .collect();
    // q(t) = half-sitting + 0.1 sin(w_j t + j), legs only; waist p(t), yaw(t).
    let omega = |j: usize| 2.0 * std::f64::consts::PI * (0.6 + 0.1 * j as f64);
    let joint = |j: usize, t: f64, order: u32| {
        let w = omega(j);
        let phase = w * t + j as f64;
        let value = match order {
            0 => phase.sin(),
            1 => w * phase.cos(),
            _ => -w * w * phase.sin(),
        };
        0.1 * value
    };
    let (f1, f2) = (
        2.0 * std::f64::consts::PI * 0.8,
        2.0 * std::f64::consts::PI * 0.5,
    );
    let exact = |t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]| {
        q.copy_from_slice(&h.half_sitting);
        qd.fill(0.0);
        qdd.fill(0.0);
        for (k, &j) in legs.iter().enumerate() {
            q[j] += joint(k, t, 0);
            qd[j] = joint(k, t, 1);
            qdd[j] = joint(k, t, 2);
        }
        let yaw = 0.1 * (f2 * t).sin();
        RootMotion {
            pose: Isometry3::from_parts(
                Translation3::new(0.1 * t, 0.02 * (f1 * t).sin(), 0.62),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ),
            linear_velocity_m_s: Vector3::new(0.1, 0.02 * f1 * (f1 * t).cos(), 0.0),
            angular_velocity_rad_s: Vector3::new(0.0, 0.0, 0.1 * f2 * (f2 * t).cos()),
            linear_acceleration_m_s2: Vector3::new(0.0, -0.02 * f1 * f1 * (f1 * t).sin(), 0.0),
            angular_acceleration_rad_s2: Vector3::new(0.0, 0.0, -0.1 * f2 * f2 * (f2 * t).sin()),
        }
    };
    let (mut q, mut qd, mut qdd, mut tau) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut state = MultiBodyState::new(&h.model);
    let iteration = WaistIteration {
        tolerance_m: 1e-13,
        max_iterations: 60,
    };
    let mut errors = Vec::new();
    for dt in [0.005, 0.0025] {
        let mut follower = ReferenceFollower::new(&h.model, &h.half_sitting, dt, iteration);
        let mut worst_cop = 0.0f64;
        let mut worst_q = 0.0f64;
        let ticks = (1.0 / dt) as usize;
        for k in 0..ticks {
            let t = k as f64 * dt;
            let root = exact(t, &mut q, &mut qd, &mut qdd);
            h.model.forward_kinematics(&root.pose, &q, &mut state);
            let soles = [Foot::Left, Foot::Right]
                .map(|f| state.links[h.model.leg(f).expect("legs").sole_link].pose);
            let reference = WholeBodyReference {
                com_m: h.model.com_m(&state),
                waist_yaw_rad: 0.1 * (f2 * t).sin(),
                soles,
                toe_rad: [0.0; 2],
                in_contact: [true; 2],
            };
            let followed = follower.push(&h.model, &reference).expect("realizable");
            for (got, want) in follower.latest_q_rad().iter().zip(&q) {
                worst_q = worst_q.max((got - want).abs());
            }
            let Some(followed) = followed else { continue };
            // The exact CoP of the tick before.
            let root = exact(t - dt, &mut q, &mut qd, &mut qdd);
            h.model
                .inverse_dynamics(&root, &q, &qd, &qdd, &mut state, &mut tau);
            let cop = h.model.realized_cop_m(&state, 0.0).expect("pressure");
            let got = followed.realized_cop_m.expect("pressure");
            worst_cop = worst_cop.max((got[0] - cop[0]).abs().max((got[1] - cop[1]).abs()));
        }
        eprintln!(
            "follower dt {dt} s: worst q error {worst_q:e} rad, worst CoP error {worst_cop:e} m"
        );
        assert!(worst_q < 1e-9, "configuration recovered to {worst_q:e}");
        errors.push(worst_cop);
    }
    assert!(errors[0] < 1e-5, "CoP error {:e} m at 5 ms", errors[0]);
    // Second order: halving the tick divides the error by about 4.
    assert!(errors[1] < errors[0] / 3.0, "errors {errors:?}");
}

/// Standing still through the follower: the realized CoP is the CoM's projection; an
/// unrealizable reference is an error and the follower goes on from where it was.
#[test]
fn the_follower_standing_still_puts_the_cop_under_the_com() {
    let h = hrp2();
    let mut state = MultiBodyState::new(&h.model);
    h.model
        .forward_kinematics(&Isometry3::identity(), &h.half_sitting, &mut state);
    let soles = [Foot::Left, Foot::Right]
        .map(|f| state.links[h.model.leg(f).expect("legs").sole_link].pose);
    let reference = WholeBodyReference {
        com_m: h.model.com_m(&state) + Vector3::new(0.02, 0.03, 0.0),
        waist_yaw_rad: 0.05,
        soles,
        toe_rad: [0.0; 2],
        in_contact: [true; 2],
    };
    let mut follower =
        ReferenceFollower::new(&h.model, &h.half_sitting, 0.005, WaistIteration::default());
    let mut followed = 0;
    for k in 0..10 {
        if k == 5 {
            let mut unreachable = reference;
            unreachable.com_m.z += 0.3;
            assert!(matches!(
                follower.push(&h.model, &unreachable),
                Err(WaistError::Ik(IkError::OutOfReach { .. }))
            ));
        }
        if let Some(tick) = follower.push(&h.model, &reference).expect("realizable") {
            let cop = tick.realized_cop_m.expect("pressure");
            assert!((cop[0] - reference.com_m.x).abs() < 1e-6, "{cop:?}");
            assert!((cop[1] - reference.com_m.y).abs() < 1e-6, "{cop:?}");
            let weight = h.model.mass_kg() * GRAVITY_M_S2;
            assert!((tick.wrench.force_n - Vector3::new(0.0, 0.0, weight)).norm() < 1e-3);
            followed += 1;
        }
    }
    assert_eq!(followed, 8);
}

/// A leg the closed form cannot solve (a knee offset forward, as JVRC-1's) is refused when the
/// model is built, with the reason, rather than solved wrongly.
#[test]
fn a_leg_of_another_shape_is_refused_at_construction() {
    let text = std::fs::read_to_string(robot_dir().join("hrp2.urdf")).expect("reads");
    let knee = text.find("<joint name=\"l_knee\"").expect("l_knee");
    let origin = knee + text[knee..].find("xyz=\"0 0 -0.3\"").expect("knee origin");
    let mut bent = text.clone();
    bent.replace_range(origin..origin + 14, "xyz=\"0.02 0 -0.3\"");
    let robot = urdf_rs::read_from_string(&bent).expect("parses");
    let soles = Some(["l_sole", "r_sole"]);
    let error = MultiBody::from_robot(&robot, soles, Path::new("bent.urdf"))
        .expect_err("refused")
        .to_string();
    assert!(
        error.contains("the thigh or the shank is not straight down"),
        "{error}"
    );
    // The untouched URDF builds, and without legs any tree builds.
    let robot = urdf_rs::read_from_string(&text).expect("parses");
    assert!(MultiBody::from_robot(&robot, soles, Path::new("hrp2.urdf")).is_ok());
    let robot = urdf_rs::read_from_string(&bent).expect("parses");
    assert!(MultiBody::from_robot(&robot, None, Path::new("bent.urdf")).is_ok());
}
