//! The `walkgen` command line: `walkgen sim` runs a scenario offline and writes CSV files, a
//! JSON summary and plots.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};

use walkgen::qp::SolverKind;
use walkgen::robot::Robot;
use walkgen::sim::output::write_run;
use walkgen::sim::plot::{PlotInput, write_plots};
use walkgen::sim::push_response;
use walkgen::sim::summary::Summary;
use walkgen::sim::{Scenario, run};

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
        solver: Option<SolverKind>,
        /// Replan at every 5 ms tick (true) or at every 100 ms sample (false); overrides the
        /// scenario's `replan_every_tick`.
        #[arg(long, value_name = "BOOL")]
        replan_every_tick: Option<bool>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Sim {
            scenario,
            robot,
            out,
            solver,
            replan_every_tick,
        } => sim(
            &scenario,
            robot.as_deref(),
            &out,
            SimOverrides {
                solver,
                replan_every_tick,
            },
        ),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("walkgen: error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Command-line overrides of scenario keys.
struct SimOverrides {
    solver: Option<SolverKind>,
    replan_every_tick: Option<bool>,
}

fn sim(
    scenario_path: &Path,
    robot_cli: Option<&Path>,
    out: &Path,
    overrides: SimOverrides,
) -> Result<(), String> {
    let mut scenario = Scenario::load(scenario_path).map_err(|e| e.to_string())?;
    if let Some(kind) = overrides.solver {
        scenario.solver = kind;
    }
    if let Some(every) = overrides.replan_every_tick {
        scenario.replan_every_tick = every;
    }
    let robot_path = scenario.robot_path(scenario_path, robot_cli);
    let robot = Robot::load(&robot_path).map_err(|e| e.to_string())?;
    let mut solver = scenario.build_solver(&robot);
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
    let result = run(&scenario, &robot, solver.as_mut(), &mut progress);
    if interactive && started.elapsed().as_secs_f64() > 2.0 {
        eprintln!();
    }
    let mut summary = Summary::new(
        &scenario_path.display().to_string(),
        scenario.duration_s,
        solver.name(),
        &robot,
        &result,
    );
    if !scenario.push.is_empty() {
        summary.push_response = Some(push_response::measure(&scenario, &robot));
    }
    let mut written =
        write_run(out, &result.rows, &result.footsteps, &summary).map_err(|e| e.to_string())?;
    let plots = write_plots(
        out,
        &PlotInput {
            rows: &result.rows,
            footsteps: &result.footsteps,
            horizon_means: &result.horizon_means,
            sole: robot.sole,
            title: &scenario_path.display().to_string(),
        },
    )
    .map_err(|e| e.to_string())?;
    written.extend(plots);
    // Write with `writeln!` so that a closed pipe (`| head`) is not a panic.
    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(
        stdout,
        "{}: {} steps, {} QP failures, {} fallbacks, min CoP margin {:.4} m, solve p50 {:.0} us / p99 {:.0} us / max {:.0} us ({}), final support {}",
        scenario_path.display(),
        summary.steps,
        summary.qp_failures,
        summary.fallbacks,
        summary.min_cop_margin_m,
        summary.solve_us.p50,
        summary.solve_us.p99,
        summary.solve_us.max,
        summary.solver,
        summary.final_state.support
    );
    for path in written {
        let _ = writeln!(stdout, "  wrote {}", path.display());
    }
    Ok(())
}
