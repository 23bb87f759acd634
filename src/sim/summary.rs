//! `summary.json`: the headline figures of a run (steps, QP failures, CoP margin, solve-time
//! percentiles, the robot figures used and where the walk ended).

use serde::Serialize;

use super::record::SupportLabel;
use super::runner::SimResult;
use super::tracked::{TrackedRun, TrackerSetup, TrackingError};
use crate::daemon::Feedback;
use crate::fake_robot::{FakeRobotSettings, FakeRobotStats, FallReason, PlantBody};
use crate::report::PercentilesUs;
use crate::robot::{CostWeights, Robot};

/// The robot figures used in the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RobotFigures {
    /// LIPM CoM height, metres.
    pub com_height_m: f64,
    /// Sole length, metres.
    pub sole_length_m: f64,
    /// Sole width, metres.
    pub sole_width_m: f64,
    /// CoP safety margin, metres.
    pub cop_margin_m: f64,
    /// Total mass, kg.
    pub mass_kg: f64,
    /// The CoM height profile of chapter 3 (robot file and scenario `[vertical]`); absent
    /// at chapter 2's constant height.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vertical: Option<VerticalFigures>,
}

/// The CoM height profile of a run (`summary.json` `robot.vertical`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VerticalFigures {
    /// Height at the redirection instants and while standing, metres.
    pub double_support_height_m: f64,
    /// Height mid single support, metres.
    pub single_support_height_m: f64,
    /// Vertical speed at the redirection instants, m/s.
    pub redirection_speed_m_s: f64,
}

/// Where the walk ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FinalState {
    /// Support label of the last row.
    pub support: &'static str,
    /// Final CoM, metres.
    pub com_m: [f64; 2],
    /// Final CoM speed, m/s.
    pub com_speed_m_s: f64,
    /// Distance from the CoM to the midpoint of the feet, metres.
    pub com_to_feet_midpoint_m: f64,
}

/// Contents of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Scenario file.
    pub scenario: String,
    /// Simulated duration, seconds.
    pub duration_s: f64,
    /// Footsteps made (initial feet not counted).
    pub steps: usize,
    /// Replans whose QP failed.
    pub qp_failures: usize,
    /// Times of the failed replans, seconds, with the reason.
    pub qp_failure_details: Vec<(f64, String)>,
    /// Smallest signed CoP distance to the shrunk support polygon over the MPC samples, m.
    pub min_cop_margin_m: f64,
    /// When the robot fell, seconds (`null` if it did not); a simulation stops there.
    pub fell_at_s: Option<f64>,
    /// Smallest signed distance of the capture point to the one-step capture region, m
    /// (negative: fallen).
    pub min_capture_margin_m: f64,
    /// Solver used.
    pub solver: String,
    /// QP solve times, microseconds.
    pub solve_us: PercentilesUs,
    /// Number of replans solved.
    pub replans: usize,
    /// Replans handed to the fallback solver (Clarabel) because the primary failed.
    pub fallbacks: usize,
    /// Replans made without the CoM reachability rows (3.8)-(3.9) because they left the QP
    /// infeasible; present when the robot has them (`[constraints] com_reachability`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reachability_relaxed: Option<usize>,
    /// Footstep plans and goals: how closely their footholds landed, and those refused
    /// (present when the scenario has plans or goals).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plans: Option<super::plan_check::PlanRealization>,
    /// Replanning every tick or every sample, and the response to each push in both modes
    /// (present when the scenario has pushes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub push_response: Option<Vec<super::push_response::PushResponse>>,
    /// The tracker plant's figures (present with `--plant tracker` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracker: Option<TrackerSummary>,
    /// Robot figures.
    pub robot: RobotFigures,
    /// Weights used.
    pub weights: CostWeights,
    /// End of the walk.
    #[serde(rename = "final")]
    pub final_state: FinalState,
}

