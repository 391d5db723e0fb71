"""The bounds node without ROS: blocks, statuses and timer ticks in, what to publish out.

:class:`BoundsPipeline` owns what the ``bounds`` node computes: the stream checks of its inputs
(:class:`~gmss_ros.nodes.stream.StreamChecker`), the event state (:class:`~gmss_ros.nodes.bounds_state.BoundsState`),
the :class:`~gmss_ros.dynamics.monitor.GMSSMonitor` (LV-alone analysis, base-drive peaks, running transient
maxima: Eqs. 24-34) with its force worker thread, the :class:`~gmss_ros.dynamics.srs.SRSStream` (envelopes) and the
blocks accepted but not yet fed.  The node hands it what arrives -- blocks (serialized or messages), the
``/player/status`` and ``/lv/event_info`` JSON, its timer ticks -- and publishes the :data:`Output` items each call
returns, in order (ros2topic's ``bw.py`` keeps its ``ROSTopicBandwidth`` apart from the node the same way).

Feeding: blocks are checked and placed one by one in their order of arrival, exactly as one-at-a-time delivery
would; the accepted ones are fed in one batch per input, flushed before any monitor reset.  The force batch goes to
a worker thread (the kernels release the GIL) and counts once the worker finished it (:meth:`BoundsPipeline.tick`, or
the next call); the response batch (transient maxima, SRS) is fed meanwhile.  Results equal block-by-block feeding
(the force and response parts of the monitor are independent).  What the states mean: docs/nodes.md, "bounds".

Life cycle: construct from validated parameters (:class:`BoundsConfig`) and the models (warm-ups, the monitor built
once to validate the options), :meth:`BoundsPipeline.reset` for a new run, :meth:`BoundsPipeline.close` to stop the
worker.  Nothing here imports rclpy.
"""
from __future__ import annotations

import json
import os
import threading
import time
import warnings
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any, Literal, Union

import numpy as np

from gmss_ros.dynamics.monitor import Row, parse_label, select_dofs
from gmss_ros.dynamics.options import BoundOptions
from gmss_ros.nodes.bounds_state import LOAD_TOPICS, SETTLE, BoundsState, Counts, Input, Level, accept_load_block
from gmss_ros.nodes.params import NodeConfigError
from gmss_ros.nodes.runtime import trace
from gmss_ros.nodes.stream import EventInfo, StreamChecker, Verdict
from gmss_ros.nodes.summary import Status, acceleration_statuses, load_statuses, validation_status
from gmss_ros.nodes.topics import ACCELERATION, EVENT_INFO, MODAL_FORCE, STATUS

__all__ = ["AUTO_THREADS_MIN", "available_cores", "auto_threads", "SRSConfig", "BoundsConfig", "Event", "Log", "Summary", "Running", "Diagnostics", "Output",
           "BoundsPipeline"]


# --------------------------------------------------------------------------- configuration


#: Base-drive oscillators (tunings x SC modes x LV modes) from which ``threads`` 0 (auto) uses every core: a 100-sample
#: block of 50,000 takes ~1 ms on one core, well above the ~0.05 ms of handing half of it to a second thread (the
#: paper's example has 2,268: one thread; the CLA-size case 455,400).
AUTO_THREADS_MIN = 50_000


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity; ``os.cpu_count()`` where there is none)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def auto_threads(n_oscillators: int, cores: int | None = None) -> int:
    """The ``threads`` parameter's ``0`` (auto): every available core (:func:`available_cores`) for a grid of at
    least :data:`AUTO_THREADS_MIN` oscillators, else 1."""
    return (cores or available_cores()) if n_oscillators >= AUTO_THREADS_MIN else 1


@dataclass(frozen=True)
class SRSConfig:
    """The SRS envelope of the SC accelerations (``srs_*`` parameters; ``points_per_octave`` 0: none)."""

    q: float
    f_min: float
    f_max: float
    points_per_octave: int
    intersample: bool


