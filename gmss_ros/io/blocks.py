"""Encode and decode the sample blocks carried on every gmss_ros block topic.

A *block* is ``n`` consecutive samples of ``C`` named channels together with the
sample times.  On the wire (and in bags) a block is a
``std_msgs/msg/Float64MultiArray`` laid out as documented in ``DEVELOPERS.md``:

- ``layout.dim[0]``: ``label="sample"``, ``size=n``, ``stride=n*(C+1)``
- ``layout.dim[1]``: ``label="time,<ch_1>,...,<ch_C>"``, ``size=C+1``, ``stride=C+1``
- ``layout.data_offset = 0``
- ``data``: row-major ``(n, C+1)``; column 0 is the sample time in seconds (event
  time base of the source record), columns ``1..C`` the channels in SI units.

This module is the only place that builds or parses these messages.  Two message
flavours are supported:

- rclpy messages (``std_msgs.msg.Float64MultiArray``): :func:`encode_block` /
  :func:`decode_block`;
- rosbags message objects (typestore ``ROS2_JAZZY``) for writing and reading bags
  without rclpy: :func:`encode_block_rosbags`, :func:`serialize_block`,
  :func:`deserialize_block`.

:func:`decode_block` accepts either flavour, and also the plain-Python objects
produced by ``mcap_ros2`` (whose ``data`` is a list).
"""
from __future__ import annotations

import array
import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

__all__ = [
    "BLOCK_MSGTYPE",
    "SAMPLE_LABEL",
    "TIME_LABEL",
    "validate_channels",
    "encode_block",
    "decode_block",
    "encode_block_rosbags",
    "serialize_block",
    "deserialize_block",
    "rosbags_typestore",
]

#: ROS 2 message type name of a block (rosbag2 / rosbags spelling).
BLOCK_MSGTYPE = "std_msgs/msg/Float64MultiArray"
#: Label of ``layout.dim[0]``.
SAMPLE_LABEL = "sample"
#: Name of column 0 in the ``layout.dim[1]`` label.
TIME_LABEL = "time"


def validate_channels(channels: Sequence[str], n_columns: int, *, name: str = "channels") -> list[str]:
    """Check a list of channel names and return it as a list of ``str``.

    Parameters
    ----------
    channels : sequence of str
        Channel names; each non-empty, without commas or surrounding whitespace,
        all distinct.
    n_columns : int
        Number of value columns the names must describe.
    name : str
        Argument name used in error messages.

    Returns
    -------
    list of str

    Raises
    ------
    TypeError
        ``channels`` is a bare string or contains non-strings.
    ValueError
        Wrong count, empty/duplicate names, or names containing ``","``.
    """
    if isinstance(channels, (str, bytes)):
        raise TypeError(f"{name} must be a sequence of channel names, not a single string {channels!r}")
    out = list(channels)
    if len(out) != n_columns:
        raise ValueError(f"{name} has {len(out)} names but the values have {n_columns} columns")
    for i, ch in enumerate(out):
        if not isinstance(ch, str):
            raise TypeError(f"{name}[{i}] must be a str, got {type(ch).__name__}")
        if not ch or ch != ch.strip():
            raise ValueError(f"{name}[{i}]={ch!r} is empty or has leading/trailing whitespace")
        if "," in ch:
            raise ValueError(f"{name}[{i}]={ch!r} contains ',' (the layout label separator)")
    if len(set(out)) != len(out):
        dup = sorted({c for c in out if out.count(c) > 1})
        raise ValueError(f"{name} contains duplicate names {dup}")
    return out


