"""Hot loops of the exact integrator, the base-drive peaks and the bounds, compiled with numba.

``scan_store`` runs the per-mode recursion ξ_{k+1} = a ξ_k + c0 w_k + c1 w_{k+1}
(w = G u, see :mod:`gmss_ros.dynamics.integrate`) and stores the real and imaginary
parts of ξ side by side; ``sdof_track`` and ``sdof_grid`` the same recursion for
base-driven oscillators (:mod:`gmss_ros.dynamics.basedrive`), ``absmax_product`` the
running peak of a linear map of a history (:mod:`gmss_ros.dynamics.bounds`).  The
kernels release the GIL (``nogil``): the bounds node runs its force-side numerics in a
worker thread.  ``test/test_kernels.py`` checks them against plain Python recursions.
"""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _scan_store_numba(ar, ai, c0r, c0i, c1r, c1i, Wr, xr0, xi0, X, total):
    # real arithmetic, modes contiguous in the inner loop (vectorised); time outer
    c = X.shape[0]
    m = ar.shape[0]
    xr = xr0.copy()
    xi = xi0.copy()
    tr = np.zeros(m)
    ti = np.zeros(m)
    for k in range(c):
        for j in range(m):
            x_r = xr[j]
            x_i = xi[j]
            tr[j] += x_r
            ti[j] += x_i
            w0r = Wr[k, j]
            w0i = Wr[k, m + j]
            w1r = Wr[k + 1, j]
            w1i = Wr[k + 1, m + j]
            nr = ar[j] * x_r - ai[j] * x_i + (c0r[j] * w0r - c0i[j] * w0i) + (c1r[j] * w1r - c1i[j] * w1i)
            ni = ar[j] * x_i + ai[j] * x_r + (c0r[j] * w0i + c0i[j] * w0r) + (c1r[j] * w1i + c1i[j] * w1r)
            xr[j] = nr
            xi[j] = ni
            X[k, j] = nr
            X[k, m + j] = ni
    for j in range(m):
        total[j] = tr[j] + 1j * ti[j]


def scan_store(a: np.ndarray, c0: np.ndarray, c1: np.ndarray, Wr: np.ndarray, xi0: np.ndarray,
               X: np.ndarray) -> np.ndarray:
    """Fill ``X`` (c, 2m) with [Re ξ_1..c | Im ξ_1..c]; return Σ_{k=0}^{c-1} ξ_k.

    ``Wr`` (c + 1, 2m) holds [Re w | Im w] for the previous sample and the c new ones.
    """
    xi0 = np.asarray(xi0, dtype=np.complex128)
    total = np.empty(a.shape[0], dtype=np.complex128)
    _scan_store_numba(a.real.copy(), a.imag.copy(), c0.real.copy(), c0.imag.copy(), c1.real.copy(),
                      c1.imag.copy(), np.ascontiguousarray(Wr), xi0.real.copy(), xi0.imag.copy(), X, total)
    return total


@numba.njit(cache=True, nogil=True)
def _scan_project_numba(ar, ai, c0r, c0i, c1r, c1i, U, Gt, xr0, xi0, X, total):
    # as _scan_store_numba, with the input projection w_k = U[k] @ Gt (J inputs) done per sample in the loop:
    # no (c + 1, 2m) projection array (J << L: the physical forcing channels)
    c = X.shape[0]
    m = ar.shape[0]
    J = U.shape[1]
    m2 = 2 * m
    xr = xr0.copy()
    xi = xi0.copy()
    tr = np.zeros(m)
    ti = np.zeros(m)
    w0 = np.zeros(m2)
    w1 = np.empty(m2)
    for jj in range(J):
        u = U[0, jj]
        for p in range(m2):
            w0[p] += u * Gt[jj, p]
    for k in range(c):
        for p in range(m2):
            w1[p] = 0.0
        for jj in range(J):
            u = U[k + 1, jj]
            for p in range(m2):
                w1[p] += u * Gt[jj, p]
        for j in range(m):
            x_r = xr[j]
            x_i = xi[j]
            tr[j] += x_r
            ti[j] += x_i
            w0r = w0[j]
            w0i = w0[m + j]
            w1r = w1[j]
            w1i = w1[m + j]
            nr = ar[j] * x_r - ai[j] * x_i + (c0r[j] * w0r - c0i[j] * w0i) + (c1r[j] * w1r - c1i[j] * w1i)
            ni = ar[j] * x_i + ai[j] * x_r + (c0r[j] * w0i + c0i[j] * w0r) + (c1r[j] * w1i + c1i[j] * w1r)
            xr[j] = nr
            xi[j] = ni
            X[k, j] = nr
            X[k, m + j] = ni
        for p in range(m2):
            w0[p] = w1[p]
    for j in range(m):
        total[j] = tr[j] + 1j * ti[j]


