//! The tick's side of the recording ([`RecordSink`]: a wait-free push into an `rtrb` ring,
//! or a counted drop) and the logger thread that drains it into MCAP segments
//! ([`RecorderHandle`]). A segment is rotated at a tick boundary when it reaches
//! `record.segment_max_mb` or `record.segment_max_s` (counted in ticks, so a replay sees the
//! same cut), and finished at once, so that a crash loses only the open one. Every segment
//! carries the session (metadata `walkgen`) and the configuration, robot and URDF files
//! (attachments), so each one opens alone in a viewer; replay needs them from the first.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;

use serde::{Deserialize, Serialize};

use super::entry::Entry;
use super::json::{self, SceneBuilder, Topic};
use super::{Compression, RecordSettings, segment_path};
use crate::msg;
use crate::qp::SolverKind;

/// The name of the metadata record that describes the session.
pub const SESSION_METADATA: &str = "walkgen";
/// The attachment names of the files a recording carries: the daemon's configuration file.
pub const CONFIG_ATTACHMENT: &str = "config.toml";
/// `walkgen sim --record`'s scenario file, in place of the configuration.
pub const SCENARIO_ATTACHMENT: &str = "scenario.toml";
/// The robot file's attachment.
pub const ROBOT_ATTACHMENT: &str = "robot.toml";
/// The URDF's attachment (its name in the robot file is in the metadata, `urdf`).
pub const URDF_ATTACHMENT: &str = "robot.urdf";

/// Who recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// `walkgen daemon`: the configuration file is attached.
    Daemon,
    /// `walkgen sim --record` on the tracker plant: the scenario file is attached, and the
    /// command-line overrides are in the metadata.
    Sim,
}

impl Source {
    /// The name in the metadata (`source`).
    pub fn name(self) -> &'static str {
        match self {
            Source::Daemon => "daemon",
            Source::Sim => "sim",
        }
    }

    /// The attachment of the file that configures the run.
    pub fn attachment(self) -> &'static str {
        match self {
            Source::Daemon => CONFIG_ATTACHMENT,
            Source::Sim => SCENARIO_ATTACHMENT,
        }
    }
}

/// What a recording needs to be replayed: the files and the choices made at start.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    /// Who recorded.
    pub source: Source,
    /// The configuration file (the scenario file, for `sim`), as read.
    pub config_path: PathBuf,
    /// Its text.
    pub config_text: String,
    /// The robot file, as read.
    pub robot_path: PathBuf,
    /// Its text.
    pub robot_text: String,
    /// The robot file's `urdf` key.
    pub urdf_key: String,
    /// The URDF's bytes.
    pub urdf: Vec<u8>,
    /// The solver in use (`daemon.solver` or `--solver`).
    pub solver: SolverKind,
    /// `--fail-qp-solves`, as given.
    pub qp_faults: Option<String>,
    /// Where the core stood up (`DaemonCore::standing_at`), m.
    pub standing_at_m: Option<[f64; 2]>,
    /// The robot as published on `robot`.
    pub description: msg::RobotDescription,
    /// The control period, ns.
    pub period_ns: u64,
    /// More metadata (`sim`: its overrides).
    pub extra: BTreeMap<String, String>,
}

/// The name of `solver` in the files.
pub fn solver_name(solver: SolverKind) -> &'static str {
    match solver {
        SolverKind::ActiveSet => "active-set",
        SolverKind::Clarabel => "clarabel",
    }
}

