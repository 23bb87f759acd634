//! The iceoryx2 edge: which services walkgen uses, how they are configured, and thin typed
//! ports over them. Each topic is a publish-subscribe service (history 1, so late joiners get
//! the newest sample at once; safe overflow, so a slow reader never blocks a writer) paired with
//! an event service of the same name that the writer notifies after each sample, so a reader
//! can sleep on a WaitSet instead of polling.
//!
//! Isolation: the iceoryx2 *domain* (its global prefix for shared-memory and file names) and
//! the root path separate one walkgen installation, demo or test from another; the
//! *service prefix* is the first part of every service name (`walkgen/cmd_vel`, ...).
//!
//! Sending and receiving allocate nothing and never block: the daemon calls them in its tick.

mod error;
mod ports;
pub mod root;

pub use error::IpcError;
pub use ports::{POLL_PERIOD, Receiver, Sender, Waking};

use std::path::PathBuf;

use iceoryx2::prelude::*;
use serde::Deserialize;

use crate::msg::{
    ComState, DaemonStatus, FootstepPlan, GoalPose, Push, RobotDescription, VelocityCommand,
    WalkingReference,
};

/// Where walkgen's services live.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IpcSettings {
    /// iceoryx2 domain: the prefix of every shared-memory and resource file. Processes talk to
    /// each other only within one domain. Default `iox2_`, the iceoryx2 default.
    pub domain: String,
    /// First part of every service name. Default `walkgen`.
    pub service_prefix: String,
    /// iceoryx2 root path for its static files; `None`: a directory of this user
    /// ([`root::default_root_path`]: `$RUNTIME_DIRECTORY/iceoryx2`, `$XDG_RUNTIME_DIR/walkgen`
    /// or `/tmp/walkgen-UID`). Created 0700 if missing; refused if another user owns it or
    /// others may write it.
    pub root_path: Option<PathBuf>,
}

impl Default for IpcSettings {
    fn default() -> Self {
        Self {
            domain: "iox2_".into(),
            service_prefix: "walkgen".into(),
            root_path: None,
        }
    }
}

impl IpcSettings {
    /// The root path in use: `root_path`, or the user's default ([`root::default_root_path`]).
    pub fn resolved_root_path(&self) -> PathBuf {
        self.root_path
            .clone()
            .unwrap_or_else(root::default_root_path)
    }
}

/// The topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topic {
    /// `cmd_vel`: [`VelocityCommand`], teleop → daemon.
    CmdVel,
    /// `com_state`: [`ComState`], robot → daemon.
    ComState,
    /// `reference`: [`WalkingReference`], daemon → tracker, every tick.
    Reference,
    /// `status`: [`DaemonStatus`], daemon → anyone, 10 Hz.
    Status,
    /// `push`: [`Push`], scripted disturbances for `walkgen fake-robot`.
    Push,
    /// `robot`: [`RobotDescription`], daemon → anyone, with every status.
    Robot,
    /// `footstep_plan`: [`FootstepPlan`], planner or teleop → daemon.
    FootstepPlan,
    /// `goal`: [`GoalPose`], planner or teleop → daemon.
    Goal,
}

/// Capacities of a topic's publish-subscribe service. Every process uses the same numbers, so
/// whichever creates the service, the others can open it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicCapacity {
    /// Samples a late subscriber receives at once.
    pub history: usize,
    /// Samples queued per subscriber before the oldest is dropped.
    pub buffer: usize,
    /// Publishers at a time.
    pub publishers: usize,
    /// Subscribers at a time.
    pub subscribers: usize,
}

impl Topic {
    /// The last part of the service name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::CmdVel => "cmd_vel",
            Topic::ComState => "com_state",
            Topic::Reference => "reference",
            Topic::Status => "status",
            Topic::Push => "push",
            Topic::Robot => "robot",
            Topic::FootstepPlan => "footstep_plan",
            Topic::Goal => "goal",
        }
    }

    /// Capacities: commands may come from several publishers (the newest wins) and arrive in
    /// bursts; states and references come from one process at a time (two during a restart);
    /// plans and goals come rarely, from a few planners, and the daemon reads every one.
    pub fn capacity(self) -> TopicCapacity {
        match self {
            Topic::CmdVel => TopicCapacity {
                history: 1,
                buffer: 16,
                publishers: 4,
                subscribers: 4,
            },
            Topic::FootstepPlan | Topic::Goal => TopicCapacity {
                history: 1,
                buffer: 8,
                publishers: 4,
                subscribers: 4,
            },
            Topic::Push => TopicCapacity {
                history: 0,
                buffer: 16,
                publishers: 4,
                subscribers: 4,
            },
            Topic::ComState => TopicCapacity {
                history: 1,
                buffer: 4,
                publishers: 2,
                subscribers: 4,
            },
            Topic::Reference | Topic::Status | Topic::Robot => TopicCapacity {
                history: 1,
                buffer: 4,
                publishers: 2,
                subscribers: 8,
            },
        }
    }
}

/// Maximum processes attached to one service.
const MAX_NODES: usize = 16;

/// A walkgen process's connection to iceoryx2.
pub struct Ipc {
    node: Node<ipc::Service>,
    settings: IpcSettings,
}

