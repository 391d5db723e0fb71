"""A stand supervisor's side of managed (lifecycle) nodes: :class:`Supervisor`, a plain rclpy client.

It drives the coupling and bounds nodes through the standard ``lifecycle_msgs`` services
(``/<node>/change_state``, ``/<node>/get_state``), reads why a transition failed from the node's latched
``/<node>/transition_failure`` and records ``/<node>/transition_event``, the way ``ros2 lifecycle``, a launch system
or a stand's own supervisor would.  ``gmss stand``, the pytest plugin and the tests use it.  Every call is bounded by
a timeout: a node that died (kill -9) gives ``None`` / :class:`TransitionFailed`, never a hang.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["TRANSITIONS", "TransitionFailed", "Supervisor"]

#: The transitions a supervisor requests by label (lifecycle_msgs/msg/Transition), and the state each leads to.
TRANSITIONS = {"configure": "inactive", "activate": "active", "deactivate": "inactive", "cleanup": "unconfigured",
               "shutdown": "finalized"}


class TransitionFailed(RuntimeError):
    """A transition was refused or failed: ``node``, ``transition`` and the node's one-line ``reason``."""

    def __init__(self, node: str, transition: str, reason: str) -> None:
        super().__init__(f"{node}: {transition} failed: {reason}")
        self.node, self.transition, self.reason = node, transition, reason


class Supervisor:
    """Lifecycle clients of the managed nodes ``names`` on ``node``'s graph.

    Parameters
    ----------
    node : rclpy.node.Node
        The supervisor's own node (clients and subscriptions are created on it).
    spin_until : callable
        ``spin_until(predicate, timeout) -> bool``: spins the node's executor (the caller's loop, which may also
        watch child processes and signals).
    names : sequence of str
        Fully qualified or plain node names (``coupling``, ``bounds``).
    stopped : callable, optional
        ``stopped() -> bool``: a stop request (Ctrl-C) ends every wait at once.
    """

    def __init__(self, node: Any, spin_until: Callable[[Callable[[], bool], float], bool],
                 names: Sequence[str] = ("coupling", "bounds"), stopped: Callable[[], bool] = lambda: False) -> None:
        from lifecycle_msgs.msg import TransitionEvent
        from lifecycle_msgs.srv import ChangeState, GetState
        from std_msgs.msg import String

        from gmss_ros.nodes.topics import latched_qos

        self.node, self.spin_until, self.stopped = node, spin_until, stopped
        self.names = [n.strip("/") for n in names]
        self._change, self._get = {}, {}
        self.failures: dict[str, list[str]] = {}
        self.events: dict[str, list[tuple[str, str]]] = {}
        self._subs = []
        for n in self.names:
            self._change[n] = node.create_client(ChangeState, f"/{n}/change_state")
            self._get[n] = node.create_client(GetState, f"/{n}/get_state")
            self.failures[n], self.events[n] = [], []
            self._subs.append(node.create_subscription(
                String, f"/{n}/transition_failure", lambda m, n=n: self.failures[n].append(m.data), latched_qos()))
            self._subs.append(node.create_subscription(
                TransitionEvent, f"/{n}/transition_event",
                lambda m, n=n: self.events[n].append((m.start_state.label, m.goal_state.label)), 10))

    def _call(self, client: Any, request: Any, timeout: float) -> Any | None:
        end = time.monotonic() + timeout
        if not self.spin_until(client.service_is_ready, timeout):
            return None
        future = client.call_async(request)
        if not self.spin_until(future.done, max(0.0, end - time.monotonic())):
            client.remove_pending_request(future)
            return None
        return future.result()

    def state(self, name: str, timeout: float = 5.0) -> str | None:
        """The node's lifecycle state label (``unconfigured``, ``inactive``, ``active``, ``finalized``), or ``None``
        when it does not answer within ``timeout`` s (not running, not a managed node)."""
        from lifecycle_msgs.srv import GetState

        res = self._call(self._get[name.strip("/")], GetState.Request(), timeout)
        return None if res is None else res.current_state.label

    def wait_state(self, names: Sequence[str], state: str, timeout: float) -> list[str]:
        """Wait until each of ``names`` reports ``state``; the names that did not within ``timeout`` s."""
        end = time.monotonic() + timeout
        left = list(names)
        while left and time.monotonic() < end and not self.stopped():
            left = [n for n in left if self.state(n, max(0.1, min(2.0, end - time.monotonic()))) != state]
            if left:
                self.spin_until(lambda: False, 0.1)
        return left

    def change(self, name: str, transition: str, timeout: float = 60.0) -> None:
        """Request ``transition`` (a label of :data:`TRANSITIONS`) of node ``name``; return once it succeeded.

        Raises
        ------
        TransitionFailed
            The node refused it (not valid in its state), failed it (the reason it published on
            ``~/transition_failure``) or did not answer within ``timeout`` s.
        """
        self.change_all(transition, [name], timeout)

    def change_all(self, transition: str, names: Sequence[str] | None = None, timeout: float = 60.0) -> None:
        """Request ``transition`` of each of ``names`` (default all) at once -- the nodes configure in parallel --
        and return once every one succeeded; the first failure (in ``names`` order) raises
        :class:`TransitionFailed` after every answer came."""
        from lifecycle_msgs.srv import ChangeState

        names = [n.strip("/") for n in (names or self.names)]
        end = time.monotonic() + timeout
        seen = {n: len(self.failures[n]) for n in names}
        futures: dict[str, Any] = {}
        for n in names:
            client = self._change[n]
            if not self.spin_until(client.service_is_ready, max(0.0, end - time.monotonic())):
                break
            req = ChangeState.Request()
            req.transition.label = transition
            futures[n] = client.call_async(req)
        self.spin_until(lambda: all(f.done() for f in futures.values()), max(0.0, end - time.monotonic()))
        for n in names:
            f = futures.get(n)
            res = f.result() if f is not None and f.done() else None
            if f is not None and not f.done():
                self._change[n].remove_pending_request(f)
            if res is not None and res.success:
                continue
            if res is None:
                why = "interrupted" if self.stopped() else f"no answer within {timeout:g} s (is {n} running?)"
                raise TransitionFailed(n, transition, why)
            # the node publishes its reason (latched) before it answers; give the message a moment to arrive
            self.spin_until(lambda n=n: len(self.failures[n]) > seen[n], 2.0)
            if len(self.failures[n]) > seen[n]:
                reason = self.failures[n][-1]
            else:
                state = self.state(n, 2.0)
                reason = f"refused in state {state}" if state else "refused (no reason published)"
            raise TransitionFailed(n, transition, reason)

    def close(self) -> None:
        """Destroy the clients and subscriptions."""
        for c in (*self._change.values(), *self._get.values()):
            self.node.destroy_client(c)
        for s in self._subs:
            self.node.destroy_subscription(s)
