//! The daemon's command input: which received velocity command is in force, and how it may
//! change. Pure and allocation-free; the caller passes the time.
//!
//! Policy, in the order applied to every received `walkgen::VelocityCommand`:
//! 1. a non-finite field: rejected, counted; the last valid command stays in force;
//! 2. a `stamp_ns` more than `command_stale_ms` before or after the time it is received at:
//!    rejected as stale, counted (a command sent long ago, or stamped on another clock than
//!    this machine's `CLOCK_MONOTONIC`); without this rule an old command would win every
//!    tick where it arrives alone;
//! 3. a `seq` not above the last one of the same publisher (iceoryx2 publisher id), repeated
//!    or out of order, or 0: ignored, counted;
//! 4. out of the robot's `[command_limits]`: clamped component by component, counted;
//! 5. of the commands accepted since the last tick, the one with the newest `stamp_ns` (from
//!    any publisher) becomes the target.
//!
//! Every tick the command in force moves towards the target by at most the configured
//! acceleration times the elapsed time, as the start-up limit of (2.66). Without a valid
//! command for `command_timeout_ms` after one that asks to move, the target becomes zero, so the
//! robot slows down, steps to a stop and stands; the next valid command ends the timeout.
//! Silence after a zero command (a teleop that ended) is no timeout: the robot stops on it. A stop the daemon imposes
//! (shutdown, lost state, failing replans) zeroes the command at once instead: the gait then
//! plans its stopping steps without waiting for a ramp. When a footstep plan or goal is taken
//! the command gives way ([`CommandInput::yield_to_plan`]); commands keep being taken, and
//! apply once a plan that ends with `PLAN_END_CONTINUE` has ended.

use crate::controller::TrunkVelocity;
use crate::msg;
use crate::robot::CommandLimits;

/// Publishers whose last sequence number is remembered; a new one replaces the one heard
/// from longest ago.
const PUBLISHER_SLOTS: usize = 8;

/// What happened to one received command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandVerdict {
    /// Accepted as sent.
    Accepted,
    /// Accepted after clamping to the limits.
    Clamped,
    /// Rejected: a field is NaN or infinite.
    NonFinite,
    /// Rejected: stamped too far from the time it was received at.
    Stale,
    /// Ignored: its sequence number repeats or goes back.
    OutOfSequence,
}

/// Counters of [`CommandInput`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct CommandCounters {
    /// Non-finite commands rejected.
    pub rejected: u64,
    /// Stale commands rejected.
    pub stale: u64,
    /// Commands clamped.
    pub clamped: u64,
    /// Commands ignored for their sequence number.
    pub ignored: u64,
    /// Times the command timeout fired.
    pub timeouts: u64,
}

#[derive(Debug, Clone, Copy, Default)]
struct PublisherSlot {
    id: u128,
    last_seq: u64,
    last_heard_ns: u64,
    used: bool,
}

/// The last sequence number of each of the [`PUBLISHER_SLOTS`] publishers heard last, to
/// refuse repeated or reordered messages per publisher (commands here; plans and goals in
/// [`super::plan_input`]).
#[derive(Debug, Clone)]
pub(super) struct Sequences {
    slots: [PublisherSlot; PUBLISHER_SLOTS],
}

impl Sequences {
    /// No publisher heard yet.
    pub(super) fn new() -> Self {
        Self {
            slots: [PublisherSlot::default(); PUBLISHER_SLOTS],
        }
    }

    /// Takes `seq` from `publisher` heard at `now_ns`: true when it is above the last one of
    /// that publisher (which it then becomes), false for a repeat, a step back or 0. A new
    /// publisher replaces the one heard from longest ago.
    pub(super) fn advance(&mut self, publisher: u128, seq: u64, now_ns: u64) -> bool {
        let slot = self.slot(publisher, now_ns);
        if seq <= slot.last_seq {
            return false;
        }
        slot.last_seq = seq;
        true
    }

