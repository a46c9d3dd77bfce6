//! Reading a recording back (`deburr check RUN.mcap`, `deburr plot ... RUN.mcap`): the rows
//! the controller took (`/deburr/setpoint`) or the plan's rows (`/deburr/plan_row`) as a
//! trajectory at the plan's dt, what the arm was told and each tick's feed, scale, reserve and
//! lateness (`/deburr/tick`), and the report at the end (`/deburr/report`).

use super::file::Topic;
use crate::kinematics::Joints;
use crate::trj::Trajectory;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read the recording {path}: {source}", path = .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// It is not a well-formed MCAP file.
    #[error("{path} is not a readable MCAP recording: {reason}", path = .path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What the reader said.
        reason: String,
    },
    /// A message of deburr's channels is not what deburr writes.
    #[error("{path}: message {index} on {topic} is malformed: {reason}; expected deburr's own recording (deburr demo/controller/soak --record FILE.mcap, or deburr plan --mcap FILE)", path = .path.display())]
    Message {
        /// The file.
        path: PathBuf,
        /// The channel.
        topic: &'static str,
        /// Its message's index on the channel, from 0.
        index: usize,
        /// What was wrong.
        reason: String,
    },
    /// It has no rows to read (neither setpoints taken nor plan rows).
    #[error("{path} holds no setpoints and no plan rows (channels {} or {}); is it deburr's recording?", Topic::Setpoint.name(), Topic::PlanRow.name(), path = .path.display())]
    NoRows {
        /// The file.
        path: PathBuf,
    },
}

/// What a recording holds, read back.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The `deburr` metadata record (kind, robot, dt_s, period_ns, feed_mm_s or points_per_edge, rows_per_turn, ...).
    pub metadata: BTreeMap<String, String>,
    /// The setpoints taken, in order (a controller's), or the plan's rows (a plan's), at
    /// the plan's dt.
    pub rows: Trajectory,
    /// Their sequence numbers (row numbers for a plan).
    pub seqs: Vec<u64>,
    /// What the arm was told, one per tick with a command (empty for a plan).
    pub commanded: Vec<Joints>,
    /// The commanded motion's time between two commands, s (the median step of the ticks'
    /// motion clock: the plan's period, or a robot's cycle; 0 without commands).
    pub commanded_dt_s: f64,
    /// Each tick's figures, in order (empty for a plan).
    pub ticks: Vec<TickSample>,
    /// With a robot attached: each robot status a tick answered, as its cycle counter and its
    /// joints in the controller's degrees.
    pub robot_statuses: Vec<(u32, [f64; 6])>,
    /// With a robot attached: each command to the robot, the controller's degrees.
    pub robot_commands: Vec<[f64; 6]>,
    /// The report written at the end, if the run got there.
    pub report: Option<Value>,
}

/// One tick of a run as the recording has it (for `plot feed`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickSample {
    /// The commanded motion's clock, s.
    pub time_s: f64,
    /// Wake-up minus deadline, ns.
    pub lateness_ns: u64,
    /// The feed aimed at, %.
    pub feed_percent: u8,
    /// The time scale (the feed in normal running, 0 at rest), once commanding.
    pub scale: Option<f64>,
    /// Setpoints taken ahead of the commanded position (the braking reserve), once commanding.
    pub reserve_setpoints: Option<f64>,
}

fn joints_of(v: &Value) -> Option<Joints> {
    let a = v.as_array().filter(|a| a.len() == 6)?;
    let q: Option<Vec<f64>> = a.iter().map(Value::as_f64).collect();
    Some(Joints::from_column_slice(&q?))
}

