"""Spacecraft interface-mode model (Eq. 1-7) against the physical finite-element truth in fe_models.

Mode-shape signs are arbitrary: only invariants are compared (frequencies, effective masses, m_ii, k_ii,
rigid-body properties computed from the nodal masses, physical identities such as K phi_as = M phi_as w^2).
"""
import numpy as np
import pytest

import fe_models as fm
from gmss_ros.dynamics import Spacecraft, rigid_body_modes

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics


def _sc(model, **kw):
    return Spacecraft.from_physical(model.M, model.K, model.info["interface"], **kw)


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max()


@pytest.fixture(scope="module")
def lv():
    return fm.lv_truss()


@pytest.fixture(scope="module")
def sc_model(lv):
    return fm.sc_truss(lv)


# ---------------------------------------------------------------------------------------------------------------
# rigid-body modes
# ---------------------------------------------------------------------------------------------------------------
def test_rigid_body_modes_match_pyyeti_rbgeom():
    from pyyeti.nastran import n2p

    rng = np.random.default_rng(20)
    grids = rng.uniform(-5, 5, (7, 3))
    ref = np.array([1.5, -2.0, 0.7])
    nodes = rng.integers(0, 7, 25)
    comps = rng.integers(0, 6, 25)
    got = rigid_body_modes(grids[nodes], comps, ref=ref)
    want = n2p.rbgeom(grids, ref)[6 * nodes + comps]
    assert got.shape == (25, 6)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # default reference point is the origin
    np.testing.assert_allclose(rigid_body_modes(grids[nodes], comps), n2p.rbgeom(grids)[6 * nodes + comps],
                               rtol=0, atol=1e-12)


def test_rigid_body_modes_are_the_null_space_of_the_free_free_lv(lv):
    ref = (0.4, 0.1, 12.0)
    R = rigid_body_modes(lv.dof_coords(), lv.dof_comp, ref=ref)
    assert np.abs(lv.K @ R).max() <= 1e-12 * np.abs(lv.K).max()
    M_RR = R.T @ lv.M @ R
    want = fm.rigid_mass_analytic(lv.coords, lv.info["node_mass"], ref=ref)
    np.testing.assert_allclose(M_RR, want, rtol=1e-12, atol=1e-9 * np.abs(want).max())


# ---------------------------------------------------------------------------------------------------------------
# indeterminate interface (9 DOFs on 3 nodes)
# ---------------------------------------------------------------------------------------------------------------
def test_interface_and_fixed_interface_modes_are_physical(sc_model):
    M, K, itf = sc_model.M, sc_model.K, sc_model.info["interface"]
    interior = sc_model.info["interior"]
    sc = _sc(sc_model)
    n, I = M.shape[0], itf.size
    assert sc.n_interface == I == 9
    assert sc.n_modes == interior.size == 12
    assert sc.phi_ai.shape == (n, I) and sc.phi_as.shape == (n, sc.n_modes)
    # interface modes: unit motion at one interface DOF, the others held, interior in static equilibrium
    np.testing.assert_allclose(sc.phi_ai[itf], np.eye(I), rtol=0, atol=1e-12)
    resid = (K @ sc.phi_ai)[interior]
    assert np.abs(resid).max() <= 1e-9 * np.abs(K).max()
    # fixed-interface modes: zero at the interface, mass-normalised, satisfy the clamped eigenproblem
    assert np.abs(sc.phi_as[itf]).max() == 0.0 or np.abs(sc.phi_as[itf]).max() < 1e-14
    np.testing.assert_allclose(sc.phi_as.T @ M @ sc.phi_as, np.eye(sc.n_modes), rtol=0, atol=1e-10)
    lhs = (K @ sc.phi_as)[interior]
    rhs = (M @ sc.phi_as)[interior] * sc.omega_s**2
    assert np.abs(lhs - rhs).max() <= 1e-9 * np.abs(lhs).max()
    # clamped physical model frequencies (interface DOFs deleted from the assembled matrices)
    clamped = np.sqrt(np.linalg.eigvals(np.linalg.solve(M[np.ix_(interior, interior)],
                                                        K[np.ix_(interior, interior)])).real)
    np.testing.assert_allclose(sc.omega_s, np.sort(clamped), rtol=1e-10)
    assert np.all(np.diff(sc.omega_s) > 0)
    np.testing.assert_allclose(sc.zeta_s, 0.01)


