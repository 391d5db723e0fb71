"""Independent physical finite-element truth models for the gmss_ros dynamics tests.

Plain numpy/scipy; this module never imports ``gmss_ros`` (nor pyyeti, which changes numpy's print
options on import).  Everything here works in PHYSICAL coordinates so that the tests compare the
modal/interface-mode library against a directly assembled structure, never against the same modal
formula typed twice.

Contents
--------
- Element builders: 3D truss bars (3 translational DOFs per node), 3D Euler-Bernoulli frame elements
  (6 DOFs per node), :func:`bar_force_matrix` (member axial loads, Eq. 33 ``C_ba``).
- Models (all SI: m, kg, N, s):
  :func:`lv_truss` free-free triangular truss tower (launch vehicle, ~5e5 kg, 30 nodes, 90 DOFs,
  exactly 6 rigid-body modes, elastic modes ~2.9 Hz .. ~190 Hz), forcing DOFs ``J`` at the base and
  three interface nodes at the top (9 interface DOFs);
  :func:`sc_truss` a spacecraft truss whose DOFs include the 9 interface DOFs (statically
  indeterminate interface) plus 4 interior mass nodes;  :func:`sc_tripod` a small secondary payload;
  :func:`lv_stick` / :func:`sc_stick` 6-DOF-per-node frame models for the determinate (single node,
  6 interface DOFs) case.
- :func:`rigid_body_transform` rigid-body modes about a point (translation + rotation x r).
- :func:`assemble` the directly coupled physical model (interface DOFs shared, M/C/K added).
- :func:`free_free_modes`, :func:`lv_modal_model` (Eq. 8-9 style LV modal model with a full 6x6
  ``M_RR``), :func:`fixed_interface_basis` (constraint + fixed-interface modes of the physical SC, used to
  build equivalent physical damping and as an external Craig-Bampton reduction), :func:`modal_to_physical`,
  :func:`equivalent_sc_damping` (C_sc = T^-T blockdiag(c_ii, 2 zeta omega_s) T^-1, T = [phi_ai, phi_as]),
  :func:`guyan_stiffness` (Schur complement), :func:`nonclassical_c_ii`, :func:`rigid_mass_analytic`
  (6x6 rigid mass from nodal masses, first principles).
- :func:`solve_physical` exact transient of ``M x'' + C x' + K x = f(t)`` for piecewise-linear ``f``
  (van Loan augmented-matrix exponential, stepping in physical coordinates); :func:`smooth_force`.
- Scenarios :func:`truss_case` / :func:`stick_case` -> :class:`Case` (models, LV modal model, assembled
  physical M/C/K with equivalent damping, helpers to slice SC DOFs and the total rigid mass).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as la

E_AL = 7.0e10  # Pa, aluminium
G_AL = 2.7e10
E_ST = 2.0e11  # Pa, steel (launch-vehicle truss)


# ----------------------------------------------------------------------------------------------------------------
# data containers
# ----------------------------------------------------------------------------------------------------------------
@dataclass
class FEModel:
    """A physical model: DOF ``d`` is component ``dof_comp[d]`` (0..5 = x,y,z,rx,ry,rz) of node ``dof_node[d]``."""

    coords: np.ndarray  # (n_nodes, 3)
    dof_node: np.ndarray  # (n_dof,)
    dof_comp: np.ndarray  # (n_dof,)
    M: np.ndarray
    K: np.ndarray
    elements: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), int))  # truss bars (node pairs)
    EA: np.ndarray = field(default_factory=lambda: np.zeros(0))
    info: dict = field(default_factory=dict)

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    def dof_coords(self) -> np.ndarray:
        return self.coords[self.dof_node]

    def dofs_of(self, node: int, comps=(0, 1, 2)) -> np.ndarray:
        out = []
        for c in comps:
            hit = np.flatnonzero((self.dof_node == node) & (self.dof_comp == c))
            assert hit.size == 1, (node, c)
            out.append(hit[0])
        return np.array(out, dtype=int)


# ----------------------------------------------------------------------------------------------------------------
# elements
# ----------------------------------------------------------------------------------------------------------------
def _dof_table(n_nodes: int, n_per_node: int, node_order=None):
    order = np.arange(n_nodes) if node_order is None else np.asarray(node_order)
    dof_node = np.repeat(order, n_per_node)
    dof_comp = np.tile(np.arange(n_per_node), order.size)
    index = {(int(n), int(c)): d for d, (n, c) in enumerate(zip(dof_node, dof_comp))}
    return dof_node, dof_comp, index


def truss_stiffness(coords, elements, EA, index) -> np.ndarray:
    """Assemble 3D bar elements (axial stiffness EA/L along the bar) into an (n,n) stiffness."""
    n = len(index)
    K = np.zeros((n, n))
    for (a, b), ea in zip(elements, EA):
        d = coords[b] - coords[a]
        L = np.linalg.norm(d)
        e = d / L
        kk = ea / L * np.outer(e, e)
        ia = [index[(int(a), c)] for c in range(3)]
        ib = [index[(int(b), c)] for c in range(3)]
        K[np.ix_(ia, ia)] += kk
        K[np.ix_(ib, ib)] += kk
        K[np.ix_(ia, ib)] -= kk
        K[np.ix_(ib, ia)] -= kk
    return K


def bar_force_matrix(model: FEModel) -> np.ndarray:
    """(n_bars, n_dof) matrix C_ba: axial bar force (tension +, N) per unit physical displacement (Eq. 33)."""
    index = {(int(n), int(c)): d for d, (n, c) in enumerate(zip(model.dof_node, model.dof_comp))}
    C = np.zeros((len(model.elements), model.n_dof))
    for k, ((a, b), ea) in enumerate(zip(model.elements, model.EA)):
        d = model.coords[b] - model.coords[a]
        L = np.linalg.norm(d)
        e = d / L
        for c in range(3):
            C[k, index[(int(a), c)]] -= ea / L * e[c]
            C[k, index[(int(b), c)]] += ea / L * e[c]
    return C


def frame_element(xa, xb, E, G, A, Iy, Iz, J) -> np.ndarray:
    """12x12 global stiffness of a 3D Euler-Bernoulli frame element (DOFs: ux uy uz rx ry rz at a then b)."""
    d = np.asarray(xb, float) - np.asarray(xa, float)
    L = np.linalg.norm(d)
    ex = d / L
    v = np.array([0.0, 0.0, 1.0]) if abs(ex[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    ey = np.cross(v, ex)
    ey /= np.linalg.norm(ey)
    ez = np.cross(ex, ey)
    R = np.vstack([ex, ey, ez])
    k = np.zeros((12, 12))
    k[0, 0] = k[6, 6] = E * A / L
    k[0, 6] = -E * A / L
    k[3, 3] = k[9, 9] = G * J / L
    k[3, 9] = -G * J / L
    # bending in the local x-y plane (about local z): v = dofs 1, 7 ; theta_z = 5, 11
    a = E * Iz
    k[1, 1] = k[7, 7] = 12 * a / L**3
    k[1, 7] = -12 * a / L**3
    k[1, 5] = k[1, 11] = 6 * a / L**2
    k[5, 7] = k[7, 11] = -6 * a / L**2
    k[5, 5] = k[11, 11] = 4 * a / L
    k[5, 11] = 2 * a / L
    # bending in the local x-z plane (about local y): w = dofs 2, 8 ; theta_y = 4, 10
    b = E * Iy
    k[2, 2] = k[8, 8] = 12 * b / L**3
    k[2, 8] = -12 * b / L**3
    k[2, 4] = k[2, 10] = -6 * b / L**2
    k[4, 8] = k[8, 10] = 6 * b / L**2
    k[4, 4] = k[10, 10] = 4 * b / L
    k[4, 10] = 2 * b / L
    k = np.triu(k) + np.triu(k, 1).T
    T = la.block_diag(R, R, R, R)
    return T.T @ k @ T


def frame_stiffness(coords, elements, props, index) -> np.ndarray:
    n = len(index)
    K = np.zeros((n, n))
    for (a, b), p in zip(elements, props):
        ke = frame_element(coords[a], coords[b], *p)
        ids = [index[(int(a), c)] for c in range(6)] + [index[(int(b), c)] for c in range(6)]
        K[np.ix_(ids, ids)] += ke
    return K


def lumped_mass(index, node_mass: dict, node_inertia: dict | None = None) -> np.ndarray:
    """Diagonal mass: node_mass[node] on translations; node_inertia[node] = (Ixx, Iyy, Izz) on rotations."""
    n = len(index)
    m = np.zeros(n)
    for (node, comp), d in index.items():
        if comp < 3:
            m[d] = node_mass.get(node, 0.0)
        elif node_inertia is not None:
            m[d] = node_inertia.get(node, (0.0, 0.0, 0.0))[comp - 3]
    return np.diag(m)


# ----------------------------------------------------------------------------------------------------------------
# rigid-body kinematics
# ----------------------------------------------------------------------------------------------------------------
def rigid_body_transform(points, comps, ref=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(n,6) rigid-body modes: column j = unit translation (j<3) or unit rotation about axis j-3 through ``ref``.

    Translational DOF along e_c at point r:  u = t + theta x (r - ref);  rotational DOF c: theta_c.
    """
    points = np.atleast_2d(np.asarray(points, float))
    comps = np.asarray(comps, int)
    ref = np.asarray(ref, float)
    out = np.zeros((comps.size, 6))
    for d, (r, c) in enumerate(zip(points, comps)):
        if c < 3:
            out[d, c] = 1.0
            rr = r - ref
            for j in range(3):
                e = np.zeros(3)
                e[j] = 1.0
                out[d, 3 + j] = np.cross(e, rr)[c]
        else:
            out[d, c] = 1.0
    return out


