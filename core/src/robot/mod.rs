//! The robot description the LMPC consumes: sole geometry, CoM height, gait timing, the
//! kinematic step polygon, hip-yaw limits and cost weights. [`Robot::load`] reads a robot TOML
//! file (`robots/hrp2.toml`) and the URDF it names, validates both and resolves them into a
//! [`Robot`]. The loaders live in `config.rs` (TOML) and `urdf.rs` (URDF, FK, CoM).

mod config;
mod error;
pub mod toes;
pub(crate) mod urdf;

pub use config::{ModelFile, ModelKind, ReachabilityFile, RobotFile};
pub use error::RobotError;
pub use toes::{Toes, ToesFile};
pub use urdf::UrdfSummary;

use crate::geometry::{ConvexPolygon, Vec2};
use crate::three_mass::CopModel;

/// Which foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Foot {
    /// The left foot.
    Left,
    /// The right foot.
    Right,
}

impl Foot {
    /// The other foot.
    pub fn other(self) -> Foot {
        match self {
            Foot::Left => Foot::Right,
            Foot::Right => Foot::Left,
        }
    }

    /// 0 for the left foot, 1 for the right foot: the index of per-foot arrays.
    pub fn index(self) -> usize {
        match self {
            Foot::Left => 0,
            Foot::Right => 1,
        }
    }

    /// +1 for the left foot, -1 for the right foot (the sign of its lateral offset).
    pub fn side_sign(self) -> f64 {
        match self {
            Foot::Left => 1.0,
            Foot::Right => -1.0,
        }
    }
}

/// The sole rectangle of a foot, in the foot frame (origin at the ground projection of the
/// ankle, x forward, y left), given for the left foot and mirrored for the right one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoleGeometry {
    /// Length along x, metres.
    pub length_m: f64,
    /// Width along y, metres.
    pub width_m: f64,
    /// Centre of the sole rectangle in the left foot frame, metres.
    pub center_offset_m: Vec2,
    /// Height of the ankle axis above the sole, metres.
    pub ankle_height_m: f64,
}

impl SoleGeometry {
    /// The sole polygon of `foot` in its own foot frame, shrunk by `margin_m` on every side.
    pub fn polygon(&self, foot: Foot, margin_m: f64) -> ConvexPolygon {
        let c = Vec2::new(
            self.center_offset_m.x,
            foot.side_sign() * self.center_offset_m.y,
        );
        ConvexPolygon::rectangle(
            c,
            0.5 * self.length_m - margin_m,
            0.5 * self.width_m - margin_m,
        )
    }

    /// The yaws of a sole landing beside the stance sole, relative to it, up to which the two
    /// rectangles stay at least `clearance_m` apart whatever the landing position, when the
    /// landing ankle is at least `lateral_m` from the stance ankle across the stance foot (the
    /// inner edge of the step polygon (2.62), which the QP enforces in the stance frame): a
    /// line along the stance foot separates them. Landing on the right of a left stance foot
    /// at `(0, -lateral_m)`, each landing corner `c` is at `y = -lateral_m + sin(t) c_x +
    /// cos(t) c_y` for a relative yaw `t` (positive: toes together); the angle grows by 0.01
    /// degree while the highest corner stays `clearance_m` below the stance sole's lowest
    /// edge (the other side mirrors it). `None` when even parallel soles are closer.
    pub fn collision_free_angles(
        &self,
        lateral_m: f64,
        clearance_m: f64,
    ) -> Option<FeetAngleLimits> {
        let stance_low_m = self
            .polygon(Foot::Left, 0.0)
            .vertices()
            .iter()
            .map(|v| v.y)
            .fold(f64::INFINITY, f64::min);
        let landing = self.polygon(Foot::Right, 0.0);
        let clear = |t: f64| {
            let high_m = landing
                .vertices()
                .iter()
                .map(|c| -lateral_m + t.sin() * c.x + t.cos() * c.y)
                .fold(f64::NEG_INFINITY, f64::max);
            stance_low_m - high_m >= clearance_m
        };
        if !clear(0.0) {
            return None;
        }
        const STEP_RAD: f64 = 0.01 * std::f64::consts::PI / 180.0;
        let largest = |sign: f64| {
            let mut t = 0.0;
            while t < std::f64::consts::FRAC_PI_2 && clear(sign * (t + STEP_RAD)) {
                t += STEP_RAD;
            }
            t
        };
        Some(FeetAngleLimits {
            together_rad: largest(1.0),
            apart_rad: largest(-1.0),
        })
    }

    /// Centre of the sole of `foot` in its own foot frame.
    pub fn center(&self, foot: Foot) -> Vec2 {
        Vec2::new(
            self.center_offset_m.x,
            foot.side_sign() * self.center_offset_m.y,
        )
    }
}

