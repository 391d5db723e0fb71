"""Force-bag player node: replays ``/lv/modal_force`` (and ``/lv/force``) from a force bag.

Like ``ros2 bag play`` but for force bags (:mod:`gmss_ros.io.bag`), with
delivery guarantees suited to loads analysis: every sample is published exactly
once per pass, in order.

Topics
------
``/lv/modal_force``, ``/lv/force`` (``std_msgs/Float64MultiArray`` blocks, see
:mod:`gmss_ros.io.blocks`)
    RELIABLE + VOLATILE + KEEP_ALL.  ``/lv/force`` only when the bag has it; the
    two topics carry the same samples and block boundaries and block ``k`` of
    ``/lv/force`` is published right after block ``k`` of ``/lv/modal_force``.
``/lv/event_info`` (``std_msgs/String``, JSON)
    The bag's event metadata (sample rate, channels, units, source), latched, plus what
    this player plays: ``event_id`` (new at every start), ``first_sample_time_s`` and
    ``play_samples`` (first sample and samples per pass of the playback window),
    ``partial`` (empty for the whole record, else what ``start_offset``/``duration`` leave
    out) and ``loop``.  The consumers use it to tell at once when their stream does not
    start at the event's first sample, and to restart on a new event.
``/player/status`` (``std_msgs/String``, JSON)
    Latched (RELIABLE + TRANSIENT_LOCAL, depth 1).  Fields: ``state``
    (``waiting`` before the first block while the player waits for its subscribers and
    ``delay``, then ``playing``/``paused``/``done``), ``event`` (``waiting``, ``start``,
    ``progress``, ``pause``, ``resume``, ``step``, ``loop``, ``done``),
    ``bag``, ``bag_time`` (s, time of the last published sample, ``null``
    before the first), ``fraction`` (of the current pass), ``blocks_published``,
    ``samples_published`` (cumulative over loops), ``total_blocks``,
    ``total_samples`` (per pass), ``loop_count`` (completed passes), ``rate``,
    ``max_lateness_s`` (worst publication delay behind schedule).  Published on
    every event and at most every 0.1 s while playing.  The end-of-bag marker is
    ``state == event == "done"`` with the totals; with ``loop`` every wrap-around
    is marked by an ``event == "loop"`` status carrying the new ``loop_count``.
``/clock`` (``rosgraph_msgs/Clock``, when ``publish_clock``)
    Bag log time of each block's first sample, published just before the block
    (for ``use_sim_time`` consumers; it jumps back when looping).

Services (``std_srvs/Trigger``)
-------------------------------
``~/pause``, ``~/resume``, ``~/step`` (publish exactly one block while paused;
the response is sent after it was published).

Timing
------
Block ``k`` is published at ``t_anchor + (t_k - t_anchor_bag) / rate`` where the
anchor is the start instant (after ``delay`` and ``wait_for_subscribers``) and
is only moved by pause/resume/step or a ``rate`` change, so errors never
accumulate; a late block is published immediately and the schedule catches up.
``rate = 0`` publishes as fast as the subscribers take it.

Delivery guarantee
------------------
Publishers are RELIABLE + KEEP_ALL, so no block is ever overwritten before every
matched reliable subscription acknowledged it, and at most 4096 messages / 256 MB
are in flight (:class:`gmss_ros.nodes._common.AckWindow`): beyond that the
player waits (GIL released) until every subscription acknowledged everything.
A subscriber that cannot keep up therefore slows playback down instead of losing
blocks; if the DDS writer limit is hit anyway, ``publish`` times out without
storing the block and the same block is retried.  Subscribers that need every sample must use
RELIABLE + KEEP_ALL too (:func:`gmss_ros.nodes.topics.block_qos`):
DDS acknowledges receipt into the reader cache, not processing, and a KEEP_LAST
cache would overwrite blocks its callback has not taken yet.  Subscriptions
that match after a block was published do not get it (VOLATILE): list the
topics in ``wait_for_subscribers`` (default ``/lv/modal_force``: the player never
publishes into the void; ``['none']`` plays without waiting) to hold playback until
they are matched, for at most ``wait_timeout`` s (then the player exits with code 3);
with the default list, once the first is matched it waits until no further subscription
has matched for 3 s (a freshly started player discovers long-running nodes up to ~2.5 s
apart; an explicit list such as ``['/lv/modal_force:2']`` starts as soon as it is met),
and in all cases until the matched subscribers acknowledged ``/lv/event_info`` (for
the player's own topics this is the DDS-level match of its publisher;
``topic:N`` waits for N subscriptions, e.g. ``/lv/modal_force:2`` for coupling
and bounds).  A subscription's own view of the match (``get_publisher_count()``)
can be ahead of the player's, so it does not prove that the player will deliver
to it.  In addition, before the first block after a start, resume or step, the
player waits up to 2 s until its block publishers are DDS-matched with every
subscription the ROS graph lists for their topics.  Before exiting, the player
waits (up to 30 s, :data:`FINAL_ACK_TIMEOUT`) until every subscription is matched and acknowledged all data.

Known limit (Fast DDS, Jazzy): a subscription in the *same process* (another
``Context``) is served by intraprocess delivery, where "acknowledged" means
"stored in the reader cache" and samples a full reader cache (5000 samples,
the Fast DDS default resource limit) rejected are never redelivered: an
in-process subscriber more than ~5000 blocks behind stalls playback (a warning
is logged after 5 s).  Across processes the reliable protocol redelivers them
and the guarantee holds (tested with a stalled subscriber).  Run consumers in
their own process, keep in-process ones ahead of ~5000 blocks, or disable
intraprocess delivery with a Fast DDS XML profile
(``<library_settings><intraprocess_delivery>OFF</intraprocess_delivery>``, via
``FASTRTPS_DEFAULT_PROFILES_FILE``).

Exit codes (``main``)
---------------------
0 at the end of the bag (never with ``loop``) or after SIGINT/SIGTERM; 2 for a
missing/corrupt bag, a bag without ``/lv/modal_force`` or an invalid parameter
(one ``ERROR`` log line, nothing published); 3 when the subscribers of
``wait_for_subscribers`` did not appear within ``wait_timeout`` (one ``ERROR`` line,
no block published); 1 on an unexpected error.
"""
from __future__ import annotations

