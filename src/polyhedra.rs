//! `walkgen robot polyhedra`: the robot file's `[reachability]` table, generated from its URDF
//! (the pure sampling and fit are [`walkgen_core::multibody::reachability`]; this module reads
//! the robot file, prints the table and, asked to, writes it into the file).
//!
//! The table is written last in the robot file, after a marker comment; a regeneration
//! replaces everything from the marker on. A `[reachability]` table without the marker (one
//! written by hand) is refused rather than overwritten.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::multibody::MultiBody;
use crate::multibody::reachability::{
    ComfortSettings, FitReport, comfortable_coms, fit_conservative,
};
use crate::robot::{Foot, ReachabilityFile, RobotFile};

/// The line the generated table starts after.
pub const MARKER: &str =
    "# CoM reachability polyhedra (thesis 3.3), generated: `walkgen robot polyhedra` rewrites";

/// Seed of the fit's check points (any fixed value: the table is reproducible).
const CHECK_SEED: u64 = 1;

/// A generated table and how each side's fit went.
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// The table.
    pub table: ReachabilityFile,
    /// The fits, `[left, right]`.
    pub reports: [FitReport; 2],
}

/// Samples and fits both soles' polyhedra of the robot file at `robot_path` with `comfort`
/// (default: the file's own `[reachability.comfort]`, else [`ComfortSettings::default`]);
/// `command` is recorded in the table.
pub fn generate(
    robot_path: &Path,
    comfort: Option<ComfortSettings>,
    command: &str,
) -> Result<Generated, String> {
    let file = RobotFile::read(robot_path).map_err(|e| e.to_string())?;
    let comfort = comfort
        .or(file.reachability.as_ref().map(|r| r.comfort))
        .unwrap_or_default();
    let (model, half_sitting) = MultiBody::of_robot_file(&file).map_err(|e| e.to_string())?;
    let side = |foot: Foot| {
        let samples = comfortable_coms(&model, &half_sitting, foot, &comfort)
            .map_err(|e| format!("{}: {e}", robot_path.display()))?;
        fit_conservative(&model, &half_sitting, foot, &samples, CHECK_SEED)
            .map_err(|e| format!("{}: {e}", robot_path.display()))
    };
    let (left, left_report) = side(Foot::Left)?;
    let (right, right_report) = side(Foot::Right)?;
    Ok(Generated {
        table: ReachabilityFile {
            command: command.to_string(),
            comfort,
            left: left.rows(),
            right: right.rows(),
        },
        reports: [left_report, right_report],
    })
}

/// The table as robot-file TOML, the marker first.
pub fn to_toml(table: &ReachabilityFile) -> Result<String, String> {
    #[derive(Serialize)]
    struct Wrapper<'a> {
        reachability: &'a ReachabilityFile,
    }
    let body = toml::to_string(&Wrapper {
        reachability: table,
    })
    .map_err(|e| format!("cannot write the [reachability] table: {e}"))?;
    let mut text = String::new();
    let _ = writeln!(text, "{MARKER}");
    let _ = writeln!(
        text,
        "# it from the URDF: every comfortable configuration inside, every point reachable."
    );
    text.push_str(&body);
    Ok(text)
}

/// `text` (a robot file) with its generated table replaced by, or appended with, `table_toml`.
pub fn with_table(text: &str, table_toml: &str) -> Result<String, String> {
    let kept = match text.find(MARKER) {
        Some(at) => &text[..at],
        None if text
            .lines()
            .any(|l| l.trim_start().starts_with("[reachability")) =>
        {
            return Err(
                "it has a [reachability] table that `walkgen robot polyhedra` did not write \
                 (no marker line): remove the table, then generate it"
                    .to_string(),
            );
        }
        None => text,
    };
    let mut out = kept.trim_end().to_string();
    out.push_str("\n\n");
    out.push_str(table_toml);
    Ok(out)
}

/// Writes `table` into the robot file at `robot_path` (see [`with_table`]), and checks that the
/// file reads back with the same table.
pub fn write_into(robot_path: &Path, table: &ReachabilityFile) -> Result<(), String> {
    let at = robot_path.display();
    let text = std::fs::read_to_string(robot_path).map_err(|e| format!("{at}: {e}"))?;
    let updated = with_table(&text, &to_toml(table)?).map_err(|e| format!("{at}: {e}"))?;
    std::fs::write(robot_path, updated).map_err(|e| format!("{at}: {e}"))?;
    let back = RobotFile::read(robot_path).map_err(|e| e.to_string())?;
    if back.reachability.as_ref() != Some(table) {
        return Err(format!(
            "{at}: the table written does not read back as written"
        ));
    }
    Ok(())
}
