"""Interface forces and member loads beside their GMSS bounds (Eqs. 11, 33-34).

Truth: the directly assembled physical truss model of ``fe_models`` solved in physical coordinates. The force
from the LV on the spacecraft is the spacecraft's own physical balance at its interface DOFs,
``(M_sc x'' + C_sc x' + K_sc x)[interface]`` (no other external force acts on the spacecraft), and the member
loads are ``C_ba x`` of the physical displacements: neither uses the modal recovery (Eq. 11) under test.
"""
import math

import numpy as np
import pytest

import fe_models as fm
from gmss_ros.dynamics import LaunchVehicle, Spacecraft
from gmss_ros.dynamics.monitor import LoadRow, Row, Table1, run_record, table1

pytestmark = pytest.mark.numerics

DT = 1.0e-3


@pytest.fixture(scope="module")
def truss():
    case = fm.truss_case()
    lvm = case.lvm
    rows = case.scs[0].info["lv_interface"]
    lv = LaunchVehicle(lvm["modal_mass"], lvm["omega"], lvm["zeta"], lvm["phi"][rows], phi_force=lvm["phi_force"])
    sc_fe = case.scs[0]
    C_ba = fm.bar_force_matrix(sc_fe)
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, sc_fe.info["interface"], zeta=case.zeta_sc,
                                  member_coefficients=C_ba)
    n = 1500
    t = np.arange(n) * DT
    F_J = np.zeros((n, case.lv.info["force_dofs"].size))
    rng = np.random.default_rng(16)
    F_J[:, 0] = 2.0e7 * np.clip(t / 0.05, 0, 1)
    for c in range(1, F_J.shape[1]):
        F_J[:, c] = 8.0e5 * np.sin(2 * np.pi * rng.uniform(2, 20) * t + rng.uniform(0, 6)) * np.exp(-2 * t)
    a = case.asm
    x, v, acc = fm.solve_physical(a.M, a.C, a.K, F_J, DT, input_dofs=case.lv.info["force_dofs"])
    xs, vs, as_ = (case.sc_physical(h, 0) for h in (x, v, acc))
    iface = sc_fe.info["interface"]
    f_phys = (as_ @ sc_fe.M.T + vs @ case.sc_damping[0].T + xs @ sc_fe.K.T)[:, iface]
    return dict(case=case, lv=lv, sc=sc, C_ba=C_ba, F_l=lv.modal_force_from(F_J), t=t, f_phys=f_phys,
                m_phys=xs @ C_ba.T)


def test_load_histories_and_peaks_equal_the_physical_model(truss):
    sc, lv = truss["sc"], truss["lv"]
    run = run_record(sc, lv, truss["F_l"], DT, quantities="all", keep_history=True, block_size=211)
    assert set(run.tables) == {"acceleration", "interface_force", "member_load"}
    for q, truth in (("interface_force", truss["f_phys"]), ("member_load", truss["m_phys"])):
        h = run.histories[q]
        scale = np.abs(truth).max()
        np.testing.assert_allclose(h, truth, atol=1e-6 * scale)
        tb = run.tables[q]
        assert tb.quantity == q and all(isinstance(r, LoadRow) for r in tb.rows)
        peak = np.abs(truth).max(axis=0)
        np.testing.assert_allclose([r.transient for r in tb.rows], peak, rtol=1e-6)
        # time of the peak: the physical model's, to one sample where two samples are within round-off
        k_true = np.abs(truth).argmax(axis=0)
        for r, k in zip(tb.rows, k_true):
            assert abs(r.t_peak - truss["t"][k]) <= DT * 1.001 or np.isclose(
                np.abs(truth[int(round(r.t_peak / DT)), list(tb.rows).index(r)]), r.transient, rtol=1e-6)
        for r in tb.rows:
            assert r.unit in ("N", "N m", "N or N m") and r.ratio == pytest.approx(r.bound / r.transient)
            assert r.bound == pytest.approx(max(r.eq34, 0.0)) and r.tuning in (0.0, 0.05, -0.05)


