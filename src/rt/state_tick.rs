//! The schedule of a tick driven by the robot's state (`daemon.tick = "state"`), as pure
//! arithmetic on nanoseconds.
//!
//! The ticks keep the absolute grid of [`super::PeriodicSchedule`]: tick `i` has the target
//! `first_target_ns + i * period_ns`, and the controller's time is `tick_index * period_ns`
//! whatever starts a tick. What changes is *when* tick `i` runs. It owns the *window*
//! `[target - period / 2, target + period / 2)`:
//!
//! 1. the first state to arrive inside the window runs tick `i` at once
//!    ([`StateTickSchedule::on_state`], [`TickTrigger::State`]); its lateness `now - target`
//!    is in `[-period / 2, period / 2)`;
//! 2. a state arriving before the window opens (a second state in the same period, a burst)
//!    runs nothing: `on_state` returns `None`, the state is used by the next tick. At most one
//!    tick runs per window, so no burst of states makes two ticks of one period, and a state
//!    early by less than half a period cannot pull every later tick half a period early;
//! 3. if no state arrived when the window closes (`target + period / 2`: 1.5 periods after
//!    the previous tick when states come on the grid), the watchdog runs tick `i` on the clock
//!    ([`StateTickSchedule::on_deadline`], [`TickTrigger::Clock`]), counted in
//!    [`StateTickSchedule::clock_ticks`];
//! 4. a wake after the window of tick `i` (the daemon itself was not scheduled) skips ahead
//!    as the clock loop does: the tick run is the one whose window contains the wake (for a
//!    state) or whose window closed last (for the watchdog), each skipped tick counted in
//!    [`StateTickSchedule::missed_ticks`]. Tick indices never go back and never repeat.
//!
//! The loop that uses it sleeps until [`StateTickSchedule::window_opens_ns`], forgets the
//! notifications that came before, waits for a state notification until
//! [`StateTickSchedule::deadline_ns`], and hands the wake time to `on_state` or `on_deadline`.
//! The grid's phase is set once, by the caller's `first_target_ns`: the daemon puts it at the
//! arrival of the robot's first state, so that states arrive in the middle of their windows.
//! A robot that restarts with another phase is still followed as long as its states arrive
//! within half a period of the grid's targets; states arriving close to a window's edge with
//! jitter across it alternate between a state tick and a clock tick (counted).

use std::num::NonZeroU64;

use super::Wake;

/// What started a tick of a [`StateTickSchedule`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickTrigger {
    /// A state arrived inside the tick's window.
    State,
    /// The window closed without a state: the watchdog ran the tick on the clock.
    Clock,
}

/// The tick to run now and what started it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateWake {
    /// The tick, its lateness against its grid target (negative: run early by a state) and
    /// the ticks skipped.
    pub wake: Wake,
    /// A state or the watchdog.
    pub trigger: TickTrigger,
}

/// The absolute-time schedule of a state-driven loop with a clock watchdog; see the module
/// documentation. Pure (it never reads a clock), allocation-free and `Copy`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateTickSchedule {
    period_ns: u64,
    first_target_ns: u64,
    next_tick_index: u64,
    missed_ticks: u64,
    clock_ticks: u64,
}

impl StateTickSchedule {
    /// A schedule of period `period_ns` whose tick 0 is due at `first_target_ns` (absolute
    /// CLOCK_MONOTONIC time, ns; at least half a period after 0).
    pub fn new(period_ns: NonZeroU64, first_target_ns: u64) -> Self {
        Self {
            period_ns: period_ns.get(),
            first_target_ns,
            next_tick_index: 0,
            missed_ticks: 0,
            clock_ticks: 0,
        }
    }

    fn target_ns(&self, tick_index: u64) -> u64 {
        self.first_target_ns + tick_index * self.period_ns
    }

    fn half_period_ns(&self) -> u64 {
        self.period_ns / 2
    }

    /// The grid target of the next tick, ns.
    pub fn next_target_ns(&self) -> u64 {
        self.target_ns(self.next_tick_index)
    }

    /// When the next tick's window opens, ns: states arriving before it run no tick.
    pub fn window_opens_ns(&self) -> u64 {
        self.next_target_ns().saturating_sub(self.half_period_ns())
    }

