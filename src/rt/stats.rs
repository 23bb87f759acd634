//! Allocation-free latency statistics for the loop: a [`SlidingWindow`] of recent samples for
//! the status message and a [`LatencyHistogram`] of a whole run for reports.
//!
//! Samples are durations in nanoseconds (wake-up lateness, step time). Percentiles use the
//! nearest-rank definition: the p-th percentile of n samples is the ⌈p·n/100⌉-th smallest, so
//! it is always one of the samples (for the window) or a bound on one (for the histogram).

use std::fmt;

/// Window length for the 10 Hz status message: the last 2 s of a 5 ms loop.
pub const STATUS_WINDOW_LEN: usize = 400;

/// Summary of a set of duration samples, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Percentiles {
    /// Number of samples summarised (at least 1).
    pub count: u64,
    /// Smallest sample, ns (exact).
    pub min_ns: u64,
    /// Median, ns.
    pub p50_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// Largest sample, ns (exact).
    pub max_ns: u64,
}

impl fmt::Display for Percentiles {
    /// `n=400 min 7.4 p50 20.6 p99 180.2 max 652.3 µs`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let us = |ns: u64| ns as f64 / 1e3;
        write!(
            f,
            "n={} min {:.1} p50 {:.1} p99 {:.1} max {:.1} µs",
            self.count,
            us(self.min_ns),
            us(self.p50_ns),
            us(self.p99_ns),
            us(self.max_ns)
        )
    }
}

/// 1-based nearest rank of the `percent`-th percentile of `n >= 1` samples.
pub fn nearest_rank(n: usize, percent: usize) -> usize {
    (percent * n).div_ceil(100).clamp(1, n)
}

/// The last `N` duration samples, as `u32` nanoseconds, with exact percentiles.
///
/// `u32` ns keeps sub-µs resolution, exact integer order, and 8 bytes per slot (samples plus
/// scratch); it saturates at `u32::MAX` ns ≈ 4.29 s, far beyond anything but a stalled machine,
/// which then reads as "≥ 4.29 s". Both arrays live inline: construction allocates nothing and
/// neither do [`record_ns`](Self::record_ns) and [`summary`](Self::summary). [`summary`] costs
/// a copy of N samples and two `select_nth_unstable` (O(N)); at N = 400 and 10 Hz it is
/// negligible, but call it off the tick's critical path if N is large.
///
/// [`summary`]: Self::summary
#[derive(Debug, Clone)]
pub struct SlidingWindow<const N: usize> {
    samples: [u32; N],
    scratch: [u32; N],
    /// Slot the next sample goes to.
    next: usize,
    /// Valid samples, `<= N`; while `< N` they are `samples[..len]`.
    len: usize,
}

impl<const N: usize> Default for SlidingWindow<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> SlidingWindow<N> {
    /// An empty window. `N` must be at least 1 (checked at compile time).
    pub const fn new() -> Self {
        const { assert!(N > 0, "a SlidingWindow holds at least one sample") };
        Self {
            samples: [0; N],
            scratch: [0; N],
            next: 0,
            len: 0,
        }
    }

    /// Records a sample, ns (saturated to `u32::MAX`), replacing the oldest once full.
    pub fn record_ns(&mut self, sample_ns: u64) {
        self.samples[self.next] = u32::try_from(sample_ns).unwrap_or(u32::MAX);
        self.next = if self.next + 1 == N { 0 } else { self.next + 1 };
        self.len = (self.len + 1).min(N);
    }

    /// Number of samples held (at most `N`).
    pub fn len(&self) -> usize {
        self.len
    }

    /// True before the first sample.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forgets all samples.
    pub fn clear(&mut self) {
        self.next = 0;
        self.len = 0;
    }

    /// Exact min / p50 / p99 / max of the samples held, or `None` if empty. Works in the
    /// preallocated scratch array; the samples themselves are not reordered.
    pub fn summary(&mut self) -> Option<Percentiles> {
        let n = self.len;
        if n == 0 {
            return None;
        }
        let s = &mut self.scratch[..n];
        s.copy_from_slice(&self.samples[..n]);
        let i50 = nearest_rank(n, 50) - 1;
        let i99 = nearest_rank(n, 99) - 1;
        let (below, &mut p50, above) = s.select_nth_unstable(i50);
        let min = below.iter().copied().min().unwrap_or(p50);
        let (p99, max) = if i99 == i50 {
            (p50, above.iter().copied().max().unwrap_or(p50))
        } else {
            let (_, &mut p99, top) = above.select_nth_unstable(i99 - i50 - 1);
            (p99, top.iter().copied().max().unwrap_or(p99))
        };
        Some(Percentiles {
            count: n as u64,
            min_ns: min.into(),
            p50_ns: p50.into(),
            p99_ns: p99.into(),
            max_ns: max.into(),
        })
    }
}

