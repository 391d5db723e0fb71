"""CLA-size numerics: the paths of the integrator and the base-drive grid against independent truth.

* the W-orthogonality inverse of the complex modes against the LU inverse (V V⁻¹ = I);
* stepping with the J physical forces (``step(force=F_J)``) against pyyeti ``SolveUnc`` on the same system
  (independent solver) and against the modal-force path, in mixed block sequences;
* long blocks that keep only their last chunk's modal states against short blocks;
* the time-tiled grid kernel fed in pieces against the plain recursion of a single oscillator;
* a reduced CLA-size case (the same generator, fewer modes) coupled and checked physically.
"""
import os
import sys

import numpy as np
import pytest

from gmss_ros.dynamics import couple
from gmss_ros.dynamics import _kernels as kn
from gmss_ros.dynamics import basedrive, recovery
from gmss_ros.dynamics.integrate import _symmetric_inverse

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "bench"))
from synthetic import cla_force, cla_launch_vehicle, cla_spacecraft, liftoff_force, modal_launch_vehicle, truss_spacecraft  # noqa: E402

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics


@pytest.fixture(scope="module")
def small():
    """75-DOF truss on a 63-mode LV, non-classical damping (c_ii and coupling), forced at 3 DOFs."""
    rng = np.random.default_rng(7)
    sc = truss_spacecraft(rng, n_interior_nodes=4, zeta=0.01, c_scale=2e-4)
    lv = modal_launch_vehicle(rng)
    dt = 1 / 2000
    F_J = liftoff_force(1500, dt, rng)
    return sc, lv, couple(lv, sc), dt, F_J


@pytest.fixture(scope="module")
def reduced_cla():
    """The CLA-size generator at reduced size: 40 SC modes, 60 outputs, 12 members, 6 + 50 LV modes."""
    sc = cla_spacecraft(14, n_modes=40, n_out=60, n_members=12)
    lv = cla_launch_vehicle(14, n_elastic=50)
    return sc, lv


def test_symmetric_inverse_equals_lu_inverse(small):
    sc, lv, system, dt, F_J = small
    sol = system.integrator(dt).solver
    assert not sol.classical and not sol.dense
    import scipy.linalg as sla

    mu, V = sla.eig(sol._Ay)
    R = sol.n_rigid
    w = np.concatenate([-sol.lam[R:], np.ones(sol.n)])
    Vinv = _symmetric_inverse(V, mu, w)
    assert Vinv is not None
    eye = np.eye(V.shape[0])
    assert np.abs(Vinv @ V - eye).max() < 1e-10
    lu = np.linalg.inv(V)
    assert np.abs(Vinv - lu).max() < 1e-9 * np.abs(lu).max()


def test_symmetric_inverse_refuses_a_wrong_weight(small):
    sc, lv, system, dt, F_J = small
    sol = system.integrator(dt).solver
    import scipy.linalg as sla

    mu, V = sla.eig(sol._Ay)
    w = np.ones(V.shape[0])  # not the symmetrising weight: the probe check must fail
    assert _symmetric_inverse(V, mu, w) is None


def test_physical_force_steps_match_pyyeti(small):
    import pyyeti.ode as ode

    sc, lv, system, dt, F_J = small
    F_l = lv.modal_force_from(F_J)
    su = ode.SolveUnc(system.mass, system.damping, system.stiffness, dt, pre_eig=True)
    ref = su.tsolve(system.input_matrix @ F_l.T)
    integ = system.integrator(dt)
    res = integ.step(force=F_J)
    for ours, theirs in ((res.coupled(0), ref.d.T), (res.coupled(1), ref.v.T), (res.coupled(2), ref.a.T)):
        assert np.abs(ours - theirs).max() <= 1e-9 * np.abs(theirs).max()
    np.testing.assert_allclose(res.modal_force, F_l, rtol=1e-13, atol=1e-9 * np.abs(F_l).max())


