//! The shipped robot files load with the expected HRP-2 figures, and every kind of broken robot
//! file is rejected with a message that names the file and the key at fault.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use walkgen::geometry::Vec2;
use walkgen::robot::{Foot, Robot, RobotError, RobotFile, UrdfSummary};

fn robots_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")
}

fn shipped_toml() -> String {
    std::fs::read_to_string(robots_dir().join("hrp2.toml")).expect("robots/hrp2.toml is readable")
}

fn shipped_urdf() -> String {
    std::fs::read_to_string(robots_dir().join("hrp2.urdf")).expect("robots/hrp2.urdf is readable")
}

/// A fresh directory for one test.
fn scratch_dir(test: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("walkgen-robot-files-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir can be created");
    dir
}

/// Writes `toml` (and `urdf`) into a fresh directory and loads the robot.
fn load_with(test: &str, toml: &str, urdf: &str) -> (PathBuf, Result<Robot, RobotError>) {
    let dir = scratch_dir(test);
    std::fs::write(dir.join("hrp2.urdf"), urdf).expect("write URDF");
    let path = dir.join("hrp2.toml");
    std::fs::write(&path, toml).expect("write TOML");
    let result = Robot::load(&path);
    // The error keeps only the path names, so the files can go now.
    let _ = std::fs::remove_dir_all(&dir);
    (path, result)
}