impl Summary {
    /// Summarizes a run.
    pub fn new(
        scenario: &str,
        duration_s: f64,
        solver: &str,
        robot: &Robot,
        r: &SimResult,
    ) -> Self {
        let final_state = match r.rows.last() {
            Some(last) => {
                let mid_x = 0.5 * (last.left.x_m + last.right.x_m);
                let mid_y = 0.5 * (last.left.y_m + last.right.y_m);
                FinalState {
                    support: last.support.as_str(),
                    com_m: [last.com_m[0], last.com_m[1]],
                    com_speed_m_s: last.com_vel_m_s[0].hypot(last.com_vel_m_s[1]),
                    com_to_feet_midpoint_m: (last.com_m[0] - mid_x).hypot(last.com_m[1] - mid_y),
                }
            }
            None => FinalState {
                support: SupportLabel::Double.as_str(),
                com_m: [0.0, 0.0],
                com_speed_m_s: 0.0,
                com_to_feet_midpoint_m: 0.0,
            },
        };
        Self {
            scenario: scenario.to_string(),
            duration_s,
            steps: r.footsteps.len().saturating_sub(2),
            qp_failures: r.qp_failures.len(),
            qp_failure_details: r.qp_failures.clone(),
            min_cop_margin_m: r.min_cop_margin_m,
            fell_at_s: r.fell_at_s,
            min_capture_margin_m: r.min_capture_margin_m,
            solver: solver.to_string(),
            solve_us: PercentilesUs::of(&r.solve_us),
            replans: r.solve_us.len(),
            fallbacks: r.fallbacks,
            reachability_relaxed: robot
                .com_reachability
                .is_some()
                .then_some(r.reachability_relaxed),
            plans: (!r.planned_footholds.is_empty() || !r.steering_rejections.is_empty()).then(
                || {
                    super::plan_check::plan_realization(
                        &r.planned_footholds,
                        &r.footsteps,
                        &r.steering_rejections,
                    )
                },
            ),
            push_response: None,
            tracker: None,
            robot: RobotFigures {
                com_height_m: robot.com_height_m,
                sole_length_m: robot.sole.length_m,
                sole_width_m: robot.sole.width_m,
                cop_margin_m: robot.cop_margin_m,
                mass_kg: robot.mass_kg,
                vertical: (!robot.vertical.is_flat(robot.com_height_m)).then_some(
                    VerticalFigures {
                        double_support_height_m: robot.vertical.double_support_height_m,
                        single_support_height_m: robot.vertical.single_support_height_m,
                        redirection_speed_m_s: robot.vertical.redirection_speed_m_s,
                    },
                ),
            },
            weights: r.weights,
            final_state,
        }
    }
}

/// What a run on the tracker plant adds to `summary.json` (key `tracker`): the setup, the
/// plant's counters and the daemon core's reaction. With it, `min_cop_margin_m` is the
/// realized CoP's distance to the real soles at every tick (not the planned CoP's to the
/// shrunk ones at the samples), and `fell_at_s` the plant's fall by either criterion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackerSummary {
    /// The daemon's state feedback: `measured` or `model`.
    pub feedback: &'static str,
    /// The daemon's CoP lead, seconds.
    pub tracker_cop_lag_s: f64,
    /// The plant's settings (the keys of `[fake_robot]`).
    pub plant: FakeRobotSettings,
    /// References whose CoP was outside the real support polygon.
    pub cop_violations: u64,
    /// Touchdowns outside the kinematic step polygon or the feet-angle limit.
    pub unreachable_steps: u64,
    /// Ticks at which the plant clamped the commanded CoP (reference plus stabilizer) to the
    /// soles.
    pub cop_saturations: u64,
    /// Which fall criterion fired: `capture_point`, `cop_held_at_border`, or `null`.
    pub fall_reason: Option<&'static str>,
    /// Reference CoM minus plant CoM, until a fall.
    pub tracking_error: TrackingError,
    /// Times the daemon's guard entered its fault.
    pub guard_faults: u64,
    /// References whose CoP the guard moved back into the support.
    pub cop_corrections: u64,
    /// References the last sanity check refused.
    pub references_rejected: u64,
    /// The daemon's mode at the end (`msg::mode`: 0 standing ... 4 fault).
    pub final_mode: u32,
    /// The daemon's last fault reason (`msg::fault_reason`, 0 none).
    pub fault_reason: u32,
    /// Every published reference was finite.
    pub references_finite: bool,
    /// On the multi-body plant (`plant.body = "multibody"`): what the whole robot could not
    /// do.
    pub multibody: Option<MultiBodySummary>,
}

