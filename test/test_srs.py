"""Tests of gmss_ros.dynamics.srs against independent truth.

Truth used: closed-form SDOF responses (step, ramp-step, half-sine, steady-state sine),
scipy.integrate.solve_ivp at tight tolerance, and pyyeti.srs.srs (imported inside the
tests: it changes numpy's print options).  The numba kernels are also checked against a
plain per-sample reference loop (every inter-sample interval evaluated, no screening) and
against a long-double recursion.
"""
from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from gmss_ros.dynamics.srs import SRSPeaks, SRSStream, srs, srs_coefficients

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

_srs_mod = importlib.import_module("gmss_ros.dynamics.srs")  # the module (the package exports the function)
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# ----------------------------------------------------------------------------- helpers
def _continuous_peak(fun, t0: float, t1: float, n: int = 20001) -> tuple[float, float]:
    """(max, min) of a smooth scalar function of time: dense grid + bounded refinement."""
    t = np.linspace(t0, t1, n)
    y = fun(t)
    out = []
    for sg in (1.0, -1.0):
        i = int(np.argmax(sg * y))
        res = minimize_scalar(
            lambda u: -sg * float(fun(np.array([u]))[0]),
            bounds=(t[max(i - 1, 0)], t[min(i + 1, n - 1)]),
            method="bounded",
            options={"xatol": 1e-14 * (t1 - t0)},
        )
        out.append(sg * max(sg * y[i], -res.fun))
    return out[0], out[1]


def _step_absacce(t, f, Q):
    """Absolute acceleration of an SDOF oscillator at rest for a unit step of base acceleration at t=0."""
    w = 2 * np.pi * f
    s = w / (2 * Q)
    wd = w * np.sqrt(1 - 1 / (4 * Q * Q))
    t = np.asarray(t, float)
    y = 1.0 - np.exp(-s * t) * (np.cos(wd * t) - (s / wd) * np.sin(wd * t))
    return np.where(t >= 0, y, 0.0)


def _ramp_absacce(t, f, Q):
    """Response to a unit-slope ramp of base acceleration from t=0: integral of the step response."""
    w = 2 * np.pi * f
    s = w / (2 * Q)
    wd = w * np.sqrt(1 - 1 / (4 * Q * Q))
    p = -s + 1j * wd
    t = np.maximum(np.asarray(t, float), 0.0)
    return t - ((1 + 1j * s / wd) * (np.exp(p * t) - 1) / p).real


def _halfsine_absacce(t, f, Q, A, T):
    """Absolute acceleration for the base pulse A sin(pi t / T), 0 <= t <= T (zero after)."""
    w = 2 * np.pi * f
    s = w / (2 * Q)
    wd = w * np.sqrt(1 - 1 / (4 * Q * Q))
    Om = np.pi / T
    Z = -A / (w * w - Om * Om + 2j * s * Om)  # z_p = Im(Z e^{i Om t})

    def zp(t):
        e = np.exp(1j * Om * t)
        return (Z * e).imag, (1j * Om * Z * e).imag

    p0, pd0 = zp(0.0)
    c1 = -p0
    c2 = (s * c1 - pd0) / wd

    def during(t):
        z, zd = zp(t)
        e, c, si = np.exp(-s * t), np.cos(wd * t), np.sin(wd * t)
        return z + e * (c1 * c + c2 * si), zd + e * ((-s * c1 + wd * c2) * c + (-s * c2 - wd * c1) * si)

    zT, zdT = during(T)
    d1 = zT
    d2 = (zdT + s * d1) / wd

    def after(t):
        tau = t - T
        e, c, si = np.exp(-s * tau), np.cos(wd * tau), np.sin(wd * tau)
        return e * (d1 * c + d2 * si), e * ((-s * d1 + wd * d2) * c + (-s * d2 - wd * d1) * si)

    t = np.asarray(t, float)
    z1, zd1 = during(np.minimum(t, T))
    z2, zd2 = after(np.maximum(t, T))
    z = np.where(t <= T, z1, z2)
    zd = np.where(t <= T, zd1, zd2)
    return -(2 * s * zd + w * w * z)