def rigid_mass_analytic(coords, masses, inertias=None, ref=(0.0, 0.0, 0.0)) -> np.ndarray:
    """6x6 rigid mass about ``ref`` of point masses (and optional principal nodal inertias Ixx,Iyy,Izz), from
    first principles: [[m I, -m [r]x], [m [r]x, sum m (r.r I - r r^T) + J]]."""
    ref = np.asarray(ref, float)
    M6 = np.zeros((6, 6))
    for k, (r, m) in enumerate(zip(np.asarray(coords, float), masses)):
        rr = r - ref
        S = np.array([[0, -rr[2], rr[1]], [rr[2], 0, -rr[0]], [-rr[1], rr[0], 0]])
        M6[:3, :3] += m * np.eye(3)
        M6[:3, 3:] += -m * S
        M6[3:, :3] += m * S
        M6[3:, 3:] += m * (rr @ rr * np.eye(3) - np.outer(rr, rr))
        if inertias is not None:
            M6[3:, 3:] += np.diag(inertias[k])
    return M6


# ----------------------------------------------------------------------------------------------------------------
# models
# ----------------------------------------------------------------------------------------------------------------
def _tri(radius, z, phase):
    ang = phase + np.array([0.0, 2.0, 4.0]) * np.pi / 3.0
    return np.column_stack([radius * np.cos(ang), radius * np.sin(ang), np.full(3, z)])


