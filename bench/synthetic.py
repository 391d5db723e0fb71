"""Synthetic, physically consistent SC/LV models for benchmarks (seeded, no files needed)."""
from __future__ import annotations

import numpy as np

from gmss_ros.dynamics import LaunchVehicle, Spacecraft, rigid_body_modes


def _add_bar(K: np.ndarray, a: int, b: int, k: float, e: np.ndarray) -> None:
    """Add the stiffness k e e^T of an axial bar between 3-DOF nodes ``a`` and ``b`` (unit direction ``e``)."""
    ke = k * np.outer(e, e)
    ia, ib = slice(3 * a, 3 * a + 3), slice(3 * b, 3 * b + 3)
    K[ia, ia] += ke
    K[ib, ib] += ke
    K[ia, ib] -= ke
    K[ib, ia] -= ke


def truss_spacecraft(rng: np.random.Generator, n_interior_nodes: int = 4, zeta: float = 0.01,
                     c_scale: float = 0.0) -> Spacecraft:
    """3D bar network: interior nodes on a mast above 3 interface nodes (9 interface DOFs)."""
    iface_xyz = np.array([[0.0, 1.5, 0.0], [0.0, -0.75, 1.3], [0.0, -0.75, -1.3]])
    inner = np.column_stack([np.linspace(1.0, 4.0, n_interior_nodes), rng.normal(0, 0.3, (n_interior_nodes, 2))])
    xyz = np.vstack([iface_xyz, inner])
    nn = xyz.shape[0]
    K = np.zeros((3 * nn, 3 * nn))
    pairs = [(a, b) for a in range(nn) for b in range(a + 1, nn) if not (a < 3 and b < 3)]
    for pair in pairs:
        a, b = pair[:2]
        d = xyz[b] - xyz[a]
        length = np.linalg.norm(d)
        e = d / length
        k = rng.uniform(0.5, 2.0) * 2e8 / length
        _add_bar(K, a, b, k, e)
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


# ============================================================== the CLA-size case
#: Interface ring of the CLA-size case: 8 nodes x 3 translations = 24 interface DOFs (statically indeterminate:
#: 18 redundant DOFs), in the plane x = 0; the launch vehicle is below (x < 0), the spacecraft above.
CLA_RING_RADIUS = 1.3
CLA_N_IFACE_NODES = 8


def _cla_ring(n: int, radius: float, x: float, phase: float = 0.0) -> np.ndarray:
    ang = phase + 2 * np.pi * np.arange(n) / n
    return np.column_stack([np.full(n, x), radius * np.cos(ang), radius * np.sin(ang)])


