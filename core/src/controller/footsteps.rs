//! The footstep plan in force (2.1.2): where it starts, how it maps onto the steps a replan
//! previews, and what it asks of the gait, the cost and the trunk.
//!
//! Footsteps are numbered from 1 in the order they land (the reference's `step_index` after
//! a touchdown is the number of the footstep that landed). A plan starts at the next
//! footstep that has not lifted off: a swing in the air keeps the landing it has (it is held
//! there from the plan on, so the plan's first foothold stays checked against it), which
//! keeps every foothold change away from a touchdown. A plan the LMPC cannot walk from the
//! state it is taken in (its first QP is infeasible) is dropped again at that replan, which
//! is redone under the plan before it ([`PlanRejection::Unwalkable`]). Each previewed step the plan
//! covers is fixed at its foothold, position and yaw, in the QP (it stops being a decision
//! variable, as in 2.1.2); the steps beyond the plan stay free. A plan that ends with
//! [`PlanEnd::Stop`] makes its last foothold the final step of a stop, and the double support
//! after it is the hull of the soles where the plan leaves them. Its CoM velocity reference
//! (2.26) at a sample is half the stride of the footstep that lands next (from where that
//! foot stood to its foothold) per step period; its trunk turns towards the mean yaw of the
//! next two planned footholds.

use crate::footstep_plan::{
    Foothold, FootstepPlan, MAX_FOOTHOLDS, PlanEnd, PlanFrame, PlanRejection, wrap_rad,
};
use crate::gait::SupportPhase;
use crate::geometry::{Pose2, Vec2};
use crate::goal::{GoalRejection, stance_between};
use crate::robot::Foot;

use super::{TrunkVelocity, WalkingController};

/// A plan taken by the controller: its footholds in the world frame and the number of the
/// footstep its first foothold is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PlanInForce {
    pub(super) plan: FootstepPlan,
    pub(super) first_step: u64,
}

impl PlanInForce {
    /// The number of its last footstep.
    fn last_step(&self) -> u64 {
        self.first_step + self.plan.footholds().len() as u64 - 1
    }

    /// The foothold of footstep `number`, if the plan covers it.
    fn foothold(&self, number: u64) -> Option<&Foothold> {
        let i = number.checked_sub(self.first_step)?;
        self.plan.footholds().get(i as usize)
    }
}

/// What a plan just taken replaced, restored if the LMPC cannot walk it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rollback {
    footsteps: Option<PlanInForce>,
    goal: Option<GoalInForce>,
    gait: crate::gait::Gait,
    silent: bool,
}

/// A goal taken by the controller: where (world frame), and whether the plan in force
/// reaches it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct GoalInForce {
    pub(super) goal: Pose2,
    pub(super) complete: bool,
}

/// The foot to lift first from standing on `feet` (left, right) towards the stance `goal`:
/// the velocity command's rule ([`TrunkVelocity::first_swing`]) for the way to it.
fn first_towards(feet: &[Pose2; 2], goal: &Pose2) -> Foot {
    let now = stance_between(&feet[0], &feet[1]);
    let way = now.to_local(goal.position_m);
    TrunkVelocity {
        vx_m_s: way.x,
        vy_m_s: way.y,
        wz_rad_s: wrap_rad(goal.yaw_rad - now.yaw_rad),
    }
    .first_swing()
}

/// The next footstep a plan can start at, as [`WalkingController::next_free_step`] gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NextFreeStep {
    /// Its number (footsteps count from 1 in landing order).
    pub number: u64,
    /// The foot that must make it; `None` standing, where a plan chooses the first foot.
    pub foot: Option<Foot>,
}

