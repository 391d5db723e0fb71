"""``gmss export``: one message per sample in event time, read back by field name with independent readers.

The live server (same channels, served while the pipeline runs) is tested in ``test_live.py``.
The exported MCAP is read with ``mcap`` + ``mcap_ros2`` (the decoder Foxglove's and
PlotJuggler's ROS 2 support mirror: the schema text embedded in the file) and with
``rosbags``; values are compared bit for bit with the recorded blocks (an I/O round trip)
and every timestamp with the event time of its sample.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gmss_ros.io.bag import add_bag_crcs, read_force_bag, write_force_bag
from gmss_ros.io.blocks import rosbags_typestore, serialize_block
from gmss_ros.io.export import export_recording, field_name, foxglove_layout, layout_path
from gmss_ros.io.mcap_crc import verify_mcap

REPO = Path(__file__).resolve().parents[1]
PARAMS = REPO / "config" / "galileo.yaml"
_SCRIPT = Path(sys.executable).with_name("gmss")
GMSS = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "gmss_ros.cli"]
N = 1000  # samples in the synthetic recording (0.2 s at 5 kHz)
DT = 2e-4
RECV0 = 1_765_000_000_000_000_000  # a wall-clock receive time (ns), far from the event time base


def _qos():
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(sec=9223372036, nsec=854775807)
    return Qos(history=QosHistory.KEEP_ALL, depth=0, reliability=QosReliability.RELIABLE,
               durability=QosDurability.VOLATILE, deadline=inf, lifespan=inf, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=inf, avoid_ros_namespace_conventions=False)


def _diag(ts, labels, values, level, stamp_ns):
    """A DiagnosticArray like the bounds node's summary (header stamp = receive-ish wall time)."""
    Arr = ts.types["diagnostic_msgs/msg/DiagnosticArray"]
    St = ts.types["diagnostic_msgs/msg/DiagnosticStatus"]
    KV = ts.types["diagnostic_msgs/msg/KeyValue"]
    H = ts.types["std_msgs/msg/Header"]
    T = ts.types["builtin_interfaces/msg/Time"]
    status = []
    for lab, (tr, bd) in zip(labels, values):
        kvs = [KV(key="label", value=lab), KV(key="transient_g", value=repr(tr)), KV(key="bound_g", value=repr(bd)),
               KV(key="ratio", value=repr(bd / tr)), KV(key="state", value="running")]
        status.append(St(level=level, name=f"gmss: {lab}", message="ok", hardware_id="gmss", values=kvs))
    msg = Arr(header=H(stamp=T(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=""), status=status)
    return ts.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray")


@pytest.fixture(scope="module")
def recording(models, tmp_path_factory):
    """A run directory whose recording holds every exported topic, with seeded values and known receive times."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = rosbags_typestore()
    sc, lv = models.spacecraft, models.launch_vehicle
    rng = np.random.default_rng(16)
    t = 0.05 + DT * np.arange(N)  # the event starts at 0.05 s
    src = {
        "/lv/modal_force": (list(lv.mode_labels), rng.standard_normal((N, lv.n_modes)) * 1e6),
        "/lv/force": (list(lv.force_labels), rng.standard_normal((N, len(lv.force_labels))) * 1e6),
        "/sc/acceleration": (list(sc.labels), rng.standard_normal((N, len(sc.labels))) * 10),
        "/sc/member_load": (list(sc.member_labels), rng.standard_normal((N, len(sc.member_labels))) * 1e5),
    }
    labels = ["n1_d1", "n2_d1", "n3_d1"]
    bounds_ch = [f"{lab}.{k}" for lab in labels for k in ("transient", "eq31", "eq32")]
    bound_t = [t[299], t[699], t[-1]]
    bound_v = np.abs(rng.standard_normal((3, len(bounds_ch)))) * 20
    freq = np.geomspace(2.0, 500.0, 40)
    env = np.column_stack([freq, np.abs(rng.standard_normal((40, 3)))])
    run = tmp_path_factory.mktemp("export") / "run"
    run.mkdir()
    w = Writer(run / "record", version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conns = {}
    for topic, mt in [*[(k, "std_msgs/msg/Float64MultiArray") for k in (*src, "/gmss/bounds", "/gmss/envelope")],
                      ("/gmss/summary", "diagnostic_msgs/msg/DiagnosticArray"),
                      ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
                      ("/player/status", "std_msgs/msg/String"), ("/clock", "rosgraph_msgs/msg/Clock")]:
        conns[topic] = w.add_connection(topic, mt, typestore=ts, offered_qos_profiles=[_qos()])
    recv = {}  # topic -> receive times (ns) of its messages
    # blocks of 100; inputs received 1 ms after each block's wall time, responses 5 ms after
    for b in range(N // 100):
        sl = slice(100 * b, 100 * b + 100)
        for topic, (ch, v) in src.items():
            r = RECV0 + b * 10_000_000 + (5_000_000 if topic.startswith("/sc") else 1_000_000)
            w.write(conns[topic], r, serialize_block(t[sl], v[sl], ch, typestore=ts))
            recv.setdefault(topic, []).append(r)
    for k, (tb, vb) in enumerate(zip(bound_t, bound_v)):
        w.write(conns["/gmss/bounds"], RECV0 + 10**9 + k, serialize_block([tb], vb[None, :], bounds_ch, typestore=ts))
    # the envelope/summary after block 4's responses were received (and before block 5's)
    r_mid = RECV0 + 4 * 10_000_000 + 7_000_000
    Arr = ts.types["std_msgs/msg/Float64MultiArray"]
    L = ts.types["std_msgs/msg/MultiArrayLayout"]
    D = ts.types["std_msgs/msg/MultiArrayDimension"]
    em = Arr(layout=L(dim=[D(label="frequency", size=40, stride=40 * 4),
                           D(label="frequency_hz," + ",".join(labels), size=4, stride=4)], data_offset=0),
             data=env.ravel())
    w.write(conns["/gmss/envelope"], r_mid, ts.serialize_cdr(em, "std_msgs/msg/Float64MultiArray"))
    summ = [(1.0 + k, 2.0 + k) for k in range(3)]
    w.write(conns["/gmss/summary"], r_mid, _diag(ts, labels, summ, 1, r_mid))
    w.write(conns["/diagnostics"], RECV0 - 5, _diag(ts, labels, summ, 0, RECV0 - 5))  # before any sample
    Str = ts.types["std_msgs/msg/String"]
    w.write(conns["/player/status"], RECV0 + 10**10, ts.serialize_cdr(Str(data='{"state": "done"}'),
                                                                     "std_msgs/msg/String"))
    w.close()
    add_bag_crcs(run / "record")
    (run / "run.json").write_text(json.dumps({"record": "record", "state": "final"}))
    return {"run": run, "t": t, "src": src, "labels": labels, "bounds_ch": bounds_ch, "bound_t": bound_t,
            "bound_v": bound_v, "env": env, "r_mid": r_mid, "summ": summ}


def _read_mcap(path: Path) -> dict:
    """topic -> list of (log_time, publish_time, decoded ROS message) with mcap_ros2's decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        for sch in summary.schemas.values():
            assert sch.encoding == "ros2msg"
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((message.log_time, message.publish_time, decoded))
    return out


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_export_round_trip_by_field_name(recording, tmp_path):
    out = tmp_path / "plot.mcap"
    res = export_recording(recording["run"], out)
    assert verify_mcap(out).verified  # chunk, data-section and summary CRCs
    assert any("/clock" in s for s in res.skipped)
    got = _read_mcap(out)
    t = recording["t"]
    t_ns = np.rint(t * 1e9).astype(np.int64)
    # every block topic: one message per sample, each channel by its field name, bit for bit, in event time
    for topic, (ch, v) in recording["src"].items():
        msgs = got[topic]
        assert len(msgs) == N, topic
        for k in (0, 1, 99, 100, 517, N - 1):
            log, pub, m = msgs[k]
            assert log == pub == _stamp(m) == t_ns[k], (topic, k)
            assert abs(log * 1e-9 - t[k]) <= 0.5e-9 + 1e-15 * t[k]
            for j, c in enumerate(ch):
                assert getattr(m, field_name(c)) == v[k, j], (topic, c)  # exact: an I/O round trip
        vals = np.array([[getattr(m, field_name(c)) for c in ch] for _, _, m in msgs])
        assert np.array_equal(vals, v), topic
        assert [lg for lg, _, _ in msgs] == t_ns.tolist()
    assert field_name("R1") == "r1" and hasattr(got["/lv/modal_force"][0][2], "n57")
    # the running bounds at their own stream time; the lower lines are the negatives
    bt, bv, bch = recording["bound_t"], recording["bound_v"], recording["bounds_ch"]
    assert [lg for lg, _, _ in got["/gmss/bounds"]] == np.rint(np.array(bt) * 1e9).astype(np.int64).tolist()
    for (lg, _, m), row in zip(got["/gmss/bounds"], bv):
        for j, c in enumerate(bch):
            lab, kind = c.split(".")
            assert getattr(m, f"{lab}_{kind}") == row[j]
            if kind != "transient":
                assert getattr(m, f"{lab}_{kind}_lower") == -row[j]
    fin = got["/gmss/bounds_final"]
    assert [lg for lg, _, _ in fin] == [t_ns[0], t_ns[-1]]
    assert all(getattr(m, "n2_d1_eq31") == bv[-1][bch.index("n2_d1.eq31")] for _, _, m in fin)
    # envelope and summary: stamped at the newest response sample recorded before them (block 4's last sample)
    (lg, pub, env), = got["/gmss/envelope"]
    assert lg == pub == _stamp(env) == t_ns[499]
    assert np.array_equal(np.asarray(env.frequency_hz), recording["env"][:, 0])
    assert np.array_equal(np.asarray(env.n3_d1), recording["env"][:, 3])
    (lg, pub, summ), = got["/gmss/summary"]
    assert lg == pub == _stamp(summ) == t_ns[499]
    assert [st.name for st in summ.status] == [f"gmss: {lab}" for lab in recording["labels"]]
    assert {kv.key: kv.value for kv in summ.status[1].values}["bound_g"] == repr(recording["summ"][1][1])
    (lg, _, diag), = got["/diagnostics"]  # received before any sample: the first sample's time
    assert lg == _stamp(diag) == t_ns[0]
    (lg, _, tab), = got["/gmss/table1"]
    assert lg == _stamp(tab) == t_ns[499]
    assert tab.n2_d1_transient_g == 2.0 and tab.n2_d1_bound_g == 3.0 and tab.n2_d1_ratio == 1.5
    assert tab.n1_d1_level == 1.0
    (lg, _, st), = got["/player/status"]
    assert lg == t_ns[-1] and json.loads(st.data)["state"] == "done"


def test_export_read_with_rosbags(recording, tmp_path):
    """A second, independent decoder (rosbags, from the schema text in the file) gives the same values."""
    from rosbags.highlevel import AnyReader

    out = tmp_path / "plot.mcap"
    export_recording(recording["run"], out)
    ch, v = recording["src"]["/sc/acceleration"]
    with AnyReader([out]) as reader:
        conns = [c for c in reader.connections if c.topic == "/sc/acceleration"]
        assert conns[0].msgtype == "gmss_ros_export/msg/ScAcceleration"
        rows, stamps = [], []
        for conn, log, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            rows.append([getattr(m, field_name(c)) for c in ch])
            stamps.append((log, _stamp(m)))
    assert np.array_equal(np.array(rows), v)
    t_ns = np.rint(recording["t"] * 1e9).astype(np.int64)
    assert stamps == list(zip(t_ns.tolist(), t_ns.tolist()))


def test_export_negative_event_time_and_force_bag(models, tmp_path):
    """A force bag whose event starts before t = 0: whole seconds added (the bag rule), stamps still exact."""
    lv = models.launch_vehicle
    rng = np.random.default_rng(3)
    n = 250
    t = -0.02 + DT * np.arange(n)
    F = rng.standard_normal((n, lv.n_modes))
    bag = write_force_bag(tmp_path / "neg", t, F, modal_channels=list(lv.mode_labels), block_size=100)
    out = tmp_path / "neg.mcap"
    res = export_recording(bag, out)
    assert res.time_offset_ns == 10**9
    msgs = _read_mcap(out)["/lv/modal_force"]
    fb = read_force_bag(bag)
    assert len(msgs) == n
    for k, (log, pub, m) in enumerate(msgs):
        assert log == pub == _stamp(m) == int(np.rint(t[k] * 1e9)) + 10**9
        assert m.r1 == fb.modal_force[k, 0] and m.n57 == fb.modal_force[k, -1]


def _gmss(*args, cwd=None, env=None):
    e = dict(os.environ if env is None else env)
    e.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    e["PYTHONWARNINGS"] = "ignore::DeprecationWarning"
    return subprocess.run([*GMSS, *map(str, args)], capture_output=True, text=True, env=e, cwd=cwd or REPO,
                          timeout=180)


def test_export_cli_and_bad_input(recording, tmp_path):
    run = recording["run"]
    r = _gmss("export", run, "-o", tmp_path / "a.mcap", "--layout", tmp_path / "lay.json")
    assert r.returncode == 0, r.stderr
    assert "/sc/acceleration" in r.stdout and f"{N} messages" in r.stdout
    lay = json.loads((tmp_path / "lay.json").read_text())
    assert "Plot!acc0" in lay["configById"]
    for args, what in (((tmp_path / "nope",), "not found"),
                       ((run, "-o", tmp_path / "a.mcap"), "exists"),
                       ((run, "-o", tmp_path / "a.txt"), "ending in .mcap"),
                       ((tmp_path / "a.mcap",), "-o OUT.mcap")):
        r = _gmss("export", *args)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("gmss export: error: "), r.stderr
        assert what in lines[0]
    # a corrupt recording is refused, naming the file; nothing is written
    bad = tmp_path / "bad.mcap"
    raw = bytearray((next((run / "record").glob("*.mcap"))).read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    bad.write_bytes(bytes(raw))
    r = _gmss("export", bad, "-o", tmp_path / "b.mcap")
    assert r.returncode == 2 and "bad.mcap" in r.stderr and not (tmp_path / "b.mcap").exists(), r.stderr


def test_shipped_layout_names_exported_fields(recording, tmp_path):
    """Every path of the shipped Foxglove layout is a topic and field (or array) of the example's export."""
    out = tmp_path / "plot.mcap"
    export_recording(recording["run"], out)
    got = _read_mcap(out)
    lay = json.loads(layout_path().read_text())
    paths = []
    for cfg in lay["configById"].values():
        paths += [p["value"] for p in cfg.get("paths", [])]
        if "xAxisPath" in cfg:
            paths.append(cfg["xAxisPath"]["value"])
        for key in ("topicPath", "topicToRender"):
            if key in cfg:
                assert cfg[key] in got, cfg[key]
    assert len(paths) >= 10
    for p in paths:
        topic, _, fld = p.partition(".")
        fld = fld.removesuffix("[:]")
        assert topic in got, p
        assert hasattr(got[topic][-1][2], fld), p
    # the mosaic tree names exactly the configured panels
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(lay["layout"])) == sorted(lay["configById"])
    assert lay == foxglove_layout(["n1_d1", "n2_d1", "n3_d1"])  # the shipped file is the generated one


@pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
def test_demo_records_inputs_and_export_plots_them(ros_env, models, tmp_path):
    """``gmss demo`` records /lv/modal_force and /lv/force; ``gmss export`` of the run gives them sample by sample."""
    times, force, _ = models.event
    lv = models.launch_vehicle
    F = force[:N] @ lv.phi_force
    bag = write_force_bag(tmp_path / "short", times[:N], F, modal_channels=list(lv.mode_labels),
                          physical_force=force[:N], physical_channels=list(lv.force_labels), block_size=100)
    out = tmp_path / "run"
    r = _gmss("demo", "--bag", bag, "--out", out, "--domain-id", ros_env.domain_id, env=ros_env.subprocess_env(),
              cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["recorded_messages"]["/lv/modal_force"] == N // 100
    assert info["recorded_messages"]["/lv/force"] == N // 100
    r = _gmss("export", out)
    assert r.returncode == 0, r.stderr
    got = _read_mcap(out / "plot.mcap")
    fb = read_force_bag(bag)
    t_ns = np.rint(fb.times * 1e9).astype(np.int64)
    for topic, ref, ch in (("/lv/modal_force", fb.modal_force, fb.channels),
                           ("/lv/force", fb.physical_force, fb.physical_channels)):
        msgs = got[topic]
        assert [lg for lg, _, _ in msgs] == t_ns.tolist()
        vals = np.array([[getattr(m, field_name(c)) for c in ch] for _, _, m in msgs])
        assert np.array_equal(vals, ref), topic
    acc = got["/sc/acceleration"]
    assert [lg for lg, _, _ in acc] == t_ns.tolist() and all(lg == _stamp(m) for lg, _, m in acc)
    fin = got["/gmss/bounds_final"][-1][2]
    summary = json.loads((out / "summary.json").read_text())
    row = next(r for r in summary if r["label"] == "n1_d1")
    # the final bound line is the bounds node's final Eq. 31 bound (m/s^2 = g * G0 to the summary's print)
    from gmss_ros.dynamics import G0

    assert fin.n1_d1_eq31 / G0 == pytest.approx(row["eq31_g"], rel=1e-9)
    assert max(abs(m.n1_d1) for _, _, m in acc) / G0 == pytest.approx(row["transient_g"], rel=1e-9)
