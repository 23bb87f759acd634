//! `walkgen replay FILE.mcap`: the recorded inputs, in the order the tick received them, fed
//! to a fresh [`DaemonCore`] built from the recorded configuration, robot, solver and start
//! position; every reference it computes is compared with the recorded one, bit for bit
//! (all fields but `seq` and `solve_us`, which the edge stamps), and so is every input
//! policy's verdict. The first difference is named by tick and field. With `--out` it
//! writes the files of `walkgen sim` (trajectory, footsteps, summary, plots) from the
//! replayed references; `--dump-qp TICK` writes that tick's QP with its solution, active set
//! and multipliers (the layout of `walkgen sim --export-qps`, docs/formats.md).
//!
//! The core's state at a tick depends on every tick before it, so the replay always runs
//! from tick 0: `--from-tick` and `--to-tick` choose what is compared and written, and
//! `--to-tick` ends the run there.

use std::cell::RefCell;
use std::path::{Component, Path, PathBuf};
use std::rc::Rc;

use serde::Serialize;
use serde_json::json;

use super::entry::Plain;
use super::read::{Event, Recording, read};
use crate::config::WalkgenConfig;
use crate::daemon::fault_injection::{FaultySolver, QpFaults};
use crate::daemon::{CoreSettings, DaemonCore, TickInputs};
use crate::demo::recorder::Recorder;
use crate::geometry::Vec2;
use crate::msg::WalkingReference;
use crate::qp::{QpSolver, SolverKind};
use crate::report::PercentilesUs;
use crate::robot::{Robot, RobotFile};
use crate::sim::qp_log::{ObservedSolver, SolvedQp};

/// What to replay and write.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// Write the files of `walkgen sim` here.
    pub out: Option<PathBuf>,
    /// Compare and write from this tick on (the run still starts at 0).
    pub from_tick: Option<u64>,
    /// Stop after this tick.
    pub to_tick: Option<u64>,
    /// Dump the QP of this tick (into `--out`, or beside the recording).
    pub dump_qp: Option<u64>,
}

/// The first difference between the replay and the recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mismatch {
    /// The tick.
    pub tick: u64,
    /// What differs, with both values.
    pub what: String,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "tick {}: {}", self.tick, self.what)
    }
}

/// What a replay found (`summary.json` with `--out`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayOutcome {
    /// The segments replayed.
    pub segments: Vec<PathBuf>,
    /// Ticks run.
    pub ticks: u64,
    /// References compared (ticks in the window).
    pub compared: u64,
    /// Inputs offered.
    pub inputs: u64,
    /// The first difference, if any.
    pub mismatch: Option<Mismatch>,
    /// First and last tick compared.
    pub window: Option<[u64; 2]>,
    /// Footsteps landed in the window.
    pub steps: u64,
    /// Recorded solve times in the window, µs.
    pub solve_us: PercentilesUs,
    /// The QP dump written.
    pub qp_dump: Option<PathBuf>,
    /// Files written.
    pub written: Vec<PathBuf>,
}

