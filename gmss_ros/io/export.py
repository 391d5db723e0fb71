"""``gmss export``: a run's block topics as one message per sample, in event time, for Foxglove and PlotJuggler.

Why
---
The pipeline's block topics (``std_msgs/Float64MultiArray``, 100 samples x C channels,
:mod:`gmss_ros.io.blocks`) cannot be plotted as time series by Foxglove or PlotJuggler:
a plot panel picks ``data[k]``, one point per message, at recording time.  This module
rewrites a recording (a ``gmss demo`` run directory, a force bag or any rosbag2/MCAP with
these topics) into one MCAP file whose messages a plot panel takes by field name.

What the exported MCAP holds
----------------------------
Every message is ROS 2 CDR with a ``ros2msg`` schema embedded in the file (MCAP profile
``ros2``): Foxglove, PlotJuggler, ``mcap_ros2`` and ``rosbags`` decode it from the file
alone, no package or ``.msg`` to install.  The types are generated per topic:

* **Block topics** (``/lv/modal_force``, ``/lv/force``, ``/sc/acceleration``,
  ``/sc/interface_force``, ``/sc/member_load``): one message per sample, type
  ``gmss_ros_export/msg/<Topic>`` = ``std_msgs/Header header`` + one ``float64`` per
  channel, named after the channel (``n1_d1``, ``leg6_axial``; a name that is not a valid
  ROS field name is lower-cased and cleaned, ``R1`` -> ``r1``; the mapping is in the
  ``gmss_export`` metadata record).  Values are the recorded float64s, bit for bit.
* ``/gmss/bounds``: the running GMSS bounds as published, one message each, stamped at
  the stream time they cover (their own column 0): fields ``<dof>_transient``,
  ``<dof>_eq31``, ``<dof>_eq32`` and their negatives ``<dof>_eq31_lower``,
  ``<dof>_eq32_lower`` (m/s^2), so a plot shows ± bound lines beside the acceleration.
* ``/gmss/bounds_final``: the last ``/gmss/bounds`` twice, at the first and at the last
  response sample: a horizontal line over the whole event.
* ``/gmss/envelope``: the running SRS envelopes, ``float64[] frequency_hz`` and one
  ``float64[] <dof>`` per output DOF (m/s^2): a Foxglove plot with the x axis
  "path (current)" on ``frequency_hz`` draws the envelope at the playback time.
* ``/gmss/summary`` and ``/diagnostics``: the recorded ``diagnostic_msgs/DiagnosticArray``
  bytes with only ``header.stamp`` rewritten (Foxglove's Diagnostics panels), and
  ``/gmss/table1``: the summary's numbers per DOF (``<dof>_transient_g``,
  ``<dof>_bound_g``, ``<dof>_ratio``, ``<dof>_level``) as plottable fields.
* ``/lv/event_info``, ``/player/status``: the recorded ``std_msgs/String`` bytes.

Time
----
For every message ``log_time == publish_time == header.stamp`` (when the type has a
header) == event time in ns: a sample at event time t (s) is stamped ``round(t * 1e9)``
(plus a whole number of seconds when the event starts before t = 0, the rule of
:mod:`gmss_ros.io.bag`; the offset is in the metadata).  Messages that carry no event time
of their own (``/gmss/envelope``, ``/gmss/summary``, ``/diagnostics``, strings) are stamped
at the newest response sample (``/sc/*``) recorded before them (receive-time order of the
recording), or at the first sample if none was; that is when in the event the pipeline had
got when it published them.

The file is written with the ``mcap`` writer, its chunk, data-section and summary CRCs filled
(:mod:`gmss_ros.io.mcap_crc`), to a
temporary name and renamed into place, so a failed export leaves nothing behind.
"""
from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from gmss_ros._paths import package_data

