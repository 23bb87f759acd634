//! The vertical motion of the CoM of chapter 3 (3.1)/(3.5): a height `c^z(t)` fixed before each
//! QP and synchronized with the gait, which turns the LIPM (2.39) into the linear time-variant
//! `z = c - c^z / (c̈^z + g) c̈` (3.5) while keeping the QP linear (3.1).
//!
//! As in the simulations of 3.4, the profile is made of fifth-order polynomials between
//! *redirection instants* around each double support, each with a given height, vertical
//! velocity and acceleration (3.16):
//!
//! - a lift-off: height `double_support_height_m`, rising at `redirection_speed_m_s`;
//! - the middle of a single support: `single_support_height_m`, at rest;
//! - a touchdown: `double_support_height_m`, falling at `redirection_speed_m_s`;
//! - around standing: at rest at `double_support_height_m` one start double support before the
//!   first lift-off, and one double support after the final touchdown of a stop.
//!
//! The thesis prints only the ranges of (3.16), not where its instants lie nor their
//! accelerations. Ours are a choice: the instants at touchdown and lift-off (the ends of the
//! double support, which fall on MPC samples), and one more in the middle of the single
//! support, so that the single-support height can be set apart from the speed.
//!
//! Every instant has zero vertical acceleration, so the profile is C2 across them (each
//! quintic matches position, velocity and acceleration at both ends). The double support
//! between a touchdown (falling) and a lift-off (rising) dips below `double_support_height_m`:
//! the CoM is lowest in double support and highest in single support, the sinusoid-like path
//! (c) of the introduction to chapter 3.
//!
//! The default, `single_support_height_m = double_support_height_m = com_height_m` and no
//! redirection speed, is chapter 2's constant height: [`VerticalProfile::is_flat`].
//!
//! The profile is fixed at each replan from the gait's phase and its coming lift-offs
//! ([`HeightPlan::set`]); at the samples a double support begins or ends, where the QP's CoP
//! rows lie, its acceleration is zero and the ratio of (3.5) is `c^z / g`.

use serde::{Deserialize, Serialize};

use crate::model::GRAVITY_M_S2;

/// The durations of the gait the profile follows, in control ticks (the gait's own, given by
/// the layers above: this module depends on no gait).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SupportTicks {
    /// Single support of a step.
    pub single_support: u64,
    /// Double support between two steps (and the settling after a stop).
    pub double_support: u64,
    /// Double support after a start command, before the first lift-off.
    pub start_double_support: u64,
}

/// Where the gait is at the replan, as the profile needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepPhase {
    /// Both feet down with no step under way; `start_lift_tick` when a start is commanded
    /// (the first lift-off).
    Standing {
        /// The first lift-off of a start, if one is commanded.
        start_lift_tick: Option<u64>,
    },
    /// Both feet down between two steps, the next lift-off at `lift_tick`.
    Double {
        /// The next lift-off.
        lift_tick: u64,
    },
    /// A foot in the air from `lift_tick` to `land_tick`; `final_step` when it ends a stop.
    Single {
        /// Its lift-off.
        lift_tick: u64,
        /// Its touchdown.
        land_tick: u64,
        /// True when the robot stands after it.
        final_step: bool,
    },
}

/// The heights allowed for a profile, relative to the robot's `com_height_m`: within 10 %, the
/// tolerance of `com_height_m` against the URDF (HRP-2: 0.733 to 0.895 m, around the 0.8 to
/// 0.9 m of (3.16)).
pub const HEIGHT_TOLERANCE: f64 = 0.10;

/// The `[vertical]` table of a robot file, and of a scenario (which overrides the robot's
/// values key by key). Every key is optional; see [`VerticalProfile`] for the defaults.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalFile {
    /// [`VerticalProfile::double_support_height_m`].
    #[serde(default)]
    pub double_support_height_m: Option<f64>,
    /// [`VerticalProfile::single_support_height_m`].
    #[serde(default)]
    pub single_support_height_m: Option<f64>,
    /// [`VerticalProfile::redirection_speed_m_s`].
    #[serde(default)]
    pub redirection_speed_m_s: Option<f64>,
}

impl VerticalFile {
    /// `self` with the keys `over` gives replaced.
    pub fn overridden_by(&self, over: &VerticalFile) -> VerticalFile {
        VerticalFile {
            double_support_height_m: over
                .double_support_height_m
                .or(self.double_support_height_m),
            single_support_height_m: over
                .single_support_height_m
                .or(self.single_support_height_m),
            redirection_speed_m_s: over.redirection_speed_m_s.or(self.redirection_speed_m_s),
        }
    }

