//! Footstep plans and goals (2.1.2) in closed loop with the simulated LIPM: every planned
//! foothold lands where the plan put it, the physics checks of chapter 2 hold row by row, a
//! goal is reached standing from several starting poses, and switching between velocity, plan
//! and goal at ten phases of a step keeps the CoP inside the soles.

use crate::common::*;
use walkgen::geometry::{Pose2, Vec2};
use walkgen::robot::{Foot, Robot};
use walkgen::sim::SimResult;
use walkgen::sim::plan_check::plan_realization;
use walkgen::sim::record::SupportLabel;

const TICKS_PER_SAMPLE: usize = 20;

/// A plan entry at `t_s` of `footholds` (foot, x, y, yaw), world frame unless `extra` says.
fn plan_entry(t_s: f64, extra: &str, footholds: &[(Foot, f64, f64, f64)]) -> String {
    let holds: Vec<String> = footholds
        .iter()
        .map(|(foot, x, y, yaw)| {
            let foot = if *foot == Foot::Left { "left" } else { "right" };
            format!("{{ foot = \"{foot}\", x = {x}, y = {y}, yaw = {yaw} }}")
        })
        .collect();
    format!(
        "[[plan]]\nt_s = {t_s}\n{extra}\nfootholds = [{}]\n",
        holds.join(", ")
    )
}

/// The chapter 2 checks, no QP failure and no refused plan; every planned foothold that
/// landed within 1e-9 m and rad of the plan; returns how many landed.
fn check_realized(robot: &Robot, r: &SimResult) -> usize {
    assert!(r.qp_failures.is_empty(), "QP failures {:?}", r.qp_failures);
    assert!(
        r.steering_rejections.is_empty(),
        "refused: {:?}",
        r.steering_rejections
    );
    check_cop(robot, r, TICKS_PER_SAMPLE);
    check_dynamics(robot, r, &[]);
    check_feet(robot, r);
    let p = plan_realization(&r.planned_footholds, &r.footsteps, &[]);
    assert_eq!(p.wrong_foot, 0);
    assert!(
        p.max_position_error_m < 1e-9 && p.max_yaw_error_rad < 1e-9,
        "footholds missed by {} m, {} rad",
        p.max_position_error_m,
        p.max_yaw_error_rad
    );
    p.footholds_landed
}

/// The last row stands in double support on the last footstep of each foot, at rest.
fn check_stands_on_last_footsteps(r: &SimResult) {
    let last = r.rows.last().expect("rows");
    assert_eq!(last.support, SupportLabel::Double);
    for (foot, row_foot) in [(Foot::Left, last.left), (Foot::Right, last.right)] {
        let landed = r.footsteps.iter().rfind(|f| f.foot == foot).unwrap();
        assert!((row_foot.x_m - landed.x_m).hypot(row_foot.y_m - landed.y_m) < 1e-12);
    }
    let speed = last.com_vel_m_s[0].hypot(last.com_vel_m_s[1]);
    assert!(speed < 0.03, "still moving at {speed} m/s");
}

#[test]
fn straight_lateral_turning_and_mixed_plans_land_exactly() {
    use Foot::{Left, Right};
    let straight = [
        (Left, 0.1, 0.105, 0.0),
        (Right, 0.3, -0.1, 0.0),
        (Left, 0.5, 0.1, 0.0),
        (Right, 0.7, -0.1, 0.0),
        (Left, 0.7, 0.105, 0.0),
    ];
    let lateral = [
        (Left, 0.0, 0.3, 0.0),
        (Right, 0.0, 0.09, 0.0),
        (Left, 0.0, 0.4, 0.0),
        (Right, 0.0, 0.19, 0.0),
    ];
    let turning = [
        (Left, 0.05, 0.11, 0.3),
        (Right, 0.08, -0.1, 0.6),
        (Left, 0.0, 0.15, 0.9),
        (Right, 0.1, -0.06, 1.2),
        (Left, -0.08, 0.14, 1.4),
        (Right, 0.13, 0.1, 1.4),
    ];
    let mixed = [
        (Right, 0.02, -0.28, -0.2),
        (Left, 0.2, -0.05, -0.3),
        (Right, 0.3, -0.33, -0.2),
        (Left, 0.3, -0.12, 0.1),
        (Right, 0.2, -0.38, 0.2),
        (Left, 0.1, -0.17, 0.1),
        (Right, 0.12, -0.38, 0.1),
    ];
    for (name, holds) in [
        ("straight", &straight[..]),
        ("lateral", &lateral[..]),
        ("turning", &turning[..]),
        ("mixed", &mixed[..]),
    ] {
        let text = format!("duration_s = 12.0\n{}", plan_entry(0.5, "", holds));
        let (_, robot, r) = run_text(&text);
        assert_eq!(check_realized(&robot, &r), holds.len(), "{name}");
        assert_eq!(r.footsteps.len(), holds.len() + 2, "{name}: no extra step");
        check_stands_on_last_footsteps(&r);
    }
}

