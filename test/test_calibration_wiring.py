"""Calibrated design values through the tools: ``gmss table1`` / ``report`` (``--coverage``), the campaign
(``gmss.coverage``) and the bounds node's pipeline (parameter ``coverage``).

Truth: the outputs of the package before calibrated values existed (test/data/before_calibration, written by
that code) for the option off; the shipped factors file read directly as JSON (not through
:mod:`gmss_ros.dynamics.calibration`) and the classes of the Galileo outputs known from its model (nodes 1-3
the bus, 6-8 the interface fittings; n<node>_d4 a rotation) for the option on; hand-worked envelopes.
"""
from __future__ import annotations

import json
import math
import re
import subprocess
from pathlib import Path

import pytest

from gmss_ros.dynamics import calibration as CAL
from gmss_ros.dynamics.monitor import output_level

REPO = Path(__file__).resolve().parents[1]
BEFORE = REPO / "test" / "data" / "before_calibration"
SHIPPED = json.loads((REPO / "gmss_ros" / "data" / "gmss_calibration.json").read_text())
#: The Galileo outputs' classes, from its model: bus nodes 1-3 inside, fittings 6-8 the interface; the bus12 /
#: bus23 axial members touch no interface DOF, the legs and the bus23 moments (recovered through the fittings)
#: touch the DOFs of all three fittings.
GALILEO_ACC = {**{f"n{n}_d{d}": "interior" for n in (1, 2, 3) for d in (1, 2, 3)},
               **{f"n{n}_d{d}": "interface" for n in (6, 7, 8) for d in (1, 2, 3)}}
GALILEO_MEM = {"leg6_axial": "interface_spanning", "leg7_axial": "interface_spanning",
               "leg8_axial": "interface_spanning", "bus12_axial": "interior", "bus23_axial": "interior",
               "bus23_my_at3": "interface_spanning", "bus23_mz_at3": "interface_spanning"}


def shipped_factor(kind: str, cls: str, coverage: float, payload: str = "unloaded", rule: str = "eq31"):
    return SHIPPED["factors"][payload][rule][kind][cls][f"{coverage:g}"]["factor"]


def in_process(capsys, *args) -> subprocess.CompletedProcess:
    from gmss_ros.cli import main

    capsys.readouterr()
    code = main([str(a) for a in args])
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(["gmss", *map(str, args)], code, cap.out, cap.err)


def _one_error_line(proc, verb: str) -> str:
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"gmss {verb}: error: ") and "Traceback" not in proc.stderr
    return lines[0]


def _numbers_close(got: str, want: str, tol: float = 0.011) -> None:
    """The same text, numbers within ``tol`` (printed with 2 decimals; the timing is not compared)."""
    strip = lambda s: re.sub(r"computed in \S+ s", "computed in _ s", s)  # noqa: E731
    g, w = strip(got).splitlines(), strip(want).splitlines()
    assert len(g) == len(w)
    num = re.compile(r"-?\d+\.\d+")
    for a, b in zip(g, w):
        assert num.sub("#", a) == num.sub("#", b), (a, b)
        for x, y in zip(num.findall(a), num.findall(b)):
            assert abs(float(x) - float(y)) <= tol, (a, b)


def _rows_close(got: list, want: list) -> None:
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert list(g) == list(w)  # the same keys in the same order: nothing added with the option off
        for k, v in w.items():
            if isinstance(v, float):
                assert g[k] == pytest.approx(v, rel=1e-9, abs=1e-300), k
            else:
                assert g[k] == v, k


# ------------------------------------------------------------------ off: as before
@pytest.mark.parametrize("quantity", ["acceleration", "interface_force", "member_load"])
def test_table1_without_coverage_is_the_former_table1(capsys, quantity):
    name = "table1.json" if quantity == "acceleration" else f"table1_{quantity}.json"
    proc = in_process(capsys, "table1", "-q", "--json", "--quantity", quantity)
    assert proc.returncode == 0, proc.stderr
    _rows_close(json.loads(proc.stdout), json.loads((BEFORE / name).read_text()))
    if quantity == "acceleration":
        proc = in_process(capsys, "table1", "-q", "--coverage", "none")
        assert proc.returncode == 0 and "alibrat" not in proc.stdout
        _numbers_close(proc.stdout, (BEFORE / "table1.txt").read_text())


