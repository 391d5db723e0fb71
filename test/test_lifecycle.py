"""coupling and bounds as managed (lifecycle) nodes, driven from a plain rclpy client as a stand supervisor would.

The nodes run as processes started ``autostart:=false`` (unconfigured); the test's client calls the standard
``lifecycle_msgs`` services (``/<node>/change_state``, ``/<node>/get_state``) through
:class:`gmss_ros.supervisor.Supervisor`, reads ``~/transition_event`` and ``~/transition_failure``, and
``rcl_interfaces`` ``SetParameters`` to fix a parameter.  Truth: the node's one-line reason as a plain start-up
gives it (exit 2), ``table1`` offline on the bag for the summaries, and the model files for the other model.
"""
from __future__ import annotations

import os
import shutil
import signal
import time
from pathlib import Path

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from gmss_ros.dynamics import table1
from gmss_ros.io.bag import read_force_bag
from gmss_ros.io.models import load_model_set
from gmss_ros.supervisor import Supervisor, TransitionFailed
from gmss_ros.testing import GmssPipeline
from ros_helpers import REPO

PARAMS = REPO / "config" / "galileo.yaml"
BAG = REPO / "bags" / "galileo_liftoff"
MANUAL = {"autostart": "false"}

pytestmark = pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")


@pytest.fixture
def pipe(ros_env, tmp_path):
    p = GmssPipeline(ros_env, tmp_path / "nodes", PARAMS, how="module", cwd=REPO)
    try:
        yield p
    finally:
        p.stop()


@pytest.fixture
def sup(ros_env):
    s = Supervisor(ros_env.probe, lambda pred, timeout: ros_env.spin_until(pred, timeout))
    try:
        yield s
    finally:
        s.close()


def _string_param(name: str, value: str) -> Parameter:
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))


def set_param(ros_env, node: str, name: str, value: str):
    """``ros2 param set /node name value`` (the SetParameters service): the SetParametersResult."""
    req = SetParameters.Request(parameters=[_string_param(name, value)])
    return ros_env.call(SetParameters, f"/{node}/set_parameters", req, timeout=20.0).results[0]


def started_unconfigured(pipe, sup, **extra) -> None:
    c, b = pipe.start_nodes(coupling={**MANUAL, **extra.get("coupling", {})},
                            bounds={**MANUAL, **extra.get("bounds", {})}, wait=None)
    assert not sup.wait_state(["coupling", "bounds"], "unconfigured", 60.0), pipe.logs()


@pytest.fixture(scope="module")
def reference():
    ms = load_model_set(PARAMS)
    bag = read_force_bag(BAG)
    return bag, table1(ms.spacecraft, ms.launch_vehicle, bag.modal_force, 1.0 / bag.sample_rate)


def assert_rows_close(summary, ref, n) -> None:
    """Summary rows equal to the offline Table 1 within round-off (never bit for bit), every sample in."""
    assert summary.labels == [r["label"] for r in ref.rows]
    for r, want in zip(summary.rows, ref.rows):
        assert r["force_samples"] == r["response_samples"] == str(n), r
        for k in ("transient_g", "bound_g", "eq31_g", "eq32_g"):
            assert float(r[k]) == pytest.approx(want[k], rel=1e-9, abs=1e-12), (r["label"], k)


# ---------------------------------------------------------------------------------------------- transitions


