"""Model-check report of a spacecraft model, in the spirit of a Craig-Bampton check.

What a loads analyst reads before trusting a delivered model:

* symmetry and definiteness of m_ii, k_ii, c_ii and of the free-free mass
  ``[m_ii m_is; m_si I]``;
* k_ii rank: 0 for a determinate interface, Ī - 6 for an indeterminate one;
* free-free rigid-body check: the free-free model ``[m_ii m_is; m_si I]``,
  ``blockdiag(k_ii, ω_s²)`` must have exactly 6 zero frequencies, and rigid motions of
  the interface must produce no interface force (``k_ii Φ_iR = 0``);
* total mass, centre of gravity and inertia from m_ii (Eq. 7) when the interface
  geometry is known;
* effective-mass fractions per mode and direction (Eqs. 4 and 7) with totals, and the
  residual-mass fraction (Eq. 6).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.linalg as sla

from .rigid import COMPONENTS, mass_properties


@dataclass
class ModelCheck:
    """Result of :func:`check_spacecraft`; ``str()`` gives the printed report.

    Attributes
    ----------
    ok : bool
        False when any error was found (``errors`` lists them).
    errors, warnings : list of str
    total_mass : float or None
        kg, from the 6x6 rigid mass (Eq. 7); None without interface geometry.
    cg : ndarray or None
        Centre of gravity, m, in the interface geometry's frame.
    inertia_cg : ndarray or None
        Inertia about the CG, kg m².
    k_ii_rank : int
    n_rigid_free_free : int
        Zero-frequency modes of the free-free model (expect 6).
    effective_mass_fraction : ndarray or None
        (S, 6) fraction of each rigid direction's mass carried by each mode.
    residual_fraction : ndarray or None
        (6,) fraction left in the residual mass.
    frequencies_hz : ndarray
        Fixed-interface frequencies.
    free_free_hz : ndarray
        Free-free frequencies of the spacecraft alone.
    """

    name: str
    ok: bool = True
    errors: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    total_mass: float | None = None
    cg: np.ndarray | None = None
    inertia_cg: np.ndarray | None = None
    k_ii_rank: int = 0
    n_interface: int = 0
    n_rigid_free_free: int = 0
    effective_mass_fraction: np.ndarray | None = None
    residual_fraction: np.ndarray | None = None
    frequencies_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    free_free_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lines: list = field(default_factory=list)

    def __str__(self) -> str:
        return "\n".join(self.lines)

    def to_dict(self) -> dict:
        """JSON-serialisable summary."""
        def arr(x):
            return None if x is None else np.asarray(x).tolist()

        return {
            "name": self.name, "ok": self.ok, "errors": self.errors, "warnings": self.warnings,
            "total_mass_kg": self.total_mass, "cg_m": arr(self.cg), "inertia_cg_kgm2": arr(self.inertia_cg),
            "k_ii_rank": self.k_ii_rank, "n_interface": self.n_interface,
            "n_rigid_free_free": self.n_rigid_free_free,
            "frequencies_hz": arr(self.frequencies_hz), "free_free_hz": arr(self.free_free_hz),
            "effective_mass_fraction": arr(self.effective_mass_fraction),
            "residual_fraction": arr(self.residual_fraction),
        }


def _sym_err(a: np.ndarray) -> float:
    s = float(np.max(np.abs(a))) if a.size else 0.0
    return float(np.max(np.abs(a - a.T))) / s if s > 0 else 0.0


def check_spacecraft(sc, *, ref: Sequence[float] = (0.0, 0.0, 0.0), rtol: float = 1e-8) -> ModelCheck:
    """Check a :class:`~gmss_ros.dynamics.Spacecraft` and build the printed report.

    Parameters
    ----------
    sc : Spacecraft
    ref : (3,) sequence of float
        Reference point for the rigid-mass matrix, m.
    rtol : float
        Relative tolerance for symmetry, rank and rigid-body checks.
    """
    rep = ModelCheck(name=sc.name, n_interface=sc.n_interface, frequencies_hz=sc.frequencies_hz)
    out = rep.lines
    out.append(f"Model check: {sc.name}")
    out.append(f"  interface DOFs Ī = {sc.n_interface}, kept fixed-interface modes S = {sc.n_modes}"
               + (f" of {sc.n_modes_full}" if sc.n_modes_full is not None else ""))
    # symmetry / definiteness
    for nm, mat in (("m_ii", sc.m_ii), ("k_ii", sc.k_ii), ("c_ii", sc.c_ii)):
        e = _sym_err(mat)
        w = np.linalg.eigvalsh(0.5 * (mat + mat.T)) if mat.size else np.zeros(1)
        scale = max(float(np.max(np.abs(w))), 1e-300)
        status = "ok"
        if e > rtol:
            rep.errors.append(f"{nm} not symmetric (rel. asymmetry {e:.2e})")
            status = "NOT SYMMETRIC"
        if w[0] < -1e-8 * scale:
            rep.errors.append(f"{nm} has a negative eigenvalue {w[0]:.4g}")
            status = "INDEFINITE"
        out.append(f"  {nm:5s}: symmetry {e:.1e}, eigenvalues [{w[0]:.4g}, {w[-1]:.4g}]  {status}")
    n_i, S = sc.n_interface, sc.n_modes
    Mff = np.block([[sc.m_ii, sc.m_is], [sc.m_is.T, np.eye(S)]])
    Kff = np.block([[sc.k_ii, np.zeros((n_i, S))], [np.zeros((S, n_i)), np.diag(sc.omega_s**2)]])
    wm = np.linalg.eigvalsh(Mff)
    mass_pd = wm[0] > 1e-10 * wm[-1]
    if wm[0] < -1e-8 * wm[-1]:
        rep.errors.append(f"free-free mass [m_ii m_is; m_si I] is indefinite (min eigenvalue {wm[0]:.3g})")
    elif not mass_pd:
        out.append("  free-free mass is singular: massless interface DOFs (Eq. 5 holds: m_ii = sum of m_ii^s)")
    # k_ii rank
    wk = np.linalg.eigvalsh(sc.k_ii) if n_i else np.zeros(0)
    kscale = float(np.max(np.abs(wk))) if wk.size else 0.0
    rank = int(np.sum(wk > 1e-9 * kscale)) if kscale > 0 else 0
    rep.k_ii_rank = rank
    expect = max(n_i - 6, 0)
    kind = "determinate" if rank == 0 else "indeterminate"
    out.append(f"  k_ii rank = {rank} ({kind} interface; expected {expect} for Ī = {n_i})")
    if rank != expect:
        rep.warnings.append(f"k_ii rank {rank} differs from Ī - 6 = {expect}: interface is not a rigid-body-complete set")
    # free-free check: rigid modes = null space of blockdiag(k_ii, omega_s^2)
    n0 = n_i - rank + int(np.sum(sc.omega_s <= 0))
    rep.n_rigid_free_free = n0
    if mass_pd:
        lam = sla.eigh(Kff, Mff, eigvals_only=True)
    else:
        lam = sla.eig(Kff, Mff, right=False)
        lam = np.sort(lam[np.isfinite(lam)].real)
    rep.free_free_hz = np.sqrt(np.clip(lam, 0, None)) / (2 * np.pi)
    el = rep.free_free_hz[n0:]
    out.append(f"  free-free rigid-body modes: {n0} (expect 6)"
               + (f"; first elastic free-free mode {el[0]:.4g} Hz" if el.size else ""))
    if n0 != 6 and n_i >= 6:
        rep.errors.append(f"free-free model has {n0} rigid-body modes, expected 6")
    # rigid-body properties
    if sc.interface_coords is not None:
        phi_iA = sc.interface_rigid_modes(ref)
        if np.any(sc.k_ii):
            f = np.linalg.norm(sc.k_ii @ phi_iA) / (np.linalg.norm(sc.k_ii) * np.linalg.norm(phi_iA))
            out.append(f"  rigid-body interface force |k_ii Φ_iR| / |k_ii||Φ_iR| = {f:.2e}")
            if f > 1e-6:
                rep.errors.append(f"interface rigid-body motion loads k_ii (relative {f:.2e}): geometry does not match")
        m_AA = phi_iA.T @ sc.m_ii @ phi_iA
        mp = mass_properties(m_AA)
        rep.total_mass, rep.cg, rep.inertia_cg = mp["mass"], mp["cg"], mp["inertia_cg"]
        out.append(f"  total mass from m_ii (Eq. 7): {mp['mass']:.6g} kg  (x, y, z: "
                   + ", ".join(f"{v:.6g}" for v in mp["mass_xyz"]) + ")")
        out.append("  CG [m] (about ref " + ", ".join(f"{v:g}" for v in ref) + "): "
                   + ", ".join(f"{v:.5g}" for v in mp["cg"]))
        out.append("  inertia about CG [kg m^2]: Ixx {:.5g}  Iyy {:.5g}  Izz {:.5g}  Ixy {:.3g}  Ixz {:.3g}  Iyz {:.3g}".format(
            mp["inertia_cg"][0, 0], mp["inertia_cg"][1, 1], mp["inertia_cg"][2, 2],
            mp["inertia_cg"][0, 1], mp["inertia_cg"][0, 2], mp["inertia_cg"][1, 2]))
        # effective mass fractions about the CG (direction-wise)
        phi_cg = sc.interface_rigid_modes(np.asarray(ref) + mp["cg"])
        tot = np.diag(phi_cg.T @ sc.m_ii @ phi_cg)
        lmis = phi_cg.T @ sc.m_is  # (6, S)
        eff = (lmis**2).T  # (S, 6) diagonal of phi_Ai m_ii^s phi_iA
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(tot > 0, eff / tot, 0.0)
            res = np.where(tot > 0, np.diag(phi_cg.T @ sc.m_ii_res @ phi_cg) / tot, 0.0)
        rep.effective_mass_fraction = frac
        rep.residual_fraction = res
        out.append("  effective mass [%] about the CG (Eqs. 4, 7)")
        out.append("    mode   f [Hz]  " + "".join(f"{c:>7s}" for c in COMPONENTS))
        for s in range(S):
            out.append(f"    {s + 1:4d} {sc.frequencies_hz[s]:8.3f}  " + "".join(f"{100 * v:7.2f}" for v in frac[s]))
        out.append("    total          " + "".join(f"{100 * v:7.2f}" for v in frac.sum(axis=0)))
        out.append("    residual       " + "".join(f"{100 * v:7.2f}" for v in res))
        low = [COMPONENTS[j] for j in range(3) if frac[:, j].sum() < 0.9]
        if low:
            rep.warnings.append("kept modes carry < 90 % effective mass in " + ", ".join(low)
                                + " (residual mass augments m_ii; consider more modes)")
    else:
        out.append("  (no interface geometry: mass/CG/inertia and effective-mass fractions need interface_coords"
                   " and interface_components)")
        res = np.trace(sc.m_ii_res) / max(np.trace(sc.m_ii), 1e-300)
        out.append(f"  residual mass trace fraction (Eq. 6): {100 * res:.2f} %")
    out.append("  fixed-interface frequencies [Hz]: " + ", ".join(f"{f:.4g}" for f in sc.frequencies_hz))
    rep.ok = not rep.errors
    for e in rep.errors:
        out.append(f"  ERROR: {e}")
    for w in rep.warnings:
        out.append(f"  WARNING: {w}")
    out.append("  result: " + ("OK" if rep.ok else "FAILED"))
    return rep
