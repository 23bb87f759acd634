//! Identification of the three-point-mass model's masses (thesis App. C.3, (3.29)-(3.32)):
//! the masses whose CoP best fits the CoP the multi-body robot realizes along a walk.
//!
//! **The samples.** Each [`CopSample`] is one tick of the multi-body robot
//! ([`crate::fake_robot::WholeBody`]): its realized CoP `z_r` (from every link's momentum rate),
//! the CoP `z_c` of the same motion as a point mass at its whole-body CoM, the whole-body CoM
//! acceleration `c̈` and the soles' accelerations `f̈_l`, `f̈_r`. They are what the LMPC's
//! three-mass model ([`crate::three_mass`]) needs to predict the CoP of that motion.
//!
//! **The least-squares problem.** (3.29) minimizes `‖Γ_p M_p − T_r‖²`, with the rows (3.30)
//! `[γ_w γ_r γ_l](t_i)` of the three masses' trajectories and `T_r(i) = z_r(t_i) Σ f_z(t_i)`
//! (3.31). We divide each row by the vertical force (the model's `Σ f_z = M g`), so that the
//! residual is the CoP error itself, in metres: the thesis' "mean deviation" criterion. The
//! masses are constrained, as `chapters-3-4.md` recommends, by `m_w + m_l + m_r = M` (the
//! robot's mass) and `m_l = m_r`. Our model adds a third condition: its state is the CoM, and
//! its waist is the point that keeps the CoM of the three masses on the CoM, at the LIPM height
//! `h` (`three_mass.rs`). With the waist at `h_w = h + 2 m_l (h − h_l) / m_w` and the leg
//! masses at `h_l` on the feet, the model's CoP is
//! `z = c − (h/g) c̈ − α (c̈ − (f̈_l + f̈_r)/2)`, `α = (h_w − h)/g = 2 m_l (h − h_l) / (m_w g)`:
//! the coefficient `κ = m_l (h_w − h_l)/(M g)` of the foot accelerations is `α/2` whatever the
//! masses (`κ M g = m_l (h_w − h) + m_l (h − h_l) = α g (m_l + m_w/2) = α g M/2`). So the
//! CoP data determine the masses only through `α`, and, with the constraints substituted,
//! (3.29) is the one-column least-squares problem
//! `minimize_α Σ_i ‖a_i α − b_i‖²`, `a_i = (f̈_l + f̈_r)/2 − c̈`, `b_i = z_r − z_c`,
//! over both axes of every sample, whose solution (3.32) is `α = aᵀb / aᵀa`. The leg mass
//! follows exactly from `α` and the leg height `h_l` (kept at the robot file's):
//! `m_l = α g M / (2 (h − h_l + α g))`, and `m_w = M − 2 m_l`. The leg height and the leg mass
//! are not separable from CoP data: only their product `m_l (h − h_l)` (over `m_w`) acts.
//!
//! Allocation: the samples are collected into a vector reserved for the run
//! ([`Vec::with_capacity`]); [`identify`] and [`CopError::of`] only read them.

use crate::geometry::Vec2;
use crate::model::{AxisState, GRAVITY_M_S2, cop};
use crate::three_mass::{CopModel, ThreeMass};

/// Fewest samples [`identify`] accepts: a quarter of a second of ticks at 5 ms.
pub const MIN_SAMPLES: usize = 50;

/// Below this RMS of the regressor `a` (the feet's mean acceleration relative to the CoM's),
/// m/s^2, the problem is singular: nothing in the motion tells the masses apart.
pub const MIN_EXCITATION_M_S2: f64 = 1e-6;

/// One tick of the multi-body robot, as the identification needs it (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CopSample {
    /// The CoP the multi-body robot realizes, metres.
    pub realized_cop_m: Vec2,
    /// The CoP of the same motion as a point mass at the whole-body CoM, metres.
    pub point_mass_cop_m: Vec2,
    /// The whole-body CoM acceleration, horizontal, m/s^2.
    pub com_acceleration_m_s2: Vec2,
    /// The soles' accelerations `[left, right]`, horizontal, m/s^2.
    pub feet_acceleration_m_s2: [Vec2; 2],
    /// A sole is off the ground (a foot swings).
    pub swinging: bool,
}

