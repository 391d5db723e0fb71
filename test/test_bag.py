"""Force bags: write, read back with rosbags (read_force_bag) and independently with mcap_ros2."""
import json
import warnings

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer

import gmss_ros.io.bag as bagmod
from gmss_ros.io.bag import (
    EVENT_INFO_TOPIC,
    FORCE_TOPIC,
    MODAL_FORCE_TOPIC,
    BagError,
    read_force_bag,
    write_force_bag,
)
from gmss_ros.io.blocks import BLOCK_MSGTYPE, rosbags_typestore, serialize_block

with warnings.catch_warnings():  # mcap_ros2.reader's module docstring warning (text meant for mcap_ros1)
    warnings.simplefilter("ignore", DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages


def _record(n=1234, n_modes=3, n_j=5, t0=0.0, fs=500.0, seed=7):
    rng = np.random.default_rng(seed)
    times = t0 + np.arange(n) / fs
    modal = rng.normal(scale=2e5, size=(n, n_modes))
    phys = rng.normal(scale=1e4, size=(n, n_j))
    return times, modal, phys


def _mcap_file(bagdir):
    files = sorted(bagdir.glob("*.mcap"))
    assert len(files) == 1
    return files[0]


def _mcap_ros2_topic(mcap_path, topic):
    """Independent reader: mcap_ros2 decodes to plain lists; reshape by hand from the layout."""
    stamps, times, values, labels = [], [], [], []
    for m in read_ros2_messages(str(mcap_path), topics=[topic]):
        d0, d1 = m.ros_msg.layout.dim
        arr = np.asarray(m.ros_msg.data, dtype=float).reshape(d0.size, d1.size)
        stamps.append(m.log_time_ns)
        times.append(arr[:, 0])
        values.append(arr[:, 1:])
        labels.append(d1.label)
    return stamps, np.concatenate(times), np.concatenate(values), labels


def test_round_trip_rosbags_and_mcap_ros2_identical(tmp_path):
    times, modal, phys = _record()
    out = write_force_bag(
        tmp_path / "ev",
        times,
        modal,
        modal_channels=["Q_1", "Q_2", "Q_3"],
        physical_force=phys,
        block_size=100,
        metadata={"source": "seeded test record", "event": "liftoff"},
    )
    assert out == tmp_path / "ev" and (out / "metadata.yaml").is_file()

    bag = read_force_bag(out)
    np.testing.assert_array_equal(bag.times, times)
    np.testing.assert_array_equal(bag.modal_force, modal)
    np.testing.assert_array_equal(bag.physical_force, phys)
    assert bag.channels == ["Q_1", "Q_2", "Q_3"]
    assert bag.physical_channels == [f"F_{k}" for k in range(1, 6)]
    assert bag.metadata["source"] == "seeded test record" and bag.metadata["event"] == "liftoff"
    assert bag.sample_rate == pytest.approx(500.0, rel=1e-12)
    assert bag.metadata["topics"][MODAL_FORCE_TOPIC]["units"] == "N"
    assert bag.block_starts.tolist() == list(range(0, 1234, 100))

    mcap = _mcap_file(out)
    for topic, ref, label in (
        (MODAL_FORCE_TOPIC, modal, "time,Q_1,Q_2,Q_3"),
        (FORCE_TOPIC, phys, "time," + ",".join(f"F_{k}" for k in range(1, 6))),
    ):
        stamps, t, v, labels = _mcap_ros2_topic(mcap, topic)
        np.testing.assert_array_equal(t, times)  # every sample time recoverable, bit for bit
        np.testing.assert_array_equal(v, ref)
        assert set(labels) == {label}
        # log time of each block = time of its first sample (ns)
        assert stamps == [int(round(times[a] * 1e9)) for a in range(0, 1234, 100)]
    info = [json.loads(m.ros_msg.data) for m in read_ros2_messages(str(mcap), topics=[EVENT_INFO_TOPIC])]
    assert len(info) == 1 and info[0] == {k: bag.metadata[k] for k in info[0]}
    assert info[0]["topics"][FORCE_TOPIC]["channels"] == bag.physical_channels

    # bare .mcap file reads the same
    bare = read_force_bag(mcap)
    np.testing.assert_array_equal(bare.modal_force, modal)
    assert bare.metadata == bag.metadata


def test_metadata_yaml_is_rosbag2_layout(tmp_path):
    times, modal, phys = _record(n=250)
    out = write_force_bag(tmp_path / "b", times, modal, physical_force=phys, block_size=64)
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == [_mcap_file(out).name]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == {EVENT_INFO_TOPIC: 1, MODAL_FORCE_TOPIC: 4, FORCE_TOPIC: 4}
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0] for t in info["topics_with_message_count"]}
    assert qos[EVENT_INFO_TOPIC]["durability"] == "transient_local"
    assert qos[MODAL_FORCE_TOPIC]["reliability"] == "reliable"
    assert json.loads(info["custom_data"]["gmss_ros.event_info"])["n_samples"] == 250
    assert info["starting_time"]["nanoseconds_since_epoch"] == 0
    assert info["duration"]["nanoseconds"] == int(round(times[192] * 1e9))