# ------------------------------------------------------------------------ vs pyyeti
@pytest.mark.parametrize("stype", ["absacce", "pvelo", "reldisp"])
def test_coefficients_equal_iso_formulas(stype):
    """Our modal derivation gives the ISO 18431-4 ramp-invariant (b, a) of pyyeti."""
    import pyyeti.srs as ps

    sr, Q = 2000.0, 10.0
    freq = np.array([5.0, 20.0, 100.0, 400.0, 900.0])
    b, a = srs_coefficients(sr, freq, Q, stype)
    fun = getattr(ps, stype)
    for j, f in enumerate(freq):
        bp, ap = fun(Q, 1 / sr, 2 * np.pi * f)
        # pyyeti's closed forms cancel digits when 2 pi f / sr is small (~eps / (w h)^2).
        assert np.max(np.abs(b[j] - bp)) <= 1e-9 * np.max(np.abs(bp))
        assert np.max(np.abs(a[j] - ap)) <= 1e-14


@pytest.mark.parametrize("stype", ["absacce", "pvelo", "reldisp"])
def test_iso_mode_equals_pyyeti(stype):
    """rolloff='none', intersample=False is pyyeti.srs.srs(rolloff='none') (all peaks, 2 channels).

    Tolerance 1e-8: pyyeti's direct-form coefficients lose ~eps/(2 pi f/sr)^2 relative
    (measured 5e-8 for reldisp at f/sr = 1e-4); here f/sr >= 2.5e-3.
    """
    import pyyeti.srs as ps

    rng = np.random.default_rng(11)
    sr = 2000.0
    x = rng.standard_normal((6000, 2)) * [3.0, 0.5]
    freq = np.geomspace(5.0, 800.0, 25)
    for peak in ("abs", "pos", "neg"):
        ours = srs(x, sr, freq, 10.0, peak=peak, stype=stype, rolloff="none", intersample=False)
        ref = ps.srs(x, sr, freq, 10.0, stype=stype, peak=peak, rolloff="none", parallel="no")
        np.testing.assert_allclose(ours, ref, rtol=1e-8, atol=0)


def test_default_matches_pyyeti_where_pyyeti_is_accurate():
    """Band-limited input (content < sr/100), >= 100 samples per cycle: agreement within
    pyyeti's own error bound.

    pyyeti (rolloff='none') picks peaks at samples and attenuates content at frequency
    f_c by sinc^2(f_c/sr); for a response band-limited to f_c the two errors are at most
    1-cos(pi f_c/sr) + 1-sinc^2(f_c/sr) = 8.2e-4.  The same model with exact
    inter-sample peaks is never below the sampled peak.
    """
    import pyyeti.srs as ps
    from scipy import signal

    rng = np.random.default_rng(12)
    sr = 5000.0
    fc = sr / 100
    sos = signal.butter(8, fc, fs=sr, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal(20000))[2000:-2000]
    freq = np.geomspace(2.0, 50.0, 12)
    ref = ps.srs(x, sr, freq, 10.0, rolloff="none", parallel="no")
    bound = (1 - np.cos(np.pi * fc / sr)) + (1 - np.sinc(fc / sr) ** 2)
    assert np.max(np.abs(srs(x, sr, freq, 10.0) / ref - 1)) <= bound
    rel = srs(x, sr, freq, 10.0, rolloff="none") / ref - 1
    assert np.all(rel >= -1e-9) and np.all(rel <= bound)


# ------------------------------------------------------------------ closed-form truth
def test_ramp_step_exact():
    """A sampled unit step is, for the ramp-invariant model, a ramp from 0 at t=-h to 1 at t=0.

    Closed form: y(t) = (R(t + h) - R(t)) / h with R the unit-ramp response; its
    continuous peak must equal srs(rolloff='none') to rounding.
    """
    sr, Q = 1000.0, 10.0
    h = 1 / sr
    x = np.ones(801)
    freq = np.array([3.0, 17.0, 60.0, 150.0, 330.0, 480.0])
    ours = srs(x, sr, freq, Q, rolloff="none", peak="all")
    for j, f in enumerate(freq):
        fun = lambda t: (_ramp_absacce(t + h, f, Q) - _ramp_absacce(t, f, Q)) / h  # noqa: E731
        ymax, ymin = _continuous_peak(fun, 0.0, 0.8, 200001)
        assert ours.pos[j] == pytest.approx(abs(ymax), rel=1e-10)
        assert ours.neg[j] == pytest.approx(abs(ymin), rel=1e-10)
        assert ours.abs[j] == pytest.approx(max(abs(ymax), abs(ymin)), rel=1e-10)


