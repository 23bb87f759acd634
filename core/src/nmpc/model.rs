//! The point mass of 4.3 driven by the vertical forces at the four corners of the support sole,
//! its dynamics (4.30)-(4.32) in their corrected form and the RK4 integrator of (4.33), with the
//! Jacobians of both written by hand.
//!
//! # The dynamics, and the typo of (4.31)-(4.32)
//!
//! With `h = c^z - p^z` the height of the CoM above the (horizontal) plane of the support's
//! contact points, rows 1-3 of (4.26) read, for the signed gravity `g` (here `g = -gravity`):
//!
//! ```text
//! m (c''^z - g)                      = sum_k f_k
//! m (c^x (c''^z - g) - c''^x h)      = sum_k p_k^x f_k
//! m (c^y (c''^z - g) - c''^y h)      = sum_k p_k^y f_k
//! ```
//!
//! Substituting the first row into the second, `c^x sum f - m h c''^x = sum p^x f`, so
//!
//! ```text
//! c''^z = (1/m) sum_k f_k + g                                   (4.30)
//! c''^x = -(1 / (m h)) (sum_k p_k^x f_k - c^x sum_k f_k)        (4.31), corrected
//! c''^y = -(1 / (m h)) (sum_k p_k^y f_k - c^y sum_k f_k)        (4.32), corrected
//! ```
//!
//! The thesis prints `-(1/h) ((1/m) sum p^x f - c^x sum f)`, with `1/m` on the first term only,
//! which is not even dimensionally consistent; the `1/m` multiplies both terms.
//!
//! # Contact points
//!
//! The thesis does not say how many contact points the foot has. Here they are the four
//! corners of the sole rectangle (`foot_length_m` x `foot_width_m`, axis-aligned, as the
//! walk of 4.3 goes straight): with forces `0 <= f_k`, the CoP `sum p_k f_k / sum f_k` reaches
//! every point of the sole and no other, so the box bounds (4.41) are the whole feasibility
//! condition (Fig. 4.2). Order: front-left, front-right, rear-right, rear-left.

use nalgebra::{SMatrix, SVector, Vector2, Vector3};

use super::settings::{NmpcError, NmpcSettings};

/// Contact points per support foot: the sole's corners.
pub const CONTACTS: usize = 4;

/// The state `s = (c, c')`: position then velocity, m and m/s.
pub type State = SVector<f64, 6>;
/// The vertical forces at the four corners, N.
pub type Forces = SVector<f64, CONTACTS>;
/// `d s / d s`.
pub type StateJacobian = SMatrix<f64, 6, 6>;
/// `d s / d u`.
pub type ForceJacobian = SMatrix<f64, 6, CONTACTS>;

/// A support foot: the centre of its sole, on the ground (`z` is the ground height there), and
/// the half-size of its contact rectangle when it is not the model's sole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Foot {
    /// Sole centre, m.
    pub center: Vector3<f64>,
    /// Half length (x) and half width (y) of the contact rectangle, m; `None`: the sole of the
    /// settings (`foot_length_m` x `foot_width_m`). The daemon's double support is one such
    /// rectangle around both soles ([`super::cadence`]).
    pub half_size_m: Option<Vector2<f64>>,
}

impl Foot {
    /// A foot at `(x, y, z)` with the model's sole.
    pub fn new(x: f64, y: f64, z: f64) -> Self {
        Self {
            center: Vector3::new(x, y, z),
            half_size_m: None,
        }
    }

    /// A contact rectangle centred at `(x, y, z)` of half-size `half_size_m` (x, y): its four
    /// corners are the contact points.
    pub fn rectangle(x: f64, y: f64, z: f64, half_size_m: Vector2<f64>) -> Self {
        Self {
            center: Vector3::new(x, y, z),
            half_size_m: Some(half_size_m),
        }
    }
}

/// The point-mass model with its contact layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    /// m, kg.
    pub mass_kg: f64,
    /// Gravity magnitude, m/s^2.
    pub gravity_mps2: f64,
    /// Corner offsets from the sole centre, x then y, m.
    pub corners: [[f64; 2]; CONTACTS],
    /// Smallest `c^z - p^z`, m.
    pub min_com_height_m: f64,
}

