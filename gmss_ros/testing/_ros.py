"""An isolated rclpy context on a leased ROS domain id, and collectors of what the nodes publish.

:class:`RosEnv` is what the ``ros_env`` fixture of the pytest plugin (:mod:`gmss_ros.testing.plugin`)
gives each test:

- its own ``rclpy.Context`` and ``SingleThreadedExecutor``, on a ROS domain id leased exclusively with the
  same lock files as ``gmss demo`` (:mod:`gmss_ros._domains`: per-user directory, exclusively created,
  flock-ed), so concurrent pytest runs on one machine never share a domain; the ids
  (:func:`gmss_ros._domains.domain_range_for_tests`): ``GMSS_TEST_DOMAINS`` (``LO-HI`` or one id; the pytest
  option ``--ros-domains`` sets it), else an exported ``ROS_DOMAIN_ID`` (that id only: tests then wait for each
  other, up to :data:`LEASE_WAIT` s), else ``[DOMAIN_MIN, DOMAIN_MAX]`` = 120..229;
  ``subprocess_env()`` is the environment of a child process joining it;
- ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (set by :func:`isolate_environment` before the context is
  created: no multicast on the network); ``ROS_LOG_DIR`` is left as exported (ROS's default otherwise);
- teardown (:meth:`RosEnv.close`) destroys every node created through (or registered with) the environment,
  shuts the executor and the context down and releases the lease.

Usage::

    def test_something(ros_env):
        col = ros_env.collector("/lv/modal_force")
        ...
        assert ros_env.spin_until(lambda: len(col) >= 3, timeout=5.0)
"""
from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


def isolate_environment(log_dir: str | os.PathLike | None = None) -> None:
    """``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` for this process and the node processes it starts, and
    ``ROS_LOG_DIR=log_dir`` (created) when given (else the exported one, or ROS's default ``~/.ros/log``)."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if log_dir is not None:
        os.environ["ROS_LOG_DIR"] = str(log_dir)
    if os.environ.get("ROS_LOG_DIR"):
        Path(os.environ["ROS_LOG_DIR"]).mkdir(parents=True, exist_ok=True)


isolate_environment()  # before rclpy is imported

import rclpy  # noqa: E402  (after the environment is set)
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from gmss_ros import _domains  # noqa: E402

__all__ = ["DOMAIN_MIN", "DOMAIN_MAX", "DomainLease", "Collector", "RosEnv", "isolate_environment",
           "inputs_matched"]

DOMAIN_MIN, DOMAIN_MAX = _domains.TEST_DOMAINS
#: s a new :class:`RosEnv` waits for an id of its range while other runs lease all of them.
LEASE_WAIT = 300.0
_counter = 0
_counter_lock = threading.Lock()


class DomainLease:
    """Exclusive lease of a ROS domain id, held until :meth:`release` (:func:`gmss_ros._domains.resolve_domain`).

    Parameters
    ----------
    domain_range : (int, int), optional
        Inclusive id range; default :func:`gmss_ros._domains.domain_range_for_tests` read at call time
        (``GMSS_TEST_DOMAINS``, else an exported ``ROS_DOMAIN_ID``, leased too, else ``(DOMAIN_MIN, DOMAIN_MAX)``).
    wait : float, optional
        s to wait while every id of the range is leased by others (default :data:`LEASE_WAIT`).
    """

    def __init__(self, domain_range: tuple[int, int] | None = None, wait: float | None = None) -> None:
        global _counter

        why = f"domain_range={domain_range}"
        if domain_range is None:
            domain_range, why = _domains.domain_range_for_tests()
        lo, hi = domain_range
        if not (0 <= lo <= hi <= 232):
            raise ValueError(f"domain_range {domain_range} must satisfy 0 <= lo <= hi <= 232")
        with _counter_lock:
            start = (os.getpid() * 7 + _counter) % (hi - lo + 1)
            _counter += 1
        wait = LEASE_WAIT if wait is None else wait
        try:  # (the range already holds an exported ROS_DOMAIN_ID: it is leased like any other)
            self._domain = _domains.resolve_domain(None, {}, lease=(lo, hi), wait=wait, start=start)
        except RuntimeError:
            raise RuntimeError(f"no free ROS domain id in [{lo}, {hi}] ({why}) within {wait:g} s") from None
        self.domain_id = self._domain.domain_id

    def release(self) -> None:
        """Give the domain id back."""
        self._domain.release()


@dataclass
class Collector:
    """Records every message of one topic with its (monotonic) arrival time."""

    env: RosEnv
    topic: str
    subscription: Any
    arrivals: list[float] = field(default_factory=list)
    messages: list[Any] = field(default_factory=list)
    _stall: float = 0.0

    def _callback(self, msg) -> None:
        if self._stall > 0.0:
            stall, self._stall = self._stall, 0.0
            time.sleep(stall)  # a slow consumer: blocks the executor like a heavy callback would
        self.arrivals.append(time.monotonic())
        self.messages.append(msg)

    def stall_next(self, seconds: float) -> None:
        """Make the next callback sleep ``seconds`` before recording (simulates a slow subscriber)."""
        self._stall = float(seconds)

    def __len__(self) -> int:
        return len(self.messages)

    def last(self):
        """The most recent message (or ``None``)."""
        return self.messages[-1] if self.messages else None

    def wait_for(self, n: int, timeout: float = 10.0) -> bool:
        """Spin until ``n`` messages arrived."""
        return self.env.spin_until(lambda: len(self.messages) >= n, timeout)

    def blocks(self) -> list[tuple[np.ndarray, np.ndarray, list[str]]]:
        """Decode every message as a sample block."""
        from gmss_ros.io.blocks import decode_block

        return [decode_block(m) for m in self.messages]

    def stacked(self) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Concatenate all received blocks; the channels must not change."""
        blocks = self.blocks()
        assert blocks, f"no blocks received on {self.topic}"
        chans = blocks[0][2]
        assert all(b[2] == chans for b in blocks), f"channel names changed on {self.topic}"
        return np.concatenate([b[0] for b in blocks]), np.concatenate([b[1] for b in blocks]), chans

    def json(self) -> list[dict]:
        """Parse every (std_msgs/String) message as JSON."""
        import json

        return [json.loads(m.data) for m in self.messages]


