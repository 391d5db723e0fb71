"""A ``gmss demo`` run directory read back for comparison with the offline analysis."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gmss_ros.nodes import topics

from .analysis import Analysis

@dataclass
class RunRecord:
    """What a ``gmss demo`` run directory holds, for comparison with the offline analysis.

    Attributes
    ----------
    path : Path
        The run directory.
    info : dict
        ``run.json`` (input ``bag``, ``params``, ``record``, exit codes, state, ...).
    acc_times : (m,) ndarray or None
        Sample times of the recorded ``/sc/acceleration`` blocks, s.
    acc_values : (m, C) ndarray or None
        Recorded accelerations, m/s².
    acc_channels : list of str or None
        Their C output DOF labels.
    summary : list of dict or None
        Final Table-1 rows of the ROS run (``summary.json``, else the last
        ``/gmss/summary`` message of the recording), with float ``transient_g``,
        ``bound_g`` and ``ratio``.
    problems : list of str
        What could not be read (the report says so instead of failing).
    """

    path: Path
    info: dict
    acc_times: np.ndarray | None = None
    acc_values: np.ndarray | None = None
    acc_channels: list | None = None
    summary: list | None = None
    problems: list = field(default_factory=list)


def _summary_from_status(msg: Any) -> list:
    """Rows of a ``/gmss/summary`` message (lenient: a missing or unreadable number is NaN)."""
    from gmss_ros.dynamics.monitor import Row

    rows = []
    for st in msg.status:
        kv = {x.key: x.value for x in st.values}
        if "transient_g" not in kv:
            continue
        row: dict = {"label": kv.get("label", st.name), "state": kv.get("state", "")}
        for k in Row.FLOAT_KEYS:
            try:
                row[k] = float(kv[k])
            except (KeyError, ValueError):
                row[k] = float("nan")
        rows.append(row)
    return rows


def read_run(run_dir: str | os.PathLike) -> RunRecord:
    """Read a ``gmss demo`` run directory (``run.json``, ``summary.json``, the MCAP recording).

    Parameters
    ----------
    run_dir : path-like

    Returns
    -------
    RunRecord

    Raises
    ------
    ValueError
        No readable ``run.json`` (problems with the recording are collected in
        :attr:`RunRecord.problems` instead).
    """
    path = Path(run_dir)
    info_path = path / "run.json"
    try:
        info = json.loads(info_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{info_path}: not found (not a 'gmss demo' run directory)") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{info_path}: not valid JSON ({exc})") from None
    if not isinstance(info, dict):
        raise ValueError(f"{info_path}: expected a JSON object")
    run = RunRecord(path=path, info=info)
    summary_path = path / "summary.json"
    if summary_path.is_file():
        try:
            rows = json.loads(summary_path.read_text(encoding="utf-8"))
            run.summary = [dict(r) for r in rows if isinstance(r, dict) and "label" in r]
        except (json.JSONDecodeError, TypeError) as exc:
            run.problems.append(f"{summary_path}: unreadable ({exc})")
    record = path / str(info.get("record", "record"))
    if not record.exists():
        run.problems.append(f"{record}: recording not found")
        return run
    if _recording_intact(run, record):
        _read_recording(run, record)
    return run


def _recording_intact(run: RunRecord, record: Path) -> bool:
    """Check every MCAP file's CRCs and structure; a corrupt one is listed in ``run.problems`` (False)."""
    from gmss_ros.io.mcap_crc import McapIntegrityError, verify_mcap

    for m in sorted(record.glob("*.mcap")) if record.is_dir() else [record]:
        try:
            integrity = verify_mcap(m)
        except (McapIntegrityError, OSError) as exc:  # a corrupt recording is not compared (its problem is listed)
            run.problems.append(f"{' '.join(str(exc).split())} (recording not used)")
            return False
        if integrity.notice:
            run.problems.append(integrity.notice)
    return True


def _read_recording(run: RunRecord, record: Path) -> None:
    """The ``/sc/acceleration`` samples (time order) and the last ``/gmss/summary`` of a recording, into ``run``."""
    try:
        from rosbags.rosbag2 import Reader

        from gmss_ros.io.blocks import deserialize_block, rosbags_typestore

        ts = rosbags_typestore()
        times, vals, chans, last_summary = [], [], None, None
        with Reader(record) as reader:
            conns = [c for c in reader.connections if c.topic in (topics.ACCELERATION, topics.SUMMARY)]
            for conn, _, raw in reader.messages(connections=conns):
                if conn.topic == topics.ACCELERATION:
                    t, v, ch = deserialize_block(raw, typestore=ts)
                    if chans is None:
                        chans = list(ch)
                    if list(ch) == chans and t.size:
                        times.append(t)
                        vals.append(v)
                else:
                    last_summary = ts.deserialize_cdr(raw, conn.msgtype)
        if times:
            t = np.concatenate(times)
            order = np.argsort(t, kind="stable")
            run.acc_times, run.acc_values, run.acc_channels = t[order], np.vstack(vals)[order], chans
        else:
            run.problems.append(f"{record}: no {topics.ACCELERATION} samples recorded")
        if run.summary is None and last_summary is not None:
            run.summary = _summary_from_status(last_summary)
    except Exception as exc:  # noqa: BLE001 - a damaged recording must not stop the offline report
        run.problems.append(f"{record}: cannot read the recording ({type(exc).__name__}: {exc})")


def compare_run(a: Analysis, run: RunRecord) -> list:
    """Per table row: the ROS run's summary and recorded accelerations against the offline analysis.

    Returns
    -------
    list of dict
        ``label``, ``offline_transient_g``, ``run_transient_g``, ``offline_bound_g``,
        ``run_bound_g``, ``recorded_peak_g``, ``max_diff_g`` (max |recorded - offline|
        over the common samples), ``coverage`` (fraction of the offline samples
        recorded); None where the run has no value.
    """
    from gmss_ros.dynamics import G0

    summ = {r["label"]: r for r in (run.summary or [])}
    idx = ok = None
    if run.acc_times is not None:
        k = np.rint((run.acc_times - a.times[0]) / a.dt).astype(np.int64)
        inside = (k >= 0) & (k < a.times.size)
        ok = inside.copy()
        ok[inside] = np.abs(a.times[k[inside]] - run.acc_times[inside]) <= 1e-3 * a.dt
        idx = k
    out = []
    for r, col in zip(a.table.rows, a.dof_indices):
        s = summ.get(r["label"], {})
        row = {"label": r["label"], "offline_transient_g": r["transient_g"], "offline_bound_g": r["bound_g"],
               "run_transient_g": s.get("transient_g"), "run_bound_g": s.get("bound_g"),
               "recorded_peak_g": None, "max_diff_g": None, "coverage": None}
        if idx is not None and r["label"] in run.acc_channels and ok.any():
            c = run.acc_channels.index(r["label"])
            rec = run.acc_values[ok, c]
            row["recorded_peak_g"] = float(np.abs(rec).max()) / G0
            row["max_diff_g"] = float(np.abs(rec - a.sc_acceleration[idx[ok], col]).max()) / G0
            row["coverage"] = float(np.unique(idx[ok]).size) / a.times.size
        out.append(row)
    return out