    /// The slot of `publisher`, claiming the least recently heard one for a new publisher.
    fn slot(&mut self, publisher: u128, now_ns: u64) -> &mut PublisherSlot {
        let i = self
            .slots
            .iter()
            .position(|s| s.used && s.id == publisher)
            .unwrap_or_else(|| {
                let (i, _) = self
                    .slots
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, s)| (s.used, s.last_heard_ns))
                    .unwrap_or((0, &self.slots[0]));
                self.slots[i] = PublisherSlot {
                    id: publisher,
                    last_seq: 0,
                    last_heard_ns: now_ns,
                    used: true,
                };
                i
            });
        let slot = &mut self.slots[i];
        slot.last_heard_ns = now_ns;
        slot
    }
}

/// The command side of the daemon's state.
#[derive(Debug, Clone)]
pub struct CommandInput {
    limits: CommandLimits,
    timeout_ns: u64,
    stale_ns: u64,
    publishers: Sequences,
    /// The newest command accepted since the last tick, with its stamp.
    pending: Option<(u64, TrunkVelocity)>,
    target: TrunkVelocity,
    in_force: TrunkVelocity,
    last_valid_ns: Option<u64>,
    last_update_ns: Option<u64>,
    timed_out: bool,
    counters: CommandCounters,
}

fn finite(c: &msg::VelocityCommand) -> bool {
    c.vx_m_s.is_finite() && c.vy_m_s.is_finite() && c.wz_rad_s.is_finite()
}

/// `value` moved towards `target` by at most `step`.
fn approach(value: f64, target: f64, step: f64) -> f64 {
    value + (target - value).clamp(-step, step)
}

impl CommandInput {
    /// No command yet (standing), with `limits`, a timeout of `timeout_ns`, and commands
    /// stamped farther than `stale_ns` from their receipt rejected.
    pub fn new(limits: CommandLimits, timeout_ns: u64, stale_ns: u64) -> Self {
        Self {
            limits,
            timeout_ns,
            stale_ns,
            publishers: Sequences::new(),
            pending: None,
            target: TrunkVelocity::default(),
            in_force: TrunkVelocity::default(),
            last_valid_ns: None,
            last_update_ns: None,
            timed_out: false,
            counters: CommandCounters::default(),
        }
    }

    /// Lowers the yaw-rate limit to `max_rad_s` (the NMPC walks straight: 0, so that a yaw
    /// command is clamped and counted, never silently dropped).
    pub fn limit_yaw_rate(&mut self, max_rad_s: f64) {
        self.limits.max_yaw_rate_rad_s = self.limits.max_yaw_rate_rad_s.min(max_rad_s);
    }

    /// Takes one received command from `publisher`, heard at `now_ns`.
    pub fn offer(
        &mut self,
        publisher: u128,
        c: &msg::VelocityCommand,
        now_ns: u64,
    ) -> CommandVerdict {
        if !finite(c) {
            self.counters.rejected += 1;
            return CommandVerdict::NonFinite;
        }
        if c.stamp_ns.abs_diff(now_ns) > self.stale_ns {
            self.counters.stale += 1;
            return CommandVerdict::Stale;
        }
        if !self.publishers.advance(publisher, c.seq, now_ns) {
            self.counters.ignored += 1;
            return CommandVerdict::OutOfSequence;
        }
        let l = &self.limits;
        let clamped = TrunkVelocity {
            vx_m_s: c.vx_m_s.clamp(-l.max_backward_m_s, l.max_forward_m_s),
            vy_m_s: c.vy_m_s.clamp(-l.max_lateral_m_s, l.max_lateral_m_s),
            wz_rad_s: c
                .wz_rad_s
                .clamp(-l.max_yaw_rate_rad_s, l.max_yaw_rate_rad_s),
        };
        let verdict = if clamped == c.command() {
            CommandVerdict::Accepted
        } else {
            self.counters.clamped += 1;
            CommandVerdict::Clamped
        };
        if self.pending.is_none_or(|(stamp, _)| c.stamp_ns >= stamp) {
            self.pending = Some((c.stamp_ns, clamped));
        }
        self.last_valid_ns = Some(now_ns);
        self.timed_out = false;
        verdict
    }