def scan_project(a: np.ndarray, c0: np.ndarray, c1: np.ndarray, U: np.ndarray, Gt: np.ndarray, xi0: np.ndarray,
                 X: np.ndarray) -> np.ndarray:
    """:func:`scan_store` with the projection ``Wr = U @ Gt`` done inside the loop, one sample at a time.

    ``U`` (c + 1, J) the previous input sample and the c new ones, ``Gt`` (J, 2m); fills ``X`` (c, 2m) and
    returns Σ_{k=0}^{c-1} ξ_k.  For few inputs (J physical force channels) this avoids the (c + 1, 2m)
    projection array and its memory traffic.
    """
    xi0 = np.asarray(xi0, dtype=np.complex128)
    total = np.empty(a.shape[0], dtype=np.complex128)
    _scan_project_numba(a.real.copy(), a.imag.copy(), c0.real.copy(), c0.imag.copy(), c1.real.copy(),
                        c1.imag.copy(), np.ascontiguousarray(U), np.ascontiguousarray(Gt), xi0.real.copy(),
                        xi0.imag.copy(), X, total)
    return total


@numba.njit(cache=True, nogil=True)
def _rank_split_numba(u, proj, phi, v):
    # v[k] = u[k] @ proj; returns (max_k,l |u[k, l] - (v[k] @ phi)[l]|, max |u|) without temporaries
    n, L = u.shape
    J = proj.shape[1]
    res = 0.0
    big = 0.0
    for k in range(n):
        for j in range(J):
            v[k, j] = 0.0
        for ll in range(L):  # J independent sums (a single sum over ll would be one serial dependency chain)
            x = u[k, ll]
            for j in range(J):
                v[k, j] += x * proj[ll, j]
        for ll in range(L):
            acc = u[k, ll]
            big = max(big, abs(acc))
            for j in range(J):
                acc -= v[k, j] * phi[j, ll]
            res = max(res, abs(acc))
    return res, big


def rank_split(u: np.ndarray, proj: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, float, float]:
    """``v = u @ proj`` (n, J) and the residual of ``u ≈ v @ phi``: ``(v, max|u - v phi|, max|u|)``.

    One pass over ``u`` (n, L) with no (n, L) temporaries: the test whether a block of modal forces is
    ``F_J Φ_Jℓ`` (``proj = Φ_Jℓ⁺``, ``phi = Φ_Jℓ``), see :class:`gmss_ros.dynamics.recovery.StreamingIntegrator`.
    """
    v = np.empty((u.shape[0], proj.shape[1]))
    res, big = _rank_split_numba(np.ascontiguousarray(u), np.ascontiguousarray(proj), np.ascontiguousarray(phi), v)
    return v, res, big


