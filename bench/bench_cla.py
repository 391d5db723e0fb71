"""Benchmark: the CLA-size case of issue 14 (bench/synthetic.py ``cla_case``), offline, against pyyeti and real time.

Case: Craig-Bampton spacecraft with 300 fixed-interface modes on a 24-DOF statically indeterminate interface,
300 output accelerations, 48 member loads; free-free launch vehicle with 6 rigid + 500 elastic modes forced at
6 physical DOFs; coupled system 806 DOF, non-classical damping (component modal damping + c_ii); 10 s at 5 kHz
(and 2 kHz).  Prints, per sample rate:

* integrator set-up (``couple(lv, sc).integrator(dt)``), transient with all 300 SC accelerations
  (``step(force=F_J)`` then ``sc_acceleration``) and the total, as medians of ``--repeat`` runs, against
  pyyeti ``SolveUnc(pre_eig=True)`` + ``tsolve`` on the same system and the same 300 outputs (recovered from its
  coupled accelerations through the same map), one run, measured in the same process; the agreement;
* the GMSS force side (``GMSSMonitor.update_force`` on the whole record + ``table()``, 3 tunings) and the whole
  ``table1`` (transient + bounds, the offline path of the nodes) against real time.

All BLAS single-threaded (``OPENBLAS_NUM_THREADS=1`` unless set) for both: the machine is shared.
Run: ``.venv/bin/python bench/bench_cla.py [--rates 5000 2000] [--repeat 3] [--no-pyyeti]``.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from synthetic import cla_case  # noqa: E402

from gmss_ros.dynamics import GMSSMonitor, couple, table1  # noqa: E402


def cpu_info() -> str:
    """CPU model and SIMD width of this machine (from /proc/cpuinfo)."""
    model, flags = platform.processor() or "?", set()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name") and model in ("?", "", "x86_64"):
                    model = line.split(":", 1)[1].strip()
                if line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
                    break
    except OSError:
        pass
    simd = "AVX-512 (512-bit)" if "avx512f" in flags else "AVX2 (256-bit)" if "avx2" in flags else "SSE (128-bit)"
    return f"{model}, {os.cpu_count()} cores, {simd}"


#: CPU seconds of this process per timed phase (name -> median), beside the wall-clock medians
CPU: dict = {}


def timed(fn, repeat: int, name: str | None = None):
    times, cpus, out = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    if name:
        CPU[name] = statistics.median(cpus)
    return statistics.median(times), min(times), out


def run_rate(rate: float, repeat: int, pyyeti: bool, gmss: bool) -> dict:
    case = cla_case(rate)
    sc, lv, dt, F_J, F_l = case["sc"], case["lv"], case["dt"], case["force"], case["modal_force"]
    duration = (F_J.shape[0] - 1) * dt
    system = couple(lv, sc)
    system.integrator(dt).step(force=F_J[:10]).sc_acceleration(0)  # numba kernels from their cache
    # a fresh coupled system each time: the modal decomposition is cached per system
    t_build, b_min, integ = timed(lambda: couple(lv, sc).integrator(dt), repeat, "build")

    def transient():
        integ.reset()
        return integ.step(force=F_J).sc_acceleration(0)

    t_tr, tr_min, acc = timed(transient, repeat, "transient")
    print(f"  [{rate:g} Hz] set-up {t_build:.3f} s, transient {t_tr:.3f} s (wall medians)", flush=True)
    res = {"rate": rate, "duration": duration, "n_dof": system.n_dof, "n_out": acc.shape[1],
           "build": t_build, "transient": t_tr, "build_min": b_min, "transient_min": tr_min,
           "cond": integ.solver.condition}
    if pyyeti:
        import pyyeti.ode as ode

        force = system.input_matrix @ F_l.T
        t0, c0 = time.perf_counter(), time.process_time()
        su = ode.SolveUnc(system.mass, system.damping, system.stiffness, dt, pre_eig=True)
        res["py_build"] = time.perf_counter() - t0
        CPU["py_build"] = time.process_time() - c0
        t0, c0 = time.perf_counter(), time.process_time()
        sol = su.tsolve(force)
        Q = integ.step(force=F_J[:1])._map_physical(0)  # the same 300 outputs from the coupled accelerations
        acc_py = sol.a.T @ Q.T
        res["py_solve"] = time.perf_counter() - t0
        CPU["py_solve"] = time.process_time() - c0
        print(f"  [{rate:g} Hz] pyyeti set-up {res['py_build']:.3f} s, solve {res['py_solve']:.3f} s", flush=True)
        res["agreement"] = float(np.max(np.abs(acc - acc_py)) / np.max(np.abs(acc_py)))
        del sol
    if gmss:
        def force_side():
            mon = GMSSMonitor(sc, lv, dt)
            mon.update_force(F_l)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return mon.table()

        res["gmss_force"], _, _ = timed(force_side, 1, "gmss_force")
        print(f"  [{rate:g} Hz] GMSS force side {res['gmss_force']:.3f} s", flush=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res["table1"], _, _ = timed(lambda: table1(sc, lv, F_l, dt), 1, "table1")
    res["cpu"] = dict(CPU)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", type=float, nargs="+", default=[5000.0, 2000.0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-pyyeti", action="store_true", help="skip the pyyeti baseline (~1 min per rate)")
    ap.add_argument("--no-gmss", action="store_true", help="skip the GMSS bounds timings")
    args = ap.parse_args(argv)
    print(f"CLA-size case on {cpu_info()}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
          f"load average {os.getloadavg()[0]:.1f}")
    for rate in args.rates:
        r = run_rate(rate, args.repeat, not args.no_pyyeti, not args.no_gmss)
        d = r["duration"]
        total = r["build"] + r["transient"]
        print(f"\n{rate:g} Hz, {d:g} s event: {r['n_dof']} coupled DOF, {r['n_out']} SC accelerations, "
              f"cond(V) {r['cond']:.3g}; medians of {args.repeat} (min in brackets)")
        print(f"{'step':34s} {'s':>8s} {'x real time':>12s} {'vs pyyeti':>10s}")
        print(f"{'integrator set-up':34s} {r['build']:8.3f} {'':>12s}"
              + (f" {r['py_build'] / r['build']:9.1f}x" if "py_build" in r else "")
              + f"   [{r['build_min']:.3f}]")
        print(f"{'transient + 300 SC accelerations':34s} {r['transient']:8.3f} {d / r['transient']:11.1f}x"
              + (f" {r['py_solve'] / r['transient']:9.1f}x" if "py_solve" in r else "")
              + f"   [{r['transient_min']:.3f}]")
        print(f"{'total':34s} {total:8.3f} {d / total:11.1f}x"
              + (f" {(r['py_build'] + r['py_solve']) / total:9.1f}x" if "py_build" in r else ""))
        if "py_build" in r:
            print(f"{'pyyeti SolveUnc set-up / solve':34s} {r['py_build']:8.3f} / {r['py_solve']:.3f}  "
                  f"agreement (max |diff| / peak) {r['agreement']:.2e}")
        cpu = r["cpu"]
        print("CPU seconds of this process (the host is shared: wall time includes waiting): "
              + ", ".join(f"{k} {v:.3f}" for k, v in cpu.items()))
        if "py_build" in cpu:
            ours, theirs = cpu["build"] + cpu["transient"], cpu["py_build"] + cpu["py_solve"]
            print(f"CPU-time ratio pyyeti / gmss_ros: set-up {cpu['py_build'] / cpu['build']:.1f}x, "
                  f"transient {cpu['py_solve'] / cpu['transient']:.1f}x, total {theirs / ours:.1f}x; "
                  f"CPU x real time: transient {d / cpu['transient']:.1f}x, total {d / ours:.1f}x")
        if "gmss_force" in r:
            print(f"{'GMSS force side + table (3 tun.)':34s} {r['gmss_force']:8.3f} {d / r['gmss_force']:11.1f}x")
            print(f"{'table1 (transient + bounds)':34s} {r['table1']:8.3f} {d / r['table1']:11.1f}x")
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
