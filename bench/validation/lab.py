"""The validation campaign's laboratory: random FE-model SC/LV pairs, events, exact transients, statistics.

Is the GMSS "estimate of the bounds" a bound?  This module builds seeded, random but
physically consistent spacecraft / launch-vehicle pairs, forces them with several
event families, and compares, output by output, the GMSS bound (Eqs. 24-34, every
``payload`` option of the LV-alone analysis) with the exact coupled transient
(Eq. 12 integrated exactly, Eqs. 11, 30, 33 recovered).  ``bench/validate.py`` runs the
campaign and writes the figures; the package reads the shipped per-class table back through
:mod:`gmss_ros.dynamics.validation_status` ("bound" or "estimate, not bounded in validation").
Not installed with the package (``bench.validation.lab`` from a source checkout: ``bench/validate.py``,
``bench/validation_frontier.py``, ``test/test_validation.py``).

Model families (all physical finite-element models, assembled here, SI units, axis z
longitudinal; every random number from one ``numpy.random.Generator``):

``truss``
    Triangular truss-tower LV (3 DOFs per node, 6-10 bays), truss SC on the three top
    nodes: statically indeterminate interface (3 nodes x 3 translations, k_ii of rank 3).
    The SC is a tower of triangular antiprism levels (9 modes per level, + 3 for an apex)
    or, for 6 modes, two masses on tripods tied by a bar.  Member loads: bar axial forces.
``beam_legs``
    The same truss LV; a beam-stack SC (6 DOFs per node, lumped masses and inertias) on
    three beam legs pinned at the three interface nodes (their massless end rotations
    condensed exactly), like the paper's Galileo model: indeterminate, 9 interface DOFs.
    Member loads: the six end forces/moments of each stack beam and of each leg.
``beam_stick``
    Beam-stick LV (6 DOFs per node), beam-stack SC cantilevered from the LV top node:
    statically determinate interface (one node, 6 DOFs).  Member loads: beam end loads.

Spacecraft mass is a random fraction (2-30 %) of the LV mass, the first fixed-interface
frequency 8-50 Hz, the first LV elastic frequency 2-8 Hz; all LV modes are kept (the LV
modal model is the physical LV), all SC modes too (6-300).  SC damping 1 % (modal), LV
damping 1-2 %.

Event families (forces at the LV base, 4 components: 3 at the base node, 1 vertical at a
second base node):

``step``     liftoff-like thrust step (rise 20-100 ms) with a decaying ringing of 10-30 %
             at 5-40 Hz and lateral pulses of 5-25 %;
``sine``     a Hann-windowed sine burst (6-15 cycles) at one of the six lowest elastic
             LV frequencies, random direction mix;
``random``   band-limited random force (2-120 Hz, seeded), enveloped.

Outputs and figures: accelerations of the translational SC DOFs (Eq. 31 design column,
envelope over tunings), interface forces (displacement-based load transformation
``F_I = K_i· x`` of the massless interface DOFs, bounded by Eq. 33 and by Eq. 34) and
member loads (Eqs. 33, 34).  "Large" values are those whose transient is >= 50 % of the
largest transient of the same quantity group (kind and unit) in the case.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np
import scipy.linalg as sla

from gmss_ros.dynamics.bounds import gmss_bounds
from gmss_ros.dynamics.coupling import couple
from gmss_ros.dynamics.launch_vehicle import LaunchVehicle
from gmss_ros.dynamics.lv_alone import LVAloneIntegrator, LVAloneResponse
from gmss_ros.dynamics.monitor import DESIGN_BOUNDS
from gmss_ros.dynamics.options import PAYLOADS
from gmss_ros.dynamics.rigid import rigid_body_modes
from gmss_ros.dynamics.spacecraft import Spacecraft
# the kinds, rules and statuses the shipped table is keyed by (the package reads it with these)
from gmss_ros.dynamics import validation_status as VS
from gmss_ros.dynamics.validation_status import KINDS, LOAD_RULE, RULES, STATUS_BOUND, STATUS_ESTIMATE

FAMILIES = ("truss", "beam_legs", "beam_stick", "shell", "appendage")
#: The families of the first campaign: their pairs are drawn as then (same seeds, same cases).
FAMILIES_V1 = FAMILIES[:3]
EVENT_FAMILIES = ("step", "sine", "random")
#: A value is "large" when its transient is >= this fraction of its group's largest transient.
LARGE = 0.5
#: A bound holds when bound >= (1 - BOUND_RTOL) transient (round-off of two exact computations).
BOUND_RTOL = 1e-9

E_AL, E_ST, NU = 7.0e10, 2.0e11, 0.3
#: SC modes above this frequency are truncated (residual mass); the model keeps its mode count otherwise.
F_MAX_HZ = 30000.0


# ================================================================== elements
def _bar(xa: np.ndarray, xb: np.ndarray, ea: float) -> tuple[np.ndarray, np.ndarray]:
    """6x6 bar stiffness (x,y,z at a then b) and its 1x6 axial-force row."""
    d = xb - xa
    length = float(np.linalg.norm(d))
    e = d / length
    row = ea / length * np.concatenate([-e, e])
    return np.outer(np.concatenate([-e, e]), row), row[None, :]


def _beam(xa: np.ndarray, xb: np.ndarray, ea: float, ei: float, gj: float) -> np.ndarray:
    """12x12 global stiffness of a 3D Euler-Bernoulli beam (equal bending stiffness)."""
    d = xb - xa
    L = float(np.linalg.norm(d))
    ex = d / L
    ref = np.array([1.0, 0.0, 0.0]) if abs(ex[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    ez = np.cross(ex, ref)
    ez /= np.linalg.norm(ez)
    ey = np.cross(ez, ex)
    rot = np.vstack([ex, ey, ez])
    k = np.zeros((12, 12))
    k[np.ix_([0, 6], [0, 6])] = ea / L * np.array([[1.0, -1.0], [-1.0, 1.0]])
    k[np.ix_([3, 9], [3, 9])] = gj / L * np.array([[1.0, -1.0], [-1.0, 1.0]])
    bend = np.array([[12.0, 6 * L, -12.0, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                     [-12.0, -6 * L, 12.0, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]]) * ei / L**3
    k[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = bend
    flip = np.diag([1.0, -1.0, 1.0, -1.0])
    k[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = flip @ bend @ flip
    t = np.kron(np.eye(4), rot)
    return t.T @ k @ t


def _tube(radius: float, wall: float, e: float) -> tuple[float, float, float]:
    area = 2 * math.pi * radius * wall
    inertia = math.pi * radius**3 * wall
    return e * area, e * inertia, e / (2 * (1 + NU)) * 2 * inertia


class _Model:
    """Node-based assembler: nodes with 3 or 6 DOFs, bars and beams, lumped masses, member-load rows."""

    def __init__(self) -> None:
        self.coords: list = []
        self.ndof: list = []
        self.start: list = []
        self.n = 0
        self.K: dict = {}
        #: stiffness of other groups (``group`` set while their elements are added): kept apart for scaling
        self.K_groups: dict = {}
        self.group: str | None = None
        self.mass: dict = {}
        self.members: list = []  # (dof indices, rows (p, len(dofs)), labels, touches)
        self.member_group: list = []  # the stiffness group of each member (None: main)

    def node(self, xyz, ndof: int) -> int:
        self.coords.append(np.asarray(xyz, dtype=float))
        self.ndof.append(ndof)
        self.start.append(self.n)
        self.n += ndof
        return len(self.coords) - 1

    def dofs(self, node: int, comps: Iterable[int] | None = None) -> np.ndarray:
        comps = range(self.ndof[node]) if comps is None else comps
        return np.array([self.start[node] + c for c in comps], dtype=int)

    def _add(self, idx: np.ndarray, k: np.ndarray) -> None:
        K = self.K if self.group is None else self.K_groups.setdefault(self.group, {})
        for a, ia in enumerate(idx):
            for b, ib in enumerate(idx):
                K[(ia, ib)] = K.get((ia, ib), 0.0) + k[a, b]

    def bar(self, a: int, b: int, ea: float, *, member: bool = False, name: str = "") -> None:
        k, row = _bar(self.coords[a], self.coords[b], ea)
        idx = np.concatenate([self.dofs(a, (0, 1, 2)), self.dofs(b, (0, 1, 2))])
        self._add(idx, k)
        if member:
            self.members.append((idx, row, [name or f"bar{a}-{b}"], (a, b), ["N"]))
            self.member_group.append(self.group)

    def beam(self, a: int, b: int, props, *, member: bool = False, name: str = "") -> None:
        k = _beam(self.coords[a], self.coords[b], *props)
        idx = np.concatenate([self.dofs(a, range(6)), self.dofs(b, range(6))])
        self._add(idx, k)
        if member:
            nm = name or f"beam{a}-{b}"
            self.members.append((idx, k[:6], [f"{nm}_{c}" for c in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")], (a, b),
                                 ["N"] * 3 + ["Nm"] * 3))
            self.member_group.append(self.group)

    def lump(self, node: int, m: float, inertia=(0.0, 0.0, 0.0)) -> None:
        for c in range(3):
            d = self.start[node] + c
            self.mass[d] = self.mass.get(d, 0.0) + m
        if self.ndof[node] == 6:
            for c in range(3):
                d = self.start[node] + 3 + c
                self.mass[d] = self.mass.get(d, 0.0) + inertia[c]

    def matrices(self, group: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(M, K): K of the main elements (``group`` None) or of one group's (:attr:`K_groups`)."""
        K = np.zeros((self.n, self.n))
        for (a, b), v in (self.K if group is None else self.K_groups.get(group, {})).items():
            K[a, b] += v
        M = np.zeros((self.n, self.n))
        for d, v in self.mass.items():
            M[d, d] = v
        return M, 0.5 * (K + K.T)

    def member_matrix(self) -> tuple[np.ndarray, list, list, list]:
        rows, labels, touches, units = [], [], [], []
        for idx, r, lab, nodes, un in self.members:
            full = np.zeros((r.shape[0], self.n))
            full[:, idx] = r
            rows.append(full)
            labels += lab
            touches += [nodes] * len(lab)
            units += un
        return (np.vstack(rows) if rows else np.zeros((0, self.n))), labels, touches, units

    def member_rows_of(self, group: str | None) -> np.ndarray:
        """(rows of :meth:`member_matrix`,) bool: the member rows of elements of ``group``."""
        return np.concatenate([np.full(len(lab), g == group) for (_, _, lab, _, _), g
                               in zip(self.members, self.member_group)]) if self.members else np.zeros(0, bool)

    def dof_coords(self) -> tuple[np.ndarray, np.ndarray]:
        xyz = np.zeros((self.n, 3))
        comp = np.zeros(self.n, dtype=int)
        for k, (c, nd, s) in enumerate(zip(self.coords, self.ndof, self.start)):
            xyz[s:s + nd] = c
            comp[s:s + nd] = np.arange(nd)
        return xyz, comp