@numba.njit(cache=True, nogil=True)
def _sdof_track_numba(coef, cols, u, prev, xr, xi, dmax, amax, aamax):
    # real arithmetic, oscillators in the inner loop; coef (8, m): a_r, a_i, c0_r, c0_i, c1_r, c1_i, k_r, k_i
    # (x' = a x + c0 u_prev + c1 u, complex; z = 2 Re x, z̈ + ü = k_r Re x + k_i Im x); u (n, C_in) rows,
    # oscillator j driven by column cols[j]
    n = u.shape[0]
    m = xr.shape[0]
    ar, ai, c0r, c0i, c1r, c1i, kr, ki = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6], coef[7]
    ub = np.empty(m)
    for k in range(n):
        for j in range(m):  # gather this sample's inputs first: the update loop below then vectorises
            ub[j] = u[k, cols[j]]
        for j in range(m):
            u0 = prev[j]
            u1 = ub[j]
            x_r = xr[j]
            x_i = xi[j]
            nr = ar[j] * x_r - ai[j] * x_i + c0r[j] * u0 + c1r[j] * u1
            ni = ar[j] * x_i + ai[j] * x_r + c0i[j] * u0 + c1i[j] * u1
            xr[j] = nr
            xi[j] = ni
            prev[j] = u1
            dmax[j] = max(dmax[j], abs(2.0 * nr))
            a_abs = kr[j] * nr + ki[j] * ni
            amax[j] = max(amax[j], abs(a_abs - u1))
            aamax[j] = max(aamax[j], abs(a_abs))


def sdof_track_coefficients(a, c0, c1, lam_r, lam_i, w, z) -> np.ndarray:
    """(8, m) real coefficients of :func:`sdof_track` from the complex recursion and the oscillator data."""
    k_r = -4.0 * z * w * lam_r - 2.0 * w * w
    k_i = 4.0 * z * w * lam_i
    return np.ascontiguousarray(np.vstack([a.real, a.imag, c0.real, c0.imag, c1.real, c1.imag, k_r, k_i]))


def sdof_track(coef, cols, u, prev, xr, xi, dmax, amax, aamax) -> None:
    """Advance base-driven oscillators over the samples ``u`` (n, C_in), updating state and maxima in place.

    ``coef`` from :func:`sdof_track_coefficients`, ``cols`` (m,) each oscillator's input
    column, ``prev`` (m,) its input at the previous sample, ``xr, xi`` (m,) the real and
    imaginary parts of the complex state; ``dmax, amax, aamax`` the running max |z|, |z̈|,
    |z̈ + ü|.
    """
    _sdof_track_numba(coef, cols, np.ascontiguousarray(u), prev, xr, xi, dmax, amax, aamax)


