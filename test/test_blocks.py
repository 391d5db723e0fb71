"""Block message layout (DEVELOPERS.md contract): encode/decode with rclpy and rosbags messages and CDR bytes."""
import array
import struct
from types import SimpleNamespace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

from gmss_ros.io.blocks import (
    BLOCK_MSGTYPE,
    decode_block,
    decode_block_cdr,
    deserialize_block,
    encode_block,
    encode_block_cdr,
    encode_block_rosbags,
    rosbags_typestore,
    serialize_block,
)

CHANNELS = ["mode_1", "mode_2", "rigid x", "F_J7"]


def _data(n=37, c=len(CHANNELS), seed=1):
    rng = np.random.default_rng(seed)
    times = 0.25 + np.cumsum(rng.uniform(1e-4, 2e-3, n))
    values = rng.normal(scale=1e4, size=(n, c))
    return times, values


def test_encode_follows_contract_layout():
    times, values = _data()
    msg = encode_block(times, values, CHANNELS)
    n, c = values.shape
    d0, d1 = msg.layout.dim
    assert (d0.label, d0.size, d0.stride) == ("sample", n, n * (c + 1))
    assert (d1.label, d1.size, d1.stride) == ("time,mode_1,mode_2,rigid x,F_J7", c + 1, c + 1)
    assert msg.layout.data_offset == 0
    assert isinstance(msg.data, array.array) and msg.data.typecode == "d"
    # independent reconstruction of the row-major (n, C+1) matrix
    raw = np.array(msg.data.tolist()).reshape(n, c + 1)
    np.testing.assert_array_equal(raw[:, 0], times)
    np.testing.assert_array_equal(raw[:, 1:], values)


def test_rclpy_round_trip_exact_and_owned():
    times, values = _data()
    msg = encode_block(times, values, CHANNELS)
    t, v, ch = decode_block(msg)
    np.testing.assert_array_equal(t, times)
    np.testing.assert_array_equal(v, values)
    assert ch == CHANNELS
    assert v.flags.c_contiguous and v.flags.writeable and t.flags.writeable
    v[0, 0] = 123.0  # owned copy: the message is untouched
    assert msg.data[1] == values[0, 0]


def test_rclpy_through_cdr_round_trip():
    times, values = _data(seed=2)
    raw = serialize_message(encode_block(times, values, CHANNELS))
    back = deserialize_message(raw, Float64MultiArray)
    t, v, ch = decode_block(back)
    np.testing.assert_array_equal(t, times)
    np.testing.assert_array_equal(v, values)
    assert ch == CHANNELS


def test_rosbags_round_trip_and_cdr_compatible_with_rclpy():
    times, values = _data(seed=3)
    ts = rosbags_typestore()
    rb_msg = encode_block_rosbags(times, values, CHANNELS)
    raw = bytes(ts.serialize_cdr(rb_msg, BLOCK_MSGTYPE))
    assert raw == serialize_block(times, values, CHANNELS)
    # same length as rclpy's CDR (only alignment padding bytes may differ) and readable by rosbags
    rclpy_raw = bytes(serialize_message(encode_block(times, values, CHANNELS)))
    assert len(raw) == len(rclpy_raw)
    t, v, ch = deserialize_block(rclpy_raw)
    np.testing.assert_array_equal(v, values)
    assert ch == CHANNELS
    decoded = ts.deserialize_cdr(raw, BLOCK_MSGTYPE)
    assert isinstance(decoded.data, np.ndarray)
    for t, v, ch in (decode_block(decoded), deserialize_block(raw), decode_block(rb_msg)):
        np.testing.assert_array_equal(t, times)
        np.testing.assert_array_equal(v, values)
        assert ch == CHANNELS
    # rclpy can read what rosbags wrote
    t, v, _ = decode_block(deserialize_message(raw, Float64MultiArray))
    np.testing.assert_array_equal(v, values)


def test_decode_plain_python_objects_like_mcap_ros2():
    times, values = _data(n=5, seed=4)
    msg = encode_block(times, values, CHANNELS)
    plain = SimpleNamespace(
        layout=SimpleNamespace(
            dim=[SimpleNamespace(label=d.label, size=d.size, stride=d.stride) for d in msg.layout.dim],
            data_offset=0,
        ),
        data=list(msg.data),
    )
    t, v, ch = decode_block(plain)
    np.testing.assert_array_equal(t, times)
    np.testing.assert_array_equal(v, values)
    assert ch == CHANNELS


