"""Launch-vehicle-alone analysis and the idealised modal impulse (v_0ℓ).

The GMSS bounds need only "a minimum of information about the modal response of a
previously obtained transient analysis of the unloaded launch vehicle": its modal
displacements and accelerations Q_0ℓ(t), Q̈_0ℓ(t) under the same modal forces.
:func:`lv_alone_response` runs it with the exact integrator, either unloaded (as in
the paper's example) or loaded by the spacecraft condensed to its interface
(``payload="interface_mass"``: the spacecraft with no normal modes, i.e. its full
interface mass m_ii and interface stiffness k_ii, the "rigid payload" of Eq. 25).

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
        ``"unloaded"`` or ``"interface_mass"``.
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
    payload : {"unloaded", "interface_mass"}
        Unloaded interface (the paper's example) or the spacecraft condensed to its
        interface (needs ``spacecraft``).
    """
    F = np.asarray(modal_force, dtype=float)
    Q, Qdd = LVAloneIntegrator(lv, dt, payload=payload, spacecraft=spacecraft).step(F)
    return LVAloneResponse(time=float(dt) * np.arange(Q.shape[0]), dt=float(dt), Q=Q, Qdd=Qdd, payload=payload)


def lv_alone_system(lv: LaunchVehicle, payload: Payload = "unloaded", spacecraft: Spacecraft | None = None):
    """The system of the LV-alone analysis: the LV unloaded, or with the spacecraft condensed to its interface."""
    if check_choice("payload", payload) == "unloaded":
        return couple(lv)
    if spacecraft is None:
        raise ValueError("spacecraft: required for payload='interface_mass'")
    return couple(lv, spacecraft.truncated(0))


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
