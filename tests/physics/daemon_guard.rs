//! The daemon's guard, on its pure core closed-loop with the fake robot's pure core as the
//! realistic tracker of the shipped configuration (CoP lag, saturation, stabilizer, delayed,
//! filtered and noisy estimate; the daemon configured for it), no IPC, simulated clock: a push far beyond the push envelope ends in `mode::FAULT` with a reason,
//! every reference published on the way finite, continuous and with its CoP inside its
//! support; diverging states never produce an absurd reference; once the plant is reset
//! standing the daemon leaves the fault by itself and walks again; the reset command leaves
//! it at once.

use walkgen::controller::{self, LipmState, initial_configuration};
use walkgen::daemon::{CoreSettings, DaemonCore, Feedback, TickInputs};
use walkgen::fake_robot::{FakeRobot, FakeRobotSettings, TrackedReference};
use walkgen::geometry::Vec2;
use walkgen::msg::{self, WalkingReference, error_code, fault_reason, mode};
use walkgen::qp::{QpSolver, SolverKind};
use walkgen::robot::Robot;

const TICK_NS: u64 = 5_000_000;
const DT_S: f64 = 0.005;
/// The largest CoM step between consecutive references accepted here (a few mm: 2 m/s for
/// one tick; a pushed robot's reference follows its measured velocity).
const MAX_STEP_M: f64 = 1e-2;

fn robot() -> Robot {
    Robot::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml")).unwrap()
}

/// The plant: the realistic tracker ([`FakeRobotSettings::realistic`]).
fn plant() -> FakeRobotSettings {
    FakeRobotSettings::realistic()
}

fn active_set(robot: &Robot) -> Box<dyn QpSolver> {
    let (variables, rows) = walkgen::lmpc::qp_size_bounds(robot, robot.timing.horizon_samples);
    SolverKind::ActiveSet.build(variables, rows)
}

/// The daemon's core and the fake robot on a simulated clock, every published reference
/// checked.
struct Loop {
    robot: Robot,
    core: DaemonCore,
    body: FakeRobot,
    solver: Box<dyn QpSolver>,
    tick: u64,
    seq: u64,
    state: msg::ComState,
    previous: Option<WalkingReference>,
    /// The largest CoM step between consecutive references, and its tick.
    worst_step: (f64, u64),
    /// The farthest the CoM got from a foot, m.
    worst_reach_m: f64,
    modes: Vec<u32>,
    /// The `COM_STATE_*` flags of the states the robot publishes.
    state_flags: u32,
}

impl Loop {
    fn new() -> Self {
        Self::with_feedback(Feedback::Measured)
    }

    fn with_feedback(feedback: Feedback) -> Self {
        let robot = robot();
        let core = DaemonCore::new(
            &robot,
            CoreSettings {
                feedback,
                // Configured for its tracker, as the shipped file is.
                tracker_cop_lag_s: plant().cop_lag_s,
                state_velocity_filter: plant().velocity_filter,
                ..CoreSettings::defaults(&robot)
            },
        );
        let (com0, _, _) = initial_configuration(&robot);
        let body = FakeRobot::new(&robot, plant(), com0);
        let state = msg::ComState::new(1, 0, msg::COM_STATE_VALID, &com0, robot.com_height_m);
        let solver = active_set(&robot);
        Self {
            robot,
            core,
            body,
            solver,
            tick: 0,
            seq: 1,
            state,
            previous: None,
            worst_step: (0.0, 0),
            worst_reach_m: 0.0,
            modes: Vec::new(),
            state_flags: msg::COM_STATE_VALID,
        }
    }

    /// One tick: `command` (vx, flags) is published when `Some`; `state` replaces the
    /// robot's estimate when `Some`. Returns the published reference.
    fn step(&mut self, command: Option<(f64, u32)>, state: Option<LipmState>) -> WalkingReference {
        let tick = self.tick;
        let stamp = tick * TICK_NS;
        let c = command.map(|(vx, flags)| {
            let v = controller::TrunkVelocity {
                vx_m_s: vx,
                ..Default::default()
            };
            let mut c = msg::VelocityCommand::new(tick + 1, stamp, v);
            c.flags = flags;
            c
        });
        if let Some(s) = state {
            self.state = msg::ComState::new(
                self.seq,
                stamp,
                self.state_flags,
                &s,
                self.robot.com_height_m,
            );
        }
        let inputs = TickInputs {
            command: c,
            state: Some(self.state),
        };
        self.core.tick(tick, stamp, &inputs, self.solver.as_mut());
        let r = *self.core.reference();
        self.check(&r);
        self.modes.push(self.core.mode());
        let estimate = self.body.step(&TrackedReference::from(&r), DT_S);
        self.seq += 1;
        self.state = msg::ComState::new(
            self.seq,
            stamp + TICK_NS,
            self.state_flags,
            &estimate.com,
            self.robot.com_height_m,
        );
        self.tick += 1;
        self.previous = Some(r);
        r
    }