#: Samples per time tile of the grid kernel: one tile of the gathered input stays in L2 while every group passes
#: over it.
GRID_TILE = 64
#: Columns of a grid's sub-grid are padded to a multiple of this (zero-input oscillators stay at rest): one
#: AVX-512 vector of float64, so the vectorised column loop has no scalar remainder.
GRID_PAD = 8
#: fastmath flags of the base-drive kernels: FMA contraction only (no reassociation, no finite-math
#: assumptions).  The evaluation order is written out in the source (see :func:`sdof_grid`).
CONTRACT = {"contract"}


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT)
def sdof_grid_numba(coef, U, prev, cols, xr, xi, dmax, amax, buf):
    # coef (G, 8): a_r, a_i, c0_r, c0_i, c1_r, c1_i, k_r, k_i; U (n, C) the new input samples, prev (C,) the input
    # at the previous sample; sub-grid column j is input column cols[j] (j < nc), columns nc..W of the state are
    # padding (zero input, they stay at rest).  buf (tile + 1, W): the gathered tile, row 0 the previous sample;
    # its padding columns must be 0.  Time tiles outer (the tile is gathered once and stays in cache for all
    # groups), groups, then the columns (contiguous, independent: vectorised), each column advanced 4 samples
    # per pass with its state in registers.
    n = U.shape[0]
    G, W = xr.shape
    nc = cols.shape[0]
    tile = buf.shape[0] - 1
    for j in range(nc):
        buf[0, j] = prev[cols[j]]
    for t0 in range(0, n, tile):
        m = min(n - t0, tile)
        if t0 > 0:
            for j in range(nc):
                buf[0, j] = buf[tile, j]
        for r in range(m):
            for j in range(nc):
                buf[r + 1, j] = U[t0 + r, cols[j]]
        for g in range(G):
            a_r, a_i = coef[g, 0], coef[g, 1]
            c0r, c0i, c1r, c1i = coef[g, 2], coef[g, 3], coef[g, 4], coef[g, 5]
            k_r, k_i = coef[g, 6], coef[g, 7]
            sr = xr[g]
            si = xi[g]
            dm = dmax[g]
            am = amax[g]
            k = 0
            while k + 4 <= m:
                for j in range(W):
                    x_r = sr[j]
                    x_i = si[j]
                    d = dm[j]
                    e = am[j]
                    u0 = buf[k, j]
                    u1 = buf[k + 1, j]
                    p_r = c0r * u0 + c1r * u1
                    p_i = c0i * u0 + c1i * u1
                    nr = a_r * x_r + (p_r - a_i * x_i)
                    ni = a_r * x_i + (p_i + a_i * x_r)
                    d = max(d, abs(nr))
                    e = max(e, abs(k_r * nr + (k_i * ni - u1)))
                    u0 = u1
                    u1 = buf[k + 2, j]
                    p_r = c0r * u0 + c1r * u1
                    p_i = c0i * u0 + c1i * u1
                    x_r = a_r * nr + (p_r - a_i * ni)
                    x_i = a_r * ni + (p_i + a_i * nr)
                    d = max(d, abs(x_r))
                    e = max(e, abs(k_r * x_r + (k_i * x_i - u1)))
                    u0 = u1
                    u1 = buf[k + 3, j]
                    p_r = c0r * u0 + c1r * u1
                    p_i = c0i * u0 + c1i * u1
                    nr = a_r * x_r + (p_r - a_i * x_i)
                    ni = a_r * x_i + (p_i + a_i * x_r)
                    d = max(d, abs(nr))
                    e = max(e, abs(k_r * nr + (k_i * ni - u1)))
                    u0 = u1
                    u1 = buf[k + 4, j]
                    p_r = c0r * u0 + c1r * u1
                    p_i = c0i * u0 + c1i * u1
                    x_r = a_r * nr + (p_r - a_i * ni)
                    x_i = a_r * ni + (p_i + a_i * nr)
                    d = max(d, abs(x_r))
                    e = max(e, abs(k_r * x_r + (k_i * x_i - u1)))
                    sr[j] = x_r
                    si[j] = x_i
                    dm[j] = d
                    am[j] = e
                k += 4
            while k < m:
                for j in range(W):
                    u0 = buf[k, j]
                    u1 = buf[k + 1, j]
                    x_r = sr[j]
                    x_i = si[j]
                    p_r = c0r * u0 + c1r * u1
                    p_i = c0i * u0 + c1i * u1
                    nr = a_r * x_r + (p_r - a_i * x_i)
                    ni = a_r * x_i + (p_i + a_i * x_r)
                    sr[j] = nr
                    si[j] = ni
                    dm[j] = max(dm[j], abs(nr))
                    am[j] = max(am[j], abs(k_r * nr + (k_i * ni - u1)))
                k += 1


