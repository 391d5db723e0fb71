"""Encode and decode the sample blocks carried on every gmss_ros block topic.

A *block* is ``n`` consecutive samples of ``C`` named channels together with the
sample times.  On the wire (and in bags) a block is a
``std_msgs/msg/Float64MultiArray`` laid out as follows (the contract between player, coupling,
bounds and bags):

- ``layout.dim[0]``: ``label="sample"``, ``size=n``, ``stride=n*(C+1)``
- ``layout.dim[1]``: ``label="time,<ch_1>,...,<ch_C>"``, ``size=C+1``, ``stride=C+1``
- ``layout.data_offset = 0``
- ``data``: row-major ``(n, C+1)``; column 0 is the sample time in seconds (event
  time base of the source record), columns ``1..C`` the channels in SI units.

This module is the only place that builds or parses these messages.  Two message
flavours are supported:

- rclpy messages (``std_msgs.msg.Float64MultiArray``): :func:`encode_block` /
  :func:`decode_block`;
- serialized CDR bytes, built and parsed directly (no rclpy, no rosbags) for the
  hot paths of the nodes: :func:`encode_block_cdr` (publish the bytes with
  ``publisher.publish(raw)``) / :func:`decode_block_cdr` (for subscriptions
  created with ``raw=True``);
- rosbags message objects (typestore ``ROS2_JAZZY``) for writing and reading bags
  without rclpy: :func:`encode_block_rosbags`, :func:`serialize_block`,
  :func:`deserialize_block`.

:func:`decode_block` accepts either flavour, and also the plain-Python objects
produced by ``mcap_ros2`` (whose ``data`` is a list).
"""
from __future__ import annotations

import array
import functools
import math
import struct
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

