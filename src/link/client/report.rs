//! What a run of the link reports: its counters (the report's [`LinkReport`]), histograms and
//! how it ended.

use crate::link::session::SessionState;
use crate::report::latency::Latencies;
pub use crate::report::{DriverCounts, LinkReport};
use fanuc_ucl::stmo::StmoStats;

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
