"""Coupling / removal (Eq. 10-13) against the directly assembled physical finite-element model.

Truth: fe_models assembles LV + SC physically (shared interface DOFs, M and K added) and solves the free-free
eigenproblem with scipy.linalg.eigh; the library only ever sees the LV's modes and the SC's physical matrices.
"""
import numpy as np
import pytest

import fe_models as fm
from gmss_ros.dynamics import LaunchVehicle, Spacecraft, couple

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

RIGID_HZ = 1e-3  # |rigid-body frequency| tolerance, Hz


def _lv(case, lvm=None, sc_rows=None):
    lvm = case.lvm if lvm is None else lvm
    if sc_rows is None:
        rows = np.concatenate([sc.info["lv_interface"] for sc in case.scs])
    else:
        rows = sc_rows
    return LaunchVehicle(lvm["modal_mass"], lvm["omega"], lvm["zeta"], lvm["phi"][rows], phi_force=lvm["phi_force"])


def _scs(case, n_modes=None, zeta=None):
    z = case.zeta_sc if zeta is None else zeta
    return [Spacecraft.from_physical(sc.M, sc.K, sc.info["interface"], zeta=z, n_modes=n_modes, c_ii=c)
            for sc, c in zip(case.scs, case.c_ii)]


def _split(f):
    f = np.sort(np.asarray(f))
    return f[:6], f[6:]


@pytest.fixture(scope="module")
def truss():
    return fm.truss_case()


@pytest.fixture(scope="module")
def stick():
    return fm.stick_case()


# ---------------------------------------------------------------------------------------------------------------
# the truth itself
# ---------------------------------------------------------------------------------------------------------------
def test_fe_truth_models_are_sane(truss, stick):
    for case, n_nodes in ((truss, 30), (stick, 16)):
        lv = case.lv
        assert lv.coords.shape[0] == n_nodes
        w, _ = fm.free_free_modes(lv.M, lv.K)
        hz = w / (2 * np.pi)
        assert np.sum(hz < RIGID_HZ) == 6 and hz[6] > 1.0  # exactly 6 rigid-body modes
        assert 1.0 < hz[6] < 5.0 and 150.0 < hz[-1] < 1000.0
        assert 1e5 <= np.trace(lv.M[np.ix_(lv.dof_comp < 3, lv.dof_comp < 3)]) / 3 <= 1e6
        # LV modal model: blockdiag(M_RR, I) exactly, M_RR = analytic rigid mass about ref
        phi = case.lvm["phi"]
        mm = phi.T @ lv.M @ phi
        np.testing.assert_allclose(mm, case.lvm["modal_mass"], rtol=0, atol=1e-8 * np.abs(mm).max())
        ref_M = fm.rigid_mass_analytic(lv.coords, lv.info["node_mass"], lv.info.get("node_inertia"), case.ref)
        np.testing.assert_allclose(case.lvm["M_RR"], ref_M, rtol=0, atol=1e-9 * np.abs(ref_M).max())
        # coupled physical model: exactly 6 rigid modes as well
        wc, _ = fm.free_free_modes(case.asm.M, case.asm.K)
        assert np.sum(wc / (2 * np.pi) < RIGID_HZ) == 6
    sc = truss.scs[0]
    assert sc.info["interface"].size == 9 and sc.info["interior"].size == 12


# ---------------------------------------------------------------------------------------------------------------
# all modes retained: coupled roots == physical roots
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["truss", "stick", "truss+tripod", "truss-heavy-interface"])
def test_all_modes_coupled_frequencies_equal_physical(which, truss, stick):
    case = {"truss": truss, "stick": stick}.get(which)
    if which == "truss+tripod":
        case = fm.truss_case(tripod=True)
    elif which == "truss-heavy-interface":
        case = fm.truss_case(interface_mass=450.0)
    system = couple(_lv(case), *_scs(case))
    n_glob = case.asm.M.shape[0]
    assert system.mass.shape == system.stiffness.shape == system.damping.shape == (n_glob, n_glob)
    assert system.input_matrix.shape == (n_glob, case.lvm["omega"].size)
    f = system.frequencies_hz()
    assert f.shape == (n_glob,) and np.all(np.diff(f) >= 0)
    rigid, elastic = _split(f)
    assert np.all(np.abs(rigid) < RIGID_HZ)
    np.testing.assert_allclose(elastic, case.physical_hz(), rtol=1e-8)


