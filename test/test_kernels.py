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


# ------------------------------------------------------------------ the contracted grid kernel
def _former():
    """The former grid kernel (strict left-to-right order), kept in bench/bench_kernel.py."""
    import os
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "bench"))
    from bench_kernel import former_grid_peaks

    return former_grid_peaks


@pytest.fixture(scope="module")
def cla_like_input():
    """LV-alone modal accelerations of the reduced CLA-size LV (6 rigid + 50 elastic modes), 4 s at 5 kHz."""
    import os
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "bench"))
    from synthetic import cla_force, cla_launch_vehicle

    from gmss_ros.dynamics.lv_alone import LVAloneIntegrator

    lv = cla_launch_vehicle(14, n_elastic=50)
    dt = 2e-4
    F_J = cla_force(20001, dt)
    _, Qdd = LVAloneIntegrator(lv, dt).step(lv.modal_force_from(F_J))
    return dt, Qdd


def test_grid_kernel_equals_the_former_kernel_within_1e_12(cla_like_input):
    """Maxima of the FMA-contracted kernel = the former strict-order kernel within 1e-12 relative, per oscillator.

    The CLA-size frequency band (5-370 Hz SC modes, +-5 % tunings, zeta 1 % and 0.1 %) at 5 kHz over 4 s
    (longer than the memory 1/(zeta w h) of all but the slowest, lightest-damped oscillators), driven by
    the LV-alone accelerations of the CLA-size generator; sub-grids from a mask, several threads.
    """
    from gmss_ros.dynamics.basedrive import SDOFPeakGrid

    dt, Qdd = cla_like_input
    rng = np.random.default_rng(23)
    f = np.geomspace(5.0, 370.0, 20)
    w = 2 * np.pi * np.concatenate([f, 1.05 * f, 0.95 * f])
    z = np.where(np.arange(w.size) % 7 == 0, 0.001, 0.01)
    active = rng.random((w.size, Qdd.shape[1])) < 0.9
    active[::3] = active[0]  # groups sharing a sub-grid
    grid = SDOFPeakGrid(dt, w, z, Qdd.shape[1], active=active, threads=2)
    for k in range(0, Qdd.shape[0], 1500):  # blocks of any size
        grid.update(Qdd[k:k + 1500])
    disp_f, acc_f = _former()(SDOFPeakGrid(dt, w, z, Qdd.shape[1], active=active), Qdd)
    live = active & (disp_f > 0)
    assert live.sum() > 0.8 * active.sum()
    assert np.all(grid.disp[~active] == 0) and np.all(disp_f[~live] == 0)
    np.testing.assert_allclose(grid.disp[live], disp_f[live], rtol=1e-12, atol=0)
    np.testing.assert_allclose(grid.acc[live], acc_f[live], rtol=1e-12, atol=0)


def _step_ramp_response(t, w, z, u0, r):
    """z(t), z̈(t) of z̈ + 2ζω ż + ω² z = -(u0 + r t) from rest (closed form)."""
    wd = w * np.sqrt(1 - z**2)
    B = -r / w**2
    A = -(u0 + 2 * z * w * B) / w**2
    C1 = -A
    C2 = (z * w * C1 - B) / wd
    e = np.exp(-z * w * t)
    c, s = np.cos(wd * t), np.sin(wd * t)
    zt = A + B * t + e * (C1 * c + C2 * s)
    zdot = B + e * ((-z * w * C1 + wd * C2) * c + (-z * w * C2 - wd * C1) * s)
    return zt, -(u0 + r * t) - 2 * z * w * zdot - w**2 * zt


def test_grid_peaks_equal_the_analytic_step_and_ramp_responses():
    """Base acceleration u0 + r t (linear between samples, so the first-order hold is exact): sampled peaks of
    |z| and |z̈| equal the closed-form response at the samples, every group and column, 1 and 3 threads."""
    from gmss_ros.dynamics.basedrive import SDOFPeakGrid

    dt, n = 2e-4, 12000
    t = np.arange(n) * dt
    w = 2 * np.pi * np.array([5.0, 17.0, 60.0, 240.0, 370.0])
    z = np.array([0.01, 0.001, 0.05, 0.01, 0.0])
    u0 = np.array([1.0, -2.0, 0.0, 0.5, 3.0, 0.0, -1.0, 0.25, 2.0])
    r = np.array([0.0, 0.0, 4.0, -1.5, 2.0, -3.0, 0.7, 0.0, 1.0])
    U = u0[None, :] + t[:, None] * r[None, :]
    for threads in (1, 3):
        grid = SDOFPeakGrid(dt, w, z, u0.size, threads=threads)
        grid.update(U[:777])
        grid.update(U[777:])
        for g in range(w.size):
            zt, zdd = _step_ramp_response(t[:, None], w[g], z[g], u0[None, :], r[None, :])
            np.testing.assert_allclose(grid.disp[g], np.abs(zt).max(axis=0), rtol=1e-9)
            np.testing.assert_allclose(grid.acc[g], np.abs(zdd).max(axis=0), rtol=1e-9)


