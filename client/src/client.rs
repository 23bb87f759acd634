//! The client behind the C handle: one iceoryx2 node on a domain and root path, and the ports
//! its caller asked for ([`Ports`]), over walkgen's own [`walkgen::ipc`] services, so the
//! capacities and the type names are walkgen's by construction. Opening allocates; taking and
//! waiting do not, publishing only iceoryx2 0.10's `Rc` per loaned sample.

use std::time::Duration;

use walkgen::ipc::{Ipc, IpcSettings, Receiver, Sender, Topic};
use walkgen::msg::{
    ComState, DaemonStatus, FootstepPlan, GoalPose, MESSAGE_VERSION, RobotDescription,
    VelocityCommand, WalkingReference,
};
use walkgen::rt::monotonic_now_ns;

use crate::error::ClientError;

/// The ports a client opens, as the `WALKGEN_PORT_*` bits of `walkgen_open`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ports(pub u32);

impl Ports {
    /// Receive the references (`reference`, with a listener: the client can wait for one).
    pub const REFERENCE: u32 = 1 << 0;
    /// Receive the daemon's status (`status`, polled).
    pub const STATUS: u32 = 1 << 1;
    /// Receive the robot description (`robot`, polled).
    pub const ROBOT: u32 = 1 << 2;
    /// Publish CoM states (`com_state`).
    pub const COM_STATE: u32 = 1 << 3;
    /// Publish velocity commands (`cmd_vel`).
    pub const CMD_VEL: u32 = 1 << 4;
    /// Publish footstep plans (`footstep_plan`).
    pub const FOOTSTEP_PLAN: u32 = 1 << 5;
    /// Publish goal poses (`goal`).
    pub const GOAL: u32 = 1 << 6;
    /// What a tracker opens: the references, the status, the robot and the CoM state.
    pub const TRACKER: u32 = Self::REFERENCE | Self::STATUS | Self::ROBOT | Self::COM_STATE;
    /// What a command publisher opens: the commands and the status.
    pub const COMMANDER: u32 = Self::CMD_VEL | Self::STATUS;

    fn has(self, bit: u32) -> bool {
        self.0 & bit != 0
    }
}

/// A walkgen client: the node and the opened ports. Use it from one thread (iceoryx2's ports
/// are not `Send`).
pub struct Client {
    references: Option<Receiver<WalkingReference>>,
    status: Option<Receiver<DaemonStatus>>,
    robot: Option<Receiver<RobotDescription>>,
    com_state: Option<Sender<ComState>>,
    cmd_vel: Option<Sender<VelocityCommand>>,
    footstep_plan: Option<Sender<FootstepPlan>>,
    goal: Option<Sender<GoalPose>>,
    // Dropped last: the ports above belong to its node.
    _ipc: Ipc,
}

/// A message with a `version` field the client checks on receipt.
trait Versioned: Copy {
    fn version(&self) -> u32;
}

macro_rules! versioned {
    ($($ty:ty),+) => {
        $(impl Versioned for $ty {
            fn version(&self) -> u32 {
                self.version
            }
        })+
    };
}
versioned!(WalkingReference, DaemonStatus, RobotDescription);

fn port<'a, P>(port: &'a Option<P>, name: &'static str) -> Result<&'a P, ClientError> {
    port.as_ref().ok_or(ClientError::PortNotOpen(name))
}

/// The newest sample queued on `rx`, of the known version; `None` when none is queued.
fn take<T>(rx: &Receiver<T>, topic: Topic) -> Result<Option<T>, ClientError>
where
    T: Versioned + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static,
{
    match rx.latest()? {
        Some(v) if v.version() != MESSAGE_VERSION => Err(ClientError::Version {
            topic: topic.name(),
            found: v.version(),
            expected: MESSAGE_VERSION,
        }),
        v => Ok(v),
    }
}

