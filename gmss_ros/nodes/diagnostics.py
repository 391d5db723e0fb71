"""``/diagnostics`` reporting of the coupling and bounds nodes, in the diagnostic_updater style.

A :class:`Reporter` owns a node's ``/diagnostics`` publisher and one named status:

* :meth:`Reporter.event` -- a stream event (bad block, gap, restart, ...): logged and
  published at once, and remembered (``summary``/``mergeSummary`` of diagnostic_updater:
  the worst level since the last periodic status, with the latest event's text);
* :meth:`Reporter.periodic` -- the level and message of the periodic status (the worst
  event since the previous one, or ``ok``), then forgotten;
* :meth:`Reporter.start` -- the periodic updater (a timer calling the node's update).

Levels are ``DiagnosticStatus.OK/WARN/ERROR`` (1-byte ``bytes``, ordered like the levels).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from gmss_ros.nodes.topics import DIAGNOSTICS, DIAGNOSTICS_DEPTH

__all__ = ["OK", "WARN", "ERROR", "PERIODIC_TEXT", "key_values", "level_byte", "merge", "Reporter"]

OK: bytes = DiagnosticStatus.OK
WARN: bytes = DiagnosticStatus.WARN
ERROR: bytes = DiagnosticStatus.ERROR

#: Message of the periodic status by its level (the worst event since the previous one).
PERIODIC_TEXT = {
    OK: "ok",
    WARN: "stream discontinuity since the last report",
    ERROR: "blocks rejected since the last report",
}


def level_byte(level: int | bytes) -> bytes:
    """``DiagnosticStatus.level`` value (a 1-byte ``bytes``) of an int (or already bytes) level."""
    return level if isinstance(level, (bytes, bytearray)) else bytes([int(level)])


def key_values(**items: Any) -> list[KeyValue]:
    """``KeyValue`` list; floats are written with ``repr`` (exact round trip), ``None`` as ``""``."""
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


def merge(level: bytes, message: str, other_level: bytes, other_message: str) -> tuple[bytes, str]:
    """diagnostic_updater's ``mergeSummary``: the worse level; the messages joined (the worse one's alone when
    the better is OK)."""
    if other_level > level:
        level, message, other_level, other_message = other_level, other_message, level, message
    if other_level == level and other_message and other_message != message:
        return level, f"{message}; {other_message}" if message else other_message
    return level, message


class Reporter:
    """One node's ``/diagnostics`` status (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
    name : str
        Status name (e.g. ``"coupling: /lv/modal_force"``).
    hardware_id : str
    values : callable
        ``values() -> dict`` of the status key-values (:func:`key_values`); may read
        :attr:`last_event`.
    """

    def __init__(self, node, name: str, hardware_id: str, values: Callable[[], dict[str, Any]]) -> None:
        self.node = node
        self.name = name
        self.hardware_id = hardware_id
        self.values = values
        self.worst: bytes = OK
        self.last_event = ""
        self.publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS, DIAGNOSTICS_DEPTH)

    def status(self, level: bytes, message: str) -> DiagnosticStatus:
        """The node's status at ``level`` with ``message`` and the current key-values."""
        return DiagnosticStatus(level=level_byte(level), name=self.name, message=message,
                                hardware_id=self.hardware_id, values=key_values(**self.values()))

    def publish(self, statuses: Sequence[DiagnosticStatus], publisher=None) -> DiagnosticArray:
        """Publish ``statuses`` as one ``DiagnosticArray`` on ``/diagnostics`` (or on ``publisher``)."""
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        arr.status = list(statuses)
        (publisher or self.publisher).publish(arr)
        return arr

    def event(self, level: bytes, message: str) -> None:
        """A stream event: logged, published now, remembered for the next periodic status."""
        self.worst = max(self.worst, level_byte(level))
        self.last_event = message
        if level_byte(level) == ERROR:  # one call site per severity (rclpy logger contexts are per call site)
            self.node.get_logger().error(message)
        elif level_byte(level) == OK:  # (e.g. the bounds node caught up)
            self.node.get_logger().info(message)
        else:
            self.node.get_logger().warning(message)
        self.publish([self.status(level, message)])

    def periodic(self) -> tuple[bytes, str]:
        """Level and message of the periodic status: the worst event since the last one (its latest text), or
        ``ok``; the level is reset."""
        level, self.worst = self.worst, OK
        return level, self.last_event if level > OK else PERIODIC_TEXT[OK]

    def start(self, period: float, update: Callable[[], None]):
        """The periodic updater: call ``update()`` every ``period`` s (a node timer); return the timer."""
        return self.node.create_timer(period, update)
