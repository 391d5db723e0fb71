"""The campaign's tables: per-case rows, the envelope and the SRS envelope as CSV/JSON, and as text.

Files (in the output directory): ``cases.csv`` (one line per case and output, failed
cases with their error), ``envelope.csv`` and ``envelope.json`` (one line per output:
max transient and max bound over the cases with their governing cases, conservatism,
status, the cases whose own bound was below their transient; the JSON also lists the
outputs outside the envelope that some case did not bound), ``srs_envelope.csv``
(frequency, then one column per DOF, g).

Status of an output (:func:`status_of`): ``OK`` only when every case bounded it (each case's
bound >= that case's transient, the bounds node's rule) and every case ran; ``WARN`` (or
``ERROR``) when some case did not, with the governing case (smallest ratio) and the count named
in ``status_note``; ``INCOMPLETE`` when every case that ran bounded it but some cases failed;
``NO BOUND`` for a quantity without a bound.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Sequence

from .envelope import EnvelopeRow, mean_conservatism

__all__ = ["status_of", "status_note", "verdict_line", "write_tables", "format_envelope", "calibration_notes"]

_CASE_COLS = ("case_id", "event", "payload", "launch_vehicle", "status", "error", "quantity", "label", "unit",
              "transient", "bound", "bound_a", "bound_b", "ratio")
_ENV_COLS = ("quantity", "label", "unit", "transient", "transient_case", "bound", "bound_case", "conservatism",
             "min_case_ratio", "min_ratio_case", "n_cases", "cases_not_bounded", "governing_case", "governing_ratio",
             "status", "status_note")
#: The envelope columns added when the campaign has a ``coverage`` (calibrated design values; absent without one).
_CAL_COLS = ("calibrated", "calibrated_case", "factor", "coverage")
#: The per-case columns added with a ``coverage`` (empty ``calibrated``: the class has no calibrated value).
_CASE_CAL_COLS = ("calibrated", "factor", "output_class", "coverage")


def _env_cols(env: Sequence[EnvelopeRow]) -> tuple:
    return _ENV_COLS + (_CAL_COLS if any(e.coverage is not None for e in env) else ())


def _what_fails(row: EnvelopeRow) -> str:
    """What a case's level compared: the bound, or the calibrated value with a coverage."""
    if row.coverage is None:
        return "bound < transient"
    if row.factor is None:
        return f"no calibrated value at {row.coverage:.0%} coverage (class not calibrated)"
    return f"calibrated value ({row.coverage:.0%} coverage) < transient"


def status_of(row: EnvelopeRow, complete: bool) -> str:
    """``OK`` (every case bounded it, every case ran), ``WARN`` / ``ERROR`` (some case's bound below its
    transient: :attr:`EnvelopeRow.level`), ``INCOMPLETE`` (some cases failed), ``NO BOUND``."""
    if row.bound is None:
        return "NO BOUND"
    if row.level != "ok":
        return str(row.level).upper()
    return "OK" if complete else "INCOMPLETE"


def status_note(row: EnvelopeRow, complete: bool) -> str:
    """Why the status is not OK, naming the governing case ("" for OK / NO BOUND)."""
    if row.bound is not None and row.level != "ok":
        k = len(row.not_bounded)
        ratio = f", ratio {row.governing_ratio:.3g}" if row.governing_ratio is not None else ""
        env = "" if row.bounded else "; the enveloped bound is below the enveloped transient too"
        return (f"{_what_fails(row)} in {k} of {row.n_cases} cases: governing case {row.governing_case}{ratio}"
                + env + ("" if complete else "; some cases failed"))
    if row.bound is not None and not complete:
        return "some cases failed: enveloped over the cases that ran"
    return ""


def _named(items: Sequence, limit: int = 5) -> str:
    """``quantity label (governing case, ratio)``, the first ``limit`` by name, then a count."""
    names = ", ".join(f"{x['quantity']} {x['label']} ({x['governing_case']}"
                      + (f", ratio {x['governing_ratio']:.3g})" if x["governing_ratio"] is not None else ")")
                      for x in items[:limit])
    return names + (f", ... ({len(items) - limit} more)" if len(items) > limit else "")


def verdict_line(env: Sequence[EnvelopeRow], complete: bool, outside: Sequence[dict] = ()) -> str:
    """The envelope's verdict for the command's summary line: OK, or the outputs not OK with their governing
    cases (the first few by name); then the outputs outside the envelope that some case did not bound
    (:func:`gmss_ros.campaign.envelope.outside_envelope`), so that an OK never hides them."""
    bad = [e for e in env if e.bound is not None and e.level != "ok"]
    n = sum(1 for e in env if e.bound is not None)
    if not n:
        text = "envelope INCOMPLETE: no output enveloped (no case ran)" if not complete else "envelope: no output"
    elif not bad:
        what = "bounded" if env[0].coverage is None else f"kept within the calibrated value ({env[0].coverage:.0%})"
        text = f"envelope {'OK' if complete else 'INCOMPLETE'}: every case {what} all {n} outputs" + (
            "" if complete else " (of the cases that ran)")
    else:
        worst = "ERROR" if any(e.level == "error" for e in bad) else "WARN"
        what = "bound < transient" if bad[0].coverage is None else (
            f"calibrated value ({bad[0].coverage:.0%} coverage) < transient, or no calibrated value,")
        text = f"envelope {worst}: {what} in some case at {len(bad)} of {n} outputs: " + _named(
            [{"quantity": e.quantity, "label": e.label, "governing_case": e.governing_case,
              "governing_ratio": e.governing_ratio} for e in bad])
    if outside:
        word = "ERROR" if any(x["level"] == "error" for x in outside) else "WARN"
        text += (f"; {word} outside the envelope (not among the campaign's dofs/outputs): bound < transient in some "
                 f"case at {len(outside)} more output{'s' if len(outside) > 1 else ''}: {_named(outside)}")
    return text