#[test]
fn a_plan_in_the_support_frame_ending_with_continue_goes_on_under_the_command() {
    // Relative to the right foot that supports the first step (at (0, -0.095)); after the
    // plan a command entry turns the walk into a velocity walk, and the run ends standing.
    let plan = plan_entry(
        0.5,
        "frame = \"support\"\nend = \"continue\"",
        &[
            (Foot::Left, 0.1, 0.2, 0.0),
            (Foot::Right, 0.3, 0.0, 0.0),
            (Foot::Left, 0.5, 0.2, 0.0),
        ],
    );
    let text = format!(
        "duration_s = 12.0\n{plan}[[command]]\nt_s = 4.5\nvx = 0.2\n[[command]]\nt_s = 7.5\n"
    );
    let (_, robot, r) = run_text(&text);
    assert_eq!(check_realized(&robot, &r), 3);
    let first = &r.footsteps[2];
    assert!((first.x_m - 0.1).abs() < 1e-12 && (first.y_m - 0.105).abs() < 1e-12);
    assert!(r.footsteps.len() > 3 + 2 + 2, "it went on walking");
    check_ends_standing(&robot, &r);
}

/// Walks under `commands` (t_s, vx, vy, wz) to some pose, then to `goal` (x, y, yaw in the
/// world) at `goal_t_s`; returns the run.
fn walk_then_goal(
    commands: &[(f64, f64, f64, f64)],
    goal_t_s: f64,
    goal: (f64, f64, f64),
) -> (Robot, SimResult) {
    // Long enough for the far goal (7 m at up to 0.35 m/s, from rest).
    let mut text = "duration_s = 45.0\n".to_string();
    for (t, vx, vy, wz) in commands {
        text += &format!("[[command]]\nt_s = {t}\nvx = {vx}\nvy = {vy}\nwz = {wz}\n");
    }
    text += &format!(
        "[[goal]]\nt_s = {goal_t_s}\nx = {}\ny = {}\nyaw = {}\n",
        goal.0, goal.1, goal.2
    );
    let (_, robot, r) = run_text(&text);
    (robot, r)
}

#[test]
fn goals_are_reached_standing_from_several_starting_poses() {
    let cases = [
        // From standing in half-sitting.
        (vec![], 0.5, (1.2, 0.4, 0.6)),
        // Walking forward, the goal behind and to the right.
        (vec![(0.5, 0.25, 0.0, 0.0)], 3.0, (-0.5, -0.6, -1.0)),
        // Turning, the goal ahead while the command still turns the robot.
        (vec![(0.5, 0.1, 0.0, 0.3)], 4.1, (1.5, 1.5, 2.5)),
        // Stepping sideways, then stopped, the goal on the other side.
        (
            vec![(0.5, 0.0, 0.15, 0.0), (3.0, 0.0, 0.0, 0.0)],
            7.0,
            (0.3, -0.5, 0.0),
        ),
        // A far goal, more footsteps than one plan holds.
        (vec![], 0.5, (7.0, -1.0, -0.5)),
    ];
    for (commands, t, goal) in cases {
        let (robot, r) = walk_then_goal(&commands, t, goal);
        check_realized(&robot, &r);
        check_ends_standing(&robot, &r);
        let last = r.rows.last().unwrap();
        let mid = Vec2::new(
            0.5 * (last.left.x_m + last.right.x_m),
            0.5 * (last.left.y_m + last.right.y_m),
        );
        let error_m = (mid - Vec2::new(goal.0, goal.1)).norm();
        let yaw = 0.5 * (last.left.yaw_rad + last.right.yaw_rad);
        let yaw_error = walkgen::footstep_plan::wrap_rad(yaw - goal.2).abs();
        assert!(
            error_m < 0.02 && yaw_error < 2f64.to_radians(),
            "goal {goal:?}: {error_m} m, {yaw_error} rad off"
        );
    }
}

