//! The slacks `A x - b` of all rows, which every iteration of both methods recomputes, over
//! the non-zero parts of the rows only. The LMPC's rows are sparse: a CoP row at sample k sees
//! the first k jerks of each axis and one footstep, a step row two footsteps, a simple bound
//! one variable. Each row's chunks of eight entries (the unit of [`kernels::dot`]) that hold a
//! non-zero are found once per solve, and each later slack is [`kernels::masked_dot`] over them:
//! on the thesis walk 1.8 of the 4 chunks of a row, 2.7 on the rotation walk.
//!
//! A bound `x_j <= b` (a row with one non-zero) is thus one chunk, part of what DAQP
//! (Arnström, Bemporad and Axehill 2022) gains by keeping simple bounds apart from the general
//! rows; here it falls out of the general rows, whatever their pattern. The slacks are bitwise
//! those of the dense product, so the solver's path and solution do not change.
//!
//! The first pass of a solve is dense and the chunks are found on the second: a warm start
//! that is already optimal computes the slacks once and never pays for the scan.
//!
//! [`kernels::dot`]: super::kernels::dot
//! [`kernels::masked_dot`]: super::kernels::masked_dot

use super::kernels::{masked_dot, slacks};

/// Rows of more whole chunks than a mask has bits are computed densely.
const MAX_CHUNKS: usize = 64;

/// Which chunks of each row of one problem hold a non-zero, and the slack passes done.
#[derive(Debug, Clone)]
pub(super) struct RowSupport {
    /// Slack passes in this solve.
    passes: u32,
    /// Bit c of row i's mask: chunk c (entries `8c..8c + 8`) of the row holds a non-zero.
    masks: Vec<u64>,
}

impl RowSupport {
    /// Room for `m` rows.
    pub fn with_capacity(m: usize) -> Self {
        Self {
            passes: 0,
            masks: Vec::with_capacity(m),
        }
    }

    /// Forgets the rows: the next pass is the first of a new solve.
    pub fn reset(&mut self) {
        self.passes = 0;
    }

    /// `slack_i = a_i . x - b_i` for every row, with `rows` the rows of `A` (row i at `i * n`),
    /// bitwise equal to [`slacks`] for a finite `x`.
    pub fn slacks(&mut self, rows: &[f64], b: &[f64], x: &[f64], slack: &mut [f64]) {
        let n = x.len();
        self.passes += 1;
        if self.passes == 1 || n / 8 > MAX_CHUNKS {
            slacks(rows, b, x, slack);
            return;
        }
        if self.passes == 2 {
            self.build(rows, n, b.len());
        }
        for (i, ((s, bi), &mask)) in slack.iter_mut().zip(b).zip(&self.masks).enumerate() {
            *s = masked_dot(&rows[i * n..(i + 1) * n], x, mask) - bi;
        }
    }

    /// The masks of the `m` rows of `n` entries. A NaN or an infinity is not zero: its chunk
    /// is kept, and its slack is not finite as the dense one.
    fn build(&mut self, rows: &[f64], n: usize, m: usize) {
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pass gives the dense slacks bit for bit, on rows with no, one, scattered and dense
    /// non-zeros (and a tail after the last whole chunk), and a row with a NaN still gives a
    /// NaN.
    #[test]
    fn masked_slacks_are_the_dense_ones() {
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
        let mut support = RowSupport::with_capacity(m);
        let mut got = vec![0.0; m];
        for _ in 0..3 {
            support.slacks(&rows, &b, &x, &mut got);
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(g.to_bits(), w.to_bits(), "{got:?} vs {want:?}");
            }
        }
        assert_eq!(support.masks[0], 0);
        assert_eq!(support.masks[1], 0b1);
        assert_eq!(support.masks[4], 0);
        rows[5 * n + 15] = f64::NAN;
        support.reset();
        for _ in 0..2 {
            support.slacks(&rows, &b, &x, &mut got);
            assert!(got[5].is_nan() && got[4].is_finite());
        }
    }
}
