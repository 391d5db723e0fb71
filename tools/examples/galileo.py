"""The paper's numerical example: a Galileo-like spacecraft on a Shuttle/Centaur-like LV.

The paper (J. Spacecraft 1984, "Numerical Example", Table 1, Figs. 1-2) gives only the
characteristics of its models: a spacecraft (SC) with masses M_x, M_y, M_z and a roll
inertia I_x at nodes 1, 2, 3, flexible elements to a statically indeterminate
interface of nodes 6, 7, 8 (three translations each), 12 fixed-interface modes from
23.78 to 267.3 Hz and 0.144e6 kg; a free-free launch vehicle (LV) with 6 rigid and 57
elastic modes from 1.2 to 193.0 Hz and 1.615e6 kg, forced at a location J in the
longitudinal (1) and two lateral (2, 3) directions.  This module builds physical
finite-element models with exactly those characteristics and a liftoff-like forcing;
everything is deterministic (no random numbers).  ``docs/example.md`` describes the
design, ``tools/make_galileo.py`` writes the files in ``config/`` and ``bags/`` (the package
ships those files; this generator is not installed).

Conventions
-----------
* SI units: m, kg, N, s, rad.  Global axes: ``x`` longitudinal (up, DOF 1), ``y`` and
  ``z`` lateral (DOFs 2, 3); the origin is the centre of the SC/LV separation plane.
* DOF labels ``n<node>_d<k>``: k = 1..6 for x, y, z, rx, ry, rz (NASTRAN components).
* Both substructures list their interface DOFs in the same order:
  ``n6_d1, n6_d2, n6_d3, n7_d1, ..., n8_d3``.

Spacecraft (physical model, 21 DOFs)
------------------------------------
A three-station stack on an axis: node 1 (upper module) over node 2 (bus) over node 3
(lower module), joined by two 3D Euler-Bernoulli beams (upper and lower bus), and an
adapter of three beams ("legs") from a rigid ring on node 3 down to the separation
fittings 6, 7, 8, pinned there (ball joints).  Massless rotations (ry, rz at 1-3 and
all rotations at 6-8) are removed by exact static condensation, leaving x, y, z, rx at
nodes 1-3 (12 interior DOFs) and x, y, z at 6-8 (9 interface DOFs: indeterminate,
k_ii has rank 9 - 6 = 3).  Nominal titanium tube sections are scaled by two factors
found by root finding (:func:`tune_spacecraft`) so that the first and last
fixed-interface frequencies are 23.78 and 267.3 Hz.

Launch vehicle (physical model)
-------------------------------
A 3D beam stick (Shuttle/Centaur-like stack: core and boosters, a flexible attach
joint, orbiter/cradle section, Centaur upper stage) with lumped station masses and
inertias, a thrust-structure beam
to the forcing node J (node 200) at the base, and at the top a rigid ring with three
adapter posts and an interface ring frame carrying the interface nodes 6, 7, 8.  Its
free-free modes: 6 rigid-body modes as a rigid-body transformation about the origin
(``M_RR = Φ_Ra M_aa Φ_aR``, Eq. 9, a full 6x6), and the 57 lowest elastic modes,
unit-mass normalised.  Two factors (overall stiffness, attach-joint stiffness) are
tuned (:func:`tune_launch_vehicle`) for 1.2 and 193.0 Hz.

Mode-shape sign rule (LV elastic modes): the translational component of largest
magnitude is positive; components within ``1e-9`` (relative) of the largest count as
ties and the lowest DOF index among them decides.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Mapping, Sequence

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq

from gmss_ros.dynamics.rigid import rigid_body_modes

#: Standard gravity, m/s^2 (accelerations in g are divided by this).
G0 = 9.80665

#: Component names of the DOF numbers 1..6 (``d1`` .. ``d6``).
COMPONENTS = ("x", "y", "z", "rx", "ry", "rz")

# ---------------------------------------------------------------------------- targets
SC_TARGET_HZ = (23.78, 267.3)  #: first and last fixed-interface frequency (paper)
SC_TOTAL_MASS = 0.144e6  #: kg (paper)
SC_N_MODES = 12
LV_TARGET_HZ = (1.2, 193.0)  #: first and last kept elastic frequency (paper)
LV_TOTAL_MASS = 1.615e6  #: kg (paper)
LV_N_RIGID = 6
LV_N_ELASTIC = 57

#: Interface nodes and their angle (deg) about x measured from +y towards +z.
INTERFACE_NODES = (6, 7, 8)
INTERFACE_ANGLES_DEG = (0.0, 120.0, 240.0)
INTERFACE_RADIUS = 1.6  #: m, radius of the separation fittings
FORCE_NODE = 200  #: forcing location J of the LV

# Materials: (Young's modulus Pa, Poisson's ratio)
SC_MATERIAL = (110.0e9, 0.34)  #: titanium alloy (SC bus and adapter)
LV_MATERIAL = (200.0e9, 0.30)  #: steel (LV adapter posts and ring; G/E of the stick)


def _shear_modulus(material: tuple[float, float]) -> float:
    e, nu = material
    return e / (2.0 * (1.0 + nu))


# ------------------------------------------------------------------ SC design (nominal)
SC_NODES = {1: (5.6, 0.0, 0.0), 2: (3.6, 0.0, 0.0), 3: (1.6, 0.0, 0.0)}
SC_MASS = {1: 30000.0, 2: 56000.0, 3: 52000.0, 6: 2000.0, 7: 2000.0, 8: 2000.0}  #: kg
SC_ROLL_GYRATION = {1: 1.8, 2: 1.5, 3: 1.4}  #: m, radius of gyration about x
SC_RING_X = 1.0  #: m, level of the rigid adapter ring of node 3
SC_RING_RADIUS = 1.2  #: m
#: (outer radius m, wall m, I_y/I, I_z/I) of the thin-walled tube sections
SC_UPPER_BUS = (1.0, 0.12, 1.15, 0.85)
SC_LOWER_BUS = (1.2, 0.15, 1.15, 0.85)
SC_LEG = (0.40, 0.06, 1.0, 1.0)

#: Tuned factors (found by :func:`tune_spacecraft`, rounded to 13 significant digits):
#: all SC element stiffnesses, and the axial stiffness of the two bus beams.
SC_STIFFNESS_SCALE = 0.9856941151578
SC_AXIAL_FACTOR = 0.8402998413740

# ------------------------------------------------------------------ LV design (nominal)
LV_TOP_X = -1.2  #: m, top station of the stick (rigid ring + posts up to the interface)
LV_ELEMENT = 1.4  #: m, stick element length
#: Stick sections from the top down: (name, elements, mass kg, radius m, EI_y N m^2).
#: ``attach``: the flexible attachment of the upper composite to the core (orbiter /
#: external-tank attach struts as one short beam); its EI_y is the cradle's times the
#: tuned ``joint_factor``.  The core mass (None) is the remainder of the total.
LV_SECTIONS = (
    ("centaur", 6, 50.0e3, 2.2, 1.4e11),
    ("cradle", 8, 220.0e3, 3.0, 4.3e11),
    ("attach", 1, 5.0e3, 3.0, 4.3e11),
    ("core", 26, None, 4.2, 1.14e12),
)
LV_EIZ_RATIO = 1.25  #: EI_z / EI_y of every stick section
LV_J_OFFSET = 2.0  #: m, thrust-structure length below the bottom station
LV_J_MASS = 30.0e3  #: kg, engines / thrust structure at J
LV_IF_MASS = 1000.0  #: kg per interface node (fitting + ring segment)
LV_POST = (0.25, 0.03)  #: adapter post tube (radius, wall), m
LV_RING = (0.12, 0.02)  #: interface ring frame tube (radius, wall), m

#: Tuned factors (found by :func:`tune_launch_vehicle`): all LV stiffnesses, and the
#: stiffness of the attach joint relative to the cradle section.
LV_STIFFNESS_SCALE = 0.9682116694628
LV_JOINT_FACTOR = 0.002657654897744

# -------------------------------------------------------------------------- damping
SC_ZETA = 0.01  #: fixed-interface modal damping of the SC
LV_ZETA = 0.01  #: elastic modal damping of the LV (rigid modes: 0)

# -------------------------------------------------------------------------- forcing
SAMPLE_RATE = 5000.0  #: Hz (26 points per cycle at 193 Hz)
DURATION = 4.0  #: s
#: Longitudinal thrust: steady value N, ramp start s, ramp duration s, overshoot
#: amplitude (fraction of thrust), its frequency Hz and decay rate 1/s.
THRUST = 30.0e6
RAMP_START = 0.10
RAMP_TIME = 0.40
OVERSHOOT = (0.05, 2.0, 2.5)
#: Combustion roughness on the thrust: (fraction of thrust, Hz, phase rad) triplets.
ROUGHNESS = ((0.010, 17.0, 0.0), (0.010, 41.0, 1.1), (0.008, 73.0, 2.3), (0.006, 131.0, 0.7))
#: Lateral transients (directions 2 and 3): peak force N, then smooth pulses
#: (relative amplitude, start s, duration s) and a decaying oscillation
#: (relative amplitude, start s, Hz, decay 1/s).
LATERAL = {
    2: (1.2e6, ((1.0, 0.30, 0.20), (-0.6, 0.55, 0.25)), (0.30, 0.50, 6.3, 1.5)),
    3: (1.2e6, ((1.0, 0.32, 0.18), (-0.7, 0.52, 0.22)), (0.35, 0.45, 8.1, 1.2)),
}


def dof_label(node: int, component: int) -> str:
    """Label ``n<node>_d<component+1>`` of a DOF (component 0..5 = x..rz)."""
    return f"n{node}_d{component + 1}"


# ============================================================== finite elements
@dataclasses.dataclass(frozen=True)
class BeamSection:
    """Stiffness properties of a 3D Euler-Bernoulli beam.

    Attributes
    ----------
    EA : float
        Axial stiffness, N.
    EIy, EIz : float
        Bending stiffness about the element's local y and z axes, N m^2.
    GJ : float
        Torsional stiffness, N m^2.
    """

    EA: float
    EIy: float
    EIz: float
    GJ: float

    @classmethod
    def tube(cls, radius: float, wall: float, material: tuple[float, float], iy: float = 1.0,
             iz: float = 1.0) -> "BeamSection":
        """Thin-walled circular tube (``A = 2πrt``, ``I = πr³t``, ``J = 2I``), I_y, I_z scaled.

        ``material`` is (Young's modulus Pa, Poisson's ratio).
        """
        e = material[0]
        area = 2.0 * math.pi * radius * wall
        inertia = math.pi * radius**3 * wall
        return cls(e * area, e * inertia * iy, e * inertia * iz, _shear_modulus(material) * 2.0 * inertia)

    def scaled(self, factor: float = 1.0, axial: float = 1.0, torsion: float = 1.0) -> "BeamSection":
        """All stiffnesses times ``factor``; EA also times ``axial``, GJ times ``torsion``."""
        return BeamSection(self.EA * factor * axial, self.EIy * factor, self.EIz * factor, self.GJ * factor * torsion)


def _local_axes(xa: np.ndarray, xb: np.ndarray, vref: np.ndarray) -> tuple[np.ndarray, float]:
    d = xb - xa
    length = float(np.linalg.norm(d))
    ex = d / length
    ez = np.cross(ex, vref)
    nz = np.linalg.norm(ez)
    if nz < 1e-9:
        raise ValueError("beam: reference vector is parallel to the element axis")
    ez /= nz
    ey = np.cross(ez, ex)
    return np.vstack([ex, ey, ez]), length


def beam_stiffness(xa: Sequence[float], xb: Sequence[float], section: BeamSection,
                   vref: Sequence[float] = (0.0, 1.0, 0.0)) -> np.ndarray:
    """Global 12x12 stiffness of a 3D Euler-Bernoulli beam from point a to point b.

    Parameters
    ----------
    xa, xb : (3,) sequence of float
        End coordinates, m.
    section : BeamSection
    vref : (3,) sequence of float
        A vector in the local x-y plane (local z = x × vref); for the SC and LV sticks
        ``(0, 1, 0)``, so local y, z are global y, z.

    Returns
    -------
    (12, 12) ndarray
        DOF order ``[x y z rx ry rz]`` at a, then at b, global axes; N/m, N/rad, N m/rad.
    """
    a = np.asarray(xa, dtype=float)
    b = np.asarray(xb, dtype=float)
    rot, L = _local_axes(a, b, np.asarray(vref, dtype=float))
    k = np.zeros((12, 12))
    k[np.ix_([0, 6], [0, 6])] = section.EA / L * np.array([[1.0, -1.0], [-1.0, 1.0]])
    k[np.ix_([3, 9], [3, 9])] = section.GJ / L * np.array([[1.0, -1.0], [-1.0, 1.0]])
    bend = np.array([[12.0, 6 * L, -12.0, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                     [-12.0, -6 * L, 12.0, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]]) / L**3
    k[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = section.EIz * bend  # v, θz: bending in local x-y
    flip = np.diag([1.0, -1.0, 1.0, -1.0])
    k[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = section.EIy * (flip @ bend @ flip)  # w, θy
    t = np.kron(np.eye(4), rot)
    return t.T @ k @ t


def rigid_offset(slave: Sequence[float], master: Sequence[float]) -> np.ndarray:
    """6x6 rigid-element transformation ``u_slave = T u_master`` (an RBE2 / rigid arm).

    ``u_s = u_m + θ_m × (r_s - r_m)``, ``θ_s = θ_m``.
    """
    d = np.asarray(slave, dtype=float) - np.asarray(master, dtype=float)
    t = np.eye(6)
    # θ × d = (θy dz - θz dy, θz dx - θx dz, θx dy - θy dx)
    t[0:3, 3:6] = np.array([[0.0, d[2], -d[1]], [-d[2], 0.0, d[0]], [d[1], -d[0], 0.0]])
    return t


class _Assembly:
    """Minimal 6-DOF-per-node assembler with rigid offsets and static condensation."""

    def __init__(self, nodes: Mapping[int, Sequence[float]]) -> None:
        self.ids = list(nodes)
        self.xyz = {n: np.asarray(c, dtype=float) for n, c in nodes.items()}
        self.base = {n: 6 * k for k, n in enumerate(self.ids)}
        n = 6 * len(self.ids)
        self.K = np.zeros((n, n))
        self.M = np.zeros((n, n))
        self.members: dict[str, tuple] = {}

    def dofs(self, node: int) -> np.ndarray:
        return np.arange(self.base[node], self.base[node] + 6)

    def beam(self, name: str, a: int, b: int, section: BeamSection, *, vref=(0.0, 1.0, 0.0),
             a_point: Sequence[float] | None = None) -> None:
        """Beam from node a (or from ``a_point`` rigidly attached to node a) to node b."""
        pa = self.xyz[a] if a_point is None else np.asarray(a_point, dtype=float)
        ke = beam_stiffness(pa, self.xyz[b], section, vref)
        t = np.eye(12)
        t[:6, :6] = rigid_offset(pa, self.xyz[a])
        dd = np.concatenate([self.dofs(a), self.dofs(b)])
        self.K[np.ix_(dd, dd)] += t.T @ ke @ t
        self.members[name] = (dd, ke @ t, pa, self.xyz[b])

    def lumped(self, node: int, mass: float, inertia: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        d = self.dofs(node)
        self.M[d[:3], d[:3]] += mass
        self.M[d[3:], d[3:]] += np.asarray(inertia, dtype=float)

    def condense(self, keep: Sequence[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact static condensation of every DOF not in ``keep`` (all must be massless).

        Returns
        -------
        mass, stiffness : (n_keep, n_keep) ndarray
        expand : (n_full, n_keep) ndarray
            ``u_full = expand @ u_keep`` (identity on kept DOFs, ``-K_cc⁻¹ K_ck`` on the
            condensed ones): exact for massless, undamped condensed DOFs.
        """
        k_idx = np.array([self.base[n] + c for n, c in keep])
        c_idx = np.setdiff1d(np.arange(self.K.shape[0]), k_idx)
        if np.any(self.M[np.ix_(c_idx, c_idx)] != 0.0) or np.any(self.M[np.ix_(c_idx, k_idx)] != 0.0):
            raise ValueError("condense: a condensed DOF carries mass")
        kcc = self.K[np.ix_(c_idx, c_idx)]
        t = -sla.solve(kcc, self.K[np.ix_(c_idx, k_idx)], assume_a="pos")
        expand = np.zeros((self.K.shape[0], k_idx.size))
        expand[k_idx, np.arange(k_idx.size)] = 1.0
        expand[c_idx] = t
        K = expand.T @ self.K @ expand
        M = self.M[np.ix_(k_idx, k_idx)].copy()
        return M, 0.5 * (K + K.T), expand


