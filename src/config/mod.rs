//! The walkgen configuration file (`config/walkgen.toml`): one file per robot installation,
//! read by `walkgen daemon`, `walkgen fake-robot`, `walkgen teleop` and `walkgen demo`. Every
//! section has defaults, unknown keys are rejected, and [`WalkgenConfig::validate`] names the
//! offending key. The keys are documented in `config/walkgen.toml` itself and in the README (its configuration table).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::daemon::{ControllerKind, DaemonSettings};
use crate::fake_robot::{FakeRobotSettings, PlantBody};
use crate::ipc::IpcSettings;
use crate::nmpc::{NmpcError, NmpcSettings};
use crate::qp::SolverKind;
use crate::record::RecordSettings;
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
    /// `[nmpc]`: the NMPC of `daemon.controller = "nmpc"` (ignored by the LMPC).
    #[serde(default)]
    pub nmpc: NmpcSettings,
    /// `[rt]`: real-time setup of the daemon's loop.
    #[serde(default)]
    pub rt: RtSettings,
    /// `[fake_robot]`.
    #[serde(default)]
    pub fake_robot: FakeRobotSettings,
    /// `[fake_robot_rt]`: real-time setup of the fake robot's loop, the keys of `[rt]` (a
    /// tracker runs in a real-time thread); absent, the fake robot stays SCHED_OTHER and sets
    /// nothing up.
    #[serde(default)]
    pub fake_robot_rt: Option<RtSettings>,
    /// `[record]`: the daemon's MCAP recording (`walkgen daemon --record FILE`).
    #[serde(default)]
    pub record: RecordSettings,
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
            nmpc: NmpcSettings::default(),
            rt: RtSettings::default(),
            fake_robot: FakeRobotSettings::default(),
            fake_robot_rt: None,
            record: RecordSettings::default(),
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
        self.daemon.validate()?;
        self.record.validate()?;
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
        if let Some(rt) = &self.fake_robot_rt {
            rt.validate_in("fake_robot_rt").map_err(|e| e.to_string())?;
        }
        self.fake_robot
            .validate()
            .map_err(|e| format!("key `fake_robot.{}`: {}", e.key(), e.reason()))?;
        self.nmpc.validate().map_err(|e| match e {
            NmpcError::InvalidSetting { key, reason } => format!("key `nmpc.{key}`: {reason}"),
            other => format!("key `nmpc`: {other}"),
        })?;
        if self.daemon.controller == ControllerKind::Nmpc {
            self.validate_nmpc_options()?;
        }
        Ok(())
    }

    /// With `daemon.controller = "nmpc"`: refuses, by name, the options only the LMPC has.
    fn validate_nmpc_options(&self) -> Result<(), String> {
        let refuse = |key: &str, reason: &str| {
            Err(format!(
                "key `{key}`: {reason}, which daemon.controller = \"nmpc\" does not support"
            ))
        };
        let d = &self.daemon;
        if d.solver != SolverKind::ActiveSet {
            return refuse(
                "daemon.solver",
                "the NMPC solves its box QPs with the active-set solver only; \"clarabel\" is the LMPC's",
            );
        }
        if !d.replan_every_tick {
            return refuse(
                "daemon.replan_every_tick",
                "false is the LMPC's replanning at its samples; the NMPC runs its real-time iteration once per nmpc.sampling_period_s, its model giving the reference of every tick",
            );
        }
        if d.tracker_cop_lag_s != 0.0 {
            return refuse(
                "daemon.tracker_cop_lag_s",
                "the CoP lead is computed from the LMPC's piecewise-linear CoP",
            );
        }
        if self.fake_robot.body == PlantBody::MultiBody {
            return refuse(
                "fake_robot.body",
                "\"multibody\" holds the LMPC's CoM height and cannot follow a CoM height of the NMPC's leg length",
            );
        }
        Ok(())
    }
}
