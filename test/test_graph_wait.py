"""The player's waits on the ROS graph (``gmss_ros.nodes.graph_wait.GraphWait``) with a fake graph, no ROS.

The graph is two dicts of counts that a timer thread changes (a subscriber appears, a writer's match follows the
graph's); the truth is what docs/nodes.md says the player does: no block before the required subscribers, a bounded
wait (then exit code 3 and nothing published), a settle after the default requirement, a warning when the writer's
match lags the graph's.
"""
import threading
import time

from gmss_ros.nodes.graph_wait import GraphWait
from gmss_ros.nodes.playback import parse_wait_for


class Log:
    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(("info", text))

    def warning(self, text):
        self.lines.append(("warning", text))

    def error(self, text):
        self.lines.append(("error", text))


def _graph(matched=None, listed=None):
    m, lst = dict(matched or {}), dict(listed or {})
    stop = threading.Event()
    return GraphWait(lambda t: m.get(t, 0), lambda t: lst.get(t, 0), stop), m, lst, stop


def _later(seconds, fn):
    t = threading.Timer(seconds, fn)
    t.start()
    return t


def test_the_start_waits_for_every_required_subscription_then_the_delay():
    g, m, _, _ = _graph()
    log = Log()
    required = parse_wait_for(["/lv/modal_force:2", "/lv/force"])
    _later(0.1, lambda: m.update({"/lv/modal_force": 1, "/lv/force": 1}))
    _later(0.25, lambda: m.update({"/lv/modal_force": 2}))
    t0 = time.monotonic()
    assert g.before_start(required, 10.0, None, 0.2, log, lambda: "hint") is True
    assert time.monotonic() - t0 >= 0.25 + 0.2
    assert log.lines == [("info", "waiting for subscribers on ['/lv/modal_force:2', '/lv/force:1'] "
                                  "(wait_timeout 10 s)")]


def test_nobody_subscribing_ends_the_wait_at_the_timeout_with_the_hint():
    g, _, _, _ = _graph()
    log = Log()
    t0 = time.monotonic()
    assert g.before_start([("/lv/modal_force", 1)], 0.3, None, 0.0, log, lambda: "is the domain right?") is False
    assert 0.3 <= time.monotonic() - t0 < 5.0
    assert log.lines[-1][0] == "error" and "no subscriber on ['/lv/modal_force:1'] after 0.3 s: is the domain right?" \
        in log.lines[-1][1] and "nothing was published" in log.lines[-1][1]


def test_a_stop_ends_every_wait_and_says_so():
    g, _, _, stop = _graph()
    _later(0.1, stop.set)
    assert g.before_start([("/lv/modal_force", 1)], 0.0, None, 0.0, Log(), lambda: "") is None  # 0: no limit
    assert g.until_matched(["/lv/modal_force"], 5.0) is None


def test_the_default_requirement_settles_until_the_matches_are_quiet():
    """After the first match the player waits until no new subscription matched for SETTLE_TIME (here 0.3 s)."""
    g, m, lst, _ = _graph({"/lv/modal_force": 1}, {"/lv/modal_force": 1})
    _later(0.2, lambda: lst.update({"/lv/modal_force": 2}))  # a second consumer discovered later
    t0 = time.monotonic()
    g.settle(["/lv/modal_force"], quiet=0.3, longest=5.0)
    assert time.monotonic() - t0 >= 0.2 + 0.3
    t0 = time.monotonic()
    g.settle(["/lv/modal_force"], quiet=5.0, longest=0.3)  # bounded
    assert time.monotonic() - t0 < 2.0


def test_blocks_wait_for_the_writers_match_and_warn_when_it_lags():
    g, m, lst, _ = _graph({"/lv/modal_force": 1}, {"/lv/modal_force": 2, "/lv/event_info": 1})
    log = Log()
    acked = []
    g.before_blocks(["/lv/modal_force", "/lv/event_info"], acked.append, log, timeout=0.2)
    assert acked == [] and log.lines[0][0] == "warning"
    assert "['/lv/modal_force', '/lv/event_info'] are not matched after 0.2 s" in log.lines[0][1]
    m.update({"/lv/modal_force": 2, "/lv/event_info": 1})
    log.lines.clear()
    g.before_blocks(["/lv/modal_force", "/lv/event_info"], acked.append, log, timeout=2.0)
    assert log.lines == [] and len(acked) == 1 and 0.0 < acked[0] <= 2.0


def test_the_final_acknowledgement_waits_for_the_match_first():
    g, m, lst, _ = _graph({"/player/status": 0}, {"/player/status": 1})
    calls = []
    _later(0.15, lambda: m.update({"/player/status": 1}))
    assert g.until_acked(["/player/status"], 5.0, lambda remaining: calls.append(remaining) or True)
    assert len(calls) == 1 and calls[0] < 5.0
    m["/player/status"] = 0
    t0 = time.monotonic()
    assert not g.until_acked(["/player/status"], 0.2, lambda remaining: True)  # never matched: False at the timeout
    assert time.monotonic() - t0 >= 0.2


# ---------------------------------------------------------------------------------------------- managed subscribers


def _managed_graph(states, matched):
    stop = threading.Event()
    return GraphWait(lambda t: matched.get(t, 0), lambda t: matched.get(t, 0), stop,
                     managed=lambda topics: dict(states)), stop


def test_the_start_waits_for_managed_subscribers_to_report_active():
    """Matched is not enough: a managed subscriber must report ``active``; a plain one (None) is not asked."""
    states = {"/coupling": "inactive", "/bounds": "", "/rqt": None}
    g, _ = _managed_graph(states, {"/lv/modal_force": 3})
    log = Log()
    _later(0.2, lambda: states.update({"/coupling": "active"}))
    _later(0.4, lambda: states.update({"/bounds": "active"}))
    t0 = time.monotonic()
    assert g.before_start([("/lv/modal_force", 3)], 10.0, None, 0.0, log, lambda: "") is True
    assert 0.4 <= time.monotonic() - t0 < 2.5
    assert log.lines == [("info", "waiting for the managed subscribers ['/bounds (state not known yet)', "
                                  "'/coupling (inactive)'] to report active")]


def test_the_default_requirement_settles_even_when_its_subscribers_are_managed_and_active(monkeypatch):
    """How many consumers are still undiscovered, no lifecycle state tells: the settle stays."""
    g, _ = _managed_graph({"/coupling": "active"}, {"/lv/modal_force": 1})
    settled = []
    monkeypatch.setattr(g, "settle", lambda topics: settled.append(list(topics)))
    assert g.before_start([("/lv/modal_force", 1)], 10.0, ["/lv/modal_force"], 0.0, Log(), lambda: "") is True
    assert settled == [["/lv/modal_force"]]


def test_a_managed_subscriber_never_active_ends_the_wait_within_the_timeout():
    g, _ = _managed_graph({"/bounds": "inactive"}, {"/lv/modal_force": 1})
    log = Log()
    t0 = time.monotonic()
    assert g.before_start([("/lv/modal_force", 1)], 0.3, None, 0.0, log, lambda: "") is False
    assert time.monotonic() - t0 < 3.0
    assert log.lines[-1][0] == "error" and "['/bounds (inactive)']" in log.lines[-1][1] and \
        "did not report active" in log.lines[-1][1] and "nothing was published" in log.lines[-1][1]
