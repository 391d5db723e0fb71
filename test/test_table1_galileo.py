"""The paper's Table 1 property on the shipped Galileo example.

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


def test_rows_are_typed_mappings_and_round_trip_through_key_values(table):
    """A Row reads like the dict rows did (same keys, same order) and its KeyValue texts give it back exactly."""
    from gmss_ros.dynamics.monitor import Row

    keys = ["node", "dof", "label", "transient_g", "bound_g", "ratio", "eq31_g", "eq32_g"]
    for r, d in zip(table.rows, table.to_data()):
        assert isinstance(r, Row) and list(r) == keys and list(d) == keys
        assert r == d and r["bound_g"] == r.bound_g and r.get("nope") is None and "ratio" in r
        assert r.ratio == r.bound_g / r.transient_g
        kv = r.to_key_values()
        assert [k for k, _ in kv] == keys and all(isinstance(v, str) for _, v in kv)
        back = Row.from_key_values(kv + [("state", "final")])  # extra keys (the node's) are ignored
        assert back == r and back.node == r.node and type(back.node) is int
        assert Row.from_key_values(dict(kv)) == r
    # labels that are not n<node>_d<dof>: node and dof are None, written as empty texts
    odd = Row(node=None, dof=None, label="tip", transient_g=0.5, bound_g=0.75, ratio=1.5, eq31_g=0.75, eq32_g=0.6)
    assert dict(odd.to_key_values())["node"] == ""
    assert Row.from_key_values(odd.to_key_values()) == odd
    with pytest.raises(ValueError, match="bound_g"):
        Row.from_key_values([(k, v) for k, v in odd.to_key_values() if k != "bound_g"])
    with pytest.raises(ValueError, match="key values"):
        Row.from_key_values({**dict(odd.to_key_values()), "ratio": "1.5 g"})
    # the table still formats plain dict rows (rows read back from a ROS summary)
    from gmss_ros.dynamics.table1 import Table1

    assert Table1(rows=table.to_data(), bounds=None, transient_peak=None).format() == table.format()
