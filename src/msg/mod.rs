//! The messages walkgen exchanges over iceoryx2: fixed-size `#[repr(C)]` payloads with a
//! language-neutral type name (`walkgen::...`) and a `version` field first, so that a C++ or
//! Python tracker can map them byte for byte. `docs/messages.md` documents every field and
//! offset; the `const` size asserts below and the layout tests keep the two in step.
//!
//! Conventions: SI units, world frame unless a field says otherwise, stamps in nanoseconds of
//! `CLOCK_MONOTONIC` of the publishing machine, `seq` counting from 1 per publisher (0 = never
//! set). Every struct is plain data: conversion to and from the core types lives in
//! [`convert`].

pub mod convert;

use iceoryx2::prelude::ZeroCopySend;

/// Layout version carried in the first field of every message. A reader must refuse a
/// message whose version it does not know.
pub const MESSAGE_VERSION: u32 = 6;

/// Capacity of [`WalkingReference::footsteps`].
pub const MAX_PLANNED_FOOTSTEPS: usize = 8;

/// Capacity of [`FootstepPlan::footholds`] (the core's
/// [`MAX_FOOTHOLDS`](crate::footstep_plan::MAX_FOOTHOLDS)).
pub const MAX_FOOTHOLDS: usize = crate::footstep_plan::MAX_FOOTHOLDS;

/// A velocity command in the trunk frame (topic `cmd_vel`).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::VelocityCommand")]
#[repr(C)]
pub struct VelocityCommand {
    /// [`MESSAGE_VERSION`].
    pub version: u32,
    /// `COMMAND_*` bits: [`COMMAND_RESET_FAULT`], [`COMMAND_OVERRIDE_PLAN`]; the other bits
    /// are reserved, 0.
    pub flags: u32,
    /// Sequence number of the publisher, from 1.
    pub seq: u64,
    /// When the command was issued, ns of `CLOCK_MONOTONIC`.
    pub stamp_ns: u64,
    /// Forward speed, m/s.
    pub vx_m_s: f64,
    /// Lateral speed (left positive), m/s.
    pub vy_m_s: f64,
    /// Yaw rate (counter-clockwise positive), rad/s.
    pub wz_rad_s: f64,
}
const _: () = assert!(core::mem::size_of::<VelocityCommand>() == 48);

/// [`VelocityCommand::flags`]: leave the guard's [`mode::FAULT`] now: the daemon stands up
/// its controller again on the feet of the frozen reference, the CoM at the newest measured
/// position (the frozen one without a state), at rest. Taken only from a valid command (finite,
/// in sequence); ignored outside the fault. If the state is still unrecoverable the guard
/// faults again at the next tick.
pub const COMMAND_RESET_FAULT: u32 = 1 << 0;
/// [`VelocityCommand::flags`]: this command overrides the footstep plan or goal in force: a
/// valid command (finite, fresh, in sequence) with this bit cancels it and applies at once.
/// A command without it never cancels a plan (an idle teleop or a visual servo does not fight
/// a planner): it is still taken, and applies once a plan ending with
/// [`PLAN_END_CONTINUE`] has ended.
pub const COMMAND_OVERRIDE_PLAN: u32 = 1 << 1;

/// [`ComState::flags`]: the estimate is valid (set by every estimator).
pub const COM_STATE_VALID: u32 = 1 << 0;
/// [`ComState::flags`]: the robot has fallen (set by `walkgen fake-robot`, latched).
pub const COM_STATE_FALLEN: u32 = 1 << 1;

/// The estimated CoM state (topic `com_state`), published by the robot side.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::ComState")]
#[repr(C)]
pub struct ComState {
    /// [`MESSAGE_VERSION`].
    pub version: u32,
    /// Estimator flags: [`COM_STATE_VALID`], [`COM_STATE_FALLEN`].
    pub flags: u32,
    /// Sequence number, from 1.
    pub seq: u64,
    /// The time the state is valid at, ns of `CLOCK_MONOTONIC` (the daemon carries the state
    /// from there to its tick).
    pub stamp_ns: u64,
    /// CoM position (x, y, z), m.
    pub position_m: [f64; 3],
    /// CoM velocity, m/s.
    pub velocity_m_s: [f64; 3],
    /// CoM acceleration, m/s^2.
    pub acceleration_m_s2: [f64; 3],
}
const _: () = assert!(core::mem::size_of::<ComState>() == 96);

