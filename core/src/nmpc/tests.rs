use nalgebra::{DMatrix, DVector, Vector3};

use super::model::{Foot, Forces, PointMass, State};
use super::ocp::{Linearization, Weights, stage_rows, terminal_rows};
use super::rti::Nmpc;
use super::settings::{NmpcError, NmpcSettings};
use super::walk::{FootstepSequence, Solve, WalkRow, initial_state, walk};

/// Central-difference step.
const FD_STEP: f64 = 1e-6;

fn model() -> PointMass {
    PointMass::new(&NmpcSettings::default())
}

fn some_state() -> State {
    State::new(0.03, -0.04, 0.97, 0.2, -0.1, 0.05)
}

fn some_forces() -> Forces {
    Forces::new(90.0, 140.0, 110.0, 160.0)
}

fn foot() -> Foot {
    Foot::new(0.01, 0.02, 0.04)
}

/// Largest entry-wise gap between `a` and `b`, relative to `1 + |b|`.
fn gap(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y).abs() / (1.0 + y.abs()))
        .fold(0.0, f64::max)
}

/// Central differences of `f` (vector-valued) at `x`.
fn central(f: &mut dyn FnMut(&DVector<f64>) -> DVector<f64>, x: &DVector<f64>) -> DMatrix<f64> {
    let m = f(x).len();
    let mut jac = DMatrix::zeros(m, x.len());
    for j in 0..x.len() {
        let h = FD_STEP * (1.0 + x[j].abs());
        let mut xp = x.clone();
        xp[j] += h;
        let mut xm = x.clone();
        xm[j] -= h;
        let d = (f(&xp) - f(&xm)) / (2.0 * h);
        jac.set_column(j, &d);
    }
    jac
}

fn dyn_of<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

#[test]
fn dynamics_jacobians_match_central_differences() {
    let model = model();
    let (s, u, p) = (some_state(), some_forces(), foot());
    let (_, a, b) = model.derivative(&s, &u, &p).unwrap();
    let fa = central(
        &mut |x| {
            let s = State::from_column_slice(x.as_slice());
            let (d, _, _) = model.derivative(&s, &u, &p).unwrap();
            DVector::from_column_slice(d.as_slice())
        },
        &DVector::from_column_slice(s.as_slice()),
    );
    let fb = central(
        &mut |x| {
            let u = Forces::from_column_slice(x.as_slice());
            let (d, _, _) = model.derivative(&s, &u, &p).unwrap();
            DVector::from_column_slice(d.as_slice())
        },
        &DVector::from_column_slice(u.as_slice()),
    );
    assert!(
        gap(&dyn_of(&a), &fa) < 1e-7,
        "dF/ds {}",
        gap(&dyn_of(&a), &fa)
    );
    assert!(
        gap(&dyn_of(&b), &fb) < 1e-7,
        "dF/du {}",
        gap(&dyn_of(&b), &fb)
    );
}

#[test]
fn integrator_jacobians_match_central_differences() {
    let model = model();
    let (s, u, p) = (some_state(), some_forces(), foot());
    for substeps in [1, 3] {
        let (next, phi, psi) = model
            .integrate_with_jacobians(&s, &u, &p, 0.1, substeps)
            .unwrap();
        let plain = model.integrate(&s, &u, &p, 0.1, substeps).unwrap();
        assert!((next - plain).amax() < 1e-15);
        let fphi = central(
            &mut |x| {
                let s = State::from_column_slice(x.as_slice());
                let n = model.integrate(&s, &u, &p, 0.1, substeps).unwrap();
                DVector::from_column_slice(n.as_slice())
            },
            &DVector::from_column_slice(s.as_slice()),
        );
        let fpsi = central(
            &mut |x| {
                let u = Forces::from_column_slice(x.as_slice());
                let n = model.integrate(&s, &u, &p, 0.1, substeps).unwrap();
                DVector::from_column_slice(n.as_slice())
            },
            &DVector::from_column_slice(u.as_slice()),
        );
        assert!(gap(&dyn_of(&phi), &fphi) < 1e-7);
        assert!(gap(&dyn_of(&psi), &fpsi) < 1e-8);
    }
}

