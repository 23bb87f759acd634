//! The fake robot's multi-body layer (issue 15, item 3): the whole HRP-2 of the URDF follows
//! each reference, and the CoP its motion needs beyond the LIPM's is what acts on the plant.
//!
//! Each tick the legs realize the plant's true CoM (at the LIPM height), the trunk yaw and the
//! soles of the reference by the waist iteration and the leg IK, arms and chest held in
//! half-sitting ([`ReferenceFollower`]). Inverse dynamics of that motion gives two CoPs: the
//! *realized* one, from every link's mass, acceleration and angular momentum rate
//! ([`MultiBody::realized_cop_m`]), and the *point-mass* one, of the whole-body CoM alone
//! ([`MultiBody::point_mass_cop_m`]). Their difference, the **multi-body gap**
//! `delta = z_realized - z_point_mass`, is what the legs add (thesis App. C, 3.7): the
//! whole-body CoM obeys `c'' = omega^2 (c - (p - delta))` where `p` is the CoP the ground
//! exerts. So the plant's pendulum is driven by the ground CoP minus the gap, and the CoP the
//! reference needs on the ground is its planned CoP plus what the legs add beyond the planner's
//! model, the *model gap*: the gap itself for a point-mass plan, and, for a three-mass plan
//! (whose CoP already holds the model's leg term, [`crate::three_mass`]), the realized CoP minus
//! the three-mass model's CoP of the same motion ([`CopSample::predicted_cop_m`]). That one is
//! checked against the real soles. The planner's model is taken from the robot given to
//! [`WholeBody::new`] (in `walkgen sim`, the LMPC's).
//!
//! The follower differentiates positions by central differences, so the gap describes the
//! tick before; the plant applies it one tick (5 ms) late. A push is an impulse the ground
//! does not exert: the difference across it is no contact CoP, so the gap is held over the
//! two ticks whose differences span the push ([`WholeBody::pushed`]); so it is after a step
//! longer than the control period (a tick the tracker skipped), whose differences are not the
//! fixed-step ones the follower takes, and after a reference held for a period
//! ([`WholeBody::reference_held`]), whose soles stop and then jump. A reference the legs cannot reach,
//! or that needs a joint beyond its URDF limits, is *unrealizable*: counted, and the last gap
//! held.

use std::path::Path;

use nalgebra::Vector3;

use crate::geometry::Vec2;
use crate::identify::CopSample;
use crate::multibody::{
    MultiBody, ReferenceFollower, WaistError, WaistIteration, WholeBodyReference,
};
use crate::robot::{Foot, Robot, RobotError, RobotFile};
use crate::three_mass::CopModel;

use super::{FakeRobotSettings, PlantBody, ToeFlexion, TrackedReference};

/// The whole robot following the references, and the gap it adds to the LIPM's CoP.
#[derive(Debug, Clone)]
pub struct WholeBody {
    model: MultiBody,
    follower: ReferenceFollower,
    com_height_m: f64,
    gap_m: Vec2,
    /// The CoP model the references were planned with, and the realized CoP minus its
    /// prediction for the last sample (the gap for a point mass).
    cop_model: CopModel,
    model_gap_m: Vec2,
    last: Followed,
    /// The follower's fixed difference step, seconds.
    control_period_s: f64,
    /// Follows left whose gap is held because their differences span a push or a longer step.
    held: u8,
    /// The last follow's sample for the mass identification ([`crate::identify`]).
    sample: Option<CopSample>,
    /// A sole of the reference was lifted: `[previous follow, last follow]` (the sample
    /// describes the tick before the last follow).
    swinging: [bool; 2],
    /// The toe angles of a robot with toes (robot file `[toes]`), from each reference's CoP.
    toes: Option<ToeFlexion>,
}

/// A sole higher than this above the ground swings, metres.
const SWING_HEIGHT_M: f64 = 1e-4;

/// What following one reference gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Followed {
    /// The legs realize it; the gap (realized minus point-mass CoP) of the tick before, metres
    /// (`None` for the first two references, before the differences have three ticks).
    Realized(Option<Vec2>),
    /// The legs cannot: why.
    Unrealizable(WaistError),
}

