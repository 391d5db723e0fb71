"""The plugin's ``gmss_nodes`` fixture: one pair of managed nodes for every test of this module.

Truth: ``table1`` offline on the bag (each run's summary equals it within round-off), and the node processes' pids
(the same in every test: configured once, never restarted).
"""
from __future__ import annotations

import pytest

from gmss_ros.dynamics import table1
from gmss_ros.io.bag import read_force_bag
from gmss_ros.io.models import load_model_set
from ros_helpers import REPO

PARAMS = REPO / "config" / "galileo.yaml"
BAG = REPO / "bags" / "galileo_liftoff"
SEEN: dict[str, set[int]] = {"coupling": set(), "bounds": set()}

pytestmark = pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")


@pytest.fixture(scope="module")
def reference():
    ms = load_model_set(PARAMS)
    bag = read_force_bag(BAG)
    return bag.times.size, table1(ms.spacecraft, ms.launch_vehicle, bag.modal_force, 1.0 / bag.sample_rate)


def _check(summary, ref, n) -> None:
    assert summary.state == "final", (summary.state, summary.reason)
    assert summary.labels == [r["label"] for r in ref.rows]
    for r, want in zip(summary.rows, ref.rows):
        assert r["force_samples"] == r["response_samples"] == str(n), r
        for k in ("transient_g", "bound_g", "eq31_g", "eq32_g"):
            assert float(r[k]) == pytest.approx(want[k], rel=1e-9, abs=1e-12), (r["label"], k)


@pytest.mark.parametrize("k", range(3))
def test_each_test_gets_a_fresh_run_on_the_same_configured_nodes(gmss_nodes, reference, k):
    n, ref = reference
    pipe = gmss_nodes(PARAMS)
    _check(pipe.run(BAG), ref, n)
    assert pipe.runs == k + 1
    for name in SEEN:
        SEEN[name].add(pipe[name].pid)
        assert pipe[name].running
    assert all(len(p) == 1 for p in SEEN.values()), SEEN  # never restarted
    assert [s for s in pipe.supervisor.events["coupling"] if s[1] == "configuring"] == [("unconfigured",
                                                                                        "configuring")]


def test_other_arguments_are_refused_within_the_module(gmss_nodes):
    gmss_nodes(PARAMS)
    with pytest.raises(RuntimeError, match="one pair of nodes per module"):
        gmss_nodes(PARAMS, bounds={"design_limit_g": 3.0})