class RosEnv:
    """An isolated rclpy context + executor on a leased domain id.

    Parameters
    ----------
    domain_range : (int, int), optional
        Lease the id from this inclusive range (default: see :class:`DomainLease`).
    wait : float, optional
        s to wait for a free id of the range (default :data:`LEASE_WAIT`).
    """

    def __init__(self, domain_range: tuple[int, int] | None = None, wait: float | None = None) -> None:
        isolate_environment()
        self._closed = False
        self._lease = DomainLease(domain_range, wait)
        self.domain_id = self._lease.domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self._nodes: list[Node] = []
        self._probe: Node | None = None

    # -- nodes
    def node(self, name: str, **kwargs: Any) -> Node:
        """Create (and track) a node in this context."""
        return self.add(Node(name, context=self.context, **kwargs))

    def add(self, node: Node) -> Node:
        """Track a node created elsewhere (e.g. the node under test) and add it to the executor."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def remove(self, node: Node) -> None:
        """Destroy a tracked node now."""
        self.executor.remove_node(node)
        self._nodes.remove(node)
        node.destroy_node()

    @property
    def probe(self) -> Node:
        """A helper node for collectors and clients."""
        if self._probe is None:
            self._probe = self.node(f"probe_{os.getpid()}")
        return self._probe

    # -- spinning
    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0, period: float = 0.02) -> bool:
        """Spin the executor until ``predicate()`` is true or ``timeout`` (s) elapses."""
        deadline = time.monotonic() + timeout
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return bool(predicate())
            self.executor.spin_once(timeout_sec=min(period, remaining))
        return True

    def spin_for(self, seconds: float) -> None:
        """Spin for a fixed time."""
        deadline = time.monotonic() + seconds
        while (remaining := deadline - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=min(0.02, remaining))

    def wait_for_match(self, endpoint: Any, count: int = 1, timeout: float = 10.0) -> bool:
        """Spin until a publisher has ``count`` matched subscriptions (or a subscription ``count`` publishers)."""
        if hasattr(endpoint, "get_subscription_count"):
            return self.spin_until(lambda: endpoint.get_subscription_count() >= count, timeout)
        return self.spin_until(lambda: endpoint.get_publisher_count() >= count, timeout)

    # -- endpoints
    def collector(self, topic: str, msg_type: Any = None, qos: QoSProfile | None = None, node: Node | None = None) -> Collector:
        """Subscribe to ``topic`` and record every message.

        Defaults: ``std_msgs/Float64MultiArray`` with the lossless block QoS
        (RELIABLE + KEEP_ALL).
        """
        if msg_type is None:
            from std_msgs.msg import Float64MultiArray as msg_type  # noqa: N813
        if qos is None:
            from gmss_ros.nodes._common import block_subscription_qos

            qos = block_subscription_qos()
        col = Collector(self, topic, None)
        col.subscription = (node or self.probe).create_subscription(msg_type, topic, col._callback, qos)
        return col

    def call(self, srv_type: Any, name: str, request: Any = None, timeout: float = 10.0):
        """Call a service and return its response (spinning this executor meanwhile)."""
        client = self.probe.create_client(srv_type, name)
        try:
            assert self.spin_until(client.service_is_ready, timeout), f"service {name} not available"
            future = client.call_async(request if request is not None else srv_type.Request())
            assert self.spin_until(future.done, timeout), f"service {name} did not answer"
            return future.result()
        finally:
            self.probe.destroy_client(client)

    def subprocess_env(self) -> dict[str, str]:
        """Environment for a child process joining this domain."""
        isolate_environment()
        env = dict(os.environ)
        env.update(
            ROS_DOMAIN_ID=str(self.domain_id),
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            PYTHONUNBUFFERED="1",
        )
        return env

    def close(self) -> None:
        """Destroy nodes, shut down executor and context, release the domain id (once; later calls do nothing)."""
        if self._closed:
            return
        self._closed = True
        try:
            for node in reversed(self._nodes):
                try:
                    self.executor.remove_node(node)
                except Exception:  # noqa: BLE001
                    pass
                node.destroy_node()
            self._nodes.clear()
            self.executor.shutdown(timeout_sec=1.0)
        finally:
            self.context.try_shutdown()
            self._lease.release()


def inputs_matched(diag: "Collector") -> bool:
    """True once the latest /diagnostics of coupling and bounds report one matched publisher on each input
    (the player's blocks, the coupling node's responses, the player's status): a paused player may resume."""
    last: dict[str, dict[str, str]] = {}
    for m in diag.messages:
        for st in m.status:
            last[st.name] = {kv.key: kv.value for kv in st.values}
    c, b = last.get("coupling: /lv/modal_force", {}), last.get("bounds: inputs", {})
    return c.get("input_publishers") == "1" and all(
        b.get(f"{k}_publishers") == "1" for k in ("force", "response", "status"))
