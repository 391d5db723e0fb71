"""Process-level runtime settings of the node executables (gmss_ros.nodes.runtime).

* ``keep_heap``: glibc keeps freed block-sized arrays in the heap, so a stream of
  blocks does not first-touch fresh pages every block (minor page faults counted by
  the kernel, in a child process with and without it).
* ``fastdds_profile``: which Fast DDS profile a node process loads for which
  environment, the shipped XML file, and a started ``coupling`` process really
  mapping the enlarged (8 MB) shared-memory segment, or only the 512 kB default with
  the user's own profile.
* importing ``gmss_ros.nodes`` changes no environment variable; a node process runs
  single-threaded BLAS.
"""
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from gmss_ros.nodes.runtime import fastdds_profile
from gmss_ros.testing import NodeProcess
from ros_helpers import REPO

PARAMS = REPO / "config" / "galileo.yaml"
DATA = REPO / "gmss_ros" / "data"
NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}

_FAULTS = r"""
import resource, sys
from gmss_ros.nodes.runtime import limit_blas_threads
limit_blas_threads()  # single-threaded BLAS, as in a node process
import numpy as np
if sys.argv[1] == "1":
    from gmss_ros.nodes.runtime import keep_heap
    assert keep_heap()
from gmss_ros.dynamics.coupling import couple
from gmss_ros.io.models import load_model_set
ms = load_model_set(sys.argv[2])
integ = couple(ms.launch_vehicle, ms.spacecraft).integrator(2e-4)
F = np.random.default_rng(0).standard_normal((20400, ms.launch_vehicle.n_modes))
def event():  # what the coupling node computes for the example bag at rate 0: 12 batches of 17 blocks
    integ.reset()
    for i in range(0, F.shape[0], 1700):
        integ.step(F[i:i + 1700]).sc_acceleration(0)
event()
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
event()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
"""


def _faults(keep: bool) -> int:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", _FAULTS, "1" if keep else "0", str(PARAMS)], env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    return int(out.stdout.strip())


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_keep_heap_removes_per_block_page_faults():
    without, with_ = _faults(False), _faults(True)
    # the second pass over the event: ~13 000 faults (fresh pages for every batch) without, ~0 with
    assert without > 5_000, without
    assert with_ < without / 20, (with_, without)


