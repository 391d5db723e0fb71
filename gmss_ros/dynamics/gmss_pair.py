r"""Generalized modal shock spectra of one spacecraft / launch-vehicle mode pair (Eqs. 14-23).

Every function is vectorised over all pairs ``(s, ℓ)`` and over frequency tunings:
pair quantities are arrays of shape ``(..., S, L)`` (a leading tuning axis, then SC
mode ``s``, then LV mode ``ℓ``); nothing loops over pairs in Python.  Equation
numbers are those of the paper in ``shared/reference/gmss-indeterminate-interface.txt``
(OCR'd; the corrections found by re-deriving it are listed below and marked
*correction*).  SI units throughout; "modal units" are those of the coordinates:
``q_i`` m (rad), ``q_s`` kg^½ m, ``Q_ℓ`` such that ``M_ℓℓ Q̇_ℓ²/2`` is J.

Pair equations: Eq. 14 from Eq. 12
----------------------------------
Keep one LV mode ℓ (coordinate ``Q_ℓ``, diagonal modal mass ``M_ℓℓ``, frequency
``ω_N``, damping ``ξ_N``; ``C_ℓℓ = 2 ξ_N ω_N M_ℓℓ``, ``K_ℓℓ = ω_N² M_ℓℓ``; rigid
modes ``ω_N = 0``) and one SC fixed-interface mode ``s``.  As in the paper, the
coupling between LV modes is neglected (``m_RN = c_RN = k_RN = 0``) and, inside the
pair, only mode s's effective mass ``m_ii^s = m_is[:, s] m_si[s, :]`` (Eq. 4) moves
dynamically while the residual ``(m_ii)_res`` of the truncated modes (Eq. 6) rides
rigidly on the interface (the other *retained* modes belong to their own pairs).
With ``q_i = Φ_iℓ Q_ℓ`` (Eq. 10), Eq. 12 reduces to the 2-DOF system

    [M_ℓℓ + Φ_ℓi(m_ii^s + m_res)Φ_iℓ   a_sℓ] [Q̈_ℓ]   [C_ℓℓ + Φ_ℓi c_ii Φ_iℓ     0   ] [Q̇_ℓ]
    [a_sℓ                               1  ] [q̈_s] + [0                    2ξ_s ω_s] [q̇_s]
                                                + [K_ℓℓ + Φ_ℓi k_ii Φ_iℓ   0  ] [Q_ℓ]   [F_ℓ]
                                                  [0                     ω_s²] [q_s] = [0  ]

with ``a_sℓ = Φ_ℓi m_is[:, s]`` (signed; ``m_sℓ = a_sℓ² = Φ_ℓi m_ii^s Φ_iℓ``).
Eq. 15: ``M_sℓ = M_ℓℓ + Φ_ℓi (m_ii)_res Φ_iℓ``, ``μ_sℓ = m_sℓ / M_sℓ``,
``ω_ℓ = ω_N sqrt(M_ℓℓ/M_sℓ)``, ``ξ_ℓ = ξ_N sqrt(M_ℓℓ/M_sℓ)`` (the paper's
``ω_N/sqrt(M_sℓ)`` for unit-mass elastic modes), ``c_ℓℓ = Φ_ℓi c_ii Φ_iℓ / M_sℓ``,
``k_ℓℓ = Φ_ℓi k_ii Φ_iℓ / M_sℓ``.  Substituting ``X_ℓ = M_sℓ Q_ℓ`` and
``X_s = (M_sℓ / a_sℓ) q_s`` (the ℓ row is unchanged, the s row is multiplied by ``a_sℓ``) gives

    (1+μ) Ẍ_ℓ + μ Ẍ_s + (2ξ_ℓω_ℓ + c_ℓℓ) Ẋ_ℓ + (ω_ℓ² + k_ℓℓ) X_ℓ = F_ℓ = Φ_ℓJ F_J
      μ  Ẍ_ℓ + μ Ẍ_s +        μ 2ξ_sω_s Ẋ_s +        μ ω_s²  X_s = 0          (Eq. 14)

*Correction to Eq. 14*: the X_s row's damping and stiffness carry the factor μ
(``μ 2ξ_sω_s``, ``μ ω_s²``); the OCR'd matrix lacks it, which is inconsistent with
its own Eq. 17 (β is the trace of ``M⁻¹C``/2 only with the μ; see below).  Dividing
the s row by μ gives the form used for computation here, valid also at μ = 0 (the SC
mode is then a base-driven oscillator): ``Ẍ_ℓ + Ẍ_s + 2ξ_sω_s Ẋ_s + ω_s² X_s = 0``.
The signed root makes the coupling +μ; with ``sqrt(m_sℓ)`` unsigned, X_s flips sign
when ``a_sℓ < 0`` (bounds are unaffected).  Back to modal units:
``Q_ℓ = X_ℓ / M_sℓ``, ``q_s = (a_sℓ / M_sℓ) X_s`` so ``|q_s| = sqrt(μ/M_sℓ) |X_s|``.

Roots of the pair (Eq. 17)
--------------------------
Write ``ω_e² = ω_ℓ² + k_ℓℓ``, ``r = ω_e/ω_s`` (``Omega_e``), ``σ_e = ξ_ℓω_ℓ + c_ℓℓ/2``.
The characteristic polynomial is monic,
``P(λ) = ((1+μ)λ² + 2σ_e λ + ω_e²)(λ² + 2ξ_sω_s λ + ω_s²) − μλ⁴``.  Undamped, with
``λ = iΩω_s``: ``Ω⁴ − (r² + 1 + μ)Ω² + r² = 0`` so ``Ω_ℓΩ_s = r`` and
``Ω_0 = (Ω_ℓ + Ω_s)/2 = ½ sqrt((r+1)² + μ)``, ``ΔΩ = Ω_s − Ω_ℓ = sqrt((r−1)² + μ)``
(Eq. 17 as printed, "I" = 1).  ``Ω_ℓ ≤ min(1, r) ≤ max(1, r) ≤ Ω_s``;
``u = 1 − Ω_ℓ²`` and ``v = Ω_s² − 1`` satisfy ``u v = μ``.  The mode shapes are
``[1 − Ω², Ω²]``.  β is exact: the sum of the decay rates is ``−trace/2`` of P,
``ξ_0ℓω_0ℓ + ξ_0sω_0s = σ_e + (1+μ)ξ_sω_s = 2ω_sβ`` (Eq. 17).  The split (θ) is the
first-order (light damping) decay rate of each undamped coupled mode,
``σ = wᵀCv / (2wᵀMv)`` with left/right eigenvectors of the (non-symmetric) pair:

    σ_ℓ = [σ_e (1−Ω_ℓ²)² + ξ_sω_s μ Ω_ℓ⁴] / [(1−Ω_ℓ²)² + μ] = (σ_e u + ξ_sω_s v Ω_ℓ⁴)/(u + v)
    σ_s = (σ_e v + ξ_sω_s u Ω_s⁴)/(u + v),      θ = (σ_ℓ − σ_s)/(2ω_s) = σ_ℓ/ω_s − β.

*Correction to Eq. 17 (θ)*: the printed θ has ``Ω_ℓ²`` for ``Ω_ℓ⁴`` in the numerator
and ``ω_s(1 − ω_ℓ²)² + μ`` for ``ω_s[(1 − Ω_ℓ²)² + μ]`` in the denominator.  The
``(u + v)`` form (``u + v = Ω_s² − Ω_ℓ²``) is used: it has no 0/0 at rigid modes or
at μ = 0.  ``ξ_0ℓ = σ_ℓ/ω_0ℓ``, ``ξ_0s = σ_s/ω_0s``, ``ω̄ = ω_0 sqrt(1 − ξ_0²)``.

Explicit response (Eq. 16) and its initial condition
----------------------------------------------------
Eq. 16 is the response to ``X(0) = 0``, ``Ẋ_ℓ(0) = v_0ℓ``, ``Ẋ_s(0) = 0``: an
initial velocity on X_ℓ *only*, the SC mode at rest relative to its interface
(``q̇_s(0) = 0``); checked against the direct numerical solution (exact when
undamped).  It is **not** the impulse ``F_ℓ = F_0ℓ δ(t)``, which through the
coupled mass gives ``Ẋ_ℓ(0+) = F_0ℓ``, ``Ẋ_s(0+) = −F_0ℓ`` (the SC mass initially at
rest in inertial space); :func:`response_exact` and :func:`exact_peak` offer both.
In Laplace form (velocity IC) ``X_s = v_0ℓ (2σ_e λ + ω_e²)/P(λ)``: with
``ω_e = 0`` (rigid LV mode, ``k_ℓℓ = 0``) and ``c_ℓℓ = 0`` the pair translates
rigidly, ``X_ℓ = v_0ℓ t`` and ``X_s ≡ 0``: under this idealisation rigid LV modes
contribute nothing (Eqs. 22-23 give 0 through ``sqrt(ω_ℓ² + k_ℓℓ)``); the impulse IC
does excite the SC.  Eq. 16 itself uses light-damping *modal* damping (each coupled
mode decays with its own σ, the cosine terms of order ξ are dropped): it is exact
undamped and in error by O(ξ) otherwise; :func:`response_exact` is the exact
damped solution (matrix exponential of the 4x4 state matrix of Eq. 14).

D_1 + D_2 form and bounds (Eqs. 18-23)
--------------------------------------
With ``τ = ω_s t``, ``e^{∓θτ} ≈ 1 ∓ θτ`` and a common ``ξ_0 = (ξ_0ℓ + ξ_0s)/2``
(``ρ_ℓ = Ω_0 sqrt(1−ξ_0²)``, ``ρ_s = (ΔΩ/2) sqrt(1−ξ_0²)``), Eq. 16 becomes
``X_s ≈ v_0ℓ ω_e (D_1 + D_2)`` (Eqs. 18-19, re-derived: as printed).  Setting the
slow/fast cosine to 1 and maximising over τ gives Eq. 20 with τ̄ the smallest positive
root of Eq. 21 (re-derived: as printed, "I" = 1; Eq. 20's ``e^{−βτ}`` in D_2max reads
``e^{−βτ̄}``; each of D_1max, D_2max has its own τ̄).  In X units the bound is
``X_s,max ≈ v_0ℓ ω_e D_max``.  *Correction to Eq. 22*: in q_s units it is
``Q_sℓ = sqrt(μ/M_sℓ) X_s,max = v_0ℓ sqrt(μ(ω_ℓ² + k_ℓℓ)/M_sℓ) D_max``; the printed
Eq. 22 lacks ``1/sqrt(M_sℓ)`` (equivalently it reads v_0ℓ as the velocity of the unit
-mass coordinate ``sqrt(M_sℓ) Q_ℓ``); the two agree only for ``M_sℓ = 1`` (unit-mass
elastic modes without residual), never for rigid modes.  Here ``v_0ℓ`` is always
``Ẋ_ℓ(0) = M_sℓ Q̇_ℓ(0)`` (Eq. 16's meaning).  Eq. 23 is Eq. 22 with θ = 0 and
``ρ_s = ΔΩ/2`` (ξ_0² neglected), D_2max being the larger: it is exact (the sup of
``|X_s|``) for the undamped pair.  Accelerations: the same beat argument gives
``Ẍ_s,max ≈ ω_s²(ρ_ℓ² − ρ_s²) X_s,max = (1 − ξ_0²) ω_0ℓ ω_0s X_s,max``.

Accuracy of Eqs. 22-23 (measured against the exact peak; see :func:`gmss_bound`):
a few per cent near tuning for ξ <= 2 %, within [0.95, 1.17] far from tuning; both can
be slightly *below* the exact peak (they are estimates, not strict bounds).  Rigorous
upper bounds of Eq. 16 itself: :func:`response_bounds`; the exact peak of the damped pair:
:func:`exact_peak` (certified by an energy bound).  Whole-model evaluation in cache-sized
blocks: :func:`gmss_spectra`.

Special cases
-------------
Rigid LV modes (``ω = 0``): ``k_ℓℓ`` is checked to vanish (interface stiffness cannot
resist a rigid-body motion) and set to exactly 0; ``Ω_ℓ = 0``, ``ξ_0ℓ`` is reported 0.
Determinate interfaces (``k_ii = 0``) and ``μ = 0`` need nothing special: in the X
space formulas μ is floored at ``MU_FLOOR = 1e-12`` (so ``ΔΩ > 0`` even at exact
tuning with μ = 0) while every q-unit result uses the true μ and is exactly 0 for
uncoupled pairs.  Exact tuning (``ω_e = ω_s``) gives ``ΔΩ = sqrt(μ)``.
A rigid set with a full (non-diagonal) ``M_RR`` must first be put on principal axes
with :func:`rigid_principal_axes` (the pairing needs a diagonal modal mass).
"""
from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from . import _checks as ck

