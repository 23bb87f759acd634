//! Goal poses: "stand there", a target stance (the midpoint between the feet and their yaw)
//! turned into a footstep plan that ends standing on it, so that the robot arrives exactly,
//! not within a velocity loop's tolerance.
//!
//! The law, footstep by footstep: the stance (the point midway between the feet, with their
//! yaw) starts at the stance of the foot that supports the first footstep. Each footstep
//! moves it towards the goal, in its own frame, by the remaining displacement and turn
//! clamped to one step period at the command limits (forward or backward, lateral, yaw
//! rate), with the forward and lateral increments changing by at most the command's linear
//! acceleration over a step from those the robot walks at (from its CoM velocity when the
//! goal is taken, so a goal behind a walking robot first slows it down); the foot lands beside the new stance, half the feet
//! distance to its side. Sideways the feet step to rather than over: only the foot on the
//! goal's side moves the stance across, the other closes beside it. A footstep that fails
//! [`PlanLimits::check`] is retried with its increments shrunk by 0.8, up to
//! 24 times. Once an increment reaches the goal the stance is the goal itself,
//! and the plan ends when two footsteps in a row stand beside it: the feet side by side on
//! the goal, exactly. A goal farther than a plan holds gets its first [`MAX_FOOTHOLDS`](crate::footstep_plan::MAX_FOOTHOLDS)
//! footholds, and the controller plans the rest as the robot walks them
//! ([`crate::controller::WalkingController::set_goal`]).

use crate::footstep_plan::{Foothold, FootstepPlan, PlanEnd, PlanLimits, PlanRejection, wrap_rad};
use crate::geometry::{Pose2, Vec2, rotate};

/// How much wider than a stop a goal stands the feet, metres: inside the step polygon's inner
/// edge rather than on it, so that rounding never puts a footstep outside.
pub const GOAL_FEET_MARGIN_M: f64 = 0.005;
use crate::robot::{CommandLimits, Foot};

/// Most footsteps a plan to a goal may take before the goal is reached; a goal it cannot
/// reach within them is refused.
pub const MAX_GOAL_STEPS: usize = 512;

/// Farthest goal accepted, metres from where the robot stands (a goal is a place to walk to
/// nearby; a farther one is a unit or frame mistake).
pub const MAX_GOAL_DISTANCE_M: f64 = 50.0;

/// Why a goal was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GoalRejection {
    /// A coordinate or the yaw is NaN or infinite.
    NonFinite,
    /// Farther than [`MAX_GOAL_DISTANCE_M`] from the stance now.
    TooFar {
        /// Its distance, metres.
        distance_m: f64,
    },
    /// No plan of at most [`MAX_GOAL_STEPS`] footsteps reaches it; the rejection of the
    /// longest one tried.
    Unreachable(PlanRejection),
    /// The plan reaching it was refused (it cannot start at the next footstep).
    Plan(PlanRejection),
}

impl std::fmt::Display for GoalRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NonFinite => write!(f, "the goal pose is not finite"),
            Self::TooFar { distance_m } => write!(
                f,
                "the goal is {distance_m:.1} m away, farther than {MAX_GOAL_DISTANCE_M} m"
            ),
            Self::Unreachable(why) => write!(
                f,
                "no plan of at most {MAX_GOAL_STEPS} footsteps reaches the goal: {why}"
            ),
            Self::Plan(why) => write!(f, "the plan to the goal was refused: {why}"),
        }
    }
}

impl std::error::Error for GoalRejection {}

/// What a goal's plan is bounded by.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalLimits {
    /// The plan's geometry.
    pub plan: PlanLimits,
    /// The speed limits of the velocity command.
    pub command: CommandLimits,
    /// The lateral distance of the feet standing side by side, metres.
    pub feet_distance_m: f64,
    /// One step period (single plus double support), seconds.
    pub step_period_s: f64,
}

/// A goal's plan: its footholds (at most [`MAX_FOOTHOLDS`](crate::footstep_plan::MAX_FOOTHOLDS)) and whether they reach the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalPlan {
    /// The plan, world frame, ending with [`PlanEnd::Stop`].
    pub plan: FootstepPlan,
    /// False when the goal needs more footsteps than a plan holds: the plan covers the
    /// first ones.
    pub complete: bool,
}

/// The stance of `foot` standing at `pose`: the point `feet_distance_m / 2` beside it
/// towards the other foot, with its yaw.
pub fn stance_of(foot: Foot, pose: &Pose2, feet_distance_m: f64) -> Pose2 {
    Pose2 {
        position_m: pose.to_world(Vec2::new(0.0, -foot.side_sign() * 0.5 * feet_distance_m)),
        yaw_rad: pose.yaw_rad,
    }
}