def test_determinate_interface_is_classical_craig_bampton(stick):
    """k_ii = 0 for one 6-DOF node; the coupled stiffness then has no interface term: K = blockdiag(LV, w_s^2)."""
    scs = _scs(stick)
    assert np.abs(scs[0].k_ii).max() <= 1e-9 * np.abs(stick.scs[0].K).max()
    system = couple(_lv(stick), *scs)
    L = stick.lvm["omega"].size
    kl = system.stiffness[:L, :L]
    np.testing.assert_allclose(kl, np.diag(stick.lvm["omega"] ** 2), rtol=0, atol=1e-8 * np.abs(kl).max())
    np.testing.assert_allclose(system.stiffness[:L, L:], 0.0, atol=0)


@pytest.mark.parametrize("which", ["truss", "stick"])
def test_coupled_matrices_are_physical_projections(which, truss, stick):
    """Eq. 12-13: M, C, K of the coupled system = T^T (M, C, K)_phys T, T mapping [Q_l; q_s] to physical DOFs.

    T uses the LV's modes (fe_models) and the library's own phi_ai/phi_as (sign conventions are the library's),
    the physical damping is the equivalent damping built in fe_models."""
    case = truss if which == "truss" else stick
    scs = _scs(case)
    system = couple(_lv(case), *scs)
    n_glob, L = case.asm.M.shape[0], case.lvm["phi"].shape[1]
    T = fm.coupled_to_physical(case, scs)
    for got, phys in ((system.mass, case.asm.M), (system.stiffness, case.asm.K), (system.damping, case.asm.C)):
        want = T.T @ phys @ T
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-8 * np.abs(want).max())
    np.testing.assert_allclose(system.input_matrix, np.vstack([np.eye(L), np.zeros((n_glob - L, L))]), atol=0)


# ---------------------------------------------------------------------------------------------------------------
# truncation: Rayleigh-Ritz convergence; exact rigid mass thanks to the residual mass
# ---------------------------------------------------------------------------------------------------------------
def _ritz_checks(sequence, exact, n_check):
    """Each retained set is a Ritz subspace of the physical model, nested in the next: coupled eigenvalues are
    upper bounds of the exact ones and decrease monotonically as modes are added."""
    errs = []
    prev = None
    for f in sequence:
        el = np.sort(f)[6:6 + n_check]
        assert np.all(el >= exact[:n_check] * (1 - 1e-9)), "Ritz upper bound violated"
        if prev is not None:
            assert np.all(el <= prev * (1 + 1e-9)), "adding modes raised a root"
        prev = el
        errs.append(np.max(el / exact[:n_check] - 1.0))
    return np.array(errs)


def test_truncated_lv_modes_converge(truss):
    exact = truss.physical_hz()
    scs = _scs(truss)
    total = truss.total_rigid_mass()
    seq = []
    for n_el in (12, 24, 48, 84):
        lvm = fm.lv_modal_model(truss.lv.M, truss.lv.K, truss.lv.dof_coords(), truss.lv.dof_comp, [],
                                truss.lv.info["force_dofs"], zeta=0.02, ref=truss.ref, n_elastic=n_el)
        system = couple(_lv(truss, lvm), *scs)
        assert system.mass.shape[0] == 6 + n_el + 12
        seq.append(system.frequencies_hz())
        # rigid mass of the coupled model (LV rigid coordinates are rigid motions about ref) = whole structure
        np.testing.assert_allclose(system.mass[:6, :6], total, rtol=0, atol=1e-9 * np.abs(total).max())
    errs = _ritz_checks(seq, exact, n_check=8)
    assert np.all(np.diff(errs) <= 1e-12) and errs[0] > 1e-4 and errs[-1] < 1e-9


@pytest.mark.parametrize("interface_mass", [0.0, 450.0])
def test_truncated_sc_modes_converge_and_rigid_mass_stays_exact(interface_mass):
    case = fm.truss_case(interface_mass=interface_mass)
    exact = case.physical_hz()
    total = case.total_rigid_mass()
    seq = []
    for s in (0, 2, 5, 9, 12):
        sc = _scs(case, n_modes=s)[0]
        assert sc.n_modes == s
        system = couple(_lv(case), sc)
        seq.append(system.frequencies_hz())
        np.testing.assert_allclose(system.mass[:6, :6], total, rtol=0, atol=1e-9 * np.abs(total).max())
        # the lowest coupled modes are rigid for every truncation
        assert np.all(np.abs(np.sort(seq[-1])[:6]) < RIGID_HZ)
    errs = _ritz_checks(seq, exact, n_check=15)
    assert np.all(np.diff(errs) <= 1e-12) and errs[0] > 1e-3 and errs[-1] < 1e-9


