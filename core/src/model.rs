//! The piecewise-constant-jerk linear inverted pendulum of (2.35)-(2.46): per horizontal axis
//! the state `(c, c', c'')` evolves with a constant jerk over each interval, and the CoP is
//! `z = c - (h/g) c''` (2.39). [`LipmPreview`] holds the prediction matrices `S_p, S_v, S_a,
//! S_z` (N x 3) and `U_p, U_v, U_a, U_z` (N x N) of (2.40)-(2.46), built once for a horizon whose
//! first interval may be shorter than T (replanning between samples).
//!
//! Under a vertical CoM motion fixed before the QP (chapter 3, [`crate::vertical`]) the CoP
//! row of sample `k` is `z_k = c_k - c^z_k / (c̈^z_k + g) c̈_k` (3.5): the LIPM becomes linear
//! time-variant, the jerk integrator `S_p ... U_a` is unchanged and only `S_z`, `U_z` take a
//! ratio per sample ([`LipmPreview::set_cop_ratios`]). With every ratio `h/g` they are
//! chapter 2's matrices bit for bit.

use nalgebra::{DMatrix, Vector3};

/// Gravitational acceleration, m/s^2 (magnitude).
pub const GRAVITY_M_S2: f64 = 9.81;

/// State of the CoM along one horizontal axis: position, velocity, acceleration.
pub type AxisState = Vector3<f64>;

/// Propagates an axis state over `dt_s` under a constant `jerk_m_s3` (2.36) with the exact
/// matrices of (2.38).
pub fn integrate(state: &AxisState, jerk_m_s3: f64, dt_s: f64) -> AxisState {
    let (p, v, a) = (state[0], state[1], state[2]);
    let dt2 = dt_s * dt_s;
    let dt3 = dt2 * dt_s;
    AxisState::new(
        p + v * dt_s + a * dt2 / 2.0 + jerk_m_s3 * dt3 / 6.0,
        v + a * dt_s + jerk_m_s3 * dt2 / 2.0,
        a + jerk_m_s3 * dt_s,
    )
}

/// CoP of an axis state for a CoM height `h` (2.39): `z = c - (h/g) c''`.
pub fn cop(state: &AxisState, com_height_m: f64) -> f64 {
    state[0] - com_height_m / GRAVITY_M_S2 * state[2]
}

/// CoP of an axis state under the ratio `c^z / (c̈^z + g)` of the time-variant LIPM (3.5),
/// `z = c - ratio c''`; with `ratio = h/g` it is [`cop`] bit for bit.
pub fn cop_with_ratio(state: &AxisState, cop_ratio_s2: f64) -> f64 {
    state[0] - cop_ratio_s2 * state[2]
}

/// Rate of the CoP of an axis state under the jerk `jerk_m_s3`, (2.39) differentiated:
/// `z' = c' - (h/g) c'''`, m/s.
pub fn cop_rate(state: &AxisState, jerk_m_s3: f64, com_height_m: f64) -> f64 {
    state[1] - com_height_m / GRAVITY_M_S2 * jerk_m_s3
}

/// Propagates an axis state over `t_s` with its CoP held where `state` puts it: the LIPM
/// `c'' = (g/h)(c - z)` with a constant `z` (2.39), whose CoM leaves (or approaches) the CoP
/// along `cosh` and `sinh` of `omega t`, `omega = sqrt(g/h)`. The state stays a LIPM state:
/// its CoP is `z` throughout.
pub fn hold_cop(state: &AxisState, com_height_m: f64, t_s: f64) -> AxisState {
    let omega = (GRAVITY_M_S2 / com_height_m).sqrt();
    let z = cop(state, com_height_m);
    let (ch, sh) = ((omega * t_s).cosh(), (omega * t_s).sinh());
    let p = z + (state[0] - z) * ch + state[1] / omega * sh;
    let v = (state[0] - z) * omega * sh + state[1] * ch;
    AxisState::new(p, v, omega * omega * (p - z))
}

/// Prediction matrices of one horizon (2.40)-(2.46), identical for x and y.
#[derive(Debug, Clone, PartialEq)]
pub struct LipmPreview {
    /// Sample period T, seconds.
    pub sample_period_s: f64,
    /// Length of the first interval, seconds (`0 < first_interval_s <= T`).
    pub first_interval_s: f64,
    /// Number of samples N.
    pub horizon: usize,
    /// CoM height used, metres (the height of chapter 2's constant ratio `h/g`).
    pub com_height_m: f64,
    /// The ratio `c^z / (c̈^z + g)` of each point (3.5), s²: index 0 the initial state, `k + 1`
    /// sample `k`. `h/g` throughout unless [`Self::set_cop_ratios`] changed it.
    pub cop_ratio_s2: Vec<f64>,
    /// Position from the initial state (2.40).
    pub s_p: DMatrix<f64>,
    /// Velocity from the initial state (2.41).
    pub s_v: DMatrix<f64>,
    /// Acceleration from the initial state.
    pub s_a: DMatrix<f64>,
    /// CoP from the initial state (2.42).
    pub s_z: DMatrix<f64>,
    /// Position from the jerks (2.40).
    pub u_p: DMatrix<f64>,
    /// Velocity from the jerks (2.41).
    pub u_v: DMatrix<f64>,
    /// Acceleration from the jerks.
    pub u_a: DMatrix<f64>,
    /// CoP from the jerks (2.42).
    pub u_z: DMatrix<f64>,
}

