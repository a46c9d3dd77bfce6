//! The two iceoryx2 publish-subscribe services, each opened by exactly one function with its one
//! QoS, so that planner and controller cannot disagree:
//!
//! * `<ns>/setpoints` ([`SetpointService`]): one planner publishes, one controller subscribes; the
//!   controller's buffer is the lookahead; no history; no overflow: a full buffer makes the
//!   planner's `send` wait (`RetryUntilDelivered`), bounded by a backpressure handler that also
//!   notices a controller that died.
//! * `<ns>/feedback` ([`FeedbackService`]): one controller publishes every tick; the planner (and
//!   observers) read the latest value; safe overflow; history 1 for late subscribers.

use core::fmt::Debug;
use core::sync::atomic::{AtomicU64, AtomicU8, Ordering};
use core::time::Duration;
use std::sync::Arc;

use iceoryx2::node::NodeView;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::{BackpressureAction, BackpressureInfo, SendError};
use iceoryx2::prelude::{
    BackpressureStrategy, CallbackProgression, MessagingPattern, Node, NodeState, PortFactory as _,
    ServiceName, ZeroCopySend,
};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use iceoryx2::service::static_config::publish_subscribe::StaticConfig as PubSubStaticConfig;
use iceoryx2::service::Service as _;

use crate::names::Namespace;
use crate::wire::{ControllerFeedback, Setpoint, FEEDBACK_TYPE_NAME, SETPOINT_TYPE_NAME};
use crate::{IpcError, IpcService};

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

/// Which process opens a service; only used to word error messages.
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

#[derive(Debug, Clone, Copy)]
struct Qos {
    max_publishers: usize,
    max_subscribers: usize,
    subscriber_buffer: usize,
    history: usize,
    subscriber_borrowed: usize,
    safe_overflow: bool,
    max_nodes: usize,
    /// Whether `subscriber_buffer` is the user's lookahead (for the error wording).
    buffer_is_lookahead: bool,
}

fn setpoint_qos(lookahead: usize) -> Qos {
    Qos {
        max_publishers: 1,
        max_subscribers: 1,
        subscriber_buffer: lookahead,
        history: 0,
        subscriber_borrowed: 1,
        safe_overflow: false,
        max_nodes: MAX_NODES_PER_SERVICE,
        buffer_is_lookahead: true,
    }
}

fn feedback_qos() -> Qos {
    Qos {
        max_publishers: 1,
        max_subscribers: MAX_FEEDBACK_SUBSCRIBERS,
        subscriber_buffer: 1,
        history: 1,
        subscriber_borrowed: 1,
        safe_overflow: true,
        max_nodes: MAX_NODES_PER_SERVICE,
        buffer_is_lookahead: false,
    }
}

