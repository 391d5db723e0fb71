"""Transient response of the coupled modal system (Eq. 10-12, 28, 30, 33) against an independent PHYSICAL solution.

Truth: fe_models.solve_physical steps the directly assembled M x'' + C x' + K x = f(t) in physical coordinates
(van Loan exponential, exact for piecewise-linear f); the physical damping is built so that its projections are
exactly the LV modal damping and the SC's fixed-interface damping + c_ii.  All modes are kept, so the modal
(library) and physical solutions describe the same structure and must agree to round-off.
"""
import numpy as np
import pytest

import fe_models as fm
from gmss_ros.dynamics import LaunchVehicle, Spacecraft, couple

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

DT = 1.0e-3
N_STEPS = 700
PEAK_TOL = 1e-6


def _rel_peak(got, want):
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape, (got.shape, want.shape)
    return np.abs(got - want).max() / np.abs(want).max()


def _library(case):
    rows = np.concatenate([sc.info["lv_interface"] for sc in case.scs])
    lvm = case.lvm
    lv = LaunchVehicle(lvm["modal_mass"], lvm["omega"], lvm["zeta"], lvm["phi"][rows], phi_force=lvm["phi_force"])
    scs = [Spacecraft.from_physical(sc.M, sc.K, sc.info["interface"], zeta=case.zeta_sc, c_ii=c)
           for sc, c in zip(case.scs, case.c_ii)]
    return couple(lv, *scs), scs


def _physical(case, F_J, x0=None, v0=None):
    a = case.asm
    return fm.solve_physical(a.M, a.C, a.K, F_J, DT, input_dofs=case.lv.info["force_dofs"], x0=x0, v0=v0)


def _force(case, seed=11, n_steps=N_STEPS):
    return fm.smooth_force(n_steps, DT, case.lv.info["force_dofs"].size, seed=seed)


def _compare_everything(case, system, scs, F_J, res, phys):
    x, v, a = phys
    assert res.time.shape == (F_J.shape[0],)
    np.testing.assert_allclose(res.time, np.arange(F_J.shape[0]) * DT, rtol=1e-12, atol=1e-15)
    # LV physical motion from the LV modal coordinates
    phi = case.lvm["phi"]
    n_lv = case.asm.n_lv
    for d, ref in enumerate((x, v, a)):
        assert _rel_peak(res.lv_modal(d) @ phi.T, ref[:, :n_lv]) < PEAK_TOL
    for k, (sc_fe, sc) in enumerate(zip(case.scs, scs)):
        xs, vs, as_ = (case.sc_physical(q, k) for q in (x, v, a))
        itf = sc_fe.info["interface"]
        # Eq. 30: absolute physical acceleration of every SC DOF (in the DOF order given to from_physical)
        assert _rel_peak(res.sc_acceleration(k), as_) < PEAK_TOL
        for d, ref in enumerate((xs, vs, as_)):
            assert _rel_peak(res.sc_displacement(k, d), ref) < PEAK_TOL
            # Eq. 10: interface modal coordinates = physical interface motion
            assert _rel_peak(res.q_i(k, d), ref[:, itf]) < PEAK_TOL
        assert res.sc_modal(k, 0).shape == (F_J.shape[0], sc.n_modes)
        # Eq. 11: force from the LV on the SC = the SC's physical interface reaction M a + C v + K x
        reaction = (as_ @ sc_fe.M.T + vs @ case.sc_damping[k].T + xs @ sc_fe.K.T)[:, itf]
        assert _rel_peak(res.interface_force(k), reaction) < PEAK_TOL
        # Eq. 28: relative displacement between arbitrary DOF sets
        rng = np.random.default_rng(30 + k)
        ia = rng.choice(sc_fe.n_dof, 5, replace=False)
        ib = rng.choice(sc_fe.n_dof, 5, replace=False)
        assert _rel_peak(res.relative_displacement(k, ia, ib), xs[:, ia] - xs[:, ib]) < PEAK_TOL
        # Eq. 33: member (bar) axial loads from the physical bar stiffness
        if sc_fe.elements.size:
            C_ba = fm.bar_force_matrix(sc_fe)
            assert _rel_peak(res.member_loads(k, C_ba), xs @ C_ba.T) < PEAK_TOL


