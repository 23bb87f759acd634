//! The figures of `walkgen sweep` (thesis 3.4): `fig_3_4_energy`, each energy criterion,
//! (3.18) and (3.19), against the realized speed, every run a point and each scheme's lower
//! envelope (its minima over the profiles, `sweep_minima.csv`) a line, as the thesis draws
//! it; and `fig_3_5_speed`, the realized speed against the reference speed, one line per
//! scheme and height profile.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::DrawResult;
use super::data::{Span, caption};
use super::panels::{Panel, PanelLine, Panels};
use super::style::FIGURE_SIZE;
use super::{Figure, PlotError, write_figure};

/// One run of a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    /// The forward reference speed, m/s.
    pub reference_speed_m_s: f64,
    /// The realized mean speed, m/s (NaN: not measured, the line breaks).
    pub realized_speed_m_s: f64,
    /// (3.18), N² m² s.
    pub squared_torque_n2_m2_s: f64,
    /// (3.19), joules.
    pub absolute_work_j: f64,
}

/// One line of both figures: a scheme under a height profile.
#[derive(Debug, Clone, Copy)]
pub struct SweepSeries<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// Its runs, in reference-speed order.
    pub points: &'a [SweepPoint],
    /// Colour index.
    pub colour: usize,
    /// Dashed rather than solid.
    pub dashed: bool,
}

/// A scheme's lower envelope in Fig. 3.4: for each reference speed, the least value of each
/// criterion over the profiles at the realized speed of its run.
#[derive(Debug, Clone, Copy)]
pub struct SweepEnvelope<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// (realized speed m/s, (3.18) N² m² s), in reference-speed order.
    pub squared_torque: &'a [(f64, f64)],
    /// (realized speed m/s, (3.19) J), in reference-speed order.
    pub absolute_work: &'a [(f64, f64)],
    /// Colour index (the scheme's points have the same).
    pub colour: usize,
    /// Dashed rather than solid.
    pub dashed: bool,
}

struct EnergyFigure(Panels);
struct SpeedFigure(Panels);

/// Writes `fig_3_4_energy` (the points of `series`, the lines of `envelopes`) and
/// `fig_3_5_speed` (the lines of `series`), each as `.svg` and `.png`, into `dir` (created if
/// missing); `title` goes in front of the captions. Both are prepared before a file is
/// written.
pub fn write_sweep_plots(
    dir: &Path,
    title: &str,
    series: &[SweepSeries],
    envelopes: &[SweepEnvelope],
) -> Result<Vec<PathBuf>, PlotError> {
    super::style::register_font();
    let no_data = |figure| move || PlotError::NoData { figure };
    let all = || series.iter().flat_map(|s| s.points.iter());
    let realized = Span::of(all().map(|p| p.realized_speed_m_s))
        .ok_or_else(no_data("fig_3_4_energy"))?
        .padded(0.03, 0.01);
    let reference = Span::of(all().map(|p| p.reference_speed_m_s))
        .ok_or_else(no_data("fig_3_5_speed"))?
        .padded(0.03, 0.01);
    let lines = |y: &dyn Fn(&SweepPoint) -> (f64, f64)| {
        series
            .iter()
            .map(|s| PanelLine::of(s.points.iter().map(y), s.colour, s.dashed, s.label))
            .collect()
    };
    // Fig. 3.4: the runs as points (one legend entry per envelope), the envelopes over them.
    let points_and_envelopes =
        |y: &dyn Fn(&SweepPoint) -> (f64, f64),
         envelope: &dyn Fn(&SweepEnvelope) -> Vec<(f64, f64)>| {
            let points = series
                .iter()
                .map(|s| PanelLine::points(s.points.iter().map(y), s.colour, ""));
            let envelopes = envelopes
                .iter()
                .map(|e| PanelLine::of(envelope(e), e.colour, e.dashed, e.label));
            points.chain(envelopes).collect()
        };
    let energy = EnergyFigure(Panels {
        caption: caption(title, "energy against realized speed (Fig. 3.4)"),
        x: realized,
        x_desc: "realized speed [m/s]",
        panels: vec![
            Panel::from_zero(
                "(3.18) sum of squared torques [10^3 N^2 m^2 s]",
                points_and_envelopes(
                    &|p| (p.realized_speed_m_s, 1e-3 * p.squared_torque_n2_m2_s),
                    &|e| {
                        e.squared_torque
                            .iter()
                            .map(|(x, y)| (*x, 1e-3 * y))
                            .collect()
                    },
                ),
            )
            .ok_or_else(no_data("fig_3_4_energy"))?,
            Panel::from_zero(
                "(3.19) absolute work [J]",
                points_and_envelopes(&|p| (p.realized_speed_m_s, p.absolute_work_j), &|e| {
                    e.absolute_work.to_vec()
                }),
            )
            .ok_or_else(no_data("fig_3_4_energy"))?,
        ],
    });
    let speed = SpeedFigure(Panels {
        caption: caption(title, "realized against reference speed (Fig. 3.5)"),
        x: reference,
        x_desc: "reference speed [m/s]",
        panels: vec![
            Panel::from_zero(
                "realized speed [m/s]",
                lines(&|p| (p.reference_speed_m_s, p.realized_speed_m_s)),
            )
            .ok_or_else(no_data("fig_3_5_speed"))?,
        ],
    });
    std::fs::create_dir_all(dir).map_err(|source| PlotError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::with_capacity(4);
    written.extend(write_figure(dir, &energy)?);
    written.extend(write_figure(dir, &speed)?);
    Ok(written)
}

impl Figure for EnergyFigure {
    const STEM: &'static str = "fig_3_4_energy";

    fn size(&self) -> (u32, u32) {
        FIGURE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        self.0.draw(root)
    }
}

impl Figure for SpeedFigure {
    const STEM: &'static str = "fig_3_5_speed";

    fn size(&self) -> (u32, u32) {
        FIGURE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        self.0.draw(root)
    }
}