#[test]
fn residual_jacobians_match_central_differences() {
    let settings = NmpcSettings::default();
    let (model, w) = (model(), Weights::new(&settings));
    let (s, u, p) = (some_state(), some_forces(), foot());
    let before = Forces::new(100.0, 120.0, 130.0, 140.0);
    let rows = stage_rows(&model, &w, &s, &u, &before, &p).unwrap();
    let fs = central(
        &mut |x| {
            let s = State::from_column_slice(x.as_slice());
            let r = stage_rows(&model, &w, &s, &u, &before, &p).unwrap().r;
            DVector::from_column_slice(r.as_slice())
        },
        &DVector::from_column_slice(s.as_slice()),
    );
    let fu = central(
        &mut |x| {
            let u = Forces::from_column_slice(x.as_slice());
            let r = stage_rows(&model, &w, &s, &u, &before, &p).unwrap().r;
            DVector::from_column_slice(r.as_slice())
        },
        &DVector::from_column_slice(u.as_slice()),
    );
    assert!(
        gap(&dyn_of(&rows.ds), &fs) < 1e-7,
        "{}",
        gap(&dyn_of(&rows.ds), &fs)
    );
    assert!(
        gap(&dyn_of(&rows.du), &fu) < 1e-7,
        "{}",
        gap(&dyn_of(&rows.du), &fu)
    );
    let (_, tds) = terminal_rows(&w, &s, &p);
    let ft = central(
        &mut |x| {
            let s = State::from_column_slice(x.as_slice());
            let (r, _) = terminal_rows(&w, &s, &p);
            DVector::from_column_slice(r.as_slice())
        },
        &DVector::from_column_slice(s.as_slice()),
    );
    assert!(gap(&dyn_of(&tds), &ft) < 1e-7);
}

/// Supports of a horizon that changes foot (and ground height) in its middle.
fn horizon_feet(n: usize) -> Vec<Foot> {
    (0..n)
        .map(|i| {
            if i < 4 {
                Foot::new(0.0, 0.1, 0.0)
            } else {
                Foot::new(0.2, -0.1, 0.04)
            }
        })
        .collect()
}

#[test]
fn condensed_jacobians_match_central_differences() {
    let settings = NmpcSettings::default();
    let (model, w) = (model(), Weights::new(&settings));
    let n = settings.horizon;
    let feet = horizon_feet(n);
    let s0 = State::new(0.02, 0.04, 0.99, 0.25, -0.15, 0.0);
    let u = DVector::from_fn(4 * n, |i, _| 110.0 + 7.0 * ((i * 7) % 5) as f64);
    let before = Forces::from_element(122.0);
    let mut lin = Linearization::new(n);
    lin.evaluate(&model, &settings, &w, &s0, &u, &before, &feet, true)
        .unwrap();
    let mut other = Linearization::new(n);
    let fu = central(
        &mut |x| {
            other
                .evaluate(&model, &settings, &w, &s0, x, &before, &feet, false)
                .unwrap();
            other.residual.clone()
        },
        &u,
    );
    let fs = central(
        &mut |x| {
            let s = State::from_column_slice(x.as_slice());
            other
                .evaluate(&model, &settings, &w, &s, &u, &before, &feet, false)
                .unwrap();
            other.residual.clone()
        },
        &DVector::from_column_slice(s0.as_slice()),
    );
    assert!(gap(&lin.jac_u, &fu) < 1e-7, "J_u {}", gap(&lin.jac_u, &fu));
    assert!(gap(&lin.jac_s, &fs) < 1e-6, "J_s {}", gap(&lin.jac_s, &fs));
}

/// The corrected (4.30)-(4.32), written out from the contact points, independently of the
/// model's code.
fn force_balance(model: &PointMass, s: &State, u: &Forces, foot: &Foot) -> Vector3<f64> {
    let points = model.contact_points(foot);
    let m = model.mass_kg;
    let h = s[2] - points[0].z;
    let sum: f64 = u.iter().sum();
    let sx: f64 = (0..4).map(|k| points[k].x * u[k]).sum();
    let sy: f64 = (0..4).map(|k| points[k].y * u[k]).sum();
    Vector3::new(
        -(sx - s[0] * sum) / (m * h),
        -(sy - s[1] * sum) / (m * h),
        sum / m - model.gravity_mps2,
    )
}

