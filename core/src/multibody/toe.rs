//! A toe joint in a foot (thesis 3.3; ours: `robots/hrp2-toes.urdf`, HRP-2 has none): a pitch
//! joint that hangs from a leg's ankle-roll link and carries a toe link, found when the
//! [`super::MultiBody`] is built (`ToeJoint::find`; a movable joint below the ankle of any
//! other shape is refused there, never ignored).
//!
//! The toe angle `phi` is the angle by which the heel is lifted about the toe axis while the toe
//! lies flat: the joint's position is `phi` when its URDF axis is `-y` (as in hrp2-toes.urdf),
//! `-phi` when it is `+y`. With the toe link flat at the sole pose `S` of the reference, the
//! heel's sole frame is `S · J · Rot(y, phi) · J^-1`, `J` the toe joint frame in the sole frame
//! ([`ToeJoint::heel_sole`]): the IK then puts the ankle where the lifted heel carries it.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::{JointLimits, Link};

/// The toe joint of one foot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToeJoint {
    /// Index of the joint in the configuration vector.
    pub q_index: usize,
    /// Index of the toe link.
    pub link: usize,
    /// The toe joint frame (at `q = 0`) in the sole frame.
    pub in_sole: Isometry3<f64>,
    /// `+1` when the joint's axis is `-y` (its position is the toe angle), `-1` for `+y`.
    pub sign: f64,
    /// The joint's URDF limits, radians.
    pub limits: JointLimits,
}

const SHAPE_TOLERANCE: f64 = 1e-12;

impl ToeJoint {
    /// The toe joint below `ankle_link` (the leg's ankle-roll link): `None` when no movable
    /// joint hangs from it; an error naming the joint when one does but is no unrotated pitch
    /// joint, when two do, or when a movable joint hangs below the toe. `sole_in_ankle` is the
    /// sole frame in the ankle-roll link's frame.
    pub(crate) fn find(
        links: &[Link],
        limits: &[JointLimits],
        ankle_link: usize,
        sole_in_ankle: &Isometry3<f64>,
    ) -> Result<Option<ToeJoint>, String> {
        let below = |parent: usize| {
            links
                .iter()
                .enumerate()
                .filter(move |(_, l)| l.parent == Some(parent) && l.q_index.is_some())
        };
        let mut toes = below(ankle_link);
        let Some((link, toe)) = toes.next() else {
            return Ok(None);
        };
        let ankle = &links[ankle_link].name;
        if let Some((_, other)) = toes.next() {
            return Err(format!(
                "the ankle link `{ankle}` carries two movable joints (the parents of `{}` and \
                 `{}`); a foot has at most one toe joint",
                toe.name, other.name
            ));
        }
        let axis = toe.joint_axis.into_inner();
        let sign = if (axis + Vector3::y()).amax() <= SHAPE_TOLERANCE {
            1.0
        } else if (axis - Vector3::y()).amax() <= SHAPE_TOLERANCE {
            -1.0
        } else {
            return Err(format!(
                "the toe joint above `{}` (below the ankle link `{ankle}`) must pitch about y, \
                 its axis is {:?}",
                toe.name, axis
            ));
        };
        if toe.joint_origin.rotation.angle() > SHAPE_TOLERANCE {
            return Err(format!(
                "the toe joint above `{}` has a rotated origin",
                toe.name
            ));
        }
        if let Some((_, deeper)) = below(link).next() {
            return Err(format!(
                "a movable joint (above `{}`) hangs below the toe link `{}`",
                deeper.name, toe.name
            ));
        }
        let q_index = toe.q_index.expect("movable");
        Ok(Some(ToeJoint {
            q_index,
            link,
            in_sole: sole_in_ankle.inverse() * toe.joint_origin,
            sign,
            limits: limits[q_index],
        }))
    }

    /// The joint position of the toe angle `toe_rad`.
    pub fn position_rad(&self, toe_rad: f64) -> f64 {
        self.sign * toe_rad
    }

    /// The heel's sole frame when the toe lies flat at `sole` (the flat foot's sole frame) and
    /// the heel is lifted by `toe_rad` about the toe axis. Allocation-free.
    pub fn heel_sole(&self, sole: &Isometry3<f64>, toe_rad: f64) -> Isometry3<f64> {
        let lift = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), toe_rad);
        sole * self.in_sole
            * Isometry3::from_parts(Default::default(), lift)
            * self.in_sole.inverse()
    }

    /// How far a point fixed to the heel (`point_m`, in the flat sole frame) moves when the
    /// heel is lifted by `toe_rad`, metres in the sole frame.
    pub fn displacement_m(&self, point_m: &Vector3<f64>, toe_rad: f64) -> Vector3<f64> {
        let p = nalgebra::Point3::from(*point_m);
        (self.heel_sole(&Isometry3::identity(), toe_rad) * p).coords - point_m
    }
}
