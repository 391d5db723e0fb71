"""gmss_ros.dynamics is a ROS-free library: importing it must not import rclpy."""
import ast
import pathlib
import subprocess
import sys

DYN = pathlib.Path(__file__).resolve().parents[1] / "gmss_ros" / "dynamics"
#: the one module of gmss_ros outside dynamics/ that dynamics may import: the package-data lookup (stdlib only)
ALLOWED = {"gmss_ros._paths"}


def _imports(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            yield node.module


def test_dynamics_sources_never_import_ros():
    offenders = []
    for path in sorted(DYN.rglob("*.py")):
        for n in _imports(path):
            root = n.split(".")[0]
            if root in {"rclpy", "rosbags", "mcap", "mcap_ros2", "std_msgs", "gmss_ros"} and not n.startswith(
                "gmss_ros.dynamics"
            ) and n not in ALLOWED:
                offenders.append(f"{path.name}: import {n}")
    assert not offenders, offenders


def test_the_modules_dynamics_may_import_use_the_standard_library_only():
    for name in ALLOWED:
        path = DYN.parents[1].joinpath(*name.split(".")).with_suffix(".py")
        third_party = [n for n in _imports(path) if n.split(".")[0] not in sys.stdlib_module_names | {"__future__"}]
        assert not third_party, f"{name} imports {third_party}"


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
