"""GMSS bounds layer (Eqs. 24-34): LV-alone analysis, v_0l, base-drive peaks, weights, tunings, Table 1.

Truth used here:
* the directly assembled physical finite-element models of ``fe_models`` solved in physical coordinates
  (van Loan stepping), for the LV-alone interface motion and for the coupled transient;
* scipy.signal.lsim (first-order hold) for the base-driven spacecraft modes;
* analytic results: a short impulse on a single mode gives Q(t) = I h(t); a constant thrust on a free
  body gives F/M.
"""
import numpy as np
import pytest
from scipy import signal

import fe_models as fm
from gmss_ros.dynamics import (
    G0,
    GMSSMonitor,
    LaunchVehicle,
    LVAloneStatistics,
    Spacecraft,
    couple,
    gmss_bounds,
    initial_velocity,
    lv_alone_response,
    table1,
)

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

DT = 1.0e-3


def _liftoff(n_steps, n_ch, dt=DT, thrust=2.0e7, seed=3):
    """Step-like thrust (ramp 50 ms) on channel 0 (z, the truss axis) plus decaying lateral sines."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_steps) * dt
    F = np.zeros((n_steps, n_ch))
    F[:, 0] = thrust * np.clip(t / 0.05, 0, 1) * (1 + 0.2 * np.sin(2 * np.pi * 9 * t) * np.exp(-3 * t))
    for c in range(1, n_ch):
        F[:, c] = 0.04 * thrust * np.sin(2 * np.pi * rng.uniform(2, 20) * t + rng.uniform(0, 6)) * np.exp(-2 * t)
    return F


@pytest.fixture(scope="module")
def case():
    return fm.truss_case()


@pytest.fixture(scope="module")
def models(case):
    lvm = case.lvm
    rows = case.scs[0].info["lv_interface"]
    lv = LaunchVehicle(lvm["modal_mass"], lvm["omega"], lvm["zeta"], lvm["phi"][rows], phi_force=lvm["phi_force"])
    sc_fe = case.scs[0]
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, sc_fe.info["interface"], zeta=case.zeta_sc)
    return lv, sc


@pytest.fixture(scope="module")
def event(case, models):
    lv, _ = models
    F_J = _liftoff(1500, case.lv.info["force_dofs"].size)
    # the truss axis is z: put the thrust on the first z force DOF if there is one
    return F_J, lv.modal_force_from(F_J)


def _lv_physical(case, F_J):
    """Unloaded LV alone in physical coordinates (its own equivalent modal damping)."""
    lvm = case.lvm
    C = fm.modal_to_physical(lvm["phi"], np.diag(2.0 * lvm["zeta"] * lvm["omega"]))
    return fm.solve_physical(case.lv.M, C, case.lv.K, F_J, DT, input_dofs=case.lv.info["force_dofs"])


def test_lv_alone_interface_motion_equals_physical_lv(case, models, event):
    lv, sc = models
    F_J, F_l = event
    resp = lv_alone_response(lv, F_l, DT)
    x, v, a = _lv_physical(case, F_J)
    rows = case.scs[0].info["lv_interface"]
    qdd_i = resp.Qdd @ lv.phi_interface.T
    q_i = resp.Q @ lv.phi_interface.T
    assert np.abs(qdd_i - a[:, rows]).max() <= 1e-7 * np.abs(a[:, rows]).max()
    assert np.abs(q_i - x[:, rows]).max() <= 1e-7 * np.abs(x[:, rows]).max()
    # interface-mode part of the Eq. 31 bound is the physical LV-alone acceleration mapped by phi_ai
    b = gmss_bounds(sc, lv, resp, tunings=(0.0,))
    want = np.abs(a[:, rows] @ sc.phi_ai.T).max(axis=0)
    np.testing.assert_allclose(b.A_interface, want, rtol=1e-7, atol=1e-9 * want.max())


def test_rigid_body_acceleration_carried_into_the_bound(case, models):
    """Constant thrust on the free LV: the interface part of the axial bound is at least F/M (quasi-static)."""
    lv, sc = models
    n_ch = case.lv.info["force_dofs"].size
    F_J = np.zeros((800, n_ch))
    F_J[:, :] = 0.0
    # equal axial (z) forces at all base force DOFs in z
    comps = case.lv.dof_comp[case.lv.info["force_dofs"]]
    F_J[:, comps == 2] = 1.0e6
    resp = lv_alone_response(lv, lv.modal_force_from(F_J), DT)
    M_total = case.lv.info["node_mass"].sum()
    a_rigid = 1.0e6 * np.sum(comps == 2) / M_total
    b = gmss_bounds(sc, lv, resp, tunings=(0.0,))
    z_dofs = np.flatnonzero(case.scs[0].dof_comp == 2)
    assert np.all(b.A_interface[z_dofs] >= a_rigid * (1 - 1e-9))
    # and the full bound is at least the quasi-static value everywhere in z
    assert np.all(b.A_eq31[0, z_dofs] >= a_rigid)


def test_initial_velocity_of_a_short_impulse_is_the_impulse():
    """One elastic mode hit by a rectangular pulse of impulse I much shorter than its period: v_0 -> I."""
    f, zeta, impulse = 2.0, 0.02, 3.0
    w = 2 * np.pi * f
    dt = 1e-4
    n = 20000
    width = 10  # samples, 1 ms << 500 ms period
    F = np.zeros((n, 1))
    F[1:width + 1, 0] = impulse / (width * dt)
    lv = LaunchVehicle(np.eye(1), [w], [zeta], np.ones((1, 1)))
    resp = lv_alone_response(lv, F, dt)
    v0 = initial_velocity(lv, resp)
    # FOH pulse of area I*(1 + small): trapezoid rule gives exactly width*dt*height = I
    assert v0[0] == pytest.approx(impulse, rel=2e-3)
    # analytic: Q(t) = I e^{-zeta w t} sin(w_d t)/w_d after the pulse
    wd = w * np.sqrt(1 - zeta**2)
    assert resp.Q_max[0] == pytest.approx(impulse * np.exp(-zeta * w * np.arctan2(np.sqrt(1 - zeta**2), zeta) / wd)
                                          * np.sqrt(1 - zeta**2) / wd, rel=2e-3)


def test_base_drive_peaks_match_lsim(models, event):
    lv, sc = models
    _, F_l = event
    resp = lv_alone_response(lv, F_l, DT)
    stats = LVAloneStatistics(sc, lv, DT, (0.0, 0.05))
    stats.update(resp.Q, resp.Qdd)
    t = resp.time
    a_sl = sc.m_is.T @ lv.phi_interface
    for k, tau in enumerate((0.0, 0.05)):
        P_d, P_a, Ps_d, Ps_a = stats.base_drive(k)
        for s in (0, sc.n_modes // 2, sc.n_modes - 1):
            w = sc.omega_s[s] * (1 + tau)
            z = sc.zeta_s[s]
            sysm = signal.StateSpace([[0, 1], [-w * w, -2 * z * w]], [[0], [-1]], [[1, 0]], [[0]])
            drive = resp.Qdd @ a_sl[s]
            _, y, _ = signal.lsim(sysm, drive, t, interp=True)
            assert Ps_d[s] == pytest.approx(np.abs(y).max(), rel=1e-9)
            ell = int(np.argmax(np.abs(a_sl[s])))
            _, y1, _ = signal.lsim(sysm, a_sl[s, ell] * resp.Qdd[:, ell], t, interp=True)
            assert P_d[s, ell] == pytest.approx(np.abs(y1).max(), rel=1e-9)


@pytest.mark.parametrize("weights", ["calibrated", "uniform"])
def test_weights_satisfy_eq25_exactly(models, event, weights):
    lv, sc = models
    _, F_l = event
    resp = lv_alone_response(lv, F_l, DT)
    b = gmss_bounds(sc, lv, resp, weights=weights)
    lhs = b.P_s  # exact base-drive peaks, (T, S)
    rhs = np.sqrt(np.sum((b.W_sl * b.Q_0sl) ** 2, axis=2))
    np.testing.assert_allclose(rhs, lhs, rtol=1e-10)
    if weights == "uniform":
        assert np.allclose(b.W_sl, b.W_sl[:, :, :1])


def test_zero_impedance_limit_returns_the_exact_base_drive_peak(case, event):
    """A spacecraft 1e6 times lighter: impedance vanishes, Q_s (Eq. 24 with Eq. 25 weights) -> |q_0s|max."""
    lvm = case.lvm
    rows = case.scs[0].info["lv_interface"]
    lv = LaunchVehicle(lvm["modal_mass"], lvm["omega"], lvm["zeta"], lvm["phi"][rows], phi_force=lvm["phi_force"])
    sc_fe = case.scs[0]
    light = Spacecraft.from_physical(sc_fe.M * 1e-6, sc_fe.K * 1e-6, sc_fe.info["interface"], zeta=case.zeta_sc)
    _, F_l = event
    resp = lv_alone_response(lv, F_l, DT)
    for method in ("eq22", "eq23"):
        b = gmss_bounds(light, lv, resp, method=method)
        np.testing.assert_allclose(b.Q_s, b.P_s, rtol=2e-3)


def test_bounds_envelope_the_physical_coupled_transient(case, models, event):
    """The paper's property on a directly assembled physical model: bound >= transient at every SC DOF."""
    lv, sc = models
    F_J, F_l = event
    a = case.asm
    x, v, acc = fm.solve_physical(a.M, a.C, a.K, F_J, DT, input_dofs=case.lv.info["force_dofs"])
    peak_phys = np.abs(case.sc_physical(acc, 0)).max(axis=0)
    tb = table1(sc, lv, F_l, DT, dofs=list(range(sc.n_out)))
    np.testing.assert_allclose(tb.transient_peak, peak_phys, rtol=1e-6)
    interior = case.scs[0].info["interior"]
    ratio = tb.bounds.A_eq31.max(axis=0)[interior] / peak_phys[interior]
    # GMSS is an approximate bound ("generally more conservative", the paper): measured on this truss with the
    # unloaded-LV analysis, 11 of 12 interior DOFs are bounded and the 12th is within 3.2 % (ratio 0.968)
    assert np.sum(ratio >= 1.0) >= 11, ratio
    assert ratio.min() >= 0.95 and ratio.max() < 10.0, ratio
    # with the spacecraft's interface mass in the LV-alone analysis (the paper's "rigid payload") all are bounded
    tb_m = table1(sc, lv, F_l, DT, dofs=list(range(sc.n_out)), payload="interface_mass")
    ratio_m = tb_m.bounds.A_eq31.max(axis=0)[interior] / peak_phys[interior]
    assert np.all(ratio_m >= 1.0), ratio_m


