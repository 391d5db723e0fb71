"""Calibrated design values: the GMSS bound times a factor with a stated coverage, per output class.

The GMSS bound (Eqs. 31-34) is an estimate: the validation campaign found it exceeded by the exact coupled
transient in a few per cent of the interior accelerations and in up to a third of the interface DOFs
(docs/validation.md).  A loads engineer uses such an estimate with a model uncertainty factor of stated basis.
``bench/calibrate.py`` (run by ``bench/validate.py --ship``) chooses, per output class (decided from the model:
:func:`gmss_ros.dynamics.validation_status.output_classes`), per LV-alone option ``payload`` and design rule
``bound_rule``, the factor c for which c x bound covers the transient in a target fraction of the validated
outputs (:data:`COVERAGES`: 95 % or 99 %), by leave-one-model-family-out cross-validation, and ships it as
``gmss_ros/data/gmss_calibration.json`` (versioned, with the campaign's seed and command).  A class whose
factor did not carry over to a held-out family within 2 points has **no calibrated value**: it is never
shown as calibrated.

This module is the package's side of that file (ROS-free): :func:`load_calibration` (format checked),
:func:`lookup` (one class), :func:`spacecraft_calibration` (every output of a spacecraft), each giving a
:class:`Calibration` with the factor (None for no calibrated value) and the one-line basis the tables and the
nodes print.  ``BoundOptions(coverage=...)`` selects it; the monitor's rows carry the calibrated values.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gmss_ros._paths import package_data

from .options import COVERAGES, check_coverage

__all__ = ["COVERAGES", "CALIBRATION_PATH", "FORMAT_VERSION", "VALIDATED_KEYS", "Calibration", "calibration_note",
           "check_coverage", "load_calibration", "lookup", "options_mismatch", "spacecraft_calibration"]

#: Layout version of the calibration file this package reads.
FORMAT_VERSION = 1
#: The calibration shipped with the package (written by ``bench/calibrate.py --ship``).
CALIBRATION_PATH = package_data("gmss_calibration.json")

#: Readable names of the classes (for the basis lines).
CLASS_NAMES = {
    ("acceleration", "interior"): "interior accelerations",
    ("acceleration", "interface"): "interface-DOF accelerations",
    ("acceleration", "rotational"): "angular accelerations",
    ("acceleration", "unclassified"): "accelerations the model cannot classify",
    ("interface_force", "interface_force"): "interface forces",
    ("member_load", "interior"): "interior member loads",
    ("member_load", "interface_adjacent"): "interface-adjacent member loads",
    ("member_load", "interface_spanning"): "interface-spanning member loads",
    ("member_load", "unclassified"): "member loads the model cannot classify",
}
#: Why a class the calibration file does not hold has no calibrated value.
_NOT_VALIDATED = {
    "rotational": "not validated (the campaign compares translational outputs)",
    "unclassified": "the model does not tell its class (no interface geometry: give the interface nodes' "
                    "coordinates; or an output that is neither a translation nor a rotation)",
}


@dataclass(frozen=True)
class Calibration:
    """The calibrated value rule of one output: factor on the GMSS bound and its basis.

    Attributes
    ----------
    kind : str
        ``acceleration``, ``interface_force`` or ``member_load``.
    output_class : str
        The output's validation class (decided from the model).
    coverage : float
        The coverage asked for (0.95 or 0.99).
    factor : float or None
        The factor c (calibrated value = c x bound); None: **no calibrated value** for this class.
    basis : str
        One line: which factor and why (class, options, out-of-sample evidence), or why there is none.
    payload, bound_rule, column : str
        The options the factor belongs to; ``column`` the design column of the validated values
        (accelerations: ``bound_rule``; loads: its load column, e.g. Eq. 34 for ``eq31``).
    held_out_min : float or None
        Lowest coverage the factor's rule achieved on a held-out model family.
    """

    kind: str
    output_class: str
    coverage: float
    factor: float | None
    basis: str
    payload: str = "unloaded"
    bound_rule: str = "eq31"
    column: str = ""
    held_out_min: float | None = None

    @property
    def calibrated(self) -> bool:
        """Whether there is a calibrated value (a factor)."""
        return self.factor is not None

    def value(self, bound: float) -> float | None:
        """The calibrated value of a bound (``factor * bound``), None without a factor."""
        return None if self.factor is None else self.factor * float(bound)


_CACHE: dict = {}
#: The GMSS options (other than ``payload`` and ``bound_rule``) a calibration holds for: the campaign's.
VALIDATED_KEYS = ("tunings", "method", "weights", "interface", "coupling_tol")


def options_mismatch(options: Any, path: str | Path | None = None) -> str:
    """Why ``options`` (:class:`~gmss_ros.dynamics.options.BoundOptions`) are outside the calibration ("" when
    inside): a ``method``, ``weights``, ``interface`` or ``coupling_tol`` other than the campaign's, or
    ``tunings`` that do not include the campaign's (more tunings only raise the envelope, so they are inside)."""
    if options is None:
        return ""
    want = load_calibration(path)["bound_options"]
    diff = [f"{k} {getattr(options, k)!r} (validated: {want[k]!r})" for k in VALIDATED_KEYS[1:]
            if getattr(options, k) != want[k]]
    have = {round(float(t), 12) for t in options.tunings}
    if not {round(float(t), 12) for t in want["tunings"]} <= have:
        diff.insert(0, f"tunings {list(options.tunings)} do not include the validated {want['tunings']}")
    return "; ".join(diff)