__all__ = [
    "MU_FLOOR",
    "PairParameters",
    "CoupledRoots",
    "GmssBound",
    "ResponseBounds",
    "ExactPeak",
    "pair_parameters",
    "pair_parameters_from",
    "rigid_principal_axes",
    "coupled_roots",
    "pair_matrices",
    "pair_state_matrix",
    "response_eq16",
    "response_d1d2",
    "response_exact",
    "gmss_bound",
    "gmss_bound_eq23",
    "gmss_spectra",
    "response_bounds",
    "exact_peak",
]

#: Floor on μ_sℓ used in the X-space formulas (keeps ΔΩ > 0 for uncoupled, tuned pairs).
MU_FLOOR = 1e-12


# --------------------------------------------------------------------------- parameters
class PairParameters(NamedTuple):
    """Eq. 15 parameters of every pair, each an array of shape ``(..., S, L)``.

    Attributes
    ----------
    m_sl : ndarray
        ``m_sℓ = Φ_ℓi m_ii^s Φ_iℓ`` (units of ``M_ℓℓ``: kg for rigid translations, 1 for
        unit-mass elastic modes).
    M_sl : ndarray
        ``M_sℓ = M_ℓℓ + Φ_ℓi (m_ii)_res Φ_iℓ`` (same units).
    mu_sl : ndarray
        ``μ_sℓ = m_sℓ / M_sℓ`` (-).
    omega_l : ndarray
        ``ω_ℓ = ω_N sqrt(M_ℓℓ / M_sℓ)``, rad/s (0 for rigid modes).
    xi_l : ndarray
        ``ξ_ℓ = ξ_N sqrt(M_ℓℓ / M_sℓ)`` (-).
    c_ll : ndarray
        ``c_ℓℓ = Φ_ℓi c_ii Φ_iℓ / M_sℓ``, 1/s.
    k_ll : ndarray
        ``k_ℓℓ = Φ_ℓi k_ii Φ_iℓ / M_sℓ``, 1/s² (exactly 0 for rigid modes).
    omega_s : ndarray
        SC fixed-interface frequency (after tuning), rad/s.
    xi_s : ndarray
        SC modal damping ratio (-).
    sqrt_m_sl : ndarray
        Signed root ``a_sℓ = Φ_ℓi m_is[:, s]`` (``a_sℓ² = m_sℓ``); ``q_s = a_sℓ X_s / M_sℓ``.
    """

    m_sl: np.ndarray
    M_sl: np.ndarray
    mu_sl: np.ndarray
    omega_l: np.ndarray
    xi_l: np.ndarray
    c_ll: np.ndarray
    k_ll: np.ndarray
    omega_s: np.ndarray
    xi_s: np.ndarray
    sqrt_m_sl: np.ndarray

    @property
    def shape(self) -> tuple:
        """Shape ``(..., S, L)`` of the pair arrays."""
        return self.mu_sl.shape

    @property
    def omega_e(self) -> np.ndarray:
        """``sqrt(ω_ℓ² + k_ℓℓ)``, rad/s: uncoupled LV-mode frequency stiffened by the SC interface."""
        return np.sqrt(self.omega_l**2 + self.k_ll)

    @property
    def q_per_X(self) -> np.ndarray:
        """``|a_sℓ| / M_sℓ = sqrt(μ_sℓ / M_sℓ)``: factor from X_s to q_s units."""
        return np.abs(self.sqrt_m_sl) / self.M_sl


def _diag_modal_mass(modal_mass: Any, n: int) -> np.ndarray:
    M = ck.symmetric(modal_mass, "modal_mass", n)
    d = np.diag(M).copy()
    off = float(np.max(np.abs(M - np.diag(d)))) if n > 1 else 0.0
    scale = max(float(np.max(np.abs(d))), np.finfo(float).tiny)
    if off > 1e-10 * scale:
        raise ValueError(
            f"modal_mass: not diagonal (max off-diagonal / max diagonal = {off / scale:.3g}); the pairing of "
            "Eq. 14 needs uncoupled LV modes: put a full M_RR on principal axes with rigid_principal_axes() first"
        )
    if np.any(d <= 0):
        raise ValueError(f"modal_mass: diagonal entries must be > 0, got {d.min():.6g}")
    return d


