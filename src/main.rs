//! The `walkgen` command line. `walkgen sim` runs a scenario offline and writes CSV files, a
//! JSON summary and plots; `daemon`, `fake-robot`, `teleop` and `demo` are the processes of a
//! live system over iceoryx2. Each subcommand is a thin edge over the library.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use std::time::Duration;

use clap::{Parser, Subcommand};

use walkgen::config::WalkgenConfig;
use walkgen::controller::TrunkVelocity;
use walkgen::daemon::{DaemonExit, Feedback};
use walkgen::footstep_plan::PlanFrame;
use walkgen::geometry::Pose2;
use walkgen::ipc::Ipc;
use walkgen::teleop::keys::KeyStep;

use walkgen::fake_robot::{PlantBody, WholeBody};
use walkgen::qp::{QpSolver, SolverKind};
use walkgen::robot::{ModelKind, RobotFile};
use walkgen::sim::identify::identify_scenario;
use walkgen::sim::output::{write_joints, write_run};
#[cfg(feature = "plots")]
use walkgen::sim::plot::{PlotInput, write_plots};
use walkgen::sim::push_response;
use walkgen::sim::qp_export::QpExport;
use walkgen::sim::qp_log::{ObservedSolver, SolvedQp};
use walkgen::sim::summary::{Summary, TrackerSummary};
use walkgen::sim::{Scenario, TrackerSetup, run};

/// The QP solver on the command line (`--solver`), as [`SolverKind`] in the files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum SolverArg {
    /// The warm-started dual active-set solver, falling back to Clarabel for a QP it cannot
    /// solve (iteration cap, infeasibility, a Hessian it cannot factor).
    ActiveSet,
    /// Clarabel alone.
    Clarabel,
}

/// The simulated robot of `walkgen sim` (`--plant`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PlantArg {
    /// The controller's own model: the CoM integrates the planned jerk exactly.
    Ideal,
    /// The daemon's core on the fake robot's realistic plant.
    Tracker,
    /// The tracker plant with the multi-body robot of the URDF as its body.
    Multibody,
}

/// The controller of `walkgen sim` (`--controller`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
enum ControllerArg {
    /// The LMPC of chapter 2 (the velocity commands of the scenario).
    #[default]
    Lmpc,
    /// The 3D NMPC of chapter 4 on the footsteps and terrain of the scenario's `[nmpc]` and
    /// `[[terrain]]` (a 3D point-mass plant; the LMPC's keys are not used).
    Nmpc,
}

/// The LMPC's CoP model on the command line (`--model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ModelArg {
    /// The point mass of chapter 2 (2.39).
    PointMass,
    /// The three-point-mass model of Appendix C (3.28)-(3.44).
    ThreeMass,
}

impl From<ModelArg> for ModelKind {
    fn from(arg: ModelArg) -> Self {
        match arg {
            ModelArg::PointMass => ModelKind::PointMass,
            ModelArg::ThreeMass => ModelKind::ThreeMass,
        }
    }
}

/// The daemon's state feedback on the command line (`--feedback`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum FeedbackArg {
    /// From the robot's estimate.
    Measured,
    /// From the plan (open loop).
    Model,
}

impl From<FeedbackArg> for Feedback {
    fn from(arg: FeedbackArg) -> Self {
        match arg {
            FeedbackArg::Measured => Feedback::Measured,
            FeedbackArg::Model => Feedback::Model,
        }
    }
}

impl From<SolverArg> for SolverKind {
    fn from(arg: SolverArg) -> Self {
        match arg {
            SolverArg::ActiveSet => Self::ActiveSet,
            SolverArg::Clarabel => Self::Clarabel,
        }
    }
}

