//! The daemon's CoM-state input: which received estimate may start the QP. Pure and
//! allocation-free; the caller passes the time and the model's prediction.
//!
//! Policy for every received `walkgen::ComState`, in order:
//! 1. a non-finite field, or the `COM_STATE_VALID` flag clear (the estimator says it has no
//!    estimate): rejected, counted (one count per state, whatever else is wrong with it);
//! 2. a stamp more than `state_stale_ms` before or after the tick: rejected as stale, counted
//!    (an old sample, or a clock that is not this machine's `CLOCK_MONOTONIC`);
//! 3. a position, carried to the tick, farther than `state_max_jump_m` from the model's
//!    prediction: rejected as a jump, counted (measured feedback only). While the state is
//!    lost (below) no state is jump-checked: the model has been running open loop and has
//!    drifted, so states are taken as they are until a replan from one has succeeded
//!    ([`StateInput::confirm`]).
//!
//! Before the policy, the estimator's velocity filter is undone when the daemon knows it
//! (`daemon.state_velocity_filter`, [`VelocityUnfilter`]).
//!
//! The newest accepted state is used while it is younger than `state_stale_ms`; after that
//! the daemon runs on its internal model. With measured feedback the state starts lost (no
//! state yet: the daemon stands) and is lost again when no state is accepted for
//! `state_timeout_ms`: that timeout fires (once per loss, counted) and the daemon brings the
//! robot to a stop.

use crate::controller::LipmState;
use crate::msg;

/// What happened to one received state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateVerdict {
    /// Accepted.
    Accepted,
    /// Accepted while the state is lost (no state yet, or after a timeout), whatever its
    /// distance to the model.
    Reacquired,
    /// Rejected: a field is NaN or infinite.
    NonFinite,
    /// Rejected: the estimator's `COM_STATE_VALID` flag is clear.
    Invalid,
    /// Rejected: stamped too far from the tick.
    Stale,
    /// Rejected: too far from the model's prediction.
    Jump,
}

/// Thresholds of [`StateInput`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateLimits {
    /// States start the QP (measured feedback): jump checks and the timeout apply.
    pub watch: bool,
    /// Largest distance between a state's stamp and the tick, ns.
    pub stale_ns: u64,
    /// Without an accepted state for this long the timeout fires, ns.
    pub timeout_ns: u64,
    /// Largest horizontal distance from the model's prediction, m.
    pub max_jump_m: f64,
}

/// Counters of [`StateInput`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct StateCounters {
    /// States rejected as non-finite or not valid.
    pub rejected: u64,
    /// States rejected as jumps.
    pub jumped: u64,
    /// Stale states rejected.
    pub stale: u64,
    /// Times the state timeout fired.
    pub timeouts: u64,
}

/// The state side of the daemon's state.
#[derive(Debug, Clone)]
pub struct StateInput {
    limits: StateLimits,
    newest: Option<msg::ComState>,
    last_valid_ns: Option<u64>,
    /// No replan has succeeded from an accepted state since the state was lost (or since
    /// start).
    lost: bool,
    counters: StateCounters,
}

fn finite(s: &msg::ComState) -> bool {
    s.position_m
        .iter()
        .chain(&s.velocity_m_s)
        .chain(&s.acceleration_m_s2)
        .all(|v| v.is_finite())
}

/// The measured position and velocity of `s` carried from its stamp to `to_ns` along the
/// acceleration of `model` (the plan's, that is its CoP (2.39)), with that acceleration: a
/// late sample costs an extrapolation, not a jump.
pub fn carry(s: &msg::ComState, to_ns: u64, model: &LipmState) -> LipmState {
    let mut measured = s.horizontal();
    let dt_s = (to_ns as f64 - s.stamp_ns as f64) * 1e-9;
    for (axis, plan) in [(&mut measured.x, &model.x), (&mut measured.y, &model.y)] {
        let a = plan[2];
        axis[0] += axis[1] * dt_s + 0.5 * a * dt_s * dt_s;
        axis[1] += a * dt_s;
        axis[2] = a;
    }
    measured
}

/// Undoes the first-order low-pass filter `v_f = a v_f_prev + (1 - a) v` that the robot's
/// estimator applies to the CoM velocity once per tick (hrpsys-base: `a = 0.9` at 5 ms, a lag
/// of about 45 ms, which the measured loop cannot afford on an unstable pendulum):
/// `v = (v_f - a v_f_prev) / (1 - a)`, exact when the previous sample is the one of the
/// previous tick (its `seq` one less, from the same publisher), with the noise of the
/// unfiltered velocity. After a gap in `seq` (a lost sample) or a change of publisher the
/// filtered velocity is taken as it is until the next pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityUnfilter {
    /// The filter's weight of the previous estimate, in [0, 1); 0 = no filter.
    weight: f64,
    /// Publisher, `seq` and filtered velocity of the last finite sample.
    previous: Option<(u128, u64, [f64; 2])>,
}

