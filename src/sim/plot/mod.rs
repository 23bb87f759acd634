//! The figures of a run, drawn from what [`crate::sim::record`] holds. [`write_plots`] writes
//! each figure twice, as SVG and as PNG, with the same drawing code (generic over the plotters
//! backend):
//!
//! - `top_view`: Fig. 2.2 (left) of Herdt's thesis. Top view at equal axis scale: footprints
//!   (sole rectangles at every foot placement, the two initial feet included), ankle paths,
//!   CoP path and CoM path.
//! - `speed`: Fig. 2.2 (right) / Fig. 2.5. Forward and lateral CoM speed over time, the mean
//!   velocity over the horizon of every replan and the reference (turned from the trunk frame
//!   into the world frame).
//! - `reachability_sagittal` ([`write_reachability_plot`], `walkgen robot polyhedra --plot`):
//!   Fig. 3.2, a sagittal cut of a sole's CoM reachability polyhedron over its samples.
//! - `cop`: CoP and CoM, x and y over time, over bands that show the support phase and the
//!   extent of the support polygon (the sole of the support foot, both soles in double
//!   support), so the CoP can be seen inside the foot.
//! - `com_height` and `force_sum` (`nmpc.rs`, [`write_nmpc_plots`]): Fig. 4.3 and 4.4, the
//!   runs of `walkgen sim --controller nmpc`.
//!
//! And, for a speed sweep rather than a run ([`write_cop_error_plot`]), `cop_error`: the RMS
//! of the planned minus the realized CoP against the walking speed (App. C); for
//! `walkgen sweep` ([`write_sweep_plots`]), `fig_3_4_energy` (the energy criteria (3.18) and
//! (3.19) against the realized speed, every run a point, each scheme's minima over the
//! profiles a line) and `fig_3_5_speed` (realized against reference speed), one line per
//! scheme and height profile (`sweep.rs`; `panels.rs` draws them and
//! `cop_error`).
//! - `vertical`: under a CoM height profile (chapter 3, (3.16)), the CoM height and its
//!   vertical velocity over time; written only when the height varies.
//!
//! Non-finite values are skipped (lines are broken there). A figure with nothing finite to
//! draw is an error naming the figure; no file is written then.
//!
//! One file per figure (`top_view.rs`, `speed.rs`, `cop.rs`, `vertical.rs`) holds its data preparation and
//! drawing; `chart.rs` the drawing they share (chart layout, grid, series, legend, the stacked
//! time panels of `speed` and `cop`); `style.rs` sizes, colours and the bundled font
//! (`fonts/`); `text.rs` how text is measured and drawn; `data.rs` spans and polylines of finite
//! values. This file holds the input, the errors and the writing of each figure to both
//! backends.

mod chart;
mod cop;
mod cop_error;
mod data;
mod nmpc;
mod panels;
mod reachability;
mod speed;
mod style;
mod sweep;
mod text;
mod top_view;
mod vertical;

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::robot::SoleGeometry;
use crate::sim::record::{FootstepRecord, HorizonMean, PlannedFootholdRecord, TrajectoryRow};

pub use cop_error::{CopErrorSeries, write_cop_error_plot};
pub use sweep::{SweepEnvelope, SweepPoint, SweepSeries, write_sweep_plots};

use chart::DrawResult;
use cop::CopFigure;
use reachability::ReachabilityFigure;
pub use reachability::ReachabilityPlotInput;
use speed::SpeedFigure;
use text::BundledText;
use top_view::TopView;
use vertical::VerticalFigure;

pub use nmpc::{NmpcPlotInput, write_nmpc_plots};

/// Why the figures could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A figure has no finite data to draw (empty input, or only NaN values).
    #[error("figure `{figure}`: no finite data to plot")]
    NoData {
        /// File stem of the figure (`top_view`, `speed`, `cop` or `vertical`).
        figure: &'static str,
    },
    /// The output directory could not be created.
    #[error("cannot create the plot directory {path}: {source}")]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The plotters backend failed while drawing or writing a file.
    #[error("cannot draw {path}: {message}")]
    Backend {
        /// The output file.
        path: PathBuf,
        /// The backend error message.
        message: String,
    },
}

