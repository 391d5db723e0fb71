#!/usr/bin/env python3
"""Timeline of a traced pipeline run (developer aid).

Run the nodes with ``GMSS_TRACE=<dir>`` (e.g. ``GMSS_TRACE=/tmp/tr bench/bench_nodes.py --rates 0``);
every node process writes ``<node>.<pid>.trace`` when it stops: one line per trace point,
``CLOCK_MONOTONIC seconds, thread id, thread CPU seconds, what``.  This prints the merged
timeline (ms from the player's first block; the player's per-block lines thinned to every
20th) and the CPU each thread used between the first block and the final summary.

Usage::

    .venv/bin/python bench/trace_timeline.py /tmp/tr [--all]
"""
from __future__ import annotations

import argparse
import collections
from pathlib import Path


def load(d: Path) -> dict[str, list[tuple[float, str, float, str]]]:
    out = {}
    for f in sorted(d.glob("*.trace")):
        rows = []
        for line in f.read_text().splitlines():
            t, tid, cpu, what = line.split(" ", 3)
            rows.append((float(t), tid, float(cpu), what))
        out[f.name.split(".")[0]] = rows
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--all", action="store_true", help="every player line")
    a = ap.parse_args(argv)
    ev = load(a.dir)
    if "player" not in ev or "bounds" not in ev:
        raise SystemExit(f"{a.dir}: need player and bounds traces")
    t0 = min(t for t, _, _, w in ev["player"] if w.startswith("pub"))
    fin = [t for t, _, _, w in ev["bounds"] if w == "final published"]
    t1 = fin[-1] if fin else max(t for rows in ev.values() for t, *_ in rows)
    merged = []
    for node, rows in ev.items():
        ids: dict[str, int] = {}
        for t, tid, cpu, what in rows:
            merged.append((t, f"{node}{ids.setdefault(tid, len(ids))}", what))
    for t, who, what in sorted(merged):
        if not (t0 - 0.002 <= t <= t1 + 0.001):
            continue
        if who.startswith("player") and what.startswith("pub ") and not a.all and int(what.split()[1]) % 20:
            continue
        print(f"{(t - t0) * 1e3:8.1f} ms  {who:10s} {what}")
    print(f"window (first block -> final summary): {(t1 - t0) * 1e3:.1f} ms; thread CPU in it:")
    for node, rows in ev.items():
        by = collections.defaultdict(list)
        for r in rows:
            by[r[1]].append(r)
        for tid, rs in by.items():
            w = [r for r in rs if t0 - 0.002 <= r[0] <= t1 + 0.001]
            if len(w) >= 2:
                print(f"  {node:9s} thread ...{tid[-6:]}: {(w[-1][2] - w[0][2]) * 1e3:6.1f} ms CPU over {len(w)} points")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
