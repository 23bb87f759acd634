//! `walkgen identify`: the scenario on the multi-body plant (`--plant multibody`), its
//! identification samples collected tick by tick ([`TrackedRun::cop_samples`]), the three
//! masses fitted by least squares ([`crate::identify`], thesis (3.29)-(3.32)), and the CoP
//! error of the point mass and of the three masses before and after. The least squares and
//! the error figures are the core's; this is the run around them and its report.

use std::path::{Path, PathBuf};

use crate::fake_robot::{PlantBody, WholeBody};
use crate::identify::{CopError, Identification, IdentifyError, identify, robot_file_snippet};
use crate::multibody::MultiBody;
use crate::robot::{Foot, ModelKind, RobotError, RobotFile};
use crate::three_mass::{CopModel, ThreeMass};

use super::tracked::TrackedRun;
use super::{Scenario, ScenarioError, TrackerSetup, run_tracked};

/// Why `walkgen identify` failed.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyRunError {
    /// The scenario file.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The robot file or its URDF.
    #[error(transparent)]
    Robot(Box<RobotError>),
    /// The scenario's tracker setup (its `[plant]` keys).
    #[error("{}: {message}", .scenario.display())]
    Setup {
        /// The scenario file.
        scenario: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The least-squares problem.
    #[error("{}: {source}", .scenario.display())]
    Identify {
        /// The scenario file.
        scenario: PathBuf,
        /// Why the masses could not be identified.
        source: IdentifyError,
    },
}

impl From<RobotError> for IdentifyRunError {
    fn from(e: RobotError) -> Self {
        IdentifyRunError::Robot(Box::new(e))
    }
}

/// What `walkgen identify` found.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyReport {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The robot file.
    pub robot: PathBuf,
    /// The robot's mass, kg.
    pub mass_kg: f64,
    /// Each leg's mass in the URDF, `[left, right]`: every link from the hip-yaw link to the
    /// sole, kg.
    pub urdf_leg_mass_kg: [f64; 2],
    /// The three masses of the robot file (derived from the URDF where it leaves them out).
    pub before: ThreeMass,
    /// The identified masses.
    pub identified: Identification,
    /// Footsteps of the run.
    pub steps: usize,
    /// References the multi-body robot could not realize (no sample).
    pub unrealizable_references: u64,
    /// When the plant fell, seconds (the samples stop there).
    pub fell_at_s: Option<f64>,
    /// The point mass's CoP error on the samples.
    pub point_mass: CopError,
    /// The three masses' CoP error with the robot file's masses.
    pub before_error: CopError,
    /// The three masses' CoP error with the identified masses.
    pub after_error: CopError,
}

/// Runs `scenario_path` on the multi-body plant (the robot file `robot_cli`, else the
/// scenario's) and identifies the three masses from its samples. The walk is planned with the
/// robot file's `[model]`; the robot file's three masses (`[model]`, or their URDF defaults)
/// are the "before" and give the leg height.
pub fn identify_scenario(
    scenario_path: &Path,
    robot_cli: Option<&Path>,
) -> Result<IdentifyReport, IdentifyRunError> {
    let scenario = Scenario::load(scenario_path)?;
    let robot_path = scenario.robot_path(scenario_path, robot_cli);
    let file = RobotFile::read(&robot_path)?;
    let robot = file.resolve()?;
    let before = robot_file_masses(&file)?;
    let mut setup =
        TrackerSetup::of(&scenario, &robot).map_err(|message| IdentifyRunError::Setup {
            scenario: scenario_path.to_path_buf(),
            message,
        })?;
    setup.plant.body = PlantBody::MultiBody;
    let whole_body = WholeBody::load(&robot_path, &robot)?;
    let mut solver = scenario.build_solver(&robot);
    let run = run_tracked(
        &scenario,
        &robot,
        &setup,
        Some(whole_body),
        solver.as_mut(),
        &mut |_, _| {},
    );
    let TrackedRun {
        cop_samples, sim, ..
    } = &run;
    let samples = cop_samples.as_deref().unwrap_or_default();
    let h = robot.com_height_m;
    let identified =
        identify(samples, robot.mass_kg, h, before.leg_height_m).map_err(|source| {
            IdentifyRunError::Identify {
                scenario: scenario_path.to_path_buf(),
                source,
            }
        })?;
    let model = MultiBody::load(
        &file.urdf_path(),
        Some([&file.left_sole_link, &file.right_sole_link]),
    )?;
    let leg_mass = |foot| {
        model.leg(foot).map_or(0.0, |leg| {
            let links = model.links();
            leg.link_indices
                .iter()
                .chain(std::iter::once(&leg.sole_link))
                .map(|&i| links[i].mass_kg)
                .sum()
        })
    };
    Ok(IdentifyReport {
        scenario: scenario_path.to_path_buf(),
        robot: robot_path,
        mass_kg: robot.mass_kg,
        urdf_leg_mass_kg: [leg_mass(Foot::Left), leg_mass(Foot::Right)],
        before,
        identified,
        steps: sim.footsteps.len(),
        unrealizable_references: run.plant.unrealizable_references,
        fell_at_s: sim.fell_at_s,
        point_mass: CopError::of(samples, &CopModel::PointMass, h),
        before_error: CopError::of(samples, &CopModel::ThreeMass(before), h),
        after_error: CopError::of(samples, &CopModel::ThreeMass(identified.model), h),
    })
}

