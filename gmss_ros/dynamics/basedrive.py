"""Exact peaks of single-DOF oscillators driven by base accelerations.

For each channel c the relative coordinate z obeys

    z̈ + 2 ζ_c ω_c ż + ω_c² z = -ü_c(t),

with ü_c linear between samples (first-order hold), which is exact for the
integrator's own input convention.  With the complex mode ξ (z = 2 Re ξ,
ξ̇ = λ ξ - ü/(2 i ω_d), λ = -ζω + i ω_d) the recursion of
:mod:`gmss_ros.dynamics.integrate` applies unchanged.

Used by the GMSS weights (Eq. 25): |q_0s|max is the exact peak of spacecraft mode s
base-driven by the interface acceleration of the launch-vehicle-alone analysis,
``q̈_s + 2ζ_s ω_s q̇_s + ω_s² q_s = -m_si Φ_iℓ Q̈_0ℓ(t)``.

Peaks are taken at the samples; at n samples per cycle of ω_c the sampled peak of a
sinusoid is low by at most 1 - cos(π/n) (1.4 % at 19 points per cycle, 0.5 % at 32).
"""
from __future__ import annotations

import numpy as np

from . import _checks as ck
from . import _threads
from ._kernels import GRID_PAD, GRID_TILE, sdof_grid_numba, sdof_diag, sdof_track, sdof_track_coefficients
from .integrate import phi_functions


def _oscillators(omega, zeta) -> tuple[np.ndarray, np.ndarray]:
    """Checked circular frequencies (rad/s, > 0) and damping ratios (0 <= ζ < 1)."""
    w = ck.vector(omega, "omega")
    z = ck.vector(zeta, "zeta", w.size)
    if np.any(w <= 0):
        raise ValueError("omega: oscillator frequencies must be > 0")
    if np.any((z < 0) | (z >= 1)):
        raise ValueError("zeta: damping ratios must be in [0, 1)")
    return w, z