impl CopSample {
    /// The CoP `model` predicts for this motion, metres: the point-mass CoP of the motion plus
    /// what the model adds to the point mass's (zero for [`CopModel::PointMass`];
    /// `−α c̈ + κ (f̈_l + f̈_r)` for the three masses, [`CopModel::cop`]).
    pub fn predicted_cop_m(&self, model: &CopModel, com_height_m: f64) -> Vec2 {
        let axis = |k: usize| {
            let com = AxisState::new(0.0, 0.0, self.com_acceleration_m_s2[k]);
            let feet = [
                self.feet_acceleration_m_s2[0][k],
                self.feet_acceleration_m_s2[1][k],
            ];
            model.cop(&com, com_height_m, feet) - cop(&com, com_height_m)
        };
        self.point_mass_cop_m + Vec2::new(axis(0), axis(1))
    }

    /// The regressor of the one-column problem: the feet's mean acceleration minus the CoM's,
    /// m/s^2 (module documentation).
    fn regressor_m_s2(&self) -> Vec2 {
        0.5 * (self.feet_acceleration_m_s2[0] + self.feet_acceleration_m_s2[1])
            - self.com_acceleration_m_s2
    }
}

/// Why the masses could not be identified.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// Fewer samples than [`MIN_SAMPLES`].
    #[error("too few samples: {samples}, at least {needed} are needed (a longer walk)")]
    TooFewSamples {
        /// Samples given.
        samples: usize,
        /// [`MIN_SAMPLES`].
        needed: usize,
    },
    /// No sample has a swinging foot.
    #[error(
        "the robot does not walk: no foot left the ground in {samples} samples, so nothing tells the leg masses from the waist's (a scenario with a walking command)"
    )]
    NotWalking {
        /// Samples given.
        samples: usize,
    },
    /// The regressor is (numerically) zero.
    #[error(
        "singular problem: the feet do not accelerate relative to the CoM (RMS {rms_m_s2:e} m/s^2, below {MIN_EXCITATION_M_S2:e})"
    )]
    Singular {
        /// RMS of the regressor, m/s^2.
        rms_m_s2: f64,
    },
    /// The masses, the CoM height or the leg height given are not those of a robot.
    #[error(
        "invalid model: mass {mass_kg} kg, CoM height {com_height_m} m, leg height {leg_height_m} m (need a positive mass and the leg masses below the CoM)"
    )]
    InvalidModel {
        /// The robot's mass, kg.
        mass_kg: f64,
        /// The LIPM height, metres.
        com_height_m: f64,
        /// The leg masses' height above the soles, metres.
        leg_height_m: f64,
    },
    /// The best fit needs masses no robot has.
    #[error(
        "the best fit is not physical: alpha = {alpha_s2:e} s^2 gives a leg mass of {leg_mass_kg} kg (the realized CoP moves against the legs' accelerations)"
    )]
    NotPhysical {
        /// The fitted `α`, s^2.
        alpha_s2: f64,
        /// The leg mass it gives, kg.
        leg_mass_kg: f64,
    },
}

/// The identified model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Identification {
    /// The masses (`waist_mass_kg + 2 leg_mass_kg` equal to the robot's mass) and the leg
    /// height (the one given to [`identify`]).
    pub model: ThreeMass,
    /// The fitted `α = (h_w − h)/g`, s^2.
    pub alpha_s2: f64,
    /// Samples used.
    pub samples: usize,
}

