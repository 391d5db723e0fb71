"""The README's stand recipe, run as a user runs it, and every way such a run can go wrong.

Each test starts the three executables (the console scripts ``ros2 run`` finds; the
``python -m`` module when they are not on the venv's bin) as separate processes, with
only the parameters the README gives, on the shipped 4-s bag at ``rate`` 1, and reads
``/gmss/summary`` and ``/diagnostics`` like any other ROS tool.  Truth: ``table1`` on the
bag's data (offline, same models).  Failure cases (bounds node started late, coupling node
killed and restarted mid-bag, player killed mid-bag, two players, a second event at
another sample rate) assert the state and the reason each node gives, and that no
exceedance is claimed from a stream that is not the event's.
"""
from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import pytest

from gmss_ros.dynamics import table1
from gmss_ros.io.bag import read_force_bag, write_force_bag
from gmss_ros.io.models import load_model_set
from gmss_ros.nodes.bounds import summary_rows
from gmss_ros.stand import NodeProcess
from gmss_ros.testing import GmssPipeline
from ros_helpers import REPO, assert_no_claim, assert_rows_equal_to

PARAMS = REPO / "config" / "galileo.yaml"
BAG = REPO / "bags" / "galileo_liftoff"
END_STATES = ("final", "partial", "incomplete", "no_data")

pytestmark = pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
# Playback speed of the tests that start a node while the event is under way: the late node must be up before
# the bag ends.  A node's start-up measured 3.5-5.6 s here with the machine loaded (load 5-12 on 2 cores), and at
# rate 1 only 3-3.5 s of the 4-s bag remain (both tests failed so, before and after the move to GmssPipeline);
# at 0.25 about 12-14 s remain.
LATE_RATE = 0.25


class Stand:
    """The README's stand: node processes of one test (the plugin's :class:`GmssPipeline`, started as a user
    starts them: console scripts, cwd the checkout, the player without the pipeline's handshake) plus the
    test's own subscriptions to the results (``summary``, ``diag``, ``status``)."""

    def __init__(self, ros_env, tmp_path: Path) -> None:
        self.env = ros_env
        self.pipe = GmssPipeline(ros_env, tmp_path, PARAMS, how="auto", cwd=REPO)
        self.summary = self.pipe.summary
        self.diag = self.pipe.diagnostics
        self.status = self.pipe.status
        self.under_way = self.pipe.under_way
        self.errors = self.pipe.errors

    def start(self, name: str, args: list[str], exe: str | None = None) -> NodeProcess:
        return self.pipe.start(name, args, node=exe)

    def nodes(self, **bounds_params) -> tuple[NodeProcess, NodeProcess]:
        """coupling and bounds as the README starts them; returns once both say they are up."""
        return self.pipe.start_nodes(bounds=bounds_params, wait="log")

    def player(self, name: str = "player", bag: Path = BAG, rate: float = 1.0, *extra: str) -> NodeProcess:
        return self.pipe.play(bag, rate, *extra, name=name, handshake=False)

    def end_rows(self, timeout: float, states=END_STATES) -> list[dict] | None:
        """The rows of the first summary received in one of ``states`` (None if none came)."""
        s = self.pipe.wait_summary(states, timeout, since=0)
        return None if s is None else s.rows

    def close(self) -> dict[str, int]:
        return self.pipe.stop()


@pytest.fixture
def stand(ros_env, tmp_path):
    s = Stand(ros_env, tmp_path)
    try:
        yield s
    finally:
        s.close()


@pytest.fixture(scope="module")
def reference():
    """Table 1 of the shipped bag, offline (what ``gmss table1`` prints)."""
    ms = load_model_set(PARAMS)
    bag = read_force_bag(BAG)
    return ms, bag, table1(ms.spacecraft, ms.launch_vehicle, bag.modal_force, 1.0 / bag.sample_rate)






# ---------------------------------------------------------------------------------------------- the recipe


def test_recipe_as_written_ends_final_and_equal_to_table1_every_time(stand, reference):
    """Three runs of the README recipe (coupling and bounds up, then the player, no extra parameters)."""
    ms, bag, ref = reference
    coupling, bounds = stand.nodes()
    for run in range(3):
        stand.summary.messages.clear()
        player = stand.player(f"player_{run}")
        rows = stand.end_rows(40)
        assert player.wait(20) == 0, player.log()
        assert rows is not None, bounds.log()
        assert rows[0]["state"] == "final", (run, rows[0], bounds.log()[-3000:])
        assert all(r["level"] == 0 for r in rows), rows
        assert_rows_equal_to(rows, ref, bag.times.size)
    assert not stand.errors(), stand.errors()
    assert "Traceback" not in coupling.log() + bounds.log()