impl WalkingController {
    /// Takes `plan` at `tick`: its footholds, given in `frame`, become the footsteps from
    /// `first_step` on (`None`: the next footstep that can still change,
    /// [`Self::next_free_step`]). A plan already in force is replaced. On a rejection
    /// nothing changes.
    pub fn set_footstep_plan(
        &mut self,
        _tick: u64,
        plan: &FootstepPlan,
        frame: PlanFrame,
        first_step: Option<u64>,
    ) -> Result<(), PlanRejection> {
        let first = plan.footholds().first().ok_or(PlanRejection::Empty)?;
        let next = self.next_free_step();
        match first_step {
            Some(k) if k < next.number => {
                return Err(PlanRejection::InThePast {
                    first_step: k,
                    next_free: next.number,
                });
            }
            Some(k) if k > next.number => {
                return Err(PlanRejection::Ahead {
                    first_step: k,
                    next_free: next.number,
                });
            }
            _ => {}
        }
        let support_foot = next.foot.unwrap_or(first.foot).other();
        let support = (support_foot, self.support_pose_of_next_step(support_foot));
        let world = match frame {
            PlanFrame::World => *plan,
            PlanFrame::Support => plan.placed_in(&support.1),
        };
        self.goal_limits.plan.check(&world, support, next.foot)?;
        self.keep_for_rollback(false);
        self.footsteps = Some(PlanInForce {
            plan: world,
            first_step: next.number,
        });
        self.goal = None;
        Ok(())
    }

    /// Takes `goal`, a stance to stand on (the midpoint between the feet and their yaw) given
    /// in `frame` ([`PlanFrame::Support`]: relative to the stance between the feet now), at
    /// `tick`: it becomes the footstep plan of [`crate::goal`] from the next footstep that can
    /// still change, replanned as the robot walks when the goal is farther than one plan
    /// holds. On a rejection nothing changes.
    pub fn set_goal(
        &mut self,
        tick: u64,
        goal: Pose2,
        frame: PlanFrame,
    ) -> Result<(), GoalRejection> {
        let feet = self.feet_after_landing();
        let world = match frame {
            PlanFrame::World => goal,
            PlanFrame::Support => {
                let now = stance_between(&feet[0], &feet[1]);
                Pose2 {
                    position_m: now.to_world(goal.position_m),
                    yaw_rad: now.yaw_rad + goal.yaw_rad,
                }
            }
        };
        let first = self
            .next_free_step()
            .foot
            .unwrap_or_else(|| first_towards(&feet, &world));
        let (com, _) = self.plan_state(tick);
        let velocity = self.mean_velocity(tick, &com);
        let to_goal = self.goal_limits.plan(feet, first, world, velocity)?;
        let rollback = self.rollback;
        self.set_footstep_plan(tick, &to_goal.plan, PlanFrame::World, None)
            .map_err(GoalRejection::Plan)?;
        // A goal replanning itself keeps the rollback of the plan before the goal.
        if rollback.is_some() {
            self.rollback = rollback;
        }
        self.goal = Some(GoalInForce {
            goal: world,
            complete: to_goal.complete,
        });
        Ok(())
    }

    /// The goal in force (world frame), if the plan in force leads to one.
    pub fn goal(&self) -> Option<Pose2> {
        self.goal.map(|g| g.goal)
    }

    /// Drops the footstep plan (and goal) in force: the footsteps it fixed are free again
    /// (except a landing frozen before its touchdown), under the velocity command. A plan
    /// that ends standing whose last footstep has lifted off is not dropped but completes:
    /// the CoM is already on its way to rest between the last two footholds, and walking on
    /// from there without the start's double support would leave it behind (the velocity
    /// command then starts a new walk from standing).
    pub fn clear_footstep_plan(&mut self) {
        self.rollback = None;
        let finishing = self.footsteps.is_some_and(|p| {
            p.plan.end == PlanEnd::Stop
                && p.last_step() == self.landings + 1
                && self.swinging_foot().is_some()
        });
        if finishing {
            self.goal = None;
            return;
        }
        self.footsteps = None;
        self.goal = None;
    }

    /// The feet (left, right), the one in the air where it lands.
    fn feet_after_landing(&self) -> [Pose2; 2] {
        let mut feet = self.feet;
        if let (Some(foot), Some(target)) = (self.swinging_foot(), self.landing_target) {
            feet[foot.index()] = target;
        }
        feet
    }

    /// Keeps what a plan taken now replaces, until its first replan says whether the LMPC
    /// can walk it; `silent` for the next part of a goal's way, whose refusal is not
    /// reported (the part in force goes on, and the next touchdown tries again).
    fn keep_for_rollback(&mut self, silent: bool) {
        if self.rollback.is_none() {
            self.rollback = Some(Rollback {
                footsteps: self.footsteps,
                goal: self.goal,
                gait: self.gait,
                silent,
            });
        }
    }