def lv_truss(n_bays: int = 9, bay: float = 4.0, radius: float = 2.0, total_mass: float = 5.0e5, seed: int = 1):
    """Free-free triangular truss tower (launch vehicle).  3 nodes per level, level 0 at z=0 is the base.

    Bars: triangle edges at each level, 3 longerons and 2 crossed diagonals per side face and bay.  Nodal
    non-structural masses are perturbed (seeded) so that no roots are repeated by symmetry.
    Returns FEModel with info: ``interface_nodes`` (3 top nodes), ``force_dofs`` (J: base node 0 x,y,z and
    base nodes 1,2 z), ``node_mass``.
    """
    rng = np.random.default_rng(seed)
    coords = np.vstack([_tri(radius, k * bay, 0.5 * np.pi) for k in range(n_bays + 1)])
    n_nodes = coords.shape[0]
    els, ea = [], []
    A_long, A_diag, A_ring = 1.0e-2, 6.0e-2, 8.0e-2
    for k in range(n_bays + 1):
        for j in range(3):
            els.append((3 * k + j, 3 * k + (j + 1) % 3))
            ea.append(E_ST * A_ring)
    for k in range(n_bays):
        for j in range(3):
            a, b = 3 * k + j, 3 * k + (j + 1) % 3
            els.append((a, a + 3))
            ea.append(E_ST * A_long)
            els.append((a, b + 3))
            ea.append(E_ST * A_diag)
            els.append((b, a + 3))
            ea.append(E_ST * A_diag)
    els = np.array(els)
    ea = np.array(ea) * (1.0 + 0.1 * rng.uniform(-1, 1, len(els)))
    dof_node, dof_comp, index = _dof_table(n_nodes, 3)
    K = truss_stiffness(coords, els, ea, index)
    w = 1.0 + 0.3 * rng.uniform(-1, 1, n_nodes)
    w[:3] *= 2.0  # engine section heavier
    node_mass = dict(enumerate(total_mass * w / w.sum()))
    M = lumped_mass(index, node_mass)
    top = np.arange(3 * n_bays, 3 * n_bays + 3)
    model = FEModel(coords, dof_node, dof_comp, M, K, els, ea)
    force = np.concatenate([model.dofs_of(0), model.dofs_of(1, (2,)), model.dofs_of(2, (2,))])
    model.info.update(interface_nodes=top, force_dofs=force, node_mass=np.array([node_mass[i] for i in range(n_nodes)]))
    return model


