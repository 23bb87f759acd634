//! The whole robot following a stream of references (the realized CoP of issue 15, item 2,
//! along a walk): each tick, the waist pose and leg angles that realize the reference's CoM
//! and soles ([`MultiBody::waist_for_com`], arms and chest held), then joint and waist
//! velocities and accelerations by second-order central differences at the tick period
//! (`trackers-and-plants.md` section 5), then inverse dynamics and the realized CoP. A foot
//! with a toe joint takes the reference's toe angle: the leg reaches for the lifted heel and the
//! toe joint moves with it, so the toe link and the heel enter the differences and the RNEA.
//! The root wrench is then distributed over the soles the reference says are in contact and
//! taken off their legs' torques ([`super::contact`]): the torques are those of a robot
//! standing on its feet, not of legs hanging from the waist.
//!
//! Central differences need the next tick, so the follower answers one tick late: pushing the
//! reference of tick k returns the motion of tick k - 1. The error of the differences is of
//! order `dt^2` (the tests measure it against the exact derivatives).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::MultiBody;
use super::dynamics::{RootMotion, Wrench};
use super::kinematics::{MultiBodyState, WaistError, WaistIteration};
use crate::robot::Foot;

/// What the whole body is asked to do at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WholeBodyReference {
    /// Whole-body CoM, world frame, metres.
    pub com_m: Vector3<f64>,
    /// Waist yaw, radians (waist roll and pitch are 0).
    pub waist_yaw_rad: f64,
    /// Sole frames `[left, right]` in the world, of the flat foot (the toe link's, when the
    /// heel is lifted about the toe).
    pub soles: [Isometry3<f64>; 2],
    /// Toe angles `[left, right]`, radians: the heel lifted about the toe joint
    /// ([`super::toe`]); 0 for a foot without one.
    pub toe_rad: [f64; 2],
    /// Which soles `[left, right]` the ground carries the robot on (the tracked reference's
    /// support): the root wrench is distributed over them and taken off their legs' joint
    /// torques ([`super::contact`]).
    pub in_contact: [bool; 2],
}

/// The motion and wrench of one tick of a [`ReferenceFollower`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowedTick {
    /// The waist's motion (pose, velocity, acceleration by central differences).
    pub root: RootMotion,
    /// The RNEA root wrench: the wrench the ground exerts on the robot.
    pub wrench: Wrench,
    /// Its share on each sole in contact `[left, right]` (`None` off the ground), taken off
    /// the joint torques ([`MultiBody::distribute_contact_wrench`]).
    pub contact_wrenches: [Option<Wrench>; 2],
    /// The realized CoP on the ground `z = 0` from the momentum rates, metres (`None` when the
    /// robot is not pressed on the ground).
    pub realized_cop_m: Option<[f64; 2]>,
    /// The CoP of the same motion with the whole mass at the whole-body CoM, metres
    /// ([`MultiBody::point_mass_cop_m`]; `None` without pressure): the realized CoP minus
    /// this one is what the legs' motion adds to the LIPM's CoP.
    pub point_mass_cop_m: Option<[f64; 2]>,
    /// The whole-body CoM, metres.
    pub com_m: Vector3<f64>,
}

/// Follows references tick by tick; all buffers are allocated by [`ReferenceFollower::new`].
#[derive(Debug, Clone)]
pub struct ReferenceFollower {
    dt_s: f64,
    iteration: WaistIteration,
    /// Configurations of ticks k - 2, k - 1, k (oldest first).
    q_rad: [Vec<f64>; 3],
    q_scratch: Vec<f64>,
    waists: [Isometry3<f64>; 3],
    /// The links the ground pushes at ticks k - 2, k - 1, k ([`MultiBody::contact_link`]).
    contact_links: [[Option<usize>; 2]; 3],
    pushed: usize,
    qd_rad_s: Vec<f64>,
    qdd_rad_s2: Vec<f64>,
    /// Joint torques of the last [`FollowedTick`], N m, configuration order.
    pub torques_n_m: Vec<f64>,
    /// Link states of the last [`FollowedTick`].
    pub state: MultiBodyState,
}

impl ReferenceFollower {
    /// A follower of `model` at the tick period `dt_s`, starting from the configuration
    /// `initial_q_rad` (its arms and chest are held throughout; its leg angles are replaced
    /// by the first reference's IK).
    pub fn new(
        model: &MultiBody,
        initial_q_rad: &[f64],
        dt_s: f64,
        iteration: WaistIteration,
    ) -> ReferenceFollower {
        assert!(dt_s > 0.0, "tick period must be positive");
        let q = initial_q_rad.to_vec();
        ReferenceFollower {
            dt_s,
            iteration,
            q_rad: [q.clone(), q.clone(), q.clone()],
            q_scratch: q,
            waists: [Isometry3::identity(); 3],
            contact_links: [[None; 2]; 3],
            pushed: 0,
            qd_rad_s: vec![0.0; model.dof()],
            qdd_rad_s2: vec![0.0; model.dof()],
            torques_n_m: vec![0.0; model.dof()],
            state: MultiBodyState::new(model),
        }
    }

