//! CoM reachability polyhedra (thesis 3.3, Fig. 3.2; the constraints (3.8)-(3.9)): the set of
//! CoM positions, in a stance sole's frame, that the robot reaches with that leg in a
//! comfortable configuration, as a convex polyhedron `n_k . c <= b_k` of about ten faces.
//!
//! Generated, not hand-written (`walkgen robot polyhedra`):
//! 1. [`comfortable_coms`] samples the hip positions on a grid around the ankle, with the waist
//!    upright and turned as the sole (the polyhedron lives in the sole frame), solves the
//!    closed-form leg IK for each and keeps the *comfortable* configurations
//!    ([`ComfortSettings`]: every leg joint a margin inside its URDF limits, the knee between
//!    nearly stretched and a bounded flexion, the CoM in the band of walking heights). The
//!    other leg keeps its half-sitting angles and
//!    rides with the waist, arms and chest too; the CoM of each kept configuration, in the sole
//!    frame, is a sample.
//! 2. [`fit_conservative`] bounds the samples by faces whose outward normals are chosen among
//!    the axes and 200 directions spread over the sphere ([`candidate_normals`]), each face at the largest projection
//!    of a sample on its normal, so every sample lies inside. It starts from the six axes (a
//!    box) and, while seeded check points inside the polyhedron or its vertices (where a convex
//!    polyhedron bulges most out of a convex reach) cannot be reached by the leg (the waist
//!    iteration [`MultiBody::waist_for_com`] fails within the URDF's limits), adds
//!    the candidate face that cuts most of them: a corner the leg's length or the ankle's
//!    limits do not reach. On HRP-2 that gives about ten faces.
//!
//! Conservative: every sample is inside, and every check point inside is reachable within the
//! URDF's limits, though not every one comfortably; a fit that cannot get there (the
//! comfortable set is not convex enough for its settings) is an error.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::{LegJoint, MultiBody, MultiBodyState};
use crate::robot::Foot;

/// What a comfortable leg configuration is, and how densely it is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ComfortSettings {
    /// Least knee flexion, radians: nearly stretched, off the singularity of the straight knee.
    pub knee_min_rad: f64,
    /// Most knee flexion, radians (half-sitting is 0.873 on HRP-2).
    pub knee_max_rad: f64,
    /// Every leg joint stays this far inside its URDF limits, radians.
    pub joint_margin_rad: f64,
    /// Lowest CoM height above the sole, metres: the walking heights' band (HRP-2 walks at
    /// 0.814 m, (3.16) between 0.8 and 0.9 m). Above the height a bent knee reaches straight
    /// over the ankle, the comfortable set is a ball cut by a slab and the ankle's wedges,
    /// convex; lower, the knee's inner sphere hollows it and its hull holds points out of reach.
    pub min_com_height_m: f64,
    /// Spacing of the hip positions sampled, metres.
    pub grid_step_m: f64,
}

impl Default for ComfortSettings {
    /// Knee 0.05 to 1.3 rad, 0.1 rad inside every limit, the CoM at least 0.7 m above the
    /// sole, hip positions every centimetre.
    fn default() -> Self {
        ComfortSettings {
            knee_min_rad: 0.7,
            knee_max_rad: 1.3,
            joint_margin_rad: 0.1,
            min_com_height_m: 0.7,
            grid_step_m: 0.01,
        }
    }
}

