"""Streaming GMSS monitor, the Table-1 summary and the one offline driver.

:class:`GMSSMonitor` takes LV modal-force blocks (for the LV-alone analysis, v_0ℓ and
the W_sℓ weights) and coupled spacecraft-acceleration blocks (for the running
transient maxima), and gives at any time the current bounds and the Table-1
summary: for chosen spacecraft output DOFs the maximum absolute acceleration of the
exact coupled transient (Eq. 12, all modes, Eq. 30) beside the GMSS bound
(Eqs. 24-31/32, envelope over the tunings), both in g, with their ratio (the paper's
Table 1, one :class:`Row` per DOF).

Loads too (the *quantity* of a table, :data:`QUANTITIES`): fed the coupled interface
forces (Eq. 11, ``update_load("interface_force", ...)``) and member loads (Eq. 33,
``update_load("member_load", ...)``), :meth:`GMSSMonitor.table` gives for
``quantity="interface_force"`` / ``"member_load"`` one :class:`LoadRow` per interface DOF /
member: the transient peak beside its GMSS bound (Eqs. 33-34; for the interface force
Eq. 11 bounded the same way, see :mod:`gmss_ros.dynamics.bounds`), in N or N m, with the
governing tuning and the time of the transient peak.

:func:`run_record` is the offline driver: it streams a whole force record through
the coupled transient (``couple(lv, sc).integrator``) and the monitor.
:func:`table1` (one block) and :func:`gmss_ros.report.run_analysis` (blocks of any
size) both call it, so they give the same rows as the bounds node on the same data.
"""
from __future__ import annotations

import json
import math
import re
import warnings
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from .bounds import G0, STATS_CHUNK, GMSSBounds, LVAloneStatistics, bounds_from_statistics
from .coupling import CoupledSystem, couple
from .launch_vehicle import LaunchVehicle
from .lv_alone import LVAloneIntegrator
from .options import BoundOptions, check_choice
from .spacecraft import Spacecraft

__all__ = ["EXCEEDS_CALIBRATED", "GMSSMonitor", "LEVELS", "LoadRow", "NO_CALIBRATED_VALUE", "WITHIN_CALIBRATED", "OfflineRun", "OutputLevel", "QUANTITIES", "RATIO_FLOOR",
           "RATIO_FLOOR_G", "Row", "Table1", "build_load_table", "build_table", "design_bound", "governing_tuning",
           "load_units", "output_level", "parse_label", "ratio_floor", "run_record", "select_dofs", "summary_levels",
           "table1", "worst_level"]

#: Quantities of a table: SC accelerations (Eq. 30), interface forces (Eq. 11), member loads (Eq. 33).
QUANTITIES = ("acceleration", "interface_force", "member_load")
#: A ratio bound/transient is shown only where the transient is at least this fraction of the largest
#: transient of its table (a ratio of two values at the noise level of the event says nothing).
RATIO_FLOOR = 0.01
#: ... and, for accelerations, at least this many g (the printed resolution of the table, 0.00 g below).
RATIO_FLOOR_G = 0.005


def check_quantity(quantity: str) -> str:
    """``quantity`` if it is one of :data:`QUANTITIES`, else ValueError naming the choices."""
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity: expected one of {', '.join(QUANTITIES)}, got {quantity!r}")
    return quantity

_LABEL = re.compile(r"^n(?P<node>\d+)_d(?P<dof>\d+)$")


def parse_label(label: str) -> tuple[int | None, int | None]:
    """``"n1_d2"`` -> (1, 2); other labels -> (None, None)."""
    m = _LABEL.match(label)
    return (int(m["node"]), int(m["dof"])) if m else (None, None)


# ============================================================== Table-1 rows
def _kv_text(v: Any) -> str:
    """A KeyValue value: floats by ``repr`` (exact round trip), None as ``""``."""
    if isinstance(v, float):
        return repr(v)
    return "" if v is None else str(v)


class _KeyedRow(Mapping):
    """A frozen dataclass row read as a mapping of its keys: ``BASE_KEYS``, and ``CALIBRATION_KEYS`` only when the
    row has a ``coverage`` (so that a row without one has exactly the keys rows had before calibrated values)."""

    BASE_KEYS: tuple = ()
    CALIBRATION_KEYS: tuple = ()

    def _keys(self) -> tuple:
        return self.BASE_KEYS if self.coverage is None else self.BASE_KEYS + self.CALIBRATION_KEYS

    def __getitem__(self, key: str) -> Any:
        if key not in self._keys():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys())

    def __len__(self) -> int:
        return len(self._keys())

    def __repr__(self) -> str:
        return f"{type(self).__name__}(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in self._keys()) + ")"

    def to_key_values(self) -> list[tuple[str, str]]:
        """(key, text) pairs for a ``diagnostic_msgs/KeyValue`` list: floats by ``repr`` (exact), None as ``""``."""
        return [(k, _kv_text(getattr(self, k))) for k in self._keys()]

    @classmethod
    def _key_values(cls, items: Mapping[str, str] | Iterable[tuple[str, str]]) -> dict:
        """The (key, text) pairs as a dict; ``ValueError`` naming the first of ``BASE_KEYS`` missing."""
        kv = dict(items.items() if isinstance(items, Mapping) else items)
        missing = [k for k in cls.BASE_KEYS if k not in kv]
        if missing:
            raise ValueError(f"key values: missing key {missing[0]!r}")
        return kv