impl WholeBody {
    /// The multi-body robot of the robot file at `robot_file` (its URDF, sole links and
    /// half-sitting posture), following at `robot`'s control period with the CoM at its LIPM
    /// height.
    pub fn load(robot_file: &Path, robot: &Robot) -> Result<WholeBody, RobotError> {
        let (model, half_sitting) = MultiBody::of_robot_file(&RobotFile::read(robot_file)?)?;
        Ok(WholeBody::new(model, &half_sitting, robot))
    }

    /// The body `settings` ask for: `Some` (loaded from `robot_file`) for
    /// [`PlantBody::MultiBody`], `None` for the point mass.
    pub fn for_settings(
        settings: &FakeRobotSettings,
        robot_file: &Path,
        robot: &Robot,
    ) -> Result<Option<WholeBody>, RobotError> {
        match settings.body {
            PlantBody::Lipm => Ok(None),
            PlantBody::MultiBody => WholeBody::load(robot_file, robot).map(Some),
        }
    }

    /// `model` starting from the configuration `half_sitting_rad` (arms and chest held there).
    pub fn new(model: MultiBody, half_sitting_rad: &[f64], robot: &Robot) -> WholeBody {
        let follower = ReferenceFollower::new(
            &model,
            half_sitting_rad,
            robot.timing.control_period_s,
            WaistIteration::default(),
        );
        WholeBody {
            model,
            follower,
            com_height_m: robot.com_height_m,
            gap_m: Vec2::zeros(),
            cop_model: robot.model,
            model_gap_m: Vec2::zeros(),
            last: Followed::Realized(None),
            control_period_s: robot.timing.control_period_s,
            held: 0,
            sample: None,
            swinging: [false; 2],
            toes: ToeFlexion::of_robot(robot),
        }
    }

    /// Realizes the CoM at `com_m` (horizontal, world frame) with the trunk and the soles of
    /// `reference`, `since_previous_s` after the previous follow; allocation-free. On success the gap is
    /// updated; an unrealizable reference keeps the last one. The differences assume one
    /// control period between follows: after a longer (or shorter) step, a tick the tracker
    /// skipped, the gap is held over the two follows whose differences span it, as after a push.
    pub fn follow(
        &mut self,
        com_m: Vec2,
        reference: &TrackedReference,
        since_previous_s: f64,
    ) -> Followed {
        if (since_previous_s - self.control_period_s).abs() > 1e-6 * self.control_period_s {
            self.held = self.held.max(2);
        }
        self.sample = None;
        self.swinging[0] = self.swinging[1];
        self.swinging[1] =
            reference.left.height_m > SWING_HEIGHT_M || reference.right.height_m > SWING_HEIGHT_M;
        let target = WholeBodyReference {
            com_m: Vector3::new(
                com_m.x,
                com_m.y,
                reference.com_z.map_or(self.com_height_m, |z| z.position_m),
            ),
            waist_yaw_rad: reference.trunk_yaw_rad,
            soles: [reference.left.sole_frame(), reference.right.sole_frame()],
            toe_rad: self.toes.as_mut().map_or([0.0; 2], |t| t.push(reference)),
            in_contact: reference.support.in_contact(),
        };
        self.last = match self.follower.push(&self.model, &target) {
            Err(e) => Followed::Unrealizable(e),
            Ok(None) => Followed::Realized(None),
            Ok(Some(tick)) => {
                let cops = tick.realized_cop_m.zip(tick.point_mass_cop_m);
                let gap = cops.map(|(r, p)| Vec2::new(r[0] - p[0], r[1] - p[1]));
                if let (Some((realized, point_mass)), 0) = (cops, self.held) {
                    self.gap_m = gap.unwrap_or(self.gap_m);
                    let sample = self.cop_sample_of(realized, point_mass);
                    self.model_gap_m = sample.realized_cop_m
                        - sample.predicted_cop_m(&self.cop_model, self.com_height_m);
                    self.sample = Some(sample);
                }
                Followed::Realized(gap)
            }
        };
        self.held = self.held.saturating_sub(1);
        self.last
    }

