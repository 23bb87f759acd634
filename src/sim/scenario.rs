//! The scenario format of `walkgen sim` (TOML, unknown keys rejected):
//!
//! ```toml
//! duration_s = 20.0
//! robot = "robots/hrp2.toml"      # optional
//! horizon_samples = 32            # optional: overrides the robot's N (2.40)
//! solver = "active-set"           # optional: "active-set" (default) or "clarabel"
//! replan_every_tick = true        # optional: replan at every 5 ms tick (true, the default) or
//!                                 # only at every 100 ms sample (false)
//! [weights]                       # optional overrides: velocity, jerk, cop_centering,
//!                                 # mean_velocity, standing_cop_centering
//! [[command]]                     # the command in force from t_s on (trunk frame)
//! t_s = 0.8
//! vx = 0.3                        # m/s
//! vy = 0.0                        # m/s
//! wz = 0.0                        # rad/s
//! [[push]]                        # instantaneous CoM velocity increment, world frame
//! t_s = 2.4
//! dvx = 0.0
//! dvy = 0.15
//! [[plan]]                        # a footstep plan taken at t_s (format: `crate::plan_spec`)
//! t_s = 6.0
//! footholds = [ { foot = "left", x = 1.2, y = 0.105 }, { foot = "right", x = 1.4, y = -0.1 } ]
//! [[goal]]                        # a stance to walk to and stand on, taken at t_s
//! t_s = 9.0
//! x = 2.0
//! y = 0.5
//! yaw = 0.5
//! feedback = "measured"           # optional, tracker plant only: the daemon's `feedback`,
//!                                 # "measured" (default) or "model"
//! tracker_cop_lag_s = 0.05        # optional, tracker plant only: the daemon's CoP lead
//!                                 # (`daemon.tracker_cop_lag_s`); default the plant's lag
//! state_velocity_filter = 0.9     # optional, tracker plant only: the estimator's filter the
//!                                 # daemon undoes (`daemon.state_velocity_filter`); default
//!                                 # the plant's `velocity_filter`
//! [vertical]                      # optional: the robot's CoM height profile (chapter 3)
//! double_support_height_m = 0.80  # overridden key by key (robot file `[vertical]`,
//! single_support_height_m = 0.85  # `walkgen_core::vertical`): c^z at the redirection
//! redirection_speed_m_s = 0.05    # instants, mid single support, and |c'^z| there
//! [constraints]                   # optional: the robot file's `[constraints]` key replaced
//! com_reachability = true         # (the CoM reachability polyhedra (3.8)-(3.9))
//! [plant]                         # optional: run on the tracker plant (`--plant tracker`),
//! cop_lag_s = 0.03                # the keys of the config's `[fake_robot]` on top of the
//! [plant.stabilizer]              # realistic HRP-2 tracker (`FakeRobotSettings::realistic`)
//! enabled = false
//! [nmpc]                          # optional: the walk of `--controller nmpc` (chapter 4),
//! steps = 10                      # footsteps given beforehand; every key optional
//! sqp_iterations = 2              # (`crate::sim::nmpc::NmpcTable`)
//! [[terrain]]                     # the ground height from footstep `from_step` (0-based) on
//! from_step = 2
//! height_m = 0.04
//! ```
//!
//! (In a file the top-level keys come before the first table.)
//!
//! A relative `robot` path is looked up from the working directory first, then from the
//! scenario file's directory and its parent. Commands must come in time order, and so must
//! plans and goals.
//!
//! Steering: a `[[command]]`, `[[plan]]` or `[[goal]]` entry replaces the one in force at its
//! time (the command's as sent with `COMMAND_OVERRIDE_PLAN`); at the same tick they apply in
//! that order. A plan or goal taken zeroes the velocity command until the next command entry
//! (a plan that ends with `continue` then stops after its footholds unless a command entry
//! comes); one refused changes nothing.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::controller::TrunkVelocity;
use crate::daemon::Feedback;
use crate::fake_robot::FakeRobotSettings;
use crate::geometry::Vec2;
use crate::plan_spec::{GoalSpec, PlanSpec, check_entry_time};
use crate::qp::{QpSolver, SolverKind};
use crate::robot::{CostWeights, ModelKind, Robot, RobotError, RobotFile};
use crate::sim::nmpc::{NmpcTable, NmpcWalk, TerrainEntry};
use crate::vertical::{VerticalFile, VerticalProfile};

