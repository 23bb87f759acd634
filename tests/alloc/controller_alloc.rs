//! A control tick of the walking controller allocates nothing after construction: a counting
//! global allocator watches thousands of ticks (`advance`, `replan` every tick, `reference`)
//! of a closed-loop walk on the LIPM plant that stands, starts forward, turns, walks sideways,
//! stops and stands again, with the real-time solver (active set, Clarabel as fallback); with
//! the point-mass LMPC and with the three-point-mass one (App. C, robot file `[model]`), and
//! with the point mass under a height profile (chapter 3, robot file `[vertical]`: the
//! time-variant LIPM (3.5) rewritten before every QP); with the CoM reachability polyhedra
//! (3.8)-(3.9) (robot file `[constraints] com_reachability`), at the constant height and under
//! the profile (their rows at each sample's height); and with toes (`robots/hrp2-toes.toml`:
//! the toe rows (3.13)).

use crate::alloc_counter::armed;
use crate::common;
use walkgen::controller::initial_configuration;
use walkgen::controller::{TrunkVelocity, WalkingController};
use walkgen::gait::SupportPhase;
use walkgen::geometry::{Vec2, rotate};
use walkgen::lmpc::qp_size_bounds;
use walkgen::qp::SolverKind;
use walkgen::robot::{ModelKind, RobotFile};
use walkgen::sim::plant::LipmPlant;
use walkgen::vertical::VerticalFile;

/// The height profile of the time-variant walks: the extremes of (3.16).
const PROFILE: VerticalFile = VerticalFile {
    double_support_height_m: Some(0.80),
    single_support_height_m: Some(0.85),
    redirection_speed_m_s: Some(0.1),
};

/// The CoP model, the height profile, and whether the reachability polyhedra are on.
type Setup = (ModelKind, VerticalFile, bool);

/// A height profile within the polyhedra's reach (their CoM is at most 0.84 m above the
/// sole).
const POLYHEDRA_PROFILE: VerticalFile = VerticalFile {
    double_support_height_m: Some(0.80),
    single_support_height_m: Some(0.84),
    redirection_speed_m_s: Some(0.05),
};

/// Ticks before counting starts (standing: the first replans).
const WARM_UP_TICKS: u64 = 10;

/// Ticks of the sideways walk.
const SIDEWAYS_START: u64 = 2400;
const SIDEWAYS_END: u64 = 3400;
const SIDEWAYS: std::ops::Range<u64> = SIDEWAYS_START..SIDEWAYS_END;

/// The command at `tick` (5 ms ticks): stand 1 s, forward 6 s, forward turning 5 s, sideways
/// 5 s, then zero (the robot stops in double support and stands) for 5 s.
fn command_at(tick: u64) -> TrunkVelocity {
    let (vx_m_s, vy_m_s, wz_rad_s) = match tick {
        0..200 => (0.0, 0.0, 0.0),
        200..1400 => (0.2, 0.0, 0.0),
        1400..2400 => (0.15, 0.0, 0.2),
        SIDEWAYS_START..SIDEWAYS_END => (0.0, 0.1, 0.0),
        _ => (0.0, 0.0, 0.0),
    };
    TrunkVelocity {
        vx_m_s,
        vy_m_s,
        wz_rad_s,
    }
}

/// HRP-2 standing in half-sitting: its controller, the real-time solver, the LIPM plant, and
/// the control period.
fn standing_robot(
    model: Setup,
) -> (
    WalkingController,
    Box<dyn walkgen::qp::QpSolver>,
    LipmPlant,
    f64,
) {
    standing_robot_of("robots/hrp2.toml", model)
}

