//! `walkgen sim --plant tracker`: a scenario run through the daemon's pure core
//! ([`DaemonCore`]: its feedback policy, its CoP lead and its guard) closed with the fake
//! robot's plant ([`FakeRobot`]: CoP lag and saturation, stabilizer, sensing delay, noise and
//! filter, the fall criteria), through the wire messages, on a simulated clock. It is the loop
//! of `walkgen daemon` and `walkgen fake-robot` without the processes and the IPC, and the
//! closed loop of the tests.
//!
//! Per tick: the scenario's pushes act on the plant; the core takes the command in force (and
//! the scenario's plans and goals as messages, `sim::steering`) and the
//! robot's newest estimate, replans and publishes its reference (the plan at the end of
//! the tick); a row records the plant's true CoM and realized CoP at the start of the tick with
//! the reference's feet; the plant tracks the reference over the tick and returns its estimate,
//! which the core gets at the next tick. The run stops at the tick the plant falls.
//!
//! With a multi-body body (`--plant multibody`, [`WholeBody`]) the whole robot follows each
//! reference, the CoP its legs add acts on the plant, and the joint trajectory is recorded
//! ([`JointTrajectory`]).

use serde::Serialize;

use crate::controller::initial_configuration;
use crate::daemon::{CoreCounters, CoreSettings, DaemonCore, Feedback, TickInputs};
use crate::fake_robot::{
    FakeRobot, FakeRobotSettings, FakeRobotStats, SupportGeometry, TrackedReference, WholeBody,
};
use crate::geometry::Pose2;
use crate::identify::CopSample;
use crate::msg::{self, WalkingReference};
use crate::qp::QpSolver;
use crate::robot::{Foot, Robot};
use crate::vertical::VerticalState;

use super::joints::JointTrajectory;
use super::record::{SupportLabel, TrajectoryRow};
use super::runner::{SimResult, Timed, footstep};
use super::scenario::{MAX_STATE_VELOCITY_FILTER, MAX_TRACKER_COP_LAG_S, Scenario};
use super::steering::CoreSteering;

/// The daemon side and the robot side of a tracked run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerSetup {
    /// The daemon's core (its weights are the scenario's, its feedback and CoP lead too).
    pub core: CoreSettings,
    /// The plant.
    pub plant: FakeRobotSettings,
}

impl TrackerSetup {
    /// The setup `scenario` asks for on `robot`: its weights, replanning, feedback, the CoP
    /// lead and the velocity filter it undoes (the scenario's `tracker_cop_lag_s` and
    /// `state_velocity_filter`, else the plant's: a daemon configured for its robot) and the
    /// plant of its `[plant]` table; an error names the `[plant]`
    /// key at fault and says why.
    pub fn of(scenario: &Scenario, robot: &Robot) -> Result<Self, String> {
        let plant = scenario
            .plant_settings()
            .map_err(|(key, reason)| format!("key `{key}`: {reason}"))?;
        // The daemon's values taken from the plant must be ones the daemon accepts.
        let lead_s = scenario.tracker_cop_lag_s.unwrap_or(plant.cop_lag_s);
        if lead_s > MAX_TRACKER_COP_LAG_S {
            return Err(format!(
                "key `tracker_cop_lag_s`: the daemon's CoP lead defaults to `plant.cop_lag_s` = {lead_s} s, above the {MAX_TRACKER_COP_LAG_S} s it accepts: set `tracker_cop_lag_s`"
            ));
        }
        let filter = scenario
            .state_velocity_filter
            .unwrap_or(plant.velocity_filter);
        if filter >= MAX_STATE_VELOCITY_FILTER {
            return Err(format!(
                "key `state_velocity_filter`: the filter the daemon undoes defaults to `plant.velocity_filter` = {filter}, not below the {MAX_STATE_VELOCITY_FILTER} it accepts: set `state_velocity_filter`"
            ));
        }
        Ok(Self {
            core: CoreSettings {
                feedback: scenario.feedback,
                replan_every_tick: scenario.replan_every_tick,
                weights: scenario.weights.apply(robot.weights),
                tracker_cop_lag_s: lead_s,
                state_velocity_filter: filter,
                ..CoreSettings::defaults(robot)
            },
            plant,
        })
    }
}

/// How far the plant's CoM was from the reference's: the reference published at a tick (the
/// plan at its end) against the plant's true CoM at the end of that tick, until a fall.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct TrackingError {
    /// Root mean square over the ticks, metres.
    pub rms_m: f64,
    /// Largest, metres.
    pub max_m: f64,
}