/// Linear bins: 1 µs wide, covering [0, 1024) µs.
const LINEAR_BINS: usize = 1024;
/// log2 of the first value, in µs, of the logarithmic range (1024 µs).
const LOG_START_SHIFT: u32 = 10;
/// Bins per octave in the logarithmic range: each is 1/64 of its octave's lower edge wide.
const SUB_BITS: u32 = 6;
/// Octaves covered: [2^10, 2^24) µs = [1.024 ms, 16.78 s).
const OCTAVES: usize = 14;
/// All bins, plus one overflow bin for ≥ 16.78 s.
const BINS: usize = LINEAR_BINS + (OCTAVES << SUB_BITS) + 1;
const NS_PER_US: u64 = 1_000;

/// A fixed-size histogram of durations for a whole run: count, exact min and max, mean, and
/// percentiles with a bounded error.
///
/// # Bins
///
/// - 1024 linear bins 1 µs wide for [0, 1.024 ms): percentiles below 1 ms are exact to 1 µs.
/// - 14 octaves [2^k, 2^(k+1)) µs, k = 10..=23, each cut into 64 equal bins (log-linear, as in
///   HdrHistogram): from 1.024 ms to 16.78 s a bin is 2^(k−6) µs wide, at most 1/64 ≈ 1.6 % of
///   the value (16 µs wide just above 1 ms, 262 ms just below 16.78 s).
/// - One overflow bin for ≥ 16.78 s.
///
/// 1921 `u64` counters (15 KiB), allocated once in [`new`](Self::new); recording and the
/// queries never allocate. A percentile is reported as the upper edge of its bin (minus 1 ns),
/// clamped to the exact max: it never underestimates, and overestimates by less than the width
/// of that bin.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    counts: Box<[u64]>,
    count: u64,
    sum_ns: u128,
    min_ns: u64,
    max_ns: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram (the only allocation it makes).
    pub fn new() -> Self {
        Self {
            counts: vec![0; BINS].into_boxed_slice(),
            count: 0,
            sum_ns: 0,
            min_ns: u64::MAX,
            max_ns: 0,
        }
    }

    /// Records one duration, ns.
    pub fn record_ns(&mut self, sample_ns: u64) {
        self.counts[bin_index(sample_ns)] += 1;
        self.count += 1;
        self.sum_ns += u128::from(sample_ns);
        self.min_ns = self.min_ns.min(sample_ns);
        self.max_ns = self.max_ns.max(sample_ns);
    }

    /// Number of samples recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Mean, ns (exact up to rounding), or `None` if empty.
    pub fn mean_ns(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum_ns as f64 / self.count as f64)
    }

    /// Forgets all samples.
    pub fn clear(&mut self) {
        self.counts.fill(0);
        self.count = 0;
        self.sum_ns = 0;
        self.min_ns = u64::MAX;
        self.max_ns = 0;
    }

    /// The nearest-rank `percent`-th percentile (0 < percent <= 100), ns, as an upper bound
    /// within one bin width; `None` if empty. `percentile_ns(100.0)` is the exact max.
    pub fn percentile_ns(&self, percent: f64) -> Option<u64> {
        if self.count == 0 {
            return None;
        }
        let rank = ((percent / 100.0) * self.count as f64).ceil() as u64;
        let rank = rank.clamp(1, self.count);
        if rank == self.count {
            return Some(self.max_ns);
        }
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                let (_, hi_ns) = bin_bounds_ns(i);
                return Some(hi_ns.saturating_sub(1).clamp(self.min_ns, self.max_ns));
            }
        }
        Some(self.max_ns) // unreachable: the counts add up to `count`
    }

    /// Count, exact min and max, p50 and p99; `None` if empty.
    pub fn summary(&self) -> Option<Percentiles> {
        Some(Percentiles {
            count: self.count,
            min_ns: (self.count > 0).then_some(self.min_ns)?,
            p50_ns: self.percentile_ns(50.0)?,
            p99_ns: self.percentile_ns(99.0)?,
            max_ns: self.max_ns,
        })
    }
}

