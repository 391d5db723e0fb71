"""``gmss_ros.nodes.diagnostics`` (the reporter both nodes use) and ``stream.ResponseValidity`` (the coupling
node's stream-validity state), without a ROS graph: a stand-in node records what would be published."""
import math
from types import SimpleNamespace

from diagnostic_msgs.msg import DiagnosticStatus

from gmss_ros.nodes.diagnostics import ERROR, OK, PERIODIC_TEXT, WARN, Reporter, key_values, level_byte, merge
from gmss_ros.nodes.stream import EventInfo, ResponseValidity


class FakeNode:
    def __init__(self):
        self.published, self.logged = [], []
        log = SimpleNamespace(error=lambda m: self.logged.append(("error", m)),
                              warning=lambda m: self.logged.append(("warning", m)))
        self.get_logger = lambda: log
        stamp = SimpleNamespace(to_msg=lambda: __import__("builtin_interfaces.msg").msg.Time())
        self.get_clock = lambda: SimpleNamespace(now=lambda: stamp)

    def create_publisher(self, msg_type, topic, qos):
        assert topic == "/diagnostics" and qos == 100
        return SimpleNamespace(publish=self.published.append)


def test_levels_are_the_message_constants_and_order_like_the_levels():
    assert (OK, WARN, ERROR) == (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
    assert OK < WARN < ERROR and max(OK, ERROR, WARN) == ERROR
    assert level_byte(2) == ERROR and level_byte(WARN) == WARN


def test_key_values_are_exact():
    kv = {k.key: k.value for k in key_values(a=0.1, b=None, c=3, d="x")}
    assert kv == {"a": "0.1", "b": "", "c": "3", "d": "x"} and float(kv["a"]) == 0.1
    kv = {k.key: k.value for k in key_values(x=math.pi)}
    assert float(kv["x"]) == math.pi


def test_merge_keeps_the_worse_and_joins_equal_levels():
    assert merge(OK, "ok", WARN, "gap") == (WARN, "gap")
    assert merge(ERROR, "bad", WARN, "gap") == (ERROR, "bad")
    assert merge(WARN, "gap", WARN, "loop") == (WARN, "gap; loop")
    assert merge(WARN, "gap", WARN, "gap") == (WARN, "gap")


def test_reporter_events_and_the_periodic_worst_since_the_last_status():
    node = FakeNode()
    count = [0]
    rep = Reporter(node, "x: in", "sc", lambda: dict(blocks=count[0], last_event=rep.last_event))
    assert rep.periodic() == (OK, PERIODIC_TEXT[OK])
    count[0] = 3
    rep.event(WARN, "a gap")
    rep.event(ERROR, "a bad block")
    rep.event(WARN, "a loop")
    assert node.logged == [("warning", "a gap"), ("error", "a bad block"), ("warning", "a loop")]
    st = node.published[-1].status[0]
    assert (st.level, st.name, st.message, st.hardware_id) == (WARN, "x: in", "a loop", "sc")
    assert {k.key: k.value for k in st.values} == {"blocks": "3", "last_event": "a loop"}
    assert rep.periodic() == (ERROR, "a loop")  # the worst level since the last status, the latest text
    assert rep.periodic() == (OK, "ok")


def test_response_validity_of_the_coupling_node():
    v = ResponseValidity("/lv/modal_force")
    assert v.begin_segment("first", 0.0, "", False, 1e-3, 1e-3) == [] and v.error == ""
    v.event = EventInfo(event_id="e", dt=1e-3, first_time=0.0, n_samples=100)
    # a loop back to the event's first sample: a new pass, valid
    assert v.begin_segment("restart", 0.0, "went back", True, 1e-3, 1e-3) == [
        ("warn", "went back; integrator reset to the initial conditions at this block")]
    # a gap: responses from rest mid-event are not the event's, in every periodic status
    (lvl, text), = v.begin_segment("gap", 0.5, "gap", True, 1e-3, 1e-3)
    assert lvl == "error" and v.error == text and "integrated from rest, not the event's" in text
    # a fresh stream that starts late
    (lvl, text), = v.begin_segment("first", 0.25, "", False, 1e-3, 1e-3)
    assert lvl == "error" and text.startswith("first 0.25 s of the event not received")
    # on time again: valid
    assert v.begin_segment("first", 0.0, "", False, 1e-3, 1e-3) == [] and v.error == ""
    # rejected blocks taint the next integration from rest
    v.rejected_at = 0.3
    (lvl, text), = v.begin_segment("first", 0.0, "", False, 1e-3, 1e-3)
    assert "after the blocks rejected at t=0.3 s" in text and v.rejected_at is None
    # two publishers: said once per change of the count
    assert v.publishers(2)[0][0] == "error" and v.publishers(2) == [] and v.publishers(1) == []
    v.new_event()
    assert v.error == "" and v.segment_start is None
