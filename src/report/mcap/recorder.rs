//! The controller's recorder: every [`TickRecord`] the reporter thread drains becomes the
//! recording's messages for that tick, off the tick (the tick only pushes its record to the
//! queue, as without a recording). At the end the report goes in, and the file is finished.
//!
//! Per tick: `/deburr/tick` (lateness, motion, feed, scale, reserve, refusals, the command in
//! DH angles) and `/deburr/feedback`; per tick with a command: `/joint_states`, `/tf` and the
//! tool point on `/scene` (with a piece of its trail and the block every 25 commands); per
//! take: `/deburr/setpoint`; with a robot attached, each robot status a tick answered
//! (`/robot_link/status`, its joints on `/robot_link/joint_states`) and each command in the
//! controller's degrees (`/robot_link/command`); on events (a feed change, a refusal, a stop, the ending): `/log`;
//! at the end: `/deburr/report`. Times are the recording's start on the wall clock plus the
//! commanded motion's clock (`motion_time_ns`): a dry run plays back at the plan's pace.

use super::file::{stamp, wall_ns, RecordError, RecordingFile, Topic};
use super::frames::FrameSet;
use super::scene;
use crate::job::JobSpec;
use crate::kinematics::{forward, Joints, RobotModel};
use crate::report::stream::ControllerReport;
use crate::stream::controller_core::{MotionState, RobotStatus, TickRecord};
use nalgebra::Vector3;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// Commands between two pieces of the tool's trail (1 s at 40 ms).
const TRAIL_EVERY: usize = 25;

/// What a recording is of: the model and, when known, the job (its block, edges and dt).
pub struct RecordingSubject<'a> {
    /// The robot model the joints are of.
    pub model: &'a RobotModel,
    /// The job the planner streams, when known.
    pub job: Option<&'a JobSpec>,
    /// The controller's tick period, ns.
    pub period_ns: u64,
}

/// The recorder of a controller run (`--record FILE.mcap`).
pub struct Recorder {
    file: RecordingFile,
    model: RobotModel,
    frames: FrameSet,
    job: Option<JobSpec>,
    start_ns: u64,
    last_ns: u64,
    last_seq: Option<u64>,
    last_motion: MotionState,
    trail: Vec<Vector3<f64>>,
    trail_pieces: u64,
    /// A robot status was seen: the commands go to a robot too (`/robot_link/command`).
    linked: bool,
    error: Option<RecordError>,
}

/// The recording's metadata record (`deburr`): what a reader needs to read the rows back.
pub fn metadata(
    model: &RobotModel,
    job: Option<&JobSpec>,
    kind: &str,
    frames: FrameSet,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("kind".into(), kind.into());
    m.insert("robot".into(), model.name.clone());
    m.insert(
        "frames".into(),
        match frames {
            FrameSet::Urdf => "urdf",
            FrameSet::Dh => "dh",
        }
        .into(),
    );
    if let Some(job) = job {
        m.insert("dt_s".into(), job.dt.to_string());
        // The layout the rows follow: the feed law's at its feed, or points_per_edge rows an edge.
        match job.feed_mm_s() {
            Some(feed) => m.insert("feed_mm_s".into(), feed.to_string()),
            None => m.insert(
                "points_per_edge".into(),
                job.path.points_per_edge.to_string(),
            ),
        };
        m.insert("rows_per_turn".into(), job.path.rows_per_turn().to_string());
        m.insert("turns".into(), job.path.turns.to_string());
        m.insert("timing".into(), job.timing.to_string());
        m.insert(
            "block_centre_m".into(),
            format!(
                "{},{},{}",
                job.path.centre[0], job.path.centre[1], job.path.centre[2]
            ),
        );
    }
    m
}

