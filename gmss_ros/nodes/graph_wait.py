"""The player's waits on the ROS graph before it publishes, free of ROS (the graph is read through two callables).

* :meth:`GraphWait.until_subscribed` -- every required topic has its number of matched subscriptions
  (``wait_for_subscribers``), bounded by ``wait_timeout``;
* :meth:`GraphWait.until_active` -- every managed (lifecycle) node among the subscribers of those topics reports
  ``active`` through its ``get_state`` service (``managed(topics)``), bounded by what is left of ``wait_timeout``;
* :meth:`GraphWait.settle` -- after the first match of the default requirement: until no further subscription
  matched for a while (discovery of long-running nodes can follow seconds later), bounded.  It stays whatever the
  subscribers' lifecycle states: how many consumers are still to be discovered is what no state can tell (with
  the settle skipped for managed subscribers, the bounds node missed the first 0.48 s of the README's recipe);
  an explicit ``topic:N`` requirement starts without it;
* :meth:`GraphWait.lagging` / :meth:`GraphWait.until_matched` -- the player's own writers are DDS-matched with every
  subscription the ROS graph lists (a subscription's view of the match can be ahead of the writer's);
  :meth:`GraphWait.until_acked` -- and then acknowledged everything (before the player exits).

``matched(topic)`` counts the DDS matches of the player's own writer of ``topic`` (the graph's count for any other
topic), ``listed(topic)`` the subscriptions the ROS graph lists; ``managed(topics)`` maps each node subscribed to
``topics`` to its lifecycle state (``None``: a plain node; ``""``: not known yet); every wait ends when ``stop`` is
set.
:meth:`GraphWait.before_start` and :meth:`GraphWait.before_blocks` are the player's two waits with their log lines.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["SETTLE_TIME", "SETTLE_MAX", "FINAL_ACK_TIMEOUT", "GraphWait"]

#: :meth:`GraphWait.settle`: no new match for this long (s; a new participant discovers long-running subscribers
#: seconds apart: docs/nodes.md, "player") ...
SETTLE_TIME = 3.0
#: ... but at most this long (s).
SETTLE_MAX = 8.0
#: :meth:`GraphWait.until_acked` before the player exits (s): longer than Fast DDS's 20-s participant lease, so a
#: subscriber behind a network outage is waited for as long as DDS keeps it matched (docs/design.md, "Several hosts").
FINAL_ACK_TIMEOUT = 30.0


class GraphWait:
    """Bounded waits on the ROS graph (module docstring).

    Parameters
    ----------
    matched, listed : callable
        ``topic -> int`` (module docstring).
    stop : threading.Event
        Ends every wait.
    clock : callable
        Monotonic time, s.
    managed : callable, optional
        ``topics -> {node: state}`` (module docstring); without it every subscriber counts as a plain one.
    """

    def __init__(self, matched: Callable[[str], int], listed: Callable[[str], int], stop: threading.Event,
                 clock: Callable[[], float] = time.monotonic,
                 managed: Callable[[Sequence[str]], dict[str, str | None]] | None = None) -> None:
        self.matched, self.listed, self.stop, self.clock = matched, listed, stop, clock
        self.managed = managed or (lambda topics: {})

    def not_active(self, topics: Sequence[str]) -> list[str]:
        """``"node (state)"`` of every managed subscriber of ``topics`` not reporting ``active``."""
        return [f"{n} ({s or 'state not known yet'})" for n, s in sorted(self.managed(topics).items())
                if s is not None and s != "active"]

    def until_active(self, topics: Sequence[str], timeout: float,
                     on_wait: Callable[[list[str]], None] = lambda left: None) -> list[str] | None:
        """Wait until :meth:`not_active` is empty (``on_wait(left)`` once if it is not at once): ``[]``, what is still
        not active after ``timeout`` s (0: no limit), or ``None`` when stopped."""
        return self._until(lambda: self.not_active(topics), timeout, on_wait)

    def missing(self, required: Sequence[tuple[str, int]]) -> list[str]:
        """``"topic:N"`` of every requirement not met now."""
        return [f"{t}:{n}" for t, n in required if self.matched(t) < n]

    def until_subscribed(self, required: Sequence[tuple[str, int]], timeout: float,
                         on_wait: Callable[[list[str]], None] = lambda missing: None) -> list[str] | None:
        """Wait until every ``(topic, N)`` of ``required`` is met; ``on_wait(missing)`` once if it is not at once.

        Returns
        -------
        list of str or None
            ``[]`` when met, the requirements still missing after ``timeout`` s (0: no limit), ``None`` when
            stopped.
        """
        return self._until(lambda: self.missing(required), timeout, on_wait)

    def _until(self, left: Callable[[], list[str]], timeout: float,
               on_wait: Callable[[list[str]], None]) -> list[str] | None:
        """Poll ``left()`` every 20 ms until it is empty (``[]``), ``timeout`` s passed (what is left; 0: no limit)
        or the wait is stopped (``None``); ``on_wait(left)`` once if it is not empty at once."""
        waited = False
        t_start = self.clock()
        while not self.stop.is_set():
            now = left()
            if not now:
                return []
            if not waited:
                on_wait(now)
                waited = True
            if timeout > 0.0 and self.clock() - t_start > timeout:
                return now
            self.stop.wait(0.02)
        return None

    def settle(self, topics: Sequence[str], quiet: float = SETTLE_TIME, longest: float = SETTLE_MAX) -> None:
        """Wait until the matches of ``topics`` (the writer's and the graph's) did not change for ``quiet`` s, at
        most ``longest`` s."""
        def counts() -> tuple:
            return tuple(self.matched(t) for t in topics) + tuple(self.listed(t) for t in topics)

        t0 = last_change = self.clock()
        seen = counts()
        while not self.stop.is_set():
            now = self.clock()
            if now - last_change >= quiet or now - t0 >= longest:
                return
            self.stop.wait(0.02)
            c = counts()
            if c != seen:
                seen, last_change = c, self.clock()

    def lagging(self, topics: Sequence[str]) -> list[str]:
        """The ``topics`` whose writer is matched with fewer subscriptions than the ROS graph lists."""
        return [t for t in topics if self.matched(t) < self.listed(t)]

    def until_matched(self, topics: Sequence[str], timeout: float) -> list[str] | None:
        """Wait (at most ``timeout`` s) until :meth:`lagging` is empty; return what still lags (``[]``: nothing),
        ``None`` when stopped."""
        deadline = self.clock() + timeout
        while not self.stop.is_set():
            lagging = self.lagging(topics)
            if not lagging or self.clock() >= deadline:
                return lagging
            self.stop.wait(0.01)
        return None

    def until_acked(self, topics: Sequence[str], timeout: float, acked: Callable[[float], bool],
                    stop: threading.Event | None = None) -> bool:
        """Wait until nothing of ``topics`` :meth:`lagging`, then ``acked(remaining s)`` (every matched
        subscription acknowledged everything); False after ``timeout`` s or when ``stop`` is set first."""
        deadline = self.clock() + timeout
        while True:
            unmatched = self.lagging(topics)
            remaining = deadline - self.clock()
            if not unmatched:
                return acked(max(0.0, remaining))
            if remaining <= 0.0 or (stop is not None and stop.is_set()):
                return False
            time.sleep(0.01)

    def before_start(self, required: Sequence[tuple[str, int]], timeout: float, settle: Sequence[str] | None,
                     delay: float, log: Any, hint: Callable[[], str]) -> bool | None:
        """The player's wait before its first block: ``required`` subscribers (:meth:`until_subscribed`, at most
        ``timeout`` s), their managed nodes ``active`` (:meth:`until_active`, within the same ``timeout``), then
        :meth:`settle` on ``settle`` (the default requirement: how many consumers is unknown), then ``delay`` s.  ``log``: a logger (``info``/``error``); ``hint()``: the likely discovery cause.

        Returns
        -------
        bool or None
            True: start; False: the requirement was not met in time (logged; nothing is published); None: stopped.
        """
        if required:
            def waiting(missing: list[str]) -> None:
                log.info(f"waiting for subscribers on {missing} (wait_timeout {timeout:g} s)")

            t0 = self.clock()
            missing = self.until_subscribed(required, timeout, waiting)
            if missing is None:
                return None
            if missing:
                log.error(f"no subscriber on {missing} after {timeout:g} s: {hint()} (or set "
                          "wait_for_subscribers:=['none'] to play anyway); nothing was published")
                return False
            topics = [t for t, _ in required]

            def inactive(left: list[str]) -> None:
                log.info(f"waiting for the managed subscribers {left} to report active")

            left = self.until_active(topics, max(1e-3, timeout - (self.clock() - t0)) if timeout > 0 else 0.0,
                                     inactive)
            if left is None:
                return None
            if left:
                log.error(f"the managed subscribers {left} of {topics} did not report active within "
                          f"{timeout:g} s (activate them: ros2 lifecycle set <node> activate); nothing was published")
                return False
            if settle:
                self.settle(settle)
        if delay > 0.0 and self.stop.wait(delay):
            return None
        return None if self.stop.is_set() else True

    def before_blocks(self, topics: Sequence[str], announced: Callable[[float], Any], log: Any,
                      timeout: float = 2.0) -> None:
        """The player's wait before the first block after a start, resume or step: its writers of ``topics`` matched
        with every subscription the ROS graph lists (:meth:`until_matched`, at most ``timeout`` s: then a warning on
        ``log``), then ``announced(remaining s)`` (the event announcement acknowledged by every matched subscriber)."""
        deadline = self.clock() + timeout
        lagging = self.until_matched(topics, timeout)
        if lagging == []:
            announced(max(0.0, deadline - self.clock()))
        elif lagging:
            log.warning(f"publishing although subscriptions listed in the ROS graph on {lagging} are not matched "
                        f"after {timeout:g} s (incompatible QoS?)")
