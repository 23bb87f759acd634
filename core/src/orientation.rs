//! Trunk and foot yaws previewed before the QP (Section 2.4, procedure of 2.9.5), so that the
//! CoP and footstep constraints stay linear.
//!
//! The trunk yaw rate goes from its current value and acceleration to the commanded one
//! through a smooth ramp (cubic rate, hence a fourth-order polynomial in yaw, step 1 of 2.9.5)
//! whose peak acceleration respects the hip-yaw acceleration limit (steps 4-5). The commanded rate is
//! first clamped to the hip-yaw velocity limit and to the rate the feet can follow with at
//! most `max_feet_angle` between them (steps 2, 8). Each previewed support foot is aligned with
//! the trunk in the middle of its support period (step 6), then clamped to the feet-angle limit
//! relative to the foot it lands beside (step 8), to the hip-yaw range of its leg over the
//! time it stays on the ground (steps 3, 10), to the turn its swing can make within the
//! hip-yaw velocity limit (step 7), and to the yaws beside which the next foot can still land
//! parallel, with its own hip in range (step 9: a rectangular double support, so that the
//! robot can always stop). When no yaw fits, the rate is halved and the process restarts
//! (step 10).

use crate::robot::{FeetAngleLimits, Foot, HipYawLimits};
use crate::swing::Quintic;

/// Trunk yaw over the horizon: a smooth rate ramp of `ramp_s`, then a constant rate.
///
/// The ramp is the cubic Hermite rate that starts at the current rate and acceleration and
/// reaches the target rate with zero acceleration, so the yaw is a fourth-order polynomial
/// (step 1 of 2.9.5). Starting from the current acceleration matters because the preview runs
/// at every replan: a ramp that started from zero acceleration each time would, replanned
/// every 5 ms tick, barely move the rate (the trunk kept turning for seconds after a stop).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrunkYawProfile {
    /// Yaw at the replan, radians.
    pub yaw0_rad: f64,
    /// Rate at the replan, rad/s.
    pub rate0_rad_s: f64,
    /// Acceleration at the replan, rad/s^2.
    pub acc0_rad_s2: f64,
    /// Rate reached at the end of the ramp, rad/s.
    pub rate_target_rad_s: f64,
    /// Ramp duration, seconds (0 for a constant rate).
    pub ramp_s: f64,
}

impl TrunkYawProfile {
    /// A constant rate from `yaw0_rad`.
    pub fn constant(yaw0_rad: f64, rate_rad_s: f64) -> Self {
        Self {
            yaw0_rad,
            rate0_rad_s: rate_rad_s,
            acc0_rad_s2: 0.0,
            rate_target_rad_s: rate_rad_s,
            ramp_s: 0.0,
        }
    }

    /// Yaw `t_s` seconds after the replan.
    pub fn yaw_at(&self, t_s: f64) -> f64 {
        if self.ramp_s <= 0.0 {
            return self.yaw0_rad + self.rate_target_rad_s * t_s;
        }
        let t_ramp = t_s.min(self.ramp_s);
        let x = t_ramp / self.ramp_s;
        let (x2, x3, x4) = (x * x, x * x * x, x * x * x * x);
        // Integrals of the Hermite basis: h00, h10 (times the ramp), h01.
        let ramp_yaw = self.ramp_s
            * (self.rate0_rad_s * (0.5 * x4 - x3 + x)
                + self.acc0_rad_s2 * self.ramp_s * (0.25 * x4 - 2.0 / 3.0 * x3 + 0.5 * x2)
                + self.rate_target_rad_s * (x3 - 0.5 * x4));
        self.yaw0_rad + ramp_yaw + self.rate_target_rad_s * (t_s - t_ramp)
    }

    /// Yaw rate `t_s` seconds after the replan.
    pub fn rate_at(&self, t_s: f64) -> f64 {
        if self.ramp_s <= 0.0 || t_s >= self.ramp_s {
            return self.rate_target_rad_s;
        }
        let x = t_s / self.ramp_s;
        let (x2, x3) = (x * x, x * x * x);
        self.rate0_rad_s * (2.0 * x3 - 3.0 * x2 + 1.0)
            + self.acc0_rad_s2 * self.ramp_s * (x3 - 2.0 * x2 + x)
            + self.rate_target_rad_s * (3.0 * x2 - 2.0 * x3)
    }