/// Solves (3.29)-(3.32) for the masses of a robot of mass `mass_kg` whose LIPM height is
/// `com_height_m`, with the leg masses at `leg_height_m` above the soles (module
/// documentation): the waist and leg masses whose model CoP best fits the realized CoP of
/// `samples` in the least-squares sense, summing to `mass_kg`, legs equal.
pub fn identify(
    samples: &[CopSample],
    mass_kg: f64,
    com_height_m: f64,
    leg_height_m: f64,
) -> Result<Identification, IdentifyError> {
    let lever_m = com_height_m - leg_height_m;
    let valid = mass_kg.is_finite()
        && mass_kg > 0.0
        && lever_m.is_finite()
        && lever_m > 0.0
        && leg_height_m >= 0.0;
    if !valid {
        return Err(IdentifyError::InvalidModel {
            mass_kg,
            com_height_m,
            leg_height_m,
        });
    }
    if samples.len() < MIN_SAMPLES {
        return Err(IdentifyError::TooFewSamples {
            samples: samples.len(),
            needed: MIN_SAMPLES,
        });
    }
    if !samples.iter().any(|s| s.swinging) {
        return Err(IdentifyError::NotWalking {
            samples: samples.len(),
        });
    }
    // (3.32) with one column: alpha = a'b / a'a, both axes stacked.
    let (mut ata, mut atb) = (0.0, 0.0);
    for s in samples {
        let a = s.regressor_m_s2();
        let b = s.realized_cop_m - s.point_mass_cop_m;
        ata += a.dot(&a);
        atb += a.dot(&b);
    }
    let rms_m_s2 = (ata / (2 * samples.len()) as f64).sqrt();
    // NaN (a non-finite sample) is singular too.
    if rms_m_s2.is_nan() || rms_m_s2 <= MIN_EXCITATION_M_S2 {
        return Err(IdentifyError::Singular { rms_m_s2 });
    }
    let alpha_s2 = atb / ata;
    let g = GRAVITY_M_S2;
    let leg_mass_kg = alpha_s2 * g * mass_kg / (2.0 * (lever_m + alpha_s2 * g));
    if !(alpha_s2 > 0.0 && leg_mass_kg > 0.0 && 2.0 * leg_mass_kg < mass_kg) {
        return Err(IdentifyError::NotPhysical {
            alpha_s2,
            leg_mass_kg,
        });
    }
    Ok(Identification {
        model: ThreeMass {
            waist_mass_kg: mass_kg - 2.0 * leg_mass_kg,
            leg_mass_kg,
            leg_height_m,
        },
        alpha_s2,
        samples: samples.len(),
    })
}

/// A model's CoP error over samples: realized minus predicted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CopError {
    /// Root mean square, (x, y), metres.
    pub rms_m: [f64; 2],
    /// Largest magnitude, (x, y), metres.
    pub max_m: [f64; 2],
}

impl CopError {
    /// The error of `model` (at the LIPM height `com_height_m`) on `samples` (zero without
    /// samples).
    pub fn of(samples: &[CopSample], model: &CopModel, com_height_m: f64) -> CopError {
        let mut e = CopError::default();
        for s in samples {
            let d = s.realized_cop_m - s.predicted_cop_m(model, com_height_m);
            for k in 0..2 {
                e.rms_m[k] += d[k] * d[k];
                e.max_m[k] = e.max_m[k].max(d[k].abs());
            }
        }
        let n = samples.len().max(1) as f64;
        e.rms_m = e.rms_m.map(|v| (v / n).sqrt());
        e
    }
}

