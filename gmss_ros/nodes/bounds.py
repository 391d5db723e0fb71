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
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from gmss_ros.io.blocks import encode_block
from gmss_ros.nodes import topics
from gmss_ros.nodes._common import declare_parameters, run_node, take_queued, trace, with_message_info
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


class BoundsNode(Node):
    """The ``bounds`` node (module docstring).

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
        config = BoundsConfig.from_parameters(prm)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        dirs = ([Path(prm["model_dir"])] if prm["model_dir"] else []) + params_file_dirs(args)
        self.spacecraft, self.launch_vehicle = load_models(prm["spacecraft"], prm["launch_vehicle"], dirs)
        self.pipeline = BoundsPipeline(self.spacecraft, self.launch_vehicle, config, name=self.get_name(),
                                       publisher_count=self._publisher_count, received_clock=time.time_ns)
        self._snapshot: dict | None = None  # the inputs' key-values of the event being published
        # finished worker batches are counted at the next callback or by this timer, running only while batches
        # are in flight (rclpy 7.1's EventsExecutor has no guard conditions)
        self._harvest_timer = self.create_timer(HARVEST_PERIOD, self._harvest_tick)
        self._harvest_timer.cancel()

        sc, q = self.spacecraft, topics.qos
        self._pub_summary = self.create_publisher(DiagnosticArray, topics.SUMMARY, q(topics.SUMMARY))
        self.diag = Reporter(self, f"{self.get_name()}: inputs", sc.name, self._values)
        self._pub_bounds = self.create_publisher(Float64MultiArray, topics.BOUNDS, q(topics.BOUNDS))
        self._pub_env = None
        if self.pipeline.publishes_envelope:
            self._pub_env = self.create_publisher(Float64MultiArray, topics.ENVELOPE, q(topics.ENVELOPE))
        block = q(topics.MODAL_FORCE)
        self._subs = {
            "force": self.create_subscription(Float64MultiArray, topics.MODAL_FORCE,
                                              with_message_info(lambda m, i: self._on_blocks("force", m, i)),
                                              block, raw=True),
            "response": self.create_subscription(Float64MultiArray, topics.ACCELERATION,
                                                 with_message_info(lambda m, i: self._on_blocks("response", m, i)),
                                                 block, raw=True),
            "status": self.create_subscription(String, topics.STATUS,
                                               lambda m: self._emit(self.pipeline.player_status(m.data)),
                                               q(topics.STATUS)),
        }
        self._load_subs = {qty: self.create_subscription(
            Float64MultiArray, LOAD_TOPICS[qty],
            with_message_info(lambda m, i, qty=qty: self._emit(self.pipeline.load(qty, m))), block, raw=True)
            for qty in self.pipeline.loads}
        self.create_subscription(String, topics.EVENT_INFO, lambda m: self._emit(self.pipeline.event_info(m.data)),
                                 q(topics.EVENT_INFO))
        self.diag.start(1.0 / prm["publish_rate"], lambda: self._emit(self.pipeline.periodic()))
        o = config.options
        self.get_logger().info(
            f"GMSS bounds of {sc.name} on {self.launch_vehicle.name}: {len(self.pipeline.summary_dofs())} summary "
            f"DOFs, tunings {list(o.tunings)}, {o.method}/{o.weights}/{o.interface}/{o.payload}, design bound "
            f"{o.bound_rule}"
        )

    def destroy_node(self) -> None:
        """Stop the force worker (pending batches are dropped), then destroy the node."""
        self.pipeline.close()
        super().destroy_node()

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Run-time changes of ``design_limit_g``, ``final_timeout``, ``stall_timeout`` and ``lag_limit`` (the
        others are read-only)."""
        changes = {p.name: float(p.value) for p in params
                   if p.name in ("design_limit_g", "final_timeout", "stall_timeout", "lag_limit")}
        if changes and hasattr(self, "pipeline"):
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
    return run_node(lambda ctx: BoundsNode(context=ctx, args=argv), name="bounds", args=argv, shutdown=shutdown)


if __name__ == "__main__":
    raise SystemExit(main())
