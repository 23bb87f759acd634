//! The daemon's pure core with `daemon.controller = "nmpc"` (HRP-2 as in `config/nmpc.toml`),
//! the reference's 3D state fed back as the measured one (a perfect tracker), simulated clock:
//! after the guard's fault it recovers as the LMPC does, by a state standing at rest on the
//! frozen feet or by the reset command, and walks again; a yaw command is clamped to 0 and
//! counted, never silently dropped.

use walkgen::config::WalkgenConfig;
use walkgen::controller::{LipmState, TrunkVelocity};
use walkgen::daemon::{CoreSettings, DaemonCore, TickInputs};
use walkgen::fake_robot::TrackedReference;
use walkgen::msg::{self, WalkingReference, error_code, fault_reason, mode};
use walkgen::nmpc::NmpcSettings;
use walkgen::qp::{QpSolver, SolverKind};
use walkgen::robot::Robot;

use crate::common::root;

const TICK_NS: u64 = 5_000_000;

/// The `[nmpc]` table of the shipped `config/nmpc.toml`.
fn hrp2_nmpc() -> NmpcSettings {
    WalkgenConfig::load(&root().join("config/nmpc.toml"))
        .unwrap()
        .nmpc
}

struct Loop {
    core: DaemonCore,
    /// The LMPC's solver, unused by the NMPC (it solves with its own).
    solver: Box<dyn QpSolver>,
    tick: u64,
    /// The state the next tick receives.
    state: msg::ComState,
    seq: u64,
}

impl Loop {
    fn new() -> Self {
        let robot = Robot::load(&root().join("robots/hrp2.toml")).unwrap();
        let core = DaemonCore::new(&robot, CoreSettings::defaults(&robot))
            .with_nmpc(&robot, hrp2_nmpc())
            .unwrap();
        let com = LipmState::at_rest(0.0, 0.0);
        Self {
            core,
            solver: SolverKind::ActiveSet.build(1, 1),
            tick: 0,
            state: msg::ComState::new(1, 0, msg::COM_STATE_VALID, &com, 0.814),
            seq: 1,
        }
    }

    /// One tick with the command `(vx, wz, flags)`; the next state is the reference's own (3D),
    /// with `state_flags`. Returns the reference.
    fn step(&mut self, vx: f64, wz: f64, command_flags: u32, state_flags: u32) -> WalkingReference {
        let stamp = 1_000_000_000 + self.tick * TICK_NS;
        let v = TrunkVelocity {
            vx_m_s: vx,
            vy_m_s: 0.0,
            wz_rad_s: wz,
        };
        let mut command = msg::VelocityCommand::new(self.tick + 1, stamp, v);
        command.flags = command_flags;
        let inputs = TickInputs {
            command: Some(command),
            state: Some(self.state),
        };
        self.core
            .tick(self.tick, stamp, &inputs, self.solver.as_mut());
        self.core.after_publish();
        let r = *self.core.reference();
        let com = TrackedReference::from(&r).com.unwrap();
        self.seq += 1;
        let mut s = msg::ComState::new(
            self.seq,
            stamp + TICK_NS,
            state_flags,
            &com,
            r.com_position_m[2],
        );
        s.velocity_m_s[2] = r.com_velocity_m_s[2];
        self.state = s;
        self.tick += 1;
        r
    }

    /// Runs `seconds` at `vx`, asserting that no fault happens; returns the last reference.
    fn walk(&mut self, vx: f64, seconds: f64) -> WalkingReference {
        let mut last = *self.core.reference();
        for _ in 0..(seconds / 0.005) as u64 {
            last = self.step(vx, 0.0, 0, msg::COM_STATE_VALID);
            assert_ne!(self.core.mode(), mode::FAULT, "tick {}", self.tick);
        }
        last
    }

    /// The robot says it fell for a few ticks: the guard's fault, the reference frozen.
    fn fall(&mut self) -> WalkingReference {
        for _ in 0..5 {
            self.step(0.2, 0.0, 0, msg::COM_STATE_VALID | msg::COM_STATE_FALLEN);
        }
        assert_eq!(self.core.mode(), mode::FAULT);
        assert_eq!(self.core.fault_reason(), fault_reason::ROBOT_FALLEN);
        *self.core.reference()
    }

    /// The next state: at rest above the frozen reference's CoP, at its height (the robot
    /// stood up on the frozen feet).
    fn stand_at(&mut self, frozen: &WalkingReference) {
        let com = LipmState::at_rest(frozen.cop_m[0], frozen.cop_m[1]);
        let stamp = 1_000_000_000 + self.tick * TICK_NS;
        self.seq += 1;
        self.state = msg::ComState::new(
            self.seq,
            stamp,
            msg::COM_STATE_VALID,
            &com,
            frozen.com_position_m[2],
        );
    }
}

