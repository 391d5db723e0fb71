"""Table-1-style comparison: coupled transient peaks beside GMSS bounds (the paper's Table 1).

For chosen spacecraft output DOFs the maximum absolute acceleration of the exact
coupled transient (Eq. 12, all modes, Eq. 30) is set beside the GMSS bound
(Eqs. 24-31/32, envelope over the tunings), both in g, with their ratio.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .bounds import G0, GMSSBounds
from .coupling import couple
from .launch_vehicle import LaunchVehicle
from .spacecraft import Spacecraft

_LABEL = re.compile(r"^n(?P<node>\d+)_d(?P<dof>\d+)$")


def parse_label(label: str) -> tuple[int | None, int | None]:
    """``"n1_d2"`` -> (1, 2); other labels -> (None, None)."""
    m = _LABEL.match(label)
    return (int(m["node"]), int(m["dof"])) if m else (None, None)


@dataclass
class Table1:
    """Rows of the comparison and the data they came from.

    Attributes
    ----------
    rows : list of dict
        One per output DOF: ``node``, ``dof``, ``label``, ``transient_g``, ``bound_g``
        (design bound: envelope over tunings of ``bound_rule``), ``ratio``
        (bound/transient), ``eq31_g``, ``eq32_g``.
    bounds : GMSSBounds
    transient_peak : (n_out,) ndarray
        m/s², all output DOFs.
    """

    rows: list
    bounds: GMSSBounds
    transient_peak: np.ndarray
    bound_rule: str = "eq31"
    meta: dict = field(default_factory=dict)

    def to_data(self) -> list:
        """JSON-serialisable list of row dicts."""
        return [dict(r) for r in self.rows]

    def to_json(self, **kw) -> str:
        """The rows as JSON."""
        return json.dumps(self.to_data(), **kw)

    def format(self, title: str = "Comparison of the transient and generalized shock spectra (acceleration in g's)") -> str:
        """Printed like the paper's Table 1, plus the ratio and both bound equations."""
        lines = [title, f"{'Node':>4s} {'DOF':>4s} {'Transient':>10s} {'Shock spectra':>14s} {'Ratio':>6s}"
                 f" {'Eq.31':>7s} {'Eq.32':>7s}"]
        last = None
        for r in self.rows:
            node = "" if r["node"] == last else (str(r["node"]) if r["node"] is not None else r["label"])
            last = r["node"]
            lines.append(f"{node:>4s} {r['dof'] if r['dof'] is not None else '':>4} {r['transient_g']:10.2f} "
                         f"{r['bound_g']:14.2f} {r['ratio']:6.2f} {r['eq31_g']:7.2f} {r['eq32_g']:7.2f}")
        return "\n".join(lines)


def build_table(labels: Sequence[str], dofs: np.ndarray, transient_peak: np.ndarray, bounds: GMSSBounds,
                bound_rule: str = "eq31") -> list:
    """Rows for the output DOF indices ``dofs`` (the shared row builder of offline and node use)."""
    e31 = bounds.A_eq31.max(axis=0)
    e32 = bounds.A_eq32.max(axis=0)
    if bound_rule == "eq31":
        design = e31
    elif bound_rule == "eq32":
        design = e32
    elif bound_rule == "max":
        design = np.maximum(e31, e32)
    elif bound_rule == "min":
        design = np.minimum(e31, e32)
    else:
        raise ValueError(f"bound_rule: must be 'eq31', 'eq32', 'max' or 'min', got {bound_rule!r}")
    rows = []
    for k in dofs:
        node, dof = parse_label(labels[k])
        tr = float(transient_peak[k]) / G0
        bd = float(design[k]) / G0
        rows.append({
            "node": node, "dof": dof, "label": labels[k], "transient_g": tr, "bound_g": bd,
            "ratio": bd / tr if tr > 0 else float("inf"),
            "eq31_g": float(e31[k]) / G0, "eq32_g": float(e32[k]) / G0,
        })
    return rows


def select_dofs(sc: Spacecraft, dofs: Any = None) -> np.ndarray:
    """Output DOF indices from labels or indices; default: every ``n<node>_d<1..3>`` label."""
    if dofs is None:
        sel = [k for k, lab in enumerate(sc.labels) if parse_label(lab)[1] in (1, 2, 3)]
        if not sel:
            sel = list(range(sc.n_out))
        return np.asarray(sel, dtype=np.intp)
    out = []
    for d in dofs:
        if isinstance(d, str):
            out.append(sc.output_index(d))
        else:
            k = int(d)
            if not 0 <= k < sc.n_out:
                raise ValueError(f"dofs: index {k} out of range 0..{sc.n_out - 1}")
            out.append(k)
    return np.asarray(out, dtype=np.intp)


def table1(sc: Spacecraft, lv: LaunchVehicle, modal_force: Any, dt: float, *, dofs: Any = None,
           tunings: Sequence[float] = (0.0, 0.05, -0.05), method: str = "eq22", weights: str = "calibrated",
           interface: str = "lv_alone", payload: str = "unloaded", bound_rule: str = "eq31",
           transient_peak: np.ndarray | None = None, coupling_tol: float = 1e-7) -> Table1:
    """Coupled transient peaks vs GMSS bounds at chosen SC DOFs (the paper's Table 1).

    Parameters
    ----------
    sc, lv : Spacecraft, LaunchVehicle
    modal_force : (N, L) array_like
        LV modal forces F_ℓ(t), N, every ``dt`` s.
    dofs : sequence of str or int, optional
        Output DOFs (labels like ``"n1_d1"`` or indices); default every node/DOF 1-3.
    tunings, method, weights, interface
        See :func:`gmss_ros.dynamics.bounds.gmss_bounds`.
    payload : {"unloaded", "interface_mass"}
        LV-alone analysis (see :func:`gmss_ros.dynamics.lv_alone.lv_alone_response`).
    bound_rule : {"eq31", "eq32", "max", "min"}
        Which acceleration bound is the design ("shock spectra") column.
    transient_peak : (n_out,) array_like, optional
        Precomputed coupled transient peaks (m/s² per output DOF).
    coupling_tol : float
        Pairs uncoupled through the interface (see
        :class:`gmss_ros.dynamics.bounds.LVAloneStatistics`).

    Notes
    -----
    Runs the same :class:`gmss_ros.dynamics.monitor.GMSSMonitor` as the bounds node,
    fed the whole record at once.
    """
    from .monitor import GMSSMonitor

    F = np.asarray(modal_force, dtype=float)
    mon = GMSSMonitor(sc, lv, dt, tunings=tunings, method=method, weights=weights, interface=interface,
                      payload=payload, dofs=dofs, bound_rule=bound_rule, coupling_tol=coupling_tol)
    mon.update_force(F)
    if transient_peak is None:
        res = couple(lv, sc).transient(F, dt)
        mon.update_response(res.sc_acceleration(0))
    else:
        mon.update_response(np.asarray(transient_peak, dtype=float)[None, :])
    return mon.table()