#[test]
fn standing_on_a_flat_foot_holds_the_leg_length_with_the_weight() {
    // Without the SLIP term (4.3.1): its rest state is a compressed spring (see the SLIP test).
    let settings = NmpcSettings {
        slip_weight: 0.0,
        ..NmpcSettings::default()
    };
    let mut nmpc = Nmpc::new(settings).unwrap();
    let f = Foot::new(0.3, -0.1, 0.05);
    let feet = vec![f; settings.horizon];
    let s0 = State::new(0.3, -0.1, 1.05, 0.0, 0.0, 0.0);
    // Start from a wrong guess: all the weight on one corner.
    nmpc.set_guess(&Forces::new(200.0, 45.25, 200.0, 45.25));
    let report = nmpc.solve_converged(&s0, &feet, 50, 1e-7).unwrap();
    assert!(report.converged, "{report:?}");
    let weight = settings.mass_kg * settings.gravity_mps2;
    for i in 0..settings.horizon {
        let u = nmpc.interval_forces(i);
        assert!((u.sum() - weight).abs() < 1e-3, "sample {i}: {}", u.sum());
    }
    let mut lin = Linearization::new(settings.horizon);
    lin.evaluate(
        nmpc.model(),
        &settings,
        &Weights::new(&settings),
        &s0,
        nmpc.forces(),
        &nmpc.interval_forces(0),
        &feet,
        false,
    )
    .unwrap();
    for s in &lin.states {
        let leg = s.fixed_rows::<3>(0) - f.center;
        assert!((leg - Vector3::new(0.0, 0.0, 1.0)).amax() < 1e-6, "{leg:?}");
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let settings = NmpcSettings::default();
    let mut nmpc = Nmpc::new(settings).unwrap();
    let feet = vec![Foot::new(0.0, 0.0, 0.0); settings.horizon];
    let below = State::new(0.0, 0.0, -0.2, 0.0, 0.0, 0.0);
    assert!(matches!(
        nmpc.prepare(&below, &feet),
        Err(NmpcError::ComTooLow { .. })
    ));
    let nan = State::new(0.0, f64::NAN, 1.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        nmpc.prepare(&nan, &feet),
        Err(NmpcError::NonFinite { what: "state" })
    ));
    assert_eq!(
        nmpc.feedback(&some_state()).unwrap_err(),
        NmpcError::NotPrepared
    );
    let up = State::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        nmpc.prepare(&up, &feet[..3]),
        Err(NmpcError::ShortSupports { given: 3, .. })
    ));
    nmpc.prepare(&up, &feet).unwrap();
    assert!(matches!(
        nmpc.feedback(&nan),
        Err(NmpcError::NonFinite { .. })
    ));
    // The model itself refuses the CoM at or below the contact plane, and the leg at zero.
    let m = model();
    let at_foot = State::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        m.acceleration(&at_foot, &some_forces(), &feet[0]),
        Err(NmpcError::ComTooLow { .. })
    ));
    let w = Weights::new(&settings);
    let flat = PointMass {
        min_com_height_m: -1.0,
        ..m
    };
    assert!(matches!(
        stage_rows(
            &flat,
            &w,
            &at_foot,
            &some_forces(),
            &some_forces(),
            &feet[0]
        ),
        Err(NmpcError::DegenerateLeg { .. })
    ));
    // Settings name the bad key.
    for (bad, key) in [
        (
            NmpcSettings {
                mass_kg: -1.0,
                ..settings
            },
            "mass_kg",
        ),
        (
            NmpcSettings {
                sqp_iterations: 0,
                ..settings
            },
            "sqp_iterations",
        ),
        (
            NmpcSettings {
                slip_weight: f64::NAN,
                ..settings
            },
            "slip_weight",
        ),
    ] {
        match bad.validate() {
            Err(NmpcError::InvalidSetting { key: k, .. }) => assert_eq!(k, key),
            other => panic!("{key}: {other:?}"),
        }
        assert!(Nmpc::new(bad).is_err());
    }
}

fn stairs(settings: &NmpcSettings, count: usize) -> (FootstepSequence, State) {
    let seq = FootstepSequence::thesis_stairs(count, settings).unwrap();
    let s0 = initial_state(&seq, settings);
    (seq, s0)
}

#[test]
fn walk_rows_obey_the_force_balance_the_bounds_and_the_sole() {
    let settings = NmpcSettings::default();
    let (seq, s0) = stairs(&settings, 8);
    let rows = walk(&settings, &seq, &s0, seq.samples(), 0.005, Solve::RealTime).unwrap();
    let m = model();
    for r in &rows {
        let expected = force_balance(&m, &r.state, &r.forces, &r.foot);
        assert!(
            (r.acceleration - expected).amax() < 1e-9,
            "t {}: {:?} vs {:?}",
            r.time_s,
            r.acceleration,
            expected
        );
        for f in r.forces.iter() {
            assert!(
                *f >= 0.0 && *f <= settings.max_force_n,
                "t {}: {f}",
                r.time_s
            );
        }
        let cop = r.cop.expect("the support carries weight");
        let d = cop - r.foot.center.xy();
        assert!(d.x.abs() <= 0.1 + 1e-12 && d.y.abs() <= 0.05 + 1e-12);
    }
}

