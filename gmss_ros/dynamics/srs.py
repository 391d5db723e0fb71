"""Shock response spectrum (SRS): batch :func:`srs` and streaming :class:`SRSStream`.

The SRS is the peak response of a bank of base-excited single-degree-of-freedom
(SDOF) oscillators.  For natural frequency :math:`f_n` (Hz), :math:`\\omega = 2\\pi f_n`,
:math:`\\zeta = 1/(2Q)` and base acceleration :math:`a(t)` (m/s^2) the relative
displacement :math:`z` (m) obeys

.. math:: \\ddot z + 2\\zeta\\omega\\dot z + \\omega^2 z = -a(t),

and the reported responses are the absolute acceleration
:math:`\\ddot z + a = -(2\\zeta\\omega\\dot z + \\omega^2 z)` (m/s^2, ``"absacce"``), the
pseudo-velocity :math:`\\omega z` (m/s, ``"pvelo"``) and the relative displacement
:math:`z` (m, ``"reldisp"``).

Method
------
The input is modelled as the piecewise-linear interpolant of its samples (the
Smallwood / ISO 18431-4 ramp-invariant model used by ``pyyeti.srs.srs`` and
``endaq``).  Each oscillator is written in complex modal form
:math:`\\dot\\eta = p\\eta + k a(t)`, :math:`y = \\mathrm{Re}\\,\\eta`,
:math:`p = -\\zeta\\omega + i\\omega\\sqrt{1-\\zeta^2}`, and propagated exactly over one
sample interval :math:`h`: :math:`\\eta_n = \\rho_n + \\beta_1 a_n`,
:math:`\\rho_{n+1} = \\mu\\eta_n + \\beta_0 a_n` (``_modal``; its sampled impulse response is
that of the ISO recursion, but the complex first-order form avoids the
ill-conditioning of the direct-form coefficients at low :math:`f_n h`).  The
recursion runs in the numba kernels of :mod:`gmss_ros.dynamics._srs_kernels`; call
:func:`warm_up` at start-up so that no block pays for loading them.

Two effects make a sampled SRS wrong when :math:`sr/f_n` is small: the peak falls
between samples (up to :math:`1-\\cos(\\pi f_n/sr)` for a sinusoid), and the
piecewise-linear model attenuates content at :math:`f` by :math:`\\mathrm{sinc}^2(f/sr)`.

``intersample=True`` (default) removes the first.  On a sample interval the model
response is exactly :math:`y(\\tau) = \\mathrm{Re}(A_0 + A_1\\tau + \\alpha e^{p\\tau})`; its
maximum is found by safeguarded Newton iteration from a 9-point grid.  Only intervals
that can beat the current peak are evaluated: writing
:math:`y(\\tau) = w_1 y_{n-1} + w_2 y_n + w_3 a_{n-1} + w_4 a_n` with
:math:`w_1, w_2 \\ge 0`, an interval is skipped when
:math:`m + D|m| + W\\max(|a_{n-1}|, |a_n|)` is below the peak, where
:math:`m = \\max(y_{n-1}, y_n)`, :math:`D = \\sup|w_1 + w_2 - 1|` and
:math:`W = \\sup(|w_3| + |w_4|)` -- a rigorous bound, so the result is the exact
continuous-time peak of the modelled response.  This is done per frequency: a
frequency's value does not depend on which other frequencies are requested.

``rolloff="fir"`` (default) reduces the second: the samples are passed through the
symmetric 5-tap pre-emphasis ``[1/90, -23/180, 37/30, -23/180, 1/90]`` whose response
:math:`G(\\nu)` makes :math:`\\mathrm{sinc}^2(\\nu)G(\\nu) = 1 + O(\\nu^6)`; the ramp-invariant
model is then applied to the filtered samples.  Samples before the record are zero
(the ISO convention), after it they are the odd reflection about the last sample.
``rolloff="none"`` with ``intersample=False`` is the plain ISO sampled SRS of
``pyyeti.srs.srs(..., rolloff='none')``.  Residual errors per points per cycle and
speed: ``bench/RESULTS.md`` (measured by ``bench/bench_srs.py``).
"""
from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from . import _srs_kernels as _sk

__all__ = ["srs", "SRSStream", "SRSPeaks", "srs_coefficients", "srs_grid", "warm_up", "GRID_MAX_FRACTION"]

#: Highest SRS natural frequency as a fraction of the sample rate (the recursion needs f < sr/2).
GRID_MAX_FRACTION = 0.45