/// walkgen: a real-time walking pattern generator (Herdt 2012, linear MPC).
#[derive(Parser)]
#[command(name = "walkgen", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a scenario offline (simulated clock, no IPC) and writes trajectory.csv,
    /// footsteps.csv, summary.json and plots into --out.
    Sim {
        /// Scenario file (TOML).
        #[arg(long)]
        scenario: PathBuf,
        /// Robot file (TOML); overrides the scenario's `robot`.
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Output directory (created if needed).
        #[arg(long)]
        out: PathBuf,
        /// QP solver; overrides the scenario's `solver`.
        #[arg(long, value_enum)]
        solver: Option<SolverArg>,
        /// Replan at every 5 ms tick (true) or at every 100 ms sample (false); overrides the
        /// scenario's `replan_every_tick`.
        #[arg(long, value_name = "BOOL")]
        replan_every_tick: Option<bool>,
        /// The simulated robot: `ideal` (the controller's own model, the thesis'
        /// simulations), `tracker` (the daemon's core on the fake robot's realistic plant,
        /// with the scenario's `[plant]` keys) or `multibody` (the tracker plant with the
        /// multi-body robot as its body: `[plant] body = "multibody"`). Default: `tracker` if
        /// the scenario has a `[plant]` table, else `ideal`.
        #[arg(long, value_enum)]
        plant: Option<PlantArg>,
        /// With the tracker plant: the daemon's state feedback; overrides the scenario's
        /// `feedback`.
        #[arg(long, value_enum)]
        feedback: Option<FeedbackArg>,
        /// Writes every QP of the run, with our solution, its active set, multipliers and KKT
        /// certificate, into DIR/qps.jsonl (created if needed; docs/formats.md, "QP export").
        /// The solve times then include the export's.
        #[arg(long, value_name = "DIR")]
        export_qps: Option<PathBuf>,
        /// With the tracker plant: records the daemon core's ticks into this MCAP file, as
        /// `walkgen daemon --record` does (`walkgen replay` checks it).
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
        /// The LMPC's CoP model; overrides the robot file's `[model] kind` (its masses, or the
        /// URDF defaults, are kept).
        #[arg(long, value_enum)]
        model: Option<ModelArg>,
        /// The controller: `lmpc` (chapter 2, default) or `nmpc` (chapter 4: trajectory.csv
        /// with com_z and the contact forces, the com_height and force_sum figures).
        #[arg(long, value_enum, default_value_t)]
        controller: ControllerArg,
    },
    /// Fits the three-point-mass model's masses to the CoP the multi-body robot realizes on a
    /// scenario (thesis (3.29)-(3.32)): prints the masses, the RMS CoP error of the point mass
    /// and of the three masses before and after, and the robot-file `[model]` snippet (also
    /// written to DIR/identified.toml with --out).
    Identify {
        /// Scenario file (TOML); it must walk.
        #[arg(long)]
        scenario: PathBuf,
        /// Robot file (TOML); overrides the scenario's `robot`.
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Output directory for identified.toml (created if needed).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// The pattern generator: a 5 ms loop reading `cmd_vel` and `com_state`, publishing
    /// `reference` every tick and `status` at 10 Hz. SIGINT/SIGTERM: stop walking, then exit.
    Daemon {
        #[command(flatten)]
        common: Common,
        /// QP solver; overrides `daemon.solver`.
        #[arg(long, value_enum)]
        solver: Option<SolverArg>,
        /// Writes a JSON report (counters, lateness, tick and solve times) at exit.
        #[arg(long, value_name = "FILE")]
        report: Option<PathBuf>,
        /// Fault injection (tests only): QP solves FROM..FROM+COUNT-1, counted from 0, fail
        /// with KIND (`infeasible`, default, `iteration-limit` or `numerical`).
        #[arg(long, value_name = "FROM:COUNT[:KIND]")]
        fail_qp_solves: Option<walkgen::daemon::fault_injection::QpFaults>,
        /// Records every tick (inputs with their verdicts, reference, QP statistics, status)
        /// into this MCAP file, rotated into FILE-stem.001.mcap, ... by `[record]`'s limits;
        /// overrides `record.path`.
        #[arg(long, value_name = "FILE.mcap")]
        record: Option<PathBuf>,
    },
    /// Replays a recording (`walkgen daemon --record`): runs its inputs through the daemon's
    /// core with its configuration and robot, and checks every reference bit for bit; names
    /// the first tick and field that differ (exit status 1). With --out, writes the files of
    /// `sim` from the replayed references.
    Replay {
        /// The recording's first segment.
        file: PathBuf,
        /// Writes trajectory.csv, footsteps.csv, summary.json and plots here.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Compares and writes from this tick (the core still runs from tick 0).
        #[arg(long, value_name = "N")]
        from_tick: Option<u64>,
        /// Stops after this tick.
        #[arg(long, value_name = "N")]
        to_tick: Option<u64>,
        /// Writes the QP of this tick (matrices, solution, active set, multipliers) to
        /// qp-tick-TICK.json in --out (or beside the recording).
        #[arg(long, value_name = "TICK")]
        dump_qp: Option<u64>,
    },
    /// A stand-in for HRP-2 and its whole-body tracker: tracks each reference with its own
    /// LIPM, applies pushes from `push`, publishes a noisy `com_state`, counts violations.
    FakeRobot {
        #[command(flatten)]
        common: Common,
        /// Writes a JSON report (violations, fallen, latency) at exit.
        #[arg(long, value_name = "FILE")]
        report: Option<PathBuf>,
    },
    /// Publishes velocity commands on `cmd_vel`: from the keyboard (default), a fixed
    /// `--vx/--vy/--wz`, or a scenario replayed on the wall clock (its pushes go to `push`,
    /// its plans and goals to `footstep_plan` and `goal`); or sends a plan file (`--plan`) or
    /// a goal (`--goal`) and waits until the daemon stands with nothing in force.
    Teleop {
        #[command(flatten)]
        common: Common,
        /// Forward speed, m/s (fixed command).
        #[arg(long, allow_negative_numbers = true)]
        vx: Option<f64>,
        /// Lateral speed, m/s (fixed command).
        #[arg(long, allow_negative_numbers = true)]
        vy: Option<f64>,
        /// Yaw rate, rad/s (fixed command).
        #[arg(long, allow_negative_numbers = true)]
        wz: Option<f64>,
        /// How long to publish a fixed command, or to wait for a plan or goal to be walked, s
        /// (default: until SIGINT/SIGTERM, or until the daemon stands).
        #[arg(long)]
        duration_s: Option<f64>,
        /// Replays this scenario file (commands, pushes, plans and goals) from now.
        #[arg(long, conflicts_with_all = ["vx", "vy", "wz"])]
        scenario: Option<PathBuf>,
        /// Sends the `[[plan]]` entries of this TOML file, each at its `t_s` after the start,
        /// then prints the daemon's progress until it stands with no plan in force.
        #[arg(long, value_name = "FILE", conflicts_with_all = ["vx", "vy", "wz", "scenario", "goal"])]
        plan: Option<PathBuf>,
        /// Sends one goal stance (midpoint between the feet and their yaw; m, m, rad), world
        /// frame unless --relative, then waits as --plan does.
        #[arg(long, num_args = 3, value_names = ["X", "Y", "YAW"], allow_negative_numbers = true,
              conflicts_with_all = ["vx", "vy", "wz", "scenario"])]
        goal: Option<Vec<f64>>,
        /// The --goal is relative to the stance between the feet when the daemon takes it.
        #[arg(long, requires = "goal")]
        relative: bool,
    },
    /// A live view in a browser: serves one page over HTTP and streams the walk (feet,
    /// previewed footsteps, support polygon, CoM and CoP paths, speed against the command,
    /// status) over a WebSocket at 25 Hz, from the iceoryx2 topics. Read-only.
    View {
        #[command(flatten)]
        common: Common,
        /// Address to listen on; localhost only unless told otherwise.
        #[arg(long, value_name = "ADDR", default_value = walkgen::view::DEFAULT_LISTEN)]
        listen: std::net::SocketAddr,
    },
    /// Runs the daemon, the fake robot and a scripted teleop as separate processes on an
    /// isolated iceoryx2 domain, records what the tracker side received, and writes the same
    /// files as `sim` plus IPC figures into --out.
    Demo {
        /// Configuration file.
        #[arg(long, default_value = "config/walkgen.toml")]
        config: PathBuf,
        /// Scenario to replay.
        #[arg(long, default_value = "scenarios/thesis-2.3.1.toml")]
        scenario: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
    },
    /// Robot-file tools.
    Robot {
        #[command(subcommand)]
        command: RobotCommand,
    },
    /// The efficiency study of thesis 3.4: runs the forward walks of a grid file (speeds,
    /// height profiles, schemes) through the multi-body plant in parallel, and writes
    /// DIR/sweep.csv (one row per run, in grid order), DIR/sweep_minima.csv (each scheme's
    /// minima over the profiles per speed) and Figs. 3.4 and 3.5.
    Sweep {
        /// Grid file (TOML; docs/formats.md, "Sweep grid").
        #[arg(long)]
        grid: PathBuf,
        /// Output directory (created if needed).
        #[arg(long)]
        out: PathBuf,
        /// Runs at a time (threads); default: the cores available.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        jobs: Option<u16>,
    },
}

