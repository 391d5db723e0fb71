"""Benchmark: gmss_ros.dynamics.srs vs pyyeti.srs.srs (speed and accuracy).

Case (brief of the SRS task): 100,000 samples at 10 kHz, 200 log-spaced frequencies
1-1000 Hz, Q = 10, one channel; pyyeti with ``parallel='no'``, with ``rolloff='none'``
and with its default ``rolloff='lanczos'``.  Best of ``--repeat`` interleaved runs (the
machine is shared: interleaving keeps the ratios fair when the load changes).

Signals: "band-limited random" (white noise, 8th-order Butterworth low-pass at 2.5 kHz,
5 % tapers at both ends) and "white noise".  Truth for the accuracy columns is the
band-limited interpretation of the samples: FFT upsampling by 8 (80 kHz), then our
exact-peak SRS there (its own model error is < 1e-8 at 80 points per cycle); the
pyyeti-at-80-kHz value is printed as a cross-check.

Second table ("accuracy"): worst error over 16 phases of the peak response to a unit
sine at the natural frequency (60 cycles) relative to the exact steady-state amplitude
Q sqrt(1 + 1/Q^2) -- the accuracy table of ``bench/RESULTS.md``.

Third table ("streaming, 21 channels, 100-sample blocks"): the bounds node's use,
``SRSStream(5000, geomspace(2, 500, 49), 10, 21)`` fed 20001 samples of white noise in
100-sample blocks with 3 envelope reads, both ``intersample`` settings; best of 3
(``time.perf_counter``), stream construction not included.

Results and their history: ``bench/RESULTS.md``.

Run: ``.venv/bin/python bench/bench_srs.py [--repeat N] [--quick]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy import signal

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from gmss_ros.dynamics.srs import SRSStream, srs, warm_up  # noqa: E402

SR = 10_000.0
N = 100_000
FREQ = np.geomspace(1.0, 1000.0, 200)
Q = 10.0


def _signals(rng):
    white = rng.standard_normal(N)
    sos = signal.butter(8, 2500.0, fs=SR, output="sos")
    bl = signal.sosfiltfilt(sos, rng.standard_normal(N + 4000))[2000:-2000]
    bl *= signal.windows.tukey(N, 0.05)
    return {"band-limited random": bl, "white noise": white}


def _interleaved(fns: dict, repeat: int) -> tuple[dict, dict]:
    best = {k: np.inf for k in fns}
    out = {}
    for _ in range(repeat):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            out[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best, out


def speed_table(repeat: int) -> None:
    import pyyeti.srs as ps

    rng = np.random.default_rng(2024)
    for name, x in _signals(rng).items():
        up = signal.resample(x, 8 * N)
        truth = srs(up, 8 * SR, FREQ, Q)
        py_up = ps.srs(up, 8 * SR, FREQ, Q, rolloff="none", parallel="no")

        def stream(block):
            st = SRSStream(SR, FREQ, Q)
            for i in range(0, N, block):
                st.update(x[i : i + block])
            return st.envelope[:, 0]

        fns = {
            "pyyeti rolloff='none'": lambda: ps.srs(x, SR, FREQ, Q, rolloff="none", parallel="no"),
            "pyyeti rolloff='lanczos' (default)": lambda: ps.srs(x, SR, FREQ, Q, parallel="no"),
            "ours ISO (rolloff='none', intersample=False)": lambda: srs(x, SR, FREQ, Q, rolloff="none", intersample=False),
            "ours rolloff='none', intersample": lambda: srs(x, SR, FREQ, Q, rolloff="none"),
            "ours default (fir + intersample)": lambda: srs(x, SR, FREQ, Q),
            "ours SRSStream, 1000-sample blocks": lambda: stream(1000),
            "ours SRSStream, 100-sample blocks": lambda: stream(100),
        }
        best, out = _interleaved(fns, repeat)
        t_none = best["pyyeti rolloff='none'"]
        t_lan = best["pyyeti rolloff='lanczos' (default)"]
        ref = out["pyyeti rolloff='none'"]
        hi = FREQ >= 300.0
        print(f"\n=== {name}: {N} samples at {SR:g} Hz, {FREQ.size} freqs 1-1000 Hz, Q={Q:g} ===")
        print(f"(truth: ours at 8x FFT-upsampled; pyyeti at 8x differs from it by "
              f"{np.max(np.abs(py_up / truth - 1)):.1e} max rel)")
        hdr = f"{'method':46s} {'time ms':>8s} {'x none':>7s} {'x lanczos':>9s} {'max|d| vs py none':>18s} {'err all':>8s} {'err>=300Hz':>10s}"
        print(hdr)
        print("-" * len(hdr))
        for k, t in best.items():
            v = out[k]
            d = np.max(np.abs(v / ref - 1))
            e = np.abs(v / truth - 1)
            print(f"{k:46s} {t * 1e3:8.1f} {t_none / t:7.2f} {t_lan / t:9.2f} {d:18.2e} {e.max():8.1e} {e[hi].max():10.1e}")
        for block in (1000, 100):
            k = f"ours SRSStream, {block}-sample blocks"
            print(f"  {k}: {best[k] / (N / block) * 1e6:.0f} us per update() call")


def per_call_table() -> None:
    """Streaming cost per call: update(block) followed by a read of .envelope."""
    rng = np.random.default_rng(3)
    print("\n=== SRSStream per call (update + envelope read), 200 freqs, Q=10, white noise ===")
    print(f"{'channels':>8s} {'block':>6s} {'us/call':>9s} {'us/sample/channel':>18s}")
    for nch in (1, 6):
        x = rng.standard_normal((30_000, nch))
        for block in (1, 10, 100, 1000):
            st = SRSStream(SR, FREQ, Q, nch)
            n = min(x.shape[0], 200 * block)
            t0 = time.perf_counter()
            for i in range(0, n, block):
                st.update(x[i : i + block])
                _ = st.envelope
            dt = (time.perf_counter() - t0) / (n // block)
            print(f"{nch:8d} {block:6d} {dt * 1e6:9.0f} {dt * 1e6 / block / nch:18.2f}")


def node_table(repeat: int = 3) -> None:
    """The bounds node's case: 21 channels, 100-sample blocks, 3 envelope reads."""
    sr, n, nch, block = 5000.0, 20001, 21, 100
    freq = np.geomspace(2.0, 500.0, 49)
    x = np.random.default_rng(8).standard_normal((n, nch))
    print(f"\n=== streaming, {nch} channels, {block}-sample blocks: {n} samples at {sr:g} Hz, {freq.size} freqs "
          f"2-500 Hz, Q=10, 3 envelope reads (best of {repeat}) ===")
    print(f"{'intersample':>11s} {'total ms':>9s} {'us/update':>10s} {'ns/osc-step':>12s}")
    for inter in (False, True):

        def run():
            st = SRSStream(sr, freq, 10.0, nch, intersample=inter)
            t0 = time.perf_counter()
            for k, i in enumerate(range(0, n, block)):
                st.update(x[i : i + block])
                if k % 67 == 66:
                    _ = st.envelope
            _ = st.envelope
            return time.perf_counter() - t0

        best = min(run() for _ in range(repeat))
        print(f"{str(inter):>11s} {best * 1e3:9.1f} {best / -(-n // block) * 1e6:10.0f} "
              f"{best / (n * nch * freq.size) * 1e9:12.2f}")


