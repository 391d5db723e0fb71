"""Spacecraft substructure in interface modes + fixed-interface normal modes (Eqs. 1-7).

The spacecraft (SC) is described, as in the paper, by

* ``Ī`` *interface modes* φ_ai: a unit displacement at one interface DOF with the
  other ``Ī - 1`` interface DOFs held (φ_iI = I) and the interior free to follow
  statically (for a physical model: the Craig-Bampton constraint modes
  ``[I; -K_oo⁻¹ K_oi]``).  They are combinations of rigid-body and constraint modes;
  for a statically determinate interface (``Ī = 6``) they are the rigid-body modes and
  ``k_ii = 0``, for an indeterminate one ``k_ii`` has rank ``Ī - 6``.
* ``S`` mass-normalised *fixed-interface normal modes* φ_as with circular
  frequencies ω_s and modal damping ζ_s.

Modal matrices (Eq. 2): ``m_ii = φ_ia m_aa φ_ai``, ``m_is = φ_ia m_aa φ_as``,
``k_ii = φ_ia k_aa φ_ai``, ``c_ii = φ_ia c_aa φ_ai``; with Eq. 3 the SC equation is

    [m_ii m_is; m_si I] q̈ + [c_ii 0; 0 2ζω] q̇ + [k_ii 0; 0 ω²] q = [F_I; 0].

Residual mass (Eqs. 4-6).  ``m_ii`` here is always the *full* interface-mode mass of
Eq. 2.  Each kept mode carries the effective mass ``m_ii^s = m_is m_si`` (Eq. 4); the
kept modes together carry ``Σ_{s≤S} m_ii^s`` and the truncated ones the residual
``(m_ii)_res = m_ii - Σ_{s≤S} m_ii^s`` (Eq. 6).  The paper's "augment m_ii by
(m_ii)_res" (its m_ii meaning the kept-mode part) is therefore the full ``m_ii``: the
coupled model keeps the exact SC total mass for any truncation, and the GMSS mode
pairs add ``(m_ii)_res`` to the launch-vehicle mass (Eq. 15).

Units: SI throughout (kg, N/m, N s/m, rad/s); rotational DOFs in rad with kg m² and
N m/rad.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np
import scipy.linalg as sla

from . import _checks as ck
from .rigid import rigid_body_modes


def _psd_roundoff(k_ii: np.ndarray, scale: float, rtol: float = 1e-10) -> np.ndarray:
    """k_ii = Φ_ia K Φ_ai of a positive semi-definite K, with its round-off eigenvalues of either sign set to zero.

    Φ_ia K Φ_ai is positive semi-definite whenever K is, so an eigenvalue below zero is cancellation; its size is
    set by K and the interface modes, ``scale = λ_max(K) ||Φ_ai||₂²``, not by k_ii itself (which is pure round-off
    on a determinate interface: a tall beam stick gave eigenvalues -0.82..0.86 with λ_max(K) ||Φ_ai||² = 4.9e16,
    rejected by the relative check of :meth:`Spacecraft._build`).  Only when that relative check would fail are
    the eigenvalues with |λ| <= ``rtol`` scale (``rtol`` as the stiffness check) zeroed; otherwise k_ii is
    returned as it is.
    """
    if k_ii.size == 0:
        return k_ii
    w, V = np.linalg.eigh(k_ii)
    if w[0] >= -1e-9 * max(float(np.max(np.abs(w))), np.finfo(float).tiny):
        return k_ii
    w = np.where(np.abs(w) <= rtol * scale, 0.0, w)
    out = (V * w) @ V.T
    return 0.5 * (out + out.T)


def _normalise_signs(phi: np.ndarray) -> np.ndarray:
    """Make the largest-magnitude entry of each column positive (ties: lowest index)."""
    if phi.size == 0:
        return phi
    idx = np.argmax(np.abs(phi), axis=0)
    sgn = np.sign(phi[idx, np.arange(phi.shape[1])])
    sgn[sgn == 0] = 1.0
    return phi * sgn


@dataclass(frozen=True, eq=False)
class Spacecraft:
    """A spacecraft in the interface-mode / fixed-interface-mode form of Eq. 3.

    Build it with :meth:`from_physical` (mass and stiffness over physical DOFs) or
    :meth:`from_craig_bampton` (the matrices a spacecraft provider delivers).

    Attributes
    ----------
    m_ii : (Ī, Ī) ndarray
        Full interface-mode mass (Eq. 2), kg (kg m, kg m² for rotations).
    m_is : (Ī, S) ndarray
        Mass coupling between interface and kept normal modes (Eq. 2).
    k_ii : (Ī, Ī) ndarray
        Interface-mode stiffness (Eq. 2), N/m; zero for a determinate interface.
    c_ii : (Ī, Ī) ndarray
        Interface-mode damping (Eq. 2-3), N s/m.
    omega_s : (S,) ndarray
        Fixed-interface circular frequencies, rad/s, ascending.
    zeta_s : (S,) ndarray
        Fixed-interface modal damping ratios (fraction of critical).
    m_ii_res : (Ī, Ī) ndarray
        Residual mass of the truncated modes (Eq. 6).
    phi_ai : (n_out, Ī) ndarray
        Interface modes at the output DOFs (Eq. 30).
    phi_as : (n_out, S) ndarray
        Mass-normalised fixed-interface modes at the output DOFs (Eq. 30).
    labels : tuple of str
        Names of the output DOFs.
    interface_labels : tuple of str
        Names of the interface DOFs.
    interface_coords, interface_components : ndarray or None
        Geometry of the interface DOFs (m; component codes 0..5) for Eq. 7.
    member_coefficients : (n_members, n_out) ndarray or None
        Force coefficients C_ba (Eq. 33), N/m: member load b per unit displacement of
        output DOF a.
    member_labels : tuple of str
        Names of the member load components.
    """

    m_ii: np.ndarray
    m_is: np.ndarray
    k_ii: np.ndarray
    c_ii: np.ndarray
    omega_s: np.ndarray
    zeta_s: np.ndarray
    m_ii_res: np.ndarray
    phi_ai: np.ndarray
    phi_as: np.ndarray
    labels: tuple = ()
    interface_labels: tuple = ()
    interface_coords: np.ndarray | None = None
    interface_components: np.ndarray | None = None
    member_coefficients: np.ndarray | None = None
    member_labels: tuple = ()
    name: str = "spacecraft"
    #: Number of fixed-interface modes of the full model (S̄), when known.
    n_modes_full: int | None = None
    physical: dict | None = field(default=None, repr=False)
    #: Unit of each member load ("N" or "N m"), when the model file says (() otherwise).
    member_units: tuple = ()

    # ------------------------------------------------------------------ sizes
    @property
    def n_interface(self) -> int:
        """Ī, the number of interface DOFs (= interface modes)."""
        return self.m_ii.shape[0]

    @property
    def n_modes(self) -> int:
        """S, the number of kept fixed-interface normal modes."""
        return self.omega_s.shape[0]

    @property
    def n_out(self) -> int:
        """Number of output DOFs (rows of ``phi_ai`` / ``phi_as``)."""
        return self.phi_ai.shape[0]

    @property
    def m_si(self) -> np.ndarray:
        """Transpose of ``m_is``."""
        return self.m_is.T

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Fixed-interface natural frequencies, Hz."""
        return self.omega_s / (2 * np.pi)

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_physical(
        cls,
        mass: Any,
        stiffness: Any,
        interface: Sequence[int],
        *,
        zeta: Any = 0.01,
        n_modes: int | None = None,
        c_ii: Any = None,
        labels: Sequence[str] | None = None,
        interface_coords: Any = None,
        interface_components: Sequence[int] | None = None,
        member_coefficients: Any = None,
        member_labels: Sequence[str] | None = None,
        name: str = "spacecraft",
    ) -> "Spacecraft":
        """Interface and fixed-interface modes of a physical model (Eqs. 2-6).

        Parameters
        ----------
        mass, stiffness : (n, n) array_like
            Physical mass (kg) and stiffness (N/m) over the spacecraft's DOFs.  The
            mass may be singular at interface DOFs (massless interface nodes) but
            its interior partition must be positive definite.
        interface : sequence of int
            Indices of the Ī interface DOFs, in the order the launch vehicle's
            ``phi_interface`` rows use.
        zeta : float or (S,) array_like
            Fixed-interface modal damping ratio(s).
        n_modes : int, optional
            Keep the ``n_modes`` lowest fixed-interface modes (default: all S̄); the
            rest becomes residual mass (Eq. 6).
        c_ii : (Ī, Ī) array_like, optional
            Interface-mode damping (Eq. 2), N s/m; default zero.
        labels : sequence of str, optional
            Names of the n physical DOFs (default ``"dof<k>"``).
        interface_coords, interface_components : optional
            Node coordinates (Ī, 3) in m and component codes (Ī,) 0..5 of the
            interface DOFs, for the 6x6 rigid-mass equivalents of Eq. 7.
        member_coefficients : (n_members, n) array_like, optional
            Force coefficients C_ba (Eq. 33) over the physical DOFs.
        member_labels : sequence of str, optional
            Names of the member load components.

        Returns
        -------
        Spacecraft
            Output DOFs are all n physical DOFs in the given order.
        """
        M = ck.symmetric(mass, "mass")
        n = M.shape[0]
        K = ck.symmetric(stiffness, "stiffness", n)
        ck.positive_definite(M, "mass", semi=True)
        w_K = ck.positive_definite(K, "stiffness", semi=True)
        i_dofs = ck.index_array(interface, "interface", n)
        o_dofs = np.setdiff1d(np.arange(n), i_dofs)
        if o_dofs.size == 0:
            raise ValueError("interface: every DOF is an interface DOF; the spacecraft has no interior")
        M_oo = M[np.ix_(o_dofs, o_dofs)]
        K_oo = K[np.ix_(o_dofs, o_dofs)]
        try:
            ck.positive_definite(M_oo, "mass (interior partition)")
        except ValueError as exc:
            raise ValueError(f"{exc}: massless interior DOFs must be condensed out before modal analysis") from None
        try:
            ck.positive_definite(K_oo, "stiffness (interior partition)", rtol=1e-13)
            cho = sla.cho_factor(K_oo)
        except (ValueError, np.linalg.LinAlgError):
            raise ValueError(
                "stiffness: interior partition K_oo is singular: the spacecraft is not restrained by its "
                "interface DOFs (a mechanism or an unrestrained rigid-body motion with the interface held)"
            ) from None
        # interface (constraint) modes: unit displacement at each interface DOF, others held
        psi_o = -sla.cho_solve(cho, K[np.ix_(o_dofs, i_dofs)])
        n_i = i_dofs.size
        phi_ai = np.zeros((n, n_i))
        phi_ai[i_dofs, np.arange(n_i)] = 1.0
        phi_ai[o_dofs, :] = psi_o
        # fixed-interface normal modes, mass normalised
        w2, vec = sla.eigh(K_oo, M_oo)
        s_full = w2.size
        keep = s_full if n_modes is None else int(n_modes)
        if not 0 <= keep <= s_full:
            raise ValueError(f"n_modes: must be between 0 and {s_full} (interior DOFs), got {n_modes}")
        vec = _normalise_signs(vec[:, :keep])
        omega = np.sqrt(np.maximum(w2[:keep], 0.0))
        phi_as = np.zeros((n, keep))
        phi_as[o_dofs, :] = vec
        m_ii = phi_ai.T @ M @ phi_ai
        m_is = phi_ai.T @ M @ phi_as
        k_ii = phi_ai.T @ K @ phi_ai
        m_ii = 0.5 * (m_ii + m_ii.T)
        k_ii = 0.5 * (k_ii + k_ii.T)
        # roundoff: k_ii of a determinate interface is zero up to cancellation
        k_ii[np.abs(k_ii) < 1e-13 * max(float(np.max(np.abs(K))), 1e-300)] = 0.0
        k_ii = _psd_roundoff(k_ii, float(np.max(np.abs(w_K))) * float(np.linalg.norm(phi_ai, 2)) ** 2)
        lab = tuple(labels) if labels is not None else tuple(f"dof{k}" for k in range(n))
        if len(lab) != n:
            raise ValueError(f"labels: expected {n} names (one per physical DOF), got {len(lab)}")
        C_ba = None
        if member_coefficients is not None:
            C_ba = ck.as_float_array(member_coefficients, "member_coefficients", ndim=2)
            if C_ba.shape[1] != n:
                raise ValueError(f"member_coefficients: expected {n} columns (physical DOFs), got {C_ba.shape[1]}")
        return cls._build(
            m_ii=m_ii, m_is=m_is, k_ii=k_ii, omega_s=omega, zeta_s=zeta, c_ii=c_ii, m_ii_res=None,
            phi_ai=phi_ai, phi_as=phi_as, labels=lab,
            interface_labels=tuple(lab[k] for k in i_dofs),
            interface_coords=interface_coords, interface_components=interface_components,
            member_coefficients=C_ba, member_labels=member_labels, name=name, n_modes_full=s_full,
            physical={"mass": M, "stiffness": K, "interface": i_dofs},
        )

    @classmethod
    def from_craig_bampton(
        cls,
        m_ii: Any,
        m_is: Any,
        k_ii: Any,
        omega_s: Any,
        zeta_s: Any,
        *,
        c_ii: Any = None,
        phi_ai: Any = None,
        phi_as: Any = None,
        m_ii_res: Any = None,
        labels: Sequence[str] | None = None,
        interface_labels: Sequence[str] | None = None,
        interface_coords: Any = None,
        interface_components: Sequence[int] | None = None,
        member_coefficients: Any = None,
        member_labels: Sequence[str] | None = None,
        name: str = "spacecraft",
    ) -> "Spacecraft":
        """A spacecraft from delivered Craig-Bampton matrices.

        Parameters
        ----------
        m_ii : (Ī, Ī) array_like
            Full interface (boundary) mass M_bb of the Craig-Bampton model, kg.
        m_is : (Ī, S) array_like
            Boundary/modal mass coupling M_bq (Eq. 2).
        k_ii : (Ī, Ī) array_like
            Boundary stiffness K_bb (zero for a determinate interface), N/m.
        omega_s : (S,) array_like
            Fixed-interface circular frequencies, rad/s.
        zeta_s : float or (S,) array_like
            Modal damping ratios.
        c_ii : (Ī, Ī) array_like, optional
            Boundary damping, N s/m (default zero).
        phi_ai, phi_as : (n_out, Ī), (n_out, S) array_like, optional
            Data-recovery mode shapes (output transformation matrix partitions) at
            the output DOFs (default: the interface DOFs themselves, ``phi_ai = I``).
        m_ii_res : (Ī, Ī) array_like, optional
            Residual mass; default ``m_ii - m_is m_si`` (Eq. 6).
        """
        m_ii_a = ck.symmetric(m_ii, "m_ii")
        n_i = m_ii_a.shape[0]
        m_is_a = ck.as_float_array(m_is, "m_is", ndim=2)
        if m_is_a.shape[0] != n_i:
            raise ValueError(f"m_is: expected {n_i} rows (interface DOFs of m_ii), got {m_is_a.shape[0]}")
        s = m_is_a.shape[1]
        omega = ck.vector(omega_s, "omega_s", s)
        if np.any(omega <= 0):
            raise ValueError("omega_s: fixed-interface frequencies must be > 0 rad/s")
        if phi_ai is None:
            phi_ai_a = np.eye(n_i)
        else:
            phi_ai_a = ck.as_float_array(phi_ai, "phi_ai", ndim=2)
            if phi_ai_a.shape[1] != n_i:
                raise ValueError(f"phi_ai: expected {n_i} columns (interface modes), got {phi_ai_a.shape[1]}")
        n_out = phi_ai_a.shape[0]
        if phi_as is None:
            if phi_ai is not None:
                raise ValueError("phi_as: required when phi_ai is given (mode shapes at the same output DOFs)")
            phi_as_a = np.zeros((n_i, s))
        else:
            phi_as_a = ck.as_float_array(phi_as, "phi_as", shape=(n_out, s))
        order = np.argsort(omega, kind="stable")
        lab = tuple(labels) if labels is not None else tuple(f"out{k}" for k in range(n_out))
        if len(lab) != n_out:
            raise ValueError(f"labels: expected {n_out} names (output DOFs), got {len(lab)}")
        ilab = tuple(interface_labels) if interface_labels is not None else tuple(f"i{k}" for k in range(n_i))
        if len(ilab) != n_i:
            raise ValueError(f"interface_labels: expected {n_i} names, got {len(ilab)}")
        C_ba = None
        if member_coefficients is not None:
            C_ba = ck.as_float_array(member_coefficients, "member_coefficients", ndim=2)
            if C_ba.shape[1] != n_out:
                raise ValueError(f"member_coefficients: expected {n_out} columns (output DOFs), got {C_ba.shape[1]}")
        zeta_arr = ck.vector(zeta_s, "zeta_s", s)[order]
        return cls._build(
            m_ii=m_ii_a, m_is=m_is_a[:, order], k_ii=ck.symmetric(k_ii, "k_ii", n_i), omega_s=omega[order],
            zeta_s=zeta_arr, c_ii=c_ii, m_ii_res=m_ii_res, phi_ai=phi_ai_a, phi_as=phi_as_a[:, order],
            labels=lab, interface_labels=ilab, interface_coords=interface_coords,
            interface_components=interface_components, member_coefficients=C_ba,
            member_labels=member_labels, name=name, n_modes_full=None, physical=None,
        )

    @classmethod
    def _build(cls, *, m_ii, m_is, k_ii, omega_s, zeta_s, c_ii, m_ii_res, phi_ai, phi_as, labels,
               interface_labels, interface_coords, interface_components, member_coefficients,
               member_labels, name, n_modes_full, physical) -> "Spacecraft":
        n_i = m_ii.shape[0]
        s = omega_s.shape[0]
        ck.positive_definite(k_ii, "k_ii", semi=True, rtol=1e-9)
        ck.positive_definite(m_ii, "m_ii", semi=True)
        zeta_arr = ck.vector(zeta_s, "zeta", s)
        if np.any(zeta_arr < 0) or np.any(zeta_arr >= 1):
            raise ValueError("zeta: modal damping ratios must be in [0, 1)")
        c = np.zeros((n_i, n_i)) if c_ii is None else ck.symmetric(c_ii, "c_ii", n_i)
        ck.positive_definite(c, "c_ii", semi=True, rtol=1e-9)
        kept = m_is @ m_is.T
        if m_ii_res is None:
            res = m_ii - kept
        else:
            res = ck.symmetric(m_ii_res, "m_ii_res", n_i)
        res = 0.5 * (res + res.T)
        # the full coupled mass [m_ii m_is; m_si I] must be positive semi-definite: m_ii - m_is m_si >= 0
        scale = max(float(np.max(np.abs(m_ii))), 1e-300)
        w = np.linalg.eigvalsh(m_ii - kept) if n_i else np.zeros(0)
        if w.size and w[0] < -1e-8 * scale:
            raise ValueError(
                f"m_is: effective masses of the kept modes exceed m_ii (m_ii - m_is m_si has eigenvalue {w[0]:.4g}); "
                "m_ii must be the full interface mass (Eq. 2)"
            )
        coords = comps = None
        if interface_coords is not None or interface_components is not None:
            if interface_coords is None or interface_components is None:
                raise ValueError("interface_coords and interface_components must be given together")
            coords = ck.as_float_array(interface_coords, "interface_coords", shape=(n_i, 3))
            comps = np.asarray(interface_components)
            rigid_body_modes(coords, comps)  # validates codes and length
        mlab = tuple(member_labels) if member_labels is not None else (
            tuple(f"member{k}" for k in range(member_coefficients.shape[0])) if member_coefficients is not None else ()
        )
        if member_coefficients is not None and len(mlab) != member_coefficients.shape[0]:
            raise ValueError(f"member_labels: expected {member_coefficients.shape[0]} names, got {len(mlab)}")
        return cls(
            m_ii=m_ii, m_is=m_is, k_ii=k_ii, c_ii=c, omega_s=omega_s, zeta_s=zeta_arr, m_ii_res=res,
            phi_ai=phi_ai, phi_as=phi_as, labels=tuple(labels), interface_labels=tuple(interface_labels),
            interface_coords=coords, interface_components=comps, member_coefficients=member_coefficients,
            member_labels=mlab, name=name, n_modes_full=n_modes_full, physical=physical,
        )

    # ------------------------------------------------------------- properties
    def effective_mass(self) -> np.ndarray:
        """Effective mass matrices m_ii^s = m_is m_si of each kept mode (Eq. 4), (S, Ī, Ī)."""
        return np.einsum("is,js->sij", self.m_is, self.m_is)

    def interface_rigid_modes(self, ref: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """Φ_iA, the rigid-body transformation of the interface DOFs about ``ref`` (Ī, 6)."""
        if self.interface_coords is None:
            raise ValueError(
                f"{self.name}: interface geometry unknown: build it with interface_coords and interface_components"
            )
        return rigid_body_modes(self.interface_coords, self.interface_components, ref)

    def rigid_mass(self, phi_iA: Any = None, matrix: Any = None, *, ref: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """6x6 rigid-mass equivalent (Eq. 7): ``φ_Ai matrix φ_iA``.

        Parameters
        ----------
        phi_iA : (Ī, 6) array_like, optional
            Rigid-body transformation of the interface DOFs about the point A; by
            default from the interface geometry about ``ref``.
        matrix : (Ī, Ī) array_like, optional
            The interface matrix to transform (default ``m_ii``; e.g. one
            ``effective_mass()[s]`` or ``m_ii_res``).
        """
        phi = self.interface_rigid_modes(ref) if phi_iA is None else ck.as_float_array(
            phi_iA, "phi_iA", shape=(self.n_interface, 6))
        mat = self.m_ii if matrix is None else ck.square(matrix, "matrix", self.n_interface)
        return phi.T @ mat @ phi

    def with_frequency_scale(self, factor: float) -> "Spacecraft":
        """A copy with all fixed-interface frequencies multiplied by ``factor`` (tuning)."""
        f = ck.positive_scalar(factor, "factor")
        return replace(self, omega_s=self.omega_s * f)

    def truncated(self, n_modes: int) -> "Spacecraft":
        """A copy keeping the ``n_modes`` lowest modes; the rest goes to the residual mass."""
        if not 0 <= n_modes <= self.n_modes:
            raise ValueError(f"n_modes: must be between 0 and {self.n_modes}, got {n_modes}")
        m_is = self.m_is[:, :n_modes]
        return replace(
            self, m_is=m_is, omega_s=self.omega_s[:n_modes], zeta_s=self.zeta_s[:n_modes],
            phi_as=self.phi_as[:, :n_modes], m_ii_res=self.m_ii - m_is @ m_is.T,
        )

    def check(self, **kwargs):
        """Model-check report (see :func:`gmss_ros.dynamics.modelcheck.check_spacecraft`)."""
        from .modelcheck import check_spacecraft

        return check_spacecraft(self, **kwargs)

    def output_index(self, label: str) -> int:
        """Row of ``phi_ai`` / ``phi_as`` of the output DOF named ``label``."""
        try:
            return self.labels.index(label)
        except ValueError:
            raise ValueError(f"{self.name}: no output DOF named {label!r}") from None
