"""Offline GMSS analysis of a force record and its HTML report (``gmss table1``, ``gmss report``).

:func:`run_analysis` streams a force record (LV modal forces, N, uniform time step)
block by block through the coupled spacecraft/launch-vehicle transient (Eq. 12, data
recovery Eq. 30) and the streaming GMSS monitor (LV-alone analysis, Eqs. 14-31/32),
exactly as the ROS nodes do, and returns the Table-1 comparison together with the
spacecraft acceleration histories.  :func:`write_report` turns that into a
self-contained ``index.html`` with PNG figures (force histories, accelerations against
their GMSS bounds, shock response spectra, the Table-1 chart with the paper's values for
reference, the coupled-mode table and a model summary).

Units: SI inside (N, m/s², s, Hz); tables and figures show accelerations in g
(:data:`gmss_ros.dynamics.G0`) and forces in MN, kN or N as their size suits.
"""
from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

__all__ = [
    "PAPER_TABLE1",
    "PAPER_LABELS",
    "Analysis",
    "run_analysis",
    "RunRecord",
    "compare_run",
    "read_run",
    "resolve_dofs",
    "srs_frequencies",
    "srs_envelopes",
    "write_report",
]

#: Output DOFs of the paper's Table 1 (nodes 1-3, DOFs 1-3), in its row order.
PAPER_LABELS: tuple = tuple(f"n{n}_d{d}" for n in (1, 2, 3) for d in (1, 2, 3))

#: The paper's Table 1 (g): label -> (transient, shock spectra).  For reference only: the
#: shipped Galileo example is a re-creation, not the paper's model, so its numbers differ.
PAPER_TABLE1: dict = dict(zip(PAPER_LABELS, zip(
    (1.80, 0.33, 0.33, 1.78, 0.21, 0.25, 1.83, 0.39, 0.43),
    (2.30, 1.03, 1.02, 1.93, 0.70, 1.29, 2.89, 0.74, 1.26))))

_DIRECTION = {1: "x", 2: "y", 3: "z", 4: "rx", 5: "ry", 6: "rz"}
#: Steps of :func:`write_report` reported to its ``progress`` callback (4 figures, the page).
REPORT_STEPS = 5
#: Default samples per block of the offline stream (fastest measured on the Galileo example).
DEFAULT_BLOCK = 1000


# ============================================================== analysis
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
                 dofs: Any = "paper", tunings: Sequence[float] = (0.0, 0.05, -0.05), method: str = "eq22",
                 bound_rule: str = "eq31", keep_history: bool = True, block_size: int = DEFAULT_BLOCK,
                 progress: Callable[[int], None] | None = None, source: str = "forces",
                 model_files: Mapping[str, str] | None = None) -> Analysis:
    """Coupled transient and GMSS bounds of one force record, streamed block by block.

    Feeds the same :class:`gmss_ros.dynamics.GMSSMonitor` as the bounds node, with
    the coupled response from the streaming integrator of ``couple(lv, sc)``; the rows
    equal :func:`gmss_ros.dynamics.table1` on the whole record.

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
    tunings, method, bound_rule
        See :func:`gmss_ros.dynamics.table1`.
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

    Returns
    -------
    Analysis

    Raises
    ------
    ValueError
        Shapes that do not match the models, non-uniform or non-finite samples, bad
        options (method, tunings, dofs).
    """
    from gmss_ros.dynamics import GMSSMonitor, couple

    t = np.asarray(times, dtype=float)
    F = np.asarray(modal_force, dtype=float)
    if F.ndim != 2 or F.shape[0] != t.shape[0]:
        raise ValueError(f"{source}: modal forces have shape {F.shape}, expected ({t.shape[0]}, L)")
    if F.shape[1] != lv.n_modes:
        raise ValueError(f"{source}: {F.shape[1]} modal-force channels but launch vehicle {lv.name} has "
                         f"{lv.n_modes} modes (the record was made for other models: give them with "
                         "--params or --sc/--lv)")
    if not np.all(np.isfinite(F)):
        raise ValueError(f"{source}: modal forces contain NaN or Inf")
    dt = _uniform_dt(t, source)
    labels = resolve_dofs(sc, dofs)
    with warnings.catch_warnings():
        # the monitor validates its options on an empty history, which warns about a 0 s record
        warnings.simplefilter("ignore", RuntimeWarning)
        mon = GMSSMonitor(sc, lv, dt, tunings=tunings, method=method, dofs=labels, bound_rule=bound_rule)
    system = couple(lv, sc)
    integ = system.integrator(dt, t0=float(t[0]))
    acc = []
    n = t.shape[0]
    for i in range(0, n, int(block_size)):
        block = F[i:i + int(block_size)]
        mon.update_force(block)
        a = integ.step(block).sc_acceleration(0)
        mon.update_response(a)
        if keep_history:
            acc.append(a)
        if progress is not None:
            progress(block.shape[0])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = mon.table()
    msgs = list(dict.fromkeys(str(w.message) for w in caught))
    table.meta["t_start_s"] = float(t[0])
    table.meta["duration_s"] = float(t[-1] - t[0])
    phys = None if physical_force is None else np.asarray(physical_force, dtype=float)
    mch = list(modal_channels) if modal_channels is not None else (
        list(lv.mode_labels) if lv.mode_labels else [f"mode_{k + 1}" for k in range(lv.n_modes)])
    return Analysis(
        spacecraft=sc, launch_vehicle=lv, times=t, modal_force=F, modal_channels=mch,
        physical_force=phys, physical_channels=None if physical_channels is None else list(physical_channels),
        sc_acceleration=np.vstack(acc) if keep_history else None, table=table,
        coupled_hz=np.sort(system.frequencies_hz()), source=source, model_files=dict(model_files or {}),
        warnings=msgs)


