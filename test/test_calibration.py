"""Calibrated design values: the factor rule on hand-worked numbers, the calibration file's round trip,
the output classes decided from directly assembled models, ``coverage=None`` leaving every row as it was, the
level rule with a coverage, and a seeded miniature campaign end to end (validate -> calibrate -> table1).
"""
import json
import math

import numpy as np
import pytest

import fe_models as fm
from bench.validation import calibration as C
from gmss_ros.dynamics import Spacecraft
from gmss_ros.dynamics import calibration as CAL
from gmss_ros.dynamics import validation_status as VS
from gmss_ros.dynamics.monitor import Row, LoadRow, output_level
from gmss_ros.dynamics.options import BoundOptions
from ros_helpers import bench_module

pytestmark = pytest.mark.numerics


def _fam(n_low, low, n_high=None, high=2.0, n=100):
    """n ratios: n_low at ``low``, the rest at ``high``."""
    return np.array([low] * n_low + [high] * (n - n_low))


# ------------------------------------------------------------------ the factor rule, worked by hand
def test_required_factor_and_coverage_by_hand():
    r = _fam(6, 0.5)  # 6 of 100 at 0.5, 94 at 2
    # 95 %: at most floor(0.05 * 100) = 5 values may stay below 1; the 6th smallest (0.5) must be covered: c = 2
    assert C.required_factor(r, 0.95) == pytest.approx(2.0)
    # 93 %: 7 may stay below: the 8th smallest is 2.0: c = 0.5
    assert C.required_factor(r, 0.93) == pytest.approx(0.5)
    assert C.coverage(r, 0.5) == pytest.approx(0.94) and C.coverage(r, 2.0) == 1.0
    assert C.coverage(r, 1.999) == pytest.approx(0.94)


def test_rule_r1_passes_when_every_held_out_family_is_within_two_points():
    """F1: 2 of 100 at 0.5; F2: the same; F3: 6 of 100 at 0.25 (98 / 98 / 94 at 2.0).  R1 of any two families is
    0.5 (pooled 95 % and each family's 93 % factor are 0.5), which covers 98 %, 98 % and 94 % (>= 93 %) of the
    family held out: calibrated with R1 of all three, 0.5; in sample 290 / 300."""
    r = np.concatenate([_fam(2, 0.5), _fam(2, 0.5), _fam(6, 0.25)])
    fam = np.repeat(["truss", "beam_legs", "shell"], 100)
    e = C.calibrate_class(r, fam, 0.95)
    assert e["status"] == C.STATUS_CALIBRATED and e["rule"] == "R1"
    assert e["factor"] == pytest.approx(0.5)
    assert e["fold_factor"] == pytest.approx({"truss": 0.5, "beam_legs": 0.5, "shell": 0.5})
    assert e["held_out"] == pytest.approx({"truss": 0.98, "beam_legs": 0.98, "shell": 0.94})
    assert e["in_sample"] == pytest.approx(290 / 300)
    # the margin left on the (all large) values: 0.5 x {0.25, 0.5, 2}: median 1.0
    assert e["median_margin"] == pytest.approx(1.0)


def test_rule_escalates_to_r2_then_reports_it():
    """F1: 6 of 100 at 0.5 (needs 2 for 95 %, 0.5 for 93 %); F2: all at 2 (0.5); F3: 8 of 100 at 0.5.

    R1 without F3: pooled 95 % of F1+F2 (6 of 200 low) is 0.5, each family's 93 % factor 0.5: F3 covered 92 %
    < 93 %: R1 fails.  R2 (every training family at 95 %) = 2 in every fold (F1 or F3 is in it): 100 % held out.
    Factor R2 of all = 2; the values 0.5 -> 1.0 (14) and 2 -> 4 (286): median margin 4."""
    r = np.concatenate([_fam(6, 0.5), _fam(0, 0.5), _fam(8, 0.5)])
    fam = np.repeat(["truss", "beam_legs", "shell"], 100)
    det = np.repeat([False, True, False], 100)
    e = C.calibrate_class(r, fam, 0.95, determinate=det)
    assert e["tried"][0] == {"rule": "R1", "held_out_min": pytest.approx(0.92)}
    assert e["status"] == C.STATUS_CALIBRATED and e["rule"] == "R2"
    assert e["factor"] == pytest.approx(2.0) and e["in_sample"] == 1.0
    assert e["held_out"] == pytest.approx({"truss": 1.0, "beam_legs": 1.0, "shell": 1.0})
    assert e["median_margin"] == pytest.approx(4.0)
    # grouping folds with the rule used (R2): the determinate pairs (F2) from F1 + F3: factor 2, covered 100 %;
    # the indeterminate ones (F1, F3) from F2 alone: factor 0.5, covered (94 + 92) / 200
    assert e["group_factor"] == pytest.approx({"determinate": 2.0, "indeterminate": 0.5})
    assert e["held_out_groups"] == pytest.approx({"determinate": 1.0, "indeterminate": 0.93})


