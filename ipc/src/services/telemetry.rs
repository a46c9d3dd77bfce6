//! `<ns>/telemetry`: what each controller tick did, for observers. The controller's reporter
//! thread publishes (off the tick, never waiting); observers (`deburr monitor`, tests) come and
//! go, each draining its own buffer of recent ticks.

use std::sync::Arc;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;

use super::qos::{connect, create_port, open_pubsub, send_copy, telemetry_qos, Factory};
use super::{Role, TELEMETRY_MAX_PUBLISHERS, TELEMETRY_MAX_SUBSCRIBERS};
use crate::names::Namespace;
use crate::wire::{Telemetry, TELEMETRY_TYPE_NAME};
use crate::{IpcError, IpcService};

/// The opened `<ns>/telemetry` service; makes the controller's publisher or an observer's
/// subscriber.
#[derive(Debug)]
pub struct TelemetryService {
    factory: Factory<Telemetry>,
    name: Arc<str>,
}

/// Opens (or creates) `<ns>/telemetry`; an existing service with other QoS or another layout
/// is refused with an error that says what differs.
pub fn open_telemetry_service(
    node: &Node<IpcService>,
    namespace: &Namespace,
    role: Role,
) -> Result<TelemetryService, IpcError> {
    let (name, factory) = open_pubsub::<Telemetry, IpcService>(
        node,
        &namespace.telemetry(),
        &telemetry_qos(),
        TELEMETRY_TYPE_NAME,
        role,
    )?;
    Ok(TelemetryService { factory, name })
}

impl TelemetryService {
    /// The service name, e.g. `deburr/m16ib/telemetry`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Creates the (single) controller publisher; a second live one is refused with
    /// [`IpcError::AnotherPublisher`].
    pub fn publisher(&self) -> Result<TelemetryPublisher, IpcError> {
        let publisher = create_port(
            &self.factory,
            &self.name,
            (Role::Controller, TELEMETRY_MAX_PUBLISHERS),
            || {
                self.factory
                    .publisher_builder()
                    .max_loaned_samples(super::PUBLISHER_MAX_LOANED_SAMPLES)
                    .backpressure_strategy(super::TELEMETRY_BACKPRESSURE)
                    .create()
            },
        )?;
        Ok(TelemetryPublisher {
            publisher,
            service: self.name.clone(),
        })
    }

    /// Creates an observer's subscriber (up to [`TELEMETRY_MAX_SUBSCRIBERS`] at once): it sees
    /// the ticks published after it subscribed.
    pub fn subscriber(&self) -> Result<TelemetrySubscriber, IpcError> {
        let subscriber = create_port(
            &self.factory,
            &self.name,
            (Role::Observer, TELEMETRY_MAX_SUBSCRIBERS),
            || {
                self.factory
                    .subscriber_builder()
                    .buffer_size(super::TELEMETRY_SUBSCRIBER_BUFFER_SIZE)
                    .history_request(super::TELEMETRY_HISTORY_SIZE)
                    .create()
            },
        )?;
        connect(&subscriber, &self.name)?;
        Ok(TelemetrySubscriber {
            subscriber,
            service: self.name.clone(),
        })
    }
}

/// The controller's end of `<ns>/telemetry`.
#[derive(Debug)]
pub struct TelemetryPublisher {
    publisher: Publisher<IpcService, Telemetry, ()>,
    service: Arc<str>,
}

impl TelemetryPublisher {
    /// Publishes `telemetry` (never waits: a full observer buffer loses its oldest sample);
    /// returns how many observers got it.
    pub fn send(&self, telemetry: &Telemetry) -> Result<usize, IpcError> {
        send_copy(&self.publisher, &self.service, *telemetry)
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// An observer's end of `<ns>/telemetry`.
#[derive(Debug)]
pub struct TelemetrySubscriber {
    subscriber: Subscriber<IpcService, Telemetry, ()>,
    service: Arc<str>,
}

impl TelemetrySubscriber {
    /// The oldest telemetry not yet received, or `None` when the buffer is empty.
    pub fn receive(&self) -> Result<Option<Telemetry>, IpcError> {
        match self.subscriber.receive() {
            Ok(sample) => Ok(sample.map(|s| *s.payload())),
            Err(error) => Err(IpcError::Receive {
                service: self.service.clone(),
                error,
            }),
        }
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}