import json
import math
import threading
import time
import uuid
from typing import Any

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from gmss_ros._paths import EXAMPLE_BAG, default_bag  # EXAMPLE_BAG: re-exported (defined in _paths)
from gmss_ros.io.bag import ForceBag, read_force_bag
from gmss_ros.io.blocks import encode_block_cdr
from gmss_ros.nodes import topics
from gmss_ros.nodes._common import (
    EXIT_FAILURE,
    EXIT_OK,
    AckWindow,
    NodeConfigError,
    declare_parameters,
    publish_with_backpressure,
    run_node,
    trace,
    wait_all_acked,
)
from gmss_ros.nodes.topics import EVENT_INFO as EVENT_INFO_TOPIC, FORCE as FORCE_TOPIC
from gmss_ros.nodes.topics import MODAL_FORCE as MODAL_FORCE_TOPIC
from gmss_ros.nodes._params import PLAYER
from gmss_ros.nodes.playback import Playback
from gmss_ros.nodes._startup import ShutdownRequest, launch
from gmss_ros.nodes.discovery_hint import discovery_hint, other_nodes

__all__ = ["EXAMPLE_BAG", "STATUS_TOPIC", "CLOCK_TOPIC", "EXIT_NO_SUBSCRIBER", "default_bag_path", "Player", "main", "run"]

STATUS_TOPIC = topics.STATUS
CLOCK_TOPIC = topics.CLOCK
#: Minimum interval between two "progress" status messages (s).
STATUS_PERIOD = 0.1
#: How long the player waits for acknowledgements of its last messages before exiting (s).  Longer than Fast
#: DDS's 20-s participant lease: a subscriber behind a network outage is waited for as long as DDS keeps it
#: matched (10 s lost the blocks of a 12-s outage that the lease still covered: bench/bench_multihost.py); a
#: dead subscriber's host is dropped at the lease's end, and the player exits then.
FINAL_ACK_TIMEOUT = 30.0
#: Exit code when the required subscribers did not appear within ``wait_timeout``.
EXIT_NO_SUBSCRIBER = 3
#: With the default ``wait_for_subscribers``: after the first match, wait until no new subscription matched
#: for this long (s).  Measured with Fast DDS on one host (LOCALHOST): a new participant matched the second
#: of two long-running subscribers up to 2.4 s after the first (half the starts: ~0.01 s, then ~2 s).
SETTLE_TIME = 3.0
#: ... but at most this long (s).
SETTLE_MAX = 8.0
_MAX = 1e9  # upper bound of the open-ended double ranges


