"""Streaming exact response of an uncoupled modal system (the launch vehicle alone).

The unloaded launch vehicle of the LV-alone analysis is ``M Q̈ + C Q̇ + K Q = F`` with
diagonal elastic modal matrices and a rigid-body block (zero stiffness and damping,
full mass M_RR, not coupled to the elastic modes).  Every elastic mode is then a
single-DOF oscillator and the rigid block a double integration, so the exact
first-order-hold solution (force linear between samples, the convention of
:mod:`gmss_ros.dynamics.integrate`) is, per sample:

* elastic mode j, ``Q̈ + 2ζω Q̇ + ω² Q = f`` with ``f = F_j / m_j``: complex mode
  ξ (``Q = 2 Re ξ``, ``ξ̇ = λ ξ + f/(2i ω_d)``, λ = -ζω + i ω_d) advanced by
  ``ξ_{k+1} = e^{λh} ξ_k + c0 f_k + c1 f_{k+1}`` with the φ-function weights of
  :func:`gmss_ros.dynamics.integrate.phi_functions`; ``Q̈ = f - 2ζω Q̇ - ω² Q``;
* rigid block: ``Q̈_R = M_RR⁻¹ F_R`` at each sample, and, the acceleration being linear
  between samples, ``Q̇_{k+1} = Q̇_k + h (a_k + a_{k+1})/2``,
  ``Q_{k+1} = Q_k + h Q̇_k + h² (2 a_k + a_{k+1})/6``.

This is the same solution as the general :class:`gmss_ros.dynamics.integrate.ModalSolution`
(a test compares both and a physical-coordinate solution) at a fraction of the cost: no
eigen-decomposition, no dense output maps.  :meth:`UncoupledIntegrator.of` returns None
for systems that are not of this form (then use the general integrator).
"""
from __future__ import annotations

import numba
import numpy as np

from .integrate import phi_functions