__all__ = [
    "BLOCK_TOPICS",
    "UNITS",
    "MSG_PACKAGE",
    "ExportResult",
    "export_recording",
    "field_name",
    "field_names",
    "message_schema",
    "message_definition",
    "sample_messages",
    "array_message",
    "restamp",
    "decode_envelope",
    "bound_columns",
    "summary_numbers",
    "foxglove_layout",
    "layout_path",
]

#: The block topics exported one message per sample (topic -> type name in the export).
BLOCK_TOPICS: dict[str, str] = {
    "/lv/modal_force": "LvModalForce",
    "/lv/force": "LvForce",
    "/sc/acceleration": "ScAcceleration",
    "/sc/interface_force": "ScInterfaceForce",
    "/sc/member_load": "ScMemberLoad",
}
_RESPONSE_TOPICS = ("/sc/acceleration", "/sc/interface_force", "/sc/member_load")
#: Unit of each exported topic's values (in the generated types' comments).
UNITS = {"/lv/modal_force": "N (modal)", "/lv/force": "N", "/sc/acceleration": "m/s^2",
          "/sc/interface_force": "N", "/sc/member_load": "N or N m (per member)", "/gmss/bounds": "m/s^2",
          "/gmss/bounds_final": "m/s^2", "/gmss/envelope": "m/s^2 (frequency_hz in Hz)", "/gmss/table1": "g"}
#: Package of the generated per-sample message types (``gmss_ros_export/msg/<Type>``).
MSG_PACKAGE = "gmss_ros_export"
_NS = 1_000_000_000
_FIELD = re.compile(r"^[a-z][a-z0-9]*(_[a-z0-9]+)*$")
_TIME_DEF = "int32 sec\nuint32 nanosec\n"
_HEADER_DEF = "builtin_interfaces/Time stamp\nstring frame_id\n"
_SEP = "=" * 80 + "\n"
_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little endian


def layout_path() -> Path:
    """The shipped Foxglove layout of the Galileo example (``gmss_ros/data/foxglove_galileo.json``)."""
    return package_data("foxglove_galileo.json")


# ============================================================== names and schemas
def field_name(channel: str) -> str:
    """A valid ROS 2 field name for a channel label (``"n1_d1"`` stays, ``"R1"`` -> ``"r1"``, ``"a.b"`` -> ``"a_b"``).

    ROS 2 field names are lower case letters, digits and single underscores, starting with a
    letter and not ending with an underscore.
    """
    s = re.sub(r"[^a-z0-9]+", "_", channel.lower()).strip("_")
    s = re.sub(r"_+", "_", s)
    if not s or not s[0].isalpha():
        s = "c_" + s if s else "c"
    return s


def field_names(channels: Sequence[str], where: str) -> list[str]:
    """:func:`field_name` of each channel; ``ValueError`` naming ``where`` when two become the same field."""
    out = [field_name(c) for c in channels]
    seen: dict[str, str] = {}
    for c, f in zip(channels, out):
        if f in seen or f == "header":
            other = seen.get(f, "the header field")
            raise ValueError(f"{where}: channels {other!r} and {c!r} both become the field name {f!r}; rename one")
        seen[f] = c
    assert all(_FIELD.match(f) for f in out), out
    return out


def message_schema(comment: str, body: str) -> bytes:
    """A ros2msg schema text: the type's own fields, then its dependencies (rosbag2's layout)."""
    return (f"# {comment}\nstd_msgs/Header header\n{body}" + _SEP + "MSG: std_msgs/Header\n" + _HEADER_DEF
            + _SEP + "MSG: builtin_interfaces/Time\n" + _TIME_DEF).encode()


