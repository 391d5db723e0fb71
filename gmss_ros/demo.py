"""``gmss demo``: the ROS 2 pipeline (player -> coupling -> bounds) on the shipped example.

What it does
------------
1. Finds the force bag (``--bag``, default the shipped ``bags/galileo_liftoff``; if it
   is missing, an error naming ``tools/make_galileo.py``, which regenerates it) and the
   parameters file (``--params``, default ``config/galileo.yaml``).
2. Starts ``coupling`` and ``bounds`` as separate processes
   (``python -m gmss_ros.nodes <node> --ros-args --params-file <params>``), waits until
   their endpoints are discovered, then starts ``player`` on the bag.  A ``gmss live``
   already running on the domain is counted among the player's subscribers and waited for
   (:func:`gmss_ros.live.bridges_in_graph`, :func:`gmss_ros.live.live_matched`).
3. Records the inputs ``/lv/modal_force`` and ``/lv/force`` (when the bag has physical
   forces) and every output topic -- ``/sc/acceleration``, ``/sc/interface_force``,
   ``/sc/member_load``, ``/gmss/summary``, ``/gmss/bounds``, ``/gmss/envelope``,
   ``/diagnostics``, ``/player/status``, ``/lv/event_info`` -- as received
   (serialized CDR, receive time as log time) to a rosbag2 directory with MCAP
   storage written with ``rosbags`` (``<out>/record``; Foxglove and ``ros2 bag``
   open it; ``gmss export <out>`` rewrites it one message per sample in event time for
   their plot panels, :mod:`gmss_ros.io.export`).
4. When the bounds node publishes the final summary (after the player's end-of-bag
   marker), prints the Table-1 summary, stops coupling and bounds with SIGINT,
   closes the recording and writes ``run.json`` (inputs, domain, exit codes, timing),
   ``summary.json`` (the rows) and ``table1.txt`` into the run directory.

Isolation: the children get ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, ``ROS_LOG_DIR=<out>/log``
and a ``ROS_DOMAIN_ID``: ``--domain-id``, else the exported ``ROS_DOMAIN_ID`` (so the
user's own tools on that domain see the pipeline; 0..232, anything else is an error,
exit 2), else a free id in 60..99 leased with an exclusively created lock file in a
per-user directory (:mod:`gmss_ros._domains`) so concurrent demos never share one; the
demo prints which id it uses and why.

Exit code 0 when the final summary is complete and every node exited cleanly; 2 for a
bad ``--domain-id``/``ROS_DOMAIN_ID``; 1
otherwise (a message says what went wrong; node logs are in ``<out>/logs``); 130
after Ctrl-C (children stopped, recording closed).
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from gmss_ros import exit_codes
from gmss_ros._paths import EXAMPLE_PARAMS, default_bag, find_data, share_dirs
from gmss_ros.nodes import topics as _topics
from gmss_ros.process import NodeProcess

__all__ = ["RECORDED_TOPICS", "DOMAIN_RANGE", "DemoOptions", "run_demo"]

#: The domain ids a demo leases when none is given or exported.
DOMAIN_RANGE = (60, 99)

#: topic -> (message type, QoS kind) of everything the demo records (:mod:`gmss_ros.nodes.topics`).
RECORDED_TOPICS: dict[str, tuple[str, str]] = {
    name: (_topics.TOPICS[name].msgtype, _topics.TOPICS[name].kind) for name in (
        _topics.MODAL_FORCE, _topics.FORCE, _topics.ACCELERATION, _topics.INTERFACE_FORCE, _topics.MEMBER_LOAD, _topics.SUMMARY, _topics.BOUNDS,
        _topics.ENVELOPE, _topics.DIAGNOSTICS, _topics.STATUS, _topics.EVENT_INFO)
}


class DemoError(RuntimeError):
    """A demo failure reported as one line (exit code 1)."""


# --------------------------------------------------------------------------- arguments


@dataclass(frozen=True)
class DemoOptions:
    """What ``gmss demo`` runs (its command-line options; the defaults are the command's).

    Attributes
    ----------
    bag : Path, optional
        Force bag to play (default: the shipped ``bags/galileo_liftoff``; generated if missing).
    params : Path, optional
        ROS 2 parameters file naming the models (default: ``config/galileo.yaml``).
    out : Path, optional
        Run directory (default: ``runs/<UTC timestamp>`` in the current directory).
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` of the pipeline (default: the exported one, else a free id in :data:`DOMAIN_RANGE`).
    rate : float
        Playback speed (1 = real time, 0 = as fast as the nodes go).
    publish_rate : float
        Bounds node publication rate, Hz.
    timeout : float
        Give up after this many s.
    """

    bag: Path | None = None
    params: Path | None = None
    out: Path | None = None
    domain_id: int | None = None
    rate: float = 0.0
    publish_rate: float = 2.0
    timeout: float = 600.0


# --------------------------------------------------------------------------- helpers


class DemoUsageError(DemoError):
    """Bad input reported as one line (exit code 2)."""


def demo_domain(fixed: int | None, environ: dict | None = None):
    """The pipeline's ROS domain id (:func:`gmss_ros._domains.resolve_domain`): ``--domain-id``, else an exported
    ``ROS_DOMAIN_ID``, else a free id leased from :data:`DOMAIN_RANGE` (per-user lock files: concurrent demos never
    share one); a :class:`gmss_ros._domains.Domain` (``domain_id``, ``source``, ``release()``)."""
    from gmss_ros._domains import resolve_domain

    lo, hi = DOMAIN_RANGE
    try:
        return resolve_domain(fixed, environ, lease=DOMAIN_RANGE)
    except ValueError as exc:
        raise DemoUsageError(str(exc) if fixed is not None else f"{exc} (unset it to let the demo choose a free id)") \
            from None
    except RuntimeError:
        raise DemoError(f"no free ROS domain id in {lo}..{hi}: pass --domain-id or export ROS_DOMAIN_ID") from None
    except OSError as exc:
        raise DemoError(f"cannot lease a ROS domain id: {exc}") from None


def _find_params(path: Path | None) -> Path:
    if path is not None:
        if not path.is_file():
            raise DemoError(f"--params {path}: file not found")
        return path.resolve()
    found = find_data("config", EXAMPLE_PARAMS, kind="file")
    if found is None:
        raise DemoError(f"parameters file {EXAMPLE_PARAMS} not found (looked in "
                        f"{', '.join(str(d / 'config') for d in share_dirs())}); pass --params")
    return found.resolve()


def _find_bag(path: Path | None, out: Path) -> tuple[Path, bool]:
    """(bag, generated?)."""
    if path is not None:
        if not path.exists():
            raise DemoError(f"--bag {path}: not found")
        return path.resolve(), False
    shipped = Path(default_bag())
    if shipped.exists():
        return shipped.resolve(), False
    raise DemoError(f"{shipped}: the shipped example bag is missing: regenerate it with "
                    f"'python tools/make_galileo.py --bag {shipped}' or pass --bag")


def _qos(kind: str):
    """rosbags ``Qos`` of the offered profile recorded for a topic kind."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(sec=9223372036, nsec=854775807)
    durability = QosDurability.TRANSIENT_LOCAL if kind == "latched" else QosDurability.VOLATILE
    history, depth = {"block": (QosHistory.KEEP_ALL, 0), "latched": (QosHistory.KEEP_LAST, 1)}.get(
        kind, (QosHistory.KEEP_LAST, 100)
    )
    return Qos(history=history, depth=depth, reliability=QosReliability.RELIABLE, durability=durability,
               deadline=inf, lifespan=inf, liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=inf,
               avoid_ros_namespace_conventions=False)


def _child(name: str, node: str, ros_args: list[str], env: dict, logs: Path) -> NodeProcess:
    """A node process (``python -m gmss_ros.nodes <node>``: signal handlers before rclpy is imported) with its output
    in ``<logs>/<name>.log``, in its own session (a Ctrl-C in the terminal reaches only the demo, which then stops each
    node once)."""
    return NodeProcess(name, node, ros_args, env, log_path=logs / f"{name}.log", how="module")


def _tail(child: NodeProcess, n: int = 5) -> str:
    return "\n".join(f"    {line}" for line in child.tail(n))


class _Recorder:
    """Subscribes to :data:`RECORDED_TOPICS` (serialized) and writes a rosbag2/MCAP directory."""

    def __init__(self, node, path: Path) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        from gmss_ros.io.blocks import rosbags_typestore
        ts = rosbags_typestore()
        self.path = Path(path)
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.counts: dict[str, int] = {}
        self.samples: dict[str, int] = {}  # block topic -> samples recorded
        self.event_info: dict = {}  # the latest /lv/event_info (JSON)
        self.last_message = time.monotonic()
        self.summary = None  # last /gmss/summary (deserialized)
        self.diagnostics: dict[str, dict[str, str]] = {}  # status name -> key-values of its last report
        self.subscriptions = {}
        for topic, (msgtype, kind) in RECORDED_TOPICS.items():
            conn = self.writer.add_connection(topic, msgtype, typestore=ts, offered_qos_profiles=[_qos(kind)])
            msg_cls = _msg_class(msgtype)
            # (latched topics: a deep reader queue, so a recorder behind at rate 0 still records every message)
            qos = _topics.latched_qos(100) if kind == "latched" else _topics.qos(kind)
            self.counts[topic] = 0
            self.subscriptions[topic] = node.create_subscription(
                msg_cls, topic, self._callback(topic, conn, msg_cls), qos, raw=True
            )

    def _callback(self, topic: str, conn, msg_cls):
        from rclpy.serialization import deserialize_message

        def on_message(raw: bytes, info: dict) -> None:
            stamp = int(info.get("received_timestamp") or time.time_ns())
            self.writer.write(conn, stamp, bytes(raw))
            self.counts[topic] += 1
            self.last_message = time.monotonic()
            if _topics.TOPICS[topic].kind == "block":
                self.samples[topic] = self.samples.get(topic, 0) + _block_samples(raw)
            elif topic == _topics.EVENT_INFO:
                try:
                    self.event_info = json.loads(deserialize_message(raw, msg_cls).data)
                except ValueError:
                    pass
            elif topic == _topics.SUMMARY:
                self.summary = deserialize_message(raw, msg_cls)
            elif topic == _topics.DIAGNOSTICS:
                for st in deserialize_message(raw, msg_cls).status:
                    self.diagnostics[st.name] = {kv.key: kv.value for kv in st.values}

        return on_message

    def close(self) -> None:
        from gmss_ros.io.bag import add_bag_crcs

        self.writer.close()
        add_bag_crcs(self.path)  # chunk, data-section and summary CRCs, as in every bag the package writes


def _block_samples(raw: bytes) -> int:
    """Samples in a block's CDR bytes (0 for a malformed block: the nodes report those)."""
    from gmss_ros.io import blocks

    n = blocks.cdr_sample_count(raw)
    if n is not None:
        return n
    try:
        return int(blocks.decode_block_cdr(raw)[0].size)
    except ValueError:
        return 0


def drain_recording(recorder: "_Recorder", spin_until, expected_topics, *, idle: float = 5.0,
                    timeout: float = 120.0) -> list[str]:
    """Spin until every block topic holds the samples the player announced; the topics that do not.

    The recorder is one Python executor and can fall behind the pipeline at rate 0 (DDS
    acknowledges a block once it is in the reader's queue, not once the callback took it), so
    the final summary can arrive before the recorder has taken every block: its queue is
    drained here.  Gives up after ``idle`` s without a message or ``timeout`` s in all.
    """
    want = int(recorder.event_info.get("play_samples") or 0)
    if want <= 0:
        return []
    t_end = time.monotonic() + timeout

    def done() -> bool:
        if all(recorder.samples.get(t, 0) >= want for t in expected_topics):
            return True
        return time.monotonic() > t_end or time.monotonic() - recorder.last_message > idle

    spin_until(done, timeout)
    return [f"{t} ({recorder.samples.get(t, 0)} of {want} samples)" for t in expected_topics
            if recorder.samples.get(t, 0) < want]


def _bag_has_topic(bag: Path, topic: str) -> bool:
    """Whether a force bag holds ``topic`` (its metadata / MCAP summary; False if unreadable: the player says why)."""
    from rosbags.rosbag2 import Reader

    try:
        with Reader(bag) as reader:
            return any(c.topic == topic and c.msgcount > 0 for c in reader.connections)
    except Exception:  # noqa: BLE001 - the player reports a bad bag itself (exit 2)
        return False


def _msg_class(msgtype: str):
    import importlib

    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _rows(summary) -> list[dict[str, Any]]:
    """Table-1 rows (typed) from a ``/gmss/summary`` message."""
    from gmss_ros.nodes.bounds import summary_rows

    out = []
    for r in summary_rows(summary):
        out.append({
            "node": int(r["node"]) if r.get("node") else None,
            "dof": int(r["dof"]) if r.get("dof") else None,
            "label": r["label"],
            **{k: float(r[k]) for k in ("transient_g", "bound_g", "ratio", "eq31_g", "eq32_g")},
            "level": int(r["level"]),
            "state": r["state"],
            "force_samples": int(r["force_samples"]),
            "response_samples": int(r["response_samples"]),
            "notes": r.get("notes", ""),
        })
    return out


def _format(rows: list[dict[str, Any]]) -> str:
    from gmss_ros.dynamics.table1 import Table1

    return Table1(rows=rows, bounds=None, transient_peak=None).format()


# --------------------------------------------------------------------------- main


def run_demo(options: DemoOptions | None = None) -> int:
    """Run the demo (see the module docstring); return the exit code.

    Parameters
    ----------
    options : DemoOptions, optional
        What to run (default: the shipped example, as ``gmss demo``).
    """
    try:
        return _run(options or DemoOptions())
    except DemoError as exc:
        print(f"gmss demo: error: {exc}", file=sys.stderr)
        return exit_codes.USAGE if isinstance(exc, DemoUsageError) else exit_codes.FAILURE


def _run(args: DemoOptions) -> int:
    t_start = time.monotonic()
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    out = (args.out or Path("runs") / stamp).resolve()
    if out.exists() and any(out.iterdir()):
        raise DemoError(f"--out {out}: exists and is not empty")
    (out / "logs").mkdir(parents=True, exist_ok=True)
    (out / "log").mkdir(exist_ok=True)
    params = _find_params(args.params)
    bag, generated = _find_bag(args.bag, out)
    if not (args.rate >= 0.0):
        raise DemoError(f"--rate {args.rate}: must be >= 0")

    lease = demo_domain(args.domain_id)  # before anything is started: a bad exported id is a usage error
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(lease.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(out / "log"), PYTHONUNBUFFERED="1")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_LOG_DIR"] = str(out / "log")

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from gmss_ros.nodes._common import ShutdownRequest

    print(f"[demo] run directory {out}", flush=True)
    print(f"[demo] bag {bag}{' (generated)' if generated else ''}, params {params}", flush=True)
    print(f"[demo] ROS_DOMAIN_ID={lease.domain_id} ({lease.source})", flush=True)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=lease.domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("gmss_demo_recorder", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    recorder = _Recorder(node, out / "record")
    children: list[NodeProcess] = []
    result: dict[str, Any] = {"state": "not started"}
    code = exit_codes.FAILURE
    error: DemoError | None = None
    with ShutdownRequest() as shutdown:
        try:
            code, result = _pipeline(args, node, executor, recorder, children, env, out, params, bag, shutdown, t_start)
        except DemoError as exc:
            error, result = exc, {"state": "failed", "error": str(exc)}
        finally:
            for ch in reversed(children):
                ch.stop(timeout=15.0)
            executor.spin_once(timeout_sec=0.05)
            recorder.close()
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
            ctx.try_shutdown()
            lease.release()
    exits = {ch.name: ch.returncode for ch in children}
    if error is not None:
        print(f"gmss demo: error: {error} (logs in {out / 'logs'})", file=sys.stderr)
    elif code == 0 and any(rc != 0 for rc in exits.values()):
        bad = ", ".join(f"{n} exited {rc}" for n, rc in exits.items() if rc != 0)
        print(f"gmss demo: error: {bad} (logs in {out / 'logs'})", file=sys.stderr)
        code = exit_codes.FAILURE
    info = {
        "bag": str(bag),
        "bag_generated": generated,
        "params": str(params),
        "record": "record",
        "domain_id": lease.domain_id,
        "rate": args.rate,
        "started_utc": stamp,
        "wall_time_s": round(time.monotonic() - t_start, 3),
        "exit_codes": exits,
        "recorded_messages": recorder.counts,
        **result,
    }
    (out / "run.json").write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    print(f"[demo] recorded {sum(recorder.counts.values())} messages to {out / 'record'}; run info {out / 'run.json'}",
          flush=True)
    return code


def resume(node, executor, spin_until, called: list | None = None, client=None) -> None:
    """Call ``/player/resume`` (std_srvs/Trigger) and wait for the answer.

    ``called``, if given, gets the ``time.monotonic()`` of the first request (before it
    is sent).  ``client``: an existing ``Trigger`` client of ``/player/resume`` (kept);
    by default one is created and destroyed here.  A client created well before the call
    has finished DDS discovery both ways, so its request is not held up (timing runs).
    """
    from std_srvs.srv import Trigger

    import json

    from std_msgs.msg import String

    from gmss_ros.nodes.topics import latched_qos

    # The player's latched status confirms the resume too: a service response can be lost when the
    # server's response writer has not yet matched the new client (a DDS discovery race).
    state = {}

    def on_status(msg):
        try:
            state.update(json.loads(msg.data))
        except ValueError:
            pass

    sub = node.create_subscription(String, _topics.STATUS, on_status, latched_qos())
    own = client is None
    if own:
        client = node.create_client(Trigger, _topics.RESUME)
    try:
        if not spin_until(client.service_is_ready, 30.0):
            raise DemoError("service /player/resume not available")
        for _attempt in range(3):
            if called is not None and not called:
                called.append(time.monotonic())
            future = client.call_async(Trigger.Request())
            if spin_until(lambda: future.done() or state.get("state") in ("playing", "done"), 5.0):
                break
        else:
            raise DemoError(f"{_topics.RESUME}: no response and no change of {_topics.STATUS}")
        if future.done() and not future.result().success and state.get("state") not in ("playing", "done"):
            raise DemoError(f"{_topics.RESUME} failed: {future.result().message}")
    finally:
        if own:
            node.destroy_client(client)
        node.destroy_subscription(sub)


def _pipeline(args, node, executor, recorder, children, env, out, params, bag, shutdown, t_start):
    """Start the nodes, wait for the final summary; return (exit code, run-info fields)."""
    logs = out / "logs"
    deadline = t_start + args.timeout

    def spin_until(pred, timeout: float) -> bool:
        end = min(deadline, time.monotonic() + timeout)
        while not pred():
            if shutdown.event.is_set() or time.monotonic() > end:
                return False
            for ch in children:
                if ch.poll() is not None and ch.name != "player":
                    raise DemoError(f"{ch.name} exited with code {ch.returncode}:\n{_tail(ch)}")
            executor.spin_once(timeout_sec=0.05)
        return True

    p = ["--params-file", str(params)]
    children.append(_child("coupling", "coupling", p, env, logs))
    children.append(_child("bounds", "bounds", [*p, "-p", f"publish_rate:={args.publish_rate}"], env, logs))
    ready = spin_until(
        lambda: node.count_subscribers(_topics.MODAL_FORCE) >= 3  # coupling, bounds and the recorder
        and recorder.subscriptions[_topics.ACCELERATION].get_publisher_count() >= 1
        and recorder.subscriptions[_topics.SUMMARY].get_publisher_count() >= 1,
        60.0,
    )
    if shutdown.event.is_set():
        return exit_codes.INTERRUPTED, {"state": "interrupted"}
    if not ready:
        raise DemoError("coupling/bounds did not come up within 60 s:\n" + "\n".join(_tail(c) for c in children))
    # a live view (gmss live) already running is one more subscriber: it must see coupling's and bounds' outputs
    # before the event starts, and the player waits for its input subscriptions too
    from gmss_ros.live import bridges_in_graph, live_matched

    n_live = bridges_in_graph(node)
    if n_live:
        print(f"[demo] counting the live view (gmss live, {n_live}) among the subscribers", flush=True)
        if not spin_until(lambda: live_matched(recorder.diagnostics), 60.0):
            if shutdown.event.is_set():
                return exit_codes.INTERRUPTED, {"state": "interrupted"}
            raise DemoError("the live view (gmss live) did not report coupling's and bounds' topics matched within "
                            "60 s")
    print("[demo] coupling and bounds are up; starting the player (paused until every node is matched)", flush=True)
    # the recorder subscribes to the inputs too: the player plays only once all three readers (and, if the bag has
    # physical forces, the recorder's /lv/force reader) are matched, so no input block is missing from the recording
    has_force = _bag_has_topic(bag, _topics.FORCE)
    wait = f"['/lv/modal_force:{3 + n_live}'" + (f", '/lv/force:{1 + n_live}']" if has_force else "]")
    children.append(_child("player", "player", ["-p", f"bag:={bag}", "-p", f"rate:={float(args.rate)}",
                                                "-p", "start_paused:=true",
                                                "-p", f"wait_for_subscribers:={wait}"], env, logs))
    inputs = (_topics.STATUS, _topics.EVENT_INFO, _topics.MODAL_FORCE) + ((_topics.FORCE,) if has_force else ())

    def matched() -> bool:
        d = recorder.diagnostics
        c, b = d.get("coupling: /lv/modal_force", {}), d.get("bounds: inputs", {})
        return (
            all(recorder.subscriptions[t].get_publisher_count() >= 1 for t in inputs)
            and int(c.get("input_publishers") or 0) >= 1
            and all(int(b.get(f"{k}_publishers") or 0) >= 1 for k in ("force", "response", "status"))
            and (not n_live or live_matched(d, player=True, physical_force=has_force))
        )

    if not spin_until(matched, 60.0):
        if shutdown.event.is_set():
            return exit_codes.INTERRUPTED, {"state": "interrupted"}
        raise DemoError("the player was not matched by every node within 60 s:\n" + _tail(children[-1]))
    resume(node, executor, spin_until)

    def final() -> bool:
        s = recorder.summary
        return s is not None and bool(s.status) and {kv.key: kv.value for kv in s.status[0].values}.get("state") in (
            "final", "incomplete")

    player = children[-1]
    last_print = 0.0

    def progress() -> bool:
        nonlocal last_print
        if final():
            return True
        if player.poll() not in (None, 0):
            raise DemoError(f"player exited with code {player.returncode}:\n{_tail(player)}")
        if time.monotonic() - last_print > 2.0:
            last_print = time.monotonic()
            n = recorder.counts[_topics.ACCELERATION]
            print(f"[demo] {n} response blocks so far", flush=True)
        return False

    if not spin_until(progress, args.timeout):
        if shutdown.event.is_set():
            print("[demo] interrupted: stopping the nodes", flush=True)
            return exit_codes.INTERRUPTED, {"state": "interrupted"}
        raise DemoError(f"no final summary within --timeout {args.timeout} s (logs in {logs})")
    rows = _rows(recorder.summary)
    state = rows[0]["state"] if rows else "empty"
    player.proc.wait(30)
    player.poll()
    spin_until(lambda: False, 0.3)  # let the last diagnostics/status reach the recorder
    # every block of the inputs and of the responses the coupling node published, in the recording
    expected = [t for t in (*inputs[2:], _topics.ACCELERATION, _topics.INTERFACE_FORCE, _topics.MEMBER_LOAD)
                if t in inputs or recorder.counts.get(t, 0) > 0]
    missing = drain_recording(recorder, spin_until, expected)
    if missing:
        print(f"gmss demo: warning: the recording misses samples of {', '.join(missing)}", file=sys.stderr)
    text = _format(rows)
    print(text, flush=True)
    (out / "table1.txt").write_text(text + "\n", encoding="utf-8")
    (out / "summary.json").write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    worst = max((r["level"] for r in rows), default=2)
    print(f"[demo] summary {state}: {rows[0]['force_samples'] if rows else 0} samples, worst level "
          f"{['OK', 'WARN', 'ERROR', 'STALE'][min(worst, 3)]}", flush=True)
    code = exit_codes.OK if state == "final" else exit_codes.FAILURE
    if code:
        print(f"gmss demo: error: the summary is {state} (not every sample reached the bounds node)", file=sys.stderr)
    return code, {"state": state, "worst_level": worst, "recording_complete": not missing,
                  "recorded_samples": dict(recorder.samples)}
