//! Best-effort real-time setup of the loop thread: SCHED_FIFO, `mlockall`, CPU pinning and
//! timer slack.
//!
//! Every step is optional and none is fatal: [`apply`] tries the requested steps, records each
//! as [`StepOutcome::Applied`], [`StepOutcome::Skipped`] (not requested) or
//! [`StepOutcome::Refused`] (with the errno), and never panics. This is what ros2_control and
//! dora do: warn and keep running, and report the outcome in a status message
//! ([`RtSetupOutcome::to_bits`]) so a non-RT run is visible rather than silent. The caller logs
//! [`RtSetupOutcome::warnings`] with `tracing`, outside the loop.
//!
//! Call [`apply`] **from the loop thread** (scheduling policy, affinity and timer slack are
//! per-thread) **after the large buffers are allocated** (`MCL_FUTURE` locks later allocations
//! too, which then fail with `ENOMEM` beyond `RLIMIT_MEMLOCK` for unprivileged users), and run a
//! warm-up tick so the stack pages the loop uses are faulted in and locked.

use std::fmt;
use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, Deserializer, Unexpected, Visitor};

use super::Errno;

/// The `[rt]` table of the daemon configuration.
///
/// Unknown keys are rejected; missing keys take the defaults below. In a file, `false` turns
/// off a step that is on by default (`fifo_priority = false`, `timer_slack_ns = false`), since
/// TOML has no null.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RtSettings {
    /// SCHED_FIFO priority (1..=99) of the loop thread, or `None` to stay SCHED_OTHER.
    /// Default 50, the priority ros2_control's controller manager and `dora daemon --rt` use:
    /// with one RT thread on the machine any FIFO priority preempts every SCHED_OTHER task
    /// (that, not the level, is what cut the p99 under load from milliseconds to 27 µs in the
    /// measurements), and 50 leaves room above for threads that must preempt the controller
    /// (a fieldbus or IPC thread, or the kernel's per-CPU threads at 99).
    #[serde(deserialize_with = "int_or_false")]
    pub fifo_priority: Option<u8>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`, so no page fault lands in the loop. Default true.
    pub lock_memory: bool,
    /// Pin the loop thread to this CPU (0-based), or `None` (the default) to leave the affinity
    /// alone. Measured to help little on VMs, whose vCPUs are not real cores.
    #[serde(deserialize_with = "int_or_false")]
    pub cpu: Option<usize>,
    /// Timer slack of the loop thread, ns (`prctl(PR_SET_TIMERSLACK)`), or `None` to keep the
    /// inherited one (50 µs by default). Default 1 ns: it cut the SCHED_OTHER median lateness
    /// from 72 to 6.6 µs; SCHED_FIFO threads have no slack, so it matters for the fallback.
    #[serde(deserialize_with = "int_or_false")]
    pub timer_slack_ns: Option<u64>,
}

/// The default SCHED_FIFO priority, see [`RtSettings::fifo_priority`].
pub const DEFAULT_FIFO_PRIORITY: u8 = 50;

impl Default for RtSettings {
    fn default() -> Self {
        Self {
            fifo_priority: Some(DEFAULT_FIFO_PRIORITY),
            lock_memory: true,
            cpu: None,
            timer_slack_ns: Some(1),
        }
    }
}

impl RtSettings {
    /// Settings that request nothing: [`apply`] returns all steps [`StepOutcome::Skipped`].
    pub const NONE: Self = Self {
        fifo_priority: None,
        lock_memory: false,
        cpu: None,
        timer_slack_ns: None,
    };

    /// Checks the ranges that deserialization cannot, naming the offending key.
    pub fn validate(&self) -> Result<(), RtSettingsError> {
        self.validate_in("rt")
    }

    /// As [`Self::validate`] for the same keys in the table `table` (`fake_robot_rt`).
    pub fn validate_in(&self, table: &'static str) -> Result<(), RtSettingsError> {
        if let Some(value) = self.fifo_priority
            && !(1..=99).contains(&value)
        {
            return Err(RtSettingsError::FifoPriorityOutOfRange { table, value });
        }
        if let Some(value) = self.cpu
            && value >= CPU_SETSIZE
        {
            return Err(RtSettingsError::CpuOutOfRange { table, value });
        }
        if self.timer_slack_ns == Some(0) {
            return Err(RtSettingsError::ZeroTimerSlack { table });
        }
        Ok(())
    }
}

/// CPU_SETSIZE as a usize.
const CPU_SETSIZE: usize = libc::CPU_SETSIZE as usize;

/// An invalid `[rt]` (or `[fake_robot_rt]`) table, found by [`RtSettings::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum RtSettingsError {
    /// `fifo_priority` is outside the SCHED_FIFO range 1..=99.
    #[error(
        "key `{table}.fifo_priority`: {value} is outside 1..=99 (use `false` to stay SCHED_OTHER)"
    )]
    FifoPriorityOutOfRange {
        /// The table, `rt` or `fake_robot_rt`.
        table: &'static str,
        /// The value found.
        value: u8,
    },
    /// `cpu` does not fit in a `cpu_set_t` (`CPU_SETSIZE`, 1024 with glibc).
    #[error("key `{table}.cpu`: CPU {value} is beyond CPU_SETSIZE ({CPU_SETSIZE})")]
    CpuOutOfRange {
        /// The table, `rt` or `fake_robot_rt`.
        table: &'static str,
        /// The value found.
        value: usize,
    },
    /// `timer_slack_ns` is 0, which `PR_SET_TIMERSLACK` reads as "reset to the default".
    #[error(
        "key `{table}.timer_slack_ns`: 0 would reset the slack to the default; use 1 for the \
         smallest slack or `false` to keep the inherited one"
    )]
    ZeroTimerSlack {
        /// The table, `rt` or `fake_robot_rt`.
        table: &'static str,
    },
}

