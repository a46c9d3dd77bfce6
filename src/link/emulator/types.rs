//! The emulator's settings, its faults and its report.

use crate::kinematics::JOINTS;
use crate::link::limits::MaxRatios;
use serde::Serialize;
use std::time::Duration;

/// Which statuses the emulator leaves unsent (they still count as announced): a test of the
/// client's recovery from lost packets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DropRule {
    /// Every `n`-th status (sequence numbers n, 2n, ...).
    Every(u32),
    /// `count` statuses in a row from sequence `from`.
    Burst {
        /// First sequence number dropped.
        from: u32,
        /// How many in a row.
        count: u32,
    },
}

impl DropRule {
    /// Parses `EVERY` or `FROM:COUNT` (positive integers).
    pub fn parse(text: &str) -> Result<DropRule, String> {
        let number = |s: &str, what: &str| -> Result<u32, String> {
            match s.trim().parse::<u32>() {
                Ok(n) if n > 0 => Ok(n),
                _ => Err(format!(
                    "`{text}`: {what} `{s}` is not a whole number above 0; accepted: EVERY (drop every EVERY-th status) or FROM:COUNT (drop COUNT statuses from sequence FROM)"
                )),
            }
        };
        match text.split_once(':') {
            None => Ok(DropRule::Every(number(text, "EVERY")?)),
            Some((from, count)) => Ok(DropRule::Burst {
                from: number(from, "FROM")?,
                count: number(count, "COUNT")?,
            }),
        }
    }

    pub(super) fn drops(&self, seq: u32) -> bool {
        match *self {
            DropRule::Every(n) => seq.is_multiple_of(n),
            DropRule::Burst { from, count } => seq >= from && seq - from < count,
        }
    }
}

/// How the emulated robot is set up.
#[derive(Clone, Debug)]
pub struct EmulatorConfig {
    /// The interpolation cycle (8 ms by default; 4 or 2 ms when configured).
    pub cycle: Duration,
    /// `$STMO.$START_MOVE`: commands queued before the robot starts moving (1..=10).
    pub start_move: u32,
    /// Statuses not sent.
    pub drops: Vec<DropRule>,
    /// Where the arm stands at power-on, in the controller's joint degrees.
    pub start_deg: [f64; JOINTS],
    /// The cycle (sequence number) at which an e-stop is pressed, if any.
    pub estop_at: Option<u32>,
}

/// One fault the robot raised.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fault {
    /// `MOTN-603` and the like (see the module docs).
    pub code: &'static str,
    /// The cycle (status sequence number) it happened at.
    pub cycle: u64,
    /// What happened, in words.
    pub detail: String,
}

/// What the emulator saw, written as the JSON report of `deburr robot-sim --report`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EmulatorReport {
    /// Statuses announced (cycles run while a session was open), dropped ones included.
    pub cycles: u64,
    /// Motion commands accepted into the queue.
    pub commands: u64,
    /// Faults, in the order raised (the first stops the robot; later ones of the same cycle
    /// are listed too).
    pub faults: Vec<Fault>,
    /// Largest velocity, acceleration and jerk ratios (measured / limit) of the executed motion.
    pub max_ratio: MaxRatios,
    /// The command flagged last-data was executed.
    pub finished: bool,
    /// Commands executed (one per cycle once moving).
    pub executed: u64,
    /// Statuses left unsent by `--drop-status`.
    pub statuses_dropped: u64,
    /// Datagrams from another address or port than the client's, ignored.
    pub foreign_packets: u64,
    /// Datagrams that were not a Stream Motion packet, or not valid at that moment, ignored.
    pub unexpected_packets: u64,
    /// Commands that arrived after last-data or after a fault, ignored.
    pub commands_after_end: u64,
    /// Version requests answered.
    pub version_requests: u64,
    /// Velocity / acceleration / jerk table requests answered.
    pub limit_table_requests: u64,
    /// Command-position requests, left unanswered (not emulated).
    pub position_requests: u64,
    /// Deepest the command queue got.
    pub max_queue_depth: u64,
    /// The client's address, once a start packet came.
    pub client: Option<String>,
    /// The cycle of the first command, if any.
    pub first_command_cycle: Option<u64>,
    /// The cycle an e-stop was pressed at, if any.
    pub estop_cycle: Option<u64>,
    /// `$STMO.$START_MOVE` of this robot.
    pub start_move: u32,
    /// Interpolation cycle in ms.
    pub cycle_ms: f64,
    /// Protocol version reported.
    pub protocol_version: u32,
    /// How the session ended.
    pub ending: String,
    /// Cycles the UDP loop started more than half a cycle late (host scheduling; the emulator's
    /// clock then slips rather than bursts, so no cycle is shorter than the others).
    pub late_cycles: u64,
}