/// Compares an existing service's payload type and QoS with ours, exactly.
fn check_existing(
    service: &Arc<str>,
    existing: &PubSubStaticConfig,
    qos: &Qos,
    expected_type: &'static str,
    expected_size: usize,
    role: Role,
) -> Result<(), IpcError> {
    let payload = &existing.message_type_details().payload;
    let existing_type = payload.type_name().to_string();
    if existing_type != expected_type || payload.size() != expected_size {
        return Err(IpcError::LayoutMismatch {
            service: service.clone(),
            existing_type,
            existing_size: payload.size(),
            expected_type,
            expected_size,
        });
    }
    if existing.subscriber_max_buffer_size() != qos.subscriber_buffer {
        if qos.buffer_is_lookahead {
            return Err(IpcError::LookaheadMismatch {
                service: service.clone(),
                existing: existing.subscriber_max_buffer_size(),
                requested: qos.subscriber_buffer,
                role: role.as_str(),
            });
        }
        return Err(mismatch(
            service.clone(),
            "subscriber buffer size",
            existing.subscriber_max_buffer_size(),
            qos.subscriber_buffer,
        ));
    }
    let checks: [(&'static str, String, String); 6] = [
        (
            "max publishers",
            existing.max_publishers().to_string(),
            qos.max_publishers.to_string(),
        ),
        (
            "max subscribers",
            existing.max_subscribers().to_string(),
            qos.max_subscribers.to_string(),
        ),
        (
            "history size",
            existing.history_size().to_string(),
            qos.history.to_string(),
        ),
        (
            "subscriber max borrowed samples",
            existing.subscriber_max_borrowed_samples().to_string(),
            qos.subscriber_borrowed.to_string(),
        ),
        (
            "safe overflow",
            existing.has_safe_overflow().to_string(),
            qos.safe_overflow.to_string(),
        ),
        (
            "max nodes",
            existing.max_nodes().to_string(),
            qos.max_nodes.to_string(),
        ),
    ];
    for (setting, existing, expected) in checks {
        if existing != expected {
            return Err(IpcError::QosMismatch {
                service: service.clone(),
                setting,
                existing,
                expected,
            });
        }
    }
    Ok(())
}

fn mismatch(
    service: Arc<str>,
    setting: &'static str,
    existing: usize,
    expected: usize,
) -> IpcError {
    IpcError::QosMismatch {
        service,
        setting,
        existing: existing.to_string(),
        expected: expected.to_string(),
    }
}

fn explain_open_error(e: &PublishSubscribeOpenOrCreateError) -> String {
    use PublishSubscribeOpenError as O;
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(o) => match o {
            O::VersionMismatch => "it was created by another iceoryx2 version: stop every deburr process and start them from the same build".into(),
            O::InsufficientPermissions => "insufficient permissions: it was created by another user (deburr's shared memory is owner-only); run planner and controller as the same user".into(),
            O::HangsInCreation => "its creation never finished (a process probably died while creating it); dead nodes are cleaned up when a node is created, so restart the other process, then this one".into(),
            O::IsMarkedForDestruction => "it is being removed right now; retry in a moment".into(),
            O::ExceedsMaxNumberOfNodes => format!("it already has its maximum of {MAX_NODES_PER_SERVICE} nodes attached"),
            O::ServiceInCorruptedState => "its shared memory files are missing or corrupted (were they deleted by hand?); stop every deburr process and start again".into(),
            other => format!("iceoryx2 open error {other:?}"),
        },
        PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError(c) => format!("iceoryx2 create error {c:?}"),
        PublishSubscribeOpenOrCreateError::SystemInFlux => "another process keeps creating and removing it; retry".into(),
    }
}

/// A publish-subscribe port factory of ours (no user header).
type Factory<T> = PortFactory<IpcService, T, ()>;

fn open_pubsub<T: Debug + ZeroCopySend + 'static>(
    node: &Node<IpcService>,
    name: &str,
    qos: &Qos,
    expected_type: &'static str,
    role: Role,
) -> Result<(Arc<str>, Factory<T>), IpcError> {
    let service_name = ServiceName::new(name).map_err(|e| IpcError::Service {
        service: name.to_owned(),
        reason: format!("iceoryx2 refuses the name ({e})"),
    })?;
    let service: Arc<str> = Arc::from(name);
    let expected_size = core::mem::size_of::<T>();
    let opened = node
        .service_builder(&service_name)
        .publish_subscribe::<T>()
        .max_publishers(qos.max_publishers)
        .max_subscribers(qos.max_subscribers)
        .subscriber_max_buffer_size(qos.subscriber_buffer)
        .history_size(qos.history)
        .subscriber_max_borrowed_samples(qos.subscriber_borrowed)
        .enable_safe_overflow(qos.safe_overflow)
        .max_nodes(qos.max_nodes)
        .open_or_create();
    match opened {
        Ok(factory) => {
            // iceoryx2 accepts an existing service whose limits are >= the requested ones; we
            // want them equal, so that both processes run with the same lookahead.
            check_existing(
                &service,
                factory.static_config(),
                qos,
                expected_type,
                expected_size,
                role,
            )?;
            Ok((service, factory))
        }
        Err(e) => {
            // Explain with the existing service's static config where there is one.
            if let Ok(Some(details)) = IpcService::details(
                &service_name,
                node.config(),
                MessagingPattern::PublishSubscribe,
            ) {
                let existing = details.static_details.publish_subscribe();
                check_existing(&service, existing, qos, expected_type, expected_size, role)?;
            }
            Err(IpcError::Service {
                service: name.to_owned(),
                reason: explain_open_error(&e),
            })
        }
    }
}

