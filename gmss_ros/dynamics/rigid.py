"""Rigid-body transformations (the Φ_iA of Eq. 7 and the Φ_aR of Eq. 9).

A rigid-body motion of a structure about a reference point A is described by six
coordinates ``(u_x, u_y, u_z, θ_x, θ_y, θ_z)`` (m, rad).  A translational DOF of
direction ``e`` at point ``r`` moves by ``e · (u + θ × (r - A))``; a rotational DOF of
axis ``e`` turns by ``e · θ``.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ._checks import as_float_array

#: Component codes of a DOF: translations x, y, z then rotations about x, y, z.
COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")


def rigid_body_modes(coords: np.ndarray, components: Sequence[int], ref: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Rigid-body transformation of a set of DOFs with respect to a point.

    Parameters
    ----------
    coords : (n, 3) array_like
        Coordinates (m) of the node each DOF belongs to.
    components : (n,) sequence of int
        Component code of each DOF, 0..5 for x, y, z, rx, ry, rz.
    ref : (3,) array_like
        Reference point A (m).

    Returns
    -------
    phi : (n, 6) ndarray
        ``phi[a, j]`` is the motion of DOF ``a`` for a unit rigid-body motion ``j``
        about ``ref`` (m/m for translations, m/rad and rad/rad for rotations).
    """
    xyz = as_float_array(coords, "coords", ndim=2)
    if xyz.shape[1] != 3:
        raise ValueError(f"coords: expected shape (n, 3), got {xyz.shape}")
    comp = np.asarray(components)
    if comp.shape != (xyz.shape[0],):
        raise ValueError(f"components: expected length {xyz.shape[0]} (one per coordinate row), got shape {comp.shape}")
    if not np.issubdtype(comp.dtype, np.integer) or np.any((comp < 0) | (comp > 5)):
        raise ValueError("components: each entry must be an integer 0..5 (x, y, z, rx, ry, rz)")
    a = as_float_array(ref, "ref", shape=(3,))
    r = xyz - a
    phi = np.zeros((xyz.shape[0], 6))
    for row, (c, (x, y, z)) in enumerate(zip(comp, r)):
        if c < 3:
            phi[row, c] = 1.0
            # e_c · (θ × r): θ × r = (θy z - θz y, θz x - θx z, θx y - θy x)
            if c == 0:
                phi[row, 4], phi[row, 5] = z, -y
            elif c == 1:
                phi[row, 3], phi[row, 5] = -z, x
            else:
                phi[row, 3], phi[row, 4] = y, -x
        else:
            phi[row, c] = 1.0
    return phi


def mass_properties(m_AA: np.ndarray) -> dict:
    """Mass, centre of gravity and inertia from a 6x6 rigid mass matrix about A.

    Parameters
    ----------
    m_AA : (6, 6) ndarray
        Rigid-body mass matrix about the reference point A (kg, kg m, kg m^2).

    Returns
    -------
    dict
        ``mass`` (kg, mean of the three translational diagonal terms), ``mass_xyz``
        (the three terms), ``cg`` (m, relative to A), ``inertia_cg`` (3x3, kg m^2
        about the CG).
    """
    m_AA = np.asarray(m_AA, dtype=float)
    mxyz = np.diag(m_AA)[:3].copy()
    mass = float(np.mean(mxyz))
    if mass <= 0:
        return {"mass": mass, "mass_xyz": mxyz, "cg": np.full(3, np.nan), "inertia_cg": np.full((3, 3), np.nan)}
    # m_AA[0:3, 3:6] = m * skew(cg)^T  with the convention of rigid_body_modes
    c = m_AA[:3, 3:]
    # u_x couples to θ_y with +z and θ_z with -y: c[0,1] = m z, c[0,2] = -m y, c[1,2] = m x
    cg = np.array([c[1, 2], -c[0, 2], c[0, 1]]) / mass
    x, y, z = cg
    skew = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    inertia_cg = m_AA[3:, 3:] - mass * skew.T @ skew
    return {"mass": mass, "mass_xyz": mxyz, "cg": cg, "inertia_cg": inertia_cg}
