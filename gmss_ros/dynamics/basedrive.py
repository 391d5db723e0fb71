"""Exact peaks of single-DOF oscillators driven by base accelerations.

For each channel c the relative coordinate z obeys

    z̈ + 2 ζ_c ω_c ż + ω_c² z = -ü_c(t),

with ü_c linear between samples (first-order hold), which is exact for the
integrator's own input convention.  With the complex mode ξ (z = 2 Re ξ,
ξ̇ = λ ξ - ü/(2 i ω_d), λ = -ζω + i ω_d) the recursion of
:mod:`gmss_ros.dynamics.integrate` applies unchanged.

Used by the GMSS weights (Eq. 25): |q_0s|max is the exact peak of spacecraft mode s
base-driven by the interface acceleration of the launch-vehicle-alone analysis,
``q̈_s + 2ζ_s ω_s q̇_s + ω_s² q_s = -m_si Φ_iℓ Q̈_0ℓ(t)``.

Peaks are taken at the samples; at n samples per cycle of ω_c the sampled peak of a
sinusoid is low by at most 1 - cos(π/n) (1.4 % at 19 points per cycle, 0.5 % at 32).
"""
from __future__ import annotations

import numpy as np

from . import _checks as ck
from ._kernels import scan_store
from .integrate import phi_functions

CHUNK = 2048


def sdof_peaks(accel: np.ndarray, dt: float, omega: np.ndarray, zeta: np.ndarray, *,
               columns: np.ndarray | None = None) -> dict:
    """Peak relative displacement and relative acceleration of base-driven oscillators.

    Parameters
    ----------
    accel : (N, C_in) array_like
        Base accelerations ü (m/s² or modal units), sampled every ``dt`` s.
    dt : float
        Sample interval, s.
    omega, zeta : (C,) array_like
        Circular frequency (rad/s, > 0) and damping ratio (0 <= ζ < 1) of each
        oscillator.
    columns : (C,) int array, optional
        Input column driving each oscillator (default: oscillator c is driven by
        column c, requiring C == C_in).

    Returns
    -------
    dict
        ``disp`` (C,) max |z|, ``acc`` (C,) max |z̈| (relative acceleration),
        ``abs_acc`` (C,) max |z̈ + ü| (absolute acceleration), all over the samples,
        starting from rest.
    """
    u = ck.as_float_array(accel, "accel", ndim=2)
    h = ck.positive_scalar(dt, "dt")
    w = ck.vector(omega, "omega")
    z = ck.vector(zeta, "zeta", w.size)
    if np.any(w <= 0):
        raise ValueError("omega: oscillator frequencies must be > 0")
    if np.any((z < 0) | (z >= 1)):
        raise ValueError("zeta: damping ratios must be in [0, 1)")
    cols = np.arange(w.size) if columns is None else np.asarray(columns, dtype=np.intp)
    if cols.shape != w.shape:
        raise ValueError(f"columns: expected {w.size} entries, got shape {cols.shape}")
    if cols.size and (cols.min() < 0 or cols.max() >= u.shape[1]):
        raise ValueError(f"columns: index out of range for {u.shape[1]} input columns")
    wd = w * np.sqrt(1.0 - z**2)
    lam = -z * w + 1j * wd
    p1, p2, _ = phi_functions(lam * h)
    a = np.exp(lam * h)
    gain = -1.0 / (2j * wd)  # xi' = lam xi + gain * u
    c0 = gain * h * (p1 - p2)
    c1 = gain * h * p2
    ones = np.ones_like(a)
    m = w.size
    xi = np.zeros(m, dtype=complex)
    dmax = np.zeros(m)
    amax = np.zeros(m)
    aamax = np.zeros(m)
    n = u.shape[0]
    if n == 0:
        return {"disp": dmax, "acc": amax, "abs_acc": aamax}
    prev = u[0, cols]
    # at t = 0 the oscillator is at rest: relative acceleration -u(0)
    amax = np.abs(prev).astype(float)
    for s0 in range(1, n, CHUNK):
        blk = u[s0:s0 + CHUNK][:, cols]
        c = blk.shape[0]
        Wr = np.empty((c + 1, 2 * m))
        Wr[0, :m] = prev
        Wr[1:, :m] = blk
        Wr[:, m:] = 0.0
        X = np.empty((c, 2 * m))
        # complex recursion with complex gains: fold gain into c0/c1 (input real)
        scan_store(a, c0, c1, Wr, xi, X)
        xr, xim = X[:, :m], X[:, m:]
        zd = 2.0 * xr  # z = 2 Re xi
        # z' = 2 Re(lam xi + gain u); z'' = -u - 2 zeta w z' - w^2 z
        zdot = 2.0 * (lam.real * xr - lam.imag * xim) + 2.0 * (gain.real * blk)
        zdd = -blk - 2.0 * z * w * zdot - w**2 * zd
        dmax = np.maximum(dmax, np.abs(zd).max(axis=0))
        amax = np.maximum(amax, np.abs(zdd).max(axis=0))
        aamax = np.maximum(aamax, np.abs(zdd + blk).max(axis=0))
        xi = xr[-1] + 1j * xim[-1]
        prev = blk[-1]
    del ones
    return {"disp": dmax, "acc": amax, "abs_acc": aamax}