def sc_truss(lv: FEModel, *, interface_mass: float = 0.0, node_masses=(6.0e3, 8.0e3, 7.0e3, 9.0e3), seed: int = 2):
    """Spacecraft truss on the three top LV nodes (statically indeterminate interface, 9 DOFs).

    Nodes: 3 interface nodes (coordinates of the LV top nodes), interior triangle rotated by 60 deg (antiprism,
    i.e. octahedral adapter), an offset apex.  Interior mass nodes carry ``node_masses``; interface nodes carry
    ``interface_mass`` each (0: massless interface DOFs).  The SC's own DOF order deliberately interleaves
    interface and interior nodes, and ``info['interface']`` lists the 9 interface DOFs in a permuted order with
    ``info['lv_interface']`` the matching LV DOFs.
    """
    rng = np.random.default_rng(seed)
    top = lv.info["interface_nodes"]
    z0 = lv.coords[top[0], 2]
    iface_xyz = lv.coords[top]
    inner = _tri(1.7, z0 + 2.5, 0.5 * np.pi + np.pi / 3.0)
    apex = np.array([[0.35, -0.25, z0 + 5.0]])
    # local node numbers: 0..2 interface (LV top nodes 0..2), 3..5 inner triangle, 6 apex
    coords = np.vstack([iface_xyz, inner, apex])
    els = []
    for j in range(3):
        els.append((j, (j + 1) % 3))  # adapter ring
        els.append((3 + j, 3 + (j + 1) % 3))  # inner ring
        els.append((3 + j, 6))  # apex legs
        els.append((6, j))  # long struts apex -> interface (redundant)
    # antiprism: inner node j sits between interface nodes j and j+1
    for j in range(3):
        els.append((3 + j, j))
        els.append((3 + j, (j + 1) % 3))
    els = np.array(els)
    A = 1.2e-2 * (1.0 + 0.2 * rng.uniform(-1, 1, len(els)))
    ea = E_AL * A
    node_order = [3, 1, 4, 6, 0, 5, 2]  # interleaved on purpose
    dof_node, dof_comp, index = _dof_table(7, 3, node_order)
    K = truss_stiffness(coords, els, ea, index)
    nm = {0: interface_mass, 1: interface_mass, 2: interface_mass}
    nm.update({3 + j: node_masses[j] for j in range(3)})
    nm[6] = node_masses[3]
    M = lumped_mass(index, nm)
    model = FEModel(coords, dof_node, dof_comp, M, K, els, ea)
    # interface in a permuted order: node 2 (y,x,z), node 0 (x,y,z), node 1 (z,x,y)
    plan = [(2, (1, 0, 2)), (0, (0, 1, 2)), (1, (2, 0, 1))]
    interface = np.concatenate([model.dofs_of(n, c) for n, c in plan])
    lv_interface = np.concatenate([lv.dofs_of(top[n], c) for n, c in plan])
    model.info.update(
        interface=interface,
        lv_interface=lv_interface,
        node_mass=np.array([nm[i] for i in range(7)]),
        interior=np.setdiff1d(np.arange(model.n_dof), interface),
    )
    return model


def sc_tripod(lv: FEModel, level: int, *, masses=(1.5e3, 1.0e3), seed: int = 3):
    """Small secondary payload on the 3 nodes of LV ``level``: two masses on offset tripods tied by one bar."""
    rng = np.random.default_rng(seed)
    base = np.arange(3 * level, 3 * level + 3)
    c = lv.coords[base]
    p1 = c.mean(0) + np.array([0.4, 0.3, 1.2])
    p2 = c.mean(0) + np.array([-0.5, 0.2, -1.0])
    coords = np.vstack([c, p1, p2])
    els = np.array([(3, 0), (3, 1), (3, 2), (4, 0), (4, 1), (4, 2), (3, 4)])
    ea = E_AL * 1.0e-3 * (1.0 + 0.2 * rng.uniform(-1, 1, len(els)))
    dof_node, dof_comp, index = _dof_table(5, 3)
    K = truss_stiffness(coords, els, ea, index)
    M = lumped_mass(index, {3: masses[0], 4: masses[1]})
    model = FEModel(coords, dof_node, dof_comp, M, K, els, ea)
    interface = np.concatenate([model.dofs_of(n) for n in range(3)])
    lv_interface = np.concatenate([lv.dofs_of(int(base[n])) for n in range(3)])
    model.info.update(interface=interface, lv_interface=lv_interface, node_mass=np.array([0, 0, 0, *masses], float),
                      interior=np.setdiff1d(np.arange(model.n_dof), interface))
    return model


def _tube(radius, t):
    A = 2 * np.pi * radius * t
    I = np.pi * radius**3 * t
    return (E_AL, G_AL, A, I, I, 2 * I)


def lv_stick(n_nodes: int = 16, length: float = 40.0, total_mass: float = 4.0e5, seed: int = 4):
    """Free-free beam-stick launch vehicle (6 DOFs per node), base node 0 at z=0, top node (interface) last."""
    rng = np.random.default_rng(seed)
    z = np.linspace(0.0, length, n_nodes)
    coords = np.column_stack([0.02 * np.sin(z), 0.01 * z, z])  # slight crookedness: no exact symmetry
    els = np.column_stack([np.arange(n_nodes - 1), np.arange(1, n_nodes)])
    props = [_tube(2.0, 0.008 * (1 + 0.2 * rng.uniform(-1, 1))) for _ in range(len(els))]
    dof_node, dof_comp, index = _dof_table(n_nodes, 6)
    K = frame_stiffness(coords, els, props, index)
    w = 1.0 + 0.3 * rng.uniform(-1, 1, n_nodes)
    m = total_mass * w / w.sum()
    inert = {k: (m[k] * 1.2 * (1 + 0.1 * rng.uniform()), m[k] * 1.3, m[k] * 2.0) for k in range(n_nodes)}
    M = lumped_mass(index, dict(enumerate(m)), inert)
    model = FEModel(coords, dof_node, dof_comp, M, K)
    top = n_nodes - 1
    model.info.update(
        interface_node=top,
        force_dofs=np.concatenate([model.dofs_of(0, (0, 1, 2)), model.dofs_of(1, (2,))]),
        node_mass=m,
        node_inertia=np.array([inert[k] for k in range(n_nodes)]),
    )
    return model


