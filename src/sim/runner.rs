//! The simulation loop: one iteration per control tick on a simulated clock. Per tick it
//! applies the scenario's pushes to the plant, advances the gait, replans at every MPC sample
//! from the plant's state, interpolates the reference, records a row, and integrates the plant
//! under the reference jerk. Only the QP time is read from the wall clock, for `solve_us`.
//!
//! The run stops early when the robot falls: once the capture point of the plant leaves the
//! one-step capture region of its feet (the criterion of the fake robot,
//! [`crate::fake_robot`]), no step can stop it and the pendulum diverges exponentially, so the
//! rows after it would say nothing. The CoP rows at the samples alone never make the QP
//! infeasible (the jerks can put the CoP anywhere at the samples), so a fall need not show as
//! a QP failure.

use std::time::Instant;

use crate::controller::{Reference, TrunkVelocity, WalkingController, initial_configuration};
use crate::fake_robot::{CAPTURE_TOLERANCE_M, SupportGeometry, TrackedSupport};
use crate::gait::SupportPhase;
use crate::geometry::{ConvexPolygon, Pose2, Vec2};
use nalgebra::DVector;

use crate::qp::{QpError, QpProblem, QpSolver, SolveReport};
use crate::robot::{CostWeights, Foot, Robot};
use crate::support::SupportPolygon;

use super::plant::LipmPlant;
use super::record::{
    FootstepRecord, HorizonMean, PlannedFootholdRecord, SupportLabel, TrajectoryRow,
};
use super::scenario::Scenario;
use super::steering::{record_goal_part, steer, unrecord_refused};

/// Everything a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// One row per control tick.
    pub rows: Vec<TrajectoryRow>,
    /// Foot placements, the two initial feet first.
    pub footsteps: Vec<FootstepRecord>,
    /// The footholds of every footstep plan taken (a goal's too, each part of it).
    pub planned_footholds: Vec<PlannedFootholdRecord>,
    /// Plans and goals refused, with the time and the reason (naming the entry).
    pub steering_rejections: Vec<(f64, String)>,
    /// Mean velocity over the horizon of each replan.
    pub horizon_means: Vec<HorizonMean>,
    /// Replans whose QP failed, with the time and the reason.
    pub qp_failures: Vec<(f64, String)>,
    /// QP time of every successful replan, microseconds.
    pub solve_us: Vec<f64>,
    /// The first planned footstep of every successful replan: (time, position), world frame.
    pub planned_first_step: Vec<(f64, Vec2)>,
    /// Replans the primary solver could not solve and its fallback did.
    pub fallbacks: usize,
    /// Replans whose QP with the CoM reachability rows was infeasible and that were made
    /// without them ([`crate::controller::ReplanInfo::reachability_relaxed`]).
    pub reachability_relaxed: usize,
    /// Smallest signed distance of the CoP to the shrunk support polygon over the MPC samples
    /// (negative outside), metres.
    pub min_cop_margin_m: f64,
    /// Smallest signed distance of the plant's capture point to the one-step capture region
    /// over the rows (negative outside: fallen), metres.
    pub min_capture_margin_m: f64,
    /// When the robot fell (the run stops at that row), seconds.
    pub fell_at_s: Option<f64>,
    /// Weights used.
    pub weights: CostWeights,
}

impl SimResult {
    /// The result of a run of `ticks` ticks before its first tick: the two initial feet as
    /// its first footsteps, nothing else recorded yet.
    pub(super) fn starting(ticks: u64, [left, right]: [&Pose2; 2], weights: CostWeights) -> Self {
        Self {
            rows: Vec::with_capacity(ticks as usize + 1),
            footsteps: vec![
                footstep(0, Foot::Left, 0.0, left),
                footstep(1, Foot::Right, 0.0, right),
            ],
            planned_footholds: Vec::new(),
            steering_rejections: Vec::new(),
            horizon_means: Vec::new(),
            qp_failures: Vec::new(),
            solve_us: Vec::new(),
            planned_first_step: Vec::new(),
            fallbacks: 0,
            reachability_relaxed: 0,
            min_cop_margin_m: f64::INFINITY,
            min_capture_margin_m: f64::INFINITY,
            fell_at_s: None,
            weights,
        }
    }
}