def cla_truss(seed: int = 14, n_rings: int = 16, f_first: float = 5.0, spacing: float = 0.2,
              longeron: float = 1.0):
    """Physical model of the CLA-size spacecraft: an octagonal lattice tower on 8 interface nodes.

    Bars (axial springs EA/l between nodes, 3 translations per node): ring edges, ring chords (i, i+2) and
    diameters (i, i+4), verticals and both diagonals between consecutive rings; seeded random stiffness
    (x0.5-2) and lumped masses (equipment: 40-400 kg per node, heavier low in the tower).  The masses are scaled
    so that the first fixed-interface mode is ``f_first`` Hz.

    Returns
    -------
    dict
        ``mass``, ``stiffness`` (n, n) over the DOFs ``labels`` (``n<node>_d<1..3>``), ``interface`` (24 DOF
        indices), ``nodes`` {node: xyz}, ``bars`` [(a, b, k, e)] with node ids, stiffness N/m and unit vector.
    """
    rng = np.random.default_rng(seed)
    n8 = CLA_N_IFACE_NODES
    xyz = [_cla_ring(n8, CLA_RING_RADIUS, 0.0)]
    for r in range(1, n_rings + 1):
        radius = CLA_RING_RADIUS * (1.0 - 0.35 * r / n_rings)
        xyz.append(_cla_ring(n8, radius, spacing * r, phase=0.5 * np.pi / n8 * (r % 2)) + rng.normal(0, 0.01, (n8, 3)))
    xyz = np.vstack(xyz)
    nn = xyz.shape[0]
    node_ids = np.concatenate([np.arange(1, n8 + 1), 100 + np.arange(1, nn - n8 + 1)])
    pairs = []
    for r in range(n_rings + 1):
        base = r * n8
        if r > 0:  # the interface ring has no bars of its own (its nodes are held by the LV)
            for i in range(n8):
                pairs.append((base + i, base + (i + 1) % n8))
                pairs.append((base + i, base + (i + 2) % n8))
                if i < n8 // 2:
                    pairs.append((base + i, base + i + n8 // 2))
        if r < n_rings:
            nxt = base + n8
            for i in range(n8):
                pairs.append((base + i, nxt + i, longeron))
                pairs.append((base + i, nxt + (i + 1) % n8))
                pairs.append((base + i, nxt + (i - 1) % n8))
    K = np.zeros((3 * nn, 3 * nn))
    bars = []
    for pair in pairs:
        a, b = pair[:2]
        d = xyz[b] - xyz[a]
        length = float(np.linalg.norm(d))
        e = d / length
        k = rng.uniform(0.5, 2.0) * 7e10 * 2.0e-4 / length  # aluminium tube, 2 cm^2 (EA / l)
        if len(pair) == 3:
            k *= pair[2]  # longerons (vertical bars) carry the bending: stiffer
        _add_bar(K, a, b, k, e)
        bars.append((int(node_ids[a]), int(node_ids[b]), k, e))
    height = xyz[n8:, 0] / xyz[:, 0].max()
    m_node = np.concatenate([np.zeros(n8), rng.uniform(40.0, 400.0, nn - n8) * (1.5 - height)])
    M = np.diag(np.repeat(m_node, 3))
    iface = np.arange(3 * n8)
    o = np.arange(3 * n8, 3 * nn)
    w2 = sla_eigvalsh_lowest(K[np.ix_(o, o)], M[np.ix_(o, o)])
    scale = (np.sqrt(w2) / (2 * np.pi) / f_first) ** 2
    M *= scale
    labels = [f"n{int(node_ids[k])}_d{c + 1}" for k in range(nn) for c in range(3)]
    return {"mass": M, "stiffness": K, "interface": iface, "labels": labels,
            "nodes": {int(node_ids[k]): xyz[k] for k in range(nn)}, "bars": bars}


def sla_eigvalsh_lowest(K: np.ndarray, M: np.ndarray) -> float:
    """Lowest eigenvalue of K x = w2 M x (symmetric, M positive definite)."""
    import scipy.linalg as sla

    return float(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 0])[0])


