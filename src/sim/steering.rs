//! The scenario's plans and goals in a run: taken by the controller directly (the ideal
//! plant) or sent as messages to the daemon's core (the tracker plant), and the record of
//! their footholds ([`PlannedFootholdRecord`], `plans.csv`): when each was taken, and when it
//! stopped being in force before all its footholds had landed.

use crate::controller::{TrunkVelocity, WalkingController};
use crate::daemon::{DaemonCore, PlanCounters};
use crate::msg::{self, plan_rejection};

use super::record::{PlanSource, PlannedFootholdRecord};
use super::runner::SimResult;
use super::scenario::{Scenario, Steering};

/// Applies a scenario's steering entry to the controller at `tick`: a command entry drops a
/// plan or goal in force; a plan or goal is taken, its footholds recorded, or its refusal.
/// Returns whether the velocity command is now zeroed by a plan or goal (`None`: a refusal
/// changed nothing).
pub(super) fn steer(
    ctrl: &mut WalkingController,
    tick: u64,
    t_s: f64,
    entry: Steering,
    result: &mut SimResult,
) -> Option<bool> {
    let (source, taken) = match entry {
        Steering::Command => {
            ctrl.clear_footstep_plan();
            // A plan finishing its stop stays in force until it stands.
            if ctrl.footstep_plan().is_none() {
                drop_plans(t_s, result);
            }
            return Some(false);
        }
        Steering::Plan(i, spec) => (
            PlanSource::Plan(i),
            spec.to_plan(&format!("plan[{i}]"))
                .and_then(|(plan, frame, first)| {
                    ctrl.set_footstep_plan(tick, &plan, frame, first)
                        .map_err(|e| (format!("plan[{i}]"), e.to_string()))
                }),
        ),
        Steering::Goal(i, spec) => (
            PlanSource::Goal(i),
            spec.to_goal(&format!("goal[{i}]"))
                .and_then(|(goal, frame)| {
                    ctrl.set_goal(tick, goal, frame)
                        .map_err(|e| (format!("goal[{i}]"), e.to_string()))
                }),
        ),
    };
    match taken {
        Ok(()) => {
            drop_plans(t_s, result);
            record_plan(ctrl, t_s, source, result);
            Some(true)
        }
        Err((key, why)) => {
            result
                .steering_rejections
                .push((t_s, format!("{key}: {why}")));
            None
        }
    }
}

/// A plan taken at `t_s` and refused at its first replan (`why`): its footholds are
/// forgotten, those it replaced are in force again, and the refusal is recorded under its
/// source.
pub(super) fn unrecord_refused(t_s: f64, why: &str, result: &mut SimResult) {
    let Some(source) = result.planned_footholds.last().map(|f| f.source) else {
        return;
    };
    result
        .planned_footholds
        .retain(|f| !(f.t_taken_s == t_s && f.source == source));
    for f in &mut result.planned_footholds {
        if f.t_dropped_s == Some(t_s) {
            f.t_dropped_s = None;
        }
    }
    result
        .steering_rejections
        .push((t_s, format!("{source}: {why}")));
}

/// Marks the footholds recorded so far as no longer in force from `t_s` (those that had not
/// landed by then).
pub(super) fn drop_plans(t_s: f64, result: &mut SimResult) {
    for f in &mut result.planned_footholds {
        f.t_dropped_s.get_or_insert(t_s);
    }
}

/// After a replan: when the controller planned the next part of the way to a far goal,
/// records it under the goal's source. `recorded_first` is the first footstep of the plan
/// recorded last.
pub(super) fn record_goal_part(
    ctrl: &WalkingController,
    t_s: f64,
    recorded_first: &mut Option<u64>,
    result: &mut SimResult,
) {
    let (Some((_, first)), Some(last)) = (ctrl.footstep_plan(), result.planned_footholds.last())
    else {
        return;
    };
    if ctrl.goal().is_some()
        && matches!(last.source, PlanSource::Goal(_))
        && *recorded_first != Some(first)
    {
        let source = last.source;
        drop_plans(t_s, result);
        record_plan(ctrl, t_s, source, result);
        *recorded_first = Some(first);
    }
}

/// Records the footholds of the plan in force, taken at `t_s` from `source`.
pub(super) fn record_plan(
    ctrl: &WalkingController,
    t_s: f64,
    source: PlanSource,
    result: &mut SimResult,
) {
    let Some((plan, first_step)) = ctrl.footstep_plan() else {
        return;
    };
    result
        .planned_footholds
        .extend(
            plan.footholds()
                .iter()
                .enumerate()
                .map(|(i, f)| PlannedFootholdRecord {
                    t_taken_s: t_s,
                    t_dropped_s: None,
                    source,
                    step: first_step + i as u64,
                    foot: f.foot,
                    x_m: f.pose.position_m.x,
                    y_m: f.pose.position_m.y,
                    yaw_rad: f.pose.yaw_rad,
                }),
        );
}