/// What the multi-body plant adds to the tracker's figures (`tracker.multibody`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MultiBodySummary {
    /// References the legs could not realize (out of reach or beyond a URDF joint limit).
    pub unrealizable_references: u64,
    /// The first of them: its time and why, or `null`.
    pub first_unrealizable: Option<String>,
    /// References whose realized CoP (the planned CoP plus the multi-body gap beyond the
    /// planner's CoP model: the whole gap for a point-mass plan) left the real support polygon.
    pub realized_cop_violations: u64,
    /// Smallest signed distance of a realized CoP to its support polygon, metres.
    pub min_realized_cop_margin_m: f64,
    /// Largest multi-body gap (realized minus point-mass CoP of the whole robot's motion),
    /// metres.
    pub max_gap_m: f64,
}

impl MultiBodySummary {
    /// The figures of the plant's counters.
    pub fn of(stats: &FakeRobotStats) -> Self {
        Self {
            unrealizable_references: stats.unrealizable_references,
            first_unrealizable: stats
                .first_unrealizable
                .map(|(t_s, error)| format!("{t_s:.3} s: {error}")),
            realized_cop_violations: stats.realized_cop_violations,
            min_realized_cop_margin_m: stats.min_realized_cop_margin_m,
            max_gap_m: stats.max_gap_m,
        }
    }
}

impl TrackerSummary {
    /// The figures of `run`, made with `setup`.
    pub fn of(run: &TrackedRun, setup: &TrackerSetup) -> Self {
        Self {
            feedback: match setup.core.feedback {
                Feedback::Measured => "measured",
                Feedback::Model => "model",
            },
            tracker_cop_lag_s: setup.core.tracker_cop_lag_s,
            plant: setup.plant,
            cop_violations: run.plant.cop_violations,
            unreachable_steps: run.plant.unreachable_steps,
            cop_saturations: run.plant.cop_saturations,
            fall_reason: run.plant.fall_reason.map(|r| match r {
                FallReason::CapturePoint => "capture_point",
                FallReason::CopHeldAtBorder => "cop_held_at_border",
            }),
            tracking_error: run.tracking,
            guard_faults: run.core.guard_faults,
            cop_corrections: run.core.cop_corrections,
            references_rejected: run.core.references_rejected,
            final_mode: run.mode,
            fault_reason: run.fault_reason,
            references_finite: run.references_finite,
            multibody: (setup.plant.body == PlantBody::MultiBody)
                .then(|| MultiBodySummary::of(&run.plant)),
        }
    }
}

/// `value` rounded to `decimals` places, without the sign of a value that rounds to zero
/// (`{:.4}` prints -1e-9 as `-0.0000`).
pub fn shown(value: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    let rounded = (value * scale).round() / scale;
    // -0.0 == 0.0: the sign of a zero is dropped.
    if rounded == 0.0 { 0.0 } else { rounded }
}

#[cfg(test)]
mod tests {
    use super::shown;

    #[test]
    fn a_value_that_rounds_to_zero_prints_without_a_sign() {
        assert_eq!(format!("{:.4}", shown(-1e-9, 4)), "0.0000");
        assert_eq!(format!("{:.4}", shown(-0.0, 4)), "0.0000");
        assert_eq!(format!("{:.4}", shown(-0.00006, 4)), "-0.0001");
        assert_eq!(format!("{:.3}", shown(1.23449, 3)), "1.234");
    }
}
