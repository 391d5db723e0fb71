"""make_bag: CSV/.npy force histories -> force bag, with validation of every bad-input path."""
import argparse
import re
from pathlib import Path

import numpy as np
import pytest

from gmss_ros.io.bag import read_force_bag
from gmss_ros.cli import make_bag as make_bag_verb
from gmss_ros.io.make_bag import make_bag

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


def _lv_model(tmp_path, phi, labels=None, name="lv"):
    """A small launch-vehicle model file (YAML + npz) whose phi_force is ``phi`` (n_J, L); returns the YAML path."""
    import yaml

    n_j, n = phi.shape
    rng = np.random.default_rng(n)
    labels = labels or [f"M{k + 1}" for k in range(n)]
    np.savez(tmp_path / f"{name}.npz", modal_mass=np.eye(n), omega=2 * np.pi * np.linspace(5, 50, n),
             phi_interface=rng.normal(size=(3, n)), phi_force=phi)
    doc = {"kind": "launch_vehicle", "format_version": 1, "name": name,
           "units": {"length": "m", "mass": "kg", "force": "N", "time": "s", "angle": "rad"},
           "representation": "modal", "matrices": f"{name}.npz", "damping": {"elastic": 0.01},
           "modes": labels, "interface": ["n6_d1", "n6_d2", "n6_d3"],
           "forcing": [f"n{200 + j}_d1" for j in range(n_j)]}
    (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path / f"{name}.yaml"


def _modal_by_hand(f, phi):
    """F_l = sum_J Phi_Jl F_J, sample by sample (independent of the matrix product in make_bag)."""
    out = np.zeros((f.shape[0], phi.shape[1]))
    for k in range(f.shape[0]):
        for l_ in range(phi.shape[1]):
            out[k, l_] = sum(phi[j, l_] * f[k, j] for j in range(phi.shape[0]))
    return out


def test_forces_csv_with_header_and_phi_csv(tmp_path):
    """Force columns and the phi CSV's mode columns in shuffled orders: matched by name to the LV's labels."""
    t, f = _forces()
    phi = _phi()
    lv = _lv_model(tmp_path, phi, labels=["lv_1", "lv_2", "lv_3"])  # forcing DOFs n200_d1 .. n203_d1
    forcing = [f"n{200 + j}_d1" for j in range(4)]
    perm = [2, 0, 3, 1]
    fcsv = _write_csv(tmp_path / "forces.csv", np.column_stack([f[:, perm], t]), [forcing[j] for j in perm] + ["time"])
    pcsv = _write_csv(tmp_path / "phi.csv", phi[:, [1, 2, 0]], ["lv_2", "lv_3", "lv_1"])
    out = make_bag(tmp_path / "bag", forces=fcsv, phi_force=pcsv, lv=lv, block_size=50, description="unit test")
    bag = read_force_bag(out)
    np.testing.assert_array_equal(bag.times, t)
    np.testing.assert_array_equal(bag.physical_force, f)  # written in the model's order
    np.testing.assert_allclose(bag.modal_force, _modal_by_hand(f, phi), rtol=1e-12, atol=1e-9)
    assert bag.channels == ["lv_1", "lv_2", "lv_3"]
    assert bag.physical_channels == forcing
    assert bag.sample_rate == pytest.approx(FS)
    assert bag.metadata["source"] == "forces.csv" and bag.metadata["description"] == "unit test"
    assert bag.metadata["input"]["phi_force"] == str(pcsv)
    # without a launch-vehicle model nothing names the forcing DOFs: refused, not matched by position
    with pytest.raises(ValueError, match=r"forces\.csv: the force columns are matched by name .* no launch-vehicle "
                                         r"model names them"):
        make_bag(tmp_path / "b2", forces=fcsv, phi_force=pcsv)
    assert not (tmp_path / "b2").exists()


def test_forces_npy_with_sample_rate_and_phi_npy(tmp_path):
    _, f = _forces(n=100, n_j=2)
    phi = _phi(n_j=2, n_modes=5)
    np.save(tmp_path / "f.npy", f)
    np.save(tmp_path / "phi.npy", phi)
    # a bare matrix names no modes: refused without an LV model, labels from the model with --lv
    with pytest.raises(ValueError, match=r"phi\.npy: a bare matrix has no mode labels .* give --lv LV\.yaml"):
        make_bag(tmp_path / "b", forces=tmp_path / "f.npy", phi_force=tmp_path / "phi.npy", sample_rate=400.0)
    assert not (tmp_path / "b").exists()
    lv = _lv_model(tmp_path, phi, labels=list("ABCDE"))
    # a .npy names no columns: refused unless --columns names them (or says they are in the model's order)
    with pytest.raises(ValueError, match=r"f\.npy: a \.npy array \(it has no header\): nothing names its columns.*"
                                         r"--columns n200_d1,n201_d1,\.\.\..*--columns model-order"):
        make_bag(tmp_path / "b", forces=tmp_path / "f.npy", phi_force=tmp_path / "phi.npy", sample_rate=400.0, lv=lv)
    out = make_bag(tmp_path / "b", forces=tmp_path / "f.npy", phi_force=tmp_path / "phi.npy", sample_rate=400.0,
                   t0=-0.1, lv=lv, columns="n201_d1,n200_d1")
    bag = read_force_bag(out)
    np.testing.assert_allclose(bag.times, -0.1 + np.arange(100) / 400.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(bag.modal_force, _modal_by_hand(f[:, ::-1], phi), rtol=1e-12, atol=1e-9)
    assert bag.channels == list("ABCDE") and bag.physical_channels == ["n200_d1", "n201_d1"]
    out = make_bag(tmp_path / "b", forces=tmp_path / "f.npy", phi_force=tmp_path / "phi.npy", sample_rate=400.0,
                   t0=-0.1, lv=lv, columns="model-order", overwrite=True)
    np.testing.assert_allclose(read_force_bag(out).modal_force, _modal_by_hand(f, phi), rtol=1e-12, atol=1e-9)
    # a matrix with the wrong number of modes for the model is refused
    np.save(tmp_path / "phi4.npy", phi[:, :4])
    with pytest.raises(ValueError, match=r"phi4\.npy: 4 column\(s\) \(modes\), but launch vehicle lv .* 5 modes"):
        make_bag(tmp_path / "b4", forces=tmp_path / "f.npy", phi_force=tmp_path / "phi4.npy", sample_rate=400.0, lv=lv,
                 columns="model-order")
    assert not (tmp_path / "b4").exists()


def test_phi_from_npz(tmp_path):
    _, f = _forces(n=20, n_j=3)
    phi = _phi(n_j=3, n_modes=2)
    np.savez(tmp_path / "lv.npz", phi_force=phi, omega=np.ones(2))
    np.save(tmp_path / "f.npy", f)
    lv = _lv_model(tmp_path, phi, name="model")
    bag = read_force_bag(make_bag(tmp_path / "b", forces=tmp_path / "f.npy", phi_force=tmp_path / "lv.npz",
                                  sample_rate=FS, lv=lv, columns="model-order"))
    np.testing.assert_allclose(bag.modal_force, f @ phi, rtol=1e-13)
    assert bag.channels == ["M1", "M2"]


def test_modal_csv_without_header_comments_and_blank_lines(tmp_path):
    t, q = _forces(n=40, n_j=2)
    body = "\n".join(f"{float(a)!r},{float(b)!r},{float(c)!r}" for a, b, c in np.column_stack([t, q]))
    (tmp_path / "q.csv").write_text("# modal forces, N\n\n" + body + "\n\n")
    with pytest.raises(ValueError, match=r"q\.csv: a CSV file without a header row: nothing names its columns"):
        make_bag(tmp_path / "b", modal=tmp_path / "q.csv")
    lv = _lv_model(tmp_path, np.ones((1, 2)), labels=["R1", "N1"])
    with pytest.raises(ValueError, match=r"q\.csv: a CSV file without a header row.*--columns time,R1,N1,\.\.\. "
                                         r"\(or --columns model-order if they are the modes of launch vehicle lv"):
        make_bag(tmp_path / "b", modal=tmp_path / "q.csv", lv=lv)
    bag = read_force_bag(make_bag(tmp_path / "b", modal=tmp_path / "q.csv", lv=lv, columns="time,N1,R1"))
    np.testing.assert_array_equal(bag.times, t)
    np.testing.assert_array_equal(bag.modal_force, q[:, ::-1])
    assert bag.physical_force is None and bag.channels == ["R1", "N1"]
    # --modal with a channel count that does not fit the LV model is refused (10 channels for a 63-mode LV)
    lv3 = _lv_model(tmp_path, np.ones((1, 3)), name="lv3")
    with pytest.raises(ValueError, match=r"q\.csv: 3 column\(s\), but --columns model-order means the time and the 3 "
                                         r"modes of launch vehicle lv3 \(4 columns"):
        make_bag(tmp_path / "b3", modal=tmp_path / "q.csv", lv=lv3, columns="model-order")
    assert not (tmp_path / "b3").exists()


def test_modal_npy_with_time_column_and_printed_times(tmp_path):
    t, q = _forces(n=64, n_j=3)
    np.save(tmp_path / "q.npy", np.column_stack([t, q]))
    lv = _lv_model(tmp_path, np.ones((1, 3)))
    bag = read_force_bag(make_bag(tmp_path / "b", modal=tmp_path / "q.npy", lv=lv, columns="model-order"))
    np.testing.assert_array_equal(bag.modal_force, q)


def _stream_accepts(bag, channels):
    """The coupling node's block check (StreamChecker, dt from /lv/event_info, default tolerance) on every block."""
    from gmss_ros.io.blocks import encode_block
    from gmss_ros.nodes.coupling import StreamChecker, event_info_dt
    from std_msgs.msg import String
    import json

    chk = StreamChecker("/lv/modal_force", channels, event_info_dt(String(data=json.dumps(bag.metadata))))
    kinds = [chk.check(encode_block(b.times, b.modal_force, bag.channels)) for b in bag.blocks()]
    return [v.message for v in kinds if not v.accepted], [v.kind for v in kinds]


@pytest.mark.parametrize("rate, decimals", [(3000.0, 6), (4096.0, 6), (7000.0, 6), (1500.0, 5)])
def test_printed_times_beyond_the_tolerance_are_refused_or_snapped_on_request(tmp_path, rate, decimals, capsys):
    """Times rounded to d decimals jitter by up to 1e-d s per step: beyond 1e-3 dt, refused with the measured
    jitter and what to do; with --uniform-time, snapped to the grid, and then the nodes' check accepts every block."""
    n = 700
    rng = np.random.default_rng(int(rate))
    exact = 0.25 + np.arange(n) / rate
    t = np.round(exact, decimals)
    q = rng.normal(size=(n, 2))
    csv = tmp_path / "q.csv"
    csv.write_text("time,R1,N1\n" + "".join(f"{a:.{decimals}f},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(t, q[:, 0], q[:, 1])))
    jitter = np.max(np.abs(np.diff(t) - (t[-1] - t[0]) / (n - 1))) * rate
    assert jitter > 1e-3  # the case of the issue: beyond the nodes' tolerance
    args = make_bag_verb.add_arguments(argparse.ArgumentParser()).parse_args([str(tmp_path / "b"), "--modal", str(csv)])
    assert make_bag_verb.main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "q.csv: line" in err and "jitter of" in err and "tolerance 1e-03" in err
    assert "--uniform-time" in err and "--sample-rate" in err and not (tmp_path / "b").exists()
    args = make_bag_verb.add_arguments(argparse.ArgumentParser()).parse_args(
        [str(tmp_path / "b"), "--modal", str(csv), "--uniform-time"])
    assert make_bag_verb.main(args) == 0
    out = capsys.readouterr().out
    assert "note:" in out and "--uniform-time" in out and "channel values unchanged" in out
    bag = read_force_bag(tmp_path / "b")
    np.testing.assert_array_equal(bag.modal_force, q)  # values untouched
    np.testing.assert_allclose(bag.times, exact, rtol=0, atol=10.0 ** -decimals)  # the grid the times were printed from
    assert bag.metadata["sample_rate_hz"] == pytest.approx(rate, rel=10.0 ** -decimals * rate / n * 4)
    bad, kinds = _stream_accepts(bag, ["R1", "N1"])
    assert bad == [] and kinds[0] == "first" and set(kinds[1:]) == {"continue"}


@pytest.mark.parametrize("rate, decimals", [(1024.0, 7), (3000.0, 7), (5000.0, 6), (333.0, 6)])
def test_printed_times_within_the_tolerance_are_accepted_as_they_are(tmp_path, rate, decimals):
    """d >= log10(1000 rate) decimals (or exact decimal steps): within the rule, stored unchanged, nodes accept."""
    n = 900
    t = np.round(-0.5 + np.arange(n) / rate, decimals)
    q = np.random.default_rng(7).normal(size=(n, 1))
    (tmp_path / "q.csv").write_text("t,R1\n" + "".join(f"{a:.{decimals}f},{float(b)!r}\n" for a, b in zip(t, q[:, 0])))
    bag = read_force_bag(make_bag(tmp_path / "b", modal=tmp_path / "q.csv", block_size=64))
    np.testing.assert_array_equal(bag.times, t)
    np.testing.assert_array_equal(bag.modal_force, q)
    bad, kinds = _stream_accepts(bag, ["R1"])
    assert bad == [] and kinds.count("first") == 1 and kinds.count("continue") == len(kinds) - 1


def test_uniform_time_refuses_a_record_that_is_really_jittered(tmp_path):
    n = 300
    rng = np.random.default_rng(5)
    t = np.arange(n) / 1000.0 + rng.uniform(-2e-6, 2e-6, n)  # 0.2 % real jitter, printed with 9 decimals
    rows = [f"{a:.9f},1.0" for a in t]
    (tmp_path / "q.csv").write_text("time,R1\n" + "\n".join(rows) + "\n")
    with pytest.raises(ValueError, match=r"q\.csv: column 1: time .* from the uniform grid .* more than the rounding "
                                         r"of 9 decimals"):
        make_bag(tmp_path / "b", modal=tmp_path / "q.csv", uniform_time=True)
    with pytest.raises(ValueError, match=r"q\.csv: line \d+, column 1 \('time'\): time step not uniform"):
        make_bag(tmp_path / "b", modal=tmp_path / "q.csv")
    assert not (tmp_path / "b").exists()


def test_cli_arguments_and_exit_codes(tmp_path, capsys):
    t, q = _forces(n=30, n_j=2)
    _write_csv(tmp_path / "q.csv", np.column_stack([t, q]), ["time", "a", "b"])
    parser = make_bag_verb.add_arguments(argparse.ArgumentParser(prog="gmss make-bag"))
    args = parser.parse_args([str(tmp_path / "ok"), "--modal", str(tmp_path / "q.csv"), "--block-size", "7"])
    assert make_bag_verb.main(args) == 0
    assert "30 samples at 200 Hz, 2 modal channel(s)" in capsys.readouterr().out
    assert read_force_bag(tmp_path / "ok").metadata["block_size"] == 7
    args = parser.parse_args([str(tmp_path / "bad"), "--forces", str(tmp_path / "q.csv")])
    assert make_bag_verb.main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("gmss make-bag: error: --forces given without --phi-force")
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
        ("time,a,b\n0,1,2\n0.01,1,2\n0.02,1,2\n0.04,1,2\n0.05,1,2\n", r"line 5, column 1 \('time'\): time step not uniform: step 3 .* is 0.02 s against dt=0.0125 s"),
        ("time,a\n0,1\n", r"only one sample"),
        ("t\n0.0\n0.1\n", r"only a time column; at least one channel is needed"),
        ("0.0,1\n0.1,2\n", r"a CSV file without a header row: nothing names its columns"),
        ("x,a\n0.0,1\n0.1,2\n", r"no time column \(a column named time, t, 'time \[s\]', \.\.\.\) among 'x', 'a'"),
        ("time,a,t\n0.0,1,0\n0.1,2,0.1\n", r"2 time columns \('time', 't'\); keep one"),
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
    fcsv = _write_csv(tmp_path / "f.csv", rows, ["time", "n200_d1", "n201_d1"])
    lv = _lv_model(tmp_path, _phi(n_j=2, n_modes=2))
    np.save(tmp_path / "phi.npy", _phi(n_j=3, n_modes=2))
    with pytest.raises(ValueError, match=r"phi\.npy: 3 row\(s\), but launch vehicle lv has 2 forcing DOFs \('n200_d1', "
                                         r"'n201_d1'\)"):
        make_bag(tmp_path / "out", forces=fcsv, phi_force=tmp_path / "phi.npy", lv=lv)
    lv3 = _lv_model(tmp_path, _phi(n_j=3, n_modes=2), name="lv3")
    with pytest.raises(ValueError, match=r"f\.csv: its forcing DOF 'n202_d1' has no column \(columns are matched by "
                                         r"name to the 3 forcing DOFs of launch vehicle lv3"):
        make_bag(tmp_path / "out", forces=fcsv, phi_force=tmp_path / "phi.npy", lv=lv3)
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
    with pytest.raises(ValueError, match="exactly one of --forces"):
        make_bag(tmp_path / "out")
    with pytest.raises(ValueError, match="exactly one of --forces"):
        make_bag(tmp_path / "out", forces=q, modal=q, phi_force=tmp_path / "phi.npy")
    with pytest.raises(ValueError, match="--phi-force is only used with --forces"):
        make_bag(tmp_path / "out", modal=q, phi_force=tmp_path / "phi.npy")
    with pytest.raises(ValueError, match=r"column 1 is named 'time' \(a time column\) but --sample-rate was also given"):
        make_bag(tmp_path / "out", modal=q, sample_rate=100.0)
    with pytest.raises(ValueError, match="--sample-rate must be a finite number > 0"):
        make_bag(tmp_path / "out", modal=tmp_path / "phi.npy", sample_rate=-1.0)
    with pytest.raises(FileNotFoundError, match=r"missing\.csv: --modal file not found"):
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
    np.savetxt(csv, np.column_stack([times[:n], F_J[:n]]), delimiter=",", header="t,n200_d1,n200_d2,n200_d3",
               comments="")
    make_bag(tmp_path / "bag", forces=csv, phi_force=lv_file)
    bag = read_force_bag(tmp_path / "bag")
    lv = load_launch_vehicle(lv_file)
    np.testing.assert_allclose(bag.modal_force, F_J[:n] @ lv.phi_force, rtol=1e-12, atol=1e-6)
    assert list(bag.channels) == list(lv.mode_labels)


def test_uniform_time_recovers_the_rate_the_printed_times_round(tmp_path):
    """3 kHz printed with 6 decimals: the rounded end points give 2999.999 Hz; the grid is k / 3000 Hz."""
    from gmss_ros.io.force_bag_rules import uniform_grid_from_printed_times

    t_true = np.arange(3000) / 3000.0
    printed = np.array([float(f"{x:.6f}") for x in t_true])
    grid = uniform_grid_from_printed_times(printed, 6)
    np.testing.assert_allclose(grid, t_true, rtol=0, atol=4 * np.finfo(float).eps)
    # a rate that no short decimal describes still gets the grid through the end points
    t_odd = np.arange(500) / 2718.2818284
    grid = uniform_grid_from_printed_times(np.round(t_odd, 7), 7)
    assert np.max(np.abs(grid - t_odd)) <= 1e-7
