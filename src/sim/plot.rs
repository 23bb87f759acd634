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
//! - `cop`: CoP and CoM, x and y over time, over bands that show the support phase and the
//!   extent of the support polygon (the sole of the support foot, both soles in double
//!   support), so the CoP can be seen inside the foot.
//!
//! Non-finite values are skipped (lines are broken there). A figure with nothing finite to
//! draw is an error naming the figure; no file is written then.

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::geometry::{ConvexPolygon, Pose2, Vec2, rotate};
use crate::robot::{Foot, SoleGeometry};
use crate::sim::record::{FootPose, FootstepRecord, HorizonMean, SupportLabel, TrajectoryRow};

/// Why the figures could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A figure has no finite data to draw (empty input, or only NaN values).
    #[error("figure `{figure}`: no finite data to plot")]
    NoData {
        /// File stem of the figure (`top_view`, `speed` or `cop`).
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
    /// The mean CoM velocity over the horizon of every replan, in time order.
    pub horizon_means: &'a [HorizonMean],
    /// Sole rectangle, to draw the footprints and the support polygons.
    pub sole: SoleGeometry,
    /// Title put in front of every figure caption (for example the scenario name).
    pub title: &'a str,
}

/// Writes `top_view`, `speed` and `cop`, each as `.svg` and `.png`, into `dir` (created if
/// missing) and returns the six paths written. All figures are prepared before any file is
/// written, so on [`PlotError::NoData`] nothing is written.
pub fn write_plots(dir: &Path, input: &PlotInput) -> Result<Vec<PathBuf>, PlotError> {
    let top_view = TopView::prepare(input)?;
    let speed = SpeedFigure::prepare(input)?;
    let cop = CopFigure::prepare(input)?;
    std::fs::create_dir_all(dir).map_err(|source| PlotError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::with_capacity(6);
    written.extend(write_figure(dir, &top_view)?);
    written.extend(write_figure(dir, &speed)?);
    written.extend(write_figure(dir, &cop)?);
    Ok(written)
}

// ---------------------------------------------------------------------------------------------
// Layout and style constants.

/// Default figure size, pixels.
const FIGURE_SIZE: (u32, u32) = (1000, 700);
/// Smallest and largest height of the top view, whose height follows the aspect of the walk,
/// pixels.
const TOP_VIEW_HEIGHT: (u32, u32) = (500, 900);
/// Estimated height of a caption, pixels (only used to choose the top view height).
const CAPTION_HEIGHT_ESTIMATE: u32 = 40;
/// Margin around every chart, pixels.
const MARGIN: u32 = 12;
/// Height of the x label area (tick labels and axis description), pixels.
const X_LABEL_AREA: u32 = 45;
/// Width of the y label area, pixels.
const Y_LABEL_AREA: u32 = 70;
/// Font family.
const FONT: &str = "sans-serif";
/// Font sizes: caption, panel tick labels, axis descriptions, legend.
const CAPTION_FONT_SIZE: u32 = 24;
const TICK_FONT_SIZE: u32 = 15;
const AXIS_DESC_FONT_SIZE: u32 = 17;
const LEGEND_FONT_SIZE: u32 = 15;
/// Dash length and gap of dashed lines, pixels.
const DASH: u32 = 6;
const DASH_GAP: u32 = 4;
/// Length of a line sample in a legend, pixels.
const LEGEND_SAMPLE: i32 = 24;
/// Approximate size of a legend box as fractions of the plotting area (width, height).
const LEGEND_BOX: (f64, f64) = (0.3, 0.35);

const FOOTPRINT_GREY: RGBColor = RGBColor(110, 110, 110);
const ANKLE_GREY: RGBColor = RGBColor(150, 150, 150);
const COM_RED: RGBColor = RGBColor(220, 30, 30);
const MEAN_GREEN: RGBColor = RGBColor(0, 150, 0);
const REFERENCE_BLUE: RGBColor = RGBColor(30, 60, 220);
const LEFT_BAND: RGBColor = RGBColor(60, 120, 230);
const RIGHT_BAND: RGBColor = RGBColor(240, 140, 30);
const DOUBLE_BAND: RGBColor = RGBColor(120, 120, 120);
/// Opacity of the support bands.
const BAND_ALPHA: f64 = 0.2;

/// A point of a chart: (x, y) in data units.
type Point = (f64, f64);
/// Polylines of finite points; a line is broken wherever a value is not finite.
type Lines = Vec<Vec<Point>>;
/// A chart with two `f64` axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// Result of drawing on a backend.
type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

// ---------------------------------------------------------------------------------------------
// Writing a figure to both backends.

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
        SVGBackend::new(&svg, figure.size()).into_drawing_area(),
    )?;
    let png = dir.join(format!("{}.png", F::STEM));
    render(
        &png,
        figure,
        BitMapBackend::new(&png, figure.size()).into_drawing_area(),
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

// ---------------------------------------------------------------------------------------------
// Small data helpers.

/// A closed interval of finite values.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Span {
    lo: f64,
    hi: f64,
}