# ============================================================== model container
@dataclasses.dataclass(frozen=True)
class PhysicalModel:
    """A physical (finite-element) model in the example's conventions.

    Attributes
    ----------
    name : str
    mass, stiffness : (n, n) ndarray
        kg (kg m² for rotations), N/m (N m/rad).
    labels : tuple of str
        DOF labels ``n<node>_d<k>``.
    nodes : dict
        Node id -> (x, y, z), m.
    interface : (Ī,) ndarray of int
        Indices of the interface DOFs (6, 7, 8 translations) in ``labels``.
    forcing : (n_J,) ndarray of int or None
        Indices of the forcing DOFs J (LV only).
    member_coefficients : (n_members, n) ndarray or None
        C_ba of Eq. 33: member load b per unit displacement of DOF a (N/m, N/rad,
        N m/m, N m/rad).
    member_labels, member_units, member_descriptions : tuple of str
    """

    name: str
    mass: np.ndarray
    stiffness: np.ndarray
    labels: tuple
    nodes: dict
    interface: np.ndarray
    forcing: np.ndarray | None = None
    member_coefficients: np.ndarray | None = None
    member_labels: tuple = ()
    member_units: tuple = ()
    member_descriptions: tuple = ()

    @property
    def components(self) -> np.ndarray:
        """Component code 0..5 of every DOF."""
        return np.array([int(lab.split("_d")[1]) - 1 for lab in self.labels])

    @property
    def coords(self) -> np.ndarray:
        """(n, 3) coordinates of the node of every DOF, m."""
        return np.array([self.nodes[int(lab[1:].split("_d")[0])] for lab in self.labels], dtype=float)

    def rigid_body_modes(self, ref: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """(n, 6) rigid-body transformation of all DOFs about ``ref``."""
        return rigid_body_modes(self.coords, self.components, ref)


def _ring_point(radius: float, angle_deg: float, x: float) -> tuple[float, float, float]:
    a = math.radians(angle_deg)
    return (x, radius * math.cos(a), radius * math.sin(a))


# ============================================================== spacecraft
def spacecraft_model(stiffness_scale: float = SC_STIFFNESS_SCALE,
                     axial_factor: float = SC_AXIAL_FACTOR) -> PhysicalModel:
    """Physical model of the Galileo-like spacecraft (see the module docstring).

    Parameters
    ----------
    stiffness_scale : float
        Factor on every element stiffness.
    axial_factor : float
        Extra factor on the axial stiffness EA of the upper and lower bus beams.

    Returns
    -------
    PhysicalModel
        21 DOFs ordered ``n1_d1..n1_d4, n2_d1..n2_d4, n3_d1..n3_d4, n6_d1..n6_d3,
        n7_d1..n7_d3, n8_d1..n8_d3``; interface = the last 9.  Member loads:
        axial force of the three adapter legs and the two bus beams (N, tension
        positive) and the lower-bus end moments at node 3 about y and z (N m).
    """
    if not math.isclose(sum(SC_MASS.values()), SC_TOTAL_MASS, rel_tol=1e-15):
        raise ValueError(f"SC_MASS: node masses sum to {sum(SC_MASS.values())} kg, not {SC_TOTAL_MASS} kg")
    nodes = dict(SC_NODES)
    for n, ang in zip(INTERFACE_NODES, INTERFACE_ANGLES_DEG):
        nodes[n] = _ring_point(INTERFACE_RADIUS, ang, 0.0)
    asm = _Assembly(nodes)
    upper = BeamSection.tube(SC_UPPER_BUS[0], SC_UPPER_BUS[1], SC_MATERIAL, SC_UPPER_BUS[2], SC_UPPER_BUS[3])
    lower = BeamSection.tube(SC_LOWER_BUS[0], SC_LOWER_BUS[1], SC_MATERIAL, SC_LOWER_BUS[2], SC_LOWER_BUS[3])
    leg = BeamSection.tube(SC_LEG[0], SC_LEG[1], SC_MATERIAL, SC_LEG[2], SC_LEG[3])
    asm.beam("bus12", 1, 2, upper.scaled(stiffness_scale, axial=axial_factor))
    asm.beam("bus23", 2, 3, lower.scaled(stiffness_scale, axial=axial_factor))
    for n, ang in zip(INTERFACE_NODES, INTERFACE_ANGLES_DEG):
        ring = _ring_point(SC_RING_RADIUS, ang, SC_RING_X)
        # local y of the leg in the plane of the leg and the axis (vref = x): tubes, isotropic
        asm.beam(f"leg{n}", 3, n, leg.scaled(stiffness_scale), vref=(1.0, 0.0, 0.0), a_point=ring)
    for n in (1, 2, 3):
        m = SC_MASS[n]
        asm.lumped(n, m, (m * SC_ROLL_GYRATION[n] ** 2, 0.0, 0.0))
    for n in INTERFACE_NODES:
        asm.lumped(n, SC_MASS[n])
    keep = [(n, c) for n in (1, 2, 3) for c in range(4)] + [(n, c) for n in INTERFACE_NODES for c in range(3)]
    M, K, expand = asm.condense(keep)
    labels = tuple(dof_label(n, c) for n, c in keep)
    rows, mlabels, units, descr = [], [], [], []
    for n in INTERFACE_NODES:
        dd, ke_t, pa, pb = asm.members[f"leg{n}"]
        e = (pb - pa) / np.linalg.norm(pb - pa)
        # axial force (tension +) = e · (force the element exerts at b) = e · (K_e u_e)[6:9]
        rows.append((e @ ke_t[6:9]) @ expand[dd])
        mlabels.append(f"leg{n}_axial")
        units.append("N")
        descr.append(f"adapter leg from the node-3 ring to fitting {n}: axial force, tension positive")
    for name, a, b in (("bus12", 1, 2), ("bus23", 2, 3)):
        dd, ke_t, pa, pb = asm.members[name]
        e = (pb - pa) / np.linalg.norm(pb - pa)
        rows.append((e @ ke_t[6:9]) @ expand[dd])
        mlabels.append(f"{name}_axial")
        units.append("N")
        descr.append(f"bus beam {a}-{b}: axial force, tension positive")
    dd, ke_t, _, _ = asm.members["bus23"]
    for comp, axis in ((10, "y"), (11, "z")):
        rows.append(ke_t[comp] @ expand[dd])
        mlabels.append(f"bus23_m{axis}_at3")
        units.append("N m")
        descr.append(f"lower bus beam 2-3: end moment about global {axis} at node 3 (element end force K_e u_e)")
    C = np.array(rows)
    return PhysicalModel(
        name="galileo_sc", mass=M, stiffness=K, labels=labels, nodes=nodes,
        interface=np.arange(12, 21), member_coefficients=C, member_labels=tuple(mlabels),
        member_units=tuple(units), member_descriptions=tuple(descr),
    )


def fixed_interface_frequencies(model: PhysicalModel) -> np.ndarray:
    """Fixed-interface natural frequencies (Hz) of a physical model, ascending."""
    o = np.setdiff1d(np.arange(model.mass.shape[0]), model.interface)
    w2 = sla.eigh(model.stiffness[np.ix_(o, o)], model.mass[np.ix_(o, o)], eigvals_only=True)
    return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * math.pi)