/// A foot in a [`WalkingReference`].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::FootReference")]
#[repr(C)]
pub struct FootReference {
    /// Ankle ground projection x, y and height above the ground z, m.
    pub position_m: [f64; 3],
    /// Yaw, rad.
    pub yaw_rad: f64,
    /// Horizontal velocity (x, y) and vertical velocity z, m/s (z is 0 in this version).
    pub velocity_m_s: [f64; 3],
    /// Reserved, 0.
    pub reserved: f64,
}
const _: () = assert!(core::mem::size_of::<FootReference>() == 64);

/// [`PlannedFootstep::foot`] and [`WalkingReference::support`] values.
pub mod foot {
    /// No single foot (double support), only in [`super::WalkingReference::support`].
    pub const BOTH: u32 = 0;
    /// The left foot.
    pub const LEFT: u32 = 1;
    /// The right foot.
    pub const RIGHT: u32 = 2;
}

/// A footstep of the current plan.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::PlannedFootstep")]
#[repr(C)]
pub struct PlannedFootstep {
    /// Landing position x, y, m.
    pub position_m: [f64; 2],
    /// Landing yaw, rad.
    pub yaw_rad: f64,
    /// Time from this reference's stamp to the touchdown, s.
    pub touchdown_in_s: f64,
    /// Which foot lands: [`foot::LEFT`] or [`foot::RIGHT`].
    pub foot: u32,
    /// Reserved, 0.
    pub reserved: u32,
}
const _: () = assert!(core::mem::size_of::<PlannedFootstep>() == 40);

/// [`WalkingReference::phase`] values: the support-phase state machine of (2.5.3).
pub mod phase {
    /// Both feet down, no step planned.
    pub const STANDING: u32 = 0;
    /// Both feet down, the first step is about to start.
    pub const STARTING: u32 = 1;
    /// Single support on [`super::WalkingReference::support`].
    pub const SINGLE: u32 = 2;
    /// Double support between two steps.
    pub const DOUBLE: u32 = 3;
}

/// [`WalkingReference::flags`]: a QP was solved at this tick.
pub const REFERENCE_REPLANNED: u32 = 1 << 0;
/// [`WalkingReference::flags`]: the last replan failed; the previous plan is in force.
pub const REFERENCE_PLAN_STALE: u32 = 1 << 1;
/// [`WalkingReference::flags`]: the QP's initial state came from the internal model, not
/// from a measured [`ComState`].
pub const REFERENCE_FROM_MODEL: u32 = 1 << 2;
/// [`WalkingReference::flags`]: the daemon is bringing the robot to a stop on request
/// (shutdown) and will exit once standing.
pub const REFERENCE_STOPPING: u32 = 1 << 3;
/// [`WalkingReference::flags`]: the replan used the fallback solver.
pub const REFERENCE_FELL_BACK: u32 = 1 << 4;
/// [`WalkingReference::flags`]: no valid command for `daemon.command_timeout_ms`; the robot
/// is brought to a stop until the next valid command.
pub const REFERENCE_COMMAND_TIMEOUT: u32 = 1 << 5;
/// [`WalkingReference::flags`]: no valid CoM state for `daemon.state_timeout_ms`; the robot is
/// brought to a stop until states come back.
pub const REFERENCE_STATE_LOST: u32 = 1 << 6;
/// [`WalkingReference::flags`]: the planned CoP was outside the support polygon; it was
/// projected onto it (and the CoM acceleration recomputed from it) before publishing.
pub const REFERENCE_COP_CORRECTED: u32 = 1 << 7;
/// [`WalkingReference::flags`]: replans have failed for `daemon.qp_fault_stop_ms`; the robot
/// is brought to a stop.
pub const REFERENCE_FAULT_STOP: u32 = 1 << 8;
/// [`WalkingReference::flags`]: the plan in force ended (replans failed for its whole
/// horizon); set on the first frozen reference of the guard's fault that follows
/// ([`REFERENCE_FAULT`], reason [`fault_reason::REPLANS_FAILING`]).
pub const REFERENCE_PLAN_EXPIRED: u32 = 1 << 9;
/// [`WalkingReference::flags`]: the guard's fault ([`mode::FAULT`], reason in
/// [`DaemonStatus::fault_reason`]): the robot can no longer be brought back by walking. The
/// reference is frozen: the last good CoM position with zero velocity and acceleration, the
/// CoP at the CoM's ground projection clamped into the support it names, the feet where they
/// were, no footstep planned. The tracker should hold its posture, damp, and run its own
/// fall handling; it must not try to realize a LIPM state from it.
pub const REFERENCE_FAULT: u32 = 1 << 10;
/// [`WalkingReference::flags`]: this tick's QP with the CoM reachability rows (3.8)-(3.9)
/// was infeasible, and the plan was made without them (`[constraints] com_reachability`).
pub const REFERENCE_REACH_RELAXED: u32 = 1 << 11;

