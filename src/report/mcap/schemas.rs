//! The JSON schemas of a recording's channels: Foxglove's well-known schemas where one fits
//! (`foxglove.JointStates`, `foxglove.FrameTransforms`, `foxglove.SceneUpdate`,
//! `foxglove.Log`: their names are what Foxglove recognises; the fields written here are the
//! subset deburr fills, as Foxglove's schema reference defines them) and deburr's own where none
//! does (`deburr.Tick`, `deburr.Setpoint`, `deburr.Feedback`, `deburr.Report`).

use serde_json::{json, Value};

fn time() -> Value {
    json!({"type": "object", "title": "time", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
        "required": ["sec", "nsec"]})
}

fn duration() -> Value {
    json!({"type": "object", "title": "duration", "properties": {
        "sec": {"type": "integer"},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
        "required": ["sec", "nsec"]})
}

fn xyz(title: &str) -> Value {
    json!({"title": title, "type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
        "required": ["x", "y", "z"]})
}

fn quaternion() -> Value {
    json!({"title": "foxglove.Quaternion", "type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"},
        "w": {"type": "number"}}, "required": ["x", "y", "z", "w"]})
}

fn color() -> Value {
    json!({"title": "foxglove.Color", "type": "object", "properties": {
        "r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"},
        "a": {"type": "number"}}, "required": ["r", "g", "b", "a"]})
}

fn pose() -> Value {
    json!({"title": "foxglove.Pose", "type": "object", "properties": {
        "position": xyz("foxglove.Vector3"), "orientation": quaternion()},
        "required": ["position", "orientation"]})
}

fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

/// `foxglove.JointStates`: a timestamp and each joint's name and position (rad).
pub fn joint_states() -> Value {
    json!({"title": "foxglove.JointStates", "type": "object", "properties": {
        "timestamp": time(),
        "joints": array(json!({"title": "foxglove.JointState", "type": "object", "properties": {
            "name": {"type": "string"}, "position": {"type": "number"},
            "velocity": {"type": "number"}}, "required": ["name"]}))},
        "required": ["timestamp", "joints"]})
}

/// `foxglove.FrameTransforms`: the arm's link frames, each in its parent.
pub fn frame_transforms() -> Value {
    json!({"title": "foxglove.FrameTransforms", "type": "object", "properties": {
        "transforms": array(json!({"title": "foxglove.FrameTransform", "type": "object",
            "properties": {"timestamp": time(), "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"}, "translation": xyz("foxglove.Vector3"),
                "rotation": quaternion()},
            "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation",
                "rotation"]}))},
        "required": ["transforms"]})
}

/// `foxglove.SceneUpdate`: entities of spheres and lines (the block, its edges, the tool).
pub fn scene_update() -> Value {
    let sphere = json!({"title": "foxglove.SpherePrimitive", "type": "object", "properties": {
        "pose": pose(), "size": xyz("foxglove.Vector3"), "color": color()},
        "required": ["pose", "size", "color"]});
    let line = json!({"title": "foxglove.LinePrimitive", "type": "object", "properties": {
        "type": {"title": "foxglove.LineType", "oneOf": [
            {"title": "LINE_STRIP", "const": 0}, {"title": "LINE_LOOP", "const": 1},
            {"title": "LINE_LIST", "const": 2}]},
        "pose": pose(), "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"},
        "points": array(xyz("foxglove.Point3")), "color": color(), "colors": array(color()),
        "indices": array(json!({"type": "integer", "minimum": 0}))},
        "required": ["type", "pose", "thickness", "scale_invariant", "points", "color", "colors",
            "indices"]});
    let none = array(json!({"type": "object"}));
    json!({"title": "foxglove.SceneUpdate", "type": "object", "properties": {
        "deletions": array(json!({"title": "foxglove.SceneEntityDeletion", "type": "object",
            "properties": {"timestamp": time(), "type": {"type": "integer"}, "id": {"type": "string"}},
            "required": ["timestamp", "type", "id"]})),
        "entities": array(json!({"title": "foxglove.SceneEntity", "type": "object", "properties": {
            "timestamp": time(), "frame_id": {"type": "string"}, "id": {"type": "string"},
            "lifetime": duration(), "frame_locked": {"type": "boolean"},
            "metadata": array(json!({"title": "foxglove.KeyValuePair", "type": "object",
                "properties": {"key": {"type": "string"}, "value": {"type": "string"}},
                "required": ["key", "value"]})),
            "arrows": none, "cubes": none, "spheres": array(sphere), "cylinders": none,
            "lines": array(line), "triangles": none, "texts": none, "models": none},
            "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata",
                "arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
                "models"]}))},
        "required": ["deletions", "entities"]})
}

/// `foxglove.Log`: the run's events in words (feed changes, refusals, stops, the ending).
pub fn log() -> Value {
    json!({"title": "foxglove.Log", "type": "object", "properties": {
        "timestamp": time(),
        "level": {"title": "foxglove.LogLevel", "oneOf": [
            {"title": "UNKNOWN", "const": 0}, {"title": "DEBUG", "const": 1},
            {"title": "INFO", "const": 2}, {"title": "WARNING", "const": 3},
            {"title": "ERROR", "const": 4}, {"title": "FATAL", "const": 5}]},
        "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0}},
        "required": ["timestamp", "level", "message", "name", "file", "line"]})
}

fn joints_rad(what: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6,
        "description": format!("{what}, the model's DH angles J1..J6, rad")})
}

fn integer(description: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "description": description})
}

