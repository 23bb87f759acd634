//! The walk of 4.3: footsteps given beforehand (with the ground height of each, the terrain),
//! a 3D point-mass plant integrating the same dynamics as the model, and the closed loop that
//! runs the [`Nmpc`] on it.
//!
//! The stairs of 4.3.1 ([`FootstepSequence::thesis_stairs`]): "a step every 0.8 s of 20 cm
//! length and width. Three vertical steps of 4 cm and 2 cm height have been considered between
//! the second and the sixth step". The text does not say which of the three rises is the 2 cm
//! one, nor where exactly they lie; the choice here: the 3rd, 4th and 5th footsteps are each
//! higher than the one before, by 4, 4 and 2 cm (ground heights 0, 0, 4, 8, 10, 10, ... cm),
//! so every rise lies between the 2nd and the 6th footstep.

use nalgebra::{Vector2, Vector3};

use super::model::{Foot, Forces, PointMass, State};
use super::rti::Nmpc;
use super::settings::{NmpcError, NmpcSettings};

/// Footsteps given beforehand, each the support for `samples_per_step` samples in turn; after
/// the last one, the last stays the support (the robot stands on it).
#[derive(Debug, Clone, PartialEq)]
pub struct FootstepSequence {
    /// The supports, in order (sole centres on the ground).
    pub feet: Vec<Foot>,
    /// Samples per footstep: the step period over the sampling period.
    pub samples_per_step: usize,
}

impl FootstepSequence {
    /// A straight walk along x: footstep `j` at `x = step_length j`, alternately at
    /// `y = +step_width / 2` (first) and `-step_width / 2`, on the ground height `heights[j]`
    /// (the last height repeated when `heights` is shorter, 0 when it is empty).
    pub fn straight(
        count: usize,
        step_length_m: f64,
        step_width_m: f64,
        heights_m: &[f64],
        samples_per_step: usize,
    ) -> Self {
        let feet = (0..count)
            .map(|j| {
                let side = if j % 2 == 0 { 0.5 } else { -0.5 };
                let z = heights_m
                    .get(j)
                    .or(heights_m.last())
                    .copied()
                    .unwrap_or(0.0);
                Foot::new(step_length_m * j as f64, side * step_width_m, z)
            })
            .collect();
        Self {
            feet,
            samples_per_step,
        }
    }

    /// The stairs of 4.3 (module docs): `count` footsteps of 20 x 20 cm, one every 0.8 s.
    pub fn thesis_stairs(count: usize, settings: &NmpcSettings) -> Result<Self, NmpcError> {
        let samples = samples_per_step(0.8, settings.sampling_period_s)?;
        Ok(Self::straight(
            count,
            0.2,
            0.2,
            &THESIS_STAIR_HEIGHTS_M,
            samples,
        ))
    }

    /// The support of absolute sample `k`.
    pub fn support(&self, k: usize) -> Foot {
        let j = (k / self.samples_per_step.max(1)).min(self.feet.len().saturating_sub(1));
        self.feet[j]
    }

    /// The footstep index of sample `k` (the last one after the sequence).
    pub fn step_index(&self, k: usize) -> usize {
        (k / self.samples_per_step.max(1)).min(self.feet.len().saturating_sub(1))
    }

    /// Writes the supports of samples `k .. k + n` into `out` (cleared first).
    pub fn fill(&self, k: usize, n: usize, out: &mut Vec<Foot>) {
        out.clear();
        out.extend((k..k + n).map(|i| self.support(i)));
    }

    /// Samples covered by the footsteps.
    pub fn samples(&self) -> usize {
        self.feet.len() * self.samples_per_step
    }
}

/// The ground heights of the footsteps of [`FootstepSequence::thesis_stairs`], m: rises of 4,
/// 4 and 2 cm before the 3rd, 4th and 5th footsteps.
pub const THESIS_STAIR_HEIGHTS_M: [f64; 5] = [0.0, 0.0, 0.04, 0.08, 0.10];

/// `period / sampling` as a whole number of samples, or an error naming `sampling_period_s`.
pub fn samples_per_step(period_s: f64, sampling_s: f64) -> Result<usize, NmpcError> {
    let ratio = period_s / sampling_s;
    let rounded = ratio.round();
    if !(rounded >= 1.0 && (ratio - rounded).abs() < 1e-9) {
        return Err(NmpcError::InvalidSetting {
            key: "sampling_period_s",
            reason: "must divide the step period (0.8 s) into whole samples",
        });
    }
    Ok(rounded as usize)
}

/// The 3D point-mass plant: the same dynamics (4.30)-(4.32) as the model, integrated by one
/// classical RK4 step per plant period under the force held by the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMassPlant {
    model: PointMass,
    /// The current state.
    pub state: State,
}

impl PointMassPlant {
    /// A plant of `model` at `state`.
    pub fn new(model: PointMass, state: State) -> Self {
        Self { model, state }
    }

