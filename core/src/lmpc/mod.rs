//! The walking LMPC of chapter 2: from the CoM state, the previewed supports
//! ([`crate::gait`]) and orientations ([`crate::orientation`]) it assembles the QP
//! (2.52)-(2.63) over `u = [jerk_x (N), P_x (m), jerk_y (N), P_y (m)]` (2.53), where `P` are the
//! free future footsteps (2.15), and decodes the solution into a [`LmpcPlan`].
//!
//! Supports are resolved into [`Region`]s: a convex polygon given in the frame of an anchor
//! foot whose position is either known or a QP variable, so every CoP row (2.61) and footstep
//! row (2.62) stays linear. `assemble.rs` writes the cost and the rows.
//!
//! A replan allocates nothing: [`LmpcQp`] holds the QP, the solution and every intermediate,
//! sized once from [`qp_size_bounds`], and each [`Lmpc::build`] rewrites them in place.

mod assemble;
mod blends;
mod legs;
mod toes;

use nalgebra::{DMatrix, DVector};

use crate::gait::{Anchor, GaitPreview, SampleSupport};
use crate::geometry::{ConvexPolygon, Pose2, Vec2, rotate};
use crate::model::{AxisState, LipmPreview};
use crate::qp::{QpError, QpProblem, QpSolver, SolveReport};
use crate::robot::{CostWeights, Foot, Robot, SoleGeometry};
use crate::support::SupportPolygon;

/// The parts of the robot description the QP needs, prepared once.
#[derive(Debug, Clone, PartialEq)]
pub struct Lmpc {
    sole: SoleGeometry,
    /// The sole of each foot (left, right) shrunk by the CoP margin, in its foot frame.
    soles: [ConvexPolygon; 2],
    /// The double support after the aligned final step beside each foot (left, right): the
    /// hull of both shrunk soles in that foot's frame, and its CoP reference point (2.49).
    aligned: [(ConvexPolygon, Vec2); 2],
    step_polygon_left: ConvexPolygon,
    step_polygon_right: ConvexPolygon,
    /// Lateral distance of the final aligned step from the foot it lands beside, metres.
    stop_feet_distance_m: f64,
    swing_speed_max_m_s: Option<f64>,
    terminal_capture_point: bool,
    com_height_m: f64,
    /// The height whose `h/g` multiplies the CoM acceleration in the CoP: the CoM height
    /// (2.39), or the waist height of the three-mass model ([`crate::three_mass`]).
    cop_height_m: f64,
    /// The three-mass model's `κ`, s² (the CoP moves by `κ` times the sum of the foot
    /// accelerations); `None` for the point mass.
    leg_coefficient_s2: Option<f64>,
    control_period_s: f64,
    step_period_s: f64,
    /// The CoM reachability polyhedra of the left and right soles ((3.8)-(3.9)), when on.
    com_reachability: Option<[Vec<ReachabilityFace>; 2]>,
    /// The toes ((3.12)-(3.13), [`toes`]), with the polyhedra, when the robot has them.
    toes: Option<toes::LmpcToes>,
}

/// One face of a CoM reachability polyhedron, split for the rows: `normal_xy . (c - p) <=
/// offset_m - normal_z h` in the sole frame, with `h` the CoM height above the sole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ReachabilityFace {
    normal_xy: Vec2,
    normal_z: f64,
    offset_m: f64,
}

/// The swing foot in the air, for the maximum-speed constraint (2.25).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingInAir {
    /// Its horizontal position now, metres.
    pub position_m: Vec2,
    /// Its horizontal velocity now, m/s (the three-mass model's swing polynomial starts from
    /// it, (3.41)).
    pub velocity_m_s: Vec2,
    /// Its horizontal acceleration now, m/s² ((3.40)).
    pub acceleration_m_s2: Vec2,
    /// Time left to touchdown, seconds.
    pub time_to_land_s: f64,
}

