//! A recording read back: the session, the files it carries and its replayable events in the
//! order the tick made them, over every segment from the first. Every way a file can be
//! wrong is an error that names the file and says what is wrong (not MCAP, cut short, not a
//! walkgen recording, a message that does not decode, an entry missing).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use serde_json::Value;

use super::entry::{Plain, base64_decode};
use super::json::Topic;
use super::segment_path;
use super::writer::{
    CONFIG_ATTACHMENT, ROBOT_ATTACHMENT, SCENARIO_ATTACHMENT, SESSION_METADATA, URDF_ATTACHMENT,
};
use crate::msg::{self, WalkingReference};

/// Why a recording cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file does not start with MCAP's magic bytes.
    #[error("{path}: not an MCAP file (it does not start with the MCAP magic bytes)")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file ends before MCAP's closing magic: a segment never finished.
    #[error(
        "{path}: truncated: the file ends after {len} bytes without MCAP's footer and closing \
         magic (a segment that was being written when the daemon died; the segments before it \
         are whole, and `mcap recover` can salvage this one)"
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Its length, bytes.
        len: usize,
    },
    /// The MCAP reader failed.
    #[error("{path}: broken MCAP: {message}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The reader's message.
        message: String,
    },
    /// A whole MCAP file, but not one walkgen wrote.
    #[error("{path}: not a walkgen recording: {missing}")]
    Foreign {
        /// The file.
        path: PathBuf,
        /// What it lacks.
        missing: String,
    },
    /// A later segment given where the first is needed.
    #[error(
        "{path}: segment {segment} of a recording (it starts at tick {first_tick}); replay \
         needs the run from its first segment, {first}"
    )]
    NotFirst {
        /// The file.
        path: PathBuf,
        /// Its index.
        segment: u32,
        /// Its first tick.
        first_tick: u64,
        /// The first segment's file.
        first: PathBuf,
    },
    /// A message of a walkgen channel that does not decode.
    #[error("{path}: message {sequence} on {topic}: {reason}")]
    BadMessage {
        /// The file.
        path: PathBuf,
        /// Its topic.
        topic: &'static str,
        /// Its sequence number (the entry's index).
        sequence: u32,
        /// What is wrong.
        reason: String,
    },
    /// Entries are missing: the tick dropped them (the logger fell behind) or a segment is
    /// gone.
    #[error(
        "{path}: entries {expected} to {} are missing (after tick {after_tick}): dropped by \
         the daemon (queue full) or in a lost segment; the run cannot be replayed past them",
        found - 1
    )]
    Gap {
        /// The file.
        path: PathBuf,
        /// The index expected.
        expected: u64,
        /// The index found.
        found: u64,
        /// The last tick before the gap.
        after_tick: u64,
    },
}

/// An input as the core received it.
#[derive(Debug, Clone, PartialEq)]
pub struct Input<T> {
    /// The tick it was offered at.
    pub tick: u64,
    /// The time it was offered at, ns.
    pub now_ns: u64,
    /// The publisher's id.
    pub publisher: u128,
    /// The message, bit for bit.
    pub msg: T,
    /// The policy's verdict, as recorded (its `Debug` form).
    pub verdict: String,
}

/// One replayable event, in the order the tick made them.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A velocity command offered.
    Command(Input<msg::VelocityCommand>),
    /// A CoM state offered.
    State(Input<msg::ComState>),
    /// A footstep plan offered.
    Plan(Box<Input<msg::FootstepPlan>>),
    /// A goal offered.
    Goal(Input<msg::GoalPose>),
    /// A tick ran and published this reference.
    Tick {
        /// The tick.
        tick: u64,
        /// Its wake-up time, ns.
        now_ns: u64,
        /// The reference published, bit for bit.
        reference: Box<WalkingReference>,
    },
    /// A stop was requested after this tick.
    StopRequested {
        /// The tick.
        after_tick: u64,
    },
}

/// A recording, all its segments.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The segments read, in order.
    pub segments: Vec<PathBuf>,
    /// The first segment's session metadata.
    pub metadata: BTreeMap<String, String>,
    /// The configuration file's text (the scenario's, for a `sim` recording).
    pub config_text: String,
    /// The robot file's text.
    pub robot_text: String,
    /// The URDF's bytes.
    pub urdf: Vec<u8>,
    /// The events, in order.
    pub events: Vec<Event>,
    /// Messages on each walkgen topic.
    pub counts: BTreeMap<&'static str, u64>,
}

