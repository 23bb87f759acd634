//! `walkgen fake-robot`: the process around [`FakeRobot`]. Clock-driven, as a whole-body
//! tracker is: on its own absolute 5 ms cycle ([`PeriodicSchedule`], no drift) it takes the
//! newest reference received (holding the last one when none came), steps its LIPM over the
//! period ending at the cycle's target, applies the pushes that arrived on `push`, and
//! publishes its noisy estimate on `com_state`, stamped with that target, notifying the
//! readers (a daemon with `daemon.tick = "state"` ticks on it). Between cycles it sleeps on the
//! reference topic, so that it receives each reference when it arrives: it records the loop
//! latency (publishing a state to receiving the reference computed from it, which carries the
//! state's stamp) and the delivery (the daemon's tick to the receipt), and writes a report at
//! exit. Without a daemon it publishes its estimate every 100 ms, not simulated forward.

use std::collections::VecDeque;
use std::path::Path;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::config::WalkgenConfig;
use crate::controller::{LipmState, initial_configuration};
use crate::daemon::signals;
use crate::geometry::Vec2;
use crate::ipc::Ipc;
use crate::model::AxisState;
use crate::msg::{self, COM_STATE_FALLEN, COM_STATE_VALID, MESSAGE_VERSION, WalkingReference};
use crate::report::{self, PercentilesUs};
use crate::robot::Robot;
use crate::rt::{LatencyHistogram, PeriodicSchedule, monotonic_now_ns};
use crate::vertical::VerticalState;

use super::{FakeRobot, TrackedReference, TrackedSupport, WholeBody};

/// How long a starting fake robot waits for a running daemon's newest reference.
const RESYNC_WAIT: Duration = Duration::from_millis(300);
/// Without references (no daemon running) the estimate is still published this often, as a
/// robot's estimator does: a starting daemon stands where it says ...
const IDLE_PUBLISH: Duration = Duration::from_millis(100);
/// ... once no reference came for this long (a daemon that merely stalls gets no extra
/// states).
const IDLE_AFTER: Duration = Duration::from_millis(250);

/// What a tracker must realize of a wire reference: the CoP, the feet, the support and the
/// CoM state.
impl From<&WalkingReference> for TrackedReference {
    fn from(r: &WalkingReference) -> Self {
        let (left, right) = r.feet();
        let support = match (r.phase, msg::convert::foot_from_code(r.support)) {
            (msg::phase::SINGLE, Some(f)) => TrackedSupport::single(f),
            _ => TrackedSupport::Double,
        };
        let axis = |i: usize| {
            AxisState::new(
                r.com_position_m[i],
                r.com_velocity_m_s[i],
                r.com_acceleration_m_s2[i],
            )
        };
        TrackedReference {
            cop_m: Vec2::new(r.cop_m[0], r.cop_m[1]),
            left,
            right,
            support,
            trunk_yaw_rad: r.trunk_yaw_rad,
            com: Some(LipmState {
                x: axis(0),
                y: axis(1),
            }),
            // The vertical motion of chapter 3 (3.5); a reference without a height (zeroed)
            // leaves the robot file's.
            com_z: (r.com_position_m[2] > 0.0).then(|| VerticalState {
                position_m: r.com_position_m[2],
                velocity_m_s: r.com_velocity_m_s[2],
                acceleration_m_s2: r.com_acceleration_m_s2[2],
                jerk_m_s3: 0.0,
            }),
        }
    }
}

/// `state` with the vertical motion the body follows when `reference` carries one (the
/// NMPC's CoM height, a height profile): the pendulum's `omega^2` follows it (3.5), and so
/// does the published height, vertical velocity and acceleration, as a robot's height control
/// realizes them. Without one, `state` as it is (the robot file's constant height).
fn vertical_of(mut state: msg::ComState, reference: &TrackedReference) -> msg::ComState {
    if let Some(z) = reference.com_z {
        state.position_m[2] = z.position_m;
        state.velocity_m_s[2] = z.velocity_m_s;
        state.acceleration_m_s2[2] = z.acceleration_m_s2;
    }
    state
}

