"""The bounds node's result messages (ROS message types, no node): ``/gmss/envelope`` and ``/gmss/summary``.

``/gmss/envelope`` (``std_msgs/Float64MultiArray``): ``layout.dim[0]`` ``label="frequency"``,
``size=F``, ``stride=F*(C+1)``; ``layout.dim[1]`` ``label="frequency_hz,<label_1>,...,<label_C>"``,
``size=stride=C+1``; ``data`` row-major (F, C+1): column 0 the oscillator natural frequency (Hz),
columns 1..C the SRS (m/s^2).  ``/gmss/summary`` (``diagnostic_msgs/DiagnosticArray``): the statuses of
:mod:`gmss_ros.nodes.summary` (:func:`diagnostic_status`), read back by :func:`summary_rows`.
"""
from __future__ import annotations

import array
from collections.abc import Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from gmss_ros.nodes import summary
from gmss_ros.nodes.diagnostics import key_values
from gmss_ros.nodes.summary import Status, validation_note, validation_status
from gmss_ros.nodes.topics import ENVELOPE

__all__ = ["encode_envelope", "decode_envelope", "summary_rows", "diagnostic_status", "load_statuses",
           "validation_status", "validation_note"]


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
        raise ValueError(f"not a {ENVELOPE} message: layout.dim must be ['frequency', 'frequency_hz,<channels>']")
    names = dims[1].label.split(",")[1:]
    n, width = int(dims[0].size), int(dims[1].size)
    if width != len(names) + 1:
        raise ValueError(f"layout.dim[1].size is {width} but its label names {len(names) + 1} columns")
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size != n * width:
        raise ValueError(f"data has {data.size} elements, layout says {n} x {width}")
    mat = data.reshape(n, width)
    return mat[:, 0].copy(), mat[:, 1:].copy(), names


def summary_rows(msg: DiagnosticArray, quantity: str | None = "acceleration") -> list[dict[str, str]]:
    """Key-values of the statuses of a ``/gmss/summary`` message, as dicts of strings (plus ``level``,
    ``name`` and ``message``).

    ``quantity``: ``"acceleration"`` (default: the Table-1 rows, the statuses without a
    ``quantity`` key), ``"interface_force"`` or ``"member_load"`` (the load rows), None for all.
    """
    out = []
    for st in msg.status:
        row = {kv.key: kv.value for kv in st.values}
        q = row.get("quantity", "acceleration")
        if quantity is not None and q != quantity:
            continue
        row["level"] = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
        row["name"] = st.name
        row["message"] = st.message
        out.append(row)
    return out


_LEVEL = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN, "error": DiagnosticStatus.ERROR}


def diagnostic_status(status: Status) -> DiagnosticStatus:
    """The ``DiagnosticStatus`` of a :class:`gmss_ros.nodes.summary.Status` (floats written with ``repr``)."""
    return DiagnosticStatus(level=_LEVEL[status.level], name=status.name, message=status.message,
                            hardware_id=status.hardware_id, values=key_values(**status.values))


def load_statuses(*args: Any, **kwargs: Any) -> list[DiagnosticStatus]:
    """:func:`gmss_ros.nodes.summary.load_statuses` as ``DiagnosticStatus`` messages (same arguments)."""
    return [diagnostic_status(st) for st in summary.load_statuses(*args, **kwargs)]
