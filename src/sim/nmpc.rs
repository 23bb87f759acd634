//! `walkgen sim --controller nmpc`: the 3D NMPC of chapter 4 ([`walkgen_core::nmpc`]) walking
//! the footsteps and terrain of a scenario on the 3D point-mass plant; its `[nmpc]` table and
//! `[[terrain]]` entries (docs/formats.md), the run, and `trajectory.csv` with the contact
//! forces. With the SLIP term on, the same walk is also run without it
//! (`trajectory_no_slip.csv`), for Fig. 4.4.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use walkgen_core::nmpc::walk::{Solve, initial_state, samples_per_step};
use walkgen_core::nmpc::{FootstepSequence, NmpcError, NmpcSettings, WalkRow, walk};

use super::output::OutputError;

/// The plant period, s (the project's control period).
pub const PLANT_DT_S: f64 = 0.005;

/// Header of the NMPC's `trajectory.csv`.
pub const NMPC_TRAJECTORY_HEADER: &str = "t_s,sample,step,com_x,com_y,com_z,com_vx,com_vy,com_vz,com_ax,com_ay,com_az,foot_x,foot_y,foot_z,cop_x,cop_y,f_front_left,f_front_right,f_rear_right,f_rear_left,f_sum,leg_length,qp_iterations";

/// The `[nmpc]` table of a scenario: the footsteps of the walk and overrides of
/// [`NmpcSettings`] (every key optional; the defaults are the thesis' values and ours).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NmpcTable {
    /// Footsteps of the walk (default 10).
    pub steps: Option<usize>,
    /// Forward distance between footsteps, m (default 0.2, 4.3.1).
    pub step_length_m: Option<f64>,
    /// Lateral distance between footsteps, m (default 0.2, 4.3.1).
    pub step_width_m: Option<f64>,
    /// Time on each footstep, s (default 0.8, 4.3.1); a whole number of samples.
    pub step_period_s: Option<f64>,
    /// SQP iterations per sample (default 2, the thesis; 1 is the real-time iteration).
    pub sqp_iterations: Option<usize>,
    /// `NmpcSettings::slip_weight` (beta; 0 switches SLIP off).
    pub slip_weight: Option<f64>,
    /// `NmpcSettings::slip_stiffness` (k), kg/s^2.
    pub slip_stiffness: Option<f64>,
    /// `NmpcSettings::force_rate_weight` (alpha).
    pub force_rate_weight: Option<f64>,
    /// `NmpcSettings::terminal_weight` (gamma).
    pub terminal_weight: Option<f64>,
    /// `NmpcSettings::max_force_n`, per contact point.
    pub max_force_n: Option<f64>,
    /// `NmpcSettings::sampling_period_s`.
    pub sampling_period_s: Option<f64>,
    /// `NmpcSettings::horizon` (N).
    pub horizon: Option<usize>,
    /// `NmpcSettings::mass_kg`.
    pub mass_kg: Option<f64>,
    /// `NmpcSettings::leg_length_m` (l0).
    pub leg_length_m: Option<f64>,
    /// Also run the walk without the SLIP term (default true when the SLIP term is on).
    pub compare_without_slip: Option<bool>,
}

/// A `[[terrain]]` entry: the ground height under footstep `from_step` (0-based) and every
/// later one, until the next entry.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainEntry {
    /// First footstep at this height (0-based).
    pub from_step: usize,
    /// Ground height, m.
    pub height_m: f64,
}

/// The NMPC walk a scenario describes, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct NmpcWalk {
    /// The controller's settings.
    pub settings: NmpcSettings,
    /// The footsteps.
    pub sequence: FootstepSequence,
    /// Also walk without SLIP.
    pub compare_without_slip: bool,
}

/// Largest height difference between consecutive footsteps accepted, as a fraction of the leg
/// length: beyond it the CoM would have to pass below the minimum height above the new foot
/// (`min_com_height_m`), which the model refuses anyway; the scenario says so first.
fn max_rise_m(settings: &NmpcSettings) -> f64 {
    settings.leg_length_m - settings.min_com_height_m
}

