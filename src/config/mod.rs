//! The walkgen configuration file (`config/walkgen.toml`): one file per robot installation,
//! read by `walkgen daemon`, `walkgen fake-robot`, `walkgen teleop` and `walkgen demo`. Every
//! section has defaults, unknown keys are rejected, and [`WalkgenConfig::validate`] names the
//! offending key. The keys are documented in `config/walkgen.toml` itself and in the README.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::daemon::Feedback;
use crate::fake_robot::{FakeRobotSettings, FakeRobotSettingsError};
use crate::ipc::IpcSettings;
use crate::qp::SolverKind;
use crate::rt::RtSettings;

/// A configuration error, naming the file and, when known, the key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not valid TOML or has an unknown key or a value of the wrong type.
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message (it names the key and the line).
        message: String,
    },
    /// A value is out of its range.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Names the dotted key and says what is wrong with its value.
        message: String,
    },
}

/// `[daemon]`: the pattern generator process.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DaemonSettings {
    /// Where the QP's initial state comes from: `"measured"` or `"model"`.
    pub feedback: Feedback,
    /// Replan at every 5 ms tick (true) or at every 100 ms MPC sample (false).
    pub replan_every_tick: bool,
    /// QP solver: `"active-set"` or `"clarabel"`.
    pub solver: SolverKind,
    /// Period of the `status` topic, ms.
    pub status_period_ms: u64,
    /// A measured CoM state older than this is not used; the QP starts from the plan's own
    /// state until a fresh one arrives (the robot side restarting, a lost sample), ms.
    pub state_stale_ms: u64,
    /// Upper bound on the graceful stop after SIGINT/SIGTERM, s; past it the daemon exits
    /// anyway (with status 1).
    pub stop_timeout_s: f64,
    /// Without a valid command for this long the robot is brought to a stop (it stands in
    /// double support); walking resumes with the next valid command, ms.
    pub command_timeout_ms: u64,
    /// With `feedback = "measured"`: without a valid CoM state for this long the robot is
    /// brought to a stop, ms. States are then taken whatever their distance to the model (it
    /// has drifted meanwhile) until a replan from one succeeds.
    pub state_timeout_ms: u64,
    /// A CoM state farther than this from the model's prediction (position, horizontal) is
    /// rejected, m.
    pub state_max_jump_m: f64,
    /// When every replan has failed for this long (the previous plan, shifted in time, is
    /// published meanwhile), the robot is brought to a stop; ms, below the horizon.
    pub qp_fault_stop_ms: u64,
}

impl Default for DaemonSettings {
    fn default() -> Self {
        Self {
            feedback: Feedback::Measured,
            replan_every_tick: true,
            solver: SolverKind::ActiveSet,
            status_period_ms: 100,
            state_stale_ms: 20,
            stop_timeout_s: 10.0,
            command_timeout_ms: 500,
            state_timeout_ms: 200,
            state_max_jump_m: 0.05,
            qp_fault_stop_ms: 200,
        }
    }
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkgenConfig {
    /// The robot file; a relative path is taken from the configuration file's directory.
    #[serde(default = "default_robot")]
    pub robot: PathBuf,
    /// `[ipc]`.
    #[serde(default)]
    pub ipc: IpcSettings,
    /// `[daemon]`.
    #[serde(default)]
    pub daemon: DaemonSettings,
    /// `[rt]`: real-time setup of the daemon's loop.
    #[serde(default)]
    pub rt: RtSettings,
    /// `[fake_robot]`.
    #[serde(default)]
    pub fake_robot: FakeRobotSettings,
}

fn default_robot() -> PathBuf {
    PathBuf::from("../robots/hrp2.toml")
}

impl Default for WalkgenConfig {
    fn default() -> Self {
        Self {
            robot: default_robot(),
            ipc: IpcSettings::default(),
            daemon: DaemonSettings::default(),
            rt: RtSettings::default(),
            fake_robot: FakeRobotSettings::default(),
        }
    }
}

impl WalkgenConfig {
    /// Reads and validates `path`; a relative `robot` becomes relative to `path`'s directory.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.into(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates `text` read from `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let mut config: Self = toml::from_str(text).map_err(|e| ConfigError::Toml {
            path: path.into(),
            message: e.to_string().trim_end().to_string(),
        })?;
        if config.robot.is_relative() {
            let dir = path.parent().unwrap_or(Path::new("."));
            config.robot = dir.join(&config.robot);
        }
        config.validate().map_err(|message| ConfigError::Invalid {
            path: path.into(),
            message,
        })?;
        Ok(config)
    }

    /// Checks every range; on failure says which dotted key is wrong and why.
    pub fn validate(&self) -> Result<(), String> {
        let invalid = |key: &str, reason: String| Err(format!("key `{key}`: {reason}"));
        let d = &self.daemon;
        if !(1..=10_000).contains(&d.status_period_ms) {
            return invalid(
                "daemon.status_period_ms",
                format!("must be in [1, 10000] ms, got {}", d.status_period_ms),
            );
        }
        if !(1..=10_000).contains(&d.state_stale_ms) {
            return invalid(
                "daemon.state_stale_ms",
                format!("must be in [1, 10000] ms, got {}", d.state_stale_ms),
            );
        }
        if !d.stop_timeout_s.is_finite() || !(1.0..=600.0).contains(&d.stop_timeout_s) {
            return invalid(
                "daemon.stop_timeout_s",
                format!(
                    "must be in [1, 600] s (a stop takes a few steps), got {}",
                    d.stop_timeout_s
                ),
            );
        }
        if !(10..=60_000).contains(&d.command_timeout_ms) {
            return invalid(
                "daemon.command_timeout_ms",
                format!("must be in [10, 60000] ms, got {}", d.command_timeout_ms),
            );
        }
        if d.state_timeout_ms < d.state_stale_ms || d.state_timeout_ms > 10_000 {
            return invalid(
                "daemon.state_timeout_ms",
                format!(
                    "must be in [daemon.state_stale_ms ({}), 10000] ms, got {}",
                    d.state_stale_ms, d.state_timeout_ms
                ),
            );
        }
        if !d.state_max_jump_m.is_finite() || !(0.001..=1.0).contains(&d.state_max_jump_m) {
            return invalid(
                "daemon.state_max_jump_m",
                format!("must be in [0.001, 1] m, got {}", d.state_max_jump_m),
            );
        }
        if !(5..=1_000).contains(&d.qp_fault_stop_ms) {
            return invalid(
                "daemon.qp_fault_stop_ms",
                format!(
                    "must be in [5, 1000] ms (less than the horizon), got {}",
                    d.qp_fault_stop_ms
                ),
            );
        }
        if self.ipc.domain.is_empty() || self.ipc.domain.contains('/') {
            return invalid(
                "ipc.domain",
                format!(
                    "must be a non-empty file-name prefix without '/', got {:?}",
                    self.ipc.domain
                ),
            );
        }
        if self.ipc.service_prefix.is_empty() {
            return invalid("ipc.service_prefix", "must not be empty".into());
        }
        self.rt.validate().map_err(|e| e.to_string())?;
        self.fake_robot.validate().map_err(|e| match e {
            FakeRobotSettingsError::NotFinite { key, value } => {
                format!("key `fake_robot.{key}`: must be finite, got {value}")
            }
            FakeRobotSettingsError::Negative { key, value } => {
                format!("key `fake_robot.{key}`: must be >= 0, got {value}")
            }
        })
    }
}
