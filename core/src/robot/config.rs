//! The robot TOML file (`robots/hrp2.toml`): its schema ([`RobotFile`]), its validation and its
//! resolution against the URDF it names into a [`Robot`]. This module owns everything a URDF
//! cannot say (CoM height for the LIPM, CoP margin, timing, step polygon, hip-yaw limits, cost
//! weights, half-sitting posture) and the cross-checks between the two files. The URDF gives the
//! mass, the sole rectangle (from the sole links' `<box>`), the ankle height, the feet distance
//! and the CoM in half-sitting.
//!
//! Schema (every table and key rejects unknown names; keys with a default may be omitted):
//!
//! ```toml
//! urdf = "hrp2.urdf"          # required, relative to the TOML file
//! left_sole_link = "l_sole"   # required
//! right_sole_link = "r_sole"  # required
//! com_height_m = 0.814        # required, within 10 % of the URDF half-sitting CoM height
//! cop_margin_m = 0.03         # required, >= 0, < half the sole width and length
//! swing_height_m = 0.05       # default 0.05
//! sole_clearance_m = 0.01     # default 0.01: the gap kept between the soles
//! max_feet_angle_deg = 5.0    # toes together; default the collision-free angle
//! max_feet_opening_deg = 5.0  # toes apart; default the collision-free angle
//! [half_sitting]              # default empty; joint name = position (rad or m), missing = 0
//! [timing]                    # every key defaults to the HRP-2 value shown in hrp2.toml
//! [step_polygon]              # required: x_m, y_m (either orientation)
//! [hip_yaw]                   # required: lower_rad, upper_rad, velocity_rad_s, acceleration_rad_s2
//! [weights]                   # CostWeights, every key has a default
//! [constraints]               # swing_speed_max_m_s (optional), terminal_capture_point (false)
//! [command_limits]            # CommandLimits, every key has a default (all positive)
//! [model]                     # the LMPC's CoP model, default kind = "point-mass"
//! kind = "three-mass"         # "point-mass" (2.39) or "three-mass" (App. C, (3.28)-(3.44))
//! waist_mass_kg = 48.0        # optional: m_w; default the robot mass - 2 leg_mass_kg
//! leg_mass_kg = 5.0           # optional: m_l = m_r (>= 0); default from the URDF's leg links
//! leg_height_m = 0.2          # optional: leg masses above the soles; default from the URDF
//! [toes]                      # toe flexion (3.10)-(3.13): a URDF with toe joints; absent = none
//! max_angle_rad = 0.785398    # toe angle with the CoP at the toe's front; default 45 deg
//! [vertical]                  # the CoM height profile of chapter 3 (3.16); default flat
//! double_support_height_m = 0.80  # c^z at lift-off and touchdown; default com_height_m
//! single_support_height_m = 0.85  # c^z mid single support; default com_height_m
//! redirection_speed_m_s = 0.05    # |c'^z| at lift-off (up) and touchdown (down); default 0
//! ```
//!
//! `waist_mass_kg + 2 leg_mass_kg` must equal the URDF mass (to 1e-4 of it); with only one of
//! them given the other one makes up the rest (see [`crate::three_mass`] for the defaults).
//! The `[vertical]` heights must lie within 10 % of `com_height_m`, the single support not
//! below the double support, the speed non-negative and `c̈^z + g` positive throughout
//! ([`crate::vertical`]); a profile that is not flat needs the point-mass model.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::error::RobotError;
use super::toes::{Toes, ToesFile};
use super::urdf::{self, UrdfSummary};
use super::{
    CommandLimits, CostWeights, GaitTiming, HipYawLimits, OptionalConstraints, Robot, SoleGeometry,
};
use crate::geometry::{ConvexPolygon, Vec2};
use crate::multibody::reachability::{ComfortSettings, ReachabilityPolyhedron};
use crate::three_mass::{CopModel, ThreeMass};
use crate::vertical::{ProfileError, SupportTicks, VerticalFile, VerticalProfile};

