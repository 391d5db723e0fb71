"""player, coupling and bounds as separate processes on a short bag (the deployed configuration).

Checks: the final summary reaches a test subscriber and equals table1() on the bag's
data; every published sample comes out of the coupling node (count in = count out);
a subscriber joining after the end still gets the summary (transient_local); a
missing bag and a corrupt MCAP make the player exit non-zero while coupling and
bounds keep running; SIGINT stops both cleanly (exit 0, no traceback).
"""
import os
import signal
import subprocess
import sys

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from gmss_ros.dynamics import table1
from gmss_ros.io.bag import write_force_bag
from gmss_ros.io.models import load_model_set
from gmss_ros.nodes._common import latched_qos
from gmss_ros.nodes.bounds import summary_rows
from gmss_ros.testing import GmssPipeline
from galileo_nodes import final_rows
from ros_helpers import REPO

PARAMS = REPO / "config" / "galileo.yaml"
N = 1000  # samples (0.2 s at 5 kHz)


_final = final_rows


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_three_processes_final_summary_late_joiner_and_bad_bags(ros_env, tmp_path):
    ms = load_model_set(PARAMS)
    times, force, _ = ms.event
    sc, lv = ms.spacecraft, ms.launch_vehicle
    F = force[2000 : 2000 + N] @ lv.phi_force
    t = times[2000 : 2000 + N] - times[2000]
    bag = write_force_bag(tmp_path / "short", t, F, modal_channels=list(lv.mode_labels), block_size=100)
    # the nodes as ``python -m gmss_ros.nodes <node>`` processes, their logs and cwd in tmp_path
    pipe = GmssPipeline(ros_env, tmp_path, PARAMS, how="module", cwd=tmp_path)
    acc = ros_env.collector("/sc/acceleration")
    summary = pipe.summary
    coupling, bounds = pipe.start_nodes(bounds={"publish_rate": 5.0}, wait=None)
    try:
        probe = ros_env.probe
        ok = ros_env.spin_until(
            lambda: probe.count_subscribers("/lv/modal_force") >= 2 and probe.count_publishers("/sc/acceleration") >= 1
            and acc.subscription.get_publisher_count() >= 1 and probe.count_subscribers("/sc/acceleration") >= 2,
            30,
        )
        assert ok, coupling.log() + bounds.log()
        # the player starts paused; it is resumed once every node reports its inputs matched (no lost block,
        # no missed end-of-bag marker however slow discovery is)
        player = pipe.play(bag, 0.0, handshake=True, timeout=30)
        pipe.final(40)  # the end-of-bag summary (AssertionError with every node's log if none comes)
        assert player.wait(15) == 0, player.log()

        rows = _final(summary)
        assert rows[0]["state"] == "final", rows[0]
        assert all(r["force_samples"] == r["response_samples"] == str(N) for r in rows)
        ref = table1(sc, lv, F, float(times[1] - times[0]))
        assert [r["label"] for r in rows] == [r["label"] for r in ref.rows]
        for r, want in zip(rows, ref.rows):
            for k in ("transient_g", "bound_g", "ratio"):
                assert float(r[k]) == pytest.approx(want[k], rel=1e-9), (r["label"], k)
        # count in = count out on the coupling node's output, each sample exactly once
        assert ros_env.spin_until(lambda: sum(m.layout.dim[0].size for m in acc.messages) >= N, 5)
        ros_env.spin_for(0.2)
        ts, _, _ = acc.stacked()
        assert ts.shape == (N,) and (ts == t).all()

        # a subscriber joining after the end still gets the final summary
        late = ros_env.collector("/gmss/summary", DiagnosticArray, latched_qos(), node=ros_env.node("late_joiner"))
        assert late.wait_for(1, 10)
        assert summary_rows(late.last())[0]["state"] == "final"

        # bad bags: the player fails (exit 2, one ERROR line), the other nodes keep running
        corrupt = tmp_path / "corrupt"
        corrupt.mkdir()
        (corrupt / "corrupt.mcap").write_bytes(b"\x89MCAP0\r\n" + os.urandom(300))
        for name, path in (("player_missing", tmp_path / "nope"), ("player_corrupt", corrupt)):
            bad = pipe.start(name, ["-p", f"bag:={path}"])
            rc = bad.wait(30)
            assert rc == 2, (name, rc, bad.log())
            assert "ERROR" in bad.log() and "Traceback" not in bad.log()
        assert coupling.running and bounds.running
    finally:  # coupling gets SIGINT, bounds SIGTERM: both are clean stops
        codes = pipe.stop(signals={"bounds": signal.SIGTERM})
    for p, sig in ((coupling, "SIGINT"), (bounds, "SIGTERM")):
        assert codes[p.name] == 0, p.log()
        assert "Traceback" not in p.log(), p.log()
        assert f"{sig} received" in p.log()


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_gmss_demo_records_mcap_run_directory(ros_env, tmp_path):
    """``gmss demo`` end to end on a short bag: exit 0, Table 1 printed, rosbag2/MCAP recording, run.json."""
    import json

    from rosbags.rosbag2 import Reader

    from gmss_ros.io.blocks import rosbags_typestore

    ms = load_model_set(PARAMS)
    times, force, _ = ms.event
    lv = ms.launch_vehicle
    F = force[:N] @ lv.phi_force
    bag = write_force_bag(tmp_path / "short", times[:N], F, modal_channels=list(lv.mode_labels), block_size=100)
    gmss = os.path.join(os.path.dirname(sys.executable), "gmss")
    cmd = [gmss] if os.path.exists(gmss) else [sys.executable, "-m", "gmss_ros.cli"]
    out = tmp_path / "run"
    r = subprocess.run([*cmd, "demo", "--bag", str(bag), "--out", str(out), "--domain-id", str(ros_env.domain_id)],
                       env=ros_env.subprocess_env(), capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Comparison of the transient and generalized shock spectra" in r.stdout
    info = json.loads((out / "run.json").read_text())
    assert info["state"] == "final" and info["exit_codes"] == {"coupling": 0, "bounds": 0, "player": 0}
    assert info["bag"] == str(bag) and info["domain_id"] == ros_env.domain_id
    assert any((out / "log").iterdir())  # ROS_LOG_DIR of the nodes inside the run directory
    ts = rosbags_typestore()
    with Reader(out / "record") as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts["/sc/acceleration"] == counts["/sc/interface_force"] == N // 100
        assert counts["/gmss/summary"] >= 1 and counts["/diagnostics"] >= 1 and counts["/player/status"] >= 1
        last = None
        for conn, _, raw in reader.messages([c for c in reader.connections if c.topic == "/gmss/summary"]):
            last = ts.deserialize_cdr(raw, conn.msgtype)
    vals = {kv.key: kv.value for kv in last.status[0].values}
    ref = table1(ms.spacecraft, lv, F, float(times[1] - times[0])).rows[0]
    assert vals["state"] == "final" and float(vals["bound_g"]) == pytest.approx(ref["bound_g"], rel=1e-9)
    assert list((out / "record").glob("*.mcap")) and (out / "record" / "metadata.yaml").is_file()
    from gmss_ros.io.mcap_crc import verify_mcap

    assert all(verify_mcap(m).verified for m in (out / "record").glob("*.mcap"))  # the recording has CRCs too