/// The walking reference (topic `reference`), published every control tick. The CoM, CoP,
/// feet and trunk values are the plan at the END of the tick that computed them, one control
/// period after `stamp_ns`: the state the tracker is to reach by the next reference. The
/// support fields describe the phase in force during that period.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::WalkingReference")]
#[repr(C)]
pub struct WalkingReference {
    /// [`MESSAGE_VERSION`].
    pub version: u32,
    /// Plan status: `REFERENCE_*` bits.
    pub flags: u32,
    /// Sequence number, from 1, one per tick published.
    pub seq: u64,
    /// When this reference was computed (the tick's wake-up), ns of `CLOCK_MONOTONIC`.
    pub stamp_ns: u64,
    /// Control tick index since the daemon started (5 ms each); a gap means missed ticks.
    pub tick: u64,
    /// `stamp_ns` of the [`ComState`] this reference was computed from (0: none).
    pub state_stamp_ns: u64,
    /// `seq` of that [`ComState`] (0: none).
    pub state_seq: u64,
    /// Wall time of the QP solve done at this tick, µs (0 when no replan was done).
    pub solve_us: f64,
    /// CoM position (x, y, z), m.
    pub com_position_m: [f64; 3],
    /// CoM velocity, m/s.
    pub com_velocity_m_s: [f64; 3],
    /// CoM acceleration, m/s^2.
    pub com_acceleration_m_s2: [f64; 3],
    /// CoP (ZMP) on the ground, m.
    pub cop_m: [f64; 2],
    /// Trunk yaw, rad.
    pub trunk_yaw_rad: f64,
    /// Trunk yaw rate, rad/s.
    pub trunk_yaw_rate_rad_s: f64,
    /// Left foot.
    pub left_foot: FootReference,
    /// Right foot.
    pub right_foot: FootReference,
    /// Support-phase state: a [`phase`] value.
    pub phase: u32,
    /// The foot carrying the robot: [`foot::LEFT`], [`foot::RIGHT`] or [`foot::BOTH`] in
    /// double support.
    pub support: u32,
    /// Footsteps landed since the daemon started.
    pub step_index: u32,
    /// Valid entries in `footsteps`.
    pub footstep_count: u32,
    /// The next planned footsteps, soonest first.
    pub footsteps: [PlannedFootstep; MAX_PLANNED_FOOTSTEPS],
    /// Mean CoM velocity (x, y) over one period of the lateral sway (two steps) centred on
    /// this reference: from the CoM referenced one step before to the plan's CoM one step
    /// after, m/s; the walk's velocity without its sway (thesis (2.67)).
    pub com_mean_velocity_m_s: [f64; 2],
    /// Sway velocity (x, y): `com_velocity_m_s - com_mean_velocity_m_s`, m/s; what a visual
    /// servo integrates to cancel the sway in its error (thesis (2.70)).
    pub com_sway_velocity_m_s: [f64; 2],
}
const _: () = assert!(core::mem::size_of::<WalkingReference>() == 656);

/// A push on the robot (topic `push`): an instantaneous CoM velocity increment, world frame.
/// Only `walkgen fake-robot` listens; `walkgen teleop --scenario` sends the scenario's pushes.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::Push")]
#[repr(C)]
pub struct Push {
    /// [`MESSAGE_VERSION`].
    pub version: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// Sequence number, from 1.
    pub seq: u64,
    /// When the push was sent, ns of `CLOCK_MONOTONIC`.
    pub stamp_ns: u64,
    /// CoM velocity increment (x, y), m/s.
    pub delta_velocity_m_s: [f64; 2],
}
const _: () = assert!(core::mem::size_of::<Push>() == 40);

