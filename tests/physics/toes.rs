//! Toes (thesis 3.3, (3.10)-(3.13)) on our `robots/hrp2-toes.toml` (HRP-2 with a toe joint in
//! each foot, ours): the robot file resolves its toes from the URDF; the multi-body robot
//! following the LMPC's own plan lifts its stance heel by the toe law as the CoP passes the toe
//! joint; and the speed the toes reach against the polyhedra alone.

use std::path::{Path, PathBuf};

use walkgen::multibody::MultiBody;
use walkgen::robot::{Robot, RobotFile};
use walkgen::sim::open_loop::{
    OpenLoopCopGap, OpenLoopWalk, open_loop_cop_gap, raised_limits, with_step_reach,
};

fn robots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")
}

/// The open-loop walk of `file` (resolved) commanded to `vx`, ramped, on `file`'s multi-body
/// robot.
fn walk(file: &RobotFile, vx: f64) -> Result<OpenLoopCopGap, String> {
    let robot = file.resolve().map_err(|e| e.to_string())?;
    let (model, half_sitting) = MultiBody::of_robot_file(file).expect("builds");
    open_loop_cop_gap(
        &robot,
        &model,
        &half_sitting,
        OpenLoopWalk::ramped(&robot, vx),
    )
}

/// The longest step of [`faster`], forward and backward, metres.
const FAST_STEP_M: f64 = 0.7;

/// `file` with [`raised_limits`] (the CoM at 0.74 m) and its step polygon reaching
/// [`FAST_STEP_M`] (0.875 m/s at 0.8 s a step), so that the legs' reach, not the step
/// polygon, bounds the speed.
fn faster(file: &RobotFile) -> RobotFile {
    with_step_reach(&raised_limits(file), FAST_STEP_M)
}

/// `robots/hrp2.toml` with the polyhedra on, and `robots/hrp2-toes.toml`, both [`faster`].
fn schemes() -> (RobotFile, RobotFile) {
    let mut polyhedra = RobotFile::read(&robots().join("hrp2.toml")).expect("reads");
    polyhedra.constraints.com_reachability = true;
    let toes = RobotFile::read(&robots().join("hrp2-toes.toml")).expect("reads");
    (faster(&polyhedra), faster(&toes))
}

#[test]
fn the_toes_resolve_from_the_urdf() {
    let robot = Robot::load(&robots().join("hrp2-toes.toml")).expect("loads");
    let toes = robot.toes.expect("[toes]");
    assert!((toes.joint_x_m - 0.06).abs() < 1e-12, "{toes:?}");
    assert!((toes.front_m - 0.135).abs() < 1e-12, "{toes:?}");
    // (3.10)/(3.12): 45 degrees with the CoP at the front; flat behind the joint.
    assert!((toes.linear_angle_rad(0.135) - std::f64::consts::FRAC_PI_4).abs() < 1e-6);
    assert_eq!(toes.angle_rad(0.05, 1.0), 0.0);
    // (3.13)'s gradient: the ankle moves forward and up as the heel lifts.
    let [g_x, g_z] = toes.ankle_gradient_m_per_rad;
    assert!(g_x > 0.1 && g_z > 0.0, "{g_x} {g_z}");
    // The robot without [toes] has none.
    let plain = Robot::load(&robots().join("hrp2.toml")).expect("loads");
    assert!(plain.toes.is_none());
}