def test_tunings_envelope_and_bad_tunings(models, event):
    lv, sc = models
    _, F_l = event
    resp = lv_alone_response(lv, F_l, DT)
    b = gmss_bounds(sc, lv, resp, tunings=(0.0, 0.05, -0.05))
    assert b.A_eq31.shape == (3, sc.n_out)
    env = b.acceleration
    assert np.all(env >= b.A_eq31[0]) and np.all(env >= b.A_eq31[1])
    # a +5 % stiffer spacecraft changes the modal bounds
    assert not np.allclose(b.Q_s[0], b.Q_s[1])
    with pytest.raises(ValueError, match="tunings"):
        gmss_bounds(sc, lv, resp, tunings=(0.0, -1.5))
    with pytest.raises(ValueError, match="method"):
        gmss_bounds(sc, lv, resp, method="eq99")
    with pytest.raises(ValueError, match="weights"):
        gmss_bounds(sc, lv, resp, weights="magic")


def test_mismatched_mode_counts(models, event):
    lv, sc = models
    _, F_l = event
    resp = lv_alone_response(lv, F_l, DT)
    short = type(resp)(time=resp.time, dt=resp.dt, Q=resp.Q[:, :-1], Qdd=resp.Qdd[:, :-1], payload=resp.payload)
    with pytest.raises(ValueError, match="modes"):
        gmss_bounds(sc, lv, short)
    with pytest.raises(ValueError, match="modal_force"):
        GMSSMonitor(sc, lv, DT).update_force(F_l[:, :-2])