    /// When the next tick's window closes, ns: without a state by then, the watchdog runs
    /// the tick on the clock.
    pub fn deadline_ns(&self) -> u64 {
        self.next_target_ns() + self.half_period_ns()
    }

    /// A state arrived at `now_ns`: the tick to run now, or `None` if the next tick's window
    /// has not opened yet (the state waits for the next tick).
    pub fn on_state(&mut self, now_ns: u64) -> Option<StateWake> {
        let opens_ns = self.window_opens_ns();
        if now_ns < opens_ns {
            return None;
        }
        let skipped_ticks = (now_ns - opens_ns) / self.period_ns;
        Some(StateWake {
            wake: self.run(now_ns, skipped_ticks),
            trigger: TickTrigger::State,
        })
    }

    /// The wait for a state ended without one at `now_ns`, at or after
    /// [`Self::deadline_ns`]: the tick the watchdog runs now (an earlier `now_ns` is taken as
    /// the deadline itself).
    pub fn on_deadline(&mut self, now_ns: u64) -> StateWake {
        let skipped_ticks = now_ns.saturating_sub(self.deadline_ns()) / self.period_ns;
        self.clock_ticks += 1;
        StateWake {
            wake: self.run(now_ns, skipped_ticks),
            trigger: TickTrigger::Clock,
        }
    }

