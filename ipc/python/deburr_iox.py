"""Opening deburr's iceoryx2 services from Python exactly as deburr opens them.

A thin layer over the iceoryx2 Python bindings (``pip install iceoryx2==0.10.0``, the version
deburr is built with: ``deburr_wire.ICEORYX2_VERSION``) and the generated ``deburr_wire`` module:

* :func:`build_config` makes the iceoryx2 config the way deburr does: iceoryx2's built-in
  defaults (no implicit config file lookup, unlike a bare ``NodeBuilder``), or a given iceoryx2
  TOML file, then the prefix from the argument, else ``$DEBURR_IOX_PREFIX``, else the config's
  own (``iox2_``). Processes meet only under the same prefix.
* :func:`open_setpoint_service` and :func:`open_feedback_service` open (or create) the services
  with deburr's QoS and, like deburr, refuse an existing service whose settings differ (iceoryx2
  alone accepts a service whose limits are larger than asked for).
* :func:`setpoint_subscriber` and :func:`feedback_publisher` make the controller's two ports.
* :func:`open_feed_service` and :func:`open_telemetry_service` open the operator's and the
  observers' services: :func:`feed_publisher` and :func:`send_feed` set the feed override as
  ``deburr feed`` does (1-100 %); :func:`telemetry_subscriber` and :func:`take_telemetry` read
  what each controller tick did, as ``deburr monitor`` does.

The rules a controller must follow are in docs/controller-contract.md.
"""

import os
import re
import time

import iceoryx2 as iox2

import deburr_wire as wire

_PREFIX_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


class ContractError(Exception):
    """A value or an existing service that deburr's contract does not accept."""


def build_config(prefix=None, config_file=None):
    """The iceoryx2 config deburr would use with ``--iox-config config_file`` and ``prefix``."""
    if config_file is not None:
        config = iox2.config.from_file(iox2.FilePath.new(str(config_file)))
    else:
        config = iox2.config.default()
    source = "the prefix argument"
    if prefix is None:
        prefix = os.environ.get(wire.PREFIX_ENV_VAR) or None
        source = f"the environment variable {wire.PREFIX_ENV_VAR}"
    if prefix is not None:
        if not (0 < len(prefix) <= wire.MAX_PREFIX_LEN and _PREFIX_RE.match(prefix)):
            raise ContractError(
                f'invalid iceoryx2 prefix "{prefix}" (from {source}): accepted 1 to '
                f"{wire.MAX_PREFIX_LEN} ASCII letters, digits, '_', '-' or '.'"
            )
        config.global_cfg.prefix = iox2.FileName.new(prefix)
    return config


def create_node(config, name):
    """An inter-process iceoryx2 node named ``name`` with ``config``."""
    return (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .config(config)
        .create(iox2.ServiceType.Ipc)
    )


def service_name(namespace, suffix):
    """``<namespace>/<suffix>``, e.g. ``deburr/m16ib/setpoints``."""
    return f"{namespace}/{suffix}"


def _check_existing(name, static, expected, lookahead=None):
    """Raises ContractError naming the first setting of ``static`` that differs from ``expected``."""
    for setting, want in expected:
        have = getattr(static, setting)
        if have != want and setting == "subscriber_max_buffer_size" and lookahead is not None:
            raise ContractError(
                f"the setpoint service {name} exists with a subscriber buffer (lookahead) of {have}, "
                f"but this controller asked for lookahead {lookahead}: the subscriber buffer must be "
                f"the planner's --lookahead (docs/controller-contract.md); use --lookahead {have}"
            )
        if have != want:
            raise ContractError(
                f"the service {name} exists with {setting} = {have}, but deburr's contract says "
                f"{want} (docs/controller-contract.md); every process on it must open it alike"
            )