# ---------------------------------------------------------------------------------------------------------------
# the truth solver itself
# ---------------------------------------------------------------------------------------------------------------
def test_physical_solver_against_analytic_and_pyyeti():
    from pyyeti import ode

    # SDOF, constant force from t=0 (all samples F0): x = F0/k (1 - cos wt)
    m, k, F0 = 3.0, 2.7e4, 5.0
    w = np.sqrt(k / m)
    n = 500
    t = np.arange(n) * DT
    x, v, a = fm.solve_physical(np.array([[m]]), np.zeros((1, 1)), np.array([[k]]), np.full((n, 1), F0), DT)
    np.testing.assert_allclose(x[:, 0], F0 / k * (1 - np.cos(w * t)), rtol=0, atol=1e-12 * F0 / k)
    np.testing.assert_allclose(a[:, 0], F0 / m * np.cos(w * t), rtol=0, atol=1e-9 * F0 / m)
    # damped SDOF, unit ramp f = t: x = (t - 2 z/w + e^{-z w t}(2 z/w cos wd t + (2 z^2 - 1)/wd sin wd t)) / k
    z = 0.05
    wd = w * np.sqrt(1 - z**2)
    c = 2 * z * w * m
    x, _, _ = fm.solve_physical(np.array([[m]]), np.array([[c]]), np.array([[k]]), t[:, None], DT)
    want = (t - 2 * z / w + np.exp(-z * w * t) * (2 * z / w * np.cos(wd * t) + (2 * z**2 - 1) / wd * np.sin(wd * t))) / k
    np.testing.assert_allclose(x[:, 0], want, rtol=0, atol=1e-10 * np.abs(want).max())
    # a damped multi-DOF piece of the physical model vs pyyeti's exact solver
    sc = fm.sc_truss(fm.lv_truss(), interface_mass=450.0)
    M, K = sc.M, sc.K + 1e5 * np.eye(sc.n_dof)
    C = 1e-4 * K + 0.5 * M
    rng = np.random.default_rng(5)
    f = np.cumsum(rng.standard_normal((n, sc.n_dof)), axis=0) * 100.0
    x, v, a = fm.solve_physical(M, C, K, f, DT)
    sol = ode.SolveExp2(M, C, K, DT).tsolve(f.T)
    for mine, theirs in ((x, sol.d), (v, sol.v), (a, sol.a)):
        assert _rel_peak(mine, theirs.T) < 1e-8


# ---------------------------------------------------------------------------------------------------------------
# coupled transient == physical transient
# ---------------------------------------------------------------------------------------------------------------
def _nonclassical_case():
    lv = fm.lv_truss()
    sc = fm.sc_truss(lv)
    k_ii = fm.guyan_stiffness(sc.K, sc.info["interface"])
    c_ii = fm.nonclassical_c_ii(k_ii, 0.5 * np.linalg.norm(k_ii, 2) / (2 * np.pi * 20.0))
    return fm.truss_case(c_ii=[c_ii])


@pytest.mark.parametrize("kind", ["classical", "undamped", "nonclassical_c_ii"])
def test_truss_sc_response_equals_physical(kind):
    if kind == "classical":
        case = fm.truss_case(zeta_lv=0.02, zeta_sc=0.01)
    elif kind == "undamped":
        case = fm.truss_case(zeta_lv=0.0, zeta_sc=0.0)
    else:
        case = _nonclassical_case()
        assert np.abs(case.c_ii[0]).max() > 0
    system, scs = _library(case)
    F_J = _force(case)
    res = system.transient(F_J @ case.lvm["phi_force"], DT)
    _compare_everything(case, system, scs, F_J, res, _physical(case, F_J))