#[test]
fn switching_between_velocity_plan_and_goal_at_ten_phases_keeps_the_cop_in_the_soles() {
    let period_s = 0.8;
    for phase in 0..10 {
        let shift = phase as f64 * period_s / 10.0;
        // Velocity, then a plan relative to the support, then a goal, then velocity again,
        // then a stop; each switch `shift` into a step. The plan starts with whichever foot
        // swings next there: of the two orders exactly one is taken.
        let mut taken = 0;
        for first in [Foot::Left, Foot::Right] {
            let side = first.side_sign();
            let plan = plan_entry(
                2.5 + shift,
                "frame = \"support\"\nend = \"continue\"",
                &[
                    (first, 0.2, side * 0.2, 0.0),
                    (first.other(), 0.35, 0.0, 0.0),
                    (first, 0.5, side * 0.2, 0.0),
                ],
            );
            let text = format!(
                "duration_s = 20.0\n[[command]]\nt_s = 0.5\nvx = 0.2\n[[command]]\nt_s = {}\nvx = 0.1\nvy = 0.05\n[[command]]\nt_s = 14.0\n{plan}[[goal]]\nt_s = {}\nframe = \"support\"\nx = 0.6\ny = 0.2\nyaw = 0.3\n",
                8.0 + shift,
                5.0 + shift
            );
            let (_, robot, r) = run_text(&text);
            assert!(
                r.qp_failures.is_empty(),
                "phase {phase}: {:?}",
                r.qp_failures
            );
            check_cop(&robot, &r, TICKS_PER_SAMPLE);
            check_dynamics(&robot, &r, &[]);
            check_feet(&robot, &r);
            check_ends_standing(&robot, &r);
            let p = plan_realization(&r.planned_footholds, &r.footsteps, &[]);
            assert!(p.max_position_error_m < 1e-9, "phase {phase}: {p:?}");
            match r.steering_rejections.as_slice() {
                [] => {
                    taken += 1;
                    // The plan's three footholds and the goal's all landed.
                    assert!(p.footholds_landed >= 5, "phase {phase}: {p:?}");
                }
                [(_, why)] => assert!(why.contains("first foothold must be"), "{why}"),
                more => panic!("phase {phase}: {more:?}"),
            }
        }
        assert_eq!(taken, 1, "phase {phase}");
    }
}

#[test]
fn seeded_random_feasible_plans_land_exactly() {
    let robot = Robot::load(&root().join("robots/hrp2.toml")).unwrap();
    let polygon = |support: Foot| robot.step_polygon(support);
    let limits = robot.feet_angle();
    for seed in 0..6u64 {
        let mut rng = SeededUniform::new(seed);
        // From the right foot in half-sitting, footholds drawn inside the step polygon of the
        // one before (shrunk by 2 cm) and within half the feet-angle limits.
        let mut previous = (Foot::Right, Pose2::new(0.0, -0.095, 0.0));
        let mut holds = Vec::new();
        while holds.len() < 8 {
            let foot = previous.0.other();
            let local = Vec2::new(
                rng.uniform(-0.25, 0.25),
                foot.side_sign() * rng.uniform(0.2, 0.38),
            );
            if polygon(previous.0).signed_distance(local) < 0.02 {
                continue;
            }
            let (lo, hi) = limits.range(foot);
            let yaw = previous.1.yaw_rad + rng.uniform(0.5 * lo, 0.5 * hi).clamp(-0.3, 0.3);
            let p = previous.1.to_world(local);
            holds.push((foot, p.x, p.y, yaw));
            previous = (foot, Pose2::new(p.x, p.y, yaw));
        }
        let text = format!("duration_s = 12.0\n{}", plan_entry(0.5, "", &holds));
        let (_, robot, r) = run_text(&text);
        if !r.steering_rejections.is_empty() || !r.qp_failures.is_empty() {
            panic!(
                "seed {seed}: {:?} {:?} for {holds:?}",
                r.steering_rejections, r.qp_failures
            );
        }
        assert_eq!(check_realized(&robot, &r), holds.len(), "seed {seed}");
        check_stands_on_last_footsteps(&r);
    }
}

