//! End to end across languages: `walkgen daemon`, `walkgen fake-robot` and `walkgen teleop` as
//! separate processes on a domain of their own, and the Python tracker client
//! (`scripts/tracker_client.py`, official iceoryx2 bindings) decoding the references. Checks
//! the decoded values, not timing.
//!
//! Ignored by default: it needs the iceoryx2 0.10.0 Python bindings
//! (`python3 -m pip install iceoryx2==0.10.0`). Asked for (`.ci/run` installs the bindings
//! and runs it so), it fails, never skips, when `python3` cannot import them:
//! `cargo test --profile test-opt --test processes -- --ignored python_client`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;
use walkgen::msg;

use crate::live::repo;

/// References the client decodes before it exits.
const COUNT: usize = 600;
/// References seen standing before the walking command starts.
const STANDING_BEFORE_TELEOP: usize = 40;
/// The whole test, from the first spawn to the client's last line.
const DEADLINE: Duration = Duration::from_secs(60);
/// HRP-2's LIPM CoM height (`robots/hrp2.toml`, `com_height_m`).
const COM_HEIGHT_M: f64 = 0.814;
/// How far the CoP may be from the CoM's ground projection while standing, m.
const STANDING_COP_TOLERANCE_M: f64 = 0.03;

/// An iceoryx2 domain and root path of this test, and a folder for the children's logs;
/// everything is removed on drop, after the children (declared later, dropped first).
struct Domain {
    name: String,
    root: PathBuf,
    logs: PathBuf,
}

impl Domain {
    fn new() -> Self {
        let name = format!("wgpy{}_", std::process::id());
        let root = std::env::temp_dir().join(format!("{name}root"));
        let logs = std::env::temp_dir().join(format!("{name}logs"));
        std::fs::create_dir_all(&root).expect("root dir");
        std::fs::create_dir_all(&logs).expect("log dir");
        Domain { name, root, logs }
    }
}

impl Drop for Domain {
    fn drop(&mut self) {
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.name) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let _ = std::fs::remove_dir_all(&self.root);
        let _ = std::fs::remove_dir_all(&self.logs);
    }
}

