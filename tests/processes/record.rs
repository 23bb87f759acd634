//! The recording and its replay, on real processes over real iceoryx2: a daemon records a
//! run with a push (through the fake robot), injected QP failures and rejected inputs (a NaN
//! command, a NaN state from a second publisher) across rotated segments, and `walkgen replay`
//! reproduces every reference bit for bit. A tampered recording is reported at the tick and
//! field that were changed; a truncated, a foreign and a non-MCAP file each get an error
//! that says what is wrong. The Python test (ignored unless asked for, `record_python`) reads
//! the recording with the `mcap` package from PyPI.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use crate::live::{Live, python_package, repo, wait_for};
use walkgen::controller::{LipmState, TrunkVelocity};
use walkgen::ipc::Ipc;
use walkgen::msg::{self, WalkingReference};
use walkgen::record::entry::{Plain, base64_decode, base64_encode};
use walkgen::rt::monotonic_now_ns;

/// Segments of 2 s, so that the run spans several; on a loaded machine the stop after SIGTERM
/// may take longer than the default 10 s (the tick skips what it cannot keep up with).
const CONFIG: &str = "[record]\nsegment_max_s = 2\n[daemon]\nstop_timeout_s = 30\n";

fn replay(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_walkgen"))
        .arg("replay")
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Records a live run into `live.dir/run.mcap`: the fake robot, the daemon (with
/// `daemon_args`), a scripted teleop (`scenario`), and from this test a NaN command and a
/// NaN state. Returns the daemon's report.
fn record_run(live: &mut Live, daemon_args: &[&str], scenario: &str) -> serde_json::Value {
    live.use_config(CONFIG);
    let recording = live.path("run.mcap");
    let report = live.path("daemon.json");
    let robot = live.start(&["fake-robot"], "robot");
    std::thread::sleep(Duration::from_millis(300));
    let mut args = vec!["daemon", "--record", &recording, "--report", &report];
    args.extend_from_slice(daemon_args);
    let daemon = live.start(&args, "daemon");
    let scenario_path = live.dir.join("scenario.toml");
    std::fs::write(&scenario_path, scenario).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let teleop = live.start(
        &["teleop", "--scenario", &scenario_path.display().to_string()],
        "teleop",
    );
    // Bad inputs from this process: a NaN command and a NaN state (second publishers).
    let ipc = Ipc::join(&live.settings, "record-test").unwrap();
    let commands = ipc.command_sender().unwrap();
    let states = ipc.state_sender().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let nan = TrunkVelocity {
        vx_m_s: f64::NAN,
        vy_m_s: 0.0,
        wz_rad_s: 0.0,
    };
    commands
        .send(&msg::VelocityCommand::new(1, monotonic_now_ns(), nan))
        .unwrap();
    let mut bad = msg::ComState::new(
        1,
        monotonic_now_ns(),
        msg::COM_STATE_VALID,
        &LipmState::at_rest(0.0, 0.0),
        0.814,
    );
    bad.position_m[1] = f64::NAN;
    states.send(&bad).unwrap();
    let status = wait_for(&mut live.children[teleop], Duration::from_secs(60));
    assert!(status.success(), "teleop: {}", live.log("teleop"));
    let status = live.terminate(daemon, Duration::from_secs(40));
    assert!(status.success(), "daemon: {}", live.log("daemon"));
    live.terminate(robot, Duration::from_secs(10));
    live.report("daemon.json")
}

const WALK_WITH_PUSH: &str = "duration_s = 6.0\n\
    [[command]]\nt_s = 0.2\nvx = 0.2\n\
    [[push]]\nt_s = 2.5\ndvx = 0.0\ndvy = 0.08\n\
    [[command]]\nt_s = 4.5\nvx = 0.0\n";

#[test]
fn a_live_run_with_a_push_qp_faults_and_bad_inputs_replays_bit_for_bit() {
    let mut live = Live::new("record");
    let report = record_run(&mut live, &["--fail-qp-solves", "20:3"], WALK_WITH_PUSH);
    let record = &report["record"];
    assert_eq!(record["dropped"], 0, "{report}");
    assert!(record["error"].is_null(), "{report}");
    let segments = record["segments"].as_array().unwrap();
    assert!(segments.len() >= 3, "rotated every 2 s: {record}");
    assert_eq!(report["qp_failures"], 3, "{report}");
    assert!(
        report["commands"]["rejected"].as_u64().unwrap() >= 1,
        "{report}"
    );
    assert!(
        report["states"]["rejected"].as_u64().unwrap() >= 1,
        "{report}"
    );

    let out = live.dir.join("replay");
    let o = replay(&[&live.path("run.mcap"), "--out", &out.display().to_string()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("bit-identical"), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["mismatch"].is_null(), "{summary}");
    assert_eq!(summary["ticks"], report["ticks"], "{summary}");
    assert_eq!(summary["compared"], summary["ticks"], "{summary}");
    assert_eq!(
        summary["segments"].as_array().unwrap().len(),
        segments.len()
    );
    assert_eq!(summary["steps"], report["steps"], "{summary}");
    let rows = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(rows.lines().count() > 1000, "too few trajectory rows");

    // A window and a QP dump: the QP of a replanning tick, with its active set.
    let o = replay(&[
        &live.path("run.mcap"),
        "--from-tick",
        "200",
        "--to-tick",
        "400",
        "--dump-qp",
        "300",
        "--out",
        &live.path("window"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let dump: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(live.dir.join("window/qp-tick-300.json")).unwrap(),
    )
    .unwrap();
    let qp = &dump["qps"][0];
    let keys: Vec<_> = qp.as_object().unwrap().keys().collect();
    assert!(
        qp["n"].as_u64().unwrap() > 0 && qp["H_colmajor"].is_array(),
        "{keys:?}"
    );
    assert!(
        qp["active"].is_array() && qp["multipliers"].is_array(),
        "{keys:?}"
    );
    let window: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(live.dir.join("window/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(window["window"], serde_json::json!([200, 400]), "{window}");
    // Every recorded tick of the window is compared: 201 unless the live daemon skipped some
    // (a tick it could not keep up with is skipped and counted, not recorded).
    let compared = window["compared"].as_u64().unwrap();
    assert!((150..=201).contains(&compared), "{window}");
    // A later segment alone is refused, naming the first.
    let o = replay(&[&live.path("run.001.mcap")]);
    assert!(!o.status.success());
    assert!(text(&o).contains("run.mcap"), "{}", text(&o));
}

/// Copies the MCAP `from` into `to` (one segment), passing each message's JSON through
/// `edit` (topic, sequence, value) and dropping it when `edit` says so.
fn rewrite(
    from: &Path,
    to: &Path,
    mut edit: impl FnMut(&str, u32, &mut serde_json::Value) -> bool,
) {
    let buf = std::fs::read(from).unwrap();
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(to).unwrap()))
        .unwrap();
    let mut channels = BTreeMap::new();
    let summary = mcap::Summary::read(&buf).unwrap().unwrap();
    for (id, ch) in &summary.channels {
        let schema = ch.schema.as_ref().unwrap();
        let s = w
            .add_schema(&schema.name, &schema.encoding, &schema.data)
            .unwrap();
        let c = w
            .add_channel(s, &ch.topic, &ch.message_encoding, &BTreeMap::new())
            .unwrap();
        channels.insert(*id, (c, ch.topic.clone()));
    }
    for index in &summary.metadata_indexes {
        w.write_metadata(&mcap::read::metadata(&buf, index).unwrap())
            .unwrap();
    }
    for index in &summary.attachment_indexes {
        let a = mcap::read::attachment(&buf, index).unwrap();
        w.attach(&a).unwrap();
    }
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let (c, topic) = &channels[&m.channel.id];
        let mut value: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        if !edit(topic, m.sequence, &mut value) {
            continue;
        }
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: *c,
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
            },
            value.to_string().as_bytes(),
        )
        .unwrap();
    }
    w.finish().unwrap();
}

fn short_run(live: &mut Live) -> PathBuf {
    let scenario = "duration_s = 2.5\n[[command]]\nt_s = 0.2\nvx = 0.2\n";
    let report = record_run(live, &[], scenario);
    assert_eq!(report["record"]["dropped"], 0, "{report}");
    live.dir.join("run.mcap")
}

#[test]
fn a_tampered_or_broken_recording_is_reported_with_what_is_wrong() {
    let mut live = Live::new("tamper");
    let run = short_run(&mut live);
    let o = replay(&[&run.display().to_string()]);
    assert!(o.status.success(), "{}", text(&o));

    // One ULP off in the CoM's y of tick 150's reference.
    let tampered = live.dir.join("t/tampered.mcap");
    std::fs::create_dir_all(tampered.parent().unwrap()).unwrap();
    rewrite(&run, &tampered, |topic, _, v| {
        if topic == "/walkgen/reference" && v["tick"] == 150 {
            let bytes = base64_decode(v["raw"].as_str().unwrap()).unwrap();
            let mut r = WalkingReference::from_bytes(&bytes).unwrap();
            r.com_position_m[1] = f64::from_bits(r.com_position_m[1].to_bits() ^ 1);
            v["raw"] = base64_encode(&r.to_bytes()).into();
        }
        true
    });
    let o = replay(&[&tampered.display().to_string()]);
    assert!(!o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("tick 150:") && t.contains("`com_position_m[1]`"),
        "{t}"
    );

    // A recorded verdict that the policy does not give.
    let verdict = live.dir.join("t/verdict.mcap");
    let mut changed = None;
    rewrite(&run, &verdict, |topic, _, v| {
        if topic == "/walkgen/cmd_vel" && changed.is_none() && v["tick"].as_u64() > Some(100) {
            changed = v["tick"].as_u64();
            v["verdict"] = "Stale".into();
        }
        true
    });
    let o = replay(&[&verdict.display().to_string()]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains(&format!("tick {}: command", changed.unwrap())) && t.contains("Stale"),
        "{t}"
    );

    // A lost entry (what a full queue would leave) is named, never replayed past.
    let gap = live.dir.join("t/gap.mcap");
    rewrite(&run, &gap, |topic, _, v| {
        !(topic == "/walkgen/com_state" && v["tick"] == 120)
    });
    let t = text(&replay(&[&gap.display().to_string()]));
    // After the last tick recorded before it: 119, or earlier if the live daemon skipped ticks.
    let after: u64 = t
        .split("after tick ")
        .nth(1)
        .and_then(|rest| rest.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no `after tick N` in {t}"));
    assert!(t.contains("missing") && (100..120).contains(&after), "{t}");

    // Truncated: the segment a crash leaves.
    let bytes = std::fs::read(&run).unwrap();
    let cut = live.dir.join("t/cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let t = text(&replay(&[&cut.display().to_string()]));
    assert!(t.contains("truncated") && t.contains("cut.mcap"), "{t}");

    // Not MCAP at all.
    let toml = repo().join("config/walkgen.toml");
    let t = text(&replay(&[&toml.display().to_string()]));
    assert!(t.contains("not an MCAP file"), "{t}");

    // A whole MCAP from another program.
    let foreign = live.dir.join("t/foreign.mcap");
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(
            std::fs::File::create(&foreign).unwrap(),
        ))
        .unwrap();
    let s = w.add_schema("x", "jsonschema", b"{}").unwrap();
    let c = w.add_channel(s, "/x", "json", &BTreeMap::new()).unwrap();
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: c,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        },
        b"{}",
    )
    .unwrap();
    w.finish().unwrap();
    let t = text(&replay(&[&foreign.display().to_string()]));
    assert!(t.contains("not a walkgen recording"), "{t}");
    let t = text(&replay(&[&live.path("nothing.mcap")]));
    assert!(t.contains("cannot read"), "{t}");
}

/// Needs `pip install mcap` (CI installs it); ignored unless asked for by name.
#[test]
#[ignore = "needs the Python package mcap (pip install mcap==1.6.0); CI runs it by name"]
fn record_python_reads_the_recording() {
    python_package("import mcap", "mcap").expect("the Python package mcap");
    let mut live = Live::new("recpy");
    let run = short_run(&mut live);
    let out = Command::new("python3")
        .arg(repo().join("scripts/recording.py"))
        .arg(&run)
        .output()
        .unwrap();
    let t = text(&out);
    assert!(out.status.success(), "{t}");
    let summary: serde_json::Value =
        serde_json::from_str(t.lines().rev().find(|l| l.starts_with('{')).unwrap()).unwrap();
    let ticks = summary["topics"]["/walkgen/reference"].as_u64().unwrap();
    assert!(ticks > 300, "{summary}");
    assert_eq!(summary["topics"]["/walkgen/qp"], ticks, "{summary}");
    assert!(
        summary["topics"]["/walkgen/scene"].as_u64().unwrap() > 0,
        "{summary}"
    );
    assert_eq!(summary["schemas"]["/walkgen/scene"], "foxglove.SceneUpdate");
    assert_eq!(
        summary["attachments"],
        serde_json::json!(["config.toml", "robot.toml", "robot.urdf"])
    );
    assert_eq!(summary["raw_matches_fields"], true, "{summary}");
}

#[test]
fn a_sim_run_on_the_tracker_or_multibody_plant_records_and_replays_bit_for_bit() {
    let dir = crate::live::scratch("record-sim");
    let mcap = dir.join("sim.mcap");
    let sim = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_walkgen"))
            .args(["sim", "--scenario"])
            .arg(repo().join("scenarios/push.toml"))
            .arg("--out")
            .arg(dir.join("out"))
            .arg("--record")
            .arg(&mcap)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = sim(&["--plant", "tracker", "--replan-every-tick", "false"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = replay(&[&mcap.display().to_string()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("2001 references compared"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("bit-identical"), "{}", text(&o));
    // The multi-body plant, with `--model` overriding the robot file's point mass: the
    // recorded model is applied to the attached robot file (a point-mass replay differs).
    let o = sim(&["--plant", "multibody", "--model", "three-mass"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = replay(&[&mcap.display().to_string()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("bit-identical"), "{}", text(&o));
    // The ideal plant does not run the daemon's core: nothing to record.
    let o = sim(&["--plant", "ideal"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--plant tracker"), "{}", text(&o));
}