/// Everything one replan depends on.
#[derive(Debug, Clone)]
pub struct LmpcInput<'a> {
    /// Prediction matrices of this horizon.
    pub model: &'a LipmPreview,
    /// CoM state along x.
    pub state_x: AxisState,
    /// CoM state along y.
    pub state_y: AxisState,
    /// Previewed supports.
    pub gait: &'a GaitPreview,
    /// Absolute tick of each sample (N), which keys the CoP rows across replans.
    pub sample_ticks: &'a [u64],
    /// Current pose of the left foot (its lift-off pose when in the air).
    pub left: Pose2,
    /// Current pose of the right foot.
    pub right: Pose2,
    /// Yaw of each previewed step (same length as `gait.steps`).
    pub step_yaws_rad: &'a [f64],
    /// Positions of steps that are not optimized (frozen before touchdown), by step index.
    pub frozen_steps: &'a [Option<Vec2>],
    /// Reference CoM velocity at each sample, world frame.
    pub velocity_ref: &'a [Vec2],
    /// Cost weights.
    pub weights: CostWeights,
    /// The foot in the air, when the first step is already swinging.
    pub swing: Option<SwingInAir>,
    /// Where the feet stand after the final step of a stop when a footstep plan places that
    /// step (left, right; world frame): the double support after it is the hull of both
    /// soles there ([`RegionShape::PlannedStance`]) instead of the aligned one. `None` under
    /// a velocity command.
    pub final_stance: Option<[Pose2; 2]>,
    /// The vertical state of the CoM at the last sample under a height profile (chapter 3,
    /// [`crate::vertical`]), for the terminal capture point; `None` under chapter 2's constant
    /// height. The CoP rows take their ratios from `model` ([`LipmPreview::set_cop_ratios`]).
    pub terminal_com_z: Option<crate::vertical::VerticalState>,
    /// The CoM height `c^z` of the height profile at each sample (N; chapter 3, (3.16)), for
    /// the reachability rows (3.8)-(3.9); empty under chapter 2's constant height
    /// (`com_height_m` at every sample).
    pub sample_com_heights_m: &'a [f64],
}

/// Upper bounds on the size of the QPs of `robot` with a horizon of `horizon_samples`:
/// `(variables, rows)`. The steps previewed are at most one per step period of the horizon
/// plus one; each sample has at most 8 CoP edges (the hull of two rectangles), each step as
/// many rows as its kinematic polygon has edges, each change of support (at most one per step
/// plus a start and a stop) two control points in blends of two regions of up to 8 edges (16
/// edges each), and the optional constraints 8 rows each; with the three-mass model, two
/// control points of up to 8 edges in each interval.
pub fn qp_size_bounds(robot: &Robot, horizon_samples: usize) -> (usize, usize) {
    let steps = max_previewed_steps(robot, horizon_samples);
    let step_edges = robot.step_polygon(Foot::Left).half_planes().count();
    let variables = 2 * (horizon_samples + steps);
    let mut rows = 8 * horizon_samples + steps * step_edges + 32 * (steps + 2) + 16;
    if robot.model != crate::three_mass::CopModel::PointMass {
        // The three-mass model's control points of every interval in which a foot swings.
        rows += 16 * horizon_samples;
    }
    if let Some(sides) = &robot.com_reachability {
        // A lift-off and a touchdown per step, each with every face of the polyhedron.
        let faces = sides.iter().map(|p| p.faces.len()).max().unwrap_or(0);
        rows += 2 * steps * faces;
    }
    (variables, rows)
}

/// Upper bound on the footsteps a gait preview of `horizon_samples` holds: one per step period
/// of the horizon, plus one.
pub fn max_previewed_steps(robot: &Robot, horizon_samples: usize) -> usize {
    let horizon_s = horizon_samples as f64 * robot.timing.sample_period_s;
    let step_s = robot.timing.single_support_s + robot.timing.double_support_s;
    (horizon_s / step_s).ceil() as usize + 1
}

