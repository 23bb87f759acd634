//! `walkgen teleop --plan FILE` and `--goal X Y YAW`: footstep plans and goal poses sent to the
//! daemon on `footstep_plan` and `goal`, then a watch of its `status` and `reference` until
//! it has taken or refused every one of them and stands with nothing in force. A plan file
//! holds `[[plan]]` entries in the TOML form of [`crate::plan_spec`]; each is sent at its
//! `t_s` after the start.

use std::path::Path;
use std::time::{Duration, Instant};

use serde::Deserialize;

use crate::daemon::signals;
use crate::footstep_plan::PlanFrame;
use crate::geometry::Pose2;
use crate::ipc::{Ipc, IpcError, Receiver, Sender};
use crate::msg::{self, command_source, mode};
use crate::plan_spec::PlanSpec;
use crate::rt::clock::monotonic_now_ns;

use super::{PUBLISH_PERIOD, STATUS_SILENCE};

/// Why a plan file cannot be used: the errors of a scenario file, whose `[[plan]]` entries
/// it holds (the path, and the key at fault).
pub type PlanFileError = crate::sim::ScenarioError;

/// A plan file: `[[plan]]` entries, in time order.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    /// The plans.
    pub plan: Vec<PlanSpec>,
}

/// One plan of a file, ready to send.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPlan {
    /// When to send it, seconds after the start.
    pub t_s: f64,
    /// The message, its `seq` and `stamp_ns` set when sent.
    pub message: msg::FootstepPlan,
}

impl PlanFile {
    /// Reads and checks `path`: at least one entry, times finite, non-negative and in order,
    /// every plan of the form [`PlanSpec::to_plan`] checks.
    pub fn load(path: &Path) -> Result<Vec<TimedPlan>, PlanFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| PlanFileError::Io {
            path: path.into(),
            source,
        })?;
        let file: PlanFile = toml::from_str(&text).map_err(|e| PlanFileError::Toml {
            path: path.into(),
            message: e.to_string(),
        })?;
        let invalid = |(key, reason): (String, String)| PlanFileError::Invalid {
            path: path.into(),
            key,
            reason,
        };
        if file.plan.is_empty() {
            return Err(invalid(("plan".into(), "holds no [[plan]] entry".into())));
        }
        let mut previous_s = 0.0;
        let mut plans = Vec::with_capacity(file.plan.len());
        for (i, spec) in file.plan.iter().enumerate() {
            let key = format!("plan[{i}]");
            if !spec.t_s.is_finite() || spec.t_s < previous_s {
                return Err(invalid((
                    format!("{key}.t_s"),
                    format!(
                        "must be finite, at least 0 and in time order (after {previous_s} s), got {}",
                        spec.t_s
                    ),
                )));
            }
            previous_s = spec.t_s;
            let (plan, frame, first) = spec.to_plan(&key).map_err(invalid)?;
            plans.push(TimedPlan {
                t_s: spec.t_s,
                message: msg::FootstepPlan::new(0, 0, &plan, frame, first),
            });
        }
        Ok(plans)
    }
}

/// Publishes plans and goals with increasing sequence numbers, each topic its own.
pub struct PlanPublisher {
    plans: Sender<msg::FootstepPlan>,
    goals: Sender<msg::GoalPose>,
    plan_seq: u64,
    goal_seq: u64,
}

impl PlanPublisher {
    /// A publisher on `ipc`'s `footstep_plan` and `goal`.
    pub fn new(ipc: &Ipc) -> Result<Self, IpcError> {
        Ok(Self {
            plans: ipc.plan_sender()?,
            goals: ipc.goal_sender()?,
            plan_seq: 0,
            goal_seq: 0,
        })
    }

    /// Sends `plan` now (its `seq` and `stamp_ns` set here).
    pub fn send_plan(&mut self, plan: &msg::FootstepPlan) -> Result<(), IpcError> {
        self.plan_seq += 1;
        let m = msg::FootstepPlan {
            seq: self.plan_seq,
            stamp_ns: monotonic_now_ns(),
            ..*plan
        };
        self.plans.send(&m).map(|_| ())
    }

    /// Sends the goal stance `goal` in `frame` now.
    pub fn send_goal(&mut self, goal: Pose2, frame: PlanFrame) -> Result<(), IpcError> {
        self.goal_seq += 1;
        let m = msg::GoalPose::new(self.goal_seq, monotonic_now_ns(), goal, frame);
        self.goals.send(&m).map(|_| ())
    }
}

/// What the daemon's status and reference say about the plans and goals sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanProgress {
    /// [`msg::DaemonStatus::mode`].
    pub mode: u32,
    /// [`msg::DaemonStatus::command_source`].
    pub source: u32,
    /// [`msg::WalkingReference::step_index`] of the newest reference.
    pub step_index: u32,
    /// Plans and goals taken since the watch started.
    pub accepted: u64,
    /// Plans and goals refused since the watch started.
    pub rejected: u64,
    /// [`msg::DaemonStatus::plan_rejection`] and its index.
    pub rejection: (u32, u32),
}

