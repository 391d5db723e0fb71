"""Hot loops of the SRS (:mod:`gmss_ros.dynamics.srs`), compiled with numba.

The kernels run the exact per-sample recursion of the complex modal form of each
oscillator (see the :mod:`gmss_ros.dynamics.srs` notes),

.. math:: \\eta_n = \\rho_n + \\beta_1 a_n, \\quad y_n = \\mathrm{Re}\\,\\eta_n, \\quad
          \\rho_{n+1} = \\mu\\,\\eta_n + \\beta_0 a_n,

in real arithmetic, time outer and the (channel x frequency) oscillators inner, so that
the inner loop over frequencies vectorises.  No ``fastmath``: every sample goes through
the same floating-point operations whatever the split into calls (and into the
two-sample passes), so a stream gives the same numbers as the batch.

* :func:`run_peaks` -- responses and running signed peaks (``intersample=False``);
* :func:`run_intersample` -- the same over one chunk, storing its responses, then the
  sample intervals whose exact inter-sample extreme may change a peak (the rigorous
  bound of the :mod:`~gmss_ros.dynamics.srs` notes), for the exact evaluation by the
  numpy code of that module;
* :func:`prefilter` -- the 5-tap pre-emphasis of ``rolloff="fir"``.

State layout: ``rho`` (F, nch) complex carry (``mu eta[n-1] + beta0 a[n-1]``), ``y_prev``,
``ymax``, ``ymin`` (F, nch) float, all C-contiguous and updated in place; the
coefficients ``coef`` (6, F) hold ``Re mu, Im mu, Re beta0, Im beta0, Re beta1,
Im beta1``.
"""
from __future__ import annotations

import numba
import numpy as np

__all__ = ["prefilter", "run_intersample", "run_peaks", "warm_up"]

_njit = numba.njit


@_njit(cache=True, nogil=True)
def _unpack(rho, ymax, ymin, rr, ri, mx, mn):
    """(F, nch) state -> oscillator-major work arrays (nch * F,), index c * F + f."""
    F, nch = rho.shape
    for f in range(F):
        for c in range(nch):
            j = c * F + f
            v = rho[f, c]
            rr[j] = v.real
            ri[j] = v.imag
            mx[j] = ymax[f, c]
            mn[j] = ymin[f, c]


@_njit(cache=True, nogil=True)
def _pack(rr, ri, mx, mn, yl, rho, y_prev, ymax, ymin):
    """Inverse of ``_unpack`` (plus the last responses into ``y_prev``)."""
    F, nch = rho.shape
    for f in range(F):
        for c in range(nch):
            j = c * F + f
            rho[f, c] = complex(rr[j], ri[j])
            y_prev[f, c] = yl[j]
            ymax[f, c] = mx[j]
            ymin[f, c] = mn[j]


@_njit(cache=True, nogil=True)
def _run_peaks(x, coef, rho, y_prev, ymax, ymin):
    m, nch = x.shape
    F = coef.shape[1]
    n = nch * F
    rr = np.empty(n)
    ri = np.empty(n)
    mx = np.empty(n)
    mn = np.empty(n)
    yl = np.empty(n)
    _unpack(rho, ymax, ymin, rr, ri, mx, mn)
    pr = coef[0]
    pi = coef[1]
    gr = coef[2]
    gi = coef[3]
    hr = coef[4]
    hi = coef[5]
    t = 0
    while t + 2 < m:  # two samples per pass over the state (half the memory traffic)
        for c in range(nch):
            a0 = x[t, c]
            a1 = x[t + 1, c]
            o = c * F
            for f in range(F):
                j = o + f
                e0r = rr[j] + hr[f] * a0
                e0i = ri[j] + hi[f] * a0
                sr = (pr[f] * e0r - pi[f] * e0i) + gr[f] * a0
                si = (pr[f] * e0i + pi[f] * e0r) + gi[f] * a0
                e1r = sr + hr[f] * a1
                e1i = si + hi[f] * a1
                rr[j] = (pr[f] * e1r - pi[f] * e1i) + gr[f] * a1
                ri[j] = (pr[f] * e1i + pi[f] * e1r) + gi[f] * a1
                mx[j] = max(mx[j], max(e0r, e1r))
                mn[j] = min(mn[j], min(e0r, e1r))
        t += 2
    while t < m:  # the last one or two samples (the last one is always done here)
        for c in range(nch):
            a = x[t, c]
            o = c * F
            for f in range(F):
                j = o + f
                er = rr[j] + hr[f] * a
                ei = ri[j] + hi[f] * a
                rr[j] = (pr[f] * er - pi[f] * ei) + gr[f] * a
                ri[j] = (pr[f] * ei + pi[f] * er) + gi[f] * a
                mx[j] = max(mx[j], er)
                mn[j] = min(mn[j], er)
                yl[j] = er
        t += 1
    _pack(rr, ri, mx, mn, yl, rho, y_prev, ymax, ymin)