def cla_spacecraft(seed: int = 14, n_modes: int = 300, n_out: int = 300, n_members: int = 48,
                   zeta: float = 0.01, c_scale: float = 2e-4) -> Spacecraft:
    """The CLA-size Craig-Bampton spacecraft from :func:`cla_truss`.

    ``n_modes`` fixed-interface modes (the rest of the interior is residual mass, Eq. 6), a 24-DOF
    indeterminate interface (8 nodes x 3), ``n_out`` output accelerations (the interior DOFs of the lowest
    nodes, in node order), ``n_members`` member loads (axial forces of the verticals and diagonals between the
    output nodes, C_ba of Eq. 33) and interface damping c_ii = c_scale * (condensed interface stiffness).
    """
    tr = cla_truss(seed)
    M, K, iface, labels = tr["mass"], tr["stiffness"], tr["interface"], tr["labels"]
    n_i = iface.size
    o = np.setdiff1d(np.arange(M.shape[0]), iface)
    Kc = K[np.ix_(iface, iface)] - K[np.ix_(iface, o)] @ np.linalg.solve(K[np.ix_(o, o)], K[np.ix_(o, iface)])
    coords = np.repeat(_cla_ring(CLA_N_IFACE_NODES, CLA_RING_RADIUS, 0.0), 3, axis=0)
    comps = np.tile([0, 1, 2], CLA_N_IFACE_NODES)
    full = Spacecraft.from_physical(M, K, iface, zeta=zeta, n_modes=n_modes, c_ii=c_scale * 0.5 * (Kc + Kc.T),
                                    labels=labels, interface_coords=coords, interface_components=comps)
    out = np.arange(n_i, n_i + n_out)  # interior DOFs, lowest nodes first
    out_labels = [labels[k] for k in out]
    col = {lab: j for j, lab in enumerate(out_labels)}
    rows, mlabels = [], []
    for a, b, k, e in tr["bars"]:
        la, lb = f"n{a}_d1", f"n{b}_d1"
        if a < 100 or la not in col or lb not in col or e[0] < 0.3:  # verticals/diagonals between output nodes
            continue
        r = np.zeros(n_out)
        for c in range(3):
            r[col[f"n{a}_d{c + 1}"]] -= k * e[c]
            r[col[f"n{b}_d{c + 1}"]] += k * e[c]
        rows.append(r)
        mlabels.append(f"bar_{a}_{b}")
    # the members nearest the interface carry the largest loads: keep those
    C_ba = np.array(rows[:n_members])
    return Spacecraft.from_craig_bampton(
        full.m_ii, full.m_is, full.k_ii, full.omega_s, full.zeta_s, c_ii=full.c_ii, m_ii_res=full.m_ii_res,
        phi_ai=full.phi_ai[out], phi_as=full.phi_as[out], labels=out_labels,
        interface_labels=[labels[k] for k in iface], interface_coords=coords, interface_components=comps,
        member_coefficients=C_ba, member_labels=mlabels[:n_members], name="cla_spacecraft")


#: Forcing DOFs J of the CLA-size launch vehicle: 4 engines (axial thrust) and 2 lateral points, 6 channels.
CLA_FORCE_POINTS = np.array([[-50.0, 1.5, 0.0], [-50.0, -1.5, 0.0], [-50.0, 0.0, 1.5], [-50.0, 0.0, -1.5],
                             [-30.0, 0.0, 0.0], [-30.0, 0.0, 0.0]])
CLA_FORCE_COMPONENTS = np.array([0, 0, 0, 0, 1, 2])


def cla_launch_vehicle(seed: int = 14, n_elastic: int = 500, f_lo: float = 1.0, f_hi: float = 200.0,
                       zeta: float = 0.01, mass: float = 5.0e5) -> LaunchVehicle:
    """The CLA-size free-free launch vehicle: 6 rigid + ``n_elastic`` elastic modes (f_lo-f_hi Hz).

    Rigid modes: the rigid-body transformation of the 24 interface DOFs and the 6 forcing DOFs about the centre
    of mass 25 m below the interface (full M_RR of a 50 m x 4 m body, Eq. 9); elastic modes unit-mass with
    seeded random shapes whose amplitude falls with frequency (m/sqrt(kg)).
    """
    rng = np.random.default_rng(seed + 1)
    ref = (-25.0, 0.0, 0.0)
    coords = np.repeat(_cla_ring(CLA_N_IFACE_NODES, CLA_RING_RADIUS, 0.0), 3, axis=0)
    comps = np.tile([0, 1, 2], CLA_N_IFACE_NODES)
    phi_R = rigid_body_modes(coords, comps, ref=ref)
    I_cg = np.diag([mass * 2.0**2 / 2, mass * 50**2 / 12, mass * 50**2 / 12])
    M_RR = np.zeros((6, 6))
    M_RR[:3, :3] = mass * np.eye(3)
    M_RR[3:, 3:] = I_cg  # about the centre of mass: no static moment
    L = 6 + n_elastic
    MM = np.eye(L)
    MM[:6, :6] = M_RR
    f = np.geomspace(f_lo, f_hi, n_elastic)
    omega = np.concatenate([np.zeros(6), 2 * np.pi * f])
    amp = 1.0 / np.sqrt(mass / 20) * (f_lo / f) ** 0.25
    # interface shapes: a smooth ring pattern per mode (cos/sin of a few circumferential waves) plus local noise
    n8 = CLA_N_IFACE_NODES
    ang = 2 * np.pi * np.arange(n8) / n8
    phi_N = np.empty((3 * n8, n_elastic))
    for j in range(n_elastic):
        wave = rng.integers(0, 3)
        ph = rng.uniform(0, 2 * np.pi)
        pattern = np.cos(wave * ang + ph)
        dirs = rng.normal(size=3)
        phi_N[:, j] = (np.outer(pattern, dirs) + 0.3 * rng.normal(size=(n8, 3))).ravel() * amp[j]
    phi_i = np.hstack([phi_R, phi_N])
    phi_J = np.hstack([rigid_body_modes(CLA_FORCE_POINTS, CLA_FORCE_COMPONENTS, ref=ref),
                       rng.normal(0, 1.0, (CLA_FORCE_POINTS.shape[0], n_elastic)) * amp[None, :]])
    labels_i = [f"n{k + 1}_d{c + 1}" for k in range(n8) for c in range(3)]
    force_labels = ["n901_d1", "n902_d1", "n903_d1", "n904_d1", "n905_d2", "n905_d3"]
    return LaunchVehicle(MM, omega, zeta, phi_i, phi_force=phi_J, force_labels=force_labels,
                         interface_labels=labels_i, name="cla_launch_vehicle")