/// The child processes, stopped in reverse order of start on drop: SIGTERM, then SIGKILL
/// after a timeout, and always reaped (a zombie still holds its iceoryx2 locks).
#[derive(Default)]
struct Children(Vec<(&'static str, Child, Duration)>);

impl Children {
    fn spawn(&mut self, name: &'static str, cmd: &mut Command, grace: Duration, logs: &Path) {
        let stderr = std::fs::File::create(logs.join(format!("{name}.log"))).expect("log file");
        let child = cmd
            .stdin(Stdio::null())
            .stderr(stderr)
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {name}: {e}"));
        self.0.push((name, child, grace));
    }

    fn get(&mut self, name: &str) -> &mut Child {
        &mut self.0.iter_mut().find(|c| c.0 == name).expect("child").1
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        while let Some((_, mut child, grace)) = self.0.pop() {
            if child.try_wait().ok().flatten().is_some() {
                continue;
            }
            // SAFETY: kill(2) on the pid of a child that has not been reaped yet.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
            let end = Instant::now() + grace;
            while Instant::now() < end && child.try_wait().ok().flatten().is_none() {
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn walkgen(domain: &Domain, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_walkgen"));
    cmd.args(args)
        .arg("--config")
        .arg(repo().join("config/walkgen.toml"))
        .arg("--domain")
        .arg(&domain.name)
        .arg("--ipc-root")
        .arg(&domain.root)
        .current_dir(repo())
        .stdout(Stdio::null());
    cmd
}

/// What the checks saw.
#[derive(Debug, Default)]
struct Seen {
    references: usize,
    standing: usize,
    max_standing_cop_offset_m: f64,
    single: usize,
    with_footsteps: usize,
    first_seq: u64,
    last_seq: u64,
    first_tick: u64,
    last_tick: u64,
    /// The robot description came.
    robot: bool,
}

fn f64_at(v: &Value, key: &str, i: usize) -> f64 {
    v[key][i]
        .as_f64()
        .unwrap_or_else(|| panic!("{key}[{i}] is not a number in {v}"))
}

fn u64_of(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} is not an unsigned integer in {v}"))
}

/// Checks one decoded reference against the contract of docs/messages.md.
fn check(v: &Value, seen: &mut Seen) -> Result<(), String> {
    let seq = u64_of(v, "seq");
    let tick = u64_of(v, "tick");
    if u64_of(v, "version") != u64::from(msg::MESSAGE_VERSION) {
        return Err(format!("version != {}: {v}", msg::MESSAGE_VERSION));
    }
    if seen.references > 0 {
        if seq <= seen.last_seq {
            return Err(format!("seq {seq} after {}", seen.last_seq));
        }
        if tick <= seen.last_tick {
            return Err(format!("tick {tick} after {}", seen.last_tick));
        }
    } else {
        seen.first_seq = seq;
        seen.first_tick = tick;
    }
    if seq == 0 {
        return Err("seq 0 (never set)".into());
    }
    let z = f64_at(v, "com_position_m", 2);
    if (z - COM_HEIGHT_M).abs() > 1e-9 {
        return Err(format!("CoM z {z} != {COM_HEIGHT_M}: {v}"));
    }
    let phase = u64_of(v, "phase");
    let support = u64_of(v, "support");
    match (phase, support) {
        (0 | 1 | 3, 0) | (2, 1 | 2) => {}
        _ => return Err(format!("phase {phase} with support {support}: {v}")),
    }
    let count = u64_of(v, "footstep_count");
    if count > 8 {
        return Err(format!("footstep_count {count} > 8"));
    }
    match (&v["first_footstep"], count) {
        (Value::Null, 0) => {}
        (f, 1..) if matches!(f["foot"].as_u64(), Some(1 | 2)) => {
            let touchdown = f["touchdown_in_s"].as_f64().unwrap_or(f64::NAN);
            if !(touchdown.is_finite() && touchdown >= 0.0) {
                return Err(format!("first footstep touchdown_in_s {touchdown}: {v}"));
            }
        }
        (f, _) => return Err(format!("first_footstep {f} with footstep_count {count}")),
    }
    let flags = u64_of(v, "flags");
    let known = [
        msg::REFERENCE_REPLANNED,
        msg::REFERENCE_PLAN_STALE,
        msg::REFERENCE_FROM_MODEL,
        msg::REFERENCE_STOPPING,
        msg::REFERENCE_FELL_BACK,
        msg::REFERENCE_COMMAND_TIMEOUT,
        msg::REFERENCE_STATE_LOST,
        msg::REFERENCE_COP_CORRECTED,
        msg::REFERENCE_FAULT_STOP,
        msg::REFERENCE_PLAN_EXPIRED,
    ]
    .iter()
    .fold(0, |all, bit| all | u64::from(*bit));
    if flags & !known != 0 {
        return Err(format!("unknown flag bits in {flags:#x}"));
    }
    let solve_us = v["solve_us"].as_f64().unwrap_or(f64::NAN);
    if !(solve_us.is_finite() && solve_us >= 0.0) {
        return Err(format!("solve_us {solve_us}"));
    }
    if phase == 0 {
        let dx = f64_at(v, "cop_m", 0) - f64_at(v, "com_position_m", 0);
        let dy = f64_at(v, "cop_m", 1) - f64_at(v, "com_position_m", 1);
        let offset = dx.hypot(dy);
        if offset > STANDING_COP_TOLERANCE_M {
            return Err(format!(
                "standing, but the CoP is {offset:.4} m from the CoM's ground projection: {v}"
            ));
        }
        seen.standing += 1;
        seen.max_standing_cop_offset_m = seen.max_standing_cop_offset_m.max(offset);
    }
    seen.single += usize::from(phase == 2);
    seen.with_footsteps += usize::from(count > 0);
    seen.references += 1;
    seen.last_seq = seq;
    seen.last_tick = tick;
    Ok(())
}

fn logs_of(domain: &Domain) -> String {
    let mut out = String::new();
    for name in ["daemon", "fake-robot", "teleop", "tracker_client.py"] {
        let text =
            std::fs::read_to_string(domain.logs.join(format!("{name}.log"))).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(30).collect();
        out.push_str(&format!("--- {name} (last lines) ---\n"));
        for l in tail.iter().rev() {
            out.push_str(l);
            out.push('\n');
        }
    }
    out
}

#[test]
#[ignore = "needs the iceoryx2 0.10.0 Python bindings (python3 -m pip install iceoryx2==0.10.0); \
            run: cargo test --profile test-opt --test processes -- --ignored python_client"]
fn the_python_tracker_client_decodes_the_daemons_references() {
    match crate::live::python_package("import iceoryx2", "iceoryx2") {
        Ok(v) if v == "0.10.0" => {}
        Ok(v) => panic!(
            "python3 imports iceoryx2 {v}, the test needs 0.10.0 (the version of the Rust \
             crate): python3 -m pip install iceoryx2==0.10.0"
        ),
        Err(e) => panic!(
            "python3 cannot import the iceoryx2 Python bindings, which this test needs: \
             python3 -m pip install iceoryx2==0.10.0\n{e}"
        ),
    }
    let _machine = crate::live::shared();
    let domain = Domain::new();
    let mut children = Children::default();
    let start = Instant::now();

    children.spawn(
        "daemon",
        &mut walkgen(&domain, &["daemon"]),
        Duration::from_secs(12),
        &domain.logs,
    );
    children.spawn(
        "fake-robot",
        &mut walkgen(&domain, &["fake-robot"]),
        Duration::from_secs(5),
        &domain.logs,
    );
    let mut client = Command::new("python3");
    client
        .arg(repo().join("scripts/tracker_client.py"))
        .args([
            "--json",
            "--robot",
            "--count",
            &COUNT.to_string(),
            "--timeout-s",
            "20",
        ])
        .arg("--domain")
        .arg(&domain.name)
        .arg("--ipc-root")
        .arg(&domain.root)
        .current_dir(repo())
        .stdout(Stdio::piped());
    children.spawn(
        "tracker_client.py",
        &mut client,
        Duration::from_secs(3),
        &domain.logs,
    );

    // The client's lines, read on a thread so that the deadline holds.
    let stdout = children
        .get("tracker_client.py")
        .stdout
        .take()
        .expect("piped stdout");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            if tx.send(line).is_err() {
                break;
            }
        }
    });

    let mut seen = Seen::default();
    let mut teleop_started = false;
    let outcome: Result<(), String> = loop {
        let left = DEADLINE.saturating_sub(start.elapsed());
        let line = match rx.recv_timeout(left) {
            Ok(Ok(line)) => line,
            Ok(Err(e)) => break Err(format!("reading the client's output: {e}")),
            Err(mpsc::RecvTimeoutError::Timeout) => {
                break Err(format!("no result within {DEADLINE:?}: {seen:?}"));
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break Ok(()),
        };
        let value: Value = match serde_json::from_str(&line) {
            Ok(v) => v,
            Err(e) => break Err(format!("not a JSON line ({e}): {line:?}")),
        };
        if value["type"] == "robot" {
            // The robot file's facts, once.
            if seen.robot || value["com_height_m"] != 0.814 || value["sole_width_m"] != 0.138 {
                break Err(format!("unexpected robot description: {line}"));
            }
            seen.robot = true;
            continue;
        }
        if value["type"] != "reference" {
            break Err(format!("not a reference: {line}"));
        }
        if let Err(e) = check(&value, &mut seen) {
            break Err(e);
        }
        if !teleop_started && seen.references >= STANDING_BEFORE_TELEOP {
            teleop_started = true;
            children.spawn(
                "teleop",
                &mut walkgen(&domain, &["teleop", "--vx", "0.2", "--duration-s", "30"]),
                Duration::from_secs(3),
                &domain.logs,
            );
        }
    };
    let status = if outcome.is_ok() {
        let client = children.get("tracker_client.py");
        let end = Instant::now() + Duration::from_secs(5);
        loop {
            match client.try_wait() {
                Ok(Some(s)) => break s.code(),
                _ if Instant::now() > end => break None,
                _ => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    } else {
        None
    };
    eprintln!("python client: {seen:?}, exit status {status:?}");
    let outcome = outcome.and_then(|()| {
        if status != Some(0) {
            return Err(format!("the client exited with {status:?}"));
        }
        if seen.references != COUNT {
            return Err(format!("{} references, expected {COUNT}", seen.references));
        }
        if !seen.robot {
            return Err("no robot description".into());
        }
        if seen.standing == 0 {
            return Err("no standing reference before the command".into());
        }
        if seen.single == 0 && seen.with_footsteps == 0 {
            return Err("the robot never started stepping".into());
        }
        Ok(())
    });
    drop(children);
    if let Err(e) = outcome {
        panic!("{e}\n{}", logs_of(&domain));
    }
}
