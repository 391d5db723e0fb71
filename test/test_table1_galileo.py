"""Issue 4 §3: the paper's Table 1 property on the shipped Galileo example.

The coupled 75-mode transient (6 + 57 LV modes, 12 SC modes) against the GMSS bounds with tunings 0, +/-5 %, at
nodes 1-3, DOFs 1-3.  The transient column is checked against an independent solution (pyyeti SolveExp2 on the same
coupled matrices); the property is the paper's: every bound is at least its transient, conservatism up to about 1.5
on the large (longitudinal, ~1.8 g) values and up to about 5 on the small ones.  Measured here (README): large
1.44-1.69, small 2.9-5.2.
"""
import numpy as np
import pytest

from gmss_ros.dynamics import G0, couple, table1
from gmss_ros.io.models import load_model_set

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

DOFS = [f"n{n}_d{d}" for n in (1, 2, 3) for d in (1, 2, 3)]


@pytest.fixture(scope="module")
def example():
    ms = load_model_set("config/galileo.yaml")
    times, F_J, _ = ms.event
    dt = float(times[1] - times[0])
    lv, sc = ms.launch_vehicle, ms.spacecraft
    return sc, lv, lv.modal_force_from(F_J), dt


@pytest.fixture(scope="module")
def table(example):
    sc, lv, F_l, dt = example
    return table1(sc, lv, F_l, dt, dofs=DOFS)


def test_transient_column_matches_pyyeti(example, table):
    import pyyeti.ode as ode

    sc, lv, F_l, dt = example
    system = couple(lv, sc)
    n = 6000  # the peaks occur early (liftoff transient); a 1.2 s window keeps pyyeti's step loop short
    sol = ode.SolveExp2(system.mass, system.damping, system.stiffness, dt).tsolve(system.input_matrix @ F_l[:n].T)
    res = system.transient(F_l[:n], dt)
    Q = np.zeros((sc.n_out, system.n_dof))
    # physical SC acceleration from coupled accelerations (Eq. 30): phi_ai Phi_il Qdd_l + phi_as qdd_s
    Q[:, : lv.n_modes] = sc.phi_ai @ lv.phi_interface
    Q[:, lv.n_modes:] = sc.phi_as
    a_ref = sol.a.T @ Q.T
    a = res.sc_acceleration(0)
    assert np.abs(a - a_ref).max() <= 1e-8 * np.abs(a_ref).max()


def test_bound_at_least_transient_everywhere(table):
    rows = table.rows
    assert [r["label"] for r in rows] == DOFS
    for r in rows:
        assert r["bound_g"] >= r["transient_g"], r


def test_conservatism_like_the_paper(table):
    large = [r["ratio"] for r in table.rows if r["transient_g"] > 1.0]
    small = [r["ratio"] for r in table.rows if r["transient_g"] <= 1.0]
    assert len(large) == 3 and len(small) == 6
    assert max(large) <= 1.8  # paper: "up to a factor of 1.5 for the large response values"
    assert max(small) <= 5.5  # paper: "up to a factor of five for the small response values"
    # the longitudinal transient is the liftoff quasi-static acceleration, ~1.8 g as in the paper
    for r in table.rows:
        if r["dof"] == 1:
            assert 1.7 <= r["transient_g"] <= 1.9


def test_eq31_and_eq32_both_reported_and_rows_serialisable(table):
    import json

    data = json.loads(table.to_json())
    for r in data:
        assert {"node", "dof", "transient_g", "bound_g", "ratio", "eq31_g", "eq32_g"} <= set(r)
        assert r["bound_g"] == pytest.approx(r["eq31_g"])
    peak = table.transient_peak / G0
    assert peak.shape == (21,)
