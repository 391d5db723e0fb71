"""Offline GMSS analysis of a force record (``gmss table1``, ``gmss report``).

:func:`run_analysis` streams a force record (LV modal forces, N, uniform time step)
block by block through the coupled spacecraft/launch-vehicle transient (Eq. 12, data
recovery Eq. 30) and the streaming GMSS monitor (LV-alone analysis, Eqs. 14-31/32),
with the offline driver :func:`gmss_ros.dynamics.monitor.run_record` that
:func:`gmss_ros.dynamics.table1` also uses, and returns the Table-1 comparison
together with the spacecraft acceleration histories.

Units: SI (N, m/s², s, Hz); the rows are in g (:data:`gmss_ros.dynamics.G0`).

Never a row from numbers that overflowed
----------------------------------------
:func:`run_analysis` is the one offline driver of ``gmss table1``, ``gmss report`` and the campaign's cases,
so the guard against a load that cannot be trusted is here, in two parts:

1. the **input**: the force-bag rule's value check (:func:`gmss_ros.io.force_bag_rules.check_values`: finite,
   ``|F| <= VALUE_LIMIT``) on the modal and physical forces, the same rule and wording as make-bag, the bag
   reader and the nodes;
2. the **computation**: the transient, the bounds and the tables run with numpy's floating-point errors
   (overflow, invalid, divide by zero) trapped instead of printed: any of them, or any non-finite transient
   peak, bound, table value or history at the end (the numba kernels do not report floating-point errors;
   a non-finite value propagates into their results, which are checked), is a :class:`NonFiniteResult`
   (a ``ValueError``: one line, exit 2) and no row is returned.  Underflow (to zero, by design in the
   exponential maps of the integrator) is ignored.

The input rule alone cannot promise finite results for every model (a bound multiplies and squares modal
quantities), and a check of the results alone would name no cause; together: a clear reason for absurd
input, and no silently wrong row for anything else.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

if TYPE_CHECKING:
    from gmss_ros.dynamics.options import BoundOptions

#: Output DOFs of the paper's Table 1 (nodes 1-3, DOFs 1-3), in its row order.
PAPER_LABELS: tuple = tuple(f"n{n}_d{d}" for n in (1, 2, 3) for d in (1, 2, 3))

#: The paper's Table 1 (g): label -> (transient, shock spectra).  For reference only: the
#: shipped Galileo example is a re-creation, not the paper's model, so its numbers differ.
PAPER_TABLE1: dict = dict(zip(PAPER_LABELS, zip(
    (1.80, 0.33, 0.33, 1.78, 0.21, 0.25, 1.83, 0.39, 0.43),
    (2.30, 1.03, 1.02, 1.93, 0.70, 1.29, 2.89, 0.74, 1.26))))

#: Default samples per block of the offline stream (fastest measured on the Galileo example).
DEFAULT_BLOCK = 1000


class NonFiniteResult(ValueError):
    """The offline analysis met a non-finite or overflowing value: no row is shown (module docstring)."""


class _FloatTrap:
    """numpy ``errstate(call=...)`` target: remembers the first floating-point error and where it happened."""

    def __init__(self) -> None:
        self.first: str | None = None
        self.count = 0

    def __call__(self, kind: str, flag: int) -> None:
        self.count += 1
        if self.first is None:
            import traceback
            from pathlib import PurePath

            ours = [f for f in traceback.extract_stack()[:-1] if "gmss_ros" in PurePath(f.filename).parts]
            if ours:
                parts = PurePath(ours[-1].filename).parts
                module = "/".join(parts[len(parts) - 1 - parts[::-1].index("gmss_ros") + 1:])
                self.first = f"{kind} in {module}:{ours[-1].lineno} ({ours[-1].name})"
            else:
                self.first = kind


def _non_finite_results(run: Any) -> str | None:
    """What is not finite in an :class:`~gmss_ros.dynamics.monitor.OfflineRun` (``None``: everything is)."""
    for q, tb in run.tables.items():
        peak = np.asarray(tb.transient_peak, dtype=float)
        if not np.all(np.isfinite(peak)):
            return f"the {q.replace('_', ' ')} transient peak is {peak[~np.isfinite(peak)][0]}"
        for r in tb.rows:
            for k, v in dict(r).items():
                if k == "ratio" or not isinstance(v, (float, np.floating)):
                    continue  # a ratio is inf for a zero transient, by definition
                if not np.isfinite(v):
                    return f"the {q.replace('_', ' ')} row {r['label']} has {k} = {v}"
    for q, h in run.histories.items():
        if h is not None and h.size and not np.all(np.isfinite(h)):
            return f"the coupled {q.replace('_', ' ')} history is not finite"
    return None


@dataclass
class Analysis:
    """Result of :func:`run_analysis`: inputs, coupled response and the Table-1 comparison.

    Attributes
    ----------
    spacecraft, launch_vehicle : Spacecraft, LaunchVehicle
    times : (n,) ndarray
        Sample times, s (uniform step ``dt``).
    modal_force : (n, L) ndarray
        LV modal forces F_ℓ, N.
    modal_channels : list of str
        L names of the modal-force columns.
    physical_force : (n, n_J) ndarray or None
        Physical forces F_J, N, when known.
    physical_channels : list of str or None
    sc_acceleration : (n, n_out) ndarray or None
        Coupled absolute accelerations at every spacecraft output DOF (Eq. 30), m/s²,
        columns in ``spacecraft.labels`` order (None with ``keep_history=False``).
    table : Table1
        Transient peaks beside the GMSS bounds (:class:`gmss_ros.dynamics.Table1`).
    coupled_hz : (n_dof,) ndarray
        Coupled-system natural frequencies, Hz, ascending.
    source : str
        Where the forces came from (bag path or event file), for titles and reports.
    model_files : dict
        Model role -> file path (as given), for the report.
    warnings : list of str
        Warnings raised by the analysis (e.g. a record shorter than the lowest LV period).
    tables : dict
        quantity -> :class:`Table1` of every quantity analysed (``acceleration`` is
        :attr:`table`; ``interface_force``, ``member_load``: N / N m).
    histories : dict
        quantity -> (n, p) coupled load history (``interface_force`` Eq. 11, ``member_load``
        Eq. 33), N / N m (with ``keep_history``).
    paper : bool
        The record is the shipped example: the paper's Table-1 columns are shown beside it
        (never beside a user's own event).
    """

    spacecraft: Any
    launch_vehicle: Any
    times: np.ndarray
    modal_force: np.ndarray
    modal_channels: list
    physical_force: np.ndarray | None
    physical_channels: list | None
    sc_acceleration: np.ndarray | None
    table: Any
    coupled_hz: np.ndarray
    source: str = ""
    model_files: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    tables: dict = field(default_factory=dict)
    histories: dict = field(default_factory=dict)
    paper: bool = False

    @property
    def load_quantities(self) -> list:
        """The load quantities analysed (``interface_force``, ``member_load``), in that order."""
        return [q for q in ("interface_force", "member_load") if q in self.tables]

    @property
    def dt(self) -> float:
        """Sample interval, s."""
        return float(self.table.meta["dt"])

    @property
    def sample_rate(self) -> float:
        """Sample rate, Hz."""
        return 1.0 / self.dt

    @property
    def dof_indices(self) -> list:
        """Output-DOF indices (columns of :attr:`sc_acceleration`) of the table rows."""
        return [self.spacecraft.labels.index(r["label"]) for r in self.table.rows]


def resolve_dofs(sc: Any, dofs: Any = "paper") -> Any:
    """Output DOFs for the comparison.

    Parameters
    ----------
    sc : Spacecraft
    dofs : "paper", "all", sequence of str, or None
        ``"paper"``: nodes 1-3, DOFs 1-3 (the paper's Table 1) when the model has those
        labels, otherwise every ``n<node>_d<1..3>``; ``"all"`` or None: every
        ``n<node>_d<1..3>`` label; a sequence: those labels.

    Returns
    -------
    list of str or None
        Labels, or None for the :func:`gmss_ros.dynamics.table1` default.

    Raises
    ------
    ValueError
        A label the spacecraft does not have.
    """
    if dofs is None or (isinstance(dofs, str) and dofs == "all"):
        return None
    if isinstance(dofs, str) and dofs == "paper":
        return list(PAPER_LABELS) if all(lab in sc.labels for lab in PAPER_LABELS) else None
    if isinstance(dofs, str):
        dofs = [d.strip() for d in dofs.split(",") if d.strip()]
    out = []
    for d in dofs:
        if d not in sc.labels:
            shown = ", ".join(sc.labels[:12]) + (", ..." if len(sc.labels) > 12 else "")
            raise ValueError(f"dofs: spacecraft {sc.name} has no output DOF {d!r} (it has {shown})")
        out.append(d)
    if not out:
        raise ValueError("dofs: empty list of output DOFs")
    return out


def _uniform_dt(times: np.ndarray, source: str) -> float:
    if times.ndim != 1 or times.size < 2:
        raise ValueError(f"{source}: needs at least 2 samples, got {times.size}")
    dt = float(times[-1] - times[0]) / (times.size - 1)
    steps = np.diff(times)
    if not dt > 0 or np.max(np.abs(steps - dt)) > 1e-3 * dt:
        k = int(np.argmax(np.abs(steps - dt)))
        raise ValueError(f"{source}: times are not uniformly sampled (step {k + 1} is {steps[k]:.6g} s, mean "
                         f"{dt:.6g} s); the analysis needs a constant time step: resample the record")
    return dt


def run_analysis(sc: Any, lv: Any, times: Any, modal_force: Any, *, modal_channels: Sequence[str] | None = None,
                 physical_force: Any = None, physical_channels: Sequence[str] | None = None,
                 dofs: Any = "paper", options: BoundOptions | None = None, tunings: Sequence[float] | None = None,
                 method: str | None = None, bound_rule: str | None = None, keep_history: bool = True,
                 block_size: int = DEFAULT_BLOCK,
                 progress: Callable[[int], None] | None = None, source: str = "forces",
                 model_files: Mapping[str, str] | None = None, quantities: Sequence[str] | str = "all",
                 paper: bool = False) -> Analysis:
    """Coupled transient and GMSS bounds of one force record, streamed block by block.

    The offline driver :func:`gmss_ros.dynamics.monitor.run_record` in blocks of
    ``block_size`` samples: the same :class:`gmss_ros.dynamics.GMSSMonitor` as the
    bounds node, with the coupled response from the streaming integrator of
    ``couple(lv, sc)``; the rows equal :func:`gmss_ros.dynamics.table1` on the whole
    record (to round-off).

    Parameters
    ----------
    sc, lv : Spacecraft, LaunchVehicle
    times : (n,) array_like
        Sample times, s, uniform step.
    modal_force : (n, L) array_like
        LV modal forces F_ℓ, N; L = ``lv.n_modes``.
    modal_channels : sequence of str, optional
        Names of the L columns (default the LV mode labels).
    physical_force : (n, n_J) array_like, optional
        Physical forces F_J, N (plotted in the report only).
    physical_channels : sequence of str, optional
    dofs : see :func:`resolve_dofs`
    options : BoundOptions, optional
        Every GMSS option at once (default :class:`BoundOptions()`).
    tunings, method, bound_rule
        Replace those fields of ``options`` (see :func:`gmss_ros.dynamics.table1`).
    keep_history : bool
        Keep the acceleration histories (needed by :func:`write_report`).
    block_size : int
        Samples per streamed block.
    progress : callable, optional
        Called with the number of samples of each block once it is done.
    source : str
        Name of the record, used in error messages and titles.
    model_files : mapping, optional
        Model role -> path, stored for the report.
    quantities : sequence of str or "all"
        Quantities tabulated (see :func:`gmss_ros.dynamics.monitor.run_record`): default
        every one the spacecraft has (accelerations, interface forces, member loads).
    paper : bool
        The record is the shipped example (the paper's columns are shown beside it).

    Returns
    -------
    Analysis

    Raises
    ------
    ValueError
        Shapes that do not match the models, non-uniform samples, forces the force-bag rule refuses
        (non-finite, ``|F| > VALUE_LIMIT``), bad options (method, tunings, dofs);
        :class:`NonFiniteResult` when the analysis itself overflowed (module docstring).
    """
    t = np.asarray(times, dtype=float)
    F = np.asarray(modal_force, dtype=float)
    if F.ndim != 2 or F.shape[0] != t.shape[0]:
        raise ValueError(f"{source}: modal forces have shape {F.shape}, expected ({t.shape[0]}, L)")
    if F.shape[1] != lv.n_modes:
        raise ValueError(f"{source}: {F.shape[1]} modal-force channels but launch vehicle {lv.name} has "
                         f"{lv.n_modes} modes (the record was made for other models: give them with "
                         "--params or --sc/--lv)")
    from gmss_ros.io import force_bag_rules as rules

    mch = list(modal_channels) if modal_channels is not None else (
        list(lv.mode_labels) if lv.mode_labels else [f"mode_{k + 1}" for k in range(lv.n_modes)])
    rules.check_values(t, F, mch, source=f"{source}: modal force")  # the force-bag rule (finite, <= VALUE_LIMIT)
    phys = None if physical_force is None else np.asarray(physical_force, dtype=float)
    if phys is not None:
        rules.check_values(t, phys, list(physical_channels or []), source=f"{source}: force")
    dt = _uniform_dt(t, source)
    from gmss_ros.dynamics.monitor import run_record
    from gmss_ros.dynamics.options import BoundOptions

    labels = resolve_dofs(sc, dofs)
    opts = BoundOptions.from_keywords(options, tunings=tunings, method=method, bound_rule=bound_rule)
    trap = _FloatTrap()
    try:
        with np.errstate(over="call", invalid="call", divide="call", under="ignore", call=trap):
            run = run_record(sc, lv, F, dt, opts, dofs=labels, t0=float(t[0]), block_size=int(block_size),
                             keep_history=keep_history, progress=progress, quantities=quantities)
    except ValueError as exc:
        if trap.first is None:
            raise
        # a check inside the analysis met what an earlier floating-point error left: say that, it is the cause
        raise NonFiniteResult(f"{source}: the analysis is not finite (floating-point {trap.first}, then: "
                              f"{' '.join(str(exc).split())}); no load is shown from numbers that overflowed; "
                              "check the record's time step, magnitude and units and the models") from None
    bad = _non_finite_results(run)
    if trap.first is not None or bad is not None:
        what = f"floating-point {trap.first}" + (f" ({trap.count} in all)" if trap.count > 1 else "") \
            if trap.first is not None else bad
        raise NonFiniteResult(
            f"{source}: the analysis is not finite ({what}; largest |modal force| {float(np.max(np.abs(F))):.3g} N): "
            "no load is shown from numbers that overflowed; check the record's magnitude and units and the models")
    table = run.table
    for tb in run.tables.values():
        tb.meta["t_start_s"] = float(t[0])
        tb.meta["duration_s"] = float(t[-1] - t[0])
    return Analysis(
        spacecraft=sc, launch_vehicle=lv, times=t, modal_force=F, modal_channels=mch,
        physical_force=phys, physical_channels=None if physical_channels is None else list(physical_channels),
        sc_acceleration=run.sc_acceleration, table=table,
        coupled_hz=np.sort(run.system.frequencies_hz()), source=source, model_files=dict(model_files or {}),
        warnings=run.notes, tables=run.tables,
        histories={q: h for q, h in run.histories.items() if q != "acceleration"}, paper=bool(paper))


#: How a verdict line names the outputs of a quantity (singular, plural).
_OUTPUT_NAMES = {"acceleration": ("acceleration", "accelerations"),
                 "interface_force": ("interface force", "interface forces"),
                 "member_load": ("member load", "member loads")}
#: Outputs listed by name in a verdict clause (the rest are counted).
_VERDICT_LIST = 8


def _count(n: int, quantity: str) -> str:
    one, many = _OUTPUT_NAMES[quantity]
    return f"{n} {one if n == 1 else many}"


def verdict_line(a: Analysis, quantity: str | None = "acceleration", design_limit_g: float = 0.0) -> str:
    """The verdict line of ``gmss table1`` / ``gmss report`` (and the report page): the worst level over **every**
    output.

    The level of each output is the bounds node's (:func:`gmss_ros.dynamics.monitor.summary_levels`: every
    ``n<node>_d1..3`` acceleration, whatever ``--dofs`` shows, with ``design_limit_g``, and every interface force
    and member load of ``a.tables``), so ``table1`` and the node agree on the same bag and options.  The outputs
    that are not OK are named, those not in the table shown with the ``gmss table1`` option that shows them.
    ``quantity``: the table printed above the line (its ratio span is appended), None for none (the report).
    """
    from gmss_ros.dynamics.monitor import shown_ratio, summary_levels, worst_level

    levels = summary_levels(a.spacecraft, a.tables, design_limit_g)
    shown = set()
    if quantity is not None:
        shown = {(quantity, r["label"]) for r in a.tables.get(quantity, a.table).rows}
    n = len(levels)
    per_q = {q: sum(1 for x in levels if x.quantity == q) for q in _OUTPUT_NAMES}
    worst = worst_level(x.level for x in levels)
    cov = a.table.coverage
    if worst == "ok" and cov is not None:
        text = (f"OK: calibrated value ({cov:.0%} coverage) >= transient at all {n} outputs ("
                + ", ".join(_count(k, q) for q, k in per_q.items() if k) + ")")
    elif worst == "ok":
        text = (f"OK: bound >= transient at all {n} outputs ("
                + ", ".join(_count(k, q) for q, k in per_q.items() if k) + ")")
    else:
        clauses = []
        for why, what in (("non_finite", "transient or bound not finite"),
                          ("design_limit", f"transient above the design limit {design_limit_g:g} g"),
                          ("exceeds_bound", "bound < transient"),
                          ("exceeds_calibrated", f"calibrated value ({cov or 0:.0%} coverage) < transient"),
                          ("no_calibrated_value", f"no calibrated value at {cov or 0:.0%} coverage (class not "
                                                  "calibrated; bound >= transient)")):
            bad = [x for x in levels if x.why == why]
            if not bad:
                continue
            groups, budget = [], _VERDICT_LIST  # keep the line readable: the first ones by name, then a count
            for q in sorted(_OUTPUT_NAMES, key=lambda q: q != quantity):  # the table shown first
                labs = [x.label for x in bad if x.quantity == q]
                if labs and budget > 0:
                    groups.append(f"{_OUTPUT_NAMES[q][1 if len(labs) > 1 else 0]} " + ", ".join(labs[:budget]))
                    budget -= len(labs[:budget])
            names = ", ".join(groups)
            if len(bad) > _VERDICT_LIST:
                names += f", ... ({len(bad) - _VERDICT_LIST} more)"
            hidden = [x for x in bad if (x.quantity, x.label) not in shown]
            hint = ""
            if hidden and quantity is not None:
                how = sorted({"--dofs all" if x.quantity == "acceleration" else f"--quantity {x.quantity}"
                              for x in hidden})
                who = "" if len(hidden) == len(bad) else f"{len(hidden)} of them "
                hint = (f" ({who}not in the table above: {' / '.join(how)} show{'s' if len(how) == 1 else ''} "
                        f"{'it' if len(hidden) == 1 else 'them'})")
            clauses.append(f"{what} at {len(bad)} of {n} outputs: {names}{hint}")
        text = f"{worst.upper()}: " + "; ".join(clauses)
    if quantity is not None:
        tbl = a.tables.get(quantity, a.table)
        what = {"acceleration": "DOFs", "interface_force": "interface DOFs", "member_load": "members"}[quantity]
        ratios = [v for v in (shown_ratio(r, tbl.ratio_floor) for r in tbl.rows) if v is not None]
        if ratios:
            text += f"; the {len(tbl.rows)} {what} shown: ratio {min(ratios):.2f} to {max(ratios):.2f}"
    return text


def envelope_defaults() -> dict:
    """The bounds node's SRS parameters (``srs_q``, ``srs_f_min``, ``srs_f_max``, ``srs_points_per_octave``)
    from its parameter table: the report plots the same range and grid as ``/gmss/envelope``."""
    from gmss_ros.nodes.params import BOUNDS  # standard library only (no rclpy)

    return {p.name: p.default for p in BOUNDS.parameters if p.name.startswith("srs_")}


def srs_frequencies(f_lo: float | None = None, f_hi: float | None = None, per_octave: int | None = None,
                    sample_rate: float | None = None) -> np.ndarray:
    """Natural frequencies ``f_lo * 2**(k/per_octave)`` up to ``f_hi`` (``f_hi`` included), Hz.

    Defaults: the bounds node's ``srs_f_min``, ``srs_f_max``, ``srs_points_per_octave``
    (0.5-500 Hz, 1/6 octave: the ``/gmss/envelope`` grid, :func:`gmss_ros.dynamics.srs.srs_grid`,
    reaching below the lowest coupled mode of the example, 0.73 Hz); with ``sample_rate``
    the frequencies at or above 0.45 x the sample rate are dropped, as the node does.
    """
    from gmss_ros.dynamics.srs import srs_grid

    d = envelope_defaults()
    return srs_grid(d["srs_f_min"] if f_lo is None else f_lo, d["srs_f_max"] if f_hi is None else f_hi,
                    d["srs_points_per_octave"] if per_octave is None else per_octave, sample_rate)


@dataclass
class SpecCurve:
    """A user's SRS specification: level against natural frequency (``gmss report --spec FILE``).

    Attributes
    ----------
    freq : (k,) ndarray
        Hz, strictly increasing.
    level : (k,) ndarray
        m/s² (a file whose level column is named in g is converted).
    source : str
        File name, for messages.
    """

    freq: np.ndarray
    level: np.ndarray
    source: str = "spec"

    def at(self, f: Any) -> np.ndarray:
        """The level at ``f`` (Hz), log-log interpolated; NaN outside the spec's frequency range."""
        f = np.asarray(f, dtype=float)
        out = np.full(f.shape, np.nan)
        inside = (f >= self.freq[0] * (1 - 1e-12)) & (f <= self.freq[-1] * (1 + 1e-12))
        out[inside] = np.exp(np.interp(np.log(f[inside]), np.log(self.freq), np.log(self.level)))
        return out


def read_spec(path: Any) -> SpecCurve:
    """Read a spec curve CSV: two columns, frequency (Hz) and level; an optional header line.

    The level is in m/s² (the unit of ``/gmss/envelope`` and of the report's SRS), or in g
    when the header names it so (``level_g``, ``g``, ``level [g]``).

    Raises
    ------
    ValueError
        One line naming the file (and the line) and what is wrong: not two numeric columns,
        fewer than 2 points, frequencies not positive and increasing, levels not positive.
    """
    import csv
    import re

    from gmss_ros.dynamics.bounds import G0

    p = str(path)
    try:
        with open(p, newline="", encoding="utf-8") as fh:
            lines = [ln for ln in fh.read().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as exc:
        raise ValueError(f"{p}: cannot read the spec file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{p}: not a text CSV file") from None
    rows = list(csv.reader(lines))
    scale = 1.0
    if rows:
        try:
            [float(x) for x in rows[0][:2]]
        except ValueError:
            head = [h.strip().lower() for h in rows[0]]
            if len(head) >= 2 and re.search(r"(^|[_\s\[(])g([\])\s]|$)", head[1]):
                scale = G0
            rows = rows[1:]
    f, lev = [], []
    for k, r in enumerate(rows, start=1):
        if len(r) < 2:
            raise ValueError(f"{p}: data line {k}: expected 2 columns (frequency_hz, level), got {len(r)}")
        try:
            f.append(float(r[0]))
            lev.append(float(r[1]))
        except ValueError:
            raise ValueError(f"{p}: data line {k}: not numbers: {','.join(r)[:60]!r}") from None
    f_a, l_a = np.asarray(f), np.asarray(lev) * scale
    if f_a.size < 2:
        raise ValueError(f"{p}: needs at least 2 points (frequency_hz, level), got {f_a.size}")
    if not (np.all(np.isfinite(f_a)) and np.all(f_a > 0) and np.all(np.diff(f_a) > 0)):
        raise ValueError(f"{p}: frequencies must be positive, finite and strictly increasing")
    if not (np.all(np.isfinite(l_a)) and np.all(l_a > 0)):
        raise ValueError(f"{p}: levels must be positive and finite")
    return SpecCurve(f_a, l_a, p)


def spec_exceedance(spec: SpecCurve, freq: np.ndarray, srs_values: np.ndarray, labels: Sequence[str]) -> list:
    """Per SRS column: where it exceeds the spec (at the SRS frequencies inside the spec's range).

    Returns
    -------
    list of dict
        ``label``, ``worst_ratio`` (max SRS / spec), ``at_hz`` (its frequency), ``exceeds``
        (bool), ``n_exceed`` (frequencies above the spec), ``n_checked``.
    """
    lev = spec.at(freq)
    inside = np.isfinite(lev)
    out = []
    for k, lab in enumerate(labels):
        if not inside.any():
            out.append({"label": lab, "worst_ratio": None, "at_hz": None, "exceeds": False, "n_exceed": 0,
                        "n_checked": 0})
            continue
        ratio = srs_values[inside, k] / lev[inside]
        j = int(np.argmax(ratio))
        out.append({"label": lab, "worst_ratio": float(ratio[j]), "at_hz": float(freq[inside][j]),
                    "exceeds": bool(ratio[j] > 1.0), "n_exceed": int(np.sum(ratio > 1.0)),
                    "n_checked": int(inside.sum())})
    return out


def srs_envelopes(analysis: Analysis, freq: Any = None, Q: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Maximax absolute-acceleration SRS of the table's output DOFs.

    Parameters
    ----------
    analysis : Analysis
        With acceleration histories.
    freq : array_like, optional
        Hz; default :func:`srs_frequencies` (the ``/gmss/envelope`` grid, 0.5-500 Hz, 1/6
        octave, capped below 0.45 x the sample rate).
    Q : float
        Amplification (zeta = 1/(2Q)).

    Returns
    -------
    freq : (F,) ndarray
        Hz.
    srs : (F, n_rows) ndarray
        m/s², columns in the order of ``analysis.table.rows``.
    """
    from gmss_ros.dynamics.srs import srs

    if analysis.sc_acceleration is None:
        raise ValueError("analysis: no acceleration histories (run_analysis(keep_history=True))")
    f = srs_frequencies(sample_rate=analysis.sample_rate) if freq is None else np.asarray(freq, dtype=float)
    f = f[f < 0.5 * analysis.sample_rate * (1 - 1e-9)]
    acc = analysis.sc_acceleration[:, analysis.dof_indices]
    return f, np.asarray(srs(acc, analysis.sample_rate, f, Q))


