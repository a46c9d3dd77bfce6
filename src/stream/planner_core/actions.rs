//! The planner core's vocabulary: its settings, what the loop tells it of a send, and what it
//! answers with (the next action, the operator's events).

use super::PlannerError;
use deburr_ipc::Setpoint;

/// How long a planner started beside a running controller waits for its feedback.
pub const START_GRACE_NS: u64 = 500_000_000;

/// The default low-water mark of the planner's queue of solved setpoints: half the lookahead,
/// rounded up.
pub const fn default_refill_below(lookahead: u64) -> u64 {
    if lookahead <= 1 {
        1
    } else {
        lookahead.div_ceil(2)
    }
}

/// The settings of a planner core.
#[derive(Clone, Debug)]
pub struct PlannerConfig {
    /// The setpoint service, for messages.
    pub service: String,
    /// Rows in the job.
    pub total_rows: u64,
    /// The job's fingerprint.
    pub fingerprint: u64,
    /// Capacity of the controller's ring.
    pub lookahead: u64,
    /// How long to wait for a controller (to connect, to consume, to take over), ns.
    pub controller_timeout_ns: u64,
    /// Start at this seq, flagged `stream_start`, whatever feedback says (`--resume-from`).
    pub resume_from: Option<u64>,
    /// The low-water mark (`--refill-below`, 1..=lookahead): once fewer solved setpoints than
    /// this wait to be sent, solve back up to `lookahead` in one burst (`lookahead`: one row
    /// after each send, as without bursts once the queue is full).
    pub refill_below: u64,
}

/// What came of a send.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SendOutcome {
    /// In the controller's ring.
    Delivered,
    /// No controller is connected (never was, or it left cleanly).
    NotConnected,
    /// The controller's process died while the send waited.
    ControllerGone,
    /// The ring stayed full for the send's whole wait: alive but not consuming.
    ControllerStalled,
}

/// What the loop should wait for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Waiting {
    /// At start: the connected controller's feedback (where the job is).
    StartFeedback,
    /// No controller is connected: connect and try the send again.
    Connection,
    /// A controller went away: report whether one is there ([`PlannerCore::on_presence`](super::PlannerCore::on_presence)).
    Successor,
    /// Everything is sent: the end of the job; report whether the controller is still there.
    EndOfJob,
}

/// What the loop should do next.
#[derive(Clone, Debug)]
pub enum PlannerAction {
    /// Plan `row` (seeking the source there if it is elsewhere) and hand it to
    /// [`PlannerCore::on_row`](super::PlannerCore::on_row). In a burst, these come one after the other.
    Plan {
        /// The row.
        row: u64,
        /// The first row of a burst (the loop warms the source up before it).
        first_of_burst: bool,
    },
    /// Stamp the publish time, send, and hand the outcome to [`PlannerCore::on_send`](super::PlannerCore::on_send).
    Send(Setpoint),
    /// Sleep a poll interval, then (as said) connect or report presence; read feedback.
    Wait(Waiting),
    /// The controller has executed the end of the job.
    Finished,
    /// Stop with this error.
    GiveUp(PlannerError),
}

/// Something the loop should tell the operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlannerEvent {
    /// Started beside a controller that is mid-job.
    Resumed {
        /// The first seq sent.
        seq: u64,
    },
    /// No controller connected yet.
    WaitingForController {
        /// The seq to send.
        seq: u64,
    },
    /// The ring stayed full for a whole send wait.
    ControllerStalled {
        /// The seq waiting to be sent.
        seq: u64,
    },
    /// The controller went away; waiting for a successor.
    ControllerWentAway {
        /// Where the successor starts.
        resume: u64,
    },
    /// Another controller took over (its feedback came before the old one was missed).
    ControllerTookOver {
        /// Where it starts.
        resume: u64,
    },
}