    /// Yaw acceleration `t_s` seconds after the replan.
    pub fn acc_at(&self, t_s: f64) -> f64 {
        if self.ramp_s <= 0.0 || t_s >= self.ramp_s {
            return 0.0;
        }
        ramp_acceleration(
            self.rate_target_rad_s - self.rate0_rad_s,
            self.acc0_rad_s2,
            self.ramp_s,
            t_s / self.ramp_s,
        )
    }

    /// Smallest and largest rate over `[t0, t1]`: at the ends, or where the acceleration (a
    /// quadratic in time during the ramp) vanishes.
    pub fn rate_extremes(&self, t0: f64, t1: f64) -> (f64, f64) {
        let mut span = Span::EMPTY;
        let mut probe = |t: f64| span.add(self.rate_at(t));
        probe(t0);
        probe(t1);
        if self.ramp_s > 0.0 {
            let (dw, a0, ramp) = (
                self.rate_target_rad_s - self.rate0_rad_s,
                self.acc0_rad_s2,
                self.ramp_s,
            );
            // acc(x) = qa x^2 + qb x + a0.
            let (qa, qb) = (3.0 * a0 - 6.0 * dw / ramp, 6.0 * dw / ramp - 4.0 * a0);
            let mut root = |x: f64| {
                let t = x * ramp;
                if (0.0..=1.0).contains(&x) && t > t0 && t < t1 {
                    probe(t);
                }
            };
            if qa.abs() > 1e-12 {
                let disc = qb * qb - 4.0 * qa * a0;
                if disc >= 0.0 {
                    root((-qb + disc.sqrt()) / (2.0 * qa));
                    root((-qb - disc.sqrt()) / (2.0 * qa));
                }
            } else if qb.abs() > 1e-12 {
                root(-a0 / qb);
            }
        }
        (span.lo, span.hi)
    }
}

/// The smallest and largest of the values added to it.
#[derive(Debug, Clone, Copy)]
struct Span {
    lo: f64,
    hi: f64,
}

impl Span {
    const EMPTY: Self = Self {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
    };

    fn add(&mut self, value: f64) {
        self.lo = self.lo.min(value);
        self.hi = self.hi.max(value);
    }
}

/// Acceleration of the Hermite rate ramp at `x` (fraction of the ramp) for a rate change `dw`,
/// an initial acceleration `a0` and a ramp of `ramp_s`.
fn ramp_acceleration(dw: f64, a0: f64, ramp_s: f64, x: f64) -> f64 {
    6.0 * x * (1.0 - x) * dw / ramp_s + (3.0 * x * x - 4.0 * x + 1.0) * a0
}

/// Largest acceleration magnitude over a ramp: at its start (`a0`; it ends at zero) or at the
/// vertex of the quadratic.
fn ramp_peak_acceleration(dw: f64, a0: f64, ramp_s: f64) -> f64 {
    let (qa, qb) = (3.0 * a0 - 6.0 * dw / ramp_s, 6.0 * dw / ramp_s - 4.0 * a0);
    let mut peak = a0.abs();
    if qa.abs() > 1e-12 {
        let x = -qb / (2.0 * qa);
        if (0.0..=1.0).contains(&x) {
            peak = peak.max(ramp_acceleration(dw, a0, ramp_s, x).abs());
        }
    }
    peak
}

/// Yaw, rate and acceleration of a swing foot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingYaw {
    /// Yaw, radians.
    pub yaw_rad: f64,
    /// Yaw rate, rad/s.
    pub rate_rad_s: f64,
    /// Yaw acceleration, rad/s^2.
    pub acc_rad_s2: f64,
}

