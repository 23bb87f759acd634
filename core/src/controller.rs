//! The receding-horizon walking controller: a pure state machine over control ticks. At a
//! replan it previews the gait and the orientations, builds and solves the LMPC from the given
//! CoM state, and re-aims the swing foot; at every tick it interpolates the plan (CoM from the
//! jerks, CoP from (2.39), feet from their polynomials). It never reads a clock: the caller
//! passes the tick.
//!
//! After [`WalkingController::new`], a tick (`advance`, `replan`, `reference`) allocates
//! nothing: every buffer of a replan is sized at construction from the horizon and
//! [`crate::lmpc::qp_size_bounds`], and rewritten in place (`tests/controller_alloc.rs`).

use crate::gait::{Gait, GaitEvent, GaitPreview, GaitTicks, SupportPhase};
use crate::geometry::{Pose2, Vec2, rotate};
use crate::lmpc::{self, Lmpc, LmpcInput, LmpcPlan, LmpcQp, SwingInAir};

use crate::model::{AxisState, LipmPreview, cop, hold_cop, integrate};
use crate::orientation::{
    self, OrientationInput, OrientationLimits, OrientationPreview, StepTiming, SwingYaw,
    TrunkYawProfile,
};
use crate::qp::{QpError, QpSolver};
use crate::robot::{CostWeights, Foot, Robot};
use crate::swing::SwingTrajectory;

/// Command magnitudes below this count as zero (m/s or rad/s).
pub const COMMAND_EPSILON: f64 = 1e-6;

/// A velocity command in the trunk frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    /// Forward speed, m/s.
    pub vx_m_s: f64,
    /// Lateral speed (left positive), m/s.
    pub vy_m_s: f64,
    /// Yaw rate, rad/s.
    pub wz_rad_s: f64,
}

impl VelocityCommand {
    /// True when any component is non-zero.
    pub fn is_walking(&self) -> bool {
        self.vx_m_s.abs() > COMMAND_EPSILON
            || self.vy_m_s.abs() > COMMAND_EPSILON
            || self.wz_rad_s.abs() > COMMAND_EPSILON
    }

    /// The foot to lift first when starting: towards the commanded lateral side, else towards
    /// the commanded turn, else the left foot (as in the scenario of Section 2.3.1, where the
    /// third step begins a single support on the left leg).
    pub fn first_swing(&self) -> Foot {
        if self.vy_m_s < -COMMAND_EPSILON {
            Foot::Right
        } else if self.vy_m_s > COMMAND_EPSILON {
            Foot::Left
        } else if self.wz_rad_s < -COMMAND_EPSILON {
            Foot::Right
        } else {
            Foot::Left
        }
    }
}

/// Horizontal CoM state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComState {
    /// Along x: position, velocity, acceleration.
    pub x: AxisState,
    /// Along y.
    pub y: AxisState,
}

impl ComState {
    /// At rest at `(x, y)`.
    pub fn at_rest(x_m: f64, y_m: f64) -> Self {
        Self {
            x: AxisState::new(x_m, 0.0, 0.0),
            y: AxisState::new(y_m, 0.0, 0.0),
        }
    }
}

/// A foot at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootState {
    /// Ground projection of the ankle and its yaw.
    pub pose: Pose2,
    /// Height above the ground, metres.
    pub height_m: f64,
    /// Horizontal velocity, m/s.
    pub velocity_m_s: Vec2,
}

/// The reference at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Planned CoM state.
    pub com: ComState,
    /// Jerk in force until the next tick, (x, y), m/s^3.
    pub jerk_m_s3: Vec2,
    /// Planned CoP.
    pub cop_m: Vec2,
    /// Left foot.
    pub left: FootState,
    /// Right foot.
    pub right: FootState,
    /// Trunk yaw, radians.
    pub trunk_yaw_rad: f64,
    /// Trunk yaw rate, rad/s.
    pub trunk_rate_rad_s: f64,
    /// Support phase.
    pub phase: SupportPhase,
}