/// The leaf fields of [`WalkingReference`]: name, byte offset, size, and whether it is an
/// `f64`.
fn reference_fields() -> Vec<(String, usize, usize, bool)> {
    use core::mem::offset_of;
    type R = WalkingReference;
    let mut v = Vec::new();
    let mut add = |name: &str, offset: usize, n: usize, float: bool, size: usize| {
        for i in 0..n {
            let name = if n > 1 {
                format!("{name}[{i}]")
            } else {
                name.to_string()
            };
            v.push((name, offset + i * size, size, float));
        }
    };
    add("version", offset_of!(R, version), 1, false, 4);
    add("flags", offset_of!(R, flags), 1, false, 4);
    add("seq", offset_of!(R, seq), 1, false, 8);
    add("stamp_ns", offset_of!(R, stamp_ns), 1, false, 8);
    add("tick", offset_of!(R, tick), 1, false, 8);
    add("state_stamp_ns", offset_of!(R, state_stamp_ns), 1, false, 8);
    add("state_seq", offset_of!(R, state_seq), 1, false, 8);
    add("solve_us", offset_of!(R, solve_us), 1, true, 8);
    add("com_position_m", offset_of!(R, com_position_m), 3, true, 8);
    add(
        "com_velocity_m_s",
        offset_of!(R, com_velocity_m_s),
        3,
        true,
        8,
    );
    add(
        "com_acceleration_m_s2",
        offset_of!(R, com_acceleration_m_s2),
        3,
        true,
        8,
    );
    add("cop_m", offset_of!(R, cop_m), 2, true, 8);
    add("trunk_yaw_rad", offset_of!(R, trunk_yaw_rad), 1, true, 8);
    add(
        "trunk_yaw_rate_rad_s",
        offset_of!(R, trunk_yaw_rate_rad_s),
        1,
        true,
        8,
    );
    for (foot, base) in [
        ("left_foot", offset_of!(R, left_foot)),
        ("right_foot", offset_of!(R, right_foot)),
    ] {
        add(&format!("{foot}.position_m"), base, 3, true, 8);
        add(&format!("{foot}.yaw_rad"), base + 24, 1, true, 8);
        add(&format!("{foot}.velocity_m_s"), base + 32, 3, true, 8);
        add(&format!("{foot}.reserved"), base + 56, 1, true, 8);
    }
    add("phase", offset_of!(R, phase), 1, false, 4);
    add("support", offset_of!(R, support), 1, false, 4);
    add("step_index", offset_of!(R, step_index), 1, false, 4);
    add("footstep_count", offset_of!(R, footstep_count), 1, false, 4);
    let steps = offset_of!(R, footsteps);
    let step = core::mem::size_of::<crate::msg::PlannedFootstep>();
    for i in 0..crate::msg::MAX_PLANNED_FOOTSTEPS {
        let base = steps + i * step;
        add(&format!("footsteps[{i}].position_m"), base, 2, true, 8);
        add(&format!("footsteps[{i}].yaw_rad"), base + 16, 1, true, 8);
        add(
            &format!("footsteps[{i}].touchdown_in_s"),
            base + 24,
            1,
            true,
            8,
        );
        add(&format!("footsteps[{i}].foot"), base + 32, 1, false, 4);
        add(&format!("footsteps[{i}].reserved"), base + 36, 1, false, 4);
    }
    add(
        "com_mean_velocity_m_s",
        offset_of!(R, com_mean_velocity_m_s),
        2,
        true,
        8,
    );
    add(
        "com_sway_velocity_m_s",
        offset_of!(R, com_sway_velocity_m_s),
        2,
        true,
        8,
    );
    v
}

/// The first field where `replayed` differs from `recorded` in its bits, with both values.
pub fn first_difference(
    recorded: &WalkingReference,
    replayed: &WalkingReference,
) -> Option<String> {
    let (a, b) = (recorded.to_bytes(), replayed.to_bytes());
    let at = a.iter().zip(&b).position(|(x, y)| x != y)?;
    let fields = reference_fields();
    let Some((name, offset, size, float)) = fields.iter().find(|f| (f.1..f.1 + f.2).contains(&at))
    else {
        return Some(format!("reference byte {at}"));
    };
    let word = |bytes: &[u8]| -> u64 {
        let mut w = [0u8; 8];
        w[..*size].copy_from_slice(&bytes[*offset..offset + size]);
        u64::from_ne_bytes(w)
    };
    let (x, y) = (word(&a), word(&b));
    Some(if *float {
        format!(
            "reference field `{name}`: recorded {:?} (0x{x:016x}), replayed {:?} (0x{y:016x})",
            f64::from_bits(x),
            f64::from_bits(y)
        )
    } else {
        format!("reference field `{name}`: recorded {x}, replayed {y}")
    })
}

