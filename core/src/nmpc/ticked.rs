//! The NMPC on the daemon's control tick: one real-time iteration per sample of `T`
//! (4.1, [`super::rti`]), the reference of every tick in between from the model.
//!
//! At the first tick of sample `k` ([`TickedNmpc::tick`]) the **feedback** inserts the newest
//! state (measured, or the plan's own) into the linearization prepared during sample `k - 1`
//! and solves its QP: the forces `u_0` and the support of sample `k` hold until the next
//! sample. Every tick, the reference is the state the model (4.30)-(4.33) reaches at the end
//! of the tick under `u_0` from the state fed back, integrated tick by tick (one RK4 step of a
//! tick), its CoP (4.34) and the feet of the [`Cadence`]. After the reference is published the
//! caller runs the **preparation** ([`TickedNmpc::prepare`]): the shift, the supports of
//! samples `k + 1 ..` fixed with the command in force then, and the linearization at the
//! predicted state. A sample whose preparation did not run (the first one, a failed one, a
//! sample an overrun skipped) is prepared at its feedback, from the state itself.
//!
//! Nothing here allocates after [`TickedNmpc::new`].

use nalgebra::{Vector2, Vector3};

use super::cadence::{Cadence, CadencePhase, StepReach};
use super::model::{Foot, Forces, State};
use super::rti::{FeedbackReport, Nmpc};
use super::settings::{NmpcError, NmpcSettings};
use super::walk::samples_per_step;
use crate::controller::{FootState, LipmState, PlannedStep, Reference};
use crate::gait::SupportPhase;
use crate::geometry::{Pose2, Vec2};
use crate::model::AxisState;
use crate::robot::Foot as Side;
use crate::swing::SwingTrajectory;
use crate::vertical::VerticalState;

/// The step period of the daemon's NMPC walk, s: the thesis' walk (4.3.1), a step every 0.8 s.
pub const STEP_PERIOD_S: f64 = 0.8;
/// Samples of double support before the first lift-off of a walk: the CoM has to reach the
/// first stance foot's side first (on the first support alone it could only accelerate away
/// from it, [`super::walk::initial_state`]).
pub const START_SAMPLES: u64 = 4;

/// Where the daemon's robot stands when its NMPC starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Standing {
    /// Left ankle projection, m.
    pub left_m: Vec2,
    /// Right ankle projection, m.
    pub right_m: Vec2,
    /// The CoM (x, y, z), at rest, m.
    pub com_m: Vector3<f64>,
}

/// What one tick's feedback did (`None` at the ticks between samples).
pub type TickFeedback = Option<FeedbackReport>;

/// The NMPC run on the control tick.
#[derive(Debug, Clone)]
pub struct TickedNmpc {
    nmpc: Nmpc,
    /// The footsteps as prepared (one sample ahead of `in_force` after a preparation).
    cadence: Cadence,
    /// The footsteps of the sample in force.
    in_force: Cadence,
    /// Samples per step ([`STEP_PERIOD_S`] over the sampling period).
    step_samples: u64,
    ticks_per_sample: u64,
    tick_s: f64,
    swing_height_m: f64,
    /// Where a swing foot may land ([`Cadence`]).
    reach: StepReach,
    /// The supports of the prepared horizon.
    feet: Vec<Foot>,
    /// The tick of sample 0 (the first tick run).
    origin_tick: Option<u64>,
    /// The sample whose feedback ran last.
    sample: Option<u64>,
    /// The command the next preparation fixes the supports with, m/s.
    command_m_s: Vector2<f64>,
    forces: Forces,
    support: Foot,
    /// The plan's state at `plan_tick`.
    plan: State,
    plan_tick: u64,
    swing: Option<SwingTrajectory>,
    /// A feedback ran and the next sample's preparation has not.
    prepare_due: bool,
    /// `cadence.sample()` is prepared in the NMPC.
    prepared: bool,
}