def srs_frequencies(f_lo: float = 5.0, f_hi: float = 500.0, per_octave: int = 6) -> np.ndarray:
    """Natural frequencies ``f_lo * 2**(k/per_octave)`` up to ``f_hi`` (``f_hi`` included), Hz."""
    k = np.arange(int(math.floor(per_octave * math.log2(f_hi / f_lo) + 1e-9)) + 1)
    f = f_lo * 2.0 ** (k / per_octave)
    if f[-1] < f_hi * (1 - 1e-9):
        f = np.append(f, f_hi)
    return f


def srs_envelopes(analysis: Analysis, freq: Any = None, Q: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Maximax absolute-acceleration SRS of the table's output DOFs.

    Parameters
    ----------
    analysis : Analysis
        With acceleration histories.
    freq : array_like, optional
        Hz; default 1/6-octave 5-500 Hz (capped below half the sample rate).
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
    f = srs_frequencies() if freq is None else np.asarray(freq, dtype=float)
    f = f[f < 0.5 * analysis.sample_rate * (1 - 1e-9)]
    acc = analysis.sc_acceleration[:, analysis.dof_indices]
    return f, np.asarray(srs(acc, analysis.sample_rate, f, Q))


# ============================================================== ROS runs
@dataclass
class RunRecord:
    """What a ``gmss demo`` run directory holds, for comparison with the offline analysis.

    Attributes
    ----------
    path : Path
        The run directory.
    info : dict
        ``run.json`` (input ``bag``, ``params``, ``record``, exit codes, state, ...).
    acc_times : (m,) ndarray or None
        Sample times of the recorded ``/sc/acceleration`` blocks, s.
    acc_values : (m, C) ndarray or None
        Recorded accelerations, m/s².
    acc_channels : list of str or None
        Their C output DOF labels.
    summary : list of dict or None
        Final Table-1 rows of the ROS run (``summary.json``, else the last
        ``/gmss/summary`` message of the recording), with float ``transient_g``,
        ``bound_g`` and ``ratio``.
    problems : list of str
        What could not be read (the report says so instead of failing).
    """

    path: Path
    info: dict
    acc_times: np.ndarray | None = None
    acc_values: np.ndarray | None = None
    acc_channels: list | None = None
    summary: list | None = None
    problems: list = field(default_factory=list)


def _summary_from_status(msg: Any) -> list:
    rows = []
    for st in msg.status:
        kv = {x.key: x.value for x in st.values}
        if "transient_g" not in kv:
            continue
        row: dict = {"label": kv.get("label", st.name), "state": kv.get("state", "")}
        for k in ("transient_g", "bound_g", "ratio", "eq31_g", "eq32_g"):
            try:
                row[k] = float(kv[k])
            except (KeyError, ValueError):
                row[k] = float("nan")
        rows.append(row)
    return rows


def read_run(run_dir: str | os.PathLike) -> RunRecord:
    """Read a ``gmss demo`` run directory (``run.json``, ``summary.json``, the MCAP recording).

    Parameters
    ----------
    run_dir : path-like

    Returns
    -------
    RunRecord

    Raises
    ------
    ValueError
        No readable ``run.json`` (problems with the recording are collected in
        :attr:`RunRecord.problems` instead).
    """
    path = Path(run_dir)
    info_path = path / "run.json"
    try:
        info = json.loads(info_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{info_path}: not found (not a 'gmss demo' run directory)") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{info_path}: not valid JSON ({exc})") from None
    if not isinstance(info, dict):
        raise ValueError(f"{info_path}: expected a JSON object")
    run = RunRecord(path=path, info=info)
    summary_path = path / "summary.json"
    if summary_path.is_file():
        try:
            rows = json.loads(summary_path.read_text(encoding="utf-8"))
            run.summary = [dict(r) for r in rows if isinstance(r, dict) and "label" in r]
        except (json.JSONDecodeError, TypeError) as exc:
            run.problems.append(f"{summary_path}: unreadable ({exc})")
    record = path / str(info.get("record", "record"))
    if not record.exists():
        run.problems.append(f"{record}: recording not found")
        return run
    from gmss_ros.io.mcap_crc import McapIntegrityError, verify_mcap

    for m in sorted(record.glob("*.mcap")) if record.is_dir() else [record]:
        try:
            integrity = verify_mcap(m)
        except (McapIntegrityError, OSError) as exc:  # a corrupt recording is not compared (its problem is listed)
            run.problems.append(f"{' '.join(str(exc).split())} (recording not used)")
            return run
        if integrity.notice:
            run.problems.append(integrity.notice)
    try:
        from rosbags.rosbag2 import Reader

        from gmss_ros.io.blocks import deserialize_block, rosbags_typestore

        ts = rosbags_typestore()
        times, vals, chans, last_summary = [], [], None, None
        with Reader(record) as reader:
            conns = [c for c in reader.connections if c.topic in ("/sc/acceleration", "/gmss/summary")]
            for conn, _, raw in reader.messages(connections=conns):
                if conn.topic == "/sc/acceleration":
                    t, v, ch = deserialize_block(raw, typestore=ts)
                    if chans is None:
                        chans = list(ch)
                    if list(ch) == chans and t.size:
                        times.append(t)
                        vals.append(v)
                else:
                    last_summary = ts.deserialize_cdr(raw, conn.msgtype)
        if times:
            t = np.concatenate(times)
            order = np.argsort(t, kind="stable")
            run.acc_times, run.acc_values, run.acc_channels = t[order], np.vstack(vals)[order], chans
        else:
            run.problems.append(f"{record}: no /sc/acceleration samples recorded")
        if run.summary is None and last_summary is not None:
            run.summary = _summary_from_status(last_summary)
    except Exception as exc:  # noqa: BLE001 - a damaged recording must not stop the offline report
        run.problems.append(f"{record}: cannot read the recording ({type(exc).__name__}: {exc})")
    return run


def compare_run(a: Analysis, run: RunRecord) -> list:
    """Per table row: the ROS run's summary and recorded accelerations against the offline analysis.

    Returns
    -------
    list of dict
        ``label``, ``offline_transient_g``, ``run_transient_g``, ``offline_bound_g``,
        ``run_bound_g``, ``recorded_peak_g``, ``max_diff_g`` (max |recorded - offline|
        over the common samples), ``coverage`` (fraction of the offline samples
        recorded); None where the run has no value.
    """
    from gmss_ros.dynamics import G0

    summ = {r["label"]: r for r in (run.summary or [])}
    idx = ok = None
    if run.acc_times is not None:
        k = np.rint((run.acc_times - a.times[0]) / a.dt).astype(np.int64)
        inside = (k >= 0) & (k < a.times.size)
        ok = inside.copy()
        ok[inside] = np.abs(a.times[k[inside]] - run.acc_times[inside]) <= 1e-3 * a.dt
        idx = k
    out = []
    for r, col in zip(a.table.rows, a.dof_indices):
        s = summ.get(r["label"], {})
        row = {"label": r["label"], "offline_transient_g": r["transient_g"], "offline_bound_g": r["bound_g"],
               "run_transient_g": s.get("transient_g"), "run_bound_g": s.get("bound_g"),
               "recorded_peak_g": None, "max_diff_g": None, "coverage": None}
        if idx is not None and r["label"] in run.acc_channels and ok.any():
            c = run.acc_channels.index(r["label"])
            rec = run.acc_values[ok, c]
            row["recorded_peak_g"] = float(np.abs(rec).max()) / G0
            row["max_diff_g"] = float(np.abs(rec - a.sc_acceleration[idx[ok], col]).max()) / G0
            row["coverage"] = float(np.unique(idx[ok]).size) / a.times.size
        out.append(row)
    return out


# ============================================================== figures
def _figure(w: float, h: float):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100, layout="constrained")
    return fig