def sdof_grid(coef, U, prev, cols, xr, xi, dmax, amax, buf=None) -> None:
    """Advance a grid of base-driven oscillators (group g, sub-grid column j) over the samples ``U``, in place.

    ``coef`` (G, 8) holds per group the recursion ``x' = a x + c0 u_prev + c1 u`` (complex
    a, c0, c1 as real/imag pairs) and the relative-acceleration map ``z̈ = k_r Re x + k_i Im x - u``;
    ``U`` (n, C) the new input samples, ``prev`` (C,) the input at the previous sample; column j of the
    sub-grid is driven by input column ``cols[j]``; ``xr, xi`` (G, W) the complex state, ``dmax`` (G, W)
    running max |Re x| (the displacement is 2 Re x), ``amax`` running max |z̈|; W >= len(cols), the columns
    beyond ``len(cols)`` are padding (zero input).  ``buf`` (tile + 1, W), zeros, is the kernel's scratch
    (default a fresh one of :data:`GRID_TILE` samples).

    Evaluation order (the kernel is compiled with FMA contraction only, no reassociation): per sample

        p = c0 u_prev + c1 u                       (state-independent: off the dependency chain)
        Re x' = a_r Re x + (p_r - a_i Im x),  Im x' = a_r Im x + (p_i + a_i Re x)
        z̈' = k_r Re x' + (k_i Im x' - u)

    so the serial chain from one sample's state to the next is two fused multiply-adds (instead of a multiply
    and three dependent adds in strict left-to-right order), and an FMA machine does 10 multiply-class
    operations per oscillator-sample (the ceiling of ``bench/bench_kernel.py``).

    Why the maxima stay within 1e-12 relative of the strict order of the former kernel
    (``a_r Re x - a_i Im x + c0_r u_prev + c1_r u`` left to right, no FMA): the two orders are two roundings
    of the same 4-term sum and differ by at most ~4 ε (|a||x| + |c0 u_prev| + |c1 u|) per sample.  A
    difference introduced at one sample is carried by the same recursion, i.e. multiplied by the complex
    scalar a per sample, |a| = e^{-ζωh} < 1 (a rotation and a decay: never amplified, unlike a non-normal
    real state-space form).  The per-sample differences are independent round-offs of either sign, so they
    add like a random walk over the oscillator's memory, ~1/(ζωh) samples: ε sqrt(1/(2ζωh)) of the state's
    scale, ~1e-14 for the slowest, lightest-damped oscillator of the CLA-size case (ζ = 1 %, 5 Hz at 5 kHz).
    The relative acceleration z̈ = k·x - u is a difference: for an oscillator far above its input's
    frequencies (quasi-static, z̈ ≪ u) the same absolute difference is a larger fraction of max|z̈|, by
    max|u| / max|z̈| (measured on the CLA-size grid: 1e-13 for displacements, 2e-13 for accelerations;
    median 6e-16).  ``test/test_kernels.py`` checks it against the former kernel (kept in
    ``bench/bench_kernel.py`` as the reference loop) and against the analytic step and ramp responses.
    """
    U = np.ascontiguousarray(U, dtype=np.float64)
    cols = np.ascontiguousarray(cols, dtype=np.intp)
    if buf is None:
        buf = np.zeros((GRID_TILE + 1, xr.shape[1]))
    sdof_grid_numba(coef, U, np.ascontiguousarray(prev, dtype=np.float64), cols, xr, xi, dmax, amax, buf)


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT)
def _sdof_diag_numba(coef, U, prev, xr, xi, dmax, amax):
    # oscillator j driven by input column j (a "diagonal" grid): coef (8, m) rows a_r, a_i, c0_r, c0_i, c1_r,
    # c1_i, k_r, k_i; U (n, m); prev (m,) the input at the previous sample, updated to U[-1].  The arithmetic
    # and its order are those of sdof_grid_numba.
    n = U.shape[0]
    m = xr.shape[0]
    ar, ai, c0r, c0i, c1r, c1i, kr, ki = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6], coef[7]
    for k in range(n):
        for j in range(m):
            u0 = prev[j]
            u1 = U[k, j]
            x_r = xr[j]
            x_i = xi[j]
            p_r = c0r[j] * u0 + c1r[j] * u1
            p_i = c0i[j] * u0 + c1i[j] * u1
            nr = ar[j] * x_r + (p_r - ai[j] * x_i)
            ni = ar[j] * x_i + (p_i + ai[j] * x_r)
            xr[j] = nr
            xi[j] = ni
            prev[j] = u1
            dmax[j] = max(dmax[j], abs(nr))
            amax[j] = max(amax[j], abs(kr[j] * nr + (ki[j] * ni - u1)))


