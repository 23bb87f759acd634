//! One real-time iteration of the 3D NMPC of chapter 4 on the stairs of 4.3: the closed loop
//! of `walkgen_core::nmpc::walk` (plant at 5 ms, one NMPC sample every 100 ms), each sample's
//! preparation and feedback timed apart, with 1 SQP iteration (RTI) and 2 (the thesis), with
//! and without the SLIP term, QP warm-started and cold; [`ROUNDS`] rounds pooled; p50 / p99 /
//! max in microseconds, and the QP iterations per sample.

use std::time::Instant;

use walkgen_core::nmpc::walk::initial_state;
use walkgen_core::nmpc::{FootstepSequence, Nmpc, NmpcSettings, PointMassPlant};

const ROUNDS: usize = 20;
const STEPS: usize = 10;
const PLANT_DT_S: f64 = 0.005;
const COMMAND: &str = "cargo bench -p walkgen-core --bench nmpc_rti";

fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
}

/// Times of (preparation, feedback, whole sample) and QP iterations of every sample.
fn run(settings: &NmpcSettings) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let seq = FootstepSequence::thesis_stairs(STEPS, settings).expect("stairs");
    let s0 = initial_state(&seq, settings);
    let (mut prep, mut fb, mut whole, mut its) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let substeps = (settings.sampling_period_s / PLANT_DT_S).round() as usize;
    for _ in 0..ROUNDS {
        let mut nmpc = Nmpc::new(*settings).expect("settings");
        let mut plant = PointMassPlant::new(*nmpc.model(), s0);
        let mut feet = Vec::with_capacity(settings.horizon);
        let mut predicted = s0;
        for k in 0..seq.samples() {
            seq.fill(k, settings.horizon, &mut feet);
            let t0 = Instant::now();
            nmpc.prepare(&predicted, &feet).expect("prepare");
            let t1 = Instant::now();
            let report = nmpc.feedback(&plant.state).expect("feedback");
            let t2 = Instant::now();
            prep.push((t1 - t0).as_secs_f64() * 1e6);
            fb.push((t2 - t1).as_secs_f64() * 1e6);
            whole.push((t2 - t0).as_secs_f64() * 1e6);
            its.push(f64::from(report.qp_iterations));
            for _ in 0..substeps {
                plant
                    .advance(&report.forces, &feet[0], PLANT_DT_S)
                    .expect("plant");
            }
            predicted = nmpc.shift().expect("shift").unwrap_or(plant.state);
        }
    }
    (prep, fb, whole, its)
}

fn main() {
    println!("# walkgen-core: the 3D NMPC of ch. 4, one sample (N = 10, 40 forces, 80 bounds)");
    println!("# reproduce: {COMMAND}");
    println!("# stairs of 4.3, {STEPS} footsteps, {ROUNDS} rounds pooled; times in microseconds");
    println!("# feedback = insert the state + QP (+ the relinearization and QP of iteration 2)");
    println!();
    println!(
        "{:<22} {:>6} {:>26} {:>26} {:>26} {:>14}",
        "case",
        "n",
        "prepare p50/p99/max",
        "feedback p50/p99/max",
        "sample p50/p99/max",
        "qp it mean/max"
    );
    for (name, sqp, slip, warm) in [
        ("rti, slip, warm", 1, true, true),
        ("rti, slip, cold", 1, true, false),
        ("rti, no slip, warm", 1, false, true),
        ("2 sqp, slip, warm", 2, true, true),
        ("2 sqp, no slip, warm", 2, false, true),
    ] {
        let settings = NmpcSettings {
            sqp_iterations: sqp,
            slip_weight: if slip { 4e-2 } else { 0.0 },
            qp_warm_start: warm,
            ..NmpcSettings::default()
        };
        let (mut p, mut f, mut w, its) = run(&settings);
        for v in [&mut p, &mut f, &mut w] {
            v.sort_by(f64::total_cmp);
        }
        let fmt = |v: &[f64]| {
            format!(
                "{:.1}/{:.1}/{:.1}",
                quantile(v, 0.5),
                quantile(v, 0.99),
                v.last().copied().unwrap_or(f64::NAN)
            )
        };
        let mean = its.iter().sum::<f64>() / its.len() as f64;
        let max = its.iter().copied().fold(0.0, f64::max);
        println!(
            "{:<22} {:>6} {:>26} {:>26} {:>26} {:>14}",
            name,
            w.len(),
            fmt(&p),
            fmt(&f),
            fmt(&w),
            format!("{mean:.1}/{max:.0}")
        );
    }
}