impl LipmPreview {
    /// Builds the matrices for `horizon` samples, the first one `first_interval_s` after the
    /// initial state and the others every `sample_period_s`.
    pub fn new(
        com_height_m: f64,
        sample_period_s: f64,
        horizon: usize,
        first_interval_s: f64,
    ) -> Self {
        let n = horizon;
        let h_g = com_height_m / GRAVITY_M_S2;
        let mut s = [
            DMatrix::zeros(n, 3),
            DMatrix::zeros(n, 3),
            DMatrix::zeros(n, 3),
        ];
        let mut u = [
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
        ];
        let dt = |k: usize| {
            if k == 0 {
                first_interval_s
            } else {
                sample_period_s
            }
        };
        // Free response of each unit initial state.
        for col in 0..3 {
            let mut x = AxisState::zeros();
            x[col] = 1.0;
            for k in 0..n {
                x = integrate(&x, 0.0, dt(k));
                for (m, value) in s.iter_mut().zip(x.iter()) {
                    m[(k, col)] = *value;
                }
            }
        }
        // Forced response of a unit jerk on interval j.
        for j in 0..n {
            let mut x = AxisState::zeros();
            for k in j..n {
                let jerk = if k == j { 1.0 } else { 0.0 };
                x = integrate(&x, jerk, dt(k));
                for (m, value) in u.iter_mut().zip(x.iter()) {
                    m[(k, j)] = *value;
                }
            }
        }
        let [s_p, s_v, s_a] = s;
        let [u_p, u_v, u_a] = u;
        let s_z = &s_p - &s_a * h_g;
        let u_z = &u_p - &u_a * h_g;
        Self {
            sample_period_s,
            first_interval_s,
            horizon,
            com_height_m,
            cop_ratio_s2: vec![h_g; n + 1],
            s_p,
            s_v,
            s_a,
            s_z,
            u_p,
            u_v,
            u_a,
            u_z,
        }
    }

    /// Copies `other` (of the same horizon) into `self`, allocating nothing.
    pub fn copy_from(&mut self, other: &LipmPreview) {
        assert_eq!(
            self.horizon, other.horizon,
            "LipmPreview::copy_from: horizons differ"
        );
        self.sample_period_s = other.sample_period_s;
        self.first_interval_s = other.first_interval_s;
        self.com_height_m = other.com_height_m;
        self.cop_ratio_s2.copy_from_slice(&other.cop_ratio_s2);
        for (to, from) in [
            (&mut self.s_p, &other.s_p),
            (&mut self.s_v, &other.s_v),
            (&mut self.s_a, &other.s_a),
            (&mut self.s_z, &other.s_z),
            (&mut self.u_p, &other.u_p),
            (&mut self.u_v, &other.u_v),
            (&mut self.u_a, &other.u_a),
            (&mut self.u_z, &other.u_z),
        ] {
            to.copy_from(from);
        }
    }

    /// The CoP rows of the time-variant LIPM (3.5): `ratios[0]` is `c^z / (c̈^z + g)` at the
    /// initial state and `ratios[k + 1]` at sample `k` (`N + 1` values); row `k` of `S_z` and
    /// `U_z` becomes `S_p - ratio_k S_a` and `U_p - ratio_k U_a`. The jerk integrator is
    /// unchanged. Allocates nothing.
    pub fn set_cop_ratios(&mut self, ratios: &[f64]) {
        assert_eq!(ratios.len(), self.horizon + 1, "one ratio per point");
        self.cop_ratio_s2.copy_from_slice(ratios);
        let n = self.horizon;
        for k in 0..n {
            let r = ratios[k + 1];
            for col in 0..3 {
                self.s_z[(k, col)] = self.s_p[(k, col)] - self.s_a[(k, col)] * r;
            }
            for col in 0..n {
                self.u_z[(k, col)] = self.u_p[(k, col)] - self.u_a[(k, col)] * r;
            }
        }
    }

    /// The ratio `c^z / (c̈^z + g)` at sample `k` (3.5), s².
    pub fn cop_ratio_at_sample(&self, k: usize) -> f64 {
        self.cop_ratio_s2[k + 1]
    }

