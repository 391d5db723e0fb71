"""The self-contained ``index.html`` of ``gmss report`` (figures linked or embedded, no network)."""
from __future__ import annotations

import base64
import datetime as _dt
import html
import math
import os
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from gmss_ros.nodes import topics

from .analysis import PAPER_TABLE1, Analysis, SpecCurve, spec_exceedance
from .plots import plot_accelerations, plot_forces, plot_loads, plot_srs, plot_table1
from .runs import RunRecord, compare_run

#: Steps of :func:`write_report` reported to its ``progress`` callback (6 figures: Table 1, accelerations,
#: interface forces, member loads, SRS, forces; then the page). A figure a model cannot have (no members)
#: counts as done.
REPORT_STEPS = 7

#: Load quantities of the report: (quantity, section title, what the rows are).
LOADS = (("interface_force", "Interface forces on the spacecraft (Eq. 11)", "interface DOF"),
         ("member_load", "Member loads (Eq. 33)", "member"))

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
padding:.4em .8em}.cols{display:flex;flex-wrap:wrap;gap:0 1.5em;align-items:flex-start;font-size:.9em}
.cols table{margin-top:0}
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


def _tuning(x: Any) -> str:
    return "" if x is None or not math.isfinite(float(x)) else ("0" if float(x) == 0 else f"{100 * float(x):+g} %")


def _floor_note(floor: float, unit: str, n_dash: int) -> str:
    from gmss_ros.dynamics.monitor import RATIO_FLOOR, RATIO_FLOOR_G

    if not n_dash:
        return ""
    extra = f", and at least {RATIO_FLOOR_G:g} g" if unit == "g" else ""
    return (f"<p class='note'>—: the transient is below the ratio floor {floor:.3g} {unit} "
            f"({100 * RATIO_FLOOR:g} % of the largest transient of the table{extra}); a ratio of two values at the "
            f"noise level of the event says nothing about the bound, so none is shown ({n_dash} row"
            f"{'s' if n_dash > 1 else ''}).</p>")


def _table1_html(a: Analysis) -> str:
    from gmss_ros.dynamics.monitor import shown_ratio

    tbl = a.table
    paper = a.paper
    floor = tbl.ratio_floor
    head = ('<table><tr><th>Node</th><th>DOF</th><th>Transient [g]</th><th>GMSS bound [g]</th><th>Ratio</th>'
            '<th>Eq. 31 [g]</th><th>Eq. 32 [g]</th><th>Governing tuning</th><th>Time of peak [s]</th>')
    cal = tbl.coverage is not None
    if cal:
        head += f'<th>Calibrated ({tbl.coverage:.0%}) [g]</th><th>Factor</th><th>Class</th>'
    if paper:
        head += '<th>Paper transient [g]</th><th>Paper shock spectra [g]</th>'
    out = [head + '</tr>']
    last = object()
    n_dash = 0
    for r, k in zip(tbl.rows, a.dof_indices):
        node = "" if r["node"] == last else (r["node"] if r["node"] is not None else r["label"])
        last = r["node"]
        cls = "ok" if r["bound_g"] >= r["transient_g"] else "bad"
        v = shown_ratio(r, floor)
        n_dash += v is None
        gov = None if tbl.governing is None else tbl.governing[k]
        tp = None if tbl.t_peak is None else tbl.t_peak[k]
        line = (f"<tr><td>{_esc(node)}</td><td>{_esc(r['dof'] if r['dof'] is not None else '')}</td>"
                f"<td>{r['transient_g']:.2f}</td><td>{r['bound_g']:.2f}</td>"
                f"<td class='{cls}'>{'—' if v is None else f'{v:.2f}'}</td>"
                f"<td>{r['eq31_g']:.2f}</td><td>{r['eq32_g']:.2f}</td><td>{_tuning(gov)}</td><td>{_fmt(tp)}</td>")
        if cal:
            line += _calibrated_cells(r, "calibrated_g", ".2f")
        if paper:
            p = PAPER_TABLE1.get(r["label"])
            line += f"<td>{'' if p is None else f'{p[0]:.2f}'}</td><td>{'' if p is None else f'{p[1]:.2f}'}</td>"
        out.append(line + "</tr>")
    out.append("</table>")
    return "\n".join(out) + _floor_note(floor, "g", n_dash) + _calibration_html(tbl)


