//! The recording file: an MCAP file (chunked, uncompressed, with its summary and indexes) with
//! one JSON-encoded channel per [`Topic`], written through a `.partial` file renamed into place
//! when it is finished, so a file that exists under its name is complete (a run killed without
//! a chance to finish leaves the `.partial`, readable up to its last chunk).

use super::schemas;
use mcap::records::MessageHeader;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// A recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created (before anything ran).
    #[error("cannot write the recording {path} (through {partial}): {source}; accepted: a .mcap file in a directory this process can write", path = .path.display(), partial = .partial.display())]
    Create {
        /// The file asked for.
        path: PathBuf,
        /// The `.partial` file written first.
        partial: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Writing to it failed (a full disk, a removed directory).
    #[error("writing the recording {path} failed: {reason}", path = .path.display())]
    Write {
        /// The file asked for.
        path: PathBuf,
        /// What the writer said (and the OS under it).
        reason: String,
    },
    /// The finished `.partial` could not be renamed into place.
    #[error("cannot rename the recording {partial} to {path}: {source}", path = .path.display(), partial = .partial.display())]
    Rename {
        /// The file asked for.
        path: PathBuf,
        /// The `.partial` file.
        partial: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
}

/// The channels of a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    /// `foxglove.JointStates` of what the arm is told, one a tick.
    Commanded,
    /// `foxglove.FrameTransforms` of the commanded arm's link frames.
    Transforms,
    /// `foxglove.SceneUpdate`: the block, its edges, the tool point and its trail.
    Scene,
    /// `foxglove.Log`: the run's events.
    Log,
    /// `deburr.Tick`: each tick.
    Tick,
    /// `deburr.Setpoint`: each setpoint taken.
    Setpoint,
    /// `deburr.Feedback`: each tick's feedback.
    Feedback,
    /// `deburr.Report`: the report, at the end.
    Report,
    /// `deburr.PlanRow`: a plan's rows (`plan --mcap`).
    PlanRow,
    /// `deburr.RobotStatus`: each robot status a linked tick answered.
    RobotStatus,
    /// `foxglove.JointStates` of the robot's reported joints.
    RobotJoints,
    /// `deburr.RobotCommand`: each command to the robot, in the controller's degrees.
    RobotCommand,
}

impl Topic {
    /// Every topic, in channel order.
    pub const ALL: [Topic; 12] = [
        Topic::Commanded,
        Topic::Transforms,
        Topic::Scene,
        Topic::Log,
        Topic::Tick,
        Topic::Setpoint,
        Topic::Feedback,
        Topic::Report,
        Topic::PlanRow,
        Topic::RobotStatus,
        Topic::RobotJoints,
        Topic::RobotCommand,
    ];

    /// The channel's topic name.
    pub const fn name(self) -> &'static str {
        match self {
            Topic::Commanded => "/joint_states",
            Topic::Transforms => "/tf",
            Topic::Scene => "/scene",
            Topic::Log => "/log",
            Topic::Tick => "/deburr/tick",
            Topic::Setpoint => "/deburr/setpoint",
            Topic::Feedback => "/deburr/feedback",
            Topic::Report => "/deburr/report",
            Topic::PlanRow => "/deburr/plan_row",
            Topic::RobotStatus => "/robot_link/status",
            Topic::RobotJoints => "/robot_link/joint_states",
            Topic::RobotCommand => "/robot_link/command",
        }
    }

    /// The channel's JSON schema (its `title` is the schema name Foxglove recognises).
    pub fn schema(self) -> Value {
        match self {
            Topic::Commanded => schemas::joint_states(),
            Topic::Transforms => schemas::frame_transforms(),
            Topic::Scene => schemas::scene_update(),
            Topic::Log => schemas::log(),
            Topic::Tick => schemas::tick(),
            Topic::Setpoint => schemas::setpoint(),
            Topic::Feedback => schemas::feedback(),
            Topic::Report => schemas::report(),
            Topic::PlanRow => schemas::plan_row(),
            Topic::RobotStatus => schemas::robot_status(),
            Topic::RobotJoints => schemas::joint_states(),
            Topic::RobotCommand => schemas::robot_command(),
        }
    }
}

/// Chunks are closed at this size: what the writer holds in memory at most (plus an index
/// entry per chunk).
const CHUNK_BYTES: u64 = 1 << 20;

/// An MCAP file being written.
pub struct RecordingFile {
    writer: mcap::Writer<BufWriter<File>>,
    channels: [u16; Topic::ALL.len()],
    path: PathBuf,
    partial: PathBuf,
    sequence: u32,
}