impl NmpcWalk {
    /// The walk of `table` and `terrain`; an error names the key (`nmpc.…`, `terrain[i].…`).
    pub fn of(table: &NmpcTable, terrain: &[TerrainEntry]) -> Result<Self, (String, String)> {
        let d = NmpcSettings::default();
        let settings = NmpcSettings {
            sqp_iterations: table.sqp_iterations.unwrap_or(2),
            slip_weight: table.slip_weight.unwrap_or(d.slip_weight),
            slip_stiffness: table.slip_stiffness.unwrap_or(d.slip_stiffness),
            force_rate_weight: table.force_rate_weight.unwrap_or(d.force_rate_weight),
            terminal_weight: table.terminal_weight.unwrap_or(d.terminal_weight),
            max_force_n: table.max_force_n.unwrap_or(d.max_force_n),
            sampling_period_s: table.sampling_period_s.unwrap_or(d.sampling_period_s),
            horizon: table.horizon.unwrap_or(d.horizon),
            mass_kg: table.mass_kg.unwrap_or(d.mass_kg),
            leg_length_m: table.leg_length_m.unwrap_or(d.leg_length_m),
            ..d
        };
        let nmpc_key = |e: NmpcError| match e {
            NmpcError::InvalidSetting { key, reason } => (format!("nmpc.{key}"), reason.into()),
            other => ("nmpc".to_string(), other.to_string()),
        };
        settings.validate().map_err(nmpc_key)?;
        let steps = table.steps.unwrap_or(10);
        if !(1..=1000).contains(&steps) {
            return Err((
                "nmpc.steps".into(),
                format!("must be in [1, 1000], got {steps}"),
            ));
        }
        let mut lengths = [
            ("step_length_m", table.step_length_m.unwrap_or(0.2)),
            ("step_width_m", table.step_width_m.unwrap_or(0.2)),
        ];
        for (key, v) in &mut lengths {
            if !(v.is_finite() && v.abs() <= 1.0) {
                return Err((
                    format!("nmpc.{key}"),
                    format!("must be in [-1, 1] m, got {v}"),
                ));
            }
        }
        let period = table.step_period_s.unwrap_or(0.8);
        let samples = samples_per_step(period, settings.sampling_period_s).map_err(|_| {
            (
                "nmpc.step_period_s".to_string(),
                format!(
                    "must be a whole number of sampling periods ({} s), got {period}",
                    settings.sampling_period_s
                ),
            )
        })?;
        let heights = terrain_heights(terrain, steps, max_rise_m(&settings))?;
        let sequence =
            FootstepSequence::straight(steps, lengths[0].1, lengths[1].1, &heights, samples);
        Ok(Self {
            settings,
            sequence,
            compare_without_slip: table
                .compare_without_slip
                .unwrap_or(settings.slip_weight > 0.0),
        })
    }
}

/// The ground height of each footstep from the `[[terrain]]` entries (0 before the first).
fn terrain_heights(
    terrain: &[TerrainEntry],
    steps: usize,
    max_rise: f64,
) -> Result<Vec<f64>, (String, String)> {
    let mut heights = vec![0.0; steps];
    let mut previous: Option<usize> = None;
    for (i, e) in terrain.iter().enumerate() {
        if previous.is_some_and(|p| e.from_step <= p) {
            return Err((
                format!("terrain[{i}].from_step"),
                "entries must come in increasing from_step".into(),
            ));
        }
        if e.from_step >= steps {
            return Err((
                format!("terrain[{i}].from_step"),
                format!("must be below nmpc.steps ({steps}), got {}", e.from_step),
            ));
        }
        if !(e.height_m.is_finite() && e.height_m.abs() <= 10.0) {
            return Err((
                format!("terrain[{i}].height_m"),
                format!("must be in [-10, 10] m, got {}", e.height_m),
            ));
        }
        heights[e.from_step..]
            .iter_mut()
            .for_each(|h| *h = e.height_m);
        previous = Some(e.from_step);
    }
    for (j, w) in heights.windows(2).enumerate() {
        if (w[1] - w[0]).abs() > max_rise {
            let i = terrain
                .iter()
                .position(|e| e.from_step == j + 1)
                .unwrap_or(0);
            return Err((
                format!("terrain[{i}].height_m"),
                format!(
                    "footstep {} is {:.3} m from the one before: the leg (l0 minus the minimum CoM height, {max_rise:.3} m) cannot reach it",
                    j + 1,
                    w[1] - w[0]
                ),
            ));
        }
    }
    Ok(heights)
}