def sdof_diag(coef, U, prev, xr, xi, dmax, amax) -> None:
    """Advance oscillators j = 0..m-1, each driven by its own input column j of ``U`` (n, m), in place.

    ``coef`` (8, m) as rows of :func:`sdof_grid`'s coefficients, ``prev`` (m,) the input at the previous
    sample (set to the last row of ``U``), ``xr, xi`` the complex state, ``dmax`` running max |Re x|,
    ``amax`` running max |z̈|.  Same evaluation order as :func:`sdof_grid`.
    """
    _sdof_diag_numba(coef, np.ascontiguousarray(U, dtype=np.float64), prev, xr, xi, dmax, amax)


@numba.njit(cache=True, nogil=True)
def _absmax_columns_numba(Y, out):
    # as np.maximum(out, |Y|).max(axis=0): a NaN is kept (a > NaN and NaN > a are both false)
    n, p = Y.shape
    for k in range(n):
        for j in range(p):
            a = abs(Y[k, j])
            if a > out[j] or a != a:
                out[j] = a


def absmax_columns(Y: np.ndarray, out: np.ndarray) -> None:
    """``out = max(out, max_k |Y[k]|)`` per column, in place, without an (n, p) temporary (NaN propagates)."""
    if Y.shape[0]:
        _absmax_columns_numba(np.ascontiguousarray(Y), out)


@numba.njit(cache=True, nogil=True)
def _absmax_product_numba(Y, RT, out):
    # out[p] = max(out[p], max_k |sum_i Y[k, i] RT[i, p]|): outputs contiguous in the inner loop (vectorised)
    n, I = Y.shape
    P = RT.shape[1]
    acc = np.empty(P)
    for k in range(n):
        for p in range(P):
            acc[p] = 0.0
        for i in range(I):
            y = Y[k, i]
            for p in range(P):
                acc[p] += y * RT[i, p]
        for p in range(P):
            a = abs(acc[p])
            if a > out[p]:
                out[p] = a


def absmax_product(Y: np.ndarray, RT: np.ndarray, out: np.ndarray) -> None:
    """``out = max(out, max_k |Y[k] @ RT|)`` in place: the running peak of a linear map of a history.

    ``Y`` (n, I) history, ``RT`` (I, P) map (transposed), ``out`` (P,).  The kernel never
    forms the (n, P) product; it sums the I terms in order.
    """
    if Y.shape[0] == 0 or RT.shape[1] == 0:
        return
    _absmax_product_numba(np.ascontiguousarray(Y), np.ascontiguousarray(RT), out)


def warm_up() -> None:
    """Load (or compile) the numba kernels now, on tiny inputs, instead of on the first real block.

    Nodes call this at start-up so that the first streamed block is not delayed by JIT/cache loading.
    """
    a = np.array([0.5 + 0.1j])
    z = np.zeros(1)
    X = np.empty((1, 2))
    scan_store(a, a, a, np.zeros((2, 2)), np.zeros(1, dtype=complex), X)
    scan_project(a, a, a, np.zeros((2, 1)), np.zeros((1, 2)), np.zeros(1, dtype=complex), X)
    rank_split(np.zeros((1, 2)), np.zeros((2, 1)), np.zeros((1, 2)))
    sdof_track(sdof_track_coefficients(a, a, a, z, z, np.ones(1), np.full(1, 0.01)), np.zeros(1, dtype=np.intp),
               np.zeros((1, 1)), z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), z.copy())
    g = np.zeros((1, GRID_PAD))
    sdof_grid(np.zeros((1, 8)), np.zeros((2, 1)), np.zeros(1), np.zeros(1, dtype=np.intp), g.copy(), g.copy(),
              g.copy(), g.copy(), np.zeros((GRID_TILE + 1, GRID_PAD)))
    sdof_diag(np.zeros((8, 1)), np.zeros((2, 1)), z.copy(), z.copy(), z.copy(), z.copy(), z.copy())
    absmax_product(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(1))
    absmax_columns(np.zeros((1, 1)), np.zeros(1))