    /// The profile of these keys for a robot of CoM height `com_height_m` and gait `ticks`
    /// (control period `tick_s`), checked: every height within [`HEIGHT_TOLERANCE`] of
    /// `com_height_m`, the single support not below the double support, a non-negative
    /// speed, and `c̈^z + g > 0` throughout (the ratio of (3.5) stays positive and finite).
    pub fn resolve(
        &self,
        com_height_m: f64,
        ticks: &SupportTicks,
        tick_s: f64,
    ) -> Result<VerticalProfile, ProfileError> {
        let profile = VerticalProfile {
            double_support_height_m: self.double_support_height_m.unwrap_or(com_height_m),
            single_support_height_m: self.single_support_height_m.unwrap_or(com_height_m),
            redirection_speed_m_s: self.redirection_speed_m_s.unwrap_or(0.0),
        };
        let (lo, hi) = (
            com_height_m * (1.0 - HEIGHT_TOLERANCE),
            com_height_m * (1.0 + HEIGHT_TOLERANCE),
        );
        for (key, h) in [
            ("double_support_height_m", profile.double_support_height_m),
            ("single_support_height_m", profile.single_support_height_m),
        ] {
            if !(h.is_finite() && h >= lo && h <= hi) {
                return Err(ProfileError::new(
                    key,
                    format!(
                        "must be within 10 % of com_height_m ({com_height_m} m): {lo:.4} to {hi:.4} m, got {h}"
                    ),
                ));
            }
        }
        if profile.single_support_height_m < profile.double_support_height_m {
            return Err(ProfileError::new(
                "single_support_height_m",
                format!(
                    "must not be below double_support_height_m ({} m): the CoM is highest in single support, got {}",
                    profile.double_support_height_m, profile.single_support_height_m
                ),
            ));
        }
        let v = profile.redirection_speed_m_s;
        if !(v.is_finite() && v >= 0.0) {
            return Err(ProfileError::new(
                "redirection_speed_m_s",
                format!("must be non-negative and finite, got {v}"),
            ));
        }
        if let Some((key, acc)) = profile.lowest_acceleration(ticks, tick_s)
            && acc + GRAVITY_M_S2 <= 0.0
        {
            return Err(ProfileError::new(
                key,
                format!(
                    "the CoM would fall faster than gravity: c''z + g = {:.3} m/s^2 <= 0 (3.5)",
                    acc + GRAVITY_M_S2
                ),
            ));
        }
        Ok(profile)
    }
}

/// A profile key out of its domain: the key and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `{key}`: {reason}")]
pub struct ProfileError {
    /// The offending key, dotted (`vertical.redirection_speed_m_s`), or `vertical` for the
    /// table as a whole.
    pub key: String,
    /// What is wrong, with the value found.
    pub reason: String,
}

impl ProfileError {
    /// The key `vertical.{key}` of the `[vertical]` table, or the table itself for `""`.
    pub fn new(key: &str, reason: String) -> Self {
        let key = if key.is_empty() {
            "vertical".to_string()
        } else {
            format!("vertical.{key}")
        };
        Self { key, reason }
    }
}

/// The resolved height profile of a robot (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalProfile {
    /// `c^z` at the redirection instants (lift-off, touchdown) and while standing, metres.
    pub double_support_height_m: f64,
    /// `c^z` in the middle of single support, metres.
    pub single_support_height_m: f64,
    /// `|ċ^z|` at the redirection instants: rising at a lift-off, falling at a touchdown, m/s.
    pub redirection_speed_m_s: f64,
}

impl VerticalProfile {
    /// Chapter 2's constant height `com_height_m`.
    pub fn flat(com_height_m: f64) -> Self {
        Self {
            double_support_height_m: com_height_m,
            single_support_height_m: com_height_m,
            redirection_speed_m_s: 0.0,
        }
    }

    /// True for chapter 2's constant height `com_height_m`: the LMPC then uses the LTI
    /// matrices (2.40)-(2.46) unchanged.
    pub fn is_flat(&self, com_height_m: f64) -> bool {
        *self == Self::flat(com_height_m)
    }

