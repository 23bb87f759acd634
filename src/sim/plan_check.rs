//! How closely a run landed the footholds its plans gave: each footstep that landed against
//! the foothold the plan in force at its touchdown gave it (footstep `n` is placement `n + 1`
//! of `footsteps.csv`, the initial feet being placements 0 and 1). A foothold whose plan was
//! replaced before it landed is not counted.

use serde::Serialize;

use super::record::{FootstepRecord, PlannedFootholdRecord};
use crate::footstep_plan::wrap_rad;

/// The plans of a run against what landed (`summary.json`'s `plans`).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PlanRealization {
    /// Footholds planned (every plan taken, a goal's parts included).
    pub footholds_planned: usize,
    /// Footsteps that landed where a plan had given a foothold.
    pub footholds_landed: usize,
    /// Largest distance from a landed footstep to its foothold, metres.
    pub max_position_error_m: f64,
    /// Largest yaw difference, radians.
    pub max_yaw_error_rad: f64,
    /// Footsteps made by the other foot than their foothold's.
    pub wrong_foot: usize,
    /// Plans and goals refused, with the time and the reason.
    pub rejections: Vec<(f64, String)>,
}

/// Compares `footsteps` with the footholds of `planned`.
pub fn plan_realization(
    planned: &[PlannedFootholdRecord],
    footsteps: &[FootstepRecord],
    rejections: &[(f64, String)],
) -> PlanRealization {
    let mut out = PlanRealization {
        footholds_planned: planned.len(),
        rejections: rejections.to_vec(),
        ..Default::default()
    };
    for landed in footsteps.iter().skip(2) {
        let step = (landed.index - 1) as u64;
        let Some(f) = planned
            .iter()
            .rev()
            .find(|p| p.step == step && p.t_taken_s < landed.t_touchdown_s)
            .filter(|p| p.t_dropped_s.is_none_or(|t| t >= landed.t_touchdown_s))
        else {
            continue;
        };
        out.footholds_landed += 1;
        out.wrong_foot += usize::from(f.foot != landed.foot);
        let error_m = (landed.x_m - f.x_m).hypot(landed.y_m - f.y_m);
        out.max_position_error_m = out.max_position_error_m.max(error_m);
        let yaw_error = wrap_rad(landed.yaw_rad - f.yaw_rad).abs();
        out.max_yaw_error_rad = out.max_yaw_error_rad.max(yaw_error);
    }
    out
}