/// Timing of the gait and of the MPC (all durations must be multiples of the sample period).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitTiming {
    /// MPC sample period T, seconds (0.1).
    pub sample_period_s: f64,
    /// Number of MPC samples N in the horizon (16).
    pub horizon_samples: usize,
    /// Control / interpolation period, seconds (0.005).
    pub control_period_s: f64,
    /// Single-support duration, seconds (0.7).
    pub single_support_s: f64,
    /// Double-support duration between steps, seconds (0.1).
    pub double_support_s: f64,
    /// Double support kept after a start command before the first foot lifts, seconds.
    pub start_double_support_s: f64,
    /// Footsteps made after the command returns to zero, the last one aligning the feet.
    pub steps_before_stop: u32,
    /// Swing time left below which a landing position is frozen (no longer re-optimized), s.
    pub footstep_freeze_s: f64,
}

/// Hip-yaw joint limits of the left leg (the right leg mirrors the position limits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HipYawLimits {
    /// Lower position limit of the left hip yaw (trunk yaw minus foot yaw), radians.
    pub lower_rad: f64,
    /// Upper position limit of the left hip yaw, radians.
    pub upper_rad: f64,
    /// Velocity limit, rad/s.
    pub velocity_rad_s: f64,
    /// Acceleration limit, rad/s^2.
    pub acceleration_rad_s2: f64,
}

/// Limits on the yaw between the feet (self-collision, step 8 of 2.9.5): the left yaw minus the
/// right yaw stays in `[-together_rad, apart_rad]`. Toes pointing together risk a collision;
/// pointing apart, only the hips limit them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeetAngleLimits {
    /// Largest angle with the toes pointing together (right yaw above left yaw), radians.
    pub together_rad: f64,
    /// Largest angle with the toes pointing apart (left yaw above right yaw), radians.
    pub apart_rad: f64,
}

impl FeetAngleLimits {
    /// The range of `landing`'s yaw minus the yaw of the foot it lands beside.
    pub fn range(&self, landing: Foot) -> (f64, f64) {
        match landing {
            Foot::Left => (-self.together_rad, self.apart_rad),
            Foot::Right => (-self.apart_rad, self.together_rad),
        }
    }

    /// How far `landing`'s yaw relative to the other foot (`relative_yaw_rad`) is inside the
    /// limits, radians (negative outside).
    pub fn margin_rad(&self, landing: Foot, relative_yaw_rad: f64) -> f64 {
        let (lo, hi) = self.range(landing);
        (hi - relative_yaw_rad).min(relative_yaw_rad - lo)
    }
}

impl HipYawLimits {
    /// Position limits `(lower, upper)` of the hip yaw of `foot`'s leg.
    pub fn range(&self, foot: Foot) -> (f64, f64) {
        match foot {
            Foot::Left => (self.lower_rad, self.upper_rad),
            Foot::Right => (-self.upper_rad, -self.lower_rad),
        }
    }
}

/// Weights of the LMPC cost (2.47): instantaneous velocity (2.26), jerk (2.27, alpha),
/// CoP centring (2.28, beta) and mean velocity over two steps (2.29, gamma).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostWeights {
    /// Weight of the instantaneous velocity error (2.26).
    #[serde(default = "CostWeights::default_velocity")]
    pub velocity: f64,
    /// Weight alpha of the jerk (2.27).
    #[serde(default = "CostWeights::default_jerk")]
    pub jerk: f64,
    /// Weight beta of the CoP centring (2.28).
    #[serde(default = "CostWeights::default_cop_centering")]
    pub cop_centering: f64,
    /// Weight gamma of the mean velocity over two steps (2.29).
    #[serde(default)]
    pub mean_velocity: f64,
    /// CoP centring weight on the samples where the robot stands in double support (the end
    /// of a stop), so that it comes to rest with the CoM above the middle of the feet rather
    /// than on the border of the safety margin; `max(cop_centering, this)` is used there.
    #[serde(default = "CostWeights::default_standing_cop_centering")]
    pub standing_cop_centering: f64,
}

impl CostWeights {
    fn default_velocity() -> f64 {
        1.0
    }
    fn default_jerk() -> f64 {
        1e-6
    }
    fn default_cop_centering() -> f64 {
        1e-6
    }
    fn default_standing_cop_centering() -> f64 {
        1.0
    }
}

impl Default for CostWeights {
    fn default() -> Self {
        Self {
            velocity: Self::default_velocity(),
            jerk: Self::default_jerk(),
            cop_centering: Self::default_cop_centering(),
            mean_velocity: 0.0,
            standing_cop_centering: Self::default_standing_cop_centering(),
        }
    }
}

/// The range of velocity commands the daemon passes to the LMPC (`[command_limits]`): a
/// command beyond a speed is clamped to it, and a change faster than an acceleration is
/// ramped, as the start-up limit of (2.66) which reaches the robot's top speed over two step
/// periods.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandLimits {
    /// Largest forward speed, m/s.
    pub max_forward_m_s: f64,
    /// Largest backward speed (a positive number), m/s.
    pub max_backward_m_s: f64,
    /// Largest lateral speed either side, m/s.
    pub max_lateral_m_s: f64,
    /// Largest yaw rate either way, rad/s.
    pub max_yaw_rate_rad_s: f64,
    /// Largest change of the forward and lateral speed, m/s^2.
    pub linear_acceleration_m_s2: f64,
    /// Largest change of the yaw rate, rad/s^2.
    pub yaw_acceleration_rad_s2: f64,
}

