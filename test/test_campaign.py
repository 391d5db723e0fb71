"""Campaign envelope against independent per-case runs of ``gmss table1`` (serial and Dask in-process).

The truth of each case is ``gmss table1 --json`` on that bag and payload (the command's
own entry point, run in this process), and, for interface forces and member loads, one
batch ``couple(lv, sc).transient`` over the whole record (the campaign streams it in
blocks).  The envelope must be the max over those runs, with the governing case.
"""
from __future__ import annotations

import io
import json
import math
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from campaign_helpers import small_campaign
from gmss_ros.campaign import envelope, load_campaign, srs_envelope
from gmss_ros.campaign.scheduler import run_cases

pytestmark = pytest.mark.numerics


@pytest.fixture(scope="module")
def camp(tmp_path_factory):
    return load_campaign(small_campaign(tmp_path_factory.mktemp("campaign")))


@pytest.fixture(scope="module")
def truth(camp):
    """Per case: table1 rows (g) by label, and batch interface-force / member-load peaks."""
    from gmss_ros import cli
    from gmss_ros.dynamics import couple
    from gmss_ros.io.bag import read_force_bag
    from gmss_ros.io.models import load_launch_vehicle, load_spacecraft

    out = {}
    for spec in camp.cases:
        buf = io.StringIO()
        with redirect_stdout(buf):
            rc = cli.main(["table1", "--json", "-q", "--bag", spec.force_path, "--sc", spec.sc_path,
                           "--lv", spec.lv_path])
        assert rc == 0
        rows = {r["label"]: r for r in json.loads(buf.getvalue())}
        loads = {}
        for q in ("interface_force", "member_load"):
            buf = io.StringIO()
            with redirect_stdout(buf):
                rc = cli.main(["table1", "--json", "-q", "--quantity", q, "--bag", spec.force_path, "--sc",
                               spec.sc_path, "--lv", spec.lv_path])
            assert rc == 0
            loads[q] = {r["label"]: r for r in json.loads(buf.getvalue())}
        sc, lv = load_spacecraft(spec.sc_path), load_launch_vehicle(spec.lv_path)
        b = read_force_bag(spec.force_path)
        dt = (b.times[-1] - b.times[0]) / (b.times.size - 1)
        res = couple(lv, sc).transient(b.modal_force, dt, t0=float(b.times[0]))
        fi = dict(zip(sc.interface_labels, np.abs(res.interface_force(0)).max(axis=0)))
        ml = dict(zip(sc.member_labels, np.abs(res.member_loads(0)).max(axis=0)))
        out[spec.case_id] = {"acc": rows, "if": fi, "ml": ml, "table1": loads}
    return out


def _check_envelope(camp, results, truth):
    assert [r["case_id"] for r in results] == [s.case_id for s in camp.cases]
    assert all(r["status"] == "ok" for r in results), [r["error"] for r in results]
    env = {(e.quantity, e.label): e for e in envelope(results)}
    ids = [s.case_id for s in camp.cases]
    labels = list(next(iter(truth.values()))["acc"])
    assert len(labels) == 9
    for lab in labels:
        e = env[("acceleration", lab)]
        tr = [truth[c]["acc"][lab]["transient_g"] for c in ids]
        bd = [truth[c]["acc"][lab]["bound_g"] for c in ids]
        assert abs(e.transient - max(tr)) <= 1e-12 * max(tr)
        assert abs(e.bound - max(bd)) <= 1e-12 * max(bd)
        assert e.transient_case == ids[int(np.argmax(tr))]
        assert e.bound_case == ids[int(np.argmax(bd))]
        assert e.conservatism == pytest.approx(max(bd) / max(tr), rel=1e-12)
        ratios = [truth[c]["acc"][lab]["ratio"] for c in ids]
        assert e.min_case_ratio == pytest.approx(min(ratios), rel=1e-12)
    for q, key in (("interface_force", "if"), ("member_load", "ml")):
        names = list(truth[ids[0]][key])
        assert names
        for lab in names:
            e = env[(q, lab)]
            tr = [truth[c][key][lab] for c in ids]
            # streaming (blocks) vs one batch transient: equal to round-off (<= 1e-10)
            assert e.transient == pytest.approx(max(tr), rel=1e-9)
            assert e.transient_case == ids[int(np.argmax(tr))] or math.isclose(
                sorted(tr)[-1], sorted(tr)[-2], rel_tol=1e-9)
            # the envelope of the loads is the max over per-case `gmss table1 --quantity` runs
            t1 = [truth[c]["table1"][q][lab] for c in ids]
            assert abs(e.transient - max(r["transient"] for r in t1)) <= 1e-12 * e.transient
            bd = [r["bound"] for r in t1]
            assert abs(e.bound - max(bd)) <= 1e-12 * max(bd) and e.bound_case == ids[int(np.argmax(bd))]


