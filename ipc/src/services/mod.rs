//! The three iceoryx2 publish-subscribe services, each opened by exactly one function with its
//! one QoS, so that planner, controller and operator cannot disagree:
//!
//! * `<ns>/setpoints` ([`SetpointService`]): one planner publishes, one controller subscribes; the
//!   controller's buffer is the lookahead; no history; no overflow: a full buffer makes the
//!   planner's `send` wait (`RetryUntilDelivered`), bounded by a backpressure handler that also
//!   notices a controller that died.
//! * `<ns>/feedback` ([`FeedbackService`]): one controller publishes every tick; the planner (and
//!   observers) read the latest value; safe overflow; history 1 for late subscribers.
//! * `<ns>/feed` ([`FeedService`]): the operator's feed override; a few short-lived publishers
//!   (`deburr feed`, a pendant), the controller reads the latest value without blocking; safe
//!   overflow; history 1.
//! * `<ns>/telemetry` ([`TelemetryService`]): what each controller tick did, published by the
//!   controller's reporter thread (off the tick) for observers (`deburr monitor`); observers come
//!   and go, each buffers recent ticks, safe overflow, the publisher never waits; no history.
//!
//! `qos` holds the QoS tables, the one open function and the one port-creation helper (clean up
//! dead nodes once and retry when the slots are taken); `setpoints` and `feedback` hold each
//! service's ports. The QoS values are part of the controller contract
//! (docs/controller-contract.md): a controller that is not deburr's must use them exactly.

mod feed;
mod feedback;
mod qos;
mod setpoints;
mod telemetry;

pub use feed::{open_feed_service, FeedPublisher, FeedService, FeedSubscriber};
pub use feedback::{open_feedback_service, FeedbackPublisher, FeedbackService, FeedbackSubscriber};
pub use setpoints::{
    open_setpoint_service, SetpointPublisher, SetpointService, SetpointSubscriber,
};
pub use telemetry::{
    open_telemetry_service, TelemetryPublisher, TelemetryService, TelemetrySubscriber,
};

use core::time::Duration;

use iceoryx2::prelude::BackpressureStrategy;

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

// The QoS of both services, as constants so that the generated C header and Python module
// (`ipc/wire-gen`) carry the values this crate opens the services with.
/// Publishers of `<ns>/setpoints`: the one planner.
pub const SETPOINT_MAX_PUBLISHERS: usize = 1;
/// Subscribers of `<ns>/setpoints`: the one controller.
pub const SETPOINT_MAX_SUBSCRIBERS: usize = 1;
/// History of `<ns>/setpoints`: none (a late subscriber gets no old setpoints).
pub const SETPOINT_HISTORY_SIZE: usize = 0;
/// Setpoints a controller may hold borrowed at once.
pub const SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES: usize = 1;
/// `<ns>/setpoints` never overwrites an unread setpoint: a full buffer makes the planner wait.
pub const SETPOINT_SAFE_OVERFLOW: bool = false;
/// What the planner's publisher does on a full controller buffer: wait (bounded by its handler).
pub const SETPOINT_BACKPRESSURE: BackpressureStrategy = BackpressureStrategy::RetryUntilDelivered;
/// Publishers of `<ns>/feedback`: the one controller.
pub const FEEDBACK_MAX_PUBLISHERS: usize = 1;
/// Buffer of each `<ns>/feedback` subscriber: the latest feedback only.
pub const FEEDBACK_SUBSCRIBER_BUFFER_SIZE: usize = 1;
/// History of `<ns>/feedback`: the last feedback, delivered to a subscriber that comes later.
pub const FEEDBACK_HISTORY_SIZE: usize = 1;
/// Feedback samples a subscriber may hold borrowed at once.
pub const FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES: usize = 1;
/// `<ns>/feedback` overwrites an unread feedback with the newer one.
pub const FEEDBACK_SAFE_OVERFLOW: bool = true;
/// What the controller's feedback publisher does on a full subscriber buffer: never wait.
pub const FEEDBACK_BACKPRESSURE: BackpressureStrategy = BackpressureStrategy::DiscardData;
/// Publishers of `<ns>/feed`: operators' `deburr feed` runs or pendants (a killed one's slot is
/// reclaimed when the next one starts).
pub const FEED_MAX_PUBLISHERS: usize = 4;
/// Subscribers of `<ns>/feed`: the controller and an observer.
pub const FEED_MAX_SUBSCRIBERS: usize = 2;
/// Buffer of each `<ns>/feed` subscriber: the latest override only.
pub const FEED_SUBSCRIBER_BUFFER_SIZE: usize = 1;
/// History of `<ns>/feed`: the last override, for a subscriber that comes while its publisher lives.
pub const FEED_HISTORY_SIZE: usize = 1;
/// Feed samples a subscriber may hold borrowed at once.
pub const FEED_SUBSCRIBER_MAX_BORROWED_SAMPLES: usize = 1;
/// `<ns>/feed` overwrites an unread override with the newer one.
pub const FEED_SAFE_OVERFLOW: bool = true;
/// What a feed publisher does on a full subscriber buffer: never wait.
pub const FEED_BACKPRESSURE: BackpressureStrategy = BackpressureStrategy::DiscardData;
/// Publishers of `<ns>/telemetry`: the one controller (its reporter thread).
pub const TELEMETRY_MAX_PUBLISHERS: usize = 1;
/// Subscribers of `<ns>/telemetry`: observers (`deburr monitor`, tests), which come and go.
pub const TELEMETRY_MAX_SUBSCRIBERS: usize = 4;
/// Buffer of each `<ns>/telemetry` subscriber: the ticks of 2.5 s at 40 ms (an observer polling
/// every few ms sees every tick; one that stalls loses the oldest).
pub const TELEMETRY_SUBSCRIBER_BUFFER_SIZE: usize = 64;
/// History of `<ns>/telemetry`: none (an observer sees the ticks after it subscribed).
pub const TELEMETRY_HISTORY_SIZE: usize = 0;
/// Telemetry samples a subscriber may hold borrowed at once.
pub const TELEMETRY_SUBSCRIBER_MAX_BORROWED_SAMPLES: usize = 1;
/// `<ns>/telemetry` overwrites the oldest unread sample with the newest.
pub const TELEMETRY_SAFE_OVERFLOW: bool = true;
/// What the telemetry publisher does on a full subscriber buffer: never wait.
pub const TELEMETRY_BACKPRESSURE: BackpressureStrategy = BackpressureStrategy::DiscardData;
/// Samples a publisher of any service may hold loaned at once.
pub const PUBLISHER_MAX_LOANED_SAMPLES: usize = 1;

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
    /// An operator's feed override (`deburr feed`, a pendant).
    Operator,
}

impl Role {
    /// The role as a word for messages.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Planner => "planner",
            Role::Controller => "controller",
            Role::Observer => "observer",
            Role::Operator => "operator",
        }
    }
}
