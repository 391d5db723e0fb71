"""``gmss live`` with a real Foxglove WebSocket client (``websockets``, subprotocol ``foxglove.sdk.v1``).

The client connects before the event, subscribes to every channel the moment it is advertised (as the Foxglove
app does for the topics of its layout), reads continuously in its own thread and decodes every message with
``mcap_ros2`` (the schemas the server advertised, not the server's code).  Truth is the recording ``gmss demo``
makes of the same run (its own subscriptions, :mod:`gmss_ros.demo`): every sample of every block topic, each
``/gmss/*`` message and each ``/diagnostics`` array the pipeline published.

The live view once lost data: at rate 1 the first block of 4-5 of the 5 per-sample channels and the
first ``/gmss/*`` message were lost (a channel was advertised and its first block logged in the same call,
before any client could subscribe); at rate 0 the server's 1,024-message backlog per client dropped 80 % of the
samples and every summary; the player did not wait for the bridge's subscriptions.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ros_helpers import REPO

_GMSS = Path(sys.executable).parent / "gmss"
GMSS = [str(_GMSS)] if _GMSS.exists() else [sys.executable, "-m", "gmss_ros.cli"]
BLOCK_TOPICS = ("/lv/modal_force", "/lv/force", "/sc/acceleration", "/sc/interface_force", "/sc/member_load")
SUMMARY_TOPICS = ("/gmss/bounds", "/gmss/envelope", "/gmss/summary", "/diagnostics")

pytestmark = pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")


class LiveClient:
    """A Foxglove WebSocket client in a thread: subscribes to each channel when it is advertised, keeps every
    message (subscription id, log time, payload) and every status the server sends."""

    def __init__(self, port: int, subprotocol: str = "foxglove.sdk.v1") -> None:
        from websockets.sync.client import connect

        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(connect(f"ws://127.0.0.1:{port}", subprotocols=[subprotocol],
                                                    open_timeout=10, max_size=None))
        self.channels: dict[str, dict] = {}  # topic -> advertised channel
        self.by_id: dict[int, dict] = {}
        self.subs: dict[int, str] = {}  # subscription id -> topic
        self.raw: list[tuple[int, int, bytes]] = []
        self.status: list[dict] = []
        self.ops: list[str] = []
        self._stop = threading.Event()
        self.paused = threading.Event()  # set: the client does not read (a viewer behind)
        self._lock = threading.Lock()
        self.thread = threading.Thread(target=self._run, name="live-client", daemon=True)
        self.thread.start()

    def _subscribe(self, cid: int) -> None:
        sid = len(self.subs) + 1
        self.subs[sid] = self.by_id[cid]["topic"]
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sid, "channelId": cid}]}))

    def _run(self) -> None:
        while not self._stop.is_set():
            if self.paused.is_set():
                time.sleep(0.05)
                continue
            try:
                m = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - closed
                return
            if isinstance(m, str):
                j = json.loads(m)
                self.ops.append(j.get("op"))
                if j.get("op") == "advertise":
                    for ch in j["channels"]:
                        self.channels[ch["topic"]] = ch
                        self.by_id[ch["id"]] = ch
                        self._subscribe(ch["id"])
                elif j.get("op") == "status":  # (no retry: a refused subscription stays refused, as in the app)
                    with self._lock:
                        self.status.append(j)
                continue
            if m[0] == 0x01:  # MessageData: opcode, subscription id (u32), log time (u64), payload
                sid, log = struct.unpack_from("<IQ", m, 1)
                with self._lock:
                    self.raw.append((sid, log, bytes(m[13:])))

    def count(self, topic: str) -> int:
        with self._lock:
            return sum(1 for sid, _, _ in self.raw if self.subs.get(sid) == topic)

    def messages(self, topic: str) -> list[tuple[int, Any]]:
        """``(log time, decoded message)`` of ``topic`` in arrival order (decoded with the advertised schema)."""
        from mcap_ros2._dynamic import generate_dynamic

        ch = self.channels[topic]
        decode = generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]]
        with self._lock:
            raw = [(log, data) for sid, log, data in self.raw if self.subs.get(sid) == topic]
        return [(log, decode(data)) for log, data in raw]

    def close(self) -> None:
        self._stop.set()
        self.thread.join(5.0)
        with contextlib.suppress(Exception):
            self._stack.close()


def _start_live(env: dict, *args: str) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([*GMSS, "live", "--port", "0", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    line = proc.stdout.readline()
    assert "[live] serving ws://127.0.0.1:" in line, line + (proc.stdout.read() if proc.poll() is not None else "")
    return proc, int(line.split("ws://127.0.0.1:")[1].split()[0])


def _stop_live(proc: subprocess.Popen) -> str:
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    return out


def _recording(run: Path) -> tuple[dict[str, list[bytes]], dict[str, list[int]]]:
    """The demo's recording: topic -> raw CDR messages in recorded order, and their receive times (ns)."""
    from rosbags.rosbag2 import Reader

    out: dict[str, list[bytes]] = {}
    when: dict[str, list[int]] = {}
    with Reader(run / "record") as reader:
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append(bytes(raw))
            when.setdefault(conn.topic, []).append(int(stamp))
    return out, when