# ---------------------------------------------------------------------------------------------------------------
# removal (sign = -1)
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["truss", "stick"])
def test_couple_then_remove_returns_lv_roots_plus_repeated_sc_roots(which, truss, stick):
    """'LV' = all modes of the coupled PHYSICAL system; removing the SC (all modes) must give the LV-alone physical
    roots plus each SC fixed-interface root twice (paper: 'two S roots are repeated')."""
    case = truss if which == "truss" else stick
    sc_fe = case.scs[0]
    pts, comps = fm.assembled_dof_geometry(case.lv, case.scs, case.asm)
    rows = case.asm.sc_map[0][sc_fe.info["interface"]]  # global DOFs of the SC interface (in the SC's order)
    cm = fm.lv_modal_model(case.asm.M, case.asm.K, pts, comps, rows, case.lv.info["force_dofs"], zeta=0.02,
                           ref=case.ref)
    lv_with_sc = LaunchVehicle(cm["modal_mass"], cm["omega"], cm["zeta"], cm["phi_interface"],
                               phi_force=cm["phi_force"])
    sc = _scs(case)[0]
    removed = couple(lv_with_sc, sc, sign=-1)
    n = case.asm.M.shape[0] + sc.n_modes
    assert removed.mass.shape == (n, n)
    f = removed.frequencies_hz()
    _, _, w_fixed = fm.fixed_interface_basis(sc_fe.M, sc_fe.K, sc_fe.info["interface"])
    f_fixed = w_fixed / (2 * np.pi)
    want = np.sort(np.concatenate([fm.elastic_hz(case.lv.M, case.lv.K), f_fixed, f_fixed]))
    rigid, elastic = _split(f)
    assert np.all(np.abs(rigid) < RIGID_HZ)
    np.testing.assert_allclose(elastic, want, rtol=1e-6)
    rep = np.sort(removed.repeated_roots(rtol=1e-6))
    lv_alone = fm.elastic_hz(case.lv.M, case.lv.K)
    # the LV-alone roots themselves contain no pair closer than 1e-6 (models are asymmetric on purpose) ...
    assert np.min(np.diff(lv_alone) / lv_alone[1:]) > 1e-6
    # ... so the repeated roots are exactly the removed spacecraft's fixed-interface roots
    np.testing.assert_allclose(rep, f_fixed, rtol=1e-6)
    # and attaching it again (sign=+1) to the LV-alone model restores the coupled physical roots
    again = couple(_lv(case), sc)
    np.testing.assert_allclose(_split(again.frequencies_hz())[1], case.physical_hz(), rtol=1e-8)


def test_lv_alone_is_couple_without_spacecraft(truss):
    system = couple(_lv(truss, sc_rows=truss.scs[0].info["lv_interface"]))
    rigid, elastic = _split(system.frequencies_hz())
    assert np.all(np.abs(rigid) < RIGID_HZ)
    np.testing.assert_allclose(elastic, fm.elastic_hz(truss.lv.M, truss.lv.K), rtol=1e-9)


def test_multiple_spacecraft_use_consecutive_interface_rows():
    case = fm.truss_case(tripod=True)
    scs = _scs(case)
    system = couple(_lv(case), *scs)
    assert system.mass.shape[0] == 90 + 12 + 6
    np.testing.assert_allclose(_split(system.frequencies_hz())[1], case.physical_hz(), rtol=1e-8)
    # explicit row selection (interfaces=) with the spacecraft given in the other order
    rows = [np.arange(9, 18), np.arange(0, 9)]
    swapped = couple(_lv(case), scs[1], scs[0], interfaces=rows)
    np.testing.assert_allclose(_split(swapped.frequencies_hz())[1], case.physical_hz(), rtol=1e-8)


# ---------------------------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------------------------
def test_lv_interface_rows_must_match_spacecraft_interface(truss):
    scs = _scs(truss)
    lvm = truss.lvm
    rows = truss.scs[0].info["lv_interface"][:6]
    lv6 = LaunchVehicle(lvm["modal_mass"], lvm["omega"], lvm["zeta"], lvm["phi"][rows])
    with pytest.raises(ValueError, match="interface"):
        couple(lv6, *scs)


@pytest.mark.parametrize("name", ["modal_mass", "omega", "zeta", "phi_interface", "phi_force"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_launch_vehicle_rejects_non_finite(name, bad, truss):
    lvm = truss.lvm
    args = dict(modal_mass=lvm["modal_mass"].copy(), omega=lvm["omega"].copy(), zeta=lvm["zeta"].copy(),
                phi_interface=lvm["phi"][truss.scs[0].info["lv_interface"]].copy(), phi_force=lvm["phi_force"].copy())
    arr = args[name]
    arr.flat[7] = bad
    if name == "modal_mass":
        arr.T.flat[7] = bad
    with pytest.raises(ValueError, match=name):
        LaunchVehicle(args["modal_mass"], args["omega"], args["zeta"], args["phi_interface"],
                      phi_force=args["phi_force"])