    /// The lowest vertical acceleration of a walk's segments, with the key that sets it (the
    /// redirection speed for the double supports, the single-support height for the single
    /// supports); `None` without a step.
    fn lowest_acceleration(
        &self,
        ticks: &SupportTicks,
        tick_s: f64,
    ) -> Option<(&'static str, f64)> {
        let h = self.double_support_height_m;
        let (v, top) = (self.redirection_speed_m_s, self.single_support_height_m);
        let half_ss = (ticks.single_support / 2) as f64 * tick_s;
        let second_ss = (ticks.single_support - ticks.single_support / 2) as f64 * tick_s;
        let ds = ticks.double_support as f64 * tick_s;
        let start = ticks.start_double_support as f64 * tick_s;
        let segments = [
            ("redirection_speed_m_s", Segment::new((h, -v), (h, v), ds)),
            (
                "redirection_speed_m_s",
                Segment::new((h, 0.0), (h, v), start),
            ),
            ("redirection_speed_m_s", Segment::new((h, -v), (h, 0.0), ds)),
            (
                "single_support_height_m",
                Segment::new((h, v), (top, 0.0), half_ss),
            ),
            (
                "single_support_height_m",
                Segment::new((top, 0.0), (h, -v), second_ss),
            ),
        ];
        segments
            .iter()
            .filter(|(_, s)| s.duration_s > 0.0)
            .map(|(key, s)| (*key, s.lowest_acceleration()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// The vertical state of the CoM at an instant: `c^z` and its derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VerticalState {
    /// Height, metres.
    pub position_m: f64,
    /// Vertical velocity, m/s.
    pub velocity_m_s: f64,
    /// Vertical acceleration, m/s^2.
    pub acceleration_m_s2: f64,
    /// Vertical jerk, m/s^3.
    pub jerk_m_s3: f64,
}

impl VerticalState {
    /// At rest at `height_m`.
    pub fn at_rest(height_m: f64) -> Self {
        Self {
            position_m: height_m,
            ..Self::default()
        }
    }

    /// The ratio of the LTV LIPM (3.5), `c^z / (c̈^z + g)`, s² (chapter 2's `h/g` at rest).
    pub fn cop_ratio_s2(&self) -> f64 {
        self.position_m / (self.acceleration_m_s2 + GRAVITY_M_S2)
    }

    /// The rate of [`Self::cop_ratio_s2`], `(ċ^z (c̈^z + g) - c^z c⃛^z) / (c̈^z + g)²`, s.
    pub fn cop_ratio_rate_s(&self) -> f64 {
        let d = self.acceleration_m_s2 + GRAVITY_M_S2;
        (self.velocity_m_s * d - self.position_m * self.jerk_m_s3) / (d * d)
    }

    /// `(c̈^z + g) / c^z`, the LTV pendulum's `omega^2`, 1/s².
    pub fn omega2_s2(&self) -> f64 {
        (self.acceleration_m_s2 + GRAVITY_M_S2) / self.position_m
    }
}

/// A quintic from `(p0, v0, 0)` to `(p1, v1, 0)` over `duration_s`: zero acceleration at both
/// ends, so consecutive segments join in C2.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    /// `p(t) = p0 + v0 t + c3 t³ + c4 t⁴ + c5 t⁵`.
    p0: f64,
    v0: f64,
    c: [f64; 3],
    duration_s: f64,
}

impl Segment {
    fn new((p0, v0): (f64, f64), (p1, v1): (f64, f64), duration_s: f64) -> Self {
        if duration_s <= 0.0 {
            return Self {
                p0: p1,
                v0: 0.0,
                c: [0.0; 3],
                duration_s: 0.0,
            };
        }
        // The quintic with p(0) = p0, p'(0) = v0, p''(0) = 0, p(T) = p1, p'(T) = v1,
        // p''(T) = 0: with d = p1 - p0 - v0 T and e = (v1 - v0) T, the three remaining
        // coefficients solve [1 1 1; 3 4 5; 6 12 20] (c3 T³, c4 T⁴, c5 T⁵) = (d, e, 0).
        let t = duration_s;
        let d = p1 - p0 - v0 * t;
        let e = (v1 - v0) * t;
        let (t3, t4, t5) = (t * t * t, t * t * t * t, t * t * t * t * t);
        Self {
            p0,
            v0,
            c: [
                (10.0 * d - 4.0 * e) / t3,
                (-15.0 * d + 7.0 * e) / t4,
                (6.0 * d - 3.0 * e) / t5,
            ],
            duration_s,
        }
    }

    fn eval(&self, t_s: f64) -> VerticalState {
        let t = t_s.clamp(0.0, self.duration_s);
        let [c3, c4, c5] = self.c;
        VerticalState {
            position_m: self.p0 + self.v0 * t + ((c5 * t + c4) * t + c3) * t * t * t,
            velocity_m_s: self.v0 + ((5.0 * c5 * t + 4.0 * c4) * t + 3.0 * c3) * t * t,
            acceleration_m_s2: ((20.0 * c5 * t + 12.0 * c4) * t + 6.0 * c3) * t,
            jerk_m_s3: (60.0 * c5 * t + 24.0 * c4) * t + 6.0 * c3,
        }
    }

    /// The lowest acceleration on the segment: the acceleration is a cubic vanishing at both
    /// ends, so its extremes are at the roots of the jerk.
    fn lowest_acceleration(&self) -> f64 {
        let [c3, c4, c5] = self.c;
        // jerk = 60 c5 t² + 24 c4 t + 6 c3.
        let (a, b, c) = (60.0 * c5, 24.0 * c4, 6.0 * c3);
        let mut lowest = 0.0_f64;
        let mut consider = |t: f64| {
            if t > 0.0 && t < self.duration_s {
                lowest = lowest.min(self.eval(t).acceleration_m_s2);
            }
        };
        if a.abs() < 1e-300 {
            if b.abs() > 0.0 {
                consider(-c / b);
            }
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                consider((-b + disc.sqrt()) / (2.0 * a));
                consider((-b - disc.sqrt()) / (2.0 * a));
            }
        }
        lowest
    }
}

/// One redirection instant: a tick, with the height and vertical velocity there (zero
/// acceleration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Knot {
    /// The control tick.
    pub tick: u64,
    /// `c^z`, metres.
    pub height_m: f64,
    /// `ċ^z`, m/s.
    pub velocity_m_s: f64,
}