/// `walkgen robot ...`.
#[derive(Subcommand)]
enum RobotCommand {
    /// Generates the CoM reachability polyhedra (thesis 3.3) of the robot file's URDF and prints
    /// its `[reachability]` table; --write stores it in the robot file.
    Polyhedra {
        /// Robot file (TOML).
        #[arg(long, default_value = "robots/hrp2.toml")]
        robot: PathBuf,
        /// Write the table into the robot file (replacing the generated one).
        #[arg(long)]
        write: bool,
        /// Write Fig. 3.2 (a sagittal cut of the left sole's polyhedron over its samples) into
        /// this directory.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Least knee flexion of a comfortable configuration, rad.
        #[arg(long)]
        knee_min_rad: Option<f64>,
        /// Most knee flexion, rad.
        #[arg(long)]
        knee_max_rad: Option<f64>,
        /// Distance kept from every leg joint limit, rad.
        #[arg(long)]
        joint_margin_rad: Option<f64>,
        /// Lowest CoM height above the sole, m.
        #[arg(long)]
        min_com_height_m: Option<f64>,
        /// Spacing of the sampled hip positions, m.
        #[arg(long)]
        grid_step_m: Option<f64>,
    },
}

/// Options every live process takes.
#[derive(clap::Args)]
struct Common {
    /// Configuration file.
    #[arg(long, default_value = "config/walkgen.toml")]
    config: PathBuf,
    /// iceoryx2 domain; overrides `ipc.domain`.
    #[arg(long)]
    domain: Option<String>,
    /// iceoryx2 root path; overrides `ipc.root_path`.
    #[arg(long, value_name = "DIR")]
    ipc_root: Option<PathBuf>,
}

