//! The daemon's tick with `daemon.controller = "nmpc"`: the command and state policies, the
//! watchdogs, the stop and the last checks of the LMPC's tick, around the ticked real-time
//! iteration of [`crate::nmpc::TickedNmpc`] (feedback at each sample's first tick,
//! preparation after publishing, [`DaemonCore::after_publish`]). Its footsteps come from the
//! velocity command ([`crate::nmpc::cadence`]); plans and goals are refused
//! (`CONTROLLER_UNSUPPORTED`); a yaw rate is clamped to 0 and counted (the point mass walks
//! along x). A failed feedback, or any other fault, freezes the reference (the guard's fault,
//! [`mode::FAULT`](crate::msg::mode::FAULT)); as with the LMPC, a measured state standing at
//! rest on the frozen feet for [`super::RECOVER_TICKS`] ticks, or a reset command, ends it and
//! the NMPC starts again standing at that state ([`TickedNmpc::restart_standing`]). A failed
//! preparation is counted and the sample is prepared at its feedback.

use nalgebra::{Vector2, Vector3};

use super::{DaemonCore, Feedback, SETTLED_SPEED_M_S, TickReport, error_code_of};
use crate::msg::{
    REFERENCE_COP_CORRECTED, REFERENCE_FROM_MODEL, REFERENCE_REPLANNED, error_code, fault_reason,
};
use crate::nmpc::{NmpcError, NmpcSettings, Standing, State, TickedNmpc};
use crate::robot::{Foot, Robot};
use crate::three_mass::CopModel;

use super::super::state::carry;

/// Largest relative difference between `nmpc.leg_length_m` and the robot's CoM height: the
/// leg-length cost (4.35) would otherwise lift or lower the standing robot at once.
pub const MAX_LEG_LENGTH_MISMATCH: f64 = 0.1;

impl DaemonCore {
    /// The same core planning with the NMPC of `settings` (`daemon.controller = "nmpc"`),
    /// standing where the core stands. Refused, naming the key, for a robot the point mass
    /// cannot stand for: a three-mass CoP model or a CoM height profile in the robot file, a
    /// contact rectangle larger than the robot's CoP rectangle (its soles within
    /// `cop_margin_m`) or off the ankle, a leg length far from the CoM height.
    pub fn with_nmpc(mut self, robot: &Robot, settings: NmpcSettings) -> Result<Self, String> {
        if !matches!(robot.model, CopModel::PointMass) {
            return Err("robot file `[model] kind`: the NMPC is a point mass; daemon.controller = \"nmpc\" does not support the three-mass model".into());
        }
        if !robot.vertical.is_flat(robot.com_height_m) {
            return Err("robot file `[vertical]`: the NMPC plans its own CoM height; daemon.controller = \"nmpc\" does not support a height profile".into());
        }
        let sole = &robot.sole;
        if sole.center_offset_m.norm() > 1e-9 {
            return Err("robot file sole: the NMPC's contact rectangle is centred at the ankle, the robot's sole is not".into());
        }
        for (key, nmpc_m, robot_m) in [
            (
                "foot_length_m",
                settings.foot_length_m,
                sole.length_m - 2.0 * robot.cop_margin_m,
            ),
            (
                "foot_width_m",
                settings.foot_width_m,
                sole.width_m - 2.0 * robot.cop_margin_m,
            ),
        ] {
            if nmpc_m > robot_m + 1e-9 {
                return Err(format!(
                    "key `nmpc.{key}`: {nmpc_m} m is larger than the robot's CoP rectangle ({robot_m:.4} m, the sole within cop_margin_m)"
                ));
            }
        }
        let h = robot.com_height_m;
        if (settings.leg_length_m - h).abs() > MAX_LEG_LENGTH_MISMATCH * h {
            return Err(format!(
                "key `nmpc.leg_length_m`: {} m is more than {}% from the robot's CoM height {h} m",
                settings.leg_length_m,
                MAX_LEG_LENGTH_MISMATCH * 100.0
            ));
        }
        let com = self.ctrl.planned_com(0);
        let standing = Standing {
            left_m: self.ctrl.foot_pose(Foot::Left).position_m,
            right_m: self.ctrl.foot_pose(Foot::Right).position_m,
            com_m: Vector3::new(com.x[0], com.y[0], h),
        };
        let reach = [
            robot.step_polygon(Foot::Left),
            robot.step_polygon(Foot::Right),
        ];
        let nmpc = TickedNmpc::new(settings, standing, self.tick_s, robot.swing_height_m, reach)
            .map_err(|e| match e {
                NmpcError::InvalidSetting { key, reason } => format!("key `nmpc.{key}`: {reason}"),
                other => format!("key `nmpc`: {other}"),
            })?;
        self.nmpc = Some(Box::new(nmpc));
        // The point mass walks along the world x axis: a yaw rate is clamped to 0, counted in
        // `commands.clamped` and reported (`COMMAND_CLAMPED`), as any command out of limits.
        self.commands.limit_yaw_rate(0.0);
        Ok(self)
    }

