//! Physical checks shared by the simulation tests: every recorded run must satisfy them,
//! whatever the scenario.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use walkgen::geometry::{ConvexPolygon, Pose2, Vec2};
use walkgen::model::GRAVITY_M_S2;
use walkgen::robot::{Foot, Robot};
use walkgen::sim::record::{SupportLabel, TrajectoryRow};
use walkgen::sim::{Scenario, SimResult, TrackedRun, TrackerSetup, run, run_tracked};
use walkgen::support::SupportPolygon;

/// Repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A seeded random walk: a new command every 1.2 to 2.4 s (forward -0.1 to 0.3 m/s, sideways
/// up to 0.1 m/s, turning up to 0.2 rad/s), two pushes of up to 0.06 m/s in any direction,
/// and a stop 5 s before the end.
pub fn random_walk(seed: u64) -> Scenario {
    let mut rng = SeededUniform::new(seed);
    let mut uniform = |lo: f64, hi: f64| rng.uniform(lo, hi);
    let duration_s = 20.0;
    let mut text = format!("duration_s = {duration_s}\n");
    let mut t = 0.5;
    while t < duration_s - 5.0 {
        text += &format!(
            "[[command]]\nt_s = {t:.2}\nvx = {:.3}\nvy = {:.3}\nwz = {:.3}\n",
            uniform(-0.1, 0.3),
            uniform(-0.1, 0.1),
            uniform(-0.2, 0.2)
        );
        t += uniform(1.2, 2.4);
    }
    text += &format!("[[command]]\nt_s = {:.2}\n", duration_s - 5.0);
    for _ in 0..2 {
        let (angle, size) = (
            uniform(-std::f64::consts::PI, std::f64::consts::PI),
            uniform(0.02, 0.06),
        );
        text += &format!(
            "[[push]]\nt_s = {:.3}\ndvx = {:.4}\ndvy = {:.4}\n",
            uniform(2.0, duration_s - 6.0),
            size * angle.cos(),
            size * angle.sin()
        );
    }
    Scenario::parse(&text, std::path::Path::new(&format!("random-walk-{seed}"))).unwrap()
}