def cla_force(n_steps: int, dt: float, seed: int = 14) -> np.ndarray:
    """(n_steps, 6) forces at the CLA-size LV's forcing DOFs J, N: 4 engine thrust build-ups (staggered 50 ms,
    each to 2 MN, with 5 % overshoot at 2 Hz and broadband roughness) and 2 lateral transients (0.1-0.3 MN)."""
    rng = np.random.default_rng(seed + 2)
    t = np.arange(n_steps) * dt
    F = np.zeros((n_steps, 6))
    for e in range(4):
        t0 = 0.1 + 0.05 * e
        s = np.clip((t - t0) / 0.4, 0.0, None)
        ramp = np.where(s < 1.0, 0.5 - 0.5 * np.cos(np.pi * np.minimum(s, 1.0)), 1.0)
        over = 0.05 * np.sin(2 * np.pi * 2.0 * (t - t0)) * np.exp(-np.clip(t - t0, 0, None) / 1.5) * (t > t0)
        F[:, e] = 2.0e6 * (ramp + over) + 2.0e4 * rng.normal(size=n_steps) * (t > t0)
    F[:, 4] = 3.0e5 * np.sin(2 * np.pi * 3.1 * t) * np.exp(-t / 1.5) + 1e4 * rng.normal(size=n_steps)
    F[:, 5] = 1.0e5 * np.sin(2 * np.pi * 7.3 * t + 0.4) * np.exp(-t / 2.5) + 1e4 * rng.normal(size=n_steps)
    return F


def cla_case(sample_rate: float = 5000.0, duration: float = 10.0, seed: int = 14) -> dict:
    """The seeded CLA-size benchmark case.

    Returns
    -------
    dict
        ``sc`` (300 modes, 24 interface DOFs, 300 outputs, 48 members), ``lv`` (6 rigid + 500 elastic, 6
        forcing DOFs), ``dt``, ``times`` (n,), ``force`` F_J (n, 6) N, ``modal_force`` F_l = F_J Phi_Jl (n, 506).
    """
    sc = cla_spacecraft(seed)
    lv = cla_launch_vehicle(seed)
    dt = 1.0 / sample_rate
    n = int(round(duration * sample_rate)) + 1
    F_J = cla_force(n, dt, seed)
    return {"sc": sc, "lv": lv, "dt": dt, "times": np.arange(n) * dt, "force": F_J,
            "modal_force": lv.modal_force_from(F_J)}
