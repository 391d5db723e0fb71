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
            # streaming (blocks) vs one batch transient: equal to round-off (<= 1e-10, DEVELOPERS.md)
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
