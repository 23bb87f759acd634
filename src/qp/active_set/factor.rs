//! The Hessian side of the active-set solver: the inverse Cholesky factor `L^-T` of `H`
//! (`H = L L'`), which is the solver's initial `J` matrix, and a cache of those factors keyed
//! by the Hessian's contents. In the LMPC the Hessian depends only on the gait phase (which
//! samples belong to which step, how many steps, the length of the first interval), so a
//! receding horizon meets the same few Hessians again and again.
//!
//! A Hessian that is only semi-definite (a footstep that appears in no cost term) has zero
//! pivots; they are replaced by a small positive value `e_i` and recorded, so the solver works
//! on `H + diag(e)` and removes the difference by proximal iterations.

use super::working_set::dot;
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
    /// `L^-T`, upper triangular, column-major with stride `n`.
    pub inv_chol_t: Vec<f64>,
    /// First structurally non-zero row of each column of `L^-T` (its envelope): products
    /// with a column start there. A block-diagonal Hessian (the x and y axes of the LMPC)
    /// keeps `L^-T` block diagonal, which halves those products.
    pub start: Vec<usize>,
    /// `L^-1`, lower triangular, column-major with stride `n` (the same numbers as
    /// `inv_chol_t`, laid out so that `L^-1 a` is a sum of columns over the non-zeros of `a`).
    pub inv_chol: Vec<f64>,
    /// One past the last structurally non-zero row of each column of `L^-1`.
    pub col_end: Vec<usize>,
    /// The diagonal `e` added to the zero pivots (all zero for a definite Hessian).
    pub proximal: Vec<f64>,
    /// True when some `e_i > 0`.
    pub is_proximal: bool,
}

impl Factor {
    fn with_capacity(n: usize) -> Self {
        Self {
            n: 0,
            inv_chol_t: Vec::with_capacity(n * n),
            start: Vec::with_capacity(n),
            inv_chol: Vec::with_capacity(n * n),
            col_end: Vec::with_capacity(n),
            proximal: Vec::with_capacity(n),
            is_proximal: false,
        }
    }

