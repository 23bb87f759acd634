//! `walkgen sweep` (thesis 3.4): a bad grid is an error naming its key; the small grid's CSV
//! is byte-identical from run to run and whatever the number of jobs, its energies are
//! positive and grow with the speed; the energy criteria (3.18)-(3.19) of a run equal an
//! independent computation from its joint positions and torques; and through the daemon's
//! core and the multi-body plant, at a speed where chapter 2's plan has references the legs
//! cannot realize, the polyhedra scheme has none; at the same walk the toes cost more than the
//! polyhedra alone by (3.18); and the minima over the profiles, as thesis 3.4 compares them,
//! order as measured at 0.4 and 0.5 m/s.

use std::path::{Path, PathBuf};

use walkgen::sweep::{Grid, GridError, RunSpec, minima, run_grid, run_one, sweep, track_one};

use crate::common;

fn small_grid() -> PathBuf {
    common::root().join("scenarios/sweep/small.toml")
}

/// `text` as a grid file in the shipped grids' folder (so its relative robot files resolve).
fn parse(text: &str) -> Result<Grid, GridError> {
    Grid::parse(text, &common::root().join("scenarios/sweep/inline.toml"))
}

const SCHEME: &str = "[[scheme]]\nname = \"a\"\nrobot = \"../../robots/hrp2.toml\"\n";
const PROFILE: &str = "[[profile]]\nname = \"p\"\ndouble_support_height_m = 0.80\nsingle_support_height_m = 0.84\nredirection_speed_m_s = 0.05\n";

fn grid_text(top: &str, scheme: &str, profile: &str) -> String {
    format!("{top}\n{scheme}\n{profile}")
}

#[test]
fn the_shipped_grids_load() {
    let grid = Grid::load(&common::root().join("scenarios/sweep/fig-3.4.toml")).expect("loads");
    assert_eq!(grid.len(), 4 * 9 * 12);
    assert_eq!(grid.speeds_m_s.first(), Some(&0.1));
    assert_eq!(grid.speeds_m_s.last(), Some(&0.8));
    let profiles =
        Grid::load(&common::root().join("scenarios/sweep/profiles.toml")).expect("loads");
    assert_eq!(profiles.len(), 3 * 18 * 9);
    let small = Grid::load(&small_grid()).expect("loads");
    assert_eq!(small.len(), 4);
    // The scheme's constraint override reaches its robot.
    let [chapter_2, polyhedra] = [0, 1].map(|scheme| {
        small
            .robot(&RunSpec {
                scheme,
                profile: 0,
                speed_m_s: 0.1,
            })
            .com_reachability
            .is_some()
    });
    assert!(!chapter_2 && polyhedra);
}

#[test]
fn a_bad_grid_is_an_error_naming_the_key() {
    let top = "walk_duration_s = 10.0\nspeeds_m_s = [0.1, 0.2]";
    assert!(parse(&grid_text(top, SCHEME, PROFILE)).is_ok());
    let cases: [(&str, String, &str); 11] = [
        (
            "unknown top-level key",
            grid_text(&format!("{top}\nspeed = 1.0"), SCHEME, PROFILE),
            "speed",
        ),
        (
            "unknown scheme key",
            grid_text(top, &format!("{SCHEME}colour = 1\n"), PROFILE),
            "colour",
        ),
        (
            "unknown constraint",
            grid_text(
                top,
                &format!("{SCHEME}constraints = {{ toes = true }}\n"),
                PROFILE,
            ),
            "toes",
        ),
        (
            "decreasing speeds",
            grid_text(
                "walk_duration_s = 10.0\nspeeds_m_s = [0.2, 0.1]",
                SCHEME,
                PROFILE,
            ),
            "speeds_m_s[1]",
        ),
        (
            "no speed",
            grid_text("walk_duration_s = 10.0\nspeeds_m_s = []", SCHEME, PROFILE),
            "speeds_m_s",
        ),
        (
            "a zero duration",
            grid_text("walk_duration_s = 0.0\nspeeds_m_s = [0.1]", SCHEME, PROFILE),
            "walk_duration_s",
        ),
        (
            "a scheme name used twice",
            grid_text(top, &format!("{SCHEME}{SCHEME}"), PROFILE),
            "scheme[1].name",
        ),
        (
            "a missing robot file",
            grid_text(top, &SCHEME.replace("hrp2.toml", "nowhere.toml"), PROFILE),
            "scheme[0].robot",
        ),
        (
            "a negative step reach",
            grid_text(top, &format!("{SCHEME}step_reach_m = -0.7\n"), PROFILE),
            "scheme[0].step_reach_m",
        ),
        (
            "a step reach beyond 1 m",
            grid_text(top, &format!("{SCHEME}step_reach_m = 1.5\n"), PROFILE),
            "scheme[0].step_reach_m",
        ),
        (
            "a height beyond the robot's",
            grid_text(top, SCHEME, &PROFILE.replace("0.84", "0.99")),
            "profile[0].single_support_height_m",
        ),
    ];
    for (what, text, key) in cases {
        let e = parse(&text).expect_err(what).to_string();
        assert!(e.contains(key), "{what}: {e}");
        assert!(e.contains("inline.toml"), "{what}: names the file: {e}");
    }
}

