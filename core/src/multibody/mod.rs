//! The multi-body robot of the URDF: its joint tree, forward kinematics, the analytic leg IK,
//! the waist pose that realizes a CoM reference, inverse dynamics (RNEA) and the realized CoP
//! (issue 15, items 1-2; `trackers-and-plants.md` sections 3-5, thesis App. C).
//!
//! This module owns the tree ([`MultiBody`], built once from the URDF that
//! [`crate::robot`] parses; nothing is parsed twice) and the per-link state buffers
//! ([`MultiBodyState`]). Every computation after construction writes into those buffers and
//! allocates nothing:
//! - [`kinematics`]: positions, velocities and accelerations of every link and link CoM, the
//!   whole-body CoM, the waist pose for a CoM reference;
//! - [`leg_ik`]: Kajita's closed-form 6-DoF leg IK, with reach and joint-limit failures as
//!   [`IkError`];
//! - [`dynamics`]: the recursive Newton-Euler algorithm (joint torques and the root wrench)
//!   and the realized CoP, both from the momentum rates and from the root wrench;
//! - [`contact`]: the root wrench distributed over the soles in contact and taken off the
//!   stance legs' joint torques;
//! - [`energy`]: the energy criteria (3.18)-(3.19) of the joint torques over a walk;
//! - [`reachability`]: the CoM reachability polyhedra of the comfortable leg configurations;
//! - [`toe`]: a toe joint in a foot, and the heel's pose when it is flexed;
//! - [`follower`]: the robot following a stream of CoM, waist-yaw and sole references, with
//!   velocities and accelerations by central differences, and its realized CoP.
//!
//! Frames: the world is x forward, y left, z up, gravity `-9.81 m/s^2` along z. Every vector
//! of [`MultiBodyState`] is in world coordinates. A joint maps its parent's frame to its
//! child's by `T(origin) · R(origin) · Rot(axis, q)` (URDF), so the child's frame origin does
//! not move with its own joint.

pub mod contact;
pub mod dynamics;
pub mod energy;
pub mod follower;
pub mod kinematics;
pub mod leg_ik;
pub mod reachability;
pub mod toe;

#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

use crate::robot::urdf::{self, is_movable, pose_to_isometry};
use crate::robot::{Foot, RobotError, RobotFile};

pub use dynamics::{RootMotion, Wrench};
pub use energy::EnergyCriteria;
pub use follower::{FollowedTick, ReferenceFollower, WholeBodyReference};
pub use kinematics::{LinkState, MultiBodyState, WaistError, WaistIteration};
pub use leg_ik::{IkError, LegChain, LegJoint};
pub use reachability::{ComfortSettings, ReachabilityError, ReachabilityPolyhedron};
pub use toe::ToeJoint;

/// Gravity, m/s^2: the LIPM's.
pub use crate::model::GRAVITY_M_S2;

/// One link of the tree and the joint that carries it.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// URDF name of the link.
    pub name: String,
    /// Index of the parent link (`None` for the root, index 0); parents come before children.
    pub parent: Option<usize>,
    /// The parent joint's `<origin>`: the child frame at `q = 0` in the parent frame.
    pub joint_origin: Isometry3<f64>,
    /// The parent joint's unit axis in the child (and parent-joint) frame.
    pub joint_axis: Unit<Vector3<f64>>,
    /// Index of the parent joint in the configuration vector (`None` for fixed joints and the
    /// root).
    pub q_index: Option<usize>,
    /// Mass, kg (0 for a link without `<inertial>`).
    pub mass_kg: f64,
    /// Centre of mass in the link frame, metres.
    pub com_local_m: Vector3<f64>,
    /// Inertia about the CoM, in the link frame's axes, kg m^2.
    pub inertia_local_kg_m2: Matrix3<f64>,
}

/// A joint name that is no movable joint of the model.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("joint `{0}` is not a movable joint of the URDF")]
pub struct UnknownJoint(pub String);

/// The limits of a movable joint, from its URDF `<limit>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position, radians (`-inf` for a continuous joint).
    pub lower_rad: f64,
    /// Highest position, radians (`+inf` for a continuous joint).
    pub upper_rad: f64,
    /// The largest speed, the `<limit>`'s `velocity`, rad/s (as the URDF says; 0 when it
    /// gives none).
    pub velocity_rad_s: f64,
}