/// Everything a tracked run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedRun {
    /// The rows, footsteps, QP failures and times, as in the ideal run. Its
    /// `min_cop_margin_m` is the smallest signed distance of the *realized* CoP to the *real*
    /// support polygon (no safety margin) over every tick, its capture margin and fall the
    /// plant's; it has no horizon means nor planned first steps.
    pub sim: SimResult,
    /// The plant's counters (violations, saturations, the fall and its reason).
    pub plant: FakeRobotStats,
    /// The daemon core's counters (replans, QP failures, guard faults, CoP corrections).
    pub core: CoreCounters,
    /// The daemon's mode at the end (`msg::mode`).
    pub mode: u32,
    /// The daemon's last fault reason (`msg::fault_reason`).
    pub fault_reason: u32,
    /// Reference CoM minus plant CoM.
    pub tracking: TrackingError,
    /// Every published reference had finite values.
    pub references_finite: bool,
    /// The joint trajectory, on the multi-body plant.
    pub joints: Option<JointTrajectory>,
    /// On the multi-body plant, the identification sample of every tick whose gap acted
    /// ([`WholeBody::cop_sample`]; `walkgen identify`, [`crate::identify`]).
    pub cop_samples: Option<Vec<CopSample>>,
}

/// Simulated wake-up of `tick`, ns (the daemon's clock starts away from zero, as a
/// monotonic clock does).
fn stamp_ns(tick: u64, period_s: f64) -> u64 {
    1_000 + (tick as f64 * period_s * 1e9).round() as u64
}

/// Runs `scenario` on `robot` with `setup`, the plant's body the multi-body `whole_body` when
/// given (as `setup.plant.body` asks; [`WholeBody::for_settings`]); `progress` is called once
/// per simulated second.
pub fn run_tracked(
    scenario: &Scenario,
    robot: &Robot,
    setup: &TrackerSetup,
    whole_body: Option<WholeBody>,
    solver: &mut dyn QpSolver,
    progress: &mut dyn FnMut(f64, f64),
) -> TrackedRun {
    run_tracked_observed(
        scenario,
        robot,
        setup,
        whole_body,
        solver,
        progress,
        &mut |_| {},
    )
}

/// One tick of [`run_tracked_observed`], as the core saw it (`walkgen sim --record`).
pub struct TickSeen<'a> {
    /// The tick.
    pub tick: u64,
    /// Its simulated wake-up, ns.
    pub stamp_ns: u64,
    /// The inputs handed to [`DaemonCore::tick`].
    pub inputs: &'a TickInputs,
    /// The core after the tick.
    pub core: &'a DaemonCore,
}