/// After a fall the reference stays frozen; a state standing at rest on the frozen feet for
/// `RECOVER_TICKS` ticks ends the fault, and the NMPC starts again from there: it walks
/// forward, steps, and never faults again.
#[test]
fn after_a_fault_the_nmpc_stands_again_and_walks_when_the_robot_stands() {
    let mut l = Loop::new();
    l.walk(0.2, 3.0);
    let steps_before = l.core.counters().steps;
    assert!(steps_before >= 2, "{steps_before} steps");
    let frozen = l.fall();
    // Frozen while the robot says it has fallen.
    for _ in 0..40 {
        let r = l.step(0.2, 0.0, 0, msg::COM_STATE_VALID | msg::COM_STATE_FALLEN);
        assert_eq!(l.core.mode(), mode::FAULT);
        assert_ne!(r.flags & msg::REFERENCE_FAULT, 0);
        assert_eq!(r.com_position_m, frozen.com_position_m);
    }
    // The robot stands at rest on the frozen feet: the fault ends RECOVER_TICKS later.
    let mut left = None;
    for k in 0..40 {
        l.stand_at(&frozen);
        l.step(0.0, 0.0, 0, msg::COM_STATE_VALID);
        if l.core.mode() != mode::FAULT {
            left = Some(k);
            break;
        }
    }
    let left = left.expect("never left the fault");
    assert!((19..=21).contains(&left), "left after {left} ticks");
    // The reference restarts standing there, then walks.
    let r = *l.core.reference();
    assert_eq!(r.flags & msg::REFERENCE_FAULT, 0);
    assert!((r.com_position_m[0] - frozen.cop_m[0]).abs() < 1e-3);
    let end = l.walk(0.2, 4.0);
    let c = l.core.counters();
    assert_eq!(c.guard_faults, 1, "{c:?}");
    assert_eq!(c.qp_failures, 0, "{c:?}");
    assert_eq!(c.cop_corrections, 0, "{c:?}");
    assert!(c.steps >= steps_before + 4, "{c:?}");
    assert!(
        end.com_position_m[0] > frozen.com_position_m[0] + 0.4,
        "from {:?} to {:?}",
        frozen.com_position_m,
        end.com_position_m
    );
    assert!(
        (0.78..0.83).contains(&end.com_position_m[2]),
        "{:?}",
        end.com_position_m
    );
}

/// The reset command ends the fault at once (refused while the robot says it has fallen),
/// and the NMPC walks again.
#[test]
fn the_reset_command_restarts_the_nmpc() {
    let mut l = Loop::new();
    l.walk(0.2, 2.5);
    let frozen = l.fall();
    // A reset while the robot still says it has fallen is refused.
    l.step(
        0.0,
        0.0,
        msg::COMMAND_RESET_FAULT,
        msg::COM_STATE_VALID | msg::COM_STATE_FALLEN,
    );
    l.step(0.0, 0.0, 0, msg::COM_STATE_VALID | msg::COM_STATE_FALLEN);
    assert_eq!(l.core.mode(), mode::FAULT);
    l.stand_at(&frozen);
    let r = l.step(0.0, 0.0, msg::COMMAND_RESET_FAULT, msg::COM_STATE_VALID);
    assert_ne!(l.core.mode(), mode::FAULT);
    assert_eq!(r.flags & msg::REFERENCE_FAULT, 0);
    let steps = l.core.counters().steps;
    let end = l.walk(0.2, 4.0);
    let c = l.core.counters();
    assert_eq!(c.guard_faults, 1, "{c:?}");
    assert!(c.steps >= steps + 4, "{c:?}");
    assert!(end.com_position_m[0] > frozen.com_position_m[0] + 0.4);
}

/// The NMPC walks along x: a yaw command is clamped to 0, counted and reported
/// (`COMMAND_CLAMPED`), and the feet and trunk keep yaw 0 while the walk goes on.
#[test]
fn a_yaw_command_is_clamped_to_zero_and_counted() {
    let mut l = Loop::new();
    for _ in 0..400 {
        let r = l.step(0.2, 0.3, 0, msg::COM_STATE_VALID);
        assert_eq!(r.trunk_yaw_rad, 0.0);
        assert_eq!(r.left_foot.yaw_rad, 0.0);
        assert_eq!(r.right_foot.yaw_rad, 0.0);
    }
    let c = l.core.counters();
    assert_eq!(c.commands.clamped, 400, "{c:?}");
    assert_eq!(l.core.last_error(), error_code::COMMAND_CLAMPED);
    assert_eq!(l.core.command().wz_rad_s, 0.0);
    assert!(c.steps >= 2, "{c:?}");
    // Without yaw nothing is clamped.
    l.step(0.2, 0.0, 0, msg::COM_STATE_VALID);
    assert_eq!(l.core.counters().commands.clamped, 400);
}
