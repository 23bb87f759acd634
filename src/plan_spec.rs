//! The TOML form of footstep plans and goal poses, shared by scenarios (`[[plan]]`,
//! `[[goal]]` of `walkgen sim`) and `walkgen teleop --plan FILE` (a file of `[[plan]]`
//! entries):
//!
//! ```toml
//! [[plan]]
//! t_s = 1.0                   # when it is sent, seconds from the start (default 0)
//! frame = "world"             # "world" (default) or "support": relative to the foot that
//!                             # carries the robot while the first foothold swings
//! end = "stop"                # "stop" (default): stand on the last two footholds;
//!                             # "continue": go on under the velocity command
//! first_step = 0              # optional: the number of the footstep the first foothold is
//!                             # (footsteps count from 1 as they land); 0 or absent: the next
//!                             # one that can still change
//! footholds = [               # in time order, alternating feet
//!   { foot = "left", x = 0.2, y = 0.105, yaw = 0.0 },   # m, m, rad
//!   { foot = "right", x = 0.4, y = -0.1 },               # yaw defaults to 0
//! ]
//!
//! [[goal]]                    # stand there: the midpoint between the feet and their yaw
//! t_s = 6.0
//! frame = "world"             # or "support": relative to the stance between the feet then
//! x = 1.0
//! y = 0.5
//! yaw = 0.5                   # rad, default 0
//! ```

use serde::Deserialize;

use crate::footstep_plan::{Foothold, FootstepPlan, MAX_FOOTHOLDS, PlanEnd, PlanFrame};
use crate::geometry::Pose2;
use crate::robot::Foot;

/// Largest foothold or goal coordinate accepted from a file, metres (a plan is local; this
/// catches unit mistakes).
pub const MAX_COORDINATE_M: f64 = 1000.0;

/// A foot, as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FootSpec {
    /// The left foot.
    Left,
    /// The right foot.
    Right,
}

impl From<FootSpec> for Foot {
    fn from(f: FootSpec) -> Self {
        match f {
            FootSpec::Left => Foot::Left,
            FootSpec::Right => Foot::Right,
        }
    }
}

/// The frame of a plan or goal, as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameSpec {
    /// The world frame.
    #[default]
    World,
    /// Relative to the support (a plan) or the stance (a goal) when it is taken.
    Support,
}

impl From<FrameSpec> for PlanFrame {
    fn from(f: FrameSpec) -> Self {
        match f {
            FrameSpec::World => PlanFrame::World,
            FrameSpec::Support => PlanFrame::Support,
        }
    }
}

/// What a plan does at its end, as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EndSpec {
    /// Stand on the last two footholds.
    #[default]
    Stop,
    /// Go on under the velocity command.
    Continue,
}

impl From<EndSpec> for PlanEnd {
    fn from(e: EndSpec) -> Self {
        match e {
            EndSpec::Stop => PlanEnd::Stop,
            EndSpec::Continue => PlanEnd::Continue,
        }
    }
}

/// One foothold, as written.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FootholdSpec {
    /// The foot that lands.
    pub foot: FootSpec,
    /// Ankle ground projection x, m.
    pub x: f64,
    /// Ankle ground projection y, m.
    pub y: f64,
    /// Yaw, rad.
    #[serde(default)]
    pub yaw: f64,
}

/// A `[[plan]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanSpec {
    /// When it is sent or takes effect, seconds from the start.
    #[serde(default)]
    pub t_s: f64,
    /// The frame of the footholds.
    #[serde(default)]
    pub frame: FrameSpec,
    /// What happens after the last foothold.
    #[serde(default)]
    pub end: EndSpec,
    /// The number of the footstep the first foothold is; 0: the next one that can change.
    #[serde(default)]
    pub first_step: u64,
    /// The footholds, in time order.
    pub footholds: Vec<FootholdSpec>,
}

/// A `[[goal]]` entry.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    /// When it is sent or takes effect, seconds from the start.
    #[serde(default)]
    pub t_s: f64,
    /// The frame of the pose.
    #[serde(default)]
    pub frame: FrameSpec,
    /// Stance x, m.
    pub x: f64,
    /// Stance y, m.
    pub y: f64,
    /// Stance yaw, rad.
    #[serde(default)]
    pub yaw: f64,
}

/// A value out of its domain: the key (e.g. `plan[1].footholds[3].x`) and why.
pub type SpecError = (String, String);