/// Largest gap of the CoM position and of the force sum between two walks.
fn walk_gap(a: &[WalkRow], b: &[WalkRow]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold((0.0f64, 0.0f64), |(dc, df), (x, y)| {
        let c = (x.state.fixed_rows::<3>(0) - y.state.fixed_rows::<3>(0)).amax();
        (dc.max(c), df.max((x.force_sum - y.force_sum).abs()))
    })
}

/// RTI with 1 iteration against Gauss-Newton to convergence at every sample, over the stairs:
/// the largest gaps of the CoM position and of the force sum, at every 5 ms row, stay within the
/// stated tolerances; 2 iterations (the thesis) are closer than 1.
#[test]
fn real_time_iterations_stay_close_to_the_converged_sqp() {
    for beta in [0.0, 4e-2] {
        let settings = NmpcSettings {
            slip_weight: beta,
            ..NmpcSettings::default()
        };
        let (seq, s0) = stairs(&settings, 8);
        let run =
            |s: &NmpcSettings, solve| walk(s, &seq, &s0, seq.samples(), 0.005, solve).unwrap();
        let converged = run(
            &settings,
            Solve::Converged {
                max_iterations: 100,
                tolerance_n: 1e-6,
            },
        );
        let rti = run(&settings, Solve::RealTime);
        let two = run(
            &NmpcSettings {
                sqp_iterations: 2,
                ..settings
            },
            Solve::RealTime,
        );
        let (dc1, df1) = walk_gap(&rti, &converged);
        let (dc2, df2) = walk_gap(&two, &converged);
        // Measured: without SLIP 1.1 mm / 1.7 N (RTI) and 0.14 mm / 0.24 N (2 iterations); with
        // it 2.4 mm / 9.0 N and 0.09 mm / 0.03 N.
        let (tol_c, tol_f) = if beta == 0.0 {
            (3e-3, 10.0)
        } else {
            (6e-3, 20.0)
        };
        assert!(
            dc1 < tol_c && df1 < tol_f,
            "beta {beta}: RTI gap {dc1} m {df1} N"
        );
        assert!(dc2 < dc1 && df2 < df1, "beta {beta}: 2 SQP {dc2} m {df2} N");
    }
}

/// The peak of the force sum around each change of support (the last sample of a step and the
/// first two of the next), for the changes `1..steps`.
fn change_peaks(rows: &[WalkRow], samples_per_step: usize, steps: usize) -> Vec<f64> {
    (1..steps)
        .map(|j| {
            let first = j * samples_per_step;
            rows.iter()
                .filter(|r| r.sample + 1 >= first && r.sample < first + 2)
                .map(|r| r.force_sum)
                .fold(f64::MIN, f64::max)
        })
        .collect()
}

/// The stair walk of 4.3 with 10 footsteps and 1.6 s of standing on the last one.
fn stair_walk(beta: f64) -> (Vec<WalkRow>, FootstepSequence) {
    let settings = NmpcSettings {
        slip_weight: beta,
        ..NmpcSettings::default()
    };
    let (seq, s0) = stairs(&settings, 10);
    let rows = walk(
        &settings,
        &seq,
        &s0,
        seq.samples() + 16,
        0.005,
        Solve::RealTime,
    )
    .unwrap();
    (rows, seq)
}

/// The mean CoM height above the support's ground at each sample of a step (0 is the first
/// sample after the change), over the flat footsteps after the stairs (5 to 9).
fn step_profile(rows: &[WalkRow], seq: &FootstepSequence) -> Vec<f64> {
    let sps = seq.samples_per_step;
    let mut sum = vec![0.0; sps];
    let mut count = vec![0usize; sps];
    for r in rows
        .iter()
        .filter(|r| (5..=9).contains(&r.step) && r.sample < seq.samples())
    {
        sum[r.sample % sps] += r.state[2] - r.foot.center.z;
        count[r.sample % sps] += 1;
    }
    sum.iter().zip(&count).map(|(s, n)| s / *n as f64).collect()
}

#[test]
fn the_walk_climbs_the_stairs_and_returns_to_the_nominal_leg_length() {
    let (rows, seq) = stair_walk(0.0);
    // Every footstep is reached: the support of the last rows is the last, 10 cm up.
    let last = rows.last().unwrap();
    assert_eq!(last.step, seq.feet.len() - 1);
    assert!((last.foot.center.z - 0.10).abs() < 1e-12);
    // The CoM climbed with it and stands at the nominal leg length above the last foot
    // (measured: 1.1000 m and 1.0000 m).
    let leg = (last.state.fixed_rows::<3>(0) - last.foot.center).norm();
    assert!(
        (last.state[2] - 1.10).abs() < 2e-3,
        "com_z {}",
        last.state[2]
    );
    assert!((leg - 1.0).abs() < 2e-3, "leg {leg}");
    // It never fell below 5 cm of the leg length above its support's ground while walking.
    for r in &rows {
        assert!(r.state[2] - r.foot.center.z > 0.95, "t {}", r.time_s);
    }
}