/// Limits the preview respects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationLimits {
    /// Hip-yaw joint limits.
    pub hip_yaw: HipYawLimits,
    /// Yaw limits between the two feet.
    pub feet_angle: FeetAngleLimits,
    /// Duration of one step, seconds.
    pub step_period_s: f64,
    /// Shortest rate ramp, seconds.
    pub min_ramp_s: f64,
}

/// One previewed landing, times in seconds after the replan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepTiming {
    /// The landing foot.
    pub foot: Foot,
    /// Touchdown time.
    pub land_s: f64,
    /// Time the foot lifts again (end of its stay on the ground).
    pub ground_end_s: f64,
    /// Duration of the swing that lands it, seconds.
    pub swing_s: f64,
    /// The final step of a stop: same yaw as the foot it lands beside.
    pub aligned_stop: bool,
    /// A landing whose yaw may no longer change (frozen before touchdown).
    pub frozen_yaw_rad: Option<f64>,
}

/// What the preview starts from.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationInput<'a> {
    /// Trunk yaw now, radians.
    pub trunk_yaw_rad: f64,
    /// Trunk yaw rate now, rad/s.
    pub trunk_rate_rad_s: f64,
    /// Trunk yaw acceleration now, rad/s^2.
    pub trunk_acc_rad_s2: f64,
    /// The foot on the ground that the first previewed step lands beside, its yaw and the time
    /// it lifts again (seconds after the replan).
    pub support: (Foot, f64, f64),
    /// Yaw of the other foot: where it stands, or where it lifted off when it swings.
    pub other_yaw_rad: f64,
    /// The yaw state of the other foot now when it swings (it lands as step 0).
    pub swing_yaw: Option<SwingYaw>,
    /// Commanded yaw rate, rad/s.
    pub command_wz_rad_s: f64,
    /// Previewed landings, in time order, alternating feet starting with `support.0.other()`.
    pub steps: &'a [StepTiming],
}

/// The result: a trunk profile and one yaw per previewed landing.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationPreview {
    /// Trunk yaw over the horizon.
    pub trunk: TrunkYawProfile,
    /// Yaw of each previewed landing, radians.
    pub step_yaws_rad: Vec<f64>,
    /// True when the commanded rate had to be reduced.
    pub rate_limited: bool,
}

impl OrientationPreview {
    /// An empty preview (constant zero yaw) with room for `steps` landings.
    pub fn with_capacity(steps: usize) -> Self {
        Self {
            trunk: TrunkYawProfile::constant(0.0, 0.0),
            step_yaws_rad: Vec::with_capacity(steps),
            rate_limited: false,
        }
    }
}

const MAX_RETRIES: usize = 12;

/// Runs the preview of 2.9.5 into `out` (its storage reused).
pub fn preview(input: &OrientationInput, limits: &OrientationLimits, out: &mut OrientationPreview) {
    // Turning, the landings alternate between toes apart and toes together: two steps turn by
    // at most the sum of both limits.
    let follow_rate = (limits.feet_angle.together_rad + limits.feet_angle.apart_rad)
        / (2.0 * limits.step_period_s);
    let rate_cap = limits.hip_yaw.velocity_rad_s.min(follow_rate);
    let mut target = input.command_wz_rad_s.clamp(-rate_cap, rate_cap);
    out.rate_limited = target != input.command_wz_rad_s;
    for _ in 0..MAX_RETRIES {
        out.trunk = trunk_profile(input, limits, target);
        if foot_yaws(input, limits, &out.trunk, &mut out.step_yaws_rad) {
            return;
        }
        target *= 0.5;
        out.rate_limited = true;
        if target.abs() < 1e-4 {
            target = 0.0;
        }
    }
    // No fully consistent preview: keep the clamped yaws of the slowest attempt, which are
    // those in `out`.
}

