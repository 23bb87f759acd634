//! Recording and replay of the daemon: `walkgen daemon --record FILE.mcap` (or `[record]` in
//! the configuration file) writes everything the daemon saw and did into MCAP files, and
//! `walkgen replay FILE.mcap` runs the recorded inputs through the pure core again and
//! checks that every reference comes out bit for bit the same.
//!
//! - [`entry`]: what the tick hands over, one fixed-size `Copy` [`Entry`] per input, tick
//!   and status, through a wait-free SPSC ring ([`writer::RecordSink`], `rtrb`): the tick
//!   never blocks, never allocates, and counts what it had to drop when the ring is full.
//! - [`writer`]: the logger thread that drains the ring into MCAP segments rotated by size
//!   or age, each finished (summary and index written) and self-contained (the configuration,
//!   robot and URDF files as attachments, the session as metadata).
//! - [`json`]: the encoding, JSON with a JSON schema per channel plus a `foxglove.SceneUpdate`
//!   top view (docs/recording.md says why).
//! - [`read`]: a recording read back, with errors that say what is wrong with the file.
//! - [`replay`]: `walkgen replay`.
//! - [`sim`]: `walkgen sim --record`, the tracker plant's run recorded the same way.

pub mod entry;
pub mod json;
pub mod read;
pub mod replay;
pub mod sim;
pub mod writer;

use std::path::PathBuf;

use serde::Deserialize;

pub use entry::{Entry, QpStats, Received, TickRecord};
pub use writer::{RecordSink, RecorderHandle, RecorderReport, Session};

/// How the segments are compressed (`record.compression`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Compression {
    /// zstd chunks (about 8x smaller; every MCAP reader has it).
    #[default]
    Zstd,
    /// Uncompressed chunks.
    None,
}

/// `[record]`: the daemon's recording.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordSettings {
    /// Record into this file (`walkgen daemon --record FILE` overrides it); absent, the
    /// daemon records only with `--record`. A relative path is taken from the working
    /// directory.
    pub path: Option<PathBuf>,
    /// Entries the ring between the tick and the logger holds (about 1.6 kB each; a tick
    /// makes 2 to 4): when the logger falls behind by more, the tick drops and counts.
    pub queue_entries: usize,
    /// A segment is finished and the next one started when it reaches this size, MB.
    pub segment_max_mb: u64,
    /// ... or this age, s.
    pub segment_max_s: u64,
    /// `"zstd"` or `"none"`.
    pub compression: Compression,
    /// The top view (`/walkgen/scene`) is written every this many ticks.
    pub scene_every_ticks: u64,
}

impl Default for RecordSettings {
    fn default() -> Self {
        Self {
            path: None,
            queue_entries: 8192,
            segment_max_mb: 256,
            segment_max_s: 300,
            compression: Compression::Zstd,
            scene_every_ticks: 40,
        }
    }
}

impl RecordSettings {
    /// Checks every range; on failure says which dotted key (`record.*`) is wrong and why.
    pub fn validate(&self) -> Result<(), String> {
        let invalid = |key: &str, reason: String| Err(format!("key `{key}`: {reason}"));
        if !(64..=1_000_000).contains(&self.queue_entries) {
            return invalid(
                "record.queue_entries",
                format!("must be in [64, 1000000], got {}", self.queue_entries),
            );
        }
        if !(1..=100_000).contains(&self.segment_max_mb) {
            return invalid(
                "record.segment_max_mb",
                format!("must be in [1, 100000] MB, got {}", self.segment_max_mb),
            );
        }
        if !(1..=86_400).contains(&self.segment_max_s) {
            return invalid(
                "record.segment_max_s",
                format!("must be in [1, 86400] s, got {}", self.segment_max_s),
            );
        }
        if !(1..=10_000).contains(&self.scene_every_ticks) {
            return invalid(
                "record.scene_every_ticks",
                format!("must be in [1, 10000], got {}", self.scene_every_ticks),
            );
        }
        if self.path.as_ref().is_some_and(|p| p.as_os_str().is_empty()) {
            return invalid("record.path", "must not be empty".into());
        }
        Ok(())
    }
}

/// The name of `feedback` in the files (`"measured"`, `"model"`).
pub fn feedback_name(feedback: crate::daemon::Feedback) -> &'static str {
    match feedback {
        crate::daemon::Feedback::Measured => "measured",
        crate::daemon::Feedback::Model => "model",
    }
}

/// The file of segment `index` of a recording started as `first`: `first` itself, then
/// `STEM.001.mcap`, `STEM.002.mcap`, ... beside it.
pub fn segment_path(first: &std::path::Path, index: u32) -> PathBuf {
    if index == 0 {
        return first.to_path_buf();
    }
    let stem = first.file_stem().unwrap_or_default().to_string_lossy();
    let ext = first
        .extension()
        .map_or("mcap".into(), |e| e.to_string_lossy());
    first.with_file_name(format!("{stem}.{index:03}.{ext}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_name_their_key() {
        let bad = RecordSettings {
            queue_entries: 3,
            ..RecordSettings::default()
        };
        assert!(bad.validate().unwrap_err().contains("record.queue_entries"));
        let bad = RecordSettings {
            segment_max_s: 0,
            ..RecordSettings::default()
        };
        assert!(bad.validate().unwrap_err().contains("record.segment_max_s"));
        assert!(RecordSettings::default().validate().is_ok());
        let parsed: Result<RecordSettings, _> = toml::from_str("queue_entrie = 5");
        assert!(parsed.unwrap_err().to_string().contains("queue_entrie"));
    }

    #[test]
    fn segments_are_numbered_beside_the_first() {
        let first = std::path::Path::new("/tmp/x/run.mcap");
        assert_eq!(segment_path(first, 0), first);
        assert_eq!(
            segment_path(first, 2),
            std::path::Path::new("/tmp/x/run.002.mcap")
        );
    }
}