/// The height profile fixed before one QP: the redirection instants from the current phase to
/// past the horizon, in time order, evaluated between them by the quintics of (3.16).
#[derive(Debug, Clone, PartialEq)]
pub struct HeightPlan {
    profile: VerticalProfile,
    tick_s: f64,
    knots: Vec<Knot>,
}

impl HeightPlan {
    /// An empty plan (standing at the double-support height) with room for `knots` instants.
    pub fn with_capacity(profile: VerticalProfile, tick_s: f64, knots: usize) -> Self {
        Self {
            profile,
            tick_s,
            knots: Vec::with_capacity(knots),
        }
    }

    /// Forgets every instant (standing at the double-support height).
    pub fn clear(&mut self) {
        self.knots.clear();
    }

    /// The redirection instants, in time order.
    pub fn knots(&self) -> &[Knot] {
        &self.knots
    }

    /// Rewrites the instants for a gait in `phase` whose lift-offs after it are `lifts`
    /// (tick, whether the step it begins is the final step of a stop), and whose last final
    /// touchdown (when the robot stands after a stop) was at `final_touchdown`.
    pub fn set(
        &mut self,
        ticks: &SupportTicks,
        (phase, final_touchdown): (StepPhase, Option<u64>),
        lifts: &[(u64, bool)],
    ) {
        let p = self.profile;
        let (h, v) = (p.double_support_height_m, p.redirection_speed_m_s);
        self.knots.clear();
        let rest = |tick| Knot {
            tick,
            height_m: h,
            velocity_m_s: 0.0,
        };
        let touchdown = |tick| Knot {
            tick,
            height_m: h,
            velocity_m_s: -v,
        };
        let settled = |tick: u64| tick + ticks.double_support;
        match phase {
            StepPhase::Standing { start_lift_tick } => {
                if let Some(td) = final_touchdown {
                    self.push(touchdown(td));
                    self.push(rest(settled(td)));
                }
                if let Some(lift_tick) = start_lift_tick {
                    let ramp = lift_tick.saturating_sub(ticks.start_double_support);
                    let after = final_touchdown.map_or(ramp, |td| ramp.max(settled(td)));
                    if after < lift_tick {
                        self.push(rest(after));
                    }
                }
            }
            StepPhase::Double { lift_tick } => {
                self.push(touchdown(lift_tick.saturating_sub(ticks.double_support)));
            }
            StepPhase::Single {
                lift_tick,
                land_tick,
                final_step,
            } => self.push_single_support(ticks, lift_tick, land_tick, final_step),
        }
        for &(lift, last) in lifts {
            self.push_single_support(ticks, lift, lift + ticks.single_support, last);
        }
    }

