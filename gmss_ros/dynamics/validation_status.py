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


def translation_part(sc: Spacecraft) -> np.ndarray | None:
    """(n_out, 3) motion of each output DOF under unit rigid translations x, y, z of the interface, or None.

    ``phi_ai @ T_i`` with ``T_i`` (Ī, 3) the translation columns of the interface's rigid-body transformation
    (:func:`gmss_ros.dynamics.rigid.rigid_body_modes`; they need only the interface DOFs' component codes): a
    translational output of direction e moves by e (norm 1), an angular one not at all (norm 0), since the
    interface modes reproduce every rigid-body motion exactly (K Φ_R = 0, Eq. 2).  None when the model has no
    interface geometry (``interface_components``).
    """
    comps = sc.interface_components
    if comps is None:
        return None
    c = np.asarray(comps, dtype=int)
    t_i = np.zeros((c.size, 3))
    tr = c < 3
    t_i[np.flatnonzero(tr), c[tr]] = 1.0
    return sc.phi_ai @ t_i


def modal_gains(sc: Spacecraft, rows: np.ndarray | None = None) -> np.ndarray:
    """(n_rows, S) dimensionless modal gain of each fixed-interface mode on each output (Eq. 30 / 33).

    ``|row_as[:, s]| · ||m_si[s] T_i||``: the output's mode shape times the mode's participation in a rigid
    translation of the interface (``T_i`` of :func:`translation_part`), i.e. the response of the output per unit
    interface acceleration at the mode's resonance, divided by its dynamic amplification.  ``rows`` (n_rows,
    n_out) maps the output DOFs to other quantities first (member loads: C_ba; default the accelerations).
    Zero without interface geometry.
    """
    phi = sc.phi_as if rows is None else np.asarray(rows, dtype=float) @ sc.phi_as
    comps = sc.interface_components
    if comps is None:
        return np.zeros(phi.shape)
    c = np.asarray(comps, dtype=int)
    t_i = np.zeros((c.size, 3))
    tr = c < 3
    t_i[np.flatnonzero(tr), c[tr]] = 1.0
    part = np.linalg.norm(sc.m_is.T @ t_i, axis=1)  # (S,) kg^0.5
    return np.abs(phi) * part[None, :]


def low_mode_share(sc: Spacecraft, lv: Any, rows: np.ndarray | None = None) -> np.ndarray:
    """(n_rows,) share of each output's modal gain (:func:`modal_gains`) carried by the fixed-interface modes below
    the launch vehicle's first elastic frequency (a soft appendage, a slosh mass): 0..1."""
    g = modal_gains(sc, rows)
    lv_el = np.asarray(lv.omega)[~np.asarray(lv.rigid)]
    w1 = float(lv_el.min()) if lv_el.size else np.inf
    low = np.asarray(sc.omega_s) < w1
    tot = g.sum(axis=1)
    return np.divide(g[:, low].sum(axis=1), tot, out=np.zeros(g.shape[0]), where=tot > 0)


def interface_dofs_out(sc: Spacecraft) -> np.ndarray:
    """(n_out,) bool: the output DOFs that are interface DOFs (``phi_ai`` row a unit vector, ``phi_as`` row zero)."""
    pa, ps = sc.phi_ai, sc.phi_as
    return (np.isclose(np.abs(pa).max(axis=1), 1.0) & (np.count_nonzero(np.abs(pa) > 1e-12, axis=1) == 1)
            & ~np.any(np.abs(ps) > 1e-12, axis=1)) if pa.shape[1] else np.zeros(pa.shape[0], dtype=bool)


def interface_nodes_touched(sc: Spacecraft) -> np.ndarray | None:
    """(n_members,) number of distinct interface nodes (interface DOFs at one point) whose output DOFs a member's
    coefficients C_ba touch; None without member coefficients or interface geometry."""
    if sc.member_coefficients is None or sc.interface_coords is None:
        return None
    unit = interface_dofs_out(sc)
    cols = np.flatnonzero(unit)
    which = np.argmax(np.abs(sc.phi_ai[cols]), axis=1)  # interface DOF of each such output
    _, node = np.unique(np.round(np.asarray(sc.interface_coords, dtype=float)[which], 9), axis=0,
                        return_inverse=True)
    node = node.ravel()
    hit = np.abs(sc.member_coefficients[:, cols]) > 0
    return np.array([np.unique(node[h]).size for h in hit], dtype=int)


#: A rigid-body motion of the interface moves a translational output by 1 (m/m) and turns an angular one by 1
#: (rad/rad); within this tolerance an output is told to be one or the other from the model (round-off of the
#: interface modes, of a delivered output transformation in single precision).
RIGID_TOL = 1e-3


