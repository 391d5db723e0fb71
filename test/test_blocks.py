"""Block message layout (DEVELOPERS.md contract): encode/decode with rclpy and rosbags messages."""
import array
from types import SimpleNamespace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

from gmss_ros.io.blocks import (
    BLOCK_MSGTYPE,
    decode_block,
    deserialize_block,
    encode_block,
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


@pytest.mark.parametrize(
    "mutate, field",
    [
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
    ],
)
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
    ],
)
def test_encode_rejects_bad_input(times, values, channels, exc, match):
    with pytest.raises(exc, match=match):
        encode_block(times, values, channels)
    with pytest.raises(exc, match=match):
        serialize_block(times, values, channels)

