"""A node executable as a supervised child process: the one implementation of ``gmss demo``, ``gmss stand`` and the
pytest plugin (:mod:`gmss_ros.testing`).

:class:`NodeProcess` starts ``python -m gmss_ros.nodes <node> --ros-args ...`` (or the console script, or any
command) in its own session with ``PR_SET_PDEATHSIG=SIGTERM`` (it gets SIGTERM if its parent dies), its output in a
file or line by line to a callback, and stops it cleanly: SIGINT only once the node catches signals (``SigCgt`` has
SIGTERM: a signal during the interpreter's own start-up would end it with a traceback), then SIGTERM, then SIGKILL.
Standard library only.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

__all__ = ["NODE_NAMES", "KILL_AFTER", "NodeProcess", "node_command", "describe_exit"]

#: The node executables.
NODE_NAMES = ("coupling", "bounds", "player")
#: s between SIGTERM and SIGKILL in :meth:`NodeProcess.stop`.
KILL_AFTER = 5.0


def node_command(node: str, how: str = "module", python: str | None = None) -> list[str]:
    """The command that starts node executable ``node`` (``player``, ``coupling``, ``bounds``).

    Parameters
    ----------
    node : str
    how : {"module", "script", "auto"}
        ``module``: ``<python> -m gmss_ros.nodes <node>`` (the same installation as ``python``);
        ``script``: the console script next to ``python`` (what ``pip install`` / ``make venv``
        put on the venv's bin); ``auto``: the script when it exists, else the module.
    python : str, optional
        Interpreter (default ``sys.executable``).
    """
    if node not in NODE_NAMES:
        raise ValueError(f"node {node!r}: not one of {', '.join(NODE_NAMES)}")
    python = python or sys.executable
    script = Path(python).parent / node
    if how == "script" or (how == "auto" and script.exists()):
        return [str(script)]
    if how not in ("module", "auto"):
        raise ValueError(f"how={how!r}: expected 'module', 'script' or 'auto'")
    return [python, "-m", "gmss_ros.nodes", node]


def describe_exit(rc: int | None) -> str:
    """``exit code 2`` / ``killed by SIGKILL`` / ``still running``."""
    if rc is None:
        return "still running"
    if rc < 0:
        try:
            return f"killed by {signal.Signals(-rc).name}"
        except ValueError:
            return f"killed by signal {-rc}"
    return f"exit code {rc}"


def _parent_death_signal() -> None:  # runs in the child between fork and exec
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001 - best effort (not Linux)
        pass


class NodeProcess:
    """A node executable as a child process, stopped cleanly.

    Parameters
    ----------
    name : str
        Label (``coupling``, ``player_2``, ...): the log prefix and file name.
    node : str
        Executable: ``player``, ``coupling`` or ``bounds``.
    ros_args : sequence of str
        Arguments after ``--ros-args`` (``--params-file F``, ``-p NAME:=VALUE``, ...).
    env : dict
        Environment of the child.
    log_path : path, optional
        Write the child's stdout and stderr to this file (nothing fills up however much it
        logs); :meth:`log` reads it back.
    on_line : callable, optional
        Instead of a file: called with every output line (without the newline) from a reader
        thread; the lines are also kept for :meth:`log`.
    how : str
        See :func:`node_command`.
    cwd : path, optional
        Working directory of the child.
    new_session : bool
        Run the child in its own session (a terminal's Ctrl-C reaches only the parent).
    command : sequence of str, optional
        Run this command instead of node executable ``node`` (``ros_args`` unused), e.g. ``gmss live``.
    """

    def __init__(self, name: str, node: str, ros_args: Sequence[str], env: dict[str, str], *,
                 log_path: str | os.PathLike | None = None, on_line: Callable[[str], None] | None = None,
                 how: str = "module", cwd: str | os.PathLike | None = None, new_session: bool = True,
                 command: Sequence[str] | None = None) -> None:
        self.name = name
        self.node = node
        self.cmd = list(command) if command is not None else [*node_command(node, how), "--ros-args", *ros_args]
        self.log_path = Path(log_path) if log_path is not None else None
        self._lines: list[str] = []
        self._lock = threading.Lock()
        self._on_line = on_line
        self._file: TextIO | None = None
        self._reader: threading.Thread | None = None
        self.returncode: int | None = None
        self.stopped_by: str | None = None  # the signal that ended it in stop() (None: exited by itself)
        self.started = time.monotonic()
        linux = sys.platform.startswith("linux")
        kw: dict[str, Any] = dict(env=env, cwd=None if cwd is None else str(cwd), start_new_session=new_session,
                                  preexec_fn=_parent_death_signal if linux else None)
        if self.log_path is not None:
            self._file = open(self.log_path, "w+", encoding="utf-8", errors="replace")  # noqa: SIM115 - close()
            self.proc = subprocess.Popen(self.cmd, stdout=self._file, stderr=subprocess.STDOUT, **kw)
        else:
            self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, **kw)
            self._reader = threading.Thread(target=self._read, name=f"log-{name}", daemon=True)
            self._reader.start()
        self.pid = self.proc.pid

    # -- output
    def _read(self) -> None:
        assert self.proc.stdout is not None
        for raw in iter(self.proc.stdout.readline, b""):
            line = raw.decode("utf-8", errors="replace").rstrip("\r\n")
            with self._lock:
                self._lines.append(line)
            if self._on_line is not None:
                try:
                    self._on_line(line)
                except Exception:  # noqa: BLE001 - a broken stdout must not stop the draining
                    self._on_line = None
        self.proc.stdout.close()

    def log(self) -> str:
        """Everything the process printed so far."""
        if self.log_path is not None:
            if self._file is not None and not self._file.closed:
                self._file.flush()
            try:
                return self.log_path.read_text(encoding="utf-8", errors="replace")
            except OSError:
                return ""
        with self._lock:
            return "\n".join(self._lines) + ("\n" if self._lines else "")

    def tail(self, n: int = 10) -> list[str]:
        """The last ``n`` output lines."""
        if self._reader is not None and self.proc.poll() is not None:
            self._reader.join(2.0)  # the last lines of a process that died
        return self.log().splitlines()[-n:]

    def wait_log(self, text: str, timeout: float) -> bool:
        """Wait until ``text`` appears in the output (``False`` on timeout or when the process ended without it)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.log():
                return True
            if self.proc.poll() is not None:
                self.tail(1)
                return text in self.log()
            time.sleep(0.05)
        return False

    # -- state
    def poll(self) -> int | None:
        """Exit code, or ``None`` while running."""
        self.returncode = self.proc.poll()
        return self.returncode

    @property
    def running(self) -> bool:
        return self.poll() is None

    def wait(self, timeout: float | None = None) -> int | None:
        """Wait for the process to exit; its exit code, ``None`` on timeout."""
        try:
            self.returncode = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None
        return self.returncode

    def catches_signals(self) -> bool:
        """True once the node has installed its SIGINT/SIGTERM handlers (``SigCgt`` in ``/proc``: the
        interpreter itself never catches SIGTERM); always True where ``/proc`` is not available."""
        try:
            with open(f"/proc/{self.pid}/status") as fh:
                cgt = next(int(ln.split()[1], 16) for ln in fh if ln.startswith("SigCgt:"))
        except (OSError, StopIteration, ValueError):
            return not os.path.exists("/proc/self/status") or self.proc.poll() is not None
        return bool(cgt & (1 << (signal.SIGTERM - 1)))

    def wait_signal_handlers(self, timeout: float = 10.0) -> bool:
        """Wait until :meth:`catches_signals` (or the process exited).

        A signal that arrives while the interpreter itself is still starting (imports of ``site``, before
        any code of the package runs: ~50 ms, seconds on a loaded machine) ends the process with a
        ``KeyboardInterrupt`` traceback instead of a clean stop; :meth:`stop` waits for this first.
        """
        deadline = time.monotonic() + timeout
        while not self.catches_signals():
            if self.proc.poll() is not None:
                return True
            if time.monotonic() > deadline:
                return False
            time.sleep(0.005)
        return True

    def send(self, sig: int) -> None:
        """Send ``sig`` if the process still runs."""
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                pass

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Stop the process: ``sig``, then SIGTERM after ``timeout`` s, SIGKILL 5 s later; its exit code."""
        if self.proc.poll() is None and sig in (signal.SIGINT, signal.SIGTERM):
            self.wait_signal_handlers(timeout)
        if self.proc.poll() is None:
            stages = [(sig, timeout)] + ([(signal.SIGTERM, KILL_AFTER)] if sig != signal.SIGTERM else []) + \
                [(signal.SIGKILL, None)]
            for s, t in stages:
                self.send(s)
                if self.wait(t) is not None:
                    self.stopped_by = signal.Signals(s).name
                    break
        self.returncode = self.proc.wait()
        self.close()
        return self.returncode

    def close(self) -> None:
        """Close the log file (the process must have exited)."""
        if self._reader is not None:
            self._reader.join(2.0)
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
