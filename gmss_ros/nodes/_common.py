"""Helpers shared by the gmss_ros nodes (player, coupling, bounds).

QoS profiles
------------
Block topics (``/lv/*``, ``/sc/*``) carry every sample exactly once, so both ends
are RELIABLE + VOLATILE + KEEP_ALL (:func:`block_publisher_qos`,
:func:`block_subscription_qos`):

- the publisher never overwrites an unacknowledged block (KEEP_ALL) and keeps a
  bounded number of unacknowledged blocks in flight (:class:`AckWindow`), so a
  subscriber that does not keep up throttles the producer instead of losing
  data; should the DDS writer's KEEP_ALL limit still be hit, ``publish`` times
  out without storing the block and :func:`publish_with_backpressure` retries it;
- the subscription never overwrites a block its callback has not taken yet
  (a KEEP_LAST(d) subscription would lose blocks whenever its callback falls more
  than ``d`` blocks behind: DDS acknowledges *receipt*, not processing).

GIL caveat (measured with rclpy 7.1.6): ``Publisher.wait_for_all_acked(timeout)``
and a ``publish`` blocked on a full KEEP_ALL writer hold the GIL, starving every
other Python thread of the process (an in-process subscriber's executor stops
taking messages); use :func:`wait_all_acked` / :class:`AckWindow`, which only
make non-blocking checks and sleep in between.

Status/metadata topics are latched: RELIABLE + TRANSIENT_LOCAL + KEEP_LAST(1)
(:func:`latched_qos`), so a late subscriber gets the last value.

Parameters
----------
:func:`declare_parameters` declares a node's whole table (:mod:`gmss_ros.nodes._params`)
with full ``ParameterDescriptor`` s (description, range, read_only) and rejects an
override the node does not declare (:func:`check_overrides`);
:func:`declare_parameter` / :func:`declare_string_array` declare one parameter.

Process lifetime
----------------
:func:`run_node` is the ``main()`` body of every node (called by
:func:`gmss_ros.nodes._startup.launch`, which installs the SIGINT/SIGTERM handlers
and answers ``--help`` before rclpy is imported): it checks the ``--params-file``
files and ``-p`` rules (one line and exit code 2 instead of rcl's ``RCLError``),
creates a private ``rclpy.Context``, spins until the node reports it is done or a
signal arrives (a signal during start-up: exit 0 once the current step is done), then
destroys the node and shuts the context down.  Construction errors caused by bad
input (``ValueError``, ``OSError``, invalid or unknown parameter overrides) are logged
as one ``ERROR`` line and give exit code 2.
"""
from __future__ import annotations

import difflib
import gc
import inspect
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.exceptions import InvalidHandle, ParameterException, ParameterUninitializedException
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from gmss_ros.nodes._startup import NodeConfigError, NodeInfo, ParamSpec, ShutdownRequest, check_ros_args, override_names

__all__ = [
    "EXIT_OK",
    "EXIT_FAILURE",
    "EXIT_BAD_INPUT",
    "NodeConfigError",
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
    "ShutdownRequest",
    "run_node",
    "keep_heap",
    "fastdds_profile",
    "use_fastdds_profile",
    "trace",
]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2

_ZERO = Duration(seconds=0)

#: rclpy's exception type for failed rcl calls (e.g. ``publish`` timing out on a full KEEP_ALL writer).
RCLError = _rclpy.RCLError


# --------------------------------------------------------------------------- QoS


