"""The package's nodes as processes in a test: start them with a params file, play a bag, read the summary.

:class:`GmssPipeline` starts ``coupling`` and ``bounds`` (and players) as child processes on the
test's :class:`~gmss_ros.testing.RosEnv` domain (:class:`gmss_ros.process.NodeProcess`, the same
process handling as ``gmss stand``; each node's output in ``<log_dir>/<name>.log``), collects
``/gmss/summary``, ``/diagnostics`` and ``/player/status`` in the test's own context, and stops
every process cleanly (SIGINT, then SIGTERM/SIGKILL after a timeout).  Waits are on conditions
(log lines, what the nodes report on ``/diagnostics``), never fixed sleeps:

* :meth:`GmssPipeline.start_nodes` returns once both nodes logged their start-up line and the
  bounds node reports coupling's ``/sc/acceleration`` matched (``wait="matched"``; ``"log"``:
  the start-up lines only, as a user watching two terminals would);
* :meth:`GmssPipeline.play` starts a player paused, waits until both nodes report its topics
  matched and resumes it (``handshake=True``: no block can be published before every consumer
  listens), or starts it exactly as the README's recipe does (``handshake=False``);
* :meth:`GmssPipeline.final` waits for the bounds node's end-of-bag summary and returns it as a
  :class:`Summary` (``state``, ``rows``, ``worst_level``, ...).
"""
from __future__ import annotations

import enum
import os
import signal
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gmss_ros.process import NodeProcess
from gmss_ros.stand import END_STATES
from gmss_ros.testing._ros import Collector, RosEnv, inputs_matched

__all__ = ["Level", "OK", "WARN", "ERROR", "STALE", "END_STATES", "Summary", "GmssPipeline", "example_params",
           "example_bag"]


class Level(enum.IntEnum):
    """``diagnostic_msgs/DiagnosticStatus`` levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


OK, WARN, ERROR, STALE = Level.OK, Level.WARN, Level.ERROR, Level.STALE


def example_params() -> Path:
    """The shipped example's parameters file (``config/galileo.yaml``)."""
    from gmss_ros._paths import find_data

    p = find_data("config", "galileo.yaml", kind="file")
    if p is None:
        raise FileNotFoundError("config/galileo.yaml: not found in the source checkout or any share/gmss_ros")
    return p


def example_bag() -> Path:
    """The shipped example force bag (``bags/galileo_liftoff``)."""
    from gmss_ros._paths import shipped_bag

    p = shipped_bag()
    if p is None:
        raise FileNotFoundError("bags/galileo_liftoff: not found in the source checkout or any share/gmss_ros")
    return p


@dataclass(frozen=True)
class Summary:
    """One ``/gmss/summary`` message: the Table-1 rows the bounds node published.

    Attributes
    ----------
    rows : list of dict
        One dict per status (``label``, ``node``, ``dof``, ``transient_g``, ``bound_g``, ``ratio``,
        ``eq31_g``, ``eq32_g``, ``state``, ``reason``, ``force_samples``, ``response_samples``, ... as
        strings; ``level`` as int; ``name``, ``message``); :func:`gmss_ros.nodes.messages.summary_rows`.
    """

    rows: list[dict[str, Any]]

    @classmethod
    def from_message(cls, msg: Any) -> Summary:
        from gmss_ros.nodes.messages import summary_rows

        return cls(summary_rows(msg))

    @property
    def state(self) -> str:
        """``running``, ``final``, ``incomplete``, ``partial``, ``stalled``, ``no_data`` (``""``: no rows)."""
        return str(self.rows[0].get("state", "")) if self.rows else ""

    @property
    def reason(self) -> str:
        """Why the summary is not ``final`` (``""`` when it is)."""
        return str(self.rows[0].get("reason", "")) if self.rows else ""

    @property
    def levels(self) -> list[Level]:
        return [Level(int(r["level"])) for r in self.rows]

    @property
    def worst_level(self) -> Level:
        """The highest level of any row (``STALE`` for a summary without rows)."""
        return max(self.levels, default=Level.STALE)

    @property
    def labels(self) -> list[str]:
        return [r["label"] for r in self.rows]

    @property
    def force_samples(self) -> int:
        return int(self.rows[0]["force_samples"]) if self.rows else 0

    @property
    def response_samples(self) -> int:
        return int(self.rows[0]["response_samples"]) if self.rows else 0

    def row(self, label: str) -> dict[str, Any]:
        """The row of output DOF ``label`` (``KeyError`` naming the labels otherwise)."""
        for r in self.rows:
            if r["label"] == label:
                return r
        raise KeyError(f"no summary row {label!r} (rows: {', '.join(self.labels)})")

    def value(self, label: str, key: str) -> float:
        """A numeric field of a row, e.g. ``value("n1_d1", "bound_g")``."""
        return float(self.row(label)[key])

    def exceeded(self) -> list[str]:
        """Labels whose row is above OK."""
        return [r["label"] for r in self.rows if int(r["level"]) > Level.OK]

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.rows)

    def __len__(self) -> int:
        return len(self.rows)


