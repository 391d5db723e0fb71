"""Coupling node: LV modal forces in, coupled spacecraft responses out (Eqs. 10-12, 30, 11, 33).

The spacecraft coupled to the launch vehicle (Eq. 12, all modes), integrated block by block with the exact
streaming first-order-hold integrator of :mod:`gmss_ros.dynamics`: one output sample per input sample, at the
input's sample times.  The stream checks are :class:`~gmss_ros.nodes.stream.StreamChecker`'s, whether the responses
are the event's :class:`~gmss_ros.nodes.stream.ResponseValidity`'s; this module moves messages.

Topics (docs/nodes.md, "coupling": parameters, stream checks):

* sub ``/lv/modal_force`` -- LV modal force blocks, N (RELIABLE + KEEP_ALL)
* sub ``/lv/event_info`` -- the sample rate and the event (JSON, latched)
* pub ``/sc/acceleration`` -- SC absolute accelerations (Eq. 30), m/s^2
* pub ``/sc/interface_force`` -- interface forces (Eq. 11), N
* pub ``/sc/member_load`` -- member loads (Eq. 33), N or N m, when the model has member coefficients
* pub ``/diagnostics`` -- the ``coupling: /lv/modal_force`` stream status

A managed node (:mod:`gmss_ros.nodes.managed`): configure couples the models, activate creates the topics.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from std_msgs.msg import Float64MultiArray, String

from gmss_ros.io import force_bag_rules
from gmss_ros.io.blocks import encode_block_cdr
from gmss_ros.nodes import topics
from gmss_ros.nodes._common import NodeConfigError, publish_with_backpressure, take_queued
from gmss_ros.nodes.diagnostics import ERROR, WARN, Reporter
from gmss_ros.nodes.launch import ShutdownRequest, launch
from gmss_ros.nodes.managed import ManagedNode, run_managed
from gmss_ros.nodes.models import load_models, params_file_dirs
from gmss_ros.nodes.params import COUPLING
from gmss_ros.nodes.runtime import trace
from gmss_ros.nodes.stream import EventInfo, ResponseValidity, StreamChecker, Verdict
from gmss_ros.nodes.topics import EVENT_INFO as EVENT_INFO_TOPIC, MODAL_FORCE as MODAL_FORCE_TOPIC, qos

__all__ = ["ACCELERATION_TOPIC", "INTERFACE_FORCE_TOPIC", "MEMBER_LOAD_TOPIC", "DIAGNOSTICS_TOPIC", "StreamChecker",
           "event_info_dt", "CouplingNode", "main", "run"]

ACCELERATION_TOPIC = topics.ACCELERATION
INTERFACE_FORCE_TOPIC = topics.INTERFACE_FORCE
MEMBER_LOAD_TOPIC = topics.MEMBER_LOAD
DIAGNOSTICS_TOPIC = topics.DIAGNOSTICS


def event_info_dt(msg: String) -> float | None:
    """Sample interval (s) from an ``/lv/event_info`` JSON message, or ``None`` (the force-event rule's reading)."""
    return force_bag_rules.event_info_dt(getattr(msg, "data", None))


class CouplingNode(ManagedNode):
    """The ``coupling`` node (module docstring), a managed node (:class:`~gmss_ros.nodes.managed.ManagedNode`):
    ``node_name`` (default ``coupling``), ``args`` (the command line: ``--params-file`` directories for relative
    model paths), ``**kwargs`` for :class:`rclpy.lifecycle.LifecycleNode`.  With ``autostart`` (the default) it
    raises :class:`NodeConfigError` for bad models or parameters, before any publisher is created.
    """

    def __init__(self, node_name: str = "coupling", *, args: Sequence[str] | None = None, **kwargs: Any) -> None:
        super().__init__(node_name, COUPLING, args=args, **kwargs)
        self.system = self._integ = None
        self.autostart()

    def setup(self, prm: dict) -> None:
        """``configure``: models loaded and coupled, the modal decomposition computed (the integrator's set-up,
        independent of dt), the integrator built when ``dt`` is given."""
        from gmss_ros.dynamics import couple
        from gmss_ros.dynamics._kernels import warm_up

        self._prm = prm
        sc_file, lv_file, model_dir = prm["spacecraft"], prm["launch_vehicle"], prm["model_dir"]
        warm_up()  # numba kernels loaded now, not on the first block
        dirs = ([Path(model_dir)] if model_dir else []) + params_file_dirs(self.args)
        self.spacecraft, self.launch_vehicle = load_models(sc_file, lv_file, dirs)
        try:
            self.system = couple(self.launch_vehicle, self.spacecraft)
        except ValueError as exc:
            raise NodeConfigError(f"cannot couple {sc_file} to {lv_file}: {exc}") from None
        try:  # the heavy part (errors are reported when the integrator is built)
            self.system.modal_decomposition(cache_dir=prm["cache_dir"], notice=self.get_logger().warning)
            if prm["dt"] > 0.0:
                self._integ = self.system.integrator(prm["dt"])
        except (ValueError, np.linalg.LinAlgError):
            self._integ = None
        sc = self.spacecraft
        self._channels = {ACCELERATION_TOPIC: list(sc.labels), INTERFACE_FORCE_TOPIC: list(sc.interface_labels)}
        if sc.member_coefficients is not None:
            self._channels[MEMBER_LOAD_TOPIC] = list(sc.member_labels)

    def start(self) -> None:
        """``activate``: a fresh stream (checks, counters, the integrator reset) and the endpoints."""
        prm, sc, lv = self._prm, self.spacecraft, self.launch_vehicle
        modes = list(lv.mode_labels or [f"mode_{k + 1}" for k in range(lv.n_modes)])
        dt = prm["dt"] if prm["dt"] > 0.0 else None
        self.checker = StreamChecker(MODAL_FORCE_TOPIC, modes, dt, prm["time_tolerance"],
                                     prm["check_channel_names"] and bool(lv.mode_labels))
        if self._integ is not None and (dt is None or self._integ.dt != dt):
            self._integ = None  # (the sample interval of the previous run's event)
        elif self._integ is not None:
            self._integ.reset()
        self.validity = ResponseValidity(MODAL_FORCE_TOPIC)  # are the published responses the event's?
        self.samples_out = self.blocks_out = self.resets = 0
        add = self.run_entity
        self._pubs = {t: add(self.create_publisher(Float64MultiArray, t, topics.qos(t))) for t in self._channels}
        self.diag = Reporter(self, f"{self.get_name()}: {MODAL_FORCE_TOPIC}", sc.name, self._status_values)
        add(self.diag.publisher)
        self._sub = add(self.create_subscription(
            Float64MultiArray, MODAL_FORCE_TOPIC, self.live(self._on_block), topics.qos(MODAL_FORCE_TOPIC), raw=True))
        add(self.create_subscription(String, EVENT_INFO_TOPIC, self.live(self._on_event_info), qos(EVENT_INFO_TOPIC)))
        add(self.diag.start(prm["diagnostics_period"], self.live(self._periodic)))
        self.get_logger().info(
            f"coupled {sc.name} ({sc.n_modes} modes, {sc.n_out} outputs) to {lv.name} ({lv.n_modes} modes): "
            f"{self.system.n_dof} DOF; publishing " + ", ".join(self._channels))

    def stop(self, why: str) -> None:
        """``deactivate``: the endpoints destroyed (what was published stays published)."""
        self.end_entities()
        self.get_logger().info(f"{why}: {self.blocks_out} blocks, {self.samples_out} samples published in this run")

    def release(self) -> None:
        """``cleanup``: the models and the integrator dropped."""
        self.system = self._integ = self.spacecraft = self.launch_vehicle = None

    # ------------------------------------------------------------------ callbacks

    def _on_event_info(self, msg: String) -> None:
        info = EventInfo.from_json(msg.data)
        if info is None:
            self._report(ERROR, f"{EVENT_INFO_TOPIC}: not a JSON object: {msg.data[:80]!r}")
            return
        previous, self.validity.event = self.validity.event, info
        new_event = previous is not None and (info.event_id != previous.event_id or info.dt != previous.dt)
        if new_event:
            # a new event: its first block starts a new stream, with its own sample interval
            dt_changed = info.dt is not None and info.dt != self.checker.dt
            self.checker.start_event(info.dt if info.dt is not None else self.checker.dt)
            self.validity.new_event()
            if dt_changed:
                self._integ = None  # rebuilt below for the new sample interval
            elif self._integ is not None:
                self._integ.reset()
            self._report(WARN, f"{EVENT_INFO_TOPIC}: new event {info.event_id} (dt={self.checker.dt!r} s): "
                               "stream and integrator restarted")
        elif info.dt is not None and self.checker.dt is None:
            self.checker.dt = info.dt
        elif self.validity.segment_start is not None:  # blocks arrived before the announcement
            self._events(self.validity.check_start(self.validity.segment_start, self.checker.dt,
                                                   self.checker.tolerance))
        if self._integ is None and self.checker.dt is not None:
            # build the exact integrator now (eigen-decompositions, output maps), before the first block arrives
            try:
                self._integ = self.system.integrator(self.checker.dt)
                self._warm_up()
            except ValueError:
                self._integ = None  # reported, with the block, by _on_block

    def _events(self, events: list[tuple[str, str]]) -> None:
        """Report the stream events of :class:`~gmss_ros.nodes.stream.ResponseValidity`."""
        for level, text in events:
            self._report(ERROR if level == "error" else WARN, text)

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
        self._events(self.validity.publishers(self._sub.get_publisher_count()))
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
            reset = False
        else:
            reset = v.kind in ("gap", "restart")
            if reset:
                self._integ.reset()
                self.resets += 1
        self._events(self.validity.begin_segment(v.kind, float(v.times[0]), v.message, reset, self.checker.dt,
                                                 self.checker.tolerance))
        return True

    def _integrate(self, batch: list[Verdict]) -> None:
        """Integrate consecutive accepted blocks in one step and publish the outputs block by block."""
        if not batch:
            return
        try:
            trace("checked")
            values = batch[0].values if len(batch) == 1 else np.concatenate([v.values for v in batch])
            with np.errstate(all="ignore"):  # overflow is checked below, not printed
                res = self._integ.step(values)
                trace("stepped")
                # a topic nobody subscribes to is neither computed nor published (the integration always runs)
                topics = [t for t, pub in self._pubs.items() if pub.get_subscription_count() > 0]
                outputs = self._outputs(res, topics)
            bad = [t for t in topics if not np.isfinite(outputs[t]).all()]
            if bad or not self._integ.finite():
                raise ValueError(f"non-finite responses on {', '.join(bad) or 'the integrator state'} "
                                 f"(values up to {float(np.max(np.abs(values))):.3g} overflow the integration)")
            msgs = []
            k = 0
            for v in batch:
                n = v.times.shape[0]
                msgs.append({t: encode_block_cdr(v.times, outputs[t][k:k + n], self._channels[t]) for t in topics})
                k += n
        except ValueError as exc:  # should not happen after the checks; never publish half a result
            self._integ.reset()
            self.checker.forget()
            self.validity.rejected_at = float(batch[0].times[0])
            self._report(ERROR, f"{MODAL_FORCE_TOPIC}: integration failed ({exc}); {len(batch)} block(s) from "
                                f"t={self.validity.rejected_at:.9g} s skipped, integrator reset")
            return
        trace("encoded")
        for block_msgs, v in zip(msgs, batch):
            for topic, out in block_msgs.items():
                publish_with_backpressure(self._pubs[topic], out, context=self.context)
            self.samples_out += v.times.shape[0]
            self.blocks_out += 1

    # ------------------------------------------------------------------ diagnostics

    def _status_values(self) -> dict:
        c = self.checker
        return dict(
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
            last_event=self.diag.last_event,
            stream_error=self.validity.error,
            input_publishers=self._sub.get_publisher_count(),
        )

    def _report(self, level: bytes, message: str) -> None:
        """Publish a stream event now (and log it); remembered for the next periodic status."""
        self.diag.event(level, message)

    def _periodic(self) -> None:
        level, message = self.diag.periodic()  # the worst since the last report, with the latest event's text
        if self.validity.error:  # as long as the published responses are not the event's
            level, message = ERROR, self.validity.error
        self.diag.publish([self.diag.status(level, message)])


def main(args: list[str] | None = None) -> int:
    """Console entry point ``coupling`` (``ros2 run gmss_ros coupling --ros-args --params-file ...``); ``--help``."""
    return launch("coupling", args)


def run(argv: list[str], shutdown: ShutdownRequest | None = None) -> int:
    """Run the coupling process on the command line ``argv`` (after :func:`gmss_ros.nodes.launch.launch`)."""
    return run_managed(CouplingNode, "coupling", argv, shutdown)


if __name__ == "__main__":
    raise SystemExit(main())
