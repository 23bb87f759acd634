//! `walkgen robot polyhedra`: the robot file's `[reachability]` table, generated from its URDF
//! (the pure sampling and fit are [`walkgen_core::multibody::reachability`]; this module reads
//! the robot file, prints the table and, asked to, writes it into the file).
//!
//! The table is written last in the robot file, after a marker comment; a regeneration
//! replaces everything from the marker on. A `[reachability]` table without the marker (one
//! written by hand) is refused rather than overwritten.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

use crate::multibody::reachability::{
    ComfortSettings, FitReport, comfortable_coms, fit_conservative,
};
use crate::multibody::{MultiBody, MultiBodyState};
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
    /// The left sole's comfortable CoMs (its frame, metres).
    pub left_samples: Vec<Vector3<f64>>,
    /// The half-sitting CoM in the left sole's frame, metres.
    pub left_half_sitting_m: Vector3<f64>,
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
            .map(|fit| (samples, fit))
            .map_err(|e| format!("{}: {e}", robot_path.display()))
    };
    let (left_samples, (left, left_report)) = side(Foot::Left)?;
    let (_, (right, right_report)) = side(Foot::Right)?;
    let mut state = MultiBodyState::new(&model);
    model.forward_kinematics(&Isometry3::identity(), &half_sitting, &mut state);
    let left_sole = model
        .leg(Foot::Left)
        .map(|leg| state.links[leg.sole_link].pose)
        .ok_or_else(|| format!("{}: the robot has no legs", robot_path.display()))?;
    let left_half_sitting_m = left_sole
        .inverse_transform_point(&model.com_m(&state).into())
        .coords;
    Ok(Generated {
        table: ReachabilityFile {
            command: command.to_string(),
            comfort,
            left: left.rows(),
            right: right.rows(),
        },
        reports: [left_report, right_report],
        left_samples,
        left_half_sitting_m,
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

/// Writes Fig. 3.2 for the left sole into `dir`: the cut of its polyhedron by the sagittal
/// plane through the half-sitting CoM, over the samples within half a grid step of it.
#[cfg(feature = "plots")]
pub fn write_plot(dir: &Path, generated: &Generated) -> Result<[std::path::PathBuf; 2], String> {
    use crate::sim::plot::{ReachabilityPlotInput, write_reachability_plot};
    let polyhedron = crate::multibody::ReachabilityPolyhedron::from_rows(&generated.table.left)
        .map_err(|e| format!("reachability.left: {e}"))?;
    let y = generated.left_half_sitting_m.y;
    let half_step = 0.5 * generated.table.comfort.grid_step_m;
    let samples: Vec<(f64, f64)> = generated
        .left_samples
        .iter()
        .filter(|s| (s.y - y).abs() <= half_step)
        .map(|s| (s.x, s.z))
        .collect();
    let cut: Vec<(f64, f64)> = polyhedron
        .sagittal_cut(y)
        .iter()
        .map(|v| (v[0], v[1]))
        .collect();
    let title = format!("left sole, y = {y:.3} m");
    let input = ReachabilityPlotInput {
        samples: &samples,
        cut: &cut,
        half_sitting: (
            generated.left_half_sitting_m.x,
            generated.left_half_sitting_m.z,
        ),
        title: &title,
    };
    write_reachability_plot(dir, &input).map_err(|e| e.to_string())
}
