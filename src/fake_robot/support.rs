//! The fake robot's view of its feet: the real soles (no safety margin), the kinematic step
//! polygon and the one-step capture region, in world coordinates for the current support.
//! Single-support regions are fixed in the stance-foot frame and built once; double-support
//! regions are convex hulls of the two feet's regions, built per step in buffers reserved at
//! construction, so that a check never allocates.

use crate::geometry::{ConvexPolygon, Pose2, Vec2};
use crate::robot::{FeetAngleLimits, Foot, Robot};

use super::reference::TrackedSupport;

/// A region given in each foot's frame (index 0: left, 1: right).
type PerFoot = [ConvexPolygon; 2];

/// Sole, step and capture geometry of a robot.
#[derive(Debug, Clone, PartialEq)]
pub struct SupportGeometry {
    /// The real sole of each foot, in its own frame.
    soles: PerFoot,
    /// The kinematic polygon of the other foot relative to each support foot, in its frame.
    step_polygons: PerFoot,
    /// One-step capture region of a single support on each foot, in its frame: the hull of
    /// its sole and of the other sole placed at every vertex of the step polygon.
    capture: PerFoot,
    feet_angle: FeetAngleLimits,
    points: Vec<Vec2>,
    hull: Vec<Vec2>,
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
        let most = capture.iter().map(|c| c.vertices().len()).sum::<usize>();
        Self {
            soles,
            step_polygons,
            capture,
            feet_angle: robot.feet_angle(),
            points: Vec::with_capacity(most),
            hull: Vec::with_capacity(most + 1),
        }
    }

    /// Signed distance of `p` to the real support polygon (positive inside): the stance sole
    /// in single support, the hull of both soles in double support.
    pub fn support_margin_m(&mut self, support: TrackedSupport, feet: [Pose2; 2], p: Vec2) -> f64 {
        let mut hull = Scratch {
            points: &mut self.points,
            hull: &mut self.hull,
        };
        hull.margin(&self.soles, support, feet, p)
    }

    /// Signed distance of `p` to the one-step capture region (positive inside): in single
    /// support the stance foot's region, in double support the hull of both feet's regions.
    pub fn capture_margin_m(&mut self, support: TrackedSupport, feet: [Pose2; 2], p: Vec2) -> f64 {
        let mut hull = Scratch {
            points: &mut self.points,
            hull: &mut self.hull,
        };
        hull.margin(&self.capture, support, feet, p)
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

/// Buffers for a double-support hull.
struct Scratch<'a> {
    points: &'a mut Vec<Vec2>,
    hull: &'a mut Vec<Vec2>,
}

impl Scratch<'_> {
    /// Signed distance of `p` to the stance foot's region, or to the hull of both regions.
    fn margin(
        &mut self,
        regions: &PerFoot,
        support: TrackedSupport,
        feet: [Pose2; 2],
        p: Vec2,
    ) -> f64 {
        if let Some(stance) = support.stance() {
            let i = stance.index();
            return regions[i].signed_distance(feet[i].to_local(p));
        }
        self.points.clear();
        for (region, pose) in regions.iter().zip(&feet) {
            self.points
                .extend(region.vertices().iter().map(|v| pose.to_world(*v)));
        }
        self.hull_of_points();
        signed_distance(self.hull, p)
    }

    /// Convex hull of `points` (reordered and deduplicated in place) into `hull`,
    /// counter-clockwise, by Andrew's monotone chain with the tolerances of
    /// [`ConvexPolygon::hull`]. `hull` never holds more than one element more than `points`.
    fn hull_of_points(&mut self) {
        let snapped = |v: &Vec2| (v.x / HULL_TOLERANCE_M).round();
        self.points
            .sort_unstable_by(|a, b| snapped(a).total_cmp(&snapped(b)).then(a.y.total_cmp(&b.y)));
        self.points
            .dedup_by(|a, b| (*a - *b).norm() < HULL_TOLERANCE_M);
        let turn = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp(&(b - o));
        let hull = &mut *self.hull;
        hull.clear();
        for pass in 0..2 {
            let start = hull.len();
            let ordered: &mut dyn Iterator<Item = &Vec2> = if pass == 0 {
                &mut self.points.iter()
            } else {
                &mut self.points.iter().rev()
            };
            for &p in ordered {
                while hull.len() >= start + 2
                    && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= HULL_TOLERANCE_M2
                {
                    hull.pop();
                }
                hull.push(p);
            }
            // The last point of each chain starts the other one.
            hull.pop();
        }
    }
}

/// Points closer than this are merged, metres (as in [`ConvexPolygon::hull`]).
const HULL_TOLERANCE_M: f64 = 1e-9;
/// Turns below this are dropped as collinear, m^2 (as in [`ConvexPolygon::hull`]).
const HULL_TOLERANCE_M2: f64 = 1e-12;

/// Smallest signed distance of `p` to the edges of the counter-clockwise polygon `vertices`
/// (positive inside).
fn signed_distance(vertices: &[Vec2], p: Vec2) -> f64 {
    let n = vertices.len();
    (0..n)
        .map(|i| {
            let (a, b) = (vertices[i], vertices[(i + 1) % n]);
            let edge = b - a;
            let normal = Vec2::new(edge.y, -edge.x).normalize();
            normal.dot(&(a - p))
        })
        .fold(f64::INFINITY, f64::min)
}