def output_kinds(sc: Spacecraft) -> np.ndarray | None:
    """(n_out,) ``"translation"`` / ``"rotation"`` / ``"other"`` of each output DOF, decided from the model; None
    without interface geometry.

    The interface modes reproduce every rigid-body motion exactly (K Φ_R = 0, Eq. 2), so ``phi_ai Φ_iA`` (Φ_iA the
    rigid-body transformation of the interface DOFs about their centroid, :func:`~gmss_ros.dynamics.rigid.rigid_body_modes`)
    is each output's motion under the six unit rigid motions: a translational output of direction e moves by e under
    the translations (norm 1), an angular output does not move under them and turns by its axis under the rotations
    (norms 0 and 1).  Anything else (a relative motion, a scaled output) is ``"other"``.
    """
    from .rigid import rigid_body_modes

    if sc.interface_coords is None or sc.interface_components is None:
        return None
    xyz = np.asarray(sc.interface_coords, dtype=float)
    phi = sc.phi_ai @ rigid_body_modes(xyz, np.asarray(sc.interface_components, dtype=int), xyz.mean(axis=0))
    t = np.linalg.norm(phi[:, :3], axis=1)
    rot = np.linalg.norm(phi[:, 3:], axis=1)
    out = np.full(sc.n_out, "other", dtype=object)
    out[np.abs(t - 1.0) <= RIGID_TOL] = "translation"
    out[(t <= RIGID_TOL) & (np.abs(rot - 1.0) <= RIGID_TOL)] = "rotation"
    return out


def output_classes(sc: Spacecraft, rotational: Any = None, *, lv: Any = None, strict: bool = True) -> dict:
    """Validation class of every output of a spacecraft, decided from the model: ``{kind: (n,) array of str}``.

    ``acceleration``: ``"rotational"`` for an angular output DOF (:func:`output_kinds`; angular accelerations were
    not validated), ``"interface"`` for a translational output DOF that is an interface DOF (its ``phi_ai`` row a
    unit vector, ``phi_as`` row zero), ``"interior"`` for the other translational ones; ``"unclassified"`` when the
    model cannot tell (no interface geometry, or an output that is neither a translation nor a rotation).  An
    explicit (n_out,) bool mask ``rotational`` overrides the model's answer for the outputs it flags.
    ``member_load`` (absent without ``member_coefficients``): ``"interior"`` for a member whose coefficients C_ba
    touch no interface output DOF; ``"interface_adjacent"`` for one that touches the interface DOFs of one interface
    node; ``"interface_spanning"`` for one that touches those of two or more (its load follows the relative motion
    of interface points, e.g. an adapter ring member, which the LV-alone analysis does not reproduce;
    :func:`interface_nodes_touched`); ``"unclassified"`` for a member touching interface DOFs of a model without
    interface geometry (its interface nodes cannot be told apart);
    ``interface_force``: one ``"interface_force"`` per interface DOF.
    ``lv`` is accepted for classes that would depend on the launch vehicle (none at present: docs/validation.md,
    "Output classes", says why the appendage DOFs are not a class of their own).
    ``strict`` False (the "estimate" marks of :func:`spacecraft_status`, as before calibrated values existed):
    the accelerations are ``"interface"`` / ``"interior"`` by their ``phi_ai`` / ``phi_as`` rows alone and
    ``"rotational"`` only where ``rotational`` flags them (by label), with or without interface geometry.
    """
    unit = interface_dofs_out(sc)
    acc = np.where(unit, "interface", "interior").astype(object)
    if strict:
        kinds = output_kinds(sc)
        if kinds is None:
            acc[:] = "unclassified"
        else:
            acc[kinds == "other"] = "unclassified"
            acc[kinds == "rotation"] = "rotational"
    if rotational is not None:
        acc[np.asarray(rotational, dtype=bool)] = "rotational"
    out = {"acceleration": acc,
           "interface_force": np.array(["interface_force"] * sc.n_interface, dtype=object)}
    if sc.member_coefficients is not None:
        touch = np.any(np.abs(sc.member_coefficients[:, unit]) > 0, axis=1)
        mem = np.where(touch, "interface_adjacent", "interior").astype(object)
        nodes = interface_nodes_touched(sc)
        if nodes is None:
            mem[touch] = "unclassified"
        else:
            mem[nodes >= 2] = "interface_spanning"
        out["member_load"] = mem
    return out


def spacecraft_status(sc: Spacecraft, *, payload: str = "unloaded", rules: dict | None = None,
                      rotational: Any = None, path: str | Path | None = None) -> dict:
    """``{kind: [status per output]}`` for a spacecraft's outputs (see :func:`output_status`, :func:`output_classes`).

    ``rules`` maps a load kind to its design rule (default ``{"interface_force": "eq33", "member_load": "eq33"}``);
    ``rotational`` flags angular output DOFs (e.g. labels ``n<k>_d4..6``).
    """
    rules = {**{k: RULES[k][0] for k in KINDS}, **(rules or {})}
    return {kind: [output_status(kind, str(c), payload=payload, rule=rules[kind], path=path) for c in classes]
            for kind, classes in output_classes(sc, rotational, strict=False).items()}