impl RtSettingsError {
    /// The configuration key at fault, e.g. `"rt.fifo_priority"`.
    pub fn key(&self) -> String {
        match self {
            Self::FifoPriorityOutOfRange { table, .. } => format!("{table}.fifo_priority"),
            Self::CpuOutOfRange { table, .. } => format!("{table}.cpu"),
            Self::ZeroTimerSlack { table } => format!("{table}.timer_slack_ns"),
        }
    }
}

/// Reads an optional integer field given as an integer, or `false` for `None`.
fn int_or_false<'de, D, T>(deserializer: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: TryFrom<u64>,
{
    struct IntOrFalse<T>(PhantomData<T>);

    impl<T: TryFrom<u64>> Visitor<'_> for IntOrFalse<T> {
        type Value = Option<T>;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a non-negative integer in range, or `false` to skip this step")
        }

        fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
            if v {
                Err(E::invalid_value(Unexpected::Bool(v), &self))
            } else {
                Ok(None)
            }
        }

        fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
            T::try_from(v)
                .map(Some)
                .map_err(|_| E::invalid_value(Unexpected::Unsigned(v), &self))
        }

        fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
            let unsigned =
                u64::try_from(v).map_err(|_| E::invalid_value(Unexpected::Signed(v), &self))?;
            self.visit_u64(unsigned)
        }
    }

    deserializer.deserialize_any(IntOrFalse(PhantomData))
}