/// What a tracker needs to know of the robot the daemon plans for (topic `robot`), from its
/// robot file and URDF: the LIPM constants, the gait timing, the soles and the command limits.
/// Published by the daemon with every status (10 Hz), so a late subscriber has it at once.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::RobotDescription")]
#[repr(C)]
pub struct RobotDescription {
    /// [`MESSAGE_VERSION`].
    pub version: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// Sequence number, from 1.
    pub seq: u64,
    /// When it was published, ns of `CLOCK_MONOTONIC`.
    pub stamp_ns: u64,
    /// The gravity of the LIPM, `cop = com - (h / g) com_acc`, m/s^2.
    pub gravity_m_s2: f64,
    /// The LIPM's CoM height `h`, m.
    pub com_height_m: f64,
    /// Control period (one reference per period), s.
    pub control_period_s: f64,
    /// MPC sampling period, s.
    pub sample_period_s: f64,
    /// Single support of a step, s.
    pub single_support_s: f64,
    /// Double support between two steps, s.
    pub double_support_s: f64,
    /// Sole rectangle length (along the foot's x), m.
    pub sole_length_m: f64,
    /// Sole rectangle width, m.
    pub sole_width_m: f64,
    /// Centre of the sole rectangle in the left foot's frame (the ankle's ground projection),
    /// m; the right foot's is mirrored (y negated).
    pub sole_center_m: [f64; 2],
    /// How far inside the sole the planned CoP stays, m.
    pub cop_margin_m: f64,
    /// Largest yaw between the feet with the toes together, rad.
    pub max_feet_angle_rad: f64,
    /// Largest yaw between the feet with the toes apart, rad.
    pub max_feet_opening_rad: f64,
    /// Command limits: largest forward speed, m/s.
    pub max_forward_m_s: f64,
    /// Largest backward speed (positive), m/s.
    pub max_backward_m_s: f64,
    /// Largest lateral speed either side, m/s.
    pub max_lateral_m_s: f64,
    /// Largest yaw rate either way, rad/s.
    pub max_yaw_rate_rad_s: f64,
    /// Largest change of the commanded linear speed, m/s^2.
    pub linear_acceleration_m_s2: f64,
    /// Largest change of the commanded yaw rate, rad/s^2.
    pub yaw_acceleration_rad_s2: f64,
}
const _: () = assert!(core::mem::size_of::<RobotDescription>() == 176);

/// [`FootstepPlan::frame`] and [`GoalPose::frame`]: the world frame of the references.
pub const PLAN_FRAME_WORLD: u32 = 0;
/// [`FootstepPlan::frame`]: relative to the foot that carries the robot while the first
/// foothold's foot swings, where it stands (or, in the air, will land) when the plan is taken;
/// [`GoalPose::frame`]: relative to the stance between the feet (their midpoint and mean yaw)
/// when the goal is taken.
pub const PLAN_FRAME_SUPPORT: u32 = 1;
/// [`FootstepPlan::end`]: stand on the last two footholds (the last one is the final step of
/// a stop).
pub const PLAN_END_STOP: u32 = 0;
/// [`FootstepPlan::end`]: go on under the velocity command after the last foothold.
pub const PLAN_END_CONTINUE: u32 = 1;

/// One foothold of a [`FootstepPlan`].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::Foothold")]
#[repr(C)]
pub struct Foothold {
    /// Ankle ground projection x, y, and the ground height z, m. z must be 0 in this version
    /// (the LMPC walks on flat ground).
    pub position_m: [f64; 3],
    /// Yaw, rad.
    pub yaw_rad: f64,
    /// Duration of this step, s; 0 = the gait's. The gait's durations are fixed in this
    /// version: any other value is refused.
    pub step_duration_s: f64,
    /// [`foot::LEFT`] or [`foot::RIGHT`].
    pub foot: u32,
    /// Reserved, 0.
    pub reserved: u32,
}
const _: () = assert!(core::mem::size_of::<Foothold>() == 48);