/// Reads the recording at `path`.
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mcap_err = |e: mcap::McapError| ReadError::Mcap {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let mut metadata = BTreeMap::new();
    for record in mcap::read::LinearReader::new(&bytes).map_err(mcap_err)? {
        if let mcap::records::Record::Metadata(m) = record.map_err(mcap_err)? {
            if m.name == "deburr" {
                metadata = m.metadata;
            }
        }
    }
    let mut out = Recording {
        metadata,
        rows: Trajectory {
            dt: 0.0,
            rows: Vec::new(),
        },
        seqs: Vec::new(),
        commanded: Vec::new(),
        commanded_dt_s: 0.0,
        ticks: Vec::new(),
        robot_statuses: Vec::new(),
        robot_commands: Vec::new(),
        report: None,
    };
    let mut counts: BTreeMap<&'static str, usize> = BTreeMap::new();
    let mut command_times: Vec<u64> = Vec::new();
    for message in mcap::MessageStream::new(&bytes).map_err(mcap_err)? {
        let message = message.map_err(mcap_err)?;
        let Some(topic) = Topic::ALL
            .into_iter()
            .find(|t| t.name() == message.channel.topic)
        else {
            continue;
        };
        let index = counts.entry(topic.name()).or_default();
        let bad = |reason: String| ReadError::Message {
            path: path.to_path_buf(),
            topic: topic.name(),
            index: *index,
            reason,
        };
        let v: Value = serde_json::from_slice(&message.data).map_err(|e| bad(e.to_string()))?;
        match topic {
            Topic::Setpoint | Topic::PlanRow => {
                let q = joints_of(&v["joints_rad"])
                    .ok_or_else(|| bad("joints_rad is not 6 numbers".into()))?;
                let key = if topic == Topic::Setpoint {
                    "seq"
                } else {
                    "row"
                };
                let seq = v[key]
                    .as_u64()
                    .ok_or_else(|| bad(format!("{key} is not a whole number")))?;
                out.rows.rows.push(q);
                out.seqs.push(seq);
            }
            Topic::Tick => {
                if !v["commanded_rad"].is_null() {
                    let q = joints_of(&v["commanded_rad"])
                        .ok_or_else(|| bad("commanded_rad is not 6 numbers or null".into()))?;
                    out.commanded.push(q);
                    command_times.push(v["motion_time_ns"].as_u64().unwrap_or(0));
                }
                let number = |key: &str| {
                    v[key]
                        .as_u64()
                        .ok_or_else(|| bad(format!("{key} is not a whole number")))
                };
                out.ticks.push(TickSample {
                    time_s: number("motion_time_ns")? as f64 / 1e9,
                    lateness_ns: number("lateness_ns")?,
                    feed_percent: number("feed_percent")?.min(255) as u8,
                    scale: v["scale"].as_f64(),
                    reserve_setpoints: v["reserve_setpoints"].as_f64(),
                });
            }
            Topic::RobotStatus | Topic::RobotCommand => {
                let deg = joints_of(&v["joints_deg"])
                    .ok_or_else(|| bad("joints_deg is not 6 numbers".into()))?;
                let deg: [f64; 6] = std::array::from_fn(|i| deg[i]);
                if topic == Topic::RobotCommand {
                    out.robot_commands.push(deg);
                } else {
                    let seq = v["seq"]
                        .as_u64()
                        .and_then(|s| u32::try_from(s).ok())
                        .ok_or_else(|| bad("seq is not a 32-bit whole number".into()))?;
                    out.robot_statuses.push((seq, deg));
                }
            }
            Topic::Report => out.report = Some(v),
            _ => {}
        }
        *index += 1;
    }
    if out.rows.rows.is_empty() {
        return Err(ReadError::NoRows {
            path: path.to_path_buf(),
        });
    }
    let mut steps: Vec<u64> = command_times
        .windows(2)
        .map(|w| w[1].saturating_sub(w[0]))
        .filter(|&d| d > 0)
        .collect();
    steps.sort_unstable();
    out.commanded_dt_s = steps.get(steps.len() / 2).map_or(0.0, |&d| d as f64 / 1e9);
    let period_s = out
        .metadata
        .get("period_ns")
        .and_then(|p| p.parse::<f64>().ok())
        .map(|ns| ns / 1e9);
    out.rows.dt = out
        .metadata
        .get("dt_s")
        .and_then(|d| d.parse().ok())
        .or(period_s)
        .unwrap_or(0.04);
    Ok(out)
}