def test_k_ii_is_guyan_stiffness_with_rank_I_minus_6(sc_model):
    sc = _sc(sc_model)
    itf = sc_model.info["interface"]
    k = sc.k_ii
    np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-12 * np.abs(k).max())
    # static condensation of the physical stiffness onto the interface (Schur complement)
    guyan = fm.guyan_stiffness(sc_model.K, itf)
    assert _rel(k, guyan) < 1e-9
    s = np.linalg.svd(k, compute_uv=False)
    assert np.sum(s > 1e-8 * s[0]) == itf.size - 6 == 3
    # rigid motion of the 3 interface nodes stores no strain energy
    R = fm.rigid_body_transform(sc_model.dof_coords()[itf], sc_model.dof_comp[itf], (1.0, 2.0, 3.0))
    assert np.abs(k @ R).max() <= 1e-9 * np.abs(k).max() * np.abs(R).max()
    # interface modes driven rigidly reproduce the rigid motion of the whole spacecraft
    R_all = fm.rigid_body_transform(sc_model.dof_coords(), sc_model.dof_comp, (1.0, 2.0, 3.0))
    np.testing.assert_allclose(sc.phi_ai @ R, R_all, rtol=0, atol=1e-9 * np.abs(R_all).max())


@pytest.mark.parametrize("interface_mass", [0.0, 450.0])
def test_m_ii_rigid_mass_equals_physical_mass_cg_inertia(lv, interface_mass):
    from pyyeti import cb

    model = fm.sc_truss(lv, interface_mass=interface_mass)
    sc = _sc(model)
    itf = model.info["interface"]
    A = np.array([0.2, -0.4, 37.0])
    phi_iA = rigid_body_modes(model.dof_coords()[itf], model.dof_comp[itf], ref=A)
    m6 = sc.rigid_mass(phi_iA)
    want = fm.rigid_mass_analytic(model.coords, model.info["node_mass"], ref=A)
    np.testing.assert_allclose(m6, want, rtol=0, atol=1e-9 * np.abs(want).max())
    np.testing.assert_allclose(sc.rigid_mass(phi_iA, sc.m_ii), m6, rtol=1e-14)
    # mass and CG via pyyeti's decomposition of the 6x6 rigid mass
    mcg, dxyz = cb.cgmass(m6)
    total = model.info["node_mass"].sum()
    cg = (model.coords * model.info["node_mass"][:, None]).sum(0) / total
    np.testing.assert_allclose(np.diag(mcg)[:3], total, rtol=1e-10)
    np.testing.assert_allclose(dxyz, cg - A, rtol=0, atol=1e-9)
    # m_ii itself is the interface-mode (Guyan) mass: symmetric positive semi-definite of rank >= 6
    np.testing.assert_allclose(sc.m_ii, sc.m_ii.T, rtol=0, atol=1e-12 * np.abs(sc.m_ii).max())
    assert np.linalg.eigvalsh(sc.m_ii).min() > -1e-10 * np.abs(sc.m_ii).max()


def test_eq5_effective_masses_sum_to_m_ii_for_massless_interface(sc_model):
    sc = _sc(sc_model)
    eff = sc.effective_mass()
    assert eff.shape == (sc.n_modes, 9, 9)
    for s in range(sc.n_modes):  # each m_ii^s is a symmetric rank-one PSD matrix m_is m_si
        w = np.linalg.eigvalsh(eff[s])
        assert w.min() > -1e-9 * w.max() and np.sum(w > 1e-9 * w.max()) == 1
    total = eff.sum(axis=0)
    assert _rel(total, sc.m_ii) < 1e-10
    assert np.abs(sc.m_ii_res).max() < 1e-9 * np.abs(sc.m_ii).max()
    # the rigid (6x6) mass of the effective masses: 100 % of the translational mass of the spacecraft
    itf = sc_model.info["interface"]
    phi_iA = rigid_body_modes(sc_model.dof_coords()[itf], sc_model.dof_comp[itf])
    m6 = sc.rigid_mass(phi_iA, total)
    np.testing.assert_allclose(np.diag(m6)[:3], sc_model.info["node_mass"].sum(), rtol=1e-10)