def _condense(M: np.ndarray, K: np.ndarray, drop: np.ndarray, C: np.ndarray | None = None):
    """Exact static condensation of massless DOFs ``drop``: (M_r, K_r, T (n, n_r), kept); C (p, n) -> C T."""
    n = M.shape[0]
    keep = np.setdiff1d(np.arange(n), drop)
    if drop.size == 0:
        return M, K, np.eye(n), keep
    if np.any(M[np.ix_(drop, drop)]):
        raise ValueError("condense: only massless DOFs can be condensed")
    T = np.zeros((n, keep.size))
    T[keep] = np.eye(keep.size)
    T[drop] = -np.linalg.solve(K[np.ix_(drop, drop)], K[np.ix_(drop, keep)])
    Kr = T.T @ K @ T
    return M[np.ix_(keep, keep)], 0.5 * (Kr + Kr.T), T, keep


# ================================================================== launch vehicles
def _tri(radius: float, z: float, phase: float) -> np.ndarray:
    ang = phase + np.array([0.0, 2.0, 4.0]) * np.pi / 3.0
    return np.column_stack([radius * np.cos(ang), radius * np.sin(ang), np.full(3, z)])


@dataclass
class _LV:
    model: _Model
    M: np.ndarray
    K: np.ndarray
    interface_nodes: list
    interface_dofs: np.ndarray
    force_dofs: np.ndarray
    mass: float


def _lv_truss(rng: np.random.Generator) -> _LV:
    n_bays = int(rng.integers(6, 11))
    bay = rng.uniform(3.0, 5.0)
    radius = rng.uniform(1.5, 2.5)
    total = rng.uniform(2e5, 1e6)
    m = _Model()
    nodes = [[m.node(p, 3) for p in _tri(radius, k * bay, 0.5 * np.pi)] for k in range(n_bays + 1)]
    for k in range(n_bays + 1):
        for j in range(3):
            m.bar(nodes[k][j], nodes[k][(j + 1) % 3], E_ST * 8e-2 * rng.uniform(0.9, 1.1))
    for k in range(n_bays):
        for j in range(3):
            a, b = nodes[k][j], nodes[k][(j + 1) % 3]
            m.bar(a, nodes[k + 1][j], E_ST * 1e-2 * rng.uniform(0.9, 1.1))
            m.bar(a, nodes[k + 1][(j + 1) % 3], E_ST * 6e-2 * rng.uniform(0.9, 1.1))
            m.bar(b, nodes[k + 1][j], E_ST * 6e-2 * rng.uniform(0.9, 1.1))
    w = rng.uniform(0.7, 1.3, 3 * (n_bays + 1))
    w[:3] *= 2.0
    for nd, wk in zip(range(3 * (n_bays + 1)), w):
        m.lump(nd, total * wk / w.sum())
    M, K = m.matrices()
    top = nodes[-1]
    force = np.concatenate([m.dofs(nodes[0][0], (0, 1, 2)), m.dofs(nodes[0][1], (2,))])
    iface = np.concatenate([m.dofs(n, (0, 1, 2)) for n in top])
    return _LV(m, M, K, top, iface, force, total)