# ============================================================== CDR encoding
def sample_messages(stamps_ns: np.ndarray, values: np.ndarray) -> list[bytes]:
    """CDR of ``Header header; float64 f_1 .. f_C`` for each row (vectorised; empty frame_id).

    Layout after the 4-byte encapsulation: sec (int32) @0, nanosec (uint32) @4, frame_id
    length (uint32 = 1) @8, NUL + 3 padding bytes @12, the C float64 @16 (8-aligned).
    """
    n, c = values.shape
    dt = np.dtype([("enc", "u1", 4), ("sec", "<i4"), ("nsec", "<u4"), ("slen", "<u4"), ("s", "u1", 4),
                   ("v", "<f8", (c,))])
    rec = np.zeros(n, dtype=dt)
    rec["enc"] = np.frombuffer(_ENCAPSULATION, dtype=np.uint8)
    sec, nsec = np.divmod(stamps_ns, _NS)
    rec["sec"] = sec
    rec["nsec"] = nsec
    rec["slen"] = 1
    rec["v"] = values
    raw = rec.tobytes()
    size = dt.itemsize
    return [raw[k * size:(k + 1) * size] for k in range(n)]


def array_message(stamp_ns: int, arrays: Sequence[np.ndarray]) -> bytes:
    """CDR of ``Header header; float64[] a_1 .. a_K``."""
    sec, nsec = divmod(int(stamp_ns), _NS)
    body = bytearray()
    body += np.array([sec], "<i4").tobytes() + np.array([nsec, 1], "<u4").tobytes() + b"\x00"
    for a in arrays:
        while len(body) % 4:
            body += b"\x00"
        a = np.ascontiguousarray(a, dtype="<f8")
        body += np.array([a.size], "<u4").tobytes()
        if a.size:
            while len(body) % 8:
                body += b"\x00"
            body += a.tobytes()
    return _ENCAPSULATION + bytes(body)


def restamp(raw: bytes, stamp_ns: int) -> bytes:
    """CDR bytes of a message whose first field is a ``std_msgs/Header``, with ``header.stamp`` replaced."""
    sec, nsec = divmod(int(stamp_ns), _NS)
    return raw[:4] + np.array([sec], "<i4").tobytes() + np.array([nsec], "<u4").tobytes() + raw[12:]


# ============================================================== export
@dataclass
class ExportResult:
    """What :func:`export_recording` wrote.

    Attributes
    ----------
    path : Path
        The MCAP file.
    counts : dict
        Topic -> number of messages written.
    fields : dict
        Topic -> {field name: source channel label}.
    time_offset_ns : int
        Added to every event time (0 unless the event starts before t = 0).
    skipped : list of str
        Recorded topics not exported (and why).
    notices : list of str
        Integrity notices of the source (e.g. a bag without CRCs).
    """

    path: Path
    counts: dict = field(default_factory=dict)
    fields: dict = field(default_factory=dict)
    time_offset_ns: int = 0
    skipped: list = field(default_factory=list)
    notices: list = field(default_factory=list)