def test_interface_force_bound_envelopes_the_physical_transient(truss):
    """The GMSS interface-force bound (Eq. 11 bounded like Eqs. 33/34) against the physical transient.

    Measured on this indeterminate truss (9 interface DOFs): unloaded LV-alone analysis, bound/transient
    1.38-3.26 (modal-acceleration form, eq31 -> Eq. 34) and 1.001-4.76 (modal-displacement form, eq32 -> Eq. 33);
    with the interface mass in the LV-alone analysis 1.26-2.94 and 0.87-3.62 (7 of 9 bounded): GMSS is an
    approximate bound, as for the member loads (test_bounds).
    """
    sc, lv = truss["sc"], truss["lv"]
    peak = np.abs(truss["f_phys"]).max(axis=0)
    for payload, bound_rule, lo, n_ok in (("unloaded", "eq31", 1.3, 9), ("unloaded", "eq32", 0.999, 9),
                                          ("interface_mass", "eq31", 1.2, 9), ("interface_mass", "eq32", 0.85, 7)):
        tb = table1(sc, lv, truss["F_l"], DT, quantity="interface_force", payload=payload, bound_rule=bound_rule)
        ratio = np.array([r.bound for r in tb.rows]) / peak
        assert ratio.min() >= lo and np.sum(ratio >= 1.0) >= n_ok and ratio.max() < 6.0, (payload, bound_rule, ratio)
    # the design column follows bound_rule: eq31 -> the modal-acceleration form (Eq. 34), eq32 -> Eq. 33
    t31 = table1(sc, lv, truss["F_l"], DT, quantity="member_load", bound_rule="eq31")
    t32 = table1(sc, lv, truss["F_l"], DT, quantity="member_load", bound_rule="eq32")
    assert [r.bound for r in t31.rows] == [r.eq34 for r in t31.rows]
    assert [r.bound for r in t32.rows] == [r.eq33 for r in t32.rows]
    np.testing.assert_allclose(t31.bounds.F_eq34.max(axis=0), [r.eq34 for r in t31.rows], rtol=0)


def test_one_block_or_many_give_the_same_load_rows(truss):
    sc, lv = truss["sc"], truss["lv"]
    one = run_record(sc, lv, truss["F_l"], DT, quantities="all")
    many = run_record(sc, lv, truss["F_l"], DT, quantities="all", block_size=97)
    for q in ("interface_force", "member_load"):
        for r1, r2 in zip(one.tables[q].rows, many.tables[q].rows):
            for k in LoadRow.FLOAT_KEYS:
                assert r1[k] == pytest.approx(r2[k], rel=1e-9, abs=1e-9 * abs(r1["bound"])), (q, k)
            assert r1.t_peak == pytest.approx(r2.t_peak, abs=1e-12)


def test_load_rows_round_trip_and_bad_quantities(truss):
    r = LoadRow(quantity="member_load", label="bar1", unit="N", transient=2.5e5, bound=4.0e5, ratio=1.6,
                eq33=4.0e5, eq34=3.0e5, tuning=-0.05, t_peak=0.123)
    kv = r.to_key_values()
    assert [k for k, _ in kv] == list(r) and LoadRow.from_key_values(kv + [("state", "final")]) == r
    assert LoadRow.from_key_values(dict(kv, t_peak="")).t_peak is None
    with pytest.raises(ValueError, match="missing key 'bound'"):
        LoadRow.from_key_values([(k, v) for k, v in kv if k != "bound"])
    sc, lv = truss["sc"], truss["lv"]
    with pytest.raises(ValueError, match="quantity: expected one of"):
        table1(sc, lv, truss["F_l"][:50], DT, quantity="stress")
    bare = Spacecraft.from_physical(truss["case"].scs[0].M, truss["case"].scs[0].K,
                                    truss["case"].scs[0].info["interface"], zeta=0.01)
    with pytest.raises(ValueError, match="no member loads"):
        table1(bare, lv, truss["F_l"][:50], DT, quantity="member_load")


def test_ratio_floor_shows_a_dash_and_says_why():
    """A ratio of two near-zero values is not printed: '—' and a footnote with the floor."""
    rows = [Row(node=1, dof=1, label="n1_d1", transient_g=1.8, bound_g=2.3, ratio=2.3 / 1.8, eq31_g=2.3, eq32_g=2.0),
            Row(node=1, dof=2, label="n1_d2", transient_g=0.004, bound_g=0.0316, ratio=7.9, eq31_g=0.03, eq32_g=0.02)]
    text = Table1(rows=rows, bounds=None, transient_peak=None).format()
    assert "7.90" not in text and "—" in text.splitlines()[3] and "1.28" in text
    assert "ratio floor" in text and "0.018 g" in text  # 1 % of 1.8 g
    loads = [LoadRow("interface_force", "i1", "N", 1.0e6, 2.0e6, 2.0, 2.0e6, 1.5e6, 0.0, 0.5),
             LoadRow("interface_force", "i2", "N", 10.0, 3.0e3, 300.0, 3.0e3, 1.0e3, 0.05, 0.7)]
    t = Table1(rows=loads, bounds=None, transient_peak=None, quantity="interface_force")
    assert t.ratio_floor == pytest.approx(1.0e4) and math.isfinite(t.ratio_floor)
    out = t.format()
    assert " 300.00" not in out and "—" in out.split("\n")[3] and "2.00" in out and "ratio floor" in out and "+5 %" in out