def test_mixed_block_sequence_equals_one_modal_transient(small):
    sc, lv, system, dt, F_J = small
    F_l = lv.modal_force_from(F_J)
    whole = system.transient(F_l, dt)
    want = [whole.sc_acceleration(0), whole.sc_displacement(0), whole.interface_force(0)]
    integ = system.integrator(dt)
    parts = []
    cuts = [0, 1, 300, 301, 900, 1500]
    for i, (a, b) in enumerate(zip(cuts[:-1], cuts[1:])):
        r = integ.step(force=F_J[a:b]) if i % 2 == 0 else integ.step(F_l[a:b])
        parts.append([r.sc_acceleration(0), r.sc_displacement(0), r.interface_force(0)])
    for q in range(3):
        got = np.vstack([p[q] for p in parts])
        assert np.abs(got - want[q]).max() <= 1e-10 * np.abs(want[q]).max()


def test_step_force_rejects_bad_input(small):
    sc, lv, system, dt, F_J = small
    integ = system.integrator(dt)
    with pytest.raises(ValueError, match="exactly one"):
        integ.step()
    with pytest.raises(ValueError, match="force: expected shape"):
        integ.step(force=np.zeros((5, 4)))
    bad = F_J[:5].copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="force: contains NaN"):
        integ.step(force=bad)


def test_long_blocks_recompute_states_exactly(small, monkeypatch):
    sc, lv, system, dt, F_J = small
    kept = system.integrator(dt).step(force=F_J)
    want = [kept.sc_acceleration(0), kept.sc_displacement(0), kept.coupled(1)]
    monkeypatch.setattr(recovery, "KEEP_BYTES", 0)
    monkeypatch.setattr(recovery, "CHUNK", 97)
    monkeypatch.setattr(recovery, "CHUNK_BYTES", 0)
    lazy = system.integrator(dt).step(force=F_J)
    assert sum(ch[0] is None for ch in lazy._chunks) > 5  # the path under test
    got = [lazy.sc_acceleration(0), lazy.sc_displacement(0), lazy.coupled(1)]
    for g, w in zip(got, want):
        assert np.abs(g - w).max() <= 1e-12 * np.abs(w).max()


def test_grid_in_pieces_matches_plain_recursion(monkeypatch):
    monkeypatch.setattr(basedrive, "GRID_TILE", 5)  # tiles of 5 samples: 4-sample passes and remainders
    rng = np.random.default_rng(3)
    dt = 1e-3
    w = 2 * np.pi * np.array([3.0, 40.0, 170.0])
    z = np.array([0.01, 0.02, 0.05])
    L, n = 6, 411
    u = rng.normal(size=(n, L)).cumsum(axis=0)
    grid = basedrive.SDOFPeakGrid(dt, w, z, L)
    grid.update(u[:5])
    grid.update(u[5:])
    for g in range(w.size):
        for j in range(L):
            tr = basedrive.SDOFPeakTracker(dt, w[g:g + 1], z[g:g + 1])
            tr.update(u[:, j:j + 1])
            assert grid.disp[g, j] == pytest.approx(tr.disp[0], rel=1e-12)
            assert grid.acc[g, j] == pytest.approx(tr.acc[0], rel=1e-12)


def test_grid_kernel_against_python_loop():
    rng = np.random.default_rng(5)
    G, C, n = 3, 11, 23  # n not a multiple of the 4-sample pass, several tiles
    coef = np.column_stack([rng.uniform(0.9, 0.99, G), rng.uniform(0, 0.1, G)] + [rng.normal(size=G) for _ in range(6)])
    U = rng.normal(size=(n + 1, C))
    cols = np.array([7, 0, 3, 10, 4, 9, 1, 2])  # a gathered, reordered sub-grid of 8 of the 11 input columns
    W = 16  # 8 padding columns
    st = [np.zeros((G, W)) for _ in range(4)]
    kn.sdof_grid_numba(coef, U[1:], U[0], cols, *st, np.zeros((11, W)))  # tiles of 10 samples
    for g in range(G):
        ar, ai, c0r, c0i, c1r, c1i, kr, ki = coef[g]
        for j, col in enumerate(cols):
            x = 0j
            dm = am = 0.0
            for k in range(n):
                x = complex(ar, ai) * x + complex(c0r, c0i) * U[k, col] + complex(c1r, c1i) * U[k + 1, col]
                dm = max(dm, abs(x.real))
                am = max(am, abs(kr * x.real + ki * x.imag - U[k + 1, col]))
            assert st[0][g, j] == pytest.approx(x.real, rel=1e-12, abs=1e-12)
            assert st[2][g, j] == pytest.approx(dm, rel=1e-12)
            assert st[3][g, j] == pytest.approx(am, rel=1e-12)
    assert not any(s[:, cols.size:].any() for s in st)  # the padding oscillators stay at rest