impl Default for CommandLimits {
    fn default() -> Self {
        Self {
            max_forward_m_s: 0.35,
            max_backward_m_s: 0.2,
            max_lateral_m_s: 0.2,
            max_yaw_rate_rad_s: 0.5,
            linear_acceleration_m_s2: 0.25,
            yaw_acceleration_rad_s2: 0.5,
        }
    }
}

impl CommandLimits {
    /// The `(key, value)` pairs, for validation messages.
    pub fn keys(&self) -> [(&'static str, f64); 6] {
        [
            ("max_forward_m_s", self.max_forward_m_s),
            ("max_backward_m_s", self.max_backward_m_s),
            ("max_lateral_m_s", self.max_lateral_m_s),
            ("max_yaw_rate_rad_s", self.max_yaw_rate_rad_s),
            ("linear_acceleration_m_s2", self.linear_acceleration_m_s2),
            ("yaw_acceleration_rad_s2", self.yaw_acceleration_rad_s2),
        ]
    }
}

/// Optional constraints of the LMPC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptionalConstraints {
    /// Maximum mean horizontal speed of the swing foot to its landing point (2.25), m/s.
    pub swing_speed_max_m_s: Option<f64>,
    /// Keep the capture point at the end of the horizon inside the last support polygon (2.6).
    pub terminal_capture_point: bool,
}

/// A fully resolved, validated robot description.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Robot name (from the URDF).
    pub name: String,
    /// Total mass from the URDF, kg.
    pub mass_kg: f64,
    /// CoM height used by the LIPM, metres.
    pub com_height_m: f64,
    /// CoM in half-sitting from the URDF, relative to the midpoint of the two ankle ground
    /// projections (z above the ground), metres.
    pub half_sitting_com_m: [f64; 3],
    /// Sole rectangle.
    pub sole: SoleGeometry,
    /// Lateral distance between the two ankles in half-sitting, metres (from the URDF).
    pub feet_distance_m: f64,
    /// CoP safety margin inside the sole, metres.
    pub cop_margin_m: f64,
    /// Gait and MPC timing.
    pub timing: GaitTiming,
    /// Vertices (counter-clockwise) of the kinematic polygon for the right foot relative to a
    /// left support foot, in the support foot frame (2.62). Mirrored for a right support.
    pub step_polygon_left_support: ConvexPolygon,
    /// Hip-yaw limits.
    pub hip_yaw: HipYawLimits,
    /// Maximum angle between the two feet, radians; with the toes pointing apart,
    /// `max_feet_opening_rad` applies instead.
    pub max_feet_angle_rad: f64,
    /// Maximum angle between the two feet with their toes pointing apart (left yaw above
    /// right yaw), radians.
    pub max_feet_opening_rad: f64,
    /// Swing-foot lift height, metres.
    pub swing_height_m: f64,
    /// Default cost weights.
    pub weights: CostWeights,
    /// Optional constraints.
    pub constraints: OptionalConstraints,
    /// Velocity command range and rate limits, applied by the daemon.
    pub command_limits: CommandLimits,
    /// The CoP model of the LMPC (robot file `[model]`).
    pub model: CopModel,
    /// The CoM reachability polyhedra `[left, right]` the LMPC keeps the CoM in at lift-offs
    /// and touchdowns ((3.8)-(3.9)), when `[constraints] com_reachability` is on.
    pub com_reachability: Option<[crate::multibody::ReachabilityPolyhedron; 2]>,
    /// The toes (robot file `[toes]`, thesis 3.3), when the URDF has toe joints and the table
    /// is there; the LMPC then keeps the CoM within the toe-extended polyhedra at each
    /// lift-off (3.13).
    pub toes: Option<Toes>,
    /// The CoM height profile (robot file `[vertical]`, chapter 3): flat at `com_height_m`
    /// unless set.
    pub vertical: crate::vertical::VerticalProfile,
}

impl Robot {
    /// Reads and validates a robot TOML file and the URDF it names (relative paths are taken
    /// relative to the TOML file).
    pub fn load(path: &std::path::Path) -> Result<Robot, RobotError> {
        config::load(path)
    }

    /// The yaw limits between the feet.
    pub fn feet_angle(&self) -> FeetAngleLimits {
        FeetAngleLimits {
            together_rad: self.max_feet_angle_rad,
            apart_rad: self.max_feet_opening_rad,
        }
    }

    /// The kinematic polygon for the next foot relative to a support `foot`, in the support
    /// foot frame.
    pub fn step_polygon(&self, support: Foot) -> ConvexPolygon {
        match support {
            Foot::Left => self.step_polygon_left_support.clone(),
            Foot::Right => self.step_polygon_left_support.mirrored_y(),
        }
    }

    /// The ankle position of `foot` in half-sitting, in the frame of the feet midpoint.
    pub fn half_sitting_foot_m(&self, foot: Foot) -> Vec2 {
        Vec2::new(0.0, foot.side_sign() * 0.5 * self.feet_distance_m)
    }
}