/// Position of an anchor foot: `P[var] + offset` (world frame) and its yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResolvedAnchor {
    /// Index of the footstep variable (0-based among the variable steps), if any.
    pub var: Option<usize>,
    /// Constant part of the position, world frame.
    pub offset_m: Vec2,
    /// Yaw of the anchor foot.
    pub yaw_rad: f64,
}

/// Which polygon a [`Region`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RegionShape {
    /// The shrunk sole of this foot (single support).
    Sole(Foot),
    /// Both soles after the aligned final step beside this foot (double support, anchor frame).
    Aligned(Foot),
    /// Both soles on the ground now (standing double support, world frame).
    Standing,
    /// Both soles where a footstep plan ends (the double support after its final step,
    /// world frame).
    PlannedStance,
    /// The toe of this foot, ahead of its toe joint: the last sample of a support before the
    /// foot lifts off from its toe (3.12), `lmpc::toes`.
    Toe(Foot),
}

impl RegionShape {
    /// True for a double support in which the robot stands (both feet down, no step planned).
    pub fn standing(self) -> bool {
        !matches!(self, Self::Sole(_) | Self::Toe(_))
    }
}

/// A convex region for the CoP (or a footstep), in the frame of an anchor foot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// The anchor.
    pub anchor: ResolvedAnchor,
    /// The polygon, in the anchor frame.
    pub shape: RegionShape,
    /// The CoP reference point in the anchor frame (2.49).
    pub reference_local_m: Vec2,
}

/// A QP ready for a solver, with what is needed to read its solution. It is also the storage
/// of every replan: [`Lmpc::build`] rewrites it in place, allocating nothing within the sizes
/// it was made for.
#[derive(Debug, Clone)]
pub struct LmpcQp {
    /// The problem.
    pub problem: QpProblem,
    /// Number of jerk samples N.
    pub horizon: usize,
    /// Number of footstep variables m per axis.
    pub step_vars: usize,
    /// Where each previewed step is.
    pub step_anchors: Vec<ResolvedAnchor>,
    /// The CoP region of each sample.
    pub regions: Vec<Region>,
    /// The support region at the replan, where the first interval starts.
    pub region_now: Region,
    /// The polygons of the world-frame shapes in this QP.
    world: WorldShapes,
    /// The solution of the last [`LmpcQp::solve`].
    solution: DVector<f64>,
    /// Intermediates of the cost.
    cost: assemble::CostScratch,
    /// Intermediates of the CoP rows between supports.
    transfer: assemble::TransferScratch,
    /// The leg-mass terms of the three-mass CoP (empty for the point mass).
    legs: legs::LegScratch,
}

/// A decoded plan.
#[derive(Debug, Clone, PartialEq)]
pub struct LmpcPlan {
    /// Jerks along x, one per interval, m/s^3.
    pub jerk_x: DVector<f64>,
    /// Jerks along y.
    pub jerk_y: DVector<f64>,
    /// Pose of each previewed step.
    pub steps: Vec<Pose2>,
}

impl LmpcPlan {
    /// A zero plan over `horizon` intervals with room for `steps` steps.
    pub fn with_capacity(horizon: usize, steps: usize) -> Self {
        Self {
            jerk_x: DVector::zeros(horizon),
            jerk_y: DVector::zeros(horizon),
            steps: Vec::with_capacity(steps),
        }
    }
}