/// Writes the recorded files into `dir` where the configuration and robot files find each
/// other; returns the configuration file and the robot file.
fn materialize(rec: &Recording, dir: &Path) -> Result<(PathBuf, PathBuf), String> {
    let urdf_key = rec.metadata.get("urdf").cloned().unwrap_or_default();
    let key = Path::new(&urdf_key);
    if key.is_absolute() || urdf_key.is_empty() {
        return Err(format!(
            "the recorded robot file's `urdf` key {urdf_key:?} is not a relative path; replay \
             needs it relative"
        ));
    }
    // The robot file goes deep enough for every `..` of the key.
    let ups = key
        .components()
        .filter(|c| matches!(c, Component::ParentDir))
        .count();
    let mut robot_dir = dir.to_path_buf();
    for i in 0..ups {
        robot_dir.push(format!("r{i}"));
    }
    let robot = robot_dir.join("robot.toml");
    let urdf = robot_dir.join(key);
    let config = dir.join(if meta(rec, "source") == "sim" {
        "scenario.toml"
    } else {
        "walkgen.toml"
    });
    let write = |p: &Path, bytes: &[u8]| {
        p.parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|()| std::fs::write(p, bytes))
            .map_err(|e| format!("{}: cannot write: {e}", p.display()))
    };
    write(&config, rec.config_text.as_bytes())?;
    write(&robot, rec.robot_text.as_bytes())?;
    write(&urdf, &rec.urdf)?;
    Ok((config, robot))
}

fn meta<'a>(rec: &'a Recording, key: &str) -> &'a str {
    rec.metadata.get(key).map_or("", String::as_str)
}

/// The standing position the core started at.
fn standing_at(rec: &Recording) -> Result<Option<Vec2>, String> {
    match meta(rec, "standing_at_m") {
        "" => Ok(None),
        text => {
            let v: Vec<f64> = text
                .split(' ')
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|_| format!("bad recorded standing_at_m {text:?}"))?;
            match v[..] {
                [x, y] => Ok(Some(Vec2::new(x, y))),
                _ => Err(format!("bad recorded standing_at_m {text:?}")),
            }
        }
    }
}

fn recorded_solver(rec: &Recording) -> Result<SolverKind, String> {
    serde_json::from_value(json!(meta(rec, "solver")))
        .map_err(|_| format!("unknown recorded solver {:?}", meta(rec, "solver")))
}

type Built = (Robot, DaemonCore, Box<dyn QpSolver>);

/// The daemon's core, solver and robot of a `walkgen daemon` recording.
fn build_daemon(rec: &Recording, config_path: &Path, robot_path: &Path) -> Result<Built, String> {
    let config =
        WalkgenConfig::load(config_path).map_err(|e| format!("the recorded configuration: {e}"))?;
    let robot = Robot::load(robot_path).map_err(|e| format!("the recorded robot: {e}"))?;
    let (variables, rows) = crate::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = recorded_solver(rec)?.build(variables, rows);
    if !meta(rec, "qp_faults").is_empty() {
        let faults: QpFaults = meta(rec, "qp_faults").parse()?;
        solver = Box::new(FaultySolver::new(solver, faults));
    }
    let settings = CoreSettings::from_config(&config.daemon, &robot);
    let mut core = DaemonCore::standing_at(&robot, settings, standing_at(rec)?);
    if config.daemon.controller == crate::daemon::ControllerKind::Nmpc {
        core = core.with_nmpc(&robot, config.nmpc)?;
    }
    Ok((robot, core, solver))
}