impl Session {
    /// The session of a daemon about to run with `config` (its file at `config_path`): reads
    /// the configuration, robot and URDF files.
    pub fn read(
        config_path: &Path,
        robot_path: &Path,
        solver: SolverKind,
        qp_faults: Option<String>,
        description: msg::RobotDescription,
        period_ns: u64,
    ) -> Result<Self, String> {
        let read = |p: &Path| {
            std::fs::read(p).map_err(|e| format!("recording: cannot read {}: {e}", p.display()))
        };
        let text = |p: &Path| {
            String::from_utf8(read(p)?)
                .map_err(|_| format!("recording: {} is not UTF-8 text", p.display()))
        };
        let config_text = text(config_path)?;
        let robot_text = text(robot_path)?;
        let urdf_key = toml::from_str::<toml::Table>(&robot_text)
            .ok()
            .and_then(|t| t.get("urdf").and_then(|u| u.as_str().map(String::from)))
            .ok_or_else(|| format!("recording: {} has no `urdf` key", robot_path.display()))?;
        let urdf_path = robot_path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&urdf_key);
        Ok(Self {
            source: Source::Daemon,
            extra: BTreeMap::new(),
            config_path: config_path.into(),
            config_text,
            robot_path: robot_path.into(),
            robot_text,
            urdf: read(&urdf_path)?,
            urdf_key,
            solver,
            qp_faults,
            standing_at_m: None,
            description,
            period_ns,
        })
    }

    fn metadata(&self, segment: u32, first_tick: u64) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let mut put = |k: &str, v: String| {
            m.insert(k.to_string(), v);
        };
        put("source", self.source.name().into());
        put("walkgen_version", env!("CARGO_PKG_VERSION").into());
        put("message_version", msg::MESSAGE_VERSION.to_string());
        put("segment", segment.to_string());
        put("first_tick", first_tick.to_string());
        put("config_path", self.config_path.display().to_string());
        put("robot_path", self.robot_path.display().to_string());
        put("urdf", self.urdf_key.clone());
        put("solver", solver_name(self.solver).into());
        put("qp_faults", self.qp_faults.clone().unwrap_or_default());
        // Rust prints the shortest text that parses back to the same f64.
        put(
            "standing_at_m",
            self.standing_at_m
                .map_or(String::new(), |p| format!("{:?} {:?}", p[0], p[1])),
        );
        put("period_ns", self.period_ns.to_string());
        m.extend(self.extra.clone());
        m
    }
}

/// The tick's end of the ring: pushes without blocking or allocating, and counts the entries
/// it had to drop because the logger fell behind.
pub struct RecordSink {
    producer: rtrb::Producer<Entry>,
    dropped: Arc<AtomicU64>,
}