impl ComfortSettings {
    /// Checks every key; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ReachabilityError> {
        let bad =
            |key: &'static str, reason: String| Err(ReachabilityError::Setting { key, reason });
        let finite = [
            ("knee_min_rad", self.knee_min_rad),
            ("knee_max_rad", self.knee_max_rad),
            ("joint_margin_rad", self.joint_margin_rad),
            ("min_com_height_m", self.min_com_height_m),
            ("grid_step_m", self.grid_step_m),
        ];
        for (key, value) in finite {
            if !value.is_finite() {
                return bad(key, format!("{value} is not a finite number"));
            }
        }
        if self.knee_min_rad < 0.0 {
            return bad("knee_min_rad", format!("{} is negative", self.knee_min_rad));
        }
        if self.knee_max_rad <= self.knee_min_rad {
            return bad(
                "knee_max_rad",
                format!(
                    "{} is not above knee_min_rad ({})",
                    self.knee_max_rad, self.knee_min_rad
                ),
            );
        }
        if self.joint_margin_rad < 0.0 {
            return bad(
                "joint_margin_rad",
                format!("{} is negative", self.joint_margin_rad),
            );
        }
        if !(0.001..=0.1).contains(&self.grid_step_m) {
            return bad(
                "grid_step_m",
                format!("{} is outside 0.001..=0.1 m", self.grid_step_m),
            );
        }
        Ok(())
    }

    /// True when the six leg angles are comfortable under `limits` (hip yaw to ankle roll).
    fn accepts(&self, angles_rad: &[f64; 6], limits: &[super::JointLimits; 6]) -> bool {
        let knee = angles_rad[LegJoint::Knee as usize];
        (self.knee_min_rad..=self.knee_max_rad).contains(&knee)
            && angles_rad.iter().zip(limits).all(|(q, l)| {
                *q >= l.lower_rad + self.joint_margin_rad
                    && *q <= l.upper_rad - self.joint_margin_rad
            })
    }
}

/// Why no polyhedron could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReachabilityError {
    /// A [`ComfortSettings`] key is out of its range.
    #[error("comfort.{key}: {reason}")]
    Setting {
        /// The key.
        key: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The model has no closed-form legs (its URDF's legs are not HRP-2's chain).
    #[error("the robot has no legs the closed-form IK can solve")]
    NoLegs,
    /// The half-sitting configuration has the wrong length.
    #[error("the posture has {got} joint positions, the robot {expected}")]
    Posture {
        /// Positions given.
        got: usize,
        /// Joints of the robot.
        expected: usize,
    },
    /// Too few comfortable configurations to bound a polyhedron (the settings exclude the leg).
    #[error(
        "only {found} comfortable configurations of the {foot:?} leg were found (need at least {needed})"
    )]
    TooFewSamples {
        /// The leg.
        foot: Foot,
        /// Samples found.
        found: usize,
        /// Samples needed.
        needed: usize,
    },
    /// Check points inside every polyhedron the candidate faces can make are out of the leg's
    /// reach: the comfortable set is not convex enough for these settings.
    #[error(
        "{unreachable} check points inside the {foot:?} leg's polyhedron are out of its reach \
         (for example {example_m:?} m in the sole frame) and no face cuts them: widen \
         comfort.joint_margin_rad or narrow the knee range"
    )]
    NotConservative {
        /// The leg.
        foot: Foot,
        /// Unreachable check points left inside.
        unreachable: usize,
        /// One of them, metres in the sole frame.
        example_m: [f64; 3],
    },
    /// A face given in a robot file is not a unit normal and a finite offset.
    #[error("face {index}: {reason}")]
    Face {
        /// Index of the face.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
}

/// Fewest samples [`ReachabilityPolyhedron::fit`] accepts.
pub const MIN_SAMPLES: usize = 100;

/// Candidate directions besides the six axes.
pub const CANDIDATE_DIRECTIONS: usize = 200;

/// The candidate outward normals: the six axes, then [`CANDIDATE_DIRECTIONS`] directions
/// spread evenly over the sphere (a Fibonacci lattice). The fit starts from the axes and adds
/// the others that cut unreachable corners. The right foot's are the left's mirrored (`y` to
/// `-y`), index by index, so that a symmetric robot gets mirrored polyhedra.
pub fn candidate_normals(foot: Foot) -> Vec<Vector3<f64>> {
    let mut normals = vec![
        Vector3::x(),
        -Vector3::x(),
        Vector3::y(),
        -Vector3::y(),
        Vector3::z(),
        -Vector3::z(),
    ];
    let golden = std::f64::consts::PI * (3.0 - 5.0_f64.sqrt());
    let n = CANDIDATE_DIRECTIONS as f64;
    for i in 0..CANDIDATE_DIRECTIONS {
        let z = 1.0 - (2.0 * i as f64 + 1.0) / n;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * i as f64;
        normals.push(Vector3::new(r * phi.cos(), r * phi.sin(), z));
    }
    if foot == Foot::Right {
        for n in &mut normals {
            n.y = -n.y;
        }
    }
    normals
}