def test_reduced_cla_case_is_physical(reduced_cla):
    sc, lv = reduced_cla
    assert sc.n_interface == 24 and np.linalg.matrix_rank(sc.k_ii, tol=1e-9 * np.abs(sc.k_ii).max()) == 18
    # the rigid-body motion of the interface ring does not strain the spacecraft
    phi_R = sc.interface_rigid_modes()
    assert np.abs(sc.k_ii @ phi_R).max() <= 1e-9 * np.abs(sc.k_ii).max()
    # CB mass matrix positive definite (residual mass >= 0)
    M = np.block([[sc.m_ii, sc.m_is], [sc.m_is.T, np.eye(sc.n_modes)]])
    assert np.linalg.eigvalsh(M).min() > 0
    system = couple(lv, sc)
    f = system.frequencies_hz()
    assert np.all(f[:6] < 1e-3) and f[6] > 0.1


def test_reduced_cla_transient_matches_pyyeti(reduced_cla):
    import pyyeti.ode as ode

    sc, lv = reduced_cla
    dt = 1 / 2000
    F_J = cla_force(800, dt)
    system = couple(lv, sc)
    res = system.integrator(dt).step(force=F_J)
    acc = res.sc_acceleration(0)
    su = ode.SolveUnc(system.mass, system.damping, system.stiffness, dt, pre_eig=True)
    ref = su.tsolve(system.input_matrix @ lv.modal_force_from(F_J).T)
    acc_ref = ref.a.T @ res._map_physical(0).T
    assert np.abs(acc - acc_ref).max() <= 1e-9 * np.abs(acc_ref).max()


def test_modal_force_in_the_forcing_row_space_takes_the_rank_j_path(small):
    import pyyeti.ode as ode

    sc, lv, system, dt, F_J = small
    F_l = lv.modal_force_from(F_J)
    rng = np.random.default_rng(11)
    other = F_l + 1e-3 * np.abs(F_l).max() * rng.normal(size=F_l.shape)  # not of the form F_J Φ_Jℓ
    su = ode.SolveUnc(system.mass, system.damping, system.stiffness, dt, pre_eig=True)
    for u, rank_j in ((F_l, True), (other, False)):
        res = system.integrator(dt).step(u)
        assert (res._phi is not None) == rank_j
        assert res.modal_force is u or np.array_equal(res.modal_force, u)
        ref = su.tsolve(system.input_matrix @ u.T)
        acc_ref = ref.a.T @ res._map_physical(0).T
        acc = res.sc_acceleration(0)
        assert np.abs(acc - acc_ref).max() <= 1e-9 * np.abs(acc_ref).max()


def test_stream_returns_to_the_rank_j_path_after_a_full_rank_block(small):
    sc, lv, system, dt, F_J = small
    F_l = lv.modal_force_from(F_J)
    rng = np.random.default_rng(12)
    noisy = F_l[300:600] + 1e-3 * np.abs(F_l).max() * rng.normal(size=(300, F_l.shape[1]))
    u = np.vstack([F_l[:300], noisy, F_l[600:]])
    whole = system.transient(u, dt).sc_acceleration(0)
    integ = system.integrator(dt)
    parts, paths = [], []
    for a, b in ((0, 300), (300, 600), (600, 900), (900, 1500)):
        r = integ.step(u[a:b])
        parts.append(r.sc_acceleration(0))
        paths.append(r._phi is not None)
    # block 3 follows a sample that is not F_J Φ_Jℓ (the end of the noisy block): modal; block 4 follows a clean
    # sample: back to the J channels
    assert paths == [True, False, False, True]
    got = np.vstack(parts)
    assert np.abs(got - whole).max() <= 1e-10 * np.abs(whole).max()


