"""Coupling node: LV modal forces in, coupled spacecraft responses out (Eqs. 10-12, 30, 11, 33).

The node couples a spacecraft model to a launch-vehicle model (Eq. 12, all modes) and
integrates every incoming block of LV modal forces with the exact streaming
first-order-hold integrator of :mod:`gmss_ros.dynamics`.  It publishes one output
sample per input sample, with the input's sample times.  All numbers come from
:mod:`gmss_ros.dynamics`; this module only moves messages and checks the stream.

Parameters
----------
``spacecraft`` (string, read-only)
    Spacecraft model YAML (:func:`gmss_ros.io.models.load_spacecraft`).
``launch_vehicle`` (string, read-only)
    Launch-vehicle model YAML (:func:`gmss_ros.io.models.load_launch_vehicle`).
    Relative model paths are resolved against ``model_dir``, then the directory of
    each ``--params-file`` given on the command line, then the source tree's
    ``config/`` and the installed ``share/gmss_ros/config``.
``model_dir`` (string, read-only, default ``""``)
    Base directory for relative model paths.
``dt`` (double, s, read-only, default 0)
    Sample interval of ``/lv/modal_force``; 0 = take it from ``/lv/event_info``
    (``sample_rate_hz``) or, failing that, from the first block with >= 2 samples.
``time_tolerance`` (double, fraction of ``dt``, default 1e-3 = ``gmss_ros.io.force_bag_rules.TIME_TOLERANCE``)
    Allowed deviation of a sample time from the expected ``t_prev + dt``.
``check_channel_names`` (bool, read-only, default true)
    Require the input channel names to equal the LV model's mode labels (in order),
    not only their number.
``diagnostics_period`` (double, s, default 1.0)
    Period of the ``/diagnostics`` status (events are reported immediately).

Topics
------
Subscribed: ``/lv/modal_force`` (``std_msgs/Float64MultiArray`` block, RELIABLE +
VOLATILE + KEEP_ALL: no block is ever dropped); ``/lv/event_info`` (``std_msgs/String``
JSON, latched) for the sample rate.

Published (blocks in the layout of :mod:`gmss_ros.io.blocks`; RELIABLE + VOLATILE +
KEEP_ALL, backpressure instead of loss):

- ``/sc/acceleration``: absolute accelerations at the spacecraft output DOFs
  (Eq. 30), m/s^2, channels ``sc.labels`` (``n<node>_d<dof>``);
- ``/sc/interface_force``: force from the LV on the spacecraft at the interface
  DOFs (Eq. 11), N, channels ``sc.interface_labels``;
- ``/sc/member_load``: member loads ``C_ba u_a`` (Eq. 33), N or N m, channels
  ``sc.member_labels`` (only when the model has member coefficients);

  an output topic with no matched subscriber at the time of a block is neither computed
  nor published for that block (the integration itself always runs, so a subscriber that
  joins later gets correct values from its first block on);
- ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``, RELIABLE, KEEP_LAST(100)): one status named
  ``coupling: /lv/modal_force`` with counters (``blocks_in``, ``samples_in``,
  ``blocks_out``, ``samples_out``, ``blocks_skipped``, ``gaps``, ``restarts``,
  ``resets``, ``dt_s``, ``last_time_s``, ``last_event``, ``input_publishers`` = matched
  ``/lv/modal_force`` publishers), immediately on every stream event and every
  ``diagnostics_period``.

Stream checks
-------------
Every block is checked before it is integrated:

- *bad block* (layout that :func:`gmss_ros.io.blocks.decode_block` rejects, no
  samples, wrong channel count or names for the model, NaN/Inf, sample spacing
  different from ``dt``): ERROR on ``/diagnostics``, the block is skipped and
  nothing is published for it (the three outputs stay consistent: all or none).
  The integrator state is kept, so the next good block shows up as a time gap;
- *time gap* (first time > last time + dt): WARN, the integrator is reset to the
  initial conditions at the new block (the response restarts from rest at the
  new block's first sample; the outputs' time column shows the gap);
- *repeated or backward time* (the player looped or restarted): WARN, reset as above.

The node never stops on bad input at run time; it exits (code 2, nothing published)
only when the models cannot be loaded at start-up.

Run: ``coupling --ros-args --params-file config/galileo.yaml``.
"""
from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from gmss_ros.io import force_bag_rules
from gmss_ros.io.bag import EVENT_INFO_TOPIC, MODAL_FORCE_TOPIC
from gmss_ros.io.blocks import cdr_label_bytes, decode_block, decode_block_cdr, encode_block_cdr, split_block_cdr
from gmss_ros.nodes._common import (
    NodeConfigError,
    block_publisher_qos,
    block_subscription_qos,
    declare_parameter,
    latched_qos,
    publish_with_backpressure,
    run_node,
    take_queued,
    trace,
)