/// Longest scenario accepted, seconds.
pub const MAX_DURATION_S: f64 = 3600.0;
/// Longest horizon accepted, samples.
pub const MAX_HORIZON_SAMPLES: usize = 64;
/// Largest commanded or pushed linear speed accepted in a scenario, m/s.
pub const MAX_SPEED_M_S: f64 = 2.0;
/// Largest commanded yaw rate accepted in a scenario, rad/s.
pub const MAX_YAW_RATE_RAD_S: f64 = std::f64::consts::PI;

/// Why a scenario file (or a plan file of `walkgen teleop --plan`, of the same format) was
/// refused.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not valid TOML for this format (syntax, unknown or missing key, wrong type).
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the key and the line).
        message: String,
    },
    /// The robot file, with this scenario's overrides, was refused.
    #[error("{path}: the robot with this scenario's overrides: {source}")]
    Robot {
        /// The scenario file.
        path: PathBuf,
        /// Why the robot was refused (it names the robot file and its key).
        source: Box<RobotError>,
    },
    /// A value is out of its domain.
    #[error("{path}: key `{key}`: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The offending key, e.g. `command[2].vx`.
        key: String,
        /// Why.
        reason: String,
    },
}

/// Partial overrides of the robot's cost weights.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightOverrides {
    /// Instantaneous velocity (2.26).
    pub velocity: Option<f64>,
    /// Jerk (2.27).
    pub jerk: Option<f64>,
    /// CoP centring (2.28).
    pub cop_centering: Option<f64>,
    /// Mean velocity (2.29).
    pub mean_velocity: Option<f64>,
    /// CoP centring while standing in double support.
    pub standing_cop_centering: Option<f64>,
}

impl WeightOverrides {
    /// `base` with the given overrides applied.
    pub fn apply(&self, base: CostWeights) -> CostWeights {
        CostWeights {
            velocity: self.velocity.unwrap_or(base.velocity),
            jerk: self.jerk.unwrap_or(base.jerk),
            cop_centering: self.cop_centering.unwrap_or(base.cop_centering),
            mean_velocity: self.mean_velocity.unwrap_or(base.mean_velocity),
            standing_cop_centering: self
                .standing_cop_centering
                .unwrap_or(base.standing_cop_centering),
        }
    }
}

/// Overrides of the robot file's `[constraints]` (the keys a scheme of `walkgen sweep`
/// changes).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintOverrides {
    /// `[constraints] com_reachability`: the CoM reachability polyhedra (3.8)-(3.9) on or off.
    pub com_reachability: Option<bool>,
}

/// A command change.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandEntry {
    /// Time from which it is in force, seconds.
    pub t_s: f64,
    /// Forward speed, m/s (trunk frame).
    #[serde(default)]
    pub vx: f64,
    /// Lateral speed, m/s (trunk frame).
    #[serde(default)]
    pub vy: f64,
    /// Yaw rate, rad/s.
    #[serde(default)]
    pub wz: f64,
}

