//! What a sweep writes and prints: `sweep.csv`, one row per run in grid order (columns in
//! `docs/formats.md`, "sweep.csv"), and the progress line on stderr.

use std::fmt::Write as _;
use std::io::IsTerminal as _;

use super::grid::Grid;
use super::parallel::{Progress, RunOutcome};

/// The header of `sweep.csv`.
pub const CSV_HEADER: &str = "scheme,profile,double_support_height_m,single_support_height_m,\
redirection_speed_m_s,reference_speed_m_s,realized_speed_m_s,squared_torque_n2_m2_s,\
absolute_work_j,non_toe_squared_torque_n2_m2_s,peak_non_toe_torque_n_m,integrated_s,\
unrealizable_references,realized_cop_violations,min_realized_cop_margin_m,fell_at_s,qp_failures,\
reachability_relaxed,steps,touchdown_lead_com_m,touchdown_lead_cop_m,error,first_unrealizable";

/// The text of `sweep.csv` for `results` (in grid order). A run that could not start has its
/// figures empty and its reason in `error`; text fields are quoted.
pub fn csv(grid: &Grid, results: &[RunOutcome]) -> String {
    let mut s = String::with_capacity((results.len() + 1) * 256);
    s.push_str(CSV_HEADER);
    s.push('\n');
    for (run, outcome) in results {
        let profile = &grid.profiles[run.profile];
        let _ = write!(
            s,
            "{},{},{},{},{},{},",
            grid.schemes[run.scheme].name,
            profile.name,
            profile.double_support_height_m,
            profile.single_support_height_m,
            profile.redirection_speed_m_s,
            run.speed_m_s
        );
        match outcome {
            Ok(m) => {
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"\",{}",
                    m.realized_speed_m_s,
                    m.squared_torque_n2_m2_s,
                    m.absolute_work_j,
                    m.non_toe_squared_torque_n2_m2_s,
                    m.peak_non_toe_torque_n_m,
                    m.integrated_s,
                    m.unrealizable_references,
                    m.realized_cop_violations,
                    m.min_realized_cop_margin_m,
                    m.fell_at_s,
                    m.qp_failures,
                    m.reachability_relaxed,
                    m.steps,
                    m.touchdown_lead_com_m,
                    m.touchdown_lead_cop_m,
                    quoted(&m.first_unrealizable)
                );
            }
            Err(e) => {
                let _ = writeln!(s, ",,,,,,,,,,,,,,,{},\"\"", quoted(e));
            }
        }
    }
    s
}

/// `text` as a CSV field: in double quotes, its quotes doubled.
fn quoted(text: &str) -> String {
    format!("\"{}\"", text.replace('"', "\"\""))
}

/// Prints progress on stderr: a bar redrawn in place on a terminal, else one plain line per
/// finished run.
pub struct ProgressPrinter {
    terminal: bool,
}

impl Default for ProgressPrinter {
    fn default() -> Self {
        Self {
            terminal: std::io::stderr().is_terminal(),
        }
    }
}

impl ProgressPrinter {
    /// Prints `p`.
    pub fn print(&self, p: Progress) {
        let line = progress_line(&p);
        if self.terminal {
            const WIDTH: usize = 30;
            let filled = WIDTH * p.done / p.total.max(1);
            let bar = format!("{}{}", "#".repeat(filled), "-".repeat(WIDTH - filled));
            eprint!("\r[{bar}] {line}");
            if p.done == p.total {
                eprintln!();
            }
        } else {
            eprintln!("sweep: {line}");
        }
    }
}

/// `done / total runs, elapsed, ETA`.
pub fn progress_line(p: &Progress) -> String {
    let eta = p
        .eta()
        .map_or("-".to_string(), |d| format!("{:.0} s", d.as_secs_f64()));
    format!(
        "{} / {} runs, {:.0} s elapsed, ETA {eta}",
        p.done,
        p.total,
        p.elapsed.as_secs_f64()
    )
}
