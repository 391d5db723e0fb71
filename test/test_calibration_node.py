"""The bounds node with ``coverage`` 0.99 (in process, player -> coupling -> bounds): the summary carries the
calibrated values, the startup log names the factors, and each output's level is the one ``gmss table1
--coverage 0.99`` gives it on the same bag (one verdict rule).

Truth: ``gmss table1`` / :func:`gmss_ros.dynamics.monitor.summary_levels` on the offline analysis of the bag (its
own batch transient and LV-alone analysis); the factors of the shipped file read as JSON.
"""
import io
import json
from contextlib import redirect_stdout

import pytest

from galileo_nodes import LV_FILE, SC_FILE, play_in_process
from ros_helpers import REPO

SHIPPED = json.loads((REPO / "gmss_ros" / "data" / "gmss_calibration.json").read_text())


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_bounds_node_with_coverage_and_table1_agree_on_every_calibrated_level(ros_env, tmp_path):
    from campaign_helpers import unbounded_event_bag
    from gmss_ros import cli, inputs
    from gmss_ros.dynamics.monitor import LEVELS, summary_levels
    from gmss_ros.dynamics.options import BoundOptions
    from gmss_ros.report import run_analysis

    bag = unbounded_event_bag(tmp_path / "event13")  # n8_d1 (an interface DOF) above its raw bound: 0.976
    rows = play_in_process(ros_env, bag, coverage=0.99)
    assert {r["state"] for r in rows} == {"final"}
    node = {(r.get("quantity", "acceleration"), r["label"]): r["level"] for r in rows}
    by = {(r.get("quantity", "acceleration"), r["label"]): r for r in rows}
    # n8_d1 exceeds its raw bound, not the interface factor x bound: OK against the calibrated value
    n8 = by[("acceleration", "n8_d1")]
    fac = SHIPPED["factors"]["unloaded"]["eq31"]["acceleration"]["interface"]["0.99"]["factor"]
    assert float(n8["transient_g"]) > float(n8["bound_g"]) and float(n8["factor"]) == pytest.approx(fac)
    assert n8["level"] == 0 and n8["output_class"] == "interface"
    assert by[("member_load", "leg6_axial")]["calibrated"] == "" and node[("member_load", "leg6_axial")] == 1

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli.main(["table1", "-q", "--bag", str(bag), "--sc", str(SC_FILE), "--lv", str(LV_FILE),
                       "--coverage", "0.99"])
    assert rc == 0
    verdict = buf.getvalue().strip().splitlines()[-1]
    assert verdict.split(":")[0] == ["OK", "WARN", "ERROR"][max(node.values())] == "WARN"
    inp = inputs.load_inputs(sc=SC_FILE, lv=LV_FILE, bag=bag)
    a = run_analysis(inp.sc, inp.lv, inp.times, inp.modal_force, quantities="all",
                     options=BoundOptions(coverage=0.99))
    offline = {(x.quantity, x.label): LEVELS.index(x.level) for x in summary_levels(a.spacecraft, a.tables)}
    assert offline == node
