//! Why the link did not start, or refused the job or its approach: the link's errors, each
//! saying what was wrong and that nothing was commanded.

use super::address::STMO_PORT;
use std::net::IpAddr;

/// Why the link did not start, or refused the job. Nothing was commanded in any of these.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// A setting is out of range.
    #[error("{0}")]
    Options(String),
    /// The driver could not open its socket or thread.
    #[error("cannot open the Stream Motion link to {addr}:{STMO_PORT}: {detail}")]
    Connect {
        /// The robot's address.
        addr: IpAddr,
        /// What failed.
        detail: String,
    },
    /// No version reply to the start packet.
    #[error("no robot answered at {addr}:{STMO_PORT} within {secs} s (is the controller's Stream Motion program (J519) running, and the address right?)")]
    NoRobot {
        /// The robot's address.
        addr: IpAddr,
        /// How long we waited.
        secs: f64,
    },
    /// The limit tables did not all come in time.
    #[error("the robot's velocity/acceleration/jerk tables did not all arrive within {secs} s ({received} of 18 replies)")]
    LimitsTimeout {
        /// The bound.
        secs: f64,
        /// Replies that came.
        received: u64,
    },
    /// The robot's cycle could not be measured or does not match the one given.
    #[error("{0}")]
    Cycle(String),
    /// The robot does not take commands.
    #[error("the robot is not ready for commands (status bits {bits:#06b}: {why}); nothing was commanded")]
    NotReady {
        /// Its status bits.
        bits: u8,
        /// Which bit.
        why: &'static str,
    },
    /// The job's motion exceeds the limits.
    #[error(
        "the job is too fast for this robot; refused before the start, nothing was commanded: {0}"
    )]
    TooFast(String),
    /// The arm is farther from the job's start than the approach may go.
    #[error("the arm is too far from the job's first position to approach it (--max-approach-deg {max}): {distances}; nothing was commanded")]
    TooFar {
        /// The allowed distance.
        max: f64,
        /// Each joint's distance, in words.
        distances: String,
    },
    /// The approach router refused the approach (e.g. it collides).
    #[error("{0}; refused before the start, nothing was commanded")]
    ApproachRefused(String),
    /// The link thread ended unexpectedly.
    #[error("the link thread ended: {0}")]
    LinkThread(String),
}
