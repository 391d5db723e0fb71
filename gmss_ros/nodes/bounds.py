"""Bounds node: running GMSS bounds, SRS envelopes and the Table-1 summary of a load event.

Wiring only: what arrives goes to a :class:`~gmss_ros.nodes.bounds_pipeline.BoundsPipeline` (the monitor, the
SRS, the force worker and the event state, ROS-free) and what it returns is published.

Topics (docs/nodes.md, "bounds": parameters, states, key-values):

* sub ``/lv/modal_force``, ``/sc/acceleration``, ``/sc/interface_force``, ``/sc/member_load`` -- blocks
  (RELIABLE + KEEP_ALL; member loads when the model has them)
* sub ``/player/status``, ``/lv/event_info`` -- the player's end-of-bag marker and event (JSON, latched)
* pub ``/gmss/summary`` -- Table 1 and the load rows, one ``DiagnosticStatus`` each (latched)
* pub ``/gmss/bounds`` -- running transient maxima and Eq. 31/32 bounds per output DOF, m/s^2 (latched)
* pub ``/gmss/envelope`` -- running SRS envelopes, m/s^2 (latched)
* pub ``/diagnostics`` -- the ``bounds: inputs`` status, stream events and the summary

A managed node (:mod:`gmss_ros.nodes.managed`): configure builds the pipeline, activate starts a run, deactivate
ends it with its end state (never ``final`` before the end of the bag).
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from std_msgs.msg import Float64MultiArray, String

from gmss_ros.io.blocks import encode_block
from gmss_ros.nodes import topics
from gmss_ros.nodes._common import take_queued, trace, with_message_info
from gmss_ros.nodes.bounds_pipeline import (
    BoundsConfig,
    BoundsPipeline,
    Diagnostics,
    Event,
    Log,
    Output,
    Running,
    Summary,
)
from gmss_ros.nodes.bounds_state import LOAD_TOPICS
from gmss_ros.nodes.diagnostics import ERROR, OK, WARN, Reporter
from gmss_ros.nodes.launch import ShutdownRequest, launch
from gmss_ros.nodes.managed import ManagedNode, run_managed
from gmss_ros.nodes.messages import decode_envelope, diagnostic_status, encode_envelope, summary_rows
from gmss_ros.nodes.models import load_models, params_file_dirs
from gmss_ros.nodes.params import BOUNDS

__all__ = ["SUMMARY_TOPIC", "BOUNDS_TOPIC", "ENVELOPE_TOPIC", "STATUS_TOPIC", "encode_envelope", "decode_envelope",
           "summary_rows", "BoundsNode", "main", "run"]

SUMMARY_TOPIC = topics.SUMMARY
BOUNDS_TOPIC = topics.BOUNDS
ENVELOPE_TOPIC = topics.ENVELOPE
STATUS_TOPIC = topics.STATUS
_LEVEL = {"ok": OK, "warn": WARN, "error": ERROR}
#: Period (s) of the check for force batches the worker thread finished (a timer active only meanwhile).
HARVEST_PERIOD = 0.002


def _received(info: Any) -> int:
    """The DDS reception time stamp of a message (its order of arrival)."""
    return info.get("received_timestamp", 0) if isinstance(info, dict) else 0


class BoundsNode(ManagedNode):
    """The ``bounds`` node (module docstring), a managed node (:class:`~gmss_ros.nodes.managed.ManagedNode`):
    ``node_name`` (default ``bounds``), ``args`` (the command line: ``--params-file`` directories for relative model
    paths), ``**kwargs`` for :class:`rclpy.lifecycle.LifecycleNode`.  With ``autostart`` (the default) it raises
    :class:`NodeConfigError` for bad models or GMSS options, before any publisher is created.
    """

    def __init__(self, node_name: str = "bounds", *, args: Sequence[str] | None = None, **kwargs: Any) -> None:
        super().__init__(node_name, BOUNDS, args=args, **kwargs)
        self.pipeline: BoundsPipeline | None = None
        self._snapshot: dict | None = None  # the inputs' key-values of the event being published
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.autostart()

    def setup(self, prm: dict) -> None:
        """``configure``: the GMSS options checked, the models loaded, the pipeline (monitor, SRS) built; the
        summary (latched) and ``/diagnostics`` publishers created: a run's end state stays readable after it."""
        config = BoundsConfig.from_parameters(prm)
        dirs = ([Path(prm["model_dir"])] if prm["model_dir"] else []) + params_file_dirs(self.args)
        self.spacecraft, self.launch_vehicle = load_models(prm["spacecraft"], prm["launch_vehicle"], dirs)
        self.pipeline = BoundsPipeline(self.spacecraft, self.launch_vehicle, config, name=self.get_name(),
                                       publisher_count=self._publisher_count, received_clock=time.time_ns)
        self._period, self._fresh = 1.0 / prm["publish_rate"], True
        self._pub_summary = self.create_publisher(DiagnosticArray, topics.SUMMARY, topics.qos(topics.SUMMARY))
        self.diag = Reporter(self, f"{self.get_name()}: inputs", self.spacecraft.name, self._values)
        o = config.options
        self.get_logger().info(
            f"GMSS bounds of {self.spacecraft.name} on {self.launch_vehicle.name}: {len(self.pipeline.summary_dofs())} "
            f"summary DOFs, tunings {list(o.tunings)}, {o.method}/{o.weights}/{o.interface}/{o.payload}, design "
            f"bound {o.bound_rule}" + ("" if o.coverage is None else f", calibrated values for {o.coverage:.0%} "
                                       "coverage: " + "; ".join(self.pipeline.calibration_notes())))

    def start(self) -> None:
        """``activate``: a new run (the pipeline reset after a previous one) and its endpoints."""
        if not self._fresh:
            self.pipeline.reset()
        self._fresh = False
        # finished worker batches are counted at the next callback or by this timer, running only while batches
        # are in flight (rclpy 7.1's EventsExecutor has no guard conditions)
        add, q = self.run_entity, topics.qos
        self._harvest_timer = add(self.create_timer(HARVEST_PERIOD, self.live(self._harvest_tick)))
        self._harvest_timer.cancel()
        self._pub_bounds = add(self.create_publisher(Float64MultiArray, topics.BOUNDS, q(topics.BOUNDS)))
        self._pub_env = None
        if self.pipeline.publishes_envelope:
            self._pub_env = add(self.create_publisher(Float64MultiArray, topics.ENVELOPE, q(topics.ENVELOPE)))
        block, live = q(topics.MODAL_FORCE), self.live

        def sub(msg_type, topic, callback, qos, **kw):
            return self.create_subscription(msg_type, topic, live(callback), qos, **kw)

        self._subs = {
            "force": sub(Float64MultiArray, topics.MODAL_FORCE,
                         with_message_info(lambda m, i: self._on_blocks("force", m, i)), block, raw=True),
            "response": sub(Float64MultiArray, topics.ACCELERATION,
                            with_message_info(lambda m, i: self._on_blocks("response", m, i)), block, raw=True),
            "status": sub(String, topics.STATUS, lambda m: self._emit(self.pipeline.player_status(m.data)),
                          q(topics.STATUS)),
        }
        self._load_subs = {qty: sub(
            Float64MultiArray, LOAD_TOPICS[qty],
            with_message_info(lambda m, i, qty=qty: self._emit(self.pipeline.load(qty, m))), block, raw=True)
            for qty in self.pipeline.loads}
        for entity in (*self._subs.values(), *self._load_subs.values()):
            add(entity)
        add(sub(String, topics.EVENT_INFO, lambda m: self._emit(self.pipeline.event_info(m.data)),
                q(topics.EVENT_INFO)))
        add(self.diag.start(self._period, live(lambda: self._emit(self.pipeline.periodic()))))

    def stop(self, why: str) -> None:
        """``deactivate``: the run's end state published (:meth:`BoundsPipeline.end_run`), then the run's
        endpoints destroyed (not the summary's and the diagnostics' publishers: nothing published is lost)."""
        self._emit(self.pipeline.end_run(why))
        self.end_entities()

    def release(self) -> None:
        """``cleanup``: the force worker stopped, the models and the summary publisher dropped."""
        if self.pipeline is not None:
            self.pipeline.close()
            self.destroy_publisher(self._pub_summary)
            self.destroy_publisher(self.diag.publisher)
        self.pipeline = self.spacecraft = self.launch_vehicle = None

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Run-time changes of ``design_limit_g``, ``final_timeout``, ``stall_timeout`` and ``lag_limit`` (the
        others are read-only)."""
        changes = {p.name: float(p.value) for p in params
                   if p.name in ("design_limit_g", "final_timeout", "stall_timeout", "lag_limit")}
        if changes and self.pipeline is not None:
            self.pipeline.update(**changes)
        return SetParametersResult(successful=True)

    @property
    def state(self) -> str:
        """``running``, ``incomplete``, ``stalled``, ``no_data`` or the published end state (``final``, ...)."""
        return self.pipeline.bounds_state.state

    @property
    def final_state(self) -> str | None:
        """The published end state of the current segment, or ``None``."""
        return self.pipeline.bounds_state.final_state

    @property
    def resets(self) -> int:
        """Monitor resets so far (new segments and new events)."""
        return self.pipeline.bounds_state.resets

    # ------------------------------------------------------------------ wiring

    def _publisher_count(self, topic: str) -> int:
        """Matched publishers of an input topic (what the pipeline asks of the ROS graph)."""
        if topic == topics.MODAL_FORCE:
            return self._subs["force"].get_publisher_count()
        for qty, sub in self._load_subs.items():
            if LOAD_TOPICS[qty] == topic:
                return sub.get_publisher_count()
        return 0

    def _values(self) -> dict:
        """Key-values of the ``bounds: inputs`` status (the event's snapshot while an event is published)."""
        values = dict(self._snapshot) if self._snapshot is not None else self.pipeline.inputs_values()
        values["last_event"] = self.diag.last_event
        values.update({f"{k}_publishers": sub.get_publisher_count() for k, sub in self._subs.items()})
        return values

    def _on_blocks(self, which: str, msg: Any, info: Any) -> None:
        """The block that triggered the callback and every block already queued on both block inputs."""
        items = [(which, msg, _received(info))]
        items += [("force", m, _received(i)) for m, i in take_queued(self._subs["force"])]
        items += [("response", m, _received(i)) for m, i in take_queued(self._subs["response"])]
        self._emit(self.pipeline.blocks(items))

    def _emit(self, outputs: list[Output]) -> None:
        """Publish what the pipeline returned, in order; run the harvest timer while force batches are in flight."""
        for item in outputs:
            if isinstance(item, Event):
                self._snapshot = item.values
                try:
                    self.diag.event(_LEVEL[item.level], item.text)
                finally:
                    self._snapshot = None
            elif isinstance(item, Summary):
                self.diag.publish([diagnostic_status(s) for s in item.statuses], self._pub_summary)
                if item.final:
                    trace("final published")
            elif isinstance(item, Running):
                self._pub_bounds.publish(encode_block([item.time], item.values, item.names))
                if self._pub_env is not None and item.envelope is not None:
                    self._pub_env.publish(encode_envelope(*item.envelope))
            elif isinstance(item, Log):  # (one call site per severity: rclpy's logger contexts are per call site)
                if item.level == "info":
                    self.get_logger().info(item.text)
                else:
                    self.get_logger().warning(item.text)
            elif isinstance(item, Diagnostics):
                self._publish_diagnostics(item)
        if self.pipeline.in_flight and self._harvest_timer.is_canceled():
            self._harvest_timer.reset()

    def _harvest_tick(self) -> None:
        self._emit(self.pipeline.tick())
        if not self.pipeline.in_flight:
            self._harvest_timer.cancel()

    def _publish_diagnostics(self, item: Diagnostics) -> None:
        if item.level is None:  # the periodic status: the worst event since the previous one
            level, message = self.diag.periodic()
        else:
            level, message = _LEVEL[item.level], item.message
        self._snapshot = item.values
        try:
            head = self.diag.status(level, message)
        finally:
            self._snapshot = None
        self.diag.publish([head, *(diagnostic_status(s) for s in item.statuses)])


def main(args: list[str] | None = None) -> int:
    """Console entry point ``bounds`` (``ros2 run gmss_ros bounds --ros-args --params-file ...``); ``--help``."""
    return launch("bounds", args)


def run(argv: list[str], shutdown: ShutdownRequest | None = None) -> int:
    """Run the bounds process on the command line ``argv`` (after :func:`gmss_ros.nodes.launch.launch`)."""
    return run_managed(BoundsNode, "bounds", argv, shutdown)


if __name__ == "__main__":
    raise SystemExit(main())