/// [`run_tracked`], calling `observe` after every tick.
pub fn run_tracked_observed(
    scenario: &Scenario,
    robot: &Robot,
    setup: &TrackerSetup,
    whole_body: Option<WholeBody>,
    solver: &mut dyn QpSolver,
    progress: &mut dyn FnMut(f64, f64),
    observe: &mut dyn FnMut(TickSeen),
) -> TrackedRun {
    let mut robot = robot.clone();
    if let Some(n) = scenario.horizon_samples {
        robot.timing.horizon_samples = n;
    }
    let robot = &robot;
    let mut core = DaemonCore::new(robot, setup.core);
    let (com0, left0, right0) = initial_configuration(robot);
    let mut joints = whole_body.as_ref().map(JointTrajectory::of);
    let total_ticks = (scenario.duration_s / robot.timing.control_period_s).round() as u64;
    let mut cop_samples = whole_body
        .as_ref()
        .map(|_| Vec::with_capacity(total_ticks as usize + 1));
    let mut body = FakeRobot::new(robot, setup.plant, com0);
    if let Some(whole_body) = whole_body {
        body = body.with_whole_body(whole_body);
    }
    let mut geometry = SupportGeometry::new(robot);
    let mut timed = Timed {
        inner: solver,
        last_us: 0.0,
    };
    let dt = robot.timing.control_period_s;
    let ticks_per_second = (1.0 / dt).round() as u64;
    let h = robot.com_height_m;
    let mut sim = SimResult::starting(total_ticks, [&left0, &right0], setup.core.weights);
    let mut state = msg::ComState::new(1, stamp_ns(0, dt), msg::COM_STATE_VALID, &com0, h);
    let (mut squared_sum_m2, mut tracked_ticks) = (0.0, 0u64);
    let mut tracking = TrackingError::default();
    let mut references_finite = true;
    let mut previous: Option<WalkingReference> = None;
    let mut steering = CoreSteering::default();
    for tick in 0..=total_ticks {
        let t_s = tick as f64 * dt;
        body.push(scenario.pushes_at(tick, dt));
        let stamp = stamp_ns(tick, dt);
        let (command, flags) = steering.offer(&mut core, scenario, (tick, dt, stamp), &mut sim);
        let mut velocity = msg::VelocityCommand::new(tick + 1, stamp, command);
        velocity.flags |= flags;
        let inputs = TickInputs {
            command: Some(velocity),
            state: (setup.core.feedback == Feedback::Measured).then_some(state),
        };
        let report = core.tick(tick, stamp, &inputs, &mut timed);
        observe(TickSeen {
            tick,
            stamp_ns: stamp,
            inputs: &inputs,
            core: &core,
        });
        steering.settle(&core, t_s, flags != 0, &mut sim);
        if let Some(e) = report.qp_error {
            sim.qp_failures.push((t_s, e.to_string()));
        } else if report.replanned {
            sim.solve_us.push(timed.last_us);
        }
        let reference = *core.reference();
        references_finite &= finite(&reference);
        if let Some(landed) = previous.as_ref().and_then(|p| landed_foot(p, &reference)) {
            let f = foot_of(&reference, landed);
            let pose = Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad);
            let index = sim.footsteps.len();
            sim.footsteps.push(footstep(index, landed, t_s, &pose));
        }
        let tracked = TrackedReference::from(&reference);
        let feet = [tracked.left.pose, tracked.right.pose];
        let cop_m = body.cop_m();
        let solve_us = report.replanned.then_some(timed.last_us);
        let (left, right) = reference.feet();
        // The referenced vertical motion (chapter 3), which the plant's pendulum follows.
        let com_z = tracked.com_z.unwrap_or(VerticalState::at_rest(h));
        sim.rows.push(TrajectoryRow::new(
            t_s,
            (&body.true_state(), cop_m, &com_z),
            [&left, &right],
            reference.trunk_yaw_rad,
            label(&reference),
            command,
            solve_us,
        ));
        let estimate = body.step(&tracked, dt);
        if let (Some(joints), Some(whole_body)) = (joints.as_mut(), body.whole_body()) {
            joints.push(t_s, dt, whole_body);
        }
        if let (Some(samples), Some(sample)) = (
            cop_samples.as_mut(),
            body.whole_body().and_then(WholeBody::cop_sample),
        ) {
            samples.push(sample);
        }
        // The realized CoP over the tick, at its end, in the support the tracker was given.
        let margin_m = geometry.support_margin_m(tracked.support, feet, body.cop_m());
        sim.min_cop_margin_m = sim.min_cop_margin_m.min(margin_m);
        let truth = body.true_state();
        if body.stats().fallen {
            sim.fell_at_s = Some(t_s);
            break;
        }
        let error_m = (reference.com_position_m[0] - truth.x[0])
            .hypot(reference.com_position_m[1] - truth.y[0]);
        squared_sum_m2 += error_m * error_m;
        tracked_ticks += 1;
        tracking.max_m = tracking.max_m.max(error_m);
        state = msg::ComState::new(
            tick + 2,
            stamp_ns(tick + 1, dt),
            msg::COM_STATE_VALID,
            &estimate.com,
            h,
        );
        previous = Some(reference);
        if tick % ticks_per_second.max(1) == 0 {
            progress(t_s, scenario.duration_s);
        }
    }
    if tracked_ticks > 0 {
        tracking.rms_m = (squared_sum_m2 / tracked_ticks as f64).sqrt();
    }
    let plant = body.stats();
    sim.min_capture_margin_m = plant.min_capture_margin_m;
    let counters = core.counters();
    sim.fallbacks = counters.fallbacks as usize;
    sim.reachability_relaxed = counters.reachability_relaxed as usize;
    TrackedRun {
        sim,
        plant,
        core: counters,
        mode: core.mode(),
        fault_reason: core.fault_reason(),
        tracking,
        references_finite,
        joints,
        cop_samples,
    }
}

/// The foot that landed between `before` and `now`: the swing foot of a single support that
/// ended with a new step counted.
fn landed_foot(before: &WalkingReference, now: &WalkingReference) -> Option<Foot> {
    if now.step_index <= before.step_index || before.phase != msg::phase::SINGLE {
        return None;
    }
    msg::convert::foot_from_code(before.support).map(Foot::other)
}

fn foot_of(r: &WalkingReference, foot: Foot) -> &msg::FootReference {
    match foot {
        Foot::Left => &r.left_foot,
        Foot::Right => &r.right_foot,
    }
}

/// Every number of the reference is finite.
fn finite(r: &WalkingReference) -> bool {
    let feet = [&r.left_foot, &r.right_foot];
    r.com_position_m
        .iter()
        .chain(&r.com_velocity_m_s)
        .chain(&r.com_acceleration_m_s2)
        .chain(&r.cop_m)
        .chain(feet.iter().flat_map(|f| f.position_m.iter()))
        .all(|v| v.is_finite())
}

/// The support label of a published reference.
fn label(reference: &WalkingReference) -> SupportLabel {
    match (
        reference.phase,
        msg::convert::foot_from_code(reference.support),
    ) {
        (msg::phase::SINGLE, Some(f)) => SupportLabel::single(f),
        _ => SupportLabel::Double,
    }
}