    /// After the first replan under a plan just taken: `solved` keeps it; otherwise the plan
    /// (or goal) before it comes back, the refusal is kept for
    /// [`Self::take_plan_rejection`], and true says the replan is to be redone.
    pub(super) fn settle_new_plan(&mut self, solved: bool) -> bool {
        let Some(before) = self.rollback.take() else {
            return false;
        };
        if solved {
            return false;
        }
        self.footsteps = before.footsteps;
        self.goal = before.goal;
        self.gait = before.gait;
        if before.silent {
            self.goal_part_refused_at = Some(self.landings);
        } else {
            self.late_rejection = Some(PlanRejection::Unwalkable);
        }
        true
    }

    /// A plan (or goal) taken earlier and refused since, at its first replan: the LMPC could
    /// not walk it from the state then ([`PlanRejection::Unwalkable`]). Reading it clears it.
    pub fn take_plan_rejection(&mut self) -> Option<PlanRejection> {
        self.late_rejection.take()
    }

    /// Before a replan: plans the next part of the way to a goal farther than one plan
    /// holds, once fewer than half a plan of its footholds are left to land (at most once
    /// per touchdown: a part refused is tried again after the next one).
    pub(super) fn extend_goal_plan(&mut self, tick: u64) {
        let (Some(goal), Some(p)) = (self.goal, self.footsteps) else {
            return;
        };
        let left = p.last_step().saturating_sub(self.landings) as usize;
        let refused_now = self.goal_part_refused_at == Some(self.landings);
        if goal.complete || left >= MAX_FOOTHOLDS / 2 || refused_now {
            return;
        }
        self.keep_for_rollback(true);
        if self.set_goal(tick, goal.goal, PlanFrame::World).is_err() {
            // Refused before any QP: the part in force goes on.
            self.rollback = None;
            self.goal_part_refused_at = Some(self.landings);
        }
    }

    /// The footstep plan in force (world frame) and the number of its first footstep.
    pub fn footstep_plan(&self) -> Option<(&FootstepPlan, u64)> {
        self.footsteps.as_ref().map(|p| (&p.plan, p.first_step))
    }

    /// Footsteps landed since construction (not reset by [`Self::reset_standing`]).
    pub fn steps_landed(&self) -> u64 {
        self.landings
    }

    /// The next footstep that has not lifted off, where a plan starts.
    pub fn next_free_step(&self) -> NextFreeStep {
        let next = self.landings + 1;
        match self.gait.phase() {
            SupportPhase::Standing => NextFreeStep {
                number: next,
                foot: None,
            },
            SupportPhase::Starting { support, .. } | SupportPhase::Double { support, .. } => {
                NextFreeStep {
                    number: next,
                    foot: Some(support.other()),
                }
            }
            SupportPhase::Single { support, .. } => NextFreeStep {
                number: next + 1,
                foot: Some(support),
            },
        }
    }

    /// Where `support` stands while the next free footstep swings: on the ground, or, when
    /// it is the foot in the air, where it lands.
    fn support_pose_of_next_step(&self, support: Foot) -> Pose2 {
        match (self.swinging_foot(), self.landing_target) {
            (Some(foot), Some(target)) if foot == support => target,
            _ => self.feet[support.index()],
        }
    }

    /// Applies the command at a replan: the plan's walk while it has footholds to land
    /// (ending standing after the last one for [`PlanEnd::Stop`]), else the velocity command.
    pub(super) fn set_gait_command(&mut self, tick: u64, command: TrunkVelocity) {
        if self
            .footsteps
            .is_some_and(|p| p.last_step() <= self.landings)
        {
            // Every foothold has landed: the plan is done.
            self.footsteps = None;
        }
        let Some(p) = self.footsteps else {
            self.gait
                .set_command(tick, command.is_walking(), command.first_swing());
            return;
        };
        let first_foot = p.plan.footholds()[0].foot;
        self.gait.set_command(tick, true, first_foot);
        if p.plan.end == PlanEnd::Stop {
            let left = p.last_step() - self.landings;
            self.gait
                .stop_after_landings(left.min(u32::MAX as u64) as u32);
        }
    }

