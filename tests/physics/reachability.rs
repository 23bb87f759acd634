//! The CoM reachability polyhedra of `robots/hrp2.toml` (thesis 3.3): the shipped table is
//! what `walkgen robot polyhedra` generates from the URDF, half-sitting lies inside it, the
//! table is written into a robot file without touching the rest, and a broken table is named.

use std::path::{Path, PathBuf};

use walkgen::multibody::{MultiBody, MultiBodyState, ReachabilityPolyhedron};
use walkgen::polyhedra::{MARKER, generate, to_toml, with_table, write_into};
use walkgen::robot::{Foot, RobotFile};

use nalgebra::Isometry3;

fn shipped() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml")
}

#[test]
fn the_shipped_table_is_what_the_command_generates() {
    let file = RobotFile::read(&shipped()).expect("reads");
    let stored = file
        .reachability
        .expect("robots/hrp2.toml has a [reachability] table");
    assert!(
        stored.command.starts_with("walkgen robot polyhedra"),
        "{}",
        stored.command
    );
    let generated = generate(&shipped(), None, "test").expect("generates");
    assert_eq!(generated.table.comfort, stored.comfort);
    for (side, (a, b)) in [
        ("left", (&generated.table.left, &stored.left)),
        ("right", (&generated.table.right, &stored.right)),
    ] {
        assert_eq!(a.len(), b.len(), "{side}: faces");
        for (ra, rb) in a.iter().zip(b) {
            for k in 0..4 {
                assert!((ra[k] - rb[k]).abs() < 1e-12, "{side}: {ra:?} vs {rb:?}");
            }
        }
    }
    // Every check point the fit kept inside was reachable, and the fit cut unreachable ones.
    for report in generated.reports {
        assert!(report.checked_inside > 1000, "{report:?}");
        assert!(report.cut > 0, "{report:?}");
    }
}

#[test]
fn half_sitting_is_inside_both_polyhedra_with_margin() {
    let file = RobotFile::read(&shipped()).expect("reads");
    let [left, right] = file
        .reachability
        .as_ref()
        .expect("table")
        .polyhedra()
        .expect("valid");
    let (model, q) = MultiBody::of_robot_file(&file).expect("builds");
    let mut state = MultiBodyState::new(&model);
    model.forward_kinematics(&Isometry3::identity(), &q, &mut state);
    let com = model.com_m(&state);
    for (foot, p) in [(Foot::Left, &left), (Foot::Right, &right)] {
        let sole = state.links[model.leg(foot).expect("legs").sole_link].pose;
        let c = sole.inverse_transform_point(&com.into()).coords;
        assert!(
            p.margin_m(&c) > 0.01,
            "{foot:?}: {c:?}, margin {}",
            p.margin_m(&c)
        );
        // 5 cm higher, the legs nearly stretched: outside (the table bounds the height).
        let high = c + nalgebra::Vector3::new(0.0, 0.0, 0.05);
        assert!(p.margin_m(&high) < 0.0, "{foot:?}: {high:?} inside");
    }
}