/// A footstep plan (topic `footstep_plan`): footholds in time order, alternating feet, one
/// per step of the gait, from the next footstep that can still change. Taken or refused as a
/// whole; see `docs/messages.md` for the policy and the reasons of a refusal.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::FootstepPlan")]
#[repr(C)]
pub struct FootstepPlan {
    /// [`MESSAGE_VERSION`].
    pub version: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// Sequence number of the publisher, from 1.
    pub seq: u64,
    /// When the plan was issued, ns of `CLOCK_MONOTONIC`.
    pub stamp_ns: u64,
    /// [`PLAN_FRAME_WORLD`] or [`PLAN_FRAME_SUPPORT`].
    pub frame: u32,
    /// [`PLAN_END_STOP`] or [`PLAN_END_CONTINUE`].
    pub end: u32,
    /// The number of the footstep the first foothold is (footsteps count from 1 in landing
    /// order, the reference's `step_index` is the last landed); 0 = the next one that can
    /// still change.
    pub first_step: u64,
    /// Valid entries of `footholds`, 1 to [`MAX_FOOTHOLDS`].
    pub count: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// The footholds, soonest first.
    pub footholds: [Foothold; MAX_FOOTHOLDS],
}
const _: () = assert!(core::mem::size_of::<FootstepPlan>() == 1584);

/// A goal pose (topic `goal`): a stance to stand on, the midpoint between the feet and their
/// yaw. The daemon turns it into a footstep plan that ends standing on it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::GoalPose")]
#[repr(C)]
pub struct GoalPose {
    /// [`MESSAGE_VERSION`].
    pub version: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// Sequence number of the publisher, from 1.
    pub seq: u64,
    /// When the goal was issued, ns of `CLOCK_MONOTONIC`.
    pub stamp_ns: u64,
    /// [`PLAN_FRAME_WORLD`] or [`PLAN_FRAME_SUPPORT`].
    pub frame: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// Stance x, y, m.
    pub position_m: [f64; 2],
    /// Stance yaw, rad.
    pub yaw_rad: f64,
}
const _: () = assert!(core::mem::size_of::<GoalPose>() == 56);

/// [`DaemonStatus::mode`] values.
pub mod mode {
    /// Standing in double support, no command.
    pub const STANDING: u32 = 0;
    /// Walking under a non-zero command.
    pub const WALKING: u32 = 1;
    /// Stepping to a stop: zero command, shutdown requested, a command or state timeout, or
    /// a fault stop.
    pub const STOPPING: u32 = 2;
    /// The last replan failed; the previous plan, shifted in time, is in force (the robot
    /// walks on it; replans are still attempted every sample).
    pub const PLAN_STALE: u32 = 3;
    /// The guard's fault: the state can no longer be brought back (reason in
    /// [`super::DaemonStatus::fault_reason`]); the reference is frozen
    /// ([`super::REFERENCE_FAULT`]) and no replan is attempted until the robot stands again
    /// or a [`super::COMMAND_RESET_FAULT`] arrives.
    pub const FAULT: u32 = 4;

    /// The name of a mode value (`"unknown"` for any other value), for logs and live lines.
    pub fn name(mode: u32) -> &'static str {
        match mode {
            STANDING => "STANDING",
            WALKING => "WALKING",
            STOPPING => "STOPPING",
            PLAN_STALE => "PLAN_STALE",
            FAULT => "FAULT",
            _ => "unknown",
        }
    }
}

/// p50 / p99 / max of a quantity over a sliding window, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::WindowStats")]
#[repr(C)]
pub struct WindowStats {
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
}

