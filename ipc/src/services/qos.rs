//! The QoS of the services and the one way each is opened: open or create with the agreed
//! settings, refuse an existing service whose payload type or settings differ (iceoryx2 itself
//! accepts limits that are merely large enough), and create a port with one clean-up of dead
//! nodes and one retry when the service's slots are taken.

use core::fmt::Debug;
use std::sync::Arc;

use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{MessagingPattern, Node, PortFactory as _, ServiceName, ZeroCopySend};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use iceoryx2::service::static_config::publish_subscribe::StaticConfig as PubSubStaticConfig;
use iceoryx2::service::Service;

use super::{
    Role, FEEDBACK_HISTORY_SIZE, FEEDBACK_MAX_PUBLISHERS, FEEDBACK_SAFE_OVERFLOW,
    FEEDBACK_SUBSCRIBER_BUFFER_SIZE, FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES, FEED_HISTORY_SIZE,
    FEED_MAX_PUBLISHERS, FEED_MAX_SUBSCRIBERS, FEED_SAFE_OVERFLOW, FEED_SUBSCRIBER_BUFFER_SIZE,
    FEED_SUBSCRIBER_MAX_BORROWED_SAMPLES, MAX_FEEDBACK_SUBSCRIBERS, MAX_NODES_PER_SERVICE,
    SETPOINT_HISTORY_SIZE, SETPOINT_MAX_PUBLISHERS, SETPOINT_MAX_SUBSCRIBERS,
    SETPOINT_SAFE_OVERFLOW, SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES, TELEMETRY_HISTORY_SIZE,
    TELEMETRY_MAX_PUBLISHERS, TELEMETRY_MAX_SUBSCRIBERS, TELEMETRY_SAFE_OVERFLOW,
    TELEMETRY_SUBSCRIBER_BUFFER_SIZE, TELEMETRY_SUBSCRIBER_MAX_BORROWED_SAMPLES,
};
use crate::{IpcError, IpcService};

/// A publish-subscribe port factory of ours (no user header).
pub(super) type Factory<T, S = IpcService> = PortFactory<S, T, ()>;

