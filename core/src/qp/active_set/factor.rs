//! The Hessian side of the active-set solver: the inverse Cholesky factor `L^-1` of `H`
//! (`H = L L'`), and a cache of those factors keyed by the Hessian's contents. In the LMPC the
//! Hessian depends only on the gait phase (which samples belong to which step, how many steps,
//! the length of the first interval), so a receding horizon meets the same Hessians again and
//! again.
//!
//! A factor is stored packed: column k of `L^-1` only from row k to the end of its envelope
//! (its last structural non-zero). The LMPC Hessian is block diagonal (the x and y axes), so
//! this keeps about a quarter of the dense matrix, and a solve reads only that: the factors of
//! the recent gait phases stay in the processor's caches.
//!
//! A Hessian that is only semi-definite (a footstep that appears in no cost term) has zero
//! pivots; they are replaced by a small positive value `e_i` and recorded, so the solver works
//! on `H + diag(e)` and removes the difference by proximal iterations.

use super::kernels::dot;
use crate::qp::QpError;

/// Pivots below this fraction of the largest diagonal entry count as zero.
const ZERO_PIVOT: f64 = 1e-11;
/// Pivots below minus this fraction of the largest diagonal entry prove non-convexity.
const NEGATIVE_PIVOT: f64 = 1e-9;
/// A zero pivot is replaced by this fraction of the largest diagonal entry.
const PROXIMAL_WEIGHT: f64 = 1e-7;

/// One factored Hessian.
#[derive(Debug, Clone)]
pub(super) struct Factor {
    /// Dimension.
    pub n: usize,
    /// `L^-1` by columns, column k holding rows `k..col_end[k]`, starting at `offset[k]`.
    packed: Vec<f64>,
    offset: Vec<usize>,
    col_end: Vec<usize>,
    /// The diagonal `e` added to the zero pivots (all zero for a definite Hessian).
    pub proximal: Vec<f64>,
    /// True when some `e_i > 0`.
    pub is_proximal: bool,
}

/// Dense scratch of a factorization: `L` and `L^-1`, row-major.
#[derive(Debug, Clone)]
struct Scratch {
    l: Vec<f64>,
    y: Vec<f64>,
    start: Vec<usize>,
}

impl Factor {
    fn with_capacity(n: usize) -> Self {
        Self {
            n: 0,
            packed: Vec::with_capacity(n * (n + 1) / 2),
            offset: Vec::with_capacity(n),
            col_end: Vec::with_capacity(n),
            proximal: Vec::with_capacity(n),
            is_proximal: false,
        }
    }

    /// Column k of `L^-1`, rows `k..col_end[k]`, and that end.
    fn column(&self, k: usize) -> (&[f64], usize) {
        let end = self.col_end[k];
        let at = self.offset[k];
        (&self.packed[at..at + end - k], end)
    }

    /// `out = L^-1 a`, as the sum of the columns of `L^-1` over the non-zeros of `a`; returns
    /// the range of `out` that can be non-zero (`out` is zero elsewhere).
    pub fn apply_inverse(&self, a: &[f64], out: &mut [f64]) -> (usize, usize) {
        let n = self.n;
        out[..n].iter_mut().for_each(|v| *v = 0.0);
        let (mut lo, mut hi) = (n, 0);
        for (k, &ak) in a[..n].iter().enumerate() {
            if ak == 0.0 {
                continue;
            }
            let (col, end) = self.column(k);
            lo = lo.min(k);
            hi = hi.max(end);
            for (o, y) in out[k..end].iter_mut().zip(col) {
                *o += ak * y;
            }
        }
        if lo >= hi { (0, 0) } else { (lo, hi) }
    }

    /// `x = L^-T w`: entry r is column r of `L^-1` against `w`.
    pub fn apply_inverse_t(&self, w: &[f64], x: &mut [f64]) {
        for (r, xr) in x[..self.n].iter_mut().enumerate() {
            let (col, end) = self.column(r);
            *xr = dot(col, &w[r..end]);
        }
    }

