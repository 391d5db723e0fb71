"""The process environment of a node process (player, coupling, bounds): standard library only.

Set before numpy is imported and before ``rclpy.init`` (:func:`prepare_process`, called by
:func:`gmss_ros.nodes.launch.run_node`): single-threaded BLAS (:func:`limit_blas_threads`, unless the environment
sets it), glibc keeping freed block-sized arrays in the heap (:func:`keep_heap`), a 1-ms GIL switch interval, and
in the ``LOCALHOST`` discovery range the Fast DDS profile ``gmss_ros/data/fastdds_localhost.xml``
(:func:`fastdds_profile`).  Then rclpy's ``EventsExecutor`` (:func:`make_executor`) and the start-up objects frozen
out of the cyclic GC (:func:`freeze_startup_objects`).  Why each choice, with the measurements: docs/design.md
"Node runtime".  ``GMSS_TRACE=<dir>`` (the bench hook, :func:`trace`) records trace points and writes
``<dir>/<node>.<pid>.trace`` at exit (``bench/trace_timeline.py``).  Imports nothing of :mod:`gmss_ros.nodes`.
"""
from __future__ import annotations

import gc
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any

from gmss_ros._paths import package_data

__all__ = [
    "SWITCH_INTERVAL", "BLAS_THREAD_VARIABLES", "limit_blas_threads", "keep_heap", "fastdds_profile",
    "use_fastdds_profile", "prepare_process", "make_executor", "freeze_startup_objects", "trace", "dump_trace",
]

#: GIL switch interval of node processes, s (CPython's default: 5 ms)
SWITCH_INTERVAL = 0.001

#: Thread-count variables of the BLAS/OpenMP libraries numpy may load.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

#: glibc mallopt parameters (malloc.h): block arrays come from the heap and stay there
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3

_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"


def limit_blas_threads(environ: dict | None = None) -> None:
    """Single-threaded BLAS unless the environment says otherwise (call before numpy is imported)."""
    env = os.environ if environ is None else environ
    for var in BLAS_THREAD_VARIABLES:
        env.setdefault(var, "1")


def keep_heap(mmap_threshold: int = 32 << 20, trim_threshold: int = 256 << 20) -> bool:
    """Keep freed block-sized arrays in the process heap instead of returning them to the kernel.

    numpy allocates each block's arrays afresh; with glibc's defaults those come from ``mmap`` or from a heap top
    that is trimmed after use, so every block first-touches new pages.  Raising the mmap and trim thresholds makes
    the allocator reuse the same memory; the process then keeps its peak heap.  A no-op (returns ``False``) off
    glibc.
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

    Less overhead per received block than the SingleThreadedExecutor, the fallback for an rclpy without it;
    either runs the same callbacks.  ``name`` is unused (kept for callers of the former per-node switch).
    """
    try:
        from rclpy.experimental.events_executor import EventsExecutor
    except ImportError:  # older rclpy: fall back
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def freeze_startup_objects() -> None:
    """Everything allocated at start-up (modules, models, compiled kernels) is permanent: keep it out of the
    cyclic garbage collector's full collections, which otherwise stall the stream."""
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 20, 20)  # the stream allocates few reference cycles: collect rarely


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