def tune_spacecraft(bracket: tuple[float, float] = (0.05, 20.0)) -> tuple[float, float]:
    """Root-find the SC factors: ``(stiffness_scale, axial_factor)``.

    ``axial_factor`` is the root in ``bracket`` of ``f_12 / f_1 = 267.3 / 23.78``
    (independent of the overall scale; Brent's method on the log of both); then
    ``stiffness_scale = (23.78 / f_1)²``.
    """
    target = SC_TARGET_HZ[1] / SC_TARGET_HZ[0]

    def ratio(log_p: float) -> float:
        f = fixed_interface_frequencies(spacecraft_model(1.0, math.exp(log_p)))
        return math.log(f[-1] / f[0] / target)

    log_p = brentq(ratio, math.log(bracket[0]), math.log(bracket[1]), xtol=1e-15, rtol=4 * np.finfo(float).eps,
                   maxiter=200)
    p = math.exp(log_p)
    f1 = fixed_interface_frequencies(spacecraft_model(1.0, p))[0]
    return (SC_TARGET_HZ[0] / f1) ** 2, p


# ============================================================== launch vehicle
def _lv_stations() -> list[tuple[int, float, str]]:
    """(node id, x, section of the element below) of the stick stations, top down."""
    out = []
    x = LV_TOP_X
    node = 101
    for name, n_el, _, _, _ in LV_SECTIONS:
        for _ in range(n_el):
            out.append((node, x, name))
            node += 1
            x -= LV_ELEMENT
    out.append((node, x, ""))
    return out


