"""The bounds node's result messages (ROS message types, no node): ``/gmss/envelope`` and ``/gmss/summary``.

``/gmss/envelope`` (``std_msgs/Float64MultiArray``): ``layout.dim[0]`` ``label="frequency"``,
``size=F``, ``stride=F*(C+1)``; ``layout.dim[1]`` ``label="frequency_hz,<label_1>,...,<label_C>"``,
``size=stride=C+1``; ``data`` row-major (F, C+1): column 0 the oscillator natural frequency (Hz),
columns 1..C the SRS (m/s^2).  ``/gmss/summary`` (``diagnostic_msgs/DiagnosticArray``): one status
per summary DOF, read back by :func:`summary_rows`; after them one status per interface DOF and
per member (issue 16, :func:`load_statuses`): ``name = "bounds: <quantity> <label>"``, key-values
``quantity`` (``interface_force``, ``member_load``), ``label``, ``unit`` (N, N m), ``transient``,
``bound``, ``ratio``, ``eq33``, ``eq34``, ``tuning``, ``t_peak`` (:class:`~gmss_ros.dynamics.monitor.LoadRow`),
``state``, ``reason``, ``load_samples``, ``response_samples``, ``notes``; same levels and states as
the acceleration rows (no design limit).  Re-exported by :mod:`gmss_ros.nodes.bounds`.
"""
from __future__ import annotations

import array
from collections.abc import Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Float64MultiArray, MultiArrayDimension


__all__ = ["encode_envelope", "decode_envelope", "summary_rows", "load_statuses", "validation_status", "validation_note"]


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




def validation_status(sc: Any, payload: str, bound_rule: str) -> dict:
    """``{quantity: {label: status}}`` of a spacecraft's outputs from the shipped validation summary.

    Accelerations are looked up under their design rule ``bound_rule`` (every rule was validated), loads under
    the load tables' matching column (Eq. 34 for ``eq31``, Eq. 33 for ``eq32``, the max / min of the two forms;
    :data:`gmss_ros.dynamics.validation_status.LOAD_RULE`, :func:`gmss_ros.dynamics.monitor.design_bound`).  Angular
    output DOFs (``_d4``-``_d6``) were not validated: estimates.
    """
    from gmss_ros.dynamics.validation_status import LOAD_RULE, spacecraft_status

    rotational = [str(lab).endswith(("_d4", "_d5", "_d6")) for lab in sc.labels]
    load_rule = LOAD_RULE[bound_rule]
    st = spacecraft_status(sc, payload=payload, rules={"acceleration": bound_rule, "interface_force": load_rule,
                                                       "member_load": load_rule}, rotational=rotational)
    return {"acceleration": dict(zip(sc.labels, st["acceleration"])),
            "interface_force": dict(zip(sc.interface_labels, st.get("interface_force", []))),
            "member_load": dict(zip(sc.member_labels, st.get("member_load", [])))}


def validation_note(status: str) -> str:
    """Suffix of a summary status message: empty for a validated bound (see :func:`validation_status`)."""
    from gmss_ros.dynamics.validation_status import STATUS_BOUND

    return "" if status == STATUS_BOUND else f" ({status})"


def load_statuses(node_name: str, hardware_id: str, tables: dict, state: str, reason: str, load_samples: dict,
                  response_samples: int, notes: str, validation: dict | None = None) -> list:
    """The load statuses of ``/gmss/summary`` (module docstring), one per row of each load table.

    Parameters
    ----------
    tables : dict
        quantity -> :class:`~gmss_ros.dynamics.monitor.Table1` of that load.
    state, reason : str
        The event's state and reason (as the acceleration rows).
    load_samples : dict
        quantity -> samples of its stream in the monitor.
    response_samples : int
        ``/sc/acceleration`` samples in the monitor.
    """
    from diagnostic_msgs.msg import DiagnosticStatus

    from gmss_ros.dynamics.validation_status import STATUS_ESTIMATE
    from gmss_ros.nodes.bounds_state import load_state, row_verdict
    from gmss_ros.nodes.diagnostics import ERROR, OK, WARN, key_values

    levels = {"ok": OK, "warn": WARN, "error": ERROR}
    out = []
    for q, tbl in tables.items():
        n = int(load_samples.get(q, 0))
        st, why = load_state(state, reason, q, n, response_samples)
        for r in tbl.rows:
            level, text = row_verdict(float(r["transient"]), float(r["bound"]), float(r["ratio"]), st, why, 0.0,
                                      r["unit"])
            checked = (validation or {}).get(q, {}).get(r["label"], STATUS_ESTIMATE)
            values = key_values(**dict(r), state=st, reason=why, load_samples=n,
                                response_samples=int(response_samples), notes=notes, validation=checked)
            out.append(DiagnosticStatus(level=levels[level], name=f"{node_name}: {q} {r['label']}",
                                        message=f"{text} [{st}]" + validation_note(checked), hardware_id=hardware_id,
                                        values=values))
    return out
