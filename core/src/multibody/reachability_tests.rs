//! The polyhedra of `robots/hrp2.urdf`: every comfortable sample inside, each face touching
//! one, half-sitting well inside, every point of the polyhedron reachable within the URDF's
//! limits, the two legs mirrored, bad settings named.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::super::tests::{Rng, hrp2};
use super::*;
use crate::multibody::{MultiBodyState, WaistIteration};

/// Coarser than the default, for the tests' time: 2 cm.
fn settings() -> ComfortSettings {
    ComfortSettings {
        grid_step_m: 0.02,
        ..ComfortSettings::default()
    }
}

/// The samples and the conservative polyhedron of `foot` (checks seeded 1).
fn polyhedron(
    h: &super::super::tests::Hrp2,
    foot: Foot,
) -> (Vec<Vector3<f64>>, ReachabilityPolyhedron) {
    let samples = comfortable_coms(&h.model, &h.half_sitting, foot, &settings()).expect("samples");
    let (p, _) = fit_conservative(&h.model, &h.half_sitting, foot, &samples, 1).expect("fits");
    (samples, p)
}

#[test]
fn every_comfortable_sample_is_inside_and_every_face_touches_one() {
    let h = hrp2();
    let (samples, p) = polyhedron(&h, Foot::Left);
    assert!(samples.len() > 1000, "{} samples", samples.len());
    assert!((8..=16).contains(&p.faces.len()), "{} faces", p.faces.len());
    for s in &samples {
        assert!(
            p.margin_m(s) >= -1e-12,
            "{s:?} outside by {}",
            -p.margin_m(s)
        );
    }
    for (k, face) in p.faces.iter().enumerate() {
        let touching = samples
            .iter()
            .map(|s| (face.offset_m - face.normal.dot(s)).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            touching < 1e-12,
            "face {k} is {touching} m off every sample"
        );
    }
}

#[test]
fn half_sitting_is_well_inside_the_polyhedron_of_either_foot() {
    let h = hrp2();
    let mut state = MultiBodyState::new(&h.model);
    h.model
        .forward_kinematics(&Isometry3::identity(), &h.half_sitting, &mut state);
    let com = h.model.com_m(&state);
    for foot in [Foot::Left, Foot::Right] {
        let sole = state.links[h.model.leg(foot).expect("legs").sole_link].pose;
        let (_, p) = polyhedron(&h, foot);
        let in_sole = sole.inverse_transform_point(&com.into()).coords;
        let margin = p.margin_m(&in_sole);
        assert!(
            margin > 0.01,
            "{foot:?}: half-sitting CoM {in_sole:?} margin {margin}"
        );
    }
}

#[test]
fn every_point_of_the_polyhedron_is_reachable_within_the_urdf_limits() {
    let h = hrp2();
    let (samples, p) = polyhedron(&h, Foot::Left);
    // Other points than the fit's checks (seed 15, not 1).
    let (lo, hi) = samples.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), s| (lo.inf(s), hi.sup(s)),
    );
    let mut rng = Rng(15);
    let mut state = MultiBodyState::new(&h.model);
    let sole = Isometry3::identity();
    let (mut tried, mut unreachable) = (0, Vec::new());
    while tried < 2000 {
        let c = Vector3::new(
            rng.uniform(lo.x, hi.x),
            rng.uniform(lo.y, hi.y),
            rng.uniform(lo.z, hi.z),
        );
        if p.margin_m(&c) < 0.0 {
            continue;
        }
        tried += 1;
        let mut q = h.half_sitting.clone();
        let realized = h.model.waist_for_com(
            &c,
            &UnitQuaternion::identity(),
            [Some(&sole), None],
            &mut q,
            &mut state,
            WaistIteration::default(),
        );
        if let Err(e) = realized {
            unreachable.push((c, e));
        }
    }
    assert!(
        unreachable.is_empty(),
        "{} of {tried} points inside are unreachable, e.g. {:?}",
        unreachable.len(),
        &unreachable[..unreachable.len().min(3)]
    );
}

