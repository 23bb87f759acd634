//! App. C's claim on our robot: the planned CoP minus the CoP the multi-body HRP-2 realizes
//! (RMS and max, x and y, mm) against the walking speed, 0.1 to 0.6 m/s, for the point-mass
//! LMPC and the three-mass LMPC (the robot file's masses, by default the URDF's; with
//! `--identified FILE`, also the masses of a `walkgen identify` snippet). Each walk is the
//! controller's own plan followed open loop (`walkgen::sim::open_loop`): no daemon, so no
//! command limit; the speed stepped in, or with `--ramped` ramped as the daemon ramps it. With
//! `--reachability` every model also keeps the CoM in the robot file's reachability
//! polyhedra (`[constraints] com_reachability`, thesis 3.8-3.9). A reference the legs cannot
//! realize is counted and left out, with the two ticks whose differences span it.
//!
//! `cargo run --release --example cop_error_vs_speed [-- --robot FILE] [--identified FILE]
//! [--ramped] [--reachability] [--plot DIR]` (prints Markdown tables; with `--plot`, and the
//! `plots` feature, also `DIR/cop_error.svg` and `.png`: the RMS against the speed, solid the
//! robot file's robot, dashed the raised one).

use std::error::Error;
use std::path::PathBuf;

use walkgen::multibody::MultiBody;
use walkgen::robot::{ModelKind, RobotFile};
use walkgen::sim::open_loop::{
    OpenLoopCopGap, OpenLoopWalk, RAISED_COM_HEIGHT_M, RAISED_STEP_M, STAND_S, STOP_S, WALK_S,
    open_loop_cop_gap, raised_limits,
};

const SPEEDS_M_S: [f64; 11] = [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6];

fn main() -> Result<(), Box<dyn Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut robot_path = root.join("robots/hrp2.toml");
    let mut identified: Option<PathBuf> = None;
    let mut plot: Option<PathBuf> = None;
    let mut walk = Walk::default();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--robot" => robot_path = args.next().ok_or("--robot FILE")?.into(),
            "--identified" => identified = Some(args.next().ok_or("--identified FILE")?.into()),
            "--plot" => plot = Some(args.next().ok_or("--plot DIR")?.into()),
            "--ramped" => walk.ramped = true,
            "--reachability" => walk.reachability = true,
            other => return Err(format!("unknown argument `{other}`").into()),
        }
    }
    let mut file = RobotFile::read(&robot_path)?;
    file.constraints.com_reachability = walk.reachability;
    let model = MultiBody::load(
        &file.urdf_path(),
        Some([&file.left_sole_link, &file.right_sole_link]),
    )?;
    let half_sitting = model.configuration(&file.half_sitting)?;
    let identified = match &identified {
        Some(path) => Some(identified_masses(path)?),
        None => None,
    };
    println!(
        "# planned minus realized CoP, mm: RMS x, RMS y (max x, max y) from the walk command on \
         (stand {STAND_S} s, walk {WALK_S} s, stop, stand {STOP_S} s; the speed {}{}); `soles` = the realized CoP's smallest margin to the real soles (N out = ticks outside); `u` = unrealizable ticks left out; then the speed the plan reaches (the last half of the walk)\n",
        if walk.ramped {
            "ramped as the daemon ramps it"
        } else {
            "stepped in and out"
        },
        if walk.reachability {
            "; every model with the CoM reachability polyhedra"
        } else {
            ""
        }
    );
    println!(
        "## {} as shipped (CoM {} m, steps up to {} m forward)\n",
        robot_path.display(),
        file.com_height_m,
        max_forward(&file)
    );
    let shipped = table(&file, identified, &model, &half_sitting, walk)?;
    let raised = raised_limits(&file);
    println!(
        "\n## limits raised (`walkgen::sim::open_loop::raised_limits`): CoM {RAISED_COM_HEIGHT_M} m, steps up to {RAISED_STEP_M} m forward\n"
    );
    let raised = table(&raised, identified, &model, &half_sitting, walk)?;
    if let Some(dir) = plot {
        write_plot(&dir, &shipped, &raised)?;
    }
    Ok(())
}

/// How each walk is asked for: the command-line flags.
#[derive(Debug, Clone, Copy, Default)]
struct Walk {
    /// `--ramped`: the speed ramped as the daemon ramps it, else stepped.
    ramped: bool,
    /// `--reachability`: every model with `[constraints] com_reachability`.
    reachability: bool,
}

