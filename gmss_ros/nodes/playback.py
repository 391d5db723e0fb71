"""The player's schedule: which block is due when, pause/resume/step, rate changes, loops (ROS-free).

Also the player's other ROS-free parts: the ``wait_for_subscribers`` entries (:func:`parse_wait_for`) and the
``/lv/event_info`` announcement of the playback window (:func:`event_announcement`).

:class:`Playback` is the state machine behind :class:`gmss_ros.nodes.player.Player`, kept apart
from the node wiring (ros2cli's ``bw.py`` style): the node owns publishers, services and the wait
for subscribers, and asks this class which block to publish next and what its status is.

Timing rule: block ``k`` is due at ``anchor_wall + (t_k - anchor_bag) / rate`` (monotonic seconds),
where the anchor is set at the start and moved only by pause/resume/step, a ``rate`` change or a
loop, so errors never accumulate; a late block is due at once and the schedule catches up.
``rate == 0`` makes every block due at once.  All state is guarded by one condition variable.
"""
from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, Sequence

import numpy as np

from gmss_ros.nodes.params import NodeConfigError

__all__ = ["Block", "Due", "Playback", "parse_wait_for", "event_announcement"]


class Block(Protocol):
    """What the schedule needs of a block (:class:`gmss_ros.io.bag.Block` has it)."""

    times: np.ndarray
    n_samples: int


@dataclass(frozen=True)
class Due:
    """A block to publish now.

    Attributes
    ----------
    index : int
        Block index within the pass.
    due : float or None
        Monotonic time it was due (None at ``rate == 0`` and for a step).
    stepping : bool
        Published for a ``step`` request while paused.
    wrapped : bool
        A loop pass ended just before this block (the node announces it).
    """

    index: int
    due: float | None
    stepping: bool
    wrapped: bool