def test_rule_tries_the_higher_coverage_then_gives_no_calibrated_value():
    """F3 has 10 of 100 at 0.25.  For 95 %: R1 and R2 of F1 + F2 (2 of 100 at 0.5 each) are 0.5; the 99 % rules
    are 2 (R1: pooled 99 % of 200 covers the 0.5s; R2: each family's 99 %); all cover only the 90 % of F3 that sit
    at 2: 90 % < 93 % -> no calibrated value, the reason naming F3."""
    r = np.concatenate([_fam(2, 0.5), _fam(2, 0.5), _fam(10, 0.25)])
    fam = np.repeat(["truss", "beam_legs", "shell"], 100)
    e = C.calibrate_class(r, fam, 0.95)
    assert [t["rule"] for t in e["tried"]] == ["R1", "R2", "R1 at 99%", "R2 at 99%"]
    assert [t["held_out_min"] for t in e["tried"]] == pytest.approx([0.90] * 4)
    assert e["status"] == C.STATUS_NONE and e["factor"] is None and e["in_sample"] is None
    assert "shell" in e["reason"] and "90.0%" in e["reason"]
    # the 99 % target has no higher rung: R1, R2 only
    assert [t["rule"] for t in C.calibrate_class(r, fam, 0.99)["tried"]] == ["R1", "R2"]


def test_a_factor_calibrated_for_99_percent_is_used_for_95_when_it_carries():
    """F1, F2: 2 of 100 at 0.3; F3: 8 of 100 at 0.3 (the rest at 2).  For 95 %, F3 held out: the 95 % rules of
    F1 + F2 give 0.5 (pooled: 10 of 200 may stay below, the 11th smallest is 2; each family's 93 %: 0.5), which
    covers 92 % of F3 < 93 %.  The 99 % R1 of F1 + F2: pooled 99 % (2 of 200 may stay; 4 sit at 0.3) needs
    1/0.3, each family's 97 % needs 0.5: 1/0.3 covers all of F3.  F1 held out: F2 + F3 pooled 99 % (10 at 0.3)
    and F3's 97 % need 1/0.3: all of F1.  So 'R1 at 99%', factor R1 at 99 % of all: pooled 300, 12 at 0.3,
    3 may stay: 1/0.3."""
    r = np.concatenate([_fam(2, 0.3), _fam(2, 0.3), _fam(8, 0.3)])
    fam = np.repeat(["truss", "beam_legs", "shell"], 100)
    e = C.calibrate_class(r, fam, 0.95)
    assert [t["rule"] for t in e["tried"]] == ["R1", "R2", "R1 at 99%"]
    assert e["tried"][0]["held_out_min"] == pytest.approx(0.92)
    assert e["rule"] == "R1 at 99%" and e["status"] == C.STATUS_CALIBRATED
    assert e["held_out"] == pytest.approx({"truss": 1.0, "beam_legs": 1.0, "shell": 1.0})
    assert e["factor"] == pytest.approx(1 / 0.3) and e["in_sample"] == 1.0


def test_one_family_gives_no_calibrated_value():
    e = C.calibrate_class(_fam(1, 0.5), np.repeat(["truss"], 100), 0.99)
    assert e["status"] == C.STATUS_NONE and "1 model family only" in e["reason"]