/// Per model: its name and `(speed, RMS (x, y))`, NaN where the walk was not measured.
type Rms = Vec<(&'static str, Vec<(f64, [f64; 2])>)>;

#[cfg(feature = "plots")]
fn write_plot(dir: &std::path::Path, shipped: &Rms, raised: &Rms) -> Result<(), Box<dyn Error>> {
    use walkgen::sim::plot::{CopErrorSeries, write_cop_error_plot};
    let labels: Vec<Vec<String>> = [(shipped, "shipped"), (raised, "raised")]
        .iter()
        .map(|(rms, robot)| rms.iter().map(|(m, _)| format!("{m}, {robot}")).collect())
        .collect();
    let mut series = Vec::new();
    for (r, rms) in [shipped, raised].into_iter().enumerate() {
        for (i, (_, points)) in rms.iter().enumerate() {
            series.push(CopErrorSeries {
                label: &labels[r][i],
                points,
                colour: i,
                dashed: r == 1,
            });
        }
    }
    for path in write_cop_error_plot(dir, "HRP-2, open loop", &series)? {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(not(feature = "plots"))]
fn write_plot(_: &std::path::Path, _: &Rms, _: &Rms) -> Result<(), Box<dyn Error>> {
    Err("--plot needs the `plots` feature".into())
}

fn max_forward(file: &RobotFile) -> f64 {
    file.step_polygon
        .x_m
        .iter()
        .fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// The `[model]` masses of a `walkgen identify` snippet.
fn identified_masses(path: &PathBuf) -> Result<[Option<f64>; 3], Box<dyn Error>> {
    let text = std::fs::read_to_string(path)?;
    let table: toml::Table = text.parse()?;
    let m = table
        .get("model")
        .and_then(|m| m.as_table())
        .ok_or("no [model] table")?;
    let key = |k: &str| m.get(k).and_then(|v| v.as_float());
    Ok([
        key("waist_mass_kg"),
        key("leg_mass_kg"),
        key("leg_height_m"),
    ])
}

/// One table: a row per speed, a column per model; returns each model's RMS per speed (NaN
/// where the walk failed or had unrealizable references).
fn table(
    file: &RobotFile,
    identified: Option<[Option<f64>; 3]>,
    model: &MultiBody,
    half_sitting: &[f64],
    walk: Walk,
) -> Result<Rms, Box<dyn Error>> {
    let mut point_file = file.clone();
    point_file.model.kind = ModelKind::PointMass;
    let mut three_file = file.clone();
    three_file.model.kind = ModelKind::ThreeMass;
    let mut models = vec![
        ("point mass", point_file.resolve()?),
        ("three masses (robot file)", three_file.resolve()?),
    ];
    if let Some([waist, leg, height]) = identified {
        let mut f = three_file.clone();
        f.model.waist_mass_kg = waist;
        f.model.leg_mass_kg = leg;
        f.model.leg_height_m = height;
        models.push(("three masses (identified)", f.resolve()?));
    }
    let mut rms: Rms = models.iter().map(|(name, _)| (*name, Vec::new())).collect();
    print!("| speed |");
    for (name, _) in &models {
        print!(" {name} |");
    }
    println!();
    println!("|---|{}", "---|".repeat(models.len()));
    for vx in SPEEDS_M_S {
        print!("| {vx:.2} m/s |");
        for (i, (_, robot)) in models.iter().enumerate() {
            let asked = if walk.ramped {
                OpenLoopWalk::ramped(robot, vx)
            } else {
                OpenLoopWalk::stepped(vx)
            };
            let measured = match open_loop_cop_gap(robot, model, half_sitting, asked) {
                Ok(gap) => {
                    print!(" {} |", cell(&gap));
                    (gap.unrealizable_ticks == 0).then_some(gap.walking_rms_m)
                }
                Err(e) => {
                    print!(" QP failure at {} |", e.split(": QP").next().unwrap_or(&e));
                    None
                }
            };
            rms[i].1.push((vx, measured.unwrap_or([f64::NAN; 2])));
        }
        println!();
    }
    Ok(rms)
}

fn cell(gap: &OpenLoopCopGap) -> String {
    let mm = |v: f64| 1e3 * v;
    let mut s = format!(
        "{:.1}, {:.1} ({:.1}, {:.1})",
        mm(gap.walking_rms_m[0]),
        mm(gap.walking_rms_m[1]),
        mm(gap.walking_max_m[0]),
        mm(gap.walking_max_m[1])
    );
    s += &format!(
        "; soles {:+.1}{}",
        mm(gap.min_sole_margin_m),
        if gap.outside_soles_ticks > 0 {
            format!(" ({} out)", gap.outside_soles_ticks)
        } else {
            String::new()
        }
    );
    if gap.unrealizable_ticks > 0 {
        s += &format!(" u {}", gap.unrealizable_ticks);
    }
    s += &format!("; {:.2} m/s", gap.walking_speed_m_s);
    s
}
