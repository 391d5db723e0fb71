"""gmss_ros.dynamics is a ROS-free library: importing it must not import rclpy."""
import ast
import pathlib
import subprocess
import sys

DYN = pathlib.Path(__file__).resolve().parents[1] / "gmss_ros" / "dynamics"


def test_dynamics_sources_never_import_ros():
    offenders = []
    for path in sorted(DYN.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                root = n.split(".")[0]
                if root in {"rclpy", "rosbags", "mcap", "mcap_ros2", "std_msgs", "gmss_ros"} and not n.startswith(
                    "gmss_ros.dynamics"
                ):
                    offenders.append(f"{path.name}: import {n}")
    assert not offenders, offenders


def test_importing_dynamics_does_not_load_rclpy():
    code = "import sys, gmss_ros.dynamics; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_public_api_is_the_documented_one():
    """``gmss_ros.dynamics.__all__`` = the names of DEVELOPERS.md "Core API", each importable."""
    import re

    import gmss_ros.dynamics as dyn

    text = (DYN.parents[1] / "DEVELOPERS.md").read_text()
    core = text[text.index("## Core API"):]
    core = core[:core.index("\n## ", 1)]
    documented = {w for span in re.findall(r"`([^`]+)`", core) for w in re.findall(r"[A-Za-z_]\w*", span)}
    missing = [n for n in dyn.__all__ if n not in documented]
    assert not missing, f"exported but not in DEVELOPERS.md Core API: {missing}"
    for name in dyn.__all__:
        assert getattr(dyn, name) is not None