def sc_stick(lv: FEModel, *, masses=(4.0e3, 3.0e3, 2.5e3), interface_mass: float = 0.0, seed: int = 5):
    """Determinate spacecraft: an L-shaped frame cantilevered from the LV top node (6 interface DOFs).

    Local node 0 is the interface node (coordinates of the LV top node), nodes 1..3 carry masses and rotary
    inertias.  ``info['interface']`` = the 6 DOFs of node 0 in order x,y,z,rx,ry,rz.
    """
    rng = np.random.default_rng(seed)
    x0 = lv.coords[lv.info["interface_node"]]
    coords = np.vstack([x0, x0 + [0.0, 0.0, 2.0], x0 + [0.0, 0.0, 4.0], x0 + [1.5, 0.8, 4.3]])
    els = np.array([(0, 1), (1, 2), (2, 3)])
    props = [_tube(0.6, 0.006 * (1 + 0.2 * rng.uniform(-1, 1))) for _ in range(3)]
    node_order = [1, 0, 2, 3]
    dof_node, dof_comp, index = _dof_table(4, 6, node_order)
    K = frame_stiffness(coords, els, props, index)
    nm = {0: interface_mass, 1: masses[0], 2: masses[1], 3: masses[2]}
    ni = {k: (0.3 * nm[k], 0.35 * nm[k], 0.2 * nm[k]) for k in (1, 2, 3)}
    M = lumped_mass(index, nm, ni)
    model = FEModel(coords, dof_node, dof_comp, M, K)
    interface = model.dofs_of(0, range(6))
    model.info.update(
        interface=interface,
        lv_interface=lv.dofs_of(lv.info["interface_node"], range(6)),
        node_mass=np.array([nm[k] for k in range(4)]),
        node_inertia=np.array([ni.get(k, (0.0, 0.0, 0.0)) for k in range(4)]),
        interior=np.setdiff1d(np.arange(model.n_dof), interface),
    )
    return model


# ----------------------------------------------------------------------------------------------------------------
# assembly of the directly coupled physical model
# ----------------------------------------------------------------------------------------------------------------
@dataclass
class Assembled:
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    n_lv: int
    sc_map: list  # per SC: (n_sc_dof,) global DOF index of every SC DOF (interface -> LV DOF)


def assemble(lv_M, lv_K, attachments, lv_C=None) -> Assembled:
    """Directly assembled physical model.  Global DOFs = [all LV DOFs, interior DOFs of SC 1, SC 2, ...].

    ``attachments``: sequence of ``(M_sc, K_sc, C_sc_or_None, sc_interface_idx, lv_dof_idx)``; SC DOF
    ``sc_interface_idx[k]`` is identified with LV DOF ``lv_dof_idx[k]`` (shared), mass/damping/stiffness added.
    """
    n_lv = lv_M.shape[0]
    maps = []
    n = n_lv
    for Ms, Ks, Cs, sif, lif in attachments:
        ns = Ms.shape[0]
        mp = -np.ones(ns, dtype=int)
        mp[np.asarray(sif)] = np.asarray(lif)
        interior = np.setdiff1d(np.arange(ns), sif)
        mp[interior] = n + np.arange(interior.size)
        n += interior.size
        maps.append(mp)
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    M[:n_lv, :n_lv] = lv_M
    K[:n_lv, :n_lv] = lv_K
    if lv_C is not None:
        C[:n_lv, :n_lv] = lv_C
    for (Ms, Ks, Cs, _, _), mp in zip(attachments, maps):
        ix = np.ix_(mp, mp)
        M[ix] += Ms
        K[ix] += Ks
        if Cs is not None:
            C[ix] += Cs
    return Assembled(M, K, C, n_lv, maps)


# ----------------------------------------------------------------------------------------------------------------
# modes
# ----------------------------------------------------------------------------------------------------------------
def assembled_dof_geometry(lv: FEModel, scs, asm: Assembled):
    """(points (n,3), comps (n,)) of the global DOFs of :func:`assemble` (LV first, then SC interiors)."""
    n = asm.M.shape[0]
    pts = np.zeros((n, 3))
    comps = np.zeros(n, dtype=int)
    pts[: asm.n_lv] = lv.dof_coords()
    comps[: asm.n_lv] = lv.dof_comp
    for sc, mp in zip(scs, asm.sc_map):
        pts[mp] = sc.dof_coords()
        comps[mp] = sc.dof_comp
    return pts, comps