def _source_bag(src: Path) -> tuple[Path, Path | None]:
    """(bag path, run directory or None) of a run directory, a bag directory or an .mcap file."""
    if src.is_dir() and (src / "run.json").is_file():
        try:
            info = json.loads((src / "run.json").read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{src / 'run.json'}: not valid JSON ({exc})") from None
        rec = src / str(info.get("record", "record")) if isinstance(info, dict) else src / "record"
        if not rec.exists():
            raise ValueError(f"{src}: run directory without its recording {rec.name}/")
        return rec, src
    if not src.exists():
        raise FileNotFoundError(f"{src}: not found (expected a 'gmss demo' run directory, a bag directory or .mcap)")
    return src, None


def export_recording(src: str | os.PathLike, out: str | os.PathLike, *, overwrite: bool = False) -> ExportResult:
    """Export a recording as one message per sample in event time (module docstring).

    Parameters
    ----------
    src : path-like
        A ``gmss demo`` run directory (its ``record/``), a rosbag2 bag directory or an
        ``.mcap`` file holding block topics.
    out : path-like
        The MCAP file to write (``.mcap``).
    overwrite : bool
        Replace an existing ``out``.

    Returns
    -------
    ExportResult

    Raises
    ------
    ValueError
        The source is not readable or fails its CRCs, holds no block topic, or a block is
        malformed (the message names the file, topic and message).
    """
    from gmss_ros.io.bag import open_reader
    from gmss_ros.io.blocks import deserialize_block, rosbags_typestore
    from gmss_ros.io.force_bag_rules import value_problem

    src = Path(src)
    out = Path(out)
    if out.suffix != ".mcap":
        raise ValueError(f"{out}: the export is an MCAP file: give a name ending in .mcap")
    if out.exists() and not overwrite:
        raise ValueError(f"{out}: exists (pass --overwrite to replace it)")
    if out.exists() and not out.is_file():
        raise ValueError(f"{out}: exists and is not a file")
    bag, _run = _source_bag(src)
    reader, notice = open_reader(bag)
    ts = rosbags_typestore()
    res = ExportResult(path=out, notices=[notice] if notice else [])
    blocks: dict[str, list] = {}
    others: dict[str, list] = {}
    try:
        conns = list(reader.connections)
        for c in conns:
            if c.topic in BLOCK_TOPICS or c.topic in ("/gmss/bounds", "/gmss/envelope"):
                if c.msgtype != "std_msgs/msg/Float64MultiArray":
                    res.skipped.append(f"{c.topic} ({c.msgtype}, expected std_msgs/msg/Float64MultiArray)")
            elif c.topic in ("/gmss/summary", "/diagnostics"):
                if c.msgtype != "diagnostic_msgs/msg/DiagnosticArray":
                    res.skipped.append(f"{c.topic} ({c.msgtype}, expected diagnostic_msgs/msg/DiagnosticArray)")
            elif c.topic in ("/lv/event_info", "/player/status"):
                if c.msgtype != "std_msgs/msg/String":
                    res.skipped.append(f"{c.topic} ({c.msgtype}, expected std_msgs/msg/String)")
            else:
                res.skipped.append(f"{c.topic} ({c.msgtype}: not part of the export)")
        skipped = {s.split(" ")[0] for s in res.skipped}
        counters: dict[str, int] = {}
        for conn, stamp, raw in reader.messages():
            topic = conn.topic
            if topic in skipped:
                continue
            k = counters.get(topic, 0)
            counters[topic] = k + 1
            if conn.msgtype == "std_msgs/msg/Float64MultiArray":
                if topic == "/gmss/envelope":
                    others.setdefault(topic, []).append((int(stamp), decode_envelope(bag, topic, k, raw, ts)))
                    continue
                try:
                    t, v, ch = deserialize_block(raw, typestore=ts)
                except ValueError as exc:
                    raise ValueError(f"{bag}: {topic} message {k} (log time {stamp} ns): {exc}") from None
                if topic in BLOCK_TOPICS:  # the force-bag rule's values, as the nodes check every block topic
                    problem = value_problem(t, v, ch)
                    if problem is not None:
                        raise ValueError(f"{bag}: {topic} message {k}: {problem}")
                blocks.setdefault(topic, []).append((int(stamp), t, v, list(ch), k))
            else:
                others.setdefault(topic, []).append((int(stamp), bytes(raw)))
    finally:
        reader.close()
    data_topics = [t for t in blocks if t in BLOCK_TOPICS]
    if not data_topics:
        raise ValueError(f"{bag}: no block topic to export (expected some of {', '.join(BLOCK_TOPICS)})")
    return _write(bag, out, blocks, others, res)


def decode_envelope(bag: Path, topic: str, k: int, raw: bytes, ts) -> tuple[np.ndarray, list[str]]:
    """(frequencies x (1 + labels) matrix, labels) of a ``/gmss/envelope`` message ``k`` (CDR ``raw``, rosbags
    typestore ``ts``); ``ValueError`` naming ``bag``/``topic`` for another layout."""
    msg = ts.deserialize_cdr(raw, "std_msgs/msg/Float64MultiArray")
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != "frequency" or not dims[1].label.startswith("frequency_hz"):
        raise ValueError(f"{bag}: {topic} message {k}: not an SRS envelope layout (dims 'frequency' x "
                         "'frequency_hz,<labels>')")
    f, c = int(dims[0].size), int(dims[1].size)
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size != f * c:
        raise ValueError(f"{bag}: {topic} message {k}: {data.size} values, layout says {f} x {c}")
    labels = dims[1].label.split(",")[1:]
    if len(labels) != c - 1:
        raise ValueError(f"{bag}: {topic} message {k}: {len(labels)} labels for {c - 1} columns")
    return data.reshape(f, c), labels


def _write(bag: Path, out: Path, blocks: dict, others: dict, res: ExportResult) -> ExportResult:
    from mcap.writer import CompressionType, Writer

    from gmss_ros.io.mcap_crc import add_crcs

    # the event time base: the first sample of any block topic
    t_first = min(float(b[1][0]) for lst in blocks.values() for b in lst if b[1].size)
    offset = 0 if t_first >= 0.0 else int(math.ceil(-t_first)) * _NS
    res.time_offset_ns = offset

    def ns(t: Any) -> Any:
        return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64) + offset

    # receive time -> newest response sample recorded so far (for messages without an event time)
    resp = [t for t in _RESPONSE_TOPICS if t in blocks] or [t for t in blocks if t in BLOCK_TOPICS]
    marks = sorted((b[0], float(b[1][-1])) for t in resp for b in blocks[t] if b[1].size)
    recv = np.array([m[0] for m in marks], dtype=np.int64)
    newest = np.maximum.accumulate(np.array([m[1] for m in marks])) if marks else np.zeros(0)

    def event_ns(receive_ns: int) -> int:
        k = int(np.searchsorted(recv, receive_ns, side="right")) - 1
        return int(ns(newest[k] if k >= 0 else t_first))

    t_last = max(float(b[1][-1]) for t in resp for b in blocks[t] if b[1].size)
    stream: list[tuple[int, int, bytes]] = []  # (stamp, channel key, data)
    schemas: dict[str, tuple[str, bytes]] = {}  # topic -> (schema name, schema text)
    order: list[str] = []

    def channel(topic: str, name: str, text: bytes) -> int:
        if topic not in schemas:
            schemas[topic] = (name, text)
            order.append(topic)
        return order.index(topic)

    for topic, lst in blocks.items():
        if topic not in BLOCK_TOPICS:
            continue
        chans = lst[0][3]
        for _, _, _, ch, k in lst:
            if ch != chans:
                raise ValueError(f"{bag}: {topic} message {k} has channels {ch}, message 0 has {chans}")
        names = field_names(chans, f"{bag}: {topic}")
        res.fields[topic] = dict(zip(names, chans))
        cid = channel(topic, f"{MSG_PACKAGE}/msg/{BLOCK_TOPICS[topic]}",
                      message_schema(f"gmss_ros export: one sample of {topic} ({UNITS[topic]}), event time in header.stamp",
                              "".join(f"float64 {f}\n" for f in names)))
        t = np.concatenate([b[1] for b in lst])
        v = np.concatenate([b[2] for b in lst], axis=0)
        st = ns(t)
        for s, m in zip(st.tolist(), sample_messages(st, v)):
            stream.append((s, cid, m))
    if "/gmss/bounds" in blocks:
        lst = blocks["/gmss/bounds"]
        chans = lst[0][3]
        labels, kinds = bound_columns(bag, chans)
        names = []
        cols = []
        for lab in labels:
            f = field_name(lab)
            for kind in ("transient", "eq31", "eq32"):
                names.append(f"{f}_{kind}")
                cols.append((chans.index(f"{lab}.{kind}"), 1.0))
            for kind in ("eq31", "eq32"):
                names.append(f"{f}_{kind}_lower")
                cols.append((chans.index(f"{lab}.{kind}"), -1.0))
        field_names(names, f"{bag}: /gmss/bounds")
        res.fields["/gmss/bounds"] = dict(zip(names, [f"{'-' if s < 0 else ''}{chans[c]}" for c, s in cols]))
        res.fields["/gmss/bounds_final"] = res.fields["/gmss/bounds"]
        body = "".join(f"float64 {f}\n" for f in names)
        idx = np.array([c for c, _ in cols])
        sgn = np.array([s for _, s in cols])
        t = np.concatenate([b[1] for b in lst])
        v = np.concatenate([b[2] for b in lst], axis=0)[:, idx] * sgn
        cid = channel("/gmss/bounds", f"{MSG_PACKAGE}/msg/GmssBounds",
                      message_schema("gmss_ros export: running GMSS bounds (m/s^2) at the stream time they cover", body))
        st = ns(t)
        for s, m in zip(st.tolist(), sample_messages(st, v)):
            stream.append((s, cid, m))
        cid = channel("/gmss/bounds_final", f"{MSG_PACKAGE}/msg/GmssBounds",
                      message_schema("gmss_ros export: running GMSS bounds (m/s^2) at the stream time they cover", body))
        fin = np.array([ns(t_first), ns(t_last)], dtype=np.int64)
        for s, m in zip(fin.tolist(), sample_messages(fin, np.vstack([v[-1], v[-1]]))):
            stream.append((s, cid, m))
    if "/gmss/envelope" in others:
        lst = others["/gmss/envelope"]
        labels = lst[0][1][1]
        names = field_names(labels, f"{bag}: /gmss/envelope")
        res.fields["/gmss/envelope"] = {"frequency_hz": "frequency_hz", **dict(zip(names, labels))}
        cid = channel("/gmss/envelope", f"{MSG_PACKAGE}/msg/GmssEnvelope",
                      message_schema("gmss_ros export: running SRS envelopes (Q from the bounds node), m/s^2 vs Hz",
                              "float64[] frequency_hz\n" + "".join(f"float64[] {f}\n" for f in names)))
        for stamp, (mat, labs) in lst:
            if labs != labels:
                continue
            stream.append((event_ns(stamp), cid, array_message(event_ns(stamp), list(mat.T))))
    if "/gmss/summary" in others:
        rows = [(stamp, summary_numbers(raw)) for stamp, raw in others["/gmss/summary"]]
        labels = next((list(r) for _, r in rows if r), [])
        if labels:
            names, keys = [], []
            for lab in labels:
                for key in ("transient_g", "bound_g", "ratio", "level"):
                    names.append(f"{field_name(lab)}_{key}")
                    keys.append((lab, key))
            field_names(names, f"{bag}: /gmss/table1")
            res.fields["/gmss/table1"] = {n: f"{lab}.{key}" for n, (lab, key) in zip(names, keys)}
            cid = channel("/gmss/table1", f"{MSG_PACKAGE}/msg/GmssTable1",
                          message_schema("gmss_ros export: Table 1 of /gmss/summary per output DOF (g; level 0 OK, 1 WARN, "
                                  "2 ERROR)", "".join(f"float64 {f}\n" for f in names)))
            for stamp, r in rows:
                if not r:
                    continue
                v = np.array([[r.get(lab, {}).get(key, math.nan) for lab, key in keys]])
                s = np.array([event_ns(stamp)], dtype=np.int64)
                stream.append((int(s[0]), cid, sample_messages(s, v)[0]))
    diag_def = None
    for topic in ("/gmss/summary", "/diagnostics"):
        if topic in others:
            if diag_def is None:
                diag_def = message_definition("diagnostic_msgs/msg/DiagnosticArray")
            cid = channel(topic, "diagnostic_msgs/msg/DiagnosticArray", diag_def)
            for stamp, raw in others[topic]:
                s = event_ns(stamp)
                stream.append((s, cid, restamp(raw, s)))
    for topic in ("/lv/event_info", "/player/status"):
        if topic in others:
            cid = channel(topic, "std_msgs/msg/String", b"string data\n")
            for stamp, raw in others[topic]:
                stream.append((event_ns(stamp), cid, raw))

    stream.sort(key=lambda m: (m[0], m[1]))
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(tmp, "wb") as fh:
            w = Writer(fh, compression=CompressionType.ZSTD, enable_crcs=True, use_chunking=True)
            w.start(profile="ros2", library="gmss_ros export")
            ids = []
            sids: dict[tuple[str, bytes], int] = {}
            for topic in order:
                name, text = schemas[topic]
                if (name, text) not in sids:
                    sids[(name, text)] = w.register_schema(name=name, encoding="ros2msg", data=text)
                ids.append(w.register_channel(topic=topic, message_encoding="cdr", schema_id=sids[(name, text)],
                                              metadata={"units": UNITS.get(topic, "")}))
            seq = [0] * len(order)
            for stamp, cid, data in stream:
                w.add_message(channel_id=ids[cid], log_time=stamp, data=data, publish_time=stamp,
                              sequence=seq[cid])
                seq[cid] += 1
            w.add_metadata("gmss_export", {
                "source": str(bag),
                "time": "log_time = publish_time = header.stamp = event time (ns) + time_offset_ns",
                "time_offset_ns": str(offset),
                "first_sample_s": repr(t_first),
                "fields": json.dumps(res.fields),
            })
            w.finish()
        add_crcs(tmp)  # the data-section and summary CRCs too (mcap's writer leaves them 0), as every file we write
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    for topic, cid in zip(order, range(len(order))):
        res.counts[topic] = seq[cid]
    return res


