//! Forward kinematics of every link (poses, and with [`MultiBody::motion`] velocities and
//! accelerations), the whole-body CoM, and the waist pose that realizes a CoM reference with
//! the feet at given poses (the iterative waist/CoM correction of `trackers-and-plants.md`
//! section 5: IK of both legs, FK, shift the waist by the CoM error, repeat).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::MultiBody;
use super::dynamics::RootMotion;
use super::leg_ik::IkError;
use crate::robot::Foot;

/// The state of one link in world coordinates, filled by [`MultiBody::forward_kinematics`]
/// (pose and CoM) and [`MultiBody::motion`] (the rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkState {
    /// The link frame in the world.
    pub pose: Isometry3<f64>,
    /// The link's centre of mass, metres.
    pub com_m: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular_velocity_rad_s: Vector3<f64>,
    /// Angular acceleration, rad/s^2.
    pub angular_acceleration_rad_s2: Vector3<f64>,
    /// Velocity of the link frame's origin, m/s.
    pub origin_velocity_m_s: Vector3<f64>,
    /// Acceleration of the link frame's origin, m/s^2.
    pub origin_acceleration_m_s2: Vector3<f64>,
    /// Velocity of the link's CoM, m/s.
    pub com_velocity_m_s: Vector3<f64>,
    /// Acceleration of the link's CoM, m/s^2.
    pub com_acceleration_m_s2: Vector3<f64>,
    /// Force the parent link exerts on this link through their joint (RNEA), N.
    pub joint_force_n: Vector3<f64>,
    /// Moment the parent exerts on this link through their joint, about this link's frame
    /// origin (RNEA), N m.
    pub joint_moment_n_m: Vector3<f64>,
}

impl Default for LinkState {
    fn default() -> Self {
        LinkState {
            pose: Isometry3::identity(),
            com_m: Vector3::zeros(),
            angular_velocity_rad_s: Vector3::zeros(),
            angular_acceleration_rad_s2: Vector3::zeros(),
            origin_velocity_m_s: Vector3::zeros(),
            origin_acceleration_m_s2: Vector3::zeros(),
            com_velocity_m_s: Vector3::zeros(),
            com_acceleration_m_s2: Vector3::zeros(),
            joint_force_n: Vector3::zeros(),
            joint_moment_n_m: Vector3::zeros(),
        }
    }
}

/// The per-link buffers of one [`MultiBody`], allocated once by [`MultiBodyState::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct MultiBodyState {
    /// One state per link, in [`MultiBody::links`] order.
    pub links: Vec<LinkState>,
}

impl MultiBodyState {
    /// Buffers for `model`.
    pub fn new(model: &MultiBody) -> MultiBodyState {
        MultiBodyState {
            links: vec![LinkState::default(); model.links.len()],
        }
    }
}

/// When [`MultiBody::waist_for_com`] stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaistIteration {
    /// Largest distance of the CoM from its reference, metres.
    pub tolerance_m: f64,
    /// Most iterations (IK of both legs and FK) before [`WaistError::NotConverged`].
    pub max_iterations: usize,
}

impl Default for WaistIteration {
    /// 1e-10 m within 30 iterations (HRP-2 needs about 10 from half-sitting).
    fn default() -> Self {
        WaistIteration {
            tolerance_m: 1e-10,
            max_iterations: 30,
        }
    }
}

/// Why [`MultiBody::waist_for_com`] found no waist pose.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum WaistError {
    /// A leg cannot reach its foot from a waist pose of the iteration.
    #[error(transparent)]
    Ik(#[from] IkError),
    /// The CoM did not come within the tolerance of the reference.
    #[error("the CoM is still {error_m:.3e} m from its reference after {iterations} iterations")]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// Distance of the CoM from the reference at the end, metres.
        error_m: f64,
    },
}

impl MultiBody {
    /// Places every link for the root pose `root` and the configuration `q_rad`: fills
    /// `pose` and `com_m` of every [`LinkState`]. Allocation-free.
    pub fn forward_kinematics(
        &self,
        root: &Isometry3<f64>,
        q_rad: &[f64],
        state: &mut MultiBodyState,
    ) {
        assert_eq!(q_rad.len(), self.dof(), "configuration length");
        for (i, link) in self.links.iter().enumerate() {
            let pose = match link.parent {
                None => *root,
                Some(p) => {
                    let joint = match link.q_index {
                        Some(j) => UnitQuaternion::from_axis_angle(&link.joint_axis, q_rad[j]),
                        None => UnitQuaternion::identity(),
                    };
                    state.links[p].pose * link.joint_origin * joint
                }
            };
            state.links[i].pose = pose;
            state.links[i].com_m = pose.translation.vector + pose.rotation * link.com_local_m;
        }
    }

