//! One run of the sweep: the grid's forward walk through the daemon's core and the
//! multi-body plant (the loop of `walkgen sim --plant multibody`, [`run_tracked`]), and its
//! figures ([`RunMetrics`]).

use crate::fake_robot::{PlantBody, WholeBody};
use crate::sim::joints::JointTrajectory;
use crate::sim::record::TrajectoryRow;
use crate::sim::{TrackedRun, TrackerSetup, run_tracked};

use super::grid::{Grid, RunSpec};

/// What one run measured (the CSV's columns, `docs/formats.md`).
#[derive(Debug, Clone, PartialEq)]
pub struct RunMetrics {
    /// Mean forward CoM speed over the steady part: from the first touchdown at or after half
    /// the walk to the last touchdown, m/s (NaN with fewer than two touchdowns there).
    pub realized_speed_m_s: f64,
    /// (3.18) over the walk, N² m² s.
    pub squared_torque_n2_m2_s: f64,
    /// (3.19) over the walk, joules.
    pub absolute_work_j: f64,
    /// (3.18) over the joints other than the toe joints (all of them without toes),
    /// N² m² s.
    pub non_toe_squared_torque_n2_m2_s: f64,
    /// The largest |torque| of a joint other than the toe joints over the walk, N m (thesis
    /// 3.4: "toe joints permit to lower the maximal torques in other joints of the leg").
    pub peak_non_toe_torque_n_m: f64,
    /// The time the criteria integrate (the ticks whose reference the legs realized),
    /// seconds.
    pub integrated_s: f64,
    /// References the legs could not realize (a foot out of reach, a joint beyond its limits).
    pub unrealizable_references: u64,
    /// The first of them: its time and why (empty when none).
    pub first_unrealizable: String,
    /// References whose realized CoP left the real soles.
    pub realized_cop_violations: u64,
    /// Smallest signed distance of a realized CoP to the soles, metres.
    pub min_realized_cop_margin_m: f64,
    /// When the robot fell, seconds (NaN: it did not).
    pub fell_at_s: f64,
    /// Replans whose QP failed.
    pub qp_failures: usize,
    /// Replans made without the CoM reachability rows, their QP infeasible with them
    /// (`Lmpc::build_relaxed`; 0 without polyhedra).
    pub reachability_relaxed: usize,
    /// Footsteps landed.
    pub steps: usize,
    /// Mean over the steady part's touchdowns of the landing foot's x minus the CoM's x at
    /// that tick, metres (Fig. 3.6: how far ahead of the CoM the feet land).
    pub touchdown_lead_com_m: f64,
    /// The same against the CoP, metres.
    pub touchdown_lead_cop_m: f64,
}

/// Runs `run` of `grid` and measures it.
pub fn run_one(grid: &Grid, run: &RunSpec) -> Result<RunMetrics, String> {
    let tracked = track_one(grid, run)?;
    let robot = grid.robot(run);
    Ok(RunMetrics::of(
        &tracked,
        grid.walk_duration_s,
        robot.timing.control_period_s,
    ))
}

/// The walk of `run` of `grid` as `walkgen sim --plant multibody` runs it, with its joint
/// trajectories; an error when the run cannot start (its tracker or whole body refused).
pub fn track_one(grid: &Grid, run: &RunSpec) -> Result<TrackedRun, String> {
    let scenario = grid.scenario(run);
    let robot = grid.robot(run);
    let mut setup = TrackerSetup::of(&scenario, robot)?;
    setup.plant.body = PlantBody::MultiBody;
    let robot_path = &grid.robot_paths[run.scheme];
    let whole_body = WholeBody::load(robot_path, robot).map_err(|e| e.to_string())?;
    let mut solver = scenario.build_solver(robot);
    Ok(run_tracked(
        &scenario,
        robot,
        &setup,
        Some(whole_body),
        solver.as_mut(),
        &mut |_, _| {},
    ))
}

impl RunMetrics {
    /// Whether the walk is realizable: no fall and every reference realized by the legs.
    /// Only such a walk has a meaningful energy: a leg out of reach makes the finite
    /// differences of the joints spike, and a fall ends it.
    pub fn realizable(&self) -> bool {
        self.unrealizable_references == 0 && self.fell_at_s.is_nan()
    }

    /// The figures of `tracked`, a walk of `duration_s` on the control period `dt_s`.
    pub fn of(tracked: &TrackedRun, duration_s: f64, dt_s: f64) -> RunMetrics {
        let [energy, non_toe] = [
            JointTrajectory::energy,
            JointTrajectory::energy_without_toes,
        ]
        .map(|of| {
            tracked
                .joints
                .as_ref()
                .map(|j| of(j, dt_s))
                .unwrap_or_default()
        });
        let rows = &tracked.sim.rows;
        let row_at = |t_s: f64| rows.get((t_s / dt_s).round() as usize);
        // The touchdowns of the steady part, with the CoM row of their tick (the two initial
        // feet are no touchdowns).
        let steady: Vec<(f64, &TrajectoryRow)> = tracked
            .sim
            .footsteps
            .iter()
            .skip(2)
            .filter(|f| f.t_touchdown_s >= 0.5 * duration_s)
            .filter_map(|f| row_at(f.t_touchdown_s).map(|row| (f.x_m, row)))
            .collect();
        let realized_speed_m_s = match (steady.first(), steady.last()) {
            (Some((_, a)), Some((_, b))) if b.t_s > a.t_s => {
                (b.com_m[0] - a.com_m[0]) / (b.t_s - a.t_s)
            }
            _ => f64::NAN,
        };
        let mean = |lead: &dyn Fn(f64, &TrajectoryRow) -> f64| {
            steady.iter().map(|(x, row)| lead(*x, row)).sum::<f64>() / steady.len() as f64
        };
        let plant = &tracked.plant;
        RunMetrics {
            realized_speed_m_s,
            squared_torque_n2_m2_s: energy.squared_torque_n2_m2_s,
            absolute_work_j: energy.absolute_work_j,
            non_toe_squared_torque_n2_m2_s: non_toe.squared_torque_n2_m2_s,
            peak_non_toe_torque_n_m: non_toe.peak_torque_n_m,
            integrated_s: energy.integrated_s,
            unrealizable_references: plant.unrealizable_references,
            first_unrealizable: plant
                .first_unrealizable
                .as_ref()
                .map(|(t, e)| format!("{t:.3} s: {e}"))
                .unwrap_or_default(),
            realized_cop_violations: plant.realized_cop_violations,
            min_realized_cop_margin_m: plant.min_realized_cop_margin_m,
            fell_at_s: tracked.sim.fell_at_s.unwrap_or(f64::NAN),
            qp_failures: tracked.sim.qp_failures.len(),
            reachability_relaxed: tracked.sim.reachability_relaxed,
            steps: tracked.sim.footsteps.len().saturating_sub(2),
            touchdown_lead_com_m: mean(&|x, row| x - row.com_m[0]),
            touchdown_lead_cop_m: mean(&|x, row| x - row.cop_m[0]),
        }
    }
}