def pair_parameters(
    m_ii_res: Any,
    m_is: Any,
    k_ii: Any,
    c_ii: Any,
    omega_s: Any,
    zeta_s: Any,
    modal_mass: Any,
    omega: Any,
    zeta: Any,
    phi_il: Any,
    *,
    tuning: Any = None,
    rigid: Any = None,
) -> PairParameters:
    """Pair parameters of Eq. 15 for all SC modes ``s`` and LV modes ``ℓ``.

    Parameters
    ----------
    m_ii_res : (Ī, Ī) array_like
        Residual interface mass ``(m_ii)_res`` of the truncated SC modes (Eq. 6), kg.
    m_is : (Ī, S) array_like
        Interface / fixed-interface-mode mass coupling (Eq. 2), kg^½.
    k_ii, c_ii : (Ī, Ī) array_like
        Interface-mode stiffness (N/m) and damping (N s/m) of the SC (Eq. 2).
    omega_s : (..., S) array_like
        SC fixed-interface circular frequencies, rad/s, > 0.  Leading axes broadcast.
    zeta_s : float or array_like broadcastable to ``omega_s``
        SC modal damping ratios, in [0, 1).
    modal_mass : (L, L) array_like
        LV modal mass ``blockdiag(M_RR, I)`` (Eq. 8); must be diagonal (see
        :func:`rigid_principal_axes`).
    omega : (L,) array_like
        LV circular frequencies, rad/s, 0 for rigid modes.
    zeta : (L,) array_like
        LV modal damping ratios ξ_N in [0, 1) (ignored for rigid modes).
    phi_il : (Ī, L) array_like
        LV mode shapes at the SC interface DOFs, Φ_iℓ.
    tuning : array_like, optional
        Relative frequency tunings ``δ`` (> -1): ``ω_s → ω_s (1 + δ)``; adds
        ``tuning.shape`` as leading axes (e.g. ``(0, 0.05, -0.05)`` → ``(3, S, L)``).
    rigid : (L,) array_like of bool, optional
        Rigid-mode mask; default ``omega == 0``.

    Returns
    -------
    PairParameters
        Arrays of shape ``tuning.shape + omega_s.shape[:-1] + (S, L)`` (broadcast,
        read-only views where a parameter does not depend on ``s`` or the tuning).

    Raises
    ------
    ValueError
        Bad shapes, non-finite values, ω_s <= 0, damping outside [0, 1), non-diagonal
        modal mass, ``M_sℓ <= 0``, indefinite ``k_ii``/``c_ii`` along a mode shape, or an
        interface stiffness that resists a rigid LV mode.
    """
    mis = ck.as_float_array(m_is, "m_is", ndim=2)
    n_i, n_s = mis.shape
    if n_s == 0:
        raise ValueError("m_is: needs at least one SC mode (column)")
    mres = ck.symmetric(m_ii_res, "m_ii_res", n_i)
    kii = ck.symmetric(k_ii, "k_ii", n_i)
    cii = ck.symmetric(c_ii, "c_ii", n_i)
    ws = ck.as_float_array(omega_s, "omega_s")
    if ws.ndim == 0 or ws.shape[-1] != n_s:
        raise ValueError(f"omega_s: last axis must have length S = {n_s} (columns of m_is), got shape {ws.shape}")
    if np.any(ws <= 0):
        raise ValueError("omega_s: SC fixed-interface frequencies must be > 0 rad/s")
    zs = ck.as_float_array(zeta_s, "zeta_s")
    try:
        zs = np.broadcast_to(zs, ws.shape)
    except ValueError:
        raise ValueError(f"zeta_s: shape {zs.shape} does not broadcast to omega_s {ws.shape}") from None
    if np.any(zs < 0) or np.any(zs >= 1):
        raise ValueError("zeta_s: damping ratios must be in [0, 1)")
    w = ck.vector(omega, "omega")
    n_l = w.shape[0]
    if n_l == 0:
        raise ValueError("omega: needs at least one LV mode")
    if np.any(w < 0):
        raise ValueError("omega: LV frequencies must be >= 0 rad/s (0 marks a rigid mode)")
    z = ck.vector(zeta, "zeta", n_l)
    if np.any(z < 0) or np.any(z >= 1):
        raise ValueError("zeta: damping ratios must be in [0, 1)")
    phi = ck.as_float_array(phi_il, "phi_il", shape=(n_i, n_l))
    M_ll = _diag_modal_mass(modal_mass, n_l)
    if rigid is None:
        rig = w == 0
    else:
        rig = np.asarray(rigid)
        if rig.shape != (n_l,) or rig.dtype != bool:
            raise ValueError(f"rigid: expected a boolean mask of shape ({n_l},), got {rig.dtype} {rig.shape}")
        if np.any(w[rig] != 0):
            raise ValueError("rigid: modes marked rigid must have omega == 0")
        if np.any(w[~rig] == 0):
            raise ValueError("rigid: a mode with omega == 0 must be marked rigid")
    if tuning is not None:
        tun = ck.as_float_array(tuning, "tuning")
        if np.any(tun <= -1):
            raise ValueError("tuning: relative tunings must be > -1")
        ws = ws * (1.0 + tun[..., None])
        zs = np.broadcast_to(zs, ws.shape)

    a = mis.T @ phi  # (S, L) signed sqrt(m_sl)
    pp = np.sum(phi * phi, axis=0)  # |Φ_ℓ|²

    def quad(mat: np.ndarray) -> np.ndarray:
        return np.einsum("il,ij,jl->l", phi, mat, phi)

    res_l, k_l, c_l = quad(mres), quad(kii), quad(cii)
    # magnitudes of the SC interface stiffness / damping (a determinate k_ii is roundoff only)
    m_tot = np.linalg.norm(mres + mis @ mis.T)
    kscale = max(np.linalg.norm(kii), float(np.max(ws)) ** 2 * m_tot) * pp
    cscale = max(np.linalg.norm(cii), float(np.max(ws)) * m_tot * 1e-6) * pp
    for name, scale, val in (("k_ii", kscale, k_l), ("c_ii", cscale, c_l)):
        bad = (val < -1e-9 * scale) & ~(rig & (name == "k_ii"))
        if np.any(bad):
            l0 = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{name}: not positive semi-definite along LV mode {l0} (Φ_ℓi {name} Φ_iℓ = {val[l0]:.6g})")
    badr = rig & (np.abs(k_l) > 1e-6 * kscale)
    if np.any(badr):
        l0 = int(np.flatnonzero(badr)[0])
        raise ValueError(
            f"k_ii: resists rigid LV mode {l0} (Φ_ℓi k_ii Φ_iℓ = {k_l[l0]:.6g}, relative "
            f"{abs(k_l[l0]) / kscale[l0]:.3g}); the interface stiffness of a free SC must vanish for rigid-body motion"
        )
    k_l = np.where(rig, 0.0, np.maximum(k_l, 0.0))
    c_l = np.maximum(c_l, 0.0)
    M_sl = M_ll + res_l
    if np.any(M_sl <= 0):
        l0 = int(np.flatnonzero(M_sl <= 0)[0])
        raise ValueError(f"m_ii_res: gives M_sl = {M_sl[l0]:.6g} <= 0 for LV mode {l0}")
    ratio = np.sqrt(M_ll / M_sl)
    shape = ws.shape[:-1] + (n_s, n_l)

    def bc(x: np.ndarray) -> np.ndarray:
        return np.broadcast_to(x, shape)

    m_sl = a * a
    return PairParameters(
        m_sl=bc(m_sl),
        M_sl=bc(M_sl),
        mu_sl=bc(m_sl / M_sl),
        omega_l=bc(np.where(rig, 0.0, w * ratio)),
        xi_l=bc(np.where(rig, 0.0, z * ratio)),
        c_ll=bc(c_l / M_sl),
        k_ll=bc(k_l / M_sl),
        omega_s=bc(ws[..., None]),
        xi_s=bc(zs[..., None]),
        sqrt_m_sl=bc(a),
    )


def pair_parameters_from(spacecraft: Any, lv: Any, *, tuning: Any = None) -> PairParameters:
    """:func:`pair_parameters` from a :class:`Spacecraft` and a :class:`LaunchVehicle`.

    Uses the attributes ``m_ii_res, m_is, k_ii, c_ii, omega_s, zeta_s`` of ``spacecraft``
    and ``modal_mass, omega, zeta, phi_interface`` (and ``rigid`` if present) of ``lv``.
    """
    need = {"spacecraft": (spacecraft, ("m_ii_res", "m_is", "k_ii", "c_ii", "omega_s", "zeta_s")),
            "lv": (lv, ("modal_mass", "omega", "zeta", "phi_interface"))}
    for label, (obj, attrs) in need.items():
        missing = [x for x in attrs if not hasattr(obj, x)]
        if missing:
            raise TypeError(f"{label}: missing attribute(s) {', '.join(missing)}")
    sc = spacecraft
    return pair_parameters(sc.m_ii_res, sc.m_is, sc.k_ii, sc.c_ii, sc.omega_s, sc.zeta_s, lv.modal_mass, lv.omega,
                           lv.zeta, lv.phi_interface, tuning=tuning, rigid=getattr(lv, "rigid", None))


