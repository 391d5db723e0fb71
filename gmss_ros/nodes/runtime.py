"""Set-up and lifetime of a node process (player, coupling, bounds).

Importing this module needs the standard library only (rclpy is imported by the functions that use
it), so :func:`gmss_ros.nodes._startup.launch` calls :func:`limit_blas_threads` before numpy loads.

A node process (:func:`run_node`), measured choices (DEVELOPERS.md "Node runtime"):

* single-threaded BLAS (:func:`limit_blas_threads`, unless the environment sets it): the node
  matrices are small and the three nodes share the cores; a multi-threaded OpenBLAS GEMM on a
  loaded 2-core machine was measured 5-10x slower;
* glibc keeps freed block-sized arrays in the heap (:func:`keep_heap`): no first-touch page
  faults per block;
* GIL switch interval :data:`SWITCH_INTERVAL` (1 ms instead of 5 ms): the bounds node's worker
  and executor threads and the player's playback thread hand over sooner;
* in the ``LOCALHOST`` discovery range, the Fast DDS profile ``gmss_ros/data/fastdds_localhost.xml``
  (8-MB shared-memory segment instead of 512 kB, :func:`fastdds_profile`);
* rclpy's ``EventsExecutor`` (:func:`make_executor`);
* start-up objects frozen out of the cyclic GC (:func:`freeze_startup_objects`).

``GMSS_TRACE=<dir>`` (the bench hook, :func:`trace`) records trace points and writes
``<dir>/<node>.<pid>.trace`` at exit (``bench/trace_timeline.py``).
"""
from __future__ import annotations

import gc
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from gmss_ros._paths import package_data
from gmss_ros.nodes._startup import ShutdownRequest, check_ros_args

__all__ = [
    "EXIT_OK", "EXIT_FAILURE", "EXIT_BAD_INPUT", "RCLError", "SWITCH_INTERVAL", "BLAS_THREAD_VARIABLES",
    "limit_blas_threads", "keep_heap", "fastdds_profile", "use_fastdds_profile", "prepare_process",
    "make_executor", "freeze_startup_objects", "run_node", "trace", "dump_trace",
]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2

#: GIL switch interval of node processes, s (CPython's default: 5 ms)
SWITCH_INTERVAL = 0.001

#: Thread-count variables of the BLAS/OpenMP libraries numpy may load.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

#: glibc mallopt parameters (malloc.h): block arrays come from the heap and stay there
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3

_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"

#: The command line of the node process (set by :func:`run_node`): tells a ``/**`` file section (shared by the
#: package's nodes) from ``-p`` rules and sections naming this node; ``None`` for nodes created in-process.
PROCESS_ARGV: list[str] | None = None


def __getattr__(name: str) -> Any:
    if name == "RCLError":  # rclpy's exception type for failed rcl calls, imported on first use
        from rclpy.impl.implementation_singleton import rclpy_implementation

        return rclpy_implementation.RCLError
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def limit_blas_threads(environ: dict | None = None) -> None:
    """Single-threaded BLAS unless the environment says otherwise (call before numpy is imported)."""
    env = os.environ if environ is None else environ
    for var in BLAS_THREAD_VARIABLES:
        env.setdefault(var, "1")


def keep_heap(mmap_threshold: int = 32 << 20, trim_threshold: int = 256 << 20) -> bool:
    """Keep freed block-sized arrays in the process heap instead of returning them to the kernel.

    numpy allocates each block's arrays afresh (hundreds of kB to a few MB).  With
    glibc's defaults those come from ``mmap`` or from a heap top that is trimmed after
    use, so every block first-touches new pages: ~14 000 page faults per 4-s event in
    the coupling node, measured with ``perf stat``.  Raising the mmap and trim
    thresholds makes the allocator reuse the same memory.  The process then keeps its
    peak heap.  A no-op (returns ``False``) off glibc.
    """
    if not sys.platform.startswith("linux"):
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


def fastdds_profile(environ: dict | None = None) -> Path | None:
    """The gmss_ros Fast DDS profile a node process should load, or ``None`` to leave DDS as configured.

    ``gmss_ros/data/fastdds_localhost.xml`` in the ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` range
    (rmw_fastrtps adds its loopback transports itself); ``None`` in any other range, when
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` is already set, or when another RMW than Fast DDS is selected.
    The profile only enlarges the shared-memory segment (512 kB -> 8 MB): see the comment in the XML.
    """
    env = os.environ if environ is None else environ
    if env.get(_PROFILE_ENV):
        return None
    if env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") not in ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp"):
        return None
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() != "LOCALHOST":
        return None
    path = package_data("fastdds_localhost.xml")
    return path if path.is_file() else None


def use_fastdds_profile() -> Path | None:
    """Point this process's Fast DDS at :func:`fastdds_profile` (before ``rclpy.init``); return it."""
    path = fastdds_profile()
    if path is not None:
        os.environ[_PROFILE_ENV] = str(path)
    return path


