"""Calibrated design values: the factor on the GMSS bound for a stated coverage, per output class, chosen by
leave-one-family-out cross-validation over the validation campaign's model families.

The validation campaign (``bench/validate.py``, :mod:`bench.validation.lab`) measures, output by output, the
ratio r = bound / transient of the GMSS bound (Eqs. 31-34) to the exact coupled transient on seeded pairs of five
model families.  A *calibrated value* is c x bound; its *coverage* is the fraction of outputs with c r >= 1.  For a
target coverage p (:data:`TARGETS`) and an output class, this module chooses c by a stated rule and checks it out
of sample: the rule is applied to every family but one and the factor it gives is tested on the family left out.

The rule (docs/validation.md, "Calibrated design values"), with need(r, p) the smallest c whose coverage of the
ratios r is at least p (:func:`required_factor`) and tol = :data:`TOLERANCE` (2 points):

1. ``R1`` (pooled, every family within tol): on a training set of families T,
   ``R1(T) = max(need(r_T, p), max over f in T of need(r_f, p - tol))``: the factor that covers p of the pooled
   values, raised until every training family is within 2 points of p.
2. For each family f: the held-out coverage h_f = coverage of r_f at ``R1(all families but f)``.
3. If every h_f >= p - tol, the class's factor is ``R1(all families)``.  Otherwise the next rule of the ladder
   (:func:`ladder`) is checked the same way (its fold factors from the other families, its held-out coverage
   against p - tol): ``R2(T) = max over f in T of need(r_f, p)`` (every training family at p itself; R2 >= R1),
   then R1 and R2 at each higher coverage target (for p = 95 %: the 99 % rules).  The first rule whose every
   held-out coverage is >= p - tol gives the factor, applied to all families.
4. If none does, the class has **no calibrated value** at p: a factor found on the known families does not carry
   to a new family within 2 points.

A class with values in fewer than two families cannot be checked out of sample: no calibrated value.  The
grouping folds (the determinate pairs held out, the indeterminate ones held out) are reported beside the family
folds, with the same factor rule trained on the other group; they do not gate (a user's interface is always of a
type the training set holds; the grouping folds ask how far a factor carries to a type never seen).
"""
from __future__ import annotations

from typing import Callable, Mapping, Sequence

import numpy as np

from bench.validation.lab import BOUND_RTOL, FAMILIES
from gmss_ros.dynamics.options import COVERAGES, PAYLOADS
from gmss_ros.dynamics.validation_status import KINDS, LOAD_RULE, RULES

#: Coverage targets of the calibrated values (the ``coverage`` choices of ``BoundOptions``).
TARGETS = COVERAGES
#: The largest shortfall of a held-out family's coverage below the target that still counts as carried over.
TOLERANCE = 0.02
#: Version of the calibration file's layout (``gmss_ros/data/gmss_calibration.json``).
FORMAT_VERSION = 1
STATUS_CALIBRATED = "calibrated"
STATUS_NONE = "no calibrated value"
#: The grouping folds: held-out group -> pairs of that group (``determinate`` column of outputs.npz).
GROUPS = {"determinate": True, "indeterminate": False}


def required_factor(r: np.ndarray, target: float) -> float:
    """Smallest c with ``mean(c r >= 1) >= target``: at most floor((1 - target) n) ratios may stay below 1.

    ``r`` must be non-empty and positive.
    """
    r = np.asarray(r, dtype=float)
    m = int(np.floor((1.0 - target) * r.size + 1e-9))
    return float(1.0 / np.sort(r)[min(m, r.size - 1)])


def coverage(r: np.ndarray, c: float) -> float:
    """Fraction of the ratios r with c r >= 1 (within :data:`~bench.validation.lab.BOUND_RTOL`)."""
    r = np.asarray(r, dtype=float)
    return float(np.mean(c * r >= 1.0 - BOUND_RTOL))


def rule_r1(by_family: Mapping[str, np.ndarray], target: float, tol: float = TOLERANCE) -> float:
    """``R1``: the pooled factor for ``target``, raised until every family is within ``tol`` of it."""
    pooled = np.concatenate(list(by_family.values()))
    return max([required_factor(pooled, target)] + [required_factor(r, target - tol) for r in by_family.values()])


def rule_r2(by_family: Mapping[str, np.ndarray], target: float, tol: float = TOLERANCE) -> float:
    """``R2``: the largest factor any family needs for ``target`` itself (>= :func:`rule_r1`)."""
    return max(required_factor(r, target) for r in by_family.values())


