//! The three-point-mass model of thesis Appendix C (3.28)-(3.44): the robot as a waist mass
//! `m_w` and two leg masses `m_l = m_r` riding on the foot trajectories, in place of the single
//! point mass of chapter 2. The LMPC option is [`CopModel::ThreeMass`] (robot file
//! `[model] kind = "three-mass"`); [`CopModel::PointMass`] is the chapter-2 model.
//!
//! **The CoP.** With predefined vertical motions (the waist at a constant height `h_w`, each
//! leg mass at a constant height `h_l` above its sole) the CoP (3.28) is
//! `z = Σ_k m_k [(c̈ᶻ_k + g) c_k − cᶻ_k c̈_k] / Σ_k m_k (c̈ᶻ_k + g)
//!    = [m_w (c_w − (h_w/g) c̈_w) + m_l Σ_feet (f − (h_l/g) f̈)] / M`,
//! with `M = m_w + 2 m_l` and `g = 9.81` (the thesis' `g` is signed; its `c̈ᶻ − g` is our
//! `c̈ᶻ + g`).
//!
//! **The control: the CoM jerk, not the waist jerk.** The thesis controls the waist jerk
//! (3.7.4). We keep the jerk of the CoM `c = (m_w c_w + m_l (f_l + f_r)) / M` as the control
//! and the CoM as the state, so the controller, its feedback (the plant's CoM), its references
//! and the velocity costs (2.26)-(2.29) are those of the point-mass LMPC. At every sample the
//! waist is then the affine function `c_w = (M c − m_l (f_l + f_r)) / m_w` of the CoM and the
//! feet, and substituting it into the CoP above gives
//! `z = c − (h_w/g) c̈ + κ (f̈_l + f̈_r)`, `κ = m_l (h_w − h_l) / (M g)` (s²):
//! the chapter-2 CoP row (2.42) with the waist height in place of the CoM height, plus the
//! foot accelerations, which are affine in the previewed landings (3.37)-(3.42). The rows stay
//! linear in the jerks and the landing variables, and the CoP they constrain is exactly (3.28)
//! evaluated on the waist and feet of the plan (tested to 1e-9). The waist height is the one
//! that keeps the CoM at the LIPM height `h`: `h_w = h + 2 m_l (h − h_l) / m_w`. With
//! `m_l = 0`, `h_w = h` and `κ = 0`: the rows are the point-mass rows exactly.
//!
//! **Where the leg mass sits.** Horizontally on the foot (the ankle's ground projection, the
//! point the swing polynomials move), vertically at `leg_height_m` above the sole, constant:
//! the vertical swing (a few centimetres) is left out, which keeps the denominator of (3.28)
//! constant, `M g`. The default masses come from the URDF (`robot/config.rs`): each leg link
//! whose CoM lies a fraction `s` of the way from the hip down to the sole moves horizontally
//! about `s` times as much as the foot when the leg swings about the hip, so the leg's
//! horizontal momentum is that of a mass `Σ s_i m_i` on the foot, at the height
//! `Σ s_i m_i z_i / Σ s_i m_i`. Item 5 of issue 15 identifies the masses by least squares
//! (3.29)-(3.32) instead.
//!
//! **The foot trajectories, and footnote 3.** The feet follow the thesis' single fifth-order
//! polynomials (3.33)-(3.42) from the current foot state to the previewed landing, with zero
//! velocity and acceleration at touchdown (`swing::Quintic`), the same polynomials the
//! controller sends as the swing references: the model's feet are the feet the robot is asked
//! to move. A future swing starts at rest from the previous landing of that foot, so its
//! acceleration is `s''(τ) (p_n − p_0) / T²`, linear in both landings.
//!
//! Footnote 3 warns that a quintic can have acceleration peaks between the samples and suggests
//! piecewise-constant jerks or C² splines. We keep the quintic, for three reasons:
//! - (a) A quintic from rest to rest is the minimum-jerk profile. Its acceleration
//!   `(60τ − 180τ² + 120τ³)(p_n − p_0)/T²` peaks at `τ = 0.21` and `0.79` of the swing, with
//!   `5.77 (p_n − p_0)/T²`. On the 7 samples of a 0.7 s swing, the samples around each peak
//!   (`τ = 1/7, 2/7`) see `5.25 (p_n − p_0)/T²`. The peak between them is 10 % above what the
//!   rows see, not a hidden spike.
//! - (b) Its acceleration is a cubic on each interval, as is the CoP of the piecewise-constant
//!   CoM jerk: lift-off and touchdown fall on samples, and a re-aimed swing starts at the
//!   replan, where the first interval starts. So the three-mass CoP is still a cubic between
//!   two samples, and Bézier control points bound it there exactly (`lmpc/assemble.rs`,
//!   `transfer_rows`). A piecewise-constant-jerk foot would allow the same.
//! - (c) A different foot profile in the model would have to become the swing reference too, or
//!   the model would predict feet the robot does not move. That would change the point-mass
//!   runs as well, which must stay bit-identical.
//!
//! The peaks that do occur come from re-aiming, not from the polynomial's order. Re-aiming a
//! quintic close to touchdown gives accelerations of order `Δp / T²`. Once the CoP depends on
//! the landing, the QP uses exactly this: it moves a landing shortly before touchdown to push
//! the CoP, and the CoP then overshoots between the samples (measured on the ideal plant at
//! 0.2 m/s, 3 cm past the shrunk sole, 0.4 mm past the real one).
//! So while a foot swings, the three-mass LMPC also keeps the CoP's Bézier control points
//! inside the support in every interval: its path between the samples is constrained, not
//! only its samples. This is our answer to the footnote, and it costs up to 16 rows per
//! interval. The landing is also frozen `footstep_freeze_s` before touchdown, as for the point
//! mass.