impl LmpcQp {
    /// Storage for the QPs of `lmpc` over `horizon_samples` samples, at most `variables` and
    /// `rows` in size (see [`qp_size_bounds`]) with at most `steps` previewed steps (see
    /// [`max_previewed_steps`]).
    pub fn with_capacity(
        lmpc: &Lmpc,
        horizon_samples: usize,
        (variables, rows): (usize, usize),
        steps: usize,
    ) -> Self {
        let empty = |len: usize| DVector::from_vec(Vec::with_capacity(len));
        Self {
            problem: QpProblem {
                hessian: DMatrix::from_vec(0, 0, Vec::with_capacity(variables * variables)),
                gradient: empty(variables),
                constraint_rows: DMatrix::from_vec(0, 0, Vec::with_capacity(variables * rows)),
                upper: empty(rows),
                row_keys: Vec::with_capacity(rows),
            },
            horizon: horizon_samples,
            step_vars: 0,
            step_anchors: Vec::with_capacity(steps),
            regions: Vec::with_capacity(horizon_samples),
            region_now: Region {
                anchor: ResolvedAnchor {
                    var: None,
                    offset_m: Vec2::zeros(),
                    yaw_rad: 0.0,
                },
                shape: RegionShape::Standing,
                reference_local_m: Vec2::zeros(),
            },
            world: WorldShapes {
                standing: SupportPolygon::new(lmpc.soles.clone()),
                planned_stance: SupportPolygon::new(lmpc.soles.clone()),
            },
            solution: empty(variables),
            cost: assemble::CostScratch::new(horizon_samples),
            transfer: assemble::TransferScratch::new(horizon_samples),
            legs: legs::LegScratch::new(horizon_samples),
        }
    }

    /// Solves the problem with `solver` into the solution storage (sized here, so that the
    /// solver has no vector to resize).
    pub fn solve(&mut self, solver: &mut dyn QpSolver) -> Result<SolveReport, QpError> {
        assemble::zeroed_vector(&mut self.solution, self.problem.num_variables());
        solver.solve(&self.problem, &mut self.solution)
    }

    /// As [`Self::solve`], keeping the fast path's infeasible verdict
    /// ([`QpSolver::solve_or_infeasible`]): for a replan that has its remedy.
    pub fn solve_or_infeasible(
        &mut self,
        solver: &mut dyn QpSolver,
    ) -> Result<SolveReport, QpError> {
        assemble::zeroed_vector(&mut self.solution, self.problem.num_variables());
        solver.solve_or_infeasible(&self.problem, &mut self.solution)
    }

    /// The solution of the last [`Self::solve`].
    pub fn solution(&self) -> &DVector<f64> {
        &self.solution
    }
}

/// The world-frame polygons of one QP: the standing double support now
/// ([`RegionShape::Standing`]) and where a footstep plan ends ([`RegionShape::PlannedStance`]).
#[derive(Debug, Clone)]
struct WorldShapes {
    standing: SupportPolygon,
    planned_stance: SupportPolygon,
}

/// The polygon of `shape`, `world` holding those given in the world frame.
fn shape_polygon<'a>(
    lmpc: &'a Lmpc,
    world: &'a WorldShapes,
    shape: RegionShape,
) -> &'a ConvexPolygon {
    match shape {
        RegionShape::Sole(foot) => &lmpc.soles[foot.index()],
        RegionShape::Aligned(foot) => &lmpc.aligned[foot.index()].0,
        RegionShape::Standing => world.standing.polygon(),
        RegionShape::PlannedStance => world.planned_stance.polygon(),
        RegionShape::Toe(foot) => match &lmpc.toes {
            Some(toes) => &toes.regions[foot.index()],
            None => &lmpc.soles[foot.index()],
        },
    }
}

