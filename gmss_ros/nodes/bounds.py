"""Bounds node: running GMSS bounds, SRS envelopes and the Table-1 summary of a load event.

The node feeds LV modal forces to :class:`gmss_ros.dynamics.monitor.GMSSMonitor`
(LV-alone analysis, v_0l, base-drive peaks: Eqs. 24-32) and the coupled spacecraft
accelerations from the ``coupling`` node to the same monitor (running transient
maxima) and to :class:`gmss_ros.dynamics.srs.SRSStream` (SRS envelopes).  It publishes
the running results at ``publish_rate`` and, at the end of the bag, the final
summary, which equals :func:`gmss_ros.dynamics.table1` on the same data.  All numbers
come from :mod:`gmss_ros.dynamics`.

Parameters
----------
``spacecraft``, ``launch_vehicle``, ``model_dir`` (string, read-only)
    Models, resolved as by the ``coupling`` node.
``dt`` (double, s, read-only, default 0)
    Sample interval; 0 = from ``/lv/event_info`` or the first block with >= 2 samples.
``time_tolerance`` (double, fraction of dt, default 1e-3), ``check_channel_names`` (bool, default true)
    Stream checks, as in the ``coupling`` node.
``tunings`` (double[], default [0.0, 0.05, -0.05]), ``method`` (``eq22``), ``weights``
(``calibrated``), ``interface`` (``lv_alone``), ``payload`` (``unloaded``), ``bound_rule``
(``eq31``), ``dofs`` (string[], default: every ``n<node>_d1..3``) -- all read-only
    GMSS options, see :class:`~gmss_ros.dynamics.monitor.GMSSMonitor` and
    :func:`~gmss_ros.dynamics.table1`.
``design_limit_g`` (double, g, default 0 = none)
    Design limit load: a summary row is ERROR when its transient exceeds it.
``publish_rate`` (double, Hz, default 2)
    Rate of ``/gmss/bounds``, ``/gmss/envelope``, ``/gmss/summary`` and ``/diagnostics``.
``srs_q`` (double, default 10), ``srs_f_min`` / ``srs_f_max`` (double, Hz, default 2 / 500),
``srs_points_per_octave`` (int, default 6; 0 disables the envelope), ``srs_intersample``
(bool, default false) -- read-only
    SRS of the SC accelerations (abs. acceleration, maximax); frequencies at or above
    half the sample rate are dropped.
``final_timeout`` (double, s, default 10)
    After the end-of-bag marker, publish the final summary marked ``incomplete`` when
    samples are still missing and none arrived for this long (superseded by a
    ``final`` one if they do arrive later).
``stall_timeout`` (double, s, default 5)
    Report ``stalled`` (ERROR) when data stop for this long before the end of the bag
    (player killed, network down); a node that received nothing says so after this long.
``publish_latency`` (bool, default false)
    Publish ``/gmss/latency`` (see below).

Subscribed topics
-----------------
``/lv/modal_force``, ``/sc/acceleration`` (blocks, RELIABLE + VOLATILE + KEEP_ALL);
``/player/status`` and ``/lv/event_info`` (``std_msgs/String`` JSON, latched).

Published topics
----------------
``/gmss/summary`` (``diagnostic_msgs/DiagnosticArray``, RELIABLE + TRANSIENT_LOCAL, depth 1)
    One ``DiagnosticStatus`` per summary DOF, ``name = "bounds: <label>"``,
    ``hardware_id`` = spacecraft name, key-values ``node``, ``dof``, ``label``,
    ``transient_g``, ``bound_g``, ``ratio`` (bound/transient), ``eq31_g``, ``eq32_g``
    (floats written with ``repr``: exact), ``design_limit_g``, ``state``
    (``running``, ``final``; ``incomplete``, ``partial``, ``stalled``: see "Completeness"),
    ``reason`` (why the results are not the event's, empty otherwise), ``force_samples``,
    ``response_samples``, ``notes`` (library warnings, e.g. a record shorter than
    one period of the lowest mode).  For a valid stream (``running``, ``final``): level OK
    while transient <= bound, WARN when the transient exceeds the bound, ERROR when it
    exceeds ``design_limit_g``; otherwise WARN with the reason and no exceedance claimed;
    a non-finite transient or bound is ERROR in every state.
    Published at ``publish_rate`` while data arrive, and once with ``state = final``
    at the end of the bag (then not again until the stream restarts).
``/diagnostics`` (``DiagnosticArray``, RELIABLE, KEEP_LAST(100))
    The same statuses at ``publish_rate`` plus ``bounds: inputs`` (counters, stream
    state, ``force_publishers`` / ``response_publishers`` / ``status_publishers`` =
    matched publishers of the inputs); stream events (bad block, gap, loop/restart ->
    monitor reset) immediately.
``/gmss/bounds`` (``std_msgs/Float64MultiArray``, latched)
    A one-sample block (layout of :mod:`gmss_ros.io.blocks`): column 0 the stream time
    (s, last modal-force sample fed), then for each output DOF ``<label>`` of
    ``sc.labels`` the channels ``<label>.transient`` (running max of
    ``|/sc/acceleration|``), ``<label>.eq31``, ``<label>.eq32`` (GMSS acceleration
    bounds, envelope over the tunings), m/s^2.
``/gmss/envelope`` (``std_msgs/Float64MultiArray``, latched)
    Running SRS envelopes: ``layout.dim[0]`` ``label="frequency"``, ``size=F``,
    ``stride=F*(C+1)``; ``layout.dim[1]`` ``label="frequency_hz,<label_1>,...,<label_C>"``
    (the ``sc.labels``), ``size=stride=C+1``; ``data`` row-major (F, C+1): column 0 the
    oscillator natural frequency (Hz), columns 1..C the maximax absolute-acceleration
    SRS (m/s^2, Q = ``srs_q``) of each output DOF.
``/gmss/latency`` (block, RELIABLE + KEEP_ALL, only with ``publish_latency``)
    One sample per block fed on both inputs: column 0 the block's first sample time
    (s), channel ``latency_s``: wall time from the ``/lv/modal_force`` block's DDS
    source timestamp to the end of the later of its two monitor updates.

Stream segments
---------------
The monitor covers one *segment* of contiguous data.  A discontinuity of
``/lv/modal_force`` (time gap, repeated/backward time: loop or restart) or a
backward time on ``/sc/acceleration`` resets the monitor and the SRS (WARN on
``/diagnostics``); the other input joins the new segment when its own data reach the
segment start (after a loop: when it, too, goes back in time), its blocks of the old
segment are discarded (counted).  A gap in ``/sc/acceleration`` alone is reported
and its samples are missing from the transient maxima.  Bad blocks (layout, channel
count/names, NaN/Inf, spacing) are reported (ERROR) and skipped.  The final summary
is ``final`` only when the segment holds every sample the player announced.

Completeness
------------
``/lv/event_info`` names the event (id, first sample, samples per pass, partial replay).
A segment that does not start at the event's first sample (start of the stream missed,
a gap, a restart mid-event), a ``/sc/acceleration`` stream that joins late or has a gap
(coupling node started or restarted mid-event: its responses start from rest), two
publishers on ``/lv/modal_force``, or blocks the monitor rejected make the state
``incomplete`` at once (ERROR on ``/diagnostics`` with the reason); at the end of the bag
the summary is published as ``incomplete``, ``partial`` (a complete ``start_offset`` /
``duration`` replay) or ``final``.  Silence for ``stall_timeout`` before the end of the
bag is ``stalled``; an end of bag with nothing received is ``no_data``.  A new event
(another ``event_id`` or sample interval) resets everything.
"""
from __future__ import annotations