def test_short_record_warns(models, event):
    lv, sc = models
    _, F_l = event
    mon = GMSSMonitor(sc, lv, DT)
    mon.update_force(F_l[:50])
    with pytest.warns(RuntimeWarning, match="shorter than one period"):
        mon.bounds()


def test_monitor_streamed_equals_table1_batch(models, event):
    lv, sc = models
    _, F_l = event
    batch = table1(sc, lv, F_l, DT)
    acc = couple(lv, sc).transient(F_l, DT).sc_acceleration(0)
    mon = GMSSMonitor(sc, lv, DT)
    rng = np.random.default_rng(5)
    k = 0
    while k < F_l.shape[0]:
        m = int(rng.integers(1, 300))
        mon.update_force(F_l[k:k + m])
        mon.update_response(acc[k:k + m])
        k += m
    got = mon.table()
    assert [r["label"] for r in got.rows] == [r["label"] for r in batch.rows]
    for r1, r2 in zip(got.rows, batch.rows):
        for key in ("transient_g", "bound_g", "eq31_g", "eq32_g"):
            assert r1[key] == pytest.approx(r2[key], rel=1e-10)
    import json

    data = json.loads(batch.to_json())
    assert {"node", "dof", "transient_g", "bound_g", "ratio"} <= set(data[0])


