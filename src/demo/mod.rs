//! `walkgen demo`: the whole system in one command. It starts `walkgen daemon`, `walkgen
//! fake-robot` and `walkgen teleop --scenario` as separate processes on an iceoryx2 domain of
//! its own, records the references the tracker side receives ([`recorder`]), stops everything
//! (SIGTERM, so the daemon brings the robot to a stop first), and writes the files of `walkgen
//! sim` plus the figures only a live run has (`fallen`, `violations`, `ipc_latency_us`,
//! `tick_lateness_us`). Its shared memory is removed at the end, even on failure.

pub mod recorder;
mod summary;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::config::WalkgenConfig;
use crate::daemon::{DaemonReport, Feedback, SETTLED_SPEED_M_S};
use crate::fake_robot::process::FakeRobotReport;
use crate::ipc::{Ipc, IpcSettings, POLL_PERIOD, Topic, remove_domain};
use crate::msg::{DaemonStatus, WalkingReference, fault_reason, mode};
use crate::robot::Robot;
use crate::sim::Scenario;
#[cfg(feature = "plots")]
use crate::sim::plot::{PlotInput, write_plots};

pub use summary::DemoSummary;

/// The daemon's recording in the demo's output folder.
pub const RECORDING_FILE: &str = "daemon.mcap";

use recorder::Recorder;

/// How long the daemon may take to publish its first reference.
const START_TIMEOUT: Duration = Duration::from_secs(20);
/// How long the robot may take to stand still after the scenario's end: standing, its CoM
/// slower than [`SETTLED_SPEED_M_S`] (from a stop at 0.3 m/s it takes about 2.5 s).
const SETTLE_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a process may take to exit after SIGTERM.
const EXIT_TIMEOUT: Duration = Duration::from_secs(15);

