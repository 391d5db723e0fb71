"""GMSS bounds of the spacecraft response: weights, tunings, combination (Eqs. 24-34).

Inputs are the substructures and the launch-vehicle-alone analysis
(:mod:`gmss_ros.dynamics.lv_alone`); the pair bounds Q_sℓ come from
:mod:`gmss_ros.dynamics.gmss_pair` (Eqs. 14-23).

Spacecraft normal modes (Eqs. 24-25)
------------------------------------
For every tuning (default 0, +5 %, -5 % on the SC frequencies) and pair (s, ℓ):

* ``Q_sℓ`` — pair bound with impedance (Eq. 22, 23 or the exact peak of Eq. 16), from
  the idealised initial velocity v_0ℓ (elastic LV modes);
* ``Q_0sℓ`` — the same bound without impedance (μ_sℓ → 0 in the pair dynamics, the
  participation kept), the paper's subscript 0;
* ``P_sℓ = max|q_0s^(ℓ)|`` — the exact peak of SC mode s base-driven by LV mode ℓ alone,
  ``q̈_s + 2ζ_sω_s q̇_s + ω_s² q_s = -m_si Φ_iℓ Q̈_0ℓ(t)``, and ``P_s = |q_0s|max`` driven by
  all LV modes at once (the left-hand side of Eq. 25).

Weights (closure of Eq. 25, ``weights="calibrated"``): ``W_sℓ = c_s r_sℓ`` with
``r_sℓ = P_sℓ / Q_0sℓ`` (how far the real single-mode drive is from the idealised one)
and ``c_s = P_s / ‖P_sℓ‖^ℓ`` (the real phasing between LV modes against their rss),
so that Eq. 25, ``P_s = ‖W_sℓ Q_0sℓ‖^ℓ``, holds exactly.  ``weights="uniform"`` uses
one W_s per SC mode solving Eq. 25.

Rigid LV modes: the idealised impulse gives no SC response (a free rigid pair only
drifts), yet a step-like thrust produces the quasi-static acceleration that dominates
the longitudinal loads.  They are therefore carried by their actual accelerations:
their pair term is the exact base-drive peak ``P_sℓ`` itself (weighted by c_s), which
contains the quasi-static deformation and its dynamic overshoot.

``Q_s = ‖W_sℓ Q_sℓ‖^ℓ`` (Eq. 24).  The modal acceleration bound ``Q̈_s`` is built the
same way from the pair acceleration bounds and the exact peaks of q̈_s.

Interface modes (Eqs. 26-27)
----------------------------
The interface motion ``q_i = Φ_iℓ Q_ℓ`` is fully correlated across the interface DOFs
of one LV mode: combining ``φ_ai Q̈_i`` by rss over i (the literal Eq. 31) splits a rigid
1.8 g longitudinal acceleration over the three interface nodes and returns 1.8/√3 g —
unconservative.  The default (``interface="lv_alone"``) takes the interface-mode part of
each physical quantity from the LV-alone histories with all LV modes in phase as they
really are, e.g. ``max_t |Σ_ℓ φ_ai Φ_iℓ Q̈_0ℓ(t)|`` for the acceleration at DOF a (the
zero-impedance limit, which is what Eq. 25 also calibrates to).  ``interface="eq27"``
gives the paper's literal form: ``Q̈_ℓ = v_0ℓ sqrt(ω_ℓ² + k_ℓℓ)`` (Eq. 27; rigid modes
max|Q̈_0ℓ|), ``Q̈_i = ‖Φ_iℓ Q̈_ℓ‖^ℓ`` and ``‖φ_ai Q̈_i‖^i``.

Physical bounds
---------------
* relative displacement (Eq. 29): ``‖(φ_as - φ_bs) Q_s‖^s + interface part``;
* absolute acceleration, Eq. 31: ``‖φ_as Q̈_s‖^s + interface part of φ_ai q̈_i``;
  Eq. 32: ``‖φ_as ω_s² Q_s‖^s + interface part of (φ_ai - φ_as m_si) q̈_i``;
* member loads, Eq. 33: ``‖C_ba φ_as Q_s‖^s + interface part of C_ba φ_ai q_i``;
  Eq. 34: ``‖C_ba φ_as ω_s⁻² Q̈_s‖^s + part of C_ba φ_as ω_s⁻² m_si q̈_i + part of C_ba φ_ai q_i``.

Accelerations m/s², displacements m, loads N; ``G0`` converts to g.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from . import gmss_pair as gp
from .basedrive import SDOFPeakGrid, SDOFPeakTracker
from ._kernels import absmax_product
from .launch_vehicle import LaunchVehicle
from .lv_alone import LVAloneResponse, initial_velocity
from .spacecraft import Spacecraft

#: Standard gravity, m/s² (for results in g).
G0 = 9.80665

METHODS = ("eq22", "eq23", "exact")


def _rss(x: np.ndarray, axis: int) -> np.ndarray:
    return np.sqrt(np.sum(np.square(x), axis=axis))


def _safe_div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.divide(a, b, out=np.zeros(np.broadcast(a, b).shape), where=b > 0)


@dataclass
class GMSSBounds:
    """GMSS bounds for one spacecraft, per tuning (leading axis) and enveloped.

    Attributes
    ----------
    tunings : (T,) ndarray
        Relative shifts of the SC frequencies (0.05 = +5 %).
    labels : tuple of str
        Output DOF names of the spacecraft.
    v_0l : (L,) ndarray
        Idealised initial velocities (Q units), 0 for rigid LV modes.
    W_sl, Q_sl, Q_0sl, P_sl : (T, S, L) ndarray
        Weights, pair bounds with and without impedance, exact single-mode base-drive
        peaks (rigid columns: Q_sl = Q_0sl = P_sl, the term used).
    P_s, Q_s, Qdd_s : (T, S) ndarray
        Exact base-drive peak (Eq. 25 left side), modal displacement and acceleration
        bounds (Eq. 24).
    Qdd_i : (Ī,) ndarray
        Interface modal acceleration bounds (Eq. 26/27 per ``interface``), m/s².
    A_eq31, A_eq32 : (T, n_out) ndarray
        Absolute acceleration bounds, m/s².
    F_eq33, F_eq34 : (T, n_members) ndarray or None
        Member load bounds, N.
    uncoupled : (S, L) bool ndarray
        Pairs uncoupled through the interface (P_sℓ = W_sℓ = 0; see
        :class:`LVAloneStatistics` ``coupling_tol``).
    """

    tunings: np.ndarray
    labels: tuple
    method: str
    weights: str
    interface: str
    v_0l: np.ndarray
    W_sl: np.ndarray
    Q_sl: np.ndarray
    Q_0sl: np.ndarray
    P_sl: np.ndarray
    P_s: np.ndarray
    Q_s: np.ndarray
    Qdd_s: np.ndarray
    Qdd_i: np.ndarray
    A_eq31: np.ndarray
    A_eq32: np.ndarray
    A_interface: np.ndarray
    F_eq33: np.ndarray | None = None
    F_eq34: np.ndarray | None = None
    member_labels: tuple = ()
    uncoupled: np.ndarray | None = None

    @property
    def acceleration(self) -> np.ndarray:
        """Design acceleration bound per output DOF, m/s²: envelope over tunings of Eq. 31."""
        return self.A_eq31.max(axis=0)

    def envelope(self, name: str) -> np.ndarray:
        """Envelope over tunings of an attribute with a leading tuning axis."""
        return getattr(self, name).max(axis=0)


def _interface_part(history: np.ndarray, maps: np.ndarray) -> np.ndarray:
    """max_t |history(t) @ maps.T| per row of maps, history (N, L), maps (p, L)."""
    if maps.shape[0] == 0 or history.shape[0] == 0:
        return np.zeros(maps.shape[0])
    return np.abs(history @ maps.T).max(axis=0)


def _stack_maps(maps: dict, n: int) -> tuple:
    """Stack named (p_k, n) maps; return the transposed stack (n, Σp_k), contiguous, and the column slice of each name."""
    rows, slices, k = [], {}, 0
    for name, m in maps.items():
        slices[name] = slice(k, k + m.shape[0])
        rows.append(m)
        k += m.shape[0]
    return np.ascontiguousarray((np.vstack(rows) if rows else np.zeros((0, n))).T), slices


def _check_options(tunings, method, weights, interface) -> np.ndarray:
    if method not in METHODS:
        raise ValueError(f"method: must be one of {METHODS}, got {method!r}")
    if weights not in ("calibrated", "uniform"):
        raise ValueError(f"weights: must be 'calibrated' or 'uniform', got {weights!r}")
    if interface not in ("lv_alone", "eq27"):
        raise ValueError(f"interface: must be 'lv_alone' or 'eq27', got {interface!r}")
    tun = np.atleast_1d(np.asarray(tunings, dtype=float))
    if tun.ndim != 1 or tun.size == 0 or not np.all(np.isfinite(tun)):
        raise ValueError("tunings: expected a non-empty list of finite relative frequency shifts")
    if np.any(1.0 + tun <= 0):
        bad = tun[1.0 + tun <= 0][0]
        raise ValueError(f"tunings: shift {bad:g} makes spacecraft frequencies non-positive (need > -1)")
    return tun


class LVAloneStatistics:
    """Running statistics of the LV-alone response that the GMSS bounds need.

    Feed the LV-alone modal displacements and accelerations in blocks of any size
    (:meth:`update`); the maxima (max|Q_0ℓ|, max|Q̈_0ℓ|), the exact base-drive peaks
    of every SC mode per LV mode and for all LV modes (per tuning), and the maxima of
    the interface-mode parts are kept, so that :func:`bounds_from_statistics` costs
    no pass over the history.  One block or many give the same result.

    Parameters
    ----------
    sc, lv : Spacecraft, LaunchVehicle
    dt : float
        Sample interval, s.
    tunings : sequence of float
        Relative SC frequency shifts.
    interface_rows : index array, optional
        Rows of ``lv.phi_interface`` of this spacecraft (default all).
    coupling_tol : float
        Pairs (s, ℓ) whose participation ``a_sℓ = m_si Φ_iℓ`` cancels to within
        ``coupling_tol`` of its terms, ``|a_sℓ| <= coupling_tol Σ_i |m_si| |Φ_iℓ|``, are
        uncoupled through the interface (e.g. lateral SC modes and longitudinal LV modes
        of a symmetric structure, where a_sℓ is round-off): their single-mode base-drive
        peaks P_sℓ are 0 and are not integrated (``uncoupled`` mask).  Default 1e-7; on the
        Galileo example such pairs are ≤ 6e-9 and coupled ones ≥ 5e-5, 70 % of all pairs are
        uncoupled, and every bound equals the all-pairs computation (``coupling_tol=0``) to
        1e-13 of its largest value (only round-off-level entries, e.g. of SC modes that no LV
        mode excites, differ; the Table-1 rows agree to 1e-12 relative).
    """

    def __init__(self, sc: Spacecraft, lv: LaunchVehicle, dt: float, tunings: Sequence[float] = (0.0, 0.05, -0.05),
                 *, interface_rows: Any = None, coupling_tol: float = 1e-7) -> None:
        self.tunings = _check_options(tunings, "eq22", "calibrated", "lv_alone")
        phi_il = lv.phi_interface if interface_rows is None else lv.phi_interface[np.asarray(interface_rows)]
        if phi_il.shape[0] != sc.n_interface:
            raise ValueError(f"phi_interface: {phi_il.shape[0]} interface rows for a spacecraft with "
                             f"{sc.n_interface} interface DOFs")
        self.sc, self.lv, self.dt, self.phi_il = sc, lv, float(dt), phi_il
        S, L = sc.n_modes, lv.n_modes
        self.a_sl = sc.m_is.T @ phi_il  # (S, L) participation of LV mode l in SC mode s
        tol = float(coupling_tol)
        if not (math.isfinite(tol) and 0.0 <= tol < 1.0):
            raise ValueError(f"coupling_tol: must be in [0, 1), got {coupling_tol!r}")
        self.coupling_tol = tol
        #: (S, L) pairs uncoupled through the interface (P_sℓ = 0, not integrated)
        self.uncoupled = np.abs(self.a_sl) <= tol * (np.abs(sc.m_is.T) @ np.abs(phi_il))
        T = self.tunings.size
        self._single, self._full = None, None
        if S:
            # SC mode s at tuning t (group t*S + s) driven by each LV mode alone: (T*S, L) oscillators
            ws_all = (sc.omega_s[None, :] * (1.0 + self.tunings[:, None])).ravel()
            self._single = SDOFPeakGrid(dt, ws_all, np.tile(sc.zeta_s, T), L, active=np.tile(~self.uncoupled, (T, 1)))
            # and by all LV modes at once (input column s of Qdd @ a_sl.T for group t*S + s)
            self._full = SDOFPeakTracker(dt, ws_all, np.tile(sc.zeta_s, T), columns=np.tile(np.arange(S), T),
                                         n_inputs=S)
        phi_ai, phi_as = sc.phi_ai, sc.phi_as
        # every interface-part map is R @ phi_il, R acting on the interface modal coordinates q_i = phi_il Q_0l:
        # the histories are reduced to the I interface coordinates once per block (I << L: fewer flops)
        I = phi_il.shape[0]
        maps_acc = {"q_i": np.eye(I), "eq31": phi_ai, "eq32": phi_ai - phi_as @ sc.m_is.T}
        maps_disp = {}
        if sc.member_coefficients is not None:
            C = sc.member_coefficients
            maps_disp["member"] = C @ phi_ai
            for t, tau in enumerate(self.tunings):
                inv_w2 = 1.0 / (sc.omega_s * (1.0 + tau)) ** 2
                maps_acc[f"member_acc_{t}"] = (C @ phi_as * inv_w2[None, :]) @ sc.m_is.T
        # one product per block for all interface-part maps of a kind
        self._acc_T, self._acc_slices = _stack_maps(maps_acc, I)
        self._disp_T, self._disp_slices = _stack_maps(maps_disp, I)
        self._phi_il_T = np.ascontiguousarray(phi_il.T)
        self.reset()

    def reset(self) -> None:
        """Forget everything fed so far."""
        L = self.lv.n_modes
        self.Q_max = np.zeros(L)
        self.Qdd_max = np.zeros(L)
        for tr in (self._single, self._full):
            if tr is not None:
                tr.reset()
        self._acc_max = np.zeros(self._acc_T.shape[1])
        self._disp_max = np.zeros(self._disp_T.shape[1])
        self.n_samples = 0

    @property
    def acc_parts(self) -> dict:
        """Running max_t |map @ Q̈_0ℓ(t)| per interface-part map (name -> (p,) array)."""
        return {k: self._acc_max[sl].copy() for k, sl in self._acc_slices.items()}

    @property
    def disp_parts(self) -> dict:
        """Running max_t |map @ Q_0ℓ(t)| per interface-part map (name -> (p,) array)."""
        return {k: self._disp_max[sl].copy() for k, sl in self._disp_slices.items()}

    def update(self, Q: np.ndarray, Qdd: np.ndarray) -> None:
        """Feed LV-alone modal displacements and accelerations, each (n, L)."""
        L = self.lv.n_modes
        Q = np.asarray(Q, dtype=float)
        Qdd = np.asarray(Qdd, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != L or Qdd.shape != Q.shape:
            raise ValueError(f"Q, Qdd: expected two arrays of shape (n, {L}), got {Q.shape} and {Qdd.shape}")
        if Q.shape[0] == 0:
            return
        self.Q_max = np.maximum(self.Q_max, np.abs(Q).max(axis=0))
        self.Qdd_max = np.maximum(self.Qdd_max, np.abs(Qdd).max(axis=0))
        qdd_i = Qdd @ self._phi_il_T  # (n, I) interface modal accelerations of the LV alone
        if self._single is not None:
            self._single.update(Qdd)
            self._full.update(qdd_i @ self.sc.m_is)  # = Qdd @ a_sl.T
        absmax_product(qdd_i, self._acc_T, self._acc_max)
        if self._disp_T.shape[1]:
            absmax_product(Q @ self._phi_il_T, self._disp_T, self._disp_max)
        self.n_samples += Q.shape[0]

    def base_drive(self, t: int) -> tuple:
        """(P_sℓ disp, P_sℓ acc, P_s disp, P_s acc) for tuning index t."""
        S, L = self.sc.n_modes, self.lv.n_modes
        if not S:
            z = np.zeros((0, L))
            return z, z, np.zeros(0), np.zeros(0)
        g = slice(t * S, (t + 1) * S)
        amp = np.abs(self.a_sl)
        return (amp * self._single.disp[g], amp * self._single.acc[g], self._full.disp[g].copy(),
                self._full.acc[g].copy())


def gmss_bounds(sc: Spacecraft, lv: LaunchVehicle, lv_alone: LVAloneResponse, *,
                tunings: Sequence[float] = (0.0, 0.05, -0.05), method: str = "eq22",
                weights: str = "calibrated", interface: str = "lv_alone",
                interface_rows: Any = None, coupling_tol: float = 1e-7) -> GMSSBounds:
    """GMSS bounds of spacecraft modal, interface and physical responses (Eqs. 22-34).

    Parameters
    ----------
    sc : Spacecraft
    lv : LaunchVehicle
    lv_alone : LVAloneResponse
        LV-alone analysis under the same modal forces.
    tunings : sequence of float
        Relative SC frequency shifts (each > -1).
    method : {"eq22", "eq23", "exact"}
        Pair bound: Eqs. 20-22, the closed form Eq. 23, or the exact peak of Eq. 16.
    weights : {"calibrated", "uniform"}
        W_sℓ closure of Eq. 25 (see module docstring).
    interface : {"lv_alone", "eq27"}
        Interface-mode part (see module docstring).
    interface_rows : index array, optional
        Rows of ``lv.phi_interface`` of this spacecraft (default: all rows).
    coupling_tol : float
        Pairs uncoupled through the interface (see :class:`LVAloneStatistics`).
    """
    _check_options(tunings, method, weights, interface)
    L = lv.n_modes
    if lv_alone.Qdd.shape[1] != L:
        raise ValueError(f"lv_alone: has {lv_alone.Qdd.shape[1]} modes, the launch vehicle {L}")
    stats = LVAloneStatistics(sc, lv, lv_alone.dt, tunings, interface_rows=interface_rows,
                              coupling_tol=coupling_tol)
    stats.update(lv_alone.Q, lv_alone.Qdd)
    return bounds_from_statistics(stats, method=method, weights=weights, interface=interface)


def bounds_from_statistics(stats: LVAloneStatistics, *, method: str = "eq22", weights: str = "calibrated",
                           interface: str = "lv_alone") -> GMSSBounds:
    """GMSS bounds from running LV-alone statistics (see :func:`gmss_bounds`)."""
    sc, lv, phi_il = stats.sc, stats.lv, stats.phi_il
    tun = _check_options(stats.tunings, method, weights, interface)
    L = lv.n_modes
    S = sc.n_modes
    T = tun.size
    el = ~lv.rigid
    rg = lv.rigid
    v0 = initial_velocity(lv, stats.Q_max)
    duration = stats.n_samples * stats.dt
    f_low = []
    if el.any():
        f_low.append(float(lv.omega[el].min()) / (2 * np.pi))
    if S:
        f_low.append(float(sc.omega_s.min() * (1 + tun.min())) / (2 * np.pi))
    if f_low and duration * min(f_low) < 1.0:
        warnings.warn(
            f"force history: {duration:.3g} s is shorter than one period of the lowest mode "
            f"({min(f_low):.3g} Hz); v_0l and the base-drive peaks may be underestimated",
            RuntimeWarning, stacklevel=2)

    W = np.zeros((T, S, L))
    Qsl = np.zeros((T, S, L))
    Q0sl = np.zeros((T, S, L))
    Psl = np.zeros((T, S, L))
    Ps = np.zeros((T, S))
    Qs = np.zeros((T, S))
    Qdds = np.zeros((T, S))
    for t, tau in enumerate(tun):
        ws = sc.omega_s * (1.0 + tau)
        if S == 0:
            continue
        P_d, P_a, Ps_d, Ps_a = stats.base_drive(t)
        # pair bounds on elastic LV modes, with and without impedance
        Qe = np.zeros((S, int(el.sum())))
        Qdde = np.zeros_like(Qe)
        Q0e = np.zeros_like(Qe)
        Qdd0e = np.zeros_like(Qe)
        if el.any():
            pp = gp.pair_parameters(sc.m_ii_res, sc.m_is, sc.k_ii, sc.c_ii, ws, sc.zeta_s,
                                    lv.modal_mass[np.ix_(el, el)], lv.omega[el], lv.zeta[el], phi_il[:, el])
            v0X = pp.M_sl * v0[el][None, :]
            pp0 = pp._replace(mu_sl=np.zeros_like(pp.mu_sl))
            qf = pp.q_per_X
            if method == "exact":
                Qe = gp.exact_peak(pp, v_0l=v0X, quantity="X_s").q_value
                Qdde = gp.exact_peak(pp, v_0l=v0X, quantity="Xdd_s").q_value
                Q0e = qf * gp.exact_peak(pp0, v_0l=v0X, quantity="X_s").value
                Qdd0e = qf * gp.exact_peak(pp0, v_0l=v0X, quantity="Xdd_s").value
            else:
                fn = gp.gmss_bound if method == "eq22" else gp.gmss_bound_eq23
                b = fn(pp, v0X)
                b0 = fn(pp0, v0X)
                Qe, Qdde = b.Q_sl, b.Qdd_sl
                Q0e, Qdd0e = qf * b0.X_s, qf * b0.Xdd_s

        # combination (Eq. 24) with Eq. 25 weights
        def combine(pair_e, pair0_e, P_single, P_total):
            terms = np.zeros((S, L))
            w = np.zeros((S, L))
            if weights == "calibrated":
                c_s = _safe_div(P_total, _rss(P_single, axis=1))
                w[:, el] = c_s[:, None] * _safe_div(P_single[:, el], pair0_e)
                w[:, rg] = c_s[:, None]
                terms[:, el] = w[:, el] * pair_e
                terms[:, rg] = w[:, rg] * P_single[:, rg]
            else:
                denom = np.sqrt(np.sum(pair0_e**2, axis=1) + np.sum(P_single[:, rg] ** 2, axis=1))
                W_s = _safe_div(P_total, denom)
                w[:] = W_s[:, None]
                terms[:, el] = W_s[:, None] * pair_e
                terms[:, rg] = W_s[:, None] * P_single[:, rg]
            w[stats.uncoupled] = 0.0  # no participation: no weight (their terms are 0 anyway)
            return _rss(terms, axis=1), w

        Qs[t], W[t] = combine(Qe, Q0e, P_d, Ps_d)
        Qdds[t], _ = combine(Qdde, Qdd0e, P_a, Ps_a)
        Qsl[t][:, el], Qsl[t][:, rg] = Qe, P_d[:, rg]
        Q0sl[t][:, el], Q0sl[t][:, rg] = Q0e, P_d[:, rg]
        Psl[t] = P_d
        Ps[t] = Ps_d

    # interface-mode parts (tuning independent)
    phi_ai, phi_as = sc.phi_ai, sc.phi_as
    if interface == "lv_alone":
        Qdd_i = stats.acc_parts["q_i"]
        A_i31 = stats.acc_parts["eq31"]
        A_i32 = stats.acc_parts["eq32"]
    else:
        k_ll = np.diag(phi_il.T @ sc.k_ii @ phi_il) / np.diag(lv.modal_mass)
        Qdd_l = np.where(rg, stats.Qdd_max, v0 * np.sqrt(lv.omega**2 + k_ll))
        Qdd_i = _rss(np.abs(phi_il) * Qdd_l[None, :], axis=1)
        A_i31 = _rss(np.abs(phi_ai) * Qdd_i[None, :], axis=1)
        A_i32 = _rss(np.abs(phi_ai - phi_as @ sc.m_is.T) * Qdd_i[None, :], axis=1)
    ws_t = sc.omega_s[None, :] * (1.0 + tun[:, None])  # (T, S)
    A31 = _rss(np.abs(phi_as)[None, :, :] * Qdds[:, None, :], axis=2) + A_i31[None, :]
    A32 = _rss(np.abs(phi_as)[None, :, :] * (ws_t**2 * Qs)[:, None, :], axis=2) + A_i32[None, :]
    F33 = F34 = None
    if sc.member_coefficients is not None:
        C = sc.member_coefficients
        part_disp = stats.disp_parts["member"]
        F33 = _rss(np.abs(C @ phi_as)[None, :, :] * Qs[:, None, :], axis=2) + part_disp[None, :]
        F34 = np.zeros_like(F33)
        for t in range(T):
            inv_w2 = 1.0 / ws_t[t] ** 2
            part_acc = stats.acc_parts[f"member_acc_{t}"]
            F34[t] = _rss(np.abs(C @ phi_as * inv_w2[None, :]) * Qdds[t][None, :], axis=1) + part_acc + part_disp
    return GMSSBounds(
        tunings=tun, labels=sc.labels, method=method, weights=weights, interface=interface, v_0l=v0,
        W_sl=W, Q_sl=Qsl, Q_0sl=Q0sl, P_sl=Psl, P_s=Ps, Q_s=Qs, Qdd_s=Qdds, Qdd_i=Qdd_i,
        A_eq31=A31, A_eq32=A32, A_interface=A_i31, F_eq33=F33, F_eq34=F34, member_labels=sc.member_labels,
        uncoupled=stats.uncoupled.copy(),
    )


def relative_displacement_bound(sc: Spacecraft, lv: LaunchVehicle, lv_alone: LVAloneResponse,
                                bounds: GMSSBounds, a: Sequence[int], b: Sequence[int]) -> np.ndarray:
    """D_a/b (Eq. 29) per tuning, (T, n_pairs), m: ‖(φ_as - φ_bs) Q_s‖^s + interface part."""
    ia = np.atleast_1d(np.asarray(a, dtype=np.intp))
    ib = np.atleast_1d(np.asarray(b, dtype=np.intp))
    if ia.shape != ib.shape:
        raise ValueError(f"a, b: need the same number of DOFs, got {ia.size} and {ib.size}")
    for name, idx in (("a", ia), ("b", ib)):
        if np.any((idx < 0) | (idx >= sc.n_out)):
            raise ValueError(f"{name}: DOF index out of range 0..{sc.n_out - 1}")
    dphi_s = sc.phi_as[ia] - sc.phi_as[ib]
    dphi_i = sc.phi_ai[ia] - sc.phi_ai[ib]
    part = _interface_part(lv_alone.Q, dphi_i @ lv.phi_interface)
    return _rss(np.abs(dphi_s)[None, :, :] * bounds.Q_s[:, None, :], axis=2) + part[None, :]
