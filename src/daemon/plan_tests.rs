//! The daemon core's footstep plans and goals, closed on its own model (no IPC, simulated
//! clock): every refusal with its reaction, counter, reason and index; a plan walked onto its
//! footholds exactly; a goal reached; the override rule; and switches between velocity, plan
//! and goal at several phases of a step with the published CoP inside the soles every tick.

use crate::controller::TrunkVelocity;
use crate::footstep_plan::{Foothold, FootstepPlan, PlanEnd, PlanFrame};
use crate::gait::SupportPhase;
use crate::geometry::Pose2;
use crate::goal::stance_between;
use crate::msg::{self, command_source, error_code, mode, plan_rejection};
use crate::qp::{QpSolver, SolverKind};
use crate::robot::{Foot, Robot};
use crate::support::SupportPolygon;

use super::core::{CoreSettings, DaemonCore, Feedback, TickInputs};
use super::plan_input::PlanVerdict;

const TICK_NS: u64 = 5_000_000;

fn robot() -> Robot {
    Robot::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/robots/hrp2.toml"
    )))
    .unwrap()
}

/// The core on its own model, ticking every 5 ms, with the checks every tick needs.
struct Rig {
    core: DaemonCore,
    solver: Box<dyn QpSolver>,
    soles: SupportPolygon,
    tick: u64,
    plan_seq: u64,
    goal_seq: u64,
    command_seq: u64,
    /// The feet (left, right) after each touchdown, by step number.
    landed: Vec<(u64, [Pose2; 2])>,
    /// The worst signed distance of a published CoP to its support polygon, m.
    worst_cop_m: f64,
}

fn pose(f: &msg::FootReference) -> Pose2 {
    Pose2::new(f.position_m[0], f.position_m[1], f.yaw_rad)
}

impl Rig {
    fn new() -> Self {
        Self::with(Feedback::Model)
    }

    fn with(feedback: Feedback) -> Self {
        let robot = robot();
        let settings = CoreSettings {
            feedback,
            ..CoreSettings::defaults(&robot)
        };
        let (variables, rows) = crate::lmpc::qp_size_bounds(&robot, robot.timing.horizon_samples);
        Self {
            core: DaemonCore::new(&robot, settings),
            solver: SolverKind::ActiveSet.build(variables, rows),
            soles: SupportPolygon::of_soles(&robot, 0.0),
            tick: 0,
            plan_seq: 0,
            goal_seq: 0,
            command_seq: 0,
            landed: Vec::new(),
            worst_cop_m: f64::INFINITY,
        }
    }

    fn now_ns(&self) -> u64 {
        self.tick * TICK_NS
    }

    /// Runs `ticks` ticks, recording touchdowns and the CoP's margin.
    fn run(&mut self, ticks: u64) {
        for _ in 0..ticks {
            let before = self.core.reference().step_index;
            let report = self.core.tick(
                self.tick,
                self.now_ns(),
                &TickInputs::default(),
                self.solver.as_mut(),
            );
            assert!(report.qp_error.is_none(), "tick {}: {report:?}", self.tick);
            let r = *self.core.reference();
            let feet = [pose(&r.left_foot), pose(&r.right_foot)];
            if r.step_index > before {
                self.landed.push((r.step_index as u64, feet));
            }
            let stance = match r.support {
                msg::foot::LEFT => Some(Foot::Left),
                msg::foot::RIGHT => Some(Foot::Right),
                _ => None,
            };
            let cop = crate::geometry::Vec2::new(r.cop_m[0], r.cop_m[1]);
            let margin = self.soles.signed_distance_m(stance, &feet, cop);
            self.worst_cop_m = self.worst_cop_m.min(margin);
            self.tick += 1;
        }
    }