/// The daemon's health (topic `status`), published at 10 Hz. The counters count since start;
/// each input counter counts received messages, each `*_timeouts` / `fault_stops` counter the
/// times that watchdog fired.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("walkgen::DaemonStatus")]
#[repr(C)]
pub struct DaemonStatus {
    /// [`MESSAGE_VERSION`].
    pub version: u32,
    /// A [`mode`] value.
    pub mode: u32,
    /// Sequence number, from 1.
    pub seq: u64,
    /// When the status was assembled, ns of `CLOCK_MONOTONIC`.
    pub stamp_ns: u64,
    /// Ticks run since start.
    pub ticks: u64,
    /// Ticks missed because a tick overran its period (skip-ahead policy).
    pub overruns: u64,
    /// Replans whose QP failed.
    pub qp_failures: u64,
    /// Replans solved by the fallback solver.
    pub fallbacks: u64,
    /// Commands rejected: a non-finite field, or stale (`daemon.command_stale_ms`).
    pub commands_rejected: u64,
    /// Commands clamped to the robot's `[command_limits]`.
    pub commands_clamped: u64,
    /// Commands ignored: a sequence number not above the last one of the same publisher.
    pub commands_ignored: u64,
    /// Times `daemon.command_timeout_ms` passed without a valid command.
    pub command_timeouts: u64,
    /// CoM states rejected: a non-finite field, or `COM_STATE_VALID` clear.
    pub states_rejected: u64,
    /// CoM states rejected: farther than `daemon.state_max_jump_m` from the model's prediction.
    pub states_jumped: u64,
    /// CoM states rejected: stamped more than `daemon.state_stale_ms` before or after the
    /// tick.
    pub states_stale: u64,
    /// Times `daemon.state_timeout_ms` passed without a valid state.
    pub state_timeouts: u64,
    /// References whose CoP had to be projected onto the support polygon.
    pub cop_corrections: u64,
    /// Times replans failed for `daemon.qp_fault_stop_ms` and the robot was stopped.
    pub fault_stops: u64,
    /// QP solve time over the window.
    pub solve_time: WindowStats,
    /// Whole-tick CPU time (read, replan, interpolate, publish) over the window.
    pub tick_time: WindowStats,
    /// Wake-up lateness over the window.
    pub tick_lateness: WindowStats,
    /// Outcome of the real-time setup, 2 bits per step (see `docs/messages.md`).
    pub rt_setup: u32,
    /// Code of the last error, see [`error_code`]; 0 = none.
    pub last_error: u32,
    /// `flags` of the last reference published (`REFERENCE_*` bits).
    pub reference_flags: u32,
    /// Why the daemon is in [`mode::FAULT`], a [`fault_reason`] value; the reason of the last
    /// fault once it has left it (0 = never faulted).
    pub fault_reason: u32,
    /// The command in force after clamping and ramping (vx m/s, vy m/s, wz rad/s, trunk
    /// frame).
    pub command: [f64; 3],
    /// Times the guard entered [`mode::FAULT`].
    pub guard_faults: u64,
    /// References that failed the last check before publishing (a non-finite or absurd
    /// field) and were replaced by the frozen reference.
    pub references_rejected: u64,
    /// With `daemon.tick = "state"`: ticks run on the clock because no CoM state arrived
    /// within half a period after their target (always 0 with `"clock"`).
    pub clock_fallback_ticks: u64,
    /// Footstep plans taken (the controller's checks passed and its first replan solved).
    pub plans_accepted: u64,
    /// Footstep plans refused (the reason of the last refusal of a plan or goal in
    /// `plan_rejection`).
    pub plans_rejected: u64,
    /// Goal poses taken.
    pub goals_accepted: u64,
    /// Goal poses refused.
    pub goals_rejected: u64,
    /// Why the last plan or goal was refused, a [`plan_rejection`] value (0 = none yet).
    pub plan_rejection: u32,
    /// The foothold at fault in that refusal, from 0 (`u32::MAX`: none in particular).
    pub plan_rejection_index: u32,
    /// What the robot walks by, a [`command_source`] value.
    pub command_source: u32,
    /// Entries the recording (`walkgen daemon --record`) dropped because its logger fell
    /// behind, since start (saturating; 0 when not recording). Version 6: formerly
    /// `reserved`.
    pub record_dropped: u32,
}
const _: () = assert!(core::mem::size_of::<DaemonStatus>() == 320);

/// [`DaemonStatus::fault_reason`] values: why the guard entered [`mode::FAULT`].
pub mod fault_reason {
    /// No fault since start.
    pub const NONE: u32 = 0;
    /// The capture point of the state the QP starts from (`c + c'/omega`) left the one-step
    /// capture region of the current support: no step can stop the robot (it is falling).
    pub const CAPTURE_POINT_UNREACHABLE: u32 = 1;
    /// Replans failed for the whole horizon of the plan in force: no plan is left.
    pub const REPLANS_FAILING: u32 = 2;
    /// A reference about to be published failed the last check (a non-finite field, the CoM
    /// farther than 2 m from the feet, or an absurd velocity or acceleration): the state
    /// or the plan diverged.
    pub const STATE_DIVERGED: u32 = 3;
    /// A CoM state accepted from the robot had `COM_STATE_FALLEN` set: its own fall detector
    /// fired (with either feedback mode).
    pub const ROBOT_FALLEN: u32 = 4;
}