impl Lmpc {
    /// Prepares the geometry of `robot`.
    pub fn new(robot: &Robot) -> Self {
        let step_polygon_left = robot.step_polygon(Foot::Left);
        let stop_feet_distance_m = stop_distance(&step_polygon_left, robot.feet_distance_m);
        let (sole, margin) = (robot.sole, robot.cop_margin_m);
        let aligned = [Foot::Left, Foot::Right].map(|foot| {
            let other = foot.other();
            let partner = Pose2 {
                position_m: aligned_offset_local(stop_feet_distance_m, foot),
                yaw_rad: 0.0,
            };
            let mut pts = sole.polygon(foot, margin).vertices().to_vec();
            pts.extend(sole.polygon(other, margin).to_world(&partner).vertices());
            let polygon = ConvexPolygon::hull(&pts).unwrap_or_else(|| sole.polygon(foot, margin));
            let reference = 0.5 * (sole.center(foot) + partner.to_world(sole.center(other)));
            (polygon, reference)
        });
        Self {
            sole,
            soles: [
                sole.polygon(Foot::Left, margin),
                sole.polygon(Foot::Right, margin),
            ],
            aligned,
            step_polygon_right: robot.step_polygon(Foot::Right),
            step_polygon_left,
            stop_feet_distance_m,
            swing_speed_max_m_s: robot.constraints.swing_speed_max_m_s,
            terminal_capture_point: robot.constraints.terminal_capture_point,
            com_height_m: robot.com_height_m,
            cop_height_m: robot.model.cop_height_m(robot.com_height_m),
            leg_coefficient_s2: robot.model.leg_coefficient_s2(robot.com_height_m),
            control_period_s: robot.timing.control_period_s,
            step_period_s: robot.timing.single_support_s + robot.timing.double_support_s,
            com_reachability: robot.com_reachability.as_ref().map(|sides| {
                sides.clone().map(|p| {
                    p.faces
                        .iter()
                        .map(|f| ReachabilityFace {
                            normal_xy: Vec2::new(f.normal.x, f.normal.y),
                            normal_z: f.normal.z,
                            offset_m: f.offset_m,
                        })
                        .collect()
                })
            }),
            toes: robot
                .toes
                .filter(|_| robot.com_reachability.is_some())
                .map(|t| toes::LmpcToes::new(t, &robot.sole, margin)),
        }
    }

    /// The kinematic polygon for the next foot relative to a `support` foot (its frame).
    pub fn step_polygon(&self, support: Foot) -> &ConvexPolygon {
        match support {
            Foot::Left => &self.step_polygon_left,
            Foot::Right => &self.step_polygon_right,
        }
    }

    /// The lateral distance of the feet side by side after a stop, metres: the
    /// half-sitting distance moved into the step polygon.
    pub fn stop_feet_distance_m(&self) -> f64 {
        self.stop_feet_distance_m
    }

    /// The height whose `h/g` multiplies the CoM acceleration in the CoP rows: the CoM height
    /// for the point mass, the waist height `h_w` for the three masses, metres. The LIPM
    /// preview matrices given in [`LmpcInput::model`] must be built with it.
    pub fn cop_height_m(&self) -> f64 {
        self.cop_height_m
    }

    /// The polygon of `region` in `qp` (in its anchor's frame, or the world's for the
    /// standing shapes).
    pub fn region_polygon<'a>(&'a self, qp: &'a LmpcQp, region: &Region) -> &'a ConvexPolygon {
        shape_polygon(self, &qp.world, region.shape)
    }

    /// Where the final aligned step lands, in the frame of the foot `beside` it.
    pub fn aligned_offset_local(&self, beside: Foot) -> Vec2 {
        aligned_offset_local(self.stop_feet_distance_m, beside)
    }

    /// Assembles the QP of one replan into `qp`.
    pub fn build(&self, input: &LmpcInput, qp: &mut LmpcQp) {
        self.assemble(input, qp, true);
    }

    /// Assembles the QP of one replan into `qp` without the CoM reachability rows
    /// (3.8)-(3.9): the replan's fallback when they leave the QP no solution. They are hard
    /// state constraints, and a measured state beyond the plan (a push, the multi-body
    /// plant's CoP gap) can put the CoM where no CoP inside the soles keeps it within a leg's
    /// comfortable reach at the next lift-off; the polyhedra are conservative (the
    /// comfortable set, not the reachable one), so the plan without them for a replan is the
    /// lesser harm than the previous plan held.
    pub fn build_relaxed(&self, input: &LmpcInput, qp: &mut LmpcQp) {
        self.assemble(input, qp, false);
    }

