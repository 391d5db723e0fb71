"""``gmss stand``: the stand start-up that a launch file would give, without the ``launch`` package.

What it does
------------
1. Checks the inputs before anything starts: the ``--params-file`` (exists, YAML, the ROS 2
   layout: :func:`gmss_ros.nodes.launch.check_ros_args`), every ``-p`` (``NAME:=VALUE`` with a
   name some node declares; routed to the nodes whose parameter table declares it, or to one
   node with ``node.NAME:=VALUE``), the models coupling and bounds will load (resolved and
   checked by :func:`gmss_ros.nodes.models.load_models`, the nodes' own loader, from the
   values :func:`node_parameters` gives each node) and, with ``--bag``, the bag (read with every
   CRC and the force-bag rule checked by :func:`gmss_ros.io.bag.read_force_bag`, the player's
   own reader).  Bad input: one line naming the file/argument, exit 2, no process started.
2. Starts ``coupling`` and ``bounds`` as child processes (``python -m gmss_ros.nodes <node>
   --ros-args --params-file <file> [-p ...] -p autostart:=false``, the interpreter running ``gmss``) and
   prints their output line by line, prefixed ``[coupling]`` / ``[bounds]``.  They are managed
   (lifecycle) nodes: through :class:`gmss_ros.supervisor.Supervisor` the stand configures both (in
   parallel), then activates both; a failed transition is one line with the node's reason
   (``gmss stand: error: bounds: configure failed: ...``), exit 2 for a failed configure.
3. Waits until the nodes report each other matched on ``/diagnostics`` (the bounds node's
   ``bounds: inputs`` status counts a publisher of ``/sc/acceleration``), then prints
   ``[stand] ready``.  With several bags (``bags``) or ``runs`` > 1 the bags are played in a row:
   after each end-of-bag summary (and the player's exit) both nodes are deactivated and activated
   again (models and integrator kept), each run's summary and verdict is printed, and with
   ``--once`` the exit code is the worst over the runs (:func:`gmss_ros.exit_codes.worst`).  With ``--bag`` it then starts the player paused
   (``start_paused:=true``, ``wait_for_subscribers:=['/lv/modal_force:2']``), waits until both
   nodes report the player's topics matched, and resumes it (``/player/resume``): no block and
   no end-of-bag marker is published before every consumer is listening.
4. Watches ``/gmss/summary`` and prints one line when it reaches an end state (``final``,
   ``incomplete``, ``partial``, ``stalled``, ``no_data``) with the worst level.  The player
   exiting 0 at the end of the bag is normal; coupling and bounds keep running (``--once``:
   stop everything then; the exit code is the summary's verdict,
   :func:`gmss_ros.exit_codes.summary_exit_code`: 0 only for ``final`` with every row OK,
   3 final with a WARN row, 4 final with an ERROR row, 5 not final; 1 when no end state came
   within the bounds node's ``final_timeout``/``stall_timeout`` + :data:`END_GRACE` s after
   the player finished, 130 after Ctrl-C).
5. Ctrl-C (SIGINT) or SIGTERM: SIGINT to every child, SIGTERM to those still running after
   ``--stop-timeout`` s, SIGKILL 5 s later; a second Ctrl-C goes straight to SIGKILL.  Exit 0
   when every child stopped cleanly (exit code 0), else 1.
6. A child that exits on its own (other than the player's exit 0 at the end of the bag) is
   reported with its exit code (or the signal that killed it) and its last log lines; the
   others are stopped and ``gmss stand`` exits 2 if the child rejected its input (exit code 2:
   bad parameters, models or bag), else 1.

The children run in their own sessions (a Ctrl-C in the terminal reaches only ``gmss stand``,
which stops each node once: a node's second SIGINT would kill it without clean-up) and get
SIGTERM if ``gmss stand`` itself dies (Linux ``PR_SET_PDEATHSIG``).  Environment: the
children inherit ours plus ``ROS_DOMAIN_ID`` (``--domain-id``, else the exported one, else 0,
ROS's default) and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (the exported one, else ``LOCALHOST``).

The children are :class:`gmss_ros.process.NodeProcess` (re-exported here), the one supervised child process of
``gmss stand``, ``gmss demo`` and the pytest plugin.
"""
from __future__ import annotations

import dataclasses
import difflib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from gmss_ros import exit_codes
from gmss_ros.process import KILL_AFTER, NODE_NAMES, NodeProcess, describe_exit, node_command

