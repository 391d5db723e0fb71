"""Helpers shared by the gmss_ros nodes (player, coupling, bounds): parameters, publishing, taking messages.

QoS profiles are in :mod:`gmss_ros.nodes.topics` (re-exported here: :func:`block_publisher_qos`,
:func:`block_subscription_qos`, :func:`latched_qos`, :func:`clock_qos`); the process environment in
:mod:`gmss_ros.nodes.runtime`, :func:`run_node` in :mod:`gmss_ros.nodes.launch` (re-exported here).

Publishing
----------
Block topics are RELIABLE + VOLATILE + KEEP_ALL at both ends.  The publisher keeps a bounded
number of unacknowledged blocks in flight (:class:`AckWindow`), so a subscriber that does not keep
up throttles the producer instead of losing data; should the DDS writer's KEEP_ALL limit still be
hit, ``publish`` times out without storing the block and :func:`publish_with_backpressure` retries it.

GIL caveat (measured with rclpy 7.1.6): ``Publisher.wait_for_all_acked(timeout)``
and a ``publish`` blocked on a full KEEP_ALL writer hold the GIL, starving every
other Python thread of the process (an in-process subscriber's executor stops
taking messages); use :func:`wait_all_acked` / :class:`AckWindow`, which only
make non-blocking checks and sleep in between.

Parameters
----------
:func:`declare_parameters` declares a node's whole table (:mod:`gmss_ros.nodes.params`)
with full ``ParameterDescriptor`` s (description, range, read_only) and rejects an
override the node does not declare (:func:`check_overrides`);
:func:`declare_parameter` / :func:`declare_string_array` declare one parameter.
"""
from __future__ import annotations

import difflib
import inspect
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.exceptions import InvalidHandle, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from gmss_ros.nodes import launch
from gmss_ros.nodes.launch import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, ShutdownRequest, override_names, run_node
from gmss_ros.nodes.params import NODES, RCLPY_PARAMETERS, NodeConfigError, NodeInfo, ParamSpec, known_names
from gmss_ros.nodes.runtime import fastdds_profile, keep_heap, make_executor, trace, use_fastdds_profile
from gmss_ros.nodes.topics import block_qos, clock_qos, latched_qos

__all__ = [
    "EXIT_OK",
    "EXIT_FAILURE",
    "EXIT_BAD_INPUT",
    "RCLError",
    "NodeConfigError",
    "ParamSpec",
    "block_publisher_qos",
    "block_subscription_qos",
    "latched_qos",
    "clock_qos",
    "declare_parameter",
    "declare_string_array",
    "declare_parameters",
    "check_overrides",
    "all_acked",
    "wait_all_acked",
    "AckWindow",
    "publish_with_backpressure",
    "with_message_info",
    "take_queued",
    "ShutdownRequest",
    "run_node",
    "make_executor",
    "keep_heap",
    "fastdds_profile",
    "use_fastdds_profile",
    "trace",
]

_ZERO = Duration(seconds=0)
RCLError = launch.rcl_error()

# --------------------------------------------------------------------------- QoS (gmss_ros.nodes.topics)

block_publisher_qos = block_subscription_qos = block_qos


# --------------------------------------------------------------------------- parameters


def declare_parameter(
    node: Node,
    name: str,
    default: Any,
    description: str,
    *,
    read_only: bool = False,
    min_value: float | int | None = None,
    max_value: float | int | None = None,
    step: float | int = 0,
    constraints: str = "",
) -> Any:
    """Declare a statically typed parameter with a descriptor and return its (possibly overridden) value.

    Parameters
    ----------
    node : rclpy.node.Node
    name : str
    default : bool, int, float, str or list
        Default value; its type fixes the parameter type.  An ``int`` default
        makes an integer parameter (use ``1.0``, not ``1``, for doubles).
    description : str
        Human-readable description including the unit.
    read_only : bool
        Refuse changes after start-up.
    min_value, max_value : number, optional
        Inclusive range (both or neither).  Doubles get a ``FloatingPointRange``,
        integers an ``IntegerRange``; rclpy then rejects out-of-range overrides.
    step : number
        Range step (0 = continuous).
    constraints : str
        Free-text ``additional_constraints``.

    Returns
    -------
    The parameter value.

    Raises
    ------
    rclpy.exceptions.ParameterException
        An override has the wrong type or is out of range.
    """
    desc = ParameterDescriptor(description=description, read_only=read_only, additional_constraints=constraints)
    if (min_value is None) != (max_value is None):
        raise ValueError(f"parameter {name!r}: give both min_value and max_value or neither")
    if min_value is not None:
        if isinstance(default, bool):
            raise ValueError(f"parameter {name!r}: a bool parameter cannot have a range")
        if isinstance(default, int):
            desc.integer_range = [IntegerRange(from_value=int(min_value), to_value=int(max_value), step=int(step))]
        elif isinstance(default, float):
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(min_value), to_value=float(max_value), step=float(step))
            ]
        else:
            raise ValueError(f"parameter {name!r}: ranges apply to int/float parameters only")
    return node.declare_parameter(name, default, desc).value


