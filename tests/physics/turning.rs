//! Turning without the feet colliding (issue 14, item 1): the yaw limits between the feet are
//! the collision-free angles of the soles at the inner edge of the step polygon, so the robot
//! follows yaw rates that jrl-walkgen's 5 degree limit cuts to 0.109 rad/s, and the soles never
//! intersect, on any shipped scenario and on seeded random walks.

use crate::common::{self, closest_soles, separation_m, sole};

use walkgen::geometry::Pose2;
use walkgen::robot::{Foot, Robot};
use walkgen::sim::{Scenario, SimResult, run};

fn robot() -> Robot {
    Robot::load(&common::root().join("robots/hrp2.toml")).unwrap()
}

fn simulate(text: &str, robot: &Robot) -> SimResult {
    let scenario = Scenario::parse(text, std::path::Path::new("inline")).unwrap();
    run(
        &scenario,
        robot,
        scenario.build_solver(robot).as_mut(),
        &mut |_, _| {},
    )
}

#[test]
fn the_collision_free_angles_keep_the_soles_apart_at_the_inner_edge_of_the_step_polygon() {
    let robot = robot();
    let limits = robot.feet_angle();
    eprintln!(
        "HRP-2 collision-free angles: toes together {:.2} deg, toes apart {:.2} deg",
        limits.together_rad.to_degrees(),
        limits.apart_rad.to_degrees()
    );
    // Far wider than jrl-walkgen's 5 degrees; the same both ways, as the sole of hrp2.urdf is
    // centred under the ankle (toes and heels swing in alike).
    assert!(limits.together_rad > 30f64.to_radians(), "{limits:?}");
    assert!(
        (limits.apart_rad - limits.together_rad).abs() < 1e-9,
        "{limits:?}"
    );
    // The right foot landing anywhere on the inner edge of the polygon of a left support, at
    // either limit: the soles stay apart by the clearance; one degree further they come
    // closer than the clearance somewhere.
    let left = Pose2::new(0.0, 0.0, 0.0);
    let stance = sole(&robot, Foot::Left, &left);
    let inner_y = robot
        .step_polygon(Foot::Left)
        .vertices()
        .iter()
        .map(|v| v.y)
        .fold(f64::NEG_INFINITY, f64::max);
    let closest = |yaw: f64| {
        (-28..=28)
            .map(|i| {
                let landing = Pose2::new(i as f64 * 0.01, inner_y, yaw);
                separation_m(&stance, &sole(&robot, Foot::Right, &landing))
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (lo, hi) = limits.range(Foot::Right);
    for yaw in [lo, 0.0, hi] {
        assert!(closest(yaw) >= 0.01 - 1e-9, "{yaw}: {}", closest(yaw));
    }
    for yaw in [lo - 1f64.to_radians(), hi + 1f64.to_radians()] {
        assert!(closest(yaw) < 0.01, "{yaw}: {}", closest(yaw));
    }
}

/// The trunk's mean yaw rate over [6, 11] s of a walk at 0.1 m/s commanded to turn at
/// `wz_rad_s` from 0.8 s, and the run.
fn turning(robot: &Robot, wz_rad_s: f64) -> (f64, SimResult) {
    let text = format!(
        "duration_s = 16.0\n[[command]]\nt_s = 0.8\nvx = 0.1\nwz = {wz_rad_s}\n[[command]]\nt_s = 12.0\n"
    );
    let r = simulate(&text, robot);
    let yaw_at = |t: f64| {
        r.rows
            .iter()
            .find(|row| row.t_s >= t - 1e-9)
            .unwrap()
            .trunk_yaw_rad
    };
    ((yaw_at(11.0) - yaw_at(6.0)) / 5.0, r)
}

#[test]
fn turning_at_0_2_and_0_3_rad_s_is_followed_without_the_soles_touching() {
    let robot = robot();
    for wz in [0.2, 0.3] {
        let (rate, r) = turning(&robot, wz);
        let (gap, at) = closest_soles(&robot, &r);
        eprintln!(
            "commanded {wz} rad/s: turned at {rate:.4} rad/s, soles at least {gap:.4} m apart ({at} s)"
        );
        assert!(r.qp_failures.is_empty(), "{wz}: {:?}", r.qp_failures);
        assert!(r.fell_at_s.is_none(), "{wz}: fell");
        assert!((rate - wz).abs() < 0.1 * wz, "{wz}: turned at {rate}");
        assert!(gap > 0.0, "{wz}: the soles touch at {at} s ({gap} m)");
    }
    // jrl-walkgen's 5 degrees both ways cap the rate at 10 degrees per two 0.8 s steps.
    let mut jrl = robot.clone();
    jrl.max_feet_angle_rad = 5f64.to_radians();
    jrl.max_feet_opening_rad = 5f64.to_radians();
    let (rate, _) = turning(&jrl, 0.2);
    assert!(rate < 0.115, "{rate}");
}

#[test]
fn the_soles_never_intersect_on_any_shipped_scenario() {
    let robot = robot();
    for name in common::shipped_scenarios() {
        let path = common::root().join("scenarios").join(name);
        let scenario = Scenario::load(&path).unwrap();
        let r = run(
            &scenario,
            &robot,
            scenario.build_solver(&robot).as_mut(),
            &mut |_, _| {},
        );
        let (gap, at) = closest_soles(&robot, &r);
        assert!(
            gap > 0.0,
            "{}: the soles touch at {at} s ({gap} m)",
            path.display()
        );
    }
}

#[test]
fn the_soles_never_intersect_on_seeded_random_turning_walks() {
    let robot = robot();
    for seed in 1..=4u64 {
        let mut rng = common::SeededUniform::new(seed);
        let mut uniform = |lo: f64, hi: f64| rng.uniform(lo, hi);
        let mut text = "duration_s = 20.0\n".to_string();
        let mut t = 0.8;
        while t < 15.0 {
            text += &format!(
                "[[command]]\nt_s = {t:.2}\nvx = {:.3}\nvy = {:.3}\nwz = {:.3}\n",
                uniform(-0.1, 0.3),
                uniform(-0.15, 0.15),
                uniform(-0.4, 0.4)
            );
            t += uniform(1.0, 3.0);
        }
        text += "[[command]]\nt_s = 15.0\n";
        let r = simulate(&text, &robot);
        assert!(r.qp_failures.is_empty(), "seed {seed}: {:?}", r.qp_failures);
        let (gap, at) = closest_soles(&robot, &r);
        eprintln!("seed {seed}: soles at least {gap:.4} m apart ({at} s)");
        assert!(
            gap > 0.0,
            "seed {seed}: the soles touch at {at} s ({gap} m)"
        );
    }
}

#[test]
fn turning_at_0_3_rad_s_on_the_realistic_tracker_keeps_the_soles_apart() {
    // The same turn closed through the daemon's core and the realistic HRP-2 tracker (CoP
    // lag, saturation, stabilizer, delayed filtered estimate), with the daemon configured for
    // it, in both feedback modes.
    let robot = robot();
    let text = "duration_s = 16.0\n[[command]]\nt_s = 0.8\nvx = 0.1\nwz = 0.3\n[[command]]\nt_s = 12.0\n[plant]\n";
    for feedback in ["measured", "model"] {
        let scenario = Scenario::parse(
            &format!("feedback = \"{feedback}\"\n{text}"),
            std::path::Path::new("inline"),
        )
        .unwrap();
        let setup = walkgen::sim::TrackerSetup::of(&scenario, &robot).unwrap();
        let run = walkgen::sim::run_tracked(
            &scenario,
            &robot,
            &setup,
            None,
            scenario.build_solver(&robot).as_mut(),
            &mut |_, _| {},
        );
        let p = &run.plant;
        assert!(!p.fallen, "{feedback}: fell {:?}", p.fall);
        assert_eq!(
            p.cop_violations + p.unreachable_steps,
            0,
            "{feedback}: {p:?}"
        );
        let yaw_at = |t: f64| {
            run.sim
                .rows
                .iter()
                .find(|row| row.t_s >= t - 1e-9)
                .unwrap()
                .trunk_yaw_rad
        };
        let rate = (yaw_at(11.0) - yaw_at(6.0)) / 5.0;
        let (gap, at) = closest_soles(&robot, &run.sim);
        eprintln!(
            "{feedback}: turned at {rate:.4} rad/s, soles at least {gap:.4} m apart ({at} s)"
        );
        assert!((rate - 0.3).abs() < 0.03, "{feedback}: turned at {rate}");
        assert!(gap > 0.0, "{feedback}: the soles touch at {at} s ({gap} m)");
    }
}