impl VelocityUnfilter {
    /// For an estimator filtering with `weight` (0: states pass unchanged).
    pub fn new(weight: f64) -> Self {
        Self {
            weight,
            previous: None,
        }
    }

    /// `s`, from `publisher` (its iceoryx2 publisher id), with its horizontal velocity
    /// unfiltered; remembers it for the next sample.
    pub fn apply(&mut self, publisher: u128, s: &msg::ComState) -> msg::ComState {
        if self.weight == 0.0 || !finite(s) {
            return *s;
        }
        let filtered = [s.velocity_m_s[0], s.velocity_m_s[1]];
        let previous = self.previous.replace((publisher, s.seq, filtered));
        let mut out = *s;
        if let Some((from, seq, v_prev)) = previous
            && from == publisher
            && seq.checked_add(1) == Some(s.seq)
        {
            let a = self.weight;
            for axis in 0..2 {
                out.velocity_m_s[axis] = (filtered[axis] - a * v_prev[axis]) / (1.0 - a);
            }
        }
        out
    }
}

impl StateInput {
    /// No state yet (lost when `limits.watch`).
    pub fn new(limits: StateLimits) -> Self {
        Self {
            limits,
            newest: None,
            last_valid_ns: None,
            lost: limits.watch,
            counters: StateCounters::default(),
        }
    }

    /// Takes one received state at the tick woken at `now_ns`; `distance_m` says how far
    /// (horizontally) the state, carried to the tick, is from the model's prediction.
    pub fn offer(
        &mut self,
        s: &msg::ComState,
        now_ns: u64,
        distance_m: impl FnOnce() -> f64,
    ) -> StateVerdict {
        if !finite(s) {
            self.counters.rejected += 1;
            return StateVerdict::NonFinite;
        }
        if s.flags & msg::COM_STATE_VALID == 0 {
            self.counters.rejected += 1;
            return StateVerdict::Invalid;
        }
        if now_ns.abs_diff(s.stamp_ns) > self.limits.stale_ns {
            self.counters.stale += 1;
            return StateVerdict::Stale;
        }
        let verdict = if self.lost {
            StateVerdict::Reacquired
        } else if self.limits.watch && distance_m() > self.limits.max_jump_m {
            self.counters.jumped += 1;
            return StateVerdict::Jump;
        } else {
            StateVerdict::Accepted
        };
        if self.newest.is_none_or(|n| s.stamp_ns >= n.stamp_ns) || self.lost {
            self.newest = Some(*s);
        }
        self.last_valid_ns = Some(now_ns);
        verdict
    }

    /// `s` is finite and stamped within the staleness limit of `now_ns`: worth reading its
    /// flags, whatever the other checks say of it.
    pub fn readable(&self, s: &msg::ComState, now_ns: u64) -> bool {
        finite(s) && now_ns.abs_diff(s.stamp_ns) <= self.limits.stale_ns
    }

    /// A replan from the fresh state succeeded: the state is no longer lost.
    pub fn confirm(&mut self) {
        self.lost = false;
    }

    /// Checks the timeout at `now_ns`. Returns true when it fired at this call.
    pub fn update(&mut self, now_ns: u64) -> bool {
        if let Some(last) = self.last_valid_ns
            && self.limits.watch
            && !self.lost
            && now_ns.saturating_sub(last) > self.limits.timeout_ns
        {
            self.lost = true;
            self.counters.timeouts += 1;
            return true;
        }
        false
    }

    /// The newest accepted state if it is younger than the staleness limit at `now_ns`.
    pub fn fresh(&self, now_ns: u64) -> Option<msg::ComState> {
        self.newest
            .filter(|s| now_ns.abs_diff(s.stamp_ns) <= self.limits.stale_ns)
    }

    /// True while the state is lost: no state yet, or a timeout fired and no replan has
    /// succeeded from a state since.
    pub fn lost(&self) -> bool {
        self.lost
    }

    /// Counters so far.
    pub fn counters(&self) -> StateCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn limits() -> StateLimits {
        StateLimits {
            watch: true,
            stale_ns: 20 * MS,
            timeout_ns: 200 * MS,
            max_jump_m: 0.05,
        }
    }

    fn state(stamp_ns: u64, x_m: f64) -> msg::ComState {
        msg::ComState::new(
            1,
            stamp_ns,
            msg::COM_STATE_VALID,
            &LipmState::at_rest(x_m, 0.0),
            0.8,
        )
    }

    /// Offers `st` at `now` to a model at rest at the origin.
    fn offer_at(s: &mut StateInput, st: msg::ComState, now: u64) -> StateVerdict {
        s.offer(&st, now, || st.position_m[0].hypot(st.position_m[1]))
    }

