"""The numba kernels (integrator, base-drive peaks, running peak of a product) against plain recursions and scipy."""
import numpy as np
import pytest

from gmss_ros.dynamics import _kernels as kn

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics


def _naive(a, c0, c1, Wr, xi0):
    m = a.size
    w = Wr[:, :m] + 1j * Wr[:, m:]
    x = xi0.copy()
    out = []
    total = np.zeros(m, complex)
    for k in range(w.shape[0] - 1):
        total += x
        x = a * x + c0 * w[k] + c1 * w[k + 1]
        out.append(x.copy())
    return np.array(out), total


@pytest.mark.parametrize("c", [1, 2, 37, 700])
def test_scan_store_matches_plain_recursion(c):
    rng = np.random.default_rng(c)
    m = 9
    a = np.exp((-0.05 + 1j) * rng.uniform(0.01, 0.5, m))
    a[0] = 1.0  # an undamped zero eigenvalue (rigid velocity)
    c0 = rng.normal(size=m) + 1j * rng.normal(size=m)
    c1 = rng.normal(size=m) + 1j * rng.normal(size=m)
    Wr = rng.normal(size=(c + 1, 2 * m))
    xi0 = rng.normal(size=m) + 1j * rng.normal(size=m)
    X = np.empty((c, 2 * m))
    total = kn.scan_store(a, c0, c1, Wr, xi0, X)
    want, want_total = _naive(a, c0, c1, Wr, xi0)
    np.testing.assert_allclose(X[:, :m] + 1j * X[:, m:], want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(total, want_total, rtol=1e-12, atol=1e-12)


def test_sdof_tracker_equals_scipy_lsim():
    """Tracker peaks = scipy.signal.lsim (exact for input linear between samples), any blocking."""
    from scipy import signal

    from gmss_ros.dynamics.basedrive import SDOFPeakTracker

    rng = np.random.default_rng(3)
    dt = 1e-3
    u = rng.normal(size=(3000, 4)).cumsum(axis=0) * 0.01
    w = 2 * np.pi * rng.uniform(2, 60, 10)
    z = rng.uniform(0.005, 0.05, 10)
    cols = rng.integers(0, 4, 10)
    tr = SDOFPeakTracker(dt, w, z, columns=cols, n_inputs=4)
    k = 0
    while k < u.shape[0]:
        m = int(rng.integers(1, 400))
        tr.update(u[k:k + m])
        k += m
    t = np.arange(u.shape[0]) * dt
    for j in range(w.size):  # z'' + 2 zeta w z' + w^2 z = -u, from rest
        sys = signal.StateSpace([[0.0, 1.0], [-w[j] ** 2, -2 * z[j] * w[j]]], [[0.0], [-1.0]], np.eye(2), np.zeros((2, 1)))
        _, y, _ = signal.lsim(sys, u[:, cols[j]], t, interp=True)
        zdd = -u[:, cols[j]] - 2 * z[j] * w[j] * y[:, 1] - w[j] ** 2 * y[:, 0]
        np.testing.assert_allclose(tr.disp[j], np.abs(y[:, 0]).max(), rtol=1e-9)
        np.testing.assert_allclose(tr.acc[j], np.abs(zdd).max(), rtol=1e-9)
        np.testing.assert_allclose(tr.abs_acc[j], np.abs(zdd + u[:, cols[j]]).max(), rtol=1e-9)


def test_sdof_grid_equals_general_tracker():
    """Grid (every frequency by every input) = the general tracker on the flattened grid, any blocking."""
    from gmss_ros.dynamics.basedrive import SDOFPeakGrid, SDOFPeakTracker

    rng = np.random.default_rng(11)
    G, L = 7, 5
    u = rng.normal(size=(2500, L)).cumsum(axis=0) * 0.01
    w = 2 * np.pi * rng.uniform(2, 80, G)
    z = rng.uniform(0.0, 0.05, G)
    grid = SDOFPeakGrid(1e-3, w, z, L)
    ref = SDOFPeakTracker(1e-3, np.repeat(w, L), np.repeat(z, L), columns=np.tile(np.arange(L), G), n_inputs=L)
    k = 0
    while k < u.shape[0]:
        m = int(rng.integers(1, 300))
        grid.update(u[k:k + m])
        k += m
    ref.update(u)
    np.testing.assert_allclose(grid.disp, ref.disp.reshape(G, L), rtol=1e-11)
    np.testing.assert_allclose(grid.acc, ref.acc.reshape(G, L), rtol=1e-11)
    assert grid.n_samples == u.shape[0]
    grid.reset()
    assert not grid.disp.any() and not grid.acc.any()
    with pytest.raises(ValueError, match="accel: expected 5 columns"):
        grid.update(np.zeros((3, 4)))


def test_sdof_grid_active_mask():
    """Only active oscillators are integrated (same values as the full grid), the others report 0."""
    from gmss_ros.dynamics.basedrive import SDOFPeakGrid

    rng = np.random.default_rng(12)
    G, L = 9, 6
    u = rng.normal(size=(1500, L)).cumsum(axis=0) * 0.01
    w = 2 * np.pi * rng.uniform(2, 80, G)
    z = rng.uniform(0.0, 0.05, G)
    active = rng.random((G, L)) < 0.5
    active[3] = active[1]  # two groups sharing a sub-grid
    active[5] = False  # a group with nothing to integrate
    full = SDOFPeakGrid(1e-3, w, z, L)
    part = SDOFPeakGrid(1e-3, w, z, L, active=active)
    for k in range(0, u.shape[0], 250):
        full.update(u[k:k + 250])
        part.update(u[k:k + 250])
    np.testing.assert_allclose(part.disp[active], full.disp[active], rtol=1e-11)
    np.testing.assert_allclose(part.acc[active], full.acc[active], rtol=1e-11)
    assert not part.disp[~active].any() and not part.acc[~active].any()
    with pytest.raises(ValueError, match=r"active: expected shape \(9, 6\)"):
        SDOFPeakGrid(1e-3, w, z, L, active=active[:, :5])


def test_absmax_product_is_running_peak_of_the_product():
    """absmax_product = max over samples of |Y[k] @ RT|, accumulated over calls, by a plain loop."""
    rng = np.random.default_rng(21)
    Y = rng.normal(size=(700, 9))
    RT = rng.normal(size=(9, 13))
    out = np.zeros(13)
    for k in range(0, 700, 233):
        kn.absmax_product(Y[k:k + 233], RT, out)
    ref = np.zeros(13)
    for row in Y:
        ref = np.maximum(ref, np.abs([sum(row[i] * RT[i, p] for i in range(9)) for p in range(13)]))
    np.testing.assert_allclose(out, ref, rtol=1e-13)
    kn.absmax_product(np.zeros((0, 9)), RT, out)  # nothing to add
    np.testing.assert_allclose(out, ref, rtol=1e-13)