def _ring(radius: float, z: float, p: int, phase: float) -> np.ndarray:
    ang = phase + 2.0 * np.pi * np.arange(p) / p
    return np.column_stack([radius * np.cos(ang), radius * np.sin(ang), np.full(p, z)])


def _lv_ring(rng: np.random.Generator, p: int) -> _LV:
    """Lattice-cylinder LV: rings of ``p`` nodes (3 DOFs), ring bars and chords, longitudinal and diagonal bars
    (a triangulated shell); the interface is the top ring (p nodes x 3 translations)."""
    n_bays = int(rng.integers(6, 11))
    bay = rng.uniform(3.0, 5.0)
    radius = rng.uniform(1.5, 2.5)
    total = rng.uniform(2e5, 1e6)
    m = _Model()
    nodes = [[m.node(q, 3) for q in _ring(radius, k * bay, p, 0.5 * np.pi)] for k in range(n_bays + 1)]
    for k in range(n_bays + 1):
        chords = {tuple(sorted((j, (j + 2) % p))) for j in range(p)}  # in-plane stiffness of the ring (no mechanism)
        for j in range(p):
            m.bar(nodes[k][j], nodes[k][(j + 1) % p], E_ST * 8e-2 * rng.uniform(0.9, 1.1))
        for a, b in sorted(chords):
            m.bar(nodes[k][a], nodes[k][b], E_ST * 4e-2 * rng.uniform(0.9, 1.1))
    for k in range(n_bays):
        for j in range(p):
            m.bar(nodes[k][j], nodes[k + 1][j], E_ST * 4e-2 * rng.uniform(0.9, 1.1))
            m.bar(nodes[k][j], nodes[k + 1][(j + 1) % p], E_ST * 3e-2 * rng.uniform(0.9, 1.1))
    w = rng.uniform(0.7, 1.3, p * (n_bays + 1))
    w[:p] *= 2.0
    for nd, wk in zip(range(p * (n_bays + 1)), w):
        m.lump(nd, total * wk / w.sum())
    M, K = m.matrices()
    top = nodes[-1]
    force = np.concatenate([m.dofs(nodes[0][0], (0, 1, 2)), m.dofs(nodes[0][1], (2,))])
    iface = np.concatenate([m.dofs(n, (0, 1, 2)) for n in top])
    return _LV(m, M, K, top, iface, force, total)


def _lv_stick(rng: np.random.Generator) -> _LV:
    n_nodes = int(rng.integers(10, 17))
    length = rng.uniform(30.0, 50.0)
    total = rng.uniform(2e5, 1e6)
    r = rng.uniform(1.5, 2.0)
    m = _Model()
    z = np.linspace(0.0, length, n_nodes)
    nodes = [m.node((0.02 * np.sin(zk), 0.01 * zk, zk), 6) for zk in z]
    for a, b in zip(nodes[:-1], nodes[1:]):
        m.beam(a, b, _tube(r, 0.008 * rng.uniform(0.8, 1.2), E_AL))
    w = rng.uniform(0.7, 1.3, n_nodes)
    for nd, wk in zip(nodes, w):
        mk = total * wk / w.sum()
        m.lump(nd, mk, (mk * r**2 / 2, mk * r**2 / 4 * rng.uniform(1, 1.3), mk * r**2 / 4))
    M, K = m.matrices()
    force = np.concatenate([m.dofs(nodes[0], (0, 1, 2)), m.dofs(nodes[1], (2,))])
    return _LV(m, M, K, [nodes[-1]], m.dofs(nodes[-1]), force, total)


# ================================================================== spacecraft
def _sc_truss(rng, lv: _LV, n_modes: int, sc_mass: float):
    """Truss SC on the 3 LV top nodes; returns (model, interface local DOFs, interface local node ids)."""
    m = _Model()
    top = [lv.model.coords[n] for n in lv.interface_nodes]
    z0 = top[0][2]
    iface = [m.node(p, 3) for p in top]
    interior: list = []
    if n_modes == 6:
        c = np.mean(top, axis=0)
        p1 = m.node(c + [0.4, 0.3, 1.2], 3)
        p2 = m.node(c + [-0.5, 0.2, 2.0], 3)
        for p in (p1, p2):
            for i in iface:
                m.bar(p, i, E_AL * 2e-3 * rng.uniform(0.8, 1.2), member=True)
        m.bar(p1, p2, E_AL * 2e-3, member=True)
        interior = [p1, p2]
    else:
        # rings of p nodes: n_modes = 3 p levels (+ 3 for an apex); p = 3 up to 63 modes, wider rings above
        p_ring = 3 if n_modes <= 63 and n_modes % 9 in (0, 3) else (10 if n_modes >= 300 else 5)
        per = 3 * p_ring
        levels = n_modes // per
        apex = n_modes % per == 3
        if levels * per + (3 if apex else 0) != n_modes or levels < 1:
            raise ValueError(f"n_modes: truss spacecraft needs 6, 9k (+3) up to 63, 15k or 300, got {n_modes}")
        h = rng.uniform(0.8, 1.6)
        prev = iface
        r0 = float(np.linalg.norm(top[0][:2]))
        ea = lambda: E_AL * 1.2e-2 * rng.uniform(0.8, 1.2)  # noqa: E731
        for k in range(levels):
            rad = r0 * (1.0 - 0.4 * k / max(levels, 1)) * rng.uniform(0.95, 1.05)
            ang = 0.5 * np.pi + (k + 1) * np.pi / p_ring + 2 * np.pi * np.arange(p_ring) / p_ring
            pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang), np.full(p_ring, z0 + (k + 1) * h)])
            cur = [m.node(q + rng.normal(0, 0.02, 3), 3) for q in pts]
            for j in range(p_ring):
                m.bar(cur[j], cur[(j + 1) % p_ring], ea(), member=True)
                if p_ring > 3:  # chords: no in-plane (ovalisation) mechanism of a wide ring
                    m.bar(cur[j], cur[(j + 2) % p_ring], ea(), member=True)
            if k == 0:
                for j in range(3):  # adapter ring (redundant struts between the interface nodes)
                    m.bar(iface[j], iface[(j + 1) % 3], ea(), member=True)
                for j in range(p_ring):  # each node of the first ring to its two nearest interface nodes
                    d = [np.linalg.norm(m.coords[cur[j]] - m.coords[i]) for i in iface]
                    for i in np.argsort(d)[:2]:
                        m.bar(cur[j], iface[int(i)], ea(), member=True)
            else:
                for j in range(p_ring):
                    m.bar(cur[j], prev[j], ea(), member=True)
                    m.bar(cur[j], prev[(j + 1) % p_ring], ea(), member=True)
            interior += cur
            prev = cur
        if apex:
            ap = m.node(np.mean([m.coords[q] for q in prev], axis=0) + [0.3, -0.2, h], 3)
            for q in prev:
                m.bar(ap, q, ea(), member=True)
            interior.append(ap)
    w = rng.uniform(0.5, 1.5, len(interior))
    for nd, wk in zip(interior, w):
        m.lump(nd, sc_mass * wk / w.sum())
    return m, np.concatenate([m.dofs(i) for i in iface]), iface