fn coordinate(key: String, v: f64) -> Result<(), SpecError> {
    if !v.is_finite() || v.abs() > MAX_COORDINATE_M {
        return Err((
            key,
            format!("must be finite and at most {MAX_COORDINATE_M} in magnitude, got {v}"),
        ));
    }
    Ok(())
}

impl PlanSpec {
    /// The core plan, its frame and its first footstep (`None`: the next that can change);
    /// `key` names the entry in errors (e.g. `plan[1]`). Only the form is checked here (finite,
    /// at most [`MAX_FOOTHOLDS`], non-empty); whether the robot can walk it is the
    /// controller's check when it is taken.
    pub fn to_plan(&self, key: &str) -> Result<(FootstepPlan, PlanFrame, Option<u64>), SpecError> {
        if self.footholds.is_empty() {
            return Err((
                format!("{key}.footholds"),
                "must hold at least one foothold".into(),
            ));
        }
        if self.footholds.len() > MAX_FOOTHOLDS {
            return Err((
                format!("{key}.footholds"),
                format!(
                    "holds {} footholds, at most {MAX_FOOTHOLDS}",
                    self.footholds.len()
                ),
            ));
        }
        let mut plan = FootstepPlan::new(self.end.into());
        for (i, f) in self.footholds.iter().enumerate() {
            for (name, v) in [("x", f.x), ("y", f.y), ("yaw", f.yaw)] {
                coordinate(format!("{key}.footholds[{i}].{name}"), v)?;
            }
            plan.push(Foothold {
                foot: f.foot.into(),
                pose: Pose2::new(f.x, f.y, f.yaw),
            })
            .map_err(|e| (format!("{key}.footholds"), e.to_string()))?;
        }
        let first = (self.first_step > 0).then_some(self.first_step);
        Ok((plan, self.frame.into(), first))
    }
}

impl GoalSpec {
    /// The goal pose and its frame; `key` names the entry in errors.
    pub fn to_goal(&self, key: &str) -> Result<(Pose2, PlanFrame), SpecError> {
        for (name, v) in [("x", self.x), ("y", self.y), ("yaw", self.yaw)] {
            coordinate(format!("{key}.{name}"), v)?;
        }
        Ok((Pose2::new(self.x, self.y, self.yaw), self.frame.into()))
    }
}

/// Checks an entry time: finite, in `[0, duration_s]`.
pub fn check_entry_time(key: &str, t_s: f64, duration_s: f64) -> Result<(), SpecError> {
    if !t_s.is_finite() || t_s < 0.0 || t_s > duration_s {
        return Err((
            format!("{key}.t_s"),
            format!("must be in [0, duration_s = {duration_s}] s, got {t_s}"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct File {
        plan: Vec<PlanSpec>,
        goal: Vec<GoalSpec>,
    }

    const TEXT: &str = r#"
[[plan]]
frame = "support"
end = "continue"
footholds = [
  { foot = "left", x = 0.2, y = 0.2 },
  { foot = "right", x = 0.4, y = 0.0, yaw = 0.1 },
]
[[goal]]
t_s = 3.0
x = 1.0
y = -0.5
"#;

    #[test]
    fn plans_and_goals_parse_into_core_values_and_bad_values_name_their_key() {
        let f: File = toml::from_str(TEXT).unwrap();
        let (plan, frame, first) = f.plan[0].to_plan("plan[0]").unwrap();
        assert_eq!(frame, PlanFrame::Support);
        assert_eq!(first, None);
        assert_eq!(plan.end, PlanEnd::Continue);
        assert_eq!(plan.footholds()[1].foot, Foot::Right);
        assert_eq!(plan.footholds()[1].pose.yaw_rad, 0.1);
        let (goal, frame) = f.goal[0].to_goal("goal[0]").unwrap();
        assert_eq!((goal.position_m.x, goal.position_m.y), (1.0, -0.5));
        assert_eq!(frame, PlanFrame::World);
        let mut bad = f.plan[0].clone();
        bad.footholds[1].y = f64::NAN;
        let (key, why) = bad.to_plan("plan[0]").unwrap_err();
        assert_eq!(key, "plan[0].footholds[1].y");
        assert!(why.contains("finite"), "{why}");
        bad.footholds.clear();
        assert_eq!(bad.to_plan("plan[0]").unwrap_err().0, "plan[0].footholds");
        let e = toml::from_str::<File>(&TEXT.replace("\"left\"", "\"middle\""))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("middle"), "{e}");
    }
}
