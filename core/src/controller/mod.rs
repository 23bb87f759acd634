//! The receding-horizon walking controller: a pure state machine over control ticks. At a
//! replan it previews the gait and the orientations, builds and solves the LMPC from the given
//! CoM state, and re-aims the swing foot; at every tick it interpolates the plan (CoM from the
//! jerks, CoP from (2.39), feet from their polynomials). It never reads a clock: the caller
//! passes the tick.
//!
//! After [`WalkingController::new`], a tick (`advance`, `replan`, `reference`) allocates
//! nothing: every buffer of a replan is sized at construction from the horizon and
//! [`crate::lmpc::qp_size_bounds`], and rewritten in place (`tests/alloc/controller_alloc.rs`).
//!
//! Files: this one holds the controller and its per-tick interpolation; `replan.rs` the steps
//! of one replan; `footsteps.rs` the footstep plan in force (2.1.2); `plan.rs` the plan in force and the replan buffers; `sway.rs` the CoM
//! positions referenced over the last step (the past half of the window of the mean velocity,
//! (2.67)); `types.rs` the value types of its interface.

mod footsteps;
mod plan;
mod replan;
mod stop;
mod sway;
#[cfg(test)]
mod three_mass_tests;
mod types;
#[cfg(test)]
mod vertical_tests;

pub use footsteps::NextFreeStep;
pub use types::{
    COMMAND_EPSILON, FootState, LipmState, PlannedStep, Reference, ReplanInfo, Touchdown,
    TrunkVelocity,
};

use crate::footstep_plan::PlanLimits;
use crate::gait::{Gait, GaitEvent, GaitTicks, SupportPhase};
use crate::geometry::{Pose2, Vec2};
use crate::goal::{GOAL_FEET_MARGIN_M, GoalLimits};
use crate::lmpc::{self, Lmpc, LmpcQp};
use crate::model::{GRAVITY_M_S2, LipmPreview, cop, cop_with_ratio, hold_cop, integrate};
use crate::orientation::{OrientationLimits, TrunkYawProfile};
use crate::robot::{CostWeights, Foot, Robot};
use crate::support::SupportPolygon;
use crate::swing::SwingTrajectory;
use crate::three_mass::CopModel;
use crate::vertical::{self, HeightPlan, VerticalState};

use footsteps::{GoalInForce, PlanInForce, Rollback};
use plan::{ActivePlan, ReplanBuffers};
use sway::ComHistory;

/// The initial standing configuration of `robot`: feet at `(0, +-d/2)`, CoM above its
/// half-sitting position, at rest.
pub fn initial_configuration(robot: &Robot) -> (LipmState, Pose2, Pose2) {
    let l = robot.half_sitting_foot_m(Foot::Left);
    let r = robot.half_sitting_foot_m(Foot::Right);
    let com = LipmState::at_rest(robot.half_sitting_com_m[0], robot.half_sitting_com_m[1]);
    (com, Pose2::new(l.x, l.y, 0.0), Pose2::new(r.x, r.y, 0.0))
}

/// The walking controller.
#[derive(Debug, Clone)]
pub struct WalkingController {
    lmpc: Lmpc,
    weights: CostWeights,
    models: Vec<LipmPreview>,
    gait: Gait,
    ticks: GaitTicks,
    tick_s: f64,
    horizon: usize,
    com_height_m: f64,
    /// The CoP model of the LMPC (the reference CoP is its CoP).
    cop_model: CopModel,
    swing_height_m: f64,
    freeze_ticks: u64,
    limits: OrientationLimits,
    feet: [Pose2; 2],
    swing: Option<SwingTrajectory>,
    landing_target: Option<Pose2>,
    trunk: TrunkYawProfile,
    trunk_tick: u64,
    plan: ActivePlan,
    initial_com: LipmState,
    buffers: ReplanBuffers,
    /// The referenced CoM positions of the last step (the past half of the sway window).
    history: ComHistory,
    /// The QP of the last replan, and its solution.
    qp: LmpcQp,
    /// The footstep plan in force, if any.
    footsteps: Option<PlanInForce>,
    /// The goal in force, if the plan in force leads to one.
    goal: Option<GoalInForce>,
    /// What a footstep plan is checked against, and a goal's plan bounded by.
    goal_limits: GoalLimits,
    /// Footsteps landed since construction.
    landings: u64,
    /// What a plan taken since the last replan replaced.
    rollback: Option<Rollback>,
    /// A plan refused at its first replan, until read.
    late_rejection: Option<crate::footstep_plan::PlanRejection>,
    /// The touchdown count when the next part of a goal's way was last refused.
    goal_part_refused_at: Option<u64>,
    /// True under a height profile that is not flat (chapter 3): the LIPM is time-variant
    /// (3.5) and the reference carries the profile's vertical motion.
    ltv: bool,
    /// The tick of the last final touchdown of a stop (the height profile settles after it).
    final_touchdown: Option<u64>,
    /// The soles shrunk by the CoP margin: where a stop may stand (`stop.rs`).
    standing_soles: SupportPolygon,
    /// Stops that took one step more to catch the CoM (`stop.rs`).
    stops_extended: u64,
}

