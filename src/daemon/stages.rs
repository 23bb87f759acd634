//! Where a tick's time goes: the tick cut into named stages, each timed on the monotonic
//! clock (wall time, preemption included) into a fixed-size histogram, for the daemon's
//! report (`tick_stages_us`). Allocation-free after [`StageTiming::new`]; nothing formats.
//!
//! The stages, in the order the tick runs them ([`DaemonCycle::run`](super::DaemonCycle::run)):
//! each input topic drained and its samples passed through the core's policies (commands,
//! states, footstep plans, goals), the core's tick (the replan
//! and its QP, the interpolation, the guard), the reference written to shared memory, its
//! readers notified, the work after the publish (the NMPC's preparation, the recording's
//! entry, the statistics), and, on the ticks that publish it, the status.

use serde::{Deserialize, Serialize};

use crate::report::PercentilesUs;
use crate::rt::LatencyHistogram;

/// One stage of the tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The velocity commands drained and offered to the core.
    Commands,
    /// The CoM states drained and offered to the core.
    States,
    /// The footstep plans drained and offered to the core.
    Plans,
    /// The goals drained and offered to the core.
    Goals,
    /// `DaemonCore::tick`: watchdogs, the replan with its QP, the interpolation, the guard.
    Core,
    /// The reference loaned, written and sent (iceoryx2's publish, without the notification).
    Reference,
    /// The reference's readers notified (one datagram per listener).
    Notify,
    /// After the publish: the NMPC's preparation, the recording's entry, the statistics.
    AfterPublish,
    /// The status (and the robot description) built and published, on the ticks it is due.
    Status,
}

impl Stage {
    /// Every stage, in the order the tick runs them.
    pub const ALL: [Stage; 9] = [
        Stage::Commands,
        Stage::States,
        Stage::Plans,
        Stage::Goals,
        Stage::Core,
        Stage::Reference,
        Stage::Notify,
        Stage::AfterPublish,
        Stage::Status,
    ];
}

/// A histogram per stage and one of the whole tick's wall time, for a run.
#[derive(Debug, Clone)]
pub struct StageTiming {
    stages: [LatencyHistogram; Stage::ALL.len()],
    /// The tick's wall time, its start to the status's end.
    wall: LatencyHistogram,
}

impl Default for StageTiming {
    fn default() -> Self {
        Self::new()
    }
}

impl StageTiming {
    /// Empty histograms (allocated here, once).
    pub fn new() -> Self {
        Self {
            stages: std::array::from_fn(|_| LatencyHistogram::new()),
            wall: LatencyHistogram::new(),
        }
    }

    /// The histogram of `stage`.
    pub fn stage(&self, stage: Stage) -> &LatencyHistogram {
        &self.stages[stage as usize]
    }

    /// The histogram of the whole tick's wall time.
    pub fn wall(&self) -> &LatencyHistogram {
        &self.wall
    }
}

/// The laps of one tick, started at its wake-up: each [`Laps::lap`] records the time since
/// the previous one into its stage's histogram.
#[derive(Debug, Clone, Copy)]
pub struct Laps {
    tick_start_ns: u64,
    last_ns: u64,
}

impl Laps {
    /// Starts timing a tick at `now_ns` (monotonic).
    pub fn start(now_ns: u64) -> Self {
        Self {
            tick_start_ns: now_ns,
            last_ns: now_ns,
        }
    }

    /// Ends `stage` at `now_ns` (monotonic): records the time since the previous lap.
    pub fn lap(&mut self, timing: &mut StageTiming, stage: Stage, now_ns: u64) {
        let ns = now_ns.saturating_sub(self.last_ns);
        timing.stages[stage as usize].record_ns(ns);
        self.last_ns = now_ns;
    }

    /// Ends the tick at `now_ns`: records its wall time.
    pub fn finish(self, timing: &mut StageTiming, now_ns: u64) {
        timing
            .wall
            .record_ns(now_ns.saturating_sub(self.tick_start_ns));
    }
}

