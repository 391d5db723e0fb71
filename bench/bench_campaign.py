"""Campaign speed: serial vs the local Dask cluster, back to back, and scaling with the workers.

    .venv/bin/python bench/bench_campaign.py [--events 10] [--reps 3] [--workers 1,2,3,4]

Generates the example campaign (``--events`` scattered Galileo liftoff events x 2 payloads:
nominal and stiffness +10 %, so 20 cases by default) once, then times the user's command
end to end (``gmss campaign ... --rerun -q`` in a subprocess: interpreter start-up, cluster
start-up, every case, the report) serially (``--scheduler none``) and on the local cluster
(default: one worker process per core), ``--reps`` pairs back to back, and reports the
median of each and the median of the per-pair ratios.  Then one run per worker count.
The machine's load average is printed before each run: on a shared machine compare only
runs made at similar loads.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
GMSS = str(Path(sys.executable).with_name("gmss"))


def _load() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def timed(camp: Path, out: Path, *extra: str) -> float:
    load = _load()
    t0 = time.perf_counter()
    proc = subprocess.run([GMSS, "campaign", str(camp), "-o", str(out), "--rerun", "-q", *extra],
                          capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"))
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"gmss campaign failed ({proc.returncode}): {proc.stderr[-2000:]}")
    run_s = json.loads((out / "envelope.json").read_text())["wall time of the run, s"]
    RUN_S[str(out)] = run_s
    print(f"  {' '.join(extra) or '--scheduler local':<28s} {dt:7.1f} s command, {run_s:6.1f} s running the cases "
          f"(cluster start-up included)   (load average before: {load})", flush=True)
    return dt


RUN_PAIRS: dict = {"serial": [], "local": []}
#: output dir -> "wall time of the run" (cases incl. cluster start-up; no interpreter start, no report)
RUN_S: dict = {}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--events", type=int, default=10)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--workers", default="1,2,3,4")
    ap.add_argument("--dir", default=str(REPO / "build" / "bench_campaign"))
    a = ap.parse_args()
    root = Path(a.dir)
    camp = root / "campaign.yaml"
    if not camp.is_file():
        from tools.examples.campaign import write_example_campaign

        write_example_campaign(root, n_events=a.events, seed=17, stiffness=(0.10,))
    n_cases = 2 * a.events
    print(f"campaign: {camp} ({n_cases} cases), {os.cpu_count()} cores", flush=True)
    ser, loc = [], []
    for rep in range(a.reps):
        print(f"pair {rep + 1}:", flush=True)
        ser.append(timed(camp, root / "serial", "--scheduler", "none"))
        RUN_PAIRS["serial"].append(RUN_S[str(root / "serial")])
        loc.append(timed(camp, root / "local"))
        RUN_PAIRS["local"].append(RUN_S[str(root / "local")])
    if a.reps:
        ratios = [s / c for s, c in zip(ser, loc)]
        rs, rl = RUN_PAIRS["serial"], RUN_PAIRS["local"]
        rr = [x / y for x, y in zip(rs, rl)]
        print(f"running the cases: serial median {statistics.median(rs):.1f} s, local cluster median "
              f"{statistics.median(rl):.1f} s, speed-up per pair {', '.join(f'{r:.2f}' for r in rr)} "
              f"(median {statistics.median(rr):.2f})", flush=True)
        e_s = json.loads((root / "serial" / "envelope.json").read_text())["envelope"]
        e_l = json.loads((root / "local" / "envelope.json").read_text())["envelope"]
        worst = max(abs(x["transient"] - y["transient"]) / abs(x["transient"]) for x, y in zip(e_s, e_l))
        print(f"serial median {statistics.median(ser):.1f} s, local cluster median {statistics.median(loc):.1f} s, "
              f"speed-up per pair {', '.join(f'{r:.2f}' for r in ratios)} (median {statistics.median(ratios):.2f}); "
              f"envelopes serial vs cluster: max relative difference {worst:.1e}", flush=True)
        _cpu(root / "serial")
        _cpu(root / "local")
    print("scaling (one run each):", flush=True)
    rows = []
    for n in [int(x) for x in a.workers.split(",") if x]:
        rows.append((n, timed(camp, root / f"w{n}", "--workers", str(n))))
        _cpu(root / f"w{n}")
    print("| workers | command s | running the cases s | per-case wall s (median) | per-case CPU s (median) |")
    print("|---|---|---|---|---|")
    for n, t in rows:
        w, c = _case_times(root / f"w{n}")
        print(f"| {n} | {t:.1f} | {RUN_S[str(root / f'w{n}')]:.1f} | {w:.1f} | {c:.2f} |")
    return 0


def _case_times(out: Path) -> tuple[float, float]:
    r = [json.loads(p.read_text()) for p in (out / "cases").glob("*.json")]
    return (statistics.median(x["elapsed_s"] for x in r),
            statistics.median(x.get("cpu_s") or float("nan") for x in r))


def _cpu(out: Path) -> None:
    w, c = _case_times(out)
    print(f"  {out.name}: per case median wall {w:.1f} s, CPU {c:.2f} s (CPU / wall {c / w:.2f})", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
