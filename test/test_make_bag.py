"""make_bag: CSV/.npy force histories -> force bag, with validation of every bad-input path."""
import argparse
import re
from pathlib import Path

import numpy as np
import pytest

from gmss_ros.io.bag import read_force_bag
from gmss_ros.io.make_bag import add_make_bag_arguments, make_bag, run_make_bag

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

FS = 200.0


def _forces(n=321, n_j=4, seed=11):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    f = rng.normal(scale=5e3, size=(n, n_j))
    return t, f


def _phi(n_j=4, n_modes=3, seed=12):
    return np.random.default_rng(seed).normal(size=(n_j, n_modes))


def _write_csv(path, rows, header=None, fmt="{!r}"):
    lines = [] if header is None else [",".join(header)]
    lines += [",".join(fmt.format(float(x)) for x in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def _modal_by_hand(f, phi):
    """F_l = sum_J Phi_Jl F_J, sample by sample (independent of the matrix product in make_bag)."""
    out = np.zeros((f.shape[0], phi.shape[1]))
    for k in range(f.shape[0]):
        for l_ in range(phi.shape[1]):
            out[k, l_] = sum(phi[j, l_] * f[k, j] for j in range(phi.shape[0]))
    return out


def test_forces_csv_with_header_and_phi_csv(tmp_path):
    t, f = _forces()
    phi = _phi()
    fcsv = _write_csv(tmp_path / "forces.csv", np.column_stack([t, f]), ["time", "Fx_1", "Fx_2", "Fz_1", "Fz_2"])
    pcsv = _write_csv(tmp_path / "phi.csv", phi, ["lv_1", "lv_2", "lv_3"])
    out = make_bag(tmp_path / "bag", forces=fcsv, phi_force=pcsv, block_size=50, description="unit test")
    bag = read_force_bag(out)
    np.testing.assert_array_equal(bag.times, t)
    np.testing.assert_array_equal(bag.physical_force, f)
    np.testing.assert_allclose(bag.modal_force, _modal_by_hand(f, phi), rtol=1e-12, atol=1e-9)
    assert bag.channels == ["lv_1", "lv_2", "lv_3"]
    assert bag.physical_channels == ["Fx_1", "Fx_2", "Fz_1", "Fz_2"]
    assert bag.sample_rate == pytest.approx(FS)
    assert bag.metadata["source"] == "forces.csv" and bag.metadata["description"] == "unit test"
    assert bag.metadata["input"]["phi_force"] == str(pcsv)


def test_forces_npy_with_sample_rate_and_phi_npy(tmp_path):
    _, f = _forces(n=100, n_j=2)
    phi = _phi(n_j=2, n_modes=5)
    np.save(tmp_path / "f.npy", f)
    np.save(tmp_path / "phi.npy", phi)
    out = make_bag(tmp_path / "b", forces=tmp_path / "f.npy", phi_force=tmp_path / "phi.npy", sample_rate=400.0, t0=-0.1)
    bag = read_force_bag(out)
    np.testing.assert_allclose(bag.times, -0.1 + np.arange(100) / 400.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(bag.modal_force, _modal_by_hand(f, phi), rtol=1e-12, atol=1e-9)
    assert bag.channels == [f"mode_{k}" for k in range(1, 6)] and bag.physical_channels == ["F_1", "F_2"]


def test_phi_from_npz(tmp_path):
    _, f = _forces(n=20, n_j=3)
    phi = _phi(n_j=3, n_modes=2)
    np.savez(tmp_path / "lv.npz", phi_force=phi, omega=np.ones(2))
    np.save(tmp_path / "f.npy", f)
    bag = read_force_bag(make_bag(tmp_path / "b", forces=tmp_path / "f.npy", phi_force=tmp_path / "lv.npz", sample_rate=FS))
    np.testing.assert_allclose(bag.modal_force, f @ phi, rtol=1e-13)


def test_modal_csv_without_header_comments_and_blank_lines(tmp_path):
    t, q = _forces(n=40, n_j=2)
    body = "\n".join(f"{float(a)!r},{float(b)!r},{float(c)!r}" for a, b, c in np.column_stack([t, q]))
    (tmp_path / "q.csv").write_text("# modal forces, N\n\n" + body + "\n\n")
    bag = read_force_bag(make_bag(tmp_path / "b", modal=tmp_path / "q.csv"))
    np.testing.assert_array_equal(bag.times, t)
    np.testing.assert_array_equal(bag.modal_force, q)
    assert bag.physical_force is None and bag.channels == ["mode_1", "mode_2"]


def test_modal_npy_with_time_column_and_printed_times(tmp_path):
    t, q = _forces(n=64, n_j=3)
    np.save(tmp_path / "q.npy", np.column_stack([t, q]))
    bag = read_force_bag(make_bag(tmp_path / "b", modal=tmp_path / "q.npy"))
    np.testing.assert_array_equal(bag.modal_force, q)
    # 3 kHz times printed with 6 decimals are uniform within the tolerance
    t3 = np.round(np.arange(30) / 3000.0, 6)
    _write_csv(tmp_path / "q3.csv", np.column_stack([t3, np.ones(30)]), ["time [s]", "m"], fmt="{:.6f}")
    assert read_force_bag(make_bag(tmp_path / "b3", modal=tmp_path / "q3.csv")).sample_rate == pytest.approx(3000, rel=1e-4)


def test_cli_arguments_and_exit_codes(tmp_path, capsys):
    t, q = _forces(n=30, n_j=2)
    _write_csv(tmp_path / "q.csv", np.column_stack([t, q]), ["time", "a", "b"])
    parser = add_make_bag_arguments(argparse.ArgumentParser(prog="gmss make-bag"))
    args = parser.parse_args([str(tmp_path / "ok"), "--modal", str(tmp_path / "q.csv"), "--block-size", "7"])
    assert run_make_bag(args) == 0
    assert "30 samples at 200 Hz, 2 modal channel(s)" in capsys.readouterr().out
    assert read_force_bag(tmp_path / "ok").metadata["block_size"] == 7
    args = parser.parse_args([str(tmp_path / "bad"), "--forces", str(tmp_path / "q.csv")])
    assert run_make_bag(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("gmss make-bag: error: forces given without phi_force")
    assert not (tmp_path / "bad").exists()
    with pytest.raises(SystemExit):
        parser.parse_args([str(tmp_path / "x"), "--modal", "a.csv", "--forces", "b.csv"])


# --------------------------------------------------------------------------- bad input


def _good_rows(n=10):
    t, f = _forces(n=n, n_j=2)
    return np.column_stack([t, f])


@pytest.mark.parametrize(
    "text, match",
    [
        ("time,a,b\n0,1,2\n0.005,1\n", r"line 3: ragged row with 2 fields, expected 3 \(as on line 1\)"),
        ("time,a,b\n0,1,2\n0.005,nan,2\n", r"line 3, column 2 \('a'\): value 'nan' is not finite"),
        ("0,1,2\n0.005,1,-inf\n", r"line 2, column 3: value '-inf' is not finite"),
        ("time,a,b\n0,1,2\n0.005,1,2x\n", r"line 3, column 3 \('b'\): cannot parse '2x' as a number"),
        ("time,a,b\n0,1,2\n0.005,,2\n", r"line 3, column 2 \('a'\): empty field"),
        ("", r"no data rows \(file is empty\)"),
        ("# only a comment\n\n", r"no data rows \(file is empty\)"),
        ("time,a,b\n", r"no data rows \(only a header\)"),
        ("time,a,a\n0,1,2\n", r"line 1: duplicate column names"),
        ("time,a,b\n0,1,2\n0.01,1,2\n0.01,1,2\n", r"line 4, column 1 \('time'\): time 0.01 s is not greater than the previous"),
        ("time,a,b\n0,1,2\n0.01,1,2\n0.02,1,2\n0.04,1,2\n0.05,1,2\n", r"line 5, column 1 \('time'\): non-uniform time step: 0.02 s"),
        ("time,a\n0,1\n", r"only one sample"),
        ("0.0\n0.1\n", r"1 column\(s\); without sample_rate column 1 must be the time"),
    ],
)
def test_bad_modal_csv(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=re.escape(str(path)) + ".*" + match):
        make_bag(tmp_path / "out", modal=path)
    assert not (tmp_path / "out").exists()


def test_wrong_channel_count_vs_phi_force(tmp_path):
    rows = _good_rows()  # 2 force channels
    fcsv = _write_csv(tmp_path / "f.csv", rows, ["time", "a", "b"])
    np.save(tmp_path / "phi.npy", _phi(n_j=3, n_modes=2))
    with pytest.raises(ValueError, match=r"f\.csv: 2 force channel\(s\) but .*phi\.npy has 3 row\(s\) \(n_J\)"):
        make_bag(tmp_path / "out", forces=fcsv, phi_force=tmp_path / "phi.npy")
    assert not (tmp_path / "out").exists()


def test_bad_phi_force(tmp_path):
    fcsv = _write_csv(tmp_path / "f.csv", _good_rows(), ["time", "a", "b"])
    pcsv = tmp_path / "phi.csv"
    pcsv.write_text("1,2\n3,nan\n")
    with pytest.raises(ValueError, match=r"phi\.csv: line 2, column 2: value 'nan' is not finite"):
        make_bag(tmp_path / "out", forces=fcsv, phi_force=pcsv)
    np.savez(tmp_path / "lv.npz", omega=np.ones(2))
    with pytest.raises(ValueError, match=r"lv\.npz: no array named 'phi_force' \(arrays: \['omega'\]\)"):
        make_bag(tmp_path / "out", forces=fcsv, phi_force=tmp_path / "lv.npz")
    assert not (tmp_path / "out").exists()


def test_bad_npy(tmp_path):
    arr = _good_rows()
    arr[4, 2] = np.nan
    np.save(tmp_path / "q.npy", arr)
    with pytest.raises(ValueError, match=r"q\.npy: row 5, column 3: value nan is not finite"):
        make_bag(tmp_path / "out", modal=tmp_path / "q.npy")
    (tmp_path / "junk.npy").write_bytes(b"not numpy")
    with pytest.raises(ValueError, match=r"junk\.npy: not a valid \.npy array file"):
        make_bag(tmp_path / "out", modal=tmp_path / "junk.npy")
    np.save(tmp_path / "e.npy", np.zeros((0, 3)))
    with pytest.raises(ValueError, match=r"e\.npy: no data rows"):
        make_bag(tmp_path / "out", modal=tmp_path / "e.npy")
    np.save(tmp_path / "s.npy", np.array(["a", "b"]))
    with pytest.raises(ValueError, match=r"s\.npy: expected a plain numeric array"):
        make_bag(tmp_path / "out", modal=tmp_path / "s.npy")
    assert not (tmp_path / "out").exists()


def test_argument_combinations_and_files(tmp_path):
    q = _write_csv(tmp_path / "q.csv", _good_rows(), ["time", "a", "b"])
    np.save(tmp_path / "phi.npy", _phi(n_j=2))
    with pytest.raises(ValueError, match="exactly one of forces"):
        make_bag(tmp_path / "out")
    with pytest.raises(ValueError, match="exactly one of forces"):
        make_bag(tmp_path / "out", forces=q, modal=q, phi_force=tmp_path / "phi.npy")
    with pytest.raises(ValueError, match="phi_force is only used with forces"):
        make_bag(tmp_path / "out", modal=q, phi_force=tmp_path / "phi.npy")
    with pytest.raises(ValueError, match=r"column 1 is named 'time' \(a time column\) but sample_rate was also given"):
        make_bag(tmp_path / "out", modal=q, sample_rate=100.0)
    with pytest.raises(ValueError, match="sample_rate must be a finite number > 0"):
        make_bag(tmp_path / "out", modal=tmp_path / "phi.npy", sample_rate=-1.0)
    with pytest.raises(FileNotFoundError, match=r"missing\.csv: no such file"):
        make_bag(tmp_path / "out", modal=tmp_path / "missing.csv")
    (tmp_path / "q.xlsx").write_text("x")
    with pytest.raises(ValueError, match=r"q\.xlsx: unsupported file type '\.xlsx'"):
        make_bag(tmp_path / "out", modal=tmp_path / "q.xlsx")
    assert not (tmp_path / "out").exists()
    make_bag(tmp_path / "out", modal=q)
    with pytest.raises(FileExistsError):
        make_bag(tmp_path / "out", modal=q)


def test_phi_force_from_a_launch_vehicle_model_file(tmp_path):
    """--phi-force may name the LV model file: its phi_force maps F_J to the modal forces."""
    from gmss_ros.io.bag import read_force_bag
    from gmss_ros.io.make_bag import make_bag
    from gmss_ros.io.models import load_event, load_launch_vehicle

    repo = Path(__file__).resolve().parents[1]
    lv_file = repo / "config" / "galileo_lv.yaml"
    times, F_J, _ = load_event(repo / "config" / "galileo_event.yaml")
    n = 300
    csv = tmp_path / "forces.csv"
    np.savetxt(csv, np.column_stack([times[:n], F_J[:n]]), delimiter=",", header="t,Fx,Fy,Fz", comments="")
    make_bag(tmp_path / "bag", forces=csv, phi_force=lv_file)
    bag = read_force_bag(tmp_path / "bag")
    lv = load_launch_vehicle(lv_file)
    np.testing.assert_allclose(bag.modal_force, F_J[:n] @ lv.phi_force, rtol=1e-12, atol=1e-6)
    assert list(bag.channels) == list(lv.mode_labels)
