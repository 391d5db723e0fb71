"""The statuses of ``/gmss/summary`` as plain data (ROS-free): one per Table-1 row, then one per load row.

A :class:`Status` is what a ``diagnostic_msgs/DiagnosticStatus`` carries (level ``"ok"``/``"warn"``/``"error"``,
name, message, hardware id, key-values in order); :func:`gmss_ros.nodes.messages.diagnostic_status` converts it
(floats written with ``repr``: exact).  The level and text of a row are :func:`~gmss_ros.nodes.bounds_state.row_verdict`'s,
the state of a load row :func:`~gmss_ros.nodes.bounds_state.load_state`'s, and an output the validation campaign did
not find bounded is marked as an estimate (:func:`validation_status`).  Key-values: docs/nodes.md, "bounds".
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from gmss_ros.nodes.bounds_state import Level, load_state, row_verdict

__all__ = ["Status", "acceleration_statuses", "calibration_values", "load_statuses", "validation_status",
           "validation_note"]


@dataclass(frozen=True)
class Status:
    """One status of a ``DiagnosticArray``: ``level`` ``"ok"``/``"warn"``/``"error"``, ``values`` in order."""

    level: Level
    name: str
    message: str
    hardware_id: str
    values: dict[str, Any] = field(default_factory=dict)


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


def calibration_values(row: Mapping[str, Any], value_key: str) -> dict:
    """The calibrated design value of a row, as summary key-values after the former ones: ``value_key``
    (``calibrated_g`` / ``calibrated``: factor x bound, None without a calibrated value), ``factor``,
    ``output_class``, ``coverage``, ``basis`` (which factor and why); empty without a coverage."""
    if row.get("coverage") is None:
        return {}
    v, f = row.get(value_key), row.get("factor")
    return {value_key: None if v is None else float(v), "factor": None if f is None else float(f),
            "output_class": row.get("output_class"), "coverage": float(row["coverage"]), "basis": row.get("basis")}


def validation_note(status: str) -> str:
    """Suffix of a summary status message: empty for a validated bound (see :func:`validation_status`)."""
    from gmss_ros.dynamics.validation_status import STATUS_BOUND

    return "" if status == STATUS_BOUND else f" ({status})"


def acceleration_statuses(node_name: str, hardware_id: str, rows: Iterable[Mapping[str, Any]], state: str,
                          reason: str, limit_g: float, force_samples: int, response_samples: int, notes: str,
                          validation: Mapping[str, str]) -> list[Status]:
    """The Table-1 statuses of ``/gmss/summary``, one per row (:class:`~gmss_ros.dynamics.monitor.Row`, g).

    Parameters
    ----------
    node_name, hardware_id : str
        Status name prefix (``"<node>: <label>"``) and hardware id (the spacecraft's name).
    state, reason : str
        The event's state and why the results are not the event's ('' when they may be).
    limit_g : float
        ``design_limit_g`` (0: none).
    validation : mapping
        label -> validation status (:func:`validation_status` ``["acceleration"]``).
    """
    from gmss_ros.dynamics.validation_status import STATUS_ESTIMATE

    out = []
    for r in rows:
        tr, bd = r["transient_g"], r["bound_g"]
        cal = calibration_values(r, "calibrated_g")
        level, text = row_verdict(tr, bd, r["ratio"], state, reason, limit_g, calibrated=cal.get("calibrated_g"),
                                  coverage=cal.get("coverage"))
        checked = validation.get(r["label"], STATUS_ESTIMATE)
        values = dict(
            node=r["node"], dof=r["dof"], label=r["label"], transient_g=float(tr), bound_g=float(bd),
            ratio=float(r["ratio"]), eq31_g=float(r["eq31_g"]), eq32_g=float(r["eq32_g"]),
            design_limit_g=float(limit_g), state=state, reason=reason, force_samples=force_samples,
            response_samples=response_samples, notes=notes, validation=checked, **cal)
        out.append(Status(level, f"{node_name}: {r['label']}", f"{text} [{state}]" + validation_note(checked),
                          hardware_id, values))
    return out


def load_statuses(node_name: str, hardware_id: str, tables: Mapping[str, Any], state: str, reason: str,
                  load_samples: Mapping[str, int], response_samples: int, notes: str,
                  validation: Mapping[str, Mapping[str, str]] | None = None) -> list[Status]:
    """The load statuses of ``/gmss/summary``, one per row of each load table.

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
    from gmss_ros.dynamics.validation_status import STATUS_ESTIMATE

    out = []
    for q, tbl in tables.items():
        n = int(load_samples.get(q, 0))
        st, why = load_state(state, reason, q, n, response_samples)
        for r in tbl.rows:
            cal = calibration_values(r, "calibrated")
            level, text = row_verdict(float(r["transient"]), float(r["bound"]), float(r["ratio"]), st, why, 0.0,
                                      r["unit"], calibrated=cal.get("calibrated"), coverage=cal.get("coverage"))
            checked = (validation or {}).get(q, {}).get(r["label"], STATUS_ESTIMATE)
            raw = {k: v for k, v in dict(r).items() if k not in cal}
            values = dict(**raw, state=st, reason=why, load_samples=n, response_samples=int(response_samples),
                          notes=notes, validation=checked, **cal)
            out.append(Status(level, f"{node_name}: {q} {r['label']}", f"{text} [{st}]" + validation_note(checked),
                              hardware_id, values))
    return out