/// The bin holding `ns`.
fn bin_index(ns: u64) -> usize {
    let us = ns / NS_PER_US;
    if us < LINEAR_BINS as u64 {
        return us as usize;
    }
    let octave = (63 - us.leading_zeros() - LOG_START_SHIFT) as usize;
    if octave >= OCTAVES {
        return BINS - 1;
    }
    let shift = octave as u32 + LOG_START_SHIFT - SUB_BITS;
    let sub = ((us >> shift) & ((1 << SUB_BITS) - 1)) as usize;
    LINEAR_BINS + (octave << SUB_BITS) + sub
}

/// The half-open range `[lo, hi)` of bin `i`, ns (`hi = u64::MAX` for the overflow bin).
fn bin_bounds_ns(i: usize) -> (u64, u64) {
    if i < LINEAR_BINS {
        let lo = i as u64 * NS_PER_US;
        return (lo, lo + NS_PER_US);
    }
    if i == BINS - 1 {
        return (
            (1u64 << (LOG_START_SHIFT as usize + OCTAVES)) * NS_PER_US,
            u64::MAX,
        );
    }
    let octave = ((i - LINEAR_BINS) >> SUB_BITS) as u32;
    let sub = ((i - LINEAR_BINS) & ((1 << SUB_BITS) - 1)) as u64;
    let width_us = 1u64 << (octave + LOG_START_SHIFT - SUB_BITS);
    let lo_us = (1u64 << (octave + LOG_START_SHIFT)) + sub * width_us;
    (lo_us * NS_PER_US, (lo_us + width_us) * NS_PER_US)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random sequence (xorshift64*), no dependency.
    fn lcg(seed: &mut u64) -> u64 {
        *seed ^= *seed >> 12;
        *seed ^= *seed << 25;
        *seed ^= *seed >> 27;
        seed.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    #[test]
    fn window_percentiles_are_exact_nearest_rank() {
        let mut w = SlidingWindow::<100>::new();
        assert_eq!(w.summary(), None);
        // 1..=100 in a scrambled order.
        for i in 0..100u64 {
            w.record_ns((i * 37) % 100 + 1);
        }
        let s = w.summary().unwrap();
        assert_eq!(
            s,
            Percentiles {
                count: 100,
                min_ns: 1,
                p50_ns: 50,
                p99_ns: 99,
                max_ns: 100
            }
        );
        // Summaries do not disturb the samples.
        assert_eq!(w.summary(), Some(s));

        let mut w = SlidingWindow::<8>::new();
        for v in [30, 10, 20] {
            w.record_ns(v);
        }
        let s = w.summary().unwrap();
        assert_eq!(
            (s.count, s.min_ns, s.p50_ns, s.p99_ns, s.max_ns),
            (3, 10, 20, 30, 30)
        );
        w.clear();
        w.record_ns(7);
        let s = w.summary().unwrap();
        assert_eq!(
            (s.count, s.min_ns, s.p50_ns, s.p99_ns, s.max_ns),
            (1, 7, 7, 7, 7)
        );
    }

    #[test]
    fn window_wraps_around_and_keeps_the_last_n() {
        let mut w = SlidingWindow::<10>::new();
        for v in 1..=25u64 {
            w.record_ns(v * 1000);
        }
        assert_eq!(w.len(), 10);
        let s = w.summary().unwrap();
        // Holds 16..=25 µs.
        assert_eq!(s.min_ns, 16_000);
        assert_eq!(s.p50_ns, 20_000);
        assert_eq!(s.p99_ns, 25_000);
        assert_eq!(s.max_ns, 25_000);
        // One huge outlier leaves the window after N more samples.
        w.record_ns(50_000_000_000);
        assert_eq!(
            w.summary().unwrap().max_ns,
            u64::from(u32::MAX),
            "saturated"
        );
        for _ in 0..10 {
            w.record_ns(3);
        }
        assert_eq!(w.summary().unwrap().max_ns, 3);
    }

    #[test]
    fn window_matches_a_sort_on_random_data() {
        let mut seed = 0x1234_5678_9abc_def1;
        let mut w = SlidingWindow::<STATUS_WINDOW_LEN>::new();
        let mut all = Vec::new();
        for _ in 0..1000 {
            let v = lcg(&mut seed) % 5_000_000;
            w.record_ns(v);
            all.push(v);
        }
        let mut last: Vec<u64> = all[all.len() - STATUS_WINDOW_LEN..].to_vec();
        last.sort_unstable();
        let s = w.summary().unwrap();
        assert_eq!(s.min_ns, last[0]);
        assert_eq!(s.p50_ns, last[199]); // rank ⌈0.5·400⌉ = 200
        assert_eq!(s.p99_ns, last[395]); // rank ⌈0.99·400⌉ = 396
        assert_eq!(s.max_ns, last[399]);
    }

    #[test]
    fn bins_tile_the_range_without_gaps() {
        assert_eq!(bin_bounds_ns(0), (0, 1000));
        assert_eq!(
            bin_bounds_ns(LINEAR_BINS - 1).1,
            bin_bounds_ns(LINEAR_BINS).0
        );
        for i in 0..BINS - 1 {
            let (lo, hi) = bin_bounds_ns(i);
            assert!(lo < hi);
            assert_eq!(hi, bin_bounds_ns(i + 1).0, "bin {i}");
            assert_eq!(bin_index(lo), i);
            assert_eq!(bin_index(hi - 1), i);
            if i >= LINEAR_BINS {
                assert!(
                    (hi - lo) * 64 <= lo,
                    "log bins are at most 1/64 of the value wide"
                );
            }
        }
        assert!(bin_bounds_ns(BINS - 1).0 > 10_000_000_000, "covers 10 s");
        assert_eq!(bin_index(u64::MAX), BINS - 1);
    }

    #[test]
    fn histogram_percentiles_are_within_one_bin_of_exact() {
        let mut seed = 42;
        let mut h = LatencyHistogram::new();
        assert_eq!(h.summary(), None);
        let mut all = Vec::new();
        for i in 0..20_000 {
            // Mostly tens of µs, a tail into ms, a few seconds-long outliers.
            let v = match i % 100 {
                0..=96 => 5_000 + lcg(&mut seed) % 60_000,
                97 | 98 => 1_000_000 + lcg(&mut seed) % 20_000_000,
                _ => lcg(&mut seed) % 12_000_000_000,
            };
            h.record_ns(v);
            all.push(v);
        }
        all.sort_unstable();
        let n = all.len();
        for p in [1.0, 10.0, 50.0, 90.0, 97.5, 99.0, 99.5, 99.9] {
            let exact = all[((p / 100.0 * n as f64).ceil() as usize).clamp(1, n) - 1];
            let got = h.percentile_ns(p).unwrap();
            let (lo, hi) = bin_bounds_ns(bin_index(exact));
            assert!(got >= exact, "p{p}: {got} < exact {exact}");
            assert!(
                got - exact < hi - lo,
                "p{p}: {got} vs {exact}, bin width {}",
                hi - lo
            );
        }
        let s = h.summary().unwrap();
        assert_eq!(s.count, n as u64);
        assert_eq!(s.min_ns, all[0]);
        assert_eq!(s.max_ns, all[n - 1]);
        assert_eq!(h.percentile_ns(100.0), Some(all[n - 1]));
        let mean = all.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
        assert!((h.mean_ns().unwrap() - mean).abs() < 1e-6 * mean);
        h.clear();
        assert_eq!(h.count(), 0);
        assert_eq!(h.summary(), None);
    }

    #[test]
    fn histogram_is_exact_to_the_microsecond_below_one_millisecond() {
        let mut h = LatencyHistogram::new();
        for us in 1..=100u64 {
            h.record_ns(us * 1000 + 300);
        }
        // p50 is the 50th sample, 50.3 µs, reported as the top of its 1 µs bin.
        assert_eq!(h.percentile_ns(50.0), Some(50_999));
        assert_eq!(h.summary().unwrap().p99_ns, 99_999);
        assert_eq!(h.summary().unwrap().max_ns, 100_300);
        assert_eq!(h.summary().unwrap().min_ns, 1_300);
    }

    #[test]
    fn percentiles_display_in_microseconds() {
        let p = Percentiles {
            count: 3,
            min_ns: 7_400,
            p50_ns: 20_600,
            p99_ns: 180_200,
            max_ns: 652_300,
        };
        assert_eq!(p.to_string(), "n=3 min 7.4 p50 20.6 p99 180.2 max 652.3 µs");
    }
}