/// [`standing_robot`] of the robot file at `path` (relative to the repository).
fn standing_robot_of(
    path: &str,
    (model, vertical, com_reachability): Setup,
) -> (
    WalkingController,
    Box<dyn walkgen::qp::QpSolver>,
    LipmPlant,
    f64,
) {
    let mut file = RobotFile::read(&common::root().join(path)).expect("reads");
    file.model.kind = model;
    file.vertical = vertical;
    file.constraints.com_reachability = com_reachability;
    let robot = file.resolve().expect("robot loads");
    assert_eq!(
        robot.vertical.is_flat(robot.com_height_m),
        vertical == VerticalFile::default()
    );
    let (com, left, right) = initial_configuration(&robot);
    let ctrl = WalkingController::new(&robot, robot.weights, com, left, right);
    let (variables, rows) = qp_size_bounds(&robot, robot.timing.horizon_samples);
    let solver = SolverKind::ActiveSet.build(variables, rows);
    (
        ctrl,
        solver,
        LipmPlant::new(com),
        robot.timing.control_period_s,
    )
}

#[test]
fn a_controller_tick_allocates_nothing_after_construction() {
    walk_allocates_nothing((ModelKind::PointMass, VerticalFile::default(), false));
}

/// The same walk under a height profile (chapter 3): the redirection instants, the ratios
/// and the time-variant preview matrices (3.5) live in storage sized at construction.
#[test]
fn a_controller_tick_under_a_height_profile_allocates_nothing() {
    walk_allocates_nothing((ModelKind::PointMass, PROFILE, false));
}

/// The same walk with the three-point-mass LMPC (App. C): its leg terms and the extra
/// control-point rows live in storage sized at construction too.
#[test]
fn a_three_mass_controller_tick_allocates_nothing_after_construction() {
    walk_allocates_nothing((ModelKind::ThreeMass, VerticalFile::default(), false));
}

/// The same walk with the CoM reachability polyhedra (3.8)-(3.9): their rows live in the
/// QP's storage sized at construction ([`qp_size_bounds`] counts them).
#[test]
fn a_controller_tick_with_the_polyhedra_allocates_nothing() {
    walk_allocates_nothing((ModelKind::PointMass, VerticalFile::default(), true));
}

/// The polyhedra under a height profile: each row's height comes from the profile's
/// sample heights, kept in storage sized at construction.
#[test]
fn a_controller_tick_with_the_polyhedra_under_a_height_profile_allocates_nothing() {
    walk_allocates_nothing((ModelKind::PointMass, POLYHEDRA_PROFILE, true));
}

/// The same walk on our HRP-2 with toes (`robots/hrp2-toes.toml`, thesis 3.3, which needs
/// the polyhedra): the toe rows (3.13) and the toe regions live in storage sized at
/// construction too.
#[test]
fn a_controller_tick_with_toes_allocates_nothing_after_construction() {
    walk_of_allocates_nothing(
        "robots/hrp2-toes.toml",
        (ModelKind::PointMass, VerticalFile::default(), true),
    );
}

fn walk_allocates_nothing(model: Setup) {
    walk_of_allocates_nothing("robots/hrp2.toml", model);
}