__all__ = [
    "ACCELERATION_TOPIC",
    "INTERFACE_FORCE_TOPIC",
    "MEMBER_LOAD_TOPIC",
    "DIAGNOSTICS_TOPIC",
    "OK",
    "WARN",
    "ERROR",
    "Verdict",
    "StreamChecker",
    "params_file_dirs",
    "load_models",
    "key_values",
    "level_byte",
    "wants_help",
    "PERIODIC_TEXT",
    "DIAGNOSTICS_DEPTH",
    "event_info_dt",
    "CouplingNode",
    "main",
]

ACCELERATION_TOPIC = "/sc/acceleration"
INTERFACE_FORCE_TOPIC = "/sc/interface_force"
MEMBER_LOAD_TOPIC = "/sc/member_load"
DIAGNOSTICS_TOPIC = "/diagnostics"
#: Diagnostic levels as ints (``DiagnosticStatus.level`` is a ``byte``: use :func:`level_byte`).
OK = 0
WARN = 1
ERROR = 2
_MAX = 1e9  # upper bound of open-ended double ranges
#: History depth of the /diagnostics publisher (RELIABLE, VOLATILE): event bursts are not overwritten.
DIAGNOSTICS_DEPTH = 100
#: Message of the periodic status by its level (the worst event since the previous one).
PERIODIC_TEXT = {
    OK: "ok",
    WARN: "stream discontinuity since the last report",
    ERROR: "blocks rejected since the last report",
}


# --------------------------------------------------------------------------- stream checks


@dataclass
class Verdict:
    """Outcome of :meth:`StreamChecker.check` for one block.

    Attributes
    ----------
    kind : str
        ``"first"`` (first block of the stream), ``"continue"`` (follows the previous
        block by one ``dt``), ``"gap"`` (samples missing before it), ``"restart"``
        (repeated or backward time: loop/restart) or ``"bad"`` (rejected; the
        checker state is unchanged).
    message : str
        Human-readable description (empty for ``"continue"``).
    times : numpy.ndarray or None
        Sample times (s) of an accepted block.
    values : numpy.ndarray or None
        Channel values of an accepted block, (n, C).
    """

    kind: str
    message: str = ""
    times: np.ndarray | None = None
    values: np.ndarray | None = None

    @property
    def accepted(self) -> bool:
        """True unless the block was rejected."""
        return self.kind != "bad"

    @property
    def discontinuous(self) -> bool:
        """True for the first block, a gap or a restart."""
        return self.kind in ("first", "gap", "restart")


