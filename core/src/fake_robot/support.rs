//! The fake robot's view of its feet: the real soles (no safety margin), for a robot with
//! toes the toe plates a foot stands on while its heel is lifted, the kinematic step polygon
//! and the one-step capture region, in world coordinates for the current support.
//! Single-support regions are fixed in the stance-foot frame and built once; double-support
//! regions are convex hulls of the two feet's regions ([`SupportPolygon`]), built per step in
//! buffers reserved at construction, so that a check never allocates.

use crate::geometry::{ConvexPolygon, Pose2, Vec2};
use crate::robot::{FeetAngleLimits, Foot, Robot};
use crate::support::SupportPolygon;

use super::reference::TrackedSupport;

/// A region given in each foot's frame (index 0: left, 1: right).
type PerFoot = [ConvexPolygon; 2];

/// Sole, step and capture geometry of a robot.
#[derive(Debug, Clone, PartialEq)]
pub struct SupportGeometry {
    /// The real sole of each foot, in its own frame.
    soles: SupportPolygon,
    /// A robot with toes: the soles with the toe plate in place of the sole of the feet whose
    /// heel is lifted (index `mask - 1`, bit 0 the left heel, bit 1 the right one).
    lifted: Option<[SupportPolygon; 3]>,
    /// The kinematic polygon of the other foot relative to each support foot, in its frame.
    step_polygons: PerFoot,
    /// One-step capture region of a single support on each foot, in its frame: the hull of
    /// its sole and of the other sole placed at every vertex of the step polygon.
    capture: SupportPolygon,
    feet_angle: FeetAngleLimits,
}

/// Where a landed foot is relative to the foot that carried its swing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCheck {
    /// Landed ankle in the support-foot frame, metres.
    pub relative_m: Vec2,
    /// Yaw of the landed foot minus the support foot's, in (-pi, pi], radians.
    pub relative_yaw_rad: f64,
    /// Signed distance of `relative_m` to the step polygon (positive inside), metres.
    pub margin_m: f64,
    /// How far `relative_yaw_rad` is inside the feet-angle limits (negative outside), radians.
    pub yaw_margin_rad: f64,
}

impl SupportGeometry {
    /// The geometry of `robot`.
    pub fn new(robot: &Robot) -> Self {
        let soles = [Foot::Left, Foot::Right].map(|f| robot.sole.polygon(f, 0.0));
        let step_polygons = [Foot::Left, Foot::Right].map(|f| robot.step_polygon(f));
        let capture = [Foot::Left, Foot::Right].map(|support| {
            let other = &soles[support.other().index()];
            let mut pts = soles[support.index()].vertices().to_vec();
            for step in step_polygons[support.index()].vertices() {
                pts.extend(other.vertices().iter().map(|v| step + v));
            }
            ConvexPolygon::hull(&pts).expect("a sole and a step polygon span an area")
        });
        let lifted = robot.toes.map(|toes| {
            let plates = [Foot::Left, Foot::Right].map(|f| toes.plate(&robot.sole, f, 0.0));
            [
                [plates[0].clone(), soles[1].clone()],
                [soles[0].clone(), plates[1].clone()],
                plates,
            ]
            .map(SupportPolygon::new)
        });
        Self {
            lifted,
            soles: SupportPolygon::new(soles),
            step_polygons,
            capture: SupportPolygon::new(capture),
            feet_angle: robot.feet_angle(),
        }
    }

    /// Signed distance of `p` to the real support polygon (positive inside): the stance sole
    /// in single support, the hull of both soles in double support.
    pub fn support_margin_m(&mut self, support: TrackedSupport, feet: [Pose2; 2], p: Vec2) -> f64 {
        self.soles.signed_distance_m(support.stance(), &feet, p)
    }

    /// Signed distance of `p` to the polygon the feet stand on (positive inside): as
    /// [`Self::support_margin_m`], with the toe plate in place of the sole of a foot whose
    /// heel is lifted (`heel_lifted`, `[left, right]`; only a robot with toes lifts them).
    pub fn standing_margin_m(
        &mut self,
        support: TrackedSupport,
        feet: [Pose2; 2],
        heel_lifted: [bool; 2],
        p: Vec2,
    ) -> f64 {
        let mask = usize::from(heel_lifted[0]) | usize::from(heel_lifted[1]) << 1;
        match self.lifted.as_mut() {
            Some(lifted) if mask > 0 => {
                lifted[mask - 1].signed_distance_m(support.stance(), &feet, p)
            }
            _ => self.support_margin_m(support, feet, p),
        }
    }