/// A solver wrapper recording the wall time of each solve.
pub(super) struct Timed<'a> {
    /// The solver timed.
    pub(super) inner: &'a mut dyn QpSolver,
    /// Wall time of the last solve, microseconds.
    pub(super) last_us: f64,
}

impl QpSolver for Timed<'_> {
    fn solve(&mut self, qp: &QpProblem, x: &mut DVector<f64>) -> Result<SolveReport, QpError> {
        let start = Instant::now();
        let out = self.inner.solve(qp, x);
        self.last_us = start.elapsed().as_secs_f64() * 1e6;
        out
    }

    fn solve_or_infeasible(
        &mut self,
        qp: &QpProblem,
        x: &mut DVector<f64>,
    ) -> Result<SolveReport, QpError> {
        let start = Instant::now();
        let out = self.inner.solve_or_infeasible(qp, x);
        self.last_us = start.elapsed().as_secs_f64() * 1e6;
        out
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }
}

/// Runs `scenario` on `robot`; `progress` is called once per simulated second with the
/// simulated time and the duration.
pub fn run(
    scenario: &Scenario,
    robot: &Robot,
    solver: &mut dyn QpSolver,
    progress: &mut dyn FnMut(f64, f64),
) -> SimResult {
    let weights = scenario.weights.apply(robot.weights);
    let mut robot = robot.clone();
    if let Some(n) = scenario.horizon_samples {
        robot.timing.horizon_samples = n;
    }
    let robot = &robot;
    let (com0, left0, right0) = initial_configuration(robot);
    let mut ctrl = WalkingController::new(robot, weights, com0, left0, right0);
    let mut plant = LipmPlant::new(com0);
    let mut timed = Timed {
        inner: solver,
        last_us: 0.0,
    };
    let dt = robot.timing.control_period_s;
    let total_ticks = (scenario.duration_s / dt).round() as u64;
    let per_sample = ctrl.ticks_per_sample();
    let ticks_per_second = (1.0 / dt).round() as u64;
    let mut cop_support = SupportPolygon::of_soles(robot, robot.cop_margin_m);

    let mut result = SimResult::starting(total_ticks, [&left0, &right0], weights);
    let mut geometry = SupportGeometry::new(robot);
    let mut recorded_first = None;
    let mut steered = false;
    let mut steered_before = false;
    for tick in 0..=total_ticks {
        let t_s = tick as f64 * dt;
        plant.push(scenario.pushes_at(tick, dt));
        let before = [ctrl.foot_pose(Foot::Left), ctrl.foot_pose(Foot::Right)];
        let touchdown = ctrl.advance(tick);
        if let Some(td) = touchdown {
            let index = result.footsteps.len();
            result
                .footsteps
                .push(footstep(index, td.foot, t_s, &td.pose));
        }
        for entry in scenario.steering_at(tick, dt) {
            steered_before = steered;
            steered = steer(&mut ctrl, tick, t_s, entry, &mut result).unwrap_or(steered);
            recorded_first = ctrl.footstep_plan().map(|(_, first)| first);
        }
        // A plan or goal taken zeroes the velocity command until the next command entry.
        let command = if steered {
            TrunkVelocity::default()
        } else {
            scenario.command_at(t_s)
        };
        let mut solve_us = None;
        if scenario.replan_every_tick || tick % per_sample == 0 {
            match ctrl.replan(tick, plant.state(), command, &mut timed) {
                Ok(info) => {
                    solve_us = Some(timed.last_us);
                    result.solve_us.push(timed.last_us);
                    if let Some(first) = ctrl.planned_steps().first() {
                        result.planned_first_step.push((t_s, first.position_m));
                    }
                    result.fallbacks += usize::from(info.fell_back);
                    result.reachability_relaxed += usize::from(info.reachability_relaxed);
                    result.horizon_means.push(HorizonMean {
                        t_s,
                        vel_m_s: [
                            info.horizon_mean_velocity_m_s.x,
                            info.horizon_mean_velocity_m_s.y,
                        ],
                    });
                }
                Err(e) => result.qp_failures.push((t_s, e.to_string())),
            }
            if let Some(why) = ctrl.take_plan_rejection() {
                unrecord_refused(t_s, &why.to_string(), &mut result);
                steered = steered_before;
            }
            record_goal_part(&ctrl, t_s, &mut recorded_first, &mut result);
        }
        let reference = ctrl.reference(tick);
        let state = plant.state();
        // The CoP of the LMPC's model (2.39) or (3.28) with the feet where the reference has
        // them.
        let cop = ctrl.model_cop(tick, &state);
        if tick % per_sample == 0 {
            let landed_support = touchdown.map(|td| td.foot.other());
            let region = sample_region(&mut cop_support, &reference, landed_support, &before);
            result.min_cop_margin_m = result.min_cop_margin_m.min(region.signed_distance(cop));
        }
        result.rows.push(TrajectoryRow::new(
            t_s,
            (&state, cop, &reference.com_z),
            [&reference.left, &reference.right],
            reference.trunk_yaw_rad,
            label(reference.phase),
            command,
            solve_us,
        ));
        // omega = sqrt(g/h) (2.6), at the profile's height and vertical acceleration (3.5).
        let omega = reference.com_z.omega2_s2().sqrt();
        let capture = Vec2::new(
            state.x[0] + state.x[1] / omega,
            state.y[0] + state.y[1] / omega,
        );
        let support = match reference.phase {
            SupportPhase::Single { support, .. } => TrackedSupport::single(support),
            _ => TrackedSupport::Double,
        };
        let feet = [reference.left.pose, reference.right.pose];
        let capture_margin_m = geometry.capture_margin_m(support, feet, capture);
        result.min_capture_margin_m = result.min_capture_margin_m.min(capture_margin_m);
        if capture_margin_m < -CAPTURE_TOLERANCE_M {
            result.fell_at_s = Some(t_s);
            break;
        }
        plant.step(reference.jerk_m_s3, dt);
        if tick % ticks_per_second == 0 {
            progress(t_s, scenario.duration_s);
        }
    }
    result
}

