//! What a whole-body tracker receives every control tick: the CoP to realize, where the feet
//! are and which of them carry the robot. [`TrackedReference`] is built from the controller's
//! [`Reference`] with `From`, so that the fake robot can be driven by the real controller.

use crate::controller::{FootState, LipmState, Reference};
use crate::gait::SupportPhase;
use crate::geometry::{Pose2, Vec2};
use crate::robot::Foot;
use crate::vertical::VerticalState;

/// Which feet carry the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackedSupport {
    /// Both feet on the ground (standing, starting, or between two steps).
    Double,
    /// Only the left foot on the ground.
    SingleLeft,
    /// Only the right foot on the ground.
    SingleRight,
}

impl TrackedSupport {
    /// Single support on `foot`.
    pub fn single(foot: Foot) -> Self {
        match foot {
            Foot::Left => Self::SingleLeft,
            Foot::Right => Self::SingleRight,
        }
    }

    /// Which soles `[left, right]` are on the ground.
    pub fn in_contact(self) -> [bool; 2] {
        match self {
            Self::Double => [true, true],
            Self::SingleLeft => [true, false],
            Self::SingleRight => [false, true],
        }
    }

    /// The stance foot in single support, `None` in double support.
    pub fn stance(self) -> Option<Foot> {
        match self {
            Self::Double => None,
            Self::SingleLeft => Some(Foot::Left),
            Self::SingleRight => Some(Foot::Right),
        }
    }
}

impl From<SupportPhase> for TrackedSupport {
    fn from(phase: SupportPhase) -> Self {
        match phase {
            SupportPhase::Single { support, .. } => Self::single(support),
            SupportPhase::Standing
            | SupportPhase::Starting { .. }
            | SupportPhase::Double { .. } => Self::Double,
        }
    }
}

/// One reference for the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedReference {
    /// CoP to realize, world frame, metres.
    pub cop_m: Vec2,
    /// Left foot.
    pub left: FootState,
    /// Right foot.
    pub right: FootState,
    /// Which feet carry the robot.
    pub support: TrackedSupport,
    /// Trunk (waist) yaw, radians: the multi-body layer turns the waist to it.
    pub trunk_yaw_rad: f64,
    /// The planned CoM state, when the planner sends it (the fake robot tracks the CoP; only
    /// its optional stabilizer compares its capture point with this one).
    pub com: Option<LipmState>,
    /// The CoM's vertical motion, when the planner sends it: the pendulum follows the
    /// time-variant LIPM (3.5) with its `omega^2 = (c̈^z + g) / c^z`, and the multi-body layer
    /// holds the CoM at its height. `None`: the robot file's constant height.
    pub com_z: Option<VerticalState>,
}

impl TrackedReference {
    /// Ground pose of `foot`.
    pub fn foot_pose(&self, foot: Foot) -> Pose2 {
        match foot {
            Foot::Left => self.left.pose,
            Foot::Right => self.right.pose,
        }
    }
}

impl From<&Reference> for TrackedReference {
    fn from(r: &Reference) -> Self {
        Self {
            cop_m: r.cop_m,
            left: r.left,
            right: r.right,
            support: r.phase.into(),
            trunk_yaw_rad: r.trunk_yaw_rad,
            com: Some(r.com),
            com_z: Some(r.com_z),
        }
    }
}
