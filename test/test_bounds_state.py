"""The bounds node's event state machine (``gmss_ros.nodes.bounds_state``) with plain pytest, no rclpy.

Blocks are real serialized blocks checked by :class:`StreamChecker`; the monitor is a pair of sample
counters, the worker thread a list of force batches that count only once the worker is waited for (when
``poll`` returns ``SETTLE``), and the clock a number the test advances.  Each test drives the state as the
pipeline does (place, feed, poll) and checks the state, the reason and the reports against what the bounds
node's documentation promises.
"""
import subprocess
import sys

import numpy as np
import pytest

from gmss_ros.io.blocks import encode_block_cdr
from gmss_ros.nodes.bounds_state import SETTLE, BoundsState, Counts, Input, row_verdict
from gmss_ros.nodes.stream import EventInfo, StreamChecker

DT = 1e-3
N_BLOCK = 10


class Sim:
    """The node around the state: counters for the monitor, a worker queue, a clock."""

    def __init__(self, final_timeout=10.0, stall_timeout=5.0):
        self.now = 100.0
        self.nf = self.nr = 0
        self.inflight = []  # force samples submitted, not yet counted
        self.waits = 0
        self.force = Input(StreamChecker("/lv/modal_force", ["m1", "m2"], DT))
        self.response = Input(StreamChecker("/sc/acceleration", ["a1"], DT))
        self.state = BoundsState(self.force, self.response, final_timeout=final_timeout,
                                 stall_timeout=stall_timeout, clock=lambda: self.now)
        self.reports = self.state.reports  # (never drained here: every report stays)
        self.state.dt = DT

    def counts(self):
        return Counts(self.nf, self.nr, bool(self.inflight))

    def poll(self, stall=False, lagging=False):
        """The state's poll as the pipeline calls it: on SETTLE, wait for the worker and poll again."""
        due = self.state.poll(self.counts(), stall=stall)
        if due == SETTLE:
            self.wait_worker()
            due = self.state.poll(self.counts(), settled=True, lagging=lagging)
        return due

    def published(self, state):
        return self.state.published(state, self.counts())

    def wait_worker(self):
        self.waits += 1
        self.harvest()

    def harvest(self):
        """The worker finished every batch submitted so far (the node counts them at its next callback)."""
        for n, t in self.inflight:
            self.nf += n
            self.state.fed(self.force, n, t)
        self.inflight = []

    def block(self, inp, k0, n=N_BLOCK, worker_done=True):
        """Check the block of samples k0..k0+n-1 on ``inp`` and place it; feed it when placed (``worker_done``:
        the force batches submitted so far are finished and counted first, as at a node callback)."""
        if worker_done:
            self.harvest()
        times = np.arange(k0, k0 + n) * DT
        width = len(inp.checker.channels)
        v = inp.checker.check(encode_block_cdr(times, np.ones((n, width)), list(inp.checker.channels)))
        assert v.accepted, v.message
        where = self.state.place(inp, v)
        if where == "new":
            self.wait_worker()
            was = self.state.segment
            if self.state.new_segment(inp, v):
                self.nf = self.nr = 0  # monitor reset
            self.state.segment_started(inp, v, was)
        if where == "discard":
            return where
        if inp is self.force:
            self.inflight.append((n, float(times[-1])))
        else:
            self.nr += n
            self.state.fed(inp, n, float(times[-1]))
        return where

    def reject(self, inp, k0, n=N_BLOCK, value=1e200):
        """A block the checker rejects (|value| above the limit), handled as the node does."""
        times = np.arange(k0, k0 + n) * DT
        v = inp.checker.check(encode_block_cdr(times, np.full((n, len(inp.checker.channels)), value),
                                               list(inp.checker.channels)))
        assert not v.accepted
        self.state.arrived()
        self.state.rejected(inp, v)
        return v

    def play(self, k0, k1, inputs=None):
        for k in range(k0, k1, N_BLOCK):
            for inp in inputs or (self.force, self.response):
                self.block(inp, k)

    def announce(self, total):
        return self.state.player_status({"state": "done", "total_samples": total})


def test_whole_event_is_final_once_every_sample_is_in_and_the_worker_is_waited_for_only_then():
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=100))
    s.play(0, 90)
    assert s.announce(100)
    s.waits = 0
    assert s.poll() is None and s.waits == 0  # responses still to come: the worker keeps running
    s.block(s.force, 90)
    assert s.poll() is None and s.waits == 0
    s.block(s.response, 90, worker_done=False)
    assert s.inflight and s.nf == 90  # the last force batch is still with the worker
    assert s.poll() == "final" and s.waits == 1 and s.nf == 100
    assert s.published("final") == "final summary: 100 force / 100 response samples of 100 announced"
    assert s.state.state == "final" and s.state.reason() == "" and s.reports == []
    assert s.poll() is None  # published once