def _stamp(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


@pytest.mark.parametrize("rate", [pytest.param(1.0, id="rate1"), pytest.param(0.0, id="rate0")])
def test_a_viewer_connected_before_the_event_receives_every_sample_and_every_summary(ros_env, tmp_path, rate):
    from gmss_ros.io.blocks import decode_block_cdr
    from gmss_ros.io.export import field_name

    env = ros_env.subprocess_env()
    env["PYTHONWARNINGS"] = "ignore::DeprecationWarning"
    live, port = _start_live(env, "--domain-id", str(ros_env.domain_id))
    client = None
    try:
        client = LiveClient(port)
        time.sleep(0.5)  # connected and idle: no channel yet
        run = tmp_path / "run"
        demo = subprocess.run([*GMSS, "demo", "--domain-id", str(ros_env.domain_id), "--rate", str(rate),
                               "--out", str(run)], env=env, capture_output=True, text=True, timeout=600, cwd=REPO)
        assert demo.returncode == 0, demo.stdout[-3000:] + demo.stderr[-3000:]
        rec, received = _recording(run)
        blocks = {t: [decode_block_cdr(r) for r in rec[t]] for t in BLOCK_TOPICS if rec.get(t)}
        assert set(blocks) == set(BLOCK_TOPICS), sorted(rec)
        want = {t: sum(b[0].size for b in bl) for t, bl in blocks.items()}
        assert all(n == 20001 for n in want.values()), want  # the demo recorded the whole event on each
        want_msgs = {t: len(rec.get(t, [])) for t in SUMMARY_TOPICS}
        summaries_with_rows = want_msgs["/gmss/summary"]

        def complete() -> bool:
            return (all(client.count(t) >= n for t, n in want.items())
                    and all(client.count(t) >= n for t, n in want_msgs.items())
                    and client.count("/gmss/table1") >= summaries_with_rows)

        deadline = time.monotonic() + 120
        while not complete() and time.monotonic() < deadline and client.thread.is_alive():
            time.sleep(0.2)
        got = {t: client.count(t) for t in (*BLOCK_TOPICS, *SUMMARY_TOPICS, "/gmss/table1")}
        print(f"\n[rate {rate:g}] messages received: {got}; published (recorded by the demo): {want} {want_msgs}")
        out = _stop_live(live)
        (tmp_path / "live.out").write_text(out)
        assert complete(), (got, want, want_msgs, out[-3000:], client.status[-5:])
    finally:
        if client is not None:
            client.close()
        if live.poll() is None:
            out = _stop_live(live)
    assert live.returncode == 0 and "Traceback" not in out, out
    # every sample of every block topic exactly once, in order, stamped with its event time, its values bit for bit
    for topic, bl in blocks.items():
        times = np.concatenate([b[0] for b in bl])
        values = np.concatenate([b[1] for b in bl])
        fields = [field_name(c) for c in bl[0][2]]
        msgs = client.messages(topic)
        t_ns = np.rint(times * 1e9).astype(np.int64)
        assert [log for log, _ in msgs] == t_ns.tolist(), topic
        assert all(_stamp(m) == log for log, m in msgs), topic
        assert np.array_equal(np.array([[getattr(m, f) for f in fields] for _, m in msgs]), values), topic
    # every /gmss/* message the pipeline published, and every /diagnostics array (the client has more: the live
    # server's own status, also before and after the demo; two publishers: no order between them); the last
    # summary is the final one
    for topic in ("/gmss/bounds", "/gmss/envelope", "/gmss/summary"):
        assert client.count(topic) == want_msgs[topic], (topic, client.count(topic), want_msgs[topic])
    from rclpy.serialization import deserialize_message
    from diagnostic_msgs.msg import DiagnosticArray

    def key(arr) -> tuple:
        return tuple((st.name, st.message, tuple((kv.key, kv.value) for kv in st.values)) for st in arr.status)

    from collections import Counter

    served = Counter(key(m) for _, m in client.messages("/diagnostics"))
    start = min(received["/lv/modal_force"])  # (from the event's start: before it, the nodes' idle statuses)
    recorded = Counter(key(deserialize_message(r, DiagnosticArray))
                       for r, t in zip(rec["/diagnostics"], received["/diagnostics"]) if t >= start)
    missing = recorded - served
    assert not missing, (f"{sum(missing.values())} /diagnostics arrays missing from the live view: "
                         f"{[[st[:2] for st in k] for k in missing]}")
    last = client.messages("/gmss/summary")[-1][1]
    states = {kv.value for st in last.status for kv in st.values if kv.key == "state"}
    assert states == {"final"}, states
    # no warning (nothing dropped); a subscription foxglove-sdk refused was answered by advertising the channel again
    assert not [s for s in client.status if s.get("level", 0) >= 1 and "Unknown channel ID" not in s["message"]], \
        client.status
    assert "dropped" not in out and "lost" not in out, out


def test_stand_with_live_waits_for_the_viewer_and_counts_the_bridge(ros_env, tmp_path):
    """``gmss stand --live``: the bridge is started, matched with both nodes, counted in the player's
    ``wait_for_subscribers``, and the player waits for a viewer; the viewer gets every sample of the bag (the
    bag itself is the truth for the inputs) and the final summary; the exit code is the summary's."""
    from gmss_ros.io.bag import read_force_bag
    from gmss_ros.io.export import field_name

    bag = REPO / "bags" / "galileo_liftoff"
    env = ros_env.subprocess_env()
    env["PYTHONWARNINGS"] = "ignore::DeprecationWarning"
    stand = subprocess.Popen([*GMSS, "stand", "--params-file", str(REPO / "config" / "galileo.yaml"), "--bag",
                              str(bag), "--rate", "0", "--once", "--live", "0", "--live-wait", "60", "--domain-id",
                              str(ros_env.domain_id)], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True, start_new_session=True)
    lines: list[str] = []
    client = None
    try:
        url = None
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = stand.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "waiting up to 60 s for a viewer on ws://" in line:
                url = line.split(" on ", 1)[1].split()[0]
        assert url, "".join(lines)
        client = LiveClient(int(url.rsplit(":", 1)[1]))
        out, _ = stand.communicate(timeout=300)
        lines.append(out)
        fb = read_force_bag(bag)
        t_ns = np.rint(fb.times * 1e9).astype(np.int64).tolist()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not all(client.count(t) >= len(t_ns) for t in BLOCK_TOPICS):
            time.sleep(0.2)
    finally:
        if client is not None:
            client.close()
        if stand.poll() is None:
            os.killpg(stand.pid, signal.SIGINT)
            stand.wait(60)
    text = "".join(lines)
    (tmp_path / "stand.out").write_text(text)
    assert stand.returncode == 0, text[-4000:]
    assert "[stand] 1 viewer(s) connected" in text and "[live] viewer 127.0.0.1:" in text, text[-4000:]
    assert "[stand] player matched by coupling, bounds and the live view" in text, text[-4000:]
    assert "-p wait_for_subscribers:=['/lv/modal_force:3', '/lv/force:1']" in text, text[-4000:]
    for topic, ref, chans in (("/lv/modal_force", fb.modal_force, fb.channels),
                              ("/lv/force", fb.physical_force, fb.physical_channels)):
        msgs = client.messages(topic)
        assert [log for log, _ in msgs] == t_ns, topic
        assert np.array_equal(np.array([[getattr(m, field_name(c)) for c in chans] for _, m in msgs]), ref), topic
    for topic in ("/sc/acceleration", "/sc/interface_force", "/sc/member_load"):
        assert [log for log, _ in client.messages(topic)] == t_ns, topic
    last = client.messages("/gmss/summary")[-1][1]
    assert {kv.value for st in last.status for kv in st.values if kv.key == "state"} == {"final"}
    assert "WARNING" not in text and "lost" not in text, text[-4000:]


# ------------------------------------------------------------------ a viewer behind, an old client, the bridge alone


def _publish_blocks(ros_env, topic: str, n_blocks: int, labels: list[str]) -> None:
    """``n_blocks`` blocks of 100 samples on ``topic`` (as coupling would), once the live server matched."""
    from std_msgs.msg import Float64MultiArray

    from gmss_ros.io.blocks import encode_block
    from gmss_ros.nodes.topics import block_qos

    pub = ros_env.node("source").create_publisher(Float64MultiArray, topic, block_qos())
    assert ros_env.wait_for_match(pub, 1, 30)
    rng = np.random.default_rng(24)
    for k in range(n_blocks):
        t = 2e-4 * np.arange(100 * k, 100 * (k + 1))
        pub.publish(encode_block(t, rng.standard_normal((100, len(labels))), labels))
    ros_env.spin_for(0.5)


def test_a_viewer_that_falls_behind_is_told_and_the_log_says_so(ros_env):
    """A bounded drop, never silent: with a 256-message backlog and a viewer that stops reading, foxglove-sdk drops
    the oldest messages of its outbox; the viewer gets a warning status and the log a WARNING line naming it
    (before, the drop was silent: 80 % of the samples at rate 0 with the default 1,024)."""
    env = ros_env.subprocess_env()
    live, port = _start_live(env, "--domain-id", str(ros_env.domain_id), "--backlog", "256", "--subscribe-wait", "5")
    client = LiveClient(port)
    try:
        time.sleep(0.5)
        labels = [f"n{k}_d1" for k in range(1, 601)]  # 4.8-kB messages: more than the kernel's socket buffers
        _publish_blocks(ros_env, "/sc/acceleration", 1, labels)  # the channel appears, is subscribed
        deadline = time.monotonic() + 20
        while client.count("/sc/acceleration") < 100 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert client.count("/sc/acceleration") == 100
        client.paused.set()  # the viewer stops reading: its socket, then its outbox fill
        _publish_blocks(ros_env, "/sc/acceleration", 50, labels)
        time.sleep(2.0)
        client.paused.clear()
        deadline = time.monotonic() + 20
        while not any("fell behind" in st.get("message", "") for st in client.status) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        client.close()
        out = _stop_live(live)
    warned = [st for st in client.status if "fell behind" in st.get("message", "")]
    assert warned and warned[0]["level"] == 1, client.status  # WARNING
    assert "gmss live: viewer 127.0.0.1:" in warned[0]["message"] and "--backlog" in warned[0]["message"]
    assert "[live] WARNING: viewer 127.0.0.1:" in out and "fell behind" in out, out
    assert "foxglove-sdk dropped messages of viewer(s)" in out, out
    assert client.count("/sc/acceleration") < 5100  # (samples were dropped indeed)


def test_a_client_offering_only_foxglove_websocket_v1_is_refused_and_the_log_says_why(ros_env):
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    live, port = _start_live(ros_env.subprocess_env(), "--domain-id", str(ros_env.domain_id))
    try:
        with pytest.raises(InvalidStatus, match="HTTP 400"):
            connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.websocket.v1"], open_timeout=10)
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.websocket.v1", "foxglove.sdk.v1"],
                     open_timeout=10) as ws:
            assert ws.subprotocol == "foxglove.sdk.v1"
        time.sleep(0.5)
    finally:
        out = _stop_live(live)
    assert "foxglove-sdk: Dropping client 127.0.0.1:" in out and "does not offer the WebSocket subprotocol " \
        "foxglove.sdk.v1" in out, out
    assert live.returncode == 0 and "Traceback" not in out, out