/// The child processes; killed and reaped on drop if still running.
struct Children(Vec<(&'static str, Child)>);

impl Drop for Children {
    fn drop(&mut self) {
        for (_, child) in &mut self.0 {
            if child.try_wait().ok().flatten().is_none() {
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}

/// The domain of this demo, removed on drop.
struct OwnedDomain(IpcSettings);

impl Drop for OwnedDomain {
    fn drop(&mut self) {
        remove_domain(&self.0);
    }
}

fn spawn(
    name: &'static str,
    args: &[&str],
    common: &[String],
    log: &Path,
) -> Result<(&'static str, Child), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find walkgen itself: {e}"))?;
    let log_file =
        std::fs::File::create(log).map_err(|e| format!("{}: cannot create: {e}", log.display()))?;
    let child = Command::new(exe)
        .args(args)
        .args(common)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log_file)
        .spawn()
        .map_err(|e| format!("cannot start walkgen {name}: {e}"))?;
    Ok((name, child))
}

/// Sends SIGTERM and waits up to `timeout`; kills after that. Returns the exit code.
/// SIGTERM to `child`, then up to `timeout` for its exit, calling `meanwhile` every
/// millisecond (the recorder keeps draining what a stopping daemon still publishes).
fn terminate(child: &mut Child, timeout: Duration, meanwhile: &mut dyn FnMut()) -> Option<i32> {
    if let Ok(Some(status)) = child.try_wait() {
        return status.code();
    }
    // SAFETY: kill(2) on the pid of a child that has not been reaped (try_wait just said it
    // still runs), so the pid cannot have been reused.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let start = Instant::now();
    while start.elapsed() < timeout {
        if let Ok(Some(status)) = child.try_wait() {
            return status.code();
        }
        meanwhile();
        std::thread::sleep(POLL_PERIOD);
    }
    let _ = child.kill();
    child.wait().ok().and_then(|s| s.code())
}

fn read_report<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read the report: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Runs the demo; see the module documentation.
pub fn run(config_path: &Path, scenario_path: &Path, out: &Path) -> Result<(), String> {
    // Ctrl-C ends the demo through the normal path, so the children are stopped and the
    // shared memory is removed.
    crate::daemon::signals::install()
        .map_err(|e| format!("cannot install the signal handlers: {e}"))?;
    let config = WalkgenConfig::load(config_path).map_err(|e| e.to_string())?;
    let scenario = Scenario::load(scenario_path).map_err(|e| e.to_string())?;
    let robot = Robot::load(&config.robot).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;

    let domain = format!("walkgen_demo_{}_", std::process::id());
    let root: PathBuf = std::env::temp_dir().join(format!("{domain}root"));
    let owned = OwnedDomain(IpcSettings {
        domain: domain.clone(),
        service_prefix: config.ipc.service_prefix.clone(),
        root_path: Some(root.clone()),
    });
    let ipc = Ipc::join(&owned.0, "walkgen-demo").map_err(|e| e.to_string())?;
    // Polled, all three: a listener on `reference` would cost the daemon's tick a wake-up of
    // this process (one datagram per listener and tick), which a recorder does not need.
    let references = ipc
        .polled_receiver::<WalkingReference>(Topic::Reference)
        .map_err(|e| e.to_string())?;
    let commands = ipc
        .polled_receiver(Topic::CmdVel)
        .map_err(|e| e.to_string())?;
    let status = ipc
        .polled_receiver::<DaemonStatus>(Topic::Status)
        .map_err(|e| e.to_string())?;

    let common: Vec<String> = vec![
        "--config".into(),
        config_path.display().to_string(),
        "--domain".into(),
        domain.clone(),
        "--ipc-root".into(),
        root.display().to_string(),
    ];
    let daemon_report = out.join("daemon-report.json");
    // Recorded by default: `walkgen replay OUT/daemon.mcap` re-runs the daemon's ticks.
    let recording = out.join(RECORDING_FILE);
    let robot_report = out.join("fake-robot-report.json");
    let mut children = Children(Vec::new());
    children.0.push(spawn(
        "daemon",
        &[
            "daemon",
            "--report",
            &daemon_report.display().to_string(),
            "--record",
            &recording.display().to_string(),
        ],
        &common,
        &out.join("daemon.log"),
    )?);
    children.0.push(spawn(
        "fake-robot",
        &[
            "fake-robot",
            "--report",
            &robot_report.display().to_string(),
        ],
        &common,
        &out.join("fake-robot.log"),
    )?);
    println!(
        "demo: daemon and fake robot started on iceoryx2 domain {domain}; logs in {}",
        out.display()
    );

    let mut recorder = Recorder::new(&robot, config.daemon.controller);
    // Wait for the loop to run: the first reference computed from a state of the fake robot
    // (with model feedback, where none is, the first reference).
    let start = Instant::now();
    let mut last_status: Option<DaemonStatus> = None;
    let from_state = config.daemon.feedback == Feedback::Measured;
    loop {
        if let Some(r) = references.latest().map_err(|e| e.to_string())?
            && (r.state_seq > 0 || !from_state)
        {
            break;
        }
        for (name, child) in &mut children.0 {
            if let Ok(Some(s)) = child.try_wait() {
                return Err(format!(
                    "walkgen {name} exited at start ({s}); see {}",
                    out.join(format!("{name}.log")).display()
                ));
            }
        }
        if crate::daemon::signals::stop_requested() {
            return Err("interrupted".into());
        }
        if start.elapsed() > START_TIMEOUT {
            return Err(format!(
                "no reference{} within {} s; see the logs in {}",
                if from_state {
                    " computed from a robot state"
                } else {
                    ""
                },
                START_TIMEOUT.as_secs(),
                out.display()
            ));
        }
        references.wait(Duration::from_millis(50));
    }
    children.0.push(spawn(
        "teleop",
        &["teleop", "--scenario", &scenario_path.display().to_string()],
        &common,
        &out.join("teleop.log"),
    )?);
    let started = Instant::now();
    let mut last_print = Instant::now();
    let mut scenario_over_at: Option<Instant> = None;
    println!(
        "demo: replaying {} ({:.0} s) through real IPC",
        scenario_path.display(),
        scenario.duration_s
    );
    loop {
        references.wait(Duration::from_millis(20));
        commands
            .drain(|c| recorder.on_command(c))
            .map_err(|e| e.to_string())?;
        references
            .drain(|r| recorder.on_reference(r))
            .map_err(|e| e.to_string())?;
        if let Some(s) = status.latest().map_err(|e| e.to_string())? {
            last_status = Some(s);
        }
        if last_print.elapsed() > Duration::from_secs(2) {
            last_print = Instant::now();
            let t = recorder.rows.last().map_or(0.0, |r| r.t_s);
            eprintln!(
                "demo: {t:.1} / {:.1} s, {} steps",
                scenario.duration_s,
                recorder.footsteps.len().saturating_sub(2)
            );
        }
        if crate::daemon::signals::stop_requested() {
            return Err("interrupted".into());
        }
        for (name, child) in &mut children.0[..2] {
            if let Ok(Some(s)) = child.try_wait() {
                return Err(format!(
                    "walkgen {name} exited during the run ({s}); see {}",
                    out.join(format!("{name}.log")).display()
                ));
            }
        }
        if scenario_over_at.is_none()
            && let Ok(Some(status)) = children.0[2].1.try_wait()
        {
            if !status.success() {
                return Err(format!(
                    "walkgen teleop failed ({status}); see {}",
                    out.join("teleop.log").display()
                ));
            }
            scenario_over_at = Some(Instant::now());
        }
        if let Some(at) = scenario_over_at {
            // Standing is not enough: the CoM still moves at the first standing reference.
            let standing = last_status.is_some_and(|s| s.mode == mode::STANDING);
            // A fallen robot lies where it fell: nothing to wait for.
            let fallen = last_status.is_some_and(|s| {
                s.mode == mode::FAULT && s.fault_reason == fault_reason::ROBOT_FALLEN
            });
            if fallen {
                break;
            }
            let settled = recorder
                .rows
                .last()
                .is_some_and(|r| r.com_vel_m_s[0].hypot(r.com_vel_m_s[1]) < SETTLED_SPEED_M_S);
            if standing && settled {
                break;
            }
            if at.elapsed() > SETTLE_TIMEOUT {
                eprintln!(
                    "demo: the robot did not settle within {} s of the scenario's end",
                    SETTLE_TIMEOUT.as_secs()
                );
                break;
            }
        }
        if started.elapsed().as_secs_f64() > scenario.duration_s + 60.0 {
            return Err("the scenario did not end (teleop still running)".into());
        }
    }
    // The references a stopping daemon still publishes, until it exits.
    let mut drain_error = None;
    let mut drain = || {
        if let Err(e) = references.drain(|r| recorder.on_reference(r)) {
            drain_error = Some(e.to_string());
        }
    };
    let daemon_exit = terminate(&mut children.0[0].1, EXIT_TIMEOUT, &mut drain);
    drain();
    if let Some(e) = drain_error {
        return Err(e);
    }
    let robot_exit = terminate(&mut children.0[1].1, EXIT_TIMEOUT, &mut || {});
    if robot_exit != Some(0) {
        return Err(format!(
            "walkgen fake-robot exited with {robot_exit:?}; see {}",
            out.join("fake-robot.log").display()
        ));
    }
    let fake: FakeRobotReport = read_report(&robot_report)?;
    let daemon_failed = || {
        format!(
            "walkgen daemon exited with {daemon_exit:?}; see {}",
            out.join("daemon.log").display()
        )
    };
    let daemon: DaemonReport = read_report(&daemon_report).map_err(|e| match daemon_exit {
        Some(0) => e,
        _ => daemon_failed(),
    })?;
    // After a fall the daemon exits 1 ("robot-fallen"): the fall is the run's result, as in
    // `walkgen sim`, and the summary says so.
    let fell = fake.fallen && daemon.exit == "robot-fallen";
    if daemon_exit != Some(0) && !fell {
        return Err(daemon_failed());
    }
    if let Some(t_s) = fake.fell_at_s {
        eprintln!("demo: the robot fell at {t_s:.3} s");
    }
    drop(children);

    let summary = DemoSummary::new(
        &scenario_path.display().to_string(),
        &scenario,
        &robot,
        &recorder,
        &daemon,
        &fake,
        config.daemon.feedback,
    );
    let written =
        crate::sim::output::write_run(out, (&recorder.rows, &recorder.footsteps, &[]), &summary)
            .map_err(|e| e.to_string())?;
    #[cfg(feature = "plots")]
    let written = {
        let plots = write_plots(
            out,
            &PlotInput {
                rows: &recorder.rows,
                footsteps: &recorder.footsteps,
                planned: &[],
                horizon_means: &[],
                sole: robot.sole,
                title: &format!("{} (demo, real IPC)", scenario_path.display()),
            },
        )
        .map_err(|e| e.to_string())?;
        [written, plots].concat()
    };
    // The ports, the node and then the domain's files go when this scope ends, in that order.
    println!("{}", summary.one_line());
    for path in written {
        println!("  wrote {}", path.display());
    }
    if let Some(r) = &daemon.record {
        for path in &r.segments {
            println!(
                "  wrote {} (the daemon's recording: {} entries, {} dropped)",
                path.display(),
                r.entries,
                r.dropped
            );
        }
    }
    #[cfg(not(feature = "plots"))]
    println!("  {}", crate::sim::PLOTS_NOT_BUILT);
    Ok(())
}
