"""Start-up of the node processes: unknown parameters, bad params files, --help, early signals.

Every case runs the real executable (``.venv/bin/<node>``, as ``ros2 run`` finds it) or
``python -m gmss_ros.nodes <node>`` as a subprocess and checks the exit code and that
stderr is one line naming the parameter/file, without a traceback.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gmss_ros.nodes.params import NODES
from ros_helpers import REPO

PARAMS = REPO / "config" / "galileo.yaml"
BIN = Path(sys.executable).parent


def _cmd(node):
    exe = BIN / node
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "gmss_ros.nodes", node]


def _run(ros_env, node, *args, timeout=60):
    env = dict(ros_env.subprocess_env(), PYTHONPATH=str(REPO))
    return subprocess.run([*_cmd(node), *args], env=env, capture_output=True, text=True, timeout=timeout)


def _one_line(stderr):
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


@pytest.mark.parametrize("node,args,name,close", [
    ("player", ["-p", "raet:=2.0"], "raet", "rate"),
    ("bounds", ["--params-file", str(PARAMS), "-p", "desing_limit_g:=3.0"], "desing_limit_g", "design_limit_g"),
    ("coupling", ["--params-file", str(PARAMS), "-p", "time_tolerence:=0.01"], "time_tolerence", "time_tolerance"),
])
def test_misspelled_parameter_is_rejected(ros_env, node, args, name, close):
    r = _run(ros_env, node, "--ros-args", *args)
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    assert f"'{name}'" in line and f"did you mean '{close}'" in line, line


def test_shared_section_accepts_siblings_and_rejects_unknown_keys(ros_env, tmp_path):
    shared = tmp_path / "shared.yaml"
    # a /** section for all three nodes: player, bounds and rclpy keys, plus the file-only 'event'
    shared.write_text("/**:\n  ros__parameters:\n    rate: 0.0\n    duration: 0.02\n    design_limit_g: 3.0\n"
                      "    spacecraft: x.yaml\n    event: galileo_event.yaml\n    use_sim_time: false\n"
                      "    wait_for_subscribers: ['none']\n")  # plays into the void: no subscriber here
    r = _run(ros_env, "player", "--ros-args", "--params-file", str(shared), "-p", "use_sim_time:=false")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "done:" in r.stderr
    typo = tmp_path / "typo.yaml"
    typo.write_text("/**:\n  ros__parameters:\n    rate: 0.0\n    desing_limit_g: 3.0\n")
    r = _run(ros_env, "player", "--ros-args", "--params-file", str(typo))
    assert r.returncode == 2 and "'desing_limit_g'" in _one_line(r.stderr), r.stderr
    # a section naming the player (not shared) must hold player parameters only; -p too
    own = tmp_path / "own.yaml"
    own.write_text("/player:\n  ros__parameters:\n    rate: 0.0\n    design_limit_g: 3.0\n"
                   "/bounds:\n  ros__parameters:\n    design_limit_g: 3.0\n")
    r = _run(ros_env, "player", "--ros-args", "--params-file", str(own))
    assert r.returncode == 2 and "'design_limit_g'" in _one_line(r.stderr) and "bounds" in r.stderr, r.stderr
    r = _run(ros_env, "player", "--ros-args", "-p", "design_limit_g:=3.0")
    assert r.returncode == 2 and "'design_limit_g'" in _one_line(r.stderr), r.stderr


def test_inprocess_node_rejects_unknown_override(ros_env, tmp_path):
    from rclpy.parameter import Parameter

    from gmss_ros.nodes._common import NodeConfigError
    from gmss_ros.nodes.player import Player

    with pytest.raises(NodeConfigError, match="'raet'.*did you mean 'rate'"):
        Player(context=ros_env.context, parameter_overrides=[Parameter("raet", value=2.0)])


@pytest.mark.parametrize("node", ["player", "coupling", "bounds"])
def test_bad_params_file_gives_one_line(ros_env, tmp_path, node):
    cases = {
        "missing.yaml": (None, "file not found"),
        "broken.yaml": ("/**:\n  ros__parameters: [1\n", "not valid YAML at line"),
        "list.yaml": ("- 1\n- 2\n", "expected a mapping"),
        "flat.yaml": ("rate: 1.0\n", "'ros__parameters'"),
    }
    for fname, (text, what) in cases.items():
        path = tmp_path / fname
        if text is not None:
            path.write_text(text)
        r = _run(ros_env, node, "--ros-args", "--params-file", str(path))
        assert r.returncode == 2, (fname, r.stderr)
        line = _one_line(r.stderr)
        assert line.startswith(f"{node}: --params-file {path}: ") and what in line, line
    r = _run(ros_env, node, "--ros-args", "-p", "rate")
    assert r.returncode == 2 and "-p rate: expected NAME:=VALUE" in _one_line(r.stderr), r.stderr


@pytest.mark.parametrize("node", ["player", "coupling", "bounds"])
@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_is_a_usage_summary_from_the_table(ros_env, node, flag):
    t0 = time.monotonic()
    r = _run(ros_env, node, flag, timeout=30)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    out = r.stdout
    assert out.startswith(f"{node.capitalize()} node:") and "usage:" in out and "topics:" in out
    assert "``" not in out and ":func:" not in out  # no Sphinx markup
    for p in NODES[node].parameters:
        line = next(ln for ln in out.splitlines() if ln.split()[:1] == [p.name])
        assert p.type_name in line and p.description in line, line
    assert len(out.splitlines()) < 60
    assert time.monotonic() - t0 < 20  # (the player used to play the bag instead)
    assert "playing /" not in out and "done:" not in out


_SIGNAL_DELAYS = (0.0, 0.05, 0.2, 0.5)  # s after the handlers are in place: imports, rclpy.init, node set-up


def _wait_handlers(p, timeout=10.0):
    """Wait until the process catches SIGTERM (``SigCgt`` in /proc: Python itself never does).

    The interpreter's own start-up (~30-60 ms here, before any code of the package runs)
    is the one window no Python code can cover; the delays count from the end of it.
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end and p.poll() is None:
        try:
            with open(f"/proc/{p.pid}/status") as fh:
                cgt = next(int(ln.split()[1], 16) for ln in fh if ln.startswith("SigCgt:"))
        except (OSError, StopIteration):
            cgt = 0
        if cgt & (1 << (signal.SIGTERM - 1)):
            return
        time.sleep(0.002)
    raise AssertionError("the node never installed its SIGTERM handler")