@_njit(cache=True, nogil=True)
def _run_store(x, coef, rho, y_prev, ymax, ymin, cmax, cmin, Y):
    m, nch = x.shape
    F = coef.shape[1]
    n = nch * F
    rr = np.empty(n)
    ri = np.empty(n)
    mx = np.empty(n)
    mn = np.empty(n)
    _unpack(rho, ymax, ymin, rr, ri, mx, mn)
    mx[:] = -np.inf  # chunk-local extremes; merged into ymax / ymin at the end
    mn[:] = np.inf
    pr = coef[0]
    pi = coef[1]
    gr = coef[2]
    gi = coef[3]
    hr = coef[4]
    hi = coef[5]
    t = 0
    while t + 1 < m:
        for c in range(nch):
            a0 = x[t, c]
            a1 = x[t + 1, c]
            o = c * F
            for f in range(F):
                j = o + f
                e0r = rr[j] + hr[f] * a0
                e0i = ri[j] + hi[f] * a0
                sr = (pr[f] * e0r - pi[f] * e0i) + gr[f] * a0
                si = (pr[f] * e0i + pi[f] * e0r) + gi[f] * a0
                e1r = sr + hr[f] * a1
                e1i = si + hi[f] * a1
                rr[j] = (pr[f] * e1r - pi[f] * e1i) + gr[f] * a1
                ri[j] = (pr[f] * e1i + pi[f] * e1r) + gi[f] * a1
                Y[t, j] = e0r
                Y[t + 1, j] = e1r
                mx[j] = max(mx[j], max(e0r, e1r))
                mn[j] = min(mn[j], min(e0r, e1r))
        t += 2
    if t < m:
        for c in range(nch):
            a = x[t, c]
            o = c * F
            for f in range(F):
                j = o + f
                er = rr[j] + hr[f] * a
                ei = ri[j] + hi[f] * a
                rr[j] = (pr[f] * er - pi[f] * ei) + gr[f] * a
                ri[j] = (pr[f] * ei + pi[f] * er) + gi[f] * a
                Y[t, j] = er
                mx[j] = max(mx[j], er)
                mn[j] = min(mn[j], er)
    for f in range(F):
        for c in range(nch):
            j = c * F + f
            rho[f, c] = complex(rr[j], ri[j])
            y_prev[f, c] = Y[m - 1, j]
            cmax[f, c] = mx[j]
            cmin[f, c] = mn[j]
            ymax[f, c] = max(ymax[f, c], mx[j])
            ymin[f, c] = min(ymin[f, c], mn[j])