class Playback:
    """Schedule of one pass (or endless passes with ``loop``) over ``blocks``.

    Parameters
    ----------
    blocks : sequence of Block
        The playback window's blocks, in order (non-empty).
    rate : float
        Playback speed (1 = real time, 0 = as fast as possible).
    loop : bool
        Start again at the first block after the last.
    start_paused : bool
        Begin in the ``paused`` state (``step``/``resume`` continue).
    """

    def __init__(self, blocks: Sequence[Block], rate: float, loop: bool, start_paused: bool) -> None:
        if not blocks:
            raise ValueError("empty playback window")
        self._blocks = blocks
        self.total_samples = int(sum(b.n_samples for b in blocks))
        self.rate = float(rate)
        self.loop = bool(loop)
        self.cv = threading.Condition()
        self.stopped = threading.Event()
        self.state = "paused" if start_paused else "playing"
        self._started = False
        self._next = 0
        self._pass_samples = 0
        self.blocks_published = 0
        self.samples_published = 0
        self.loop_count = 0
        self.bag_time: float | None = None
        self.max_lateness = 0.0
        self._anchor_wall = 0.0
        self._anchor_bag = float(blocks[0].times[0])
        self._pos_at_pause = self._anchor_bag
        self._steps_pending = 0
        self._resync = False

    # ------------------------------------------------------------------ queries

    def position(self, now: float) -> float:
        """Current bag time (s), clamped to the next block's first sample; call under :attr:`cv`."""
        if self.state == "paused":
            return self._pos_at_pause
        if self._next >= len(self._blocks):
            return float(self._blocks[-1].times[-1])
        t_next = float(self._blocks[self._next].times[0])
        if self.rate <= 0.0 or not self._started:
            return t_next
        return min(self._anchor_bag + (now - self._anchor_wall) * self.rate, t_next)

    def status(self, event: str) -> dict[str, Any]:
        """The ``/player/status`` fields owned by the schedule (see :mod:`gmss_ros.nodes.player`)."""
        with self.cv:
            n = self.total_samples
            return {
                # "waiting" until the schedule starts (the player waits for its subscribers): consumers
                # must not take the time before the first block for a stalled stream
                "state": "waiting" if self.state == "playing" and not self._started else self.state,
                "event": event,
                "bag_time": self.bag_time,
                "fraction": (self._pass_samples / n) if n else 1.0,
                "blocks_published": self.blocks_published,
                "samples_published": self.samples_published,
                "total_blocks": len(self._blocks),
                "total_samples": n,
                "loop_count": self.loop_count,
                "rate": self.rate,
                "max_lateness_s": self.max_lateness,
            }

    def take_resync(self) -> bool:
        """True once after a resume or step (the node re-checks its subscriber matches then)."""
        with self.cv:
            resync, self._resync = self._resync, False
            return resync

    # ------------------------------------------------------------------ commands

    def start(self, now: float | None = None) -> None:
        """Anchor the schedule at ``now`` (default: the monotonic clock) on the first block."""
        with self.cv:
            self._anchor_wall = time.monotonic() if now is None else now
            self._anchor_bag = float(self._blocks[0].times[0])
            self._started = True

    def stop(self) -> None:
        """Stop: :meth:`next_block` returns None from now on."""
        self.stopped.set()
        with self.cv:
            self.cv.notify_all()

    def set_rate(self, rate: float) -> None:
        """Change the speed; the schedule continues from the current bag position."""
        with self.cv:
            now = time.monotonic()
            self._anchor_bag, self._anchor_wall = self.position(now), now
            self.rate = float(rate)
            self.cv.notify_all()

    def pause(self) -> tuple[bool, str]:
        """Pause; returns ``(success, message)`` as the ``~/pause`` service answers."""
        with self.cv:
            if self.state == "done":
                return False, "playback is done"
            if self.state == "paused":
                return True, "already paused"
            self._pos_at_pause = self.position(time.monotonic())
            self.state = "paused"
            self.cv.notify_all()
            return True, f"paused at bag time {self._pos_at_pause:.6f} s"

    def resume(self) -> tuple[bool, str]:
        """Resume from the paused position; returns ``(success, message)``."""
        with self.cv:
            if self.state == "done":
                return False, "playback is done"
            if self.state == "playing":
                return True, "already playing"
            self._anchor_bag, self._anchor_wall = self._pos_at_pause, time.monotonic()
            self.state = "playing"
            self._resync = True
            self.cv.notify_all()
            return True, f"resumed at bag time {self._pos_at_pause:.6f} s"

    def step(self, timeout: float = 5.0) -> tuple[bool, str]:
        """While paused, have exactly one block published; returns after it was (``(success, message)``)."""
        with self.cv:
            if self.state != "paused":
                return False, "playback is done" if self.state == "done" else "step is only available while paused"
            if self._next >= len(self._blocks) and not self.loop:
                return False, "end of bag"
            target = self.blocks_published + 1
            self._steps_pending += 1
            self._resync = True
            self.cv.notify_all()
            ok = self.cv.wait_for(
                lambda: self.blocks_published >= target or self.stopped.is_set() or self.state == "done",
                timeout=timeout,
            )
            if ok and self.blocks_published >= target:
                return True, f"published block {self._next - 1} (bag time {self.bag_time:.6f} s)"
            return False, "step did not complete"

    # ------------------------------------------------------------------ the playback thread's side

    def next_block(self) -> Due | None:
        """Block until the next block is due; None when the pass ended (state ``done``) or on :meth:`stop`."""
        wrapped = False
        with self.cv:
            while True:
                if self.stopped.is_set():
                    return None
                if self._next >= len(self._blocks):
                    if not self.loop:
                        self.state = "done"
                        self.cv.notify_all()
                        return None
                    self._wrap()
                    wrapped = True
                    continue
                t_k = float(self._blocks[self._next].times[0])
                if self.state == "paused":
                    if self._steps_pending > 0:
                        self._steps_pending -= 1
                        self._pos_at_pause = t_k
                        return Due(self._take(), None, True, wrapped)
                    self.cv.wait(0.5)
                    continue
                if self.rate <= 0.0:
                    return Due(self._take(), None, False, wrapped)
                due = self._anchor_wall + (t_k - self._anchor_bag) / self.rate
                wait = due - time.monotonic()
                if wait <= 0.0:
                    return Due(self._take(), due, False, wrapped)
                self.cv.wait(min(wait, 0.5))

    def published(self, index: int, at: float, due: float | None) -> None:
        """Record that block ``index`` was published at monotonic time ``at``."""
        blk = self._blocks[index]
        with self.cv:
            self.blocks_published += 1
            self.samples_published += blk.n_samples
            self._pass_samples += blk.n_samples
            self.bag_time = float(blk.times[-1])
            if due is not None:
                self.max_lateness = max(self.max_lateness, at - due)
            self.cv.notify_all()

    def finish(self) -> None:
        """Wake every waiter (the playback thread ended)."""
        with self.cv:
            self.cv.notify_all()

    def _take(self) -> int:
        k = self._next
        self._next += 1
        return k

    def _wrap(self) -> None:
        """End of a pass with ``loop``: restart at the first block (under the lock)."""
        first, last = self._blocks[0], self._blocks[-1]
        if self.rate > 0.0 and self.state == "playing":
            # the first block of the next pass is due one sample period after the last sample
            dt = float(last.times[-1] - last.times[-2]) if last.n_samples > 1 else 0.0
            t_end = float(last.times[-1]) + dt
            self._anchor_wall += (t_end - self._anchor_bag) / self.rate
        self._anchor_bag = float(first.times[0])
        self._pos_at_pause = self._anchor_bag
        self._next = 0
        self._pass_samples = 0
        self.loop_count += 1


def parse_wait_for(entries: Sequence[str]) -> list[tuple[str, int]]:
    """Parse ``wait_for_subscribers`` entries ``topic`` / ``topic:N`` into ``(topic, N)``; ``['none']``: ``[]``.

    Raises
    ------
    NodeConfigError
        An entry that is neither (the message names the parameter and the entry).
    """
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


def event_announcement(metadata: Mapping[str, Any], blocks: Sequence[Block], record_times: np.ndarray,
                       start_offset: float, duration: float, loop: bool) -> dict[str, Any]:
    """The ``/lv/event_info`` fields: the bag's metadata plus what this player plays.

    ``event_id`` (new at every call), ``first_sample_time_s`` and ``play_samples`` (first sample and samples per
    pass of the playback window ``blocks``), ``partial`` (empty for the whole record ``record_times``, else what
    ``start_offset``/``duration`` leave out) and ``loop``.
    """
    info = dict(metadata)
    first, last = blocks[0], blocks[-1]
    n = int(sum(b.n_samples for b in blocks))
    partial = ""
    if n != record_times.shape[0]:
        partial = (f"partial replay: t={float(first.times[0]):.9g}..{float(last.times[-1]):.9g} s of "
                   f"{float(record_times[0]):.9g}..{float(record_times[-1]):.9g} s "
                   f"(start_offset={start_offset:g} s, duration={duration:g} s)")
    info.update(event_id=uuid.uuid4().hex, first_sample_time_s=float(first.times[0]), play_samples=n,
                partial=partial, loop=loop)
    return info