def declare_string_array(
    node: Node, name: str, description: str, *, read_only: bool = False, constraints: str = "",
    default: Sequence[str] = (),
) -> list[str]:
    """Declare a ``string[]`` parameter (default: ``default``, else the empty list); return its value.

    rclpy cannot infer ``STRING_ARRAY`` from ``[]``, so without a default the parameter is
    declared by type; when it is not overridden the result is ``[]``.  Empty strings are
    dropped (``-p name:="['']"`` also means "none").
    """
    desc = ParameterDescriptor(description=description, read_only=read_only, additional_constraints=constraints)
    if default:
        node.declare_parameter(name, [str(v) for v in default], desc)
    else:
        node.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc)
    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        return []
    return [str(v) for v in (value or []) if str(v)]


def declare_parameters(node: Node, info: NodeInfo, *, read_only: bool = True) -> dict[str, Any]:
    """Declare every parameter of a node's table, reject unknown overrides, return ``{name: value}``.

    Parameters
    ----------
    node : rclpy.node.Node
    info : gmss_ros.nodes.params.NodeInfo
        The node's table (:mod:`gmss_ros.nodes.params`).
    read_only : bool
        Declare the table's read-only parameters read-only (false: a managed node, which refuses their changes
        itself outside ``unconfigured``, :mod:`gmss_ros.nodes.managed`).

    Returns
    -------
    dict
        Declared (possibly overridden) values, ``[]`` for an unset ``string[]``.

    Raises
    ------
    NodeConfigError
        An override names a parameter the node does not declare (:func:`check_overrides`).
    rclpy.exceptions.ParameterException
        An override has the wrong type or is out of range.
    """
    check_overrides(node, info)
    values: dict[str, Any] = {}
    for p in info.parameters:
        if p.string_array:
            values[p.name] = declare_string_array(node, p.name, p.description, read_only=p.read_only and read_only,
                                                  constraints=p.constraints, default=p.default or ())
        else:
            default = p.default() if callable(p.default) else p.default
            values[p.name] = declare_parameter(
                node, p.name, default, p.description, read_only=p.read_only and read_only, min_value=p.min_value,
                max_value=p.max_value, step=p.step, constraints=p.constraints)
    return values


