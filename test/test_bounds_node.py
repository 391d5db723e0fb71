"""Bounds node in-process: the final summary equals table1() on the same data; stream faults are reported.

Truth: :func:`gmss_ros.dynamics.table1` on the whole record (its own batch coupled
transient and LV-alone analysis), independent of the streaming nodes.
"""
import json

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from gmss_ros.dynamics import table1
from gmss_ros.io.bag import write_force_bag
from gmss_ros.io.blocks import decode_block, encode_block
from gmss_ros.nodes._common import block_publisher_qos, latched_qos
from gmss_ros.nodes.bounds import BoundsNode, decode_envelope, summary_rows
from gmss_ros.nodes.coupling import CouplingNode
from gmss_ros.nodes.player import Player
from galileo_nodes import ACC, LV_FILE, SC_FILE, final_rows, galileo_slice, model_parameters, play_in_process

MODAL = "/lv/modal_force"
NUMERIC = ("transient_g", "bound_g", "ratio", "eq31_g", "eq32_g")




@pytest.fixture(scope="module")
def galileo():
    """Galileo models and 1000 samples (0.2 s) of its liftoff modal forces."""
    return galileo_slice()


_models = model_parameters
_final = final_rows


def _assert_rows_equal(rows, ref_rows):
    assert [r["label"] for r in rows] == [r["label"] for r in ref_rows]
    for r, ref in zip(rows, ref_rows):
        assert r["node"] == str(ref["node"]) and r["dof"] == str(ref["dof"])
        for k in NUMERIC:
            got, want = float(r[k]), float(ref[k])
            assert got == pytest.approx(want, rel=1e-9, abs=0), (r["label"], k, got, want)