/// p50 / p99 / max of each stage's wall time over a run, µs (the daemon's report,
/// `tick_stages_us`). `status` counts only the ticks that published one.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StagesUs {
    /// The whole tick, its start to the status's end.
    pub wall: PercentilesUs,
    /// [`Stage::Commands`].
    pub commands: PercentilesUs,
    /// [`Stage::States`].
    pub states: PercentilesUs,
    /// [`Stage::Plans`].
    pub plans: PercentilesUs,
    /// [`Stage::Goals`].
    pub goals: PercentilesUs,
    /// [`Stage::Core`].
    pub core: PercentilesUs,
    /// [`Stage::Reference`].
    pub reference: PercentilesUs,
    /// [`Stage::Notify`].
    pub notify: PercentilesUs,
    /// [`Stage::AfterPublish`].
    pub after_publish: PercentilesUs,
    /// [`Stage::Status`], on the ticks that publish it.
    pub status: PercentilesUs,
}

impl StagesUs {
    /// The percentiles of a run's histograms.
    pub fn of(timing: &StageTiming) -> Self {
        let p = |s| PercentilesUs::of_histogram(timing.stage(s));
        Self {
            wall: PercentilesUs::of_histogram(timing.wall()),
            commands: p(Stage::Commands),
            states: p(Stage::States),
            plans: p(Stage::Plans),
            goals: p(Stage::Goals),
            core: p(Stage::Core),
            reference: p(Stage::Reference),
            notify: p(Stage::Notify),
            after_publish: p(Stage::AfterPublish),
            status: p(Stage::Status),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laps_go_to_their_stages_and_the_wall_time_spans_the_tick() {
        let mut timing = StageTiming::new();
        for k in 0..100u64 {
            let t0 = 1_000_000 + k * 5_000_000;
            let mut laps = Laps::start(t0);
            laps.lap(&mut timing, Stage::Commands, t0 + 1_000);
            laps.lap(&mut timing, Stage::States, t0 + 1_000);
            laps.lap(&mut timing, Stage::Plans, t0 + 1_000);
            laps.lap(&mut timing, Stage::Goals, t0 + 2_000);
            laps.lap(&mut timing, Stage::Core, t0 + 52_000);
            laps.lap(&mut timing, Stage::Reference, t0 + 56_000);
            laps.lap(&mut timing, Stage::Notify, t0 + 60_000);
            laps.lap(&mut timing, Stage::AfterPublish, t0 + 61_000);
            if k % 10 == 0 {
                laps.lap(&mut timing, Stage::Status, t0 + 71_000);
                laps.finish(&mut timing, t0 + 71_000);
            } else {
                laps.finish(&mut timing, t0 + 61_000);
            }
        }
        let s = StagesUs::of(&timing);
        assert_eq!(timing.stage(Stage::Core).count(), 100);
        assert_eq!(timing.stage(Stage::Status).count(), 10);
        assert!((s.commands.p50 - 1.0).abs() <= 1.0, "{s:?}");
        // A lap ending where the previous one did took no time.
        assert_eq!(s.states.max, 0.0, "{s:?}");
        assert!((s.goals.p50 - 1.0).abs() <= 1.0, "{s:?}");
        assert!((s.core.p50 - 50.0).abs() <= 1.0, "{s:?}");
        assert!((s.reference.p50 - 4.0).abs() <= 1.0, "{s:?}");
        assert!((s.notify.p50 - 4.0).abs() <= 1.0, "{s:?}");
        assert!((s.status.p50 - 10.0).abs() <= 1.0, "{s:?}");
        assert!((s.wall.p50 - 61.0).abs() <= 1.0, "{s:?}");
        assert!((s.wall.max - 71.0).abs() <= 1.0, "{s:?}");
    }

    #[test]
    fn a_stage_never_run_reads_as_zeros() {
        let s = StagesUs::of(&StageTiming::new());
        assert_eq!(s.status, PercentilesUs::default());
    }
}
