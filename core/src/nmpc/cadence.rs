//! The footsteps of the daemon's NMPC, from the velocity command by a fixed rule (the NMPC of
//! chapter 4 takes its footsteps as given, 4.3; it does not choose them as the LMPC does).
//!
//! The rule, per sample of `T` ([`super::NmpcSettings::sampling_period_s`]):
//! - **standing** (both feet side by side): the support is one rectangle around both soles
//!   ([`Foot::rectangle`]). A walking command (`|v| > 0`) starts a walk: `start_samples` more
//!   samples in double support, then the first single support, on the left foot unless the
//!   command goes left (`v_y > 0`);
//! - **single support** of `step_samples` samples on the stance foot: the swing foot lands,
//!   at the end, `v_x T_s` ahead of the stance foot (`T_s` the step period) and
//!   `feet_distance + max(0, ±v_y) 2 T_s` beside it (the outward step takes the lateral motion
//!   of two steps, the inward one returns to the feet distance: the soles never cross), projected
//!   onto the robot's kinematic step polygon (2.62) of the stance foot. The landing is fixed
//!   when the single support starts, with the command in force then;
//! - a step that starts under a zero command is the **closing** step: the swing foot lands
//!   beside the stance foot (the feet distance apart, projected as above), after which the
//!   robot stands.
//!
//! The walk is along the world x axis (the yaw rate `w_z` of the command is not used: the
//! point mass has no orientation) on flat ground (every support at height 0).

use nalgebra::{Vector2, Vector3};

use super::model::Foot;
use crate::geometry::{ConvexPolygon, Vec2};
use crate::robot::Foot as Side;

/// The kinematic step polygons (2.62): where the swing foot may land relative to a left
/// support (`[0]`) and a right support (`[1]`), in the support foot's frame.
pub type StepReach = [ConvexPolygon; 2];

/// Where the walk is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CadencePhase {
    /// Both feet down side by side, no step planned.
    Standing,
    /// Both feet down after a walking command; `support` carries the robot from sample
    /// `lift_sample`, when the other foot lifts.
    Starting {
        /// The first stance foot.
        support: Side,
        /// Sample at which the other foot lifts.
        lift_sample: u64,
    },
    /// Single support on `support` from `lift_sample`; the other foot lands on `target` at
    /// `land_sample`.
    Single {
        /// The stance foot.
        support: Side,
        /// Lift-off sample of the swing foot.
        lift_sample: u64,
        /// Touchdown sample.
        land_sample: u64,
        /// Landing position (x, y, ground height), m.
        target: Vector3<f64>,
        /// True for the closing step (the robot stands after it).
        closing: bool,
    },
}

/// The footstep rule and where the feet are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cadence {
    /// Left and right ankle projections (x, y, ground height), m.
    feet: [Vector3<f64>; 2],
    /// Samples of a single support.
    step_samples: u64,
    /// Samples of double support before the first lift-off.
    start_samples: u64,
    /// The sampling period `T`, s.
    sample_s: f64,
    /// Lateral distance between the ankles when standing, m.
    feet_distance_m: f64,
    /// Half length and half width of one sole's contact rectangle, m.
    sole_half_m: Vector2<f64>,
    phase: CadencePhase,
    /// The sample the phase is at.
    sample: u64,
}

/// A command below this speed is no walking command, m/s.
pub const WALKING_SPEED_M_S: f64 = 1e-3;

impl Cadence {
    /// Standing at sample 0 on `left` and `right` (ankle projections, m), walking with steps of
    /// `step_samples` samples of `sample_s` after `start_samples` of double support; the contact
    /// rectangle of a sole is `sole_length_m` x `sole_width_m`.
    pub fn standing(
        left: Vector2<f64>,
        right: Vector2<f64>,
        step_samples: u64,
        start_samples: u64,
        sample_s: f64,
        sole_length_m: f64,
        sole_width_m: f64,
    ) -> Self {
        Self {
            feet: [left.push(0.0), right.push(0.0)],
            step_samples: step_samples.max(1),
            start_samples,
            sample_s,
            feet_distance_m: (left.y - right.y).abs(),
            sole_half_m: Vector2::new(0.5 * sole_length_m, 0.5 * sole_width_m),
            phase: CadencePhase::Standing,
            sample: 0,
        }
    }

