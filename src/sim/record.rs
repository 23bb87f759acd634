//! What a run records: one [`TrajectoryRow`] per control period, one [`FootstepRecord`] per
//! foot placement and one [`HorizonMean`] per replan. These are the rows of `trajectory.csv`
//! and `footsteps.csv` and the input of the plots.

use crate::controller::{FootState, LipmState, TrunkVelocity};
use crate::geometry::Vec2;
use crate::robot::Foot;
use crate::vertical::VerticalState;

/// Support label of a row: double support, or single support on one foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SupportLabel {
    /// Both feet on the ground.
    Double,
    /// Single support on the left foot.
    Left,
    /// Single support on the right foot.
    Right,
}

impl SupportLabel {
    /// The CSV spelling: `DS`, `LEFT` or `RIGHT`.
    pub fn as_str(self) -> &'static str {
        match self {
            SupportLabel::Double => "DS",
            SupportLabel::Left => "LEFT",
            SupportLabel::Right => "RIGHT",
        }
    }

    /// Single support on `foot`.
    pub fn single(foot: Foot) -> Self {
        match foot {
            Foot::Left => SupportLabel::Left,
            Foot::Right => SupportLabel::Right,
        }
    }
}

/// A foot pose in a row: ground projection of the ankle (x, y), its height above the ground
/// (z, 0 when on the ground) and its yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootPose {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Height above the ground, metres.
    pub z_m: f64,
    /// Yaw, radians.
    pub yaw_rad: f64,
}

/// One row of `trajectory.csv` (world frame, SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryRow {
    /// Time, seconds.
    pub t_s: f64,
    /// CoM position (x, y, z), metres: z the height profile (chapter 3), or the constant
    /// height.
    pub com_m: [f64; 3],
    /// CoM velocity (x, y, z), m/s.
    pub com_vel_m_s: [f64; 3],
    /// CoM acceleration (x, y, z), m/s^2.
    pub com_acc_m_s2: [f64; 3],
    /// CoP, metres.
    pub cop_m: [f64; 2],
    /// Left foot.
    pub left: FootPose,
    /// Right foot.
    pub right: FootPose,
    /// Trunk yaw, radians.
    pub trunk_yaw_rad: f64,
    /// Support phase.
    pub support: SupportLabel,
    /// Command in force, trunk frame: vx, vy (m/s), wz (rad/s).
    pub command: [f64; 3],
    /// QP time of the replan done at this row, microseconds.
    pub solve_us: Option<f64>,
}

impl From<&FootState> for FootPose {
    fn from(f: &FootState) -> Self {
        Self {
            x_m: f.pose.position_m.x,
            y_m: f.pose.position_m.y,
            z_m: f.height_m,
            yaw_rad: f.pose.yaw_rad,
        }
    }
}

impl TrajectoryRow {
    /// The row at `t_s` of the plant's CoM `state` and CoP `cop_m` (with the vertical motion
    /// `com_z`), with the feet, trunk yaw and support of the reference in force, the command
    /// in force and the solve time of the replan done then.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        t_s: f64,
        (state, cop_m, com_z): (&LipmState, Vec2, &VerticalState),
        [left, right]: [&FootState; 2],
        trunk_yaw_rad: f64,
        support: SupportLabel,
        command: TrunkVelocity,
        solve_us: Option<f64>,
    ) -> Self {
        Self {
            t_s,
            com_m: [state.x[0], state.y[0], com_z.position_m],
            com_vel_m_s: [state.x[1], state.y[1], com_z.velocity_m_s],
            com_acc_m_s2: [state.x[2], state.y[2], com_z.acceleration_m_s2],
            cop_m: [cop_m.x, cop_m.y],
            left: left.into(),
            right: right.into(),
            trunk_yaw_rad,
            support,
            command: [command.vx_m_s, command.vy_m_s, command.wz_rad_s],
            solve_us,
        }
    }
}

/// One foot placement (`footsteps.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootstepRecord {
    /// Placement index: 0 and 1 are the initial feet.
    pub index: usize,
    /// Which foot.
    pub foot: Foot,
    /// Touchdown time, seconds (0 for the initial feet).
    pub t_touchdown_s: f64,
    /// Ankle ground projection x, metres.
    pub x_m: f64,
    /// Ankle ground projection y, metres.
    pub y_m: f64,
    /// Yaw, radians.
    pub yaw_rad: f64,
}

/// A foothold of a footstep plan the controller took (a `[[plan]]` entry or the plan of a
/// `[[goal]]`), world frame: a row of `plans.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedFootholdRecord {
    /// When the plan was taken, seconds.
    pub t_taken_s: f64,
    /// When it stopped being in force before its footholds had all landed (a command, plan or
    /// goal replaced it), seconds.
    pub t_dropped_s: Option<f64>,
    /// What it came from: `plan[i]` or `goal[i]` of the scenario.
    pub source: PlanSource,
    /// The number of the footstep it is (footsteps count from 1 as they land; the initial
    /// feet are placements 0 and 1 of `footsteps.csv`, so footstep `n` is placement `n + 1`).
    pub step: u64,
    /// Which foot.
    pub foot: Foot,
    /// Ankle ground projection x, metres.
    pub x_m: f64,
    /// Ankle ground projection y, metres.
    pub y_m: f64,
    /// Yaw, radians.
    pub yaw_rad: f64,
}

/// The scenario entry a plan came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanSource {
    /// `plan[i]`.
    Plan(usize),
    /// `goal[i]`.
    Goal(usize),
}

impl std::fmt::Display for PlanSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Plan(i) => write!(f, "plan[{i}]"),
            Self::Goal(i) => write!(f, "goal[{i}]"),
        }
    }
}

/// The mean CoM velocity over the horizon of one replan, world frame, as in Fig. 2.5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizonMean {
    /// Replan time, seconds.
    pub t_s: f64,
    /// Mean velocity (x, y) over the horizon, m/s.
    pub vel_m_s: [f64; 2],
}