impl Span {
    /// The smallest interval holding the finite `values`; `None` when there is none.
    fn of(values: impl IntoIterator<Item = f64>) -> Option<Span> {
        values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(None, |acc: Option<Span>, v| {
                Some(match acc {
                    Some(s) => Span {
                        lo: s.lo.min(v),
                        hi: s.hi.max(v),
                    },
                    None => Span { lo: v, hi: v },
                })
            })
    }

    /// The smallest interval holding both.
    fn union(self, other: Span) -> Span {
        Span {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// Widened by `fraction` of the width on each side, and to at least `min_half_width` on
    /// each side of the centre (so that a constant signal still gets a range).
    fn padded(self, fraction: f64, min_half_width: f64) -> Span {
        let pad = fraction * self.width();
        let half = (0.5 * self.width() + pad).max(min_half_width);
        self.centred(2.0 * half)
    }

    /// The interval of `width` with the same centre.
    fn centred(self, width: f64) -> Span {
        let c = 0.5 * (self.lo + self.hi);
        Span {
            lo: c - 0.5 * width,
            hi: c + 0.5 * width,
        }
    }

    fn width(self) -> f64 {
        self.hi - self.lo
    }

    fn range(self) -> Range<f64> {
        self.lo..self.hi
    }
}

/// The interval of a union of optional intervals.
fn union_all(spans: impl IntoIterator<Item = Option<Span>>) -> Option<Span> {
    spans.into_iter().flatten().reduce(Span::union)
}

/// The span of the x (first) and y (second) coordinates of all points of `lines`.
fn lines_span(lines: &[Vec<Point>]) -> (Option<Span>, Option<Span>) {
    let points = || lines.iter().flatten();
    (
        Span::of(points().map(|p| p.0)),
        Span::of(points().map(|p| p.1)),
    )
}

/// Splits `points` into polylines of finite points, dropping the non-finite ones.
fn finite_lines(points: impl IntoIterator<Item = Point>) -> Lines {
    let mut lines: Lines = vec![Vec::new()];
    for p in points {
        if p.0.is_finite() && p.1.is_finite() {
            if let Some(line) = lines.last_mut() {
                line.push(p);
            }
        } else if lines.last().is_some_and(|l| !l.is_empty()) {
            lines.push(Vec::new());
        }
    }
    lines.retain(|l| !l.is_empty());
    lines
}

/// The world pose of a recorded foot.
fn foot_pose(pose: &FootPose) -> Pose2 {
    Pose2::new(pose.x_m, pose.y_m, pose.yaw_rad)
}

/// The sole polygon of `foot` placed at `pose`, in the world frame.
fn sole_in_world(sole: &SoleGeometry, foot: Foot, pose: &Pose2) -> ConvexPolygon {
    sole.polygon(foot, 0.0).to_world(pose)
}

/// The reference velocity of a row in the world frame: R(trunk yaw) * (vx, vy).
fn reference_world(row: &TrajectoryRow) -> Vec2 {
    rotate(Vec2::new(row.command[0], row.command[1]), row.trunk_yaw_rad)
}

/// The caption of a figure: the run title, then what the figure shows.
fn caption(title: &str, what: &str) -> String {
    if title.is_empty() {
        what.to_string()
    } else {
        format!("{title} — {what}")
    }
}

// ---------------------------------------------------------------------------------------------
// Shared chart drawing.

/// The chart layout shared by all panels (margins and label areas).
fn chart_builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    builder
}

/// Builds a chart over `x` and `y` on `area`.
fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: Span,
    y: Span,
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    chart_builder(area).build_cartesian_2d(x.range(), y.range())
}

