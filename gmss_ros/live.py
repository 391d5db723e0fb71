"""``gmss live``: the running pipeline served to Foxglove over its WebSocket protocol (foxglove-sdk), per sample.

A stand engineer opens Foxglove, *Open connection* -> *Foxglove WebSocket* ->
``ws://127.0.0.1:8765``, loads the shipped layout (``gmss_ros/data/foxglove_galileo.json``)
and watches the SC accelerations against the running GMSS bounds while the event plays.

The server subscribes to the pipeline's topics and serves the same channels, types and
event-time stamps as ``gmss export`` (:mod:`gmss_ros.io.export`): block topics one message
per sample (``header.stamp`` = log time = event time), ``/gmss/bounds`` at the stream time it
covers, ``/gmss/envelope``, ``/gmss/table1`` and the ``DiagnosticArray`` topics at the newest
response sample received.  A channel is advertised when its topic's first message arrives
(its fields come from the block's channel labels).

It is a viewer and does not hold the pipeline back: its block subscriptions are RELIABLE but
KEEP_LAST(200), so the DDS layer acknowledges every block on receipt (in its own thread) and
only overwrites the oldest queued block if the Python callbacks fall 200 blocks behind; the
player's flow control (acknowledged receipt) is then never waiting for the viewer's callbacks,
and on an overloaded machine the viewer may skip blocks that the nodes still all receive.  It binds the loopback interface by default (``--host``).
Note for ``wait_for_subscribers`` counts on ``/lv/modal_force``: the viewer is one more
subscriber.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Any

import numpy as np

from gmss_ros.io import export as ex
from gmss_ros.nodes import topics as _topics

__all__ = ["LiveBridge", "add_live_arguments", "run_live"]

_BLOCKS = tuple(ex.BLOCK_TOPICS)
_RESPONSES = (_topics.ACCELERATION, _topics.INTERFACE_FORCE, _topics.MEMBER_LOAD)


class LiveBridge:
    """Converts raw pipeline messages to per-sample Foxglove channels (ROS-free: fed bytes, logs to a context).

    Parameters
    ----------
    context : foxglove.Context
        Where the channels are created (the server's context).
    """

    def __init__(self, context: Any) -> None:
        self.context = context
        self.channels: dict[str, tuple[Any, tuple]] = {}  # topic -> (foxglove Channel, key of its fields)
        self.offset_ns: int | None = None
        self.newest = -math.inf  # newest response sample time seen, s
        self.counts: dict[str, int] = {}

    def _ns(self, t: Any) -> Any:
        return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64) + (self.offset_ns or 0)

    def _channel(self, topic: str, key: tuple, name: str, text: bytes) -> Any:
        import foxglove

        have = self.channels.get(topic)
        if have is not None and have[1] == key:
            return have[0]
        if have is not None:  # other channels (another model or event): a new channel under the same topic
            have[0].close()
        ch = foxglove.Channel(topic, schema=foxglove.Schema(name=name, encoding="ros2msg", data=text),
                              message_encoding="cdr", context=self.context)
        self.channels[topic] = (ch, key)
        return ch

    def _log(self, ch: Any, topic: str, data: bytes, stamp: int) -> None:
        ch.log(data, log_time=int(stamp))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _event_stamp(self) -> int:
        return int(self._ns(self.newest if math.isfinite(self.newest) else 0.0))

    def block(self, topic: str, raw: bytes) -> None:
        """A block of ``topic`` (CDR bytes): one message per sample."""
        from gmss_ros.io.blocks import decode_block_cdr

        try:
            t, v, chans = decode_block_cdr(raw)
        except ValueError:
            return  # a bad block: the nodes report it on /diagnostics
        if not t.size:
            return
        if self.offset_ns is None:
            self.offset_ns = 0 if t[0] >= 0.0 else int(math.ceil(-float(t[0]))) * 1_000_000_000
        if topic == _topics.BOUNDS:
            self._bounds(raw, t, v, list(chans))
            return
        names = ex._fields(list(chans), topic)
        ch = self._channel(topic, tuple(chans), f"{ex._PKG}/msg/{ex.BLOCK_TOPICS[topic]}",
                           ex._schema(f"gmss_ros live: one sample of {topic} ({ex._UNITS[topic]})",
                                      "".join(f"float64 {f}\n" for f in names)))
        st = self._ns(t)
        for s, m in zip(st.tolist(), ex._sample_messages(st, v)):
            self._log(ch, topic, m, s)
        if topic in _RESPONSES:
            self.newest = max(self.newest, float(t[-1]))

    def _bounds(self, raw: bytes, t: np.ndarray, v: np.ndarray, chans: list) -> None:
        try:
            labels, _ = ex._bound_columns(_topics.BOUNDS, chans)
        except ValueError:
            return
        names, idx, sgn = [], [], []
        for lab in labels:
            f = ex.field_name(lab)
            for kind, s in (("transient", 1.0), ("eq31", 1.0), ("eq32", 1.0), ("eq31", -1.0), ("eq32", -1.0)):
                names.append(f"{f}_{kind}" + ("_lower" if s < 0 else ""))
                idx.append(chans.index(f"{lab}.{kind}"))
                sgn.append(s)
        ch = self._channel(_topics.BOUNDS, tuple(chans), f"{ex._PKG}/msg/GmssBounds",
                           ex._schema("gmss_ros live: running GMSS bounds (m/s^2) at the stream time they cover",
                                      "".join(f"float64 {f}\n" for f in names)))
        vals = v[:, idx] * np.asarray(sgn)
        st = self._ns(t)
        for s, m in zip(st.tolist(), ex._sample_messages(st, vals)):
            self._log(ch, _topics.BOUNDS, m, s)

    def envelope(self, raw: bytes) -> None:
        """A ``/gmss/envelope`` message: arrays per DOF, stamped at the newest response sample."""
        from gmss_ros.io.blocks import rosbags_typestore

        try:
            mat, labels = ex._decode_envelope(_topics.ENVELOPE, _topics.ENVELOPE, 0, raw, rosbags_typestore())
        except ValueError:
            return
        names = ex._fields(labels, _topics.ENVELOPE)
        ch = self._channel(_topics.ENVELOPE, tuple(labels), f"{ex._PKG}/msg/GmssEnvelope",
                           ex._schema("gmss_ros live: running SRS envelopes, m/s^2 vs Hz",
                                      "float64[] frequency_hz\n" + "".join(f"float64[] {f}\n" for f in names)))
        s = self._event_stamp()
        self._log(ch, _topics.ENVELOPE, ex._array_message(s, list(mat.T)), s)

    def diagnostics(self, topic: str, raw: bytes) -> None:
        """A ``DiagnosticArray`` (``/gmss/summary`` also as ``/gmss/table1`` numbers), restamped."""
        s = self._event_stamp()
        ch = self._channel(topic, ("diag",), "diagnostic_msgs/msg/DiagnosticArray",
                           ex._msgdef("diagnostic_msgs/msg/DiagnosticArray"))
        self._log(ch, topic, ex._restamp(bytes(raw), s), s)
        if topic != _topics.SUMMARY:
            return
        rows = ex._summary_numbers(bytes(raw))
        if not rows:
            return
        keys = [(lab, k) for lab in rows for k in ("transient_g", "bound_g", "ratio", "level")]
        names = [f"{ex.field_name(lab)}_{k}" for lab, k in keys]
        ch = self._channel("/gmss/table1", tuple(names), f"{ex._PKG}/msg/GmssTable1",
                           ex._schema("gmss_ros live: Table 1 of /gmss/summary per output DOF (g; level 0 OK, "
                                      "1 WARN, 2 ERROR)", "".join(f"float64 {f}\n" for f in names)))
        v = np.array([[rows[lab][k] for lab, k in keys]])
        self._log(ch, "/gmss/table1", ex._sample_messages(np.array([s], dtype=np.int64), v)[0], s)


def add_live_arguments(p: argparse.ArgumentParser) -> None:
    """The ``gmss live`` options."""
    p.add_argument("--host", default="127.0.0.1", help="address to bind (loopback by default)")
    p.add_argument("--port", type=int, default=8765, help="WebSocket port (0: any free port, printed)")
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID of the pipeline (default: the exported ROS_DOMAIN_ID, else 0)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after this many s (0: until Ctrl-C)")


def run_live(args: argparse.Namespace) -> int:
    """``gmss live``: serve until Ctrl-C (or ``--duration``); 0 on a clean stop, 2 for bad options."""
    import foxglove
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    from gmss_ros._domains import validate_domain_id
    from gmss_ros.nodes._startup import ShutdownRequest

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.domain_id is not None:
        domain = validate_domain_id(args.domain_id, "--domain-id")
    else:
        text = os.environ.get("ROS_DOMAIN_ID", "").strip()
        domain = validate_domain_id(text) if text else 0
    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port {args.port}: must be 0..65535")
    fctx = foxglove.Context()
    try:
        server = foxglove.start_server(name="gmss_ros live", host=args.host, port=args.port, context=fctx)
    except Exception as exc:  # noqa: BLE001 - e.g. the port is taken
        raise ValueError(f"cannot serve on {args.host}:{args.port}: {exc}") from None
    bridge = LiveBridge(fctx)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("gmss_live", context=ctx)
    viewer = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE)
    subs = []

    def sub(topic: str, qos: Any, fn) -> None:
        cls = _msg_cls(_topics.TOPICS[topic].msgtype)
        subs.append(node.create_subscription(cls, topic, fn, qos, raw=True))

    for t in _BLOCKS:
        sub(t, viewer, lambda raw, t=t: bridge.block(t, raw))
    sub(_topics.BOUNDS, _topics.qos(_topics.BOUNDS), lambda raw: bridge.block(_topics.BOUNDS, raw))
    sub(_topics.ENVELOPE, _topics.qos(_topics.ENVELOPE), bridge.envelope)
    sub(_topics.SUMMARY, _topics.qos(_topics.SUMMARY), lambda raw: bridge.diagnostics(_topics.SUMMARY, raw))
    sub(_topics.DIAGNOSTICS, _topics.qos(_topics.DIAGNOSTICS),
        lambda raw: bridge.diagnostics(_topics.DIAGNOSTICS, raw))
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    print(f"[live] serving ws://{args.host}:{server.port} (Foxglove: Open connection > Foxglove WebSocket); "
          f"ROS_DOMAIN_ID={domain}; Ctrl-C stops", flush=True)
    end = time.monotonic() + args.duration if args.duration > 0 else math.inf
    with ShutdownRequest() as shutdown:
        try:
            while not shutdown.event.is_set() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
        finally:
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
            ctx.try_shutdown()
            server.stop()
    print(f"[live] stopped; served {sum(bridge.counts.values())} messages ({bridge.counts})", flush=True)
    return 0


def _msg_cls(msgtype: str):
    import importlib

    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run_live(argparse.Namespace(host="127.0.0.1", port=8765, domain_id=None, duration=0.0)))
