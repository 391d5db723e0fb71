"""PNG figures of the report: forces, accelerations against their bounds, SRS, the Table-1 chart.

Accelerations are drawn in g (:data:`gmss_ros.dynamics.G0`), forces in MN, kN or N as
their size suits.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .analysis import PAPER_TABLE1, Analysis, srs_envelopes
from .runs import RunRecord

_DIRECTION = {1: "x", 2: "y", 3: "z", 4: "rx", 5: "ry", 6: "rz"}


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