@_njit(cache=True, nogil=True)
def _screen(Y, x, yp, a_prev, has_prev, D, W, hi, lo, tp, tn):
    """Candidate intervals of the stored chunk ``Y`` (m, nch * F), see :func:`run_intersample`.

    ``yp`` (nch * F,) is the response at the sample before the chunk; ``hi``, ``lo`` the
    screening levels of the end samples, ``tp``, ``tn`` the levels of the bound.
    """
    m, n = Y.shape
    nch = x.shape[1]
    F = n // nch
    base = 1 if has_prev else 0
    n_ext = m + base  # extended rows: the sample before the chunk (if any), then the chunk
    # pass 1 (vectorised): end samples beyond the screening levels, per (row, channel)
    hits = np.zeros((n_ext, nch), dtype=np.int64)
    n_hits = 0
    for e in range(n_ext):
        yr = yp if e < base else Y[e - base]
        for c in range(nch):
            o = c * F
            k = 0
            for f in range(F):
                v = yr[o + f]
                k += (v >= hi[o + f]) | (v <= lo[o + f])
            hits[e, c] = k
            n_hits += k
    cap = 4 * n_hits  # two intervals per end sample, two signs per interval
    of = np.empty(cap, dtype=np.int64)
    oc = np.empty(cap, dtype=np.int64)
    osg = np.empty(cap)
    oy0 = np.empty(cap)
    oy1 = np.empty(cap)
    oa0 = np.empty(cap)
    oa1 = np.empty(cap)
    ob = np.empty(cap)
    done = np.full(n, -1, dtype=np.int64)  # last interval queued, per oscillator
    cnt = 0
    # pass 2: the intervals q-1 -> q on both sides of each such sample, tested with the bound
    for e in range(n_ext):
        for c in range(nch):
            if hits[e, c] == 0:
                continue
            o = c * F
            for f in range(F):
                j = o + f
                v = yp[j] if e < base else Y[e - base, j]
                if not ((v >= hi[j]) | (v <= lo[j])):
                    continue
                for q in (e, e + 1):
                    if q < 1 or q >= n_ext or done[j] >= q:
                        continue
                    done[j] = q
                    y0 = yp[j] if q - 1 < base else Y[q - 1 - base, j]
                    y1 = Y[q - base, j]
                    a0 = a_prev[c] if q - 1 < base else x[q - 1 - base, c]
                    a1 = x[q - base, c]
                    aw = W[f] * max(abs(a0), abs(a1))
                    for s in range(2):
                        if s == 0:
                            sg = 1.0
                            mp = max(y0, y1)
                            lev = tp[j]
                        else:
                            sg = -1.0
                            mp = -min(y0, y1)
                            lev = tn[j]
                        bound = mp + D[f] * abs(mp) + aw
                        if bound >= lev:
                            of[cnt] = f
                            oc[cnt] = c
                            osg[cnt] = sg
                            oy0[cnt] = y0
                            oy1[cnt] = y1
                            oa0[cnt] = a0
                            oa1[cnt] = a1
                            ob[cnt] = bound
                            cnt += 1
    return of[:cnt], oc[:cnt], osg[:cnt], oy0[:cnt], oy1[:cnt], oa0[:cnt], oa1[:cnt], ob[:cnt]


@_njit(cache=True, nogil=True)
def _run_intersample(x, coef, rho, y_prev, ymax, ymin, a_prev, has_prev, D, W, want_abs, Y):
    m, nch = x.shape
    F = coef.shape[1]
    n = nch * F
    yp = np.empty(n)
    for c in range(nch):
        for f in range(F):
            yp[c * F + f] = y_prev[f, c]
    cmax = np.empty((F, nch))
    cmin = np.empty((F, nch))
    _run_store(x, coef, rho, y_prev, ymax, ymin, cmax, cmin, Y)
    # levels: the bound must reach the peaks so far,
    # less a relative 1e-13; an end sample must then be within the slack of that level
    amax = np.zeros(nch)
    for t in range(m):
        for c in range(nch):
            amax[c] = max(amax[c], abs(x[t, c]))
    hi = np.empty(n)
    lo = np.empty(n)
    tp = np.empty(n)
    tn = np.empty(n)
    for c in range(nch):
        ac = max(amax[c], abs(a_prev[c])) if has_prev else amax[c]
        for f in range(F):
            j = c * F + f
            cmx = max(cmax[f, c], yp[j]) if has_prev else cmax[f, c]
            cmn = min(cmin[f, c], yp[j]) if has_prev else cmin[f, c]
            slack = D[f] * max(abs(cmx), abs(cmn)) + W[f] * ac
            lp = ymax[f, c]
            ln = -ymin[f, c]
            if want_abs:
                lp = max(lp, ln)
                ln = lp
            lp = lp - (1e-13 * abs(lp) + 1e-300)
            ln = ln - (1e-13 * abs(ln) + 1e-300)
            tp[j] = lp
            tn[j] = ln
            hi[j] = lp - slack
            lo[j] = slack - ln
    return _screen(Y[:m], x, yp, a_prev, has_prev, D, W, hi, lo, tp, tn)


@_njit(cache=True, nogil=True)
def _prefilter(ext, g0, g1, g2, out):
    m, nch = out.shape
    for t in range(m):
        for c in range(nch):
            out[t, c] = (g0 * ext[t + 2, c] + g1 * (ext[t + 1, c] + ext[t + 3, c])) + g2 * (ext[t, c] + ext[t + 4, c])


# ------------------------------------------------------------------------ wrappers
def _c(a: np.ndarray) -> np.ndarray:
    """C-contiguous, writeable (one compiled signature whatever the caller passes)."""
    if not (a.flags.c_contiguous and a.flags.writeable):
        a = np.array(a, order="C")
    return a


