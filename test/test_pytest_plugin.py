"""The public pytest plugin (``gmss_ros.testing``, entry point ``pytest11``) as a stand engineer uses it.

* The README's example test, taken from the README, is written into an empty directory and run with plain ``python -m pytest``:
  the plugin is found through its entry point, the nodes run on the shipped bag at rate 0, the test
  passes.  The same run with a failing assertion fails, with the summary's reason in the report.
* In this suite: a partial replay through ``gmss_pipeline`` is never OK (state ``partial``, WARN,
  the reason names the offset); one pipeline per test; bad paths are refused.
* :class:`Summary` read from a hand-built ``/gmss/summary`` message; ``ros_env`` isolation; importing the
  plugin loads neither rclpy nor numpy (it is loaded in every pytest run of the environment).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from gmss_ros.testing import ERROR, OK, WARN, Level, RosEnv, Summary, example_bag, example_params
from ros_helpers import REPO

pytestmark = pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")


def _example() -> str:
    """The first ```python block of README.md that uses ``gmss_pipeline``."""
    for block in re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(encoding="utf-8"), re.S):
        if "gmss_pipeline" in block:
            return block
    raise AssertionError("no ```python example using gmss_pipeline in README.md")


def _run_pytest(tmp_path: Path, text: str, *args: str) -> subprocess.CompletedProcess:
    (tmp_path / "test_my_stand.py").write_text(text, encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "ROS_DOMAIN_ID"))}
    env["ROS_LOG_DIR"] = str(tmp_path / "log")
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args, "test_my_stand.py"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)


def test_the_readme_example_passes_with_plain_pytest(tmp_path):
    text = _example()
    assert len(text.strip().splitlines()) <= 10, text  # a ten-line example
    r = _run_pytest(tmp_path, text)
    assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-4000:] + r.stderr[-2000:]
    # the nodes really ran: their logs are in the example test's tmp_path (kept by pytest for the last runs)
    assert "Traceback" not in r.stdout + r.stderr


def test_the_readme_example_fails_when_the_run_is_not_final(tmp_path):
    """The same test on a partial replay (the bag from 1 s on): the user's assertion fails and says why."""
    text = _example().replace("rate=0.0)", "rate=0.0, player={'start_offset': 1.0})")
    assert "start_offset" in text, text
    r = _run_pytest(tmp_path, text)
    assert r.returncode == 1 and "1 failed" in r.stdout, r.stdout[-4000:] + r.stderr[-2000:]
    # pytest's report: the user's message (the summary's reason) and the failed comparison
    assert "start_offset=1 s" in r.stdout and "assert 'partial' == 'final'" in r.stdout, r.stdout[-4000:]