fn walk_of_allocates_nothing(path: &str, model: Setup) {
    let (mut ctrl, mut solver, mut plant, dt) = standing_robot_of(path, model);
    let total_ticks = 4400;

    let mut allocations = 0;
    let (mut touchdowns, mut final_steps, mut failures, mut fallbacks) = (0, 0, 0, 0);
    let (mut walking_replans, mut walking_replans_with_steps) = (0, 0);
    let mut max_trunk_yaw: f64 = 0.0;
    // CoM position and trunk yaw when the sideways walk starts, and the CoM when it ends.
    let mut sideways_start = (Vec2::zeros(), 0.0);
    let mut sideways_end = Vec2::zeros();
    for tick in 0..total_ticks {
        let ((), n) = armed(|| {
            let command = command_at(tick);
            if let Some(td) = ctrl.advance(tick) {
                touchdowns += 1;
                final_steps += usize::from(td.final_step);
            }
            match ctrl.replan(tick, plant.state(), command, solver.as_mut()) {
                Ok(info) => {
                    fallbacks += usize::from(info.fell_back);
                    if command.is_walking() {
                        walking_replans += 1;
                        walking_replans_with_steps += usize::from(!ctrl.planned_steps().is_empty());
                    }
                }
                Err(_) => failures += 1,
            }
            let reference = ctrl.reference(tick);
            max_trunk_yaw = max_trunk_yaw.max(reference.trunk_yaw_rad);
            let position = Vec2::new(plant.state().x[0], plant.state().y[0]);
            if tick == SIDEWAYS.start {
                sideways_start = (position, reference.trunk_yaw_rad);
            } else if tick == SIDEWAYS.end {
                sideways_end = position;
            }
            plant.step(reference.jerk_m_s3, dt);
        });
        if tick >= WARM_UP_TICKS {
            allocations += n;
        }
    }

    // The counter sees allocations (so a zero below means something).
    let (probe, seen) = armed(|| std::hint::black_box(vec![0u8; 64]));
    assert!(seen >= 1);
    drop(probe);

    // The walk really happened: every replan solved by the active set, steps planned and
    // taken, the robot moved forward, turned and sideways, then stopped and stands.
    assert_eq!(failures, 0, "failed replans");
    assert_eq!(fallbacks, 0, "replans handed to the fallback");
    assert_eq!(walking_replans, walking_replans_with_steps);
    assert!(touchdowns > 20, "{touchdowns} touchdowns");
    assert!(final_steps >= 1, "the walk ends with an aligned step");
    let end = plant.state();
    assert!(end.x[0] > 1.2, "forward travel {} m", end.x[0]);
    assert!(max_trunk_yaw > 0.5, "trunk yaw reached {max_trunk_yaw} rad");
    // Sideways travel in the trunk frame: the instantaneous-velocity cost of the default
    // weights walks sideways well below the 0.1 m/s commanded (see
    // `tests/physics/sim_physics.rs`), and the forward speed of the turn dies out at its start.
    let (start, yaw) = sideways_start;
    let travel = rotate(sideways_end - start, -yaw);
    assert!(
        travel.y > 0.05 && travel.x.abs() < 0.1,
        "sideways travel {travel:?}"
    );
    assert_eq!(
        ctrl.reference(total_ticks - 1).phase,
        SupportPhase::Standing
    );
    let speed = end.x[1].hypot(end.y[1]);
    assert!(speed < 0.03, "still moving at {speed} m/s");

    assert_eq!(
        allocations,
        0,
        "{allocations} allocations over {} ticks",
        total_ticks - WARM_UP_TICKS
    );
}

/// Taking a footstep plan or a goal and walking them allocates nothing either: a plan from
/// standing, a far goal taken while it is walked (planned in parts as the robot goes), a
/// refused plan, then the velocity command again and a stop.
#[test]
fn plans_and_goals_allocate_nothing() {
    plans_and_goals((ModelKind::PointMass, VerticalFile::default(), false));
}

#[test]
fn plans_and_goals_under_a_height_profile_allocate_nothing() {
    plans_and_goals((ModelKind::PointMass, PROFILE, false));
}

#[test]
fn three_mass_plans_and_goals_allocate_nothing() {
    plans_and_goals((ModelKind::ThreeMass, VerticalFile::default(), false));
}

