//! The mass identification of the three-point-mass model (thesis (3.29)-(3.32),
//! `walkgen identify`) on the multi-body plant: on the motion of a real walk whose CoP is
//! replaced by a three-mass model's with known masses it recovers them; on the thesis scenario
//! the identified masses predict the realized CoP no worse than the robot file's (URDF) masses
//! and better than the point mass, and sum to the robot's mass; a scenario that does not walk
//! is refused with its reason.

use std::path::PathBuf;

use walkgen::identify::{CopSample, IdentifyError, identify};
use walkgen::sim::identify::{IdentifyRunError, identify_scenario};
use walkgen::three_mass::{CopModel, ThreeMass};

use crate::common;

fn hrp2() -> PathBuf {
    common::root().join("robots/hrp2.toml")
}

#[test]
fn the_thesis_scenario_identifies_masses_that_fit_the_realized_cop() {
    let scenario = common::root().join("scenarios/thesis-2.3.1.toml");
    let report = identify_scenario(&scenario, Some(&hrp2())).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("{}", report.text());
    let (id, before) = (report.identified.model, report.before);
    // The constraints: legs equal (one leg mass), the sum the robot's mass.
    assert!(
        (id.mass_kg() - report.mass_kg).abs() <= 1e-12 * report.mass_kg,
        "{} vs {}",
        id.mass_kg(),
        report.mass_kg
    );
    assert_eq!(id.leg_height_m, before.leg_height_m);
    assert!(report.identified.samples > 3000, "{report:?}");
    assert_eq!(report.unrealizable_references, 0);
    // The fit minimizes the summed squares of both axes: no worse than the URDF's masses
    // there, and better than the point mass on each axis.
    let sq = |e: &walkgen::identify::CopError| e.rms_m[0].powi(2) + e.rms_m[1].powi(2);
    assert!(
        sq(&report.after_error) <= sq(&report.before_error),
        "{report:?}"
    );
    for k in 0..2 {
        assert!(
            report.after_error.rms_m[k] < 0.8 * report.point_mass.rms_m[k],
            "axis {k}: {:?} vs point mass {:?}",
            report.after_error,
            report.point_mass
        );
    }
    // The effective leg mass is a part of the leg's links.
    assert!(id.leg_mass_kg > 0.0 && id.leg_mass_kg < report.urdf_leg_mass_kg[0]);
    let snippet = report.snippet();
    let table: toml::Table = snippet.parse().expect("the snippet is TOML");
    assert_eq!(
        table["model"]["leg_mass_kg"].as_float(),
        Some(id.leg_mass_kg)
    );
}

#[test]
fn known_masses_are_recovered_from_the_motion_of_a_walk() {
    // The samples of the thesis walk, their realized CoP replaced by the CoP a three-mass
    // model with known masses predicts for that motion.
    let scenario =
        walkgen::sim::Scenario::load(&common::root().join("scenarios/thesis-2.3.1.toml"))
            .expect("scenario");
    let robot = walkgen::robot::Robot::load(&hrp2()).expect("robot");
    let mut setup = walkgen::sim::TrackerSetup::of(&scenario, &robot).expect("setup");
    setup.plant.body = walkgen::fake_robot::PlantBody::MultiBody;
    let body = walkgen::fake_robot::WholeBody::load(&hrp2(), &robot).expect("body");
    let mut solver = scenario.build_solver(&robot);
    let run = walkgen::sim::run_tracked(
        &scenario,
        &robot,
        &setup,
        Some(body),
        solver.as_mut(),
        &mut |_, _| {},
    );
    let samples = run.cop_samples.expect("multi-body samples");
    let (mass, h) = (robot.mass_kg, robot.com_height_m);
    for leg in [1.0, 4.2, 9.0] {
        let truth = ThreeMass {
            waist_mass_kg: mass - 2.0 * leg,
            leg_mass_kg: leg,
            leg_height_m: 0.21,
        };
        let synthetic: Vec<CopSample> = samples
            .iter()
            .map(|s| CopSample {
                realized_cop_m: s.predicted_cop_m(&CopModel::ThreeMass(truth), h),
                ..*s
            })
            .collect();
        let id = identify(&synthetic, mass, h, 0.21).expect("identifies");
        assert!(
            (id.model.leg_mass_kg - leg).abs() < 1e-9,
            "{leg} kg: {:?}",
            id.model
        );
        assert!((id.model.waist_mass_kg - truth.waist_mass_kg).abs() < 1e-9);
    }
}

#[test]
fn a_scenario_that_does_not_walk_is_refused() {
    let dir = std::env::temp_dir().join(format!("walkgen-identify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let standing = dir.join("standing.toml");
    std::fs::write(&standing, "duration_s = 3.0\n").expect("writes");
    let error = identify_scenario(&standing, Some(&hrp2())).expect_err("standing still");
    assert!(
        matches!(
            error,
            IdentifyRunError::Identify {
                source: IdentifyError::NotWalking { .. },
                ..
            }
        ),
        "{error:?}"
    );
    assert!(error.to_string().contains("does not walk"), "{error}");
    let short = dir.join("short.toml");
    std::fs::write(&short, "duration_s = 0.1\n").expect("writes");
    let error = identify_scenario(&short, Some(&hrp2())).expect_err("too short");
    assert!(
        matches!(
            error,
            IdentifyRunError::Identify {
                source: IdentifyError::TooFewSamples { .. },
                ..
            }
        ),
        "{error:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
