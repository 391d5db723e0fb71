"""Player node: replays ``/lv/modal_force`` (and ``/lv/force``) from a force bag, every sample exactly once.

Like ``ros2 bag play`` for force bags (:mod:`gmss_ros.io.bag`), with the delivery guarantees of a loads analysis:
RELIABLE + KEEP_ALL publishers, a bounded window of unacknowledged blocks (:class:`~gmss_ros.nodes._common.AckWindow`),
no block before the required subscribers matched.  The schedule (rate, pause/resume/step, loops) is
:class:`~gmss_ros.nodes.playback.Playback`'s; this module publishes and waits for the ROS graph.

Topics and services (docs/nodes.md, "player": parameters, timing, delivery guarantee, exit codes):

* pub ``/lv/modal_force``, ``/lv/force`` -- force blocks, N (``/lv/force`` when the bag has it)
* pub ``/lv/event_info`` -- the bag's metadata and the playback window, event id (JSON, latched)
* pub ``/player/status`` -- state, progress and the end-of-bag marker (JSON, latched)
* pub ``/clock`` -- bag time, with ``publish_clock``
* srv ``~/pause``, ``~/resume``, ``~/step`` -- ``std_srvs/Trigger``
"""
from __future__ import annotations

import json
import math
import threading
import time
from typing import Any

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from gmss_ros import exit_codes
from gmss_ros._paths import EXAMPLE_BAG, default_bag as default_bag_path  # noqa: F401 - EXAMPLE_BAG re-exported
from gmss_ros.io.bag import ForceBag, read_force_bag
from gmss_ros.io.blocks import encode_block_cdr
from gmss_ros.nodes import topics
from gmss_ros.nodes._common import (EXIT_FAILURE, EXIT_OK, AckWindow, NodeConfigError, declare_parameters, run_node,
                                    wait_all_acked)
from gmss_ros.nodes.discovery_hint import discovery_hint, other_nodes
from gmss_ros.nodes.graph_wait import FINAL_ACK_TIMEOUT, GraphWait
from gmss_ros.nodes.launch import ShutdownRequest, launch
from gmss_ros.nodes.params import PLAYER
from gmss_ros.nodes.playback import Playback, event_announcement, parse_wait_for
from gmss_ros.nodes.runtime import trace
from gmss_ros.nodes.subscriber_states import SubscriberStates
from gmss_ros.nodes.topics import EVENT_INFO as EVENT_INFO_TOPIC, FORCE as FORCE_TOPIC, MODAL_FORCE as MODAL_FORCE_TOPIC

__all__ = ["STATUS_TOPIC", "CLOCK_TOPIC", "EXIT_NO_SUBSCRIBER", "FINAL_ACK_TIMEOUT", "default_bag_path", "Player",
           "main", "run"]

STATUS_TOPIC, CLOCK_TOPIC = topics.STATUS, topics.CLOCK
#: Minimum interval between two "progress" status messages (s).
STATUS_PERIOD = 0.1
#: Exit code when the required subscribers did not appear within ``wait_timeout``.
EXIT_NO_SUBSCRIBER = exit_codes.PLAYER_WAIT_TIMEOUT


