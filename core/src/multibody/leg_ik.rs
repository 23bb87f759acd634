//! The analytic 6-DoF leg IK (Kajita et al., *Introduction to Humanoid Robotics*, ch. 2;
//! `trackers-and-plants.md` section 4) for HRP-2's leg order hip yaw (z), hip roll (x), hip
//! pitch (y), knee (y), ankle pitch (y), ankle roll (x).
//!
//! What the closed form takes from the URDF, checked when the [`MultiBody`] is built (anything else is
//! refused at construction, never approximated): the hip-yaw joint hangs from the root at an
//! offset `D` (any vector of the waist frame; `robots/hrp2.urdf`: `(0, ±0.095, 0)`); the hip
//! roll and pitch joints sit at the hip-yaw joint's origin (the three hip axes intersect);
//! the knee is `A` straight below the hip (thigh `(0, 0, -A)`, 0.30 m), the ankle pitch `B`
//! straight below the knee (shank `(0, 0, -B)`, 0.30 m), and the ankle roll at the ankle pitch
//! (the ankle axes intersect); every joint origin has no rotation, and the axes are exactly
//! `z, x, y, y, y, x` of their frames. The sole hangs from the ankle-roll link through fixed
//! joints only (`(0, 0, -0.105)` on HRP-2). A toe joint may hang from the ankle-roll link
//! beside the sole ([`super::toe`]); it is not part of the closed form, which solves for the
//! heel's sole frame.
//!
//! With these, the hip-to-ankle vector in the ankle frame, `r = R_F^T (p_B + R_B D - p_F)`,
//! fixes the knee by the law of cosines and the ankle pitch and roll by its direction; the
//! remaining hip rotation `R_B^T R_F Rx(-roll_a) Ry(-pitch_a - knee) = Rz(yaw) Rx(roll)
//! Ry(pitch)` gives the three hip angles. The knee is taken bent forward (`q_knee >= 0`), the
//! solution HRP-2's knee limits allow. A hip-ankle distance beyond `A + B` (or below
//! `|A - B|`) is [`IkError::OutOfReach`] ([`IkError::TooClose`]), an angle outside its URDF
//! limits [`IkError::JointLimit`]: nothing is clamped (the cosine of the knee is clamped to
//! `[-1, 1]` only against rounding, once the distance was checked).

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::toe::ToeJoint;
use super::{JointLimits, Link, MultiBody};
use crate::robot::Foot;

/// A joint of the leg chain, hip to ankle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegJoint {
    /// Hip yaw (z).
    HipYaw,
    /// Hip roll (x).
    HipRoll,
    /// Hip pitch (y).
    HipPitch,
    /// Knee (y).
    Knee,
    /// Ankle pitch (y).
    AnklePitch,
    /// Ankle roll (x).
    AnkleRoll,
}

impl LegJoint {
    /// The six joints, hip to ankle (the order of leg angle arrays).
    pub const ALL: [LegJoint; 6] = [
        LegJoint::HipYaw,
        LegJoint::HipRoll,
        LegJoint::HipPitch,
        LegJoint::Knee,
        LegJoint::AnklePitch,
        LegJoint::AnkleRoll,
    ];
}

/// Why a leg cannot put its sole at a pose. Copy, so that reporting it allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The model was built without legs ([`MultiBody::load`] with `soles = None`).
    #[error("{leg:?} leg: the model was built without legs")]
    NoLegChain {
        /// The leg.
        leg: Foot,
    },
    /// The ankle is farther from the hip than the stretched leg reaches.
    #[error(
        "{leg:?} leg: the ankle is {distance_m:.4} m from the hip, beyond the leg's reach of {reach_m:.4} m"
    )]
    OutOfReach {
        /// The leg.
        leg: Foot,
        /// Hip-to-ankle distance asked for, metres.
        distance_m: f64,
        /// Thigh plus shank, metres.
        reach_m: f64,
    },
    /// The ankle is closer to the hip than the folded leg allows.
    #[error("{leg:?} leg: the ankle is {distance_m:.4} m from the hip, closer than {min_m:.4} m")]
    TooClose {
        /// The leg.
        leg: Foot,
        /// Hip-to-ankle distance asked for, metres.
        distance_m: f64,
        /// The smallest distance, metres.
        min_m: f64,
    },
    /// The pose needs a joint angle outside its URDF limits.
    #[error(
        "{leg:?} leg: {joint:?} would be at {angle_rad:.4} rad, outside [{lower_rad:.4}, {upper_rad:.4}]"
    )]
    JointLimit {
        /// The leg.
        leg: Foot,
        /// The joint.
        joint: LegJoint,
        /// The angle the pose needs, radians.
        angle_rad: f64,
        /// Its lower limit, radians.
        lower_rad: f64,
        /// Its upper limit, radians.
        upper_rad: f64,
    },
}