/// The same for a `walkgen sim --record` recording: the scenario with the recorded
/// overrides, on the tracker plant's core.
fn build_sim(rec: &Recording, scenario_path: &Path, robot_path: &Path) -> Result<Built, String> {
    let mut scenario = crate::sim::Scenario::load(scenario_path)
        .map_err(|e| format!("the recorded scenario: {e}"))?;
    scenario.solver = recorded_solver(rec)?;
    scenario.replan_every_tick = meta(rec, "replan_every_tick") == "true";
    scenario.feedback = super::sim::parse_feedback(meta(rec, "feedback"))
        .ok_or_else(|| format!("bad recorded feedback {:?}", meta(rec, "feedback")))?;
    let mut robot_file =
        RobotFile::read(robot_path).map_err(|e| format!("the recorded robot: {e}"))?;
    robot_file.model.kind = super::sim::parse_model(meta(rec, "model"))
        .ok_or_else(|| format!("bad recorded model {:?}", meta(rec, "model")))?;
    let robot = robot_file
        .resolve()
        .map_err(|e| format!("the recorded robot: {e}"))?;
    // As `walkgen sim` does: solver and settings of the robot file, the core on its
    // horizon as the scenario overrides it (`run_tracked`).
    let solver = scenario.build_solver(&robot);
    let setup = crate::sim::TrackerSetup::of(&scenario, &robot)?;
    let mut robot = robot;
    if let Some(n) = scenario.horizon_samples {
        robot.timing.horizon_samples = n;
    }
    let core = DaemonCore::new(&robot, setup.core);
    Ok((robot, core, solver))
}