def accuracy_table() -> None:
    import pyyeti.srs as ps

    sr = 1000.0
    amp = Q * np.sqrt(1 + 1 / Q**2)
    phases = np.random.default_rng(7).uniform(0, 2 * np.pi, 16)
    print("\n=== accuracy: unit sine at f_n, 60 cycles, Q=10, worst of 16 phases, rel. error of the peak ===")
    cols = ["ISO (none, sampled)", "none + intersample", "fir + intersample", "fir, sampled", "pyyeti default"]
    print(f"{'sr/f_n':>6s} " + " ".join(f"{c:>20s}" for c in cols))
    for ppc in (3, 4, 5, 6, 8, 10, 12, 16, 20, 50):
        f = sr / ppc
        t = np.arange(int(60 * ppc) + 1) / sr
        res = [[] for _ in cols]
        for ph in phases:
            x = np.sin(2 * np.pi * f * t + ph)
            res[0].append(srs(x, sr, [f], Q, rolloff="none", intersample=False)[0])
            res[1].append(srs(x, sr, [f], Q, rolloff="none")[0])
            res[2].append(srs(x, sr, [f], Q)[0])
            res[3].append(srs(x, sr, [f], Q, intersample=False)[0])
            res[4].append(ps.srs(x, sr, [f], Q, parallel="no")[0])
        worst = []
        for r in res:
            e = np.array(r) / amp - 1
            worst.append(e[np.argmax(np.abs(e))])
        print(f"{ppc:6d} " + " ".join(f"{100 * w:+19.4f}%" for w in worst))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="speed table only, 3 repeats")
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores shared)")
    t0 = time.perf_counter()
    warm_up()
    print(f"warm_up() {time.perf_counter() - t0:.2f} s")
    node_table()
    speed_table(3 if args.quick else args.repeat)
    if not args.quick:
        per_call_table()
        accuracy_table()


if __name__ == "__main__":
    main()