/// Loads a TOML edited by `edit` next to the shipped URDF; expects an error and returns its
/// message after checking it names the TOML file and `key`.
fn expect_error(test: &str, edit: impl Fn(&str) -> String, key: &str) -> String {
    let toml = edit(&shipped_toml());
    assert_ne!(toml, shipped_toml(), "{test}: the edit changed nothing");
    let (path, result) = load_with(test, &toml, &shipped_urdf());
    let message = match result {
        Ok(_) => panic!("{test}: the broken file was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(
        message.contains(&path.display().to_string()),
        "{test}: message does not name {}: {message}",
        path.display()
    );
    assert!(
        message.contains(key),
        "{test}: message does not name `{key}`: {message}"
    );
    message
}

/// Replaces exactly one line starting with `prefix`.
fn replace_line(text: &str, prefix: &str, new_line: &str) -> String {
    let mut found = 0;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with(prefix) {
                found += 1;
                new_line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert_eq!(found, 1, "expected one line starting with {prefix:?}");
    out.join("\n") + "\n"
}

#[test]
fn shipped_hrp2_loads_with_published_figures() {
    let robot = Robot::load(&robots_dir().join("hrp2.toml")).expect("robots/hrp2.toml loads");
    assert_eq!(robot.name, "hrp2");
    assert!(
        (robot.sole.length_m - 0.2172).abs() < 1e-9,
        "{:?}",
        robot.sole
    );
    assert!(
        (robot.sole.width_m - 0.138).abs() < 1e-9,
        "{:?}",
        robot.sole
    );
    assert!(robot.sole.center_offset_m.norm() < 1e-9, "{:?}", robot.sole);
    assert!(
        (robot.sole.ankle_height_m - 0.105).abs() < 1e-9,
        "{:?}",
        robot.sole
    );
    assert!((robot.cop_margin_m - 0.03).abs() < 1e-12);
    assert!((robot.mass_kg - 58.0).abs() < 2.0, "mass {}", robot.mass_kg);
    assert!((robot.com_height_m - 0.814).abs() < 1e-12);
    let com = robot.half_sitting_com_m;
    assert!((com[2] - 0.814).abs() < 0.03 * 0.814, "CoM {com:?}");
    assert!(com[0].abs() < 0.01 && com[1].abs() < 1e-9, "CoM {com:?}");
    assert!(
        (robot.feet_distance_m - 0.19).abs() < 1e-3,
        "{}",
        robot.feet_distance_m
    );
    assert_eq!(robot.timing.horizon_samples, 16);
    assert!((robot.timing.sample_period_s - 0.1).abs() < 1e-12);
    // -30 and +45 degrees, to the 6 decimals of the file.
    assert!((robot.hip_yaw.lower_rad + std::f64::consts::FRAC_PI_6).abs() < 1e-6);
    assert!((robot.hip_yaw.upper_rad - std::f64::consts::FRAC_PI_4).abs() < 1e-6);
    assert!((robot.hip_yaw.acceleration_rad_s2 - 1.0).abs() < 1e-12);
    // Without `max_feet_angle_deg` and `max_feet_opening_deg`, the collision-free angles of
    // the soles at the inner edge of the step polygon (0.20 m), 1 cm apart: 37.7 degrees,
    // the same both ways (the URDF sole is centred under the ankle).
    let free = robot.sole.collision_free_angles(0.20, 0.01).unwrap();
    assert_eq!(robot.feet_angle(), free);
    assert!(
        (free.together_rad.to_degrees() - 37.7).abs() < 0.05,
        "{free:?}"
    );
    assert_eq!(free.apart_rad, free.together_rad);
    assert_eq!(robot.constraints.swing_speed_max_m_s, None);
    // The step polygon: (0, -0.30) is inside for a left support, (0, +0.30) for a right one.
    assert!(
        robot
            .step_polygon(Foot::Left)
            .contains(Vec2::new(0.0, -0.30), 0.0)
    );
    assert!(
        robot
            .step_polygon(Foot::Right)
            .contains(Vec2::new(0.0, 0.30), 0.0)
    );
    assert!(
        !robot
            .step_polygon(Foot::Left)
            .contains(Vec2::new(0.0, 0.30), 0.0)
    );
    // CoP rectangle shrunk by the margin.
    let sole = robot.sole.polygon(Foot::Left, robot.cop_margin_m);
    assert!(sole.contains(Vec2::new(0.0786, 0.039), 1e-9));
    assert!(!sole.contains(Vec2::new(0.08, 0.0), 0.0));
}

#[test]
fn shipped_urdf_reproduces_the_half_sitting_waist_height() {
    let file = RobotFile::read(&robots_dir().join("hrp2.toml")).expect("parses");
    let summary = UrdfSummary::load(&file.urdf_path(), &file.half_sitting).expect("FK");
    assert_eq!(summary.root_link, "waist");
    for sole in ["l_sole", "r_sole"] {
        let t = summary.frame(sole).expect("sole frame").translation.vector;
        // [SOT] free-flyer z 0.648702 in half-sitting; ankles 0.00949 m ahead of the waist.
        assert!((t.z + 0.648702).abs() < 1e-5, "{sole}: {t:?}");
        assert!((t.x - 0.00949).abs() < 1e-4, "{sole}: {t:?}");
    }
    // All twelve leg joints are movable.
    for side in ["l", "r"] {
        for j in ["hip_y", "hip_r", "hip_p", "knee", "ankle_p", "ankle_r"] {
            let name = format!("{side}_{j}");
            assert!(summary.movable_joints.contains(&name), "{name} missing");
        }
    }
}

#[test]
fn two_link_chain_forward_kinematics() {
    let dir = scratch_dir("two_link_fk");
    let path = dir.join("chain.urdf");
    let urdf = r#"<robot name="chain">
      <link name="base"/>
      <link name="a"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <link name="b"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
        <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <joint name="j2" type="revolute"><origin xyz="1 0 0"/><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
    </robot>"#;
    std::fs::write(&path, urdf).expect("write URDF");
    let h = std::f64::consts::FRAC_PI_2;
    let q = BTreeMap::from([("j1".to_string(), h), ("j2".to_string(), h)]);
    let s = UrdfSummary::load(&path, &q).expect("FK");
    // Planar arm: link a along +y (j1 = 90 deg), link b along -x (j1 + j2 = 180 deg).
    let b = s.frame("b").expect("b").translation.vector;
    assert!((b.x - 0.0).abs() < 1e-12 && (b.y - 1.0).abs() < 1e-12 && b.z.abs() < 1e-12);
    // CoM: a at (0, 0.5), b at (-0.5, 1).
    assert!((s.com_m[0] + 0.25).abs() < 1e-12 && (s.com_m[1] - 0.75).abs() < 1e-12);
    assert!((s.mass_kg - 2.0).abs() < 1e-12);
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------- error kinds

#[test]
fn missing_file() {
    let dir = scratch_dir("missing_file");
    let path = dir.join("absent.toml");
    let e = Robot::load(&path).unwrap_err();
    assert!(matches!(e, RobotError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains(&path.display().to_string()), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn toml_syntax_error_gives_the_line() {
    let m = expect_error(
        "syntax",
        |t| replace_line(t, "cop_margin_m", "cop_margin_m = = 0.03"),
        "cop_margin_m",
    );
    assert!(m.contains("line"), "{m}");
}

#[test]
fn unknown_top_level_key() {
    expect_error(
        "unknown_top",
        |t| format!("sole_length_m = 0.2\n{t}"),
        "sole_length_m",
    );
}

#[test]
fn unknown_key_in_a_table() {
    expect_error(
        "unknown_table",
        |t| t.replace("[timing]\n", "[timing]\nstep_period_s = 0.8\n"),
        "step_period_s",
    );
}

#[test]
fn missing_required_key() {
    expect_error(
        "missing_key",
        |t| replace_line(t, "com_height_m", ""),
        "com_height_m",
    );
}

#[test]
fn wrong_value_type() {
    expect_error(
        "wrong_type",
        |t| replace_line(t, "horizon_samples", "horizon_samples = \"sixteen\""),
        "horizon_samples",
    );
}

#[test]
fn non_finite_value() {
    let m = expect_error(
        "nan",
        |t| replace_line(t, "com_height_m", "com_height_m = nan"),
        "`com_height_m`",
    );
    assert!(m.contains("finite"), "{m}");
}

#[test]
fn non_positive_values() {
    expect_error(
        "zero_swing",
        |t| replace_line(t, "swing_height_m", "swing_height_m = 0.0"),
        "`swing_height_m`",
    );
    expect_error(
        "negative_control",
        |t| replace_line(t, "control_period_s", "control_period_s = -0.005"),
        "`timing.control_period_s`",
    );
    expect_error(
        "zero_velocity",
        |t| replace_line(t, "velocity_rad_s", "velocity_rad_s = 0.0"),
        "`hip_yaw.velocity_rad_s`",
    );
    expect_error(
        "zero_jerk",
        |t| replace_line(t, "jerk =", "jerk = 0.0"),
        "`weights.jerk`",
    );
    expect_error(
        "zero_forward_limit",
        |t| replace_line(t, "max_forward_m_s", "max_forward_m_s = 0.0"),
        "`command_limits.max_forward_m_s`",
    );
    expect_error(
        "nan_yaw_acceleration",
        |t| {
            replace_line(
                t,
                "yaw_acceleration_rad_s2",
                "yaw_acceleration_rad_s2 = nan",
            )
        },
        "`command_limits.yaw_acceleration_rad_s2`",
    );
    expect_error(
        "unknown_limit",
        |t| t.replace("[command_limits]\n", "[command_limits]\nmax_speed = 1.0\n"),
        "max_speed",
    );
    expect_error(
        "zero_opening",
        |t| {
            t.replace(
                "max_feet_angle_deg = 5.0\n",
                "max_feet_angle_deg = 5.0\nmax_feet_opening_deg = -1.0\n",
            )
        },
        "`max_feet_opening_deg`",
    );
    expect_error(
        "huge_opening",
        |t| {
            t.replace(
                "max_feet_angle_deg = 5.0\n",
                "max_feet_angle_deg = 5.0\nmax_feet_opening_deg = 200.0\n",
            )
        },
        "`max_feet_opening_deg`",
    );
    expect_error(
        "colliding_step_polygon",
        |t| {
            t.replace(
                "y_m = [-0.20, -0.30, -0.40, -0.30, -0.20]",
                "y_m = [-0.10, -0.30, -0.40, -0.30, -0.10]",
            )
        },
        "`step_polygon.y_m`",
    );
    expect_error(
        "negative_clearance",
        |t| t.replace("sole_clearance_m = 0.01", "sole_clearance_m = -0.01"),
        "`sole_clearance_m`",
    );
    expect_error(
        "zero_swing_speed",
        |t| t.replace("# swing_speed_max_m_s = 1.0", "swing_speed_max_m_s = 0.0"),
        "`constraints.swing_speed_max_m_s`",
    );
}

#[test]
fn negative_margin() {
    expect_error(
        "negative_margin",
        |t| replace_line(t, "cop_margin_m", "cop_margin_m = -0.01"),
        "`cop_margin_m`",
    );
}

#[test]
fn margin_too_large_for_the_sole_width() {
    let toml = replace_line(&shipped_toml(), "cop_margin_m", "cop_margin_m = 0.08");
    let (path, result) = load_with("margin_width", &toml, &shipped_urdf());
    let e = result.unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: key `cop_margin_m`: must be smaller than half the sole width (0.069 m), got 0.08",
            path.display()
        )
    );
    assert_eq!(e.key(), Some("cop_margin_m"));
}

#[test]
fn margin_too_large_for_the_sole_length() {
    // A sole longer across than along: 0.10 m long, 0.30 m wide.
    let urdf = shipped_urdf().replace(
        "<box size=\"0.2172 0.138 0.01\"/>",
        "<box size=\"0.1 0.3 0.01\"/>",
    );
    assert_ne!(urdf, shipped_urdf());
    let toml = replace_line(&shipped_toml(), "cop_margin_m", "cop_margin_m = 0.06");
    let (path, result) = load_with("margin_length", &toml, &urdf);
    let m = result.unwrap_err().to_string();
    assert!(m.contains(&path.display().to_string()), "{m}");
    assert!(
        m.contains("`cop_margin_m`") && m.contains("half the sole length (0.05 m)"),
        "{m}"
    );
}

#[test]
fn durations_must_be_multiples_of_the_sample_period() {
    for (test, prefix, line, key) in [
        (
            "ss",
            "single_support_s",
            "single_support_s = 0.75",
            "`timing.single_support_s`",
        ),
        (
            "ds",
            "double_support_s",
            "double_support_s = 0.05",
            "`timing.double_support_s`",
        ),
        (
            "start_ds",
            "start_double_support_s",
            "start_double_support_s = 0.0",
            "`timing.start_double_support_s`",
        ),
        (
            "control",
            "control_period_s",
            "control_period_s = 0.003",
            "`timing.sample_period_s`",
        ),
    ] {
        expect_error(test, |t| replace_line(t, prefix, line), key);
    }
}

#[test]
fn horizon_and_stop_counts() {
    expect_error(
        "horizon",
        |t| replace_line(t, "horizon_samples", "horizon_samples = 1"),
        "`timing.horizon_samples`",
    );
    expect_error(
        "steps_before_stop",
        |t| replace_line(t, "steps_before_stop", "steps_before_stop = 0"),
        "`timing.steps_before_stop`",
    );
}

#[test]
fn bad_step_polygons() {
    expect_error(
        "non_convex",
        |t| replace_line(t, "y_m", "y_m = [-0.20, -0.30, -0.25, -0.30, -0.20]"),
        "`step_polygon`",
    );
    expect_error(
        "two_vertices",
        |t| {
            let t = replace_line(t, "x_m", "x_m = [0.0, 0.1]");
            replace_line(&t, "y_m", "y_m = [-0.2, -0.3]")
        },
        "`step_polygon.x_m`",
    );
    expect_error(
        "lengths_differ",
        |t| replace_line(t, "y_m", "y_m = [-0.20, -0.30, -0.40, -0.30]"),
        "`step_polygon.y_m`",
    );
}

#[test]
fn clockwise_step_polygon_is_accepted() {
    let toml = replace_line(
        &shipped_toml(),
        "x_m",
        "x_m = [0.28, 0.20, 0.00, -0.20, -0.28]",
    );
    let (_, result) = load_with("clockwise", &toml, &shipped_urdf());
    let robot = result.expect("a clockwise listing is reversed");
    assert!(
        robot
            .step_polygon(Foot::Left)
            .contains(Vec2::new(0.0, -0.30), 0.0)
    );
}

#[test]
fn hip_yaw_lower_not_below_upper() {
    expect_error(
        "hip_yaw",
        |t| replace_line(t, "lower_rad", "lower_rad = 0.785398"),
        "`hip_yaw.lower_rad`",
    );
}

#[test]
fn urdf_parse_failure() {
    let broken = shipped_urdf().replace("</robot>", "");
    let (path, result) = load_with("urdf_parse", &shipped_toml(), &broken);
    let e = result.unwrap_err();
    assert!(matches!(e, RobotError::Urdf { .. }), "{e:?}");
    let m = e.to_string();
    let urdf = path.with_file_name("hrp2.urdf");
    assert!(m.contains(&urdf.display().to_string()), "{m}");
    assert!(
        m.contains(&path.display().to_string()) && m.contains("`urdf`"),
        "{m}"
    );
}

#[test]
fn urdf_file_missing() {
    let m = expect_error(
        "urdf_missing",
        |t| replace_line(t, "urdf =", "urdf = \"absent.urdf\""),
        "`urdf`",
    );
    assert!(m.contains("absent.urdf"), "{m}");
}

#[test]
fn sole_link_missing() {
    let m = expect_error(
        "missing_link",
        |t| replace_line(t, "left_sole_link", "left_sole_link = \"l_sole_plate\""),
        "`left_sole_link`",
    );
    assert!(m.contains("l_sole_plate") && m.contains("l_sole,"), "{m}");
}

#[test]
fn sole_link_without_box() {
    let urdf = shipped_urdf().replace(
        "<box size=\"0.2172 0.138 0.01\"/>",
        "<cylinder radius=\"0.1\" length=\"0.01\"/>",
    );
    let (path, result) = load_with("no_box", &shipped_toml(), &urdf);
    let m = result.unwrap_err().to_string();
    assert!(m.contains(&path.display().to_string()), "{m}");
    assert!(m.contains("`left_sole_link`") && m.contains("<box>"), "{m}");
}

#[test]
fn com_height_far_from_the_urdf() {
    let m = expect_error(
        "com_height",
        |t| replace_line(t, "com_height_m", "com_height_m = 0.70"),
        "`com_height_m`",
    );
    assert!(m.contains("10 %"), "{m}");
}

#[test]
fn half_sitting_joint_not_in_the_urdf() {
    let m = expect_error(
        "half_sitting_joint",
        |t| t.replace("l_knee = 0.872665", "l_knees = 0.872665"),
        "`half_sitting.l_knees`",
    );
    assert!(m.contains("l_knee,"), "{m}");
}

/// The shipped file with its `[model]` table replaced by `table`.
fn with_model(table: &str) -> String {
    let shipped = shipped_toml();
    let start = shipped
        .find("[model]")
        .expect("hrp2.toml has a [model] table");
    format!("{}{table}\n", &shipped[..start])
}

#[test]
fn the_three_mass_model_defaults_to_the_urdf_legs() {
    use walkgen::three_mass::CopModel;
    let shipped = Robot::load(&robots_dir().join("hrp2.toml")).expect("loads");
    assert_eq!(shipped.model, CopModel::PointMass);
    let (_, robot) = load_with(
        "three_mass_defaults",
        &with_model("[model]\nkind = \"three-mass\""),
        &shipped_urdf(),
    );
    let robot = robot.expect("three-mass loads");
    let CopModel::ThreeMass(m) = robot.model else {
        panic!("{:?}", robot.model)
    };
    eprintln!(
        "default three-mass model: {m:?} (robot {} kg)",
        robot.mass_kg
    );
    assert!((m.mass_kg() - robot.mass_kg).abs() < 1e-9, "{m:?}");
    // An effective mass: more than the foot (1.2 kg with its ankle link), less than the
    // whole leg (7.8 kg), below the knee.
    assert!(m.leg_mass_kg > 1.2 && m.leg_mass_kg < 7.8, "{m:?}");
    assert!(m.leg_height_m > 0.0 && m.leg_height_m < 0.35, "{m:?}");
    // Explicit values, and one of the two masses makes up the rest.
    let (_, robot) = load_with(
        "three_mass_explicit",
        &with_model("[model]\nkind = \"three-mass\"\nleg_mass_kg = 4.0\nleg_height_m = 0.3"),
        &shipped_urdf(),
    );
    let CopModel::ThreeMass(m) = robot.expect("loads").model else {
        panic!()
    };
    assert_eq!((m.leg_mass_kg, m.leg_height_m), (4.0, 0.3));
    assert!((m.waist_mass_kg - (shipped.mass_kg - 8.0)).abs() < 1e-9);
}

#[test]
fn bad_three_mass_values_name_their_key() {
    let total = Robot::load(&robots_dir().join("hrp2.toml"))
        .expect("loads")
        .mass_kg;
    let cases = [
        ("leg_mass_kg = -1.0", "model.leg_mass_kg", "non-negative"),
        ("waist_mass_kg = -40.0", "model.waist_mass_kg", "positive"),
        ("waist_mass_kg = 0.0", "model.waist_mass_kg", "positive"),
        ("leg_mass_kg = nan", "model.leg_mass_kg", "finite"),
        (
            "leg_mass_kg = 40.0",
            "model.leg_mass_kg",
            "less than the URDF mass",
        ),
        (
            "waist_mass_kg = 80.0",
            "model.waist_mass_kg",
            "must not exceed",
        ),
        ("leg_height_m = -0.1", "model.leg_height_m", "non-negative"),
        (
            "leg_height_m = 0.9",
            "model.leg_height_m",
            "below com_height_m",
        ),
    ];
    for (i, (line, key, reason)) in cases.iter().enumerate() {
        let message = expect_error(
            &format!("three_mass_bad_{i}"),
            |_| with_model(&format!("[model]\nkind = \"three-mass\"\n{line}")),
            key,
        );
        assert!(message.contains(reason), "{line}: {message}");
    }
    // Both masses given: they must sum to the URDF mass.
    let message = expect_error(
        "three_mass_sum",
        |_| {
            with_model(&format!(
                "[model]\nkind = \"three-mass\"\nwaist_mass_kg = {}\nleg_mass_kg = 5.0",
                total - 9.0
            ))
        },
        "model.waist_mass_kg",
    );
    assert!(message.contains("must equal the URDF mass"), "{message}");
    let (_, ok) = load_with(
        "three_mass_sum_ok",
        &with_model(&format!(
            "[model]\nkind = \"three-mass\"\nwaist_mass_kg = {}\nleg_mass_kg = 5.0",
            total - 10.0
        )),
        &shipped_urdf(),
    );
    ok.expect("masses summing to the robot's load");
    // An unknown kind or key is toml's error, naming it.
    expect_error(
        "three_mass_kind",
        |_| with_model("[model]\nkind = \"five-mass\""),
        "five-mass",
    );
    expect_error(
        "three_mass_key",
        |_| with_model("[model]\nkind = \"three-mass\"\narm_mass_kg = 3.0"),
        "arm_mass_kg",
    );
}