impl JointLimits {
    /// True when `q_rad` is inside the limits (bounds included).
    pub fn contains(&self, q_rad: f64) -> bool {
        q_rad >= self.lower_rad && q_rad <= self.upper_rad
    }
}

/// The robot's joint tree with masses and inertias, and its two legs' closed-form chains.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiBody {
    links: Vec<Link>,
    joint_names: Vec<String>,
    limits: Vec<JointLimits>,
    mass_kg: f64,
    legs: Option<[LegChain; 2]>,
}

impl MultiBody {
    /// Reads the URDF at `path` and builds the tree; `soles` names the `[left, right]` sole
    /// links (as the robot file's `left_sole_link` and `right_sole_link`) of a biped, `None`
    /// builds a tree without legs (no [`MultiBody::leg_ik`]).
    pub fn load(path: &Path, soles: Option<[&str; 2]>) -> Result<MultiBody, RobotError> {
        let robot = urdf::read(path, None)?;
        MultiBody::from_robot(&robot, soles, path)
    }

    /// The biped of a robot file (its URDF and sole links) and its half-sitting configuration
    /// (the file's `[half_sitting]`; an unknown joint there is named as its key).
    pub fn of_robot_file(file: &RobotFile) -> Result<(MultiBody, Vec<f64>), RobotError> {
        let model = MultiBody::load(
            &file.urdf_path(),
            Some([&file.left_sole_link, &file.right_sole_link]),
        )?;
        let half_sitting =
            model
                .configuration(&file.half_sitting)
                .map_err(|e| RobotError::Invalid {
                    path: file.source_path().to_path_buf(),
                    key: format!("half_sitting.{}", e.0),
                    reason: e.to_string(),
                })?;
        Ok((model, half_sitting))
    }

    /// Builds the tree from a parsed URDF (`path` only labels errors; `soles` as in
    /// [`MultiBody::load`]). Only revolute, continuous and fixed joints are accepted; the
    /// legs must have the shape [`leg_ik`] solves in closed form.
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        soles: Option<[&str; 2]>,
        path: &Path,
    ) -> Result<MultiBody, RobotError> {
        let error = |message: String| RobotError::Urdf {
            path: path.to_path_buf(),
            referenced_by: None,
            message,
        };
        let (links, joint_names, limits) = build_tree(robot).map_err(error)?;
        let mass_kg: f64 = links.iter().map(|l| l.mass_kg).sum();
        if mass_kg <= 0.0 {
            return Err(error(
                "total mass is zero: no link has an <inertial> mass".to_string(),
            ));
        }
        let leg = |foot, sole| LegChain::find(&links, &limits, foot, sole).map_err(error);
        let legs = match soles {
            Some([left, right]) => Some([leg(Foot::Left, left)?, leg(Foot::Right, right)?]),
            None => None,
        };
        Ok(MultiBody {
            links,
            joint_names,
            limits,
            mass_kg,
            legs,
        })
    }

    /// The links, parents before children; the root is link 0.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Number of movable joints: the length of a configuration vector.
    pub fn dof(&self) -> usize {
        self.joint_names.len()
    }

    /// Names of the movable joints in configuration order (the URDF's file order, as
    /// [`crate::robot::UrdfSummary::movable_joints`]).
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Index of the movable joint called `name` in the configuration vector.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|j| j == name)
    }

    /// Position limits of every movable joint, in configuration order.
    pub fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// Total mass, kg.
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// The closed-form chain of `foot`'s leg (`None` for a tree built without legs).
    pub fn leg(&self, foot: Foot) -> Option<&LegChain> {
        self.legs.as_ref().map(|legs| &legs[foot.index()])
    }

    /// A configuration vector from joint name → position (for example the robot file's
    /// `[half_sitting]`); joints not named are at 0. Fails on a name that is no movable joint.
    pub fn configuration(
        &self,
        positions: &BTreeMap<String, f64>,
    ) -> Result<Vec<f64>, UnknownJoint> {
        let mut q = vec![0.0; self.dof()];
        for (name, value) in positions {
            let i = self
                .joint_index(name)
                .ok_or_else(|| UnknownJoint(name.clone()))?;
            q[i] = *value;
        }
        Ok(q)
    }
}

/// The tree in topological order (breadth first from the root), the movable joint names in
/// file order and their limits.
type Tree = (Vec<Link>, Vec<String>, Vec<JointLimits>);