@pytest.fixture(scope="module")
def galileo_feed():
    from galileo_nodes import galileo_slice

    return galileo_slice()


def _final(g, **overrides):
    from test_bounds_pipeline import Feed

    f = Feed(g, publishers={"/sc/interface_force": 1, "/sc/member_load": 1}, **overrides)
    f.event_info()
    f.play(0, 1000)
    f.done()
    (final,) = f.finals()
    f.pipe.close()
    return final


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_the_node_summary_without_coverage_is_the_former_summary(galileo_feed):
    """Same statuses, names, messages, levels, keys in the same order; floats within 1e-9 relative."""
    want = json.loads((BEFORE / "summary.json").read_text())
    got = _final(galileo_feed).statuses
    assert len(got) == len(want)
    for s, w in zip(got, want):
        assert (s.level, s.name, s.message, s.hardware_id) == (w["level"], w["name"], w["message"],
                                                                w["hardware_id"])
        assert list(s.values) == list(w["values"])
        for k, v in w["values"].items():
            if isinstance(s.values[k], float):
                assert s.values[k] == pytest.approx(float(v), rel=1e-9, abs=1e-300), (s.name, k)
            else:
                assert s.values[k] == v, (s.name, k)


# ------------------------------------------------------------------ on: factor x bound, the verdict against it
@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_the_node_summary_with_coverage_carries_the_calibrated_values(galileo_feed):
    off = _final(galileo_feed).statuses
    on = _final(galileo_feed, coverage=0.99).statuses
    assert [s.name for s in on] == [s.name for s in off]
    extra = {"acceleration": ["calibrated_g", "factor", "output_class", "coverage", "basis"],
             "load": ["calibrated", "factor", "output_class", "coverage", "basis"]}
    for s0, s1 in zip(off, on):
        q = s1.values.get("quantity", "acceleration")
        keys = list(s0.values)
        # the former keys first, with the same values (calibration changes no raw number), then the calibration
        assert list(s1.values) == keys + extra["acceleration" if q == "acceleration" else "load"]
        assert all(s1.values[k] == s0.values[k] for k in keys if k != "notes")
        label = s1.values["label"]
        cls = GALILEO_ACC[label] if q == "acceleration" else (
            "interface_force" if q == "interface_force" else GALILEO_MEM[label])
        fac = shipped_factor(q, cls, 0.99)
        assert s1.values["output_class"] == cls and s1.values["coverage"] == 0.99 and s1.values["basis"]
        raw = s1.values["bound_g" if q == "acceleration" else "bound"]
        tr = s1.values["transient_g" if q == "acceleration" else "transient"]
        value = s1.values["calibrated_g" if q == "acceleration" else "calibrated"]
        if fac is None:
            assert value is None and s1.values["factor"] is None
            assert s1.level == "warn" and "no calibrated value" in s1.message  # never OK without one
        else:
            assert s1.values["factor"] == pytest.approx(fac, rel=1e-12)
            assert value == pytest.approx(fac * raw, rel=1e-12)
            assert s1.level == ("ok" if tr <= fac * raw else "warn") and "calibrated value" in s1.message
    assert any(s.values.get("factor") is None for s in on) and any(s.level == "ok" for s in on)