    /// The phase at the current sample.
    pub fn phase(&self) -> CadencePhase {
        self.phase
    }

    /// The current sample.
    pub fn sample(&self) -> u64 {
        self.sample
    }

    /// The ankle projection of `side` (the swing foot: where it lifted), m.
    pub fn foot(&self, side: Side) -> Vector3<f64> {
        self.feet[side.index()]
    }

    /// The step period `T_s`, s.
    pub fn step_s(&self) -> f64 {
        self.step_samples as f64 * self.sample_s
    }

    /// Moves to sample `k` (> the current one; samples in between are passed one by one) with
    /// the command `(v_x, v_y)` in force, m/s, the landings within `reach`.
    pub fn advance(&mut self, k: u64, command_m_s: Vector2<f64>, reach: &StepReach) {
        while self.sample < k {
            self.sample += 1;
            self.step_to(self.sample, command_m_s, reach);
        }
    }

    fn step_to(&mut self, k: u64, command: Vector2<f64>, reach: &StepReach) {
        let walking = command.norm() > WALKING_SPEED_M_S;
        self.phase = match self.phase {
            CadencePhase::Standing if walking => CadencePhase::Starting {
                support: if command.y > 0.0 {
                    Side::Right
                } else {
                    Side::Left
                },
                lift_sample: k + self.start_samples,
            },
            CadencePhase::Standing => CadencePhase::Standing,
            CadencePhase::Starting {
                support,
                lift_sample,
            } if k >= lift_sample => self.lift(support, k, command, reach),
            starting @ CadencePhase::Starting { .. } => starting,
            CadencePhase::Single {
                support,
                land_sample,
                target,
                closing,
                ..
            } if k >= land_sample => {
                let landed = support.other();
                self.feet[landed.index()] = target;
                if closing {
                    CadencePhase::Standing
                } else {
                    self.lift(landed, k, command, reach)
                }
            }
            single @ CadencePhase::Single { .. } => single,
        };
    }

    /// The single support on `support` starting at `k`, its landing by the rule.
    fn lift(
        &self,
        support: Side,
        k: u64,
        command: Vector2<f64>,
        reach: &StepReach,
    ) -> CadencePhase {
        let walking = command.norm() > WALKING_SPEED_M_S;
        let stance = self.feet[support.index()];
        let swing = support.other();
        let side = swing.side_sign();
        let t = self.step_s();
        let (dx, dy) = if walking {
            let outward = (side * command.y).max(0.0) * 2.0 * t;
            (command.x * t, side * (self.feet_distance_m + outward))
        } else {
            (0.0, side * self.feet_distance_m)
        };
        let d = reach[support.index()].closest_point(Vec2::new(dx, dy));
        CadencePhase::Single {
            support,
            lift_sample: k,
            land_sample: k + self.step_samples,
            target: Vector3::new(stance.x + d.x, stance.y + d.y, stance.z),
            closing: !walking,
        }
    }

    /// The NMPC's support at the current sample: the stance sole, or in double support the
    /// rectangle around both soles (side by side).
    pub fn support(&self) -> Foot {
        match self.phase {
            CadencePhase::Single { support, .. } => {
                let c = self.feet[support.index()];
                Foot::rectangle(c.x, c.y, c.z, self.sole_half_m)
            }
            CadencePhase::Standing | CadencePhase::Starting { .. } => {
                let [l, r] = self.feet;
                let centre = 0.5 * (l + r);
                let half = Vector2::new(
                    self.sole_half_m.x + 0.5 * (l.x - r.x).abs(),
                    self.sole_half_m.y + 0.5 * (l.y - r.y).abs(),
                );
                Foot::rectangle(centre.x, centre.y, centre.z, half)
            }
        }
    }

    /// Writes into `out` (cleared first) the supports of the `n` samples from the current one,
    /// the later ones under `command_m_s` held.
    pub fn fill(
        &self,
        n: usize,
        command_m_s: Vector2<f64>,
        reach: &StepReach,
        out: &mut Vec<Foot>,
    ) {
        out.clear();
        let mut ahead = *self;
        for i in 0..n {
            if i > 0 {
                ahead.advance(self.sample + i as u64, command_m_s, reach);
            }
            out.push(ahead.support());
        }
    }
}