// ---------------------------------------------------------------------------------------------
// setpoints
// ---------------------------------------------------------------------------------------------

/// The opened `<ns>/setpoints` service; makes the planner's publisher or the controller's subscriber.
#[derive(Debug)]
pub struct SetpointService {
    factory: Arc<PortFactory<IpcService, Setpoint, ()>>,
    name: Arc<str>,
    lookahead: usize,
}

/// Opens (or creates) `<ns>/setpoints` with lookahead `lookahead`; an existing service with
/// another lookahead, QoS or setpoint layout is refused with an error that says what differs.
pub fn open_setpoint_service(
    node: &Node<IpcService>,
    namespace: &Namespace,
    lookahead: usize,
    role: Role,
) -> Result<SetpointService, IpcError> {
    if lookahead == 0 || lookahead > MAX_LOOKAHEAD {
        return Err(IpcError::InvalidLookahead { lookahead });
    }
    let (name, factory) = open_pubsub::<Setpoint>(
        node,
        &namespace.setpoints(),
        &setpoint_qos(lookahead),
        SETPOINT_TYPE_NAME,
        role,
    )?;
    Ok(SetpointService {
        factory: Arc::new(factory),
        name,
        lookahead,
    })
}

impl SetpointService {
    /// The service name, e.g. `deburr/m16ib/setpoints`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The lookahead (controller buffer capacity) of the service.
    pub fn lookahead(&self) -> usize {
        self.lookahead
    }

    /// Number of controllers (subscribers) currently registered, dead ones included until cleaned up.
    pub fn controller_count(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Number of planners (publishers) currently registered.
    pub fn planner_count(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// Removes the stale resources of dead nodes attached to this service; returns how many.
    pub fn cleanup_dead_nodes(&self) -> u64 {
        self.factory.try_cleanup_dead_nodes().cleanups
    }

    /// Creates the (single) planner publisher; each `send` waits at most `max_wait` on a full
    /// controller buffer. A second live publisher is refused with [`IpcError::AnotherPublisher`].
    pub fn publisher(&self, max_wait: Duration) -> Result<SetpointPublisher, IpcError> {
        let wait = Arc::new(WaitState {
            factory: Arc::clone(&self.factory),
            max_wait_ns: duration_ns(max_wait),
            liveness_interval_ns: duration_ns(LIVENESS_CHECK_INTERVAL),
            verdict: AtomicU8::new(VERDICT_NONE),
            waited_ns: AtomicU64::new(0),
            next_check_ns: AtomicU64::new(0),
        });
        let create = || {
            let handler_state = Arc::clone(&wait);
            self.factory
                .publisher_builder()
                .max_loaned_samples(1)
                .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
                .set_backpressure_handler(move |info: &BackpressureInfo| {
                    handler_state.on_backpressure(info)
                })
                .create()
        };
        let publisher = match create() {
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers)
                if self.cleanup_dead_nodes() > 0 =>
            {
                create()
            }
            other => other,
        }
        .map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => IpcError::AnotherPublisher {
                service: self.name.clone(),
                role: Role::Planner.as_str(),
            },
            e => IpcError::Port {
                service: self.name.clone(),
                port: "publisher",
                reason: format!("{e:?}"),
            },
        })?;
        Ok(SetpointPublisher {
            publisher,
            wait,
            service: self.name.clone(),
        })
    }

    /// Creates the (single) controller subscriber with a buffer of `lookahead` setpoints, already
    /// connected to the publisher if there is one. A second one is refused with
    /// [`IpcError::AnotherSubscriber`].
    pub fn subscriber(&self) -> Result<SetpointSubscriber, IpcError> {
        let create = || {
            self.factory
                .subscriber_builder()
                .buffer_size(self.lookahead)
                .create()
        };
        let subscriber = match create() {
            Err(SubscriberCreateError::ExceedsMaxSupportedSubscribers)
                if self.cleanup_dead_nodes() > 0 =>
            {
                create()
            }
            other => other,
        }
        .map_err(|e| subscriber_error(e, self.name.clone(), Role::Controller, 1))?;
        let s = SetpointSubscriber {
            subscriber,
            factory: Arc::clone(&self.factory),
            service: self.name.clone(),
        };
        s.connect()?;
        Ok(s)
    }
}