import array
import json
import time
import warnings
from collections import OrderedDict, deque
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from gmss_ros.io.bag import EVENT_INFO_TOPIC, MODAL_FORCE_TOPIC
from gmss_ros.io.blocks import encode_block
from gmss_ros.nodes._common import (
    NodeConfigError,
    block_publisher_qos,
    block_subscription_qos,
    declare_parameters,
    latched_qos,
    run_node,
    take_queued,
    trace,
    with_message_info,
)
from gmss_ros.nodes.coupling import (
    ACCELERATION_TOPIC,
    DIAGNOSTICS_DEPTH,
    DIAGNOSTICS_TOPIC,
    ERROR,
    OK,
    PERIODIC_TEXT,
    WARN,
    key_values,
    level_byte,
    load_models,
    params_file_dirs,
)
from gmss_ros.nodes.stream import EventInfo, StreamChecker, Verdict, missing_start
from gmss_ros.nodes._params import BOUNDS
from gmss_ros.nodes._startup import ShutdownRequest, launch

__all__ = [
    "SUMMARY_TOPIC",
    "BOUNDS_TOPIC",
    "ENVELOPE_TOPIC",
    "LATENCY_TOPIC",
    "STATUS_TOPIC",
    "encode_envelope",
    "decode_envelope",
    "summary_rows",
    "BoundsNode",
    "main",
    "run",
]

SUMMARY_TOPIC = "/gmss/summary"
BOUNDS_TOPIC = "/gmss/bounds"
ENVELOPE_TOPIC = "/gmss/envelope"
LATENCY_TOPIC = "/gmss/latency"
STATUS_TOPIC = "/player/status"
_MAX = 1e9


# --------------------------------------------------------------------------- message layouts


def encode_envelope(freq: np.ndarray, envelope: np.ndarray, channels: Sequence[str]) -> Float64MultiArray:
    """Build the ``/gmss/envelope`` message (layout in the module docstring).

    Parameters
    ----------
    freq : (F,) array_like
        Natural frequencies, Hz.
    envelope : (F, C) array_like
        SRS values, m/s^2.
    channels : sequence of str
        The C channel names.
    """
    f = np.asarray(freq, dtype=np.float64)
    env = np.asarray(envelope, dtype=np.float64)
    if env.shape != (f.shape[0], len(channels)):
        raise ValueError(f"envelope: expected shape ({f.shape[0]}, {len(channels)}), got {env.shape}")
    mat = np.empty((f.shape[0], env.shape[1] + 1))
    mat[:, 0] = f
    mat[:, 1:] = env
    width = mat.shape[1]
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="frequency", size=f.shape[0], stride=f.shape[0] * width),
        MultiArrayDimension(label=",".join(["frequency_hz", *channels]), size=width, stride=width),
    ]
    msg.data = array.array("d", mat.tobytes())
    return msg