def _p(params: Mapping[str, Any] | Sequence[str] | None) -> list[str]:
    """``{"rate": 0.0}`` / ``["rate:=0.0"]`` -> ``["-p", "rate:=0.0"]``."""
    if not params:
        return []
    if isinstance(params, Mapping):
        rules = [f"{k}:={_ros_value(v)}" for k, v in params.items()]
    else:
        rules = list(params)
    return [x for r in rules for x in ("-p", r)]


def _ros_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(f"'{x}'" if isinstance(x, str) else _ros_value(x) for x in v) + "]"
    return str(v)


class GmssPipeline:
    """coupling, bounds and players as processes on ``env``'s domain, with the test's subscriptions.

    Parameters
    ----------
    env : RosEnv
        The test's context (the ``ros_env`` fixture).
    log_dir : path
        Directory of the node logs (``<name>.log``; created).
    params : path, optional
        ROS 2 parameters file of the nodes (naming the models); required by :meth:`start_nodes`.
    how : {"auto", "module", "script"}
        How the node executables are started (:func:`gmss_ros.stand.node_command`; ``auto``: the
        console scripts beside the interpreter, as ``pip install`` / colcon put them, else
        ``python -m gmss_ros.nodes <node>``).
    cwd : path, optional
        Working directory of the node processes.
    """

    def __init__(self, env: RosEnv, log_dir: str | os.PathLike, params: str | os.PathLike | None = None, *,
                 how: str = "auto", cwd: str | os.PathLike | None = None) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import String

        from gmss_ros.nodes import topics

        self.env = env
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.params = None if params is None else Path(params).resolve()
        self.how = how
        self.cwd = cwd
        self.processes: list[NodeProcess] = []
        self.exit_codes: dict[str, int] = {}
        self.summary: Collector = env.collector(topics.SUMMARY, DiagnosticArray, topics.qos(topics.SUMMARY))
        self.diagnostics: Collector = env.collector(topics.DIAGNOSTICS, DiagnosticArray, topics.DIAGNOSTICS_DEPTH)
        self.status: Collector = env.collector(topics.STATUS, String, topics.qos(topics.STATUS))
        self._mark = 0  # summaries before this index belong to an earlier playback

    # ------------------------------------------------------------------ processes
    def start(self, name: str, args: Sequence[str], node: str | None = None) -> NodeProcess:
        """Start node executable ``node`` (default: ``name`` up to the first ``_``) with ``--ros-args args``."""
        proc = NodeProcess(name, node or name.split("_")[0], list(args), self.env.subprocess_env(),
                           log_path=self._log_path(name), how=self.how, cwd=self.cwd)
        self.processes.append(proc)
        return proc

    def _log_path(self, name: str) -> Path:
        path = self.log_dir / f"{name}.log"
        i = 1
        while path.exists():
            i += 1
            path = self.log_dir / f"{name}.{i}.log"
        return path

    def __getitem__(self, name: str) -> NodeProcess:
        """The last process started under ``name``."""
        for p in reversed(self.processes):
            if p.name == name:
                return p
        raise KeyError(f"no process {name!r} (started: {', '.join(p.name for p in self.processes)})")

    def _params_args(self) -> list[str]:
        if self.params is None:
            raise ValueError("GmssPipeline(params=...): a parameters file naming the models is required")
        return ["--params-file", str(self.params)]

    def start_nodes(self, *, coupling: Mapping[str, Any] | Sequence[str] | None = None,
                    bounds: Mapping[str, Any] | Sequence[str] | None = None, wait: str | None = "matched",
                    timeout: float = 60.0) -> tuple[NodeProcess, NodeProcess]:
        """Start coupling and bounds with the params file (plus ``-p`` overrides per node).

        Parameters
        ----------
        coupling, bounds : mapping or list of ``"NAME:=VALUE"``, optional
            Extra parameters of each node.
        wait : {"matched", "log", None}
            ``matched``: return once both logged their start-up line and the bounds node reports
            coupling's ``/sc/acceleration`` matched on ``/diagnostics``; ``log``: the start-up lines
            only; ``None``: return at once.
        timeout : float
            s per wait; an ``AssertionError`` with the node logs on timeout (or when a node exits).
        """
        c = self.start("coupling", [*self._params_args(), *_p(coupling)])
        b = self.start("bounds", [*self._params_args(), *_p(bounds)])
        if wait is None:
            return c, b
        assert c.wait_log("coupled ", timeout), f"coupling did not start:\n{c.log()[-3000:]}"
        assert b.wait_log("GMSS bounds of ", timeout), f"bounds did not start:\n{b.log()[-3000:]}"
        if wait == "matched":
            ok = self.env.spin_until(lambda: self.reported("bounds: inputs", "response_publishers") >= 1
                                     or not (c.running and b.running), timeout)
            assert ok and c.running and b.running, (
                f"coupling and bounds not matched within {timeout:g} s:\n{self.logs()}")
        return c, b

    def play(self, bag: str | os.PathLike, rate: float = 0.0, *extra: str, name: str = "player",
             handshake: bool = True, timeout: float = 60.0, **params: Any) -> NodeProcess:
        """Start a player on ``bag``.

        Parameters
        ----------
        bag : path
        rate : float
            Playback speed (0 = as fast as the nodes take it).
        *extra : str
            More ``--ros-args`` (``"-p", "start_offset:=1.0"``).
        name : str
            Process name (log file ``<name>.log``).
        handshake : bool
            ``True``: start paused, wait until both nodes report the player's topics matched on
            ``/diagnostics``, then call ``/player/resume`` (every block and the end-of-bag marker reach
            both nodes however slow discovery is); ``False``: start it as the README's recipe does (the
            player's own default wait for subscribers).
        **params
            Player parameters (``duration=0.5``).
        """
        self._mark = len(self.summary.messages)
        n_diag = len(self.diagnostics.messages)  # what the nodes report about this player: from now on
        args = ["-p", f"bag:={Path(bag)}", "-p", f"rate:={float(rate)}"]
        if handshake:
            args += ["-p", "start_paused:=true", "-p", "wait_for_subscribers:=['/lv/modal_force:2']"]
        player = self.start(name, [*args, *_p(params), *extra], node="player")
        if handshake:
            from std_srvs.srv import Trigger

            from types import SimpleNamespace

            ok = self.env.spin_until(
                lambda: inputs_matched(SimpleNamespace(messages=self.diagnostics.messages[n_diag:]))
                or not player.running, timeout)
            assert ok and player.running, f"the player was not matched within {timeout:g} s:\n{self.logs()}"
            assert self.env.call(Trigger, "/player/resume", timeout=timeout).success, player.log()
        return player

    # ------------------------------------------------------------------ results
    def under_way(self, bag_time: float, timeout: float = 40.0) -> None:
        """Return once a player reports having published past ``bag_time`` (s of the bag)."""
        ok = self.env.spin_until(
            lambda: any((s.get("bag_time") or 0.0) >= bag_time for s in self.status.json()), timeout)
        assert ok, f"no player past {bag_time:g} s of the bag: {self.status.json()[-3:]}"

    def summaries(self) -> list[Summary]:
        """Every summary received since the last :meth:`play`."""
        return [Summary.from_message(m) for m in self.summary.messages[self._mark:]]

    def wait_summary(self, states: Sequence[str] = END_STATES, timeout: float = 60.0,
                     since: int | None = None) -> Summary | None:
        """The first summary in one of ``states`` (``None`` if none came within ``timeout`` s).

        ``since``: index of the first message of :attr:`summary` considered (default: the first after the
        last :meth:`play`; 0 = every summary received).
        """
        first = self._mark if since is None else since

        def found() -> Summary | None:
            for m in self.summary.messages[first:]:
                s = Summary.from_message(m)
                if s.rows and s.state in states:
                    return s
            return None

        self.env.spin_until(lambda: found() is not None, timeout)
        return found()

    def final(self, timeout: float = 120.0) -> Summary:
        """The bounds node's end-of-bag summary of the last playback (any end state: check ``.state``).

        Raises ``AssertionError`` with the node logs when none comes within ``timeout`` s.
        """
        s = self.wait_summary(END_STATES, timeout)
        assert s is not None, f"no end-of-bag summary within {timeout:g} s:\n{self.logs()}"
        return s

    def reported(self, status: str, key: str) -> int:
        """The latest integer ``key`` of ``status`` on ``/diagnostics`` (0 if not reported)."""
        for m in reversed(self.diagnostics.messages):
            for st in m.status:
                if st.name == status:
                    for kv in st.values:
                        if kv.key == key:
                            try:
                                return int(kv.value)
                            except ValueError:
                                return 0
        return 0

    def errors(self, name_part: str = "") -> list[str]:
        """Messages of every ERROR status on ``/diagnostics`` (optionally of statuses whose name has ``name_part``)."""
        out = []
        for m in self.diagnostics.messages:
            for st in m.status:
                level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
                if level >= Level.ERROR and name_part in st.name:
                    out.append(st.message)
        return out

    def logs(self, chars: int = 3000) -> str:
        """The end of every node's log (for assertion messages)."""
        return "\n".join(f"--- {p.name} ({'running' if p.running else f'exit {p.returncode}'}):\n{p.log()[-chars:]}"
                         for p in self.processes)

    # ------------------------------------------------------------------ teardown
    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0,
             signals: Mapping[str, int] | None = None) -> dict[str, int]:
        """Stop every process (last started first): ``sig`` (or ``signals[name]``), SIGTERM/SIGKILL after
        ``timeout`` s.  Returns (and keeps in :attr:`exit_codes`) ``{name: exit code}``."""
        codes = {p.name: p.stop((signals or {}).get(p.name, sig), timeout) for p in reversed(self.processes)}
        self.exit_codes.update(codes)
        return codes