    /// The instants of a single support from `lift` to `land`, and the settling after it when
    /// it ends a stop.
    fn push_single_support(&mut self, ticks: &SupportTicks, lift: u64, land: u64, last: bool) {
        let p = self.profile;
        let (h, v) = (p.double_support_height_m, p.redirection_speed_m_s);
        self.push(Knot {
            tick: lift,
            height_m: h,
            velocity_m_s: v,
        });
        self.push(Knot {
            tick: lift + (land - lift) / 2,
            height_m: p.single_support_height_m,
            velocity_m_s: 0.0,
        });
        self.push(Knot {
            tick: land,
            height_m: h,
            velocity_m_s: -v,
        });
        if last {
            self.push(Knot {
                tick: land + ticks.double_support,
                height_m: h,
                velocity_m_s: 0.0,
            });
        }
    }

    /// Appends `knot`, replacing the instants at or after its tick (a lift-off earlier than a
    /// settling it interrupts).
    fn push(&mut self, knot: Knot) {
        while self.knots.last().is_some_and(|k| k.tick >= knot.tick) {
            self.knots.pop();
        }
        self.knots.push(knot);
    }

    /// The vertical state at `tick`: on the quintic from the last instant at or before it to
    /// the next one (at an instant: its height and velocity, the acceleration zero, the jerk
    /// that of the quintic it starts); at rest at the double-support height before the first
    /// instant, and at rest at the last one's height from it on.
    pub fn at(&self, tick: u64) -> VerticalState {
        self.at_offset(tick, 0.0)
    }

    /// The vertical state `offset_s` seconds (`0 <= offset_s <` one tick) after `tick`, on the
    /// same quintic as [`Self::at`] of `tick`.
    pub fn at_offset(&self, tick: u64, offset_s: f64) -> VerticalState {
        let end = self.knots.partition_point(|k| k.tick <= tick);
        match (
            end.checked_sub(1).map(|i| self.knots[i]),
            self.knots.get(end),
        ) {
            (Some(a), Some(b)) => Segment::new(
                (a.height_m, a.velocity_m_s),
                (b.height_m, b.velocity_m_s),
                (b.tick - a.tick) as f64 * self.tick_s,
            )
            .eval((tick - a.tick) as f64 * self.tick_s + offset_s),
            (Some(last), None) => VerticalState::at_rest(last.height_m),
            (None, _) => VerticalState::at_rest(self.profile.double_support_height_m),
        }
    }
}

