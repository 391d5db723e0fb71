"""Streaming GMSS monitor, the Table-1 summary and the one offline driver.

:class:`GMSSMonitor` takes LV modal-force blocks (for the LV-alone analysis, v_0ℓ and
the W_sℓ weights) and coupled spacecraft-acceleration blocks (for the running
transient maxima), and gives at any time the current bounds and the Table-1
summary: for chosen spacecraft output DOFs the maximum absolute acceleration of the
exact coupled transient (Eq. 12, all modes, Eq. 30) beside the GMSS bound
(Eqs. 24-31/32, envelope over the tunings), both in g, with their ratio (the paper's
Table 1, one :class:`Row` per DOF).

:func:`run_record` is the offline driver: it streams a whole force record through
the coupled transient (``couple(lv, sc).integrator``) and the monitor.
:func:`table1` (one block) and :func:`gmss_ros.report.run_analysis` (blocks of any
size) both call it, so they give the same rows as the bounds node on the same data.
"""
from __future__ import annotations

import json
import re
import warnings
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from .bounds import G0, GMSSBounds, LVAloneStatistics, bounds_from_statistics
from .coupling import CoupledSystem, couple
from .launch_vehicle import LaunchVehicle
from .lv_alone import LVAloneIntegrator
from .options import BoundOptions, check_choice
from .spacecraft import Spacecraft

__all__ = ["GMSSMonitor", "OfflineRun", "Row", "Table1", "build_table", "design_bound", "parse_label",
           "run_record", "select_dofs", "table1"]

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