impl TickedNmpc {
    /// An NMPC standing at `standing` (the CoM at rest), ticking every `tick_s`, the swing
    /// foot lifting by `swing_height_m` and landing within `reach`. The sampling period must be
    /// a whole number of ticks.
    pub fn new(
        settings: NmpcSettings,
        standing: Standing,
        tick_s: f64,
        swing_height_m: f64,
        reach: StepReach,
    ) -> Result<Self, NmpcError> {
        let nmpc = Nmpc::new(settings)?;
        let ticks_per_sample =
            samples_per_step(settings.sampling_period_s, tick_s).map_err(|_| {
                NmpcError::InvalidSetting {
                    key: "sampling_period_s",
                    reason: "must be a whole number of control ticks",
                }
            })? as u64;
        let step_samples = samples_per_step(STEP_PERIOD_S, settings.sampling_period_s)? as u64;
        let cadence = standing_cadence(&settings, step_samples, &standing);
        let c = standing.com_m;
        let plan = State::new(c.x, c.y, c.z, 0.0, 0.0, 0.0);
        let support = cadence.support();
        Ok(Self {
            forces: nmpc.interval_forces(0),
            nmpc,
            in_force: cadence,
            cadence,
            step_samples,
            ticks_per_sample,
            tick_s,
            swing_height_m,
            reach,
            feet: Vec::with_capacity(settings.horizon),
            origin_tick: None,
            sample: None,
            command_m_s: Vector2::zeros(),
            support,
            plan,
            plan_tick: 0,
            swing: None,
            prepare_due: false,
            prepared: false,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NmpcSettings {
        self.nmpc.settings()
    }

    /// Starts again from rest at `standing` (after a fault): the footsteps standing there,
    /// the plan at rest, the forces back to the shared weight, no command; the next tick is
    /// the first of a new sample 0, prepared at its feedback. Allocates nothing.
    pub fn restart_standing(&mut self, standing: Standing) {
        let settings = *self.nmpc.settings();
        self.cadence = standing_cadence(&settings, self.step_samples, &standing);
        self.in_force = self.cadence;
        self.nmpc.restart();
        self.forces = self.nmpc.interval_forces(0);
        self.support = self.cadence.support();
        let c = standing.com_m;
        self.plan = State::new(c.x, c.y, c.z, 0.0, 0.0, 0.0);
        self.origin_tick = None;
        self.sample = None;
        self.command_m_s = Vector2::zeros();
        self.swing = None;
        self.prepare_due = false;
        self.prepared = false;
    }

    /// Sets the command `(v_x, v_y)` in force, m/s: the next preparation fixes the supports
    /// with it ([`Cadence`]).
    pub fn set_command(&mut self, command_m_s: Vector2<f64>) {
        self.command_m_s = command_m_s;
    }

    /// True while the robot stands (no step in force nor prepared).
    pub fn standing(&self) -> bool {
        matches!(self.in_force.phase(), CadencePhase::Standing)
            && matches!(self.cadence.phase(), CadencePhase::Standing)
    }

    /// The plan's CoM (x, y) at its last tick (the state fed back before the first tick).
    pub fn planned_com(&self) -> LipmState {
        self.lipm_state(&self.plan, &Vector3::zeros())
    }

    /// The corner forces `u_0` of the sample in force, N.
    pub fn forces_in_force(&self) -> Forces {
        self.forces
    }

    /// The support of the sample in force.
    pub fn support_in_force(&self) -> Foot {
        self.support
    }

    /// The plan's full state `(c, c')` at its last tick.
    pub fn planned_state(&self) -> &State {
        &self.plan
    }

    /// Runs tick `tick` (ticks increase): at the first tick of a sample, the feedback with
    /// `measured` (the plan's own state when `None`); then the plan to the end of the tick.
    /// Returns the reference at `tick + 1` and the feedback's report, if one ran.
    pub fn tick(
        &mut self,
        tick: u64,
        measured: Option<&State>,
    ) -> Result<(Reference, TickFeedback), NmpcError> {
        // The first tick (after `new` or a restart) is sample 0's, the plan at rest there.
        let origin = match self.origin_tick {
            Some(origin) => origin,
            None => {
                self.origin_tick = Some(tick);
                self.plan_tick = tick;
                tick
            }
        };
        let k = (tick - origin) / self.ticks_per_sample;
        let mut report = None;
        if self.sample != Some(k) {
            self.advance_plan(tick)?;
            let start = measured.copied().unwrap_or(self.plan);
            if !self.prepared || self.cadence.sample() != k {
                let n = self.settings().horizon;
                self.cadence.advance(k, self.command_m_s, &self.reach);
                self.cadence
                    .fill(n, self.command_m_s, &self.reach, &mut self.feet);
                self.nmpc.prepare(&start, &self.feet)?;
            }
            self.prepared = false;
            let feedback = self.nmpc.feedback(&start)?;
            self.forces = feedback.forces;
            self.support = self.feet[0];
            self.plan = start;
            self.plan_tick = tick;
            self.sample = Some(k);
            self.in_force = self.cadence;
            self.prepare_due = true;
            self.swing = self.swing_of(origin);
            report = Some(feedback);
        }
        self.advance_plan(tick + 1)?;
        Ok((self.reference(tick + 1)?, report))
    }

    /// The preparation of the next sample, after the reference of a feedback's tick was
    /// published (nothing at the other ticks).
    pub fn prepare(&mut self) -> Result<(), NmpcError> {
        if !std::mem::take(&mut self.prepare_due) {
            return Ok(());
        }
        let Some(predicted) = self.nmpc.shift()? else {
            return Ok(());
        };
        let (next, n) = (self.cadence.sample() + 1, self.settings().horizon);
        self.cadence.advance(next, self.command_m_s, &self.reach);
        self.cadence
            .fill(n, self.command_m_s, &self.reach, &mut self.feet);
        self.nmpc.prepare(&predicted, &self.feet)?;
        self.prepared = true;
        Ok(())
    }

    /// The footstep the swing foot of the sample in force lands on, if one swings.
    pub fn next_step(&self, tick: u64) -> Option<PlannedStep> {
        let CadencePhase::Single {
            support,
            land_sample,
            target,
            ..
        } = self.in_force.phase()
        else {
            return None;
        };
        let land_tick = self.tick_of_sample(land_sample);
        Some(PlannedStep {
            foot: support.other(),
            pose: Pose2::new(target.x, target.y, 0.0),
            touchdown_in_s: land_tick.saturating_sub(tick) as f64 * self.tick_s,
        })
    }

    fn tick_of_sample(&self, sample: u64) -> u64 {
        self.origin_tick.unwrap_or(0) + sample * self.ticks_per_sample
    }

    /// The swing of the sample in force: one that lifts at its sample, or the one in flight.
    fn swing_of(&self, origin: u64) -> Option<SwingTrajectory> {
        let CadencePhase::Single {
            support,
            lift_sample,
            land_sample,
            target,
            ..
        } = self.in_force.phase()
        else {
            return None;
        };
        if self
            .swing
            .is_some_and(|s| s.lift_tick == self.tick_of_sample(lift_sample))
        {
            return self.swing;
        }
        let from = self.in_force.foot(support.other());
        let per = self.ticks_per_sample;
        Some(SwingTrajectory::lift(
            origin + lift_sample * per,
            origin + land_sample * per,
            (from.x, from.y, 0.0),
            (target.x, target.y, 0.0),
            self.tick_s,
        ))
    }

    /// Integrates the plan under the forces in force up to `tick`, one tick per step.
    fn advance_plan(&mut self, tick: u64) -> Result<(), NmpcError> {
        let model = *self.nmpc.model();
        while self.plan_tick < tick {
            self.plan = model.integrate(&self.plan, &self.forces, &self.support, self.tick_s, 1)?;
            self.plan_tick += 1;
        }
        Ok(())
    }

    fn lipm_state(&self, s: &State, acc: &Vector3<f64>) -> LipmState {
        LipmState {
            x: AxisState::new(s[0], s[3], acc.x),
            y: AxisState::new(s[1], s[4], acc.y),
        }
    }

    /// The reference at `tick` (the plan's last tick).
    fn reference(&self, tick: u64) -> Result<Reference, NmpcError> {
        let model = self.nmpc.model();
        let s = &self.plan;
        let acc = model.acceleration(s, &self.forces, &self.support)?;
        let cop = model
            .cop(&self.forces, &self.support)
            .unwrap_or(self.support.center.xy());
        let foot = |side: Side| {
            let swinging = match self.in_force.phase() {
                CadencePhase::Single { support, .. } => support != side,
                _ => false,
            };
            match self.swing.filter(|_| swinging) {
                Some(swing) => {
                    let at = swing.sample(tick, self.tick_s, self.swing_height_m);
                    FootState {
                        pose: Pose2::new(at.position_m[0], at.position_m[1], 0.0),
                        height_m: at.position_m[2],
                        velocity_m_s: Vec2::new(at.velocity_m_s[0], at.velocity_m_s[1]),
                    }
                }
                None => {
                    let p = self.in_force.foot(side);
                    FootState {
                        pose: Pose2::new(p.x, p.y, 0.0),
                        height_m: 0.0,
                        velocity_m_s: Vec2::zeros(),
                    }
                }
            }
        };
        let phase = match self.in_force.phase() {
            CadencePhase::Standing => SupportPhase::Standing,
            CadencePhase::Starting {
                support,
                lift_sample,
            } => SupportPhase::Starting {
                support,
                lift_tick: self.tick_of_sample(lift_sample),
            },
            CadencePhase::Single {
                support,
                lift_sample,
                land_sample,
                ..
            } => SupportPhase::Single {
                support,
                lift_tick: self.tick_of_sample(lift_sample),
                land_tick: self.tick_of_sample(land_sample),
            },
        };
        Ok(Reference {
            com: self.lipm_state(s, &acc),
            com_z: VerticalState {
                position_m: s[2],
                velocity_m_s: s[5],
                acceleration_m_s2: acc.z,
                jerk_m_s3: 0.0,
            },
            jerk_m_s3: Vec2::zeros(),
            cop_m: Vec2::new(cop.x, cop.y),
            mean_velocity_m_s: Vec2::new(s[3], s[4]),
            left: foot(Side::Left),
            right: foot(Side::Right),
            trunk_yaw_rad: 0.0,
            trunk_rate_rad_s: 0.0,
            phase,
        })
    }
}

/// The footsteps of a robot standing at `standing`.
fn standing_cadence(settings: &NmpcSettings, step_samples: u64, standing: &Standing) -> Cadence {
    Cadence::standing(
        standing.left_m,
        standing.right_m,
        step_samples,
        START_SAMPLES,
        settings.sampling_period_s,
        settings.foot_length_m,
        settings.foot_width_m,
    )
}