def test_residual_mass_of_truncated_and_massive_interface(lv):
    model = fm.sc_truss(lv, interface_mass=450.0)
    itf = model.info["interface"]
    full = _sc(model)
    # with every mode kept the residual is exactly the mass lumped at the interface DOFs (diagonal 450 kg)
    np.testing.assert_allclose(full.m_ii_res, model.M[np.ix_(itf, itf)], rtol=0, atol=1e-9 * np.abs(full.m_ii).max())
    trunc = _sc(model, n_modes=5)
    assert trunc.n_modes == 5 and trunc.phi_as.shape == (model.n_dof, 5) and trunc.m_is.shape == (9, 5)
    np.testing.assert_allclose(trunc.omega_s, full.omega_s[:5], rtol=1e-12)
    # m_ii is the full interface-mode mass regardless of truncation; the residual takes what the dropped modes had
    assert _rel(trunc.m_ii, full.m_ii) < 1e-12
    dropped = full.effective_mass()[5:].sum(0)
    assert _rel(trunc.m_ii_res, full.m_ii_res + dropped) < 1e-9
    assert np.linalg.eigvalsh(trunc.m_ii_res).min() > -1e-9 * np.abs(trunc.m_ii).max()
    # translational residual mass of the truncated model grows as modes are dropped, never exceeds total mass
    phi_iA = rigid_body_modes(model.dof_coords()[itf], model.dof_comp[itf])
    r5 = np.diag(trunc.rigid_mass(phi_iA, trunc.m_ii_res))[:3]
    r_all = np.diag(full.rigid_mass(phi_iA, full.m_ii_res))[:3]
    assert np.all(r5 > r_all) and np.all(r5 < model.info["node_mass"].sum())


def test_damping_inputs(sc_model):
    rng = np.random.default_rng(4)
    A = rng.standard_normal((9, 9))
    c = A @ A.T
    sc = _sc(sc_model, zeta=0.03, c_ii=c)
    np.testing.assert_allclose(sc.c_ii, c, rtol=1e-14)
    np.testing.assert_allclose(sc.zeta_s, 0.03)
    z = np.linspace(0.01, 0.05, 12)
    sc2 = _sc(sc_model, zeta=z)
    np.testing.assert_allclose(sc2.zeta_s, z)
    np.testing.assert_allclose(_sc(sc_model).c_ii, 0.0)


# ---------------------------------------------------------------------------------------------------------------
# determinate interface (one node, 6 DOFs)
# ---------------------------------------------------------------------------------------------------------------
def test_determinate_interface_k_ii_zero_and_m_ii_rigid_mass_about_interface_node():
    from pyyeti import cb

    lvs = fm.lv_stick()
    model = fm.sc_stick(lvs)
    sc = _sc(model)
    assert sc.n_interface == 6
    assert np.abs(sc.k_ii).max() <= 1e-9 * np.abs(model.K).max()
    node0 = model.coords[0]
    want = fm.rigid_mass_analytic(model.coords, model.info["node_mass"], model.info["node_inertia"], ref=node0)
    np.testing.assert_allclose(sc.m_ii, want, rtol=0, atol=1e-9 * np.abs(want).max())
    # classical Craig-Bampton: all fixed-base modes give 100 % effective mass, m_ii_res = 0
    assert _rel(sc.effective_mass().sum(0), want) < 1e-10
    mcg, dxyz = cb.cgmass(sc.m_ii)
    total = model.info["node_mass"].sum()
    cg = (model.coords * model.info["node_mass"][:, None]).sum(0) / total
    np.testing.assert_allclose(dxyz, cg - node0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.diag(mcg)[:3], total, rtol=1e-10)
    rep = sc.check()
    assert rep.k_ii_rank == 0 and rep.n_rigid_free_free == 6 and rep.ok, str(rep)