__all__ = [
    "NODE_NAMES",
    "END_STATES",
    "StandError",
    "StandUsageError",
    "NodeProcess",
    "node_command",
    "describe_exit",
    "route_parameters",
    "node_parameters",
    "StandOptions",
    "run_stand",
]

#: Summary states the bounds node publishes at the end of a bag (or of a stream that stopped).
END_STATES = ("final", "incomplete", "partial", "stalled", "no_data")
#: ``--once``: s beyond the bounds node's ``final_timeout``/``stall_timeout`` that the stand waits for the end-of-bag
#: summary after the player finished before giving up (exit 1).
END_GRACE = 30.0
_LEVELS = ("OK", "WARN", "ERROR", "STALE")


class StandError(RuntimeError):
    """A stand failure reported as one line (exit code 1)."""

    code = exit_codes.FAILURE


class StandUsageError(StandError):
    """Bad input reported as one line (exit code 2)."""

    code = exit_codes.USAGE


# --------------------------------------------------------------------------- options


@dataclass
class StandOptions:
    """What ``gmss stand`` starts (its command-line options; the defaults are the command's).

    Attributes
    ----------
    params_file : Path
        ROS 2 parameters file naming the models, given to every node.
    bag : Path, optional
        Also start the player on this force bag, once coupling and bounds are matched.
    rate : float
        Player speed (1 = real time, 0 = as fast as the nodes take it); with ``bag``.
    param_rules : sequence of str
        ``[NODE.]NAME:=VALUE`` parameters (:func:`route_parameters`).
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` of the nodes (default: the exported one, else 0).
    once : bool
        With ``bag``: stop after the end-of-bag summary; the exit code is its verdict.
    live : int, optional
        Also serve the pipeline to Foxglove (``gmss live``) on this port (0: any free port).
    live_host : str
        Address the live view binds.
    live_wait : float
        With ``live`` and ``bag``: wait up to this many s for a viewer before the player starts (0: play at once).
    ready_timeout : float
        Give up when the nodes are not matched after this many s.
    stop_timeout : float
        On Ctrl-C: s to wait after SIGINT before SIGTERM (then SIGKILL 5 s later).
    bags : sequence of Path
        More bags played after ``bag``, in a row, without restarting the nodes (:meth:`playlist`).
    runs : int
        Play ``bag`` and ``bags`` this many times in a row (between two runs the nodes are deactivated and
        activated again: models and integrator kept).
    """

    params_file: Path
    bag: Path | None = None
    rate: float = 1.0
    param_rules: Sequence[str] = ()
    domain_id: int | None = None
    once: bool = False
    live: int | None = None
    live_host: str = "127.0.0.1"
    live_wait: float = 30.0
    ready_timeout: float = 60.0
    stop_timeout: float = 10.0
    bags: Sequence[Path] = ()
    runs: int = 1
    #: Set by the stand: the bag holds ``/lv/force`` (a live view subscribes to it too).
    bag_has_force: bool = field(default=False, init=False)

    def playlist(self) -> list[Path]:
        """The bags played, in order: ``bag`` then ``bags``, the whole list ``runs`` times."""
        one = ([self.bag] if self.bag is not None else []) + list(self.bags)
        return one * max(1, int(self.runs))