def test_fastdds_profile_selection():
    local = fastdds_profile({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert local == DATA / "fastdds_localhost.xml"
    assert fastdds_profile({"ROS_AUTOMATIC_DISCOVERY_RANGE": "localhost "}) == local
    for rng in ("", "SUBNET", "SYSTEM_DEFAULT"):  # other ranges: Fast DDS defaults (the former opt-in is gone)
        assert fastdds_profile({"ROS_AUTOMATIC_DISCOVERY_RANGE": rng}) is None
        assert fastdds_profile({"ROS_AUTOMATIC_DISCOVERY_RANGE": rng, "GMSS_FASTDDS_PROFILE": "network"}) is None
    assert fastdds_profile({"RMW_IMPLEMENTATION": "rmw_fastrtps_dynamic_cpp",
                            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}) == local
    # the user's own profile or another RMW: DDS left as configured
    assert fastdds_profile({"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml",
                            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}) is None
    assert fastdds_profile({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}) is None


def _transports(path: Path) -> dict:
    root = ET.parse(path).getroot()
    out = {}
    for d in root.iterfind(".//f:transport_descriptor", NS):
        seg = d.find("f:segment_size", NS)
        out[d.find("f:transport_id", NS).text] = (d.find("f:type", NS).text,
                                                  int(seg.text) if seg is not None else None)
    used = [t.text for t in root.iterfind(".//f:participant//f:userTransports/f:transport_id", NS)]
    builtin = root.find(".//f:participant//f:useBuiltinTransports", NS).text
    return {"descriptors": out, "used": used, "builtin": builtin}


def test_shipped_profiles():
    loc = _transports(DATA / "fastdds_localhost.xml")
    assert loc["used"] == ["gmss_shm"] and loc["builtin"] == "false"
    assert loc["descriptors"]["gmss_shm"] == ("SHM", 8 << 20)  # rmw_fastrtps adds the loopback UDPv4 itself
    # the opt-in stand profile (FASTRTPS_DEFAULT_PROFILES_FILE; never loaded by the nodes: fastdds_profile above):
    # Fast DDS's own pair of transports with the same segment; run across hosts in test_multihost.py
    net = _transports(DATA / "fastdds_network.xml")
    assert net["used"] == ["gmss_shm", "gmss_udpv4"] and net["builtin"] == "false"
    assert net["descriptors"] == {"gmss_shm": ("SHM", 8 << 20), "gmss_udpv4": ("UDPv4", None)}
    assert sorted(p.name for p in DATA.glob("fastdds_*.xml")) == ["fastdds_localhost.xml", "fastdds_network.xml"]


def _shm_segments_kb(pid: int) -> list[int]:
    sizes = []
    with open(f"/proc/{pid}/maps") as fh:
        for line in fh:
            parts = line.split()
            if len(parts) > 5 and parts[5].startswith("/dev/shm/fastrtps_") and "port" not in parts[5]:
                lo, hi = (int(x, 16) for x in parts[0].split("-"))
                sizes.append((hi - lo) // 1024)
    return sizes


def _segments_of_started_node(tmp_path: Path, env: dict) -> list[int]:
    # the plugin's node process (python -m gmss_ros.nodes coupling, output in a file)
    p = NodeProcess("coupling", "coupling", ["--params-file", str(PARAMS)], env, log_path=tmp_path / "coupling.log",
                    how="module", cwd=tmp_path)
    try:
        end = time.monotonic() + 60.0
        segs: list[int] = []
        while time.monotonic() < end and p.running:
            segs = _shm_segments_kb(p.pid)
            if segs:
                time.sleep(0.5)  # every transport of the participant is up
                segs = _shm_segments_kb(p.pid)
                break
            time.sleep(0.2)
    finally:
        p.send(signal.SIGINT)
        rc = p.wait(30)
        log = p.log()
        p.stop()
    assert rc == 0, log
    return segs


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="Linux /proc")
def test_node_process_maps_the_enlarged_shm_segment(ros_env, tmp_path):
    env = ros_env.subprocess_env()
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    segs = _segments_of_started_node(tmp_path, env)
    assert any(8 << 10 <= kb <= 9 << 10 for kb in segs), segs
    mine = tmp_path / "mine.xml"  # the user's own profile (Fast DDS defaults otherwise) wins
    mine.write_text('<?xml version="1.0" encoding="UTF-8" ?>\n<profiles xmlns="http://www.eprosima.com/XMLSchemas/'
                    'fastRTPS_Profiles">\n  <participant profile_name="mine" is_default_profile="true">\n'
                    '    <rtps><name>mine</name></rtps>\n  </participant>\n</profiles>\n')
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(mine)
    segs = _segments_of_started_node(tmp_path, env)
    assert segs and all(kb < 1024 for kb in segs), segs


_RUN_NODE = r"""
import os, sys
from gmss_ros.nodes.launch import run_node
seen = {}
def factory(ctx):
    seen["switch"] = sys.getswitchinterval()
    seen["profile"] = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE")
    raise ValueError("stop here")  # a node factory's bad-input path: run_node returns 2
rc = run_node(factory, name="probe", args=["probe"])
print(rc, seen["switch"], seen["profile"])
"""


def test_run_node_sets_the_process_runtime_before_the_node_exists(ros_env):
    """GIL switch interval (1 ms) and the Fast DDS profile are in place when the factory runs."""
    env = dict(ros_env.subprocess_env(), PYTHONPATH=str(REPO))
    for k in ("FASTRTPS_DEFAULT_PROFILES_FILE", "GMSS_SWITCH_INTERVAL"):
        env.pop(k, None)
    out = subprocess.run([sys.executable, "-c", _RUN_NODE], env=env, capture_output=True, text=True, timeout=60)
    rc, switch, profile = out.stdout.split()
    assert rc == "2" and float(switch) == pytest.approx(0.001) and Path(profile) == DATA / "fastdds_localhost.xml"
    env.update(GMSS_SWITCH_INTERVAL="0.005", FASTRTPS_DEFAULT_PROFILES_FILE="/nonexistent/mine.xml")
    out = subprocess.run([sys.executable, "-c", _RUN_NODE], env=env, capture_output=True, text=True, timeout=60)
    rc, switch, profile = out.stdout.split()
    # the former GMSS_SWITCH_INTERVAL knob is gone; the user's own profile wins
    assert rc == "2" and float(switch) == pytest.approx(0.001) and profile == "/nonexistent/mine.xml"


def test_importing_the_nodes_package_changes_no_environment_and_a_node_process_has_single_threaded_blas(ros_env):
    code = ("import os; before = dict(os.environ); import gmss_ros.nodes, gmss_ros.nodes.topics; "
            "assert dict(os.environ) == before, set(os.environ) ^ set(before); "
            "from gmss_ros.nodes.launch import launch; import gmss_ros.nodes.coupling as c; "
            "c.run = lambda argv, shutdown: print(os.environ.get('OPENBLAS_NUM_THREADS')) or 0; "
            "raise SystemExit(launch('coupling', ['coupling']))")
    env = dict(ros_env.subprocess_env(), PYTHONPATH=str(REPO))
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.pop(k, None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.split() == ["1"], out.stdout + out.stderr