/// The report of a fake-robot run (`--report FILE`, JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FakeRobotReport {
    /// References received (fresh ones, of a known version).
    pub references: u64,
    /// Cycles the plant was stepped (every 5 ms while a daemon publishes).
    pub cycles: u64,
    /// Of those, cycles without a new reference, in which the last one was held.
    pub held_cycles: u64,
    /// Cycles whose referenced CoP left the real support polygon (a held reference is
    /// checked again).
    pub cop_violations: u64,
    /// Touchdowns seen.
    pub touchdowns: u64,
    /// Touchdowns outside the kinematic limits.
    pub unreachable_steps: u64,
    /// `cop_violations + unreachable_steps`.
    pub violations: u64,
    /// True once the capture point left the one-step capture region.
    pub fallen: bool,
    /// When it did, seconds of references tracked (`null` if it did not).
    pub fell_at_s: Option<f64>,
    /// Smallest signed distance of the true capture point to the one-step capture region, m.
    pub min_capture_margin_m: f64,
    /// The first violation, in words.
    pub first_violation: Option<String>,
    /// Pushes applied.
    pub pushes: u64,
    /// Gaps in the reference sequence (ticks the daemon skipped or the IPC lost).
    pub reference_gaps: u64,
    /// References with an unknown message version (ignored).
    pub bad_versions: u64,
    /// Smallest signed distance of a referenced CoP to the real support polygon, m.
    pub min_cop_margin_m: f64,
    /// From publishing a state to receiving the first reference computed from it, µs (with
    /// `daemon.tick = "clock"` it includes the wait for the daemon's next tick).
    pub ipc_latency_us: PercentilesUs,
    /// From the daemon's tick wake-up to receiving its reference, µs.
    pub reference_delivery_us: PercentilesUs,
    /// Final true CoM position (x, y), m.
    pub final_com_m: [f64; 2],
    /// With `fake_robot.body = "multibody"`: references the legs could not realize.
    pub unrealizable_references: u64,
    /// The first of them: when, seconds of references tracked, and why, in words.
    pub first_unrealizable: Option<String>,
    /// With `fake_robot.body = "multibody"`: cycles whose realized CoP (the referenced CoP
    /// plus the multi-body gap beyond the CoP model of the fake robot's robot file) left the
    /// real support polygon.
    pub realized_cop_violations: u64,
    /// With `fake_robot.body = "multibody"`: the largest multi-body gap, m (0 otherwise).
    pub max_gap_m: f64,
}

/// The references of one cycle, taken as they arrive (their receipt ends the latencies).
struct Inbox {
    /// The newest reference of a version we know, newer than every one before.
    newest: Option<WalkingReference>,
    /// Fresh references received.
    received: u64,
    last_tick: Option<u64>,
    last_stamp_ns: u64,
    gaps: u64,
    bad_versions: u64,
    latency: LatencyHistogram,
    delivery: LatencyHistogram,
    /// Stamps of the states published and when they were published, to match a reference's
    /// `state_stamp_ns`.
    sent: VecDeque<(u64, u64)>,
    scratch: Vec<WalkingReference>,
}

impl Inbox {
    /// Drains the reference queue; each fresh reference is counted, timed on receipt and
    /// kept if it is the newest.
    fn drain(&mut self, references: &crate::ipc::Receiver<WalkingReference>) -> Result<(), String> {
        self.scratch.clear();
        references
            .drain(|r| self.scratch.push(*r))
            .map_err(|e| e.to_string())?;
        let now = monotonic_now_ns();
        for r in &self.scratch {
            if r.version != MESSAGE_VERSION {
                self.bad_versions += 1;
                continue;
            }
            // A repeat (the history after our own restart) is no newer than the last one; a
            // restarted daemon counts its ticks from 0 again but stamps them later.
            if r.stamp_ns <= self.last_stamp_ns {
                continue;
            }
            if matches!(self.last_tick, Some(t) if r.tick > t + 1) {
                self.gaps += 1;
            }
            self.last_tick = Some(r.tick);
            self.last_stamp_ns = r.stamp_ns;
            self.received += 1;
            self.delivery.record_ns(now.saturating_sub(r.stamp_ns));
            // Each state once, at the first reference computed from it: a later one from
            // the same state (the daemon ticked without a newer one) is not its latency.
            if r.state_stamp_ns != 0
                && let Some(i) = self
                    .sent
                    .iter()
                    .position(|(stamp, _)| *stamp == r.state_stamp_ns)
                && let Some((_, published_ns)) = self.sent.remove(i)
            {
                self.latency.record_ns(now.saturating_sub(published_ns));
            }
            self.newest = Some(*r);
        }
        Ok(())
    }