def check_overrides(node: Node, info: NodeInfo, argv: Sequence[str] | None = None) -> None:
    """Raise :class:`NodeConfigError` if an override names a parameter ``node`` does not declare.

    Overrides are what rclpy matched to this node (``-p`` rules, ``parameter_overrides``,
    file sections naming the node or a wildcard such as ``/**``).  A name from the
    node's table or rclpy's own parameters is accepted; so is a name of a sibling node's
    table (or a :data:`gmss_ros.nodes.params.FILE_ONLY` key) when it comes from a
    wildcard section only, since one ``/**`` section serves all three nodes.  Anything
    else is an error naming the parameter and the closest valid name.

    Parameters
    ----------
    node : rclpy.node.Node
    info : NodeInfo
        The node's table.
    argv : sequence of str, optional
        The process command line (default: the one :func:`run_node` was given; unknown for
        in-process nodes, where a sibling's name is accepted wherever it comes from).
    """
    own = set(info.names()) | set(RCLPY_PARAMETERS) | set(getattr(node, "_parameters", {}))
    overrides = list(getattr(node, "_parameter_overrides", {}))
    unknown = [n for n in overrides if n not in own]
    if not unknown:
        return
    argv = launch.PROCESS_ARGV if argv is None else argv
    package = known_names()
    if argv is None:
        shared, direct = set(package), set()
    else:
        shared, direct = override_names(argv)
    bad = [n for n in unknown if not (n in package and n in shared and n not in direct)]
    if not bad:
        return
    choices = sorted(own)
    parts = []
    for n in bad:
        if n in package:
            owners = [k for k, v in NODES.items() if n in v.names()] or ["a shared params file section"]
            parts.append(f"{n!r} (a parameter of {', '.join(owners)}; set it in a '/**' section or for that node)")
            continue
        close = difflib.get_close_matches(n, choices, n=1, cutoff=0.6)
        parts.append(f"{n!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    what = "parameter" if len(bad) == 1 else "parameters"
    raise NodeConfigError(f"unknown {what} {', '.join(parts)}: {node.get_name()} does not declare "
                          f"{'it' if len(bad) == 1 else 'them'} (see {info.name} --help)")


# --------------------------------------------------------------------------- publishing


def all_acked(publishers: Sequence[Any]) -> bool:
    """Non-blocking: have all matched reliable subscriptions acknowledged everything published?"""
    return all(p.wait_for_all_acked(_ZERO) for p in publishers)


def wait_all_acked(
    publishers: Sequence[Any], timeout: float, *, stop: threading.Event | None = None, max_poll: float = 0.02
) -> bool:
    """Wait until :func:`all_acked` or ``timeout`` (s) elapses, polling so that the GIL is released.

    ``Publisher.wait_for_all_acked(timeout)`` blocks *holding the GIL*, which
    starves every other Python thread of the process (e.g. an executor that
    must take the very samples being waited for); this helper sleeps between
    non-blocking checks instead.
    """
    deadline = time.monotonic() + timeout
    poll = 0.0005
    while not all_acked(publishers):
        now = time.monotonic()
        if now >= deadline or (stop is not None and stop.is_set()):
            return False
        time.sleep(min(poll, deadline - now))
        poll = min(2 * poll, max_poll)
    return True


class AckWindow:
    """Bounded in-flight window for RELIABLE + KEEP_ALL publishers.

    Before each publish call :meth:`admit`; after it, :meth:`sent`.  While fewer
    than ``max_blocks`` messages / ``max_bytes`` bytes were published since all
    subscriptions were last seen to have acknowledged everything, :meth:`admit`
    returns at once; beyond that it waits (sleeping, GIL released) until they
    all acknowledged.  The window stays below the DDS writer's KEEP_ALL
    resource limit (5000 samples with Fast DDS defaults), so ``publish`` never
    blocks inside Fast DDS (which would hold the GIL for ``max_blocking_time``
    and starve in-process subscribers), and a subscriber that stops taking
    messages throttles the publisher instead of losing data.  Across processes
    the acknowledgement of the last messages of a window may wait for the next
    periodic DDS heartbeat (up to ~3 s with Fast DDS defaults), which is why the
    window is large: it is reached rarely, and every 64 messages a non-blocking
    check resets it when everything is already acknowledged.

    Parameters
    ----------
    publishers : sequence of rclpy Publisher
        Publishers sharing the window (e.g. ``/lv/modal_force`` and ``/lv/force``).
    max_blocks : int
        Messages in flight before waiting (keep below 5000, the Fast DDS limit).
    max_bytes : int
        Payload bytes in flight before waiting (bounds the writer's memory).
    """

    def __init__(self, publishers: Sequence[Any], *, max_blocks: int = 4096, max_bytes: int = 256 << 20) -> None:
        self.publishers = [p for p in publishers if p is not None]
        self.max_blocks = int(max_blocks)
        self.max_bytes = int(max_bytes)
        self.blocks = 0
        self.bytes = 0
        self.waits = 0
        self.wait_time = 0.0

    def sent(self, nbytes: int = 0) -> None:
        """Account for one published message of ``nbytes`` payload bytes."""
        self.blocks += 1
        self.bytes += int(nbytes)

    def admit(
        self,
        stop: threading.Event | None = None,
        *,
        on_stall: Callable[[float], None] | None = None,
        stall_after: float = 5.0,
    ) -> bool:
        """Wait until another message may be published.

        Parameters
        ----------
        stop : threading.Event, optional
            Give up (return ``False``) when set.
        on_stall : callable, optional
            Called once with the waiting time when acknowledgements have been
            missing for ``stall_after`` s (e.g. to log a warning).
        stall_after : float
            Seconds before ``on_stall`` is called.

        Returns
        -------
        bool
            ``True`` when the message may be published.
        """
        if self.blocks < self.max_blocks and self.bytes < self.max_bytes:
            if self.blocks and self.blocks % 64 == 0 and all_acked(self.publishers):
                self.blocks = self.bytes = 0  # cheap opportunistic reset
            return True
        t0 = time.monotonic()
        self.waits += 1
        warned = False
        while not wait_all_acked(self.publishers, 0.1, stop=stop):
            if stop is not None and stop.is_set():
                return False
            waited = time.monotonic() - t0
            if on_stall is not None and not warned and waited >= stall_after:
                on_stall(waited)
                warned = True
        self.wait_time += time.monotonic() - t0
        self.blocks = self.bytes = 0
        return True

    def publish(self, messages: Sequence[tuple[Any, Any]], *, context: Context | None = None,
                stop: threading.Event | None = None, on_stall: Callable[[float], None] | None = None,
                on_retry: Callable[[int], None] | None = None) -> bool:
        """Publish one unit: wait for the window (:meth:`admit`), then each ``(publisher, message)`` in order;
        serialized messages (``bytes``) count in the window and are retried when the writer is full
        (:func:`publish_with_backpressure`), others are published once.  ``False`` if stopped first."""
        if not self.admit(stop, on_stall=on_stall):
            return False
        for pub, msg in messages:
            if not isinstance(msg, (bytes, bytearray)):
                pub.publish(msg)
                continue
            ok = publish_with_backpressure(pub, msg, context=context, stop=stop, on_retry=on_retry)
            self.sent(len(msg))
            if not ok:
                return False
        return True


def publish_with_backpressure(
    publisher,
    msg,
    *,
    context: Context | None = None,
    stop: threading.Event | None = None,
    retry_wait: float = 0.02,
    on_retry: Callable[[int], None] | None = None,
) -> bool:
    """Publish ``msg``; if the KEEP_ALL writer is full, sleep and retry the same message.

    Parameters
    ----------
    publisher : rclpy.publisher.Publisher
    msg : message
    context : rclpy.context.Context, optional
        If given and no longer ok, a publish error is re-raised instead of retried.
    stop : threading.Event, optional
        Abort (return ``False``) when set while retrying.
    retry_wait : float
        Seconds to sleep (GIL released) between attempts.
    on_retry : callable, optional
        Called with the attempt number after each failed attempt (e.g. to log).

    Returns
    -------
    bool
        ``True`` once published, ``False`` if stopped first.

    Notes
    -----
    With RELIABLE + KEEP_ALL, Fast DDS blocks ``write`` for the reliability
    ``max_blocking_time`` when the writer history is full (a matched reader has
    not acknowledged older samples) and then fails without storing the sample, so
    retrying the *same* message cannot duplicate it.  Use :class:`AckWindow` to
    stay clear of that limit in the first place.
    """
    attempt = 0
    while True:
        try:
            publisher.publish(msg)
            return True
        except RCLError:
            if stop is not None and stop.is_set():
                return False
            if context is not None and not context.ok():
                raise
            attempt += 1
            if on_retry is not None:
                on_retry(attempt)
            if stop is not None:
                if stop.wait(retry_wait):
                    return False
            else:
                time.sleep(retry_wait)


# --------------------------------------------------------------------------- taking messages


def with_message_info(callback: Callable[[Any, Any], None]) -> Callable[..., None]:
    """Wrap a ``callback(msg, info)`` subscription callback so that every executor can call it.

    rclpy passes the message info when the callback takes two arguments; the
    SingleThreadedExecutor calls ``callback(msg, info)``, the EventsExecutor of rclpy 7.1
    ``callback((msg, info))``.  The wrapper accepts both and advertises two parameters.
    """

    def wrapper(*args: Any) -> None:
        msg, info = args if len(args) == 2 else args[0]
        callback(msg, info)

    P = inspect.Parameter
    wrapper.__signature__ = inspect.Signature([P("msg", P.POSITIONAL_ONLY), P("info", P.POSITIONAL_ONLY)])
    wrapper.__wrapped_callback__ = callback
    return wrapper


#: Most messages :func:`take_queued` takes in one call.
DRAIN_LIMIT = 16


def take_queued(subscription, limit: int = DRAIN_LIMIT) -> list[tuple[Any, Any]]:
    """Take the messages already waiting for ``subscription`` (non-blocking), as ``(msg, info)`` pairs.

    A callback that falls behind (e.g. at ``rate 0``) calls this to process the blocks
    queued behind the one it was given in one batch: the numerics then run once per batch
    instead of once per block.  Messages taken here are not delivered to the callback
    again; the executor finds nothing to take for them.  Uses the subscription handle's
    ``take_message``, exactly as rclpy's executors do.
    """
    out: list[tuple[Any, Any]] = []
    try:
        with subscription.handle:
            for _ in range(int(limit)):
                item = subscription.handle.take_message(subscription.msg_type, subscription.raw)
                if item is None:
                    break
                out.append(item)
    except InvalidHandle:  # destroyed meanwhile (shutting down)
        pass
    return out
