//! `<ns>/feedback`: the controller's publisher (every tick, never waits) and the planner's (or an
//! observer's) subscriber that reads the latest value.

use std::sync::Arc;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;

use super::qos::{connect, create_port, feedback_qos, newest, open_pubsub, send_copy, Factory};
use super::{Role, MAX_FEEDBACK_SUBSCRIBERS};
use crate::names::Namespace;
use crate::wire::{ControllerFeedback, FEEDBACK_TYPE_NAME};
use crate::{IpcError, IpcService};

/// The opened `<ns>/feedback` service; makes the controller's publisher or a planner's subscriber.
#[derive(Debug)]
pub struct FeedbackService {
    factory: Factory<ControllerFeedback>,
    name: Arc<str>,
}

/// Opens (or creates) `<ns>/feedback`; an existing service with other QoS or another feedback
/// layout is refused with an error that says what differs.
pub fn open_feedback_service(
    node: &Node<IpcService>,
    namespace: &Namespace,
    role: Role,
) -> Result<FeedbackService, IpcError> {
    let (name, factory) = open_pubsub::<ControllerFeedback, IpcService>(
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
        let publisher = create_port(&self.factory, &self.name, (Role::Controller, 1), || {
            self.factory
                .publisher_builder()
                .max_loaned_samples(super::PUBLISHER_MAX_LOANED_SAMPLES)
                .backpressure_strategy(super::FEEDBACK_BACKPRESSURE)
                .create()
        })?;
        Ok(FeedbackPublisher {
            publisher,
            service: self.name.clone(),
        })
    }

    /// Creates a subscriber that sees the latest feedback (the last one published before it
    /// subscribed is delivered with the controller's next publish or `connect`).
    pub fn subscriber(&self) -> Result<FeedbackSubscriber, IpcError> {
        let subscriber = create_port(
            &self.factory,
            &self.name,
            (Role::Observer, MAX_FEEDBACK_SUBSCRIBERS),
            || {
                self.factory
                    .subscriber_builder()
                    .buffer_size(super::FEEDBACK_SUBSCRIBER_BUFFER_SIZE)
                    .history_request(super::FEEDBACK_HISTORY_SIZE)
                    .create()
            },
        )?;
        connect(&subscriber, &self.name)?;
        Ok(FeedbackSubscriber {
            subscriber,
            service: self.name.clone(),
        })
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
        send_copy(&self.publisher, &self.service, *feedback)
    }

    /// Connects new subscribers and hands them the last feedback (history), without publishing.
    pub fn connect(&self) -> Result<(), IpcError> {
        connect(&self.publisher, &self.service)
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
        newest(&self.subscriber, &self.service)
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}
