//! CLOCK_MONOTONIC: reading it and sleeping until an absolute time on it; the thread's CPU
//! clock for the tick's work.
//!
//! Two functions rather than a trait: the schedule is pure and takes the time as a parameter,
//! so tests need no mock clock, and the loop calls these two directly.

use super::Errno;

const NS_PER_S: u64 = 1_000_000_000;

/// The current CLOCK_MONOTONIC time, ns (since an unspecified start, typically boot).
///
/// One `clock_gettime` (a vDSO call, no syscall on x86-64 with the tsc clocksource); never
/// allocates.
pub fn monotonic_now_ns() -> u64 {
    // SAFETY: an all-zero timespec is valid (plain integers, and padding fields on some
    // targets), and clock_gettime only writes through the pointer it is given.
    let mut ts: libc::timespec = unsafe { std::mem::zeroed() };
    // SAFETY: `ts` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    // CLOCK_MONOTONIC always exists on Linux and the pointer is valid, so this cannot fail.
    debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_MONOTONIC) failed");
    ts.tv_sec as u64 * NS_PER_S + ts.tv_nsec as u64
}

/// CPU time consumed by the calling thread, ns (`CLOCK_THREAD_CPUTIME_ID`): the difference of
/// two readings is the work done in between, without time spent preempted. A real syscall on
/// most systems (about a microsecond); never allocates.
pub fn thread_cpu_now_ns() -> u64 {
    // SAFETY: as in `monotonic_now_ns`.
    let mut ts: libc::timespec = unsafe { std::mem::zeroed() };
    // SAFETY: `ts` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    debug_assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as u64 * NS_PER_S + ts.tv_nsec as u64
}

/// Sleeps until the absolute CLOCK_MONOTONIC time `target_ns` (returns at once if it has
/// passed).
///
/// `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, ..)`, retried with the same target when a
/// signal interrupts it (`EINTR`), so interruptions never shift the schedule. Note that
/// `clock_nanosleep` returns the error number itself, not -1 with `errno`. Any other error
/// (`EINVAL`, impossible for a target computed from [`monotonic_now_ns`]) is returned.
/// Never allocates.
pub fn sleep_until_ns(target_ns: u64) -> Result<(), Errno> {
    // SAFETY: as in `monotonic_now_ns`.
    let mut ts: libc::timespec = unsafe { std::mem::zeroed() };
    ts.tv_sec = (target_ns / NS_PER_S) as libc::time_t;
    ts.tv_nsec = (target_ns % NS_PER_S) as libc::c_long;
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with
        // TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        match rc {
            0 => return Ok(()),
            libc::EINTR => continue,
            errno => return Err(Errno(errno)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_monotonic_clock_does_not_go_backwards() {
        let a = monotonic_now_ns();
        let b = monotonic_now_ns();
        assert!(b >= a);
        assert!(a > 0);
    }

    #[test]
    fn sleeping_until_a_target_returns_no_earlier_than_it() {
        // Only the lower bound is a logic property; how late it returns is never asserted.
        let target = monotonic_now_ns() + 1_000_000;
        sleep_until_ns(target).unwrap();
        assert!(monotonic_now_ns() >= target);
        // A target in the past returns at once without error.
        sleep_until_ns(target - 500_000).unwrap();
        sleep_until_ns(0).unwrap();
    }
}