def bound_columns(bag: Path, chans: Sequence[str]) -> tuple[list[str], list[str]]:
    """(labels, kinds) of ``/gmss/bounds`` channels ``<label>.transient/.eq31/.eq32``; ``ValueError`` naming ``bag``
    when one is missing or foreign."""
    labels: list[str] = []
    for c in chans:
        lab, _, kind = c.rpartition(".")
        if kind not in ("transient", "eq31", "eq32") or not lab:
            raise ValueError(f"{bag}: /gmss/bounds channel {c!r} is not <label>.transient/.eq31/.eq32")
        if lab not in labels:
            labels.append(lab)
    for lab in labels:
        for kind in ("transient", "eq31", "eq32"):
            if f"{lab}.{kind}" not in chans:
                raise ValueError(f"{bag}: /gmss/bounds has no channel {lab}.{kind}")
    return labels, ["transient", "eq31", "eq32"]


def summary_numbers(raw: bytes) -> dict[str, dict[str, float]]:
    """label -> {transient_g, bound_g, ratio, level} of a /gmss/summary message (NaN where not a number)."""
    from gmss_ros.io.blocks import rosbags_typestore

    msg = rosbags_typestore().deserialize_cdr(raw, "diagnostic_msgs/msg/DiagnosticArray")
    out: dict[str, dict[str, float]] = {}
    for st in msg.status:
        kv = {x.key: x.value for x in st.values}
        if "transient_g" not in kv:
            continue
        row = {}
        for key in ("transient_g", "bound_g", "ratio"):
            try:
                row[key] = float(kv.get(key, "nan"))
            except ValueError:
                row[key] = math.nan
        lev = st.level
        row["level"] = float(lev if isinstance(lev, int) else int.from_bytes(bytes(lev), "little"))
        out[kv.get("label", st.name)] = row
    return out


