//! Footstep plans: the command of Section 2.1.2 (steering the CoM above predefined step
//! positions, the scheme of Wieber 2006) beside the velocity command of (2.26). A plan is a
//! short sequence of footholds, alternating feet, in time order, one per step of the gait
//! (its durations are the gait's). [`PlanLimits::check`] decides whether the robot can walk
//! it: each foothold inside the kinematic step polygon (2.62) of the foothold before it (the
//! foot that carries the robot while it swings), on its own side of it, and within the yaw
//! limits between the feet. Those limits are the collision-free angles at the step polygon's
//! inner edge (`SoleGeometry::collision_free_angles`) unless the robot file narrows them, so a
//! plan that passes never makes two soles intersect.
//!
//! The controller takes a checked plan as fixed footsteps ([`crate::controller`]); the
//! footsteps the plan does not cover stay decision variables of the QP.

use crate::geometry::{ConvexPolygon, Pose2};
use crate::robot::{FeetAngleLimits, Foot, Robot};

/// Most footholds a plan holds.
pub const MAX_FOOTHOLDS: usize = 32;

/// A foothold is inside a step polygon up to this distance outside it, metres (a plan
/// computed in another frame and transformed into the world carries rounding).
pub const FOOTHOLD_TOLERANCE_M: f64 = 1e-9;

/// One planned footstep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Foothold {
    /// The foot that lands.
    pub foot: Foot,
    /// Where: the ground projection of its ankle and its yaw.
    pub pose: Pose2,
}

/// What the robot does once the last foothold of a plan has landed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanEnd {
    /// Stand on the last two footholds (the last one is the final step of a stop).
    Stop,
    /// Go on under the velocity command, footsteps free again.
    Continue,
}

/// The frame a plan's footholds are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanFrame {
    /// The world frame of the references.
    World,
    /// The frame of the foot that carries the robot while the first foothold's foot swings,
    /// where it stands (or, still in the air, will land) when the plan is taken.
    Support,
}

/// A footstep plan of at most [`MAX_FOOTHOLDS`] footholds, stored inline (no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootstepPlan {
    footholds: [Foothold; MAX_FOOTHOLDS],
    len: usize,
    /// What happens after the last foothold.
    pub end: PlanEnd,
}

/// Why a plan was refused. The index names the first foothold at fault, counted from 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanRejection {
    /// No foothold.
    Empty,
    /// More than [`MAX_FOOTHOLDS`] footholds.
    TooMany {
        /// How many were given.
        count: usize,
    },
    /// A coordinate or yaw is NaN or infinite.
    NonFinite {
        /// The foothold.
        index: usize,
    },
    /// The first foothold is not for the foot that swings next.
    WrongFirstFoot {
        /// The foot that swings next.
        expected: Foot,
    },
    /// Two consecutive footholds are for the same foot.
    NotAlternating {
        /// The second of them.
        index: usize,
    },
    /// A foothold is on the wrong side of the foot before it (a left foot to the right of the
    /// right one, or the reverse): the legs would cross.
    CrossingFeet {
        /// The foothold.
        index: usize,
    },
    /// A foothold is outside the kinematic step polygon of the foot before it (2.62).
    OutsideStepPolygon {
        /// The foothold.
        index: usize,
        /// How far outside, metres.
        outside_m: f64,
    },
    /// The yaw between a foothold and the foot before it is beyond the feet-angle limits
    /// (toes together: the soles could collide; apart: the hips).
    FeetAngle {
        /// The foothold.
        index: usize,
        /// Its yaw minus the yaw of the foot before it, radians.
        relative_yaw_rad: f64,
    },
    /// The plan starts at a footstep that has landed or lifted off.
    InThePast {
        /// The footstep number the plan starts at.
        first_step: u64,
        /// The first footstep number a plan can still start at.
        next_free: u64,
    },
    /// The LMPC cannot walk the plan from the state it was taken in: its first QP had no
    /// solution (the CoM cannot be brought over the footholds in time).
    Unwalkable,
    /// The plan starts later than the next footstep that has not lifted off: a plan must
    /// start there.
    Ahead {
        /// The footstep number the plan starts at.
        first_step: u64,
        /// The footstep number it must start at.
        next_free: u64,
    },
}

impl std::fmt::Display for PlanRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Self::Empty => write!(f, "the plan has no foothold"),
            Self::TooMany { count } => {
                write!(f, "{count} footholds, at most {MAX_FOOTHOLDS}")
            }
            Self::NonFinite { index } => write!(f, "foothold {index} is not finite"),
            Self::WrongFirstFoot { expected } => {
                write!(f, "the first foothold must be for the {expected:?} foot")
            }
            Self::NotAlternating { index } => {
                write!(f, "foothold {index} is for the same foot as the one before")
            }
            Self::CrossingFeet { index } => {
                write!(f, "foothold {index} crosses the foot before it")
            }
            Self::OutsideStepPolygon { index, outside_m } => write!(
                f,
                "foothold {index} is {outside_m:.4} m outside the step polygon of the foot before it"
            ),
            Self::FeetAngle {
                index,
                relative_yaw_rad,
            } => write!(
                f,
                "foothold {index} is turned {:.2} deg from the foot before it, beyond the feet-angle limits",
                relative_yaw_rad.to_degrees()
            ),
            Self::InThePast {
                first_step,
                next_free,
            } => write!(
                f,
                "the plan starts at footstep {first_step}, but the first that can still change is {next_free}"
            ),
            Self::Unwalkable => write!(
                f,
                "the LMPC cannot walk the plan from the state it was taken in (its first QP is infeasible)"
            ),
            Self::Ahead {
                first_step,
                next_free,
            } => write!(
                f,
                "the plan starts at footstep {first_step}, after the next one that can change ({next_free})"
            ),
        }
    }
}