def test_ideal_step_within_discretisation_error():
    """Ideal unit step: peak of 1 - e^{-st}(cos wd t - s/wd sin wd t).

    The sampled step is that step smeared over one sample; the peak differs by
    O((w h)^2): bound (w h)^2 / 8 at >= 50 samples per cycle.
    """
    sr, Q = 2000.0, 10.0
    freq = np.array([2.0, 10.0, 40.0])
    x = np.ones(int(1.0 * sr) + 1)
    ours = srs(x, sr, freq, Q)
    for j, f in enumerate(freq):
        ymax, _ = _continuous_peak(lambda t: _step_absacce(t, f, Q), 0.0, 1.0, 100001)
        wh = 2 * np.pi * f / sr
        assert abs(ours[j] / ymax - 1) <= wh**2 / 8
        assert ymax > 1.7  # sanity of the closed form: overshoot of a Q=10 oscillator


def test_halfsine_closed_form():
    """Half-sine pulse (50 g, 10 ms), 100 samples per pulse.

    rolloff='none': piecewise-linear interpolation loses (pi h / T)^2 / 12 of the pulse
    (8.2e-5 here) -- asserted as bounds on the relative error of every frequency.
    rolloff='fir': the pre-emphasis rings at the pulse's slope discontinuities; measured
    <= 3.8e-4 at 10 samples per cycle, asserted <= 5e-4.
    """
    Q, A, T, sr = 10.0, 50 * 9.80665, 0.01, 10000.0
    t = np.arange(int(0.3 * sr) + 1) / sr
    x = np.where(t <= T, A * np.sin(np.pi * t / T), 0.0)
    freq = np.array([5.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0])
    ref = np.array([max(map(abs, _continuous_peak(lambda u: _halfsine_absacce(u, f, Q, A, T), 0, t[-1], 200001))) for f in freq])
    lin = (np.pi / (sr * T)) ** 2 / 12
    rel_none = srs(x, sr, freq, Q, rolloff="none") / ref - 1
    assert np.all(rel_none < 0) and np.all(rel_none > -1.2 * lin)
    rel_fir = srs(x, sr, freq, Q) / ref - 1
    assert np.max(np.abs(rel_fir)) <= 5e-4


def test_halfsine_closed_form_is_right():
    """Guard the closed form used above against an ODE solution."""
    Q, A, T, f = 10.0, 100.0, 0.01, 120.0
    w, z = 2 * np.pi * f, 0.5 / Q
    sol = solve_ivp(
        lambda t, y: [y[1], -(A * np.sin(np.pi * t / T) if t <= T else 0.0) - 2 * z * w * y[1] - w * w * y[0]],
        (0, 0.05), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True, max_step=T / 20,
    )
    tt = np.linspace(0, 0.05, 501)
    zz = sol.sol(tt)
    y = -(2 * z * w * zz[1] + w * w * zz[0])
    np.testing.assert_allclose(_halfsine_absacce(tt, f, Q, A, T), y, atol=1e-9 * np.max(np.abs(y)))


@pytest.mark.parametrize("ppc", [4.0, 6.0, 10.0, 20.0])
def test_sine_dwell_bias(ppc):
    """Unit sine at the natural frequency: steady-state peak is Q sqrt(1 + 1/Q^2).

    rolloff='none' + intersample: the piecewise-linear model scales the sine by
    sinc^2(f/sr) (+ images, < 1e-3); rolloff='fir' removes that to within the
    documented table (<= 2.0 % at 4, 0.25 % at 6, 0.012 % at 10, 3e-6 at 20 points per cycle).
    """
    Q, sr = 10.0, 1000.0
    f = sr / ppc
    n = int(60 * ppc) + 1
    t = np.arange(n) / sr
    x = np.sin(2 * np.pi * f * t + 0.3)
    amp = Q * np.sqrt(1 + 1 / Q**2)
    none = srs(x, sr, [f], Q, rolloff="none")[0] / amp
    assert abs(none - np.sinc(1 / ppc) ** 2) < 1e-3 * (10 / ppc) ** 2 + 1e-6
    fir = srs(x, sr, [f], Q)[0] / amp - 1
    limit = {4.0: 0.02, 6.0: 2.5e-3, 10.0: 1.2e-4, 20.0: 3e-6}[ppc]
    assert abs(fir) <= limit
    assert abs(fir) < 0.2 * abs(none - 1)  # the correction really corrects