/// A scenario's `[constraints]` (what a scheme sets): named when unknown; turning the
/// polyhedra on reaches the robot.
#[test]
fn a_scenario_sets_com_reachability() {
    use walkgen::robot::RobotFile;
    use walkgen::sim::Scenario;
    let path = common::root().join("scenarios/inline.toml");
    let e = Scenario::parse("duration_s = 1.0\n[constraints]\ntoes = true\n", &path)
        .expect_err("unknown key")
        .to_string();
    assert!(e.contains("toes"), "{e}");
    let file = RobotFile::read(&common::root().join("robots/hrp2.toml")).expect("reads");
    assert!(!file.constraints.com_reachability);
    for (text, on) in [
        ("duration_s = 1.0\n", false),
        (
            "duration_s = 1.0\n[constraints]\ncom_reachability = true\n",
            true,
        ),
    ] {
        let scenario = Scenario::parse(text, &path).expect("parses");
        let robot = scenario.robot(&path, file.clone()).expect("resolves");
        assert_eq!(robot.com_reachability.is_some(), on, "{text}");
    }
}

/// A scheme's `step_reach_m` scales the step polygon's x to it and raises the command limit
/// to what it reaches per step period (0.8 s).
#[test]
fn a_scheme_step_reach_scales_the_step_polygon_and_the_command_limit() {
    let top = "walk_duration_s = 6.0\nspeeds_m_s = [0.5]";
    let grid = |extra: &str| parse(&grid_text(top, &format!("{SCHEME}{extra}"), PROFILE));
    let (plain, long) = (
        grid("").expect("parses"),
        grid("step_reach_m = 0.7\n").expect("parses"),
    );
    let run = plain.runs()[0];
    let xs = |g: &Grid| -> Vec<f64> {
        let polygon = g.robot(&run).step_polygon(walkgen::robot::Foot::Left);
        polygon.vertices().iter().map(|v| v.x).collect()
    };
    let reach = |xs: &[f64]| xs.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
    let (plain_xs, long_xs) = (xs(&plain), xs(&long));
    assert!(reach(&plain_xs) < 0.35, "{plain_xs:?}");
    assert!((reach(&long_xs) - 0.7).abs() < 1e-12, "{long_xs:?}");
    let scale = 0.7 / reach(&plain_xs);
    for (a, b) in plain_xs.iter().zip(&long_xs) {
        assert!((a * scale - b).abs() < 1e-12, "{plain_xs:?} -> {long_xs:?}");
    }
    assert_eq!(plain.robot(&run).command_limits.max_forward_m_s, 0.35);
    let limit = long.robot(&run).command_limits.max_forward_m_s;
    assert!((limit - 0.875).abs() < 1e-12, "{limit}");
}

fn sweep_csv(grid: &Grid, out: &Path, jobs: usize) -> String {
    let (results, _) = sweep(grid, out, jobs, &mut |_| {}).expect("sweeps");
    for (run, outcome) in &results {
        assert!(outcome.is_ok(), "{run:?}: {outcome:?}");
    }
    std::fs::read_to_string(out.join("sweep.csv")).expect("csv")
}