def launch_vehicle_model(stiffness_scale: float = LV_STIFFNESS_SCALE,
                         joint_factor: float = LV_JOINT_FACTOR) -> PhysicalModel:
    """Physical model of the Shuttle/Centaur-like launch vehicle (module docstring).

    Parameters
    ----------
    stiffness_scale : float
        Factor on every element stiffness.
    joint_factor : float
        Stiffness of the ``attach`` section relative to the nominal (cradle) section.

    Returns
    -------
    PhysicalModel
        DOFs: x, y, z at the interface nodes 6, 7, 8 first (``interface`` = 0..8),
        then the six DOFs of the stick stations 101.. (top down) and of J (node 200,
        ``forcing`` = its x, y, z).
    """
    stations = _lv_stations()
    nodes: dict[int, tuple] = {}
    for n, ang in zip(INTERFACE_NODES, INTERFACE_ANGLES_DEG):
        nodes[n] = _ring_point(INTERFACE_RADIUS, ang, 0.0)
    for n, x, _ in stations:
        nodes[n] = (x, 0.0, 0.0)
    bottom = stations[-1]
    nodes[FORCE_NODE] = (bottom[1] - LV_J_OFFSET, 0.0, 0.0)
    asm = _Assembly(nodes)
    fixed = sum(m for _, _, m, _, _ in LV_SECTIONS if m is not None)
    remainder = LV_TOTAL_MASS - fixed - LV_J_MASS - len(INTERFACE_NODES) * LV_IF_MASS
    sec = {}
    for name, n_el, m, r, ei in LV_SECTIONS:
        mass = remainder if m is None else m
        # thin-walled tube of radius r: EA = 2 EI / r², GJ = 2 G I (mean of I_y, I_z)
        ei_mean = 0.5 * ei * (1.0 + LV_EIZ_RATIO)
        gj = 2.0 * ei_mean * _shear_modulus(LV_MATERIAL) / LV_MATERIAL[0]
        s = BeamSection(2.0 * ei_mean / r**2, ei, ei * LV_EIZ_RATIO, gj)
        s = s.scaled(stiffness_scale * (joint_factor if name == "attach" else 1.0))
        sec[name] = (s, mass / n_el, r)
    for (a, _, name), (b, _, _) in zip(stations[:-1], stations[1:]):
        s, m_el, r = sec[name]
        asm.beam(f"stick{a}", a, b, s)
        # lumped: half of the element to each end node; thin-cylinder inertias
        i_lat = m_el * (0.5 * r**2 + LV_ELEMENT**2 / 12.0)
        for n in (a, b):
            asm.lumped(n, 0.5 * m_el, (0.5 * m_el * r**2, 0.5 * i_lat, 0.5 * i_lat))
    # thrust structure: short beam (twice the core section) to J, engine mass at J
    core_s, _, r_core = sec["core"]
    asm.beam("thrust", bottom[0], FORCE_NODE, core_s.scaled(2.0))
    asm.lumped(FORCE_NODE, LV_J_MASS, (LV_J_MASS * (0.5 * r_core) ** 2,) * 3)
    # top: rigid ring on the top station, a post up to each fitting, interface ring frame
    top = stations[0][0]
    post = BeamSection.tube(LV_POST[0], LV_POST[1], LV_MATERIAL).scaled(stiffness_scale)
    ring = BeamSection.tube(LV_RING[0], LV_RING[1], LV_MATERIAL).scaled(stiffness_scale)
    for n, ang in zip(INTERFACE_NODES, INTERFACE_ANGLES_DEG):
        tang = (0.0, -math.sin(math.radians(ang)), math.cos(math.radians(ang)))
        asm.beam(f"post{n}", top, n, post, vref=tang, a_point=_ring_point(INTERFACE_RADIUS, ang, LV_TOP_X))
        asm.lumped(n, LV_IF_MASS)
    for a, b in zip(INTERFACE_NODES, INTERFACE_NODES[1:] + INTERFACE_NODES[:1]):
        asm.beam(f"ring{a}{b}", a, b, ring, vref=(1.0, 0.0, 0.0))
    keep = [(n, c) for n in INTERFACE_NODES for c in range(3)]
    keep += [(n, c) for n, _, _ in stations for c in range(6)] + [(FORCE_NODE, c) for c in range(6)]
    M, K, _ = asm.condense(keep)
    labels = tuple(dof_label(n, c) for n, c in keep)
    j0 = labels.index(dof_label(FORCE_NODE, 0))
    return PhysicalModel(name="galileo_lv", mass=M, stiffness=K, labels=labels, nodes=nodes,
                         interface=np.arange(9), forcing=np.arange(j0, j0 + 3))


