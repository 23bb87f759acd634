//! The slacks `A x - b` of all rows, which every iteration of both methods recomputes, by the
//! columns of `A`: `s = -b + sum_j x_j A[:, j]`, each column over the rows where it is not zero.
//!
//! The rows of `A` are stored one after the other (row i at `i * n`), and a slack per row is an
//! inner product of 36 entries, most of them zero (the LMPC's rows are sparse: a CoP row at
//! sample k sees the first k jerks of each axis and one footstep), which ends in a reduction
//! and a tail whatever its length. The same product by columns is `n` updates `s += x_j a_j`
//! of contiguous entries, with no reduction at all, and a column is zero outside a range of
//! rows once the rows are sorted by their first non-zero column: a jerk at sample k only acts
//! on the samples after k, and without rotation the rows of the x axis and those of the y axis
//! (interleaved in `A`) make two blocks. So on the first pass of a cold solve `A` is
//! transposed once, in that order, with the range of each column (from its first to its last
//! non-zero), and every pass is those updates, four columns at a time over the
//! union of their ranges (one load and store of each sum per four products, the products added
//! in the same order, so the same sums). The transposition gathers each column over the range
//! a pass reads, so it writes no other entry. It is the product a dual method needs for its
//! slacks (Goldfarb and Idnani 1983;
//! DAQP, Arnström, Bemporad and Axehill 2022, forms `A` in the metric of `H^-1` for the same
//! purpose), but here every pass recomputes the slacks from `x` and `b`: no rounding
//! accumulates from one iteration to the next, whatever the number of iterations.
//!
//! Simple bounds (rows with one non-zero, such as jrl-walkgen's `-1e8 <= x_j <= 1e8` for "no
//! bound" on every variable) stay out of the columns: in them, each would widen the ranges of
//! the columns it sits between, and its slack is one product `coef x_j - b`, the same bits as
//! its column updates (the other columns add zeros to it). So a cold solve of a QP written
//! with 2n such bounds makes its column passes over the other rows only.
//!
//! The transposition costs about as much as a few row-wise passes, which a cold solve (about
//! 23 passes on the LMPC) amortizes and a warm one (one pass when replanning every tick, two to
//! four at the sample boundaries and when replanning every sample) does not. A warm solve keeps
//! the row-wise products: the first pass dense ([`kernels::slacks`]), the later ones over the
//! chunks of eight entries of each row that hold a non-zero ([`kernels::masked_dot`], found on
//! the second pass), bit for bit the dense products.
//!
//! [`kernels::slacks`]: super::kernels::slacks
//! [`kernels::masked_dot`]: super::kernels::masked_dot

use super::kernels::{axpy, axpy4, masked_dot, slacks};

/// Rows of more whole chunks than a mask has bits are computed densely (warm solves).
const MAX_CHUNKS: usize = 64;

/// `A` by columns, its rows reordered, and the slack passes done in this solve.
#[derive(Debug, Clone)]
pub(super) struct ColumnSlacks {
    /// Slack passes in this solve.
    passes: u32,
    /// The solve is warm-started: its later passes use `masks`, not the columns.
    warm: bool,
    /// Bit c of row i's mask: chunk c (entries `8c..8c + 8`) of the row holds a non-zero.
    masks: Vec<u64>,
    /// The rows in the order of the columns: position p holds row `order[p]`. Rows are sorted
    /// (stably) by their first non-zero column, so that the rows that see the x axis and those
    /// that see the y axis only, interleaved in `A`, each make one contiguous block.
    order: Vec<usize>,
    /// Reordered `A` column-major: column j (the coefficients of `x_j`) at `j * m`, entry p
    /// the coefficient in row `order[p]`.
    columns: Vec<f64>,
    /// The positions `lo..hi` outside which column j is zero (`lo == hi`: all zero).
    ranges: Vec<(usize, usize)>,
    /// Columns `4g..4g + 4` together: the union of their non-empty ranges (`lo == hi`: none).
    group_ranges: Vec<(usize, usize)>,
    /// The simple bounds, rows with one non-zero `coef` (in column `col`): kept out of the
    /// columns, their slack `coef x_col - b` is one product each.
    bounds: Vec<Bound>,
    /// `-b` in the order of the columns, then the slacks of a pass in that order.
    minus_b: Vec<f64>,
    sums: Vec<f64>,
    /// The first non-zero column of each row (n: none) and one past its last (n: none), and
    /// rows per first non-zero column (scratch of the sort).
    first: Vec<usize>,
    end: Vec<usize>,
    counts: Vec<usize>,
}

