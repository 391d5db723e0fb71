"""ROS-free stream bookkeeping (gmss_ros.nodes.stream): event announcements, missing starts, absurd values.

Truth: hand-written announcements and blocks whose defects are known by construction.
"""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from gmss_ros.io.blocks import encode_block, encode_block_cdr
from gmss_ros.io.force_bag_rules import TIME_TOLERANCE
from gmss_ros.nodes.params import BOUNDS, COUPLING
from gmss_ros.nodes.stream import VALUE_LIMIT, EventInfo, StreamChecker, missing_start


def test_event_info_parses_the_players_announcement():
    text = json.dumps({"sample_rate_hz": 5000.0, "event_id": "ab12", "first_sample_time_s": 0.25,
                       "play_samples": 1000, "partial": "partial replay: ...", "channels": ["R1"]})
    info = EventInfo.from_json(text)
    assert info == EventInfo("ab12", 1 / 5000.0, 0.25, 1000, "partial replay: ...")
    # a foreign publisher: only what it says is known
    assert EventInfo.from_json('{"sample_rate_hz": 100}') == EventInfo(None, 0.01, None, None, "")
    for bad in ("not json", "[1, 2]", "null"):
        assert EventInfo.from_json(bad) is None
    odd = EventInfo.from_json('{"sample_rate_hz": -1, "play_samples": true, "first_sample_time_s": "x"}')
    assert odd.dt is None and odd.n_samples is None and odd.first_time is None


def test_missing_start_within_tolerance():
    ev = EventInfo("e", 1e-3, 0.0, 100, "")
    assert missing_start(ev, 0.0, 1e-3, 1e-3) == 0.0
    assert missing_start(ev, 0.5e-6, 1e-3, 1e-3) == 0.0  # within 1e-3 of a sample interval
    assert missing_start(ev, 0.34, 1e-3, 1e-3) == pytest.approx(0.34)
    assert missing_start(None, 0.34, 1e-3, 1e-3) == 0.0  # nothing announced: nothing known
    assert missing_start(EventInfo(), 0.34, 1e-3, 1e-3) == 0.0


@pytest.mark.parametrize("raw", [False, True])
def test_absurd_values_are_rejected_on_both_decode_paths(raw):
    names = ["a", "b"]
    chk = StreamChecker("/x", names, 0.01)
    t = np.arange(4) * 0.01
    good = np.ones((4, 2))
    enc = (lambda tt, v: encode_block_cdr(tt, v, names)) if raw else (lambda tt, v: encode_block(tt, v, names))
    assert chk.check(enc(t, good)).kind == "first"  # (raw: the label bytes are now known: fast path next)
    huge = good.copy()
    huge[2, 1] = 1e308  # finite, but no physical load: the integration would overflow
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing printed as a RuntimeWarning either
        v = chk.check(enc(t + 0.04, huge))
    assert v.kind == "bad" and "exceeds 1e+100" in v.message and "channel 'b'" in v.message, v.message
    assert chk.check(enc(t + 0.04, -0.5 * VALUE_LIMIT * good)).accepted  # large but below the limit


def test_start_event_forgets_the_stream_and_takes_the_new_interval():
    names = ["a"]
    chk = StreamChecker("/x", names, 1e-3)
    assert chk.check(encode_block_cdr(np.arange(5) * 1e-3, np.zeros((5, 1)), names)).kind == "first"
    chk.start_event(2e-4)
    v = chk.check(encode_block_cdr(np.arange(5) * 2e-4, np.zeros((5, 1)), names))
    assert v.kind == "first" and chk.dt == 2e-4


def test_node_tables_use_the_force_bag_rule_tolerance():
    for info in (COUPLING, BOUNDS):
        spec = next(p for p in info.parameters if p.name == "time_tolerance")
        assert spec.default == TIME_TOLERANCE
    assert StreamChecker("/x", ["a"]).tolerance == TIME_TOLERANCE


def test_streaming_integrator_reports_an_overflowed_state():
    """Defence in depth behind VALUE_LIMIT: a block that overflows the recursion is visible as non-finite."""
    from gmss_ros.dynamics import LaunchVehicle, couple

    lv = LaunchVehicle(np.eye(2), np.array([0.0, 10.0]), np.array([0.0, 0.02]), np.ones((1, 2)))
    integ = couple(lv).integrator(1e-3)
    integ.step(np.ones((3, 2)))
    assert integ.finite()
    with np.errstate(all="ignore"):
        integ.step(np.full((3, 2), 1e308))
    assert not integ.finite()
    integ.reset()
    assert integ.finite()


def test_two_publishers_are_reported_again_after_a_new_event():
    """A second player's /lv/event_info starts a new event; while both still publish, the mix is an error again."""
    from gmss_ros.nodes.stream import ResponseValidity

    v = ResponseValidity("/lv/modal_force")
    assert v.publishers(1) == []
    first = v.publishers(2)
    assert [lvl for lvl, _ in first] == ["error"] and "2 publishers on /lv/modal_force" in first[0][1]
    assert v.publishers(2) == []  # said once per change of the count
    v.new_event()
    assert v.error == ""
    again = v.publishers(2)
    assert [lvl for lvl, _ in again] == ["error"] and v.error == again[0][1]
    assert v.publishers(1) == [] and v.error  # the responses of the mixed stream stay invalid
