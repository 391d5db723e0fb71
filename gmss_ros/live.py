"""``gmss live``: the running pipeline served to Foxglove over its WebSocket protocol (foxglove-sdk), per sample.

A stand engineer opens Foxglove, *Open connection* -> *Foxglove WebSocket* ->
``ws://127.0.0.1:8765``, loads the shipped layout (``gmss_ros/data/foxglove_galileo.json``)
and watches the SC accelerations against the running GMSS bounds while the event plays.

Protocol and clients
--------------------
foxglove-sdk 0.30.3 speaks only the ``foxglove.sdk.v1`` WebSocket subprotocol (as
foxglove_bridge 3.x does); a client that offers only ``foxglove.websocket.v1`` is refused at
the handshake (HTTP 400; the log explains).  Which clients connect: ``docs/outputs.md``.

Channels
--------
The server subscribes to the pipeline's topics and serves the channels, types and event-time
stamps of ``gmss export`` (:mod:`gmss_ros.io.export`), while the pipeline runs:

* ``/lv/modal_force``, ``/lv/force``, ``/sc/acceleration``, ``/sc/interface_force``,
  ``/sc/member_load``: one message per sample (``header.stamp`` = log time = event time);
* ``/gmss/bounds``: each published running bound, at the stream time it covers;
* ``/gmss/envelope``, ``/gmss/summary``, ``/diagnostics`` (the ``DiagnosticArray`` bytes
  restamped) and ``/gmss/table1`` (the summary's numbers), stamped at the newest response
  sample received.

``/gmss/bounds_final`` (the final bound as a line over the whole event) exists only in
``gmss export``: live, plot ``/gmss/bounds.<dof>_eq31`` (the running bound) instead.

What a viewer receives
----------------------
* **From the first sample.**  A channel is created when its topic's first message arrives
  (its fields come from the block's channel labels); its messages are then *held* until every
  connected viewer has subscribed to it, for at most ``--subscribe-wait`` s (a viewer that does
  not want the topic is not waited for longer), and sent in order.  Viewers are counted from
  foxglove-sdk's own log records (``Registered client`` / ``Unregistered client``); with no
  viewer connected nothing is held.
* **Nothing dropped silently.**  The server keeps up to ``--backlog`` messages per viewer
  (foxglove-sdk's default is 1,024, which at rate 0 dropped 80 % of the samples); beyond that
  foxglove-sdk drops the oldest.  When it does (its ``outbox for client ... full`` record) the
  viewers get a warning status and the log a ``[live] WARNING`` line naming the viewer.  The
  bridge's own block subscriptions are RELIABLE + KEEP_LAST(``--queue``): DDS acknowledges on
  receipt, so the viewer never holds the pipeline back; if its callbacks fall ``--queue``
  blocks behind, the oldest queued block is overwritten, and the time gap this leaves in a
  topic is reported the same way (``samples of ... lost``).
* **Counted by the player.**  The bridge is one more subscriber of ``/lv/modal_force`` and
  ``/lv/force``, and it must be matched with the coupling and bounds nodes before the event
  starts: ``gmss stand --live`` starts it and waits for it, ``gmss stand`` and ``gmss demo``
  count a bridge already running (a node named ``gmss_live`` in the graph); a player started by
  hand needs it in its count (``wait_for_subscribers:=['/lv/modal_force:3', '/lv/force:1']``
  with coupling and bounds, printed at start-up).  Its status ``gmss_live: inputs`` on
  ``/diagnostics`` gives the publishers it sees per topic, the viewers, the messages served
  and what was dropped or lost.

It binds the loopback interface by default (``--host``).
"""
from __future__ import annotations

import logging
import math
import os
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from gmss_ros.io import export as ex
from gmss_ros.nodes import topics as _topics

__all__ = ["LiveBridge", "LiveOptions", "run_live", "LIVE_NODE", "STATUS_NAME", "live_status",
           "live_matched", "bridges_in_graph"]

_BLOCKS = tuple(ex.BLOCK_TOPICS)
_RESPONSES = (_topics.ACCELERATION, _topics.INTERFACE_FORCE, _topics.MEMBER_LOAD)
#: Name of the bridge's ROS node (``gmss stand`` / ``gmss demo`` look for it in the graph).
LIVE_NODE = "gmss_live"
#: Its status on ``/diagnostics``.
STATUS_NAME = f"{LIVE_NODE}: inputs"
#: Topics whose publishers the bridge must see before an event starts: coupling's and bounds' outputs.
_NODE_OUTPUTS = (*_RESPONSES, _topics.BOUNDS, _topics.ENVELOPE, _topics.SUMMARY)
DEFAULT_BACKLOG = 250_000
DEFAULT_QUEUE = 1000
DEFAULT_SUBSCRIBE_WAIT = 10.0
DEFAULT_DRAIN = 30.0
_DROP_STATUS_ID = "gmss_live_dropped"


