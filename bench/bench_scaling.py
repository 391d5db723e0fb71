"""How the offline costs grow with S (SC modes), L (LV modes), outputs, sample rate and threads: measured + fitted.

The CLA-size generator (bench/synthetic.py) at reduced sizes, a 2-s event (``--duration``) at 5 kHz unless
the sample rate is the variable.  Each series varies one quantity around a base case (S = 150, L = 206,
300 outputs, 5 kHz) and fits ``cost ~ x^p`` (least squares in log-log) for:

* set-up: ``couple(lv, sc).integrator(dt)`` (one symmetric eigensolve n = L + S, one complex eigensolve of the
  2n - 6 state, the output maps);
* transient: ``step(force=F_J)`` + all SC accelerations (per event-second);
* GMSS force side: ``GMSSMonitor.update_force`` (per event-second: LV-alone analysis, the Eq. 25 base-drive
  grid, interface parts) on 1 and 2 threads (wall), and, separately, the fixed part (monitor set-up +
  ``table()``: pair bounds, Eqs. 14-34).

Set-up and transient in CPU seconds of this process (``time.process_time``; the host is shared, wall time
includes waiting), best of ``--repeat``; the GMSS force side in wall seconds (threads).  The closing note
extrapolates the GMSS force side at CLA size to 8 and 16 cores from the measured per-core kernel rate and
the measured serial part (Amdahl's law; marked as a scaling law, not a measurement).
Run: ``.venv/bin/python bench/bench_scaling.py [--duration 2] [--repeat 2]``.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from bench_cla import timed_monitor  # noqa: E402
from bench_kernel import machine_line  # noqa: E402
from synthetic import cla_case, cla_force, cla_launch_vehicle, cla_spacecraft  # noqa: E402

from gmss_ros.dynamics import GMSSMonitor, couple  # noqa: E402


def cpu(fn, repeat: int):
    best, out = np.inf, None
    for _ in range(repeat):
        c0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - c0)
    return best, out


def measure(S: int, L: int, n_out: int, rate: float, duration: float, repeat: int, gmss: bool = True) -> dict:
    sc = cla_spacecraft(14, n_modes=S, n_out=n_out, n_members=24)
    lv = cla_launch_vehicle(14, n_elastic=L - 6)
    dt = 1.0 / rate
    F_J = cla_force(int(duration * rate) + 1, dt)
    system = couple(lv, sc)
    system.integrator(dt).step(force=F_J[:4]).sc_acceleration(0)
    t_build, integ = cpu(lambda: couple(lv, sc).integrator(dt), repeat)  # fresh system: no cached decomposition

    def transient():
        integ.reset()
        return integ.step(force=F_J).sc_acceleration(0)

    t_tr, _ = cpu(transient, repeat)
    out = {"build": t_build, "transient": t_tr / duration}
    if gmss:
        F_l = lv.modal_force_from(F_J)
        t_new, mon = cpu(lambda: GMSSMonitor(sc, lv, dt), 1)
        for threads in (1, 2):
            mon = GMSSMonitor(sc, lv, dt, threads=threads)
            mon.warm_up()
            best = np.inf
            for _ in range(repeat):
                mon.reset()
                t0 = time.perf_counter()
                mon.update_force(F_l)
                best = min(best, time.perf_counter() - t0)
            out[f"gmss_{threads}"] = best / duration  # per event-second: LV-alone, base-drive grid, interface parts
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t_tab, _ = cpu(mon.table, 1)
        out["gmss_fixed"] = t_new + t_tab  # monitor set-up + bounds from the statistics (pairs, Eqs. 14-34)
    return out


def serial_part(duration: float) -> dict:
    """At CLA size: the force side's time inside the grid kernel and outside it, 1 thread, per event-second."""
    case = cla_case(5000.0, duration=duration)
    sc, lv, dt, F_l = case["sc"], case["lv"], case["dt"], case["modal_force"]
    mon, kernel = timed_monitor(sc, lv, dt)
    t0 = time.perf_counter()
    mon.update_force(F_l)
    total = time.perf_counter() - t0
    n_upd = sum(gi.size * cj.size for gi, cj, _ in mon.stats._single._parts) * (F_l.shape[0] - 1)
    return {"kernel": kernel[0] / duration, "outside": (total - kernel[0]) / duration,
            "ns_per_update": kernel[0] / n_upd * 1e9}


def fit(x, y) -> float:
    x, y = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    return float(np.polyfit(x, y, 1)[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    print(machine_line())
    base = dict(S=150, L=206, n_out=300, rate=5000.0)
    series = {
        "S (SC modes)": ("S", [75, 150, 300]),
        "L (LV modes)": ("L", [106, 206, 406]),
        "outputs": ("n_out", [75, 150, 300]),
        "sample rate": ("rate", [1000.0, 2000.0, 5000.0]),
    }
    print(f"set-up s, transient CPU-s per event-second, GMSS force side wall s per event-second on 1 and 2 threads "
          f"(speed-up), GMSS fixed part s; base {base}, {args.duration:g}-s event, best of {args.repeat}")
    print(f"{'variable':14s} {'value':>7s} {'set-up':>8s} {'transient':>10s} {'GMSS/s 1':>9s} {'GMSS/s 2':>9s} "
          f"{'x2':>5s} {'GMSS fixed':>10s}")
    fits = {}
    for name, (key, values) in series.items():
        rows = []
        for v in values:
            kw = dict(base, **{key: v})
            r = measure(kw["S"], kw["L"], kw["n_out"], kw["rate"], args.duration, args.repeat,
                        gmss=key != "n_out")
            rows.append(r)
            nan = float("nan")
            print(f"{name:14s} {v:7g} {r['build']:8.3f} {r['transient']:10.3f} {r.get('gmss_1', nan):9.3f} "
                  f"{r.get('gmss_2', nan):9.3f} {r.get('gmss_1', nan) / r.get('gmss_2', nan):5.2f} "
                  f"{r.get('gmss_fixed', nan):10.3f}", flush=True)
        fits[name] = {k: fit(values, [r[k] for r in rows]) for k in rows[0]}
    print("\nfitted exponents p (cost ~ x^p):")
    for name, f in fits.items():
        print(f"  {name:14s} " + "  ".join(f"{k} {v:.2f}" for k, v in f.items()))
    sp = serial_part(min(args.duration, 2.0))
    k1, out = sp["kernel"], sp["outside"]
    print(f"\nCLA size (S = 300 x 3 tunings, L = 506, 5 kHz), 1 thread, measured: grid kernel {k1:.3f} s and the "
          f"rest {out:.3f} s per event-second ({sp['ns_per_update']:.3f} ns per update)")
    print("scaling law (NOT measured; Amdahl: the kernel's groups split evenly over the cores, the rest serial, "
          "same per-core speed as here):")
    for cores in (1, 2, 8, 16):
        t = k1 / cores + out
        print(f"  {cores:2d} cores: {t:.3f} s per event-second = {1.0 / t:5.1f}x real time"
              + ("  (measured above: 1 and 2 threads)" if cores <= 2 else ""))
    print("An AVX2 (256-bit) core does half the multiplies per cycle: about twice the kernel time per core.")
    print(machine_line())
    return 0


if __name__ == "__main__":
    sys.exit(main())