# ------------------------------------------------------------------ ODE truth
def test_intersample_peak_is_exact_for_piecewise_linear_input():
    """Exact continuous peak at 3.3-20 samples per cycle vs solve_ivp on the interpolant.

    The oscillator is integrated interval by interval (DOP853, rtol 1e-13) on the
    piecewise-linear input the ramp-invariant filter assumes; its peak is refined by a
    bounded search.  Agreement ~1e-13 measured, asserted 1e-10.  Also checks that the
    sampled (ISO) peak is below it by more than 1 %.
    """
    rng = np.random.default_rng(3)
    sr, Q, n = 100.0, 10.0, 60
    x = rng.standard_normal(n)
    h = 1 / sr
    for f in (sr / 3.3, sr / 5.0, sr / 8.0, sr / 20.0):
        w, z = 2 * np.pi * f, 0.5 / Q
        state = np.zeros(2)
        sols = []
        prev = 0.0
        for k in range(n):  # interval ending at sample k (t from (k-1)h to kh)
            a0, a1 = prev, x[k]
            sol = solve_ivp(
                lambda t, y: [y[1], -(a0 + (a1 - a0) * t / h) - 2 * z * w * y[1] - w * w * y[0]],
                (0, h), state, method="DOP853", rtol=1e-13, atol=1e-16, dense_output=True,
            )
            state = sol.y[:, -1]
            prev = x[k]
            if k >= 1:
                sols.append(sol.sol)
        uu = np.linspace(0.0, h, 101)
        ys = [-(2 * z * w * s(uu)[1] + w * w * s(uu)[0]) for s in sols]
        peaks = []
        for sg in (1.0, -1.0):
            order = np.argsort([-np.max(sg * y) for y in ys])[:3]  # refine the 3 best intervals
            vals = []
            for i in order:
                s = sols[i]
                fun = lambda t, s=s: -(2 * z * w * s(t)[1] + w * w * s(t)[0])  # noqa: E731
                vals.append(_continuous_peak(fun, 0.0, h, 101)[0 if sg > 0 else 1])
            peaks.append(max(vals) if sg > 0 else min(vals))
        best, worst = peaks
        ours = srs(x, sr, [f], Q, rolloff="none", peak="all")
        assert ours.pos[0] == pytest.approx(abs(best), rel=1e-10)
        assert ours.neg[0] == pytest.approx(abs(worst), rel=1e-10)
        iso = srs(x, sr, [f], Q, rolloff="none", intersample=False)[0]
        if sr / f < 10:
            assert iso < 0.99 * ours.abs[0]