    /// The joint velocities of the last differentiated tick (the one whose torques
    /// [`Self::torques_n_m`] holds), rad/s, by central differences.
    pub fn velocities_rad_s(&self) -> &[f64] {
        &self.qd_rad_s
    }

    /// The configuration solved for the last pushed reference.
    pub fn latest_q_rad(&self) -> &[f64] {
        &self.q_rad[2]
    }

    /// Solves the reference of the next tick; returns the motion of the tick before it once
    /// three references were pushed (`Ok(None)` before). A reference the legs cannot realize
    /// is an error and leaves the follower's history as it was (the next push differentiates
    /// across the gap as if it were one tick). Allocation-free.
    pub fn push(
        &mut self,
        model: &MultiBody,
        reference: &WholeBodyReference,
    ) -> Result<Option<FollowedTick>, WaistError> {
        // Solve into the scratch configuration, starting from the newest one.
        self.q_scratch.copy_from_slice(&self.q_rad[2]);
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), reference.waist_yaw_rad);
        let heels = [Foot::Left, Foot::Right].map(|foot| {
            let (sole, toe_rad) = (
                &reference.soles[foot.index()],
                reference.toe_rad[foot.index()],
            );
            match model.leg(foot).and_then(|leg| leg.toe) {
                Some(toe) => {
                    self.q_scratch[toe.q_index] = toe.position_rad(toe_rad);
                    toe.heel_sole(sole, toe_rad)
                }
                None => *sole,
            }
        });
        let waist = model.waist_for_com(
            &reference.com_m,
            &rotation,
            [Some(&heels[0]), Some(&heels[1])],
            &mut self.q_scratch,
            &mut self.state,
            self.iteration,
        )?;
        self.q_rad.rotate_left(1);
        std::mem::swap(&mut self.q_rad[2], &mut self.q_scratch);
        self.waists.rotate_left(1);
        self.waists[2] = waist;
        self.contact_links.rotate_left(1);
        self.contact_links[2] = [Foot::Left, Foot::Right].map(|foot| {
            let i = foot.index();
            reference.in_contact[i]
                .then(|| model.contact_link(foot, reference.toe_rad[i]))
                .flatten()
        });
        self.pushed += 1;
        if self.pushed < 3 {
            return Ok(None);
        }
        Ok(Some(self.differentiate(model)))
    }

    /// Central differences at the middle tick, then RNEA, the contact wrenches taken off the
    /// stance legs' torques, and the realized CoP.
    fn differentiate(&mut self, model: &MultiBody) -> FollowedTick {
        let (dt, [a, b, c]) = (self.dt_s, &self.q_rad);
        for i in 0..model.dof() {
            self.qd_rad_s[i] = (c[i] - a[i]) / (2.0 * dt);
            self.qdd_rad_s2[i] = (c[i] - 2.0 * b[i] + a[i]) / (dt * dt);
        }
        let [wa, wb, wc] = self.waists;
        let (pa, pb, pc) = (
            wa.translation.vector,
            wb.translation.vector,
            wc.translation.vector,
        );
        // Rotation increments as rotation vectors (world frame).
        let back = (wb.rotation * wa.rotation.inverse()).scaled_axis();
        let ahead = (wc.rotation * wb.rotation.inverse()).scaled_axis();
        let root = RootMotion {
            pose: wb,
            linear_velocity_m_s: (pc - pa) / (2.0 * dt),
            angular_velocity_rad_s: (ahead + back) / (2.0 * dt),
            linear_acceleration_m_s2: (pc - 2.0 * pb + pa) / (dt * dt),
            angular_acceleration_rad_s2: (ahead - back) / (dt * dt),
        };
        let wrench = model.inverse_dynamics(
            &root,
            b,
            &self.qd_rad_s,
            &self.qdd_rad_s2,
            &mut self.state,
            &mut self.torques_n_m,
        );
        let links = self.contact_links[1];
        let contact_wrenches = model.distribute_contact_wrench(&self.state, &wrench, links);
        model.apply_contact_wrenches(&self.state, links, &contact_wrenches, &mut self.torques_n_m);
        FollowedTick {
            root,
            wrench,
            contact_wrenches,
            realized_cop_m: model.realized_cop_m(&self.state, 0.0),
            point_mass_cop_m: model.point_mass_cop_m(&self.state, 0.0),
            com_m: model.com_m(&self.state),
        }
    }
}