use crate::model::{AxisState, GRAVITY_M_S2, cop};

/// The masses and the leg-mass height of the three-point-mass model (validated by the robot
/// file: non-negative, finite, `waist + 2 leg` equal to the robot's mass).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreeMass {
    /// Waist (upper body) mass `m_w`, kg.
    pub waist_mass_kg: f64,
    /// Mass of each leg `m_l = m_r`, kg.
    pub leg_mass_kg: f64,
    /// Height of each leg mass above its sole, metres.
    pub leg_height_m: f64,
}

impl ThreeMass {
    /// `M = m_w + 2 m_l`, kg.
    pub fn mass_kg(&self) -> f64 {
        self.waist_mass_kg + 2.0 * self.leg_mass_kg
    }

    /// The waist height `h_w = h + 2 m_l (h − h_l) / m_w` that puts the CoM of the three masses
    /// at the LIPM height `com_height_m`, metres.
    pub fn waist_height_m(&self, com_height_m: f64) -> f64 {
        com_height_m
            + 2.0 * self.leg_mass_kg * (com_height_m - self.leg_height_m) / self.waist_mass_kg
    }

    /// `κ = m_l (h_w − h_l) / (M g)`, s²: the CoP moves by `κ` times the sum of the foot
    /// accelerations (module documentation).
    pub fn leg_coefficient_s2(&self, com_height_m: f64) -> f64 {
        self.leg_mass_kg * (self.waist_height_m(com_height_m) - self.leg_height_m)
            / (self.mass_kg() * GRAVITY_M_S2)
    }

    /// The CoP (3.28) of the three masses along one axis, from the waist state `(c_w, ċ_w,
    /// c̈_w)` and each foot's position and acceleration `(f, f̈)`: the formula itself, with
    /// the waist at `waist_height_m` and the leg masses at `leg_height_m`.
    pub fn cop_of_masses(
        &self,
        waist: &AxisState,
        waist_height_m: f64,
        feet: [(f64, f64); 2],
    ) -> f64 {
        let g = GRAVITY_M_S2;
        let mut moment = self.waist_mass_kg * (g * waist[0] - waist_height_m * waist[2]);
        for (f, f_acc) in feet {
            moment += self.leg_mass_kg * (g * f - self.leg_height_m * f_acc);
        }
        moment / (self.mass_kg() * g)
    }
}