def decode_envelope(msg: Any) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Parse a ``/gmss/envelope`` message into ``(freq (F,), envelope (F, C), channels)``.

    Raises
    ------
    ValueError
        The layout is not the envelope layout.
    """
    dims = list(msg.layout.dim)
    if len(dims) != 2 or dims[0].label != "frequency" or not dims[1].label.startswith("frequency_hz"):
        raise ValueError("not a /gmss/envelope message: layout.dim must be ['frequency', 'frequency_hz,<channels>']")
    names = dims[1].label.split(",")[1:]
    n, width = int(dims[0].size), int(dims[1].size)
    if width != len(names) + 1:
        raise ValueError(f"layout.dim[1].size is {width} but its label names {len(names) + 1} columns")
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size != n * width:
        raise ValueError(f"data has {data.size} elements, layout says {n} x {width}")
    mat = data.reshape(n, width)
    return mat[:, 0].copy(), mat[:, 1:].copy(), names


def summary_rows(msg: DiagnosticArray) -> list[dict[str, str]]:
    """Key-values of every status of a ``/gmss/summary`` message, as dicts of strings (plus ``level``,
    ``name`` and ``message``)."""
    out = []
    for st in msg.status:
        row = {kv.key: kv.value for kv in st.values}
        row["level"] = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
        row["name"] = st.name
        row["message"] = st.message
        out.append(row)
    return out


# --------------------------------------------------------------------------- node


def _stacked(batch: list) -> np.ndarray:
    """The values of a batch of (verdict, info) blocks, stacked in time order."""
    return batch[0][0].values if len(batch) == 1 else np.concatenate([v.values for v, _ in batch])


#: Period (s) of the check for force batches the worker thread finished.
HARVEST_PERIOD = 0.002


@dataclass
class _Input:
    """Book-keeping of one input stream."""

    checker: StreamChecker
    segment: int = 0  # segment the stream is in (0: none)
    need_restart: bool = False  # must go back in time to join the current segment
    discarded: int = 0  # samples of an old segment, dropped
    fed: int = 0  # samples fed to the monitor (all segments)
    last_fed: float | None = None
    done_times: dict = field(default_factory=dict)


class BoundsNode(Node):
    """The ``bounds`` node (see the module docstring).

    Parameters
    ----------
    node_name : str
        Default ``bounds``.
    args : sequence of str, optional
        Command line, used to find ``--params-file`` directories for relative model paths.
    **kwargs
        Passed to :class:`rclpy.node.Node`.

    Raises
    ------
    NodeConfigError
        Bad models or GMSS options; raised before any publisher is created.
    """

    def __init__(self, node_name: str = "bounds", *, args: Sequence[str] | None = None, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        prm = declare_parameters(self, BOUNDS)  # first: an unknown or bad parameter fails before any work
        sc_file, lv_file, model_dir, dt = prm["spacecraft"], prm["launch_vehicle"], prm["model_dir"], prm["dt"]
        tol, check_names, tunings = prm["time_tolerance"], prm["check_channel_names"], prm["tunings"]
        method, weights, interface, payload = prm["method"], prm["weights"], prm["interface"], prm["payload"]
        bound_rule, dofs, self._limit_g, rate = prm["bound_rule"], prm["dofs"], prm["design_limit_g"], prm["publish_rate"]
        self._srs_q, self._srs_fmin, self._srs_fmax = prm["srs_q"], prm["srs_f_min"], prm["srs_f_max"]
        self._srs_ppo, self._srs_inter = prm["srs_points_per_octave"], prm["srs_intersample"]
        self._final_timeout, self._publish_latency = prm["final_timeout"], prm["publish_latency"]
        self._stall_timeout = prm["stall_timeout"]
        from gmss_ros.dynamics._kernels import warm_up
        from gmss_ros.dynamics.srs import warm_up as srs_warm_up

        warm_up()  # numba kernels loaded now, not on the first block
        srs_warm_up()
        if self._srs_ppo and self._srs_fmax <= self._srs_fmin:
            raise NodeConfigError(
                f"parameter 'srs_f_max' ({self._srs_fmax} Hz) must exceed 'srs_f_min' ({self._srs_fmin} Hz)")
        self.add_on_set_parameters_callback(self._on_set_parameters)

        dirs = ([Path(model_dir)] if model_dir else []) + params_file_dirs(args)
        self.spacecraft, self.launch_vehicle = load_models(sc_file, lv_file, dirs)
        self._options = dict(
            tunings=tuple(float(t) for t in tunings), method=method, weights=weights, interface=interface,
            payload=payload, dofs=list(dofs) or None, bound_rule=bound_rule,
        )
        self._notes: list[str] = []
        self.monitor = None
        # Validate the GMSS options now (bad options: exit 2, nothing published).
        self._build_monitor(dt if dt > 0.0 else 1e-3)
        if not dt > 0.0:
            self.monitor = None  # rebuilt once the sample interval is known
        self._dt = dt if dt > 0.0 else None

        lv, sc = self.launch_vehicle, self.spacecraft
        names = check_names and bool(lv.mode_labels)
        modes = list(lv.mode_labels or [f"mode_{k + 1}" for k in range(lv.n_modes)])
        self.force = _Input(StreamChecker(MODAL_FORCE_TOPIC, modes, self._dt, tol, names))
        self.response = _Input(StreamChecker(ACCELERATION_TOPIC, list(sc.labels), self._dt, tol, check_names))
        self.srs = None
        self._pending: list[list] = [[], []]  # accepted, not yet fed (force, response) blocks of a callback
        # force-side numerics (LV-alone analysis, Eq. 25 base-drive peaks) run in a worker thread, in order,
        # overlapping the response side (transient maxima, SRS) and the message handling of this thread
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="bounds_force")
        self._inflight: deque = deque()  # (future, batch) in submission order
        self._harvesting = False
        # finished worker batches are accounted for at the next callback or by this timer, running only while
        # batches are in flight (rclpy 7.1's EventsExecutor has no guard conditions)
        self._harvest_timer = self.create_timer(HARVEST_PERIOD, self._harvest_tick)
        self._harvest_timer.cancel()
        self._segment = 0
        self._segment_start: float | None = None
        self.resets = 0
        self._worst = OK
        self._last_event = ""
        self._announced: int | None = None
        self._done_at: float | None = None
        self.final_state: str | None = None  # "final"/"partial"/"incomplete"/"no_data" once published (segment)
        self._event: EventInfo | None = None  # the event announced on /lv/event_info
        self._invalid: list[str] = []  # why the current segment cannot give the event's loads
        self._stalled = False
        self._player_state: str | None = None  # state of the last /player/status
        self._activity = time.monotonic()  # last block fed or 'playing' status (stall detection)
        self._event_data = False  # a block of the current event was fed
        self._silent_reported = False  # "no data received" said
        self._stall_reason = ""
        self._dirty = False
        self._last_progress = 0.0
        self._latency_src: OrderedDict = OrderedDict()

        self._pub_summary = self.create_publisher(DiagnosticArray, SUMMARY_TOPIC, latched_qos())
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_DEPTH)
        self._pub_bounds = self.create_publisher(Float64MultiArray, BOUNDS_TOPIC, latched_qos())
        self._pub_env = None
        if self._srs_ppo:
            self._pub_env = self.create_publisher(Float64MultiArray, ENVELOPE_TOPIC, latched_qos())
        self._pub_latency = None
        if self._publish_latency:
            self._pub_latency = self.create_publisher(Float64MultiArray, LATENCY_TOPIC, block_publisher_qos())
        self._subs = {
            "force": self.create_subscription(
                Float64MultiArray, MODAL_FORCE_TOPIC, with_message_info(self._on_force), block_subscription_qos(),
                raw=True),
            "response": self.create_subscription(
                Float64MultiArray, ACCELERATION_TOPIC, with_message_info(self._on_response), block_subscription_qos(),
                raw=True),
            "status": self.create_subscription(String, STATUS_TOPIC, self._on_status, latched_qos()),
        }
        self.create_subscription(String, EVENT_INFO_TOPIC, self._on_event_info, latched_qos())
        self.create_timer(1.0 / rate, self._periodic)
        self.get_logger().info(
            f"GMSS bounds of {sc.name} on {lv.name}: {len(self._summary_dofs())} summary DOFs, tunings "
            f"{list(self._options['tunings'])}, {method}/{weights}/{interface}/{payload}, design bound {bound_rule}"
        )

    def destroy_node(self) -> None:
        """Stop the force worker (pending batches are dropped), then destroy the node."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        super().destroy_node()

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Run-time changes of ``design_limit_g`` and ``final_timeout`` (the others are read-only)."""
        for prm in params:
            if prm.name == "design_limit_g":
                self._limit_g = float(prm.value)
            elif prm.name == "final_timeout":
                self._final_timeout = float(prm.value)
            elif prm.name == "stall_timeout":
                self._stall_timeout = float(prm.value)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ library calls

    def _quiet(self, fn, *a):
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
                self.monitor = GMSSMonitor(self.spacecraft, self.launch_vehicle, dt, **self._options)
                self.monitor.warm_up()
        except (ValueError, TypeError) as exc:
            raise NodeConfigError(f"GMSS options: {exc}") from None

    def _summary_dofs(self) -> list[str]:
        from gmss_ros.dynamics.table1 import select_dofs

        return [self.spacecraft.labels[k] for k in select_dofs(self.spacecraft, self._options["dofs"])]

    def _ensure_dt(self, dt: float | None) -> bool:
        """Make sure the monitor and the SRS exist once the sample interval is known."""
        if dt is None:
            return False
        if self._dt is None:
            self._dt = dt
        for inp in (self.force, self.response):
            if inp.checker.dt is None:
                inp.checker.dt = self._dt
        if self.monitor is None:
            try:
                self._build_monitor(self._dt)
            except NodeConfigError as exc:
                self._report(ERROR, f"cannot set up the GMSS monitor for dt={self._dt!r} s: {exc}; block skipped")
                return False
        if self.srs is None and self._srs_ppo:
            from gmss_ros.dynamics.srs import SRSStream

            sr = 1.0 / self._dt
            fmax = min(self._srs_fmax, 0.45 * sr)
            try:
                if fmax <= self._srs_fmin:
                    raise ValueError(f"srs_f_min {self._srs_fmin} Hz is not below 0.45 x the sample rate {sr:.6g} Hz")
                n = max(2, int(round(self._srs_ppo * np.log2(fmax / self._srs_fmin))) + 1)
                self.srs = SRSStream(sr, np.geomspace(self._srs_fmin, fmax, n), self._srs_q, self.spacecraft.n_out,
                                     intersample=self._srs_inter)
            except ValueError as exc:
                self._srs_ppo = 0
                self._report(ERROR, f"SRS envelope disabled: {exc}")
            else:
                if fmax < self._srs_fmax:
                    self.get_logger().warning(
                        f"srs_f_max {self._srs_fmax} Hz lowered to {fmax:.6g} Hz (0.45 x sample rate)")
        return True

    # ------------------------------------------------------------------ stream segments

    def _new_segment(self, t0: float, inp: _Input, other: _Input) -> None:
        self._flush()  # accepted blocks of the ending segment are fed before the reset
        self._harvest(wait=True)
        tol = inp.checker.tolerance * (self._dt or 0.0)
        had = self._segment > 0
        self._segment += 1
        self._segment_start = t0
        inp.segment = self._segment
        inp.need_restart = False
        other.need_restart = other.checker.last_time is not None and other.checker.last_time >= t0 - tol
        if had:
            self.monitor.reset()
            if self.srs is not None:
                self.srs.reset()
            self.resets += 1
        self._notes = []
        self.final_state = None
        self._invalid = []
        self._stalled = False
        self._latency_src.clear()
        self.force.done_times.clear()
        self.response.done_times.clear()

    def _place(self, inp: _Input, other: _Input, v: Verdict) -> bool:
        """Decide whether an accepted block is fed to the monitor (see "Stream segments").

        A new segment (monitor reset) starts only at the first block ever, at a
        discontinuity of a stream that is in the current segment (except a gap of
        ``/sc/acceleration``: reported, fed), or when a stream outside the current
        segment goes back to before its start.  A stream outside the current segment
        joins it at the first block at or after the segment start (after a loop: its
        own restart); its earlier blocks are discarded.
        """
        t0 = float(v.times[0])
        tol = inp.checker.tolerance * (self._dt or 0.0)
        start = self._segment_start
        if start is None:
            new = True
        elif inp.segment == self._segment:
            if v.kind == "continue":
                return True
            if inp is self.response and v.kind == "gap":
                self._taint(v.message + "; these samples are missing from the transient maxima, and responses "
                                        "after a gap are integrated from rest (coupling node restarted?)")
                return True
            new = True
        else:
            at_or_after = t0 >= start - tol
            # (a stream's first block before the segment start is not joined: its samples precede the segment)
            if at_or_after and (v.kind == "first" or not inp.need_restart or v.kind == "restart"):
                inp.segment = self._segment
                inp.need_restart = False
                if t0 > start + tol:
                    self._taint(
                        f"first {t0 - start:.6g} s of {inp.checker.topic} missing (its stream starts at "
                        f"t={t0:.9g} s, the segment at t={start:.9g} s): the coupling node started or restarted "
                        "mid-event, its responses are integrated from rest")
                return True
            new = v.kind == "restart"
            if not new:
                inp.discarded += v.times.shape[0]
                return False
        was = self._segment
        self._new_segment(t0, inp, other)
        late = missing_start(self._event, t0, self._dt, inp.checker.tolerance)
        if late > 0.0:
            what = (f"first {late:.6g} s of the event not received on {inp.checker.topic}" if v.kind == "first"
                    else v.message)
            self._taint(f"{what}: the segment from t={t0:.9g} s does not start at the event's first sample "
                        f"(t={self._event.first_time:.9g} s)")
        elif was:
            self._report(WARN, v.message + f"; monitor reset, new segment from t={t0:.9g} s")
        return True

    def _taint(self, reason: str) -> None:
        """The current segment cannot give the event's loads: say why at once (ERROR), remember it."""
        if reason not in self._invalid:
            self._invalid.append(reason)
            self._dirty = True
            self._report(ERROR, reason + " [summary incomplete]")

    @property
    def state(self) -> str:
        """``running``, ``incomplete``, ``stalled``, or the published end state (``final``, ``partial``, ...)."""
        if self.final_state is not None:
            return self.final_state
        if self._stalled:
            return "stalled"
        if self._silent_reported and not self._event_data:
            return "no_data"
        return "incomplete" if self._invalid else "running"

    def _reason(self) -> str:
        """Why the current results are not the event's final loads ('' when they may be)."""
        out = list(self._invalid)
        if self._stalled:
            out.append(self._stall_reason)
        if self._event is not None and self._event.partial and self.final_state == "partial":
            out.append(self._event.partial)
        return "; ".join(out)

    # ------------------------------------------------------------------ callbacks

    def _on_event_info(self, msg: String) -> None:
        info = EventInfo.from_json(msg.data)
        if info is None:
            self._report(ERROR, f"{EVENT_INFO_TOPIC}: not a JSON object: {msg.data[:80]!r}")
            return
        previous, self._event = self._event, info
        if previous is not None and (info.event_id != previous.event_id or info.dt != previous.dt):
            self._new_event(info)
        elif self._segment_start is not None:
            late = missing_start(info, self._segment_start, self._dt, self.force.checker.tolerance)
            if late > 0.0:  # blocks arrived before the announcement
                self._taint(f"first {late:.6g} s of the event not received on {MODAL_FORCE_TOPIC}: the segment starts at "
                            f"t={self._segment_start:.9g} s, the event at t={info.first_time:.9g} s")
        if self._dt is None:
            self._ensure_dt(info.dt)

    def _new_event(self, info: EventInfo) -> None:
        """A new ``/lv/event_info`` (another event id or sample interval): start from scratch."""
        self._flush()
        self._harvest(wait=True)
        dt_changed = info.dt is not None and info.dt != self._dt
        for inp in (self.force, self.response):
            inp.checker.start_event(info.dt if dt_changed else inp.checker.dt)
            inp.segment, inp.need_restart = 0, False
        if dt_changed:
            self._dt = info.dt
            self.monitor = None  # rebuilt (and the SRS) for the new sample interval by _ensure_dt
            self.srs = None
        elif self.monitor is not None:
            self.monitor.reset()
            if self.srs is not None:
                self.srs.reset()
        self._segment_start = None
        self._announced = self._done_at = None
        self.final_state = None
        self._invalid, self._notes, self._stalled = [], [], False
        self._activity, self._event_data = time.monotonic(), False
        self.resets += 1
        self._ensure_dt(self._dt)
        self._report(WARN, f"{EVENT_INFO_TOPIC}: new event {info.event_id} (dt={self._dt!r} s): monitor reset")

    def _on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except ValueError:
            self._report(ERROR, f"{STATUS_TOPIC}: not JSON: {msg.data[:80]!r}")
            return
        self._player_state = status.get("state") if isinstance(status.get("state"), str) else None
        if self._player_state == "playing":
            self._activity = time.monotonic()
        if status.get("state") == "done" and isinstance(status.get("total_samples"), int):
            if self._announced is None:
                self._announced = int(status["total_samples"])
                self._done_at = time.monotonic()
                self.get_logger().info(f"end of bag announced: {self._announced} samples")
                self._check_final()
        elif status.get("event") in ("waiting", "start"):
            self._announced = None
            self._done_at = None

    def _on_force(self, msg: Float64MultiArray | bytes, info: Any) -> None:
        self._on_blocks(self.force, msg, info)

    def _on_response(self, msg: Float64MultiArray | bytes, info: Any) -> None:
        self._on_blocks(self.response, msg, info)

    def _feed_response(self, values: np.ndarray) -> None:
        self._quiet(self.monitor.update_response, values)
        if self.srs is not None:
            self._quiet(self.srs.update, values)

    def _on_blocks(self, inp: _Input, msg: Any, info: Any) -> None:
        """The block that triggered the callback and every block already queued on both inputs.

        Blocks are checked and placed (see "Stream segments") one by one in their order of
        arrival (DDS reception time), exactly as one-at-a-time delivery would; the accepted
        ones are fed to the monitor in one batch per input, flushed before any monitor reset
        and at the end.  The force and response parts of the monitor are independent, so the
        results equal block-by-block feeding; batching only removes per-block overhead when
        the node is behind (e.g. ``rate 0``).
        """
        trace("cb start")
        self._harvest()
        if self._stalled:  # data again after a silence: the stream shows the gap (if any) by itself
            self._stalled = False
            self._report(WARN, "data received again after the stall")
        n_pub = self._subs["force"].get_publisher_count()
        if n_pub > 1:  # (remembered once per segment: _taint keeps each reason once)
            self._taint(f"{n_pub} publishers on {MODAL_FORCE_TOPIC} (two players at once?): the blocks of different "
                        "streams are mixed")
        items = [(inp, msg, info)]
        items += [(self.force, m, i) for m, i in take_queued(self._subs["force"])]
        items += [(self.response, m, i) for m, i in take_queued(self._subs["response"])]
        if len(items) > 1:
            items.sort(key=lambda it: it[2].get("received_timestamp", 0) if isinstance(it[2], dict) else 0)
        for which, m, i in items:
            other = self.response if which is self.force else self.force
            v = which.checker.check(m)
            if not v.accepted:
                self._report(ERROR, v.message + " (skipped)")
                continue
            if not self._ensure_dt(which.checker.dt) or not self._place(which, other, v):
                continue
            self._pending[which is self.response].append((v, i))
        trace("cb checked %d F%d R%d", len(items), len(self._pending[0]), len(self._pending[1]))
        self._flush()
        trace("cb end")

    def _force_job(self, values: np.ndarray) -> None:
        """Worker thread: feed a force batch to the monitor."""
        trace("job %d", len(values))
        self.monitor.update_force(values)
        trace("job end")

    def _harvest_tick(self) -> None:
        self._harvest()
        if not self._inflight:
            self._harvest_timer.cancel()

    def _harvest(self, wait: bool = False) -> None:
        """Account for the force batches the worker finished (all of them with ``wait``), in order."""
        if self._harvesting or not self._inflight:
            return
        self._harvesting = True  # _fed's completion check runs once, after the loop
        done = 0
        try:
            while self._inflight and (wait or self._inflight[0][0].done()):
                fut, batch = self._inflight.popleft()
                exc = fut.exception()
                if exc is not None:
                    if not isinstance(exc, ValueError):
                        raise exc
                    self._taint(f"{MODAL_FORCE_TOPIC}: monitor rejected {len(batch)} block(s) from "
                                f"t={float(batch[0][0].times[0]):.9g} s ({exc}); skipped")
                    continue
                for v, info in batch:
                    self._fed(self.force, v, info)
                done += 1
        finally:
            self._harvesting = False
        if done:
            self._check_final()

    def _flush(self) -> None:
        """Feed the pending accepted blocks of both inputs to the monitor (one batch per input).

        The force batch goes to the worker thread (accounted for by :meth:`_harvest` once done);
        the response batch is fed here, meanwhile.
        """
        force, response = self._pending
        self._pending = [[], []]
        if force:
            self._inflight.append((self._pool.submit(self._force_job, _stacked(force)), force))
            if self._harvest_timer.is_canceled():
                self._harvest_timer.reset()
        if response:
            try:
                self._feed_response(_stacked(response))
            except ValueError as exc:
                self._taint(f"{ACCELERATION_TOPIC}: monitor rejected {len(response)} block(s) from "
                            f"t={float(response[0][0].times[0]):.9g} s ({exc}); skipped")
                return
            for v, info in response:
                self._fed(self.response, v, info)

    def _fed(self, inp: _Input, v: Verdict, info: Any) -> None:
        n = v.times.shape[0]
        inp.fed += n
        inp.last_fed = float(v.times[-1])
        self._last_progress = self._activity = time.monotonic()
        self._event_data = True
        self._dirty = True
        if self._pub_latency is not None:
            key = float(v.times[0])
            if info is not None:
                self._latency_src[key] = info.get("source_timestamp") if isinstance(info, dict) else None
                while len(self._latency_src) > 100000:
                    self._latency_src.popitem(last=False)
            other = self.response if inp is self.force else self.force
            inp.done_times[key] = True
            if key in other.done_times:
                other.done_times.pop(key)
                inp.done_times.pop(key)
                src = self._latency_src.pop(key, None)
                if src:
                    lat = (time.time_ns() - int(src)) * 1e-9
                    self._pub_latency.publish(encode_block([key], [[lat]], ["latency_s"]))
        self._check_final()

    # ------------------------------------------------------------------ outputs

    def _table(self):
        self._harvest(wait=True)  # every submitted force batch is in the statistics
        m = self.monitor
        if m is None or m.n_force_samples == 0 or m.n_response_samples == 0:
            return None
        return self._quiet(m.table)

    def _row_statuses(self, tbl, state: str) -> list[DiagnosticStatus]:
        out = []
        limit = self._limit_g
        notes = "; ".join(self._notes)
        trusted = state in ("running", "final")  # a valid stream so far, or the whole event
        reason = self._reason()
        for r in tbl.rows:
            tr, bd = r["transient_g"], r["bound_g"]
            if not (np.isfinite(tr) and np.isfinite(bd)):
                level, text = ERROR, f"not a valid result: transient {tr:.4g} g, bound {bd:.4g} g (non-finite)"
            elif not trusted:  # no exceedance is claimed (nor an OK given) from a stream that is not the event's
                level, text = WARN, f"not a valid load ({state}: {reason}); so far transient {tr:.4g} g, bound {bd:.4g} g"
            elif limit > 0.0 and tr > limit:
                level, text = ERROR, f"transient {tr:.4g} g exceeds the design limit {limit:.4g} g"
            elif tr > bd:
                level, text = WARN, f"transient {tr:.4g} g exceeds the GMSS bound {bd:.4g} g"
            else:
                level, text = OK, f"transient {tr:.4g} g <= bound {bd:.4g} g (ratio {r['ratio']:.3g})"
            out.append(
                DiagnosticStatus(
                    level=level_byte(level),
                    name=f"{self.get_name()}: {r['label']}",
                    message=f"{text} [{state}]",
                    hardware_id=self.spacecraft.name,
                    values=key_values(
                        node=r["node"],
                        dof=r["dof"],
                        label=r["label"],
                        transient_g=float(tr),
                        bound_g=float(bd),
                        ratio=float(r["ratio"]),
                        eq31_g=float(r["eq31_g"]),
                        eq32_g=float(r["eq32_g"]),
                        design_limit_g=float(limit),
                        state=state,
                        reason=reason,
                        force_samples=self.monitor.n_force_samples,
                        response_samples=self.monitor.n_response_samples,
                        notes=notes,
                    ),
                )
            )
        return out

    def _inputs_status(self, level: int, message: str) -> DiagnosticStatus:
        f, r = self.force, self.response
        return DiagnosticStatus(
            level=level_byte(level),
            name=f"{self.get_name()}: inputs",
            message=message,
            hardware_id=self.spacecraft.name,
            values=key_values(
                force_blocks=f.checker.blocks_in,
                force_samples=f.checker.samples_in,
                force_blocks_skipped=f.checker.blocks_bad,
                force_discarded=f.discarded,
                response_blocks=r.checker.blocks_in,
                response_samples=r.checker.samples_in,
                response_blocks_skipped=r.checker.blocks_bad,
                response_discarded=r.discarded,
                monitor_force_samples=self.monitor.n_force_samples if self.monitor else 0,
                monitor_response_samples=self.monitor.n_response_samples if self.monitor else 0,
                segment_start_s=self._segment_start,
                resets=self.resets,
                announced_samples=self._announced,
                state=self.state,
                reason=self._reason(),
                dt_s=self._dt,
                last_event=self._last_event,
                **{f"{k}_publishers": sub.get_publisher_count() for k, sub in self._subs.items()},
            ),
        )

    def _diag(self, statuses: list[DiagnosticStatus], publisher=None) -> DiagnosticArray:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = statuses
        (publisher or self._pub_diag).publish(arr)
        return arr

    def _report(self, level: int, message: str) -> None:
        self._worst = max(self._worst, level)
        self._last_event = message
        if level == ERROR:  # one call site per severity (rclpy logger contexts are per call site)
            self.get_logger().error(message)
        else:
            self.get_logger().warning(message)
        self._diag([self._inputs_status(level, message)])

    def _publish_running(self, tbl) -> None:
        b = tbl.bounds
        values = np.column_stack([tbl.transient_peak, b.envelope("A_eq31"), b.envelope("A_eq32")]).reshape(1, -1)
        names = [f"{lab}.{q}" for lab in self.spacecraft.labels for q in ("transient", "eq31", "eq32")]
        t = self.force.last_fed if self.force.last_fed is not None else 0.0
        self._pub_bounds.publish(encode_block([t], values, names))
        if self._pub_env is not None and self.srs is not None and self.srs.n_samples:
            self._pub_env.publish(encode_envelope(self.srs.freq, self.srs.envelope, self.spacecraft.labels))

    def _check_final(self) -> None:
        """Publish the end-of-bag summary once every announced sample is in (or the timeout passed).

        The state is ``final`` only for a segment that starts at the event's first sample, has
        every announced sample on both inputs and nothing that invalidates it; ``partial`` for a
        complete deliberate partial replay; ``incomplete`` (with the reason) otherwise, and
        ``no_data`` when nothing arrived at all.
        """
        if self._harvesting:
            return  # called again when the harvest is complete
        if self._announced is None or self.final_state in ("final", "partial"):
            return
        idle = time.monotonic() - max(self._done_at or 0.0, self._last_progress)
        timed_out = idle > self._final_timeout
        m = self.monitor
        if m is None or (m.n_force_samples == 0 and m.n_response_samples == 0 and not self._inflight):
            if timed_out and self.final_state != "no_data":
                self.final_state = "no_data"
                self._report(ERROR, f"end of bag announced ({self._announced} samples) but no data received on "
                                    f"{MODAL_FORCE_TOPIC} / {ACCELERATION_TOPIC} within {self._final_timeout:g} s "
                                    "(was this node started after the player?)")
            return
        waiting = self.final_state == "incomplete" or not timed_out
        if waiting and not self._invalid and m.n_response_samples < self._announced:
            return  # responses still to come: do not wait for the force worker now (it keeps running meanwhile)
        self._harvest(wait=True)  # every submitted force batch counted (this may publish the final itself)
        if self.final_state in ("final", "partial"):
            return
        complete = m.n_force_samples >= self._announced and m.n_response_samples >= self._announced
        caught_up = self._end_reached() if self._event_end() is not None else m.n_response_samples >= m.n_force_samples > 0
        idle = time.monotonic() - max(self._done_at or 0.0, self._last_progress)  # the harvest may have progressed
        timed_out = idle > self._final_timeout
        if self._invalid:
            if self.final_state == "incomplete" or not (caught_up or complete or timed_out):
                return
            state = "incomplete"
        elif complete:
            state = "partial" if self._event is not None and self._event.partial else "final"
        elif self.final_state == "incomplete" or not timed_out:
            return
        else:
            state = "incomplete"
            self._invalid.append(f"{m.n_force_samples} force / {m.n_response_samples} response samples of "
                                 f"{self._announced} announced arrived within {self._final_timeout:g} s")
        trace("final start")
        tbl = self._table()
        if tbl is None:
            self.final_state = "no_data"
            self._report(ERROR, f"end of bag: no data received on {MODAL_FORCE_TOPIC} and/or {ACCELERATION_TOPIC}")
            return
        trace("table")
        self.final_state = state
        statuses = self._row_statuses(tbl, state)
        self._diag(statuses, self._pub_summary)
        trace("final published")
        self._publish_running(tbl)
        self._dirty = False
        msg = (
            f"{state} summary: {m.n_force_samples} force / {m.n_response_samples} response samples"
            f" of {self._announced} announced"
        )
        if state != "final":
            msg += f" ({self._reason()})"
        if state == "final":
            self.get_logger().info(msg)
        else:
            self.get_logger().warning(msg)
        self._diag([self._inputs_status(OK if state == "final" else ERROR if state == "incomplete" else WARN, msg),
                    *statuses])
        if state == "final":
            self.get_logger().info("\n" + tbl.format())

    def _event_end(self) -> float | None:
        """Time of the event's last sample (s), when announced."""
        ev = self._event
        if ev is None or ev.first_time is None or ev.n_samples is None or ev.dt is None or ev.n_samples < 1:
            return None
        return ev.first_time + (ev.n_samples - 1) * ev.dt

    def _end_reached(self) -> bool:
        """Both inputs have been fed up to the event's last sample (an incomplete segment is then over)."""
        end = self._event_end()
        tol = self.force.checker.tolerance * (self._dt or 0.0)
        return all(inp.last_fed is not None and inp.last_fed >= end - tol for inp in (self.force, self.response))

    def _check_stall(self) -> None:
        """``stalled`` when data stopped before the end of the bag (player killed, network down);
        a node that has received nothing at all says so too."""
        if self._stalled or self.final_state is not None or self._announced is not None:
            return
        now = time.monotonic()
        if not self._event_data and self._player_state != "playing":
            # nothing of this event yet, and no player says it is playing: waiting, not stalled
            if not self._silent_reported and self.force.checker.blocks_in == 0 and now - self._activity > self._stall_timeout:
                self._silent_reported = True
                self._report(WARN, f"no data received on {MODAL_FORCE_TOPIC} for {now - self._activity:.0f} s (no player "
                                   "running, or it finished before this node started: a late subscriber gets no blocks)")
            return
        if self._player_state == "paused" or now - self._activity <= self._stall_timeout:
            return
        m = self.monitor
        got = f"{m.n_force_samples} force / {m.n_response_samples} response samples" if m is not None else "no samples"
        of = f" of {self._event.n_samples}" if self._event is not None and self._event.n_samples else ""
        last = self.force.last_fed
        since = f" since t={last:.9g} s" if last is not None else ""
        self._stall_reason = (f"stalled: no data for {now - self._activity:.1f} s{since} and no end of bag ({got}{of} "
                              "received; player stopped or killed?)")
        self._stalled = True
        self._dirty = True
        self._report(ERROR, self._stall_reason)

    def _periodic(self) -> None:
        self._harvest(wait=True)  # consistent statistics; a final summary due now is published first
        self._check_final()
        self._check_stall()
        level, self._worst = self._worst, OK
        statuses = [self._inputs_status(level, self._last_event if level > OK else PERIODIC_TEXT[OK])]
        if self.final_state is None and self._dirty:
            tbl = self._table()
            if tbl is not None:
                rows = self._row_statuses(tbl, self.state)
                self._diag(rows, self._pub_summary)
                self._publish_running(tbl)
                statuses += rows
                self._dirty = False
        elif self.final_state is not None:
            tbl = self._table()
            if tbl is not None:
                statuses += self._row_statuses(tbl, self.final_state)
        self._diag(statuses)


def main(args: list[str] | None = None) -> int:
    """Console entry point ``bounds`` (``ros2 run gmss_ros bounds --ros-args --params-file ...``); ``--help``."""
    return launch("bounds", args)


def run(argv: list[str], shutdown: ShutdownRequest | None = None) -> int:
    """Run the bounds process on the command line ``argv`` (after :func:`gmss_ros.nodes._startup.launch`)."""
    return run_node(lambda ctx: BoundsNode(context=ctx, args=argv), name="bounds", args=argv, shutdown=shutdown)


if __name__ == "__main__":
    raise SystemExit(main())