    /// `L^-T` as a dense n x n column-major matrix (the initial `J` of the orthogonal method).
    pub fn dense_inverse_t(&self, out: &mut [f64]) {
        let n = self.n;
        out[..n * n].iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n {
            // (L^-T)[k, r] = (L^-1)[r, k]: row k of L^-T, i.e. entry k of column r.
            let (col, _) = self.column(k);
            for (i, v) in col.iter().enumerate() {
                out[(k + i) * n + k] = *v;
            }
        }
    }

    /// Factors the column-major `n x n` symmetric `h` (only its lower triangle is read).
    fn compute(&mut self, h: &[f64], n: usize, s: &mut Scratch) -> Result<(), QpError> {
        self.n = n;
        resize(&mut s.l, n * n);
        resize(&mut s.y, n * n);
        resize(&mut self.proximal, n);
        if s.start.len() != n {
            s.start.resize(n, 0);
        }
        self.is_proximal = false;
        if h[..n * n].iter().any(|v| !v.is_finite()) {
            return Err(QpError::NonFinite { part: "hessian" });
        }
        let max_diag = (0..n).map(|i| h[i * n + i]).fold(0.0_f64, f64::max);
        if max_diag <= 0.0 && n > 0 {
            // No curvature at all (a linear program) or a negative diagonal.
            return Err(match (0..n).find(|&i| h[i * n + i] < 0.0) {
                Some(i) => QpError::NotConvex {
                    pivot: i,
                    value: h[i * n + i],
                },
                None => QpError::Numerical {
                    what: "the Hessian is zero (a linear program)",
                },
            });
        }
        // Cholesky, row by row, with L row-major (row i contiguous), so every inner product
        // runs over contiguous memory. Row j of L is zero before the first non-zero of row j
        // of H (the envelope).
        let (l, start) = (&mut s.l, &mut s.start);
        for j in 0..n {
            start[j] = (0..j).find(|&k| h[k * n + j] != 0.0).unwrap_or(j);
        }
        for j in 0..n {
            let sj = start[j];
            let (done, rest) = l.split_at_mut(j * n);
            let row_j = &mut rest[..n];
            row_j[..sj].iter_mut().for_each(|v| *v = 0.0);
            for k in sj..j {
                let from = sj.max(start[k]);
                let row_k = &done[k * n..k * n + k + 1];
                row_j[k] = (h[k * n + j] - dot(&row_j[from..k], &row_k[from..k])) / row_k[k];
            }
            let mut d = h[j * n + j] - dot(&row_j[sj..j], &row_j[sj..j]);
            self.proximal[j] = 0.0;
            if d < -NEGATIVE_PIVOT * max_diag {
                return Err(QpError::NotConvex { pivot: j, value: d });
            }
            if d <= ZERO_PIVOT * max_diag {
                let e = PROXIMAL_WEIGHT * max_diag;
                self.proximal[j] = e - d;
                self.is_proximal = true;
                d = e;
            }
            row_j[j] = d.sqrt();
            row_j[j + 1..].iter_mut().for_each(|v| *v = 0.0);
        }
        // Y = L^-1, row by row (L Y = I: y_i = (e_i - sum_k L[i,k] y_k) / L[i,i]). Row i of
        // Y starts at the smallest start of the rows it combines; `start` becomes Y's.
        let y = &mut s.y;
        y.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..n {
            let (done, rest) = y.split_at_mut(i * n);
            let y_i = &mut rest[..i + 1];
            y_i[i] = 1.0;
            let mut first = i;
            for k in start[i]..i {
                let coef = -l[i * n + k];
                if coef == 0.0 {
                    continue;
                }
                let sk = start[k];
                first = first.min(sk);
                for (yv, yk) in y_i[sk..k + 1]
                    .iter_mut()
                    .zip(&done[k * n + sk..k * n + k + 1])
                {
                    *yv += coef * yk;
                }
            }
            let inv = 1.0 / l[i * n + i];
            y_i.iter_mut().for_each(|v| *v *= inv);
            start[i] = first;
        }
        // Pack the columns of Y down to their envelope.
        self.col_end.clear();
        self.offset.clear();
        self.packed.clear();
        for k in 0..n {
            let end = (k..n)
                .rev()
                .find(|&i| y[i * n + k] != 0.0)
                .map_or(k + 1, |i| i + 1);
            self.offset.push(self.packed.len());
            self.col_end.push(end);
            for i in k..end {
                self.packed.push(y[i * n + k]);
            }
        }
        Ok(())
    }
}

