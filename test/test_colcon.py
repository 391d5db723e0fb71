"""colcon build of the package and its executables found the way ``ros2 run`` finds them.

``ros2 run gmss_ros coupling`` looks the package up in the ament index
(``AMENT_PREFIX_PATH``), takes its prefix (``get_package_prefix``) and runs
``<prefix>/lib/gmss_ros/coupling``; ros2cli is not installed here, so the test
repeats those steps with ``ament_index_python``.  colcon's default (isolated) install
layout puts the package prefix at ``<install-base>/gmss_ros``: that is what sourcing
``<install-base>/setup.sh`` adds to ``AMENT_PREFIX_PATH`` and what the test uses.
"""
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ros_helpers import REPO, wait_for_log

COLCON = Path(sys.executable).with_name("colcon")




@pytest.fixture(scope="module")
def install(tmp_path_factory):
    """colcon build into a temporary build/install base; returns the install base."""
    if not COLCON.exists():
        pytest.skip(f"colcon not installed next to {sys.executable}")
    tmp = tmp_path_factory.mktemp("colcon")
    cmd = [str(COLCON), "--log-base", str(tmp / "log"), "build", "--base-paths", str(REPO),
           "--build-base", str(tmp / "build"), "--install-base", str(tmp / "install")]
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    env.pop("AMENT_PREFIX_PATH", None)
    r = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Finished <<< gmss_ros" in r.stdout, r.stdout
    return tmp / "install"


def _installed_env(install: Path, base: dict) -> dict:
    """The environment sourcing ``install/setup.sh`` gives: ament prefix + the installed Python package first."""
    prefix = install / "gmss_ros"
    site = next(prefix.glob("lib/python3*/site-packages"))
    env = dict(base)
    env["AMENT_PREFIX_PATH"] = str(prefix)
    env["PYTHONPATH"] = os.pathsep.join([str(site), *filter(None, [base.get("PYTHONPATH")])])
    return env


def _ros2_run_path(install: Path, monkeypatch, exe: str) -> Path:
    from ament_index_python.packages import get_package_prefix, get_resources

    monkeypatch.setenv("AMENT_PREFIX_PATH", str(install / "gmss_ros"))
    assert "gmss_ros" in get_resources("packages")
    prefix = Path(get_package_prefix("gmss_ros"))
    assert prefix == install / "gmss_ros"
    path = prefix / "lib" / "gmss_ros" / exe
    assert path.is_file() and os.access(path, os.X_OK), path
    return path


def test_colcon_install_layout_and_help(install, monkeypatch, tmp_path):
    env = _installed_env(install, dict(os.environ))
    for exe in ("coupling", "bounds"):
        path = _ros2_run_path(install, monkeypatch, exe)
        r = subprocess.run([str(path), "--help"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith({"coupling": "Coupling node", "bounds": "Bounds node"}[exe]), r.stdout[:200]
    for exe in ("player", "gmss"):
        _ros2_run_path(install, monkeypatch, exe)
    share = install / "gmss_ros" / "share" / "gmss_ros"
    assert (share / "package.xml").is_file() and (share / "config" / "galileo.yaml").is_file()
    # the executables import the installed copy of the package, not the source tree
    r = subprocess.run([sys.executable, "-c", "import gmss_ros.nodes.coupling as m; print(m.__file__)"],
                       env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert Path(r.stdout.strip()).is_relative_to(install), r.stdout + r.stderr
    # the Fast DDS profile the node processes load is installed with the package
    r = subprocess.run([sys.executable, "-c", "from gmss_ros.nodes.runtime import fastdds_profile as f; "
                        "print(f({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}))"],
                       env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    paths = [Path(x) for x in r.stdout.split()]
    assert [p.name for p in paths] == ["fastdds_localhost.xml"], r.stdout + r.stderr
    assert all(p.is_file() and p.is_relative_to(install) for p in paths), paths


def test_installed_coupling_starts_with_share_models_and_stops_on_sigint(install, monkeypatch, tmp_path, ros_env):
    path = _ros2_run_path(install, monkeypatch, "coupling")
    env = _installed_env(install, ros_env.subprocess_env())
    log = tmp_path / "coupling.log"
    with open(log, "w") as fh:
        # relative model names, no params file: resolved in the installed share/gmss_ros/config
        p = subprocess.Popen([str(path), "--ros-args", "-p", "spacecraft:=galileo_sc.yaml",
                              "-p", "launch_vehicle:=galileo_lv.yaml"],
                             env=env, cwd=tmp_path, stdout=fh, stderr=subprocess.STDOUT)
        try:
            wait_for_log(log, "coupled galileo_sc", p, 60)
            p.send_signal(signal.SIGINT)
            rc = p.wait(20)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
    text = log.read_text()
    assert rc == 0, text
    assert "Traceback" not in text and "SIGINT received" in text, text


def test_installed_coupling_bad_model_exits_2(install, monkeypatch, tmp_path, ros_env):
    path = _ros2_run_path(install, monkeypatch, "coupling")
    env = _installed_env(install, ros_env.subprocess_env())
    bad = tmp_path / "bad_sc.yaml"
    shutil.copy(REPO / "config" / "galileo_sc.yaml", bad)
    bad.write_text(bad.read_text().replace("kind: spacecraft", "kind: spaceship"))
    r = subprocess.run([str(path), "--ros-args", "-p", f"spacecraft:={bad}", "-p", "launch_vehicle:=galileo_lv.yaml"],
                       env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    out = r.stdout + r.stderr
    assert "Traceback" not in out and str(bad) in out and "kind" in out, out
