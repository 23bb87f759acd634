//! The toes of a robot with a toe joint in each foot (thesis 3.3, (3.10)-(3.13); ours:
//! `robots/hrp2-toes.toml` and `hrp2-toes.urdf`, HRP-2 has no toe joint): the robot file's
//! `[toes]` table ([`ToesFile`]) and what it resolves to against the URDF ([`Toes`]).
//!
//! Everything but the largest toe angle comes from the URDF's kinematics, nothing is written
//! by hand: the toe joint's position ahead of the ankle `p_T^x` ([`crate::multibody::toe`]
//! finds the joint), the toe's frontal border (the front of the sole link's box), the stiffness
//! `K = max_angle / (front - p_T^x)` of (3.10)/(3.12) that reaches the largest angle with the
//! CoP at the frontal border (the thesis: 45 degrees at 0.135 m), and the gradient of (3.13):
//! the ankle's displacement after a rotation of the heel by the largest angle about the toe
//! axis, per radian (the thesis translates the polyhedron "by the distance that is covered by
//! the toe ankle after a rotation of 45 degrees"); and the toe joint's speed limit (its URDF
//! `<limit velocity>`), which bounds how fast the plant's heel lifts
//! ([`crate::fake_robot::ToeFlexion`]). The toe plate ([`Toes::plate`]), the sole ahead of the
//! toe joint, is what a foot stands on while its heel is lifted.
//!
//! Sign: the thesis writes (3.13) as `E_c (c - p + (Δc/Δp^φ) K (z^x - p_T^x)) <= e_c`, its
//! `Δc` the CoM's motion relative to the rotated foot. [`Toes::ankle_gradient_m_per_rad`] is
//! the ankle's motion, its negative: the polyhedron moves with the ankle,
//! `E_c (c - p - g K (z^x - p_T^x)) <= e_c`.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

use serde::{Deserialize, Serialize};

use super::{Foot, SoleGeometry};
use crate::geometry::{ConvexPolygon, Vec2};

/// The `[toes]` table: present, the LMPC plans toe flexion ((3.12)-(3.13), with
/// `[constraints] com_reachability`) and the multi-body plant flexes the toe joints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ToesFile {
    /// The toe angle with the CoP at the toe's frontal border, radians: fixes `K` and the
    /// rotation the gradient of (3.13) is measured at. Default 45 degrees (the thesis').
    pub max_angle_rad: f64,
}

impl Default for ToesFile {
    fn default() -> Self {
        ToesFile {
            max_angle_rad: FRAC_PI_4,
        }
    }
}

impl ToesFile {
    /// Checks the keys on their own; the error is `(key, reason)`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let a = self.max_angle_rad;
        if !(a.is_finite() && a > 0.0 && a < FRAC_PI_2) {
            return Err((
                "toes.max_angle_rad".to_string(),
                format!("must be above 0 and below pi/2, got {a}"),
            ));
        }
        Ok(())
    }
}

/// The toes resolved against the URDF; lengths in the left foot frame (x forward from the
/// ankle's ground projection, z up from the sole), the right foot's the same.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Toes {
    /// The toe joint ahead of the ankle, metres: `p_T^x` of (3.10).
    pub joint_x_m: f64,
    /// The toe's frontal border ahead of the ankle, metres.
    pub front_m: f64,
    /// The toe angle at the frontal border, radians.
    pub max_angle_rad: f64,
    /// `K` of (3.10)/(3.12), rad/m.
    pub stiffness_rad_per_m: f64,
    /// The ankle's motion per radian of toe angle, `(x, z)`, m/rad (the gradient of (3.13),
    /// see the module doc for its sign).
    pub ankle_gradient_m_per_rad: [f64; 2],
    /// The toe joint's largest speed, its URDF `<limit velocity>`, rad/s.
    pub max_rate_rad_s: f64,
}

impl Toes {
    /// The toes of a foot whose toe joint is `joint_x_m` ahead of the ankle and whose sole
    /// reaches `front_m` ahead of it, the ankle moving by `ankle_displacement_m` (`(x, z)`,
    /// metres) when the heel is lifted by `file.max_angle_rad`, the joint no faster than
    /// `max_rate_rad_s`; the error is a reason.
    pub fn resolve(
        file: &ToesFile,
        joint_x_m: f64,
        front_m: f64,
        ankle_displacement_m: [f64; 2],
        max_rate_rad_s: f64,
    ) -> Result<Toes, String> {
        if !(max_rate_rad_s.is_finite() && max_rate_rad_s > 0.0) {
            return Err(format!(
                "the toe joint's URDF <limit velocity> must be positive, got {max_rate_rad_s} \
                 rad/s: it bounds how fast the heel lifts"
            ));
        }
        if front_m <= joint_x_m {
            return Err(format!(
                "the sole reaches {front_m:.4} m ahead of the ankle, not beyond the toe joint \
                 at {joint_x_m:.4} m: there is no toe to stand on"
            ));
        }
        let a = file.max_angle_rad;
        Ok(Toes {
            joint_x_m,
            front_m,
            max_angle_rad: a,
            stiffness_rad_per_m: a / (front_m - joint_x_m),
            ankle_gradient_m_per_rad: ankle_displacement_m.map(|d| d / a),
            max_rate_rad_s,
        })
    }

    /// The toe plate of `foot` in its foot frame, shrunk by `margin_m` at its front and sides
    /// (not behind, at the toe joint): the sole of `sole` ahead of the toe joint, what the
    /// foot stands on while its heel is lifted.
    pub fn plate(&self, sole: &SoleGeometry, foot: Foot, margin_m: f64) -> ConvexPolygon {
        let half_x_m = 0.5 * (self.front_m - margin_m - self.joint_x_m);
        let centre = self.plate_centre_m(sole, foot, margin_m);
        ConvexPolygon::rectangle(centre, half_x_m, 0.5 * sole.width_m - margin_m)
    }

    /// The centre of [`Toes::plate`], in the foot frame, metres.
    pub fn plate_centre_m(&self, sole: &SoleGeometry, foot: Foot, margin_m: f64) -> Vec2 {
        let half_x_m = 0.5 * (self.front_m - margin_m - self.joint_x_m);
        Vec2::new(
            self.joint_x_m + half_x_m,
            foot.side_sign() * sole.center_offset_m.y,
        )
    }

    /// The toe angle (3.12), `K (z^x - p_T^x)`, for the CoP `cop_x_m` ahead of the ankle in
    /// the foot frame, radians (negative behind the toe joint: the linear law the LMPC uses).
    pub fn linear_angle_rad(&self, cop_x_m: f64) -> f64 {
        self.stiffness_rad_per_m * (cop_x_m - self.joint_x_m)
    }

    /// The toe angle of (3.10): the linear law ahead of the toe joint, 0 behind it, and at
    /// most the toe joint's travel `max_rad`.
    pub fn angle_rad(&self, cop_x_m: f64, max_rad: f64) -> f64 {
        self.linear_angle_rad(cop_x_m).clamp(0.0, max_rad)
    }
}