/// The scenario's steering sent to the daemon's core as messages, as `walkgen teleop
/// --scenario` sends it: a command entry's command carries [`msg::COMMAND_OVERRIDE_PLAN`] at
/// its tick, a plan or goal entry becomes a `walkgen::FootstepPlan` or `walkgen::GoalPose`;
/// the core takes it at the tick and counts it accepted once its first replan solved, or
/// refused.
#[derive(Debug, Default)]
pub(super) struct CoreSteering {
    seq: u64,
    /// A plan or goal taken zeroes the velocity command until the next command entry.
    steered: bool,
    /// The entry sent and not yet accepted or refused, when, and the counters before it.
    waiting: Option<(PlanSource, f64, PlanCounters)>,
    recorded_first: Option<u64>,
}

impl CoreSteering {
    /// Before the core's tick `tick` of period `tick_s` (at `t_s`, stamped `stamp_ns`):
    /// offers the plan and goal entries due to `core`, and returns the velocity command to
    /// send and its flags.
    pub(super) fn offer(
        &mut self,
        core: &mut DaemonCore,
        scenario: &Scenario,
        (tick, tick_s, stamp_ns): (u64, f64, u64),
        result: &mut SimResult,
    ) -> (TrunkVelocity, u32) {
        let t_s = tick as f64 * tick_s;
        let mut flags = 0;
        for entry in scenario.steering_at(tick, tick_s) {
            let before = core.counters().plans;
            self.seq += 1;
            let (source, sent) = match entry {
                Steering::Command => {
                    flags |= msg::COMMAND_OVERRIDE_PLAN;
                    self.steered = false;
                    continue;
                }
                Steering::Plan(i, spec) => (
                    PlanSource::Plan(i),
                    spec.to_plan(&format!("plan[{i}]"))
                        .map(|(plan, frame, first)| {
                            let m = msg::FootstepPlan::new(self.seq, stamp_ns, &plan, frame, first);
                            core.offer_plan(0, &m, stamp_ns);
                        }),
                ),
                Steering::Goal(i, spec) => (
                    PlanSource::Goal(i),
                    spec.to_goal(&format!("goal[{i}]")).map(|(goal, frame)| {
                        let m = msg::GoalPose::new(self.seq, stamp_ns, goal, frame);
                        core.offer_goal(0, &m, stamp_ns);
                    }),
                ),
            };
            match sent {
                Ok(()) => self.waiting = Some((source, t_s, before)),
                Err((key, why)) => result
                    .steering_rejections
                    .push((t_s, format!("{key}: {why}"))),
            }
        }
        let command = if self.steered {
            TrunkVelocity::default()
        } else {
            scenario.command_at(t_s)
        };
        (command, flags)
    }

    /// After the core's tick at `t_s` (`overridden`: its command carried the override):
    /// records a plan or goal accepted (its footholds) or refused (with the core's reason), a
    /// plan dropped by the override, and the next part of a far goal's way.
    pub(super) fn settle(
        &mut self,
        core: &DaemonCore,
        t_s: f64,
        overridden: bool,
        result: &mut SimResult,
    ) {
        let ctrl = core.controller();
        if overridden && ctrl.footstep_plan().is_none() {
            drop_plans(t_s, result);
        }
        if let Some((source, sent_s, before)) = self.waiting {
            let now = core.counters().plans;
            let taken = |c: &PlanCounters| c.plans_accepted + c.goals_accepted;
            let refused = |c: &PlanCounters| c.plans_rejected + c.goals_rejected;
            if taken(&now) > taken(&before) {
                drop_plans(t_s, result);
                record_plan(ctrl, t_s, source, result);
                self.recorded_first = ctrl.footstep_plan().map(|(_, first)| first);
                self.steered = true;
                self.waiting = None;
            } else if refused(&now) > refused(&before) {
                let why = core.plan_rejection();
                let at = why
                    .index
                    .map_or(String::new(), |i| format!(" at foothold {i}"));
                result.steering_rejections.push((
                    sent_s,
                    format!("{source}: {}{at}", plan_rejection::name(why.code)),
                ));
                self.waiting = None;
            }
        }
        record_goal_part(ctrl, t_s, &mut self.recorded_first, result);
    }
}
