//! `walkgen teleop`: publishes velocity commands on `cmd_vel`, from the keyboard, from a fixed
//! `--vx --vy --wz`, or by replaying a scenario file on the wall clock (its pushes go to the
//! `push` topic for `walkgen fake-robot`, its footstep plans and goals to `footstep_plan` and
//! `goal`); [`plans`] sends a plan file or one goal and watches the daemon walk it. Commands
//! are re-published at [`PUBLISH_PERIOD`] so that a daemon started later, or one watching for
//! a silent publisher, always has a fresh one. A command the operator (a key) or the scenario
//! (a command entry) has just changed carries [`msg::COMMAND_OVERRIDE_PLAN`]: it cancels a
//! plan or goal in force; the re-published ones do not.

pub mod keys;
pub mod plans;
pub mod terminal;

use std::io::Write;
use std::time::{Duration, Instant};

use crate::controller::TrunkVelocity;
use crate::daemon::signals;
use crate::ipc::{Ipc, IpcError, Sender};
use crate::msg::{self, MESSAGE_VERSION};
use crate::rt::clock::monotonic_now_ns;
use crate::sim::Scenario;

/// How often the command is re-published.
pub const PUBLISH_PERIOD: Duration = Duration::from_millis(20);
/// The keyboard teleop says no daemon answers once it has heard no status for this long.
pub const STATUS_SILENCE: Duration = Duration::from_secs(1);
/// How many times the final zero command is published, [`PUBLISH_PERIOD`] apart: a single
/// sample sent just before the process exits may never be read (its publisher is gone), and
/// the daemon would then stop the robot only at its command timeout.
pub const FINAL_ZERO_COMMANDS: u32 = 5;

/// Publishes commands with increasing sequence numbers.
pub struct CommandPublisher {
    sender: Sender<msg::VelocityCommand>,
    seq: u64,
}

impl CommandPublisher {
    /// A publisher on `ipc`'s `cmd_vel`.
    pub fn new(ipc: &Ipc) -> Result<Self, IpcError> {
        Ok(Self {
            sender: ipc.command_sender()?,
            seq: 0,
        })
    }

    /// Publishes `command` now.
    pub fn publish(&mut self, command: TrunkVelocity) -> Result<(), IpcError> {
        self.publish_flagged(command, 0)
    }

    /// Publishes `command` now with `flags` (`COMMAND_*` bits).
    pub fn publish_flagged(&mut self, command: TrunkVelocity, flags: u32) -> Result<(), IpcError> {
        self.seq += 1;
        let mut m = msg::VelocityCommand::new(self.seq, monotonic_now_ns(), command);
        m.flags = flags;
        self.sender.send(&m).map(|_| ())
    }

    /// Ends the publisher's commands: the zero command, [`FINAL_ZERO_COMMANDS`] times
    /// [`PUBLISH_PERIOD`] apart, so that the daemon reads it while this publisher still
    /// exists and stops the robot on it (its command timeout then stays silent).
    pub fn finish(&mut self) -> Result<(), IpcError> {
        for i in 0..FINAL_ZERO_COMMANDS {
            if i > 0 {
                std::thread::sleep(PUBLISH_PERIOD);
            }
            self.publish(TrunkVelocity::default())?;
        }
        Ok(())
    }
}

/// Publishes `command` until `duration` passed (forever when `None`) or a signal arrives,
/// then ends with the zero command ([`CommandPublisher::finish`]).
pub fn run_fixed(
    ipc: &Ipc,
    command: TrunkVelocity,
    duration: Option<Duration>,
) -> Result<(), IpcError> {
    let mut publisher = CommandPublisher::new(ipc)?;
    let start = Instant::now();
    while !signals::stop_requested() && duration.is_none_or(|d| start.elapsed() < d) {
        publisher.publish(command)?;
        std::thread::sleep(PUBLISH_PERIOD);
    }
    publisher.finish()
}

/// Replays `scenario` from now: the command in force at each moment (with
/// [`msg::COMMAND_OVERRIDE_PLAN`] when a command entry has just taken effect, as a command
/// entry replaces a plan in `walkgen sim`), each push, plan and goal once at its time. Ends
/// after the scenario's duration (or on a signal) with a zero command.
pub fn run_scenario(ipc: &Ipc, scenario: &Scenario) -> Result<(), String> {
    let e = |e: IpcError| e.to_string();
    let mut publisher = CommandPublisher::new(ipc).map_err(e)?;
    let mut planner = plans::PlanPublisher::new(ipc).map_err(e)?;
    let pushes = ipc.push_sender().map_err(e)?;
    let mut next_push = 0;
    let (mut next_plan, mut next_goal) = (0, 0);
    let mut entries_in_force = 0;
    let start = Instant::now();
    loop {
        let t_s = start.elapsed().as_secs_f64();
        if signals::stop_requested() || t_s > scenario.duration_s {
            break;
        }
        let entries = scenario.command.iter().filter(|c| c.t_s <= t_s).count();
        let flags = if entries > entries_in_force {
            msg::COMMAND_OVERRIDE_PLAN
        } else {
            0
        };
        entries_in_force = entries;
        publisher
            .publish_flagged(scenario.command_at(t_s), flags)
            .map_err(e)?;
        while let Some(p) = scenario.plan.get(next_plan)
            && p.t_s <= t_s
        {
            let key = format!("plan[{next_plan}]");
            let (plan, frame, first) = p.to_plan(&key).map_err(|(k, why)| format!("{k}: {why}"))?;
            planner
                .send_plan(&msg::FootstepPlan::new(0, 0, &plan, frame, first))
                .map_err(e)?;
            next_plan += 1;
        }
        while let Some(g) = scenario.goal.get(next_goal)
            && g.t_s <= t_s
        {
            let key = format!("goal[{next_goal}]");
            let (goal, frame) = g.to_goal(&key).map_err(|(k, why)| format!("{k}: {why}"))?;
            planner.send_goal(goal, frame).map_err(e)?;
            next_goal += 1;
        }
        while let Some(p) = scenario.push.get(next_push)
            && p.t_s <= t_s
        {
            next_push += 1;
            pushes
                .send(&msg::Push {
                    version: MESSAGE_VERSION,
                    flags: 0,
                    seq: next_push as u64,
                    stamp_ns: monotonic_now_ns(),
                    delta_velocity_m_s: [p.dvx, p.dvy],
                })
                .map_err(e)?;
        }
        std::thread::sleep(PUBLISH_PERIOD.min(Duration::from_secs_f64(
            (scenario.duration_s - t_s).max(0.0),
        )));
    }
    publisher.finish().map_err(e)
}

