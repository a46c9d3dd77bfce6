//! What a run of the link reports: its counters ([`LinkReport`], the `link` section of a
//! controller report reads them), histograms and how it ended.

use crate::latency::{Latencies, LatencySummary};
use crate::link::limits::MaxRatios;
use crate::link::session::SessionState;
use fanuc_ucl::stmo::StmoStats;
use serde::{Deserialize, Serialize};

/// What the link thread found that ended the stream (besides the session's own ending).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkEnd {
    /// Sends failed several cycles in a row (fanuc_ucl marked the connection errored).
    SendFailed,
    /// The driver's I/O thread is gone.
    DriverGone,
    /// The driver's queue ran empty mid-stream and it held the arm dead for a cycle.
    FellBehind {
        /// Hold fillers sent mid-stream.
        fillers: u64,
    },
}

impl std::fmt::Display for LinkEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkEnd::SendFailed => write!(f, "commands could not be sent to the robot (several cycles in a row)"),
            LinkEnd::DriverGone => write!(f, "the Stream Motion driver's I/O thread ended"),
            LinkEnd::FellBehind { fillers } => write!(
                f,
                "the link fell behind the robot: the driver held the arm dead for {fillers} cycle(s) (its queue ran empty mid-stream)"
            ),
        }
    }
}

impl From<StmoStats> for DriverCounts {
    fn from(s: StmoStats) -> Self {
        DriverCounts {
            lost_statuses: s.lost_statuses,
            missed_status_cycles: s.missed_status_cycles,
            catchup_commands: s.catchup_commands,
            stale_statuses: s.stale_statuses,
            mid_stream_fillers: s.mid_stream_fillers,
            idle_holds: s.idle_holds,
            underruns: s.underruns,
            send_failures: s.send_failures,
            overflow_skips: s.overflow_skips,
            send_retries: s.send_retries,
        }
    }
}

/// How a run ended.
pub struct LinkOutcome {
    /// The session's final state (Finished, or Stopped with the reason).
    pub state: SessionState,
    /// What the link thread found, if it ended the stream.
    pub link_end: Option<LinkEnd>,
    /// Counters and histograms.
    pub report: LinkReport,
    /// The turnaround histogram.
    pub turnaround: Latencies,
    /// The status inter-arrival histogram.
    pub cycle_time: Latencies,
    /// The status-to-queued histogram.
    pub status_to_queued: Latencies,
}

impl LinkOutcome {
    /// The job's last position was executed.
    pub fn finished(&self) -> bool {
        self.state == SessionState::Finished && self.link_end.is_none()
    }
}

/// The link's counters and histograms, for the report.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkReport {
    /// Stream Motion protocol version the robot reported.
    pub protocol_version: u32,
    /// The robot's cycle, microseconds.
    pub cycle_us: u64,
    /// `$START_MOVE` told to the driver.
    pub start_move: u8,
    /// Commands kept ahead.
    pub lead: u32,
    /// Robot cycles the session saw (statuses, in order).
    pub robot_cycles: u64,
    /// Statuses lost (gaps in the sequence).
    pub statuses_lost: u64,
    /// Statuses that came out of date.
    pub statuses_stale: u64,
    /// Positions produced (approach and job).
    pub commands: u64,
    /// Of those, the approach's.
    pub approach_cycles: u64,
    /// The approach's route and smallest clearance, when a router chose it (the collision
    /// check of `deburr controller --robot-link`).
    #[serde(default)]
    pub approach: Option<crate::link::approach::ApproachSummary>,
    /// Motion commands on the wire (the driver's refills and fillers included).
    pub commands_sent: u64,
    /// The driver's counters.
    pub driver: DriverCounts,
    /// Largest velocity, acceleration and jerk ratios of the commanded motion (against the
    /// tighter of robot and model limits, at the robot's cycle).
    pub commanded_max_ratio: MaxRatios,
    /// Status received to the command for its cycle sent, ns.
    pub turnaround_ns: LatencySummary,
    /// Status inter-arrival (the robot's cycle as seen here), ns.
    pub cycle_time_ns: LatencySummary,
    /// Status received to the command it made queued in the driver (the whole path through
    /// the tick, its source (the controller core) and the link thread), ns. The command sent in
    /// answer to a status was queued `lead` cycles before (`turnaround_ns`).
    #[serde(default)]
    pub status_to_queued_ns: LatencySummary,
    /// Heap allocations on the tick thread after warm-up (None without the counting allocator).
    pub tick_allocations: Option<u64>,
    /// POSIX mutex locks on the tick thread after warm-up (`crate::lock_count`; should be 0).
    #[serde(default)]
    pub tick_locks: Option<u64>,
    /// The longest the tick thread went between two wake-ups, microseconds: at most a cycle or
    /// an eighth of the silence timeout when the host runs it; tens of ms when the host paused
    /// the process (a robot then faults: its queue holds START_MOVE cycles).
    #[serde(default)]
    pub tick_longest_pause_us: u64,
    /// Why the tick's SCHED_FIFO was refused, if it was asked for and refused.
    pub rt_refused: Option<String>,
    /// The job's last position was executed.
    pub finished: bool,
    /// How the link ended, in words.
    pub ending: String,
}

/// `fanuc_ucl`'s driver counters that matter here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DriverCounts {
    /// Statuses it never received.
    pub lost_statuses: u64,
    /// Cycles it did not answer one by one.
    pub missed_status_cycles: u64,
    /// Commands it sent to refill lost cycles.
    pub catchup_commands: u64,
    /// Statuses it ignored as stale.
    pub stale_statuses: u64,
    /// Hold fillers mid-stream (the queue ran empty: a dead stop).
    pub mid_stream_fillers: u64,
    /// Hold fillers outside a stream.
    pub idle_holds: u64,
    /// Times it believes the robot's queue ran dry.
    pub underruns: u64,
    /// Sends that failed.
    pub send_failures: u64,
    /// Cycles it left unanswered because it believed the robot's queue full.
    pub overflow_skips: u64,
    /// Sends it retried.
    pub send_retries: u64,
}
