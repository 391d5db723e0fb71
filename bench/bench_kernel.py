"""Benchmark: the Eq. 25 base-drive grid kernel against its arithmetic ceiling on this CPU, 1 and 2 threads.

* machine probe: peak float64 multiply and FMA throughput of one core, measured by small numba kernels
  (four independent dependency chains per vector lane, data in L1), in lane operations per ns;
* the ceiling of the grid kernel: it does :data:`OPS_PER_UPDATE` = 10 multiply-class operations (multiplies
  or FMAs) per oscillator update (per sample: the input term c0 u_prev + c1 u, 2 x 2; the state update,
  2 x 2 FMAs; the relative acceleration, 2), so one core cannot do better than 10 / peak ns per update;
* the kernel (``SDOFPeakGrid.update``, i.e. ``_kernels.sdof_grid_numba`` with its in-kernel gather) in
  ns per oscillator update on the CLA-size grid (900 groups x 506 LV modes, first ``--seconds`` of the event
  at 5 kHz), as a fraction of the ceiling, on 1 and 2 threads; the former kernel (strict left-to-right
  order, the code before the FMA evaluation order, kept here as :func:`former_sdof_grid` and used by the tests as the
  reference loop) on the same grid, and the largest relative difference of their maxima.

Run: ``.venv/bin/python bench/bench_kernel.py [--seconds 1] [--repeat 3]``.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

#: Multiply-class operations (multiplies or FMAs) of the grid kernel per oscillator update.
OPS_PER_UPDATE = 10


# ------------------------------------------------------------------ the machine probe
@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _fma_probe(x, a, b, reps):
    # 4 independent FMA chains per lane (x[j], x[j+q], ...), the j loop vectorised: FMA throughput, not latency
    q = x.shape[0] // 4
    for _ in range(reps):
        for j in range(q):
            v0 = x[j]
            v1 = x[j + q]
            v2 = x[j + 2 * q]
            v3 = x[j + 3 * q]
            for _k in range(8):
                v0 = v0 * a + b
                v1 = v1 * a + b
                v2 = v2 * a + b
                v3 = v3 * a + b
            x[j] = v0
            x[j + q] = v1
            x[j + 2 * q] = v2
            x[j + 3 * q] = v3
    return 32 * q * reps


@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _mul_probe(x, a, b, reps):
    # the same with plain multiplies (by a, then by b ~ 1/a: bounded values, no denormals)
    q = x.shape[0] // 4
    for _ in range(reps):
        for j in range(q):
            v0 = x[j]
            v1 = x[j + q]
            v2 = x[j + 2 * q]
            v3 = x[j + 3 * q]
            for _k in range(4):
                v0 = v0 * a
                v1 = v1 * a
                v2 = v2 * a
                v3 = v3 * a
                v0 = v0 * b
                v1 = v1 * b
                v2 = v2 * b
                v3 = v3 * b
            x[j] = v0
            x[j + q] = v1
            x[j + 2 * q] = v2
            x[j + 3 * q] = v3
    return 32 * q * reps


def probe(repeat: int = 5) -> dict:
    """Peak float64 FMA and multiply throughput of one core, lane operations per ns (best of ``repeat``)."""
    out = {}
    for name, fn, args in (("fma", _fma_probe, (0.9999999, 1e-7)), ("mul", _mul_probe, (0.9999999, 1.0000001))):
        x = np.random.default_rng(0).random(1024) + 1.0
        fn(x, *args, 2)
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            n_ops = fn(x, *args, 4000)
            best = min(best, (time.perf_counter() - t0) / n_ops)
        out[name] = 1e-9 / best
    out["peak"] = max(out["fma"], out["mul"])
    out["ceiling_ns"] = OPS_PER_UPDATE / out["peak"]
    return out


@numba.njit(cache=True, nogil=True)
def _spin(n):
    s = 0.0
    for i in range(n):
        s += i * 1e-9
    return s


def parallel_probe(n: int = 100_000_000) -> float:
    """How many cores this process gets now: 2 x (one thread's time) / (time of two threads at once), <= 2.

    A serial loop (latency-bound, no shared resource): 2.0 means two free cores, ~1 means the other core is busy
    (the machine is shared), so a 2-thread speed-up measured at the same moment is bounded by it.
    """
    import threading

    _spin(10)
    t0 = time.perf_counter()
    _spin(n)
    one = time.perf_counter() - t0
    ths = [threading.Thread(target=_spin, args=(n,)) for _ in range(2)]
    t0 = time.perf_counter()
    for t in ths:
        t.start()
    for t in ths:
        t.join()
    return 2.0 * one / (time.perf_counter() - t0)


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


def machine_line(p: dict | None = None) -> str:
    """One line naming the machine and its state: CPU, FMA/multiply probe, load average."""
    p = probe() if p is None else p
    return (f"machine: {cpu_info()}; probe: FMA {p['fma']:.1f}, multiply {p['mul']:.1f} lane-op/ns per core "
            f"(grid-kernel ceiling {p['ceiling_ns']:.4f} ns/update), cores free {parallel_probe():.2f} of 2; "
            f"load average {os.getloadavg()[0]:.2f}")


# ------------------------------------------------------------------ the former kernel (reference)
@numba.njit(cache=True, nogil=True)
def former_sdof_grid(coef, U, xr, xi, dmax, amax, tile):
    """The grid kernel before the FMA evaluation order (strict left-to-right order, no FMA), verbatim: the reference loop.

    ``U`` (n + 1, L) with row 0 the previous sample; state and maxima (G, L) as in
    :func:`gmss_ros.dynamics._kernels.sdof_grid`.
    """
    n = U.shape[0] - 1
    G, L = xr.shape
    for t0 in range(0, n, tile):
        t1 = min(n, t0 + tile)
        for g in range(G):
            a_r, a_i = coef[g, 0], coef[g, 1]
            c0r, c0i, c1r, c1i = coef[g, 2], coef[g, 3], coef[g, 4], coef[g, 5]
            k_r, k_i = coef[g, 6], coef[g, 7]
            sr = xr[g]
            si = xi[g]
            dm = dmax[g]
            am = amax[g]
            k = t0
            while k + 4 <= t1:
                for j in range(L):
                    x_r = sr[j]
                    x_i = si[j]
                    d = dm[j]
                    e = am[j]
                    u0 = U[k, j]
                    u1 = U[k + 1, j]
                    nr = a_r * x_r - a_i * x_i + c0r * u0 + c1r * u1
                    ni = a_r * x_i + a_i * x_r + c0i * u0 + c1i * u1
                    d = max(d, abs(nr))
                    e = max(e, abs(k_r * nr + k_i * ni - u1))
                    u0 = u1
                    u1 = U[k + 2, j]
                    x_r = a_r * nr - a_i * ni + c0r * u0 + c1r * u1
                    x_i = a_r * ni + a_i * nr + c0i * u0 + c1i * u1
                    d = max(d, abs(x_r))
                    e = max(e, abs(k_r * x_r + k_i * x_i - u1))
                    u0 = u1
                    u1 = U[k + 3, j]
                    nr = a_r * x_r - a_i * x_i + c0r * u0 + c1r * u1
                    ni = a_r * x_i + a_i * x_r + c0i * u0 + c1i * u1
                    d = max(d, abs(nr))
                    e = max(e, abs(k_r * nr + k_i * ni - u1))
                    u0 = u1
                    u1 = U[k + 4, j]
                    x_r = a_r * nr - a_i * ni + c0r * u0 + c1r * u1
                    x_i = a_r * ni + a_i * nr + c0i * u0 + c1i * u1
                    d = max(d, abs(x_r))
                    e = max(e, abs(k_r * x_r + k_i * x_i - u1))
                    sr[j] = x_r
                    si[j] = x_i
                    dm[j] = d
                    am[j] = e
                k += 4
            while k < t1:
                for j in range(L):
                    u0 = U[k, j]
                    u1 = U[k + 1, j]
                    x_r = sr[j]
                    x_i = si[j]
                    nr = a_r * x_r - a_i * x_i + c0r * u0 + c1r * u1
                    ni = a_r * x_i + a_i * x_r + c0i * u0 + c1i * u1
                    sr[j] = nr
                    si[j] = ni
                    dm[j] = max(dm[j], abs(nr))
                    am[j] = max(am[j], abs(k_r * nr + k_i * ni - u1))
                k += 1


# ------------------------------------------------------------------ the CLA-size grid
def former_grid_peaks(grid, Qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(disp, acc) of ``grid``'s oscillators (an unfed ``SDOFPeakGrid``) over ``Qdd`` by the former kernel, fed
    as the former ``SDOFPeakGrid.update`` did (sub-grids padded to 4 columns, pieces of 4096 samples)."""
    G, L = grid.active.shape
    disp, acc = np.zeros((G, L)), np.zeros((G, L))
    for gi, cj, coef in grid._parts:
        w = -(-cj.size // 4) * 4
        st = [np.zeros((gi.size, w)) for _ in range(4)]
        st[3][:, :cj.size] = np.abs(Qdd[0, cj])[None, :]
        prev = Qdd[0, cj]
        for s0 in range(1, Qdd.shape[0], 4096):
            piece = Qdd[s0:s0 + 4096]
            U = np.zeros((piece.shape[0] + 1, w))
            U[0, :cj.size] = prev
            U[1:, :cj.size] = piece[:, cj]
            former_sdof_grid(coef, U, *st, 64)
            prev = piece[-1, cj]
        disp[np.ix_(gi, cj)] = 2.0 * st[2][:, :cj.size]
        acc[np.ix_(gi, cj)] = st[3][:, :cj.size]
    return disp, acc


def cla_grid(seconds: float, rate: float = 5000.0):
    """(stats, Qdd): the CLA-size LV-alone statistics (its base-drive grid unfed) and ``seconds`` of Q̈_0ℓ."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from synthetic import cla_case

    from gmss_ros.dynamics.bounds import LVAloneStatistics
    from gmss_ros.dynamics.lv_alone import LVAloneIntegrator

    case = cla_case(rate, duration=seconds)
    sc, lv, dt = case["sc"], case["lv"], case["dt"]
    _, Qdd = LVAloneIntegrator(lv, dt).step(case["modal_force"])
    return (sc, lv, dt), Qdd


def time_grid(make, Qdd: np.ndarray, repeat: int) -> tuple[float, object]:
    """Median wall time of ``make().update(Qdd)`` (a fresh grid each time, kernels warm)."""
    g = make()
    g.update(Qdd[:9])
    times = []
    for _ in range(repeat):
        g = make()
        t0 = time.perf_counter()
        g.update(Qdd)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), g


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="seconds of the 5-kHz CLA event (default 1)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-former", action="store_true", help="skip the former kernel")
    args = ap.parse_args(argv)
    from gmss_ros.dynamics.basedrive import SDOFPeakGrid

    p0 = probe()
    print(machine_line(p0))
    (sc, lv, dt), Qdd = cla_grid(args.seconds)
    from gmss_ros.dynamics.bounds import LVAloneStatistics

    tun = (0.0, 0.05, -0.05)
    ref = LVAloneStatistics(sc, lv, dt, tun)._single
    n_osc = int(sum(gi.size * cj.size for gi, cj, _ in ref._parts))
    n_lane = int(sum(gi.size * w for (gi, _, _), w in zip(ref._parts, ref._width)))
    updates = n_osc * (Qdd.shape[0] - 1)

    def make(threads):
        return lambda: SDOFPeakGrid(dt, ref.omega, ref.zeta, ref.n_inputs, active=ref.active, threads=threads)

    print(f"CLA-size grid: {n_osc} oscillators ({len(ref._parts)} sub-grids, {n_lane} with padding) x "
          f"{Qdd.shape[0] - 1} samples = {updates:.3g} updates; medians of {args.repeat}")
    rows, grids, free = {}, {}, []
    for threads in (1, 2):
        t, grids[threads] = time_grid(make(threads), Qdd, args.repeat)
        rows[threads] = t
        free.append(parallel_probe())
    ceil = p0["ceiling_ns"]
    print(f"{'kernel':34s} {'ns/update':>10s} {'ceiling':>8s} {'of ceiling':>10s} {'speed-up':>9s}")
    for threads, t in rows.items():
        ns = t / updates * 1e9
        print(f"{'grid kernel, ' + str(threads) + ' thread' + 's' * (threads > 1):34s} {ns:10.4f} {ceil:8.4f} "
              f"{ceil / (ns * threads):9.0%} {rows[1] / t:8.2f}x" + ("  (ceiling and fraction per core)" if threads > 1 else
                                                                      "  target >= 75 % " + ("ok" if ceil / ns >= 0.75 else "MISSED")))
    print(f"cores free beside the runs (parallel probe): {', '.join(f'{f:.2f}' for f in free)}; the 2-thread target "
          f"(>= 1.8x) needs 2 free cores: speed-up {rows[1] / rows[2]:.2f}x "
          + ("ok" if rows[1] / rows[2] >= 1.8 else "MISSED" if min(free) > 1.9 else "not measurable now"))
    if not args.no_former:
        g0 = SDOFPeakGrid(dt, ref.omega, ref.zeta, ref.n_inputs, active=ref.active)
        former_grid_peaks(g0, Qdd[:9])
        t0 = time.perf_counter()
        disp_f, acc_f = former_grid_peaks(g0, Qdd)
        t_f = time.perf_counter() - t0
        ns = t_f / updates * 1e9
        print(f"{'former kernel (strict order), 1 thread':34s} {ns:10.4f} {ceil:8.4f} {ceil / ns:9.0%} "
              f"{t_f / rows[1]:8.2f}x slower")
        g = grids[1]
        act = ref.active
        zero = int(np.sum(act & (disp_f == 0)))
        nz = act & (disp_f > 0)
        rel_d = np.abs(g.disp - disp_f)[nz] / disp_f[nz]
        rel_a = np.abs(g.acc - acc_f)[nz] / acc_f[nz]
        print(f"maxima against the former kernel: largest relative difference disp {rel_d.max():.2e}, "
              f"acc {rel_a.max():.2e} (median {np.median(rel_d):.1e}, {np.median(rel_a):.1e})"
              + (f"; {zero} oscillators at rest in both (zero input)" if zero else ""))
        same = max(np.abs(grids[2].disp - g.disp).max() / np.abs(g.disp).max(),
                   np.abs(grids[2].acc - g.acc).max() / np.abs(g.acc).max())
        print(f"2 threads against 1 thread: largest difference {same:.1e} of the largest maximum")
    print(machine_line())
    return 0


if __name__ == "__main__":
    sys.exit(main())
