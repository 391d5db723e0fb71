#!/usr/bin/env python3
"""Calibration frontier of the GMSS validation: can any rescaling of an option meet the targets?

Reads ``outputs.npz`` of a validation run (``bench/validate.py``: every output of every case, the
exact transient peak and each option's bound) and asks, per option and per output kind, what a
*uniform* calibration factor c (bound x c) would give:

* ``c_req``: the smallest c with which the bound holds at the target fraction of the outputs
  (accelerations 99 %, interface forces 95 %, member loads 95 %) for the ratios r = bound / transient
  (:func:`required_factor`);
* the median ratio on the large values (transient >= 50 % of the largest of the same quantity in the
  case) and on the envelope over each family's events, at c = 1 and at c = c_req.

The product ``median_large x c_req`` is the lowest median a calibrated option can reach while holding
at the target fraction; the targets are <= 1.4 (large) and <= 1.3 (envelope).  The same is
computed with one factor per (family, output class), a calibration that knows in advance which
class an output belongs to (the most an output-class-aware tuning could do), and for two
combinations of options output by output: the larger of ``unloaded`` and ``rigid`` and their geometric
mean (an interpolation between the no-impedance and the rigid-payload analyses).

Usage::

    .venv/bin/python bench/validation_frontier.py bench/validation       # markdown tables
    .venv/bin/python bench/validation_frontier.py bench/validation --json out.json
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bench.validation.lab import BOUND_RTOL, LARGE  # noqa: E402
from gmss_ros.dynamics.validation_status import RULES  # noqa: E402

#: the validation's targets: fraction bounded per kind, median on large values, on the envelope
TARGET_BOUNDED = {"acceleration": 0.99, "interface_force": 0.95, "member_load": 0.95}
TARGET_MEDIAN_LARGE = 1.4
TARGET_MEDIAN_ENVELOPE = 1.3
PAYLOADS = ("unloaded", "interface_mass", "rigid")


def load(path: Path) -> dict:
    """The arrays of ``outputs.npz`` (transient and bounds as float64)."""
    with np.load(path / "outputs.npz") as d:
        out = {k: d[k] for k in d.files}
    for k in list(out):
        if k == "transient" or k.startswith("bound/"):
            out[k] = out[k].astype(float)
    return out


def estimators(d: dict, kind: str, rule: str) -> dict:
    """``{name: (n,) bound}`` for one kind and rule: every option and two combinations."""
    est = {p: d[f"bound/{p}/{rule}"] for p in PAYLOADS}
    est["max(unloaded, rigid)"] = np.maximum(est["unloaded"], est["rigid"])
    est["geomean(unloaded, rigid)"] = np.sqrt(est["unloaded"] * est["rigid"])
    return est


def envelope(d: dict, sel: np.ndarray, bound: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ratios on the large values of the envelope over each (pair, event family), as in the validation."""
    key = np.stack([d["pair"][sel], np.unique(d["event"], return_inverse=True)[1][sel], d["output"][sel]])
    _, inv = np.unique(key, axis=1, return_inverse=True)
    inv = inv.ravel()
    n = inv.max() + 1
    tr = np.zeros(n)
    b = np.zeros(n)
    np.maximum.at(tr, inv, d["transient"][sel])
    np.maximum.at(b, inv, bound[sel])
    first = np.zeros(n, dtype=int)
    first[inv[::-1]] = np.arange(inv.size)[::-1]
    pair, event, group = d["pair"][sel][first], d["event"][sel][first], d["group"][sel][first]
    cls = np.char.add(np.char.add(d["family"][sel][first], "/"), d["class"][sel][first])
    gkey = np.unique(np.stack([pair, np.unique(event, return_inverse=True)[1],
                               np.unique(group, return_inverse=True)[1]]), axis=1, return_inverse=True)[1].ravel()
    gmax = np.zeros(gkey.max() + 1)
    np.maximum.at(gmax, gkey, tr)
    large = tr >= LARGE * gmax[gkey]
    return b[large] / tr[large], cls[large]