def _row_title(r: Mapping) -> str:
    if r.get("node") is None:
        return str(r["label"])
    return f"node {r['node']}, DOF {r['dof']} ({_DIRECTION.get(r['dof'], '?')})"


def _grid(rows: Sequence[Mapping]) -> tuple[int, int, list]:
    """Subplot grid: one row per node, one column per DOF (falls back to 3 columns)."""
    nodes = list(dict.fromkeys(r["node"] for r in rows))
    dofs = sorted({r["dof"] for r in rows if r["dof"] is not None})
    if None not in nodes and len(nodes) * len(dofs) <= 24 and len(rows) > 1:
        pos = [(nodes.index(r["node"]), dofs.index(r["dof"])) for r in rows]
        return len(nodes), len(dofs), pos
    nc = min(3, len(rows))
    return int(math.ceil(len(rows) / nc)), nc, [divmod(k, nc) for k in range(len(rows))]


def _force_unit(peak: float) -> tuple[float, str]:
    """Scale and unit of a force axis (MN, kN or N) for a peak in N."""
    if peak >= 1e6:
        return 1e6, "MN"
    if peak >= 1e3:
        return 1e3, "kN"
    return 1.0, "N"


def plot_forces(a: Analysis, path: Path, n_modal: int = 4) -> Path:
    """Physical forces F_J (MN) and the largest rigid and elastic LV modal forces F_ℓ against time.

    Rigid-body and elastic modal forces are drawn in separate panels (their sizes differ
    by orders of magnitude); in each, the ``n_modal`` largest by peak.
    """
    lv = a.launch_vehicle
    has_phys = a.physical_force is not None and a.physical_force.size
    peak = np.abs(a.modal_force).max(axis=0)
    groups = []
    for mask, what in ((lv.rigid, "rigid-body"), (~lv.rigid, "elastic")):
        idx = np.flatnonzero(mask)
        if idx.size:
            groups.append((what, idx[np.argsort(-peak[idx])][:n_modal], idx.size))
    n_ax = len(groups) + bool(has_phys)
    fig = _figure(11, 2.7 * n_ax + 0.4)
    axes = list(fig.subplots(n_ax, 1, sharex=True, squeeze=False)[:, 0])
    t = a.times
    if has_phys:
        ax = axes.pop(0)
        scale, unit = _force_unit(float(np.abs(a.physical_force).max()))
        for j in range(a.physical_force.shape[1]):
            name = a.physical_channels[j] if a.physical_channels else f"F_{j + 1}"
            ax.plot(t, a.physical_force[:, j] / scale, lw=0.9, label=name)
        ax.set_ylabel(f"force [{unit}]")
        ax.set_title("Physical forces $F_J$ at the launch-vehicle forcing DOFs", fontsize=10)
        ax.legend(loc="best", fontsize=8, ncol=3)
        ax.grid(alpha=0.3)
    for ax, (what, pick, n_all) in zip(axes, groups):
        scale, unit = _force_unit(float(peak[pick].max()))
        for k in pick:
            tag = "rigid" if lv.rigid[k] else f"{lv.omega[k] / (2 * np.pi):.3g} Hz"
            ax.plot(t, a.modal_force[:, k] / scale, lw=0.8, label=f"{a.modal_channels[k]} ({tag})")
        ax.set_ylabel(f"modal force [{unit}]")
        ax.set_title(f"LV modal forces $F_\\ell$, {what} modes: the {len(pick)} largest of {n_all}", fontsize=10)
        ax.legend(loc="best", fontsize=8, ncol=4)
        ax.grid(alpha=0.3)
    fig.axes[-1].set_xlabel("time [s]")
    fig.savefig(path)
    return path


