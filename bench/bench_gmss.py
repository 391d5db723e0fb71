"""Bench: GMSS pair bounds for 1000 SC modes x 500 LV modes x 3 tunings (0, +5 %, -5 %).

Run: ``.venv/bin/python bench/bench_gmss.py [--exact-pairs N]``.  Prints a table of wall times per
method.  The exact peak (third method) is timed on a random subset of pairs and extrapolated.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from gmss_ros.dynamics.gmss_pair import (PairParameters, coupled_roots, exact_peak, gmss_bound, gmss_bound_eq23,
                                         gmss_spectra, pair_parameters)


def synthetic_model(n_s: int = 1000, n_l: int = 500, n_i: int = 12, seed: int = 0):
    """A random but physically consistent CB spacecraft and free-free LV (6 rigid modes)."""
    rng = np.random.default_rng(seed)
    # interface rigid-body modes: 4 nodes x 3 translations about the origin
    xyz = rng.normal(size=(4, 3))
    phi_iR = np.zeros((n_i, 6))
    for a in range(4):
        for c in range(3):
            row = 3 * a + c
            phi_iR[row, c] = 1.0
            e = np.zeros(3)
            e[c] = 1.0
            phi_iR[row, 3:] = np.cross(xyz[a], e)  # e . (theta x r) = theta . (r x e)
    # interface stiffness with the rigid-body null space: k = N D N^T, N ⟂ phi_iR
    q, _ = np.linalg.qr(phi_iR, mode="complete")
    N = q[:, 6:]
    k_ii = N @ np.diag(rng.uniform(1e7, 1e9, n_i - 6)) @ N.T
    c_ii = 1e-4 * k_ii
    m_is = rng.normal(scale=2.0, size=(n_i, n_s)) / np.sqrt(n_s)
    m_ii_res = np.diag(rng.uniform(1.0, 20.0, n_i))
    omega_s = 2 * np.pi * np.sort(rng.uniform(5.0, 300.0, n_s))
    zeta_s = np.full(n_s, 0.01)
    omega = np.concatenate([np.zeros(6), 2 * np.pi * np.sort(rng.uniform(1.0, 200.0, n_l - 6))])
    zeta = np.full(n_l, 0.01)
    modal_mass = np.diag(np.concatenate([rng.uniform(1e4, 1e6, 6), np.ones(n_l - 6)]))
    phi_il = np.concatenate([phi_iR, rng.normal(scale=0.05, size=(n_i, n_l - 6))], axis=1)
    return m_ii_res, m_is, k_ii, c_ii, omega_s, zeta_s, modal_mass, omega, zeta, phi_il


def _sub(p: PairParameters, idx) -> PairParameters:
    return PairParameters(*(np.ascontiguousarray(np.asarray(x)[idx]) for x in p))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n-s", type=int, default=1000)
    ap.add_argument("--n-l", type=int, default=500)
    ap.add_argument("--exact-pairs", type=int, default=2000, help="pairs for the exact-peak timing (0 = skip)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--whole", action="store_true", help="also time the unblocked whole-array functions")
    args = ap.parse_args()
    model = synthetic_model(args.n_s, args.n_l)
    tunings = np.array([0.0, 0.05, -0.05])
    v0 = 1.0
    rows = []

    def timed(label, fn):
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            out = fn()
            best = min(best, time.perf_counter() - t0)
        rows.append((label, best))
        return out

    p = timed("pair_parameters (Eq. 15)", lambda: pair_parameters(*model, tuning=tunings))
    sp = timed("gmss_spectra Eqs. 17+22+23 (blocked)", lambda: gmss_spectra(p, v0, methods=("eq22", "eq23")))
    timed("gmss_spectra Eqs. 17+22 only", lambda: gmss_spectra(p, v0, methods=("eq22",)))
    timed("gmss_spectra Eqs. 17+23 only", lambda: gmss_spectra(p, v0, methods=("eq23",)))
    total = rows[0][1] + rows[1][1]
    if args.whole:
        R = timed("[whole arrays] coupled_roots Eq. 17", lambda: coupled_roots(p))
        timed("[whole arrays] gmss_bound Eqs. 20-22", lambda: gmss_bound(p, v0, roots=R))
        timed("[whole arrays] gmss_bound_eq23 Eq. 23", lambda: gmss_bound_eq23(p, v0, roots=R))
    b22, b23 = sp["eq22"], sp["eq23"]
    n_pairs = int(np.prod(p.shape))
    print(f"GMSS pair bench: {args.n_s} SC modes x {args.n_l} LV modes x {len(tunings)} tunings = {n_pairs:,} pairs")
    print(f"{'method':<38}{'time [s]':>10}{'ns/pair':>10}")
    for label, t in rows:
        print(f"{label:<38}{t:>10.3f}{1e9 * t / n_pairs:>10.1f}")
    print(f"{'TOTAL params + Eqs. 17, 22, 23':<38}{total:>10.3f}{1e9 * total / n_pairs:>10.1f}")
    ratio = b22.Q_sl[b23.Q_sl > 0] / b23.Q_sl[b23.Q_sl > 0]
    print(f"Eq.22 / Eq.23 over coupled pairs: median {np.median(ratio):.4f}, "
          f"range [{ratio.min():.4f}, {ratio.max():.4f}]")
    if args.exact_pairs:
        rng = np.random.default_rng(1)
        flat = rng.choice(n_pairs, size=min(args.exact_pairs, n_pairs), replace=False)
        idx = np.unravel_index(flat, p.shape)
        ps = _sub(p, idx)
        t0 = time.perf_counter()
        pk = exact_peak(ps, v_0l=v0)
        te = time.perf_counter() - t0
        print(f"{'exact_peak (subset)':<38}{te:>10.3f}{1e9 * te / flat.size:>10.1f}   ({flat.size} pairs; "
              f"extrapolated to all pairs: {te * n_pairs / flat.size:.0f} s; certified {pk.converged.mean():.1%})")
        ok = pk.q_value > 1e-12 * pk.q_value.max()
        e22 = b22.Q_sl[idx][ok] / pk.q_value[ok]
        e23 = b23.Q_sl[idx][ok] / pk.q_value[ok]
        print(f"bound / exact peak on the subset: Eq.22 median {np.median(e22):.3f} "
              f"[{e22.min():.3f}, {e22.max():.3f}], "
              f"Eq.23 median {np.median(e23):.3f} [{e23.min():.3f}, {e23.max():.3f}]")


if __name__ == "__main__":
    main()
