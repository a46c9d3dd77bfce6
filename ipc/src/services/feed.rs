//! `<ns>/feed`: the operator's feed override. Short-lived publishers (`deburr feed PCT`, a
//! pendant) send a percentage; the controller's subscriber reads the newest without blocking.

use std::sync::Arc;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;

use super::qos::{connect, create_port, feed_qos, newest, open_pubsub, send_copy, Factory};
use super::{Role, FEED_MAX_PUBLISHERS, FEED_MAX_SUBSCRIBERS};
use crate::clock::monotonic_ns;
use crate::names::Namespace;
use crate::wire::{FeedOverride, FEED_TYPE_NAME};
use crate::{IpcError, IpcService};

/// The opened `<ns>/feed` service; makes an operator's publisher or the controller's subscriber.
#[derive(Debug)]
pub struct FeedService {
    factory: Factory<FeedOverride>,
    name: Arc<str>,
}

/// Opens (or creates) `<ns>/feed`; an existing service with other QoS or another layout is
/// refused with an error that says what differs.
pub fn open_feed_service(
    node: &Node<IpcService>,
    namespace: &Namespace,
    role: Role,
) -> Result<FeedService, IpcError> {
    let (name, factory) = open_pubsub::<FeedOverride, IpcService>(
        node,
        &namespace.feed(),
        &feed_qos(),
        FEED_TYPE_NAME,
        role,
    )?;
    Ok(FeedService { factory, name })
}

impl FeedService {
    /// The service name, e.g. `deburr/m16ib/feed`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Creates an operator's publisher (up to [`FEED_MAX_PUBLISHERS`] at once).
    pub fn publisher(&self) -> Result<FeedPublisher, IpcError> {
        let publisher = create_port(
            &self.factory,
            &self.name,
            (Role::Operator, FEED_MAX_PUBLISHERS),
            || {
                self.factory
                    .publisher_builder()
                    .max_loaned_samples(super::PUBLISHER_MAX_LOANED_SAMPLES)
                    .backpressure_strategy(super::FEED_BACKPRESSURE)
                    .create()
            },
        )?;
        Ok(FeedPublisher {
            publisher,
            service: self.name.clone(),
        })
    }

    /// Creates a subscriber that sees the newest override.
    pub fn subscriber(&self) -> Result<FeedSubscriber, IpcError> {
        let subscriber = create_port(
            &self.factory,
            &self.name,
            (Role::Controller, FEED_MAX_SUBSCRIBERS),
            || {
                self.factory
                    .subscriber_builder()
                    .buffer_size(super::FEED_SUBSCRIBER_BUFFER_SIZE)
                    .history_request(super::FEED_HISTORY_SIZE)
                    .create()
            },
        )?;
        connect(&subscriber, &self.name)?;
        Ok(FeedSubscriber {
            subscriber,
            service: self.name.clone(),
        })
    }
}

/// An operator's end of `<ns>/feed`.
#[derive(Debug)]
pub struct FeedPublisher {
    publisher: Publisher<IpcService, FeedOverride, ()>,
    service: Arc<str>,
}

impl FeedPublisher {
    /// Publishes a feed of `percent` (stamped now, with this process's id); returns how many
    /// subscribers (controllers) got it. The value is not checked here: a controller refuses
    /// one outside 1..=100.
    pub fn send(&self, percent: u32) -> Result<usize, IpcError> {
        let feed = FeedOverride {
            publish_time_ns: monotonic_ns(),
            percent,
            sender_id: std::process::id(),
        };
        send_copy(&self.publisher, &self.service, feed)
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// The controller's end of `<ns>/feed`.
#[derive(Debug)]
pub struct FeedSubscriber {
    subscriber: Subscriber<IpcService, FeedOverride, ()>,
    service: Arc<str>,
}

impl FeedSubscriber {
    /// The newest override received since the last call, or `None` if nothing new arrived.
    pub fn latest(&self) -> Result<Option<FeedOverride>, IpcError> {
        newest(&self.subscriber, &self.service)
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}
