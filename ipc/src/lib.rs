//! `deburr-ipc`: the wire types of the deburr setpoint stream and the functions that open its
//! iceoryx2 services with one agreed QoS, so that planner and controller cannot disagree.
//!
//! This crate owns: the shared-memory layout of [`Setpoint`], [`ControllerFeedback`],
//! [`FeedOverride`] and [`Telemetry`] (the public module [`wire`], which the C and Python
//! generators read in full), the service names under a [`Namespace`], the iceoryx2 config and
//! node set-up ([`build_config`], [`create_node`]), the four services and their ports
//! ([`open_setpoint_service`], [`open_feedback_service`], [`open_feed_service`],
//! [`open_telemetry_service`], with the QoS values they are opened with), the monotonic clock both processes stamp messages with
//! ([`monotonic_ns`], [`Ticker`]), and its error type ([`IpcError`]). Everything but `wire` is
//! re-exported here from private modules. It knows nothing of the `deburr` crate.
//!
//! Planner side:
//! ```no_run
//! use deburr_ipc::*;
//! # fn main() -> Result<(), IpcError> {
//! let config = build_config(None, None)?;
//! let node = create_node(&config, "deburr-planner")?;
//! let ns = Namespace::default();
//! let setpoints = open_setpoint_service(&node, &ns, DEFAULT_LOOKAHEAD, Role::Planner)?;
//! let publisher = setpoints.publisher(DEFAULT_MAX_SEND_WAIT)?;
//! let feedback = open_feedback_service(&node, &ns, Role::Planner)?.subscriber()?;
//! let mut sp = Setpoint { seq: 0, total_rows: 1, ..Setpoint::default() };
//! sp.set_end_of_job(true);
//! sp.publish_time_ns = monotonic_ns();
//! match publisher.send(&sp) {
//!     Ok(()) => {}
//!     Err(e) if e.is_not_delivered() => { /* report, wait, send the same setpoint again */ }
//!     Err(e) => return Err(e),
//! }
//! let _last = feedback.latest()?;
//! # Ok(()) }
//! ```
//!
//! Controller side (one setpoint per tick, feedback every tick):
//! ```no_run
//! use deburr_ipc::*;
//! # fn main() -> Result<(), IpcError> {
//! let config = build_config(None, None)?;
//! let node = create_node(&config, "deburr-controller")?;
//! let ns = Namespace::default();
//! let setpoints = open_setpoint_service(&node, &ns, DEFAULT_LOOKAHEAD, Role::Controller)?;
//! let subscriber = setpoints.subscriber()?;
//! let feedback = open_feedback_service(&node, &ns, Role::Controller)?.publisher()?;
//! let mut fb = ControllerFeedback::default();
//! let mut ticker = Ticker::new(std::time::Duration::from_millis(40));
//! loop {
//!     let tick = ticker.wait();
//!     fb.tick = tick.index;
//!     match subscriber.receive()? {
//!         // Skip seq <= last consumed: a restarted planner resends from last consumed + 1
//!         // while the dead planner's buffered setpoints are still delivered first.
//!         Some(sp) if fb.last_consumed().is_some_and(|last| sp.seq <= last) => {}
//!         Some(sp) => {
//!             fb.last_consumed_seq = sp.seq;
//!             // This controller commands each setpoint as it takes it.
//!             fb.last_executed_seq = sp.seq;
//!             fb.consumed += 1;
//!             fb.set_state(ControllerState::Running);
//!         }
//!         None => fb.underruns += 1,
//!     }
//!     fb.publish_time_ns = monotonic_ns();
//!     feedback.send(&fb)?;
//! }
//! # }
//! ```

#![deny(missing_docs)]

mod clock;
mod error;
mod names;
mod services;
mod setup;
pub mod wire;

