"""The load rows of the bounds node's summary, ROS-free (bounds_state, messages.load_statuses).

Truth: the stated rules: a load stream that holds fewer samples than /sc/acceleration at the end is never OK
(incomplete, with the topic and counts), the acceleration rows keep their state; the final summary waits for a
lagging load stream until final_timeout; load statuses carry the LoadRow keys exactly (repr floats)."""
import math

import pytest

from gmss_ros.dynamics.monitor import LoadRow, Table1
from gmss_ros.nodes.bounds_state import SETTLE, BoundsState, Counts, Input, accept_load_block, load_state, row_verdict
from gmss_ros.nodes.stream import StreamChecker


def test_load_state_rules():
    assert load_state("final", "", "interface_force", 1000, 1000) == ("final", "")
    st, why = load_state("final", "", "member_load", 0, 1000)
    assert st == "incomplete" and "no samples received on /sc/member_load" in why
    st, why = load_state("partial", "", "interface_force", 900, 1000)
    assert st == "incomplete" and "900 of 1000 samples received on /sc/interface_force" in why
    # while running the streams may lag each other by a block: the state is the event's
    assert load_state("running", "", "interface_force", 900, 1000) == ("running", "")
    assert load_state("incomplete", "gap", "interface_force", 0, 1000) == ("incomplete", "gap")


def test_load_verdicts_in_newtons_and_no_claim_from_an_invalid_stream():
    assert row_verdict(1.0e6, 2.0e6, 2.0, "final", "", 0.0, "N") == ("ok", "transient 1e+06 N <= bound 2e+06 N "
                                                                           "(ratio 2)")
    level, text = row_verdict(3.0e6, 2.0e6, 0.67, "final", "", 0.0, "N m")
    assert level == "warn" and "3e+06 N m exceeds the GMSS bound 2e+06 N m" in text
    level, text = row_verdict(3.0e6, 2.0e6, 0.67, "incomplete", "no samples", 0.0, "N")
    assert level == "warn" and "exceeds" not in text and "not a valid load" in text
    assert row_verdict(math.nan, 2.0, 1.0, "final", "", 0.0, "N")[0] == "error"


def test_accept_load_block():
    assert not accept_load_block(0.0, None, 1e-3, 1e-3)  # no segment yet
    assert accept_load_block(0.5, 0.5, 1e-3, 1e-3) and accept_load_block(0.4999995, 0.5, 1e-3, 1e-3)
    assert not accept_load_block(0.4, 0.5, 1e-3, 1e-3)  # a block of the segment before the last reset


def _poll(st, lagging):
    """Poll as the pipeline does: the counts are settled (10 samples of 10 on both inputs, no worker)."""
    due = st.poll(Counts(10, 10, False))
    if due == SETTLE:
        due = st.poll(Counts(10, 10, False), settled=True, lagging=lagging)
    return due


class _Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_final_summary_waits_for_lagging_loads_until_the_timeout():
    clock = _Clock()
    lag = {"on": True}
    force = Input(StreamChecker("/lv/modal_force", ["m"], 1e-3))
    resp = Input(StreamChecker("/sc/acceleration", ["a"], 1e-3))
    st = BoundsState(force, resp, final_timeout=5.0, stall_timeout=5.0, clock=clock)
    st.player_status({"state": "done", "total_samples": 10})
    assert _poll(st, lag["on"]) is None  # complete, but a load stream is behind: wait
    clock.t += 1.0
    st.load_fed()  # loads progress: still within the timeout
    clock.t += 4.0
    assert _poll(st, lag["on"]) is None
    lag["on"] = False
    assert _poll(st, lag["on"]) == "final"
    # a load stream that never catches up: after final_timeout the summary is published (its load rows then
    # incomplete, load_state), the accelerations are final
    lag["on"] = True
    st2 = BoundsState(force, resp, final_timeout=5.0, stall_timeout=5.0, clock=clock)
    st2.player_status({"state": "done", "total_samples": 10})
    assert _poll(st2, lag["on"]) is None
    clock.t += 5.5
    assert _poll(st2, lag["on"]) == "final"


def test_load_statuses_key_values_round_trip():
    pytest.importorskip("diagnostic_msgs")
    from gmss_ros.nodes.diagnostics import OK, WARN
    from gmss_ros.nodes.messages import load_statuses, summary_rows

    rows = [LoadRow("member_load", "bar1", "N", 2.5e5, 4.0e5, 1.6, 4.0e5, 3.0e5, -0.05, 0.123),
            LoadRow("member_load", "bar2", "N m", 5.0e5, 4.0e5, 0.8, 4.0e5, 3.0e5, 0.0, 0.2)]
    tbl = Table1(rows=rows, bounds=None, transient_peak=None, quantity="member_load")
    out = load_statuses("bounds", "sc", {"member_load": tbl}, "final", "", {"member_load": 10}, 10, "")
    assert [s.name for s in out] == ["bounds: member_load bar1", "bounds: member_load bar2"]
    assert [s.level for s in out] == [OK, WARN]
    back = LoadRow.from_key_values([(kv.key, kv.value) for kv in out[0].values])
    assert back == rows[0]
    from diagnostic_msgs.msg import DiagnosticArray

    msg = DiagnosticArray(status=out)
    assert summary_rows(msg) == [] and len(summary_rows(msg, "member_load")) == 2 and len(summary_rows(msg, None)) == 2
    lagging = load_statuses("bounds", "sc", {"member_load": tbl}, "final", "", {"member_load": 3}, 10, "")
    assert all(s.level == WARN and "incomplete" in s.message for s in lagging)