def _stack(rng, m: _Model, base_xyz, n_nodes: int, sc_mass: float, first: int | None):
    """Beam stack of n_nodes mass nodes above base_xyz (joined to node ``first`` if given); returns the nodes."""
    h = rng.uniform(0.6, 1.2)
    nodes = []
    prev = first
    w = rng.uniform(0.5, 1.5, n_nodes)
    rad = rng.uniform(0.4, 0.9) * max(1.0, n_nodes / 4.0) ** 0.5  # tall stacks wider: f_max / f_1 < ~1e3
    for k in range(n_nodes):
        xyz = np.asarray(base_xyz) + [rng.normal(0, 0.05), rng.normal(0, 0.05), (k + 1) * h]
        nd = m.node(xyz, 6)
        mk = sc_mass * w[k] / w.sum()
        m.lump(nd, mk, (mk * rad**2 * rng.uniform(0.3, 0.6), mk * rad**2 * rng.uniform(0.3, 0.6),
                        mk * rad**2 * rng.uniform(0.5, 1.0)))
        if prev is not None:
            m.beam(prev, nd, _tube(rad, 0.006 * rng.uniform(0.8, 1.2), E_AL), member=True)
        nodes.append(nd)
        prev = nd
    return nodes


def _sc_beam_legs(rng, lv: _LV, n_modes: int, sc_mass: float):
    if n_modes % 6:
        raise ValueError(f"n_modes: beam spacecraft needs a multiple of 6, got {n_modes}")
    m = _Model()
    top = [lv.model.coords[n] for n in lv.interface_nodes]
    iface = [m.node(p, 6) for p in top]
    c = np.mean(top, axis=0)
    nodes = _stack(rng, m, c + [0.0, 0.0, rng.uniform(0.5, 1.2)], n_modes // 6, sc_mass, None)
    for i in iface:
        m.beam(nodes[0], i, _tube(0.3, 0.01 * rng.uniform(0.8, 1.2), E_AL), member=True)
    return m, np.concatenate([m.dofs(i, (0, 1, 2)) for i in iface]), iface


def _sc_beam_stick(rng, lv: _LV, n_modes: int, sc_mass: float):
    if n_modes % 6:
        raise ValueError(f"n_modes: beam spacecraft needs a multiple of 6, got {n_modes}")
    m = _Model()
    base = m.node(lv.model.coords[lv.interface_nodes[0]], 6)
    _stack(rng, m, lv.model.coords[lv.interface_nodes[0]], n_modes // 6, sc_mass, base)
    return m, m.dofs(base), [base]


#: ring sizes of the ``shell`` family (nodes per ring of the LV top and of the SC cylinder)
SHELL_RINGS = (4, 6, 8)


def _shell_ring(n_modes: int, rng: np.random.Generator) -> int:
    """Nodes per ring of a ``shell`` pair of ``n_modes`` = 6 (p levels + 1) modes (drawn among those that fit)."""
    q, r = divmod(n_modes, 6)
    fits = [p for p in SHELL_RINGS if not r and q > 1 and (q - 1) % p == 0]
    if not fits:
        raise ValueError(f"n_modes: shell spacecraft needs 6 (p L + 1) modes with p in {SHELL_RINGS}, got {n_modes}")
    return int(rng.choice(fits))


def _sc_shell(rng, lv: _LV, n_modes: int, sc_mass: float):
    """Lattice-cylinder SC (stringers and frames as beams, diagonal shear bars, a spoked equipment deck) bolted to
    the p nodes of the LV's top ring: interface p nodes x 3 translations, indeterminate of degree 3p - 6."""
    p = len(lv.interface_nodes)
    levels = (n_modes // 6 - 1) // p
    m = _Model()
    top = [lv.model.coords[n] for n in lv.interface_nodes]
    z0 = top[0][2]
    r0 = float(np.linalg.norm(top[0][:2]))
    phase = float(np.arctan2(top[0][1], top[0][0]))
    iface = [m.node(q, 6) for q in top]
    h = rng.uniform(0.5, 1.0)
    frame = lambda: _tube(0.04, 0.003 * rng.uniform(0.8, 1.2), E_AL)  # noqa: E731
    for j in range(p):  # the SC's interface frame (redundant: the ring is bolted at every node)
        m.beam(iface[j], iface[(j + 1) % p], frame(), member=True, name=f"frame0_{j}")
    prev = iface
    rings = []
    for k in range(levels):
        cur = [m.node(q + rng.normal(0, 0.01, 3), 6) for q in _ring(r0, z0 + (k + 1) * h, p, phase)]
        for j in range(p):
            m.beam(prev[j], cur[j], frame(), member=True, name=f"stringer{k}_{j}")
            m.bar(prev[j], cur[(j + 1) % p], E_AL * 4e-4 * rng.uniform(0.8, 1.2), member=True,
                  name=f"shear{k}_{j}")
            m.beam(cur[j], cur[(j + 1) % p], frame(), member=True, name=f"frame{k + 1}_{j}")
        rings.append(cur)
        prev = cur
    deck = m.node([0.0, 0.0, z0 + levels * h + rng.uniform(0.0, 0.2)], 6)
    for j in range(p):  # spoked equipment deck (a plate idealised by radial beams)
        m.beam(prev[j], deck, _tube(0.06, 0.004 * rng.uniform(0.8, 1.2), E_AL), member=True, name=f"spoke{j}")
    deck_share = rng.uniform(0.2, 0.4)
    ring_nodes = [nd for ring in rings for nd in ring]
    w = rng.uniform(0.5, 1.5, len(ring_nodes))
    for nd, wk in zip(ring_nodes, w):
        mk = (1.0 - deck_share) * sc_mass * wk / w.sum()
        m.lump(nd, mk, tuple(mk * (0.15 * rng.uniform(0.7, 1.3)) ** 2 for _ in range(3)))
    md = deck_share * sc_mass
    m.lump(deck, md, (md * (0.4 * r0) ** 2 * rng.uniform(0.8, 1.2), md * (0.4 * r0) ** 2 * rng.uniform(0.8, 1.2),
                      md * (0.5 * r0) ** 2 * rng.uniform(0.8, 1.2)))
    return m, np.concatenate([m.dofs(i, (0, 1, 2)) for i in iface]), iface


def _sc_appendage(rng, lv: _LV, n_modes: int, sc_mass: float, determinate: bool):
    """Beam-stack bus (on three pinned legs, or cantilevered from one node) with a soft appendage: a boom of
    1-3 beam nodes from one bus node, its stiffness in group ``"app"`` (scaled apart: fixed-interface frequency
    below the LV's first mode).  Returns the model, interface DOFs and nodes; the model's ``boom`` attribute lists
    the appendage nodes (root excluded) and ``app_mass`` their mass."""
    if n_modes % 6 or n_modes < 12:
        raise ValueError(f"n_modes: appendage spacecraft needs a multiple of 6 >= 12, got {n_modes}")
    n_boom = int(min(rng.integers(1, 4), n_modes // 6 - 1))
    n_bus = n_modes // 6 - n_boom
    app_frac = float(rng.uniform(0.05, 0.2))
    m = _Model()
    if determinate:
        base = m.node(lv.model.coords[lv.interface_nodes[0]], 6)
        nodes = _stack(rng, m, lv.model.coords[lv.interface_nodes[0]], n_bus, (1 - app_frac) * sc_mass, base)
        iface, iface_dofs = [base], m.dofs(base)
    else:
        top = [lv.model.coords[n] for n in lv.interface_nodes]
        iface = [m.node(q, 6) for q in top]
        nodes = _stack(rng, m, np.mean(top, axis=0) + [0.0, 0.0, rng.uniform(0.5, 1.2)], n_bus,
                       (1 - app_frac) * sc_mass, None)
        for i in iface:
            m.beam(nodes[0], i, _tube(0.3, 0.01 * rng.uniform(0.8, 1.2), E_AL), member=True)
        iface_dofs = np.concatenate([m.dofs(i, (0, 1, 2)) for i in iface])
    root = nodes[int(rng.integers(len(nodes)))]
    ang = rng.uniform(0.0, 2.0 * np.pi)
    d = np.array([np.cos(ang), np.sin(ang), rng.uniform(-0.2, 0.2)])
    d /= np.linalg.norm(d)
    length = rng.uniform(2.0, 6.0)
    m.group = "app"
    prev, boom = root, []
    share = np.full(n_boom, 0.4 / max(n_boom - 1, 1)) if n_boom > 1 else np.ones(1)
    if n_boom > 1:
        share[-1] = 0.6  # the tip (panel, antenna reflector) carries most of the appendage's mass
    for k in range(n_boom):
        nd = m.node(m.coords[root] + length * (k + 1) / n_boom * d, 6)
        m.beam(prev, nd, _tube(0.05, 0.003 * rng.uniform(0.8, 1.2), E_AL), member=True, name=f"boom{k}")
        mk = app_frac * sc_mass * share[k]
        m.lump(nd, mk, tuple(mk * rng.uniform(0.3, 1.0) ** 2 for _ in range(3)))
        boom.append(nd)
        prev = nd
    m.group = None
    m.boom, m.app_mass = boom, app_frac * sc_mass
    return m, iface_dofs, iface


# ================================================================== pairs
@dataclass
class Pair:
    """One validation SC/LV pair: library objects plus the output classification."""

    family: str
    seed: int
    sc: Spacecraft
    lv: LaunchVehicle
    phi_force: np.ndarray
    meta: dict
    #: per kind: (n_outputs,) group names (unit groups) and output classes
    groups: dict = field(default_factory=dict)
    classes: dict = field(default_factory=dict)
    n_iface_rows: int = 0
    #: per kind: {name: (n_outputs,) array} model features of the outputs (``low_share``: share of the modal gain
    #: from SC modes below the LV's first elastic mode, :func:`~gmss_ros.dynamics.validation_status.low_mode_share`;
    #: ``on_appendage``: the output is a DOF of the ``appendage`` family's boom, or a member of it)
    features: dict = field(default_factory=dict)
    #: the physical matrices (for independent checks): sc_M, sc_K, sc_interface, lv_M, lv_K, lv_interface,
    #: lv_force, lv_phi (all LV modes, the columns of ``lv``), sc_members (C over the SC DOFs)
    physical: dict = field(default_factory=dict)


def _scale_sc_frequency(M, K, iface, f_target):
    o = np.setdiff1d(np.arange(M.shape[0]), iface)
    lam = sla.eigh(K[np.ix_(o, o)], M[np.ix_(o, o)], eigvals_only=True, subset_by_index=[0, 0])[0]
    return (2 * np.pi * f_target) ** 2 / lam


def _first_fixed_interface_hz(M: np.ndarray, K: np.ndarray, held: np.ndarray) -> float:
    o = np.setdiff1d(np.arange(M.shape[0]), held)
    lam = sla.eigh(K[np.ix_(o, o)], M[np.ix_(o, o)], eigvals_only=True, subset_by_index=[0, 0])[0]
    return float(np.sqrt(max(lam, 0.0)) / (2 * np.pi))


def make_pair(seed: int, family: str, n_modes: int, mass_ratio: float) -> Pair:
    """A seeded SC/LV pair of ``family`` with ``n_modes`` SC modes and SC/LV mass ratio ``mass_ratio``."""
    rng = np.random.default_rng(seed)
    determinate = family == "beam_stick"
    if family == "appendage":
        determinate = bool(rng.uniform() < 0.5)
        lv = _lv_stick(rng) if determinate else _lv_truss(rng)
    elif family == "shell":
        lv = _lv_ring(rng, _shell_ring(n_modes, rng))
    elif family in FAMILIES:
        lv = _lv_stick(rng) if family == "beam_stick" else _lv_truss(rng)
    else:
        raise ValueError(f"family: must be one of {FAMILIES}, got {family!r}")
    # LV first elastic frequency 2-8 Hz
    lam = sla.eigh(lv.K, lv.M, eigvals_only=True)
    f1_lv = rng.uniform(2.0, 8.0)
    lv_scale = (2 * np.pi * f1_lv) ** 2 / lam[6]
    K_lv = lv.K * lv_scale
    sc_mass = mass_ratio * lv.mass
    extra: dict = {}
    if family == "appendage":
        scm, iface_local, iface_nodes = _sc_appendage(rng, lv, n_modes, sc_mass, determinate)
    else:
        builder = {"truss": _sc_truss, "beam_legs": _sc_beam_legs, "beam_stick": _sc_beam_stick,
                   "shell": _sc_shell}[family]
        scm, iface_local, iface_nodes = builder(rng, lv, n_modes, sc_mass)
    M_s, K_s = scm.matrices()
    C_mem, mem_labels, mem_touch, mem_units = scm.member_matrix()
    xyz, comp = scm.dof_coords()
    # massless DOFs to condense: rotations of the leg/interface nodes not in the interface set
    massless = np.array([d for d in range(scm.n) if M_s[d, d] == 0.0 and d not in set(iface_local)], dtype=int)
    M_s, K_s, T, keep = _condense(M_s, K_s, massless)
    C_mem = C_mem @ T
    xyz, comp = xyz[keep], comp[keep]
    pos = {d: k for k, d in enumerate(keep)}
    iface = np.array([pos[d] for d in iface_local])
    f1_sc = float(np.exp(rng.uniform(np.log(8.0), np.log(50.0))))
    if family != "appendage":
        s = _scale_sc_frequency(M_s, K_s, iface, f1_sc)
        K_s, C_mem = K_s * s, C_mem * s
    else:
        # the bus (main group; the appendage's own stiffness touches no condensed DOF: K_app just restricted) at
        # f1_sc with the appendage held; then the appendage's stiffness scaled until the whole spacecraft's first
        # fixed-interface mode is at f_app, 30-80 % of the LV's first elastic frequency
        K_app = scm.matrices("app")[1][np.ix_(keep, keep)]
        boom = np.concatenate([[pos[d] for d in scm.dofs(nd)] for nd in scm.boom])
        s_bus = _scale_sc_frequency(M_s, K_s, np.concatenate([iface, boom]), f1_sc)
        f_app = float(f1_lv * rng.uniform(0.3, 0.8))
        o = boom
        lam_app = sla.eigh(K_app[np.ix_(o, o)], M_s[np.ix_(o, o)], eigvals_only=True, subset_by_index=[0, 0])[0]
        # secant on log f(log s_app), from the appendage cantilevered from a rigid bus (f grows with s_app)
        x0 = math.log((2 * np.pi * f_app) ** 2 / lam_app)
        g0 = math.log(_first_fixed_interface_hz(M_s, s_bus * K_s + math.exp(x0) * K_app, iface) / f_app)
        x1 = x0 - 2.0 * g0
        for _ in range(40):
            g1 = math.log(_first_fixed_interface_hz(M_s, s_bus * K_s + math.exp(x1) * K_app, iface) / f_app)
            if abs(g1) < 1e-9 or g1 == g0:
                break
            x0, g0, x1 = x1, g1, x1 - g1 * (x1 - x0) / (g1 - g0)
        if abs(g1) > 1e-6:
            raise ValueError(f"appendage: first fixed-interface mode not placed at {f_app:.4g} Hz")
        s_app = math.exp(x1)
        app_rows = scm.member_rows_of("app")
        C_mem = C_mem * np.where(app_rows, s_app, s_bus)[:, None]
        K_s = s_bus * K_s + s_app * K_app
        extra = dict(f_app_hz=f_app, app_mass_fraction=float(scm.app_mass / sc_mass), n_boom=len(scm.boom),
                     app_dofs=np.sort(boom))
    # interface forces: F_I = K_i. x (massless interface DOFs; the damping force is not in the bound)
    C_if = K_s[iface]
    n_if = iface.size
    C_all = np.vstack([C_if, C_mem])
    kw = dict(zeta=0.01, interface_coords=xyz[iface], interface_components=comp[iface], member_coefficients=C_all,
              member_labels=[f"F_I{k}" for k in range(n_if)] + mem_labels, name=family)
    sc = Spacecraft.from_physical(M_s, K_s, iface, **kw)
    if sc.frequencies_hz[-1] > F_MAX_HZ:
        # modes above F_MAX_HZ go to the residual mass (Eq. 6): the exact integrator's rigid-mode test is
        # relative (1e-9 of the largest eigenvalue) and a 1e5 frequency spread would defeat it
        sc = Spacecraft.from_physical(M_s, K_s, iface, n_modes=int(np.sum(sc.frequencies_hz <= F_MAX_HZ)), **kw)
    # LV modal model: all modes; rigid modes about the origin (full M_RR), elastic unit-mass
    lxyz, lcomp = lv.model.dof_coords()
    phi_R = rigid_body_modes(lxyz, lcomp)
    w2, vec = sla.eigh(K_lv, lv.M)
    phi_N = vec[:, 6:]
    Phi = np.hstack([phi_R, phi_N])
    L = Phi.shape[1]
    MM = np.eye(L)
    MM[:6, :6] = phi_R.T @ lv.M @ phi_R
    omega = np.concatenate([np.zeros(6), np.sqrt(w2[6:])])
    zeta_lv = rng.uniform(0.01, 0.02)
    lvo = LaunchVehicle(MM, omega, np.concatenate([np.zeros(6), np.full(L - 6, zeta_lv)]),
                        Phi[lv.interface_dofs], phi_force=Phi[lv.force_dofs])
    # output groups and classes
    # classes decided from the model by the package's rule (the classes a user's outputs get)
    trans = comp < 3
    acc_groups = np.where(trans, "m/s2", "rad/s2")
    classes = VS.output_classes(sc, lv=lvo)
    acc_classes = classes["acceleration"]
    if_comp = comp[iface]
    if_groups = np.where(if_comp < 3, "N", "Nm")
    if_classes = classes["interface_force"]
    mem_classes = classes["member_load"][n_if:]
    mem_groups = np.array(mem_units, dtype=object)
    meta = dict(family=family, seed=int(seed), n_modes=int(sc.n_modes), n_dof_modes=int(n_modes), mass_ratio=float(mass_ratio),
                sc_mass=float(sc_mass), lv_mass=float(lv.mass), f1_sc_hz=f1_sc, f1_lv_hz=float(f1_lv),
                lv_modes=int(L), n_interface=int(n_if), determinate=bool(determinate), zeta_lv=float(zeta_lv),
                n_members=int(C_mem.shape[0]), **extra)
    on_app = np.zeros(comp.size, dtype=bool)
    on_app[extra.get("app_dofs", np.zeros(0, int))] = True
    mem_app = (np.abs(C_mem[:, on_app]) > 0).any(axis=1) if on_app.any() else np.zeros(C_mem.shape[0], bool)
    features = {"acceleration": {"low_share": VS.low_mode_share(sc, lvo), "on_appendage": on_app},
                "interface_force": {"low_share": VS.low_mode_share(sc, lvo, C_if), "on_appendage": np.zeros(n_if, bool)},
                "member_load": {"low_share": VS.low_mode_share(sc, lvo, C_mem), "on_appendage": mem_app,
                                "iface_nodes": VS.interface_nodes_touched(sc)[n_if:]}}
    return Pair(family, int(seed), sc, lvo, Phi[lv.force_dofs], meta, features=features,
                groups={"acceleration": acc_groups, "interface_force": if_groups, "member_load": mem_groups},
                classes={"acceleration": acc_classes, "interface_force": if_classes, "member_load": mem_classes},
                n_iface_rows=n_if,
                physical=dict(sc_M=M_s, sc_K=K_s, sc_interface=iface, lv_M=lv.M, lv_K=K_lv,
                              lv_interface=lv.interface_dofs, lv_force=lv.force_dofs, lv_phi=Phi, sc_members=C_mem,
                              sc_node_mass=float(np.trace(M_s[np.ix_(comp == 0, comp == 0)]))))


# ================================================================== events
def event_duration(pair: Pair, duration: float) -> float:
    """Event length for ``pair``: ``duration``, or two periods of its lowest mode (SC fixed-interface or LV
    elastic) when that is longer, rounded up to 0.5 s (a soft appendage below 1 Hz needs a few seconds to reach its
    peak response; the first campaign's pairs, lowest mode >= 2 Hz, keep 1 s)."""
    f_min = min(float(pair.sc.frequencies_hz.min()) if pair.sc.n_modes else math.inf,
                float(pair.lv.omega[~pair.lv.rigid].min()) / (2 * math.pi))
    return float(max(duration, math.ceil(2.0 / f_min / 0.5) * 0.5))


def make_event(rng: np.random.Generator, kind: str, pair: Pair, dt: float, duration: float) -> np.ndarray:
    """Physical forces (n_steps, 4) at the LV base for one event of family ``kind``, N."""
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    thrust = 3.0 * 9.80665 * (pair.meta["lv_mass"] + pair.meta["sc_mass"])  # ~3 g longitudinal scale
    F = np.zeros((n, 4))
    if kind == "step":
        t0 = rng.uniform(0.02, 0.1)
        rise = rng.uniform(0.02, 0.1)
        ramp = np.clip((t - t0) / rise, 0.0, 1.0)
        ring = rng.uniform(0.1, 0.3) * np.sin(2 * np.pi * rng.uniform(5, 40) * (t - t0)) * np.exp(
            -np.clip(t - t0, 0, None) / rng.uniform(0.1, 0.5)) * (t > t0 + rise)
        F[:, 2] = thrust * (ramp + ring)
        split = rng.uniform(0.3, 0.7)
        F[:, 3] = F[:, 2] * (1 - split)
        F[:, 2] *= split
        for c in (0, 1):
            tp = t0 + rng.uniform(0.0, 0.3)
            T = rng.uniform(0.03, 0.2)
            F[:, c] = rng.uniform(0.05, 0.25) * thrust * np.where((t > tp) & (t < tp + T),
                                                                  np.sin(np.pi * (t - tp) / T), 0.0)
    elif kind == "sine":
        el = pair.lv.omega[~pair.lv.rigid]
        w = float(rng.choice(np.sort(el)[:6]))
        cycles = rng.uniform(6, 15)
        T = cycles * 2 * np.pi / w
        t0 = rng.uniform(0.0, 0.05)
        win = np.where((t > t0) & (t < t0 + T), np.sin(np.pi * (t - t0) / T) ** 2, 0.0)
        d = rng.normal(size=4)
        d /= np.linalg.norm(d)
        F = 0.2 * thrust * np.outer(win * np.sin(w * (t - t0)), d)
    elif kind == "random":
        from scipy.signal import butter, sosfilt

        sos = butter(4, [2.0, min(120.0, 0.4 / dt)], btype="band", fs=1.0 / dt, output="sos")
        x = sosfilt(sos, rng.normal(size=(n, 4)), axis=0)
        env = np.clip(t / 0.05, 0, 1) * np.exp(-np.clip(t - rng.uniform(0.2, 0.6), 0, None) / 0.3)
        x *= env[:, None]
        x /= np.abs(x).max(axis=0, keepdims=True)
        F = 0.2 * thrust * x * rng.uniform(0.3, 1.0, 4)
    else:
        raise ValueError(f"kind: must be one of {EVENT_FAMILIES}, got {kind!r}")
    F[0] = 0.0
    return F


# ================================================================== one case
def run_pair(pair: Pair, events: Sequence[tuple[str, np.ndarray]], dt: float,
             payloads: Sequence[str] = PAYLOADS) -> list:
    """Exact transient and GMSS bounds of every event: one record per event.

    Returns dicts with ``event`` (family), ``transient`` {kind: (n,)}, ``bound``
    {payload: {kind: {rule: (n,)}}}.
    """
    integ = couple(pair.lv, pair.sc).integrator(dt)
    alone = {payload: LVAloneIntegrator(pair.lv, dt, payload=payload, spacecraft=pair.sc) for payload in payloads}
    n_if = pair.n_iface_rows
    out = []
    for kind, F_J in events:
        F_l = F_J @ pair.phi_force
        integ.reset()
        res = integ.step(F_l)
        tr = {"acceleration": np.abs(res.sc_acceleration()).max(axis=0),
              "interface_force": np.abs(res.interface_force()).max(axis=0),
              "member_load": np.abs(res.member_loads()[:, n_if:]).max(axis=0)}
        bnd = {}
        for payload in payloads:
            alone[payload].reset()
            Q, Qdd = alone[payload].step(F_l)
            resp = LVAloneResponse(time=dt * np.arange(Q.shape[0]), dt=dt, Q=Q, Qdd=Qdd, payload=payload)
            b = gmss_bounds(pair.sc, pair.lv, resp)
            # design columns as the nodes form them (monitor.DESIGN_BOUNDS on the tuning envelopes); a load rule
            # is the acceleration rule it goes with (LOAD_RULE): Eq. 34 the modal-acceleration form, Eq. 33 the other
            A31, A32 = b.A_eq31.max(axis=0), b.A_eq32.max(axis=0)
            F33, F34 = b.F_eq33.max(axis=0), b.F_eq34.max(axis=0)
            acc_rule = {v: k for k, v in LOAD_RULE.items()}
            loads = {r: DESIGN_BOUNDS[acc_rule[r]](F34, F33) for r in RULES["member_load"]}
            bnd[payload] = {"acceleration": {r: DESIGN_BOUNDS[r](A31, A32) for r in RULES["acceleration"]},
                            "interface_force": {r: f[:n_if] for r, f in loads.items()},
                            "member_load": {r: f[n_if:] for r, f in loads.items()}}
        out.append({"event": kind, "transient": tr, "bound": bnd})
    return out


# ================================================================== statistics
def large_mask(transient: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """(n,) bool: validated outputs (not ``rad/s2``, transient > 0) whose transient is at least :data:`LARGE` of
    the largest of the same unit group in the case."""
    use = (groups != "rad/s2") & (transient > 0)
    large = np.zeros(transient.size, dtype=bool)
    for g in np.unique(groups[use]):
        sel = use & (groups == g)
        large[sel] = transient[sel] >= LARGE * transient[sel].max()
    return large


def _quantiles(r: np.ndarray) -> dict:
    if r.size == 0:
        return {"n": 0}
    q = np.percentile(r, [0, 5, 50, 95, 100])
    return {"n": int(r.size), "bounded": float(np.mean(r >= 1.0 - BOUND_RTOL)),
            "within_5pct": float(np.mean(r >= 0.95)), "within_10pct": float(np.mean(r >= 0.90)), "min": float(q[0]),
            "p5": float(q[1]), "median": float(q[2]), "p95": float(q[3]), "max": float(q[4])}


class Collector:
    """Accumulates bound / transient ratios per (payload, rule, kind, family, class, size)."""

    def __init__(self) -> None:
        self.ratios: dict = {}
        self.envelope: dict = {}
        self.cases = 0
        self.pairs = 0
        self.worst: dict = {}

    def _put(self, store: dict, key: tuple, r: np.ndarray) -> None:
        store.setdefault(key, []).append(np.asarray(r, dtype=float))

    def add(self, pair: Pair, records: list) -> None:
        self.pairs += 1
        self.cases += len(records)
        fam = pair.family
        for rec in records:
            for kind in KINDS:
                tr = rec["transient"][kind]
                grp, cls = pair.groups[kind], pair.classes[kind]
                large = large_mask(tr, grp)
                ok = (grp != "rad/s2") & (tr > 0)
                for payload, bk in rec["bound"].items():
                    for rule, b in bk[kind].items():
                        r = np.divide(b, tr, out=np.full(tr.shape, np.inf), where=tr > 0)
                        for c in np.unique(cls[ok]):
                            for size, m in (("large", large), ("small", ~large)):
                                sel = ok & m & (cls == c)
                                if sel.any():
                                    self._put(self.ratios, (payload, rule, kind, fam, c, size), r[sel])
                        j = np.flatnonzero(ok)
                        if j.size:
                            k = j[np.argmin(r[j])]
                            wkey = (payload, rule, kind)
                            if wkey not in self.worst or r[k] < self.worst[wkey]["ratio"]:
                                self.worst[wkey] = {"ratio": float(r[k]), "pair": pair.meta, "event": rec["event"],
                                                    "output": int(k), "class": str(cls[k])}
        # envelope over the events of each event family (the paper's "average factor")
        for ev in EVENT_FAMILIES:
            recs = [r for r in records if r["event"] == ev]
            if not recs:
                continue
            for kind in KINDS:
                tr = np.max([r["transient"][kind] for r in recs], axis=0)
                grp, cls = pair.groups[kind], pair.classes[kind]
                use = (grp != "rad/s2") & (tr > 0)
                large = large_mask(tr, grp)
                for payload in recs[0]["bound"]:
                    for rule in recs[0]["bound"][payload][kind]:
                        b = np.max([r["bound"][payload][kind][rule] for r in recs], axis=0)
                        r = np.divide(b, tr, out=np.full(tr.shape, np.inf), where=tr > 0)
                        for c in np.unique(cls[use]):
                            sel = use & large & (cls == c)
                            if sel.any():
                                self._put(self.envelope, (payload, rule, kind, pair.family, c, ev), r[sel])

    def summary(self) -> dict:
        """Nested figures: ``table`` rows per (payload, rule, kind, family, class, size) and aggregates."""
        rows = []
        for key, parts in sorted(self.ratios.items()):
            r = np.concatenate(parts)
            rows.append(dict(zip(("payload", "rule", "kind", "family", "class", "size"), key), **_quantiles(r)))
        env = []
        for key, parts in sorted(self.envelope.items()):
            r = np.concatenate(parts)
            env.append(dict(zip(("payload", "rule", "kind", "family", "class", "event"), key), **_quantiles(r)))
        agg = []
        keys = {(k[0], k[1], k[2]) for k in self.ratios}
        for payload, rule, kind in sorted(keys):
            allr = [np.concatenate(v) for k, v in self.ratios.items() if k[:3] == (payload, rule, kind)]
            large = [np.concatenate(v) for k, v in self.ratios.items() if k[:3] == (payload, rule, kind)
                     and k[5] == "large"]
            small = [np.concatenate(v) for k, v in self.ratios.items() if k[:3] == (payload, rule, kind)
                     and k[5] == "small"]
            envr = [np.concatenate(v) for k, v in self.envelope.items() if k[:3] == (payload, rule, kind)]
            agg.append({"payload": payload, "rule": rule, "kind": kind,
                        "all": _quantiles(np.concatenate(allr)),
                        "large": _quantiles(np.concatenate(large)) if large else {"n": 0},
                        "small": _quantiles(np.concatenate(small)) if small else {"n": 0},
                        "envelope_large": _quantiles(np.concatenate(envr)) if envr else {"n": 0}})
        worst = [dict(payload=k[0], rule=k[1], kind=k[2], **v) for k, v in sorted(self.worst.items())]
        return {"cases": self.cases, "pairs": self.pairs, "aggregate": agg, "table": rows, "envelope": env,
                "worst": worst}


def status_table(summary: dict, *, threshold: float = 0.95) -> dict:
    """``{payload: {rule: {kind: {class: status}}}}`` from a campaign summary (the ``status`` table of the shipped
    summary, read by :func:`gmss_ros.dynamics.validation_status.output_status`).

    An output class is a "bound" when the bound held for at least ``threshold`` of its
    validated values (all families and sizes together), else "estimate, not bounded in validation".
    """
    acc: dict = {}
    for row in summary["table"]:
        key = (row["payload"], row["rule"], row["kind"], row["class"])
        n, b = acc.get(key, (0, 0.0))
        acc[key] = (n + row["n"], b + row["n"] * row.get("bounded", 0.0))
    out: dict = {}
    for (payload, rule, kind, cls), (n, b) in acc.items():
        frac = b / n if n else 0.0
        out.setdefault(payload, {}).setdefault(rule, {}).setdefault(kind, {})[cls] = {
            "status": STATUS_BOUND if frac >= threshold else STATUS_ESTIMATE, "bounded": frac, "n": n}
    return out


def to_jsonable(x: Any) -> Any:
    """numpy scalars/arrays -> Python (for json.dump)."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
