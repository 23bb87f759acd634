//! `cop_error`: App. C's claim as a figure, the RMS of the planned minus the realized CoP
//! against the walking speed, x and y panels, one line per CoP model and robot
//! (`examples/cop_error_vs_speed.rs`, README "The three-point-mass model").

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::DrawResult;
use super::data::{Span, caption};
use super::panels::{Panel, PanelLine, Panels};
use super::style::FIGURE_SIZE;
use super::{Figure, PlotError, write_figure};

/// One line of the figure: a model on a robot.
#[derive(Debug, Clone, Copy)]
pub struct CopErrorSeries<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// `(speed m/s, [RMS x, RMS y] metres)`, in speed order; a NaN breaks the line (a walk
    /// that could not be measured).
    pub points: &'a [(f64, [f64; 2])],
    /// Colour index (one colour per CoP model).
    pub colour: usize,
    /// Dashed (a second robot) rather than solid.
    pub dashed: bool,
}

struct CopErrorFigure(Panels);

/// Writes `cop_error.svg` and `cop_error.png` into `dir` (created if missing); `title` goes in
/// front of the caption.
pub fn write_cop_error_plot(
    dir: &Path,
    title: &str,
    series: &[CopErrorSeries],
) -> Result<[PathBuf; 2], PlotError> {
    super::style::register_font();
    let no_data = || PlotError::NoData {
        figure: "cop_error",
    };
    let speed =
        Span::of(series.iter().flat_map(|s| s.points.iter().map(|p| p.0))).ok_or_else(no_data)?;
    let panel = |k: usize, y_desc| {
        let lines = series
            .iter()
            .map(|s| {
                let points = s.points.iter().map(|(v, e)| (*v, 1e3 * e[k]));
                PanelLine::of(points, s.colour, s.dashed, s.label)
            })
            .collect();
        Panel::from_zero(y_desc, lines).ok_or_else(no_data)
    };
    let figure = CopErrorFigure(Panels {
        caption: caption(title, "planned minus realized CoP, RMS"),
        x: speed.padded(0.03, 0.01),
        x_desc: "speed [m/s]",
        panels: vec![panel(0, "RMS x [mm]")?, panel(1, "RMS y [mm]")?],
    });
    std::fs::create_dir_all(dir).map_err(|source| PlotError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    write_figure(dir, &figure)
}

impl Figure for CopErrorFigure {
    const STEM: &'static str = "cop_error";

    fn size(&self) -> (u32, u32) {
        FIGURE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        self.0.draw(root)
    }
}
