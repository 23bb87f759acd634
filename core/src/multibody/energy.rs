//! The energy criteria of the efficiency study (thesis 3.4): the squared joint torques
//! (3.18), `∫ Σ_j Γ_j² dt`, a proxy of the Joule losses of the motors, and the absolute
//! mechanical work (3.19), `∫ Σ_j |Γ_j q̇_j| dt`, both integrated over a walk from the joint
//! torques `Γ` of inverse dynamics ([`super::dynamics`]) and the joint velocities `q̇` of the
//! same instants ([`super::ReferenceFollower`]'s central differences).
//!
//! The sum runs over every joint given (the whole robot's, arms and chest held in half-sitting
//! included: holding them against gravity costs torque too). Each instant counts for one
//! sample period `dt` (the rectangle rule on the control grid), so a walk whose torques are
//! known at `K` ticks is integrated over `K dt`.
//!
//! Beside them, the peak |Γ_j| over the joints and instants added: the text of 3.4 says "toe
//! joints permit to lower the maximal torques in other joints of the leg", measured by adding
//! the instants without the toe joints ([`EnergyCriteria::add_except`]).

/// The two criteria accumulated over the instants of a walk.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnergyCriteria {
    /// (3.18): `∫ Σ_j Γ_j² dt`, N² m² s.
    pub squared_torque_n2_m2_s: f64,
    /// (3.19): `∫ Σ_j |Γ_j q̇_j| dt`, joules.
    pub absolute_work_j: f64,
    /// Time integrated, seconds (the instants added times their period).
    pub integrated_s: f64,
    /// The largest |Γ_j| over the joints and instants added, N m (0 before any).
    pub peak_torque_n_m: f64,
}

impl EnergyCriteria {
    /// Adds one instant: the joint torques `torques_n_m` and velocities `velocities_rad_s`
    /// (same joints, same order), held for `dt_s`. Allocation-free.
    ///
    /// # Panics
    /// When the two slices differ in length (a caller's bug: they describe the same joints).
    pub fn add(&mut self, torques_n_m: &[f64], velocities_rad_s: &[f64], dt_s: f64) {
        self.add_except(torques_n_m, velocities_rad_s, &[], dt_s);
    }

    /// [`EnergyCriteria::add`] without the joints whose indices are in `excluded` (the toe
    /// joints, for the criteria of the other joints). Allocation-free.
    ///
    /// # Panics
    /// When the two slices differ in length.
    pub fn add_except(
        &mut self,
        torques_n_m: &[f64],
        velocities_rad_s: &[f64],
        excluded: &[usize],
        dt_s: f64,
    ) {
        assert_eq!(
            torques_n_m.len(),
            velocities_rad_s.len(),
            "one torque per joint velocity"
        );
        let (mut squared, mut power) = (0.0, 0.0);
        for (j, (torque, velocity)) in torques_n_m.iter().zip(velocities_rad_s).enumerate() {
            if excluded.contains(&j) {
                continue;
            }
            squared += torque * torque;
            power += (torque * velocity).abs();
            self.peak_torque_n_m = self.peak_torque_n_m.max(torque.abs());
        }
        self.squared_torque_n2_m2_s += squared * dt_s;
        self.absolute_work_j += power * dt_s;
        self.integrated_s += dt_s;
    }
}

#[cfg(test)]
mod tests {
    use super::EnergyCriteria;

    /// Two joints, `Γ = (a, -b)` constant and `q̇ = (w, w)`: over `T`, (3.18) is
    /// `(a² + b²) T` and (3.19) `(|a| + |b|) |w| T`.
    #[test]
    fn constant_torques_integrate_in_closed_form() {
        let (a, b, w, dt, steps) = (3.0, 2.0, -0.5, 0.005, 400);
        let mut e = EnergyCriteria::default();
        for _ in 0..steps {
            e.add(&[a, -b], &[w, w], dt);
        }
        let t = dt * steps as f64;
        assert!((e.integrated_s - t).abs() < 1e-12);
        assert!((e.squared_torque_n2_m2_s - (a * a + b * b) * t).abs() < 1e-9);
        assert!((e.absolute_work_j - (a + b) * w.abs() * t).abs() < 1e-9);
    }

    /// A pendulum-like joint, `q = A sin(ω t)`, `Γ = k q` (a spring): over a whole period
    /// `∫ Γ² dt = k² A² π / ω` and `∫ |Γ q̇| dt = 2 k A²` (the spring's work, in and out,
    /// four times `k A² / 2`); the rectangle rule on 1000 instants per period gets both to
    /// 1e-3 relative.
    #[test]
    fn a_spring_joint_over_one_period_matches_the_integrals() {
        let (amplitude, omega, k) = (0.4_f64, 2.0 * std::f64::consts::PI, 50.0_f64);
        let steps = 1000;
        let dt = 1.0 / steps as f64;
        let mut e = EnergyCriteria::default();
        for i in 0..steps {
            let t = (i as f64 + 0.5) * dt;
            let q = amplitude * (omega * t).sin();
            let qd = amplitude * omega * (omega * t).cos();
            e.add(&[k * q], &[qd], dt);
        }
        let squared = k * k * amplitude * amplitude * std::f64::consts::PI / omega;
        let work = 2.0 * k * amplitude * amplitude;
        assert!(((e.squared_torque_n2_m2_s - squared) / squared).abs() < 1e-3);
        assert!(((e.absolute_work_j - work) / work).abs() < 1e-3);
    }

    /// Three joints, the middle one excluded: the criteria and the peak are those of the
    /// other two alone, and the peak is the largest |Γ| met, whatever its sign.
    #[test]
    fn an_excluded_joint_counts_in_nothing() {
        let (dt, steps) = (0.01, 100);
        let (mut all, mut others) = (EnergyCriteria::default(), EnergyCriteria::default());
        for i in 0..steps {
            let torques = [2.0, -40.0, -3.0 - i as f64 * 0.01];
            let velocities = [1.0, 5.0, -1.0];
            all.add(&torques, &velocities, dt);
            others.add_except(&torques, &velocities, &[1], dt);
        }
        assert_eq!(all.peak_torque_n_m, 40.0);
        assert!((others.peak_torque_n_m - 3.99).abs() < 1e-12);
        assert!((others.integrated_s - all.integrated_s).abs() < 1e-12);
        let middle_squared = 40.0 * 40.0 * dt * steps as f64;
        assert!(
            (all.squared_torque_n2_m2_s - others.squared_torque_n2_m2_s - middle_squared).abs()
                < 1e-9
        );
        let middle_work = 200.0 * dt * steps as f64;
        assert!((all.absolute_work_j - others.absolute_work_j - middle_work).abs() < 1e-9);
    }

    #[test]
    #[should_panic(expected = "one torque per joint velocity")]
    fn joints_must_match() {
        EnergyCriteria::default().add(&[1.0, 2.0], &[1.0], 0.005);
    }
}
