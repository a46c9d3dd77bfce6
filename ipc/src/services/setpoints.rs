//! `<ns>/setpoints`: the planner's publisher, whose `send` waits (bounded) on a full controller
//! buffer and notices a controller that died, and the controller's subscriber. The planner
//! refuses a controller whose subscriber buffer is not its lookahead, whichever process came
//! first: iceoryx2 lets a subscriber ask for any buffer up to the service's maximum, and its
//! dynamic config shows what each connected subscriber asked for.

use core::sync::atomic::{AtomicU64, AtomicU8, AtomicUsize, Ordering};
use core::time::Duration;
use std::sync::Arc;

use iceoryx2::node::NodeView;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{BackpressureAction, BackpressureInfo, SendError};
use iceoryx2::prelude::{CallbackProgression, Node, NodeState, PortFactory as _};

use super::qos::{connect, create_port, open_pubsub, setpoint_qos, Factory};
use super::{Role, LIVENESS_CHECK_INTERVAL, MAX_LOOKAHEAD};
use crate::names::Namespace;
use crate::wire::{Setpoint, SETPOINT_TYPE_NAME};
use crate::{IpcError, IpcService};
use iceoryx2::service::Service;

/// `checked` value meaning: look at the controllers before the next send.
const UNCHECKED: usize = usize::MAX;

/// The opened `<ns>/setpoints` service; makes the planner's publisher or the controller's
/// subscriber. `S` is the service flavour of the node that opened it: the thread-safe
/// [`IpcService`] by default, [`crate::TickService`] for a subscriber that stays on the thread
/// that made it (no mutex around its port state).
#[derive(Debug)]
pub struct SetpointService<S: Service = IpcService> {
    factory: Arc<Factory<Setpoint, S>>,
    name: Arc<str>,
    lookahead: usize,
    /// How many controllers were connected when their buffers were last checked (shared with
    /// the publisher; [`UNCHECKED`] forces a check).
    checked: Arc<AtomicUsize>,
}

/// Opens (or creates) `<ns>/setpoints` with lookahead `lookahead`; an existing service with
/// another lookahead, QoS or setpoint layout is refused with an error that says what differs,
/// and so, for the planner, is a connected controller whose buffer is not `lookahead`.
pub fn open_setpoint_service<S: Service>(
    node: &Node<S>,
    namespace: &Namespace,
    lookahead: usize,
    role: Role,
) -> Result<SetpointService<S>, IpcError> {
    if lookahead == 0 || lookahead > MAX_LOOKAHEAD {
        return Err(IpcError::InvalidLookahead { lookahead });
    }
    let (name, factory) = open_pubsub::<Setpoint, S>(
        node,
        &namespace.setpoints(),
        &setpoint_qos(lookahead),
        SETPOINT_TYPE_NAME,
        role,
    )?;
    let service = SetpointService {
        factory: Arc::new(factory),
        name,
        lookahead,
        checked: Arc::new(AtomicUsize::new(UNCHECKED)),
    };
    if role == Role::Planner {
        service.check_controller_buffers()?;
    }
    Ok(service)
}

impl<S: Service> SetpointService<S> {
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
        controller_count(&self.factory, &self.checked)
    }

    /// Number of planners (publishers) currently registered.
    pub fn planner_count(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// Removes the stale resources of dead nodes attached to this service; returns how many.
    pub fn cleanup_dead_nodes(&self) -> u64 {
        let removed = self.factory.try_cleanup_dead_nodes().cleanups;
        if removed > 0 {
            // A controller's slot may have been freed for a successor: look at it before sending.
            self.checked.store(UNCHECKED, Ordering::Relaxed);
        }
        removed
    }

    /// Refuses a connected controller whose subscriber buffer is not the lookahead, with
    /// [`IpcError::ControllerBufferMismatch`] naming both. Lists the subscribers (allocates).
    pub fn check_controller_buffers(&self) -> Result<(), IpcError> {
        check_buffers(&self.factory, &self.name, self.lookahead, &self.checked)
    }

    /// Creates the (single) controller subscriber with a buffer of `lookahead` setpoints, already
    /// connected to the publisher if there is one. A second one is refused with
    /// [`IpcError::AnotherSubscriber`].
    pub fn subscriber(&self) -> Result<SetpointSubscriber<S>, IpcError> {
        let subscriber = create_port(&self.factory, &self.name, (Role::Controller, 1), || {
            self.factory
                .subscriber_builder()
                .buffer_size(self.lookahead)
                .create()
        })?;
        let s = SetpointSubscriber {
            subscriber,
            factory: Arc::clone(&self.factory),
            service: self.name.clone(),
        };
        s.connect()?;
        Ok(s)
    }
}

