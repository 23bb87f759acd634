//! Conversions between the wire messages and the core types of the controller. Kept apart from
//! the layouts so that `mod.rs` reads as the contract it is.

use crate::controller::{self, FootState, PlannedStep, Reference};
use crate::footstep_plan::{self as core_plan, PlanEnd, PlanFrame, PlanRejection};
use crate::gait::SupportPhase;
use crate::geometry::Pose2;
use crate::goal::GoalRejection;
use crate::model::AxisState;
use crate::robot::Foot;

use super::{
    ComState, FootReference, Foothold, FootstepPlan, GoalPose, MAX_FOOTHOLDS,
    MAX_PLANNED_FOOTSTEPS, MESSAGE_VERSION, PLAN_END_CONTINUE, PLAN_END_STOP, PLAN_FRAME_SUPPORT,
    PLAN_FRAME_WORLD, PlannedFootstep, RobotDescription, VelocityCommand, WalkingReference, foot,
    phase, plan_rejection,
};

/// The wire value of a foot.
pub fn foot_code(f: Foot) -> u32 {
    match f {
        Foot::Left => foot::LEFT,
        Foot::Right => foot::RIGHT,
    }
}

/// The foot of a wire value, if it names one.
pub fn foot_from_code(code: u32) -> Option<Foot> {
    match code {
        foot::LEFT => Some(Foot::Left),
        foot::RIGHT => Some(Foot::Right),
        _ => None,
    }
}

impl VelocityCommand {
    /// A command message with the given sequence number and stamp.
    pub fn new(seq: u64, stamp_ns: u64, command: controller::TrunkVelocity) -> Self {
        Self {
            version: MESSAGE_VERSION,
            flags: 0,
            seq,
            stamp_ns,
            vx_m_s: command.vx_m_s,
            vy_m_s: command.vy_m_s,
            wz_rad_s: command.wz_rad_s,
        }
    }

    /// The command it carries, unchecked.
    pub fn command(&self) -> controller::TrunkVelocity {
        controller::TrunkVelocity {
            vx_m_s: self.vx_m_s,
            vy_m_s: self.vy_m_s,
            wz_rad_s: self.wz_rad_s,
        }
    }
}

impl ComState {
    /// A state message from a horizontal CoM state at height `z_m`.
    pub fn new(seq: u64, stamp_ns: u64, flags: u32, com: &controller::LipmState, z_m: f64) -> Self {
        Self {
            version: MESSAGE_VERSION,
            flags,
            seq,
            stamp_ns,
            position_m: [com.x[0], com.y[0], z_m],
            velocity_m_s: [com.x[1], com.y[1], 0.0],
            acceleration_m_s2: [com.x[2], com.y[2], 0.0],
        }
    }

    /// The horizontal CoM state it carries, unchecked.
    pub fn horizontal(&self) -> controller::LipmState {
        controller::LipmState {
            x: AxisState::new(
                self.position_m[0],
                self.velocity_m_s[0],
                self.acceleration_m_s2[0],
            ),
            y: AxisState::new(
                self.position_m[1],
                self.velocity_m_s[1],
                self.acceleration_m_s2[1],
            ),
        }
    }
}

fn foot_reference(f: &FootState) -> FootReference {
    FootReference {
        position_m: [f.pose.position_m.x, f.pose.position_m.y, f.height_m],
        yaw_rad: f.pose.yaw_rad,
        velocity_m_s: [f.velocity_m_s.x, f.velocity_m_s.y, 0.0],
        reserved: 0.0,
    }
}