    /// Advances by `dt_s` under `forces` on `foot`; returns the acceleration at the start of the
    /// step (the force balance of the current state).
    pub fn advance(
        &mut self,
        forces: &Forces,
        foot: &Foot,
        dt_s: f64,
    ) -> Result<Vector3<f64>, NmpcError> {
        let acc = self.model.acceleration(&self.state, forces, foot)?;
        self.state = self.model.integrate(&self.state, forces, foot, dt_s, 1)?;
        if !self.state.iter().all(|v| v.is_finite()) {
            return Err(NmpcError::NonFinite {
                what: "plant state",
            });
        }
        Ok(acc)
    }
}

/// How the walk solves each sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solve {
    /// Real-time iterations: prepare at the predicted state, feedback at the measured one
    /// (`sqp_iterations` of the settings).
    RealTime,
    /// Gauss-Newton to convergence at every sample (the reference).
    Converged {
        /// Iteration cap.
        max_iterations: usize,
        /// Largest force step at convergence, N.
        tolerance_n: f64,
    },
}

/// One plant period of a walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkRow {
    /// Time, s.
    pub time_s: f64,
    /// The controller's sample.
    pub sample: usize,
    /// The footstep index of the support.
    pub step: usize,
    /// The plant's state at `time_s`.
    pub state: State,
    /// The CoM acceleration at `time_s` from the force balance.
    pub acceleration: Vector3<f64>,
    /// The corner forces held during this period.
    pub forces: Forces,
    /// Their sum, N.
    pub force_sum: f64,
    /// The CoP they imply (`None` when they sum to zero).
    pub cop: Option<Vector2<f64>>,
    /// The support foot.
    pub foot: Foot,
    /// QP iterations of the sample's solve (on its first row; 0 on the others).
    pub qp_iterations: u32,
}

/// Walks `sequence` from `initial` for `samples` samples, the plant integrated every `plant_dt_s`
/// (which must divide the sampling period). Every row is returned; a fall (the CoM below the
/// minimum height above its support) ends the walk with [`NmpcError::ComTooLow`].
pub fn walk(
    settings: &NmpcSettings,
    sequence: &FootstepSequence,
    initial: &State,
    samples: usize,
    plant_dt_s: f64,
    solve: Solve,
) -> Result<Vec<WalkRow>, NmpcError> {
    let mut nmpc = Nmpc::new(*settings)?;
    let substeps = (settings.sampling_period_s / plant_dt_s).round();
    if !(substeps >= 1.0 && (substeps * plant_dt_s - settings.sampling_period_s).abs() < 1e-9) {
        return Err(NmpcError::InvalidSetting {
            key: "plant_dt_s",
            reason: "must divide sampling_period_s",
        });
    }
    let substeps = substeps as usize;
    let n = settings.horizon;
    let mut plant = PointMassPlant::new(*nmpc.model(), *initial);
    let mut feet = Vec::with_capacity(n);
    let mut rows = Vec::with_capacity(samples * substeps);
    let mut predicted = *initial;
    for k in 0..samples {
        sequence.fill(k, n, &mut feet);
        let (forces, qp_iterations) = match solve {
            Solve::RealTime => {
                nmpc.prepare(&predicted, &feet)?;
                let report = nmpc.feedback(&plant.state)?;
                (report.forces, report.qp_iterations)
            }
            Solve::Converged {
                max_iterations,
                tolerance_n,
            } => {
                nmpc.solve_converged(&plant.state, &feet, max_iterations, tolerance_n)?;
                (nmpc.interval_forces(0), 0)
            }
        };
        let foot = feet[0];
        for j in 0..substeps {
            let state = plant.state;
            let acceleration = plant.advance(&forces, &foot, plant_dt_s)?;
            rows.push(WalkRow {
                time_s: (k * substeps + j) as f64 * plant_dt_s,
                sample: k,
                step: sequence.step_index(k),
                state,
                acceleration,
                forces,
                force_sum: forces.sum(),
                cop: nmpc.model().cop(&forces, &foot),
                foot,
                qp_iterations: if j == 0 { qp_iterations } else { 0 },
            });
        }
        predicted = nmpc.shift()?.unwrap_or(plant.state);
    }
    Ok(rows)
}

/// The initial state of the walks here: at rest, at the nominal leg length above the first
/// footstep's centre (the thesis does not give its start). A start at rest midway between the
/// feet cannot be caught: on the first support alone the CoM can only accelerate away from it
/// (4.32), so it would cross the second foot before it becomes the support.
pub fn initial_state(sequence: &FootstepSequence, settings: &NmpcSettings) -> State {
    let first = sequence
        .feet
        .first()
        .copied()
        .unwrap_or(Foot::new(0.0, 0.0, 0.0));
    State::new(
        first.center.x,
        first.center.y,
        first.center.z + settings.leg_length_m,
        0.0,
        0.0,
        0.0,
    )
}