class _Pending:
    """A new channel's messages, held until every viewer subscribed (or the wait is over)."""

    __slots__ = ("channel", "since", "queue")

    def __init__(self, channel: Any, since: float) -> None:
        self.channel = channel
        self.since = since
        self.queue: list[tuple[bytes, int]] = []


class LiveBridge:
    """Converts raw pipeline messages to per-sample Foxglove channels (ROS-free: fed bytes, logs to a context).

    Parameters
    ----------
    context : foxglove.Context
        Where the channels are created (the server's context).
    subscribe_wait : float
        s a new channel's messages are held for viewers to subscribe (module docstring).
    clock : callable
        Monotonic seconds.

    The server's listener (:meth:`listener`) and log records (:meth:`log_handler`) tell the bridge
    which viewers are connected and subscribed; :meth:`release` (called by the server loop) sends
    held messages whose wait is over; :meth:`take_reports` returns what must be reported
    (dropped messages, lost samples), once each.
    """

    def __init__(self, context: Any, *, subscribe_wait: float = DEFAULT_SUBSCRIBE_WAIT,
                 clock=time.monotonic) -> None:
        self.context = context
        self.subscribe_wait = float(subscribe_wait)
        self.clock = clock
        self.channels: dict[str, tuple[Any, tuple]] = {}  # topic -> (foxglove Channel, key of its fields)
        self.offset_ns: int | None = None
        self.newest = -math.inf  # newest response sample time seen, s
        self.counts: dict[str, int] = {}
        self._lock = threading.Lock()  # viewer/subscription book-keeping, written from the server's threads
        self.logs_ok = False  # foxglove-sdk's log records arrive (viewers can be counted)
        self.viewers: dict[str, float] = {}  # address -> connected since (clock)
        self._subscribers: dict[int, set[int]] = {}  # channel id -> client ids subscribed
        self.pending: dict[str, _Pending] = {}
        self.dropped: dict[str, int] = {}  # viewer address -> "outbox full" records seen
        self._next: dict[str, tuple[float, float]] = {}  # block topic -> (expected next sample time, dt)
        self.lost: dict[str, int] = {}  # block topic -> samples missing from what this bridge received
        self._reports: list[tuple[str, str]] = []  # (level, text) to report, in order
        self._schemas: dict[str, tuple[str, bytes]] = {}  # topic -> (schema name, definition) of its channel
        self._refused: list[int] = []  # channel ids a viewer's subscription to was refused as unknown
        self.readvertised = 0
        self._sent: dict[int, int] = {}  # channel id -> messages sent to the server (after its hold)
        self._ids: dict[str, int] = {}  # topic -> id of its current channel
        self._event_id: str | None = None  # of the last /lv/event_info

    # ------------------------------------------------------------------ viewers (server threads)

    def viewer_connected(self, addr: str) -> None:
        with self._lock:
            self.viewers[addr] = self.clock()
            self._reports.append(("info", f"viewer {addr} connected ({len(self.viewers)} connected)"))

    def viewer_disconnected(self, addr: str) -> None:
        with self._lock:
            self.viewers.pop(addr, None)
            self._reports.append(("info", f"viewer {addr} disconnected ({len(self.viewers)} connected)"))

    def viewer_dropped(self, addr: str) -> None:
        """foxglove-sdk dropped queued messages of viewer ``addr`` (its outbox was full)."""
        with self._lock:
            first = addr not in self.dropped
            self.dropped[addr] = self.dropped.get(addr, 0) + 1
            if first:
                t = f" (stream time {self.newest:.6g} s)" if math.isfinite(self.newest) else ""
                self._reports.append((
                    "warn", f"viewer {addr} fell behind: foxglove-sdk dropped its oldest queued messages{t}, more "
                            "than the backlog of its outbox (gmss live --backlog); its plots miss samples from here "
                            "on (reconnect for a complete view of the next event)"))

    def subscribed(self, client_id: int, channel_id: int) -> None:
        with self._lock:
            self._subscribers.setdefault(int(channel_id), set()).add(int(client_id))
            sent = self._sent.get(int(channel_id), 0)
            if sent:  # (a viewer connected but subscribed late, e.g. a panel opened later: said, not warned)
                topic = next((t for t, cid in list(self._ids.items()) if cid == int(channel_id)), "?")
                self._reports.append(("info", f"a viewer subscribed to {topic} after {sent} of its messages were "
                                              "sent: it does not get those"))

    def unsubscribed(self, client_id: int, channel_id: int) -> None:
        with self._lock:
            self._subscribers.get(int(channel_id), set()).discard(int(client_id))

    def subscription_refused(self, channel_id: str) -> None:
        """foxglove-sdk refused a viewer's subscription to ``channel_id`` as unknown: 0.30.3 sends a channel's
        advertisement before it registers the channel for subscriptions, so a fast viewer's subscription can
        arrive in between.  The channel is advertised again (:meth:`readvertise`)."""
        try:
            cid = int(channel_id)
        except ValueError:
            return
        with self._lock:
            self._refused.append(cid)

    def readvertise(self) -> int:
        """Advertise again (as a new channel, its held messages kept) every current channel a subscription to
        was refused; return how many (server loop)."""
        with self._lock:
            refused, self._refused = self._refused, []
        done = 0
        for cid in dict.fromkeys(refused):
            topic = next((t for t, (ch, _) in self.channels.items() if ch.id() == cid), None)
            if topic is None:
                continue  # an old channel: nothing to do
            ch, key = self.channels.pop(topic)
            held = self.pending.pop(topic, None)
            ch.close()  # first: a channel of the same topic and schema created while it is open would be this one
            new = self._channel(topic, key, *self._schemas[topic])
            p = self.pending.get(topic)
            if held is not None and p is not None:
                p.queue = held.queue + p.queue
            elif held is not None:  # (nobody connected any more) send what was held
                for data, stamp in held.queue:
                    new.log(data, log_time=stamp)
            done += 1
            self.readvertised += 1
            self._reports.append(("info", f"{topic}: advertised again (a viewer's subscription came before "
                                          "foxglove-sdk accepted it)"))
        return done

    def listener(self) -> Any:
        """A :class:`foxglove.websocket.ServerListener` feeding the subscriptions to this bridge."""
        bridge = self

        class _Listener:
            def on_subscribe(self, client: Any, channel: Any) -> None:
                bridge.subscribed(client.id, channel.id)

            def on_unsubscribe(self, client: Any, channel: Any) -> None:
                bridge.unsubscribed(client.id, channel.id)

        return _Listener()

    def log_handler(self, echo=None) -> logging.Handler:
        """A :class:`logging.Handler` for foxglove-sdk's records (logger ``foxglove``): viewers connecting and
        leaving, and dropped messages; records at WARNING and above go to ``echo(text)`` too."""
        bridge = self

        class _Handler(logging.Handler):
            def emit(self, record: logging.LogRecord) -> None:
                try:
                    text = record.getMessage()
                except Exception:  # noqa: BLE001
                    return
                if text.startswith("Started server on "):
                    bridge.logs_ok = True
                elif text.startswith("Registered client "):
                    bridge.viewer_connected(text.split()[-1])
                elif text.startswith("Unregistered client "):
                    bridge.viewer_disconnected(text.split()[-1])
                elif text.startswith("outbox for client ") and text.endswith(" full"):
                    bridge.viewer_dropped(text[len("outbox for client "):-len(" full")])
                elif "attempted to subscribe to unknown channel: " in text:
                    bridge.subscription_refused(text.rsplit(":", 1)[1].strip())
                elif record.levelno >= logging.WARNING and echo is not None:
                    if text.startswith("Dropping client ") and "handshake failed" in text:
                        text += (" (a client that does not offer the WebSocket subprotocol foxglove.sdk.v1, e.g. one "
                                 "offering only foxglove.websocket.v1: see gmss live --help)")
                    echo(f"foxglove-sdk: {text}")

        return _Handler(logging.INFO)

    # ------------------------------------------------------------------ holding new channels

    def _all_subscribed(self, channel_id: int) -> bool:
        with self._lock:
            if not self.logs_ok:
                return False  # viewers unknown: wait the whole subscribe_wait
            subs = self._subscribers.get(channel_id, set())
            return len(subs) >= len(self.viewers)

    def release(self, now: float | None = None) -> int:
        """Send the held messages of every channel that all viewers subscribed to or whose wait is over;
        return how many were sent."""
        now = self.clock() if now is None else now
        sent = 0
        for topic in list(self.pending):
            p = self.pending[topic]
            if now - p.since < self.subscribe_wait and not self._all_subscribed(p.channel.id()):
                continue
            del self.pending[topic]
            for data, stamp in p.queue:
                p.channel.log(data, log_time=int(stamp))
            if self.viewers:
                cid = p.channel.id()
                self._sent[cid] = self._sent.get(cid, 0) + len(p.queue)
            sent += len(p.queue)
        return sent

    def _channel(self, topic: str, key: tuple, name: str, text: bytes) -> Any:
        import foxglove

        have = self.channels.get(topic)
        if have is not None and have[1] == key:
            return have[0]
        if have is not None:  # other channels (another model or event): a new channel under the same topic
            old = self.pending.pop(topic, None)
            for data, stamp in old.queue if old is not None else ():
                old.channel.log(data, log_time=stamp)
            have[0].close()
        ch = foxglove.Channel(topic, schema=foxglove.Schema(name=name, encoding="ros2msg", data=text),
                              message_encoding="cdr", context=self.context)
        self.channels[topic] = (ch, key)
        self._schemas[topic] = (name, text)
        self._ids[topic] = ch.id()
        with self._lock:
            nobody = self.logs_ok and not self.viewers
        if not nobody:  # advertised now: its messages are held until the viewers subscribed (or the wait is over)
            self.pending[topic] = _Pending(ch, self.clock())
        return ch

    def _log(self, ch: Any, topic: str, data: bytes, stamp: int) -> None:
        p = self.pending.get(topic)
        if p is not None and p.channel is ch:
            p.queue.append((data, int(stamp)))
        else:
            ch.log(data, log_time=int(stamp))
            if self.viewers:  # (sent while a viewer was connected: one subscribing later misses it)
                cid = self._ids[topic]
                self._sent[cid] = self._sent.get(cid, 0) + 1
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _event_stamp(self) -> int:
        return int(self._ns(self.newest if math.isfinite(self.newest) else 0.0))

    def _ns(self, t: Any) -> Any:
        return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64) + (self.offset_ns or 0)

    # ------------------------------------------------------------------ continuity of what we received

    def _continuity(self, topic: str, t: np.ndarray) -> None:
        """Samples missing between the previous block of ``topic`` and this one (a forward jump of more than half
        a sample interval; a backward jump is a new pass or event)."""
        dt = float(t[1] - t[0]) if t.size >= 2 else (self._next[topic][1] if topic in self._next else 0.0)
        nxt = self._next.get(topic)
        if nxt is not None and nxt[1] > 0.0:
            expect, step = nxt
            if float(t[0]) > expect + 0.5 * step:
                missing = int(round((float(t[0]) - expect) / step))
                first = topic not in self.lost
                self.lost[topic] = self.lost.get(topic, 0) + missing
                self._reports.append((
                    "warn", f"{missing} samples of {topic} lost between t={expect - step:.9g} s and t={float(t[0]):.9g}"
                            f" s (received by the live view: its subscription queue overflowed (gmss live --queue), "
                            f"or the stream itself has the gap: see /diagnostics)"
                            + ("" if first else f"; {self.lost[topic]} so far")))
        if dt > 0.0:
            self._next[topic] = (float(t[-1]) + dt, dt)

    def event_info(self, text: str) -> None:
        """An ``/lv/event_info`` (JSON): a new event (another ``event_id``) starts its streams afresh, so a jump
        forward in time to its first sample is no loss."""
        from gmss_ros.nodes.stream import EventInfo

        info = EventInfo.from_json(text)
        if info is not None and info.event_id != self._event_id:
            self._event_id = info.event_id
            self._next.clear()

    def take_reports(self) -> list[tuple[str, str]]:
        """``(level, text)`` to report (``"info"`` / ``"warn"``), each once, in order."""
        with self._lock:
            out, self._reports = self._reports, []
        return out

    # ------------------------------------------------------------------ messages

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
        self._continuity(topic, t)
        names = ex.field_names(list(chans), topic)
        ch = self._channel(topic, tuple(chans), f"{ex.MSG_PACKAGE}/msg/{ex.BLOCK_TOPICS[topic]}",
                           ex.message_schema(f"gmss_ros live: one sample of {topic} ({ex.UNITS[topic]})",
                                      "".join(f"float64 {f}\n" for f in names)))
        st = self._ns(t)
        for s, m in zip(st.tolist(), ex.sample_messages(st, v)):
            self._log(ch, topic, m, s)
        if topic in _RESPONSES:
            self.newest = max(self.newest, float(t[-1]))

    def _bounds(self, raw: bytes, t: np.ndarray, v: np.ndarray, chans: list) -> None:
        try:
            labels, _ = ex.bound_columns(_topics.BOUNDS, chans)
        except ValueError:
            return
        names, idx, sgn = [], [], []
        for lab in labels:
            f = ex.field_name(lab)
            for kind, s in (("transient", 1.0), ("eq31", 1.0), ("eq32", 1.0), ("eq31", -1.0), ("eq32", -1.0)):
                names.append(f"{f}_{kind}" + ("_lower" if s < 0 else ""))
                idx.append(chans.index(f"{lab}.{kind}"))
                sgn.append(s)
        ch = self._channel(_topics.BOUNDS, tuple(chans), f"{ex.MSG_PACKAGE}/msg/GmssBounds",
                           ex.message_schema("gmss_ros live: running GMSS bounds (m/s^2) at the stream time they cover",
                                      "".join(f"float64 {f}\n" for f in names)))
        vals = v[:, idx] * np.asarray(sgn)
        st = self._ns(t)
        for s, m in zip(st.tolist(), ex.sample_messages(st, vals)):
            self._log(ch, _topics.BOUNDS, m, s)

    def envelope(self, raw: bytes) -> None:
        """A ``/gmss/envelope`` message: arrays per DOF, stamped at the newest response sample."""
        from gmss_ros.io.blocks import rosbags_typestore

        try:
            mat, labels = ex.decode_envelope(_topics.ENVELOPE, _topics.ENVELOPE, 0, raw, rosbags_typestore())
        except ValueError:
            return
        names = ex.field_names(labels, _topics.ENVELOPE)
        ch = self._channel(_topics.ENVELOPE, tuple(labels), f"{ex.MSG_PACKAGE}/msg/GmssEnvelope",
                           ex.message_schema("gmss_ros live: running SRS envelopes, m/s^2 vs Hz",
                                      "float64[] frequency_hz\n" + "".join(f"float64[] {f}\n" for f in names)))
        s = self._event_stamp()
        self._log(ch, _topics.ENVELOPE, ex.array_message(s, list(mat.T)), s)

    def diagnostics(self, topic: str, raw: bytes) -> None:
        """A ``DiagnosticArray`` (``/gmss/summary`` also as ``/gmss/table1`` numbers), restamped."""
        s = self._event_stamp()
        ch = self._channel(topic, ("diag",), "diagnostic_msgs/msg/DiagnosticArray",
                           ex.message_definition("diagnostic_msgs/msg/DiagnosticArray"))
        self._log(ch, topic, ex.restamp(bytes(raw), s), s)
        if topic != _topics.SUMMARY:
            return
        rows = ex.summary_numbers(bytes(raw))
        if not rows:
            return
        keys = [(lab, k) for lab in rows for k in ("transient_g", "bound_g", "ratio", "level")]
        names = [f"{ex.field_name(lab)}_{k}" for lab, k in keys]
        ch = self._channel("/gmss/table1", tuple(names), f"{ex.MSG_PACKAGE}/msg/GmssTable1",
                           ex.message_schema("gmss_ros live: Table 1 of /gmss/summary per output DOF (g; level 0 OK, "
                                      "1 WARN, 2 ERROR)", "".join(f"float64 {f}\n" for f in names)))
        v = np.array([[rows[lab][k] for lab, k in keys]])
        self._log(ch, "/gmss/table1", ex.sample_messages(np.array([s], dtype=np.int64), v)[0], s)


