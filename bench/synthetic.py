"""Synthetic, physically consistent SC/LV models for benchmarks (seeded, no files needed)."""
from __future__ import annotations

import numpy as np

from gmss_ros.dynamics import LaunchVehicle, Spacecraft, rigid_body_modes


def truss_spacecraft(rng: np.random.Generator, n_interior_nodes: int = 4, zeta: float = 0.01,
                     c_scale: float = 0.0) -> Spacecraft:
    """3D bar network: interior nodes on a mast above 3 interface nodes (9 interface DOFs)."""
    iface_xyz = np.array([[0.0, 1.5, 0.0], [0.0, -0.75, 1.3], [0.0, -0.75, -1.3]])
    inner = np.column_stack([np.linspace(1.0, 4.0, n_interior_nodes), rng.normal(0, 0.3, (n_interior_nodes, 2))])
    xyz = np.vstack([iface_xyz, inner])
    nn = xyz.shape[0]
    K = np.zeros((3 * nn, 3 * nn))
    pairs = [(a, b) for a in range(nn) for b in range(a + 1, nn) if not (a < 3 and b < 3)]
    for a, b in pairs:
        d = xyz[b] - xyz[a]
        length = np.linalg.norm(d)
        e = d / length
        k = rng.uniform(0.5, 2.0) * 2e8 / length
        ke = k * np.outer(e, e)
        ia, ib = slice(3 * a, 3 * a + 3), slice(3 * b, 3 * b + 3)
        K[ia, ia] += ke
        K[ib, ib] += ke
        K[ia, ib] -= ke
        K[ib, ia] -= ke
    m = np.concatenate([np.zeros(3), rng.uniform(500, 1500, n_interior_nodes)])
    M = np.diag(np.repeat(m, 3))
    c_ii = None
    if c_scale:
        Kii = K[:9, :9]
        c_ii = c_scale * (Kii - K[:9, 9:] @ np.linalg.solve(K[9:, 9:], K[9:, :9]))
    return Spacecraft.from_physical(M, K, np.arange(9), zeta=zeta, c_ii=c_ii,
                                    interface_coords=np.repeat(iface_xyz, 3, axis=0),
                                    interface_components=np.tile([0, 1, 2], 3))


def modal_launch_vehicle(rng: np.random.Generator, n_elastic: int = 57, f_lo: float = 1.2, f_hi: float = 193.0,
                         zeta: float = 0.02, mass: float = 1.6e6) -> LaunchVehicle:
    """6 rigid modes as a rigid-body transformation (full M_RR) + random unit-mass elastic modes."""
    iface_xyz = np.array([[0.0, 1.5, 0.0], [0.0, -0.75, 1.3], [0.0, -0.75, -1.3]])
    coords = np.repeat(iface_xyz, 3, axis=0)
    comps = np.tile([0, 1, 2], 3)
    phi_R = rigid_body_modes(coords, comps, ref=(-20.0, 0.0, 0.0))
    # rigid mass of a 40 m x 2 m cylinder-ish body about a point 20 m below the interface
    I_cg = np.diag([mass * 2.0**2 / 2, mass * 40**2 / 12, mass * 40**2 / 12])
    r = np.array([20.0, 0.1, -0.05])
    sk = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    M_RR = np.zeros((6, 6))
    M_RR[:3, :3] = mass * np.eye(3)
    M_RR[:3, 3:] = mass * sk.T
    M_RR[3:, :3] = mass * sk
    M_RR[3:, 3:] = I_cg + mass * sk.T @ sk
    L = 6 + n_elastic
    MM = np.eye(L)
    MM[:6, :6] = M_RR
    omega = np.concatenate([np.zeros(6), 2 * np.pi * np.geomspace(f_lo, f_hi, n_elastic)])
    phi_N = rng.normal(0, 1.0 / np.sqrt(mass / 20), (9, n_elastic))
    phi_i = np.hstack([phi_R, phi_N])
    phi_J = np.hstack([rigid_body_modes(np.zeros((3, 3)) + [-40.0, 0, 0], np.arange(3), ref=(-20.0, 0, 0)),
                       rng.normal(0, 1.0 / np.sqrt(mass / 20), (3, n_elastic))])
    return LaunchVehicle(MM, omega, zeta, phi_i, phi_force=phi_J)


def liftoff_force(n_steps: int, dt: float, rng: np.random.Generator) -> np.ndarray:
    """(n_steps, 3) physical force at J: thrust ramp with ringing plus lateral transients, N."""
    t = np.arange(n_steps) * dt
    thrust = 3.0e7 * (1 - np.exp(-t / 0.3)) * (1 + 0.1 * np.sin(2 * np.pi * 12 * t) * np.exp(-t / 1.0))
    lat = 1.0e6 * np.sin(2 * np.pi * 3.1 * t) * np.exp(-t / 1.5)
    noise = rng.normal(0, 1e5, (n_steps, 3))
    return np.column_stack([thrust, lat, 0.6 * lat]) + noise
