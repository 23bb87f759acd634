//! Planar geometry in the ground plane: points, yaw rotations and convex polygons given by
//! their vertices in counter-clockwise order. Polygons turn into half-planes `n . p <= b`
//! (the rows of (2.57) and (2.62)) and give signed distances (positive inside).

/// Points of a hull closer than this are merged, metres.
const HULL_TOLERANCE_M: f64 = 1e-9;
/// Hull vertices whose turn (cross product) is below this are dropped as collinear, m^2:
/// nearly collinear points (feet side by side up to rounding) would otherwise leave edges of
/// length ~1e-15 whose normals are meaningless.
const HULL_TOLERANCE_M2: f64 = 1e-12;

/// A point or vector in the ground plane, metres.
pub type Vec2 = nalgebra::Vector2<f64>;

/// Rotates `v` by `yaw_rad` (counter-clockwise about the vertical axis).
pub fn rotate(v: Vec2, yaw_rad: f64) -> Vec2 {
    let (s, c) = yaw_rad.sin_cos();
    Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// A planar pose: position of a frame origin and its yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose2 {
    /// Origin in the world frame, metres.
    pub position_m: Vec2,
    /// Orientation about the vertical axis, radians.
    pub yaw_rad: f64,
}

impl Pose2 {
    /// Builds a pose.
    pub fn new(x_m: f64, y_m: f64, yaw_rad: f64) -> Self {
        Self {
            position_m: Vec2::new(x_m, y_m),
            yaw_rad,
        }
    }

    /// Maps a point given in this frame to the world frame.
    pub fn to_world(&self, local: Vec2) -> Vec2 {
        self.position_m + rotate(local, self.yaw_rad)
    }

    /// Maps a world point into this frame.
    pub fn to_local(&self, world: Vec2) -> Vec2 {
        rotate(world - self.position_m, -self.yaw_rad)
    }
}

/// One half-plane `normal . p <= offset` with a unit normal pointing outwards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfPlane {
    /// Outward unit normal.
    pub normal: Vec2,
    /// Offset: the edge is the set `normal . p = offset`.
    pub offset: f64,
}

impl HalfPlane {
    /// Signed distance of `p` to the edge, positive inside.
    pub fn distance_inside(&self, p: Vec2) -> f64 {
        self.offset - self.normal.dot(&p)
    }
}

/// A convex polygon with vertices in counter-clockwise order.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<Vec2>,
}

impl ConvexPolygon {
    /// Builds a polygon from counter-clockwise vertices. Returns `None` when fewer than three
    /// vertices are given or the vertices are not strictly convex and counter-clockwise.
    pub fn from_ccw(vertices: Vec<Vec2>) -> Option<Self> {
        strictly_convex_ccw(&vertices).then_some(Self { vertices })
    }

    /// The axis-aligned rectangle `[-half_x, half_x] x [-half_y, half_y]` moved by `center`.
    pub fn rectangle(center: Vec2, half_x_m: f64, half_y_m: f64) -> Self {
        let v = |sx: f64, sy: f64| center + Vec2::new(sx * half_x_m, sy * half_y_m);
        Self {
            vertices: vec![v(-1.0, -1.0), v(1.0, -1.0), v(1.0, 1.0), v(-1.0, 1.0)],
        }
    }

    /// Convex hull of a point set (Andrew's monotone chain). Returns `None` for degenerate sets.
    pub fn hull(points: &[Vec2]) -> Option<Self> {
        let mut polygon = Self {
            vertices: Vec::with_capacity(points.len()),
        };
        polygon
            .set_hull(points, &mut HullScratch::with_capacity(points.len()))
            .then_some(polygon)
    }