/// Replays the recording that starts at `path`.
pub fn replay(path: &Path, options: &ReplayOptions) -> Result<ReplayOutcome, String> {
    let rec = read(path).map_err(|e| e.to_string())?;
    let recorded_version = meta(&rec, "message_version");
    if recorded_version != crate::msg::MESSAGE_VERSION.to_string() {
        return Err(format!(
            "{}: recorded with message version {recorded_version:?}, this walkgen speaks {}",
            path.display(),
            crate::msg::MESSAGE_VERSION
        ));
    }
    let files_dir = match &options.out {
        Some(out) => out.join("recorded-files"),
        None => std::env::temp_dir().join(format!("walkgen-replay-{}", std::process::id())),
    };
    let (config_path, robot_path) = materialize(&rec, &files_dir)?;
    let built = if meta(&rec, "source") == "sim" {
        build_sim(&rec, &config_path, &robot_path)
    } else {
        build_daemon(&rec, &config_path, &robot_path)
    };
    if options.out.is_none() {
        let _ = std::fs::remove_dir_all(&files_dir);
    }
    let (robot, mut core, mut solver) = built?;

    let from = options.from_tick.unwrap_or(0);
    let to = options.to_tick.unwrap_or(u64::MAX);
    let dumped: Rc<RefCell<Vec<SolvedQp>>> = Rc::new(RefCell::new(Vec::new()));
    let current_tick = Rc::new(std::cell::Cell::new(0u64));
    let (keep, tick_seen) = (dumped.clone(), current_tick.clone());
    let target = options.dump_qp;
    let mut observer = move |qp: SolvedQp| {
        if Some(tick_seen.get()) == target {
            keep.borrow_mut().push(qp);
        }
    };
    let mut observed;
    let solver: &mut dyn QpSolver = if target.is_some() {
        observed = ObservedSolver::new(solver.as_mut(), &mut observer);
        &mut observed
    } else {
        solver.as_mut()
    };

    let mut out = ReplayOutcome {
        segments: rec.segments.clone(),
        ticks: 0,
        compared: 0,
        inputs: 0,
        mismatch: None,
        window: None,
        steps: 0,
        solve_us: PercentilesUs::default(),
        qp_dump: None,
        written: Vec::new(),
    };
    let mut recorder = Recorder::new(&robot, core.controller_kind());
    let mut solve_us = Vec::new();
    // An empty recorded verdict was not seen (`walkgen sim` offers inside the tick).
    let verdict = |tick: u64, what: &str, seq: u64, recorded: &str, replayed: String| {
        (!recorded.is_empty() && recorded != replayed).then(|| Mismatch {
            tick,
            what: format!("{what} seq {seq}: verdict recorded {recorded}, replayed {replayed}"),
        })
    };
    let steps_before = |core: &DaemonCore| core.counters().steps;
    let mut steps_at_from = None;
    for event in &rec.events {
        let mismatch = match event {
            Event::Command(i) => {
                out.inputs += 1;
                if i.tick >= from {
                    recorder.on_command(&i.msg);
                }
                let v = core.offer_command(i.publisher, &i.msg, i.now_ns);
                verdict(i.tick, "command", i.msg.seq, &i.verdict, format!("{v:?}"))
            }
            Event::State(i) => {
                out.inputs += 1;
                let v = core.offer_state(i.publisher, &i.msg, i.tick, i.now_ns);
                verdict(i.tick, "com_state", i.msg.seq, &i.verdict, format!("{v:?}"))
            }
            Event::Plan(i) => {
                out.inputs += 1;
                let v = core.offer_plan(i.publisher, &i.msg, i.now_ns);
                verdict(
                    i.tick,
                    "footstep_plan",
                    i.msg.seq,
                    &i.verdict,
                    format!("{v:?}"),
                )
            }
            Event::Goal(i) => {
                out.inputs += 1;
                let v = core.offer_goal(i.publisher, &i.msg, i.now_ns);
                verdict(i.tick, "goal", i.msg.seq, &i.verdict, format!("{v:?}"))
            }
            Event::StopRequested { .. } => {
                core.request_stop();
                None
            }
            Event::Tick {
                tick,
                now_ns,
                reference: recorded,
            } => {
                if *tick > to {
                    break;
                }
                if *tick >= from && steps_at_from.is_none() {
                    steps_at_from = Some(steps_before(&core));
                }
                current_tick.set(*tick);
                core.tick(*tick, *now_ns, &TickInputs::default(), solver);
                core.after_publish();
                out.ticks += 1;
                let mut replayed = *core.reference();
                replayed.seq = recorded.seq;
                replayed.solve_us = recorded.solve_us;
                if *tick >= from {
                    out.compared += 1;
                    out.window = Some([out.window.map_or(*tick, |w| w[0]), *tick]);
                    recorder.on_reference(&replayed);
                    if recorded.solve_us > 0.0 {
                        solve_us.push(recorded.solve_us);
                    }
                    first_difference(recorded, &replayed).map(|what| Mismatch { tick: *tick, what })
                } else {
                    None
                }
            }
        };
        if mismatch.is_some() {
            out.mismatch = mismatch;
            break;
        }
    }
    out.steps = core.counters().steps - steps_at_from.unwrap_or(core.counters().steps);
    out.solve_us = PercentilesUs::of(&solve_us);

    if let Some(t) = target {
        let qps = dumped.borrow();
        if qps.is_empty() {
            return Err(format!(
                "--dump-qp {t}: no QP was solved at tick {t} (the daemon replans at every MPC \
                 sample unless `daemon.replan_every_tick`; the run has {} ticks)",
                out.ticks
            ));
        }
        let dir = options
            .out
            .clone()
            .unwrap_or_else(|| path.parent().unwrap_or(Path::new(".")).to_path_buf());
        let file = dir.join(format!("qp-tick-{t}.json"));
        let body = json!({
            "tick": t,
            "qps": qps
                .iter()
                .enumerate()
                .map(|(i, q)| crate::sim::qp_export::solved_json(i, q))
                .collect::<Vec<_>>(),
        });
        std::fs::create_dir_all(&dir)
            .and_then(|()| std::fs::write(&file, body.to_string() + "\n"))
            .map_err(|e| format!("{}: cannot write: {e}", file.display()))?;
        out.qp_dump = Some(file);
    }
    if let Some(dir) = &options.out {
        let written =
            crate::sim::output::write_run(dir, (&recorder.rows, &recorder.footsteps, &[]), &out)
                .map_err(|e| e.to_string())?;
        out.written.extend(written);
        #[cfg(feature = "plots")]
        if recorder.rows.len() > 1 {
            let plots = crate::sim::plot::write_plots(
                dir,
                &crate::sim::plot::PlotInput {
                    rows: &recorder.rows,
                    footsteps: &recorder.footsteps,
                    planned: &[],
                    horizon_means: &[],
                    sole: robot.sole,
                    title: &format!("{} (replay)", path.display()),
                },
            )
            .map_err(|e| e.to_string())?;
            out.written.extend(plots);
        }
    }
    Ok(out)
}