fn subscriber_error(
    e: SubscriberCreateError,
    service: Arc<str>,
    role: Role,
    max: usize,
) -> IpcError {
    match e {
        SubscriberCreateError::ExceedsMaxSupportedSubscribers => IpcError::AnotherSubscriber {
            service,
            role: role.as_str(),
            max,
        },
        e => IpcError::Port {
            service,
            port: "subscriber",
            reason: format!("{e:?}"),
        },
    }
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

const VERDICT_NONE: u8 = 0;
const VERDICT_STALLED: u8 = 1;
const VERDICT_GONE: u8 = 2;

/// State shared between a [`SetpointPublisher`] and its backpressure handler.
#[derive(Debug)]
struct WaitState {
    factory: Arc<PortFactory<IpcService, Setpoint, ()>>,
    max_wait_ns: u64,
    liveness_interval_ns: u64,
    verdict: AtomicU8,
    waited_ns: AtomicU64,
    next_check_ns: AtomicU64,
}

impl WaitState {
    /// Called by iceoryx2 in a loop (busy, then sleeping up to 10 ms) while the controller's
    /// buffer is full. Retries until `max_wait` has passed or the controller's node is dead.
    fn on_backpressure(&self, info: &BackpressureInfo) -> BackpressureAction {
        let elapsed_ns = duration_ns(info.elapsed_time);
        if info.retries == 0 {
            self.next_check_ns
                .store(self.liveness_interval_ns, Ordering::Relaxed);
        }
        let timed_out = elapsed_ns >= self.max_wait_ns;
        if timed_out || elapsed_ns >= self.next_check_ns.load(Ordering::Relaxed) {
            self.next_check_ns.store(
                elapsed_ns.saturating_add(self.liveness_interval_ns),
                Ordering::Relaxed,
            );
            if !self.receiver_alive(info.receiver_port_id) {
                return self.fail(VERDICT_GONE, elapsed_ns);
            }
        }
        if timed_out {
            return self.fail(VERDICT_STALLED, elapsed_ns);
        }
        BackpressureAction::Retry
    }

    fn fail(&self, verdict: u8, elapsed_ns: u64) -> BackpressureAction {
        self.verdict.store(verdict, Ordering::Relaxed);
        self.waited_ns.store(elapsed_ns, Ordering::Relaxed);
        BackpressureAction::DiscardDataAndFail
    }

    /// False when the subscriber port is no longer registered or its node is dead.
    fn receiver_alive(&self, receiver_port_id: u128) -> bool {
        let mut node_id = None;
        self.factory.dynamic_config().list_subscribers(|details| {
            if details.subscriber_id.value() == receiver_port_id {
                node_id = Some(details.node_id);
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        let Some(node_id) = node_id else {
            return false;
        };
        let mut alive = true;
        let _ = self.factory.nodes(|state| {
            if let NodeState::Dead(view) = &state {
                if *view.id() == node_id {
                    alive = false;
                    return CallbackProgression::Stop;
                }
            }
            CallbackProgression::Continue
        });
        alive
    }
}

/// The planner's end of `<ns>/setpoints`.
#[derive(Debug)]
pub struct SetpointPublisher {
    publisher: Publisher<IpcService, Setpoint, ()>,
    wait: Arc<WaitState>,
    service: Arc<str>,
}

impl SetpointPublisher {
    /// Delivers `setpoint` to the controller. Waits while the controller's buffer is full, at most
    /// the publisher's `max_wait`. On [`IpcError::is_not_delivered`] errors the setpoint was not
    /// delivered and the same one may be sent again. Allocates one ~100-byte heap block per call
    /// (iceoryx2 0.10's `loan_uninit` wraps every sample's state in an `Arc`), freed by the send.
    pub fn send(&self, setpoint: &Setpoint) -> Result<(), IpcError> {
        let service = &self.service;
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|error| IpcError::Loan {
                service: service.clone(),
                error,
            })?;
        let sample = sample.write_payload(*setpoint);
        self.wait.verdict.store(VERDICT_NONE, Ordering::Relaxed);
        match sample.send() {
            Ok(0) => Err(IpcError::NoController {
                service: service.clone(),
            }),
            Ok(_) => Ok(()),
            Err(SendError::UnableToDeliver) => {
                let waited = Duration::from_nanos(self.wait.waited_ns.load(Ordering::Relaxed));
                match self.wait.verdict.load(Ordering::Relaxed) {
                    VERDICT_GONE => {
                        // Free the dead controller's slot so that a new one can subscribe and
                        // our next send does not wait on the dead connection again.
                        let removed = self.wait.factory.try_cleanup_dead_nodes();
                        tracing::warn!(service = %service, removed = removed.cleanups, "controller died while the planner waited for buffer space");
                        Err(IpcError::ControllerGone {
                            service: service.clone(),
                            waited,
                        })
                    }
                    VERDICT_STALLED => Err(IpcError::ControllerStalled {
                        service: service.clone(),
                        waited,
                    }),
                    _ => Err(IpcError::Send {
                        service: service.clone(),
                        error: SendError::UnableToDeliver,
                    }),
                }
            }
            Err(error) => Err(IpcError::Send {
                service: service.clone(),
                error,
            }),
        }
    }

    /// Number of controllers registered on the service (0 or 1), dead ones until cleaned up.
    pub fn controller_count(&self) -> usize {
        self.wait.factory.dynamic_config().number_of_subscribers()
    }

    /// Connects to a controller that subscribed since the last `send` (done by `send` itself too).
    pub fn connect(&self) -> Result<(), IpcError> {
        self.publisher
            .update_connections()
            .map_err(|error| IpcError::Connection {
                service: self.service.clone(),
                error,
            })
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// The controller's end of `<ns>/setpoints`.
#[derive(Debug)]
pub struct SetpointSubscriber {
    subscriber: Subscriber<IpcService, Setpoint, ()>,
    factory: Arc<PortFactory<IpcService, Setpoint, ()>>,
    service: Arc<str>,
}

impl SetpointSubscriber {
    /// Takes the oldest buffered setpoint (a 160-byte copy; the slot is freed at once), or `None`
    /// if the buffer is empty. Does not allocate unless a planner (re)connected since the last call.
    pub fn receive(&self) -> Result<Option<Setpoint>, IpcError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample.payload())),
            Ok(None) => Ok(None),
            Err(error) => Err(IpcError::Receive {
                service: self.service.clone(),
                error,
            }),
        }
    }

    /// Connects to a planner that appeared since the last call; until the subscriber is
    /// connected, a planner's `send` does not wait on a full buffer (it reports `NoController`).
    pub fn connect(&self) -> Result<(), IpcError> {
        self.subscriber
            .update_connections()
            .map_err(|error| IpcError::Connection {
                service: self.service.clone(),
                error,
            })
    }

    /// Whether a buffered setpoint is waiting.
    pub fn has_setpoints(&self) -> Result<bool, IpcError> {
        self.subscriber
            .has_samples()
            .map_err(|error| IpcError::Connection {
                service: self.service.clone(),
                error,
            })
    }

    /// Number of planners registered on the service (0 or 1), dead ones until cleaned up.
    pub fn planner_count(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// The capacity of this subscriber's buffer (the lookahead).
    pub fn buffer_size(&self) -> usize {
        self.subscriber.buffer_size()
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

// ---------------------------------------------------------------------------------------------
// feedback
// ---------------------------------------------------------------------------------------------

/// The opened `<ns>/feedback` service; makes the controller's publisher or a planner's subscriber.
#[derive(Debug)]
pub struct FeedbackService {
    factory: PortFactory<IpcService, ControllerFeedback, ()>,
    name: Arc<str>,
}

/// Opens (or creates) `<ns>/feedback`; an existing service with other QoS or another feedback
/// layout is refused with an error that says what differs.
pub fn open_feedback_service(
    node: &Node<IpcService>,
    namespace: &Namespace,
    role: Role,
) -> Result<FeedbackService, IpcError> {
    let (name, factory) = open_pubsub::<ControllerFeedback>(
        node,
        &namespace.feedback(),
        &feedback_qos(),
        FEEDBACK_TYPE_NAME,
        role,
    )?;
    Ok(FeedbackService { factory, name })
}

impl FeedbackService {
    /// The service name, e.g. `deburr/m16ib/feedback`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Creates the (single) controller publisher; a second live one is refused with
    /// [`IpcError::AnotherPublisher`].
    pub fn publisher(&self) -> Result<FeedbackPublisher, IpcError> {
        let create = || {
            self.factory
                .publisher_builder()
                .max_loaned_samples(1)
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
        };
        let publisher = match create() {
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers)
                if self.factory.try_cleanup_dead_nodes().cleanups > 0 =>
            {
                create()
            }
            other => other,
        }
        .map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => IpcError::AnotherPublisher {
                service: self.name.clone(),
                role: Role::Controller.as_str(),
            },
            e => IpcError::Port {
                service: self.name.clone(),
                port: "publisher",
                reason: format!("{e:?}"),
            },
        })?;
        Ok(FeedbackPublisher {
            publisher,
            service: self.name.clone(),
        })
    }

    /// Creates a subscriber that sees the latest feedback (the last one published before it
    /// subscribed is delivered with the controller's next publish or `connect`).
    pub fn subscriber(&self) -> Result<FeedbackSubscriber, IpcError> {
        let create = || {
            self.factory
                .subscriber_builder()
                .buffer_size(1)
                .history_request(1)
                .create()
        };
        let subscriber = match create() {
            Err(SubscriberCreateError::ExceedsMaxSupportedSubscribers)
                if self.factory.try_cleanup_dead_nodes().cleanups > 0 =>
            {
                create()
            }
            other => other,
        }
        .map_err(|e| {
            subscriber_error(
                e,
                self.name.clone(),
                Role::Observer,
                MAX_FEEDBACK_SUBSCRIBERS,
            )
        })?;
        let s = FeedbackSubscriber {
            subscriber,
            service: self.name.clone(),
        };
        s.subscriber
            .update_connections()
            .map_err(|error| IpcError::Connection {
                service: self.name.clone(),
                error,
            })?;
        Ok(s)
    }
}

/// The controller's end of `<ns>/feedback`.
#[derive(Debug)]
pub struct FeedbackPublisher {
    publisher: Publisher<IpcService, ControllerFeedback, ()>,
    service: Arc<str>,
}

impl FeedbackPublisher {
    /// Publishes `feedback` (never waits: readers keep only the latest); returns how many
    /// subscribers got it. Allocates one ~100-byte heap block per call (iceoryx2 0.10's loan).
    pub fn send(&self, feedback: &ControllerFeedback) -> Result<usize, IpcError> {
        let service = &self.service;
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|error| IpcError::Loan {
                service: service.clone(),
                error,
            })?;
        sample
            .write_payload(*feedback)
            .send()
            .map_err(|error| IpcError::Send {
                service: service.clone(),
                error,
            })
    }

    /// Connects new subscribers and hands them the last feedback (history), without publishing.
    pub fn connect(&self) -> Result<(), IpcError> {
        self.publisher
            .update_connections()
            .map_err(|error| IpcError::Connection {
                service: self.service.clone(),
                error,
            })
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// A planner's (or observer's) end of `<ns>/feedback`.
#[derive(Debug)]
pub struct FeedbackSubscriber {
    subscriber: Subscriber<IpcService, ControllerFeedback, ()>,
    service: Arc<str>,
}

impl FeedbackSubscriber {
    /// The newest feedback received since the last call, or `None` if nothing new arrived.
    pub fn latest(&self) -> Result<Option<ControllerFeedback>, IpcError> {
        let mut latest = None;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => latest = Some(*sample.payload()),
                Ok(None) => return Ok(latest),
                Err(error) => {
                    return Err(IpcError::Receive {
                        service: self.service.clone(),
                        error,
                    })
                }
            }
        }
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}