    /// Replaces this polygon by the convex hull of `points` (as [`Self::hull`]), in its own
    /// storage: nothing is allocated while `points` fits the capacities of `scratch` and of
    /// this polygon. Returns false, leaving the polygon unchanged, for a degenerate set.
    pub fn set_hull(&mut self, points: &[Vec2], scratch: &mut HullScratch) -> bool {
        let HullScratch { sorted: pts, chain } = scratch;
        pts.clear();
        pts.extend_from_slice(points);
        // Sort on x snapped to the tolerance so that points in a (nearly) vertical line are
        // ordered by y, as the monotone chain requires. A stable insertion sort: the sets are
        // small (two soles), and it needs no buffer.
        let snapped = |v: &Vec2| (v.x / HULL_TOLERANCE_M).round();
        let before = |a: &Vec2, b: &Vec2| {
            snapped(a)
                .total_cmp(&snapped(b))
                .then(a.y.total_cmp(&b.y))
                .is_lt()
        };
        for i in 1..pts.len() {
            let mut j = i;
            while j > 0 && before(&pts[j], &pts[j - 1]) {
                pts.swap(j, j - 1);
                j -= 1;
            }
        }
        pts.dedup_by(|a, b| (*a - *b).norm() < HULL_TOLERANCE_M);
        if pts.len() < 3 {
            return false;
        }
        let cross = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp(&(b - o));
        // The lower chain, then the upper one after it in the same buffer; each drops its last
        // point, which is the first point of the other chain.
        chain.clear();
        for order in [false, true] {
            let base = chain.len();
            let mut add = |p: Vec2| {
                while chain.len() >= base + 2
                    && cross(chain[chain.len() - 2], chain[chain.len() - 1], p) <= HULL_TOLERANCE_M2
                {
                    chain.pop();
                }
                chain.push(p);
            };
            if order {
                pts.iter().rev().for_each(|&p| add(p));
            } else {
                pts.iter().for_each(|&p| add(p));
            }
            chain.pop();
        }
        if !strictly_convex_ccw(chain) {
            return false;
        }
        self.vertices.clear();
        self.vertices.extend_from_slice(chain);
        true
    }

