"""The validation campaign's laboratory (bench.validation.lab) and the package's status lookup
(gmss_ros.dynamics.validation_status) against independent truth.

- the generated pairs are physically consistent: the SC mass seen by a rigid interface motion (Eq. 7 from m_ii)
  equals the sum of the nodal masses and the requested fraction of the LV mass; the interface is indeterminate
  (rank k_ii = Ī - 6) or determinate (k_ii = 0) as the family says; the LV's rigid mass is its nodal mass;
- the campaign's "exact coupled transient" equals a directly assembled physical model stepped in physical
  coordinates (fe_models.solve_physical), accelerations, interface forces and member loads;
- the statistics (fractions, quantiles, large/small split, envelope over events) on hand-made records;
- :func:`output_status` on a summary file written from hand-made records.
"""
import json

import numpy as np
import pytest

import fe_models as fm
from bench.validation import lab as V
from gmss_ros.dynamics import Spacecraft
from gmss_ros.dynamics import validation_status as VS
from gmss_ros.dynamics.coupling import couple
from ros_helpers import bench_module

pytestmark = pytest.mark.numerics

DT = 1.0 / 2000.0


@pytest.mark.parametrize("family,n_modes,rank", [("truss", 12, 3), ("truss", 6, 1), ("beam_legs", 12, 3),
                                                ("beam_stick", 12, 0), ("truss", 60, 3)])
def test_pairs_are_physically_consistent(family, n_modes, rank):
    """rank: of k_ii, the degree of indeterminacy of the interface (Ī - 6 for a redundant adapter ring; the
    6-mode tripods have 7 bars on 6 interior DOFs: 1; a single 6-DOF node: 0)."""
    ratio = 0.07
    pair = V.make_pair(11, family, n_modes, ratio)
    sc, lv, ph = pair.sc, pair.lv, pair.physical
    assert sc.n_modes == n_modes
    m_AA = sc.rigid_mass()
    total = ph["sc_node_mass"]  # sum of the x-translation nodal masses of the physical SC
    np.testing.assert_allclose(np.diag(m_AA)[:3], total, rtol=1e-9)
    np.testing.assert_allclose(total, ratio * pair.meta["lv_mass"], rtol=1e-9)
    np.testing.assert_allclose(np.diag(lv.modal_mass)[:3], pair.meta["lv_mass"], rtol=1e-9)
    lam = np.linalg.eigvalsh(sc.k_ii)
    big = np.abs(lam) > 1e-8 * np.abs(ph["sc_K"]).max()
    assert int(big.sum()) == rank
    # the LV modal model is the physical LV: all modes, mass-normalised elastic shapes
    Phi = ph["lv_phi"]
    np.testing.assert_allclose(Phi[:, 6:].T @ ph["lv_M"] @ Phi[:, 6:], np.eye(Phi.shape[1] - 6), atol=1e-9)
    f1 = lv.omega[6] / (2 * np.pi)
    assert 2.0 <= f1 <= 8.0
    assert 8.0 * 0.999 <= sc.frequencies_hz[0] <= 50.0 * 1.001


def test_a_tall_determinate_stick_is_accepted_with_k_ii_zero():
    """The campaign's one redrawn model (20 stacked beams on one 6-DOF node): its Guyan k_ii is pure round-off of
    either sign (-0.82..0.86) and was refused as not positive semi-definite.  A determinate interface has k_ii = 0
    (its interface modes are rigid-body motions), and the model's rigid mass is its nodal mass."""
    ratio = 0.05671729442216158
    pair = V.make_pair(1742921264, "beam_stick", 120, ratio)
    sc, ph = pair.sc, pair.physical
    assert sc.n_interface == 6 and sc.n_modes == 120
    # zero up to round-off of the physical stiffness (as test_spacecraft's determinate case); exact zeros when the
    # cleaning ran, but whether it has to run depends on the CPU's round-off
    assert np.abs(sc.k_ii).max() <= 1e-9 * np.abs(ph["sc_K"]).max()
    np.testing.assert_allclose(np.diag(sc.rigid_mass())[:3], ph["sc_node_mass"], rtol=1e-9)
    np.testing.assert_allclose(ph["sc_node_mass"], ratio * pair.meta["lv_mass"], rtol=1e-9)
    # a genuinely indefinite k_ii is still refused
    with pytest.raises(ValueError, match="k_ii: not positive semi-definite"):
        Spacecraft.from_craig_bampton(m_ii=sc.m_ii, m_is=sc.m_is, k_ii=np.diag([-1.0, 1, 1, 1, 1, 1]),
                                        omega_s=sc.omega_s, zeta_s=sc.zeta_s)