# ------------------------------------------------------------------ the file and its reader
def _mini_outputs():
    """An outputs.npz-like dict: one kind/class, three families as in test_rule_escalates_to_r2_then_reports_it."""
    r = np.concatenate([_fam(6, 0.5), _fam(0, 0.5), _fam(8, 0.5)])
    n = r.size
    d = {"kind": np.array(["acceleration"] * n), "class": np.array(["interior"] * n),
         "family": np.repeat(["truss", "beam_legs", "shell"], 100), "large": np.ones(n, bool),
         "determinate": np.repeat([False, True, False], 100), "transient": np.ones(n)}
    for p in ("unloaded",):
        for rule in ("eq31", "eq32", "max", "min", "eq33", "eq34"):
            d[f"bound/{p}/{rule}"] = r.copy()
    return d


def test_calibration_file_round_trip(tmp_path):
    cal = C.build_file(_mini_outputs(), {"seed": 7, "command": "validate.py --x", "cases": 300, "pairs": 3},
                       "calibrate.py run")
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(cal))
    data = CAL.load_calibration(path)
    assert data["format_version"] == CAL.FORMAT_VERSION == C.FORMAT_VERSION
    assert data["validation"]["seed"] == 7 and data["targets"] == [0.95, 0.99]
    c = CAL.lookup("acceleration", "interior", coverage=0.95, path=path)
    assert c.factor == pytest.approx(2.0) and c.calibrated and c.value(1.5) == pytest.approx(3.0)
    assert "x2 for 95% coverage of interior accelerations (unloaded, eq31" in c.basis and "seed 7" in c.basis
    assert c.held_out_min == 1.0
    # a class, payload or kind not in the file, an angular output: no calibrated value, and it says why
    for kind, cls, payload in (("acceleration", "interface", "unloaded"), ("acceleration", "interior", "rigid"),
                               ("acceleration", "rotational", "unloaded")):
        miss = CAL.lookup(kind, cls, coverage=0.99, payload=payload, path=path)
        assert miss.factor is None and miss.value(1.0) is None and miss.basis.startswith("no calibrated value")
    assert "not validated" in CAL.lookup("acceleration", "rotational", coverage=0.99, path=path).basis
    # a wrong version / a missing file / not JSON: one line naming the file and the field
    bad = dict(cal, format_version=99)
    (tmp_path / "v.json").write_text(json.dumps(bad))
    with pytest.raises(ValueError, match=r"v\.json: field 'format_version': expected 1, got 99"):
        CAL.load_calibration(tmp_path / "v.json")
    with pytest.raises(ValueError, match="calibration file not found"):
        CAL.load_calibration(tmp_path / "none.json")
    (tmp_path / "t.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a readable calibration file"):
        CAL.load_calibration(tmp_path / "t.json")


def test_the_shipped_calibration_is_complete_and_consistent():
    """Every payload x rule x class the campaign validated has both coverages; a factor has held-out coverage
    within 2 points of its target on every family; 'no calibrated value' has a reason."""
    data = CAL.load_calibration()
    assert data["validation"]["cases"] >= 1000 and set(data["targets"]) == set(CAL.COVERAGES)
    assert len(data["validation"]["families"]) == 5
    for payload, rules in data["factors"].items():
        assert set(rules) == {"eq31", "eq32", "max", "min"}
        for rule, kinds in rules.items():
            assert set(kinds) == set(VS.KINDS)
            for kind, classes in kinds.items():
                for cls, entry in classes.items():
                    assert set(entry) == {"0.95", "0.99"}
                    for p, e in entry.items():
                        if e["factor"] is None:
                            assert e["status"] == C.STATUS_NONE and e["reason"]
                        else:
                            assert min(e["held_out"].values()) >= float(p) - C.TOLERANCE - 1e-12
                            assert e["in_sample"] >= float(p) - 1e-12
                            assert len(e["held_out"]) >= 2