/// Most redirection instants a plan over `horizon_ticks` can hold for the gait `ticks`: four
/// per step (lift-off, middle, touchdown, settling) for every step that starts in the horizon,
/// plus the current one, its settling and the ramp of a start.
pub fn max_knots(ticks: &SupportTicks, horizon_ticks: u64) -> usize {
    let steps = horizon_ticks / (ticks.single_support + ticks.double_support).max(1) + 2;
    4 * steps as usize + 4
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ticks() -> SupportTicks {
        SupportTicks {
            single_support: 140,
            double_support: 20,
            start_double_support: 160,
        }
    }

    fn step_period(t: &SupportTicks) -> u64 {
        t.single_support + t.double_support
    }

    fn walking() -> VerticalProfile {
        VerticalFile {
            double_support_height_m: Some(0.80),
            single_support_height_m: Some(0.85),
            redirection_speed_m_s: Some(0.1),
        }
        .resolve(0.814, &ticks(), 0.005)
        .unwrap()
    }

    /// A start at tick 0 (lift-off at 160), four steps, the last a final one.
    fn plan(profile: VerticalProfile) -> HeightPlan {
        let t = ticks();
        let mut plan = HeightPlan::with_capacity(profile, 0.005, 64);
        let lifts: Vec<(u64, bool)> = (0..4)
            .map(|k| (160 + k * step_period(&t), k == 3))
            .collect();
        plan.set(
            &t,
            (
                StepPhase::Standing {
                    start_lift_tick: Some(160),
                },
                None,
            ),
            &lifts,
        );
        plan
    }

    #[test]
    fn the_com_is_lowest_in_double_support_and_highest_in_single_support() {
        let plan = plan(walking());
        let t = ticks();
        for k in 0..3u64 {
            let lift = 160 + k * step_period(&t);
            let land = lift + t.single_support;
            let ss: Vec<f64> = (lift..=land).map(|i| plan.at(i).position_m).collect();
            let ds: Vec<f64> = (land..=land + t.double_support)
                .map(|i| plan.at(i).position_m)
                .collect();
            let (ss_max, ss_min) = (
                ss.iter().cloned().fold(f64::MIN, f64::max),
                ss.iter().cloned().fold(f64::MAX, f64::min),
            );
            let ds_max = ds.iter().cloned().fold(f64::MIN, f64::max);
            let ds_min = ds.iter().cloned().fold(f64::MAX, f64::min);
            // Highest in the middle of the single support, lowest inside the double support.
            assert!((ss_max - 0.85).abs() < 1e-12, "step {k}: {ss_max}");
            assert!(ds_min < 0.80 - 1e-4, "step {k}: {ds_min}");
            assert!(ds_min < ss_min && ds_max <= ss_max, "step {k}");
            let step_min = (lift..land + t.double_support)
                .min_by(|a, b| plan.at(*a).position_m.total_cmp(&plan.at(*b).position_m))
                .unwrap();
            assert!(
                step_min > land && step_min < land + t.double_support,
                "step {k}: min at {step_min}"
            );
        }
        // At rest where the start's ramp begins and after the final step's settling.
        let start = plan.at(0);
        assert_eq!(
            (
                start.position_m,
                start.velocity_m_s,
                start.acceleration_m_s2
            ),
            (0.80, 0.0, 0.0)
        );
        let end = 160 + 3 * step_period(&t) + t.single_support + t.double_support;
        assert_eq!(plan.at(end + 50), VerticalState::at_rest(0.80));
    }

    #[test]
    fn the_profile_is_c2_at_the_redirection_instants() {
        let plan = plan(walking());
        let eps = 1e-7;
        assert!(plan.knots().len() > 10);
        for k in plan.knots() {
            if k.tick == 0 {
                continue;
            }
            let before = plan.at_offset(k.tick - 1, 0.005 - eps);
            let after = plan.at_offset(k.tick, eps);
            assert!((before.position_m - after.position_m).abs() < 1e-6, "{k:?}");
            assert!(
                (before.velocity_m_s - after.velocity_m_s).abs() < 1e-5,
                "{k:?}"
            );
            assert!(
                (before.acceleration_m_s2 - after.acceleration_m_s2).abs() < 1e-4,
                "{k:?}: {before:?} {after:?}"
            );
            let at = plan.at(k.tick);
            assert_eq!(
                (at.position_m, at.velocity_m_s),
                (k.height_m, k.velocity_m_s)
            );
            assert!(at.acceleration_m_s2.abs() < 1e-9);
        }
    }

    #[test]
    fn a_flat_profile_is_chapter_2s_constant_height_bit_for_bit() {
        let plan = plan(VerticalProfile::flat(0.814));
        for tick in 0..3000 {
            let s = plan.at(tick);
            assert_eq!(s, VerticalState::at_rest(0.814), "tick {tick}");
            assert_eq!(s.cop_ratio_s2().to_bits(), (0.814 / GRAVITY_M_S2).to_bits());
        }
    }

    #[test]
    fn bad_profiles_are_typed_errors_naming_the_key() {
        let t = ticks();
        let err = |file: VerticalFile| {
            let key = file.resolve(0.814, &t, 0.005).unwrap_err().key;
            key.strip_prefix("vertical.").unwrap().to_string()
        };
        let file = |ds, ss, v| VerticalFile {
            double_support_height_m: ds,
            single_support_height_m: ss,
            redirection_speed_m_s: v,
        };
        assert_eq!(err(file(Some(0.6), None, None)), "double_support_height_m");
        assert_eq!(err(file(None, Some(1.2), None)), "single_support_height_m");
        assert_eq!(
            err(file(Some(0.85), Some(0.80), None)),
            "single_support_height_m"
        );
        assert_eq!(err(file(None, None, Some(-0.05))), "redirection_speed_m_s");
        assert_eq!(
            err(file(None, None, Some(f64::NAN))),
            "redirection_speed_m_s"
        );
        // A steep rise and fall in a short single support: the CoM would have to fall faster
        // than gravity.
        let short = SupportTicks {
            single_support: 20,
            ..t
        };
        let e = file(Some(0.75), Some(0.89), None)
            .resolve(0.814, &short, 0.005)
            .unwrap_err();
        assert_eq!(e.key, "vertical.single_support_height_m");
        assert!(e.reason.contains("c''z + g"), "{e}");
        // A redirection so fast that the single support overshoots and comes down hard.
        assert!(
            file(None, None, Some(5.0))
                .resolve(0.814, &t, 0.005)
                .is_err()
        );
        assert!(
            file(None, None, None)
                .resolve(0.814, &t, 0.005)
                .unwrap()
                .is_flat(0.814)
        );
    }
}
