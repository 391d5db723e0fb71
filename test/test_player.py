"""Force-bag player: in-process (own Context/domain, executor) and as a subprocess."""
import json
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import Trigger

from gmss_ros.io.bag import BagError, write_force_bag
from gmss_ros.nodes._common import RCLError, AckWindow, latched_qos, publish_with_backpressure
from gmss_ros.nodes.player import Player, main
from ros_helpers import REPO

MODAL = "/lv/modal_force"
FORCE = "/lv/force"
STATUS = "/player/status"


def _bag(tmp_path, name="ev", n=600, fs=200.0, block=20, physical=True, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    q = rng.normal(scale=1e5, size=(n, 3))
    f = rng.normal(scale=1e4, size=(n, 4)) if physical else None
    path = write_force_bag(tmp_path / name, t, q, physical_force=f, block_size=block, metadata={"source": "test"})
    return path, t, q, f


def _player(env, bag, **params):
    overrides = [Parameter("bag", value=str(bag))] + [Parameter(k, value=v) for k, v in params.items()]
    return env.add(Player(context=env.context, parameter_overrides=overrides))


def _late_status(env, timeout=5.0):
    """A new (late) transient_local subscription: must get the latched last status."""
    col = env.collector(STATUS, String, latched_qos())
    assert col.wait_for(1, timeout), "no latched status"
    return col.json()[-1]


def test_rate0_delivers_every_sample_once_and_latches_end_marker(ros_env, tmp_path):
    bag, t, q, f = _bag(tmp_path, n=4000, block=25)
    cm, cf = ros_env.collector(MODAL), ros_env.collector(FORCE)
    player = _player(ros_env, bag, rate=0.0, wait_for_subscribers=[f"{MODAL}:1", FORCE])
    start = time.monotonic()
    assert ros_env.spin_until(lambda: player.finished.is_set(), 20)
    assert ros_env.spin_until(lambda: len(cm) == len(cf) == 160, 10), (len(cm), len(cf))
    elapsed = time.monotonic() - start
    print(f"in-process rate 0: {4000 / elapsed:.0f} samples/s (incl. subscriber decode)")
    ros_env.spin_for(0.1)
    assert len(cm) == len(cf) == 160  # nothing extra
    times, values, chans = cm.stacked()
    np.testing.assert_array_equal(times, t)  # each sample exactly once, in order
    np.testing.assert_array_equal(values, q)
    assert chans == ["mode_1", "mode_2", "mode_3"]
    ft, fv, fch = cf.stacked()
    np.testing.assert_array_equal(ft, t)
    np.testing.assert_array_equal(fv, f)
    assert player.exit_code == 0

    done = _late_status(ros_env)
    assert done["state"] == "done" and done["event"] == "done"
    assert done["samples_published"] == done["total_samples"] == 4000
    assert done["blocks_published"] == done["total_blocks"] == 160
    assert done["fraction"] == 1.0 and done["loop_count"] == 0
    assert done["bag_time"] == pytest.approx(t[-1])
    info = ros_env.collector("/lv/event_info", String, latched_qos())
    assert info.wait_for(1, 5)
    assert json.loads(info.last().data)["topics"][MODAL]["channels"] == chans


def test_rate10_follows_schedule_without_drift(ros_env, tmp_path, monkeypatch):
    # 4 s of bag at rate 10 -> 0.4 s: 40 blocks every 10 ms
    from gmss_ros.nodes import runtime

    monkeypatch.setattr(runtime, "_TRACE", [])  # the trace hook (GMSS_TRACE) records each publication
    bag, t, q, _ = _bag(tmp_path, n=400, fs=100.0, block=10, physical=False)
    cm = ros_env.collector(MODAL)
    clock = ros_env.collector("/clock", Clock)
    player = _player(ros_env, bag, rate=10.0, wait_for_subscribers=[MODAL, "/clock"], publish_clock=True)
    assert ros_env.spin_until(lambda: player.finished.is_set() and len(cm) == 40, 10)
    np.testing.assert_array_equal(cm.stacked()[1], q)

    # (block index, due, published): trace point "pub <k> due <due>" recorded just after the publication
    log = [(int(w.split()[1]), float(w.split()[3]), t_) for t_, _, _, w in runtime._TRACE if w.startswith("pub ")]
    assert [k for k, _, _ in log] == list(range(40))
    due = np.array([d for _, d, _ in log])
    pub = np.array([p for _, _, p in log])
    t_first = t[::10]
    # the schedule itself: block k due at t_start + (t_k - t_0)/rate exactly (no accumulated drift)
    np.testing.assert_allclose(due - due[0], (t_first - t_first[0]) / 10.0, rtol=0, atol=1e-9)
    assert np.all(pub >= due)  # never early
    lateness = pub - due
    assert np.median(lateness) < 0.005 and lateness.max() < 0.1, lateness
    arr = np.array(cm.arrivals)
    # received spacing follows the bag: total span within 50 ms of 0.39 s
    assert abs((arr[-1] - arr[0]) - 0.39) < 0.05
    assert clock.wait_for(40, 2) and len(clock) == 40
    assert clock.messages[-1].clock.sec == 3 and clock.messages[-1].clock.nanosec == 900_000_000


def test_pause_resume_step_services(ros_env, tmp_path):
    bag, t, q, _ = _bag(tmp_path, n=200, fs=100.0, block=10, physical=False)  # 20 blocks of 0.1 s
    cm = ros_env.collector(MODAL)
    statuses = ros_env.collector(STATUS, String, latched_qos(depth=1))
    player = _player(ros_env, bag, rate=2.0, start_paused=True, wait_for_subscribers=[MODAL])
    ros_env.spin_for(0.3)
    assert len(cm) == 0 and statuses.json()[-1]["state"] == "paused"

    r = ros_env.call(Trigger, "/player/step")
    assert r.success and r.message.startswith("published block 0"), r.message
    for _ in range(2):
        assert ros_env.call(Trigger, "/player/step").success
    assert ros_env.spin_until(lambda: len(cm) == 3, 2)
    ros_env.spin_for(0.2)
    assert len(cm) == 3  # still paused: exactly the stepped blocks
    np.testing.assert_array_equal(cm.stacked()[0], t[:30])
    assert ros_env.spin_until(lambda: statuses.json()[-1]["event"] == "step", 2)
    assert statuses.json()[-1]["blocks_published"] == 3
    assert ros_env.call(Trigger, "/player/pause").message == "already paused"

    r = ros_env.call(Trigger, "/player/resume")
    assert r.success and "resumed at bag time 0.2" in r.message
    resumed = time.monotonic()
    assert not ros_env.call(Trigger, "/player/step").success  # only while paused
    # at rate 2 the next block (t=0.3 s, 0.1 s after the pause position) is due 50 ms after resume
    assert ros_env.spin_until(lambda: len(cm) >= 4, 2)
    assert cm.arrivals[3] - resumed > 0.03
    assert ros_env.spin_until(lambda: len(cm) >= 6, 3)
    assert ros_env.call(Trigger, "/player/pause").success
    n_paused = len(cm)
    ros_env.spin_for(0.3)
    assert len(cm) <= n_paused + 1  # at most the block already in flight
    n_paused = len(cm)
    assert ros_env.call(Trigger, "/player/step").success
    assert ros_env.spin_until(lambda: len(cm) == n_paused + 1, 2)
    assert player.set_parameters([Parameter("rate", value=0.0)])[0].successful
    assert not player.set_parameters([Parameter("loop", value=True)])[0].successful  # read-only
    assert ros_env.call(Trigger, "/player/resume").success
    assert ros_env.spin_until(lambda: player.finished.is_set() and len(cm) == 20, 5)
    times, values, _ = cm.stacked()
    np.testing.assert_array_equal(times, t)  # every sample exactly once across pause/step/resume
    np.testing.assert_array_equal(values, q)
    assert _late_status(ros_env)["state"] == "done"
    assert not ros_env.call(Trigger, "/player/pause").success


def test_loop_marks_each_wrap(ros_env, tmp_path):
    bag, t, q, _ = _bag(tmp_path, n=50, fs=100.0, block=10, physical=False)  # 5 blocks, 0.5 s
    cm = ros_env.collector(MODAL)
    statuses = ros_env.collector(STATUS, String, latched_qos())
    player = _player(ros_env, bag, rate=25.0, loop=True, wait_for_subscribers=[MODAL, STATUS])
    assert ros_env.spin_until(lambda: len(cm) >= 16, 5)
    assert not player.finished.is_set()
    player.stop()
    ros_env.spin_for(0.1)
    times, values, _ = cm.stacked()
    passes = len(times) // 50
    assert passes >= 3
    np.testing.assert_array_equal(times[: passes * 50], np.tile(t, passes))
    np.testing.assert_array_equal(values[: passes * 50], np.tile(q, (passes, 1)))
    loops = [s["loop_count"] for s in statuses.json() if s["event"] == "loop"]
    assert loops[:2] == [1, 2]
    assert all(s["state"] != "done" for s in statuses.json())


def test_start_offset_duration_and_reblocking(ros_env, tmp_path):
    bag, t, q, _ = _bag(tmp_path, n=300, fs=100.0, block=20, physical=False)
    cm = ros_env.collector(MODAL)
    player = _player(ros_env, bag, rate=0.0, start_offset=0.5, duration=1.0, block_size=7, wait_for_subscribers=[MODAL])
    assert ros_env.spin_until(lambda: player.finished.is_set() and len(cm) == 15, 5)
    times, values, _ = cm.stacked()
    np.testing.assert_array_equal(times, t[50:150])
    np.testing.assert_array_equal(values, q[50:150])
    assert max(len(b[0]) for b in cm.blocks()) == 7


def test_bad_bags_raise_before_publishing(ros_env, tmp_path):
    good, *_ = _bag(tmp_path, n=40)
    corrupt = tmp_path / "corrupt.mcap"
    data = next(good.glob("*.mcap")).read_bytes()
    corrupt.write_bytes(data[: len(data) // 2])
    from rosbags.rosbag2 import StoragePlugin, Writer

    from gmss_ros.io.blocks import rosbags_typestore

    ts = rosbags_typestore()
    other = tmp_path / "other"
    with Writer(other, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        w.write(c, 0, ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="x"), "std_msgs/msg/String"))
    cases = [
        (tmp_path / "missing", FileNotFoundError, "does not exist"),
        (corrupt, BagError, "corrupt or truncated"),
        (other, BagError, "no /lv/modal_force topic"),
    ]
    for path, exc, match in cases:
        with pytest.raises(exc, match=match):
            Player(context=ros_env.context, parameter_overrides=[Parameter("bag", value=str(path))])
    with pytest.raises(ValueError, match="contains no sample"):
        Player(context=ros_env.context, parameter_overrides=[Parameter("bag", value=str(good)), Parameter("start_offset", value=99.0)])
    ros_env.spin_for(0.3)
    probe = ros_env.probe
    assert probe.count_publishers(MODAL) == 0 and probe.count_publishers(STATUS) == 0
    assert "player" not in probe.get_node_names()


def test_wait_for_subscribers_counts(ros_env, tmp_path):
    bag, t, _, _ = _bag(tmp_path, n=40, block=10, physical=False)
    first = ros_env.collector(MODAL)
    player = _player(ros_env, bag, rate=0.0, wait_for_subscribers=[f"{MODAL}:2"])
    ros_env.spin_for(0.4)
    assert len(first) == 0 and not player.finished.is_set()  # one subscription is not enough
    second = ros_env.collector(MODAL, node=ros_env.node("second"))
    assert ros_env.spin_until(lambda: player.finished.is_set() and len(first) == len(second) == 4, 5)
    np.testing.assert_array_equal(second.stacked()[0], t)
    for bad in (f"{MODAL}:0", f"{MODAL}:x", ":2"):
        with pytest.raises(ValueError, match="bad entry"):
            Player(context=ros_env.context, parameter_overrides=[
                Parameter("bag", value=str(bag)), Parameter("wait_for_subscribers", value=[bad])])


def test_main_exit_code_2_with_one_error_line(tmp_path, capfd):
    assert main(["player", "--ros-args", "-p", f"bag:={tmp_path / 'nope'}"]) == 2
    err = capfd.readouterr().err
    lines = [ln for ln in err.splitlines() if "ERROR" in ln]
    assert len(lines) == 1 and "does not exist" in lines[0] and "Traceback" not in err
    bag, *_ = _bag(tmp_path, n=20)
    assert main(["player", "--ros-args", "-p", f"bag:={bag}", "-p", "rate:=-1.0"]) == 2
    err = capfd.readouterr().err
    assert "rate" in err and "Traceback" not in err


def test_a_flipped_bit_stops_the_player_with_one_line(tmp_path, capfd):
    """The issue: a flipped bit in a block changed one value to -7.7e307 and was played with rc 0."""
    bag, t, modal, _ = _bag(tmp_path, n=600, block=20)
    mcap = next(bag.glob("*.mcap"))
    raw = bytearray(mcap.read_bytes())
    k = raw.find(np.asarray(modal[300], dtype="<f8").tobytes())  # the bytes of sample 300 inside its chunk
    assert k > 0
    raw[k + 6] ^= 0x40
    mcap.write_bytes(bytes(raw))
    assert main(["player", "--ros-args", "-p", f"bag:={bag}", "-p", "rate:=0.0"]) == 2
    err = capfd.readouterr().err
    lines = [ln for ln in err.splitlines() if "ERROR" in ln]
    assert len(lines) == 1 and "fails its CRC" in lines[0] and "log time" in lines[0] and "Traceback" not in err


def test_bag_without_crcs_is_played_with_a_notice(ros_env, tmp_path, monkeypatch):
    import gmss_ros.io.bag as bagmod

    monkeypatch.setattr(bagmod, "add_bag_crcs", lambda d: None)  # written like another tool does
    bag, t, _, _ = _bag(tmp_path, n=40, block=10, physical=False)
    monkeypatch.undo()
    player = _player(ros_env, bag, rate=0.0, start_paused=True)
    assert "cannot be verified" in player.bag.integrity_notice
    player.stop()  # join the playback thread inside the test: its "waiting for subscribers" line stays captured


def test_params_file_matches_declared_parameters(ros_env, tmp_path):
    params = yaml.safe_load((REPO / "config" / "player.yaml").read_text())["/**"]["ros__parameters"]
    bag, *_ = _bag(tmp_path, n=20)
    player = _player(ros_env, bag, start_paused=True)
    for name, value in params.items():
        assert player.has_parameter(name), name
        if name != "start_paused" and value != []:
            assert player.get_parameter(name).value == value, name  # the file documents the defaults
    builtin = {"use_sim_time", "start_type_description_service"}
    assert set(params) | {"bag"} == set(player.get_parameters_by_prefix("")) - builtin  # every parameter documented
    desc = player.describe_parameter("rate")
    assert desc.floating_point_range[0].from_value == 0.0 and not desc.read_only and desc.description
    assert player.describe_parameter("bag").read_only
    player.stop()  # as above: no playback-thread log after the test body


def test_inprocess_slow_subscriber_loses_nothing(ros_env, tmp_path):
    bag, t, q, _ = _bag(tmp_path, n=6000, block=2, physical=False)  # 3000 tiny blocks
    cm = ros_env.collector(MODAL)
    cm.stall_next(0.5)  # the executor (and so the subscriber) is blocked while the player runs at rate 0
    player = _player(ros_env, bag, rate=0.0, wait_for_subscribers=[MODAL])
    assert ros_env.spin_until(lambda: player.finished.is_set() and len(cm) == 3000, 15), len(cm)
    np.testing.assert_array_equal(cm.stacked()[0], t)


class _FakePublisher:
    def __init__(self, fail=0):
        self.acked = False
        self.fail = fail
        self.published = []

    def wait_for_all_acked(self, timeout):
        assert timeout.nanoseconds == 0  # only non-blocking probes: never hold the GIL
        return self.acked

    def publish(self, msg):
        if self.fail:
            self.fail -= 1
            raise RCLError("cannot publish data")
        self.published.append(msg)


def test_ack_window_holds_until_acknowledged():
    import threading

    pub = _FakePublisher()
    win = AckWindow([pub, None], max_blocks=3, max_bytes=10**9)
    for _ in range(3):
        assert win.admit()
        win.sent(8)
    timer = threading.Timer(0.2, lambda: setattr(pub, "acked", True))
    stalls = []
    start = time.monotonic()
    timer.start()
    assert win.admit(on_stall=stalls.append, stall_after=0.05)
    assert time.monotonic() - start >= 0.2 and win.blocks == 0 and win.waits == 1
    assert len(stalls) == 1 and stalls[0] >= 0.05
    pub.acked = False
    win.blocks = 3
    stop = threading.Event()
    threading.Timer(0.1, stop.set).start()
    assert not win.admit(stop)  # stop while held
    win2 = AckWindow([pub], max_blocks=10, max_bytes=16)
    win2.sent(16)
    stop.clear()
    threading.Timer(0.05, stop.set).start()
    assert not win2.admit(stop)  # the byte limit holds too


def test_publish_retries_the_same_message_after_a_full_writer():
    pub = _FakePublisher(fail=2)
    attempts = []
    assert publish_with_backpressure(pub, "m", retry_wait=0.001, on_retry=attempts.append)
    assert pub.published == ["m"] and attempts == [1, 2]


# --------------------------------------------------------------------------- cross-process


def _spawn(env, *params, extra=()):
    cmd = [sys.executable, "-m", "gmss_ros.nodes.player", "--ros-args", *extra]
    for p in params:
        cmd += ["-p", p]
    return subprocess.Popen(cmd, env=env.subprocess_env(), cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_subprocess_player_delivers_all_samples_and_exits_0(ros_env, tmp_path):
    bag, t, q, f = _bag(tmp_path, n=20000, fs=1000.0, block=100)
    cm, cf = ros_env.collector(MODAL), ros_env.collector(FORCE)
    proc = _spawn(
        ros_env,
        f"bag:={bag}",
        "rate:=0.0",
        f"wait_for_subscribers:=[{MODAL},{FORCE}]",
        extra=("--params-file", str(REPO / "config" / "player.yaml")),
    )
    try:
        assert ros_env.wait_for_match(cm.subscription, timeout=15), "player never matched"
        start = time.monotonic()
        assert ros_env.spin_until(lambda: len(cm) == len(cf) == 200, 20), (len(cm), len(cf))
        elapsed = time.monotonic() - start
        print(f"cross-process rate 0: {20000 / elapsed:.0f} samples/s (incl. subscriber decode)")
        assert ros_env.spin_until(lambda: proc.poll() is not None, 15)
    finally:
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=5)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert re.search(r"done: 200 blocks, 20000 samples published", out + err)
    times, values, _ = cm.stacked()
    np.testing.assert_array_equal(times, t)
    np.testing.assert_array_equal(values, q)
    np.testing.assert_array_equal(cf.stacked()[1], f)


def test_subprocess_player_waits_for_a_stalled_subscriber(ros_env, tmp_path):
    # 5600 blocks: the 5000-sample DDS reader cache fills while the subscriber stalls for 1.5 s
    bag, t, q, _ = _bag(tmp_path, n=560000, fs=1000.0, block=100, physical=False)
    cm = ros_env.collector(MODAL)
    cm.stall_next(1.5)
    proc = _spawn(ros_env, f"bag:={bag}", "rate:=0.0", f"wait_for_subscribers:=[{MODAL}]")
    try:
        assert ros_env.spin_until(lambda: len(cm) == 5600, 25), len(cm)
        assert ros_env.spin_until(lambda: proc.poll() is not None, 15)
    finally:
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=5)
    assert proc.returncode == 0, err
    print(next((ln for ln in (out + err).splitlines() if "done:" in ln), ""))
    times, values, _ = cm.stacked()
    np.testing.assert_array_equal(times, t)  # nothing lost, nothing repeated
    np.testing.assert_array_equal(values, q)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_subprocess_signal_exits_0_without_traceback(ros_env, tmp_path, sig):
    bag, *_ = _bag(tmp_path, n=6000, fs=200.0, block=20)  # 30 s of real time
    statuses = ros_env.collector(STATUS, String, latched_qos())
    proc = _spawn(ros_env, f"bag:={bag}", "rate:=1.0", "wait_for_subscribers:=['none']")  # plays into the void
    try:
        assert ros_env.spin_until(
            lambda: any(s["event"] in ("start", "progress") for s in statuses.json()), 15
        ), "playback did not start"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert f"{signal.Signals(sig).name} received, shutting down" in out + err


def test_subprocess_player_waits_for_a_block_subscriber_by_default(ros_env, tmp_path):
    """No wait_for_subscribers given: nothing is published until /lv/modal_force has a subscriber; with
    none within wait_timeout the player says so in one line and exits 3, having published no block."""
    bag, t, q, _ = _bag(tmp_path, n=200, fs=1000.0, block=50, physical=False)
    statuses = ros_env.collector(STATUS, String, latched_qos())
    proc = _spawn(ros_env, f"bag:={bag}", "rate:=0.0", "wait_timeout:=2.0")
    try:
        assert ros_env.spin_until(lambda: proc.poll() is not None, 20), "player did not give up"
    finally:
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=5)
    assert proc.returncode == 3, (out, err)
    lines = [ln for ln in (out + err).splitlines() if "ERROR" in ln]
    assert len(lines) == 1 and "no subscriber on ['/lv/modal_force:1'] after 2 s" in lines[0], lines
    assert "Traceback" not in err
    assert "waiting for subscribers" in out + err
    assert all(s["event"] == "waiting" for s in statuses.json()), statuses.json()  # never started

    # with a subscriber that appears late, every sample arrives
    proc = _spawn(ros_env, f"bag:={bag}", "rate:=0.0")
    try:
        ros_env.spin_for(1.5)
        cm = ros_env.collector(MODAL)
        assert ros_env.spin_until(lambda: proc.poll() is not None, 20)
        assert ros_env.spin_until(lambda: len(cm) == 4, 5), len(cm)
    finally:
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=5)
    assert proc.returncode == 0, err
    times, values, _ = cm.stacked()
    np.testing.assert_array_equal(times, t)
    np.testing.assert_array_equal(values, q)


def test_event_info_announces_the_playback_window(ros_env, tmp_path):
    """/lv/event_info carries the window: first sample, samples per pass, partial, a fresh event id."""
    import json

    bag, t, *_ = _bag(tmp_path, n=100, fs=100.0, block=10, physical=False)
    infos = []
    for overrides in ({}, {"start_offset": 0.2, "duration": 0.5}):
        player = _player(ros_env, bag, start_paused=True, **overrides)
        info = ros_env.collector("/lv/event_info", String, latched_qos())
        assert ros_env.spin_until(lambda: len(info) >= 1, 5)
        infos.append(json.loads(info.last().data))
        ros_env.remove(player)
    whole, part = infos
    assert whole["first_sample_time_s"] == t[0] and whole["play_samples"] == 100 and whole["partial"] == ""
    assert part["first_sample_time_s"] == pytest.approx(t[0] + 0.2, abs=1e-12) and part["play_samples"] == 50
    assert "start_offset=0.2 s" in part["partial"]
    assert whole["event_id"] != part["event_id"] and len(whole["event_id"]) == 32
    assert whole["sample_rate_hz"] == 100.0