fn build_tree(robot: &urdf_rs::Robot) -> Result<Tree, String> {
    let movable: Vec<&urdf_rs::Joint> = robot
        .joints
        .iter()
        .filter(|j| is_movable(&j.joint_type))
        .collect();
    let mut joint_names = Vec::with_capacity(movable.len());
    let mut limits = Vec::with_capacity(movable.len());
    for joint in &movable {
        let limit = match joint.joint_type {
            urdf_rs::JointType::Revolute => JointLimits {
                lower_rad: joint.limit.lower,
                upper_rad: joint.limit.upper,
                velocity_rad_s: joint.limit.velocity,
            },
            urdf_rs::JointType::Continuous => JointLimits {
                lower_rad: f64::NEG_INFINITY,
                upper_rad: f64::INFINITY,
                velocity_rad_s: joint.limit.velocity,
            },
            _ => {
                return Err(format!(
                    "joint `{}`: {:?} joints are not supported by the multi-body model",
                    joint.name, joint.joint_type
                ));
            }
        };
        if limit.lower_rad.is_nan() || limit.upper_rad.is_nan() || limit.lower_rad > limit.upper_rad
        {
            return Err(format!(
                "joint `{}`: lower limit {} above upper limit {}",
                joint.name, limit.lower_rad, limit.upper_rad
            ));
        }
        joint_names.push(joint.name.clone());
        limits.push(limit);
    }
    for joint in &robot.joints {
        if !is_movable(&joint.joint_type) && joint.joint_type != urdf_rs::JointType::Fixed {
            return Err(format!(
                "joint `{}`: {:?} joints are not supported by the multi-body model",
                joint.name, joint.joint_type
            ));
        }
    }

    let root = robot
        .links
        .iter()
        .find(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
        .ok_or("no root link")?;
    let mut links = vec![make_link(root, None, None, &joint_names)?];
    let mut next = 0;
    while next < links.len() {
        let parent_name = links[next].name.clone();
        for joint in robot.joints.iter().filter(|j| j.parent.link == parent_name) {
            let child = robot
                .links
                .iter()
                .find(|l| l.name == joint.child.link)
                .ok_or_else(|| format!("joint `{}`: no child link", joint.name))?;
            links.push(make_link(child, Some(next), Some(joint), &joint_names)?);
        }
        next += 1;
        if links.len() > robot.links.len() {
            return Err("the joint graph is not a tree".to_string());
        }
    }
    if links.len() != robot.links.len() {
        return Err("links not connected to the root".to_string());
    }
    Ok((links, joint_names, limits))
}

fn make_link(
    link: &urdf_rs::Link,
    parent: Option<usize>,
    joint: Option<&urdf_rs::Joint>,
    joint_names: &[String],
) -> Result<Link, String> {
    let mass_kg = link.inertial.mass.value;
    if !mass_kg.is_finite() || mass_kg < 0.0 {
        return Err(format!(
            "link `{}`: mass {mass_kg} is negative or not finite",
            link.name
        ));
    }
    let inertial = pose_to_isometry(&link.inertial.origin);
    let i = &link.inertial.inertia;
    let inertia = Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    );
    if !inertial
        .translation
        .vector
        .iter()
        .chain(inertia.iter())
        .all(|v| v.is_finite())
    {
        return Err(format!("link `{}`: non-finite inertial", link.name));
    }
    let r = inertial.rotation.to_rotation_matrix();
    let (joint_origin, joint_axis, q_index) = match joint {
        None => (Isometry3::identity(), Vector3::z_axis(), None),
        Some(j) => {
            let axis = Unit::try_new(Vector3::from(j.axis.xyz.0), 1e-12)
                .ok_or_else(|| format!("joint `{}`: zero axis", j.name))?;
            let q_index = if is_movable(&j.joint_type) {
                joint_names.iter().position(|n| *n == j.name)
            } else {
                None
            };
            (pose_to_isometry(&j.origin), axis, q_index)
        }
    };
    Ok(Link {
        name: link.name.clone(),
        parent,
        joint_origin,
        joint_axis,
        q_index,
        mass_kg,
        com_local_m: inertial.translation.vector,
        inertia_local_kg_m2: r.matrix() * inertia * r.matrix().transpose(),
    })
}
