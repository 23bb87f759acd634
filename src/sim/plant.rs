//! The simulated robot of `walkgen sim`: a point mass following the LIPM exactly under the
//! jerk of the reference, with pushes applied as instantaneous CoM velocity increments.

use crate::controller::LipmState;
use crate::geometry::Vec2;
use crate::model::integrate;

/// The simulated CoM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LipmPlant {
    state: LipmState,
}

impl LipmPlant {
    /// A plant in `state`.
    pub fn new(state: LipmState) -> Self {
        Self { state }
    }

    /// The current CoM state.
    pub fn state(&self) -> LipmState {
        self.state
    }

    /// Applies `jerk_m_s3` for `dt_s`.
    pub fn step(&mut self, jerk_m_s3: Vec2, dt_s: f64) {
        self.state.x = integrate(&self.state.x, jerk_m_s3.x, dt_s);
        self.state.y = integrate(&self.state.y, jerk_m_s3.y, dt_s);
    }

    /// Adds `dv_m_s` to the CoM velocity (a push).
    pub fn push(&mut self, dv_m_s: Vec2) {
        self.state.x[1] += dv_m_s.x;
        self.state.y[1] += dv_m_s.y;
    }
}