/// `deburr.Tick`: what one controller tick did; `scale` .. `reserve_setpoints` and
/// `commanded_rad` are absent before the first command, `rejected` without a refusal.
pub fn tick() -> Value {
    json!({"title": "deburr.Tick", "type": "object", "properties": {
        "timestamp": time(),
        "tick": integer("tick number from 0 (skipped periods count)"),
        "lateness_ns": integer("wake-up minus deadline, ns"),
        "skipped": integer("ticks skipped before this one (their deadlines had passed when the loop asked)"),
        "motion_time_ns": integer("the commanded motion's clock, ns"),
        "motion": {"type": "string", "description": "what the commanded motion does"},
        "feed_percent": integer("the feed aimed at, %"),
        "feed_changed": {"type": "boolean"}, "feed_reached": {"type": "boolean"},
        "scale": {"type": "number", "description": "the time scale (the feed in normal running, 0 at rest)"},
        "plan_seq": {"type": "number", "description": "where in the plan the command is, in setpoints"},
        "at_seq": {"type": "integer", "description": "the last consumed setpoint the motion has reached"},
        "reserve_setpoints": {"type": "number", "description": "setpoints taken ahead of the commanded position (the braking reserve)"},
        "underrun": {"type": "boolean"}, "feedback_hold": {"type": "boolean"},
        "duplicates": integer("duplicates dropped this tick"),
        "rejected": {"type": "object", "properties": {
            "seq": {"type": "integer"}, "why": {"type": "string"}}},
        "commanded_rad": joints_rad("what the arm is told")},
        "required": ["timestamp", "tick", "lateness_ns", "motion", "feed_percent"]})
}

/// `deburr.Setpoint`: a setpoint the controller took, with the planner's figures.
pub fn setpoint() -> Value {
    json!({"title": "deburr.Setpoint", "type": "object", "properties": {
        "timestamp": time(), "seq": integer("sequence number"), "turn": integer("turn"),
        "edge": integer("edge within the turn"), "index_in_edge": integer("row within the edge"),
        "joints_rad": joints_rad("the setpoint's joints"),
        "position_error_m": {"type": "number", "description": "the planner's reach position error, m"},
        "orientation_error_rad": {"type": "number", "description": "the planner's reach orientation error, rad"},
        "iterations": integer("reach iterations (0 for a replayed file)"),
        "solve_ns": integer("the reach's solve time, ns"),
        "age_ns": integer("consumption minus publish time, ns"),
        "end_of_job": {"type": "boolean"}},
        "required": ["timestamp", "seq", "joints_rad", "position_error_m", "orientation_error_rad",
            "iterations", "solve_ns"]})
}

/// `deburr.Feedback`: the feedback a tick handed to the feedback thread to publish.
pub fn feedback() -> Value {
    json!({"title": "deburr.Feedback", "type": "object", "properties": {
        "timestamp": time(),
        "last_consumed_seq": {"type": "integer"},
        "last_executed_seq": {"type": "integer"},
        "consumed": integer("setpoints consumed so far"),
        "underruns": integer("underruns so far"), "tick": integer("tick"),
        "state": {"type": "string", "description": "waiting, running, holding or finished"},
        "job_fingerprint": {"type": "integer"}},
        "required": ["timestamp", "consumed", "state"]})
}

/// `deburr.Report`: the report at the end: a run's (the controller's JSON report, as
/// `--report` writes it, docs/streaming.md) or a plan's summary (as `plan --report` writes it).
pub fn report() -> Value {
    json!({"title": "deburr.Report", "type": "object",
        "description": "the controller's report (--report) or the plan's summary (plan --report)",
        "properties": {"finished": {"type": "boolean"}, "ending": {"type": "string"},
            "ending_code": {"type": "string"}, "histograms": {"type": "object"}}})
}

/// `deburr.PlanRow`: a row of a plan (`plan --mcap`), with the reach's figures.
pub fn plan_row() -> Value {
    json!({"title": "deburr.PlanRow", "type": "object", "properties": {
        "timestamp": time(), "row": integer("row from 0"),
        "joints_rad": joints_rad("the row's joints"),
        "position_error_m": {"type": "number"}, "orientation_error_rad": {"type": "number"},
        "iterations": integer("reach iterations"), "solve_ns": integer("solve time, ns"),
        "status": {"type": "string"}},
        "required": ["timestamp", "row", "joints_rad"]})
}

fn controller_deg(what: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6,
        "description": format!("{what}, the controller's degrees J1..J6 (J3 from the ground on a FANUC)")})
}

/// `deburr.RobotStatus`: a robot's Stream Motion status, as a linked tick answered it.
pub fn robot_status() -> Value {
    json!({"title": "deburr.RobotStatus", "type": "object", "properties": {
        "timestamp": time(), "seq": integer("the robot's cycle counter"),
        "bits": integer("status bits"), "ready_for_commands": {"type": "boolean"},
        "sysrdy": {"type": "boolean", "description": "clear: an e-stop"},
        "in_motion": {"type": "boolean"},
        "joints_deg": controller_deg("the robot's joint positions"),
        "received_unix_ns": integer("receive time, ns since the Unix epoch")},
        "required": ["timestamp", "seq", "bits", "joints_deg"]})
}

/// `deburr.RobotCommand`: a command to the robot.
pub fn robot_command() -> Value {
    json!({"title": "deburr.RobotCommand", "type": "object", "properties": {
        "timestamp": time(), "joints_deg": controller_deg("the commanded position")},
        "required": ["timestamp", "joints_deg"]})
}