def grid_coefficients(dt: float, w: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(G, 8) real coefficients a_r, a_i, c0_r, c0_i, c1_r, c1_i, k_r, k_i of base-driven oscillators.

    Recursion ``x' = a x + c0 u_prev + c1 u`` of the complex mode (z = 2 Re x, exact for input linear between
    samples) and the relative acceleration ``z̈ = k_r Re x + k_i Im x - u``.
    """
    h = float(dt)
    wd = w * np.sqrt(1.0 - z**2)
    lam = -z * w + 1j * wd
    p1, p2, _ = phi_functions(lam * h)
    gain = -1.0 / (2j * wd)
    a, c0, c1 = np.exp(lam * h), gain * h * (p1 - p2), gain * h * p2
    # z = 2 Re x, ż = 2 Re(λ x), z̈ = -ü - 2ζω ż - ω² z = k_r Re x + k_i Im x - ü
    k_r = -4.0 * z * w * lam.real - 2.0 * w**2
    k_i = 4.0 * z * w * lam.imag
    return np.column_stack([a.real, a.imag, c0.real, c0.imag, c1.real, c1.imag, k_r, k_i])


def _accel(accel, n_inputs: int) -> np.ndarray:
    """Checked base-acceleration block (n, n_inputs)."""
    u = ck.as_float_array(accel, "accel", ndim=2)
    if u.shape[1] != n_inputs:
        raise ValueError(f"accel: expected {n_inputs} columns, got {u.shape[1]}")
    return u


class SDOFPeakTracker:
    """Streaming running maxima of base-driven oscillators (see :func:`sdof_peaks`).

    Parameters
    ----------
    dt : float
        Sample interval, s.
    omega, zeta : (C,) array_like
        Circular frequency (rad/s, > 0) and damping ratio (0 <= ζ < 1) per oscillator.
    columns : (C,) int array, optional
        Input column driving each oscillator (default: column c drives oscillator c).
    n_inputs : int, optional
        Number of input columns expected (default ``max(columns) + 1``).

    Notes
    -----
    Feeding a record in blocks of any size gives the same maxima as one block.
    """

    def __init__(self, dt: float, omega, zeta, *, columns=None, n_inputs: int | None = None) -> None:
        self.dt = h = ck.positive_scalar(dt, "dt")
        w, z = _oscillators(omega, zeta)
        cols = np.arange(w.size) if columns is None else np.asarray(columns, dtype=np.intp)
        if cols.shape != w.shape:
            raise ValueError(f"columns: expected {w.size} entries, got shape {cols.shape}")
        self.n_inputs = int(cols.max() + 1 if cols.size else 0) if n_inputs is None else int(n_inputs)
        if cols.size and (cols.min() < 0 or cols.max() >= self.n_inputs):
            raise ValueError(f"columns: index out of range for {self.n_inputs} input columns")
        self.columns = cols
        self.omega, self.zeta = w, z
        wd = w * np.sqrt(1.0 - z**2)
        lam = -z * w + 1j * wd
        p1, p2, _ = phi_functions(lam * h)
        gain = -1.0 / (2j * wd)  # xi' = lam xi + gain * u, z = 2 Re xi
        self._coef = sdof_track_coefficients(np.exp(lam * h), gain * h * (p1 - p2), gain * h * p2,
                                             lam.real.copy(), lam.imag.copy(), w, z)
        self.reset()

    def reset(self) -> None:
        """Back to rest, maxima cleared."""
        m = self.omega.size
        self._xr = np.zeros(m)  # complex state: real and imaginary parts
        self._xim = np.zeros(m)
        self._prev = None
        self.disp = np.zeros(m)
        self.acc = np.zeros(m)
        self.abs_acc = np.zeros(m)
        self.n_samples = 0

    def update(self, accel) -> None:
        """Feed base accelerations (n, n_inputs) sampled every dt."""
        u = _accel(accel, self.n_inputs)
        if u.shape[0] == 0:
            return
        cols = self.columns
        start = 0
        if self._prev is None:
            # at t = 0 the oscillator is at rest: relative acceleration -u(0)
            self._prev = u[0, cols].astype(float)
            self.acc = np.maximum(self.acc, np.abs(self._prev))
            start = 1
        if start < u.shape[0]:
            sdof_track(self._coef, cols, u[start:], self._prev, self._xr, self._xim, self.disp, self.acc,
                       self.abs_acc)
        self.n_samples += u.shape[0]


class SDOFPeakGrid:
    """Running peaks of a grid of base-driven oscillators: every frequency by every input.

    Oscillator (g, j) has circular frequency ``omega[g]``, damping ``zeta[g]`` and is
    driven by input column j: ``z̈ + 2ζ_g ω_g ż + ω_g² z = -ü_j(t)`` (the equation of
    :class:`SDOFPeakTracker`, whose results this equals to rounding).  This is the shape
    of the Eq. 25 base-drive peaks: SC mode s (per tuning) driven by each LV mode ℓ.
    The numba kernel (:func:`gmss_ros.dynamics._kernels.sdof_grid`) gathers a time tile of
    the active input columns, keeps it in cache for every group and vectorises over the columns.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    omega, zeta : (G,) array_like
        Circular frequency (rad/s, > 0) and damping ratio (0 <= ζ < 1) per group.
    n_inputs : int
        Input columns L.
    active : (G, L) bool array_like, optional
        Oscillators to integrate (default all); the others are never integrated and
        report 0.  Groups with the same active columns share one dense sub-grid.
    threads : int
        Threads of the kernel (default 1): the groups of all sub-grids are cut into ``threads``
        contiguous runs of equal work, run concurrently (the kernel releases the GIL).  Every
        oscillator is computed by the same instructions whatever the split: the results do not
        depend on ``threads``.

    Attributes
    ----------
    disp, acc : (G, L) ndarray
        max |z| and max |z̈| (relative acceleration) over the samples so far.
    """

    def __init__(self, dt: float, omega, zeta, n_inputs: int, *, active=None, threads: int = 1) -> None:
        self.dt = h = ck.positive_scalar(dt, "dt")
        w, z = _oscillators(omega, zeta)
        self.n_inputs = L = int(n_inputs)
        self.threads = _threads.check_threads(threads)
        G = w.size
        act = np.ones((G, L), dtype=bool) if active is None else np.asarray(active, dtype=bool)
        if act.shape != (G, L):
            raise ValueError(f"active: expected shape ({G}, {L}), got {act.shape}")
        self.omega, self.zeta, self.active = w, z, act.copy()
        coef = grid_coefficients(h, w, z)
        # dense sub-grids: groups with identical active columns
        self._parts = []
        rows: dict[bytes, list[int]] = {}
        for g in range(G):
            if act[g].any():
                rows.setdefault(act[g].tobytes(), []).append(g)
        for g_list in rows.values():
            gi = np.asarray(g_list, dtype=np.intp)
            cj = np.flatnonzero(act[gi[0]]).astype(np.intp)
            self._parts.append((gi, cj, np.ascontiguousarray(coef[gi])))
        #: columns of each sub-grid rounded up to a multiple of GRID_PAD (zero-input padding columns stay at
        #: rest): the kernel's vectorised inner loop then has no scalar remainder
        self._width = [-(-cj.size // GRID_PAD) * GRID_PAD for _, cj, _ in self._parts]
        #: per thread: [(sub-grid, first group, end group)]: the groups of all sub-grids in order, cut into
        #: ``threads`` contiguous runs of equal work (groups x padded width) to within one group
        self._ranges = _split_groups([gi.size for gi, _, _ in self._parts], self._width, self.threads)
        #: per thread and sub-grid: the kernel's tile buffer (its padding columns stay 0)
        self._bufs = [{p: np.zeros((GRID_TILE + 1, self._width[p])) for p, _, _ in r} for r in self._ranges]
        self.reset()

    def reset(self) -> None:
        """Back to rest, maxima cleared."""
        self._state = [tuple(np.zeros((gi.size, w)) for _ in range(4)) for (gi, _, _), w in zip(self._parts, self._width)]
        self._prev = None
        self.n_samples = 0

    def _assemble(self, k: int, scale: float, rows: slice = slice(None)) -> np.ndarray:
        g0, g1, _ = rows.indices(self.active.shape[0])
        out = np.zeros((max(g1 - g0, 0), self.active.shape[1]))
        for (gi, cj, _), st in zip(self._parts, self._state):
            sel = (gi >= g0) & (gi < g1)
            if sel.all():
                out[np.ix_(gi - g0, cj)] = scale * st[k][:, :cj.size]
            elif sel.any():
                out[np.ix_(gi[sel] - g0, cj)] = scale * st[k][sel, :cj.size]
        return out

    @property
    def disp(self) -> np.ndarray:
        """max |z| per oscillator, (G, L) (0 where not active)."""
        return self._assemble(2, 2.0)

    @property
    def acc(self) -> np.ndarray:
        """max |z̈| (relative acceleration) per oscillator, (G, L) (0 where not active)."""
        return self._assemble(3, 1.0)

    def peaks(self, rows: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(disp, acc) of the groups ``rows`` only (a slice of 0..G-1), each (rows, L)."""
        return self._assemble(2, 2.0, rows), self._assemble(3, 1.0, rows)

    def _run(self, t: int, U: np.ndarray, prev: np.ndarray) -> None:
        """Thread t's share: its group range of every sub-grid over the samples U (n, L)."""
        bufs = self._bufs[t]
        for p, g0, g1 in self._ranges[t]:
            _, cj, coef = self._parts[p]
            xr, xi, dmax, amax = self._state[p]
            sdof_grid_numba(coef[g0:g1], U, prev, cj, xr[g0:g1], xi[g0:g1], dmax[g0:g1], amax[g0:g1], bufs[p])

    def update(self, accel) -> None:
        """Feed base accelerations (n, L) sampled every dt."""
        u = _accel(accel, self.n_inputs)
        if u.shape[0] == 0:
            return
        start = 0
        if self._prev is None:
            # at t = 0 the oscillators are at rest: relative acceleration -u(0)
            self._prev = u[0].copy()
            for (gi, cj, _), st in zip(self._parts, self._state):
                np.maximum(st[3][:, :cj.size], np.abs(self._prev[cj])[None, :], out=st[3][:, :cj.size])
            start = 1
        if start < u.shape[0]:
            # the kernel reads the block in place (time tiles of the active columns gathered inside): no copy
            U = np.ascontiguousarray(u[start:])
            prev = self._prev
            _threads.run([lambda t=t: self._run(t, U, prev) for t in range(len(self._ranges))])
            self._prev = U[-1].copy()
        self.n_samples += u.shape[0]