# --------------------------------------------------------------------------- the bridge in the ROS graph


def live_status(diagnostics: dict[str, dict[str, str]]) -> dict[str, str] | None:
    """The latest ``gmss_live: inputs`` key-values among ``diagnostics`` (status name -> key-values), or ``None``."""
    return diagnostics.get(STATUS_NAME)


def live_matched(diagnostics: dict[str, dict[str, str]], *, player: bool = False,
                 physical_force: bool = False) -> bool:
    """Whether a bridge's latest status shows it matched with coupling's and bounds' outputs (and, with
    ``player``, with the player's ``/lv/modal_force``, and ``/lv/force`` with ``physical_force``)."""
    st = live_status(diagnostics)
    if st is None:
        return False
    want = list(_NODE_OUTPUTS)
    if player:
        want.append(_topics.MODAL_FORCE)
        if physical_force:
            want.append(_topics.FORCE)

    def n(topic: str) -> int:
        try:
            return int(st.get(f"publishers {topic}") or 0)
        except ValueError:
            return 0

    return all(n(t) >= 1 for t in want) and n(_topics.DIAGNOSTICS) >= 2  # (coupling and bounds)


def bridges_in_graph(node: Any) -> int:
    """Subscriptions of ``/lv/modal_force`` that belong to a ``gmss live`` bridge (node :data:`LIVE_NODE`)."""
    try:
        infos = node.get_subscriptions_info_by_topic(_topics.MODAL_FORCE)
    except Exception:  # noqa: BLE001 - graph not ready
        return 0
    return sum(1 for i in infos if i.node_name == LIVE_NODE)