def _block_matrix(times: Any, values: Any, channels: Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """Validate ``times``/``values``/``channels`` and stack them to ``(n, C+1)`` C-contiguous float64."""
    t = np.asarray(times, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"times must be 1-D (n,), got shape {t.shape}")
    if v.ndim != 2:
        raise ValueError(f"values must be 2-D (n, C), got shape {v.shape}")
    if v.shape[0] != t.shape[0]:
        raise ValueError(f"values has {v.shape[0]} rows but times has {t.shape[0]} samples")
    if not np.all(np.isfinite(t)):
        raise ValueError("times contains NaN or Inf")
    names = validate_channels(channels, v.shape[1])
    mat = np.empty((t.shape[0], v.shape[1] + 1), dtype=np.float64)
    mat[:, 0] = t
    mat[:, 1:] = v
    return mat, names


def _time_label(channels: Sequence[str]) -> str:
    return ",".join([TIME_LABEL, *channels])


def encode_block(times: Any, values: Any, channels: Sequence[str]) -> Float64MultiArray:
    """Build an rclpy ``Float64MultiArray`` block.

    Parameters
    ----------
    times : array_like, shape (n,)
        Sample times in s (event time base of the source record).
    values : array_like, shape (n, C)
        Channel values in SI units.
    channels : sequence of str, length C
        Channel names (see :func:`validate_channels`).

    Returns
    -------
    std_msgs.msg.Float64MultiArray
        Message in the block layout; ``data`` is filled through the
        ``array.array('d', ...)`` fast path.

    Raises
    ------
    ValueError, TypeError
        Inconsistent shapes, non-finite times or invalid channel names.
    """
    mat, names = _block_matrix(times, values, channels)
    n, width = mat.shape
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=SAMPLE_LABEL, size=n, stride=n * width),
        MultiArrayDimension(label=_time_label(names), size=width, stride=width),
    ]
    msg.layout.data_offset = 0
    msg.data = array.array("d", mat.tobytes())
    return msg


def _as_float_vector(data: Any) -> np.ndarray:
    """View/convert the ``data`` field of any supported message flavour as float64 1-D."""
    if isinstance(data, np.ndarray):
        return data.astype(np.float64, copy=False).reshape(-1)
    if isinstance(data, array.array):
        if data.typecode != "d":
            raise ValueError(f"Float64MultiArray data has array typecode {data.typecode!r}, expected 'd'")
        return np.frombuffer(data, dtype=np.float64)
    try:
        return np.asarray(data, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"Float64MultiArray data is not a float sequence: {exc}") from None


