"""The campaign's HTML report: envelope table, governing cases, per-case ratio heat maps, SRS envelope.

One self-contained file (``report.html``, figures embedded as PNG, no network needed),
written from the stored case results.  Outputs that some case did not bound (WARN, with
the governing case), or that were enveloped over an incomplete set of cases, are marked
so, never as OK (:func:`gmss_ros.campaign.summary.status_of`).
"""
from __future__ import annotations

import base64
import html
import io
import math
from collections import Counter
from pathlib import Path
from typing import Sequence

from .envelope import EnvelopeRow, mean_conservatism, outside_envelope, ratio_matrix
from .summary import calibration_notes, status_note, status_of

__all__ = ["write_report"]

_CSS = """body{font-family:sans-serif;margin:1.5em;max-width:1200px}table{border-collapse:collapse;margin:.5em 0}
td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px}th{background:#eee}td.n{text-align:right}
.OK{background:#d8f0d8}.WARN,.ERROR{background:#f6c6c6;font-weight:bold}.INCOMPLETE{background:#fbe7b5}
.warn{background:#fbe7b5;padding:.5em;border:1px solid #d9a400}.bad{background:#f6c6c6;padding:.5em;border:1px solid #c00}
code{background:#f4f4f4}"""


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def _heat_map(results: Sequence[dict], quantity: str) -> str | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    cases, labels, mat = ratio_matrix(results, quantity)
    if not cases or not labels:
        return None
    R = np.array([[np.nan if v is None else v for v in row] for row in mat], dtype=float)
    if np.all(np.isnan(R)):
        return None
    fig, ax = plt.subplots(figsize=(1.0 + 0.55 * len(labels), 1.2 + 0.22 * len(cases)))
    vmax = max(2.0, float(np.nanmax(R)))
    im = ax.imshow(R, aspect="auto", cmap="viridis", vmin=min(1.0, float(np.nanmin(R))), vmax=vmax)
    bad = np.argwhere(R < 1.0)
    for i, j in bad:
        ax.text(j, i, "x", ha="center", va="center", color="red", fontsize=9, fontweight="bold")
    ax.set_xticks(range(len(labels)), labels, rotation=60, fontsize=8)
    ax.set_yticks(range(len(cases)), cases, fontsize=7)
    ax.set_title(f"{quantity}: bound / transient per case" + (" (x: ratio < 1, not bounded)" if bad.size else ""),
                 fontsize=10)
    fig.colorbar(im, ax=ax, label="ratio")
    out = _png(fig)
    plt.close(fig)
    return out


