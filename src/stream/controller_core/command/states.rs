//! What the commanded motion does at a tick ([`MotionState`]) and why it is brought to rest
//! ([`StopReason`]).

use super::super::super::gate::Rejection;

/// Why the commanded motion is brought to rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopReason {
    /// The stream ran dry: the reserve came down to the braking distance.
    Dry,
    /// A setpoint was refused.
    Refused {
        /// Its sequence number.
        seq: u64,
        /// Why.
        why: Rejection,
    },
    /// The planner ended the job with a failure marker at this seq.
    PlannerAborted {
        /// The marker's sequence number.
        seq: u64,
    },
    /// SIGINT or SIGTERM.
    Interrupted,
    /// The transport failed.
    TransportFailed,
    /// No setpoint for the idle timeout.
    IdleTimeout,
}

impl StopReason {
    /// A short code: `dry`, `refused`, `planner_aborted`, `interrupted`, `transport_failure`,
    /// `idle_timeout`.
    pub fn code(&self) -> &'static str {
        match self {
            StopReason::Dry => "dry",
            StopReason::Refused { .. } => "refused",
            StopReason::PlannerAborted { .. } => "planner_aborted",
            StopReason::Interrupted => "interrupted",
            StopReason::TransportFailed => "transport_failure",
            StopReason::IdleTimeout => "idle_timeout",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Dry => write!(f, "the stream ran dry"),
            StopReason::Refused { seq, why } => write!(f, "seq {seq} refused: {why}"),
            StopReason::PlannerAborted { seq } => {
                write!(f, "the planner ended the job at seq {seq}")
            }
            StopReason::Interrupted => write!(f, "stopped by a signal"),
            StopReason::TransportFailed => write!(f, "the transport failed"),
            StopReason::IdleTimeout => write!(f, "no setpoint for the idle timeout"),
        }
    }
}

/// What the commanded motion does at a tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum MotionState {
    /// Nothing taken yet.
    #[default]
    Idle,
    /// At rest on the first setpoint while the reserve fills.
    Filling,
    /// At the feed, or ramping to a new one.
    Running,
    /// Slowing to rest.
    Braking(StopReason),
    /// At rest after a stop.
    Held(StopReason),
    /// Ramping back up to the feed after a stop.
    Resuming,
    /// Slowing to rest on the job's last setpoint (the end of a job is a stop).
    Finishing,
    /// Slower than the feed for a while, rebuilding a reserve that lost setpoints.
    Recovering,
    /// On the job's last setpoint.
    AtEnd,
}

impl MotionState {
    /// Slowed by a stop: braking, or ramping back up after one.
    pub fn slowed(&self) -> bool {
        matches!(
            self,
            MotionState::Braking(_) | MotionState::Resuming | MotionState::Recovering
        )
    }

    /// Held at rest by a stop.
    pub fn held(&self) -> bool {
        matches!(self, MotionState::Held(_))
    }
}
