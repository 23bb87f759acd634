//! The skip-ahead overrun policy of the periodic loop, as pure arithmetic on nanoseconds.
//!
//! Tick `i` has the absolute target `first_target_ns + i * period_ns`. The loop sleeps until
//! [`PeriodicSchedule::next_target_ns`], reads the clock, and hands the wake time to
//! [`PeriodicSchedule::on_wake`], which
//!
//! 1. records the lateness `now - target` of the target it slept for (the quantity cyclictest
//!    reports),
//! 2. advances the target by one period, and
//! 3. if `now` has already reached that next target, skips ahead `k` whole periods to the first
//!    target after `now`, counting `k` missed ticks.
//!
//! The loop therefore never bursts through missed ticks (at most one tick runs per wake) and
//! stays aligned to the phase of the first target: targets are always `first + i * period`,
//! never `wake + period`, so nothing drifts.
//!
//! The tick run by a wake is the *latest* tick whose target has passed, so after `k` skipped
//! ticks the controller's tick counter advances by `1 + k` and controller time
//! (`tick_index * period_ns`) stays within one period behind wall time.
//!
//! This is the formula of the real-time notes (§3), with one boundary made explicit: a wake
//! exactly on the next target (`now == next`) skips to the one after it, because that tick's
//! time has come; the notes' strict `now > next` would run the late tick now and the next one
//! immediately after, a burst of two.

use std::num::NonZeroU64;

/// The absolute-time schedule of a periodic loop with the skip-ahead overrun policy.
///
/// Pure: it never reads a clock; every method takes the wake time as a parameter, so tests
/// drive it with a simulated clock. Allocation-free and `Copy`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeriodicSchedule {
    period_ns: u64,
    first_target_ns: u64,
    /// Target of the tick `next_tick_index`.
    next_target_ns: u64,
    next_tick_index: u64,
    missed_ticks: u64,
}

/// What one wake-up means: the tick to run now and how late the wake was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// Logical index of the tick to run now (tick 0 has the first target). Consecutive wakes
    /// advance it by `1 + skipped_ticks`.
    pub tick_index: u64,
    /// Wake time minus the target slept for, ns. Negative only if the caller woke early (an
    /// absolute `clock_nanosleep` never does). Includes the skipped periods.
    pub lateness_ns: i64,
    /// Ticks skipped by this wake (their targets passed without running), 0 when on time.
    pub skipped_ticks: u64,
    /// The absolute target of the next wake, ns.
    pub next_target_ns: u64,
}

impl Wake {
    /// Lateness clamped at 0, ns: the sample for [`crate::rt::stats`].
    pub fn late_ns(&self) -> u64 {
        self.lateness_ns.max(0) as u64
    }
}

impl PeriodicSchedule {
    /// A schedule of period `period_ns` whose tick 0 is due at `first_target_ns` (absolute
    /// CLOCK_MONOTONIC time, ns).
    pub fn new(period_ns: NonZeroU64, first_target_ns: u64) -> Self {
        Self {
            period_ns: period_ns.get(),
            first_target_ns,
            next_target_ns: first_target_ns,
            next_tick_index: 0,
            missed_ticks: 0,
        }
    }

