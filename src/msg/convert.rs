//! Conversions between the wire messages and the core types of the controller. Kept apart from
//! the layouts so that `mod.rs` reads as the contract it is.

use crate::controller::{self, FootState, PlannedStep, Reference};
use crate::gait::SupportPhase;
use crate::geometry::Pose2;
use crate::model::AxisState;
use crate::robot::Foot;

use super::{
    ComState, FootReference, MAX_PLANNED_FOOTSTEPS, MESSAGE_VERSION, PlannedFootstep,
    RobotDescription, VelocityCommand, WalkingReference, foot, phase,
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

    /// Writes the plan's values of `reference` (CoM at height `com_height_m`) and up to
    /// [`MAX_PLANNED_FOOTSTEPS`] of `steps` into `self`, in place; the counters, stamps and
    /// flags are the caller's to set.
    pub fn fill(
        &mut self,
        reference: &Reference,
        com_height_m: f64,
        steps: impl IntoIterator<Item = PlannedStep>,
    ) {
        let com = &reference.com;
        self.version = MESSAGE_VERSION;
        self.com_position_m = [com.x[0], com.y[0], com_height_m];
        self.com_velocity_m_s = [com.x[1], com.y[1], 0.0];
        self.com_acceleration_m_s2 = [com.x[2], com.y[2], 0.0];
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