/// What a successful replan produced (its footsteps: [`WalkingController::planned_steps`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplanInfo {
    /// Mean CoM velocity over the horizon (world frame), m/s.
    pub horizon_mean_velocity_m_s: Vec2,
    /// Solver iterations.
    pub iterations: u32,
    /// True when the primary solver failed and its fallback solved this replan.
    pub fell_back: bool,
    /// True when the yaw-rate command had to be reduced to respect the limits.
    pub rate_limited: bool,
}

/// A footstep that touched down at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touchdown {
    /// The foot.
    pub foot: Foot,
    /// Where.
    pub pose: Pose2,
    /// True for the final step of a stop.
    pub final_step: bool,
}

/// A footstep of the plan in force, as [`WalkingController::planned_footsteps`] gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedStep {
    /// The foot that lands.
    pub foot: Foot,
    /// Where it lands.
    pub pose: Pose2,
    /// Time from now to the touchdown, s.
    pub touchdown_in_s: f64,
}

/// The plan in force: the jerks and steps of the last successful replan. Its storage is sized
/// at construction and rewritten by each replan.
#[derive(Debug, Clone)]
struct ActivePlan {
    /// False until the first successful replan.
    valid: bool,
    start_tick: u64,
    first_ticks: u64,
    /// CoM state at the start of each interval and at the end of the horizon (N + 1 states),
    /// integrated once at the replan so that a tick only integrates within its interval.
    boundaries: Vec<ComState>,
    plan: LmpcPlan,
    /// The foot and touchdown tick of the plan's first footstep.
    first_landing: Option<(Foot, u64)>,
}

impl ActivePlan {
    /// No plan yet, with room for `horizon` intervals and `steps` steps.
    fn with_capacity(horizon: usize, steps: usize) -> Self {
        Self {
            valid: false,
            start_tick: 0,
            first_ticks: 0,
            boundaries: Vec::with_capacity(horizon + 1),
            plan: LmpcPlan::with_capacity(horizon, steps),
            first_landing: None,
        }
    }

    /// Starts the plan decoded into `self.plan` at `start_tick` from `com`: integrates its
    /// interval boundaries.
    fn start(
        &mut self,
        start_tick: u64,
        first_ticks: u64,
        per_sample: u64,
        tick_s: f64,
        com: ComState,
    ) {
        self.valid = true;
        self.start_tick = start_tick;
        self.first_ticks = first_ticks;
        self.boundaries.clear();
        self.boundaries.push(com);
        let mut state = com;
        for k in 0..self.plan.jerk_x.len() {
            let len = if k == 0 { first_ticks } else { per_sample } as f64 * tick_s;
            state = ComState {
                x: integrate(&state.x, self.plan.jerk_x[k], len),
                y: integrate(&state.y, self.plan.jerk_y[k], len),
            };
            self.boundaries.push(state);
        }
    }
}

/// The inputs of one replan before the QP, rewritten by each replan (sized at construction).
#[derive(Debug, Clone)]
struct ReplanBuffers {
    /// Absolute tick of each sample (N).
    sample_ticks: Vec<u64>,
    /// The gait over the horizon.
    gait: GaitPreview,
    /// Position of each previewed step that is frozen before touchdown, by step.
    frozen: Vec<Option<Vec2>>,
    /// Yaw of each frozen step, by step.
    frozen_yaw: Vec<Option<f64>>,
    /// Timing of each previewed step, for the orientations.
    timings: Vec<StepTiming>,
    /// Trunk and step yaws.
    orientation: OrientationPreview,
    /// Reference CoM velocity at each sample, world frame (N).
    velocity_ref: Vec<Vec2>,
}

impl ReplanBuffers {
    fn with_capacity(horizon: usize, steps: usize) -> Self {
        Self {
            sample_ticks: Vec::with_capacity(horizon),
            gait: GaitPreview::with_capacity(horizon, steps),
            frozen: Vec::with_capacity(steps),
            frozen_yaw: Vec::with_capacity(steps),
            timings: Vec::with_capacity(steps),
            orientation: OrientationPreview::with_capacity(steps),
            velocity_ref: Vec::with_capacity(horizon),
        }
    }
}