/// Which model predicts the CoP in the LMPC's rows and cost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum CopModel {
    /// The single point mass of chapter 2 (2.39): `z = c − (h/g) c̈`.
    #[default]
    PointMass,
    /// The three-point-mass model of Appendix C (3.28)-(3.44).
    ThreeMass(ThreeMass),
}

impl CopModel {
    /// The height whose `h/g` multiplies the CoM acceleration in the CoP: the CoM height for
    /// the point mass, the waist height for the three masses, metres.
    pub fn cop_height_m(&self, com_height_m: f64) -> f64 {
        match self {
            CopModel::PointMass => com_height_m,
            CopModel::ThreeMass(m) => m.waist_height_m(com_height_m),
        }
    }

    /// The coefficient of the foot accelerations in the CoP, s² (`None` for the point mass).
    pub fn leg_coefficient_s2(&self, com_height_m: f64) -> Option<f64> {
        match self {
            CopModel::PointMass => None,
            CopModel::ThreeMass(m) => Some(m.leg_coefficient_s2(com_height_m)),
        }
    }

    /// The CoP along one axis of the CoM state `com` with the feet accelerating by
    /// `feet_acc_m_s2` (left, right): (2.39), or (3.28) rewritten in the CoM.
    pub fn cop(&self, com: &AxisState, com_height_m: f64, feet_acc_m_s2: [f64; 2]) -> f64 {
        match self {
            CopModel::PointMass => cop(com, com_height_m),
            CopModel::ThreeMass(m) => {
                cop(com, m.waist_height_m(com_height_m))
                    + m.leg_coefficient_s2(com_height_m) * (feet_acc_m_s2[0] + feet_acc_m_s2[1])
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cop_in_the_com_equals_the_formula_of_the_masses() {
        let m = ThreeMass {
            waist_mass_kg: 40.0,
            leg_mass_kg: 5.0,
            leg_height_m: 0.25,
        };
        let h = 0.8;
        let h_w = m.waist_height_m(h);
        // The CoM height of the masses is h.
        let com_z = (m.waist_mass_kg * h_w + 2.0 * m.leg_mass_kg * m.leg_height_m) / m.mass_kg();
        assert!((com_z - h).abs() < 1e-12);
        let waist = AxisState::new(0.1, 0.3, -0.7);
        let feet = [(0.05, 2.0), (-0.02, 0.0)];
        let total = m.mass_kg();
        let com = AxisState::new(
            (m.waist_mass_kg * waist[0] + m.leg_mass_kg * (feet[0].0 + feet[1].0)) / total,
            0.0,
            (m.waist_mass_kg * waist[2] + m.leg_mass_kg * (feet[0].1 + feet[1].1)) / total,
        );
        let model = CopModel::ThreeMass(m);
        let z = model.cop(&com, h, [feet[0].1, feet[1].1]);
        assert!((z - m.cop_of_masses(&waist, h_w, feet)).abs() < 1e-12);
        // And the point mass is the chapter-2 CoP.
        assert_eq!(CopModel::PointMass.cop(&com, h, [1.0, 2.0]), cop(&com, h));
    }

    #[test]
    fn massless_legs_are_the_point_mass() {
        let m = ThreeMass {
            waist_mass_kg: 58.0,
            leg_mass_kg: 0.0,
            leg_height_m: 0.2,
        };
        assert_eq!(m.waist_height_m(0.814), 0.814);
        assert_eq!(m.leg_coefficient_s2(0.814), 0.0);
    }
}
