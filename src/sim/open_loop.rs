//! The multi-body robot following the LMPC's plan open loop (the controller's own plan as its
//! feedback, no daemon, so no command limits and no ramp): the planned CoP of the LMPC's model
//! against the CoP the multi-body robot realizes ([`ReferenceFollower`]) along a walk at a
//! given speed. The measurement of App. C's claim (`tests/physics/multibody_walk.rs`,
//! `examples/cop_error_vs_speed.rs`).

use nalgebra::Vector3;

use crate::controller::{TrunkVelocity, WalkingController, initial_configuration};
use crate::fake_robot::{SupportGeometry, TrackedReference};
use crate::geometry::Vec2;
use crate::multibody::{MultiBody, ReferenceFollower, WaistIteration, WholeBodyReference};
use crate::qp::SolverKind;
use crate::robot::{Robot, RobotFile};
use crate::support::COP_TOLERANCE_M;

/// Stand this long before the walk, seconds.
pub const STAND_S: f64 = 1.0;
/// Walk this long, seconds.
pub const WALK_S: f64 = 8.0;
/// Stand this long after the walk, seconds.
pub const STOP_S: f64 = 4.0;

/// The CoM height of [`raised_limits`], metres (the robot file accepts 10 % below the URDF's
/// half-sitting CoM height, 0.808 m for HRP-2).
pub const RAISED_COM_HEIGHT_M: f64 = 0.74;
/// The longest step of [`raised_limits`], forward and backward, metres.
pub const RAISED_STEP_M: f64 = 0.5;

/// `file`'s robot with the limits that keep the shipped HRP-2 below 0.3 m/s raised, so that
/// walks up to 0.6 m/s can be asked of it: the CoM lowered to [`RAISED_COM_HEIGHT_M`] (the
/// knees bend more, and the legs, which cannot follow beyond 0.28 m/s at 0.814 m, reach
/// further) and the step polygon's x scaled to reach [`RAISED_STEP_M`] (0.28 m, 0.35 m/s, as
/// shipped).
pub fn raised_limits(file: &RobotFile) -> RobotFile {
    let mut raised = file.clone();
    raised.com_height_m = RAISED_COM_HEIGHT_M;
    let reach = file
        .step_polygon
        .x_m
        .iter()
        .fold(0.0, |m: f64, x| m.max(x.abs()));
    for x in raised.step_polygon.x_m.iter_mut() {
        *x = (*x * RAISED_STEP_M / reach).clamp(-RAISED_STEP_M, RAISED_STEP_M);
    }
    raised
}

/// Realized minus planned CoP of an open-loop walk, metres.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OpenLoopCopGap {
    /// RMS (x, y) while standing (the first [`STAND_S`]).
    pub standing_rms_m: [f64; 2],
    /// RMS (x, y) from the walk command to the end.
    pub walking_rms_m: [f64; 2],
    /// Largest magnitude (x, y) from the walk command to the end.
    pub walking_max_m: [f64; 2],
    /// Ticks whose reference the legs could not realize (out of reach, a joint limit): they
    /// and the two ticks whose differences span them are left out of the figures.
    pub unrealizable_ticks: usize,
    /// Ticks in the figures.
    pub ticks: usize,
    /// Smallest signed distance of the realized CoP to the real support polygon of the
    /// reference (the stance sole, or both soles' hull; no safety margin), from the walk
    /// command on, metres: the CoP the ground must exert for the robot to move as planned.
    pub min_sole_margin_m: f64,
    /// Ticks whose realized CoP is outside the real support polygon (by more than
    /// [`crate::support::COP_TOLERANCE_M`]).
    pub outside_soles_ticks: usize,
    /// The first unrealizable reference: its time, seconds, and why.
    pub first_unrealizable: Option<(f64, String)>,
}