/// One leg's chain, as the closed form uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct LegChain {
    /// Which leg.
    pub foot: Foot,
    /// Configuration indices of the six joints, hip yaw to ankle roll.
    pub q_indices: [usize; 6],
    /// Link indices of the links the six joints carry (the last is the ankle-roll link).
    pub link_indices: [usize; 6],
    /// Hip-yaw joint origin in the root (waist) frame, metres (`D`).
    pub hip_offset_m: Vector3<f64>,
    /// Hip to knee, metres (`A`).
    pub thigh_m: f64,
    /// Knee to ankle, metres (`B`).
    pub shank_m: f64,
    /// Index of the sole link.
    pub sole_link: usize,
    /// The sole frame in the ankle-roll link's frame.
    pub sole_in_ankle: Isometry3<f64>,
    /// URDF limits of the six joints.
    pub limits: [JointLimits; 6],
    /// The foot's toe joint, if it has one ([`super::toe`]).
    pub toe: Option<ToeJoint>,
}

const AXES: [[f64; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
];
const SHAPE_TOLERANCE: f64 = 1e-12;

impl LegChain {
    /// Finds the chain from the root to `sole` and checks it has the closed form's shape (see
    /// the module doc); the message names what does not fit.
    pub(crate) fn find(
        links: &[Link],
        limits: &[JointLimits],
        foot: Foot,
        sole: &str,
    ) -> Result<LegChain, String> {
        let sole_link = links
            .iter()
            .position(|l| l.name == sole)
            .ok_or_else(|| format!("sole link `{sole}` is not in the URDF"))?;
        let mut movable = [0usize; 6];
        let mut count = 0;
        let mut sole_in_ankle = Isometry3::identity();
        let mut link = sole_link;
        while let Some(parent) = links[link].parent {
            if links[link].q_index.is_some() {
                if count == 6 {
                    return Err(format!("leg of `{sole}`: more than 6 movable joints"));
                }
                movable[count] = link;
                count += 1;
            } else if count == 0 {
                sole_in_ankle = links[link].joint_origin * sole_in_ankle;
            } else {
                return Err(format!(
                    "leg of `{sole}`: fixed joint above link `{}` inside the chain",
                    links[link].name
                ));
            }
            link = parent;
        }
        if count != 6 {
            return Err(format!(
                "leg of `{sole}`: {count} movable joints, the closed-form IK needs 6"
            ));
        }
        movable.reverse();
        let shape = |what: &str| {
            format!(
                "leg of `{sole}`: {what}; the closed-form IK needs hip yaw/roll/pitch (z, x, y) \
                 at one point, the knee (y) and the ankle pitch/roll (y, x) straight below"
            )
        };
        if links[movable[0]].parent != Some(0) {
            return Err(shape("the hip-yaw joint does not hang from the root"));
        }
        let mut lim = [limits[0]; 6];
        let mut q_indices = [0usize; 6];
        for (k, &l) in movable.iter().enumerate() {
            let link = &links[l];
            let axis_error = (link.joint_axis.into_inner() - Vector3::from(AXES[k])).amax();
            if axis_error > SHAPE_TOLERANCE {
                return Err(shape(&format!(
                    "the parent joint of `{}` has another axis",
                    link.name
                )));
            }
            if link.joint_origin.rotation.angle() > SHAPE_TOLERANCE {
                return Err(shape(&format!(
                    "the parent joint of `{}` has a rotated origin",
                    link.name
                )));
            }
            q_indices[k] = link.q_index.expect("movable");
            lim[k] = limits[q_indices[k]];
        }
        let t = |k: usize| links[movable[k]].joint_origin.translation.vector;
        for k in [1, 2, 5] {
            if t(k).amax() > SHAPE_TOLERANCE {
                return Err(shape(&format!("joint {k} is offset from the one before")));
            }
        }
        let vertical = |v: Vector3<f64>| {
            v.x.abs() <= SHAPE_TOLERANCE && v.y.abs() <= SHAPE_TOLERANCE && v.z < 0.0
        };
        if !vertical(t(3)) || !vertical(t(4)) {
            return Err(shape("the thigh or the shank is not straight down"));
        }
        let toe = ToeJoint::find(links, limits, movable[5], &sole_in_ankle)
            .map_err(|e| format!("leg of `{sole}`: {e}"))?;
        Ok(LegChain {
            toe,
            foot,
            q_indices,
            link_indices: movable,
            hip_offset_m: t(0),
            thigh_m: -t(3).z,
            shank_m: -t(4).z,
            sole_link,
            sole_in_ankle,
            limits: lim,
        })
    }

    /// Writes the six leg angles into the configuration vector.
    pub fn write(&self, angles_rad: &[f64; 6], q_rad: &mut [f64]) {
        for (k, &i) in self.q_indices.iter().enumerate() {
            q_rad[i] = angles_rad[k];
        }
    }

    /// Reads the six leg angles from the configuration vector.
    pub fn read(&self, q_rad: &[f64]) -> [f64; 6] {
        self.q_indices.map(|i| q_rad[i])
    }
}

impl MultiBody {
    /// The six angles (hip yaw to ankle roll) that put `foot`'s sole frame at `sole` with the
    /// waist (root) at `waist`, both in the world; see the module doc for the closed form.
    /// Allocation-free.
    pub fn leg_ik(
        &self,
        foot: Foot,
        waist: &Isometry3<f64>,
        sole: &Isometry3<f64>,
    ) -> Result<[f64; 6], IkError> {
        let leg = self.leg(foot).ok_or(IkError::NoLegChain { leg: foot })?;
        let (a, b) = (leg.thigh_m, leg.shank_m);
        let ankle = sole * leg.sole_in_ankle.inverse();
        let hip = waist.translation.vector + waist.rotation * leg.hip_offset_m;
        // Hip from the ankle, in the ankle frame.
        let r = ankle.rotation.inverse() * (hip - ankle.translation.vector);
        let c = r.norm();
        let reach_m = a + b;
        if c > reach_m * (1.0 + 1e-12) {
            return Err(IkError::OutOfReach {
                leg: foot,
                distance_m: c,
                reach_m,
            });
        }
        let min_m = (a - b).abs() + 1e-9 * reach_m;
        if c < min_m {
            return Err(IkError::TooClose {
                leg: foot,
                distance_m: c,
                min_m,
            });
        }
        // Law of cosines for the knee, law of sines for the ankle's share of the bend.
        let knee = ((c * c - a * a - b * b) / (2.0 * a * b))
            .clamp(-1.0, 1.0)
            .acos();
        let ankle_bend = ((a / c) * (PI - knee).sin()).asin();
        let mut ankle_roll = r.y.atan2(r.z);
        if ankle_roll > FRAC_PI_2 {
            ankle_roll -= PI;
        } else if ankle_roll <= -FRAC_PI_2 {
            ankle_roll += PI;
        }
        let sign_z = if r.z < 0.0 { -1.0 } else { 1.0 };
        let ankle_pitch = -r.x.atan2(sign_z * (r.y * r.y + r.z * r.z).sqrt()) - ankle_bend;
        // The hip rotation Rz(yaw) Rx(roll) Ry(pitch).
        let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -ankle_roll);
        let ry = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -ankle_pitch - knee);
        let m = (waist.rotation.inverse() * ankle.rotation * rx * ry).to_rotation_matrix();
        let m = m.matrix();
        let yaw = (-m[(0, 1)]).atan2(m[(1, 1)]);
        let roll = m[(2, 1)].atan2(-m[(0, 1)] * yaw.sin() + m[(1, 1)] * yaw.cos());
        let pitch = (-m[(2, 0)]).atan2(m[(2, 2)]);
        let angles = [yaw, roll, pitch, knee, ankle_pitch, ankle_roll];
        for (k, joint) in LegJoint::ALL.iter().enumerate() {
            let limits = leg.limits[k];
            if !limits.contains(angles[k]) {
                return Err(IkError::JointLimit {
                    leg: foot,
                    joint: *joint,
                    angle_rad: angles[k],
                    lower_rad: limits.lower_rad,
                    upper_rad: limits.upper_rad,
                });
            }
        }
        Ok(angles)
    }
}
