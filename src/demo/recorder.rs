//! What `walkgen demo` makes of the messages it received: the rows of `trajectory.csv`, the
//! footsteps and the CoP margin, from the references the tracker side got and the commands
//! the teleop sent. Pure: it sees messages, never the clock; time is the reference's tick.

use crate::daemon::ControllerKind;
use crate::geometry::{ConvexPolygon, Pose2};
use crate::msg::{self, WalkingReference, convert::foot_from_code, phase};
use crate::robot::{Foot, Robot};
use crate::sim::record::{FootPose, FootstepRecord, SupportLabel, TrajectoryRow};

/// Turns a stream of references into a run record.
#[derive(Debug, Clone)]
pub struct Recorder {
    robot: Robot,
    controller: ControllerKind,
    tick0: Option<u64>,
    command: [f64; 3],
    previous: Option<WalkingReference>,
    last_landed: Option<Foot>,
    per_sample: u64,
    /// One row per reference received.
    pub rows: Vec<TrajectoryRow>,
    /// The initial feet, then one record per touchdown.
    pub footsteps: Vec<FootstepRecord>,
    /// QP time of every replan, µs.
    pub solve_us: Vec<f64>,
    /// Smallest signed distance from the referenced CoP to the shrunk support polygon at the
    /// MPC samples (as `walkgen sim` reports it), m. With the LMPC, at each sample tick, the
    /// CoP of the reference before it against the sample's support; with the NMPC, at each
    /// feedback (flag `REPLANNED`), that reference's CoP against its own support: the NMPC's
    /// forces and support change together at its feedback tick, and its samples start at its
    /// first tick, not on multiples of the LMPC's sample.
    pub min_cop_margin_m: f64,
    /// Ticks missing between consecutive references.
    pub missing_ticks: u64,
}

fn pose(f: &msg::FootReference) -> Pose2 {
    Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad)
}

fn foot_pose(f: &msg::FootReference) -> FootPose {
    FootPose {
        x_m: f.position_m[0],
        y_m: f.position_m[1],
        z_m: f.position_m[2],
        yaw_rad: f.yaw_rad,
    }
}

fn foot_of(r: &WalkingReference, foot: Foot) -> &msg::FootReference {
    match foot {
        Foot::Left => &r.left_foot,
        Foot::Right => &r.right_foot,
    }
}

impl Recorder {
    /// An empty record for `robot` planned by `controller`.
    pub fn new(robot: &Robot, controller: ControllerKind) -> Self {
        Self {
            robot: robot.clone(),
            controller,
            tick0: None,
            command: [0.0; 3],
            previous: None,
            last_landed: None,
            per_sample: crate::gait::GaitTicks::from_timing(&robot.timing).per_sample,
            rows: Vec::new(),
            footsteps: Vec::new(),
            solve_us: Vec::new(),
            min_cop_margin_m: f64::INFINITY,
            missing_ticks: 0,
        }
    }

    /// A command was published.
    pub fn on_command(&mut self, c: &msg::VelocityCommand) {
        self.command = [c.vx_m_s, c.vy_m_s, c.wz_rad_s];
    }

    /// A reference was received. The first one sets time zero and the initial feet.
    pub fn on_reference(&mut self, r: &WalkingReference) {
        let dt = self.robot.timing.control_period_s;
        let tick0 = *self.tick0.get_or_insert(r.tick + 1);
        if let Some(p) = &self.previous {
            if r.tick <= p.tick {
                return; // a repeat (history) or out of order
            }
            self.missing_ticks += r.tick - p.tick - 1;
        } else {
            for (index, foot) in [(0, Foot::Left), (1, Foot::Right)] {
                self.push_footstep(index, foot, 0.0, pose(foot_of(r, foot)));
            }
        }
        // The reference's values are the plan at the end of its tick.
        let t_s = (r.tick + 1 - tick0) as f64 * dt;
        // A landing ends a single support: into double support (the LMPC), or straight into
        // the single support on the foot that landed (the NMPC, which samples no double
        // support).
        let landed_support = match &self.previous {
            Some(p)
                if p.phase == phase::SINGLE
                    && (r.phase != phase::SINGLE || r.support != p.support) =>
            {
                foot_from_code(p.support)
            }
            _ => None,
        };
        if let Some(support) = landed_support {
            let foot = support.other();
            self.last_landed = Some(foot);
            let index = self.footsteps.len();
            self.push_footstep(index, foot, t_s, pose(foot_of(r, foot)));
        }
        let sampled = match self.controller {
            // A reference holds the plan at the end of its tick: the CoP of sample tick
            // `r.tick` came with the previous reference, the support at that sample with this
            // one.
            ControllerKind::Lmpc => self
                .previous
                .filter(|p| r.tick.is_multiple_of(self.per_sample) && p.tick + 1 == r.tick)
                .map(|p| (p.cop_m, self.sample_region(r, landed_support))),
            ControllerKind::Nmpc => (r.flags & msg::REFERENCE_REPLANNED != 0)
                .then(|| (r.cop_m, self.sample_region(r, None))),
        };
        if let Some((cop, region)) = sampled {
            let margin = region.signed_distance(crate::geometry::Vec2::new(cop[0], cop[1]));
            self.min_cop_margin_m = self.min_cop_margin_m.min(margin);
        }
        let solve_us = (r.flags & msg::REFERENCE_REPLANNED != 0).then_some(r.solve_us);
        self.solve_us.extend(solve_us);
        self.rows.push(TrajectoryRow {
            t_s,
            com_m: r.com_position_m,
            com_vel_m_s: r.com_velocity_m_s,
            com_acc_m_s2: r.com_acceleration_m_s2,
            cop_m: r.cop_m,
            left: foot_pose(&r.left_foot),
            right: foot_pose(&r.right_foot),
            trunk_yaw_rad: r.trunk_yaw_rad,
            support: match (r.phase, foot_from_code(r.support)) {
                (phase::SINGLE, Some(f)) => SupportLabel::single(f),
                _ => SupportLabel::Double,
            },
            command: self.command,
            solve_us,
        });
        self.previous = Some(*r);
    }

    fn push_footstep(&mut self, index: usize, foot: Foot, t_s: f64, p: Pose2) {
        self.footsteps.push(FootstepRecord {
            index,
            foot,
            t_touchdown_s: t_s,
            x_m: p.position_m.x,
            y_m: p.position_m.y,
            yaw_rad: p.yaw_rad,
        });
    }

    /// The constraint polygon of an MPC sample, as `walkgen sim` measures it: the shrunk sole
    /// of the support foot (at a touchdown, of the foot that carried the step), the shrunk
    /// sole of the foot that just landed between two steps, the hull of both when standing.
    fn sample_region(&self, r: &WalkingReference, landed_support: Option<Foot>) -> ConvexPolygon {
        let margin = self.robot.cop_margin_m;
        let sole = |foot: Foot, at: &WalkingReference| {
            self.robot
                .sole
                .polygon(foot, margin)
                .to_world(&pose(foot_of(at, foot)))
        };
        if let (Some(support), Some(p)) = (landed_support, &self.previous) {
            return sole(support, p);
        }
        match (r.phase, foot_from_code(r.support), self.last_landed) {
            (phase::SINGLE, Some(f), _) | (phase::DOUBLE, _, Some(f)) => sole(f, r),
            _ => {
                let mut pts = sole(Foot::Left, r).vertices().to_vec();
                pts.extend(sole(Foot::Right, r).vertices());
                ConvexPolygon::hull(&pts).unwrap_or_else(|| sole(Foot::Left, r))
            }
        }
    }
}
