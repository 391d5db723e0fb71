"""What the validation campaign found, as the bounds node and campaigns read it at run time.

Is the GMSS "estimate of the bounds" a bound?  ``bench/validate.py`` compares, output by output, the
GMSS bound (Eqs. 24-34, every ``payload`` option) with the exact coupled transient on seeded random
spacecraft / launch-vehicle pairs (the laboratory ``bench/validation/lab.py``, not installed) and ships
its per-class result as ``gmss_ros/data/gmss_validation.json``.  This module is the package's side of
that file: the output kinds and design rules it is keyed by (:data:`KINDS`, :data:`RULES`,
:data:`LOAD_RULE`), the class of every output of a user's spacecraft decided from the model
(:func:`output_classes`), and the status of a class (:func:`output_status`, :func:`spacecraft_status`):
:data:`STATUS_BOUND` when the bound held for at least 95 % of the validated values of the class, else
:data:`STATUS_ESTIMATE`.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gmss_ros._paths import package_data

if TYPE_CHECKING:
    from .spacecraft import Spacecraft

__all__ = ["KINDS", "RULES", "LOAD_RULE", "STATUS_BOUND", "STATUS_ESTIMATE", "SUMMARY_PATH", "output_status",
           "output_classes", "spacecraft_status"]

#: Output kinds and the design columns compared, enveloped over the tunings: every ``bound_rule`` the nodes offer
#: (accelerations Eq. 31, Eq. 32 and their max / min; loads Eq. 33, Eq. 34 and their max / min, as
#: :func:`gmss_ros.dynamics.monitor.design_bound` forms them).  The first rule of a kind is its default.
KINDS = ("acceleration", "interface_force", "member_load")
RULES = {"acceleration": ("eq31", "eq32", "max", "min"), "interface_force": ("eq33", "eq34", "max", "min"),
         "member_load": ("eq33", "eq34", "max", "min")}
#: The load rule that goes with an acceleration ``bound_rule`` in the load tables (modal acceleration Eq. 31 ->
#: Eq. 34, modal displacement Eq. 32 -> Eq. 33, max / min of the two forms).
LOAD_RULE = {"eq31": "eq34", "eq32": "eq33", "max": "max", "min": "min"}
STATUS_BOUND = "bound"
STATUS_ESTIMATE = "estimate, not bounded in validation"
#: The validation summary shipped with the package (written by ``bench/validate.py --ship``).
SUMMARY_PATH = package_data("gmss_validation.json")


def output_status(kind: str, output_class: str | None = None, *, payload: str = "unloaded", rule: str | None = None,
                  path: str | Path | None = None) -> str:
    """``"bound"`` or ``"estimate, not bounded in validation"`` for an output kind (and class).

    ROS-free; reads the validation summary (default: the one shipped in ``gmss_ros/data``).

    Parameters
    ----------
    kind : {"acceleration", "interface_force", "member_load"}
    output_class : str, optional
        ``"interior"``/``"interface"`` (accelerations), ``"interface_force"``,
        ``"interior"``/``"interface_adjacent"`` (member loads: members with an end on an
        interface node).  None: the worst class of the kind.
    payload : str
        The LV-alone option the bounds were computed with.
    rule : str, optional
        The design column (:data:`RULES`): ``"eq31"`` (accelerations, default), ``"eq32"``, ``"max"``,
        ``"min"``; ``"eq33"`` (loads, default), ``"eq34"``, ``"max"``, ``"min"``.

    Returns
    -------
    str
        A kind, class or payload that the validation did not cover is an estimate.
    """
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {KINDS}, got {kind!r}")
    p = SUMMARY_PATH if path is None else Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        return STATUS_ESTIMATE
    table = data.get("status", {})
    rule = rule or RULES[kind][0]
    classes = table.get(payload, {}).get(rule, {}).get(kind, {})
    if output_class is None:
        return STATUS_BOUND if classes and all(v["status"] == STATUS_BOUND for v in classes.values()) \
            else STATUS_ESTIMATE
    entry = classes.get(output_class)
    return entry["status"] if entry else STATUS_ESTIMATE


def output_classes(sc: Spacecraft, rotational: Any = None) -> dict:
    """Validation class of every output of a spacecraft: ``{kind: (n,) array of str}``.

    ``acceleration``: ``"interface"`` for an output DOF that is an interface DOF (its
    ``phi_ai`` row a unit vector, ``phi_as`` row zero), else ``"interior"``; outputs flagged
    in the (n_out,) bool mask ``rotational`` are ``"rotational"`` (angular accelerations were
    not validated, so they are estimates);
    ``member_load``: ``"interface_adjacent"`` for a member whose coefficients C_ba touch an
    interface output DOF, else ``"interior"`` (absent without ``member_coefficients``);
    ``interface_force``: one ``"interface_force"`` per interface DOF.
    """
    pa, ps = sc.phi_ai, sc.phi_as
    unit = (np.isclose(np.abs(pa).max(axis=1), 1.0) & (np.count_nonzero(np.abs(pa) > 1e-12, axis=1) == 1)
            & ~np.any(np.abs(ps) > 1e-12, axis=1))
    acc = np.where(unit, "interface", "interior").astype(object)
    if rotational is not None:
        acc[np.asarray(rotational, dtype=bool)] = "rotational"
    out = {"acceleration": acc,
           "interface_force": np.array(["interface_force"] * sc.n_interface, dtype=object)}
    if sc.member_coefficients is not None:
        touch = np.any(np.abs(sc.member_coefficients[:, unit]) > 0, axis=1)
        out["member_load"] = np.where(touch, "interface_adjacent", "interior").astype(object)
    return out


def spacecraft_status(sc: Spacecraft, *, payload: str = "unloaded", rules: dict | None = None,
                      rotational: Any = None, path: str | Path | None = None) -> dict:
    """``{kind: [status per output]}`` for a spacecraft's outputs (see :func:`output_status`, :func:`output_classes`).

    ``rules`` maps a load kind to its design rule (default ``{"interface_force": "eq33", "member_load": "eq33"}``);
    ``rotational`` flags angular output DOFs (e.g. labels ``n<k>_d4..6``).
    """
    rules = {**{k: RULES[k][0] for k in KINDS}, **(rules or {})}
    return {kind: [output_status(kind, str(c), payload=payload, rule=rules[kind], path=path) for c in classes]
            for kind, classes in output_classes(sc, rotational).items()}