fn resize(v: &mut Vec<f64>, len: usize) {
    if v.len() != len {
        v.resize(len, 0.0);
    }
}

/// A least-recently-used cache of [`Factor`]s keyed by the Hessian's contents.
#[derive(Debug, Clone)]
pub(super) struct FactorCache {
    entries: Vec<Entry>,
    /// The fingerprint of each entry's Hessian (`None`: the entry is empty), apart from the
    /// entries so that a lookup reads a few contiguous cache lines rather than one or two per
    /// entry.
    hashes: Vec<Option<u64>>,
    clock: u64,
    scratch: Scratch,
    hits: u64,
    misses: u64,
}

#[derive(Debug, Clone)]
struct Entry {
    /// The lower triangle of the Hessian it was built from, each column down to its last
    /// non-zero (`hessian_end`), packed.
    hessian: Vec<f64>,
    hessian_end: Vec<usize>,
    factor: Factor,
    used: u64,
}

impl FactorCache {
    /// A cache of `slots` factors of dimension up to `n`, all storage allocated now.
    pub fn new(slots: usize, n: usize) -> Self {
        let entries = (0..slots.max(1))
            .map(|_| Entry {
                hessian: Vec::with_capacity(n * (n + 1) / 2),
                hessian_end: Vec::with_capacity(n),
                factor: Factor::with_capacity(n),
                used: 0,
            })
            .collect();
        Self {
            hashes: vec![None; slots.max(1)],
            entries,
            clock: 0,
            scratch: Scratch {
                l: Vec::with_capacity(n * n),
                y: Vec::with_capacity(n * n),
                start: Vec::with_capacity(n),
            },
            hits: 0,
            misses: 0,
        }
    }

    /// (hits, misses) so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.hits, self.misses)
    }

    /// The factor of the column-major `n x n` Hessian `h`, computed on a miss.
    pub fn get(&mut self, h: &[f64], n: usize) -> Result<&Factor, QpError> {
        self.clock += 1;
        let hash = hash_diagonal(h, n);
        let hit = (0..self.hashes.len()).find(|&i| {
            self.hashes[i] == Some(hash) && {
                let e = &self.entries[i];
                e.factor.n == n && e.same_hessian(h, n)
            }
        });
        let index = match hit {
            Some(i) => {
                self.hits += 1;
                i
            }
            None => {
                self.misses += 1;
                let i = (0..self.entries.len())
                    .min_by_key(|&i| self.hashes[i].map_or(0, |_| self.entries[i].used))
                    .unwrap_or(0);
                let entry = &mut self.entries[i];
                // Empty until the factor is complete (a failed factorization leaves it empty).
                self.hashes[i] = None;
                entry.factor.compute(h, n, &mut self.scratch)?;
                entry.store_hessian(h, n);
                self.hashes[i] = Some(hash);
                i
            }
        };
        let entry = &mut self.entries[index];
        entry.used = self.clock;
        Ok(&entry.factor)
    }
}

impl Entry {
    fn store_hessian(&mut self, h: &[f64], n: usize) {
        self.hessian.clear();
        self.hessian_end.clear();
        for c in 0..n {
            let col = &h[c * n..(c + 1) * n];
            let end = (c..n)
                .rev()
                .find(|&r| col[r] != 0.0)
                .map_or(c + 1, |r| r + 1);
            self.hessian_end.push(end);
            self.hessian.extend_from_slice(&col[c..end]);
        }
    }

    /// True when `h`'s lower triangle equals the stored one bit for bit, zeros included (a
    /// `-0.0` where the stored one has `0.0` is a miss, which only costs a factorization).
    /// Bits are compared without branches, so the comparison of a hit vectorizes.
    fn same_hessian(&self, h: &[f64], n: usize) -> bool {
        const MAGNITUDE: u64 = !(1 << 63);
        if self.hessian_end.len() != n {
            return false;
        }
        let mut at = 0;
        for c in 0..n {
            let col = &h[c * n..(c + 1) * n];
            let end = self.hessian_end[c];
            let stored = &self.hessian[at..at + end - c];
            let differ = col[c..end]
                .iter()
                .zip(stored)
                .fold(0, |d, (x, y)| d | (x.to_bits() ^ y.to_bits()));
            let below = col[end..]
                .iter()
                .fold(0, |d, v| d | (v.to_bits() & MAGNITUDE));
            if differ | below != 0 {
                return false;
            }
            at += end - c;
        }
        true
    }
}