impl std::error::Error for PlanRejection {}

impl FootstepPlan {
    /// An empty plan ending with `end`.
    pub fn new(end: PlanEnd) -> Self {
        Self {
            footholds: [Foothold {
                foot: Foot::Left,
                pose: Pose2::new(0.0, 0.0, 0.0),
            }; MAX_FOOTHOLDS],
            len: 0,
            end,
        }
    }

    /// A plan of `footholds` ending with `end`.
    pub fn from_footholds(footholds: &[Foothold], end: PlanEnd) -> Result<Self, PlanRejection> {
        let mut plan = Self::new(end);
        for f in footholds {
            plan.push(*f)?;
        }
        Ok(plan)
    }

    /// Appends a foothold.
    pub fn push(&mut self, foothold: Foothold) -> Result<(), PlanRejection> {
        if self.len == MAX_FOOTHOLDS {
            return Err(PlanRejection::TooMany {
                count: self.len + 1,
            });
        }
        self.footholds[self.len] = foothold;
        self.len += 1;
        Ok(())
    }

    /// The footholds, in time order.
    pub fn footholds(&self) -> &[Foothold] {
        &self.footholds[..self.len]
    }

    /// The same plan with every foothold given in `frame` placed in the world frame.
    pub fn placed_in(&self, frame: &Pose2) -> Self {
        let mut plan = *self;
        for f in &mut plan.footholds[..plan.len] {
            f.pose = Pose2 {
                position_m: frame.to_world(f.pose.position_m),
                yaw_rad: frame.yaw_rad + f.pose.yaw_rad,
            };
        }
        plan
    }
}

/// The geometry a plan is checked against: the step polygons and the feet-angle limits.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanLimits {
    /// The kinematic polygon of the next foot in the frame of each support foot (left,
    /// right).
    step_polygons: [ConvexPolygon; 2],
    feet_angle: FeetAngleLimits,
}

impl PlanLimits {
    /// The limits of `robot`.
    pub fn of(robot: &Robot) -> Self {
        Self {
            step_polygons: [
                robot.step_polygon(Foot::Left),
                robot.step_polygon(Foot::Right),
            ],
            feet_angle: robot.feet_angle(),
        }
    }

    /// The kinematic polygon of the next foot in the frame of the `support` foot.
    pub fn step_polygon(&self, support: Foot) -> &ConvexPolygon {
        &self.step_polygons[support.index()]
    }

    /// Checks `plan` (world frame) as walked from `support`, the foot that carries the robot
    /// while the first foothold swings, standing at `support_pose`; `first_foot` is the foot
    /// that must swing first (`None` when either may, from standing).
    pub fn check(
        &self,
        plan: &FootstepPlan,
        (support, support_pose): (Foot, Pose2),
        first_foot: Option<Foot>,
    ) -> Result<(), PlanRejection> {
        let footholds = plan.footholds();
        let Some(first) = footholds.first() else {
            return Err(PlanRejection::Empty);
        };
        if let Some(index) = footholds.iter().position(|f| !finite(&f.pose)) {
            return Err(PlanRejection::NonFinite { index });
        }
        if let Some(expected) = first_foot.filter(|e| *e != first.foot) {
            return Err(PlanRejection::WrongFirstFoot { expected });
        }
        if first.foot == support {
            return Err(PlanRejection::WrongFirstFoot {
                expected: support.other(),
            });
        }
        let mut previous = Foothold {
            foot: support,
            pose: support_pose,
        };
        for (index, f) in footholds.iter().enumerate() {
            self.check_step(index, &previous, f)?;
            previous = *f;
        }
        Ok(())
    }

    /// One foothold `f` (number `index`) after `previous`.
    pub(crate) fn check_step(
        &self,
        index: usize,
        previous: &Foothold,
        f: &Foothold,
    ) -> Result<(), PlanRejection> {
        if f.foot == previous.foot {
            return Err(PlanRejection::NotAlternating { index });
        }
        let local = previous.pose.to_local(f.pose.position_m);
        // The landing foot's side of the support foot: left is +y.
        if f.foot.side_sign() * local.y <= 0.0 {
            return Err(PlanRejection::CrossingFeet { index });
        }
        let inside = self.step_polygon(previous.foot).signed_distance(local);
        if inside < -FOOTHOLD_TOLERANCE_M {
            return Err(PlanRejection::OutsideStepPolygon {
                index,
                outside_m: -inside,
            });
        }
        let relative_yaw_rad = wrap_rad(f.pose.yaw_rad - previous.pose.yaw_rad);
        if self.feet_angle.margin_rad(f.foot, relative_yaw_rad) < -1e-9 {
            return Err(PlanRejection::FeetAngle {
                index,
                relative_yaw_rad,
            });
        }
        Ok(())
    }
}

