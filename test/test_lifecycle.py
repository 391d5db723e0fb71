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
