"""Launch-vehicle-alone analysis and the idealised modal impulse (v_0ℓ).

The GMSS bounds need only "a minimum of information about the modal response of a
previously obtained transient analysis of the unloaded launch vehicle": its modal
displacements and accelerations Q_0ℓ(t), Q̈_0ℓ(t) under the same modal forces.
:func:`lv_alone_response` runs it with the exact integrator in one of three
configurations (``payload``):

``"unloaded"``
    The LV alone, ``M_LL Q̈ + C_LL Q̇ + K_LL Q = F_ℓ`` (the paper's example).
``"interface_mass"``
    The spacecraft condensed to its interface (Guyan): no normal modes, its full
    interface mass m_ii and interface stiffness k_ii (and c_ii) added through
    ``Φ_ℓi (.) Φ_iℓ`` (Eq. 12 with S = 0).  For a statically indeterminate interface
    this is a *flexible* payload: the interface ring may still deform against k_ii.
``"rigid"``
    The paper's recommendation for Eq. 25, "the launch vehicle loaded with a rigid
    payload": the spacecraft as the rigid body its m_ii implies.

Rigid payload (derivation)
~~~~~~~~~~~~~~~~~~~~~~~~~~
Scale the spacecraft stiffness by α → ∞.  Its fixed-interface frequencies grow as
√α, so its modal coordinates q_s respond quasi-statically to bounded forces and
vanish as 1/α; its mass is kept in full through m_ii (which includes the residual,
Eq. 6).  The interface stiffness α k_ii keeps the strain energy ½ α q_iᵀ k_ii q_i
finite only if ``k_ii q_i → 0``: the interface DOFs move as a rigid body,
``q_i = Φ_iA u_A`` (null(k_ii) = range(Φ_iA) for a free spacecraft).  With the
compatibility q_i = Φ_iℓ Q_ℓ (Eq. 10) this is the constraint on the LV

    P Φ_iℓ Q_ℓ = 0,   P = I - U Uᵀ,   U an orthonormal basis of range(Φ_iA),

whose solutions are ``Q_ℓ = N η`` with N (L, r) an orthonormal basis of null(P Φ_iℓ)
(it contains the LV rigid-body modes, which move the interface rigidly).  The kinetic
energy of the spacecraft is then ½ u̇_Aᵀ (Φ_Aᵢ m_ii Φ_iA) u̇_A = ½ u̇_Aᵀ m_AA u̇_A, its
6x6 rigid mass about the interface (Eq. 7), and the reduced LV-alone system is

    Nᵀ(M_LL + Φ_ℓi m_ii Φ_iℓ)N η̈ + Nᵀ(C_LL + Φ_ℓi c_ii Φ_iℓ)N η̇ + Nᵀ K_LL N η = Nᵀ F_ℓ,
    Q_0ℓ = N η,  Q̈_0ℓ = N η̈,

the exact α → ∞ limit of the stiffened spacecraft coupled to the same LV modes
(``test/test_rigid_payload.py`` checks it against a directly assembled physical
model with the spacecraft stiffness x 1e6).  U comes from the interface geometry
(``interface_coords``/``interface_components``) when the spacecraft has it, else from
the null space of k_ii.  For a statically determinate interface (one node, 6 DOFs)
P = 0, N = I and ``"rigid"`` equals ``"interface_mass"`` (k_ii = 0 there).

Idealised impulse (the paper defers to its Ref. 7; defined here)
----------------------------------------------------------------
For an elastic LV mode ℓ the idealised forcing is an initial velocity v_0ℓ chosen so
that the zero-impedance single-mode response reproduces the peak modal displacement
of the LV-alone analysis:

    v_0ℓ = max_t |Q_0ℓ(t)| / max_t |h_ℓ(t)|,

with h_ℓ the unit-initial-velocity response of the mode,
``h_ℓ = e^{-ζω t} sin(ω_d t)/ω_d``, whose peak is
``max h = exp(-ζ/√(1-ζ²) · atan(√(1-ζ²)/ζ)) / ω`` (≈ 1/ω for light damping), so that
v_0ℓ ≈ ω_ℓ max|Q_0ℓ|.  v_0ℓ is in Q units (Q̇_ℓ(0)); the pair coordinate
X_ℓ = M_sℓ Q_ℓ starts with Ẋ_ℓ(0) = M_sℓ v_0ℓ.

Rigid LV modes have no oscillatory impulse response (a rigid mode given an initial
velocity only drifts): they are carried by their actual accelerations Q̈_0R(t),
which contain the quasi-static thrust acceleration (see :mod:`gmss_ros.dynamics.bounds`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _checks as ck
from .coupling import couple
from .launch_vehicle import LaunchVehicle
from .options import Payload, check_choice
from .spacecraft import Spacecraft
from .uncoupled import UncoupledIntegrator

#: Relative size below which an eigenvalue of k_ii counts as a rigid-body motion of the interface
#: (scale: the larger of |k_ii| and ω_s,max² |m_ii|), when the interface geometry is unknown.
RIGID_KII_TOL = 1e-9


@dataclass
class LVAloneResponse:
    """Modal response of the launch vehicle alone.

    Attributes
    ----------
    time : (N,) ndarray
        s.
    dt : float
        s.
    Q : (N, L) ndarray
        Modal displacements Q_0ℓ(t).
    Qdd : (N, L) ndarray
        Modal accelerations Q̈_0ℓ(t).
    payload : str
        ``"unloaded"``, ``"interface_mass"`` or ``"rigid"``.
    """

    time: np.ndarray
    dt: float
    Q: np.ndarray
    Qdd: np.ndarray
    payload: str

    @property
    def Q_max(self) -> np.ndarray:
        """max_t |Q_0ℓ| per mode."""
        return np.abs(self.Q).max(axis=0)

    @property
    def Qdd_max(self) -> np.ndarray:
        """max_t |Q̈_0ℓ| per mode."""
        return np.abs(self.Qdd).max(axis=0)


def lv_alone_response(lv: LaunchVehicle, modal_force: np.ndarray, dt: float, *,
                      payload: Payload = "unloaded", spacecraft: Spacecraft | None = None) -> LVAloneResponse:
    """Transient of the launch vehicle alone under its modal forces (exact, first-order hold).

    Parameters
    ----------
    lv : LaunchVehicle
    modal_force : (N, L) array_like
        F_ℓ(t_k), N.
    dt : float
        Sample interval, s.
    payload : {"unloaded", "interface_mass", "rigid"}
        Unloaded interface (the paper's example), the spacecraft condensed to its
        interface, or the spacecraft as a rigid body (both need ``spacecraft``; see the
        module docstring).
    """
    F = np.asarray(modal_force, dtype=float)
    Q, Qdd = LVAloneIntegrator(lv, dt, payload=payload, spacecraft=spacecraft).step(F)
    return LVAloneResponse(time=float(dt) * np.arange(Q.shape[0]), dt=float(dt), Q=Q, Qdd=Qdd, payload=payload)


def lv_alone_system(lv: LaunchVehicle, payload: Payload = "unloaded", spacecraft: Spacecraft | None = None):
    """The system of the LV-alone analysis: unloaded, with the spacecraft condensed to its interface, or rigid.

    Returns a :class:`~gmss_ros.dynamics.coupling.CoupledSystem` (unloaded, interface mass)
    or a :class:`RigidPayloadSystem` (rigid).
    """
    if check_choice("payload", payload) == "unloaded":
        return couple(lv)
    if spacecraft is None:
        raise ValueError(f"spacecraft: required for payload={payload!r}")
    if payload == "rigid":
        return RigidPayloadSystem(lv, spacecraft)
    return couple(lv, spacecraft.truncated(0))


def interface_rigid_basis(sc: Spacecraft) -> np.ndarray:
    """U (Ī, r): orthonormal basis of the rigid-body motions of the spacecraft interface (r <= 6).

    From Φ_iA of the interface geometry when known (its range), else the null space of
    k_ii (eigenvalues below :data:`RIGID_KII_TOL` of the stiffness scale).
    """
    if sc.interface_coords is not None:
        phi = sc.interface_rigid_modes()
        u, sv, _ = np.linalg.svd(phi, full_matrices=False)
        return u[:, sv > 1e-10 * sv[0]]
    k = 0.5 * (sc.k_ii + sc.k_ii.T)
    lam, vec = np.linalg.eigh(k)
    w_max = float(np.max(sc.omega_s)) if sc.n_modes else 0.0
    scale = max(float(np.max(np.abs(lam))), w_max**2 * float(np.linalg.norm(sc.m_ii, 2)), 1e-300)
    return vec[:, np.abs(lam) <= RIGID_KII_TOL * scale]


def rigid_payload_basis(lv: LaunchVehicle, sc: Spacecraft, interface_rows=None) -> np.ndarray:
    """N (L, r): orthonormal basis of the LV modal motions that move the SC interface rigidly (P Φ_iℓ N = 0)."""
    phi = lv.phi_interface if interface_rows is None else lv.phi_interface[np.asarray(interface_rows)]
    if phi.shape[0] != sc.n_interface:
        raise ValueError(f"phi_interface: {phi.shape[0]} interface rows for a spacecraft with "
                         f"{sc.n_interface} interface DOFs")
    U = interface_rigid_basis(sc)
    D = phi - U @ (U.T @ phi)  # P Φ_iℓ: the interface deformation of each LV mode
    if not np.any(D):
        return np.eye(lv.n_modes)
    _, sv, vt = np.linalg.svd(D)
    tol = 1e-10 * max(float(sv[0]), float(np.linalg.norm(phi, 2)))
    rank = int(np.sum(sv > tol))
    return np.ascontiguousarray(vt[rank:].T)


class RigidPayloadSystem:
    """The LV loaded with the spacecraft as a rigid body (``payload="rigid"``; module docstring).

    Attributes
    ----------
    basis : (L, r) ndarray
        N: Q_ℓ = N η.
    mass, damping, stiffness : (r, r) ndarray
        Nᵀ(M_LL + Φ_ℓi m_ii Φ_iℓ)N, Nᵀ(C_LL + Φ_ℓi c_ii Φ_iℓ)N, Nᵀ K_LL N.
    input_matrix : (r, L) ndarray
        Nᵀ.
    """

    def __init__(self, lv: LaunchVehicle, sc: Spacecraft, interface_rows=None) -> None:
        self.lv = lv
        full = couple(lv, sc.truncated(0), interfaces=None if interface_rows is None else [interface_rows])
        N = rigid_payload_basis(lv, sc, interface_rows)
        self.basis = N
        sym = lambda a: 0.5 * (a + a.T)  # noqa: E731
        self.mass = sym(N.T @ full.mass @ N)
        self.damping = sym(N.T @ full.damping @ N)
        self.stiffness = sym(N.T @ lv.stiffness @ N)
        self.input_matrix = np.ascontiguousarray(N.T)
        self.n_rigid = lv.n_rigid

    @property
    def n_dof(self) -> int:
        """r, the LV modal motions compatible with a rigid interface."""
        return self.mass.shape[0]

    def integrator(self, dt: float):
        """Streaming integrator of η (a :class:`~gmss_ros.dynamics.recovery.StreamingIntegrator`)."""
        from .integrate import ModalSolution
        from .recovery import StreamingIntegrator

        dt = ck.positive_scalar(dt, "dt")
        sol = ModalSolution(self.mass, self.damping, self.stiffness, self.input_matrix, dt, n_rigid=self.n_rigid)
        return StreamingIntegrator(self, sol, None, None, 0.0)


class LVAloneIntegrator:
    """Streaming LV-alone response: ``step(F) -> (Q_0ℓ, Q̈_0ℓ)`` for blocks of modal forces.

    The unloaded LV is uncoupled and runs the per-mode exact recursion of
    :class:`gmss_ros.dynamics.uncoupled.UncoupledIntegrator`; otherwise (interface mass,
    or modal matrices that are not of that form) the general streaming integrator.  Both
    give the same exact first-order-hold solution.
    """

    def __init__(self, lv: LaunchVehicle, dt: float, *, payload: Payload = "unloaded",
                 spacecraft: Spacecraft | None = None) -> None:
        system = lv_alone_system(lv, payload, spacecraft)
        self.n_modes = lv.n_modes
        self._basis = getattr(system, "basis", None)
        self._fast = UncoupledIntegrator.of(system.mass, system.damping, system.stiffness, system.input_matrix,
                                            ck.positive_scalar(dt, "dt"))
        self._integ = None if self._fast is not None else system.integrator(dt)

    def reset(self) -> None:
        """Back to rest: the next sample is the initial instant again."""
        (self._fast or self._integ).reset()

    def step(self, modal_force) -> tuple[np.ndarray, np.ndarray]:
        """LV modal displacements and accelerations (m, L) at the samples of a force block (m, L)."""
        if self._fast is not None:
            return self._fast.step(modal_force)
        res = self._integ.step(modal_force)
        if self._basis is not None:  # rigid payload: Q_0ℓ = N η
            N = self._basis
            return (res.linear(key=("rigid_Q", 0), build=lambda: [(N, 0)]),
                    res.linear(key=("rigid_Q", 2), build=lambda: [(N, 2)]))
        return res.lv_modal(0), res.lv_modal(2)


def unit_velocity_peak(omega: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Peak of h(t) = e^{-ζωt} sin(ω_d t)/ω_d (unit initial velocity), per mode; inf for ω = 0."""
    w = np.asarray(omega, dtype=float)
    z = np.asarray(zeta, dtype=float)
    out = np.full(w.shape, np.inf)
    el = w > 0
    q = np.sqrt(1.0 - z[el] ** 2)
    t_peak = np.arctan2(q, z[el]) / (w[el] * q)
    out[el] = np.exp(-z[el] * w[el] * t_peak) * np.sin(w[el] * q * t_peak) / (w[el] * q)
    return out


def initial_velocity(lv: LaunchVehicle, response: "LVAloneResponse | np.ndarray") -> np.ndarray:
    """v_0ℓ = max|Q_0ℓ| / max|h_ℓ| for elastic modes (Q units); 0 for rigid modes.

    ``response`` is the LV-alone response or directly the (L,) maxima max_t |Q_0ℓ|.
    """
    q_max = response.Q_max if isinstance(response, LVAloneResponse) else np.asarray(response, dtype=float)
    if q_max.shape != (lv.n_modes,):
        raise ValueError(f"response: expected {lv.n_modes} modal maxima, got shape {q_max.shape}")
    peak_h = unit_velocity_peak(lv.omega, lv.zeta)
    v0 = np.zeros(lv.n_modes)
    el = ~lv.rigid
    v0[el] = q_max[el] / peak_h[el]
    return v0