def _calibrated_cells(r: Mapping[str, Any], key: str, fmt: str) -> str:
    """Calibrated value, factor and class cells of a row ("none" without a calibrated value)."""
    v, f = r.get(key), r.get("factor")
    return (f"<td>{'none' if v is None else format(v, fmt)}</td><td>{'—' if f is None else f'{f:.3f}'}</td>"
            f"<td>{_esc(r.get('output_class') or '')}</td>")


def _calibration_html(tbl: Any) -> str:
    """Which factor was applied and why (nothing without a coverage)."""
    if tbl.coverage is None:
        return ""
    items = "".join(f"<li>{_esc(b)}</li>" for b in tbl.calibration_notes())
    return (f"<p class='note'>Calibrated = factor &times; GMSS bound, for {tbl.coverage:.0%} coverage of the "
            f"validation campaign (docs/validation.md); factors applied:</p><ul class='note'>{items}</ul>")


def _loads_html(a: Analysis, quantity: str) -> str:
    """A load table: transient, bound, ratio, Eq. 33/34, governing tuning and time of peak, N / N m."""
    from gmss_ros.dynamics.monitor import shown_ratio

    tbl = a.tables[quantity]
    floor = tbl.ratio_floor
    col = {"eq31": "Eq. 34", "eq32": "Eq. 33", "max": "max(Eq. 33, Eq. 34)", "min": "min(Eq. 33, Eq. 34)"}[
        tbl.bound_rule]
    out = [f"<table><tr><th class='l'>{'Interface DOF' if quantity == 'interface_force' else 'Member'}</th>"
           "<th>Unit</th><th>Transient</th><th>GMSS bound</th><th>Ratio</th><th>Eq. 33</th><th>Eq. 34</th>"
           "<th>Governing tuning</th><th>Time of peak [s]</th>"
           + (f"<th>Calibrated ({tbl.coverage:.0%})</th><th>Factor</th><th>Class</th>" if tbl.coverage else "")
           + "</tr>"]
    n_dash = 0
    units = sorted({r["unit"] for r in tbl.rows})
    for r in tbl.rows:
        v = shown_ratio(r, floor)
        n_dash += v is None
        cls = "ok" if r["bound"] >= r["transient"] else "bad"
        out.append(f"<tr><td class='l'>{_esc(r['label'])}</td><td>{_esc(r['unit'])}</td>"
                   f"<td>{r['transient']:.4g}</td><td>{r['bound']:.4g}</td>"
                   f"<td class='{cls}'>{'—' if v is None else f'{v:.2f}'}</td><td>{r['eq33']:.4g}</td>"
                   f"<td>{r['eq34']:.4g}</td><td>{_tuning(r['tuning'])}</td><td>{_fmt(r['t_peak'])}</td>"
                   + (_calibrated_cells(r, "calibrated", ".4g") if tbl.coverage else "") + "</tr>")
    out.append("</table>")
    what = ("Interface force: force from the launch vehicle on the spacecraft at each interface DOF, Eq. 11 "
            "(F_I = m_ii q&#776;_i + c_ii q&#775;_i + k_ii q_i + m_is q&#776;_s), recovered from the coupled transient. "
            "Eq. 34 column: the modal-acceleration form ‖m_is Q&#776;_s‖ + interface part of m_ii q&#776;_i + k_ii q_i; "
            "Eq. 33 column: the modal-displacement form ‖m_is ω_s² Q_s‖ + part of (m_ii − m_is m_si) q&#776;_i + k_ii q_i "
            "(Eq. 11 bounded as the paper bounds member loads)." if quantity == "interface_force" else
            "Member load C_ba u_a of the coupled transient (Eq. 33, mode-displacement recovery). Eq. 33 and "
            "Eq. 34 columns: the paper's modal-displacement and modal-acceleration bounds.")
    return ("\n".join(out) + _floor_note(floor, "/".join(units), n_dash) + _calibration_html(tbl)
            + f"<p class='note'>{what} GMSS bound: envelope over the tunings of {col} (design column "
            f"{_esc(tbl.bound_rule)}); governing tuning: the tuning where that envelope is reached. Values in "
            f"{' and '.join(units)}. Data: <a href=\"table1_{quantity}.json\">table1_{quantity}.json</a>.</p>")