def test_serial_envelope_is_max_over_table1_runs(camp, truth, tmp_path):
    run = run_cases(camp.cases, tmp_path / "out", scheduler="none", quiet=True)
    assert run.computed == [s.case_id for s in camp.cases] and not run.failed and not run.reused
    _check_envelope(camp, run.results, truth)
    # every case file holds exactly what the run returned (JSON round trip of the floats)
    for r in run.results:
        assert json.loads((tmp_path / "out" / "cases" / f"{r['case_id']}.json").read_text())["rows"] == r["rows"]


def test_inprocess_local_cluster_envelope_is_max_over_table1_runs(camp, truth, tmp_path):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster) as client:
        run = run_cases(camp.cases, tmp_path / "out", client=client, quiet=True)
    assert not run.failed
    _check_envelope(camp, run.results, truth)


def test_srs_envelope_is_max_over_cases(camp, tmp_path):
    """The SRS envelope equals the max over each case's own SRS (gmss report's srs_envelopes)."""
    from gmss_ros.dynamics import G0
    from gmss_ros.dynamics.srs import srs
    from gmss_ros.io.bag import read_force_bag
    from gmss_ros.io.models import load_launch_vehicle, load_spacecraft
    from gmss_ros.report.analysis import PAPER_LABELS, srs_frequencies
    from gmss_ros.dynamics import couple

    run = run_cases(camp.cases[:2], tmp_path / "out", scheduler="none", quiet=True)
    env = srs_envelope(run.results)
    f = srs_frequencies(5.0, 500.0, 6)
    assert env["frequency_hz"] == pytest.approx(list(f), rel=1e-15)
    per_case = []
    for spec in camp.cases[:2]:
        sc, lv = load_spacecraft(spec.sc_path), load_launch_vehicle(spec.lv_path)
        b = read_force_bag(spec.force_path)
        dt = (b.times[-1] - b.times[0]) / (b.times.size - 1)
        acc = couple(lv, sc).transient(b.modal_force, dt).sc_acceleration(0)
        cols = [sc.labels.index(lab) for lab in PAPER_LABELS]
        per_case.append(np.asarray(srs(acc[:, cols], 1 / dt, f, 10.0)) / G0)
    want = np.maximum(*per_case).T
    assert env["labels"] == list(PAPER_LABELS)
    np.testing.assert_allclose(np.array(env["values_g"]), want, rtol=1e-9)


# ------------------------------------------------------------------ OK only if every case bounded it
def _case(cid: str, rows: list) -> dict:
    return {"case_id": cid, "status": "ok", "rows": [
        {"quantity": "acceleration", "label": lab, "unit": "g", "transient": tr, "bound": bd, "bound_a": bd,
         "bound_b": bd, "ratio": bd / tr if tr > 0 else None} for lab, tr, bd in rows]}


