"""Launching a node process: signals, ``--help``, the ``--ros-args`` checks, then the node (standard library only).

A node process handles signals, ``--help`` and bad ``--ros-args`` within a few ms of starting, before rclpy and
numpy are imported (PyYAML is imported when a ``--params-file`` is checked):

* :class:`ShutdownRequest` -- SIGINT/SIGTERM handlers that request a clean stop (exit 0, no traceback), installed
  whatever the inherited disposition;
* :func:`check_ros_args` -- every ``--params-file`` exists, parses as YAML and has the ROS 2 layout, every ``-p`` is
  ``NAME:=VALUE``: otherwise one line naming the file/argument (rcl would raise an ``RCLError`` traceback);
* :func:`launch` -- the ``main()`` of every node executable (console scripts ``player``/``coupling``/``bounds`` and
  ``python -m gmss_ros.nodes <node>``), which calls the node module's ``run(argv, shutdown)``;
* :func:`run_node` -- a node as a process: init, spin, clean shutdown, the exit code.
"""
from __future__ import annotations

import importlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from gmss_ros import exit_codes
from gmss_ros.nodes.params import NODES, NodeConfigError, format_help
from gmss_ros.nodes.runtime import dump_trace, freeze_startup_objects, limit_blas_threads, make_executor, prepare_process

__all__ = [
    "EXIT_OK", "EXIT_FAILURE", "EXIT_BAD_INPUT", "PROCESS_ARGV", "NodeConfigError", "ShutdownRequest", "wants_help",
    "ros_arg_sections", "load_params_file", "parameter_names", "override_names", "check_ros_args", "launch",
    "run_node", "rcl_error",
    "player", "coupling", "bounds",
]

EXIT_OK = exit_codes.OK
EXIT_FAILURE = exit_codes.FAILURE
EXIT_BAD_INPUT = exit_codes.USAGE

#: The command line of the node process (set by :func:`run_node`): tells a ``/**`` file section (shared by the
#: package's nodes) from ``-p`` rules and sections naming this node; ``None`` for nodes created in-process.
PROCESS_ARGV: list[str] | None = None


def rcl_error() -> type:
    """rclpy's exception type for failed rcl calls (imports rclpy)."""
    from rclpy.impl.implementation_singleton import rclpy_implementation

    return rclpy_implementation.RCLError


# --------------------------------------------------------------------------- signals