def test_non_classical_damping_changes_the_response():
    """Guard that the c_ii case is really different from the c_ii = 0 case (so the test above can fail)."""
    case = _nonclassical_case()
    plain = fm.truss_case()
    F_J = _force(case)
    a1 = case.sc_physical(_physical(case, F_J)[2])
    a0 = plain.sc_physical(_physical(plain, F_J)[2])
    assert _rel_peak(a1, a0) > 1e-3
    system, _ = _library(plain)
    res = system.transient(F_J @ plain.lvm["phi_force"], DT)
    assert _rel_peak(res.sc_acceleration(0), a1) > 1e-3


def test_force_already_acting_at_the_first_sample():
    """F(t0) != 0: the state at t0 is still the initial state (x0 = v0 = 0); the response is exact from there."""
    case = fm.truss_case()
    system, scs = _library(case)
    F_J = fm.smooth_force(400, DT, case.lv.info["force_dofs"].size, seed=17, start_at_zero=False)
    assert np.abs(F_J[0]).min() > 0
    res = system.transient(F_J @ case.lvm["phi_force"], DT)
    np.testing.assert_allclose(res.coupled(0)[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(res.coupled(1)[0], 0.0, atol=1e-15)
    _compare_everything(case, system, scs, F_J, res, _physical(case, F_J))


def test_a_very_stiff_spacecraft_is_integrated_and_equals_physical():
    """SC stiffness x 1e7 (fixed-interface modes up to 206 kHz beside the LV's 2.6 Hz first mode): the relative
    rigid-mode tolerance 1e-9 lambda_max (6.5 Hz here) once counted the LV's first elastic modes as rigid and refused
    the model; with the rigid-body count known they are told apart by their gap to the rigid round-off."""
    import dataclasses

    base = fm.truss_case()
    stiff = dataclasses.replace(base.scs[0], K=1.0e7 * base.scs[0].K)
    case = fm._case(base.lv, [stiff], zeta_lv=base.zeta_lv, zeta_sc=base.zeta_sc, c_ii=None, n_elastic=None,
                    ref=base.ref)
    system, scs = _library(case)
    assert scs[0].frequencies_hz[-1] > 2.0e5 and system.lv.omega[6] / (2 * np.pi) < 3.0
    F_J = _force(case, n_steps=300)
    res = system.transient(F_J @ case.lvm["phi_force"], DT)
    x, v, a = _physical(case, F_J)
    phi = case.lvm["phi"]
    # both solutions carry round-off of order eps lambda_max / lambda_1 ~ 2e-16 * 6.5e9 ~ 1.4e-6 (measured 1.8e-6);
    # 1e-4 is far above that and far below the O(1) error of a 2.6 Hz mode integrated as a rigid one
    tol = 1.0e-4
    for d, ref in enumerate((x, v, a)):
        assert _rel_peak(res.lv_modal(d) @ phi.T, ref[:, : case.asm.n_lv]) < tol
    assert _rel_peak(res.sc_acceleration(0), case.sc_physical(a, 0)) < tol
    # a model whose stiffest mode swamps the first elastic one is still refused, with the way out named
    swamped = dataclasses.replace(base.scs[0], K=1.0e10 * base.scs[0].K)
    case2 = fm._case(base.lv, [swamped], zeta_lv=base.zeta_lv, zeta_sc=base.zeta_sc, c_ii=None, n_elastic=None,
                     ref=base.ref)
    system2, _ = _library(case2)
    with pytest.raises(ValueError, match="truncate the spacecraft's highest modes to residual mass"):
        system2.transient(F_J @ case2.lvm["phi_force"], DT)


def test_determinate_sc_response_equals_physical():
    case = fm.stick_case()
    system, scs = _library(case)
    F_J = _force(case, seed=12)
    res = system.transient(F_J @ case.lvm["phi_force"], DT)
    _compare_everything(case, system, scs, F_J, res, _physical(case, F_J))


def test_two_spacecraft_response_equals_physical():
    case = fm.truss_case(tripod=True)
    system, scs = _library(case)
    F_J = _force(case, seed=13)
    res = system.transient(F_J @ case.lvm["phi_force"], DT)
    _compare_everything(case, system, scs, F_J, res, _physical(case, F_J))


def test_initial_conditions_equal_physical():
    case = fm.truss_case()
    system, scs = _library(case)
    T = fm.coupled_to_physical(case, scs)
    rng = np.random.default_rng(8)
    n = system.mass.shape[0]
    x0 = 1e-3 * rng.standard_normal(n)
    v0 = 1e-2 * rng.standard_normal(n)
    F_J = _force(case, seed=14, n_steps=400)
    res = system.transient(F_J @ case.lvm["phi_force"], DT, x0=x0, v0=v0)
    phys = _physical(case, F_J, x0=T @ x0, v0=T @ v0)
    np.testing.assert_allclose(res.coupled(0)[0], x0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.coupled(1)[0], v0, rtol=0, atol=1e-12)
    _compare_everything(case, system, scs, F_J, res, phys)


# ---------------------------------------------------------------------------------------------------------------
# rigid-body modes
# ---------------------------------------------------------------------------------------------------------------
def test_step_force_rigid_acceleration_is_force_over_total_mass():
    """Newton for the free body: sum of m a over the whole structure = applied resultant (force and moment about
    ref) at every sample, whatever the elastic ringing; the CG acceleration is F / M_total."""
    case = fm.truss_case()
    system, scs = _library(case)
    n = 600
    F_J = np.zeros((n, case.lv.info["force_dofs"].size))
    F_J[1:, 0] = 2.0e6  # lateral x step at base node 0 (ramped over the first dt)
    F_J[1:, 2] = 6.0e6  # axial thrust at base node 0
    F_J[1:, 3] = 5.0e6  # axial thrust at base node 1
    res = system.transient(F_J @ case.lvm["phi_force"], DT)
    lv = case.lv
    R_lv = fm.rigid_body_transform(lv.dof_coords(), lv.dof_comp, case.ref)
    sc_fe = case.scs[0]
    R_sc = fm.rigid_body_transform(sc_fe.dof_coords(), sc_fe.dof_comp, case.ref)
    a_lv = res.lv_modal(2) @ case.lvm["phi"].T
    momentum_rate = a_lv @ (lv.M @ R_lv) + res.sc_acceleration(0) @ (sc_fe.M @ R_sc)
    fj = case.lv.info["force_dofs"]
    resultant = F_J @ R_lv[fj]
    assert _rel_peak(momentum_rate, resultant) < 1e-6
    m_total = lv.info["node_mass"].sum() + sc_fe.info["node_mass"].sum()
    a_cg = momentum_rate[:, :3] / m_total
    np.testing.assert_allclose(a_cg[-1], [2.0e6 / m_total, 0.0, 11.0e6 / m_total], rtol=1e-6, atol=1e-9)
    # the elastic response rings but the SC's mass-weighted mean acceleration follows the rigid value on average
    assert np.abs(res.sc_acceleration(0)).max() > 0


def test_rigid_initial_velocity_and_displacement_drift_rigidly():
    case = fm.truss_case()
    system, scs = _library(case)
    n = system.mass.shape[0]
    x0 = np.zeros(n)
    v0 = np.zeros(n)
    x0[5] = 1e-3  # rigid rotation about z through ref, rad
    v0[0] = 1.5  # rigid translation velocity in x, m/s
    L = case.lvm["omega"].size
    res = system.transient(np.zeros((300, L)), DT, x0=x0, v0=v0)
    sc_fe = case.scs[0]
    R = fm.rigid_body_transform(sc_fe.dof_coords(), sc_fe.dof_comp, case.ref)
    want = 1e-3 * R[:, 5][None, :] + 1.5 * res.time[:, None] * R[:, 0][None, :]
    assert _rel_peak(res.sc_displacement(0), want) < 1e-9
    assert np.abs(res.sc_acceleration(0)).max() < 1e-9
    assert np.abs(res.interface_force(0)).max() < 1e-6


# ---------------------------------------------------------------------------------------------------------------
# streaming
# ---------------------------------------------------------------------------------------------------------------
def test_streaming_random_blocks_equal_batch():
    case = _nonclassical_case()
    system, scs = _library(case)
    n_steps = 3000
    F = _force(case, seed=15, n_steps=n_steps) @ case.lvm["phi_force"]
    rng = np.random.default_rng(16)
    x0 = 1e-4 * rng.standard_normal(system.mass.shape[0])
    batch = system.transient(F, DT, x0=x0)
    integ = system.integrator(DT, x0=x0)
    sizes = [1, 2100]  # a single sample and a block larger than any internal chunk
    while sum(sizes) < n_steps:
        sizes.append(int(rng.integers(1, 400)))
    sizes[-1] -= sum(sizes) - n_steps
    assert sizes[-1] >= 1
    pieces = []
    start = 0
    for s in sizes:
        pieces.append(integ.step(F[start:start + s]))
        start += s
    assert start == n_steps
    np.testing.assert_allclose(np.concatenate([p.time for p in pieces]), batch.time, rtol=1e-12, atol=1e-12)
    for getter in (lambda r: r.coupled(0), lambda r: r.coupled(1), lambda r: r.coupled(2),
                   lambda r: r.sc_acceleration(0), lambda r: r.interface_force(0)):
        streamed = np.concatenate([getter(p) for p in pieces])
        want = getter(batch)
        assert np.abs(streamed - want).max() <= 1e-10 * np.abs(want).max()


# ---------------------------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------------------------
def test_bad_dt_and_modal_force():
    case = fm.truss_case()
    system, _ = _library(case)
    L = case.lvm["omega"].size
    F = np.zeros((10, L))
    for dt in (0.0, -1e-3, np.nan):
        with pytest.raises(ValueError, match="dt"):
            system.transient(F, dt)
        with pytest.raises(ValueError, match="dt"):
            system.integrator(dt)
    with pytest.raises(ValueError, match="modal_force"):
        system.transient(np.zeros((10, L - 1)), DT)
    with pytest.raises(ValueError, match="modal_force"):
        system.integrator(DT).step(np.zeros((10, L + 3)))
    Fn = F.copy()
    Fn[4, 2] = np.nan
    with pytest.raises(ValueError, match="modal_force"):
        system.transient(Fn, DT)


def test_classically_damped_system_uses_exact_uncoupled_modes(monkeypatch):
    """Modal damping (the LV alone): closed-form complex modes, exactly uncoupled, same response.

    Truth: the physical-coordinate van Loan solution of the same free-free system
    (fe_models.solve_physical), with repeated frequencies (two identical lateral pairs) that
    an eigen-solver may mix, plus a damped rigid-body velocity.
    """
    from gmss_ros.dynamics import integrate

    rng = np.random.default_rng(21)
    L = 7  # 1 rigid + 6 elastic (3 frequencies, each twice)
    omega = np.array([0.0, 12.0, 12.0, 30.0, 30.0, 55.0, 55.0])
    zeta = np.array([0.0, 0.02, 0.02, 0.01, 0.01, 0.05, 0.05])
    m = np.array([3.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    lv = LaunchVehicle(np.diag(m), omega, zeta, np.eye(L)[:3], phi_force=np.eye(L))
    system = couple(lv)
    F = fm.smooth_force(600, DT, L, seed=4) * 50.0
    integ = system.integrator(DT)
    res = integ.step(F)
    sol = integ.solver
    assert sol.classical and not sol.dense
    # exactly uncoupled: every output map column of Q_l reads only its own mode pair
    res.lv_modal(0)
    Ts = sol.output_cache[("lv", 0)][0]
    assert np.count_nonzero(Ts) <= 2 * L
    M, C, K = system.mass, system.damping, system.stiffness
    x, v, a = fm.solve_physical(M, C, K, F, DT, input_dofs=np.arange(L))
    for got, want in ((res.lv_modal(0), x), (res.lv_modal(1), v), (res.lv_modal(2), a)):
        assert _rel_peak(got, want) < 1e-9
    # the general eigen-solver path gives the same numbers
    monkeypatch.setattr(integrate, "_classical_modes", lambda *a: None)
    gen = couple(lv).integrator(DT)  # a new system: the modal decomposition is cached per system
    assert not gen.solver.classical
    np.testing.assert_allclose(gen.step(F).lv_modal(2), res.lv_modal(2), rtol=0, atol=1e-10 * np.abs(a).max())


@pytest.mark.parametrize("interleaved", [False, True])
def test_uncoupled_integrator_equals_physical_solution(interleaved):
    """The per-mode recursion of the LV alone (rigid block with full M_RR + elastic modes) is exact.

    Truth: the physical-coordinate van Loan solution (fe_models.solve_physical) of the same
    M Q'' + C Q' + K Q = F, fed in random blocks.
    """
    from gmss_ros.dynamics.uncoupled import UncoupledIntegrator

    rng = np.random.default_rng(8)
    R, E = 3, 5
    A = rng.normal(size=(R, R))
    M_RR = A @ A.T + 3.0 * np.eye(R)
    omega = np.concatenate([np.zeros(R), 2 * np.pi * rng.uniform(3, 40, E)])
    zeta = np.concatenate([np.zeros(R), rng.uniform(0.005, 0.08, E)])
    M = np.zeros((R + E, R + E))
    M[:R, :R] = M_RR
    M[R:, R:] = np.eye(E)  # elastic modes unit-mass normalised (LaunchVehicle's convention)
    lv = LaunchVehicle(M, omega, zeta, np.eye(R + E)[:2], phi_force=np.eye(R + E))
    system = couple(lv)
    F = fm.smooth_force(900, DT, R + E, seed=2) * 10.0
    mats = [system.mass, system.damping, system.stiffness]
    if interleaved:  # rigid and elastic DOFs mixed: the elastic columns are not one slice (gathered path)
        perm = np.array([3, 0, 4, 5, 1, 6, 2, 7])
        mats = [A[np.ix_(perm, perm)] for A in mats]
        F = F[:, perm]
    u = UncoupledIntegrator.of(*mats, np.eye(R + E), DT)
    assert u is not None and (u._el_slice is None) == interleaved
    out, k = [], 0
    while k < F.shape[0]:
        m = int(rng.integers(1, 200))
        out.append(u.step(F[k:k + m]))
        k += m
    Q = np.vstack([q for q, _ in out])
    Qdd = np.vstack([a for _, a in out])
    x, _, a = fm.solve_physical(*mats, F, DT)
    assert _rel_peak(Q, x) < 1e-9
    assert _rel_peak(Qdd, a) < 1e-9
    assert np.all(Q[0] == 0.0)
    u.reset()
    q2, a2 = u.step(F)
    np.testing.assert_allclose(q2, Q, rtol=0, atol=1e-12 * np.abs(Q).max())
    with pytest.raises(ValueError, match="modal_force: contains NaN"):
        bad = F[:5].copy()
        bad[2, 1] = np.nan
        u.step(bad)


def test_uncoupled_integrator_refuses_coupled_systems():
    from gmss_ros.dynamics.uncoupled import UncoupledIntegrator

    case = fm.truss_case()
    system, _ = _library(case)  # LV + spacecraft: coupled through the interface
    assert UncoupledIntegrator.of(system.mass, system.damping, system.stiffness, system.input_matrix, DT) is None
    lv_sys = couple(system.lv)
    assert UncoupledIntegrator.of(lv_sys.mass, lv_sys.damping, lv_sys.stiffness, 2.0 * lv_sys.input_matrix, DT) is None