def message_definition(msgtype: str) -> bytes:
    """The ros2msg schema text of a standard type (rosbags' generator, as in rosbag2 recordings)."""
    from gmss_ros.io.blocks import rosbags_typestore

    text, _ = rosbags_typestore().generate_msgdef(msgtype, ros_version=2)
    return text.encode()


# ============================================================== Foxglove layout
def foxglove_layout(acc_fields: Iterable[str], *, title: str = "gmss_ros") -> dict:
    """A Foxglove layout for an export: acceleration ± final bounds per DOF, envelope, Table 1, diagnostics.

    Parameters
    ----------
    acc_fields : iterable of str
        The ``/sc/acceleration`` fields to plot (e.g. ``n1_d1``, ``n2_d1``, ``n3_d1``); one
        plot panel each, with the final Eq. 31 bound lines.
    """
    acc_fields = list(acc_fields)
    cfg: dict[str, Any] = {}
    plots = []
    for k, f in enumerate(acc_fields):
        pid = f"Plot!acc{k}"
        cfg[pid] = {
            "title": f"{f}: SC acceleration vs GMSS bound (m/s^2)",
            "paths": [
                {"value": f"/sc/acceleration.{f}", "enabled": True, "timestampMethod": "headerStamp",
                 "label": f"{f} transient", "color": "#1f77b4"},
                {"value": f"/gmss/bounds_final.{f}_eq31", "enabled": True, "timestampMethod": "headerStamp",
                 "label": "+ bound (Eq. 31)", "color": "#d62728"},
                {"value": f"/gmss/bounds_final.{f}_eq31_lower", "enabled": True, "timestampMethod": "headerStamp",
                 "label": "- bound (Eq. 31)", "color": "#d62728"},
                {"value": f"/gmss/bounds.{f}_eq31", "enabled": False, "timestampMethod": "headerStamp",
                 "label": "running bound", "color": "#ff9896"},
            ],
            "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "floating",
            "showPlotValuesInLegend": False, "isSynced": True, "xAxisVal": "timestamp", "sidebarDimension": 240,
        }
        plots.append(pid)
    cfg["Plot!envelope"] = {
        "title": "SRS envelope (Q = 10), m/s^2 vs Hz",
        "paths": [{"value": f"/gmss/envelope.{f}[:]", "enabled": True, "timestampMethod": "headerStamp",
                   "label": f} for f in acc_fields],
        "xAxisVal": "currentCustom",
        "xAxisPath": {"value": "/gmss/envelope.frequency_hz[:]", "enabled": True},
        "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "floating",
        "isSynced": False, "sidebarDimension": 240,
    }
    cfg["Plot!inputs"] = {
        "title": "LV modal forces (rigid modes), N",
        "paths": [{"value": f"/lv/modal_force.r{k}", "enabled": True, "timestampMethod": "headerStamp"}
                  for k in (1, 2, 3)],
        "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "floating",
        "isSynced": True, "xAxisVal": "timestamp", "sidebarDimension": 240,
    }
    cfg["Table!table1"] = {"title": "Table 1 (g)", "topicPath": "/gmss/table1"}
    cfg["DiagnosticSummary!summary"] = {"title": "Table 1 status (/gmss/summary)", "topicToRender": "/gmss/summary",
                                        "pinnedIds": [], "hardwareIdFilter": "", "sortByLevel": False}
    cfg["DiagnosticSummary!diagnostics"] = {"title": "Stream health (/diagnostics)", "topicToRender": "/diagnostics",
                                            "pinnedIds": [], "hardwareIdFilter": "", "sortByLevel": True}

    def split(ids: list, direction: str) -> Any:
        if len(ids) == 1:
            return ids[0]
        half = len(ids) // 2
        return {"first": split(ids[:half], direction), "second": split(ids[half:], direction),
                "direction": direction, "splitPercentage": 100.0 * half / len(ids)}

    right = split(["Plot!envelope", "Plot!inputs", "Table!table1", "DiagnosticSummary!summary",
                   "DiagnosticSummary!diagnostics"], "column")
    left = split(plots, "column") if plots else None
    tree = right if left is None else {"first": left, "second": right, "direction": "row", "splitPercentage": 55}
    return {"configById": cfg, "globalVariables": {}, "userNodes": {}, "linkedGlobalVariables": [],
            "playbackConfig": {"speed": 1.0}, "layout": tree}