/// One step of the setup, in the order of [`RtSetupOutcome::to_bits`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RtStep {
    /// `sched_setscheduler(0, SCHED_FIFO, ..)`: bits 0-1.
    Fifo = 0,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`: bits 2-3.
    LockMemory = 1,
    /// `core_affinity::set_for_current` (`sched_setaffinity`): bits 4-5.
    CpuAffinity = 2,
    /// `prctl(PR_SET_TIMERSLACK, ..)`: bits 6-7.
    TimerSlack = 3,
}

impl RtStep {
    /// All steps, in bit order.
    pub const ALL: [Self; 4] = [
        Self::Fifo,
        Self::LockMemory,
        Self::CpuAffinity,
        Self::TimerSlack,
    ];

    /// What the step does, for messages (`"SCHED_FIFO"`, `"mlockall"`, ..).
    pub fn name(self) -> &'static str {
        match self {
            Self::Fifo => "SCHED_FIFO",
            Self::LockMemory => "mlockall",
            Self::CpuAffinity => "CPU pinning",
            Self::TimerSlack => "PR_SET_TIMERSLACK",
        }
    }

    /// What to do about a refusal with `errno`.
    fn advice(self, errno: Errno) -> &'static str {
        match (self, errno.0) {
            (Self::Fifo, libc::EPERM) => {
                "run as root, grant CAP_SYS_NICE, or set an rtprio limit (limits.conf `rtprio`)"
            }
            (Self::Fifo, libc::EINVAL) => "the priority must be in 1..=99",
            (Self::LockMemory, libc::EPERM | libc::ENOMEM | libc::EAGAIN) => {
                "run as root, grant CAP_IPC_LOCK, or raise the memlock limit \
                 (limits.conf `memlock unlimited`)"
            }
            (Self::CpuAffinity, libc::EINVAL) => {
                "the CPU is offline, absent, or outside this process's cpuset"
            }
            (Self::CpuAffinity, libc::EPERM) => "the caller may not change this thread's affinity",
            (Self::TimerSlack, libc::EINVAL) => "the slack must be at least 1 ns",
            _ => "continuing without it",
        }
    }
}

/// The 2-bit code of a step in [`RtSetupOutcome::to_bits`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepKind {
    /// `0b00`: not requested.
    Skipped = 0,
    /// `0b01`: requested and done.
    Applied = 1,
    /// `0b10`: requested and refused by the OS. (`0b11` is unused.)
    Refused = 2,
}

/// What happened to one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepOutcome {
    /// Not requested by the settings.
    Skipped,
    /// Requested and done.
    Applied,
    /// Requested and refused; the thread runs without it.
    Refused {
        /// Why, as returned by the syscall.
        errno: Errno,
    },
}

impl StepOutcome {
    /// The 2-bit code, without the errno.
    pub fn kind(self) -> StepKind {
        match self {
            Self::Skipped => StepKind::Skipped,
            Self::Applied => StepKind::Applied,
            Self::Refused { .. } => StepKind::Refused,
        }
    }

    /// `Applied` if `rc == 0`, else `Refused` with the thread's errno (read at once).
    fn from_rc(rc: libc::c_int) -> Self {
        if rc == 0 {
            Self::Applied
        } else {
            Self::Refused {
                errno: Errno::last(),
            }
        }
    }
}

/// The outcome of [`apply`], one [`StepOutcome`] per step.
///
/// # Bit layout of [`to_bits`](Self::to_bits)
///
/// Two bits per step, [`StepKind`] codes (`00` skipped, `01` applied, `10` refused), in the
/// order of [`RtStep`]: bits 0-1 SCHED_FIFO, 2-3 mlockall, 4-5 CPU pinning, 6-7 timer slack.
/// Bits 8-31 are zero. So `0` means nothing was requested, and "fully real-time with every
/// step applied" is `0b01_01_01_01 = 0x55`. The errno does not fit; the log has it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RtSetupOutcome {
    /// SCHED_FIFO.
    pub fifo: StepOutcome,
    /// `mlockall`.
    pub lock_memory: StepOutcome,
    /// CPU pinning.
    pub cpu_affinity: StepOutcome,
    /// Timer slack.
    pub timer_slack: StepOutcome,
}

impl RtSetupOutcome {
    /// Nothing requested.
    pub const ALL_SKIPPED: Self = Self {
        fifo: StepOutcome::Skipped,
        lock_memory: StepOutcome::Skipped,
        cpu_affinity: StepOutcome::Skipped,
        timer_slack: StepOutcome::Skipped,
    };

    /// The outcome of `step`.
    pub fn step(&self, step: RtStep) -> StepOutcome {
        match step {
            RtStep::Fifo => self.fifo,
            RtStep::LockMemory => self.lock_memory,
            RtStep::CpuAffinity => self.cpu_affinity,
            RtStep::TimerSlack => self.timer_slack,
        }
    }

    /// The step codes, indexed by `RtStep as usize`.
    pub fn kinds(&self) -> [StepKind; 4] {
        RtStep::ALL.map(|s| self.step(s).kind())
    }

    /// The status-message bit field; see the type's documentation for the layout.
    pub fn to_bits(&self) -> u32 {
        RtStep::ALL
            .iter()
            .map(|&s| (self.step(s).kind() as u32) << (2 * s as u32))
            .fold(0, |bits, code| bits | code)
    }

    /// Decodes [`to_bits`](Self::to_bits) into step codes indexed by `RtStep as usize`, or
    /// `None` if a code is the unused `0b11` or bits 8-31 are set.
    pub fn kinds_from_bits(bits: u32) -> Option<[StepKind; 4]> {
        if bits >> 8 != 0 {
            return None;
        }
        let mut kinds = [StepKind::Skipped; 4];
        for (i, kind) in kinds.iter_mut().enumerate() {
            *kind = match (bits >> (2 * i)) & 0b11 {
                0 => StepKind::Skipped,
                1 => StepKind::Applied,
                2 => StepKind::Refused,
                _ => return None,
            };
        }
        Some(kinds)
    }

    /// True if no requested step was refused.
    pub fn all_requested_applied(&self) -> bool {
        self.warnings().next().is_none()
    }

    /// One warning per refused step, in bit order, for the caller to log.
    pub fn warnings(&self) -> impl Iterator<Item = RtSetupWarning> + '_ {
        RtStep::ALL
            .into_iter()
            .filter_map(|step| match self.step(step) {
                StepOutcome::Refused { errno } => Some(RtSetupWarning { step, errno }),
                _ => None,
            })
    }
}

/// A refused step, rendered by `Display` as e.g. "SCHED_FIFO refused (EPERM): run as root,
/// grant CAP_SYS_NICE, or set an rtprio limit (limits.conf `rtprio`)".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RtSetupWarning {
    /// The step refused.
    pub step: RtStep,
    /// Why.
    pub errno: Errno,
}

impl fmt::Display for RtSetupWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} refused ({}): {}",
            self.step.name(),
            self.errno,
            self.step.advice(self.errno)
        )
    }
}

/// Applies the requested steps to the calling thread (and, for `mlockall`, the process);
/// never panics and never logs. Expects settings that passed [`RtSettings::validate`]; an
/// invalid value is refused by the kernel (or, for an out-of-range CPU, here) with `EINVAL`.
pub fn apply(settings: &RtSettings) -> RtSetupOutcome {
    RtSetupOutcome {
        cpu_affinity: settings.cpu.map_or(StepOutcome::Skipped, set_cpu_affinity),
        lock_memory: if settings.lock_memory {
            // SAFETY: plain syscall with constant flags.
            StepOutcome::from_rc(unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) })
        } else {
            StepOutcome::Skipped
        },
        timer_slack: settings
            .timer_slack_ns
            .map_or(StepOutcome::Skipped, set_timer_slack),
        // Last, so the steps above do not run at RT priority.
        fifo: settings
            .fifo_priority
            .map_or(StepOutcome::Skipped, set_fifo),
    }
}

fn set_fifo(priority: u8) -> StepOutcome {
    // SAFETY: an all-zero sched_param is valid (plain integers).
    let mut param: libc::sched_param = unsafe { std::mem::zeroed() };
    param.sched_priority = libc::c_int::from(priority);
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param.
    StepOutcome::from_rc(unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) })
}

fn set_cpu_affinity(cpu: usize) -> StepOutcome {
    if cpu >= CPU_SETSIZE {
        // core_affinity would index out of the cpu_set_t and panic.
        return StepOutcome::Refused {
            errno: Errno(libc::EINVAL),
        };
    }
    if core_affinity::set_for_current(core_affinity::CoreId { id: cpu }) {
        StepOutcome::Applied
    } else {
        // set_for_current returns only a bool; sched_setaffinity was its last call, so the
        // thread's errno is still the one it set.
        let errno = Errno::last();
        StepOutcome::Refused {
            errno: if errno.0 == 0 {
                Errno(libc::EINVAL)
            } else {
                errno
            },
        }
    }
}

fn set_timer_slack(slack_ns: u64) -> StepOutcome {
    // Saturate where `unsigned long` is 32 bits (a no-op on 64-bit Linux).
    #[allow(clippy::unnecessary_cast, reason = "c_ulong is u32 on 32-bit targets")]
    let slack = slack_ns.min(libc::c_ulong::MAX as u64) as libc::c_ulong;
    // SAFETY: PR_SET_TIMERSLACK takes one unsigned long argument.
    StepOutcome::from_rc(unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, slack) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_documented() {
        let s = RtSettings::default();
        assert_eq!(s.fifo_priority, Some(50));
        assert!(s.lock_memory);
        assert_eq!(s.cpu, None);
        assert_eq!(s.timer_slack_ns, Some(1));
        s.validate().unwrap();
        RtSettings::NONE.validate().unwrap();
    }

    #[test]
    fn settings_parse_with_defaults_false_and_unknown_keys() {
        let s: RtSettings = toml::from_str("").unwrap();
        assert_eq!(s, RtSettings::default());
        let s: RtSettings =
            toml::from_str("fifo_priority = 80\ncpu = 1\ntimer_slack_ns = 50000").unwrap();
        assert_eq!(
            s,
            RtSettings {
                fifo_priority: Some(80),
                lock_memory: true,
                cpu: Some(1),
                timer_slack_ns: Some(50_000),
            }
        );
        let s: RtSettings = toml::from_str(
            "fifo_priority = false\nlock_memory = false\ncpu = false\ntimer_slack_ns = false",
        )
        .unwrap();
        assert_eq!(s, RtSettings::NONE);
        for bad in [
            "fifo_priority = true",
            "fifo_priority = 300",
            "fifo_priority = -1",
            "priority = 50",
        ] {
            assert!(toml::from_str::<RtSettings>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn validate_names_the_offending_key() {
        let cases = [
            (
                RtSettings {
                    fifo_priority: Some(0),
                    ..RtSettings::default()
                },
                "rt.fifo_priority",
            ),
            (
                RtSettings {
                    fifo_priority: Some(100),
                    ..RtSettings::default()
                },
                "rt.fifo_priority",
            ),
            (
                RtSettings {
                    cpu: Some(CPU_SETSIZE),
                    ..RtSettings::default()
                },
                "rt.cpu",
            ),
            (
                RtSettings {
                    timer_slack_ns: Some(0),
                    ..RtSettings::default()
                },
                "rt.timer_slack_ns",
            ),
        ];
        for (settings, key) in cases {
            let err = settings.validate().unwrap_err();
            assert_eq!(err.key(), key);
            assert!(err.to_string().contains(key), "{err}");
        }
    }

    #[test]
    fn applying_nothing_skips_everything() {
        let outcome = apply(&RtSettings::NONE);
        assert_eq!(outcome, RtSetupOutcome::ALL_SKIPPED);
        assert_eq!(outcome.to_bits(), 0);
        assert!(outcome.all_requested_applied());
        assert_eq!(outcome.warnings().count(), 0);
    }

    #[test]
    fn an_impossible_cpu_is_refused_without_panicking() {
        let outcome = apply(&RtSettings {
            cpu: Some(usize::MAX),
            ..RtSettings::NONE
        });
        assert_eq!(
            outcome.cpu_affinity,
            StepOutcome::Refused {
                errno: Errno(libc::EINVAL)
            }
        );
        assert_eq!(outcome.to_bits(), 0b10_00_00);
    }

    #[test]
    fn the_bit_field_round_trips() {
        let outcomes = [
            StepOutcome::Skipped,
            StepOutcome::Applied,
            StepOutcome::Refused {
                errno: Errno(libc::EPERM),
            },
        ];
        // All 3^4 combinations.
        for n in 0..81 {
            let pick = |i: u32| outcomes[(n / 3usize.pow(i)) % 3];
            let outcome = RtSetupOutcome {
                fifo: pick(0),
                lock_memory: pick(1),
                cpu_affinity: pick(2),
                timer_slack: pick(3),
            };
            let bits = outcome.to_bits();
            assert!(bits < 1 << 8);
            assert_eq!(RtSetupOutcome::kinds_from_bits(bits), Some(outcome.kinds()));
        }
        let all_applied = RtSetupOutcome {
            fifo: StepOutcome::Applied,
            lock_memory: StepOutcome::Applied,
            cpu_affinity: StepOutcome::Applied,
            timer_slack: StepOutcome::Applied,
        };
        assert_eq!(all_applied.to_bits(), 0x55);
        assert_eq!(RtSetupOutcome::kinds_from_bits(0b11), None);
        assert_eq!(RtSetupOutcome::kinds_from_bits(1 << 8), None);
    }

    #[test]
    fn warnings_name_the_step_the_errno_and_a_remedy() {
        let outcome = RtSetupOutcome {
            fifo: StepOutcome::Refused {
                errno: Errno(libc::EPERM),
            },
            lock_memory: StepOutcome::Applied,
            cpu_affinity: StepOutcome::Skipped,
            timer_slack: StepOutcome::Refused { errno: Errno(1234) },
        };
        let warnings: Vec<String> = outcome.warnings().map(|w| w.to_string()).collect();
        assert_eq!(warnings.len(), 2);
        assert!(
            warnings[0].starts_with("SCHED_FIFO refused (EPERM): run as root"),
            "{}",
            warnings[0]
        );
        assert!(warnings[1].starts_with("PR_SET_TIMERSLACK refused (errno 1234)"));
        assert!(!outcome.all_requested_applied());
    }
}