def free_free_modes(M, K):
    """All eigenpairs of K phi = w^2 M phi (scipy.linalg.eigh); returns (omega rad/s ascending, phi mass-normalised).

    Near-zero (rigid) eigenvalues, possibly slightly negative by roundoff, are returned as omega = 0."""
    lam, phi = la.eigh(K, M)
    return np.sqrt(np.clip(lam, 0.0, None)), phi


def elastic_hz(M, K, n_rigid=6):
    w, _ = free_free_modes(M, K)
    return np.sort(w)[n_rigid:] / (2 * np.pi)


def lv_modal_model(M, K, points, comps, interface_dofs, force_dofs, *, zeta=0.02, ref=(0.0, 0.0, 0.0),
                   n_elastic=None, n_rigid=6):
    """Modal model (Eq. 8-9) of a free-free structure with mass M, stiffness K; DOF d is component comps[d] at
    location points[d].

    Rigid modes: the geometric rigid-body transformation about ``ref`` (full 6x6 M_RR = Phi_R^T M Phi_R);
    elastic: mass-normalised eigenvectors of eigh (lowest ``n_elastic`` if given).  Returns dict(modal_mass,
    omega, zeta, phi (n,L), phi_interface, phi_force, M_RR).
    """
    phi_R = rigid_body_transform(points, comps, ref)
    w, phi = free_free_modes(M, K)
    phi_N = phi[:, n_rigid:]
    w_N = w[n_rigid:]
    if n_elastic is not None:
        phi_N, w_N = phi_N[:, :n_elastic], w_N[:n_elastic]
    Phi = np.hstack([phi_R, phi_N])
    M_RR = phi_R.T @ M @ phi_R
    L = Phi.shape[1]
    modal_mass = np.eye(L)
    modal_mass[:n_rigid, :n_rigid] = M_RR
    omega = np.concatenate([np.zeros(n_rigid), w_N])
    z = np.concatenate([np.zeros(n_rigid), np.full(w_N.size, zeta)])
    return dict(modal_mass=modal_mass, omega=omega, zeta=z, phi=Phi, phi_interface=Phi[np.asarray(interface_dofs, dtype=int)],
                phi_force=Phi[np.asarray(force_dofs, dtype=int)], M_RR=M_RR)


def fixed_interface_basis(M, K, interface):
    """Constraint modes phi_ai (n,I) (phi_ai[interface]=I, Guyan) and ALL fixed-interface modes phi_as (n,S),
    omega_s.  Used here only to build physical damping equivalent to a given modal damping."""
    n = M.shape[0]
    interface = np.asarray(interface)
    interior = np.setdiff1d(np.arange(n), interface)
    phi_ai = np.zeros((n, interface.size))
    phi_ai[interface] = np.eye(interface.size)
    phi_ai[interior] = -np.linalg.solve(K[np.ix_(interior, interior)], K[np.ix_(interior, interface)])
    lam, v = la.eigh(K[np.ix_(interior, interior)], M[np.ix_(interior, interior)])
    phi_as = np.zeros((n, interior.size))
    phi_as[interior] = v
    return phi_ai, phi_as, np.sqrt(lam)


def coupled_to_physical(case, scs) -> np.ndarray:
    """T (n_glob, n): the physical DOFs of the assembled model from the coupled coordinates [Q_l; q_s...].

    T uses the LV's modes of ``case`` and the library spacecraft ``scs``' own ``phi_ai``/``phi_as`` (their sign
    conventions are the library's)."""
    phi = case.lvm["phi"]
    L = phi.shape[1]
    n = L + sum(s.n_modes for s in scs)
    T = np.zeros((case.asm.M.shape[0], n))
    T[: case.asm.n_lv, :L] = phi
    col = L
    for sc_lib, sc_fe, mp in zip(scs, case.scs, case.asm.sc_map):
        interior = sc_fe.info["interior"]
        T[mp[interior], :L] = sc_lib.phi_ai[interior] @ phi[sc_fe.info["lv_interface"]]
        T[mp[interior], col:col + sc_lib.n_modes] = sc_lib.phi_as[interior]
        col += sc_lib.n_modes
    return T


def modal_to_physical(T, X):
    """Physical matrix P with T^T P T = X for square invertible T: P = T^-T X T^-1."""
    Ti = np.linalg.inv(T)
    P = Ti.T @ X @ Ti
    return 0.5 * (P + P.T)


def lv_physical_damping(M, Phi, modal_damping):
    """Physical LV damping whose projection on the full modal basis Phi is ``modal_damping`` (L=n)."""
    return modal_to_physical(Phi, modal_damping)


