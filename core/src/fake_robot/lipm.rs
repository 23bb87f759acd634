//! The fake robot's own body: a linear inverted pendulum `c'' = omega^2 (c - p)` per horizontal
//! axis, `omega^2 = g / h`, whose actual CoP `p` follows the referenced CoP `r` with a
//! first-order lag `p' = (r - p) / tau`, or equals it when `tau = 0`. Over a step the reference
//! moves linearly from the previous referenced CoP to the new one (the new one is the target at
//! the end of the step), `r(t) = r0 + s t`. In the deviations `z = (c - r, c', p - r)` the
//! system is `z' = A z + b s` with constant coefficients, so a step is the exact matrix
//! exponential of the augmented `[[A, b], [0, 0]] dt`, computed once per step length.
//!
//! The multi-body layer adds a gap `delta` to the CoP that acts on the CoM,
//! `c'' = omega^2 (c - (p - delta))`, held over a step; with `c~ = c + delta` that is the same
//! pendulum, so the step integrates `c~` and subtracts the gap again.

use nalgebra::{Matrix4, Vector4};

use crate::controller::LipmState;
use crate::geometry::Vec2;
use crate::model::{AxisState, GRAVITY_M_S2};

/// The pendulum with its lagging CoP.
#[derive(Debug, Clone, PartialEq)]
pub struct LaggedLipm {
    omega2_s2: f64,
    lag_s: f64,
    position_m: Vec2,
    velocity_m_s: Vec2,
    cop_m: Vec2,
    /// The referenced CoP at the start of the next step (the last one received), metres.
    cop_ref_m: Vec2,
    /// Step length the transition was computed for (NaN before the first step), seconds.
    transition_dt_s: f64,
    transition: Matrix4<f64>,
    /// The multi-body gap held over the next steps (zero for a point mass), metres.
    gap_m: Vec2,
}

impl LaggedLipm {
    /// A pendulum of height `com_height_m` in `initial`, its CoP where the initial
    /// acceleration puts it, tracking with the time constant `lag_s` (>= 0).
    pub fn new(com_height_m: f64, lag_s: f64, initial: &LipmState) -> Self {
        let omega2_s2 = GRAVITY_M_S2 / com_height_m;
        let cop = |s: &AxisState| s[0] - s[2] / omega2_s2;
        Self {
            omega2_s2,
            lag_s,
            position_m: Vec2::new(initial.x[0], initial.y[0]),
            velocity_m_s: Vec2::new(initial.x[1], initial.y[1]),
            cop_m: Vec2::new(cop(&initial.x), cop(&initial.y)),
            cop_ref_m: Vec2::new(cop(&initial.x), cop(&initial.y)),
            transition_dt_s: f64::NAN,
            transition: Matrix4::identity(),
            gap_m: Vec2::zeros(),
        }
    }

    /// `omega = sqrt(g / h)`, 1/s.
    pub fn omega_s(&self) -> f64 {
        self.omega2_s2.sqrt()
    }

    /// Sets `omega^2` for the next steps: the time-variant LIPM (3.5) under a vertical CoM
    /// motion, `omega^2 = (c̈^z + g) / c^z`, held over each step (the transition is
    /// recomputed only when it changes, so a constant height integrates exactly as before).
    pub fn set_omega2(&mut self, omega2_s2: f64) {
        if omega2_s2 != self.omega2_s2 {
            self.omega2_s2 = omega2_s2;
            self.transition_dt_s = f64::NAN;
        }
    }

    /// Integrates over `dt_s` while the referenced CoP moves linearly from the previous
    /// reference to `cop_ref_m`.
    pub fn step(&mut self, cop_ref_m: Vec2, dt_s: f64) {
        if self.transition_dt_s != dt_s {
            self.transition = self.transition_matrix(dt_s);
            self.transition_dt_s = dt_s;
        }
        for axis in 0..2 {
            let r0 = self.cop_ref_m[axis];
            let r1 = cop_ref_m[axis];
            let slope = if dt_s > 0.0 { (r1 - r0) / dt_s } else { 0.0 };
            let p0 = if self.lag_s == 0.0 {
                r0
            } else {
                self.cop_m[axis]
            };
            let z = self.transition
                * Vector4::new(
                    self.position_m[axis] + self.gap_m[axis] - r0,
                    self.velocity_m_s[axis],
                    p0 - r0,
                    slope,
                );
            self.position_m[axis] = z[0] + r1 - self.gap_m[axis];
            self.velocity_m_s[axis] = z[1];
            self.cop_m[axis] = if self.lag_s == 0.0 { r1 } else { z[2] + r1 };
        }
        self.cop_ref_m = cop_ref_m;
    }

    /// `exp(M dt)` of the augmented system `(z, s)`: `z' = A z + b s`, `s' = 0`. Without lag
    /// the CoP deviation is zero and stays so (its row is zero).
    fn transition_matrix(&self, dt_s: f64) -> Matrix4<f64> {
        let w2 = self.omega2_s2;
        let (decay, drift) = if self.lag_s > 0.0 {
            (-1.0 / self.lag_s, -1.0)
        } else {
            (0.0, 0.0)
        };
        #[rustfmt::skip]
        let m = Matrix4::new(
            0.0, 1.0, 0.0, -1.0,
            w2, 0.0, -w2, 0.0,
            0.0, 0.0, decay, drift,
            0.0, 0.0, 0.0, 0.0,
        );
        (m * dt_s).exp()
    }

