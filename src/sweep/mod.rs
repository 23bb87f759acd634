//! `walkgen sweep`, the efficiency study of thesis 3.4: a grid of 10 s forward walks (the
//! reference speeds, the CoM height profiles of (3.16), the schemes: a robot file and its
//! constraint overrides) run in parallel through the daemon's core and the multi-body plant,
//! each giving the energy criteria (3.18)-(3.19) of its joint torques, its realized speed and
//! what the whole robot could not do; written as `sweep.csv` and the figures of Figs. 3.4 and
//! 3.5, and the minima over the profiles that the thesis compares, `sweep_minima.csv` and
//! the lower envelopes of Fig. 3.4.
//!
//! - `grid.rs`: the grid file, its validation, its runs in grid order;
//! - `run.rs`: one run (the loop of `walkgen sim --plant multibody`) and its figures;
//! - `parallel.rs`: the runs on N threads, the results back in grid order;
//! - `output.rs`: `sweep.csv` and the progress line;
//! - `minima.rs`: the minima of each scheme and speed over the profiles, `sweep_minima.csv`.

pub mod grid;
pub mod minima;
pub mod output;
pub mod parallel;
pub mod run;

use std::path::{Path, PathBuf};

pub use grid::{Grid, GridError, RunSpec};
pub use minima::{MinimaRow, Minimum, minima, minima_csv};
pub use output::{ProgressPrinter, csv};
pub use parallel::{Progress, RunOutcome, default_jobs, run_grid};
pub use run::{RunMetrics, run_one, track_one};

/// Runs `grid` on `jobs` threads and writes `sweep.csv`, `sweep_minima.csv` (and, with the
/// `plots` feature, the figures) into `out` (created if missing); returns the results in grid
/// order and the files written.
pub fn sweep(
    grid: &Grid,
    out: &Path,
    jobs: usize,
    progress: &mut dyn FnMut(Progress),
) -> Result<(Vec<RunOutcome>, Vec<PathBuf>), String> {
    let results = run_grid(grid, jobs, progress);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let path = out.join("sweep.csv");
    let write = |path: PathBuf, text: String| {
        std::fs::write(&path, text)
            .map(|()| path.clone())
            .map_err(|e| format!("{}: {e}", path.display()))
    };
    let rows = minima(grid.schemes.len(), &grid.speeds_m_s, &results);
    let written = vec![
        write(path, csv(grid, &results))?,
        write(out.join("sweep_minima.csv"), minima_csv(grid, &rows))?,
    ];
    #[cfg(feature = "plots")]
    let written = {
        let mut written = written;
        written.extend(plots(grid, out, &results, &rows).map_err(|e| e.to_string())?);
        written
    };
    Ok((results, written))
}

/// Figs. 3.4 and 3.5 of `results`, a colour per scheme: in Fig. 3.4 every run a point and
/// each scheme's minima `rows` a line (every second scheme dashed), in Fig. 3.5 one line per
/// scheme and profile (every second profile dashed); a run with references the legs could
/// not realize, or a fall, is left out (the line breaks there; the CSV keeps it).
#[cfg(feature = "plots")]
fn plots(
    grid: &Grid,
    out: &Path,
    results: &[RunOutcome],
    rows: &[MinimaRow],
) -> Result<Vec<PathBuf>, crate::sim::plot::PlotError> {
    use crate::sim::plot::{SweepEnvelope, SweepPoint, SweepSeries, write_sweep_plots};
    let lines: Vec<(String, usize, bool, Vec<SweepPoint>)> = (0..grid.schemes.len())
        .flat_map(|scheme| (0..grid.profiles.len()).map(move |profile| (scheme, profile)))
        .map(|(scheme, profile)| {
            let points = results
                .iter()
                .filter(|(run, _)| run.scheme == scheme && run.profile == profile)
                .map(|(run, outcome)| {
                    let m = outcome.as_ref().ok().filter(|m| m.realizable());
                    let of = |f: fn(&RunMetrics) -> f64| m.map_or(f64::NAN, f);
                    SweepPoint {
                        reference_speed_m_s: run.speed_m_s,
                        realized_speed_m_s: of(|m| m.realized_speed_m_s),
                        squared_torque_n2_m2_s: of(|m| m.squared_torque_n2_m2_s),
                        absolute_work_j: of(|m| m.absolute_work_j),
                    }
                })
                .collect();
            let label = format!(
                "{}, {}",
                grid.schemes[scheme].name, grid.profiles[profile].name
            );
            // A colour per scheme (what the thesis compares), solid and dashed profiles.
            (label, scheme, profile % 2 == 1, points)
        })
        .collect();
    let series: Vec<SweepSeries> = lines
        .iter()
        .map(|(label, colour, dashed, points)| SweepSeries {
            label,
            points,
            colour: *colour,
            dashed: *dashed,
        })
        .collect();
    /// A scheme's envelope: (realized speed, minimum) of (3.18) and of (3.19).
    type Envelope = [Vec<(f64, f64)>; 2];
    let envelope_points: Vec<(String, Envelope)> = (0..grid.schemes.len())
        .map(|scheme| {
            // The first two of `minima::CRITERIA`: (3.18) and (3.19).
            let line = |criterion: usize| {
                rows.iter()
                    .filter(|row| row.scheme == scheme)
                    .map(|row| {
                        row.minima[criterion]
                            .map_or((f64::NAN, f64::NAN), |m| (m.realized_speed_m_s, m.value))
                    })
                    .collect()
            };
            let label = format!("{}: minimum over the profiles", grid.schemes[scheme].name);
            (label, [line(0), line(1)])
        })
        .collect();
    let envelopes: Vec<SweepEnvelope> = envelope_points
        .iter()
        .enumerate()
        .map(|(scheme, (label, [squared, work]))| SweepEnvelope {
            label,
            squared_torque: squared,
            absolute_work: work,
            colour: scheme,
            dashed: scheme % 2 == 1,
        })
        .collect();
    write_sweep_plots(out, &grid.path.display().to_string(), &series, &envelopes)
}