/// What the keyboard teleop shows of the daemon's `status`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DaemonView {
    /// [`msg::DaemonStatus::mode`].
    pub mode: u32,
    /// [`msg::DaemonStatus::command`]: the command in force (vx, vy, wz), trunk frame.
    pub in_force: [f64; 3],
}

/// The keyboard teleop's live line: the command `sent`, and what the daemon does with it, from
/// its newest `status` if one arrived within [`STATUS_SILENCE`] (else `None`): its mode and
/// the command in force after clamping and ramping.
pub fn live_line(sent: TrunkVelocity, daemon: Option<DaemonView>) -> String {
    let sent = format!(
        "sent vx {:+.2} m/s  vy {:+.2} m/s  wz {:+.2} rad/s",
        sent.vx_m_s, sent.vy_m_s, sent.wz_rad_s
    );
    match daemon {
        Some(d) => format!(
            "{sent} | daemon {}, in force vx {:+.2}  vy {:+.2}  wz {:+.2}",
            msg::mode::name(d.mode),
            d.in_force[0],
            d.in_force[1],
            d.in_force[2]
        ),
        None => format!(
            "{sent} | no daemon answers (no status for {:.0} s)",
            STATUS_SILENCE.as_secs_f64()
        ),
    }
}

/// Keyboard teleop on the terminal, with a live line showing the command sent and, from the
/// daemon's `status`, its mode and the command in force ([`live_line`]).
pub fn run_keyboard(ipc: &Ipc, step: &keys::KeyStep) -> Result<(), String> {
    let mut publisher = CommandPublisher::new(ipc).map_err(|e| e.to_string())?;
    let status = ipc.status_receiver().map_err(|e| e.to_string())?;
    let mut heard: Option<(DaemonView, Instant)> = None;
    let mut term = terminal::RawTerminal::enter()
        .map_err(|e| format!("keyboard teleop needs a terminal on stdin: {e}"))?;
    println!(
        "walkgen teleop: w/s or up/down: forward speed, a/d: lateral speed, q/e or left/right: turn, space: stop, x: quit (a key cancels a footstep plan or goal in force)"
    );
    let mut command = TrunkVelocity::default();
    let mut keys_read = Vec::new();
    let mut buf = [0u8; 64];
    let mut last_publish = Instant::now() - PUBLISH_PERIOD;
    'outer: loop {
        let n = term.read(&mut buf, PUBLISH_PERIOD.as_millis() as i32);
        keys_read.clear();
        keys::decode(&buf[..n], &mut keys_read);
        // A key the operator pressed overrides a plan or goal in force (space, the stop,
        // too); the re-published command does not.
        let flags = if keys_read.is_empty() {
            0
        } else {
            msg::COMMAND_OVERRIDE_PLAN
        };
        for &key in &keys_read {
            command = keys::apply(command, key, step);
            if key == keys::Key::Quit {
                break 'outer;
            }
        }
        if signals::stop_requested() {
            break;
        }
        if last_publish.elapsed() >= PUBLISH_PERIOD || !keys_read.is_empty() {
            publisher
                .publish_flagged(command, flags)
                .map_err(|e| e.to_string())?;
            last_publish = Instant::now();
        }
        if let Some(s) = status.latest().map_err(|e| e.to_string())? {
            let view = DaemonView {
                mode: s.mode,
                in_force: s.command,
            };
            heard = Some((view, Instant::now()));
        }
        let daemon = heard
            .as_ref()
            .filter(|(_, at)| at.elapsed() <= STATUS_SILENCE)
            .map(|&(view, _)| view);
        // Clear to the end of the line: the line's length changes with the daemon's state.
        print!("\r  {}\x1b[K", live_line(command, daemon));
        let _ = std::io::stdout().flush();
    }
    drop(term);
    println!();
    publisher.finish().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_live_line_shows_the_daemons_mode_and_command_in_force_or_its_silence() {
        let sent = TrunkVelocity {
            vx_m_s: 0.3,
            ..Default::default()
        };
        let daemon = DaemonView {
            mode: msg::mode::WALKING,
            in_force: [0.12, 0.0, -0.05],
        };
        let line = live_line(sent, Some(daemon));
        assert!(line.starts_with("sent vx +0.30 m/s"), "{line}");
        assert!(
            line.ends_with("| daemon WALKING, in force vx +0.12  vy +0.00  wz -0.05"),
            "{line}"
        );
        let line = live_line(sent, None);
        assert!(
            line.ends_with("| no daemon answers (no status for 1 s)"),
            "{line}"
        );
    }
}
