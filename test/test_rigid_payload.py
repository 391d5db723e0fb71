"""LV-alone analysis with a rigid payload (``payload="rigid"``) against a directly assembled physical model.

Truth: the physical truss LV of ``fe_models`` with the physical truss spacecraft on its top (statically
indeterminate interface, 3 nodes / 9 DOFs) whose stiffness (and, consistently, its fixed-interface damping) is
multiplied by ALPHA = 1e6, assembled DOF by DOF (``fe_models.assemble``) and stepped in physical coordinates
(``fe_models.solve_physical``, exact for piecewise-linear forces).  The library builds the rigid payload from the
spacecraft's Craig-Bampton matrices (m_ii, k_ii or the interface geometry) and the LV modes only.

Tolerance: the stiffened spacecraft differs from the rigid limit by its compliance, i.e. by terms of order
(ω_coupled / ω_stiff)² ~ 1/ALPHA times the ratio of the soft SC's frequencies to the system's: with ALPHA = 1e6 the
interface-acceleration difference is measured at ~1e-6..1e-5 of the peak (printed by the test), so 1e-4 of the peak
leaves a factor >= 10 of margin and still fails for any wrong mass, constraint or missing rotational term (those
give 1e-2 .. 1: the unloaded and interface_mass analyses of the same case are shown to miss by >= 1e-2).
"""
import numpy as np
import pytest

import fe_models as fm
from gmss_ros.dynamics import LaunchVehicle, Spacecraft, lv_alone_response
from gmss_ros.dynamics.lv_alone import RigidPayloadSystem, interface_rigid_basis, lv_alone_system

pytestmark = pytest.mark.numerics

ALPHA = 1.0e6
DT = 1.0e-3
N_STEPS = 600
TOL = 1.0e-4


def _truss():
    case = fm.truss_case()
    sc_fe = case.scs[0]
    lvm = case.lvm  # all LV modes kept: the modal LV is the physical LV
    rows = sc_fe.info["lv_interface"]
    lv = LaunchVehicle(lvm["modal_mass"], lvm["omega"], lvm["zeta"], lvm["phi"][rows], phi_force=lvm["phi_force"])
    return case, sc_fe, lv


def _stiff_physical(case, sc_fe, F_J):
    """Acceleration of every LV DOF of the assembled model with the SC stiffness x ALPHA."""
    K = ALPHA * sc_fe.K
    C = fm.equivalent_sc_damping(sc_fe.M, K, sc_fe.info["interface"], case.zeta_sc)
    lv_C = fm.modal_to_physical(case.lvm["phi"], np.diag(2.0 * case.lvm["zeta"] * case.lvm["omega"]))
    asm = fm.assemble(case.lv.M, case.lv.K, [(sc_fe.M, K, C, sc_fe.info["interface"], sc_fe.info["lv_interface"])],
                      lv_C=lv_C)
    _, _, a = fm.solve_physical(asm.M, asm.C, asm.K, F_J, DT, input_dofs=case.lv.info["force_dofs"])
    return a[:, : asm.n_lv], asm


def _rel(got, want):
    return float(np.abs(got - want).max() / np.abs(want).max())


@pytest.fixture(scope="module")
def truss():
    case, sc_fe, lv = _truss()
    F_J = fm.smooth_force(N_STEPS, DT, case.lv.info["force_dofs"].size, seed=21)
    a_lv, asm = _stiff_physical(case, sc_fe, F_J)
    return case, sc_fe, lv, F_J, a_lv, asm


@pytest.mark.parametrize("geometry", [True, False], ids=["geometry", "null_k_ii"])
def test_rigid_payload_matches_stiffened_physical_model(truss, geometry):
    case, sc_fe, lv, F_J, a_lv, _ = truss
    kw = {}
    if geometry:
        kw = dict(interface_coords=sc_fe.dof_coords()[sc_fe.info["interface"]],
                  interface_components=sc_fe.dof_comp[sc_fe.info["interface"]])
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, sc_fe.info["interface"], zeta=case.zeta_sc, **kw)
    F_l = lv.modal_force_from(F_J)
    resp = lv_alone_response(lv, F_l, DT, payload="rigid", spacecraft=sc)
    assert resp.payload == "rigid"
    phi = case.lvm["phi"]
    iface = sc_fe.info["lv_interface"]
    err_iface = _rel(resp.Qdd @ phi[iface].T, a_lv[:, iface])
    err_all = _rel(resp.Qdd @ phi.T, a_lv)
    print(f"rigid payload vs SC stiffness x {ALPHA:g}: interface acc. {err_iface:.2e}, all LV DOFs {err_all:.2e} "
          "of the peak")
    assert err_iface < TOL
    assert err_all < TOL
    # the other two LV-alone configurations are a different structure: they must miss by far more than TOL
    for payload in ("unloaded", "interface_mass"):
        other = lv_alone_response(lv, F_l, DT, payload=payload, spacecraft=sc)
        assert _rel(other.Qdd @ phi[iface].T, a_lv[:, iface]) > 100 * TOL, payload