def test_the_node_parameter_and_a_bad_factors_file_are_refused_at_start(galileo_feed, tmp_path, monkeypatch):
    from gmss_ros.nodes.bounds_pipeline import BoundsPipeline
    from gmss_ros.nodes.params import NodeConfigError
    from test_bounds_pipeline import config

    assert config().options.coverage is None and config(coverage=0.95).options.coverage == 0.95
    with pytest.raises(NodeConfigError, match=r"parameter 'coverage' \(0\.97\): must be 0\.95 or 0\.99"):
        config(coverage=0.97)
    bad = tmp_path / "cal.json"
    bad.write_text("{ not json")
    monkeypatch.setattr(CAL, "CALIBRATION_PATH", bad)
    g = galileo_feed
    with pytest.raises(NodeConfigError, match="cal.json: not a readable calibration file"):
        BoundsPipeline(g.sc, g.lv, config(coverage=0.99))
    off = BoundsPipeline(g.sc, g.lv, config())  # off: the file is not read
    assert off.calibration_notes() == []
    off.close()
    monkeypatch.undo()
    on = BoundsPipeline(g.sc, g.lv, config(coverage=0.99))  # what the node logs at start: every class's factor
    notes = on.calibration_notes()
    on.close()
    fac = shipped_factor("acceleration", "interface", 0.99)
    assert any(n.startswith(f"x{fac:.3g} for 99% coverage of interface-DOF accelerations") for n in notes)
    assert any(n.startswith("no calibrated value for 99% coverage: angular accelerations") for n in notes)


