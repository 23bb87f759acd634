//! One replan of the receding horizon, as a list of named steps: apply the command (velocity
//! or footstep plan) to the gait, preview the gait over the horizon (2.5), freeze a landing too
//! close to its touchdown, fix the footsteps a plan gives, preview the trunk and foot yaws
//! before the QP (2.4, 2.9.5), rotate the velocity command into the world at each sample
//! (2.26), build and solve the LMPC's QP (2.52), then commit the result: trunk profile,
//! landing target, swing re-aim, plan in force.

use crate::gait::SupportPhase;
use crate::geometry::{Vec2, rotate};
use crate::lmpc::{LmpcInput, SwingInAir};
use crate::model::LipmPreview;
use crate::orientation::{self, OrientationInput, StepTiming, SwingYaw};
use crate::qp::{QpError, QpSolver, SolveReport};
use crate::robot::Foot;
use crate::vertical::StepPhase;

use super::{LipmState, ReplanInfo, TrunkVelocity, WalkingController};

impl WalkingController {
    /// Replans at `tick` from the CoM state `com` under `command` and the footstep plan in
    /// force ([`Self::set_footstep_plan`]; the command then applies beyond its footholds).
    /// A plan taken since the last replan whose QP fails is refused and the replan redone
    /// under the one before ([`Self::take_plan_rejection`]). On a QP failure the previous
    /// plan stays in force and the error is returned.
    pub fn replan(
        &mut self,
        tick: u64,
        com: LipmState,
        command: TrunkVelocity,
        solver: &mut dyn QpSolver,
    ) -> Result<ReplanInfo, QpError> {
        self.extend_goal_plan(tick);
        let outcome = self.replan_once(tick, com, command, solver);
        if self.settle_new_plan(outcome.is_ok()) {
            return self.replan_once(tick, com, command, solver);
        }
        outcome
    }

    /// One replan, as [`Self::replan`] without the check of a plan just taken.
    fn replan_once(
        &mut self,
        tick: u64,
        com: LipmState,
        command: TrunkVelocity,
        solver: &mut dyn QpSolver,
    ) -> Result<ReplanInfo, QpError> {
        self.set_gait_command(tick, command);
        self.catch_an_uncaught_stop(&com);
        let first_ticks = self.preview_gait(tick);
        self.preview_height(tick, first_ticks);
        self.freeze_landing(tick);
        self.fix_planned_steps();
        let command = self.plan_steering(tick, command);
        self.preview_orientations(tick, command);
        self.set_velocity_reference(first_ticks, command);
        self.build_qp(tick, first_ticks, com, true);
        let (report, relaxed) = self.solve_relaxing_reachability(tick, first_ticks, com, solver)?;
        self.lmpc.decode(&self.qp, &mut self.plan.plan);
        self.commit(tick, first_ticks, com);
        Ok(self.replan_info(first_ticks, com, report, relaxed))
    }

    /// Solves the QP built; if it is infeasible and holds CoM reachability rows, builds and
    /// solves it again without them ([`crate::lmpc::Lmpc::build_relaxed`]). The fast path's
    /// infeasible verdict is taken as it is there (no fallback solve to confirm it: that costs
    /// milliseconds and allocates). Returns the report and whether the rows were dropped.
    fn solve_relaxing_reachability(
        &mut self,
        tick: u64,
        first_ticks: u64,
        com: LipmState,
        solver: &mut dyn QpSolver,
    ) -> Result<(SolveReport, bool), QpError> {
        if !self.lmpc.has_reachability() {
            return Ok((self.qp.solve(solver)?, false));
        }
        match self.qp.solve_or_infeasible(solver) {
            Err(QpError::Infeasible { .. }) => {
                self.build_qp(tick, first_ticks, com, false);
                Ok((self.qp.solve(solver)?, true))
            }
            outcome => Ok((outcome?, false)),
        }
    }

    /// The samples of the horizon (the first at the next sample boundary after `tick`) and the
    /// gait over them; returns the ticks from `tick` to the first sample.
    fn preview_gait(&mut self, tick: u64) -> u64 {
        let per = self.ticks.per_sample;
        let first_tick = (tick / per + 1) * per;
        let buf = &mut self.buffers;
        buf.sample_ticks.clear();
        buf.sample_ticks
            .extend((0..self.horizon as u64).map(|k| first_tick + k * per));
        self.gait.preview(&buf.sample_ticks, &mut buf.gait);
        first_tick - tick
    }