def test_smooth_input_against_ode():
    """Band-limited input known in closed form (tones at 0.02-0.15 sr under a smooth window).

    solve_ivp integrates the oscillator on the exact input.  The default model (fir)
    reproduces a tone at nu = f/sr with gain sinc^2(nu) G(nu) (G the pre-emphasis
    response), so the SRS must agree within 1.5 * |1 - sinc^2 G| at the highest tone
    (1.1e-3 at nu = 0.15); the default must also beat the plain ramp-invariant model.
    """
    rng = np.random.default_rng(21)
    sr, Q = 1000.0, 10.0
    tones = np.array([20.0, 55.0, 90.0, 150.0])
    amps = rng.uniform(0.5, 1.5, tones.size)
    phases = rng.uniform(0, 2 * np.pi, tones.size)
    dur = 0.5

    def accel(t):
        t = np.asarray(t, float)
        win = np.sin(np.pi * np.clip(t / dur, 0, 1)) ** 2
        return win * np.sum(amps[:, None] * np.sin(2 * np.pi * tones[:, None] * t[None, :] + phases[:, None]), axis=0)

    t = np.arange(int(dur * sr) + 1) / sr
    x = accel(t)
    freq = np.array([20.0, 90.0, 150.0, 200.0])
    fir = srs(x, sr, freq, Q)
    none = srs(x, sr, freq, Q, rolloff="none")
    nu = tones.max() / sr
    gain = np.sinc(nu) ** 2 * (37 / 30 - 23 / 90 * np.cos(2 * np.pi * nu) + 1 / 45 * np.cos(4 * np.pi * nu))
    tol = 1.5 * abs(1 - gain) + 1e-5
    for j, f in enumerate(freq):
        w, z = 2 * np.pi * f, 0.5 / Q
        sol = solve_ivp(
            lambda tt, y: [y[1], -accel(np.array([tt]))[0] - 2 * z * w * y[1] - w * w * y[0]],
            (0, dur), [0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True,
        )
        fun = lambda tt: -(2 * z * w * sol.sol(tt)[1] + w * w * sol.sol(tt)[0])  # noqa: E731
        ymax, ymin = _continuous_peak(fun, 0.0, dur, 20001)
        truth = max(abs(ymax), abs(ymin))
        assert abs(fir[j] / truth - 1) <= tol
        if f >= 90.0:
            assert abs(fir[j] / truth - 1) < abs(none[j] / truth - 1)


# ------------------------------------------------------- structure: independence, streams
def test_frequency_result_independent_of_other_frequencies():
    """Each frequency's value is the same whatever else is requested (pyyeti's upsampling is not)."""
    rng = np.random.default_rng(4)
    sr = 1000.0
    x = rng.standard_normal((3000, 2))
    low = np.array([1.0, 7.5, 33.0])
    alone = srs(x, sr, low, 10.0, peak="all")
    with_high = srs(x, sr, np.concatenate([low, [480.0, 499.0]]), 10.0, peak="all")
    for a, b in zip(alone, with_high):
        np.testing.assert_allclose(b[:3], a, rtol=1e-12, atol=0)
    singles = np.array([srs(x[:, 1], sr, [f], 10.0) for f in low])[:, 0]
    np.testing.assert_allclose(alone.abs[:, 1], singles, rtol=1e-12, atol=0)


@pytest.mark.parametrize("rolloff,intersample", [("fir", True), ("none", True), ("fir", False), ("none", False)])
@pytest.mark.parametrize("stype", ["absacce", "reldisp"])
def test_stream_equals_batch(rolloff, intersample, stype):
    """Random block sizes (1 .. 700, including single samples): running peaks == batch to 1e-12."""
    rng = np.random.default_rng([len(rolloff), int(intersample), len(stype)])
    sr = 1000.0
    freq = np.geomspace(0.8, 480.0, 30)
    x = rng.standard_normal((4000, 2)) * [1.0, 20.0]
    st = SRSStream(sr, freq, 8.0, n_channels=2, stype=stype, rolloff=rolloff, intersample=intersample)
    i = 0
    checks = 0
    marks = [700, 2100]  # also check at random points
    while i < x.shape[0]:
        m = int(rng.choice([1, 2, 3, int(rng.integers(1, 700))]))
        st.update(x[i : i + m])
        i = min(i + m, x.shape[0])
        if rng.random() < 0.1 or i == x.shape[0] or (marks and i >= marks[0]):
            while marks and i >= marks[0]:
                marks.pop(0)
            ref = srs(x[:i], sr, freq, 8.0, peak="all", stype=stype, rolloff=rolloff, intersample=intersample)
            for got, want in zip((st.envelope, st.pos, st.neg), ref):
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
            checks += 1
    assert st.n_samples == x.shape[0] and checks >= 3


def test_stream_one_channel_1d_blocks_and_reset():
    rng = np.random.default_rng(5)
    x = rng.standard_normal(500)
    st = SRSStream(200.0, [5.0, 50.0], n_channels=1)
    assert np.all(st.envelope == 0.0) and st.envelope.shape == (2, 1)
    for blk in np.array_split(x, 7):
        st.update(blk)
    np.testing.assert_allclose(st.envelope[:, 0], srs(x, 200.0, [5.0, 50.0]), rtol=1e-12)
    st.reset()
    assert st.n_samples == 0 and np.all(st.envelope == 0.0)
    st.update(x[:, None])
    np.testing.assert_allclose(st.envelope[:, 0], srs(x, 200.0, [5.0, 50.0]), rtol=1e-12)


def test_output_shapes_and_peak_all():
    rng = np.random.default_rng(6)
    x = rng.standard_normal((400, 3))
    out = srs(x, 100.0, [1.0, 2.0, 3.0, 4.0], peak="all")
    assert isinstance(out, SRSPeaks) and out.abs.shape == (4, 3)
    np.testing.assert_array_equal(out.abs, np.maximum(out.pos, out.neg))
    np.testing.assert_array_equal(srs(x, 100.0, [1.0, 2.0, 3.0, 4.0]), out.abs)
    assert srs(x[:, 0], 100.0, 2.0).shape == (1,)
    # a single sample: y0 = b0 x0
    b, _ = srs_coefficients(100.0, [2.0])
    assert srs([3.0], 100.0, [2.0], rolloff="none")[0] == pytest.approx(3.0 * b[0, 0], rel=1e-14)


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(freq=[0.0, 10.0]), "freq"),
        (dict(freq=[-1.0]), "freq"),
        (dict(freq=[50.0]), "freq"),  # = sr/2
        (dict(freq=[60.0]), "freq"),
        (dict(freq=[[1.0, 2.0]]), "freq"),
        (dict(freq=[]), "freq"),
        (dict(freq=[np.nan]), "freq"),
        (dict(Q=0.5), "Q"),
        (dict(Q=-3.0), "Q"),
        (dict(Q=np.inf), "Q"),
        (dict(sr=0.0), "sr"),
        (dict(sr=-100.0), "sr"),
        (dict(sr=np.nan), "sr"),
        (dict(accel=np.array([1.0, np.nan, 2.0])), "accel"),
        (dict(accel=np.array([1.0, np.inf])), "accel"),
        (dict(accel=np.zeros((4, 2, 2))), "accel"),
        (dict(accel=np.zeros(0)), "accel"),
        (dict(accel=np.zeros((5, 0))), "accel"),
        (dict(accel=np.ones(4) * 1j), "accel"),
        (dict(accel="abc"), "accel"),
        (dict(peak="max"), "peak"),
        (dict(stype="relacce"), "stype"),
        (dict(rolloff="lanczos"), "rolloff"),
        (dict(intersample="yes"), "intersample"),
    ],
)
def test_bad_input_raises_valueerror_naming_argument(kwargs, match):
    args = dict(accel=np.ones(10), sr=100.0, freq=[10.0], Q=10.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        srs(args.pop("accel"), args.pop("sr"), args.pop("freq"), args.pop("Q"), **args)


def test_stream_bad_input():
    with pytest.raises(ValueError, match="n_channels"):
        SRSStream(100.0, [10.0], n_channels=0)
    with pytest.raises(ValueError, match="freq"):
        SRSStream(100.0, [10.0, 50.0])
    with pytest.raises(ValueError, match="Q"):
        SRSStream(100.0, [10.0], Q=0.2)
    st = SRSStream(100.0, [10.0], n_channels=2)
    with pytest.raises(ValueError, match="block"):
        st.update(np.ones(5))  # 1-D needs n_channels == 1
    with pytest.raises(ValueError, match="block"):
        st.update(np.ones((5, 3)))
    with pytest.raises(ValueError, match="block"):
        st.update(np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match="block"):
        st.update(np.ones((0, 2)))
    assert st.n_samples == 0


def test_many_candidates_with_intermediate_evaluation(monkeypatch):
    """Stationary sine: every cycle's peak is a candidate; a tiny queue limit forces many
    intermediate evaluations, and the peak must still be the steady-state amplitude
    (scaled by the documented fir gain sinc^2 G at 8 points per cycle, <= 4.2e-4)."""
    import importlib

    mod = importlib.import_module("gmss_ros.dynamics.srs")
    monkeypatch.setattr(mod, "_MAX_PENDING", 5)
    Q, sr, ppc = 10.0, 800.0, 8.0
    f = sr / ppc
    t = np.arange(int(80 * ppc) + 1) / sr
    x = np.sin(2 * np.pi * f * t + 1.1)
    amp = Q * np.sqrt(1 + 1 / Q**2)
    out = srs(x, sr, [f], Q, peak="all")
    for v in out:
        assert abs(v[0] / amp - 1) <= 4.2e-4
    st = SRSStream(sr, [f], Q)
    for blk in np.array_split(x, 9):
        st.update(blk)
        _ = st.envelope
    assert st.envelope[0, 0] == pytest.approx(out.abs[0], rel=1e-12)


# ------------------------------------------------------------ kernels vs a plain reference loop
def _reference_srs(x, sr, freq, Q, stype="absacce", rolloff="fir", intersample=True):
    """Plain per-sample loop, the truth for the kernels: (abs, pos, neg), each (F, nch).

    Pre-emphasis with zeros before the record and the odd reflection after it; complex
    recursion eta_n = rho_n + beta1 a_n, rho_{n+1} = mu eta_n + beta0 a_n; with
    ``intersample`` the exact extreme of EVERY sample interval (no candidate screening).
    """
    x = np.asarray(x, float)
    n, nch = x.shape
    freq = np.asarray(freq, float)
    a = x
    if rolloff == "fir":
        xz = np.vstack([np.zeros((2, nch)), x])
        ext = np.vstack([xz, 2 * x[-1] - xz[-2], 2 * x[-1] - xz[-3]])
        a = 37 / 30 * ext[2:-2] + -23 / 180 * (ext[1:-3] + ext[3:-1]) + 1 / 90 * (ext[:-4] + ext[4:])
    _, _, mu, b0, b1 = _srs_mod._modal(sr, freq, Q, stype)
    rho = np.zeros((freq.size, nch), complex)
    Y = np.empty((n, freq.size, nch))
    for k in range(n):
        eta = rho + b1[:, None] * a[k]
        Y[k] = eta.real
        rho = mu[:, None] * eta + b0[:, None] * a[k]
    ymax, ymin = Y.max(axis=0), Y.min(axis=0)
    if intersample and n > 1:
        bank = _srs_mod._Bank(sr, freq, Q, stype)
        shape = (n - 1, freq.size, nch)
        f = np.broadcast_to(np.arange(freq.size)[None, :, None], shape).ravel()
        a0, a1 = (np.broadcast_to(v[:, None, :], shape).ravel() for v in (a[:-1], a[1:]))
        for sign in (1.0, -1.0):
            v = _srs_mod._interval_max(bank, f, Y[:-1].ravel(), Y[1:].ravel(), a0, a1, np.full(f.size, sign))
            v = v.reshape(shape).max(axis=0)
            ymax, ymin = (np.maximum(ymax, v), ymin) if sign > 0 else (ymax, np.minimum(ymin, -v))
    pos, neg = np.abs(ymax), np.abs(ymin)
    return np.maximum(pos, neg), pos, neg


def _stream(x, sr, freq, Q, sizes, reads=(), **kw):
    """SRSStream fed with blocks of the given sizes (cycled); envelope read after the blocks in ``reads``."""
    st = SRSStream(sr, freq, Q, x.shape[1], **kw)
    i = k = 0
    while i < x.shape[0]:
        m = sizes[k % len(sizes)]
        st.update(x[i : i + m])
        i += m
        if k in reads:
            _ = st.envelope
        k += 1
    return st


@pytest.mark.parametrize("rolloff,intersample", [("fir", False), ("none", False), ("fir", True), ("none", True)])
@pytest.mark.parametrize("stype", ["absacce", "pvelo", "reldisp"])
def test_kernels_equal_reference_loop(rolloff, intersample, stype):
    """Same peaks (abs, pos, neg) to 1e-12 as the plain loop, batch and any block splitting, 3 channels."""
    rng = np.random.default_rng([7, len(rolloff), int(intersample), len(stype)])
    sr, Q = 1000.0, 12.0
    freq = np.geomspace(0.5, 450.0, 17)
    x = rng.standard_normal((2500, 3)) * [1.0, 30.0, 0.01]
    x[:, 2] += np.sin(2 * np.pi * 40.0 * np.arange(2500) / sr)  # a sine: long runs of near-peak cycles
    kw = dict(stype=stype, rolloff=rolloff, intersample=intersample)
    ref = _reference_srs(x, sr, freq, Q, **kw)
    got = srs(x, sr, freq, Q, peak="all", **kw)
    for g, r in zip(got, ref):
        np.testing.assert_allclose(g, r, rtol=1e-12, atol=0)
    np.testing.assert_allclose(srs(x, sr, freq, Q, **kw), ref[0], rtol=1e-12, atol=0)
    sizes = [int(v) for v in rng.integers(1, 400, 40)]
    for blocks, reads in (([1, 1, 2, 100], ()), ([100], (3, 7, 20)), (sizes, range(0, 200, 3)), ([2500], ())):
        st = _stream(x, sr, freq, Q, blocks, reads, **kw)
        for g, r in zip((st.envelope, st.pos, st.neg), ref):
            np.testing.assert_allclose(g, r, rtol=1e-12, atol=0)


def test_numba_engine_long_record_against_extended_precision():
    """The kernel's recursion against a long-double one (independent truth): 1e-13 after 30000
    samples at f/sr down to 1e-4 (slowly decaying oscillators accumulate rounding)."""
    rng = np.random.default_rng(21)
    sr, Q = 2000.0, 25.0
    freq = np.array([0.2, 1.0, 13.0, 170.0, 900.0])
    x = rng.standard_normal(30000)
    got = srs(x, sr, freq, Q, peak="all", rolloff="none", intersample=False)
    ld = np.longdouble
    _, _, mu, b0, b1 = _srs_mod._modal(sr, freq, Q, "absacce")
    mur, mui, b0r, b0i, b1r, b1i = (v.astype(ld) for v in (mu.real, mu.imag, b0.real, b0.imag, b1.real, b1.imag))
    rr = np.zeros(freq.size, ld)
    ri = np.zeros(freq.size, ld)
    ymax = np.full(freq.size, -np.inf, ld)
    ymin = np.full(freq.size, np.inf, ld)
    for a in x.astype(ld):
        er, ei = rr + b1r * a, ri + b1i * a
        rr, ri = mur * er - mui * ei + b0r * a, mur * ei + mui * er + b0i * a
        ymax = np.maximum(ymax, er)
        ymin = np.minimum(ymin, er)
    np.testing.assert_allclose(got.pos, np.abs(ymax).astype(float), rtol=1e-13, atol=0)
    np.testing.assert_allclose(got.neg, np.abs(ymin).astype(float), rtol=1e-13, atol=0)


def test_kernels_read_only_and_strided_blocks():
    """Blocks as decoded from messages (read-only) or column slices (strided): same result as the reference loop."""
    rng = np.random.default_rng(22)
    base = rng.standard_normal((1200, 5))
    freq = np.geomspace(2.0, 200.0, 9)
    for rolloff in ("fir", "none"):
        ref = _reference_srs(base[:, 1:4], 500.0, freq, 10.0, rolloff=rolloff, intersample=False)[0]
        st = SRSStream(500.0, freq, 10.0, 3, rolloff=rolloff, intersample=False)
        for i in range(0, 1200, 100):
            if i % 200:
                blk = np.frombuffer(np.ascontiguousarray(base[i : i + 100, 1:4]).tobytes()).reshape(-1, 3)
                assert not blk.flags.writeable
            else:
                blk = base[i : i + 100, 1:4]
                assert not blk.flags.c_contiguous
            st.update(blk)
        np.testing.assert_allclose(st.envelope, ref, rtol=1e-12, atol=0)


_NODE_CASE = """
import json
import numpy as np
import numba
from gmss_ros.dynamics import _srs_kernels as k
from gmss_ros.dynamics.srs import SRSStream, warm_up


def counts():
    kernels = {n: getattr(k, n) for n in dir(k)}
    return {n: len(d.signatures) for n, d in kernels.items() if isinstance(d, numba.core.dispatcher.Dispatcher)}

warm_up()
before = counts()
x = np.random.default_rng(0).standard_normal((1001, 21))
for inter in (False, True):
    s = SRSStream(5000.0, np.geomspace(2.0, 500.0, 49), 10.0, 21, intersample=inter)
    for i in range(0, 1001, 100):
        s.update(np.frombuffer(x[i : i + 100].tobytes()).reshape(-1, 21))  # read-only, as from a message
        if i % 300 == 0:
            _ = s.envelope
print(json.dumps({"before": before, "after": counts()}))
"""


def _python(code: str, **env) -> subprocess.CompletedProcess:
    e = dict(os.environ, PYTHONPATH=_ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""), **env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=300, check=False)


def test_warm_up_loads_every_kernel_signature_of_the_node_case():
    """After warm_up(), streaming the bounds node's case (21 channels, 100-sample read-only blocks,
    with and without intersample) compiles nothing new (fresh process)."""
    out = _python(_NODE_CASE)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["before"] == res["after"]
    assert res["before"]["_run_peaks"] == 1 and res["before"]["_run_intersample"] == 1