def test_partial_replay_is_partial_with_its_reason():
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=50, partial="duration 0.05 s"))
    s.play(0, 50)
    s.announce(50)
    assert s.poll() == "partial"
    s.published("partial")
    assert s.state.state == "partial" and s.state.reason() == "duration 0.05 s"


def test_a_segment_starting_mid_event_is_incomplete_at_once_and_published_once_caught_up():
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=100))
    s.play(30, 60)
    assert s.state.state == "incomplete"
    assert [lv for lv, _ in s.reports] == ["error"]
    assert "first 0.03 s of the event not received on /lv/modal_force" in s.reports[0][1]
    s.announce(100)
    # tainted: due once both inputs reached the event's last sample (t = 0.099 s), not before
    assert s.poll() is None
    s.play(60, 100)
    assert s.poll() == "incomplete"
    assert "does not start at the event's first sample" in s.published("incomplete")


def test_a_tainted_segment_that_never_reaches_the_end_is_published_at_the_timeout():
    s = Sim(final_timeout=2.0)
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=100))
    s.play(30, 60)
    s.announce(100)
    assert s.poll() is None
    s.now += 2.5
    assert s.poll() == "incomplete"


def test_a_first_response_block_before_the_segment_start_is_not_joined():
    """The forces of a mid-event segment arrive first; responses from before its start are discarded."""
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=100))
    s.play(30, 60, inputs=(s.force,))
    assert s.block(s.response, 0) == "discard" and s.block(s.response, 10) == "discard"
    assert s.block(s.response, 30) != "discard"
    s.harvest()
    assert s.nr == 10 and s.nf == 30


def test_missing_samples_time_out_as_incomplete_with_the_counts():
    s = Sim(final_timeout=2.0)
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=100))
    s.play(0, 80)
    s.announce(100)
    assert s.poll() is None
    s.now += 1.9
    assert s.poll() is None
    s.now += 0.2
    assert s.poll() == "incomplete"
    assert "80 force / 80 response samples of 100 announced arrived within 2 s" in s.state.reason()


def test_end_of_bag_with_nothing_received_is_no_data_after_the_timeout_and_published():
    """Published (NaN rows, ERROR) so that a watcher waiting for an end state (``gmss stand --once``, the pytest
    plugin's ``final()``) ends; it used to be only reported, and such a watcher waited forever."""
    s = Sim(final_timeout=1.0)
    s.announce(100)
    assert s.poll() is None and s.state.final_state is None
    s.now += 1.5
    assert s.poll() == "no_data"
    s.published("no_data")
    assert s.state.state == "no_data" and s.reports[-1][0] == "error"
    assert "no data received" in s.reports[-1][1] and "was this node started after the player?" in s.reports[-1][1]
    assert "no data received" in s.state.reason()
    s.now += 5.0
    assert s.poll() is None
    assert len(s.reports) == 1  # said once


def test_silence_before_the_end_of_bag_is_stalled_and_data_again_clears_it():
    s = Sim(stall_timeout=5.0)
    s.state.player_status({"state": "playing"})
    s.play(0, 50)
    s.now += 4.0
    s.poll(stall=True)
    assert s.state.state == "running"
    s.now += 2.0
    s.poll(stall=True)
    assert s.state.state == "stalled" and "stalled: no data for 6.0 s since t=0.049 s" in s.state.reason()
    s.state.data_again()
    assert s.state.state == "running" and s.reports[-1] == ("warn", "data received again after the stall")


def test_a_node_that_gets_nothing_says_so_once_and_is_no_data():
    s = Sim(stall_timeout=5.0)
    s.now += 6.0
    s.poll(stall=True)
    s.poll(stall=True)
    assert s.state.state == "no_data" and len(s.reports) == 1 and s.reports[0][0] == "warn"