@dataclass
class StreamChecker:
    """Continuity and content checks of one block topic (bookkeeping only, no numerics).

    Parameters
    ----------
    topic : str
        Topic name used in messages.
    channels : sequence of str
        Channel names the model expects, in order.
    dt : float or None
        Sample interval (s); ``None`` = infer from the first block with >= 2 samples.
    tolerance : float
        Allowed time deviation as a fraction of ``dt``.
    check_names : bool
        Require identical channel names (else only their number).
    """

    topic: str
    channels: Sequence[str]
    dt: float | None = None
    tolerance: float = force_bag_rules.TIME_TOLERANCE
    check_names: bool = True
    last_time: float | None = field(default=None, init=False)
    blocks_in: int = field(default=0, init=False)
    samples_in: int = field(default=0, init=False)
    blocks_bad: int = field(default=0, init=False)
    gaps: int = field(default=0, init=False)
    restarts: int = field(default=0, init=False)
    _label: bytes | None = field(default=None, init=False, repr=False)

    def forget(self) -> None:
        """Forget the last time: the next block counts as ``"first"``."""
        self.last_time = None

    def check(self, msg: Any) -> Verdict:
        """Decode and check ``msg``; update the continuity state unless it is rejected.

        Parameters
        ----------
        msg : std_msgs.msg.Float64MultiArray
            A block message.

        Returns
        -------
        Verdict
        """
        self.blocks_in += 1
        verdict = self._check(msg)
        if verdict.accepted:
            self.samples_in += verdict.times.shape[0]
            self.last_time = float(verdict.times[-1])
            if verdict.kind == "gap":
                self.gaps += 1
            elif verdict.kind == "restart":
                self.restarts += 1
        else:
            self.blocks_bad += 1
        return verdict

    def _bad(self, what: str) -> Verdict:
        return Verdict("bad", f"{self.topic}: block {self.blocks_in} rejected: {what}")

    def _check(self, msg: Any) -> Verdict:
        raw = isinstance(msg, (bytes, bytearray, memoryview))  # raw subscription: serialized CDR
        fast = split_block_cdr(msg, self._label, len(self.channels) + 1) if raw and self._label is not None else None
        if fast is not None:  # same channel label as an accepted block, layout consistent, all finite
            times, values = fast
            return self._check_times(times, values)
        try:
            if raw:
                times, values, names = decode_block_cdr(msg)
            else:
                times, values, names = decode_block(msg)
        except ValueError as exc:
            return self._bad(f"invalid block layout: {exc}")
        n = times.shape[0]
        if n == 0:
            return self._bad("block has no samples")
        expected = list(self.channels)
        if len(names) != len(expected):
            return self._bad(
                f"{len(names)} channels but the model expects {len(expected)} "
                f"({', '.join(expected[:4])}{', ...' if len(expected) > 4 else ''})"
            )
        if self.check_names and names != expected:
            k = next(i for i, (a, b) in enumerate(zip(names, expected)) if a != b)
            return self._bad(f"channel {k + 1} is named {names[k]!r}, the model expects {expected[k]!r}")
        finite = np.isfinite(values)
        if not finite.all():
            i, j = (int(v) for v in np.argwhere(~finite)[0])
            return self._bad(
                f"{int((~finite).sum())} NaN/Inf values (first at sample {i}, t={times[i]:.9g} s, channel {names[j]!r})"
            )
        verdict = self._check_times(times, values)
        if raw and verdict.accepted and self.check_names:
            self._label = cdr_label_bytes(msg)  # later blocks with these exact label bytes take the fast path
        return verdict

    def _check_times(self, times: np.ndarray, values: np.ndarray) -> Verdict:
        """Sample spacing and continuity of a block whose layout, channels and values passed."""
        n = times.shape[0]
        if self.dt is None and n >= 2:
            step = float(times[1] - times[0])
            if not (math.isfinite(step) and step > 0.0):
                return self._bad(f"sample times not increasing (t[0]={times[0]!r}, t[1]={times[1]!r})")
            self.dt = step
        tol = self.tolerance * self.dt if self.dt else 0.0
        if n >= 2:
            steps = np.diff(times)
            dev = float(np.max(np.abs(steps - self.dt)))
            if dev > tol:
                k = int(np.argmax(np.abs(steps - self.dt)))
                return self._bad(
                    f"sample spacing {steps[k]:.9g} s between samples {k} and {k + 1} differs from dt={self.dt:.9g} s"
                )
        if self.dt is None:
            return self._bad("cannot determine the sample interval from a 1-sample block: set parameter 'dt'")
        t0 = float(times[0])
        if self.last_time is None:
            return Verdict("first", f"{self.topic}: stream starts at t={t0:.9g} s", times, values)
        expect = self.last_time + self.dt
        if abs(t0 - expect) <= tol:
            return Verdict("continue", "", times, values)
        if t0 <= self.last_time + tol:
            return Verdict(
                "restart",
                f"{self.topic}: time went back from t={self.last_time:.9g} s to t={t0:.9g} s (loop/restart)",
                times,
                values,
            )
        missing = max(1, int(round((t0 - expect) / self.dt)))
        return Verdict(
            "gap",
            f"{self.topic}: time gap: {missing} sample(s) missing between t={self.last_time:.9g} s and t={t0:.9g} s",
            times,
            values,
        )