@dataclass(frozen=True, eq=False, repr=False)
class Row(_KeyedRow):
    """One Table-1 row: an output DOF's coupled transient peak beside its GMSS bound, in g.

    Readable as a mapping too (``row["bound_g"]``, ``dict(row)``), with the keys in
    the order of the fields, as the rows were plain dicts before.

    Attributes
    ----------
    node, dof : int or None
        From a ``n<node>_d<dof>`` label (None for other labels).
    label : str
        Output DOF label.
    transient_g : float
        max_t |a(t)| of the coupled transient (Eq. 12, Eq. 30), g.
    bound_g : float
        Design bound: envelope over the tunings of the ``bound_rule`` column, g.
    ratio : float
        ``bound_g / transient_g`` (inf for a zero transient).
    eq31_g, eq32_g : float
        Envelopes of the Eq. 31 and Eq. 32 acceleration bounds, g.
    calibrated_g : float or None
        With a ``coverage`` (:class:`~gmss_ros.dynamics.options.BoundOptions`): the calibrated design value
        ``factor * bound_g``, g; None when the output's class has **no calibrated value** at that coverage.
    factor : float or None
        The calibration factor applied (None: no calibrated value).
    output_class : str or None
        The output's validation class (decided from the model, :func:`~gmss_ros.dynamics.validation_status.output_classes`).
    coverage : float or None
        The coverage of the calibrated value (0.95, 0.99); None: calibration off, and the row has exactly the
        keys it had before calibrated values existed (``node`` ... ``eq32_g``).
    basis : str or None
        One line: which factor and why (:attr:`gmss_ros.dynamics.calibration.Calibration.basis`).
    """

    node: int | None
    dof: int | None
    label: str
    transient_g: float
    bound_g: float
    ratio: float
    eq31_g: float
    eq32_g: float
    calibrated_g: float | None = None
    factor: float | None = None
    output_class: str | None = None
    coverage: float | None = None
    basis: str | None = None

    #: Keys of the float fields (those of every row).
    FLOAT_KEYS = ("transient_g", "bound_g", "ratio", "eq31_g", "eq32_g")
    #: Keys a row has in addition when it carries a calibrated value (``coverage`` set).
    CALIBRATION_KEYS = ("calibrated_g", "factor", "output_class", "coverage", "basis")


    @classmethod
    def from_key_values(cls, items: Mapping[str, str] | Iterable[tuple[str, str]]) -> "Row":
        """The row from (key, text) pairs as written by :meth:`to_key_values` (other keys ignored).

        Raises
        ------
        ValueError
            A missing key or a value that is not a number.
        """
        kv = cls._key_values(items)

        def integer(k: str) -> int | None:
            return int(kv[k]) if kv[k] else None

        try:
            return cls(node=integer("node"), dof=integer("dof"), label=str(kv["label"]),
                       **{k: float(kv[k]) for k in cls.FLOAT_KEYS}, **_calibration_from_kv(kv, "calibrated_g"))
        except ValueError as exc:
            raise ValueError(f"key values: {exc}") from None


def _calibration_from_kv(kv: Mapping[str, str], value_key: str) -> dict:
    """The calibration fields of a row from its key values (none when ``coverage`` is absent or empty)."""
    if not kv.get("coverage"):
        return {}

    def num(k: str) -> float | None:
        return float(kv[k]) if kv.get(k) else None

    return {value_key: num(value_key), "factor": num("factor"), "output_class": kv.get("output_class") or None,
            "coverage": float(kv["coverage"]), "basis": kv.get("basis") or None}


_ROW_KEYS = Row.BASE_KEYS = tuple(f.name for f in fields(Row) if f.name not in Row.CALIBRATION_KEYS)


@dataclass(frozen=True, eq=False, repr=False)
class LoadRow(_KeyedRow):
    """One load row: an interface force or member load's coupled transient peak beside its GMSS bound.

    Readable as a mapping (keys in field order), like :class:`Row`.

    Attributes
    ----------
    quantity : str
        ``"interface_force"`` (Eq. 11, force from the LV on the spacecraft at an interface
        DOF) or ``"member_load"`` (Eq. 33, ``C_ba u_a``).
    label : str
        Interface DOF or member label.
    unit : str
        ``"N"`` or ``"N m"`` (``"N or N m"`` when the model does not say).
    transient : float
        max_t |F(t)| of the coupled transient, in ``unit``.
    bound : float
        Design bound (envelope over the tunings of the ``bound_rule`` column: ``eq31`` ->
        Eq. 34, ``eq32`` -> Eq. 33, ``max``/``min`` of both), in ``unit``.
    ratio : float
        ``bound / transient`` (inf for a zero transient).
    eq33, eq34 : float
        Envelopes of the modal-displacement (Eq. 33) and modal-acceleration (Eq. 34) bounds.
    tuning : float
        Governing tuning of the bound (relative SC frequency shift, 0.05 = +5 %).
    t_peak : float or None
        Time of the transient peak, s (None when the times were not given).
    calibrated, factor, output_class, coverage, basis
        With a ``coverage``: the calibrated design value ``factor * bound`` (in ``unit``; None: **no calibrated
        value** for the class), as :class:`Row`'s ``calibrated_g`` ...; all None (and not among the keys) when
        calibration is off.
    """

    quantity: str
    label: str
    unit: str
    transient: float
    bound: float
    ratio: float
    eq33: float
    eq34: float
    tuning: float
    t_peak: float | None = None
    calibrated: float | None = None
    factor: float | None = None
    output_class: str | None = None
    coverage: float | None = None
    basis: str | None = None

    FLOAT_KEYS = ("transient", "bound", "ratio", "eq33", "eq34", "tuning")
    CALIBRATION_KEYS = ("calibrated", "factor", "output_class", "coverage", "basis")


    @classmethod
    def from_key_values(cls, items: Mapping[str, str] | Iterable[tuple[str, str]]) -> "LoadRow":
        """The row from (key, text) pairs as written by :meth:`to_key_values` (other keys ignored).

        Raises
        ------
        ValueError
            A missing key or a value that is not a number.
        """
        kv = cls._key_values(items)
        try:
            return cls(quantity=str(kv["quantity"]), label=str(kv["label"]), unit=str(kv["unit"]),
                       t_peak=float(kv["t_peak"]) if kv["t_peak"] else None,
                       **{k: float(kv[k]) for k in cls.FLOAT_KEYS}, **_calibration_from_kv(kv, "calibrated"))
        except ValueError as exc:
            raise ValueError(f"key values: {exc}") from None


_LOAD_KEYS = LoadRow.BASE_KEYS = tuple(f.name for f in fields(LoadRow) if f.name not in LoadRow.CALIBRATION_KEYS)


def ratio_floor(rows: Sequence[Mapping], quantity: str = "acceleration") -> float:
    """The transient below which a row's ratio is not shown (:data:`RATIO_FLOOR`, :data:`RATIO_FLOOR_G`).

    In the unit of the rows (g for accelerations, N / N m for loads).
    """
    key = "transient_g" if quantity == "acceleration" else "transient"
    vals = [float(r[key]) for r in rows if math.isfinite(float(r[key]))]
    floor = RATIO_FLOOR * max(vals, default=0.0)
    return max(floor, RATIO_FLOOR_G) if quantity == "acceleration" else floor