    /// Runs until the robot stands with nothing in force, at most `max_ticks`.
    fn run_until_standing(&mut self, max_ticks: u64) {
        for _ in 0..max_ticks {
            self.run(1);
            if self.core.mode() == mode::STANDING
                && self.core.controller().footstep_plan().is_none()
            {
                return;
            }
        }
        panic!("not standing after {max_ticks} ticks");
    }

    fn plan_message(&mut self, plan: &FootstepPlan, frame: PlanFrame) -> msg::FootstepPlan {
        self.plan_seq += 1;
        msg::FootstepPlan::new(self.plan_seq, self.now_ns(), plan, frame, None)
    }

    fn offer_plan(&mut self, m: &msg::FootstepPlan) -> PlanVerdict {
        self.core.offer_plan(1, m, self.now_ns())
    }

    fn offer_goal(&mut self, goal: Pose2, frame: PlanFrame) -> PlanVerdict {
        self.goal_seq += 1;
        let m = msg::GoalPose::new(self.goal_seq, self.now_ns(), goal, frame);
        self.core.offer_goal(1, &m, self.now_ns())
    }

    /// Offers a velocity command with `flags`.
    fn command(&mut self, vx_m_s: f64, flags: u32) {
        self.command_seq += 1;
        let mut c = msg::VelocityCommand::new(
            self.command_seq,
            self.now_ns(),
            TrunkVelocity {
                vx_m_s,
                ..Default::default()
            },
        );
        c.flags = flags;
        self.core.offer_command(2, &c, self.now_ns());
    }

    /// Runs `ticks` ticks publishing `vx_m_s` with `flags` at every tick.
    fn walk(&mut self, ticks: u64, vx_m_s: f64, flags: u32) {
        for _ in 0..ticks {
            self.command(vx_m_s, flags);
            self.run(1);
        }
    }

    /// Offers the reference's CoM as the measured state (a perfect tracker).
    fn measure(&mut self) {
        let r = *self.core.reference();
        let axis = |i: usize| {
            [
                r.com_position_m[i],
                r.com_velocity_m_s[i],
                r.com_acceleration_m_s2[i],
            ]
            .into()
        };
        let com = crate::controller::LipmState {
            x: axis(0),
            y: axis(1),
        };
        let seq = self.tick + 1;
        let m = msg::ComState::new(seq, self.now_ns(), msg::COM_STATE_VALID, &com, 0.814);
        self.core.offer_state(3, &m, self.tick, self.now_ns());
    }

    fn feet(&self) -> [Pose2; 2] {
        let r = self.core.reference();
        [pose(&r.left_foot), pose(&r.right_foot)]
    }
}

fn foothold(foot: Foot, x: f64, y: f64, yaw: f64) -> Foothold {
    Foothold {
        foot,
        pose: Pose2::new(x, y, yaw),
    }
}

/// A straight walk of `n` footholds from the support foot's frame, first foot `first`, ending
/// with `end`: strides of 0.1 m, the feet 0.22 m apart, the last two side by side.
fn straight(first: Foot, n: usize, end: PlanEnd) -> FootstepPlan {
    let mut plan = FootstepPlan::new(end);
    for i in 0..n {
        let foot = if i % 2 == 0 { first } else { first.other() };
        let x = 0.1 * (i.min(n.saturating_sub(2)) + 1) as f64;
        let y = if foot == first {
            first.side_sign() * 0.22
        } else {
            0.0
        };
        plan.push(foothold(foot, x, y, 0.0)).unwrap();
    }
    plan
}

/// The footholds of `plan` (support frame) placed in the world on `support`.
fn in_world(plan: &FootstepPlan, support: Pose2) -> Vec<Foothold> {
    plan.placed_in(&support).footholds().to_vec()
}

fn assert_refused(rig: &Rig, before: u64, code: u32, index: Option<usize>, what: &str) {
    let c = rig.core.counters().plans;
    assert_eq!(c.plans_rejected, before + 1, "{what}: counted");
    let why = rig.core.plan_rejection();
    assert_eq!(
        (why.code, why.index),
        (code, index),
        "{what}: reason and index"
    );
    assert_eq!(rig.core.last_error(), error_code::PLAN_REJECTED, "{what}");
}