def required_factor(r: np.ndarray, target: float) -> float:
    """Smallest c with ``mean(c r >= 1) >= target``: at most floor((1 - target) n) ratios may stay below 1."""
    m = int(np.floor((1.0 - target) * r.size + 1e-9))
    return float(1.0 / np.sort(r)[min(m, r.size - 1)])


def frontier(d: dict) -> list:
    """One row per (kind, rule, estimator, calibration): bounded fraction, c_req, medians before/after."""
    rows = []
    for kind, rules in RULES.items():
        sel = d["kind"] == kind
        target = TARGET_BOUNDED[kind]
        tr = d["transient"][sel]
        large = d["large"][sel]
        cls = np.char.add(np.char.add(d["family"][sel], "/"), d["class"][sel])
        for rule in rules:
            if any(f"bound/{p}/{rule}" not in d or np.isnan(d[f"bound/{p}/{rule}"][sel]).all() for p in PAYLOADS):
                continue  # a rule this run did not compute
            for name, bound in estimators(d, kind, rule).items():
                r = bound[sel] / tr
                env_r, env_cls = envelope(d, sel, bound)
                ok = r >= 1.0 - BOUND_RTOL
                base = {"kind": kind, "rule": rule, "estimator": name, "n": int(r.size), "target": target,
                        "bounded": float(ok.mean()), "median_large": float(np.median(r[large])),
                        "median_envelope": float(np.median(env_r))}
                # uniform calibration
                c = required_factor(r, target)
                rows.append(dict(base, calibration="uniform", c_req=float(c),
                                 median_large_cal=float(c * np.median(r[large])),
                                 median_envelope_cal=float(c * np.median(env_r)),
                                 bounded_cal=float(np.mean(c * r >= 1.0 - BOUND_RTOL))))
                # one factor per (family, class): each class held at the target on its own
                rc, ec = r.copy(), env_r.copy()
                cs = {}
                for k in np.unique(cls):
                    m = cls == k
                    ck = required_factor(r[m], target)
                    cs[str(k)] = float(ck)
                    rc[m] *= ck
                    ec[env_cls == k] *= ck
                rows.append(dict(base, calibration="per class", c_req=cs,
                                 median_large_cal=float(np.median(rc[large])),
                                 median_envelope_cal=float(np.median(ec)),
                                 bounded_cal=float(np.mean(rc >= 1.0 - BOUND_RTOL))))
    return rows


def format_rows(rows: list) -> str:
    head = ("| kind (rule) | estimator | bounded | median large / envelope | uniform c for the target "
            "| calibrated: median large / envelope | per-class calibrated: median large / envelope |")
    lines = [head, "|" + "---|" * 7]
    by = {}
    for r in rows:
        by.setdefault((r["kind"], r["rule"], r["estimator"]), {})[r["calibration"]] = r
    for (kind, rule, name), v in by.items():
        u, p = v["uniform"], v["per class"]
        lines.append(f"| {kind} ({rule}), target {u['target']:.0%} | {name} | {u['bounded']:.1%} "
                     f"| {u['median_large']:.2f} / {u['median_envelope']:.2f} | {u['c_req']:.2f} "
                     f"| {u['median_large_cal']:.2f} / {u['median_envelope_cal']:.2f} "
                     f"| {p['median_large_cal']:.2f} / {p['median_envelope_cal']:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="directory of a validation run (with outputs.npz)")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    f = args.run / "outputs.npz"
    if not f.is_file():
        print(f"validation_frontier: {f}: no such file (run bench/validate.py --out {args.run} first)",
              file=sys.stderr)
        return 2
    rows = frontier(load(args.run))
    print(f"targets: bounded >= {TARGET_BOUNDED}, median on large values <= {TARGET_MEDIAN_LARGE}, "
          f"on the envelope <= {TARGET_MEDIAN_ENVELOPE}\n")
    print(format_rows(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