    fn record_sent(&mut self, stamp_ns: u64, published_ns: u64) {
        if self.sent.len() == self.sent.capacity() {
            self.sent.pop_front();
        }
        self.sent.push_back((stamp_ns, published_ns));
    }
}

/// Runs the fake robot until SIGINT/SIGTERM; writes `report` if given.
pub fn run(config: &WalkgenConfig, report: Option<&Path>) -> Result<FakeRobotReport, String> {
    let robot = Robot::load(&config.robot).map_err(|e| e.to_string())?;
    let ipc = Ipc::join(&config.ipc, "walkgen-fake-robot").map_err(|e| e.to_string())?;
    let references = ipc.reference_receiver().map_err(|e| e.to_string())?;
    let pushes = ipc.push_receiver().map_err(|e| e.to_string())?;
    let states = ipc.state_sender().map_err(|e| e.to_string())?;
    signals::install().map_err(|e| format!("cannot install the signal handlers: {e}"))?;
    if let Some(settings) = &config.fake_robot_rt {
        for warning in crate::rt::apply(settings).warnings() {
            tracing::warn!("real-time setup: {warning}");
        }
    }
    let tick_s = robot.timing.control_period_s;
    let period_ns = (tick_s * 1e9).round() as u64;
    let z_m = robot.com_height_m;

    let mut inbox = Inbox {
        newest: None,
        received: 0,
        last_tick: None,
        last_stamp_ns: 0,
        gaps: 0,
        bad_versions: 0,
        latency: LatencyHistogram::new(),
        delivery: LatencyHistogram::new(),
        sent: VecDeque::with_capacity(64),
        scratch: Vec::with_capacity(16),
    };
    // A robot does not teleport: if a daemon is already running (this process restarted),
    // its newest reference (the topic's history) says where the robot is.
    let (half_sitting, _, _) = initial_configuration(&robot);
    let mut com0 = half_sitting;
    if references.wait(RESYNC_WAIT)
        && let Some(r) = references.latest().map_err(|e| e.to_string())?
        && r.version == MESSAGE_VERSION
    {
        com0 = TrackedReference::from(&r).com.unwrap_or(half_sitting);
        inbox.last_tick = Some(r.tick);
        inbox.last_stamp_ns = r.stamp_ns;
        tracing::info!(
            tick = r.tick,
            x_m = com0.x[0],
            y_m = com0.y[0],
            "a daemon is running: starting from its newest reference"
        );
    }
    let mut body = FakeRobot::new(&robot, config.fake_robot, com0);
    if let Some(whole_body) = WholeBody::for_settings(&config.fake_robot, &config.robot, &robot)
        .map_err(|e| e.to_string())?
    {
        tracing::info!(
            joints = whole_body.joint_names().len(),
            "the plant's body is the multi-body robot of the URDF"
        );
        body = body.with_whole_body(whole_body);
    }
    tracing::info!(domain = %config.ipc.domain, "walkgen fake-robot running");

    let period = std::num::NonZeroU64::new(period_ns).unwrap_or(std::num::NonZeroU64::MIN);
    let mut schedule = PeriodicSchedule::new(period, monotonic_now_ns());
    let mut seq = 0;
    let mut pushes_applied = 0;
    let (mut cycles, mut held_cycles) = (0u64, 0u64);
    let mut was_fallen = false;
    let mut last_estimate = com0;
    // The reference being tracked, and when it arrived.
    let mut in_force: Option<TrackedReference> = None;
    // The daemon ticks of the reference in force and of the one the last step tracked.
    let (mut in_force_tick, mut stepped_tick) = (0_u64, None::<u64>);
    let mut last_reference_ns = monotonic_now_ns();
    let mut last_sent_ns = 0;
    // The time the last estimate is valid at; `None` while the robot stands where it started
    // (no reference yet), which is valid at any time.
    let mut estimate_stamp_ns: Option<u64> = None;
    while !signals::stop_requested() {
        // Until the cycle's target, receive the references as they come.
        let target_ns = schedule.next_target_ns();
        while references.wait_until_ns(target_ns) {
            inbox.drain(&references)?;
        }
        let now = monotonic_now_ns();
        let wake = schedule.on_wake(now);
        let cycle_ns = schedule.first_target_ns() + wake.tick_index * period_ns;
        inbox.drain(&references)?;
        pushes
            .drain(|p| {
                body.push(Vec2::new(p.delta_velocity_m_s[0], p.delta_velocity_m_s[1]));
                pushes_applied += 1;
            })
            .map_err(|e| e.to_string())?;
        let fresh = inbox.newest.take();
        if let Some(r) = &fresh {
            in_force = Some(TrackedReference::from(r));
            in_force_tick = r.tick;
            last_reference_ns = now;
        }
        let idle = Duration::from_nanos(now.saturating_sub(last_reference_ns)) >= IDLE_AFTER;
        let reference = in_force.as_ref().filter(|_| !idle);
        let Some(reference) = reference else {
            // No daemon (none yet, or none for IDLE_AFTER): the estimate is published every
            // IDLE_PUBLISH, not simulated forward, stamped with the time it is valid at.
            if last_sent_ns == 0
                || Duration::from_nanos(now.saturating_sub(last_sent_ns)) >= IDLE_PUBLISH
            {
                seq += 1;
                let flags = COM_STATE_VALID | if was_fallen { COM_STATE_FALLEN } else { 0 };
                let stamp = estimate_stamp_ns.unwrap_or(cycle_ns);
                states
                    .send(&msg::ComState::new(seq, stamp, flags, &last_estimate, z_m))
                    .map_err(|e| e.to_string())?;
                last_sent_ns = monotonic_now_ns();
            }
            continue;
        };
        // Tracked over the period that ends at this cycle's target (and over the cycles this
        // one skipped); without a new reference the last one is held, as a tracker does.
        cycles += 1;
        held_cycles += u64::from(fresh.is_none());
        // A reference held, or one a daemon tick later than the next: its soles did not move
        // by one period since the last step's.
        if stepped_tick.is_some_and(|t| in_force_tick != t + 1) {
            body.reference_held();
        }
        stepped_tick = Some(in_force_tick);
        let estimate = body.step(reference, (1 + wake.skipped_ticks) as f64 * tick_s);
        last_estimate = estimate.com;
        let fallen = body.stats().fallen;
        if fallen && !was_fallen {
            was_fallen = true;
            let s = body.stats();
            tracing::error!(
                t_s = estimate.time_s,
                reason = ?s.fall_reason,
                fall = ?s.fall,
                held_cycles,
                skipped_ticks = wake.skipped_ticks,
                "the robot fell; it lies where it fell"
            );
        }
        seq += 1;
        // Stamped with the time it is valid at: the target of this cycle.
        estimate_stamp_ns = Some(cycle_ns);
        let flags = COM_STATE_VALID | if fallen { COM_STATE_FALLEN } else { 0 };
        // The latency starts before the send: a SCHED_FIFO daemon woken by it may preempt
        // this process and publish its reference before the send returns.
        last_sent_ns = monotonic_now_ns();
        inbox.record_sent(cycle_ns, last_sent_ns);
        states
            .send(&vertical_of(
                msg::ComState::new(seq, cycle_ns, flags, &estimate.com, z_m),
                reference,
            ))
            .map_err(|e| e.to_string())?;
    }

    let s = body.stats();
    let truth = body.true_state();
    let out = FakeRobotReport {
        references: inbox.received,
        cycles,
        held_cycles,
        cop_violations: s.cop_violations,
        touchdowns: s.touchdowns,
        unreachable_steps: s.unreachable_steps,
        violations: s.cop_violations + s.unreachable_steps,
        fallen: s.fallen,
        fell_at_s: s.fell_at_s,
        min_capture_margin_m: s.min_capture_margin_m,
        first_violation: s.first_violation.map(|v| format!("{v:?}")),
        unrealizable_references: s.unrealizable_references,
        first_unrealizable: s
            .first_unrealizable
            .map(|(t_s, error)| format!("{t_s:.3} s: {error}")),
        realized_cop_violations: s.realized_cop_violations,
        max_gap_m: s.max_gap_m,
        pushes: pushes_applied,
        reference_gaps: inbox.gaps,
        bad_versions: inbox.bad_versions,
        min_cop_margin_m: s.min_cop_margin_m,
        ipc_latency_us: PercentilesUs::of_histogram(&inbox.latency),
        reference_delivery_us: PercentilesUs::of_histogram(&inbox.delivery),
        final_com_m: [truth.x[0], truth.y[0]],
    };
    tracing::info!(
        references = out.references,
        violations = out.violations,
        fallen = out.fallen,
        "walkgen fake-robot stopped"
    );
    if let Some(path) = report {
        report::write_json(path, &out)?;
    }
    Ok(out)
}