#[test]
fn with_toes_the_walk_reaches_speeds_the_polyhedra_alone_cannot() {
    // CoM at 0.74 m, steps up to 0.7 m, commanded (ramped) beyond the fastest walk the
    // polyhedra alone realize: their plan reaches the speed, but the trailing leg
    // overstretches at lift-offs (the polyhedra bound the CoM only at the lift-off and
    // touchdown samples). With the toes the heel lifts (3.10) and the plan's lift-off CoM
    // lies in the polyhedron moved with the ankle (3.13): every reference is realized.
    let (polyhedra, toes) = schemes();
    let slow = walk(&polyhedra, 0.68).expect("polyhedra solve at 0.68 m/s");
    assert_eq!(slow.unrealizable_ticks, 0, "{:?}", slow.first_unrealizable);
    let p = walk(&polyhedra, 0.72).expect("polyhedra solve at 0.72 m/s");
    let t = walk(&toes, 0.72).expect("toes solve at 0.72 m/s");
    eprintln!(
        "0.72 m/s: polyhedra {:.3} m/s, {} unrealizable (first {:?}); toes {:.3} m/s, {} \
         unrealizable, largest toe angle {:.3} rad, realized CoP margin to the support (the \
         toe plate while a heel is up) {:.3} m ({} ticks outside); polyhedra at 0.68: {:.3} \
         m/s",
        p.walking_speed_m_s,
        p.unrealizable_ticks,
        p.first_unrealizable,
        t.walking_speed_m_s,
        t.unrealizable_ticks,
        t.max_toe_rad,
        t.min_sole_margin_m,
        t.outside_soles_ticks,
        slow.walking_speed_m_s
    );
    assert!(p.unrealizable_ticks > 50, "the polyhedra realize 0.72 m/s");
    assert_eq!(t.unrealizable_ticks, 0, "{:?}", t.first_unrealizable);
    assert!(t.walking_speed_m_s > 0.69, "{}", t.walking_speed_m_s);
    assert!(t.walking_speed_m_s > slow.walking_speed_m_s + 0.03);
    // At the shipped CoM height (0.814 m, the legs straighter), the same steps: the
    // polyhedra alone hold the plan to 0.44 m/s whatever the command; the toes reach 0.52 m/s,
    // every reference realized by both.
    let tall = |mut f: RobotFile| {
        f.com_height_m = 0.814;
        f
    };
    let (polyhedra, toes) = schemes();
    let p_tall = walk(&tall(polyhedra), 0.68).expect("polyhedra solve at 0.814 m");
    let t_tall = walk(&tall(toes), 0.68).expect("toes solve at 0.814 m");
    eprintln!(
        "CoM 0.814 m, 0.68 m/s: polyhedra {:.3} m/s ({} unrealizable), toes {:.3} m/s ({})",
        p_tall.walking_speed_m_s,
        p_tall.unrealizable_ticks,
        t_tall.walking_speed_m_s,
        t_tall.unrealizable_ticks
    );
    assert_eq!(
        (p_tall.unrealizable_ticks, t_tall.unrealizable_ticks),
        (0, 0)
    );
    assert!(
        p_tall.walking_speed_m_s < 0.46,
        "{}",
        p_tall.walking_speed_m_s
    );
    assert!(
        t_tall.walking_speed_m_s > 0.50,
        "{}",
        t_tall.walking_speed_m_s
    );
    // The toe angle follows (3.12) of the planned CoP, within the toe joint's lag: about
    // 2 / omega = 0.1 s (one sample) behind a target that moves at up to K z' ~ 10 rad/s
    // while the CoP runs along the toe, and no faster than the joint's 4 rad/s (measured
    // 0.39 rad at most; 0.25 rad when the toe followed at 100 rad/s unbounded; the target
    // itself is (3.12) exactly, `core/src/fake_robot/toe_flexion.rs`).
    eprintln!(
        "toe angle against (3.12): {:.4} rad at most over {} ticks",
        t.toe_law_error_rad, t.toe_law_ticks
    );
    assert!(t.toe_law_ticks > 300, "{}", t.toe_law_ticks);
    assert!(t.toe_law_error_rad < 0.45, "{}", t.toe_law_error_rad);
    assert!(
        t.max_toe_rad > 0.4 && t.toe_ticks > 500,
        "{} rad, {} ticks",
        t.max_toe_rad,
        t.toe_ticks
    );
}

/// The README's table (run with `--ignored --nocapture`): both schemes [`faster`] at
/// 0.68, 0.72 and 0.75 m/s, then at the shipped CoM height (0.814 m) with the same steps.
#[test]
#[ignore = "a measurement for the README, not a check: run it by name"]
fn toes_against_polyhedra_table() {
    let (polyhedra, toes) = schemes();
    let shipped_height = |mut f: RobotFile| {
        f.com_height_m = 0.814;
        f
    };
    let tall = (
        shipped_height(polyhedra.clone()),
        shipped_height(toes.clone()),
    );
    for (height, (p, t)) in [("0.74", (polyhedra, toes)), ("0.814", tall)] {
        for vx in [0.5, 0.6, 0.68, 0.72, 0.75] {
            for (name, file) in [("polyhedra", &p), ("toes", &t)] {
                match walk(file, vx) {
                    Ok(g) => eprintln!(
                        "CoM {height} m, {vx} m/s, {name}: {:.3} m/s, {} unrealizable (first \
                         {:?}), toe up to {:.3} rad, CoP margin {:.3} m ({} outside)",
                        g.walking_speed_m_s,
                        g.unrealizable_ticks,
                        g.first_unrealizable,
                        g.max_toe_rad,
                        g.min_sole_margin_m,
                        g.outside_soles_ticks
                    ),
                    Err(e) => eprintln!("CoM {height} m, {vx} m/s, {name}: {e}"),
                }
            }
        }
    }
}

