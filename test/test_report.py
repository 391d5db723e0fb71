"""gmss_ros.report: streamed offline analysis and the HTML report (in-process, short records)."""
from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest

from gmss_ros.dynamics import G0, table1
from gmss_ros.report import (
    PAPER_LABELS,
    PAPER_TABLE1,
    compare_run,
    read_run,
    resolve_dofs,
    run_analysis,
    srs_envelopes,
    srs_frequencies,
    write_report,
)

REPO = Path(__file__).resolve().parents[1]
SLICE_S = 0.5  # shorter than the lowest LV period (1.2 Hz): the analysis must say so


@pytest.fixture(scope="module")
def record(models):
    t, f, ch = models.event
    n = int(round(SLICE_S / (t[1] - t[0]))) + 1
    return t[:n], f[:n], list(ch), models.launch_vehicle.modal_force_from(f[:n])


@pytest.fixture(scope="module")
def analysis(models, record):
    t, f, ch, modal = record
    return run_analysis(models.spacecraft, models.launch_vehicle, t, modal, physical_force=f, physical_channels=ch,
                        block_size=700, source="slice", model_files={"parameters": "config/galileo.yaml"})


def test_streamed_analysis_equals_batch_table1(models, record, analysis):
    t, _, _, modal = record
    with pytest.warns(RuntimeWarning, match="shorter than one period"):
        ref = table1(models.spacecraft, models.launch_vehicle, modal, t[1] - t[0], dofs=list(PAPER_LABELS))
    assert [r["label"] for r in analysis.table.rows] == list(PAPER_LABELS)
    for r, q in zip(analysis.table.rows, ref.rows):
        for key in ("transient_g", "bound_g", "eq31_g", "eq32_g"):
            assert r[key] == pytest.approx(q[key], rel=1e-9), key
    # the transient column is the peak of the recorded history
    peaks = np.abs(analysis.sc_acceleration[:, analysis.dof_indices]).max(axis=0) / G0
    np.testing.assert_allclose(peaks, [r["transient_g"] for r in analysis.table.rows], rtol=1e-12)
    assert analysis.sc_acceleration.shape == (t.size, models.spacecraft.n_out)


def test_short_record_warning_is_kept(analysis):
    assert any("shorter than one period" in w for w in analysis.warnings), analysis.warnings


def test_srs_frequencies_sixth_octave():
    """The report's SRS grid is the bounds node's /gmss/envelope grid: 0.5-500 Hz, 1/6 octave."""
    f = srs_frequencies()
    assert f[0] == 0.5 and f[-1] == 500.0
    np.testing.assert_allclose(f[1:-1] / f[:-2], 2 ** (1 / 6), rtol=1e-12)
    assert 1.0 < f[-1] / f[-2] <= 2 ** (1 / 6)


def test_srs_tends_to_the_peak_acceleration_at_high_frequency(analysis):
    """An oscillator far stiffer than the content follows its base: SRS(500 Hz) ~ peak |a|."""
    f, S = srs_envelopes(analysis)
    peak = np.array([r["transient_g"] for r in analysis.table.rows]) * G0
    np.testing.assert_allclose(S[-1], peak, rtol=0.05)
    assert np.all(S >= 0) and S.shape == (f.size, len(analysis.table.rows))


def test_resolve_dofs(models):
    sc = models.spacecraft
    assert resolve_dofs(sc, "paper") == list(PAPER_LABELS)
    assert resolve_dofs(sc, "all") is None
    assert resolve_dofs(sc, "n1_d1, n2_d2") == ["n1_d1", "n2_d2"]
    with pytest.raises(ValueError, match="n5_d1"):
        resolve_dofs(sc, ["n5_d1"])
    with pytest.raises(ValueError, match="empty"):
        resolve_dofs(sc, [])


@pytest.mark.parametrize("case", ["uneven", "channels", "nan"])
def test_run_analysis_rejects_bad_records(models, record, case):
    t, _, _, modal = record
    t, modal = t.copy(), modal.copy()
    if case == "uneven":
        t[5:] += 1e-4
        match = "not uniformly sampled"
    elif case == "channels":
        modal = modal[:, :10]
        match = "10 modal-force channels"
    else:
        modal[3, 2] = np.nan
        match = "NaN"
    with pytest.raises(ValueError, match=match):
        run_analysis(models.spacecraft, models.launch_vehicle, t, modal, source="rec")