impl WalkingController {
    /// A controller standing on `left` and `right` with the CoM in `com`.
    pub fn new(
        robot: &Robot,
        weights: CostWeights,
        com: LipmState,
        left: Pose2,
        right: Pose2,
    ) -> Self {
        let timing = &robot.timing;
        let ticks = GaitTicks::from_timing(timing);
        let tick_s = timing.control_period_s;
        let models: Vec<LipmPreview> = (1..=ticks.per_sample)
            .map(|first| {
                LipmPreview::new(
                    robot.model.cop_height_m(robot.com_height_m),
                    timing.sample_period_s,
                    timing.horizon_samples,
                    first as f64 * tick_s,
                )
            })
            .collect();
        let trunk_yaw = 0.5 * (left.yaw_rad + right.yaw_rad);
        let horizon = timing.horizon_samples;
        let steps = lmpc::max_previewed_steps(robot, horizon);
        let lmpc = Lmpc::new(robot);
        let goal_limits = GoalLimits {
            plan: PlanLimits::of(robot),
            command: robot.command_limits,
            feet_distance_m: lmpc.stop_feet_distance_m() + GOAL_FEET_MARGIN_M,
            step_period_s: ticks.step_period() as f64 * tick_s,
        };
        let qp = LmpcQp::with_capacity(&lmpc, horizon, lmpc::qp_size_bounds(robot, horizon), steps);
        // Chapter 3's height profile: its redirection instants over the horizon, and the
        // time-variant LIPM when it is not flat (point mass only, `check_vertical_model`).
        let ltv = !robot.vertical.is_flat(robot.com_height_m) && robot.model == CopModel::PointMass;
        let knots = vertical::max_knots(&ticks.support_ticks(), horizon as u64 * ticks.per_sample);
        let height = || HeightPlan::with_capacity(robot.vertical, tick_s, knots);
        let ltv_model = ltv.then(|| models[0].clone());
        Self {
            lmpc,
            weights,
            models,
            gait: Gait::standing(ticks),
            ticks,
            tick_s,
            horizon,
            com_height_m: robot.com_height_m,
            cop_model: robot.model,
            swing_height_m: robot.swing_height_m,
            freeze_ticks: (timing.footstep_freeze_s / tick_s).round() as u64,
            limits: OrientationLimits {
                hip_yaw: robot.hip_yaw,
                feet_angle: robot.feet_angle(),
                step_period_s: ticks.step_period() as f64 * tick_s,
                min_ramp_s: timing.sample_period_s,
            },
            feet: [left, right],
            swing: None,
            landing_target: None,
            trunk: TrunkYawProfile::constant(trunk_yaw, 0.0),
            trunk_tick: 0,
            plan: ActivePlan::with_capacity(horizon, steps, height()),
            initial_com: com,
            buffers: ReplanBuffers::with_capacity(horizon, steps, (height(), knots), ltv_model),
            history: ComHistory::new(ticks.step_period() as usize + 1),
            qp,
            footsteps: None,
            goal: None,
            goal_limits,
            landings: 0,
            rollback: None,
            late_rejection: None,
            goal_part_refused_at: None,
            ltv,
            final_touchdown: None,
            standing_soles: SupportPolygon::of_soles(robot, robot.cop_margin_m),
            stops_extended: 0,
        }
    }