    /// The real support polygon in the world frame (as [`Self::support_margin_m`]).
    pub fn support_polygon(&mut self, support: TrackedSupport, feet: [Pose2; 2]) -> &ConvexPolygon {
        self.soles.set(support.stance(), &feet)
    }

    /// Signed distance of `p` to the one-step capture region (positive inside): in single
    /// support the stance foot's region, in double support the hull of both feet's regions.
    pub fn capture_margin_m(&mut self, support: TrackedSupport, feet: [Pose2; 2], p: Vec2) -> f64 {
        self.capture.signed_distance_m(support.stance(), &feet, p)
    }

    /// Where `landed` is relative to `support` (at `support_pose`) against the step polygon
    /// and the feet-angle limit.
    pub fn check_step(
        &self,
        support: Foot,
        support_pose: &Pose2,
        landed_pose: &Pose2,
    ) -> StepCheck {
        let relative_m = support_pose.to_local(landed_pose.position_m);
        let d_yaw = landed_pose.yaw_rad - support_pose.yaw_rad;
        let relative_yaw_rad = d_yaw.sin().atan2(d_yaw.cos());
        StepCheck {
            relative_m,
            relative_yaw_rad,
            margin_m: self.step_polygons[support.index()].signed_distance(relative_m),
            yaw_margin_rad: self
                .feet_angle
                .margin_rad(support.other(), relative_yaw_rad),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot(file: &str) -> Robot {
        let path = format!("{}/../robots/{file}", env!("CARGO_MANIFEST_DIR"));
        Robot::load(std::path::Path::new(&path)).expect("robot loads")
    }

    /// A foot whose heel is lifted stands on its toe plate: a CoP under the ankle is inside
    /// the flat sole and behind the plate; one on the toe is inside both. Without toes the
    /// lifted flags change nothing.
    #[test]
    fn a_lifted_heel_stands_on_its_toe_plate() {
        let toes_robot = robot("hrp2-toes.toml");
        let toes = toes_robot.toes.expect("hrp2-toes has toes");
        let mut geometry = SupportGeometry::new(&toes_robot);
        let feet = [Pose2::new(0.2, 0.1, 0.3), Pose2::new(0.0, -0.1, 0.0)];
        let ankle = feet[0].position_m;
        let on_toe = feet[0].to_world(Vec2::new(toes.joint_x_m + 0.03, 0.0));
        let single = TrackedSupport::SingleLeft;
        let flat = geometry.standing_margin_m(single, feet, [false; 2], ankle);
        assert_eq!(flat, geometry.support_margin_m(single, feet, ankle));
        assert!(flat > 0.0, "{flat}");
        let lifted = geometry.standing_margin_m(single, feet, [true, false], ankle);
        assert!((lifted + toes.joint_x_m).abs() < 1e-9, "{lifted}");
        // The right heel lifted changes nothing in single support on the left.
        let other = geometry.standing_margin_m(single, feet, [false, true], ankle);
        assert_eq!(other, flat);
        let toe = geometry.standing_margin_m(single, feet, [true, false], on_toe);
        assert!((toe - 0.03).abs() < 1e-9, "{toe}");
        // Double support: the hull of the left toe plate and the right sole.
        let right_ankle = feet[1].position_m;
        let double = TrackedSupport::Double;
        assert!(geometry.standing_margin_m(double, feet, [true, false], right_ankle) > 0.0);
        assert!(geometry.standing_margin_m(double, feet, [true, true], right_ankle) < 0.0);
        let mut plain = SupportGeometry::new(&robot("hrp2.toml"));
        let p = plain.support_margin_m(single, feet, ankle);
        assert_eq!(
            plain.standing_margin_m(single, feet, [true, true], ankle),
            p
        );
    }
}