def shown_ratio(row: Mapping, floor: float) -> float | None:
    """The row's ratio, or None where its transient is below ``floor`` (or is not positive)."""
    tr = float(row["transient_g"] if "transient_g" in row else row["transient"])
    return float(row["ratio"]) if tr > 0.0 and tr >= floor else None

#: bound_rule -> f(Eq. 31 envelope, Eq. 32 envelope) -> design column, per output DOF.
DESIGN_BOUNDS: dict = {
    "eq31": lambda e31, e32: e31,
    "eq32": lambda e31, e32: e32,
    "max": np.maximum,
    "min": np.minimum,
}


def design_bound(bounds: GMSSBounds, bound_rule: str = "eq31") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(design, Eq. 31, Eq. 32) envelopes over the tunings per output DOF, m/s²."""
    check_choice("bound_rule", bound_rule)
    e31 = bounds.A_eq31.max(axis=0)
    e32 = bounds.A_eq32.max(axis=0)
    return DESIGN_BOUNDS[bound_rule](e31, e32), e31, e32


def _design_columns(a_form: np.ndarray, d_form: np.ndarray, bound_rule: str) -> np.ndarray:
    """Per-tuning design column (T, p) of ``bound_rule``: ``a_form`` is the modal-acceleration form (Eq. 31 /
    Eq. 34), ``d_form`` the modal-displacement form (Eq. 32 / Eq. 33); its envelope over the tunings is the
    design bound of :func:`design_bound` (for ``min``: the form whose envelope is smaller, per column)."""
    check_choice("bound_rule", bound_rule)
    if bound_rule == "eq31":
        return a_form
    if bound_rule == "eq32":
        return d_form
    if bound_rule == "max":
        return np.maximum(a_form, d_form)
    use_a = a_form.max(axis=0) <= d_form.max(axis=0)
    return np.where(use_a[None, :], a_form, d_form)


def governing_tuning(tunings: np.ndarray, a_form: np.ndarray, d_form: np.ndarray, bound_rule: str) -> np.ndarray:
    """Tuning (relative SC frequency shift) at which the design bound of each column is reached, (p,)."""
    cols = _design_columns(np.asarray(a_form), np.asarray(d_form), bound_rule)
    tun = np.asarray(tunings, dtype=float)
    return tun[np.argmax(cols, axis=0)] if cols.size else np.zeros(cols.shape[1] if cols.ndim == 2 else 0)


def load_units(sc: Spacecraft, quantity: str) -> list[str]:
    """Unit of each channel of a load quantity: ``"N"`` or ``"N m"`` (``"N or N m"`` when unknown).

    Interface forces: from ``interface_components`` (codes 3-5 are moments), else from
    ``n<node>_d<4..6>`` interface labels; member loads: the model's ``member_units``.
    """
    if quantity == "interface_force":
        comps = sc.interface_components
        if comps is not None:
            return ["N m" if int(c) >= 3 else "N" for c in comps]
        out = []
        for lab in sc.interface_labels:
            dof = parse_label(lab)[1]
            out.append("N or N m" if dof is None else ("N m" if dof >= 4 else "N"))
        return out
    if quantity == "member_load":
        units = tuple(getattr(sc, "member_units", ()) or ())
        n = len(sc.member_labels)
        return list(units) if len(units) == n else ["N or N m"] * n
    raise ValueError(f"quantity: {quantity!r} is not a load (interface_force, member_load)")


def load_labels(sc: Spacecraft, quantity: str) -> tuple:
    """Channel labels of a load quantity (interface DOF labels, member labels)."""
    return tuple(sc.interface_labels) if quantity == "interface_force" else tuple(sc.member_labels)


def _calibration_fields(cal: Any, bound: float, value_key: str) -> dict:
    """The calibration fields of a row from its :class:`~gmss_ros.dynamics.calibration.Calibration` (none: {})."""
    if cal is None:
        return {}
    return {value_key: cal.value(bound), "factor": cal.factor, "output_class": cal.output_class,
            "coverage": cal.coverage, "basis": cal.basis}


def build_load_table(quantity: str, labels: Sequence[str], units: Sequence[str], transient_peak: np.ndarray,
                     t_peak: np.ndarray | None, eq33: np.ndarray, eq34: np.ndarray, tunings: np.ndarray,
                     bound_rule: str = "eq31", calibration: Sequence[Any] | None = None) -> list[LoadRow]:
    """Load rows from the transient peaks (p,) and the per-tuning bounds (T, p) of Eqs. 33 and 34.

    ``calibration``: one :class:`~gmss_ros.dynamics.calibration.Calibration` per channel (rows with a
    calibrated value), or None (calibration off).
    """
    cols = _design_columns(eq34, eq33, bound_rule)
    design = cols.max(axis=0)
    gov = governing_tuning(tunings, eq34, eq33, bound_rule)
    e33, e34 = eq33.max(axis=0), eq34.max(axis=0)
    rows = []
    for k, lab in enumerate(labels):
        tr, bd = float(transient_peak[k]), float(design[k])
        tp = None if t_peak is None or not math.isfinite(float(t_peak[k])) else float(t_peak[k])
        cal = _calibration_fields(None if calibration is None else calibration[k], bd, "calibrated")
        rows.append(LoadRow(quantity=quantity, label=lab, unit=units[k], transient=tr, bound=bd,
                            ratio=bd / tr if tr > 0 else float("inf"), eq33=float(e33[k]), eq34=float(e34[k]),
                            tuning=float(gov[k]), t_peak=tp, **cal))
    return rows


@dataclass
class Table1:
    """Rows of the comparison and the data they came from.

    Attributes
    ----------
    rows : list of Row
        One per output DOF (plain dicts with the same keys are accepted too, e.g.
        rows read back from a ROS summary, for :meth:`format`).
    bounds : GMSSBounds
    transient_peak : (n_out,) ndarray
        m/s², all output DOFs.
    bound_rule : str
        Design column of the rows.
    meta : dict
        Options, ``dt`` and ``n_steps`` of the analysis.
    quantity : str
        One of :data:`QUANTITIES`: ``acceleration`` (:class:`Row`, g) or a load
        (:class:`LoadRow`, N / N m; ``transient_peak`` in N then, one per channel).
    t_peak : (n_channels,) ndarray or None
        Time of each channel's transient peak, s (NaN: no sample), when the times were fed.
    governing : (n_channels,) ndarray or None
        Governing tuning of each channel's design bound.
    calibration : list or None
        With a ``coverage``: one :class:`~gmss_ros.dynamics.calibration.Calibration` per channel (accelerations:
        every output DOF of the spacecraft, as ``transient_peak``); None when calibration is off.
    """

    rows: list
    bounds: GMSSBounds
    transient_peak: np.ndarray
    bound_rule: str = "eq31"
    meta: dict = field(default_factory=dict)
    quantity: str = "acceleration"
    t_peak: np.ndarray | None = None
    governing: np.ndarray | None = None
    calibration: list | None = None

    @property
    def coverage(self) -> float | None:
        """The coverage of the rows' calibrated values (None: calibration off)."""
        return next((float(r["coverage"]) for r in self.rows if r.get("coverage") not in (None, "")), None)

    def calibration_notes(self) -> list[str]:
        """Which factor was applied to the rows and why: the distinct basis lines, in row order."""
        return list(dict.fromkeys(str(r["basis"]) for r in self.rows if r.get("basis")))

    @property
    def ratio_floor(self) -> float:
        """Transient below which a ratio is not shown (:func:`ratio_floor`), in the rows' unit."""
        return ratio_floor(self.rows, self.quantity)

    def to_data(self) -> list:
        """JSON-serialisable list of row dicts."""
        return [dict(r) for r in self.rows]

    def to_json(self, **kw) -> str:
        """The rows as JSON."""
        return json.dumps(self.to_data(), **kw)

    def format(self, title: str | None = None) -> str:
        """Printed like the paper's Table 1, plus the ratio and both bound equations.

        A ratio is printed only where the transient reaches :attr:`ratio_floor` ("—" below it).
        """
        floor = self.ratio_floor
        if self.quantity != "acceleration":
            return self._format_loads(title, floor)

        def ratio(r):
            v = shown_ratio(r, floor)
            return f"{'—':>6s}" if v is None else f"{v:6.2f}"

        title = title or "Comparison of the transient and generalized shock spectra (acceleration in g's)"
        cal = self.coverage is not None
        head = (f"{'Node':>4s} {'DOF':>4s} {'Transient':>10s} {'Shock spectra':>14s} {'Ratio':>6s}"
                f" {'Eq.31':>7s} {'Eq.32':>7s}")
        if cal:
            head += f" {'Calibrated':>10s} {'Factor':>6s}  Class"
        lines = [title, head]
        last = None
        for r in self.rows:
            node = "" if r["node"] == last else (str(r["node"]) if r["node"] is not None else r["label"])
            last = r["node"]
            line = (f"{node:>4s} {r['dof'] if r['dof'] is not None else '':>4} {r['transient_g']:10.2f} "
                    f"{r['bound_g']:14.2f} {ratio(r)} {r['eq31_g']:7.2f} {r['eq32_g']:7.2f}")
            if cal:
                line += _calibrated_cells(r.get("calibrated_g"), r.get("factor"), r.get("output_class"), "10.2f")
            lines.append(line)
        if any(shown_ratio(r, floor) is None for r in self.rows):
            lines.append(f"— : transient below {floor:.3g} g (the ratio floor: {100 * RATIO_FLOOR:g} % of the largest "
                         f"transient, at least {RATIO_FLOOR_G:g} g); the ratio of two near-zero values is not shown")
        return "\n".join(lines + self._calibration_footer())

    def _calibration_footer(self) -> list[str]:
        if self.coverage is None:
            return []
        return ([f"Calibrated = factor x shock spectra, for {self.coverage:.0%} coverage of the validation campaign "
                 "(docs/validation.md); factors applied:"] + [f"  {b}" for b in self.calibration_notes()])

    def _format_loads(self, title: str | None, floor: float) -> str:
        what = {"interface_force": "interface forces on the spacecraft (Eq. 11)",
                "member_load": "member loads (Eq. 33)"}.get(self.quantity, self.quantity)
        cal = self.coverage is not None
        head = (f"{'Label':<16s} {'Unit':>4s} {'Transient':>12s} {'Shock spectra':>14s} {'Ratio':>6s} "
                f"{'Eq.33':>12s} {'Eq.34':>12s} {'Tuning':>7s} {'t peak':>8s}")
        if cal:
            head += f" {'Calibrated':>12s} {'Factor':>6s}  Class"
        lines = [title or f"Comparison of the transient and generalized shock spectra: {what}, N / N m", head]
        for r in self.rows:
            v = shown_ratio(r, floor)
            tp = "" if r["t_peak"] is None else f"{r['t_peak']:8.3f}"
            tun = f"{100 * r['tuning']:+.0f} %" if r["tuning"] else "0"
            line = (f"{r['label']:<16s} {r['unit']:>4s} {r['transient']:12.4g} {r['bound']:14.4g} "
                    f"{'—' if v is None else f'{v:.2f}':>6s} {r['eq33']:12.4g} {r['eq34']:12.4g} {tun:>7s} "
                    f"{tp:>8s}")
            if cal:
                line += _calibrated_cells(r.get("calibrated"), r.get("factor"), r.get("output_class"), "12.4g")
            lines.append(line)
        if any(shown_ratio(r, floor) is None for r in self.rows):
            lines.append(f"— : transient below {floor:.3g} (the ratio floor: {100 * RATIO_FLOOR:g} % of the largest "
                         "transient of this table); the ratio of two near-zero values is not shown")
        return "\n".join(lines + self._calibration_footer())