# --------------------------------------------------------------------------- the command


@dataclass(frozen=True)
class LiveOptions:
    """What ``gmss live`` serves (its command-line options; the defaults are the command's).

    Attributes
    ----------
    host : str
        Address to bind (loopback by default).
    port : int
        WebSocket port (0: any free port, printed).
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` of the pipeline (default: the exported one, else 0).
    duration : float
        Stop after this many s (0: until Ctrl-C).
    backlog : int
        Messages queued per viewer before foxglove-sdk drops the oldest (reported).
    queue : int
        Blocks per topic the bridge's subscriptions queue before the oldest is overwritten (reported).
    subscribe_wait : float
        Hold a new channel's messages up to this many s until every connected viewer subscribed to it.
    drain_timeout : float
        At the stop, keep serving up to this many s until every viewer received what is queued for it.
    """

    host: str = "127.0.0.1"
    port: int = 8765
    domain_id: int | None = None
    duration: float = 0.0
    backlog: int = DEFAULT_BACKLOG
    queue: int = DEFAULT_QUEUE
    subscribe_wait: float = DEFAULT_SUBSCRIBE_WAIT
    drain_timeout: float = DEFAULT_DRAIN


def _check(args: LiveOptions) -> int:
    from gmss_ros._domains import resolve_domain

    domain = resolve_domain(args.domain_id).domain_id  # --domain-id, else the exported one, else ROS's default 0
    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port {args.port}: must be 0..65535")
    if not 1 <= args.backlog <= 2**31 - 1:
        raise ValueError(f"--backlog {args.backlog}: must be >= 1")
    if not 1 <= args.queue <= 1_000_000:
        raise ValueError(f"--queue {args.queue}: must be 1..1000000")
    if not (0.0 <= args.subscribe_wait <= 3600.0):
        raise ValueError(f"--subscribe-wait {args.subscribe_wait}: must be 0..3600 s")
    if not (0.0 <= args.drain_timeout <= 3600.0):
        raise ValueError(f"--drain-timeout {args.drain_timeout}: must be 0..3600 s")
    return domain