#[test]
fn the_small_grid_is_deterministic_and_its_energies_grow_with_speed() {
    let grid = Grid::load(&small_grid()).expect("loads");
    let dir = std::env::temp_dir().join(format!("walkgen-sweep-{}", std::process::id()));
    let first = sweep_csv(&grid, &dir.join("a"), 2);
    let again = sweep_csv(&grid, &dir.join("b"), 2);
    let one_job = sweep_csv(&grid, &dir.join("c"), 1);
    assert_eq!(first, again, "the same grid twice");
    assert_eq!(first, one_job, "--jobs 1 against --jobs 2");
    let minima_csv = |run: &str| {
        std::fs::read_to_string(dir.join(run).join("sweep_minima.csv")).expect("minima csv")
    };
    let minima_text = minima_csv("a");
    assert_eq!(
        minima_text,
        minima_csv("b"),
        "the minima, the same grid twice"
    );
    assert_eq!(
        minima_text,
        minima_csv("c"),
        "the minima, --jobs 1 against --jobs 2"
    );
    #[cfg(feature = "plots")]
    for stem in ["fig_3_4_energy", "fig_3_5_speed"] {
        let svg = std::fs::read_to_string(dir.join("a").join(format!("{stem}.svg"))).expect("svg");
        assert!(svg.contains("polyhedra"), "{stem}: legend");
    }
    let _ = std::fs::remove_dir_all(&dir);

    let mut lines = first.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(
        header,
        walkgen::sweep::output::CSV_HEADER
            .split(',')
            .collect::<Vec<_>>()
    );
    let column = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), grid.len(), "one row per run");
    let value = |row: &[&str], name: &str| -> f64 { row[column(name)].parse().expect(name) };
    // Grid order: scheme, profile, then the speeds increasing.
    for (row, run) in rows.iter().zip(grid.runs()) {
        assert_eq!(row[column("scheme")], grid.schemes[run.scheme].name);
        assert_eq!(value(row, "reference_speed_m_s"), run.speed_m_s);
    }
    for pair in rows.chunks(2) {
        let (slow, fast) = (&pair[0], &pair[1]);
        for criterion in ["squared_torque_n2_m2_s", "absolute_work_j"] {
            let (a, b) = (value(slow, criterion), value(fast, criterion));
            assert!(a > 0.0, "{criterion} positive: {slow:?}");
            assert!(b > a, "{criterion} grows with speed: {a} then {b}");
        }
        assert!(value(fast, "realized_speed_m_s") > value(slow, "realized_speed_m_s") + 0.1);
        for row in pair {
            let reference = value(row, "reference_speed_m_s");
            let realized = value(row, "realized_speed_m_s");
            assert!((realized - reference).abs() < 0.03, "{row:?}");
            assert!(value(row, "fell_at_s").is_nan(), "no fall: {row:?}");
            assert_eq!(value(row, "qp_failures"), 0.0, "{row:?}");
        }
    }
    // Without polyhedra no replan is relaxed; with them, under this profile, they hold.
    for row in &rows {
        assert_eq!(value(row, "reachability_relaxed"), 0.0, "{row:?}");
        // Without toes the non-toe criteria are the whole robot's.
        assert_eq!(
            row[column("non_toe_squared_torque_n2_m2_s")],
            row[column("squared_torque_n2_m2_s")]
        );
        assert!(value(row, "peak_non_toe_torque_n_m") > 10.0, "{row:?}");
    }
    // One profile: each minimum is its run's value, its profile and realized speed.
    let mut minima_lines = minima_text.lines();
    let minima_header: Vec<&str> = minima_lines.next().expect("header").split(',').collect();
    assert_eq!(
        minima_header,
        walkgen::sweep::minima::minima_csv_header()
            .split(',')
            .collect::<Vec<_>>()
    );
    let minima_rows: Vec<Vec<&str>> = minima_lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(
        minima_rows.len(),
        grid.schemes.len() * grid.speeds_m_s.len()
    );
    for (minimum, row) in minima_rows.iter().zip(&rows) {
        let at = |name: &str| minimum[minima_header.iter().position(|h| *h == name).expect(name)];
        assert_eq!(at("scheme"), row[column("scheme")]);
        assert_eq!(at("realizable_runs"), "1");
        for criterion in [
            "squared_torque_n2_m2_s",
            "absolute_work_j",
            "peak_non_toe_torque_n_m",
        ] {
            assert_eq!(at(&format!("min_{criterion}")), row[column(criterion)]);
            assert_eq!(at(&format!("{criterion}_profile")), row[column("profile")]);
            assert_eq!(
                at(&format!("{criterion}_realized_speed_m_s")),
                row[column("realized_speed_m_s")]
            );
        }
    }
}

