"""Every topic of the gmss_ros pipeline with its message type, unit and QoS, in one place.

The names are plain strings (importing this module needs neither rclpy nor numpy, so the
report, the bench and the demo can use it); the QoS profiles are built on demand.  The channels
that only ``gmss export`` / ``gmss live`` write (not ROS topics) are named here too
(:data:`EXPORT_CHANNELS`).

QoS kinds
---------
``block``
    RELIABLE + VOLATILE + KEEP_ALL, both ends (:func:`block_qos`).  Block topics carry
    every sample exactly once: the publisher never overwrites an unacknowledged block and
    keeps a bounded number in flight (:class:`gmss_ros.nodes._common.AckWindow`), so a slow
    subscriber throttles the producer instead of losing data; the subscription never
    overwrites a block its callback has not taken yet (DDS acknowledges *receipt*, not
    processing).
``latched``
    RELIABLE + TRANSIENT_LOCAL + KEEP_LAST(1) (:func:`latched_qos`): a late subscriber gets
    the last value (status, metadata, results).
``reliable``
    RELIABLE + VOLATILE + KEEP_LAST(:data:`DIAGNOSTICS_DEPTH`) (``/diagnostics``): event
    bursts are not overwritten.
``clock``
    RELIABLE + VOLATILE + KEEP_LAST(1) (:func:`clock_qos`, ``/clock``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

__all__ = [
    "MODAL_FORCE", "FORCE", "EVENT_INFO", "STATUS", "CLOCK", "RESUME",
    "ACCELERATION", "INTERFACE_FORCE", "MEMBER_LOAD",
    "SUMMARY", "BOUNDS", "ENVELOPE", "DIAGNOSTICS", "TRANSITION_FAILURE", "DIAGNOSTICS_DEPTH", "BOUNDS_FINAL", "TABLE1",
    "Topic", "TOPICS", "EXPORT_CHANNELS", "UNITS", "qos", "block_qos", "latched_qos", "clock_qos",
]

# player
MODAL_FORCE = "/lv/modal_force"
FORCE = "/lv/force"
EVENT_INFO = "/lv/event_info"
STATUS = "/player/status"
CLOCK = "/clock"
RESUME = "/player/resume"  # std_srvs/srv/Trigger service
# coupling
ACCELERATION = "/sc/acceleration"
INTERFACE_FORCE = "/sc/interface_force"
MEMBER_LOAD = "/sc/member_load"
# bounds
SUMMARY = "/gmss/summary"
BOUNDS = "/gmss/bounds"
ENVELOPE = "/gmss/envelope"
# coupling and bounds
DIAGNOSTICS = "/diagnostics"
TRANSITION_FAILURE = "~/transition_failure"  # relative to the node: the reason of a failed lifecycle transition
# written by gmss export / gmss live only (Foxglove channels, not ROS topics)
BOUNDS_FINAL = "/gmss/bounds_final"
TABLE1 = "/gmss/table1"
#: History depth of the /diagnostics publishers (RELIABLE, VOLATILE): event bursts are not overwritten.
DIAGNOSTICS_DEPTH = 100

QoSKind = Literal["block", "latched", "reliable", "clock"]


@dataclass(frozen=True)
class Topic:
    """One topic: name, ROS message type (``pkg/msg/Name``), QoS kind (module docstring), publisher, unit of its
    values (``""``: none, e.g. JSON)."""

    name: str
    msgtype: str
    kind: QoSKind
    publisher: str
    unit: str = ""


_BLOCK = "std_msgs/msg/Float64MultiArray"
_DIAG = "diagnostic_msgs/msg/DiagnosticArray"
_STRING = "std_msgs/msg/String"

#: Every topic of the pipeline, by name.
TOPICS: dict[str, Topic] = {t.name: t for t in (
    Topic(MODAL_FORCE, _BLOCK, "block", "player", "N (modal)"),
    Topic(FORCE, _BLOCK, "block", "player", "N"),
    Topic(EVENT_INFO, _STRING, "latched", "player"),
    Topic(STATUS, _STRING, "latched", "player"),
    Topic(CLOCK, "rosgraph_msgs/msg/Clock", "clock", "player"),
    Topic(ACCELERATION, _BLOCK, "block", "coupling", "m/s^2"),
    Topic(INTERFACE_FORCE, _BLOCK, "block", "coupling", "N"),
    Topic(MEMBER_LOAD, _BLOCK, "block", "coupling", "N or N m (per member)"),
    Topic(SUMMARY, _DIAG, "latched", "bounds"),  # (units per row: the key "unit", g for Table 1)
    Topic(BOUNDS, _BLOCK, "latched", "bounds", "m/s^2"),
    Topic(ENVELOPE, _BLOCK, "latched", "bounds", "m/s^2 (frequency_hz in Hz)"),
    Topic(DIAGNOSTICS, _DIAG, "reliable", "coupling, bounds"),
    Topic(TRANSITION_FAILURE, _STRING, "latched", "coupling, bounds"),
)}

#: The channels only ``gmss export`` / ``gmss live`` write (the final bounds, Table 1), with their units.
EXPORT_CHANNELS: dict[str, str] = {BOUNDS_FINAL: "m/s^2", TABLE1: "g"}

#: Unit of every topic and export channel that carries numbers.
UNITS: dict[str, str] = {**{t.name: t.unit for t in TOPICS.values() if t.unit}, **EXPORT_CHANNELS}


def block_qos() -> Any:
    """RELIABLE, VOLATILE, KEEP_ALL: publish and subscribe to sample blocks without ever losing one."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=0, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def latched_qos(depth: int = 1) -> Any:
    """RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(depth): late subscribers get the last ``depth`` messages."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def clock_qos() -> Any:
    """RELIABLE, VOLATILE, KEEP_LAST(1) for ``/clock`` (matches reliable and best-effort time sources)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def qos(topic_or_kind: str) -> Any:
    """The QoS profile of a topic of :data:`TOPICS` (by name) or of a QoS kind."""
    kind = TOPICS[topic_or_kind].kind if topic_or_kind in TOPICS else topic_or_kind
    if kind == "block":
        return block_qos()
    if kind == "latched":
        return latched_qos()
    if kind == "clock":
        return clock_qos()
    if kind == "reliable":
        return DIAGNOSTICS_DEPTH
    raise ValueError(f"qos: {topic_or_kind!r} is neither a topic of gmss_ros.nodes.topics.TOPICS nor a QoS kind")
