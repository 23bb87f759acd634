//! `walkgen fake-robot`: the process around [`FakeRobot`]. Event-driven: it sleeps until the
//! daemon notifies a reference, steps its LIPM once per received reference (over the ticks
//! the reference advanced), applies the pushes that arrived on `push`, and publishes its noisy
//! estimate on `com_state`. It also records the loop latency (its state's stamp to the receipt
//! of the reference computed from it) and writes a report at exit.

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
use crate::rt::{LatencyHistogram, monotonic_now_ns};

use super::{FakeRobot, TrackedReference, TrackedSupport};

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
            com: Some(LipmState {
                x: axis(0),
                y: axis(1),
            }),
        }
    }
}

/// The report of a fake-robot run (`--report FILE`, JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FakeRobotReport {
    /// References received and tracked.
    pub references: u64,
    /// References whose CoP left the real support polygon.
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
    /// From publishing a state to receiving the reference computed from it, µs (includes
    /// the wait for the daemon's next tick).
    pub ipc_latency_us: PercentilesUs,
    /// From the daemon's tick wake-up to receiving its reference, µs.
    pub reference_delivery_us: PercentilesUs,
    /// Final true CoM position (x, y), m.
    pub final_com_m: [f64; 2],
}

/// Runs the fake robot until SIGINT/SIGTERM; writes `report` if given.
pub fn run(config: &WalkgenConfig, report: Option<&Path>) -> Result<FakeRobotReport, String> {
    let robot = Robot::load(&config.robot).map_err(|e| e.to_string())?;
    let ipc = Ipc::join(&config.ipc, "walkgen-fake-robot").map_err(|e| e.to_string())?;
    let references = ipc.reference_receiver().map_err(|e| e.to_string())?;
    let pushes = ipc.push_receiver().map_err(|e| e.to_string())?;
    let states = ipc.state_sender().map_err(|e| e.to_string())?;
    signals::install().map_err(|e| format!("cannot install the signal handlers: {e}"))?;
    let tick_s = robot.timing.control_period_s;
    let z_m = robot.com_height_m;

    // A robot does not teleport: if a daemon is already running (this process restarted),
    // its newest reference (the topic's history) says where the robot is.
    let (half_sitting, _, _) = initial_configuration(&robot);
    let mut last_tick: Option<u64> = None;
    let mut last_stamp_ns = 0;
    let mut com0 = half_sitting;
    if references.wait(RESYNC_WAIT)
        && let Some(r) = references.latest().map_err(|e| e.to_string())?
        && r.version == MESSAGE_VERSION
    {
        com0 = TrackedReference::from(&r).com.unwrap_or(half_sitting);
        last_tick = Some(r.tick);
        last_stamp_ns = r.stamp_ns;
        tracing::info!(
            tick = r.tick,
            x_m = com0.x[0],
            y_m = com0.y[0],
            "a daemon is running: starting from its newest reference"
        );
    }
    let mut body = FakeRobot::new(&robot, config.fake_robot, com0);
    let mut seq = 1;
    states
        .send(&msg::ComState::new(
            seq,
            monotonic_now_ns(),
            COM_STATE_VALID,
            &com0,
            z_m,
        ))
        .map_err(|e| e.to_string())?;
    tracing::info!(domain = %config.ipc.domain, "walkgen fake-robot running");

    let mut latency = LatencyHistogram::new();
    let mut delivery = LatencyHistogram::new();
    // Stamps of the states published and when they were published, to match a reference's
    // `state_stamp_ns`.
    let mut sent: VecDeque<(u64, u64)> = VecDeque::with_capacity(64);
    let (mut gaps, mut bad_versions, mut pushes_applied) = (0, 0, 0);
    let mut received: Vec<WalkingReference> = Vec::with_capacity(16);
    let mut was_fallen = false;
    let mut last_estimate = com0;
    let mut last_sent_ns = monotonic_now_ns();
    let mut last_reference_ns = last_sent_ns;
    // The time the last estimate is valid at; `None` while the robot stands where it started
    // (no reference yet), which is valid at any time.
    let mut estimate_stamp_ns: Option<u64> = None;
    while !signals::stop_requested() {
        references.wait(IDLE_PUBLISH);
        pushes
            .drain(|p| {
                body.push(Vec2::new(p.delta_velocity_m_s[0], p.delta_velocity_m_s[1]));
                pushes_applied += 1;
            })
            .map_err(|e| e.to_string())?;
        received.clear();
        references
            .drain(|r| received.push(*r))
            .map_err(|e| e.to_string())?;
        let now = monotonic_now_ns();
        if !received.is_empty() {
            last_reference_ns = now;
        }
        let since = |t: u64| Duration::from_nanos(now.saturating_sub(t));
        if since(last_reference_ns) >= IDLE_AFTER && since(last_sent_ns) >= IDLE_PUBLISH {
            // Not simulated forward without references: stamped with its own time.
            seq += 1;
            let flags = COM_STATE_VALID | if was_fallen { COM_STATE_FALLEN } else { 0 };
            let stamp = estimate_stamp_ns.unwrap_or(now);
            states
                .send(&msg::ComState::new(seq, stamp, flags, &last_estimate, z_m))
                .map_err(|e| e.to_string())?;
            last_sent_ns = now;
        }
        for r in &received {
            if r.version != MESSAGE_VERSION {
                bad_versions += 1;
                continue;
            }
            // A repeat (the history after our own restart) is no newer than the last one; a
            // restarted daemon counts its ticks from 0 again but stamps them later.
            if r.stamp_ns <= last_stamp_ns {
                continue;
            }
            let ticks = match last_tick {
                Some(t) if r.tick > t => r.tick - t,
                _ => 1,
            };
            last_stamp_ns = r.stamp_ns;
            delivery.record_ns(now.saturating_sub(r.stamp_ns));
            if r.state_stamp_ns != 0
                && let Some(&(_, published_ns)) =
                    sent.iter().find(|(stamp, _)| *stamp == r.state_stamp_ns)
            {
                latency.record_ns(now.saturating_sub(published_ns));
            }
            if ticks > 1 {
                gaps += 1;
            }
            last_tick = Some(r.tick);
            let estimate = body.step(&TrackedReference::from(r), ticks as f64 * tick_s);
            last_estimate = estimate.com;
            let fallen = body.stats().fallen;
            if fallen && !was_fallen {
                was_fallen = true;
                tracing::error!(t_s = estimate.time_s, "the robot fell");
            }
            seq += 1;
            // The state is stamped with the time it is valid at: the end of the tick the
            // reference was for (one period after its stamp, whatever the gap before it).
            let stamp = r.stamp_ns + (tick_s * 1e9) as u64;
            estimate_stamp_ns = Some(stamp);
            let flags = COM_STATE_VALID | if fallen { COM_STATE_FALLEN } else { 0 };
            states
                .send(&msg::ComState::new(seq, stamp, flags, &estimate.com, z_m))
                .map_err(|e| e.to_string())?;
            if sent.len() == sent.capacity() {
                sent.pop_front();
            }
            last_sent_ns = monotonic_now_ns();
            sent.push_back((stamp, last_sent_ns));
        }
    }

    let s = body.stats();
    let truth = body.true_state();
    let out = FakeRobotReport {
        references: s.steps,
        cop_violations: s.cop_violations,
        touchdowns: s.touchdowns,
        unreachable_steps: s.unreachable_steps,
        violations: s.cop_violations + s.unreachable_steps,
        fallen: s.fallen,
        fell_at_s: s.fell_at_s,
        min_capture_margin_m: s.min_capture_margin_m,
        first_violation: s.first_violation.map(|v| format!("{v:?}")),
        pushes: pushes_applied,
        reference_gaps: gaps,
        bad_versions,
        min_cop_margin_m: s.min_cop_margin_m,
        ipc_latency_us: PercentilesUs::of_histogram(&latency),
        reference_delivery_us: PercentilesUs::of_histogram(&delivery),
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
