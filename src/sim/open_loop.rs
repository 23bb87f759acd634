//! The multi-body robot following the LMPC's plan open loop (the controller's own plan as its
//! feedback, no daemon, so no command limits; the command stepped in or ramped as the daemon
//! ramps it, [`OpenLoopWalk`]): the planned CoP of the LMPC's model
//! against the CoP the multi-body robot realizes ([`ReferenceFollower`]) along a walk at a
//! given speed, the references the legs cannot realize, and the speed the plan reaches. A
//! robot with `[toes]` lifts its heels by the toe law (3.10) ([`ToeFlexion`]). The
//! measurement of App. C's claim (`tests/physics/multibody_walk.rs`,
//! `examples/cop_error_vs_speed.rs`) and of the polyhedra's (`tests/physics/reachability.rs`).

use nalgebra::Vector3;

use crate::controller::{TrunkVelocity, WalkingController, initial_configuration};
use crate::fake_robot::{SupportGeometry, ToeFlexion, TrackedReference};
use crate::geometry::{Vec2, rotate};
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
    let mut raised = with_step_reach(file, RAISED_STEP_M);
    raised.com_height_m = RAISED_COM_HEIGHT_M;
    raised
}

/// `file` with its step polygon's x scaled so that it reaches `reach_m` forward and backward.
pub fn with_step_reach(file: &RobotFile, reach_m: f64) -> RobotFile {
    let mut scaled = file.clone();
    let reach = file
        .step_polygon
        .x_m
        .iter()
        .fold(0.0, |m: f64, x| m.max(x.abs()));
    for x in scaled.step_polygon.x_m.iter_mut() {
        *x = (*x * reach_m / reach).clamp(-reach_m, reach_m);
    }
    scaled
}

/// The walk asked of the LMPC: stand [`STAND_S`], walk [`WALK_S`] at `vx_m_s`, stop and stand
/// [`STOP_S`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenLoopWalk {
    /// The forward speed commanded, m/s.
    pub vx_m_s: f64,
    /// How fast the command moves to the speed and back to 0, m/s^2, at each replan (the
    /// daemon's `command_limits.linear_acceleration_m_s2`); `None`: stepped in and out.
    pub ramp_m_s2: Option<f64>,
}

impl OpenLoopWalk {
    /// `vx_m_s` stepped in at [`STAND_S`] and out at the stop.
    pub fn stepped(vx_m_s: f64) -> OpenLoopWalk {
        OpenLoopWalk {
            vx_m_s,
            ramp_m_s2: None,
        }
    }

    /// `vx_m_s` ramped in and out as the daemon ramps `robot`'s commands.
    pub fn ramped(robot: &Robot, vx_m_s: f64) -> OpenLoopWalk {
        OpenLoopWalk {
            vx_m_s,
            ramp_m_s2: Some(robot.command_limits.linear_acceleration_m_s2),
        }
    }

    /// The command in force `since_s` after the last one, `previous_m_s`, aiming at
    /// `target_m_s`.
    fn next_m_s(&self, previous_m_s: f64, target_m_s: f64, since_s: f64) -> f64 {
        match self.ramp_m_s2 {
            None => target_m_s,
            Some(a) => {
                let step = a * since_s;
                previous_m_s + (target_m_s - previous_m_s).clamp(-step, step)
            }
        }
    }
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
    /// reference (the stance sole, or both soles' hull; no safety margin; the toe plate in
    /// place of the sole of a foot whose heel is lifted), from the walk command on, metres:
    /// the CoP the ground must exert for the robot to move as planned.
    pub min_sole_margin_m: f64,
    /// Ticks whose realized CoP is outside the real support polygon (by more than
    /// [`crate::support::COP_TOLERANCE_M`]).
    pub outside_soles_ticks: usize,
    /// The first unrealizable reference: its time, seconds, and why.
    pub first_unrealizable: Option<(f64, String)>,
    /// The planned CoM's mean forward speed over the last half of the walk (before the stop),
    /// m/s: the speed the plan reaches.
    pub walking_speed_m_s: f64,
    /// The largest toe angle of the walk, radians (a robot with `[toes]`, whose heels the
    /// plant lifts by (3.10), [`ToeFlexion`]; 0 without).
    pub max_toe_rad: f64,
    /// Ticks with a stance heel lifted (single support, the CoP past the toe joint).
    pub toe_ticks: usize,
    /// The largest difference of the stance toe angle to (3.12), `K (z^x - p_T^x)` of the
    /// planned CoP, over the single-support ticks with the CoP more than [`TOE_LAW_BAND_M`]
    /// past the toe joint (and short of the largest angle), radians: the compliant toe's lag
    /// ([`ToeFlexion`]).
    pub toe_law_error_rad: f64,
    /// The ticks `toe_law_error_rad` is taken over.
    pub toe_law_ticks: usize,
}