/// The shipped scenarios, file names sorted.
pub fn shipped_scenarios() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(root().join("scenarios"))
        .expect("scenarios/")
        .map(|e| {
            e.expect("scenarios/ entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 8, "scenarios/ lost some: {names:?}");
    names
}

/// A scenario's text: stand 1 s, walk forward at `vx` until 9 s, stop and stand 3 s (12 s
/// in all). The speed ramps up by 0.05 m/s every 0.2 s (0.25 m/s^2), as the daemon's rate
/// limit (`command_limits.linear_acceleration_m_s2`) has it.
pub fn ramped_walk_text(vx: f64) -> String {
    let mut text = String::from("duration_s = 12.0\n");
    let steps = (vx / 0.05).ceil() as usize;
    for i in 1..=steps {
        let v = (i as f64 * 0.05).min(vx);
        text += &format!("[[command]]\nt_s = {}\nvx = {v}\n", 0.8 + 0.2 * i as f64);
    }
    text += "[[command]]\nt_s = 9.0\nvx = 0.0\n";
    text
}

/// Runs `scenario` on the realistic tracker plant (its LIPM body), the daemon configured for
/// it ([`TrackerSetup::of`]), with the scenario's solver.
pub fn run_on_tracker(scenario: &Scenario, robot: &Robot) -> TrackedRun {
    let setup = TrackerSetup::of(scenario, robot).expect("tracker setup");
    let mut solver = scenario.build_solver(robot);
    run_tracked(
        scenario,
        robot,
        &setup,
        None,
        solver.as_mut(),
        &mut |_, _| {},
    )
}

/// What every closed-loop walk on the tracker plant must show (`what` names it in a
/// failure): no fall, no CoP violation nor unreachable step, the realized CoP inside the real
/// soles at every tick, no QP failure, no guard fault nor rejected reference, and finite
/// references.
pub fn check_tracked_walk(run: &TrackedRun, what: &str) {
    let p = &run.plant;
    assert!(!p.fallen, "{what}: fell: {:?}", p.fall);
    assert_eq!(
        (p.cop_violations, p.unreachable_steps),
        (0, 0),
        "{what}: {:?}",
        p.first_violation
    );
    assert!(
        run.sim.min_cop_margin_m >= -1e-9,
        "{what}: the realized CoP left the soles by {} m",
        -run.sim.min_cop_margin_m
    );
    assert_eq!(
        run.sim.qp_failures.len(),
        0,
        "{what}: {:?}",
        run.sim.qp_failures
    );
    assert_eq!(
        (run.core.guard_faults, run.core.references_rejected),
        (0, 0),
        "{what}"
    );
    assert!(run.references_finite, "{what}: a reference was not finite");
}

/// Loads a shipped scenario and its robot, and runs it with the scenario's solver.
pub fn run_shipped(name: &str) -> (Scenario, Robot, SimResult) {
    let path = root().join("scenarios").join(name);
    let scenario = Scenario::load(&path).expect("scenario loads");
    run_scenario(scenario, &path)
}

/// Runs a scenario given as text (robot: the shipped HRP-2).
pub fn run_text(text: &str) -> (Scenario, Robot, SimResult) {
    let path = root().join("scenarios").join("inline.toml");
    let scenario = Scenario::parse(text, &path).expect("scenario parses");
    run_scenario(scenario, &path)
}

fn run_scenario(scenario: Scenario, path: &Path) -> (Scenario, Robot, SimResult) {
    let robot_path = scenario.robot_path(path, Some(&root().join("robots/hrp2.toml")));
    // The scenario's `[vertical]` and `[constraints]` over the robot's, as `walkgen sim`
    // applies them.
    let file = walkgen::robot::RobotFile::read(&robot_path).expect("robot reads");
    let robot = scenario.robot(path, file).expect("robot resolves");
    let mut solver = scenario.build_solver(&robot);
    let result = run(&scenario, &robot, solver.as_mut(), &mut |_, _| {});
    (scenario, robot, result)
}

fn pose(row: &TrajectoryRow, foot: Foot) -> Pose2 {
    let f = match foot {
        Foot::Left => row.left,
        Foot::Right => row.right,
    };
    Pose2::new(f.x_m, f.y_m, f.yaw_rad)
}

/// Both feet of `row` (index [`Foot::index`]), as [`SupportPolygon::set`] takes them.
fn feet_of(row: &TrajectoryRow) -> [Pose2; 2] {
    [pose(row, Foot::Left), pose(row, Foot::Right)]
}

/// The stance foot of a support label (`None`: double support).
fn stance_of(support: SupportLabel) -> Option<Foot> {
    match support {
        SupportLabel::Left => Some(Foot::Left),
        SupportLabel::Right => Some(Foot::Right),
        SupportLabel::Double => None,
    }
}

const TOL: f64 = 1e-6;

/// CoP inside the shrunk support sole at every MPC sample in single support, inside the true
/// sole (or the hull of both soles while standing) at every row, and inside the hull of both
/// soles shrunk by the margin at every row of a double support between two steps (the LMPC
/// constrains the CoP's whole path from one support to the next; while standing only the
/// samples are constrained and the margin covers the path between them).
pub fn check_cop(robot: &Robot, r: &SimResult, ticks_per_sample: usize) {
    assert_eq!(
        r.fell_at_s, None,
        "the robot fell (capture margin {})",
        r.min_capture_margin_m
    );
    let between_steps = double_supports_between_steps(robot, r);
    // The core's support polygons (the ones the LMPC, the guard and the fake robot use), of
    // the real soles and of the soles shrunk by the margin.
    let mut real = SupportPolygon::of_soles(robot, 0.0);
    let mut shrunk = SupportPolygon::of_soles(robot, robot.cop_margin_m);
    for (i, row) in r.rows.iter().enumerate() {
        let cop = Vec2::new(row.cop_m[0], row.cop_m[1]);
        let (feet, stance) = (feet_of(row), stance_of(row.support));
        let true_region = if stance.is_none() && between_steps[i] {
            shrunk.set(None, &feet)
        } else {
            real.set(stance, &feet)
        };
        assert!(
            true_region.contains(cop, TOL),
            "t = {}: CoP {cop:?} outside the support ({:?}), distance {}",
            row.t_s,
            row.support,
            true_region.signed_distance(cop)
        );
        if i % ticks_per_sample == 0
            && let Some(foot) = stance
        {
            let p = shrunk.set(Some(foot), &feet);
            assert!(
                p.contains(cop, TOL),
                "sample t = {}: CoP outside the support shrunk by the margin: {}",
                row.t_s,
                p.signed_distance(cop)
            );
        }
    }
    assert!(
        r.min_cop_margin_m >= -TOL,
        "min margin {}",
        r.min_cop_margin_m
    );
}

/// For each row, whether it lies in a double support between two steps: a run of double-support
/// rows with single supports on both sides, no longer than the robot's double support.
fn double_supports_between_steps(robot: &Robot, r: &SimResult) -> Vec<bool> {
    let ds_rows = (robot.timing.double_support_s / robot.timing.control_period_s).round() as usize;
    let double = |i: usize| r.rows[i].support == SupportLabel::Double;
    let mut out = vec![false; r.rows.len()];
    let mut i = 0;
    while i < r.rows.len() {
        if !double(i) {
            i += 1;
            continue;
        }
        let start = i;
        while i < r.rows.len() && double(i) {
            i += 1;
        }
        if start > 0 && i < r.rows.len() && i - start <= ds_rows + 1 {
            out[start..i].fill(true);
        }
    }
    out
}

/// Every row satisfies the LIPM, and consecutive rows follow a piecewise-constant jerk
/// (except across pushes, which change the velocity).
pub fn check_dynamics(robot: &Robot, r: &SimResult, push_ticks: &[usize]) {
    let dt = robot.timing.control_period_s;
    let flat = robot.vertical.is_flat(robot.com_height_m);
    for row in &r.rows {
        // h/g (2.39), or the time-variant c^z / (c''^z + g) of the row's height (3.5).
        let h_g = row.com_m[2] / (row.com_acc_m_s2[2] + GRAVITY_M_S2);
        for axis in 0..2 {
            let expected = row.com_m[axis] - h_g * row.com_acc_m_s2[axis];
            assert!(
                (row.cop_m[axis] - expected).abs() < 1e-6,
                "t = {}: cop != com - c^z/(c''^z + g) acc",
                row.t_s
            );
        }
        if flat {
            assert!((row.com_m[2] - robot.com_height_m).abs() < 1e-12);
            assert_eq!((row.com_vel_m_s[2], row.com_acc_m_s2[2]), (0.0, 0.0));
        }
    }
    for (k, w) in r.rows.windows(2).enumerate() {
        if push_ticks.contains(&(k + 1)) {
            continue;
        }
        for axis in 0..2 {
            let (a0, a1) = (w[0].com_acc_m_s2[axis], w[1].com_acc_m_s2[axis]);
            let (v0, v1) = (w[0].com_vel_m_s[axis], w[1].com_vel_m_s[axis]);
            let (p0, p1) = (w[0].com_m[axis], w[1].com_m[axis]);
            let jerk = (a1 - a0) / dt;
            let v = v0 + a0 * dt + jerk * dt * dt / 2.0;
            let p = p0 + v0 * dt + a0 * dt * dt / 2.0 + jerk * dt * dt * dt / 6.0;
            assert!((v - v1).abs() < 1e-9, "t = {}: velocity jump", w[1].t_s);
            assert!((p - p1).abs() < 1e-9, "t = {}: position jump", w[1].t_s);
        }
    }
}

/// Each landed step inside the kinematic polygon of the foot it lands beside; the feet never
/// cross (the right ankle to the right of the left foot) and the soles never intersect;
/// yaws within the feet-angle and hip-yaw limits.
pub fn check_feet(robot: &Robot, r: &SimResult) {
    let mut last = [None, None];
    for f in &r.footsteps {
        let idx = if f.foot == Foot::Left { 0 } else { 1 };
        let other = 1 - idx;
        if f.index >= 2 {
            let support_foot = f.foot.other();
            let support: Pose2 = last[other].expect("the other foot is down");
            let local = support.to_local(Vec2::new(f.x_m, f.y_m));
            let polygon = robot.step_polygon(support_foot);
            assert!(
                polygon.contains(local, TOL),
                "step {} at local {local:?} outside the kinematic polygon",
                f.index
            );
        }
        last[idx] = Some(Pose2::new(f.x_m, f.y_m, f.yaw_rad));
    }
    let limits = robot.feet_angle();
    for row in &r.rows {
        let l = pose(row, Foot::Left);
        let rt = pose(row, Foot::Right);
        let local = l.to_local(rt.position_m);
        assert!(local.y < 0.0, "t = {}: feet crossed: {local:?}", row.t_s);
        let gap = separation_m(&sole(robot, Foot::Left, &l), &sole(robot, Foot::Right, &rt));
        assert!(gap > 0.0, "t = {}: the soles intersect ({gap} m)", row.t_s);
        // Left yaw minus right yaw: positive with the toes apart.
        let opening = l.yaw_rad - rt.yaw_rad;
        assert!(
            opening >= -limits.together_rad - 1e-9 && opening <= limits.apart_rad + 1e-9,
            "t = {}: feet yaw difference {opening} out of [{}, {}]",
            row.t_s,
            -limits.together_rad,
            limits.apart_rad
        );
        for (foot, p) in [(Foot::Left, l), (Foot::Right, rt)] {
            let (lo, hi) = robot.hip_yaw.range(foot);
            let hip = row.trunk_yaw_rad - p.yaw_rad;
            assert!(
                hip >= lo - 1e-9 && hip <= hi + 1e-9,
                "t = {}: hip yaw {hip} out of [{lo}, {hi}]",
                row.t_s
            );
        }
    }
}

/// The sole of `foot` at `pose`, world frame.
pub fn sole(robot: &Robot, foot: Foot, pose: &Pose2) -> ConvexPolygon {
    robot.sole.polygon(foot, 0.0).to_world(pose)
}

/// The largest gap between the projections of two convex polygons on the edge normals of
/// either (separating axis theorem): positive when they are apart, by at least that much.
pub fn separation_m(a: &ConvexPolygon, b: &ConvexPolygon) -> f64 {
    let mut best = f64::NEG_INFINITY;
    for (p, q) in [(a, b), (b, a)] {
        let v = p.vertices();
        for i in 0..v.len() {
            let edge = v[(i + 1) % v.len()] - v[i];
            let n = Vec2::new(edge.y, -edge.x).normalize();
            let project = |poly: &ConvexPolygon| {
                poly.vertices()
                    .iter()
                    .map(|x| x.dot(&n))
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
                        (lo.min(d), hi.max(d))
                    })
            };
            let (plo, phi) = project(p);
            let (qlo, qhi) = project(q);
            best = best.max(qlo - phi).max(plo - qhi);
        }
    }
    best
}