class ShutdownRequest:
    """SIGINT/SIGTERM handlers that set an event instead of raising ``KeyboardInterrupt``.

    The first signal requests a clean stop; a second one restores the previous
    handlers (``SIG_DFL`` where the previous one was ``SIG_IGN``, so a stuck process
    can still be stopped) and re-delivers the signal.  The handlers are installed
    whatever the inherited disposition, including ``SIG_IGN``.  Use as a context
    manager or :meth:`install` / :meth:`restore`.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: Any) -> None:  # noqa: ARG002 - signal API
        if self.event.is_set():
            self.restore()
            signal.raise_signal(signum)
            return
        self.signum = signum
        self.event.set()

    def install(self) -> ShutdownRequest:
        """Install the handlers (main thread only; elsewhere a no-op)."""
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def restore(self) -> None:
        """Restore the handlers that were active before :meth:`install`."""
        for sig, prev in self._previous.items():
            signal.signal(sig, signal.SIG_DFL if prev in (None, signal.SIG_IGN) else prev)
        self._previous.clear()

    @property
    def name(self) -> str:
        """Name of the signal received (``"signal"`` if none)."""
        return signal.Signals(self.signum).name if self.signum else "signal"

    def __enter__(self) -> ShutdownRequest:
        return self.install()

    def __exit__(self, *exc: Any) -> None:
        self.restore()


# --------------------------------------------------------------------------- --help and --ros-args


def wants_help(argv: Sequence[str]) -> bool:
    """True if ``-h``/``--help`` appears before ``--ros-args`` (rcl owns everything after it)."""
    head = list(argv[1:])
    if "--ros-args" in head:
        head = head[: head.index("--ros-args")]
    return any(a in ("-h", "--help") for a in head)


def ros_arg_sections(argv: Sequence[str]) -> Iterator[list[str]]:
    """The argument lists of every ``--ros-args ... [--]`` section of a command line."""
    args = list(argv)
    i = 0
    while i < len(args):
        if args[i] == "--ros-args":
            j = i + 1
            while j < len(args) and args[j] not in ("--", "--ros-args"):
                j += 1
            yield args[i + 1 : j]
            i = j if j < len(args) and args[j] == "--ros-args" else j + 1
        else:
            i += 1


def _params_files(section: list[str]) -> Iterator[str]:
    for i, a in enumerate(section):
        if a == "--params-file" and i + 1 < len(section):
            yield section[i + 1]


def _param_rules(section: list[str]) -> Iterator[str]:
    for i, a in enumerate(section):
        if a in ("-p", "--param") and i + 1 < len(section):
            yield section[i + 1]


def parameter_names(prefix: str, mapping: dict) -> Iterator[str]:
    """The dotted parameter names of a ``ros__parameters`` mapping (nested mappings: ``a.b``), each after
    ``prefix``."""
    for k, v in mapping.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from parameter_names(f"{name}.", v)
        else:
            yield name


def load_params_file(path: str) -> dict:
    """Parse a ROS 2 parameters file (``{node: {"ros__parameters": {...}}}``); ``ValueError`` says what is wrong
    with it (without the file's name: the caller names it)."""
    if not os.path.exists(path):
        raise ValueError("file not found")
    if os.path.isdir(path):
        raise ValueError("is a directory, not a parameters file")
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot read it: {exc.strerror if isinstance(exc, OSError) else exc}") from None
    from gmss_ros.io.yaml_input import load_yaml  # the package's one YAML loader (duplicate keys refused)

    data = load_yaml(text)  # ValueError: the reason, without the file (the caller names it)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"expected a mapping of node names to 'ros__parameters', got a {type(data).__name__}")
    for node, body in data.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ValueError(f"section {node!r}: expected a mapping with a 'ros__parameters' key")
        if set(body) - {"ros__parameters"}:
            raise ValueError(f"section {node!r}: unexpected key(s) {sorted(set(body) - {'ros__parameters'})}")
        if not isinstance(body["ros__parameters"], dict):
            raise ValueError(f"section {node!r}: 'ros__parameters' must be a mapping of parameter names")
    return data


def check_ros_args(argv: Sequence[str]) -> str | None:
    """Check the ``--params-file`` files and ``-p`` rules of a command line before rcl parses them.

    Parameters
    ----------
    argv : sequence of str
        The full command line.

    Returns
    -------
    str or None
        ``None`` when everything is fine, else one line naming the file or rule and
        what is wrong (e.g. ``--params-file p.yaml: file not found``).
    """
    for section in ros_arg_sections(argv):
        for rule in _param_rules(section):
            name, sep, _ = rule.partition(":=")
            if not sep or not name:
                return f"-p {rule}: expected NAME:=VALUE"
        if section and section[-1] in ("-p", "--param", "--params-file"):
            return f"{section[-1]}: missing argument"
        for path in _params_files(section):
            try:
                load_params_file(path)
            except ValueError as exc:
                return f"--params-file {path}: {exc}"
    return None


def override_names(argv: Sequence[str]) -> tuple[set[str], set[str]]:
    """Parameter names a command line sets: ``(in wildcard file sections, elsewhere)``.

    A wildcard section (a node name with ``*``, typically ``/**``) is shared by every
    node of the process or launch; names there may belong to a sibling node.  ``-p``
    rules and sections naming one node are addressed to this node.  Files that do not
    parse are skipped (:func:`check_ros_args` reports them).
    """
    shared: set[str] = set()
    direct: set[str] = set()
    for section in ros_arg_sections(argv):
        for rule in _param_rules(section):
            direct.add(rule.partition(":=")[0])
        for path in _params_files(section):
            try:
                data = load_params_file(path)
            except ValueError:
                continue
            for node, body in data.items():
                target = shared if "*" in str(node) else direct
                target.update(parameter_names("", body["ros__parameters"]))
    return shared, direct


# --------------------------------------------------------------------------- entry points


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
        Handlers already installed by the caller (:func:`launch`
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

    rcl_err = rcl_error()
    logger = rclpy.logging.get_logger(name)
    if _stopped_early(shutdown, logger):
        return EXIT_OK
    context = Context()
    code = EXIT_OK
    try:
        rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    except rcl_err as exc:  # what check_ros_args does not foresee: one line, no traceback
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


def launch(node: str, args: Sequence[str] | None = None) -> int:
    """``main()`` of a node executable: signals, ``--help``, then the node.

    The SIGINT/SIGTERM handlers are installed first (an early signal ends the
    process with exit 0 and no traceback once the current start-up step is done);
    ``--help`` is answered without importing rclpy.

    Parameters
    ----------
    node : str
        ``player``, ``coupling`` or ``bounds``.
    args : sequence of str, optional
        Command line (default ``sys.argv``).

    Returns
    -------
    int
        The exit code (see :func:`run_node`).
    """
    shutdown = ShutdownRequest().install()
    try:
        argv = list(sys.argv if args is None else args)
        if wants_help(argv):
            print(format_help(NODES[node]))
            return 0
        limit_blas_threads()  # before numpy is imported with the node's modules
        module = importlib.import_module(f"gmss_ros.nodes.{node}")
        if shutdown.event.is_set():
            return 0
        return int(module.run(argv, shutdown))
    finally:
        shutdown.restore()


def _console(node: str) -> Callable[[], None]:
    def main() -> None:
        raise SystemExit(launch(node))

    main.__name__ = node
    main.__doc__ = f"Console script ``{node}``."
    return main


player = _console("player")
coupling = _console("coupling")
bounds = _console("bounds")