def srs_grid(f_min: float, f_max: float, per_octave: int, sample_rate: float | None = None) -> np.ndarray:
    """The one SRS frequency grid of the package (bounds node ``/gmss/envelope`` and ``gmss report``), Hz.

    ``f_min * 2**(k / per_octave)`` up to ``f_max`` (``f_max`` appended when it falls between two
    points), without the frequencies at or above :data:`GRID_MAX_FRACTION` x ``sample_rate``.

    Raises
    ------
    ValueError
        ``f_max <= f_min``, ``per_octave < 1``, or no frequency left below the cap.
    """
    f_min, f_max = float(f_min), float(f_max)
    if not (f_min > 0 and f_max > f_min):
        raise ValueError(f"srs grid: need 0 < f_min < f_max, got {f_min} and {f_max} Hz")
    if int(per_octave) < 1:
        raise ValueError(f"srs grid: per_octave must be >= 1, got {per_octave}")
    k = np.arange(int(np.floor(per_octave * np.log2(f_max / f_min) + 1e-9)) + 1)
    f = f_min * 2.0 ** (k / per_octave)
    if f[-1] < f_max * (1 - 1e-9):
        f = np.append(f, f_max)
    if sample_rate is not None:
        f = f[f < GRID_MAX_FRACTION * float(sample_rate)]
        if not f.size:
            raise ValueError(f"srs grid: f_min {f_min} Hz is not below {GRID_MAX_FRACTION} x the sample rate "
                             f"{float(sample_rate):.6g} Hz")
    return f

_STYPES = ("absacce", "pvelo", "reldisp")
_PEAKS = ("abs", "pos", "neg", "all")
_ROLLOFFS = ("fir", "none")

# Pre-emphasis taps g_0, g_1, g_2 of the symmetric 5-tap filter: maximally flat
# sinc^2(nu) * (g0 + 2 g1 cos(2 pi nu) + 2 g2 cos(4 pi nu)) = 1 + O(nu^6).
_G0, _G1, _G2 = 37.0 / 30.0, -23.0 / 180.0, 1.0 / 90.0

_GRID = 8  # intervals of the inter-sample search grid
_NEWTON = 3  # Newton iterations of the inter-sample search
_BOUND_GRID = 64  # points used to bound the inter-sample weights
_MAX_PENDING = 200_000  # queued inter-sample candidates before an intermediate evaluation
_KCHUNK_ELEMS = 1 << 17  # intersample: stored responses per kernel chunk (1 MiB, cache-resident)


class SRSPeaks(NamedTuple):
    """Peaks of the SRS responses, all magnitudes in the units of ``stype``.

    Attributes
    ----------
    abs : numpy.ndarray
        Maximax, ``max |y(t)|``.
    pos : numpy.ndarray
        ``|max y(t)|`` (positive peak; ``pyyeti`` ``peak='pos'``).
    neg : numpy.ndarray
        ``|min y(t)|`` (negative peak; ``pyyeti`` ``peak='neg'``).
    """

    abs: np.ndarray
    pos: np.ndarray
    neg: np.ndarray