    /// The sample of the last differentiated tick ([`crate::identify`]): its realized and
    /// point-mass CoPs and the CoM and sole accelerations the follower computed. `None` when
    /// the last follow realized nothing, or its gap was held (a push, a skipped tick, a held
    /// reference: differences that are no contact CoP).
    pub fn cop_sample(&self) -> Option<CopSample> {
        self.sample
    }

    /// The identification sample of the follower's last differentiated tick.
    fn cop_sample_of(&self, realized: [f64; 2], point_mass: [f64; 2]) -> CopSample {
        let state = &self.follower.state;
        let com = self.model.com_acceleration_m_s2(state);
        let sole = |foot| {
            self.model
                .leg(foot)
                .map(|leg| state.links[leg.sole_link].origin_acceleration_m_s2)
                .map_or(Vec2::zeros(), |a| Vec2::new(a.x, a.y))
        };
        CopSample {
            realized_cop_m: Vec2::new(realized[0], realized[1]),
            point_mass_cop_m: Vec2::new(point_mass[0], point_mass[1]),
            com_acceleration_m_s2: Vec2::new(com.x, com.y),
            feet_acceleration_m_s2: [sole(Foot::Left), sole(Foot::Right)],
            swinging: self.swinging[0],
        }
    }

    /// The CoM was pushed before the next [`WholeBody::follow`]: the gap is held over the next
    /// two follows (the second one's central differences span the push).
    pub fn pushed(&mut self) {
        self.held = self.held.max(2);
    }

    /// The next follow is not given the reference one period after the previous one: the same
    /// again (a tracker holds the last one when none came in time) or a later one (one was
    /// missed). The soles stop for a period, or jump two, so the gap is held over the three
    /// follows whose differences see it.
    pub fn reference_held(&mut self) {
        self.held = self.held.max(3);
    }

    /// What the last [`WholeBody::follow`] gave.
    pub fn last_followed(&self) -> Followed {
        self.last
    }

    /// The gap in force: realized minus point-mass CoP of the last realized tick, metres.
    pub fn gap_m(&self) -> Vec2 {
        self.gap_m
    }

    /// The model gap in force: the realized CoP minus the planner's model's CoP of the same
    /// motion, of the last realized tick, metres (module documentation; equal to
    /// [`WholeBody::gap_m`] for a point-mass planner).
    pub fn model_gap_m(&self) -> Vec2 {
        self.model_gap_m
    }

    /// Whether each heel `[left, right]` of the last follow is lifted about its toe (never
    /// without toes): the foot then stands on its toe plate alone.
    pub fn heels_lifted(&self) -> [bool; 2] {
        self.toes
            .as_ref()
            .map_or([false; 2], ToeFlexion::heels_lifted)
    }

    /// The joint positions of the last realized reference, radians, in the order of
    /// [`WholeBody::joint_names`].
    pub fn joint_positions_rad(&self) -> &[f64] {
        self.follower.latest_q_rad()
    }

    /// The indices, in [`WholeBody::joint_names`], of the feet's toe joints (none without
    /// toes).
    pub fn toe_joints(&self) -> Vec<usize> {
        [Foot::Left, Foot::Right]
            .into_iter()
            .filter_map(|foot| self.model.leg(foot)?.toe.map(|toe| toe.q_index))
            .collect()
    }

    /// The movable joints' names (the URDF's order).
    pub fn joint_names(&self) -> &[String] {
        self.model.joint_names()
    }

    /// The joint torques of the last differentiated tick (the one before the last realized
    /// reference), N m, in joint order.
    pub fn joint_torques_n_m(&self) -> &[f64] {
        &self.follower.torques_n_m
    }

    /// The joint velocities of the same tick as [`WholeBody::joint_torques_n_m`], rad/s.
    pub fn joint_velocities_rad_s(&self) -> &[f64] {
        self.follower.velocities_rad_s()
    }
}
