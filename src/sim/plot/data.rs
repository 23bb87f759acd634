//! The data side of the figures, free of plotters: intervals of finite values ([`Span`]),
//! polylines broken where a value is not finite ([`Lines`]), the sole outline in the world
//! frame and the caption text.

use std::ops::Range;

use crate::geometry::{ConvexPolygon, Pose2};
use crate::robot::{Foot, SoleGeometry};

/// A point of a chart: (x, y) in data units.
pub(super) type Point = (f64, f64);
/// Polylines of finite points; a line is broken wherever a value is not finite.
pub(super) type Lines = Vec<Vec<Point>>;

/// A closed interval of finite values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Span {
    /// Lower end.
    pub(super) lo: f64,
    /// Upper end.
    pub(super) hi: f64,
}

impl Span {
    /// The smallest interval holding the finite `values`; `None` when there is none.
    pub(super) fn of(values: impl IntoIterator<Item = f64>) -> Option<Span> {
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
    pub(super) fn union(self, other: Span) -> Span {
        Span {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// Widened by `fraction` of the width on each side, and to at least `min_half_width` on
    /// each side of the centre (so that a constant signal still gets a range).
    pub(super) fn padded(self, fraction: f64, min_half_width: f64) -> Span {
        let pad = fraction * self.width();
        let half = (0.5 * self.width() + pad).max(min_half_width);
        self.centred(2.0 * half)
    }

    /// The interval of `width` with the same centre.
    pub(super) fn centred(self, width: f64) -> Span {
        let c = 0.5 * (self.lo + self.hi);
        Span {
            lo: c - 0.5 * width,
            hi: c + 0.5 * width,
        }
    }

    /// `hi - lo`.
    pub(super) fn width(self) -> f64 {
        self.hi - self.lo
    }

    /// `lo..hi`, as plotters takes an axis.
    pub(super) fn range(self) -> Range<f64> {
        self.lo..self.hi
    }
}

/// The interval of a union of optional intervals.
pub(super) fn union_all(spans: impl IntoIterator<Item = Option<Span>>) -> Option<Span> {
    spans.into_iter().flatten().reduce(Span::union)
}

/// The span of the x (first) and y (second) coordinates of all points of `lines`.
pub(super) fn lines_span(lines: &[Vec<Point>]) -> (Option<Span>, Option<Span>) {
    let points = || lines.iter().flatten();
    (
        Span::of(points().map(|p| p.0)),
        Span::of(points().map(|p| p.1)),
    )
}

/// Splits `points` into polylines of finite points, dropping the non-finite ones.
pub(super) fn finite_lines(points: impl IntoIterator<Item = Point>) -> Lines {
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

/// The sole polygon of `foot` placed at `pose`, in the world frame.
pub(super) fn sole_in_world(sole: &SoleGeometry, foot: Foot, pose: &Pose2) -> ConvexPolygon {
    sole.polygon(foot, 0.0).to_world(pose)
}

/// The caption of a figure: the run title, then what the figure shows.
pub(super) fn caption(title: &str, what: &str) -> String {
    if title.is_empty() {
        what.to_string()
    } else {
        format!("{title} — {what}")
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
}