/// The constraint polygon of an MPC sample (2.5.1) in `support` (the shrunk soles): the sole
/// of the support foot in single support (at a touchdown tick, of the foot that carried the
/// step, at its pose before), the hull of both soles when standing.
fn sample_region<'a>(
    support: &'a mut SupportPolygon,
    reference: &Reference,
    landed_support: Option<Foot>,
    poses_before: &[Pose2; 2],
) -> &'a ConvexPolygon {
    if landed_support.is_some() {
        return support.set(landed_support, poses_before);
    }
    let feet = [reference.left.pose, reference.right.pose];
    match reference.phase {
        SupportPhase::Single { support: foot, .. } | SupportPhase::Double { support: foot, .. } => {
            support.set(Some(foot), &feet)
        }
        SupportPhase::Standing | SupportPhase::Starting { .. } => support.set(None, &feet),
    }
}

/// The record of `foot` landing at `pose` at `t_s`, the `index`-th placement of the run.
pub(super) fn footstep(index: usize, foot: Foot, t_s: f64, pose: &Pose2) -> FootstepRecord {
    FootstepRecord {
        index,
        foot,
        t_touchdown_s: t_s,
        x_m: pose.position_m.x,
        y_m: pose.position_m.y,
        yaw_rad: pose.yaw_rad,
    }
}

fn label(phase: SupportPhase) -> SupportLabel {
    match phase {
        SupportPhase::Single { support, .. } => SupportLabel::single(support),
        _ => SupportLabel::Double,
    }
}