/// (3.18) and (3.19) of a walk of the small grid, recomputed here from the recorded joint
/// positions (their own central differences, each torque row's tick found by its time) and
/// torques, against what the sweep reports.
#[test]
fn the_energy_criteria_match_an_independent_integration_of_the_joint_trajectories() {
    let grid = Grid::load(&small_grid()).expect("loads");
    let run = grid.runs()[1];
    let tracked = track_one(&grid, &run).expect("runs");
    let joints = tracked.joints.as_ref().expect("multi-body joints");
    let dt = grid.robot(&run).timing.control_period_s;
    let n = joints.names.len();
    let row_of = |t_s: f64| {
        let i = ((t_s - joints.t_s[0]) / dt).round() as usize;
        assert!(
            (joints.t_s[i] - t_s).abs() < 1e-9,
            "position row at {t_s} s"
        );
        i
    };
    let q = |i: usize| &joints.positions_rad[i * n..(i + 1) * n];
    let (mut squared, mut work, mut rows) = (0.0, 0.0, 0);
    for (k, &t_s) in joints.torque_t_s.iter().enumerate() {
        let i = row_of(t_s);
        let torques = &joints.torques_n_m[k * n..(k + 1) * n];
        for (j, torque) in torques.iter().enumerate() {
            let qd = (q(i + 1)[j] - q(i - 1)[j]) / (2.0 * dt);
            squared += torque * torque * dt;
            work += (torque * qd).abs() * dt;
        }
        rows += 1;
    }
    assert!(
        rows as f64 * dt > 0.9 * grid.walk_duration_s,
        "{rows} torque rows"
    );
    let m = run_one(&grid, &run).expect("runs");
    eprintln!(
        "(3.18) {squared:.1} vs {:.1} N^2 m^2 s, (3.19) {work:.3} vs {:.3} J over {:.2} s",
        m.squared_torque_n2_m2_s, m.absolute_work_j, m.integrated_s
    );
    assert!((m.integrated_s - rows as f64 * dt).abs() < 1e-9);
    assert!((m.squared_torque_n2_m2_s - squared).abs() <= 1e-9 * squared);
    assert!((m.absolute_work_j - work).abs() <= 1e-6 * work, "{work} J");
    // The walk does mechanical work, and holding the robot up costs far more squared torque
    // per second than the walk adds: (3.18) is dominated by gravity.
    assert!(work > 1.0, "{work} J");
}

/// Through the daemon's core and the multi-body plant (the sweep's run), at 0.3 m/s with the
/// CoM held at 0.83 m (1 cm under the polyhedra's top): chapter 2's plan has references the
/// legs cannot realize (the trailing leg beyond its 0.6 m); our HRP-2 with toes and steps to
/// 0.7 m has none and walks at the commanded speed. The polyhedra alone do not help there:
/// their cross-section at 0.83 m holds no walking CoM, every replan's QP with them is
/// infeasible and made without them (`reachability_relaxed`), so the walk is chapter 2's.
#[test]
fn through_the_daemon_the_toes_realize_what_chapter_2_cannot() {
    let text = std::fs::read_to_string(small_grid())
        .expect("reads")
        .replace("speeds_m_s = [0.1, 0.3]", "speeds_m_s = [0.3]")
        .replace("walk_duration_s = 6.0", "walk_duration_s = 10.0")
        .replace(
            "double_support_height_m = 0.80",
            "double_support_height_m = 0.83",
        )
        .replace(
            "single_support_height_m = 0.84",
            "single_support_height_m = 0.83",
        )
        + "[[scheme]]\nname = \"toes\"\nrobot = \"../../robots/hrp2-toes.toml\"\nstep_reach_m = 0.7\n";
    let grid = parse(&text).expect("loads");
    let [chapter_2, polyhedra, toes] =
        [0, 1, 2].map(|scheme| run_one(&grid, &grid.runs()[scheme]).expect("runs"));
    for (name, m) in [
        ("chapter 2", &chapter_2),
        ("polyhedra", &polyhedra),
        ("toes", &toes),
    ] {
        eprintln!(
            "{name}: {} unrealizable ({}), {:.3} m/s, {} QP failures",
            m.unrealizable_references, m.first_unrealizable, m.realized_speed_m_s, m.qp_failures
        );
    }
    assert!(chapter_2.unrealizable_references > 10, "{chapter_2:?}");
    assert!(
        chapter_2.first_unrealizable.contains("from the hip"),
        "{chapter_2:?}"
    );
    assert_eq!(toes.unrealizable_references, 0, "{toes:?}");
    assert_eq!(toes.qp_failures, 0, "{toes:?}");
    for m in [&chapter_2, &toes] {
        assert!(m.fell_at_s.is_nan(), "{m:?}");
        assert!((m.realized_speed_m_s - 0.3).abs() < 0.015, "{m:?}");
    }
}