impl RobotDescription {
    /// The description of `robot`, with `seq` and `stamp_ns` 0 (set when published).
    pub fn of(robot: &crate::robot::Robot) -> Self {
        let l = &robot.command_limits;
        let t = &robot.timing;
        Self {
            version: MESSAGE_VERSION,
            flags: 0,
            seq: 0,
            stamp_ns: 0,
            gravity_m_s2: crate::model::GRAVITY_M_S2,
            com_height_m: robot.com_height_m,
            control_period_s: t.control_period_s,
            sample_period_s: t.sample_period_s,
            single_support_s: t.single_support_s,
            double_support_s: t.double_support_s,
            sole_length_m: robot.sole.length_m,
            sole_width_m: robot.sole.width_m,
            sole_center_m: [robot.sole.center_offset_m.x, robot.sole.center_offset_m.y],
            cop_margin_m: robot.cop_margin_m,
            max_feet_angle_rad: robot.max_feet_angle_rad,
            max_feet_opening_rad: robot.max_feet_opening_rad,
            max_forward_m_s: l.max_forward_m_s,
            max_backward_m_s: l.max_backward_m_s,
            max_lateral_m_s: l.max_lateral_m_s,
            max_yaw_rate_rad_s: l.max_yaw_rate_rad_s,
            linear_acceleration_m_s2: l.linear_acceleration_m_s2,
            yaw_acceleration_rad_s2: l.yaw_acceleration_rad_s2,
        }
    }
}

impl WalkingReference {
    /// A message with every field zero except the version.
    pub fn zeroed() -> Self {
        Self {
            version: MESSAGE_VERSION,
            flags: 0,
            seq: 0,
            stamp_ns: 0,
            tick: 0,
            state_stamp_ns: 0,
            state_seq: 0,
            solve_us: 0.0,
            com_position_m: [0.0; 3],
            com_velocity_m_s: [0.0; 3],
            com_acceleration_m_s2: [0.0; 3],
            cop_m: [0.0; 2],
            trunk_yaw_rad: 0.0,
            trunk_yaw_rate_rad_s: 0.0,
            left_foot: FootReference::default(),
            right_foot: FootReference::default(),
            phase: phase::STANDING,
            support: foot::BOTH,
            step_index: 0,
            footstep_count: 0,
            footsteps: [PlannedFootstep::default(); MAX_PLANNED_FOOTSTEPS],
            com_mean_velocity_m_s: [0.0; 2],
            com_sway_velocity_m_s: [0.0; 2],
        }
    }

    /// Writes the plan's values of `reference` (its CoM's vertical motion in the `z`
    /// components: the height profile of chapter 3, or the constant height at rest) and up to
    /// [`MAX_PLANNED_FOOTSTEPS`] of `steps` into `self`, in place; the counters, stamps and
    /// flags are the caller's to set.
    pub fn fill(&mut self, reference: &Reference, steps: impl IntoIterator<Item = PlannedStep>) {
        let com = &reference.com;
        let z = &reference.com_z;
        self.version = MESSAGE_VERSION;
        self.com_position_m = [com.x[0], com.y[0], z.position_m];
        self.com_velocity_m_s = [com.x[1], com.y[1], z.velocity_m_s];
        self.com_acceleration_m_s2 = [com.x[2], com.y[2], z.acceleration_m_s2];
        self.cop_m = [reference.cop_m.x, reference.cop_m.y];
        let mean = reference.mean_velocity_m_s;
        self.com_mean_velocity_m_s = [mean.x, mean.y];
        self.com_sway_velocity_m_s = [com.x[1] - mean.x, com.y[1] - mean.y];
        self.trunk_yaw_rad = reference.trunk_yaw_rad;
        self.trunk_yaw_rate_rad_s = reference.trunk_rate_rad_s;
        self.left_foot = foot_reference(&reference.left);
        self.right_foot = foot_reference(&reference.right);
        (self.phase, self.support) = match reference.phase {
            SupportPhase::Standing => (phase::STANDING, foot::BOTH),
            SupportPhase::Starting { .. } => (phase::STARTING, foot::BOTH),
            SupportPhase::Single { support, .. } => (phase::SINGLE, foot_code(support)),
            SupportPhase::Double { .. } => (phase::DOUBLE, foot::BOTH),
        };
        let mut count = 0;
        for (slot, step) in self.footsteps.iter_mut().zip(steps) {
            *slot = PlannedFootstep {
                position_m: [step.pose.position_m.x, step.pose.position_m.y],
                yaw_rad: step.pose.yaw_rad,
                touchdown_in_s: step.touchdown_in_s,
                foot: foot_code(step.foot),
                reserved: 0,
            };
            count += 1;
        }
        for slot in &mut self.footsteps[count..] {
            *slot = PlannedFootstep::default();
        }
        self.footstep_count = count as u32;
    }
}