def ladder(target: float, targets: Sequence[float] = TARGETS) -> list:
    """The rules tried for ``target``, in order: ``(name, f(by_family, tol) -> factor)``.

    ``R1`` then ``R2`` at ``target``, then ``R1`` and ``R2`` at each higher coverage of ``targets`` (a factor
    calibrated for a higher coverage on the training families, checked at ``target`` on the held-out one).
    """
    out = []
    for q in [target] + sorted(t for t in targets if t > target):
        for name, rule in (("R1", rule_r1), ("R2", rule_r2)):
            out.append((name if q == target else f"{name} at {q:.0%}",
                        lambda by, tol, rule=rule, q=q: rule(by, q, tol)))
    return out


def calibrate_class(ratios: np.ndarray, families: np.ndarray, target: float, *, large: np.ndarray | None = None,
                    determinate: np.ndarray | None = None, tol: float = TOLERANCE,
                    targets: Sequence[float] = TARGETS) -> dict:
    """The calibrated factor of one output class for ``target``, with its out-of-sample evidence.

    Parameters
    ----------
    ratios : (n,) array_like
        bound / transient of every validated value of the class (positive).
    families : (n,) array_like of str
        Model family of each value.
    target : float
        Coverage target p.
    large : (n,) bool, optional
        The large values (transient >= 50 % of its group's largest): the median margin is taken over them.
    determinate : (n,) bool, optional
        Whether each value's pair has a determinate interface (for the grouping folds).
    targets : sequence of float
        The coverages of the ladder (:func:`ladder`).

    Returns
    -------
    dict
        ``status`` (:data:`STATUS_CALIBRATED` / :data:`STATUS_NONE`), ``factor`` (None without a value),
        ``rule`` (the rule used, or the last tried), ``in_sample`` (coverage of all values at the factor),
        ``held_out`` {family: coverage}, ``fold_factor`` {family: factor the fold's rule gave},
        ``held_out_groups`` {group: coverage}, ``group_factor``, ``median_margin`` (median of factor x ratio over
        the large values; all values when none is large), ``n``, ``n_family``, ``reason``, ``tried`` (every rule
        tried: name, lowest held-out coverage).
    """
    r = np.asarray(ratios, dtype=float)
    fam = np.asarray(families).astype(str)
    lg = np.ones(r.size, bool) if large is None else np.asarray(large, dtype=bool)
    names = [f for f in FAMILIES if np.any(fam == f)] + sorted(set(fam) - set(FAMILIES))
    by = {f: r[fam == f] for f in names}
    out: dict = {"target": target, "n": int(r.size), "n_family": {f: int(v.size) for f, v in by.items()},
                 "status": STATUS_NONE, "factor": None, "rule": None, "in_sample": None, "held_out": {},
                 "fold_factor": {}, "held_out_groups": {}, "group_factor": {}, "median_margin": None,
                 "reason": "", "tried": []}
    if len(by) < 2:
        out["reason"] = (f"values in {len(by)} model famil{'y' if len(by) == 1 else 'ies'} only: "
                         "no family to check a factor out of sample")
        return out
    rules = ladder(target, targets)
    for name, rule in rules:
        folds = {f: rule({g: v for g, v in by.items() if g != f}, tol) for f in by}
        held = {f: coverage(by[f], folds[f]) for f in by}
        out.update(rule=name, fold_factor=folds, held_out=held)
        out["tried"].append({"rule": name, "held_out_min": min(held.values())})
        if min(held.values()) >= target - tol - 1e-12:
            c = rule(by, tol)
            out.update(status=STATUS_CALIBRATED, factor=c, in_sample=coverage(r, c),
                       median_margin=float(np.median(c * (r[lg] if lg.any() else r))), reason="")
            break
        worst = min(held, key=held.get)
        out["reason"] = (f"held-out coverage {held[worst]:.1%} on {worst} (factor {folds[worst]:.3g} from the other "
                         f"families, rule {name}) is more than {tol:.0%} below {target:.0%}")
    if determinate is not None:
        det = np.asarray(determinate, dtype=bool)
        rule = dict(rules)[out["rule"]]
        for gname, flag in GROUPS.items():
            test, train = det == flag, det != flag
            if not test.any() or not train.any():
                continue
            tr_by = {f: r[train & (fam == f)] for f in names if np.any(train & (fam == f))}
            c = rule(tr_by, tol)
            out["group_factor"][gname] = c
            out["held_out_groups"][gname] = coverage(r[test], c)
    return out


