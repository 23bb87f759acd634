//! The state a replan leaves behind: the plan in force ([`ActivePlan`]: jerks, steps and the
//! CoM at each interval boundary) and the inputs of the next replan before its QP
//! ([`ReplanBuffers`]), both sized at construction and rewritten in place.

use crate::gait::GaitPreview;
use crate::geometry::Vec2;
use crate::lmpc::LmpcPlan;
use crate::model::{LipmPreview, integrate};
use crate::orientation::{OrientationPreview, StepTiming};
use crate::robot::Foot;
use crate::vertical::HeightPlan;

use super::LipmState;

/// The plan in force: the jerks and steps of the last successful replan. Its storage is sized
/// at construction and rewritten by each replan.
#[derive(Debug, Clone)]
pub(super) struct ActivePlan {
    /// False until the first successful replan.
    pub(super) valid: bool,
    pub(super) start_tick: u64,
    pub(super) first_ticks: u64,
    /// CoM state at the start of each interval and at the end of the horizon (N + 1 states),
    /// integrated once at the replan so that a tick only integrates within its interval.
    pub(super) boundaries: Vec<LipmState>,
    pub(super) plan: LmpcPlan,
    /// The foot and touchdown tick of the plan's first footstep.
    pub(super) first_landing: Option<(Foot, u64)>,
    /// The CoM height profile the plan was made for (chapter 3; empty under the flat profile
    /// and before the first plan: standing at the double-support height).
    pub(super) height: HeightPlan,
}

impl ActivePlan {
    /// No plan yet, with room for `horizon` intervals and `steps` steps, and `height` (empty)
    /// for the height profile.
    pub(super) fn with_capacity(horizon: usize, steps: usize, height: HeightPlan) -> Self {
        Self {
            valid: false,
            start_tick: 0,
            first_ticks: 0,
            boundaries: Vec::with_capacity(horizon + 1),
            plan: LmpcPlan::with_capacity(horizon, steps),
            first_landing: None,
            height,
        }
    }

    /// Starts the plan decoded into `self.plan` at `start_tick` from `com`: integrates its
    /// interval boundaries.
    pub(super) fn start(
        &mut self,
        start_tick: u64,
        first_ticks: u64,
        per_sample: u64,
        tick_s: f64,
        com: LipmState,
    ) {
        self.valid = true;
        self.start_tick = start_tick;
        self.first_ticks = first_ticks;
        self.boundaries.clear();
        self.boundaries.push(com);
        let mut state = com;
        for k in 0..self.plan.jerk_x.len() {
            let len = if k == 0 { first_ticks } else { per_sample } as f64 * tick_s;
            state = LipmState {
                x: integrate(&state.x, self.plan.jerk_x[k], len),
                y: integrate(&state.y, self.plan.jerk_y[k], len),
            };
            self.boundaries.push(state);
        }
    }
}

/// The inputs of one replan before the QP, rewritten by each replan (sized at construction).
#[derive(Debug, Clone)]
pub(super) struct ReplanBuffers {
    /// Absolute tick of each sample (N).
    pub(super) sample_ticks: Vec<u64>,
    /// The gait over the horizon.
    pub(super) gait: GaitPreview,
    /// Position of each previewed step that is frozen before touchdown, by step.
    pub(super) frozen: Vec<Option<Vec2>>,
    /// Yaw of each frozen step, by step.
    pub(super) frozen_yaw: Vec<Option<f64>>,
    /// True when the landing of the swing in the air is frozen before its touchdown (the
    /// swing is no longer re-aimed).
    pub(super) landing_frozen: bool,
    /// Timing of each previewed step, for the orientations.
    pub(super) timings: Vec<StepTiming>,
    /// Trunk and step yaws.
    pub(super) orientation: OrientationPreview,
    /// Reference CoM velocity at each sample, world frame (N).
    pub(super) velocity_ref: Vec<Vec2>,
    /// The height profile fixed before this replan's QP (swapped into the plan in force when
    /// it succeeds).
    pub(super) height: HeightPlan,
    /// The lift-offs the height profile is fixed from: tick, final step of a stop.
    pub(super) lifts: Vec<(u64, bool)>,
    /// `c^z / (c̈^z + g)` at the replan instant and at each sample (N + 1), (3.5).
    pub(super) ratios: Vec<f64>,
    /// `c^z` at each sample (N) for the reachability rows (3.8)-(3.9); empty under the flat
    /// profile.
    pub(super) sample_heights_m: Vec<f64>,
    /// The time-variant LIPM of this replan (3.5); `None` under chapter 2's flat profile,
    /// whose preview matrices are used as they are.
    pub(super) ltv_model: Option<LipmPreview>,
}

impl ReplanBuffers {
    pub(super) fn with_capacity(
        horizon: usize,
        steps: usize,
        (height, knots): (HeightPlan, usize),
        ltv_model: Option<LipmPreview>,
    ) -> Self {
        Self {
            height,
            lifts: Vec::with_capacity(knots),
            ratios: Vec::with_capacity(horizon + 1),
            sample_heights_m: Vec::with_capacity(horizon),
            ltv_model,
            sample_ticks: Vec::with_capacity(horizon),
            gait: GaitPreview::with_capacity(horizon, steps),
            frozen: Vec::with_capacity(steps),
            frozen_yaw: Vec::with_capacity(steps),
            landing_frozen: false,
            timings: Vec::with_capacity(steps),
            orientation: OrientationPreview::with_capacity(steps),
            velocity_ref: Vec::with_capacity(horizon),
        }
    }
}
