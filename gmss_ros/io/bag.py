"""Launch-vehicle force bags: rosbag2-compatible MCAP bags of interface forces.

A *force bag* is what ``rosbag2`` writes with the MCAP storage plugin: a
directory holding ``metadata.yaml`` and one ``<name>.mcap`` file (written here with
``rosbags.rosbag2.Writer``, format version 9, no compression).  It can be read by
``ros2 bag``/rosbag2, rosbags, ``mcap``/``mcap_ros2`` and Foxglove.

Topics
------
``/lv/modal_force`` (``std_msgs/msg/Float64MultiArray``, required)
    LV modal forces ``F_l = Phi_lJ F_J`` (N, modal), one message per block of
    samples in the layout of :mod:`gmss_ros.io.blocks`.
``/lv/force`` (``std_msgs/msg/Float64MultiArray``, optional)
    Physical forces ``F_J`` (N) at the forcing DOFs, same samples and block
    boundaries as ``/lv/modal_force``.
``/lv/event_info`` (``std_msgs/msg/String``, one message)
    JSON event metadata (see below), written first, at the log time of the first
    block; its offered QoS in the bag is reliable + transient_local (latched) so a
    rosbag2 replay latches it too.

Log times
---------
The log (and publish) time of a block is the time of its first sample in ns,
``log_time_ns = log_time_offset_ns + round(t_first * 1e9)``.  ``log_time_offset_ns``
is 0 when the record starts at ``t >= 0`` (the contract of ``DEVELOPERS.md``) and
otherwise the smallest whole number of seconds that makes every log time
non-negative (MCAP log times are unsigned); it is stored in the event metadata.
The sample times themselves (column 0 of each block) are never shifted.

Event metadata
--------------
A JSON object stored both as the ``/lv/event_info`` message and in
``metadata.yaml`` ``custom_data["gmss_ros.event_info"]`` (a bare ``.mcap`` only
has the message).  Keys: ``format`` (``"gmss_ros.event_info/1"``),
``n_samples``, ``t_start_s``, ``t_end_s``, ``sample_rate_hz`` (``null`` if the
time step is not uniform), ``block_size``, ``log_time_offset_ns``, ``topics``
(``{topic: {"channels": [...], "units": "N", "quantity": ...}}``) and every key of
the user ``metadata`` (e.g. ``source``, ``description``).

Bags are written atomically: into a hidden temporary directory next to the
target, renamed into place only when complete, removed on any failure.  ``overwrite``
replaces only a directory that is a bag (``metadata.yaml`` and the files it names,
:func:`check_replaceable_bag`), by an atomic exchange (Linux ``renameat2``).

Integrity
---------
Every ``.mcap`` written here carries chunk, data-section and summary CRCs
(:mod:`gmss_ros.io.mcap_crc`), so every byte is covered; :func:`read_force_bag`
checks them all before decoding anything and rejects a mismatch with one line
naming the file and the chunk's log-time range.  A bag written without CRCs (by
another tool) is read, with :attr:`ForceBag.integrity_notice` saying it cannot be
verified.  Validity of the event itself (uniform time base, a stored
``sample_rate_hz`` consistent with the samples, units) is the one rule of
:mod:`gmss_ros.io.force_bag_rules`.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gmss_ros.io import force_bag_rules as rules
from gmss_ros.io.blocks import BLOCK_MSGTYPE, deserialize_block, rosbags_typestore, serialize_block, validate_channels
from gmss_ros.io.mcap_crc import McapIntegrityError, add_crcs, verify_mcap

__all__ = [
    "MODAL_FORCE_TOPIC",
    "FORCE_TOPIC",
    "EVENT_INFO_TOPIC",
    "EVENT_INFO_MSGTYPE",
    "EVENT_INFO_FORMAT",
    "CUSTOM_DATA_KEY",
    "DEFAULT_BLOCK_SIZE",
    "UNIFORM_DT_RTOL",
    "BagError",
    "BagBlock",
    "ForceBag",
    "write_force_bag",
    "read_force_bag",
    "open_reader",
    "default_channels",
]

# the topic names are defined once, in gmss_ros.nodes.topics (plain strings, no ROS import)
from gmss_ros.nodes.topics import EVENT_INFO as EVENT_INFO_TOPIC  # noqa: E402
from gmss_ros.nodes.topics import FORCE as FORCE_TOPIC  # noqa: E402
from gmss_ros.nodes.topics import MODAL_FORCE as MODAL_FORCE_TOPIC  # noqa: E402
EVENT_INFO_MSGTYPE = "std_msgs/msg/String"
EVENT_INFO_FORMAT = "gmss_ros.event_info/1"
CUSTOM_DATA_KEY = "gmss_ros.event_info"
#: Samples per block when not given (0.1 s at 1 kHz).
DEFAULT_BLOCK_SIZE = 100
#: Relative tolerance on time-step variation for a record to count as uniformly sampled (the one rule:
#: :data:`gmss_ros.io.force_bag_rules.TIME_TOLERANCE`, also the nodes' ``time_tolerance``).
UNIFORM_DT_RTOL = rules.TIME_TOLERANCE

_RESERVED_KEYS = frozenset(
    {"format", "n_samples", "t_start_s", "t_end_s", "sample_rate_hz", "block_size", "log_time_offset_ns", "topics"}
)
_NS_PER_S = 1_000_000_000
# rosbag2's spelling of an infinite QoS duration.
_INFINITE = (9223372036, 854775807)


class BagError(ValueError):
    """A force bag is missing, unreadable or inconsistent (message names the path and problem)."""


@dataclass(frozen=True)
class BagBlock:
    """One block of samples as played back.

    Attributes
    ----------
    index : int
        Block number within the selection (0-based).
    start : int
        Index of the block's first sample in :attr:`ForceBag.times`.
    times : numpy.ndarray, shape (n,)
        Sample times in s.
    modal_force : numpy.ndarray, shape (n, L)
        Modal forces (N).
    physical_force : numpy.ndarray or None, shape (n, n_J)
        Physical forces (N), when the bag has ``/lv/force``.
    log_time_ns : int
        Bag log time of the first sample (ns).
    """

    index: int
    start: int
    times: np.ndarray
    modal_force: np.ndarray
    physical_force: np.ndarray | None
    log_time_ns: int

    @property
    def n_samples(self) -> int:
        """Number of samples in the block."""
        return int(self.times.shape[0])


@dataclass
class ForceBag:
    """Contents of a force bag, fully loaded and validated by :func:`read_force_bag`.

    Attributes
    ----------
    path : pathlib.Path
        The bag directory or ``.mcap`` file that was read.
    times : numpy.ndarray, shape (n,)
        Sample times in s, strictly increasing.
    modal_force : numpy.ndarray, shape (n, L)
        LV modal forces (N).
    channels : list of str
        The ``L`` modal-force channel names.
    physical_force : numpy.ndarray or None, shape (n, n_J)
        Physical forces (N) or ``None`` if the bag has no ``/lv/force``.
    physical_channels : list of str or None
        The ``n_J`` physical-force channel names.
    metadata : dict
        Event metadata (see module docstring); always has ``n_samples``,
        ``sample_rate_hz``, ``log_time_offset_ns`` and ``topics``.
    block_starts : numpy.ndarray of int
        Index of the first sample of each stored block (block boundaries as recorded).
    """

    path: Path
    times: np.ndarray
    modal_force: np.ndarray
    channels: list[str]
    physical_force: np.ndarray | None
    physical_channels: list[str] | None
    metadata: dict[str, Any]
    block_starts: np.ndarray = field(repr=False)
    #: One line saying that the bag's MCAP has no CRCs (cannot be verified); ``None`` when every byte was verified.
    integrity_notice: str | None = None

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.times.shape[0])

    @property
    def sample_rate(self) -> float | None:
        """Sample rate in Hz (measured from the samples; :func:`read_force_bag` rejects non-uniform records)."""
        return self.metadata.get("sample_rate_hz")

    @property
    def log_time_offset_ns(self) -> int:
        """Offset added to ``round(t * 1e9)`` to get a bag log time (ns)."""
        return int(self.metadata.get("log_time_offset_ns", 0))

    def log_time_ns(self, t: float) -> int:
        """Bag log time (ns) of sample time ``t`` (s)."""
        return self.log_time_offset_ns + int(round(float(t) * _NS_PER_S))

    def select(self, start_offset: float = 0.0, duration: float = 0.0) -> tuple[int, int]:
        """Sample index range ``[i0, i1)`` of a playback window.

        Parameters
        ----------
        start_offset : float
            Seconds after the first sample where the window starts (>= 0).
        duration : float
            Window length in s; 0 means up to the end of the bag.

        Returns
        -------
        (int, int)

        Raises
        ------
        ValueError
            Negative arguments or a window containing no sample.
        """
        if not (math.isfinite(start_offset) and start_offset >= 0.0):
            raise ValueError(f"start_offset must be a finite number >= 0 s, got {start_offset}")
        if not (math.isfinite(duration) and duration >= 0.0):
            raise ValueError(f"duration must be a finite number >= 0 s (0 = all), got {duration}")
        t0 = float(self.times[0])
        span = float(self.times[-1] - t0)
        eps = 1e-9 * max(1.0, abs(t0), abs(float(self.times[-1])))
        i0 = int(np.searchsorted(self.times, t0 + start_offset - eps, side="left"))
        if duration > 0.0:
            i1 = int(np.searchsorted(self.times, t0 + start_offset + duration - eps, side="left"))
        else:
            i1 = self.n_samples
        if i1 <= i0:
            raise ValueError(
                f"bag {self.path}: playback window start_offset={start_offset} s, duration={duration} s "
                f"contains no sample (bag spans {span:.6g} s from t={t0:.6g} s)"
            )
        return i0, i1

    def blocks(
        self, *, start_offset: float = 0.0, duration: float = 0.0, block_size: int | None = None
    ) -> Iterator[BagBlock]:
        """Yield the blocks of a playback window in time order.

        Parameters
        ----------
        start_offset, duration : float
            Window, see :meth:`select`.
        block_size : int, optional
            Re-block to this many samples per block; by default the block
            boundaries recorded in the bag are kept (the first block of a window
            that starts mid-block is shortened).

        Yields
        ------
        BagBlock
        """
        i0, i1 = self.select(start_offset, duration)
        if block_size is None:
            cuts = [int(b) for b in self.block_starts if i0 < b < i1]
            starts = [i0, *cuts]
        else:
            if int(block_size) < 1:
                raise ValueError(f"block_size must be >= 1, got {block_size}")
            starts = list(range(i0, i1, int(block_size)))
        ends = [*starts[1:], i1]
        for k, (a, b) in enumerate(zip(starts, ends)):
            yield BagBlock(
                index=k,
                start=a,
                times=self.times[a:b],
                modal_force=self.modal_force[a:b],
                physical_force=None if self.physical_force is None else self.physical_force[a:b],
                log_time_ns=self.log_time_ns(self.times[a]),
            )


# --------------------------------------------------------------------------- helpers


def default_channels(prefix: str, n: int) -> list[str]:
    """Return ``[f"{prefix}1", ..., f"{prefix}{n}"]``."""
    return [f"{prefix}{k + 1}" for k in range(n)]


def _log_time_offset_ns(t0: float) -> int:
    return 0 if t0 >= 0.0 else int(math.ceil(-t0)) * _NS_PER_S


def _check_matrix(name: str, arr: Any, n: int) -> np.ndarray:
    a = np.asarray(arr, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"{name} must be 2-D (n_samples, n_channels), got shape {a.shape}")
    if a.shape[0] != n:
        raise ValueError(f"{name} has {a.shape[0]} rows but times has {n} samples")
    if a.shape[1] < 1:
        raise ValueError(f"{name} has no channels (shape {a.shape})")
    at = rules.first_value_violation(a)  # the force-bag rule's values: finite, |value| <= VALUE_LIMIT
    if at is not None:
        i, j = at
        why = "values must be finite" if not np.isfinite(a[i, j]) else \
            f"|value| > {rules.VALUE_LIMIT:.0e}: no physical load is that large; the integration would overflow"
        raise ValueError(f"{name}[{i}, {j}] is {a[i, j]:.6g} ({why}); {int((~(np.abs(a) <= rules.VALUE_LIMIT)).sum())} "
                         "such value(s) in all")
    return a


def _check_times(times: Any) -> np.ndarray:
    t = np.asarray(times, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"times must be 1-D (n,), got shape {t.shape}")
    if t.shape[0] == 0:
        raise ValueError("times is empty (a force bag needs at least one sample)")
    if not np.all(np.isfinite(t)):
        i = int(np.argmax(~np.isfinite(t)))
        raise ValueError(f"times[{i}] is {t[i]} (must be finite)")
    d = np.diff(t)
    if d.size and not np.all(d > 0):
        i = int(np.argmax(~(d > 0))) + 1
        raise ValueError(f"times must be strictly increasing: times[{i}]={float(t[i])!r} <= times[{i - 1}]={float(t[i - 1])!r}")
    return t


def _qos(durability: str, history: str, depth: int):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(sec=_INFINITE[0], nsec=_INFINITE[1])
    return Qos(
        history=QosHistory[history],
        depth=depth,
        reliability=QosReliability.RELIABLE,
        durability=QosDurability[durability],
        deadline=inf,
        lifespan=inf,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=inf,
        avoid_ros_namespace_conventions=False,
    )


# --------------------------------------------------------------------------- writing


def write_force_bag(
    path: str | os.PathLike,
    times: Any,
    modal_force: Any,
    *,
    modal_channels: Sequence[str] | None = None,
    physical_force: Any = None,
    physical_channels: Sequence[str] | None = None,
    block_size: int = DEFAULT_BLOCK_SIZE,
    metadata: Mapping[str, Any] | None = None,
    overwrite: bool = False,
    version: int = 9,
) -> Path:
    """Write a force bag (rosbag2 directory with ``metadata.yaml`` + ``.mcap``).

    Parameters
    ----------
    path : path-like
        Bag directory to create (must not exist unless ``overwrite``; parents
        are created).
    times : array_like, shape (n,)
        Sample times in s, finite and strictly increasing.
    modal_force : array_like, shape (n, L)
        LV modal forces ``F_l`` (N), finite.
    modal_channels : sequence of str, optional
        ``L`` names; default ``mode_1 .. mode_L``.
    physical_force : array_like, shape (n, n_J), optional
        Physical forces ``F_J`` (N), written to ``/lv/force``.
    physical_channels : sequence of str, optional
        ``n_J`` names; default ``F_1 .. F_nJ``.
    block_size : int
        Samples per message (>= 1); the last block may be shorter.
    metadata : mapping, optional
        JSON-serializable extra event metadata (e.g. ``source``); must not use a
        reserved key (see module docstring).
    overwrite : bool
        Replace an existing bag directory.
    version : {8, 9}
        rosbag2 metadata version.

    Returns
    -------
    pathlib.Path
        The bag directory.

    Raises
    ------
    ValueError, TypeError
        Invalid arrays, channel names, block size or metadata (nothing is written).
    FileExistsError
        ``path`` exists and ``overwrite`` is false.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    if os.fspath(path) == "" or not str(os.fspath(path)).strip():
        raise ValueError("output bag path is empty: name the bag directory to create")
    path = Path(path)
    if path.suffix == ".mcap":
        raise ValueError(f"path {path} must name a bag directory (rosbag2 layout), not a .mcap file")
    t = _check_times(times)
    n = t.shape[0]
    q = _check_matrix("modal_force", modal_force, n)
    mchan = validate_channels(
        default_channels("mode_", q.shape[1]) if modal_channels is None else modal_channels,
        q.shape[1],
        name="modal_channels",
    )
    event = rules.validate_force_event(t, mchan, source="times")
    f = None
    pchan = None
    if physical_force is not None:
        f = _check_matrix("physical_force", physical_force, n)
        pchan = validate_channels(
            default_channels("F_", f.shape[1]) if physical_channels is None else physical_channels,
            f.shape[1],
            name="physical_channels",
        )
    elif physical_channels is not None:
        raise ValueError("physical_channels given without physical_force")
    if isinstance(block_size, bool) or not isinstance(block_size, (int, np.integer)) or block_size < 1:
        raise ValueError(f"block_size must be an integer >= 1, got {block_size!r}")
    if version not in (8, 9):
        raise ValueError(f"version must be 8 or 9, got {version!r}")
    user = dict(metadata or {})
    clash = sorted(_RESERVED_KEYS.intersection(user))
    if clash:
        raise ValueError(f"metadata uses reserved key(s) {clash}")
    offset = _log_time_offset_ns(float(t[0]))
    last_ns = offset + float(t[-1]) * _NS_PER_S
    if not last_ns < 2.0 ** 63:  # MCAP log times are unsigned 64-bit ns; rosbag2's are signed
        raise ValueError(f"times: the record ends at t={float(t[-1]):.9g} s, beyond what a bag's log time (int64 ns, "
                         f"{2 ** 63 / _NS_PER_S:.4g} s) holds; shift the time origin (e.g. --t0, or times since the "
                         "event's start)")
    topics: dict[str, Any] = {
        MODAL_FORCE_TOPIC: {"channels": mchan, "units": "N", "quantity": "LV modal force F_l = Phi_lJ F_J"}
    }
    if f is not None:
        topics[FORCE_TOPIC] = {"channels": pchan, "units": "N", "quantity": "physical force F_J"}
    info = {
        **user,
        "format": EVENT_INFO_FORMAT,
        "n_samples": int(n),
        "t_start_s": float(t[0]),
        "t_end_s": float(t[-1]),
        "sample_rate_hz": event.sample_rate_hz,
        "block_size": int(block_size),
        "log_time_offset_ns": offset,
        "topics": topics,
    }
    try:
        info_json = json.dumps(info, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"metadata is not JSON-serializable: {exc}") from None

    target = Path(os.path.abspath(path))  # the cwd may be (inside) the bag being replaced
    _check_name_length(target)
    if target.exists() or target.is_symlink():
        if not overwrite:
            raise FileExistsError(f"{path} exists already (overwrite=True, or --overwrite on the command line, replaces it)")
        check_replaceable_bag(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    # the staging directory's own name stays short (a long bag name must not make it too long for the file system)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name[:24]}.", suffix=".partial", dir=target.parent))
    try:
        staged = tmp / target.name
        ts = rosbags_typestore()
        block_qos = [_qos("VOLATILE", "KEEP_ALL", 0)]
        with Writer(staged, version=version, storage_plugin=StoragePlugin.MCAP) as writer:
            writer.set_custom_data(CUSTOM_DATA_KEY, info_json)
            c_info = writer.add_connection(
                EVENT_INFO_TOPIC,
                EVENT_INFO_MSGTYPE,
                typestore=ts,
                offered_qos_profiles=[_qos("TRANSIENT_LOCAL", "KEEP_LAST", 1)],
            )
            c_modal = writer.add_connection(
                MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, typestore=ts, offered_qos_profiles=block_qos
            )
            c_force = None
            if f is not None:
                c_force = writer.add_connection(FORCE_TOPIC, BLOCK_MSGTYPE, typestore=ts, offered_qos_profiles=block_qos)
            string_t = ts.types[EVENT_INFO_MSGTYPE]
            first_ns = offset + int(round(float(t[0]) * _NS_PER_S))
            writer.write(c_info, first_ns, ts.serialize_cdr(string_t(data=info_json), EVENT_INFO_MSGTYPE))
            for a in range(0, n, int(block_size)):
                b = min(a + int(block_size), n)
                stamp = offset + int(round(float(t[a]) * _NS_PER_S))
                writer.write(c_modal, stamp, serialize_block(t[a:b], q[a:b], mchan, typestore=ts))
                if c_force is not None:
                    writer.write(c_force, stamp, serialize_block(t[a:b], f[a:b], pchan, typestore=ts))
        add_bag_crcs(staged)
        _swap_into_place(staged, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


def _check_name_length(target: Path) -> None:
    """A bag directory ``<name>`` holds ``<name>.mcap``: both must fit the file system's name limit."""
    parent = next((p for p in (target, *target.parents) if p.is_dir()), Path("/"))
    try:
        limit = os.pathconf(parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    longest = len(os.fsencode(target.name + ".mcap"))
    if longest > limit:
        raise ValueError(f"{target.name[:40]}...: the bag name is {len(os.fsencode(target.name))} bytes long; at most "
                         f"{limit - len('.mcap')} (its storage file <name>.mcap must fit this file system's "
                         f"{limit}-byte name limit)")


def add_bag_crcs(bag_dir: str | os.PathLike) -> None:
    """Write the MCAP CRCs (chunks, data section, summary) into every ``.mcap`` of a closed rosbag2 directory."""
    for m in sorted(Path(bag_dir).glob("*.mcap")):
        add_crcs(m)


def check_replaceable_bag(path: str | os.PathLike) -> None:
    """Raise unless ``path`` is a directory holding exactly a rosbag2 bag: ``metadata.yaml`` and the files it names.

    This is what ``overwrite`` may delete; anything else (a plain file, a directory with other files) is refused.

    Raises
    ------
    FileExistsError
        One line naming ``path`` and what else it holds.
    """
    from gmss_ros.io.yaml_input import load_yaml

    p = Path(path)
    refuse = f"{p} exists and is not a force bag, refusing to replace it"
    if p.is_symlink() or not p.is_dir():
        raise FileExistsError(f"{refuse}: it is {'a symbolic link' if p.is_symlink() else 'a file'} "
                              "(overwrite replaces only a bag directory); choose another output path")
    meta = p / "metadata.yaml"
    try:
        doc = load_yaml(meta.read_text(encoding="utf-8"))
        files = doc["rosbag2_bagfile_information"]["relative_file_paths"]
        if not (isinstance(files, list) and files and all(isinstance(x, str) and x and "/" not in x
                                                               and x not in (".", "..") for x in files)):
            raise TypeError
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise FileExistsError(f"{refuse}: no readable rosbag2 metadata.yaml naming its files; choose another "
                              "output path or remove it yourself") from None
    own = {"metadata.yaml", *files}
    other = sorted(set(os.listdir(p)) - own)
    if other:
        shown = ", ".join(other[:5]) + (", ..." if len(other) > 5 else "")
        raise FileExistsError(f"{refuse}: it holds {len(other)} file(s) its metadata.yaml does not name ({shown})")
    for name in files:
        fp = p / name
        if fp.is_symlink() or fp.is_dir():
            raise FileExistsError(f"{refuse}: {name} (named by its metadata.yaml) is not a plain file")


def _rename_exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported here."""
    import ctypes
    import errno
    import sys

    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _swap_into_place(staged: Path, target: Path) -> None:
    """Move the complete new bag ``staged`` to ``target``; an existing ``target`` is swapped out atomically
    (it ends up at ``staged`` and is removed with the temporary directory)."""
    if not (target.exists() or target.is_symlink()):
        os.rename(staged, target)
        return
    if _rename_exchange(staged, target):
        return
    old = staged.parent / ".replaced"  # no atomic exchange here: two renames, rolled back on failure
    os.rename(target, old)
    try:
        os.rename(staged, target)
    except BaseException:
        os.rename(old, target)
        raise


# --------------------------------------------------------------------------- reading


def _metadata_files(path: Path, meta: Path) -> list[Path]:
    """The ``.mcap`` files a rosbag2 ``metadata.yaml`` names, with a one-line error for unparsable YAML."""
    from gmss_ros.io.yaml_input import read_yaml

    try:
        doc = read_yaml(meta, "rosbag2 metadata file")
    except ValueError as exc:
        raise BagError(str(exc)) from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    files = info.get("relative_file_paths") if isinstance(info, dict) else None
    if not isinstance(files, list) or not files or not all(isinstance(x, str) and x for x in files):
        raise BagError(f"{meta}: field 'rosbag2_bagfile_information.relative_file_paths' is missing or not a list "
                       "of file names: not a rosbag2 metadata file")
    return [path / x for x in files]


def _verify_files(path: Path, files: list[Path]) -> str | None:
    """Check every CRC of the bag's MCAP files; the one-line notice when some cannot be verified."""
    notices = []
    for m in files:
        if not m.is_file():
            raise BagError(f"{path}: incomplete bag: {m.name} (named by metadata.yaml) does not exist")
        if m.suffix != ".mcap":  # e.g. an sqlite3 bag: rosbags reads it, but it has no checksums
            notices.append(f"{m} is not MCAP storage (no checksums): its integrity cannot be verified")
            continue
        try:
            integrity = verify_mcap(m)
        except McapIntegrityError as exc:
            raise BagError(str(exc)) from None
        except OSError as exc:
            raise BagError(f"{m}: cannot be read: {exc}") from None
        if integrity.notice:
            notices.append(integrity.notice)
    return "; ".join(notices) if notices else None


def open_reader(path: Path):
    """Open a rosbags Reader on ``path`` (directory or ``.mcap``) with errors naming the path.

    Returns the reader and the integrity notice (``None`` when every byte of the MCAP files was verified).
    """
    from rosbags.rosbag2 import Reader

    if not path.exists():
        raise FileNotFoundError(f"force bag {path} does not exist")
    target = path
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            mcaps = sorted(path.glob("*.mcap"))
            if len(mcaps) != 1:
                raise BagError(
                    f"{path} is not a rosbag2 bag: no metadata.yaml"
                    + (f" and {len(mcaps)} .mcap files" if mcaps else " and no .mcap file")
                )
            target = mcaps[0]
            files = mcaps
        else:
            files = _metadata_files(path, path / "metadata.yaml")
    elif path.suffix != ".mcap":
        raise BagError(f"{path} is not a bag: expected a rosbag2 directory or a .mcap file")
    else:
        files = [path]
    notice = _verify_files(path, files)
    try:
        reader = Reader(target)
        reader.open()
    except FileNotFoundError as exc:
        raise BagError(f"{path}: incomplete bag: {' '.join(str(exc).split())}") from None
    except Exception as exc:  # ReaderError and assorted low-level errors on damaged files
        raise BagError(f"{path}: corrupt or truncated bag/MCAP file: {' '.join(str(exc).split())}") from None
    return reader, notice


def _stack_topic(path: Path, topic: str, records: list[tuple[int, bytes]], ts) -> tuple[np.ndarray, np.ndarray, list[str], np.ndarray, list[int]]:
    """Decode and concatenate the blocks of one topic, validating them."""
    times: list[np.ndarray] = []
    values: list[np.ndarray] = []
    starts: list[int] = []
    stamps: list[int] = []
    channels: list[str] | None = None
    count = 0
    for i, (stamp, raw) in enumerate(records):
        try:
            bt, bv, bc = deserialize_block(raw, typestore=ts)
        except ValueError as exc:
            raise BagError(f"{path}: {topic} message {i} (log time {stamp} ns): {exc}") from None
        if channels is None:
            channels = bc
        elif bc != channels:
            raise BagError(
                f"{path}: {topic} message {i} has {len(bc)} channels {bc}, but message 0 has "
                f"{len(channels)} channels {channels}"
            )
        if bt.shape[0] == 0:
            continue
        starts.append(count)
        stamps.append(stamp)
        count += bt.shape[0]
        times.append(bt)
        values.append(bv)
    if count == 0 or channels is None:
        raise BagError(f"{path}: {topic} has no samples")
    t = np.concatenate(times)
    v = np.concatenate(values, axis=0)
    d = np.diff(t)
    if d.size and not np.all(d > 0):
        k = int(np.argmax(~(d > 0))) + 1
        blk = int(np.searchsorted(np.asarray(starts), k, side="right")) - 1
        raise BagError(
            f"{path}: {topic} sample times are not strictly increasing: sample {k} (message {blk}) has "
            f"t={float(t[k])!r} s <= previous t={float(t[k - 1])!r} s"
        )
    problem = rules.value_problem(t, v, channels)  # the force-bag rule's values (finite, |value| <= VALUE_LIMIT)
    if problem is not None:
        i, _ = rules.first_value_violation(v)
        blk = int(np.searchsorted(np.asarray(starts), i, side="right")) - 1
        raise BagError(f"{path}: {topic} message {blk} (log time {stamps[blk]} ns): {problem}")
    return t, v, channels, np.asarray(starts, dtype=np.int64), stamps


def read_force_bag(path: str | os.PathLike) -> ForceBag:
    """Read and validate a force bag.

    Parameters
    ----------
    path : path-like
        A rosbag2 bag directory (``metadata.yaml`` + ``.mcap``) or a bare
        ``.mcap`` file.

    Returns
    -------
    ForceBag
        All samples in memory (so that a damaged bag is rejected before anything
        is played), plus :meth:`ForceBag.blocks` for playback.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    BagError
        (a ``ValueError``) not a bag, corrupt/truncated MCAP, no
        ``/lv/modal_force`` topic or no samples in it, wrong message type,
        malformed block layout, channel names/counts changing between blocks,
        non-monotonic or non-finite samples, ``/lv/force`` on different samples
        than ``/lv/modal_force``, or unparsable ``/lv/event_info``.
    """
    path = Path(path)
    ts = rosbags_typestore()
    reader, notice = open_reader(path)
    try:
        conns = {c.topic: c for c in reader.connections}
        topics = sorted(conns)
        modal = conns.get(MODAL_FORCE_TOPIC)
        if modal is None:
            raise BagError(f"{path}: no {MODAL_FORCE_TOPIC} topic in the bag (topics: {topics})")
        wanted = [modal]
        for topic, msgtype in ((MODAL_FORCE_TOPIC, BLOCK_MSGTYPE), (FORCE_TOPIC, BLOCK_MSGTYPE), (EVENT_INFO_TOPIC, EVENT_INFO_MSGTYPE)):
            c = conns.get(topic)
            if c is None:
                continue
            if c.msgtype != msgtype:
                raise BagError(f"{path}: topic {topic} has type {c.msgtype}, expected {msgtype}")
            if c is not modal:
                wanted.append(c)
        records: dict[str, list[tuple[int, bytes]]] = {c.topic: [] for c in wanted}
        try:
            for conn, stamp, raw in reader.messages(connections=wanted):
                records[conn.topic].append((stamp, bytes(raw)))
        except Exception as exc:
            raise BagError(f"{path}: corrupt or truncated bag/MCAP file while reading messages: "
                           f"{' '.join(str(exc).split())}") from None
        custom = getattr(reader.storage.metadata, "custom", None) or {}
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001 - closing a damaged file must not mask the real error
            pass

    if not records[MODAL_FORCE_TOPIC]:
        raise BagError(f"{path}: topic {MODAL_FORCE_TOPIC} has no messages")
    t, q, mchan, starts, stamps = _stack_topic(path, MODAL_FORCE_TOPIC, records[MODAL_FORCE_TOPIC], ts)
    f = None
    pchan = None
    if records.get(FORCE_TOPIC):
        tf, f, pchan, _, _ = _stack_topic(path, FORCE_TOPIC, records[FORCE_TOPIC], ts)
        if tf.shape != t.shape or not np.array_equal(tf, t):
            raise BagError(
                f"{path}: {FORCE_TOPIC} has {tf.shape[0]} samples on a different time base than "
                f"{MODAL_FORCE_TOPIC} ({t.shape[0]} samples); both must carry the same samples"
            )

    stored: dict[str, Any] | None = None
    source = None
    if records.get(EVENT_INFO_TOPIC):
        source = f"{EVENT_INFO_TOPIC} message"
        raw = records[EVENT_INFO_TOPIC][0][1]
        try:
            text = ts.deserialize_cdr(raw, EVENT_INFO_MSGTYPE).data
        except Exception as exc:
            raise BagError(f"{path}: cannot deserialize {EVENT_INFO_TOPIC}: {exc}") from None
    elif CUSTOM_DATA_KEY in custom:
        source = f"metadata.yaml custom_data[{CUSTOM_DATA_KEY!r}]"
        text = custom[CUSTOM_DATA_KEY]
    if source is not None:
        try:
            stored = json.loads(text)
        except (TypeError, ValueError) as exc:
            raise BagError(f"{path}: {source} is not valid JSON: {exc}") from None
        if not isinstance(stored, dict):
            raise BagError(f"{path}: {source} must be a JSON object, got {type(stored).__name__}")

    derived_topics: dict[str, Any] = {MODAL_FORCE_TOPIC: {"channels": mchan, "units": "N"}}
    if f is not None:
        derived_topics[FORCE_TOPIC] = {"channels": pchan, "units": "N"}
    claimed_rate = None
    units: dict[str, Any] = {}
    if stored is not None:
        stored_topics = stored.get("topics") if isinstance(stored.get("topics"), dict) else {}
        for topic, chans in ((MODAL_FORCE_TOPIC, mchan), (FORCE_TOPIC, pchan)):
            entry = stored_topics.get(topic)
            entry = entry if isinstance(entry, dict) else {}
            claimed = entry.get("channels")
            if claimed is not None and chans is not None and list(claimed) != chans:
                raise BagError(f"{path}: {source} lists channels {claimed} for {topic} but its blocks carry {chans}")
            if "units" in entry and chans is not None:
                units[f"{topic} (in {source})"] = entry["units"]
        claimed_rate = stored.get("sample_rate_hz")
    # the one rule (gmss_ros.io.force_bag_rules): uniform time base, a stored rate that agrees with the samples, N
    try:
        event = rules.validate_force_event(
            t, mchan, source=f"{path}: {MODAL_FORCE_TOPIC}", claimed_rate=claimed_rate, units=units or None,
            hint="the pipeline needs a constant time step (remake the bag from a uniformly sampled record)",
        )
    except ValueError as exc:
        raise BagError(str(exc)) from None
    measured = {
        "n_samples": int(t.shape[0]),
        "t_start_s": float(t[0]),
        "t_end_s": float(t[-1]),
        "sample_rate_hz": event.sample_rate_hz,
        "block_size": int(np.max(np.diff(np.append(starts, t.shape[0])))),
        "log_time_offset_ns": int(stamps[0] - int(round(float(t[0]) * _NS_PER_S))),
        "topics": derived_topics,
    }
    meta: dict[str, Any] = {"format": None}
    if stored is not None:
        meta.update(stored)
    # what the samples say wins over what the header claims (a contradicting claim was rejected above)
    meta.update({k: v for k, v in measured.items() if k != "topics"})
    if not isinstance(meta.get("topics"), dict):
        meta["topics"] = derived_topics
    return ForceBag(
        path=path,
        times=t,
        modal_force=q,
        channels=mchan,
        physical_force=f,
        physical_channels=pchan,
        metadata=meta,
        block_starts=starts,
        integrity_notice=notice,
    )