impl Recorder {
    /// Creates the recording at `path` (its `.partial` until finished): fails here, before
    /// anything streams, when it cannot be written.
    pub fn create(path: &Path, subject: &RecordingSubject) -> Result<Recorder, RecordError> {
        let frames = FrameSet::for_model(subject.model);
        let mut meta = metadata(subject.model, subject.job, "controller", frames);
        meta.insert("period_ns".into(), subject.period_ns.to_string());
        let topics = [
            Topic::Commanded,
            Topic::Transforms,
            Topic::Scene,
            Topic::Log,
            Topic::Tick,
            Topic::Setpoint,
            Topic::Feedback,
            Topic::Report,
            Topic::RobotStatus,
            Topic::RobotJoints,
            Topic::RobotCommand,
        ];
        let file = RecordingFile::create(path, &topics, meta)?;
        let start_ns = wall_ns();
        let mut recorder = Recorder {
            file,
            model: subject.model.clone(),
            frames,
            job: subject.job.copied(),
            start_ns,
            last_ns: start_ns,
            last_seq: None,
            last_motion: MotionState::Idle,
            trail: Vec::with_capacity(TRAIL_EVERY + 1),
            trail_pieces: 0,
            linked: false,
            error: None,
        };
        if let Some(job) = &recorder.job {
            let block = scene::scene_update(scene::block_entities(&job.path, start_ns));
            recorder.file.write(Topic::Scene, start_ns, &block)?;
        }
        Ok(recorder)
    }