# --------------------------------------------------------------------------- checks
def _scalar(value: Any, name: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: must be a real number, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a real number, got {value!r}") from None
    if arr.ndim != 0:
        raise ValueError(f"{name}: must be a scalar, got shape {arr.shape}")
    out = float(arr)
    if not math.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {out}")
    return out


def _check_sr(sr: Any) -> float:
    out = _scalar(sr, "sr")
    if out <= 0.0:
        raise ValueError(f"sr: sample rate must be > 0 Hz, got {out}")
    return out


def _check_q(Q: Any) -> float:
    out = _scalar(Q, "Q")
    if out <= 0.5:
        raise ValueError(f"Q: must be > 0.5 (underdamped oscillators only), got {out}")
    return out


def _check_freq(freq: Any, sr: float) -> np.ndarray:
    try:
        arr = np.asarray(freq, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("freq: must be a 1-D array of frequencies in Hz") from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"freq: must be a non-empty 1-D array of frequencies in Hz, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("freq: contains NaN or Inf")
    if np.any(arr <= 0.0):
        raise ValueError(f"freq: all frequencies must be > 0 Hz, got min {arr.min()}")
    if np.any(arr >= 0.5 * sr):
        raise ValueError(f"freq: all frequencies must be < sr/2 = {0.5 * sr} Hz (Nyquist), got max {arr.max()}")
    return arr


def _check_choice(value: Any, name: str, choices: tuple) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name}: must be one of {choices}, got {value!r}")
    return value


def _check_signal(value: Any, name: str, n_channels: int | None = None) -> tuple[np.ndarray, bool]:
    """Return (signal as a float (n, channels) array, input_was_1d)."""
    if np.iscomplexobj(value):
        raise ValueError(f"{name}: must be real, got a complex array")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: cannot be converted to a float array") from None
    one_d = arr.ndim == 1
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    elif arr.ndim != 2:
        raise ValueError(f"{name}: must have shape (n,) or (n, channels), got {arr.shape}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{name}: needs at least one sample and one channel, got shape {arr.shape}")
    if n_channels is not None and arr.shape[1] != n_channels:
        raise ValueError(f"{name}: expected {n_channels} channel(s) (shape (m, {n_channels})), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: contains NaN or Inf (first at sample {int(bad[0])}, channel {int(bad[1])})")
    return arr, one_d


# ---------------------------------------------------------------------- coefficients
def _phi12(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi1(z) = (e^z - 1)/z and phi2(z) = (e^z - 1 - z)/z^2, accurate for small |z|."""
    phi1 = np.empty_like(z)
    phi2 = np.empty_like(z)
    small = np.abs(z) < 0.5
    zs = z[small]
    # Taylor series: phi_k(z) = sum_j z^j / (j + k)!; 20 terms give < 1e-22 for |z| < 0.5.
    s1 = np.zeros_like(zs)
    s2 = np.zeros_like(zs)
    for j in range(20, -1, -1):
        s1 = s1 * zs + 1.0 / math.factorial(j + 1)
        s2 = s2 * zs + 1.0 / math.factorial(j + 2)
    phi1[small] = s1
    phi2[small] = s2
    zl = z[~small]
    em1 = np.expm1(zl)
    phi1[~small] = em1 / zl
    phi2[~small] = (em1 - zl) / (zl * zl)
    return phi1, phi2


def _modal(sr: float, freq: np.ndarray, Q: float, stype: str):
    """Continuous pole p (rad/s), input gain k and one-step coefficients (mu, beta0, beta1)."""
    h = 1.0 / sr
    w = 2.0 * np.pi * freq
    zeta = 0.5 / Q
    wd = w * math.sqrt(1.0 - zeta * zeta)
    p = -zeta * w + 1j * wd
    if stype == "absacce":
        num = 2.0 * zeta * w * p + w * w  # absacce = -(c zdot + k z) = (c s + k) A(s) / (s^2 + c s + k)
    elif stype == "reldisp":
        num = -np.ones_like(p)
    else:  # pvelo
        num = -w + 0j
    # H(s) = num(s)/((s-p)(s-conj p)) = R/(s-p) + conj(R)/(s-conj p), R = num(p)/(2 i wd);
    # eta' = p eta + 2R a, y = Re(eta) reproduces H(s).
    k = num / (1j * wd)
    z = p * h
    phi1, phi2 = _phi12(z)
    mu = np.exp(z)
    beta1 = k * h * phi2
    beta0 = k * h * (phi1 - phi2)
    return p, k, mu, beta0, beta1


def srs_coefficients(sr: float, freq: Any, Q: float = 10.0, stype: str = "absacce") -> tuple[np.ndarray, np.ndarray]:
    """Ramp-invariant recursion coefficients ``(b, a)`` of each oscillator.

    ``y[n] = b0 x[n] + b1 x[n-1] + b2 x[n-2] - a1 y[n-1] - a2 y[n-2]``, the Smallwood /
    ISO 18431-4 filter, obtained here from the exact complex modal propagation.  Useful
    with :func:`scipy.signal.lfilter` to get response time histories.

    Parameters
    ----------
    sr : float
        Sample rate (Hz), > 0.
    freq : array_like
        Natural frequencies (Hz), 1-D, each in (0, sr/2).
    Q : float, optional
        Amplification factor, > 0.5; damping ratio ``zeta = 1/(2Q)``.
    stype : {"absacce", "pvelo", "reldisp"}, optional
        Response type (see :func:`srs`).

    Returns
    -------
    b : numpy.ndarray
        (n_freq, 3) numerator coefficients.
    a : numpy.ndarray
        (n_freq, 3) denominator coefficients, ``a[:, 0] = 1``.
    """
    sr = _check_sr(sr)
    freq = _check_freq(freq, sr)
    Q = _check_q(Q)
    stype = _check_choice(stype, "stype", _STYPES)
    _, _, mu, beta0, beta1 = _modal(sr, freq, Q, stype)
    # Impulse response h[m] = Re(e[m]) of y = Re(eta), eta[n] = mu eta[n-1] + beta0 x[n-1]
    # + beta1 x[n]; the denominator is (1 - mu z^-1)(1 - conj(mu) z^-1) and b = a * h.
    a1 = -2.0 * mu.real
    a2 = np.abs(mu) ** 2
    e1 = mu * beta1 + beta0
    h0, h1, h2 = beta1.real, e1.real, (mu * e1).real
    b0 = h0
    b1 = h1 + a1 * h0
    b2 = h2 + a1 * h1 + a2 * h0
    b = np.stack([b0, b1, b2], axis=1)
    a = np.stack([np.ones_like(a1), a1, a2], axis=1)
    return b, a


class _Bank:
    """Per-frequency constants of the recursion and of the inter-sample search."""

    def __init__(self, sr: float, freq: np.ndarray, Q: float, stype: str):
        self.n_freq = freq.size
        self.h = 1.0 / sr
        p, k, mu, beta0, beta1 = _modal(sr, freq, Q, stype)
        self.p, self.k, self.mu, self.beta0, self.beta1 = p, k, mu, beta0, beta1
        self.z = z = p * self.h
        # inter-sample search grid, u = tau/h in [0, 1]
        self.grid_u = np.linspace(0.0, 1.0, _GRID + 1)
        self.grid_exp = np.exp(z[:, None] * self.grid_u[None, :])
        self.D, self.W = self._bounds()
        # kernel coefficients (Re mu, Im mu, Re beta0, Im beta0, Re beta1, Im beta1), (6, F)
        self.coef = np.ascontiguousarray(np.stack([mu.real, mu.imag, beta0.real, beta0.imag, beta1.real, beta1.imag]))
        self._kbuf: dict[tuple[int, int], np.ndarray] = {}

    def kernel_buffer(self, rows: int, nch: int) -> np.ndarray:
        """Reusable (rows, nch * n_freq) buffer of stored responses for the kernels."""
        got = self._kbuf.get((rows, nch))
        if got is None:
            if len(self._kbuf) > 4:
                self._kbuf.clear()
            got = self._kbuf[(rows, nch)] = np.empty((rows, nch * self.n_freq))
        return got

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """D = sup|w1 + w2 - 1| and W = sup(|w3| + |w4|) over each sample interval."""
        F = self.n_freq
        u = np.linspace(0.0, 1.0, _BOUND_GRID + 1)
        idx = np.repeat(np.arange(F), 4)
        eye = np.tile(np.eye(4), (F, 1))
        vals = _interval_values(self, idx, eye[:, 0], eye[:, 1], eye[:, 2], eye[:, 3], u)
        vals = vals.reshape(F, 4, -1)
        D = np.max(np.abs(vals[:, 0] + vals[:, 1] - 1.0), axis=1)
        W = np.max(np.abs(vals[:, 2]) + np.abs(vals[:, 3]), axis=1)
        # Grid sup -> true sup: the weights are smooth on the scale of the interval.
        return D * 1.05 + 1e-13, W * 1.05 + 1e-13


def _interval_setup(bank: _Bank, f: np.ndarray, y0, y1, a0, a1):
    """Coefficients of y(u) = Re(A0 + A1 u + alpha exp(z u)) on a sample interval, u = tau/h."""
    mu = bank.mu[f]
    z = bank.z[f]
    k = bank.k[f] * bank.h  # gain per unit u: d eta/du = z eta + k h a
    q = (mu.real * y0 + (bank.beta0[f] * a0 + bank.beta1[f] * a1).real - y1) / mu.imag
    eta0 = y0 + 1j * q
    s = a1 - a0  # input slope per unit u
    A1 = -k * s / z
    A0 = (A1 - k * a0) / z
    alpha = eta0 - A0
    return z, A0, A1, alpha


def _interval_values(bank: _Bank, f, y0, y1, a0, a1, u: np.ndarray) -> np.ndarray:
    z, A0, A1, alpha = _interval_setup(bank, f, y0, y1, a0, a1)
    return (A0[:, None] + A1[:, None] * u[None, :] + alpha[:, None] * np.exp(z[:, None] * u[None, :])).real


def _interval_max(bank: _Bank, f: np.ndarray, y0, y1, a0, a1, sign: np.ndarray) -> np.ndarray:
    """Exact max over each interval of sign * y (continuous time, piecewise-linear input)."""
    z, A0, A1, alpha = _interval_setup(bank, f, y0, y1, a0, a1)
    u = bank.grid_u
    ex = bank.grid_exp[f]
    A0c, A1c, alc, zc = A0[:, None], A1[:, None], alpha[:, None], z[:, None]
    sign = sign[:, None]
    best = sign * (A0c + A1c * u[None, :] + alc * ex).real
    out = best.max(axis=1)
    # Safeguarded Newton on y'(u) = 0 from every grid point, each kept within +-1 grid
    # cell (there is at most one interior maximum per interval: w h < pi).
    half = 1.0 / _GRID
    uu = np.broadcast_to(u, best.shape).copy()
    lo = np.maximum(uu - half, 0.0)
    hi = np.minimum(uu + half, 1.0)
    za = zc * alc
    zza = zc * za
    A1r = A1c.real
    for _ in range(_NEWTON):
        ex = np.exp(zc * uu)
        d1 = (za * ex).real + A1r
        d2 = (zza * ex).real
        step = np.divide(d1, d2, out=np.zeros_like(d1), where=sign * d2 < 0.0)
        uu -= step
        np.maximum(uu, lo, out=uu)
        np.minimum(uu, hi, out=uu)
    val = sign * (A0c + A1c * uu + alc * np.exp(zc * uu)).real
    return np.maximum(out, val.max(axis=1))


# --------------------------------------------------------------------------- engine
class _State:
    """Filter state and running peaks of one oscillator bank, per channel."""

    __slots__ = ("rho", "y_prev", "a_prev", "has_prev", "ymax", "ymin", "n", "cand", "n_cand")

    def __init__(self, F: int, nch: int):
        self.rho = np.zeros((F, nch), dtype=complex)  # mu*eta[n-1] + beta0*a[n-1]
        self.y_prev = np.zeros((F, nch))
        self.a_prev = np.zeros(nch)
        self.has_prev = False
        self.ymax = np.full((F, nch), -np.inf)
        self.ymin = np.full((F, nch), np.inf)
        self.n = 0
        self.cand: list = []  # pending inter-sample candidates (kernel output), see _flush
        self.n_cand = 0

    def copy(self) -> "_State":
        new = _State.__new__(_State)
        new.rho = self.rho.copy()
        new.y_prev = self.y_prev.copy()
        new.a_prev = self.a_prev.copy()
        new.has_prev = self.has_prev
        new.ymax = self.ymax.copy()
        new.ymin = self.ymin.copy()
        new.n = self.n
        new.cand = list(self.cand)
        new.n_cand = self.n_cand
        return new


def _advance(bank: _Bank, a: np.ndarray, st: _State, want: str, intersample: bool) -> None:
    """Process filtered input samples a (m, nch) into state st (in place).

    Per-sample recursion in the kernels; with ``intersample`` the candidate intervals of
    each chunk of stored responses (:func:`_srs_kernels.run_intersample`, the rigorous
    bound of the module notes) stay queued in ``st``, evaluated by :func:`_flush` when
    the peaks are read or when the queue exceeds ``_MAX_PENDING``.
    """
    m_total, nch = a.shape
    if not intersample:
        _sk.run_peaks(a, bank.coef, st.rho, st.y_prev, st.ymax, st.ymin)
        _chunk_done(bank, st, a, 0, m_total, want)
        return
    F = bank.n_freq
    chunk = max(1, _KCHUNK_ELEMS // (F * nch))
    Y = bank.kernel_buffer(min(chunk, m_total), nch)
    start = 0
    while start < m_total:
        stop = min(m_total, start + chunk)
        got = _sk.run_intersample(a[start:stop], bank.coef, st.rho, st.y_prev, st.ymax, st.ymin, st.a_prev,
                                  st.has_prev, bank.D, bank.W, want == "abs", Y)
        if got[0].size:
            st.cand.append(got)
            st.n_cand += got[0].size
        _chunk_done(bank, st, a, start, stop, want)
        start = stop


def _chunk_done(bank: _Bank, st: _State, a: np.ndarray, start: int, stop: int, want: str) -> None:
    """Account for input samples ``a[start:stop]`` processed into ``st``; flush a long candidate queue."""
    st.a_prev = a[stop - 1].copy()
    st.has_prev = True
    st.n += stop - start
    if st.n_cand > _MAX_PENDING:
        _flush(bank, st, want)


def _thresholds(ymax: np.ndarray, ymin: np.ndarray, want: str) -> tuple[np.ndarray, np.ndarray]:
    """Levels that sign * y must reach to change the requested peaks (+1, -1 sides)."""
    if want == "abs":
        t = np.maximum(ymax, -ymin)
        return t, t
    return ymax, -ymin


def _flush(bank: _Bank, st: _State, want: str, also: _State | None = None) -> None:
    """Evaluate the queued intervals exactly and raise / lower the running peaks.

    With ``also`` (a provisional copy of ``st`` that went further), the queues of both
    are evaluated in one call: ``st``'s results go to both states, ``also``'s to
    ``also`` only.
    """
    cands = st.cand + (also.cand if also is not None else [])
    n_own = sum(q[0].size for q in st.cand)
    st.cand, st.n_cand = [], 0
    if also is not None:
        also.cand, also.n_cand = [], 0
    if not cands:
        return
    nch = st.ymax.shape[1]
    f, cc, sg, y0, y1, a0, a1, bound = (np.concatenate([q[i] for q in cands]) for i in range(8))
    # drop intervals that can no longer change a peak (the levels have risen since)
    ref = also if also is not None else st
    tp, tn = _thresholds(ref.ymax, ref.ymin, want)
    lev = np.where(sg > 0, tp[f, cc], tn[f, cc])
    if also is not None:  # st's own intervals are judged against st's levels
        tp0, tn0 = _thresholds(st.ymax, st.ymin, want)
        own = slice(0, n_own)
        lev[own] = np.where(sg[own] > 0, tp0[f[own], cc[own]], tn0[f[own], cc[own]])
    keep = np.flatnonzero(bound >= lev - (1e-13 * np.abs(lev) + 1e-300))
    if keep.size == 0:
        return
    n_own = int(np.searchsorted(keep, n_own))
    f, cc, sg, y0, y1, a0, a1 = f[keep], cc[keep], sg[keep], y0[keep], y1[keep], a0[keep], a1[keep]
    vals = _interval_max(bank, f, y0, y1, a0, a1, sg)
    flat = f * nch + cc
    pos = sg > 0
    targets = [(st, slice(0, n_own))]
    if also is not None:
        targets.append((also, slice(0, None)))
    for t, part in targets:
        p, fl, v = pos[part], flat[part], vals[part]
        np.maximum.at(t.ymax.reshape(-1), fl[p], v[p])
        np.minimum.at(t.ymin.reshape(-1), fl[~p], -v[~p])


def _peaks(st: _State, peak: str):
    vmax = st.ymax
    vmin = st.ymin
    if st.n == 0:
        z = np.zeros_like(vmax)
        pos = neg = ab = z
    else:
        pos = np.abs(vmax)
        neg = np.abs(vmin)
        ab = np.maximum(pos, neg)
    if peak == "abs":
        return ab
    if peak == "pos":
        return pos
    if peak == "neg":
        return neg
    return SRSPeaks(ab, pos, neg)


def _prefilter(ext: np.ndarray) -> np.ndarray:
    """5-tap pre-emphasis of ext (n+4, nch) -> (n, nch) at ext[2:-2]."""
    return _sk.prefilter(ext, _G0, _G1, _G2)


# -------------------------------------------------------------------------- public
class SRSStream:
    """Streaming shock response spectrum: feed blocks, read the running peaks.

    The envelope after any sequence of :meth:`update` calls equals :func:`srs` of the
    concatenated blocks (same options) to rounding (<= 1e-12 relative), whatever the
    block sizes.

    Parameters
    ----------
    sr : float
        Sample rate (Hz), > 0.
    freq : array_like
        Natural frequencies (Hz), 1-D, each in (0, sr/2).
    Q : float, optional
        Amplification factor, > 0.5; damping ratio ``zeta = 1/(2Q)``.  Default 10.
    n_channels : int, optional
        Number of input channels (columns of each block).  Default 1.
    stype : {"absacce", "pvelo", "reldisp"}, optional
        Response type, see :func:`srs`.
    rolloff : {"fir", "none"}, optional
        Bias correction, see :func:`srs`.  With ``"fir"`` the last two samples of the
        stream are provisionally completed by reflection (as at the end of a batch
        record) and re-done exactly when the next block arrives.
    intersample : bool, optional
        Exact inter-sample peaks, see :func:`srs`.

    Attributes
    ----------
    n_samples : int
        Samples received so far.

    Notes
    -----
    Every sample is committed on :meth:`update`.  For ``"fir"`` the two reflected
    look-ahead samples are processed provisionally, on a copy of the state, when a peak
    property is read; the exact inter-sample evaluation is also deferred to that read
    (one vectorised call).  The properties return copies.  Not thread-safe (one stream per thread).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal((3000, 2))
    >>> stream = SRSStream(1000.0, [5.0, 50.0, 200.0], Q=10.0, n_channels=2)
    >>> for block in np.array_split(x, 17):
    ...     stream.update(block)
    >>> bool(np.allclose(stream.envelope, srs(x, 1000.0, [5.0, 50.0, 200.0]), rtol=1e-12))
    True
    """

    def __init__(
        self,
        sr: float,
        freq: Any,
        Q: float = 10.0,
        n_channels: int = 1,
        *,
        stype: str = "absacce",
        rolloff: str = "fir",
        intersample: bool = True,
    ) -> None:
        self._sr = _check_sr(sr)
        self._freq = _check_freq(freq, self._sr)
        self._Q = _check_q(Q)
        if isinstance(n_channels, (bool, np.bool_)) or not isinstance(n_channels, (int, np.integer)) or n_channels < 1:
            raise ValueError(f"n_channels: must be an integer >= 1, got {n_channels!r}")
        self._nch = int(n_channels)
        self._stype = _check_choice(stype, "stype", _STYPES)
        self._rolloff = _check_choice(rolloff, "rolloff", _ROLLOFFS)
        if not isinstance(intersample, (bool, np.bool_)):
            raise ValueError(f"intersample: must be True or False, got {intersample!r}")
        self._intersample = bool(intersample)
        self._bank = _Bank(self._sr, self._freq, self._Q, self._stype)
        self._mode = "all"  # track both signed peaks; srs(peak="abs") uses "abs" (fewer candidates)
        self.reset()

    # ------------------------------------------------------------------ properties
    @property
    def freq(self) -> np.ndarray:
        """Natural frequencies (Hz), (n_freq,)."""
        return self._freq.copy()

    @property
    def n_samples(self) -> int:
        """Samples received so far."""
        return self._n

    @property
    def envelope(self) -> np.ndarray:
        """Maximax SRS so far, (n_freq, n_channels), units of ``stype`` (0 before data)."""
        return _peaks(self._current(), "abs").copy()

    @property
    def pos(self) -> np.ndarray:
        """``|max y|`` so far, (n_freq, n_channels)."""
        return _peaks(self._current(), "pos").copy()

    @property
    def neg(self) -> np.ndarray:
        """``|min y|`` so far, (n_freq, n_channels)."""
        return _peaks(self._current(), "neg").copy()

    # --------------------------------------------------------------------- methods
    def reset(self) -> None:
        """Forget all data: oscillators at rest, peaks cleared."""
        F = self._freq.size
        self._state = _State(F, self._nch)
        self._view: _State | None = self._state
        self._raw = np.zeros((5, self._nch))  # last raw samples, zeros before the record
        self._n = 0

    def update(self, block: Any) -> None:
        """Process the next block of base acceleration (m/s^2).

        Parameters
        ----------
        block : array_like
            (m,) (only if ``n_channels == 1``) or (m, n_channels), m >= 1, finite.
        """
        arr, _ = _check_signal(block, "block", self._nch)
        self._push(arr)

    def _push(self, arr: np.ndarray) -> None:
        """Commit the model input of a block (for "fir": all but the last two filtered samples)."""
        m = arr.shape[0]
        N = self._n
        if self._rolloff == "none":
            new = arr
        else:
            # filtered samples lo .. hi-1 are final (their 2-sample look-ahead is known)
            ext = np.concatenate((self._raw[-4:], arr), axis=0)  # raw samples N-4 .. N+m-1
            lo = max(N - 2, 0)
            hi = N + m - 2
            if hi > lo:
                e0 = lo - (N - 4)
                new = _prefilter(ext[e0 - 2 : e0 + (hi - lo) + 2])
            else:
                new = ext[:0]
            self._raw = np.concatenate((self._raw, arr[-5:]), axis=0)[-5:]
        if new.shape[0]:
            _advance(self._bank, new, self._state, self._mode, self._intersample)
        self._n = N + m
        self._view = None  # provisional peaks are computed on demand

    def _current(self) -> _State:
        """State including, for "fir", the reflected end."""
        if self._view is not None:
            return self._view
        tail = None
        if self._rolloff == "fir" and self._n > 0:
            Nn = self._n
            raw = self._raw  # samples Nn-5 .. Nn-1 (zeros before the record)
            last = raw[-1]
            refl = np.stack((2.0 * last - raw[-2], 2.0 * last - raw[-3]))
            ext = np.concatenate((raw, refl), axis=0)  # samples Nn-5 .. Nn+1
            t_lo = max(Nn - 2, 0)
            e0 = t_lo - (Nn - 5)
            tail = _prefilter(ext[e0 - 2 : e0 + (Nn - t_lo) + 2])
        if tail is None:
            _flush(self._bank, self._state, self._mode)
            self._view = self._state
        else:
            view = self._state.copy()
            view.cand, view.n_cand = [], 0
            _advance(self._bank, tail, view, self._mode, self._intersample)
            _flush(self._bank, self._state, self._mode, also=view)
            self._view = view
        return self._view


def warm_up() -> None:
    """Load (or compile) the SRS kernels now, instead of on the first block.

    Runs :class:`SRSStream` (both ``rolloff`` options, with and without
    ``intersample``) on a few samples, so that every kernel is compiled or loaded
    from numba's on-disk cache with the argument types of real calls: later calls do
    not compile again.  Nodes call it at start-up.
    """
    _sk.warm_up()
    x = np.array([[1.0, -1.0], [0.5, 0.25], [-0.5, 1.0]])
    for rolloff in _ROLLOFFS:
        for intersample in (False, True):
            st = SRSStream(100.0, [5.0, 20.0], 10.0, 2, rolloff=rolloff, intersample=intersample)
            st.update(x[:1])
            st.update(x[1:])
            _ = st.envelope


def srs(
    accel: Any,
    sr: float,
    freq: Any,
    Q: float = 10.0,
    *,
    peak: str = "abs",
    stype: str = "absacce",
    rolloff: str = "fir",
    intersample: bool = True,
):
    """Shock response spectrum of base accelerations.

    Parameters
    ----------
    accel : array_like
        Base acceleration (m/s^2), (n,) or (n, channels), n >= 1, finite, sampled at
        ``sr``.  The oscillators start at rest and the input is zero before sample 0
        (ISO 18431-4 zero initial conditions); peaks are taken over
        ``0 <= t <= (n - 1)/sr``.
    sr : float
        Sample rate (Hz), > 0.
    freq : array_like
        Natural frequencies (Hz), 1-D (a scalar is taken as one frequency), each in
        (0, sr/2).
    Q : float, optional
        Amplification factor, > 0.5; damping ratio ``zeta = 1/(2Q)``.  Default 10.
    peak : {"abs", "pos", "neg", "all"}, optional
        ``"abs"`` maximax ``max|y|`` (default); ``"pos"`` ``|max y|``; ``"neg"``
        ``|min y|`` (the ``pyyeti`` conventions); ``"all"`` returns an
        :class:`SRSPeaks` ``(abs, pos, neg)`` computed in one pass.
    stype : {"absacce", "pvelo", "reldisp"}, optional
        Response: absolute acceleration (m/s^2, default), pseudo-velocity
        ``omega * z`` (m/s) or relative displacement ``z`` (m).
    rolloff : {"fir", "none"}, optional
        ``"fir"`` (default) compensates the sinc^2 attenuation of the piecewise-linear
        input model with a 5-tap pre-emphasis (see the module notes); ``"none"`` is the
        plain ramp-invariant (ISO) model.
    intersample : bool, optional
        If True (default) the peak is the exact continuous-time peak between samples
        (for the modelled input); if False, the peak over the samples only (as
        ``pyyeti.srs.srs`` / ``endaq``).

    Returns
    -------
    numpy.ndarray or SRSPeaks
        (n_freq,) for 1-D ``accel``, else (n_freq, channels), in the units of
        ``stype``.

    Raises
    ------
    ValueError
        If ``accel`` has a bad shape or NaN/Inf, ``sr <= 0``, a frequency is not in
        (0, sr/2), ``Q <= 0.5``, or an option is unknown.

    Notes
    -----
    The result at each frequency depends only on that frequency (no whole-record
    resampling).  Residual errors at few points per cycle are tabulated in
    ``bench/RESULTS.md``.  ``rolloff="none", intersample=False``
    reproduces ``pyyeti.srs.srs(accel, sr, freq, Q, rolloff='none')`` to ~1e-9
    relative (``pyyeti``'s direct-form filter loses digits at low ``freq/sr``).

    Examples
    --------
    >>> import numpy as np
    >>> sr = 1000.0
    >>> t = np.arange(0, 5, 1 / sr)
    >>> sh = srs(np.sin(2 * np.pi * 15 * t), sr, [10.0, 15.0, 20.0], Q=20)
    >>> print(f"{sh[1]:.1f}")
    20.0
    """
    sr = _check_sr(sr)
    freq = _check_freq(freq, sr)
    Q = _check_q(Q)
    peak = _check_choice(peak, "peak", _PEAKS)
    arr, one_d = _check_signal(accel, "accel")
    stream = SRSStream(sr, freq, Q, arr.shape[1], stype=stype, rolloff=rolloff, intersample=intersample)
    stream._mode = "abs" if peak == "abs" else "all"
    stream._push(arr)
    out = _peaks(stream._current(), peak)
    if one_d:
        if isinstance(out, SRSPeaks):
            return SRSPeaks(*(v[:, 0].copy() for v in out))
        return out[:, 0].copy()
    return out
