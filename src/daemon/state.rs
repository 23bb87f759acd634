//! The daemon's CoM-state input: which received estimate may start the QP. Pure and
//! allocation-free; the caller passes the time and the model's prediction.
//!
//! Policy for every received `walkgen::ComState`, in order:
//! 1. a non-finite field: rejected, counted;
//! 2. a stamp more than `state_stale_ms` before or after the tick: rejected as stale, counted
//!    (an old sample, or a clock that is not this machine's `CLOCK_MONOTONIC`);
//! 3. a position, carried to the tick, farther than `state_max_jump_m` from the model's
//!    prediction: rejected as a jump, counted; except for the first state after a state
//!    timeout, which is taken (the model has been running open loop and has drifted).
//!
//! The newest accepted state is used while it is younger than `state_stale_ms`; after that
//! the daemon runs on its internal model. Without an accepted state for `state_timeout_ms`
//! the timeout fires (once per loss) and the daemon brings the robot to a stop.

use crate::controller::ComState;
use crate::msg;

/// What happened to one received state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateVerdict {
    /// Accepted.
    Accepted,
    /// Accepted as the first state after a timeout, whatever its distance to the model.
    Reacquired,
    /// Rejected: a field is NaN or infinite.
    NonFinite,
    /// Rejected: stamped too far from the tick.
    Stale,
    /// Rejected: too far from the model's prediction.
    Jump,
}

/// Thresholds of [`StateInput`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateLimits {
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
    /// Non-finite states rejected.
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
pub fn carry(s: &msg::ComState, to_ns: u64, model: &ComState) -> ComState {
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

impl StateInput {
    /// No state yet.
    pub fn new(limits: StateLimits) -> Self {
        Self {
            limits,
            newest: None,
            last_valid_ns: None,
            lost: false,
            counters: StateCounters::default(),
        }
    }

    /// Takes one received state at the tick woken at `now_ns`, where the model predicts
    /// `model`.
    pub fn offer(&mut self, s: &msg::ComState, now_ns: u64, model: &ComState) -> StateVerdict {
        if !finite(s) {
            self.counters.rejected += 1;
            return StateVerdict::NonFinite;
        }
        if now_ns.abs_diff(s.stamp_ns) > self.limits.stale_ns {
            self.counters.stale += 1;
            return StateVerdict::Stale;
        }
        let carried = carry(s, now_ns, model);
        let jump_m = (carried.x[0] - model.x[0]).hypot(carried.y[0] - model.y[0]);
        let verdict = if self.lost {
            StateVerdict::Reacquired
        } else if jump_m > self.limits.max_jump_m {
            self.counters.jumped += 1;
            return StateVerdict::Jump;
        } else {
            StateVerdict::Accepted
        };
        if self.newest.is_none_or(|n| s.stamp_ns >= n.stamp_ns) || self.lost {
            self.newest = Some(*s);
        }
        self.lost = false;
        self.last_valid_ns = Some(now_ns);
        verdict
    }

    /// Checks the timeout at `now_ns` (only when `watch` is true: measured feedback). Returns
    /// true when it fired at this call.
    pub fn update(&mut self, now_ns: u64, watch: bool) -> bool {
        let last = *self.last_valid_ns.get_or_insert(now_ns);
        if watch && !self.lost && now_ns.saturating_sub(last) > self.limits.timeout_ns {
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

    /// True while the timeout is in force (no accepted state since it fired).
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
            &ComState::at_rest(x_m, 0.0),
            0.8,
        )
    }

    #[test]
    fn each_kind_of_bad_state_is_rejected_and_counted() {
        let mut s = StateInput::new(limits());
        let model = ComState::at_rest(0.0, 0.0);
        let now = 1000 * MS;
        let mut nan = state(now, 0.0);
        nan.velocity_m_s[1] = f64::NAN;
        assert_eq!(s.offer(&nan, now, &model), StateVerdict::NonFinite);
        assert_eq!(
            s.offer(&state(now - 50 * MS, 0.0), now, &model),
            StateVerdict::Stale
        );
        assert_eq!(
            s.offer(&state(now + 50 * MS, 0.0), now, &model),
            StateVerdict::Stale
        );
        assert_eq!(s.offer(&state(now, 0.2), now, &model), StateVerdict::Jump);
        assert_eq!(
            s.offer(&state(now, 0.01), now, &model),
            StateVerdict::Accepted
        );
        let c = s.counters();
        assert_eq!((c.rejected, c.stale, c.jumped, c.timeouts), (1, 2, 1, 0));
        assert!(s.fresh(now).is_some());
        assert!(s.fresh(now + 21 * MS).is_none());
    }

    #[test]
    fn silence_times_out_once_and_the_next_state_is_reacquired() {
        let mut s = StateInput::new(limits());
        let model = ComState::at_rest(0.0, 0.0);
        assert!(!s.update(0, true));
        s.offer(&state(0, 0.0), 0, &model);
        let fired: u32 = (1..=100).map(|t| s.update(t * 5 * MS, true) as u32).sum();
        assert_eq!(fired, 1);
        assert!(s.lost());
        // The model drifted: the robot is 0.3 m away, and it is taken.
        let now = 505 * MS;
        assert_eq!(
            s.offer(&state(now, 0.3), now, &model),
            StateVerdict::Reacquired
        );
        assert!(!s.lost());
        assert_eq!(s.counters().timeouts, 1);
    }

    #[test]
    fn no_timeout_without_watch() {
        let mut s = StateInput::new(limits());
        assert!((0..1000).all(|t| !s.update(t * 5 * MS, false)));
    }

    #[test]
    fn carrying_extrapolates_along_the_model_acceleration() {
        let mut m = ComState::at_rest(0.0, 0.0);
        m.x[2] = 1.0;
        let mut s = state(0, 0.0);
        s.velocity_m_s[0] = 0.1;
        let c = carry(&s, 10 * MS, &m);
        assert!((c.x[0] - (0.1 * 0.01 + 0.5 * 0.01 * 0.01)).abs() < 1e-12);
        assert!((c.x[1] - 0.11).abs() < 1e-12);
    }
}