def test_grid_results_do_not_depend_on_threads():
    """The groups of every sub-grid split over 1-4 threads (more threads than some sub-grids have groups)."""
    from gmss_ros.dynamics.basedrive import SDOFPeakGrid

    rng = np.random.default_rng(8)
    G, L = 11, 13
    u = rng.normal(size=(900, L)).cumsum(axis=0) * 0.01
    w = 2 * np.pi * rng.uniform(2, 300, G)
    z = rng.uniform(0.0, 0.05, G)
    active = rng.random((G, L)) < 0.6
    active[[2, 5, 9]] = active[0]
    active[4] = False
    grids = [SDOFPeakGrid(5e-4, w, z, L, active=active, threads=th) for th in (1, 2, 3, 4)]
    for k in range(0, 900, 300):
        for g in grids:
            g.update(u[k:k + 300])
    for g in grids[1:]:
        np.testing.assert_allclose(g.disp, grids[0].disp, rtol=1e-15, atol=0)
        np.testing.assert_allclose(g.acc, grids[0].acc, rtol=1e-15, atol=0)
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="threads: expected an integer >= 1"):
            SDOFPeakGrid(5e-4, w, z, L, threads=bad)


def test_sdof_columns_equals_the_general_tracker():
    """SDOFPeakColumns (oscillator r C + c driven by column c) = SDOFPeakTracker (checked against lsim above)."""
    from gmss_ros.dynamics.basedrive import SDOFPeakColumns, SDOFPeakTracker

    rng = np.random.default_rng(13)
    R, C = 3, 10
    u = rng.normal(size=(2000, C)).cumsum(axis=0) * 0.01
    w = 2 * np.pi * rng.uniform(2, 200, R * C)
    z = rng.uniform(0.0, 0.05, R * C)
    cols = SDOFPeakColumns(1e-3, w, z, C)
    ref = SDOFPeakTracker(1e-3, w, z, columns=np.tile(np.arange(C), R), n_inputs=C)
    for k in range(0, 2000, 333):
        cols.update(u[k:k + 333])
    ref.update(u)
    np.testing.assert_allclose(cols.disp, ref.disp, rtol=1e-11)
    np.testing.assert_allclose(cols.acc, ref.acc, rtol=1e-11)
    with pytest.raises(ValueError, match="not a multiple of n_inputs"):
        SDOFPeakColumns(1e-3, w[:-1], z[:-1], C)


def test_absmax_columns_is_the_running_column_peak():
    rng = np.random.default_rng(4)
    Y = rng.normal(size=(300, 7))
    out = np.zeros(7)
    kn.absmax_columns(Y[:100], out)
    kn.absmax_columns(Y[100:], out)
    np.testing.assert_array_equal(out, np.abs(Y).max(axis=0))  # a maximum of exact values: no round-off
    Y[150, 3] = np.nan
    kn.absmax_columns(Y, out)
    assert np.isnan(out[3]) and np.all(np.isfinite(np.delete(out, 3)))
    kn.absmax_columns(Y[:10], out)
    assert np.isnan(out[3])  # a NaN stays


# forking a process with threads is what this test is about (Python 3.12 warns of it at every os.fork())
@pytest.mark.filterwarnings("ignore:This process .*is multi-threaded, use of fork:DeprecationWarning")
def test_kernel_thread_pool_survives_fork_and_nesting():
    """A forked child starts its own pool (the parent's threads do not exist there); a pool thread that runs
    tasks itself does them in order instead of waiting on the pool."""
    import os

    from gmss_ros.dynamics import _threads

    seen = []
    _threads.run([lambda: seen.append(1), lambda: seen.append(2)])  # the parent's pool exists now
    assert sorted(seen) == [1, 2]
    pid = os.fork()
    if pid == 0:  # child: would hang on the parent's (threadless) pool
        try:
            out = []
            _threads.run([lambda: out.append(1), lambda: out.append(2)])  # the same pool size as the parent's
            os._exit(0 if sorted(out) == [1, 2] else 1)
        except BaseException:
            os._exit(2)
    import time

    t0 = time.monotonic()
    while time.monotonic() - t0 < 20:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.02)
    else:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
        pytest.fail("the forked child hung on the kernel thread pool")
    assert os.waitstatus_to_exitcode(status) == 0
    nested = []
    _threads.run([lambda: _threads.run([lambda: nested.append("a"), lambda: nested.append("b")]),
                  lambda: _threads.run([lambda: nested.append("c"), lambda: nested.append("d")])])
    assert sorted(nested) == ["a", "b", "c", "d"]
    err = []
    with pytest.raises(ZeroDivisionError):
        _threads.run([lambda: err.append(1), lambda: 1 / 0])


@pytest.mark.parametrize("sizes, widths, threads", [([9, 9, 9, 9], [16, 16, 24, 40], 2), ([897, 3], [512, 512], 2),
                                                    ([1] * 10, [8] * 10, 3), ([5], [8], 8), ([100, 1], [8, 800], 2)])
def test_group_split_covers_every_group_once_with_balanced_work(sizes, widths, threads):
    from gmss_ros.dynamics.basedrive import _split_groups

    runs = _split_groups(sizes, widths, threads)
    assert 1 <= len(runs) <= threads
    for p, n in enumerate(sizes):
        segs = sorted((a, b) for r in runs for q, a, b in r if q == p)
        assert segs[0][0] == 0 and segs[-1][1] == n and all(x[1] == y[0] for x, y in zip(segs, segs[1:]))
    work = [sum((b - a) * widths[p] for p, a, b in r) for r in runs]
    assert max(work) - min(work) <= max(widths) if len(runs) == threads else len(runs) == sum(sizes)