def _split_groups(sizes: list, widths: list, threads: int) -> list:
    """Cut the groups of sub-grids (``sizes[p]`` groups of ``widths[p]`` columns each) into at most ``threads``
    runs of about equal work; returns per thread a list of (sub-grid, first group, end group)."""
    total = sum(n * w for n, w in zip(sizes, widths))
    ranges: list = [[] for _ in range(threads)]
    done, t = 0, 0
    for p, (n, w) in enumerate(zip(sizes, widths)):
        g = 0
        while g < n:
            # groups of this sub-grid until thread t's share of the work is reached (at least one group)
            target = total * (t + 1) / threads
            take = n - g if t == threads - 1 else max(1, min(n - g, int(round((target - done) / w))))
            ranges[t].append((p, g, g + take))
            g += take
            done += take * w
            if t < threads - 1 and done >= target - 0.5 * w:
                t += 1
    return [r for r in ranges if r]


class SDOFPeakColumns:
    """Running peaks of ``R`` sets of base-driven oscillators, oscillator ``r C + c`` driven by input column c.

    The Eq. 25 peaks of the SC modes driven by all LV modes at once (tuning r, SC mode c driven by
    column c of ``Q̈_0ℓ a_sℓᵀ``): contiguous columns, no gather.  Same recursion and evaluation order
    as :class:`SDOFPeakGrid`.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    omega, zeta : (R * C,) array_like
        Circular frequency (rad/s, > 0) and damping ratio (0 <= ζ < 1) per oscillator.
    n_inputs : int
        C, the input columns (``omega.size`` must be a multiple of it).

    Attributes
    ----------
    disp, acc : (R * C,) ndarray
        max |z| and max |z̈| over the samples so far.
    """

    def __init__(self, dt: float, omega, zeta, n_inputs: int) -> None:
        self.dt = h = ck.positive_scalar(dt, "dt")
        w, z = _oscillators(omega, zeta)
        self.n_inputs = C = int(n_inputs)
        if C <= 0 or w.size % C:
            raise ValueError(f"omega: {w.size} oscillators are not a multiple of n_inputs = {C}")
        self.omega, self.zeta = w, z
        R = w.size // C
        coef = grid_coefficients(h, w, z)  # (R C, 8)
        self._coef = [np.ascontiguousarray(coef[r * C:(r + 1) * C].T) for r in range(R)]
        self.reset()

    def reset(self) -> None:
        """Back to rest, maxima cleared."""
        R, C = len(self._coef), self.n_inputs
        self._xr, self._xi = np.zeros((R, C)), np.zeros((R, C))
        self._dmax, self._amax = np.zeros((R, C)), np.zeros((R, C))
        self._prev = None
        self.n_samples = 0

    @property
    def disp(self) -> np.ndarray:
        """max |z| per oscillator, (R C,)."""
        return 2.0 * self._dmax.ravel()

    @property
    def acc(self) -> np.ndarray:
        """max |z̈| (relative acceleration) per oscillator, (R C,)."""
        return self._amax.ravel().copy()

    def update(self, accel) -> None:
        """Feed base accelerations (n, C) sampled every dt."""
        u = _accel(accel, self.n_inputs)
        if u.shape[0] == 0:
            return
        start = 0
        if self._prev is None:
            self._prev = np.tile(u[0], (len(self._coef), 1))
            np.maximum(self._amax, np.abs(self._prev), out=self._amax)
            start = 1
        if start < u.shape[0]:
            U = np.ascontiguousarray(u[start:])
            for r, coef in enumerate(self._coef):
                sdof_diag(coef, U, self._prev[r], self._xr[r], self._xi[r], self._dmax[r], self._amax[r])
        self.n_samples += u.shape[0]


def sdof_peaks(accel: np.ndarray, dt: float, omega: np.ndarray, zeta: np.ndarray, *,
               columns: np.ndarray | None = None) -> dict:
    """Peak relative displacement and relative acceleration of base-driven oscillators.

    Parameters
    ----------
    accel : (N, C_in) array_like
        Base accelerations ü (m/s² or modal units), sampled every ``dt`` s.
    dt : float
        Sample interval, s.
    omega, zeta : (C,) array_like
        Circular frequency (rad/s, > 0) and damping ratio (0 <= ζ < 1) of each
        oscillator.
    columns : (C,) int array, optional
        Input column driving each oscillator (default: oscillator c is driven by
        column c, requiring C == C_in).

    Returns
    -------
    dict
        ``disp`` (C,) max |z|, ``acc`` (C,) max |z̈| (relative acceleration),
        ``abs_acc`` (C,) max |z̈ + ü| (absolute acceleration), all over the samples,
        starting from rest.
    """
    u = ck.as_float_array(accel, "accel", ndim=2)
    tr = SDOFPeakTracker(dt, omega, zeta, columns=columns, n_inputs=u.shape[1])
    tr.update(u)
    return {"disp": tr.disp, "acc": tr.acc, "abs_acc": tr.abs_acc}