def test_single_sample_and_empty_blocks():
    t, v, ch = decode_block(encode_block([1.5], [[2.0, 3.0]], ["a", "b"]))
    assert t.tolist() == [1.5] and v.tolist() == [[2.0, 3.0]] and ch == ["a", "b"]
    t, v, ch = decode_block(encode_block(np.empty(0), np.empty((0, 2)), ["a", "b"]))
    assert t.shape == (0,) and v.shape == (0, 2) and ch == ["a", "b"]


def _mutated(mutate):
    times, values = _data(n=6, seed=5)
    msg = encode_block(times, values, CHANNELS)
    mutate(msg)
    return msg


#: layout faults and the field each error message must name (rclpy messages and CDR bytes alike)
LAYOUT_FAULTS = [
    (lambda m: setattr(m.layout, "dim", m.layout.dim[:1]), r"layout\.dim has 1"),
    (lambda m: setattr(m.layout.dim[0], "label", "samples"), r"layout\.dim\[0\]\.label"),
    (lambda m: setattr(m.layout.dim[1], "label", "t,mode_1,mode_2,rigid x,F_J7"), r"layout\.dim\[1\]\.label"),
    (lambda m: setattr(m.layout.dim[1], "label", "time,a,,c,d"), r"layout\.dim\[1\]\.label.*channel 2"),
    (lambda m: setattr(m.layout.dim[1], "label", "time,a,a,c,d"), r"duplicate"),
    (lambda m: setattr(m.layout.dim[1], "label", "time,a,b,c"), r"layout\.dim\[1\]\.size is 5"),
    (lambda m: setattr(m.layout.dim[1], "stride", 4), r"layout\.dim\[1\]\.stride"),
    (lambda m: setattr(m.layout.dim[0], "stride", 31), r"layout\.dim\[0\]\.stride is 31, expected .* 30"),
    (lambda m: setattr(m.layout, "data_offset", 1), r"layout\.data_offset"),
    (lambda m: setattr(m, "data", m.data[:-1]), r"data has 29 elements"),
    (lambda m: m.data.__setitem__(0, float("nan")), r"time\) contains NaN"),
]


@pytest.mark.parametrize("mutate, field", LAYOUT_FAULTS)
def test_decode_rejects_inconsistent_layout(mutate, field):
    with pytest.raises(ValueError, match=field):
        decode_block(_mutated(mutate))


def test_decode_rejects_non_message():
    with pytest.raises(ValueError, match="not a Float64MultiArray"):
        decode_block(SimpleNamespace(data=[1.0]))