/// How far past the toe joint the CoP must be for [`OpenLoopCopGap::toe_law_error_rad`],
/// metres: away from the kink of (3.10) that the compliant toe rounds off.
pub const TOE_LAW_BAND_M: f64 = 0.01;

/// `robot`'s LMPC (its `model`) plans `walk` from its own plan, with the active-set solver;
/// the multi-body robot `model`, starting in `half_sitting_rad`, follows each tick's
/// reference. Errors are QP failures.
pub fn open_loop_cop_gap(
    robot: &Robot,
    model: &MultiBody,
    half_sitting_rad: &[f64],
    walk: OpenLoopWalk,
) -> Result<OpenLoopCopGap, String> {
    let vx_m_s = walk.vx_m_s;
    let (com0, left0, right0) = initial_configuration(robot);
    let mut ctrl = WalkingController::new(robot, robot.weights, com0, left0, right0);
    let (variables, rows) = crate::lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let dt = robot.timing.control_period_s;
    let mut follower =
        ReferenceFollower::new(model, half_sitting_rad, dt, WaistIteration::default());
    let sample_s = dt * ctrl.ticks_per_sample() as f64;
    let mut command = TrunkVelocity::default();
    let ticks_of = |s: f64| (s / dt).round() as u64;
    let (stand_ticks, walk_end) = (ticks_of(STAND_S), ticks_of(STAND_S + WALK_S));
    let ticks = ticks_of(STAND_S + WALK_S + STOP_S);
    let speed_from = ticks_of(STAND_S + WALK_S / 2.0);
    let mut com_x_m = [0.0; 2];
    let mut planned = Vec::with_capacity(ticks as usize);
    let mut supports = Vec::with_capacity(ticks as usize);
    let mut geometry = SupportGeometry::new(robot);
    let mut toes = ToeFlexion::of_robot(robot);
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
            let target_m_s = if (stand_ticks..walk_end).contains(&tick) {
                vx_m_s
            } else {
                0.0
            };
            command.vx_m_s = walk.next_m_s(command.vx_m_s, target_m_s, sample_s);
            ctrl.replan(tick, com, command, solver.as_mut())
                .map_err(|e| format!("{vx_m_s} m/s, tick {tick}: QP: {e}"))?;
        }
        let r = ctrl.reference(tick);
        if tick == speed_from || tick == walk_end {
            com_x_m[usize::from(tick == walk_end)] = r.com.x[0];
        }
        planned.push(r.cop_m);
        let tracked = TrackedReference::from(&r);
        let toe_rad = toes.as_mut().map_or([0.0; 2], |t| t.push(&tracked));
        let lifted = toes.as_ref().map_or([false; 2], ToeFlexion::heels_lifted);
        let feet = [tracked.left.pose, tracked.right.pose];
        supports.push((tracked.support, feet, lifted));
        let reference = WholeBodyReference {
            com_m: Vector3::new(r.com.x[0], r.com.y[0], robot.com_height_m),
            waist_yaw_rad: r.trunk_yaw_rad,
            soles: [r.left.sole_frame(), r.right.sole_frame()],
            toe_rad,
            in_contact: tracked.support.in_contact(),
        };
        gap.max_toe_rad = gap
            .max_toe_rad
            .max(reference.toe_rad[0].max(reference.toe_rad[1]));
        if let Some(stance) = tracked.support.stance() {
            let toe_rad = reference.toe_rad[stance.index()];
            gap.toe_ticks += usize::from(toe_rad > 0.0);
            let pose = tracked.foot_pose(stance);
            let cop_x_m = rotate(tracked.cop_m - pose.position_m, -pose.yaw_rad).x;
            if let Some(t) = robot.toes.filter(|t| {
                cop_x_m > t.joint_x_m + TOE_LAW_BAND_M
                    && t.linear_angle_rad(cop_x_m) < t.max_angle_rad
            }) {
                let error_rad = (toe_rad - t.linear_angle_rad(cop_x_m)).abs();
                gap.toe_law_error_rad = gap.toe_law_error_rad.max(error_rad);
                gap.toe_law_ticks += 1;
            }
        }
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
            let (support, feet, lifted) = supports[tick as usize - 1];
            let cop = Vec2::new(cop[0], cop[1]);
            let margin_m = geometry.standing_margin_m(support, feet, lifted, cop);
            gap.min_sole_margin_m = gap.min_sole_margin_m.min(margin_m);
            if margin_m < -COP_TOLERANCE_M {
                gap.outside_soles_ticks += 1;
            }
        }
    }
    let rms = |s: [f64; 2], n: usize| s.map(|v| (v / n.max(1) as f64).sqrt());
    gap.standing_rms_m = rms(standing, n_standing);
    gap.walking_rms_m = rms(gap.walking_rms_m, gap.ticks);
    gap.walking_speed_m_s = (com_x_m[1] - com_x_m[0]) / (WALK_S / 2.0);
    Ok(gap)
}