/// The progress line of `p`.
pub fn progress_line(p: &PlanProgress) -> String {
    let mut line = format!(
        "step {} | {} | source {} | taken {} refused {}",
        p.step_index,
        mode::name(p.mode),
        command_source::name(p.source),
        p.accepted,
        p.rejected
    );
    if p.rejected > 0 {
        line += &format!(" (last refusal: {})", refusal_text(p.rejection));
    }
    line
}

/// A refusal code and foothold index as words: `OUTSIDE_STEP_POLYGON at foothold 2`.
fn refusal_text((code, index): (u32, u32)) -> String {
    let name = msg::plan_rejection::name(code);
    if index == u32::MAX {
        name.to_string()
    } else {
        format!("{name} at foothold {index}")
    }
}

/// Watches `status` and `reference`: the counters at the start, then the newest values.
struct Watch {
    status: Receiver<msg::DaemonStatus>,
    reference: Receiver<msg::WalkingReference>,
    baseline: (u64, u64),
    latest: Option<(msg::DaemonStatus, Instant)>,
    step_index: u32,
}

fn taken(s: &msg::DaemonStatus) -> (u64, u64) {
    (
        s.plans_accepted + s.goals_accepted,
        s.plans_rejected + s.goals_rejected,
    )
}

impl Watch {
    /// Opens the receivers and waits up to [`STATUS_SILENCE`] twice for a first status.
    fn open(ipc: &Ipc) -> Result<Self, String> {
        let mut w = Self {
            status: ipc.status_receiver().map_err(|e| e.to_string())?,
            reference: ipc.reference_receiver().map_err(|e| e.to_string())?,
            baseline: (0, 0),
            latest: None,
            step_index: 0,
        };
        let deadline = Instant::now() + 2 * STATUS_SILENCE;
        while w.latest.is_none() {
            if Instant::now() > deadline || signals::stop_requested() {
                return Err(format!(
                    "no daemon answers: no status for {:.0} s",
                    (2 * STATUS_SILENCE).as_secs_f64()
                ));
            }
            w.poll()?;
            std::thread::sleep(PUBLISH_PERIOD);
        }
        w.baseline = taken(&w.latest.as_ref().expect("a status").0);
        Ok(w)
    }

    fn poll(&mut self) -> Result<(), String> {
        if let Some(s) = self.status.latest().map_err(|e| e.to_string())? {
            if s.version != msg::MESSAGE_VERSION {
                return Err(format!(
                    "the daemon speaks message version {}, this teleop {}",
                    s.version,
                    msg::MESSAGE_VERSION
                ));
            }
            self.latest = Some((s, Instant::now()));
        }
        if let Some(r) = self.reference.latest().map_err(|e| e.to_string())? {
            self.step_index = r.step_index;
        }
        Ok(())
    }

    fn progress(&self) -> Option<PlanProgress> {
        let (s, at) = self.latest.as_ref()?;
        if at.elapsed() > STATUS_SILENCE {
            return None;
        }
        let (accepted, rejected) = taken(s);
        Some(PlanProgress {
            mode: s.mode,
            source: s.command_source,
            step_index: self.step_index,
            accepted: accepted - self.baseline.0,
            rejected: rejected - self.baseline.1,
            rejection: (s.plan_rejection, s.plan_rejection_index),
        })
    }
}

/// Sends each of `plans` at its time, then prints the daemon's progress whenever it changes
/// until it has answered every plan and stands with none in force (or `duration` passed, or
/// a signal). An error when a plan was refused, the daemon went silent, or the duration ran
/// out first.
pub fn run_plans(ipc: &Ipc, plans: &[TimedPlan], duration: Option<Duration>) -> Result<(), String> {
    let mut publisher = PlanPublisher::new(ipc).map_err(|e| e.to_string())?;
    let mut watch = Watch::open(ipc)?;
    let start = Instant::now();
    let mut next = 0;
    let send = |publisher: &mut PlanPublisher, t_s: f64, next: &mut usize| {
        while let Some(p) = plans.get(*next)
            && p.t_s <= t_s
        {
            publisher.send_plan(&p.message)?;
            *next += 1;
        }
        Ok::<(), IpcError>(())
    };
    watch_until_done(&mut watch, start, duration, plans.len() as u64, |t_s| {
        send(&mut publisher, t_s, &mut next).map_err(|e| e.to_string())?;
        Ok(next == plans.len())
    })
}