/// [`DaemonStatus::last_error`] values.
pub mod error_code {
    /// No error.
    pub const NONE: u32 = 0;
    /// The QP had no feasible point.
    pub const QP_INFEASIBLE: u32 = 1;
    /// The solver hit its iteration cap.
    pub const QP_ITERATION_LIMIT: u32 = 2;
    /// The QP data was not finite (NaN or infinite state).
    pub const QP_NON_FINITE: u32 = 3;
    /// Any other solver failure.
    pub const QP_SOLVER_FAILURE: u32 = 4;
    /// A received velocity command had a non-finite field.
    pub const COMMAND_REJECTED: u32 = 5;
    /// A received CoM state had a non-finite field or lacked `COM_STATE_VALID`.
    pub const STATE_REJECTED: u32 = 6;
    /// A received velocity command was out of the robot's limits and clamped.
    pub const COMMAND_CLAMPED: u32 = 7;
    /// A received velocity command repeated or went back in sequence and was ignored.
    pub const COMMAND_IGNORED: u32 = 8;
    /// No valid command for `daemon.command_timeout_ms`.
    pub const COMMAND_TIMEOUT: u32 = 9;
    /// A received CoM state jumped away from the model's prediction.
    pub const STATE_JUMP: u32 = 10;
    /// A received CoM state was stale.
    pub const STATE_STALE: u32 = 11;
    /// No valid CoM state for `daemon.state_timeout_ms`.
    pub const STATE_TIMEOUT: u32 = 12;
    /// A reference's CoP was outside the support polygon and was projected onto it.
    pub const COP_CORRECTED: u32 = 13;
    /// Replans failed for `daemon.qp_fault_stop_ms`; the robot is being stopped.
    pub const FAULT_STOP: u32 = 14;
    /// The guard entered [`super::mode::FAULT`] (reason in
    /// [`super::DaemonStatus::fault_reason`]).
    pub const GUARD_FAULT: u32 = 15;
    /// A received velocity command was stamped more than `daemon.command_stale_ms` from the
    /// tick that received it and was rejected (counted in
    /// [`super::DaemonStatus::commands_rejected`]).
    pub const COMMAND_STALE: u32 = 16;
    /// A received footstep plan was refused (why in [`super::DaemonStatus::plan_rejection`]).
    pub const PLAN_REJECTED: u32 = 17;
    /// A received goal pose was refused (why in [`super::DaemonStatus::plan_rejection`]).
    pub const GOAL_REJECTED: u32 = 18;
}

/// [`DaemonStatus::command_source`] values: what the robot walks by.
pub mod command_source {
    /// The velocity command of `cmd_vel` (also while standing with nothing in force).
    pub const VELOCITY: u32 = 0;
    /// A footstep plan of `footstep_plan`.
    pub const PLAN: u32 = 1;
    /// The plan to a goal pose of `goal`.
    pub const GOAL: u32 = 2;

    /// The name of a command source value (`"unknown"` for any other value).
    pub fn name(source: u32) -> &'static str {
        match source {
            VELOCITY => "VELOCITY",
            PLAN => "PLAN",
            GOAL => "GOAL",
            _ => "unknown",
        }
    }
}