/// What the figures are drawn from.
#[derive(Debug, Clone, Copy)]
pub struct PlotInput<'a> {
    /// One row per control period, in time order.
    pub rows: &'a [TrajectoryRow],
    /// The foot placements, the two initial feet included.
    pub footsteps: &'a [FootstepRecord],
    /// The footholds of the footstep plans taken.
    pub planned: &'a [PlannedFootholdRecord],
    /// The mean CoM velocity over the horizon of every replan, in time order.
    pub horizon_means: &'a [HorizonMean],
    /// Sole rectangle, to draw the footprints and the support polygons.
    pub sole: SoleGeometry,
    /// Title put in front of every figure caption (for example the scenario name).
    pub title: &'a str,
}

/// Writes `top_view`, `speed` and `cop` (and `vertical` when the CoM height varies), each as
/// `.svg` and `.png`, into `dir` (created if missing) and returns the paths written. All figures are prepared before any file is
/// written, so on [`PlotError::NoData`] nothing is written.
pub fn write_plots(dir: &Path, input: &PlotInput) -> Result<Vec<PathBuf>, PlotError> {
    style::register_font();
    let top_view = TopView::prepare(input)?;
    let speed = SpeedFigure::prepare(input)?;
    let cop = CopFigure::prepare(input)?;
    let vertical = VerticalFigure::prepare(input)?;
    std::fs::create_dir_all(dir).map_err(|source| PlotError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::with_capacity(6);
    written.extend(write_figure(dir, &top_view)?);
    written.extend(write_figure(dir, &speed)?);
    written.extend(write_figure(dir, &cop)?);
    if let Some(vertical) = &vertical {
        written.extend(write_figure(dir, vertical)?);
    }
    Ok(written)
}

/// Writes `reachability_sagittal` (Fig. 3.2: a sagittal cut of a CoM reachability polyhedron
/// over its samples), as `.svg` and `.png`, into `dir` (created if missing).
pub fn write_reachability_plot(
    dir: &Path,
    input: &ReachabilityPlotInput,
) -> Result<[PathBuf; 2], PlotError> {
    style::register_font();
    let figure = ReachabilityFigure::prepare(input)?;
    std::fs::create_dir_all(dir).map_err(|source| PlotError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    write_figure(dir, &figure)
}

/// A prepared figure, drawable on any backend.
trait Figure {
    /// File stem and name in errors.
    const STEM: &'static str;

    /// Figure size, pixels.
    fn size(&self) -> (u32, u32);

    /// Draws the figure on a white `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Writes `figure` as `<STEM>.svg` and `<STEM>.png` into `dir`.
fn write_figure<F: Figure>(dir: &Path, figure: &F) -> Result<[PathBuf; 2], PlotError> {
    let svg = dir.join(format!("{}.svg", F::STEM));
    render(
        &svg,
        figure,
        BundledText::vector(SVGBackend::new(&svg, figure.size())).into_drawing_area(),
    )?;
    let png = dir.join(format!("{}.png", F::STEM));
    render(
        &png,
        figure,
        BundledText::raster(BitMapBackend::new(&png, figure.size())).into_drawing_area(),
    )?;
    Ok([svg, png])
}

/// Draws `figure` on `root` and writes the file, naming `path` in the error.
fn render<DB: DrawingBackend, F: Figure>(
    path: &Path,
    figure: &F,
    root: DrawingArea<DB, Shift>,
) -> Result<(), PlotError> {
    root.fill(&WHITE)
        .and_then(|()| figure.draw(&root))
        .and_then(|()| root.present())
        .map_err(|e| PlotError::Backend {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
}
