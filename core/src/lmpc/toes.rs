//! Toe flexion in the LMPC (thesis 3.3, (3.12)-(3.13); the robot file's `[toes]`,
//! [`crate::robot::toes`]): where the toe rows sit and the toe support region.
//!
//! The heel of the trailing foot is lifted about its toe joint at the end of its support, by
//! the angle (3.12) `phi = K (z^x - p_T^x)` of its CoP, and the foot lifts off from its toe.
//! Our samples do not see the double support (one 0.1 s sample holds it), so:
//! - the *toe sample* of a lift-off is the last sample on the lifting foot's support before it
//!   (the end of its single support); its CoP row uses the toe region, the sole ahead of the
//!   toe joint (`x` from `p_T^x` to the front less the CoP margin), so that `phi >= 0`: the
//!   CoP is on the toe while the heel is lifted, and (3.13) only ever extends the reach;
//! - the CoM at the lift-off sample, the first of the next single support (the thesis'
//!   `t_i ∈ SS+`), is kept inside the trailing foot's polyhedron moved by the ankle's motion
//!   `g phi` (3.13), `phi` the toe sample's: the toe angle is held through the double support.
//!
//! A lift-off whose toe sample is not in the horizon has no row: in a double support between
//! two steps its toe sample is past, and its toe angle was fixed by the plans made while the
//! sample was in the horizon (the plain row (3.9) would then be infeasible: those plans put
//! the CoM beyond the flat foot's polyhedron). The first lift-off from standing, whose double
//! support our gait preview does not tell from one between steps, has none either (measured:
//! keeping the plain row there makes the QP infeasible at every touchdown of a 0.2 m/s walk).

use crate::gait::SampleSupport;
use crate::geometry::{ConvexPolygon, Vec2};
use crate::robot::{Foot, SoleGeometry, Toes};

use super::LmpcInput;

/// The toes as the QP uses them.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LmpcToes {
    /// The resolved toes.
    pub(super) toes: Toes,
    /// The toe region of each foot (left, right), in its foot frame.
    pub(super) regions: [ConvexPolygon; 2],
    /// The centre of each toe region, the CoP reference of a toe sample (2.49).
    pub(super) centres: [Vec2; 2],
}

impl LmpcToes {
    /// The toe regions of `sole` with the CoP margin `margin_m` (not applied behind, at the toe
    /// joint: a CoP there is the flat foot's last point).
    pub(super) fn new(toes: Toes, sole: &SoleGeometry, margin_m: f64) -> LmpcToes {
        let feet = [Foot::Left, Foot::Right];
        LmpcToes {
            toes,
            regions: feet.map(|f| toes.plate(sole, f, margin_m)),
            centres: feet.map(|f| toes.plate_centre_m(sole, f, margin_m)),
        }
    }
}

/// How a lift-off within the horizon is constrained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum LiftOffRow {
    /// The plain row (3.9) at sample `k`.
    Plain {
        /// The lift-off sample.
        k: usize,
    },
    /// The toe row (3.13) at sample `k`, with the toe angle of the CoP at sample `toe`.
    Toe {
        /// The lift-off sample.
        k: usize,
        /// The toe sample.
        toe: usize,
    },
}

/// The sample of a lift-off at `lift_tick`, if still to come within the horizon: the first
/// sample at or after it.
pub(super) fn lift_off_sample(ticks: &[u64], lift_tick: u64) -> Option<usize> {
    if ticks.first().is_some_and(|&t| t <= lift_tick) {
        ticks.iter().position(|&t| t >= lift_tick)
    } else {
        None
    }
}

/// The row of `foot`'s lift-off at `lift_tick` (module doc): `None` when it is not within the
/// horizon, or when toes are on (`toes`) and its toe sample is not in the horizon.
pub(super) fn lift_off_row(
    input: &LmpcInput,
    foot: Foot,
    lift_tick: u64,
    toes: bool,
) -> Option<LiftOffRow> {
    let k = lift_off_sample(input.sample_ticks, lift_tick)?;
    if !toes {
        return Some(LiftOffRow::Plain { k });
    }
    let on_foot =
        |s: &SampleSupport| matches!(*s, SampleSupport::Single { foot: f, .. } if f == foot);
    input.gait.samples[..k]
        .iter()
        .rposition(on_foot)
        .map(|toe| LiftOffRow::Toe { k, toe })
}