pub use clock::{monotonic_ns, sleep_until_ns, Tick, Ticker};
pub use error::IpcError;
pub use names::{
    Namespace, DEFAULT_NAMESPACE, FEEDBACK_SUFFIX, FEED_SUFFIX, MAX_NAMESPACE_LEN,
    SETPOINTS_SUFFIX, TELEMETRY_SUFFIX,
};
pub use services::{
    open_feed_service, open_feedback_service, open_setpoint_service, open_telemetry_service,
    FeedPublisher, FeedService, FeedSubscriber, FeedbackPublisher, FeedbackService,
    FeedbackSubscriber, Role, SetpointPublisher, SetpointService, SetpointSubscriber,
    TelemetryPublisher, TelemetryService, TelemetrySubscriber, DEFAULT_LOOKAHEAD,
    DEFAULT_MAX_SEND_WAIT, MAX_LOOKAHEAD,
};
/// The QoS values the services are opened with (the contract a foreign peer must match).
pub use services::{
    FEEDBACK_BACKPRESSURE, FEEDBACK_HISTORY_SIZE, FEEDBACK_MAX_PUBLISHERS, FEEDBACK_SAFE_OVERFLOW,
    FEEDBACK_SUBSCRIBER_BUFFER_SIZE, FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES, FEED_BACKPRESSURE,
    FEED_HISTORY_SIZE, FEED_MAX_PUBLISHERS, FEED_MAX_SUBSCRIBERS, FEED_SAFE_OVERFLOW,
    FEED_SUBSCRIBER_BUFFER_SIZE, FEED_SUBSCRIBER_MAX_BORROWED_SAMPLES, MAX_FEEDBACK_SUBSCRIBERS,
    MAX_NODES_PER_SERVICE, PUBLISHER_MAX_LOANED_SAMPLES, SETPOINT_BACKPRESSURE,
    SETPOINT_HISTORY_SIZE, SETPOINT_MAX_PUBLISHERS, SETPOINT_MAX_SUBSCRIBERS,
    SETPOINT_SAFE_OVERFLOW, SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES, TELEMETRY_BACKPRESSURE,
    TELEMETRY_HISTORY_SIZE, TELEMETRY_MAX_PUBLISHERS, TELEMETRY_MAX_SUBSCRIBERS,
    TELEMETRY_SAFE_OVERFLOW, TELEMETRY_SUBSCRIBER_BUFFER_SIZE,
    TELEMETRY_SUBSCRIBER_MAX_BORROWED_SAMPLES,
};
pub use setup::{
    build_config, create_node, create_node_of, prefix_of, MAX_PREFIX_LEN, PREFIX_ENV_VAR,
};
pub use wire::{
    ControllerFeedback, ControllerState, FeedOverride, MotionPhase, ReachStatusCode, Setpoint,
    Telemetry, WireError, FEEDBACK_LAYOUT_VERSION, FEED_LAYOUT_VERSION, MAX_FEED_PERCENT,
    MIN_FEED_PERCENT, NO_SEQ_CONSUMED, SETPOINT_LAYOUT_VERSION, TELEMETRY_LAYOUT_VERSION,
};

/// The iceoryx2 service flavour used by both processes: inter-process, with thread-safe ports
/// (`Send + Sync`, so a publisher may live on another thread than the one that made it).
pub type IpcService = iceoryx2::service::ipc_threadsafe::Service;

/// The service flavour of ports that stay on the thread that made them: inter-process like
/// [`IpcService`], the same shared memory and the same peers, but its ports' state is not behind
/// a mutex (iceoryx2's `ipc_threadsafe` locks one on every `receive`). The controller's tick
/// takes its setpoints through one, so that it takes no lock.
pub type TickService = iceoryx2::service::ipc::Service;

/// Re-export of the iceoryx2 crate this crate was built against, for `Node`, `WaitSet`, `Config`.
pub use iceoryx2;

#[cfg(test)]
mod tests {
    fn send_sync<T: Send + Sync>() {}

    #[test]
    fn ports_can_move_to_other_threads() {
        send_sync::<crate::SetpointPublisher>();
        send_sync::<crate::SetpointSubscriber>();
        send_sync::<crate::FeedbackPublisher>();
        send_sync::<crate::FeedbackSubscriber>();
        send_sync::<crate::SetpointService>();
        send_sync::<crate::FeedbackService>();
        send_sync::<crate::FeedPublisher>();
        send_sync::<crate::FeedSubscriber>();
        send_sync::<crate::FeedService>();
        send_sync::<crate::TelemetryPublisher>();
        send_sync::<crate::TelemetrySubscriber>();
        send_sync::<crate::IpcError>();
    }
}