/// The thesis' ordering of 3.4 does not reproduce once the stance legs carry the body
/// (the ground wrench in the joint torques, `core/src/multibody/contact.rs`): through the
/// daemon's core and the multi-body plant (the sweep's runs), at 0.4 and 0.5 m/s, with the same
/// 0.7 m steps and the CoM flat at 0.80 m, at the same realized speed and with every reference
/// realized, our HRP-2 with toes costs *more* than the polyhedra alone by (3.18), by about
/// 19 % (93.8 against 78.9 and 96.4 against 80.7 · 10³ N² m² s), and (3.19) is level within
/// 5 % (742 against 733 J, 1058 against 1030 J). With the legs hanging from the waist the
/// toes cost 7 to 17 % less by both (README, "The efficiency study").
#[test]
fn through_the_daemon_the_toes_cost_more_than_the_polyhedra_alone_by_3_18_at_0_4_and_0_5_m_s() {
    let text = "walk_duration_s = 10.0\nspeeds_m_s = [0.4, 0.5]\n\
         [[scheme]]\nname = \"polyhedra\"\nrobot = \"../../robots/hrp2.toml\"\n\
         constraints = { com_reachability = true }\nstep_reach_m = 0.7\n\
         [[scheme]]\nname = \"toes\"\nrobot = \"../../robots/hrp2-toes.toml\"\n\
         step_reach_m = 0.7\n\
         [[profile]]\nname = \"flat 0.80\"\ndouble_support_height_m = 0.80\n\
         single_support_height_m = 0.80\nredirection_speed_m_s = 0.0\n";
    let grid = parse(text).expect("loads");
    let runs = grid.runs();
    assert_eq!(runs.len(), 4);
    // Grid order: scheme, profile, speed.
    let measured: Vec<_> = (0..2)
        .map(|speed| [speed, 2 + speed].map(|i| run_one(&grid, &runs[i]).expect("runs")))
        .collect();
    for (speed, [polyhedra, toes]) in measured.iter().enumerate() {
        eprintln!(
            "{} m/s: (3.18) {:.1} against {:.1} N^2 m^2 s, (3.19) {:.1} against {:.1} J, \
             {:.3} against {:.3} m/s",
            runs[speed].speed_m_s,
            toes.squared_torque_n2_m2_s,
            polyhedra.squared_torque_n2_m2_s,
            toes.absolute_work_j,
            polyhedra.absolute_work_j,
            toes.realized_speed_m_s,
            polyhedra.realized_speed_m_s
        );
    }
    for [polyhedra, toes] in &measured {
        for m in [polyhedra, toes] {
            assert_eq!(m.unrealizable_references, 0, "{m:?}");
            assert!(m.fell_at_s.is_nan(), "{m:?}");
            assert_eq!(m.qp_failures, 0, "{m:?}");
        }
        assert!(
            (toes.realized_speed_m_s - polyhedra.realized_speed_m_s).abs() < 0.03,
            "{toes:?} against {polyhedra:?}"
        );
        assert!(
            toes.squared_torque_n2_m2_s > 1.1 * polyhedra.squared_torque_n2_m2_s,
            "(3.18): {toes:?} against {polyhedra:?}"
        );
        let work_ratio = toes.absolute_work_j / polyhedra.absolute_work_j;
        assert!(
            (work_ratio - 1.0).abs() < 0.05,
            "(3.19) ratio {work_ratio}: {toes:?} against {polyhedra:?}"
        );
    }
}