/// A row of `A` with a single non-zero: `coef x_col <= b_row`.
#[derive(Debug, Clone, Copy)]
struct Bound {
    row: usize,
    col: usize,
    coef: f64,
    /// `-b_row`.
    minus_b: f64,
}

impl ColumnSlacks {
    /// Room for `n` variables and `m` rows.
    pub fn with_capacity(n: usize, m: usize) -> Self {
        Self {
            passes: 0,
            warm: false,
            masks: Vec::with_capacity(m),
            order: Vec::with_capacity(m),
            columns: Vec::with_capacity(n * m),
            ranges: Vec::with_capacity(n),
            group_ranges: Vec::with_capacity(n / 4),
            bounds: Vec::with_capacity(m),
            minus_b: Vec::with_capacity(m),
            sums: Vec::with_capacity(m),
            first: Vec::with_capacity(m),
            end: Vec::with_capacity(m),
            counts: Vec::with_capacity(n + 3),
        }
    }

    /// Forgets the rows: the next pass is the first of a new solve, warm-started or not.
    pub fn reset(&mut self, warm: bool) {
        self.passes = 0;
        self.warm = warm;
    }

    /// `slack_i = a_i . x - b_i` for every row, with `rows` the rows of `A` (row i at `i * n`).
    /// A non-finite entry of `A` makes its row's slack non-finite, as in the row-wise product
    /// (its column's range includes it, and `x_j * inf` is not finite even for `x_j = 0`).
    pub fn slacks(&mut self, rows: &[f64], b: &[f64], x: &[f64], slack: &mut [f64]) {
        let (n, m) = (x.len(), b.len());
        self.passes += 1;
        if self.warm {
            if self.passes == 1 || n / 8 > MAX_CHUNKS {
                slacks(rows, b, x, slack);
                return;
            }
            if self.passes == 2 {
                self.build_masks(rows, n, m);
            }
            for (i, ((s, bi), &mask)) in slack.iter_mut().zip(b).zip(&self.masks).enumerate() {
                *s = masked_dot(&rows[i * n..(i + 1) * n], x, mask) - bi;
            }
            return;
        }
        if self.passes == 1 {
            self.build(rows, b, n);
        }
        let m = self.order.len();
        self.sums.copy_from_slice(&self.minus_b);
        // Four columns per pass over the sums: within the union of their ranges a column
        // outside its own range adds `x_j * 0`, which changes no sum but the sign of a zero.
        for (g, &(lo, hi)) in self.group_ranges.iter().enumerate() {
            let j = 4 * g;
            let column = |k: usize| &self.columns[(j + k) * m + lo..(j + k) * m + hi];
            axpy4(
                [x[j], x[j + 1], x[j + 2], x[j + 3]],
                [column(0), column(1), column(2), column(3)],
                &mut self.sums[lo..hi],
            );
        }
        let grouped = 4 * self.group_ranges.len();
        for (j, (&xj, &(lo, hi))) in x.iter().zip(&self.ranges).enumerate().skip(grouped) {
            axpy(
                xj,
                &self.columns[j * m + lo..j * m + hi],
                &mut self.sums[lo..hi],
            );
        }
        for (&row, &s) in self.order.iter().zip(&self.sums) {
            slack[row] = s;
        }
        // The same bits as the column updates: `-b` plus one product (and zeros).
        for bound in &self.bounds {
            slack[bound.row] = bound.coef * x[bound.col] + bound.minus_b;
        }
    }