/// A push.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushEntry {
    /// When, seconds.
    pub t_s: f64,
    /// CoM velocity increment along world x, m/s.
    #[serde(default)]
    pub dvx: f64,
    /// CoM velocity increment along world y, m/s.
    #[serde(default)]
    pub dvy: f64,
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Simulated duration, seconds.
    pub duration_s: f64,
    /// Robot file, if the scenario names one.
    #[serde(default)]
    pub robot: Option<PathBuf>,
    /// Horizon length N overriding the robot's (the mean-velocity term (2.29) needs four
    /// steps of preview, Section 2.3.2).
    #[serde(default)]
    pub horizon_samples: Option<usize>,
    /// QP solver.
    #[serde(default)]
    pub solver: SolverKind,
    /// Replan at every control tick from the current state (the first interval of the model
    /// shorter than T), instead of at every MPC sample only.
    #[serde(default = "default_replan_every_tick")]
    pub replan_every_tick: bool,
    /// Weight overrides.
    #[serde(default)]
    pub weights: WeightOverrides,
    /// Command changes in time order.
    #[serde(default)]
    pub command: Vec<CommandEntry>,
    /// Pushes.
    #[serde(default)]
    pub push: Vec<PushEntry>,
    /// Footstep plans, in time order.
    #[serde(default)]
    pub plan: Vec<PlanSpec>,
    /// Goal poses, in time order.
    #[serde(default)]
    pub goal: Vec<GoalSpec>,
    /// The daemon's state feedback, with the tracker plant.
    #[serde(default)]
    pub feedback: Feedback,
    /// The daemon's CoP lead (`daemon.tracker_cop_lag_s`), with the tracker plant, seconds;
    /// `None`: the plant's `cop_lag_s`.
    #[serde(default)]
    pub tracker_cop_lag_s: Option<f64>,
    /// The estimator's velocity filter the daemon undoes (`daemon.state_velocity_filter`),
    /// with the tracker plant; `None`: the plant's `velocity_filter`.
    #[serde(default)]
    pub state_velocity_filter: Option<f64>,
    /// The tracker plant's settings over [`FakeRobotSettings::realistic`] (the keys of the
    /// config's `[fake_robot]`); present, `walkgen sim` runs on the tracker plant.
    #[serde(default)]
    pub plant: Option<toml::Table>,
    /// The walk of `walkgen sim --controller nmpc` (chapter 4): its footsteps and settings.
    #[serde(default)]
    pub nmpc: Option<NmpcTable>,
    /// The ground height of the NMPC walk's footsteps, by footstep index.
    #[serde(default)]
    pub terrain: Vec<TerrainEntry>,
    /// Overrides of the robot's CoM height profile (chapter 3, `[vertical]` of the robot
    /// file), key by key.
    #[serde(default)]
    pub vertical: VerticalFile,
    /// Overrides of the robot file's `[constraints]`.
    #[serde(default)]
    pub constraints: ConstraintOverrides,
}

/// Longest CoP lead accepted, seconds (as `daemon.tracker_cop_lag_s`).
pub const MAX_TRACKER_COP_LAG_S: f64 = 0.2;
/// Largest velocity-filter weight the daemon undoes (as `daemon.state_velocity_filter`).
pub const MAX_STATE_VELOCITY_FILTER: f64 = 0.99;