@pytest.fixture
def sdk_logs():
    """foxglove-sdk's log records forwarded to Python logging as ``gmss live`` sets them up (the SDK takes the
    set-up once per process); ``use(bridge)`` sends them to a test's bridge."""
    import logging

    import foxglove

    from gmss_ros.live import LiveBridge, _sdk_logging

    logger = logging.getLogger("foxglove")
    saved = (list(logger.handlers), logger.level, logger.propagate)
    _sdk_logging(LiveBridge(foxglove.Context()), lambda text: None)
    yield {"use": lambda bridge: logger.handlers.__setitem__(slice(None), [bridge.log_handler()])}
    logger.handlers[:], logger.level, logger.propagate = saved[0], saved[1], saved[2]


def _serve(bridge, ctx, **kw):
    import foxglove

    return foxglove.start_server(port=0, context=ctx, server_listener=bridge.listener(), **kw)


def _cdr_blocks(n_blocks: int, labels: list[str]) -> list[bytes]:
    from gmss_ros.io.blocks import encode_block_cdr

    return [encode_block_cdr(2e-4 * np.arange(100 * k, 100 * (k + 1)), np.full((100, len(labels)), float(k)), labels)
            for k in range(n_blocks)]


def _pump(bridge, until, timeout=20.0) -> bool:
    end = time.monotonic() + timeout
    while not until() and time.monotonic() < end:
        bridge.readvertise()
        bridge.release()
        time.sleep(0.01)
    return until()


