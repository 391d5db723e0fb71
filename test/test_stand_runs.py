"""``gmss stand`` driving the managed nodes: runs in a row without restarting them, and a failed transition.

Run as a user runs it (its own session, output read back, children checked gone through ``/proc``: the helpers of
``test_stand_cli``).  Truth: the verdict each bag gives on its own (the bag scaled by 0.3 stays below
``design_limit_g`` 1 g, the shipped one's 1.6 g transients exceed it), and the line a plain start-up of the node
prints for the same bad parameter.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from gmss_ros import exit_codes
from gmss_ros.io.bag import read_force_bag, write_force_bag
from gmss_ros.io.models import load_model_set
from ros_helpers import REPO
from test_stand_cli import _gone, run_stand  # noqa: F401 - the fixture

PARAMS = REPO / "config" / "galileo.yaml"
BAG = REPO / "bags" / "galileo_liftoff"

pytestmark = pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")


def _bag(tmp_path: Path, name: str, scale: float) -> Path:
    """The first 2000 samples (0.4 s) of the shipped event, forces times ``scale``."""
    ms = load_model_set(PARAMS)
    bag = read_force_bag(BAG)
    return Path(write_force_bag(tmp_path / name, bag.times[:2000], scale * bag.modal_force[:2000],
                                modal_channels=list(ms.launch_vehicle.mode_labels), block_size=100))


def test_runs_and_bags_in_a_row_without_restarting_the_nodes(run_stand, tmp_path):
    """Two bags, --runs 2: four runs on one coupling and one bounds process (deactivate/activate between runs),
    each run's summary reported, exit code the worst run's (FINAL_ERROR: the full-size bag's transients exceed
    design_limit_g; the scaled one's do not)."""
    small, big = _bag(tmp_path, "small", 0.3), _bag(tmp_path, "big", 1.0)
    stand = run_stand("--params-file", str(PARAMS), "--bag", str(small), "--bag", str(big), "--runs", "2",
                      "--rate", "0", "--once", "-p", "design_limit_g:=1.0")
    assert stand.wait(300) == exit_codes.FINAL_ERROR, stand.report()
    out = stand.stdout()
    assert len(re.findall(r"\[stand\] started coupling", out)) == 1, out
    assert len(re.findall(r"\[stand\] started bounds", out)) == 1, out
    assert len(re.findall(r"\[stand\] started player", out)) == 4, out
    for k in (2, 3, 4):
        assert f"[stand] run {k}/4: coupling and bounds deactivated and activated again" in out, out
    for k, (name, code, worst) in enumerate([("small", 0, "OK"), ("big", 4, "ERROR")] * 2, start=1):
        assert f"[stand] run {k}/4: summary final: 18 rows, 2000 samples, worst level {worst}" in out, out
        assert f"[stand] run {k}/4: {name}: exit code {code}" in out, out
    assert f"[stand] exit code 4: {exit_codes.CODES[4]} (the worst of 4 runs)" in out, out
    assert "Traceback" not in out + stand.stderr()
    assert _gone(stand.pids().values()), stand.report()


def test_a_failed_configure_is_reported_with_the_nodes_reason(run_stand, ros_env):
    """A GMSS option the stand's checks do not know about: the bounds node's configure fails; the stand prints
    the node's own line (the one a plain start-up prints) and exits 2, nothing left running."""
    plain = subprocess.run([sys.executable, "-m", "gmss_ros.nodes", "bounds", "--ros-args", "--params-file",
                            str(PARAMS), "-p", "method:=eq99"], env=ros_env.subprocess_env(), capture_output=True,
                           text=True, timeout=120)
    assert plain.returncode == 2, plain.stderr
    reason = plain.stderr.strip().split("]: ", 1)[1]
    assert "method" in reason and "eq99" in reason
    stand = run_stand("--params-file", str(PARAMS), "-p", "bounds.method:=eq99")
    assert stand.wait(180) == exit_codes.BAD_INPUT, stand.report()
    assert f"gmss stand: error: bounds: configure failed: {reason}" in stand.stderr(), stand.report()
    assert "Traceback" not in stand.stdout() + stand.stderr()
    assert _gone(stand.pids().values()), stand.report()


def test_runs_needs_a_bag_and_a_positive_count(tmp_path, capsys):
    from gmss_ros.cli import main as gmss_main

    assert gmss_main(["stand", "--params-file", str(PARAMS), "--runs", "2"]) == exit_codes.USAGE
    assert "--runs needs --bag" in capsys.readouterr().err
    assert gmss_main(["stand", "--params-file", str(PARAMS), "--bag", str(BAG), "--runs", "0"]) == exit_codes.USAGE
    assert "--runs 0: must be an integer >= 1" in capsys.readouterr().err