@pytest.mark.parametrize("family,n_modes", [("truss", 12), ("beam_stick", 12), ("shell", 30), ("appendage", 18)])
def test_campaign_transient_is_the_physical_model(family, n_modes):
    pair = V.make_pair(5, family, n_modes, 0.15)
    ph = pair.physical
    rng = np.random.default_rng(3)
    F_J = V.make_event(rng, "step", pair, DT, 0.4)
    rec = V.run_pair(pair, [("step", F_J)], DT, payloads=("unloaded",))[0]
    # directly assembled physical model: SC interface DOFs shared with the LV's, damping equivalent to the modal one
    Phi = ph["lv_phi"]
    lv_C = fm.modal_to_physical(Phi, pair.lv.damping)
    sc_C = fm.equivalent_sc_damping(ph["sc_M"], ph["sc_K"], ph["sc_interface"], 0.01)
    asm = fm.assemble(ph["lv_M"], ph["lv_K"], [(ph["sc_M"], ph["sc_K"], sc_C, ph["sc_interface"],
                                                ph["lv_interface"])], lv_C=lv_C)
    x, v, a = fm.solve_physical(asm.M, asm.C, asm.K, F_J, DT, input_dofs=ph["lv_force"])
    mp = asm.sc_map[0]
    acc = np.abs(a[:, mp]).max(axis=0)
    members = np.abs(x[:, mp] @ ph["sc_members"].T).max(axis=0)
    # interface force on the SC: its elastic + damping force at the (massless) interface DOFs
    iface = ph["sc_interface"]
    f_if = np.abs(x[:, mp] @ ph["sc_K"][iface].T + v[:, mp] @ sc_C[iface].T).max(axis=0)
    for got, want in ((rec["transient"]["acceleration"], acc), (rec["transient"]["member_load"], members),
                      (rec["transient"]["interface_force"], f_if)):
        assert np.abs(got - want).max() < 1e-6 * want.max()


def _pair_stub():
    """A Pair with 4 accelerations (one rotational), 2 interface forces, 3 members; no models needed."""
    return V.Pair("truss", 0, None, None, None, {"n_modes": 6},
                  groups={"acceleration": np.array(["m/s2", "m/s2", "m/s2", "rad/s2"], dtype=object),
                          "interface_force": np.array(["N", "N"], dtype=object),
                          "member_load": np.array(["N", "N", "N"], dtype=object)},
                  classes={"acceleration": np.array(["interface", "interior", "interior", "interior"], dtype=object),
                           "interface_force": np.array(["interface_force"] * 2, dtype=object),
                           "member_load": np.array(["interior", "interface_adjacent", "interior"], dtype=object)})


def _record(event, tr_acc, b_acc):
    one = {"acceleration": np.asarray(tr_acc, float), "interface_force": np.array([1.0, 1.0]),
           "member_load": np.array([1.0, 1.0, 1.0])}
    bnd = {"acceleration": {"eq31": np.asarray(b_acc, float)},
           "interface_force": {"eq33": np.array([2.0, 0.5]), "eq34": np.array([2.0, 2.0])},
           "member_load": {"eq33": np.array([1.0, 0.1, 3.0]), "eq34": np.array([1.0, 1.0, 1.0])}}
    return {"event": event, "transient": one, "bound": {"unloaded": bnd}}