def plot_accelerations(a: Analysis, path: Path, run: "RunRecord | None" = None,
                       overlay: Sequence[str] = ()) -> Path:
    """Coupled SC accelerations (g) per output DOF with their GMSS bounds as ±bound lines.

    The accelerations recorded from the ROS pipeline (``run``) are overlaid (dotted) at
    the DOFs listed in ``overlay`` (those where they differ visibly from the offline ones).
    """
    from gmss_ros.dynamics import G0

    rows = a.table.rows
    nr, nc, pos = _grid(rows)
    fig = _figure(3.8 * nc, 2.5 * nr + 0.6)
    axes = fig.subplots(nr, nc, sharex=True, squeeze=False)
    used = set()
    for r, k, (i, j) in zip(rows, a.dof_indices, pos):
        ax = axes[i, j]
        used.add((i, j))
        y = a.sc_acceleration[:, k] / G0
        ax.plot(a.times, y, lw=0.7, color="C0", label="coupled transient")
        b = r["bound_g"]
        ax.axhline(b, color="C3", ls="--", lw=1.2, label="GMSS bound")
        ax.axhline(-b, color="C3", ls="--", lw=1.2)
        if run is not None and run.acc_channels and r["label"] in run.acc_channels and r["label"] in overlay:
            c = run.acc_channels.index(r["label"])
            ax.plot(run.acc_times, run.acc_values[:, c] / G0, lw=1.0, ls=":", color="C1", label="ROS run (recorded)")
        kpk = int(np.argmax(np.abs(y)))
        ax.plot(a.times[kpk], y[kpk], "o", ms=4, color="k")
        ax.set_title(f"{_row_title(r)}: peak {r['transient_g']:.2f} g, bound {b:.2f} g", fontsize=9)
        lim = 1.15 * max(b, r["transient_g"])
        ax.set_ylim(-lim, lim)
        ax.grid(alpha=0.3)
        if j == 0:
            ax.set_ylabel("acceleration [g]")
        if i == nr - 1:
            ax.set_xlabel("time [s]")
    for i in range(nr):
        for j in range(nc):
            if (i, j) not in used:
                axes[i, j].set_visible(False)
    axes[0, 0].legend(loc="lower left", fontsize=7)
    fig.suptitle(f"Spacecraft {a.spacecraft.name}: coupled accelerations vs GMSS bounds "
                 f"({a.table.bound_rule}, envelope over tunings)", fontsize=11)
    fig.savefig(path)
    return path


