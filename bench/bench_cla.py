"""Benchmark: the CLA-size case (bench/synthetic.py ``cla_case``), offline, against pyyeti and real time.

Case: Craig-Bampton spacecraft with 300 fixed-interface modes on a 24-DOF statically indeterminate interface,
300 output accelerations, 48 member loads; free-free launch vehicle with 6 rigid + 500 elastic modes forced at
6 physical DOFs; coupled system 806 DOF, non-classical damping (component modal damping + c_ii); 10 s at 5 kHz
(and 2 kHz).  Prints, per sample rate, with the machine probe (``bench_kernel.machine_line``) before and after:

* integrator set-up (``couple(lv, sc).integrator(dt)``): computed (no cache), cold with the decomposition cache
  (computed and written) and warm (read back from the cache, ``cache_dir=``), medians of ``--repeat``;
* transient with all 300 SC accelerations (``step(force=F_J)`` then ``sc_acceleration``) on 1 and
  ``--threads`` threads, against pyyeti ``SolveUnc(pre_eig=True)`` + ``tsolve`` on the same system and the
  same 300 outputs (recovered from its coupled accelerations through the same map), one run, measured in the
  same process; the agreement;
* the GMSS force side (``GMSSMonitor.update_force`` on the whole record + ``table()``, 3 tunings) on 1 and
  ``--threads`` threads against real time, with the time in the base-drive grid kernel and outside it, and
  the whole ``table1`` (transient + bounds, the offline path of the nodes).

All BLAS single-threaded (``OPENBLAS_NUM_THREADS=1`` unless set) for both: the machine is shared.
Run: ``.venv/bin/python bench/bench_cla.py [--rates 5000 2000] [--repeat 3] [--threads 2] [--no-pyyeti]``.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from bench_kernel import cpu_info, machine_line  # noqa: E402,F401
from synthetic import cla_case  # noqa: E402

from gmss_ros.dynamics import GMSSMonitor, couple, table1  # noqa: E402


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


def timed_monitor(sc, lv, dt, threads: int = 1) -> tuple[GMSSMonitor, list[float]]:
    """A warmed-up monitor whose base-drive grid adds the wall time spent in it to the returned one-item list."""
    mon = GMSSMonitor(sc, lv, dt, threads=threads)
    mon.warm_up()
    grid = mon.stats._single
    kernel = [0.0]
    update = grid.update

    def timed_update(u):
        t0 = time.perf_counter()
        update(u)
        kernel[0] += time.perf_counter() - t0

    grid.update = timed_update
    return mon, kernel


def force_side(sc, lv, dt, F_l, threads: int) -> dict:
    """GMSS force side + table on ``threads`` threads: wall, CPU and the time inside the grid kernel."""
    mon, kernel = timed_monitor(sc, lv, dt, threads)
    t0, c0 = time.perf_counter(), time.process_time()
    mon.update_force(F_l)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mon.table()
    wall = time.perf_counter() - t0
    return {"wall": wall, "cpu": time.process_time() - c0, "kernel": kernel[0], "outside": wall - kernel[0]}


def run_rate(rate: float, repeat: int, pyyeti: bool, gmss: bool, threads: int) -> dict:
    import tempfile

    case = cla_case(rate)
    sc, lv, dt, F_J, F_l = case["sc"], case["lv"], case["dt"], case["force"], case["modal_force"]
    duration = (F_J.shape[0] - 1) * dt
    system = couple(lv, sc)
    system.integrator(dt).step(force=F_J[:10]).sc_acceleration(0)  # numba kernels from their cache
    # a fresh coupled system each time: the modal decomposition is kept per system
    t_build, b_min, integ = timed(lambda: couple(lv, sc).integrator(dt), repeat, "build")
    with tempfile.TemporaryDirectory(prefix="gmss-bench-cache-") as cache:
        t_cold, _, _ = timed(lambda: couple(lv, sc).integrator(dt, cache_dir=cache), 1, "build_cold_cache")
        t_warm, w_min, _ = timed(lambda: couple(lv, sc).integrator(dt, cache_dir=cache), repeat, "build_warm")
    integs = {1: integ, threads: couple(lv, sc).integrator(dt, threads=threads)}
    integs[threads].step(force=F_J[:10]).sc_acceleration(0)
    res = {"rate": rate, "duration": duration, "n_dof": system.n_dof, "build": t_build, "build_min": b_min,
           "build_cold": t_cold, "build_warm": t_warm, "build_warm_min": w_min, "cond": integ.solver.condition,
           "threads": threads, "transient": {}}
    for th, it in integs.items():
        def transient(it=it):
            it.reset()
            return it.step(force=F_J).sc_acceleration(0)

        t_tr, tr_min, acc = timed(transient, repeat, f"transient_{th}")
        res["transient"][th] = (t_tr, tr_min)
    res["n_out"] = acc.shape[1]
    print(f"  [{rate:g} Hz] set-up {t_build:.3f} s (warm {t_warm:.3f}), transient "
          + ", ".join(f"{v[0]:.3f} s on {k}" for k, v in res["transient"].items()) + " (wall medians)", flush=True)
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
        res["gmss"] = {th: force_side(sc, lv, dt, F_l, th) for th in sorted({1, threads})}
        print(f"  [{rate:g} Hz] GMSS force side " + ", ".join(f"{v['wall']:.3f} s on {k}"
                                                             for k, v in res["gmss"].items()), flush=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res["table1"], _, _ = timed(lambda: table1(sc, lv, F_l, dt, threads=threads), 1, "table1")
    res["cpu"] = dict(CPU)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", type=float, nargs="+", default=[5000.0, 2000.0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2, help="threads of the second column (default 2)")
    ap.add_argument("--no-pyyeti", action="store_true", help="skip the pyyeti baseline (~1 min per rate)")
    ap.add_argument("--no-gmss", action="store_true", help="skip the GMSS bounds timings")
    args = ap.parse_args(argv)
    print(machine_line())
    print(f"CLA-size case; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    for rate in args.rates:
        r = run_rate(rate, args.repeat, not args.no_pyyeti, not args.no_gmss, args.threads)
        d, th = r["duration"], r["threads"]
        tr1, trn = r["transient"][1][0], r["transient"][th][0]
        print(f"\n{rate:g} Hz, {d:g} s event: {r['n_dof']} coupled DOF, {r['n_out']} SC accelerations, "
              f"cond(V) {r['cond']:.3g}; medians of {args.repeat} (min in brackets)")
        print(f"{'step':44s} {'s':>8s} {'x real time':>12s} {'vs pyyeti':>10s}")
        py_b = r.get("py_build")
        print(f"{'integrator set-up, computed (no cache)':44s} {r['build']:8.3f} {'':>12s}"
              + (f" {py_b / r['build']:9.1f}x" if py_b else "") + f"   [{r['build_min']:.3f}]")
        print(f"{'integrator set-up, cold (computed + cached)':44s} {r['build_cold']:8.3f}")
        print(f"{'integrator set-up, warm (from the cache)':44s} {r['build_warm']:8.3f} {'':>12s}"
              + (f" {py_b / r['build_warm']:9.1f}x" if py_b else "") + f"   [{r['build_warm_min']:.3f}]"
              + ("  target <= 1 s " + ("ok" if r["build_warm"] <= 1.0 else "MISSED")))
        for n_th, (t_tr, t_min) in r["transient"].items():
            print(f"{'transient + 300 SC accelerations, ' + str(n_th) + ' thr.':44s} {t_tr:8.3f} {d / t_tr:11.1f}x"
                  + (f" {r['py_solve'] / t_tr:9.1f}x" if "py_solve" in r else "") + f"   [{t_min:.3f}]"
                  + (("  target >= 15x " + ("ok" if d / t_tr >= 15 else "MISSED")) if n_th == th else ""))
        total = r["build_warm"] + trn
        print(f"{'total (warm set-up + transient, ' + str(th) + ' thr.)':44s} {total:8.3f} {d / total:11.1f}x"
              + (f" {(r['py_build'] + r['py_solve']) / total:9.1f}x" if py_b else ""))
        if py_b:
            print(f"{'pyyeti SolveUnc set-up / solve':44s} {r['py_build']:8.3f} / {r['py_solve']:.3f}  "
                  f"agreement (max |diff| / peak) {r['agreement']:.2e} (target <= 1e-9)")
        if "gmss" in r:
            for n_th, g in r["gmss"].items():
                out = g["outside"] / g["wall"]
                print(f"{'GMSS force side + table, ' + str(n_th) + ' thr.':44s} {g['wall']:8.3f} {d / g['wall']:11.1f}x"
                      f"   kernel {g['kernel']:.3f} s, outside {g['outside']:.3f} s = {out:.0%}, {g['cpu']:.2f} CPU-s"
                      + (("  targets >= 4x " + ("ok" if d / g["wall"] >= 4 else "MISSED") + ", outside <= 15 % "
                          + ("ok" if out <= 0.15 else "MISSED")) if n_th == th else ""))
            print(f"{'table1 (transient + bounds), ' + str(th) + ' thr.':44s} {r['table1']:8.3f} {d / r['table1']:11.1f}x")
        cpu = r["cpu"]
        print("CPU seconds of this process: " + ", ".join(f"{k} {v:.3f}" for k, v in cpu.items()))
    print("\n" + machine_line())
    return 0


if __name__ == "__main__":
    sys.exit(main())
