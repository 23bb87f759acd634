//! One replan of the LMPC by hand, the shortest path from the thesis to the code: load HRP-2,
//! preview the gait over the horizon, build the QP of (2.52), solve it, and print the first
//! CoP it plans. Only `walkgen-core` is used: no daemon, no IPC, no clock.
//!
//! `cargo run --release --example one_replan`

use std::error::Error;
use std::path::Path;

use walkgen_core::controller::{TrunkVelocity, initial_configuration};
use walkgen_core::gait::{Gait, GaitPreview, GaitTicks};
use walkgen_core::geometry::Vec2;
use walkgen_core::lmpc::{self, Lmpc, LmpcInput, LmpcPlan, LmpcQp};
use walkgen_core::model::LipmPreview;
use walkgen_core::qp::SolverKind;
use walkgen_core::robot::Robot;

fn main() -> Result<(), Box<dyn Error>> {
    // The robot: the robot file and the URDF it names (mass, soles, half-sitting CoM).
    let robot = Robot::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/hrp2.toml"))?;
    let timing = &robot.timing;
    let n = timing.horizon_samples;
    let steps = lmpc::max_previewed_steps(&robot, n);

    // Standing in half-sitting; at tick 0 the command asks for 0.3 m/s forward.
    let (com, left, right) = initial_configuration(&robot);
    let command = TrunkVelocity {
        vx_m_s: 0.3,
        ..TrunkVelocity::default()
    };
    let ticks = GaitTicks::from_timing(timing);
    let mut gait = Gait::standing(ticks);
    gait.set_command(0, command.is_walking(), command.first_swing());

    // The supports at the N samples of the horizon, one every T from the next sample (2.5).
    let sample_ticks: Vec<u64> = (1..=n as u64).map(|k| k * ticks.per_sample).collect();
    let mut preview = GaitPreview::with_capacity(n, steps);
    gait.preview(&sample_ticks, &mut preview);

    // The prediction matrices S_z, U_z, ... of (2.40)-(2.46); the first interval is a whole T.
    let model = LipmPreview::new(
        robot.com_height_m,
        timing.sample_period_s,
        n,
        timing.sample_period_s,
    );

    // The QP of (2.52): no turning (every step yaw 0), nothing frozen, the command as the
    // reference velocity at every sample (2.26).
    let step_yaws_rad = vec![0.0; preview.steps.len()];
    let frozen_steps = vec![None; preview.steps.len()];
    let velocity_ref = vec![Vec2::new(command.vx_m_s, command.vy_m_s); n];
    let lmpc = Lmpc::new(&robot);
    let bounds = lmpc::qp_size_bounds(&robot, n);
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
            sample_com_heights_m: &[],
        },
        &mut qp,
    );

    // Solve with the warm-started active-set solver (Clarabel as its fallback), decode.
    let mut solver = SolverKind::ActiveSet.build(bounds.0, bounds.1);
    let report = qp.solve(solver.as_mut())?;
    let mut plan = LmpcPlan::with_capacity(n, steps);
    lmpc.decode(&qp, &mut plan);

    // The CoP at the first sample, Z = S_z c + U_z X (2.42), per axis.
    let first_cop = |state: &walkgen_core::model::AxisState, jerks: &nalgebra::DVector<f64>| {
        (model.s_z.row(0) * state)[0] + (model.u_z.row(0) * jerks)[0]
    };
    println!(
        "QP: {} variables, {} rows, {} iterations",
        qp.problem.num_variables(),
        qp.problem.upper.len(),
        report.iterations
    );
    println!(
        "first CoP (t = {:.1} s): x = {:.4} m, y = {:.4} m",
        model.sample_time_s(0),
        first_cop(&com.x, &plan.jerk_x),
        first_cop(&com.y, &plan.jerk_y)
    );
    if let Some(step) = plan.steps.first() {
        println!(
            "first footstep ({:?} foot): x = {:.4} m, y = {:.4} m",
            preview.steps[0].foot, step.position_m.x, step.position_m.y
        );
    }
    Ok(())
}
