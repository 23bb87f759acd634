//! The value of replanning every tick: for each push of a scenario, how soon the plan reacts
//! and how far the CoM is thrown, with replans every 5 ms tick and every 100 ms sample. Each
//! mode is run twice, with and without the pushes; the push-free run is the baseline the
//! pushed one is compared with at the same instants.

use serde::Serialize;

use super::runner::{SimResult, run};
use super::scenario::Scenario;
use crate::robot::Robot;

/// A planned first footstep moving more than this from the push-free plan counts as a change.
pub const STEP_CHANGE_M: f64 = 1e-3;
/// The CoM deviation is taken over this window after the push.
pub const DEVIATION_WINDOW_S: f64 = 2.0;

/// The reaction to one push in one replanning mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Reaction {
    /// From the push to the first replan whose first planned footstep differs from the
    /// push-free run by more than [`STEP_CHANGE_M`], seconds (`None`: no change seen).
    pub first_footstep_change_s: Option<f64>,
    /// Largest CoM distance to the push-free run within [`DEVIATION_WINDOW_S`], metres.
    pub com_deviation_m: f64,
    /// Replans that failed in the pushed run.
    pub qp_failures: usize,
    /// Smallest CoP distance to the shrunk support over the pushed run's samples (negative:
    /// the safety margin was used), metres.
    pub min_cop_margin_m: f64,
}

/// One push, both modes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PushResponse {
    /// Time of the push, seconds.
    pub t_s: f64,
    /// CoM velocity increment, m/s (world frame).
    pub dv_m_s: [f64; 2],
    /// Replanning every control tick.
    pub every_tick: Reaction,
    /// Replanning every MPC sample.
    pub every_sample: Reaction,
}

/// Runs the four simulations and measures every push.
pub fn measure(scenario: &Scenario, robot: &Robot) -> Vec<PushResponse> {
    let runs = [true, false].map(|every_tick| {
        let mut pushed = scenario.clone();
        pushed.replan_every_tick = every_tick;
        let mut calm = pushed.clone();
        calm.push.clear();
        let solve = |s: &Scenario| run(s, robot, s.build_solver(robot).as_mut(), &mut |_, _| {});
        (solve(&pushed), solve(&calm))
    });
    scenario
        .push
        .iter()
        .map(|p| PushResponse {
            t_s: p.t_s,
            dv_m_s: [p.dvx, p.dvy],
            every_tick: reaction(p.t_s, &runs[0].0, &runs[0].1),
            every_sample: reaction(p.t_s, &runs[1].0, &runs[1].1),
        })
        .collect()
}

fn reaction(push_s: f64, pushed: &SimResult, calm: &SimResult) -> Reaction {
    let first_footstep_change_s = pushed
        .planned_first_step
        .iter()
        .filter(|(t, _)| *t >= push_s - 1e-9)
        .find(|(t, p)| {
            calm.planned_first_step
                .iter()
                .find(|(tc, _)| (tc - t).abs() < 1e-9)
                .is_some_and(|(_, pc)| (p - pc).norm() > STEP_CHANGE_M)
        })
        // Replan times are multiples of the tick: report to the microsecond.
        .map(|(t, _)| ((t - push_s) * 1e6).round().max(0.0) / 1e6);
    let com_deviation_m = pushed
        .rows
        .iter()
        .zip(&calm.rows)
        .filter(|(r, _)| r.t_s >= push_s - 1e-9 && r.t_s <= push_s + DEVIATION_WINDOW_S)
        .map(|(a, b)| (a.com_m[0] - b.com_m[0]).hypot(a.com_m[1] - b.com_m[1]))
        .fold(0.0, f64::max);
    Reaction {
        first_footstep_change_s,
        com_deviation_m,
        qp_failures: pushed.qp_failures.len(),
        min_cop_margin_m: pushed.min_cop_margin_m,
    }
}