impl PointMass {
    /// The model of `settings` (assumed validated).
    pub fn new(settings: &NmpcSettings) -> Self {
        let (a, b) = (0.5 * settings.foot_length_m, 0.5 * settings.foot_width_m);
        Self {
            mass_kg: settings.mass_kg,
            gravity_mps2: settings.gravity_mps2,
            corners: [[a, b], [a, -b], [-a, -b], [-a, b]],
            min_com_height_m: settings.min_com_height_m,
        }
    }

    /// The corner offsets of `foot` from its centre, x then y, m: its own rectangle's, or the
    /// model's sole.
    pub fn corners_of(&self, foot: &Foot) -> [[f64; 2]; CONTACTS] {
        match foot.half_size_m {
            Some(h) => [[h.x, h.y], [h.x, -h.y], [-h.x, -h.y], [-h.x, h.y]],
            None => self.corners,
        }
    }

    /// The contact points of `foot`.
    pub fn contact_points(&self, foot: &Foot) -> [Vector3<f64>; CONTACTS] {
        self.corners_of(foot)
            .map(|[dx, dy]| foot.center + Vector3::new(dx, dy, 0.0))
    }

    /// The CoP of `forces` on `foot` (x, y), or `None` when they sum to zero (flight).
    pub fn cop(&self, forces: &Forces, foot: &Foot) -> Option<Vector2<f64>> {
        let sum = forces.sum();
        if sum <= 0.0 {
            return None;
        }
        let mut cop = Vector2::zeros();
        for (k, [dx, dy]) in self.corners_of(foot).iter().enumerate() {
            cop += Vector2::new(*dx, *dy) * forces[k];
        }
        Some(foot.center.xy() + cop / sum)
    }

    /// `c^z - p^z`, checked against the minimum.
    fn height(&self, state: &State, foot: &Foot) -> Result<f64, NmpcError> {
        let h = state[2] - foot.center.z;
        if h < self.min_com_height_m || !h.is_finite() {
            return Err(NmpcError::ComTooLow {
                height_m: h,
                min_m: self.min_com_height_m,
            });
        }
        Ok(h)
    }

    /// The CoM acceleration (4.30)-(4.32), corrected (module docs).
    pub fn acceleration(
        &self,
        state: &State,
        forces: &Forces,
        foot: &Foot,
    ) -> Result<Vector3<f64>, NmpcError> {
        let h = self.height(state, foot)?;
        let m = self.mass_kg;
        let sum = forces.sum();
        // sum_k (c - p_k) f_k in x and y, with p_k = centre + corner offset.
        let (rx, ry) = (state[0] - foot.center.x, state[1] - foot.center.y);
        let (mut lx, mut ly) = (rx * sum, ry * sum);
        for (k, [dx, dy]) in self.corners_of(foot).iter().enumerate() {
            lx -= dx * forces[k];
            ly -= dy * forces[k];
        }
        Ok(Vector3::new(
            lx / (m * h),
            ly / (m * h),
            sum / m - self.gravity_mps2,
        ))
    }

    /// `s' = F(s, u)` with its Jacobians `dF/ds` and `dF/du`.
    pub fn derivative(
        &self,
        state: &State,
        forces: &Forces,
        foot: &Foot,
    ) -> Result<(State, StateJacobian, ForceJacobian), NmpcError> {
        let h = self.height(state, foot)?;
        let m = self.mass_kg;
        let sum = forces.sum();
        let (rx, ry) = (state[0] - foot.center.x, state[1] - foot.center.y);
        let (mut lx, mut ly) = (rx * sum, ry * sum);
        for (k, [dx, dy]) in self.corners_of(foot).iter().enumerate() {
            lx -= dx * forces[k];
            ly -= dy * forces[k];
        }
        let mh = m * h;
        let mut ds = State::zeros();
        ds.fixed_rows_mut::<3>(0)
            .copy_from(&state.fixed_rows::<3>(3));
        ds[3] = lx / mh;
        ds[4] = ly / mh;
        ds[5] = sum / m - self.gravity_mps2;

        let mut a = StateJacobian::zeros();
        for i in 0..3 {
            a[(i, i + 3)] = 1.0;
        }
        // d c''^x / d c^x = sum / (m h); d c''^x / d c^z = -l_x / (m h^2).
        a[(3, 0)] = sum / mh;
        a[(3, 2)] = -lx / (mh * h);
        a[(4, 1)] = sum / mh;
        a[(4, 2)] = -ly / (mh * h);

        let mut b = ForceJacobian::zeros();
        for (k, [dx, dy]) in self.corners_of(foot).iter().enumerate() {
            b[(3, k)] = (rx - dx) / mh;
            b[(4, k)] = (ry - dy) / mh;
            b[(5, k)] = 1.0 / m;
        }
        Ok((ds, a, b))
    }

