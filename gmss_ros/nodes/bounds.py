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
``srs_q`` (double, default 10), ``srs_f_min`` / ``srs_f_max`` (double, Hz, default 0.5 / 500),
``srs_points_per_octave`` (int, default 6; 0 disables the envelope), ``srs_intersample``
(bool, default false) -- read-only
    SRS of the SC accelerations (abs. acceleration, maximax, m/s^2) on the grid of
    :func:`gmss_ros.dynamics.srs.srs_grid` (``gmss report`` plots the same grid);
    frequencies at or above 0.45 x the sample rate are dropped.
``final_timeout`` (double, s, default 10)
    After the end-of-bag marker, publish the final summary marked ``incomplete`` when
    samples are still missing and none arrived for this long (superseded by a
    ``final`` one if they do arrive later), ``no_data`` when nothing arrived at all.
``stall_timeout`` (double, s, default 5)
    Report ``stalled`` (ERROR) when data stop for this long before the end of the bag
    (player killed, network down); a node that received nothing says so after this long.
    After the end of the bag, a pass with rejected blocks ends ``incomplete`` this long
    after its last block (its rejected samples never come).

Subscribed topics
-----------------
``/lv/modal_force``, ``/sc/acceleration``, ``/sc/interface_force``, ``/sc/member_load`` (when the model has
members) (blocks, RELIABLE + VOLATILE + KEEP_ALL);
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
    After them one status per interface DOF and per member (``name = "bounds: <quantity> <label>"``,
    key ``quantity`` = ``interface_force`` / ``member_load``, values in N / N m: see
    :mod:`gmss_ros.nodes.messages`), same levels and states (no design limit); at the end of the bag
    the final summary waits (up to ``final_timeout``) for a load stream that has a publisher, and the
    load rows are ``incomplete`` (WARN, no claim) when their stream holds fewer samples than
    ``/sc/acceleration``.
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
``incomplete`` at once (ERROR on ``/diagnostics`` with the reason); so does a block the
stream checks rejected (bad layout, channels, NaN/Inf, |value| > 1e100, spacing): the
reason says ``<topic>: N of M blocks rejected: <first reason>`` (M: blocks received in
this pass of the event), and when every block was rejected the ``incomplete`` summary
(NaN rows, ERROR) comes ``stall_timeout`` after the last block, not ``final_timeout``.
At the end of the bag the summary is published as ``incomplete``, ``partial`` (a
complete ``start_offset`` / ``duration`` replay) or ``final`` (an ``incomplete`` segment
holding no force or no response samples at the end still publishes its rows: NaN,
ERROR, with the reasons).  Silence for ``stall_timeout`` before the end of the bag,
after the player said it started, is ``stalled`` (a player waiting for its subscribers
says ``waiting``); an end of bag with nothing received is ``no_data``, published too
(NaN rows, ERROR) after ``final_timeout``, so that whoever waits for an end state
(``gmss stand --once``, the pytest plugin's ``final()``) stops waiting.  A new event
(another ``event_id`` or sample interval) resets everything.  The state machine is
:class:`gmss_ros.nodes.bounds_state.BoundsState` (ROS-free); this module wires it.
"""
from __future__ import annotations

import json
import warnings
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from gmss_ros.dynamics.monitor import Row, parse_label
from gmss_ros.dynamics.options import BoundOptions
from gmss_ros.dynamics.validation_status import STATUS_ESTIMATE
from gmss_ros.io.blocks import encode_block
from gmss_ros.nodes import topics
from gmss_ros.nodes._common import NodeConfigError, declare_parameters, run_node, take_queued, trace, with_message_info
from gmss_ros.nodes._params import BOUNDS
from gmss_ros.nodes._startup import ShutdownRequest, launch
from gmss_ros.nodes.bounds_state import LOAD_TOPICS, BoundsState, Input, accept_load_block, row_verdict
from gmss_ros.nodes.diagnostics import ERROR, OK, WARN, Reporter, key_values
from gmss_ros.nodes.messages import validation_note, validation_status, decode_envelope, encode_envelope, load_statuses, summary_rows
from gmss_ros.nodes.models import load_models, params_file_dirs
from gmss_ros.nodes.stream import EventInfo, StreamChecker, Verdict
from gmss_ros.nodes.topics import ACCELERATION as ACCELERATION_TOPIC, EVENT_INFO as EVENT_INFO_TOPIC
from gmss_ros.nodes.topics import MODAL_FORCE as MODAL_FORCE_TOPIC

__all__ = [
    "SUMMARY_TOPIC",
    "BOUNDS_TOPIC",
    "ENVELOPE_TOPIC",
    "STATUS_TOPIC",
    "encode_envelope",
    "decode_envelope",
    "summary_rows",
    "BoundsNode",
    "main",
    "run",
]

SUMMARY_TOPIC = topics.SUMMARY
BOUNDS_TOPIC = topics.BOUNDS
ENVELOPE_TOPIC = topics.ENVELOPE
STATUS_TOPIC = topics.STATUS
_LEVEL = {"ok": OK, "warn": WARN, "error": ERROR}


# --------------------------------------------------------------------------- node


def _stacked(batch: list) -> np.ndarray:
    """The values of a batch of (verdict, info) blocks, stacked in time order."""
    return batch[0][0].values if len(batch) == 1 else np.concatenate([v.values for v, _ in batch])


#: Period (s) of the check for force batches the worker thread finished.
HARVEST_PERIOD = 0.002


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
        self._limit_g = prm["design_limit_g"]
        self._srs = {k: prm[f"srs_{k}"] for k in ("q", "f_min", "f_max", "points_per_octave", "intersample")}
        from gmss_ros.dynamics._kernels import warm_up
        from gmss_ros.dynamics.srs import warm_up as srs_warm_up

        warm_up()  # numba kernels loaded now, not on the first block
        srs_warm_up()
        if self._srs["points_per_octave"] and self._srs["f_max"] <= self._srs["f_min"]:
            raise NodeConfigError(f"parameter 'srs_f_max' ({self._srs['f_max']} Hz) must exceed 'srs_f_min' "
                                  f"({self._srs['f_min']} Hz)")
        self.add_on_set_parameters_callback(self._on_set_parameters)

        dirs = ([Path(prm["model_dir"])] if prm["model_dir"] else []) + params_file_dirs(args)
        self.spacecraft, self.launch_vehicle = load_models(prm["spacecraft"], prm["launch_vehicle"], dirs)
        try:
            self._options = BoundOptions(tunings=tuple(prm["tunings"]), method=prm["method"], weights=prm["weights"],
                                         interface=prm["interface"], payload=prm["payload"],
                                         bound_rule=prm["bound_rule"])
        except (ValueError, TypeError) as exc:
            raise NodeConfigError(f"GMSS options: {exc}") from None
        self._dofs = list(prm["dofs"]) or None
        self._notes: list[str] = []
        dt = prm["dt"] if prm["dt"] > 0.0 else None
        self.monitor = None
        self._build_monitor(dt or 1e-3)  # validate the GMSS options now (bad options: exit 2, nothing published)
        if dt is None:
            self.monitor = None  # rebuilt once the sample interval is known
        self.srs = None

        lv, sc = self.launch_vehicle, self.spacecraft
        tol, check_names = prm["time_tolerance"], prm["check_channel_names"]
        modes = list(lv.mode_labels or [f"mode_{k + 1}" for k in range(lv.n_modes)])
        self.force = Input(StreamChecker(MODAL_FORCE_TOPIC, modes, dt, tol, check_names and bool(lv.mode_labels)))
        self.response = Input(StreamChecker(ACCELERATION_TOPIC, list(sc.labels), dt, tol, check_names))
        self.events = BoundsState(self.force, self.response, report=self._report_level, counts=self._counts,
                                  wait_worker=lambda: self._harvest(wait=True), final_timeout=prm["final_timeout"],
                                  stall_timeout=prm["stall_timeout"], lagging=lambda: self._loads_lagging())
        self.events.dt = dt
        # loads (issue 16): /sc/interface_force, /sc/member_load checked like the blocks, their peaks in the monitor
        self._loads = {q: StreamChecker(LOAD_TOPICS[q], list(sc.interface_labels if q == "interface_force" else
                                                             sc.member_labels), dt, tol, check_names)
                       for q in ("interface_force",) + (("member_load",) if sc.member_coefficients is not None else ())}
        self._validation = validation_status(sc, self._options.payload, self._options.bound_rule)
        self._pending: list[list] = [[], []]  # accepted, not yet fed (force, response) blocks of a callback
        # force-side numerics (LV-alone analysis, Eq. 25 base-drive peaks) run in a worker thread, in order,
        # overlapping the response side (transient maxima, SRS) and the message handling of this thread
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="bounds_force")
        self._inflight: deque = deque()  # (future, batch) in submission order
        # finished worker batches are accounted for at the next callback or by this timer, running only while
        # batches are in flight (rclpy 7.1's EventsExecutor has no guard conditions)
        self._harvest_timer = self.create_timer(HARVEST_PERIOD, self._harvest_tick)
        self._harvest_timer.cancel()

        self._pub_summary = self.create_publisher(DiagnosticArray, SUMMARY_TOPIC, topics.qos(SUMMARY_TOPIC))
        self.diag = Reporter(self, f"{self.get_name()}: inputs", sc.name, self._inputs_values)
        self._pub_bounds = self.create_publisher(Float64MultiArray, BOUNDS_TOPIC, topics.qos(BOUNDS_TOPIC))
        self._pub_env = None
        if self._srs["points_per_octave"]:
            self._pub_env = self.create_publisher(Float64MultiArray, ENVELOPE_TOPIC, topics.qos(ENVELOPE_TOPIC))
        block = topics.qos(MODAL_FORCE_TOPIC)
        self._subs = {
            "force": self.create_subscription(
                Float64MultiArray, MODAL_FORCE_TOPIC, with_message_info(self._on_force), block, raw=True),
            "response": self.create_subscription(
                Float64MultiArray, ACCELERATION_TOPIC, with_message_info(self._on_response), block, raw=True),
            "status": self.create_subscription(String, STATUS_TOPIC, self._on_status, topics.qos(STATUS_TOPIC)),
        }
        self._load_subs = {q: self.create_subscription(
            Float64MultiArray, LOAD_TOPICS[q], with_message_info(lambda m, i, q=q: self._on_load(q, m)), block, raw=True)
            for q in self._loads}
        self.create_subscription(String, EVENT_INFO_TOPIC, self._on_event_info, topics.qos(EVENT_INFO_TOPIC))
        self.diag.start(1.0 / prm["publish_rate"], self._periodic)
        o = self._options
        self.get_logger().info(
            f"GMSS bounds of {sc.name} on {lv.name}: {len(self._summary_dofs())} summary DOFs, tunings "
            f"{list(o.tunings)}, {o.method}/{o.weights}/{o.interface}/{o.payload}, design bound {o.bound_rule}"
        )

    def destroy_node(self) -> None:
        """Stop the force worker (pending batches are dropped), then destroy the node."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        super().destroy_node()

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Run-time changes of ``design_limit_g``, ``final_timeout`` and ``stall_timeout`` (the others are
        read-only)."""
        for prm in params:
            if prm.name == "design_limit_g":
                self._limit_g = float(prm.value)
            elif prm.name == "final_timeout":
                self.events.final_timeout = float(prm.value)
            elif prm.name == "stall_timeout":
                self.events.stall_timeout = float(prm.value)
        return SetParametersResult(successful=True)

    @property
    def state(self) -> str:
        """``running``, ``incomplete``, ``stalled``, ``no_data`` or the published end state (``final``, ...)."""
        return self.events.state

    @property
    def final_state(self) -> str | None:
        """The published end state of the current segment, or ``None``."""
        return self.events.final_state

    @property
    def resets(self) -> int:
        """Monitor resets so far (new segments and new events)."""
        return self.events.resets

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
                self.monitor = GMSSMonitor(self.spacecraft, self.launch_vehicle, dt, options=self._options,
                                           dofs=self._dofs)
                self.monitor.warm_up()
        except (ValueError, TypeError) as exc:
            raise NodeConfigError(f"GMSS options: {exc}") from None

    def _summary_dofs(self) -> list[str]:
        from gmss_ros.dynamics.monitor import select_dofs

        return [self.spacecraft.labels[k] for k in select_dofs(self.spacecraft, self._dofs)]

    def _counts(self) -> tuple[int, int, bool] | None:
        m = self.monitor
        return None if m is None else (m.n_force_samples, m.n_response_samples, bool(self._inflight))

    def _ensure_dt(self, dt: float | None) -> bool:
        """Make sure the monitor and the SRS exist once the sample interval is known."""
        if dt is None:
            return False
        if self.events.dt is None:
            self.events.dt = dt
        dt = self.events.dt
        for inp in (self.force, self.response):
            if inp.checker.dt is None:
                inp.checker.dt = dt
        if self.monitor is None:
            try:
                self._build_monitor(dt)
            except NodeConfigError as exc:
                self._report(ERROR, f"cannot set up the GMSS monitor for dt={dt!r} s: {exc}; block skipped")
                return False
        if self.srs is None and self._srs["points_per_octave"]:
            self._build_srs(dt)
        return True

    def _build_srs(self, dt: float) -> None:
        from gmss_ros.dynamics.srs import SRSStream

        q, fmin, fmax0, ppo = (self._srs[k] for k in ("q", "f_min", "f_max", "points_per_octave"))
        sr = 1.0 / dt
        fmax = min(fmax0, 0.45 * sr)
        try:
            if fmax <= fmin:
                raise ValueError(f"srs_f_min {fmin} Hz is not below 0.45 x the sample rate {sr:.6g} Hz")
            from gmss_ros.dynamics.srs import srs_grid  # the grid of `gmss report` too (issue 16)

            self.srs = SRSStream(sr, srs_grid(fmin, fmax0, ppo, sr), q, self.spacecraft.n_out,
                                 intersample=self._srs["intersample"])
        except ValueError as exc:
            self._srs["points_per_octave"] = 0
            self._report(ERROR, f"SRS envelope disabled: {exc}")
        else:
            if fmax < fmax0:
                self.get_logger().warning(f"srs_f_max {fmax0} Hz lowered to {fmax:.6g} Hz (0.45 x sample rate)")

    def _reset_monitor(self) -> None:
        self.monitor.reset()
        if self.srs is not None:
            self.srs.reset()

    # ------------------------------------------------------------------ callbacks

    def _settle(self) -> None:
        """Before any reset: feed the accepted blocks, wait for the worker, publish a summary now due."""
        fed = self.force.fed + self.response.fed
        self._flush()
        self._harvest(wait=True)
        if self.force.fed + self.response.fed != fed:
            self._poll()

    def _on_event_info(self, msg: String) -> None:
        info = EventInfo.from_json(msg.data)
        if info is None:
            self._report(ERROR, f"{EVENT_INFO_TOPIC}: not a JSON object: {msg.data[:80]!r}")
            return
        if self.events.event_info(info):
            self._new_event(info)
        if self.events.dt is None:
            self._ensure_dt(info.dt)

    def _new_event(self, info: EventInfo) -> None:
        """A new ``/lv/event_info`` (another event id or sample interval): start from scratch."""
        self._settle()
        dt_changed = info.dt is not None and info.dt != self.events.dt
        for inp in (self.force, self.response):
            inp.checker.start_event(info.dt if dt_changed else inp.checker.dt)
        if dt_changed:
            self.events.dt = info.dt
            self.monitor = None  # rebuilt (and the SRS) for the new sample interval by _ensure_dt
            self.srs = None
        elif self.monitor is not None:
            self._reset_monitor()
        self.events.new_event()
        self._notes = []
        self._ensure_dt(self.events.dt)
        self._report(WARN, f"{EVENT_INFO_TOPIC}: new event {info.event_id} (dt={self.events.dt!r} s): monitor reset")

    def _on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except ValueError:
            self._report(ERROR, f"{STATUS_TOPIC}: not JSON: {msg.data[:80]!r}")
            return
        if self.events.player_status(status):
            self.get_logger().info(f"end of bag announced: {self.events.announced} samples")
            self._poll()

    def _on_force(self, msg: Float64MultiArray | bytes, info: Any) -> None:
        self._on_blocks(self.force, msg, info)

    def _on_response(self, msg: Float64MultiArray | bytes, info: Any) -> None:
        self._on_blocks(self.response, msg, info)

    def _on_load(self, quantity: str, msg: Any) -> None:
        """A load block: checked, then its running peaks fed to the monitor when it is of the current segment."""
        chk = self._loads[quantity]
        if chk.dt is None and self.events.dt is not None:
            chk.dt = self.events.dt
        v = chk.check(msg)
        if not v.accepted:
            self._report(ERROR, v.message + " (skipped)")
            return
        if self.monitor is None or not accept_load_block(float(v.times[0]), self.events.segment_start,
                                                         self.events.dt, chk.tolerance):
            return
        was_lagging = self._loads_lagging()
        try:
            self.monitor.update_load(quantity, v.values, v.times)
        except ValueError as exc:
            self._report(ERROR, f"{chk.topic}: monitor rejected a block ({exc}); skipped")
            return
        self.events.load_fed()
        if was_lagging and not self._loads_lagging():
            self._poll()  # the loads just caught up: a final summary waiting for them may be due (else: timer)

    def _loads_lagging(self) -> bool:
        """A load stream that has a publisher holds fewer samples than /sc/acceleration (the final summary waits
        for it; a stream nobody publishes is not waited for: its rows are ``incomplete`` at once)."""
        m = self.monitor
        return m is not None and any(m.n_load_samples[q] < m.n_response_samples
                                     and self._load_subs[q].get_publisher_count() > 0 for q in self._loads)

    def _on_blocks(self, inp: Input, msg: Any, info: Any) -> None:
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
        self.events.data_again()
        self.events.arrived()
        items = [(inp, msg, info)]
        items += [(self.force, m, i) for m, i in take_queued(self._subs["force"])]
        items += [(self.response, m, i) for m, i in take_queued(self._subs["response"])]
        if len(items) > 1:
            items.sort(key=lambda it: it[2].get("received_timestamp", 0) if isinstance(it[2], dict) else 0)
        for which, m, i in items:
            v = which.checker.check(m)
            if not v.accepted:
                self._report(ERROR, v.message + " (skipped)")
                self.events.rejected(which, v)
                continue
            if not self._ensure_dt(which.checker.dt) or not self._place(which, v):
                continue
            self._pending[which is self.response].append((v, i))
        trace("cb checked %d F%d R%d", len(items), len(self._pending[0]), len(self._pending[1]))
        self._check_publishers()  # after the batch: a new segment started in it has no reasons yet
        self._flush()
        self._poll()
        trace("cb end")

    def _check_publishers(self) -> None:
        """Taint the segment while more than one node publishes ``/lv/modal_force``.

        Checked once per callback, after its batch of blocks: two interleaved players' blocks start
        new segments (time goes back) and a new segment starts with no reasons, so checking after
        the placement keeps this one, the cause, in the segment before any summary is due.
        """
        n_pub = self._subs["force"].get_publisher_count()
        if n_pub > 1:  # (remembered once per segment: taint keeps each reason once)
            self.events.taint(f"{n_pub} publishers on {MODAL_FORCE_TOPIC} (two players at once?): the blocks of "
                              "different streams are mixed")

    def _place(self, inp: Input, v: Verdict) -> bool:
        """Whether an accepted block is fed (:meth:`BoundsState.place`); a new segment resets the monitor."""
        where = self.events.place(inp, v)
        if where == "new":
            self._settle()  # accepted blocks of the ending segment are fed before the reset
            was = self.events.segment
            if self.events.new_segment(inp, v):
                self._reset_monitor()
            self._notes = []
            self.events.segment_started(inp, v, was)
        return where != "discard"

    # ------------------------------------------------------------------ feeding the monitor

    def _force_job(self, values: np.ndarray) -> None:
        """Worker thread: feed a force batch to the monitor."""
        trace("job %d", len(values))
        self.monitor.update_force(values)
        trace("job end")

    def _harvest_tick(self) -> None:
        if self._harvest():
            self._poll()
        if not self._inflight:
            self._harvest_timer.cancel()

    def _harvest(self, wait: bool = False) -> int:
        """Account for the force batches the worker finished (all of them with ``wait``), in order; return how
        many."""
        done = 0
        while self._inflight and (wait or self._inflight[0][0].done()):
            fut, batch = self._inflight.popleft()
            exc = fut.exception()
            if exc is not None:
                if not isinstance(exc, ValueError):
                    raise exc
                self.events.taint(f"{MODAL_FORCE_TOPIC}: monitor rejected {len(batch)} block(s) from "
                                  f"t={float(batch[0][0].times[0]):.9g} s ({exc}); skipped")
                continue
            self._fed(self.force, batch)
            done += 1
        return done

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
            values = _stacked(response)
            try:
                self._quiet(self.monitor.update_response, values)
                if self.srs is not None:
                    self._quiet(self.srs.update, values)
            except ValueError as exc:
                self.events.taint(f"{ACCELERATION_TOPIC}: monitor rejected {len(response)} block(s) from "
                                  f"t={float(response[0][0].times[0]):.9g} s ({exc}); skipped")
                return
            self._fed(self.response, response)

    def _fed(self, inp: Input, batch: list) -> None:
        for v, _ in batch:
            self.events.fed(inp, v.times.shape[0], float(v.times[-1]))
            trace("fed %s %r", "F" if inp is self.force else "R", float(v.times[0]))

    # ------------------------------------------------------------------ outputs

    def _poll(self, *, stall: bool = False) -> None:
        """Publish the end-of-bag summary when :meth:`BoundsState.poll` says it is due."""
        state = self.events.poll(stall=stall)
        if state is None:
            return
        trace("final start")
        tbl = self._table()
        if tbl is None and state not in ("incomplete", "no_data"):
            self.events.published(None)  # (no table, yet complete: cannot happen) no_data
            return
        if tbl is None and state == "incomplete" and not self.events.rejects and self.monitor is not None:
            # data came, but the current segment has none of one input: NaN rows, ERROR
            m = self.monitor
            for what, n in (("force", m.n_force_samples), ("response", m.n_response_samples)):
                if n == 0:
                    self.events.taint(f"no {what} samples in the current segment at the end of the bag")
        msg = self.events.published(state)
        trace("table")
        statuses = self._summary_statuses(tbl, state) if tbl is not None else self._row_statuses(
            SimpleNamespace(rows=self._nan_rows()), state)
        self.diag.publish(statuses, self._pub_summary)
        trace("final published")
        if tbl is not None:
            self._publish_running(tbl)
        if state == "final":
            self.get_logger().info(msg)
        else:
            self.get_logger().warning(msg)
        level = OK if state == "final" else ERROR if state in ("incomplete", "no_data") else WARN
        self.diag.publish([self.diag.status(level, msg), *statuses])
        if state == "final":
            self.get_logger().info("\n" + tbl.format())

    def _nan_rows(self) -> list[Row]:
        """Summary rows without results (NaN: ERROR in every state, :func:`row_verdict`)."""
        from gmss_ros.dynamics.monitor import select_dofs

        labels, nan = self.spacecraft.labels, float("nan")
        rows = []
        dofs = self.monitor.dofs if self.monitor is not None else select_dofs(self.spacecraft, self._dofs)
        for k in dofs:
            node, dof = parse_label(labels[k])
            rows.append(Row(node=node, dof=dof, label=labels[k], transient_g=nan, bound_g=nan, ratio=nan,
                            eq31_g=nan, eq32_g=nan))
        return rows

    def _table(self):
        self._harvest(wait=True)  # every submitted force batch is in the statistics
        m = self.monitor
        if m is None or m.n_force_samples == 0 or m.n_response_samples == 0:
            return None
        return self._quiet(m.table)

    def _row_statuses(self, tbl, state: str) -> list[DiagnosticStatus]:
        limit = self._limit_g
        notes = "; ".join(self._notes)
        reason = self.events.reason()
        out = []
        for r in tbl.rows:
            tr, bd = r["transient_g"], r["bound_g"]
            level, text = row_verdict(tr, bd, r["ratio"], state, reason, limit)
            checked = self._validation["acceleration"].get(r["label"], STATUS_ESTIMATE)
            values = key_values(
                node=r["node"], dof=r["dof"], label=r["label"], transient_g=float(tr), bound_g=float(bd),
                ratio=float(r["ratio"]), eq31_g=float(r["eq31_g"]), eq32_g=float(r["eq32_g"]),
                design_limit_g=float(limit), state=state, reason=reason,
                force_samples=self.monitor.n_force_samples if self.monitor is not None else 0,
                response_samples=self.monitor.n_response_samples if self.monitor is not None else 0,
                notes=notes, validation=checked)
            out.append(DiagnosticStatus(level=_LEVEL[level], name=f"{self.get_name()}: {r['label']}",
                                        message=f"{text} [{state}]" + validation_note(checked),
                                        hardware_id=self.spacecraft.name, values=values))
        return out

    def _summary_statuses(self, tbl, state: str) -> list[DiagnosticStatus]:
        """The Table-1 statuses, then those of the loads (issue 16, :func:`load_statuses`)."""
        out = self._row_statuses(tbl, state)
        m = self.monitor
        tables = {q: self._quiet(lambda q=q: m.table(q, bounds=tbl.bounds)) for q in self._loads}
        return out + load_statuses(self.get_name(), self.spacecraft.name, tables, state, self.events.reason(),
                                   m.n_load_samples, m.n_response_samples, "; ".join(self._notes),
                                   validation=self._validation)

    def _inputs_values(self) -> dict:
        f, r, ev, m = self.force, self.response, self.events, self.monitor
        return dict(
            force_blocks=f.checker.blocks_in,
            force_samples=f.checker.samples_in,
            force_blocks_skipped=f.checker.blocks_bad,
            force_discarded=f.discarded,
            response_blocks=r.checker.blocks_in,
            response_samples=r.checker.samples_in,
            response_blocks_skipped=r.checker.blocks_bad,
            response_discarded=r.discarded,
            **{f"{q}_samples": (m.n_load_samples[q] if m else 0) for q in self._loads},
            monitor_force_samples=m.n_force_samples if m else 0,
            monitor_response_samples=m.n_response_samples if m else 0,
            segment_start_s=ev.segment_start,
            resets=ev.resets,
            announced_samples=ev.announced,
            state=ev.state,
            reason=ev.reason(),
            dt_s=ev.dt,
            last_event=self.diag.last_event,
            **{f"{k}_publishers": sub.get_publisher_count() for k, sub in self._subs.items()},
        )

    def _report(self, level: bytes, message: str) -> None:
        self.diag.event(level, message)

    def _report_level(self, level: str, message: str) -> None:
        self.diag.event(_LEVEL[level], message)

    def _publish_running(self, tbl) -> None:
        b = tbl.bounds
        values = np.column_stack([tbl.transient_peak, b.envelope("A_eq31"), b.envelope("A_eq32")]).reshape(1, -1)
        names = [f"{lab}.{q}" for lab in self.spacecraft.labels for q in ("transient", "eq31", "eq32")]
        t = self.force.last_fed if self.force.last_fed is not None else 0.0
        self._pub_bounds.publish(encode_block([t], values, names))
        if self._pub_env is not None and self.srs is not None and self.srs.n_samples:
            self._pub_env.publish(encode_envelope(self.srs.freq, self.srs.envelope, self.spacecraft.labels))

    def _periodic(self) -> None:
        self._harvest(wait=True)  # consistent statistics; a final summary due now is published first
        self._poll(stall=True)
        level, message = self.diag.periodic()
        statuses = [self.diag.status(level, message)]
        if self.events.final_state is None and self.events.dirty:
            tbl = self._table()
            if tbl is not None:
                rows = self._summary_statuses(tbl, self.events.state)
                self.diag.publish(rows, self._pub_summary)
                self._publish_running(tbl)
                statuses += rows
                self.events.dirty = False
        elif self.events.final_state is not None:
            tbl = self._table()
            if tbl is not None:
                statuses += self._summary_statuses(tbl, self.events.final_state)
        self.diag.publish(statuses)


def main(args: list[str] | None = None) -> int:
    """Console entry point ``bounds`` (``ros2 run gmss_ros bounds --ros-args --params-file ...``); ``--help``."""
    return launch("bounds", args)


def run(argv: list[str], shutdown: ShutdownRequest | None = None) -> int:
    """Run the bounds process on the command line ``argv`` (after :func:`gmss_ros.nodes._startup.launch`)."""
    return run_node(lambda ctx: BoundsNode(context=ctx, args=argv), name="bounds", args=argv, shutdown=shutdown)


if __name__ == "__main__":
    raise SystemExit(main())