/// The smallest sole separation over the rows of a run (both soles in the ground plane, a
/// swinging foot too), and when.
pub fn closest_soles(robot: &Robot, r: &SimResult) -> (f64, f64) {
    r.rows
        .iter()
        .map(|row| {
            let pose = |f: &walkgen::sim::record::FootPose| Pose2::new(f.x_m, f.y_m, f.yaw_rad);
            let gap = separation_m(
                &sole(robot, Foot::Left, &pose(&row.left)),
                &sole(robot, Foot::Right, &pose(&row.right)),
            );
            (gap, row.t_s)
        })
        .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a })
}

/// Row at time `t_s`.
pub fn row_at(r: &SimResult, dt: f64, t_s: f64) -> &TrajectoryRow {
    &r.rows[(t_s / dt).round() as usize]
}

/// Mean CoM velocity between two times, world frame.
pub fn mean_velocity(r: &SimResult, dt: f64, t0: f64, t1: f64) -> Vec2 {
    let a = row_at(r, dt, t0);
    let b = row_at(r, dt, t1);
    Vec2::new(b.com_m[0] - a.com_m[0], b.com_m[1] - a.com_m[1]) / (t1 - t0)
}

/// The run ends standing in double support, feet aligned, the CoM at rest between the feet.
pub fn check_ends_standing(robot: &Robot, r: &SimResult) {
    let last = r.rows.last().expect("rows");
    assert_eq!(last.support, SupportLabel::Double);
    let l = pose(last, Foot::Left);
    let rt = pose(last, Foot::Right);
    let local = l.to_local(rt.position_m);
    assert!(local.x.abs() < 1e-6, "feet not aligned: {local:?}");
    assert!((l.yaw_rad - rt.yaw_rad).abs() < 1e-9);
    let com = Vec2::new(last.com_m[0], last.com_m[1]);
    let com_local = l.to_local(com);
    assert!(
        com_local.y < 0.0 && com_local.y > local.y,
        "CoM not between the feet laterally: {com_local:?}"
    );
    assert!(
        SupportPolygon::of_soles(robot, robot.cop_margin_m)
            .set(None, &feet_of(last))
            .contains(com, TOL),
        "CoM not above the double-support polygon"
    );
    let speed = last.com_vel_m_s[0].hypot(last.com_vel_m_s[1]);
    assert!(speed < 0.03, "still moving at {speed} m/s");
}

/// A seeded uniform generator (xorshift64*) for the random walks of the tests: the same seed
/// gives the same walk on every machine.
pub struct SeededUniform(u64);

impl SeededUniform {
    /// The generator of `seed` (any value, 0 too).
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }

    /// A number uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}