def _modes_html(a: Analysis, n_cols: int = 4) -> str:
    lv, sc = a.launch_vehicle, a.spacecraft
    f = a.coupled_hz
    n_rigid = int(np.sum(f < 1e-3))
    el_hz = np.sort(lv.omega[~lv.rigid]) / (2 * np.pi)
    el_txt = f", elastic {el_hz[0]:.3f} to {el_hz[-1]:.1f} Hz" if el_hz.size else ""
    cells = [f"<tr><td>{k + 1}</td><td>{'rigid' if v < 1e-3 else f'{v:.3f}'}</td></tr>" for k, v in enumerate(f)]
    head = ("<p>Coupled free-free system (Eq. 12): "
            f"{f.size} modes = {lv.n_modes} LV modes + {sc.n_modes} SC fixed-interface modes; "
            f"{n_rigid} rigid-body modes (below 1 mHz); elastic {f[n_rigid]:.3f} to {f[-1]:.1f} Hz. "
            f"LV alone: {int(lv.rigid.sum())} rigid + {el_hz.size} elastic modes{el_txt}. "
            f"SC fixed-interface modes: {', '.join(f'{x:.2f}' for x in sc.frequencies_hz)} Hz.</p>"
            if f.size > n_rigid else "<p>Coupled system: rigid-body modes only.</p>")
    per = max(1, int(math.ceil(len(cells) / n_cols)))
    tables = ["<table><tr><th>Mode</th><th>f [Hz]</th></tr>" + "".join(cells[i:i + per]) + "</table>"
              for i in range(0, len(cells), per)]
    return head + "<div class='cols'>" + "".join(tables) + "</div>"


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
                 run: RunRecord | None = None, progress: Callable[[int], None] | None = None,
                 spec: SpecCurve | None = None, design_limit_g: float = 0.0) -> Path:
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
    spec : SpecCurve, optional
        A user's SRS specification (:func:`gmss_ros.report.read_spec`), overlaid on the SRS
        and checked: the exceedance per DOF is tabulated (``spec_check.json`` too).
    design_limit_g : float
        Design limit load, g (0 = none), of the verdict over every output
        (:func:`gmss_ros.report.analysis.verdict_line`, the bounds node's rule).

    Returns
    -------
    Path
        The ``index.html`` written.

    Notes
    -----
    Also writes ``table1.json`` (the rows, as ``gmss table1 --json``), ``table1.txt``
    (as ``gmss table1``), ``table1_<quantity>.json`` per load quantity and ``srs.csv``
    (frequency and SRS per output DOF, m/s², as ``/gmss/envelope``).
    Everything is local: the page needs no network to be viewed.
    """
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
    figs, f_srs, S = _figures(a, out, run, overlay, Q, step, spec)
    exceed = None
    if spec is not None and S is not None:
        exceed = spec_exceedance(spec, f_srs, S, [r["label"] for r in a.table.rows])
    _write_data(a, out, f_srs, S, exceed)
    title = title or f"GMSS loads report: {a.spacecraft.name} on {a.launch_vehicle.name}"
    img = {k: _img(p, out, k, embed) for k, p in figs.items()}
    run_html, run_note = _run_section(a, run, overlay)
    page = _PAGE.format(
        title=_esc(title), css=_CSS, info=_info_html(a, command, extra),
        warnings="".join(f"<p class='warn'>Warning: {_esc(w)}</p>" for w in a.warnings),
        verdict=_overall_html(a, design_limit_g) + _verdict_html(a.table), table1=_table1_html(a),
        bound_rule=_esc(a.table.bound_rule),
        paper_note=_PAPER_NOTE if a.paper else _NO_PAPER_NOTE,
        img_table1=img["table1"], run=run_html, run_note=run_note, img_accelerations=img["accelerations"],
        loads=_loads_section(a, img), srs=_srs_html(a, f_srs, S, Q, img, spec, exceed), img_forces=img["forces"],
        modes=_modes_html(a), model=_model_html(a))
    index = out / "index.html"
    tmp = out / ".index.html.tmp"
    tmp.write_text(page, encoding="utf-8")
    os.replace(tmp, index)
    step(1)
    return index


def _figures(a: Analysis, out: Path, run: RunRecord | None, overlay: Sequence[str], Q: float,
             step: Callable[[int], None], spec: SpecCurve | None = None) -> tuple[dict, Any, Any]:
    """The PNG figures (``step(1)`` after each): name -> path, and the SRS (f, S) or (None, None)."""
    figs = {"table1": plot_table1(a, out / "table1.png")}
    step(1)
    figs["accelerations"] = plot_accelerations(a, out / "accelerations.png", run=run, overlay=overlay)
    step(1)
    for q, _, _ in LOADS:
        if q in a.tables and q in a.histories:
            figs[q] = plot_loads(a, q, out / f"{q}.png")
        step(1)
    try:
        figs["srs"], f_srs, S = plot_srs(a, out / "srs.png", Q=Q, spec=spec)
    except ModuleNotFoundError as exc:  # gmss_ros.dynamics.srs not in this checkout yet
        if exc.name != "gmss_ros.dynamics.srs":
            raise
        f_srs = S = None
    step(1)
    figs["forces"] = plot_forces(a, out / "forces.png")
    step(1)
    return figs, f_srs, S


def _write_data(a: Analysis, out: Path, f_srs: Any, S: Any, exceed: Any = None) -> None:
    """``table1.json`` (as ``gmss table1 --json``), ``table1.txt``, ``table1_<load>.json``, ``srs.csv`` (m/s²)
    and ``spec_check.json`` (with a spec)."""
    import json

    (out / "table1.json").write_text(a.table.to_json(indent=1) + "\n", encoding="utf-8")
    text = a.table.format()
    for q, _, _ in LOADS:
        if q in a.tables:
            tbl = a.tables[q]
            (out / f"table1_{q}.json").write_text(tbl.to_json(indent=1) + "\n", encoding="utf-8")
            text += "\n\n" + tbl.format()
    (out / "table1.txt").write_text(text + "\n", encoding="utf-8")
    hdr = "frequency_hz," + ",".join(f"{r['label']} [m/s^2]" for r in a.table.rows)
    if S is not None:
        np.savetxt(out / "srs.csv", np.column_stack([f_srs, S]), delimiter=",", header=hdr, comments="",
                   fmt="%.6g")
    if exceed is not None:
        (out / "spec_check.json").write_text(json.dumps(exceed, indent=1) + "\n", encoding="utf-8")


def _loads_section(a: Analysis, img: Mapping[str, str]) -> str:
    """Section 3: one table and one history figure per load quantity."""
    parts = []
    for n, (q, title, _) in enumerate(LOADS):
        if q not in a.tables:
            if q == "member_load":
                parts.append(f"<h3>3.{n + 1}. {title}</h3><p class='note'>The spacecraft model has no members "
                             "(no <code>members</code> / member_coefficients in its model file).</p>")
            continue
        parts.append(f"<h3>3.{n + 1}. {title}</h3>\n{_verdict_html(a.tables[q])}\n{_loads_html(a, q)}\n"
                     + img.get(q, ""))
    return "\n".join(parts)


def _overall_html(a: Analysis, design_limit_g: float) -> str:
    """The verdict over every output (the ``gmss report`` line), whatever the tables show."""
    from .analysis import verdict_line

    text = verdict_line(a, None, design_limit_g)
    return (f"<p class='{'ok' if text.startswith('OK') else 'bad'}'>Every output (the bounds node's rule): "
            f"{_esc(text)}.</p>\n")


def _verdict_html(tbl: Any) -> str:
    """One line: is every bound at least its transient?"""
    from gmss_ros.dynamics.monitor import shown_ratio

    rows = tbl.rows
    acc = tbl.quantity == "acceleration"
    tk, bk = ("transient_g", "bound_g") if acc else ("transient", "bound")
    what = {"acceleration": "output DOFs", "interface_force": "interface DOFs", "member_load": "members"}.get(
        tbl.quantity, "rows")
    ratios = [v for v in (shown_ratio(r, tbl.ratio_floor) for r in rows) if v is not None]
    n_ok = sum(r[bk] >= r[tk] for r in rows)
    span = f" (bound/transient {min(ratios):.2f} to {max(ratios):.2f})" if ratios else ""
    bad = [r[bk] / r[tk] for r in rows if not r[bk] >= r[tk] and r[tk] > 0]
    line = (f"<p class='ok'>GMSS bound &ge; coupled transient at all {len(rows)} {what}{span}.</p>"
            if n_ok == len(rows) else
            f"<p class='bad'>GMSS bound below the coupled transient at {len(rows) - n_ok} of {len(rows)} "
            f"{what} (min ratio {min(bad, default=0.0):.2f}): see the table.</p>")
    return line if tbl.coverage is None else line + _calibrated_verdict_html(tbl, tk, what)


def _calibrated_verdict_html(tbl: Any, tk: str, what: str) -> str:
    """With a coverage, the line the levels follow: the transient against the calibrated value of every row
    (:func:`gmss_ros.dynamics.monitor.output_level`; a row without a calibrated value is never OK)."""
    from gmss_ros.dynamics.monitor import output_level

    ck = "calibrated_g" if tbl.quantity == "acceleration" else "calibrated"
    bk = "bound_g" if tbl.quantity == "acceleration" else "bound"
    calibrated = [r for r in tbl.rows if r.get(ck) is not None]
    n_none = len(tbl.rows) - len(calibrated)
    n_over = sum(output_level(r[tk], r[bk], calibrated=r[ck], coverage=tbl.coverage)[0] != "ok" for r in calibrated)
    n_cal = len(calibrated)
    text = (f"Calibrated value ({tbl.coverage:.0%} coverage) &ge; coupled transient at {n_cal - n_over} of {n_cal} "
            f"{what} that have one")
    if n_over:
        text += f"; below it at {n_over}"
    if n_none:
        text += f"; {n_none} without a calibrated value (never OK)"
    return f"\n<p class='{'bad' if n_over or n_none else 'ok'}'>{text}.</p>"


def _info_html(a: Analysis, command: str | None, extra: Mapping[str, str] | None) -> str:
    """Rows of the run-information table (record, samples, options, date, command, extras)."""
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
    return "".join(f"<tr><th class='l'>{_esc(k)}</th><td>{_esc(v)}</td></tr>" for k, v in info)


def _run_section(a: Analysis, run: RunRecord | None, overlay: Sequence[str]) -> tuple[str, str]:
    """Section 1b (a ``gmss demo`` run beside the offline rows) and the note under the accelerations."""
    if run is None:
        return "", ""
    run_html = "<h2>1b. ROS 2 run (gmss demo) vs offline analysis</h2>\n" + _run_html(a, run)
    run_note = ""
    if overlay:
        run_note = ("Dotted orange: the accelerations recorded from the ROS 2 pipeline where they differ from the "
                    f"offline ones by more than 0.001 g ({', '.join(overlay)}).")
    elif run.acc_times is not None:
        run_note = ("The accelerations recorded from the ROS 2 pipeline agree with these curves within 0.001 g at "
                    "every DOF (section 1b), so they are not drawn separately.")
    return run_html, run_note


def _srs_html(a: Analysis, f_srs: Any, S: Any, Q: float, img: Mapping[str, str], spec: SpecCurve | None = None,
              exceed: Any = None) -> str:
    """Section 4: the SRS figure, its note and the spec check, or why it is missing."""
    if S is None:
        return "<p class='warn'>SRS not available: gmss_ros.dynamics.srs is not part of this installation.</p>"
    el = a.coupled_hz[a.coupled_hz >= 1e-3]
    low = f" (the lowest elastic coupled mode is {el[0]:.3g} Hz)" if el.size else ""
    out = [f'<p class="note">Maximax absolute-acceleration SRS of the coupled SC accelerations, Q = {Q:g}, '
           f"1/6-octave frequencies {f_srs[0]:g}-{f_srs[-1]:g} Hz{low}: the same grid, range and unit (m/s², "
           f"right axis in g) as the bounds node's <code>{_esc(topics.ENVELOPE)}</code> (parameters "
           f"<code>srs_f_min</code>, <code>srs_f_max</code>, <code>srs_points_per_octave</code>). Dashed: each "
           "DOF's GMSS acceleration bound; at high frequency the SRS tends to the transient peak, which the "
           f'bound covers. Data: <a href="srs.csv">srs.csv</a> (m/s²).</p>\n{img["srs"]}']
    if spec is not None and exceed is not None:
        bad = [e for e in exceed if e["exceeds"]]
        checked = [e for e in exceed if e["n_checked"]]
        name = _esc(Path(spec.source).name)
        if not checked:
            out.append(f"<p class='warn'>Spec {name}: its range {spec.freq[0]:g}-{spec.freq[-1]:g} Hz does not "
                       "overlap the SRS frequencies: nothing checked.</p>")
        elif bad:
            out.append(f"<p class='bad'>Spec {name}: the SRS exceeds the spec at {len(bad)} of {len(exceed)} DOFs "
                       f"({', '.join(_esc(e['label']) for e in bad)}).</p>")
        else:
            out.append(f"<p class='ok'>Spec {name}: the SRS stays below the spec at all {len(exceed)} DOFs.</p>")
        rows = ["<table><tr><th class='l'>DOF</th><th>max SRS / spec</th><th>at [Hz]</th>"
                "<th>frequencies above the spec</th></tr>"]
        for e in exceed:
            cls = "bad" if e["exceeds"] else "ok"
            rows.append(f"<tr><td class='l'>{_esc(e['label'])}</td><td class='{cls}'>{_fmt(e['worst_ratio'])}</td>"
                        f"<td>{_fmt(e['at_hz'], '.3g')}</td><td>{e['n_exceed']} of {e['n_checked']}</td></tr>")
        rows.append("</table>")
        out.append("\n".join(rows) + f"<p class='note'>Spec curve {name} ({spec.freq.size} points, "
                   f"{spec.freq[0]:g}-{spec.freq[-1]:g} Hz, log-log interpolated, m/s²) checked at the SRS frequencies "
                   'inside its range. Data: <a href="spec_check.json">spec_check.json</a>.</p>')
    return "\n".join(out)


_PAPER_NOTE = ("The paper's columns are its Table 1, for reference: the shipped example re-creates the paper's Galileo "
               "model and forcing, it is not the same model, so the numbers are expected to differ.")
_NO_PAPER_NOTE = ("The paper's Table 1 is not shown: this is not the shipped example's record (its numbers belong to "
                  "the paper's event, not to this one).")


#: The page; every field is filled by :func:`write_report` (already escaped where it is text).
_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<meta name="viewport" content="width=device-width, initial-scale=1"><style>{css}</style></head>
<body>
<h1>{title}</h1>
<p class="note">Generalized modal shock spectra (GMSS) bounds of the spacecraft accelerations, interface forces and
member loads beside the exact coupled transient (equation numbers of the GMSS paper, J. Spacecraft 1984).</p>
<table class="meta">{info}</table>
{warnings}
<h2>1. Table 1: transient vs GMSS bound</h2>
{verdict}
{table1}
<p class="note">Transient: peak |acceleration| of the coupled SC/LV transient (Eq. 12, all modes, Eq. 30).
GMSS bound: envelope over the tunings of {bound_rule} (Eq. 31 and Eq. 32 shown too); governing tuning: where that
envelope is reached. Ratio = bound / transient. {paper_note}
Data: <a href="table1.json">table1.json</a>, <a href="table1.txt">table1.txt</a>.</p>
{img_table1}
{run}
<h2>2. Spacecraft accelerations vs GMSS bounds</h2>
<p class="note">Coupled transient (blue) with the GMSS bound as &plusmn;bound (red dashed); the dot marks the peak.
{run_note}</p>
{img_accelerations}
<h2>3. Loads: interface forces and member loads vs GMSS bounds</h2>
<p class="note">Coupled transient (blue) with the GMSS bound as &plusmn;bound (red dashed), in N or N m (axes scaled
to kN / MN where that reads better); the dot marks the peak.</p>
{loads}
<h2>4. Shock response spectra</h2>
{srs}
<h2>5. Force histories</h2>
<p class="note">Elastic LV modes are mass-normalised (&Phi;<sub>N</sub><sup>T</sup> M &Phi;<sub>N</sub> = I with M in
kg), so their modal forces F<sub>&ell;</sub> = &Phi;<sub>J&ell;</sub><sup>T</sup> F<sub>J</sub> are in N/&radic;kg;
the rigid-body modes are a rigid-body transformation (N for translations, N m for rotations).</p>
{img_forces}
<h2>6. Coupled modes</h2>
{modes}
<h2>7. Models</h2>
{model}
<p class="note">Written by gmss_ros (<code>gmss report</code>). All figures are local files; no network needed.</p>
</body></html>
"""