/// The stance midway between two feet (left, right): the midpoint and the mean yaw.
pub fn stance_between(left: &Pose2, right: &Pose2) -> Pose2 {
    Pose2 {
        position_m: 0.5 * (left.position_m + right.position_m),
        yaw_rad: left.yaw_rad + 0.5 * wrap_rad(right.yaw_rad - left.yaw_rad),
    }
}

/// Tries of a smaller increment when a footstep fails the check, each 0.8 times the last.
const SHRINK_TRIES: usize = 24;

/// A stance this close to the goal (metres and radians) is on it.
const ARRIVED: f64 = 1e-12;

impl GoalLimits {
    /// The plan from the feet `feet` (left, right; a foot in the air where it will land) to
    /// stand at `goal` (world frame), the first footstep made by `first`, the robot walking
    /// at `velocity_m_s` (world frame; the first increments change it by at most the
    /// command's acceleration).
    pub fn plan(
        &self,
        feet: [Pose2; 2],
        first: Foot,
        goal: Pose2,
        velocity_m_s: Vec2,
    ) -> Result<GoalPlan, GoalRejection> {
        let finite = goal.position_m.x.is_finite()
            && goal.position_m.y.is_finite()
            && goal.yaw_rad.is_finite();
        if !finite {
            return Err(GoalRejection::NonFinite);
        }
        let distance_m = (goal.position_m - 0.5 * (feet[0].position_m + feet[1].position_m)).norm();
        if distance_m > MAX_GOAL_DISTANCE_M {
            return Err(GoalRejection::TooFar { distance_m });
        }
        let support = first.other();
        let mut previous = Foothold {
            foot: support,
            pose: feet[support.index()],
        };
        let mut stance = stance_of(support, &previous.pose, self.feet_distance_m);
        let mut plan = FootstepPlan::new(PlanEnd::Stop);
        // The increment per footstep the robot walks at: sideways, per leading footstep.
        let walking = rotate(velocity_m_s, -stance.yaw_rad) * self.step_period_s;
        let mut speed = Vec2::new(walking.x, 2.0 * walking.y);
        // Footsteps in a row that landed beside the goal: two, and the robot stands on it.
        let mut on_goal = 0;
        for k in 0..MAX_GOAL_STEPS {
            if on_goal == 2 {
                return Ok(GoalPlan {
                    plan,
                    complete: true,
                });
            }
            let foot = if k % 2 == 0 { first } else { first.other() };
            let (next, f) = self.next_footstep(k, &stance, &goal, &previous, foot, speed)?;
            (stance, speed) = next;
            on_goal = if distance(&stance, &goal) <= ARRIVED {
                on_goal + 1
            } else {
                0
            };
            if plan.push(f).is_err() {
                return Ok(GoalPlan {
                    plan,
                    complete: false,
                });
            }
            previous = f;
        }
        Err(GoalRejection::Unreachable(PlanRejection::TooMany {
            count: MAX_GOAL_STEPS,
        }))
    }

    /// Footstep `k` (from 0) by `foot` after `previous`: the stance moved towards `goal` by
    /// the increment nearest to the way left within the limits and within the command's
    /// acceleration of the increment `speed` of the last footstep, shrunk until the footstep
    /// passes the check. Returns the new stance and increment, and the footstep.
    fn next_footstep(
        &self,
        k: usize,
        stance: &Pose2,
        goal: &Pose2,
        previous: &Foothold,
        foot: Foot,
        speed: Vec2,
    ) -> Result<((Pose2, Vec2), Foothold), GoalRejection> {
        let c = &self.command;
        let t = self.step_period_s;
        let remaining = stance.to_local(goal.position_m);
        let turn = wrap_rad(goal.yaw_rad - stance.yaw_rad);
        // Sideways the feet step to, not over: only the foot on the goal's side moves the
        // stance across; the other closes beside it.
        let leads = foot.side_sign() * remaining.y > 0.0;
        let lateral_max = if leads {
            2.0 * c.max_lateral_m_s * t
        } else {
            0.0
        };
        let ramp = c.linear_acceleration_m_s2 * t * t;
        // Within the limits, and within the acceleration of the last increment.
        let around = |last: f64, change: f64, most_negative: f64, most_positive: f64| {
            let lo = (last - change).clamp(-most_negative, most_positive);
            let hi = (last + change).clamp(-most_negative, most_positive);
            (lo, hi)
        };
        let (x_lo, x_hi) = around(speed.x, ramp, c.max_backward_m_s * t, c.max_forward_m_s * t);
        let (y_lo, y_hi) = around(speed.y, 2.0 * ramp, lateral_max, lateral_max);
        let mut increment = Vec2::new(remaining.x.clamp(x_lo, x_hi), remaining.y.clamp(y_lo, y_hi));
        let turn_max = c.max_yaw_rate_rad_s * t;
        let mut turn_step = turn.clamp(-turn_max, turn_max);
        let mut last = PlanRejection::Empty;
        for _ in 0..SHRINK_TRIES {
            let whole = increment == remaining && turn_step == turn;
            let next = if whole {
                *goal
            } else {
                Pose2 {
                    position_m: stance.position_m
                        + rotate(increment, stance.yaw_rad + 0.5 * turn_step),
                    yaw_rad: stance.yaw_rad + turn_step,
                }
            };
            let f = Foothold {
                foot,
                pose: self.beside(&next, foot),
            };
            match self.plan.check_step(k, previous, &f) {
                Ok(()) => {
                    let moved = if leads || increment.y == 0.0 {
                        increment
                    } else {
                        Vec2::new(increment.x, speed.y)
                    };
                    return Ok(((next, moved), f));
                }
                Err(why) => last = why,
            }
            increment *= 0.8;
            turn_step *= 0.8;
        }
        Err(GoalRejection::Unreachable(last))
    }