def rigid_principal_axes(modal_mass: Any, omega: Any, phi_il: Any, *, method: str = "auto"):
    """Re-express the rigid LV modes on coordinates with a diagonal rigid mass.

    Free-free rigid modes may be combined freely (``K_RR = C_RR = 0``), so
    ``Q_R = T_R Q'_R`` keeps Eq. 8 valid with ``M'_RR = T_Rᵀ M_RR T_R``.  The pairing of
    Eq. 14 needs ``M'_RR`` diagonal.

    Parameters
    ----------
    modal_mass : (L, L) array_like
        ``blockdiag(M_RR, I)``; elastic block diagonal, no rigid/elastic coupling.
    omega : (L,) array_like
        LV frequencies, rad/s (0 marks the rigid modes).
    phi_il : (Ī, L) array_like
        Interface mode shapes.
    method : {"auto", "cg", "eig"}
        ``"cg"`` (exactly 6 rigid modes ordered x, y, z, rx, ry, rz about a point):
        translate to the centre of mass (``T = [[I, −M_tt⁻¹M_tr], [0, I]]``), then
        principal translational and inertia axes: unit-consistent, the physical rigid
        modes.  ``"eig"``: orthonormal eigenvectors of ``M_RR`` (any R; depends on the
        length unit when translations and rotations are mixed).  ``"auto"``: "cg" if
        R = 6, else "eig".

    Returns
    -------
    modal_mass_p : (L, L) ndarray
        Diagonal modal mass in the new coordinates.
    phi_il_p : (Ī, L) ndarray
        ``Φ_iℓ T``.
    T : (L, L) ndarray
        ``Q = T Q'`` (identity on elastic modes); modal forces transform as ``Tᵀ F``,
        initial velocities as ``T⁻¹ Q̇``.
    """
    w = ck.vector(omega, "omega")
    n = w.shape[0]
    M = ck.symmetric(modal_mass, "modal_mass", n)
    phi = ck.as_float_array(phi_il, "phi_il", ndim=2)
    if phi.shape[1] != n:
        raise ValueError(f"phi_il: expected {n} columns, got {phi.shape[1]}")
    rig = w == 0
    el = ~rig
    scale = float(np.max(np.abs(M)))
    if rig.any() and el.any() and np.max(np.abs(M[np.ix_(rig, el)])) > 1e-10 * scale:
        raise ValueError("modal_mass: rigid and elastic modes are mass-coupled; free-free modes must be orthogonal")
    if el.sum() > 1:
        Mee = M[np.ix_(el, el)]
        if np.max(np.abs(Mee - np.diag(np.diag(Mee)))) > 1e-10 * scale:
            raise ValueError("modal_mass: elastic modes are mass-coupled")
    idx = np.flatnonzero(rig)
    R = idx.size
    T = np.eye(n)
    if R:
        Mrr = M[np.ix_(idx, idx)]
        ck.positive_definite(Mrr, "modal_mass (rigid block M_RR)")
        if method not in ("auto", "cg", "eig"):
            raise ValueError(f"method: expected 'auto', 'cg' or 'eig', got {method!r}")
        use = ("cg" if R == 6 else "eig") if method == "auto" else method
        if use == "cg":
            if R != 6:
                raise ValueError(f"method: 'cg' needs exactly 6 rigid modes, got {R}")
            Mtt, Mtr, Mrt = Mrr[:3, :3], Mrr[:3, 3:], Mrr[3:, :3]
            S = -np.linalg.solve(Mtt, Mtr)
            J = Mrr[3:, 3:] + Mrt @ S
            J = 0.5 * (J + J.T)

            def axes(A: np.ndarray) -> np.ndarray:
                if np.max(np.abs(A - np.diag(np.diag(A)))) <= 1e-14 * np.max(np.abs(A)):
                    return np.eye(A.shape[0])
                return np.linalg.eigh(A)[1]

            Vt, Vr = axes(Mtt), axes(J)
            TR = np.block([[Vt, S @ Vr], [np.zeros((3, 3)), Vr]])
        else:
            TR = np.linalg.eigh(Mrr)[1]
        T[np.ix_(idx, idx)] = TR
    Mp = T.T @ M @ T
    Mp = np.diag(np.diag(Mp))
    return Mp, phi @ T, T


# --------------------------------------------------------------------------- Eq. 17
class CoupledRoots(NamedTuple):
    """Non-dimensional coupled roots of each pair (Eq. 17); arrays of shape ``(..., S, L)``.

    ``Omega_*`` are in units of ω_s; ``omega_*``, ``sigma_*`` rad/s; ``beta``,
    ``theta``, ``rho_*`` per unit ``τ = ω_s t``.
    """

    Omega_e: np.ndarray  #: r = ω_e / ω_s
    Omega_0: np.ndarray  #: (Ω_ℓ + Ω_s)/2
    Delta_Omega: np.ndarray  #: Ω_s − Ω_ℓ
    Omega_l: np.ndarray  #: lower coupled frequency / ω_s
    Omega_s: np.ndarray  #: upper coupled frequency / ω_s
    u: np.ndarray  #: 1 − Ω_ℓ²
    v: np.ndarray  #: Ω_s² − 1  (u v = μ)
    omega_0l: np.ndarray  #: ω_s Ω_ℓ, rad/s
    omega_0s: np.ndarray  #: ω_s Ω_s, rad/s
    sigma_l: np.ndarray  #: ξ_0ℓ ω_0ℓ, 1/s
    sigma_s: np.ndarray  #: ξ_0s ω_0s, 1/s
    xi_0l: np.ndarray
    xi_0s: np.ndarray
    omega_bar_0l: np.ndarray  #: ω_0ℓ sqrt(1 − ξ_0ℓ²)
    omega_bar_0s: np.ndarray
    beta: np.ndarray  #: (σ_ℓ + σ_s)/(2ω_s)
    theta: np.ndarray  #: (σ_ℓ − σ_s)/(2ω_s)
    rho_l: np.ndarray  #: Ω_0 sqrt(1 − ξ_0²)   (Eq. 19)
    rho_s: np.ndarray  #: (ΔΩ/2) sqrt(1 − ξ_0²)


def coupled_roots(p: PairParameters) -> CoupledRoots:
    """Coupled frequencies and damping of each pair (Eq. 17, θ corrected).

    Undamped frequencies are exact; ``beta`` is exact (trace of the damping);
    ``theta``/``sigma_*``/``xi_0*`` are first order in the damping (light damping).
    μ is floored at :data:`MU_FLOOR`.  See the module docstring for the derivation.
    """
    mu = np.maximum(p.mu_sl, MU_FLOOR)
    ws = p.omega_s
    r2 = (p.omega_l**2 + p.k_ll) / ws**2
    r = np.sqrt(r2)
    sp = np.sqrt((r + 1.0) ** 2 + mu)
    sm = np.sqrt((r - 1.0) ** 2 + mu)
    g = r2 - 1.0 + mu
    D = np.sqrt(g * g + 4.0 * mu)
    pos = g > 0
    u = np.where(pos, 2.0 * mu / np.where(pos, D + g, 1.0), 0.5 * (D - g))  # 1 - Ω_ℓ², cancellation-free
    v = mu / u  # Ω_s² - 1 (u > 0 because μ > 0)
    Om_s = 0.5 * (sp + sm)
    Om_l = r / Om_s
    sig_e = p.xi_l * p.omega_l + 0.5 * p.c_ll
    sig_s0 = p.xi_s * ws
    beta = (sig_e + (1.0 + mu) * sig_s0) / (2.0 * ws)
    upv = sp * sm  # u + v = Ω_s² − Ω_ℓ² > 0
    sigma_l = (sig_e * u + sig_s0 * v * Om_l**4) / upv
    sigma_s = 2.0 * ws * beta - sigma_l
    theta = sigma_l / ws - beta
    w0l = ws * Om_l
    w0s = ws * Om_s
    xi_l0 = np.divide(sigma_l, w0l, out=np.zeros_like(sigma_l), where=w0l > 0)
    xi_s0 = sigma_s / w0s
    xi0 = 0.5 * (xi_l0 + xi_s0)
    q0 = np.sqrt(np.maximum(1.0 - xi0**2, 0.0))
    return CoupledRoots(
        Omega_e=r, Omega_0=0.5 * sp, Delta_Omega=sm, Omega_l=Om_l, Omega_s=Om_s, u=u, v=v,
        omega_0l=w0l, omega_0s=w0s, sigma_l=sigma_l, sigma_s=sigma_s, xi_0l=xi_l0, xi_0s=xi_s0,
        omega_bar_0l=w0l * np.sqrt(np.maximum(1.0 - xi_l0**2, 0.0)),
        omega_bar_0s=w0s * np.sqrt(np.maximum(1.0 - xi_s0**2, 0.0)),
        beta=beta, theta=theta, rho_l=0.5 * sp * q0, rho_s=0.5 * sm * q0,
    )