def load_outputs(path) -> dict:
    """The arrays of a campaign's ``outputs.npz`` (transient and bounds as float64)."""
    with np.load(path) as d:
        out = {k: d[k] for k in d.files}
    for k in list(out):
        if k == "transient" or k.startswith("bound/"):
            out[k] = out[k].astype(float)
    return out


def calibrate(d: Mapping[str, np.ndarray], *, targets: Sequence[float] = TARGETS, tol: float = TOLERANCE,
              payloads: Sequence[str] = PAYLOADS) -> dict:
    """``{payload: {bound_rule: {kind: {class: {"<p>": calibrate_class(...)}}}}}`` from a campaign's outputs.

    ``bound_rule`` is the acceleration design rule of the options (:data:`~gmss_ros.dynamics.options.BOUND_RULES`);
    the loads are taken in the column that goes with it (:data:`~gmss_ros.dynamics.validation_status.LOAD_RULE`).
    """
    out: dict = {}
    for payload in payloads:
        for rule in RULES["acceleration"]:
            for kind in KINDS:
                col = rule if kind == "acceleration" else LOAD_RULE[rule]
                key = f"bound/{payload}/{col}"
                if key not in d:
                    continue
                sel = d["kind"] == kind
                present = set(d["class"][sel].astype(str))
                order = [c for c in CLASS_DESCRIPTIONS.get(kind, {}) if c in present] + sorted(
                    present - set(CLASS_DESCRIPTIONS.get(kind, {})))
                for cls in order:
                    m = sel & (d["class"] == cls)
                    r = d[key][m] / d["transient"][m]
                    ok = np.isfinite(r) & (r > 0)
                    entry = {}
                    for p in targets:
                        entry[f"{p:g}"] = dict(calibrate_class(r[ok], d["family"][m][ok], p, large=d["large"][m][ok],
                                                               determinate=d["determinate"][m][ok] if "determinate"
                                                               in d else None, tol=tol), column=col)
                    out.setdefault(payload, {}).setdefault(rule, {}).setdefault(kind, {})[cls] = entry
    return out


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def format_table(factors: Mapping, payload: str = "unloaded", rule: str = "eq31",
                 families: Sequence[str] = FAMILIES) -> str:
    """Markdown table of one (payload, bound_rule): class, coverage, factor, in-sample and held-out coverage per
    family (and per interface type), median margin."""
    head = ("| quantity (column) | class | coverage | factor | in sample | held out: " + " / ".join(families)
            + " | held out: determinate / indeterminate | median margin (large) |")
    lines = [head, "|" + "---|" * 8]
    for kind, classes in factors[payload][rule].items():
        for cls, entry in classes.items():
            for p, e in entry.items():
                held = " / ".join(_pct(e["held_out"].get(f)) for f in families)
                grp = " / ".join(_pct(e["held_out_groups"].get(g)) for g in GROUPS)
                fac = "**no calibrated value**" if e["factor"] is None else f"**{e['factor']:.2f}** ({e['rule']})"
                lines.append(f"| {kind} ({e['column']}) | {cls} | {float(p):.0%} | {fac} | {_pct(e['in_sample'])} "
                             f"| {held} | {grp} | "
                             f"{'-' if e['median_margin'] is None else format(e['median_margin'], '.2f')} |")
    return "\n".join(lines)


