//! The dense vector kernels every path of the solver spends its time in: inner products
//! written to vectorize, `y += alpha x`, the slacks `A x - b` of all rows and the inverse
//! norms of some.

use std::cell::Cell;

/// `a . b` over the shorter length, with eight independent partial sums so that the loop
/// vectorizes (a single running sum is a serial chain of additions).
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail = tail_dot(ca.remainder(), cb.remainder());
    let mut acc = [0.0_f64; 8];
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    reduce(&acc, tail)
}

/// [`dot`] when only the chunks of eight entries of `a` whose bit is set in `chunks` (chunk c
/// holds entries `8c..8c + 8`) and the tail after the last whole chunk can be non-zero: the
/// other chunks would add products that are zero to the partial sums, which changes none of
/// their bits (with `b` finite), so the result is bitwise [`dot`]'s. `a` and `b` have the same
/// length, with at most 64 whole chunks.
pub(super) fn masked_dot(a: &[f64], b: &[f64], chunks: u64) -> f64 {
    let whole = a.len() / 8 * 8;
    let tail = tail_dot(&a[whole..], &b[whole..]);
    let mut acc = [0.0_f64; 8];
    let mut bits = chunks;
    while bits != 0 {
        let at = bits.trailing_zeros() as usize * 8;
        bits &= bits - 1;
        let (x, y) = (&a[at..at + 8], &b[at..at + 8]);
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    reduce(&acc, tail)
}

/// The products after the last whole chunk, summed in order.
#[inline(always)]
fn tail_dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The partial sums of [`dot`] added pairwise, then the tail.
#[inline(always)]
fn reduce(acc: &[f64; 8], tail: f64) -> f64 {
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// `y += alpha x`.
pub(super) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// True when every entry is finite (`v * 0` is NaN exactly for NaN and infinities), with
/// eight partial sums so that the scan vectorizes.
pub(super) fn all_finite(v: &[f64]) -> bool {
    let chunks = v.chunks_exact(8);
    let tail = chunks.remainder().iter().fold(0.0, |s, x| s + x * 0.0);
    let mut acc = [0.0_f64; 8];
    for c in chunks {
        for i in 0..8 {
            acc[i] += c[i] * 0.0;
        }
    }
    (acc.iter().sum::<f64>() + tail) == 0.0
}

/// `slack_i = a_i . x - b_i` for every row, with `rows` the rows of `A` (row i at `i * n`).
pub(super) fn slacks(rows: &[f64], b: &[f64], x: &[f64], slack: &mut [f64]) {
    let n = x.len();
    for (i, (s, bi)) in slack.iter_mut().zip(b).enumerate() {
        *s = dot(&rows[i * n..(i + 1) * n], x) - bi;
    }
}

/// `1 / |a_i|` (2-norm; 1 for a zero row) of row i of `rows` (as in [`slacks`]), computed on
/// first use into `memo` (0 marks a row not computed yet): a slack times it is the distance of
/// `x` from the row's half-space, whatever the row's scale. Only violated and active rows are
/// asked, so a solve computes a handful of norms, not all of them.
pub(super) fn inverse_norm(rows: &[f64], n: usize, i: usize, memo: &[Cell<f64>]) -> f64 {
    let known = memo[i].get();
    if known > 0.0 {
        return known;
    }
    let a = &rows[i * n..(i + 1) * n];
    let norm_sq = dot(a, a);
    let inv = if norm_sq > 0.0 {
        1.0 / norm_sq.sqrt()
    } else {
        1.0
    };
    memo[i].set(inv);
    inv
}