fn trunk_profile(
    input: &OrientationInput,
    limits: &OrientationLimits,
    target: f64,
) -> TrunkYawProfile {
    let (r0, a0) = (input.trunk_rate_rad_s, input.trunk_acc_rad_s2);
    let dw = target - r0;
    if dw == 0.0 && a0 == 0.0 {
        return TrunkYawProfile::constant(input.trunk_yaw_rad, target);
    }
    // The shortest ramp (from `min_ramp_s`, growing by 10 %) whose peak acceleration respects
    // the hip-yaw limit (steps 4-5); the initial acceleration is the current one, which the
    // previous profile kept within the limit.
    let acc_max = limits.hip_yaw.acceleration_rad_s2.max(a0.abs());
    let mut ramp_s = (1.5 * dw.abs() / limits.hip_yaw.acceleration_rad_s2).max(limits.min_ramp_s);
    for _ in 0..64 {
        if ramp_peak_acceleration(dw, a0, ramp_s) <= acc_max * (1.0 + 1e-9) {
            break;
        }
        ramp_s *= 1.1;
    }
    TrunkYawProfile {
        yaw0_rad: input.trunk_yaw_rad,
        rate0_rad_s: r0,
        acc0_rad_s2: a0,
        rate_target_rad_s: target,
        ramp_s,
    }
}

/// Extremes of the trunk yaw over `[t0, t1]`.
fn trunk_range(trunk: &TrunkYawProfile, t0: f64, t1: f64) -> (f64, f64) {
    let mut span = Span::EMPTY;
    let mut probe = |t: f64| span.add(trunk.yaw_at(t));
    probe(t0);
    probe(t1);
    // Where the rate keeps its sign the yaw is monotonic and the ends bound it; a rate
    // crossing zero inside the ramp gives an interior extremum, found by probing.
    let (rate_lo, rate_hi) = trunk.rate_extremes(t0, t1);
    if rate_lo < 0.0 && rate_hi > 0.0 {
        for k in 1..8 {
            probe(t0 + (t1 - t0) * k as f64 / 8.0);
        }
    }
    (span.lo, span.hi)
}

/// Interval of foot yaws keeping the hip of `foot`'s leg in range while the trunk spans
/// `[trunk_lo, trunk_hi]`: hip = trunk - foot in `[lower, upper]`.
fn hip_interval(limits: &HipYawLimits, foot: Foot, trunk_lo: f64, trunk_hi: f64) -> (f64, f64) {
    let (lower, upper) = limits.range(foot);
    (trunk_hi - upper, trunk_lo - lower)
}

const TOL_RAD: f64 = 1e-9;

/// Writes the yaws of the previewed landings into `yaws`, or the clamped yaws when a limit
/// could not be met, and returns false in that case.
fn foot_yaws(
    input: &OrientationInput,
    limits: &OrientationLimits,
    trunk: &TrunkYawProfile,
    yaws: &mut Vec<f64>,
) -> bool {
    let mut ok = true;
    let (support_foot, support_yaw, support_end) = input.support;
    let (tlo, thi) = trunk_range(trunk, 0.0, support_end.max(0.0));
    let (lo, hi) = hip_interval(&limits.hip_yaw, support_foot, tlo, thi);
    if support_yaw < lo - TOL_RAD || support_yaw > hi + TOL_RAD {
        ok = false;
    }
    yaws.clear();
    let mut previous_yaw = support_yaw;
    // The yaw each foot last stood at: where its next swing starts from.
    let mut stood_yaw = [0.0; 2];
    stood_yaw[support_foot.index()] = support_yaw;
    stood_yaw[support_foot.other().index()] = input.other_yaw_rad;
    for (j, step) in input.steps.iter().enumerate() {
        // Where the swing that lands it starts from: the foot in the air now (step 0), from its
        // state now; a later one from rest where that foot stood, at lift-off.
        let swing_start = match (j, input.swing_yaw) {
            (0, Some(now)) => (now, 0.0, true),
            _ => (
                SwingYaw {
                    yaw_rad: stood_yaw[step.foot.index()],
                    rate_rad_s: 0.0,
                    acc_rad_s2: 0.0,
                },
                step.land_s - step.swing_s,
                false,
            ),
        };
        let yaw = if let Some(frozen) = step.frozen_yaw_rad {
            frozen
        } else {
            let (tlo, thi) = trunk_range(trunk, step.land_s, step.ground_end_s);
            let (hlo, hhi) = hip_interval(&limits.hip_yaw, step.foot, tlo, thi);
            let (alo, ahi) = limits.feet_angle.range(step.foot);
            let (flo, fhi) = (previous_yaw + alo, previous_yaw + ahi);
            let (slo, shi) = swing_interval(limits, trunk, swing_start, step.land_s);
            let (nlo, nhi) = rectangular_interval(limits, trunk, step);
            let lo = hlo.max(flo).max(slo).max(nlo);
            let hi = hhi.min(fhi).min(shi).min(nhi);
            let desired = if step.aligned_stop {
                previous_yaw
            } else {
                trunk.yaw_at(0.5 * (step.land_s + step.ground_end_s))
            };
            if lo > hi + TOL_RAD
                || (step.aligned_stop && (desired < lo - TOL_RAD || desired > hi + TOL_RAD))
            {
                ok = false;
                desired.clamp(flo, fhi)
            } else if step.aligned_stop {
                desired
            } else {
                desired.clamp(lo, hi.max(lo))
            }
        };
        yaws.push(yaw);
        previous_yaw = yaw;
        stood_yaw[step.foot.index()] = yaw;
    }
    ok
}