def _srs_plot(srs_env: dict) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    f = srs_env["frequency_hz"]
    for lab, vals in zip(srs_env["labels"], srs_env["values_g"]):
        ax.loglog(f, [float("nan") if v is None else v for v in vals], label=lab)
    ax.set_xlabel("natural frequency, Hz")
    ax.set_ylabel("SRS envelope over cases, g")
    ax.set_title(f"Maximax absolute-acceleration SRS, Q = {srs_env['q']:g}, envelope over all cases", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    out = _png(fig)
    plt.close(fig)
    return out


def _num(v: float | None, unit: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.3f}" if unit == "g" else f"{v:.4g}"


def write_report(path: str | Path, *, title: str, results: Sequence[dict], env: Sequence[EnvelopeRow],
                 srs_env: dict | None, complete: bool, info: dict) -> Path:
    """Write the HTML report to ``path``; returns it."""
    e = html.escape
    ok = [r for r in results if r["status"] == "ok"]
    failed = [r for r in results if r["status"] != "ok"]
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title><style>{_CSS}</style>"
             f"</head><body><h1>{e(title)}</h1>"]
    parts.append("<table>" + "".join(f"<tr><th style='text-align:left'>{e(str(k))}</th><td>{e(str(v))}</td></tr>"
                                     for k, v in info.items()) + "</table>")
    if failed:
        parts.append(f"<p class='bad'>{len(failed)} of {len(results)} cases FAILED: the envelope below covers only "
                     f"the {len(ok)} cases that ran (status INCOMPLETE). See 'Failed cases'.</p>")
    cal = any(r.coverage is not None for r in env)
    cov = next((r.coverage for r in env if r.coverage is not None), None)
    if cal:
        parts.append("<p>" + "<br>".join(e(line) for line in calibration_notes(results)) + "</p>")
    bad = [r for r in env if r.bound is not None and r.level != "ok"]
    if bad:
        what = (f"the calibrated value ({cov:.0%} coverage) is below that case's transient or the output's class has "
                "none" if cal else "the GMSS bound is below that case's transient")
        parts.append(f"<p class='bad'>{len(bad)} outputs are not bounded in every case (status WARN): in some case "
                     f"{what}, even where the enveloped bound exceeds the enveloped transient: " + "; ".join(
                         f"{e(r.quantity)} {e(r.label)}: {e(status_note(r, complete))}" for r in bad[:20])
                     + (f"; ... ({len(bad) - 20} more, see the table)" if len(bad) > 20 else "") + ".</p>")
    outside = outside_envelope(results)
    if outside:
        parts.append(f"<p class='bad'>Outside the envelope (outputs not among the campaign's dofs/outputs), "
                     f"{len(outside)} outputs were not bounded in some case: " + "; ".join(
                         f"{e(x['quantity'])} {e(x['label'])}: {len(x['cases'])} of {len(ok)} cases, governing case "
                         f"{e(x['governing_case'])}" + (f" (ratio {x['governing_ratio']:.3g})"
                                                          if x["governing_ratio"] is not None else "")
                         for x in outside[:20]) + (f"; ... ({len(outside) - 20} more)" if len(outside) > 20 else "")
                     + ". Add them to the campaign's <code>gmss: dofs</code> / <code>outputs</code> to envelope "
                       "them.</p>")
    mc = mean_conservatism(env)
    if mc:
        parts.append("<p>Mean envelope conservatism (max bound / max transient over the cases, averaged over the "
                     "outputs): " + ", ".join(f"<b>{e(q)}</b> {v:.2f}" for q, v in mc.items()) + "</p>")
    parts.append("<h2>Envelope</h2><p>Per output: the maximum over the cases of the exact coupled transient peak "
                 "and of the GMSS design bound, the case that governs each, and their ratio (conservatism); the "
                 "smallest per-case ratio beside it. OK only when every case's bound is at least that case's "
                 "transient (the bounds node's rule); otherwise WARN, naming the governing case (the smallest "
                 "ratio) and how many cases did not bound it."
                 + (f" With the campaign's coverage ({cov:.0%}) each case's transient is compared with that case's "
                    "calibrated value (factor x bound; an output whose class has none is never OK)." if cal else "")
                 + "</p>")
    for q in dict.fromkeys(r.quantity for r in env):
        rows = [r for r in env if r.quantity == q]
        parts.append(f"<h3>{e(q)}</h3><table><tr><th>output</th><th>unit</th><th>max transient</th>"
                     "<th>governing case</th><th>max bound</th><th>governing case</th><th>bound / transient</th>"
                     "<th>min case ratio</th><th>at case</th><th>cases not bounded</th>"
                     + ("<th>max calibrated</th><th>governing case</th><th>factor</th>" if cal else "")
                     + "<th>status</th></tr>")
        for r in rows:
            st = status_of(r, complete)
            cls = st if st in ("OK", "WARN", "ERROR", "INCOMPLETE") else ""
            note = status_note(r, complete)
            parts.append(f"<tr><td>{e(r.label)}</td><td>{e(r.unit)}</td><td class='n'>{_num(r.transient, r.unit)}</td>"
                         f"<td>{e(r.transient_case)}</td><td class='n'>{_num(r.bound, r.unit)}</td>"
                         f"<td>{e(r.bound_case or '-')}</td><td class='n'>{_num(r.conservatism, '')}</td>"
                         f"<td class='n'>{_num(r.min_case_ratio, '')}</td><td>{e(r.min_ratio_case or '-')}</td>"
                         f"<td class='n'>{len(r.not_bounded) if r.bound is not None else '-'}</td>"
                         + (f"<td class='n'>{_num(r.calibrated, r.unit)}</td><td>{e(r.calibrated_case or '-')}</td>"
                            f"<td class='n'>{'none' if r.factor is None else f'{r.factor:.3g}'}</td>" if cal else "")
                         + f"<td class='{cls}'>{e(st)}{(': ' + e(note)) if note else ''}</td></tr>")
        parts.append("</table>")
    gov = Counter()
    for r in env:
        gov[r.transient_case] += 1
        if r.bound_case:
            gov[r.bound_case] += 1
    parts.append("<h2>Governing cases</h2><p>How many envelope values (transient or bound) each case governs.</p>"
                 "<table><tr><th>case</th><th>governs</th><th>of which transient</th><th>of which bound</th></tr>")
    for cid, n in gov.most_common():
        nt = sum(1 for r in env if r.transient_case == cid)
        parts.append(f"<tr><td>{e(cid)}</td><td class='n'>{n}</td><td class='n'>{nt}</td><td class='n'>{n - nt}</td>"
                     "</tr>")
    parts.append("</table><h2>Per-case ratios</h2>")
    for q in dict.fromkeys(r.quantity for r in env):
        img = _heat_map(results, q)
        if img:
            parts.append(f"<p><img src='{img}' alt='{e(q)} ratio heat map'></p>")
    if srs_env is not None:
        parts.append(f"<h2>SRS envelope over all cases</h2><p><img src='{_srs_plot(srs_env)}' alt='SRS envelope'>"
                     "</p>")
    if failed:
        parts.append("<h2>Failed cases</h2><table><tr><th>case</th><th>error</th></tr>" + "".join(
            f"<tr><td>{e(r['case_id'])}</td><td>{e(r.get('error') or '')}</td></tr>" for r in failed) + "</table>")
    parts.append("<h2>Cases</h2><table><tr><th>case</th><th>event</th><th>payload</th><th>status</th>"
                 "<th>time, s</th><th>worker</th><th>notes</th></tr>")
    for r in results:
        sp = r.get("spec", {})
        t = r.get("elapsed_s")
        parts.append(f"<tr><td>{e(r['case_id'])}</td><td>{e(str(sp.get('event')))}</td>"
                     f"<td>{e(str(sp.get('payload')))}</td><td>{e(r['status'])}</td>"
                     f"<td class='n'>{'' if t is None else f'{t:.2f}'}</td><td>{e(str(r.get('worker') or ''))}</td>"
                     f"<td>{e('; '.join(r.get('notes') or []))}</td></tr>")
    parts.append("</table></body></html>")
    p = Path(path)
    p.write_text("".join(parts), encoding="utf-8")
    return p