    /// The height profile of chapter 3 over the horizon, fixed before the QP: its
    /// redirection instants from the gait (3.16), and the time-variant LIPM (3.5) whose CoP
    /// rows take its ratio `c^z / (c̈^z + g)` at the replan instant and at each sample. Nothing
    /// under the flat profile (chapter 2's matrices serve as they are).
    fn preview_height(&mut self, tick: u64, first_ticks: u64) {
        let buf = &mut self.buffers;
        let Some(ltv) = buf.ltv_model.as_mut() else {
            return;
        };
        let last = *buf.sample_ticks.last().unwrap_or(&tick);
        self.gait.lifts_until(last, &mut buf.lifts);
        let phase = match self.gait.phase() {
            SupportPhase::Standing => StepPhase::Standing {
                start_lift_tick: None,
            },
            SupportPhase::Starting { lift_tick, .. } => StepPhase::Standing {
                start_lift_tick: Some(lift_tick),
            },
            SupportPhase::Double { lift_tick, .. } => StepPhase::Double { lift_tick },
            SupportPhase::Single {
                lift_tick,
                land_tick,
                ..
            } => StepPhase::Single {
                lift_tick,
                land_tick,
                final_step: self.gait.swinging_final_step(),
            },
        };
        buf.height.set(
            &self.ticks.support_ticks(),
            (phase, self.final_touchdown),
            &buf.lifts,
        );
        buf.ratios.clear();
        buf.ratios.push(buf.height.at(tick).cop_ratio_s2());
        buf.sample_heights_m.clear();
        for &t in &buf.sample_ticks {
            let z = buf.height.at(t);
            buf.ratios.push(z.cop_ratio_s2());
            buf.sample_heights_m.push(z.position_m);
        }
        ltv.copy_from(&self.models[(first_ticks - 1) as usize]);
        ltv.set_cop_ratios(&buf.ratios);
    }

    /// Which steps are fixed: the landing of a swing too close to touchdown.
    fn freeze_landing(&mut self, tick: u64) {
        let swinging = self.swinging_foot();
        let buf = &mut self.buffers;
        let steps = buf.gait.steps.len();
        buf.frozen.clear();
        buf.frozen.resize(steps, None);
        buf.frozen_yaw.clear();
        buf.frozen_yaw.resize(steps, None);
        buf.landing_frozen = false;
        if let (Some(first), Some(target)) = (buf.gait.steps.first(), self.landing_target) {
            let in_air = swinging == Some(first.foot);
            if in_air && first.land_tick.saturating_sub(tick) <= self.freeze_ticks {
                buf.frozen[0] = Some(target.position_m);
                buf.frozen_yaw[0] = Some(target.yaw_rad);
                buf.landing_frozen = true;
            }
        }
    }

    /// Trunk and step yaws before the QP, into `buffers.orientation`.
    fn preview_orientations(&mut self, tick: u64, command: TrunkVelocity) {
        let dt = self.tick_s;
        let rel_s = |t: u64| t.saturating_sub(tick) as f64 * dt;
        let elapsed = tick.saturating_sub(self.trunk_tick) as f64 * dt;
        let swinging = self.swinging_foot();
        let buf = &mut self.buffers;
        let preview = &buf.gait;
        let horizon_end_s = rel_s(*buf.sample_ticks.last().unwrap_or(&tick));
        let step_period_s = self.ticks.step_period() as f64 * dt;
        let double_support_s = self.ticks.double_support as f64 * dt;
        buf.timings.clear();
        buf.timings
            .extend(preview.steps.iter().enumerate().map(|(j, s)| StepTiming {
                foot: s.foot,
                land_s: rel_s(s.land_tick),
                // It stands through the next step and the double support that ends it.
                ground_end_s: if s.aligned_stop {
                    horizon_end_s.max(rel_s(s.land_tick))
                } else {
                    rel_s(s.land_tick) + step_period_s + double_support_s
                },
                swing_s: s.land_tick.saturating_sub(s.lift_tick) as f64 * dt,
                aligned_stop: s.aligned_stop,
                frozen_yaw_rad: buf.frozen_yaw[j],
            }));
        let (support_foot, support_end_s) = match preview.steps.first() {
            Some(s) => (s.foot.other(), rel_s(s.land_tick) + double_support_s),
            None => (Foot::Left, horizon_end_s),
        };
        let swing_yaw = match (swinging, self.swing) {
            (Some(_), Some(sw)) => {
                let (yaw_rad, rate_rad_s, acc_rad_s2) =
                    sw.yaw.eval(tick.saturating_sub(sw.start_tick) as f64 * dt);
                Some(SwingYaw {
                    yaw_rad,
                    rate_rad_s,
                    acc_rad_s2,
                })
            }
            _ => None,
        };
        let wz = if preview.steps.is_empty() {
            0.0
        } else {
            command.wz_rad_s
        };
        orientation::preview(
            &OrientationInput {
                trunk_yaw_rad: self.trunk.yaw_at(elapsed),
                trunk_rate_rad_s: self.trunk.rate_at(elapsed),
                trunk_acc_rad_s2: self.trunk.acc_at(elapsed),
                support: (
                    support_foot,
                    self.feet[support_foot.index()].yaw_rad,
                    support_end_s,
                ),
                other_yaw_rad: self.feet[support_foot.other().index()].yaw_rad,
                swing_yaw,
                command_wz_rad_s: wz,
                steps: &buf.timings,
            },
            &self.limits,
            &mut buf.orientation,
        );
    }