fn plans_and_goals(model: Setup) {
    use walkgen::footstep_plan::{Foothold, FootstepPlan, PlanEnd, PlanFrame};
    use walkgen::geometry::Pose2;
    use walkgen::robot::Foot;

    let (mut ctrl, mut solver, mut plant, dt) = standing_robot(model);
    let mut plan = FootstepPlan::new(PlanEnd::Continue);
    for (foot, x, y) in [
        (Foot::Left, 0.15, 0.105),
        (Foot::Right, 0.3, -0.1),
        (Foot::Left, 0.45, 0.1),
    ] {
        plan.push(Foothold {
            foot,
            pose: Pose2::new(x, y, 0.0),
        })
        .unwrap();
    }
    let mut bad = plan;
    bad.push(Foothold {
        foot: Foot::Left,
        pose: Pose2::new(0.5, 0.1, 0.0),
    })
    .unwrap();
    let (mut allocations, mut failures, mut touchdowns) = (0, 0, 0);
    let (mut taken, mut refused) = (0, 0);
    for tick in 0..9000u64 {
        let ((), n) = armed(|| {
            if let Some(_td) = ctrl.advance(tick) {
                touchdowns += 1;
            }
            let outcome = match tick {
                20 => Some(
                    ctrl.set_footstep_plan(&plan, PlanFrame::World, None)
                        .is_ok(),
                ),
                400 => Some(
                    ctrl.set_goal(tick, Pose2::new(6.0, 1.0, 0.5), PlanFrame::World)
                        .is_ok(),
                ),
                800 => Some(ctrl.set_footstep_plan(&bad, PlanFrame::World, None).is_ok()),
                7000 => {
                    ctrl.clear_footstep_plan();
                    None
                }
                _ => None,
            };
            match outcome {
                Some(true) => taken += 1,
                Some(false) => refused += 1,
                None => {}
            }
            let command = if (7000..8000).contains(&tick) {
                TrunkVelocity {
                    vx_m_s: 0.1,
                    ..Default::default()
                }
            } else {
                TrunkVelocity::default()
            };
            if ctrl
                .replan(tick, plant.state(), command, solver.as_mut())
                .is_err()
            {
                failures += 1;
            }
            let reference = ctrl.reference(tick);
            plant.step(reference.jerk_m_s3, dt);
        });
        if tick >= WARM_UP_TICKS {
            allocations += n;
        }
    }
    assert_eq!((taken, refused, failures), (2, 1, 0));
    assert!(
        touchdowns > 25,
        "{touchdowns} touchdowns: the goal was walked"
    );
    let end = plant.state();
    assert!(end.x[0] > 5.0, "walked to the goal and on: {}", end.x[0]);
    assert_eq!(ctrl.reference(8999).phase, SupportPhase::Standing);
    assert_eq!(allocations, 0, "{allocations} allocations");
}

/// A replan whose QP the polyhedra leave infeasible is made again without their rows
/// ([`walkgen::lmpc::Lmpc::build_relaxed`]): that second build and solve allocate nothing
/// either. The estimated CoM is put ahead of the plant's by `AHEAD_M` while walking, as the
/// legs' CoP gap of the multi-body plant does (`tests/physics/multibody_plant.rs`), so that
/// the lift-off rows (3.9) cannot hold.
#[test]
fn a_replan_made_without_the_polyhedra_allocates_nothing() {
    const AHEAD_M: f64 = 0.1;
    let setup = (ModelKind::PointMass, VerticalFile::default(), true);
    let (mut ctrl, mut solver, mut plant, dt) = standing_robot(setup);
    let (mut allocations, mut relaxed, mut failures) = (0, 0, 0);
    for tick in 0..1600 {
        let ((), n) = armed(|| {
            ctrl.advance(tick);
            let command = command_at(tick);
            let mut estimate = plant.state();
            if (600..1200).contains(&tick) {
                estimate.x[0] += AHEAD_M;
            }
            match ctrl.replan(tick, estimate, command, solver.as_mut()) {
                Ok(info) => relaxed += usize::from(info.reachability_relaxed),
                Err(_) => failures += 1,
            }
            plant.step(ctrl.reference(tick).jerk_m_s3, dt);
        });
        if tick >= WARM_UP_TICKS {
            allocations += n;
        }
    }
    assert!(relaxed > 0, "no replan was made without the polyhedra");
    assert_eq!(failures, 0, "failed replans");
    assert!(
        plant.state().x[0] > 0.5,
        "forward travel {}",
        plant.state().x[0]
    );
    assert_eq!(
        allocations, 0,
        "{allocations} allocations, {relaxed} relaxed replans"
    );
}