fn foot_state(f: &FootReference) -> FootState {
    FootState {
        pose: Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad),
        height_m: f.position_m[2],
        velocity_m_s: crate::geometry::Vec2::new(f.velocity_m_s[0], f.velocity_m_s[1]),
    }
}

impl WalkingReference {
    /// Left and right foot as the controller's types.
    pub fn feet(&self) -> (FootState, FootState) {
        (foot_state(&self.left_foot), foot_state(&self.right_foot))
    }
}

/// Why a `walkgen::FootstepPlan` or `walkgen::GoalPose` message does not make a core plan or
/// goal: its form. Whether the robot can walk it is the controller's check
/// ([`PlanRejection`], [`GoalRejection`]) when the daemon hands it over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MessageRejection {
    /// `version` is not [`MESSAGE_VERSION`].
    Version {
        /// The version the message carries.
        found: u32,
    },
    /// `flags` or a `reserved` field is not 0.
    Flags,
    /// `frame` is no `PLAN_FRAME_*` value.
    Frame {
        /// The value received.
        code: u32,
    },
    /// `end` is no `PLAN_END_*` value.
    End {
        /// The value received.
        code: u32,
    },
    /// `count` is 0.
    Empty,
    /// `count` is above [`MAX_FOOTHOLDS`].
    TooMany {
        /// The value received.
        count: u32,
    },
    /// A foothold's `foot` names no foot.
    Foot {
        /// The foothold, from 0.
        index: usize,
        /// The value received.
        code: u32,
    },
    /// A foothold's coordinate, yaw or step duration (or the goal's pose, `index` `None`) is
    /// NaN or infinite.
    NonFinite {
        /// The foothold, from 0; `None` for a goal.
        index: Option<usize>,
    },
    /// A foothold's ground height is not 0: only flat ground is planned for.
    Height {
        /// The foothold, from 0.
        index: usize,
        /// The height received, m.
        z_m: f64,
    },
    /// A foothold's step duration is not 0 (the gait's): the gait's durations are fixed.
    Duration {
        /// The foothold, from 0.
        index: usize,
        /// The duration received, s.
        duration_s: f64,
    },
}

impl std::fmt::Display for MessageRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Self::Version { found } => {
                write!(f, "message version {found}, expected {MESSAGE_VERSION}")
            }
            Self::Flags => write!(f, "flags or a reserved field is not 0"),
            Self::Frame { code } => write!(f, "frame {code} is no PLAN_FRAME_* value"),
            Self::End { code } => write!(f, "end {code} is no PLAN_END_* value"),
            Self::Empty => write!(f, "the plan has no foothold"),
            Self::TooMany { count } => write!(f, "{count} footholds, at most {MAX_FOOTHOLDS}"),
            Self::Foot { index, code } => write!(f, "foothold {index}: foot {code} is no foot"),
            Self::NonFinite { index: Some(i) } => write!(f, "foothold {i} is not finite"),
            Self::NonFinite { index: None } => write!(f, "the goal pose is not finite"),
            Self::Height { index, z_m } => write!(
                f,
                "foothold {index}: ground height {z_m} m, only flat ground (0) is supported"
            ),
            Self::Duration { index, duration_s } => write!(
                f,
                "foothold {index}: step duration {duration_s} s, only the gait's (0) is supported"
            ),
        }
    }
}

impl std::error::Error for MessageRejection {}

/// A [`plan_rejection`] code and the foothold at fault (`None`: none in particular), as
/// [`super::DaemonStatus`] reports a refusal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RejectionCode {
    /// A [`plan_rejection`] value.
    pub code: u32,
    /// The foothold at fault, from 0.
    pub index: Option<usize>,
}

impl RejectionCode {
    /// A code without a foothold.
    pub fn of(code: u32) -> Self {
        Self { code, index: None }
    }

    /// [`super::DaemonStatus::plan_rejection_index`]: the index, or `u32::MAX` for none.
    pub fn wire_index(&self) -> u32 {
        self.index
            .map_or(u32::MAX, |i| i.min(u32::MAX as usize - 1) as u32)
    }
}

