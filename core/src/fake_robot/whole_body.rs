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
//! reference needs on the ground is its planned CoP plus the gap; that one is checked against
//! the real soles.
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

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::controller::FootState;
use crate::geometry::Vec2;
use crate::multibody::{
    MultiBody, ReferenceFollower, WaistError, WaistIteration, WholeBodyReference,
};
use crate::robot::{Robot, RobotError, RobotFile};

use super::{FakeRobotSettings, PlantBody, TrackedReference};

/// The whole robot following the references, and the gap it adds to the LIPM's CoP.
#[derive(Debug, Clone)]
pub struct WholeBody {
    model: MultiBody,
    follower: ReferenceFollower,
    com_height_m: f64,
    gap_m: Vec2,
    last: Followed,
    /// The follower's fixed difference step, seconds.
    control_period_s: f64,
    /// Follows left whose gap is held because their differences span a push or a longer step.
    held: u8,
}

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
        let file = RobotFile::read(robot_file)?;
        let model = MultiBody::load(
            &file.urdf_path(),
            Some([&file.left_sole_link, &file.right_sole_link]),
        )?;
        let half_sitting =
            model
                .configuration(&file.half_sitting)
                .map_err(|e| RobotError::Invalid {
                    path: robot_file.to_path_buf(),
                    key: format!("half_sitting.{}", e.0),
                    reason: e.to_string(),
                })?;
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
            last: Followed::Realized(None),
            control_period_s: robot.timing.control_period_s,
            held: 0,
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
        let target = WholeBodyReference {
            com_m: Vector3::new(
                com_m.x,
                com_m.y,
                reference.com_z.map_or(self.com_height_m, |z| z.position_m),
            ),
            waist_yaw_rad: reference.trunk_yaw_rad,
            soles: [sole(&reference.left), sole(&reference.right)],
        };
        self.last = match self.follower.push(&self.model, &target) {
            Err(e) => Followed::Unrealizable(e),
            Ok(None) => Followed::Realized(None),
            Ok(Some(tick)) => {
                let gap = tick
                    .realized_cop_m
                    .zip(tick.point_mass_cop_m)
                    .map(|(r, p)| Vec2::new(r[0] - p[0], r[1] - p[1]));
                match gap {
                    Some(gap) if self.held == 0 => self.gap_m = gap,
                    _ => {}
                }
                Followed::Realized(gap)
            }
        };
        self.held = self.held.saturating_sub(1);
        self.last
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

    /// The joint positions of the last realized reference, radians, in the order of
    /// [`WholeBody::joint_names`].
    pub fn joint_positions_rad(&self) -> &[f64] {
        self.follower.latest_q_rad()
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
}

/// A sole frame on the ground (or lifted by the foot's height), turned by its yaw.
fn sole(foot: &FootState) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(
            foot.pose.position_m.x,
            foot.pose.position_m.y,
            foot.height_m,
        ),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), foot.pose.yaw_rad),
    )
}