def test_the_plugin_is_installed_and_lists_its_fixtures(tmp_path):
    (tmp_path / "test_nothing.py").write_text("def test_nothing():\n    pass\n")
    r = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "--fixtures", "test_nothing.py"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    section = r.stdout.split("fixtures defined from gmss_ros.testing.plugin", 1)
    assert len(section) == 2, r.stdout
    assert "ros_env" in section[1] and "gmss_pipeline" in section[1], r.stdout
    code = ("import sys, gmss_ros.testing.plugin, gmss_ros.testing; "
            "print(sorted({'rclpy', 'numpy'} & set(sys.modules)))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


def test_a_partial_replay_through_gmss_pipeline_is_never_ok(gmss_pipeline, tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        gmss_pipeline(tmp_path / "nope.yaml")
    pipe = gmss_pipeline(example_params(), example_bag(), rate=0.0, bounds={"publish_rate": 5.0},
                         player={"start_offset": 3.5})
    summary = pipe.final()
    assert summary.state == "partial", summary.rows[0]
    assert summary.worst_level == WARN and summary.worst_level != OK
    assert "start_offset=3.5 s" in summary.reason, summary.reason
    assert summary.force_samples == summary.response_samples == 2501  # 3.5..4.0 s at 5 kHz
    assert summary.exceeded() == summary.labels  # every row WARN: nothing is OK on a partial replay
    assert pipe["player"].wait(30) == 0, pipe["player"].log()
    with pytest.raises(RuntimeError, match="one pipeline per test"):
        gmss_pipeline(example_params())
    codes = pipe.stop()
    assert codes == {"player": 0, "bounds": 0, "coupling": 0}, pipe.logs()
    assert "SIGINT received" in pipe["bounds"].log() and "SIGINT received" in pipe["coupling"].log()


def _status(label: str, level: int, **values: str) -> DiagnosticStatus:
    return DiagnosticStatus(level=bytes([level]), name=f"bounds: {label}", message="m",
                            values=[KeyValue(key=k, value=v) for k, v in {"label": label, **values}.items()])


def test_summary_reads_the_rows_of_a_summary_message():
    common = dict(state="final", reason="", force_samples="10", response_samples="10")
    msg = DiagnosticArray(status=[_status("n1_d1", 0, transient_g="1.5", bound_g="2.0", **common),
                                  _status("n1_d2", 1, transient_g="0.5", bound_g="0.4", **common)])
    s = Summary.from_message(msg)
    assert s.state == "final" and s.reason == "" and len(s) == 2 and s.labels == ["n1_d1", "n1_d2"]
    assert s.levels == [Level.OK, Level.WARN] and s.worst_level == WARN and s.exceeded() == ["n1_d2"]
    assert s.value("n1_d1", "bound_g") == 2.0 and s.force_samples == 10
    with pytest.raises(KeyError, match="n1_d1, n1_d2"):
        s.row("n9_d9")
    assert Summary([]).worst_level == Level.STALE and Summary([]).state == ""


def test_ros_env_isolation(monkeypatch):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    monkeypatch.delenv("GMSS_TEST_DOMAINS", raising=False)
    a, b = RosEnv(), RosEnv()
    try:
        assert a.domain_id != b.domain_id and 120 <= a.domain_id <= 229
        env = a.subprocess_env()
        assert env["ROS_DOMAIN_ID"] == str(a.domain_id) and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    finally:
        a.close()
        b.close()


def test_final_returns_the_incomplete_end_state_at_once_when_every_block_is_rejected(gmss_pipeline, ros_env):
    """End to end: 1e200 forces (published by the test as a player would: after every consumer
    matched), every block rejected by both nodes.  ``final()`` waited its full 120 s (no end state was ever
    published); now the bounds node publishes ``incomplete`` with "N of M blocks rejected: <reason>" within
    ``stall_timeout`` (2 s here; ``final_timeout`` 60 s) of the end of the bag."""
    import json
    import time

    import numpy as np
    from std_msgs.msg import Float64MultiArray, String

    from gmss_ros.io.blocks import encode_block
    from gmss_ros.io.models import load_model_set
    from gmss_ros.nodes import topics

    pipe = gmss_pipeline(example_params(), bounds={"stall_timeout": 2.0, "final_timeout": 60.0})
    labels = list(load_model_set(example_params()).launch_vehicle.mode_labels)
    node = ros_env.node("hand_player")
    info = node.create_publisher(String, topics.EVENT_INFO, topics.qos(topics.EVENT_INFO))
    status = node.create_publisher(String, topics.STATUS, topics.qos(topics.STATUS))
    blocks = node.create_publisher(Float64MultiArray, topics.MODAL_FORCE, topics.qos(topics.MODAL_FORCE))
    # matched both ways: our publishers see coupling and bounds, and bounds reports our topics' publishers
    assert ros_env.wait_for_match(blocks, 2, 30) and ros_env.wait_for_match(info, 2, 30)
    assert ros_env.wait_for_match(status, 1, 30)
    assert ros_env.spin_until(lambda: pipe.reported("bounds: inputs", "force_publishers") >= 1
                              and pipe.reported("bounds: inputs", "status_publishers") >= 1, 30), pipe.logs()
    n, dt = 1000, 2e-4
    info.publish(String(data=json.dumps({"event_id": "huge", "sample_rate_hz": 1.0 / dt, "first_sample_time_s": 0.0,
                                         "play_samples": n, "partial": ""})))
    status.publish(String(data=json.dumps({"state": "playing", "event": "start"})))
    t = dt * np.arange(n)
    for k in range(0, n, 100):
        blocks.publish(encode_block(t[k:k + 100], np.full((100, len(labels)), 1e200), labels))
    status.publish(String(data=json.dumps({"state": "done", "event": "done", "total_samples": n})))
    t_done = time.monotonic()
    summary = pipe.final(timeout=50.0)
    waited = time.monotonic() - t_done
    assert summary.state == "incomplete", summary.rows[0]
    assert waited < 30.0, waited  # stall_timeout (2 s) + the bounds node's timer, far below final_timeout (60 s)
    assert summary.reason.startswith("/lv/modal_force: 10 of 10 blocks rejected: |value| 1e+200 at t=0 s, "
                                     "channel 'R1' exceeds 1e+100"), summary.reason
    assert summary.worst_level == ERROR and summary.force_samples == 0
    assert not any("started after the player" in e for e in pipe.errors("bounds")), pipe.errors("bounds")


# ------------------------------------------------------------------ domain ids


def test_ros_env_honours_an_exported_ros_domain_id_and_waits_for_it(monkeypatch):
    """The fixtures leased from 120..229 whatever ROS_DOMAIN_ID said; now an exported id is the one used (leased
    like any other: a second environment waits for it instead of sharing it)."""
    import threading

    monkeypatch.delenv("GMSS_TEST_DOMAINS", raising=False)
    monkeypatch.setenv("ROS_DOMAIN_ID", "232")
    a = RosEnv()
    try:
        assert a.domain_id == 232 and a.subprocess_env()["ROS_DOMAIN_ID"] == "232"
        with pytest.raises(RuntimeError, match=r"no free ROS domain id in \[232, 232\] \(exported ROS_DOMAIN_ID=232\)"):
            RosEnv(wait=0.3)
        threading.Timer(0.5, a.close).start()
        b = RosEnv(wait=30.0)  # gets it once the first one released it
        assert b.domain_id == 232
        b.close()
    finally:
        a.close()


_PROBE_TEST = """
import os

def test_ids(ros_env):
    print("LEASED", ros_env.domain_id, os.environ.get("GMSS_TEST_DOMAINS"))
    assert {lo} <= ros_env.domain_id <= {hi}
"""


def _run_probe(tmp_path: Path, lo: int, hi: int, *args: str, **env: str) -> subprocess.CompletedProcess:
    (tmp_path / "test_probe.py").write_text(_PROBE_TEST.format(lo=lo, hi=hi), encoding="utf-8")
    base = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "ROS_DOMAIN_ID", "GMSS_TEST"))}
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider", *args,
                           "test_probe.py"], cwd=tmp_path, env={**base, **env, "ROS_LOG_DIR": str(tmp_path / "log")},
                          capture_output=True, text=True, timeout=300)


def test_the_domain_range_is_set_with_ros_domains_or_gmss_test_domains(tmp_path):
    r = _run_probe(tmp_path, 225, 226, "--ros-domains", "225-226", ROS_DOMAIN_ID="42")  # the option wins
    assert r.returncode == 0 and "LEASED 22" in r.stdout and "225-226" in r.stdout, r.stdout + r.stderr
    r = _run_probe(tmp_path, 227, 227, GMSS_TEST_DOMAINS="227")
    assert r.returncode == 0 and "LEASED 227" in r.stdout, r.stdout + r.stderr
    r = _run_probe(tmp_path, 0, 232, "--ros-domains", "300-310")
    assert r.returncode == 4, r.stdout + r.stderr  # pytest's usage error, one line, no test run
    assert "ERROR: --ros-domains='300-310': expected a ROS domain id range LO-HI or one id" in r.stderr, r.stderr
    r = _run_probe(tmp_path, 0, 232, ROS_DOMAIN_ID="x")
    assert r.returncode == 4 and "ROS_DOMAIN_ID='x': not an integer" in r.stderr, r.stdout + r.stderr
