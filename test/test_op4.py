"""``gmss import-op4``: NASTRAN OUTPUT4 models written by pyyeti from the Galileo example, read back.

The OP4 files are written here with pyyeti's own writer (``nastran.op4.write``, ASCII and
binary) from the shipped YAML + npz models, in the Craig-Bampton / free-free modal form a
provider delivers (MAA, KAA, DTM, LTM; PHII, PHIJ); the import must give back every matrix
bit for bit (an I/O round trip), the same models, and the same coupled frequencies.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from gmss_ros.dynamics import couple
from gmss_ros.io.models import load_launch_vehicle, load_spacecraft
from gmss_ros.io.op4 import read_op4

pytestmark = pytest.mark.numerics

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"
_SCRIPT = Path(sys.executable).with_name("gmss")
GMSS = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "gmss_ros.cli"]


@pytest.fixture(scope="module")
def op4w():
    from pyyeti.nastran import op4  # pyyeti's writer (the package only reads)

    return op4


def _sc_matrices(sc) -> dict:
    """The Craig-Bampton matrices of a spacecraft as a provider delivers them (b-set first, then modes)."""
    ni, s = sc.n_interface, sc.n_modes
    dtm = np.hstack([sc.phi_ai, sc.phi_as])
    return {
        "MAA": np.block([[sc.m_ii, sc.m_is], [sc.m_is.T, np.eye(s)]]),
        "KAA": np.block([[sc.k_ii, np.zeros((ni, s))], [np.zeros((s, ni)), np.diag(sc.omega_s ** 2)]]),
        "DTM": dtm,
        "LTM": sc.member_coefficients @ dtm,
    }


def _lv_matrices(lv) -> dict:
    return {"MAA": lv.modal_mass, "KAA": np.diag(lv.omega ** 2), "PHII": lv.phi_interface, "PHIJ": lv.phi_force}


def _write(op4, path: Path, mats: dict, binary: bool) -> Path:
    op4.write(str(path), list(mats), list(mats.values()), binary=binary)
    return path


def _maps(tmp: Path, sc, lv, sc_op4: str, lv_op4: str) -> tuple[Path, Path]:
    scy = yaml.safe_load((CONFIG / "galileo_sc.yaml").read_text())
    scmap = {"kind": "spacecraft", "format": "op4", "format_version": 1, "name": "galileo_sc_op4",
             "units": scy["units"], "op4": sc_op4, "interface": list(sc.interface_labels), "dofs": list(sc.labels),
             "members": [{"label": m["label"], "units": m["units"]} for m in scy["members"]],
             "nodes": scy["nodes"], "damping": {"zeta_s": 0.01}}
    lvmap = {"kind": "launch_vehicle", "format": "op4", "format_version": 1, "name": "galileo_lv_op4",
             "units": scy["units"], "op4": lv_op4, "modes": list(lv.mode_labels),
             "interface": list(lv.interface_labels), "forcing": list(lv.force_labels),
             "damping": {"rigid": 0.0, "elastic": 0.01}}
    a, b = tmp / "sc_map.yaml", tmp / "lv_map.yaml"
    a.write_text(yaml.safe_dump(scmap))
    b.write_text(yaml.safe_dump(lvmap))
    return a, b


def gmss(*args, cwd=None):
    env = dict(os.environ, PYTHONWARNINGS="ignore::DeprecationWarning", MPLBACKEND="Agg")
    return subprocess.run([*GMSS, *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd or REPO,
                          timeout=120)


def one_line_error(r, command="import-op4") -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"gmss {command}: error: "), lines[0]
    assert "Traceback" not in r.stderr
    return lines[0]


@pytest.mark.parametrize("binary", [True, False], ids=["binary", "ascii"])
def test_galileo_op4_round_trip(op4w, models, tmp_path, binary):
    sc, lv = models.spacecraft, models.launch_vehicle
    scm, lvm = _sc_matrices(sc), _lv_matrices(lv)
    _write(op4w, tmp_path / "sc.op4", scm, binary)
    _write(op4w, tmp_path / "lv.op4", lvm, binary)
    # every matrix comes back bit for bit (16 digits in ASCII: 17 significant, enough for float64)
    for f, mats in (("sc.op4", scm), ("lv.op4", lvm)):
        got = read_op4(tmp_path / f)
        assert list(got) == list(mats)
        for k, v in mats.items():
            assert got[k].dtype == np.float64 and np.array_equal(got[k], v), (f, k)
    scmap, lvmap = _maps(tmp_path, sc, lv, "sc.op4", "lv.op4")
    r = gmss("import-op4", scmap, "-o", tmp_path / "out" / "sc.yaml")
    assert r.returncode == 0, r.stderr
    assert "result: OK" in r.stdout, r.stdout
    assert "MAA 21x21" in r.stdout and "wrote" in r.stdout
    r = gmss("import-op4", lvmap, "-o", tmp_path / "out" / "lv.yaml")
    assert r.returncode == 0, r.stderr
    assert "63 modes, 6 rigid-body, 57 elastic" in r.stdout
    sc2 = load_spacecraft(tmp_path / "out" / "sc.yaml")
    lv2 = load_launch_vehicle(tmp_path / "out" / "lv.yaml")
    # the same models: stored partitions exactly, omega = sqrt(omega^2) to round-off
    for k in ("m_ii", "m_is", "k_ii", "phi_ai", "phi_as", "zeta_s", "c_ii"):
        assert np.array_equal(getattr(sc2, k), getattr(sc, k)), k
    np.testing.assert_allclose(sc2.omega_s, sc.omega_s, rtol=1e-15)
    np.testing.assert_allclose(sc2.m_ii_res, sc.m_ii_res, rtol=0, atol=1e-12 * np.abs(sc.m_ii).max())
    assert sc2.labels == sc.labels and sc2.interface_labels == sc.interface_labels
    assert sc2.member_labels == sc.member_labels
    np.testing.assert_array_equal(sc2.interface_coords, sc.interface_coords)
    # member loads per Craig-Bampton coordinate are the LTM: C_ba DTM reproduces it to round-off
    ltm = scm["LTM"]
    np.testing.assert_allclose(sc2.member_coefficients @ scm["DTM"], ltm, rtol=0, atol=1e-11 * np.abs(ltm).max())
    for k in ("modal_mass", "phi_interface", "phi_force", "zeta"):
        assert np.array_equal(getattr(lv2, k), getattr(lv, k)), k
    np.testing.assert_allclose(lv2.omega, lv.omega, rtol=1e-15)
    assert lv2.mode_labels == lv.mode_labels and tuple(lv2.force_labels) == tuple(lv.force_labels)
    # coupled frequencies unchanged (<= 1e-9 relative for the elastic modes; the six rigid ones stay ~0)
    f0 = np.sort(couple(lv, sc).frequencies_hz())
    f1 = np.sort(couple(lv2, sc2).frequencies_hz())
    el = f0 > 1e-3
    assert el.sum() == f0.size - 6
    np.testing.assert_allclose(f1[el], f0[el], rtol=1e-9)
    assert np.all(np.abs(f1[~el]) < 1e-3)
    # and the command line uses them as any model file
    r = gmss("frequencies", "--sc", tmp_path / "out" / "sc.yaml", "--lv", tmp_path / "out" / "lv.yaml", "--json")
    assert r.returncode == 0, r.stderr
    fc = np.array(json.loads(r.stdout)["coupled_hz"])
    np.testing.assert_allclose(np.sort(fc)[el], f0[el], rtol=1e-9)


def test_damping_from_baa_and_op4_option(op4w, models, tmp_path):
    """A delivered modal damping matrix BAA = blockdiag(c_ii, 2 zeta omega) replaces the map's damping."""
    sc, lv = models.spacecraft, models.launch_vehicle
    mats = _sc_matrices(sc)
    ni, s = sc.n_interface, sc.n_modes
    zeta = np.linspace(0.005, 0.03, s)
    c_ii = 1e-3 * sc.k_ii
    mats["BAA"] = np.block([[c_ii, np.zeros((ni, s))], [np.zeros((s, ni)), np.diag(2 * zeta * sc.omega_s)]])
    _write(op4w, tmp_path / "delivered.op4", mats, True)
    scmap, _ = _maps(tmp_path, sc, lv, "missing.op4", "missing.op4")
    data = yaml.safe_load(scmap.read_text())
    del data["damping"]
    scmap.write_text(yaml.safe_dump(data))
    r = gmss("import-op4", scmap, "-o", tmp_path / "sc.yaml", "--op4", tmp_path / "delivered.op4")
    assert r.returncode == 0, r.stderr
    sc2 = load_spacecraft(tmp_path / "sc.yaml")
    np.testing.assert_allclose(sc2.zeta_s, zeta, rtol=1e-14)
    assert np.array_equal(sc2.c_ii, c_ii)