def test_a_new_channel_is_held_until_the_connected_viewer_subscribed(sdk_logs):
    """The bridge alone (no ROS): three blocks arrive in one go the moment the channel is created; the viewer,
    connected before, gets all 300 samples (the first block was lost: advertised and logged in the same call)."""
    import foxglove

    from gmss_ros.live import LiveBridge

    ctx = foxglove.Context()
    bridge = LiveBridge(ctx, subscribe_wait=30.0)
    sdk_logs["use"](bridge)
    server = _serve(bridge, ctx)
    bridge.logs_ok = True  # ("Started server" went to the first bridge of the module)
    client = LiveClient(server.port)
    try:
        assert _pump(bridge, lambda: len(bridge.viewers) == 1)
        for raw in _cdr_blocks(3, ["n1_d1"]):
            bridge.block("/sc/acceleration", raw)
        assert bridge.pending  # held
        assert _pump(bridge, lambda: client.count("/sc/acceleration") == 300), client.status
        assert not bridge.pending
        logs = [log for log, _ in client.messages("/sc/acceleration")]
        assert logs == np.rint(2e-4 * np.arange(300) * 1e9).astype(np.int64).tolist()
    finally:
        client.close()
        server.stop()


def test_a_refused_subscription_gets_the_channel_advertised_again_with_its_held_messages(sdk_logs):
    """foxglove-sdk 0.30.3 advertises a channel before it accepts subscriptions to it; a subscription in between
    is refused ("Unknown channel ID") and the app does not retry: the bridge advertises the channel again."""
    import foxglove

    from gmss_ros.live import LiveBridge

    ctx = foxglove.Context()
    bridge = LiveBridge(ctx, subscribe_wait=30.0)
    sdk_logs["use"](bridge)
    server = _serve(bridge, ctx)
    bridge.logs_ok = True
    client = LiveClient(server.port)
    try:
        assert _pump(bridge, lambda: len(bridge.viewers) == 1)
        blocks = _cdr_blocks(2, ["n1_d1"])
        bridge.block("/sc/acceleration", blocks[0])
        old = bridge.channels["/sc/acceleration"][0].id()
        bridge.subscription_refused(str(old))  # as if the SDK had refused the viewer's subscription
        bridge.readvertise()
        assert bridge.channels["/sc/acceleration"][0].id() != old and bridge.readvertised == 1
        bridge.block("/sc/acceleration", blocks[1])
        assert _pump(bridge, lambda: client.count("/sc/acceleration") == 200), (client.status, client.subs)
        assert [log for log, _ in client.messages("/sc/acceleration")] == \
            np.rint(2e-4 * np.arange(200) * 1e9).astype(np.int64).tolist()
    finally:
        client.close()
        server.stop()