/// How far outside a face a vertex may be computed (rounding), metres.
const VERTEX_TOLERANCE_M: f64 = 1e-9;

/// Points checked for reachability while fitting, besides every vertex.
pub const CHECK_POINTS: usize = 12_000;

/// How a fit went: the numbers `walkgen robot polyhedra` prints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitReport {
    /// Comfortable samples bounded.
    pub samples: usize,
    /// Check points inside the final polyhedron, all reachable.
    pub checked_inside: usize,
    /// Check points inside the six-axis box the legs could not reach (what the added faces cut).
    pub cut: usize,
}

/// The CoMs (sole frame, metres) of the comfortable configurations of `foot`'s leg, the rest of
/// the robot in `posture_rad` (see the module doc). Allocates its result; not for a tick.
pub fn comfortable_coms(
    model: &MultiBody,
    posture_rad: &[f64],
    foot: Foot,
    settings: &ComfortSettings,
) -> Result<Vec<Vector3<f64>>, ReachabilityError> {
    settings.validate()?;
    if posture_rad.len() != model.dof() {
        return Err(ReachabilityError::Posture {
            got: posture_rad.len(),
            expected: model.dof(),
        });
    }
    let leg = model.leg(foot).ok_or(ReachabilityError::NoLegs)?;
    let sole = Isometry3::identity();
    let ankle = (sole * leg.sole_in_ankle.inverse()).translation.vector;
    let reach_m = leg.thigh_m + leg.shank_m;
    let steps = (reach_m / settings.grid_step_m).ceil() as i64;
    let mut q = posture_rad.to_vec();
    let mut state = MultiBodyState::new(model);
    let mut coms = Vec::new();
    for i in -steps..=steps {
        for j in -steps..=steps {
            for k in 0..=steps {
                let offset = Vector3::new(i as f64, j as f64, k as f64) * settings.grid_step_m;
                if offset.norm() > reach_m {
                    continue;
                }
                let waist = Isometry3::from_parts(
                    Translation3::from(ankle + offset - leg.hip_offset_m),
                    UnitQuaternion::identity(),
                );
                let Ok(angles) = model.leg_ik(foot, &waist, &sole) else {
                    continue;
                };
                if !settings.accepts(&angles, &leg.limits) {
                    continue;
                }
                leg.write(&angles, &mut q);
                model.forward_kinematics(&waist, &q, &mut state);
                let com = model.com_m(&state);
                if com.z >= settings.min_com_height_m {
                    coms.push(com);
                }
            }
        }
    }
    if coms.len() < MIN_SAMPLES {
        return Err(ReachabilityError::TooFewSamples {
            foot,
            found: coms.len(),
            needed: MIN_SAMPLES,
        });
    }
    Ok(coms)
}

/// The polyhedron of `samples` (from [`comfortable_coms`] of `foot`) that every check point
/// inside of which `foot`'s leg reaches (see the module doc); the checks are seeded by `seed`.
pub fn fit_conservative(
    model: &MultiBody,
    posture_rad: &[f64],
    foot: Foot,
    samples: &[Vector3<f64>],
    seed: u64,
) -> Result<(ReachabilityPolyhedron, FitReport), ReachabilityError> {
    let candidates = candidate_normals(foot);
    let mut normals: Vec<Vector3<f64>> = candidates[..6].to_vec();
    let mut polyhedron = ReachabilityPolyhedron::fit(samples, &normals);
    let checks = check_points(samples, foot, seed);
    let mut unreachable: Vec<Vector3<f64>> = checks
        .iter()
        .filter(|c| !reachable(model, posture_rad, foot, c))
        .copied()
        .collect();
    let cut = unreachable.len();
    loop {
        // The vertices too: where a convex polyhedron bulges most out of a convex reach.
        for v in polyhedron.vertices() {
            if !reachable(model, posture_rad, foot, &v) {
                unreachable.push(v);
            }
        }
        let inside: Vec<&Vector3<f64>> = unreachable
            .iter()
            .filter(|c| polyhedron.margin_m(c) >= -VERTEX_TOLERANCE_M)
            .collect();
        if inside.is_empty() {
            break;
        }
        let best = candidates
            .iter()
            .filter(|n| !normals.contains(n))
            .map(|n| {
                let face = ReachabilityPolyhedron::fit(samples, std::slice::from_ref(n));
                let cuts = inside
                    .iter()
                    .filter(|c| face.margin_m(c) < -VERTEX_TOLERANCE_M)
                    .count();
                (cuts, *n)
            })
            .max_by_key(|(cuts, _)| *cuts);
        match best {
            Some((cuts, n)) if cuts > 0 => {
                normals.push(n);
                polyhedron = ReachabilityPolyhedron::fit(samples, &normals);
            }
            _ => {
                return Err(ReachabilityError::NotConservative {
                    foot,
                    unreachable: inside.len(),
                    example_m: [inside[0].x, inside[0].y, inside[0].z],
                });
            }
        }
    }
    let checked_inside = checks
        .iter()
        .filter(|c| polyhedron.margin_m(c) >= 0.0)
        .count();
    let report = FitReport {
        samples: samples.len(),
        checked_inside,
        cut,
    };
    Ok((polyhedron, report))
}