#[test]
fn a_good_plan_is_walked_onto_its_footholds_and_ends_standing() {
    let mut rig = Rig::new();
    rig.run(10);
    let plan = straight(Foot::Left, 6, PlanEnd::Stop);
    let right = rig.feet()[Foot::Right.index()];
    let m = rig.plan_message(&plan, PlanFrame::Support);
    assert_eq!(rig.offer_plan(&m), PlanVerdict::Pending);
    rig.run(1);
    assert_eq!(rig.core.counters().plans.plans_accepted, 1);
    assert_eq!(rig.core.command_source(), command_source::PLAN);
    rig.run(200);
    assert_eq!(rig.core.mode(), mode::WALKING);
    rig.run_until_standing(4000);
    assert_eq!(rig.core.command_source(), command_source::VELOCITY);
    let expected = in_world(&plan, right);
    assert_eq!(rig.landed.len(), expected.len());
    for ((number, feet), f) in rig.landed.iter().zip(&expected) {
        let got = feet[f.foot.index()];
        let err = (got.position_m - f.pose.position_m).norm();
        assert!(err < 1e-9, "footstep {number}: {got:?} vs {:?}", f.pose);
        assert!((got.yaw_rad - f.pose.yaw_rad).abs() < 1e-9);
    }
    // Standing on the last two footholds.
    let feet = rig.feet();
    for f in &expected[expected.len() - 2..] {
        assert!((feet[f.foot.index()].position_m - f.pose.position_m).norm() < 1e-9);
    }
    assert_eq!(rig.core.counters().cop_corrections, 0);
    assert!(
        rig.worst_cop_m >= -1e-9,
        "CoP outside by {}",
        -rig.worst_cop_m
    );
}