impl RecordingFile {
    /// Creates `path`'s `.partial` with the topics `topics` and the metadata record `deburr`
    /// (`metadata`); fails before anything runs when the file cannot be created.
    pub fn create(
        path: &Path,
        topics: &[Topic],
        metadata: BTreeMap<String, String>,
    ) -> Result<RecordingFile, RecordError> {
        let partial = crate::trj::partial_path(path);
        let file = File::create(&partial).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            partial: partial.clone(),
            source,
        })?;
        let write_err = |e| write_error(path, e);
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(CHUNK_BYTES))
            .profile("")
            .library(concat!("deburr ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(write_err)?;
        // The metadata first: writing it closes the open chunk, and a chunk closed before any
        // message (holding only the schemas and channels) is indexed as starting at time 0,
        // which viewers take as the recording's start (Lichtblick and Foxglove Studio then
        // refuse to preload a range of 56 years, and their plots stay empty).
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "deburr".into(),
                metadata,
            })
            .map_err(write_err)?;
        let mut channels = [0u16; Topic::ALL.len()];
        for &topic in topics {
            let schema = topic.schema();
            let name = schema["title"].as_str().expect("every schema has a title");
            let bytes = serde_json::to_vec(&schema).expect("a schema serialises");
            let schema_id = writer
                .add_schema(name, "jsonschema", &bytes)
                .map_err(write_err)?;
            channels[topic as usize] = writer
                .add_channel(schema_id, topic.name(), "json", &BTreeMap::new())
                .map_err(write_err)?;
        }
        Ok(RecordingFile {
            writer,
            channels,
            path: path.to_path_buf(),
            partial,
            sequence: 0,
        })
    }

    /// The file asked for.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes `message` on `topic` at `log_time_ns` (ns since the Unix epoch).
    pub fn write(
        &mut self,
        topic: Topic,
        log_time_ns: u64,
        message: &Value,
    ) -> Result<(), RecordError> {
        let data = message_bytes(topic, message);
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id: self.channels[topic as usize],
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(|e| write_error(&self.path, e))
    }

    /// Writes the summary, flushes and renames the file into place.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.writer
            .finish()
            .map_err(|e| write_error(&self.path, e))?;
        let mut inner = self.writer.into_inner();
        std::io::Write::flush(&mut inner)
            .and_then(|_| inner.get_ref().sync_all())
            .map_err(|e| write_error(&self.path, e.into()))?;
        drop(inner);
        std::fs::rename(&self.partial, &self.path).map_err(|source| RecordError::Rename {
            path: self.path.clone(),
            partial: self.partial.clone(),
            source,
        })
    }
}

fn write_error(path: &Path, e: mcap::McapError) -> RecordError {
    let mut reason = e.to_string();
    let mut cause = std::error::Error::source(&e);
    while let Some(c) = cause {
        reason.push_str(&format!(": {c}"));
        cause = c.source();
    }
    RecordError::Write {
        path: path.to_path_buf(),
        reason,
    }
}

/// A timestamp as Foxglove's schemas write it.
pub fn stamp(ns: u64) -> Value {
    serde_json::json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// Now, ns since the Unix epoch (the recording's time origin).
pub fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// `message` as the JSON bytes of a message on `topic`, in a recording or to a live viewer. A
/// field without a value is left out rather than sent as null: Lichtblick's and Foxglove
/// Studio's JSON-schema readers take one type a field (no ["integer", "null"]) and refuse the
/// whole channel otherwise. The report goes as it is.
pub fn message_bytes(topic: Topic, message: &Value) -> Vec<u8> {
    match message {
        Value::Object(fields) if topic != Topic::Report => {
            let present: BTreeMap<&String, &Value> =
                fields.iter().filter(|(_, v)| !v.is_null()).collect();
            serde_json::to_vec(&present)
        }
        _ => serde_json::to_vec(message),
    }
    .expect("a message serialises")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_chunk_is_indexed_at_its_messages_times_and_null_fields_are_left_out() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let metadata = BTreeMap::from([("kind".to_string(), "controller".to_string())]);
        let mut file = RecordingFile::create(&path, &Topic::ALL, metadata).unwrap();
        let t0 = 1_798_000_000_000_000_000u64;
        for i in 0..3 {
            let message = serde_json::json!({"timestamp": stamp(t0 + i), "i": i, "at_seq": null});
            file.write(Topic::Tick, t0 + i * 40_000_000, &message)
                .unwrap();
        }
        file.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::read::Summary::read(&bytes)
            .unwrap()
            .expect("a summary");
        assert!(!summary.chunk_indexes.is_empty());
        for chunk in &summary.chunk_indexes {
            assert!(
                chunk.message_start_time >= t0 && chunk.message_end_time >= t0,
                "a chunk indexed at {} .. {} (messages from {t0})",
                chunk.message_start_time,
                chunk.message_end_time
            );
        }
        assert_eq!(summary.stats.unwrap().message_start_time, t0);
        assert_eq!(summary.metadata_indexes.len(), 1);
        assert_eq!(summary.channels.len(), Topic::ALL.len());
        // A field without a value is left out (the viewers' schemas take one type a field).
        for message in mcap::MessageStream::new(&bytes).unwrap() {
            let v: Value = serde_json::from_slice(&message.unwrap().data).unwrap();
            assert!(v.get("i").is_some() && v.get("at_seq").is_none(), "{v}");
        }
    }
}