def _calibrated_cells(value: Any, factor: Any, cls: Any, fmt: str) -> str:
    """The calibrated-value columns of a printed row: value, factor, class; ``none`` without a calibrated value."""
    width = int(fmt.split(".")[0])
    if value in (None, "") or factor in (None, ""):
        return f" {'none':>{width}s} {'—':>6s}  {cls or ''} (no calibrated value)"
    return f" {float(value):{fmt}} {float(factor):6.3f}  {cls or ''}"


def build_table(labels: Sequence[str], dofs: np.ndarray, transient_peak: np.ndarray, bounds: GMSSBounds,
                bound_rule: str = "eq31", calibration: Sequence[Any] | None = None) -> list[Row]:
    """Rows for the output DOF indices ``dofs`` (the shared row builder of offline and node use).

    ``calibration``: one :class:`~gmss_ros.dynamics.calibration.Calibration` per output DOF (every DOF of the
    spacecraft, indexed like ``labels``): rows with a calibrated value; None (default): calibration off.
    """
    design, e31, e32 = design_bound(bounds, bound_rule)
    rows = []
    for k in dofs:
        node, dof = parse_label(labels[k])
        tr = float(transient_peak[k]) / G0
        bd = float(design[k]) / G0
        cal = _calibration_fields(None if calibration is None else calibration[k], bd, "calibrated_g")
        rows.append(Row(node=node, dof=dof, label=labels[k], transient_g=tr, bound_g=bd,
                        ratio=bd / tr if tr > 0 else float("inf"),
                        eq31_g=float(e31[k]) / G0, eq32_g=float(e32[k]) / G0, **cal))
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