#[test]
fn bad_plans_are_refused_as_a_whole_with_the_reason_and_the_walk_goes_on() {
    let good = [(Foot::Left, 0.2, 0.105, 0.0), (Foot::Right, 0.4, -0.1, 0.0)];
    let cases = [
        (vec![(Foot::Right, 0.2, -0.3, 0.0)], "Left foot"),
        (
            vec![(Foot::Left, 0.2, 0.105, 0.0), (Foot::Right, 0.4, 0.3, 0.0)],
            "crosses",
        ),
        (
            vec![(Foot::Left, 0.9, 0.105, 0.0)],
            "outside the step polygon",
        ),
        (vec![(Foot::Left, 0.1, 0.105, 1.2)], "feet-angle"),
        (
            vec![(Foot::Left, 0.1, 0.105, 0.0), (Foot::Left, 0.2, 0.3, 0.0)],
            "same foot",
        ),
    ];
    for (holds, why) in cases {
        // The bad plan comes while the good one is walked: it is refused and the good one
        // stays in force.
        let text = format!(
            "duration_s = 8.0\n{}{}",
            plan_entry(0.5, "", &good),
            plan_entry(1.0, "", &holds)
        );
        let (_, robot, r) = run_text(&text);
        assert_eq!(r.steering_rejections.len(), 1, "{why}");
        let (t, message) = &r.steering_rejections[0];
        assert_eq!(*t, 1.0);
        assert!(
            message.starts_with("plan[1]: ") && message.contains(why),
            "{message}"
        );
        assert_eq!(r.footsteps.len(), 4, "{why}: the good plan was walked");
        check_realized_after_refusal(&robot, &r);
    }
    // A plan for the past: footstep 1 has landed at 1.5 s.
    let text = format!(
        "duration_s = 8.0\n{}{}",
        plan_entry(0.5, "", &good),
        plan_entry(2.0, "first_step = 1", &[(Foot::Right, 0.4, -0.1, 0.0)])
    );
    let (_, _, r) = run_text(&text);
    assert_eq!(r.steering_rejections.len(), 1);
    assert!(
        r.steering_rejections[0]
            .1
            .contains("first that can still change is 2")
    );
}

fn check_realized_after_refusal(robot: &Robot, r: &SimResult) {
    assert!(r.qp_failures.is_empty());
    check_cop(robot, r, TICKS_PER_SAMPLE);
    let p = plan_realization(&r.planned_footholds, &r.footsteps, &[]);
    assert!(p.max_position_error_m < 1e-9);
}

/// A solver that fails its next solve when told to, and otherwise solves with the real one.
struct FailingOnce {
    inner: Box<dyn walkgen::qp::QpSolver>,
    fail_next: bool,
}

impl walkgen::qp::QpSolver for FailingOnce {
    fn solve(
        &mut self,
        qp: &walkgen::qp::QpProblem,
        x: &mut nalgebra::DVector<f64>,
    ) -> Result<walkgen::qp::SolveReport, walkgen::qp::QpError> {
        if std::mem::take(&mut self.fail_next) {
            return Err(walkgen::qp::QpError::Infeasible {
                rows: qp.upper.len(),
                vars: qp.num_variables(),
            });
        }
        self.inner.solve(qp, x)
    }

    fn name(&self) -> &'static str {
        "failing-once"
    }
}

#[test]
fn a_plan_whose_first_qp_fails_is_refused_and_the_walk_goes_on_under_the_one_before() {
    use walkgen::controller::{TrunkVelocity, WalkingController, initial_configuration};
    use walkgen::footstep_plan::{Foothold, FootstepPlan, PlanEnd, PlanFrame, PlanRejection};
    let robot = Robot::load(&root().join("robots/hrp2.toml")).unwrap();
    let (com, left, right) = initial_configuration(&robot);
    let mut ctrl = WalkingController::new(&robot, robot.weights, com, left, right);
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
    let mut solver = FailingOnce {
        inner: walkgen::qp::SolverKind::ActiveSet.build(variables, rows),
        fail_next: false,
    };
    let plan = |x: f64| {
        FootstepPlan::from_footholds(
            &[
                Foothold {
                    foot: Foot::Left,
                    pose: Pose2::new(x, 0.105, 0.0),
                },
                Foothold {
                    foot: Foot::Right,
                    pose: Pose2::new(x, -0.1, 0.0),
                },
            ],
            PlanEnd::Stop,
        )
        .unwrap()
    };
    let mut state = com;
    let mut landed = Vec::new();
    for tick in 0..1600u64 {
        if let Some(td) = ctrl.advance(tick) {
            landed.push(td.pose);
        }
        if tick == 10 {
            ctrl.set_footstep_plan(&plan(0.2), PlanFrame::World, None)
                .unwrap();
        }
        if tick == 20 {
            // Taken, then refused at its first replan (whose QP fails).
            ctrl.set_footstep_plan(&plan(0.25), PlanFrame::World, None)
                .unwrap();
            solver.fail_next = true;
        }
        ctrl.replan(tick, state, TrunkVelocity::default(), &mut solver)
            .expect("the replan is redone under the plan before");
        let rejection = ctrl.take_plan_rejection();
        assert_eq!(rejection.is_some(), tick == 20, "tick {tick}");
        if let Some(why) = rejection {
            assert_eq!(why, PlanRejection::Unwalkable);
            assert!(why.to_string().contains("cannot walk"));
        }
        state = ctrl.planned_com(tick + 1);
    }
    let xs: Vec<f64> = landed.iter().map(|p| p.position_m.x).collect();
    assert_eq!(xs, [0.2, 0.2], "the first plan was walked");
}