def test_check_report_runs_and_reports_physical_total_mass(sc_model):
    itf = sc_model.info["interface"]
    ref = np.array([0.5, 0.2, 35.0])
    sc = Spacecraft.from_physical(sc_model.M, sc_model.K, itf, interface_coords=sc_model.dof_coords()[itf],
                                  interface_components=sc_model.dof_comp[itf])
    rep = sc.check(ref=ref)
    text = str(rep)
    assert isinstance(text, str) and len(text) > 50
    assert "mass" in text.lower() and "rank" in text.lower()
    masses = sc_model.info["node_mass"]
    total = masses.sum()  # 30 000 kg
    assert float(rep.total_mass) == pytest.approx(total, rel=1e-9)
    cg = (sc_model.coords * masses[:, None]).sum(0) / total
    np.testing.assert_allclose(rep.cg, cg - ref, rtol=0, atol=1e-9)
    r = sc_model.coords - cg
    I_cg = sum(m * (x @ x * np.eye(3) - np.outer(x, x)) for m, x in zip(masses, r))
    np.testing.assert_allclose(rep.inertia_cg, I_cg, rtol=0, atol=1e-9 * np.abs(I_cg).max())
    assert rep.k_ii_rank == 3 and rep.n_rigid_free_free == 6
    # all modes kept, massless interface: the effective masses carry 100 % of each translation
    np.testing.assert_allclose(np.asarray(rep.effective_mass_fraction).sum(0)[:3], 1.0, rtol=1e-9)
    # without interface geometry the report still runs
    assert len(str(_sc(sc_model).check())) > 0


# ---------------------------------------------------------------------------------------------------------------
# from_craig_bampton
# ---------------------------------------------------------------------------------------------------------------
def test_from_craig_bampton_with_externally_reduced_matrices(sc_model):
    """Build the CB matrices outside the library (fe_models' own reduction) and feed them in."""
    M, K, itf = sc_model.M, sc_model.K, sc_model.info["interface"]
    phi_ai, phi_as, w = fm.fixed_interface_basis(M, K, itf)
    m_ii = phi_ai.T @ M @ phi_ai
    m_is = phi_ai.T @ M @ phi_as
    k_ii = phi_ai.T @ K @ phi_ai
    sc = Spacecraft.from_craig_bampton(m_ii, m_is, k_ii, w, np.full(w.size, 0.02), phi_ai=phi_ai, phi_as=phi_as)
    assert sc.n_interface == 9 and sc.n_modes == 12
    np.testing.assert_allclose(sc.omega_s, w, rtol=1e-14)
    ref = _sc(sc_model)
    assert _rel(sc.m_ii, ref.m_ii) < 1e-10 and _rel(sc.k_ii, ref.k_ii) < 1e-9
    assert _rel(sc.effective_mass().sum(0), ref.m_ii) < 1e-10
    # the CB model's free-free frequencies = the physical SC's free-free frequencies (needs the massive interface
    # variant so the physical mass is non-singular)
    heavy = fm.sc_truss(fm.lv_truss(), interface_mass=450.0)
    pa, ps, w2 = fm.fixed_interface_basis(heavy.M, heavy.K, heavy.info["interface"])
    sc2 = Spacecraft.from_craig_bampton(pa.T @ heavy.M @ pa, pa.T @ heavy.M @ ps, pa.T @ heavy.K @ pa, w2,
                                        np.zeros(w2.size))
    Mcb = np.block([[sc2.m_ii, sc2.m_is], [sc2.m_is.T, np.eye(12)]])
    Kcb = np.block([[sc2.k_ii, np.zeros((9, 12))], [np.zeros((12, 9)), np.diag(sc2.omega_s**2)]])
    got = np.sort(np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(Mcb, Kcb)).real)))[6:]
    want = fm.elastic_hz(heavy.M, heavy.K) * 2 * np.pi
    np.testing.assert_allclose(got, want, rtol=1e-8)
    assert np.allclose(sc2.m_ii_res, sc2.m_ii - sc2.m_is @ sc2.m_is.T, rtol=0, atol=1e-9 * np.abs(sc2.m_ii).max())