def test_every_transition_from_a_plain_client(pipe, sup, ros_env):
    """unconfigured -> configure -> inactive -> activate -> active -> deactivate -> inactive -> cleanup ->
    unconfigured -> configure/activate again -> shutdown (from active and from unconfigured): the process exits 0."""
    started_unconfigured(pipe, sup)
    names = ["coupling", "bounds"]
    # nothing of the data flow exists before activate
    assert ros_env.probe.count_publishers("/sc/acceleration") == 0
    assert ros_env.probe.count_subscribers("/lv/modal_force") == 0
    for transition, state in (("configure", "inactive"), ("activate", "active"), ("deactivate", "inactive"),
                              ("cleanup", "unconfigured"), ("configure", "inactive"), ("activate", "active")):
        sup.change_all(transition, timeout=120.0)
        assert [sup.state(n) for n in names] == [state, state], (transition, pipe.logs())
        if state == "active":
            assert ros_env.spin_until(lambda: ros_env.probe.count_subscribers("/lv/modal_force") == 2, 20.0)
            assert ros_env.spin_until(lambda: ros_env.probe.count_publishers("/sc/acceleration") == 1, 20.0)
        elif transition == "deactivate":
            assert ros_env.spin_until(lambda: ros_env.probe.count_subscribers("/lv/modal_force") == 0, 20.0)
    # the transitions were announced on ~/transition_event (configuring, activating, ...)
    assert ros_env.spin_until(lambda: ("inactive", "activating") in sup.events["bounds"], 5.0), sup.events
    goals = [g for _, g in sup.events["coupling"]]
    for want in ("configuring", "inactive", "activating", "active", "deactivating", "cleaningup", "unconfigured"):
        assert want in goals, goals
    # an invalid transition is refused (activate while active), the node stays active
    with pytest.raises(TransitionFailed, match="activate"):
        sup.change("coupling", "activate")
    assert sup.state("coupling") == "active"
    # ... also by id (rclpy itself raises for it: the process must neither crash nor change state)
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    req = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE))
    assert ros_env.call(ChangeState, "/coupling/change_state", req).success is False
    assert sup.state("coupling") == "active" and pipe["coupling"].running, pipe["coupling"].log()
    # shutdown from active (coupling) and from unconfigured (bounds, after deactivate + cleanup): clean exits
    sup.change("coupling", "shutdown")
    sup.change("bounds", "deactivate")
    sup.change("bounds", "cleanup")
    sup.change("bounds", "shutdown")
    assert pipe["coupling"].wait(20) == 0, pipe["coupling"].log()
    assert pipe["bounds"].wait(20) == 0, pipe["bounds"].log()
    for p in (pipe["coupling"], pipe["bounds"]):
        assert "Traceback" not in p.log(), p.log()


def test_failing_configure_then_retry_after_fixing_the_parameter(pipe, sup, ros_env, tmp_path):
    """A bad model: configure fails with the one line a plain start-up gives (exit 2), the node stays unconfigured;
    read-only parameters are refused once configured; after the fix, configure succeeds."""
    bad = str(tmp_path / "no_such_sc.yaml")
    # the plain start-up's line (autostart, today's behaviour: one line, exit 2)
    plain = pipe.start("bounds_plain", ["--params-file", str(PARAMS), "-p", f"spacecraft:={bad}",
                                        "-r", "__node:=bounds_plain"], node="bounds")
    assert plain.wait(60) == 2, plain.log()
    line = [ln for ln in plain.log().splitlines() if "ERROR" in ln]
    assert len(line) == 1 and "Traceback" not in plain.log(), plain.log()
    plain_reason = line[0].split("]: ", 1)[1]
    assert "no_such_sc.yaml" in plain_reason

    started_unconfigured(pipe, sup, bounds={"spacecraft": bad})
    with pytest.raises(TransitionFailed) as err:
        sup.change("bounds", "configure")
    assert err.value.reason == plain_reason
    assert sup.state("bounds") == "unconfigured"
    assert pipe["bounds"].running and "Traceback" not in pipe["bounds"].log()
    # a second failure says it again (the supervisor reads the newest reason)
    with pytest.raises(TransitionFailed):
        sup.change("bounds", "configure")
    # fix it while unconfigured, retry
    res = set_param(ros_env, "bounds", "spacecraft", str(REPO / "config" / "galileo_sc.yaml"))
    assert res.successful, res.reason
    sup.change("bounds", "configure")
    assert sup.state("bounds") == "inactive"
    # read-only parameters are fixed while configured
    res = set_param(ros_env, "bounds", "spacecraft", bad)
    assert not res.successful and "unconfigured" in res.reason
    sup.change("coupling", "configure")
    sup.change_all("activate")
    assert not sup.wait_state(["coupling", "bounds"], "active", 10.0)


# ---------------------------------------------------------------------------------------------- runs


def configured_and_active(pipe, sup, **extra) -> None:
    started_unconfigured(pipe, sup, **extra)
    sup.change_all("configure", timeout=120.0)
    sup.change_all("activate")
    assert pipe.env.spin_until(lambda: pipe.reported("bounds: inputs", "response_publishers") >= 1, 30.0), \
        pipe.logs()


def test_deactivate_mid_bag_ends_incomplete_never_final(pipe, sup, ros_env):
    """The bounds node deactivated while the bag plays: its end state is published at once, ``incomplete`` with
    the reason, and no ``final`` ever follows (the player goes on publishing to nobody)."""
    configured_and_active(pipe, sup)
    player = pipe.play(BAG, 1.0)
    pipe.under_way(1.0)
    t0 = time.monotonic()
    sup.change("bounds", "deactivate")
    s = pipe.wait_summary(("final", "partial", "incomplete", "no_data"), 10.0)
    assert s is not None, pipe.logs()
    assert s.state == "incomplete", (s.state, s.reason)
    assert "run ended before the end of the bag (deactivated)" in s.reason
    assert time.monotonic() - t0 < 5.0  # at the transition, not after a timeout
    assert all(r["level"] >= 1 for r in s.rows)  # never OK
    assert 0 < s.force_samples < read_force_bag(BAG).times.size
    assert player.wait(60) == 0, player.log()
    ros_env.spin_for(1.0)
    assert "final" not in [x.state for x in pipe.summaries()]
    assert sup.state("bounds") == "inactive"