    /// `s' = F(s, u)` alone.
    fn rate(&self, state: &State, forces: &Forces, foot: &Foot) -> Result<State, NmpcError> {
        let acc = self.acceleration(state, forces, foot)?;
        let mut ds = State::zeros();
        ds.fixed_rows_mut::<3>(0)
            .copy_from(&state.fixed_rows::<3>(3));
        ds.fixed_rows_mut::<3>(3).copy_from(&acc);
        Ok(ds)
    }

    /// The state after `duration` s under constant `forces`: `substeps` classical RK4 steps
    /// (the integrator `h` of (4.33); [`NmpcSettings::integrator_substeps`] says why RK4).
    pub fn integrate(
        &self,
        state: &State,
        forces: &Forces,
        foot: &Foot,
        duration: f64,
        substeps: usize,
    ) -> Result<State, NmpcError> {
        let dt = duration / substeps as f64;
        let mut s = *state;
        for _ in 0..substeps {
            let k1 = self.rate(&s, forces, foot)?;
            let k2 = self.rate(&(s + k1 * (0.5 * dt)), forces, foot)?;
            let k3 = self.rate(&(s + k2 * (0.5 * dt)), forces, foot)?;
            let k4 = self.rate(&(s + k3 * dt), forces, foot)?;
            s += (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
        }
        Ok(s)
    }

    /// [`Self::integrate`] with the sensitivities `d s+ / d s` and `d s+ / d u`, propagated
    /// through the RK4 stages by the chain rule (exact derivatives of the discrete map).
    pub fn integrate_with_jacobians(
        &self,
        state: &State,
        forces: &Forces,
        foot: &Foot,
        duration: f64,
        substeps: usize,
    ) -> Result<(State, StateJacobian, ForceJacobian), NmpcError> {
        let dt = duration / substeps as f64;
        let mut s = *state;
        let mut phi = StateJacobian::identity();
        let mut psi = ForceJacobian::zeros();
        let eye = StateJacobian::identity();
        for _ in 0..substeps {
            // Stage j evaluates F at s + c_j dt k_{j-1}; its sensitivities with respect to the
            // substep's initial state (ds) and the forces (du):
            // dk_j/ds = A_j (I + c_j dt dk_{j-1}/ds), dk_j/du = A_j c_j dt dk_{j-1}/du + B_j.
            let (k1, a1, b1) = self.derivative(&s, forces, foot)?;
            let (k1s, k1u) = (a1, b1);
            let (k2, a2, b2) = self.derivative(&(s + k1 * (0.5 * dt)), forces, foot)?;
            let k2s = a2 * (eye + k1s * (0.5 * dt));
            let k2u = a2 * k1u * (0.5 * dt) + b2;
            let (k3, a3, b3) = self.derivative(&(s + k2 * (0.5 * dt)), forces, foot)?;
            let k3s = a3 * (eye + k2s * (0.5 * dt));
            let k3u = a3 * k2u * (0.5 * dt) + b3;
            let (k4, a4, b4) = self.derivative(&(s + k3 * dt), forces, foot)?;
            let k4s = a4 * (eye + k3s * dt);
            let k4u = a4 * k3u * dt + b4;
            s += (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
            let step_s = eye + (k1s + (k2s + k3s) * 2.0 + k4s) * (dt / 6.0);
            let step_u = (k1u + (k2u + k3u) * 2.0 + k4u) * (dt / 6.0);
            // Chain over substeps: s+ = G(s(s0, u), u).
            psi = step_s * psi + step_u;
            phi = step_s * phi;
        }
        Ok((s, phi, psi))
    }
}