/// The rows of a run: with the scenario's settings, and without SLIP when compared.
#[derive(Debug, Clone, PartialEq)]
pub struct NmpcRun {
    /// The walk with the scenario's settings.
    pub rows: Vec<WalkRow>,
    /// The same walk without the SLIP term, when compared.
    pub without_slip: Option<Vec<WalkRow>>,
}

/// Runs `walk` for `duration_s` (whole samples; after the last footstep the robot stands on
/// it). A fall is an error.
pub fn run(nmpc: &NmpcWalk, duration_s: f64) -> Result<NmpcRun, NmpcError> {
    let settings = &nmpc.settings;
    let samples = (duration_s / settings.sampling_period_s).round() as usize;
    let s0 = initial_state(&nmpc.sequence, settings);
    let rows = walk(
        settings,
        &nmpc.sequence,
        &s0,
        samples,
        PLANT_DT_S,
        Solve::RealTime,
    )?;
    let without_slip = if nmpc.compare_without_slip {
        let plain = NmpcSettings {
            slip_weight: 0.0,
            ..*settings
        };
        Some(walk(
            &plain,
            &nmpc.sequence,
            &s0,
            samples,
            PLANT_DT_S,
            Solve::RealTime,
        )?)
    } else {
        None
    };
    Ok(NmpcRun { rows, without_slip })
}

/// The text of the NMPC's `trajectory.csv` (columns: docs/formats.md).
pub fn trajectory_csv(rows: &[WalkRow]) -> String {
    let mut s = String::with_capacity(rows.len() * 300);
    s.push_str(NMPC_TRAJECTORY_HEADER);
    s.push('\n');
    for r in rows {
        let (c, p) = (&r.state, &r.foot.center);
        let cop = r.cop.map_or([f64::NAN; 2], |v| [v.x, v.y]);
        let leg = (r.state.fixed_rows::<3>(0) - p).norm();
        let _ = write!(s, "{},{},{}", r.time_s, r.sample, r.step);
        for v in c.iter().chain(r.acceleration.iter()).chain(p.iter()) {
            let _ = write!(s, ",{v}");
        }
        for v in cop.iter().chain(r.forces.iter()) {
            let _ = write!(s, ",{v}");
        }
        let _ = writeln!(s, ",{},{leg},{}", r.force_sum, r.qp_iterations);
    }
    s
}

/// Writes `trajectory.csv` (and `trajectory_no_slip.csv`) into `dir` (created if needed).
pub fn write_run(dir: &Path, run: &NmpcRun) -> Result<Vec<PathBuf>, OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files = vec![(dir.join("trajectory.csv"), &run.rows)];
    if let Some(plain) = &run.without_slip {
        files.push((dir.join("trajectory_no_slip.csv"), plain));
    }
    files
        .into_iter()
        .map(|(path, rows)| {
            std::fs::write(&path, trajectory_csv(rows)).map_err(|source| OutputError {
                path: path.clone(),
                source,
            })?;
            Ok(path)
        })
        .collect()
}

/// The peak of the force sum around each change of support (the sample before and the two
/// after), N: the quantity of Fig. 4.4.
pub fn change_peaks(rows: &[WalkRow], sequence: &FootstepSequence) -> Vec<f64> {
    let sps = sequence.samples_per_step;
    (1..sequence.feet.len())
        .filter_map(|j| {
            let first = j * sps;
            rows.iter()
                .filter(|r| r.sample + 1 >= first && r.sample < first + 2)
                .map(|r| r.force_sum)
                .reduce(f64::max)
        })
        .collect()
}