def test_collector_statistics_on_known_ratios():
    coll = V.Collector()
    # acceleration transients 10, 4, 6 (+ a rotational one that is ignored); bounds give ratios 1.2, 0.5, 2.0
    recs = [_record("step", [10.0, 4.0, 6.0, 99.0], [12.0, 2.0, 12.0, 0.0]),
            _record("step", [5.0, 8.0, 6.0, 99.0], [6.0, 8.0, 3.0, 0.0])]
    coll.add(_pair_stub(), recs)
    s = coll.summary()
    assert s["cases"] == 2 and s["pairs"] == 1
    agg = {(a["kind"], a["rule"]): a for a in s["aggregate"]}
    acc = agg[("acceleration", "eq31")]
    # six translational values: ratios 1.2, 0.5, 2.0 | 1.2, 1.0, 0.5 -> 4 of 6 bounded
    assert acc["all"]["n"] == 6
    assert acc["all"]["bounded"] == pytest.approx(4 / 6)
    assert acc["all"]["min"] == pytest.approx(0.5) and acc["all"]["max"] == pytest.approx(2.0)
    # large (>= 50 % of the case's largest): case 1: 10, 6 (4 < 5 is small); case 2: 5, 8, 6 -> 5 large values
    assert acc["large"]["n"] == 5 and acc["small"]["n"] == 1
    assert acc["small"]["min"] == pytest.approx(0.5)
    # envelope over the two step events: transient max (10, 8, 6), bound max (12, 8, 12): ratios 1.2, 1.0, 2.0
    env = acc["envelope_large"]
    assert env["n"] == 3 and env["bounded"] == 1.0 and env["median"] == pytest.approx(1.2)
    assert agg[("interface_force", "eq33")]["all"]["bounded"] == pytest.approx(0.5)
    assert agg[("member_load", "eq33")]["all"]["bounded"] == pytest.approx(4 / 6)
    worst = {(w["kind"], w["rule"]): w for w in s["worst"]}
    assert worst[("member_load", "eq33")]["ratio"] == pytest.approx(0.1)
    assert worst[("member_load", "eq33")]["class"] == "interface_adjacent"
    status = V.status_table(s)["unloaded"]
    assert status["eq33"]["member_load"]["interface_adjacent"]["status"] == VS.STATUS_ESTIMATE
    assert status["eq33"]["member_load"]["interior"]["status"] == VS.STATUS_BOUND
    assert status["eq34"]["member_load"]["interface_adjacent"]["status"] == VS.STATUS_BOUND


def test_output_status_reads_the_summary(tmp_path):
    coll = V.Collector()
    coll.add(_pair_stub(), [_record("sine", [1.0, 1.0, 1.0, 1.0], [2.0, 2.0, 2.0, 2.0])])
    summary = coll.summary()
    path = tmp_path / "v.json"
    path.write_text(json.dumps(V.to_jsonable({"status": V.status_table(summary)})))
    assert VS.output_status("acceleration", "interior", path=path) == VS.STATUS_BOUND
    assert VS.output_status("acceleration", path=path) == VS.STATUS_BOUND
    assert VS.output_status("member_load", "interface_adjacent", path=path) == VS.STATUS_ESTIMATE
    assert VS.output_status("member_load", path=path) == VS.STATUS_ESTIMATE  # worst class of the kind
    assert VS.output_status("member_load", "interface_adjacent", rule="eq34", path=path) == VS.STATUS_BOUND
    assert VS.output_status("interface_force", path=path) == VS.STATUS_ESTIMATE  # eq33: one of two bounded
    # not validated: another payload, an unknown class, no file at all
    assert VS.output_status("acceleration", "interior", payload="rigid", path=path) == VS.STATUS_ESTIMATE
    assert VS.output_status("acceleration", "nowhere", path=path) == VS.STATUS_ESTIMATE
    assert VS.output_status("acceleration", path=tmp_path / "missing.json") == VS.STATUS_ESTIMATE
    with pytest.raises(ValueError, match="kind: must be one of"):
        VS.output_status("stress", path=path)


def test_shipped_summary_is_readable():
    """The package's summary (written by bench/validate.py --ship) has a status for every kind and payload."""
    data = json.loads(VS.SUMMARY_PATH.read_text())
    assert data["cases"] >= 500
    for payload in ("unloaded", "interface_mass", "rigid"):
        for kind in VS.KINDS:
            for rule in VS.RULES[kind]:
                classes = data["status"][payload][rule][kind]
                assert classes and all(c["status"] in (VS.STATUS_BOUND, VS.STATUS_ESTIMATE) for c in classes.values())


def test_events_are_seeded_and_start_at_rest():
    pair = V.make_pair(2, "beam_stick", 6, 0.05)
    for kind in V.EVENT_FAMILIES:
        a = V.make_event(np.random.default_rng(9), kind, pair, DT, 0.5)
        b = V.make_event(np.random.default_rng(9), kind, pair, DT, 0.5)
        assert a.shape == (1001, 4) and np.array_equal(a, b)
        assert not np.any(a[0]) and np.abs(a).max() > 0
    with pytest.raises(ValueError, match="kind: must be one of"):
        V.make_event(np.random.default_rng(0), "shock", pair, DT, 0.5)
    assert couple(pair.lv, pair.sc).n_dof == pair.lv.n_modes + 6