def _other_model(tmp_path: Path) -> Path:
    """The Galileo spacecraft with 5 % modal damping instead of 1 % (another model, same interface), and a params
    file naming it."""
    d = tmp_path / "other"
    d.mkdir()
    for f in ("galileo_sc.npz", "galileo_lv.yaml", "galileo_lv.npz", "galileo_event.yaml", "galileo_event.npz"):
        shutil.copy(REPO / "config" / f, d / f)
    text = (REPO / "config" / "galileo_sc.yaml").read_text()
    assert "damping: {zeta_s: 0.01}" in text
    (d / "galileo_sc.yaml").write_text(text.replace("damping: {zeta_s: 0.01}", "damping: {zeta_s: 0.05}"))
    (d / "params.yaml").write_text((REPO / "config" / "galileo.yaml").read_text())
    return d


def test_cleanup_and_configure_with_another_model_equals_a_fresh_process(pipe, sup, ros_env, tmp_path, reference):
    """Run 1 on the shipped model (final, = table1); deactivate, cleanup, the spacecraft parameter changed,
    configure, activate; run 2 on the other model: final and equal to table1 of that model (what a fresh process
    gives, within round-off); run 3 after a plain deactivate/activate equals run 2."""
    bag, ref = reference
    n = bag.times.size
    configured_and_active(pipe, sup)
    pipe.play(BAG, 0.0)
    s1 = pipe.final(60)
    assert s1.state == "final", (s1.state, s1.reason, pipe.logs())
    assert_rows_close(s1, ref, n)

    other = _other_model(tmp_path)
    ms2 = load_model_set(other / "params.yaml")
    ref2 = table1(ms2.spacecraft, ms2.launch_vehicle, bag.modal_force, 1.0 / bag.sample_rate)
    assert max(abs(a["bound_g"] / b["bound_g"] - 1.0) for a, b in zip(ref2.rows, ref.rows)) > 0.1  # another model
    sup.change_all("deactivate")
    sup.change_all("cleanup")
    for node in ("coupling", "bounds"):
        assert set_param(ros_env, node, "spacecraft", str(other / "galileo_sc.yaml")).successful
    sup.change_all("configure", timeout=120.0)
    sup.change_all("activate")
    assert ros_env.spin_until(lambda: ros_env.probe.count_subscribers("/lv/modal_force") == 2, 20.0)
    pipe.play(BAG, 0.0, name="player_2")
    s2 = pipe.final(60)
    assert s2.state == "final", (s2.state, s2.reason, pipe.logs())
    assert_rows_close(s2, ref2, n)

    sup.change_all("deactivate")
    sup.change_all("activate")
    pipe.play(BAG, 0.0, name="player_3")
    s3 = pipe.final(60)
    assert s3.state == "final", (s3.state, s3.reason)
    assert_rows_close(s3, ref2, n)
    for p in ("coupling", "bounds"):
        assert pipe[p].running


def test_kill_9_of_an_active_node_is_reported_and_nothing_hangs(pipe, sup, ros_env):
    """coupling killed (SIGKILL) while active, mid-bag: get_state of it gives None within its timeout, the bounds
    node stays active, reports the stall and ends the run ``stalled``/``incomplete`` (never final); its deactivate
    still works."""
    configured_and_active(pipe, sup, bounds={"stall_timeout": "1.0", "final_timeout": "2.0"})
    player = pipe.play(BAG, 1.0)
    pipe.under_way(1.0)
    pipe["coupling"].send(signal.SIGKILL)
    assert pipe["coupling"].wait(10) == -signal.SIGKILL
    t0 = time.monotonic()
    assert sup.state("coupling", timeout=3.0) is None
    assert time.monotonic() - t0 < 10.0
    with pytest.raises(TransitionFailed, match="no answer"):
        sup.change("coupling", "deactivate", timeout=3.0)
    assert sup.state("bounds") == "active"
    s = pipe.wait_summary(("final", "partial", "incomplete", "no_data", "stalled"), 40.0)
    assert player.wait(60) == 0, player.log()
    sup.change("bounds", "deactivate")
    s = pipe.wait_summary(("final", "partial", "incomplete", "no_data"), 10.0) or s
    assert s is not None and s.state in ("incomplete", "stalled"), (s and (s.state, s.reason), pipe.logs())
    assert "final" not in [x.state for x in pipe.summaries()]
    assert all(r["level"] >= 1 for r in s.rows)