impl From<&MessageRejection> for RejectionCode {
    fn from(r: &MessageRejection) -> Self {
        use plan_rejection as c;
        let (code, index) = match *r {
            MessageRejection::Version { .. } => (c::VERSION, None),
            MessageRejection::Flags => (c::BAD_FLAGS, None),
            MessageRejection::Frame { .. } => (c::BAD_FRAME, None),
            MessageRejection::End { .. } => (c::BAD_END, None),
            MessageRejection::Empty => (c::EMPTY, None),
            MessageRejection::TooMany { .. } => (c::TOO_MANY, None),
            MessageRejection::Foot { index, .. } => (c::BAD_FOOT, Some(index)),
            MessageRejection::NonFinite { index } => (c::NON_FINITE, index),
            MessageRejection::Height { index, .. } => (c::HEIGHT_UNSUPPORTED, Some(index)),
            MessageRejection::Duration { index, .. } => (c::DURATION_UNSUPPORTED, Some(index)),
        };
        Self { code, index }
    }
}

impl From<&PlanRejection> for RejectionCode {
    fn from(r: &PlanRejection) -> Self {
        use plan_rejection as c;
        let (code, index) = match *r {
            PlanRejection::Empty => (c::EMPTY, None),
            PlanRejection::TooMany { .. } => (c::TOO_MANY, None),
            PlanRejection::NonFinite { index } => (c::NON_FINITE, Some(index)),
            PlanRejection::WrongFirstFoot { .. } => (c::WRONG_FIRST_FOOT, Some(0)),
            PlanRejection::NotAlternating { index } => (c::NOT_ALTERNATING, Some(index)),
            PlanRejection::CrossingFeet { index } => (c::CROSSING_FEET, Some(index)),
            PlanRejection::OutsideStepPolygon { index, .. } => {
                (c::OUTSIDE_STEP_POLYGON, Some(index))
            }
            PlanRejection::FeetAngle { index, .. } => (c::FEET_ANGLE, Some(index)),
            PlanRejection::InThePast { .. } => (c::IN_THE_PAST, None),
            PlanRejection::Unwalkable => (c::UNWALKABLE, None),
            PlanRejection::Ahead { .. } => (c::AHEAD, None),
        };
        Self { code, index }
    }
}

impl From<&GoalRejection> for RejectionCode {
    fn from(r: &GoalRejection) -> Self {
        match r {
            GoalRejection::NonFinite => Self::of(plan_rejection::NON_FINITE),
            GoalRejection::TooFar { .. } => Self::of(plan_rejection::GOAL_UNREACHABLE),
            GoalRejection::Unreachable(why) => Self {
                code: plan_rejection::GOAL_UNREACHABLE,
                index: RejectionCode::from(why).index,
            },
            GoalRejection::Plan(why) => why.into(),
        }
    }
}

fn frame_from_code(code: u32) -> Result<PlanFrame, MessageRejection> {
    match code {
        PLAN_FRAME_WORLD => Ok(PlanFrame::World),
        PLAN_FRAME_SUPPORT => Ok(PlanFrame::Support),
        _ => Err(MessageRejection::Frame { code }),
    }
}

fn frame_code(frame: PlanFrame) -> u32 {
    match frame {
        PlanFrame::World => PLAN_FRAME_WORLD,
        PlanFrame::Support => PLAN_FRAME_SUPPORT,
    }
}

/// A plan message made a core plan: the plan, its frame and its first footstep (`None`: the
/// next that can still change).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRequest {
    /// The footholds and the end.
    pub plan: core_plan::FootstepPlan,
    /// The frame of the footholds.
    pub frame: PlanFrame,
    /// The footstep number of the first foothold, `None` for the next that can change.
    pub first_step: Option<u64>,
}