/// Sends the goal stance `goal` in `frame`, then watches as [`run_plans`] does.
pub fn run_goal(
    ipc: &Ipc,
    goal: Pose2,
    frame: PlanFrame,
    duration: Option<Duration>,
) -> Result<(), String> {
    let mut publisher = PlanPublisher::new(ipc).map_err(|e| e.to_string())?;
    let mut watch = Watch::open(ipc)?;
    publisher
        .send_goal(goal, frame)
        .map_err(|e| e.to_string())?;
    watch_until_done(&mut watch, Instant::now(), duration, 1, |_| Ok(true))
}

/// The watch loop: `send(t_s)` sends what is due and says whether everything was sent.
fn watch_until_done(
    watch: &mut Watch,
    start: Instant,
    duration: Option<Duration>,
    expected: u64,
    mut send: impl FnMut(f64) -> Result<bool, String>,
) -> Result<(), String> {
    let mut shown: Option<PlanProgress> = None;
    loop {
        let all_sent = send(start.elapsed().as_secs_f64())?;
        watch.poll()?;
        let Some(p) = watch.progress() else {
            return Err(format!(
                "no daemon answers: no status for {:.0} s",
                STATUS_SILENCE.as_secs_f64()
            ));
        };
        if shown != Some(p) {
            println!("{}", progress_line(&p));
            shown = Some(p);
        }
        let answered = p.accepted + p.rejected >= expected;
        if all_sent && answered && p.mode == mode::STANDING && p.source == command_source::VELOCITY
        {
            return if p.rejected > 0 {
                Err(format!(
                    "{} of {expected} refused by the daemon, the last: {} (docs/messages.md)",
                    p.rejected,
                    refusal_text(p.rejection)
                ))
            } else {
                Ok(())
            };
        }
        if signals::stop_requested() {
            return Err("stopped by a signal before the daemon stood".into());
        }
        if duration.is_some_and(|d| start.elapsed() >= d) {
            return Err(format!(
                "the daemon did not stand with nothing in force within {:.1} s",
                duration.unwrap_or_default().as_secs_f64()
            ));
        }
        std::thread::sleep(PUBLISH_PERIOD);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_file_loads_in_time_order_and_a_bad_one_names_its_key() {
        let dir = std::env::temp_dir().join(format!("walkgen-planfile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.toml");
        std::fs::write(
            &good,
            r#"
[[plan]]
frame = "support"
footholds = [{ foot = "left", x = 0.1, y = 0.22 }, { foot = "right", x = 0.1, y = 0.0 }]
[[plan]]
t_s = 2.0
end = "continue"
first_step = 3
footholds = [{ foot = "right", x = 0.4, y = -0.1, yaw = 0.1 }]
"#,
        )
        .unwrap();
        let plans = PlanFile::load(&good).unwrap();
        assert_eq!(plans.len(), 2);
        let m = &plans[1].message;
        assert_eq!(plans[1].t_s, 2.0);
        assert_eq!(
            (m.count, m.first_step, m.end),
            (1, 3, msg::PLAN_END_CONTINUE)
        );
        assert_eq!(m.footholds[0].foot, msg::foot::RIGHT);
        assert_eq!(m.footholds[0].position_m, [0.4, -0.1, 0.0]);
        assert_eq!(plans[0].message.frame, msg::PLAN_FRAME_SUPPORT);
        let request = m.to_request().unwrap();
        assert_eq!(request.first_step, Some(3));

        let bad = dir.join("bad.toml");
        std::fs::write(
            &bad,
            "[[plan]]\nt_s = 3.0\nfootholds = [{ foot = \"left\", x = 0.1, y = 0.2 }]\n[[plan]]\nt_s = 1.0\nfootholds = [{ foot = \"left\", x = 0.1, y = 0.2 }]\n",
        )
        .unwrap();
        let e = PlanFile::load(&bad).unwrap_err().to_string();
        assert!(e.contains("plan[1].t_s") && e.contains("time order"), "{e}");
        std::fs::write(
            &bad,
            "[[plan]]\nfootholds = [{ foot = \"left\", x = nan, y = 0.2 }]\n",
        )
        .unwrap();
        let e = PlanFile::load(&bad).unwrap_err().to_string();
        assert!(e.contains("plan[0].footholds[0].x"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_progress_line_names_mode_source_and_the_last_refusal() {
        let mut p = PlanProgress {
            mode: mode::WALKING,
            source: command_source::PLAN,
            step_index: 3,
            accepted: 1,
            rejected: 0,
            rejection: (0, u32::MAX),
        };
        assert_eq!(
            progress_line(&p),
            "step 3 | WALKING | source PLAN | taken 1 refused 0"
        );
        p.rejected = 1;
        p.rejection = (msg::plan_rejection::OUTSIDE_STEP_POLYGON, 2);
        assert!(
            progress_line(&p)
                .ends_with("refused 1 (last refusal: OUTSIDE_STEP_POLYGON at foothold 2)"),
            "{}",
            progress_line(&p)
        );
    }
}