def test_all_three_started_at_once(stand, reference):
    """``coupling & bounds & player &``: the player waits for its subscribers, the run ends final."""
    ms, bag, ref = reference
    stand.start("coupling", ["--params-file", str(PARAMS)])
    bounds = stand.start("bounds", ["--params-file", str(PARAMS)])
    player = stand.player()
    rows = stand.end_rows(60)
    assert player.wait(30) == 0, player.log()
    assert rows is not None and rows[0]["state"] == "final", (rows and rows[0], bounds.log()[-3000:], player.log())
    assert_rows_equal_to(rows, ref, bag.times.size)


# ---------------------------------------------------------------------------------------------- failures


def _end_of_bag(proc: NodeProcess, timeout: float = 60.0) -> str:
    """The bounds node's end-of-bag line: ``final``/``partial``/``incomplete`` summary or ``no_data``."""
    marks = {"final summary:": "final", "partial summary:": "partial", "incomplete summary:": "incomplete",
             "but no data received": "no_data"}
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        log = proc.log()
        for mark, state in marks.items():
            if mark in log:
                return state
        time.sleep(0.1)
    return "none"


def _tainted(proc: NodeProcess) -> list[str]:
    """The reasons the bounds node gave at once (ERROR lines marked '[summary incomplete]')."""
    return [ln for ln in proc.log().splitlines() if "[summary incomplete]" in ln]


def test_bounds_node_started_late_is_incomplete_at_once(stand):
    coupling = stand.start("coupling", ["--params-file", str(PARAMS)])
    assert coupling.wait_log("coupled ", 60)
    stand.player("player", BAG, LATE_RATE)
    stand.under_way(0.5)  # the event is under way
    bounds = stand.start("bounds", ["--params-file", str(PARAMS)])
    assert bounds.wait_log("[summary incomplete]", 60), bounds.log()
    first = _tainted(bounds)[0]
    # the missing start of the force stream is named, whichever input this node happened to match first
    assert ("/lv/modal_force" in first or "/sc/acceleration" in first), first
    assert "of the event not received" in first or "missing" in first, first
    # never final; summaries published meanwhile claim nothing
    assert _end_of_bag(bounds) in ("incomplete", "no_data"), bounds.log()[-3000:]
    stand.env.spin_for(0.5)
    for m in stand.summary.messages:
        assert_no_claim(summary_rows(m))
    assert any("of the event not received" in e or "missing" in e for e in stand.errors("bounds: inputs")) or \
        not stand.summary.messages  # (the immediate ERROR may precede this test's match of a new node)


def test_coupling_node_killed_and_restarted_mid_bag(stand):
    coupling, bounds = stand.nodes()
    stand.player("player", BAG, LATE_RATE)
    stand.under_way(1.0)
    coupling.send(signal.SIGKILL)  # kill -9
    coupling.wait()
    again = stand.start("coupling_again", ["--params-file", str(PARAMS)], exe="coupling")
    assert again.wait_log("of the event not received on /lv/modal_force: responses integrated from rest", 60), \
        again.log()
    assert _end_of_bag(bounds) == "incomplete", bounds.log()[-3000:]
    reasons = " ".join(_tainted(bounds)) + bounds.log().split("incomplete summary:")[-1]
    # the response gap (the new coupling node's responses start from rest), or the missing responses
    assert "/sc/acceleration" in reasons or "response samples of 20001 announced" in reasons, reasons
    stand.env.spin_for(0.5)
    rows = summary_rows(stand.summary.messages[-1])
    assert rows[0]["state"] == "incomplete", rows[0]
    assert_no_claim(rows)
    # the restarted coupling node says so on /diagnostics as long as its responses are not the event's
    assert stand.env.spin_until(lambda: any("of the event not received" in e for e in stand.errors("coupling")), 5), \
        stand.errors()