#[test]
fn the_table_is_written_last_and_a_regeneration_replaces_only_it() {
    let generated = generate(&shipped(), None, "walkgen robot polyhedra --write").expect("gen");
    let table = to_toml(&generated.table).expect("toml");
    let text = std::fs::read_to_string(shipped()).expect("reads");
    let bare = &text[..text.find(MARKER).expect("marker")];
    // Appended to a file without one, replaced in a file with one; the rest untouched.
    let once = with_table(bare, &table).expect("appends");
    let twice = with_table(&once, &table).expect("replaces");
    assert_eq!(once, twice);
    assert!(once.starts_with(bare.trim_end()));
    // A hand-written table is refused, not overwritten.
    let by_hand = format!(
        "{}\n\n[reachability]\ncommand = \"mine\"\n",
        bare.trim_end()
    );
    let e = with_table(&by_hand, &table).unwrap_err();
    assert!(e.contains("did not write"), "{e}");
    // Into a copy of the robot file (the URDF path made absolute): it reads back.
    let dir = std::env::temp_dir().join(format!("walkgen-reachability-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let copy = dir.join("hrp2.toml");
    let urdf = shipped().with_file_name("hrp2.urdf");
    let absolute = bare.replace(
        "urdf = \"hrp2.urdf\"",
        &format!("urdf = \"{}\"", urdf.display()),
    );
    assert_ne!(
        absolute, bare,
        "the robot file names its URDF as `urdf = \"hrp2.urdf\"`"
    );
    std::fs::write(&copy, absolute).expect("write");
    write_into(&copy, &generated.table).expect("writes");
    let back = RobotFile::read(&copy).expect("reads back");
    assert_eq!(back.reachability.as_ref(), Some(&generated.table));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_broken_table_is_named_by_its_key() {
    let text = std::fs::read_to_string(shipped()).expect("reads");
    let urdf = shipped().with_file_name("hrp2.urdf");
    let text = text.replace(
        "urdf = \"hrp2.urdf\"",
        &format!("urdf = \"{}\"", urdf.display()),
    );
    let dir = std::env::temp_dir().join(format!("walkgen-reachability-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let file = RobotFile::read(&shipped()).expect("reads");
    let table = file.reachability.expect("table");
    let cases = [
        (
            "not_unit",
            {
                let mut t = table.clone();
                t.left[2][0] = 0.5;
                t
            },
            "reachability.left",
        ),
        (
            "three_faces",
            {
                let mut t = table.clone();
                t.right.truncate(3);
                t
            },
            "reachability.right",
        ),
        (
            "comfort",
            {
                let mut t = table.clone();
                t.comfort.knee_max_rad = t.comfort.knee_min_rad - 0.1;
                t
            },
            "reachability.comfort",
        ),
    ];
    for (name, broken, key) in cases {
        let bare = &text[..text.find(MARKER).expect("marker")];
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(
            &path,
            with_table(bare, &to_toml(&broken).expect("toml")).expect("t"),
        )
        .expect("write");
        let e = walkgen::robot::Robot::load(&path)
            .expect_err("refused")
            .to_string();
        assert!(e.contains(key), "{name}: {e}");
        assert!(e.contains(&path.display().to_string()), "{name}: {e}");
    }
    // The constraint without the table: named, with the command that makes it.
    let bare = &text[..text.find(MARKER).expect("marker")];
    let path = dir.join("no_table.toml");
    std::fs::write(
        &path,
        bare.replace(
            "terminal_capture_point = false",
            "terminal_capture_point = false\ncom_reachability = true",
        ),
    )
    .expect("write");
    let e = walkgen::robot::Robot::load(&path)
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("constraints.com_reachability") && e.contains("walkgen robot polyhedra"),
        "{e}"
    );
    // With a height profile (chapter 3's vertical motion) the rows are not written yet: said.
    let path = dir.join("with_profile.toml");
    let text_on = text.replace(
        "terminal_capture_point = false",
        "terminal_capture_point = false\ncom_reachability = true",
    );
    let at = text_on.find(MARKER).expect("marker");
    let profiled = format!(
        "{}\n[vertical]\ndouble_support_height_m = 0.80\nsingle_support_height_m = 0.85\n\n{}",
        &text_on[..at],
        &text_on[at..]
    );
    std::fs::write(&path, profiled).expect("write");
    let e = walkgen::robot::Robot::load(&path)
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("vertical") && e.contains("com_reachability"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    // The rows themselves: a normal of length 0.5.
    assert!(ReachabilityPolyhedron::from_rows(&[[0.5, 0.0, 0.0, 1.0]]).is_err());
}

#[cfg(feature = "plots")]
#[test]
fn fig_3_2_is_drawn_from_the_generated_table() {
    let generated = generate(&shipped(), None, "test").expect("generates");
    let dir =
        std::env::temp_dir().join(format!("walkgen-reachability-plot-{}", std::process::id()));
    let written = walkgen::polyhedra::write_plot(&dir, &generated).expect("draws");
    let svg = std::fs::read_to_string(&written[0]).expect("svg");
    assert!(
        svg.contains("polyhedron") && svg.contains("half-sitting CoM"),
        "legend"
    );
    // One dot per sample near the plane, and the closed outline of the cut.
    let dots = svg.matches("<circle").count();
    assert!(dots > 100, "{dots} dots");
    assert!(std::fs::metadata(&written[1]).expect("png").len() > 10_000);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `robots/hrp2.toml` with `[constraints] com_reachability = true`.
fn with_polyhedra() -> walkgen::robot::Robot {
    let mut file = RobotFile::read(&shipped()).expect("reads");
    file.constraints.com_reachability = true;
    file.resolve().expect("resolves with polyhedra")
}

/// `robot`'s open-loop walk at `vx` (ramped as the daemon ramps it) on the multi-body robot:
/// its unrealizable references, the first, and the speed the plan reaches.
fn unrealizable(
    robot: &walkgen::robot::Robot,
    vx: f64,
) -> Result<walkgen::sim::open_loop::OpenLoopCopGap, String> {
    use walkgen::sim::open_loop::{OpenLoopWalk, open_loop_cop_gap};
    let file = RobotFile::read(&shipped()).expect("reads");
    let (model, half_sitting) = MultiBody::of_robot_file(&file).expect("builds");
    open_loop_cop_gap(
        robot,
        &model,
        &half_sitting,
        OpenLoopWalk::ramped(robot, vx),
    )
}

#[test]
fn with_the_polyhedra_the_multibody_robot_realizes_a_walk_chapter_2_cannot() {
    // Commanded to 0.5 m/s (beyond the daemon's 0.35: the LMPC alone), both walks reach the
    // 0.35 m/s the step polygon allows (0.28 m per 0.8 s step). Chapter 2's point-mass LMPC
    // plans, at that speed, CoM positions whose legs would need more than their 0.6 m. The
    // polyhedra keep the CoM within both legs' reach at every lift-off and touchdown, at the
    // same speed (thesis 3.4, Fig. 3.6: the feet further ahead of the CoM).
    let chapter_2 = walkgen::robot::Robot::load(&shipped()).expect("loads");
    let gap = unrealizable(&chapter_2, 0.5).expect("chapter 2 solves");
    let (failed, first, speed_2) = (
        gap.unrealizable_ticks,
        gap.first_unrealizable,
        gap.walking_speed_m_s,
    );
    eprintln!(
        "chapter 2 at 0.5 m/s: {failed} unrealizable references, first {first:?}, {speed_2:.3} m/s"
    );
    assert!(
        failed > 50,
        "chapter 2 realizes 0.5 m/s: find a faster walk for this test"
    );
    let polyhedra = with_polyhedra();
    let gap = unrealizable(&polyhedra, 0.5).expect("solves");
    let (failed, first, speed) = (
        gap.unrealizable_ticks,
        gap.first_unrealizable,
        gap.walking_speed_m_s,
    );
    eprintln!("with the polyhedra: {failed} unrealizable, {speed:.3} m/s");
    assert_eq!(failed, 0, "with the polyhedra: first {first:?}");
    assert!(
        (speed - speed_2).abs() < 0.02,
        "{speed} m/s with, {speed_2} without"
    );
    // At 0.3 m/s chapter 2 is realizable, and the polyhedra do not slow it down by more than
    // 2 %.
    let gap_2 = unrealizable(&chapter_2, 0.3).expect("solves");
    let gap = unrealizable(&polyhedra, 0.3).expect("solves");
    let (failed_2, slow_2) = (gap_2.unrealizable_ticks, gap_2.walking_speed_m_s);
    let (failed, slow) = (gap.unrealizable_ticks, gap.walking_speed_m_s);
    assert_eq!((failed_2, failed), (0, 0));
    assert!(
        (slow - slow_2).abs() < 0.02 * slow_2,
        "{slow} vs {slow_2} m/s"
    );
}