@dataclass(frozen=True, eq=False)
class Row(Mapping):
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
    """

    node: int | None
    dof: int | None
    label: str
    transient_g: float
    bound_g: float
    ratio: float
    eq31_g: float
    eq32_g: float

    #: Keys of the float fields.
    FLOAT_KEYS = ("transient_g", "bound_g", "ratio", "eq31_g", "eq32_g")

    def __getitem__(self, key: str) -> Any:
        if key not in _ROW_KEYS:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(_ROW_KEYS)

    def __len__(self) -> int:
        return len(_ROW_KEYS)

    def __repr__(self) -> str:
        return "Row(" + ", ".join(f"{k}={getattr(self, k)!r}" for k in _ROW_KEYS) + ")"

    def to_key_values(self) -> list[tuple[str, str]]:
        """(key, text) pairs for a ``diagnostic_msgs/KeyValue`` list: floats by ``repr`` (exact), None as ``""``."""
        return [(k, _kv_text(getattr(self, k))) for k in _ROW_KEYS]

    @classmethod
    def from_key_values(cls, items: Mapping[str, str] | Iterable[tuple[str, str]]) -> "Row":
        """The row from (key, text) pairs as written by :meth:`to_key_values` (other keys ignored).

        Raises
        ------
        ValueError
            A missing key or a value that is not a number.
        """
        kv = dict(items.items() if isinstance(items, Mapping) else items)
        missing = [k for k in _ROW_KEYS if k not in kv]
        if missing:
            raise ValueError(f"key values: missing key {missing[0]!r}")

        def integer(k: str) -> int | None:
            return int(kv[k]) if kv[k] else None

        try:
            return cls(node=integer("node"), dof=integer("dof"), label=str(kv["label"]),
                       **{k: float(kv[k]) for k in cls.FLOAT_KEYS})
        except ValueError as exc:
            raise ValueError(f"key values: {exc}") from None


_ROW_KEYS = tuple(f.name for f in fields(Row))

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
                bound_rule: str = "eq31") -> list[Row]:
    """Rows for the output DOF indices ``dofs`` (the shared row builder of offline and node use)."""
    design, e31, e32 = design_bound(bounds, bound_rule)
    rows = []
    for k in dofs:
        node, dof = parse_label(labels[k])
        tr = float(transient_peak[k]) / G0
        bd = float(design[k]) / G0
        rows.append(Row(node=node, dof=dof, label=labels[k], transient_g=tr, bound_g=bd,
                        ratio=bd / tr if tr > 0 else float("inf"),
                        eq31_g=float(e31[k]) / G0, eq32_g=float(e32[k]) / G0))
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
        ``bound_rule`` and ``coupling_tol`` replace its fields (see
        :class:`~gmss_ros.dynamics.options.BoundOptions`).
    dofs : sequence of str or int, optional
        Output DOFs of the summary (default every node/DOF 1-3).
    """

    def __init__(self, sc: Spacecraft, lv: LaunchVehicle, dt: float, *, options: BoundOptions | None = None,
                 tunings: Sequence[float] | None = None, method: str | None = None, weights: str | None = None,
                 interface: str | None = None, payload: str | None = None, dofs: Any = None,
                 bound_rule: str | None = None, coupling_tol: float | None = None) -> None:
        opts = BoundOptions.from_keywords(options, tunings=tunings, method=method, weights=weights,
                                          interface=interface, payload=payload, bound_rule=bound_rule,
                                          coupling_tol=coupling_tol)
        self.sc, self.lv, self.dt = sc, lv, float(dt)
        self.bound_options = opts
        self.options = {"method": opts.method, "weights": opts.weights, "interface": opts.interface}
        self.payload = opts.payload
        self.bound_rule = opts.bound_rule
        self.dofs = select_dofs(sc, dofs)
        self.stats = LVAloneStatistics(sc, lv, dt, opts.tunings, coupling_tol=opts.coupling_tol)
        self._lv_alone = LVAloneIntegrator(lv, dt, payload=opts.payload, spacecraft=sc)
        self.reset()

    def reset(self) -> None:
        """Start over (a new event, or the stream looped)."""
        self._lv_alone.reset()
        self.stats.reset()
        self.transient_peak = np.zeros(self.sc.n_out)
        self.n_response_samples = 0

    def warm_up(self) -> None:
        """Run every code path once on a few zero samples, then :meth:`reset`.

        Output maps get built and compiled-kernel specialisations loaded now, so that the
        first real block is not delayed (the nodes call this at start-up).
        """
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "shorter than one period": expected for 3 samples
            self.update_force(np.zeros((3, self.lv.n_modes)))
            self.update_response(np.zeros((3, self.sc.n_out)))
            self.table()
        self.reset()

    @property
    def n_force_samples(self) -> int:
        """Modal-force samples fed to the LV-alone analysis."""
        return self.stats.n_samples

    def update_force(self, modal_force: Any) -> None:
        """Feed a block of LV modal forces (m, L), N."""
        self.stats.update(*self._lv_alone.step(modal_force))

    def update_response(self, sc_acceleration: Any) -> None:
        """Feed a block of coupled SC accelerations (m, n_out), m/s², in ``sc.labels`` order."""
        a = np.asarray(sc_acceleration, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.sc.n_out:
            raise ValueError(f"sc_acceleration: expected shape (m, {self.sc.n_out}), got {a.shape}")
        if a.shape[0]:
            self.transient_peak = np.maximum(self.transient_peak, np.abs(a).max(axis=0))
        self.n_response_samples += a.shape[0]

    def bounds(self) -> GMSSBounds:
        """Current GMSS bounds from everything fed so far."""
        return bounds_from_statistics(self.stats, self.bound_options)

    def table(self) -> Table1:
        """Current Table-1 summary (transient maxima so far beside the bounds)."""
        b = self.bounds()
        rows = build_table(self.sc.labels, self.dofs, self.transient_peak, b, self.bound_rule)
        return Table1(rows=rows, bounds=b, transient_peak=self.transient_peak.copy(), bound_rule=self.bound_rule,
                      meta={"tunings": list(map(float, self.stats.tunings)), **self.options, "payload": self.payload,
                            "dt": self.dt, "n_steps": self.n_force_samples})

    def table_with_notes(self) -> tuple[Table1, list[str]]:
        """:meth:`table` and the texts of the warnings it raised (each once, in order), instead of warning."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            tbl = self.table()
        return tbl, list(dict.fromkeys(str(w.message) for w in caught))


# ============================================================== the offline driver
@dataclass
class OfflineRun:
    """Result of :func:`run_record`.

    Attributes
    ----------
    table : Table1
    sc_acceleration : (n, n_out) ndarray or None
        Coupled absolute accelerations (Eq. 30), m/s², ``sc.labels`` order (with
        ``keep_history``).
    system : CoupledSystem or None
        ``couple(lv, sc)`` (None when the transient peaks were given).
    warnings : list of warnings.WarningMessage
        Raised while the table was made (e.g. a record shorter than the lowest period).
    """

    table: Table1
    sc_acceleration: np.ndarray | None
    system: CoupledSystem | None
    warnings: list = field(default_factory=list)

    @property
    def notes(self) -> list[str]:
        """Texts of :attr:`warnings`, each once."""
        return list(dict.fromkeys(str(w.message) for w in self.warnings))


def run_record(sc: Spacecraft, lv: LaunchVehicle, modal_force: Any, dt: float, options: BoundOptions | None = None,
               *, dofs: Any = None, t0: float = 0.0, block_size: int | None = None, keep_history: bool = False,
               progress: Callable[[int], None] | None = None, transient_peak: Any = None) -> OfflineRun:
    """Stream a whole force record through the coupled transient and the GMSS monitor.

    Per block: the LV-alone analysis (``update_force``), the coupled response of
    ``couple(lv, sc)`` (Eq. 12, data recovery Eq. 30, exact first-order hold) and its
    running peaks (``update_response``) — the same monitor the bounds node feeds.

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
        Keep the coupled accelerations.
    progress : callable, optional
        Called with the number of samples of each block once it is done.
    transient_peak : (n_out,) array_like, optional
        Known coupled transient peaks (m/s²): no coupled transient is run.

    Returns
    -------
    OfflineRun
    """
    F = np.asarray(modal_force, dtype=float)
    mon = GMSSMonitor(sc, lv, dt, options=options, dofs=dofs)
    n = F.shape[0]
    step = n if block_size is None else int(block_size)
    acc: list = []
    system = None
    if transient_peak is None:
        system = couple(lv, sc)
        integ = system.integrator(dt, t0=t0)
    for i in range(0, max(n, 1), max(step, 1)):
        block = F[i:i + step]
        mon.update_force(block)
        if transient_peak is None:
            a = integ.step(block).sc_acceleration(0)
            mon.update_response(a)
            if keep_history:
                acc.append(a)
        if progress is not None:
            progress(block.shape[0])
    if transient_peak is not None:
        mon.update_response(np.asarray(transient_peak, dtype=float)[None, :])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = mon.table()
    history = (np.vstack(acc) if acc else np.zeros((0, sc.n_out))) if keep_history else None
    return OfflineRun(table=table, sc_acceleration=history, system=system, warnings=list(caught))


def table1(sc: Spacecraft, lv: LaunchVehicle, modal_force: Any, dt: float, *, dofs: Any = None,
           options: BoundOptions | None = None, tunings: Sequence[float] | None = None, method: str | None = None,
           weights: str | None = None, interface: str | None = None, payload: str | None = None,
           bound_rule: str | None = None, transient_peak: np.ndarray | None = None,
           coupling_tol: float | None = None) -> Table1:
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

    Notes
    -----
    :func:`run_record` on the whole record in one block: the same
    :class:`GMSSMonitor` as the bounds node.  Its warnings are raised again here.
    """
    opts = BoundOptions.from_keywords(options, tunings=tunings, method=method, weights=weights, interface=interface,
                                      payload=payload, bound_rule=bound_rule, coupling_tol=coupling_tol)
    run = run_record(sc, lv, modal_force, dt, opts, dofs=dofs, transient_peak=transient_peak)
    for w in run.warnings:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return run.table