# --------------------------------------------------------------------------- matrices
def pair_matrices(p: PairParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Symmetric mass, damping and stiffness of Eq. 14 (corrected), each ``(..., S, L, 2, 2)``.

    ``M = [[1+μ, μ], [μ, μ]]``, ``C = diag(2ξ_ℓω_ℓ + c_ℓℓ, μ 2ξ_sω_s)``,
    ``K = diag(ω_ℓ² + k_ℓℓ, μ ω_s²)`` in X coordinates (true μ; singular at μ = 0).
    """
    mu = np.asarray(p.mu_sl)
    z = np.zeros(p.shape)
    M = np.stack([np.stack([1.0 + mu, mu], -1), np.stack([mu, mu], -1)], -2)
    C = np.stack([np.stack([2 * p.xi_l * p.omega_l + p.c_ll, z], -1),
                  np.stack([z, mu * 2 * p.xi_s * p.omega_s], -1)], -2)
    K = np.stack([np.stack([p.omega_l**2 + p.k_ll, z], -1), np.stack([z, mu * p.omega_s**2], -1)], -2)
    return M, C, K


def pair_state_matrix(p: PairParameters) -> np.ndarray:
    """First-order matrix ``A`` (``ẏ = A y``, ``y = [X_ℓ, X_s, Ẋ_ℓ, Ẋ_s]``) of Eq. 14, ``(..., 4, 4)``.

    Built from the s row divided by μ (``M⁻¹ = [[1, −μ], [−1, 1+μ]]``, det M = 1), μ
    floored at :data:`MU_FLOOR`.
    """
    mu = np.maximum(p.mu_sl, MU_FLOOR)
    we2 = p.omega_l**2 + p.k_ll
    ws2 = p.omega_s**2
    ce = 2 * p.xi_l * p.omega_l + p.c_ll
    cs = 2 * p.xi_s * p.omega_s
    A = np.zeros(p.shape + (4, 4))
    A[..., 0, 2] = 1.0
    A[..., 1, 3] = 1.0
    A[..., 2, 0] = -we2
    A[..., 2, 1] = mu * ws2
    A[..., 2, 2] = -ce
    A[..., 2, 3] = mu * cs
    A[..., 3, 0] = we2
    A[..., 3, 1] = -(1 + mu) * ws2
    A[..., 3, 2] = ce
    A[..., 3, 3] = -(1 + mu) * cs
    return A


# --------------------------------------------------------------------------- responses
def _pair_array(x: Any, name: str, shape: tuple) -> np.ndarray:
    arr = ck.as_float_array(x, name)
    try:
        return np.broadcast_to(arr, shape)
    except ValueError:
        raise ValueError(f"{name}: shape {arr.shape} does not broadcast to the pair shape {shape}") from None


def _times(t: Any) -> np.ndarray:
    tt = ck.as_float_array(t, "t", ndim=1)
    if np.any(tt < 0):
        raise ValueError("t: times must be >= 0 s (the response starts at t = 0)")
    return tt


def _damped_sine(sigma: np.ndarray, wbar: np.ndarray, t: np.ndarray, derivative: int) -> np.ndarray:
    """d^k/dt^k of ``e^{−σt} sin(ω̄t)/ω̄`` (finite at ω̄ = 0), shape ``sigma.shape + t.shape``."""
    s = sigma[..., None]
    w = wbar[..., None]
    e = np.exp(-s * t)
    sn = t * np.sinc(w * t / np.pi)  # sin(ω̄t)/ω̄
    if derivative == 0:
        return e * sn
    cs = np.cos(w * t)
    if derivative == 1:
        return e * (cs - s * sn)
    return e * ((s * s - w * w) * sn - 2 * s * cs)


def _derivative(derivative: int) -> int:
    if derivative not in (0, 1, 2):
        raise ValueError(f"derivative: expected 0, 1 or 2, got {derivative!r}")
    return int(derivative)


def response_eq16(p: PairParameters, v_0l: Any, t: Any, *, derivative: int = 0,
                  roots: CoupledRoots | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Explicit response of Eq. 16 to ``Ẋ_ℓ(0) = v_0ℓ``, ``Ẋ_s(0) = X(0) = 0``.

    ``X_ℓ = v_0ℓ/(Ω_s² − Ω_ℓ²) [Ω_s²(1−Ω_ℓ²) g_ℓ − Ω_ℓ²(1−Ω_s²) g_s]``,
    ``X_s = v_0ℓ Ω_ℓ²Ω_s²/(Ω_s² − Ω_ℓ²) [g_ℓ − g_s]``, ``g = e^{−σt} sin(ω̄t)/ω̄``
    (light-damping modal form: exact when undamped, O(ξ) error otherwise; see
    :func:`response_exact`).

    Parameters
    ----------
    p : PairParameters
    v_0l : array_like broadcastable to ``p.shape``
        Initial velocity ``Ẋ_ℓ(0) = M_sℓ Q̇_ℓ(0)`` (X units / s).
    t : (nt,) array_like
        Times >= 0, s.
    derivative : {0, 1, 2}
        Return X, Ẋ or Ẍ.

    Returns
    -------
    X_l, X_s : ndarray, shape ``p.shape + (nt,)``
        In X units (``Q_ℓ = X_ℓ/M_sℓ``, ``q_s = sqrt_m_sl X_s / M_sℓ``).
    """
    d = _derivative(derivative)
    R = coupled_roots(p) if roots is None else roots
    v0 = _pair_array(v_0l, "v_0l", p.shape)
    tt = _times(t)
    den = (R.Omega_s**2 - R.Omega_l**2)
    gl = _damped_sine(R.sigma_l, R.omega_bar_0l, tt, d)
    gs = _damped_sine(R.sigma_s, R.omega_bar_0s, tt, d)
    c = (v0 / den)[..., None]
    X_l = c * ((R.Omega_s**2 * R.u)[..., None] * gl + (R.Omega_l**2 * R.v)[..., None] * gs)
    X_s = c * (R.Omega_e**2)[..., None] * (gl - gs)
    return X_l, X_s


def response_d1d2(p: PairParameters, v_0l: Any, t: Any, *,
                  roots: CoupledRoots | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simplified response ``X_s ≈ v_0ℓ sqrt(ω_ℓ² + k_ℓℓ) [D_1(τ) + D_2(τ)]`` (Eqs. 18-19).

    ``D_1 = (ρ_s/ρ_ℓ − θτ)/(2ω_s²ρ_s) e^{−βτ} sin ρ_ℓτ cos ρ_sτ``,
    ``D_2 = −(ρ_ℓ/ρ_s − θτ)/(2ω_s²ρ_ℓ) e^{−βτ} cos ρ_ℓτ sin ρ_sτ``, ``τ = ω_s t``.

    Returns
    -------
    X_s : ndarray, ``p.shape + (nt,)``
        X units (velocity IC of Eq. 16).
    D_1, D_2 : ndarray, ``p.shape + (nt,)``
        s².
    """
    R = coupled_roots(p) if roots is None else roots
    v0 = _pair_array(v_0l, "v_0l", p.shape)
    tt = _times(t)
    ws = p.omega_s[..., None]
    tau = ws * tt
    rl, rs, th, be = (x[..., None] for x in (R.rho_l, R.rho_s, R.theta, R.beta))
    e = np.exp(-be * tau) / (2 * ws**2)
    sin_s_over = tau * np.sinc(rs * tau / np.pi)  # sin(ρ_sτ)/ρ_s
    D1 = (1.0 / rl) * e * np.sin(rl * tau) * np.cos(rs * tau) - th * tau * e * np.sin(rl * tau) * np.cos(rs * tau) / rs
    D2 = -(sin_s_over - th * tau * np.sin(rs * tau) / rl) * e * np.cos(rl * tau)
    return (v0 * p.omega_e)[..., None] * (D1 + D2), D1, D2


# numpy-only batched matrix exponential (Padé 13 with scaling and squaring, Higham 2005)
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0, 129060195264000.0,
           10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def _expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential of a stack ``(..., n, n)``."""
    b = _PADE13
    n = A.shape[-1]
    norm = np.max(np.sum(np.abs(A), axis=-2), axis=-1)
    s = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / _THETA13))).astype(int)
    As = A * (2.0 ** -s)[..., None, None]
    I = np.broadcast_to(np.eye(n), A.shape)
    A2 = As @ As
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = As @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I
    E = np.linalg.solve(V - U, V + U)
    for k in range(int(s.max()) if s.size else 0):
        sq = (s > k)[..., None, None]
        E = np.where(sq, E @ E, E)
    return E


def _initial_state(p: PairParameters, v_0l: Any, F_0l: Any) -> np.ndarray:
    if (v_0l is None) == (F_0l is None):
        raise ValueError("v_0l, F_0l: give exactly one initial condition (velocity v_0l or impulse F_0l)")
    y0 = np.zeros(p.shape + (4,))
    if v_0l is not None:
        y0[..., 2] = _pair_array(v_0l, "v_0l", p.shape)
    else:
        f = _pair_array(F_0l, "F_0l", p.shape)
        y0[..., 2] = f
        y0[..., 3] = -f
    return y0


