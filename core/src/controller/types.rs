//! The value types of the controller's interface: the command it follows, the CoM and foot
//! states it plans, the reference it gives at a tick, and what a replan reports.

use crate::gait::SupportPhase;
use crate::geometry::{Pose2, Vec2};
use crate::model::{AxisState, cop_rate};
use crate::robot::Foot;
use crate::vertical::VerticalState;

/// Command magnitudes below this count as zero (m/s or rad/s).
pub const COMMAND_EPSILON: f64 = 1e-6;

/// The velocity the robot is commanded to walk at, in the trunk frame (the reference of
/// (2.26)). On the wire it travels as `msg::VelocityCommand`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrunkVelocity {
    /// Forward speed, m/s.
    pub vx_m_s: f64,
    /// Lateral speed (left positive), m/s.
    pub vy_m_s: f64,
    /// Yaw rate, rad/s.
    pub wz_rad_s: f64,
}

impl TrunkVelocity {
    /// True when any component is non-zero.
    pub fn is_walking(&self) -> bool {
        self.vx_m_s.abs() > COMMAND_EPSILON
            || self.vy_m_s.abs() > COMMAND_EPSILON
            || self.wz_rad_s.abs() > COMMAND_EPSILON
    }

    /// The foot to lift first when starting: towards the commanded lateral side, else towards
    /// the commanded turn, else the left foot (as in the scenario of Section 2.3.1, where the
    /// third step begins a single support on the left leg).
    pub fn first_swing(&self) -> Foot {
        if self.vy_m_s < -COMMAND_EPSILON {
            Foot::Right
        } else if self.vy_m_s > COMMAND_EPSILON {
            Foot::Left
        } else if self.wz_rad_s < -COMMAND_EPSILON {
            Foot::Right
        } else {
            Foot::Left
        }
    }
}

/// The horizontal state of the LIPM's CoM, `c^x` and `c^y` of (2.35): per axis position,
/// velocity and acceleration. On the wire a robot's estimate of it travels as `msg::ComState`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LipmState {
    /// Along x: position, velocity, acceleration.
    pub x: AxisState,
    /// Along y.
    pub y: AxisState,
}

impl LipmState {
    /// At rest at `(x, y)`.
    pub fn at_rest(x_m: f64, y_m: f64) -> Self {
        Self {
            x: AxisState::new(x_m, 0.0, 0.0),
            y: AxisState::new(y_m, 0.0, 0.0),
        }
    }

    /// The instantaneous capture point `c + c' / omega` (the divergent component of motion
    /// of the LIPM), `omega_s = sqrt(g / h)`, world frame, metres.
    pub fn capture_point_m(&self, omega_s: f64) -> Vec2 {
        Vec2::new(
            self.x[0] + self.x[1] / omega_s,
            self.y[0] + self.y[1] / omega_s,
        )
    }
}

/// A foot at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootState {
    /// Ground projection of the ankle and its yaw.
    pub pose: Pose2,
    /// Height above the ground, metres.
    pub height_m: f64,
    /// Horizontal velocity, m/s.
    pub velocity_m_s: Vec2,
}

impl FootState {
    /// Its sole frame in the world: on the ground at the ankle's projection (lifted by the
    /// height), turned by the yaw; what the multi-body robot's legs follow.
    pub fn sole_frame(&self) -> nalgebra::Isometry3<f64> {
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(
                self.pose.position_m.x,
                self.pose.position_m.y,
                self.height_m,
            ),
            nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Vector3::z_axis(),
                self.pose.yaw_rad,
            ),
        )
    }
}

/// The reference at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Planned CoM state.
    pub com: LipmState,
    /// The CoM's vertical motion: the height profile of chapter 3 (3.16), or chapter 2's
    /// constant height at rest.
    pub com_z: VerticalState,
    /// Jerk in force until the next tick, (x, y), m/s^3.
    pub jerk_m_s3: Vec2,
    /// Planned CoP.
    pub cop_m: Vec2,
    /// Mean CoM velocity over one period of the lateral sway (two steps) centred on this
    /// tick (world frame), m/s: from the CoM referenced one step before to the plan's CoM one
    /// step after, over the time between; the walk's velocity without its sway, `c̄̇` of
    /// (2.67). The sway velocity `ḃ` is the `com` velocity minus this. The window is cut
    /// where the references began (the start, a reset) and at the end of the plan's horizon;
    /// without a window at all it is the CoM velocity itself.
    pub mean_velocity_m_s: Vec2,
    /// Left foot.
    pub left: FootState,
    /// Right foot.
    pub right: FootState,
    /// Trunk yaw, radians.
    pub trunk_yaw_rad: f64,
    /// Trunk yaw rate, rad/s.
    pub trunk_rate_rad_s: f64,
    /// Support phase.
    pub phase: SupportPhase,
}

impl Reference {
    /// The CoP to command to a tracker whose realized CoP follows its command through a
    /// first-order lag of `lag_s` (`p' = (r - p) / lag_s`, the ZMP response that whole-body
    /// stabilizers model) so that it realizes this reference's CoP `z`: the lag's inverse,
    /// `r = z + lag_s z'`, with `z'` from [`cop_rate`] at the height `com_z` (under a height
    /// profile (3.5), `z' = c' - ratio c''' - ratio' c''`). `lag_s = 0` gives `z`. The result
    /// may leave the support polygon where the CoP moves fast (a change of support); the
    /// caller clamps it there, as the tracker saturates it.
    pub fn cop_leading_by(&self, lag_s: f64) -> Vec2 {
        let ratio_rate = self.com_z.cop_ratio_rate_s();
        let rate = if ratio_rate == 0.0 && self.com_z.acceleration_m_s2 == 0.0 {
            // Chapter 2's constant height (2.39).
            let h = self.com_z.position_m;
            Vec2::new(
                cop_rate(&self.com.x, self.jerk_m_s3.x, h),
                cop_rate(&self.com.y, self.jerk_m_s3.y, h),
            )
        } else {
            let ratio = self.com_z.cop_ratio_s2();
            let axis = |s: &AxisState, jerk: f64| s[1] - ratio * jerk - ratio_rate * s[2];
            Vec2::new(
                axis(&self.com.x, self.jerk_m_s3.x),
                axis(&self.com.y, self.jerk_m_s3.y),
            )
        };
        self.cop_m + rate * lag_s
    }
}

/// What a successful replan produced (its footsteps: [`super::WalkingController::planned_steps`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplanInfo {
    /// Mean CoM velocity over the horizon (world frame), m/s.
    pub horizon_mean_velocity_m_s: Vec2,
    /// Solver iterations.
    pub iterations: u32,
    /// True when the primary solver failed and its fallback solved this replan.
    pub fell_back: bool,
    /// True when the yaw-rate command had to be reduced to respect the limits.
    pub rate_limited: bool,
    /// True when the QP with the CoM reachability rows (3.8)-(3.9) was infeasible and this
    /// plan was made without them ([`crate::lmpc::Lmpc::build_relaxed`]).
    pub reachability_relaxed: bool,
}

/// A footstep that touched down at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touchdown {
    /// The foot.
    pub foot: Foot,
    /// Where.
    pub pose: Pose2,
    /// True for the final step of a stop.
    pub final_step: bool,
}

/// A footstep of the plan in force, as [`super::WalkingController::planned_footsteps`] gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedStep {
    /// The foot that lands.
    pub foot: Foot,
    /// Where it lands.
    pub pose: Pose2,
    /// Time from now to the touchdown, s.
    pub touchdown_in_s: f64,
}