    /// Forward kinematics with velocities and accelerations (the forward pass of the RNEA):
    /// the root moves as `root`, the joints at velocities `qd_rad_s` and accelerations
    /// `qdd_rad_s2`. For a link k with parent p, world joint axis `z`, `r = o_k - o_p`:
    /// `w_k = w_p + z qd`, `dw_k = dw_p + z qdd + w_p x z qd`, `v_k = v_p + w_p x r`,
    /// `a_k = a_p + dw_p x r + w_p x (w_p x r)`, and the CoM (offset `s` from `o_k`)
    /// `a_c = a_k + dw_k x s + w_k x (w_k x s)`. Allocation-free.
    pub fn motion(
        &self,
        root: &RootMotion,
        q_rad: &[f64],
        qd_rad_s: &[f64],
        qdd_rad_s2: &[f64],
        state: &mut MultiBodyState,
    ) {
        assert_eq!(qd_rad_s.len(), self.dof(), "velocity length");
        assert_eq!(qdd_rad_s2.len(), self.dof(), "acceleration length");
        self.forward_kinematics(&root.pose, q_rad, state);
        for (i, link) in self.links.iter().enumerate() {
            let (w, dw, v, a) = match link.parent {
                None => (
                    root.angular_velocity_rad_s,
                    root.angular_acceleration_rad_s2,
                    root.linear_velocity_m_s,
                    root.linear_acceleration_m_s2,
                ),
                Some(p) => {
                    let parent = &state.links[p];
                    let r = state.links[i].pose.translation.vector - parent.pose.translation.vector;
                    let wp = parent.angular_velocity_rad_s;
                    let dwp = parent.angular_acceleration_rad_s2;
                    let v = parent.origin_velocity_m_s + wp.cross(&r);
                    let a =
                        parent.origin_acceleration_m_s2 + dwp.cross(&r) + wp.cross(&wp.cross(&r));
                    match link.q_index {
                        None => (wp, dwp, v, a),
                        Some(j) => {
                            let z = state.links[i].pose.rotation * link.joint_axis.into_inner();
                            let zq = z * qd_rad_s[j];
                            (wp + zq, dwp + z * qdd_rad_s2[j] + wp.cross(&zq), v, a)
                        }
                    }
                }
            };
            let s = &mut state.links[i];
            let offset = s.com_m - s.pose.translation.vector;
            s.angular_velocity_rad_s = w;
            s.angular_acceleration_rad_s2 = dw;
            s.origin_velocity_m_s = v;
            s.origin_acceleration_m_s2 = a;
            s.com_velocity_m_s = v + w.cross(&offset);
            s.com_acceleration_m_s2 = a + dw.cross(&offset) + w.cross(&w.cross(&offset));
        }
    }

    /// The whole-body CoM of the state's last [`MultiBody::forward_kinematics`], metres.
    pub fn com_m(&self, state: &MultiBodyState) -> Vector3<f64> {
        let moment: Vector3<f64> = self
            .links
            .iter()
            .zip(&state.links)
            .map(|(l, s)| l.mass_kg * s.com_m)
            .sum();
        moment / self.mass_kg
    }

    /// The waist (root) pose with orientation `waist_rotation` that puts the whole-body CoM
    /// at `com_ref_m` while the soles are at `soles` (`[left, right]`, sole-link frames in
    /// the world; `None` for a leg that keeps its angles, carried by the waist, as a swing leg
    /// the reachability polyhedra ignore). Writes the placed legs' angles into `q_rad` (the
    /// other joints, arms and chest, keep their values) and leaves `state` at the final
    /// forward kinematics.
    ///
    /// The iteration of `trackers-and-plants.md` section 5: start from the waist at the CoM
    /// reference minus the CoM's offset from the waist at the current `q_rad`; then solve
    /// both legs' IK, compute the CoM and shift the waist by the remaining error, until the
    /// error is below `iteration.tolerance_m` (at most `iteration.max_iterations` times). On
    /// HRP-2 in half-sitting the CoM moves by 89 % of a waist shift (the legs, 27 % of the
    /// mass, move less), so the error shrinks ninefold per iteration: 1e-10 m within 10
    /// iterations for a CoM 5 cm off half-sitting (tested), 11 for 10 cm. Allocation-free.
    pub fn waist_for_com(
        &self,
        com_ref_m: &Vector3<f64>,
        waist_rotation: &UnitQuaternion<f64>,
        soles: [Option<&Isometry3<f64>>; 2],
        q_rad: &mut [f64],
        state: &mut MultiBodyState,
        iteration: WaistIteration,
    ) -> Result<Isometry3<f64>, WaistError> {
        let WaistIteration {
            tolerance_m,
            max_iterations,
        } = iteration;
        let mut waist = Isometry3::from_parts(Translation3::identity(), *waist_rotation);
        self.forward_kinematics(&waist, q_rad, state);
        waist.translation.vector = com_ref_m - (self.com_m(state) - waist.translation.vector);
        let mut error_m = f64::INFINITY;
        for iteration in 0..max_iterations {
            for foot in [Foot::Left, Foot::Right] {
                let Some(sole) = soles[foot.index()] else {
                    continue;
                };
                let angles = self.leg_ik(foot, &waist, sole)?;
                if let Some(leg) = self.leg(foot) {
                    leg.write(&angles, q_rad);
                }
            }
            self.forward_kinematics(&waist, q_rad, state);
            let error = com_ref_m - self.com_m(state);
            error_m = error.norm();
            if error_m <= tolerance_m {
                return Ok(waist);
            }
            if iteration + 1 < max_iterations {
                waist.translation.vector += error;
            }
        }
        Err(WaistError::NotConverged {
            iterations: max_iterations,
            error_m,
        })
    }
}