# ============================================================== verdict levels (one rule)
#: Levels of an output's verdict, least to most severe: the bounds node's ``DiagnosticStatus`` OK / WARN / ERROR.
LEVELS: tuple = ("ok", "warn", "error")


#: ``why`` of :func:`output_level` with a coverage: the transient exceeds the calibrated value / is within it /
#: the output's class has no calibrated value at that coverage (never OK: no stated coverage can be claimed).
EXCEEDS_CALIBRATED, WITHIN_CALIBRATED, NO_CALIBRATED_VALUE = "exceeds_calibrated", "within_calibrated", \
    "no_calibrated_value"


def output_level(transient: float, bound: float, design_limit: float = 0.0, *, calibrated: float | None = None,
                 coverage: float | None = None) -> tuple[str, str]:
    """Level of one output of a record, and why: the one rule of the bounds node's ``/gmss/summary``,
    ``gmss table1`` / ``report`` and the campaign envelope.

    Parameters
    ----------
    transient, bound : float
        Transient peak and GMSS design bound, in the same unit (g, N or N m).
    design_limit : float
        Design limit load in that unit; 0 = none (the nodes apply ``design_limit_g`` to accelerations only).
    calibrated : float or None
        With ``coverage``: the output's calibrated design value (factor x bound, same unit), None when its class
        has no calibrated value.
    coverage : float or None
        The coverage the user chose (``BoundOptions.coverage``); None (default): the transient is compared with
        ``bound``, exactly as without calibration.

    Returns
    -------
    (level, why) : tuple of str
        ``("error", "non_finite")``: the transient, the bound (or the calibrated value) is not finite;
        ``("error", "design_limit")``: transient > ``design_limit`` > 0; without a coverage ``("warn",
        "exceeds_bound")``: transient > bound, ``("ok", "bounded")`` otherwise; with a coverage ``("warn",
        "exceeds_calibrated")``: transient > calibrated value, ``("ok", "within_calibrated")`` otherwise, and for a
        class without a calibrated value ``("warn", "exceeds_bound")`` when the transient exceeds the raw bound,
        else ``("warn", "no_calibrated_value")``.  The node reports a stream that is not the event's as WARN
        without an exceedance claim (:func:`gmss_ros.nodes.bounds_state.row_verdict`), everything else by this.
    """
    tr, bd = float(transient), float(bound)
    if not (math.isfinite(tr) and math.isfinite(bd)):
        return "error", "non_finite"
    if design_limit > 0.0 and tr > design_limit:
        return "error", "design_limit"
    if coverage is None:
        if tr > bd:
            return "warn", "exceeds_bound"
        return "ok", "bounded"
    if calibrated is None or calibrated == "":
        return ("warn", "exceeds_bound") if tr > bd else ("warn", NO_CALIBRATED_VALUE)
    cv = float(calibrated)
    if not math.isfinite(cv):
        return "error", "non_finite"
    if tr > cv:
        return "warn", EXCEEDS_CALIBRATED
    return "ok", WITHIN_CALIBRATED


def worst_level(levels: Iterable[str]) -> str:
    """The most severe of ``levels`` (:data:`LEVELS`); ``"ok"`` for none."""
    return max(levels, key=LEVELS.index, default="ok")


@dataclass(frozen=True)
class OutputLevel:
    """The verdict of one output (:func:`summary_levels`)."""

    quantity: str
    label: str
    unit: str
    transient: float
    bound: float
    level: str
    why: str
    #: the calibrated value compared (None: calibration off, or no calibrated value), and the coverage asked for
    calibrated: float | None = None
    coverage: float | None = None


def summary_levels(sc: Spacecraft, tables: Mapping[str, "Table1"], design_limit_g: float = 0.0) -> list[OutputLevel]:
    """The level (:func:`output_level`) of every output the bounds node's summary covers by default.

    Accelerations: every ``n<node>_d<1..3>`` output of ``sc`` (:func:`select_dofs` default, the node's ``dofs``
    default), whatever rows ``tables["acceleration"]`` shows (its transient peaks and bounds cover every
    output DOF), in g with ``design_limit_g``; then every row of each load table in ``tables`` (N / N m, no
    design limit), in :data:`QUANTITIES` order.
    """
    out = []
    acc = tables.get("acceleration")
    if acc is not None:
        for r in build_table(sc.labels, select_dofs(sc), acc.transient_peak, acc.bounds, acc.bound_rule,
                             acc.calibration):
            lvl, why = output_level(r.transient_g, r.bound_g, design_limit_g, calibrated=r.calibrated_g,
                                    coverage=r.coverage)
            out.append(OutputLevel("acceleration", r.label, "g", r.transient_g, r.bound_g, lvl, why, r.calibrated_g,
                                   r.coverage))
    for q in QUANTITIES[1:]:
        if q in tables:
            for r in tables[q].rows:
                cal, cov = r.get("calibrated"), r.get("coverage")
                lvl, why = output_level(r["transient"], r["bound"], calibrated=cal, coverage=cov)
                out.append(OutputLevel(q, r["label"], r["unit"], float(r["transient"]), float(r["bound"]), lvl, why,
                                       None if cal in (None, "") else float(cal),
                                       None if cov in (None, "") else float(cov)))
    return out


