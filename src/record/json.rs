//! The recording's message encoding: JSON with a JSON schema per channel (MCAP's `json` /
//! `jsonschema` pair), so that every numeric field plots in Foxglove, Lichtblick and
//! PlotJuggler as `/walkgen/reference.com_position_m[0]`; the input messages also carry
//! their bytes (`raw`, base64) so that [`super::replay`] feeds the core exactly what it
//! received, NaNs included (a JSON number has no NaN: the readable copy shows `null`). The
//! top view is a `foxglove.SceneUpdate` in its JSON form (feet, previewed footsteps, CoM and
//! CoP with their recent paths). Runs on the logger thread: it allocates freely.

use std::collections::VecDeque;

use serde_json::{Map, Value, json};

use super::entry::{Entry, Plain, QpStats, Received, TickRecord, base64_encode};
use crate::msg::{self, WalkingReference};

/// One channel of a recording: topic, schema name, and how to encode it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Topic {
    /// Every velocity command received, with its receive tick and verdict.
    Command,
    /// Every CoM state received.
    State,
    /// Every footstep plan received.
    Plan,
    /// Every goal received.
    Goal,
    /// The tick: wake-up, lateness, CPU time, mode.
    Tick,
    /// The reference published.
    Reference,
    /// The QP statistics of the tick.
    Qp,
    /// The status published.
    Status,
    /// The daemon's own events (a stop requested by a signal).
    Event,
    /// The top view.
    Scene,
    /// The logger's own counters, once per second.
    Recorder,
}

impl Topic {
    /// Every topic, in channel-id order.
    pub const ALL: [Topic; 11] = [
        Topic::Command,
        Topic::State,
        Topic::Plan,
        Topic::Goal,
        Topic::Tick,
        Topic::Reference,
        Topic::Qp,
        Topic::Status,
        Topic::Event,
        Topic::Scene,
        Topic::Recorder,
    ];

    /// The MCAP topic.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Command => "/walkgen/cmd_vel",
            Topic::State => "/walkgen/com_state",
            Topic::Plan => "/walkgen/footstep_plan",
            Topic::Goal => "/walkgen/goal",
            Topic::Tick => "/walkgen/tick",
            Topic::Reference => "/walkgen/reference",
            Topic::Qp => "/walkgen/qp",
            Topic::Status => "/walkgen/status",
            Topic::Event => "/walkgen/event",
            Topic::Scene => "/walkgen/scene",
            Topic::Recorder => "/walkgen/recorder",
        }
    }

    /// The schema's name.
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::Command => "walkgen.RecordedVelocityCommand",
            Topic::State => "walkgen.RecordedComState",
            Topic::Plan => "walkgen.RecordedFootstepPlan",
            Topic::Goal => "walkgen.RecordedGoalPose",
            Topic::Tick => "walkgen.Tick",
            Topic::Reference => "walkgen.WalkingReference",
            Topic::Qp => "walkgen.QpStats",
            Topic::Status => "walkgen.DaemonStatus",
            Topic::Event => "walkgen.Event",
            Topic::Scene => "foxglove.SceneUpdate",
            Topic::Recorder => "walkgen.RecorderStats",
        }
    }

    /// The topic of the name, if it is one of ours.
    pub fn of_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The JSON schema, made from a sample message.
    pub fn schema(self) -> String {
        let sample = match self {
            Topic::Scene => scene_sample(),
            Topic::Recorder => recorder_json(0, 0, 0),
            _ => {
                let mut out = Vec::new();
                encode(&sample_entry(self), &mut out);
                out.into_iter()
                    .find(|(t, _)| *t == self)
                    .map_or(Value::Null, |(_, v)| v)
            }
        };
        let mut schema = schema_of(&sample);
        if let Value::Object(m) = &mut schema {
            m.insert("title".into(), json!(self.schema_name()));
            m.insert(
                "$schema".into(),
                json!("https://json-schema.org/draft/2020-12/schema"),
            );
        }
        schema.to_string()
    }
}

fn zeroed<T: Plain>() -> T {
    T::from_bytes(&vec![0; core::mem::size_of::<T>()]).expect("the size of T")
}

