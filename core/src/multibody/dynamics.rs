//! Inverse dynamics by the recursive Newton-Euler algorithm (Luh, Walker and Paul; Featherstone,
//! *Rigid Body Dynamics Algorithms*, ch. 5, here in world-frame vectors), and the realized CoP
//! of the multi-body robot (`trackers-and-plants.md` section 5: the thesis' (3.26) with its
//! typos corrected), from the momentum rates and from the RNEA root wrench.

use nalgebra::{Isometry3, Vector3};

use super::kinematics::MultiBodyState;
use super::{GRAVITY_M_S2, MultiBody};

/// Pose, velocity and acceleration of the root (the waist), in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootMotion {
    /// The root frame in the world.
    pub pose: Isometry3<f64>,
    /// Velocity of the root frame's origin, m/s.
    pub linear_velocity_m_s: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular_velocity_rad_s: Vector3<f64>,
    /// Acceleration of the root frame's origin, m/s^2.
    pub linear_acceleration_m_s2: Vector3<f64>,
    /// Angular acceleration, rad/s^2.
    pub angular_acceleration_rad_s2: Vector3<f64>,
}

impl RootMotion {
    /// The root at rest at `pose`.
    pub fn at_rest(pose: Isometry3<f64>) -> RootMotion {
        RootMotion {
            pose,
            linear_velocity_m_s: Vector3::zeros(),
            angular_velocity_rad_s: Vector3::zeros(),
            linear_acceleration_m_s2: Vector3::zeros(),
            angular_acceleration_rad_s2: Vector3::zeros(),
        }
    }
}

/// A force and a moment about the world origin, in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force, N.
    pub force_n: Vector3<f64>,
    /// Moment about the world origin, N m.
    pub moment_n_m: Vector3<f64>,
}

impl Wrench {
    /// The centre of pressure on the horizontal ground at height `ground_z_m` of this wrench,
    /// taken as the contact wrench on the robot: the point of the ground about which the
    /// moment has no horizontal part, `(-n_y / f_z, n_x / f_z)` with `n` about
    /// `(0, 0, ground_z_m)`. `None` when `f_z <= 0` (no pressure).
    pub fn cop_m(&self, ground_z_m: f64) -> Option<[f64; 2]> {
        let f = self.force_n;
        if f.z <= 0.0 {
            return None;
        }
        // n_P = n_O - P x f with P = (0, 0, ground_z).
        let p = Vector3::new(0.0, 0.0, ground_z_m);
        let n = self.moment_n_m - p.cross(&f);
        Some([-n.y / f.z, n.x / f.z])
    }
}

impl MultiBody {
    /// Inverse dynamics (RNEA) under gravity: writes the joint torques (N m, configuration
    /// order) into `torques_n_m` and returns the root wrench, the wrench the environment must
    /// exert on the robot (through the feet) for this motion. The forward pass is
    /// [`MultiBody::motion`]; the backward pass, leaves to root, for a link k with CoM `c_k`,
    /// world inertia `I_k = R I R^T` and children j:
    /// `F_k = m_k (a_c + g e_z)`, `N_k = I_k dw_k + w_k x I_k w_k`,
    /// `f_k = F_k + sum_j f_j`, `n_k = N_k + (c_k - o_k) x F_k + sum_j (n_j + (o_j - o_k) x f_j)`
    /// (moments about the link's origin `o_k`), and the torque of k's joint is `z_k . n_k`.
    /// Leaves every link's `joint_force_n` / `joint_moment_n_m` in `state`. Allocation-free.
    pub fn inverse_dynamics(
        &self,
        root: &RootMotion,
        q_rad: &[f64],
        qd_rad_s: &[f64],
        qdd_rad_s2: &[f64],
        state: &mut MultiBodyState,
        torques_n_m: &mut [f64],
    ) -> Wrench {
        assert_eq!(torques_n_m.len(), self.dof(), "torque length");
        self.motion(root, q_rad, qd_rad_s, qdd_rad_s2, state);
        let g = Vector3::new(0.0, 0.0, GRAVITY_M_S2);
        for (link, s) in self.links.iter().zip(state.links.iter_mut()) {
            let force = link.mass_kg * (s.com_acceleration_m_s2 + g);
            let w = s.angular_velocity_rad_s;
            let inertia = world_inertia(link.inertia_local_kg_m2, &s.pose);
            let moment_com = inertia * s.angular_acceleration_rad_s2 + w.cross(&(inertia * w));
            s.joint_force_n = force;
            s.joint_moment_n_m = moment_com + (s.com_m - s.pose.translation.vector).cross(&force);
        }
        for i in (1..self.links.len()).rev() {
            let p = self.links[i].parent.expect("only the root has no parent");
            let child = state.links[i];
            let lever = child.pose.translation.vector - state.links[p].pose.translation.vector;
            let parent = &mut state.links[p];
            parent.joint_force_n += child.joint_force_n;
            parent.joint_moment_n_m += child.joint_moment_n_m + lever.cross(&child.joint_force_n);
        }
        torques_n_m.fill(0.0);
        for (link, s) in self.links.iter().zip(&state.links) {
            if let Some(j) = link.q_index {
                let z = s.pose.rotation * link.joint_axis.into_inner();
                torques_n_m[j] = z.dot(&s.joint_moment_n_m);
            }
        }
        let root_state = &state.links[0];
        Wrench {
            force_n: root_state.joint_force_n,
            moment_n_m: root_state.joint_moment_n_m
                + root_state
                    .pose
                    .translation
                    .vector
                    .cross(&root_state.joint_force_n),
        }
    }