#[test]
fn the_two_legs_polyhedra_are_mirror_images() {
    let h = hrp2();
    let (left, right) = (polyhedron(&h, Foot::Left).1, polyhedron(&h, Foot::Right).1);
    assert_eq!(left.faces.len(), right.faces.len());
    let mirrored = |n: &Vector3<f64>| Vector3::new(n.x, -n.y, n.z);
    for l in &left.faces {
        let r = right
            .faces
            .iter()
            .find(|r| (r.normal - mirrored(&l.normal)).norm() < 1e-12)
            .expect("a mirrored face");
        assert!(
            (r.offset_m - l.offset_m).abs() < 1e-9,
            "{:?}: left {} right {}",
            l.normal,
            l.offset_m,
            r.offset_m
        );
    }
}

#[test]
fn bad_settings_and_faces_are_named() {
    let h = hrp2();
    let bad = [
        (
            ComfortSettings {
                knee_min_rad: -0.1,
                ..settings()
            },
            "comfort.knee_min_rad",
        ),
        (
            ComfortSettings {
                knee_max_rad: 0.01,
                ..settings()
            },
            "comfort.knee_max_rad",
        ),
        (
            ComfortSettings {
                joint_margin_rad: f64::NAN,
                ..settings()
            },
            "comfort.joint_margin_rad",
        ),
        (
            ComfortSettings {
                grid_step_m: 0.5,
                ..settings()
            },
            "comfort.grid_step_m",
        ),
    ];
    for (s, key) in bad {
        let e = comfortable_coms(&h.model, &h.half_sitting, Foot::Left, &s).unwrap_err();
        assert!(e.to_string().starts_with(key), "{e}");
    }
    // A margin that leaves no comfortable knee: too few samples, said so.
    let none = ComfortSettings {
        joint_margin_rad: 1.5,
        ..settings()
    };
    let e = comfortable_coms(&h.model, &h.half_sitting, Foot::Left, &none).unwrap_err();
    assert!(
        matches!(e, ReachabilityError::TooFewSamples { found: 0, .. }),
        "{e}"
    );
    let e = comfortable_coms(&h.model, &h.half_sitting[1..], Foot::Left, &settings()).unwrap_err();
    assert!(matches!(e, ReachabilityError::Posture { .. }), "{e}");
    let e = ReachabilityPolyhedron::from_rows(&[[1.0, 0.0, 0.0, 0.1], [0.5, 0.0, 0.0, 0.1]])
        .unwrap_err();
    assert!(e.to_string().starts_with("face 1: "), "{e}");
    let e = ReachabilityPolyhedron::from_rows(&[[1.0, 0.0, 0.0, f64::INFINITY]]).unwrap_err();
    assert!(e.to_string().starts_with("face 0: "), "{e}");
}

#[test]
fn the_sagittal_cut_is_the_polyhedron_in_that_plane() {
    let h = hrp2();
    let (samples, p) = polyhedron(&h, Foot::Left);
    let cut_area = |c: &[[f64; 2]]| {
        (0..c.len())
            .map(|i| {
                let (a, b) = (c[i], c[(i + 1) % c.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            / 2.0
    };
    let y = -0.095;
    let cut = p.sagittal_cut(y);
    assert!(cut.len() >= 4, "{cut:?}");
    // Every vertex is on the polyhedron (inside every face, on at least one).
    for v in &cut {
        let m = p.margin_m(&Vector3::new(v[0], y, v[1]));
        assert!(m.abs() < 1e-9, "{v:?}: margin {m}");
    }
    // Counter-clockwise and convex: every turn is to the left.
    for i in 0..cut.len() {
        let [a, b, c] = [cut[i], cut[(i + 1) % cut.len()], cut[(i + 2) % cut.len()]];
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        assert!(cross >= -1e-12, "turn {i}: {cross}");
    }
    // Its area is that of the samples' slice at least (their hull in that plane is inside),
    // and a plane beside the polyhedron misses it.
    let near: Vec<_> = samples.iter().filter(|s| (s.y - y).abs() < 0.005).collect();
    assert!(near.len() > 20, "{} samples near the plane", near.len());
    let area = cut_area(&cut);
    let (xs, zs) = (
        near.iter()
            .map(|s| s.x)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            }),
        near.iter()
            .map(|s| s.z)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            }),
    );
    assert!(area > 0.25 * (xs.1 - xs.0) * (zs.1 - zs.0), "area {area}");
    assert!(p.sagittal_cut(1.0).is_empty());
}