    /// Records one tick. A write that fails stops the recording (the run goes on); the error
    /// is returned by [`Recorder::finish`].
    pub fn record(&mut self, rec: &TickRecord) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.write_tick(rec) {
            self.error = Some(e);
        }
    }

    fn write_tick(&mut self, rec: &TickRecord) -> Result<(), RecordError> {
        let ns = (self.start_ns + rec.motion_time_ns).max(self.last_ns);
        self.last_ns = ns;
        if let Some(sp) = &rec.consumed {
            self.last_seq = Some(sp.seq);
            let message = json!({"timestamp": stamp(ns), "seq": sp.seq, "turn": sp.turn,
                "edge": sp.edge, "index_in_edge": sp.index_in_edge, "joints_rad": sp.joints,
                "position_error_m": sp.position_error_m,
                "orientation_error_rad": sp.orientation_error_rad,
                "iterations": sp.iterations, "solve_ns": sp.solve_ns, "age_ns": rec.age_ns,
                "end_of_job": sp.end_of_job != 0});
            self.file.write(Topic::Setpoint, ns, &message)?;
        }
        self.file
            .write(Topic::Tick, ns, &self.tick_message(rec, ns))?;
        let fb = &rec.feedback;
        // u64::MAX is the wire's "no setpoint yet" (NO_SEQ_CONSUMED): null in the recording.
        let seq = |s: u64| (s != u64::MAX).then_some(s);
        let feedback = json!({"timestamp": stamp(ns),
            "last_consumed_seq": seq(fb.last_consumed_seq),
            "last_executed_seq": seq(fb.last_executed_seq), "consumed": fb.consumed,
            "underruns": fb.underruns, "tick": fb.tick,
            "state": fb.state().map_or("unknown".to_string(), |s| format!("{s:?}").to_lowercase()),
            "job_fingerprint": fb.job_fingerprint});
        self.file.write(Topic::Feedback, ns, &feedback)?;
        if let Some(status) = &rec.robot {
            self.linked = true;
            self.write_robot_status(status, ns)?;
        }
        if let Some(command) = &rec.command {
            let theta = Joints::from(command.joints);
            if self.linked {
                let deg = self.model.convention.to_controller_deg(&theta);
                let message = json!({"timestamp": stamp(ns), "joints_deg": deg});
                self.file.write(Topic::RobotCommand, ns, &message)?;
            }
            let joints = scene::joint_states(&self.model, &theta, ns);
            self.file.write(Topic::Commanded, ns, &joints)?;
            let tf = scene::transforms(&self.model, self.frames, &theta, ns);
            self.file.write(Topic::Transforms, ns, &tf)?;
            let tool = forward(&self.model, &theta).position;
            let mut entities = vec![scene::tool_entity(&tool, ns)];
            self.trail.push(tool);
            if self.trail.len() > TRAIL_EVERY {
                entities.push(scene::trail_entity(self.trail_pieces, &self.trail, ns));
                if let Some(job) = &self.job {
                    entities.extend(scene::block_entities(&job.path, ns));
                }
                self.trail_pieces += 1;
                self.trail.drain(..self.trail.len() - 1);
            }
            self.file
                .write(Topic::Scene, ns, &scene::scene_update(entities))?;
        }
        for (level, text) in self.events(rec) {
            self.log(ns, level, &text)?;
        }
        self.last_motion = rec.motion;
        Ok(())
    }

    /// The robot's status, and its joints as joint states (the URDF's names and convention).
    fn write_robot_status(&mut self, status: &RobotStatus, ns: u64) -> Result<(), RecordError> {
        let message = json!({"timestamp": stamp(ns), "seq": status.seq, "bits": status.bits,
            "ready_for_commands": status.bits & 0x01 != 0, "sysrdy": status.bits & 0x04 != 0,
            "in_motion": status.bits & 0x08 != 0, "joints_deg": status.joints_deg,
            "received_unix_ns": status.received_unix_ns});
        self.file.write(Topic::RobotStatus, ns, &message)?;
        let theta = self
            .model
            .convention
            .from_controller_deg(&status.joints_deg);
        let joints = scene::joint_states(&self.model, &theta, ns);
        self.file.write(Topic::RobotJoints, ns, &joints)
    }

    fn tick_message(&self, rec: &TickRecord, ns: u64) -> Value {
        let c = rec.command.as_ref();
        let reserve = match (c, self.last_seq) {
            (Some(c), Some(seq)) => Some(seq as f64 - c.plan_seq),
            _ => None,
        };
        json!({"timestamp": stamp(ns), "tick": rec.tick, "lateness_ns": rec.lateness_ns,
            "skipped": rec.skipped, "motion_time_ns": rec.motion_time_ns,
            "motion": format!("{:?}", rec.motion), "feed_percent": rec.feed_percent,
            "feed_changed": rec.feed_changed, "feed_reached": rec.feed_reached,
            "scale": c.map(|c| c.scale), "plan_seq": c.map(|c| c.plan_seq),
            "at_seq": c.map(|c| c.at_seq), "reserve_setpoints": reserve,
            "underrun": rec.underrun, "feedback_hold": rec.feedback_hold,
            "duplicates": rec.duplicates,
            "rejected": rec.rejected.map(|(seq, why)| json!({"seq": seq, "why": why.to_string()})),
            "commanded_rad": c.map(|c| c.joints)})
    }

    /// The tick's events in words, with their `foxglove.Log` levels.
    fn events(&self, rec: &TickRecord) -> Vec<(u8, String)> {
        let mut out = Vec::new();
        if rec.feed_changed {
            out.push((2, format!("feed override to {} %", rec.feed_percent)));
        }
        if let Some((seq, why)) = &rec.rejected {
            out.push((4, format!("refused setpoint seq {seq}: {why}")));
        }
        if rec.motion != self.last_motion
            && matches!(rec.motion, MotionState::Braking(_) | MotionState::Held(_))
        {
            out.push((3, format!("motion {:?} at tick {}", rec.motion, rec.tick)));
        }
        out
    }

    fn log(&mut self, ns: u64, level: u8, text: &str) -> Result<(), RecordError> {
        let message = json!({"timestamp": stamp(ns), "level": level, "message": text,
            "name": "deburr-controller", "file": "", "line": 0});
        self.file.write(Topic::Log, ns, &message)
    }

    /// Writes the ending and the report, then finishes the file (renamed into place). Returns
    /// the first write error of the run, if any (the file is then left as its `.partial`).
    pub fn finish(mut self, report: &ControllerReport) -> Result<(), RecordError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let ns = self.last_ns;
        if !self.trail.is_empty() {
            let piece = scene::trail_entity(self.trail_pieces, &self.trail, ns);
            self.file
                .write(Topic::Scene, ns, &scene::scene_update(vec![piece]))?;
        }
        let level = if report.finished { 2 } else { 4 };
        self.log(ns, level, &format!("ending: {}", report.ending))?;
        let json = serde_json::to_value(report).expect("the report serialises");
        self.file.write(Topic::Report, ns, &json)?;
        self.file.finish()
    }

    /// The file asked for.
    pub fn path(&self) -> &Path {
        self.file.path()
    }
}
