//! The grid file of `walkgen sweep` (TOML, unknown keys rejected and named;
//! `docs/formats.md`, "Sweep grid"): the forward reference speeds, the CoM height profiles
//! of (3.16), the walk duration and the schemes. A scheme is fully described by its robot file
//! and its `[constraints]` overrides, so a new scheme (the toes' robot file) is one entry:
//!
//! ```toml
//! walk_duration_s = 10.0
//! speeds_m_s = [0.1, 0.2, 0.3]
//! [[scheme]]
//! name = "polyhedra"
//! robot = "../../robots/hrp2.toml"   # relative to this file's folder
//! constraints = { com_reachability = true }
//! [[profile]]
//! name = "low-ds"
//! double_support_height_m = 0.80
//! single_support_height_m = 0.85
//! redirection_speed_m_s = 0.05
//! ```
//!
//! Loading checks everything a run needs before any run starts: every scheme's robot file
//! with its overrides, and every profile against every scheme's robot; an error names the
//! grid file and the key (`scheme[1].robot`, `profile[0].single_support_height_m`).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::robot::{Robot, RobotFile};
use crate::sim::open_loop::with_step_reach;
use crate::sim::scenario::{CommandEntry, ConstraintOverrides, MAX_SPEED_M_S};
use crate::sim::{Scenario, ScenarioError};
use crate::vertical::VerticalFile;

/// Longest walk of a run accepted, seconds.
pub const MAX_WALK_DURATION_S: f64 = 600.0;
/// Longest `step_reach_m` of a scheme, metres (HRP-2's legs are 0.6 m long).
pub const MAX_STEP_REACH_M: f64 = 1.0;

/// Why a grid file was refused: the scenario file's errors (`Io`, `Toml`, and `Invalid`
/// naming the grid file and its key, e.g. `speeds_m_s[2]` or `scheme[0].robot`), as the
/// footstep-plan files of the teleop use them.
pub type GridError = ScenarioError;

/// A scheme: a robot file and the constraints changed on it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SchemeEntry {
    /// Its name in the CSV and the legends.
    pub name: String,
    /// The robot file, relative to the grid file's folder unless absolute.
    pub robot: PathBuf,
    /// The robot file's `[constraints]` keys replaced (as a scenario's `[constraints]`).
    #[serde(default)]
    pub constraints: ConstraintOverrides,
    /// How far a step may reach forward and backward, metres: the robot file's step polygon
    /// scaled in x to it ([`with_step_reach`]) and its `command_limits.max_forward_m_s`
    /// raised to what that reaches per step period, so that the legs, not the polygon and
    /// the command limit, bound the speed (thesis 3.4 walks to 0.8 m/s). `None`: the robot
    /// file's.
    #[serde(default)]
    pub step_reach_m: Option<f64>,
}

impl SchemeEntry {
    /// `file` with this scheme's step reach.
    fn reaching(&self, file: RobotFile) -> RobotFile {
        let Some(reach_m) = self.step_reach_m else {
            return file;
        };
        let mut reaching = with_step_reach(&file, reach_m);
        let step_period_s = file.timing.single_support_s + file.timing.double_support_s;
        reaching.command_limits.max_forward_m_s = reaching
            .command_limits
            .max_forward_m_s
            .max(reach_m / step_period_s);
        reaching
    }
}

/// A CoM height profile of (3.16), every key given.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileEntry {
    /// Its name in the CSV and the legends.
    pub name: String,
    /// Height at the redirection instants and while standing, metres.
    pub double_support_height_m: f64,
    /// Height mid single support, metres.
    pub single_support_height_m: f64,
    /// Vertical speed at the redirection instants, m/s.
    pub redirection_speed_m_s: f64,
}

impl ProfileEntry {
    /// The scenario `[vertical]` of this profile.
    pub fn vertical(&self) -> VerticalFile {
        VerticalFile {
            double_support_height_m: Some(self.double_support_height_m),
            single_support_height_m: Some(self.single_support_height_m),
            redirection_speed_m_s: Some(self.redirection_speed_m_s),
        }
    }
}

/// The grid as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    walk_duration_s: f64,
    speeds_m_s: Vec<f64>,
    scheme: Vec<SchemeEntry>,
    profile: Vec<ProfileEntry>,
}