impl RecordSink {
    /// Hands `entry` to the logger, or counts it dropped when the ring is full.
    pub fn push(&mut self, entry: Entry) {
        if self.producer.push(entry).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Hands `entry` to the logger, waiting while the ring is full: for offline runs
    /// (`walkgen sim --record`), never for the daemon's tick.
    pub fn push_waiting(&mut self, mut entry: Entry) {
        loop {
            match self.producer.push(entry) {
                Ok(()) => return,
                Err(rtrb::PushError::Full(back)) => {
                    entry = back;
                    std::thread::sleep(std::time::Duration::from_micros(200));
                }
            }
        }
    }

    /// Entries dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// A ring of `capacity` entries with nobody draining it: what a stalled logger looks like to
/// the tick (tests), and the first half of [`start`].
pub fn ring(capacity: usize) -> (RecordSink, rtrb::Consumer<Entry>, Arc<AtomicU64>) {
    let (producer, consumer) = rtrb::RingBuffer::new(capacity);
    let dropped = Arc::new(AtomicU64::new(0));
    (
        RecordSink {
            producer,
            dropped: dropped.clone(),
        },
        consumer,
        dropped,
    )
}

/// What the logger did, for the daemon's report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecorderReport {
    /// The segments written, in order.
    pub segments: Vec<PathBuf>,
    /// Entries written.
    pub entries: u64,
    /// Entries the tick dropped (the ring was full).
    pub dropped: u64,
    /// Bytes on disk, all segments.
    pub bytes: u64,
    /// The error that stopped the recording, if one did.
    pub error: Option<String>,
}

/// The logger thread.
pub struct RecorderHandle {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<RecorderReport>>,
}

impl RecorderHandle {
    /// Lets the logger drain what is queued, finish the open segment and exit; returns its
    /// report.
    pub fn finish(mut self) -> RecorderReport {
        self.stop.store(true, Ordering::Release);
        self.thread
            .take()
            .and_then(|t| t.join().ok())
            .unwrap_or_else(|| RecorderReport {
                error: Some("the logger thread panicked".into()),
                ..RecorderReport::default()
            })
    }
}

impl Drop for RecorderHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Opens the first segment at `path` (so that a bad path fails now, with its name) and
/// starts the logger thread.
pub fn start(
    path: &Path,
    settings: &RecordSettings,
    session: Session,
) -> Result<(RecordSink, RecorderHandle), String> {
    let (sink, consumer, dropped) = ring(settings.queue_entries);
    // Later segments of an earlier recording of the same name would read as this one's.
    let mut stale = 1;
    while std::fs::remove_file(segment_path(path, stale)).is_ok() {
        stale += 1;
    }
    let first = Segment::open(path, 0, 0, settings, &session)?;
    let stop = Arc::new(AtomicBool::new(false));
    let mut logger = Logger {
        first_path: path.to_path_buf(),
        settings: settings.clone(),
        scene: SceneBuilder::new(&session.description, 5, 80),
        session,
        segment: Some(first),
        report: RecorderReport::default(),
        dropped,
        encoded: Vec::new(),
        last_ns: 0,
    };
    let flag = stop.clone();
    let thread = std::thread::Builder::new()
        .name("walkgen-recorder".into())
        .spawn(move || logger.run(consumer, &flag))
        .map_err(|e| format!("recording: cannot start the logger thread: {e}"))?;
    Ok((
        sink,
        RecorderHandle {
            stop,
            thread: Some(thread),
        },
    ))
}

struct Segment {
    path: PathBuf,
    index: u32,
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<Topic, u16>,
    ticks: u64,
    entries_since_size_check: u64,
}

fn mcap_error(path: &Path, e: impl std::fmt::Display) -> String {
    format!("recording {}: {e}", path.display())
}

impl Segment {
    fn open(
        first: &Path,
        index: u32,
        first_tick: u64,
        settings: &RecordSettings,
        session: &Session,
    ) -> Result<Self, String> {
        let path = segment_path(first, index);
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("recording: cannot create {}: {e}", dir.display()))?;
        }
        let file = File::create(&path)
            .map_err(|e| format!("recording: cannot create {}: {e}", path.display()))?;
        let compression = match settings.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::None => None,
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .profile("")
            .library(concat!("walkgen/", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| mcap_error(&path, e))?;
        let mut channels = BTreeMap::new();
        for topic in Topic::ALL {
            let schema = writer
                .add_schema(topic.schema_name(), "jsonschema", topic.schema().as_bytes())
                .map_err(|e| mcap_error(&path, e))?;
            let id = writer
                .add_channel(schema, topic.name(), "json", &BTreeMap::new())
                .map_err(|e| mcap_error(&path, e))?;
            channels.insert(topic, id);
        }
        writer
            .write_metadata(&mcap::records::Metadata {
                name: SESSION_METADATA.into(),
                metadata: session.metadata(index, first_tick),
            })
            .map_err(|e| mcap_error(&path, e))?;
        for (name, media_type, data) in [
            (
                session.source.attachment(),
                "application/toml",
                session.config_text.as_bytes(),
            ),
            (
                ROBOT_ATTACHMENT,
                "application/toml",
                session.robot_text.as_bytes(),
            ),
            (URDF_ATTACHMENT, "application/xml", &session.urdf[..]),
        ] {
            writer
                .attach(&mcap::Attachment {
                    log_time: 0,
                    create_time: 0,
                    name: name.into(),
                    media_type: media_type.into(),
                    data: std::borrow::Cow::Borrowed(data),
                })
                .map_err(|e| mcap_error(&path, e))?;
        }
        Ok(Self {
            path,
            index,
            writer,
            channels,
            ticks: 0,
            entries_since_size_check: 0,
        })
    }

    fn write(&mut self, topic: Topic, sequence: u32, ns: u64, body: &[u8]) -> Result<(), String> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[&topic],
            sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.writer
            .write_to_known_channel(&header, body)
            .map_err(|e| mcap_error(&self.path, e))
    }

    fn finish(mut self) -> Result<(PathBuf, u64), String> {
        self.writer
            .finish()
            .map_err(|e| mcap_error(&self.path, e))?;
        drop(self.writer);
        let bytes = std::fs::metadata(&self.path).map_or(0, |m| m.len());
        Ok((self.path, bytes))
    }
}

struct Logger {
    first_path: PathBuf,
    settings: RecordSettings,
    session: Session,
    scene: SceneBuilder,
    segment: Option<Segment>,
    report: RecorderReport,
    dropped: Arc<AtomicU64>,
    encoded: Vec<(Topic, serde_json::Value)>,
    last_ns: u64,
}