/// [`DaemonStatus::plan_rejection`] values: why a footstep plan or goal pose was refused. A
/// refused plan or goal changes nothing: the plan, goal or velocity command in force stays.
/// The codes up to [`AHEAD`](plan_rejection::AHEAD) are the core's checks
/// (`walkgen::footstep_plan::PlanRejection`).
pub mod plan_rejection {
    /// Nothing refused yet.
    pub const NONE: u32 = 0;
    /// `count` is 0.
    pub const EMPTY: u32 = 1;
    /// `count` is above [`super::MAX_FOOTHOLDS`].
    pub const TOO_MANY: u32 = 2;
    /// A foothold's coordinate, yaw or step duration, or the goal's pose, is NaN or infinite.
    pub const NON_FINITE: u32 = 3;
    /// The first foothold is not for the foot that swings next.
    pub const WRONG_FIRST_FOOT: u32 = 4;
    /// Two consecutive footholds are for the same foot.
    pub const NOT_ALTERNATING: u32 = 5;
    /// A foothold is on the wrong side of the foot before it: the legs would cross.
    pub const CROSSING_FEET: u32 = 6;
    /// A foothold is outside the kinematic step polygon of the foot before it (2.62).
    pub const OUTSIDE_STEP_POLYGON: u32 = 7;
    /// The yaw between a foothold and the foot before it is beyond the feet-angle limits.
    pub const FEET_ANGLE: u32 = 8;
    /// `first_step` names a footstep that has landed or lifted off.
    pub const IN_THE_PAST: u32 = 9;
    /// `first_step` is later than the next footstep that has not lifted off.
    pub const AHEAD: u32 = 10;
    /// A foothold's `foot` is neither [`super::foot::LEFT`] nor [`super::foot::RIGHT`].
    pub const BAD_FOOT: u32 = 11;
    /// `frame` is neither [`super::PLAN_FRAME_WORLD`] nor [`super::PLAN_FRAME_SUPPORT`].
    pub const BAD_FRAME: u32 = 12;
    /// `end` is neither [`super::PLAN_END_STOP`] nor [`super::PLAN_END_CONTINUE`].
    pub const BAD_END: u32 = 13;
    /// A foothold's ground height `position_m[2]` is not 0 (flat ground only).
    pub const HEIGHT_UNSUPPORTED: u32 = 14;
    /// A foothold's `step_duration_s` is not 0 (the gait's durations are fixed).
    pub const DURATION_UNSUPPORTED: u32 = 15;
    /// The goal is farther than `walkgen::goal::MAX_GOAL_DISTANCE_M` (50 m), or no plan of
    /// at most `walkgen::goal::MAX_GOAL_STEPS` footsteps reaches it; the index is then the
    /// foothold at fault in the longest plan tried.
    pub const GOAL_UNREACHABLE: u32 = 16;
    /// Stamped farther than `daemon.command_stale_ms` from the tick that received it.
    pub const STALE: u32 = 17;
    /// Its `seq` is not above the last one of the same publisher on the same topic.
    pub const OUT_OF_SEQUENCE: u32 = 18;
    /// Its `version` is not [`super::MESSAGE_VERSION`].
    pub const VERSION: u32 = 19;
    /// `flags` or a `reserved` field is not 0.
    pub const BAD_FLAGS: u32 = 20;
    /// The daemon imposes a stop (shutdown, lost state, failing replans, the guard's
    /// fault): no plan or goal is taken until it ends.
    pub const STOP_IN_FORCE: u32 = 21;
    /// A newer plan or goal, or a command with [`super::COMMAND_OVERRIDE_PLAN`], arrived
    /// before the tick that would have taken it.
    pub const SUPERSEDED: u32 = 22;
    /// Taken, then refused at its first replan: the LMPC found no way to walk it from the
    /// state then (its QP was infeasible); the plan, goal or command before it was restored.
    pub const UNWALKABLE: u32 = 23;
    /// The daemon's controller takes no footstep plan nor goal: the NMPC
    /// (`daemon.controller = "nmpc"`) walks by the velocity command only.
    pub const CONTROLLER_UNSUPPORTED: u32 = 24;

    /// The name of a refusal code (`"unknown"` for any other value), for logs and live lines.
    pub fn name(code: u32) -> &'static str {
        match code {
            NONE => "NONE",
            EMPTY => "EMPTY",
            TOO_MANY => "TOO_MANY",
            NON_FINITE => "NON_FINITE",
            WRONG_FIRST_FOOT => "WRONG_FIRST_FOOT",
            NOT_ALTERNATING => "NOT_ALTERNATING",
            CROSSING_FEET => "CROSSING_FEET",
            OUTSIDE_STEP_POLYGON => "OUTSIDE_STEP_POLYGON",
            FEET_ANGLE => "FEET_ANGLE",
            IN_THE_PAST => "IN_THE_PAST",
            AHEAD => "AHEAD",
            BAD_FOOT => "BAD_FOOT",
            BAD_FRAME => "BAD_FRAME",
            BAD_END => "BAD_END",
            HEIGHT_UNSUPPORTED => "HEIGHT_UNSUPPORTED",
            DURATION_UNSUPPORTED => "DURATION_UNSUPPORTED",
            GOAL_UNREACHABLE => "GOAL_UNREACHABLE",
            STALE => "STALE",
            OUT_OF_SEQUENCE => "OUT_OF_SEQUENCE",
            VERSION => "VERSION",
            BAD_FLAGS => "BAD_FLAGS",
            STOP_IN_FORCE => "STOP_IN_FORCE",
            SUPERSEDED => "SUPERSEDED",
            UNWALKABLE => "UNWALKABLE",
            CONTROLLER_UNSUPPORTED => "CONTROLLER_UNSUPPORTED",
            _ => "unknown",
        }
    }
}