def plot_srs(a: Analysis, path: Path, Q: float = 10.0) -> tuple[Path, np.ndarray, np.ndarray]:
    """Maximax SRS (Q, 1/6 octave) of the SC accelerations, one panel per node."""
    from gmss_ros.dynamics import G0

    f, S = srs_envelopes(a, Q=Q)
    rows = a.table.rows
    nodes = list(dict.fromkeys(r["node"] for r in rows))
    groups = [[k for k, r in enumerate(rows) if r["node"] == n] for n in nodes]
    if None in nodes or len(groups) > 6:
        groups = [list(range(len(rows)))]
        nodes = [None]
    fig = _figure(4.2 * len(groups), 3.9)
    axes = fig.subplots(1, len(groups), sharey=True, squeeze=False)[0]
    sc_hz = a.spacecraft.frequencies_hz
    for ax, n, g in zip(axes, nodes, groups):
        for k in g:
            r = rows[k]
            lab = f"DOF {r['dof']} ({_DIRECTION.get(r['dof'], '?')})" if n is not None else r["label"]
            ax.loglog(f, S[:, k] / G0, marker=".", ms=3, lw=1.2, label=lab)
        for fs in sc_hz[(sc_hz >= f[0]) & (sc_hz <= f[-1])]:
            ax.axvline(fs, color="0.6", lw=0.6, ls=":")
        ax.set_title(f"node {n}" if n is not None else "output DOFs", fontsize=10)
        ax.set_xlabel("natural frequency [Hz]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="lower right")
    axes[0].set_ylabel("SRS, absolute acceleration [g]")
    fig.suptitle(f"Shock response spectra of the SC accelerations (Q = {Q:g}, maximax, 1/6 octave "
                 f"{f[0]:g}-{f[-1]:g} Hz; dotted: SC fixed-interface modes)", fontsize=10)
    fig.savefig(path)
    return path, f, S


def plot_table1(a: Analysis, path: Path) -> Path:
    """Grouped bars transient vs GMSS bound per output DOF, the paper's Table 1 as markers."""
    rows = a.table.rows
    x = np.arange(len(rows))
    w = 0.38
    fig = _figure(max(7.0, 0.8 * len(rows) + 2), 4.4)
    ax = fig.subplots()
    tr = [r["transient_g"] for r in rows]
    bd = [r["bound_g"] for r in rows]
    ax.bar(x - w / 2, tr, w, color="C0", label="transient (coupled, this run)")
    ax.bar(x + w / 2, bd, w, color="C3", alpha=0.85, label="GMSS bound (this run)")
    px = [k for k, r in enumerate(rows) if r["label"] in PAPER_TABLE1]
    if px:
        ax.plot(x[px] - w / 2, [PAPER_TABLE1[rows[k]["label"]][0] for k in px], "_", color="black", ms=22, mew=2.5,
                label="paper Table 1: transient")
        ax.plot(x[px] + w / 2, [PAPER_TABLE1[rows[k]["label"]][1] for k in px], "_", color="darkred", ms=22,
                mew=2.5, label="paper Table 1: shock spectra")
        ax.plot(x[px] + w / 2, [PAPER_TABLE1[rows[k]["label"]][1] for k in px], "v", color="darkred", ms=5)
    names = [f"n{r['node']} d{r['dof']}" if r["node"] is not None else r["label"] for r in rows]
    ax.set_xticks(x, [f"{nm}\n{r['ratio']:.2f}x" for nm, r in zip(names, rows)])
    ax.set_ylabel("peak acceleration [g]")
    ax.set_title("Table 1: transient vs GMSS bound (under each DOF: bound/transient of this run)", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_ylim(0, 1.2 * max(bd + [v for p in PAPER_TABLE1.values() for v in p] if px else bd))
    fig.savefig(path)
    return path


# ============================================================== HTML
_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:1180px;
color:#222;padding:0 1em;line-height:1.4}
h1{font-size:1.5em;margin-bottom:.2em}
h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0;font-size:.92em}
td,th{border:1px solid #ccc;padding:.2em .6em;text-align:right}
th{background:#f2f2f2}td.l,th.l{text-align:left}.ok{color:#176b1d;font-weight:600}.bad{color:#b00020;font-weight:600}
.meta td{text-align:left}img{max-width:100%;border:1px solid #ddd;margin:.3em 0}pre{background:#f7f7f7;padding:.6em;
overflow-x:auto;font-size:.85em}.note{color:#555;font-size:.9em}.warn{background:#fff4e5;border-left:4px solid #f0a030;
padding:.4em .8em}.cols{columns:4 12em;font-size:.9em}
"""


def _esc(x: Any) -> str:
    return html.escape(str(x))


def _img(path: Path, out_dir: Path, alt: str, embed: bool) -> str:
    if embed:
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        src = f"data:image/png;base64,{data}"
    else:
        src = os.path.relpath(path, out_dir).replace(os.sep, "/")
    return f'<img src="{_esc(src)}" alt="{_esc(alt)}">'


def _table1_html(a: Analysis) -> str:
    out = ['<table><tr><th>Node</th><th>DOF</th><th>Transient [g]</th><th>GMSS bound [g]</th><th>Ratio</th>'
           '<th>Eq. 31 [g]</th><th>Eq. 32 [g]</th><th>Paper transient [g]</th><th>Paper shock spectra [g]</th></tr>']
    last = object()
    for r in a.table.rows:
        node = "" if r["node"] == last else (r["node"] if r["node"] is not None else r["label"])
        last = r["node"]
        p = PAPER_TABLE1.get(r["label"])
        cls = "ok" if r["bound_g"] >= r["transient_g"] else "bad"
        out.append(
            f"<tr><td>{_esc(node)}</td><td>{_esc(r['dof'] if r['dof'] is not None else '')}</td>"
            f"<td>{r['transient_g']:.2f}</td><td>{r['bound_g']:.2f}</td><td class='{cls}'>{r['ratio']:.2f}</td>"
            f"<td>{r['eq31_g']:.2f}</td><td>{r['eq32_g']:.2f}</td>"
            f"<td>{'' if p is None else f'{p[0]:.2f}'}</td><td>{'' if p is None else f'{p[1]:.2f}'}</td></tr>")
    out.append("</table>")
    return "\n".join(out)


def _modes_html(a: Analysis) -> str:
    lv, sc = a.launch_vehicle, a.spacecraft
    f = a.coupled_hz
    n_rigid = int(np.sum(f < 1e-3))
    el_hz = np.sort(lv.omega[~lv.rigid]) / (2 * np.pi)
    el_txt = f", elastic {el_hz[0]:.3f} to {el_hz[-1]:.1f} Hz" if el_hz.size else ""
    rows = []
    for k, v in enumerate(f):
        rows.append(f"<tr><td>{k + 1}</td><td>{'rigid' if v < 1e-3 else f'{v:.3f}'}</td></tr>")
    head = ("<p>Coupled free-free system (Eq. 12): "
            f"{f.size} modes = {lv.n_modes} LV modes + {sc.n_modes} SC fixed-interface modes; "
            f"{n_rigid} rigid-body modes (below 1 mHz); elastic {f[n_rigid]:.3f} to {f[-1]:.1f} Hz. "
            f"LV alone: {int(lv.rigid.sum())} rigid + {el_hz.size} elastic modes{el_txt}. "
            f"SC fixed-interface modes: {', '.join(f'{x:.2f}' for x in sc.frequencies_hz)} Hz.</p>"
            if f.size > n_rigid else "<p>Coupled system: rigid-body modes only.</p>")
    return (head + "<div class='cols'><table><tr><th>Mode</th><th>f [Hz]</th></tr>" + "".join(rows)
            + "</table></div>")


def _model_html(a: Analysis) -> str:
    sc, lv = a.spacecraft, a.launch_vehicle
    chk = sc.check()
    mass = f"{chk.total_mass:.6g} kg" if chk.total_mass is not None else "n/a (no interface geometry)"
    z = np.asarray(sc.zeta_s, dtype=float)
    zeta = (f"{z.min():.3g}" if z.size and np.ptp(z) == 0 else f"{z.min():.3g}-{z.max():.3g}") if z.size else "n/a"
    items = [
        ("Spacecraft", f"{sc.name}: {sc.n_out} output DOFs, {sc.n_interface} interface DOFs "
                       f"({', '.join(sc.interface_labels)}), {sc.n_modes} fixed-interface modes "
                       f"{sc.frequencies_hz.min():.2f}-{sc.frequencies_hz.max():.1f} Hz, damping zeta_s {zeta}, "
                       f"total mass {mass}"
         if sc.n_modes else f"{sc.name}: {sc.n_out} output DOFs, {sc.n_interface} interface DOFs, no modes"),
        ("Launch vehicle", f"{lv.name}: {lv.n_modes} modes ({int(lv.rigid.sum())} rigid), forcing DOFs "
                           f"{', '.join(lv.force_labels) if lv.force_labels else 'n/a'}"),
    ]
    names = {"parameters": "Parameters file", "spacecraft": "Spacecraft file", "launch_vehicle": "Launch-vehicle file",
             "event": "Event file", "force_bag": "Force bag"}
    items += [(names.get(k, k.replace("_", " ")), v) for k, v in a.model_files.items()]
    body = "".join(f"<tr><th class='l'>{_esc(k)}</th><td>{_esc(v)}</td></tr>" for k, v in items)
    return (f"<table class='meta'>{body}</table><p>Model check "
            f"(<code>gmss check-model</code>): <span class='{'ok' if chk.ok else 'bad'}'>"
            f"{'OK' if chk.ok else 'FAILED'}</span></p><pre>{_esc(str(chk))}</pre>")


def _fmt(v: Any, spec: str = ".3f") -> str:
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _run_html(a: Analysis, run: RunRecord) -> str:
    info = run.info
    rows = compare_run(a, run)
    state = info.get("state", "?")
    err = info.get("error")
    exits = ", ".join(f"{k} {v}" for k, v in (info.get("exit_codes") or {}).items())
    head = [f"<p>Run directory <code>{_esc(run.path)}</code>: state <b>{_esc(state)}</b>"
            + (f", error: {_esc(err)}" if err else "") + (f"; node exit codes: {_esc(exits)}" if exits else "")
            + (f"; wall time {_esc(info['wall_time_s'])} s" if "wall_time_s" in info else "") + ".</p>"]
    head += [f"<p class='warn'>{_esc(pr)}</p>" for pr in run.problems]
    diffs = [r["max_diff_g"] for r in rows if r["max_diff_g"] is not None]
    dt_, db_ = [], []
    for r in rows:
        if r["run_transient_g"] is not None:
            dt_.append(abs(r["run_transient_g"] - r["offline_transient_g"]))
        if r["run_bound_g"] is not None:
            db_.append(abs(r["run_bound_g"] - r["offline_bound_g"]))
    if diffs or dt_:
        agree = max(diffs + dt_ + db_)
        cls = "ok" if agree < 5e-3 else "bad"
        head.append(f"<p class='{cls}'>ROS pipeline vs offline analysis of the same bag: largest difference "
                    f"{agree:.2g} g (recorded accelerations, final transient peaks and bounds).</p>")
    body = ["<table><tr><th class='l'>DOF</th><th>Offline transient [g]</th><th>ROS transient [g]</th>"
            "<th>Offline bound [g]</th><th>ROS bound [g]</th><th>Recorded peak [g]</th>"
            "<th>max |recorded - offline| [g]</th><th>Samples recorded</th></tr>"]
    for r in rows:
        cov = "" if r["coverage"] is None else f"{100 * r['coverage']:.1f} %"
        body.append(
            f"<tr><td class='l'>{_esc(r['label'])}</td><td>{_fmt(r['offline_transient_g'])}</td>"
            f"<td>{_fmt(r['run_transient_g'])}</td><td>{_fmt(r['offline_bound_g'])}</td>"
            f"<td>{_fmt(r['run_bound_g'])}</td><td>{_fmt(r['recorded_peak_g'])}</td>"
            f"<td>{_fmt(r['max_diff_g'], '.2e')}</td>"
            f"<td>{cov}</td></tr>")
    body.append("</table>")
    return "\n".join(head + body)


def write_report(analysis: Analysis, out_dir: str | os.PathLike, *, title: str | None = None, embed: bool = False,
                 Q: float = 10.0, command: str | None = None, extra: Mapping[str, str] | None = None,
                 run: RunRecord | None = None, progress: Callable[[int], None] | None = None) -> Path:
    """Write ``index.html`` and its PNG figures into ``out_dir``.

    Parameters
    ----------
    analysis : Analysis
        From :func:`run_analysis` with ``keep_history=True``.
    out_dir : path-like
        Created if needed; existing report files in it are overwritten.
    title : str, optional
        Page title (default from the spacecraft and the source).
    embed : bool
        Embed the PNGs in the HTML as base64 (one portable file) instead of linking them
        relatively (the PNGs are written in both cases).
    Q : float
        Amplification of the SRS.
    command : str, optional
        Command line that reproduces the report (shown in it).
    extra : mapping, optional
        More "label -> text" rows for the run information table.
    run : RunRecord, optional
        A ``gmss demo`` run of the same bag (:func:`read_run`): its recorded
        accelerations are overlaid and its final summary compared with the offline rows.
    progress : callable, optional
        Called with 1 after each of the :data:`REPORT_STEPS` steps (figures, page).

    Returns
    -------
    Path
        The ``index.html`` written.

    Notes
    -----
    Also writes ``table1.json`` (the rows, as ``gmss table1 --json``), ``table1.txt``
    (as ``gmss table1``) and ``srs.csv`` (frequency and SRS per output DOF, g).
    Everything is local: the page needs no network to be viewed.
    """
    from gmss_ros.dynamics import G0

    a = analysis
    if a.sc_acceleration is None:
        raise ValueError("analysis: no acceleration histories (run_analysis(keep_history=True))")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    cmp_rows = compare_run(a, run) if run is not None else []
    overlay = [r["label"] for r in cmp_rows if r["max_diff_g"] is not None and r["max_diff_g"] > 1e-3]
    step = progress or (lambda n: None)
    figs = {"table1": plot_table1(a, out / "table1.png")}
    step(1)
    figs["accelerations"] = plot_accelerations(a, out / "accelerations.png", run=run, overlay=overlay)
    step(1)
    try:
        figs["srs"], f_srs, S = plot_srs(a, out / "srs.png", Q=Q)
    except ModuleNotFoundError as exc:  # gmss_ros.dynamics.srs not in this checkout yet
        if exc.name != "gmss_ros.dynamics.srs":
            raise
        f_srs = S = None
    step(1)
    figs["forces"] = plot_forces(a, out / "forces.png")
    step(1)
    (out / "table1.json").write_text(a.table.to_json(indent=1) + "\n", encoding="utf-8")
    (out / "table1.txt").write_text(a.table.format() + "\n", encoding="utf-8")
    hdr = "frequency_hz," + ",".join(r["label"] for r in a.table.rows)
    if S is not None:
        np.savetxt(out / "srs.csv", np.column_stack([f_srs, S / G0]), delimiter=",", header=hdr, comments="",
                   fmt="%.6g")

    rows = a.table.rows
    ratios = [r["ratio"] for r in rows]
    n_ok = sum(r["bound_g"] >= r["transient_g"] for r in rows)
    verdict = (f"<p class='ok'>GMSS bound &ge; coupled transient at all {len(rows)} output DOFs "
               f"(bound/transient {min(ratios):.2f} to {max(ratios):.2f}).</p>" if n_ok == len(rows) else
               f"<p class='bad'>GMSS bound below the coupled transient at {len(rows) - n_ok} of {len(rows)} "
               f"output DOFs (min ratio {min(ratios):.2f}): see the table.</p>")
    meta = a.table.meta
    tun = ", ".join(f"{100 * x:+g} %" if x else "0" for x in meta.get("tunings", []))
    info = [
        ("Force record", a.source),
        ("Samples", f"{a.times.size} at {a.sample_rate:.6g} Hz, t = {a.times[0]:.6g} to {a.times[-1]:.6g} s"),
        ("Bound options", f"method {meta.get('method')}, tunings {tun}, design column {a.table.bound_rule}, "
                          f"weights {meta.get('weights')}, interface part {meta.get('interface')}, "
                          f"LV-alone {meta.get('payload')}"),
        ("Generated", _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M:%S %Z")),
    ]
    if command:
        info.append(("Reproduce with", command))
    info += list((extra or {}).items())
    info_html = "".join(f"<tr><th class='l'>{_esc(k)}</th><td>{_esc(v)}</td></tr>" for k, v in info)
    warn_html = "".join(f"<p class='warn'>Warning: {_esc(w)}</p>" for w in a.warnings)
    title = title or f"GMSS loads report: {a.spacecraft.name} on {a.launch_vehicle.name}"
    img = {k: _img(p, out, k, embed) for k, p in figs.items()}
    run_html = run_note = ""
    if run is not None:
        run_html = "<h2>1b. ROS 2 run (gmss demo) vs offline analysis</h2>\n" + _run_html(a, run)
        if overlay:
            run_note = ("Dotted orange: the accelerations recorded from the ROS 2 pipeline where they differ from the "
                        f"offline ones by more than 0.001 g ({', '.join(overlay)}).")
        elif run.acc_times is not None:
            run_note = ("The accelerations recorded from the ROS 2 pipeline agree with these curves within 0.001 g at "
                        "every DOF (section 1b), so they are not drawn separately.")
    if S is not None:
        srs_html = (f'<p class="note">Maximax absolute-acceleration SRS of the coupled SC accelerations, Q = {Q:g}, '
                    f"1/6-octave frequencies {f_srs[0]:g}-{f_srs[-1]:g} Hz. "
                    f'Data: <a href="srs.csv">srs.csv</a>.</p>\n{img["srs"]}')
    else:
        srs_html = "<p class='warn'>SRS not available: gmss_ros.dynamics.srs is not part of this installation.</p>"
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{_esc(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1"><style>{_CSS}</style></head>
<body>
<h1>{_esc(title)}</h1>
<p class="note">Generalized modal shock spectra (GMSS) bounds of the spacecraft accelerations beside the exact
coupled transient (equation numbers of the GMSS paper, J. Spacecraft 1984).</p>
<table class="meta">{info_html}</table>
{warn_html}
<h2>1. Table 1: transient vs GMSS bound</h2>
{verdict}
{_table1_html(a)}
<p class="note">Transient: peak |acceleration| of the coupled SC/LV transient (Eq. 12, all modes, Eq. 30).
GMSS bound: envelope over the tunings of {_esc(a.table.bound_rule)} (Eq. 31 and Eq. 32 shown too). Ratio = bound /
transient. The paper's columns are its Table 1, for reference: the shipped example re-creates the paper's Galileo
model and forcing, it is not the same model, so the numbers are expected to differ.
Data: <a href="table1.json">table1.json</a>, <a href="table1.txt">table1.txt</a>.</p>
{img['table1']}
{run_html}
<h2>2. Spacecraft accelerations vs GMSS bounds</h2>
<p class="note">Coupled transient (blue) with the GMSS bound as &plusmn;bound (red dashed); the dot marks the peak.
{run_note}</p>
{img['accelerations']}
<h2>3. Shock response spectra</h2>
{srs_html}
<h2>4. Force histories</h2>
{img['forces']}
<h2>5. Coupled modes</h2>
{_modes_html(a)}
<h2>6. Models</h2>
{_model_html(a)}
<p class="note">Written by gmss_ros (<code>gmss report</code>). All figures are local files; no network needed.</p>
</body></html>
"""
    index = out / "index.html"
    tmp = out / ".index.html.tmp"
    tmp.write_text(page, encoding="utf-8")
    os.replace(tmp, index)
    step(1)
    return index