fn sample_entry(topic: Topic) -> Entry {
    use crate::daemon::{CommandVerdict, PlanVerdict, StateVerdict};
    match topic {
        Topic::Command => Entry::Command(received(Some(CommandVerdict::Accepted))),
        Topic::State => Entry::State(received(Some(StateVerdict::Accepted))),
        Topic::Plan => Entry::Plan(received(PlanVerdict::Pending)),
        Topic::Goal => Entry::Goal(received(PlanVerdict::Pending)),
        Topic::Status => Entry::Status(zeroed()),
        Topic::Event => Entry::StopRequested { after_tick: 0 },
        _ => Entry::Tick(TickRecord {
            tick: 0,
            now_ns: 0,
            late_ns: 0,
            skipped_ticks: 0,
            cpu_ns: 0,
            mode: 0,
            reference: WalkingReference::zeroed(),
            qp: QpStats::default(),
        }),
    }
}

/// A zeroed message received with `verdict`, for a schema's sample.
fn received<M: Plain, V>(verdict: V) -> Received<M, V> {
    Received {
        tick: 0,
        now_ns: 0,
        publisher: 0,
        msg: zeroed(),
        verdict,
    }
}

/// A JSON schema describing `sample`: objects by their keys, arrays by their first item,
/// floats as numbers or `null` (a NaN), whole numbers as integers.
pub fn schema_of(sample: &Value) -> Value {
    match sample {
        Value::Object(m) => {
            let properties: Map<String, Value> =
                m.iter().map(|(k, v)| (k.clone(), schema_of(v))).collect();
            json!({"type": "object", "properties": properties})
        }
        Value::Array(a) => match a.first() {
            Some(first) => json!({"type": "array", "items": schema_of(first)}),
            None => json!({"type": "array"}),
        },
        Value::Number(n) if n.is_f64() => json!({"type": ["number", "null"]}),
        Value::Number(_) => json!({"type": "integer"}),
        Value::String(_) => json!({"type": "string"}),
        Value::Bool(_) => json!({"type": "boolean"}),
        Value::Null => json!({}),
    }
}

/// An input message with its verdict (`None`: not seen, written as an empty string).
fn input_json<M: Plain + serde::Serialize, V>(
    r: &Received<M, V>,
    verdict: Option<&dyn std::fmt::Debug>,
) -> Value {
    json!({
        "tick": r.tick,
        "receive_ns": r.now_ns,
        "publisher": format!("{:032x}", r.publisher),
        "verdict": verdict.map_or(String::new(), |v| format!("{v:?}")),
        "msg": r.msg,
        "raw": base64_encode(&r.msg.to_bytes()),
    })
}

/// The channel messages of one entry (a tick gives three: tick, reference and QP).
pub fn encode(entry: &Entry, out: &mut Vec<(Topic, Value)>) {
    match entry {
        Entry::Command(r) => out.push((Topic::Command, input_json(r, seen(&r.verdict)))),
        Entry::State(r) => out.push((Topic::State, input_json(r, seen(&r.verdict)))),
        Entry::Plan(r) => out.push((Topic::Plan, input_json(r, Some(&r.verdict)))),
        Entry::Goal(r) => out.push((Topic::Goal, input_json(r, Some(&r.verdict)))),
        Entry::Tick(t) => {
            out.push((
                Topic::Tick,
                json!({
                    "tick": t.tick,
                    "wake_ns": t.now_ns,
                    "late_us": t.late_ns as f64 * 1e-3,
                    "skipped_ticks": t.skipped_ticks,
                    "cpu_us": t.cpu_ns as f64 * 1e-3,
                    "mode": t.mode,
                    "mode_name": msg::mode::name(t.mode),
                }),
            ));
            let mut reference = serde_json::to_value(t.reference).unwrap_or(Value::Null);
            if let Value::Object(m) = &mut reference {
                m.insert(
                    "raw".into(),
                    Value::String(base64_encode(&t.reference.to_bytes())),
                );
            }
            out.push((Topic::Reference, reference));
            let q = &t.qp;
            out.push((
                Topic::Qp,
                json!({
                    "tick": t.tick,
                    "solved": q.solved,
                    "ok": q.ok,
                    "iterations": q.iterations,
                    "active_set": q.active_set,
                    "rows": q.rows,
                    "variables": q.variables,
                    "warm_started": q.warm_started,
                    "fell_back": q.fell_back,
                    "solve_us": q.solve_ns as f64 * 1e-3,
                    "error_code": q.error_code,
                }),
            ));
        }
        Entry::Status(s) => out.push((
            Topic::Status,
            serde_json::to_value(s).unwrap_or(Value::Null),
        )),
        Entry::StopRequested { after_tick } => out.push((
            Topic::Event,
            json!({"after_tick": after_tick, "kind": "stop_requested"}),
        )),
    }
}