/// Runs `text` on the realistic tracker plant (the daemon's core and the fake robot, CoP lag,
/// stabilizer, delay, noise), the plans and goals sent as messages.
fn run_on_tracker(text: &str) -> walkgen::sim::TrackedRun {
    let scenario =
        walkgen::sim::Scenario::parse(text, std::path::Path::new("inline-tracker")).unwrap();
    let robot = Robot::load(&root().join("robots/hrp2.toml")).unwrap();
    let setup = walkgen::sim::TrackerSetup::of(&scenario, &robot).unwrap();
    let mut solver = scenario.build_solver(&robot);
    walkgen::sim::run_tracked(
        &scenario,
        &robot,
        &setup,
        None,
        solver.as_mut(),
        &mut |_, _| {},
    )
}

/// No fall, no QP failure, no guard fault or CoP correction, the realized CoP inside the real
/// soles at every tick, and every planned foothold landed exactly.
fn check_tracked(run: &walkgen::sim::TrackedRun, what: &str) {
    let r = &run.sim;
    assert_eq!(r.fell_at_s, None, "{what}: fell");
    assert!(r.qp_failures.is_empty(), "{what}: {:?}", r.qp_failures);
    assert_eq!(run.core.guard_faults, 0, "{what}");
    assert_eq!(run.core.cop_corrections, 0, "{what}");
    assert!(
        r.min_cop_margin_m > 0.0,
        "{what}: CoP margin {}",
        r.min_cop_margin_m
    );
    let p = plan_realization(&r.planned_footholds, &r.footsteps, &[]);
    assert!(p.max_position_error_m < 1e-9, "{what}: {p:?}");
}

#[test]
fn on_the_realistic_tracker_goals_are_reached_and_switches_keep_the_cop_in_the_soles() {
    // Goals from standing and from walking (forward, turning).
    for (commands, t, goal) in [
        ("", 0.5, (1.0, -0.4, -0.8)),
        ("[[command]]\nt_s = 0.5\nvx = 0.25\n", 3.0, (0.2, 0.6, 1.5)),
        (
            "[[command]]\nt_s = 0.5\nvx = 0.1\nwz = 0.3\n",
            4.1,
            (1.5, 1.5, 2.5),
        ),
    ] {
        let text = format!(
            "duration_s = 25.0\n{commands}[[goal]]\nt_s = {t}\nx = {}\ny = {}\nyaw = {}\n",
            goal.0, goal.1, goal.2
        );
        let run = run_on_tracker(&text);
        check_tracked(&run, &format!("goal {goal:?}"));
        let r = &run.sim;
        assert!(
            r.steering_rejections.is_empty(),
            "{:?}",
            r.steering_rejections
        );
        let last = r.rows.last().unwrap();
        assert_eq!(last.support, SupportLabel::Double);
        let mid = Vec2::new(
            0.5 * (last.left.x_m + last.right.x_m),
            0.5 * (last.left.y_m + last.right.y_m),
        );
        let yaw = 0.5 * (last.left.yaw_rad + last.right.yaw_rad);
        assert!(
            (mid - Vec2::new(goal.0, goal.1)).norm() < 0.02,
            "{goal:?}: {mid:?}"
        );
        assert!(walkgen::footstep_plan::wrap_rad(yaw - goal.2).abs() < 2f64.to_radians());
        let speed = last.com_vel_m_s[0].hypot(last.com_vel_m_s[1]);
        assert!(speed < 0.03, "{goal:?}: still moving at {speed} m/s");
    }
    // Velocity, goal, velocity again, at ten phases of a step.
    for phase in 0..10 {
        let shift = phase as f64 * 0.08;
        let text = format!(
            "duration_s = 16.0\n[[command]]\nt_s = 0.5\nvx = 0.2\n[[command]]\nt_s = {}\nvx = 0.15\nwz = 0.1\n[[command]]\nt_s = 11.0\n[[goal]]\nt_s = {}\nframe = \"support\"\nx = 0.5\ny = -0.2\nyaw = -0.3\n",
            6.5 + shift,
            2.5 + shift
        );
        let run = run_on_tracker(&text);
        check_tracked(&run, &format!("phase {phase}"));
        assert!(
            run.sim.steering_rejections.is_empty(),
            "{:?}",
            run.sim.steering_rejections
        );
        let p = plan_realization(&run.sim.planned_footholds, &run.sim.footsteps, &[]);
        assert!(p.footholds_landed >= 3, "phase {phase}: {p:?}");
    }
}