    /// Every field finite, the CoM near the feet, and continuous with the previous one.
    fn check(&mut self, r: &WalkingReference) {
        let trunk = [r.trunk_yaw_rad, r.trunk_yaw_rate_rad_s];
        let fields = r
            .com_position_m
            .iter()
            .chain(&r.com_velocity_m_s)
            .chain(&r.com_acceleration_m_s2)
            .chain(&r.cop_m)
            .chain(&r.left_foot.position_m)
            .chain(&r.right_foot.position_m)
            .chain(&trunk);
        for v in fields {
            assert!(v.is_finite(), "tick {}: non-finite reference {r:?}", r.tick);
        }
        let c = r.com_position_m;
        for f in [&r.left_foot, &r.right_foot] {
            let d = (c[0] - f.position_m[0]).hypot(c[1] - f.position_m[1]);
            self.worst_reach_m = self.worst_reach_m.max(d);
            assert!(d < 2.0, "tick {}: the CoM is {d} m from a foot", r.tick);
        }
        if let Some(p) = self.previous {
            let step = (c[0] - p.com_position_m[0]).hypot(c[1] - p.com_position_m[1]);
            if step > self.worst_step.0 {
                self.worst_step = (step, r.tick);
            }
        }
    }

    /// Walks at `vx` until the middle of a single support after `after_s`.
    fn walk_to_mid_single_support(&mut self, vx: f64, after_s: f64) -> WalkingReference {
        let mid = (0.5 * self.robot.timing.single_support_s / DT_S).round() as u64;
        let mut in_single = 0;
        loop {
            let r = self.step(Some((vx, 0)), None);
            in_single = if r.phase == msg::phase::SINGLE {
                in_single + 1
            } else {
                0
            };
            if self.tick as f64 * DT_S >= after_s && in_single == mid {
                return r;
            }
            assert!(self.tick < 4000, "never in single support");
        }
    }

    /// Rebuilds the plant at rest on the feet of the frozen reference `r`, its CoM above the
    /// CoP `r` names (inside its support): the posture the fault holds, in equilibrium (the
    /// fake robot tracks the reference's CoP).
    fn reset_plant_standing(&mut self, r: &WalkingReference) -> LipmState {
        let com = LipmState::at_rest(r.cop_m[0], r.cop_m[1]);
        self.body = FakeRobot::new(&self.robot, plant(), com);
        com
    }
}

/// Walks at 0.2 m/s and pushes the robot 0.5 m/s to the side of its stance foot (twice the
/// envelope) at the middle of a single support; runs `after_s` more.
fn pushed_to_a_fall(after_s: f64) -> (Loop, WalkingReference) {
    let mut l = Loop::new();
    let r = l.walk_to_mid_single_support(0.2, 2.0);
    let outward = if r.support == msg::foot::LEFT {
        1.0
    } else {
        -1.0
    };
    l.body.push(Vec2::new(0.0, 0.5 * outward));
    let mut last = r;
    for _ in 0..(after_s / DT_S) as u64 {
        last = l.step(Some((0.2, 0)), None);
    }
    (l, last)
}

#[test]
fn a_push_at_twice_the_envelope_ends_in_fault_with_sane_references() {
    let (l, last) = pushed_to_a_fall(3.0);
    let c = l.core.counters();
    let s = l.body.stats();
    eprintln!(
        "push 0.5 m/s: fault {:?}, {} QP failures, {} guard faults, worst CoM step {:?}, \
         farthest CoM-foot {:.3} m, fallen {}, CoP violations {}",
        l.core.fault(),
        c.qp_failures,
        c.guard_faults,
        l.worst_step,
        l.worst_reach_m,
        s.fallen,
        s.cop_violations
    );
    assert!(s.fallen, "the push was absorbed: {s:?}");
    assert_eq!(l.core.mode(), mode::FAULT);
    assert_eq!(
        l.core.fault(),
        Some(fault_reason::CAPTURE_POINT_UNREACHABLE)
    );
    assert_eq!(
        l.core.fault_reason(),
        fault_reason::CAPTURE_POINT_UNREACHABLE
    );
    assert_eq!(l.core.last_error(), error_code::GUARD_FAULT);
    assert_eq!(c.guard_faults, 1);
    assert_eq!(c.references_rejected, 0);
    assert!(c.qp_failures < 40, "{} QP failures", c.qp_failures);
    assert!(last.flags & msg::REFERENCE_FAULT != 0);
    // The frozen reference: at rest, its CoP inside the support it names (the fake robot's
    // check on the real soles, at every tick), no footstep.
    assert_eq!(last.com_velocity_m_s, [0.0; 3]);
    assert_eq!(last.com_acceleration_m_s2, [0.0; 3]);
    assert_eq!(last.footstep_count, 0);
    assert_eq!(s.cop_violations, 0, "{s:?}");
    assert!(s.min_cop_margin_m > -1e-6, "{s:?}");
    assert!(l.worst_step.0 < MAX_STEP_M, "{:?}", l.worst_step);
}