/// Draws the grid, ticks and axis descriptions (`x_desc` left out when empty).
fn draw_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x_desc: &str,
    y_desc: &str,
) -> DrawResult<DB> {
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(y_desc)
        .label_style((FONT, TICK_FONT_SIZE))
        .axis_desc_style((FONT, AXIS_DESC_FONT_SIZE))
        .bold_line_style(RGBColor(205, 205, 205))
        .light_line_style(RGBColor(238, 238, 238))
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label);
    if !x_desc.is_empty() {
        mesh.x_desc(x_desc);
    }
    mesh.draw()
}

/// A tick label, in plotters' default format but without the `-0.0` of rounding noise.
fn tick_label(value: &f64) -> String {
    let value = if value.abs() < 1e-9 { 0.0 } else { *value };
    <RangedCoordf64 as ValueFormatter<f64>>::format(&value)
}

/// Draws the legend of the labelled series at `position`.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> DrawResult<DB> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, LEGEND_FONT_SIZE))
        .draw()
}

/// Draws `lines` as solid polylines (lone points as dots), with a legend entry when `label`
/// is not empty.
fn draw_solid<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    lines: &[Vec<Point>],
    style: ShapeStyle,
    label: &str,
) -> DrawResult<DB> {
    let lines = drawable_lines(chart, lines, style);
    // A polyline of one point draws nothing: mark lone points with a dot.
    let lone = lines.iter().filter(|l| l.len() == 1).flatten();
    chart.draw_series(lone.map(|p| Circle::new(*p, 2, style.filled())))?;
    let anno = chart.draw_series(lines.into_iter().map(|l| PathElement::new(l, style)))?;
    if !label.is_empty() {
        anno.label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + LEGEND_SAMPLE, y)], style));
    }
    Ok(())
}

/// Draws `lines` as dashed polylines, with a legend entry when `label` is not empty.
fn draw_dashed<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    lines: &[Vec<Point>],
    style: ShapeStyle,
    label: &str,
) -> DrawResult<DB> {
    let lines = drawable_lines(chart, lines, style);
    let anno = chart.draw_series(
        lines
            .into_iter()
            .map(|l| DashedPathElement::new(l, DASH, DASH_GAP, style)),
    )?;
    if !label.is_empty() {
        anno.label(label).legend(move |(x, y)| {
            DashedPathElement::new(vec![(x, y), (x + LEGEND_SAMPLE, y)], DASH, DASH_GAP, style)
        });
    }
    Ok(())
}

/// Draws filled polygons with one legend entry `label` (none when there is no polygon).
fn draw_filled<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    polygons: &[&Vec<Point>],
    style: ShapeStyle,
    label: &str,
) -> DrawResult<DB> {
    if polygons.is_empty() {
        return Ok(());
    }
    let anno = chart.draw_series(polygons.iter().map(|p| Polygon::new((*p).clone(), style)))?;
    anno.label(label)
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + LEGEND_SAMPLE, y + 6)], style));
    Ok(())
}

/// Lines ready to draw with `style`. Lines wider than one pixel are turned into polygons by
/// the bitmap rasterizer, whose joins spike far out where a line nearly reverses on itself;
/// such lines are split at those points (nothing is dropped).
fn drawable_lines<'a, DB: DrawingBackend + 'a>(
    chart: &Chart<'a, DB>,
    lines: &[Vec<Point>],
    style: ShapeStyle,
) -> Lines {
    if style.stroke_width <= 1 {
        return lines.to_vec();
    }
    let pixel = |p: &Point| chart.backend_coord(p);
    lines
        .iter()
        .flat_map(|l| split_hairpins(l, pixel))
        .collect()
}

/// Cosine of the smallest angle between two consecutive segments (in pixels) kept in one line.
const HAIRPIN_COS: f64 = 0.75;

/// Splits `line` where, in pixel coordinates given by `pixel`, two consecutive segments meet
/// at an angle sharper than about 40 degrees. The split point ends one piece and starts the
/// next; points falling on the pixel of the previous one are skipped.
fn split_hairpins(line: &[Point], pixel: impl Fn(&Point) -> (i32, i32)) -> Lines {
    let mut pieces: Lines = Vec::new();
    let mut piece: Vec<(Point, (i32, i32))> = Vec::new();
    for p in line {
        let px = pixel(p);
        if piece.last().is_some_and(|last| last.1 == px) {
            continue;
        }
        if let [.., a, b] = piece.as_slice()
            && is_hairpin(a.1, b.1, px)
        {
            let b = *b;
            pieces.push(piece.drain(..).map(|q| q.0).collect());
            piece.push(b);
        }
        piece.push((*p, px));
    }
    pieces.push(piece.into_iter().map(|q| q.0).collect());
    pieces.retain(|l| !l.is_empty());
    pieces
}