def format_overview(factors: Mapping) -> str:
    """Markdown table of the factors of every payload and bound_rule (``—``: no calibrated value)."""
    cols = []
    for payload, rules in factors.items():
        for rule in rules:
            cols.append((payload, rule))
    rows: dict = {}
    for payload, rule in cols:
        for kind, classes in factors[payload][rule].items():
            for cls, entry in classes.items():
                for p, e in entry.items():
                    rows.setdefault((kind, cls, p), {})[(payload, rule)] = e
    lines = ["| quantity | class | coverage | " + " | ".join(f"{p} {r}" for p, r in cols) + " |",
             "|" + "---|" * (3 + len(cols))]
    for (kind, cls, p), v in rows.items():
        cells = ["-" if (c not in v) else ("—" if v[c]["factor"] is None else f"{v[c]['factor']:.2f}") for c in cols]
        lines.append(f"| {kind} | {cls} | {float(p):.0%} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: What each class is (decided from the model: gmss_ros.dynamics.validation_status.output_classes).
CLASS_DESCRIPTIONS = {
    "acceleration": {
        "interior": "translational output DOFs that are not interface DOFs",
        "interface": "translational interface DOFs (phi_ai row a unit vector, phi_as row zero)",
        "rotational": "angular output DOFs (not validated: no calibrated value)",
        "unclassified": "outputs the model cannot classify (no interface geometry): no calibrated value"},
    "interface_force": {"interface_force": "the force (moment) on the spacecraft at each interface DOF (Eq. 11)"},
    "member_load": {
        "interior": "members whose C_ba touch no interface DOF",
        "interface_adjacent": "members whose C_ba touch the interface DOFs of one interface node",
        "interface_spanning": "members whose C_ba touch the interface DOFs of two or more interface nodes",
        "unclassified": "members touching interface DOFs of a model without interface geometry: no calibrated value"},
}

RULE_TEXT = (
    "need(r, p): smallest c with coverage(c r) >= p (at most floor((1-p) n) ratios below 1).  "
    "R1_q(T) = max(need(r_T, q), max_f need(r_f, q - tol)); R2_q(T) = max_f need(r_f, q).  "
    "For target p the rules R1_p, R2_p, then R1_q, R2_q for each higher target q are tried in order; each rule is "
    "applied to every family but one (leave-one-family-out) and its factor tested on the family left out; the "
    "first rule whose every held-out coverage is >= p - tol gives the factor, applied to all families.  None: "
    "no calibrated value.  A class with values in one family only has no calibrated value.")

_KEEP = ("status", "factor", "rule", "column", "in_sample", "held_out", "fold_factor", "held_out_groups",
         "group_factor", "median_margin", "n", "n_family", "reason", "tried")


def validated_options() -> dict:
    """The GMSS options of the campaign's bounds other than ``payload`` and ``bound_rule`` (every one of those is
    calibrated apart): :func:`bench.validation.lab.run_pair` bounds with the defaults of ``BoundOptions``."""
    from gmss_ros.dynamics.options import BoundOptions

    o = BoundOptions()
    return {"tunings": list(o.tunings), "method": o.method, "weights": o.weights, "interface": o.interface,
            "coupling_tol": o.coupling_tol}


def build_file(d: Mapping[str, np.ndarray], validation: Mapping, command: str) -> dict:
    """The calibration file's content (``gmss_ros/data/gmss_calibration.json``) from a campaign's outputs.

    ``validation``: the campaign's ``summary.json`` (its seed, command, cases, pairs, run time are recorded).
    """
    factors = calibrate(d)
    for rules in factors.values():
        for kinds in rules.values():
            for classes in kinds.values():
                for entry in classes.values():
                    for p in list(entry):
                        entry[p] = {k: entry[p][k] for k in _KEEP}
    fams = [f for f in FAMILIES if np.any(d["family"] == f)]
    return {"format_version": FORMAT_VERSION, "kind": "gmss_calibration", "command": command,
            "bound_options": validated_options(),
            "validation": {k: validation.get(k) for k in ("seed", "command", "cases", "pairs", "run_time_s")}
            | {"families": fams},
            "targets": list(TARGETS), "tolerance": TOLERANCE, "rule": RULE_TEXT,
            "classes": {k: {c: v for c, v in CLASS_DESCRIPTIONS[k].items()} for k in KINDS},
            "factors": factors}


#: Markers of the generated calibration table in docs/validation.md.
DOC_BEGIN = "<!-- calibration table: generated by bench/calibrate.py --docs; do not edit by hand -->"
DOC_END = "<!-- end of calibration table -->"


def doc_section(cal: Mapping) -> str:
    """The generated part of docs/validation.md: the default options' table and the factors of every option."""
    fams = cal["validation"]["families"]
    return "\n".join([
        DOC_BEGIN, "",
        f"Default options (`payload=\"unloaded\"`, `bound_rule=\"eq31\"`); campaign seed {cal['validation']['seed']}, "
        f"{cal['validation']['cases']} cases, tolerance {cal['tolerance']:.0%}:", "",
        format_table(cal["factors"], "unloaded", "eq31", fams), "",
        "The factor of every payload and `bound_rule` (loads in the column that goes with the rule; — : no "
        "calibrated value; full figures in `gmss_ros/data/gmss_calibration.json`):", "",
        format_overview(cal["factors"]), "", DOC_END])


def replace_doc_section(text: str, section: str) -> str:
    """``text`` with the part between :data:`DOC_BEGIN` and :data:`DOC_END` replaced by ``section``."""
    i, j = text.find(DOC_BEGIN), text.find(DOC_END)
    if i < 0 or j < i:
        raise ValueError(f"docs: markers {DOC_BEGIN!r} ... {DOC_END!r} not found")
    return text[:i] + section + text[j + len(DOC_END):]