# ---------------------------------------------------------------------------------------------- the player


def test_the_player_plays_only_once_a_managed_subscriber_reports_active(ros_env, tmp_path):
    """A managed node of another tool subscribed to /lv/modal_force (matched, but inactive): the player waits
    (and says so) until its get_state answers ``active``, then plays (after the default requirement's settle);
    one never activated makes the player give up after wait_timeout (exit 3, nothing published)."""
    from rclpy.lifecycle import LifecycleNode
    from std_msgs.msg import Float64MultiArray

    from gmss_ros.nodes.topics import block_qos

    other = ros_env.add(LifecycleNode("other_tool", context=ros_env.context))
    got: list = []
    other.create_subscription(Float64MultiArray, "/lv/modal_force", got.append, block_qos())
    pipe = GmssPipeline(ros_env, tmp_path / "nodes", how="module", cwd=REPO)
    try:
        player = pipe.play(BAG, 0.0, handshake=False)
        assert ros_env.spin_until(lambda: "waiting for the managed subscribers" in
                                  player.log() or not player.running, 60.0), player.log()
        ros_env.spin_for(1.0)
        assert got == [] and player.running
        assert other.trigger_configure().name == "SUCCESS"
        ros_env.spin_for(0.5)
        assert got == []
        assert other.trigger_activate().name == "SUCCESS"
        assert player.running  # (never played to nobody)
        assert ros_env.spin_until(lambda: len(got) > 0, 30.0), player.log()
        assert player.wait(60) == 0, player.log()

        assert ros_env.spin_until(lambda: len(got) == 201, 30.0), len(got)  # every block of the bag, once
        other.trigger_deactivate()
        got.clear()
        late = pipe.play(BAG, 0.0, name="player_2", handshake=False, wait_timeout=4.0)
        assert ros_env.spin_until(lambda: not late.running, 60.0)  # (spinning: other_tool answers get_state)
        assert late.wait(5) == 3, late.log()
        assert "/other_tool (inactive)" in late.log() and "did not report active" in late.log()
        ros_env.spin_for(0.5)
        assert got == []
    finally:
        pipe.stop()


# ---------------------------------------------------------------------------------------------- in-process


def test_an_unexpected_exception_in_configure_is_reported_with_its_type_not_swallowed(ros_env):
    """rclpy turns an exception in a transition into a bare ERROR; a managed node says what it was (a missing
    module at a stand), stays unconfigured, and at autostart raises it as a plain node's start-up did."""
    from rclpy.parameter import Parameter as RclParameter

    from gmss_ros.nodes.managed import ManagedNode
    from gmss_ros.nodes.params import COUPLING

    class Broken(ManagedNode):
        def setup(self, prm):
            raise ModuleNotFoundError("No module named 'numba'")

    manual = [RclParameter("autostart", value=False)]
    node = ros_env.add(Broken("broken", COUPLING, context=ros_env.context, parameter_overrides=manual))
    assert node.trigger_configure().name == "FAILURE"
    assert node.lifecycle.state == "unconfigured"
    assert node.lifecycle.failure == "unexpected ModuleNotFoundError: No module named 'numba'"
    auto = Broken("broken_auto", COUPLING, context=ros_env.context)  # (destroyed by autostart)
    with pytest.raises(ModuleNotFoundError, match="numba"):
        auto.autostart()


def test_an_exception_in_deactivate_is_reported_and_the_node_ends_unconfigured(ros_env):
    from rclpy.parameter import Parameter as RclParameter

    from gmss_ros.nodes.managed import ManagedNode
    from gmss_ros.nodes.params import COUPLING

    class Broken(ManagedNode):
        def stop(self, why):
            raise RuntimeError("endpoint gone")

    node = ros_env.add(Broken("broken_stop", COUPLING, context=ros_env.context,
                              parameter_overrides=[RclParameter("autostart", value=False)]))
    assert node.trigger_configure().name == "SUCCESS" and node.trigger_activate().name == "SUCCESS"
    assert node.trigger_deactivate().name == "ERROR"
    assert node.lifecycle.failure == "unexpected RuntimeError: endpoint gone"
    assert node.lifecycle.state == "unconfigured"
    assert node.trigger_configure().name == "SUCCESS"  # usable again