def test_rigid_payload_frequencies_are_the_stiffened_models_low_roots(truss):
    case, sc_fe, lv, _, _, asm = truss
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, sc_fe.info["interface"], zeta=case.zeta_sc)
    system = lv_alone_system(lv, "rigid", sc)
    assert isinstance(system, RigidPayloadSystem)
    # 9 interface DOFs, 6 rigid motions: 3 constraints on the LV modes
    assert system.n_dof == lv.n_modes - 3
    lam = np.linalg.eigvalsh(np.linalg.solve(np.linalg.cholesky(system.mass), np.linalg.solve(
        np.linalg.cholesky(system.mass), system.stiffness).T))
    f_rigid = np.sqrt(np.clip(np.sort(lam), 0, None))[6:] / (2 * np.pi)
    f_phys = fm.elastic_hz(asm.M, asm.K)
    low = f_phys[: f_rigid.size]
    assert f_phys[f_rigid.size] > 20 * f_rigid[-1]  # the next physical roots are the stiffened SC's own
    np.testing.assert_allclose(f_rigid, low, rtol=1e-4)


def test_rigid_basis_from_k_ii_equals_geometry(truss):
    case, sc_fe, _, _, _, _ = truss
    itf = sc_fe.info["interface"]
    geo = Spacecraft.from_physical(sc_fe.M, sc_fe.K, itf, interface_coords=sc_fe.dof_coords()[itf],
                                   interface_components=sc_fe.dof_comp[itf])
    bare = Spacecraft.from_physical(sc_fe.M, sc_fe.K, itf)
    U1, U2 = interface_rigid_basis(geo), interface_rigid_basis(bare)
    assert U1.shape == U2.shape == (9, 6)
    # same subspace: projector difference at round-off
    assert np.abs(U1 @ U1.T - U2 @ U2.T).max() < 1e-8
    # first-principles rigid mass: the SC mass seen by the rigid interface motion is the total mass
    Phi_iA = fm.rigid_body_transform(sc_fe.dof_coords()[itf], sc_fe.dof_comp[itf])
    m_AA = Phi_iA.T @ geo.m_ii @ Phi_iA
    want = fm.rigid_mass_analytic(sc_fe.coords, sc_fe.info["node_mass"])
    np.testing.assert_allclose(m_AA, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def test_determinate_interface_rigid_equals_interface_mass():
    case = fm.stick_case(n_elastic=20)
    sc_fe = case.scs[0]
    lvm = case.lvm
    rows = sc_fe.info["lv_interface"]
    lv = LaunchVehicle(lvm["modal_mass"], lvm["omega"], lvm["zeta"], lvm["phi"][rows], phi_force=lvm["phi_force"])
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, sc_fe.info["interface"], zeta=case.zeta_sc)
    F_l = lv.modal_force_from(fm.smooth_force(400, DT, case.lv.info["force_dofs"].size, seed=5))
    r = lv_alone_response(lv, F_l, DT, payload="rigid", spacecraft=sc)
    m = lv_alone_response(lv, F_l, DT, payload="interface_mass", spacecraft=sc)
    assert lv_alone_system(lv, "rigid", sc).n_dof == lv.n_modes  # no constraint on a 6-DOF single-node interface
    assert _rel(r.Qdd, m.Qdd) < 1e-8
    assert _rel(r.Q, m.Q) < 1e-8


def test_rigid_needs_the_spacecraft():
    lv = LaunchVehicle(np.eye(1), [10.0], [0.02], np.ones((1, 1)))
    with pytest.raises(ValueError, match="spacecraft: required for payload='rigid'"):
        lv_alone_response(lv, np.zeros((5, 1)), DT, payload="rigid")


def test_cli_payload_choices_are_those_of_bound_options():
    """`gmss table1 --payload` lists exactly the Literal choices of BoundOptions.payload and builds one."""
    from gmss_ros.cli import build_parser
    from gmss_ros.cli.common import bound_options
    from gmss_ros.dynamics.options import PAYLOADS

    parser = build_parser("table1")
    sub = next(a for a in parser._actions if a.dest == "command").choices["table1"]
    acts = {a.dest: a for a in sub._actions}
    assert tuple(acts["payload"].choices) == PAYLOADS
    assert bound_options(parser.parse_args(["table1", "--payload", "rigid"])).payload == "rigid"
    assert bound_options(parser.parse_args(["table1"])).payload == "unloaded"