# --------------------------------------------------------------------------- models


def params_file_dirs(args: Sequence[str] | None) -> list[Path]:
    """Directories of the ``--params-file`` arguments inside ``--ros-args`` (last first).

    Parameters
    ----------
    args : sequence of str or None
        Command line (``sys.argv`` when ``None``).

    Returns
    -------
    list of pathlib.Path
    """
    argv = list(sys.argv if args is None else args)
    out: list[Path] = []
    for i, a in enumerate(argv):
        if a == "--params-file" and i + 1 < len(argv):
            out.append(Path(argv[i + 1]).expanduser().resolve().parent)
        elif a.startswith("--params-file="):
            out.append(Path(a.split("=", 1)[1]).expanduser().resolve().parent)
    return out[::-1]


def _share_dir() -> Path | None:
    """``share/gmss_ros`` of an installed (colcon) package, or ``None`` (no ament index / not installed)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("gmss_ros"))
    except Exception:  # noqa: BLE001 - PackageNotFoundError, unset AMENT_PREFIX_PATH, missing module
        return None


def _resolve(name: str, value: str, base_dirs: Sequence[Path]) -> Path:
    """Resolve a model path parameter (see the module docstring); errors name the parameter."""
    from gmss_ros.io.models import resolve_model_path

    if not value:
        raise NodeConfigError(f"parameter '{name}' is empty: give the model YAML file (e.g. via --params-file)")
    p = Path(value).expanduser()
    if p.is_absolute():
        return p
    for d in base_dirs:
        if (d / p).is_file():
            return d / p
    share = _share_dir()
    if share is not None and (share / "config" / p).is_file():
        return share / "config" / p
    cand = resolve_model_path(p, base_dirs[0] if base_dirs else None)
    if not cand.is_file():
        tried = ", ".join(str(d / p) for d in base_dirs) or str(cand)
        raise NodeConfigError(f"parameter '{name}': model file {value!r} not found (tried {tried})")
    return cand


def load_models(spacecraft: str, launch_vehicle: str, base_dirs: Sequence[Path] = ()):
    """Load and cross-check the spacecraft and launch-vehicle models named by node parameters.

    Parameters
    ----------
    spacecraft, launch_vehicle : str
        Parameter values (paths to model YAML files).
    base_dirs : sequence of Path
        Directories tried for relative paths, in order.

    Returns
    -------
    (Spacecraft, LaunchVehicle)

    Raises
    ------
    NodeConfigError
        Missing file, invalid model (the message names file and field), model-check
        errors, or interface DOFs that differ between the two models.
    """
    from gmss_ros.io.models import launch_vehicle_interface_labels, load_launch_vehicle, load_spacecraft

    sc_path = _resolve("spacecraft", spacecraft, base_dirs)
    lv_path = _resolve("launch_vehicle", launch_vehicle, base_dirs)
    try:
        sc = load_spacecraft(sc_path)
        lv = load_launch_vehicle(lv_path)
        lv_iface = tuple(launch_vehicle_interface_labels(lv_path))
    except ValueError as exc:
        raise NodeConfigError(str(exc)) from None
    if tuple(sc.interface_labels) != lv_iface:
        raise NodeConfigError(
            f"interface DOFs differ between {sc_path} {list(sc.interface_labels)} and {lv_path} {list(lv_iface)} "
            "(same labels, same order required)"
        )
    report = sc.check()
    if not report.ok:
        raise NodeConfigError(f"{sc_path}: model check failed: {'; '.join(report.errors)}")
    return sc, lv


def level_byte(level: int) -> bytes:
    """``DiagnosticStatus.level`` value (a 1-byte ``bytes``) of an int level."""
    return bytes([int(level)])


def key_values(**items: Any) -> list[KeyValue]:
    """``KeyValue`` list; floats are written with ``repr`` (exact round trip)."""
    out = []
    for k, v in items.items():
        if isinstance(v, float):
            text = repr(v)
        elif v is None:
            text = ""
        else:
            text = str(v)
        out.append(KeyValue(key=k, value=text))
    return out


def event_info_dt(msg: String) -> float | None:
    """Sample interval (s) from an ``/lv/event_info`` JSON message, or ``None`` (the force-event rule's reading)."""
    return force_bag_rules.event_info_dt(getattr(msg, "data", None))


def wants_help(argv: Sequence[str]) -> bool:
    """True if ``-h``/``--help`` appears before ``--ros-args`` (rcl owns everything after it)."""
    head = list(argv[1:])
    if "--ros-args" in head:
        head = head[: head.index("--ros-args")]
    return any(a in ("-h", "--help") for a in head)


# --------------------------------------------------------------------------- node


class CouplingNode(Node):
    """The ``coupling`` node (see the module docstring).

    Parameters
    ----------
    node_name : str
        Default ``coupling``.
    args : sequence of str, optional
        The command line, used only to find ``--params-file`` directories for
        relative model paths.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``).

    Raises
    ------
    NodeConfigError
        Bad models or parameters; raised before any publisher is created.
    """

    def __init__(self, node_name: str = "coupling", *, args: Sequence[str] | None = None, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        from gmss_ros.dynamics import couple
        from gmss_ros.dynamics._kernels import warm_up

        warm_up()  # numba kernels loaded now, not on the first block

        sc_file = declare_parameter(self, "spacecraft", "", "Spacecraft model YAML file", read_only=True)
        lv_file = declare_parameter(self, "launch_vehicle", "", "Launch-vehicle model YAML file", read_only=True)
        model_dir = declare_parameter(
            self, "model_dir", "", "Base directory of relative model paths (default: the params file's)", read_only=True
        )
        dt = declare_parameter(
            self,
            "dt",
            0.0,
            "Sample interval of /lv/modal_force, s (0 = from /lv/event_info or the first block)",
            read_only=True,
            min_value=0.0,
            max_value=_MAX,
        )
        tol = declare_parameter(
            self,
            "time_tolerance",
            force_bag_rules.TIME_TOLERANCE,
            "Allowed sample-time deviation from t_prev + dt, as a fraction of dt",
            read_only=True,
            min_value=0.0,
            max_value=0.5,
        )
        check_names = declare_parameter(
            self, "check_channel_names", True, "Require the input channel names to equal the LV mode labels",
            read_only=True,
        )
        period = declare_parameter(
            self, "diagnostics_period", 1.0, "Period of the /diagnostics status, s",
            read_only=True, min_value=0.01, max_value=3600.0,
        )
        dirs = ([Path(model_dir)] if model_dir else []) + params_file_dirs(args)
        self.spacecraft, self.launch_vehicle = load_models(sc_file, lv_file, dirs)
        try:
            self.system = couple(self.launch_vehicle, self.spacecraft)
        except ValueError as exc:
            raise NodeConfigError(f"cannot couple {sc_file} to {lv_file}: {exc}") from None
        sc = self.spacecraft
        self._has_members = sc.member_coefficients is not None
        self._channels = {
            ACCELERATION_TOPIC: list(sc.labels),
            INTERFACE_FORCE_TOPIC: list(sc.interface_labels),
        }
        if self._has_members:
            self._channels[MEMBER_LOAD_TOPIC] = list(sc.member_labels)
        self.checker = StreamChecker(
            MODAL_FORCE_TOPIC,
            list(self.launch_vehicle.mode_labels or [f"mode_{k + 1}" for k in range(self.launch_vehicle.n_modes)]),
            dt if dt > 0.0 else None,
            tol,
            check_names and bool(self.launch_vehicle.mode_labels),
        )
        self._integ = None
        self.samples_out = 0
        self.blocks_out = 0
        self.resets = 0
        self._worst = OK
        self._last_event = ""

        # Everything validated: create the endpoints.
        qos = block_publisher_qos()
        self._pubs = {topic: self.create_publisher(Float64MultiArray, topic, qos) for topic in self._channels}
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_DEPTH)
        self._sub = self.create_subscription(
            Float64MultiArray, MODAL_FORCE_TOPIC, self._on_block, block_subscription_qos(), raw=True)
        self.create_subscription(String, EVENT_INFO_TOPIC, self._on_event_info, latched_qos())
        self.create_timer(period, self._periodic)
        self.get_logger().info(
            f"coupled {sc.name} ({sc.n_modes} modes, {sc.n_out} outputs) to {self.launch_vehicle.name} "
            f"({self.launch_vehicle.n_modes} modes): {self.system.n_dof} DOF; publishing "
            + ", ".join(self._channels)
        )

    # ------------------------------------------------------------------ callbacks

    def _on_event_info(self, msg: String) -> None:
        dt = event_info_dt(msg)
        if dt is not None and self.checker.dt is None:
            self.checker.dt = dt
        if self._integ is None and self.checker.dt is not None:
            # build the exact integrator now (eigen-decompositions, output maps), before the first block arrives
            try:
                self._integ = self.system.integrator(self.checker.dt)
                self._warm_up()
            except ValueError:
                self._integ = None  # reported, with the block, by _on_block

    def _outputs(self, res, topics) -> dict:
        """The coupled outputs of one integrated block for the given topics (Eqs. 30, 11, 33)."""
        out = {}
        if ACCELERATION_TOPIC in topics:
            out[ACCELERATION_TOPIC] = res.sc_acceleration(0)
        if INTERFACE_FORCE_TOPIC in topics:
            out[INTERFACE_FORCE_TOPIC] = res.interface_force(0)
        if MEMBER_LOAD_TOPIC in topics:
            out[MEMBER_LOAD_TOPIC] = res.member_loads(0)
        return out

    def _warm_up(self) -> None:
        """Run every code path of a block once (output maps built, numba specialisations loaded), then reset."""
        L = self.system.lv.n_modes
        self._outputs(self._integ.step(np.zeros((3, L))), self._pubs)
        self._integ.reset()

    def _on_block(self, msg: Float64MultiArray | bytes) -> None:
        """One queued block and every block queued behind it: checked one by one, integrated in batches."""
        batch: list[Verdict] = []
        msgs = [msg, *(item[0] for item in take_queued(self._sub))]
        trace("cb %d", len(msgs))
        for m in msgs:
            v = self.checker.check(m)
            if not v.accepted:
                self._report(ERROR, v.message + " (skipped; nothing published for it)")
                continue
            if v.kind in ("gap", "restart", "first"):
                self._integrate(batch)  # everything before the discontinuity first
                batch = []
                if not self._prepare(v):
                    continue
            batch.append(v)
        self._integrate(batch)
        trace("cb end")

    def _prepare(self, v: Verdict) -> bool:
        """Integrator ready for a block starting a stream segment (built, or reset after a gap/restart)."""
        if self._integ is None:
            try:
                self._integ = self.system.integrator(self.checker.dt)
            except ValueError as exc:
                self.checker.forget()
                self._report(ERROR, f"cannot integrate with dt={self.checker.dt!r} s ({exc}); block skipped")
                return False
        elif v.kind in ("gap", "restart"):
            self._integ.reset()
            self.resets += 1
            self._report(WARN, v.message + "; integrator reset to the initial conditions at this block")
        return True

    def _integrate(self, batch: list[Verdict]) -> None:
        """Integrate consecutive accepted blocks in one step and publish the outputs block by block."""
        if not batch:
            return
        try:
            trace("checked")
            values = batch[0].values if len(batch) == 1 else np.concatenate([v.values for v in batch])
            res = self._integ.step(values)
            trace("stepped")
            # a topic nobody subscribes to is neither computed nor published (the integration always runs)
            topics = [t for t, pub in self._pubs.items() if pub.get_subscription_count() > 0]
            outputs = self._outputs(res, topics)
            msgs = []
            k = 0
            for v in batch:
                n = v.times.shape[0]
                msgs.append({t: encode_block_cdr(v.times, outputs[t][k:k + n], self._channels[t]) for t in topics})
                k += n
        except ValueError as exc:  # should not happen after the checks; never publish half a result
            self._integ.reset()
            self.checker.forget()
            self._report(ERROR, f"{MODAL_FORCE_TOPIC}: integration failed ({exc}); {len(batch)} block(s) skipped, "
                                "integrator reset")
            return
        trace("encoded")
        for block_msgs, v in zip(msgs, batch):
            for topic, out in block_msgs.items():
                publish_with_backpressure(self._pubs[topic], out, context=self.context)
            self.samples_out += v.times.shape[0]
            self.blocks_out += 1

    # ------------------------------------------------------------------ diagnostics

    def _status(self, level: int, message: str) -> DiagnosticStatus:
        c = self.checker
        return DiagnosticStatus(
            level=level_byte(level),
            name=f"{self.get_name()}: {MODAL_FORCE_TOPIC}",
            message=message,
            hardware_id=self.spacecraft.name,
            values=key_values(
                blocks_in=c.blocks_in,
                samples_in=c.samples_in,
                blocks_out=self.blocks_out,
                samples_out=self.samples_out,
                blocks_skipped=c.blocks_bad,
                gaps=c.gaps,
                restarts=c.restarts,
                resets=self.resets,
                dt_s=c.dt,
                last_time_s=c.last_time,
                last_event=self._last_event,
                input_publishers=self._sub.get_publisher_count(),
            ),
        )

    def _publish_diag(self, status: DiagnosticStatus) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status]
        self._pub_diag.publish(arr)

    def _report(self, level: int, message: str) -> None:
        """Publish a stream event now (and log it); remembered for the next periodic status."""
        self._worst = max(self._worst, level)
        self._last_event = message
        if level == ERROR:  # one call site per severity (rclpy logger contexts are per call site)
            self.get_logger().error(message)
        else:
            self.get_logger().warning(message)
        self._publish_diag(self._status(level, message))

    def _periodic(self) -> None:
        level, self._worst = self._worst, OK
        self._publish_diag(self._status(level, PERIODIC_TEXT[level]))


def main(args: list[str] | None = None) -> int:
    """Console entry point ``coupling`` (``ros2 run gmss_ros coupling --ros-args --params-file ...``)."""
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(__doc__)
        return 0
    return run_node(lambda ctx: CouplingNode(context=ctx, args=argv), name="coupling", args=argv)


if __name__ == "__main__":
    raise SystemExit(main())