/// One segment's content.
struct SegmentContent {
    metadata: Option<BTreeMap<String, String>>,
    attachments: HashMap<String, Vec<u8>>,
    /// Each entry's index with its event (`None`: a status, which is not replayed).
    events: Vec<(u64, Option<Event>)>,
    counts: BTreeMap<&'static str, u64>,
}

fn field<'a>(v: &'a Value, key: &str) -> Result<&'a Value, String> {
    v.get(key).ok_or_else(|| format!("no `{key}` field"))
}

fn u64_field(v: &Value, key: &str) -> Result<u64, String> {
    field(v, key)?
        .as_u64()
        .ok_or_else(|| format!("`{key}` is not a whole number"))
}

fn raw<T: Plain>(v: &Value) -> Result<T, String> {
    let text = field(v, "raw")?.as_str().ok_or("`raw` is not a string")?;
    let bytes = base64_decode(text).ok_or("`raw` is not base64")?;
    T::from_bytes(&bytes).ok_or_else(|| {
        format!(
            "`raw` holds {} bytes, not the {} of the message",
            bytes.len(),
            core::mem::size_of::<T>()
        )
    })
}

fn input<T: Plain>(v: &Value) -> Result<Input<T>, String> {
    let publisher = field(v, "publisher")?
        .as_str()
        .and_then(|p| u128::from_str_radix(p, 16).ok())
        .ok_or("`publisher` is not a hexadecimal id")?;
    Ok(Input {
        tick: u64_field(v, "tick")?,
        now_ns: u64_field(v, "receive_ns")?,
        publisher,
        msg: raw(v)?,
        verdict: field(v, "verdict")?
            .as_str()
            .ok_or("`verdict` is not a string")?
            .to_string(),
    })
}

fn event(topic: Topic, v: &Value) -> Result<Option<Event>, String> {
    Ok(Some(match topic {
        Topic::Command => Event::Command(input(v)?),
        Topic::State => Event::State(input(v)?),
        Topic::Plan => Event::Plan(Box::new(input(v)?)),
        Topic::Goal => Event::Goal(input(v)?),
        Topic::Reference => {
            let reference: WalkingReference = raw(v)?;
            Event::Tick {
                tick: reference.tick,
                now_ns: reference.stamp_ns,
                reference: Box::new(reference),
            }
        }
        Topic::Event => Event::StopRequested {
            after_tick: u64_field(v, "after_tick")?,
        },
        _ => return Ok(None),
    }))
}

fn mcap_error(path: &Path, e: impl std::fmt::Display) -> ReadError {
    ReadError::Mcap {
        path: path.into(),
        message: e.to_string(),
    }
}

fn read_segment(path: &Path) -> Result<SegmentContent, ReadError> {
    let buf = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.into(),
        source,
    })?;
    if !buf.starts_with(mcap::MAGIC) {
        return Err(ReadError::NotMcap { path: path.into() });
    }
    if buf.len() < 2 * mcap::MAGIC.len() || !buf.ends_with(mcap::MAGIC) {
        return Err(ReadError::Truncated {
            path: path.into(),
            len: buf.len(),
        });
    }
    let mut topics: HashMap<u16, Topic> = HashMap::new();
    let mut content = SegmentContent {
        metadata: None,
        attachments: HashMap::new(),
        events: Vec::new(),
        counts: BTreeMap::new(),
    };
    let records = mcap::read::ChunkFlattener::new(&buf).map_err(|e| mcap_error(path, e))?;
    for record in records {
        match record.map_err(|e| mcap_error(path, e))? {
            mcap::records::Record::Channel(c) => {
                if let Some(t) = Topic::of_name(&c.topic) {
                    topics.insert(c.id, t);
                }
            }
            mcap::records::Record::Message { header, data } => {
                let Some(&topic) = topics.get(&header.channel_id) else {
                    continue;
                };
                *content.counts.entry(topic.name()).or_default() += 1;
                let bad = |reason: String| ReadError::BadMessage {
                    path: path.into(),
                    topic: topic.name(),
                    sequence: header.sequence,
                    reason,
                };
                if topic == Topic::Status {
                    content.events.push((u64::from(header.sequence), None));
                    continue;
                }
                let value: Value = match topic {
                    Topic::Command
                    | Topic::State
                    | Topic::Plan
                    | Topic::Goal
                    | Topic::Reference
                    | Topic::Event => {
                        serde_json::from_slice(&data).map_err(|e| bad(format!("not JSON: {e}")))?
                    }
                    _ => continue,
                };
                if let Some(e) = event(topic, &value).map_err(bad)? {
                    content.events.push((u64::from(header.sequence), Some(e)));
                }
            }
            mcap::records::Record::Attachment { header, data, .. } => {
                content.attachments.insert(header.name, data.into_owned());
            }
            mcap::records::Record::Metadata(m) if m.name == SESSION_METADATA => {
                content.metadata = Some(m.metadata);
            }
            _ => {}
        }
    }
    Ok(content)
}