# ============================================================== the monitor
class GMSSMonitor:
    """Running GMSS bounds and transient maxima of one spacecraft.

    Parameters
    ----------
    sc, lv : Spacecraft, LaunchVehicle
    dt : float
        Sample interval of the modal forces, s.
    options : BoundOptions, optional
        Every GMSS option at once (default :class:`BoundOptions()`); the keywords
        ``tunings``, ``method``, ``weights``, ``interface``, ``payload``,
        ``bound_rule``, ``coupling_tol`` and ``coverage`` replace its fields (see
        :class:`~gmss_ros.dynamics.options.BoundOptions`).
    dofs : sequence of str or int, optional
        Output DOFs of the summary (default every node/DOF 1-3).
    threads : int
        Threads of the Eq. 25 base-drive grid, the bulk of :meth:`update_force` (default 1; the
        results do not depend on it).  A node that shares the cores with others chooses it.
    """

    def __init__(self, sc: Spacecraft, lv: LaunchVehicle, dt: float, *, options: BoundOptions | None = None,
                 tunings: Sequence[float] | None = None, method: str | None = None, weights: str | None = None,
                 interface: str | None = None, payload: str | None = None, dofs: Any = None,
                 bound_rule: str | None = None, coupling_tol: float | None = None, threads: int = 1,
                 coverage: float | None = None) -> None:
        opts = BoundOptions.from_keywords(options, tunings=tunings, method=method, weights=weights,
                                          interface=interface, payload=payload, bound_rule=bound_rule,
                                          coupling_tol=coupling_tol, coverage=coverage)
        self.sc, self.lv, self.dt = sc, lv, float(dt)
        self.bound_options = opts
        self.options = {"method": opts.method, "weights": opts.weights, "interface": opts.interface}
        self.payload = opts.payload
        self.bound_rule = opts.bound_rule
        self.dofs = select_dofs(sc, dofs)
        #: ``{quantity: [Calibration per channel]}`` for ``opts.coverage`` (None: calibration off)
        self.calibration = None
        if opts.coverage is not None:
            from .calibration import spacecraft_calibration

            self.calibration = spacecraft_calibration(sc, lv, coverage=opts.coverage, payload=opts.payload,
                                                      bound_rule=opts.bound_rule, options=opts)
        self.stats = LVAloneStatistics(sc, lv, dt, opts.tunings, coupling_tol=opts.coupling_tol, threads=threads)
        self.threads = self.stats.threads
        self._lv_alone = LVAloneIntegrator(lv, dt, payload=opts.payload, spacecraft=sc)
        self.reset()

    def reset(self) -> None:
        """Start over (a new event, or the stream looped)."""
        self._lv_alone.reset()
        self.stats.reset()
        self.transient_peak = np.zeros(self.sc.n_out)
        self.t_peak = np.full(self.sc.n_out, np.nan)
        self.n_response_samples = 0
        #: quantity -> running max |load| per channel, time of that peak (s), samples fed
        self.load_peak = {q: np.zeros(len(load_labels(self.sc, q))) for q in self.load_quantities}
        self.load_t_peak = {q: np.full(len(load_labels(self.sc, q)), np.nan) for q in self.load_quantities}
        self.n_load_samples = {q: 0 for q in self.load_quantities}

    @property
    def load_quantities(self) -> tuple:
        """The load quantities of this spacecraft: ``interface_force``, and ``member_load`` with member coefficients."""
        return ("interface_force",) + (("member_load",) if self.sc.member_coefficients is not None else ())

    @property
    def quantities(self) -> tuple:
        """Every quantity :meth:`table` gives for this spacecraft (``acceleration`` first)."""
        return ("acceleration",) + self.load_quantities

    def warm_up(self) -> None:
        """Run every code path once on a few zero samples, then :meth:`reset`.

        Output maps get built and compiled-kernel specialisations loaded now, so that the
        first real block is not delayed (the nodes call this at start-up).
        """
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "shorter than one period": expected for 3 samples
            self.update_force(np.zeros((3, self.lv.n_modes)))
            self.update_response(np.zeros((3, self.sc.n_out)), np.arange(3) * self.dt)
            for q in self.load_quantities:
                self.update_load(q, np.zeros((3, self.load_peak[q].size)), np.arange(3) * self.dt)
            b = self.bounds()
            for q in self.quantities:
                self.table(q, bounds=b)
        self.reset()

    @property
    def n_force_samples(self) -> int:
        """Modal-force samples fed to the LV-alone analysis."""
        return self.stats.n_samples

    def update_force(self, modal_force: Any) -> None:
        """Feed a block of LV modal forces (m, L), N."""
        F = np.asarray(modal_force, dtype=float)
        if F.ndim != 2 or F.shape[0] <= STATS_CHUNK:
            self.stats.update(*self._lv_alone.step(F))
            return
        # a long block in pieces (no (n, L) histories), checked whole first: nothing is fed from a bad block
        L = self.lv.n_modes
        if F.shape[1] != L:
            raise ValueError(f"modal_force: expected shape (n_steps, {L}), got {F.shape}")
        for s0 in range(0, F.shape[0], STATS_CHUNK):
            ok = np.isfinite(F[s0:s0 + STATS_CHUNK])
            if not ok.all():
                bad = np.argwhere(~ok)[0]
                raise ValueError(f"modal_force: contains NaN or Inf (first at sample {s0 + bad[0]}, mode {bad[1]})")
        for s0 in range(0, F.shape[0], STATS_CHUNK):
            self.stats.update(*self._lv_alone.step(F[s0:s0 + STATS_CHUNK]))

    def update_response(self, sc_acceleration: Any, times: Any = None) -> None:
        """Feed a block of coupled SC accelerations (m, n_out), m/s², in ``sc.labels`` order.

        ``times`` (m,), s, optional: the sample times, for the time of each peak (``t_peak``).
        """
        a = np.asarray(sc_acceleration, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.sc.n_out:
            raise ValueError(f"sc_acceleration: expected shape (m, {self.sc.n_out}), got {a.shape}")
        _running_peak(a, times, self.transient_peak, self.t_peak, "sc_acceleration")
        self.n_response_samples += a.shape[0]

    def update_load(self, quantity: str, values: Any, times: Any = None) -> None:
        """Feed a block of coupled loads (m, p): ``interface_force`` (Eq. 11, ``sc.interface_labels`` order) or
        ``member_load`` (Eq. 33, ``sc.member_labels`` order), N / N m; ``times`` (m,), s, optional."""
        if quantity not in self.load_quantities:
            raise ValueError(f"quantity: {quantity!r} is not a load of spacecraft {self.sc.name} "
                             f"(it has {', '.join(self.load_quantities)})")
        v = np.asarray(values, dtype=float)
        p = self.load_peak[quantity].size
        if v.ndim != 2 or v.shape[1] != p:
            raise ValueError(f"{quantity}: expected shape (m, {p}), got {v.shape}")
        _running_peak(v, times, self.load_peak[quantity], self.load_t_peak[quantity], quantity)
        self.n_load_samples[quantity] += v.shape[0]

    def bounds(self) -> GMSSBounds:
        """Current GMSS bounds from everything fed so far."""
        return bounds_from_statistics(self.stats, self.bound_options)

    def table(self, quantity: str = "acceleration", *, bounds: GMSSBounds | None = None) -> Table1:
        """Current summary of ``quantity`` (transient maxima so far beside the bounds).

        ``acceleration``: the Table-1 rows (:class:`Row`, g) of the summary DOFs; a load
        (``interface_force``, ``member_load``): one :class:`LoadRow` per channel (N / N m).
        ``bounds`` (from :meth:`bounds`) avoids computing them again for several quantities.
        """
        check_quantity(quantity)
        b = self.bounds() if bounds is None else bounds
        meta = {"tunings": list(map(float, self.stats.tunings)), **self.options, "payload": self.payload,
                "dt": self.dt, "n_steps": self.n_force_samples}
        tun = self.stats.tunings
        cal = None if self.calibration is None else self.calibration.get(quantity)
        if quantity == "acceleration":
            rows = build_table(self.sc.labels, self.dofs, self.transient_peak, b, self.bound_rule, cal)
            return Table1(rows=rows, bounds=b, transient_peak=self.transient_peak.copy(), bound_rule=self.bound_rule,
                          meta=meta, t_peak=self.t_peak.copy(),
                          governing=governing_tuning(tun, b.A_eq31, b.A_eq32, self.bound_rule), calibration=cal)
        if quantity not in self.load_quantities:
            raise ValueError(f"quantity: spacecraft {self.sc.name} has no {quantity.replace('_', ' ')}s "
                             "(no member_coefficients in its model)")
        e33, e34 = (b.F_I_eq33, b.F_I_eq34) if quantity == "interface_force" else (b.F_eq33, b.F_eq34)
        peak, t_peak = self.load_peak[quantity], self.load_t_peak[quantity]
        rows = build_load_table(quantity, load_labels(self.sc, quantity), load_units(self.sc, quantity), peak,
                                t_peak, e33, e34, tun, self.bound_rule, cal)
        meta["n_load_samples"] = self.n_load_samples[quantity]
        return Table1(rows=rows, bounds=b, transient_peak=peak.copy(), bound_rule=self.bound_rule, meta=meta,
                      quantity=quantity, t_peak=t_peak.copy(), governing=governing_tuning(tun, e34, e33,
                                                                                          self.bound_rule),
                      calibration=cal)

    def tables(self, quantities: Sequence[str] | None = None) -> dict:
        """quantity -> :meth:`table` for every quantity of this spacecraft (or those given), one bounds computation."""
        b = self.bounds()
        return {q: self.table(q, bounds=b) for q in (self.quantities if quantities is None else quantities)}

    def table_with_notes(self, quantity: str = "acceleration") -> tuple[Table1, list[str]]:
        """:meth:`table` and the texts of the warnings it raised (each once, in order), instead of warning."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            tbl = self.table(quantity)
        return tbl, list(dict.fromkeys(str(w.message) for w in caught))


def _running_peak(v: np.ndarray, times: Any, peak: np.ndarray, t_peak: np.ndarray, what: str) -> None:
    """Update ``peak`` (running max |v| per column) and ``t_peak`` (its time) in place from a block ``v`` (m, p)."""
    if not v.shape[0]:
        return
    k = np.argmax(np.abs(v), axis=0)
    blk = np.abs(v[k, np.arange(v.shape[1])])
    if times is not None:
        t = np.asarray(times, dtype=float)
        if t.shape != (v.shape[0],):
            raise ValueError(f"{what}: times have shape {t.shape}, expected ({v.shape[0]},)")
        new = blk > peak
        t_peak[new] = t[k[new]]
    np.maximum(peak, blk, out=peak)


# ============================================================== the offline driver
@dataclass
class OfflineRun:
    """Result of :func:`run_record`.

    Attributes
    ----------
    table : Table1
        The acceleration table (Table 1).
    sc_acceleration : (n, n_out) ndarray or None
        Coupled absolute accelerations (Eq. 30), m/s², ``sc.labels`` order (with
        ``keep_history``).
    system : CoupledSystem or None
        ``couple(lv, sc)`` (None when the transient peaks were given).
    warnings : list of warnings.WarningMessage
        Raised while the table was made (e.g. a record shorter than the lowest period).
    tables : dict
        quantity -> :class:`Table1` for every quantity run (``acceleration`` is :attr:`table`).
    histories : dict
        quantity -> (n, p) coupled history (with ``keep_history``): ``acceleration`` m/s²,
        ``interface_force`` (Eq. 11) and ``member_load`` (Eq. 33) N / N m.
    """

    table: Table1
    sc_acceleration: np.ndarray | None
    system: CoupledSystem | None
    warnings: list = field(default_factory=list)
    tables: dict = field(default_factory=dict)
    histories: dict = field(default_factory=dict)

    @property
    def notes(self) -> list[str]:
        """Texts of :attr:`warnings`, each once."""
        return list(dict.fromkeys(str(w.message) for w in self.warnings))


#: quantity -> recovery of the coupled transient block (``TransientResult``) for spacecraft 0.
_RECOVER: dict = {
    "acceleration": lambda res: res.sc_acceleration(0),
    "interface_force": lambda res: res.interface_force(0),
    "member_load": lambda res: res.member_loads(0),
}


def run_record(sc: Spacecraft, lv: LaunchVehicle, modal_force: Any, dt: float, options: BoundOptions | None = None,
               *, dofs: Any = None, t0: float = 0.0, block_size: int | None = None, keep_history: bool = False,
               progress: Callable[[int], None] | None = None, transient_peak: Any = None,
               quantities: Sequence[str] | str = ("acceleration",), threads: int = 1) -> OfflineRun:
    """Stream a whole force record through the coupled transient and the GMSS monitor.

    Per block: the LV-alone analysis (``update_force``), the coupled response of
    ``couple(lv, sc)`` (Eq. 12, data recovery Eqs. 30, 11, 33, exact first-order hold) and
    its running peaks (``update_response``, ``update_load``) — the same monitor the bounds
    node feeds.

    Parameters
    ----------
    sc, lv : Spacecraft, LaunchVehicle
    modal_force : (N, L) array_like
        LV modal forces F_ℓ(t), N, every ``dt`` s.
    dt : float
        s.
    options : BoundOptions, optional
    dofs : sequence of str or int, optional
        Output DOFs of the rows (see :func:`select_dofs`).
    t0 : float
        Time of the first sample, s.
    block_size : int, optional
        Samples per block (default: the whole record in one block).
    keep_history : bool
        Keep the coupled histories.
    progress : callable, optional
        Called with the number of samples of each block once it is done.
    transient_peak : (n_out,) array_like, optional
        Known coupled transient peaks (m/s²): no coupled transient is run (accelerations only).
    quantities : sequence of str or ``"all"``
        Quantities to tabulate (:data:`QUANTITIES`; ``acceleration`` always): ``"all"`` is
        every quantity the spacecraft has (member loads need member coefficients).
    threads : int
        Threads of the base-drive grid and of the coupled output recovery (default 1; the
        results do not depend on it).

    Returns
    -------
    OfflineRun
    """
    F = np.asarray(modal_force, dtype=float)
    mon = GMSSMonitor(sc, lv, dt, options=options, dofs=dofs, threads=threads)
    if isinstance(quantities, str):
        quantities = mon.quantities if quantities == "all" else (quantities,)
    qs = ["acceleration"] + [check_quantity(q) for q in quantities if q != "acceleration"]
    for q in qs[1:]:
        if q not in mon.load_quantities:
            raise ValueError(f"quantity: spacecraft {sc.name} has no {q.replace('_', ' ')}s "
                             "(no member_coefficients in its model)")
        if transient_peak is not None:
            raise ValueError(f"quantity: {q} needs the coupled transient (transient_peak given)")
    n = F.shape[0]
    step = n if block_size is None else int(block_size)
    hist: dict = {q: [] for q in qs}
    system = None
    if transient_peak is None:
        system = couple(lv, sc)
        integ = system.integrator(dt, t0=t0, threads=threads)
    for i in range(0, max(n, 1), max(step, 1)):
        block = F[i:i + step]
        mon.update_force(block)
        if transient_peak is None:
            res = integ.step(block)
            times = t0 + (i + np.arange(block.shape[0])) * dt
            for q in qs:
                v = _RECOVER[q](res)
                if q == "acceleration":
                    mon.update_response(v, times)
                else:
                    mon.update_load(q, v, times)
                if keep_history:
                    hist[q].append(v)
        if progress is not None:
            progress(block.shape[0])
    if transient_peak is not None:
        mon.update_response(np.asarray(transient_peak, dtype=float)[None, :])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tables = mon.tables(qs)
    histories = {}
    if keep_history:
        histories = {q: (np.vstack(v) if v else np.zeros((0, tables[q].transient_peak.size))) for q, v in hist.items()}
    return OfflineRun(table=tables["acceleration"], sc_acceleration=histories.get("acceleration"), system=system,
                      warnings=list(caught), tables=tables, histories=histories)


def table1(sc: Spacecraft, lv: LaunchVehicle, modal_force: Any, dt: float, *, dofs: Any = None,
           options: BoundOptions | None = None, tunings: Sequence[float] | None = None, method: str | None = None,
           weights: str | None = None, interface: str | None = None, payload: str | None = None,
           bound_rule: str | None = None, transient_peak: np.ndarray | None = None,
           coupling_tol: float | None = None, quantity: str = "acceleration", threads: int = 1,
           coverage: float | None = None) -> Table1:
    """Coupled transient peaks vs GMSS bounds at chosen SC DOFs (the paper's Table 1).

    Parameters
    ----------
    sc, lv : Spacecraft, LaunchVehicle
    modal_force : (N, L) array_like
        LV modal forces F_ℓ(t), N, every ``dt`` s.
    dofs : sequence of str or int, optional
        Output DOFs (labels like ``"n1_d1"`` or indices); default every node/DOF 1-3.
    options : BoundOptions, optional
        Every option at once; the keywords below replace its fields.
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
    quantity : {"acceleration", "interface_force", "member_load"}
        What the table compares (:data:`QUANTITIES`): the rows are :class:`Row` (g) for
        accelerations, :class:`LoadRow` (N / N m, every interface DOF or member) for loads.
    threads : int
        Threads of the bounds and the transient (see :func:`run_record`).
    coverage : {None, 0.95, 0.99}
        Calibrated design values beside the bounds (``BoundOptions.coverage``; None: as in ``options``).

    Notes
    -----
    :func:`run_record` on the whole record in one block: the same
    :class:`GMSSMonitor` as the bounds node.  Its warnings are raised again here.
    """
    opts = BoundOptions.from_keywords(options, tunings=tunings, method=method, weights=weights, interface=interface,
                                      payload=payload, bound_rule=bound_rule, coupling_tol=coupling_tol,
                                      coverage=coverage)
    run = run_record(sc, lv, modal_force, dt, opts, dofs=dofs, transient_peak=transient_peak,
                     quantities=(check_quantity(quantity),), threads=threads)
    for w in run.warnings:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return run.tables[quantity]
