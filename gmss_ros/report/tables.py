"""The text and JSON forms of an offline analysis' tables (what ``gmss table1`` prints).

:func:`table1_text` is the paper's Table 1 layout (transient vs shock-spectra acceleration in g,
Eqs. 31/32 columns, the paper's values beside the shipped example only) or a load table's
:meth:`~gmss_ros.dynamics.table1.Table1.format`; :func:`json_rows` the rows as JSON-ready
dicts; :func:`header_lines` the forces/models/options lines above the table.  Ratios follow the
one rule :func:`gmss_ros.dynamics.monitor.shown_ratio`; the verdict line is
:func:`gmss_ros.report.analysis.verdict_line`.
"""
from __future__ import annotations

import math
from typing import Any

from .analysis import PAPER_TABLE1

__all__ = ["table1_text", "json_rows", "header_lines", "shows_paper", "calibrated_cells", "calibration_footer"]


def shows_paper(a: Any) -> bool:
    """The paper's columns are shown: the shipped example (``a.paper``) with the paper's outputs in its table."""
    return bool(a.paper) and any(r["label"] in PAPER_TABLE1 for r in a.table.rows)


def table1_text(a: Any, quantity: str = "acceleration") -> str:
    """The table of ``quantity``; the paper's columns only beside the shipped example (``a.paper``)."""
    from gmss_ros.dynamics.monitor import RATIO_FLOOR, RATIO_FLOOR_G, shown_ratio

    tbl = a.tables.get(quantity, a.table)
    if quantity != "acceleration":
        return tbl.format()
    rows = tbl.rows
    floor = tbl.ratio_floor
    paper = a.paper and any(r["label"] in PAPER_TABLE1 for r in rows)
    head = (f"{'Node':>4s} {'DOF':>4s} {'Transient':>10s} {'Shock spectra':>14s} {'Ratio':>6s} {'Eq.31':>7s} "
            f"{'Eq.32':>7s}")
    cal = tbl.coverage is not None
    if cal:
        head += f" {'Calibrated':>10s} {'Factor':>6s}  {'Class':<9s}"
    if paper:
        head += f"   {'Paper tr.':>9s} {'Paper s.s.':>10s}"
    lines = ["Comparison of the transient and generalized shock spectra (acceleration in g's)", head]
    last = object()
    for r in rows:
        node = "" if r["node"] == last else (str(r["node"]) if r["node"] is not None else r["label"])
        last = r["node"]
        dof = "" if r["dof"] is None else str(r["dof"])
        ratio = shown_ratio(r, floor)
        line = (f"{node:>4s} {dof:>4s} {r['transient_g']:10.2f} {r['bound_g']:14.2f} "
                f"{'—' if ratio is None else f'{ratio:.2f}':>6s} {r['eq31_g']:7.2f} {r['eq32_g']:7.2f}")
        if cal:
            line += calibrated_cells(r["calibrated_g"], r["factor"], r["output_class"], 10)
        if paper and r["label"] in PAPER_TABLE1:
            pt, ps = PAPER_TABLE1[r["label"]]
            line += f"   {pt:9.2f} {ps:10.2f}"
        lines.append(line)
    if any(shown_ratio(r, floor) is None for r in rows):
        lines.append(f"— : transient below {floor:.3g} g (the ratio floor: {100 * RATIO_FLOOR:g} % of the largest "
                     f"transient, at least {RATIO_FLOOR_G:g} g); the ratio of two near-zero values is not shown")
    return "\n".join(lines + calibration_footer(tbl))


def calibrated_cells(value: Any, factor: Any, output_class: Any, width: int) -> str:
    """The calibrated-value cells of a printed acceleration row: value (g), factor, class; ``none`` without one."""
    if value is None or factor is None:
        return f" {'none':>{width}s} {'—':>6s}  {output_class or '':<9s}"
    return f" {float(value):{width}.2f} {float(factor):6.3f}  {output_class or '':<9s}"


def calibration_footer(tbl: Any) -> list[str]:
    """Which factor was applied to the rows of ``tbl`` and why (none without a coverage)."""
    if tbl.coverage is None:
        return []
    return ([f"Calibrated = factor x shock spectra, for {tbl.coverage:.0%} coverage of the validation campaign "
             "(docs/validation.md); factors applied:"] + [f"  {b}" for b in tbl.calibration_notes()])


def json_rows(a: Any, quantity: str = "acceleration") -> list:
    """Rows of ``quantity`` as JSON-ready dicts: non-finite floats -> null; a ratio below the floor -> null with
    ``ratio_note`` saying why."""
    from gmss_ros.dynamics.monitor import shown_ratio

    tbl = a.tables.get(quantity, a.table)
    floor = tbl.ratio_floor
    out = []
    labels = list(a.spacecraft.labels)
    for r in tbl.to_data():
        if quantity == "acceleration" and tbl.governing is not None and tbl.t_peak is not None:
            k = labels.index(r["label"])  # governing tuning and time of peak, as in the report's table
            r = {**r, "tuning": float(tbl.governing[k]), "t_peak": float(tbl.t_peak[k])}
        d = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()}
        if shown_ratio(r, floor) is None:
            d["ratio"] = None
            d["ratio_note"] = (f"transient below the ratio floor {floor:.6g} "
                               f"{'g' if quantity == 'acceleration' else d.get('unit', '')}".rstrip()
                               + ": the ratio of two near-zero values is not meaningful")
        out.append(d)
    return out


def header_lines(a: Any, source: str, models: str, quantity: str = "acceleration",
                 design_limit_g: float = 0.0) -> list[str]:
    """``Forces:``, ``Models:`` and ``GMSS:`` lines above the table (``source``/``models``: where they came from)."""
    meta = a.table.meta
    tun = ", ".join(f"{100 * x:+g} %" if x else "0" for x in meta["tunings"])
    col = a.table.bound_rule if quantity == "acceleration" else {
        "eq31": "eq34 (modal acceleration, as eq31)", "eq32": "eq33 (modal displacement, as eq32)"}.get(
        a.table.bound_rule, f"{a.table.bound_rule} of eq33/eq34")
    limit = f", design limit {design_limit_g:g} g" if design_limit_g > 0 else ""
    cov = a.table.coverage
    cal = "" if cov is None else f"; calibrated values for {cov:.0%} coverage (verdict against them)"
    return [f"Forces:  {source}",
            f"Models:  {models} (spacecraft {a.spacecraft.name}, launch vehicle {a.launch_vehicle.name})",
            f"GMSS:    method {meta['method']}, tunings {tun}, shock spectra = {col} envelope{limit}{cal}"]