/// One run of the grid: a scheme, a profile and a speed (indices into [`Grid`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSpec {
    /// Index of the scheme.
    pub scheme: usize,
    /// Index of the profile.
    pub profile: usize,
    /// The forward reference speed, m/s.
    pub speed_m_s: f64,
}

/// A validated grid, its robots resolved.
#[derive(Debug, Clone)]
pub struct Grid {
    /// The grid file.
    pub path: PathBuf,
    /// Walk duration of every run, seconds.
    pub walk_duration_s: f64,
    /// Forward reference speeds, m/s, increasing.
    pub speeds_m_s: Vec<f64>,
    /// The schemes.
    pub schemes: Vec<SchemeEntry>,
    /// The robot file of each scheme, resolved from the grid's folder.
    pub robot_paths: Vec<PathBuf>,
    /// The profiles.
    pub profiles: Vec<ProfileEntry>,
    /// The robot of each scheme under each profile: `robots[scheme][profile]`.
    robots: Vec<Vec<Robot>>,
}

impl Grid {
    /// Reads and validates a grid file.
    pub fn load(path: &Path) -> Result<Grid, GridError> {
        let text = std::fs::read_to_string(path).map_err(|source| GridError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates grid text; `path` names it in errors and relative robot files
    /// are found from its folder.
    pub fn parse(text: &str, path: &Path) -> Result<Grid, GridError> {
        let file: GridFile = toml::from_str(text).map_err(|e| GridError::Toml {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let invalid = |key: String, reason: String| GridError::Invalid {
            path: path.to_path_buf(),
            key,
            reason,
        };
        validate(&file).map_err(|(key, reason)| invalid(key, reason))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let robot_paths: Vec<PathBuf> = file.scheme.iter().map(|s| dir.join(&s.robot)).collect();
        let mut robots = Vec::with_capacity(file.scheme.len());
        for (i, (scheme, robot_path)) in file.scheme.iter().zip(&robot_paths).enumerate() {
            let robot_file = RobotFile::read(robot_path)
                .map(|file| scheme.reaching(file))
                .map_err(|e| invalid(format!("scheme[{i}].robot"), e.to_string()))?;
            let mut per_profile = Vec::with_capacity(file.profile.len());
            for (j, profile) in file.profile.iter().enumerate() {
                let scenario = forward_walk(
                    file.walk_duration_s,
                    file.speeds_m_s[0],
                    profile.vertical(),
                    scheme.constraints,
                );
                let robot = scenario
                    .robot(path, robot_file.clone())
                    .map_err(|e| match e {
                        ScenarioError::Invalid { key, reason, .. }
                            if key.starts_with("vertical") =>
                        {
                            let key = key.trim_start_matches("vertical").trim_start_matches('.');
                            let key = if key.is_empty() {
                                format!("profile[{j}]")
                            } else {
                                format!("profile[{j}].{key}")
                            };
                            invalid(key, format!("{reason} (on scheme `{}`)", scheme.name))
                        }
                        other => invalid(format!("scheme[{i}]"), other.to_string()),
                    })?;
                per_profile.push(robot);
            }
            robots.push(per_profile);
        }
        Ok(Grid {
            path: path.to_path_buf(),
            walk_duration_s: file.walk_duration_s,
            speeds_m_s: file.speeds_m_s,
            schemes: file.scheme,
            robot_paths,
            profiles: file.profile,
            robots,
        })
    }

    /// The runs in grid order: scheme after scheme, in each the profiles in order, in each
    /// the speeds in increasing order (the CSV's row order).
    pub fn runs(&self) -> Vec<RunSpec> {
        let mut runs = Vec::with_capacity(self.len());
        for scheme in 0..self.schemes.len() {
            for profile in 0..self.profiles.len() {
                for &speed_m_s in &self.speeds_m_s {
                    runs.push(RunSpec {
                        scheme,
                        profile,
                        speed_m_s,
                    });
                }
            }
        }
        runs
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.schemes.len() * self.profiles.len() * self.speeds_m_s.len()
    }

    /// Whether the grid has no run (never, once validated).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The scenario of `run`: a forward walk at its speed under its profile and its scheme's
    /// constraints.
    pub fn scenario(&self, run: &RunSpec) -> Scenario {
        forward_walk(
            self.walk_duration_s,
            run.speed_m_s,
            self.profiles[run.profile].vertical(),
            self.schemes[run.scheme].constraints,
        )
    }

    /// The robot of `run`: its scheme's robot file with the overrides and the profile.
    pub fn robot(&self, run: &RunSpec) -> &Robot {
        &self.robots[run.scheme][run.profile]
    }
}

/// The scenario of one run: from standing, the forward command `speed_m_s` from t = 0 (the
/// daemon ramps and clamps it as it does any command) for `duration_s`, under `vertical`
/// and `constraints`. Values come from a validated grid.
fn forward_walk(
    duration_s: f64,
    speed_m_s: f64,
    vertical: VerticalFile,
    constraints: ConstraintOverrides,
) -> Scenario {
    let mut table = toml::Table::new();
    table.insert("duration_s".into(), duration_s.into());
    let mut scenario: Scenario = table
        .try_into()
        .expect("a scenario needs only its duration");
    scenario.command.push(CommandEntry {
        t_s: 0.0,
        vx: speed_m_s,
        vy: 0.0,
        wz: 0.0,
    });
    scenario.vertical = vertical;
    scenario.constraints = constraints;
    scenario
}

/// The checks that need no robot file; the error names the key.
fn validate(file: &GridFile) -> Result<(), (String, String)> {
    let d = file.walk_duration_s;
    if !d.is_finite() || d <= 0.0 || d > MAX_WALK_DURATION_S {
        return Err((
            "walk_duration_s".into(),
            format!("must be in (0, {MAX_WALK_DURATION_S}] s, got {d}"),
        ));
    }
    if file.speeds_m_s.is_empty() {
        return Err(("speeds_m_s".into(), "needs at least one speed".into()));
    }
    for (i, &v) in file.speeds_m_s.iter().enumerate() {
        if !v.is_finite() || v <= 0.0 || v > MAX_SPEED_M_S {
            return Err((
                format!("speeds_m_s[{i}]"),
                format!("must be in (0, {MAX_SPEED_M_S}] m/s, got {v}"),
            ));
        }
        if i > 0 && v <= file.speeds_m_s[i - 1] {
            return Err((
                format!("speeds_m_s[{i}]"),
                format!(
                    "the speeds must increase: {v} after {}",
                    file.speeds_m_s[i - 1]
                ),
            ));
        }
    }
    check_names("scheme", file.scheme.iter().map(|s| s.name.as_str()))?;
    for (i, s) in file.scheme.iter().enumerate() {
        if let Some(r) = s.step_reach_m
            && !(r.is_finite() && r > 0.0 && r <= MAX_STEP_REACH_M)
        {
            return Err((
                format!("scheme[{i}].step_reach_m"),
                format!("must be in (0, {MAX_STEP_REACH_M}] m, got {r}"),
            ));
        }
    }
    check_names("profile", file.profile.iter().map(|p| p.name.as_str()))?;
    for (j, p) in file.profile.iter().enumerate() {
        for (key, v) in [
            ("double_support_height_m", p.double_support_height_m),
            ("single_support_height_m", p.single_support_height_m),
            ("redirection_speed_m_s", p.redirection_speed_m_s),
        ] {
            if !v.is_finite() {
                return Err((
                    format!("profile[{j}].{key}"),
                    format!("must be finite, got {v}"),
                ));
            }
        }
    }
    Ok(())
}

/// At least one entry of `table`, each name non-empty, unique and without a CSV separator.
fn check_names<'a>(
    table: &str,
    names: impl ExactSizeIterator<Item = &'a str>,
) -> Result<(), (String, String)> {
    if names.len() == 0 {
        return Err((
            table.into(),
            format!("needs at least one [[{table}]] entry"),
        ));
    }
    let mut seen: Vec<&str> = Vec::new();
    for (i, name) in names.enumerate() {
        let key = format!("{table}[{i}].name");
        if name.is_empty() || name.contains([',', '"', '\n', '\r']) {
            return Err((
                key,
                format!("must be non-empty, without commas, quotes or line breaks, got {name:?}"),
            ));
        }
        if seen.contains(&name) {
            return Err((key, format!("`{name}` is used twice")));
        }
        seen.push(name);
    }
    Ok(())
}
