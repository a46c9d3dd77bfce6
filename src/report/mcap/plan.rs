//! A plan's recording (`deburr plan --mcap FILE`): each row at its time on the plan's clock
//! (`row x dt` from the recording's start) as the arm would be told it (`/joint_states`, `/tf`,
//! the tool point and its trail on `/scene`), with its tool point's distance to its target
//! (`/deburr/plan_row`), then the plan's summary (`/deburr/report`).

use super::file::{stamp, wall_ns, RecordError, RecordingFile, Topic};
use super::frames::FrameSet;
use super::recorder::metadata;
use super::scene;
use crate::job::JobSpec;
use crate::kinematics::{forward, Joints, RobotModel};
use serde_json::{json, Value};
use std::path::Path;

/// Rows between two pieces of the tool's trail.
const TRAIL_EVERY: usize = 25;

/// A plan's recording, created before the plan is solved (so a path that cannot be written
/// fails first).
pub struct PlanRecording {
    file: RecordingFile,
    frames: FrameSet,
}

/// Creates the recording of `job`'s plan at `path`.
pub fn record_plan(
    path: &Path,
    model: &RobotModel,
    job: &JobSpec,
) -> Result<PlanRecording, RecordError> {
    let frames = FrameSet::for_model(model);
    let topics = [
        Topic::Commanded,
        Topic::Transforms,
        Topic::Scene,
        Topic::PlanRow,
        Topic::Report,
    ];
    let file = RecordingFile::create(path, &topics, metadata(model, Some(job), "plan", frames))?;
    Ok(PlanRecording { file, frames })
}

impl PlanRecording {
    /// Writes the solved `rows` of `job` and the plan's `report`, and finishes the file.
    pub fn finish(
        mut self,
        model: &RobotModel,
        job: &JobSpec,
        rows: &[Joints],
        report: &Value,
    ) -> Result<(), RecordError> {
        let start = wall_ns();
        let dt_ns = (job.dt * 1e9).round() as u64;
        let block = scene::scene_update(scene::block_entities(&job.path, start));
        self.file.write(Topic::Scene, start, &block)?;
        let mut trail = Vec::with_capacity(TRAIL_EVERY + 1);
        let mut pieces = 0;
        let mut ns = start;
        for (i, theta) in rows.iter().enumerate() {
            ns = start + i as u64 * dt_ns;
            let tool = forward(model, theta).position;
            let target = job.path.target(i as u64).position;
            let row = json!({"timestamp": stamp(ns), "row": i, "joints_rad": theta.as_slice(),
                "position_error_m": (tool - target).norm()});
            self.file.write(Topic::PlanRow, ns, &row)?;
            self.file
                .write(Topic::Commanded, ns, &scene::joint_states(model, theta, ns))?;
            self.file.write(
                Topic::Transforms,
                ns,
                &scene::transforms(model, self.frames, theta, ns),
            )?;
            let mut entities = vec![scene::tool_entity(&tool, ns)];
            trail.push(tool);
            if trail.len() > TRAIL_EVERY || i + 1 == rows.len() {
                entities.push(scene::trail_entity(pieces, &trail, ns));
                pieces += 1;
                trail.drain(..trail.len() - 1);
            }
            self.file
                .write(Topic::Scene, ns, &scene::scene_update(entities))?;
        }
        self.file.write(Topic::Report, ns, report)?;
        self.file.finish()
    }
}