#[test]
fn diverging_states_never_produce_an_absurd_reference() {
    let (com0, _, _) = initial_configuration(&robot());
    // A state running away at 1 m/s sideways from 2 s, then one 10 m away.
    let runaway = |t_s: f64| {
        let mut s = com0;
        s.y[0] += 1.0 * t_s;
        s.y[1] = 1.0;
        s
    };
    for (what, state) in [
        ("runaway", &runaway as &dyn Fn(f64) -> LipmState),
        ("10 m away", &|_| {
            LipmState::at_rest(com0.x[0] + 10.0, com0.y[0])
        }),
    ] {
        let mut l = Loop::new();
        for _ in 0..400 {
            l.step(Some((0.2, 0)), None);
        }
        for i in 0..1200 {
            l.step(Some((0.2, 0)), Some(state(i as f64 * DT_S)));
        }
        let c = l.core.counters();
        eprintln!(
            "{what}: mode {}, fault {:?}, {} QP failures, {} states jumped, {} rejected \
             references, worst CoM step {:?}, farthest CoM-foot {:.3} m",
            l.core.mode(),
            l.core.fault(),
            c.qp_failures,
            c.states.jumped,
            c.references_rejected,
            l.worst_step,
            l.worst_reach_m
        );
        assert!(l.worst_step.0 < MAX_STEP_M, "{what}: {:?}", l.worst_step);
        assert!(c.qp_failures < 100, "{what}: {} QP failures", c.qp_failures);
    }
}

#[test]
fn after_the_plant_is_reset_standing_the_daemon_leaves_the_fault_and_walks_again() {
    let (mut l, last) = pushed_to_a_fall(2.0);
    assert_eq!(l.core.mode(), mode::FAULT);
    let steps_before = l.core.counters().steps;
    l.reset_plant_standing(&last);
    let reset_tick = l.tick;
    for _ in 0..(6.0 / DT_S) as u64 {
        l.step(Some((0.2, 0)), None);
    }
    let left = l.modes[reset_tick as usize..]
        .iter()
        .position(|&m| m != mode::FAULT)
        .expect("never left the fault");
    // The state has to stand at rest for RECOVER_TICKS (the first one arrives a tick late).
    assert!(
        (20..=22).contains(&left),
        "left the fault {left} ticks after the reset"
    );
    let c = l.core.counters();
    let s = l.body.stats();
    assert_eq!(c.guard_faults, 1);
    assert!(
        c.steps >= steps_before + 4,
        "{} steps after",
        c.steps - steps_before
    );
    assert!(!s.fallen, "{s:?}");
    assert_eq!(s.cop_violations, 0, "{s:?}");
    assert_eq!(l.core.mode(), mode::WALKING);
}

#[test]
fn the_reset_command_leaves_the_fault() {
    let (mut l, last) = pushed_to_a_fall(2.0);
    // A reset while the robot still falls (its state running away from the feet at 2 m/s;
    // this loop does not pass the plant's FALLEN flag on): the guard faults again at once.
    let mut falling = l.body.true_state();
    let feet_y_m = 0.5 * (last.left_foot.position_m[1] + last.right_foot.position_m[1]);
    falling.y[1] = 2.0 * (falling.y[0] - feet_y_m).signum();
    l.step(Some((0.0, msg::COMMAND_RESET_FAULT)), Some(falling));
    l.step(Some((0.0, 0)), None);
    assert_eq!(l.core.mode(), mode::FAULT);
    assert_eq!(l.core.counters().guard_faults, 2);
    // The plant stands again; the reset ends the fault at its tick, without waiting for the
    // state to stand for RECOVER_TICKS.
    let com = l.reset_plant_standing(&last);
    l.step(Some((0.0, 0)), Some(com));
    assert_eq!(l.core.mode(), mode::FAULT);
    let r = l.step(Some((0.0, msg::COMMAND_RESET_FAULT)), Some(com));
    assert_ne!(l.core.mode(), mode::FAULT);
    assert_eq!(r.flags & msg::REFERENCE_FAULT, 0);
    for _ in 0..(4.0 / DT_S) as u64 {
        l.step(Some((0.2, 0)), None);
    }
    let s = l.body.stats();
    assert_eq!(l.core.counters().guard_faults, 2);
    assert!(!s.fallen && s.cop_violations == 0, "{s:?}");
    assert_eq!(l.core.mode(), mode::WALKING);
    // A reset outside the fault is ignored.
    l.step(Some((0.2, msg::COMMAND_RESET_FAULT)), None);
    assert_eq!(l.core.mode(), mode::WALKING);
}