def load_calibration(path: str | Path | None = None) -> dict:
    """The calibration file (default the shipped one), format checked; cached per file and modification time.

    Raises
    ------
    ValueError
        A file that is missing, not JSON, of another ``format_version`` or without ``factors``, named.
    """
    p = Path(CALIBRATION_PATH if path is None else path)
    try:
        key = (str(p.resolve()), p.stat().st_mtime_ns)
    except OSError:
        raise ValueError(f"{p}: calibration file not found (bench/calibrate.py --ship writes it)") from None
    if key in _CACHE:
        return _CACHE[key]
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{p}: not a readable calibration file ({exc})") from None
    if not isinstance(data, dict) or data.get("format_version") != FORMAT_VERSION:
        got = data.get("format_version") if isinstance(data, dict) else None
        raise ValueError(f"{p}: field 'format_version': expected {FORMAT_VERSION}, got {got!r}")
    if not isinstance(data.get("factors"), dict):
        raise ValueError(f"{p}: field 'factors': missing or not a mapping")
    opts = data.get("bound_options")
    if not isinstance(opts, dict) or set(opts) != set(VALIDATED_KEYS):
        raise ValueError(f"{p}: field 'bound_options': expected a mapping of {', '.join(VALIDATED_KEYS)}, "
                         f"got {opts!r}")
    _CACHE[key] = data
    return data


def _name(kind: str, cls: str) -> str:
    return CLASS_NAMES.get((kind, cls), f"{kind.replace('_', ' ')}s of class {cls}")


def lookup(kind: str, output_class: str, *, coverage: float, payload: str = "unloaded", bound_rule: str = "eq31",
           path: str | Path | None = None) -> Calibration:
    """The :class:`Calibration` of one output class (see :func:`load_calibration` for the file).

    A class, payload or rule the file does not hold has no calibrated value (the basis says why).
    """
    cov = check_coverage(coverage)
    if cov is None:
        raise ValueError("coverage: a calibrated value needs a coverage (0.95 or 0.99)")
    data = load_calibration(path)
    field = f"factors.{payload}.{bound_rule}.{kind}.{output_class}.{cov:g}"
    try:
        return _lookup(data, kind, output_class, cov, payload, bound_rule)
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        p = Path(CALIBRATION_PATH if path is None else path)
        raise ValueError(f"{p}: field '{field}' (or its parents): not a valid calibration entry "
                         f"({type(exc).__name__}: {exc})") from None