def block_publisher_qos() -> QoSProfile:
    """RELIABLE, VOLATILE, KEEP_ALL: the profile for publishing sample blocks."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        depth=0,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def block_subscription_qos() -> QoSProfile:
    """RELIABLE, VOLATILE, KEEP_ALL: subscribe to sample blocks without ever losing one."""
    return block_publisher_qos()


def latched_qos(depth: int = 1) -> QoSProfile:
    """RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(depth): late subscribers get the last ``depth`` messages."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def clock_qos() -> QoSProfile:
    """RELIABLE, VOLATILE, KEEP_LAST(1) for ``/clock`` (matches reliable and best-effort time sources)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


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


#: The command line of the node process (set by :func:`run_node`): tells a ``/**`` file section (shared by the
#: package's nodes) from ``-p`` rules and sections naming this node; ``None`` for nodes created in-process.
_PROCESS_ARGV: list[str] | None = None


def declare_parameters(node: Node, info: NodeInfo) -> dict[str, Any]:
    """Declare every parameter of a node's table, reject unknown overrides, return ``{name: value}``.

    Parameters
    ----------
    node : rclpy.node.Node
    info : gmss_ros.nodes._startup.NodeInfo
        The node's table (:mod:`gmss_ros.nodes._params`).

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
            values[p.name] = declare_string_array(node, p.name, p.description, read_only=p.read_only,
                                                  constraints=p.constraints, default=p.default or ())
        else:
            default = p.default() if callable(p.default) else p.default
            values[p.name] = declare_parameter(
                node, p.name, default, p.description, read_only=p.read_only, min_value=p.min_value,
                max_value=p.max_value, step=p.step, constraints=p.constraints)
    return values


def check_overrides(node: Node, info: NodeInfo, argv: Sequence[str] | None = None) -> None:
    """Raise :class:`NodeConfigError` if an override names a parameter ``node`` does not declare.

    Overrides are what rclpy matched to this node (``-p`` rules, ``parameter_overrides``,
    file sections naming the node or a wildcard such as ``/**``).  A name from the
    node's table or rclpy's own parameters is accepted; so is a name of a sibling node's
    table (or a :data:`gmss_ros.nodes._params.FILE_ONLY` key) when it comes from a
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
    from gmss_ros.nodes._params import RCLPY_PARAMETERS, known_names

    own = set(info.names()) | set(RCLPY_PARAMETERS) | set(getattr(node, "_parameters", {}))
    overrides = list(getattr(node, "_parameter_overrides", {}))
    unknown = [n for n in overrides if n not in own]
    if not unknown:
        return
    argv = _PROCESS_ARGV if argv is None else argv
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
            from gmss_ros.nodes._params import NODES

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


# --------------------------------------------------------------------------- process lifetime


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


def make_executor(context: Context, name: str = ""):
    """The executor of a node process: rclpy's EventsExecutor unless ``GMSS_EXECUTOR=single``.

    ``GMSS_EXECUTOR_<NAME>`` (e.g. ``GMSS_EXECUTOR_PLAYER``) overrides it for one node.

    The EventsExecutor (``rclpy.experimental``, C++ event queue) costs about 50-70 µs per
    received block against 170-200 µs for the SingleThreadedExecutor (measured on the
    2-core test machine).  Either runs the same callbacks; nodes tested in-process with a
    SingleThreadedExecutor behave the same.
    """
    choice = os.environ.get(f"GMSS_EXECUTOR_{name.upper()}", os.environ.get("GMSS_EXECUTOR", "events"))
    if choice.lower() != "single":
        try:
            from rclpy.experimental.events_executor import EventsExecutor
        except ImportError:  # older rclpy: fall back
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def _start_profile():
    """Developer aid: with ``GMSS_PROFILE_DIR`` set, profile the spin loop (cProfile)."""
    if not os.environ.get("GMSS_PROFILE_DIR"):
        return None
    import cProfile

    prof = cProfile.Profile()
    prof.enable()
    return prof


def _stop_profile(prof, name: str) -> None:
    if prof is None:
        return
    prof.disable()
    out = Path(os.environ["GMSS_PROFILE_DIR"])
    out.mkdir(parents=True, exist_ok=True)
    prof.dump_stats(str(out / f"{name}.prof"))


#: GIL switch interval of node processes, s (``GMSS_SWITCH_INTERVAL`` overrides)
SWITCH_INTERVAL = 0.001

#: glibc mallopt parameters (malloc.h): block arrays come from the heap and stay there
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3


_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"


def fastdds_profile(environ: dict | None = None) -> Path | None:
    """The gmss_ros Fast DDS profile a node process should load, or ``None`` to leave DDS as configured.

    * ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: ``gmss_ros/data/fastdds_localhost.xml``
      (rmw_fastrtps adds its loopback transports itself);
    * any other range: ``None`` (Fast DDS defaults), unless ``GMSS_FASTDDS_PROFILE=network``
      opts in to ``fastdds_network.xml`` (shared memory + UDPv4, like Fast DDS's built-in
      transports; not exercised by the tests, which may not use multicast discovery);
    * ``None`` whatever the range when ``FASTRTPS_DEFAULT_PROFILES_FILE`` is already set,
      another RMW than Fast DDS is selected, or ``GMSS_FASTDDS_PROFILE=0``.

    Both profiles only enlarge the shared-memory segment (512 kB -> 8 MB): see the
    comment in the XML files.
    """
    env = os.environ if environ is None else environ
    choice = env.get("GMSS_FASTDDS_PROFILE", "auto").strip().lower()
    if env.get(_PROFILE_ENV) or choice == "0":
        return None
    if env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") not in ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp"):
        return None
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() == "LOCALHOST":
        name = "fastdds_localhost.xml"
    elif choice == "network":
        name = "fastdds_network.xml"
    else:
        return None
    path = Path(__file__).resolve().parents[1] / "data" / name
    return path if path.is_file() else None


def use_fastdds_profile() -> Path | None:
    """Point this process's Fast DDS at :func:`fastdds_profile` (before ``rclpy.init``); return it."""
    path = fastdds_profile()
    if path is not None:
        os.environ[_PROFILE_ENV] = str(path)
    return path