#[test]
fn a_robot_that_says_it_fell_stops_the_walk_in_either_feedback_mode() {
    for feedback in [Feedback::Measured, Feedback::Model] {
        let mut l = Loop::with_feedback(feedback);
        l.walk_to_mid_single_support(0.2, 2.0);
        assert_eq!(l.core.mode(), mode::WALKING, "{feedback:?}");
        // The robot's own fall detector fires: its next state carries FALLEN.
        l.state_flags = msg::COM_STATE_VALID | msg::COM_STATE_FALLEN;
        l.step(Some((0.2, 0)), None);
        let r = l.step(Some((0.2, 0)), None);
        assert_eq!(l.core.mode(), mode::FAULT, "{feedback:?}");
        assert_eq!(l.core.fault_reason(), fault_reason::ROBOT_FALLEN);
        assert_ne!(r.flags & msg::REFERENCE_FAULT, 0);
        // Standing still while it still says FALLEN is no recovery, and a reset is refused.
        let com = l.reset_plant_standing(&r);
        for _ in 0..40 {
            l.step(Some((0.0, 0)), Some(com));
        }
        l.step(Some((0.0, msg::COMMAND_RESET_FAULT)), Some(com));
        let r = l.step(Some((0.0, 0)), Some(com));
        assert_eq!(l.core.mode(), mode::FAULT, "{feedback:?}");
        assert_ne!(r.flags & msg::REFERENCE_FAULT, 0);
        assert_eq!(l.core.counters().guard_faults, 1);
        // Up again (the flag clear), standing: the fault ends and the robot walks.
        l.state_flags = msg::COM_STATE_VALID;
        for _ in 0..40 {
            l.step(Some((0.0, 0)), Some(com));
        }
        assert_ne!(l.core.mode(), mode::FAULT, "{feedback:?}");
    }
}

#[test]
fn a_state_without_the_valid_flag_is_rejected_and_counted() {
    let mut l = Loop::new();
    l.walk_to_mid_single_support(0.2, 2.0);
    let before = l.core.counters().states.rejected;
    l.state_flags = 0;
    l.step(Some((0.2, 0)), None);
    let valid_seq = l.state.seq - 1;
    for i in 0..10 {
        // The last valid state is used while it is fresh (20 ms), then the plan's own.
        let r = l.step(Some((0.2, 0)), None);
        assert!(
            r.state_seq == 0 || (r.state_seq <= valid_seq && i < 4),
            "tick {i}: a reference from state {} (last valid {valid_seq})",
            r.state_seq
        );
    }
    assert_eq!(l.core.counters().states.rejected - before, 10);
    assert_eq!(l.core.last_error(), msg::error_code::STATE_REJECTED);
    assert_eq!(l.core.mode(), mode::WALKING);
}

#[test]
fn a_fall_is_reported_even_on_a_state_that_jumps_lacks_valid_or_comes_in_another_fault() {
    // A falling CoM is far from the model (a jump) and an estimator may clear VALID when it
    // detects the fall: the flag is read anyway.
    for (flags, dx_m) in [
        (msg::COM_STATE_VALID | msg::COM_STATE_FALLEN, 0.5),
        (msg::COM_STATE_FALLEN, 0.0),
    ] {
        let mut l = Loop::new();
        l.walk_to_mid_single_support(0.2, 2.0);
        let mut fallen = l.body.true_state();
        fallen.x[0] += dx_m;
        l.state_flags = flags;
        l.step(Some((0.2, 0)), Some(fallen));
        assert_eq!(l.core.mode(), mode::FAULT, "{flags} {dx_m}");
        assert_eq!(l.core.fault_reason(), fault_reason::ROBOT_FALLEN);
    }
    // Already in a fault for the capture point: the reason becomes the fall, counted once.
    let (mut l, _) = pushed_to_a_fall(0.5);
    assert_eq!(l.core.mode(), mode::FAULT);
    let faults = l.core.counters().guard_faults;
    l.state_flags = msg::COM_STATE_VALID | msg::COM_STATE_FALLEN;
    l.step(Some((0.0, 0)), None);
    l.step(Some((0.0, 0)), None);
    assert_eq!(l.core.fault_reason(), fault_reason::ROBOT_FALLEN);
    assert_eq!(l.core.counters().guard_faults, faults);
}
