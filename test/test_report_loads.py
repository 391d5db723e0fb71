"""In the report and on the command line: loads, the paper's columns only beside the shipped example,
the ratio floor, the SRS grid of /gmss/envelope, a user's spec curve, modal-force units, the modes table, and the
page as headless Chromium renders it.

Truth: the physical-model checks of the load numbers are in test_loads.py; here the report must show those same
rows (table1 on the same forces), the SRS grid must be the node's (its parameter table), spec exceedances are
checked against a spec placed by hand above / below the computed SRS, and Chromium (a real browser) says whether
every image loads and every column of the modes table has its header.
"""
import dataclasses
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from gmss_ros.dynamics import G0
from gmss_ros.dynamics.monitor import table1
from gmss_ros.report import read_spec, run_analysis, spec_exceedance, srs_envelopes, write_report

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def analysis(models):
    t, f, ch = models.event
    n = 1001  # 1 s
    modal = models.launch_vehicle.modal_force_from(f[:n])
    return run_analysis(models.spacecraft, models.launch_vehicle, t[:n], modal, physical_force=f[:n],
                        physical_channels=list(ch), block_size=400, source="slice")


@pytest.fixture(scope="module")
def report(analysis, tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "r"
    spec_file = out.parent / "spec_g.csv"
    f, S = srs_envelopes(analysis)
    # a spec in g: 1.5 x the largest SRS of n1_d1 everywhere, except a notch at 10 Hz below the n1_d3 SRS there
    k10 = int(np.argmin(np.abs(f - 10.0)))
    lev = np.full(f.size, 1.5 * S.max() / G0)
    lev[k10] = 0.5 * S[k10, 2] / G0
    np.savetxt(spec_file, np.column_stack([f, lev]), delimiter=",", header="frequency_hz,level_g", comments="")
    index = write_report(analysis, out, spec=read_spec(spec_file))
    return out, index.read_text(encoding="utf-8"), f, S, k10


def test_load_tables_in_the_report_equal_table1(analysis, models, report):
    out, page, *_ = report
    assert set(analysis.tables) == {"acceleration", "interface_force", "member_load"}
    dt = analysis.dt
    for q in ("interface_force", "member_load"):
        with pytest.warns(RuntimeWarning):
            want = table1(models.spacecraft, models.launch_vehicle, analysis.modal_force, dt, quantity=q).rows
        got = json.loads((out / f"table1_{q}.json").read_text())
        assert [g["label"] for g in got] == [w["label"] for w in want]
        # streamed blocks vs one batch: round-off, absolute for entries that are zero in theory (~1e-12 of the largest)
        tol = 1e-9 * max(w["bound"] for w in want)
        for g, w in zip(got, want):
            assert g["transient"] == pytest.approx(w["transient"], rel=1e-9, abs=tol)
            assert g["bound"] == pytest.approx(w["bound"], rel=1e-9, abs=tol)
            if w["transient"] > tol:  # (4 printed digits of a round-off-level value are round-off)
                assert f"<td class='l'>{w['label']}</td><td>{w['unit']}</td><td>{w['transient']:.4g}</td>" in page
        assert (out / f"{q}.png").read_bytes()[:4] == b"\x89PNG"
    for head in ("Governing tuning", "Time of peak [s]", "Eq. 33", "Eq. 34"):
        assert head in page
    assert "<td>N m</td>" in page and "Interface forces on the spacecraft (Eq. 11)" in page
    # accelerations: the same extra columns; no paper columns beside this (not shipped-example) record
    assert "Paper transient" not in page and "Paper shock spectra" not in page
    assert "not the shipped example" in page


def test_paper_columns_only_for_the_shipped_example(analysis, tmp_path):
    page = write_report(dataclasses.replace(analysis, paper=True), tmp_path / "p").read_text(encoding="utf-8")
    assert "Paper transient [g]" in page and "<td>2.30</td>" in page


def test_ratio_floor_dash_and_footnote_in_the_page(analysis, tmp_path):
    from gmss_ros.dynamics.monitor import Row, Table1

    rows = list(analysis.table.rows)
    r0 = rows[1]
    rows[1] = Row(**{**dict(r0), "transient_g": 0.004, "bound_g": 0.0316, "ratio": 7.9})
    tbl = Table1(rows=rows, bounds=analysis.table.bounds, transient_peak=analysis.table.transient_peak,
                 meta=analysis.table.meta, t_peak=analysis.table.t_peak, governing=analysis.table.governing)
    a = dataclasses.replace(analysis, table=tbl, tables={**analysis.tables, "acceleration": tbl})
    page = write_report(a, tmp_path / "f").read_text(encoding="utf-8")
    assert "<td class='ok'>—</td>" in page and "7.90" not in page
    assert "below the ratio floor" in page


def test_srs_grid_is_the_envelope_grid_and_reaches_below_the_lowest_coupled_mode(analysis, report):
    from gmss_ros.dynamics.srs import srs_grid
    from gmss_ros.nodes.params import BOUNDS

    out, page, f, S, _ = report
    prm = {p.name: p.default for p in BOUNDS.parameters}
    np.testing.assert_array_equal(f, srs_grid(prm["srs_f_min"], prm["srs_f_max"], prm["srs_points_per_octave"],
                                              analysis.sample_rate))
    lowest = analysis.coupled_hz[analysis.coupled_hz >= 1e-3][0]
    assert 0.72 < lowest < 0.74 and f[0] < lowest  # the paper's example: 0.73 Hz
    csv = np.loadtxt(out / "srs.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(csv[:, 1:], S, rtol=1e-5)  # m/s^2, as /gmss/envelope
    head = (out / "srs.csv").read_text().splitlines()[0]
    assert head.startswith("frequency_hz,n1_d1 [m/s^2]")
    assert "/gmss/envelope" in page and "m/s²" in page


def test_spec_curve_exceedance(report):
    out, page, f, S, k10 = report
    check = json.loads((out / "spec_check.json").read_text())
    by = {c["label"]: c for c in check}
    # the notch at 10 Hz is below half of the n1_d3 SRS there: exceeded 2x at 10 Hz; elsewhere the spec is 1.5x
    # the largest SRS, so n1_d3's worst ratio is exactly that of the notch
    assert by["n1_d3"]["exceeds"] and by["n1_d3"]["at_hz"] == pytest.approx(f[k10])
    assert by["n1_d3"]["worst_ratio"] == pytest.approx(2.0, rel=1e-5)
    assert all(c["n_checked"] == f.size for c in check)
    assert "the SRS exceeds the spec" in page and "spec_g.csv" in page


def test_spec_files_in_g_and_m_s2_and_bad_ones(tmp_path):
    g = tmp_path / "g.csv"
    g.write_text("frequency_hz,level_g\n1,1\n100,2\n", encoding="utf-8")
    m = tmp_path / "m.csv"
    m.write_text("1,9.80665\n100,19.6133\n", encoding="utf-8")
    sg, sm = read_spec(g), read_spec(m)
    np.testing.assert_allclose(sg.level, sm.level)
    assert sg.at(np.array([10.0]))[0] == pytest.approx(G0 * 2 ** 0.5)  # log-log midpoint
    assert np.isnan(sg.at(np.array([0.5, 200.0]))).all()
    rows = spec_exceedance(sg, np.array([0.5, 10.0]), np.array([[5.0], [2.0 * G0 * 2 ** 0.5]]), ["x"])
    assert rows[0]["exceeds"] and rows[0]["n_checked"] == 1 and rows[0]["worst_ratio"] == pytest.approx(2.0)
    for text, match in (("frequency_hz,level\n1,2\n", "at least 2 points"), ("f,l\n1,2\n0.5,3\n", "increasing"),
                        ("1,2\n2,abc\n", "data line 2: not numbers"), ("1,2\n2,-1\n", "positive"),
                        ("1;2\n3;4\n", "expected 2 columns")):
        bad = tmp_path / "bad.csv"
        bad.write_text(text, encoding="utf-8")
        with pytest.raises(ValueError, match=match) as exc:
            read_spec(bad)
        assert str(exc.value).startswith(str(bad)) and "\n" not in str(exc.value)


def test_gmss_report_spec_option_bad_file_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "spec.csv"
    bad.write_text("frequency_hz,level\n10,abc\n", encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "gmss_ros.cli", "report", "-o", str(tmp_path / "r"), "--spec",
                           str(bad), "-q"], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "spec.csv" in proc.stderr and "not numbers" in proc.stderr
    assert not (tmp_path / "r").exists()


def test_modal_force_units_and_modes_table_headers(report):
    out, page, *_ = report
    assert "N/&radic;kg" in page and "mass-normalised" in page
    cols = re.search(r"<div class='cols'>(.*?)</div>", page, re.S).group(1)
    tables = re.findall(r"<table>(.*?)</table>", cols, re.S)
    assert len(tables) == 4 and all(t.startswith("<tr><th>Mode</th><th>f [Hz]</th></tr>") for t in tables)


def test_report_imports_no_rclpy_and_uses_the_topic_names():
    code = ("import sys, gmss_ros.report, gmss_ros.nodes.topics as t; "
            "assert not [m for m in sys.modules if m.split('.')[0] == 'rclpy'], 'rclpy imported'; "
            "import gmss_ros.report.runs as r, inspect; src = inspect.getsource(r); "
            "assert '\"/sc/acceleration\"' not in src and 't.ACCELERATION' not in src and 'topics.ACCELERATION' in src")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


#: Injected into a copy of the page: once loaded, report every image's load state, the modes table's column
#: headers (each at the top of its column) and the page width, as JSON in <pre id="gmss-check">.
_PROBE = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); }).map(function (i) { return i.alt; });
  var cols = Array.prototype.slice.call(document.querySelectorAll('.cols > table'));
  var heads = cols.map(function (t) { var h = t.querySelector('tr:first-child th'); return h ? h.getBoundingClientRect().top : null; });
  var r = document.createElement('pre'); r.id = 'gmss-check';
  r.textContent = JSON.stringify({n: imgs.length, bad: bad, heads: heads,
    widths: imgs.map(function (i) { return i.naturalWidth; }),
    scroll: document.documentElement.scrollWidth, view: window.innerWidth});
  document.body.appendChild(r);
});
</script>"""


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def test_report_renders_in_headless_chromium(report):
    """Every image loads, the four modes columns each show their header on one line, nothing overflows."""
    exe = _chromium()
    if exe is None:
        pytest.skip("headless Chromium check of the report HTML skipped: no chromium on PATH (Debian: "
                    "apt-get install -y chromium; .ci/run installs it when run as root)")
    out, page, *_ = report
    probe = out / "chromium_check.html"
    probe.write_text(page.replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={profile}", "--window-size=1280,900", "--virtual-time-budget=20000", "--dump-dom",
             probe.as_uri()], capture_output=True, text=True, timeout=180)
    m = re.search(r'<pre id="gmss-check">(.*?)</pre>', proc.stdout, re.S)
    assert m, (proc.returncode, proc.stderr[-2000:])
    res = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert res["n"] == 6 and res["bad"] == [] and min(res["widths"]) > 300, res
    heads = res["heads"]
    assert len(heads) == 4 and None not in heads and max(heads) - min(heads) < 1.0, heads
    assert res["scroll"] <= res["view"], res  # no horizontal overflow at 1280 px