    /// Brings the body to rest where it is, as on the ground after a fall: no velocity, and
    /// the CoP under the CoM so that no acceleration is left.
    pub fn lie_down(&mut self) {
        self.velocity_m_s = Vec2::zeros();
        self.cop_m = self.position_m + self.gap_m;
        self.cop_ref_m = self.cop_m;
    }

    /// Adds `dv_m_s` to the CoM velocity.
    pub fn push(&mut self, dv_m_s: Vec2) {
        self.velocity_m_s += dv_m_s;
    }

    /// The CoM state, its acceleration from the pendulum equation.
    pub fn state(&self) -> LipmState {
        let acc = (self.position_m - self.cop_m + self.gap_m) * self.omega2_s2;
        LipmState {
            x: AxisState::new(self.position_m.x, self.velocity_m_s.x, acc.x),
            y: AxisState::new(self.position_m.y, self.velocity_m_s.y, acc.y),
        }
    }

    /// Sets the multi-body gap `delta` for the next steps: the CoM accelerates as if the CoP
    /// were `p - delta`, metres.
    pub fn set_gap(&mut self, gap_m: Vec2) {
        self.gap_m = gap_m;
    }

    /// The actual CoP, world frame, metres.
    pub fn cop_m(&self) -> Vec2 {
        self.cop_m
    }

    /// The referenced CoP the next step starts its ramp from (the last one received), metres.
    pub fn cop_reference_m(&self) -> Vec2 {
        self.cop_ref_m
    }

    /// Moves the actual CoP and the start of the next ramp at once (a support change: the CoP
    /// carried into the new support polygon). Without lag the actual CoP is the start of the
    /// ramp, and `cop_m` is ignored.
    pub fn set_cops(&mut self, cop_m: Vec2, cop_ref_m: Vec2) {
        self.cop_m = if self.lag_s == 0.0 { cop_ref_m } else { cop_m };
        self.cop_ref_m = cop_ref_m;
    }

    /// The instantaneous capture point `c + c' / omega`, world frame, metres.
    pub fn capture_point_m(&self) -> Vec2 {
        self.position_m + self.velocity_m_s / self.omega_s()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 0.814;

    #[test]
    fn without_lag_the_step_is_the_closed_form_pendulum_solution() {
        let r = Vec2::new(0.03, 0.01);
        // At rest at the origin with the CoP already at r, so that the reference is constant.
        let w2 = GRAVITY_M_S2 / H;
        let start = LipmState {
            x: AxisState::new(0.0, 0.0, -w2 * r.x),
            y: AxisState::new(0.0, 0.0, -w2 * r.y),
        };
        let mut p = LaggedLipm::new(H, 0.0, &start);
        p.push(Vec2::new(0.2, -0.1));
        for _ in 0..100 {
            p.step(r, 0.005);
        }
        let w = (GRAVITY_M_S2 / H).sqrt();
        let t = 0.5;
        for (axis, v0) in [(0, 0.2), (1, -0.1)] {
            let x0 = -r[axis];
            let x = r[axis] + x0 * (w * t).cosh() + v0 / w * (w * t).sinh();
            let v = x0 * w * (w * t).sinh() + v0 * (w * t).cosh();
            assert!((p.position_m[axis] - x).abs() < 1e-12, "{axis}");
            assert!((p.velocity_m_s[axis] - v).abs() < 1e-12, "{axis}");
            let a = p.state();
            let acc = if axis == 0 { a.x[2] } else { a.y[2] };
            assert!((acc - w * w * (x - r[axis])).abs() < 1e-10);
        }
    }

    #[test]
    fn with_lag_the_step_matches_a_fine_integration_and_the_cop_lags() {
        let lag = 0.02;
        let mut p = LaggedLipm::new(H, lag, &LipmState::at_rest(0.0, 0.0));
        let r = Vec2::new(0.05, 0.0);
        let dt = 0.005;
        p.step(r, dt);
        // The reference ramps from 0 to r over the first step; a first-order lag behind a
        // ramp of slope s is at s (t - tau (1 - exp(-t / tau))).
        let slope = 0.05 / dt;
        let expected = slope * (dt - lag * (1.0 - (-dt / lag).exp()));
        assert!((p.cop_m().x - expected).abs() < 1e-12, "{}", p.cop_m().x);
        for _ in 1..40 {
            p.step(r, 0.005);
        }
        // Semi-implicit Euler with 1 us steps over the same 0.2 s.
        let w2 = GRAVITY_M_S2 / H;
        let (mut x, mut v, mut z) = (0.0, 0.0, 0.0);
        let h = 1e-6;
        for i in 0..200_000 {
            let reference = 0.05 * (i as f64 * h / dt).min(1.0);
            z += h * (reference - z) / lag;
            v += h * w2 * (x - z);
            x += h * v;
        }
        assert!(
            (p.position_m.x - x).abs() < 1e-6,
            "{} vs {x}",
            p.position_m.x
        );
        assert!((p.velocity_m_s.x - v).abs() < 1e-5);
        assert!((p.cop_m().x - z).abs() < 1e-6);
        // The CoM, pulled towards the side opposite to the CoP, has moved backwards.
        assert!(p.position_m.x < -1e-3);
    }
}