    fn run(&mut self, now_ns: u64, skipped_ticks: u64) -> Wake {
        let tick_index = self.next_tick_index + skipped_ticks;
        self.missed_ticks += skipped_ticks;
        self.next_tick_index = tick_index + 1;
        // Two's-complement difference: exact for |now - target| < 2^63 ns.
        let lateness_ns = now_ns.wrapping_sub(self.target_ns(tick_index)) as i64;
        Wake {
            tick_index,
            lateness_ns,
            skipped_ticks,
            next_target_ns: self.next_target_ns(),
        }
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The logical index of the next tick.
    pub fn next_tick_index(&self) -> u64 {
        self.next_tick_index
    }

    /// Ticks skipped since construction (the sum of [`Wake::skipped_ticks`]).
    pub fn missed_ticks(&self) -> u64 {
        self.missed_ticks
    }

    /// Ticks the watchdog ran on the clock since construction.
    pub fn clock_ticks(&self) -> u64 {
        self.clock_ticks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 5_000_000;
    const T0: u64 = 1_000_000_000;

    fn schedule() -> StateTickSchedule {
        StateTickSchedule::new(NonZeroU64::new(P).unwrap(), T0)
    }

    /// Runs the loop's logic over state arrival times (sorted), as the daemon's loop does:
    /// arrivals before the window are absorbed, the first in the window runs the tick, a
    /// window without one closes with a clock tick. Returns the wakes until `end_ns`.
    fn drive(s: &mut StateTickSchedule, arrivals: &[u64], end_ns: u64) -> Vec<StateWake> {
        let mut wakes = Vec::new();
        let mut next = 0;
        while s.deadline_ns() <= end_ns {
            // Skip the arrivals before the window opens (the loop forgets their notifications).
            while next < arrivals.len() && arrivals[next] < s.window_opens_ns() {
                assert_eq!(
                    s.on_state(arrivals[next]),
                    None,
                    "an early state ran a tick"
                );
                next += 1;
            }
            if next < arrivals.len() && arrivals[next] < s.deadline_ns() {
                wakes.push(s.on_state(arrivals[next]).unwrap());
                next += 1;
            } else {
                let deadline = s.deadline_ns();
                wakes.push(s.on_deadline(deadline));
            }
        }
        wakes
    }

    fn assert_consecutive(wakes: &[StateWake]) {
        for (i, w) in wakes.iter().enumerate() {
            assert_eq!(w.wake.tick_index, i as u64, "{w:?}");
            assert_eq!(w.wake.skipped_ticks, 0, "{w:?}");
        }
    }

    #[test]
    fn a_state_every_period_runs_every_tick_at_its_arrival() {
        let mut s = schedule();
        // Each state 90 us after its grid target.
        let arrivals: Vec<u64> = (0..100).map(|i| T0 + i * P + 90_000).collect();
        let wakes = drive(&mut s, &arrivals, T0 + 99 * P + P / 2);
        assert_eq!(wakes.len(), 100);
        assert_consecutive(&wakes);
        for w in &wakes {
            assert_eq!(w.trigger, TickTrigger::State);
            assert_eq!(w.wake.lateness_ns, 90_000);
        }
        assert_eq!((s.clock_ticks(), s.missed_ticks()), (0, 0));
    }

    #[test]
    fn jittered_states_within_half_a_period_run_one_tick_each() {
        let mut s = schedule();
        // Deterministic jitter in (-2.4 ms, +2.4 ms).
        let jitter = |i: u64| ((i * 7919) % 4_800_000) as i64 - 2_400_000;
        let arrivals: Vec<u64> = (0..1000)
            .map(|i| (T0 + i * P).saturating_add_signed(jitter(i)))
            .collect();
        let wakes = drive(&mut s, &arrivals, T0 + 999 * P + P / 2);
        assert_eq!(wakes.len(), 1000);
        assert_consecutive(&wakes);
        for (i, w) in wakes.iter().enumerate() {
            assert_eq!(w.trigger, TickTrigger::State);
            assert_eq!(w.wake.lateness_ns, jitter(i as u64));
        }
        assert_eq!(s.clock_ticks(), 0);
    }

    #[test]
    fn missing_states_are_replaced_by_clock_ticks_at_the_window_end() {
        let mut s = schedule();
        // States for ticks 0..10 and 15..20; ticks 10..15 get none.
        let arrivals: Vec<u64> = (0..20)
            .filter(|i| !(10..15).contains(i))
            .map(|i| T0 + i * P + 50_000)
            .collect();
        let wakes = drive(&mut s, &arrivals, T0 + 19 * P + P / 2);
        assert_eq!(wakes.len(), 20);
        assert_consecutive(&wakes);
        for (i, w) in wakes.iter().enumerate() {
            if (10..15).contains(&i) {
                assert_eq!(w.trigger, TickTrigger::Clock, "tick {i}");
                assert_eq!(
                    w.wake.lateness_ns,
                    (P / 2) as i64,
                    "1.5 periods after the last"
                );
            } else {
                assert_eq!(w.trigger, TickTrigger::State, "tick {i}");
            }
        }
        assert_eq!((s.clock_ticks(), s.missed_ticks()), (5, 0));
    }

    #[test]
    fn a_burst_of_states_runs_one_tick_per_window() {
        let mut s = schedule();
        let mut arrivals: Vec<u64> = (0..10).map(|i| T0 + i * P + 100_000).collect();
        // Ticks 3 and 6 get four states each, 0.2 ms apart, and tick 8 a second state 1.9 ms
        // after its first (still inside its window, but after the tick ran).
        for k in 1..4 {
            arrivals.push(T0 + 3 * P + 100_000 + k * 200_000);
            arrivals.push(T0 + 6 * P + 100_000 + k * 200_000);
        }
        arrivals.push(T0 + 8 * P + 2_000_000);
        arrivals.sort_unstable();
        let wakes = drive(&mut s, &arrivals, T0 + 9 * P + P / 2);
        assert_eq!(wakes.len(), 10);
        assert_consecutive(&wakes);
        assert!(wakes.iter().all(|w| w.trigger == TickTrigger::State));
        assert!(wakes.iter().all(|w| w.wake.lateness_ns == 100_000));
        assert_eq!(s.clock_ticks(), 0);
    }

    #[test]
    fn an_early_state_neither_runs_a_tick_nor_shifts_the_later_ones() {
        let mut s = schedule();
        let w = s.on_state(T0 + 10_000).unwrap();
        assert_eq!((w.wake.tick_index, w.wake.lateness_ns), (0, 10_000));
        // A second state 1 ms later: tick 1's window opens at T0 + P/2.
        assert_eq!(s.on_state(T0 + 1_010_000), None);
        assert_eq!(s.window_opens_ns(), T0 + P / 2);
        // The regular state of tick 1 runs it on time.
        let w = s.on_state(T0 + P + 10_000).unwrap();
        assert_eq!((w.wake.tick_index, w.wake.lateness_ns), (1, 10_000));
        // A state just inside the window runs its tick early.
        let w = s.on_state(T0 + 2 * P - P / 2).unwrap();
        assert_eq!(
            (w.wake.tick_index, w.wake.lateness_ns),
            (2, -((P / 2) as i64))
        );
        assert_eq!(w.wake.late_ns(), 0);
    }

    #[test]
    fn states_jittering_across_a_window_edge_alternate_with_clock_ticks() {
        let mut s = schedule();
        // A robot whose phase is half a period off the grid, 10 us of jitter either side.
        let arrivals: Vec<u64> = (0..20)
            .map(|i| T0 + i * P + P / 2 + if i % 2 == 0 { 0 } else { 20_000 } - 10_000)
            .collect();
        let wakes = drive(&mut s, &arrivals, T0 + 19 * P + P / 2);
        // Never a skipped tick nor two in a window; every other tick on the clock.
        assert_eq!(wakes.len(), 20);
        assert_consecutive(&wakes);
        for (i, w) in wakes.iter().enumerate() {
            let expected = if i % 2 == 0 {
                TickTrigger::State
            } else {
                TickTrigger::Clock
            };
            assert_eq!(w.trigger, expected, "tick {i}");
        }
        assert_eq!((s.clock_ticks(), s.missed_ticks()), (10, 0));
    }

    #[test]
    fn a_late_wake_skips_ahead_on_the_grid() {
        let mut s = schedule();
        s.on_state(T0);
        // The daemon was not scheduled for 3.2 periods; a state is pending when it wakes.
        let now = T0 + P + 3 * P + P / 5;
        let w = s.on_state(now).unwrap();
        assert_eq!(w.wake.tick_index, 4, "the tick whose window holds the wake");
        assert_eq!(w.wake.skipped_ticks, 3);
        assert_eq!(w.wake.lateness_ns, (P / 5) as i64);
        assert_eq!(w.wake.next_target_ns, T0 + 5 * P);
        assert_eq!(s.missed_ticks(), 3);
        // The watchdog woken 2.3 periods after its deadline runs the tick whose window closed
        // last and counts the ones before it.
        let deadline = s.deadline_ns();
        let w = s.on_deadline(deadline + 2 * P + 3 * P / 10);
        assert_eq!(w.trigger, TickTrigger::Clock);
        assert_eq!((w.wake.tick_index, w.wake.skipped_ticks), (7, 2));
        assert_eq!(w.wake.lateness_ns, (P / 2 + 3 * P / 10) as i64);
        assert_eq!((s.missed_ticks(), s.clock_ticks()), (5, 1));
        assert_eq!(s.next_tick_index(), 8);
    }

    #[test]
    fn no_drift_over_a_million_ticks_of_mixed_triggers() {
        let mut s = schedule();
        let mut expected = 0;
        let (mut clock, mut missed) = (0, 0);
        for i in 0..1_000_000u64 {
            let target = s.next_target_ns();
            assert_eq!(target, T0 + s.next_tick_index() * P);
            let w = match i % 100 {
                // Every 100th tick without a state, every 1000th wake 2 periods late.
                99 => s.on_deadline(s.deadline_ns()),
                _ if i % 1000 == 500 => s.on_state(target + 2 * P + 1000).unwrap(),
                _ => s
                    .on_state(
                        target.saturating_add_signed((i * 7919 % 4_000_000) as i64 - 2_000_000),
                    )
                    .unwrap(),
            };
            assert_eq!(w.wake.tick_index, expected + w.wake.skipped_ticks);
            expected = w.wake.tick_index + 1;
            missed += w.wake.skipped_ticks;
            clock += u64::from(w.trigger == TickTrigger::Clock);
            assert!(w.wake.lateness_ns.unsigned_abs() <= P / 2 + 1000);
        }
        assert_eq!((clock, missed), (10_000, 2 * 1000));
        assert_eq!((s.clock_ticks(), s.missed_ticks()), (clock, missed));
        assert_eq!(s.next_target_ns(), T0 + (1_000_000 + missed) * P);
    }
}
