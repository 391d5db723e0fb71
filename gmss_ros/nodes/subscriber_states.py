"""The lifecycle states of a topic's subscribers, as the player reads them (:class:`SubscriberStates`).

For every node subscribed to the topics asked about (``get_subscriptions_info_by_topic``): ``None`` for a plain node
(it offers no ``lifecycle_msgs/srv/GetState`` service ``<node>/get_state``), else the last state label its
``get_state`` answered (``""`` until the first answer).  A subscription whose node the graph does not name yet
(its participant's node list not received: ``_NODE_NAME_UNKNOWN_``) counts as a managed node whose state is not
known for :data:`UNKNOWN_GRACE` s, then as a plain one (a DDS reader of another tool).  Each call sends at most one request per node and never
blocks: the answers arrive through the node's executor.  The ROS side of
:meth:`gmss_ros.nodes.graph_wait.GraphWait.until_active`.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from typing import Any

__all__ = ["GET_STATE_TYPE", "UNKNOWN_GRACE", "SubscriberStates"]

#: The service type a managed node offers as ``<node>/get_state``.
GET_STATE_TYPE = "lifecycle_msgs/srv/GetState"
#: s a subscription of a node the graph does not name yet is waited for (then: a plain subscriber).
UNKNOWN_GRACE = 3.0
_UNKNOWN = "_NODE_NAME_UNKNOWN_"


class SubscriberStates:
    """``states(topics) -> {node: state}`` for an rclpy ``node`` (module docstring)."""

    def __init__(self, node: Any) -> None:
        self.node = node
        self._lock = threading.Lock()
        self._clients: dict[str, Any] = {}
        self._pending: dict[str, Any] = {}
        self._last: dict[str, str] = {}
        self._unknown_since: float | None = None

    def _managed(self, name: str, namespace: str) -> bool:
        fqn = f"{namespace.rstrip('/')}/{name}"
        try:
            services = self.node.get_service_names_and_types_by_node(name, namespace)
        except Exception:  # noqa: BLE001 - the node left the graph meanwhile
            return False
        return any(srv == f"{fqn}/get_state" and GET_STATE_TYPE in types for srv, types in services)

    def _state(self, fqn: str) -> str:
        from lifecycle_msgs.srv import GetState

        client = self._clients.get(fqn)
        if client is None:
            client = self._clients[fqn] = self.node.create_client(GetState, f"{fqn}/get_state")
        future = self._pending.get(fqn)
        if future is not None and future.done():
            result = future.result()
            if result is not None:
                self._last[fqn] = result.current_state.label
            del self._pending[fqn]
            future = None
        if future is None and client.service_is_ready():  # one request in flight per node
            self._pending[fqn] = client.call_async(GetState.Request())
        return self._last.get(fqn, "")

    def __call__(self, topics: Sequence[str]) -> dict[str, str | None]:
        out: dict[str, str | None] = {}
        with self._lock:
            for topic in topics:
                try:
                    infos = self.node.get_subscriptions_info_by_topic(self.node.resolve_topic_name(topic))
                except Exception:  # noqa: BLE001 - an invalid name: no subscriber
                    continue
                for info in infos:
                    fqn = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                    if info.node_name == _UNKNOWN:
                        now = time.monotonic()
                        self._unknown_since = self._unknown_since or now
                        out[f"a subscriber of {topic} not named yet"] = (
                            "" if now - self._unknown_since < UNKNOWN_GRACE else None)
                    elif fqn not in out:
                        out[fqn] = self._state(fqn) if self._managed(info.node_name, info.node_namespace) else None
        return out
