//! The dense vector kernels every path of the solver spends its time in: inner products
//! written to vectorize, `y += alpha x`, the slacks `A x - b` of all rows, the inverse
//! norms of some, and the search for the most violated row.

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

/// `y += alpha[0] x[0]`, then `+= alpha[1] x[1]`, and so on, in one pass over `y` (the
/// products added to each entry in that order, so the bits are those of four [`axpy`]s): one
/// load and one store of `y` per entry instead of four. All five slices have the same length.
pub(super) fn axpy4(alpha: [f64; 4], x: [&[f64]; 4], y: &mut [f64]) {
    let len = y.len();
    let [x0, x1, x2, x3] = x.map(|v| &v[..len]);
    let [a0, a1, a2, a3] = alpha;
    // Every slice cut to `len`: no bounds checks, and the loop vectorizes.
    for i in 0..len {
        y[i] = y[i] + a0 * x0[i] + a1 * x1[i] + a2 * x2[i] + a3 * x3[i];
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

/// (some entry is positive, some entry is a NaN or an infinity), without a branch per entry.
#[inline(always)]
fn scan(chunk: &[f64]) -> (bool, bool) {
    // `s * 0` is zero exactly for finite `s`.
    chunk.iter().fold((false, false), |(any, bad), &s| {
        (any | (s > 0.0), bad | (s * 0.0 != 0.0))
    })
}

/// A slack that is a NaN or an infinity: non-finite data or arithmetic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct NonFiniteSlack;

/// The row not `active` whose slack, as a distance (`slack_i * inverse_norm(i)`), is largest
/// and above `tolerance` (the first such row on a tie), or `None` when no row is violated
/// by more than it; `Err` when a slack is not finite. Slacks are looked at in chunks of eight,
/// a chunk with no positive slack in one vectorized pass: at the optimum's neighbourhood
/// almost every row holds, and the test of each one was a branch per row.
pub(super) fn most_violated(
    slack: &[f64],
    active: &[bool],
    tolerance: f64,
    inverse_norm: impl Fn(usize) -> f64,
) -> Result<Option<usize>, NonFiniteSlack> {
    let mut worst = tolerance;
    let mut add = None;
    let mut bad = false;
    let mut visit = |start: usize, chunk: &[f64], any: bool| {
        if !any {
            return;
        }
        for (k, &s) in chunk.iter().enumerate() {
            let i = start + k;
            if s > 0.0 && !active[i] {
                let distance = s * inverse_norm(i);
                if distance > worst {
                    worst = distance;
                    add = Some(i);
                }
            }
        }
    };
    // Whole chunks through the test at a fixed length, which vectorizes; then the tail.
    let (chunks, tail) = slack.as_chunks::<8>();
    for (c, chunk) in chunks.iter().enumerate() {
        let (any, chunk_bad) = scan(chunk);
        bad |= chunk_bad;
        visit(c * 8, chunk, any);
    }
    let (any, tail_bad) = scan(tail);
    bad |= tail_bad;
    visit(slack.len() - tail.len(), tail, any);
    if bad { Err(NonFiniteSlack) } else { Ok(add) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fused update gives the bits of four successive [`axpy`]s, with and without a tail
    /// after the steps of four entries.
    #[test]
    fn axpy4_is_four_axpys_bit_for_bit() {
        for len in [0, 3, 4, 11] {
            let v = |k: usize| -> Vec<f64> {
                (0..len)
                    .map(|i| ((i * 7 + k * 3) as f64 * 0.61).sin() * 10f64.powi(k as i32))
                    .collect()
            };
            let (x, alpha) = ([v(1), v(2), v(3), v(4)], [0.3, -1.7e-3, 2.5e2, -0.9]);
            let mut want = v(0);
            for (a, xk) in alpha.iter().zip(&x) {
                axpy(*a, xk, &mut want);
            }
            let mut got = v(0);
            axpy4(alpha, [&x[0], &x[1], &x[2], &x[3]], &mut got);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "length {len}");
        }
    }

    /// The chunked search picks what a row-by-row scan picks: the largest distance above the
    /// tolerance among the inactive rows, the first on a tie, across chunk boundaries and in
    /// a short last chunk; a NaN or an infinity anywhere is reported.
    #[test]
    fn most_violated_is_the_row_by_row_choice() {
        let mut slack = vec![-1.0; 19];
        let mut active = vec![false; 19];
        // Row 17 is scaled by 2 through its inverse norm.
        let inv = |i: usize| if i == 17 { 2.0 } else { 1.0 };
        assert_eq!(most_violated(&slack, &active, 1e-9, inv), Ok(None));
        slack[3] = 0.5;
        slack[9] = 0.7;
        // 0.35 * 2 = 0.7: a tie with row 9, which comes first.
        slack[17] = 0.35;
        assert_eq!(most_violated(&slack, &active, 1e-9, inv), Ok(Some(9)));
        slack[9] = 0.7 - 1e-9;
        assert_eq!(most_violated(&slack, &active, 1e-9, inv), Ok(Some(17)));
        slack[9] = 0.7 + 1e-9;
        active[9] = true;
        assert_eq!(most_violated(&slack, &active, 1e-9, inv), Ok(Some(17)));
        slack[4] = 0.7;
        assert_eq!(most_violated(&slack, &active, 1e-9, inv), Ok(Some(4)));
        assert_eq!(most_violated(&slack, &active, 0.8, inv), Ok(None));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut s = slack.clone();
            s[18] = bad;
            assert_eq!(most_violated(&s, &active, 1e-9, inv), Err(NonFiniteSlack));
        }
    }
}