/// Peak rate of a rest-to-rest quintic turning by `delta` over `d`: `15/8 delta / d` (the
/// thesis assumes a cubic, `3/2 delta / d`; the quintic of [`crate::swing`] is the stricter).
const SWING_PEAK_RATE_FACTOR: f64 = 15.0 / 8.0;

/// Samples of a swing in progress at which [`swing_interval`] checks the hip-yaw velocity.
const SWING_SAMPLES: usize = 32;

/// Share of the hip-yaw velocity limit kept back for a swing in progress, which is checked at
/// samples only: between two of 32 samples the rate of the quintic moves by less than it.
const SAMPLED_RATE_MARGIN: f64 = 0.005;

/// Step 7 of 2.9.5: the landing yaws that keep the hip-yaw velocity of the swing leg within
/// the limit `v`. The hip rate is the trunk rate minus the foot rate, and the swing generator
/// ([`crate::swing`]) moves the foot's yaw along a quintic to rest.
///
/// A swing still to come (`in_air` false) starts from rest at `start` at `start_s`: its
/// rate runs between 0 and `15/8 delta / d`, so turning by `delta > 0` needs that peak below
/// the smallest trunk rate plus `v`, and `delta < 0` above the largest minus `v` (the trunk
/// rate itself stays within `v`, step 2). The swing in the air now (`start_s` 0) is re-aimed
/// from its current yaw, rate and acceleration; its rate is affine in the landing yaw `y1`,
/// `r(tau) = r0(tau) + y1 k(tau)` with `k >= 0`, which bounds `y1` on both sides at each of
/// [`SWING_SAMPLES`] samples.
fn swing_interval(
    limits: &OrientationLimits,
    trunk: &TrunkYawProfile,
    (start, start_s, in_air): (SwingYaw, f64, bool),
    land_s: f64,
) -> (f64, f64) {
    let d = land_s - start_s;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    if d <= 0.0 {
        return (lo, hi);
    }
    let v = limits.hip_yaw.velocity_rad_s;
    if !in_air {
        let (rate_lo, rate_hi) = trunk.rate_extremes(start_s.max(0.0), land_s);
        let scale = d / SWING_PEAK_RATE_FACTOR;
        lo = ((rate_hi - v) * scale).min(0.0);
        hi = ((rate_lo + v) * scale).max(0.0);
        return (start.yaw_rad + lo, start.yaw_rad + hi);
    }
    let v = v * (1.0 - SAMPLED_RATE_MARGIN);
    let quintic = |target: f64| {
        Quintic::to_rest(start.yaw_rad, start.rate_rad_s, start.acc_rad_s2, target, d)
    };
    let (to_zero, to_one) = (quintic(0.0), quintic(1.0));
    for k in 0..SWING_SAMPLES {
        let tau = d * (k as f64 + 0.5) / SWING_SAMPLES as f64;
        let r0 = to_zero.eval(tau).1;
        let gain = to_one.eval(tau).1 - r0;
        if gain <= 1e-12 {
            continue;
        }
        let w = trunk.rate_at(start_s + tau);
        lo = lo.max((w - v - r0) / gain);
        hi = hi.min((w + v - r0) / gain);
    }
    (lo, hi)
}