    /// Whether this LMPC writes CoM reachability rows (`[constraints] com_reachability`).
    pub fn has_reachability(&self) -> bool {
        self.com_reachability.is_some()
    }

    /// [`Self::build`], with or without the reachability rows.
    fn assemble(&self, input: &LmpcInput, qp: &mut LmpcQp, reachability: bool) {
        self.resolve_steps(input, &mut qp.step_anchors);
        // The aligned final step shares its previous step's variable: count distinct ones.
        qp.step_vars = qp
            .step_anchors
            .iter()
            .filter_map(|a| a.var)
            .max()
            .map_or(0, |last| last + 1);
        qp.horizon = input.model.horizon;
        if input.gait.now == SampleSupport::DoubleKnown
            || input.gait.samples.contains(&SampleSupport::DoubleKnown)
        {
            qp.world.standing.set(None, &[input.left, input.right]);
        }
        if let Some(stance) = &input.final_stance {
            qp.world.planned_stance.set(None, stance);
        }
        qp.region_now = self.region(&input.gait.now, input, &qp.step_anchors);
        qp.regions.clear();
        for sample in &input.gait.samples {
            let region = self.region(sample, input, &qp.step_anchors);
            qp.regions.push(region);
        }
        if let Some(toes) = &self.toes {
            // The toe samples (3.12): the last sample on a foot before it lifts off.
            for step in &input.gait.steps {
                let row = toes::lift_off_row(input, step.foot, step.lift_tick, true);
                if let Some(toes::LiftOffRow::Toe { toe, .. }) = row
                    && let RegionShape::Sole(foot) = qp.regions[toe].shape
                {
                    qp.regions[toe].shape = RegionShape::Toe(foot);
                    qp.regions[toe].reference_local_m = toes.centres[foot.index()];
                }
            }
        }
        if let Some(kappa_s2) = self.leg_coefficient_s2 {
            qp.legs
                .preview(input, &qp.step_anchors, kappa_s2, self.control_period_s);
        }
        assemble::problem(self, input, qp, reachability);
    }

    /// Reads the solution of `qp` back into jerks and footsteps.
    pub fn decode(&self, qp: &LmpcQp, plan: &mut LmpcPlan) {
        let (n, m) = (qp.horizon, qp.step_vars);
        let x = &qp.solution;
        plan.jerk_x.copy_from(&x.rows(0, n));
        plan.jerk_y.copy_from(&x.rows(n + m, n));
        plan.steps.clear();
        plan.steps.extend(qp.step_anchors.iter().map(|a| Pose2 {
            position_m: anchor_position(a, x, n, m),
            yaw_rad: a.yaw_rad,
        }));
    }

    fn resolve_known(input: &LmpcInput, foot: Foot) -> ResolvedAnchor {
        let pose = match foot {
            Foot::Left => input.left,
            Foot::Right => input.right,
        };
        ResolvedAnchor {
            var: None,
            offset_m: pose.position_m,
            yaw_rad: pose.yaw_rad,
        }
    }

    fn resolve(input: &LmpcInput, anchor: Anchor, steps: &[ResolvedAnchor]) -> ResolvedAnchor {
        match anchor {
            Anchor::Known(foot) => Self::resolve_known(input, foot),
            Anchor::Step(j) => steps[j],
        }
    }