def test_envelope_is_ok_only_when_every_case_bounded_the_output():
    """Case a: transient 2.0 g above its own bound 1.9 g; case b: 1.5 g below 3.0 g.  The envelope (2.0 g vs 3.0 g)
    looks bounded, but case a was not: WARN with a as the governing case, never OK.  (Numbers by hand.)"""
    from gmss_ros.campaign.summary import status_of

    results = [_case("a", [("n6_d1", 2.0, 1.9), ("n1_d1", 1.0, 2.0)]),
               _case("b", [("n6_d1", 1.5, 3.0), ("n1_d1", 1.2, 1.2)]),
               _case("c", [("n6_d1", 1.0, 0.8), ("n1_d1", 0.5, 1.0)])]
    env = {e.label: e for e in envelope(results)}
    e = env["n6_d1"]
    assert status_of(e, True) == "WARN"  # was OK: the envelope's 3.0 g bound is above its 2.0 g transient
    from gmss_ros.campaign.summary import status_note, verdict_line

    assert (e.transient, e.transient_case, e.bound, e.bound_case) == (2.0, "a", 3.0, "b")
    assert e.bounded and not e.bounded_in_every_case  # the envelope alone would say OK
    assert e.level == "warn" and e.not_bounded == ("a", "c")
    assert e.governing_case == "c" and e.governing_ratio == pytest.approx(0.8)  # the smallest ratio governs
    assert status_of(e, True) == "WARN" and status_of(e, False) == "WARN"
    assert status_note(e, True) == "bound < transient in 2 of 3 cases: governing case c, ratio 0.8"
    ok = env["n1_d1"]  # bound == transient in case b: bounded (the node's rule: WARN only when transient > bound)
    assert ok.level == "ok" and ok.not_bounded == () and ok.governing_case is None
    assert status_of(ok, True) == "OK" and status_of(ok, False) == "INCOMPLETE" and status_note(ok, True) == ""
    assert verdict_line(list(env.values()), True) == (
        "envelope WARN: bound < transient in some case at 1 of 2 outputs: acceleration n6_d1 (c, ratio 0.8)")
    assert verdict_line([ok], True) == "envelope OK: every case bounded all 1 outputs"


@pytest.fixture(scope="module")
def two_events(tmp_path_factory):
    """Two bags on the shipped models: event A (`campaign_helpers.unbounded_event_bag`: a scattered liftoff whose
    own bound is below its transient at n8_d1, an interface-DOF acceleration) and event B, the shipped liftoff
    forcing x 1.2, whose larger bound covers A's transient there; the truth per event is `gmss table1 --dofs all
    --json`.  Returns (directory, truth)."""
    import shutil

    from campaign_helpers import unbounded_event_bag
    from gmss_ros import cli
    from gmss_ros.io.bag import write_force_bag
    from gmss_ros.io.models import load_launch_vehicle, resolve_model_path
    from tools.examples.galileo import liftoff_forcing

    root = tmp_path_factory.mktemp("two_events")
    lv_path = resolve_model_path("galileo_lv.yaml")
    lv = load_launch_vehicle(lv_path)
    unbounded_event_bag(root / "bags" / "a")
    t_b, f_b = liftoff_forcing()
    write_force_bag(root / "bags" / "b", t_b, lv.modal_force_from(1.2 * f_b), modal_channels=list(lv.mode_labels),
                    physical_force=1.2 * f_b, physical_channels=list(lv.force_labels))
    shutil.copy(lv_path, root / "galileo_lv.yaml")
    shutil.copy(lv_path.with_suffix(".npz"), root / "galileo_lv.npz")
    truth = {}
    for ev in ("a", "b"):
        buf = io.StringIO()
        with redirect_stdout(buf):
            assert cli.main(["table1", "--json", "-q", "--dofs", "all", "--bag", str(root / "bags" / ev),
                             "--sc", str(resolve_model_path("galileo_sc.yaml")), "--lv",
                             str(root / "galileo_lv.yaml")]) == 0
        truth[ev] = {r["label"]: r for r in json.loads(buf.getvalue())}
    return root, truth


def _run_campaign(root: Path, dofs: str) -> tuple[dict, dict, str, str]:
    """Run the two-event campaign with ``dofs``: (envelope.json, envelope.csv rows by label, report.html, last
    line of the command's stdout)."""
    import csv

    import yaml

    from gmss_ros import cli
    from gmss_ros.io.models import resolve_model_path

    camp_file = root / f"campaign_{dofs}.yaml"
    camp_file.write_text(yaml.safe_dump({
        "kind": "campaign", "format_version": 1, "name": "item3", "launch_vehicle": "galileo_lv.yaml",
        "payloads": {"nominal": str(resolve_model_path("galileo_sc.yaml"))},
        "events": [{"bag": "bags/a"}, {"bag": "bags/b"}], "gmss": {"dofs": dofs}, "outputs": ["acceleration"]},
        sort_keys=False))
    out = root / f"results_{dofs}"
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert cli.main(["campaign", str(camp_file), "--scheduler", "none", "-q", "-o", str(out)]) == 0
    with open(out / "envelope.csv", newline="") as fh:
        csv_rows = {r["label"]: r for r in csv.DictReader(fh)}
    return (json.loads((out / "envelope.json").read_text()), csv_rows, (out / "report.html").read_text(),
            buf.getvalue().strip().splitlines()[-1])