impl Common {
    fn load(&self) -> Result<WalkgenConfig, String> {
        let mut config = WalkgenConfig::load(&self.config).map_err(|e| e.to_string())?;
        if let Some(d) = &self.domain {
            config.ipc.domain = d.clone();
        }
        if let Some(r) = &self.ipc_root {
            config.ipc.root_path = Some(r.clone());
        }
        config
            .validate()
            .map_err(|m| format!("{}: {m}", self.config.display()))?;
        Ok(config)
    }
}

fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour only on a terminal: a redirected stderr (the demo's logs) gets plain text.
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

fn daemon(
    common: &Common,
    solver: Option<SolverArg>,
    report: Option<&Path>,
    qp_faults: Option<walkgen::daemon::fault_injection::QpFaults>,
    record: Option<PathBuf>,
) -> Result<(), String> {
    let mut config = common.load()?;
    if let Some(kind) = solver {
        config.daemon.solver = kind.into();
    }
    let record =
        record
            .or_else(|| config.record.path.clone())
            .map(|path| walkgen::daemon::RecordRequest {
                path,
                config_path: common.config.clone(),
            });
    match walkgen::daemon::run(&config, report, qp_faults, record.as_ref())? {
        DaemonExit::Stopped => Ok(()),
        DaemonExit::StopTimedOut => {
            Err("the robot did not stop within daemon.stop_timeout_s".into())
        }
        DaemonExit::RobotFallen => Err("the robot has fallen: there was no walk to stop".into()),
    }
}

fn replay(file: &Path, options: &walkgen::record::replay::ReplayOptions) -> Result<(), String> {
    let outcome = walkgen::record::replay::replay(file, options)?;
    for path in &outcome.written {
        println!("  wrote {}", path.display());
    }
    if let Some(path) = &outcome.qp_dump {
        println!("  wrote {}", path.display());
    }
    match &outcome.mismatch {
        None => {
            println!(
                "replay: {} ticks, {} references compared, {} inputs: bit-identical",
                outcome.ticks, outcome.compared, outcome.inputs
            );
            Ok(())
        }
        Some(m) => Err(format!("replay differs from the recording at {m}")),
    }
}

/// What `walkgen teleop` sends.
struct TeleopArgs<'a> {
    fixed: [Option<f64>; 3],
    duration_s: Option<f64>,
    scenario: Option<&'a Path>,
    plan: Option<&'a Path>,
    goal: Option<(Pose2, PlanFrame)>,
}