    /// Replaces this polygon by the Minkowski sum of two polygons, each rotated by its yaw and
    /// scaled by its weight (positive): the edges of both, merged by direction from their
    /// lowest vertices, parallel edges becoming one. `points` holds the transformed vertices
    /// and the merge; should rounding leave the merge not strictly convex, its hull is taken
    /// (in `scratch`). Nothing is allocated while `points` has room for twice the vertices of
    /// both polygons and `scratch` for once. Returns false, leaving the polygon unchanged, for
    /// a degenerate result.
    pub fn set_weighted_sum(
        &mut self,
        [a, b]: [Weighted<'_>; 2],
        points: &mut Vec<Vec2>,
        scratch: &mut HullScratch,
    ) -> bool {
        let place = |w: &Weighted<'_>, v: &Vec2| w.weight * rotate(*v, w.yaw_rad);
        let (na, nb) = (a.polygon.vertices.len(), b.polygon.vertices.len());
        if na < 3 || nb < 3 {
            return false;
        }
        points.clear();
        points.extend(a.polygon.vertices.iter().map(|v| place(&a, v)));
        points.extend(b.polygon.vertices.iter().map(|v| place(&b, v)));
        // The lowest vertex of each (y snapped to the tolerance, then x): their edges leave
        // it at angles from 0 upwards.
        let lowest = |p: &[Vec2]| {
            let key = |v: &Vec2| ((v.y / HULL_TOLERANCE_M).round(), v.x);
            (0..p.len())
                .min_by(|&i, &j| {
                    let (ki, kj) = (key(&p[i]), key(&p[j]));
                    ki.0.total_cmp(&kj.0).then(ki.1.total_cmp(&kj.1))
                })
                .unwrap_or(0)
        };
        let ia = lowest(&points[..na]);
        let ib = na + lowest(&points[na..]);
        let at_a = |k: usize| (ia + k) % na;
        let at_b = |k: usize| na + (ib - na + k) % nb;
        let (mut i, mut j) = (0, 0);
        while i < na || j < nb {
            let (va, vb) = (points[at_a(i)], points[at_b(j)]);
            let ea = points[at_a(i + 1)] - va;
            let eb = points[at_b(j + 1)] - vb;
            points.push(va + vb);
            let turn = ea.perp(&eb);
            let parallel = turn.abs() <= 1e-12 * ea.norm() * eb.norm() && ea.dot(&eb) > 0.0;
            if j == nb || (i < na && !parallel && turn > 0.0) {
                i += 1;
            } else if i == na || (!parallel && turn < 0.0) {
                j += 1;
            } else {
                i += 1;
                j += 1;
            }
        }
        let merged = &points[na + nb..];
        if strictly_convex_ccw(merged) {
            self.vertices.clear();
            self.vertices.extend_from_slice(merged);
            return true;
        }
        self.set_hull(merged, scratch)
    }

    /// Replaces this polygon by `other` expressed in the world frame, when `other` is given in
    /// `frame` (as [`Self::to_world`], in this polygon's storage).
    pub fn set_to_world(&mut self, other: &Self, frame: &Pose2) {
        self.vertices.clear();
        self.vertices
            .extend(other.vertices.iter().map(|v| frame.to_world(*v)));
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// The same polygon expressed in the world frame, when `self` is given in `frame`.
    pub fn to_world(&self, frame: &Pose2) -> Self {
        Self {
            vertices: self.vertices.iter().map(|v| frame.to_world(*v)).collect(),
        }
    }

    /// The polygon mirrored about the x axis (left foot to right foot), kept counter-clockwise.
    pub fn mirrored_y(&self) -> Self {
        let mut vertices: Vec<Vec2> = self.vertices.iter().map(|v| Vec2::new(v.x, -v.y)).collect();
        vertices.reverse();
        Self { vertices }
    }

    /// The half-planes of the edges, one per edge, in vertex order.
    pub fn half_planes(&self) -> impl Iterator<Item = HalfPlane> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % n];
            let edge = b - a;
            let normal = Vec2::new(edge.y, -edge.x).normalize();
            HalfPlane {
                normal,
                offset: normal.dot(&a),
            }
        })
    }

    /// Smallest signed distance from `p` to the edges: positive inside, negative outside
    /// (for points outside this is a lower bound of the Euclidean distance, in absolute value).
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        self.half_planes()
            .map(|h| h.distance_inside(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// The point of the polygon closest to `p`: `p` itself inside, else its projection on the
    /// nearest edge.
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        if self.signed_distance(p) >= 0.0 {
            return p;
        }
        let n = self.vertices.len();
        (0..n)
            .map(|i| {
                let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
                let edge = b - a;
                let t = ((p - a).dot(&edge) / edge.norm_squared()).clamp(0.0, 1.0);
                a + edge * t
            })
            .min_by(|u, v| (u - p).norm_squared().total_cmp(&(v - p).norm_squared()))
            .unwrap_or(p)
    }

    /// True when `p` lies inside or within `tolerance_m` outside the polygon.
    pub fn contains(&self, p: Vec2, tolerance_m: f64) -> bool {
        self.signed_distance(p) >= -tolerance_m
    }
}

/// True when `vertices` are at least three, strictly convex and counter-clockwise.
fn strictly_convex_ccw(vertices: &[Vec2]) -> bool {
    let n = vertices.len();
    n >= 3
        && (0..n).all(|i| {
            let a = vertices[i];
            let b = vertices[(i + 1) % n];
            let c = vertices[(i + 2) % n];
            (b - a).perp(&(c - b)) > 0.0
        })
}

/// A polygon rotated by `yaw_rad` and scaled by `weight`, a term of
/// [`ConvexPolygon::set_weighted_sum`].
#[derive(Debug, Clone, Copy)]
pub struct Weighted<'a> {
    /// The polygon, in its own frame.
    pub polygon: &'a ConvexPolygon,
    /// Its rotation, radians.
    pub yaw_rad: f64,
    /// Its scale (non-negative).
    pub weight: f64,
}