def _csv_value(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return v


def _env_values(e: EnvelopeRow, complete: bool) -> dict:
    """The envelope columns of one output (:data:`_ENV_COLS`)."""
    extra = {"cases_not_bounded": len(e.not_bounded), "status": status_of(e, complete),
             "status_note": status_note(e, complete)}
    return {k: extra[k] if k in extra else getattr(e, k) for k in _env_cols([e])}


def write_tables(out_dir: str | Path, results: Sequence[dict], env: Sequence[EnvelopeRow], srs_env: dict | None,
                 *, complete: bool, info: dict) -> list[Path]:
    """Write cases.csv, envelope.csv/.json and srs_envelope.csv; returns the paths."""
    from .envelope import outside_envelope

    outside = outside_envelope(results)
    out = Path(out_dir)
    paths = []
    p = out / "cases.csv"
    cols = _CASE_COLS + (_CASE_CAL_COLS if any(e.coverage is not None for e in env) else ())
    with open(p, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for res in results:
            spec = res.get("spec", {})
            base = [res["case_id"], spec.get("event"), spec.get("payload"), spec.get("launch_vehicle"),
                    res["status"], res.get("error") or ""]
            if not res["rows"]:
                w.writerow(base + [""] * (len(cols) - len(base)))
            for r in res["rows"]:
                w.writerow(base + [_csv_value(r.get(k)) for k in cols[6:]])
    paths.append(p)
    p = out / "envelope.csv"
    with open(p, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(_env_cols(env))
        for e in env:
            w.writerow([_csv_value(v) for v in _env_values(e, complete).values()])
    paths.append(p)
    p = out / "envelope.json"
    data = {**info, "complete": complete, "mean_conservatism": mean_conservatism(env),
            "verdict": verdict_line(env, complete, outside),
            "envelope": [{**_env_values(e, complete), "not_bounded_cases": list(e.not_bounded)} for e in env],
            "not_bounded_outside_envelope": outside}
    p.write_text(json.dumps(data, indent=1, allow_nan=False), encoding="utf-8")
    paths.append(p)
    if srs_env is not None:
        p = out / "srs_envelope.csv"
        with open(p, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["frequency_hz", *[f"{lab}_g" for lab in srs_env["labels"]]])
            for k, f in enumerate(srs_env["frequency_hz"]):
                w.writerow([repr(f), *[_csv_value(col[k]) for col in srs_env["values_g"]]])
        paths.append(p)
    return paths


def _fmt(v: float | None, unit: str) -> str:
    if v is None:
        return "-"
    if unit == "g":
        return f"{v:.3f}"
    return f"{v:.4g}"


def format_envelope(env: Sequence[EnvelopeRow], complete: bool) -> str:
    """The envelope as a text table, one block per quantity."""
    lines = []
    cal = any(e.coverage is not None for e in env)
    for q in dict.fromkeys(e.quantity for e in env):
        rows = [e for e in env if e.quantity == q]
        lines.append(f"{q} ({rows[0].unit}{' / ' + rows[-1].unit if rows[-1].unit != rows[0].unit else ''}):")
        lines.append(f"  {'output':<14s} {'max transient':>13s} {'governing case':<26s} {'max bound':>11s} "
                     f"{'governing case':<26s} {'bound/tr':>8s}  " + (f"{'calibrated':>11s} {'factor':>6s}  "
                                                                     if cal else "") + "status")
        for e in rows:
            cons = "-" if e.conservatism is None or not math.isfinite(e.conservatism) else f"{e.conservatism:.2f}"
            note = status_note(e, complete) if e.bound is not None and e.level != "ok" else ""
            cells = ""
            if cal:
                cells = (f"{'none' if e.calibrated is None else _fmt(e.calibrated, e.unit):>11s} "
                         f"{'—' if e.factor is None else format(e.factor, '.3f'):>6s}  ")
            lines.append(f"  {e.label:<14s} {_fmt(e.transient, e.unit):>13s} {e.transient_case:<26s} "
                         f"{_fmt(e.bound, e.unit):>11s} {(e.bound_case or '-'):<26s} {cons:>8s}  {cells}"
                         f"{status_of(e, complete)}" + (f" ({note})" if note else ""))
    mc = mean_conservatism(env)
    if mc:
        lines.append("mean envelope conservatism (bound / transient): "
                     + ", ".join(f"{q} {v:.2f}" for q, v in mc.items()))
    return "\n".join(lines)


def calibration_notes(results: Sequence[dict]) -> list[str]:
    """With a ``coverage``: the header line and the distinct factor bases of the cases' rows (which factor was
    applied to which class, and why); empty without one."""
    rows = [r for res in results if res.get("status") == "ok" for r in res["rows"] if r.get("coverage") is not None]
    if not rows:
        return []
    bases = list(dict.fromkeys(str(r["basis"]) for r in rows if r.get("basis")))
    return ([f"Calibrated = factor x bound, for {rows[0]['coverage']:.0%} coverage of the validation campaign "
             "(docs/validation.md); factors applied:"] + [f"  {b}" for b in bases])