def _fe_truss_sc():
    """fe_models' truss SC with its interface geometry (the classes are decided from the model)."""
    lv = fm.lv_truss()
    sc_fe = fm.sc_truss(lv)
    iface = sc_fe.info["interface"]
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, iface, member_coefficients=fm.bar_force_matrix(sc_fe),
                                  interface_coords=sc_fe.coords[sc_fe.dof_node[iface]],
                                  interface_components=sc_fe.dof_comp[iface])
    return sc_fe, sc


def _member_class(element):
    k = len(set(element) & {0, 1, 2})
    return "interface_spanning" if k == 2 else ("interface_adjacent" if k == 1 else "interior")


def test_output_classes_of_a_physical_spacecraft(tmp_path):
    """Interface DOFs and members touching one / two interface nodes, found from phi_ai/phi_as/C_ba and the
    interface geometry alone (fe_models truss SC); statuses looked up per class."""
    sc_fe, sc = _fe_truss_sc()
    cls = VS.output_classes(sc)
    want_acc = np.array(["interface" if d in set(sc_fe.info["interface"]) else "interior"
                         for d in range(sc_fe.n_dof)], dtype=object)
    assert list(cls["acceleration"]) == list(want_acc)
    want_mem = [_member_class(e) for e in sc_fe.elements]
    assert list(cls["member_load"]) == want_mem
    assert list(cls["interface_force"]) == ["interface_force"] * 9
    rot = np.zeros(sc_fe.n_dof, bool)
    rot[[0, 5]] = True  # pretend two outputs are angular: not validated
    assert list(VS.output_classes(sc, rot)["acceleration"][[0, 5]]) == ["rotational", "rotational"]
    coll = V.Collector()
    coll.add(_pair_stub(), [_record("sine", [1.0, 1.0, 1.0, 1.0], [2.0, 2.0, 2.0, 2.0])])
    path = tmp_path / "v.json"
    path.write_text(json.dumps(V.to_jsonable({"status": V.status_table(coll.summary())})))
    st = VS.spacecraft_status(sc, path=path)
    assert st["acceleration"] == [VS.STATUS_BOUND] * sc_fe.n_dof
    # the stub validated interior and interface-adjacent members only: a spanning member is an estimate
    assert st["member_load"] == [VS.STATUS_BOUND if c == "interior" else VS.STATUS_ESTIMATE for c in want_mem]
    assert st["interface_force"] == [VS.STATUS_ESTIMATE] * 9
    st_rot = VS.spacecraft_status(sc, rotational=rot, path=path)["acceleration"]
    assert st_rot[0] == st_rot[5] == VS.STATUS_ESTIMATE and st_rot[1] == VS.STATUS_BOUND


def test_node_validation_status_follows_the_design_rule():
    """The bounds node's per-output statuses (nodes.messages.validation_status) are looked up under the rule it runs
    with, accelerations and loads alike; compared with the shipped summary read directly."""
    from gmss_ros.nodes.messages import validation_status

    sc_fe, sc = _fe_truss_sc()
    iface = set(sc_fe.info["interface"])
    table = json.loads(VS.SUMMARY_PATH.read_text())["status"]["unloaded"]
    load_rule = {"eq31": "eq34", "eq32": "eq33", "max": "max", "min": "min"}
    seen = set()
    for rule in ("eq31", "eq32", "max", "min"):
        st = validation_status(sc, "unloaded", rule)
        acc = table[rule]["acceleration"]
        for d, (label, got) in enumerate(st["acceleration"].items()):
            assert got == acc["interface" if d in iface else "interior"]["status"], (rule, label)
        seen.add(tuple(st["acceleration"].values()))
        want_if = table[load_rule[rule]]["interface_force"]["interface_force"]["status"]
        assert list(st["interface_force"].values()) == [want_if] * 9
        mem = table[load_rule[rule]]["member_load"]
        want_mem = [mem[_member_class(e)]["status"] for e in sc_fe.elements]
        assert list(st["member_load"].values()) == want_mem
    # the shipped validation tells the rules apart: interior accelerations bounded with eq31/max, not with eq32/min
    assert len(seen) == 2




def _frontier_pair(n):
    return V.Pair("truss", 0, None, None, None, {"n_modes": 6, "mass_ratio": 0.1, "determinate": False},
                  groups={"acceleration": np.array(["m/s2"] * n, dtype=object),
                          "interface_force": np.array(["N"] * 2, dtype=object),
                          "member_load": np.array(["N"] * 2, dtype=object)},
                  classes={"acceleration": np.array(["interior" if k % 2 else "interface" for k in range(1, n + 1)],
                                                    dtype=object),
                           "interface_force": np.array(["interface_force"] * 2, dtype=object),
                           "member_load": np.array(["interior"] * 2, dtype=object)})


