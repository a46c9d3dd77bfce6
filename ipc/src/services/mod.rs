//! The two iceoryx2 publish-subscribe services, each opened by exactly one function with its one
//! QoS, so that planner and controller cannot disagree:
//!
//! * `<ns>/setpoints` ([`SetpointService`]): one planner publishes, one controller subscribes; the
//!   controller's buffer is the lookahead; no history; no overflow: a full buffer makes the
//!   planner's `send` wait (`RetryUntilDelivered`), bounded by a backpressure handler that also
//!   notices a controller that died.
//! * `<ns>/feedback` ([`FeedbackService`]): one controller publishes every tick; the planner (and
//!   observers) read the latest value; safe overflow; history 1 for late subscribers.
//!
//! `qos` holds both QoS tables, the one open function and the one port-creation helper (clean up
//! dead nodes once and retry when the slots are taken); `setpoints` and `feedback` hold each
//! service's ports. The QoS values are part of the controller contract
//! (docs/controller-contract.md): a controller that is not deburr's must use them exactly.

mod feedback;
mod qos;
mod setpoints;

pub use feedback::{open_feedback_service, FeedbackPublisher, FeedbackService, FeedbackSubscriber};
pub use setpoints::{
    open_setpoint_service, SetpointPublisher, SetpointService, SetpointSubscriber,
};

use core::time::Duration;

/// Default lookahead: capacity of the controller's setpoint buffer.
pub const DEFAULT_LOOKAHEAD: usize = 64;
/// Largest accepted lookahead.
pub const MAX_LOOKAHEAD: usize = 16_384;
/// Default bound of one `send` wait on a full controller buffer.
pub const DEFAULT_MAX_SEND_WAIT: Duration = Duration::from_secs(1);
/// How often a waiting `send` checks whether the controller's process is still alive.
pub const LIVENESS_CHECK_INTERVAL: Duration = Duration::from_millis(50);
/// Most nodes that may attach to one service (planner, controller, observers, dead leftovers).
pub const MAX_NODES_PER_SERVICE: usize = 8;
/// Most subscribers of the feedback service (the planner plus observers).
pub const MAX_FEEDBACK_SUBSCRIBERS: usize = 4;

/// Which process opens a service: words the error messages, and a planner checks the buffer of
/// every controller connected to the setpoint service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The planner (setpoint publisher, feedback subscriber).
    Planner,
    /// The controller (setpoint subscriber, feedback publisher).
    Controller,
    /// Any other reader (monitoring, tests).
    Observer,
}

impl Role {
    /// The role as a word for messages.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Planner => "planner",
            Role::Controller => "controller",
            Role::Observer => "observer",
        }
    }
}