/// The initial standing configuration of `robot`: feet at `(0, +-d/2)`, CoM above its
/// half-sitting position, at rest.
pub fn initial_configuration(robot: &Robot) -> (ComState, Pose2, Pose2) {
    let l = robot.half_sitting_foot_m(Foot::Left);
    let r = robot.half_sitting_foot_m(Foot::Right);
    let com = ComState::at_rest(robot.half_sitting_com_m[0], robot.half_sitting_com_m[1]);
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
    swing_height_m: f64,
    freeze_ticks: u64,
    limits: OrientationLimits,
    feet: [Pose2; 2],
    swing: Option<SwingTrajectory>,
    landing_target: Option<Pose2>,
    trunk: TrunkYawProfile,
    trunk_tick: u64,
    plan: ActivePlan,
    initial_com: ComState,
    buffers: ReplanBuffers,
    /// The QP of the last replan, and its solution.
    qp: LmpcQp,
}

impl WalkingController {
    /// A controller standing on `left` and `right` with the CoM in `com`.
    pub fn new(
        robot: &Robot,
        weights: CostWeights,
        com: ComState,
        left: Pose2,
        right: Pose2,
    ) -> Self {
        let timing = &robot.timing;
        let ticks = GaitTicks::from_timing(timing);
        let tick_s = timing.control_period_s;
        let models = (1..=ticks.per_sample)
            .map(|first| {
                LipmPreview::new(
                    robot.com_height_m,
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
        let qp = LmpcQp::with_capacity(&lmpc, horizon, lmpc::qp_size_bounds(robot, horizon), steps);
        Self {
            lmpc,
            weights,
            models,
            gait: Gait::standing(ticks),
            ticks,
            tick_s,
            horizon,
            com_height_m: robot.com_height_m,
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
            plan: ActivePlan::with_capacity(horizon, steps),
            initial_com: com,
            buffers: ReplanBuffers::with_capacity(horizon, steps),
            qp,
        }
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

    /// Replans at `tick` from the CoM state `com` under `command`. On a QP failure the
    /// previous plan stays in force and the error is returned.
    pub fn replan(
        &mut self,
        tick: u64,
        com: ComState,
        command: VelocityCommand,
        solver: &mut dyn QpSolver,
    ) -> Result<ReplanInfo, QpError> {
        self.gait
            .set_command(tick, command.is_walking(), command.first_swing());
        let per = self.ticks.per_sample;
        let first_tick = (tick / per + 1) * per;
        let first_ticks = first_tick - tick;
        let swinging = self.swinging_foot();
        let buf = &mut self.buffers;
        buf.sample_ticks.clear();
        buf.sample_ticks
            .extend((0..self.horizon as u64).map(|k| first_tick + k * per));
        self.gait.preview(&buf.sample_ticks, &mut buf.gait);
        let preview = &buf.gait;
        let model = &self.models[(first_ticks - 1) as usize];
        let dt = self.tick_s;
        let rel_s = |t: u64| t.saturating_sub(tick) as f64 * dt;

        // Which steps are fixed: the landing of a swing too close to touchdown.
        buf.frozen.clear();
        buf.frozen.resize(preview.steps.len(), None);
        buf.frozen_yaw.clear();
        buf.frozen_yaw.resize(preview.steps.len(), None);
        if let (Some(first), Some(target)) = (preview.steps.first(), self.landing_target) {
            let in_air = swinging == Some(first.foot);
            if in_air && first.land_tick.saturating_sub(tick) <= self.freeze_ticks {
                buf.frozen[0] = Some(target.position_m);
                buf.frozen_yaw[0] = Some(target.yaw_rad);
            }
        }

        // Orientations before the QP.
        let elapsed = tick.saturating_sub(self.trunk_tick) as f64 * dt;
        let trunk_yaw = self.trunk.yaw_at(elapsed);
        let trunk_rate = self.trunk.rate_at(elapsed);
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
                trunk_yaw_rad: trunk_yaw,
                trunk_rate_rad_s: trunk_rate,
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
        let orient = &buf.orientation;

        buf.velocity_ref.clear();
        buf.velocity_ref.extend((0..self.horizon).map(|k| {
            let yaw = orient.trunk.yaw_at(model.sample_time_s(k));
            rotate(Vec2::new(command.vx_m_s, command.vy_m_s), yaw)
        }));
        let swing_in_air = match (swinging, self.swing) {
            (Some(_), Some(sw)) => {
                let s = sw.sample(tick, dt, self.swing_height_m);
                Some(SwingInAir {
                    position_m: Vec2::new(s.position_m[0], s.position_m[1]),
                    time_to_land_s: sw.land_tick.saturating_sub(tick) as f64 * dt,
                })
            }
            _ => None,
        };
        let (left, right) = (self.feet[0], self.feet[1]);
        let input = LmpcInput {
            model,
            state_x: com.x,
            state_y: com.y,
            gait: preview,
            sample_ticks: &buf.sample_ticks,
            left,
            right,
            step_yaws_rad: &orient.step_yaws_rad,
            frozen_steps: &buf.frozen,
            velocity_ref: &buf.velocity_ref,
            weights: self.weights,
            swing: swing_in_air,
        };
        self.lmpc.build(&input, &mut self.qp);
        let report = self.qp.solve(solver)?;
        self.lmpc.decode(&self.qp, &mut self.plan.plan);

        // Commit: trunk profile, landing target, swing re-aim, plan.
        self.trunk = orient.trunk;
        self.trunk_tick = tick;
        if let (Some(first), Some(pose)) = (preview.steps.first(), self.plan.plan.steps.first()) {
            self.landing_target = Some(*pose);
            if swinging == Some(first.foot)
                && buf.frozen[0].is_none()
                && let Some(sw) = self.swing
            {
                self.swing = Some(sw.reaim(
                    tick,
                    (pose.position_m.x, pose.position_m.y, pose.yaw_rad),
                    dt,
                ));
            }
        }
        self.plan.start(tick, first_ticks, per, dt, com);
        self.plan.first_landing = preview.steps.first().map(|s| (s.foot, s.land_tick));
        let end = self.plan.boundaries[self.plan.boundaries.len() - 1];
        let span = model.sample_time_s(self.horizon - 1);
        Ok(ReplanInfo {
            horizon_mean_velocity_m_s: Vec2::new(
                (end.x[0] - com.x[0]) / span,
                (end.y[0] - com.y[0]) / span,
            ),
            iterations: report.iterations,
            fell_back: report.fell_back,
            rate_limited: orient.rate_limited,
        })
    }

    /// The CoM state the plan in force predicts at `tick` (the initial state before the first
    /// plan): the model state of the daemon's `feedback = "model"`.
    pub fn planned_com(&self, tick: u64) -> ComState {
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
    fn plan_state(&self, tick: u64) -> (ComState, Vec2) {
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
            let h = self.com_height_m;
            let state = ComState {
                x: hold_cop(&end.x, h, t_s(past)),
                y: hold_cop(&end.y, h, t_s(past)),
            };
            return (state, Vec2::zeros());
        }
        let jerk = Vec2::new(p.plan.jerk_x[k], p.plan.jerk_y[k]);
        let start = p.boundaries[k];
        let state = ComState {
            x: integrate(&start.x, jerk.x, t_s(into)),
            y: integrate(&start.y, jerk.y, t_s(into)),
        };
        (state, jerk)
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
            cop_m: Vec2::new(
                cop(&com.x, self.com_height_m),
                cop(&com.y, self.com_height_m),
            ),
            com,
            jerk_m_s3: jerk,
            left: feet[0],
            right: feet[1],
            trunk_yaw_rad: self.trunk.yaw_at(elapsed),
            trunk_rate_rad_s: self.trunk.rate_at(elapsed),
            phase: self.gait.phase(),
        }
    }
}