def test_calibration_frontier_on_known_ratios(tmp_path):
    """bench/validation_frontier.py: the calibration factor and medians worked out by hand, and its raw figures
    equal the Collector's on the same records (two implementations of the large-value and envelope rules)."""
    VB = bench_module("validate")
    F = bench_module("validation_frontier")
    n = 100
    k = np.arange(1, n + 1, dtype=float)
    one = {"acceleration": np.ones(n), "interface_force": np.ones(2), "member_load": np.ones(2)}

    def bounds(scale):
        return {"acceleration": {"eq31": scale * k / 50.0},
                "interface_force": {"eq33": np.array([1.0, 2.0]), "eq34": np.array([1.0, 2.0])},
                "member_load": {"eq33": np.array([1.0, 2.0]), "eq34": np.array([1.0, 2.0])}}
    # ratios k/50 (unloaded), 2 k/50 (rigid), 3 k/50 (interface mass); every transient 1 (all large);
    # the second event of the family is half as large everywhere, so the envelope is the first event
    rec = {"event": "step", "transient": one,
           "bound": {"unloaded": bounds(1.0), "rigid": bounds(2.0), "interface_mass": bounds(3.0)}}
    half = {"event": "step", "transient": {kk: 0.5 * v for kk, v in one.items()},
            "bound": {p: {kk: {r: 0.5 * b for r, b in v.items()} for kk, v in bk.items()}
                      for p, bk in rec["bound"].items()}}
    pair = _frontier_pair(n)
    cols = VB.output_arrays(pair, [rec, half], 0)
    np.savez_compressed(tmp_path / "outputs.npz", **{kk: np.concatenate(v) for kk, v in cols.items()})
    rows = F.frontier(F.load(tmp_path))
    get = {(r["kind"], r["rule"], r["estimator"], r["calibration"]): r for r in rows}
    u = get[("acceleration", "eq31", "unloaded", "uniform")]
    # k/50 >= 1 for k = 50..100: 51 of 100; 99 % allows one value below 1: c = 1 / (2/50) = 25
    assert u["bounded"] == pytest.approx(0.51)
    assert u["c_req"] == pytest.approx(25.0)
    assert u["bounded_cal"] == pytest.approx(0.99)
    assert u["median_large"] == pytest.approx(1.01) and u["median_envelope"] == pytest.approx(1.01)
    assert u["median_large_cal"] == pytest.approx(25.25)
    # a uniform rescaling cannot change the calibrated median: rigid (2x) needs c = 12.5 and lands on 25.25 too
    rg = get[("acceleration", "eq31", "rigid", "uniform")]
    assert rg["c_req"] == pytest.approx(12.5) and rg["median_large_cal"] == pytest.approx(25.25)
    # combinations: max(unloaded, rigid) is rigid; the geometric mean is sqrt(2) k/50
    assert get[("acceleration", "eq31", "max(unloaded, rigid)", "uniform")]["c_req"] == pytest.approx(12.5)
    assert get[("acceleration", "eq31", "geomean(unloaded, rigid)", "uniform")]["c_req"] == pytest.approx(
        25.0 / np.sqrt(2.0))
    # per class (50 each, 99 % of 50 = all): odd k (interior) min 1/50 -> c 50 -> ratios k;
    # even k (interface) min 2/50 -> c 25 -> ratios k/2 = 1..50; median of {1, 3, .., 99} U {1, .., 50} = 33.5
    pc = get[("acceleration", "eq31", "unloaded", "per class")]
    assert pc["c_req"] == pytest.approx({"truss/interior": 50.0, "truss/interface": 25.0})
    assert pc["median_large_cal"] == pytest.approx(33.5) and pc["bounded_cal"] == 1.0
    # the same records through the Collector: bounded fraction, median on large values, envelope median
    coll = V.Collector()
    coll.add(pair, [rec, half])
    agg = {(a["payload"], a["kind"], a["rule"]): a for a in coll.summary()["aggregate"]}
    for (kind, rule, est, cal), r in get.items():
        if est in F.PAYLOADS and cal == "uniform":
            a = agg[(est, kind, rule)]
            assert r["bounded"] == pytest.approx(a["all"]["bounded"])
            assert r["median_large"] == pytest.approx(a["large"]["median"])
            assert r["median_envelope"] == pytest.approx(a["envelope_large"]["median"])