    /// Handles a wake-up at `now_ns` (absolute, ns; read right after the sleep returned) and
    /// returns the tick to run now. See the module documentation for the policy.
    pub fn on_wake(&mut self, now_ns: u64) -> Wake {
        let target_ns = self.next_target_ns;
        // Two's-complement difference: exact for |now - target| < 2^63 ns (292 years).
        let lateness_ns = now_ns.wrapping_sub(target_ns) as i64;
        let mut tick_index = self.next_tick_index;
        let mut next_ns = target_ns + self.period_ns;
        let mut skipped_ticks = 0;
        if now_ns >= next_ns {
            // k = floor((now - next) / P) + 1 periods: the first target strictly after `now`.
            skipped_ticks = (now_ns - next_ns) / self.period_ns + 1;
            next_ns += skipped_ticks * self.period_ns;
            tick_index += skipped_ticks;
            self.missed_ticks += skipped_ticks;
        }
        self.next_target_ns = next_ns;
        self.next_tick_index = tick_index + 1;
        Wake {
            tick_index,
            lateness_ns,
            skipped_ticks,
            next_target_ns: next_ns,
        }
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The absolute target of tick 0, ns.
    pub fn first_target_ns(&self) -> u64 {
        self.first_target_ns
    }

    /// The absolute target to sleep until next, ns.
    pub fn next_target_ns(&self) -> u64 {
        self.next_target_ns
    }

    /// The logical index of the tick due at [`Self::next_target_ns`].
    pub fn next_tick_index(&self) -> u64 {
        self.next_tick_index
    }

    /// Ticks skipped since construction (the sum of [`Wake::skipped_ticks`]).
    pub fn missed_ticks(&self) -> u64 {
        self.missed_ticks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 5_000_000;
    const T0: u64 = 1_000_000_000;

    fn schedule() -> PeriodicSchedule {
        PeriodicSchedule::new(NonZeroU64::new(P).unwrap(), T0)
    }

    #[test]
    fn on_time_wakes_run_consecutive_ticks() {
        let mut s = schedule();
        for i in 0..10 {
            let w = s.on_wake(T0 + i * P);
            assert_eq!(w.tick_index, i);
            assert_eq!(w.lateness_ns, 0);
            assert_eq!(w.skipped_ticks, 0);
            assert_eq!(w.next_target_ns, T0 + (i + 1) * P);
        }
        assert_eq!(s.missed_ticks(), 0);
        assert_eq!(s.next_tick_index(), 10);
        assert_eq!(s.next_target_ns(), T0 + 10 * P);
    }

    #[test]
    fn a_wake_late_within_a_period_skips_nothing() {
        let mut s = schedule();
        s.on_wake(T0);
        let w = s.on_wake(T0 + P + 4_999_999);
        assert_eq!(w.tick_index, 1);
        assert_eq!(w.lateness_ns, 4_999_999);
        assert_eq!(w.skipped_ticks, 0);
        assert_eq!(w.next_target_ns, T0 + 2 * P);
        // The next wake is on time again: no drift from the late one.
        let w = s.on_wake(T0 + 2 * P + 17);
        assert_eq!((w.tick_index, w.lateness_ns), (2, 17));
    }

    #[test]
    fn a_wake_several_periods_late_skips_ahead_phase_aligned() {
        let mut s = schedule();
        s.on_wake(T0); // tick 0; tick 1 is due at T0 + P
        // Wake 3.5 periods after tick 1's target: ticks 1, 2, 3 have passed, 4 has not.
        let now = T0 + P + 3 * P + P / 2;
        let w = s.on_wake(now);
        assert_eq!(w.lateness_ns, (3 * P + P / 2) as i64);
        assert_eq!(w.skipped_ticks, 3);
        assert_eq!(w.tick_index, 4, "runs the latest tick whose target passed");
        assert_eq!(
            w.next_target_ns,
            T0 + 5 * P,
            "next target stays on the phase grid"
        );
        assert!(w.next_target_ns > now && w.next_target_ns - now <= P);
        assert_eq!(s.missed_ticks(), 3);
        assert_eq!(s.next_tick_index(), 5);
        // Controller time equals wall time to within one period.
        let controller_ns = T0 + w.tick_index * P;
        assert!(controller_ns <= now && now - controller_ns < P);
        // Then on time again, counter advancing by one.
        let w = s.on_wake(T0 + 5 * P + 3);
        assert_eq!((w.tick_index, w.skipped_ticks, w.lateness_ns), (5, 0, 3));
        assert_eq!(s.missed_ticks(), 3);
    }

    #[test]
    fn a_wake_exactly_on_the_next_target_skips_one() {
        let mut s = schedule();
        let w = s.on_wake(T0 + P);
        assert_eq!((w.tick_index, w.skipped_ticks), (1, 1));
        assert_eq!(w.next_target_ns, T0 + 2 * P);
        let w = s.on_wake(T0 + 3 * P - 1);
        assert_eq!((w.tick_index, w.skipped_ticks), (2, 0));
    }

    #[test]
    fn an_early_wake_reports_negative_lateness_and_runs_its_tick() {
        let mut s = schedule();
        let w = s.on_wake(T0 - 250);
        assert_eq!((w.tick_index, w.lateness_ns, w.skipped_ticks), (0, -250, 0));
        assert_eq!(w.late_ns(), 0);
        assert_eq!(s.next_target_ns(), T0 + P);
    }

    #[test]
    fn no_drift_over_a_million_ticks() {
        let mut s = schedule();
        let n = 1_000_000u64;
        let mut missed = 0;
        let mut expected_tick = 0;
        for i in 0..n {
            let target = s.next_target_ns();
            assert_eq!(target, T0 + s.next_tick_index() * P);
            // Deterministic jitter below a period, and every 1000th wake 2.2 periods late.
            let late = if i % 1000 == 999 {
                2 * P + P / 5
            } else {
                (i * 7919) % 400_000
            };
            let w = s.on_wake(target + late);
            assert_eq!(w.lateness_ns, late as i64);
            assert_eq!(w.tick_index, expected_tick + w.skipped_ticks);
            expected_tick = w.tick_index + 1;
            missed += w.skipped_ticks;
        }
        assert_eq!(missed, 2 * (n / 1000));
        assert_eq!(s.missed_ticks(), missed);
        assert_eq!(s.next_tick_index(), n + missed);
        assert_eq!(
            s.next_target_ns(),
            T0 + (n + missed) * P,
            "exactly on the grid"
        );
    }
}