def _parse_wait_for(entries: list[str]) -> list[tuple[str, int]]:
    """Parse ``wait_for_subscribers`` entries ``topic`` / ``topic:N`` into ``(topic, N)``."""
    if [e.strip().lower() for e in entries] == ["none"]:
        return []
    out = []
    for entry in entries:
        topic, sep, count = entry.strip().rpartition(":") if ":" in entry else (entry.strip(), "", "1")
        try:
            n = int(count)
        except ValueError:
            n = 0
        if not topic or n < 1:
            raise NodeConfigError(
                f"parameter 'wait_for_subscribers': bad entry {entry!r} (expected 'topic' or 'topic:N' with N >= 1)"
            )
        out.append((topic, n))
    return out


def default_bag_path() -> str:
    """Return the example bag: the installed share directories first, else the source tree's ``bags/``
    (:func:`gmss_ros._paths.default_bag`)."""
    return default_bag()


class Player(Node):
    """Plays a force bag; see the module docstring for topics, services and guarantees.

    Parameters
    ----------
    node_name : str
        Node name (default ``player``).
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    Raises
    ------
    FileNotFoundError, gmss_ros.io.bag.BagError, NodeConfigError
        Missing/corrupt bag, bag without ``/lv/modal_force``, empty playback
        window; raised before any publisher exists, so nothing is published.
    rclpy.exceptions.ParameterException
        Parameter override of the wrong type or out of range.

    Attributes
    ----------
    finished : threading.Event
        Set when playback ended (end of bag, stop or error).
    exit_code : int
        0 after a normal end or stop, 1 if the playback thread failed, 3
        (:data:`EXIT_NO_SUBSCRIBER`) if the required subscribers did not appear.
    """

    def __init__(self, node_name: str = "player", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._thread: threading.Thread | None = None
        try:
            self._setup(node_name)
        except BaseException:
            Node.destroy_node(self)  # a half-built node must not linger in the graph
            raise

    def _setup(self, node_name: str) -> None:
        prm = declare_parameters(self, PLAYER)
        bag_path, start_offset, duration = prm["bag"], prm["start_offset"], prm["duration"]
        self._delay, self._wait_timeout = prm["delay"], prm["wait_timeout"]
        if not bag_path:
            raise NodeConfigError("parameter 'bag' is empty: give a force bag directory or .mcap file")
        self._wait_topics = _parse_wait_for(prm["wait_for_subscribers"])

        # Load and validate everything before creating any publisher: bad input publishes nothing.
        self._bag: ForceBag = read_force_bag(bag_path)  # CRCs and the force-event rule checked here
        if self._bag.integrity_notice:
            self.get_logger().warning(self._bag.integrity_notice)
        try:
            self._blocks = list(
                self._bag.blocks(start_offset=start_offset, duration=duration, block_size=prm["block_size"] or None)
            )
            self._play = Playback(self._blocks, prm["rate"], prm["loop"], prm["start_paused"])
        except ValueError as exc:
            raise NodeConfigError(str(exc)) from None
        self._stop = self._play.stopped
        self.finished = threading.Event()
        self.exit_code = EXIT_OK
        self._status_lock = threading.Lock()
        self._last_status = 0.0
        self._make_publishers(prm["publish_clock"])

        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_service(Trigger, "~/pause", self._service(self._play.pause, "pause"))
        self.create_service(Trigger, "~/resume", self._service(self._play.resume, "resume"))
        self.create_service(Trigger, "~/step", self._service(self._play.step, None))

        self._pub_info.publish(String(data=json.dumps(self._event_info(start_offset, duration), sort_keys=True)))
        self._publish_status("waiting")
        rate = self._bag.sample_rate
        self.get_logger().info(
            f"playing {bag_path}: {len(self._blocks)} blocks, {self._play.total_samples} samples"
            + (f" at {rate:.6g} Hz" if rate else "")
            + f", rate {self._play.rate:g}"
            + (", /lv/force" if self._pub_force else "")
            + (", loop" if self._play.loop else "")
        )
        self._thread = threading.Thread(target=self._run, name=f"{node_name}_playback", daemon=True)
        self._thread.start()

    def _make_publishers(self, publish_clock: bool) -> None:
        qos = topics.qos
        self._pub_modal = self.create_publisher(Float64MultiArray, MODAL_FORCE_TOPIC, qos(MODAL_FORCE_TOPIC))
        self._pub_force = (self.create_publisher(Float64MultiArray, FORCE_TOPIC, qos(FORCE_TOPIC))
                           if self._bag.physical_force is not None else None)
        self._pub_status = self.create_publisher(String, STATUS_TOPIC, qos(STATUS_TOPIC))
        self._pub_info = self.create_publisher(String, EVENT_INFO_TOPIC, qos(EVENT_INFO_TOPIC))
        self._pub_clock = self.create_publisher(Clock, CLOCK_TOPIC, qos(CLOCK_TOPIC)) if publish_clock else None
        self._window = AckWindow([self._pub_modal, self._pub_force])
        self._own_publishers = {
            p.topic_name: p
            for p in (self._pub_modal, self._pub_force, self._pub_status, self._pub_info, self._pub_clock) if p
        }

    def _event_info(self, start_offset: float, duration: float) -> dict[str, Any]:
        """``/lv/event_info``: the bag's metadata plus the playback window (see the module docstring)."""
        info = dict(self._bag.metadata)
        first, last = self._blocks[0], self._blocks[-1]
        n = self._play.total_samples
        partial = ""
        if n != self._bag.times.shape[0]:
            partial = (f"partial replay: t={float(first.times[0]):.9g}..{float(last.times[-1]):.9g} s of "
                       f"{float(self._bag.times[0]):.9g}..{float(self._bag.times[-1]):.9g} s "
                       f"(start_offset={start_offset:g} s, duration={duration:g} s)")
        info.update(event_id=uuid.uuid4().hex, first_sample_time_s=float(first.times[0]), play_samples=int(n),
                    partial=partial, loop=self._play.loop)
        return info

    # ----------------------------------------------------------------- public helpers

    @property
    def bag(self) -> ForceBag:
        """The loaded bag."""
        return self._bag

    @property
    def total_samples(self) -> int:
        """Samples per pass (after ``start_offset``/``duration``)."""
        return self._play.total_samples

    @property
    def total_blocks(self) -> int:
        """Blocks per pass."""
        return len(self._blocks)

    def stop(self, timeout: float = 5.0) -> None:
        """Stop playback and join the playback thread."""
        self._play.stop()
        if self._thread is not None and self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def wait_all_acked(self, timeout: float = FINAL_ACK_TIMEOUT, stop: threading.Event | None = None) -> bool:
        """Wait until every subscription acknowledged all published data.

        "Every" means: each of the player's publishers is DDS-matched with at
        least as many subscriptions as the ROS graph lists for its topic (the
        writer side of discovery can lag the reader side, and a latched status
        must not be lost by exiting before the match) and all of them
        acknowledged everything.  Acknowledgements of the last messages may wait
        for the next DDS heartbeat (up to ~3 s with Fast DDS defaults).
        """
        pubs = list(self._own_publishers.items())
        deadline = time.monotonic() + timeout
        while True:
            unmatched = [name for name, p in pubs if p.get_subscription_count() < self.count_subscribers(name)]
            remaining = deadline - time.monotonic()
            if not unmatched:
                return wait_all_acked([p for _, p in pubs], max(0.0, remaining), stop=stop)
            if remaining <= 0.0 or (stop is not None and stop.is_set()):
                return False
            time.sleep(0.01)

    def destroy_node(self) -> None:
        """Stop the playback thread, then destroy the node."""
        self.stop()
        super().destroy_node()

    # ----------------------------------------------------------------- status, parameters, services

    def _publish_status(self, event: str) -> None:
        with self._status_lock:
            payload = self._play.status(event)
            payload["bag"] = str(self._bag.path)
            self._pub_status.publish(String(data=json.dumps(payload)))
            self._last_status = time.monotonic()

    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "rate":
                value = float(p.value)
                if not (math.isfinite(value) and value >= 0.0):
                    return SetParametersResult(successful=False, reason="rate must be a finite number >= 0")
                self._play.set_rate(value)
        return SetParametersResult(successful=True)

    def _service(self, command, event: str | None):
        """A ``std_srvs/Trigger`` callback running a :class:`Playback` command (status ``event`` on success)."""
        def callback(request, response):
            state_before = self._play.state
            response.success, response.message = command()
            if response.success and event is not None and self._play.state != state_before:
                self._publish_status(event)
            return response
        return callback

    # ----------------------------------------------------------------- subscribers

    def _wait_before_start(self) -> bool:
        """Wait for the required subscribers (bounded by ``wait_timeout``), then ``delay``.

        Returns False if stopped meanwhile or the timeout passed (then ``exit_code`` is
        :data:`EXIT_NO_SUBSCRIBER`).
        """
        if self._wait_topics:
            logged = False
            t_start = time.monotonic()
            while not self._stop.is_set():
                missing = [f"{t}:{n}" for t, n in self._wait_topics if self._subscriber_count(t) < n]
                if not missing:
                    break
                if not logged:
                    self.get_logger().info(f"waiting for subscribers on {missing} (wait_timeout {self._wait_timeout:g} s)")
                    logged = True
                if self._wait_timeout > 0.0 and time.monotonic() - t_start > self._wait_timeout:
                    self.exit_code = EXIT_NO_SUBSCRIBER
                    self.get_logger().error(
                        f"no subscriber on {missing} after {self._wait_timeout:g} s: {discovery_hint(other_nodes(self))} "
                        "(or set wait_for_subscribers:=['none'] to play anyway); nothing was published"
                    )
                    return False
                self._stop.wait(0.02)
            else:
                return False
            if self._wait_topics == [(MODAL_FORCE_TOPIC, 1)]:  # the default: how many consumers is unknown
                self._settle()
        if self._delay > 0.0 and self._stop.wait(self._delay):
            return False
        return not self._stop.is_set()

    def _settle(self) -> None:
        """Wait until no new subscription matched the block publishers for :data:`SETTLE_TIME` (bounded).

        The first match does not mean that every subscriber of the stand is matched yet:
        discovery of the other long-running nodes can follow seconds later.
        """
        pubs = [p for p in (self._pub_modal, self._pub_force) if p is not None]
        names = [p.topic_name for p in pubs]

        def counts() -> tuple:
            return tuple(p.get_subscription_count() for p in pubs) + tuple(self.count_subscribers(n) for n in names)

        t0 = last_change = time.monotonic()
        seen = counts()
        while not self._stop.is_set():
            now = time.monotonic()
            if now - last_change >= SETTLE_TIME or now - t0 >= SETTLE_MAX:
                return
            self._stop.wait(0.02)
            c = counts()
            if c != seen:
                seen, last_change = c, time.monotonic()

    def _await_graph_matches(self, timeout: float = 2.0) -> None:
        """Wait (bounded) until the block publishers matched every subscription the ROS graph lists,
        and the event announcement reached every matched subscriber."""
        pubs = [(p.topic_name, p) for p in (self._pub_modal, self._pub_force, self._pub_info) if p is not None]
        deadline = time.monotonic() + timeout
        while not self._stop.is_set():
            lagging = [name for name, p in pubs if p.get_subscription_count() < self.count_subscribers(name)]
            if not lagging:
                # the event announcement is in every consumer's queue before the first block
                wait_all_acked([self._pub_info], max(0.0, deadline - time.monotonic()), stop=self._stop)
                return
            if time.monotonic() >= deadline:
                self.get_logger().warning(
                    f"publishing although subscriptions listed in the ROS graph on {lagging} are not matched "
                    f"after {timeout:g} s (incompatible QoS?)"
                )
                return
            self._stop.wait(0.01)

    def _subscriber_count(self, topic: str) -> int:
        try:
            name = self.resolve_topic_name(topic)
        except Exception:  # noqa: BLE001 - invalid name: fall back to the literal
            name = topic
        pub = self._own_publishers.get(name)
        if pub is not None:
            return pub.get_subscription_count()  # DDS-level match of our own writer
        return self.count_subscribers(name)

    # ----------------------------------------------------------------- playback thread

    def _publish_block(self, k: int) -> bool:
        blk = self._blocks[k]
        if not self._window.admit(self._stop, on_stall=self._log_stall):
            return False
        if self._pub_clock is not None:
            ns = blk.log_time_ns
            self._pub_clock.publish(Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
        for pub, data, channels in ((self._pub_modal, blk.modal_force, self._bag.channels),
                                    (self._pub_force, blk.physical_force, self._bag.physical_channels)):
            if pub is None:
                continue
            raw = encode_block_cdr(blk.times, data, channels)  # serialized: no message object
            ok = publish_with_backpressure(pub, raw, context=self.context, stop=self._stop,
                                           on_retry=self._log_backpressure)
            self._window.sent(len(raw))
            if not ok:
                return False
        return True

    def _log_stall(self, waited: float) -> None:
        self.get_logger().warning(
            f"subscribers have not acknowledged published blocks for {waited:.1f} s; playback is held "
            "(a stalled subscriber, or an in-process one more than 5000 blocks behind: see the player docs)"
        )

    def _log_backpressure(self, attempt: int) -> None:
        if attempt == 1:
            self.get_logger().debug("DDS writer full: retrying the same block")

    def _run(self) -> None:
        play = self._play
        try:
            if not self._wait_before_start():
                return
            self._await_graph_matches()
            play.start()
            self._publish_status("start")
            while (item := play.next_block()) is not None:
                if item.wrapped:
                    self._publish_status("loop")
                if play.take_resync():
                    self._await_graph_matches()
                if not self._publish_block(item.index):
                    break
                published = time.monotonic()
                trace("pub %d due %r", item.index, item.due)  # the bench hook (monotonic s; due None at rate 0)
                play.published(item.index, published, item.due)
                if item.stepping:
                    self._publish_status("step")
                elif published - self._last_status >= STATUS_PERIOD:
                    self._publish_status("progress")
            if play.state == "done":
                self._publish_status("done")
                w = self._window
                self.get_logger().info(
                    f"done: {play.blocks_published} blocks, {play.samples_published} samples published"
                    + (f" (held {w.waits}x for acknowledgements, {w.wait_time:.2f} s)" if w.waits else "")
                )
        except Exception as exc:  # noqa: BLE001 - report and exit non-zero
            if self._stop.is_set() or not self.context.ok():
                return  # shutting down: publishers may already be gone
            self.exit_code = EXIT_FAILURE
            self.get_logger().error(f"playback failed: {type(exc).__name__}: {exc}")
        finally:
            self.finished.set()
            play.finish()


def _finish(node: Player, shutdown: threading.Event) -> int:
    """After the end of the bag: let reliable subscribers acknowledge everything, then exit."""
    if node.exit_code == EXIT_NO_SUBSCRIBER:
        return node.exit_code  # nothing was published: nothing to acknowledge
    if not node.wait_all_acked(FINAL_ACK_TIMEOUT, stop=shutdown) and not shutdown.is_set():
        node.get_logger().warning(
            f"exiting although some subscriptions listed in the ROS graph were not matched or did not "
            f"acknowledge all data within {FINAL_ACK_TIMEOUT:g} s (incompatible QoS, or a subscriber's host "
            "unreachable: network down? Those subscribers miss the unacknowledged blocks)"
        )
    return node.exit_code


def main(args: list[str] | None = None) -> int:
    """Console entry point ``player`` (``ros2 run gmss_ros player --ros-args -p bag:=...``); ``--help`` for usage."""
    return launch("player", args)


def run(argv: list[str], shutdown: ShutdownRequest | None = None) -> int:
    """Run the player process on the command line ``argv`` (after :func:`gmss_ros.nodes._startup.launch`)."""
    return run_node(
        lambda ctx: Player(context=ctx),
        name="player",
        args=argv,
        done=lambda node: node.finished.is_set(),
        finish=_finish,
        shutdown=shutdown,
    )


if __name__ == "__main__":
    raise SystemExit(main())