def test_table1_with_coverage_prints_calibrated_values_their_factor_and_why(capsys):
    proc = in_process(capsys, "table1", "-q", "--coverage", "0.99", "--dofs", "all", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    before = {r["label"]: r for r in json.loads((BEFORE / "table1.json").read_text())}
    for r in rows:
        cls = GALILEO_ACC[r["label"]]
        fac = shipped_factor("acceleration", cls, 0.99)
        assert r["output_class"] == cls and r["coverage"] == 0.99
        assert r["factor"] == pytest.approx(fac, rel=1e-12) and r["calibrated_g"] == pytest.approx(fac * r["bound_g"])
        if r["label"] in before:
            assert r["bound_g"] == pytest.approx(before[r["label"]]["bound_g"], rel=1e-9)
    text = in_process(capsys, "table1", "-q", "--coverage", "99%").stdout
    assert "Calibrated" in text and "calibrated values for 99% coverage" in text
    fac = shipped_factor("acceleration", "interior", 0.99)
    assert f"x{fac:.3g} for 99% coverage of interior accelerations" in text
    # the verdict compares with the calibrated values: Galileo's interface-spanning members have none -> WARN
    verdict = next(ln for ln in text.splitlines() if ln.startswith(("OK", "WARN", "ERROR")))
    assert verdict.startswith("WARN: no calibrated value at 99% coverage") and "leg6_axial" in verdict
    loads = in_process(capsys, "table1", "-q", "--coverage", "0.95", "--quantity", "member_load").stdout
    assert "interface_spanning (no calibrated value)" in loads and "no calibrated value for 95% coverage" in loads


def test_the_galileo_tables_of_the_docs_are_what_table1_prints(capsys):
    """docs/validation.md shows the Galileo example's calibrated values: the blocks are the current output."""
    doc = (REPO / "docs" / "validation.md").read_text()
    part = doc[doc.index("**On the Galileo example**"):]
    blocks = re.findall(r"```text\n(.*?)\n```", part, flags=re.S)[:2]
    got = in_process(capsys, "table1", "-q", "--coverage", "0.99").stdout
    _numbers_close(got.rstrip("\n"), blocks[0])
    loads = in_process(capsys, "table1", "-q", "--coverage", "0.99", "--quantity", "member_load").stdout
    table = loads.split("\n\n")[1]
    _numbers_close(table, blocks[1])


def test_table1_refuses_a_coverage_not_calibrated_and_a_bad_factors_file(capsys, tmp_path, monkeypatch):
    for bad in ("0.97", "95", "high"):
        line = _one_error_line(in_process(capsys, "table1", "-q", "--coverage", bad), "table1")
        assert "--coverage" in line and "0.95 or 0.99" in line
    monkeypatch.setattr(CAL, "CALIBRATION_PATH", tmp_path / "missing.json")
    line = _one_error_line(in_process(capsys, "table1", "-q", "--coverage", "0.99"), "table1")
    assert "missing.json: calibration file not found" in line
    (tmp_path / "v.json").write_text(json.dumps({"format_version": 7, "factors": {}}))
    monkeypatch.setattr(CAL, "CALIBRATION_PATH", tmp_path / "v.json")
    line = _one_error_line(in_process(capsys, "table1", "-q", "--coverage", "0.95"), "table1")
    assert "field 'format_version': expected 1, got 7" in line
    assert in_process(capsys, "table1", "-q").returncode == 0  # off: the file is not read


def test_the_cli_coverages_are_those_of_bound_options():
    from gmss_ros.cli import common
    from gmss_ros.dynamics.options import COVERAGES, BoundOptions

    assert common.COVERAGES == COVERAGES == tuple(SHIPPED["targets"])
    ns = type("A", (), dict(tunings=[0.0], method="eq22", bound_rule="eq31", payload="unloaded", coverage=0.95))
    assert common.bound_options(ns) == BoundOptions(tunings=(0.0,), coverage=0.95)


# ------------------------------------------------------------------ the campaign
def _res(cid, rows):
    return {"case_id": cid, "status": "ok", "rows": rows, "outside": []}


def _r(label, tr, bd, cal=None, fac=None, cov=0.99):
    row = {"quantity": "acceleration", "label": label, "unit": "g", "transient": tr, "bound": bd, "bound_a": bd,
           "bound_b": bd, "ratio": bd / tr}
    if cov is not None:
        row.update(calibrated=cal, factor=fac, output_class="interior", coverage=cov, basis="b")
    return row


def test_the_campaign_envelope_compares_each_case_with_its_calibrated_value():
    """Two cases, three outputs, worked by hand: a (factor 1.5) bounded raw in case 1 (2 <= 3), exceeds its raw
    bound in case 2 (4 > 3.5) but not its calibrated value 5.25: OK; b (factor 0.9) within its raw bound in case 2
    (2.9 <= 3) but above the calibrated value 2.7: WARN governed by case 2; c has no calibrated value: WARN."""
    from gmss_ros.campaign.envelope import envelope
    from gmss_ros.campaign.summary import format_envelope, verdict_line

    results = [_res("c1", [_r("a", 2.0, 3.0, 4.5, 1.5), _r("b", 1.0, 2.0, 1.8, 0.9), _r("c", 1.0, 2.0)]),
               _res("c2", [_r("a", 4.0, 3.5, 5.25, 1.5), _r("b", 2.9, 3.0, 2.7, 0.9), _r("c", 1.0, 3.0)])]
    env = {e.label: e for e in envelope(results)}
    assert env["a"].level == "ok" and env["a"].calibrated == 5.25 and env["a"].calibrated_case == "c2"
    assert env["b"].level == "warn" and env["b"].not_bounded == ("c2",) and env["b"].calibrated == 2.7
    assert env["c"].level == "warn" and env["c"].calibrated is None and env["c"].not_bounded == ("c1", "c2")
    text = format_envelope(list(env.values()), True)
    assert "calibrated" in text and "none" in text
    line = verdict_line(list(env.values()), True)
    assert line.startswith("envelope WARN: calibrated value (99% coverage) < transient") and "b (c2" in line
    # off: the raw rule (a exceeds its bound in case 2)
    plain = [_res(r["case_id"], [_r(x["label"], x["transient"], x["bound"], cov=None) for x in r["rows"]])
             for r in results]
    env0 = {e.label: e for e in envelope(plain)}
    assert env0["a"].level == "warn" and env0["b"].level == "ok" and env0["a"].coverage is None
    assert "calibrated" not in format_envelope(list(env0.values()), True)


def test_the_campaign_file_takes_a_coverage(tmp_path):
    from campaign_helpers import small_campaign
    from gmss_ros.campaign import load_campaign
    from gmss_ros.campaign.schema import CampaignError

    path = small_campaign(tmp_path, n_events=1)
    text = path.read_text()
    assert "coverage" not in text
    path.write_text(text.replace("  dofs: paper", "  coverage: 0.95\n  dofs: paper"))
    camp = load_campaign(path)
    assert dict(camp.cases[0].options)["coverage"] == 0.95
    # `gmss campaign --coverage P` replaces the file's: every case with it, so a finished case is not reused
    from gmss_ros.campaign.schema import with_coverage

    off = with_coverage(camp, None)
    assert "coverage" not in dict(off.cases[0].options) and "coverage" not in off.options
    on = with_coverage(off, 0.99)
    assert dict(on.cases[0].options)["coverage"] == 0.99 and on.options["coverage"] == 0.99
    assert len({c.fingerprint() for c in (camp.cases[0], off.cases[0], on.cases[0])}) == 3
    path.write_text(text.replace("  dofs: paper", "  coverage: 0.9\n  dofs: paper"))
    with pytest.raises(CampaignError, match=r"gmss\.coverage: must be None \(off\), 0\.95 or 0\.99"):
        load_campaign(path)


def test_a_campaign_with_coverage_and_no_factors_file_stops_before_any_case(tmp_path, monkeypatch):
    from campaign_helpers import small_campaign
    from gmss_ros.campaign import load_campaign
    from gmss_ros.campaign.schema import CampaignError, with_coverage

    path = small_campaign(tmp_path, n_events=1)
    camp = load_campaign(path)
    monkeypatch.setattr(CAL, "CALIBRATION_PATH", tmp_path / "gone.json")
    with pytest.raises(CampaignError, match=r"gmss\.coverage: .*gone\.json: calibration file not found"):
        with_coverage(camp, 0.99)
    path.write_text(path.read_text().replace("  dofs: paper", "  coverage: 0.99\n  dofs: paper"))
    with pytest.raises(CampaignError, match=r"campaign\.yaml: gmss\.coverage: .*gone\.json"):
        load_campaign(path)


def test_a_campaign_case_with_coverage_has_the_calibrated_rows(tmp_path):
    from campaign_helpers import small_campaign
    from gmss_ros.campaign import load_campaign
    from gmss_ros.campaign.case import compute_case

    path = small_campaign(tmp_path, n_events=1)
    text = path.read_text()
    spec_off = load_campaign(path).cases[0]
    path.write_text(text.replace("  dofs: paper", "  coverage: 0.99\n  dofs: paper"))
    spec_on = load_campaign(path).cases[0]
    assert spec_on.fingerprint() != spec_off.fingerprint()  # a finished case is not reused across the option
    off, on = compute_case(spec_off), compute_case(spec_on)
    for r0, r1 in zip(off["rows"], on["rows"]):
        assert list(r1) == list(r0) + ["calibrated", "factor", "output_class", "coverage", "basis"]
        assert all(r1[k] == r0[k] for k in r0)
        cls = GALILEO_ACC.get(r1["label"]) if r1["quantity"] == "acceleration" else (
            "interface_force" if r1["quantity"] == "interface_force" else GALILEO_MEM[r1["label"]])
        fac = shipped_factor(r1["quantity"], cls, 0.99)
        assert r1["output_class"] == cls
        assert (r1["calibrated"] is None) if fac is None else r1["calibrated"] == pytest.approx(fac * r1["bound"])
        lvl, _ = output_level(r1["transient"], r1["bound"], calibrated=r1["calibrated"], coverage=0.99)
        assert lvl in ("ok", "warn")
    assert not math.isnan(sum(r["bound"] for r in on["rows"]))


def test_report_with_coverage_shows_the_calibrated_values_and_their_basis(capsys, tmp_path):
    proc = in_process(capsys, "report", "-q", "-o", tmp_path / "r", "--coverage", "0.95")
    assert proc.returncode == 0, proc.stderr
    fac = shipped_factor("acceleration", "interior", 0.95)
    assert f"x{fac:.3g} for 95% coverage of interior accelerations" in proc.stdout
    page = (tmp_path / "r" / "index.html").read_text()
    assert "Calibrated (95%) [g]" in page and f"x{fac:.3g} for 95% coverage of interior accelerations" in page
    rows = json.loads((tmp_path / "r" / "table1.json").read_text())
    assert all(r["calibrated_g"] == pytest.approx(fac * r["bound_g"]) for r in rows)
    plain = in_process(capsys, "report", "-q", "-o", tmp_path / "p")
    assert plain.returncode == 0 and "alibrat" not in plain.stdout
    assert "Calibrated" not in (tmp_path / "p" / "index.html").read_text()


@pytest.mark.parametrize("options,calibrated,why", [
    (["--method", "exact"], False, "method 'exact' (validated: 'eq22')"),
    (["--tunings", "0"], False, "tunings [0.0] do not include the validated [0.0, 0.05, -0.05]"),
    (["--tunings", "0,0.05,-0.05,0.1"], True, ""),  # more tunings: a larger envelope, still inside
])
def test_options_the_campaign_did_not_validate_have_no_calibrated_value(capsys, options, calibrated, why):
    assert SHIPPED["bound_options"]["method"] == "eq22" and SHIPPED["bound_options"]["tunings"] == [0.0, 0.05, -0.05]
    proc = in_process(capsys, "table1", "-q", "--json", "--coverage", "0.99", *options)
    assert proc.returncode == 0, proc.stderr
    for r in json.loads(proc.stdout):
        if calibrated:
            assert r["factor"] == pytest.approx(shipped_factor("acceleration", GALILEO_ACC[r["label"]], 0.99))
        else:
            assert r["factor"] is None and r["calibrated_g"] is None
            assert "no calibrated value" in r["basis"] and why in r["basis"]


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_the_summary_message_carries_the_calibration_keys(galileo_feed):
    """The ``/gmss/summary`` message of the statuses (messages.py): floats by repr, None as ''."""
    from diagnostic_msgs.msg import DiagnosticArray

    from gmss_ros.nodes.messages import diagnostic_status, summary_rows

    final = _final(galileo_feed, coverage=0.99)
    msg = DiagnosticArray(status=[diagnostic_status(s) for s in final.statuses])
    acc = summary_rows(msg)
    first = final.statuses[0].values
    assert acc[0]["calibrated_g"] == repr(first["calibrated_g"]) and acc[0]["coverage"] == "0.99"
    assert float(acc[0]["calibrated_g"]) == first["calibrated_g"]  # exact round trip
    mem = {r["label"]: r for r in summary_rows(msg, "member_load")}
    assert mem["leg6_axial"]["calibrated"] == "" and mem["leg6_axial"]["factor"] == ""
    assert mem["leg6_axial"]["output_class"] == "interface_spanning" and mem["leg6_axial"]["level"] == 1  # WARN
    assert "no calibrated value" in mem["leg6_axial"]["basis"]


@pytest.mark.parametrize("damage", ["factor_nan", "factor_text", "factors_not_mapping", "payload_not_mapping"])
def test_a_damaged_factors_entry_is_one_line_naming_the_file_and_field(capsys, tmp_path, monkeypatch, damage):
    data = json.loads(json.dumps(SHIPPED))
    entry = data["factors"]["unloaded"]["eq31"]["acceleration"]["interior"]["0.99"]
    if damage == "factor_nan":
        entry["factor"] = float("nan")
    elif damage == "factor_text":
        entry["factor"] = "large"
    elif damage == "factors_not_mapping":
        data["factors"] = [1, 2]
    else:
        data["factors"]["unloaded"] = 5
    path = tmp_path / "damaged.json"
    path.write_text(json.dumps(data))
    monkeypatch.setattr(CAL, "CALIBRATION_PATH", path)
    line = _one_error_line(in_process(capsys, "table1", "-q", "--coverage", "0.99"), "table1")
    assert "damaged.json" in line and ("factors" in line)


def test_the_report_tables_verdict_lines_follow_the_calibrated_values(capsys, tmp_path):
    """With a coverage each table of the page says how its rows stand against the value the levels use: the
    member-load table of Galileo at 99 % holds 5 members without a calibrated value (the legs and the bus moments,
    interface-spanning), so its line is not OK although every raw bound holds (the former page showed it green)."""
    proc = in_process(capsys, "report", "-q", "-o", tmp_path / "r", "--coverage", "0.99")
    assert proc.returncode == 0, proc.stderr
    page = (tmp_path / "r" / "index.html").read_text()
    loads = json.loads((tmp_path / "r" / "table1_member_load.json").read_text())
    rows = loads["rows"] if isinstance(loads, dict) else loads
    none = [r for r in rows if r["calibrated"] is None]
    have = [r for r in rows if r["calibrated"] is not None]
    assert len(none) == 5 and all(r["bound"] >= r["transient"] for r in rows)
    n_ok = sum(r["calibrated"] >= r["transient"] for r in have)
    assert (f"<p class='bad'>Calibrated value (99% coverage) &ge; coupled transient at {n_ok} of {len(have)} members "
            f"that have one; {len(none)} without a calibrated value (never OK).</p>") in page
    accel = json.loads((tmp_path / "r" / "table1.json").read_text())
    accel = accel["rows"] if isinstance(accel, dict) else accel
    assert all(r["calibrated_g"] is not None and r["calibrated_g"] >= r["transient_g"] for r in accel)
    assert (f"<p class='ok'>Calibrated value (99% coverage) &ge; coupled transient at {len(accel)} of {len(accel)} "
            "output DOFs that have one.</p>") in page
    plain = in_process(capsys, "report", "-q", "-o", tmp_path / "p")
    assert plain.returncode == 0 and "Calibrated value (" not in (tmp_path / "p" / "index.html").read_text()


def test_the_campaign_report_and_cases_csv_carry_the_calibrated_values(capsys, tmp_path):
    """``gmss campaign --coverage 0.99``: cases.csv has each row's calibrated value, factor and class (the same as
    the stored case results), the HTML envelope its max calibrated value and factor, and the factors applied."""
    import csv

    from campaign_helpers import small_campaign

    path = small_campaign(tmp_path, n_events=1)
    out = tmp_path / "out"
    proc = in_process(capsys, "campaign", path, "--scheduler", "none", "-q", "-o", out, "--coverage", "0.99")
    assert proc.returncode in (0, 3), proc.stderr
    with open(out / "cases.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and {"calibrated", "factor", "output_class", "coverage"} <= set(rows[0])
    stored = {(r["case_id"], r["quantity"], r["label"]): r for r in rows}
    n = 0
    for f in (out / "cases").glob("*.json"):
        res = json.loads(f.read_text())
        for r in res["rows"]:
            got = stored[(res["case_id"], r["quantity"], r["label"])]
            want = "" if r["calibrated"] is None else repr(float(r["calibrated"]))
            assert got["calibrated"] == want and got["output_class"] == (r["output_class"] or "")
            n += 1
    assert n == len(rows)
    none = [r for r in rows if r["calibrated"] == ""]
    assert none and all(r["output_class"] == "interface_spanning_member" or r["factor"] == "" for r in none)
    page = (out / "report.html").read_text()
    assert "<th>max calibrated</th>" in page and "for 99% coverage of interior accelerations" in page
    plain = in_process(capsys, "campaign", path, "--scheduler", "none", "-q", "-o", tmp_path / "plain")
    assert plain.returncode in (0, 3)
    assert "calibrated" not in (tmp_path / "plain" / "cases.csv").read_text().splitlines()[0]
    assert "max calibrated" not in (tmp_path / "plain" / "report.html").read_text()
