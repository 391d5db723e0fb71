"""PNG figures of the report: forces, accelerations and loads against their bounds, SRS, the Table-1 chart.

Accelerations are drawn in g (:data:`gmss_ros.dynamics.G0`), the SRS in m/s² (the unit of
``/gmss/envelope``; a g axis on the right), physical forces and loads in MN, kN or N (MN m,
kN m, N m for moments) as their size suits, elastic LV modal forces in N/√kg (the modes are
mass-normalised: Φ_Nᵀ M Φ_N = I with M in kg makes Φ_N kg^-1/2, so F_ℓ = Φ_Jℓᵀ F_J is N kg^-1/2).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from gmss_ros.nodes.topics import ENVELOPE

from .analysis import PAPER_TABLE1, Analysis, SpecCurve, srs_envelopes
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


#: Line styles that stay distinguishable when curves overlap (colour, dash, marker every few points).
_STYLES = (("C0", "-", None), ("C1", "--", None), ("C2", "-.", None), ("C3", ":", None), ("C4", "-", "."),
           ("C5", "--", "."))


def plot_forces(a: Analysis, path: Path, n_modal: int = 4) -> Path:
    """Physical forces F_J and the largest rigid and elastic LV modal forces F_ℓ against time.

    Rigid-body modal forces (N for translations, N m for rotations: the rigid modes are a
    rigid-body transformation) share a panel; the ``n_modal`` largest elastic modal forces
    (mass-normalised modes: N/√kg, module docstring) get one panel each, so that curves of
    similar size do not hide each other.
    """
    lv = a.launch_vehicle
    has_phys = a.physical_force is not None and a.physical_force.size
    peak = np.abs(a.modal_force).max(axis=0)
    rigid = np.flatnonzero(lv.rigid)
    rigid = rigid[np.argsort(-peak[rigid])][:n_modal] if rigid.size else rigid
    el_all = np.flatnonzero(~lv.rigid)
    elastic = el_all[np.argsort(-peak[el_all])][:n_modal] if el_all.size else el_all
    heights = ([2.6] if has_phys else []) + ([2.6] if rigid.size else []) + [1.5] * elastic.size
    fig = _figure(11, sum(heights) + 0.8)
    axes = list(fig.subplots(len(heights), 1, sharex=True, squeeze=False, height_ratios=heights)[:, 0])
    t = a.times
    if has_phys:
        ax = axes.pop(0)
        scale, unit = _force_unit(float(np.abs(a.physical_force).max()))
        for j in range(a.physical_force.shape[1]):
            name = a.physical_channels[j] if a.physical_channels else f"F_{j + 1}"
            c, ls, mk = _STYLES[j % len(_STYLES)]
            ax.plot(t, a.physical_force[:, j] / scale, lw=1.0, color=c, ls=ls, label=name)
        ax.set_ylabel(f"force [{unit}]")
        ax.set_title("Physical forces $F_J$ at the launch-vehicle forcing DOFs", fontsize=10)
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
        ax.grid(alpha=0.3)
    if rigid.size:
        ax = axes.pop(0)
        scale, unit = _force_unit(float(peak[rigid].max()))
        for n, k in enumerate(rigid):
            c, ls, mk = _STYLES[n % len(_STYLES)]
            ax.plot(t, a.modal_force[:, k] / scale, lw=1.1, color=c, ls=ls, label=f"{a.modal_channels[k]} (rigid)")
        ax.set_ylabel(f"modal force\n[{unit} or {unit} m]")
        ax.set_title(f"LV modal forces $F_\\ell$, rigid-body modes: the {rigid.size} largest of {int(lv.rigid.sum())} "
                     "(N for translations, N m for rotations)", fontsize=10)
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
        ax.grid(alpha=0.3)
    for n, (ax, k) in enumerate(zip(axes, elastic)):
        c, ls, mk = _STYLES[n % len(_STYLES)]
        scale, unit = _force_unit(float(peak[k]))
        ax.plot(t, a.modal_force[:, k] / scale, lw=0.9, color=c,
                label=f"{a.modal_channels[k]} ({lv.omega[k] / (2 * np.pi):.3g} Hz)")
        ax.set_ylabel(f"[{unit}/\u221akg]")
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
        ax.grid(alpha=0.3)
        if n == 0:
            ax.set_title(f"LV modal forces $F_\\ell$ (mass-normalised modes), elastic: the {elastic.size} largest of "
                         f"{el_all.size}, one panel each", fontsize=10)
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


def _decade_axis(ax, lo: float, hi: float) -> None:
    """Log y axis from the decade below ``lo`` to the decade above ``hi``, a labelled tick at every decade."""
    from matplotlib.ticker import LogFormatterSciNotation, LogLocator, NullFormatter

    d0 = math.floor(math.log10(max(lo, 1e-300)))
    d1 = max(math.ceil(math.log10(max(hi, 1e-300))), d0 + 1)
    ax.set_ylim(10.0**d0, 10.0**d1)
    ax.yaxis.set_major_locator(LogLocator(base=10, numticks=d1 - d0 + 2))
    ax.yaxis.set_major_formatter(LogFormatterSciNotation(base=10))
    ax.yaxis.set_minor_locator(LogLocator(base=10, subs=np.arange(2, 10), numticks=12 * (d1 - d0 + 2)))
    ax.yaxis.set_minor_formatter(NullFormatter())


def plot_srs(a: Analysis, path: Path, Q: float = 10.0, spec: SpecCurve | None = None,
             freq: np.ndarray | None = None) -> tuple[Path, np.ndarray, np.ndarray]:
    """Maximax SRS of the SC accelerations (m/s², the ``/gmss/envelope`` grid), one panel per node.

    Overlaid: each DOF's GMSS acceleration bound (dashed, the SRS tends to the transient peak
    at high frequency, which the bound covers), the user's spec curve (black), the lowest
    elastic coupled mode (grey) and the SC fixed-interface modes (dotted).  One legend, outside
    the panels; a labelled y tick at every decade; a g axis on the right.
    """
    from gmss_ros.dynamics import G0

    f, S = srs_envelopes(a, freq=freq, Q=Q)
    rows = a.table.rows
    nodes = list(dict.fromkeys(r["node"] for r in rows))
    groups = [[k for k, r in enumerate(rows) if r["node"] == n] for n in nodes]
    if None in nodes or len(groups) > 6:
        groups = [list(range(len(rows)))]
        nodes = [None]
    fig = _figure(4.4 * len(groups), 4.8)
    axes = fig.subplots(1, len(groups), sharey=True, squeeze=False)[0]
    sc_hz = a.spacecraft.frequencies_hz
    el = a.coupled_hz[a.coupled_hz >= 1e-3]
    lo = float(np.min(S[S > 0])) if np.any(S > 0) else 1e-3
    hi = max(float(S.max()), max(r["bound_g"] for r in rows) * G0)
    spec_lev = None
    if spec is not None:
        spec_lev = spec.level
        lo, hi = min(lo, float(spec_lev.min())), max(hi, float(spec_lev.max()))
    handles: dict = {}
    for ax, n, g in zip(axes, nodes, groups):
        for j, k in enumerate(g):
            r = rows[k]
            c = f"C{j % 10}" if n is not None else f"C{k % 10}"
            lab = f"DOF {r['dof']} ({_DIRECTION.get(r['dof'], '?')})" if n is not None else r["label"]
            (ln,) = ax.loglog(f, S[:, k], marker=".", ms=3, lw=1.2, color=c)
            handles.setdefault(f"SRS {lab}", ln)
            hb = ax.axhline(r["bound_g"] * G0, color=c, ls="--", lw=0.9, alpha=0.8)
            handles.setdefault(f"GMSS bound {lab}", hb)
        if spec is not None:
            (hs,) = ax.loglog(spec.freq, spec.level, color="k", lw=2.0)
            handles.setdefault(f"spec ({Path(spec.source).name})", hs)
        if el.size and f[0] <= el[0] <= f[-1]:
            hm = ax.axvline(el[0], color="0.35", lw=1.0, ls="-.")
            handles.setdefault(f"lowest coupled mode {el[0]:.3g} Hz", hm)
        for fs in sc_hz[(sc_hz >= f[0]) & (sc_hz <= f[-1])]:
            hsc = ax.axvline(fs, color="0.6", lw=0.6, ls=":")
            handles.setdefault("SC fixed-interface modes", hsc)
        ax.set_xlim(f[0], f[-1])
        _decade_axis(ax, lo, hi)
        ax.set_title(f"node {n}" if n is not None else "output DOFs", fontsize=10)
        ax.set_xlabel("natural frequency [Hz]")
        ax.grid(alpha=0.3, which="major")
        ax.grid(alpha=0.12, which="minor")
    axes[0].set_ylabel("SRS, absolute acceleration [m/s²]")
    sec = axes[-1].secondary_yaxis("right", functions=(lambda y: y / G0, lambda y: y * G0))
    sec.set_ylabel("[g]")
    fig.legend(list(handles.values()), list(handles.keys()), loc="outside lower center",
               ncol=min(4, len(handles)), fontsize=8, frameon=False)
    fig.suptitle(f"Shock response spectra of the SC accelerations (Q = {Q:g}, maximax, 1/6 octave "
                 f"{f[0]:g}-{f[-1]:g} Hz, the {ENVELOPE} grid)", fontsize=10)
    fig.savefig(path)
    return path, f, S


def _load_scale(peak: float, unit: str) -> tuple[float, str]:
    """Scale and unit (MN, kN, N; MN m, kN m, N m) of a load axis."""
    scale, u = _force_unit(peak)
    return scale, (u + " m" if unit == "N m" else u if unit == "N" else f"{u} or {u} m")


def plot_loads(a: Analysis, quantity: str, path: Path) -> Path:
    """Coupled load histories (interface forces Eq. 11 or member loads Eq. 33) with their GMSS bounds as
    ±bound lines, one panel per channel, in N / N m (scaled to kN or MN as their size suits)."""
    tbl = a.tables[quantity]
    h = a.histories[quantity]
    rows = tbl.rows
    nc = 3 if len(rows) >= 3 else len(rows)
    nr = int(math.ceil(len(rows) / nc))
    fig = _figure(3.9 * nc, 2.3 * nr + 0.7)
    axes = fig.subplots(nr, nc, sharex=True, squeeze=False)
    for k, r in enumerate(rows):
        ax = axes[k // nc, k % nc]
        scale, unit = _load_scale(max(r["bound"], r["transient"]), r["unit"])
        y = h[:, k] / scale
        ax.plot(a.times, y, lw=0.7, color="C0", label="coupled transient")
        b = r["bound"] / scale
        ax.axhline(b, color="C3", ls="--", lw=1.2, label="GMSS bound")
        ax.axhline(-b, color="C3", ls="--", lw=1.2)
        if y.size:
            kp = int(np.argmax(np.abs(y)))
            ax.plot(a.times[kp], y[kp], "o", ms=4, color="k")
        ax.set_title(f"{r['label']}: peak {r['transient'] / scale:.3g}, bound {b:.3g} {unit}", fontsize=9)
        lim = 1.15 * max(b, r["transient"] / scale, 1e-300)
        ax.set_ylim(-lim, lim)
        ax.set_ylabel(f"[{unit}]")
        ax.grid(alpha=0.3)
    for k in range(len(rows), nr * nc):
        axes[k // nc, k % nc].set_visible(False)
    for j in range(nc):  # the lowest visible panel of each column carries the time axis
        last = axes[(len(rows) - 1 - j) // nc if j > (len(rows) - 1) % nc else nr - 1, j] if len(rows) > j else None
        if last is not None:
            last.set_xlabel("time [s]")
            last.xaxis.set_tick_params(labelbottom=True)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=8, frameon=False)
    what = "interface forces on the spacecraft (Eq. 11)" if quantity == "interface_force" else \
        "member loads (Eq. 33)"
    fig.suptitle(f"Spacecraft {a.spacecraft.name}: coupled {what} vs GMSS bounds (envelope over tunings)",
                 fontsize=11)
    fig.savefig(path)
    return path


def plot_table1(a: Analysis, path: Path) -> Path:
    """Grouped bars transient vs GMSS bound per output DOF; the paper's Table 1 as markers (shipped example only)."""
    from gmss_ros.dynamics.monitor import shown_ratio

    rows = a.table.rows
    floor = a.table.ratio_floor
    x = np.arange(len(rows))
    w = 0.38
    fig = _figure(max(7.0, 0.8 * len(rows) + 2), 4.4)
    ax = fig.subplots()
    tr = [r["transient_g"] for r in rows]
    bd = [r["bound_g"] for r in rows]
    ax.bar(x - w / 2, tr, w, color="C0", label="transient (coupled, this run)")
    ax.bar(x + w / 2, bd, w, color="C3", alpha=0.85, label="GMSS bound (this run)")
    px = [k for k, r in enumerate(rows) if r["label"] in PAPER_TABLE1] if a.paper else []
    if px:
        ax.plot(x[px] - w / 2, [PAPER_TABLE1[rows[k]["label"]][0] for k in px], "_", color="black", ms=22, mew=2.5,
                label="paper Table 1: transient")
        ax.plot(x[px] + w / 2, [PAPER_TABLE1[rows[k]["label"]][1] for k in px], "_", color="darkred", ms=22,
                mew=2.5, label="paper Table 1: shock spectra")
        ax.plot(x[px] + w / 2, [PAPER_TABLE1[rows[k]["label"]][1] for k in px], "v", color="darkred", ms=5)
    names = [f"n{r['node']} d{r['dof']}" if r["node"] is not None else r["label"] for r in rows]
    ticks = []
    for nm, r in zip(names, rows):
        v = shown_ratio(r, floor)
        ticks.append(f"{nm}\n{'—' if v is None else f'{v:.2f}x'}")
    ax.set_xticks(x, ticks)
    ax.set_ylabel("peak acceleration [g]")
    ax.set_title("Table 1: transient vs GMSS bound (under each DOF: bound/transient of this run)", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_ylim(0, 1.2 * max(bd + [v for p in PAPER_TABLE1.values() for v in p] if px else bd))
    fig.savefig(path)
    return path