def prepare_process() -> None:
    """Process-wide settings of a node process, before anything is allocated and before ``rclpy.init``."""
    limit_blas_threads()
    keep_heap()
    sys.setswitchinterval(SWITCH_INTERVAL)
    use_fastdds_profile()  # Fast DDS reads it when the participant is created


def make_executor(context, name: str = ""):
    """The executor of a node process: rclpy's EventsExecutor (``rclpy.experimental``).

    It costs about 50-70 µs per received block against 170-200 µs for the
    SingleThreadedExecutor (measured on the 2-core test machine), which is the fallback
    for an rclpy without it.  Either runs the same callbacks.  ``name`` is unused (kept for
    callers of the former per-node switch).
    """
    try:
        from rclpy.experimental.events_executor import EventsExecutor
    except ImportError:  # older rclpy: fall back
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def freeze_startup_objects() -> None:
    """Everything allocated at start-up (modules, models, compiled kernels) is permanent: keep it out of the
    cyclic garbage collector's full collections, which otherwise stall the stream for tens of ms."""
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 20, 20)  # the stream allocates few reference cycles: collect rarely


def run_node(
    factory: Callable[[Any], Any],
    *,
    name: str,
    args: Sequence[str] | None = None,
    done: Callable[[Any], bool] | None = None,
    finish: Callable[[Any, threading.Event], int] | None = None,
    spin_period: float = 0.1,
    shutdown: ShutdownRequest | None = None,
) -> int:
    """Run a node as a process: init, spin, clean shutdown; return the exit code.

    It checks the ``--params-file`` files and ``-p`` rules (one line and exit code 2 instead
    of rcl's ``RCLError``), prepares the process (:func:`prepare_process`), creates a private
    ``rclpy.Context``, spins until ``done`` or a signal (a signal during start-up: exit 0 once
    the current step is done), then destroys the node and shuts the context down.
    Construction errors caused by bad input (``ValueError``, ``OSError``, invalid or unknown
    parameter overrides) are logged as one ``ERROR`` line and give exit code 2.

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
    global PROCESS_ARGV
    own_handlers = shutdown is None
    if shutdown is None:
        shutdown = ShutdownRequest().install()
    try:
        argv = list(sys.argv if args is None else args)
        problem = check_ros_args(argv)
        if problem is not None:
            print(f"{name}: {problem}", file=sys.stderr, flush=True)
            return EXIT_BAD_INPUT
        PROCESS_ARGV = argv
        prepare_process()
        return _spin(factory, name, argv, done, finish, spin_period, shutdown)
    finally:
        PROCESS_ARGV = None
        if own_handlers:
            shutdown.restore()


def _stopped_early(shutdown: ShutdownRequest, logger) -> bool:
    """True (and logged) if a signal arrived during start-up."""
    if shutdown.event.is_set():
        logger.info(f"{shutdown.name} received, shutting down (during start-up)")
        return True
    return False


def _spin(factory, name, argv, done, finish, spin_period, shutdown) -> int:
    """:func:`run_node` once the handlers are in place, the command line checked and the process prepared."""
    import rclpy
    import rclpy.logging
    from rclpy.context import Context
    from rclpy.exceptions import ParameterException
    from rclpy.signals import SignalHandlerOptions

    rcl_error = __getattr__("RCLError")
    logger = rclpy.logging.get_logger(name)
    if _stopped_early(shutdown, logger):
        return EXIT_OK
    context = Context()
    code = EXIT_OK
    try:
        rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    except rcl_error as exc:  # what check_ros_args does not foresee: one line, no traceback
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
        executor = make_executor(context)
        executor.add_node(node)
        freeze_startup_objects()
        while not shutdown.event.is_set() and context.ok():
            if done is not None and done(node):
                break
            executor.spin_once(timeout_sec=spin_period)
        dump_trace(name)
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
    """Bench hook: with ``GMSS_TRACE=<dir>``, record (CLOCK_MONOTONIC, thread, thread CPU, what) for a timeline.

    ``what % args`` is formatted only when tracing is on (the call sits on per-block paths).
    """
    if _TRACE is not None:
        _TRACE.append((time.monotonic(), threading.get_ident(), time.thread_time(), what % args if args else what))


def dump_trace(name: str) -> None:
    """Write the recorded trace points to ``$GMSS_TRACE/<name>.<pid>.trace`` (nothing without ``GMSS_TRACE``)."""
    if not _TRACE:
        return
    out = Path(os.environ["GMSS_TRACE"])
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"{name}.{os.getpid()}.trace", "w") as fh:
        for t, tid, cpu, what in _TRACE:
            fh.write(f"{t:.6f} {tid} {cpu:.6f} {what}\n")
