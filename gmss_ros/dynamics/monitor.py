"""Streaming GMSS monitor: what the bounds node runs, block by block.

:class:`GMSSMonitor` takes LV modal-force blocks (for the LV-alone analysis, v_0ℓ and
the W_sℓ weights) and coupled spacecraft-acceleration blocks (for the running
transient maxima), and gives at any time the current bounds and the Table-1
summary.  Fed the whole record, it gives exactly :func:`gmss_ros.dynamics.table1`.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .bounds import GMSSBounds, LVAloneStatistics, _check_options, bounds_from_statistics
from .launch_vehicle import LaunchVehicle
from .lv_alone import LVAloneIntegrator
from .spacecraft import Spacecraft
from .table1 import Table1, build_table, select_dofs


class GMSSMonitor:
    """Running GMSS bounds and transient maxima of one spacecraft.

    Parameters
    ----------
    sc, lv : Spacecraft, LaunchVehicle
    dt : float
        Sample interval of the modal forces, s.
    tunings, method, weights, interface
        See :func:`gmss_ros.dynamics.bounds.gmss_bounds`.
    payload : {"unloaded", "interface_mass"}
        LV-alone configuration (see :mod:`gmss_ros.dynamics.lv_alone`).
    dofs : sequence of str or int, optional
        Output DOFs of the summary (default every node/DOF 1-3).
    bound_rule : str
        Design column of the summary (see :func:`gmss_ros.dynamics.table1.build_table`).
    coupling_tol : float
        Pairs uncoupled through the interface (see
        :class:`gmss_ros.dynamics.bounds.LVAloneStatistics`).
    """

    def __init__(self, sc: Spacecraft, lv: LaunchVehicle, dt: float, *,
                 tunings: Sequence[float] = (0.0, 0.05, -0.05), method: str = "eq22",
                 weights: str = "calibrated", interface: str = "lv_alone", payload: str = "unloaded",
                 dofs: Any = None, bound_rule: str = "eq31", coupling_tol: float = 1e-7) -> None:
        self.sc, self.lv, self.dt = sc, lv, float(dt)
        self.options = {"method": method, "weights": weights, "interface": interface}
        self.payload = payload
        self.bound_rule = bound_rule
        self.dofs = select_dofs(sc, dofs)
        self.stats = LVAloneStatistics(sc, lv, dt, tunings, coupling_tol=coupling_tol)
        _check_options(tunings, method, weights, interface)
        self._lv_alone = LVAloneIntegrator(lv, dt, payload=payload, spacecraft=sc)
        self.reset()

    def reset(self) -> None:
        """Start over (a new event, or the stream looped)."""
        self._lv_alone.reset()
        self.stats.reset()
        self.transient_peak = np.zeros(self.sc.n_out)
        self.n_response_samples = 0

    def warm_up(self) -> None:
        """Run every code path once on a few zero samples, then :meth:`reset`.

        Output maps get built and compiled-kernel specialisations loaded now, so that the
        first real block is not delayed (the nodes call this at start-up).
        """
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "shorter than one period": expected for 3 samples
            self.update_force(np.zeros((3, self.lv.n_modes)))
            self.update_response(np.zeros((3, self.sc.n_out)))
            self.table()
        self.reset()

    @property
    def n_force_samples(self) -> int:
        """Modal-force samples fed to the LV-alone analysis."""
        return self.stats.n_samples

    def update_force(self, modal_force: Any) -> None:
        """Feed a block of LV modal forces (m, L), N."""
        self.stats.update(*self._lv_alone.step(modal_force))

    def update_response(self, sc_acceleration: Any) -> None:
        """Feed a block of coupled SC accelerations (m, n_out), m/s², in ``sc.labels`` order."""
        a = np.asarray(sc_acceleration, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.sc.n_out:
            raise ValueError(f"sc_acceleration: expected shape (m, {self.sc.n_out}), got {a.shape}")
        if a.shape[0]:
            self.transient_peak = np.maximum(self.transient_peak, np.abs(a).max(axis=0))
        self.n_response_samples += a.shape[0]

    def bounds(self) -> GMSSBounds:
        """Current GMSS bounds from everything fed so far."""
        return bounds_from_statistics(self.stats, **self.options)

    def table(self) -> Table1:
        """Current Table-1 summary (transient maxima so far beside the bounds)."""
        b = self.bounds()
        rows = build_table(self.sc.labels, self.dofs, self.transient_peak, b, self.bound_rule)
        return Table1(rows=rows, bounds=b, transient_peak=self.transient_peak.copy(), bound_rule=self.bound_rule,
                      meta={"tunings": list(map(float, self.stats.tunings)), **self.options, "payload": self.payload,
                            "dt": self.dt, "n_steps": self.n_force_samples})