def test_campaign_names_the_case_that_did_not_bound_an_output_the_envelope_bounds(two_events):
    """End to end (JSON, CSV, HTML, the command's summary line) on real bags (fixture ``two_events``)."""
    root, truth = two_events
    labels = list(truth["a"])
    not_bounded = {lab: [ev for ev in ("a", "b") if truth[ev][lab]["transient_g"] > truth[ev][lab]["bound_g"]]
                   for lab in labels}
    hidden = [lab for lab in labels if not_bounded[lab] and max(truth[ev][lab]["bound_g"] for ev in "ab")
              >= max(truth[ev][lab]["transient_g"] for ev in "ab")]
    assert hidden, "premise: an output whose envelope is bounded although one case's bound is below its transient"
    data, csv_rows, html, last = _run_campaign(root, "all")
    rows = {r["label"]: r for r in data["envelope"]}
    assert "envelope WARN" in last and data["verdict"].startswith("envelope WARN")
    for lab in labels:
        cases = [f"{ev}__nominal" for ev in not_bounded[lab]]
        want = "WARN" if cases else "OK"
        assert rows[lab]["status"] == csv_rows[lab]["status"] == want, (lab, rows[lab])
        assert rows[lab]["not_bounded_cases"] == cases and int(csv_rows[lab]["cases_not_bounded"]) == len(cases)
        if cases:
            gov = min(cases, key=lambda c: truth[c[0]][lab]["ratio"])
            assert rows[lab]["governing_case"] == csv_rows[lab]["governing_case"] == gov
            assert f"governing case {gov}" in rows[lab]["status_note"] == csv_rows[lab]["status_note"]
            assert f"acceleration {lab} ({gov}" in data["verdict"] and f"acceleration {lab} ({gov}" in last
            assert f"{lab}: bound &lt; transient in {len(cases)} of 2 cases: governing case {gov}" in html
    for lab in hidden:
        assert rows[lab]["bound"] >= rows[lab]["transient"]  # the envelope alone would have said OK
    assert data["not_bounded_outside_envelope"] == []  # every output is in the envelope here


def test_campaign_verdict_names_outputs_outside_its_dofs_that_a_case_did_not_bound(two_events):
    """``dofs: paper`` (the example campaign's): every output of the envelope is bounded in every case, but n8_d1
    (not among the envelope's outputs) was not in case A: the verdict says so (JSON, HTML, summary line), it is
    never a plain OK."""
    root, truth = two_events
    paper = [f"n{n}_d{d}" for n in (1, 2, 3) for d in (1, 2, 3)]
    assert all(truth[ev][lab]["transient_g"] <= truth[ev][lab]["bound_g"] for ev in "ab" for lab in paper)
    outside = [(lab, ev) for lab in truth["a"] if lab not in paper for ev in "ab"
               if truth[ev][lab]["transient_g"] > truth[ev][lab]["bound_g"]]
    assert outside == [("n8_d1", "a")]  # premise
    data, csv_rows, html, last = _run_campaign(root, "paper")
    assert {r["status"] for r in data["envelope"]} == {"OK"} and set(csv_rows) == set(paper)
    assert data["not_bounded_outside_envelope"] == [{
        "quantity": "acceleration", "label": "n8_d1", "unit": "g", "level": "warn", "cases": ["a__nominal"],
        "governing_case": "a__nominal", "governing_ratio": pytest.approx(truth["a"]["n8_d1"]["ratio"], rel=1e-12)}]
    for text in (data["verdict"], last):
        assert "envelope OK: every case bounded all 9 outputs; WARN outside the envelope (not among the campaign's " \
               "dofs/outputs): bound < transient in some case at 1 more output: acceleration n8_d1 (a__nominal, " \
               "ratio 0.976)" in text, text
    assert "acceleration n8_d1: 1 of 2 cases, governing case a__nominal (ratio 0.976)" in html