    /// The preparation of the NMPC's next sample, once the reference of this tick is
    /// published (nothing with the LMPC, nor at the ticks between samples). A failure is
    /// counted and the next sample is prepared at its feedback.
    pub fn after_publish(&mut self) {
        let Some(n) = self.nmpc.as_mut() else {
            return;
        };
        if let Err(e) = n.prepare() {
            self.counters.qp_failures += 1;
            self.last_error = nmpc_error_code(&e);
        }
    }

    /// [`DaemonCore::tick`] with the NMPC, after the inputs and watchdogs.
    pub(super) fn tick_nmpc(
        &mut self,
        tick: u64,
        stamp_ns: u64,
        previous_tick: Option<u64>,
    ) -> TickReport {
        let mut report = TickReport {
            replanned: false,
            qp_error: None,
        };
        // The guard's fault: frozen until the robot stands again or a reset, as with the LMPC
        // ([`DaemonCore::try_leave_fault`] then restarts the NMPC standing at that state).
        let mut resumed = false;
        if self.fault.is_some() {
            if !self.try_leave_fault(stamp_ns) {
                self.publish_frozen(tick, stamp_ns);
                return report;
            }
            resumed = true;
            self.nmpc_land_tick = None;
        }
        let command = self.commands.in_force();
        let measured = self.settings.feedback == Feedback::Measured;
        let fresh = self.states.fresh(stamp_ns).filter(|_| measured);
        let mut flags = 0;
        let Some(nmpc) = self.nmpc.as_mut() else {
            return report;
        };
        // Position and velocity measured, in 3D; the horizontal ones carried to the tick with
        // the plan's acceleration, the height with its velocity.
        let start = fresh.map(|s| {
            let c = carry(&s, stamp_ns, &nmpc.planned_com());
            let dt_s = (stamp_ns as f64 - s.stamp_ns as f64) * 1e-9;
            State::new(
                c.x[0],
                c.y[0],
                s.position_m[2] + s.velocity_m_s[2] * dt_s,
                c.x[1],
                c.y[1],
                s.velocity_m_s[2],
            )
        });
        if start.is_none() {
            flags |= REFERENCE_FROM_MODEL;
        }
        // The point mass walks along the world x axis (no yaw).
        nmpc.set_command(Vector2::new(command.vx_m_s, command.vy_m_s));
        let (reference, feedback) = match nmpc.tick(tick, start.as_ref()) {
            Ok(out) => out,
            Err(e) => {
                self.counters.replans += 1;
                self.counters.qp_failures += 1;
                self.last_error = nmpc_error_code(&e);
                if let NmpcError::Qp(q) = e {
                    report.qp_error = Some(q);
                }
                report.replanned = true;
                self.enter_fault(fault_reason::REPLANS_FAILING);
                self.publish_frozen(tick, stamp_ns);
                return report;
            }
        };
        let step = nmpc.next_step(tick);
        if feedback.is_some() {
            report.replanned = true;
            self.counters.replans += 1;
            flags |= REFERENCE_REPLANNED;
            if fresh.is_some() {
                self.states.confirm();
            }
        }
        // A step lands at its touchdown tick.
        if let Some(land) = self.nmpc_land_tick
            && tick + 1 >= land
        {
            self.counters.steps += 1;
            self.nmpc_land_tick = None;
        }
        if let Some(s) = &step {
            self.nmpc_land_tick = Some(tick + (s.touchdown_in_s / self.tick_s).round() as u64);
        }
        flags |= self.watchdog_flags();
        let out = &mut self.reference;
        out.fill(&reference, step);
        if self.guard.enforce(out) {
            flags |= REFERENCE_COP_CORRECTED;
            self.counters.cop_corrections += 1;
            self.last_error = error_code::COP_CORRECTED;
        }
        out.seq = 0;
        out.solve_us = 0.0;
        out.stamp_ns = stamp_ns;
        out.tick = tick;
        out.state_stamp_ns = fresh.map_or(0, |s| s.stamp_ns);
        out.state_seq = fresh.map_or(0, |s| s.seq);
        out.flags = flags;
        out.step_index = self.counters.steps as u32;
        let speed_m_s = |v: &[f64]| v[0].hypot(v[1]);
        let planned_m_s = speed_m_s(&out.com_velocity_m_s);
        let measured_m_s = start.map_or(0.0, |s| s[3].hypot(s[4]));
        self.settled = planned_m_s.max(measured_m_s) < SETTLED_SPEED_M_S;
        // The reference restarts at the measured state on leaving a fault (no continuity
        // check then).
        let previous = previous_tick
            .filter(|_| !resumed)
            .map(|t| (&self.last_good, tick.saturating_sub(t)));
        if self.guard.sane(&self.reference, previous) {
            self.last_good = self.reference;
        } else {
            self.counters.references_rejected += 1;
            self.enter_fault(fault_reason::STATE_DIVERGED);
            self.publish_frozen(tick, stamp_ns);
        }
        report
    }
}

/// The [`error_code`] of an NMPC failure: its QP's, or a solver failure (a state below the
/// minimum height, a non-finite input).
fn nmpc_error_code(e: &NmpcError) -> u32 {
    match e {
        NmpcError::Qp(q) => error_code_of(q),
        _ => error_code::QP_SOLVER_FAILURE,
    }
}