@dataclass(frozen=True)
class BoundsConfig:
    """The bounds node's parameters that the pipeline uses, validated (:meth:`from_parameters`; the defaults are
    the parameter table's, :data:`gmss_ros.nodes.params.BOUNDS`).

    ``dt`` None: from ``/lv/event_info`` or the first block; ``dofs`` None: every ``n<node>_d1..3``;
    ``threads`` the force side's kernel threads (0: :func:`auto_threads` for the models);
    ``design_limit_g``, ``final_timeout``, ``stall_timeout`` and ``lag_limit`` can change at run time
    (:meth:`BoundsPipeline.update`).
    """

    options: BoundOptions
    dofs: tuple[str, ...] | None
    dt: float | None
    time_tolerance: float
    check_channel_names: bool
    design_limit_g: float
    srs: SRSConfig
    final_timeout: float
    stall_timeout: float
    threads: int = 0
    lag_limit: float = 0.5

    @classmethod
    def from_parameters(cls, prm: Mapping[str, Any]) -> BoundsConfig:
        """From the declared values of the bounds node's table (:data:`gmss_ros.nodes.params.BOUNDS`).

        Raises
        ------
        NodeConfigError
            ``srs_f_max`` not above ``srs_f_min``, or GMSS options that :class:`BoundOptions` refuses.
        """
        srs = SRSConfig(q=prm["srs_q"], f_min=prm["srs_f_min"], f_max=prm["srs_f_max"],
                        points_per_octave=prm["srs_points_per_octave"], intersample=prm["srs_intersample"])
        if srs.points_per_octave and srs.f_max <= srs.f_min:
            raise NodeConfigError(f"parameter 'srs_f_max' ({srs.f_max} Hz) must exceed 'srs_f_min' "
                                  f"({srs.f_min} Hz)")
        coverage = prm.get("coverage", 0.0)
        if coverage not in (0.0, 0.95, 0.99):
            raise NodeConfigError(f"parameter 'coverage' ({coverage!r}): must be 0.95 or 0.99 (the calibrated "
                                  "coverages of the validation campaign), or 0 for off")
        try:
            options = BoundOptions(tunings=tuple(prm["tunings"]), method=prm["method"], weights=prm["weights"],
                                   interface=prm["interface"], payload=prm["payload"], bound_rule=prm["bound_rule"],
                                   coverage=coverage or None)
        except (ValueError, TypeError) as exc:
            raise NodeConfigError(f"GMSS options: {exc}") from None
        return cls(options=options, dofs=tuple(prm["dofs"]) or None, dt=prm["dt"] if prm["dt"] > 0.0 else None,
                   time_tolerance=prm["time_tolerance"], check_channel_names=prm["check_channel_names"],
                   design_limit_g=prm["design_limit_g"], srs=srs, final_timeout=prm["final_timeout"],
                   stall_timeout=prm["stall_timeout"], threads=int(prm["threads"]),
                   lag_limit=prm["lag_limit"])


# --------------------------------------------------------------------------- outputs


@dataclass(frozen=True)
class Event:
    """A stream event: logged and published on ``/diagnostics`` at once with the inputs' key-values ``values``."""

    level: Level
    text: str
    values: dict


@dataclass(frozen=True)
class Log:
    """A line for the node's log."""

    level: Literal["info", "warning"]
    text: str


@dataclass(frozen=True)
class Summary:
    """Statuses for ``/gmss/summary`` (``final``: the end-of-bag summary, else a running one)."""

    statuses: tuple[Status, ...]
    state: str
    final: bool


@dataclass(frozen=True)
class Running:
    """``/gmss/bounds`` (one sample at ``time``, s: ``values`` (1, 3 C) named ``names``, m/s^2) and, when
    ``envelope`` is given, ``/gmss/envelope`` (frequencies Hz, (F, C) SRS m/s^2, channel labels)."""

    time: float
    values: np.ndarray
    names: list[str]
    envelope: tuple[np.ndarray, np.ndarray, list[str]] | None


@dataclass(frozen=True)
class Diagnostics:
    """A ``/diagnostics`` array: the inputs' status (``level``, ``message``, ``values``; ``level`` None: the
    periodic status, whose level and message are the worst event since the previous one), then ``statuses``."""

    level: Level | None
    message: str
    values: dict
    statuses: tuple[Status, ...]


Output = Union[Event, Log, Summary, Running, Diagnostics]


def _stacked(batch: list) -> np.ndarray:
    """The values of a batch of accepted blocks, stacked in time order."""
    return batch[0].values if len(batch) == 1 else np.concatenate([v.values for v in batch])


class _ForceBatch:
    """Accepted force blocks for one worker call (in time order) and when the first of them was received (the
    pipeline's clock).  Blocks accepted while it waits for the worker join it; once the worker has ``started``
    it, it is closed (both under the pipeline's batch lock)."""

    __slots__ = ("blocks", "arrived", "started")

    def __init__(self, blocks: list, arrived: float) -> None:
        self.blocks, self.arrived, self.started = blocks, arrived, False


# --------------------------------------------------------------------------- the pipeline


