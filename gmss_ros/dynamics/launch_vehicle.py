"""Free-free launch-vehicle modal model (Eqs. 8-9).

The launch vehicle (LV) is analysed free-free with its spacecraft interface unloaded;
its L = R + N modes are R rigid-body modes (ω = 0) and N elastic modes normalised to
unit mass.  Eq. 8:

    [M_RR 0; 0 I] Q̈ + [0 0; 0 2ξ_N ω_N] Q̇ + [0 0; 0 ω_N²] Q = Φ_ℓI (∓F_I) + Φ_ℓJ F_J.

The rigid modes may be a rigid-body transformation about a point, in which case
``M_RR = Φ_Ra M_aa Φ_aR`` (Eq. 9) is a full 6x6 matrix.  The modal force on mode ℓ is
``F_ℓ = Φ_ℓJ F_J`` (Eq. 15).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from . import _checks as ck


@dataclass(frozen=True, eq=False)
class LaunchVehicle:
    """Free-free launch-vehicle modes.

    Parameters
    ----------
    modal_mass : (L, L) array_like
        ``blockdiag(M_RR, I)`` (Eq. 9): symmetric positive definite; elastic modes
        unit mass and uncoupled from each other and from the rigid modes.  kg (kg m,
        kg m² for rotational rigid coordinates).
    omega : (L,) array_like
        Circular frequencies, rad/s; exactly 0 for rigid-body modes.
    zeta : float or (L,) array_like
        Modal damping ratios (ignored for rigid modes).
    phi_interface : (Ī, L) array_like
        Φ_iℓ: mode shapes at the spacecraft interface DOFs, in the spacecraft's
        interface-DOF order.
    phi_force : (n_J, L) array_like, optional
        Φ_Jℓ: mode shapes at the forcing DOFs J (for ``modal_force_from``).
    mode_labels, force_labels : sequence of str, optional
        Names of the modes and of the forcing DOFs.
    interface_labels : sequence of str, optional
        Names of the Ī interface DOFs (rows of ``phi_interface``), e.g. ``"n6_d1"``;
        default none (unknown).  Model files set them
        (:func:`gmss_ros.io.models.load_launch_vehicle`).
    """

    modal_mass: np.ndarray
    omega: np.ndarray
    zeta: np.ndarray
    phi_interface: np.ndarray
    phi_force: np.ndarray | None = None
    mode_labels: tuple = ()
    force_labels: tuple = ()
    name: str = "launch_vehicle"
    interface_labels: tuple = ()

    def __init__(self, modal_mass: Any, omega: Any, zeta: Any, phi_interface: Any, *, phi_force: Any = None,
                 mode_labels: Sequence[str] | None = None, force_labels: Sequence[str] | None = None,
                 name: str = "launch_vehicle", interface_labels: Sequence[str] | None = None,
                 _check_structure: bool = True) -> None:
        w = ck.vector(omega, "omega")
        n = w.shape[0]
        if n == 0:
            raise ValueError("omega: the launch vehicle needs at least one mode")
        if np.any(w < 0):
            raise ValueError("omega: circular frequencies must be >= 0 rad/s (0 marks a rigid-body mode)")
        M = ck.symmetric(modal_mass, "modal_mass", n)
        ck.positive_definite(M, "modal_mass")
        z = ck.vector(zeta, "zeta", n)
        if np.any(z < 0) or np.any(z >= 1):
            raise ValueError("zeta: modal damping ratios must be in [0, 1)")
        phi_i = ck.as_float_array(phi_interface, "phi_interface", ndim=2)
        if phi_i.shape[1] != n:
            raise ValueError(f"phi_interface: expected {n} columns (one per LV mode), got {phi_i.shape[1]}")
        phi_j = None
        if phi_force is not None:
            phi_j = ck.as_float_array(phi_force, "phi_force", ndim=2)
            if phi_j.shape[1] != n:
                raise ValueError(f"phi_force: expected {n} columns (one per LV mode), got {phi_j.shape[1]}")
        rigid = w == 0
        if _check_structure:
            el = ~rigid
            scale = float(np.max(np.abs(M)))
            if el.any():
                dev = np.abs(M[np.ix_(el, el)] - np.eye(int(el.sum()))).max()
                if dev > 1e-6:
                    raise ValueError(
                        f"modal_mass: elastic modes must be unit-mass normalised and mutually uncoupled "
                        f"(max |M_NN - I| = {dev:.3g})"
                    )
                if rigid.any():
                    cpl = np.abs(M[np.ix_(rigid, el)]).max()
                    if cpl > 1e-6 * max(scale, 1.0):
                        raise ValueError(
                            f"modal_mass: rigid and elastic modes are mass-coupled (max |M_RN| = {cpl:.3g}); "
                            "free-free modes are mass-orthogonal (Eq. 8)"
                        )
        labels = tuple(mode_labels) if mode_labels is not None else tuple(
            (f"R{k + 1}" if rigid[k] else f"N{int((~rigid[:k]).sum()) + 1}") for k in range(n)
        )
        if len(labels) != n:
            raise ValueError(f"mode_labels: expected {n} names, got {len(labels)}")
        flabels = ()
        if phi_j is not None:
            flabels = tuple(force_labels) if force_labels is not None else tuple(f"J{k + 1}" for k in range(phi_j.shape[0]))
            if len(flabels) != phi_j.shape[0]:
                raise ValueError(f"force_labels: expected {phi_j.shape[0]} names, got {len(flabels)}")
        ilabels = () if interface_labels is None else tuple(str(x) for x in interface_labels)
        if ilabels and len(ilabels) != phi_i.shape[0]:
            raise ValueError(f"interface_labels: expected {phi_i.shape[0]} names (rows of phi_interface), "
                             f"got {len(ilabels)}")
        object.__setattr__(self, "modal_mass", M)
        object.__setattr__(self, "omega", w)
        object.__setattr__(self, "zeta", np.where(rigid, 0.0, z))
        object.__setattr__(self, "phi_interface", phi_i)
        object.__setattr__(self, "phi_force", phi_j)
        object.__setattr__(self, "mode_labels", labels)
        object.__setattr__(self, "force_labels", flabels)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "interface_labels", ilabels)

    @property
    def n_modes(self) -> int:
        """L, the number of LV modes (rigid + elastic)."""
        return self.omega.shape[0]

    @property
    def n_interface(self) -> int:
        """Number of interface DOFs (rows of ``phi_interface``)."""
        return self.phi_interface.shape[0]

    @property
    def rigid(self) -> np.ndarray:
        """Boolean mask of the rigid-body modes (ω = 0)."""
        return self.omega == 0

    @property
    def n_rigid(self) -> int:
        """R, the number of rigid-body modes."""
        return int(self.rigid.sum())

    @property
    def damping(self) -> np.ndarray:
        """Modal damping matrix diag(2 ξ ω) of Eq. 8 (the rigid-mode blocks are zero)."""
        return np.diag(2.0 * self.zeta * self.omega)

    @property
    def stiffness(self) -> np.ndarray:
        """Modal stiffness matrix diag(ω²) of Eq. 8."""
        return np.diag(self.omega**2)

    def modal_force_from(self, force: Any) -> np.ndarray:
        """Modal forces F_ℓ = Φ_ℓJ F_J (Eq. 15) from physical forces ``force`` (n_steps, n_J), N."""
        if self.phi_force is None:
            raise ValueError(f"{self.name}: phi_force is not defined, cannot map physical forces to modal forces")
        f = ck.as_float_array(force, "force", ndim=2)
        if f.shape[1] != self.phi_force.shape[0]:
            raise ValueError(f"force: expected {self.phi_force.shape[0]} columns (forcing DOFs J), got {f.shape[1]}")
        return f @ self.phi_force