/// The robot-file `[model]` table of `model` (`crate::robot` reads it back; the masses are
/// written with every digit, so they sum to the robot's mass as computed).
pub fn robot_file_snippet(model: &ThreeMass) -> String {
    format!(
        "[model]\nkind = \"three-mass\"\nwaist_mass_kg = {:?}\nleg_mass_kg = {:?}\nleg_height_m = {:?}\n",
        model.waist_mass_kg, model.leg_mass_kg, model.leg_height_m
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples of a varied motion whose realized CoP is exactly `truth`'s prediction.
    fn synthetic(truth: &CopModel, h: f64, n: usize) -> Vec<CopSample> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.005;
                let com = Vec2::new(0.3 * (3.0 * t).sin(), -0.2 * (2.1 * t).cos());
                let feet = [
                    Vec2::new(4.0 * (7.0 * t).sin(), 0.3 * (5.0 * t).cos()),
                    Vec2::new(-3.0 * (6.3 * t + 1.0).sin(), 0.1 * t),
                ];
                let mut s = CopSample {
                    realized_cop_m: Vec2::zeros(),
                    point_mass_cop_m: Vec2::new(0.01 * t, 0.02 * (t * 4.0).sin()),
                    com_acceleration_m_s2: com,
                    feet_acceleration_m_s2: feet,
                    swinging: i % 3 == 0,
                };
                s.realized_cop_m = s.predicted_cop_m(truth, h);
                s
            })
            .collect()
    }

    #[test]
    fn known_masses_are_recovered() {
        let (h, mass) = (0.814, 58.0);
        for leg in [0.5, 2.8, 7.9] {
            let truth = ThreeMass {
                waist_mass_kg: mass - 2.0 * leg,
                leg_mass_kg: leg,
                leg_height_m: 0.23,
            };
            let samples = synthetic(&CopModel::ThreeMass(truth), h, 400);
            let id = identify(&samples, mass, h, 0.23).expect("identifies");
            assert!((id.model.leg_mass_kg - leg).abs() < 1e-9, "{id:?}");
            assert!((id.model.waist_mass_kg - truth.waist_mass_kg).abs() < 1e-9);
            assert!((id.model.mass_kg() - mass).abs() <= 1e-12 * mass);
            let e = CopError::of(&samples, &CopModel::ThreeMass(id.model), h);
            assert!(e.rms_m[0] < 1e-12 && e.rms_m[1] < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn bad_data_is_refused_with_a_reason() {
        let (h, mass) = (0.814, 58.0);
        let truth = CopModel::ThreeMass(ThreeMass {
            waist_mass_kg: 52.0,
            leg_mass_kg: 3.0,
            leg_height_m: 0.2,
        });
        let samples = synthetic(&truth, h, 200);
        assert_eq!(
            identify(&samples[..10], mass, h, 0.2),
            Err(IdentifyError::TooFewSamples {
                samples: 10,
                needed: MIN_SAMPLES
            })
        );
        let standing: Vec<CopSample> = samples
            .iter()
            .map(|s| CopSample {
                swinging: false,
                ..*s
            })
            .collect();
        assert_eq!(
            identify(&standing, mass, h, 0.2),
            Err(IdentifyError::NotWalking { samples: 200 })
        );
        let still: Vec<CopSample> = samples
            .iter()
            .map(|s| CopSample {
                com_acceleration_m_s2: Vec2::zeros(),
                feet_acceleration_m_s2: [Vec2::zeros(); 2],
                ..*s
            })
            .collect();
        assert!(matches!(
            identify(&still, mass, h, 0.2),
            Err(IdentifyError::Singular { .. })
        ));
        // A realized CoP that moves against the legs' accelerations.
        let against: Vec<CopSample> = samples
            .iter()
            .map(|s| CopSample {
                realized_cop_m: 2.0 * s.point_mass_cop_m - s.realized_cop_m,
                ..*s
            })
            .collect();
        assert!(matches!(
            identify(&against, mass, h, 0.2),
            Err(IdentifyError::NotPhysical { .. })
        ));
        assert!(matches!(
            identify(&samples, mass, 0.2, 0.3),
            Err(IdentifyError::InvalidModel { .. })
        ));
        let message = identify(&standing, mass, h, 0.2).unwrap_err().to_string();
        assert!(message.contains("does not walk"), "{message}");
    }

    #[test]
    fn the_point_mass_predicts_the_point_mass_cop() {
        let truth = CopModel::ThreeMass(ThreeMass {
            waist_mass_kg: 52.0,
            leg_mass_kg: 3.0,
            leg_height_m: 0.2,
        });
        for s in synthetic(&truth, 0.8, 20) {
            assert_eq!(
                s.predicted_cop_m(&CopModel::PointMass, 0.8),
                s.point_mass_cop_m
            );
        }
    }

    #[test]
    fn the_snippet_is_a_model_table() {
        let m = ThreeMass {
            waist_mass_kg: 58.0 - 2.0 * 2.123456789,
            leg_mass_kg: 2.123456789,
            leg_height_m: 0.232,
        };
        let text = robot_file_snippet(&m);
        let table: toml::Table = text.parse().expect("TOML");
        let model = &table["model"];
        assert_eq!(model["kind"].as_str(), Some("three-mass"));
        assert_eq!(model["leg_mass_kg"].as_float(), Some(m.leg_mass_kg));
        assert_eq!(model["waist_mass_kg"].as_float(), Some(m.waist_mass_kg));
        assert_eq!(model["leg_height_m"].as_float(), Some(0.232));
    }
}
