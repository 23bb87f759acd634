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
    // With a height profile (chapter 3's vertical motion) the rows take the profile's height
    // at their sample: the file loads, with the polyhedra and the profile both in force.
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
    let robot = walkgen::robot::Robot::load(&path).expect("polyhedra under a profile");
    assert!(robot.com_reachability.is_some());
    assert!(!robot.vertical.is_flat(robot.com_height_m));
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

/// The smallest margin, over the touchdowns of `robot`'s own plan commanded to `vx` m/s
/// (ramped as the daemon ramps) for 9 s after 1 s standing, of the referenced CoM, at the height its reference
/// has, inside the landing foot's polyhedron (3.8), metres; and the same at the constant
/// `com_height_m` (what the rows took before they took the profile's height).
fn touchdown_margins(robot: &walkgen::robot::Robot, vx: f64) -> (f64, f64) {
    use nalgebra::Vector3;
    use walkgen::controller::{TrunkVelocity, WalkingController, initial_configuration};
    use walkgen::qp::SolverKind;
    let polyhedra = robot.com_reachability.as_ref().expect("polyhedra on");
    let (com0, left0, right0) = initial_configuration(robot);
    let mut ctrl = WalkingController::new(robot, robot.weights, com0, left0, right0);
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    let mut solver = SolverKind::ActiveSet.build(variables, rows);
    let dt = robot.timing.control_period_s;
    let ramp_m_s2 = robot.command_limits.linear_acceleration_m_s2;
    let (mut at_profile, mut at_constant) = (f64::INFINITY, f64::INFINITY);
    let mut touchdowns = 0;
    for tick in 0..2000u64 {
        let landed = ctrl.advance(tick);
        let walking_s = (tick as f64 - 200.0).max(0.0) * dt;
        let command = TrunkVelocity {
            vx_m_s: vx.min(ramp_m_s2 * walking_s),
            ..TrunkVelocity::default()
        };
        let com = ctrl.reference(tick).com;
        ctrl.replan(tick, com, command, solver.as_mut())
            .unwrap_or_else(|e| panic!("tick {tick}: {e}"));
        if let Some(td) = landed {
            let r = ctrl.reference(tick);
            let offset = walkgen::geometry::rotate(
                walkgen::geometry::Vec2::new(r.com.x[0], r.com.y[0]) - td.pose.position_m,
                -td.pose.yaw_rad,
            );
            let polyhedron = &polyhedra[td.foot.index()];
            let margin = |z: f64| polyhedron.margin_m(&Vector3::new(offset.x, offset.y, z));
            at_profile = at_profile.min(margin(r.com_z.position_m));
            at_constant = at_constant.min(margin(robot.com_height_m));
            touchdowns += 1;
        }
    }
    assert!(touchdowns > 8, "{touchdowns} touchdowns");
    (at_profile, at_constant)
}

#[test]
fn under_a_height_profile_the_walk_keeps_the_com_in_reach_at_its_height() {
    // Chapter 3's profile (0.80 m at the redirection instants, 0.84 m mid single support),
    // commanded to 0.5 m/s: at every touchdown the CoM, at the height its reference has there,
    // is inside the landing foot's polyhedron.
    let mut robot = with_polyhedra();
    let file = RobotFile::read(&shipped()).expect("reads");
    robot.vertical = file
        .vertical_profile_with(
            &walkgen::vertical::VerticalFile {
                double_support_height_m: Some(0.80),
                single_support_height_m: Some(0.84),
                redirection_speed_m_s: Some(0.05),
            },
            file.model.kind,
        )
        .expect("profile");
    let (at_profile, at_constant) = touchdown_margins(&robot, 0.5);
    eprintln!(
        "touchdown margins: {at_profile:.5} m at the profile's height, {at_constant:.5} m at the constant one"
    );
    assert!(at_profile > -1e-6, "outside by {at_profile} m");
}