def test_player_killed_mid_bag_is_stalled(stand):
    coupling, bounds = stand.nodes(stall_timeout=2.0)
    player = stand.player()
    stand.under_way(1.5)
    player.send(signal.SIGKILL)
    rows = stand.end_rows(30, ("stalled",))
    assert rows is not None, bounds.log()[-3000:]
    assert "no data for" in rows[0]["reason"] and "no end of bag" in rows[0]["reason"], rows[0]
    assert_no_claim(rows)
    # (/diagnostics is another topic: the ERROR event may arrive after the summary)
    assert stand.env.spin_until(lambda: any("stalled" in e for e in stand.errors("bounds: inputs")), 5), \
        stand.errors()


def test_two_players_at_once_are_reported(stand):
    coupling, bounds = stand.nodes()
    # the first plays at half speed (8 s); the second starts as soon as both nodes are matched (no 3-s
    # settle of the default wait), so the two publish at the same time, as two players on a stand would
    first = stand.player("player_a", BAG, 0.5)
    stand.under_way(0.5)
    second = stand.player("player_b", BAG, 1.0, "-p", "wait_for_subscribers:=['/lv/modal_force:2']")
    rows = stand.end_rows(60, ("incomplete", "final", "partial"))
    assert rows is not None, bounds.log()[-3000:]
    assert rows[0]["state"] == "incomplete", rows[0]
    assert "2 publishers on /lv/modal_force" in rows[0]["reason"], rows[0]
    assert_no_claim(rows)
    # the coupling node says so too (at once and in its periodic status while both publish)
    assert stand.env.spin_until(lambda: any("2 publishers on /lv/modal_force" in e for e in stand.errors("coupling")),
                                10), stand.errors()
    for p in (first, second):
        assert p.wait(30) is not None, p.log()  # both players finish


def test_a_new_event_at_another_rate_restarts_both_nodes(stand, tmp_path, reference):
    """A 1 kHz event, then a 5 kHz one, through the same nodes: both end final and equal to table1."""
    ms, bag, _ = reference
    sc, lv = ms.spacecraft, ms.launch_vehicle
    coupling, bounds = stand.nodes()
    for fs, n in ((1000.0, 1000), (5000.0, 2000)):
        step = int(round(bag.sample_rate / fs))
        F = bag.modal_force[: n * step : step]
        t = np.arange(F.shape[0]) / fs
        path = write_force_bag(tmp_path / f"ev_{int(fs)}", t, F, modal_channels=list(lv.mode_labels), block_size=100)
        stand.summary.messages.clear()
        player = stand.player(f"player_{int(fs)}", path, 0.0)
        rows = stand.end_rows(60, ("incomplete", "final", "partial"))
        assert player.wait(30) == 0, player.log()
        assert rows is not None and rows[0]["state"] == "final", (fs, rows and rows[0], bounds.log()[-3000:])
        assert_rows_equal_to(rows, table1(sc, lv, F, 1.0 / fs), F.shape[0])


def test_partial_replay_is_never_final(stand, reference):
    ms, bag, ref = reference
    coupling, bounds = stand.nodes()
    player = stand.player("player", BAG, 0.0, "-p", "start_offset:=1.0")
    rows = stand.end_rows(60, ("incomplete", "final", "partial"))
    assert player.wait(30) == 0, player.log()
    assert rows is not None and rows[0]["state"] == "partial", rows and rows[0]
    assert "start_offset=1 s" in rows[0]["reason"], rows[0]
    assert_no_claim(rows)


def test_bounds_node_started_after_the_player_exited_says_so(stand, tmp_path):
    ms = load_model_set(PARAMS)
    bag = read_force_bag(BAG)
    short = write_force_bag(tmp_path / "short", bag.times[:500], bag.modal_force[:500],
                            modal_channels=list(ms.launch_vehicle.mode_labels), block_size=100)
    coupling = stand.start("coupling", ["--params-file", str(PARAMS)])
    assert coupling.wait_log("coupled ", 60)
    player = stand.player("player", short, 0.0)
    assert player.wait(30) == 0, player.log()
    # the player's latched topics left with it: the late node can only say that it received nothing
    bounds = stand.start("bounds", ["--params-file", str(PARAMS), "-p", "stall_timeout:=1.0"])
    assert bounds.wait_log("no data received on /lv/modal_force", 60), bounds.log()
    assert "finished before this node started" in bounds.log()
    assert stand.end_rows(0.5, END_STATES + ("running",)) is None  # no summary, let alone an OK one