/// A verdict that may not have been seen.
fn seen<V: std::fmt::Debug>(verdict: &Option<V>) -> Option<&dyn std::fmt::Debug> {
    verdict.as_ref().map(|v| v as _)
}

/// The logger's counters (`/walkgen/recorder`).
pub fn recorder_json(entries: u64, dropped: u64, segment: u64) -> Value {
    json!({"entries": entries, "dropped": dropped, "segment": segment})
}

fn time(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn point(x: f64, y: f64, z: f64) -> Value {
    json!({"x": finite(x), "y": finite(y), "z": finite(z)})
}

fn finite(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

fn pose(x: f64, y: f64, z: f64, yaw: f64) -> Value {
    let h = finite(yaw) * 0.5;
    json!({
        "position": point(x, y, z),
        "orientation": {"x": 0.0, "y": 0.0, "z": h.sin(), "w": h.cos()},
    })
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

fn entity(stamp_ns: u64, id: &str, body: Value) -> Value {
    let mut e = json!({
        "timestamp": time(stamp_ns),
        "frame_id": "world",
        "id": id,
        "lifetime": time(0),
        "frame_locked": false,
        "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    });
    if let (Value::Object(e), Value::Object(b)) = (&mut e, body) {
        e.extend(b);
    }
    e
}

fn cube(x: f64, y: f64, yaw: f64, size: [f64; 3], c: Value) -> Value {
    json!({
        "pose": pose(x, y, size[2] * 0.5, yaw),
        "size": {"x": size[0], "y": size[1], "z": size[2]},
        "color": c,
    })
}

fn sphere(x: f64, y: f64, z: f64, d: f64, c: Value) -> Value {
    json!({"pose": pose(x, y, z, 0.0), "size": {"x": d, "y": d, "z": d}, "color": c})
}

fn line(points: &VecDeque<[f64; 2]>, z: f64, c: Value) -> Value {
    json!({
        "type": 0,
        "pose": pose(0.0, 0.0, 0.0, 0.0),
        "thickness": 0.01,
        "scale_invariant": false,
        "points": points.iter().map(|p| point(p[0], p[1], z)).collect::<Vec<_>>(),
        "color": c,
        "colors": [],
        "indices": [],
    })
}

/// Builds the top view from the ticks, keeping the recent CoM and CoP paths.
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    sole_m: [f64; 2],
    sole_center_m: [f64; 2],
    com: VecDeque<[f64; 2]>,
    cop: VecDeque<[f64; 2]>,
    path_every_ticks: u64,
    path_points: usize,
}

impl SceneBuilder {
    /// A scene for a robot of this description, with paths sampled every `path_every_ticks`
    /// and `path_points` long.
    pub fn new(robot: &msg::RobotDescription, path_every_ticks: u64, path_points: usize) -> Self {
        Self {
            sole_m: [robot.sole_length_m, robot.sole_width_m],
            sole_center_m: robot.sole_center_m,
            com: VecDeque::with_capacity(path_points + 1),
            cop: VecDeque::with_capacity(path_points + 1),
            path_every_ticks: path_every_ticks.max(1),
            path_points,
        }
    }

    /// Takes a tick's reference into the paths.
    pub fn on_tick(&mut self, t: &TickRecord) {
        if !t.tick.is_multiple_of(self.path_every_ticks) {
            return;
        }
        let r = &t.reference;
        for (path, p) in [
            (&mut self.com, [r.com_position_m[0], r.com_position_m[1]]),
            (&mut self.cop, r.cop_m),
        ] {
            path.push_back(p);
            while path.len() > self.path_points {
                path.pop_front();
            }
        }
    }

    fn foot_cube(&self, x: f64, y: f64, yaw: f64, c: Value) -> Value {
        // The sole's centre is offset from the ankle in the foot frame.
        let (s, co) = yaw.sin_cos();
        let [cx, cy] = self.sole_center_m;
        cube(
            x + co * cx - s * cy,
            y + s * cx + co * cy,
            yaw,
            [self.sole_m[0], self.sole_m[1], 0.005],
            c,
        )
    }

    /// The `foxglove.SceneUpdate` of this tick.
    pub fn scene(&self, t: &TickRecord) -> Value {
        let r = &t.reference;
        let feet = [&r.left_foot, &r.right_foot]
            .iter()
            .map(|f| {
                self.foot_cube(
                    f.position_m[0],
                    f.position_m[1],
                    f.yaw_rad,
                    color(0.3, 0.3, 0.3, 0.9),
                )
            })
            .collect::<Vec<_>>();
        let count = (r.footstep_count as usize).min(r.footsteps.len());
        let steps = r.footsteps[..count]
            .iter()
            .map(|s| {
                self.foot_cube(
                    s.position_m[0],
                    s.position_m[1],
                    s.yaw_rad,
                    color(0.2, 0.4, 1.0, 0.4),
                )
            })
            .collect::<Vec<_>>();
        let c = r.com_position_m;
        let entities = vec![
            entity(t.now_ns, "feet", json!({"cubes": feet})),
            entity(t.now_ns, "footsteps", json!({"cubes": steps})),
            entity(
                t.now_ns,
                "com",
                json!({
                    "spheres": [sphere(c[0], c[1], 0.0, 0.03, color(1.0, 0.1, 0.1, 1.0))],
                    "lines": [line(&self.com, 0.0, color(1.0, 0.1, 0.1, 0.8))],
                }),
            ),
            entity(
                t.now_ns,
                "cop",
                json!({
                    "spheres": [sphere(r.cop_m[0], r.cop_m[1], 0.0, 0.02, color(0.1, 0.8, 0.1, 1.0))],
                    "lines": [line(&self.cop, 0.0, color(0.1, 0.8, 0.1, 0.8))],
                }),
            ),
        ];
        json!({"deletions": [], "entities": entities})
    }
}

fn scene_sample() -> Value {
    let mut d: msg::RobotDescription = zeroed();
    d.sole_length_m = 0.2;
    let mut b = SceneBuilder::new(&d, 1, 4);
    let mut t = match sample_entry(Topic::Tick) {
        Entry::Tick(t) => t,
        _ => unreachable!("sample_entry(Tick) is a tick"),
    };
    t.reference.footstep_count = 1;
    b.on_tick(&t);
    let mut scene = b.scene(&t);
    if let Value::Object(m) = &mut scene {
        m.insert(
            "deletions".into(),
            json!([{"timestamp": time(0), "type": 0, "id": ""}]),
        );
    }
    scene
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_a_schema_with_its_fields() {
        for t in Topic::ALL {
            let schema: Value = serde_json::from_str(&t.schema()).expect("valid JSON");
            assert_eq!(schema["type"], "object", "{t:?}");
            assert_eq!(Topic::of_name(t.name()), Some(t));
        }
        let r: Value = serde_json::from_str(&Topic::Reference.schema()).expect("json");
        assert_eq!(
            r["properties"]["com_position_m"]["items"]["type"],
            json!(["number", "null"])
        );
        assert_eq!(r["properties"]["tick"]["type"], "integer");
        let s: Value = serde_json::from_str(&Topic::Scene.schema()).expect("json");
        assert!(s["properties"]["entities"]["items"]["properties"]["cubes"].is_object());
    }
}