def _signal_early(ros_env, cmd, sig, delay, ignore_sigint=False):
    env = dict(ros_env.subprocess_env(), PYTHONPATH=str(REPO))
    pre = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignore_sigint else None
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=pre)
    _wait_handlers(p)
    time.sleep(delay)
    p.send_signal(sig)
    try:
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    return p.returncode, out + err


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="Linux /proc")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("delay", _SIGNAL_DELAYS)
def test_early_signal_exits_0_without_traceback(ros_env, sig, delay):
    rc, text = _signal_early(ros_env, [*_cmd("player"), "--ros-args", "-p", "rate:=1.0"], sig, delay)
    assert rc == 0, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert "done:" not in text  # stopped, not played to the end


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="Linux /proc")
@pytest.mark.parametrize("delay", _SIGNAL_DELAYS)
def test_early_sigint_stops_a_node_whose_parent_ignores_sigint(ros_env, delay):
    # python -m gmss_ros.nodes: the module form is signal-safe from the start too
    cmd = [sys.executable, "-m", "gmss_ros.nodes", "player", "--ros-args", "-p", "rate:=1.0"]
    t0 = time.monotonic()
    rc, text = _signal_early(ros_env, cmd, signal.SIGINT, delay, ignore_sigint=True)
    assert rc == 0 and "Traceback" not in text, text
    assert "done:" not in text and time.monotonic() - t0 < 4.0, text  # the shipped bag lasts 4 s at rate 1


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="Linux /proc")
def test_signal_while_running_coupling_and_bounds(ros_env):
    for node, sig in (("coupling", signal.SIGTERM), ("bounds", signal.SIGINT)):
        rc, text = _signal_early(ros_env, [*_cmd(node), "--ros-args", "--params-file", str(PARAMS)], sig, 0.3)
        assert rc == 0 and "Traceback" not in text, (node, text)


def test_docs_nodes_md_is_generated_from_the_parameter_tables():
    """docs/nodes.md is what tools/gen_node_docs.py writes from the tables the nodes declare (no drift)."""
    import subprocess
    import sys as _sys
    from pathlib import Path as _Path

    from gmss_ros.nodes.params import NODES

    root = _Path(__file__).resolve().parents[1]
    res = subprocess.run([_sys.executable, str(root / "tools" / "gen_node_docs.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    text = (root / "docs" / "nodes.md").read_text()
    for info in NODES.values():
        for prm in info.parameters:
            assert f"| `{prm.name}` |" in text
        for _d, topic, _t, _m in info.topics:
            assert f"`{topic}`" in text