    /// Factors the column-major `n x n` symmetric `h` (only its lower triangle is read),
    /// using `l` (n * n) as scratch.
    fn compute(&mut self, h: &[f64], n: usize, l: &mut Vec<f64>) -> Result<(), QpError> {
        self.n = n;
        resize(l, n * n);
        resize(&mut self.inv_chol_t, n * n);
        resize(&mut self.proximal, n);
        if self.start.len() != n {
            self.start.resize(n, 0);
            self.col_end.resize(n, 0);
        }
        resize(&mut self.inv_chol, n * n);
        self.is_proximal = false;
        let max_diag = (0..n).map(|i| h[i * n + i]).fold(0.0_f64, f64::max);
        if max_diag <= 0.0 && n > 0 {
            return Err(QpError::NotConvex {
                pivot: 0,
                value: h[0],
            });
        }
        // Cholesky, row by row, with `l` row-major (row i of L is contiguous), so every inner
        // product runs over contiguous memory. Row j of L is zero before the first non-zero
        // of row j of H (the envelope), kept in `start` meanwhile.
        for j in 0..n {
            self.start[j] = (0..j).find(|&k| h[k * n + j] != 0.0).unwrap_or(j);
        }
        for j in 0..n {
            let sj = self.start[j];
            let (done, rest) = l.split_at_mut(j * n);
            let row_j = &mut rest[..n];
            row_j[..sj].iter_mut().for_each(|v| *v = 0.0);
            for k in sj..j {
                let s = sj.max(self.start[k]);
                let row_k = &done[k * n..k * n + k + 1];
                row_j[k] = (h[k * n + j] - dot(&row_j[s..k], &row_k[s..k])) / row_k[k];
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
        // Y = L^-1, row by row (L Y = I: y_i = (e_i - sum_k L[i,k] y_k) / L[i,i]). Row c of Y
        // is column c of L^-T, so Y row-major is exactly L^-T column-major. Row i of Y starts
        // at the smallest start of the rows it combines; `start` becomes that of Y.
        let u = &mut self.inv_chol_t;
        u.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..n {
            let (done, rest) = u.split_at_mut(i * n);
            let y_i = &mut rest[..i + 1];
            y_i[i] = 1.0;
            let mut first = i;
            for k in self.start[i]..i {
                let coef = -l[i * n + k];
                if coef == 0.0 {
                    continue;
                }
                let sk = self.start[k];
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
            self.start[i] = first;
        }
        // The column-major copy of L^-1 and its column ends.
        self.col_end.iter_mut().enumerate().for_each(|(k, e)| *e = k + 1);
        for i in 0..n {
            for k in self.start[i]..=i {
                let v = self.inv_chol_t[i * n + k];
                self.inv_chol[k * n + i] = v;
                if v != 0.0 {
                    self.col_end[k] = i + 1;
                }
            }
        }
        Ok(())
    }
}

impl Factor {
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
            let end = self.col_end[k];
            lo = lo.min(k);
            hi = hi.max(end);
            for (o, y) in out[k..end].iter_mut().zip(&self.inv_chol[k * n + k..k * n + end]) {
                *o += ak * y;
            }
        }
        if lo >= hi { (0, 0) } else { (lo, hi) }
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
    clock: u64,
    scratch: Vec<f64>,
    hits: u64,
    misses: u64,
}

#[derive(Debug, Clone)]
struct Entry {
    hash: u64,
    /// The lower triangle of the Hessian it was built from, packed by columns.
    hessian: Vec<f64>,
    factor: Factor,
    used: u64,
    valid: bool,
}

impl FactorCache {
    /// A cache of `slots` factors of dimension up to `n`, all storage allocated now.
    pub fn new(slots: usize, n: usize) -> Self {
        let entries = (0..slots.max(1))
            .map(|_| Entry {
                hash: 0,
                hessian: Vec::with_capacity(n * (n + 1) / 2),
                factor: Factor::with_capacity(n),
                used: 0,
                valid: false,
            })
            .collect();
        Self {
            entries,
            clock: 0,
            scratch: Vec::with_capacity(n * n),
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
        let hash = hash_lower(h, n);
        let hit = self.entries.iter().position(|e| {
            e.valid && e.hash == hash && e.factor.n == n && same_lower(&e.hessian, h, n)
        });
        let index = match hit {
            Some(i) => {
                self.hits += 1;
                i
            }
            None => {
                self.misses += 1;
                let i = self
                    .entries
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, e)| if e.valid { e.used } else { 0 })
                    .map(|(i, _)| i)
                    .unwrap_or(0);
                let entry = &mut self.entries[i];
                entry.valid = false;
                entry.factor.compute(h, n, &mut self.scratch)?;
                entry.hessian.clear();
                for c in 0..n {
                    entry.hessian.extend_from_slice(&h[c * n + c..(c + 1) * n]);
                }
                entry.hash = hash;
                entry.valid = true;
                i
            }
        };
        let entry = &mut self.entries[index];
        entry.used = self.clock;
        Ok(&entry.factor)
    }
}

/// A multiply-xor hash of the bits of the lower triangle, four independent lanes.
fn hash_lower(h: &[f64], n: usize) -> u64 {
    const K: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut lanes = [n as u64, 1, 2, 3];
    for c in 0..n {
        let col = &h[c * n + c..(c + 1) * n];
        let chunks = col.chunks_exact(4);
        for (i, v) in chunks.remainder().iter().enumerate() {
            lanes[i] = (lanes[i] ^ v.to_bits()).wrapping_mul(K).rotate_left(29);
        }
        for chunk in chunks {
            for i in 0..4 {
                lanes[i] = (lanes[i] ^ chunk[i].to_bits())
                    .wrapping_mul(K)
                    .rotate_left(29);
            }
        }
    }
    lanes
        .iter()
        .fold(0, |acc: u64, l| (acc ^ l).wrapping_mul(K).rotate_left(31))
}

fn same_lower(packed: &[f64], h: &[f64], n: usize) -> bool {
    let mut at = 0;
    for c in 0..n {
        let col = &h[c * n + c..(c + 1) * n];
        if packed.get(at..at + col.len()) != Some(col) {
            return false;
        }
        at += col.len();
    }
    at == packed.len()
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

    #[test]
    fn inverse_factor_inverts_the_hessian() {
        let n = 7;
        let h = spd(n);
        let mut cache = FactorCache::new(2, n);
        let f = cache.get(&h, n).unwrap().clone();
        assert!(!f.is_proximal);
        // U U' H = I.
        let u = &f.inv_chol_t;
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
        assert_eq!(cache.counts(), (0, 1));
        cache.get(&h, n).unwrap();
        assert_eq!(cache.counts(), (1, 1));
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
