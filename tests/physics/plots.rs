#![cfg(feature = "plots")]
//! The figures of a synthetic walk are written as SVG and PNG; empty inputs are errors.

use std::path::{Path, PathBuf};

use walkgen::geometry::{Pose2, Vec2, rotate};
use walkgen::robot::{Foot, SoleGeometry};
use walkgen::sim::plot::{PlotError, PlotInput, write_plots};
use walkgen::sim::record::{FootPose, FootstepRecord, HorizonMean, SupportLabel, TrajectoryRow};

const DT: f64 = 0.005;
const START_DS: f64 = 0.4;
const SS: f64 = 0.7;
const DS: f64 = 0.1;
const STRIDE: f64 = 0.2;
const HALF_WIDTH: f64 = 0.095;
const YAW_PER_STEP: f64 = 0.08;
const STEPS: usize = 7;

fn sole() -> SoleGeometry {
    SoleGeometry {
        length_m: 0.23,
        width_m: 0.14,
        center_offset_m: Vec2::new(0.015, 0.005),
        ankle_height_m: 0.105,
    }
}

/// Foot placements along a slowly turning path: the two initial feet, then alternating
/// steps starting with the right foot.
fn footsteps() -> Vec<FootstepRecord> {
    let mut steps = Vec::new();
    for (index, foot) in [Foot::Left, Foot::Right].into_iter().enumerate() {
        steps.push(placement(index, foot, 0.0, Vec2::zeros(), 0.0));
    }
    let mut centre = Vec2::zeros();
    for k in 1..=STEPS {
        let yaw = YAW_PER_STEP * k as f64;
        centre += rotate(Vec2::new(STRIDE, 0.0), yaw);
        let foot = if k % 2 == 1 { Foot::Right } else { Foot::Left };
        let t = START_DS + k as f64 * (SS + DS) - DS;
        steps.push(placement(k + 1, foot, t, centre, yaw));
    }
    steps
}

fn placement(index: usize, foot: Foot, t: f64, centre: Vec2, yaw: f64) -> FootstepRecord {
    let p = centre + rotate(Vec2::new(0.0, foot.side_sign() * HALF_WIDTH), yaw);
    FootstepRecord {
        index,
        foot,
        t_touchdown_s: t,
        x_m: p.x,
        y_m: p.y,
        yaw_rad: yaw,
    }
}

/// Latest placement of `foot` touched down at or before `t`, and the next one if swinging.
fn foot_state(steps: &[FootstepRecord], foot: Foot, t: f64) -> (FootPose, bool) {
    let mine: Vec<&FootstepRecord> = steps.iter().filter(|s| s.foot == foot).collect();
    let last = mine.iter().rposition(|s| s.t_touchdown_s <= t).unwrap_or(0);
    let pose = |s: &FootstepRecord, z: f64| FootPose {
        x_m: s.x_m,
        y_m: s.y_m,
        z_m: z,
        yaw_rad: s.yaw_rad,
    };
    match mine.get(last + 1) {
        Some(next) if t > next.t_touchdown_s - SS => {
            let a = ((t - (next.t_touchdown_s - SS)) / SS).clamp(0.0, 1.0);
            let prev = mine[last];
            let lerp = |p: f64, q: f64| p + a * (q - p);
            let swing = FootPose {
                x_m: lerp(prev.x_m, next.x_m),
                y_m: lerp(prev.y_m, next.y_m),
                z_m: 0.05 * (std::f64::consts::PI * a).sin(),
                yaw_rad: lerp(prev.yaw_rad, next.yaw_rad),
            };
            (swing, true)
        }
        _ => (pose(mine[last], 0.0), false),
    }
}

fn sole_centre(foot: Foot, p: &FootPose) -> Vec2 {
    Pose2::new(p.x_m, p.y_m, p.yaw_rad).to_world(sole().center(foot))
}