    /// The masks of the `m` rows of `n` entries. A NaN or an infinity is not zero: its chunk
    /// is kept, and its slack is not finite as the dense one.
    fn build_masks(&mut self, rows: &[f64], n: usize, m: usize) {
        self.masks.clear();
        for i in 0..m {
            let row = &rows[i * n..(i + 1) * n];
            let mask = row
                .chunks_exact(8)
                .enumerate()
                .filter(|(_, chunk)| chunk.iter().any(|v| *v != 0.0))
                .fold(0_u64, |mask, (c, _)| mask | 1 << c);
            self.masks.push(mask);
        }
    }

    /// The simple bounds, then the order, the columns and their ranges of the other rows of `n`
    /// entries with bounds `b`. A NaN or an infinity is not zero: it lies in its column's range
    /// (or is a bound's coefficient).
    fn build(&mut self, rows: &[f64], b: &[f64], n: usize) {
        // Each row's span, its first to its last non-zero: one non-zero makes a bound, no
        // non-zero an empty span at n.
        const BOUND: usize = usize::MAX;
        self.bounds.clear();
        self.first.clear();
        self.end.clear();
        for (i, row) in rows.chunks_exact(n).take(b.len()).enumerate() {
            let first = row.iter().position(|&v| v != 0.0).unwrap_or(n);
            let end = row.iter().rposition(|&v| v != 0.0).map_or(n, |l| l + 1);
            if end == first + 1 {
                self.bounds.push(Bound {
                    row: i,
                    col: first,
                    coef: row[first],
                    minus_b: -b[i],
                });
                self.first.push(BOUND);
            } else {
                self.first.push(first);
            }
            self.end.push(end);
        }
        // A stable counting sort of the other rows by first non-zero column (n for a zero
        // row).
        let m = b.len() - self.bounds.len();
        self.counts.clear();
        self.counts.resize(n + 3, 0);
        for &f in self.first.iter().filter(|&&f| f != BOUND) {
            self.counts[f + 2] += 1;
        }
        for k in 2..n + 3 {
            self.counts[k] += self.counts[k - 1];
        }
        self.order.clear();
        self.order.resize(m, 0);
        for (i, &f) in self.first.iter().enumerate().filter(|(_, f)| **f != BOUND) {
            let slot = &mut self.counts[f + 1];
            self.order[*slot] = i;
            *slot += 1;
        }
        // Column j's range: the positions whose row is not zero in column j (looked at over
        // each row's span only, without a branch per entry).
        self.ranges.clear();
        self.ranges.resize(n, (m, 0));
        self.minus_b.clear();
        for (p, &i) in self.order.iter().enumerate() {
            self.minus_b.push(-b[i]);
            let span = self.first[i].min(self.end[i])..self.end[i];
            let row = &rows[i * n..(i + 1) * n];
            for (range, &v) in self.ranges[span.clone()].iter_mut().zip(&row[span]) {
                let non_zero = v != 0.0;
                range.0 = if non_zero { range.0.min(p) } else { range.0 };
                range.1 = if non_zero { p + 1 } else { range.1 };
            }
        }
        for range in &mut self.ranges {
            range.0 = range.0.min(range.1);
        }
        self.group_ranges.clear();
        for group in self.ranges.chunks_exact(4) {
            let union = group
                .iter()
                .filter(|(lo, hi)| lo < hi)
                .fold((m, 0), |(lo, hi), r| (lo.min(r.0), hi.max(r.1)));
            self.group_ranges.push((union.0.min(union.1), union.1));
        }
        // The columns, each over the range a pass reads (its group's union, or its own after
        // the last group), gathered from the rows, zeros included: nothing else is read, so
        // nothing else is written.
        self.columns.resize(n * m, 0.0);
        let grouped = 4 * self.group_ranges.len();
        for j in 0..n {
            let (lo, hi) = if j < grouped {
                self.group_ranges[j / 4]
            } else {
                self.ranges[j]
            };
            let column = &mut self.columns[j * m + lo..j * m + hi];
            for (c, &i) in column.iter_mut().zip(&self.order[lo..hi]) {
                *c = rows[i * n + j];
            }
        }
        self.sums.clear();
        self.sums.resize(m, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pass gives the row-wise slacks (to rounding by columns, bitwise when warm and for
    /// the simple bounds), on rows with no, one, scattered and dense non-zeros, columns that are
    /// all zero, and a row with a NaN still gives a NaN (a bound's NaN coefficient too).
    #[test]
    fn column_slacks_are_the_row_ones() {
        let n = 29;
        let patterns: [&[usize]; 6] = [
            &[],
            &[7],
            &[0, 1, 5, 12, 28],
            &[2, 3, 4, 5, 6, 11, 17, 18],
            &[26],
            &[9, 10, 20],
        ];
        let mut rows = Vec::new();
        for (k, p) in patterns.iter().enumerate() {
            let mut row = vec![0.0; n];
            for &j in *p {
                row[j] = (1.0 + (j * 3 + k) as f64 * 0.37).sin();
            }
            rows.extend(row);
        }
        let m = patterns.len();
        let b: Vec<f64> = (0..m).map(|i| i as f64 * 0.1 - 0.2).collect();
        let x: Vec<f64> = (0..n).map(|j| (j as f64 * 0.9).cos() * 1e3).collect();
        let mut want = vec![0.0; m];
        slacks(&rows, &b, &x, &mut want);
        let mut support = ColumnSlacks::with_capacity(n, m);
        let mut got = vec![0.0; m];
        for _ in 0..3 {
            support.slacks(&rows, &b, &x, &mut got);
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() <= 1e-12 * 1e4, "{got:?} vs {want:?}");
            }
        }
        // Rows 1 and 4 are simple bounds, apart, their slacks the row-wise ones bit for bit;
        // the others by first non-zero column: 2, 3, 5, then the zero row 0.
        let bounds: Vec<_> = support.bounds.iter().map(|b| (b.row, b.col)).collect();
        assert_eq!(bounds, [(1, 7), (4, 26)]);
        for row in [1, 4] {
            assert_eq!(got[row].to_bits(), want[row].to_bits());
        }
        assert_eq!(support.order, [2, 3, 5, 0]);
        assert_eq!(support.ranges[0], (0, 1));
        assert_eq!(support.ranges[7], (0, 0));
        assert_eq!(support.ranges[9], (2, 3));
        assert_eq!(support.ranges[8], (0, 0));
        assert_eq!(support.ranges[5], (0, 2));
        assert_eq!(support.ranges[20], (2, 3));
        // A warm solve's passes are the row-wise products bit for bit.
        support.reset(true);
        for _ in 0..3 {
            support.slacks(&rows, &b, &x, &mut got);
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(g.to_bits(), w.to_bits(), "{got:?} vs {want:?}");
            }
        }
        assert_eq!(support.masks[..2], [0, 0b1]);
        rows[5 * n + 15] = f64::NAN;
        for warm in [false, true] {
            support.reset(warm);
            for _ in 0..3 {
                support.slacks(&rows, &b, &x, &mut got);
                assert!(got[5].is_nan() && got[4].is_finite());
            }
        }
        rows[4 * n + 26] = f64::NAN;
        for warm in [false, true] {
            support.reset(warm);
            for _ in 0..3 {
                support.slacks(&rows, &b, &x, &mut got);
                assert!(got[4].is_nan() && got[3].is_finite());
            }
        }
    }
}