def _lookup(data: dict, kind: str, output_class: str, cov: float, payload: str, bound_rule: str) -> Calibration:
    where = f"{payload}, {bound_rule}"
    name = _name(kind, output_class)
    entry = (data["factors"].get(payload, {}).get(bound_rule, {}).get(kind, {}).get(output_class, {})
             .get(f"{cov:g}"))
    seed = data.get("validation", {}).get("seed", data.get("seed"))
    source = f"validation seed {seed}, {data.get('validation', {}).get('cases', '?')} cases"
    if entry is None:
        why = _NOT_VALIDATED.get(output_class, f"not in the calibration ({where})")
        return Calibration(kind, output_class, cov, None, f"no calibrated value for {cov:.0%} coverage: {name}: {why}",
                           payload, bound_rule)
    held = {str(f): float(v) for f, v in (entry.get("held_out") or {}).items()}
    low = min(held.values()) if held else None
    column = str(entry.get("column", ""))
    if entry.get("factor") is None:
        basis = (f"no calibrated value for {cov:.0%} coverage: {name} ({where}): {entry.get('reason', '')} "
                 f"({source})")
        return Calibration(kind, output_class, cov, None, basis, payload, bound_rule, column, low)
    fac = float(entry["factor"])
    if not (math.isfinite(fac) and fac > 0.0):
        raise ValueError(f"factor {fac!r} is not a finite positive number")
    span = "" if not held else (f"; held out, each of {len(held)} model families: {min(held.values()):.1%}-"
                                f"{max(held.values()):.1%}")
    basis = (f"x{fac:.3g} for {cov:.0%} coverage of {name} ({where}, column {column}): in sample "
             f"{float(entry.get('in_sample', math.nan)):.1%}{span} (rule {entry.get('rule')}, {source})")
    return Calibration(kind, output_class, cov, fac, basis, payload, bound_rule, column, low)


def spacecraft_calibration(sc: Any, lv: Any = None, *, coverage: float, payload: str = "unloaded",
                           bound_rule: str = "eq31", path: str | Path | None = None, options: Any = None) -> dict:
    """``{kind: [Calibration per output]}`` for every output of a spacecraft: accelerations in ``sc.labels``
    order, interface forces in ``sc.interface_labels`` order, member loads (with member coefficients) in
    ``sc.member_labels`` order; classes from :func:`gmss_ros.dynamics.validation_status.output_classes`.

    ``options`` (the :class:`~gmss_ros.dynamics.options.BoundOptions` of the bounds): outside the calibration
    (:func:`options_mismatch`), every output has **no calibrated value**, the basis saying which option differs.
    """
    from .validation_status import output_classes

    classes = output_classes(sc, lv=lv)
    outside = options_mismatch(options, path)
    memo: dict = {}
    out = {}
    for kind, cls in classes.items():
        row = []
        for c in cls:
            key = (kind, str(c))
            if key not in memo:
                memo[key] = lookup(kind, str(c), coverage=coverage, payload=payload, bound_rule=bound_rule, path=path)
                if outside:
                    m = memo[key]
                    memo[key] = Calibration(kind, str(c), m.coverage, None,
                                            f"no calibrated value for {m.coverage:.0%} coverage: {_name(kind, str(c))}: "
                                            f"the validation campaign's bounds used other options ({outside})",
                                            payload, bound_rule)
            row.append(memo[key])
        out[kind] = row
    return out


def calibration_note(calibrations: Any) -> list[str]:
    """The distinct basis lines of a list of :class:`Calibration` (one per class), in order of first use."""
    return list(dict.fromkeys(c.basis for c in calibrations if c is not None))


def factors_array(calibrations: Any) -> np.ndarray:
    """(n,) factors of a list of :class:`Calibration`, NaN where there is no calibrated value."""
    return np.array([np.nan if c.factor is None else c.factor for c in calibrations], dtype=float)