impl Client {
    /// Joins the domain of `settings` (domain, root path, service prefix) and opens `ports`.
    pub fn open(settings: &IpcSettings, ports: Ports) -> Result<Self, ClientError> {
        let ipc = Ipc::join(settings, "walkgen-client")?;
        Ok(Client {
            references: ports
                .has(Ports::REFERENCE)
                .then(|| ipc.reference_receiver())
                .transpose()?,
            status: ports
                .has(Ports::STATUS)
                .then(|| ipc.polled_receiver(Topic::Status))
                .transpose()?,
            robot: ports
                .has(Ports::ROBOT)
                .then(|| ipc.polled_receiver(Topic::Robot))
                .transpose()?,
            com_state: ports
                .has(Ports::COM_STATE)
                .then(|| ipc.state_sender())
                .transpose()?,
            cmd_vel: ports
                .has(Ports::CMD_VEL)
                .then(|| ipc.command_sender())
                .transpose()?,
            footstep_plan: ports
                .has(Ports::FOOTSTEP_PLAN)
                .then(|| ipc.plan_sender())
                .transpose()?,
            goal: ports
                .has(Ports::GOAL)
                .then(|| ipc.goal_sender())
                .transpose()?,
            _ipc: ipc,
        })
    }

    /// The newest reference received since the last take (older ones are dropped).
    pub fn take_reference(&self) -> Result<Option<WalkingReference>, ClientError> {
        take(port(&self.references, "reference")?, Topic::Reference)
    }

    /// As [`Self::take_reference`], but when none is queued sleeps until the daemon publishes
    /// one or `timeout` passes (`None`).
    pub fn wait_reference(
        &self,
        timeout: Duration,
    ) -> Result<Option<WalkingReference>, ClientError> {
        let rx = port(&self.references, "reference")?;
        let deadline_ns = monotonic_now_ns().saturating_add(timeout.as_nanos() as u64);
        loop {
            if let Some(r) = take(rx, Topic::Reference)? {
                return Ok(Some(r));
            }
            if monotonic_now_ns() >= deadline_ns {
                return Ok(None);
            }
            rx.wait_until_ns(deadline_ns);
        }
    }

    /// The newest status received since the last take.
    pub fn take_status(&self) -> Result<Option<DaemonStatus>, ClientError> {
        take(port(&self.status, "status")?, Topic::Status)
    }

    /// The newest robot description received since the last take.
    pub fn take_robot(&self) -> Result<Option<RobotDescription>, ClientError> {
        take(port(&self.robot, "robot")?, Topic::Robot)
    }

    /// Publishes a CoM state with `version` set to [`MESSAGE_VERSION`] (the caller sets
    /// `seq`, `stamp_ns`, `flags` and the state) and notifies the daemon.
    pub fn publish_com_state(&self, state: &ComState) -> Result<(), ClientError> {
        let state = ComState {
            version: MESSAGE_VERSION,
            ..*state
        };
        port(&self.com_state, "com_state")?.send(&state)?;
        Ok(())
    }

    /// Publishes a velocity command with `version` set to [`MESSAGE_VERSION`] and notifies
    /// the daemon.
    pub fn publish_velocity_command(&self, command: &VelocityCommand) -> Result<(), ClientError> {
        let command = VelocityCommand {
            version: MESSAGE_VERSION,
            ..*command
        };
        port(&self.cmd_vel, "cmd_vel")?.send(&command)?;
        Ok(())
    }

    /// Publishes a footstep plan with `version` set and notifies the daemon.
    pub fn publish_footstep_plan(&self, plan: &FootstepPlan) -> Result<(), ClientError> {
        let plan = FootstepPlan {
            version: MESSAGE_VERSION,
            ..*plan
        };
        port(&self.footstep_plan, "footstep_plan")?.send(&plan)?;
        Ok(())
    }

    /// Publishes a goal pose with `version` set and notifies the daemon.
    pub fn publish_goal(&self, goal: &GoalPose) -> Result<(), ClientError> {
        let goal = GoalPose {
            version: MESSAGE_VERSION,
            ..*goal
        };
        port(&self.goal, "goal")?.send(&goal)?;
        Ok(())
    }
}