def _sdk_logging(bridge: LiveBridge, say) -> None:
    """foxglove-sdk's Rust log records to ``bridge`` (viewers, drops), not to the terminal.

    The SDK forwards its records to Python's ``logging`` from its first ``set_log_level`` call on; its
    ``FOXGLOVE_LOG_LEVEL`` would override the INFO level the bridge needs, so it is lifted for that call and
    applied to what is echoed instead.
    """
    import foxglove

    user = os.environ.get("FOXGLOVE_LOG_LEVEL")
    logger = logging.getLogger("foxglove")
    logger.handlers[:] = [bridge.log_handler(say)]
    logger.setLevel(logging.INFO)
    logger.propagate = False
    root = logging.getLogger()
    if not root.handlers:
        root.addHandler(logging.NullHandler())  # (else set_log_level calls basicConfig: a stderr handler)
    if user is not None:
        del os.environ["FOXGLOVE_LOG_LEVEL"]
    try:
        foxglove.set_log_level(logging.INFO)
    finally:
        if user is not None:
            os.environ["FOXGLOVE_LOG_LEVEL"] = user


def run_live(options: LiveOptions | None = None) -> int:
    """``gmss live``: serve until Ctrl-C (or ``duration``); 0 on a clean stop.

    Raises
    ------
    ValueError
        An option out of range (named as the command's option), or the port cannot be bound.
    """
    args = options or LiveOptions()
    domain = _check(args)
    import foxglove
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    from gmss_ros.nodes.launch import ShutdownRequest

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    def say(text: str) -> None:
        print(f"[live] {text}", flush=True)

    fctx = foxglove.Context()
    bridge = LiveBridge(fctx, subscribe_wait=args.subscribe_wait)
    _sdk_logging(bridge, say)
    try:
        server = foxglove.start_server(name="gmss_ros live", host=args.host, port=args.port, context=fctx,
                                       server_listener=bridge.listener(), message_backlog_size=args.backlog)
    except Exception as exc:  # noqa: BLE001 - e.g. the port is taken
        raise ValueError(f"cannot serve on {args.host}:{args.port}: {exc}") from None
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(LIVE_NODE, context=ctx)
    viewer = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=args.queue, reliability=ReliabilityPolicy.RELIABLE)
    # latched topics: TRANSIENT_LOCAL like their publishers, a deep reader queue (every published message)
    latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    subs: dict[str, Any] = {}

    def sub(topic: str, qos: Any, fn) -> None:
        cls = _msg_cls(_topics.TOPICS[topic].msgtype)
        subs[topic] = node.create_subscription(cls, topic, fn, qos, raw=True)

    for t in _BLOCKS:
        sub(t, viewer, lambda raw, t=t: bridge.block(t, raw))
    sub(_topics.BOUNDS, latched, lambda raw: bridge.block(_topics.BOUNDS, raw))
    sub(_topics.ENVELOPE, latched, bridge.envelope)
    sub(_topics.SUMMARY, latched, lambda raw: bridge.diagnostics(_topics.SUMMARY, raw))
    sub(_topics.DIAGNOSTICS, _topics.DIAGNOSTICS_DEPTH, lambda raw: bridge.diagnostics(_topics.DIAGNOSTICS, raw))
    from std_msgs.msg import String

    node.create_subscription(String, _topics.EVENT_INFO, lambda msg: bridge.event_info(msg.data),
                             _topics.qos(_topics.EVENT_INFO))
    diag_pub = node.create_publisher(DiagnosticArray, _topics.DIAGNOSTICS, _topics.DIAGNOSTICS_DEPTH)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    say(f"serving ws://{args.host}:{server.port} (Foxglove: Open connection > Foxglove WebSocket; subprotocol "
        f"foxglove.sdk.v1); ROS_DOMAIN_ID={domain}; Ctrl-C stops")
    say("a player started by hand must count this server: -p wait_for_subscribers:=\"['/lv/modal_force:3', "
        "'/lv/force:1']\" (with coupling and bounds); gmss stand and gmss demo count it themselves")
    t_wait = time.monotonic() + 2.0
    while not bridge.logs_ok and time.monotonic() < t_wait:  # ("Started server on": from the server's thread)
        time.sleep(0.01)
    if not bridge.logs_ok:
        say("warning: foxglove-sdk's log records do not arrive: viewers cannot be counted (new channels are held "
            f"{args.subscribe_wait:g} s) and dropped messages cannot be reported")
    warned = {"any": False}

    def status() -> None:
        with bridge._lock:
            viewers, dropped = len(bridge.viewers), sum(bridge.dropped.values())
        lost = sum(bridge.lost.values())
        level = DiagnosticStatus.WARN if (dropped or lost) else DiagnosticStatus.OK
        text = (f"{viewers} viewer(s), {sum(bridge.counts.values())} messages served"
                + (f"; {dropped} drop(s) by foxglove-sdk (viewers fell behind)" if dropped else "")
                + (f"; {lost} samples lost by the bridge's subscriptions" if lost else ""))
        values = {f"publishers {t}": str(s.get_publisher_count() - (t == _topics.DIAGNOSTICS))  # (not our own)
                  for t, s in subs.items()}
        values.update(viewers=str(viewers), messages=str(sum(bridge.counts.values())), dropped=str(dropped),
                      lost_samples=str(lost))
        msg = DiagnosticArray(status=[DiagnosticStatus(level=level, name=STATUS_NAME, message=text,
                                                       hardware_id=LIVE_NODE,
                                                       values=[KeyValue(key=k, value=v) for k, v in values.items()])])
        msg.header.stamp = node.get_clock().now().to_msg()
        diag_pub.publish(msg)

    def report() -> None:
        for level, text in bridge.take_reports():
            if level == "warn":
                say(f"WARNING: {text}")
                server.publish_status(f"gmss live: {text}", foxglove.StatusLevel.Warning, id=_DROP_STATUS_ID)
                warned["any"] = True
                status()
            else:
                say(text)

    end = time.monotonic() + args.duration if args.duration > 0 else math.inf
    next_status = 0.0
    left: list[str] = []
    with ShutdownRequest() as shutdown:
        try:
            while not shutdown.event.is_set() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
                bridge.readvertise()
                bridge.release()
                report()
                if time.monotonic() >= next_status:
                    next_status = time.monotonic() + 1.0
                    status()
            with _StopNow() as now_:  # (a second Ctrl-C/SIGTERM ends the drains below, not the process)
                # the stop: what the DDS queues still hold is served first (at rate 0 the bridge is behind the
                # nodes when the final summary comes), until nothing arrived for 0.3 s (at most --drain-timeout)
                t_end = time.monotonic() + args.drain_timeout
                quiet_since, seen = time.monotonic(), -1
                while (time.monotonic() < t_end and time.monotonic() - quiet_since < 0.3
                       and not now_.is_set()):
                    executor.spin_once(timeout_sec=0.05)
                    bridge.readvertise()
                    bridge.release()
                    n = sum(bridge.counts.values())
                    if n != seen:
                        seen, quiet_since = n, time.monotonic()
                bridge.release(math.inf)
                report()
                executor.shutdown(timeout_sec=1.0)
                node.destroy_node()
                ctx.try_shutdown()
                left = _drain(server.port, max(0.0, t_end - time.monotonic()), say, now_)
        finally:
            if ctx.ok():  # (an error above)
                executor.shutdown(timeout_sec=1.0)
                node.destroy_node()
                ctx.try_shutdown()
            server.stop()
    with bridge._lock:
        dropped = dict(bridge.dropped)
    say(f"stopped; served {sum(bridge.counts.values())} messages ({bridge.counts})"
        + (f"; foxglove-sdk dropped messages of viewer(s) {sorted(dropped)}" if dropped else "")
        + (f"; WARNING: viewer(s) {left} still had messages queued (not delivered)" if left else "")
        + (f"; samples lost by the bridge: {bridge.lost}" if bridge.lost else ""))
    return 0