#[test]
fn every_bad_plan_is_refused_with_its_reason_and_the_plan_in_force_stays() {
    let mut rig = Rig::new();
    rig.run(10);
    let good = straight(Foot::Left, 10, PlanEnd::Stop);
    let right = rig.feet()[Foot::Right.index()];
    let m = rig.plan_message(&good, PlanFrame::Support);
    rig.offer_plan(&m);
    rig.run(1);
    let in_force = *rig.core.controller().footstep_plan().unwrap().0;
    // Walk into the plan: two footsteps landed.
    while rig.core.reference().step_index < 2 {
        rig.run(1);
    }
    rig.run(40);
    let swing = rig.core.controller().next_free_step().foot.unwrap();
    let fresh = straight(swing, 4, PlanEnd::Stop);

    // Refused by the message policy, at once.
    type Edit = fn(&mut msg::FootstepPlan);
    let form: [(&str, Edit, u32, Option<usize>); 8] = [
        (
            "non-finite",
            |m| m.footholds[1].position_m[0] = f64::NAN,
            plan_rejection::NON_FINITE,
            Some(1),
        ),
        (
            "height",
            |m| m.footholds[2].position_m[2] = 0.05,
            plan_rejection::HEIGHT_UNSUPPORTED,
            Some(2),
        ),
        (
            "duration",
            |m| m.footholds[0].step_duration_s = 0.5,
            plan_rejection::DURATION_UNSUPPORTED,
            Some(0),
        ),
        (
            "bad foot",
            |m| m.footholds[3].foot = 7,
            plan_rejection::BAD_FOOT,
            Some(3),
        ),
        (
            "bad frame",
            |m| m.frame = 9,
            plan_rejection::BAD_FRAME,
            None,
        ),
        ("bad end", |m| m.end = 2, plan_rejection::BAD_END, None),
        ("empty", |m| m.count = 0, plan_rejection::EMPTY, None),
        ("version", |m| m.version = 4, plan_rejection::VERSION, None),
    ];
    for (what, edit, code, index) in form {
        let before = rig.core.counters().plans.plans_rejected;
        let mut m = rig.plan_message(&fresh, PlanFrame::Support);
        edit(&mut m);
        assert!(
            matches!(rig.offer_plan(&m), PlanVerdict::Rejected(_)),
            "{what}"
        );
        assert_refused(&rig, before, code, index, what);
        rig.run(3);
    }
    // Stale, and out of sequence.
    let before = rig.core.counters().plans.plans_rejected;
    let mut m = rig.plan_message(&fresh, PlanFrame::Support);
    m.stamp_ns = rig.now_ns() - 200_000_000;
    rig.offer_plan(&m);
    assert_refused(&rig, before, plan_rejection::STALE, None, "stale");
    let before = rig.core.counters().plans.plans_rejected;
    let mut m = rig.plan_message(&fresh, PlanFrame::Support);
    m.seq = 1;
    rig.offer_plan(&m);
    assert_refused(
        &rig,
        before,
        plan_rejection::OUT_OF_SEQUENCE,
        None,
        "sequence",
    );

    // Refused by the controller, at the tick (the foot that swings next is read again for
    // each: it changes as the robot walks).
    type Case = (&'static str, fn(Foot) -> FootstepPlan, u32, Option<usize>);
    let cases: [Case; 4] = [
        (
            "wrong first foot",
            |swing| straight(swing.other(), 4, PlanEnd::Stop),
            plan_rejection::WRONG_FIRST_FOOT,
            Some(0),
        ),
        (
            "crossing feet",
            |swing| {
                let f = foothold(swing, 0.1, -swing.side_sign() * 0.05, 0.0);
                FootstepPlan::from_footholds(&[f], PlanEnd::Stop).unwrap()
            },
            plan_rejection::CROSSING_FEET,
            Some(0),
        ),
        (
            "outside the step polygon",
            |swing| {
                let first = foothold(swing, 0.1, swing.side_sign() * 0.22, 0.0);
                let far = foothold(swing.other(), 0.9, 0.0, 0.0);
                FootstepPlan::from_footholds(&[first, far], PlanEnd::Stop).unwrap()
            },
            plan_rejection::OUTSIDE_STEP_POLYGON,
            Some(1),
        ),
        (
            "feet angle",
            |swing| {
                let f = foothold(swing, 0.1, swing.side_sign() * 0.22, 1.2);
                FootstepPlan::from_footholds(&[f], PlanEnd::Stop).unwrap()
            },
            plan_rejection::FEET_ANGLE,
            Some(0),
        ),
    ];
    for (what, plan, code, index) in cases {
        let before = rig.core.counters().plans.plans_rejected;
        let swing = rig.core.controller().next_free_step().foot.unwrap();
        let m = rig.plan_message(&plan(swing), PlanFrame::Support);
        assert_eq!(rig.offer_plan(&m), PlanVerdict::Pending, "{what}");
        rig.run(1);
        assert_refused(&rig, before, code, index, what);
        rig.run(2);
    }
    // A plan for the past: footstep 1 has landed.
    let before = rig.core.counters().plans.plans_rejected;
    let mut m = rig.plan_message(&fresh, PlanFrame::Support);
    m.first_step = 1;
    rig.offer_plan(&m);
    rig.run(1);
    assert_refused(
        &rig,
        before,
        plan_rejection::IN_THE_PAST,
        None,
        "in the past",
    );

    // Nothing refused changed the plan in force: it is walked to its end.
    assert_eq!(*rig.core.controller().footstep_plan().unwrap().0, in_force);
    assert_eq!(rig.core.counters().plans.plans_accepted, 1);
    assert_eq!(rig.core.counters().plans.plans_rejected, 15);
    rig.run_until_standing(6000);
    let expected = in_world(&good, right);
    assert_eq!(rig.landed.len(), expected.len());
    for ((number, feet), f) in rig.landed.iter().zip(&expected) {
        let err = (feet[f.foot.index()].position_m - f.pose.position_m).norm();
        assert!(err < 1e-9, "footstep {number}: off by {err} m");
    }
    assert_eq!(rig.core.counters().cop_corrections, 0);
}

#[test]
fn a_goal_is_reached_and_the_robot_stands_on_it() {
    let mut rig = Rig::new();
    rig.run(10);
    let feet = rig.feet();
    let start = stance_between(&feet[0], &feet[1]);
    let goal = Pose2::new(
        start.position_m.x + 0.8,
        start.position_m.y + 0.3,
        start.yaw_rad + 0.4,
    );
    assert_eq!(rig.offer_goal(goal, PlanFrame::World), PlanVerdict::Pending);
    rig.run(1);
    assert_eq!(rig.core.counters().plans.goals_accepted, 1);
    assert_eq!(rig.core.command_source(), command_source::GOAL);
    rig.run_until_standing(8000);
    let feet = rig.feet();
    let stance = stance_between(&feet[0], &feet[1]);
    let err_m = (stance.position_m - goal.position_m).norm();
    let err_rad = (stance.yaw_rad - goal.yaw_rad).abs();
    assert!(err_m < 0.02, "stance {err_m} m from the goal");
    assert!(
        err_rad < 2f64.to_radians(),
        "stance {err_rad} rad from the goal"
    );
    assert_eq!(rig.core.command_source(), command_source::VELOCITY);
    assert_eq!(rig.core.counters().cop_corrections, 0);
    // A stale goal is refused with its reason, and so is a non-finite one.
    let mut stale = msg::GoalPose::new(50, rig.now_ns() - 500_000_000, goal, PlanFrame::World);
    rig.core.offer_goal(1, &stale, rig.now_ns());
    assert_eq!(rig.core.counters().plans.goals_rejected, 1);
    assert_eq!(rig.core.plan_rejection().code, plan_rejection::STALE);
    assert_eq!(rig.core.last_error(), error_code::GOAL_REJECTED);
    // Goals keep their own sequence: seq 50 was refused before its sequence was checked.
    stale.stamp_ns = rig.now_ns();
    assert_eq!(
        rig.core.offer_goal(1, &stale, rig.now_ns()),
        PlanVerdict::Pending
    );
    rig.run(1);
    assert_eq!(rig.core.counters().plans.goals_accepted, 2);
    let bad = msg::GoalPose {
        yaw_rad: f64::NAN,
        ..msg::GoalPose::new(99, rig.now_ns(), goal, PlanFrame::World)
    };
    rig.core.offer_goal(1, &bad, rig.now_ns());
    assert_eq!(rig.core.counters().plans.goals_rejected, 2);
    assert_eq!(
        (
            rig.core.plan_rejection().code,
            rig.core.plan_rejection().index
        ),
        (plan_rejection::NON_FINITE, None)
    );
}

#[test]
fn only_a_command_with_the_override_flag_cancels_a_plan() {
    let mut rig = Rig::new();
    rig.run(10);
    let plan = straight(Foot::Left, 12, PlanEnd::Continue);
    let m = rig.plan_message(&plan, PlanFrame::Support);
    rig.offer_plan(&m);
    rig.run(1);
    // A teleop streaming 0.2 m/s without the flag: taken, but the plan stays in force.
    rig.walk(400, 0.2, 0);
    assert_eq!(rig.core.command_source(), command_source::PLAN);
    assert!(rig.core.controller().footstep_plan().is_some());
    assert_eq!(rig.core.mode(), mode::WALKING);
    assert!(
        rig.core.command().vx_m_s > 0.0,
        "the command is still taken"
    );
    assert_eq!(rig.core.counters().commands.ignored, 0);
    // With the flag: the plan is cancelled and the command applies, ramped from the speed
    // the plan walked at (footholds 0.1 m apart every 0.8 s step: 0.125 m/s), not from the
    // 0.2 m/s the stream had ramped to nor from zero.
    let walked = rig.core.reference().com_mean_velocity_m_s[0];
    assert!(
        (walked - 0.125).abs() < 0.02,
        "the plan walks at {walked} m/s"
    );
    rig.walk(1, 0.25, msg::COMMAND_OVERRIDE_PLAN);
    assert!(rig.core.controller().footstep_plan().is_none());
    assert_eq!(rig.core.command_source(), command_source::VELOCITY);
    let resumed = rig.core.command().vx_m_s;
    assert!((resumed - walked).abs() < 0.01, "resumed at {resumed} m/s");
    rig.walk(1, 0.1, msg::COMMAND_OVERRIDE_PLAN);
    rig.walk(400, 0.1, 0);
    assert!((rig.core.command().vx_m_s - 0.1).abs() < 1e-12);
    assert_eq!(rig.core.counters().plans.plans_rejected, 0);
    // A plan zeroes the command in force: the stream must ask again.
    let next = rig.core.controller().next_free_step();
    let m = rig.plan_message(
        &straight(next.foot.unwrap(), 4, PlanEnd::Stop),
        PlanFrame::Support,
    );
    rig.offer_plan(&m);
    rig.run(1);
    assert_eq!(rig.core.counters().plans.plans_accepted, 2);
    assert_eq!(rig.core.command(), TrunkVelocity::default());
    // An imposed stop drops the plan.
    rig.core.request_stop();
    assert!(rig.core.controller().footstep_plan().is_none());
    assert_eq!(rig.core.command_source(), command_source::VELOCITY);
    let m = rig.plan_message(&straight(Foot::Left, 4, PlanEnd::Stop), PlanFrame::Support);
    rig.offer_plan(&m);
    rig.run(1);
    assert_eq!(
        rig.core.plan_rejection().code,
        plan_rejection::STOP_IN_FORCE
    );
    assert_eq!(rig.core.counters().cop_corrections, 0);
}

#[test]
fn switching_velocity_plan_goal_velocity_at_every_phase_keeps_the_cop_in_the_soles() {
    // One step period is 160 ticks (0.8 s): switch at eight phases of it.
    for phase_ticks in (0..160).step_by(20) {
        let mut rig = Rig::new();
        rig.walk(400 + phase_ticks, 0.15, 0);
        let in_single = matches!(rig.core.controller().phase(), SupportPhase::Single { .. });
        // The foot a plan must start with changes at a lift-off: not at the next tick.
        while matches!(
            rig.core.controller().phase(),
            SupportPhase::Double { lift_tick, .. } if lift_tick == rig.tick
        ) {
            rig.walk(1, 0.15, 0);
        }
        let next = rig.core.controller().next_free_step();
        let m = rig.plan_message(
            &straight(next.foot.unwrap(), 8, PlanEnd::Stop),
            PlanFrame::Support,
        );
        rig.offer_plan(&m);
        rig.walk(1, 0.15, 0);
        assert_eq!(
            rig.core.command_source(),
            command_source::PLAN,
            "phase {phase_ticks} (single support: {in_single}): {:?}",
            rig.core.plan_rejection()
        );
        rig.walk(240 + phase_ticks / 2, 0.15, 0);
        rig.offer_goal(Pose2::new(0.6, 0.1, 0.2), PlanFrame::Support);
        rig.walk(1, 0.15, 0);
        assert_eq!(
            rig.core.command_source(),
            command_source::GOAL,
            "phase {phase_ticks}: {:?}",
            rig.core.plan_rejection()
        );
        rig.walk(200 + phase_ticks, 0.15, 0);
        rig.walk(1, 0.2, msg::COMMAND_OVERRIDE_PLAN);
        assert_eq!(rig.core.command_source(), command_source::VELOCITY);
        rig.walk(400, 0.2, 0);
        for _ in 0..4000 {
            rig.command(0.0, 0);
            rig.run(1);
            if rig.core.mode() == mode::STANDING {
                break;
            }
        }
        assert_eq!(rig.core.mode(), mode::STANDING, "phase {phase_ticks}");
        let c = rig.core.counters();
        assert_eq!(
            (c.cop_corrections, c.qp_failures, c.guard_faults),
            (0, 0, 0),
            "phase {phase_ticks}"
        );
        assert_eq!((c.plans.plans_accepted, c.plans.goals_accepted), (1, 1));
        assert!(
            rig.worst_cop_m >= -1e-9,
            "phase {phase_ticks}: CoP outside by {}",
            -rig.worst_cop_m
        );
    }
}

#[test]
fn a_lost_state_drops_the_plan_in_force() {
    let mut rig = Rig::with(Feedback::Measured);
    for _ in 0..10 {
        rig.measure();
        rig.run(1);
    }
    let m = rig.plan_message(&straight(Foot::Left, 12, PlanEnd::Stop), PlanFrame::Support);
    rig.offer_plan(&m);
    for _ in 0..400 {
        rig.measure();
        rig.run(1);
    }
    assert_eq!(rig.core.command_source(), command_source::PLAN);
    // No state for longer than daemon.state_timeout_ms: the imposed stop drops the plan.
    rig.run(60);
    assert_eq!(rig.core.last_error(), error_code::STATE_TIMEOUT);
    assert!(rig.core.controller().footstep_plan().is_none());
    assert_eq!(rig.core.command_source(), command_source::VELOCITY);
    assert_eq!(rig.core.mode(), mode::STOPPING);
    // And no plan is taken until the states come back.
    let m = rig.plan_message(&straight(Foot::Left, 4, PlanEnd::Stop), PlanFrame::Support);
    rig.offer_plan(&m);
    rig.run(1);
    assert_eq!(
        rig.core.plan_rejection().code,
        plan_rejection::STOP_IN_FORCE
    );
    assert_eq!(rig.core.counters().plans.plans_rejected, 1);
}

#[test]
fn a_plan_whose_first_qp_fails_is_refused_and_the_command_before_stays() {
    use super::fault_injection::{FaultKind, FaultySolver, QpFaults};
    let mut rig = Rig::new();
    rig.walk(300, 0.1, 0);
    while matches!(
        rig.core.controller().phase(),
        SupportPhase::Double { lift_tick, .. } if lift_tick == rig.tick
    ) {
        rig.walk(1, 0.1, 0);
    }
    // The next solve, the first under the plan, fails; the redo under the command succeeds.
    let solver = std::mem::replace(&mut rig.solver, SolverKind::Clarabel.build(1, 1));
    let faults = QpFaults {
        from_solve: 0,
        count: 1,
        kind: FaultKind::Infeasible,
    };
    rig.solver = Box::new(FaultySolver::new(solver, faults));
    let next = rig.core.controller().next_free_step();
    let m = rig.plan_message(
        &straight(next.foot.unwrap(), 6, PlanEnd::Stop),
        PlanFrame::Support,
    );
    assert_eq!(rig.offer_plan(&m), PlanVerdict::Pending);
    rig.walk(1, 0.1, 0);
    let c = rig.core.counters();
    assert_eq!((c.plans.plans_accepted, c.plans.plans_rejected), (0, 1));
    assert_eq!(rig.core.plan_rejection().code, plan_rejection::UNWALKABLE);
    assert_eq!(rig.core.last_error(), error_code::PLAN_REJECTED);
    assert_eq!(rig.core.command_source(), command_source::VELOCITY);
    assert!(rig.core.controller().footstep_plan().is_none());
    // The command in force was not given away: the walk goes on under it.
    assert!((rig.core.command().vx_m_s - 0.1).abs() < 1e-12);
    rig.walk(200, 0.1, 0);
    assert_eq!(rig.core.mode(), mode::WALKING);
    assert_eq!(rig.core.counters().qp_failures, 0);
}
