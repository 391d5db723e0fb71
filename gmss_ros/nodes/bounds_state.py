"""The bounds node's event state, free of ROS: segments, taint reasons, completeness, end of bag.

:class:`BoundsState` decides, block by block, whether an accepted block joins the current
*segment* of contiguous data (:meth:`BoundsState.place`), why the segment cannot give the
event's loads (:meth:`BoundsState.taint`), and, from one entry point :meth:`BoundsState.poll`,
when the end-of-bag summary is due and in which state: ``running``, ``incomplete``,
``partial``, ``stalled``, ``final`` or ``no_data`` (docs/nodes.md, "bounds").  It calls nothing
back: the monitor's sample counts come in as arguments (:class:`Counts`), what it reports goes to
its :attr:`BoundsState.reports` list (drained by its owner, :class:`gmss_ros.nodes.bounds_pipeline.BoundsPipeline`),
and when the end of the bag needs the force worker's results :meth:`BoundsState.poll` returns
:data:`SETTLE` (wait for the worker, then poll again with ``settled=True``).  The clock is a
parameter (monotonic seconds).  Nothing here imports rclpy.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, NamedTuple

from gmss_ros.dynamics.monitor import output_level
from gmss_ros.nodes.stream import EventInfo, StreamChecker, Verdict, missing_start
from gmss_ros.nodes.topics import ACCELERATION, INTERFACE_FORCE, MEMBER_LOAD, MODAL_FORCE

__all__ = ["Input", "Counts", "BoundsState", "SETTLE", "row_verdict", "Placement", "LOAD_TOPICS", "load_state",
           "accept_load_block"]

#: Load quantity -> the coupling node's topic it is read from.
LOAD_TOPICS = {"interface_force": INTERFACE_FORCE, "member_load": MEMBER_LOAD}

#: What :meth:`BoundsState.poll` returns when the end of the bag may be due but needs every submitted force batch
#: counted: the caller waits for its force worker, then polls again with ``settled=True``.
SETTLE = "settle"

Level = Literal["ok", "warn", "error"]
Placement = Literal["feed", "discard", "new"]


@dataclass
class Input:
    """Book-keeping of one input stream."""

    checker: StreamChecker
    segment: int = 0  # segment the stream is in (0: none)
    need_restart: bool = False  # must go back in time to join the current segment
    discarded: int = 0  # samples of an old segment, dropped
    fed: int = 0  # samples fed to the monitor (all segments)
    last_fed: float | None = None


class Counts(NamedTuple):
    """The monitor's samples of the current segment, and whether force batches are still with the worker."""

    force: int
    response: int
    in_flight: bool


def row_verdict(transient: float, bound: float, ratio: float, state: str, reason: str,
                limit: float, unit: str = "g", *, calibrated: float | None = None,
                coverage: float | None = None) -> tuple[Level, str]:
    """Level and text of one summary row (module docstring of the bounds node, ``/gmss/summary``).

    A non-finite transient or bound is an error in every state; a stream that is not the event's
    (``state`` other than ``running``/``final``) is a warning without an exceedance claim; otherwise the level
    is :func:`gmss_ros.dynamics.monitor.output_level`'s (the rule ``gmss table1`` applies too).  ``unit``:
    ``"g"`` for accelerations (``limit`` in g), ``"N"``/``"N m"`` for loads (``limit`` 0: none).
    ``calibrated``, ``coverage``: the row's calibrated design value and the coverage chosen (None: off), compared
    with the transient instead of the bound (:func:`~gmss_ros.dynamics.monitor.output_level`).
    """
    tr, bd = transient, bound
    u = f" {unit}"
    # the one rule, shared with table1, report and the campaign
    level, why = output_level(tr, bd, limit, calibrated=calibrated, coverage=coverage)
    if why == "non_finite":
        return "error", f"not a valid result: transient {tr:.4g}{u}, bound {bd:.4g}{u} (non-finite)"
    if state not in ("running", "final"):  # no exceedance is claimed (nor an OK given) from a stream not the event's
        return "warn", f"not a valid load ({state}: {reason}); so far transient {tr:.4g}{u}, bound {bd:.4g}{u}"
    if why == "design_limit":
        return "error", f"transient {tr:.4g}{u} exceeds the design limit {limit:.4g}{u}"
    if why == "exceeds_bound":
        return "warn", f"transient {tr:.4g}{u} exceeds the GMSS bound {bd:.4g}{u}"
    if coverage is not None:
        p = f"{coverage:.0%} coverage"
        if why == "no_calibrated_value":
            return level, (f"transient {tr:.4g}{u} <= bound {bd:.4g}{u} (ratio {ratio:.3g}); no calibrated value "
                           f"for {p} in this output's class")
        word = "exceeds" if why == "exceeds_calibrated" else "<="
        return level, (f"transient {tr:.4g}{u} {word} calibrated value {float(calibrated):.4g}{u} ({p}; bound "
                       f"{bd:.4g}{u}, ratio {ratio:.3g})")
    return level, f"transient {tr:.4g}{u} <= bound {bd:.4g}{u} (ratio {ratio:.3g})"