def test_a_next_player_waiting_for_its_subscribers_is_not_a_stall():
    """The README recipe's second run: after a final summary a new player announces its event, then waits
    for its subscribers (3-s settle and matching, longer on a loaded host) before its first block.  Found in CI:
    the player's "waiting" status said state "playing", and 5 s later the node reported "stalled" with
    0 samples of the new event.  Silence is a stall only after the player said it started."""
    s = Sim(stall_timeout=5.0)
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=40))
    s.state.player_status({"state": "playing", "event": "start"})
    s.play(0, 40)
    s.announce(40)
    assert s.poll(stall=True) == "final"
    s.published("final")
    assert s.state.event_info(EventInfo(event_id="e2", dt=DT, first_time=0.0, n_samples=40))
    s.state.new_event()
    s.nf = s.nr = 0  # (the node resets the monitor)
    for status in ({"state": "waiting", "event": "waiting"}, {"state": "playing", "event": "waiting"}):
        s.state.player_status(status)  # (the second: what players before the "waiting" state said)
        s.now += 8.0
        s.poll(stall=True)
        assert s.state.state == "running" and not s.state.stalled, s.reports
    assert not any(level == "error" for level, _ in s.reports), s.reports
    assert not any("no data received" in text for _, text in s.reports), s.reports  # the player said why
    s.state.player_status({"state": "playing", "event": "start"})
    s.now += 6.0
    s.poll(stall=True)
    assert s.state.state == "stalled" and "0 force / 0 response samples of 40" in s.state.reason()


def test_a_loop_starts_a_new_segment_and_the_other_input_joins_at_its_own_restart():
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=40))
    s.play(0, 40)
    assert s.block(s.force, 0) == "new" and s.state.segment == 2 and s.state.resets == 1
    assert s.reports[-1][0] == "warn" and "monitor reset, new segment from t=0 s" in s.reports[-1][1]
    assert s.nr == 0 and s.force.fed == 40 and s.inflight and s.response.need_restart
    # the response stream's old pass is discarded until it, too, goes back in time
    assert s.block(s.response, 40) == "discard" and s.response.discarded == N_BLOCK
    assert s.block(s.response, 0) == "feed" and s.state.state == "running"


def test_a_gap_in_the_responses_taints_the_segment_and_is_fed():
    s = Sim()
    s.play(0, 20)
    assert s.block(s.response, 30) == "feed"
    assert s.state.state == "incomplete" and "missing from the transient maxima" in s.state.reason()


def test_a_new_event_forgets_the_previous_one():
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=100))
    s.play(30, 40)
    assert s.state.state == "incomplete"
    assert s.state.event_info(EventInfo(event_id="e2", dt=DT, first_time=0.0, n_samples=100))
    s.state.new_event()
    assert s.state.state == "running" and s.state.segment_start is None and s.state.announced is None


@pytest.mark.parametrize("tr,bd,state,level", [
    (float("nan"), 1.0, "final", "error"), (1.0, float("inf"), "running", "error"),
    (5.0, 3.0, "final", "error"), (2.5, 2.0, "final", "warn"), (1.0, 2.0, "final", "ok"),
    (5.0, 3.0, "incomplete", "warn"), (1.0, 3.0, "stalled", "warn"), (float("nan"), 3.0, "incomplete", "error"),
])
def test_row_verdict_levels(tr, bd, state, level):
    lv, text = row_verdict(tr, bd, bd / tr, state, "why", limit=4.0)
    assert lv == level
    if state not in ("running", "final") and level == "warn":
        assert "exceeds" not in text and f"not a valid load ({state}: why)" in text


def test_the_state_modules_import_without_rclpy():
    code = ("import sys, gmss_ros.nodes.bounds_state, gmss_ros.nodes.stream, gmss_ros.nodes.topics, "
            "gmss_ros.nodes.models; bad = [m for m in sys.modules if m.startswith('rclpy')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_network_gap_on_both_inputs_ends_incomplete_with_the_gap_whichever_input_comes_back_first():
    """A link outage past the DDS lease (test_multihost): both inputs jump forward.  The coupling node (on this
    node's host) re-matched the player first, so responses after the gap arrive before the forces after it; the
    new segment starts at the force's first block after the gap and the responses join it there (they must not
    wait for a restart that never comes: the summary would stay without a table, 'no data')."""
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=400))
    s.play(0, 100)
    for k in (300, 310, 320, 330):  # responses first: a gap in them, integrated from rest, ahead of the forces
        assert s.block(s.response, k) == "feed"
    assert s.block(s.force, 320) == "new" and s.state.segment == 2  # the forces' gap starts a new segment
    assert not s.response.need_restart
    assert s.block(s.force, 330) == "feed"
    s.play(340, 400)
    assert s.announce(400)
    assert s.poll() == "incomplete", s.state.reason()
    assert "time gap" in s.state.reason() and "t=0.32" in s.state.reason(), s.state.reason()
    assert s.nr > 0 and s.nf > 0  # a table exists: the summary says what was lost instead of 'no data'