__all__ = [
    "BLOCK_MSGTYPE",
    "SAMPLE_LABEL",
    "TIME_LABEL",
    "validate_channels",
    "encode_block",
    "decode_block",
    "encode_block_cdr",
    "decode_block_cdr",
    "encode_block_rosbags",
    "cdr_label_bytes",
    "cdr_sample_count",
    "cdr_first_time",
    "split_block_cdr",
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
        Channel names; each non-empty, without commas, NUL characters or
        surrounding whitespace, all distinct.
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
        Wrong count, empty/duplicate names, or names containing ``","`` or NUL.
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
        if "\x00" in ch:
            raise ValueError(f"{name}[{i}]={ch!r} contains a NUL character (CDR strings end at NUL)")
    if len(set(out)) != len(out):
        dup = sorted({c for c in out if out.count(c) > 1})
        raise ValueError(f"{name} contains duplicate names {dup}")
    return out


# --------------------------------------------------------------------------- channel / label caches

#: Entries kept by the channel-list and label caches (one per distinct channel list in use).
_CACHE_SIZE = 256
#: Labels longer than this (characters) are parsed without caching (bounds the cache memory).
_MAX_CACHED_LABEL = 1 << 16


class _ChannelSpec(NamedTuple):
    """Everything derived from a validated channel list, computed once per list."""

    names: tuple[str, ...]
    label: str  # "time,<ch_1>,...,<ch_C>"
    width: int  # C + 1
    cdr_header: bytes  # CDR bytes before the first double, with n-dependent fields zero
    count_offset: int  # offset of the ``data`` sequence length in ``cdr_header``


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _channel_spec(names: tuple[str, ...]) -> _ChannelSpec:
    """Validate ``names`` (count already checked) and build the cached label and CDR header."""
    validate_channels(names, len(names))
    label = _time_label(names)
    width = len(names) + 1
    try:
        label_bytes = label.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise ValueError(f"channels cannot be encoded as UTF-8 for the layout label: {exc}") from None
    # XCDR1 little-endian; alignment is relative to the end of the 4-byte encapsulation header.
    out = bytearray(_CDR_LE_HEADER)

    def align(k: int) -> None:
        out.extend(b"\x00" * (-(len(out) - 4) % k))

    def u32(x: int) -> None:
        align(4)
        out.extend(_U32_LE.pack(x))

    def string(b: bytes) -> None:
        u32(len(b) + 1)
        out.extend(b)
        out.append(0)

    u32(2)  # layout.dim length
    string(SAMPLE_LABEL.encode("ascii"))  # dim[0].label
    u32(0)  # dim[0].size   (n, patched per block at _DIM0_SIZE_OFFSET)
    u32(0)  # dim[0].stride (n*width, patched per block)
    string(label_bytes)  # dim[1].label
    u32(width)  # dim[1].size
    u32(width)  # dim[1].stride
    u32(0)  # layout.data_offset
    count_offset = len(out)
    u32(0)  # data length (n*width, patched per block)
    align(8)  # float64 alignment; Fast CDR pads here even when the sequence is empty
    return _ChannelSpec(names, label, width, bytes(out), count_offset)


def _spec_for(channels: Sequence[str], n_columns: int) -> _ChannelSpec:
    """:func:`validate_channels` through the per-channel-list cache (same errors)."""
    if isinstance(channels, (str, bytes)):
        validate_channels(channels, n_columns)  # raises the documented TypeError
    key = tuple(channels)
    if len(key) != n_columns:
        validate_channels(key, n_columns)  # raises the documented count error
    try:
        return _channel_spec(key)
    except TypeError:
        if any(not isinstance(c, str) for c in key):  # unhashable or non-str entries
            validate_channels(key, n_columns)  # raises the documented TypeError
        raise


def _check_block(times: Any, values: Any, channels: Sequence[str]) -> tuple[np.ndarray, np.ndarray, _ChannelSpec]:
    """Validate ``times``/``values``/``channels`` (shared by every encoder, same checks and messages)."""
    t = np.asarray(times, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"times must be 1-D (n,), got shape {t.shape}")
    if v.ndim != 2:
        raise ValueError(f"values must be 2-D (n, C), got shape {v.shape}")
    if v.shape[0] != t.shape[0]:
        raise ValueError(f"values has {v.shape[0]} rows but times has {t.shape[0]} samples")
    if not np.isfinite(t).all():
        raise ValueError("times contains NaN or Inf")
    spec = _spec_for(channels, v.shape[1])
    return t, v, spec


def _block_matrix(times: Any, values: Any, channels: Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """Validate ``times``/``values``/``channels`` and stack them to ``(n, C+1)`` C-contiguous float64."""
    t, v, spec = _check_block(times, values, channels)
    mat = np.empty((t.shape[0], v.shape[1] + 1), dtype=np.float64)
    mat[:, 0] = t
    mat[:, 1:] = v
    return mat, list(spec.names)


def _time_label(channels: Sequence[str]) -> str:
    return ",".join([TIME_LABEL, *channels])


def _parse_label_uncached(label: str) -> tuple[str, ...]:
    fields = label.split(",")
    if fields[0] != TIME_LABEL:
        raise ValueError(f"layout.dim[1].label is {label!r}, expected it to start with {TIME_LABEL!r}")
    channels = fields[1:]
    for i, ch in enumerate(channels):
        if not ch or ch != ch.strip():
            raise ValueError(f"layout.dim[1].label {label!r}: channel {i + 1} name {ch!r} is empty or padded")
    if len(set(channels)) != len(channels):
        raise ValueError(f"layout.dim[1].label {label!r} contains duplicate channel names")
    return tuple(channels)


_parse_label_cached = functools.lru_cache(maxsize=_CACHE_SIZE)(_parse_label_uncached)


def _parse_label(label: Any) -> tuple[str, ...]:
    """Channel names of a ``layout.dim[1].label`` (cached: the label repeats on every block)."""
    if not isinstance(label, str):
        raise ValueError(f"layout.dim[1].label must be a str, got {type(label).__name__}")
    if len(label) > _MAX_CACHED_LABEL:
        return _parse_label_uncached(label)
    return _parse_label_cached(label)


def _check_layout(
    label0: Any, size0: Any, stride0: Any, label1: Any, size1: Any, stride1: Any, offset: Any
) -> tuple[int, int, tuple[str, ...]]:
    """Check the two ``layout.dim`` entries and ``data_offset``; return ``(n, width, channels)``.

    Shared by :func:`decode_block` and :func:`decode_block_cdr` (same order of
    checks, same messages).
    """
    if label0 != SAMPLE_LABEL:
        raise ValueError(f"layout.dim[0].label is {label0!r}, expected {SAMPLE_LABEL!r}")
    channels = _parse_label(label1)
    width = len(channels) + 1
    if size1 != width:
        raise ValueError(f"layout.dim[1].size is {size1} but its label names {width} columns")
    if stride1 != width:
        raise ValueError(f"layout.dim[1].stride is {stride1}, expected {width} (= size)")
    n = int(size0)
    if stride0 != n * width:
        raise ValueError(f"layout.dim[0].stride is {stride0}, expected size*{width} = {n * width}")
    if offset != 0:
        raise ValueError(f"layout.data_offset is {offset}, expected 0")
    return n, width, channels


# --------------------------------------------------------------------------- rclpy messages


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
    t, v, spec = _check_block(times, values, channels)
    n, width = t.shape[0], spec.width
    mat = np.empty((n, width), dtype=np.float64)
    mat[:, 0] = t
    mat[:, 1:] = v
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=SAMPLE_LABEL, size=n, stride=n * width),
        MultiArrayDimension(label=spec.label, size=width, stride=width),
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


def _split_matrix(vec: np.ndarray, n: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """``(times, values)`` owned native-endian copies of the row-major ``(n, width)`` vector."""
    if vec.shape[0] != n * width:
        raise ValueError(f"data has {vec.shape[0]} elements, layout says {n} samples x {width} columns = {n * width}")
    mat = vec.reshape(n, width)
    times = np.array(mat[:, 0], dtype=np.float64)
    if not np.isfinite(times).all():
        raise ValueError("data column 0 (time) contains NaN or Inf")
    values = np.array(mat[:, 1:], dtype=np.float64, order="C")
    return times, values


def decode_block(msg: Any) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Parse a block message into ``(times, values, channels)``.

    Works with rclpy messages, rosbags message objects and ``mcap_ros2``
    decoded objects (anything with ``layout.dim[*].label/size/stride``,
    ``layout.data_offset`` and ``data``).  The channel list parsed from
    ``layout.dim[1].label`` is cached by label string.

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
        The ``C`` channel names (a new list on every call).

    Raises
    ------
    ValueError
        The layout does not follow the contract; the message names the field
        (e.g. ``layout.dim[0].stride``) and what is wrong.
    """
    try:
        layout = msg.layout
        dims = list(layout.dim)
        offset = layout.data_offset
        data = msg.data
    except AttributeError as exc:
        raise ValueError(f"not a Float64MultiArray block: {exc}") from None
    if len(dims) != 2:
        raise ValueError(f"layout.dim has {len(dims)} entries, expected 2 ('sample' and 'time,<channels>')")
    d0, d1 = dims
    try:
        fields = (d0.label, d0.size, d0.stride, d1.label, d1.size, d1.stride)
    except AttributeError as exc:
        raise ValueError(f"not a Float64MultiArray block: {exc}") from None
    n, width, channels = _check_layout(*fields, offset)
    times, values = _split_matrix(_as_float_vector(data), n, width)
    return times, values, list(channels)


# --------------------------------------------------------------------------- serialized CDR bytes

#: Encapsulation header of little-endian XCDR1 (``CDR_LE``, options 0) as written by rmw_fastrtps.
_CDR_LE_HEADER = b"\x00\x01\x00\x00"
_U32_LE = struct.Struct("<I")
_U32_BE = struct.Struct(">I")
_U32X2_LE = struct.Struct("<II")
#: Offset (from the start of the buffer) of ``layout.dim[0].size``; ``dim[0].stride`` follows.
_DIM0_SIZE_OFFSET = 20
#: Encapsulation identifier (first two bytes) -> (byte order, uint32 reader, float64 dtype).
_ENCAPSULATIONS = {
    b"\x00\x01": ("little", _U32_LE, np.dtype("<f8")),
    b"\x00\x00": ("big", _U32_BE, np.dtype(">f8")),
}


def encode_block_cdr(times: Any, values: Any, channels: Sequence[str]) -> bytes:
    """Serialize a block straight to CDR bytes, without building a message.

    The result is the little-endian XCDR1 serialization (encapsulation header
    ``00 01 00 00``) of exactly the message :func:`encode_block` builds, i.e.
    what ``rclpy.serialization.serialize_message(encode_block(...))`` returns,
    except that alignment padding bytes are zero (Fast CDR leaves them
    uninitialized, so rclpy's padding bytes are arbitrary).  It is also
    byte-identical to rosbags' ``serialize_cdr`` of :func:`encode_block_rosbags`
    for ``n >= 1`` (for ``n = 0`` rosbags omits the 4 trailing alignment bytes
    Fast CDR writes after the empty ``data`` length).  Publish it with
    ``publisher.publish(raw)``; write it to a bag as is.

    The header bytes (everything before ``data``) are built once per channel
    list and cached; ``times``/``values`` are copied into the buffer by numpy.

    Parameters
    ----------
    times : array_like, shape (n,)
        Sample times in s.
    values : array_like, shape (n, C)
        Channel values in SI units.
    channels : sequence of str, length C
        Channel names (see :func:`validate_channels`).

    Returns
    -------
    bytes
        ``len = header + 8*n*(C+1)`` bytes.

    Raises
    ------
    ValueError, TypeError
        As :func:`encode_block` (same checks, same messages).
    """
    t, v, spec = _check_block(times, values, channels)
    n, width = t.shape[0], spec.width
    header = spec.cdr_header
    hlen = len(header)  # == 4 (mod 8): the doubles start 8-aligned after the encapsulation header
    # 4 leading slack bytes so that the doubles are also 8-aligned in memory
    buf = np.empty(4 + hlen + 8 * n * width, dtype=np.uint8)
    out = buf[4:]
    out[:hlen] = np.frombuffer(header, dtype=np.uint8)
    _U32X2_LE.pack_into(out, _DIM0_SIZE_OFFSET, n, n * width)
    _U32_LE.pack_into(out, spec.count_offset, n * width)
    mat = out[hlen:].view(np.float64).reshape(n, width)
    mat[:, 0] = t
    mat[:, 1:] = v
    return out.tobytes()


def _cdr_error(what: str, pos: int, need: int, size: int) -> ValueError:
    return ValueError(
        f"CDR Float64MultiArray truncated: {what} needs {need} bytes at offset {pos}, buffer has {size} bytes"
    )


def decode_block_cdr(raw: bytes | bytearray | memoryview) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Parse the CDR bytes of a block directly (no rclpy, no rosbags).

    Returns the same as ``decode_block(deserialize_message(raw, Float64MultiArray))``
    with the same layout checks and messages, for the bytes a ``raw=True``
    subscription delivers or a bag stores.  Accepts XCDR1 little-endian
    (``00 01``, what every ROS 2 publisher writes) and big-endian (``00 00``)
    encapsulations.  As in Fast CDR, padding and trailing bytes are ignored
    and a string's terminating NUL is optional.  Stricter than rclpy on
    labels: invalid UTF-8 (rclpy substitutes U+FFFD) and a NUL byte inside a
    label (rclpy silently cuts the label there, which can rename the last
    channel) raise ``ValueError``.  The channel list is cached by label string.

    Parameters
    ----------
    raw : bytes, bytearray or memoryview
        CDR serialization of a ``std_msgs/msg/Float64MultiArray``.

    Returns
    -------
    times : numpy.ndarray, shape (n,)
        Sample times in s (owned, writable copy).
    values : numpy.ndarray, shape (n, C)
        Channel values: an owned, writable, C-contiguous copy (never a view
        into ``raw``; ``raw`` may be reused or freed afterwards).
    channels : list of str
        The ``C`` channel names (a new list on every call).

    Raises
    ------
    TypeError
        ``raw`` does not support the buffer protocol.
    ValueError
        Malformed bytes (too short, unknown encapsulation, truncated field,
        invalid UTF-8 or NUL inside a label) or a layout that does not follow
        the contract (same messages as :func:`decode_block`).  No other
        exception is raised for any byte content.
    """
    try:
        buf = memoryview(raw)
    except TypeError:
        raise TypeError(f"raw must be a bytes-like object, got {type(raw).__name__}") from None
    if buf.ndim != 1 or buf.format != "B":
        try:
            buf = buf.cast("B")
        except (TypeError, ValueError) as exc:
            raise TypeError(f"raw must be a contiguous bytes-like object: {exc}") from None
    try:
        return _decode_cdr(buf)
    except struct.error as exc:  # defensive: every read is bounds-checked before
        raise ValueError(f"CDR Float64MultiArray malformed ({len(buf)} bytes): {exc}") from None


def _cdr_string(b: bytes, what: str) -> str:
    """Decode the bytes of a CDR string (terminating NUL optional, as in Fast CDR)."""
    if b[-1:] == b"\x00":
        b = b[:-1]
    if b"\x00" in b:
        raise ValueError(f"CDR Float64MultiArray {what} contains a NUL byte inside the string")
    try:
        return b.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"CDR Float64MultiArray {what} is not valid UTF-8: {exc}") from None


def _decode_cdr(buf: memoryview) -> tuple[np.ndarray, np.ndarray, list[str]]:
    fields = _cdr_fields_fast(buf)
    if fields is None:
        fields = _cdr_fields(buf)
    label0, size0, stride0, label1, size1, stride1, offset, vec = fields
    n, width, channels = _check_layout(label0, size0, stride0, label1, size1, stride1, offset)
    times, values = _split_matrix(vec, n, width)
    return times, values, list(channels)


#: Fixed start of every block written by a little-endian publisher: encapsulation (options skipped),
#: dim length, "sample" string, one padding byte, dim[0].size, dim[0].stride, dim[1].label length.
_FAST_HEAD = struct.Struct("<2s2xII7sxIII")
_U32X4_LE = struct.Struct("<IIII")


def _fast_layout(buf: memoryview):
    """Layout of a well-formed little-endian block from 2 struct reads, or ``None``.

    Returns ``(size0, stride0, len1, size1, stride1, offset, count, data_pos)``; the
    ``dim[1].label`` bytes are ``buf[32:32 + len1]``.  ``None`` for anything unusual
    (other encapsulation, other ``dim`` count or ``dim[0]`` label, truncation).
    """
    size = len(buf)
    if size < 32:
        return None
    enc, n_dims, len0, label0, size0, stride0, len1 = _FAST_HEAD.unpack_from(buf, 0)
    if enc != b"\x00\x01" or n_dims != 2 or len0 != 7 or label0 != b"sample\x00":
        return None
    pos = 32 + len1
    pos += -(pos - 4) % 4
    if pos + 16 > size:
        return None
    size1, stride1, offset, count = _U32X4_LE.unpack_from(buf, pos)
    pos += 16
    if count:
        pos += -(pos - 4) % 8
        if 8 * count > size - pos:
            return None
    return size0, stride0, len1, size1, stride1, offset, count, pos


def _cdr_fields_fast(buf: memoryview):
    """Fields of a well-formed little-endian block, or ``None`` (then the general parser runs).

    ``None`` as from :func:`_fast_layout`, so that :func:`_cdr_fields` can produce the
    precise error.
    """
    lay = _fast_layout(buf)
    if lay is None:
        return None
    size0, stride0, len1, size1, stride1, offset, count, pos = lay
    vec = np.frombuffer(buf, dtype="<f8", count=count, offset=pos) if count else np.empty(0, dtype=np.float64)
    label1 = _cdr_string(bytes(buf[32 : 32 + len1]), "layout.dim[1].label")
    return SAMPLE_LABEL, size0, stride0, label1, size1, stride1, offset, vec


def cdr_label_bytes(raw: bytes | bytearray | memoryview) -> bytes | None:
    """The raw ``layout.dim[1].label`` field (with its NUL) of a well-formed little-endian block, or ``None``."""
    buf = memoryview(raw)
    lay = _fast_layout(buf)
    return None if lay is None else bytes(buf[32:32 + lay[2]])


def cdr_sample_count(raw: bytes | bytearray | memoryview) -> int | None:
    """``layout.dim[0].size`` (the samples) of a well-formed little-endian block, read from its header, or ``None``."""
    lay = _fast_layout(memoryview(raw))
    return None if lay is None else int(lay[0])


def cdr_first_time(raw: bytes | bytearray | memoryview) -> float | None:
    """The first sample time (column 0 of the first row) of a well-formed little-endian block, read without
    decoding the rest, or ``None``."""
    lay = _fast_layout(memoryview(raw))
    if lay is None or not lay[6]:
        return None
    return float(np.frombuffer(raw, dtype="<f8", count=1, offset=lay[7])[0])


def split_block_cdr(raw: bytes | bytearray | memoryview, label: bytes, width: int,
                    max_abs: float = math.inf) -> tuple[np.ndarray, np.ndarray] | None:
    """``(times, values)`` of a block known to carry exactly ``label`` and ``width`` columns, or ``None``.

    Fast path for a stream whose channel label was already checked once
    (``label`` from :func:`cdr_label_bytes` of an accepted block): the label bytes
    are compared, not parsed.  Returns ``None`` for anything else -- another label, an
    inconsistent layout, truncation, a NaN/Inf or a magnitude ``>= max_abs`` anywhere (one
    pass) -- so that the caller runs :func:`decode_block_cdr` and its checks for the precise error.  The arrays are
    owned copies, as from :func:`decode_block_cdr`.
    """
    buf = memoryview(raw)
    lay = _fast_layout(buf)
    if lay is None:
        return None
    size0, stride0, len1, size1, stride1, offset, count, pos = lay
    if len1 != len(label) or size1 != width or stride1 != width or offset != 0 or size0 == 0 \
            or stride0 != size0 * width or count != stride0:
        return None
    # compare as bytes (a memoryview compared with bytes goes item by item: ~30 us for a 700-byte label)
    if (raw[32:32 + len1] if isinstance(raw, (bytes, bytearray)) else bytes(buf[32:32 + len1])) != label:
        return None
    vec = np.frombuffer(buf, dtype="<f8", count=count, offset=pos)
    if not float(np.max(np.abs(vec))) < max_abs:  # NaN compares False, Inf is not < inf
        return None
    mat = vec.reshape(size0, width)
    return np.array(mat[:, 0]), np.array(mat[:, 1:], order="C")


def _cdr_fields(buf: memoryview):
    """General XCDR1 parser (either byte order), every read bounds-checked with a precise error."""
    size = len(buf)
    if size < 4:
        raise ValueError(f"CDR Float64MultiArray is {size} bytes, shorter than the 4-byte encapsulation header")
    enc = bytes(buf[:2])
    try:
        _, u32, f64 = _ENCAPSULATIONS[enc]
    except KeyError:
        raise ValueError(
            f"CDR encapsulation {enc.hex()} is not supported (expected 0001 = XCDR1 little-endian or 0000 big-endian)"
        ) from None
    unpack = u32.unpack_from

    def read_u32(pos: int, what: str) -> tuple[int, int]:
        pos += -(pos - 4) % 4  # alignment is relative to the end of the encapsulation header
        if pos + 4 > size:
            raise _cdr_error(what, pos, 4, size)
        return unpack(buf, pos)[0], pos + 4

    def read_string(pos: int, what: str) -> tuple[str, int]:
        length, pos = read_u32(pos, f"{what} length")
        if length > size - pos:
            raise _cdr_error(what, pos, length, size)
        return _cdr_string(bytes(buf[pos : pos + length]), what), pos + length

    n_dims, pos = read_u32(4, "layout.dim length")
    if n_dims != 2:
        raise ValueError(f"layout.dim has {n_dims} entries, expected 2 ('sample' and 'time,<channels>')")
    label0, pos = read_string(pos, "layout.dim[0].label")
    size0, pos = read_u32(pos, "layout.dim[0].size")
    stride0, pos = read_u32(pos, "layout.dim[0].stride")
    label1, pos = read_string(pos, "layout.dim[1].label")
    size1, pos = read_u32(pos, "layout.dim[1].size")
    stride1, pos = read_u32(pos, "layout.dim[1].stride")
    offset, pos = read_u32(pos, "layout.data_offset")
    count, pos = read_u32(pos, "data length")
    if count:
        pos += -(pos - 4) % 8
        if 8 * count > size - pos:
            raise _cdr_error(f"data ({count} float64)", pos, 8 * count, size)
        vec = np.frombuffer(buf, dtype=f64, count=count, offset=pos)
    else:
        vec = np.empty(0, dtype=np.float64)
    return label0, size0, stride0, label1, size1, stride1, offset, vec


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