def normalise_signs(phi: np.ndarray, rows: np.ndarray | None = None, rtol: float = 1e-9) -> np.ndarray:
    """Sign rule: the largest-|.| entry (among ``rows``) of each column is positive.

    Entries within ``rtol`` (relative) of the largest magnitude are ties; the lowest
    row index among them decides, so that the rule is stable against round-off in
    symmetric structures.
    """
    out = np.array(phi, dtype=float, copy=True)
    sel = np.arange(out.shape[0]) if rows is None else np.asarray(rows)
    sub = np.abs(out[sel])
    for j in range(out.shape[1]):
        peak = sub[:, j].max()
        k = sel[int(np.flatnonzero(sub[:, j] >= (1.0 - rtol) * peak)[0])]
        if out[k, j] < 0:
            out[:, j] = -out[:, j]
    return out


@dataclasses.dataclass(frozen=True)
class ModalModel:
    """Free-free LV modes (Eq. 8-9).

    Attributes
    ----------
    phi : (n, L) ndarray
        Mode shapes at all physical DOFs: L = R rigid (rigid-body transformation about
        ``reference_point``) + N elastic (unit mass).
    modal_mass : (L, L) ndarray
        ``blockdiag(M_RR, I)``.
    omega : (L,) ndarray
        rad/s, 0 for the rigid modes.
    reference_point : (3,) ndarray
    """

    phi: np.ndarray
    modal_mass: np.ndarray
    omega: np.ndarray
    reference_point: np.ndarray

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Frequencies, Hz."""
        return self.omega / (2.0 * math.pi)


def free_free_modes(model: PhysicalModel, n_elastic: int = LV_N_ELASTIC,
                    reference_point: Sequence[float] = (0.0, 0.0, 0.0)) -> ModalModel:
    """6 rigid + ``n_elastic`` lowest elastic free-free modes of a physical model.

    The rigid modes are the exact rigid-body transformation about
    ``reference_point`` (``M_RR = Φ_Ra M_aa Φ_aR``, Eq. 9); the elastic modes are the
    generalized eigenvectors of (K, M), made exactly M-orthogonal to the rigid ones,
    unit-mass normalised and sign-normalised (:func:`normalise_signs`, translations);
    their frequencies are the Rayleigh quotients ``φᵀKφ`` of the final shapes.
    """
    M, K = model.mass, model.stiffness
    w2, vec = sla.eigh(K, M, subset_by_index=[0, LV_N_RIGID + n_elastic - 1])
    phi_r = model.rigid_body_modes(reference_point)
    m_rr = phi_r.T @ M @ phi_r
    m_rr = 0.5 * (m_rr + m_rr.T)
    el = vec[:, LV_N_RIGID:]
    el = el - phi_r @ np.linalg.solve(m_rr, phi_r.T @ M @ el)
    el = el / np.sqrt(np.einsum("ij,ij->j", el, M @ el))
    el = normalise_signs(el, rows=np.flatnonzero(model.components < 3))
    # Rayleigh quotients of the final shapes (unit mass): consistent with phi and more
    # accurate at low frequency than the eigenvalues of the stiff full model
    omega = np.concatenate([np.zeros(LV_N_RIGID), np.sqrt(np.einsum("ij,ij->j", el, K @ el))])
    phi = np.hstack([phi_r, el])
    mm = np.zeros((LV_N_RIGID + n_elastic,) * 2)
    mm[:LV_N_RIGID, :LV_N_RIGID] = m_rr
    mm[LV_N_RIGID:, LV_N_RIGID:] = np.eye(n_elastic)
    return ModalModel(phi=phi, modal_mass=mm, omega=omega, reference_point=np.asarray(reference_point, float))


def elastic_frequencies(model: PhysicalModel, n_elastic: int = LV_N_ELASTIC) -> np.ndarray:
    """The ``n_elastic`` lowest free-free elastic frequencies, Hz."""
    w2 = sla.eigh(model.stiffness, model.mass, eigvals_only=True, subset_by_index=[0, LV_N_RIGID + n_elastic - 1])
    return np.sqrt(np.maximum(w2[LV_N_RIGID:], 0.0)) / (2.0 * math.pi)


def tune_launch_vehicle(bracket: tuple[float, float] = (1e-4, 1.0)) -> tuple[float, float]:
    """Root-find the LV factors: ``(stiffness_scale, joint_factor)``.

    ``joint_factor`` is the root in ``bracket`` of ``f_57 / f_1 = 193.0 / 1.2`` (kept
    elastic modes; independent of the overall scale), then
    ``stiffness_scale = (1.2 / f_1)²``.
    """
    target = LV_TARGET_HZ[1] / LV_TARGET_HZ[0]

    def ratio(log_k: float) -> float:
        f = elastic_frequencies(launch_vehicle_model(1.0, math.exp(log_k)))
        return math.log(f[-1] / f[0] / target)

    log_k = brentq(ratio, math.log(bracket[0]), math.log(bracket[1]), xtol=1e-15, rtol=4 * np.finfo(float).eps,
                   maxiter=200)
    k = math.exp(log_k)
    f1 = elastic_frequencies(launch_vehicle_model(1.0, k))[0]
    return (LV_TARGET_HZ[0] / f1) ** 2, k


# ============================================================== forcing
def cosine_ramp(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    """Half-cosine ramp 0 -> 1 between ``start`` and ``start + duration``."""
    u = np.clip((t - start) / duration, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * u))


def sine2_pulse(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    """Smooth sin² pulse of unit peak between ``start`` and ``start + duration``."""
    u = (t - start) / duration
    return np.where((u >= 0.0) & (u <= 1.0), np.sin(np.pi * np.clip(u, 0.0, 1.0)) ** 2, 0.0)


def decaying_sine(t: np.ndarray, start: float, freq: float, decay: float) -> np.ndarray:
    """``exp(-decay (t - start)) sin(2 pi freq (t - start))`` from ``start`` on, 0 before."""
    tau = np.maximum(t - start, 0.0)
    return np.where(t >= start, np.exp(-decay * tau) * np.sin(2.0 * np.pi * freq * tau), 0.0)


def liftoff_forcing(sample_rate: float = SAMPLE_RATE, duration: float = DURATION) -> tuple[np.ndarray, np.ndarray]:
    """Liftoff-like forcing F_J(t) at the LV base (the paper's Fig. 2 is not digitised).

    Direction 1 (longitudinal, +x): thrust build-up, a half-cosine ramp to
    ``THRUST`` (30 MN) over 0.10-0.50 s, then a decaying 2 Hz oscillation of 5 %
    (overshoot), and ~1 % combustion roughness at 17, 41, 73 and 131 Hz (scaled by
    the ramp).  Directions 2, 3 (lateral): two smooth sin² pulses of opposite sign
    (ignition side loads) plus a decaying oscillation (6.3 Hz, 8.1 Hz); scale 1.2 MN.

    Parameters
    ----------
    sample_rate : float
        Hz.
    duration : float
        s; samples at ``k / sample_rate`` for k = 0 .. round(duration * sample_rate).

    Returns
    -------
    times : (n,) ndarray
        s.
    force : (n, 3) ndarray
        N, columns = directions 1, 2, 3 at J.
    """
    n = int(round(duration * sample_rate)) + 1
    t = np.arange(n) / sample_rate
    ramp = cosine_ramp(t, RAMP_START, RAMP_TIME)
    amp, f_os, decay = OVERSHOOT
    f1 = ramp + amp * decaying_sine(t, RAMP_START + RAMP_TIME, f_os, decay)
    for a, f, ph in ROUGHNESS:
        f1 = f1 + a * ramp * np.sin(2.0 * np.pi * f * t + ph)
    out = np.zeros((n, 3))
    out[:, 0] = THRUST * f1
    for direction, (peak, pulses, (a_osc, t_osc, f_osc, d_osc)) in LATERAL.items():
        f = np.zeros(n)
        for a, start, dur in pulses:
            f += a * sine2_pulse(t, start, dur)
        f += a_osc * decaying_sine(t, t_osc, f_osc, d_osc)
        out[:, direction - 1] = peak * f
    return t, out


# ============================================================== summaries
def spacecraft_modal_summary(model: PhysicalModel, ref: Sequence[float] = (0.0, 0.0, 0.0)) -> dict:
    """Fixed-interface frequencies and effective-mass fractions (independent of the core).

    The effective mass of mode s in rigid direction j about ``ref`` is
    ``(φ_s^T M Ψ_j)²`` with Ψ the interface rigid-body motion (statically expanded
    over the interior) — the ``φ_Ai m_ii^s φ_iA`` diagonal of Eqs. 4 and 7.

    Returns
    -------
    dict
        ``frequencies_hz`` (S,), ``effective_mass_fraction`` (S, 6), ``total_mass`` kg.
    """
    M, K = model.mass, model.stiffness
    i = model.interface
    o = np.setdiff1d(np.arange(M.shape[0]), i)
    w2, vec = sla.eigh(K[np.ix_(o, o)], M[np.ix_(o, o)])
    psi = model.rigid_body_modes(ref)  # rigid-body motion of every DOF (exact static expansion)
    part = vec.T @ (M[np.ix_(o, np.arange(M.shape[0]))] @ psi)  # (S, 6)
    rigid_mass = np.diag(psi.T @ M @ psi)
    return {
        "frequencies_hz": np.sqrt(w2) / (2.0 * math.pi),
        "effective_mass_fraction": part**2 / rigid_mass,
        "total_mass": float(rigid_mass[0]),
    }


# ============================================================== files
def _floats(values) -> list:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def dump_yaml(path, header: str, data: dict, *, flow: bool | None = None) -> None:
    """Write ``data`` as YAML to ``path`` below ``header`` (each line a ``#`` comment)."""
    import yaml

    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=flow, width=110, allow_unicode=True)
    lines = "".join(f"# {h}\n" if h else "#\n" for h in header.splitlines())
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(lines + text)


_HEADER = "Generated by tools/make_galileo.py (tools/examples/galileo.py); do not edit by hand.\n{}"
UNITS = {"length": "m", "mass": "kg", "force": "N", "time": "s", "angle": "rad"}


def build_example(sample_rate: float = SAMPLE_RATE, duration: float = DURATION) -> dict:
    """Everything the example files hold, as arrays and dicts (no file I/O).

    Returns
    -------
    dict
        ``sc`` (PhysicalModel), ``lv`` (PhysicalModel), ``lv_modes`` (ModalModel),
        ``times`` (n,), ``force`` (n, 3), ``sc_summary`` (see
        :func:`spacecraft_modal_summary`).
    """
    sc = spacecraft_model()
    lv = launch_vehicle_model()
    modes = free_free_modes(lv)
    times, force = liftoff_forcing(sample_rate, duration)
    return {"sc": sc, "lv": lv, "lv_modes": modes, "times": times, "force": force,
            "sc_summary": spacecraft_modal_summary(sc)}


def _nodes_yaml(nodes: Mapping[int, Sequence[float]]) -> dict:
    return {int(n): _floats(c) for n, c in nodes.items()}


def write_model_files(out_dir, *, sample_rate: float = SAMPLE_RATE, duration: float = DURATION,
                      example: dict | None = None) -> dict:
    """Write the example's model files into ``out_dir``.

    Files: ``galileo_sc.yaml/.npz`` (physical SC), ``galileo_lv.yaml/.npz`` (LV modes
    plus its physical matrices), ``galileo_event.yaml/.npz`` (forcing at J) and
    ``galileo.yaml`` (ROS 2 parameters file naming the three).

    Returns
    -------
    dict
        Name -> path of every file written.
    """
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ex = build_example(sample_rate, duration) if example is None else example
    sc, lv, modes = ex["sc"], ex["lv"], ex["lv_modes"]
    summ = ex["sc_summary"]
    paths = {}

    # ---------------------------------------------------------------- spacecraft
    np.savez_compressed(out / "galileo_sc.npz", mass=sc.mass, stiffness=sc.stiffness,
                        member_coefficients=sc.member_coefficients)
    frac = summ["effective_mass_fraction"]
    dump_yaml(out / "galileo_sc.yaml", _HEADER.format(
        "Galileo-like spacecraft of the paper's numerical example: physical model (docs/example.md).\n"
        "Matrices in galileo_sc.npz: mass (21x21, kg, kg m^2), stiffness (21x21, N/m, N m/rad),\n"
        "member_coefficients (7x21, C_ba of Eq. 33), rows/columns in the order of `dofs`."), {
        "kind": "spacecraft",
        "format_version": 1,
        "name": sc.name,
        "description": "Galileo-like spacecraft: stack of nodes 1 (top), 2, 3 on beams, conical 3-leg adapter "
                       "pinned to the separation fittings 6, 7, 8 (statically indeterminate interface).",
        "units": dict(UNITS),
        "representation": "physical",
        "matrices": "galileo_sc.npz",
        "n_modes": SC_N_MODES,
        "damping": {"zeta_s": SC_ZETA},
        "dofs": list(sc.labels),
        "interface": [sc.labels[k] for k in sc.interface],
        "nodes": _nodes_yaml(sc.nodes),
        "members": [{"label": lab, "units": u, "description": d}
                    for lab, u, d in zip(sc.member_labels, sc.member_units, sc.member_descriptions)],
        "design": {
            "stiffness_scale": SC_STIFFNESS_SCALE,
            "bus_axial_factor": SC_AXIAL_FACTOR,
            "material": {"E": SC_MATERIAL[0], "nu": SC_MATERIAL[1]},
            "masses": {int(n): float(m) for n, m in SC_MASS.items()},
            "roll_radius_of_gyration": {int(n): float(r) for n, r in SC_ROLL_GYRATION.items()},
        },
        "summary": {
            "note": "informational; the loader does not read it",
            "total_mass": round(summ["total_mass"], 6),
            "fixed_interface_frequencies_hz": [round(float(f), 4) for f in summ["frequencies_hz"]],
            "effective_mass_fraction_total": {c: round(float(frac[:, k].sum()), 6) for k, c in enumerate(COMPONENTS)},
        },
    })
    paths["galileo_sc.yaml"] = out / "galileo_sc.yaml"
    paths["galileo_sc.npz"] = out / "galileo_sc.npz"

    # ---------------------------------------------------------------- launch vehicle
    phi = modes.phi
    n_modes = phi.shape[1]
    mode_labels = [f"R{k + 1}" for k in range(LV_N_RIGID)] + [f"N{k + 1}" for k in range(n_modes - LV_N_RIGID)]
    np.savez_compressed(out / "galileo_lv.npz", modal_mass=modes.modal_mass, omega=modes.omega,
                        phi_interface=phi[lv.interface], phi_force=phi[lv.forcing], phi=phi,
                        mass=lv.mass, stiffness=lv.stiffness)
    dump_yaml(out / "galileo_lv.yaml", _HEADER.format(
        "Shuttle/Centaur-like launch vehicle of the paper's numerical example: free-free modes (docs/example.md).\n"
        "galileo_lv.npz: modal_mass (63x63 = blockdiag(M_RR, I), Eq. 9), omega (63, rad/s, 0 = rigid),\n"
        "phi_interface (9x63, rows = `interface`), phi_force (3x63, rows = `forcing`), phi (all DOFs x 63,\n"
        "rows = `dofs`), and the physical mass / stiffness (rows/columns = `dofs`)."), {
        "kind": "launch_vehicle",
        "format_version": 1,
        "name": lv.name,
        "description": "Shuttle/Centaur-like stack as a 3D beam stick: core, attach joint, cradle, Centaur; "
                       "adapter posts and interface ring to nodes 6, 7, 8 at the top; "
                       "forcing node J = 200 at the base.",
        "units": dict(UNITS),
        "representation": "modal",
        "matrices": "galileo_lv.npz",
        "n_rigid": LV_N_RIGID,
        "n_elastic": n_modes - LV_N_RIGID,
        "rigid_modes": {"reference_point": _floats(modes.reference_point),
                        "coordinates": ["x", "y", "z", "rx", "ry", "rz"]},
        "damping": {"rigid": 0.0, "elastic": LV_ZETA},
        "sign_rule": "elastic modes: largest-|.| translational component positive; components within 1e-9 "
                     "(relative) of the largest are ties, the lowest DOF index among them decides",
        "modes": mode_labels,
        "interface": [lv.labels[k] for k in lv.interface],
        "forcing": [lv.labels[k] for k in lv.forcing],
        "dofs": list(lv.labels),
        "nodes": _nodes_yaml(lv.nodes),
        "design": {
            "stiffness_scale": LV_STIFFNESS_SCALE,
            "attach_joint_factor": LV_JOINT_FACTOR,
            "sections": [{"name": nm, "elements": ne, "mass": (None if m is None else float(m)), "radius": float(r),
                          "EI_y": float(ei), "EI_z": float(ei * LV_EIZ_RATIO)} for nm, ne, m, r, ei in LV_SECTIONS],
            "element_length": LV_ELEMENT,
            "force_node_mass": LV_J_MASS,
            "interface_node_mass": LV_IF_MASS,
        },
        "summary": {
            "note": "informational; the loader does not read it",
            "total_mass": round(float(modes.modal_mass[0, 0]), 6),
            "elastic_frequencies_hz": [round(float(f), 4) for f in modes.frequencies_hz[LV_N_RIGID:]],
        },
    })
    paths["galileo_lv.yaml"] = out / "galileo_lv.yaml"
    paths["galileo_lv.npz"] = out / "galileo_lv.npz"

    # ---------------------------------------------------------------- event
    times, force = ex["times"], ex["force"]
    np.savez_compressed(out / "galileo_event.npz", times=times, force=force)
    dump_yaml(out / "galileo_event.yaml", _HEADER.format(
        "Liftoff-like forcing F_J(t) at the LV base (node 200), directions 1, 2, 3 (docs/example.md).\n"
        "galileo_event.npz: times (n, s), force (n x 3, N, columns = `channels`)."), {
        "kind": "event",
        "format_version": 1,
        "name": "galileo_liftoff",
        "description": "thrust build-up to 30 MN with a 5 % 2 Hz overshoot and ~1 % roughness (direction 1); "
                       "ignition side-load pulses and decaying oscillations (directions 2, 3)",
        "units": {"time": "s", "force": "N"},
        "data": "galileo_event.npz",
        "launch_vehicle": "galileo_lv.yaml",
        "channels": [lv.labels[k] for k in lv.forcing],
        "sample_rate_hz": float(sample_rate),
        "duration": float(times[-1]),
        "shape": {
            "thrust": THRUST, "ramp_start": RAMP_START, "ramp_time": RAMP_TIME,
            "overshoot": {"fraction": OVERSHOOT[0], "frequency_hz": OVERSHOOT[1], "decay": OVERSHOOT[2]},
            "roughness": [{"fraction": a, "frequency_hz": f, "phase": ph} for a, f, ph in ROUGHNESS],
            "lateral": {int(d): {"scale": p, "pulses": [{"amplitude": a, "start": s0, "duration": du}
                                                        for a, s0, du in pulses],
                                 "oscillation": {"amplitude": osc[0], "start": osc[1], "frequency_hz": osc[2],
                                                 "decay": osc[3]}}
                        for d, (p, pulses, osc) in LATERAL.items()},
        },
    })
    paths["galileo_event.yaml"] = out / "galileo_event.yaml"
    paths["galileo_event.npz"] = out / "galileo_event.npz"

    # ---------------------------------------------------------------- ROS 2 parameters
    dump_yaml(out / "galileo.yaml", _HEADER.format(
        "ROS 2 parameters file of the Galileo example: `--ros-args --params-file config/galileo.yaml`.\n"
        "Model paths are relative to this file's directory (gmss_ros.io.models resolves them)."), {
        "/**": {"ros__parameters": {
            "spacecraft": "galileo_sc.yaml",
            "launch_vehicle": "galileo_lv.yaml",
            "event": "galileo_event.yaml",
        }},
    }, flow=False)
    paths["galileo.yaml"] = out / "galileo.yaml"
    return paths


def modal_force(example: dict) -> np.ndarray:
    """LV modal forces F_ℓ = Φ_ℓJ F_J (Eq. 15) of the example event, (n, 63), N."""
    return example["force"] @ example["lv_modes"].phi[example["lv"].forcing]


def write_example_bag(path, *, example: dict | None = None):
    """Write the example event as a bag with :func:`gmss_ros.io.bag.write_force_bag`.

    Channels: the LV modal forces ``R1..R6, N1..N57`` (N; Eq. 15) and the physical
    forces at J (``n200_d1..3``, N); metadata names the model files.

    Parameters
    ----------
    path : str or Path
        Bag directory (replaced if it exists).
    example : dict, optional
        :func:`build_example` output (computed if omitted).
    """
    from gmss_ros.io.bag import write_force_bag

    ex = build_example() if example is None else example
    n_modes = ex["lv_modes"].phi.shape[1]
    mode_labels = [f"R{k + 1}" for k in range(LV_N_RIGID)] + [f"N{k + 1}" for k in range(n_modes - LV_N_RIGID)]
    metadata = {
        "source": "gmss_ros Galileo example (tools/make_galileo.py), deterministic",
        "description": "liftoff-like forcing at the LV base (node 200), LV modal forces of galileo_lv",
        "event": "galileo_liftoff",
        "model_set": "config/galileo.yaml",
        "spacecraft": "config/galileo_sc.yaml",
        "launch_vehicle": "config/galileo_lv.yaml",
        "event_file": "config/galileo_event.yaml",
    }
    return write_force_bag(path, ex["times"], modal_force(ex), modal_channels=mode_labels,
                           physical_force=ex["force"], physical_channels=[ex["lv"].labels[k] for k in ex["lv"].forcing],
                           metadata=metadata, overwrite=True)