# ------------------------------------------------------------------ threads and long blocks
def test_recovery_on_threads_equals_one_thread(small, monkeypatch):
    """Outputs recovered on 1-3 threads, with the chunks' states kept and re-integrated: the same values."""
    sc, lv, system, dt, F_J = small
    monkeypatch.setattr(recovery, "CHUNK", 97)
    monkeypatch.setattr(recovery, "CHUNK_BYTES", 0)
    for keep in (64 * 2**20, 0):
        monkeypatch.setattr(recovery, "KEEP_BYTES", keep)
        outs = []
        for threads in (1, 2, 3):
            res = system.integrator(dt, threads=threads).step(force=F_J)
            assert len(res._chunks) > 5 and res.threads == threads
            outs.append([res.sc_acceleration(0), res.interface_force(0), res.coupled(0)])
        for other in outs[1:]:
            for g, w in zip(other, outs[0]):
                assert np.abs(g - w).max() <= 1e-14 * np.abs(w).max()
    with pytest.raises(ValueError, match="threads: expected an integer >= 1"):
        system.integrator(dt, threads=0)


def test_monitor_long_blocks_and_threads_equal_short_blocks(reduced_cla):
    """update_force on one long block (fed in STATS_CHUNK pieces) on 2 threads = 100-sample blocks on 1 thread;
    a bad long block is refused whole, naming its sample, and nothing of it is fed."""
    import warnings

    from gmss_ros.dynamics import GMSSMonitor
    from gmss_ros.dynamics.bounds import STATS_CHUNK

    sc, lv = reduced_cla
    dt = 1 / 2000
    F_l = lv.modal_force_from(cla_force(3 * STATS_CHUNK + 17, dt))
    ref = GMSSMonitor(sc, lv, dt)
    for k in range(0, F_l.shape[0], 100):
        ref.update_force(F_l[k:k + 100])
    mon = GMSSMonitor(sc, lv, dt, threads=2)
    bad = F_l.copy()
    bad[2 * STATS_CHUNK + 5, 3] = np.inf
    with pytest.raises(ValueError, match=f"modal_force: contains NaN or Inf \\(first at sample {2 * STATS_CHUNK + 5}, mode 3\\)"):
        mon.update_force(bad)
    assert mon.n_force_samples == 0
    mon.update_force(F_l)
    assert mon.n_force_samples == ref.n_force_samples == F_l.shape[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b, b_ref = mon.bounds(), ref.bounds()
    for name in ("A_eq31", "A_eq32", "F_eq33", "F_eq34", "F_I_eq33", "Q_s", "Qdd_s", "v_0l"):
        got, want = getattr(b, name), getattr(b_ref, name)
        assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max(), name


def test_cached_pair_bounds_equal_the_direct_computation(reduced_cla):
    """The closed-form pair bounds kept for a unit v_0l and scaled = the pair functions called with v_0l."""
    import warnings

    from gmss_ros.dynamics import GMSSMonitor
    from gmss_ros.dynamics import bounds as bd
    from gmss_ros.dynamics import gmss_pair as gp

    sc, lv = reduced_cla
    dt = 1 / 2000
    mon = GMSSMonitor(sc, lv, dt)
    mon.update_force(lv.modal_force_from(cla_force(3000, dt)))
    el = ~lv.rigid
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v0 = mon.bounds().v_0l
    for method in ("eq22", "eq23"):
        for tau in mon.stats.tunings:
            ws = sc.omega_s * (1 + tau)
            for _ in range(2):  # computed, then from the cache
                got = bd._elastic_pair_bounds(mon.stats, ws, v0, method)
            pp = gp.pair_parameters(sc.m_ii_res, sc.m_is, sc.k_ii, sc.c_ii, ws, sc.zeta_s,
                                    lv.modal_mass[np.ix_(el, el)], lv.omega[el], lv.zeta[el], lv.phi_interface[:, el])
            want = bd.PAIR_BOUNDS[method](pp, pp._replace(mu_sl=np.zeros_like(pp.mu_sl)), pp.M_sl * v0[el][None, :])
            for g, w in zip(got, want):
                np.testing.assert_allclose(g, w, rtol=1e-14, atol=1e-300)