    /// Time of sample `k` (0-based: the first sample is at `first_interval_s`), seconds from the
    /// initial state.
    pub fn sample_time_s(&self, k: usize) -> f64 {
        self.first_interval_s + k as f64 * self.sample_period_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holding_the_cop_keeps_it_and_matches_small_steps_of_the_pendulum() {
        let h = 0.814;
        let start = AxisState::new(0.05, 0.2, -0.3);
        let z = cop(&start, h);
        let held = hold_cop(&start, h, 0.3);
        assert!((cop(&held, h) - z).abs() < 1e-12);
        // Euler steps of c'' = (g/h)(c - z).
        let (mut p, mut v) = (start[0], start[1]);
        for _ in 0..300_000 {
            let a = GRAVITY_M_S2 / h * (p - z);
            p += v * 1e-6 + 0.5 * a * 1e-12;
            v += a * 1e-6;
        }
        assert!(
            (held[0] - p).abs() < 1e-6 && (held[1] - v).abs() < 1e-5,
            "{held:?} vs {p} {v}"
        );
    }

    #[test]
    fn matrices_match_the_closed_forms_of_2_44_to_2_46() {
        let (h, t, n) = (0.814, 0.1, 16);
        let m = LipmPreview::new(h, t, n, t);
        let h_g = h / GRAVITY_M_S2;
        for k in 0..n {
            let kk = (k + 1) as f64;
            assert!((m.s_p[(k, 1)] - kk * t).abs() < 1e-12);
            assert!((m.s_p[(k, 2)] - kk * kk * t * t / 2.0).abs() < 1e-12);
            assert!((m.s_z[(k, 2)] - (kk * kk * t * t / 2.0 - h_g)).abs() < 1e-12);
            assert!((m.s_v[(k, 2)] - kk * t).abs() < 1e-12);
            // Lower-left entry pattern of U_p and U_v (2.44), (2.45).
            let i = kk - 1.0;
            let up = (1.0 + 3.0 * i + 3.0 * i * i) * t * t * t / 6.0;
            assert!((m.u_p[(k, 0)] - up).abs() < 1e-12);
            assert!((m.u_v[(k, 0)] - (1.0 + 2.0 * i) * t * t / 2.0).abs() < 1e-12);
            assert!((m.u_z[(k, k)] - (t * t * t / 6.0 - t * h_g)).abs() < 1e-12);
            for j in k + 1..n {
                assert_eq!(m.u_p[(k, j)], 0.0);
            }
        }
    }

    #[test]
    fn constant_ratios_give_chapter_2s_matrices_bit_for_bit() {
        for (h, first) in [(0.814, 0.1), (0.814, 0.035), (0.62, 0.005)] {
            let lti = LipmPreview::new(h, 0.1, 16, first);
            let mut ltv = LipmPreview::new(0.9, 0.1, 16, 0.1);
            ltv.copy_from(&lti);
            // Scramble the CoP rows first, so that the test sees them rewritten.
            ltv.set_cop_ratios(&[0.5; 17]);
            let ratio = crate::vertical::VerticalState::at_rest(h).cop_ratio_s2();
            ltv.set_cop_ratios(&[ratio; 17]);
            let bits = |m: &DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&ltv.s_z), bits(&lti.s_z), "h {h}, first {first}");
            assert_eq!(bits(&ltv.u_z), bits(&lti.u_z), "h {h}, first {first}");
            assert_eq!(ltv, lti);
        }
    }

    #[test]
    fn varying_ratios_give_the_cop_of_3_5_at_every_sample() {
        let mut m = LipmPreview::new(0.814, 0.1, 8, 0.04);
        let ratios: Vec<f64> = (0..9).map(|k| 0.07 + 0.003 * k as f64).collect();
        m.set_cop_ratios(&ratios);
        let x0 = AxisState::new(0.1, 0.2, -0.3);
        let jerks = nalgebra::DVector::from_fn(8, |k, _| (k as f64 - 3.0) * 0.7);
        let mut x = x0;
        for k in 0..8 {
            x = integrate(&x, jerks[k], if k == 0 { 0.04 } else { 0.1 });
            let z = (m.s_z.row(k) * x0)[0] + (m.u_z.row(k) * &jerks)[0];
            assert!(
                (z - cop_with_ratio(&x, ratios[k + 1])).abs() < 1e-12,
                "sample {k}"
            );
        }
    }

    #[test]
    fn short_first_interval_matches_step_by_step_integration() {
        let m = LipmPreview::new(0.8, 0.1, 5, 0.035);
        let x0 = AxisState::new(0.1, 0.2, -0.3);
        let jerks = [1.0, -2.0, 0.5, 3.0, -1.0];
        let mut x = x0;
        for (k, jerk) in jerks.iter().enumerate() {
            let dt = if k == 0 { 0.035 } else { 0.1 };
            // Integrate in 5 sub-steps to check the exactness of (2.38).
            for _ in 0..5 {
                x = integrate(&x, *jerk, dt / 5.0);
            }
            let j = nalgebra::DVector::from_row_slice(&jerks);
            let p = (m.s_p.row(k) * x0)[0] + (m.u_p.row(k) * &j)[0];
            let z = (m.s_z.row(k) * x0)[0] + (m.u_z.row(k) * &j)[0];
            assert!((p - x[0]).abs() < 1e-12);
            assert!((z - cop(&x, 0.8)).abs() < 1e-12);
        }
        assert!((m.sample_time_s(2) - 0.235).abs() < 1e-12);
    }
}