def _cut_matrix(op4w, tmp: Path, mats: dict, binary: bool, k: int) -> tuple[Path, str]:
    """The file cut in the middle of matrix ``k``: its byte range from each matrix written alone."""
    sizes = []
    for j, (name, m) in enumerate(mats.items()):
        sizes.append(_write(op4w, tmp / f"one{j}.op4", {name: m}, binary).stat().st_size)
    full = _write(op4w, tmp / "full.op4", mats, binary).read_bytes()
    assert len(full) == sum(sizes)  # the matrices follow one another
    start = sum(sizes[:k])
    cut = tmp / f"cut_{'b' if binary else 'a'}{k}.op4"
    cut.write_bytes(full[:start + sizes[k] // 2])
    return cut, list(mats)[k]


@pytest.mark.parametrize("binary", [True, False], ids=["binary", "ascii"])
def test_bad_op4_files_one_line_naming_file_and_matrix(op4w, models, tmp_path, binary):
    sc, lv = models.spacecraft, models.launch_vehicle
    mats = _sc_matrices(sc)
    scmap, _ = _maps(tmp_path, sc, lv, "sc.op4", "lv.op4")
    out = tmp_path / "out.yaml"
    for k in (0, 2, 3):  # truncated inside MAA, DTM, LTM
        cut, name = _cut_matrix(op4w, tmp_path, mats, binary, k)
        r = gmss("import-op4", scmap, "-o", out, "--op4", cut)
        line = one_line_error(r)
        assert r.returncode == 2 and str(cut) in line and f"matrix {name}:" in line and "truncated" in line, line
    # a file cut just before its last end record (ASCII) or its last bytes (binary)
    full = _write(op4w, tmp_path / "sc.op4", mats, binary).read_bytes()
    cut = tmp_path / "end.op4"
    cut.write_bytes(full[:-30])
    r = gmss("import-op4", scmap, "-o", out, "--op4", cut)
    line = one_line_error(r)
    assert r.returncode == 2 and "matrix LTM:" in line and "end.op4" in line, line
    # wrong matrix names: the map names one the file does not hold
    data = yaml.safe_load(scmap.read_text())
    data["matrices"] = {"mass": "MHH"}
    bad_map = tmp_path / "bad_map.yaml"
    bad_map.write_text(yaml.safe_dump(data))
    r = gmss("import-op4", bad_map, "-o", out)
    line = one_line_error(r)
    assert r.returncode == 2 and "sc.op4: matrix MHH: not in the file" in line and "DTM, KAA, LTM, MAA" in line
    # a file whose matrices are named otherwise (MGG instead of MAA): same message, naming what it holds
    renamed = {("MGG" if k == "MAA" else k): v for k, v in mats.items()}
    _write(op4w, tmp_path / "renamed.op4", renamed, binary)
    r = gmss("import-op4", scmap, "-o", out, "--op4", tmp_path / "renamed.op4")
    line = one_line_error(r)
    assert r.returncode == 2 and "renamed.op4: matrix MAA: not in the file" in line and "MGG" in line, line
    # a non-symmetric mass
    asym = dict(mats)
    asym["MAA"] = mats["MAA"].copy()
    off = np.triu(np.abs(mats["MAA"]), 1)
    i, j = np.unravel_index(int(np.argmax(off)), off.shape)  # the largest coupling term, 0.1 % off
    asym["MAA"][i, j] *= 1.001
    _write(op4w, tmp_path / "asym.op4", asym, binary)
    r = gmss("import-op4", scmap, "-o", out, "--op4", tmp_path / "asym.op4")
    line = one_line_error(r)
    assert r.returncode == 2 and f"asym.op4: matrix MAA: mass is not symmetric: entry ({i + 1}, {j + 1})" in line, line
    # a wrong shape (DTM rows vs the map's dofs)
    short = dict(mats, DTM=mats["DTM"][:-1])
    _write(op4w, tmp_path / "short.op4", short, binary)
    r = gmss("import-op4", scmap, "-o", out, "--op4", tmp_path / "short.op4")
    line = one_line_error(r)
    assert r.returncode == 2 and "short.op4: matrix DTM: expected shape (21, 21)" in line, line
    assert not out.exists() and not out.with_suffix(".npz").exists()  # nothing written on any of these


def test_failed_model_check_exit_1_nothing_written(op4w, models, tmp_path):
    """k_ii that resists a rigid motion of the interface: the import's model check FAILS (exit 1)."""
    sc, lv = models.spacecraft, models.launch_vehicle
    mats = _sc_matrices(sc)
    ni = sc.n_interface
    mats["KAA"] = mats["KAA"].copy()
    mats["KAA"][:ni, :ni] += 1e-3 * np.abs(sc.k_ii).max() * np.eye(ni)
    _write(op4w, tmp_path / "sc.op4", mats, True)
    scmap, _ = _maps(tmp_path, sc, lv, "sc.op4", "lv.op4")
    out = tmp_path / "sc.yaml"
    r = gmss("import-op4", scmap, "-o", out)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "model check FAILED" in r.stderr and not out.exists() and not out.with_suffix(".npz").exists()
    r = gmss("import-op4", scmap, "-o", out, "--keep-failed")
    assert r.returncode == 1 and out.exists() and "written anyway" in r.stderr
    # a failed import with --overwrite leaves the model that was there untouched
    _write(op4w, tmp_path / "good.op4", _sc_matrices(sc), True)
    assert gmss("import-op4", scmap, "-o", out, "--op4", tmp_path / "good.op4", "--overwrite").returncode == 0
    before = (out.read_bytes(), out.with_suffix(".npz").read_bytes())
    r = gmss("import-op4", scmap, "-o", out, "--overwrite")
    assert r.returncode == 1 and (out.read_bytes(), out.with_suffix(".npz").read_bytes()) == before
    assert not list(tmp_path.glob(".gmss-import-*"))  # no staging left behind