def run_peaks(x: np.ndarray, coef: np.ndarray, rho: np.ndarray, y_prev: np.ndarray, ymax: np.ndarray,
              ymin: np.ndarray) -> None:
    """Advance the oscillators over the samples ``x`` and update the running peaks.

    Parameters
    ----------
    x : numpy.ndarray
        (m, nch) float64 model-input samples (m/s^2), m >= 1.
    coef : numpy.ndarray
        (6, F) float64 one-step coefficients (see the module notes).
    rho, y_prev, ymax, ymin : numpy.ndarray
        (F, nch) state, C-contiguous, updated in place: carry (complex128), last
        response, running max and min of the response (units of ``stype``).
    """
    _run_peaks(_c(x), coef, rho, y_prev, ymax, ymin)


def run_intersample(x: np.ndarray, coef: np.ndarray, rho: np.ndarray, y_prev: np.ndarray, ymax: np.ndarray,
                    ymin: np.ndarray, a_prev: np.ndarray, has_prev: bool, D: np.ndarray, W: np.ndarray,
                    want_abs: bool, Y: np.ndarray):
    """:func:`run_peaks` over one chunk, then the sample intervals whose exact
    inter-sample extreme may change a peak.

    An interval n-1 -> n is returned for ``sign`` (+1 for the max, -1 for the min)
    when ``mp + D|mp| + W max(|a[n-1]|, |a[n]|) >= lev`` with ``mp = max(sign y[n-1],
    sign y[n])`` and ``lev`` the peak of ``sign y`` so far including the chunk (both
    signs' peak with ``want_abs``), less ``1e-13 |lev|`` -- the rigorous bound of the
    :mod:`gmss_ros.dynamics.srs` notes.  Only intervals
    next to a sample that can satisfy it are tested.  The interval from the sample
    before the chunk (``y_prev``, ``a_prev``) is included when ``has_prev``.

    Parameters
    ----------
    x, coef, rho, y_prev, ymax, ymin
        As :func:`run_peaks` (``y_prev`` is read first: the response at the sample
        before the chunk).
    a_prev : numpy.ndarray
        (nch,) float64 input sample before the chunk (m/s^2).
    has_prev : bool
        Whether there is a sample before the chunk.
    D, W : numpy.ndarray
        (F,) float64 interval-bound constants (``_Bank.D``, ``_Bank.W``).
    want_abs : bool
        Only the maximax is wanted (one level for both signs).
    Y : numpy.ndarray
        (>= m, nch * F) float64 C-contiguous work buffer (the chunk's responses).

    Returns
    -------
    tuple of numpy.ndarray
        ``(f, c, sign, y0, y1, a0, a1, bound)``, one entry per (interval, sign).
    """
    return _run_intersample(_c(x), coef, rho, y_prev, ymax, ymin, a_prev, bool(has_prev), D, W, bool(want_abs), Y)


def prefilter(ext: np.ndarray, g0: float, g1: float, g2: float) -> np.ndarray:
    """Symmetric 5-tap FIR ``g2, g1, g0, g1, g2`` of ``ext`` (n + 4, nch) -> (n, nch).

    ``g0 x[n] + g1 (x[n-1] + x[n+1]) + g2 (x[n-2] + x[n+2])``, in that order.
    """
    out = np.empty((ext.shape[0] - 4, ext.shape[1]))
    _prefilter(_c(ext), float(g0), float(g1), float(g2), out)
    return out


def warm_up() -> None:
    """Load (or compile) the SRS kernels now, on tiny inputs, with the argument types of real calls.

    Called by :func:`gmss_ros.dynamics.srs.warm_up` (which also runs the streaming code
    paths; that is the one to call at start-up) so that the first streamed block is not
    delayed by JIT compilation or cache loading.
    """
    F, nch = 2, 1
    coef = np.zeros((6, F))
    rho = np.zeros((F, nch), dtype=np.complex128)
    z = [np.zeros((F, nch)) for _ in range(5)]
    x = np.zeros((3, nch))
    run_peaks(x, coef, rho, z[0], z[1], z[2])
    Y = np.empty((3, F * nch))
    for has_prev in (False, True):
        run_intersample(x, coef, rho, z[0], z[1], z[2], np.zeros(nch), has_prev, np.zeros(F), np.zeros(F), True, Y)
    prefilter(np.zeros((5, nch)), 1.0, 0.0, 0.0)