# ---------------------------------------------------------------------------------------------------------------
# bad input: ValueError naming the argument
# ---------------------------------------------------------------------------------------------------------------
def test_bad_mass_matrices(sc_model):
    M, K, itf = sc_model.M.copy(), sc_model.K, sc_model.info["interface"]
    Mn = M.copy()
    d = sc_model.info["interior"][:2]
    Mn[d[0], d[1]] = 0.3 * M[d[0], d[0]]  # non-symmetric
    with pytest.raises(ValueError, match="mass"):
        Spacecraft.from_physical(Mn, K, itf)
    Mi = M.copy()
    Mi[d[0], d[0]] = -5.0e3  # indefinite
    with pytest.raises(ValueError, match="mass"):
        Spacecraft.from_physical(Mi, K, itf)
    Mnan = M.copy()
    Mnan[d[1], d[1]] = np.nan
    with pytest.raises(ValueError, match="mass"):
        Spacecraft.from_physical(Mnan, K, itf)


def test_bad_stiffness_matrices(lv, sc_model):
    M, K, itf = sc_model.M, sc_model.K.copy(), sc_model.info["interface"]
    Kinf = K.copy()
    Kinf[itf[0], itf[0]] = np.inf
    with pytest.raises(ValueError, match="stiffness"):
        Spacecraft.from_physical(M, Kinf, itf)
    Kns = K.copy()
    Kns[itf[0], itf[3]] += 0.1 * K[itf[0], itf[0]]
    with pytest.raises(ValueError, match="stiffness"):
        Spacecraft.from_physical(M, Kns, itf)
    # spacecraft not restrained by its interface: an interior mass node with no bars at all
    n = M.shape[0]
    M2 = np.zeros((n + 3, n + 3))
    M2[:n, :n] = M
    M2[n:, n:] = 500.0 * np.eye(3)
    K2 = np.zeros((n + 3, n + 3))
    K2[:n, :n] = K
    with pytest.raises(ValueError, match="stiffness"):
        Spacecraft.from_physical(M2, K2, itf)
    # ... or a mechanism: interface reduced to a single node's translations (the truss can pivot about it);
    # the other two former interface nodes carry mass so that only the stiffness is deficient
    heavy = fm.sc_truss(lv, interface_mass=450.0)
    with pytest.raises(ValueError, match="stiffness"):
        Spacecraft.from_physical(heavy.M, heavy.K, heavy.info["interface"][3:6])


def test_bad_interface_indices(sc_model):
    M, K, itf = sc_model.M, sc_model.K, sc_model.info["interface"]
    for bad in (np.r_[itf[:-1], M.shape[0]], np.r_[itf[:-1], -22], np.r_[itf[:-1], itf[0]]):
        with pytest.raises(ValueError, match="interface"):
            Spacecraft.from_physical(M, K, bad)


def test_bad_craig_bampton_inputs(sc_model):
    sc = _sc(sc_model)
    args = dict(m_ii=sc.m_ii, m_is=sc.m_is, k_ii=sc.k_ii, omega_s=sc.omega_s, zeta_s=sc.zeta_s)
    for name in args:
        bad = dict(args)
        arr = np.array(bad[name], dtype=float, copy=True)
        arr.flat[1] = np.nan if name != "k_ii" else np.inf
        bad[name] = arr
        with pytest.raises(ValueError, match=name):
            Spacecraft.from_craig_bampton(**bad)
    bad = dict(args)
    bad["m_is"] = sc.m_is[:5]  # rows must match m_ii
    with pytest.raises(ValueError, match="m_is"):
        Spacecraft.from_craig_bampton(**bad)