impl Logger {
    fn run(&mut self, mut consumer: rtrb::Consumer<Entry>, stop: &AtomicBool) -> RecorderReport {
        loop {
            let stopping = stop.load(Ordering::Acquire);
            let mut popped = 0;
            while let Ok(entry) = consumer.pop() {
                popped += 1;
                if self.segment.is_some()
                    && let Err(e) = self.write(&entry)
                {
                    tracing::error!("{e}; recording stopped");
                    self.report.error = Some(e);
                    self.segment = None;
                }
            }
            if stopping {
                break;
            }
            if popped == 0 {
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
        }
        self.close();
        self.report.dropped = self.dropped.load(Ordering::Relaxed);
        std::mem::take(&mut self.report)
    }

    fn close(&mut self) {
        if let Some(s) = self.segment.take() {
            match s.finish() {
                Ok((path, bytes)) => {
                    self.report.segments.push(path);
                    self.report.bytes += bytes;
                }
                Err(e) => self.report.error = Some(e),
            }
        }
    }

    fn write(&mut self, entry: &Entry) -> Result<(), String> {
        let sequence = self.report.entries as u32;
        self.report.entries += 1;
        let ns = match entry {
            Entry::Command(r) => r.now_ns,
            Entry::State(r) => r.now_ns,
            Entry::Plan(r) => r.now_ns,
            Entry::Goal(r) => r.now_ns,
            Entry::Tick(t) => t.now_ns,
            Entry::Status(s) => s.stamp_ns,
            Entry::StopRequested { .. } => self.last_ns,
        };
        self.last_ns = ns;
        self.encoded.clear();
        json::encode(entry, &mut self.encoded);
        let segment = self
            .segment
            .as_mut()
            .expect("write is called with a segment");
        for (topic, value) in self.encoded.drain(..) {
            segment.write(topic, sequence, ns, value.to_string().as_bytes())?;
        }
        let Entry::Tick(t) = entry else {
            return Ok(());
        };
        self.scene.on_tick(t);
        if t.tick.is_multiple_of(self.settings.scene_every_ticks) {
            let scene = self.scene.scene(t).to_string();
            segment.write(Topic::Scene, t.tick as u32, ns, scene.as_bytes())?;
        }
        let ticks_per_s = (1_000_000_000 / self.session.period_ns.max(1)).max(1);
        if t.tick.is_multiple_of(ticks_per_s) {
            let stats = json::recorder_json(
                self.report.entries,
                self.dropped.load(Ordering::Relaxed),
                u64::from(segment.index),
            );
            segment.write(
                Topic::Recorder,
                t.tick as u32,
                ns,
                stats.to_string().as_bytes(),
            )?;
        }
        segment.ticks += 1;
        segment.entries_since_size_check += 1;
        let old =
            segment.ticks * self.session.period_ns >= self.settings.segment_max_s * 1_000_000_000;
        let mut big = false;
        if segment.entries_since_size_check >= 200 {
            segment.entries_since_size_check = 0;
            big = std::fs::metadata(&segment.path)
                .is_ok_and(|m| m.len() >= self.settings.segment_max_mb * 1_000_000);
        }
        if old || big {
            let index = segment.index + 1;
            self.close();
            self.segment = Some(Segment::open(
                &self.first_path,
                index,
                t.tick + 1,
                &self.settings,
                &self.session,
            )?);
        }
        Ok(())
    }
}

/// The size of one entry in the ring, bytes (for the docs: `queue_entries` x this).
pub const ENTRY_BYTES: usize = core::mem::size_of::<Entry>();

const _: () = assert!(core::mem::size_of::<msg::FootstepPlan>() < ENTRY_BYTES);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::entry::{Entry, Plain};

    #[test]
    fn a_stalled_logger_makes_the_tick_drop_and_count_never_block() {
        let (mut sink, consumer, _) = ring(64);
        for tick in 0..100 {
            sink.push(Entry::StopRequested { after_tick: tick });
        }
        assert_eq!(sink.dropped(), 36);
        assert_eq!(consumer.slots(), 64);
        let _ = <msg::VelocityCommand as Plain>::from_bytes(&[0; 48]);
    }
}