/// `robot`'s LMPC (its `model`) plans a walk at `vx_m_s` (stand [`STAND_S`], walk [`WALK_S`],
/// stop and stand [`STOP_S`]) from its own plan, with the active-set solver; the multi-body
/// robot `model`, starting in `half_sitting_rad`, follows each tick's reference. Errors are
/// QP failures.
pub fn open_loop_cop_gap(
    robot: &Robot,
    model: &MultiBody,
    half_sitting_rad: &[f64],
    vx_m_s: f64,
) -> Result<OpenLoopCopGap, String> {
    let (com0, left0, right0) = initial_configuration(robot);
    let mut ctrl = WalkingController::new(robot, robot.weights, com0, left0, right0);
    let (variables, rows) = crate::lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let dt = robot.timing.control_period_s;
    let mut follower =
        ReferenceFollower::new(model, half_sitting_rad, dt, WaistIteration::default());
    let walk = TrunkVelocity {
        vx_m_s,
        ..TrunkVelocity::default()
    };
    let ticks_of = |s: f64| (s / dt).round() as u64;
    let (stand_ticks, walk_end) = (ticks_of(STAND_S), ticks_of(STAND_S + WALK_S));
    let ticks = ticks_of(STAND_S + WALK_S + STOP_S);
    let mut planned = Vec::with_capacity(ticks as usize);
    let mut supports = Vec::with_capacity(ticks as usize);
    let mut geometry = SupportGeometry::new(robot);
    let mut gap = OpenLoopCopGap {
        min_sole_margin_m: f64::INFINITY,
        ..OpenLoopCopGap::default()
    };
    let (mut standing, mut n_standing) = ([0.0f64; 2], 0usize);
    // Outputs left to skip: their differences span an unrealizable tick.
    let mut skip = 0;
    for tick in 0..ticks {
        ctrl.advance(tick);
        if tick % ctrl.ticks_per_sample() == 0 {
            let com = ctrl.reference(tick).com;
            let command = if (stand_ticks..walk_end).contains(&tick) {
                walk
            } else {
                TrunkVelocity::default()
            };
            ctrl.replan(tick, com, command, solver.as_mut())
                .map_err(|e| format!("{vx_m_s} m/s, tick {tick}: QP: {e}"))?;
        }
        let r = ctrl.reference(tick);
        planned.push(r.cop_m);
        let tracked = TrackedReference::from(&r);
        supports.push((tracked.support, [tracked.left.pose, tracked.right.pose]));
        let reference = WholeBodyReference {
            com_m: Vector3::new(r.com.x[0], r.com.y[0], robot.com_height_m),
            waist_yaw_rad: r.trunk_yaw_rad,
            soles: [r.left.sole_frame(), r.right.sole_frame()],
            toe_rad: [0.0; 2],
        };
        let followed = match follower.push(model, &reference) {
            Ok(f) => f,
            Err(e) => {
                gap.unrealizable_ticks += 1;
                gap.first_unrealizable
                    .get_or_insert_with(|| (tick as f64 * dt, e.to_string()));
                skip = 2;
                continue;
            }
        };
        let Some(followed) = followed else { continue };
        if skip > 0 {
            skip -= 1;
            continue;
        }
        // The follower answers for the tick before.
        let plan = planned[tick as usize - 1];
        let Some(cop) = followed.realized_cop_m else {
            continue;
        };
        let d = [cop[0] - plan.x, cop[1] - plan.y];
        if tick <= stand_ticks {
            for (sum, d) in standing.iter_mut().zip(d) {
                *sum += d * d;
            }
            n_standing += 1;
        } else {
            for (k, d) in d.into_iter().enumerate() {
                gap.walking_rms_m[k] += d * d;
                gap.walking_max_m[k] = gap.walking_max_m[k].max(d.abs());
            }
            gap.ticks += 1;
            let (support, feet) = supports[tick as usize - 1];
            let margin_m = geometry.support_margin_m(support, feet, Vec2::new(cop[0], cop[1]));
            gap.min_sole_margin_m = gap.min_sole_margin_m.min(margin_m);
            if margin_m < -COP_TOLERANCE_M {
                gap.outside_soles_ticks += 1;
            }
        }
    }
    let rms = |s: [f64; 2], n: usize| s.map(|v| (v / n.max(1) as f64).sqrt());
    gap.standing_rms_m = rms(standing, n_standing);
    gap.walking_rms_m = rms(gap.walking_rms_m, gap.ticks);
    Ok(gap)
}