def test_samples_missing_in_what_the_bridge_received_are_reported():
    import foxglove

    from gmss_ros.live import LiveBridge

    bridge = LiveBridge(foxglove.Context())
    bridge.logs_ok = True  # nobody connected: nothing held
    blocks = _cdr_blocks(5, ["n1_d1"])
    for raw in (blocks[0], blocks[1], blocks[3], blocks[4], blocks[0]):  # block 2 lost; then a new pass
        bridge.block("/sc/acceleration", raw)
    reports = bridge.take_reports()
    assert reports == [("warn", "100 samples of /sc/acceleration lost between t=0.0398 s and t=0.06 s (received by "
                                "the live view: its subscription queue overflowed (gmss live --queue), or the stream "
                                "itself has the gap: see /diagnostics)")], reports
    assert bridge.lost == {"/sc/acceleration": 100} and bridge.take_reports() == []


def test_a_new_event_starting_later_in_time_is_no_loss():
    import json

    import foxglove

    from gmss_ros.live import LiveBridge

    bridge = LiveBridge(foxglove.Context())
    bridge.logs_ok = True
    blocks = _cdr_blocks(6, ["n1_d1"])
    bridge.event_info(json.dumps({"event_id": "a", "sample_rate_hz": 5000.0}))
    bridge.block("/sc/acceleration", blocks[0])
    bridge.event_info(json.dumps({"event_id": "b", "sample_rate_hz": 5000.0}))  # another bag, starting later
    bridge.block("/sc/acceleration", blocks[5])
    assert bridge.take_reports() == [] and bridge.lost == {}