def test_member_load_and_relative_displacement_bounds(case, models, event):
    from gmss_ros.dynamics import relative_displacement_bound

    lv, _ = models
    sc_fe = case.scs[0]
    C_ba = fm.bar_force_matrix(sc_fe)
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, sc_fe.info["interface"], zeta=case.zeta_sc,
                                  member_coefficients=C_ba)
    F_J, F_l = event
    # member loads at an indeterminate interface need the SC interface mass in the LV-alone analysis: unloaded,
    # the interface deformation caused by the spacecraft's own inertia is missing altogether
    resp = lv_alone_response(lv, F_l, DT, payload="interface_mass", spacecraft=sc)
    b = gmss_bounds(sc, lv, resp)
    a = case.asm
    x, _, _ = fm.solve_physical(a.M, a.C, a.K, F_J, DT, input_dofs=case.lv.info["force_dofs"])
    xs = case.sc_physical(x, 0)
    loads = np.abs(xs @ C_ba.T).max(axis=0)
    assert b.F_eq33.shape == (3, C_ba.shape[0])
    # measured on this truss: bound/transient of the 18 member loads is 0.83 .. 6.3 and at least 2/3 of them
    # are bounded; the shortfall (members loaded mainly through the interface deformation) is the SC impedance
    # on the LV interface motion, which the LV-alone analysis does not contain (README, "Known limits")
    for F in (b.F_eq33, b.F_eq34):
        r = F.max(axis=0) / loads
        assert np.all(r >= 0.8), r
        assert np.mean(r >= 1.0) >= 2 / 3, r
    ia, ib = sc_fe.info["interior"][:3], sc_fe.info["interior"][3:6]
    d = relative_displacement_bound(sc, lv, resp, b, ia, ib)
    d_phys = np.abs(xs[:, ia] - xs[:, ib]).max(axis=0)
    assert np.all(d.max(axis=0) >= d_phys)
    assert G0 == 9.80665


def test_uncoupled_pairs_are_skipped_without_changing_the_bounds(models, event):
    """Pairs whose participation is round-off (symmetry) are not integrated; the bounds are unchanged.

    Truth: the same bounds with every pair integrated (``coupling_tol=0``), and a mode pair made
    exactly uncoupled by construction (an SC mode orthogonal to an LV mode through the interface).
    """
    from gmss_ros.io.models import load_model_set
    from ros_helpers import REPO

    ms = load_model_set(REPO / "config" / "galileo.yaml")
    sc, lv = ms.spacecraft, ms.launch_vehicle
    t, F_J, _ = ms.event
    n = 5000
    F = F_J[:n] @ lv.phi_force
    dt = float(t[1] - t[0])
    every = table1(sc, lv, F, dt, coupling_tol=0.0)
    fast = table1(sc, lv, F, dt)
    unc = fast.bounds.uncoupled
    assert 0.5 < unc.mean() < 0.9  # the symmetric example: most pairs are uncoupled
    assert np.all(np.abs(sc.m_is.T @ lv.phi_interface)[every.bounds.uncoupled] == 0)  # tol 0: exact zeros only
    # the uncoupled participations are round-off, the coupled ones are not
    a = np.abs(sc.m_is.T @ lv.phi_interface) / (np.abs(sc.m_is.T) @ np.abs(lv.phi_interface))
    assert a[unc].max() < 1e-7 < 1e-5 < a[~unc].min()
    for name in ("P_s", "Q_s", "Qdd_s", "A_eq31", "A_eq32", "F_eq33", "F_eq34"):
        x, y = getattr(every.bounds, name), getattr(fast.bounds, name)
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-12 * np.abs(x).max(), err_msg=name)
    for ra, rb in zip(every.rows, fast.rows):
        assert rb["bound_g"] == pytest.approx(ra["bound_g"], rel=1e-12)
    assert np.all(fast.bounds.P_sl[:, unc] == 0) and np.all(fast.bounds.W_sl[:, unc] == 0)
    # the truss test model has no uncoupled pair: nothing is skipped
    lv_t, sc_t = models
    stats = LVAloneStatistics(sc_t, lv_t, DT)
    assert not stats.uncoupled.any()
    with pytest.raises(ValueError, match="coupling_tol"):
        LVAloneStatistics(sc_t, lv_t, DT, coupling_tol=-1.0)