    /// The reference CoM velocity at each sample (2.26): the footstep plan's where it
    /// gives one, else the command, given in the trunk frame, rotated by the previewed trunk
    /// yaw.
    fn set_velocity_reference(&mut self, first_ticks: u64, command: TrunkVelocity) {
        let model = &self.models[(first_ticks - 1) as usize];
        let mut velocity_ref = std::mem::take(&mut self.buffers.velocity_ref);
        velocity_ref.clear();
        velocity_ref.extend((0..self.horizon).map(|k| {
            self.plan_velocity(self.buffers.sample_ticks[k])
                .unwrap_or_else(|| {
                    let yaw = self
                        .buffers
                        .orientation
                        .trunk
                        .yaw_at(model.sample_time_s(k));
                    rotate(Vec2::new(command.vx_m_s, command.vy_m_s), yaw)
                })
        }));
        self.buffers.velocity_ref = velocity_ref;
    }

    /// The LMPC's QP from `com` at `tick`, into `self.qp`; `reachability`: with the CoM reachability rows (3.8)-(3.9) of a robot that has them.
    pub(super) fn build_qp(
        &mut self,
        tick: u64,
        first_ticks: u64,
        com: LipmState,
        reachability: bool,
    ) {
        let dt = self.tick_s;
        let swing = match (self.swinging_foot(), self.swing) {
            (Some(_), Some(sw)) => {
                let s = sw.sample(tick, dt, self.swing_height_m);
                let t = tick.saturating_sub(sw.start_tick) as f64 * dt;
                Some(SwingInAir {
                    position_m: Vec2::new(s.position_m[0], s.position_m[1]),
                    velocity_m_s: Vec2::new(s.velocity_m_s[0], s.velocity_m_s[1]),
                    acceleration_m_s2: Vec2::new(sw.x.eval(t).2, sw.y.eval(t).2),
                    time_to_land_s: sw.land_tick.saturating_sub(tick) as f64 * dt,
                })
            }
            _ => None,
        };
        let buf = &self.buffers;
        let terminal_com_z = buf
            .ltv_model
            .as_ref()
            .zip(buf.sample_ticks.last())
            .map(|(_, &last)| buf.height.at(last));
        let input = LmpcInput {
            model: buf
                .ltv_model
                .as_ref()
                .unwrap_or(&self.models[(first_ticks - 1) as usize]),
            state_x: com.x,
            state_y: com.y,
            gait: &buf.gait,
            sample_ticks: &buf.sample_ticks,
            left: self.feet[0],
            right: self.feet[1],
            step_yaws_rad: &buf.orientation.step_yaws_rad,
            frozen_steps: &buf.frozen,
            velocity_ref: &buf.velocity_ref,
            weights: self.weights,
            swing,
            final_stance: self.planned_final_stance(),
            terminal_com_z,
            sample_com_heights_m: &buf.sample_heights_m,
        };
        if reachability {
            self.lmpc.build(&input, &mut self.qp);
        } else {
            self.lmpc.build_relaxed(&input, &mut self.qp);
        }
    }

    /// After a solved QP: the trunk profile, the landing target and the swing re-aimed at it
    /// (unless frozen), and the plan in force started from `com`.
    fn commit(&mut self, tick: u64, first_ticks: u64, com: LipmState) {
        let dt = self.tick_s;
        let swinging = self.swinging_foot();
        let buf = &self.buffers;
        self.trunk = buf.orientation.trunk;
        self.trunk_tick = tick;
        if let (Some(first), Some(pose)) = (buf.gait.steps.first(), self.plan.plan.steps.first()) {
            self.landing_target = Some(*pose);
            if swinging == Some(first.foot)
                && !buf.landing_frozen
                && let Some(sw) = self.swing
            {
                self.swing = Some(sw.reaim(
                    tick,
                    (pose.position_m.x, pose.position_m.y, pose.yaw_rad),
                    dt,
                ));
            }
        }
        self.plan
            .start(tick, first_ticks, self.ticks.per_sample, dt, com);
        self.plan.first_landing = buf.gait.steps.first().map(|s| (s.foot, s.land_tick));
        if self.ltv {
            // The height profile this plan was made for is the one in force now.
            std::mem::swap(&mut self.plan.height, &mut self.buffers.height);
        }
    }

    /// What the replan from `com` produced.
    fn replan_info(
        &self,
        first_ticks: u64,
        com: LipmState,
        report: SolveReport,
        reachability_relaxed: bool,
    ) -> ReplanInfo {
        let end = self.plan.boundaries[self.plan.boundaries.len() - 1];
        let span = self.model(first_ticks).sample_time_s(self.horizon - 1);
        ReplanInfo {
            horizon_mean_velocity_m_s: Vec2::new(
                (end.x[0] - com.x[0]) / span,
                (end.y[0] - com.y[0]) / span,
            ),
            iterations: report.iterations,
            fell_back: report.fell_back,
            rate_limited: self.buffers.orientation.rate_limited,
            reachability_relaxed,
        }
    }

    /// The LIPM preview whose first interval lasts `first_ticks` ticks.
    fn model(&self, first_ticks: u64) -> &LipmPreview {
        &self.models[(first_ticks - 1) as usize]
    }
}