/// True when the segments a-b and b-c nearly fold back onto each other at b.
fn is_hairpin(a: (i32, i32), b: (i32, i32), c: (i32, i32)) -> bool {
    let u = (f64::from(a.0 - b.0), f64::from(a.1 - b.1));
    let v = (f64::from(c.0 - b.0), f64::from(c.1 - b.1));
    let norms = u.0.hypot(u.1) * v.0.hypot(v.1);
    norms > 0.0 && (u.0 * v.0 + u.1 * v.1) / norms > HAIRPIN_COS
}

/// The legend corner of a chart over `x` and `y` that covers the fewest points of `lines`.
fn quietest_corner<'l>(
    lines: impl IntoIterator<Item = &'l Vec<Point>>,
    x: Span,
    y: Span,
) -> SeriesLabelPosition {
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let mut counts = [0usize; 4];
    for p in lines.into_iter().flatten() {
        let fx = (p.0 - x.lo) / x.width();
        let fy = (p.1 - y.lo) / y.width();
        for (count, (_, right, upper)) in counts.iter_mut().zip(&corners) {
            let in_x = if *right {
                fx > 1.0 - LEGEND_BOX.0
            } else {
                fx < LEGEND_BOX.0
            };
            let in_y = if *upper {
                fy > 1.0 - LEGEND_BOX.1
            } else {
                fy < LEGEND_BOX.1
            };
            *count += usize::from(in_x && in_y);
        }
    }
    let best = (0..corners.len()).min_by_key(|&i| counts[i]).unwrap_or(0);
    corners[best].0.clone()
}

/// A panel over time, stacked with others in one figure.
trait TimePanel {
    /// Draws the panel on `area` over the time span `t`; `x_desc` is empty except on the
    /// bottom panel.
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB>;
}