class Player(Node):
    """Plays a force bag (module docstring); ``node_name`` default ``player``, ``**kwargs`` to :class:`rclpy.node.Node`.

    Raises ``FileNotFoundError``, :class:`gmss_ros.io.bag.BagError` or ``NodeConfigError`` for a missing/corrupt bag,
    one without ``/lv/modal_force`` or an empty playback window, before any publisher exists (nothing is published);
    rclpy's ``ParameterException`` for an override of the wrong type or out of range.  Attributes: ``finished``
    (``threading.Event``, set when playback ended: end of bag, stop or error) and ``exit_code`` (0 after a normal end
    or stop, 1 if the playback thread failed, :data:`EXIT_NO_SUBSCRIBER` if the required subscribers did not appear).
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
        self._wait_topics = parse_wait_for(prm["wait_for_subscribers"])

        # Load and validate everything before creating any publisher: bad input publishes nothing.
        self._bag: ForceBag = read_force_bag(bag_path)  # CRCs and the force-event rule checked here
        if self._bag.integrity_notice:
            self.get_logger().warning(self._bag.integrity_notice)
        try:
            self._blocks = list(self._bag.blocks(start_offset=start_offset, duration=duration,
                                                 block_size=prm["block_size"] or None))
            self._play = Playback(self._blocks, prm["rate"], prm["loop"], prm["start_paused"])
        except ValueError as exc:
            raise NodeConfigError(str(exc)) from None
        self._stop = self._play.stopped
        self.finished = threading.Event()
        self.exit_code = EXIT_OK
        self._status_lock = threading.Lock()
        self._last_status = 0.0
        self._make_publishers(prm["publish_clock"])
        self._graph = GraphWait(self._subscriber_count, self.count_subscribers, self._stop, managed=SubscriberStates(self))

        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_service(Trigger, "~/pause", self._service(self._play.pause, "pause"))
        self.create_service(Trigger, "~/resume", self._service(self._play.resume, "resume"))
        self.create_service(Trigger, "~/step", self._service(self._play.step, None))

        info = event_announcement(self._bag.metadata, self._blocks, self._bag.times, start_offset, duration,
                                  self._play.loop)
        self._pub_info.publish(String(data=json.dumps(info, sort_keys=True)))
        self._publish_status("waiting")
        rate = self._bag.sample_rate
        self.get_logger().info(f"playing {bag_path}: {len(self._blocks)} blocks, {self._play.total_samples} samples"
                               + (f" at {rate:.6g} Hz" if rate else "") + f", rate {self._play.rate:g}"
                               + (f", {FORCE_TOPIC}" if self._pub_force else "") + (", loop" if self._play.loop else ""))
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
        self._own_publishers = {p.topic_name: p for p in (self._pub_modal, self._pub_force, self._pub_status,
                                                          self._pub_info, self._pub_clock) if p}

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
        """Wait until each publisher is DDS-matched with every subscription the ROS graph lists for its topic (the
        writer's side of discovery can lag the reader's; a latched status must not be lost by exiting before the
        match) and all of them acknowledged everything (the last acknowledgements may wait for a DDS heartbeat)."""
        pubs = list(self._own_publishers.values())
        return self._graph.until_acked(list(self._own_publishers), timeout,
                                       lambda remaining: wait_all_acked(pubs, remaining, stop=stop), stop)

    def destroy_node(self) -> None:
        """Stop the playback thread, then destroy the node."""
        self.stop()
        super().destroy_node()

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

    def _wait_before_start(self) -> bool:
        """Wait for the required subscribers, then ``delay`` (:meth:`GraphWait.before_start`); False if stopped
        meanwhile or the timeout passed (then ``exit_code`` is :data:`EXIT_NO_SUBSCRIBER`)."""
        default = self._wait_topics == [(MODAL_FORCE_TOPIC, 1)]  # how many consumers is unknown: settle
        ok = self._graph.before_start(self._wait_topics, self._wait_timeout,
                                      [p.topic_name for p in (self._pub_modal, self._pub_force) if p] if default else None,
                                      self._delay, self.get_logger(), lambda: discovery_hint(other_nodes(self)))
        if ok is False:
            self.exit_code = EXIT_NO_SUBSCRIBER
        return bool(ok)

    def _await_graph_matches(self) -> None:
        """Until the block publishers matched the graph's subscriptions and the event announcement reached them."""
        self._graph.before_blocks([p.topic_name for p in (self._pub_modal, self._pub_force, self._pub_info) if p],
                                  lambda remaining: wait_all_acked([self._pub_info], remaining, stop=self._stop),
                                  self.get_logger())

    def _subscriber_count(self, topic: str) -> int:
        try:
            name = self.resolve_topic_name(topic)
        except Exception:  # noqa: BLE001 - invalid name: fall back to the literal
            name = topic
        pub = self._own_publishers.get(name)
        if pub is not None:
            return pub.get_subscription_count()  # DDS-level match of our own writer
        return self.count_subscribers(name)

    def _publish_block(self, k: int) -> bool:
        blk = self._blocks[k]
        ns = blk.log_time_ns
        messages = [] if self._pub_clock is None else [
            (self._pub_clock, Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))]
        messages += [(pub, encode_block_cdr(blk.times, data, channels))  # serialized: no message object
                     for pub, data, channels in ((self._pub_modal, blk.modal_force, self._bag.channels),
                                                 (self._pub_force, blk.physical_force, self._bag.physical_channels))
                     if pub is not None]
        return self._window.publish(messages, context=self.context, stop=self._stop, on_stall=self._log_stall,
                                    on_retry=self._retrying)

    def _log_stall(self, waited: float) -> None:
        self.get_logger().warning(f"subscribers have not acknowledged published blocks for {waited:.1f} s; playback "
                                  "is held (a stalled subscriber, or an in-process one more than 5000 blocks behind: "
                                  "see the player docs)")

    def _retrying(self, attempt: int) -> None:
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
                self.get_logger().info(f"done: {play.blocks_published} blocks, {play.samples_published} samples "
                                       "published" + (f" (held {w.waits}x for acknowledgements, {w.wait_time:.2f} s)"
                                                      if w.waits else ""))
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
        node.get_logger().warning(f"exiting although some subscriptions listed in the ROS graph were not matched or "
                                  f"did not acknowledge all data within {FINAL_ACK_TIMEOUT:g} s (incompatible QoS, or "
                                  "a subscriber's host unreachable: network down? Those subscribers miss the "
                                  "unacknowledged blocks)")
    return node.exit_code


def main(args: list[str] | None = None) -> int:
    """Console entry point ``player`` (``ros2 run gmss_ros player --ros-args -p bag:=...``); ``--help`` for usage."""
    return launch("player", args)


def run(argv: list[str], shutdown: ShutdownRequest | None = None) -> int:
    """Run the player process on the command line ``argv`` (after :func:`gmss_ros.nodes.launch.launch`)."""
    return run_node(lambda ctx: Player(context=ctx), name="player", args=argv, done=lambda node: node.finished.is_set(),
                    finish=_finish, shutdown=shutdown)


if __name__ == "__main__":
    raise SystemExit(main())