    /// Advances to `now_ns`: the newest accepted command becomes the target, the timeout is
    /// checked, and the command in force is ramped towards the target, or zeroed at once when
    /// `stop` is true. Returns true when the timeout fired at this call.
    pub fn update(&mut self, now_ns: u64, stop: bool) -> bool {
        if let Some((_, c)) = self.pending.take() {
            self.target = c;
        }
        let mut fired = false;
        // Silence after a zero command is the end of a publisher, not a lost one: the robot
        // stops on that command already.
        if let Some(last) = self.last_valid_ns
            && !self.timed_out
            && self.target.is_walking()
            && now_ns.saturating_sub(last) > self.timeout_ns
        {
            self.timed_out = true;
            self.counters.timeouts += 1;
            self.target = TrunkVelocity::default();
            fired = true;
        }
        let dt_s = self
            .last_update_ns
            .map_or(0.0, |t| now_ns.saturating_sub(t) as f64 * 1e-9);
        self.last_update_ns = Some(now_ns);
        if stop {
            self.in_force = TrunkVelocity::default();
            return fired;
        }
        let linear_step_m_s = self.limits.linear_acceleration_m_s2 * dt_s;
        let yaw_step_rad_s = self.limits.yaw_acceleration_rad_s2 * dt_s;
        let (c, goal) = (&mut self.in_force, self.target);
        c.vx_m_s = approach(c.vx_m_s, goal.vx_m_s, linear_step_m_s);
        c.vy_m_s = approach(c.vy_m_s, goal.vy_m_s, linear_step_m_s);
        c.wz_rad_s = approach(c.wz_rad_s, goal.wz_rad_s, yaw_step_rad_s);
        fired
    }

    /// The command in force (clamped and ramped), trunk frame.
    pub fn in_force(&self) -> TrunkVelocity {
        self.in_force
    }

    /// Gives way to a footstep plan or goal just taken: the command in force, the target and
    /// the command accepted since the last tick become zero, so that a velocity stream must
    /// ask again for its command to apply after the plan; the timeout is cleared.
    pub fn yield_to_plan(&mut self) {
        self.pending = None;
        self.target = TrunkVelocity::default();
        self.in_force = TrunkVelocity::default();
        self.timed_out = false;
    }

    /// Takes over from a footstep plan the robot walks at `walking` (trunk frame): the
    /// command in force starts there, clamped to the limits, and ramps from it to the target,
    /// so that an override neither brakes the walk at once nor jumps to its command.
    pub fn resume_from(&mut self, walking: TrunkVelocity) {
        let l = &self.limits;
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        self.in_force = TrunkVelocity {
            vx_m_s: finite(walking.vx_m_s).clamp(-l.max_backward_m_s, l.max_forward_m_s),
            vy_m_s: finite(walking.vy_m_s).clamp(-l.max_lateral_m_s, l.max_lateral_m_s),
            wz_rad_s: finite(walking.wz_rad_s).clamp(-l.max_yaw_rate_rad_s, l.max_yaw_rate_rad_s),
        };
    }

    /// True while no valid command arrived for the timeout.
    pub fn timed_out(&self) -> bool {
        self.timed_out
    }

    /// Counters so far.
    pub fn counters(&self) -> CommandCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;
    const TICK: u64 = 5 * MS;

    fn cmd(seq: u64, stamp_ns: u64, vx: f64, vy: f64, wz: f64) -> msg::VelocityCommand {
        msg::VelocityCommand::new(
            seq,
            stamp_ns,
            TrunkVelocity {
                vx_m_s: vx,
                vy_m_s: vy,
                wz_rad_s: wz,
            },
        )
    }

    fn input() -> CommandInput {
        CommandInput::new(CommandLimits::default(), 500 * MS, 100 * MS)
    }