def response_exact(p: PairParameters, t: Any, *, v_0l: Any = None, F_0l: Any = None,
                   derivative: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Exact damped response of the pair (Eq. 14) by the matrix exponential.

    Parameters
    ----------
    p : PairParameters
    t : (nt,) array_like
        Times >= 0, s.
    v_0l : array_like, optional
        Velocity initial condition of Eq. 16: ``Ẋ_ℓ(0) = v_0ℓ``, ``Ẋ_s(0) = 0``.
    F_0l : array_like, optional
        Impulse ``F_ℓ = F_0ℓ δ(t)`` (modal N s): ``Ẋ_ℓ(0+) = F_0ℓ``, ``Ẋ_s(0+) = −F_0ℓ``.
    derivative : {0, 1, 2}

    Returns
    -------
    X_l, X_s : ndarray, ``p.shape + (nt,)``
        X units (``Q_ℓ = X_ℓ/M_sℓ``, ``q_s = sqrt_m_sl X_s/M_sℓ``).
    """
    d = _derivative(derivative)
    tt = _times(t)
    A = pair_state_matrix(p)
    y0 = _initial_state(p, v_0l, F_0l)
    E = _expm(A[..., None, :, :] * tt[:, None, None])
    y = np.einsum("...tij,...j->...ti", E, y0)
    if d == 2:
        y = np.einsum("...ij,...tj->...ti", A, y)
        return y[..., 2], y[..., 3]
    return y[..., 2 * d], y[..., 2 * d + 1]


# --------------------------------------------------------------------------- bounds
class GmssBound(NamedTuple):
    """Bound on the SC modal response of each pair (Eqs. 20-23), arrays ``(..., S, L)``.

    Attributes
    ----------
    X_s, Xdd_s : ndarray
        Bounds on ``|X_s|`` (X units) and ``|Ẍ_s|`` (X units / s²).
    Q_sl, Qdd_sl : ndarray
        The same in q_s units: ``Q_sℓ = sqrt(μ/M_sℓ) X_s`` (kg^½ m), ``Q̈_sℓ`` (kg^½ m/s²).
    D_max : ndarray
        ``max(D_1max, D_2max)`` (Eq. 20), s².
    D1_max, D2_max, tau_1, tau_2 : ndarray or None
        Eq. 20 maxima and the roots τ̄ of Eq. 21 (None for Eq. 23).
    """

    X_s: np.ndarray
    Q_sl: np.ndarray
    Xdd_s: np.ndarray
    Qdd_sl: np.ndarray
    D_max: np.ndarray
    D1_max: np.ndarray | None
    D2_max: np.ndarray | None
    tau_1: np.ndarray | None
    tau_2: np.ndarray | None


def _first_max(b: np.ndarray, g: np.ndarray, tol: float = 1e-14,
               maxiter: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Smallest positive root x of ``(1 − bx) cos x = (b + g(1 − bx)) sin x`` (Eq. 21, x = ρτ̄).

    It is the first maximum of ``h(x) = (1 − bx) e^{−gx} sin x``.  With ``N = 1 − bx``,
    ``D = b + gN`` the root is the fixed point ``x = φ(x) = atan2(N, D)`` in (0, π) with
    ``N > 0``; ``φ' = −b²/(N² + D²) <= 0``, so ``H(x) = x − φ(x)`` is strictly increasing
    (``H' >= 1``), the root is unique and Newton's method on H, kept inside the bracket
    ``(0, x_hi)`` (``x_hi = 1/b`` for b > 0, else π), converges from ``x_0 = φ(0)``.
    All elements are solved at once.  Returns ``x`` and ``sin x``.
    """
    b, g = np.broadcast_arrays(np.asarray(b, float), np.asarray(g, float))
    shape = b.shape
    b = np.ascontiguousarray(b).ravel()
    g = np.ascontiguousarray(g).ravel()
    hi = np.full(b.shape, np.pi)
    np.divide(1.0, b, out=hi, where=b > 1.0 / np.pi)
    x = np.arctan2(1.0, b + g)  # φ(0), inside (0, hi)
    idx = None
    for it in range(maxiter):
        bb, gg, xx = (b, g, x) if idx is None else (b[idx], g[idx], x[idx])
        N = 1.0 - bb * xx
        D = bb + gg * N
        H = xx - np.arctan2(N, D)
        xn = xx - H / (1.0 + bb * bb / (N * N + D * D))
        hh = hi if idx is None else hi[idx]
        xn = np.where(xn >= hh, 0.5 * (xx + hh), np.where(xn <= 0, 0.5 * xx, xn))
        conv = np.abs(xn - xx) <= tol * xn
        if idx is None:
            x = xn
            if it >= 2:
                idx = np.flatnonzero(~conv)
        else:
            x[idx] = xn
            idx = idx[~conv]
        if idx is not None and idx.size == 0:
            break
    N = 1.0 - b * x
    D = b + g * N
    return x.reshape(shape), (N / np.hypot(N, D)).reshape(shape)  # sin x = N / |(N, D)| at the root


def gmss_bound(p: PairParameters, v_0l: Any, *, roots: CoupledRoots | None = None,
               theta: Any = None) -> GmssBound:
    """Bound ``Q_sℓ`` from the discrete maxima ``D_max`` (Eqs. 20-22, Eq. 22 corrected).

    ``D_1max = h_1(ρ_ℓτ̄_1)/(2ω_s²ρ_ℓ)``, ``h_1 = (1 − (ρ_ℓ/ρ_s)θτ) e^{−βτ} sin ρ_ℓτ``;
    ``D_2max = h_2(ρ_sτ̄_2)/(2ω_s²ρ_s)``, ``h_2 = (1 − (ρ_s/ρ_ℓ)θτ) e^{−βτ} sin ρ_sτ``
    (Eq. 20 rewritten), τ̄ the smallest positive roots of Eq. 21 (both solved
    vectorised).  ``X_s,max = v_0ℓ sqrt(ω_ℓ² + k_ℓℓ) D_max``; ``Q_sℓ = sqrt(μ/M_sℓ) X_s,max``.

    Accuracy (against :func:`exact_peak`, tests): an estimate, not a strict bound.  Near
    tuning (|r − 1| <= 0.1, μ <= 0.05) within [−0.5 %, +1.5 %] for ξ <= 0.005 and
    [−5.5 %, +1.3 %] for ξ <= 0.02; over 0.2 <= r <= 5, ξ <= 0.05 within [0.95, 1.17] of
    the exact peak.  The paper's conditions ξ_0² << 1 and |θ| < β are not sufficient: the
    θτ/ρ_s term of D_1 also needs ``|θ| << ΔΩ/2``; for nearly uncoupled (μ ~ 1e-7), nearly
    tuned pairs with unequal damping (e.g. interface damping c_ℓℓ) it over-estimates (up to
    ~20x seen in ``bench/bench_gmss.py``), while Eq. 23 stays within ~15 %.

    Parameters
    ----------
    p : PairParameters
    v_0l : array_like broadcastable to ``p.shape``
        ``Ẋ_ℓ(0)`` (X units / s), as in Eq. 16.
    roots : CoupledRoots, optional
        Precomputed :func:`coupled_roots`.
    theta : array_like, optional
        Override θ (e.g. 0 to compare with Eq. 23).
    """
    R = coupled_roots(p) if roots is None else roots
    v0 = _pair_array(v_0l, "v_0l", p.shape)
    th = R.theta if theta is None else _pair_array(theta, "theta", p.shape)
    ws2 = p.omega_s**2
    b1 = th / R.rho_s
    g1 = R.beta / R.rho_l
    x1, s1 = _first_max(b1, g1)
    D1 = (1 - b1 * x1) * np.exp(-g1 * x1) * s1 / (2 * ws2 * R.rho_l)
    b2 = th / R.rho_l
    g2 = R.beta / R.rho_s
    x2, s2 = _first_max(b2, g2)
    D2 = (1 - b2 * x2) * np.exp(-g2 * x2) * s2 / (2 * ws2 * R.rho_s)
    Dm = np.maximum(D1, D2)
    X_s = v0 * p.omega_e * Dm
    acc = ws2 * (R.rho_l**2 - R.rho_s**2)
    qf = p.q_per_X
    return GmssBound(X_s=X_s, Q_sl=qf * X_s, Xdd_s=acc * X_s, Qdd_sl=qf * acc * X_s, D_max=Dm, D1_max=D1,
                     D2_max=D2, tau_1=x1 / R.rho_l, tau_2=x2 / R.rho_s)


def gmss_bound_eq23(p: PairParameters, v_0l: Any, *, roots: CoupledRoots | None = None) -> GmssBound:
    """Closed-form bound of Eq. 23 (θ = 0, ξ_0² neglected), Eq. 22 correction applied.

    ``X_s,max = v_0ℓ sqrt(ω_ℓ² + k_ℓℓ) e^{−2αβ/ΔΩ} / (ω_s² sqrt(ΔΩ² + 4β²))``,
    ``α = atan(ΔΩ/2β)``; ``Q_sℓ = sqrt(μ/M_sℓ) X_s,max`` (q_s units);
    ``Ẍ_s,max = ω_0ℓ ω_0s X_s,max``.  ``tau_2`` = ``2α/ΔΩ`` (time of the maximum × ω_s).
    Exact sup of ``|X_s|`` for an undamped pair.
    """
    R = coupled_roots(p) if roots is None else roots
    v0 = _pair_array(v_0l, "v_0l", p.shape)
    dO, be = R.Delta_Omega, R.beta
    alpha = np.arctan2(dO, 2 * be)
    Dm = np.exp(-alpha * 2 * be / dO) / (p.omega_s**2 * np.sqrt(dO**2 + 4 * be**2))
    X_s = v0 * p.omega_e * Dm
    acc = R.omega_0l * R.omega_0s
    qf = p.q_per_X
    return GmssBound(X_s=X_s, Q_sl=qf * X_s, Xdd_s=acc * X_s, Qdd_sl=qf * acc * X_s, D_max=Dm, D1_max=None,
                     D2_max=None, tau_1=None, tau_2=2 * alpha / dO)


_BOUND_METHODS = {"eq22": gmss_bound, "eq23": gmss_bound_eq23}


def gmss_spectra(p: PairParameters, v_0l: Any, *, methods: tuple = ("eq22", "eq23"),
                 block_size: int = 32768) -> dict:
    """Eqs. 17 + 22 and/or 23 for all pairs, evaluated in cache-sized blocks of pairs.

    Same results as :func:`gmss_bound` / :func:`gmss_bound_eq23` on the whole arrays,
    but the temporaries stay small (the large-array form spends most of its time
    faulting in fresh memory).  Blocks are slices of the SC-mode axis.

    Parameters
    ----------
    p : PairParameters
    v_0l : array_like broadcastable to ``p.shape``
        ``Ẋ_ℓ(0)`` (X units / s).
    methods : tuple of {"eq22", "eq23"}
    block_size : int
        Approximate number of pairs per block.

    Returns
    -------
    dict
        ``{method: GmssBound}`` with full ``p.shape`` arrays.
    """
    methods = tuple(methods)
    if not methods or any(m not in _BOUND_METHODS for m in methods):
        raise ValueError(f"methods: expected a non-empty tuple from {tuple(_BOUND_METHODS)}, got {methods!r}")
    if int(block_size) != block_size or block_size < 1:
        raise ValueError(f"block_size: must be a positive integer, got {block_size!r}")
    shape = p.shape
    v0 = _pair_array(v_0l, "v_0l", shape)
    n_s, n_l = shape[-2], shape[-1]
    sb = max(1, int(block_size) // max(n_l, 1))
    out: dict = {}
    for lead in np.ndindex(*shape[:-2]):
        for s0 in range(0, n_s, sb):
            key = lead + (slice(s0, min(n_s, s0 + sb)),)
            sub = PairParameters(*(f[key] for f in p))
            R = coupled_roots(sub)
            for m in methods:
                res = _BOUND_METHODS[m](sub, v0[key], roots=R)
                if m not in out:
                    out[m] = {k: (None if val is None else np.empty(shape)) for k, val in res._asdict().items()}
                for k, val in res._asdict().items():
                    if val is not None:
                        out[m][k][key] = val
    return {m: GmssBound(**fields) for m, fields in out.items()}


class ResponseBounds(NamedTuple):
    """Bounds from the amplitudes of the two terms of Eq. 16, arrays ``(..., S, L)``.

    X units: ``X_l`` (X), ``Xdd_l`` (X/s²), ``X_s``, ``Xdd_s``.  Modal units for Eq. 26
    and the SC: ``Q_l = X_l/M_sℓ``, ``Qdd_l = Ẍ_ℓ/M_sℓ``, ``Q_s = sqrt(μ/M_sℓ) X_s``,
    ``Qdd_s`` likewise.
    """

    X_l: np.ndarray
    Xdd_l: np.ndarray
    X_s: np.ndarray
    Xdd_s: np.ndarray
    Q_l: np.ndarray
    Qdd_l: np.ndarray
    Q_s: np.ndarray
    Qdd_s: np.ndarray


def response_bounds(p: PairParameters, v_0l: Any, *, roots: CoupledRoots | None = None) -> ResponseBounds:
    """Upper bounds of ``|X_ℓ|, |Ẍ_ℓ|, |X_s|, |Ẍ_s|`` from Eq. 16 ("cos = 0 or 1", no decay).

    Each term ``A e^{−σt} sin(ω̄t)/ω̄`` is bounded by ``|A|/ω̄`` and its second
    derivative by ``|A| ω_0²/ω̄``; the two terms are added in absolute value.  This
    bounds Eq. 16 rigorously and equals the exact sup when undamped (for X_s it then
    coincides with Eq. 23).  The rigid-body drift ``v_0ℓ t`` of a rigid LV mode (Ω_ℓ = 0),
    which deforms nothing, is excluded from the X_ℓ bound.  Needed for Eq. 26:
    ``Q̄_ℓ = X_ℓ/M_sℓ``, ``Q̈_ℓ = Ẍ_ℓ/M_sℓ``.
    """
    R = coupled_roots(p) if roots is None else roots
    v0 = np.abs(_pair_array(v_0l, "v_0l", p.shape))
    den = R.Omega_s**2 - R.Omega_l**2
    ql = np.sqrt(np.maximum(1 - R.xi_0l**2, 0.0))
    qs = np.sqrt(np.maximum(1 - R.xi_0s**2, 0.0))
    ws = p.omega_s
    Al = R.Omega_s**2 * R.u
    Bs = R.Omega_l**2 * R.v
    rigid = R.Omega_l == 0
    # X_l: A_l/ω̄_0ℓ + B_s/ω̄_0s (drift excluded when Ω_ℓ = 0)
    Xl_l = np.divide(Al, ws * R.Omega_l * ql, out=np.zeros_like(Al), where=~rigid)
    X_l = v0 / den * (Xl_l + Bs / (ws * R.Omega_s * qs))
    Xdd_l = v0 / den * (Al * R.omega_0l / ql + Bs * R.omega_0s / qs)
    # X_s: Ω_ℓ²Ω_s²/ω̄_0ℓ = r Ω_s/(ω_s q) -- no division by Ω_ℓ
    r = R.Omega_e
    X_s = v0 / den * (r * R.Omega_s / (ws * ql) + r * R.Omega_l / (ws * qs))
    Xdd_s = v0 / den * r**2 * (R.omega_0l / ql + R.omega_0s / qs)
    qf = p.q_per_X
    return ResponseBounds(X_l=X_l, Xdd_l=Xdd_l, X_s=X_s, Xdd_s=Xdd_s, Q_l=X_l / p.M_sl, Qdd_l=Xdd_l / p.M_sl,
                          Q_s=qf * X_s, Qdd_s=qf * Xdd_s)


# --------------------------------------------------------------------------- exact peak
class ExactPeak(NamedTuple):
    """Exact peak of one response quantity of each pair, arrays ``(..., S, L)``.

    Attributes
    ----------
    value : ndarray
        ``max_t |quantity(t)|`` in X units.
    q_value : ndarray
        The same in modal units (``q_s``/``q̈_s`` for X_s/Xdd_s, ``Q_ℓ``/``Q̈_ℓ`` for X_l/Xdd_l).
    time : ndarray
        Time of the peak, s.
    converged : ndarray of bool
        True where an energy bound proves that no later time exceeds ``value``
        (False: the window of ``max_cycles`` ended first).
    """

    value: np.ndarray
    q_value: np.ndarray
    time: np.ndarray
    converged: np.ndarray


_QUANTITIES = ("X_l", "X_s", "Xdd_l", "Xdd_s")


def exact_peak(p: PairParameters, *, v_0l: Any = None, F_0l: Any = None, quantity: str = "X_s",
               points_per_cycle: int = 24, max_cycles: float = 4000.0, chunk: int = 64,
               n_candidates: int = 3, block: int = 4096) -> ExactPeak:
    """Exact ``max_t |X(t)|`` of the damped pair (third method, against Eqs. 22-23).

    The exact state ``y(t) = e^{At} y_0`` (:func:`pair_state_matrix`) is sampled at
    ``points_per_cycle`` points per period of the faster coupled mode, in chunks; the
    best ``n_candidates`` sampled local maxima are refined by Newton's method on
    ``d|x|/dt = 0`` with exact re-evaluation.  Sampling of a pair stops once the
    energy bound ``|g·y(t')| <= sqrt(2 E(t) gᵀW⁺g)`` (``E`` the non-increasing energy
    of Eq. 14, less the conserved rigid-body part for rigid undamped LV modes) falls
    below the running peak, which certifies the maximum over all later times.

    Parameters
    ----------
    p : PairParameters
    v_0l, F_0l : array_like
        Exactly one: velocity IC of Eq. 16 or impulse (see :func:`response_exact`).
    quantity : {"X_s", "X_l", "Xdd_s", "Xdd_l"}
    points_per_cycle, max_cycles, chunk, n_candidates, block : int
        Sampling density, window cap (cycles of the faster mode), samples per chunk,
        refined candidates, pairs processed together.

    Returns
    -------
    ExactPeak
        ``value = inf`` for X_l of a rigid, undamped LV mode with a net drift.
    """
    if quantity not in _QUANTITIES:
        raise ValueError(f"quantity: expected one of {_QUANTITIES}, got {quantity!r}")
    for name, val in (("points_per_cycle", points_per_cycle), ("chunk", chunk), ("n_candidates", n_candidates),
                      ("block", block)):
        if int(val) != val or val < 1:
            raise ValueError(f"{name}: must be a positive integer, got {val!r}")
    if points_per_cycle < 8:
        raise ValueError("points_per_cycle: must be >= 8")
    ck.positive_scalar(max_cycles, "max_cycles")
    shape = p.shape
    y0 = _initial_state(p, v_0l, F_0l).reshape(-1, 4)
    A = pair_state_matrix(p).reshape(-1, 4, 4)
    R = coupled_roots(p)
    mu = np.maximum(p.mu_sl, MU_FLOOR).ravel()
    we2 = (p.omega_l**2 + p.k_ll).ravel()
    ws = p.omega_s.ravel()
    ce = (2 * p.xi_l * p.omega_l + p.c_ll).ravel()
    cs = (2 * p.xi_s * p.omega_s).ravel()
    w_fast = np.maximum(R.omega_0s.ravel(), ws)
    N = y0.shape[0]
    qi = _QUANTITIES.index(quantity)
    g = np.zeros((N, 4))
    if quantity == "X_l":
        g[:, 0] = 1.0
    elif quantity == "X_s":
        g[:, 1] = 1.0
    else:
        g = A[:, 2 if quantity == "Xdd_l" else 3, :].copy()
    # symmetric energy matrices (X coordinates): M = [[1+μ, μ], [μ, μ]], K = diag(ω_e², μω_s²)
    Ms = np.empty((N, 2, 2))
    Ms[:, 0, 0] = 1 + mu
    Ms[:, 0, 1] = Ms[:, 1, 0] = Ms[:, 1, 1] = mu
    Minv = np.empty((N, 2, 2))
    Minv[:, 0, 0] = 1.0
    Minv[:, 0, 1] = Minv[:, 1, 0] = -1.0
    Minv[:, 1, 1] = (1 + mu) / mu
    Kd = np.stack([we2, mu * ws**2], -1)
    Cs = np.zeros((N, 2, 2))
    Cs[:, 0, 0] = ce
    Cs[:, 1, 1] = mu * cs
    if qi == 0:
        dual = np.divide(1.0, we2, out=np.full(N, np.inf), where=we2 > 0)
    elif qi == 1:
        dual = 1.0 / Kd[:, 1]
    else:
        i = 0 if qi == 2 else 1
        mi = Minv[:, :, i]  # M⁻¹ e_i
        dual = np.einsum("nj,nj->n", mi, Kd * mi)
        cm = np.einsum("njk,nk->nj", Cs, mi)
        dual += np.einsum("nj,njk,nk->n", cm, Minv, cm)
    drift = (we2 == 0) & (ce == 0)
    dt = 2 * np.pi / (w_fast * points_per_cycle)
    n_chunks = int(np.ceil(max_cycles * points_per_cycle / chunk))
    value = np.zeros(N)
    time = np.zeros(N)
    conv = np.zeros(N, bool)
    inf = np.zeros(N, bool)
    if qi == 0:  # X_l of a rigid, undamped LV mode with net momentum drifts without bound
        p_mom = (1 + mu) * y0[:, 2] + mu * y0[:, 3]
        inf = drift & (p_mom != 0)
        value[inf] = np.inf
        conv[inf] = True
    todo = np.flatnonzero(~inf)
    for b0 in range(0, todo.size, block):
        sl = todo[b0:b0 + block]
        val, tim, cv = _peak_block(A[sl], y0[sl], g[sl], dt[sl], Ms[sl], Kd[sl], dual[sl], mu[sl], drift[sl],
                                   n_chunks, chunk, n_candidates)
        value[sl], time[sl], conv[sl] = val, tim, cv
    value = value.reshape(shape)
    qf = p.q_per_X if qi in (1, 3) else 1.0 / p.M_sl
    with np.errstate(invalid="ignore"):
        qv = np.where(qf == 0, 0.0, qf * value)
    return ExactPeak(value=value, q_value=qv, time=time.reshape(shape), converged=conv.reshape(shape))


def _peak_block(A, y0, g, dt, Ms, Kd, dual, mu, drift, n_chunks, K, n_cand):
    N = A.shape[0]
    E = _expm(A * dt[:, None, None])
    P = np.empty((N, K, 4, 4))
    P[:, 0] = E
    for k in range(1, K):
        P[:, k] = P[:, k - 1] @ E
    y = y0.copy()
    runmax = np.abs(np.einsum("ni,ni->n", g, y0))
    cand_v = np.full((N, n_cand), -1.0)
    cand_i = np.zeros((N, n_cand), np.int64)
    tail = np.zeros((N, 2))  # |f| at samples -1, 0 of the current chunk start (sample 0 = t_base)
    tail[:, 1] = runmax
    tail[:, 0] = -1.0
    conv = np.zeros(N, bool)
    act = np.arange(N)
    base = 0
    for _ in range(n_chunks):
        Y = np.einsum("nkij,nj->nki", P[act], y[act])
        f = np.abs(np.einsum("nki,ni->nk", Y, g[act]))
        seq = np.concatenate([tail[act], f], axis=1)  # samples base-1 .. base+K
        mid = seq[:, 1:-1]
        loc = (mid >= seq[:, :-2]) & (mid >= seq[:, 2:]) & (mid > 0)
        vals = np.where(loc, mid, -1.0)  # samples base .. base+K-1
        m = min(n_cand, vals.shape[1])
        top = np.argpartition(-vals, m - 1, axis=1)[:, :m]
        tv = np.take_along_axis(vals, top, 1)
        allv = np.concatenate([cand_v[act], tv], 1)
        alli = np.concatenate([cand_i[act], base + top], 1)
        best = np.argpartition(-allv, n_cand - 1, axis=1)[:, :n_cand]
        cand_v[act] = np.take_along_axis(allv, best, 1)
        cand_i[act] = np.take_along_axis(alli, best, 1)
        runmax[act] = np.maximum(runmax[act], f.max(axis=1))
        tail[act] = seq[:, -2:]
        y[act] = Y[:, -1]
        base += K
        # certification: energy bound at the chunk end
        ya = y[act]
        X, V = ya[:, :2], ya[:, 2:]
        En = 0.5 * (np.einsum("ni,nij,nj->n", V, Ms[act], V) + np.einsum("ni,ni->n", Kd[act], X * X))
        pm = (1 + mu[act]) * V[:, 0] + mu[act] * V[:, 1]
        En = np.where(drift[act], En - pm * pm / (2 * (1 + mu[act])), En)
        da = dual[act]
        bound = np.where(np.isinf(da), np.inf, np.sqrt(2 * np.maximum(En, 0.0) * np.where(np.isinf(da), 0.0, da)))
        done = bound <= runmax[act]
        conv[act[done]] = True
        act = act[~done]
        if act.size == 0:
            break
    # refine the candidates by Newton on the derivative, with exact re-evaluation
    tc = cand_i * dt[:, None]
    valid = cand_v >= 0
    Ac = np.broadcast_to(A[:, None], (N, n_cand, 4, 4))
    yc = np.einsum("nkij,nj->nki", _expm(Ac * tc[..., None, None]), y0)
    gA = np.einsum("ni,nij->nj", g, A)
    gAA = np.einsum("nj,njk->nk", gA, A)
    delta = np.zeros_like(tc)
    for _ in range(6):
        yd = np.einsum("nkij,nkj->nki", _expm(Ac * delta[..., None, None]), yc)
        f1 = np.einsum("nj,nkj->nk", gA, yd)
        f2 = np.einsum("nj,nkj->nk", gAA, yd)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(f2 != 0, -f1 / f2, 0.0)
        step = np.clip(np.nan_to_num(step), -dt[:, None], dt[:, None])
        delta = np.clip(delta + step, -tc, None)
    yd = np.einsum("nkij,nkj->nki", _expm(Ac * delta[..., None, None]), yc)
    fv = np.abs(np.einsum("nj,nkj->nk", g, yd))
    fv = np.where(valid, np.maximum(fv, cand_v), -1.0)
    k = np.argmax(fv, axis=1)
    rows = np.arange(N)
    value = fv[rows, k]
    time = (tc + delta)[rows, k]
    # the sampled running max can only be above the refined one if no candidate was valid
    low = value < runmax
    value = np.where(low, runmax, value)
    time = np.where(low & ~valid[rows, k], 0.0, time)
    return value, time, conv