def test_interface_parts_are_running_peaks_of_the_physical_maps(case, models, event):
    """acc_parts / disp_parts = max_t |map @ Q(t)| with each map built in full from the SC matrices.

    The statistics reduce the LV-alone histories to the interface modal coordinates first
    (q_i = phi_il Q); the truth here applies the unreduced (p, L) maps to the (n, L) histories.
    """
    from gmss_ros.io.models import load_model_set
    from ros_helpers import REPO

    lv, sc = models
    _, F = event
    _check_interface_parts(sc, lv, F, DT)
    ms = load_model_set(REPO / "config" / "galileo.yaml")  # with member coefficients
    t, F_J, _ = ms.event
    assert ms.spacecraft.member_coefficients is not None
    _check_interface_parts(ms.spacecraft, ms.launch_vehicle, F_J[:4000] @ ms.launch_vehicle.phi_force,
                           float(t[1] - t[0]))


def _check_interface_parts(sc, lv, F, dt):
    resp = lv_alone_response(lv, F, dt)
    stats = LVAloneStatistics(sc, lv, dt)
    for k in range(0, F.shape[0], 377):  # any blocking
        stats.update(resp.Q[k:k + 377], resp.Qdd[k:k + 377])
    phi_il, phi_ai, phi_as, m_is = lv.phi_interface, sc.phi_ai, sc.phi_as, sc.m_is
    truth = {"q_i": phi_il, "eq31": phi_ai @ phi_il, "eq32": (phi_ai - phi_as @ m_is.T) @ phi_il,
             # interface forces (Eq. 11): the interface-mode inertia, full and residual
             "iface_eq34": sc.m_ii @ phi_il, "iface_eq33": (sc.m_ii - m_is @ m_is.T) @ phi_il}
    C = sc.member_coefficients
    if C is not None:
        for t, tau in enumerate(stats.tunings):
            truth[f"member_acc_{t}"] = C @ phi_as @ np.diag(1.0 / (sc.omega_s * (1 + tau)) ** 2) @ m_is.T @ phi_il
    parts = stats.acc_parts
    assert set(parts) == set(truth)
    for name, Mp in truth.items():
        ref = np.abs(resp.Qdd @ Mp.T).max(axis=0)
        # the two association orders differ by round-off: up to ~2e-11 relative where the map's terms cancel
        np.testing.assert_allclose(parts[name], ref, rtol=1e-10, atol=1e-14 * ref.max(), err_msg=name)
    if C is not None:
        ref = np.abs(resp.Q @ (C @ phi_ai @ phi_il).T).max(axis=0)
        np.testing.assert_allclose(stats.disp_parts["member"], ref, rtol=1e-10, atol=1e-14 * ref.max())
    if np.any(sc.k_ii):
        ref = np.abs(resp.Q @ (sc.k_ii @ phi_il).T).max(axis=0)
        np.testing.assert_allclose(stats.disp_parts["iface_k"], ref, rtol=1e-10, atol=1e-14 * ref.max())


# ------------------------------------------------------------------ options: typed, validated once
@pytest.mark.parametrize("field, bad", [("method", "eq99"), ("weights", "magic"), ("interface", "eq26"),
                                        ("payload", "heavy"), ("bound_rule", "eq30"), ("tunings", (0.0, -1.0)),
                                        ("tunings", ()), ("coupling_tol", 1.5)])