def _switch_interval(logger=None) -> float:
    """``GMSS_SWITCH_INTERVAL`` (s, > 0) if set and valid, else :data:`SWITCH_INTERVAL` (a bad value is logged)."""
    text = os.environ.get("GMSS_SWITCH_INTERVAL")
    if text is None:
        return SWITCH_INTERVAL
    try:
        value = float(text)
        if not (0.0 < value <= 1.0):
            raise ValueError
    except ValueError:
        if logger is not None:
            logger.warning(f"GMSS_SWITCH_INTERVAL={text!r} is not a number of seconds in (0, 1]; using "
                           f"{SWITCH_INTERVAL:g} s")
        return SWITCH_INTERVAL
    return value


def keep_heap(mmap_threshold: int = 32 << 20, trim_threshold: int = 256 << 20) -> bool:
    """Keep freed block-sized arrays in the process heap instead of returning them to the kernel.

    numpy allocates each block's arrays afresh (hundreds of kB to a few MB).  With
    glibc's defaults those come from ``mmap`` or from a heap top that is trimmed after
    use, so every block first-touches new pages: ~14 000 page faults per 4-s event in
    the coupling node, measured with ``perf stat``.  Raising the mmap and trim
    thresholds makes the allocator reuse the same memory (faults down ~5x).  The
    process then keeps its peak heap.  This is a no-op (returns ``False``) off glibc or
    when ``GMSS_KEEP_HEAP=0``.
    """
    if os.environ.get("GMSS_KEEP_HEAP", "1") == "0" or not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    ok = mallopt(_M_MMAP_THRESHOLD, int(mmap_threshold)) == 1
    ok &= mallopt(_M_TRIM_THRESHOLD, int(trim_threshold)) == 1
    ok &= mallopt(_M_TOP_PAD, 16 << 20) == 1
    return bool(ok)


def run_node(
    factory: Callable[[Context], Node],
    *,
    name: str,
    args: Sequence[str] | None = None,
    done: Callable[[Node], bool] | None = None,
    finish: Callable[[Node, threading.Event], int] | None = None,
    spin_period: float = 0.1,
    shutdown: ShutdownRequest | None = None,
) -> int:
    """Run a node as a process: init, spin, clean shutdown; return the exit code.

    Parameters
    ----------
    factory : callable
        ``factory(context) -> Node``; raise ``ValueError``/``OSError`` (or let
        rclpy raise a ``ParameterException``) for bad input.
    name : str
        Logger name used for the start-up error line.
    args : sequence of str, optional
        Command line (default ``sys.argv``), ``--ros-args`` are parsed by rcl.
    done : callable, optional
        ``done(node) -> bool``; spinning stops when it returns true (e.g. the
        player reached the end of its bag).  Default: spin until a signal.
    finish : callable, optional
        ``finish(node, shutdown_event) -> int`` called after spinning ends
        normally (not for a signal), returns the exit code (default 0); it should
        return early when ``shutdown_event`` gets set (SIGINT/SIGTERM).
    spin_period : float
        ``spin_once`` timeout in s; bounds the latency of reacting to a signal.
    shutdown : ShutdownRequest, optional
        Handlers already installed by the caller (:func:`gmss_ros.nodes._startup.launch`
        installs them before the node's modules are imported); default: installed here.

    Returns
    -------
    int
        0 on success or after SIGINT/SIGTERM (also one arriving during start-up), 2 on bad
        input (a bad ``--params-file`` or ``-p`` rule: one line on stderr), 1 on an
        unexpected error.
    """
    global _PROCESS_ARGV
    own_handlers = shutdown is None
    if shutdown is None:
        shutdown = ShutdownRequest().install()
    try:
        argv = list(sys.argv if args is None else args)
        problem = check_ros_args(argv)
        if problem is not None:
            print(f"{name}: {problem}", file=sys.stderr, flush=True)
            return EXIT_BAD_INPUT
        _PROCESS_ARGV = argv
        return _run_node(factory, name, argv, done, finish, spin_period, shutdown)
    finally:
        _PROCESS_ARGV = None
        if own_handlers:
            shutdown.restore()