def test_report_embedded_is_one_self_contained_file(analysis, tmp_path):
    import dataclasses

    # the shipped example's record (paper=True, as `gmss report` sets for it): the paper's columns are shown
    index = write_report(dataclasses.replace(analysis, paper=True), tmp_path / "r", embed=True,
                         command="gmss report slice -o r")
    page = index.read_text(encoding="utf-8")
    srcs = re.findall(r'<img[^>]*\ssrc="([^"]+)"', page)
    # Table 1, accelerations, interface forces, member loads, SRS, forces
    assert len(srcs) == 6
    for s in srcs:
        assert s.startswith("data:image/png;base64,")
        assert base64.b64decode(s.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert not re.search(r'(src|href)="(https?:)?//', page)  # nothing from the network
    assert "shorter than one period" in page  # the warning reaches the reader
    for lab, (tr, ss) in PAPER_TABLE1.items():  # the paper's values are shown for reference
        assert f"{tr:.2f}" in page and f"{ss:.2f}" in page
    rows = json.loads((tmp_path / "r" / "table1.json").read_text())
    assert rows == json.loads(json.dumps(analysis.table.to_data()))
    srs = np.loadtxt(tmp_path / "r" / "srs.csv", delimiter=",", skiprows=1)
    assert srs.shape == (srs_frequencies().size, 1 + len(PAPER_LABELS))


def write_record(path: Path, times, acc, channels, summary_rows=None, crcs=True) -> None:
    """A minimal ``gmss demo`` recording: /sc/acceleration blocks (+ a /gmss/summary), with CRCs like the demo's."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from gmss_ros.io.blocks import BLOCK_MSGTYPE, rosbags_typestore, serialize_block

    ts = rosbags_typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/sc/acceleration", BLOCK_MSGTYPE, typestore=ts)
        for a in range(0, len(times), 300):
            w.write(c, int(round(times[a] * 1e9)), serialize_block(times[a:a + 300], acc[a:a + 300], channels,
                                                                    typestore=ts))
        if summary_rows is not None:
            mt = "diagnostic_msgs/msg/DiagnosticArray"
            T = ts.types
            status = [T["diagnostic_msgs/msg/DiagnosticStatus"](
                level=0, name=f"bounds: {r['label']}", message="", hardware_id="",
                values=[T["diagnostic_msgs/msg/KeyValue"](key=k, value=str(v)) for k, v in r.items()])
                for r in summary_rows]
            stamp = T["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
            msg = T[mt](header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""), status=status)
            cs = w.add_connection("/gmss/summary", mt, typestore=ts)
            w.write(cs, int(round(times[-1] * 1e9)), ts.serialize_cdr(msg, mt))
    if crcs:
        from gmss_ros.io.bag import add_bag_crcs

        add_bag_crcs(path)


def test_run_directory_is_compared_with_the_offline_analysis(analysis, tmp_path):
    """Recorded accelerations (one DOF off by 0.01 g) and the run's final summary against the offline rows."""
    sc = analysis.spacecraft
    acc = analysis.sc_acceleration.copy()
    k = sc.labels.index("n2_d2")
    acc[100:, k] += 0.01 * G0
    rows = [{"label": r["label"], "transient_g": r["transient_g"], "bound_g": r["bound_g"], "ratio": r["ratio"],
             "state": "final"} for r in analysis.table.rows]
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    write_record(run_dir / "record", analysis.times, acc, list(sc.labels), summary_rows=rows)
    (run_dir / "run.json").write_text(json.dumps({"bag": "b", "record": "record", "state": "final"}))
    run = read_run(run_dir)
    assert run.problems == [] and run.acc_values.shape == acc.shape
    cmp = {r["label"]: r for r in compare_run(analysis, run)}
    assert cmp["n2_d2"]["max_diff_g"] == pytest.approx(0.01, rel=1e-9)
    assert all(r["max_diff_g"] < 1e-12 for lab, r in cmp.items() if lab != "n2_d2")
    assert all(r["coverage"] == 1.0 for r in cmp.values())
    for r in analysis.table.rows:
        assert cmp[r["label"]]["run_transient_g"] == pytest.approx(r["transient_g"], rel=1e-12)
    page = write_report(analysis, tmp_path / "rep", run=run).read_text(encoding="utf-8")
    assert "ROS 2 run" in page and "more than 0.001 g (n2_d2)" in page


def test_run_recording_crcs_checked(analysis, tmp_path):
    """A recording without CRCs is used with a notice; one with a flipped bit is listed as corrupt and not used."""
    sc = analysis.spacecraft
    for name, crcs in (("plain", False), ("flipped", True)):
        run_dir = tmp_path / name
        run_dir.mkdir()
        write_record(run_dir / "record", analysis.times, analysis.sc_acceleration, list(sc.labels), crcs=crcs)
        (run_dir / "run.json").write_text(json.dumps({"bag": "b", "record": "record", "state": "final"}))
    run = read_run(tmp_path / "plain")
    assert run.acc_values.shape == analysis.sc_acceleration.shape
    assert len(run.problems) == 1 and "integrity cannot be verified" in run.problems[0]
    mcap = tmp_path / "flipped" / "record" / "record.mcap"
    raw = bytearray(mcap.read_bytes())
    raw[len(raw) // 2] ^= 0x10
    mcap.write_bytes(bytes(raw))
    run = read_run(tmp_path / "flipped")
    assert run.acc_values is None
    assert len(run.problems) == 1 and "fails its CRC" in run.problems[0] and "record.mcap" in run.problems[0]

    (run_dir / "run.json").write_text("{not json")
    with pytest.raises(ValueError, match="run.json: not valid JSON"):
        read_run(run_dir)