@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_player_coupling_bounds_final_summary_equals_table1(ros_env, tmp_path, galileo):
    g = galileo
    bag = write_force_bag(tmp_path / "short", g.t, g.F, modal_channels=list(g.lv.mode_labels), block_size=100)
    coupling = ros_env.add(CouplingNode(context=ros_env.context, parameter_overrides=_models()))
    bounds = ros_env.add(
        BoundsNode(context=ros_env.context, parameter_overrides=_models(publish_rate=20.0, design_limit_g=1.0))
    )
    env_col = ros_env.collector("/gmss/envelope", Float64MultiArray, latched_qos())
    player = ros_env.add(
        Player(context=ros_env.context, parameter_overrides=[Parameter("bag", value=str(bag)),
                                                            Parameter("rate", value=0.0),
                                                            Parameter("start_paused", value=True)])
    )
    # every reliable endpoint matched before the first block: player->coupling, player->bounds, coupling->bounds
    assert ros_env.spin_until(
        lambda: player._pub_modal.get_subscription_count() >= 2
        and coupling._pubs[ACC].get_subscription_count() >= 1, 10
    )
    assert ros_env.call(Trigger, "/player/resume").success
    summary = ros_env.collector("/gmss/summary", DiagnosticArray, latched_qos())
    assert ros_env.spin_until(lambda: _final(summary) is not None, 30), "no final summary"
    rows = _final(summary)
    assert all(r["state"] == "final" for r in rows)
    assert all(r["force_samples"] == r["response_samples"] == "1000" for r in rows)

    ref = table1(g.sc, g.lv, g.F, g.dt)
    _assert_rows_equal(rows, ref.rows)
    assert len(rows) == 18  # default: every node, DOF 1-3
    # levels: transient <= bound -> OK unless above the 1 g design limit -> ERROR
    for r, want in zip(rows, ref.rows):
        expect = 2 if want["transient_g"] > 1.0 else (1 if want["transient_g"] > want["bound_g"] else 0)
        assert r["level"] == expect, r
    assert "shorter than one period" in rows[0]["notes"]  # 0.2 s record: the library's caveat is reported
    # loads: own statuses after the Table-1 rows, equal to table1 on the same forces, same states
    final_msg = next(m for m in reversed(summary.messages) if summary_rows(m) and summary_rows(m)[0]["state"] == "final")
    for q in ("interface_force", "member_load"):
        lrows = summary_rows(final_msg, q)
        want = table1(g.sc, g.lv, g.F, g.dt, quantity=q).rows
        assert [r["label"] for r in lrows] == [w["label"] for w in want] and len(lrows) > 0
        for r, w in zip(lrows, want):
            assert r["name"] == f"bounds: {q} {w['label']}" and r["state"] == "final", (r["reason"], r["load_samples"])
            assert r["unit"] == w["unit"]
            assert r["load_samples"] == "1000" and r["level"] == (1 if w["transient"] > w["bound"] else 0)
            for k in ("transient", "bound", "eq33", "eq34"):
                assert float(r[k]) == pytest.approx(w[k], rel=1e-9, abs=1e-12 * w["bound"]), (q, k)
            assert float(r["tuning"]) == w["tuning"] and float(r["t_peak"]) == pytest.approx(w["t_peak"] + g.t[0])
    assert len(summary_rows(final_msg, None)) == 18 + 9 + 7
    # validation status: outputs of a class the validation campaign did not find bounded (>= 95 %) are marked as estimates.
    # The shipped campaign summary (read here directly): interior accelerations bounded, interface DOFs not.
    import json

    from gmss_ros.dynamics.validation_status import SUMMARY_PATH
    classes = json.loads(SUMMARY_PATH.read_text())["status"]["unloaded"]["eq31"]["acceleration"]
    want_status = {"interior": classes["interior"]["status"], "interface": classes["interface"]["status"]}
    assert want_status == {"interior": "bound", "interface": "estimate, not bounded in validation"}
    interface = set(g.sc.interface_labels)  # n6..n8: the Galileo SC's interface DOFs
    for r in rows:
        cls = "interface" if r["label"] in interface else "interior"
        assert r["validation"] == want_status[cls], r
        assert r["message"].endswith("(estimate, not bounded in validation)") == (cls == "interface"), r["message"]

    # a late subscriber still gets the final summary (transient_local)
    late = ros_env.collector("/gmss/summary", DiagnosticArray, latched_qos(), node=ros_env.node("late"))
    assert late.wait_for(1, 5)
    _assert_rows_equal(summary_rows(late.last()), ref.rows)
    assert summary_rows(late.last())[0]["state"] == "final"

    # running bounds block and SRS envelope layouts
    bcol = ros_env.collector("/gmss/bounds", Float64MultiArray, latched_qos())
    assert bcol.wait_for(1, 5)
    t, v, ch = decode_block(bcol.last())
    assert ch[:3] == ["n1_d1.transient", "n1_d1.eq31", "n1_d1.eq32"] and len(ch) == 3 * g.sc.n_out
    assert t[0] == pytest.approx(g.t[-1])
    # rtol 1e-9; entries at round-off level (~1e-12 of the largest: outputs this event does not excite) differ by
    # round-off between the streamed batches and the one-batch table1, so they get an absolute tolerance
    for got, want in ((v[0, 0::3], ref.transient_peak), (v[0, 1::3], ref.bounds.A_eq31.max(axis=0))):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
    assert env_col.wait_for(1, 5)
    freq, env, names = decode_envelope(env_col.last())
    assert names == list(g.sc.labels) and env.shape == (freq.size, g.sc.n_out)
    # the one SRS grid of the node and `gmss report`: from 0.5 Hz, below the lowest coupled mode (0.73 Hz)
    from gmss_ros.report import srs_frequencies

    np.testing.assert_array_equal(freq, srs_frequencies(sample_rate=1.0 / g.dt))
    assert freq[0] == pytest.approx(0.5) and freq[0] < np.sort(g.system.frequencies_hz())[6]
    assert np.all(np.diff(freq) > 0) and np.all(env >= 0)
    # SRS at high frequency tends to the peak acceleration (rigid oscillator)
    assert bounds.pipeline.srs.n_samples == 1000


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_bounds_faults_reset_and_final_after_loop(ros_env, galileo):
    g = galileo
    sc, lv, t, F = g.sc, g.lv, g.t, g.F
    bounds = ros_env.add(
        BoundsNode(context=ros_env.context, parameter_overrides=_models(dt=g.dt, publish_rate=10.0))
    )
    pf = ros_env.probe.create_publisher(Float64MultiArray, MODAL, block_publisher_qos())
    pa = ros_env.probe.create_publisher(Float64MultiArray, ACC, block_publisher_qos())
    ps = ros_env.probe.create_publisher(String, "/player/status", latched_qos())
    diag = ros_env.collector("/diagnostics", DiagnosticArray, 100)
    summary = ros_env.collector("/gmss/summary", DiagnosticArray, latched_qos())
    for p in (pf, pa, ps):
        assert ros_env.wait_for_match(p, 1)
    modes, labels = list(lv.mode_labels), list(sc.labels)

    def acc(a, b):  # the coupled response from rest at sample a
        return g.system.integrator(g.dt).step(F[a:b]).sc_acceleration(0)

    # segment 1: [0, 100), then a gap: [200, 300) on both inputs -> new segment at t[200]
    pf.publish(encode_block(t[0:100], F[0:100], modes))
    pa.publish(encode_block(t[0:100], acc(0, 100), labels))
    pf.publish(encode_block(t[200:300], F[200:300], modes))
    pa.publish(encode_block(t[200:300], acc(200, 300), labels))
    # bad blocks: wrong channel count (force), NaN (response)
    pf.publish(encode_block(t[300:400], F[300:400, :10], modes[:10]))
    bad = acc(200, 400)[100:]
    bad[3, 2] = np.nan
    pa.publish(encode_block(t[300:400], bad, labels))
    # loop: back to t[0], 400 samples on both; response published first for the first block (any order works)
    full = acc(0, 400)
    pa.publish(encode_block(t[0:100], full[0:100], labels))
    for a in range(0, 400, 100):
        pf.publish(encode_block(t[a : a + 100], F[a : a + 100], modes))
        if a:
            pa.publish(encode_block(t[a : a + 100], full[a : a + 100], labels))
    ps.publish(String(data=json.dumps({"state": "done", "event": "done", "total_samples": 400, "total_blocks": 4})))

    assert ros_env.spin_until(lambda: _final(summary) is not None, 20), "no final summary"
    rows = _final(summary)
    assert rows[0]["state"] == "final"
    _assert_rows_equal(rows, table1(sc, lv, F[0:400], g.dt).rows)

    def inputs():
        sts = [s for m in diag.messages for s in m.status if s.name == "bounds: inputs"]
        return [s.message for s in sts], [s.level[0] for s in sts]

    # /diagnostics is another topic: its event reports may arrive after the summary
    assert ros_env.spin_until(lambda: sum("monitor reset" in m for m in inputs()[0]) >= 2, 5), inputs()[0]
    msgs, levels = inputs()
    assert any("10 channels but the model expects 63" in m for m in msgs), msgs
    assert any("NaN" in m and ACC in m for m in msgs), msgs
    resets = [m for m, lv_ in zip(msgs, levels) if lv_ == 1 and "monitor reset" in m]
    assert len(resets) == 2 and "gap" in resets[0] and "went back" in resets[1], resets
    assert bounds.resets == 2
    assert bounds.pipeline.force.checker.blocks_bad == 1 and bounds.pipeline.response.checker.blocks_bad == 1
    # the node is still alive and reporting after the faults
    n = len(diag)
    assert ros_env.spin_until(lambda: len(diag) > n, 2)


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_an_incomplete_end_with_an_empty_segment_is_still_published(ros_env, galileo):
    """Data came but the current segment holds no responses at the end of the bag (here: forces from mid-event,
    no coupling node; on a stand: two players' interleaved blocks restarting the segment just before the end).
    The end is ``incomplete`` on ``/gmss/summary`` with every reason, NaN rows at ERROR: not silence, and not
    "no data received"."""
    g = galileo
    sc, lv, t, F = g.sc, g.lv, g.t, g.F
    bounds = ros_env.add(BoundsNode(context=ros_env.context,
                                    parameter_overrides=_models(dt=g.dt, publish_rate=10.0, final_timeout=1.0)))
    pf = ros_env.probe.create_publisher(Float64MultiArray, MODAL, block_publisher_qos())
    pi = ros_env.probe.create_publisher(String, "/lv/event_info", latched_qos())
    ps = ros_env.probe.create_publisher(String, "/player/status", latched_qos())
    summary = ros_env.collector("/gmss/summary", DiagnosticArray, latched_qos())
    for p in (pf, pi, ps):
        assert ros_env.wait_for_match(p, 1)
    pi.publish(String(data=json.dumps({"event_id": "e1", "sample_rate_hz": 1.0 / g.dt, "first_sample_time_s": 0.0,
                                       "play_samples": 400})))
    assert ros_env.spin_until(lambda: bounds.pipeline.bounds_state.event is not None, 5)
    for a in range(100, 400, 100):
        pf.publish(encode_block(t[a:a + 100], F[a:a + 100], list(lv.mode_labels)))
    ps.publish(String(data=json.dumps({"state": "done", "event": "done", "total_samples": 400, "total_blocks": 4})))
    assert ros_env.spin_until(lambda: _final(summary) is not None, 20), "no end-of-bag summary"
    rows = _final(summary)
    assert rows[0]["state"] == "incomplete" and len(rows) == len(table1(sc, lv, F[:10], g.dt).rows)
    reason = rows[0]["reason"]
    assert "of the event not received on /lv/modal_force" in reason, reason
    assert "no response samples in the current segment" in reason, reason
    assert all(np.isnan(float(r["transient_g"])) and np.isnan(float(r["bound_g"])) for r in rows), rows[0]
    levels = [st.level[0] for st in summary.messages[-1].status]
    assert levels and all(level == 2 for level in levels), levels


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_bounds_node_and_table1_agree_on_the_level_of_every_output(ros_env, tmp_path):
    """One verdict rule: the same bag and options through player -> coupling -> bounds (in process) and through
    ``gmss table1`` (its default ``--dofs paper`` table, every paper DOF bounded): the node's worst summary level
    is the level of table1's verdict line, and each output's level equals the one table1's verdict uses
    (``summary_levels``).  With ``design_limit_g`` 2.2 g this event has one ERROR (n7_d1 above the limit) and one
    WARN (n8_d1 above its bound), both outside the paper's DOFs: table1 used to say "bound >= transient at all 9
    DOFs"."""
    import io
    from contextlib import redirect_stdout

    from campaign_helpers import unbounded_event_bag
    from gmss_ros import cli, inputs
    from gmss_ros.dynamics.monitor import LEVELS, summary_levels
    from gmss_ros.report import run_analysis

    limit = 2.2
    bag = unbounded_event_bag(tmp_path / "event13")
    node_rows = play_in_process(ros_env, bag, design_limit_g=limit)
    assert {r["state"] for r in node_rows} == {"final"}, {r["reason"] for r in node_rows}
    node = {(r.get("quantity", "acceleration"), r["label"]): r["level"] for r in node_rows}
    assert len(node) == 18 + 9 + 7  # every output: the node's default summary
    assert all(v == 0 for (q, lab), v in node.items() if q == "acceleration" and lab[:3] in ("n1_", "n2_", "n3_"))

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli.main(["table1", "-q", "--bag", str(bag), "--sc", str(SC_FILE), "--lv", str(LV_FILE),
                       "--design-limit-g", str(limit)])
    assert rc == 0
    out = buf.getvalue().strip().splitlines()
    word = out[-1].split(":")[0]
    assert word == ["OK", "WARN", "ERROR"][max(node.values())] == "ERROR", out[-1]
    # each output: the level table1's verdict gives it (the same rule on the offline analysis) is the node's
    inp = inputs.load_inputs(sc=SC_FILE, lv=LV_FILE, bag=bag)
    a = run_analysis(inp.sc, inp.lv, inp.times, inp.modal_force, quantities="all")
    offline = {(x.quantity, x.label): LEVELS.index(x.level) for x in summary_levels(a.spacecraft, a.tables, limit)}
    assert offline == node
    assert {k for k, v in node.items() if v} == {("acceleration", "n7_d1"), ("acceleration", "n8_d1")}
    assert node[("acceleration", "n7_d1")] == 2 and node[("acceleration", "n8_d1")] == 1
    assert "n7_d1" in out[-1] and "n8_d1" in out[-1]