/// Step 9 of 2.9.5: the yaws of `step` beside which the next foot can still land parallel, a
/// rectangular double support, with its hip in range while the trunk keeps turning. The next
/// foot would stand one step period later than `step` does. An aligned final step needs none.
fn rectangular_interval(
    limits: &OrientationLimits,
    trunk: &TrunkYawProfile,
    step: &StepTiming,
) -> (f64, f64) {
    if step.aligned_stop {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let period = limits.step_period_s;
    let (tlo, thi) = trunk_range(trunk, step.land_s + period, step.ground_end_s + period);
    hip_interval(&limits.hip_yaw, step.foot.other(), tlo, thi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> OrientationLimits {
        OrientationLimits {
            hip_yaw: HipYawLimits {
                lower_rad: -std::f64::consts::FRAC_PI_6,
                upper_rad: std::f64::consts::FRAC_PI_4,
                velocity_rad_s: 3.54108,
                acceleration_rad_s2: 1.0,
            },
            feet_angle: FeetAngleLimits {
                together_rad: 5f64.to_radians(),
                apart_rad: 5f64.to_radians(),
            },
            step_period_s: 0.8,
            min_ramp_s: 0.1,
        }
    }

    fn steps() -> Vec<StepTiming> {
        (0..3)
            .map(|j| StepTiming {
                foot: if j % 2 == 0 { Foot::Right } else { Foot::Left },
                land_s: 0.7 + 0.8 * j as f64,
                ground_end_s: 1.6 + 0.8 * j as f64,
                swing_s: 0.7,
                aligned_stop: false,
                frozen_yaw_rad: None,
            })
            .collect()
    }

    #[test]
    fn profile_is_continuous_and_reaches_the_target_rate() {
        let p = TrunkYawProfile {
            yaw0_rad: 0.2,
            rate0_rad_s: 0.05,
            acc0_rad_s2: -0.3,
            rate_target_rad_s: 0.1,
            ramp_s: 0.5,
        };
        assert!((p.yaw_at(0.0) - 0.2).abs() < 1e-15);
        assert!((p.rate_at(0.0) - 0.05).abs() < 1e-15);
        assert!((p.acc_at(0.0) + 0.3).abs() < 1e-12);
        let eps = 1e-6;
        for t in [0.1, 0.3, 0.45, 0.5, 0.9] {
            let numeric = (p.yaw_at(t + eps) - p.yaw_at(t - eps)) / (2.0 * eps);
            assert!((numeric - p.rate_at(t)).abs() < 1e-8, "t = {t}");
            let numeric = (p.rate_at(t + eps) - p.rate_at(t - eps)) / (2.0 * eps);
            assert!((numeric - p.acc_at(t)).abs() < 1e-6, "t = {t}");
        }
        assert!((p.rate_at(0.6) - 0.1).abs() < 1e-15);
        // The rate dips below its start (initial deceleration) before rising: the extremes
        // see it.
        let (lo, hi) = p.rate_extremes(0.0, 1.0);
        let sampled = (0..=1000).map(|k| p.rate_at(k as f64 * 1e-3));
        assert!((lo - sampled.clone().fold(f64::INFINITY, f64::min)).abs() < 1e-6);
        assert!((hi - sampled.fold(f64::NEG_INFINITY, f64::max)).abs() < 1e-6);
        assert!(lo < 0.05);
    }

    #[test]
    fn replanned_every_tick_the_trunk_stops_within_the_ramp() {
        // The preview restarts at every 5 ms tick from the current rate and acceleration; the
        // trunk must still reach a zero command at about the hip-yaw acceleration, not decay
        // for seconds.
        let lim = limits();
        let (mut yaw, mut rate, mut acc) = (0.0, 0.1, 0.0);
        let dt = 0.005;
        let mut stopped_at = None;
        for k in 0..400 {
            let input = OrientationInput {
                trunk_yaw_rad: yaw,
                trunk_rate_rad_s: rate,
                trunk_acc_rad_s2: acc,
                support: (Foot::Left, 0.0, 10.0),
                other_yaw_rad: 0.0,
                swing_yaw: None,
                command_wz_rad_s: 0.0,
                steps: &[],
            };
            let mut out = OrientationPreview::with_capacity(0);
            preview(&input, &lim, &mut out);
            assert!(out.trunk.acc_at(0.0).abs() <= lim.hip_yaw.acceleration_rad_s2 + 1e-9);
            (yaw, rate, acc) = (
                out.trunk.yaw_at(dt),
                out.trunk.rate_at(dt),
                out.trunk.acc_at(dt),
            );
            if rate.abs() < 1e-4 && stopped_at.is_none() {
                stopped_at = Some(k as f64 * dt);
            }
        }
        // From 0.1 rad/s at 1 rad/s^2 the cubic ramp needs 0.15 s.
        let t = stopped_at.expect("the trunk stops");
        assert!(t < 0.3, "stopped after {t} s");
        assert!(yaw < 0.02, "turned on by {yaw} rad");
    }

    #[test]
    fn fast_rate_is_saturated_and_feet_stay_within_the_angle_limit() {
        let st = steps();
        let input = OrientationInput {
            trunk_yaw_rad: 0.0,
            trunk_rate_rad_s: 0.0,
            trunk_acc_rad_s2: 0.0,
            support: (Foot::Left, 0.0, 0.8),
            other_yaw_rad: 0.0,
            swing_yaw: None,
            command_wz_rad_s: 1.0,
            steps: &st,
        };
        let mut out = OrientationPreview::with_capacity(st.len());
        preview(&input, &limits(), &mut out);
        assert!(out.rate_limited);
        let mut prev = 0.0;
        for y in &out.step_yaws_rad {
            assert!((y - prev).abs() <= 5f64.to_radians() + 1e-9);
            prev = *y;
        }
        assert!(out.step_yaws_rad.last().unwrap() > &0.05, "it still turns");
    }

    fn turning_left(st: &[StepTiming], limits: &OrientationLimits, wz: f64) -> OrientationPreview {
        let input = OrientationInput {
            trunk_yaw_rad: 0.0,
            trunk_rate_rad_s: 0.0,
            trunk_acc_rad_s2: 0.0,
            support: (Foot::Left, 0.0, 0.8),
            other_yaw_rad: 0.0,
            swing_yaw: None,
            command_wz_rad_s: wz,
            steps: st,
        };
        let mut out = OrientationPreview::with_capacity(st.len());
        preview(&input, limits, &mut out);
        out
    }

    #[test]
    fn swings_turn_within_the_hip_yaw_velocity_limit() {
        // Step 7: a slow hip (0.15 rad/s) and a turn the feet-angle limit alone would allow.
        let mut lim = limits();
        lim.hip_yaw.velocity_rad_s = 0.15;
        let st = steps();
        let out = turning_left(&st, &lim, 0.1);
        // The right foot swings from 0 (step 0), the left from 0 (step 1), the right from step
        // 0's yaw (step 2), each along a rest-to-rest quintic: the hip of the swing leg turns
        // at the trunk rate minus the foot rate.
        let lift_yaws = [0.0, 0.0, out.step_yaws_rad[0]];
        for (j, step) in st.iter().enumerate() {
            let delta = out.step_yaws_rad[j] - lift_yaws[j];
            for k in 0..=50 {
                let s = k as f64 / 50.0;
                let t = step.land_s - step.swing_s * (1.0 - s);
                let foot_rate = 30.0 * s * s * (1.0 - s) * (1.0 - s) * delta / step.swing_s;
                let hip_rate = out.trunk.rate_at(t) - foot_rate;
                assert!(
                    hip_rate.abs() <= lim.hip_yaw.velocity_rad_s + 1e-9,
                    "step {j}, s = {s}: hip rate {hip_rate}"
                );
            }
        }
        assert!(out.step_yaws_rad[2] > 0.0, "it still turns");
    }

    #[test]
    fn a_swing_in_the_air_is_re_aimed_within_the_hip_yaw_velocity_limit() {
        // The right foot is 0.2 s from touchdown, still turning at 0.3 rad/s; the trunk turns
        // the other way. Re-aimed from that state, the foot's quintic must keep the hip rate
        // within the (slow) limit: the landing yaw gives way.
        let mut lim = limits();
        lim.hip_yaw.velocity_rad_s = 0.5;
        let mut st = steps();
        st[0].land_s = 0.2;
        st[0].ground_end_s = 1.1;
        let now = SwingYaw {
            yaw_rad: 0.05,
            rate_rad_s: 0.3,
            acc_rad_s2: -0.5,
        };
        let input = OrientationInput {
            trunk_yaw_rad: 0.0,
            trunk_rate_rad_s: -0.2,
            trunk_acc_rad_s2: 0.0,
            support: (Foot::Left, 0.0, 0.3),
            other_yaw_rad: 0.0,
            swing_yaw: Some(now),
            command_wz_rad_s: -0.2,
            steps: &st,
        };
        let mut out = OrientationPreview::with_capacity(st.len());
        preview(&input, &lim, &mut out);
        let d = st[0].land_s;
        let q = Quintic::to_rest(
            now.yaw_rad,
            now.rate_rad_s,
            now.acc_rad_s2,
            out.step_yaws_rad[0],
            d,
        );
        for k in 0..=400 {
            let tau = d * k as f64 / 400.0;
            let hip_rate = out.trunk.rate_at(tau) - q.eval(tau).1;
            assert!(
                hip_rate.abs() <= lim.hip_yaw.velocity_rad_s + 1e-9,
                "tau = {tau}: hip rate {hip_rate} (landing yaw {})",
                out.step_yaws_rad[0]
            );
        }
    }

    #[test]
    fn every_landing_leaves_room_for_a_parallel_next_step() {
        // Step 9: a narrow hip range, so that a foot aligned with the trunk would leave the next
        // foot no parallel landing once the trunk has turned on.
        let mut lim = limits();
        lim.hip_yaw.lower_rad = -0.05;
        lim.hip_yaw.upper_rad = 0.08;
        lim.feet_angle = FeetAngleLimits {
            together_rad: 0.3,
            apart_rad: 0.3,
        };
        let st = steps();
        let out = turning_left(&st, &lim, 0.3);
        for (j, step) in st.iter().enumerate() {
            let yaw = out.step_yaws_rad[j];
            let (lo, hi) = lim.hip_yaw.range(step.foot.other());
            for k in 0..=40 {
                let t = step.land_s
                    + lim.step_period_s
                    + (step.ground_end_s - step.land_s) * k as f64 / 40.0;
                let hip = out.trunk.yaw_at(t) - yaw;
                assert!(
                    hip >= lo - 1e-9 && hip <= hi + 1e-9,
                    "step {j}: a parallel next foot would hold its hip at {hip} at t = {t}"
                );
            }
        }
        assert!(out.step_yaws_rad[2] > 0.0, "it still turns");
    }

    #[test]
    fn zero_rate_keeps_the_feet_straight() {
        let st = steps();
        let input = OrientationInput {
            trunk_yaw_rad: 0.3,
            trunk_rate_rad_s: 0.0,
            trunk_acc_rad_s2: 0.0,
            support: (Foot::Left, 0.3, 0.8),
            other_yaw_rad: 0.3,
            swing_yaw: None,
            command_wz_rad_s: 0.0,
            steps: &st,
        };
        let mut out = OrientationPreview::with_capacity(st.len());
        preview(&input, &limits(), &mut out);
        assert!(!out.rate_limited);
        for y in &out.step_yaws_rad {
            assert!((y - 0.3).abs() < 1e-12);
        }
    }
}