def test_no_table_is_reported_once():
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=40))
    s.play(0, 40)
    s.published(None)
    s.published(None)
    assert [t for _, t in s.reports].count("end of bag: no data received on /lv/modal_force and/or /sc/acceleration") == 1


# ------------------------------------------------------------------ rejected blocks


def test_every_block_rejected_ends_incomplete_within_stall_timeout_with_the_count_and_the_reason():
    """A bag of 1e200 forces: every block is rejected, nothing is ever fed.  The end state is published
    ``stall_timeout`` after the end of the bag (it used to be never: ``no_data`` was only reported, after
    ``final_timeout``, asking whether the node was started after the player although the data had arrived)."""
    s = Sim(final_timeout=10.0, stall_timeout=5.0)
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=100))
    s.state.player_status({"state": "playing", "event": "start"})
    for k in range(0, 100, N_BLOCK):
        s.reject(s.force, k)
    assert s.state.state == "incomplete"
    assert s.state.reason().startswith("/lv/modal_force: 10 of 10 blocks rejected: |value| 1e+200 at t=0 s, "
                                       "channel 'm1' exceeds 1e+100"), s.state.reason()
    assert s.announce(100)
    assert s.poll(stall=True) is None
    s.now += 4.9
    assert s.poll(stall=True) is None
    s.now += 0.2  # 5.1 s after the end of the bag: within final_timeout (10 s), after stall_timeout (5 s)
    assert s.poll(stall=True) == "incomplete"
    text = s.published("incomplete")
    assert "10 of 10 blocks rejected" in text, text
    assert s.state.state == "incomplete" and s.poll(stall=True) is None  # published once
    s.now += 20.0  # past final_timeout too
    assert s.poll(stall=True) is None and s.state.state == "incomplete"
    assert not any("started after the player" in t for _, t in s.reports), s.reports
    assert not s.state.stalled


def test_rejected_blocks_arriving_after_the_end_of_bag_marker_restart_the_wait():
    s = Sim(final_timeout=10.0, stall_timeout=5.0)
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=40))
    s.reject(s.force, 0)
    s.announce(40)
    s.now += 3.0
    s.reject(s.force, 10)  # (blocks and the player's status travel on different topics)
    s.now += 3.0
    assert s.poll() is None
    s.now += 2.1
    assert s.poll() == "incomplete" and "2 of 2 blocks rejected" in s.state.reason()


def test_one_rejected_block_makes_the_summary_incomplete_with_its_count_even_when_it_is_the_last():
    s = Sim(final_timeout=10.0, stall_timeout=5.0)
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=100))
    s.play(0, 90)
    s.reject(s.force, 90)
    s.block(s.response, 90)  # (whatever the coupling node made of it)
    assert s.state.state == "incomplete"
    s.announce(100)
    assert s.poll() is None
    s.now += 5.1  # the missing block never comes: stall_timeout, not final_timeout
    assert s.poll() == "incomplete"
    assert "/lv/modal_force: 1 of 10 blocks rejected" in s.state.reason(), s.state.reason()


def test_a_new_pass_from_the_event_start_forgets_the_rejected_blocks_of_the_previous_pass():
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=40))
    s.play(0, 20)
    s.reject(s.force, 20)
    s.play(30, 40, inputs=(s.response,))
    assert "1 of 3 blocks rejected" in s.state.reason()
    assert s.block(s.force, 0) == "new"  # a loop: a new pass from the event's first sample
    s.play(0, 40, inputs=(s.response,))
    s.play(10, 40, inputs=(s.force,))
    assert s.state.rejects == {} and s.state.state == "running", s.state.reason()
    s.announce(40)
    assert s.poll() == "final"


def test_a_new_event_forgets_the_rejected_blocks():
    s = Sim()
    s.state.event_info(EventInfo(event_id="e1", dt=DT, first_time=0.0, n_samples=40))
    s.reject(s.force, 0)
    assert s.state.event_info(EventInfo(event_id="e2", dt=DT, first_time=0.0, n_samples=40))
    s.state.new_event()
    assert s.state.state == "running" and s.state.reason() == ""
    s.reject(s.force, 0)
    assert s.state.reason().startswith("/lv/modal_force: 1 of 1 blocks rejected")


def test_without_an_announced_event_a_restart_is_a_new_pass_and_a_gap_is_not():
    s = Sim()
    s.play(0, 20)
    s.reject(s.force, 20)
    assert s.block(s.force, 40) == "new"  # a gap: the same pass, still with its rejected block
    assert "1 of 4 blocks rejected" in s.state.reason(), s.state.reason()
    assert s.block(s.force, 0) == "new"  # time went back: a new pass
    assert s.state.rejects == {}