    /// Ticks `ticks`, publishing `v` = (vx, vy, wz) from publisher 1 at each.
    fn publish(c: &mut CommandInput, ticks: std::ops::Range<u64>, v: (f64, f64, f64)) {
        for t in ticks {
            c.offer(1, &cmd(1000 + t, t * TICK, v.0, v.1, v.2), t * TICK);
            c.update(t * TICK, false);
        }
    }

    #[test]
    fn non_finite_is_rejected_and_the_last_valid_command_kept() {
        let mut c = input();
        publish(&mut c, 0..100, (0.1, 0.0, 0.0));
        for (i, bad) in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY]
            .into_iter()
            .enumerate()
        {
            let verdict = c.offer(1, &cmd(2000 + i as u64, 0, bad, 0.0, 0.0), 100 * TICK);
            assert_eq!(verdict, CommandVerdict::NonFinite);
            c.update((100 + i as u64) * TICK, false);
        }
        assert!((c.in_force().vx_m_s - 0.1).abs() < 1e-12);
        assert_eq!(c.counters().rejected, 3);
    }

    #[test]
    fn out_of_range_is_clamped_and_counted() {
        let mut c = input();
        let l = CommandLimits::default();
        assert_eq!(
            c.offer(1, &cmd(1, 0, 9.0, -9.0, 1e9), 0),
            CommandVerdict::Clamped
        );
        publish(&mut c, 1..400, (9.0, -9.0, 1e9));
        let f = c.in_force();
        assert_eq!(
            (f.vx_m_s, f.vy_m_s, f.wz_rad_s),
            (l.max_forward_m_s, -l.max_lateral_m_s, l.max_yaw_rate_rad_s)
        );
        assert_eq!(c.counters().clamped, 400);
    }

    #[test]
    fn a_step_is_ramped_at_the_configured_acceleration() {
        let mut c = input();
        let a = CommandLimits::default().linear_acceleration_m_s2;
        let mut previous = 0.0;
        for t in 0..400u64 {
            publish(&mut c, t..t + 1, (0.3, -0.1, 0.0));
            let v = c.in_force().vx_m_s;
            assert!(
                v - previous <= a * 0.005 + 1e-12,
                "tick {t}: {previous} -> {v}"
            );
            previous = v;
        }
        assert!((previous - 0.3).abs() < 1e-12);
        assert!((c.in_force().vy_m_s + 0.1).abs() < 1e-12);
        // A zero command ramps down; an imposed stop zeroes at once.
        for t in 400..410u64 {
            c.offer(1, &cmd(5000 + t, t * TICK, 0.0, 0.0, 0.0), t * TICK);
            c.update(t * TICK, false);
        }
        assert!((c.in_force().vx_m_s - (0.3 - 10.0 * a * 0.005)).abs() < 1e-9);
        c.update(410 * TICK, true);
        assert_eq!(c.in_force(), TrunkVelocity::default());
    }

    #[test]
    fn repeated_and_old_sequence_numbers_are_ignored_per_publisher() {
        let mut c = input();
        let mut offer = |p, seq| c.offer(p, &cmd(seq, 10, 0.1, 0.0, 0.0), 0);
        assert_eq!(offer(1, 5), CommandVerdict::Accepted);
        assert_eq!(offer(1, 5), CommandVerdict::OutOfSequence);
        assert_eq!(offer(1, 4), CommandVerdict::OutOfSequence);
        assert_eq!(offer(1, 0), CommandVerdict::OutOfSequence);
        // Another publisher has its own sequence.
        assert_eq!(offer(2, 1), CommandVerdict::Accepted);
        assert_eq!(offer(1, 6), CommandVerdict::Accepted);
        assert_eq!(c.counters().ignored, 3);
    }

    #[test]
    fn the_newest_stamp_of_any_publisher_wins_within_a_tick() {
        let mut c = input();
        for t in 0..400u64 {
            c.offer(2, &cmd(t + 1, t * TICK + 2, 0.2, 0.0, 0.0), t * TICK);
            c.offer(1, &cmd(t + 1, t * TICK + 1, 0.1, 0.0, 0.0), t * TICK);
            c.update(t * TICK, false);
        }
        assert!((c.in_force().vx_m_s - 0.2).abs() < 1e-12);
    }

    #[test]
    fn silence_times_out_once_and_the_next_command_resumes() {
        let mut c = input();
        publish(&mut c, 0..200, (0.2, 0.0, 0.0));
        assert!((c.in_force().vx_m_s - 0.2).abs() < 1e-12);
        let mut fired = 0;
        for t in 200..600u64 {
            fired += c.update(t * TICK, false) as u32;
        }
        assert_eq!(fired, 1);
        assert!(c.timed_out());
        assert_eq!(c.in_force().vx_m_s, 0.0);
        publish(&mut c, 600..800, (0.2, 0.0, 0.0));
        assert!(!c.timed_out());
        assert!((c.in_force().vx_m_s - 0.2).abs() < 1e-12);
        assert_eq!(c.counters().timeouts, 1);
    }

    #[test]
    fn many_publishers_reuse_the_oldest_slot() {
        let mut c = input();
        for p in 0..20u128 {
            let verdict = c.offer(p, &cmd(1, p as u64, 0.1, 0.0, 0.0), p as u64);
            assert_eq!(verdict, CommandVerdict::Accepted);
        }
        // The 8 publishers heard last (12..=19) are remembered, the older ones forgotten.
        let verdict = c.offer(12, &cmd(1, 30, 0.1, 0.0, 0.0), 30);
        assert_eq!(verdict, CommandVerdict::OutOfSequence);
        let verdict = c.offer(11, &cmd(1, 31, 0.1, 0.0, 0.0), 31);
        assert_eq!(verdict, CommandVerdict::Accepted);
    }

    #[test]
    fn a_command_stamped_long_ago_or_ahead_is_rejected_as_stale() {
        let mut c = input();
        publish(&mut c, 0..400, (0.2, 0.0, 0.0));
        let now = 400 * TICK;
        // Stamped 1 s in the past and alone at its tick: before the age limit it won.
        for (i, stamp) in [now - 1_000 * MS, now + 1_000 * MS, now - 101 * MS]
            .into_iter()
            .enumerate()
        {
            let verdict = c.offer(1, &cmd(5000 + i as u64, stamp, 0.0, 0.0, 0.0), now);
            assert_eq!(verdict, CommandVerdict::Stale);
            c.update(now + i as u64 * TICK, false);
        }
        assert!((c.in_force().vx_m_s - 0.2).abs() < 1e-12);
        assert_eq!(c.counters().stale, 3);
        assert_eq!(c.counters().rejected, 0);
        // A rejected command does not advance its publisher's sequence; one within the limit
        // is taken.
        assert_eq!(
            c.offer(1, &cmd(5000, now - 100 * MS, 0.2, 0.0, 0.0), now),
            CommandVerdict::Accepted
        );
        // Only stale commands: the timeout fires as with silence.
        let mut fired = 0;
        for t in 401..600u64 {
            c.offer(1, &cmd(6000 + t, 0, 0.2, 0.0, 0.0), t * TICK);
            fired += c.update(t * TICK, false) as u32;
        }
        assert_eq!(fired, 1);
        assert!(c.timed_out());
    }

    #[test]
    fn silence_after_a_zero_command_is_no_timeout() {
        let mut c = input();
        publish(&mut c, 0..200, (0.2, 0.0, 0.0));
        publish(&mut c, 200..205, (0.0, 0.0, 0.0));
        let fired: u32 = (205..800u64)
            .map(|t| c.update(t * TICK, false) as u32)
            .sum();
        assert_eq!(fired, 0);
        assert!(!c.timed_out());
        assert_eq!(c.in_force(), TrunkVelocity::default());
        assert_eq!(c.counters().timeouts, 0);
    }
}
