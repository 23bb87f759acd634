//! Writes a run to disk: `trajectory.csv`, `footsteps.csv`, `plans.csv` and `summary.json`
//! (and on the multi-body plant `joints.csv` and `torques.csv`),
//! with the columns documented in `docs/formats.md`. Floats are written with Rust's shortest round-trip
//! formatting, so equal runs give byte-identical files (except the measured `solve_us`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::joints::JointTrajectory;
use super::record::{FootstepRecord, PlannedFootholdRecord, TrajectoryRow};
use crate::robot::Foot;

/// Header of `trajectory.csv`.
pub const TRAJECTORY_HEADER: &str = "t_s,com_x,com_y,com_z,com_vx,com_vy,com_vz,com_ax,com_ay,com_az,cop_x,cop_y,lf_x,lf_y,lf_z,lf_yaw,rf_x,rf_y,rf_z,rf_yaw,trunk_yaw,support,ref_vx,ref_vy,ref_wz,solve_us";

/// Header of `footsteps.csv`.
pub const FOOTSTEPS_HEADER: &str = "index,foot,t_touchdown_s,x,y,yaw";

/// Header of `plans.csv`.
pub const PLANS_HEADER: &str = "t_taken_s,source,step,foot,x,y,yaw";

/// A file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot write: {source}")]
pub struct OutputError {
    /// The file.
    pub path: PathBuf,
    /// The cause.
    pub source: std::io::Error,
}

fn write(path: PathBuf, text: &str) -> Result<PathBuf, OutputError> {
    std::fs::write(&path, text).map_err(|source| OutputError {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

/// The text of `trajectory.csv`.
pub fn trajectory_csv(rows: &[TrajectoryRow]) -> String {
    let mut s = String::with_capacity(rows.len() * 256);
    s.push_str(TRAJECTORY_HEADER);
    s.push('\n');
    for r in rows {
        let values = [
            r.t_s,
            r.com_m[0],
            r.com_m[1],
            r.com_m[2],
            r.com_vel_m_s[0],
            r.com_vel_m_s[1],
            r.com_vel_m_s[2],
            r.com_acc_m_s2[0],
            r.com_acc_m_s2[1],
            r.com_acc_m_s2[2],
            r.cop_m[0],
            r.cop_m[1],
            r.left.x_m,
            r.left.y_m,
            r.left.z_m,
            r.left.yaw_rad,
            r.right.x_m,
            r.right.y_m,
            r.right.z_m,
            r.right.yaw_rad,
            r.trunk_yaw_rad,
        ];
        for v in values {
            let _ = write!(s, "{v},");
        }
        let _ = write!(
            s,
            "{},{},{},{},",
            r.support.as_str(),
            r.command[0],
            r.command[1],
            r.command[2]
        );
        if let Some(us) = r.solve_us {
            let _ = write!(s, "{us:.1}");
        }
        s.push('\n');
    }
    s
}

/// The text of `footsteps.csv`.
pub fn footsteps_csv(steps: &[FootstepRecord]) -> String {
    let mut s = String::from(FOOTSTEPS_HEADER);
    s.push('\n');
    for f in steps {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            f.index,
            foot_name(f.foot),
            f.t_touchdown_s,
            f.x_m,
            f.y_m,
            f.yaw_rad
        );
    }
    s
}

/// The CSV spelling of a foot.
fn foot_name(foot: Foot) -> &'static str {
    match foot {
        Foot::Left => "LEFT",
        Foot::Right => "RIGHT",
    }
}

/// The text of `plans.csv`.
pub fn plans_csv(planned: &[PlannedFootholdRecord]) -> String {
    let mut s = String::from(PLANS_HEADER);
    s.push('\n');
    for p in planned {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            p.t_taken_s,
            p.source,
            p.step,
            foot_name(p.foot),
            p.x_m,
            p.y_m,
            p.yaw_rad
        );
    }
    s
}

/// Writes the CSV files and the summary into `dir` (created if needed).
pub fn write_run(
    dir: &Path,
    (rows, steps, planned): (
        &[TrajectoryRow],
        &[FootstepRecord],
        &[PlannedFootholdRecord],
    ),
    summary: &impl serde::Serialize,
) -> Result<Vec<PathBuf>, OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError {
        path: dir.to_path_buf(),
        source,
    })?;
    let json =
        serde_json::to_string_pretty(summary).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    Ok(vec![
        write(dir.join("trajectory.csv"), &trajectory_csv(rows))?,
        write(dir.join("footsteps.csv"), &footsteps_csv(steps))?,
        write(dir.join("plans.csv"), &plans_csv(planned))?,
        write(dir.join("summary.json"), &(json + "\n"))?,
    ])
}

/// Writes `joints.csv` and `torques.csv` of a multi-body run into `dir` (which exists).
pub fn write_joints(dir: &Path, joints: &JointTrajectory) -> Result<Vec<PathBuf>, OutputError> {
    Ok(vec![
        write(dir.join("joints.csv"), &joints.positions_csv())?,
        write(dir.join("torques.csv"), &joints.torques_csv())?,
    ])
}