class UncoupledIntegrator:
    """Streaming modal displacements and accelerations of an uncoupled system (see the module docstring).

    Create with :meth:`of`.  The first sample ever fed is the initial instant (at rest);
    every later sample is one ``dt`` further, as for
    :class:`gmss_ros.dynamics.recovery.StreamingIntegrator`.
    """

    def __init__(self, m, c, k, rigid, M_RR, dt: float) -> None:
        self.dt = h = float(dt)
        self.n = m.size
        self.rigid = np.flatnonzero(rigid)
        self.elastic = np.flatnonzero(~rigid)
        me, ce, ke = m[self.elastic], c[self.elastic], k[self.elastic]
        w2 = ke / me
        zw = 0.5 * ce / me  # ζω
        wd = np.sqrt(w2 - zw**2)
        lam = -zw + 1j * wd
        p1, p2, _ = phi_functions(lam * h)
        gain = 1.0 / (2j * wd)
        a, c0, c1 = np.exp(lam * h), gain * h * (p1 - p2), gain * h * p2
        self._inv_m = 1.0 / me
        # Q̈ = f - 2ζω Q̇ - ω² Q with Q = 2 Re ξ, Q̇ = 2 Re(λ ξ): Q̈ = f + k_r Re ξ + k_i Im ξ
        k_r = -4.0 * zw * lam.real - 2.0 * w2
        k_i = 4.0 * zw * lam.imag
        # (9, E): one contiguous row per coefficient (the kernel vectorises over modes); the force is F_j, so the
        # input weights carry 1/m_j
        im = self._inv_m
        self._coef = np.ascontiguousarray(np.vstack([a.real, a.imag, c0.real * im, c0.imag * im, c1.real * im,
                                                     c1.imag * im, k_r, k_i, im]))
        lo, hi = (int(self.elastic[0]), int(self.elastic[-1]) + 1) if self.elastic.size else (0, 0)
        #: elastic DOFs as a slice when they are contiguous (no gather/scatter copies)
        self._el_slice = slice(lo, hi) if hi - lo == self.elastic.size else None
        self._Minv_RR = np.linalg.inv(M_RR) if self.rigid.size else np.zeros((0, 0))
        self.reset()

    @classmethod
    def of(cls, mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray, input_matrix: np.ndarray,
           dt: float) -> "UncoupledIntegrator | None":
        """The integrator for ``M Q̈ + C Q̇ + K Q = B F`` if it is uncoupled with ``B = I``, else None.

        Uncoupled: M, C, K diagonal outside the rigid block (the DOFs with a zero stiffness
        row), the rigid block with zero damping and no mass coupling to the other DOFs, and
        every elastic DOF underdamped.  Exact zeros are required off the diagonal (the
        matrices of :func:`gmss_ros.dynamics.couple` for a launch vehicle alone are built so).
        """
        M, C, K, B = (np.asarray(x, dtype=float) for x in (mass, damping, stiffness, input_matrix))
        n = M.shape[0]
        if B.shape != (n, n) or not np.array_equal(B, np.eye(n)):
            return None
        rigid = ~np.any(K != 0.0, axis=1)
        el = ~rigid
        off = ~np.eye(n, dtype=bool)
        block = np.outer(rigid, rigid)
        if np.any(K[off] != 0.0) or np.any(C[off] != 0.0) or np.any(M[off & ~block] != 0.0):
            return None
        if np.any(np.diag(C)[rigid] != 0.0):
            return None
        m, c, k = np.diag(M).copy(), np.diag(C).copy(), np.diag(K).copy()
        if np.any(m <= 0.0) or np.any(k[el] <= 0.0) or np.any(c < 0.0):
            return None
        if np.any(c[el] ** 2 >= (1.0 - 1e-8) * 4.0 * k[el] * m[el]):
            return None  # critically or over-damped: not this form
        M_RR = M[np.ix_(rigid, rigid)]
        if rigid.any() and np.any(np.linalg.eigvalsh(M_RR) <= 0.0):
            return None
        return cls(m, c, k, rigid, M_RR, dt)

    def reset(self) -> None:
        """Back to rest: the next sample is the initial instant again."""
        E, R = self.elastic.size, self.rigid.size
        self._xr = np.zeros(E)
        self._xi = np.zeros(E)
        self._f_prev = None  # elastic forces F at the previous sample
        self._q_r = np.zeros(R)
        self._v_r = np.zeros(R)
        self._a_prev = None  # rigid acceleration at the previous sample
        self.n_samples = 0

    def step(self, modal_force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integrate a block of forces (m, n); return ``(Q, Qdd)`` at those samples, each (m, n)."""
        F = np.ascontiguousarray(modal_force, dtype=float)  # the kernel reads whole rows
        if F.ndim != 2 or F.shape[1] != self.n:
            raise ValueError(f"modal_force: expected shape (n_steps, {self.n}), got {F.shape}")
        if not np.all(np.isfinite(F)):
            bad = np.argwhere(~np.isfinite(F))[0]
            raise ValueError(f"modal_force: contains NaN or Inf (first at sample {bad[0]}, mode {bad[1]})")
        nrow = F.shape[0]
        Q = np.empty((nrow, self.n))
        Qdd = np.empty((nrow, self.n))
        if nrow == 0:
            return Q, Qdd
        first = self._f_prev is None
        if self.elastic.size:
            sl = self._el_slice
            if sl is not None:
                self._elastic(F[:, sl], first, Q[:, sl], Qdd[:, sl], F, Q, Qdd)
            else:
                self._elastic(F[:, self.elastic], first, None, None)
            if sl is None:
                Q[:, self.elastic], Qdd[:, self.elastic] = self._out
        if self.rigid.size:
            Qr, Qddr = self._rigid(F[:, self.rigid], first)
            Q[:, self.rigid] = Qr
            Qdd[:, self.rigid] = Qddr
        self.n_samples += nrow
        return Q, Qdd

    def _elastic(self, F_e: np.ndarray, first: bool, Q_out, Qdd_out, F_full=None, Q_full=None,
                 Qdd_full=None) -> None:
        """Elastic modes: fill Q_out, Qdd_out (views into the result, or ``self._out`` when None).

        With contiguous elastic columns the kernel reads ``F_full`` and writes
        ``Q_full``/``Qdd_full`` (the whole (m, n) arrays) in place at the column offset,
        with no gather/scatter copies.
        """
        nrow, E = F_e.shape
        if Q_out is None:
            Q_out, Qdd_out = np.empty((nrow, E)), np.empty((nrow, E))
            self._out = (Q_out, Qdd_out)
        if first:  # sample 0 is the initial instant (at rest): Q = 0, Q̈ = F/m; the steps follow it
            Q_out[0] = 0.0
            Qdd_out[0] = F_e[0] * self._inv_m
            prev, F_steps, Qs, Qdds = F_e[0], F_e[1:], Q_out[1:], Qdd_out[1:]
        else:
            prev, F_steps, Qs, Qdds = self._f_prev, F_e, Q_out, Qdd_out
        if F_steps.shape[0]:
            if F_full is not None:
                _uncoupled_numba(self._coef, np.ascontiguousarray(prev), F_full, 1 if first else 0,
                                 self._el_slice.start, self._xr, self._xi, Q_full, Qdd_full)
            else:  # gathered elastic columns: Q_out, Qdd_out are fresh contiguous arrays
                _uncoupled_numba(self._coef, np.ascontiguousarray(prev), np.ascontiguousarray(F_steps), 0, 0,
                                 self._xr, self._xi, Qs, Qdds)
        self._f_prev = F_e[-1].copy()

    def _rigid(self, F_R: np.ndarray, first: bool) -> tuple[np.ndarray, np.ndarray]:
        h = self.dt
        a = F_R @ self._Minv_RR.T  # (m, R), exact at every sample
        ap = a if first else np.vstack([self._a_prev[None, :], a])  # accelerations at the ends of each step
        dv = 0.5 * h * (ap[:-1] + ap[1:])
        v = self._v_r + np.cumsum(dv, axis=0)  # velocities after each step
        v_before = np.vstack([self._v_r[None, :], v[:-1]])
        q = self._q_r + np.cumsum(h * v_before + h * h * (2.0 * ap[:-1] + ap[1:]) / 6.0, axis=0)
        if first:  # sample 0 is the initial instant (at rest), the steps follow it
            v = np.vstack([self._v_r[None, :], v])
            q = np.vstack([self._q_r[None, :], q])
        self._v_r, self._q_r, self._a_prev = v[-1].copy(), q[-1].copy(), a[-1].copy()
        return q, a


@numba.njit(cache=True, nogil=True)
def _uncoupled_numba(coef, f_prev, F, r0, c0, xr, xi, Q, Qdd):
    # rows r0.. of F (force at the previous sample: f_prev, then row k - 1), elastic columns c0..c0+E of
    # F, Q and Qdd; the state (xr, xi) and f_prev belong to the elastic columns
    n = F.shape[0]
    E = xr.shape[0]
    a_r, a_i, c0r, c0i, c1r, c1i = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5]
    k_r, k_i, im = coef[6], coef[7], coef[8]
    for k in range(r0, n):
        prev = f_prev if k == r0 else F[k - 1, c0:c0 + E]  # the force at the previous sample
        Fk = F[k, c0:c0 + E]
        Qk = Q[k, c0:c0 + E]
        Qddk = Qdd[k, c0:c0 + E]
        for j in range(E):  # independent modes: vectorised
            u0 = prev[j]
            u1 = Fk[j]
            x_r = xr[j]
            x_i = xi[j]
            nr = a_r[j] * x_r - a_i[j] * x_i + c0r[j] * u0 + c1r[j] * u1
            ni = a_r[j] * x_i + a_i[j] * x_r + c0i[j] * u0 + c1i[j] * u1
            xr[j] = nr
            xi[j] = ni
            Qk[j] = 2.0 * nr
            Qddk[j] = u1 * im[j] + k_r[j] * nr + k_i[j] * ni
