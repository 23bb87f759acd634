//! Chart drawing shared by the figures, generic over the plotters backend: the chart layout,
//! grid and ticks, solid, dashed and filled series with their legend entries, the legend
//! placement, and [`TimeFigure`], the figure of panels stacked over one time axis (speed and
//! CoP).

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::Figure;
use super::data::{Lines, Point, Span};
use super::style::{
    AXIS_DESC_FONT_SIZE, CAPTION_FONT_SIZE, DASH, DASH_GAP, FIGURE_SIZE, FONT, GRID_BOLD,
    GRID_LIGHT, LEGEND_BORDER, LEGEND_BOX, LEGEND_FONT_SIZE, LEGEND_SAMPLE, MARGIN, TICK_FONT_SIZE,
    X_LABEL_AREA, Y_LABEL_AREA,
};

/// A chart with two `f64` axes.
pub(super) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// Result of drawing on a backend.
pub(super) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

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
pub(super) fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: Span,
    y: Span,
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    chart_builder(area).build_cartesian_2d(x.range(), y.range())
}

/// Draws the grid, ticks and axis descriptions (`x_desc` left out when empty).
pub(super) fn draw_mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    x_desc: &str,
    y_desc: &str,
) -> DrawResult<DB> {
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(y_desc)
        .label_style((FONT, TICK_FONT_SIZE))
        .axis_desc_style((FONT, AXIS_DESC_FONT_SIZE))
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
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
pub(super) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> DrawResult<DB> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(LEGEND_BORDER)
        .label_font((FONT, LEGEND_FONT_SIZE))
        .draw()
}

/// Draws `lines` as solid polylines (lone points as dots), with a legend entry when `label`
/// is not empty and there is a line.
pub(super) fn draw_solid<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    lines: &[Vec<Point>],
    style: ShapeStyle,
    label: &str,
) -> DrawResult<DB> {
    let label = legend_label(lines, label);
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

/// `label`, or none (empty) when `lines` has no point: a legend entry without a line says
/// nothing (the demo's speed figure has no horizon means).
fn legend_label<'l>(lines: &[Vec<Point>], label: &'l str) -> &'l str {
    if lines.iter().all(|l| l.is_empty()) {
        ""
    } else {
        label
    }
}

/// Draws `lines` as dashed polylines, with a legend entry when `label` is not empty and there
/// is a line.
pub(super) fn draw_dashed<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    lines: &[Vec<Point>],
    style: ShapeStyle,
    label: &str,
) -> DrawResult<DB> {
    let label = legend_label(lines, label);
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

/// Draws every point of `lines` as a small hollow circle, unjoined, with one legend entry
/// `label` (none when there is no point).
pub(super) fn draw_points<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    lines: &[Vec<Point>],
    style: ShapeStyle,
    label: &str,
) -> DrawResult<DB> {
    let label = legend_label(lines, label);
    let style = ShapeStyle {
        stroke_width: 1,
        ..style
    };
    let anno = chart.draw_series(lines.iter().flatten().map(|p| Circle::new(*p, 3, style)))?;
    if !label.is_empty() {
        anno.label(label)
            .legend(move |(x, y)| Circle::new((x + LEGEND_SAMPLE / 2, y), 3, style));
    }
    Ok(())
}

/// Draws filled polygons with one legend entry `label` (none when there is no polygon).
pub(super) fn draw_filled<'a, DB: DrawingBackend + 'a>(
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
pub(super) fn quietest_corner<'l>(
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

/// A panel over time, stacked with others in a [`TimeFigure`].
pub(super) trait TimePanel {
    /// File stem of the figure these panels make, and its name in errors.
    const FIGURE: &'static str;

    /// Draws the panel on `area` over the time span `t`; `x_desc` is empty except on the
    /// bottom panel.
    fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        t: Span,
        x_desc: &str,
    ) -> DrawResult<DB>;
}

/// A figure of an x and a y panel stacked under one caption, sharing the time axis.
pub(super) struct TimeFigure<P> {
    /// The caption above both panels.
    pub(super) caption: String,
    /// The time span of both panels.
    pub(super) t: Span,
    /// The panels, top (x) to bottom (y).
    pub(super) panels: [P; 2],
}

impl<P: TimePanel> Figure for TimeFigure<P> {
    const STEM: &'static str = P::FIGURE;

    fn size(&self) -> (u32, u32) {
        FIGURE_SIZE
    }

    /// Draws the panels stacked under the caption; only the bottom panel carries the time axis
    /// description.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let area = root.titled(&self.caption, (FONT, CAPTION_FONT_SIZE))?;
        let areas = area.split_evenly((self.panels.len(), 1));
        for (i, (panel_area, panel)) in areas.iter().zip(&self.panels).enumerate() {
            let bottom = i + 1 == self.panels.len();
            panel.draw(panel_area, self.t, if bottom { "t [s]" } else { "" })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