fn finite(p: &Pose2) -> bool {
    p.position_m.x.is_finite() && p.position_m.y.is_finite() && p.yaw_rad.is_finite()
}

/// `angle_rad` wrapped into `(-pi, pi]`.
pub fn wrap_rad(angle_rad: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let a = (angle_rad + PI).rem_euclid(TAU) - PI;
    if a <= -PI { a + TAU } else { a }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec2;
    use crate::robot::Robot;

    fn robot() -> Robot {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/hrp2.toml");
        Robot::load(std::path::Path::new(path)).expect("robot")
    }

    fn step(foot: Foot, x: f64, y: f64, yaw: f64) -> Foothold {
        Foothold {
            foot,
            pose: Pose2::new(x, y, yaw),
        }
    }

    fn walk(footholds: &[Foothold]) -> FootstepPlan {
        FootstepPlan::from_footholds(footholds, PlanEnd::Stop).unwrap()
    }

    const RIGHT_SUPPORT: (Foot, Pose2) = (
        Foot::Right,
        Pose2 {
            position_m: Vec2::new(0.0, -0.1),
            yaw_rad: 0.0,
        },
    );

    #[test]
    fn a_straight_plan_passes_and_each_fault_is_named() {
        let limits = PlanLimits::of(&robot());
        let good = walk(&[
            step(Foot::Left, 0.1, 0.1, 0.0),
            step(Foot::Right, 0.2, -0.1, 0.0),
            step(Foot::Left, 0.2, 0.1, 0.0),
        ]);
        assert_eq!(limits.check(&good, RIGHT_SUPPORT, None), Ok(()));
        let cases = [
            (
                walk(&[step(Foot::Left, f64::NAN, 0.1, 0.0)]),
                PlanRejection::NonFinite { index: 0 },
            ),
            (
                walk(&[step(Foot::Right, 0.1, -0.3, 0.0)]),
                PlanRejection::WrongFirstFoot {
                    expected: Foot::Left,
                },
            ),
            (
                walk(&[
                    step(Foot::Left, 0.1, 0.1, 0.0),
                    step(Foot::Left, 0.2, 0.1, 0.0),
                ]),
                PlanRejection::NotAlternating { index: 1 },
            ),
            (
                walk(&[
                    step(Foot::Left, 0.1, 0.1, 0.0),
                    step(Foot::Right, 0.2, 0.15, 0.0),
                ]),
                PlanRejection::CrossingFeet { index: 1 },
            ),
            (
                walk(&[step(Foot::Left, 1.0, 0.1, 0.0)]),
                PlanRejection::OutsideStepPolygon {
                    index: 0,
                    outside_m: 0.0,
                },
            ),
            (
                walk(&[step(Foot::Left, 0.1, 0.1, -0.8)]),
                PlanRejection::FeetAngle {
                    index: 0,
                    relative_yaw_rad: -0.8,
                },
            ),
        ];
        for (plan, expected) in cases {
            let got = limits.check(&plan, RIGHT_SUPPORT, None).unwrap_err();
            assert_eq!(
                std::mem::discriminant(&got),
                std::mem::discriminant(&expected),
                "{got} instead of {expected}"
            );
        }
        assert_eq!(
            limits.check(&walk(&[]), RIGHT_SUPPORT, None),
            Err(PlanRejection::Empty)
        );
        assert_eq!(
            limits.check(&good, RIGHT_SUPPORT, Some(Foot::Right)),
            Err(PlanRejection::WrongFirstFoot {
                expected: Foot::Right
            })
        );
    }

    #[test]
    fn a_plan_holds_at_most_its_capacity_and_is_placed_in_a_frame() {
        let mut plan = FootstepPlan::new(PlanEnd::Continue);
        for k in 0..MAX_FOOTHOLDS {
            plan.push(step(Foot::Left, k as f64, 0.0, 0.0)).unwrap();
        }
        assert_eq!(
            plan.push(step(Foot::Left, 0.0, 0.0, 0.0)),
            Err(PlanRejection::TooMany {
                count: MAX_FOOTHOLDS + 1
            })
        );
        let frame = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let placed = plan.placed_in(&frame);
        let p = placed.footholds()[1].pose;
        assert!((p.position_m - Vec2::new(1.0, 3.0)).norm() < 1e-12);
        assert!((p.yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn angles_wrap_into_one_turn() {
        use std::f64::consts::PI;
        assert!((wrap_rad(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_rad(-PI) - PI).abs() < 1e-12);
        assert!((wrap_rad(0.25) - 0.25).abs() < 1e-15);
        assert!((wrap_rad(-2.0 * PI + 0.1) - 0.1).abs() < 1e-12);
    }
}