/// Rows of the walk: the CoP moves quickly to the support sole centre (midpoint in double
/// support); the CoM advances along the walking path at the commanded speed and sways
/// sinusoidally towards the support foot.
fn rows(steps: &[FootstepRecord]) -> Vec<TrajectoryRow> {
    let walk_end = START_DS + (STEPS as f64) * (SS + DS);
    let n = ((walk_end + 0.6) / DT).round() as usize;
    let mut out: Vec<TrajectoryRow> = Vec::with_capacity(n);
    let (mut centre, mut heading, mut cop) = (Vec2::zeros(), 0.0, Vec2::zeros());
    let mut previous_com = Vec2::zeros();
    for i in 0..n {
        let t = i as f64 * DT;
        let (left, left_swing) = foot_state(steps, Foot::Left, t);
        let (right, right_swing) = foot_state(steps, Foot::Right, t);
        let (support, target) = match (left_swing, right_swing) {
            (true, _) => (SupportLabel::Right, sole_centre(Foot::Right, &right)),
            (_, true) => (SupportLabel::Left, sole_centre(Foot::Left, &left)),
            _ => (
                SupportLabel::Double,
                0.5 * (sole_centre(Foot::Left, &left) + sole_centre(Foot::Right, &right)),
            ),
        };
        cop += (target - cop) * (DT / 0.03);
        let walking = t > START_DS && t < walk_end;
        let v_cmd = if walking { STRIDE / (SS + DS) } else { 0.0 };
        let w_cmd = if walking {
            YAW_PER_STEP / (SS + DS)
        } else {
            0.0
        };
        centre += rotate(Vec2::new(v_cmd * DT, 0.0), heading);
        heading += w_cmd * DT;
        let phase = std::f64::consts::PI * (t - START_DS) / (SS + DS);
        let sway = if walking { 0.04 * phase.sin() } else { 0.0 };
        let com = centre + rotate(Vec2::new(0.0, sway), heading);
        let vel = if i == 0 {
            Vec2::zeros()
        } else {
            (com - previous_com) / DT
        };
        previous_com = com;
        let mut row = TrajectoryRow {
            t_s: t,
            com_m: [com.x, com.y, 0.814],
            com_vel_m_s: [vel.x, vel.y, 0.0],
            com_acc_m_s2: [0.0, 0.0, 0.0],
            cop_m: [cop.x, cop.y],
            left,
            right,
            trunk_yaw_rad: heading,
            support,
            command: [v_cmd, 0.0, w_cmd],
            solve_us: None,
        };
        if i == n / 3 {
            // A glitch: NaN values are skipped, not drawn and not a panic.
            row.com_m[1] = f64::NAN;
            row.cop_m[0] = f64::NAN;
            row.com_vel_m_s[0] = f64::NAN;
        }
        out.push(row);
    }
    out
}

/// Mean CoM velocity over a 1.6 s horizon, every 0.1 s.
fn horizon_means(rows: &[TrajectoryRow]) -> Vec<HorizonMean> {
    let per_replan = (0.1 / DT).round() as usize;
    let horizon = (1.6 / DT).round() as usize;
    (0..rows.len())
        .step_by(per_replan)
        .map(|i| {
            let window = &rows[i..(i + horizon).min(rows.len())];
            let mean = |k: usize| {
                let finite: Vec<f64> = window
                    .iter()
                    .map(|r| r.com_vel_m_s[k])
                    .filter(|v| v.is_finite())
                    .collect();
                finite.iter().sum::<f64>() / finite.len().max(1) as f64
            };
            HorizonMean {
                t_s: rows[i].t_s,
                vel_m_s: [mean(0), mean(1)],
            }
        })
        .collect()
}

fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn synthetic_walk_writes_six_readable_files() {
    let steps = footsteps();
    let rows = rows(&steps);
    let means = horizon_means(&rows);
    let input = PlotInput {
        rows: &rows,
        footsteps: &steps,
        planned: &[],
        horizon_means: &means,
        sole: sole(),
        title: "synthetic walk",
    };
    let dir = out_dir("plots_synthetic");
    let written = write_plots(&dir, &input).expect("plots are written");

    let names: Vec<String> = written
        .iter()
        .filter_map(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect();
    let expected = [
        "top_view.svg",
        "top_view.png",
        "speed.svg",
        "speed.png",
        "cop.svg",
        "cop.png",
    ];
    assert_eq!(names, expected);
    for path in &written {
        assert!(path.starts_with(&dir));
        let bytes = std::fs::read(path).expect("written file is readable");
        assert!(!bytes.is_empty(), "{} is empty", path.display());
        match path.extension().and_then(|e| e.to_str()) {
            Some("png") => assert!(
                bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
                "{} lacks the PNG signature",
                path.display()
            ),
            Some("svg") => assert!(
                String::from_utf8_lossy(&bytes).contains("<svg"),
                "{} lacks <svg",
                path.display()
            ),
            other => panic!("unexpected extension {other:?}"),
        }
    }
}

#[test]
fn a_series_without_data_has_no_legend_entry() {
    // The demo records no horizon means: its speed figure must not list "mean over horizon".
    let steps = footsteps();
    let rows = rows(&steps);
    let means = horizon_means(&rows);
    for (name, means, listed) in [("with", &means[..], true), ("without", &[][..], false)] {
        let input = PlotInput {
            rows: &rows,
            footsteps: &steps,
            planned: &[],
            horizon_means: means,
            sole: sole(),
            title: "synthetic walk",
        };
        let dir = out_dir(&format!("plots_legend_{name}"));
        write_plots(&dir, &input).expect("plots are written");
        let svg = std::fs::read_to_string(dir.join("speed.svg")).unwrap();
        assert!(svg.contains("CoM velocity"), "{name}: no CoM legend");
        assert_eq!(
            svg.contains("mean over horizon"),
            listed,
            "{name} horizon means"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn empty_input_is_an_error_naming_the_figure_and_writes_nothing() {
    let dir = out_dir("plots_empty");
    let input = PlotInput {
        rows: &[],
        footsteps: &[],
        planned: &[],
        horizon_means: &[],
        sole: sole(),
        title: "empty",
    };
    let err = write_plots(&dir, &input).expect_err("nothing to plot");
    assert!(
        matches!(err, PlotError::NoData { figure: "top_view" }),
        "{err}"
    );
    assert!(err.to_string().contains("top_view"));
    assert!(!dir.exists());

    let steps = footsteps();
    let input = PlotInput {
        footsteps: &steps,
        planned: &[],
        ..input
    };
    let err = write_plots(&dir, &input).expect_err("no rows");
    assert!(
        matches!(err, PlotError::NoData { figure: "speed" }),
        "{err}"
    );
}

#[test]
fn all_nan_rows_are_an_error_not_a_panic() {
    let steps = footsteps();
    let mut rows = rows(&steps);
    for row in &mut rows {
        row.com_vel_m_s = [f64::NAN; 3];
        row.command = [f64::NAN; 3];
    }
    let input = PlotInput {
        rows: &rows,
        footsteps: &steps,
        planned: &[],
        horizon_means: &[],
        sole: sole(),
        title: "",
    };
    let err = write_plots(&out_dir("plots_nan"), &input).expect_err("no finite speed");
    assert!(
        matches!(err, PlotError::NoData { figure: "speed" }),
        "{err}"
    );
}

#[test]
fn a_single_row_without_footsteps_still_plots() {
    let steps = footsteps();
    let rows = rows(&steps);
    let input = PlotInput {
        rows: &rows[..1],
        footsteps: &[],
        planned: &[],
        horizon_means: &[],
        sole: sole(),
        title: "one row",
    };
    let written = write_plots(&out_dir("plots_single"), &input).expect("one row is enough");
    assert_eq!(written.len(), 6);
}

#[test]
fn a_varying_com_height_adds_the_vertical_figure() {
    let steps = footsteps();
    let mut rows = rows(&steps);
    let means = horizon_means(&rows);
    // A height oscillating once per step (0.8 s), 0.80 to 0.85 m.
    for row in &mut rows {
        let phase = 2.0 * std::f64::consts::PI * row.t_s / 0.8;
        row.com_m[2] = 0.825 - 0.025 * phase.cos();
        row.com_vel_m_s[2] = 0.025 * 2.0 * std::f64::consts::PI / 0.8 * phase.sin();
    }
    let input = PlotInput {
        rows: &rows,
        footsteps: &steps,
        planned: &[],
        horizon_means: &means,
        sole: sole(),
        title: "vertical",
    };
    let dir = out_dir("plots_vertical");
    let written = write_plots(&dir, &input).expect("plots are written");
    let names: Vec<String> = written
        .iter()
        .filter_map(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect();
    assert_eq!(&names[6..], ["vertical.svg", "vertical.png"]);
    let svg = std::fs::read_to_string(dir.join("vertical.svg")).unwrap();
    assert!(svg.contains("CoM height"), "the legend names the height");
    assert!(std::fs::metadata(dir.join("vertical.png")).unwrap().len() > 1000);
}

#[test]
fn planned_footholds_are_drawn_dashed_in_the_top_view_when_a_plan_was_taken() {
    use walkgen::sim::record::{PlanSource, PlannedFootholdRecord};
    let steps = footsteps();
    let rows = rows(&steps);
    let means = horizon_means(&rows);
    // Each placement after the initial feet planned 2 cm off where it landed.
    let planned: Vec<PlannedFootholdRecord> = steps[2..]
        .iter()
        .map(|f| PlannedFootholdRecord {
            t_taken_s: 0.0,
            t_dropped_s: None,
            source: PlanSource::Plan(0),
            step: (f.index - 1) as u64,
            foot: f.foot,
            x_m: f.x_m + 0.02,
            y_m: f.y_m,
            yaw_rad: f.yaw_rad,
        })
        .collect();
    for (name, planned, listed) in [("with", &planned[..], true), ("without", &[][..], false)] {
        let input = PlotInput {
            rows: &rows,
            footsteps: &steps,
            planned,
            horizon_means: &means,
            sole: sole(),
            title: "synthetic walk",
        };
        let dir = out_dir(&format!("plots_planned_{name}"));
        write_plots(&dir, &input).expect("plots are written");
        let svg = std::fs::read_to_string(dir.join("top_view.svg")).unwrap();
        assert_eq!(svg.contains("planned footholds"), listed, "{name}: legend");
        // The dashed outlines are in the reference blue.
        assert_eq!(svg.contains("#1E3CDC"), listed, "{name}: blue outlines");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn the_cop_error_figure_is_written_and_refuses_no_data() {
    use walkgen::sim::plot::{CopErrorSeries, write_cop_error_plot};
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plots_cop_error");
    let _ = std::fs::remove_dir_all(&dir);
    let point = [
        (0.1, [0.005, 0.003]),
        (0.2, [0.009, 0.003]),
        (0.3, [f64::NAN; 2]),
    ];
    let three = [
        (0.1, [0.003, 0.001]),
        (0.2, [0.004, 0.001]),
        (0.3, [0.006, 0.001]),
    ];
    let series = [
        CopErrorSeries {
            label: "point mass",
            points: &point,
            colour: 0,
            dashed: false,
        },
        CopErrorSeries {
            label: "three masses",
            points: &three,
            colour: 1,
            dashed: true,
        },
    ];
    let written = write_cop_error_plot(&dir, "test", &series).expect("writes");
    for path in &written {
        assert!(
            std::fs::metadata(path).expect("exists").len() > 1000,
            "{path:?}"
        );
    }
    assert!(written[0].ends_with("cop_error.svg") && written[1].ends_with("cop_error.png"));
    let nothing = [CopErrorSeries {
        label: "none",
        points: &[(0.1, [f64::NAN; 2])],
        colour: 0,
        dashed: false,
    }];
    assert!(matches!(
        write_cop_error_plot(&dir.join("none"), "test", &nothing),
        Err(PlotError::NoData {
            figure: "cop_error"
        })
    ));
    assert!(!dir.join("none").exists());
}