/// The effective leg mass riding on the sole `sole_link` and its height above the sole
/// ([`crate::three_mass`]): each link between the root and the sole, with its CoM at height
/// `z_i` in half-sitting, counts `s_i m_i` with `s_i = (z_hip - z_i) / (z_hip - z_sole)`
/// clamped to `[0, 1]` (the fraction of the foot's horizontal motion it follows when the leg
/// swings about the hip, `z_hip` the height of the leg's first joint); the height is the
/// `s m`-weighted mean of `z_i - z_sole`. `(0, 0)` when the chain has no mass.
fn effective_leg_mass(
    model: &urdf_rs::Robot,
    summary: &UrdfSummary,
    sole_link: &str,
) -> (f64, f64) {
    // The chain from the sole up to (not including) the root.
    let mut chain = Vec::new();
    let mut link = sole_link.to_string();
    while let Some(joint) = model.joints.iter().find(|j| j.child.link == link) {
        chain.push(link.clone());
        link = joint.parent.link.clone();
    }
    let z_of = |name: &str| summary.frame(name).map(|f| f.translation.vector.z);
    let (Some(z_sole), Some(top)) = (z_of(sole_link), chain.last()) else {
        return (0.0, 0.0);
    };
    let Some(z_hip) = z_of(top) else {
        return (0.0, 0.0);
    };
    let span = z_hip - z_sole;
    let (mut mass, mut moment) = (0.0, 0.0);
    for name in &chain {
        let (Some(l), Some(frame)) = (
            model.links.iter().find(|l| &l.name == name),
            summary.frame(name),
        ) else {
            continue;
        };
        let com = frame * Point3::from(Vector3::from(l.inertial.origin.xyz.0));
        let s = if span > 0.0 {
            ((z_hip - com.z) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        mass += s * l.inertial.mass.value;
        moment += s * l.inertial.mass.value * (com.z - z_sole);
    }
    if mass > 0.0 {
        (mass, moment / mass)
    } else {
        (0.0, 0.0)
    }
}

/// Relative tolerance on "integer multiple" checks of durations.
const MULTIPLE_TOLERANCE: f64 = 1e-6;
/// Allowed relative difference between `com_height_m` and the URDF half-sitting CoM height.
const COM_HEIGHT_TOLERANCE: f64 = 0.10;
/// Tolerance on the symmetry and flatness checks of the two soles, metres.
const FOOT_TOLERANCE_M: f64 = 1e-3;
/// Tolerance on the sole orientation checks, radians.
const FOOT_TOLERANCE_RAD: f64 = 1e-3;

/// The robot TOML file as written (see the module documentation for the schema). Obtain one
/// with [`RobotFile::read`] or [`RobotFile::from_toml_str`], check it with
/// [`RobotFile::validate`] and turn it into a [`Robot`] with [`RobotFile::resolve`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Path of the URDF, relative to the TOML file unless absolute.
    pub urdf: PathBuf,
    /// URDF link whose frame is the left sole: on the ground, under the ankle.
    pub left_sole_link: String,
    /// URDF link whose frame is the right sole.
    pub right_sole_link: String,
    /// CoM height used by the LIPM, metres.
    pub com_height_m: f64,
    /// CoP safety margin inside the sole rectangle, metres.
    pub cop_margin_m: f64,
    /// Swing-foot lift height, metres.
    #[serde(default = "default_swing_height_m")]
    pub swing_height_m: f64,
    /// Gap kept between the two soles, metres: the collision-free angles between the feet
    /// ([`SoleGeometry::collision_free_angles`]) keep it at the inner edge of the step polygon.
    #[serde(default = "default_sole_clearance_m")]
    pub sole_clearance_m: f64,
    /// Maximum yaw angle between the two feet with their toes pointing together, degrees
    /// (default: the collision-free angle).
    #[serde(default)]
    pub max_feet_angle_deg: Option<f64>,
    /// Maximum yaw angle between the feet when their toes point apart, degrees (default: the
    /// collision-free angle).
    #[serde(default)]
    pub max_feet_opening_deg: Option<f64>,
    /// Half-sitting posture: joint name → position (rad, or m for prismatic joints). Joints not
    /// listed are at 0.
    #[serde(default)]
    pub half_sitting: BTreeMap<String, f64>,
    /// Gait and MPC timing.
    #[serde(default)]
    pub timing: TimingFile,
    /// Kinematic step polygon.
    pub step_polygon: StepPolygonFile,
    /// Hip-yaw limits of the left leg.
    pub hip_yaw: HipYawFile,
    /// Cost weights.
    #[serde(default)]
    pub weights: CostWeights,
    /// Optional constraints.
    #[serde(default)]
    pub constraints: ConstraintsFile,
    /// Velocity command range and rate limits.
    #[serde(default)]
    pub command_limits: CommandLimits,
    /// The CoP model of the LMPC (point mass or three masses).
    #[serde(default)]
    pub model: ModelFile,
    /// Toe flexion (thesis 3.3, (3.10)-(3.13)) for a URDF with toe joints.
    #[serde(default)]
    pub toes: Option<ToesFile>,
    /// CoM reachability polyhedra (thesis 3.3), as `walkgen robot polyhedra` wrote them.
    #[serde(default)]
    pub reachability: Option<ReachabilityFile>,
    /// The CoM height profile (chapter 3); flat at `com_height_m` by default.
    #[serde(default)]
    pub vertical: VerticalFile,
    /// The file this was read from (labels errors, anchors the relative URDF path).
    #[serde(skip)]
    source: PathBuf,
}

/// The `[reachability]` table: the CoM reachability polyhedra of the two soles (thesis 3.3,
/// [`crate::multibody::reachability`]), generated from the URDF by `walkgen robot polyhedra`
/// and kept with the command and the settings that made them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReachabilityFile {
    /// The command that wrote the table.
    pub command: String,
    /// What a comfortable configuration was.
    pub comfort: ComfortSettings,
    /// The left sole's faces, `[nx, ny, nz, b]`: `n . c <= b` for the CoM `c` in the sole's
    /// frame, metres; unit outward normals.
    pub left: Vec<[f64; 4]>,
    /// The right sole's faces.
    pub right: Vec<[f64; 4]>,
}

/// Fewest faces a stored polyhedron may have (a bounded polyhedron has at least four).
const MIN_REACHABILITY_FACES: usize = 4;

impl ReachabilityFile {
    /// The two polyhedra, `[left, right]`; the error names the table key and the face.
    pub fn polyhedra(&self) -> Result<[ReachabilityPolyhedron; 2], (String, String)> {
        self.comfort
            .validate()
            .map_err(|e| ("reachability.comfort".to_string(), e.to_string()))?;
        let side = |key: &str, rows: &[[f64; 4]]| {
            if rows.len() < MIN_REACHABILITY_FACES {
                return Err((
                    format!("reachability.{key}"),
                    format!(
                        "has {} faces, a bounded polyhedron needs at least {MIN_REACHABILITY_FACES}",
                        rows.len()
                    ),
                ));
            }
            ReachabilityPolyhedron::from_rows(rows)
                .map_err(|e| (format!("reachability.{key}"), e.to_string()))
        };
        Ok([side("left", &self.left)?, side("right", &self.right)?])
    }
}

fn default_swing_height_m() -> f64 {
    0.05
}
fn default_sole_clearance_m() -> f64 {
    0.01
}

/// The `[timing]` table. Defaults are the HRP-2 values of jrl-walkgen (T = 0.1 s, N = 16,
/// 5 ms control, 0.7 s single and 0.1 s double support, 2 steps before stopping).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingFile {
    /// MPC sample period T, seconds.
    pub sample_period_s: f64,
    /// Number of samples N in the horizon (>= 2).
    pub horizon_samples: usize,
    /// Control / interpolation period, seconds; `sample_period_s` must be a multiple of it.
    pub control_period_s: f64,
    /// Single-support duration, seconds (a multiple of `sample_period_s`).
    pub single_support_s: f64,
    /// Double-support duration between steps, seconds (a multiple of `sample_period_s`).
    pub double_support_s: f64,
    /// Double support after a start command before the first lift-off, seconds (a multiple of
    /// `sample_period_s`).
    pub start_double_support_s: f64,
    /// Steps made after the command returns to zero (>= 1).
    pub steps_before_stop: u32,
    /// Swing time left below which the landing position is frozen, seconds (>= 0, shorter than
    /// single support).
    pub footstep_freeze_s: f64,
}

impl Default for TimingFile {
    fn default() -> Self {
        Self {
            sample_period_s: 0.1,
            horizon_samples: 16,
            control_period_s: 0.005,
            single_support_s: 0.7,
            double_support_s: 0.1,
            start_double_support_s: 0.8,
            steps_before_stop: 2,
            footstep_freeze_s: 0.1,
        }
    }
}

