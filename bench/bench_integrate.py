"""Benchmark: exact streaming integrator vs pyyeti SolveUnc / SolveExp2.

75-mode coupled system (6 rigid + 57 elastic LV modes, 12 SC modes, non-classical
damping from coupling and c_ii), 50,000 steps at 5 kHz.  Prints build and solve
times, the speed ratio and the maximum difference of the SC accelerations and of the
full coupled displacement/velocity/acceleration.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from synthetic import liftoff_force, modal_launch_vehicle, truss_spacecraft  # noqa: E402

from gmss_ros.dynamics import couple  # noqa: E402


#: CPU seconds (best of the repeats) of each timed call, in call order (the host is shared: wall time includes
#: waiting for a core; the CPU-time ratio is printed beside the wall-time one)
CPU: list = []


def best_of(fn, repeat=3):
    times, cpus = [], []
    out = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    CPU.append(min(cpus))
    return min(times), out


def main() -> None:
    import pyyeti.ode as ode

    rng = np.random.default_rng(2024)
    sc = truss_spacecraft(rng, n_interior_nodes=4, zeta=0.01, c_scale=2e-4)
    lv = modal_launch_vehicle(rng)
    system = couple(lv, sc)
    assert system.n_dof == 75, system.n_dof
    dt, n_steps = 1 / 5000, 50_000
    F_J = liftoff_force(n_steps, dt, rng)
    F_l = lv.modal_force_from(F_J)

    system.integrator(dt).step(F_l[:10])  # warm-up: numba kernels load from their cache
    t_build, integ = best_of(lambda: couple(lv, sc).integrator(dt), 5)  # fresh system: no cached decomposition
    t_solve_acc, acc = best_of(lambda: integ.step(F_l).sc_acceleration(0) if not integ.reset() else None, 5)

    def ours_full():
        r = couple(lv, sc).integrator(dt).step(F_l)
        return r.coupled(0), r.coupled(1), r.coupled(2)

    t_full, (d, v, a) = best_of(ours_full, 5)
    t_full -= t_build  # ours_full builds its own integrator

    force = (system.input_matrix @ F_l.T)
    t_b_unc, su = best_of(lambda: ode.SolveUnc(system.mass, system.damping, system.stiffness, dt, pre_eig=True), 1)
    t_s_unc, sol_u = best_of(lambda: su.tsolve(force), 1)
    t_b_exp, se = best_of(lambda: ode.SolveExp2(system.mass, system.damping, system.stiffness, dt), 1)
    t_s_exp, sol_e = best_of(lambda: se.tsolve(force), 1)

    def rel(ours, ref):
        return float(np.max(np.abs(ours - ref)) / np.max(np.abs(ref)))

    # SC accelerations from pyyeti's coupled accelerations through the same recovery map
    res = system.integrator(dt).step(F_l[:1])
    Q = res._map_physical(0)
    acc_u = sol_u.a.T @ Q.T
    print(f"system: n={system.n_dof} (L={lv.n_modes}, S={sc.n_modes}), steps={n_steps}, dt={dt:g} s, "
          f"diagonal={not integ.solver.dense}, cond(V)={integ.solver.condition:.3g}")
    print(f"{'solver':28s} {'build s':>9s} {'solve s':>9s} {'total s':>9s} {'speed-up':>9s}")
    base = t_b_unc + t_s_unc
    rows = [
        ("gmss_ros (SC accel only)", t_build, t_solve_acc),
        ("gmss_ros (all d, v, a)", t_build, t_full),
        ("pyyeti SolveUnc", t_b_unc, t_s_unc),
        ("pyyeti SolveExp2", t_b_exp, t_s_exp),
    ]
    for name, tb, ts in rows:
        print(f"{name:28s} {tb:9.4f} {ts:9.4f} {tb + ts:9.4f} {base / (tb + ts):9.1f}x")
    c_build, c_acc, c_full, c_bu, c_su = CPU[0], CPU[1], CPU[2] - CPU[0], CPU[3], CPU[4]
    print(f"CPU seconds: gmss_ros SC accel {c_build + c_acc:.4f} (build {c_build:.4f}), all d, v, a "
          f"{c_build + c_full:.4f}; SolveUnc {c_bu + c_su:.4f} -> CPU-time speed-up {(c_bu + c_su) / (c_build + c_acc):.1f}x "
          f"(SC accel), {(c_bu + c_su) / (c_build + c_full):.1f}x (all d, v, a)")
    print(f"max rel diff vs SolveUnc:  d {rel(d, sol_u.d.T):.2e}  v {rel(v, sol_u.v.T):.2e}  a {rel(a, sol_u.a.T):.2e}"
          f"  SC accel {rel(acc, acc_u):.2e}")
    print(f"max rel diff SolveUnc vs SolveExp2: a {rel(sol_e.a, sol_u.a):.2e}")


if __name__ == "__main__":
    main()
