"""On the command line: ``gmss table1 --quantity``, paper columns only beside the shipped example,
the ratio floor.  Truth: the library's table1 on the same forces (itself checked against the physical model in
test_loads.py) and the stated display rules."""
import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from gmss_ros.dynamics.monitor import table1
from gmss_ros.io.bag import write_force_bag

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"


def gmss(*args, cwd=None):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run([sys.executable, "-m", "gmss_ros.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=cwd or REPO, timeout=300)


@pytest.fixture(scope="module")
def short(models, tmp_path_factory):
    """The first 1.5 s of the Galileo event as a user's force bag."""
    t, f, ch = models.event
    n = int(round(1.5 / (t[1] - t[0]))) + 1
    lv = models.launch_vehicle
    modal = lv.modal_force_from(f[:n])
    path = write_force_bag(tmp_path_factory.mktemp("bags") / "user_event", t[:n], modal,
                           modal_channels=list(lv.mode_labels), physical_force=f[:n], physical_channels=list(ch))
    return {"bag": path, "modal": modal, "dt": float(t[1] - t[0])}


@pytest.mark.parametrize("quantity", ["interface_force", "member_load"])
def test_table1_quantity_json_equals_the_library(short, models, quantity):
    proc = gmss("table1", "--bag", short["bag"], "--quantity", quantity, "--json", "-q")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (1.5 s: longer than the lowest period, no "shorter than" warning)
        want = table1(models.spacecraft, models.launch_vehicle, short["modal"], short["dt"], quantity=quantity).rows
    assert [r["label"] for r in rows] == [w["label"] for w in want]
    big = max(w["bound"] for w in want)
    for r, w in zip(rows, want):
        assert r["quantity"] == quantity and r["unit"] == w["unit"] and r["unit"] in ("N", "N m")
        for k in ("transient", "bound", "eq33", "eq34"):
            assert r[k] == pytest.approx(w[k], rel=1e-9, abs=1e-9 * big), k
        assert r["tuning"] == w["tuning"] and r["t_peak"] == pytest.approx(w["t_peak"], abs=1e-9)
        if r["ratio"] is None:  # below the floor: said why
            assert "ratio floor" in r["ratio_note"] and w["transient"] < 0.01 * max(x["transient"] for x in want)
        else:
            assert r["ratio"] == pytest.approx(r["bound"] / r["transient"], rel=1e-12)
    units = {r["unit"] for r in rows}
    assert units == ({"N"} if quantity == "interface_force" else {"N", "N m"})


def test_table1_text_of_loads_and_no_paper_beside_a_user_bag(short):
    proc = gmss("table1", "--bag", short["bag"], "--quantity", "member_load", "-q")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "member loads (Eq. 33), N / N m" in out and "bus23_my_at3" in out and " N m " in out
    assert "Tuning" in out and "t peak" in out and "shock spectra = eq34" in out
    acc = gmss("table1", "--bag", short["bag"], "-q")
    assert acc.returncode == 0, acc.stderr
    assert "Paper" not in acc.stdout and "1.80" not in acc.stdout.split("Comparison")[1].split("\n\n")[0]


def test_paper_columns_beside_the_shipped_example_only(tmp_path):
    """`gmss table1` (the shipped bag and models) shows the paper's columns; the same bytes copied to a user's
    path do not count as the shipped example (the columns are about the paper's event, not a user's)."""
    from gmss_ros._paths import shipped_bag

    bag = shipped_bag()
    if bag is None:
        pytest.skip("the shipped bag bags/galileo_liftoff is not installed in this checkout")
    proc = gmss("table1", "-q")
    assert proc.returncode == 0, proc.stderr
    assert "Paper tr." in proc.stdout and "2.30" in proc.stdout
    copy = tmp_path / bag.name
    (shutil.copytree if bag.is_dir() else shutil.copy)(bag, copy)
    proc = gmss("table1", "--bag", copy, "-q")
    assert proc.returncode == 0, proc.stderr
    assert "Paper" not in proc.stdout


def test_member_load_of_a_model_without_members_is_one_line_exit_2(short, tmp_path):
    data = yaml.safe_load((CONFIG / "galileo_sc.yaml").read_text())
    data.pop("members")
    z = dict(np.load(CONFIG / data["matrices"]))
    z.pop("member_coefficients")
    np.savez(tmp_path / "sc.npz", **z)
    data["matrices"] = "sc.npz"
    sc_file = tmp_path / "sc.yaml"
    sc_file.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = gmss("table1", "--bag", short["bag"], "--sc", sc_file, "--lv", CONFIG / "galileo_lv.yaml",
                "--quantity", "member_load", "-q")
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "has no members" in lines[0] and lines[0].startswith("gmss table1: error:"), lines


def test_table1_acceleration_json_has_tuning_and_time_of_peak(short, models):
    proc = gmss("table1", "--bag", short["bag"], "--json", "-q")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = table1(models.spacecraft, models.launch_vehicle, short["modal"], short["dt"],
                     dofs=[r["label"] for r in rows])
    for r, w in zip(rows, ref.rows):
        assert r["tuning"] in (0.0, 0.05, -0.05) and 0.0 <= r["t_peak"] <= 1.5
        assert r["transient_g"] == pytest.approx(w["transient_g"], rel=1e-9)