/// The `[step_polygon]` table: vertices of the kinematic polygon of the next foot relative to
/// a LEFT support foot, in the support-foot frame. The file may list the vertices in either
/// orientation; the loader makes them counter-clockwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepPolygonFile {
    /// Vertex x coordinates, metres.
    pub x_m: Vec<f64>,
    /// Vertex y coordinates, metres (same length as `x_m`).
    pub y_m: Vec<f64>,
}

/// The `[hip_yaw]` table: limits of the left hip yaw (the right leg mirrors them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HipYawFile {
    /// Lower position limit, radians.
    pub lower_rad: f64,
    /// Upper position limit, radians (> `lower_rad`).
    pub upper_rad: f64,
    /// Velocity limit, rad/s (> 0).
    pub velocity_rad_s: f64,
    /// Acceleration limit, rad/s² (> 0).
    pub acceleration_rad_s2: f64,
}

/// The `[constraints]` table.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintsFile {
    /// Maximum mean horizontal swing-foot speed, m/s; absent turns the constraint off.
    #[serde(default)]
    pub swing_speed_max_m_s: Option<f64>,
    /// Keep the terminal capture point inside the last support polygon.
    #[serde(default)]
    pub terminal_capture_point: bool,
    /// Keep the CoM inside the `[reachability]` polyhedra of the trailing foot at each
    /// lift-off and of the landing foot at each touchdown ((3.8)-(3.9)); needs the table.
    #[serde(default)]
    pub com_reachability: bool,
}

/// Which CoP model the LMPC uses (`[model] kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// The point mass of chapter 2 (2.39).
    #[default]
    PointMass,
    /// The three-point-mass model of Appendix C (3.28)-(3.44).
    ThreeMass,
}

/// The `[model]` table: the LMPC's CoP model and, for the three-mass model, its masses
/// ([`crate::three_mass::ThreeMass`]). Absent masses are derived from the URDF.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// The model.
    #[serde(default)]
    pub kind: ModelKind,
    /// Waist mass `m_w`, kg.
    #[serde(default)]
    pub waist_mass_kg: Option<f64>,
    /// Mass of each leg `m_l = m_r`, kg.
    #[serde(default)]
    pub leg_mass_kg: Option<f64>,
    /// Height of the leg masses above the soles, metres.
    #[serde(default)]
    pub leg_height_m: Option<f64>,
}

/// Why a height profile does not go with the CoP model `kind`: the three-mass CoP (3.44) has
/// a vertical motion per mass, which this profile does not give; only the point mass takes a
/// profile that is not flat.
pub fn check_vertical_model(
    profile: &VerticalProfile,
    com_height_m: f64,
    kind: ModelKind,
) -> Result<(), String> {
    if kind == ModelKind::ThreeMass && !profile.is_flat(com_height_m) {
        return Err(
            "a height profile that is not flat needs [model] kind = \"point-mass\" (the three-mass CoP (3.44) would need a vertical motion per mass)"
                .to_string(),
        );
    }
    Ok(())
}

/// Relative tolerance on `waist_mass_kg + 2 leg_mass_kg` against the URDF mass.
const MASS_SUM_TOLERANCE: f64 = 1e-4;

/// Reads, validates and resolves a robot TOML file and its URDF.
pub(super) fn load(path: &Path) -> Result<Robot, RobotError> {
    RobotFile::read(path)?.resolve()
}

impl RobotFile {
    /// Reads and parses (but does not validate) the TOML file at `path`.
    pub fn read(path: &Path) -> Result<RobotFile, RobotError> {
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        RobotFile::from_toml_str(&text, path)
    }