/// The settings a service is created with and an existing one must have, exactly.
#[derive(Debug, Clone, Copy)]
pub(super) struct Qos {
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

/// `<ns>/setpoints`: one planner, one controller whose buffer is the lookahead, no history, no
/// overflow (a full buffer makes the planner wait).
pub(super) fn setpoint_qos(lookahead: usize) -> Qos {
    Qos {
        max_publishers: SETPOINT_MAX_PUBLISHERS,
        max_subscribers: SETPOINT_MAX_SUBSCRIBERS,
        subscriber_buffer: lookahead,
        history: SETPOINT_HISTORY_SIZE,
        subscriber_borrowed: SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES,
        safe_overflow: SETPOINT_SAFE_OVERFLOW,
        max_nodes: MAX_NODES_PER_SERVICE,
        buffer_is_lookahead: true,
    }
}

/// `<ns>/feedback`: one controller, a few readers of the latest value, history 1, safe overflow.
pub(super) fn feedback_qos() -> Qos {
    Qos {
        max_publishers: FEEDBACK_MAX_PUBLISHERS,
        max_subscribers: MAX_FEEDBACK_SUBSCRIBERS,
        subscriber_buffer: FEEDBACK_SUBSCRIBER_BUFFER_SIZE,
        history: FEEDBACK_HISTORY_SIZE,
        subscriber_borrowed: FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES,
        safe_overflow: FEEDBACK_SAFE_OVERFLOW,
        max_nodes: MAX_NODES_PER_SERVICE,
        buffer_is_lookahead: false,
    }
}

/// `<ns>/feed`: a few operators, the controller (and an observer) reading the latest value,
/// history 1, safe overflow.
pub(super) fn feed_qos() -> Qos {
    Qos {
        max_publishers: FEED_MAX_PUBLISHERS,
        max_subscribers: FEED_MAX_SUBSCRIBERS,
        subscriber_buffer: FEED_SUBSCRIBER_BUFFER_SIZE,
        history: FEED_HISTORY_SIZE,
        subscriber_borrowed: FEED_SUBSCRIBER_MAX_BORROWED_SAMPLES,
        safe_overflow: FEED_SAFE_OVERFLOW,
        max_nodes: MAX_NODES_PER_SERVICE,
        buffer_is_lookahead: false,
    }
}

/// `<ns>/telemetry`: the controller's reporter publishes every tick; observers come and go,
/// each with a buffer of recent ticks that overflows safely (the oldest is lost, the publisher
/// never waits); no history.
pub(super) fn telemetry_qos() -> Qos {
    Qos {
        max_publishers: TELEMETRY_MAX_PUBLISHERS,
        max_subscribers: TELEMETRY_MAX_SUBSCRIBERS,
        subscriber_buffer: TELEMETRY_SUBSCRIBER_BUFFER_SIZE,
        history: TELEMETRY_HISTORY_SIZE,
        subscriber_borrowed: TELEMETRY_SUBSCRIBER_MAX_BORROWED_SAMPLES,
        safe_overflow: TELEMETRY_SAFE_OVERFLOW,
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
    if existing.subscriber_max_buffer_size() != qos.subscriber_buffer && qos.buffer_is_lookahead {
        return Err(IpcError::LookaheadMismatch {
            service: service.clone(),
            existing: existing.subscriber_max_buffer_size(),
            requested: qos.subscriber_buffer,
            role: role.as_str(),
        });
    }
    let checks: [(&'static str, String, String); 7] = [
        (
            "subscriber buffer size",
            existing.subscriber_max_buffer_size().to_string(),
            qos.subscriber_buffer.to_string(),
        ),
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

fn explain_open_error(e: &PublishSubscribeOpenOrCreateError) -> String {
    use PublishSubscribeOpenError as O;
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(o) => match o {
            O::VersionMismatch => "it was created by another iceoryx2 version: every process on it must use iceoryx2 0.10 (docs/controller-contract.md); stop them all and start them again".into(),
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

/// Opens or creates the service `name` with `qos` and payload `T`, refusing an existing one
/// whose payload type or settings differ; returns the name (shared, for errors) and the factory.
pub(super) fn open_pubsub<T: Debug + ZeroCopySend + 'static, S: Service>(
    node: &Node<S>,
    name: &str,
    qos: &Qos,
    expected_type: &'static str,
    role: Role,
) -> Result<(Arc<str>, Factory<T, S>), IpcError> {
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
            if let Ok(Some(details)) = S::details(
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

/// A port-creation error of iceoryx2: whether the service's slots for this kind of port are all
/// taken, and what it means for us.
pub(super) trait PortCreateError: Debug {
    /// Every slot of this port kind is taken (possibly by a dead node).
    fn slots_taken(&self) -> bool;
    /// Our error: another live peer holds the slot(s), or iceoryx2's own reason.
    fn explain(self, service: Arc<str>, role: Role, max: usize) -> IpcError;
}

impl PortCreateError for PublisherCreateError {
    fn slots_taken(&self) -> bool {
        matches!(self, PublisherCreateError::ExceedsMaxSupportedPublishers)
    }

    fn explain(self, service: Arc<str>, role: Role, _max: usize) -> IpcError {
        match self {
            PublisherCreateError::ExceedsMaxSupportedPublishers => IpcError::AnotherPublisher {
                service,
                role: role.as_str(),
            },
            e => IpcError::Port {
                service,
                port: "publisher",
                reason: format!("{e:?}"),
            },
        }
    }
}

impl PortCreateError for SubscriberCreateError {
    fn slots_taken(&self) -> bool {
        matches!(self, SubscriberCreateError::ExceedsMaxSupportedSubscribers)
    }

    fn explain(self, service: Arc<str>, role: Role, max: usize) -> IpcError {
        match self {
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
}

/// Creates a port with `create`. When the slots are taken, the resources of dead nodes attached
/// to the service are cleaned up and, if any were, the port is created once more: a peer that
/// was killed must not block its successor. `role` and `max` word the error of a live holder.
pub(super) fn create_port<T: Debug + ZeroCopySend + 'static, S: Service, P, E: PortCreateError>(
    factory: &Factory<T, S>,
    service: &Arc<str>,
    (role, max): (Role, usize),
    create: impl Fn() -> Result<P, E>,
) -> Result<P, IpcError> {
    match create() {
        Err(e) if e.slots_taken() && factory.try_cleanup_dead_nodes().cleanups > 0 => create(),
        other => other,
    }
    .map_err(|e| e.explain(service.clone(), role, max))
}

/// Connects `port` to the peers that appeared since its last look.
pub(super) fn connect(port: &impl UpdateConnections, service: &Arc<str>) -> Result<(), IpcError> {
    port.update_connections()
        .map_err(|error| IpcError::Connection {
            service: service.clone(),
            error,
        })
}

/// Loans a sample on `publisher`, writes `payload` into it and sends it: how many subscribers
/// got it (the feed and the feedback, which never wait for a reader).
pub(super) fn send_copy<T: Debug + ZeroCopySend + Copy>(
    publisher: &Publisher<IpcService, T, ()>,
    service: &Arc<str>,
    payload: T,
) -> Result<usize, IpcError> {
    let sample = publisher.loan_uninit().map_err(|error| IpcError::Loan {
        service: service.clone(),
        error,
    })?;
    sample
        .write_payload(payload)
        .send()
        .map_err(|error| IpcError::Send {
            service: service.clone(),
            error,
        })
}

/// Drains `subscriber`: the newest payload received since the last call, or `None` if nothing
/// new arrived (the feed and the feedback, whose readers want only the latest).
pub(super) fn newest<T: Debug + ZeroCopySend + Copy>(
    subscriber: &Subscriber<IpcService, T, ()>,
    service: &Arc<str>,
) -> Result<Option<T>, IpcError> {
    let mut latest = None;
    loop {
        match subscriber.receive() {
            Ok(Some(sample)) => latest = Some(*sample.payload()),
            Ok(None) => return Ok(latest),
            Err(error) => {
                return Err(IpcError::Receive {
                    service: service.clone(),
                    error,
                })
            }
        }
    }
}