    /// The realized CoP on the ground at height `ground_z_m`, from the link masses, CoM
    /// positions and accelerations and angular momentum rates of the state's last
    /// [`MultiBody::motion`] (`trackers-and-plants.md` section 5, the thesis' (3.26) with
    /// (a) the angular terms outside the mass sums, (b) the signs `-dL_y` in x and `+dL_x` in
    /// y, (c) the gyroscopic term kept):
    /// `p_x = (sum m (cdd_z + g) c_x - m (c_z - p_z) cdd_x - sum dL_y) / sum m (cdd_z + g)`,
    /// `p_y = (sum m (cdd_z + g) c_y - m (c_z - p_z) cdd_y + sum dL_x) / sum m (cdd_z + g)`,
    /// with `dL_k = I_k dw_k + w_k x I_k w_k`. `None` when the denominator (the vertical
    /// contact force) is not positive.
    pub fn realized_cop_m(&self, state: &MultiBodyState, ground_z_m: f64) -> Option<[f64; 2]> {
        let (mut num_x, mut num_y, mut den) = (0.0, 0.0, 0.0);
        for (link, s) in self.links.iter().zip(&state.links) {
            let (m, c, a) = (link.mass_kg, s.com_m, s.com_acceleration_m_s2);
            let w = s.angular_velocity_rad_s;
            let inertia = world_inertia(link.inertia_local_kg_m2, &s.pose);
            let dl = inertia * s.angular_acceleration_rad_s2 + w.cross(&(inertia * w));
            let vertical = m * (a.z + GRAVITY_M_S2);
            num_x += vertical * c.x - m * (c.z - ground_z_m) * a.x - dl.y;
            num_y += vertical * c.y - m * (c.z - ground_z_m) * a.y + dl.x;
            den += vertical;
        }
        (den > 0.0).then(|| [num_x / den, num_y / den])
    }
    /// The CoP of the same motion as if the robot were a point mass at its whole-body CoM `c`
    /// (the LIPM's CoP, (2.3) with the height of the state):
    /// `p = c_xy - (c_z - p_z) cdd_xy / (cdd_z + g)`, with `cdd` the whole-body CoM
    /// acceleration `sum m_k cdd_k / M`. Its difference to [`MultiBody::realized_cop_m`] is
    /// what the distribution of the mass and its angular momentum add (thesis App. C). `None`
    /// when the robot is not pressed on the ground.
    pub fn point_mass_cop_m(&self, state: &MultiBodyState, ground_z_m: f64) -> Option<[f64; 2]> {
        let (mut mass, mut moment, mut force) = (0.0, Vector3::zeros(), Vector3::zeros());
        for (link, s) in self.links.iter().zip(&state.links) {
            mass += link.mass_kg;
            moment += s.com_m * link.mass_kg;
            force += s.com_acceleration_m_s2 * link.mass_kg;
        }
        let (c, a) = (moment / mass, force / mass);
        let vertical = a.z + GRAVITY_M_S2;
        (mass > 0.0 && vertical > 0.0).then(|| {
            let h = (c.z - ground_z_m) / vertical;
            [c.x - h * a.x, c.y - h * a.y]
        })
    }
}

/// The inertia about the CoM in world axes, `R I R^T`.
fn world_inertia(local: nalgebra::Matrix3<f64>, pose: &Isometry3<f64>) -> nalgebra::Matrix3<f64> {
    let r = pose.rotation.to_rotation_matrix();
    r.matrix() * local * r.matrix().transpose()
}