    /// A state input that has taken a first state and replanned from it.
    fn tracking() -> StateInput {
        let mut s = StateInput::new(limits());
        assert_eq!(offer_at(&mut s, state(0, 0.0), 0), StateVerdict::Reacquired);
        s.confirm();
        s
    }

    #[test]
    fn each_kind_of_bad_state_is_rejected_and_counted() {
        let mut s = tracking();
        let now = 1000 * MS;
        let mut nan = state(now, 0.0);
        nan.velocity_m_s[1] = f64::NAN;
        assert_eq!(offer_at(&mut s, nan, now), StateVerdict::NonFinite);
        assert_eq!(
            offer_at(&mut s, state(now - 50 * MS, 0.0), now),
            StateVerdict::Stale
        );
        assert_eq!(
            offer_at(&mut s, state(now + 50 * MS, 0.0), now),
            StateVerdict::Stale
        );
        assert_eq!(offer_at(&mut s, state(now, 0.2), now), StateVerdict::Jump);
        assert_eq!(
            offer_at(&mut s, state(now, 0.01), now),
            StateVerdict::Accepted
        );
        let c = s.counters();
        assert_eq!((c.rejected, c.stale, c.jumped, c.timeouts), (1, 2, 1, 0));
        assert!(s.fresh(now).is_some());
        assert!(s.fresh(now + 21 * MS).is_none());
    }

    #[test]
    fn no_state_yet_is_lost_without_a_timeout() {
        let mut s = StateInput::new(limits());
        assert!(s.lost());
        assert!((0..200).all(|t| !s.update(t * 5 * MS)));
        assert_eq!(s.counters().timeouts, 0);
    }

    #[test]
    fn silence_times_out_once_and_states_are_taken_until_a_replan_confirms() {
        let mut s = tracking();
        let fired: u32 = (1..=100).map(|t| s.update(t * 5 * MS) as u32).sum();
        assert_eq!(fired, 1);
        assert!(s.lost());
        // The model drifted: the robot is 0.3 m away, and its states are taken until a
        // replan from one succeeds.
        for t in [505, 510] {
            let now = t * MS;
            assert_eq!(
                offer_at(&mut s, state(now, 0.3), now),
                StateVerdict::Reacquired
            );
        }
        assert!(s.lost());
        s.confirm();
        assert!(!s.lost());
        assert_eq!(
            offer_at(&mut s, state(515 * MS, 0.3), 515 * MS),
            StateVerdict::Jump
        );
        assert_eq!(s.counters().timeouts, 1);
    }

    #[test]
    fn model_feedback_neither_jump_checks_nor_times_out() {
        let mut s = StateInput::new(StateLimits {
            watch: false,
            ..limits()
        });
        assert!(!s.lost());
        assert_eq!(offer_at(&mut s, state(0, 0.3), 0), StateVerdict::Accepted);
        assert!((0..1000).all(|t| !s.update(t * 5 * MS)));
    }

    #[test]
    fn the_velocity_filter_is_undone_exactly_and_a_gap_passes_the_filtered_value() {
        let a = 0.9;
        let mut unfilter = VelocityUnfilter::new(a);
        let truth = [0.3, -0.1, 0.05, 0.2, 0.2];
        let mut filtered = 0.0;
        for (k, v) in truth.iter().enumerate() {
            filtered = a * filtered + (1.0 - a) * v;
            let mut s = state(k as u64 * MS, 0.0);
            s.seq = k as u64 + 1;
            s.velocity_m_s[0] = filtered;
            let out = unfilter.apply(1, &s);
            if k > 0 {
                assert!((out.velocity_m_s[0] - v).abs() < 1e-12, "{k}: {out:?}");
            } else {
                // No previous sample: the filtered value as it is.
                assert_eq!(out.velocity_m_s[0], filtered);
            }
        }
        // seq 7 after 5: a lost sample, no inversion.
        let mut s = state(7 * MS, 0.0);
        s.seq = 7;
        s.velocity_m_s[0] = 0.123;
        assert_eq!(unfilter.apply(1, &s).velocity_m_s[0], 0.123);
        // seq 8 from another publisher: no inversion either.
        s.seq = 8;
        assert_eq!(unfilter.apply(2, &s).velocity_m_s[0], 0.123);
        // Weight 0: unchanged.
        assert_eq!(VelocityUnfilter::new(0.0).apply(1, &s), s);
    }

    #[test]
    fn carrying_extrapolates_along_the_model_acceleration() {
        let mut m = LipmState::at_rest(0.0, 0.0);
        m.x[2] = 1.0;
        let mut s = state(0, 0.0);
        s.velocity_m_s[0] = 0.1;
        let c = carry(&s, 10 * MS, &m);
        assert!((c.x[0] - (0.1 * 0.01 + 0.5 * 0.01 * 0.01)).abs() < 1e-12);
        assert!((c.x[1] - 0.11).abs() < 1e-12);
    }
}