class BoundsPipeline:
    """The bounds node's computation (module docstring).

    Parameters
    ----------
    spacecraft, launch_vehicle : Spacecraft, LaunchVehicle
        The models (:func:`gmss_ros.nodes.models.load_models`).
    config : BoundsConfig
    name : str
        Node name: the prefix of the status names (``"<name>: <label>"``).
    publisher_count : callable, optional
        ``publisher_count(topic) -> int``: matched publishers of an input topic (a read-only view of the ROS graph:
        two publishers on ``/lv/modal_force`` taint the segment; the final summary waits only for a load stream
        that has a publisher).  Default: none anywhere.
    clock : callable
        Monotonic time, s.
    received_clock : callable, optional
        The clock of the blocks' ``received`` stamps, ns (the node: ``time.time_ns``, DDS reception stamps are
        system time): how long a block waited before :meth:`blocks` got it counts in its lag.  Default: the
        stamps are only an order (a block counts as received when handed in).

    Raises
    ------
    NodeConfigError
        GMSS options the monitor refuses for these models.
    """

    #: Load quantities read from the coupling node, in status order.
    LOADS = ("interface_force", "member_load")

    def __init__(self, spacecraft: Any, launch_vehicle: Any, config: BoundsConfig, *, name: str = "bounds",
                 publisher_count: Callable[[str], int] | None = None,
                 clock: Callable[[], float] = time.monotonic,
                 received_clock: Callable[[], int] | None = None) -> None:
        from gmss_ros.dynamics._kernels import warm_up
        from gmss_ros.dynamics.srs import warm_up as srs_warm_up

        warm_up()  # numba kernels loaded now, not on the first block
        srs_warm_up()
        self.spacecraft, self.launch_vehicle, self.config, self.name = spacecraft, launch_vehicle, config, name
        self._publisher_count = publisher_count or (lambda topic: 0)
        self._clock = clock
        self._received_clock = received_clock
        self.design_limit_g = config.design_limit_g
        self.lag_limit = config.lag_limit
        #: Kernel threads of the force side (the ``threads`` parameter; auto resolved for these models).
        self.threads = config.threads or auto_threads(len(config.options.tunings) * len(spacecraft.omega_s)
                                                      * launch_vehicle.n_modes)
        self._validation = validation_status(spacecraft, config.options.payload, config.options.bound_rule)
        self.loads = self.LOADS if spacecraft.member_coefficients is not None else self.LOADS[:1]
        self.monitor = None
        self._build_monitor(config.dt or 1e-3)  # validate the GMSS options now (bad options: exit 2)
        self._calibration = self.monitor.calibration  # the factors of the outputs (coverage; read once, at start)
        # force-side numerics (LV-alone analysis, Eq. 25 base-drive peaks) run in a worker thread, in order,
        # overlapping the response side (transient maxima, SRS) and the message handling of the caller's thread;
        # at most one batch runs and one waits (blocks accepted meanwhile join the waiting one: a worker that
        # fell behind catches up in larger batches instead of a queue of small ones)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="bounds_force")
        self._batch_lock = threading.Lock()
        if config.dt is None:
            self.monitor = None  # built once the sample interval is known
        self._start_run(final_timeout=config.final_timeout, stall_timeout=config.stall_timeout)

    def _start_run(self, *, final_timeout: float, stall_timeout: float) -> None:
        """Fresh streams and state (what :meth:`reset` and the constructor share; the monitor is theirs)."""
        sc, lv, cfg = self.spacecraft, self.launch_vehicle, self.config
        tol, names = cfg.time_tolerance, cfg.check_channel_names
        modes = list(lv.mode_labels or [f"mode_{k + 1}" for k in range(lv.n_modes)])
        self.force = Input(StreamChecker(MODAL_FORCE, modes, cfg.dt, tol, names and bool(lv.mode_labels)))
        self.response = Input(StreamChecker(ACCELERATION, list(sc.labels), cfg.dt, tol, names))
        self.bounds_state = BoundsState(self.force, self.response, final_timeout=final_timeout,
                                        stall_timeout=stall_timeout, clock=self._clock)
        self.bounds_state.dt = cfg.dt
        self._loads = {q: StreamChecker(LOAD_TOPICS[q], list(sc.interface_labels if q == "interface_force" else
                                                             sc.member_labels), cfg.dt, tol, names)
                       for q in self.loads}
        self._srs_points = cfg.srs.points_per_octave  # 0 once a sample rate leaves no SRS grid
        self.srs = None
        self._notes: list[str] = []  # the library's warnings of this segment (summary key 'notes')
        self._pending: list[list] = [[], []]  # accepted, not yet fed (force, response) blocks of a call
        self._arrived: float | None = None  # when the oldest block of the current call was received (clock)
        self._last_rows: tuple | None = None  # ((segment, state), statuses) of the last running summary
        self._inflight: deque = deque()  # (future, _ForceBatch) in submission order
        self._out: list[Output] = []

    # ------------------------------------------------------------------ life cycle

    def reset(self) -> None:
        """Start over as just constructed (a new run): the worker's batches are waited for and dropped."""
        self._harvest(wait=True)
        dt = self.config.dt
        if dt is None:
            self.monitor = None
        elif self.monitor is not None and self.monitor.dt == dt:
            self.monitor.reset()
        else:  # (another event's sample interval)
            self._build_monitor(dt)
        st = self.bounds_state
        self._start_run(final_timeout=st.final_timeout, stall_timeout=st.stall_timeout)
        self.bounds_state.resets = st.resets + 1

    def end_run(self, why: str) -> list[Output]:
        """The run ends now (the node is deactivated or shut down): a summary due is published, else the end state
        of a run cut short -- ``incomplete`` (``no_data`` when nothing arrived), never ``final`` -- with ``why`` in
        its reason; nothing when an end state was published already."""
        st = self.bounds_state
        self._poll()
        if st.final_state is None:
            counts = self._counts()
            got = counts is not None and (counts[0] > 0 or counts[1] > 0)
            st.taint(f"the run ended before the end of the bag ({why})" if st.announced is None else
                     f"the run ended before every announced sample arrived ({why})")
            self._drain()
            self._publish_final("incomplete" if got or st.rejects else "no_data")
        return self._take()

    def close(self) -> None:
        """Stop the force worker (batches not yet run are dropped)."""
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> BoundsPipeline:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def update(self, *, design_limit_g: float | None = None, final_timeout: float | None = None,
               stall_timeout: float | None = None, lag_limit: float | None = None) -> None:
        """Run-time changes of the parameters that allow them (the others are read-only)."""
        if design_limit_g is not None:
            self.design_limit_g = float(design_limit_g)
        if lag_limit is not None:
            self.lag_limit = float(lag_limit)
        if final_timeout is not None:
            self.bounds_state.final_timeout = float(final_timeout)
        if stall_timeout is not None:
            self.bounds_state.stall_timeout = float(stall_timeout)

    # ------------------------------------------------------------------ what the node hands in

    def blocks(self, items: Sequence[tuple[str, Any, int]]) -> list[Output]:
        """Blocks of ``/lv/modal_force`` (``"force"``) and ``/sc/acceleration`` (``"response"``).

        Parameters
        ----------
        items : sequence of (input, block, received)
            ``input`` ``"force"`` or ``"response"``; ``block`` a serialized block (bytes) or a
            ``Float64MultiArray``; ``received`` its DDS reception time stamp (ns; the order of arrival).
        """
        trace("cb start")
        st = self.bounds_state
        self._harvest()
        st.data_again()
        st.arrived()
        self._drain()
        if len(items) > 1:
            items = sorted(items, key=lambda it: it[2])
        self._arrived = self._arrival(items[0][2]) if items else self._clock()
        for which, msg, _ in items:
            inp = self.force if which == "force" else self.response
            v = inp.checker.check(msg)
            if not v.accepted:
                self._report("error", v.message + " (skipped)")
                st.rejected(inp, v)
                continue
            if not self._ensure_dt(inp.checker.dt) or not self._place(inp, v):
                continue
            self._pending[inp is self.response].append(v)
        trace("cb checked %d F%d R%d", len(items), len(self._pending[0]), len(self._pending[1]))
        self._check_publishers()  # after the batch: a new segment started in it has no reasons yet
        self._flush()
        self._check_lag()
        self._poll()
        trace("cb end")
        return self._take()

    def load(self, quantity: str, msg: Any) -> list[Output]:
        """A block of ``/sc/interface_force`` or ``/sc/member_load``: checked, then its running peaks fed to the
        monitor when it is of the current segment."""
        st = self.bounds_state
        chk = self._loads[quantity]
        if chk.dt is None and st.dt is not None:
            chk.dt = st.dt
        v = chk.check(msg)
        if not v.accepted:
            self._report("error", v.message + " (skipped)")
            return self._take()
        if self.monitor is None or not accept_load_block(float(v.times[0]), st.segment_start, st.dt, chk.tolerance):
            return self._take()
        was_lagging = self._loads_lagging()
        try:
            self.monitor.update_load(quantity, v.values, v.times)
        except ValueError as exc:
            self._report("error", f"{chk.topic}: monitor rejected a block ({exc}); skipped")
            return self._take()
        st.load_fed()
        if was_lagging and not self._loads_lagging():
            self._poll()  # the loads just caught up: a final summary waiting for them may be due (else: the timer)
        return self._take()

    def player_status(self, text: str) -> list[Output]:
        """A ``/player/status`` (JSON): the end-of-bag marker, the player's state."""
        try:
            status = json.loads(text)
        except ValueError:
            self._report("error", f"{STATUS}: not JSON: {text[:80]!r}")
            return self._take()
        if not isinstance(status, dict):
            self._report("error", f"{STATUS}: not a JSON object: {text[:80]!r}")
            return self._take()
        if self.bounds_state.player_status(status):
            self._emit(Log("info", f"end of bag announced: {self.bounds_state.announced} samples"))
            self._poll()
        return self._take()

    def event_info(self, text: str) -> list[Output]:
        """A ``/lv/event_info`` (JSON): the event played; another event id or sample interval starts over."""
        info = EventInfo.from_json(text)
        if info is None:
            self._report("error", f"{EVENT_INFO}: not a JSON object: {text[:80]!r}")
            return self._take()
        st = self.bounds_state
        new = st.event_info(info)
        self._drain()
        if new:
            self._new_event(info)
        if st.dt is None:
            self._ensure_dt(info.dt)
        return self._take()

    def tick(self) -> list[Output]:
        """The harvest timer (while :attr:`in_flight`): count the force batches the worker finished, check the
        lag."""
        if self._harvest():
            self._poll()
        self._check_lag()
        return self._take()

    def periodic(self) -> list[Output]:
        """The ``publish_rate`` timer: a summary due now, the running results when they changed, ``/diagnostics``."""
        st = self.bounds_state
        self._check_lag()
        # consistent statistics (a final summary due now is published first); a worker that fell behind is not
        # waited for (the caller's thread keeps taking blocks and reporting the lag): the last running summary is
        # published again with the lagging reason (its results and counts as they were), no new running results
        lagging = st.lagging and self._inflight
        self._harvest(wait=not lagging)
        self._poll(stall=True)
        values = self.inputs_values()
        statuses: list[Status] = []
        if lagging:
            last = self._last_rows
            if last is not None and last[0] == (st.segment, st.state) and st.final_state is None:
                why = st.reason()
                rows = [replace(r, values={**r.values, "reason": why}) for r in last[1]]
                self._emit(Summary(tuple(rows), st.state, final=False))
                statuses += rows
        elif st.final_state is None and st.dirty:
            tbl = self._table()
            if tbl is not None:
                rows = self._summary_statuses(tbl, st.state)
                self._last_rows = ((st.segment, st.state), rows)
                self._emit(Summary(tuple(rows), st.state, final=False))
                self._emit(self._running(tbl))
                statuses += rows
                st.dirty = False
        elif st.final_state is not None:
            tbl = self._table()
            if tbl is not None:
                statuses += self._summary_statuses(tbl, st.final_state)
        self._emit(Diagnostics(None, "", values, tuple(statuses)))
        return self._take()

    # ------------------------------------------------------------------ what the node reads

    @property
    def in_flight(self) -> bool:
        """Force batches are with the worker (the node runs its harvest timer meanwhile)."""
        return bool(self._inflight)

    @property
    def publishes_envelope(self) -> bool:
        """``/gmss/envelope`` is published (``srs_points_per_octave`` > 0)."""
        return bool(self.config.srs.points_per_octave)

    def summary_dofs(self) -> list[str]:
        """The labels of the summary's rows."""
        return [self.spacecraft.labels[k] for k in select_dofs(self.spacecraft, self._dofs())]

    def inputs_values(self) -> dict[str, Any]:
        """Key-values of the node's ``<name>: inputs`` status: counters, stream state (in order)."""
        f, r, ev, m = self.force, self.response, self.bounds_state, self.monitor
        return dict(
            force_blocks=f.checker.blocks_in,
            force_samples=f.checker.samples_in,
            force_blocks_skipped=f.checker.blocks_bad,
            force_discarded=f.discarded,
            response_blocks=r.checker.blocks_in,
            response_samples=r.checker.samples_in,
            response_blocks_skipped=r.checker.blocks_bad,
            response_discarded=r.discarded,
            **{f"{q}_samples": (m.n_load_samples[q] if m else 0) for q in self.loads},
            monitor_force_samples=m.n_force_samples if m else 0,
            monitor_response_samples=m.n_response_samples if m else 0,
            segment_start_s=ev.segment_start,
            resets=ev.resets,
            announced_samples=ev.announced,
            state=ev.state,
            reason=ev.reason(),
            dt_s=ev.dt,
            threads=self.threads,
            lag_s=ev.lag_s,
            lag_max_s=ev.lag_max,
            lagging=ev.lagging,
        )

    # ------------------------------------------------------------------ outputs

    def _emit(self, item: Output) -> None:
        self._drain()
        self._out.append(item)

    def _report(self, level: Level, text: str) -> None:
        self._emit(Event(level, text, self.inputs_values()))

    def _drain(self) -> None:
        """The state's reports, as events (in order, before anything emitted after them)."""
        reports = self.bounds_state.reports
        while reports:
            level, text = reports.pop(0)
            self._out.append(Event(level, text, self.inputs_values()))

    def _take(self) -> list[Output]:
        self._drain()
        out, self._out = self._out, []
        return out

    # ------------------------------------------------------------------ library calls

    def _dofs(self) -> list[str] | None:
        return list(self.config.dofs) if self.config.dofs else None

    def _quiet(self, fn: Callable, *a: Any) -> Any:
        """Call ``fn(*a)``, collecting the library's warnings as notes (reported on the summary)."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out = fn(*a)
        for w in caught:
            text = str(w.message)
            if text not in self._notes:
                self._notes.append(text)
        return out

    def _build_monitor(self, dt: float) -> None:
        from gmss_ros.dynamics.monitor import GMSSMonitor

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "0 s of force history": nothing fed yet
                self.monitor = GMSSMonitor(self.spacecraft, self.launch_vehicle, dt, options=self.config.options,
                                           dofs=self._dofs(), threads=self.threads)
                self.monitor.warm_up()
        except (ValueError, TypeError) as exc:
            raise NodeConfigError(f"GMSS options: {exc}") from None

    def calibration_notes(self) -> list[str]:
        """Which calibration factor is applied to which output class, and why (empty without a ``coverage``)."""
        cal = getattr(self.monitor, "calibration", None) or self._calibration
        if not cal:
            return []
        from gmss_ros.dynamics.calibration import calibration_note

        return calibration_note([c for q in cal.values() for c in q])

    def _build_srs(self, dt: float) -> None:
        from gmss_ros.dynamics.srs import SRSStream, srs_grid

        cfg = self.config.srs
        sr = 1.0 / dt
        fmax = min(cfg.f_max, 0.45 * sr)
        try:
            if fmax <= cfg.f_min:
                raise ValueError(f"srs_f_min {cfg.f_min} Hz is not below 0.45 x the sample rate {sr:.6g} Hz")
            # the grid of `gmss report` too
            self.srs = SRSStream(sr, srs_grid(cfg.f_min, cfg.f_max, self._srs_points, sr), cfg.q,
                                 self.spacecraft.n_out, intersample=cfg.intersample)
        except ValueError as exc:
            self._srs_points = 0
            self._report("error", f"SRS envelope disabled: {exc}")
        else:
            if fmax < cfg.f_max:
                self._emit(Log("warning", f"srs_f_max {cfg.f_max} Hz lowered to {fmax:.6g} Hz (0.45 x sample rate)"))

    def _ensure_dt(self, dt: float | None) -> bool:
        """Make sure the monitor and the SRS exist once the sample interval is known."""
        if dt is None:
            return False
        st = self.bounds_state
        if st.dt is None:
            st.dt = dt
        dt = st.dt
        for inp in (self.force, self.response):
            if inp.checker.dt is None:
                inp.checker.dt = dt
        if self.monitor is None:
            try:
                self._build_monitor(dt)
            except NodeConfigError as exc:
                self._report("error", f"cannot set up the GMSS monitor for dt={dt!r} s: {exc}; block skipped")
                return False
        if self.srs is None and self._srs_points:
            self._build_srs(dt)
        return True

    def _reset_monitor(self) -> None:
        self.monitor.reset()
        if self.srs is not None:
            self.srs.reset()

    def _counts(self) -> Counts | None:
        m = self.monitor
        return None if m is None else Counts(m.n_force_samples, m.n_response_samples, bool(self._inflight))

    def _arrival(self, received: int) -> float:
        """When a block with DDS reception stamp ``received`` arrived, on the pipeline's clock (now, without a
        ``received_clock``)."""
        now = self._clock()
        if self._received_clock is None or received <= 0:
            return now
        waited = (self._received_clock() - received) * 1e-9
        return now - waited if 0.0 < waited < 3600.0 else now  # (a stamp of another clock: not used)

    def _check_lag(self) -> None:
        """The lag (s): how long the oldest block received and not yet in the monitor has waited (the force
        worker's oldest batch, the blocks of the current call); :meth:`BoundsState.lag` reports it."""
        now = self._clock()
        oldest = min([self._inflight[0][1].arrived] if self._inflight else [], default=now)
        if self._arrived is not None:
            oldest = min(oldest, self._arrived)
            self._arrived = None
        self.bounds_state.lag(max(0.0, now - oldest), self.lag_limit)
        self._drain()

    def _loads_lagging(self) -> bool:
        """A load stream that has a publisher holds fewer samples than /sc/acceleration (the final summary waits
        for it; a stream nobody publishes is not waited for: its rows are ``incomplete`` at once)."""
        m = self.monitor
        return m is not None and any(m.n_load_samples[q] < m.n_response_samples
                                     and self._publisher_count(LOAD_TOPICS[q]) > 0 for q in self.loads)

    # ------------------------------------------------------------------ segments and events

    def _check_publishers(self) -> None:
        """Taint the segment while more than one node publishes ``/lv/modal_force``.

        Checked once per call, after its blocks: two interleaved players' blocks start new segments (time goes
        back) and a new segment starts with no reasons, so checking after the placement keeps this one, the
        cause, in the segment before any summary is due.
        """
        n_pub = self._publisher_count(MODAL_FORCE)
        if n_pub > 1:  # (remembered once per segment: taint keeps each reason once)
            self.bounds_state.taint(f"{n_pub} publishers on {MODAL_FORCE} (two players at once?): the blocks of "
                                    "different streams are mixed")
            self._drain()

    def _place(self, inp: Input, v: Verdict) -> bool:
        """Whether an accepted block is fed (:meth:`BoundsState.place`); a new segment resets the monitor."""
        st = self.bounds_state
        where = st.place(inp, v)
        self._drain()
        if where == "new":
            self._settle()  # accepted blocks of the ending segment are fed before the reset
            was = st.segment
            if st.new_segment(inp, v):
                self._reset_monitor()
            self._notes = []
            st.segment_started(inp, v, was)
            self._drain()
        return where != "discard"

    def _settle(self) -> None:
        """Before any reset: feed the accepted blocks, wait for the worker, publish a summary now due."""
        fed = self.force.fed + self.response.fed
        self._flush()
        self._harvest(wait=True)
        if self.force.fed + self.response.fed != fed:
            self._poll()

    def _new_event(self, info: EventInfo) -> None:
        """A new ``/lv/event_info`` (another event id or sample interval): start from scratch."""
        st = self.bounds_state
        self._settle()
        dt_changed = info.dt is not None and info.dt != st.dt
        for inp in (self.force, self.response):
            inp.checker.start_event(info.dt if dt_changed else inp.checker.dt)
        if dt_changed:
            st.dt = info.dt
            self.monitor = None  # rebuilt (and the SRS) for the new sample interval by _ensure_dt
            self.srs = None
        elif self.monitor is not None:
            self._reset_monitor()
        st.new_event()
        self._notes = []
        self._ensure_dt(st.dt)
        self._report("warn", f"{EVENT_INFO}: new event {info.event_id} (dt={st.dt!r} s): monitor reset")

    # ------------------------------------------------------------------ feeding the monitor

    def _force_job(self, batch: _ForceBatch) -> None:
        """Worker thread: feed a force batch to the monitor (closed to new blocks from now on)."""
        with self._batch_lock:
            batch.started = True
            values = _stacked(batch.blocks)
        trace("job %d", len(values))
        self.monitor.update_force(values)
        trace("job end")

    def _harvest(self, wait: bool = False) -> int:
        """Account for the force batches the worker finished (all of them with ``wait``), in order; return how
        many."""
        done = 0
        while self._inflight and (wait or self._inflight[0][0].done()):
            fut, fb = self._inflight.popleft()
            batch = fb.blocks
            exc = fut.exception()
            if exc is not None:
                if not isinstance(exc, ValueError):
                    raise exc
                self.bounds_state.taint(f"{MODAL_FORCE}: monitor rejected {len(batch)} block(s) from "
                                        f"t={float(batch[0].times[0]):.9g} s ({exc}); skipped")
                self._drain()
                continue
            self._fed(self.force, batch)
            done += 1
        return done

    def _flush(self) -> None:
        """Feed the pending accepted blocks of both inputs (one batch per input): the force batch to the worker
        (counted by :meth:`_harvest` once done), the response batch here, meanwhile."""
        force, response = self._pending
        self._pending = [[], []]
        if force:
            with self._batch_lock:
                waiting = self._inflight[-1][1] if self._inflight else None
                if waiting is not None and not waiting.started:
                    waiting.blocks.extend(force)  # (the worker has not taken it yet)
                    force = []
            if force:
                fb = _ForceBatch(force, self._arrived if self._arrived is not None else self._clock())
                self._inflight.append((self._pool.submit(self._force_job, fb), fb))
        if response:
            values = _stacked(response)
            try:
                self._quiet(self.monitor.update_response, values)
                if self.srs is not None:
                    self._quiet(self.srs.update, values)
            except ValueError as exc:
                self.bounds_state.taint(f"{ACCELERATION}: monitor rejected {len(response)} block(s) from "
                                        f"t={float(response[0].times[0]):.9g} s ({exc}); skipped")
                self._drain()
                return
            self._fed(self.response, response)

    def _fed(self, inp: Input, batch: list) -> None:
        for v in batch:
            self.bounds_state.fed(inp, v.times.shape[0], float(v.times[-1]))
            trace("fed %s %r", "F" if inp is self.force else "R", float(v.times[0]))

    # ------------------------------------------------------------------ the summary

    def _poll(self, *, stall: bool = False) -> None:
        """Publish the end-of-bag summary when :meth:`BoundsState.poll` says it is due."""
        st = self.bounds_state
        due = st.poll(self._counts(), stall=stall)
        if due == SETTLE:
            self._harvest(wait=True)  # every submitted force batch counted
            due = st.poll(self._counts(), settled=True, lagging=self._loads_lagging())
        self._drain()
        if due is not None:
            self._publish_final(due)

    def _publish_final(self, state: str) -> None:
        st = self.bounds_state
        trace("final start")
        tbl = self._table()
        self._check_lag()  # (every block is in: a lag is over)
        if tbl is None and state not in ("incomplete", "no_data"):
            st.published(None)  # (no table, yet complete: cannot happen) no_data
            self._drain()
            return
        if tbl is None and state == "incomplete" and not st.rejects and self.monitor is not None:
            # data came, but the current segment has none of one input: NaN rows, ERROR
            m = self.monitor
            for what, n in (("force", m.n_force_samples), ("response", m.n_response_samples)):
                if n == 0:
                    st.taint(f"no {what} samples in the current segment at the end of the bag")
        msg = st.published(state, self._counts())
        self._drain()
        trace("table")
        statuses = self._summary_statuses(tbl, state) if tbl is not None else self._row_statuses(
            self._nan_rows(), state)
        self._emit(Summary(tuple(statuses), state, final=True))
        if tbl is not None:
            self._emit(self._running(tbl))
        self._emit(Log("info" if state == "final" else "warning", msg))
        level: Level = "ok" if state == "final" else "error" if state in ("incomplete", "no_data") else "warn"
        self._emit(Diagnostics(level, msg, self.inputs_values(), tuple(statuses)))
        if state == "final":
            self._emit(Log("info", "\n" + tbl.format()))

    def _table(self):
        self._harvest(wait=True)  # every submitted force batch is in the statistics
        m = self.monitor
        if m is None or m.n_force_samples == 0 or m.n_response_samples == 0:
            return None
        return self._quiet(m.table)

    def _nan_rows(self) -> list[Row]:
        """Summary rows without results (NaN: ERROR in every state, :func:`row_verdict`)."""
        labels, nan = self.spacecraft.labels, float("nan")
        rows = []
        dofs = self.monitor.dofs if self.monitor is not None else select_dofs(self.spacecraft, self._dofs())
        for k in dofs:
            node, dof = parse_label(labels[k])
            rows.append(Row(node=node, dof=dof, label=labels[k], transient_g=nan, bound_g=nan, ratio=nan,
                            eq31_g=nan, eq32_g=nan))
        return rows

    def _notes_text(self) -> str:
        """The summary key ``notes``: the library's warnings, then the lag of this segment (when it lagged)."""
        lag = self.bounds_state.lag_note()
        return "; ".join(self._notes + ([lag] if lag else []))

    def _row_statuses(self, rows: Sequence[Any], state: str) -> list[Status]:
        m = self.monitor
        return acceleration_statuses(
            self.name, self.spacecraft.name, rows, state, self.bounds_state.reason(), self.design_limit_g,
            m.n_force_samples if m is not None else 0, m.n_response_samples if m is not None else 0,
            self._notes_text(), self._validation["acceleration"])

    def _summary_statuses(self, tbl: Any, state: str) -> list[Status]:
        """The Table-1 statuses, then those of the loads."""
        out = self._row_statuses(tbl.rows, state)
        m = self.monitor
        tables = {q: self._quiet(lambda q=q: m.table(q, bounds=tbl.bounds)) for q in self.loads}
        return out + load_statuses(self.name, self.spacecraft.name, tables, state, self.bounds_state.reason(),
                                   m.n_load_samples, m.n_response_samples, self._notes_text(),
                                   validation=self._validation)

    def _running(self, tbl: Any) -> Running:
        b = tbl.bounds
        values = np.column_stack([tbl.transient_peak, b.envelope("A_eq31"), b.envelope("A_eq32")]).reshape(1, -1)
        names = [f"{lab}.{q}" for lab in self.spacecraft.labels for q in ("transient", "eq31", "eq32")]
        t = self.force.last_fed if self.force.last_fed is not None else 0.0
        env = None
        if self.publishes_envelope and self.srs is not None and self.srs.n_samples:
            env = (self.srs.freq, self.srs.envelope, list(self.spacecraft.labels))
        return Running(t, values, names, env)