    /// Fixes each previewed step the plan covers at its foothold (after the freeze of
    /// [`Self::replan`], which it leaves as it is), and holds the landing of a swing in the
    /// air that the plan does not cover where it is.
    pub(super) fn fix_planned_steps(&mut self) {
        let Some(p) = self.footsteps else {
            return;
        };
        let in_air = self.swinging_foot();
        let buf = &mut self.buffers;
        if let (Some(first), Some(target)) = (buf.gait.steps.first(), self.landing_target)
            && in_air == Some(first.foot)
            && p.first_step > self.landings + 1
            && buf.frozen[0].is_none()
        {
            buf.frozen[0] = Some(target.position_m);
            buf.frozen_yaw[0] = Some(target.yaw_rad);
            buf.landing_frozen = true;
        }
        for (j, step) in buf.gait.steps.iter().enumerate() {
            let number = self.landings + 1 + j as u64;
            if buf.frozen[j].is_some() {
                continue;
            }
            if let Some(f) = p.foothold(number).filter(|f| f.foot == step.foot) {
                buf.frozen[j] = Some(f.pose.position_m);
                buf.frozen_yaw[j] = Some(f.pose.yaw_rad);
            }
        }
    }

    /// The feet after the final step of a plan that ends standing, when the horizon reaches
    /// it (left, right).
    pub(super) fn planned_final_stance(&self) -> Option<[Pose2; 2]> {
        let p = self.footsteps.filter(|p| p.plan.end == PlanEnd::Stop)?;
        let last = self.buffers.gait.steps.last()?;
        let reaches_end = self.landings + self.buffers.gait.steps.len() as u64 == p.last_step();
        if !(last.aligned_stop && reaches_end) {
            return None;
        }
        let mut stance = self.feet;
        if let (Some(foot), Some(target)) = (self.swinging_foot(), self.landing_target) {
            stance[foot.index()] = target;
        }
        for f in p.plan.footholds() {
            stance[f.foot.index()] = f.pose;
        }
        Some(stance)
    }

    /// The command a plan steers by: the velocity command with, while planned footholds lie
    /// ahead in the horizon, the trunk yaw rate that turns the trunk to the mean yaw of the
    /// next two by the time the second lands (at least one step period away).
    pub(super) fn plan_steering(&self, tick: u64, command: TrunkVelocity) -> TrunkVelocity {
        if self.footsteps.is_none() {
            return command;
        }
        let buf = &self.buffers;
        let mut planned = buf
            .gait
            .steps
            .iter()
            .zip(&buf.frozen_yaw)
            .filter_map(|(s, yaw)| yaw.map(|y| (s.land_tick, y)));
        let Some((_, first_yaw)) = planned.next() else {
            return command;
        };
        let period_s = self.ticks.step_period() as f64 * self.tick_s;
        let (target, in_s) = match planned.next() {
            Some((land, yaw)) => (
                first_yaw + 0.5 * wrap_rad(yaw - first_yaw),
                (land.saturating_sub(tick) as f64 * self.tick_s).max(period_s),
            ),
            None => (first_yaw, period_s),
        };
        let elapsed_s = tick.saturating_sub(self.trunk_tick) as f64 * self.tick_s;
        TrunkVelocity {
            wz_rad_s: wrap_rad(target - self.trunk.yaw_at(elapsed_s)) / in_s,
            ..command
        }
    }

    /// The plan's CoM velocity reference at a sample of tick `sample_tick` (world frame):
    /// half the stride of the footstep that lands next, per step period; zero after the
    /// final step of a plan that ends standing; `None` where the plan does not say (that
    /// footstep is free), and the command applies.
    pub(super) fn plan_velocity(&self, sample_tick: u64) -> Option<Vec2> {
        let p = self.footsteps?;
        let buf = &self.buffers;
        let steps = &buf.gait.steps;
        let Some(j) = steps.iter().position(|s| s.land_tick >= sample_tick) else {
            return (p.plan.end == PlanEnd::Stop && self.planned_final_stance().is_some())
                .then(Vec2::zeros);
        };
        let landing = buf.frozen[j]?;
        // Where that foot stood: its previous previewed landing, else where it is now.
        let foot = steps[j].foot;
        let start = match steps[..j].iter().rposition(|s| s.foot == foot) {
            Some(i) => buf.frozen[i]?,
            None => self.feet[foot.index()].position_m,
        };
        let period_s = self.ticks.step_period() as f64 * self.tick_s;
        Some((landing - start) / (2.0 * period_s))
    }
}