def route_parameters(rules: Sequence[str]) -> dict[str, list[str]]:
    """``-p`` rules -> ``{node: [NAME:=VALUE, ...]}`` by the nodes' parameter tables.

    ``NAME:=VALUE`` goes to every node whose table declares ``NAME`` (rclpy's own, e.g.
    ``use_sim_time``, to every node); ``node.NAME:=VALUE`` to that node only.  Raises
    :class:`StandUsageError` naming the rule (and the closest valid name) otherwise.
    """
    from gmss_ros.nodes.params import NODES, RCLPY_PARAMETERS

    out: dict[str, list[str]] = {n: [] for n in NODE_NAMES}
    everything = sorted({p for info in NODES.values() for p in info.names()} | set(RCLPY_PARAMETERS))
    for rule in rules:
        name, sep, value = rule.partition(":=")
        if not sep or not name:
            raise StandUsageError(f"-p {rule}: expected [NODE.]NAME:=VALUE")
        node, dot, rest = name.partition(".")
        if dot and node in NODES:
            if rest not in NODES[node].names() and rest not in RCLPY_PARAMETERS:
                close = difflib.get_close_matches(rest, NODES[node].names(), 1)
                hint = f" (did you mean {node}.{close[0]}?)" if close else ""
                raise StandUsageError(f"-p {rule}: {node} declares no parameter {rest!r}{hint}")
            out[node].append(f"{rest}:={value}")
            continue
        targets = [n for n in NODE_NAMES if name in NODES[n].names()] or \
            (list(NODE_NAMES) if name in RCLPY_PARAMETERS else [])
        if not targets:
            close = difflib.get_close_matches(name, everything, 1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise StandUsageError(f"-p {rule}: no node of gmss_ros declares {name!r}{hint}")
        for n in targets:
            out[n].append(f"{name}:={value}")
    return out


def _domain_id(fixed: int | None, environ: dict[str, str]) -> tuple[int, str]:
    """The nodes' domain id (:func:`gmss_ros._domains.resolve_domain`: ``--domain-id``, else the exported one, else
    ROS's default 0) and where it came from."""
    from gmss_ros._domains import resolve_domain

    try:
        domain = resolve_domain(fixed, environ)
    except ValueError as exc:
        raise StandUsageError(str(exc)) from None
    return domain.domain_id, domain.source


def _section_applies(key: str, node: str) -> bool:
    """Whether a parameters-file section (``/**``, ``coupling``, ``/coupling``, ``/**/coupling``, ...) names
    node ``node`` (in the root namespace, as the stand starts it)."""
    import re

    pattern = str(key).lstrip("/")
    rx = "".join(".*" if part == "**" else "[^/]*" if part == "*" else re.escape(part)
                 for part in re.split(r"(\*\*|\*)", pattern))
    return re.fullmatch(rx, node) is not None


def node_parameters(params_file: Path, node: str, rules: Sequence[str] = ()) -> dict[str, Any]:
    """The parameter values node ``node`` gets from ``params_file`` (its sections in file order) and the ``-p``
    rules routed to it (:func:`route_parameters`), as the node's own parsing would give them.

    Only the names the file or the rules set; the node's table supplies the defaults.
    """
    import yaml

    from gmss_ros.nodes.launch import load_params_file, parameter_names

    out: dict[str, Any] = {}
    data = load_params_file(str(params_file))
    for key, body in data.items():
        if _section_applies(key, node):
            params = body["ros__parameters"]
            for name in parameter_names("", params):
                value: Any = params
                for part in name.split("."):
                    value = value[part]
                out[name] = value
    for rule in rules:
        name, _, text = rule.partition(":=")
        try:
            out[name] = yaml.safe_load(text)
        except yaml.YAMLError:
            out[name] = text
    return out


def _check_models(params_file: Path, routed: dict[str, list[str]]) -> None:
    """Load the models coupling and bounds will load (same resolution, same checks) before starting anything:
    a missing or invalid model is the one line of the report, naming the params file and the model file."""
    from gmss_ros.nodes.models import load_models

    keys = {}
    for node in ("coupling", "bounds"):
        prm = node_parameters(params_file, node, routed.get(node, ()))
        keys[node] = tuple(str(prm.get(k) or "") for k in ("spacecraft", "launch_vehicle", "model_dir"))
    same = keys["coupling"] == keys["bounds"]
    for node in ("coupling",) if same else ("coupling", "bounds"):
        sc, lv, model_dir = keys[node]
        dirs = ([Path(model_dir).expanduser()] if model_dir else []) + [params_file.parent]
        try:
            load_models(sc, lv, dirs)
        except ValueError as exc:  # NodeConfigError: names the parameter and the file
            who = "" if same else f"{node}: "
            raise StandUsageError(f"--params-file {params_file}: {who}{' '.join(str(exc).split())}") from None


def _check_bag(path: Path) -> bool:
    """Read the bag as the player will (one line, exit 2 on a fault); whether it has ``/lv/force``."""
    if not path.exists():
        raise StandUsageError(f"--bag {path}: not found")
    from gmss_ros.io.bag import read_force_bag

    try:
        bag = read_force_bag(path)  # the player's own reader: CRCs, layout and the force-bag rule
    except (ValueError, OSError, KeyError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise StandUsageError(msg if str(path) in msg else f"--bag {path}: {msg}") from None
    return bag.physical_force is not None


# --------------------------------------------------------------------------- the supervisor


class _Signals:
    """SIGINT/SIGTERM counter (first: stop cleanly; second: kill)."""

    def __init__(self) -> None:
        self.count = 0
        self.name = ""
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: Any) -> None:  # noqa: ARG002
        self.count += 1
        self.name = signal.Signals(signum).name

    def install(self) -> _Signals:
        for s in (signal.SIGINT, signal.SIGTERM):
            self._previous[s] = signal.signal(s, self._handler)
        return self

    def restore(self) -> None:
        for s, prev in self._previous.items():
            signal.signal(s, prev if prev is not None else signal.SIG_DFL)


class _Stand:
    def __init__(self, args: StandOptions, env: dict[str, str], routed: dict[str, list[str]],
                 signals: _Signals, out: TextIO) -> None:
        self.args = args
        self.env = env
        self.routed = routed
        self.signals = signals
        self.out = out
        self.children: list[NodeProcess] = []
        self._print_lock = threading.Lock()
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.summary_rows: list[dict] = []
        self._reported: set[int] = set()  # pids of children whose exit was reported
        self.reported_end: tuple | None = None
        self.end_worst = 2  # worst row level of the reported end state
        self.ready = False
        self.run_tag = ""  # "run k/N: " with several runs

    # -- output
    def say(self, text: str, *, err: bool = False) -> None:
        with self._print_lock:
            stream = sys.stderr if err else self.out
            try:
                print(text, file=stream, flush=True)
            except (BrokenPipeError, ValueError):
                pass

    def _printer(self, name: str) -> Callable[[str], None]:
        own = f"[{name}] "

        def on_line(line: str) -> None:
            self.say(own + (line[len(own):] if line.startswith(own) else line))  # (gmss live prefixes its own)
        return on_line

    def start(self, name: str, node: str, ros_args: list[str], command: list[str] | None = None) -> NodeProcess:
        p = NodeProcess(name, node, ros_args, self.env, on_line=self._printer(name), how="module", command=command)
        self.children.append(p)
        shown = ["python", *p.cmd[1:]] if p.cmd[1:2] == ["-m"] else p.cmd
        self.say(f"[stand] started {name} (pid {p.pid}): {' '.join(shown)}")
        return p

    # -- ROS side
    def ros_up(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        from gmss_ros.nodes import topics
        from gmss_ros.nodes.messages import summary_rows

        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(self.env["ROS_DOMAIN_ID"]),
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("gmss_stand", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

        def on_diag(msg: Any) -> None:
            for st in msg.status:
                self.diagnostics[st.name] = {kv.key: kv.value for kv in st.values}

        def on_summary(msg: Any) -> None:
            self.summary_rows = summary_rows(msg)

        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diag, topics.qos(topics.DIAGNOSTICS))
        self.node.create_subscription(DiagnosticArray, topics.SUMMARY, on_summary, topics.qos(topics.SUMMARY))

    def ros_down(self) -> None:
        ex = getattr(self, "executor", None)
        if ex is not None:
            ex.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            self.context.try_shutdown()

    def _count(self, status: str, key: str) -> int:
        try:
            return int(self.diagnostics.get(status, {}).get(key) or 0)
        except ValueError:
            return 0

    def nodes_matched(self) -> bool:
        """bounds reports coupling's /sc/acceleration matched, and coupling has reported on /diagnostics."""
        return "coupling: /lv/modal_force" in self.diagnostics and self._count("bounds: inputs",
                                                                              "response_publishers") >= 1

    def start_live(self) -> int:
        """With ``--live``, start ``gmss live``; then wait until every live view in the graph (ours or one already
        running) reports coupling's and bounds' outputs matched.  The number of live views, -1 on failure."""
        from gmss_ros.live import LIVE_NODE, bridges_in_graph, live_matched, live_status

        a = self.args
        if a.live is not None:
            cmd = [sys.executable, "-m", "gmss_ros.cli", "live", "--host", a.live_host, "--port", str(a.live),
                   "--domain-id", self.env["ROS_DOMAIN_ID"]]
            live = self.start("live", "live", [], command=cmd)
            if not self.spin_until(lambda: bridges_in_graph(self.node) >= 1 or not live.running, a.ready_timeout):
                if not self.signals.count:
                    self.say(f"gmss stand: error: the live view did not come up within --ready-timeout "
                             f"{a.ready_timeout:g} s", err=True)
                return -1
        n = bridges_in_graph(self.node)
        if not n:
            return 0
        if a.live is None:
            self.say(f"[stand] counting {n} live view(s) already running ({LIVE_NODE}) among the subscribers")
        if not self.spin_until(lambda: live_matched(self.diagnostics), a.ready_timeout):
            if not self.signals.count:
                self.say(f"gmss stand: error: the live view did not report coupling's and bounds' topics matched "
                         f"within --ready-timeout {a.ready_timeout:g} s", err=True)
            return -1
        self.say("[stand] live view matched with coupling and bounds")
        if a.live is not None and a.bag is not None and a.live_wait > 0:
            url = next((ln.split("serving ", 1)[1].split()[0] for ln in live.log().splitlines()
                        if "serving ws://" in ln), f"ws://{a.live_host}:{a.live}")
            self.say(f"[stand] waiting up to {a.live_wait:g} s for a viewer on {url} (Foxglove: Open connection > "
                     "Foxglove WebSocket; --live-wait 0 plays at once)")

            def viewers() -> int:
                try:
                    return int((live_status(self.diagnostics) or {}).get("viewers") or 0)
                except ValueError:
                    return 0

            if self.spin_until(lambda: viewers() >= 1, a.live_wait):
                self.say(f"[stand] {viewers()} viewer(s) connected")
            elif not self.signals.count:
                self.say(f"[stand] no viewer connected within {a.live_wait:g} s: playing anyway")
            if self.signals.count:
                return -1
        return n

    def player_matched(self) -> bool:
        """Both nodes report the player's topics matched (the condition ``gmss demo`` and the tests use)."""
        return self._count("coupling: /lv/modal_force", "input_publishers") >= 1 and all(
            self._count("bounds: inputs", f"{k}_publishers") >= 1 for k in ("force", "response", "status"))

    # -- the loop
    def spin_until(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        """Spin until ``predicate()``; ``False`` on timeout or a stop request; raises :class:`_ChildDied`."""
        end = None if timeout is None else time.monotonic() + timeout
        while not predicate():
            if self.signals.count:
                return False
            self.check_children()
            if end is not None and time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.05)
            self.report_summary()
        return True

    def check_children(self) -> None:
        for ch in self.children:
            rc = ch.poll()
            if rc is None or ch.pid in self._reported:
                continue
            self._reported.add(ch.pid)
            if ch.node == "player" and rc == 0:
                self.say(f"[stand] {ch.name} finished the bag (exit code 0); coupling and bounds keep running"
                         + ("" if self.args.once else " (Ctrl-C stops them)"))
                continue
            raise _ChildDied(ch)

    def report_summary(self) -> None:
        rows = self.summary_rows
        if not rows:
            return
        state = rows[0].get("state", "")
        key = (state, rows[0].get("force_samples"), rows[0].get("reason"))
        if state not in END_STATES or key == self.reported_end:
            return
        worst = max(int(r.get("level", 2)) for r in rows)
        self.reported_end = key
        self.end_worst = worst
        reason = f" ({rows[0]['reason']})" if rows[0].get("reason") else ""
        self.say(f"[stand] {self.run_tag}summary {state}: {len(rows)} rows, {rows[0].get('force_samples', '?')} samples, "
                 f"worst level {_LEVELS[min(worst, 3)]}{reason}")

    def _bring_up(self) -> int | None:
        """Start coupling and bounds unconfigured, configure both, activate both, wait until they are matched;
        ``None`` when ready, else the exit code (everything stopped)."""
        from gmss_ros.supervisor import Supervisor, TransitionFailed

        a = self.args
        params = ["--params-file", str(a.params_file)]
        t0 = time.monotonic()
        for node in ("coupling", "bounds"):
            self.start(node, node, [*params, *(x for r in self.routed[node] for x in ("-p", r)),
                                    "-p", "autostart:=false"])  # (last: the stand drives the transitions)
        self.sup = Supervisor(self.node, self.spin_until, stopped=lambda: bool(self.signals.count))
        left = self.sup.wait_state(["coupling", "bounds"], "unconfigured", a.ready_timeout)
        if left:
            return self._failed(f"{', '.join(left)} did not answer get_state within --ready-timeout "
                                f"{a.ready_timeout:g} s (domain {self.env['ROS_DOMAIN_ID']})")
        try:
            t1 = time.monotonic()
            self.sup.change_all("configure", timeout=a.ready_timeout)
            t2 = time.monotonic()
            self.sup.change_all("activate", timeout=a.ready_timeout)
        except TransitionFailed as exc:
            if self.signals.count:
                return self.stop_all()
            self.say(f"gmss stand: error: {exc}", err=True)
            self.stop_all(quiet=True)
            # a failed configure is bad input (a parameter or a model), like a node's exit code 2
            return exit_codes.BAD_INPUT if exc.transition == "configure" else exit_codes.FAILURE
        self.say(f"[stand] coupling and bounds configured ({t2 - t1:.2f} s) and active")
        if not self.spin_until(self.nodes_matched, a.ready_timeout):
            return self._failed(f"coupling and bounds were not matched within --ready-timeout {a.ready_timeout:g} s "
                                "(no 'bounds: inputs' status counting a /sc/acceleration publisher on /diagnostics, "
                                f"domain {self.env['ROS_DOMAIN_ID']})")
        self.ready = True
        self.say(f"[stand] ready: coupling and bounds are up and matched ({time.monotonic() - t0:.1f} s)")
        return None

    def _next_run(self, k: int, n: int) -> None:
        """Between two runs: deactivate and activate both nodes (models and integrator kept), wait until matched;
        raises :class:`_Stop` (everything stopped) on a failure."""
        from gmss_ros.supervisor import TransitionFailed

        t0 = time.monotonic()
        try:
            self.sup.change_all("deactivate", timeout=self.args.ready_timeout)
            self.diagnostics.clear()
            self.summary_rows, self.reported_end = [], None
            self.sup.change_all("activate", timeout=self.args.ready_timeout)
        except TransitionFailed as exc:
            raise _Stop(self._failed(str(exc)))
        if not self.spin_until(self.nodes_matched, self.args.ready_timeout):
            raise _Stop(self._failed("coupling and bounds not matched again after activate"))
        self.say(f"[stand] run {k + 1}/{n}: coupling and bounds deactivated and activated again "
                 f"({time.monotonic() - t0:.2f} s)")
        return None

    def _play(self, bag: Path, n_live: int, wait_end: bool, tag: str) -> int | None:
        """Start the player on ``bag`` (paused), resume it once matched; with ``wait_end`` wait for the end-of-bag
        summary and return its verdict (:func:`gmss_ros.exit_codes.summary_exit_code`); else ``None`` once
        playing.  A failure raises :class:`_Stop` (every child stopped)."""
        a = self.args
        user = self.routed["player"]
        user_names = {r.partition(":=")[0] for r in user}
        paused_by_user = any(r.partition(":=")[0] == "start_paused" and r.partition(":=")[2].strip().lower()
                             in ("true", "1", "yes", "on") for r in user)
        ros = ["-p", f"bag:={bag}", "-p", f"rate:={float(a.rate)}"]
        if "start_paused" not in user_names:
            ros += ["-p", "start_paused:=true"]
        if "wait_for_subscribers" not in user_names:  # coupling, bounds and every live view
            wait = f"'/lv/modal_force:{2 + n_live}'" + (f", '/lv/force:{n_live}'" if n_live and a.bag_has_force
                                                       else "")
            ros += ["-p", f"wait_for_subscribers:=[{wait}]"]
        ros += [x for r in user for x in ("-p", r)]
        player = self.start("player", "player", ros)
        from gmss_ros.live import live_matched

        def matched() -> bool:
            return self.player_matched() and (not n_live or live_matched(
                self.diagnostics, player=True, physical_force=a.bag_has_force))

        if not self.spin_until(matched, a.ready_timeout):
            raise _Stop(self._failed(f"the player was not matched by coupling and bounds within --ready-timeout "
                                     f"{a.ready_timeout:g} s"))
        if paused_by_user:
            self.say("[stand] player matched and paused (start_paused): resume it with "
                     "'ros2 service call /player/resume std_srvs/srv/Trigger'")
        else:
            from gmss_ros.demo import DemoError, resume

            try:
                resume(self.node, self.executor, self.spin_until)
            except DemoError as exc:
                raise _Stop(self._failed(str(exc)))
            if self.signals.count:
                raise _Stop(self.stop_all())
            by = "coupling, bounds and the live view" if n_live else "coupling and bounds"
            self.say(f"[stand] {tag}player matched by {by}: playing {bag} at rate {float(a.rate):g}")
        if not wait_end:
            return None
        # the bounds node publishes an end state within max(final_timeout, stall_timeout) of the end of the bag;
        # a stand that sees none long after the player finished says so instead of waiting for ever
        prm = node_parameters(a.params_file, "bounds", self.routed["bounds"])
        from gmss_ros.nodes.params import BOUNDS

        defaults = {p.name: p.default for p in BOUNDS.parameters}
        end_wait = END_GRACE + max(float(prm.get(k, defaults[k])) for k in ("final_timeout", "stall_timeout"))
        finished: list[float] = []

        def over() -> bool:
            if player.poll() != 0:
                return False
            if self.reported_end is not None:
                return True
            finished[:] = finished or [time.monotonic()]
            return time.monotonic() - finished[0] > end_wait

        if not self.spin_until(over, None):
            self.stop_all()
            raise _Stop(exit_codes.INTERRUPTED)
        if self.reported_end is None:
            self.say(f"gmss stand: error: no end-of-bag summary on /gmss/summary within {end_wait:g} s after the "
                     "player finished (the bounds node's final_timeout/stall_timeout plus "
                     f"{END_GRACE:g} s)", err=True)
            self.stop_all(final=True)
            raise _Stop(exit_codes.FAILURE)
        self.executor.spin_once(timeout_sec=0.05)
        self.report_summary()  # (a later end state of the same bag, e.g. final after incomplete)
        return exit_codes.summary_exit_code(self.reported_end[0], self.end_worst)

    def run(self) -> int:
        try:
            return self._runs()
        except _Stop as stop:
            return stop.code

    def _runs(self) -> int:
        a = self.args
        code = self._bring_up()
        if code is not None:
            return code
        n_live = self.start_live() if a.playlist() or a.live is not None else 0
        if n_live < 0:
            if self.signals.count:
                return self.stop_all()
            self.stop_all(quiet=True)
            return exit_codes.FAILURE
        playlist = a.playlist()
        verdicts: list[int] = []
        for k, bag in enumerate(playlist):
            if k > 0:
                self._next_run(k, len(playlist))
            last = k == len(playlist) - 1
            self.run_tag = f"run {k + 1}/{len(playlist)}: " if len(playlist) > 1 else ""
            t0 = time.monotonic()
            code = self._play(bag, n_live, a.once or not last, self.run_tag)
            if code is None:
                break  # the last bag, without --once: keep serving until Ctrl-C
            verdicts.append(code)
            if len(playlist) > 1:
                self.say(f"[stand] {self.run_tag}{bag.name}: exit code {code} ({time.monotonic() - t0:.1f} s)")
        if a.once and verdicts:
            code = exit_codes.worst(verdicts)
            if self.stop_all(final=True):
                return exit_codes.FAILURE
            self.say(f"[stand] exit code {code}: {exit_codes.CODES[code]}"
                     + (f" (the worst of {len(verdicts)} runs)" if len(verdicts) > 1 else ""))
            return code
        self.spin_until(lambda: False, None)
        return self.stop_all()

    def _failed(self, message: str) -> int:
        """A step that failed: ``message`` on stderr and the nodes stopped (exit code 1), or, when a signal asked
        for the stop meanwhile, the stop's own exit code without the message."""
        if self.signals.count:
            return self.stop_all()
        self.say(f"gmss stand: error: {message}", err=True)
        self.stop_all(quiet=True)
        return exit_codes.FAILURE

    def stop_all(self, *, quiet: bool = False, final: bool = False) -> int:
        """Stop every running child (SIGINT, SIGTERM, SIGKILL); 0 if each exited 0, else 1."""
        running = [c for c in self.children if c.poll() is None]
        if running and not quiet:
            why = f"{self.signals.name} received: " if self.signals.count else ("done: " if final else "")
            self.say(f"[stand] {why}stopping {', '.join(c.name for c in reversed(running))}")
        for c in reversed(running):
            c.wait_signal_handlers(self.args.stop_timeout)  # a node still starting Python: SIGINT once it can
            c.send(signal.SIGINT)
        for sig, wait in ((signal.SIGTERM, self.args.stop_timeout), (signal.SIGKILL, KILL_AFTER)):
            end = time.monotonic() + wait
            seen = self.signals.count
            while any(c.poll() is None for c in running) and time.monotonic() < end:
                if self.signals.count > max(seen, 1):  # another Ctrl-C while stopping: kill now
                    break
                time.sleep(0.05)
            left = [c for c in running if c.poll() is None]
            if not left:
                break
            if self.signals.count > 1:
                sig = signal.SIGKILL
            self.say(f"[stand] {', '.join(c.name for c in left)} still running: sending {signal.Signals(sig).name}")
            for c in left:
                c.send(sig)
        for c in self.children:
            c.wait()
            c.close()
        bad = False
        for c in self.children:
            rc = c.returncode
            if c in running and not quiet:
                self.say(f"[stand] {c.name} stopped ({describe_exit(rc)})")
            elif c not in running and c.pid not in self._reported and not quiet:
                self.say(f"[stand] {c.name} exited by itself ({describe_exit(rc)})")
            self._reported.add(c.pid)
            bad |= rc != 0
        return exit_codes.FAILURE if bad else exit_codes.OK


class _Stop(Exception):
    """Ends the stand's run with ``code`` (every child already stopped)."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


class _ChildDied(Exception):
    def __init__(self, child: NodeProcess) -> None:
        super().__init__(child.name)
        self.child = child


def run_stand(options: StandOptions, out: TextIO | None = None) -> int:
    """Run ``gmss stand`` (see the module docstring); return the exit code (:mod:`gmss_ros.exit_codes`).

    Parameters
    ----------
    options : StandOptions
        What to start.
    out : text stream, optional
        Where the prefixed node output and the stand's lines go (default ``sys.stdout``).
    """
    out = out or sys.stdout
    try:
        return _run(dataclasses.replace(options), out)
    except StandError as exc:
        print(f"gmss stand: error: {exc}", file=sys.stderr, flush=True)
        return exc.code


def _run(args: StandOptions, out: TextIO) -> int:
    from gmss_ros.nodes.launch import check_ros_args

    problem = check_ros_args(["stand", "--ros-args", "--params-file", str(args.params_file)])
    if problem:
        raise StandUsageError(problem)
    routed = route_parameters(args.param_rules)
    if not (args.rate >= 0.0):
        raise StandUsageError(f"--rate {args.rate:g}: must be >= 0")
    if args.bag is None:
        for rule in args.param_rules:
            one = route_parameters([rule])
            if one["player"] and not (one["coupling"] or one["bounds"]):
                raise StandUsageError(f"-p {rule}: a player parameter, but no --bag (the player starts only with --bag)")
    if args.bag is None and args.bags:
        args.bag, args.bags = args.bags[0], tuple(args.bags[1:])
    if not isinstance(args.runs, int) or args.runs < 1:
        raise StandUsageError(f"--runs {args.runs}: must be an integer >= 1")
    if args.runs > 1 and args.bag is None:
        raise StandUsageError("--runs needs --bag (the bag played in each run)")
    if args.once and args.bag is None:
        raise StandUsageError("--once needs --bag (it stops after the bag's end-of-bag summary)")
    args.params_file = args.params_file.resolve()
    _check_models(args.params_file, routed)
    if args.bag is not None:
        args.bag_has_force = _check_bag(args.bag)
        args.bag = args.bag.resolve()
        for more in args.bags:
            if _check_bag(more) != args.bag_has_force:
                raise StandUsageError(f"--bag {more}: all bags of one stand must hold /lv/force, or none")
        args.bags = tuple(b.resolve() for b in args.bags)
    if args.live is not None and not 0 <= args.live <= 65535:
        raise StandUsageError(f"--live {args.live}: a port 0..65535")
    domain, source = _domain_id(args.domain_id, dict(os.environ))
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if not env["ROS_AUTOMATIC_DISCOVERY_RANGE"].strip():
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = env["ROS_AUTOMATIC_DISCOVERY_RANGE"]  # our own participant too

    signals = _Signals().install()
    stand = _Stand(args, env, routed, signals, out)
    try:
        stand.say(f"[stand] ROS_DOMAIN_ID={domain} ({source}), ROS_AUTOMATIC_DISCOVERY_RANGE="
                  f"{env['ROS_AUTOMATIC_DISCOVERY_RANGE']}; params {args.params_file}"
                  + (f"; bag {args.bag}" if args.bag else ""))
        stand.ros_up()
        try:
            return stand.run()
        except _ChildDied as died:
            ch = died.child
            rc = ch.returncode
            lines = "\n".join(f"    {ln}" for ln in ch.tail(10)) or "    (no output)"
            what = "rejected its input" if rc == 2 else ("exited" if rc is not None and rc >= 0 else "died")
            stand.say(f"gmss stand: error: {ch.name} {what} ({describe_exit(rc)}) after "
                      f"{time.monotonic() - ch.started:.1f} s; its last log lines:\n{lines}", err=True)
            if rc == 2 and not stand.ready:
                # the siblings read the same params file: let one that rejects it too say so and exit by itself
                others = [c for c in stand.children if c is not ch]
                end = time.monotonic() + 3.0
                while time.monotonic() < end and any(c.poll() is None for c in others) and not signals.count:
                    time.sleep(0.05)
            stand.stop_all()
            return exit_codes.BAD_INPUT if rc == exit_codes.BAD_INPUT else exit_codes.FAILURE
    finally:
        for c in stand.children:  # whatever happened: nothing is left running
            if c.poll() is None:
                c.stop(timeout=args.stop_timeout)
        stand.ros_down()
        signals.restore()