impl FootstepPlan {
    /// The message of `plan` in `frame` from footstep `first_step` (`None`: the next that
    /// can still change), with the given sequence number and stamp.
    pub fn new(
        seq: u64,
        stamp_ns: u64,
        plan: &core_plan::FootstepPlan,
        frame: PlanFrame,
        first_step: Option<u64>,
    ) -> Self {
        let mut footholds = [Foothold::default(); MAX_FOOTHOLDS];
        for (slot, f) in footholds.iter_mut().zip(plan.footholds()) {
            *slot = Foothold {
                position_m: [f.pose.position_m.x, f.pose.position_m.y, 0.0],
                yaw_rad: f.pose.yaw_rad,
                step_duration_s: 0.0,
                foot: foot_code(f.foot),
                reserved: 0,
            };
        }
        Self {
            version: MESSAGE_VERSION,
            flags: 0,
            seq,
            stamp_ns,
            frame: frame_code(frame),
            end: match plan.end {
                PlanEnd::Stop => PLAN_END_STOP,
                PlanEnd::Continue => PLAN_END_CONTINUE,
            },
            first_step: first_step.unwrap_or(0),
            count: plan.footholds().len() as u32,
            reserved: 0,
            footholds,
        }
    }

    /// The core plan it carries, or why its form is refused: version, flags and reserved
    /// fields, frame, end, count, then foothold by foothold its foot, finiteness, height and
    /// step duration. Allocation-free.
    pub fn to_request(&self) -> Result<PlanRequest, MessageRejection> {
        if self.version != MESSAGE_VERSION {
            return Err(MessageRejection::Version {
                found: self.version,
            });
        }
        if self.flags != 0 || self.reserved != 0 {
            return Err(MessageRejection::Flags);
        }
        let frame = frame_from_code(self.frame)?;
        let end = match self.end {
            PLAN_END_STOP => PlanEnd::Stop,
            PLAN_END_CONTINUE => PlanEnd::Continue,
            code => return Err(MessageRejection::End { code }),
        };
        let count = self.count as usize;
        if count == 0 {
            return Err(MessageRejection::Empty);
        }
        if count > MAX_FOOTHOLDS {
            return Err(MessageRejection::TooMany { count: self.count });
        }
        let mut plan = core_plan::FootstepPlan::new(end);
        for (index, f) in self.footholds[..count].iter().enumerate() {
            let Some(which) = foot_from_code(f.foot) else {
                return Err(MessageRejection::Foot {
                    index,
                    code: f.foot,
                });
            };
            if f.reserved != 0 {
                return Err(MessageRejection::Flags);
            }
            let finite = f.position_m.iter().all(|v| v.is_finite())
                && f.yaw_rad.is_finite()
                && f.step_duration_s.is_finite();
            if !finite {
                return Err(MessageRejection::NonFinite { index: Some(index) });
            }
            if f.position_m[2] != 0.0 {
                return Err(MessageRejection::Height {
                    index,
                    z_m: f.position_m[2],
                });
            }
            if f.step_duration_s != 0.0 {
                return Err(MessageRejection::Duration {
                    index,
                    duration_s: f.step_duration_s,
                });
            }
            // At most MAX_FOOTHOLDS pushes: cannot fail.
            let _ = plan.push(core_plan::Foothold {
                foot: which,
                pose: Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad),
            });
        }
        Ok(PlanRequest {
            plan,
            frame,
            first_step: (self.first_step > 0).then_some(self.first_step),
        })
    }
}

impl GoalPose {
    /// The message of the stance `goal` in `frame`, with the given sequence number and stamp.
    pub fn new(seq: u64, stamp_ns: u64, goal: Pose2, frame: PlanFrame) -> Self {
        Self {
            version: MESSAGE_VERSION,
            flags: 0,
            seq,
            stamp_ns,
            frame: frame_code(frame),
            reserved: 0,
            position_m: [goal.position_m.x, goal.position_m.y],
            yaw_rad: goal.yaw_rad,
        }
    }

    /// The stance and frame it carries, or why its form is refused (version, flags and
    /// reserved, frame, finiteness).
    pub fn to_goal(&self) -> Result<(Pose2, PlanFrame), MessageRejection> {
        if self.version != MESSAGE_VERSION {
            return Err(MessageRejection::Version {
                found: self.version,
            });
        }
        if self.flags != 0 || self.reserved != 0 {
            return Err(MessageRejection::Flags);
        }
        let frame = frame_from_code(self.frame)?;
        let [x, y] = self.position_m;
        if !(x.is_finite() && y.is_finite() && self.yaw_rad.is_finite()) {
            return Err(MessageRejection::NonFinite { index: None });
        }
        Ok((Pose2::new(x, y, self.yaw_rad), frame))
    }
}