/// The rows (3.8)-(3.9) of one QP built twice, at the constant height and with a height per
/// sample `h_k`: each reachability row's bound moves by exactly `-n_z (h_k - h0)` (its face's
/// vertical normal, the height at its own sample), every other row stays bit for bit.
#[test]
fn under_a_height_profile_the_polyhedra_rows_take_each_samples_height() {
    use walkgen::controller::{TrunkVelocity, initial_configuration};
    use walkgen::gait::{Gait, GaitPreview, GaitTicks};
    use walkgen::geometry::Vec2;
    use walkgen::lmpc::{self, Lmpc, LmpcInput, LmpcQp};
    use walkgen::model::LipmPreview;
    let robot = with_polyhedra();
    let polyhedra = robot.com_reachability.as_ref().expect("polyhedra on");
    let timing = &robot.timing;
    let n = timing.horizon_samples;
    let steps = lmpc::max_previewed_steps(&robot, n);
    let (com, left, right) = initial_configuration(&robot);
    let command = TrunkVelocity {
        vx_m_s: 0.3,
        ..TrunkVelocity::default()
    };
    let ticks = GaitTicks::from_timing(timing);
    let mut gait = Gait::standing(ticks);
    gait.set_command(0, command.is_walking(), command.first_swing());
    let sample_ticks: Vec<u64> = (1..=n as u64).map(|k| k * ticks.per_sample).collect();
    let mut preview = GaitPreview::with_capacity(n, steps);
    gait.preview(&sample_ticks, &mut preview);
    let model = LipmPreview::new(
        robot.com_height_m,
        timing.sample_period_s,
        n,
        timing.sample_period_s,
    );
    let step_yaws_rad = vec![0.0; preview.steps.len()];
    let frozen_steps = vec![None; preview.steps.len()];
    let velocity_ref = vec![Vec2::new(command.vx_m_s, 0.0); n];
    let lmpc = Lmpc::new(&robot);
    let bounds = lmpc::qp_size_bounds(&robot, n);
    let h0 = robot.com_height_m;
    let heights: Vec<f64> = (0..n).map(|k| 0.80 + 0.003 * k as f64).collect();
    let build = |sample_com_heights_m: &[f64]| {
        let mut qp = LmpcQp::with_capacity(&lmpc, n, bounds, steps);
        lmpc.build(
            &LmpcInput {
                model: &model,
                state_x: com.x,
                state_y: com.y,
                gait: &preview,
                sample_ticks: &sample_ticks,
                left,
                right,
                step_yaws_rad: &step_yaws_rad,
                frozen_steps: &frozen_steps,
                velocity_ref: &velocity_ref,
                weights: robot.weights,
                swing: None,
                final_stance: None,
                terminal_com_z: None,
                sample_com_heights_m,
            },
            &mut qp,
        );
        qp.problem
    };
    let (flat, profiled) = (build(&[]), build(&heights));
    assert_eq!(flat.row_keys, profiled.row_keys);
    let (mut touchdown_rows, mut lift_off_rows) = (0, 0);
    for (i, &key) in flat.row_keys.iter().enumerate() {
        let delta = profiled.upper[i] - flat.upper[i];
        // The row key: the tick, the kind (6: lift-off, 7: touchdown), the face.
        let (tick, kind, face) = (key >> 10, (key >> 6) & 0xf, (key & 0x3f) as usize);
        let (k, foot) = match kind {
            7 => {
                let step = preview
                    .steps
                    .iter()
                    .find(|s| s.land_tick == tick)
                    .expect("step");
                touchdown_rows += 1;
                let k = sample_ticks
                    .iter()
                    .rposition(|&t| t <= tick)
                    .expect("sample");
                (k, step.foot)
            }
            6 => {
                let step = preview
                    .steps
                    .iter()
                    .find(|s| s.lift_tick == tick)
                    .expect("step");
                lift_off_rows += 1;
                let k = sample_ticks
                    .iter()
                    .position(|&t| t >= tick)
                    .expect("sample");
                (k, step.foot)
            }
            _ => {
                assert_eq!(delta, 0.0, "row {i} (kind {kind}) moved");
                continue;
            }
        };
        let normal_z = polyhedra[foot.index()].rows()[face][2];
        let expected = -normal_z * (heights[k] - h0);
        assert!(
            (delta - expected).abs() < 1e-12,
            "row {i} (kind {kind}, sample {k}, face {face}): moved {delta}, expected {expected}"
        );
    }
    assert!(
        touchdown_rows > 0 && lift_off_rows > 0,
        "{touchdown_rows} / {lift_off_rows}"
    );
}
