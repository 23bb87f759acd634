//! Real-time building blocks of the daemon's 5 ms loop.
//!
//! The daemon loop itself lives elsewhere; this module owns the small pieces it is built from,
//! one purpose per file:
//!
//! - [`clock`]: the only two syscalls of the hot loop, [`monotonic_now_ns`] (CLOCK_MONOTONIC)
//!   and [`sleep_until_ns`] (an absolute `clock_nanosleep`, retried on `EINTR` with the same
//!   target so the loop never drifts).
//! - [`schedule`]: [`PeriodicSchedule`], the pure skip-ahead overrun policy. It takes the wake
//!   time as a parameter, reads no clock, and says which logical tick to run now, so controller
//!   time stays equal to wall time after missed ticks.
//! - [`state_tick`]: [`StateTickSchedule`], the same grid for a tick started by the arrival of
//!   the robot's state, with a clock watchdog (`daemon.tick = "state"`); pure as well.
//! - [`setup`]: best-effort real-time setup ([`RtSettings`] → [`apply`] → [`RtSetupOutcome`]):
//!   SCHED_FIFO, `mlockall`, CPU pinning and timer slack. A refused step is reported, never
//!   fatal; the outcome packs into a `u32` for a status message and renders warnings for the log.
//! - [`stats`]: allocation-free statistics, a [`SlidingWindow`] for the 10 Hz status message
//!   and a [`LatencyHistogram`] for whole-run reports.
//!
//! Nothing here allocates after construction ([`stats`] and [`schedule`] are checked by a
//! counting allocator in `tests/alloc/rt_alloc.rs`), and nothing here logs: [`setup`] returns what
//! happened and the caller logs it with `tracing`, outside the loop.
//!
//! Linux only: the syscalls are Linux's (`prctl(PR_SET_TIMERSLACK)`, per-thread
//! `sched_setscheduler(0, ..)`). What this VM can and cannot do, with measured latencies, is in
//! the project's real-time notes; `scripts/live.py cyclictest` measures the machine the
//! daemon will run on.
//!
//! A sketch of the loop these pieces are meant for (not compiled: the controller is elsewhere):
//!
//! ```ignore
//! const PERIOD_NS: NonZeroU64 = NonZeroU64::new(5_000_000).unwrap();
//! settings.rt.validate()?;                          // at load time, naming the bad key
//! let outcome = rt::apply(&settings.rt);            // once, on the RT thread, after allocating
//! for w in outcome.warnings() { tracing::warn!("{w}"); }
//! status.rt_setup_bits = outcome.to_bits();
//! let start_ns = rt::monotonic_now_ns() + PERIOD_NS.get();
//! let mut schedule = PeriodicSchedule::new(PERIOD_NS, start_ns);
//! let mut window = SlidingWindow::<STATUS_WINDOW_LEN>::new();
//! loop {
//!     rt::sleep_until_ns(schedule.next_target_ns())?;
//!     let wake = schedule.on_wake(rt::monotonic_now_ns());
//!     controller.step(wake.tick_index, &input, &mut output);
//!     window.record_ns(wake.late_ns());
//! }
//! ```

pub mod clock;
pub mod schedule;
pub mod setup;
pub mod state_tick;
pub mod stats;

pub use clock::{monotonic_now_ns, sleep_until_ns, thread_cpu_now_ns};
pub use schedule::{PeriodicSchedule, Wake};
pub use setup::{
    RtSettings, RtSettingsError, RtSetupOutcome, RtSetupWarning, RtStep, StepKind, StepOutcome,
    apply,
};
pub use state_tick::{StateTickSchedule, StateWake, TickTrigger};
pub use stats::{LatencyHistogram, Percentiles, STATUS_WINDOW_LEN, SlidingWindow, nearest_rank};

use std::fmt;

/// An OS error number (`errno`), as returned by a refused syscall.
///
/// `Copy` and allocation-free, so it can travel through the hot loop; [`Errno::name`] and its
/// `Display` never allocate either.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Errno(pub i32);

impl Errno {
    /// The errno left by the last failed libc call on this thread (0 if none is recorded).
    pub fn last() -> Self {
        Self(std::io::Error::last_os_error().raw_os_error().unwrap_or(0))
    }

    /// The symbolic name (`"EPERM"`) of the error numbers these syscalls can return, or `None`.
    pub fn name(self) -> Option<&'static str> {
        Some(match self.0 {
            libc::EPERM => "EPERM",
            libc::ESRCH => "ESRCH",
            libc::EINTR => "EINTR",
            libc::EAGAIN => "EAGAIN",
            libc::ENOMEM => "ENOMEM",
            libc::EFAULT => "EFAULT",
            libc::EINVAL => "EINVAL",
            libc::ENOSYS => "ENOSYS",
            libc::ENOTSUP => "ENOTSUP",
            _ => return None,
        })
    }
}

impl fmt::Display for Errno {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(name) => f.write_str(name),
            None => write!(f, "errno {}", self.0),
        }
    }
}