/// The three masses the robot file gives (its `[model]` masses, or their URDF defaults),
/// whatever its `kind`.
fn robot_file_masses(file: &RobotFile) -> Result<ThreeMass, IdentifyRunError> {
    let mut file = file.clone();
    file.model.kind = ModelKind::ThreeMass;
    match file.resolve()?.model {
        CopModel::ThreeMass(m) => Ok(m),
        CopModel::PointMass => unreachable!("the kind was set to three-mass"),
    }
}

impl IdentifyReport {
    /// The robot-file snippet of the identified masses, with a comment naming the run
    /// (`identified.toml`, docs/formats.md).
    pub fn snippet(&self) -> String {
        format!(
            "# walkgen identify --scenario {}: the three-point-mass model's masses fitted to the\n\
             # realized CoP of the multi-body robot (thesis (3.29)-(3.32)), {} samples.\n\
             # CoP error RMS (x, y): {:.2}, {:.2} mm with these masses, {:.2}, {:.2} mm with the\n\
             # robot file's, {:.2}, {:.2} mm with the point mass.\n{}",
            self.scenario.display(),
            self.identified.samples,
            1e3 * self.after_error.rms_m[0],
            1e3 * self.after_error.rms_m[1],
            1e3 * self.before_error.rms_m[0],
            1e3 * self.before_error.rms_m[1],
            1e3 * self.point_mass.rms_m[0],
            1e3 * self.point_mass.rms_m[1],
            robot_file_snippet(&self.identified.model)
        )
    }

    /// The report as `walkgen identify` prints it: the run, the masses and the CoP errors.
    pub fn text(&self) -> String {
        let mut out = format!(
            "walkgen identify: {} on {} (multi-body plant)\n\
             samples: {} ticks ({} steps, {} unrealizable references{})\n\n",
            self.scenario.display(),
            self.robot.display(),
            self.identified.samples,
            self.steps,
            self.unrealizable_references,
            self.fell_at_s
                .map(|t| format!(", fell at {t:.3} s"))
                .unwrap_or_default()
        );
        let [left, right] = self.urdf_leg_mass_kg;
        out += &format!(
            "masses, kg (robot {:.3} kg)        waist    each leg   leg height m\n\
             URDF leg links (hip to sole)                {:.3} / {:.3}\n",
            self.mass_kg, left, right
        );
        for (label, m) in [
            ("three masses, robot file / URDF", &self.before),
            ("three masses, identified", &self.identified.model),
        ] {
            out += &format!(
                "{label:<34}{:>7.3}   {:>7.3}    {:.3}\n",
                m.waist_mass_kg, m.leg_mass_kg, m.leg_height_m
            );
        }
        out += &format!(
            "(alpha = (h_w - h)/g = {:.6} s^2)\n\n\
             CoP error, realized - model, mm     RMS x    RMS y    max x    max y\n",
            self.identified.alpha_s2
        );
        for (label, e) in [
            ("point mass", &self.point_mass),
            ("three masses, before (robot file)", &self.before_error),
            ("three masses, after (identified)", &self.after_error),
        ] {
            out += &format!(
                "{label:<34}{:>7.2}  {:>7.2}  {:>7.2}  {:>7.2}\n",
                1e3 * e.rms_m[0],
                1e3 * e.rms_m[1],
                1e3 * e.max_m[0],
                1e3 * e.max_m[1]
            );
        }
        out
    }
}