def test_deserialize_rejects_garbage_bytes():
    raw = serialize_block(*_data(n=3), CHANNELS)
    with pytest.raises(ValueError, match="cannot deserialize"):
        deserialize_block(raw[: len(raw) // 3])


@pytest.mark.parametrize(
    "times, values, channels, exc, match",
    [
        (np.zeros((2, 1)), np.zeros((2, 1)), ["a"], ValueError, "times must be 1-D"),
        (np.zeros(2), np.zeros(2), ["a"], ValueError, "values must be 2-D"),
        (np.zeros(3), np.zeros((2, 1)), ["a"], ValueError, "2 rows but times has 3"),
        (np.zeros(2), np.zeros((2, 2)), ["a"], ValueError, "channels has 1 names but the values have 2"),
        (np.zeros(2), np.zeros((2, 2)), ["a", "b,c"], ValueError, r"channels\[1\].*contains ','"),
        (np.zeros(2), np.zeros((2, 2)), ["a", "a"], ValueError, "duplicate"),
        (np.zeros(2), np.zeros((2, 2)), ["a", " b"], ValueError, "whitespace"),
        (np.zeros(2), np.zeros((2, 2)), "ab", TypeError, "single string"),
        (np.zeros(2), np.zeros((2, 1)), [3], TypeError, r"channels\[0\] must be a str"),
        (np.array([0.0, np.inf]), np.zeros((2, 1)), ["a"], ValueError, "times contains NaN or Inf"),
        (np.zeros(2), np.zeros((2, 2)), ["a", "b\x00c"], ValueError, r"channels\[1\].*NUL"),
        (np.zeros(2), np.zeros((2, 1)), [["a"]], TypeError, r"channels\[0\] must be a str"),
    ],
)
def test_encode_rejects_bad_input(times, values, channels, exc, match):
    for encoder in (encode_block, serialize_block, encode_block_cdr):
        with pytest.raises(exc, match=match):
            encoder(times, values, channels)
        with pytest.raises(exc, match=match):  # again: a rejected channel list is never cached as valid
            encoder(times, values, channels)



# --------------------------------------------------------------------------- CDR fast path


def _names(c, seed):
    """``c`` distinct channel names of lengths 1..6 (label lengths of every residue mod 4 and 8)."""
    rng = np.random.default_rng(seed)
    return [f"{'abcdef'[: rng.integers(0, 5)]}{i}" for i in range(c)]


def _cdr_padding(label: str) -> set:
    """Byte offsets of alignment padding in a block's CDR (XCDR1, alignment relative to offset 4).

    Independent of gmss_ros: from the IDL field sequence of Float64MultiArray.
    """
    pads = {4 + 15}  # "sample\0" ends at rel 15; dim[0].size is 4-aligned
    end = 28 + len(label.encode()) + 1  # dim[1].label string ends here (rel)
    pads |= {4 + end + k for k in range(-end % 4)}
    end += -end % 4 + 16  # dim[1].size, dim[1].stride, data_offset, data length
    pads |= {4 + end + k for k in range(-end % 8)}  # float64 alignment
    return pads


SHAPES = [(1, 1), (1, 63), (100, 1), (100, 63), (100, 64), (7, 5), (3, 2), (0, 3)]


@pytest.mark.parametrize("n, c", SHAPES)
@pytest.mark.parametrize("seed", [11, 12, 13])
def test_encode_cdr_equals_rclpy_and_rosbags_serialization(n, c, seed):
    times, values = _data(n=n, c=c, seed=seed)
    names = _names(c, seed)
    raw = encode_block_cdr(times, values, names)
    assert isinstance(raw, bytes)
    label = ",".join(["time", *names])
    pads = _cdr_padding(label)
    assert all(raw[i] == 0 for i in pads)
    assert raw[:4] == b"\x00\x01\x00\x00"
    # rclpy: same bytes except padding (Fast CDR leaves padding bytes uninitialised, so they are arbitrary)
    ref = bytes(serialize_message(encode_block(times, values, names)))
    assert len(raw) == len(ref)
    differ = {i for i in range(len(raw)) if raw[i] != ref[i]}
    assert differ <= pads, f"non-padding bytes differ at {sorted(differ - pads)}"
    # rosbags zero-fills padding: byte-identical, except that for an empty block it omits the float64
    # alignment after the data length that Fast CDR writes (0 or 4 trailing bytes)
    rb = serialize_block(times, values, names)
    if n:
        assert raw == rb
    else:
        assert raw[: len(rb)] == rb and raw[len(rb) :] in (b"", b"\x00" * 4)
    # and rclpy reads it back to the same message
    t, v, ch = decode_block(deserialize_message(raw, Float64MultiArray))
    np.testing.assert_array_equal(t, times)
    np.testing.assert_array_equal(v, values)
    assert ch == names


@pytest.mark.parametrize("n, c", SHAPES)
def test_decode_cdr_round_trip_and_owned(n, c):
    times, values = _data(n=n, c=c, seed=21)
    names = _names(c, 21)
    raw = encode_block_cdr(times, values, names)
    t, v, ch = decode_block_cdr(raw)
    np.testing.assert_array_equal(t, times)
    np.testing.assert_array_equal(v, values)
    assert ch == names and t.shape == (n,) and v.shape == (n, c)
    assert t.dtype == v.dtype == np.float64
    assert v.flags.c_contiguous and v.flags.writeable and v.flags.owndata and t.flags.writeable
    ch.append("x")  # the returned list is the caller's: the cached channel list is untouched
    assert decode_block_cdr(raw)[2] == names


@pytest.mark.parametrize("n, c", SHAPES)
def test_decode_cdr_of_rclpy_and_rosbags_bytes(n, c):
    times, values = _data(n=n, c=c, seed=31)
    names = _names(c, 31)
    ts = rosbags_typestore()
    rb_msg = encode_block_rosbags(times, values, names)
    sources = {
        "rclpy": bytes(serialize_message(encode_block(times, values, names))),
        "rosbags": bytes(ts.serialize_cdr(rb_msg, BLOCK_MSGTYPE)),
        "rosbags big-endian": bytes(ts.serialize_cdr(rb_msg, BLOCK_MSGTYPE, little_endian=False)),
    }
    for src, raw in sources.items():
        t, v, ch = decode_block_cdr(raw)
        t_ref, v_ref, ch_ref = decode_block(deserialize_message(raw, Float64MultiArray))
        np.testing.assert_array_equal(t, t_ref, err_msg=src)
        np.testing.assert_array_equal(v, v_ref, err_msg=src)
        np.testing.assert_array_equal(v, values, err_msg=src)
        assert ch == ch_ref == names, src


def test_decode_cdr_accepts_buffer_types():
    times, values = _data(n=9, seed=41)
    raw = encode_block_cdr(times, values, CHANNELS)
    embedded = bytearray(b"\xaa" * 3 + raw + b"\xbb" * 5)  # misaligned view inside a bigger buffer
    for buf in (
        raw,
        bytearray(raw),
        memoryview(raw),
        memoryview(embedded)[3 : 3 + len(raw)],
        np.frombuffer(raw, dtype=np.uint8),
        memoryview(raw).cast("I"),  # a block is always a multiple of 4 bytes long
        raw + b"\x00" * 3,  # trailing bytes are ignored (as by Fast CDR)
    ):
        t, v, ch = decode_block_cdr(buf)
        np.testing.assert_array_equal(t, times)
        np.testing.assert_array_equal(v, values)
        assert ch == CHANNELS
    # the result never aliases the input buffer
    buf = bytearray(raw)
    t, v, _ = decode_block_cdr(buf)
    buf[-8:] = struct.pack("<d", -1.0)
    assert v[-1, -1] == values[-1, -1]
    with pytest.raises(TypeError, match="bytes-like"):
        decode_block_cdr([0, 1, 0, 0])


def test_decode_cdr_interleaved_channel_lists():
    """Blocks of different topics (channel lists) alternate through the caches."""
    rng = np.random.default_rng(51)
    lists = [_names(c, 51 + c) for c in (1, 2, 3, 4, 5, 63)]
    for _ in range(40):
        names = lists[rng.integers(len(lists))]
        times, values = _data(n=int(rng.integers(1, 20)), c=len(names), seed=int(rng.integers(1000)))
        for t, v, ch in (
            decode_block_cdr(encode_block_cdr(times, values, names)),
            decode_block(encode_block(times, values, names)),
        ):
            np.testing.assert_array_equal(t, times)
            np.testing.assert_array_equal(v, values)
            assert ch == names


@pytest.mark.parametrize("n, c", [(3, 4), (1, 1), (2, 63)])
def test_decode_cdr_truncated_everywhere_raises_value_error(n, c):
    times, values = _data(n=n, c=c, seed=61)
    raw = encode_block_cdr(times, values, _names(c, 61))
    for cut in range(len(raw)):
        with pytest.raises(ValueError, match=r"CDR|layout|data"):
            decode_block_cdr(raw[:cut])
        with pytest.raises(ValueError):
            decode_block_cdr(memoryview(raw)[:cut])


def test_decode_cdr_truncated_error_names_the_field():
    raw = encode_block_cdr(*_data(n=3, seed=62), CHANNELS)
    with pytest.raises(ValueError, match="shorter than the 4-byte encapsulation header"):
        decode_block_cdr(raw[:3])
    with pytest.raises(ValueError, match=r"truncated: layout\.dim length"):
        decode_block_cdr(raw[:6])
    with pytest.raises(ValueError, match=r"truncated: layout\.dim\[0\]\.label needs 7 bytes"):
        decode_block_cdr(raw[:14])
    with pytest.raises(ValueError, match=r"truncated: data \(15 float64\) needs 120 bytes"):
        decode_block_cdr(raw[:-1])


@pytest.mark.parametrize(
    "mutate, field",
    LAYOUT_FAULTS + [
        (lambda m: setattr(m.layout, "dim", [*m.layout.dim, m.layout.dim[0]]), r"layout\.dim has 3"),
        (lambda m: setattr(m.layout.dim[0], "label", ""), r"layout\.dim\[0\]\.label is ''"),
        (lambda m: setattr(m, "data", m.data[:0]), r"data has 0 elements"),
        (lambda m: m.data.__setitem__(10, float("-inf")), r"time\) contains NaN"),
    ],
)
def test_decode_cdr_rejects_inconsistent_layout_like_decode_block(mutate, field):
    msg = _mutated(mutate)
    raw = bytes(serialize_message(msg))
    with pytest.raises(ValueError, match=field):
        decode_block(deserialize_message(raw, Float64MultiArray))
    with pytest.raises(ValueError, match=field):
        decode_block_cdr(raw)


def _patched(raw: bytes, offset: int, new: bytes) -> bytes:
    return raw[:offset] + new + raw[offset + len(new) :]


def test_decode_cdr_rejects_bad_bytes():
    raw = encode_block_cdr(*_data(n=3, seed=63), CHANNELS)
    label_at = 32  # "time,..." starts after the dim[1].label length
    assert raw[label_at : label_at + 5] == b"time,"
    cases = [
        (_patched(raw, 0, b"\x00\x07"), "encapsulation 0007 is not supported"),
        (_patched(raw, 0, b"\x01\x00"), "encapsulation 0100 is not supported"),
        (_patched(raw, label_at + 6, b"\xff"), r"layout\.dim\[1\]\.label is not valid UTF-8"),
        (_patched(raw, label_at + 6, b"\x00"), r"layout\.dim\[1\]\.label contains a NUL"),
        (_patched(raw, 8, struct.pack("<I", 0xFFFFFFF0)), r"truncated: layout\.dim\[0\]\.label needs 4294967280"),
        (_patched(raw, 28, struct.pack("<I", 0xFFFFFFF0)), r"truncated: layout\.dim\[1\]\.label needs"),
        (_patched(raw, 4, struct.pack("<I", 0xFFFFFFFF)), r"layout\.dim has 4294967295 entries"),
        (_patched(raw, len(raw) - 15 * 8 - 8, struct.pack("<I", 16)), r"truncated: data \(16 float64\)"),
        (_patched(raw, len(raw) - 15 * 8 - 8, struct.pack("<I", 14)), r"data has 14 elements, layout says 3"),
        (_patched(raw, len(raw) - 15 * 8 - 8, struct.pack("<I", 2**31)), r"truncated: data"),
    ]
    for bad, match in cases:
        with pytest.raises(ValueError, match=match):
            decode_block_cdr(bad)


def test_decode_cdr_fuzz_never_crashes_and_agrees_with_rclpy():
    """Seeded random corruption: ValueError or exactly what rclpy + decode_block returns."""
    rng = np.random.default_rng(71)
    times, values = _data(n=3, seed=71)
    raw = encode_block_cdr(times, values, ["a", "bb", "ccc", "dddd"])
    outcomes = {"ok": 0, "ValueError": 0}
    for _ in range(1500):
        bad = bytearray(raw)
        for _ in range(rng.integers(1, 4)):
            i = int(rng.integers(4, len(bad)))  # keep the encapsulation (rclpy only reads little-endian here)
            bad[i] = int(rng.choice([0, 1, 0x7F, 0xFF, rng.integers(0, 256)]))
        bad = bytes(bad)
        try:
            ours = decode_block_cdr(bad)
        except ValueError:
            outcomes["ValueError"] += 1
            continue
        outcomes["ok"] += 1
        ref = decode_block(deserialize_message(bad, Float64MultiArray))  # must not raise either
        np.testing.assert_array_equal(ours[0], ref[0])
        np.testing.assert_array_equal(ours[1], ref[1])
        assert ours[2] == ref[2]
    assert min(outcomes.values()) > 100, outcomes  # both branches exercised


def test_decode_block_label_cache_keeps_errors():
    """A cached label parse never hides a later inconsistent message with the same label."""
    times, values = _data(n=4, seed=81)
    msg = encode_block(times, values, CHANNELS)
    decode_block(msg)
    msg.layout.dim[1].size = 4
    with pytest.raises(ValueError, match=r"layout\.dim\[1\]\.size is 4"):
        decode_block(msg)
    bad_label = SimpleNamespace(label=3, size=5, stride=5)
    plain = SimpleNamespace(layout=SimpleNamespace(dim=[msg.layout.dim[0], bad_label], data_offset=0), data=[])
    with pytest.raises(ValueError, match=r"layout\.dim\[1\]\.label must be a str"):
        decode_block(plain)


def test_the_first_time_and_the_sample_count_from_the_header_of_a_serialized_block():
    """What bench_nodes reads of every block it observes: rclpy's own serialization as the truth."""
    from gmss_ros.io.blocks import cdr_first_time, cdr_sample_count, encode_block

    t = 0.25 + np.arange(7) * 2e-4
    raw = serialize_message(encode_block(t, np.ones((7, 3)), ["a", "b", "c"]))
    assert cdr_first_time(raw) == 0.25 and cdr_sample_count(raw) == 7
    assert cdr_first_time(raw[:20]) is None  # truncated: no claim