def open_setpoint_service(node, namespace=wire.DEFAULT_NAMESPACE, lookahead=wire.DEFAULT_LOOKAHEAD):
    """Opens or creates ``<namespace>/setpoints`` with deburr's QoS and subscriber buffer ``lookahead``."""
    if not 1 <= lookahead <= wire.MAX_LOOKAHEAD:
        raise ContractError(f"invalid lookahead {lookahead}: accepted 1 to {wire.MAX_LOOKAHEAD}")
    name = service_name(namespace, wire.SETPOINTS_SUFFIX)
    service = (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(wire.Setpoint)
        .max_publishers(wire.SETPOINT_MAX_PUBLISHERS)
        .max_subscribers(wire.SETPOINT_MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(lookahead)
        .history_size(wire.SETPOINT_HISTORY_SIZE)
        .subscriber_max_borrowed_samples(wire.SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES)
        .enable_safe_overflow(wire.SETPOINT_SAFE_OVERFLOW)
        .max_nodes(wire.MAX_NODES_PER_SERVICE)
        .open_or_create()
    )
    _check_existing(
        name,
        service.static_config,
        [
            ("subscriber_max_buffer_size", lookahead),
            ("max_publishers", wire.SETPOINT_MAX_PUBLISHERS),
            ("max_subscribers", wire.SETPOINT_MAX_SUBSCRIBERS),
            ("history_size", wire.SETPOINT_HISTORY_SIZE),
            ("subscriber_max_borrowed_samples", wire.SETPOINT_SUBSCRIBER_MAX_BORROWED_SAMPLES),
            ("has_safe_overflow", wire.SETPOINT_SAFE_OVERFLOW),
            ("max_nodes", wire.MAX_NODES_PER_SERVICE),
        ],
        lookahead=lookahead,
    )
    return service


def open_feedback_service(node, namespace=wire.DEFAULT_NAMESPACE):
    """Opens or creates ``<namespace>/feedback`` with deburr's QoS."""
    name = service_name(namespace, wire.FEEDBACK_SUFFIX)
    service = (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(wire.ControllerFeedback)
        .max_publishers(wire.FEEDBACK_MAX_PUBLISHERS)
        .max_subscribers(wire.MAX_FEEDBACK_SUBSCRIBERS)
        .subscriber_max_buffer_size(wire.FEEDBACK_SUBSCRIBER_BUFFER_SIZE)
        .history_size(wire.FEEDBACK_HISTORY_SIZE)
        .subscriber_max_borrowed_samples(wire.FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES)
        .enable_safe_overflow(wire.FEEDBACK_SAFE_OVERFLOW)
        .max_nodes(wire.MAX_NODES_PER_SERVICE)
        .open_or_create()
    )
    _check_existing(
        name,
        service.static_config,
        [
            ("subscriber_max_buffer_size", wire.FEEDBACK_SUBSCRIBER_BUFFER_SIZE),
            ("max_publishers", wire.FEEDBACK_MAX_PUBLISHERS),
            ("max_subscribers", wire.MAX_FEEDBACK_SUBSCRIBERS),
            ("history_size", wire.FEEDBACK_HISTORY_SIZE),
            ("subscriber_max_borrowed_samples", wire.FEEDBACK_SUBSCRIBER_MAX_BORROWED_SAMPLES),
            ("has_safe_overflow", wire.FEEDBACK_SAFE_OVERFLOW),
            ("max_nodes", wire.MAX_NODES_PER_SERVICE),
        ],
    )
    return service


def _open_observed(node, namespace, suffix, payload, settings):
    """Opens or creates ``<namespace>/<suffix>`` carrying ``payload`` with the QoS ``settings``
    (``(iceoryx2 builder setting, value)`` pairs), refusing an existing service that differs."""
    name = service_name(namespace, suffix)
    builder = node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(payload)
    for setting, value in settings:
        builder = getattr(builder, setting)(value)
    service = builder.open_or_create()
    static_names = {
        "max_publishers": "max_publishers",
        "max_subscribers": "max_subscribers",
        "subscriber_max_buffer_size": "subscriber_max_buffer_size",
        "history_size": "history_size",
        "subscriber_max_borrowed_samples": "subscriber_max_borrowed_samples",
        "enable_safe_overflow": "has_safe_overflow",
        "max_nodes": "max_nodes",
    }
    _check_existing(name, service.static_config, [(static_names[k], v) for k, v in settings])
    return service


def open_feed_service(node, namespace=wire.DEFAULT_NAMESPACE):
    """Opens or creates ``<namespace>/feed`` (the operator's feed override) with deburr's QoS."""
    return _open_observed(
        node,
        namespace,
        wire.FEED_SUFFIX,
        wire.FeedOverride,
        [
            ("max_publishers", wire.FEED_MAX_PUBLISHERS),
            ("max_subscribers", wire.FEED_MAX_SUBSCRIBERS),
            ("subscriber_max_buffer_size", wire.FEED_SUBSCRIBER_BUFFER_SIZE),
            ("history_size", wire.FEED_HISTORY_SIZE),
            ("subscriber_max_borrowed_samples", wire.FEED_SUBSCRIBER_MAX_BORROWED_SAMPLES),
            ("enable_safe_overflow", wire.FEED_SAFE_OVERFLOW),
            ("max_nodes", wire.MAX_NODES_PER_SERVICE),
        ],
    )


def open_telemetry_service(node, namespace=wire.DEFAULT_NAMESPACE):
    """Opens or creates ``<namespace>/telemetry`` (what each tick did) with deburr's QoS."""
    return _open_observed(
        node,
        namespace,
        wire.TELEMETRY_SUFFIX,
        wire.Telemetry,
        [
            ("max_publishers", wire.TELEMETRY_MAX_PUBLISHERS),
            ("max_subscribers", wire.TELEMETRY_MAX_SUBSCRIBERS),
            ("subscriber_max_buffer_size", wire.TELEMETRY_SUBSCRIBER_BUFFER_SIZE),
            ("history_size", wire.TELEMETRY_HISTORY_SIZE),
            ("subscriber_max_borrowed_samples", wire.TELEMETRY_SUBSCRIBER_MAX_BORROWED_SAMPLES),
            ("enable_safe_overflow", wire.TELEMETRY_SAFE_OVERFLOW),
            ("max_nodes", wire.MAX_NODES_PER_SERVICE),
        ],
    )


def feed_publisher(service):
    """An operator's feed publisher, as ``deburr feed``'s: never waits on the controller."""
    return (
        service.publisher_builder()
        .max_loaned_samples(wire.PUBLISHER_MAX_LOANED_SAMPLES)
        .backpressure_strategy(getattr(iox2.BackpressureStrategy, wire.FEED_BACKPRESSURE))
        .create()
    )


def send_feed(publisher, percent):
    """Sends the feed override ``percent`` (an integer, 1-100) as ``deburr feed percent`` does."""
    if isinstance(percent, bool) or not isinstance(percent, int) or not (
        wire.MIN_FEED_PERCENT <= percent <= wire.MAX_FEED_PERCENT
    ):
        raise ContractError(
            f"invalid feed override {percent!r}: accepted an integer from "
            f"{wire.MIN_FEED_PERCENT} to {wire.MAX_FEED_PERCENT} (%)"
        )
    publisher.send_copy(
        wire.FeedOverride(publish_time_ns=time.monotonic_ns(), percent=percent, sender_id=os.getpid())
    )


def telemetry_subscriber(service):
    """An observer's telemetry subscriber: a buffer of the last ticks, the oldest lost if full."""
    return (
        service.subscriber_builder()
        .buffer_size(wire.TELEMETRY_SUBSCRIBER_BUFFER_SIZE)
        .create()
    )


def take_telemetry(subscriber):
    """The oldest buffered tick as a ``deburr_wire.Telemetry`` copy (its slot freed), or None."""
    sample = subscriber.receive()
    if sample is None:
        return None
    try:
        return wire.Telemetry.from_buffer_copy(sample.payload().contents)
    finally:
        sample.delete()


def setpoint_subscriber(service, lookahead=wire.DEFAULT_LOOKAHEAD):
    """The controller's subscriber: a buffer of exactly ``lookahead`` setpoints."""
    return service.subscriber_builder().buffer_size(lookahead).create()


def feedback_publisher(service):
    """The controller's feedback publisher: one loan at a time, never waits on a reader."""
    return (
        service.publisher_builder()
        .max_loaned_samples(wire.PUBLISHER_MAX_LOANED_SAMPLES)
        .backpressure_strategy(getattr(iox2.BackpressureStrategy, wire.FEEDBACK_BACKPRESSURE))
        .create()
    )


def take(subscriber):
    """The oldest buffered setpoint as a ``deburr_wire.Setpoint`` copy (its slot freed at once), or None."""
    sample = subscriber.receive()
    if sample is None:
        return None
    try:
        return wire.Setpoint.from_buffer_copy(sample.payload().contents)
    finally:
        sample.delete()