/// A multiply-xor hash of the bits of the diagonal: a fingerprint that tells the Hessians of
/// different gait phases apart (their diagonals differ), while the exact comparison of the
/// lower triangle decides.
fn hash_diagonal(h: &[f64], n: usize) -> u64 {
    const K: u64 = 0x9e37_79b9_7f4a_7c15;
    (0..n).fold(n as u64, |acc, i| {
        (acc ^ h[i * n + i].to_bits())
            .wrapping_mul(K)
            .rotate_left(29)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize) -> Vec<f64> {
        // H = B'B + I with a fixed B.
        let b: Vec<f64> = (0..n * n)
            .map(|k| ((k * 7 + 3) % 11) as f64 / 11.0 - 0.5)
            .collect();
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let mut v = if i == j { 1.0 } else { 0.0 };
                for k in 0..n {
                    v += b[i * n + k] * b[j * n + k];
                }
                h[j * n + i] = v;
            }
        }
        h
    }

    /// Checks `L^-T L^-1 H = I` through the dense `L^-T`, on a dense and a block-diagonal
    /// Hessian (whose factor is packed to its envelope).
    #[test]
    fn inverse_factor_inverts_the_hessian() {
        let n = 7;
        let dense = spd(n);
        let mut block = dense.clone();
        for i in 0..n {
            for j in 0..n {
                if (i < 3) != (j < 3) {
                    block[j * n + i] = 0.0;
                }
            }
        }
        let mut cache = FactorCache::new(2, n);
        for h in [&dense, &block] {
            let f = cache.get(h, n).unwrap().clone();
            assert!(!f.is_proximal);
            let mut u = vec![0.0; n * n];
            f.dense_inverse_t(&mut u);
            for i in 0..n {
                for j in 0..n {
                    let mut v = 0.0;
                    for k in 0..n {
                        let uut_ik: f64 = (0..n).map(|c| u[c * n + i] * u[c * n + k]).sum();
                        v += uut_ik * h[j * n + k];
                    }
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((v - want).abs() < 1e-10, "({i},{j}) = {v}");
                }
            }
            // The packed products agree with the dense matrix.
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let (mut y, mut x) = (vec![0.0; n], vec![0.0; n]);
            f.apply_inverse(&a, &mut y);
            f.apply_inverse_t(&a, &mut x);
            for r in 0..n {
                let by_u: f64 = (0..n).map(|c| u[r * n + c] * a[c]).sum();
                let by_ut: f64 = (0..n).map(|c| u[c * n + r] * a[c]).sum();
                assert!((y[r] - by_u).abs() < 1e-12 && (x[r] - by_ut).abs() < 1e-12);
            }
        }
        assert_eq!(cache.counts(), (0, 2));
        cache.get(&dense, n).unwrap();
        assert_eq!(cache.counts(), (1, 2));
        // A Hessian differing only outside the stored envelope is not a hit.
        let mut other = block.clone();
        other[n - 1] = 1e-3;
        other[(n - 1) * n] = 1e-3;
        cache.get(&other, n).unwrap();
        assert_eq!(cache.counts(), (1, 3));
    }

    #[test]
    fn semi_definite_hessians_get_a_proximal_diagonal_and_indefinite_ones_fail() {
        let mut h = vec![0.0; 9];
        h[0] = 2.0;
        h[4] = 0.0;
        h[8] = 1.0;
        let mut cache = FactorCache::new(1, 3);
        let f = cache.get(&h, 3).unwrap();
        assert!(f.is_proximal);
        assert!(f.proximal[1] > 0.0 && f.proximal[0] == 0.0 && f.proximal[2] == 0.0);
        h[4] = -1.0;
        assert!(matches!(
            cache.get(&h, 3),
            Err(QpError::NotConvex { pivot: 1, .. })
        ));
    }
}