    /// Where `foot` stands beside `stance`.
    fn beside(&self, stance: &Pose2, foot: Foot) -> Pose2 {
        Pose2 {
            position_m: stance.to_world(Vec2::new(
                0.0,
                foot.side_sign() * 0.5 * self.feet_distance_m,
            )),
            yaw_rad: stance.yaw_rad,
        }
    }
}

/// Distance of two poses in position plus yaw (metres plus radians).
fn distance(a: &Pose2, b: &Pose2) -> f64 {
    (a.position_m - b.position_m).norm() + wrap_rad(a.yaw_rad - b.yaw_rad).abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::footstep_plan::MAX_FOOTHOLDS;
    use crate::robot::Robot;

    fn limits() -> (GoalLimits, [Pose2; 2]) {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots/hrp2.toml");
        let robot = Robot::load(std::path::Path::new(path)).expect("robot");
        let limits = GoalLimits {
            plan: PlanLimits::of(&robot),
            command: robot.command_limits,
            feet_distance_m: 0.205,
            step_period_s: robot.timing.single_support_s + robot.timing.double_support_s,
        };
        let feet = [Pose2::new(0.0, 0.095, 0.0), Pose2::new(0.0, -0.095, 0.0)];
        (limits, feet)
    }

    #[test]
    fn a_goal_plan_ends_standing_on_the_goal_and_passes_the_check() {
        let (limits, feet) = limits();
        for goal in [
            Pose2::new(1.0, 0.0, 0.0),
            Pose2::new(0.0, 0.5, 0.0),
            Pose2::new(-0.4, -0.3, 0.0),
            Pose2::new(0.0, 0.0, 1.5),
            Pose2::new(1.2, -0.8, -2.5),
        ] {
            let first = if goal.position_m.y < 0.0 {
                Foot::Right
            } else {
                Foot::Left
            };
            let g = limits.plan(feet, first, goal, Vec2::zeros()).unwrap();
            assert!(
                g.complete,
                "{goal:?}: {} footsteps",
                g.plan.footholds().len()
            );
            let holds = g.plan.footholds();
            let n = holds.len();
            let stance = stance_between(
                &holds.iter().rfind(|f| f.foot == Foot::Left).unwrap().pose,
                &holds.iter().rfind(|f| f.foot == Foot::Right).unwrap().pose,
            );
            assert!(
                (stance.position_m - goal.position_m).norm() < 1e-12,
                "{goal:?}"
            );
            assert!(wrap_rad(stance.yaw_rad - goal.yaw_rad).abs() < 1e-12);
            assert_ne!(holds[n - 1].foot, holds[n - 2].foot);
            let first = holds[0].foot;
            let support = (first.other(), feet[first.other().index()]);
            assert_eq!(limits.plan.check(&g.plan, support, None), Ok(()));
            // Speed-bounded: no stance increment beyond one step at the forward limit.
            let per_step = limits.command.max_forward_m_s * limits.step_period_s;
            assert!(n as f64 >= (goal.position_m.norm() / per_step).floor());
        }
    }

    #[test]
    fn a_far_goal_is_planned_in_parts_and_a_bad_one_refused() {
        let (limits, feet) = limits();
        let g = limits
            .plan(feet, Foot::Left, Pose2::new(12.0, 0.0, 0.0), Vec2::zeros())
            .unwrap();
        assert!(!g.complete);
        assert_eq!(g.plan.footholds().len(), MAX_FOOTHOLDS);
        assert_eq!(
            limits.plan(
                feet,
                Foot::Left,
                Pose2::new(f64::NAN, 0.0, 0.0),
                Vec2::zeros()
            ),
            Err(GoalRejection::NonFinite)
        );
    }
}