def decode_block(msg: Any) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Parse a block message into ``(times, values, channels)``.

    Works with rclpy messages, rosbags message objects and ``mcap_ros2``
    decoded objects (anything with ``layout.dim[*].label/size/stride``,
    ``layout.data_offset`` and ``data``).

    Parameters
    ----------
    msg : Float64MultiArray-like
        A message in the block layout.

    Returns
    -------
    times : numpy.ndarray, shape (n,)
        Sample times in s (owned copy).
    values : numpy.ndarray, shape (n, C)
        Channel values, C-contiguous owned copy.
    channels : list of str
        The ``C`` channel names.

    Raises
    ------
    ValueError
        The layout does not follow the contract; the message names the field
        (e.g. ``layout.dim[0].stride``) and what is wrong.
    """
    try:
        dims = list(msg.layout.dim)
        offset = msg.layout.data_offset
        data = msg.data
    except AttributeError as exc:
        raise ValueError(f"not a Float64MultiArray block: {exc}") from None
    if len(dims) != 2:
        raise ValueError(f"layout.dim has {len(dims)} entries, expected 2 ('sample' and 'time,<channels>')")
    d0, d1 = dims
    if d0.label != SAMPLE_LABEL:
        raise ValueError(f"layout.dim[0].label is {d0.label!r}, expected {SAMPLE_LABEL!r}")
    fields = d1.label.split(",")
    if fields[0] != TIME_LABEL:
        raise ValueError(f"layout.dim[1].label is {d1.label!r}, expected it to start with {TIME_LABEL!r}")
    channels = fields[1:]
    width = len(fields)
    for i, ch in enumerate(channels):
        if not ch or ch != ch.strip():
            raise ValueError(f"layout.dim[1].label {d1.label!r}: channel {i + 1} name {ch!r} is empty or padded")
    if len(set(channels)) != len(channels):
        raise ValueError(f"layout.dim[1].label {d1.label!r} contains duplicate channel names")
    if d1.size != width:
        raise ValueError(f"layout.dim[1].size is {d1.size} but its label names {width} columns")
    if d1.stride != width:
        raise ValueError(f"layout.dim[1].stride is {d1.stride}, expected {width} (= size)")
    n = int(d0.size)
    if d0.stride != n * width:
        raise ValueError(f"layout.dim[0].stride is {d0.stride}, expected size*{width} = {n * width}")
    if offset != 0:
        raise ValueError(f"layout.data_offset is {offset}, expected 0")
    vec = _as_float_vector(data)
    if vec.shape[0] != n * width:
        raise ValueError(f"data has {vec.shape[0]} elements, layout says {n} samples x {width} columns = {n * width}")
    mat = vec.reshape(n, width)
    times = np.array(mat[:, 0], dtype=np.float64)
    if not np.all(np.isfinite(times)):
        raise ValueError("data column 0 (time) contains NaN or Inf")
    values = np.array(mat[:, 1:], dtype=np.float64, order="C")
    return times, values, channels


# --------------------------------------------------------------------------- rosbags side


@functools.lru_cache(maxsize=1)
def rosbags_typestore():
    """Return the (cached) rosbags typestore for ROS 2 Jazzy.

    Returns
    -------
    rosbags.typesys.store.Typestore
    """
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def encode_block_rosbags(times: Any, values: Any, channels: Sequence[str], *, typestore=None):
    """Build a rosbags ``std_msgs/msg/Float64MultiArray`` message object in the block layout.

    Parameters
    ----------
    times, values, channels
        As for :func:`encode_block`.
    typestore : rosbags Typestore, optional
        Defaults to :func:`rosbags_typestore` (``ROS2_JAZZY``).

    Returns
    -------
    rosbags message object
        Serialize with ``typestore.serialize_cdr(msg, BLOCK_MSGTYPE)`` or use
        :func:`serialize_block`.
    """
    ts = typestore or rosbags_typestore()
    mat, names = _block_matrix(times, values, channels)
    n, width = mat.shape
    dim_t = ts.types["std_msgs/msg/MultiArrayDimension"]
    layout_t = ts.types["std_msgs/msg/MultiArrayLayout"]
    msg_t = ts.types[BLOCK_MSGTYPE]
    layout = layout_t(
        dim=[
            dim_t(label=SAMPLE_LABEL, size=n, stride=n * width),
            dim_t(label=_time_label(names), size=width, stride=width),
        ],
        data_offset=0,
    )
    return msg_t(layout=layout, data=mat.reshape(-1))


def serialize_block(times: Any, values: Any, channels: Sequence[str], *, typestore=None) -> bytes:
    """Encode a block straight to CDR bytes (what a bag stores), without rclpy.

    Parameters
    ----------
    times, values, channels
        As for :func:`encode_block`.
    typestore : rosbags Typestore, optional
        Defaults to :func:`rosbags_typestore`.

    Returns
    -------
    bytes
        Little-endian CDR serialization of the ``Float64MultiArray``.
    """
    ts = typestore or rosbags_typestore()
    msg = encode_block_rosbags(times, values, channels, typestore=ts)
    return bytes(ts.serialize_cdr(msg, BLOCK_MSGTYPE))


def deserialize_block(raw: bytes | memoryview, *, typestore=None) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Decode CDR bytes of a block (as stored in a bag) into ``(times, values, channels)``.

    Parameters
    ----------
    raw : bytes or memoryview
        CDR serialization of a ``std_msgs/msg/Float64MultiArray``.
    typestore : rosbags Typestore, optional
        Defaults to :func:`rosbags_typestore`.

    Returns
    -------
    tuple
        As :func:`decode_block`.

    Raises
    ------
    ValueError
        The bytes are not a valid CDR ``Float64MultiArray`` or the layout is
        inconsistent.
    """
    ts = typestore or rosbags_typestore()
    try:
        msg = ts.deserialize_cdr(raw, BLOCK_MSGTYPE)
    except Exception as exc:  # rosbags raises assorted errors on malformed CDR
        raise ValueError(f"cannot deserialize Float64MultiArray CDR ({len(raw)} bytes): {exc}") from None
    return decode_block(msg)