impl SetpointService {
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
        let publisher = create_port(&self.factory, &self.name, (Role::Planner, 1), || {
            let handler_state = Arc::clone(&wait);
            self.factory
                .publisher_builder()
                .max_loaned_samples(super::PUBLISHER_MAX_LOANED_SAMPLES)
                .backpressure_strategy(super::SETPOINT_BACKPRESSURE)
                .set_backpressure_handler(move |info: &BackpressureInfo| {
                    handler_state.on_backpressure(info)
                })
                .create()
        })?;
        self.check_controller_buffers()?;
        Ok(SetpointPublisher {
            publisher,
            wait,
            service: self.name.clone(),
            lookahead: self.lookahead,
            checked: Arc::clone(&self.checked),
        })
    }
}

/// The number of controllers; a number other than the one last checked forces a check before
/// the next send (a controller replaced between two sends shows as 0 in between).
fn controller_count<S: Service>(factory: &Factory<Setpoint, S>, checked: &AtomicUsize) -> usize {
    let n = factory.dynamic_config().number_of_subscribers();
    if n != checked.load(Ordering::Relaxed) {
        checked.store(UNCHECKED, Ordering::Relaxed);
    }
    n
}

/// Every connected subscriber's buffer must be `lookahead`; records how many were checked.
fn check_buffers<S: Service>(
    factory: &Factory<Setpoint, S>,
    service: &Arc<str>,
    lookahead: usize,
    checked: &AtomicUsize,
) -> Result<(), IpcError> {
    let mut count = 0;
    let mut wrong = None;
    factory.dynamic_config().list_subscribers(|details| {
        count += 1;
        if details.buffer_size != lookahead {
            wrong = Some(details.buffer_size);
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    });
    if let Some(buffer) = wrong {
        checked.store(UNCHECKED, Ordering::Relaxed);
        return Err(IpcError::ControllerBufferMismatch {
            service: service.clone(),
            buffer,
            lookahead,
        });
    }
    checked.store(count, Ordering::Relaxed);
    Ok(())
}

fn duration_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

/// How long a planner that found its controller dead keeps cleaning up after it.
const DEAD_CLEANUP_WAIT: Duration = Duration::from_millis(500);
/// Between two clean-up tries.
const DEAD_CLEANUP_RETRY: Duration = Duration::from_millis(2);

const VERDICT_NONE: u8 = 0;
const VERDICT_STALLED: u8 = 1;
const VERDICT_GONE: u8 = 2;

/// State shared between a [`SetpointPublisher`] and its backpressure handler.
#[derive(Debug)]
struct WaitState {
    factory: Arc<Factory<Setpoint>>,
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
    lookahead: usize,
    checked: Arc<AtomicUsize>,
}

impl SetpointPublisher {
    /// Cleans up the nodes of dead controllers until one is cleaned or none is registered, for at most
    /// [`DEAD_CLEANUP_WAIT`]: iceoryx2 reports a SIGKILLed node dead a moment before its
    /// resources can be cleaned (seen: the first try removes nothing, one 40 ms later does).
    /// Returns how many were removed.
    fn clean_up_dead_controller(&self) -> u64 {
        let start = std::time::Instant::now();
        let mut removed = 0;
        loop {
            removed += self.wait.factory.try_cleanup_dead_nodes().cleanups;
            let left = self.wait.factory.dynamic_config().number_of_subscribers();
            // One cleaned, or none left (a successor may already have subscribed: it is alive).
            if removed > 0 || left == 0 || start.elapsed() >= DEAD_CLEANUP_WAIT {
                return removed;
            }
            std::thread::sleep(DEAD_CLEANUP_RETRY);
        }
    }

    /// Delivers `setpoint` to the controller. Waits while the controller's buffer is full, at most
    /// the publisher's `max_wait`. On [`IpcError::is_not_delivered`] errors the setpoint was not
    /// delivered and the same one may be sent again. A controller whose buffer is not the
    /// lookahead is refused before anything reaches it ([`IpcError::ControllerBufferMismatch`]).
    /// Allocates one ~100-byte heap block per call (iceoryx2 0.10's `loan_uninit` wraps every
    /// sample's state in an `Arc`), freed by the send, and a few more when it looks at the
    /// controllers' buffers (only when they may have changed, see `check_controllers`).
    pub fn send(&self, setpoint: &Setpoint) -> Result<(), IpcError> {
        let service = &self.service;
        self.check_controllers()?;
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|error| IpcError::Loan {
                service: service.clone(),
                error,
            })?;
        let sample = sample.write_payload(*setpoint);
        self.wait.verdict.store(VERDICT_NONE, Ordering::Relaxed);
        let sent = match sample.send() {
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
                        let removed = self.clean_up_dead_controller();
                        tracing::warn!(service = %service, removed, "controller died while the planner waited for buffer space");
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
        };
        if sent.is_err() {
            // Whatever went wrong, a new controller may be next: look at it before sending.
            self.checked.store(UNCHECKED, Ordering::Relaxed);
        }
        sent
    }

    /// Refuses a connected controller whose buffer is not the lookahead, and a send with no
    /// controller ([`IpcError::NoController`], as iceoryx2 would have said after it). Costs one read of the
    /// number of controllers; lists them (allocates) only when something may have changed: their
    /// number differs from the last check (here or in any look of this process), a send failed,
    /// `connect` ran, or dead nodes were cleaned up.
    fn check_controllers(&self) -> Result<(), IpcError> {
        let n = controller_count(&self.wait.factory, &self.checked);
        if n == 0 {
            // Not sent at all: a sample sent now would reach a controller that subscribes
            // between this look and the send, unchecked (iceoryx2 connects it during the send).
            return Err(IpcError::NoController {
                service: self.service.clone(),
            });
        }
        if self.checked.load(Ordering::Relaxed) == n {
            return Ok(());
        }
        check_buffers(
            &self.wait.factory,
            &self.service,
            self.lookahead,
            &self.checked,
        )
    }

    /// Number of controllers registered on the service (0 or 1), dead ones until cleaned up.
    pub fn controller_count(&self) -> usize {
        controller_count(&self.wait.factory, &self.checked)
    }

    /// Connects to a controller that subscribed since the last `send` (done by `send` itself too).
    pub fn connect(&self) -> Result<(), IpcError> {
        self.checked.store(UNCHECKED, Ordering::Relaxed);
        connect(&self.publisher, &self.service)
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// The controller's end of `<ns>/setpoints`, of the service flavour `S` (see [`SetpointService`]).
#[derive(Debug)]
pub struct SetpointSubscriber<S: Service = IpcService> {
    subscriber: Subscriber<S, Setpoint, ()>,
    factory: Arc<Factory<Setpoint, S>>,
    service: Arc<str>,
}

impl<S: Service> SetpointSubscriber<S> {
    /// Takes the oldest buffered setpoint (a 136-byte copy; the slot is freed at once), or `None`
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
        connect(&self.subscriber, &self.service)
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