#[test]
fn the_com_is_higher_in_single_support_than_around_the_changes() {
    // Without SLIP, an inverted-pendulum-like profile (Fig. 4.3): highest in the middle of the
    // step, lowest around the change of support. Measured (m above the ground):
    // [0.9914, 0.9906, 0.9926, 0.9956, 0.9978, 0.9985, 0.9977, 0.9959].
    let (rows, seq) = stair_walk(0.0);
    let p = step_profile(&rows, &seq);
    let sps = p.len();
    let middle = (p[sps / 2 - 1] + p[sps / 2]) / 2.0;
    let change = (p[sps - 1] + p[0]) / 2.0;
    assert!(middle > change + 3e-3, "profile {p:?}");
}

/// With the SLIP term read as a spring that carries the weight at `l0` (`super::ocp`), the
/// CoM walks at the nominal leg length, compliant: lowest in the middle of the step, highest
/// around the changes of support (the sinusoidal profile of 4.3.2). Measured: 0.9992 m above
/// the last foot at the end; step profile [0.9983, 0.9939,
/// 0.9908, 0.9904, 0.9926, 0.9962, 0.9995, 1.0006] m.
#[test]
fn with_slip_the_com_stays_at_the_leg_length_lowest_in_mid_step() {
    let (rows, seq) = stair_walk(4e-2);
    let last = rows.last().unwrap();
    let leg = (last.state.fixed_rows::<3>(0) - last.foot.center).norm();
    assert!((leg - 1.0).abs() < 3e-3, "leg {leg}");
    for r in &rows {
        assert!(r.state[2] - r.foot.center.z > 0.95, "t {}", r.time_s);
    }
    let p = step_profile(&rows, &seq);
    let lowest = p
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i)
        .unwrap();
    assert!((2..p.len() - 2).contains(&lowest), "profile {p:?}");
    assert!(p[p.len() - 1] > p[lowest] + 5e-3, "profile {p:?}");
    assert!(p[0] > p[lowest] + 5e-3, "profile {p:?}");
}

/// Fig. 4.4: with the SLIP term the peaks of the force sum between single supports are
/// smaller "for the entire simulation, but especially during climbing stairs". Measured
/// (changes onto the 2nd to the 10th footstep, N): without SLIP [524, 695, 691, 570, 530, 527,
/// 526, 526, 526], with it [509, 547, 556, 531, 501, 494, 499, 500, 501]: smaller at every
/// change by 15 N or more, by 39-148 N onto the three steps against 25-33 N after them.
#[test]
fn with_slip_the_force_peaks_between_single_supports_are_smaller() {
    let (plain, seq) = stair_walk(0.0);
    let (slip, _) = stair_walk(4e-2);
    let steps = seq.feet.len();
    let a = change_peaks(&plain, seq.samples_per_step, steps);
    let b = change_peaks(&slip, seq.samples_per_step, steps);
    let cut: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
    assert!(cut.iter().all(|c| *c > 10.0), "without {a:?}, with {b:?}");
    // Onto the 3rd to the 5th footsteps (the rises) against the flat ones after.
    let max = |v: &[f64]| v.iter().copied().fold(f64::MIN, f64::max);
    assert!(
        max(&cut[1..4]) > 2.0 * max(&cut[4..]),
        "without {a:?}, with {b:?}"
    );
}

#[test]
fn a_step_higher_than_the_leg_reaches_is_a_typed_error() {
    let settings = NmpcSettings::default();
    let seq = FootstepSequence::straight(4, 0.2, 0.2, &[0.0, 0.0, 0.8], 8);
    let s0 = initial_state(&seq, &settings);
    let err = walk(&settings, &seq, &s0, seq.samples(), 0.005, Solve::RealTime).unwrap_err();
    assert!(matches!(err, NmpcError::ComTooLow { .. }), "{err:?}");
    // A plant period that does not divide the sampling period is refused by name.
    let err = walk(&settings, &seq, &s0, 4, 0.03, Solve::RealTime).unwrap_err();
    assert!(matches!(
        err,
        NmpcError::InvalidSetting {
            key: "plant_dt_s",
            ..
        }
    ));
}
