//! `walkgen sim --record FILE.mcap`: the tracker plant's run recorded as the daemon records
//! its ticks (the daemon's core is the same), so that `walkgen replay` checks it the same
//! way. The inputs are handed to the core inside its tick, so their verdicts are not seen
//! (recorded empty, not compared); the scenario file and the command-line overrides take the
//! configuration file's place. An offline run never drops: the push waits for the logger.

use std::collections::BTreeMap;
use std::path::Path;

use super::entry::{Entry, QpStats, Received, TickRecord};
use super::writer::{self, RecordSink, RecorderHandle, Session, Source};
use super::{RecordSettings, feedback_name};
use crate::daemon::Feedback;
use crate::msg;
use crate::robot::{ModelKind, Robot};
use crate::sim::Scenario;
use crate::sim::tracked::TickSeen;
use crate::three_mass::CopModel;

/// Starts recording the run of `scenario` (its file at `scenario_path`, overrides applied)
/// on `robot` (its file at `robot_path`) into `path`.
pub fn start(
    path: &Path,
    scenario_path: &Path,
    scenario: &Scenario,
    robot_path: &Path,
    robot: &Robot,
) -> Result<(RecordSink, RecorderHandle), String> {
    if !scenario.plan.is_empty() || !scenario.goal.is_empty() {
        return Err(format!(
            "--record: {} has footstep plans or goals, which `walkgen sim` hands to the core \
             outside its tick and does not record yet; record it with `walkgen demo`",
            scenario_path.display()
        ));
    }
    let period_ns = (robot.timing.control_period_s * 1e9).round() as u64;
    let mut session = Session::read(
        scenario_path,
        robot_path,
        scenario.solver,
        None,
        msg::RobotDescription::of(robot),
        period_ns,
    )?;
    session.source = Source::Sim;
    session.extra = BTreeMap::from([
        (
            "replan_every_tick".to_string(),
            scenario.replan_every_tick.to_string(),
        ),
        (
            "feedback".to_string(),
            feedback_name(scenario.feedback).to_string(),
        ),
        // The CoP model in use: the robot file's `[model] kind`, or `--model`'s override.
        ("model".to_string(), model_name(robot).to_string()),
    ]);
    writer::start(path, &RecordSettings::default(), session)
}

/// The name of `robot`'s CoP model, as `[model] kind` spells it.
fn model_name(robot: &Robot) -> &'static str {
    match robot.model {
        CopModel::PointMass => "point-mass",
        CopModel::ThreeMass(_) => "three-mass",
    }
}

/// The `[model] kind` of a recorded [`model_name`]; `None` for an unknown name.
pub(super) fn parse_model(name: &str) -> Option<ModelKind> {
    match name {
        "point-mass" => Some(ModelKind::PointMass),
        "three-mass" => Some(ModelKind::ThreeMass),
        _ => None,
    }
}

/// Records one tick of the run.
pub fn on_tick(sink: &mut RecordSink, seen: &TickSeen) {
    let (tick, now_ns) = (seen.tick, seen.stamp_ns);
    if let Some(msg) = seen.inputs.command {
        sink.push_waiting(Entry::Command(Received {
            tick,
            now_ns,
            publisher: 0,
            msg,
            verdict: None,
        }));
    }
    if let Some(msg) = seen.inputs.state {
        sink.push_waiting(Entry::State(Received {
            tick,
            now_ns,
            publisher: 0,
            msg,
            verdict: None,
        }));
    }
    sink.push_waiting(Entry::Tick(TickRecord {
        tick,
        now_ns,
        late_ns: 0,
        skipped_ticks: 0,
        cpu_ns: 0,
        mode: seen.core.mode(),
        reference: *seen.core.reference(),
        qp: QpStats::default(),
    }));
}

/// The feedback of the metadata.
pub fn parse_feedback(name: &str) -> Option<Feedback> {
    [Feedback::Measured, Feedback::Model]
        .into_iter()
        .find(|f| feedback_name(*f) == name)
}