/// Replanning every tick is the default: the warm-started active-set solver makes it cheap
/// (README, performance), and a push is answered at once.
fn default_replan_every_tick() -> bool {
    true
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates scenario text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Toml {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        scenario.validate(path)?;
        Ok(scenario)
    }

    /// The CoM height profile of a run of this scenario (read from `path`) on the robot of
    /// `robot_file` with the CoP model `kind`: the robot's `[vertical]` with this scenario's
    /// keys replacing its own, checked against the robot (the error names the scenario key).
    pub fn vertical_profile(
        &self,
        path: &Path,
        robot_file: &RobotFile,
        kind: ModelKind,
    ) -> Result<VerticalProfile, ScenarioError> {
        robot_file
            .vertical_profile_with(&self.vertical, kind)
            .map_err(|e| ScenarioError::Invalid {
                path: path.to_path_buf(),
                key: e.key,
                reason: e.reason,
            })
    }

    /// The robot of a run of this scenario (read from `path`) on `robot_file`: the file with
    /// this scenario's `[constraints]` keys in place of its own, resolved, with the height
    /// profile of [`Self::vertical_profile`].
    pub fn robot(&self, path: &Path, mut robot_file: RobotFile) -> Result<Robot, ScenarioError> {
        if let Some(on) = self.constraints.com_reachability {
            robot_file.constraints.com_reachability = on;
        }
        let mut robot = robot_file
            .resolve()
            .map_err(|source| ScenarioError::Robot {
                path: path.to_path_buf(),
                source: Box::new(source),
            })?;
        robot.vertical = self.vertical_profile(path, &robot_file, robot_file.model.kind)?;
        Ok(robot)
    }

    /// Checks every value; the error names the offending key.
    pub fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        let invalid = |key: String, reason: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            key,
            reason,
        };
        if !self.duration_s.is_finite()
            || self.duration_s <= 0.0
            || self.duration_s > MAX_DURATION_S
        {
            return Err(invalid(
                "duration_s".into(),
                format!(
                    "must be in (0, {MAX_DURATION_S}] s, got {}",
                    self.duration_s
                ),
            ));
        }
        if let Some(n) = self.horizon_samples
            && !(2..=MAX_HORIZON_SAMPLES).contains(&n)
        {
            return Err(invalid(
                "horizon_samples".into(),
                format!("must be in [2, {MAX_HORIZON_SAMPLES}], got {n}"),
            ));
        }
        let w = &self.weights;
        for (name, value) in [
            ("velocity", w.velocity),
            ("jerk", w.jerk),
            ("cop_centering", w.cop_centering),
            ("mean_velocity", w.mean_velocity),
            ("standing_cop_centering", w.standing_cop_centering),
        ] {
            if let Some(v) = value
                && (!v.is_finite() || v < 0.0)
            {
                return Err(invalid(
                    format!("weights.{name}"),
                    format!("must be a finite non-negative number, got {v}"),
                ));
            }
        }
        let mut previous_t = 0.0;
        for (i, c) in self.command.iter().enumerate() {
            check_time(c.t_s, self.duration_s, previous_t)
                .map_err(|r| invalid(format!("command[{i}].t_s"), r))?;
            previous_t = c.t_s;
            for (name, v, max) in [
                ("vx", c.vx, MAX_SPEED_M_S),
                ("vy", c.vy, MAX_SPEED_M_S),
                ("wz", c.wz, MAX_YAW_RATE_RAD_S),
            ] {
                check_magnitude(v, max).map_err(|r| invalid(format!("command[{i}].{name}"), r))?;
            }
        }
        if let Some(lag) = self.tracker_cop_lag_s
            && !(0.0..=MAX_TRACKER_COP_LAG_S).contains(&lag)
        {
            return Err(invalid(
                "tracker_cop_lag_s".into(),
                format!("must be in [0, {MAX_TRACKER_COP_LAG_S}] s, got {lag}"),
            ));
        }
        if let Some(a) = self.state_velocity_filter
            && !(0.0..MAX_STATE_VELOCITY_FILTER).contains(&a)
        {
            return Err(invalid(
                "state_velocity_filter".into(),
                format!("must be in [0, {MAX_STATE_VELOCITY_FILTER}), got {a}"),
            ));
        }
        self.plant_settings()
            .map_err(|(key, reason)| invalid(key, reason))?;
        self.validate_steering()
            .map_err(|(key, reason)| invalid(key, reason))?;
        if self.nmpc.is_some() || !self.terrain.is_empty() {
            self.nmpc_walk()
                .map_err(|(key, reason)| invalid(key, reason))?;
        }
        for (i, p) in self.push.iter().enumerate() {
            check_time(p.t_s, self.duration_s, 0.0)
                .map_err(|r| invalid(format!("push[{i}].t_s"), r))?;
            for (name, v) in [("dvx", p.dvx), ("dvy", p.dvy)] {
                check_magnitude(v, MAX_SPEED_M_S)
                    .map_err(|r| invalid(format!("push[{i}].{name}"), r))?;
            }
        }
        Ok(())
    }

    /// The tracker plant of this scenario: [`FakeRobotSettings::realistic`] with the keys of
    /// its `[plant]` table on top (nested tables merged key by key). An error names the key
    /// (`plant.…`) and says why.
    pub fn plant_settings(&self) -> Result<FakeRobotSettings, (String, String)> {
        let mut merged = toml::Table::try_from(FakeRobotSettings::realistic())
            .map_err(|e| ("plant".to_string(), e.to_string()))?;
        if let Some(table) = &self.plant {
            overlay(&mut merged, table);
        }
        let settings: FakeRobotSettings = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| ("plant".to_string(), e.message().to_string()))?;
        settings
            .validate()
            .map_err(|e| (format!("plant.{}", e.key()), e.reason()))?;
        Ok(settings)
    }

    /// The NMPC walk of the `[nmpc]` table (its defaults when absent) over the `[[terrain]]`;
    /// an error names the key.
    pub fn nmpc_walk(&self) -> Result<NmpcWalk, (String, String)> {
        NmpcWalk::of(&self.nmpc.unwrap_or_default(), &self.terrain)
    }

    /// Plans and goals: their form, and their times in order.
    fn validate_steering(&self) -> Result<(), (String, String)> {
        let mut previous_t = 0.0;
        for (i, p) in self.plan.iter().enumerate() {
            let key = format!("plan[{i}]");
            check_entry_time(&key, p.t_s, self.duration_s)?;
            in_order(&key, p.t_s, previous_t)?;
            previous_t = p.t_s;
            p.to_plan(&key)?;
        }
        previous_t = 0.0;
        for (i, g) in self.goal.iter().enumerate() {
            let key = format!("goal[{i}]");
            check_entry_time(&key, g.t_s, self.duration_s)?;
            in_order(&key, g.t_s, previous_t)?;
            previous_t = g.t_s;
            g.to_goal(&key)?;
        }
        Ok(())
    }

    /// The last command entry at `t_s` (zero before the first). A plan or goal taken since
    /// zeroes it for the robot (the runners keep track of that, as a refused one does not).
    pub fn command_at(&self, t_s: f64) -> TrunkVelocity {
        self.command
            .iter()
            .rev()
            .find(|c| c.t_s <= t_s + 1e-9)
            .map(|c| TrunkVelocity {
                vx_m_s: c.vx,
                vy_m_s: c.vy,
                wz_rad_s: c.wz,
            })
            .unwrap_or_default()
    }

    /// The steering entries taken at control tick `tick` of period `tick_s` (each at the tick
    /// nearest its time), in the order they apply: commands, plans, goals.
    pub fn steering_at(&self, tick: u64, tick_s: f64) -> impl Iterator<Item = Steering<'_>> {
        let at = move |t_s: f64| (t_s / tick_s).round() as u64 == tick;
        let commands = self
            .command
            .iter()
            .filter(move |c| at(c.t_s))
            .map(|_| Steering::Command);
        let plans = self.plan.iter().enumerate().filter(move |(_, p)| at(p.t_s));
        let goals = self.goal.iter().enumerate().filter(move |(_, g)| at(g.t_s));
        commands
            .chain(plans.map(|(i, p)| Steering::Plan(i, p)))
            .chain(goals.map(|(i, g)| Steering::Goal(i, g)))
    }

    /// The pushes applied at control tick `tick` of period `tick_s` (a push at `t_s` acts at
    /// the tick nearest to it).
    pub fn pushes_at(&self, tick: u64, tick_s: f64) -> Vec2 {
        self.push
            .iter()
            .filter(|p| (p.t_s / tick_s).round() as u64 == tick)
            .fold(Vec2::zeros(), |acc, p| acc + Vec2::new(p.dvx, p.dvy))
    }

    /// The scenario's solver, sized for the QPs of `robot` under this scenario's horizon.
    pub fn build_solver(&self, robot: &Robot) -> Box<dyn QpSolver> {
        let horizon = self.horizon_samples.unwrap_or(robot.timing.horizon_samples);
        let (variables, rows) = crate::lmpc::qp_size_bounds(robot, horizon);
        self.solver.build(variables, rows)
    }

    /// Resolves the robot file: `--robot` first, then the scenario's `robot`, then
    /// `robots/hrp2.toml`; relative paths are tried from the working directory, then from the
    /// scenario's directory and its parent.
    pub fn robot_path(&self, scenario_path: &Path, cli: Option<&Path>) -> PathBuf {
        let wanted = cli
            .map(Path::to_path_buf)
            .or_else(|| self.robot.clone())
            .unwrap_or_else(|| PathBuf::from("robots/hrp2.toml"));
        if wanted.is_absolute() || wanted.exists() || cli.is_some() {
            return wanted;
        }
        let dir = scenario_path.parent().unwrap_or(Path::new("."));
        [dir.join(&wanted), dir.join("..").join(&wanted)]
            .into_iter()
            .find(|p| p.exists())
            .unwrap_or(wanted)
    }
}