def test_docs_table_is_the_shipped_calibration():
    """docs/validation.md's generated calibration section is the one bench/calibrate.py writes from the shipped
    file (a regenerated file without the docs is caught)."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "validation.md").read_text()
    want = C.doc_section(CAL.load_calibration())
    assert want in doc


# ------------------------------------------------------------------ classes from directly assembled models
def _truss_sc(geometry=True):
    lv = fm.lv_truss()
    sc_fe = fm.sc_truss(lv)
    iface = sc_fe.info["interface"]
    kw = dict(interface_coords=sc_fe.coords[sc_fe.dof_node[iface]], interface_components=sc_fe.dof_comp[iface]) \
        if geometry else {}
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, iface, member_coefficients=fm.bar_force_matrix(sc_fe), **kw)
    return sc_fe, sc


def test_classes_of_a_truss_decided_from_the_model():
    """fe_models' truss SC (adapter ring between the 3 interface nodes, struts, inner ring, apex): the ring bars
    span two interface nodes, the struts touch one, the others none; every DOF is a translation."""
    sc_fe, sc = _truss_sc()
    cls = VS.output_classes(sc)
    iface = set(sc_fe.info["interface"])
    assert list(cls["acceleration"]) == ["interface" if d in iface else "interior" for d in range(sc_fe.n_dof)]
    want = []
    for a, b in sc_fe.elements:
        k = len({a, b} & {0, 1, 2})
        want.append("interface_spanning" if k == 2 else ("interface_adjacent" if k == 1 else "interior"))
    assert list(cls["member_load"]) == want and want.count("interface_spanning") == 3
    assert list(VS.interface_nodes_touched(sc)) == [len({a, b} & {0, 1, 2}) for a, b in sc_fe.elements]
    # without interface geometry neither the translations nor the interface nodes can be told
    _, bare = _truss_sc(geometry=False)
    cb = VS.output_classes(bare)
    assert set(cb["acceleration"]) == {"unclassified"}
    assert list(cb["member_load"]) == ["interior" if w == "interior" else "unclassified" for w in want]


def test_the_estimate_marks_of_a_model_without_interface_geometry_stay_as_they_were():
    """The marks of the bounds node (coverage off) keep the former rule without interface geometry: interface /
    interior by the phi rows, rotations by label; only the calibration needs the geometry (unclassified)."""
    sc_fe, bare = _truss_sc(geometry=False)
    iface = set(sc_fe.info["interface"])
    loose = VS.output_classes(bare, strict=False)["acceleration"]
    assert list(loose) == ["interface" if d in iface else "interior" for d in range(sc_fe.n_dof)]
    st = VS.spacecraft_status(bare, rules={"acceleration": "eq31"})["acceleration"]
    table = json.loads(VS.SUMMARY_PATH.read_text())["status"]["unloaded"]["eq31"]["acceleration"]
    assert st == [table["interface" if d in iface else "interior"]["status"] for d in range(sc_fe.n_dof)]
    assert VS.STATUS_BOUND in st  # the interior DOFs are validated bounds, as before
    rot = np.zeros(sc_fe.n_dof, bool)
    rot[0] = True
    assert VS.output_classes(bare, rot, strict=False)["acceleration"][0] == "rotational"


def test_rotations_are_told_from_the_model_not_the_labels():
    """fe_models' determinate frame SC (6 DOFs per node): its rotations are 'rotational' whatever they are named;
    a relabelled model (rotations named like translations) gets the same classes."""
    lv = fm.lv_stick()
    sc_fe = fm.sc_stick(lv)
    iface = sc_fe.info["interface"]
    geo = dict(interface_coords=sc_fe.coords[sc_fe.dof_node[iface]], interface_components=sc_fe.dof_comp[iface])
    labels = [f"p{k}_d1" for k in range(sc_fe.n_dof)]  # every label looks like a translation
    sc = Spacecraft.from_physical(sc_fe.M, sc_fe.K, iface, labels=labels, **geo)
    cls = VS.output_classes(sc)["acceleration"]
    want = ["rotational" if c >= 3 else ("interface" if d in set(iface) else "interior")
            for d, c in enumerate(sc_fe.dof_comp)]
    assert list(cls) == want
    kinds = VS.output_kinds(sc)
    assert list(kinds) == ["rotation" if c >= 3 else "translation" for c in sc_fe.dof_comp]


def test_an_output_that_is_neither_a_translation_nor_a_rotation_is_unclassified():
    """A Craig-Bampton model whose outputs are the interface DOFs and one relative displacement (the difference of
    two interface x DOFs): the difference does not move under a rigid translation and turns under no rotation."""
    sc_fe, sc = _truss_sc()
    rel = sc.phi_ai[0] - sc.phi_ai[3]  # two interface DOFs in the same direction? build from component codes
    comps = np.asarray(sc.interface_components)
    i, j = np.flatnonzero(comps == 0)[:2]
    phi_ai = np.vstack([np.eye(sc.n_interface), np.eye(sc.n_interface)[i] - np.eye(sc.n_interface)[j]])
    phi_as = np.zeros((phi_ai.shape[0], sc.n_modes))
    cb = Spacecraft.from_craig_bampton(sc.m_ii, sc.m_is, sc.k_ii, sc.omega_s, sc.zeta_s, phi_ai=phi_ai,
                                       phi_as=phi_as, interface_coords=sc.interface_coords,
                                       interface_components=sc.interface_components)
    del rel
    cls = VS.output_classes(cb)["acceleration"]
    assert list(cls[:-1]) == ["interface"] * sc.n_interface and cls[-1] == "unclassified"


# ------------------------------------------------------------------ rows and levels
def test_coverage_option_is_validated_once():
    assert BoundOptions().coverage is None and BoundOptions(coverage=0.99).coverage == 0.99
    assert BoundOptions(coverage="0.95").coverage == 0.95
    for bad in (0.9, 1.0, 95, True, "high", float("nan")):
        with pytest.raises(ValueError, match="coverage: must be None"):
            BoundOptions(coverage=bad)


def test_rows_without_coverage_have_exactly_the_former_keys():
    r = Row(node=1, dof=1, label="n1_d1", transient_g=1.0, bound_g=2.0, ratio=2.0, eq31_g=2.0, eq32_g=1.5)
    assert tuple(r) == ("node", "dof", "label", "transient_g", "bound_g", "ratio", "eq31_g", "eq32_g")
    assert [k for k, _ in r.to_key_values()] == list(r)
    with pytest.raises(KeyError):
        r["calibrated_g"]
    lr = LoadRow("member_load", "m", "N", 1.0, 2.0, 2.0, 2.0, 1.0, 0.0, None)
    assert tuple(lr) == ("quantity", "label", "unit", "transient", "bound", "ratio", "eq33", "eq34", "tuning",
                         "t_peak")


def test_rows_with_coverage_round_trip_through_key_values():
    r = Row(node=1, dof=1, label="n1_d1", transient_g=1.0, bound_g=2.0, ratio=2.0, eq31_g=2.0, eq32_g=1.5,
            calibrated_g=2.2, factor=1.1, output_class="interior", coverage=0.99, basis="x1.1 because")
    assert list(r)[-5:] == ["calibrated_g", "factor", "output_class", "coverage", "basis"]
    back = Row.from_key_values(r.to_key_values())
    assert dict(back) == dict(r)
    none = Row(node=1, dof=1, label="n1_d1", transient_g=1.0, bound_g=2.0, ratio=2.0, eq31_g=2.0, eq32_g=1.5,
               calibrated_g=None, factor=None, output_class="interface", coverage=0.99, basis="no calibrated value")
    back = Row.from_key_values(none.to_key_values())
    assert back.calibrated_g is None and back.factor is None and back.coverage == 0.99
    lr = LoadRow("member_load", "m", "N", 1.0, 2.0, 2.0, 2.0, 1.0, 0.0, 0.5, calibrated=1.8, factor=0.9,
                 output_class="interior", coverage=0.95, basis="b")
    assert dict(LoadRow.from_key_values(lr.to_key_values())) == dict(lr)


@pytest.mark.parametrize("tr,bd,cal,cov,want", [
    (1.0, 2.0, None, None, ("ok", "bounded")),  # off: the raw bound, as before
    (3.0, 2.0, 3.5, None, ("warn", "exceeds_bound")),  # off: a calibrated value given is not used
    (3.0, 2.0, 3.5, 0.99, ("ok", "within_calibrated")),  # factor 1.75 covers it
    (1.9, 2.0, 1.8, 0.99, ("warn", "exceeds_calibrated")),  # factor 0.9: within the raw bound, not the value
    (1.0, 2.0, None, 0.99, ("warn", "no_calibrated_value")),  # never OK without a calibrated value
    (3.0, 2.0, None, 0.99, ("warn", "exceeds_bound")),
    (math.nan, 2.0, 2.2, 0.99, ("error", "non_finite")),
    (1.0, 2.0, math.inf, 0.99, ("error", "non_finite")),
])
def test_level_compares_with_the_value_the_user_chose(tr, bd, cal, cov, want):
    assert output_level(tr, bd, calibrated=cal, coverage=cov) == want
    # the design limit still comes first
    if math.isfinite(tr):
        assert output_level(tr, bd, 0.5 * tr, calibrated=cal, coverage=cov)[1] in ("design_limit", "non_finite")


# ------------------------------------------------------------------ the Galileo example and the monitor's rows
@pytest.fixture(scope="module")
def galileo():
    from gmss_ros.io.models import load_model_set

    ms = load_model_set("config/galileo.yaml")
    times, F_J, _ = ms.event
    dt = float(times[1] - times[0])
    n = 4000  # 0.8 s: the liftoff peaks are early; the calibration does not depend on the record
    return ms.spacecraft, ms.launch_vehicle, ms.launch_vehicle.modal_force_from(F_J[:n]), dt


def test_galileo_rows_carry_calibrated_values_beside_the_raw_ones(galileo):
    """With coverage=None the rows are the former rows (same keys, same numbers as with a coverage); with 0.99
    each row's calibrated value is the factor of its class (looked up in the shipped file under the options)
    times its raw bound; the levels compare the transient with it."""
    from gmss_ros.dynamics.monitor import run_record, summary_levels

    sc, lv, F_l, dt = galileo
    off = run_record(sc, lv, F_l, dt, quantities="all")
    on = run_record(sc, lv, F_l, dt, BoundOptions(coverage=0.99), quantities="all")
    classes = VS.output_classes(sc)
    labels = {"acceleration": list(sc.labels), "interface_force": list(sc.interface_labels),
              "member_load": list(sc.member_labels)}
    for q, tb in off.tables.items():
        assert tb.coverage is None and tb.calibration is None and "Calibrated" not in tb.format()
        cal = on.tables[q]
        assert cal.coverage == 0.99
        for r0, r1 in zip(tb.rows, cal.rows):
            assert tuple(r0) == tuple(r1)[:len(r0)] and len(r1) == len(r0) + 5
            assert all(r0[k] == r1[k] for k in r0)  # calibration changes no raw number
            k = labels[q].index(r1["label"])
            want = CAL.lookup(q, str(classes[q][k]), coverage=0.99)
            assert r1["output_class"] == classes[q][k] and r1["factor"] == want.factor and r1["basis"] == want.basis
            raw = r1["bound_g"] if q == "acceleration" else r1["bound"]
            value = r1["calibrated_g"] if q == "acceleration" else r1["calibrated"]
            assert value is None if want.factor is None else value == pytest.approx(want.factor * raw, rel=1e-15)
    acc = on.tables["acceleration"]
    # nodes 1-3 are interior, the adapter's fittings 6-8 the interface
    assert {r["label"]: r["output_class"] for r in acc.rows} == {
        f"n{n}_d{k}": "interior" if n <= 3 else "interface" for n in (1, 2, 3, 6, 7, 8) for k in (1, 2, 3)}
    text = acc.format()
    assert "Calibrated" in text and "99% coverage" in text and acc.calibration_notes()[0] in text
    # levels: off = the raw rule; on = the calibrated value (none -> WARN, never OK)
    for x in summary_levels(sc, on.tables):
        if x.calibrated is None:
            assert x.level == "warn" and x.why in ("no_calibrated_value", "exceeds_bound")
        else:
            assert (x.level, x.why) == output_level(x.transient, x.bound, calibrated=x.calibrated, coverage=0.99)
    assert [x.level for x in summary_levels(sc, off.tables)] == [
        output_level(x.transient, x.bound)[0] for x in summary_levels(sc, off.tables)]


# ------------------------------------------------------------------ a seeded miniature campaign, end to end
def test_miniature_campaign_end_to_end(tmp_path, monkeypatch, capsys):
    """validate.py (3 families x 1 pair, 1 event each, seeded) -> calibration.json -> the package reads it ->
    table1 of one of the campaign's pairs gives factor x bound; a rerun gives the same file byte for byte.

    The file's figures are checked against the raw outputs: the in-sample coverage of each factor, and each
    held-out coverage at its fold's factor, recomputed from outputs.npz."""
    VB = bench_module("validate")
    args = ["--pairs", "1", "--events", "1", "--big", "0", "--duration", "0.4", "--families",
            "truss,beam_stick,appendage", "--seed", "5"]
    assert VB.main(args + ["--out", str(tmp_path / "a")]) == 0
    assert VB.main(args + ["--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    data = CAL.load_calibration(tmp_path / "a" / "calibration.json")
    again = json.loads((tmp_path / "b" / "calibration.json").read_text())
    first = json.loads(json.dumps(data))  # a copy: the reader's cache is not altered
    for x in (first, again):  # all but where and how long
        x.pop("command"), x["validation"].pop("command"), x["validation"].pop("run_time_s")
        assert x["factors"]
    assert json.dumps(first) == json.dumps(again)
    assert data["validation"]["seed"] == 5 and data["validation"]["families"] == ["truss", "beam_stick", "appendage"]
    d = C.load_outputs(tmp_path / "a" / "outputs.npz")
    n_cal = 0
    for payload, rules in data["factors"].items():
        for rule, kinds in rules.items():
            for kind, classes in kinds.items():
                for cls, entry in classes.items():
                    m = (d["kind"] == kind) & (d["class"] == cls)
                    r = d[f"bound/{payload}/{entry['0.95']['column']}"][m] / d["transient"][m]
                    fam = d["family"][m]
                    for p, e in entry.items():
                        for f, c in e["fold_factor"].items():
                            assert e["held_out"][f] == pytest.approx(np.mean(c * r[fam == f] >= 1 - 1e-9))
                        if e["factor"] is not None:
                            n_cal += 1
                            assert e["in_sample"] == pytest.approx(np.mean(e["factor"] * r >= 1 - 1e-9))
                            assert e["in_sample"] >= float(p) - 1e-12
                            assert min(e["held_out"].values()) >= float(p) - 0.02 - 1e-12
                        else:
                            assert e["reason"]
    assert n_cal > 0
    # the package side on one of the campaign's own pairs
    from bench.validation import lab as V
    from gmss_ros.dynamics.monitor import table1

    seed, fam, nm, ratio = VB.design(1, 5, 0, ("truss",))[0]
    pair = V.make_pair(seed, fam, nm, ratio)
    F = V.make_event(np.random.default_rng(1), "step", pair, 1 / 2000, 0.3) @ pair.phi_force
    monkeypatch.setattr(CAL, "CALIBRATION_PATH", tmp_path / "a" / "calibration.json")
    tb = table1(pair.sc, pair.lv, F, 1 / 2000, dofs=list(range(pair.sc.n_out)), coverage=0.95)
    for r, cls in zip(tb.rows, pair.classes["acceleration"]):
        want = CAL.lookup("acceleration", str(cls), coverage=0.95, path=tmp_path / "a" / "calibration.json")
        assert r["output_class"] == cls and r["factor"] == want.factor
        if want.factor is not None:
            assert r["calibrated_g"] == pytest.approx(want.factor * r["bound_g"], rel=1e-15)