impl std::fmt::Debug for Ipc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ipc")
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl Ipc {
    /// Joins the domain of `settings` as a node named `node_name`. Signal handling stays with
    /// the process (iceoryx2 installs no handler). Resources of dead walkgen processes in the
    /// domain are removed first.
    pub fn join(settings: &IpcSettings, node_name: &str) -> Result<Self, IpcError> {
        let config = iceoryx_config(settings)?;
        root::prepare_root(&settings.resolved_root_path())?;
        root::check_domain_files(settings)?;
        let name = NodeName::new(node_name).map_err(|e| IpcError::Config {
            what: format!("node name {node_name:?}: {e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .config(&config)
            .create::<ipc::Service>()
            .map_err(|e| IpcError::Node {
                reason: format!("{e:?}"),
            })?;
        node.try_cleanup_dead_nodes();
        root::guard_domain_files(settings);
        Ok(Self {
            node,
            settings: settings.clone(),
        })
    }

    /// The full service name of `topic`.
    pub fn service_name(&self, topic: Topic) -> String {
        format!("{}/{}", self.settings.service_prefix, topic.name())
    }

    /// A sender on `topic` for payload `T` (the topic's message type).
    pub fn sender<T>(&self, topic: Topic) -> Result<Sender<T>, IpcError>
    where
        T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
    {
        ports::open_sender(&self.node, &self.service_name(topic), topic)
    }

    /// A receiver on `topic` for payload `T`.
    pub fn receiver<T>(&self, topic: Topic) -> Result<Receiver<T>, IpcError>
    where
        T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
    {
        ports::open_receiver(
            &self.node,
            &self.service_name(topic),
            topic,
            Waking::Notified,
        )
    }

    /// A receiver on `topic` that only polls ([`Waking::Polled`]: no listener, so the writers'
    /// notifications do not reach it).
    pub fn polled_receiver<T>(&self, topic: Topic) -> Result<Receiver<T>, IpcError>
    where
        T: std::fmt::Debug + ZeroCopySend + Copy + 'static,
    {
        ports::open_receiver(&self.node, &self.service_name(topic), topic, Waking::Polled)
    }

    /// Robot description sender.
    pub fn robot_sender(&self) -> Result<Sender<RobotDescription>, IpcError> {
        self.sender(Topic::Robot)
    }

    /// Robot description receiver.
    pub fn robot_receiver(&self) -> Result<Receiver<RobotDescription>, IpcError> {
        self.receiver(Topic::Robot)
    }

    /// Command sender.
    pub fn command_sender(&self) -> Result<Sender<VelocityCommand>, IpcError> {
        self.sender(Topic::CmdVel)
    }

    /// Command receiver.
    pub fn command_receiver(&self) -> Result<Receiver<VelocityCommand>, IpcError> {
        self.receiver(Topic::CmdVel)
    }

    /// State sender.
    pub fn state_sender(&self) -> Result<Sender<ComState>, IpcError> {
        self.sender(Topic::ComState)
    }

    /// State receiver.
    pub fn state_receiver(&self) -> Result<Receiver<ComState>, IpcError> {
        self.receiver(Topic::ComState)
    }

    /// Reference sender.
    pub fn reference_sender(&self) -> Result<Sender<WalkingReference>, IpcError> {
        self.sender(Topic::Reference)
    }

    /// Reference receiver.
    pub fn reference_receiver(&self) -> Result<Receiver<WalkingReference>, IpcError> {
        self.receiver(Topic::Reference)
    }

    /// Status sender.
    pub fn status_sender(&self) -> Result<Sender<DaemonStatus>, IpcError> {
        self.sender(Topic::Status)
    }

    /// Push sender.
    pub fn push_sender(&self) -> Result<Sender<Push>, IpcError> {
        self.sender(Topic::Push)
    }

    /// Push receiver, polled (the fake robot takes the pushes at its cycle, it never waits
    /// for one).
    pub fn push_receiver(&self) -> Result<Receiver<Push>, IpcError> {
        self.polled_receiver(Topic::Push)
    }

    /// Footstep plan sender.
    pub fn plan_sender(&self) -> Result<Sender<FootstepPlan>, IpcError> {
        self.sender(Topic::FootstepPlan)
    }

    /// Footstep plan receiver, polled (the daemon takes plans at its tick).
    pub fn plan_receiver(&self) -> Result<Receiver<FootstepPlan>, IpcError> {
        self.polled_receiver(Topic::FootstepPlan)
    }

    /// Goal sender.
    pub fn goal_sender(&self) -> Result<Sender<GoalPose>, IpcError> {
        self.sender(Topic::Goal)
    }

    /// Goal receiver, polled.
    pub fn goal_receiver(&self) -> Result<Receiver<GoalPose>, IpcError> {
        self.polled_receiver(Topic::Goal)
    }

    /// Status receiver.
    pub fn status_receiver(&self) -> Result<Receiver<DaemonStatus>, IpcError> {
        self.receiver(Topic::Status)
    }
}

/// The iceoryx2 configuration of `settings`: the built-in defaults (never a config file found
/// in the working directory) with the domain prefix and root path set.
pub fn iceoryx_config(settings: &IpcSettings) -> Result<Config, IpcError> {
    let mut config = Config::default();
    config.global.prefix =
        FileName::new(settings.domain.as_bytes()).map_err(|e| IpcError::Config {
            what: format!(
                "ipc.domain {:?} is not a valid file name: {e:?}",
                settings.domain
            ),
        })?;
    {
        let root = settings.resolved_root_path();
        let mut text = root.to_string_lossy().into_owned();
        if !text.ends_with('/') {
            text.push('/');
        }
        let path = Path::new(text.as_bytes()).map_err(|e| IpcError::Config {
            what: format!("ipc.root_path {text:?} is not a valid path: {e:?}"),
        })?;
        config.global.set_root_path(&path);
    }
    Ok(config)
}

/// Removes every resource of domain `domain` (shared memory under `/dev/shm` and the root
/// path), for a demo or test that owns its domain. Call only when no process of the domain
/// runs any more.
pub fn remove_domain(settings: &IpcSettings) {
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            if entry
                .file_name()
                .to_string_lossy()
                .starts_with(&settings.domain)
            {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    if let Some(root) = &settings.root_path {
        let _ = std::fs::remove_dir_all(root);
    }
}