def test_negative_event_times_use_whole_second_log_offset(tmp_path):
    times, modal, _ = _record(n=300, t0=-2.5, fs=100.0)
    out = write_force_bag(tmp_path / "neg", times, modal, block_size=50)
    bag = read_force_bag(out)
    np.testing.assert_array_equal(bag.times, times)
    assert bag.log_time_offset_ns == 3_000_000_000
    stamps, t, _, _ = _mcap_ros2_topic(_mcap_file(out), MODAL_FORCE_TOPIC)
    assert stamps[0] == 500_000_000 and all(s >= 0 for s in stamps)
    assert [bag.log_time_ns(times[a]) for a in range(0, 300, 50)] == stamps


def test_blocks_generator_windows_and_reblocking(tmp_path):
    times, modal, phys = _record(n=1000, fs=1000.0)
    bag = read_force_bag(write_force_bag(tmp_path / "w", times, modal, physical_force=phys, block_size=128))
    blocks = list(bag.blocks())
    assert [b.n_samples for b in blocks] == [128] * 7 + [104]
    np.testing.assert_array_equal(np.concatenate([b.times for b in blocks]), times)
    np.testing.assert_array_equal(np.concatenate([b.physical_force for b in blocks]), phys)
    win = list(bag.blocks(start_offset=0.2, duration=0.3))
    t = np.concatenate([b.times for b in win])
    np.testing.assert_array_equal(t, times[200:500])
    assert win[0].start == 200 and win[0].n_samples == 56  # first recorded boundary after 200 is 256
    re = list(bag.blocks(start_offset=0.5, block_size=7))
    assert sum(b.n_samples for b in re) == 500 and max(b.n_samples for b in re) == 7
    np.testing.assert_array_equal(np.concatenate([b.modal_force for b in re]), modal[500:])
    with pytest.raises(ValueError, match="contains no sample"):
        list(bag.blocks(start_offset=2.0))
    with pytest.raises(ValueError, match="start_offset"):
        list(bag.blocks(start_offset=-1.0))


def test_failure_mid_write_leaves_nothing(tmp_path, monkeypatch):
    times, modal, _ = _record(n=1000)
    calls = {"n": 0}
    real = bagmod.serialize_block

    def failing(*a, **k):
        calls["n"] += 1
        if calls["n"] == 5:
            raise RuntimeError("disk full (simulated)")
        return real(*a, **k)

    monkeypatch.setattr(bagmod, "serialize_block", failing)
    with pytest.raises(RuntimeError, match="simulated"):
        write_force_bag(tmp_path / "half", times, modal, block_size=10)
    assert list(tmp_path.iterdir()) == []


def test_existing_bag_is_kept_unless_overwrite(tmp_path):
    times, modal, _ = _record(n=50)
    out = write_force_bag(tmp_path / "b", times, modal)
    with pytest.raises(FileExistsError, match="exists"):
        write_force_bag(out, times, 2 * modal)
    np.testing.assert_array_equal(read_force_bag(out).modal_force, modal)
    write_force_bag(out, times, 2 * modal, overwrite=True)
    np.testing.assert_array_equal(read_force_bag(out).modal_force, 2 * modal)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(times=np.array([0.0, 0.2, 0.1])), r"strictly increasing: times\[2\]"),
        (dict(times=np.array([0.0, np.nan, 0.2])), r"times\[1\] is nan"),
        (dict(modal_force=np.array([[1.0], [np.inf], [2.0]])), r"modal_force\[1, 0\] is inf"),
        (dict(modal_force=np.zeros((2, 1))), "2 rows but times has 3"),
        (dict(modal_force=np.zeros(3)), "modal_force must be 2-D"),
        (dict(physical_force=np.zeros((4, 2))), "physical_force has 4 rows"),
        (dict(modal_channels=["a", "b"]), "modal_channels has 2 names"),
        (dict(physical_channels=["a"]), "physical_channels given without physical_force"),
        (dict(block_size=0), "block_size must be an integer >= 1"),
        (dict(metadata={"n_samples": 3}), r"reserved key\(s\) \['n_samples'\]"),
        (dict(metadata={"source": object()}), "not JSON-serializable"),
    ],
)
def test_write_rejects_bad_input_and_writes_nothing(tmp_path, kwargs, match):
    args = dict(times=np.array([0.0, 0.1, 0.2]), modal_force=np.ones((3, 1)))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        write_force_bag(tmp_path / "x", **args)
    assert list(tmp_path.iterdir()) == []