    /// Parses TOML text; `path` labels errors and anchors the relative URDF path.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<RobotFile, RobotError> {
        let mut file: RobotFile = toml::from_str(text).map_err(|e| RobotError::Toml {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        file.source = path.to_path_buf();
        Ok(file)
    }

    /// The file this was read from.
    pub fn source_path(&self) -> &Path {
        &self.source
    }

    /// The URDF path, resolved relative to the directory of the TOML file.
    pub fn urdf_path(&self) -> PathBuf {
        if self.urdf.is_absolute() {
            self.urdf.clone()
        } else {
            self.source
                .parent()
                .unwrap_or_else(|| Path::new(""))
                .join(&self.urdf)
        }
    }

    fn invalid(&self, key: &str, reason: impl Into<String>) -> RobotError {
        RobotError::invalid(&self.source, key, reason)
    }

    /// Checks every value that can be checked without the URDF; the error names the key.
    pub fn validate(&self) -> Result<(), RobotError> {
        if self.urdf.as_os_str().is_empty() {
            return Err(self.invalid("urdf", "must name a URDF file, got an empty path"));
        }
        for (key, link) in [
            ("left_sole_link", &self.left_sole_link),
            ("right_sole_link", &self.right_sole_link),
        ] {
            if link.is_empty() {
                return Err(self.invalid(key, "must name a URDF link, got an empty name"));
            }
        }
        if self.left_sole_link == self.right_sole_link {
            return Err(self.invalid(
                "right_sole_link",
                format!(
                    "must differ from left_sole_link, both are `{}`",
                    self.left_sole_link
                ),
            ));
        }
        self.positive("com_height_m", self.com_height_m)?;
        self.non_negative("cop_margin_m", self.cop_margin_m)?;
        self.positive("swing_height_m", self.swing_height_m)?;
        self.non_negative("sole_clearance_m", self.sole_clearance_m)?;
        let angles = [
            ("max_feet_angle_deg", self.max_feet_angle_deg),
            ("max_feet_opening_deg", self.max_feet_opening_deg),
        ];
        for (key, value) in angles {
            let Some(value) = value else { continue };
            self.positive(key, value)?;
            if value >= 180.0 {
                return Err(self.invalid(key, format!("must be smaller than 180, got {value}")));
            }
        }
        for (joint, value) in &self.half_sitting {
            if !value.is_finite() {
                return Err(self.invalid(
                    &format!("half_sitting.{joint}"),
                    format!("must be finite, got {value}"),
                ));
            }
        }
        self.validate_timing()?;
        self.step_polygon()?;
        self.validate_hip_yaw()?;
        self.validate_weights()?;
        if let Some(v) = self.constraints.swing_speed_max_m_s {
            self.positive("constraints.swing_speed_max_m_s", v)?;
        }
        for (key, value) in self.command_limits.keys() {
            self.positive(&format!("command_limits.{key}"), value)?;
        }
        self.validate_model()?;
        if let Some(table) = &self.reachability {
            table
                .polyhedra()
                .map_err(|(key, reason)| self.invalid(&key, reason))?;
        }
        self.validate_toes()?;
        self.vertical_profile().map(|_| ())
    }

    /// The `[toes]` keys, and what the toe rows need: the polyhedra they extend and the point
    /// mass (whose CoP is the one (3.12) takes).
    fn validate_toes(&self) -> Result<(), RobotError> {
        let Some(toes) = &self.toes else {
            return Ok(());
        };
        toes.validate()
            .map_err(|(key, reason)| self.invalid(&key, reason))?;
        if !self.constraints.com_reachability {
            return Err(self.invalid(
                "toes",
                "needs [constraints] com_reachability = true: the toe rows (3.13) extend the \
                 reachability polyhedra",
            ));
        }
        if self.model.kind != ModelKind::PointMass {
            return Err(self.invalid(
                "toes",
                "needs [model] kind = \"point-mass\": the toe angle (3.12) follows the point \
                 mass's CoP",
            ));
        }
        Ok(())
    }

    /// The `[toes]` resolved against the URDF `model` (`None` without the table): the toe
    /// joint the multi-body model finds below each ankle ([`crate::multibody::toe`]), the
    /// sole's front and the ankle's motion when the heel is lifted.
    fn resolve_toes(
        &self,
        model: &urdf_rs::Robot,
        sole: &SoleGeometry,
    ) -> Result<Option<Toes>, RobotError> {
        let Some(file) = &self.toes else {
            return Ok(None);
        };
        let urdf_path = self.urdf_path();
        let body = crate::multibody::MultiBody::from_robot(
            model,
            Some([&self.left_sole_link, &self.right_sole_link]),
            &urdf_path,
        )
        .map_err(|e| self.invalid("toes", e.to_string()))?;
        let leg = body.leg(super::Foot::Left).expect("built with legs");
        let Some(toe) = leg.toe else {
            return Err(self.invalid(
                "toes",
                format!(
                    "{} has no toe joint below the ankle of `{}`",
                    urdf_path.display(),
                    self.left_sole_link
                ),
            ));
        };
        if body
            .leg(super::Foot::Right)
            .is_some_and(|l| l.toe.is_none())
        {
            return Err(self.invalid(
                "toes",
                format!(
                    "{} has a toe joint in the left foot only",
                    urdf_path.display()
                ),
            ));
        }
        let name = &body.joint_names()[toe.q_index];
        if toe.position_rad(file.max_angle_rad) > toe.limits.upper_rad + 1e-9
            || toe.position_rad(file.max_angle_rad) < toe.limits.lower_rad - 1e-9
        {
            return Err(self.invalid(
                "toes.max_angle_rad",
                format!(
                    "{} is beyond the travel of the toe joint `{name}` ([{}, {}] rad)",
                    file.max_angle_rad, toe.limits.lower_rad, toe.limits.upper_rad
                ),
            ));
        }
        if self.half_sitting.get(name).is_some_and(|q| *q != 0.0) {
            return Err(self.invalid(
                &format!("half_sitting.{name}"),
                "the toe joint must be at 0 (the foot flat) in half-sitting",
            ));
        }
        let ankle_in_sole = leg.sole_in_ankle.inverse().translation.vector;
        let moved = toe.displacement_m(&ankle_in_sole, file.max_angle_rad);
        let joint_x_m = toe.in_sole.translation.x - ankle_in_sole.x;
        let front_m = sole.center_offset_m.x + 0.5 * sole.length_m;
        if front_m - self.cop_margin_m <= joint_x_m {
            return Err(self.invalid(
                "cop_margin_m",
                format!(
                    "leaves no CoP room on the toe: the sole's front at {front_m:.4} m minus the \
                     margin is not ahead of the toe joint at {joint_x_m:.4} m"
                ),
            ));
        }
        let max_rate_rad_s = toe.limits.velocity_rad_s;
        Toes::resolve(file, joint_x_m, front_m, [moved.x, moved.z], max_rate_rad_s)
            .map(Some)
            .map_err(|reason| self.invalid("toes", reason))
    }

    /// The polyhedra `[constraints] com_reachability` asks for (`None` when it is off).
    fn com_reachability(&self) -> Result<Option<[ReachabilityPolyhedron; 2]>, RobotError> {
        if !self.constraints.com_reachability {
            return Ok(None);
        }
        let Some(table) = &self.reachability else {
            return Err(self.invalid(
                "constraints.com_reachability",
                "needs the [reachability] table: generate it with `walkgen robot polyhedra --write`",
            ));
        };
        table
            .polyhedra()
            .map(Some)
            .map_err(|(key, reason)| self.invalid(&key, reason))
    }

    /// The `[vertical]` profile, resolved against `com_height_m` and the timing, and checked
    /// against the `[model]` kind.
    pub fn vertical_profile(&self) -> Result<VerticalProfile, RobotError> {
        self.vertical_profile_with(&VerticalFile::default(), self.model.kind)
            .map_err(|e| self.invalid(&e.key, e.reason))
    }

    /// [`Self::vertical_profile`] with the keys of `over` (a scenario's `[vertical]`)
    /// replacing the file's, for the CoP model `kind`.
    pub fn vertical_profile_with(
        &self,
        over: &VerticalFile,
        kind: ModelKind,
    ) -> Result<VerticalProfile, ProfileError> {
        let t = &self.timing;
        let ticks_of = |d: f64| (d / t.control_period_s).round() as u64;
        let ticks = SupportTicks {
            single_support: ticks_of(t.single_support_s),
            double_support: ticks_of(t.double_support_s),
            start_double_support: ticks_of(t.start_double_support_s),
        };
        let profile = self.vertical.overridden_by(over).resolve(
            self.com_height_m,
            &ticks,
            t.control_period_s,
        )?;
        check_vertical_model(&profile, self.com_height_m, kind)
            .map_err(|reason| ProfileError::new("", reason))?;
        Ok(profile)
    }

    /// The `[model]` values that can be checked without the URDF.
    fn validate_model(&self) -> Result<(), RobotError> {
        let m = &self.model;
        if let Some(w) = m.waist_mass_kg {
            self.positive("model.waist_mass_kg", w)?;
        }
        if let Some(l) = m.leg_mass_kg {
            self.non_negative("model.leg_mass_kg", l)?;
        }
        if let Some(h) = m.leg_height_m {
            self.non_negative("model.leg_height_m", h)?;
            if h >= self.com_height_m {
                return Err(self.invalid(
                    "model.leg_height_m",
                    format!(
                        "must be below com_height_m ({} m), got {h}",
                        self.com_height_m
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The CoP model of the `[model]` table, with the masses and the leg height the file
    /// leaves out derived from the URDF (`default` = the URDF's effective leg mass and its
    /// height, [`crate::three_mass`]) and the masses checked against the URDF `mass_kg`.
    fn cop_model(&self, mass_kg: f64, default: (f64, f64)) -> Result<CopModel, RobotError> {
        let m = &self.model;
        let (waist, leg) = match (m.waist_mass_kg, m.leg_mass_kg) {
            (Some(w), Some(l)) => {
                let sum = w + 2.0 * l;
                if (sum - mass_kg).abs() > MASS_SUM_TOLERANCE * mass_kg {
                    return Err(self.invalid(
                        "model.waist_mass_kg",
                        format!(
                            "waist_mass_kg + 2 leg_mass_kg must equal the URDF mass ({mass_kg:.4} kg), got {w} + 2 x {l} = {sum:.4} kg"
                        ),
                    ));
                }
                (w, l)
            }
            (Some(w), None) => {
                if w > mass_kg {
                    return Err(self.invalid(
                        "model.waist_mass_kg",
                        format!("must not exceed the URDF mass ({mass_kg:.4} kg), got {w}"),
                    ));
                }
                (w, 0.5 * (mass_kg - w))
            }
            (None, l) => {
                let l = l.unwrap_or(default.0);
                let w = mass_kg - 2.0 * l;
                if w <= 0.0 {
                    return Err(self.invalid(
                        "model.leg_mass_kg",
                        format!(
                            "two legs must weigh less than the URDF mass ({mass_kg:.4} kg), got 2 x {l}"
                        ),
                    ));
                }
                (w, l)
            }
        };
        let leg_height_m = m.leg_height_m.unwrap_or(default.1);
        Ok(match m.kind {
            ModelKind::PointMass => CopModel::PointMass,
            ModelKind::ThreeMass => CopModel::ThreeMass(ThreeMass {
                waist_mass_kg: waist,
                leg_mass_kg: leg,
                leg_height_m,
            }),
        })
    }

    fn positive(&self, key: &str, value: f64) -> Result<(), RobotError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(key, format!("must be positive and finite, got {value}")))
        }
    }

    fn non_negative(&self, key: &str, value: f64) -> Result<(), RobotError> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(self.invalid(key, format!("must be non-negative and finite, got {value}")))
        }
    }

    fn validate_timing(&self) -> Result<(), RobotError> {
        let t = &self.timing;
        self.positive("timing.sample_period_s", t.sample_period_s)?;
        self.positive("timing.control_period_s", t.control_period_s)?;
        if integer_multiple(t.sample_period_s, t.control_period_s).is_none() {
            return Err(self.invalid(
                "timing.sample_period_s",
                format!(
                    "must be a positive integer multiple of timing.control_period_s ({} s), got {}",
                    t.control_period_s, t.sample_period_s
                ),
            ));
        }
        for (key, value) in [
            ("timing.single_support_s", t.single_support_s),
            ("timing.double_support_s", t.double_support_s),
            ("timing.start_double_support_s", t.start_double_support_s),
        ] {
            self.positive(key, value)?;
            if integer_multiple(value, t.sample_period_s).is_none() {
                return Err(self.invalid(
                    key,
                    format!(
                        "must be a positive integer multiple of timing.sample_period_s ({} s), got {value}",
                        t.sample_period_s
                    ),
                ));
            }
        }
        if t.horizon_samples < 2 {
            return Err(self.invalid(
                "timing.horizon_samples",
                format!("must be at least 2, got {}", t.horizon_samples),
            ));
        }
        if t.steps_before_stop == 0 {
            return Err(self.invalid("timing.steps_before_stop", "must be at least 1, got 0"));
        }
        self.non_negative("timing.footstep_freeze_s", t.footstep_freeze_s)?;
        if t.footstep_freeze_s >= t.single_support_s {
            return Err(self.invalid(
                "timing.footstep_freeze_s",
                format!(
                    "must be shorter than timing.single_support_s ({} s), got {}",
                    t.single_support_s, t.footstep_freeze_s
                ),
            ));
        }
        Ok(())
    }

    fn validate_hip_yaw(&self) -> Result<(), RobotError> {
        let h = &self.hip_yaw;
        for (key, value) in [
            ("hip_yaw.lower_rad", h.lower_rad),
            ("hip_yaw.upper_rad", h.upper_rad),
        ] {
            if !value.is_finite() {
                return Err(self.invalid(key, format!("must be finite, got {value}")));
            }
        }
        if h.lower_rad >= h.upper_rad {
            return Err(self.invalid(
                "hip_yaw.lower_rad",
                format!(
                    "must be smaller than hip_yaw.upper_rad ({}), got {}",
                    h.upper_rad, h.lower_rad
                ),
            ));
        }
        self.positive("hip_yaw.velocity_rad_s", h.velocity_rad_s)?;
        self.positive("hip_yaw.acceleration_rad_s2", h.acceleration_rad_s2)?;
        Ok(())
    }

    fn validate_weights(&self) -> Result<(), RobotError> {
        let w = &self.weights;
        for (key, value) in [
            ("weights.velocity", w.velocity),
            ("weights.cop_centering", w.cop_centering),
            ("weights.mean_velocity", w.mean_velocity),
            ("weights.standing_cop_centering", w.standing_cop_centering),
        ] {
            self.non_negative(key, value)?;
        }
        // The jerk term is what makes the QP Hessian positive definite in the CoM jerks.
        self.positive("weights.jerk", w.jerk)
    }

    /// The step polygon for a left support, counter-clockwise whatever the file order.
    fn step_polygon(&self) -> Result<ConvexPolygon, RobotError> {
        let p = &self.step_polygon;
        if p.x_m.len() != p.y_m.len() {
            return Err(self.invalid(
                "step_polygon.y_m",
                format!(
                    "must have as many values as step_polygon.x_m ({}), got {}",
                    p.x_m.len(),
                    p.y_m.len()
                ),
            ));
        }
        if p.x_m.len() < 3 {
            return Err(self.invalid(
                "step_polygon.x_m",
                format!("needs at least 3 vertices, got {}", p.x_m.len()),
            ));
        }
        for (key, values) in [("step_polygon.x_m", &p.x_m), ("step_polygon.y_m", &p.y_m)] {
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(self.invalid(key, format!("must be finite, got {v}")));
            }
        }
        let mut vertices: Vec<Vec2> = p
            .x_m
            .iter()
            .zip(&p.y_m)
            .map(|(x, y)| Vec2::new(*x, *y))
            .collect();
        if let Some(poly) = ConvexPolygon::from_ccw(vertices.clone()) {
            return Ok(poly);
        }
        vertices.reverse();
        ConvexPolygon::from_ccw(vertices).ok_or_else(|| {
            self.invalid(
                "step_polygon",
                "the vertices (x_m, y_m) do not form a strictly convex polygon in either \
                 orientation (repeated, collinear or crossing vertices)",
            )
        })
    }

    /// Validates the file, reads the URDF, evaluates it in half-sitting and builds the
    /// [`Robot`].
    pub fn resolve(&self) -> Result<Robot, RobotError> {
        self.validate()?;
        let urdf_path = self.urdf_path();
        let model = urdf::read(&urdf_path, Some(&self.source))?;

        for joint in self.half_sitting.keys() {
            let movable = model
                .joints
                .iter()
                .any(|j| &j.name == joint && urdf::is_movable(&j.joint_type));
            if !movable {
                let names: Vec<&str> = model
                    .joints
                    .iter()
                    .filter(|j| urdf::is_movable(&j.joint_type))
                    .map(|j| j.name.as_str())
                    .collect();
                return Err(self.invalid(
                    &format!("half_sitting.{joint}"),
                    format!(
                        "no revolute, continuous or prismatic joint `{joint}` in {}; movable joints: {}",
                        urdf_path.display(),
                        names.join(", ")
                    ),
                ));
            }
        }
        let summary = UrdfSummary::from_robot(&model, &self.half_sitting, &urdf_path).map_err(
            |e| match e {
                RobotError::Urdf { path, message, .. } => RobotError::Urdf {
                    path,
                    referenced_by: Some(self.source.clone()),
                    message,
                },
                other => other,
            },
        )?;

        let left = self.foot("left_sole_link", &self.left_sole_link, &model, &summary)?;
        let right = self.foot("right_sole_link", &self.right_sole_link, &model, &summary)?;
        self.check_mirrored(&left, &right)?;
        let (feet_distance_m, com_m) = self.stance(&left, &right, &summary)?;

        let sole = SoleGeometry {
            length_m: left.length_m,
            width_m: left.width_m,
            center_offset_m: left.center_offset_m,
            ankle_height_m: left.ankle_height_m,
        };

        let urdf_height = com_m[2];
        if urdf_height <= 0.0 {
            return Err(self.invalid(
                "half_sitting",
                format!(
                    "the URDF CoM in half-sitting is not above the soles (z = {urdf_height:.4} m)"
                ),
            ));
        }
        if (self.com_height_m - urdf_height).abs() > COM_HEIGHT_TOLERANCE * urdf_height {
            return Err(self.invalid(
                "com_height_m",
                format!(
                    "must be within 10 % of the URDF half-sitting CoM height ({urdf_height:.4} m), got {}",
                    self.com_height_m
                ),
            ));
        }
        if self.cop_margin_m >= 0.5 * sole.width_m {
            return Err(self.invalid(
                "cop_margin_m",
                format!(
                    "must be smaller than half the sole width ({} m), got {}",
                    fmt_m(0.5 * sole.width_m),
                    self.cop_margin_m
                ),
            ));
        }
        if self.cop_margin_m >= 0.5 * sole.length_m {
            return Err(self.invalid(
                "cop_margin_m",
                format!(
                    "must be smaller than half the sole length ({} m), got {}",
                    fmt_m(0.5 * sole.length_m),
                    self.cop_margin_m
                ),
            ));
        }

        let step_polygon_left_support = self.step_polygon()?;
        let feet_angle = self.feet_angle(&sole, &step_polygon_left_support)?;
        let legs = [&self.left_sole_link, &self.right_sole_link]
            .map(|sole_link| effective_leg_mass(&model, &summary, sole_link));
        let default_leg = (0.5 * (legs[0].0 + legs[1].0), 0.5 * (legs[0].1 + legs[1].1));
        let cop_model = self.cop_model(summary.mass_kg, default_leg)?;
        let vertical = self.vertical_profile()?;
        let t = &self.timing;
        let h = &self.hip_yaw;
        Ok(Robot {
            name: if model.name.is_empty() {
                urdf_path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            } else {
                model.name.clone()
            },
            mass_kg: summary.mass_kg,
            com_height_m: self.com_height_m,
            half_sitting_com_m: com_m,
            sole,
            feet_distance_m,
            cop_margin_m: self.cop_margin_m,
            timing: GaitTiming {
                sample_period_s: t.sample_period_s,
                horizon_samples: t.horizon_samples,
                control_period_s: t.control_period_s,
                single_support_s: t.single_support_s,
                double_support_s: t.double_support_s,
                start_double_support_s: t.start_double_support_s,
                steps_before_stop: t.steps_before_stop,
                footstep_freeze_s: t.footstep_freeze_s,
            },
            step_polygon_left_support,
            hip_yaw: HipYawLimits {
                lower_rad: h.lower_rad,
                upper_rad: h.upper_rad,
                velocity_rad_s: h.velocity_rad_s,
                acceleration_rad_s2: h.acceleration_rad_s2,
            },
            max_feet_angle_rad: feet_angle.together_rad,
            max_feet_opening_rad: feet_angle.apart_rad,
            swing_height_m: self.swing_height_m,
            weights: self.weights,
            constraints: OptionalConstraints {
                swing_speed_max_m_s: self.constraints.swing_speed_max_m_s,
                terminal_capture_point: self.constraints.terminal_capture_point,
            },
            command_limits: self.command_limits,
            model: cop_model,
            com_reachability: self.com_reachability()?,
            toes: self.resolve_toes(&model, &sole)?,
            vertical,
        })
    }

    /// The yaw limits between the feet: the given ones, else the collision-free angles at the
    /// inner edge of the step polygon (the smallest distance across the support foot it lets
    /// the other ankle come to).
    fn feet_angle(
        &self,
        sole: &SoleGeometry,
        step_polygon_left_support: &ConvexPolygon,
    ) -> Result<super::FeetAngleLimits, RobotError> {
        let lateral_m = -step_polygon_left_support
            .vertices()
            .iter()
            .map(|v| v.y)
            .fold(f64::NEG_INFINITY, f64::max);
        let free = sole
            .collision_free_angles(lateral_m, self.sole_clearance_m)
            .ok_or_else(|| {
                self.invalid(
                    "step_polygon.y_m",
                    format!(
                        "lets the ankles come {} m apart across the support foot, where soles {} m wide are less than sole_clearance_m = {} m apart",
                        fmt_m(lateral_m),
                        fmt_m(sole.width_m),
                        self.sole_clearance_m
                    ),
                )
            })?;
        let given = |deg: Option<f64>, free_rad: f64| deg.map_or(free_rad, f64::to_radians);
        Ok(super::FeetAngleLimits {
            together_rad: given(self.max_feet_angle_deg, free.together_rad),
            apart_rad: given(self.max_feet_opening_deg, free.apart_rad),
        })
    }

    /// Sole rectangle, ankle and foot frame of one sole link.
    fn foot(
        &self,
        key: &str,
        link_name: &str,
        model: &urdf_rs::Robot,
        summary: &UrdfSummary,
    ) -> Result<ResolvedFoot, RobotError> {
        let urdf_path = self.urdf_path();
        let sole_error = |reason: String| RobotError::SoleGeometry {
            path: self.source.clone(),
            key: key.to_string(),
            urdf: urdf_path.clone(),
            link: link_name.to_string(),
            reason,
        };
        let Some(link) = model.links.iter().find(|l| l.name == link_name) else {
            return Err(RobotError::MissingLink {
                path: self.source.clone(),
                key: key.to_string(),
                urdf: urdf_path.clone(),
                link: link_name.to_string(),
                available: model.links.iter().map(|l| l.name.clone()).collect(),
            });
        };
        let x_sole = *summary
            .frame(link_name)
            .ok_or_else(|| sole_error("the link has no frame".to_string()))?;

        // The ankle: the child frame of the nearest movable joint above the sole.
        let mut current = link_name;
        let ankle_link = loop {
            match urdf::parent_joint(model, current) {
                Some(j) if urdf::is_movable(&j.joint_type) => break j.child.link.as_str(),
                Some(j) => current = j.parent.link.as_str(),
                None => {
                    return Err(sole_error(
                        "no revolute, continuous or prismatic joint between the root and the \
                         sole, so there is no ankle"
                            .to_string(),
                    ));
                }
            }
        };
        let x_ankle = summary
            .frame(ankle_link)
            .ok_or_else(|| sole_error(format!("ankle link `{ankle_link}` has no frame")))?;
        let ankle_in_sole = x_sole.inverse() * Point3::from(x_ankle.translation.vector);
        if ankle_in_sole.z <= 0.0 {
            return Err(sole_error(format!(
                "the ankle (frame of `{ankle_link}`) must be above the sole frame, got z = {:.4} m",
                ankle_in_sole.z
            )));
        }

        // The sole rectangle: the first <box> of the collisions, else of the visuals.
        let boxed = link
            .collision
            .iter()
            .map(|c| (&c.origin, &c.geometry))
            .chain(link.visual.iter().map(|v| (&v.origin, &v.geometry)))
            .find_map(|(origin, geometry)| match geometry {
                urdf_rs::Geometry::Box { size } => Some((origin, size.0)),
                _ => None,
            });
        let Some((origin, size)) = boxed else {
            return Err(sole_error(
                "no <box> in its <collision> or <visual> geometry".to_string(),
            ));
        };
        if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(sole_error(format!(
                "the box size must be positive, got {} {} {}",
                size[0], size[1], size[2]
            )));
        }
        let x_box = urdf::pose_to_isometry(origin);
        let r = x_box.rotation.to_rotation_matrix();
        let r = r.matrix();
        let aligned = (0..3).all(|i| {
            let max = (0..3).map(|j| r[(i, j)].abs()).fold(0.0, f64::max);
            (max - 1.0).abs() < 1e-9
        });
        if !aligned {
            return Err(sole_error(
                "the box is rotated in the sole frame by something other than quarter turns"
                    .to_string(),
            ));
        }
        let extent = |i: usize| (0..3).map(|j| r[(i, j)].abs() * size[j]).sum::<f64>();
        let centre = x_box.translation.vector;

        // Foot frame: the sole frame moved to the ground projection of the ankle.
        let foot_origin = Vector3::new(ankle_in_sole.x, ankle_in_sole.y, 0.0);
        Ok(ResolvedFoot {
            length_m: extent(0),
            width_m: extent(1),
            center_offset_m: Vec2::new(centre.x - foot_origin.x, centre.y - foot_origin.y),
            ankle_height_m: ankle_in_sole.z,
            frame: x_sole * nalgebra::Translation3::from(foot_origin),
        })
    }

