"""The coupling node's ``cache_dir`` parameter: the start-up decomposition goes through the cache."""
import time

import pytest
from rclpy.parameter import Parameter

from gmss_ros.dynamics import decomposition_cache as dc
from gmss_ros.nodes.coupling import CouplingNode
from ros_helpers import REPO


def _node(env, cache_dir):
    overrides = [
        Parameter("spacecraft", value=str(REPO / "config" / "galileo_sc.yaml")),
        Parameter("launch_vehicle", value=str(REPO / "config" / "galileo_lv.yaml")),
        Parameter("cache_dir", value=cache_dir),
    ]
    return env.add(CouplingNode(context=env.context, parameter_overrides=overrides))


def _decomposed(node, timeout=30.0):
    t0 = time.monotonic()
    while node.system._decomp is None and time.monotonic() - t0 < timeout:
        time.sleep(0.02)
    return node.system._decomp


@pytest.mark.parametrize("setting", ["dir", "", "auto"])
def test_node_start_up_uses_the_cache_dir_parameter(ros_env, tmp_path, monkeypatch, setting):
    monkeypatch.setattr(dc, "MIN_DOF", 0)  # the example's 75-DOF system, cached as a coupled-loads size one is
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    value = {"dir": str(tmp_path / "cache"), "": "", "auto": "auto"}[setting]
    node = _node(ros_env, value)
    assert _decomposed(node) is not None
    files = sorted(tmp_path.rglob("decomposition-*.npz"))
    if setting == "":
        assert not files
    else:
        want = tmp_path / "cache" if setting == "dir" else tmp_path / "xdg" / "gmss_ros"
        assert len(files) == 1 and files[0].parent == want
        # a second start reads it (no decomposition computed)
        def computed(*args, **kwargs):
            raise AssertionError("computed on a warm start")

        monkeypatch.setattr(dc.ModalDecomposition, "__init__", computed)
        assert _decomposed(_node(ros_env, value)) is not None
