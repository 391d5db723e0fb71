"""Options of the GMSS bounds and the Table-1 summary, typed and validated once.

:class:`BoundOptions` gathers the seven choices that select the method (Eqs. 22-32):
each string field is a ``Literal`` whose value picks one small function in
:mod:`gmss_ros.dynamics.bounds` (pair bound, weights, interface part) or in
:mod:`gmss_ros.dynamics.monitor` (design column); and ``coverage``, which adds to each
bound its calibrated design value (factor x bound for a stated coverage, per output class:
:mod:`gmss_ros.dynamics.calibration`; None, the default, adds nothing).  An invalid value raises one
:class:`ValueError` naming the field, when the options are made.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal, Sequence, get_args

import numpy as np

#: Pair bound: Eqs. 20-22, the closed form Eq. 23, or the exact peak of Eq. 16.
Method = Literal["eq22", "eq23", "exact"]
#: W_sℓ closure of Eq. 25 (see :mod:`gmss_ros.dynamics.bounds`).
Weights = Literal["calibrated", "uniform"]
#: Interface-mode part: from the LV-alone histories, or the paper's literal Eq. 27.
Interface = Literal["lv_alone", "eq27"]
#: LV-alone configuration (see :mod:`gmss_ros.dynamics.lv_alone`).
Payload = Literal["unloaded", "interface_mass", "rigid"]
#: Design ("shock spectra") column of the summary: Eq. 31, Eq. 32, or their max/min.
BoundRule = Literal["eq31", "eq32", "max", "min"]

METHODS: tuple = get_args(Method)
WEIGHTS: tuple = get_args(Weights)
INTERFACES: tuple = get_args(Interface)
PAYLOADS: tuple = get_args(Payload)
BOUND_RULES: tuple = get_args(BoundRule)

DEFAULT_TUNINGS = (0.0, 0.05, -0.05)

_CHOICES = {"method": METHODS, "weights": WEIGHTS, "interface": INTERFACES, "payload": PAYLOADS,
            "bound_rule": BOUND_RULES}


def _alternatives(choices: Sequence[str]) -> str:
    """``('a', 'b', 'c')`` -> ``"'a', 'b' or 'c'"``."""
    q = [repr(c) for c in choices]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " or " + q[-1]


def check_choice(name: str, value: Any) -> str:
    """``value`` if it is one of the choices of option ``name``, else ValueError naming it."""
    choices = _CHOICES[name]
    if value not in choices:
        text = f"one of {choices}" if name == "method" else _alternatives(choices)
        raise ValueError(f"{name}: must be {text}, got {value!r}")
    return value


def check_tunings(tunings: Any) -> np.ndarray:
    """Relative SC frequency shifts as a (T,) array: non-empty, finite, each > -1."""
    tun = np.atleast_1d(np.asarray(tunings, dtype=float))
    if tun.ndim != 1 or tun.size == 0 or not np.all(np.isfinite(tun)):
        raise ValueError("tunings: expected a non-empty list of finite relative frequency shifts")
    if np.any(1.0 + tun <= 0):
        bad = tun[1.0 + tun <= 0][0]
        raise ValueError(f"tunings: shift {bad:g} makes spacecraft frequencies non-positive (need > -1)")
    return tun


#: The coverages of calibrated design values (``gmss_ros.dynamics.calibration.COVERAGES``).
COVERAGES = (0.95, 0.99)


def check_coverage(coverage: Any) -> float | None:
    """None (off) or one of :data:`COVERAGES` as a float; else ValueError naming the field."""
    if coverage is None:
        return None
    try:
        c = float(coverage)
    except (TypeError, ValueError):
        c = math.nan
    if isinstance(coverage, bool) or c not in COVERAGES:
        raise ValueError(f"coverage: must be None (off), 0.95 or 0.99, got {coverage!r}")
    return c


def check_coupling_tol(coupling_tol: Any) -> float:
    """The uncoupled-pair tolerance as a float in [0, 1)."""
    try:
        tol = float(coupling_tol)
    except (TypeError, ValueError):
        raise ValueError(f"coupling_tol: must be in [0, 1), got {coupling_tol!r}") from None
    if not (math.isfinite(tol) and 0.0 <= tol < 1.0):
        raise ValueError(f"coupling_tol: must be in [0, 1), got {coupling_tol!r}")
    return tol


@dataclass(frozen=True)
class BoundOptions:
    """How the GMSS bounds and their summary are computed.

    Attributes
    ----------
    tunings : tuple of float
        Relative shifts of the SC frequencies enveloped by the bound (each > -1).
    method : {"eq22", "eq23", "exact"}
        Pair bound Q_sℓ: Eqs. 20-22, the closed form Eq. 23, or the exact peak of Eq. 16.
    weights : {"calibrated", "uniform"}
        W_sℓ closure of Eq. 25.
    interface : {"lv_alone", "eq27"}
        Interface-mode part of Eqs. 26-27, 31, 32.
    payload : {"unloaded", "interface_mass", "rigid"}
        LV-alone configuration (see :mod:`gmss_ros.dynamics.lv_alone`).
    bound_rule : {"eq31", "eq32", "max", "min"}
        Design column of the Table-1 summary.
    coupling_tol : float
        Pairs uncoupled through the interface (see
        :class:`gmss_ros.dynamics.bounds.LVAloneStatistics`), in [0, 1).
    coverage : {None, 0.95, 0.99}
        Calibrated design values (:mod:`gmss_ros.dynamics.calibration`): the rows carry, beside each bound,
        factor x bound for this coverage of the validation campaign, per output class, and the verdict level
        compares the transient with it.  None (default): off, the bounds and levels exactly as without it.

    Raises
    ------
    ValueError
        At construction, naming the first invalid field.
    """

    tunings: tuple = DEFAULT_TUNINGS
    method: Method = "eq22"
    weights: Weights = "calibrated"
    interface: Interface = "lv_alone"
    payload: Payload = "unloaded"
    bound_rule: BoundRule = "eq31"
    coupling_tol: float = 1e-7
    coverage: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "tunings", tuple(float(t) for t in check_tunings(self.tunings)))
        for name in _CHOICES:
            check_choice(name, getattr(self, name))
        object.__setattr__(self, "coupling_tol", check_coupling_tol(self.coupling_tol))
        object.__setattr__(self, "coverage", check_coverage(self.coverage))

    @classmethod
    def from_keywords(cls, options: "BoundOptions | None" = None, **keywords: Any) -> "BoundOptions":
        """``options`` (default :class:`BoundOptions()`) with the keywords that are not None replacing fields.

        The shim behind the keyword arguments of :class:`~gmss_ros.dynamics.monitor.GMSSMonitor`,
        :func:`~gmss_ros.dynamics.monitor.table1` and :func:`~gmss_ros.dynamics.bounds.gmss_bounds`.
        """
        base = cls() if options is None else options
        if not isinstance(base, cls):
            raise TypeError(f"options: expected a BoundOptions, got {type(options).__name__}")
        unknown = set(keywords) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise TypeError(f"unknown option {sorted(unknown)[0]!r}")
        changes = {k: v for k, v in keywords.items() if v is not None}
        return dataclasses.replace(base, **changes) if changes else base

    def as_dict(self) -> dict:
        """Field name -> value (tunings as a list)."""
        d = dataclasses.asdict(self)
        d["tunings"] = list(self.tunings)
        return d