/// Loads `robots/hrp2-toes.toml` edited by `edit` (beside copies of both URDFs); the error,
/// which must name the file.
fn toes_error(test: &str, edit: impl Fn(&str) -> String) -> String {
    let dir = std::env::temp_dir().join(format!("walkgen-toes-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    for urdf in ["hrp2.urdf", "hrp2-toes.urdf"] {
        std::fs::copy(robots().join(urdf), dir.join(urdf)).expect("copy");
    }
    let text = std::fs::read_to_string(robots().join("hrp2-toes.toml")).expect("reads");
    let edited = edit(&text);
    assert_ne!(edited, text, "{test}: the edit changed nothing");
    let path = dir.join("hrp2-toes.toml");
    std::fs::write(&path, edited).expect("write");
    let e = Robot::load(&path).expect_err("refused").to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(e.contains(&path.display().to_string()), "{test}: {e}");
    e
}

#[test]
fn a_bad_toes_table_is_named_by_its_key() {
    let table = "[toes]\n# The thesis' 45 degrees, reached with the CoP at the toe's front.\nmax_angle_rad = 0.785398";
    // (test, text, replacement, what the error names)
    let cases: [(&str, &str, &str, &[&str]); 7] = [
        (
            "zero",
            "max_angle_rad = 0.785398",
            "max_angle_rad = 0.0",
            &["toes.max_angle_rad", "above 0"],
        ),
        (
            "beyond_travel",
            "max_angle_rad = 0.785398",
            "max_angle_rad = 1.0",
            &["toes.max_angle_rad", "travel", "l_toe"],
        ),
        (
            "unknown_key",
            "[toes]\n",
            "[toes]\nstiffness = 10.0\n",
            &["stiffness"],
        ),
        (
            "no_polyhedra",
            "com_reachability = true",
            "com_reachability = false",
            &["toes", "com_reachability"],
        ),
        (
            "three_mass",
            "kind = \"point-mass\"",
            "kind = \"three-mass\"",
            &["toes", "point-mass"],
        ),
        (
            "no_toe_joint",
            "urdf = \"hrp2-toes.urdf\"",
            "urdf = \"hrp2.urdf\"",
            &["toes", "no toe joint"],
        ),
        (
            "toe_bent_in_half_sitting",
            "[half_sitting]\n",
            "[half_sitting]\nl_toe = 0.2\n",
            &["half_sitting.l_toe"],
        ),
    ];
    assert!(
        std::fs::read_to_string(robots().join("hrp2-toes.toml"))
            .expect("reads")
            .contains(table)
    );
    for (test, from, to, keys) in cases {
        let e = toes_error(test, |t| t.replace(from, to));
        for key in keys {
            assert!(e.contains(key), "{test}: `{key}` not in: {e}");
        }
    }
}

/// The toe joint's speed limit bounds how fast the plant's heel lifts (`ToeFlexion`): a toe
/// joint whose URDF `<limit>` gives no speed (`velocity="0"`) is refused, naming `toes` and
/// the limit.
#[test]
fn a_toe_joint_without_a_speed_limit_is_refused() {
    let dir = std::env::temp_dir().join(format!("walkgen-toes-{}-speed", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let urdf = std::fs::read_to_string(robots().join("hrp2-toes.urdf")).expect("reads");
    let limit = r#"effort="100" velocity="4""#;
    assert_eq!(urdf.matches(limit).count(), 2, "both toe joints");
    let edited = urdf.replace(limit, r#"effort="100" velocity="0""#);
    std::fs::write(dir.join("hrp2-toes.urdf"), edited).expect("write");
    let path = dir.join("hrp2-toes.toml");
    std::fs::copy(robots().join("hrp2-toes.toml"), &path).expect("copy");
    let e = Robot::load(&path).expect_err("refused").to_string();
    let _ = std::fs::remove_dir_all(&dir);
    for key in ["toes", "velocity", &path.display().to_string()] {
        assert!(e.contains(key), "`{key}` not in: {e}");
    }
}