/// [`CHECK_POINTS`] points uniform in the box that bounds `samples` (the six-axis fit),
/// seeded; the right foot's are the left's mirrored (for a mirrored box), so that a symmetric
/// robot gets mirrored polyhedra.
fn check_points(samples: &[Vector3<f64>], foot: Foot, seed: u64) -> Vec<Vector3<f64>> {
    let (lo, hi) = samples.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), s| (lo.inf(s), hi.sup(s)),
    );
    let (x, y, z) = ((lo.x, hi.x), (lo.y, hi.y), (lo.z, hi.z));
    let mut state = seed;
    let mut uniform = |(lo, hi): (f64, f64)| {
        // splitmix64
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut v = state;
        v = (v ^ (v >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        v = (v ^ (v >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        let u = ((v ^ (v >> 31)) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    };
    let y = match foot {
        Foot::Left => y,
        Foot::Right => (y.1, y.0),
    };
    (0..CHECK_POINTS)
        .map(|_| Vector3::new(uniform(x), uniform(y), uniform(z)))
        .collect()
}

/// True when `foot`'s leg, its sole at the origin and the waist upright, puts the CoM at
/// `com_m` within the URDF's limits (the rest of the robot in `posture_rad`).
pub fn reachable(model: &MultiBody, posture_rad: &[f64], foot: Foot, com_m: &Vector3<f64>) -> bool {
    let sole = Isometry3::identity();
    let mut soles = [None, None];
    soles[foot.index()] = Some(&sole);
    let mut q = posture_rad.to_vec();
    let mut state = MultiBodyState::new(model);
    model
        .waist_for_com(
            com_m,
            &UnitQuaternion::identity(),
            soles,
            &mut q,
            &mut state,
            super::WaistIteration::default(),
        )
        .is_ok()
}

/// One face `normal . c <= offset_m` of a polyhedron (sole frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Face {
    /// Outward unit normal.
    pub normal: Vector3<f64>,
    /// Offset, metres.
    pub offset_m: f64,
}

/// A convex polyhedron of CoM positions in a sole's frame, `n_k . c <= b_k` for every face.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachabilityPolyhedron {
    /// The faces.
    pub faces: Vec<Face>,
}

impl ReachabilityPolyhedron {
    /// The smallest polyhedron with the outward `normals` that holds every point of `points`:
    /// each face at the largest projection of a point on its normal.
    pub fn fit(points: &[Vector3<f64>], normals: &[Vector3<f64>]) -> ReachabilityPolyhedron {
        let faces = normals
            .iter()
            .map(|n| {
                let normal = n.normalize();
                let offset_m = points
                    .iter()
                    .map(|p| normal.dot(p))
                    .fold(f64::NEG_INFINITY, f64::max);
                Face { normal, offset_m }
            })
            .collect();
        ReachabilityPolyhedron { faces }
    }

    /// The faces as given (a robot file's `[nx, ny, nz, b]` rows): each normal of unit length
    /// (to 1e-6) and each number finite.
    pub fn from_rows(rows: &[[f64; 4]]) -> Result<ReachabilityPolyhedron, ReachabilityError> {
        let mut faces = Vec::with_capacity(rows.len());
        for (index, row) in rows.iter().enumerate() {
            if row.iter().any(|v| !v.is_finite()) {
                return Err(ReachabilityError::Face {
                    index,
                    reason: format!("{row:?} has a number that is not finite"),
                });
            }
            let normal = Vector3::new(row[0], row[1], row[2]);
            if (normal.norm() - 1.0).abs() > 1e-6 {
                return Err(ReachabilityError::Face {
                    index,
                    reason: format!("the normal {row:?} has length {}, not 1", normal.norm()),
                });
            }
            faces.push(Face {
                normal,
                offset_m: row[3],
            });
        }
        Ok(ReachabilityPolyhedron { faces })
    }

    /// The faces as `[nx, ny, nz, b]` rows.
    pub fn rows(&self) -> Vec<[f64; 4]> {
        self.faces
            .iter()
            .map(|f| [f.normal.x, f.normal.y, f.normal.z, f.offset_m])
            .collect()
    }

    /// The vertices: every point where three face planes meet inside all the others (to
    /// 1e-9 m; a vertex where more than three meet comes once per triple).
    pub fn vertices(&self) -> Vec<Vector3<f64>> {
        let mut vertices = Vec::new();
        let n = self.faces.len();
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let [a, b, c] = [self.faces[i], self.faces[j], self.faces[k]];
                    let m = nalgebra::Matrix3::from_rows(&[
                        a.normal.transpose(),
                        b.normal.transpose(),
                        c.normal.transpose(),
                    ]);
                    let Some(inverse) = m.try_inverse() else {
                        continue;
                    };
                    if m.determinant().abs() < 1e-9 {
                        continue;
                    }
                    let v = inverse * Vector3::new(a.offset_m, b.offset_m, c.offset_m);
                    if self.margin_m(&v) >= -VERTEX_TOLERANCE_M {
                        vertices.push(v);
                    }
                }
            }
        }
        vertices
    }

    /// The cut of the polyhedron by the plane at lateral offset `y_m` (Fig. 3.2's sagittal
    /// view): its `(x, z)` vertices in order, counter-clockwise (empty when the plane misses
    /// it). Each face is a half-plane `n_x x + n_z z <= b - n_y y`; a face parallel to the
    /// plane excludes everything or nothing.
    pub fn sagittal_cut(&self, y_m: f64) -> Vec<[f64; 2]> {
        // Start from a square that holds every bounded cut (the faces bound it within metres).
        const HALF_M: f64 = 10.0;
        let mut polygon = vec![
            [-HALF_M, -HALF_M],
            [HALF_M, -HALF_M],
            [HALF_M, HALF_M],
            [-HALF_M, HALF_M],
        ];
        for face in &self.faces {
            let (a, c) = (face.normal.x, face.normal.z);
            let b = face.offset_m - face.normal.y * y_m;
            polygon = clip(&polygon, a, c, b);
            if polygon.is_empty() {
                break;
            }
        }
        polygon
    }

    /// Signed distance of `point` inside the nearest face plane, metres (negative outside).
    pub fn margin_m(&self, point: &Vector3<f64>) -> f64 {
        self.faces
            .iter()
            .map(|f| f.offset_m - f.normal.dot(point))
            .fold(f64::INFINITY, f64::min)
    }
}

/// Sutherland-Hodgman: the part of `polygon` where `a x + c z <= b`.
fn clip(polygon: &[[f64; 2]], a: f64, c: f64, b: f64) -> Vec<[f64; 2]> {
    let inside = |p: &[f64; 2]| a * p[0] + c * p[1] <= b;
    let mut out = Vec::with_capacity(polygon.len() + 1);
    for (i, p) in polygon.iter().enumerate() {
        let q = &polygon[(i + 1) % polygon.len()];
        let (pin, qin) = (inside(p), inside(q));
        if pin {
            out.push(*p);
        }
        if pin != qin {
            let (fp, fq) = (a * p[0] + c * p[1] - b, a * q[0] + c * q[1] - b);
            let t = fp / (fp - fq);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
    out
}

#[cfg(test)]
#[path = "reachability_tests.rs"]
mod tests;