/// The minima over the profiles, as thesis 3.4 compares them (`sweep_minima.csv`), through
/// the daemon's core and the multi-body plant: the polyhedra and the toes, both with 0.7 m
/// steps, at 0.4 and 0.5 m/s, over the seven profiles of the shipped grid that give either
/// scheme's least value of some criterion there (README, "The efficiency study"). As measured:
/// - (3.18): the toes' minimum is *higher* (0.4 m/s: 74.2 against 67.1 · 10³ N² m² s, +11 %;
///   0.5 m/s: 90.9 against 74.4, +22 %): the thesis' ordering does not reproduce;
/// - (3.18) without the toe joints: lower at 0.4 m/s (58.7 against 67.1, -13 %), the toes
///   realizing the higher 0.82-0.85 m profile where the polyhedra relax; the toe joints
///   themselves take the gain back;
/// - the peak |torque| of the joints other than the toes: lower at 0.4 m/s (66.3 against
///   86.3 N m, -23 %; the thesis: "toe joints permit to lower the maximal torques in other
///   joints of the leg");
/// - (3.19): level at 0.4 m/s (665 against 639 J, +4 %), lower at 0.5 m/s (840 against
///   1030 J, -18 %), under the 0.80-0.82 m profile at 0.1 m/s that the toes realize and the
///   polyhedra do not.
#[test]
fn through_the_daemon_the_minima_over_the_profiles_order_as_measured_at_0_4_and_0_5_m_s() {
    let profile = |name: &str, ds: f64, ss: f64, v: f64| {
        format!(
            "[[profile]]\nname = \"{name}\"\ndouble_support_height_m = {ds}\n\
             single_support_height_m = {ss}\nredirection_speed_m_s = {v}\n"
        )
    };
    let text = [
        "walk_duration_s = 10.0\nspeeds_m_s = [0.4, 0.5]\n\
         [[scheme]]\nname = \"polyhedra\"\nrobot = \"../../robots/hrp2.toml\"\n\
         constraints = { com_reachability = true }\nstep_reach_m = 0.7\n\
         [[scheme]]\nname = \"toes\"\nrobot = \"../../robots/hrp2-toes.toml\"\n\
         step_reach_m = 0.7\n"
            .to_string(),
        profile("flat 0.80", 0.80, 0.80, 0.0),
        profile("flat 0.83", 0.83, 0.83, 0.0),
        profile("0.80-0.84 at 0 m/s", 0.80, 0.84, 0.0),
        profile("0.80-0.85 at 0.1 m/s", 0.80, 0.85, 0.1),
        profile("0.82-0.85 at 0.1 m/s", 0.82, 0.85, 0.1),
        profile("0.80-0.82 at 0.1 m/s", 0.80, 0.82, 0.1),
        profile("0.81-0.83 at 0.1 m/s", 0.81, 0.83, 0.1),
    ]
    .concat();
    let grid = parse(&text).expect("loads");
    let results = run_grid(&grid, 2, &mut |_| {});
    let rows = minima(2, &grid.speeds_m_s, &results);
    // Rows: polyhedra at 0.4, 0.5, then the toes at 0.4, 0.5; criteria in
    // `minima::CRITERIA` order: (3.18), (3.19), (3.18) without the toes, peak without them.
    let value = |row: usize, criterion: usize| {
        rows[row].minima[criterion]
            .unwrap_or_else(|| panic!("no minimum: {:?}", rows[row]))
            .value
    };
    for (speed, [polyhedra, toes]) in [(0.4, [0, 2]), (0.5, [1, 3])] {
        let ratio = |criterion| value(toes, criterion) / value(polyhedra, criterion);
        eprintln!(
            "{speed} m/s, toes / polyhedra: (3.18) {:.1} / {:.1}, (3.19) {:.1} / {:.1}, \
             (3.18) without the toes {:.1} / {:.1}, peak without the toes {:.1} / {:.1} N m; \
             realizable runs {} / {}",
            value(toes, 0),
            value(polyhedra, 0),
            value(toes, 1),
            value(polyhedra, 1),
            value(toes, 2),
            value(polyhedra, 2),
            value(toes, 3),
            value(polyhedra, 3),
            rows[toes].realizable_runs,
            rows[polyhedra].realizable_runs
        );
        assert!(ratio(0) > 1.05, "(3.18) at {speed} m/s: {}", ratio(0));
        if speed == 0.4 {
            assert!(
                (ratio(1) - 1.0).abs() < 0.1,
                "(3.19) at 0.4 m/s: {}",
                ratio(1)
            );
            assert!(ratio(2) < 0.95, "(3.18) without the toes: {}", ratio(2));
            assert!(ratio(3) < 0.85, "peak without the toes: {}", ratio(3));
        } else {
            assert!(ratio(1) < 0.9, "(3.19) at 0.5 m/s: {}", ratio(1));
            let work = rows[toes].minima[1].expect("a minimum");
            assert_eq!(grid.profiles[work.profile].name, "0.80-0.82 at 0.1 m/s");
            assert!(rows[toes].realizable_runs > rows[polyhedra].realizable_runs);
            let polyhedra_there = results
                .iter()
                .find(|(run, _)| {
                    run.scheme == 0 && run.speed_m_s == 0.5 && run.profile == work.profile
                })
                .and_then(|(_, m)| m.as_ref().ok())
                .expect("ran");
            assert!(!polyhedra_there.realizable(), "{polyhedra_there:?}");
        }
    }
}
