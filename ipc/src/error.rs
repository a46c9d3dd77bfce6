//! The one error type of `deburr-ipc`: each variant says what was wrong, on which service, and
//! what would be accepted. Variants returned on the streaming path (`send`, `receive`) hold the
//! service name as a shared `Arc<str>` (cloned, not allocated) and never allocate.

use core::time::Duration;

use std::sync::Arc;

/// Anything that can go wrong while setting up or using the deburr iceoryx2 services.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IpcError {
    /// The service namespace is not acceptable.
    #[error("invalid iceoryx2 namespace \"{namespace}\": {reason}; accepted: 1 to {max} characters, segments of ASCII letters, digits, '_', '-' or '.' separated by single '/', e.g. \"deburr/m16ib\"", max = crate::names::MAX_NAMESPACE_LEN)]
    InvalidNamespace {
        /// The namespace given.
        namespace: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The iceoryx2 file prefix is not acceptable.
    #[error("invalid iceoryx2 prefix \"{prefix}\" (from {source_of_prefix}): {reason}; accepted: 1 to {max} ASCII letters, digits, '_', '-' or '.'", max = crate::setup::MAX_PREFIX_LEN)]
    InvalidPrefix {
        /// The prefix given.
        prefix: String,
        /// Where it came from (argument or environment variable).
        source_of_prefix: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The node name is not acceptable.
    #[error("invalid iceoryx2 node name \"{name}\": {reason}; accepted: 1 to 128 UTF-8 bytes")]
    InvalidNodeName {
        /// The name given.
        name: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The iceoryx2 TOML config file could not be used.
    #[error("cannot use the iceoryx2 config file {path}: {reason}")]
    ConfigFile {
        /// The path given.
        path: String,
        /// What went wrong (iceoryx2's error).
        reason: String,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node \"{name}\": {reason}")]
    NodeCreation {
        /// The node name.
        name: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// The lookahead is out of range.
    #[error("invalid lookahead {lookahead}: accepted 1 to {max}", max = crate::services::MAX_LOOKAHEAD)]
    InvalidLookahead {
        /// The lookahead given.
        lookahead: usize,
    },
    /// The setpoint service exists with another subscriber buffer than this process's lookahead.
    #[error("the setpoint service {service} exists with a subscriber buffer of {existing}; this {role} asked for lookahead {requested}: start both with the same --lookahead (a controller that is not deburr's: its subscriber buffer is the lookahead, see docs/controller-contract.md)")]
    LookaheadMismatch {
        /// The service.
        service: Arc<str>,
        /// Subscriber buffer (lookahead) of the existing service.
        existing: usize,
        /// Lookahead this process asked for.
        requested: usize,
        /// "planner" or "controller".
        role: &'static str,
    },
    /// A controller subscribed to the setpoint service with another buffer size than the
    /// planner's lookahead (iceoryx2 accepts any buffer up to the service's maximum).
    #[error("the controller subscribed to {service} has a buffer of {buffer} setpoints, but this planner's lookahead is {lookahead}: the subscriber buffer must equal the lookahead (docs/controller-contract.md); subscribe with a buffer of {lookahead}, or start the planner with --lookahead {buffer}")]
    ControllerBufferMismatch {
        /// The service.
        service: Arc<str>,
        /// The buffer size the controller's subscriber asked for.
        buffer: usize,
        /// The planner's lookahead.
        lookahead: usize,
    },
    /// The service exists with other QoS settings (not the lookahead) than this build uses.
    #[error("the service {service} exists with {setting} = {existing}, but deburr's QoS is {expected}: whoever created it does not follow the controller contract (docs/controller-contract.md gives every QoS value), or is another deburr version; stop all its processes and start them with the contract's settings")]
    QosMismatch {
        /// The service.
        service: Arc<str>,
        /// Which setting differs.
        setting: &'static str,
        /// Its value in the existing service.
        existing: String,
        /// The value this build uses.
        expected: String,
    },
    /// A peer uses another payload type (another layout version) on the same service.
    #[error("layout version mismatch on {service}: the service carries \"{existing_type}\" ({existing_size} bytes) but this process uses \"{expected_type}\" ({expected_size} bytes): a peer must use the type name and layout of docs/controller-contract.md (for deburr's own planner and controller: the same layout version)")]
    LayoutMismatch {
        /// The service.
        service: Arc<str>,
        /// Type name of the existing service's payload.
        existing_type: String,
        /// Payload size of the existing service.
        existing_size: usize,
        /// Type name this process uses.
        expected_type: &'static str,
        /// Payload size this process uses.
        expected_size: usize,
    },
    /// The service's single publisher slot is taken.
    #[error(
        "another {role} is already publishing on {service}; stop it first (only one is accepted)"
    )]
    AnotherPublisher {
        /// The service.
        service: Arc<str>,
        /// "planner" or "controller".
        role: &'static str,
    },
    /// The service's subscriber slots are taken.
    #[error(
        "another {role} is already subscribed to {service}; stop it first (at most {max} accepted)"
    )]
    AnotherSubscriber {
        /// The service.
        service: Arc<str>,
        /// "controller" or "planner".
        role: &'static str,
        /// How many subscribers the service accepts.
        max: usize,
    },
    /// Opening or creating the service failed for another reason.
    #[error("cannot open or create the iceoryx2 service {service}: {reason}")]
    Service {
        /// The service (or the name that was tried).
        service: String,
        /// iceoryx2's error, and what to do about it.
        reason: String,
    },
    /// Creating a publisher or subscriber port failed for another reason.
    #[error("cannot create a {port} on {service}: {reason}")]
    Port {
        /// The service.
        service: Arc<str>,
        /// "publisher" or "subscriber".
        port: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
    /// The bounded backpressure wait ran out: the controller's buffer stayed full.
    #[error("controller stopped consuming for {} ms on {service} (its buffer stayed full for the whole bounded wait); the setpoint was not delivered", .waited.as_millis())]
    ControllerStalled {
        /// The service.
        service: Arc<str>,
        /// How long the send waited.
        waited: Duration,
    },
    /// The controller's node died while the send waited on its full buffer.
    #[error("the controller on {service} went away (its process died) while the planner waited {} ms for buffer space; the setpoint was not delivered", .waited.as_millis())]
    ControllerGone {
        /// The service.
        service: Arc<str>,
        /// How long the send waited before noticing.
        waited: Duration,
    },
    /// No connected controller received the setpoint.
    #[error("no controller is connected to {service} (none subscribed, or it has not received yet and its buffer is full); the setpoint was not delivered")]
    NoController {
        /// The service.
        service: Arc<str>,
    },
    /// Sending failed inside iceoryx2.
    #[error("sending on {service} failed: {error:?}")]
    Send {
        /// The service.
        service: Arc<str>,
        /// iceoryx2's error.
        error: iceoryx2::port::SendError,
    },
    /// Loaning a sample failed inside iceoryx2.
    #[error("loaning a sample on {service} failed: {error:?}")]
    Loan {
        /// The service.
        service: Arc<str>,
        /// iceoryx2's error.
        error: iceoryx2::port::LoanError,
    },
    /// Receiving failed inside iceoryx2.
    #[error("receiving on {service} failed: {error:?}")]
    Receive {
        /// The service.
        service: Arc<str>,
        /// iceoryx2's error.
        error: iceoryx2::port::ReceiveError,
    },
    /// Connecting a port to its peers failed inside iceoryx2.
    #[error("updating the connections on {service} failed: {error:?}")]
    Connection {
        /// The service.
        service: Arc<str>,
        /// iceoryx2's error.
        error: iceoryx2::port::update_connections::ConnectionFailure,
    },
}

impl IpcError {
    /// True when a `send` did not deliver the setpoint but the same setpoint may be sent again
    /// later (no controller yet, a stalled controller, or a controller that died).
    pub fn is_not_delivered(&self) -> bool {
        matches!(
            self,
            Self::NoController { .. }
                | Self::ControllerStalled { .. }
                | Self::ControllerGone { .. }
        )
    }
}
