//! The vertical CoM motion of chapter 3 (3.1)/(3.5)/(3.16) in closed loop: a scenario's
//! `[vertical]` table over the robot's; on the ideal plant every 5 ms row obeys `cop = com -
//! c^z / (c̈^z + g) com_acc` to 1e-6 and the walk is stable, with the CoP inside the support;
//! on the realistic tracker plant (its pendulum following the referenced height, (3.5)) the
//! walk is stable with the realized CoP inside the soles; a bad `[vertical]` key is a typed
//! error that names it.

use crate::common;

use walkgen::robot::{ModelKind, RobotFile};
use walkgen::sim::record::SupportLabel;
use walkgen::sim::{Scenario, ScenarioError};

/// [`common::ramped_walk_text`] at `vx` under the height profile `vertical` (a `[vertical]`
/// table's keys).
fn walk(vx: f64, vertical: &str) -> String {
    format!("{}[vertical]\n{vertical}\n", common::ramped_walk_text(vx))
}

/// The extremes of (3.16): 0.80 m at the redirection instants, 0.85 m mid single support,
/// 0.1 m/s there.
const PROFILE: &str =
    "double_support_height_m = 0.80\nsingle_support_height_m = 0.85\nredirection_speed_m_s = 0.1";

#[test]
fn a_varying_profile_walks_on_the_ideal_plant_and_every_row_obeys_3_5() {
    for vx in [0.2, 0.3] {
        let (scenario, robot, r) = common::run_text(&walk(vx, PROFILE));
        assert!(!robot.vertical.is_flat(robot.com_height_m));
        assert!(r.qp_failures.is_empty(), "{vx} m/s: {:?}", r.qp_failures);
        common::check_cop(&robot, &r, 20);
        // cop = com - c^z/(c''^z + g) com_acc at every row, and the jerk integration.
        common::check_dynamics(&robot, &r, &[]);
        common::check_feet(&robot, &r);
        common::check_ends_standing(&robot, &r);
        let v = common::mean_velocity(&r, 0.005, 4.0, 8.0);
        // The rows carry the profile: lowest in double support, highest in single support.
        let band = |double: bool| {
            r.rows
                .iter()
                .filter(|row| row.t_s > 2.0 && row.t_s < 8.0)
                .filter(|row| (row.support == SupportLabel::Double) == double)
                .map(|row| row.com_m[2])
                .fold((f64::INFINITY, 0.0_f64), |(lo, hi), z| {
                    (lo.min(z), hi.max(z))
                })
        };
        let (ds, ss) = (band(true), band(false));
        assert!(
            ds.0 < ss.0 && ds.1 <= ss.1,
            "{vx} m/s: DS {ds:?}, SS {ss:?}"
        );
        assert!((ss.1 - 0.85).abs() < 1e-9, "{vx} m/s: {ss:?}");
        let vz = r
            .rows
            .iter()
            .map(|row| row.com_vel_m_s[2].abs())
            .fold(0.0, f64::max);
        let az = r
            .rows
            .iter()
            .map(|row| row.com_acc_m_s2[2])
            .fold(0.0, f64::min);
        eprintln!(
            "vertical profile, ideal plant, {vx} m/s: mean speed {:.3} m/s, {} steps, min CoP margin {:.4} m, min capture margin {:.4} m, c^z {:.4}..{:.4} m, |c'^z| <= {vz:.3} m/s, c''^z >= {az:.3} m/s^2",
            v.x,
            r.footsteps.len(),
            r.min_cop_margin_m,
            r.min_capture_margin_m,
            ds.0,
            ss.1,
        );
        assert!(
            r.footsteps.len() > 8,
            "{vx} m/s: {} steps",
            r.footsteps.len()
        );
        assert!((v.x - vx).abs() < 0.1 * vx, "{vx} m/s: walked at {v:?}");
        assert_eq!(scenario.vertical.double_support_height_m, Some(0.80));
    }
}

#[test]
fn a_varying_profile_walks_on_the_tracker_plant() {
    for vx in [0.2, 0.3] {
        let text = walk(vx, PROFILE);
        let path = common::root().join("scenarios/inline.toml");
        let scenario = Scenario::parse(&text, &path).expect("parses");
        let file = RobotFile::read(&common::root().join("robots/hrp2.toml")).expect("reads");
        let mut robot = file.resolve().expect("resolves");
        robot.vertical = scenario
            .vertical_profile(&path, &file, file.model.kind)
            .expect("profile");
        let run = common::run_on_tracker(&scenario, &robot);
        common::check_tracked_walk(&run, &format!("{vx} m/s"));
        // The referenced height reached the plant's rows.
        let z: Vec<f64> = run.sim.rows.iter().map(|row| row.com_m[2]).collect();
        let (lo, hi) = z
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(a, b), &v| (a.min(v), b.max(v)));
        eprintln!(
            "vertical profile, tracker plant, {vx} m/s: {} steps, realized CoP margin {:.4} m, capture margin {:.4} m, tracking {:?}, c^z {lo:.4}..{hi:.4} m",
            run.sim.footsteps.len(),
            run.sim.min_cop_margin_m,
            run.plant.min_capture_margin_m,
            run.tracking
        );
        assert!(lo < 0.80 && (hi - 0.85).abs() < 1e-9, "{lo} {hi}");
        assert!(run.sim.footsteps.len() > 8, "{vx} m/s");
        assert_eq!(
            run.mode,
            walkgen::msg::mode::STANDING,
            "{vx} m/s: not standing"
        );
    }
}

#[test]
fn bad_profile_keys_are_typed_errors_naming_the_key() {
    let path = common::root().join("scenarios/inline.toml");
    let file = RobotFile::read(&common::root().join("robots/hrp2.toml")).expect("reads");
    let key_of = |vertical: &str, kind: ModelKind| {
        let scenario = Scenario::parse(&walk(0.2, vertical), &path).expect("parses");
        match scenario.vertical_profile(&path, &file, kind) {
            Err(ScenarioError::Invalid { key, reason, .. }) => {
                assert!(!reason.is_empty());
                key
            }
            other => panic!("{vertical}: {other:?}"),
        }
    };
    let point = ModelKind::PointMass;
    assert_eq!(
        key_of("double_support_height_m = 0.5", point),
        "vertical.double_support_height_m"
    );
    assert_eq!(
        key_of("single_support_height_m = 0.95", point),
        "vertical.single_support_height_m"
    );
    assert_eq!(
        key_of(
            "double_support_height_m = 0.85\nsingle_support_height_m = 0.80",
            point
        ),
        "vertical.single_support_height_m"
    );
    assert_eq!(
        key_of("redirection_speed_m_s = -0.05", point),
        "vertical.redirection_speed_m_s"
    );
    // So fast a redirection that the CoM would fall faster than gravity in single support.
    assert!(
        key_of("redirection_speed_m_s = 3.0", point).starts_with("vertical."),
        "a fall faster than gravity names a vertical key"
    );
    // The three-mass CoP takes no height profile.
    assert_eq!(key_of(PROFILE, ModelKind::ThreeMass), "vertical");
    // Unknown keys are refused by the parser.
    let err = Scenario::parse(&walk(0.2, "height_m = 0.8"), &path).unwrap_err();
    assert!(err.to_string().contains("height_m"), "{err}");
    // The robot file's table is checked the same way, naming the key in the robot file.
    let mut bad = file.clone();
    bad.vertical.redirection_speed_m_s = Some(-1.0);
    let err = bad.validate().unwrap_err().to_string();
    assert!(err.contains("vertical.redirection_speed_m_s"), "{err}");
}