def test_write_rejects_mcap_file_name(tmp_path):
    with pytest.raises(ValueError, match="not a .mcap file"):
        write_force_bag(tmp_path / "x.mcap", [0.0], [[1.0]])


# --------------------------------------------------------------------------- bad bags


def _raw_bag(path, messages):
    """Write a bag by hand: messages = [(topic, msgtype, stamp_ns, raw_bytes)]."""
    ts = rosbags_typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic, msgtype, stamp, raw in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            w.write(conns[topic], stamp, raw)
    return path


def _blk(t, c, chans=None):
    t = np.asarray(t, dtype=float)
    chans = chans or [f"c{k}" for k in range(c)]
    return serialize_block(t, np.ones((t.size, c)), chans)


def test_missing_path(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_force_bag(tmp_path / "nope")


def test_not_a_bag(tmp_path):
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(BagError, match="is not a bag"):
        read_force_bag(tmp_path / "notes.txt")
    (tmp_path / "emptydir").mkdir()
    with pytest.raises(BagError, match="no metadata.yaml and no .mcap"):
        read_force_bag(tmp_path / "emptydir")


def test_truncated_and_garbage_mcap(tmp_path):
    times, modal, _ = _record(n=400)
    out = write_force_bag(tmp_path / "t", times, modal, block_size=20)
    mcap = _mcap_file(out)
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match="corrupt or truncated"):
        read_force_bag(out)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(BagError, match="corrupt or truncated.*magic"):
        read_force_bag(junk)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(BagError, match="corrupt or truncated"):
        read_force_bag(empty)


def test_bag_without_modal_force_topic(tmp_path):
    ts = rosbags_typestore()
    raw = bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="x"), "std_msgs/msg/String"))
    path = _raw_bag(tmp_path / "other", [("/chatter", "std_msgs/msg/String", 1, raw)])
    with pytest.raises(BagError, match=r"no /lv/modal_force topic.*'/chatter'"):
        read_force_bag(path)


def test_inconsistent_channel_counts_between_blocks(tmp_path):
    path = _raw_bag(
        tmp_path / "cc",
        [
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 0, _blk([0.0, 0.1], 3)),
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 200_000_000, _blk([0.2, 0.3], 2)),
        ],
    )
    with pytest.raises(BagError, match="message 1 has 2 channels .* message 0 has 3 channels"):
        read_force_bag(path)


def test_non_monotonic_times(tmp_path):
    path = _raw_bag(
        tmp_path / "nm",
        [
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 0, _blk([0.0, 0.1, 0.2], 1)),
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 150_000_000, _blk([0.15, 0.3], 1)),
        ],
    )
    with pytest.raises(BagError, match=r"not strictly increasing: sample 3 \(message 1\) has t=0.15"):
        read_force_bag(path)


def test_malformed_block_layout_names_message(tmp_path):
    ts = rosbags_typestore()
    msg = ts.deserialize_cdr(_blk([0.0, 0.1], 2), BLOCK_MSGTYPE)
    msg.layout.dim[0].label = "rows"
    path = _raw_bag(
        tmp_path / "ml",
        [
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 0, _blk([-0.2, -0.1], 2)),
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 1, bytes(ts.serialize_cdr(msg, BLOCK_MSGTYPE))),
        ],
    )
    with pytest.raises(BagError, match=r"/lv/modal_force message 1 .*layout\.dim\[0\]\.label"):
        read_force_bag(path)


def test_physical_force_on_other_samples(tmp_path):
    path = _raw_bag(
        tmp_path / "pf",
        [
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 0, _blk([0.0, 0.1], 2)),
            (FORCE_TOPIC, BLOCK_MSGTYPE, 0, _blk([0.0, 0.11], 4)),
        ],
    )
    with pytest.raises(BagError, match="/lv/force .* different time base"):
        read_force_bag(path)


def test_wrong_topic_type(tmp_path):
    ts = rosbags_typestore()
    raw = bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="x"), "std_msgs/msg/String"))
    path = _raw_bag(tmp_path / "wt", [(MODAL_FORCE_TOPIC, "std_msgs/msg/String", 0, raw)])
    with pytest.raises(BagError, match="has type std_msgs/msg/String, expected std_msgs/msg/Float64MultiArray"):
        read_force_bag(path)


def test_bag_without_event_info_gets_derived_metadata(tmp_path):
    path = _raw_bag(
        tmp_path / "ne",
        [
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 0, _blk([0.0, 0.01, 0.02], 2, ["a", "b"])),
            (MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, 30_000_000, _blk([0.03, 0.04], 2, ["a", "b"])),
        ],
    )
    bag = read_force_bag(path)
    assert bag.metadata["format"] is None
    assert bag.sample_rate == pytest.approx(100.0)
    assert bag.metadata["topics"][MODAL_FORCE_TOPIC]["channels"] == ["a", "b"]
    assert bag.physical_force is None and bag.n_samples == 5