/// Draws `panels` stacked under `caption`, sharing the time span `t`; only the bottom panel
/// carries the time axis description.
fn draw_time_panels<DB: DrawingBackend, P: TimePanel>(
    root: &DrawingArea<DB, Shift>,
    caption: &str,
    t: Span,
    panels: &[P],
) -> DrawResult<DB> {
    let area = root.titled(caption, (FONT, CAPTION_FONT_SIZE))?;
    let areas = area.split_evenly((panels.len(), 1));
    for (i, (panel_area, panel)) in areas.iter().zip(panels).enumerate() {
        let bottom = i + 1 == panels.len();
        panel.draw(panel_area, t, if bottom { "t [s]" } else { "" })?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Top view (Fig. 2.2 left).

/// The prepared top view.
struct TopView {
    caption: String,
    /// Closed outlines of the footprints.
    footprints: Lines,
    left_ankle: Lines,
    right_ankle: Lines,
    cop: Lines,
    com: Lines,
    /// Padded data extent (before equalizing the scale).
    x: Span,
    y: Span,
}

impl TopView {
    /// Collects the footprints and paths.
    fn prepare(input: &PlotInput) -> Result<TopView, PlotError> {
        let rows = input.rows;
        let footprints: Lines = input
            .footsteps
            .iter()
            .flat_map(|f| footprint_outline(&input.sole, f))
            .collect();
        let left_ankle = finite_lines(rows.iter().map(|r| (r.left.x_m, r.left.y_m)));
        let right_ankle = finite_lines(rows.iter().map(|r| (r.right.x_m, r.right.y_m)));
        let cop = finite_lines(rows.iter().map(|r| (r.cop_m[0], r.cop_m[1])));
        let com = finite_lines(rows.iter().map(|r| (r.com_m[0], r.com_m[1])));
        let spans: Vec<_> = [&footprints, &left_ankle, &right_ankle, &cop, &com]
            .into_iter()
            .map(|l| lines_span(l))
            .collect();
        let x = union_all(spans.iter().map(|s| s.0));
        let y = union_all(spans.iter().map(|s| s.1));
        let (Some(x), Some(y)) = (x, y) else {
            return Err(PlotError::NoData { figure: Self::STEM });
        };
        Ok(TopView {
            caption: caption(input.title, "top view"),
            footprints,
            left_ankle,
            right_ankle,
            cop,
            com,
            x: x.padded(0.04, 0.1),
            y: y.padded(0.04, 0.1),
        })
    }
}

/// The closed outline of the sole at a foot placement; `None` when the pose is not finite.
fn footprint_outline(sole: &SoleGeometry, step: &FootstepRecord) -> Option<Vec<Point>> {
    if !(step.x_m.is_finite() && step.y_m.is_finite() && step.yaw_rad.is_finite()) {
        return None;
    }
    let pose = Pose2::new(step.x_m, step.y_m, step.yaw_rad);
    let polygon = sole_in_world(sole, step.foot, &pose);
    let vertices = polygon.vertices();
    let mut outline: Vec<Point> = vertices.iter().map(|v| (v.x, v.y)).collect();
    outline.extend(vertices.first().map(|v| (v.x, v.y)));
    Some(outline)
}

/// Widens `x` or `y` about its centre so that one metre spans as many pixels along x as along
/// y on a plotting area of `px` pixels (width, height).
fn equal_scale(x: Span, y: Span, px: (f64, f64)) -> (Span, Span) {
    let metres_per_pixel = (x.width() / px.0).max(y.width() / px.1);
    (
        x.centred(metres_per_pixel * px.0),
        y.centred(metres_per_pixel * px.1),
    )
}

/// The pixel extent (width, height) of the plotting area the chart layout leaves on `area`.
fn plotting_extent<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
) -> Result<(f64, f64), DrawingAreaErrorKind<DB::ErrorType>> {
    let probe = build_chart(area, Span { lo: 0.0, hi: 1.0 }, Span { lo: 0.0, hi: 1.0 })?;
    let px = probe.plotting_area().get_x_axis_pixel_range();
    let py = probe.plotting_area().get_y_axis_pixel_range();
    let w = f64::from((px.end - px.start).abs().max(1));
    let h = f64::from((py.end - py.start).abs().max(1));
    Ok((w, h))
}

impl Figure for TopView {
    const STEM: &'static str = "top_view";

    /// The width is fixed; the height follows the aspect of the walk, within bounds.
    fn size(&self) -> (u32, u32) {
        let width = FIGURE_SIZE.0;
        let plot_w = f64::from(width - 2 * MARGIN - Y_LABEL_AREA);
        let overhead_h = f64::from(2 * MARGIN + X_LABEL_AREA + CAPTION_HEIGHT_ESTIMATE);
        let wanted = overhead_h + plot_w * self.y.width() / self.x.width();
        let height = wanted.clamp(f64::from(TOP_VIEW_HEIGHT.0), f64::from(TOP_VIEW_HEIGHT.1));
        (width, height.round() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let area = root.titled(&self.caption, (FONT, CAPTION_FONT_SIZE))?;
        let (x, y) = equal_scale(self.x, self.y, plotting_extent(&area)?);
        let mut chart = build_chart(&area, x, y)?;
        draw_mesh(&mut chart, "x [m]", "y [m]")?;
        draw_solid(
            &mut chart,
            &self.footprints,
            FOOTPRINT_GREY.stroke_width(1),
            "footprints",
        )?;
        let ankle = ANKLE_GREY.stroke_width(1);
        draw_dashed(&mut chart, &self.left_ankle, ankle, "ankle paths")?;
        draw_dashed(&mut chart, &self.right_ankle, ankle, "")?;
        draw_solid(&mut chart, &self.cop, BLACK.stroke_width(1), "CoP")?;
        draw_solid(&mut chart, &self.com, COM_RED.stroke_width(2), "CoM")?;
        let all = [
            &self.footprints,
            &self.left_ankle,
            &self.right_ankle,
            &self.cop,
            &self.com,
        ];
        draw_legend(&mut chart, quietest_corner(all.into_iter().flatten(), x, y))
    }
}

// ---------------------------------------------------------------------------------------------
// Speed (Fig. 2.2 right, Fig. 2.5).

/// One panel of the speed figure (one horizontal axis).
struct SpeedPanel {
    y_desc: &'static str,
    com: Lines,
    mean: Lines,
    reference: Lines,
    y: Span,
}

/// The prepared speed figure: forward (x) and lateral (y) panels.
struct SpeedFigure {
    caption: String,
    t: Span,
    panels: [SpeedPanel; 2],
}

impl SpeedFigure {
    /// Collects the CoM velocity, the horizon means and the world-frame reference.
    fn prepare(input: &PlotInput) -> Result<SpeedFigure, PlotError> {
        let no_data = || PlotError::NoData { figure: Self::STEM };
        let t = Span::of(input.rows.iter().map(|r| r.t_s)).ok_or_else(no_data)?;
        let x = SpeedPanel::prepare(input, 0, t, "v_x [m/s]").ok_or_else(no_data)?;
        let y = SpeedPanel::prepare(input, 1, t, "v_y [m/s]").ok_or_else(no_data)?;
        Ok(SpeedFigure {
            caption: caption(input.title, "CoM speed"),
            t: t.padded(0.0, 0.5),
            panels: [x, y],
        })
    }
}

impl SpeedPanel {
    /// The panel of axis `k` (0: x, 1: y); `None` when no value is finite.
    fn prepare(input: &PlotInput, k: usize, t: Span, y_desc: &'static str) -> Option<SpeedPanel> {
        let rows = input.rows;
        let com = finite_lines(rows.iter().map(|r| (r.t_s, r.com_vel_m_s[k])));
        let reference = finite_lines(rows.iter().map(|r| (r.t_s, reference_world(r)[k])));
        let mean = finite_lines(horizon_mean_steps(input.horizon_means, k, t.hi));
        let y = union_all([&com, &mean, &reference].map(|l| lines_span(l).1))?;
        Some(SpeedPanel {
            y_desc,
            com,
            mean,
            reference,
            y: y.padded(0.08, 0.05),
        })
    }
}

/// The horizon means of axis `k` as a staircase: each mean holds from its replan to the next
/// one, the last until `t_end`.
fn horizon_mean_steps(means: &[HorizonMean], k: usize, t_end: f64) -> Vec<Point> {
    let last_end = means.last().map_or(t_end, |m| t_end.max(m.t_s));
    let ends = means.iter().skip(1).map(|m| m.t_s).chain([last_end]);
    means
        .iter()
        .zip(ends)
        .flat_map(|(m, end)| [(m.t_s, m.vel_m_s[k]), (end, m.vel_m_s[k])])
        .collect()
}

impl Figure for SpeedFigure {
    const STEM: &'static str = "speed";

    fn size(&self) -> (u32, u32) {
        FIGURE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw_time_panels(root, &self.caption, self.t, &self.panels)
    }
}

impl TimePanel for SpeedPanel {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB> {
        let mut chart = build_chart(area, t, self.y)?;
        draw_mesh(&mut chart, x_desc, self.y_desc)?;
        draw_solid(
            &mut chart,
            &self.com,
            COM_RED.stroke_width(2),
            "CoM velocity",
        )?;
        draw_solid(
            &mut chart,
            &self.mean,
            MEAN_GREEN.stroke_width(2),
            "mean over horizon",
        )?;
        let reference = REFERENCE_BLUE.stroke_width(2);
        draw_dashed(&mut chart, &self.reference, reference, "reference")?;
        let all = [&self.com, &self.mean, &self.reference];
        draw_legend(
            &mut chart,
            quietest_corner(all.into_iter().flatten(), t, self.y),
        )
    }
}

// ---------------------------------------------------------------------------------------------
// CoP and CoM over time, with the support phases.

/// A band over time: the extent along one axis of the support polygon during one support
/// phase, as a closed polygon in (t, value).
struct Band {
    support: SupportLabel,
    outline: Vec<Point>,
}

/// One panel of the CoP figure (one horizontal axis).
struct CopPanel {
    y_desc: &'static str,
    bands: Vec<Band>,
    cop: Lines,
    com: Lines,
    y: Span,
}

/// The prepared CoP figure: x and y panels.
struct CopFigure {
    caption: String,
    t: Span,
    panels: [CopPanel; 2],
}

impl CopFigure {
    /// Collects CoP, CoM and support bands.
    fn prepare(input: &PlotInput) -> Result<CopFigure, PlotError> {
        let no_data = || PlotError::NoData { figure: Self::STEM };
        let t = Span::of(input.rows.iter().map(|r| r.t_s)).ok_or_else(no_data)?;
        let extents: Vec<Option<[Span; 2]>> = input
            .rows
            .iter()
            .map(|r| support_extent(&input.sole, r))
            .collect();
        let x = CopPanel::prepare(input.rows, &extents, 0, "x [m]").ok_or_else(no_data)?;
        let y = CopPanel::prepare(input.rows, &extents, 1, "y [m]").ok_or_else(no_data)?;
        Ok(CopFigure {
            caption: caption(input.title, "CoP and CoM over time, support polygon shaded"),
            t: t.padded(0.0, 0.5),
            panels: [x, y],
        })
    }
}

impl CopPanel {
    /// The panel of axis `k` (0: x, 1: y); `None` when no value is finite.
    fn prepare(
        rows: &[TrajectoryRow],
        extents: &[Option<[Span; 2]>],
        k: usize,
        y_desc: &'static str,
    ) -> Option<CopPanel> {
        let cop = finite_lines(rows.iter().map(|r| (r.t_s, r.cop_m[k])));
        let com = finite_lines(rows.iter().map(|r| (r.t_s, r.com_m[k])));
        let bands = support_bands(rows, extents, k);
        let band_span = Span::of(bands.iter().flat_map(|b| b.outline.iter().map(|p| p.1)));
        let y = union_all([lines_span(&cop).1, lines_span(&com).1, band_span])?;
        Some(CopPanel {
            y_desc,
            bands,
            cop,
            com,
            y: y.padded(0.06, 0.05),
        })
    }
}

/// The extent along x and y of the support polygon of a row: the sole of the support foot, or
/// both soles in double support. `None` when a pose is not finite.
fn support_extent(sole: &SoleGeometry, row: &TrajectoryRow) -> Option<[Span; 2]> {
    let feet: &[(Foot, &FootPose)] = match row.support {
        SupportLabel::Left => &[(Foot::Left, &row.left)],
        SupportLabel::Right => &[(Foot::Right, &row.right)],
        SupportLabel::Double => &[(Foot::Left, &row.left), (Foot::Right, &row.right)],
    };
    let mut vertices: Vec<Vec2> = Vec::with_capacity(8);
    for (foot, pose) in feet {
        let polygon = sole_in_world(sole, *foot, &foot_pose(pose));
        vertices.extend_from_slice(polygon.vertices());
    }
    if vertices
        .iter()
        .any(|v| !(v.x.is_finite() && v.y.is_finite()))
    {
        return None;
    }
    Some([
        Span::of(vertices.iter().map(|v| v.x))?,
        Span::of(vertices.iter().map(|v| v.y))?,
    ])
}

/// The support bands along axis `k`: one per run of rows with the same support label and a
/// finite extent. A band reaches the time of the next row, so that bands do not leave gaps.
fn support_bands(rows: &[TrajectoryRow], extents: &[Option<[Span; 2]>], k: usize) -> Vec<Band> {
    let mut bands = Vec::new();
    let mut samples: Vec<(f64, Span)> = Vec::new();
    let mut current: Option<SupportLabel> = None;
    for (row, extent) in rows.iter().zip(extents) {
        let extent = extent.filter(|_| row.t_s.is_finite()).map(|e| e[k]);
        let label = extent.map(|_| row.support);
        if label != current {
            // The finished band reaches the first row of the band that starts here.
            if let (Some(_), Some(&(_, last))) = (label, samples.last()) {
                samples.push((row.t_s, last));
            }
            bands.extend(close_band(current, &mut samples));
            current = label;
        }
        if let Some(e) = extent {
            samples.push((row.t_s, e));
        }
    }
    bands.extend(close_band(current, &mut samples));
    bands
}

/// Turns the collected samples of a band into its outline and clears them.
fn close_band(support: Option<SupportLabel>, samples: &mut Vec<(f64, Span)>) -> Option<Band> {
    let taken = std::mem::take(samples);
    let support = support?;
    if taken.is_empty() {
        return None;
    }
    let upper = taken.iter().map(|(t, s)| (*t, s.hi));
    let lower = taken.iter().rev().map(|(t, s)| (*t, s.lo));
    Some(Band {
        support,
        outline: upper.chain(lower).collect(),
    })
}

/// Fill colour and legend text of a support phase.
fn band_style(support: SupportLabel) -> (ShapeStyle, &'static str) {
    let (color, label) = match support {
        SupportLabel::Left => (LEFT_BAND, "left support (sole extent)"),
        SupportLabel::Right => (RIGHT_BAND, "right support (sole extent)"),
        SupportLabel::Double => (DOUBLE_BAND, "double support (both soles)"),
    };
    (color.mix(BAND_ALPHA).filled(), label)
}

impl Figure for CopFigure {
    const STEM: &'static str = "cop";

    fn size(&self) -> (u32, u32) {
        FIGURE_SIZE
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw_time_panels(root, &self.caption, self.t, &self.panels)
    }
}

impl TimePanel for CopPanel {
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB> {
        let mut chart = build_chart(area, t, self.y)?;
        draw_mesh(&mut chart, x_desc, self.y_desc)?;
        for support in [
            SupportLabel::Double,
            SupportLabel::Left,
            SupportLabel::Right,
        ] {
            let outlines: Vec<&Vec<Point>> = self
                .bands
                .iter()
                .filter(|b| b.support == support)
                .map(|b| &b.outline)
                .collect();
            let (style, label) = band_style(support);
            draw_filled(&mut chart, &outlines, style, label)?;
        }
        draw_solid(&mut chart, &self.cop, BLACK.stroke_width(1), "CoP")?;
        draw_solid(&mut chart, &self.com, COM_RED.stroke_width(2), "CoM")?;
        let all = [&self.cop, &self.com];
        draw_legend(
            &mut chart,
            quietest_corner(all.into_iter().flatten(), t, self.y),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_lines_break_at_nan() {
        let lines = finite_lines([(0.0, 0.0), (1.0, 1.0), (2.0, f64::NAN), (3.0, 3.0)]);
        assert_eq!(lines, vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 3.0)]]);
        assert!(finite_lines([(f64::NAN, 0.0)]).is_empty());
    }

    #[test]
    fn equal_scale_gives_same_metres_per_pixel() {
        let x = Span { lo: 0.0, hi: 3.0 };
        let y = Span { lo: -0.2, hi: 0.2 };
        let px = (900.0, 400.0);
        let (ex, ey) = equal_scale(x, y, px);
        assert!((ex.width() / px.0 - ey.width() / px.1).abs() < 1e-12);
        assert_eq!(ex, x);
        assert!((0.5 * (ey.lo + ey.hi)).abs() < 1e-12);
    }

    /// Pixels per metre along x and along y of a top-view chart over `x` and `y`.
    fn pixels_per_metre(size: (u32, u32), x: Span, y: Span) -> (i32, i32) {
        let mut svg = String::new();
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        let extent = plotting_extent(&root).expect("probe chart");
        let (x, y) = equal_scale(x, y, extent);
        let chart = build_chart(&root, x, y).expect("chart");
        let o = chart.backend_coord(&(x.lo, y.lo));
        let ex = chart.backend_coord(&(x.lo + 0.5, y.lo));
        let ey = chart.backend_coord(&(x.lo, y.lo + 0.5));
        (2 * (ex.0 - o.0), 2 * (o.1 - ey.1))
    }

    #[test]
    fn top_view_chart_has_equal_axis_scale() {
        let long = (Span { lo: -0.2, hi: 3.0 }, Span { lo: -0.3, hi: 0.3 });
        let wide = (Span { lo: -0.5, hi: 0.5 }, Span { lo: -1.0, hi: 2.0 });
        for (x, y) in [long, wide] {
            for size in [(1000, 500), (1000, 900)] {
                let (sx, sy) = pixels_per_metre(size, x, y);
                assert!((sx - sy).abs() <= 2, "{sx} px/m along x, {sy} along y");
            }
        }
    }

    #[test]
    fn hairpins_split_lines_without_dropping_points() {
        let pixel = |p: &Point| (p.0 as i32, p.1 as i32);
        let line = [(0.0, 0.0), (10.0, 0.0), (10.5, 0.2), (0.0, 1.0), (0.0, 9.0)];
        let pieces = split_hairpins(&line, pixel);
        assert_eq!(
            pieces,
            vec![
                vec![(0.0, 0.0), (10.0, 0.0)],
                vec![(10.0, 0.0), (0.0, 1.0), (0.0, 9.0)]
            ]
        );
        let corner = [(0.0, 0.0), (5.0, 0.0), (5.0, 5.0)];
        assert_eq!(split_hairpins(&corner, pixel), vec![corner.to_vec()]);
    }

    #[test]
    fn legend_goes_to_the_emptiest_corner() {
        let unit = Span { lo: 0.0, hi: 1.0 };
        let lines = vec![vec![(0.9, 0.9), (0.1, 0.9), (0.9, 0.1)]];
        let corner = quietest_corner(&lines, unit, unit);
        assert!(matches!(corner, SeriesLabelPosition::LowerLeft));
    }

    #[test]
    fn horizon_means_form_a_staircase() {
        let means = [
            HorizonMean {
                t_s: 0.0,
                vel_m_s: [0.1, 0.0],
            },
            HorizonMean {
                t_s: 0.1,
                vel_m_s: [0.2, 0.0],
            },
        ];
        let steps = horizon_mean_steps(&means, 0, 0.5);
        assert_eq!(steps, vec![(0.0, 0.1), (0.1, 0.1), (0.1, 0.2), (0.5, 0.2)]);
    }
}