def test_every_bad_option_is_one_value_error_naming_its_field(models, field, bad):
    """BoundOptions rejects the value when made; the keyword shims (monitor, table1) say the same."""
    import dataclasses

    from gmss_ros.dynamics.options import BoundOptions

    lv, sc = models
    with pytest.raises(ValueError, match=f"^{field}: ") as info:
        BoundOptions(**{field: bad})
    with pytest.raises(ValueError, match=f"^{field}: ") as via_monitor:
        GMSSMonitor(sc, lv, DT, **{field: bad})
    assert str(via_monitor.value) == str(info.value)
    with pytest.raises(ValueError, match=f"^{field}: "):
        table1(sc, lv, np.zeros((4, lv.n_modes)), DT, **{field: bad})
    with pytest.raises(dataclasses.FrozenInstanceError):
        BoundOptions().method = "eq23"


@pytest.mark.filterwarnings("error::RuntimeWarning")  # Eq. 27 once took sqrt of a round-off k_ll < 0 (rigid modes)
def test_options_dispatch_to_one_function_per_choice_and_keywords_override(models, event):
    """Every Literal choice has its function; BoundOptions and the keyword arguments are the same call."""
    from gmss_ros.dynamics import bounds as gb
    from gmss_ros.dynamics import monitor as gm
    from gmss_ros.dynamics.options import (BOUND_RULES, INTERFACES, METHODS, WEIGHTS, BoundOptions)

    assert set(gb.PAIR_BOUNDS) == set(METHODS) == {"eq22", "eq23", "exact"}
    assert set(gb.WEIGHTS) == set(WEIGHTS) and set(gb.INTERFACE_PARTS) == set(INTERFACES)
    assert set(gm.DESIGN_BOUNDS) == set(BOUND_RULES)
    opts = BoundOptions(tunings=[0.0, 0.02], method="eq23", weights="uniform", interface="eq27", bound_rule="max")
    assert opts.tunings == (0.0, 0.02) and isinstance(opts.tunings[0], float)
    assert BoundOptions.from_keywords(opts, method=None, weights="calibrated") == BoundOptions(
        tunings=(0.0, 0.02), method="eq23", interface="eq27", bound_rule="max")
    with pytest.raises(TypeError, match="frobnicate"):
        BoundOptions.from_keywords(opts, frobnicate=1)
    lv, sc = models
    _, F_l = event
    a = table1(sc, lv, F_l[:400], DT, options=opts)
    b = table1(sc, lv, F_l[:400], DT, tunings=[0.0, 0.02], method="eq23", weights="uniform", interface="eq27",
               bound_rule="max")
    assert a.to_data() == b.to_data() and a.meta == b.meta
    assert a.meta["method"] == "eq23" and a.bounds.weights == "uniform" and a.bounds.interface == "eq27"
    # max of the two equations, per DOF: the design column follows bound_rule
    for r in a.rows:
        assert r["bound_g"] == max(r["eq31_g"], r["eq32_g"])
    mon = GMSSMonitor(sc, lv, DT, options=opts)
    with pytest.raises(ValueError, match="tunings"):  # the statistics were made for other tunings
        gb.bounds_from_statistics(mon.stats, BoundOptions())


def test_offline_driver_blocks_equal_one_block(models, event):
    """run_record in blocks of any size gives the rows of one block (to round-off) and the full history."""
    from gmss_ros.dynamics.monitor import run_record

    lv, sc = models
    _, F_l = event
    one = run_record(sc, lv, F_l, DT, keep_history=True)
    seen = []
    many = run_record(sc, lv, F_l, DT, block_size=137, keep_history=True, progress=seen.append)
    assert sum(seen) == F_l.shape[0] and seen[0] == 137
    np.testing.assert_allclose(many.sc_acceleration, one.sc_acceleration, rtol=0,
                               atol=1e-10 * np.abs(one.sc_acceleration).max())
    for r1, r2 in zip(many.table.rows, one.table.rows):
        for key in ("transient_g", "bound_g", "eq31_g", "eq32_g"):
            assert r1[key] == pytest.approx(r2[key], rel=1e-10)
    # the transient column is the peak of the history it returns
    np.testing.assert_array_equal(one.table.transient_peak, np.abs(one.sc_acceleration).max(axis=0))
