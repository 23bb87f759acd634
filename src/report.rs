//! The JSON reports that the live processes write at exit and the simulator's summary embeds:
//! duration percentiles in microseconds and the file writer. The percentiles use the
//! nearest-rank definition of [`crate::rt::stats`], its one implementation.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::rt::{LatencyHistogram, nearest_rank};

/// p50 / p99 / max of a set of durations, microseconds (zeros when there are none).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PercentilesUs {
    /// Median.
    pub p50: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl PercentilesUs {
    /// Percentiles of `values_us`.
    pub fn of(values_us: &[f64]) -> Self {
        if values_us.is_empty() {
            return Self::default();
        }
        let mut v = values_us.to_vec();
        v.sort_by(f64::total_cmp);
        let rank = |percent: usize| v[nearest_rank(v.len(), percent) - 1];
        Self {
            p50: rank(50),
            p99: rank(99),
            max: v[v.len() - 1],
        }
    }

    /// Percentiles of a run's histogram (its bounds, ns, in µs).
    pub fn of_histogram(h: &LatencyHistogram) -> Self {
        h.summary().map_or_else(Self::default, |p| Self {
            p50: p.p50_ns as f64 * 1e-3,
            p99: p.p99_ns as f64 * 1e-3,
            max: p.max_ns as f64 * 1e-3,
        })
    }
}

/// Writes `value` as pretty JSON to `path`, with a message naming the file on failure.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<(), String> {
    let text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())?;
    std::fs::write(path, text + "\n")
        .map_err(|e| format!("{}: cannot write the report: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let p = PercentilesUs::of(&v);
        assert_eq!((p.p50, p.p99, p.max), (50.0, 99.0, 100.0));
        assert_eq!(PercentilesUs::of(&[]), PercentilesUs::default());
    }
}