def equivalent_sc_damping(M, K, interface, zeta, c_ii=None):
    """Physical SC damping C with [phi_ai, phi_as]^T C [phi_ai, phi_as] = blockdiag(c_ii, diag(2 zeta omega_s))."""
    phi_ai, phi_as, w = fixed_interface_basis(M, K, interface)
    T = np.hstack([phi_ai, phi_as])
    I = phi_ai.shape[1]
    X = np.zeros((T.shape[1], T.shape[1]))
    if c_ii is not None:
        X[:I, :I] = c_ii
    X[I:, I:] = np.diag(2.0 * np.broadcast_to(zeta, w.shape) * w)
    return modal_to_physical(T, X)


def guyan_stiffness(K, interface):
    """Schur complement K_ii - K_in K_nn^-1 K_ni (statically condensed interface stiffness)."""
    n = K.shape[0]
    interface = np.asarray(interface)
    interior = np.setdiff1d(np.arange(n), interface)
    Kin = K[np.ix_(interface, interior)]
    return K[np.ix_(interface, interface)] - Kin @ np.linalg.solve(K[np.ix_(interior, interior)], Kin.T)


def nonclassical_c_ii(k_ii, scale, seed=7):
    """A symmetric PSD c_ii that does not damp interface rigid-body motion (null space of k_ii) and is NOT
    proportional to k_ii: c_ii = V R V^T with V spanning range(k_ii), R random SPD (seeded)."""
    rng = np.random.default_rng(seed)
    lam, V = np.linalg.eigh(0.5 * (k_ii + k_ii.T))
    keep = lam > 1e-9 * lam.max()
    V = V[:, keep]
    A = rng.standard_normal((V.shape[1], V.shape[1]))
    R = A @ A.T + V.shape[1] * np.eye(V.shape[1])
    c = V @ R @ V.T
    return scale * c / np.linalg.norm(c, 2)


# ----------------------------------------------------------------------------------------------------------------
# transient truth
# ----------------------------------------------------------------------------------------------------------------
def solve_physical(M, C, K, force, dt, *, input_dofs=None, x0=None, v0=None):
    """Exact response of M x'' + C x' + K x = S f(t) with f linear between samples (first-order hold).

    First-order form z = [x, v], z' = A z + B f.  Over one step with f = f_k + s (f_{k+1} - f_k), s in [0,1],
    the van Loan exponential of [[A h, B h, 0], [0, 0, I], [0, 0, 0]] gives z_{k+1} = F z_k + G1 f_k +
    G2 (f_{k+1} - f_k).  Stepping is in PHYSICAL coordinates (no modes).  ``force`` (n_steps, m) acts on
    ``input_dofs`` (default: all n DOFs).  Returns x, v, a each (n_steps, n); a = M^-1 (S f - C v - K x).
    """
    M = np.asarray(M, float)
    n = M.shape[0]
    force = np.asarray(force, float)
    n_steps, m = force.shape
    S = np.eye(n) if input_dofs is None else np.eye(n)[:, np.asarray(input_dofs)]
    assert S.shape[1] == m
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((n, m)), Minv @ S])
    W = np.zeros((2 * n + 2 * m, 2 * n + 2 * m))
    W[: 2 * n, : 2 * n] = A * dt
    W[: 2 * n, 2 * n: 2 * n + m] = B * dt
    W[2 * n: 2 * n + m, 2 * n + m:] = np.eye(m)
    E = la.expm(W)
    F = E[: 2 * n, : 2 * n]
    G1 = E[: 2 * n, 2 * n: 2 * n + m]
    G2 = E[: 2 * n, 2 * n + m:]
    z = np.zeros((n_steps, 2 * n))
    z[0, :n] = 0.0 if x0 is None else x0
    z[0, n:] = 0.0 if v0 is None else v0
    df = np.diff(force, axis=0)
    drive = force[:-1] @ G1.T + df @ G2.T
    Ft = F.T
    for k in range(n_steps - 1):
        z[k + 1] = z[k] @ Ft + drive[k]
    x, v = z[:, :n], z[:, n:]
    a = (force @ S.T - v @ C.T - x @ K.T) @ Minv.T
    return x, v, a