fn teleop(common: &Common, args: TeleopArgs) -> Result<(), String> {
    let TeleopArgs {
        fixed,
        duration_s,
        scenario,
        plan,
        goal,
    } = args;
    let config = common.load()?;
    // Read the files before joining, so that a bad one fails without touching iceoryx2.
    let plans = plan
        .map(walkgen::teleop::plans::PlanFile::load)
        .transpose()
        .map_err(|e| e.to_string())?;
    if let Some((g, _)) = goal
        && ![g.position_m.x, g.position_m.y, g.yaw_rad]
            .iter()
            .all(|v| v.is_finite())
    {
        return Err("--goal X Y YAW must be finite numbers".into());
    }
    walkgen::daemon::signals::install().map_err(|e| e.to_string())?;
    let ipc = Ipc::join(&config.ipc, "walkgen-teleop").map_err(|e| e.to_string())?;
    if let Some(path) = scenario {
        let s = Scenario::load(path).map_err(|e| e.to_string())?;
        return walkgen::teleop::run_scenario(&ipc, &s);
    }
    let duration = match duration_s {
        Some(d) if d.is_finite() && d > 0.0 => Some(Duration::from_secs_f64(d)),
        Some(d) => {
            return Err(format!(
                "--duration-s must be a positive number of seconds, got {d}"
            ));
        }
        None => None,
    };
    if let Some(plans) = plans {
        return walkgen::teleop::plans::run_plans(&ipc, &plans, duration);
    }
    if let Some((g, frame)) = goal {
        return walkgen::teleop::plans::run_goal(&ipc, g, frame, duration);
    }
    if fixed.iter().any(Option::is_some) {
        let command = TrunkVelocity {
            vx_m_s: fixed[0].unwrap_or(0.0),
            vy_m_s: fixed[1].unwrap_or(0.0),
            wz_rad_s: fixed[2].unwrap_or(0.0),
        };
        if [command.vx_m_s, command.vy_m_s, command.wz_rad_s]
            .iter()
            .any(|v| !v.is_finite())
        {
            return Err("--vx, --vy and --wz must be finite numbers".into());
        }
        return walkgen::teleop::run_fixed(&ipc, command, duration).map_err(|e| e.to_string());
    }
    walkgen::teleop::run_keyboard(&ipc, &KeyStep::default())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logging();
    let outcome = match cli.command {
        Command::Daemon {
            common,
            solver,
            report,
            fail_qp_solves,
            record,
        } => daemon(&common, solver, report.as_deref(), fail_qp_solves, record),
        Command::Replay {
            file,
            out,
            from_tick,
            to_tick,
            dump_qp,
        } => replay(
            &file,
            &walkgen::record::replay::ReplayOptions {
                out,
                from_tick,
                to_tick,
                dump_qp,
            },
        ),
        Command::FakeRobot { common, report } => common.load().and_then(|config| {
            walkgen::fake_robot::process::run(&config, report.as_deref()).map(|_| ())
        }),
        Command::Teleop {
            common,
            vx,
            vy,
            wz,
            duration_s,
            scenario,
            plan,
            goal,
            relative,
        } => teleop(
            &common,
            TeleopArgs {
                fixed: [vx, vy, wz],
                duration_s,
                scenario: scenario.as_deref(),
                plan: plan.as_deref(),
                goal: goal.map(|g| {
                    let frame = if relative {
                        PlanFrame::Support
                    } else {
                        PlanFrame::World
                    };
                    (Pose2::new(g[0], g[1], g[2]), frame)
                }),
            },
        ),
        Command::View { common, listen } => common
            .load()
            .and_then(|config| walkgen::view::run(&config, listen).map_err(|e| e.to_string())),
        Command::Demo {
            config,
            scenario,
            out,
        } => walkgen::demo::run(&config, &scenario, &out),
        Command::Robot {
            command:
                RobotCommand::Polyhedra {
                    robot,
                    write,
                    plot,
                    knee_min_rad,
                    knee_max_rad,
                    joint_margin_rad,
                    min_com_height_m,
                    grid_step_m,
                },
        } => robot_polyhedra(
            &robot,
            write,
            plot.as_deref(),
            [
                knee_min_rad,
                knee_max_rad,
                joint_margin_rad,
                min_com_height_m,
                grid_step_m,
            ],
        ),
        Command::Sweep { grid, out, jobs } => sweep(
            &grid,
            &out,
            jobs.map_or_else(walkgen::sweep::default_jobs, usize::from),
        ),
        Command::Identify {
            scenario,
            robot,
            out,
        } => identify(&scenario, robot.as_deref(), out.as_deref()),
        Command::Sim {
            scenario,
            robot,
            out,
            solver,
            replan_every_tick,
            plant,
            feedback,
            export_qps,
            record,
            model,
            controller,
        } => {
            let overrides = SimOverrides {
                solver,
                replan_every_tick,
                plant,
                feedback,
                export_qps,
                record,
                model,
            };
            match controller {
                ControllerArg::Lmpc => sim(&scenario, robot.as_deref(), &out, overrides),
                // The NMPC walk has its own model, plant and solver: an LMPC option is a
                // mistake.
                ControllerArg::Nmpc => match overrides.first_given(robot.is_some()) {
                    Some(option) => Err(format!(
                        "{option} applies to --controller lmpc only; the NMPC walk takes its \
                         settings from the scenario's [nmpc] table"
                    )),
                    None => sim_nmpc(&scenario, &out),
                },
            }
        }
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("walkgen: error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// `walkgen sweep`: the grid's runs on `jobs` threads, progress on stderr, a line per
/// scheme and the files written on stdout.
fn sweep(grid: &Path, out: &Path, jobs: usize) -> Result<(), String> {
    let grid = walkgen::sweep::Grid::load(grid).map_err(|e| e.to_string())?;
    eprintln!(
        "sweep: {} runs ({} schemes x {} profiles x {} speeds) on {jobs} jobs",
        grid.len(),
        grid.schemes.len(),
        grid.profiles.len(),
        grid.speeds_m_s.len()
    );
    let printer = walkgen::sweep::ProgressPrinter::default();
    let started = Instant::now();
    let (results, written) = walkgen::sweep::sweep(&grid, out, jobs, &mut |p| printer.print(p))?;
    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(
        stdout,
        "{}: {} runs in {:.1} s on {jobs} jobs",
        grid.path.display(),
        results.len(),
        started.elapsed().as_secs_f64()
    );
    for (run, outcome) in &results {
        if let Err(e) = outcome {
            let _ = writeln!(
                stdout,
                "  {} / {} / {} m/s: not run: {e}",
                grid.schemes[run.scheme].name, grid.profiles[run.profile].name, run.speed_m_s
            );
        }
    }
    for path in written {
        let _ = writeln!(stdout, "  wrote {}", path.display());
    }
    #[cfg(not(feature = "plots"))]
    let _ = writeln!(stdout, "  {}", walkgen::sim::PLOTS_NOT_BUILT);
    Ok(())
}

/// `walkgen identify`: the report and the snippet to stdout, the snippet to
/// DIR/identified.toml.
fn identify(scenario: &Path, robot: Option<&Path>, out: Option<&Path>) -> Result<(), String> {
    let report = identify_scenario(scenario, robot).map_err(|e| e.to_string())?;
    let snippet = report.snippet();
    println!("{}\n{snippet}", report.text());
    if let Some(dir) = out {
        let path = dir.join("identified.toml");
        std::fs::create_dir_all(dir)
            .and_then(|()| std::fs::write(&path, &snippet))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// `walkgen sim --controller nmpc`: the NMPC walk of the scenario, its CSV files and figures.
fn sim_nmpc(scenario_path: &Path, out: &Path) -> Result<(), String> {
    let scenario = Scenario::load(scenario_path).map_err(|e| e.to_string())?;
    let walk = scenario
        .nmpc_walk()
        .map_err(|(key, reason)| format!("{}: key `{key}`: {reason}", scenario_path.display()))?;
    let run = walkgen::sim::nmpc::run(&walk, scenario.duration_s)
        .map_err(|e| format!("{}: the NMPC walk failed: {e}", scenario_path.display()))?;
    let written = walkgen::sim::nmpc::write_run(out, &run).map_err(|e| e.to_string())?;
    #[cfg(feature = "plots")]
    let written = {
        let plots = walkgen::sim::plot::write_nmpc_plots(
            out,
            &walkgen::sim::plot::NmpcPlotInput {
                rows: &run.rows,
                without_slip: run.without_slip.as_deref(),
                leg_length_m: walk.settings.leg_length_m,
                title: &scenario_path.display().to_string(),
            },
        )
        .map_err(|e| e.to_string())?;
        [written, plots].concat()
    };
    let peaks = |rows: &[walkgen::nmpc::WalkRow]| {
        walkgen::sim::nmpc::change_peaks(rows, &walk.sequence)
            .into_iter()
            .fold(f64::NAN, f64::max)
    };
    let last = run.rows.last().ok_or("the NMPC walk has no rows")?;
    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(
        stdout,
        "{}: nmpc, {} footsteps, final com_z {:.4} m (leg {:.4} m), peak force sum at the changes {:.1} N{}",
        scenario_path.display(),
        walk.sequence.feet.len(),
        last.state[2],
        (last.state.fixed_rows::<3>(0) - last.foot.center).norm(),
        peaks(&run.rows),
        run.without_slip
            .as_deref()
            .map(|p| format!(" ({:.1} N without SLIP)", peaks(p)))
            .unwrap_or_default()
    );
    for path in &written {
        let _ = writeln!(stdout, "  wrote {}", path.display());
    }
    #[cfg(not(feature = "plots"))]
    let _ = writeln!(stdout, "{}", walkgen::sim::PLOTS_NOT_BUILT);
    Ok(())
}

/// Command-line overrides of scenario keys.
struct SimOverrides {
    solver: Option<SolverArg>,
    replan_every_tick: Option<bool>,
    plant: Option<PlantArg>,
    feedback: Option<FeedbackArg>,
    /// `--export-qps`: the folder of `qps.jsonl`.
    export_qps: Option<PathBuf>,
    /// `--record`: the MCAP file.
    record: Option<PathBuf>,
    /// `--model`: the robot file's `[model] kind` overridden.
    model: Option<ModelArg>,
}

impl SimOverrides {
    /// The first LMPC option given, `--robot` first (`robot`: whether it was).
    fn first_given(&self, robot: bool) -> Option<&'static str> {
        [
            ("--robot", robot),
            ("--solver", self.solver.is_some()),
            ("--replan-every-tick", self.replan_every_tick.is_some()),
            ("--plant", self.plant.is_some()),
            ("--feedback", self.feedback.is_some()),
            ("--export-qps", self.export_qps.is_some()),
            ("--record", self.record.is_some()),
            ("--model", self.model.is_some()),
        ]
        .into_iter()
        .find_map(|(option, given)| given.then_some(option))
    }
}

fn sim(
    scenario_path: &Path,
    robot_cli: Option<&Path>,
    out: &Path,
    overrides: SimOverrides,
) -> Result<(), String> {
    let mut scenario = Scenario::load(scenario_path).map_err(|e| e.to_string())?;
    if let Some(kind) = overrides.solver {
        scenario.solver = kind.into();
    }
    if let Some(every) = overrides.replan_every_tick {
        scenario.replan_every_tick = every;
    }
    if let Some(feedback) = overrides.feedback {
        scenario.feedback = feedback.into();
    }
    let robot_path = scenario.robot_path(scenario_path, robot_cli);
    let mut robot_file = RobotFile::read(&robot_path).map_err(|e| e.to_string())?;
    if let Some(model) = overrides.model {
        robot_file.model.kind = model.into();
    }
    let robot = scenario
        .robot(scenario_path, robot_file)
        .map_err(|e| e.to_string())?;
    let mut solver = scenario.build_solver(&robot);
    let mut export = match &overrides.export_qps {
        Some(dir) => Some(QpExport::create(dir).map_err(|e| e.to_string())?),
        None => None,
    };
    let exporting = export.is_some();
    let mut observer = |solved: SolvedQp| {
        if let Some(e) = export.as_mut() {
            e.write(&solved);
        }
    };
    let mut observed;
    let solving: &mut dyn QpSolver = if exporting {
        observed = ObservedSolver::new(solver.as_mut(), &mut observer);
        &mut observed
    } else {
        solver.as_mut()
    };
    let started = Instant::now();
    let mut last_print = Instant::now();
    let interactive = std::io::stderr().is_terminal();
    let mut progress = |t_s: f64, total_s: f64| {
        // Print only on runs that take a while, at most every two seconds.
        if started.elapsed().as_secs_f64() > 2.0 && last_print.elapsed().as_secs_f64() > 2.0 {
            last_print = Instant::now();
            let line = format!(
                "sim: {t_s:.1} / {total_s:.1} s simulated ({:.0} %), {:.1} s elapsed",
                100.0 * t_s / total_s,
                started.elapsed().as_secs_f64()
            );
            if interactive {
                eprint!("\r{line}");
            } else {
                eprintln!("{line}");
            }
        }
    };
    let plant = overrides.plant.unwrap_or(if scenario.plant.is_some() {
        PlantArg::Tracker
    } else {
        PlantArg::Ideal
    });
    if plant == PlantArg::Ideal && overrides.feedback.is_some() {
        eprintln!(
            "walkgen: warning: --feedback applies to the tracker plant only (--plant tracker); the ideal plant replans from its own state"
        );
    }
    if plant == PlantArg::Ideal && overrides.record.is_some() {
        return Err(
            "--record needs the tracker plant (--plant tracker): the ideal plant does not run the daemon's core"
                .into(),
        );
    }
    let mut joints = None;
    let (result, tracker) = match plant {
        PlantArg::Ideal => (run(&scenario, &robot, solving, &mut progress), None),
        PlantArg::Tracker | PlantArg::Multibody => {
            let mut setup = TrackerSetup::of(&scenario, &robot)
                .map_err(|e| format!("{}: {e}", scenario_path.display()))?;
            if plant == PlantArg::Multibody {
                setup.plant.body = PlantBody::MultiBody;
            }
            let whole_body = WholeBody::for_settings(&setup.plant, &robot_path, &robot)
                .map_err(|e| e.to_string())?;
            let mut recording = match &overrides.record {
                Some(path) => Some(walkgen::record::sim::start(
                    path,
                    scenario_path,
                    &scenario,
                    &robot_path,
                    &robot,
                )?),
                None => None,
            };
            let mut observe = |seen: walkgen::sim::tracked::TickSeen| {
                if let Some((sink, _)) = &mut recording {
                    walkgen::record::sim::on_tick(sink, &seen);
                }
            };
            let tracked = walkgen::sim::tracked::run_tracked_observed(
                &scenario,
                &robot,
                &setup,
                whole_body,
                solving,
                &mut progress,
                &mut observe,
            );
            if let Some((_, handle)) = recording {
                let report = handle.finish();
                if let Some(e) = report.error {
                    return Err(e);
                }
                for path in &report.segments {
                    println!("  recorded {} ({} entries)", path.display(), report.entries);
                }
            }
            let figures = TrackerSummary::of(&tracked, &setup);
            joints = tracked.joints;
            (tracked.sim, Some(figures))
        }
    };
    if interactive && started.elapsed().as_secs_f64() > 2.0 {
        eprintln!();
    }
    let exported = export
        .map(QpExport::finish)
        .transpose()
        .map_err(|e| e.to_string())?;
    let mut summary = Summary::new(
        &scenario_path.display().to_string(),
        scenario.duration_s,
        solver.name(),
        &robot,
        &result,
    );
    // The push response compares the two replanning modes on the ideal plant.
    if !scenario.push.is_empty() && tracker.is_none() {
        summary.push_response = Some(push_response::measure(&scenario, &robot));
    }
    summary.tracker = tracker;
    let written = write_run(
        out,
        (&result.rows, &result.footsteps, &result.planned_footholds),
        &summary,
    )
    .map_err(|e| e.to_string())?;
    let written = match &joints {
        Some(joints) => {
            let files = write_joints(out, joints).map_err(|e| e.to_string())?;
            [written, files].concat()
        }
        None => written,
    };
    #[cfg(feature = "plots")]
    let written = {
        let plots = write_plots(
            out,
            &PlotInput {
                rows: &result.rows,
                footsteps: &result.footsteps,
                planned: &result.planned_footholds,
                horizon_means: &result.horizon_means,
                sole: robot.sole,
                title: &scenario_path.display().to_string(),
            },
        )
        .map_err(|e| e.to_string())?;
        [written, plots].concat()
    };
    // Write with `writeln!` so that a closed pipe (`| head`) is not a panic.
    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(
        stdout,
        "{}: {} steps, {} QP failures, {} fallbacks, min CoP margin {:.4} m, solve p50 {:.0} us / p99 {:.0} us / max {:.0} us ({}), final support {}",
        scenario_path.display(),
        summary.steps,
        summary.qp_failures,
        summary.fallbacks,
        walkgen::sim::summary::shown(summary.min_cop_margin_m, 4),
        summary.solve_us.p50,
        summary.solve_us.p99,
        summary.solve_us.max,
        summary.solver,
        summary.final_state.support
    );
    if let Some(relaxed) = summary.reachability_relaxed {
        let _ = writeln!(
            stdout,
            "  CoM reachability (3.8)-(3.9): {relaxed} replans made without its rows (their QP infeasible)"
        );
    }
    if let Some(t) = &summary.tracker {
        let _ = writeln!(
            stdout,
            "  tracker plant (CoP lag {} s, stabilizer {}), {} feedback, CoP lead {} s: {} CoP violations, {} unreachable steps, {} CoP saturations, tracking error RMS {:.4} m / max {:.4} m, {} guard faults",
            t.plant.cop_lag_s,
            if t.plant.stabilizer.enabled {
                "on"
            } else {
                "off"
            },
            t.feedback,
            t.tracker_cop_lag_s,
            t.cop_violations,
            t.unreachable_steps,
            t.cop_saturations,
            t.tracking_error.rms_m,
            t.tracking_error.max_m,
            t.guard_faults
        );
        if let Some(m) = &t.multibody {
            let _ = writeln!(
                stdout,
                "  multi-body body: {} unrealizable references{}, {} realized CoP violations (min margin {:.4} m), largest multi-body CoP gap {:.4} m",
                m.unrealizable_references,
                m.first_unrealizable
                    .as_ref()
                    .map(|f| format!(" (first at {f})"))
                    .unwrap_or_default(),
                m.realized_cop_violations,
                m.min_realized_cop_margin_m,
                m.max_gap_m
            );
        }
    }
    for path in written {
        let _ = writeln!(stdout, "  wrote {}", path.display());
    }
    if let Some((path, count)) = exported {
        let _ = writeln!(stdout, "  wrote {} ({count} QPs)", path.display());
    }
    #[cfg(not(feature = "plots"))]
    let _ = writeln!(stdout, "  {}", walkgen::sim::PLOTS_NOT_BUILT);
    let tracker_fall = summary.tracker.as_ref().and_then(|t| t.fall_reason);
    if let (Some(t_s), Some(reason)) = (summary.fell_at_s, tracker_fall) {
        eprintln!(
            "walkgen: warning: the robot fell at t = {t_s:.3} s ({reason}); the run stops there"
        );
    } else if let Some(t_s) = summary.fell_at_s {
        eprintln!(
            "walkgen: warning: the robot fell at t = {t_s:.3} s: its capture point left the one-step capture region (by {:.3} m), so no single step could stop it; the run stops there",
            -summary.min_capture_margin_m
        );
    }
    Ok(())
}

/// `walkgen robot polyhedra`: generates, prints and (with `write`) stores the table;
/// `overrides` are the comfort keys given on the command line, in [`ComfortSettings`] order.
fn robot_polyhedra(
    robot: &Path,
    write: bool,
    plot: Option<&Path>,
    overrides: [Option<f64>; 5],
) -> Result<(), String> {
    use walkgen::multibody::ComfortSettings;
    let command = std::iter::once("walkgen".to_string())
        .chain(std::env::args().skip(1))
        .map(|a| if a.contains(' ') { format!("'{a}'") } else { a })
        .collect::<Vec<_>>()
        .join(" ");
    let comfort = if overrides.iter().any(Option::is_some) {
        let base = walkgen::robot::RobotFile::read(robot)
            .map_err(|e| e.to_string())?
            .reachability
            .map(|r| r.comfort)
            .unwrap_or_default();
        let [knee_min, knee_max, margin, min_height, step] = overrides;
        Some(ComfortSettings {
            knee_min_rad: knee_min.unwrap_or(base.knee_min_rad),
            knee_max_rad: knee_max.unwrap_or(base.knee_max_rad),
            joint_margin_rad: margin.unwrap_or(base.joint_margin_rad),
            min_com_height_m: min_height.unwrap_or(base.min_com_height_m),
            grid_step_m: step.unwrap_or(base.grid_step_m),
        })
    } else {
        None
    };
    let generated = walkgen::polyhedra::generate(robot, comfort, &command)?;
    for (side, (report, faces)) in ["left", "right"].iter().zip(
        generated
            .reports
            .iter()
            .zip([&generated.table.left, &generated.table.right]),
    ) {
        eprintln!(
            "{side} sole: {} faces around {} comfortable configurations; {} check points inside, all reachable ({} outside the leg's reach cut off)",
            faces.len(),
            report.samples,
            report.checked_inside,
            report.cut
        );
    }
    print!("{}", walkgen::polyhedra::to_toml(&generated.table)?);
    if write {
        walkgen::polyhedra::write_into(robot, &generated.table)?;
        eprintln!("  wrote [reachability] into {}", robot.display());
    }
    if let Some(dir) = plot {
        #[cfg(feature = "plots")]
        for path in walkgen::polyhedra::write_plot(dir, &generated)? {
            eprintln!("  wrote {}", path.display());
        }
        #[cfg(not(feature = "plots"))]
        return Err(format!(
            "--plot {}: this walkgen was built without the `plots` feature",
            dir.display()
        ));
    }
    Ok(())
}