    /// Puts the controller back to standing on `left` and `right` with the CoM in `com`, as
    /// [`Self::new`] would, without allocating: no step, no plan (the plan in force is
    /// dropped, and so is a footstep plan; [`Self::planned_com`] is `com` until the next
    /// successful replan). The daemon's guard uses it to leave its fault once the robot
    /// stands again.
    pub fn reset_standing(&mut self, com: LipmState, left: Pose2, right: Pose2) {
        self.gait = Gait::standing(self.ticks);
        self.feet = [left, right];
        self.swing = None;
        self.landing_target = None;
        self.trunk = TrunkYawProfile::constant(0.5 * (left.yaw_rad + right.yaw_rad), 0.0);
        self.trunk_tick = 0;
        self.plan.valid = false;
        self.plan.first_landing = None;
        self.plan.height.clear();
        self.final_touchdown = None;
        self.initial_com = com;
        self.history.clear();
        self.footsteps = None;
        self.goal = None;
        self.rollback = None;
    }

    /// Ticks per MPC sample.
    pub fn ticks_per_sample(&self) -> u64 {
        self.ticks.per_sample
    }

    /// The footsteps of the active plan with their feet and touchdown times counted from
    /// `tick` (control period `tick_s`), soonest first: the plan's first footstep lands at the
    /// touchdown the plan was made for, the next ones alternate feet at the gait's step
    /// period.
    pub fn planned_footsteps(
        &self,
        tick: u64,
        tick_s: f64,
    ) -> impl Iterator<Item = PlannedStep> + '_ {
        let steps: &[Pose2] = match (self.gait.phase(), self.plan.first_landing) {
            (SupportPhase::Standing, _) | (_, None) => &[],
            _ => self.planned_steps(),
        };
        let (first_foot, first_land) = self.plan.first_landing.unwrap_or((Foot::Left, tick));
        let period = self.ticks.step_period().max(1);
        // Steps of a plan older than the last touchdown (a replan failed or was not due) have
        // partly landed already: those are left out.
        let landed = self.steps_landed_since_plan(tick);
        steps
            .iter()
            .enumerate()
            .skip(landed)
            .map(move |(j, pose)| PlannedStep {
                foot: if j % 2 == 0 {
                    first_foot
                } else {
                    first_foot.other()
                },
                pose: *pose,
                touchdown_in_s: (first_land + j as u64 * period).saturating_sub(tick) as f64
                    * tick_s,
            })
    }

    /// The support phase after the last [`Self::advance`].
    pub fn phase(&self) -> SupportPhase {
        self.gait.phase()
    }

    /// Stops that took one step more because their final step would have stood with the
    /// capture point outside the feet (see `controller/stop.rs`), since construction.
    pub fn stops_extended(&self) -> u64 {
        self.stops_extended
    }

    /// The footsteps of the plan in force (world frame), in time order: the landings of the
    /// last successful replan. Empty before the first one.
    pub fn planned_steps(&self) -> &[Pose2] {
        &self.plan.plan.steps
    }

    /// Pose of `foot` on the ground (its lift-off pose while it swings).
    pub fn foot_pose(&self, foot: Foot) -> Pose2 {
        self.feet[foot.index()]
    }

    /// Advances the gait to `tick` (call once per tick, in order, before `replan` and
    /// `reference` of that tick). Returns the touchdown that happened at this tick, if any.
    pub fn advance(&mut self, tick: u64) -> Option<Touchdown> {
        self.record_com(tick);
        self.advance_gait(tick)
    }

    /// Records the CoM the plan in force references at `tick` (and at the ticks skipped
    /// since the last call, the last step of them at most).
    fn record_com(&mut self, tick: u64) {
        let keep = self.half_sway_ticks() + 1;
        let from = self
            .history
            .next_tick()
            .unwrap_or(tick)
            .max(tick.saturating_sub(keep));
        for t in from..=tick {
            let (com, _) = self.plan_state(t);
            self.history.record(t, Vec2::new(com.x[0], com.y[0]));
        }
    }

    fn advance_gait(&mut self, tick: u64) -> Option<Touchdown> {
        match self.gait.advance(tick)? {
            GaitEvent::Lift { foot } => {
                let from = self.feet[foot.index()];
                // Without a replan since the last touchdown, the plan in force (shifted in
                // time) still says where this step lands.
                let stale_target = self
                    .plan
                    .plan
                    .steps
                    .get(self.steps_landed_since_plan(tick))
                    .filter(|_| self.plan.valid);
                let target = self
                    .landing_target
                    .or(stale_target.copied())
                    .unwrap_or(from);
                self.landing_target = Some(target);
                let (lift_tick, land_tick) = match self.gait.phase() {
                    SupportPhase::Single {
                        lift_tick,
                        land_tick,
                        ..
                    } => (lift_tick, land_tick),
                    _ => (tick, tick + self.ticks.single_support),
                };
                self.swing = Some(SwingTrajectory::lift(
                    lift_tick,
                    land_tick,
                    (from.position_m.x, from.position_m.y, from.yaw_rad),
                    (target.position_m.x, target.position_m.y, target.yaw_rad),
                    self.tick_s,
                ));
                None
            }
            GaitEvent::Land { foot, final_step } => {
                let pose = self
                    .landing_target
                    .take()
                    .unwrap_or(self.feet[foot.index()]);
                self.feet[foot.index()] = pose;
                self.swing = None;
                self.landings += 1;
                if final_step {
                    self.final_touchdown = Some(tick);
                }
                Some(Touchdown {
                    foot,
                    pose,
                    final_step,
                })
            }
        }
    }

    /// How many footsteps of the plan in force have landed by `tick` (more than 0 only when
    /// the plan is older than a touchdown: a replan failed or was not due).
    fn steps_landed_since_plan(&self, tick: u64) -> usize {
        match self.plan.first_landing {
            Some((_, first_land)) if tick >= first_land => {
                ((tick - first_land) / self.ticks.step_period().max(1) + 1) as usize
            }
            _ => 0,
        }
    }

    /// The foot currently in the air, if any.
    fn swinging_foot(&self) -> Option<Foot> {
        match self.gait.phase() {
            SupportPhase::Single { support, .. } => Some(support.other()),
            _ => None,
        }
    }

    /// The CoM state the plan in force predicts at `tick` (the initial state before the first
    /// plan): the model state of the daemon's `feedback = "model"`.
    pub fn planned_com(&self, tick: u64) -> LipmState {
        self.plan_state(tick).0
    }

    /// True when `tick` lies past the horizon of the plan in force (never before the first
    /// plan: the initial standing state needs none).
    pub fn plan_expired(&self, tick: u64) -> bool {
        let p = &self.plan;
        p.valid
            && tick.saturating_sub(p.start_tick)
                > p.first_ticks + (self.horizon as u64 - 1) * self.ticks.per_sample
    }

    /// CoM state and jerk of the plan at `tick`.
    fn plan_state(&self, tick: u64) -> (LipmState, Vec2) {
        let p = &self.plan;
        if !p.valid {
            return (self.initial_com, Vec2::zeros());
        }
        let elapsed = tick.saturating_sub(p.start_tick);
        let per = self.ticks.per_sample;
        // Interval k starts first_ticks + (k - 1) * per ticks after the replan (k >= 1).
        let (k, into) = if elapsed < p.first_ticks {
            (0, elapsed)
        } else {
            let after = elapsed - p.first_ticks;
            (1 + (after / per) as usize, after % per)
        };
        let t_s = |ticks: u64| ticks as f64 * self.tick_s;
        if k >= self.horizon {
            // Past the horizon: the pendulum with the plan's last CoP held, so that the state
            // stays a LIPM state (a long QP outage; the daemon's guard keeps that CoP inside
            // the support polygon).
            let past = elapsed - p.first_ticks - (self.horizon as u64 - 1) * per;
            let end = p.boundaries[self.horizon];
            // Under a height profile, the height whose h/g is the ratio of (3.5) there.
            let h = if self.ltv {
                self.com_z(tick).cop_ratio_s2() * GRAVITY_M_S2
            } else {
                self.com_height_m
            };
            let state = LipmState {
                x: hold_cop(&end.x, h, t_s(past)),
                y: hold_cop(&end.y, h, t_s(past)),
            };
            return (state, Vec2::zeros());
        }
        let jerk = Vec2::new(p.plan.jerk_x[k], p.plan.jerk_y[k]);
        let start = p.boundaries[k];
        let state = LipmState {
            x: integrate(&start.x, jerk.x, t_s(into)),
            y: integrate(&start.y, jerk.y, t_s(into)),
        };
        (state, jerk)
    }

    /// Half the period of the lateral sway: one step, ticks.
    fn half_sway_ticks(&self) -> u64 {
        self.ticks.step_period()
    }

    /// The mean CoM velocity over one sway period centred on `tick`, where the CoM is
    /// `com`: from the position referenced one step before (or the oldest recorded) to the
    /// plan's position one step after (or the end of its horizon)
    /// ([`Reference::mean_velocity_m_s`]).
    fn mean_velocity(&self, tick: u64, com: &LipmState) -> Vec2 {
        let p = &self.plan;
        let here = Vec2::new(com.x[0], com.y[0]);
        let (past_tick, past) = self
            .history
            .at_or_after(tick.saturating_sub(self.half_sway_ticks()))
            .filter(|(t, _)| *t <= tick)
            .unwrap_or((tick, here));
        let mut future_tick = tick;
        if p.valid {
            let end =
                p.start_tick + p.first_ticks + (self.horizon as u64 - 1) * self.ticks.per_sample;
            future_tick = (tick + self.half_sway_ticks()).min(end).max(tick);
        }
        if future_tick == past_tick {
            return Vec2::new(com.x[1], com.y[1]);
        }
        let future = if future_tick == tick {
            here
        } else {
            let (state, _) = self.plan_state(future_tick);
            Vec2::new(state.x[0], state.y[0])
        };
        (future - past) / ((future_tick - past_tick) as f64 * self.tick_s)
    }

    /// The CoP of the LMPC's model for the CoM state `com` at `tick`: (2.39) for the point
    /// mass; for the three masses (3.28) with the feet where the controller moves them at
    /// `tick` (the swing foot's acceleration from its polynomial, [`crate::three_mass`]).
    pub fn model_cop(&self, tick: u64, com: &LipmState) -> Vec2 {
        let h = self.com_height_m;
        if self.ltv {
            // The time-variant LIPM (3.5) with the profile's ratio at `tick`.
            let ratio = self.com_z(tick).cop_ratio_s2();
            return Vec2::new(cop_with_ratio(&com.x, ratio), cop_with_ratio(&com.y, ratio));
        }
        if self.cop_model == CopModel::PointMass {
            return Vec2::new(cop(&com.x, h), cop(&com.y, h));
        }
        let mut feet_acc = [Vec2::zeros(); 2];
        if let (Some(foot), Some(sw)) = (self.swinging_foot(), self.swing) {
            let in_air = tick >= sw.lift_tick && tick <= sw.land_tick;
            let t = tick.saturating_sub(sw.start_tick) as f64 * self.tick_s;
            if in_air {
                feet_acc[foot.index()] = Vec2::new(sw.x.eval(t).2, sw.y.eval(t).2);
            }
        }
        Vec2::new(
            self.cop_model
                .cop(&com.x, h, [feet_acc[0].x, feet_acc[1].x]),
            self.cop_model
                .cop(&com.y, h, [feet_acc[0].y, feet_acc[1].y]),
        )
    }

    /// The vertical state of the CoM at `tick`: the height profile of the plan in force
    /// (chapter 3), chapter 2's constant height at rest under the flat profile.
    pub fn com_z(&self, tick: u64) -> VerticalState {
        if self.ltv {
            self.plan.height.at(tick)
        } else {
            VerticalState::at_rest(self.com_height_m)
        }
    }

    /// The redirection instants of the height profile in force (empty under the flat profile
    /// and before the first plan).
    pub fn height_knots(&self) -> &[vertical::Knot] {
        self.plan.height.knots()
    }

    /// The reference at `tick` (after `advance(tick)` and any `replan` at `tick`).
    pub fn reference(&self, tick: u64) -> Reference {
        let (com, jerk) = self.plan_state(tick);
        let dt = self.tick_s;
        let elapsed = tick.saturating_sub(self.trunk_tick) as f64 * dt;
        let mut feet = [Foot::Left, Foot::Right].map(|f| FootState {
            pose: self.feet[f.index()],
            height_m: 0.0,
            velocity_m_s: Vec2::zeros(),
        });
        if let (Some(foot), Some(sw)) = (self.swinging_foot(), self.swing) {
            let s = sw.sample(tick, dt, self.swing_height_m);
            feet[foot.index()] = FootState {
                pose: Pose2::new(s.position_m[0], s.position_m[1], s.yaw_rad),
                height_m: s.position_m[2],
                velocity_m_s: Vec2::new(s.velocity_m_s[0], s.velocity_m_s[1]),
            };
        }
        Reference {
            cop_m: self.model_cop(tick, &com),
            mean_velocity_m_s: self.mean_velocity(tick, &com),
            com,
            com_z: self.com_z(tick),
            jerk_m_s3: jerk,
            left: feet[0],
            right: feet[1],
            trunk_yaw_rad: self.trunk.yaw_at(elapsed),
            trunk_rate_rad_s: self.trunk.rate_at(elapsed),
            phase: self.gait.phase(),
        }
    }
}