def smooth_force(n_steps, dt, n_ch, seed=11, scale=1.0e6, start_at_zero=True):
    """Seeded transient force samples (n_steps, n_ch): a half-sine pulse plus decaying random-phase sines
    (1-60 Hz) per channel, like a liftoff/engine transient.  ``start_at_zero=False`` keeps the (non-zero) value
    of the sines at t = 0 (force already acting at the initial instant)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps) * dt
    out = np.zeros((n_steps, n_ch))
    T = 0.15
    pulse = np.where(t < T, np.sin(np.pi * t / T), 0.0)
    for c in range(n_ch):
        f = rng.uniform(1.0, 60.0, 4)
        ph = rng.uniform(0, 2 * np.pi, 4)
        amp = rng.uniform(0.2, 1.0, 4)
        out[:, c] = rng.uniform(0.5, 1.0) * pulse + (amp * np.sin(2 * np.pi * np.outer(t, f) + ph)).sum(1) * np.exp(-t)
    if start_at_zero:
        out[0] = 0.0
    return scale * out


# ----------------------------------------------------------------------------------------------------------------
# ready-made scenarios (physical truth only; the tests build the library objects from these arrays)
# ----------------------------------------------------------------------------------------------------------------
@dataclass
class Case:
    lv: FEModel
    scs: list  # spacecraft FEModels
    sc_damping: list  # physical SC damping matrices (equivalent to the SC modal damping)
    lvm: dict  # LV-alone modal model (lv_modal_model)
    asm: Assembled  # directly coupled physical model with equivalent damping
    zeta_lv: float
    zeta_sc: float
    c_ii: list  # per SC (I,I) c_ii used for the equivalent damping (zeros if None)
    ref: np.ndarray

    def phi_interface(self, k=0):
        """LV mode shapes at SC k's interface DOFs, in that SC's interface order (I_k, L)."""
        return self.lvm["phi"][self.scs[k].info["lv_interface"]]

    def sc_physical(self, x, k=0):
        """Columns of a global physical history x (n_steps, n_glob) belonging to SC k, in the SC's DOF order."""
        return x[:, self.asm.sc_map[k]]

    def physical_hz(self):
        return elastic_hz(self.asm.M, self.asm.K)

    def total_rigid_mass(self):
        """6x6 rigid mass of the whole coupled physical model about ``ref`` from the nodal masses (first principles)."""
        pts = [self.lv.coords]
        ms = [self.lv.info["node_mass"]]
        ins = [self.lv.info.get("node_inertia", np.zeros((self.lv.coords.shape[0], 3)))]
        for sc in self.scs:
            pts.append(sc.coords)
            ms.append(sc.info["node_mass"])
            ins.append(sc.info.get("node_inertia", np.zeros((sc.coords.shape[0], 3))))
        return rigid_mass_analytic(np.vstack(pts), np.concatenate(ms), np.vstack(ins), self.ref)


def _case(lv, scs, *, zeta_lv, zeta_sc, c_ii, n_elastic, ref):
    if c_ii is None:
        c_ii = [None] * len(scs)
    c_list = [np.zeros((sc.info["interface"].size,) * 2) if c is None else np.asarray(c) for sc, c in zip(scs, c_ii)]
    sc_C = [equivalent_sc_damping(sc.M, sc.K, sc.info["interface"], zeta_sc, c) for sc, c in zip(scs, c_list)]
    full = lv_modal_model(lv.M, lv.K, lv.dof_coords(), lv.dof_comp, [], lv.info["force_dofs"], zeta=zeta_lv, ref=ref)
    lv_C = modal_to_physical(full["phi"], np.diag(2.0 * full["zeta"] * full["omega"]))
    lvm = full if n_elastic is None else lv_modal_model(lv.M, lv.K, lv.dof_coords(), lv.dof_comp, [],
                                                        lv.info["force_dofs"], zeta=zeta_lv, ref=ref,
                                                        n_elastic=n_elastic)
    asm = assemble(lv.M, lv.K, [(sc.M, sc.K, C, sc.info["interface"], sc.info["lv_interface"])
                                for sc, C in zip(scs, sc_C)], lv_C=lv_C)
    return Case(lv, list(scs), sc_C, lvm, asm, zeta_lv, zeta_sc, c_list, np.asarray(ref, float))


def truss_case(*, zeta_lv=0.02, zeta_sc=0.01, c_ii=None, interface_mass=0.0, n_elastic=None, tripod=False,
               ref=(0.3, -0.2, 30.0)) -> Case:
    """Truss LV + indeterminate truss SC on its top (+ optionally a tripod payload on level 4)."""
    lv = lv_truss()
    scs = [sc_truss(lv, interface_mass=interface_mass)]
    if tripod:
        scs.append(sc_tripod(lv, 4))
    return _case(lv, scs, zeta_lv=zeta_lv, zeta_sc=zeta_sc, c_ii=c_ii, n_elastic=n_elastic, ref=ref)


def stick_case(*, zeta_lv=0.02, zeta_sc=0.01, interface_mass=0.0, n_elastic=None, ref=(0.0, 0.0, 20.0)) -> Case:
    """Beam-stick LV + determinate (single node, 6 DOFs) frame SC."""
    lv = lv_stick()
    return _case(lv, [sc_stick(lv, interface_mass=interface_mass)], zeta_lv=zeta_lv, zeta_sc=zeta_sc, c_ii=None,
                 n_elastic=n_elastic, ref=ref)
