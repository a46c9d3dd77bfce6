//! The live view's channels and their messages: the MCAP recorder's topics and schemas
//! (`report::mcap`: `foxglove.JointStates` on `/joint_states`, `foxglove.FrameTransforms` on
//! `/tf`, `foxglove.SceneUpdate` on `/scene`, deburr's JSON schemas on `/deburr/tick`,
//! `/deburr/setpoint` and `/deburr/feedback`), made from the telemetry and the feedback the
//! monitor reads over iceoryx2. A message is made only when a viewer subscribes to its channel.

use crate::job::BlockPath;
use crate::kinematics::{forward, Joints, RobotModel};
use crate::report::mcap::file::{message_bytes, stamp, wall_ns};
use crate::report::mcap::scene;
use crate::report::mcap::{FrameSet, Topic};
use deburr_ipc::{ControllerFeedback, Telemetry, NO_SEQ_CONSUMED};
use foxglove::{ChannelBuilder, Context, FoxgloveError, RawChannel, Schema};
use serde_json::{json, Value};
use std::sync::Arc;

/// Ticks between two messages of the block on `/scene` (1 s at 40 ms), so that a viewer that
/// joins late draws it soon.
const BLOCK_EVERY: u64 = 25;

/// The topics the monitor advertises.
pub const LIVE_TOPICS: [Topic; 6] = [
    Topic::Commanded,
    Topic::Transforms,
    Topic::Scene,
    Topic::Tick,
    Topic::Setpoint,
    Topic::Feedback,
];

/// The advertised channels and what their messages are made from.
pub struct LiveChannels {
    channels: Vec<(Topic, Arc<RawChannel>)>,
    model: RobotModel,
    frames: FrameSet,
    block: Option<BlockPath>,
    /// Telemetry samples turned into messages so far.
    pub ticks: u64,
    /// Feedback samples turned into messages so far.
    pub feedbacks: u64,
}

fn channel(ctx: &Arc<Context>, topic: Topic) -> Result<Arc<RawChannel>, FoxgloveError> {
    let schema = topic.schema();
    let name = schema["title"].as_str().unwrap_or("deburr").to_string();
    let bytes = serde_json::to_vec(&schema).expect("a schema serialises");
    ChannelBuilder::new(topic.name())
        .context(ctx)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", bytes))
        .build_raw()
}

impl LiveChannels {
    /// Advertises the channels on `ctx` for the arm `model` (the joint names, the link frames)
    /// and, when known, the job's block (drawn on `/scene`).
    pub fn new(
        ctx: &Arc<Context>,
        model: &RobotModel,
        block: Option<BlockPath>,
    ) -> Result<LiveChannels, FoxgloveError> {
        let channels = LIVE_TOPICS
            .iter()
            .map(|&t| channel(ctx, t).map(|c| (t, c)))
            .collect::<Result<_, _>>()?;
        Ok(LiveChannels {
            channels,
            model: model.clone(),
            frames: FrameSet::for_model(model),
            block,
            ticks: 0,
            feedbacks: 0,
        })
    }

    fn wanted(&self, topic: Topic) -> Option<&Arc<RawChannel>> {
        self.channels
            .iter()
            .find(|(t, _)| *t == topic)
            .map(|(_, c)| c)
            .filter(|c| c.has_sinks())
    }

    fn log(&self, topic: Topic, message: impl FnOnce() -> Value) {
        if let Some(c) = self.wanted(topic) {
            // As the recorder writes it: the same schemas, the same fields.
            c.log(&message_bytes(topic, &message()));
        }
    }

    /// Sends the messages of one tick's telemetry to the viewers subscribed to them.
    pub fn telemetry(&mut self, t: &Telemetry) {
        self.ticks += 1;
        let ns = wall_ns();
        self.log(Topic::Tick, || tick_message(t, ns));
        if t.took_setpoint == 1 {
            self.log(Topic::Setpoint, || setpoint_message(t, ns));
        }
        if t.has_command == 1 {
            let theta = Joints::from(t.commanded);
            self.log(Topic::Commanded, || {
                scene::joint_states(&self.model, &theta, ns)
            });
            self.log(Topic::Transforms, || {
                scene::transforms(&self.model, self.frames, &theta, ns)
            });
            self.log(Topic::Scene, || {
                let tool = forward(&self.model, &theta).position;
                let mut entities = vec![scene::tool_entity(&tool, ns)];
                if let (Some(block), true) = (&self.block, t.tick.is_multiple_of(BLOCK_EVERY)) {
                    entities.extend(scene::block_entities(block, ns));
                }
                scene::scene_update(entities)
            });
        }
    }

    /// Sends one feedback to the viewers subscribed to `/deburr/feedback`.
    pub fn feedback(&mut self, fb: &ControllerFeedback) {
        self.feedbacks += 1;
        let ns = wall_ns();
        self.log(Topic::Feedback, || feedback_message(fb, ns));
    }
}

/// `u64::MAX` (the wire's "none yet") as JSON null.
fn seq(s: u64) -> Option<u64> {
    (s != NO_SEQ_CONSUMED).then_some(s)
}

/// `deburr.Tick` of a telemetry sample, the recorder's fields where the telemetry has them.
pub fn tick_message(t: &Telemetry, ns: u64) -> Value {
    let command = t.has_command == 1;
    let phase = t.phase().map_or("unknown", |p| p.as_str());
    json!({"timestamp": stamp(ns), "tick": t.tick, "lateness_ns": t.lateness_ns,
        "skipped": t.skipped, "motion_time_ns": t.plan_time_ns, "motion": phase,
        "feed_percent": t.feed_percent,
        "scale": command.then_some(t.scale), "plan_seq": command.then_some(t.plan_seq),
        "reserve_setpoints": command.then_some(t.reserve_setpoints),
        "setpoint_seq": seq(t.setpoint_seq),
        "commanded_rad": command.then_some(t.commanded)})
}

/// `deburr.Setpoint` of the setpoint a tick took, with the planner's figures.
pub fn setpoint_message(t: &Telemetry, ns: u64) -> Value {
    json!({"timestamp": stamp(ns), "seq": t.setpoint_seq, "joints_rad": t.setpoint_joints,
        "position_error_m": t.position_error_m, "orientation_error_rad": t.orientation_error_rad,
        "iterations": t.setpoint_iterations, "solve_ns": t.setpoint_solve_ns})
}

/// `deburr.Feedback` of a controller feedback, as the recorder writes it.
pub fn feedback_message(fb: &ControllerFeedback, ns: u64) -> Value {
    json!({"timestamp": stamp(ns), "last_consumed_seq": seq(fb.last_consumed_seq),
        "last_executed_seq": seq(fb.last_executed_seq), "consumed": fb.consumed,
        "underruns": fb.underruns, "tick": fb.tick,
        "state": fb.state().map_or("unknown".to_string(), |s| format!("{s:?}").to_lowercase()),
        "job_fingerprint": fb.job_fingerprint})
}