def _unsent(port: int) -> dict[str, int]:
    """Bytes not yet acknowledged by each viewer on TCP port ``port`` (``/proc/net/tcp*``: the established
    connections of the server; ``{}`` where ``/proc`` does not have them)."""
    out: dict[str, int] = {}
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(name, encoding="ascii") as fh:
                rows = fh.read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            f = row.split()
            if len(f) < 5 or f[3] != "01":  # ESTABLISHED
                continue
            local, remote = f[1].rsplit(":", 1), f[2].rsplit(":", 1)
            if int(local[1], 16) != port:
                continue
            h = remote[0]
            ip = ".".join(str(int(h[i:i + 2], 16)) for i in (6, 4, 2, 0)) if len(h) == 8 else h
            out[f"{ip}:{int(remote[1], 16)}"] = int(f[4].split(":")[0], 16)
    return out


class _StopNow:
    """While active, SIGINT/SIGTERM set an event (the stop's drains end) instead of ending the process."""

    def __enter__(self) -> threading.Event:
        import signal

        self.event = threading.Event()
        self._previous = {}
        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, lambda *_: self.event.set())
                              for sig in (signal.SIGINT, signal.SIGTERM)}
        return self.event

    def __exit__(self, *exc: Any) -> None:
        import signal

        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _drain(port: int, timeout: float, say, now_: threading.Event) -> list[str]:
    """At the stop: keep the server up until every viewer's connection has been idle (nothing unacknowledged)
    for 0.5 s -- foxglove-sdk's outboxes still hold what a slow viewer has not read, and stopping the server
    drops it -- for at most ``timeout`` s or until ``now_`` is set (a second Ctrl-C/SIGTERM).  Returns the
    viewers (addresses) that still had data then."""
    if not os.path.exists("/proc/net/tcp"):
        time.sleep(min(timeout, 0.5))
        return []
    end = time.monotonic() + timeout
    idle_since = time.monotonic()
    told = False
    while time.monotonic() < end and not now_.is_set():
        busy = {k: v for k, v in _unsent(port).items() if v}
        if busy:
            idle_since = time.monotonic()
            if not told:
                say(f"stopping: {len(busy)} viewer(s) still receiving; waiting up to {timeout:.0f} s "
                    "(--drain-timeout; Ctrl-C again stops now)")
                told = True
        elif time.monotonic() - idle_since >= 0.5:
            return []
        time.sleep(0.05)
    return sorted(k for k, v in _unsent(port).items() if v)


def _msg_cls(msgtype: str):
    import importlib

    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run_live())