    /// The right sole must be the mirror image of the left one.
    fn check_mirrored(&self, left: &ResolvedFoot, right: &ResolvedFoot) -> Result<(), RobotError> {
        let checks = [
            ("length", left.length_m, right.length_m),
            ("width", left.width_m, right.width_m),
            ("ankle height", left.ankle_height_m, right.ankle_height_m),
            (
                "centre offset x",
                left.center_offset_m.x,
                right.center_offset_m.x,
            ),
            (
                "centre offset y (mirrored)",
                left.center_offset_m.y,
                -right.center_offset_m.y,
            ),
        ];
        for (what, l, r) in checks {
            if (l - r).abs() > FOOT_TOLERANCE_M {
                return Err(self.invalid(
                    "right_sole_link",
                    format!(
                        "the right sole must mirror the left one: {what} is {} m on the left \
                         and {} m on the right",
                        fmt_m(l),
                        fmt_m(r)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Feet distance and CoM relative to the feet midpoint, in half-sitting. The feet must be
    /// flat, at the same height, parallel and side by side.
    fn stance(
        &self,
        left: &ResolvedFoot,
        right: &ResolvedFoot,
        summary: &UrdfSummary,
    ) -> Result<(f64, [f64; 3]), RobotError> {
        let up = Vector3::z();
        for (side, foot) in [("left", left), ("right", right)] {
            let normal = foot.frame.rotation * up;
            let tilt = normal.dot(&up).clamp(-1.0, 1.0).acos();
            if tilt > FOOT_TOLERANCE_RAD {
                return Err(self.invalid(
                    "half_sitting",
                    format!(
                        "the {side} sole is tilted by {:.3} rad in half-sitting; the soles must be flat",
                        tilt
                    ),
                ));
            }
        }
        let l_inv = left.frame.inverse();
        let rel = l_inv * right.frame;
        let d = rel.translation.vector;
        let yaw = {
            let x = rel.rotation * Vector3::x();
            x.y.atan2(x.x)
        };
        if d.z.abs() > FOOT_TOLERANCE_M {
            return Err(self.invalid(
                "half_sitting",
                format!(
                    "the soles must be at the same height in half-sitting, the right one is {} m \
                     above the left one",
                    fmt_m(d.z)
                ),
            ));
        }
        if yaw.abs() > FOOT_TOLERANCE_RAD {
            return Err(self.invalid(
                "half_sitting",
                format!("the feet must be parallel in half-sitting, they are {yaw:.4} rad apart"),
            ));
        }
        if d.x.abs() > FOOT_TOLERANCE_M {
            return Err(self.invalid(
                "half_sitting",
                format!(
                    "the feet must be side by side in half-sitting, the right one is {} m ahead",
                    fmt_m(d.x)
                ),
            ));
        }
        if d.y >= 0.0 {
            return Err(self.invalid(
                "right_sole_link",
                format!(
                    "the right sole must be to the right of the left sole, it is {} m to its left",
                    fmt_m(d.y)
                ),
            ));
        }
        let mid = Point3::from(0.5 * d);
        let com = l_inv * Point3::from(Vector3::from(summary.com_m));
        let rel_com = com - mid;
        Ok((-d.y, [rel_com.x, rel_com.y, rel_com.z]))
    }
}

/// A sole resolved from the URDF, in half-sitting.
struct ResolvedFoot {
    length_m: f64,
    width_m: f64,
    /// Sole centre in this foot's frame.
    center_offset_m: Vec2,
    ankle_height_m: f64,
    /// World frame at the ground projection of the ankle, axes of the sole frame.
    frame: Isometry3<f64>,
}

/// `Some(k)` when `value = k · period` for an integer k >= 1 (within a relative tolerance).
fn integer_multiple(value: f64, period: f64) -> Option<u64> {
    if !(value.is_finite() && period.is_finite() && value > 0.0 && period > 0.0) {
        return None;
    }
    let k = value / period;
    let r = k.round();
    if r >= 1.0 && (k - r).abs() <= MULTIPLE_TOLERANCE * r {
        // r is a positive finite integer-valued float here.
        Some(r as u64)
    } else {
        None
    }
}

/// Formats a length without float noise (`0.069`, not `0.06900000000000001`).
fn fmt_m(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" || s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn polygon_file(x: &[f64], y: &[f64]) -> RobotFile {
        let text = format!(
            "urdf = \"a.urdf\"\nleft_sole_link = \"l\"\nright_sole_link = \"r\"\n\
             com_height_m = 0.8\ncop_margin_m = 0.02\n\
             [step_polygon]\nx_m = {x:?}\ny_m = {y:?}\n\
             [hip_yaw]\nlower_rad = -0.5\nupper_rad = 0.7\nvelocity_rad_s = 3.0\n\
             acceleration_rad_s2 = 1.0\n"
        );
        RobotFile::from_toml_str(&text, Path::new("test.toml")).expect("test file parses")
    }

    const X: [f64; 5] = [-0.28, -0.20, 0.00, 0.20, 0.28];
    const Y: [f64; 5] = [-0.20, -0.30, -0.40, -0.30, -0.20];

    #[test]
    fn herdt_polygon_is_ccw_and_contains_the_nominal_step() {
        let file = polygon_file(&X, &Y);
        file.validate().expect("valid");
        let p = file.step_polygon().expect("convex");
        // The file order is already counter-clockwise: kept as is.
        assert_eq!(p.vertices()[0], Vec2::new(-0.28, -0.20));
        assert_eq!(p.vertices()[4], Vec2::new(0.28, -0.20));
        assert!(p.contains(Vec2::new(0.0, -0.30), 0.0));
        assert!(p.signed_distance(Vec2::new(0.0, -0.30)) > 0.05);
        assert!(!p.contains(Vec2::new(0.0, 0.0), 0.0));
        assert!(!p.contains(Vec2::new(0.0, -0.45), 0.0));
        // Right support: mirrored.
        let m = p.mirrored_y();
        assert!(m.contains(Vec2::new(0.0, 0.30), 0.0));
    }

    #[test]
    fn clockwise_polygon_is_reversed() {
        let mut x = X.to_vec();
        let mut y = Y.to_vec();
        x.reverse();
        y.reverse();
        let p = polygon_file(&x, &y).step_polygon().expect("accepted");
        assert!(p.contains(Vec2::new(0.0, -0.30), 0.0));
    }

    #[test]
    fn non_convex_polygon_is_rejected() {
        let y = [-0.20, -0.30, -0.25, -0.30, -0.20];
        let e = polygon_file(&X, &y).validate().unwrap_err().to_string();
        assert!(
            e.contains("test.toml") && e.contains("`step_polygon`"),
            "{e}"
        );
    }

    #[test]
    fn multiples() {
        assert_eq!(integer_multiple(0.7, 0.1), Some(7));
        assert_eq!(integer_multiple(0.1, 0.005), Some(20));
        assert_eq!(integer_multiple(0.75, 0.1), None);
        assert_eq!(integer_multiple(0.04, 0.1), None);
        assert_eq!(integer_multiple(0.0, 0.1), None);
    }

    #[test]
    fn lengths_print_without_noise() {
        assert_eq!(fmt_m(0.138 / 2.0), "0.069");
        assert_eq!(fmt_m(0.1086), "0.1086");
        assert_eq!(fmt_m(0.0), "0");
    }
}