    /// Each previewed step becomes a variable, a frozen constant, or (final aligned step) its
    /// previous foot plus the aligned offset; written into `out`.
    fn resolve_steps(&self, input: &LmpcInput, out: &mut Vec<ResolvedAnchor>) {
        out.clear();
        let mut next_var = 0;
        for (j, step) in input.gait.steps.iter().enumerate() {
            let yaw_rad = input.step_yaws_rad[j];
            let frozen = input.frozen_steps.get(j).copied().flatten();
            let resolved = if let Some(p) = frozen {
                ResolvedAnchor {
                    var: None,
                    offset_m: p,
                    yaw_rad,
                }
            } else if step.aligned_stop {
                let prev = Self::resolve(input, step.previous, out);
                let beside = step.foot.other();
                ResolvedAnchor {
                    var: prev.var,
                    offset_m: prev.offset_m
                        + rotate(self.aligned_offset_local(beside), prev.yaw_rad),
                    yaw_rad: prev.yaw_rad,
                }
            } else {
                next_var += 1;
                ResolvedAnchor {
                    var: Some(next_var - 1),
                    offset_m: Vec2::zeros(),
                    yaw_rad,
                }
            };
            out.push(resolved);
        }
    }

    fn region(
        &self,
        sample: &SampleSupport,
        input: &LmpcInput,
        steps: &[ResolvedAnchor],
    ) -> Region {
        match *sample {
            SampleSupport::Single { foot, anchor } => Region {
                anchor: Self::resolve(input, anchor, steps),
                shape: RegionShape::Sole(foot),
                reference_local_m: self.sole.center(foot),
            },
            SampleSupport::DoubleKnown => Region {
                anchor: ResolvedAnchor {
                    var: None,
                    offset_m: Vec2::zeros(),
                    yaw_rad: 0.0,
                },
                shape: RegionShape::Standing,
                reference_local_m: 0.5
                    * (input.left.to_world(self.sole.center(Foot::Left))
                        + input.right.to_world(self.sole.center(Foot::Right))),
            },
            SampleSupport::DoubleAligned { .. } if input.final_stance.is_some() => {
                let [left, right] = input.final_stance.unwrap_or([input.left, input.right]);
                Region {
                    anchor: ResolvedAnchor {
                        var: None,
                        offset_m: Vec2::zeros(),
                        yaw_rad: 0.0,
                    },
                    shape: RegionShape::PlannedStance,
                    reference_local_m: 0.5
                        * (left.to_world(self.sole.center(Foot::Left))
                            + right.to_world(self.sole.center(Foot::Right))),
                }
            }
            SampleSupport::DoubleAligned { foot, anchor } => Region {
                anchor: Self::resolve(input, anchor, steps),
                shape: RegionShape::Aligned(foot),
                reference_local_m: self.aligned[foot.index()].1,
            },
        }
    }
}

/// Where the final aligned step lands, in the frame of the foot `beside` it, for a lateral
/// stop distance.
fn aligned_offset_local(stop_feet_distance_m: f64, beside: Foot) -> Vec2 {
    Vec2::new(0.0, -beside.side_sign() * stop_feet_distance_m)
}

/// World position of an anchor under the solution `x` (n jerks, m step variables per axis).
pub fn anchor_position(a: &ResolvedAnchor, x: &DVector<f64>, n: usize, m: usize) -> Vec2 {
    match a.var {
        Some(j) => a.offset_m + Vec2::new(x[n + j], x[2 * n + m + j]),
        None => a.offset_m,
    }
}

/// The lateral foot distance for a stop: the half-sitting distance, moved into the kinematic
/// polygon along the lateral axis of the support foot when it lies outside.
fn stop_distance(left_support_polygon: &ConvexPolygon, feet_distance_m: f64) -> f64 {
    let vs = left_support_polygon.vertices();
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for i in 0..vs.len() {
        let (a, b) = (vs[i], vs[(i + 1) % vs.len()]);
        if (a.x <= 0.0 && b.x >= 0.0) || (a.x >= 0.0 && b.x <= 0.0) {
            let y = if (b.x - a.x).abs() < 1e-12 {
                a.y
            } else {
                a.y + (b.y - a.y) * (0.0 - a.x) / (b.x - a.x)
            };
            lo = lo.min(-y);
            hi = hi.max(-y);
        }
    }
    if lo.is_finite() && hi.is_finite() && lo <= hi {
        feet_distance_m.clamp(lo, hi)
    } else {
        feet_distance_m
    }
}