def _stopped_early(shutdown: ShutdownRequest, logger) -> bool:
    """True (and logged) if a signal arrived during start-up."""
    if shutdown.event.is_set():
        logger.info(f"{shutdown.name} received, shutting down (during start-up)")
        return True
    return False


def _run_node(factory, name, argv, done, finish, spin_period, shutdown) -> int:
    """:func:`run_node` once the handlers are in place and the command line was checked."""
    logger = rclpy.logging.get_logger(name)
    keep_heap()
    # the bounds node's worker and executor threads and the player's playback thread hand the GIL over 5x more
    # often than CPython's 5 ms default: a thread back from a GIL-free kernel or DDS call waits less (measured
    # +15-20 % pipeline throughput at rate 0)
    sys.setswitchinterval(_switch_interval(logger))
    use_fastdds_profile()  # before rclpy.init: Fast DDS reads it when the participant is created
    if _stopped_early(shutdown, logger):
        return EXIT_OK
    context = Context()
    code = EXIT_OK
    try:
        rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:  # what check_ros_args does not foresee: one line, no traceback
        print(f"{name}: cannot initialise ROS: {str(exc).splitlines()[0]}", file=sys.stderr, flush=True)
        return EXIT_BAD_INPUT
    node = None
    executor = None
    try:
        if _stopped_early(shutdown, logger):
            return EXIT_OK
        try:
            node = factory(context)
        except (ValueError, OSError, ParameterException) as exc:
            logger.error(f"{exc}")
            return EXIT_BAD_INPUT
        if _stopped_early(shutdown, logger):
            return EXIT_OK
        executor = make_executor(context, name)
        executor.add_node(node)
        # everything allocated at start-up (modules, models, compiled kernels) is permanent: keep it out of
        # the cyclic garbage collector's full collections, which otherwise stall the stream for tens of ms
        gc.collect()
        gc.freeze()
        gc.set_threshold(50_000, 20, 20)  # the stream allocates few reference cycles: collect rarely
        profile = _start_profile()
        while not shutdown.event.is_set() and context.ok():
            if done is not None and done(node):
                break
            executor.spin_once(timeout_sec=spin_period)
        _stop_profile(profile, name)
        _dump_trace(name)
        if not shutdown.event.is_set() and finish is not None:
            code = finish(node, shutdown.event)
        elif shutdown.event.is_set():
            logger.info(f"{shutdown.name} received, shutting down")
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        context.try_shutdown()
    return code


_TRACE: list | None = [] if os.environ.get("GMSS_TRACE") else None


def trace(what: str, *args: Any) -> None:
    """Developer aid: with ``GMSS_TRACE=<dir>``, record (CLOCK_MONOTONIC, thread, thread CPU, what) for a timeline.

    ``what % args`` is formatted only when tracing is on (the call sits on per-block paths).
    """
    if _TRACE is not None:
        _TRACE.append((time.monotonic(), threading.get_ident(), time.thread_time(), what % args if args else what))


def _dump_trace(name: str) -> None:
    if not _TRACE:
        return
    out = Path(os.environ["GMSS_TRACE"])
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"{name}.{os.getpid()}.trace", "w") as fh:
        for t, tid, cpu, what in _TRACE:
            fh.write(f"{t:.6f} {tid} {cpu:.6f} {what}\n")