def load_state(state: str, reason: str, quantity: str, n_load: int, n_response: int) -> tuple[str, str]:
    """State and reason of the summary rows of a load quantity.

    The loads share the event's segment and state (``state``, ``reason``: :meth:`BoundsState.state` /
    :meth:`BoundsState.reason` or the published end state), and are ``incomplete`` on their own when
    their stream (:data:`LOAD_TOPICS`) holds fewer samples than ``/sc/acceleration`` at the end
    (``final``/``partial``): their transient maxima would miss samples, so no OK is given.
    """
    topic = LOAD_TOPICS[quantity]
    if state in ("final", "partial") and n_load < n_response:
        why = (f"no samples received on {topic}" if n_load == 0 else
               f"{n_load} of {n_response} samples received on {topic}")
        return "incomplete", why + " (the coupling node publishes it while subscribed; a block was lost or bad)"
    return state, reason


def accept_load_block(t0: float, segment_start: float | None, dt: float | None, tolerance: float) -> bool:
    """Whether a load block starting at ``t0`` (s) belongs to the current segment (it is not a block of a
    segment before the last monitor reset, nor one before any segment started)."""
    if segment_start is None:
        return False
    return t0 >= segment_start - tolerance * (dt or 0.0)


class BoundsState:
    """Segments and completeness of the bounds node's event (module docstring).

    Parameters
    ----------
    force, response : Input
        The ``/lv/modal_force`` and ``/sc/acceleration`` streams.
    final_timeout, stall_timeout : float
        s (docs/nodes.md, the bounds node's parameters).
    clock : callable
        Monotonic time, s.

    Attributes
    ----------
    reports : list of (level, text)
        Stream events to publish at once (``level`` ``"warn"`` or ``"error"``), in order; the owner drains it.
    """

    def __init__(self, force: Input, response: Input, *, final_timeout: float, stall_timeout: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.force, self.response = force, response
        self.clock = clock
        self.reports: list[tuple[Level, str]] = []
        self.final_timeout, self.stall_timeout = final_timeout, stall_timeout
        self.dt: float | None = None
        self.segment = 0
        self.segment_start: float | None = None
        self.resets = 0
        self.announced: int | None = None  # samples of the end of bag announced by the player
        self.done_at: float | None = None
        self.final_state: str | None = None  # "final"/"partial"/"incomplete"/"no_data" once published (segment)
        self.event: EventInfo | None = None  # the event announced on /lv/event_info
        self.invalid: list[str] = []  # why the current segment cannot give the event's loads
        self.stalled = False
        self.stall_reason = ""
        self.player_state: str | None = None  # state of the last /player/status
        self.activity = clock()  # last block fed or 'playing' status (stall detection)
        self.event_data = False  # a block of the current event was fed
        self.silent_reported = False  # "no data received" said
        self.dirty = False  # results changed since the last periodic publication
        self.last_progress = 0.0
        self.last_arrival = 0.0  # last block received, accepted or rejected (clock)
        # blocks the checkers rejected in this pass of the event: topic -> [count, first reason]; and the
        # checkers' block counters when the pass began (the "M" of "N of M blocks rejected")
        self.rejects: dict[str, list] = {}
        self._blocks_base = {inp.checker.topic: inp.checker.blocks_in for inp in (force, response)}
        self._settle_invalid = False  # the segment's validity when poll returned SETTLE
        # the lag (s) of the results behind the received blocks (:meth:`lag`): now, at most in this segment,
        # whether above the limit now, how often it went above it in this segment
        self.lag_s = 0.0
        self.lag_max = 0.0
        self.lagging = False
        self.lag_episodes = 0
        self.lag_limit = 0.0

    def report(self, level: Level, text: str) -> None:
        """A stream event (``"warn"``/``"error"``) to publish at once: appended to :attr:`reports`."""
        self.reports.append((level, text))

    # ------------------------------------------------------------------ state

    @property
    def state(self) -> str:
        """``running``, ``incomplete``, ``stalled``, ``no_data`` or the published end state."""
        if self.final_state is not None:
            return self.final_state
        if self.stalled:
            return "stalled"
        if self.rejects:
            return "incomplete"
        if self.silent_reported and not self.event_data:
            return "no_data"
        return "incomplete" if self.invalid else "running"

    def rejected_text(self) -> list[str]:
        """``"<topic>: N of M blocks rejected: <first reason>"`` per input with rejected blocks in this pass."""
        out = []
        for inp in (self.force, self.response):
            topic = inp.checker.topic
            if topic in self.rejects:
                n, why = self.rejects[topic]
                m = inp.checker.blocks_in - self._blocks_base.get(topic, 0)
                out.append(f"{topic}: {n} of {m} blocks rejected: {why}")
        return out

    def reason(self) -> str:
        """Why the current results are not the event's final loads ('' when they may be)."""
        out = self.rejected_text() + list(self.invalid)
        if self.stalled:
            out.append(self.stall_reason)
        if self.lagging:
            out.append(self.lag_reason())
        if self.event is not None and self.event.partial and self.final_state == "partial":
            out.append(self.event.partial)
        return "; ".join(out)

    # ------------------------------------------------------------------ lag

    def lag(self, seconds: float, limit: float) -> None:
        """The oldest block received and not yet in the monitor has waited ``seconds`` (0: none waits).

        Above ``limit`` the node is *lagging*: reported at once (WARN, ``lagging: ...``), in :meth:`reason` while
        it lasts (the running results are late, not wrong); below ``limit / 2`` it has caught up (reported, OK).
        The segment's episodes and largest lag go to the summary's notes (:meth:`lag_note`): every block is still
        fed, so the final summary stays complete.
        """
        self.lag_s = seconds
        self.lag_limit = limit
        if seconds > self.lag_max:
            self.lag_max = seconds
        if not self.lagging and seconds > limit:
            self.lagging = True
            self.lag_episodes += 1
            self.dirty = True
            self.report("warn", self.lag_reason() + " (the machine cannot keep up: fewer threads in use than "
                                                    "cores, other load, or a slower CPU?)")
        elif self.lagging and seconds < limit / 2:
            self.lagging = False
            self.dirty = True
            self.report("ok", f"caught up: results {seconds:.3g} s behind the received blocks (lagged up to "
                              f"{self.lag_max:.3g} s)")

    def lag_reason(self) -> str:
        """``lagging: ...`` (while :attr:`lagging`)."""
        return (f"lagging: results {self.lag_s:.3g} s behind the received blocks (limit {self.lag_limit:g} s; "
                f"up to {self.lag_max:.3g} s so far)")

    def lag_note(self) -> str:
        """The summary note on this segment's lag ('' when it never exceeded the limit)."""
        if not self.lag_episodes:
            return ""
        now = " (lagging now)" if self.lagging else ", caught up"
        return (f"lagging: results fell behind the received blocks {self.lag_episodes} time(s), by up to "
                f"{self.lag_max:.3g} s (lag_limit {self.lag_limit:g} s){now}")

    def _lag_reset(self) -> None:
        self.lag_max = self.lag_s if self.lagging else 0.0
        self.lag_episodes = int(self.lagging)

    def taint(self, reason: str) -> None:
        """The current segment cannot give the event's loads: say why at once (error), remember it."""
        if reason not in self.invalid:
            self.invalid.append(reason)
            self.dirty = True
            self.report("error", reason + " [summary incomplete]")

    def rejected(self, inp: Input, v: Verdict) -> None:
        """A block of ``inp`` was rejected by its checker (the caller reported it): its samples are missing from
        this pass of the event, whose summary can no longer be ``final`` (it says "N of M blocks rejected")."""
        self.last_arrival = self.clock()
        why = v.message.split(" rejected: ", 1)[-1]  # (the checker's "<topic>: block <k> rejected: <why>")
        rec = self.rejects.setdefault(inp.checker.topic, [0, why])
        rec[0] += 1
        self.dirty = True

    def arrived(self) -> None:
        """A block arrived (accepted or not): the end-of-bag wait of a pass with rejected blocks counts from the
        last one."""
        self.last_arrival = self.clock()

    def _new_pass(self) -> None:
        """Forget the rejected blocks: a new pass of the event begins."""
        self.rejects = {}
        self._blocks_base = {inp.checker.topic: inp.checker.blocks_in for inp in (self.force, self.response)}

    # ------------------------------------------------------------------ segments

    def place(self, inp: Input, v: Verdict) -> Placement:
        """Whether an accepted block is fed (``"feed"``), dropped (``"discard"``) or starts a new segment
        (``"new"``: the caller feeds what it holds, then calls :meth:`new_segment`).

        A new segment starts only at the first block ever, at a discontinuity of a stream that
        is in the current segment (except a gap of ``/sc/acceleration``: reported, fed), or when
        a stream outside the current segment goes back to before its start.  A stream outside
        the current segment joins it at the first block at or after the segment start (after a
        loop: its own restart); its earlier blocks are discarded.
        """
        t0 = float(v.times[0])
        tol = inp.checker.tolerance * (self.dt or 0.0)
        start = self.segment_start
        if start is None:
            return "new"
        if inp.segment == self.segment:
            if v.kind == "continue":
                return "feed"
            if inp is self.response and v.kind == "gap":
                self.taint(v.message + "; these samples are missing from the transient maxima, and responses "
                                       "after a gap are integrated from rest (coupling node restarted?)")
                return "feed"
            return "new"
        at_or_after = t0 >= start - tol
        # (a stream's first block before the segment start is not joined: its samples precede the segment)
        if at_or_after and (v.kind == "first" or not inp.need_restart or v.kind == "restart"):
            inp.segment = self.segment
            inp.need_restart = False
            if t0 > start + tol:
                why = ("the coupling node started or restarted mid-event, its responses are integrated from rest"
                       if inp is self.response else
                       "the player's blocks before this node matched it were not received")
                self.taint(f"first {t0 - start:.6g} s of {inp.checker.topic} missing (its stream starts at "
                           f"t={t0:.9g} s, the segment at t={start:.9g} s): {why}")
            return "feed"
        if v.kind == "restart":
            return "new"
        inp.discarded += v.times.shape[0]
        return "discard"

    def new_segment(self, inp: Input, v: Verdict) -> bool:
        """Start a segment at ``v`` (after :meth:`place` said ``"new"``); return whether the monitor must be
        reset (a segment existed).  Call :meth:`segment_started` after the reset."""
        other = self.response if inp is self.force else self.force
        t0 = float(v.times[0])
        tol = inp.checker.tolerance * (self.dt or 0.0)
        had = self.segment > 0
        self.segment += 1
        self.segment_start = t0
        inp.segment = self.segment
        inp.need_restart = False
        # after a restart/loop the other stream's blocks at >= t0 are of the old pass: it must go back in time to
        # join; after a gap (a forward jump: an outage) they are of the same pass and join as they come (waiting
        # for a restart that never comes left the segment without responses: test_multihost, bench_multihost)
        other.need_restart = (v.kind != "gap" and other.checker.last_time is not None
                              and other.checker.last_time >= t0 - tol)
        if had:
            self.resets += 1
        for i in (inp, other):
            i.last_fed = None  # (fed in this segment: the end of the event is reached by this segment's blocks)
        self.final_state = None
        self.invalid = []
        self.stalled = False
        self._lag_reset()
        return had

    def segment_started(self, inp: Input, v: Verdict, was: int) -> None:
        """Report a new segment (``was``: the segment number before it): tainted when it does not start at the
        event's first sample, a warning for a monitor reset."""
        t0 = float(v.times[0])
        late = missing_start(self.event, t0, self.dt, inp.checker.tolerance)
        if was and late == 0.0 and (v.kind == "restart" or (self.event is not None and self.event.first_time
                                                             is not None)):
            # a new pass from the event's first sample (a loop/restart; without an announced event, any restart):
            # the blocks rejected before belong to the old pass; the base counts the blocks before this one
            self._new_pass()
            self._blocks_base[inp.checker.topic] -= 1
        if late > 0.0:
            what = (f"first {late:.6g} s of the event not received on {inp.checker.topic}" if v.kind == "first"
                    else v.message)
            self.taint(f"{what}: the segment from t={t0:.9g} s does not start at the event's first sample "
                       f"(t={self.event.first_time:.9g} s)")
        elif was:
            self.report("warn", v.message + f"; monitor reset, new segment from t={t0:.9g} s")

    def fed(self, inp: Input, n: int, last_time: float) -> None:
        """``n`` samples of ``inp`` up to ``last_time`` (s) are in the monitor."""
        inp.fed += n
        inp.last_fed = last_time
        self.last_progress = self.activity = self.clock()
        self.event_data = True
        self.dirty = True

    def load_fed(self) -> None:
        """A load block is in the monitor: progress (a final summary waiting for the loads is not timed out)."""
        self.last_progress = self.clock()
        self.dirty = True

    # ------------------------------------------------------------------ event and player

    def event_info(self, info: EventInfo) -> bool:
        """A ``/lv/event_info``; return ``True`` for a new event (another id or sample interval): the caller
        feeds what it holds, resets its streams and the monitor, then calls :meth:`new_event`."""
        previous, self.event = self.event, info
        if previous is not None and (info.event_id != previous.event_id or info.dt != previous.dt):
            return True
        if self.segment_start is not None:
            late = missing_start(info, self.segment_start, self.dt, self.force.checker.tolerance)
            if late > 0.0:  # blocks arrived before the announcement
                self.taint(f"first {late:.6g} s of the event not received on {MODAL_FORCE}: the segment starts at "
                           f"t={self.segment_start:.9g} s, the event at t={info.first_time:.9g} s")
        return False

    def new_event(self) -> None:
        """Forget the previous event (after :meth:`event_info` returned ``True``)."""
        for inp in (self.force, self.response):
            inp.segment, inp.need_restart, inp.last_fed = 0, False, None
        self.segment_start = None
        self.announced = self.done_at = None
        self.final_state = None
        self.invalid, self.stalled = [], False
        self.activity, self.event_data = self.clock(), False
        self.resets += 1
        self._lag_reset()
        self._new_pass()

    def player_status(self, status: dict) -> bool:
        """A ``/player/status`` (parsed JSON); return ``True`` when it announces the end of the bag."""
        self.player_state = status.get("state") if isinstance(status.get("state"), str) else None
        if status.get("event") == "waiting":  # (a player before "waiting" was a state said "playing" here)
            self.player_state = "waiting"
        if self.player_state == "playing":
            self.activity = self.clock()
        if status.get("state") == "done" and isinstance(status.get("total_samples"), int):
            if self.announced is None:
                self.announced = int(status["total_samples"])
                self.done_at = self.clock()
                return True
        elif status.get("event") in ("waiting", "start"):
            self.announced = None
            self.done_at = None
        return False

    def data_again(self) -> None:
        """A block arrived: a stall is over (the stream shows the gap, if any, by itself)."""
        if self.stalled:
            self.stalled = False
            self.report("warn", "data received again after the stall")

    # ------------------------------------------------------------------ poll

    def _quiet_for(self, seconds: float) -> bool:
        """No block arrived for ``seconds`` since the end of the bag was announced (or since the last one)."""
        return self.clock() - max(self.done_at or 0.0, self.last_arrival) > seconds

    def _timed_out(self) -> bool:
        return self.clock() - max(self.done_at or 0.0, self.last_progress) > self.final_timeout

    def poll(self, counts: Counts | None, *, stall: bool = False, settled: bool = False,
             lagging: bool = False) -> str | None:
        """The one entry point of the end-of-bag logic: the state of the summary due now, :data:`SETTLE`, or ``None``.

        Due once the announced samples are all in (``final``, or ``partial`` for a complete partial
        replay; ``incomplete`` for a tainted segment once its responses caught up), or
        ``final_timeout`` s after the last progress (``incomplete``); the caller publishes it and
        calls :meth:`published`.  The force worker is waited for only once every announced response
        sample is in (waiting on every block serialises the two threads): then this returns
        :data:`SETTLE`, and the caller waits for the worker and calls again with ``settled=True``,
        the settled ``counts`` and ``lagging`` (a load stream, :data:`LOAD_TOPICS`, that has a publisher
        is behind ``/sc/acceleration``: a complete summary then waits for it up to ``final_timeout``;
        after that its rows are ``incomplete``, :func:`load_state`).  ``no_data`` (nothing received)
        is reported here.  With ``stall``, silence before the end of the bag is reported as
        ``stalled`` (:meth:`check_stall`).

        Parameters
        ----------
        counts : Counts or None
            The monitor's samples of the segment (``None``: no monitor yet).
        """
        due = self._final_settled(counts, lagging) if settled else self._final_due(counts)
        if stall:
            self.check_stall(counts)
        return due

    def _final_due(self, counts: Counts | None) -> str | None:
        if self.announced is None or self.final_state in ("final", "partial"):
            return None
        timed_out = self._timed_out()
        if counts is None or (counts[0] == 0 and counts[1] == 0 and not counts[2]):
            if self.rejects:
                # data arrived and every block of this pass was rejected: nothing will ever be fed, so the end
                # state is due once no block came for stall_timeout after the end of the bag (not final_timeout)
                over = self._quiet_for(min(self.stall_timeout, self.final_timeout))
                return "incomplete" if self.final_state is None and over else None
            if timed_out and self.final_state is None:
                received = sum(inp.checker.blocks_in - self._blocks_base.get(inp.checker.topic, 0)
                               for inp in (self.force, self.response))
                hint = ("was this node started after the player?" if received == 0 else
                        f"{received} block(s) received, none of this event's segment")
                why = (f"end of bag announced ({self.announced} samples) but no data received on {MODAL_FORCE} / "
                       f"{ACCELERATION} within {self.final_timeout:g} s ({hint})")
                self.report("error", why)
                if why not in self.invalid:
                    self.invalid.append(why)  # the summary's reason
                return "no_data"
            return None
        invalid = bool(self.invalid or self.rejects)
        waiting = self.final_state == "incomplete" or not timed_out
        if waiting and not invalid and counts[1] < self.announced:
            return None  # responses still to come: do not wait for the force worker now (it keeps running)
        self._settle_invalid = invalid
        return SETTLE  # every submitted force batch must count: the caller waits for the worker, then polls again

    def _final_settled(self, counts: Counts | None, lagging: bool) -> str | None:
        """:meth:`poll` after :data:`SETTLE`, with the counts once the worker is done."""
        invalid = self._settle_invalid
        nf, nr, _ = counts or (0, 0, False)
        complete = nf >= self.announced and nr >= self.announced
        # an invalid segment is over when both inputs reached the event's last sample (or, without an
        # announcement of the event, when every received force has its response)
        caught_up = self._end_reached() if self._event_end() is not None else nr >= nf > 0
        timed_out = self._timed_out()  # the worker may have progressed
        if invalid:
            # (rejected blocks never arrive again: their pass is over stall_timeout after the last block)
            over = bool(self.rejects) and self._quiet_for(min(self.stall_timeout, self.final_timeout))
            if self.final_state == "incomplete" or not (caught_up or complete or timed_out or over):
                return None
            return "incomplete"
        if complete:
            if lagging and not timed_out:
                return None  # the load streams are still coming in
            return "partial" if self.event is not None and self.event.partial else "final"
        if self.final_state == "incomplete" or not timed_out:
            return None
        self.invalid.append(f"{nf} force / {nr} response samples of {self.announced} announced arrived within "
                            f"{self.final_timeout:g} s")
        return "incomplete"

    def _event_end(self) -> float | None:
        """Time of the event's last sample (s), when announced."""
        ev = self.event
        if ev is None or ev.first_time is None or ev.n_samples is None or ev.dt is None or ev.n_samples < 1:
            return None
        return ev.first_time + (ev.n_samples - 1) * ev.dt

    def _end_reached(self) -> bool:
        """Both inputs have been fed up to the event's last sample."""
        end = self._event_end()
        tol = self.force.checker.tolerance * (self.dt or 0.0)
        return all(inp.last_fed is not None and inp.last_fed >= end - tol for inp in (self.force, self.response))

    def published(self, state: str | None, counts: Counts | None = None) -> str:
        """The summary in ``state`` was published (``None``: there was no table: ``no_data``); return the text
        to log and report (``counts``: the monitor's, as published)."""
        if state is None:
            text = f"end of bag: no data received on {MODAL_FORCE} and/or {ACCELERATION}"
            if self.final_state != "no_data":  # once (the poll asks again at every timer tick)
                self.report("error", text)
            self.final_state = "no_data"
            return text
        self.final_state = state
        self.dirty = False
        nf, nr, _ = counts or (0, 0, False)
        text = f"{state} summary: {nf} force / {nr} response samples " + (
            f"of {self.announced} announced" if self.announced is not None else "(no end of bag announced)")
        return text if state == "final" else text + f" ({self.reason()})"

    def check_stall(self, counts: Counts | None = None) -> None:
        """``stalled`` when data stopped before the end of the bag (player killed, network down); a node that
        has received nothing at all says so too (``counts``: the monitor's, for the reason)."""
        if self.stalled or self.final_state is not None or self.announced is not None:
            return
        now = self.clock()
        if not self.event_data and self.player_state != "playing":
            # nothing of this event yet, and no player says it is playing: waiting, not stalled (and said only
            # when no player says it is waiting for its subscribers)
            if (not self.silent_reported and self.player_state != "waiting" and self.force.checker.blocks_in == 0
                    and now - self.activity > self.stall_timeout):
                self.silent_reported = True
                self.report("warn", f"no data received on {MODAL_FORCE} for {now - self.activity:.0f} s : waiting (no "
                                    "player started yet, or it finished before this node started: a late subscriber "
                                    "gets no blocks)")
            return
        if self.player_state == "paused" or now - self.activity <= self.stall_timeout:
            return
        got = f"{counts[0]} force / {counts[1]} response samples" if counts is not None else "no samples"
        of = f" of {self.event.n_samples}" if self.event is not None and self.event.n_samples else ""
        last = self.force.last_fed
        since = f" since t={last:.9g} s" if last is not None else ""
        self.stall_reason = (f"stalled: no data for {now - self.activity:.1f} s{since} and no end of bag ({got}{of} "
                             "received; player stopped or killed, or the network to its host down?)")
        self.stalled = True
        self.dirty = True
        self.report("error", self.stall_reason)