/// Buffers of [`ConvexPolygon::set_hull`]: the points sorted, and the chains of the hull.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HullScratch {
    sorted: Vec<Vec2>,
    chain: Vec<Vec2>,
}

impl HullScratch {
    /// Room for hulls of up to `points` points.
    pub fn with_capacity(points: usize) -> Self {
        Self {
            sorted: Vec::with_capacity(points),
            chain: Vec::with_capacity(points + 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangle_distance_is_positive_inside_negative_outside() {
        let r = ConvexPolygon::rectangle(Vec2::new(1.0, 0.0), 0.1, 0.05);
        assert!((r.signed_distance(Vec2::new(1.0, 0.0)) - 0.05).abs() < 1e-12);
        assert!((r.signed_distance(Vec2::new(1.2, 0.0)) + 0.1).abs() < 1e-12);
    }

    #[test]
    fn weighted_sum_is_the_blend_of_every_pair_of_points() {
        let a = ConvexPolygon::rectangle(Vec2::new(0.0, 0.1), 0.1, 0.05);
        let b = ConvexPolygon::rectangle(Vec2::new(0.02, -0.1), 0.1, 0.05);
        let (wa, yaw_b) = (2.0 / 3.0, 0.3);
        let mut sum = a.clone();
        let ok = sum.set_weighted_sum(
            [
                Weighted {
                    polygon: &a,
                    yaw_rad: 0.0,
                    weight: wa,
                },
                Weighted {
                    polygon: &b,
                    yaw_rad: yaw_b,
                    weight: 1.0 - wa,
                },
            ],
            &mut Vec::new(),
            &mut HullScratch::default(),
        );
        assert!(ok);
        // Two rectangles at different yaws: an octagon.
        assert_eq!(sum.vertices().len(), 8);
        for (sa, sb) in [(0.0, 0.0), (0.3, 0.9), (1.0, 1.0), (0.5, 0.1)] {
            let pa = Vec2::new(-0.1 + 0.2 * sa, 0.05 + 0.1 * sb);
            let pb = rotate(Vec2::new(-0.08 + 0.2 * sb, -0.15 + 0.1 * sa), yaw_b);
            assert!(sum.contains(wa * pa + (1.0 - wa) * pb, 1e-12));
        }
        // A point of A alone, far from B, is outside the blend.
        assert!(!sum.contains(Vec2::new(0.0, 0.15), 0.0));
    }

    #[test]
    fn merged_sum_equals_the_hull_of_all_vertex_sums() {
        // Random convex polygons (hulls of random points, rectangles at random yaws): the edge
        // merge gives the same polygon as the hull of every pairwise sum.
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut out = ConvexPolygon::rectangle(Vec2::zeros(), 1.0, 1.0);
        let (mut points, mut scratch) = (Vec::new(), HullScratch::default());
        for case in 0..500 {
            let polygon = |uniform: &mut dyn FnMut() -> f64| {
                if case % 2 == 0 {
                    ConvexPolygon::rectangle(
                        Vec2::new(uniform() - 0.5, uniform() - 0.5),
                        0.05 + uniform(),
                        0.05 + uniform(),
                    )
                } else {
                    let pts: Vec<Vec2> = (0..8)
                        .map(|_| Vec2::new(uniform() - 0.5, uniform() - 0.5))
                        .collect();
                    ConvexPolygon::hull(&pts).expect("random points span an area")
                }
            };
            let (pa, pb) = (polygon(&mut uniform), polygon(&mut uniform));
            // Same yaws half of the time: parallel edges.
            let yaw_a = if case % 4 < 2 { 0.0 } else { 6.0 * uniform() };
            let yaw_b = if case % 4 < 2 { 0.0 } else { 6.0 * uniform() };
            let w = uniform();
            let terms = [
                Weighted {
                    polygon: &pa,
                    yaw_rad: yaw_a,
                    weight: w,
                },
                Weighted {
                    polygon: &pb,
                    yaw_rad: yaw_b,
                    weight: 1.0 - w,
                },
            ];
            assert!(out.set_weighted_sum(terms, &mut points, &mut scratch));
            let sums: Vec<Vec2> = pa
                .vertices()
                .iter()
                .flat_map(|va| {
                    pb.vertices()
                        .iter()
                        .map(move |vb| w * rotate(*va, yaw_a) + (1.0 - w) * rotate(*vb, yaw_b))
                })
                .collect();
            let reference = ConvexPolygon::hull(&sums).unwrap();
            assert_eq!(
                out.vertices().len(),
                reference.vertices().len(),
                "case {case}"
            );
            for v in reference.vertices() {
                assert!(
                    out.vertices().iter().any(|u| (u - v).norm() < 1e-9),
                    "case {case}: vertex {v:?} missing"
                );
            }
        }
    }

    #[test]
    fn hull_of_two_rectangles_contains_both() {
        let a = ConvexPolygon::rectangle(Vec2::new(0.0, 0.1), 0.1, 0.05);
        let b = ConvexPolygon::rectangle(Vec2::new(0.05, -0.1), 0.1, 0.05);
        let pts: Vec<Vec2> = a.vertices().iter().chain(b.vertices()).copied().collect();
        let h = ConvexPolygon::hull(&pts).unwrap();
        for p in &pts {
            assert!(h.contains(*p, 1e-12));
        }
        assert!(h.contains(Vec2::new(0.02, 0.0), 0.0));
    }

    #[test]
    fn hull_of_side_by_side_feet_has_no_degenerate_edge() {
        let a = ConvexPolygon::rectangle(Vec2::new(1.4275227108852475, -0.228), 0.1086, 0.069);
        let b = ConvexPolygon::rectangle(Vec2::new(1.4275227108852508, -0.628), 0.1086, 0.069);
        let pts: Vec<Vec2> = a.vertices().iter().chain(b.vertices()).copied().collect();
        let h = ConvexPolygon::hull(&pts).unwrap();
        assert_eq!(h.vertices().len(), 4);
        let d = h.signed_distance(Vec2::new(1.4275, -0.1945));
        assert!((d - 0.0355).abs() < 1e-9, "{d}");
    }

    #[test]
    fn clockwise_input_is_rejected_and_mirroring_keeps_ccw() {
        let r = ConvexPolygon::rectangle(Vec2::new(0.0, 0.3), 0.1, 0.05);
        let mut cw = r.vertices().to_vec();
        cw.reverse();
        assert!(ConvexPolygon::from_ccw(cw).is_none());
        let m = r.mirrored_y();
        assert!(ConvexPolygon::from_ccw(m.vertices().to_vec()).is_some());
        assert!(m.contains(Vec2::new(0.0, -0.3), 0.0));
    }

    #[test]
    fn closest_point_projects_outside_points_on_the_nearest_edge_or_corner() {
        let r = ConvexPolygon::rectangle(Vec2::new(0.0, 0.0), 0.1, 0.05);
        let inside = Vec2::new(0.02, -0.01);
        assert_eq!(r.closest_point(inside), inside);
        assert!((r.closest_point(Vec2::new(0.3, 0.01)) - Vec2::new(0.1, 0.01)).norm() < 1e-12);
        assert!((r.closest_point(Vec2::new(0.3, 0.3)) - Vec2::new(0.1, 0.05)).norm() < 1e-12);
    }

    #[test]
    fn pose_round_trip() {
        let f = Pose2::new(1.0, 2.0, 0.7);
        let p = Vec2::new(0.3, -0.2);
        assert!((f.to_local(f.to_world(p)) - p).norm() < 1e-12);
    }
}
