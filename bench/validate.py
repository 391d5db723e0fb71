#!/usr/bin/env python3
"""Validation campaign: is the GMSS bound a bound?

Seeded random SC/LV pairs (:mod:`bench.validation.lab`: truss / beam-on-legs
indeterminate interfaces, beam-stick determinate interface; 6-300 SC modes; SC mass 2-30 %
of the LV), each under two events of every event family (step, sine burst at an LV mode,
random), every ``payload`` option of the LV-alone analysis.  Output by output, the GMSS bound
is compared with the exact coupled transient.

Usage::

    .venv/bin/python bench/validate.py                  # full campaign -> bench/validation/
    .venv/bin/python bench/validate.py --quick          # a few pairs (seconds), nothing written by default
    .venv/bin/python bench/validate.py --pairs 30 --out /tmp/v

Writes ``<out>/summary.json`` (figures, seed, command, run time), ``<out>/cases.csv`` (one row per
case, payload, kind and rule), ``<out>/outputs.npz`` (every output of every case: transient and bound peaks,
float32, for ``bench/validation_frontier.py`` and ``bench/calibrate.py``), ``<out>/calibration.json`` (the
calibrated design values of ``bench/calibrate.py``) and, with ``--ship``, the package's
``gmss_ros/data/gmss_validation.json`` (aggregates + the per-class status table that
:func:`gmss_ros.dynamics.validation_status.output_status` reads) and ``gmss_ros/data/gmss_calibration.json``.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bench.validation import lab as V  # noqa: E402
from gmss_ros.dynamics.options import PAYLOADS  # noqa: E402
from gmss_ros.dynamics.validation_status import SUMMARY_PATH  # noqa: E402

#: SC mode counts per family (the small ones drawn often, the big ones few)
SMALL = {"truss": (6, 9, 12, 18, 27, 36, 48), "beam_legs": (6, 12, 18, 24, 36, 48),
         "beam_stick": (6, 12, 18, 24, 36, 48), "shell": (30, 42, 54, 78), "appendage": (12, 18, 24, 36, 48)}
MEDIUM = {"truss": (60, 90, 120), "beam_legs": (60, 90, 120), "beam_stick": (60, 90, 120), "shell": (102, 126, 150),
          "appendage": (60, 90, 120)}
#: every design rule of every kind (one ``bound/<payload>/<rule>`` column each in outputs.npz)
ALL_RULES = tuple(dict.fromkeys(r for rules in V.RULES.values() for r in rules))
BIG = {"truss": 300, "beam_legs": 120, "beam_stick": 120, "shell": 198, "appendage": 150}


def _draw(rng: np.random.Generator, fam: str, big: bool) -> tuple:
    if big:
        nm = BIG[fam]
    elif rng.uniform() < 0.15:
        nm = int(rng.choice(MEDIUM[fam]))
    else:
        nm = int(rng.choice(SMALL[fam]))
    ratio = float(np.exp(rng.uniform(np.log(0.02), np.log(0.30))))
    return int(rng.integers(2**31)), fam, nm, ratio


def design(n_per_family: int, seed: int, n_big: int, families=V.FAMILIES) -> list:
    """(pair seed, family, n_modes, mass_ratio) for every pair: ``n_per_family`` pairs of each family.

    The first campaign's families (:data:`bench.validation.lab.FAMILIES_V1`) are drawn as then, interleaved
    from one generator seeded ``seed`` (so the same seed gives the same pairs as the 720-case campaign); every
    later family from its own generator (``[seed, index of the family]``), its pairs after them.
    """
    out = []
    old = [f for f in V.FAMILIES_V1 if f in families]
    if old:
        rng = np.random.default_rng(seed)
        for k in range(n_per_family * len(V.FAMILIES_V1)):
            row = _draw(rng, V.FAMILIES_V1[k % len(V.FAMILIES_V1)], k // len(V.FAMILIES_V1) < n_big)
            if row[1] in old:
                out.append(row)
    for i, fam in enumerate(V.FAMILIES):
        if fam in V.FAMILIES_V1 or fam not in families:
            continue
        rng = np.random.default_rng([seed, i])
        out += [_draw(rng, fam, k < n_big) for k in range(n_per_family)]
    return out


def case_rows(pair: V.Pair, records: list) -> list:
    rows = []
    for rec in records:
        for kind in V.KINDS:
            tr = rec["transient"][kind]
            grp = pair.groups[kind]
            use = (grp != "rad/s2") & (tr > 0)
            large = V.large_mask(tr, grp)
            for payload, bk in rec["bound"].items():
                for rule, b in bk[kind].items():
                    r = b[use] / tr[use]
                    rl = b[use & large] / tr[use & large]
                    rows.append(dict(seed=pair.seed, family=pair.family, n_modes=pair.meta["n_modes"],
                                     mass_ratio=round(pair.meta["mass_ratio"], 5), event=rec["event"],
                                     payload=payload, kind=kind, rule=rule, n=int(use.sum()),
                                     bounded=round(float(np.mean(r >= 1 - V.BOUND_RTOL)), 5),
                                     min_ratio=round(float(r.min()), 5), median_large=round(float(np.median(rl)), 5),
                                     max_ratio=round(float(r.max()), 5)))
    return rows


def output_arrays(pair: V.Pair, records: list, pair_index: int) -> dict:
    """Per output of every case: ids, class, size and the transient and bound peaks (float32), for ``outputs.npz``.

    Lets later analyses (``bench/validation_frontier.py``) combine or rescale the options output by output.
    """
    cols: dict = {}
    dtypes: dict = {}
    for feats in pair.features.values():
        for name, v in feats.items():
            if v is not None:
                kind_ = np.asarray(v).dtype.kind
                dtypes[name] = np.dtype(np.float32 if kind_ == "f" else (bool if kind_ == "b" else np.int32))
    names = sorted(dtypes)
    for e, rec in enumerate(records):
        for kind in V.KINDS:
            tr = rec["transient"][kind]
            grp, cls = pair.groups[kind], pair.classes[kind]
            use = (grp != "rad/s2") & (tr > 0)
            large = V.large_mask(tr, grp)
            j = np.flatnonzero(use)
            add = {"pair": np.full(j.size, pair_index), "event_index": np.full(j.size, e),
                   "event": np.full(j.size, rec["event"]), "family": np.full(j.size, pair.family),
                   "kind": np.full(j.size, kind), "class": cls[j].astype(str), "group": grp[j].astype(str), "output": j,
                   "large": large[j], "mass_ratio": np.full(j.size, pair.meta["mass_ratio"]),
                   "determinate": np.full(j.size, bool(pair.meta["determinate"])),
                   "transient": tr[j].astype(np.float32)}
            for name in names:  # every kind gets every feature column (-1 / False where a kind has none)
                v = pair.features.get(kind, {}).get(name)
                fill = dtypes[name].type(False if dtypes[name].kind == "b" else -1)
                add[f"feature/{name}"] = np.full(j.size, fill, dtypes[name]) if v is None else \
                    np.asarray(v)[j].astype(dtypes[name])
            for payload, bk in rec["bound"].items():
                for rule in ALL_RULES:
                    b = bk[kind].get(rule)
                    add[f"bound/{payload}/{rule}"] = (np.full(j.size, np.nan) if b is None else b[j]).astype(np.float32)
            for k, v in add.items():
                cols.setdefault(k, []).append(v)
    return cols


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=40, help="SC/LV pairs per model family (x 6 events = cases; "
                                                          "default 40: 200 pairs)")
    ap.add_argument("--families", default=",".join(V.FAMILIES),
                    help=f"comma-separated model families (default all: {','.join(V.FAMILIES)})")
    ap.add_argument("--events", type=int, default=2, help="events per event family and pair (default 2)")
    ap.add_argument("--big", type=int, default=2,
                    help="pairs per family with the most SC modes (truss 300, beams 120, shell 198, appendage 150; "
                         "default 2)")
    ap.add_argument("--seed", type=int, default=20261218)
    ap.add_argument("--dt", type=float, default=1.0 / 2000.0, help="sample interval, s")
    ap.add_argument("--duration", type=float, default=1.0, help="event duration, s")
    ap.add_argument("--quick", action="store_true", help="2 pairs per family, 1 event per event family, no big pair")
    ap.add_argument("--out", type=Path, default=None, help="output directory (default bench/validation; "
                                                            "--quick: none)")
    ap.add_argument("--ship", action="store_true", help="also write gmss_ros/data/gmss_validation.json")
    ap.add_argument("--tables", type=Path, metavar="DIR", help="print the tables of an earlier run (DIR with "
                                                                "summary.json and cases.csv) and exit")
    args = ap.parse_args(argv)
    if args.tables:
        summary = json.loads((args.tables / "summary.json").read_text())
        print(format_table(summary) + "\n\n" + format_classes(summary) + "\n\n"
              + format_mass_split(args.tables / "cases.csv"))
        return 0
    if args.quick:
        args.pairs, args.events, args.big = 2, 1, 0
    families = tuple(f for f in args.families.split(",") if f)
    bad = [f for f in families if f not in V.FAMILIES]
    if bad:
        print(f"validate: --families: unknown family {bad[0]!r} (choose from {', '.join(V.FAMILIES)})", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else (None if args.quick else ROOT / "bench" / "validation")
    plan = design(args.pairs, args.seed, args.big, families)
    coll = V.Collector()
    rows = []
    outputs: dict = {}
    skipped: list = []
    t_start = time.perf_counter()
    for k, (pseed, fam, nm, ratio) in enumerate(plan):
        t0 = time.perf_counter()
        pair = None
        for attempt in range(5):  # a model the library rejects is redrawn (recorded in the summary)
            try:
                pair = V.make_pair(pseed + attempt, fam, nm, ratio)
                break
            except ValueError as exc:
                skipped.append({"seed": pseed + attempt, "family": fam, "n_modes": nm, "reason": str(exc)})
                print(f"  redraw: seed {pseed + attempt} {fam} {nm} modes rejected: {exc}", flush=True)
        if pair is None:
            continue
        pseed = pair.seed
        rng = np.random.default_rng(pseed + 1)
        duration = V.event_duration(pair, args.duration)
        events = [(ev, V.make_event(rng, ev, pair, args.dt, duration))
                  for ev in V.EVENT_FAMILIES for _ in range(args.events)]
        records = V.run_pair(pair, events, args.dt, PAYLOADS)
        coll.add(pair, records)
        rows += case_rows(pair, records)
        for key, v in output_arrays(pair, records, k).items():
            outputs.setdefault(key, []).extend(v)
        print(f"[{k + 1}/{len(plan)}] {fam:10s} {pair.meta['n_modes']:3d} modes  mass {ratio:5.1%}  "
              f"{len(events)} events  {time.perf_counter() - t0:5.1f} s", flush=True)
    elapsed = time.perf_counter() - t_start
    summary = coll.summary()
    summary.update(seed=args.seed, command=" ".join([Path(sys.argv[0]).name] + (argv or sys.argv[1:])),
                   run_time_s=round(elapsed, 1), dt=args.dt, duration=args.duration,
                   events_per_family=args.events, payloads=list(PAYLOADS), large_fraction=V.LARGE,
                   host=dict(python=platform.python_version(), cpus=os.cpu_count()),
                   status=V.status_table(summary), redrawn=skipped)
    print(f"\n{summary['cases']} cases ({summary['pairs']} pairs) in {elapsed:.0f} s\n")
    print(format_table(summary))
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(V.to_jsonable(summary), indent=1) + "\n")
        with open(out / "cases.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        np.savez_compressed(out / "outputs.npz", **{key: np.concatenate(v) for key, v in outputs.items()})
        print(f"wrote {out / 'summary.json'}, {out / 'cases.csv'} and {out / 'outputs.npz'}")
    if args.ship:
        keep = {k: summary[k] for k in ("cases", "pairs", "seed", "command", "aggregate", "status")}
        SUMMARY_PATH.write_text(json.dumps(V.to_jsonable(keep), indent=1) + "\n")
        print(f"wrote {SUMMARY_PATH}")
    if out is not None:  # the calibrated design values of this run (bench/calibrate.py)
        from bench import calibrate

        shown = out.resolve().relative_to(ROOT) if out.resolve().is_relative_to(ROOT) else out.name
        calibrate.run(out, ship=args.ship, command=f"calibrate.py {shown} (from {summary['command']})")
    return 0


def format_table(summary: dict) -> str:
    """Markdown table of the aggregates (one row per payload, kind, rule)."""
    head = ("| payload | kind | rule | n | bounded (>= 0.95) | large: min / p5 / median / p95 "
            "| small: min / p5 / median / p95 | envelope (large): bounded, median |")
    lines = [head, "|" + "---|" * 8]
    for a in summary["aggregate"]:
        def q(d):
            return "-" if not d.get("n") else f"{d['min']:.2f} / {d['p5']:.2f} / {d['median']:.2f} / {d['p95']:.2f}"
        e = a["envelope_large"]
        env = "-" if not e.get("n") else f"{e['bounded']:.1%}, {e['median']:.2f}"
        w5 = a["all"].get("within_5pct")
        w5 = "" if w5 is None else f" ({w5:.1%})"
        lines.append(f"| {a['payload']} | {a['kind']} | {a['rule']} | {a['all']['n']} | {a['all']['bounded']:.1%}{w5} "
                     f"| {q(a['large'])} | {q(a['small'])} | {env} |")
    return "\n".join(lines)


def format_classes(summary: dict) -> str:
    """Per payload, kind/rule, family and output class: bounded fraction and median ratio on large values."""
    lines = ["| payload | kind | rule | family | class | n (large+small) | bounded | large: min / median / p95 |",
             "|" + "---|" * 8]
    acc: dict = {}
    for r in summary["table"]:
        key = (r["payload"], r["kind"], r["rule"], r["family"], r["class"])
        acc.setdefault(key, {})[r["size"]] = r
    for key, d in sorted(acc.items()):
        n = sum(v["n"] for v in d.values())
        b = sum(v["n"] * v["bounded"] for v in d.values()) / n
        lg = d.get("large")
        q = "-" if not lg else f"{lg['min']:.2f} / {lg['median']:.2f} / {lg['p95']:.2f}"
        lines.append("| " + " | ".join(key) + f" | {n} | {b:.1%} | {q} |")
    return "\n".join(lines)


def format_mass_split(cases_csv: Path) -> str:
    """Bounded fraction per payload and kind/rule for light (< 8 %) and heavy (>= 8 %) spacecraft."""
    agg: dict = {}
    with open(cases_csv) as fh:
        for row in csv.DictReader(fh):
            cls = "light" if float(row["mass_ratio"]) < 0.08 else "heavy"
            key = (row["payload"], row["kind"], row["rule"], cls)
            n, b = agg.get(key, (0, 0.0))
            agg[key] = (n + int(row["n"]), b + int(row["n"]) * float(row["bounded"]))
    lines = ["| payload | kind | rule | light (< 8 %) bounded | heavy (>= 8 %) bounded |", "|" + "---|" * 5]
    for key in sorted({k[:3] for k in agg}):
        cells = []
        for cls in ("light", "heavy"):
            n, b = agg.get(key + (cls,), (0, 0.0))
            cells.append(f"{b / n:.1%} (n={n})" if n else "-")
        lines.append("| " + " | ".join(key) + " | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
