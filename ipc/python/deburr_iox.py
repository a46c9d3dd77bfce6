"""Opening deburr's two iceoryx2 services from Python exactly as deburr opens them.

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

The rules a controller must follow are in docs/controller-contract.md.
"""

import os
import re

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
