//! A stop that catches the CoM. The final step of a stop lands beside the stance foot, not
//! optimized (thesis 2.5.3), which on the controller's own model always ends standing. On a
//! real plant the CoM can drift while that step is in the air (a tracker's CoP lag, the legs'
//! dynamics): with the landing fixed, no footstep is left to catch it, the planned CoP sits at
//! the stance sole's border, and the robot falls in the double support that follows. So while
//! the final step of a velocity-command stop is in the air and the capture point of the state
//! the replan starts from lies outside the feet it would stand on, the stop takes one step more:
//! this one becomes a free step of the QP, the next one the final step.

use crate::gait::SupportPhase;
use crate::geometry::{Pose2, rotate};
use crate::model::GRAVITY_M_S2;

use super::{LipmState, WalkingController};

/// How far outside the standing feet (the soles shrunk by the CoP margin) the capture point may
/// be before the stop takes one step more, metres.
pub const UNCAUGHT_MARGIN_M: f64 = 0.01;

impl WalkingController {
    /// One more step before standing when the stop's final step, in the air, would stand with
    /// the capture point of `com` outside the feet ([`UNCAUGHT_MARGIN_M`]); returns whether
    /// it did. A footstep plan's own stop is left as the plan says.
    pub(super) fn catch_an_uncaught_stop(&mut self, com: &LipmState) -> bool {
        if self.footsteps.is_some() || !self.gait.swinging_final_step() {
            return false;
        }
        let SupportPhase::Single { support, .. } = self.gait.phase() else {
            return false;
        };
        let stance = self.feet[support.index()];
        let mut feet = self.feet;
        feet[support.other().index()] = Pose2 {
            position_m: stance.position_m
                + rotate(self.lmpc.aligned_offset_local(support), stance.yaw_rad),
            yaw_rad: stance.yaw_rad,
        };
        let omega_s = (GRAVITY_M_S2 / self.com_height_m).sqrt();
        let capture_m = com.capture_point_m(omega_s);
        let margin_m = self
            .standing_soles
            .signed_distance_m(None, &feet, capture_m);
        if margin_m >= -UNCAUGHT_MARGIN_M {
            return false;
        }
        self.gait.defer_stop();
        self.stops_extended += 1;
        true
    }
}