fn text(
    path: &Path,
    attachments: &HashMap<String, Vec<u8>>,
    name: &str,
) -> Result<String, ReadError> {
    let bytes = attachments.get(name).ok_or_else(|| ReadError::Foreign {
        path: path.into(),
        missing: format!("no `{name}` attachment"),
    })?;
    String::from_utf8(bytes.clone()).map_err(|_| ReadError::Foreign {
        path: path.into(),
        missing: format!("the `{name}` attachment is not UTF-8 text"),
    })
}

/// Reads the recording that starts at `first` and every segment after it
/// ([`segment_path`]), checking that no entry is missing.
pub fn read(first: &Path) -> Result<Recording, ReadError> {
    let head = read_segment(first)?;
    let metadata = head.metadata.clone().ok_or_else(|| ReadError::Foreign {
        path: first.into(),
        missing: format!("no `{SESSION_METADATA}` metadata record"),
    })?;
    let segment: u32 = metadata
        .get("segment")
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    if segment != 0 {
        let first_tick = metadata
            .get("first_tick")
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        // STEM.NNN.mcap: the first is STEM.mcap.
        let name = first.file_stem().unwrap_or_default().to_string_lossy();
        let stem = name.rsplit_once('.').map_or(&*name, |(s, _)| s);
        return Err(ReadError::NotFirst {
            path: first.into(),
            segment,
            first_tick,
            first: first.with_file_name(format!("{stem}.mcap")),
        });
    }
    let mut recording = Recording {
        segments: vec![first.to_path_buf()],
        config_text: text(
            first,
            &head.attachments,
            if metadata.get("source").map(String::as_str) == Some("sim") {
                SCENARIO_ATTACHMENT
            } else {
                CONFIG_ATTACHMENT
            },
        )?,
        robot_text: text(first, &head.attachments, ROBOT_ATTACHMENT)?,
        urdf: head
            .attachments
            .get(URDF_ATTACHMENT)
            .cloned()
            .ok_or_else(|| ReadError::Foreign {
                path: first.into(),
                missing: format!("no `{URDF_ATTACHMENT}` attachment"),
            })?,
        metadata,
        events: Vec::new(),
        counts: BTreeMap::new(),
    };
    let mut expected = 0u64;
    let mut last_tick = 0u64;
    let mut content = head;
    let mut index = 0;
    loop {
        let path = segment_path(first, index);
        for (topic, n) in &content.counts {
            *recording.counts.entry(topic).or_default() += n;
        }
        for (sequence, event) in content.events.drain(..) {
            // The sequence is the entry's index, modulo 2^32.
            let found = (expected & !0xffff_ffff) | sequence;
            if found != expected {
                return Err(ReadError::Gap {
                    path,
                    expected,
                    found: if found < expected {
                        found + (1 << 32)
                    } else {
                        found
                    },
                    after_tick: last_tick,
                });
            }
            expected += 1;
            let Some(event) = event else { continue };
            if let Event::Tick { tick, .. } = &event {
                last_tick = *tick;
            }
            recording.events.push(event);
        }
        index += 1;
        let next = segment_path(first, index);
        if !next.exists() {
            break;
        }
        content = read_segment(&next)?;
        recording.segments.push(next);
    }
    Ok(recording)
}