/// Writes the keys of `top` into `base`, merging tables that both have.
fn overlay(base: &mut toml::Table, top: &toml::Table) {
    for (key, value) in top {
        match (base.get_mut(key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
}

/// What a scenario steers with at a tick ([`Scenario::steering_at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Steering<'a> {
    /// A command entry: it replaces a plan or goal in force.
    Command,
    /// Plan entry `i`.
    Plan(usize, &'a PlanSpec),
    /// Goal entry `i`.
    Goal(usize, &'a GoalSpec),
}

fn in_order(key: &str, t_s: f64, not_before_s: f64) -> Result<(), (String, String)> {
    if t_s < not_before_s {
        return Err((
            format!("{key}.t_s"),
            format!("entries must be in time order: {t_s} s comes after {not_before_s} s"),
        ));
    }
    Ok(())
}

fn check_time(t_s: f64, duration_s: f64, not_before_s: f64) -> Result<(), String> {
    if !t_s.is_finite() || t_s < 0.0 || t_s > duration_s {
        return Err(format!(
            "must be in [0, duration_s = {duration_s}] s, got {t_s}"
        ));
    }
    if t_s < not_before_s {
        return Err(format!(
            "commands must be in time order: {t_s} s comes after {not_before_s} s"
        ));
    }
    Ok(())
}

fn check_magnitude(v: f64, max: f64) -> Result<(), String> {
    if !v.is_finite() {
        return Err(format!("must be finite, got {v}"));
    }
    if v.abs() > max {
        return Err(format!("magnitude {} exceeds the limit {max}", v.abs()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
duration_s = 4.0
[weights]
jerk = 1e-5
[[command]]
t_s = 0.8
vx = 0.3
[[command]]
t_s = 2.0
vy = -0.2
[[push]]
t_s = 2.4
dvy = 0.15
"#;

    #[test]
    fn parses_commands_pushes_and_weight_overrides() {
        let s = Scenario::parse(GOOD, Path::new("s.toml")).unwrap();
        assert_eq!(s.command_at(0.5), TrunkVelocity::default());
        assert_eq!(s.command_at(1.0).vx_m_s, 0.3);
        assert_eq!(s.command_at(3.0).vy_m_s, -0.2);
        assert_eq!(s.pushes_at(480, 0.005), Vec2::new(0.0, 0.15));
        let w = s.weights.apply(CostWeights::default());
        assert_eq!(w.jerk, 1e-5);
        assert_eq!(w.velocity, 1.0);
    }

    #[test]
    fn unknown_key_is_named() {
        let text = GOOD.replace("dvy = 0.15", "dvz = 0.15");
        let e = Scenario::parse(&text, Path::new("bad.toml")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("bad.toml") && msg.contains("dvz"), "{msg}");
    }

    #[test]
    fn solver_and_replanning_keys_parse_and_bad_values_are_named() {
        let s = Scenario::parse(GOOD, Path::new("s.toml")).unwrap();
        assert_eq!(s.solver, SolverKind::ActiveSet);
        assert!(s.replan_every_tick);
        let text = format!("solver = \"clarabel\"\nreplan_every_tick = false\n{GOOD}");
        let s = Scenario::parse(&text, Path::new("s.toml")).unwrap();
        assert_eq!(s.solver, SolverKind::Clarabel);
        assert!(!s.replan_every_tick);
        for (line, word) in [
            ("solver = \"qpoases\"", "qpoases"),
            ("replan_every_tick = 3", "boolean"),
        ] {
            let text = format!("{line}\n{GOOD}");
            let msg = Scenario::parse(&text, Path::new("x.toml"))
                .unwrap_err()
                .to_string();
            assert!(msg.contains("x.toml") && msg.contains(word), "{msg}");
        }
    }

    #[test]
    fn the_plant_table_overrides_the_realistic_tracker_key_by_key() {
        assert!(
            Scenario::parse(GOOD, Path::new("s.toml"))
                .unwrap()
                .plant
                .is_none()
        );
        let text = format!(
            "feedback = \"model\"\ntracker_cop_lag_s = 0.02\n{GOOD}[plant]\ncop_lag_s = 0.03\n[plant.stabilizer]\nintegral_time_s = 5.0\n"
        );
        let s = Scenario::parse(&text, Path::new("s.toml")).unwrap();
        assert_eq!(s.feedback, Feedback::Model);
        assert_eq!(s.tracker_cop_lag_s, Some(0.02));
        let p = s.plant_settings().unwrap();
        let r = FakeRobotSettings::realistic();
        assert_eq!(p.cop_lag_s, 0.03);
        assert_eq!(p.stabilizer.integral_time_s, 5.0);
        // The rest is the realistic tracker's, nested keys too.
        assert_eq!(p.stabilizer.poles, r.stabilizer.poles);
        assert_eq!(p.stabilizer.zmp_lag_rate_s, r.stabilizer.zmp_lag_rate_s);
        assert_eq!((p.velocity_filter, p.saturate_cop), (0.9, true));
        for (table, word) in [
            ("[plant]\ncop_lag_s = -0.1\n", "plant.cop_lag_s"),
            ("[plant]\ncop_lagg_s = 0.1\n", "cop_lagg_s"),
            (
                "[plant.stabilizer]\npoles = [1.0, -2.0, -3.0]\n",
                "plant.stabilizer",
            ),
        ] {
            let text = format!("{GOOD}{table}");
            let msg = Scenario::parse(&text, Path::new("x.toml"))
                .unwrap_err()
                .to_string();
            assert!(msg.contains("x.toml") && msg.contains(word), "{msg}");
        }
        for (line, key) in [
            ("tracker_cop_lag_s = 0.9", "tracker_cop_lag_s"),
            ("state_velocity_filter = 1.0", "state_velocity_filter"),
            ("feedback = \"estimated\"", "feedback"),
        ] {
            let text = format!("{line}\n{GOOD}");
            let msg = Scenario::parse(&text, Path::new("x.toml"))
                .unwrap_err()
                .to_string();
            assert!(msg.contains(key), "{msg}");
        }
    }

    #[test]
    fn bad_values_name_their_key() {
        for (from, to, key) in [
            ("vx = 0.3", "vx = nan", "command[0].vx"),
            ("vx = 0.3", "vx = 7.0", "command[0].vx"),
            ("duration_s = 4.0", "duration_s = -1.0", "duration_s"),
            ("t_s = 2.4", "t_s = 9.0", "push[0].t_s"),
            ("t_s = 2.0", "t_s = 0.1", "command[1].t_s"),
            ("jerk = 1e-5", "jerk = -1.0", "weights.jerk"),
            ("dvy = 0.15", "dvy = inf", "push[0].dvy"),
            (
                "duration_s = 4.0",
                "duration_s = 4.0\nhorizon_samples = 1",
                "horizon_samples",
            ),
        ] {
            let text = GOOD.replace(from, to);
            assert_ne!(text, GOOD, "{from} not in the scenario");
            let e = Scenario::parse(&text, Path::new("x.toml")).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(key) && msg.contains("x.toml"), "{key}: {msg}");
        }
    }
}
