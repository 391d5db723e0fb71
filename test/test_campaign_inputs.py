"""Bad campaign inputs: one clear line, exit 2, before any case starts; the example generator."""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from campaign_helpers import small_campaign

REPO = Path(__file__).resolve().parents[1]
_SCRIPT = Path(sys.executable).with_name("gmss")
GMSS = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "gmss_ros.cli"]


@pytest.fixture(scope="module")
def camp_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("camp")
    small_campaign(root, n_events=2)
    return root


def _gmss(*args, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="ignore::DeprecationWarning")
    return subprocess.run([*GMSS, *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd, timeout=120)


def _variant(camp_dir: Path, tmp_path: Path, edit) -> Path:
    """A copy of the campaign (sharing its bags and models) with ``edit(data)`` applied."""
    data = yaml.safe_load((camp_dir / "campaign.yaml").read_text())
    data["events"] = [str(camp_dir / "bags" / "liftoff_*")]
    data["payloads"] = {k: (v if k == "nominal" else str(camp_dir / v)) for k, v in data["payloads"].items()}
    edit(data)
    p = tmp_path / "campaign.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def _one_line(proc) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("gmss campaign: error: ") and "Traceback" not in proc.stderr
    return lines[0]


def _no_case_ran(out: Path) -> None:
    assert not (out / "cases").exists() or not any((out / "cases").iterdir())


def test_unknown_key_is_one_line_naming_it(camp_dir, tmp_path):
    p = _variant(camp_dir, tmp_path, lambda d: d["gmss"].update(tunning=[0.0]))
    proc = _gmss("campaign", p, "-o", tmp_path / "out", "--scheduler", "none", cwd=tmp_path)
    line = _one_line(proc)
    assert str(p) in line and "gmss.tunning" in line and "unknown key" in line and "'tunings'" in line
    _no_case_ran(tmp_path / "out")


def test_unknown_top_level_and_event_keys(camp_dir, tmp_path):
    from gmss_ros.campaign import CampaignError, load_campaign

    p = _variant(camp_dir, tmp_path, lambda d: d.update(payload={"x": "y"}))
    with pytest.raises(CampaignError, match=r"payload: unknown key \(did you mean 'payloads'\?\)"):
        load_campaign(p)
    p = _variant(camp_dir, tmp_path, lambda d: d.update(events=[{"bag": str(camp_dir / "bags" / "liftoff_01"),
                                                                 "nmae": "a"}]))
    with pytest.raises(CampaignError, match=r"events\[0\]\.nmae: unknown key"):
        load_campaign(p)


def test_missing_bag_is_one_line(camp_dir, tmp_path):
    missing = tmp_path / "bags" / "liftoff_99"
    p = _variant(camp_dir, tmp_path, lambda d: d["events"].append({"bag": str(missing)}))
    proc = _gmss("campaign", p, "-o", tmp_path / "out", "--scheduler", "none", cwd=tmp_path)
    line = _one_line(proc)
    assert "events[1].bag" in line and str(missing) in line and "not found" in line
    _no_case_ran(tmp_path / "out")


def test_glob_matching_nothing_is_one_line(camp_dir, tmp_path):
    from gmss_ros.campaign import CampaignError, load_campaign

    p = _variant(camp_dir, tmp_path, lambda d: d.update(events=[str(tmp_path / "nothing_*")]))
    with pytest.raises(CampaignError, match=r"events\[0\]: .*nothing_\* matches no force bag"):
        load_campaign(p)


def test_payload_with_other_interface_labels_is_one_line(camp_dir, tmp_path):
    """A valid spacecraft model whose interface DOFs are listed in another order than the LV's."""
    src = REPO / "config" / "galileo_sc.yaml"
    data = yaml.safe_load(src.read_text())
    data["interface"] = data["interface"][3:] + data["interface"][:3]
    data["matrices"] = str(REPO / "config" / data["matrices"])
    bad = tmp_path / "sc_rotated.yaml"
    bad.write_text(yaml.safe_dump(data, sort_keys=False))
    from gmss_ros.io.models import load_spacecraft

    load_spacecraft(bad)  # the model itself is fine
    p = _variant(camp_dir, tmp_path, lambda d: d["payloads"].update(rotated=str(bad)))
    proc = _gmss("campaign", p, "-o", tmp_path / "out", "--scheduler", "none", cwd=tmp_path)
    line = _one_line(proc)
    assert "payloads.rotated" in line and "interface DOFs differ" in line and "sc_rotated.yaml" in line
    _no_case_ran(tmp_path / "out")


def test_bad_scheduler_option_is_usage_error(camp_dir, tmp_path):
    proc = _gmss("campaign", camp_dir / "campaign.yaml", "--scheduler", "127.0.0.1:8786", cwd=tmp_path)
    line = _one_line(proc)
    assert "--scheduler" in line and "tcp://" in line


# ------------------------------------------------------------------ the example generator
def test_nominal_parameters_reproduce_the_galileo_forcing():
    from tools.examples.campaign import forcing, nominal_parameters
    from tools.examples.galileo import liftoff_forcing

    t0, f0 = liftoff_forcing(2000.0, 1.5)
    t1, f1 = forcing(nominal_parameters(), 2000.0, 1.5)
    np.testing.assert_array_equal(t0, t1)
    np.testing.assert_allclose(f1, f0, rtol=0, atol=1e-12 * np.abs(f0).max())


def test_scatter_is_seeded_and_within_its_ranges():
    from tools.examples.campaign import nominal_parameters, scatter

    a = [scatter(np.random.default_rng([17, k])) for k in range(1, 21)]
    b = [scatter(np.random.default_rng([17, k])) for k in range(1, 21)]
    assert a == b
    nom = nominal_parameters()
    ramp = np.array([p["ramp_time"] for p in a]) / nom["ramp_time"]
    assert np.all((ramp >= 0.75) & (ramp <= 1.25)) and ramp.std() > 0.05
    side = np.array([p["lateral"][2]["peak"] for p in a]) / nom["lateral"][2]["peak"]
    assert np.all((side >= 0.6) & (side <= 1.4)) and side.std() > 0.1
    ring = np.array([p["overshoot"][0] for p in a]) / nom["overshoot"][0]
    assert np.all((ring >= 0.5) & (ring <= 1.5)) and ring.std() > 0.1


def test_stiffness_variant_scales_frequencies_by_sqrt(tmp_path):
    """K x 1.1 with M unchanged: every fixed-interface frequency x sqrt(1.1) (generalised eigenproblem)."""
    from tools.examples.campaign import write_stiffness_variant
    from gmss_ros.io.models import load_spacecraft

    y = write_stiffness_variant(tmp_path, 0.10)
    nom = load_spacecraft(REPO / "config" / "galileo_sc.yaml")
    var = load_spacecraft(y)
    np.testing.assert_allclose(np.asarray(var.frequencies_hz), np.asarray(nom.frequencies_hz) * math.sqrt(1.1),
                               rtol=1e-9)
    assert var.interface_labels == nom.interface_labels and var.member_labels == nom.member_labels
    np.testing.assert_allclose(var.member_coefficients, 1.1 * nom.member_coefficients, rtol=1e-15)


def test_example_campaign_file_loads(camp_dir):
    from gmss_ros.campaign import load_campaign

    c = load_campaign(camp_dir / "campaign.yaml")
    assert [s.case_id for s in c.cases] == ["liftoff_01__nominal", "liftoff_01__k+10", "liftoff_02__nominal",
                                            "liftoff_02__k+10"]
    assert c.outputs == ("acceleration", "interface_force", "member_load")


def test_event_file_case_equals_the_bag_case(camp_dir, tmp_path):
    """An event file (physical F_J) and a bag of the same forces give the same rows; wrong channels fail the case."""
    from gmss_ros.campaign import load_campaign
    from gmss_ros.campaign.case import run_case
    from gmss_ros.io.bag import read_force_bag

    b = read_force_bag(camp_dir / "bags" / "liftoff_01")
    np.savez(tmp_path / "ev.npz", times=b.times, force=b.physical_force)
    ev = {"kind": "event", "format_version": 1, "name": "ev", "units": {"time": "s", "force": "N"},
          "data": "ev.npz", "channels": list(b.physical_channels)}
    (tmp_path / "ev.yaml").write_text(yaml.safe_dump(ev))
    ev["channels"] = list(reversed(b.physical_channels))
    (tmp_path / "ev_bad.yaml").write_text(yaml.safe_dump(ev))

    def edit(d):
        d["events"] = [{"bag": str(camp_dir / "bags" / "liftoff_01")}, {"event": str(tmp_path / "ev.yaml")},
                       {"event": str(tmp_path / "ev_bad.yaml")}]
        d["payloads"] = {"nominal": "galileo_sc.yaml"}
        d["outputs"] = ["acceleration"]

    c = load_campaign(_variant(camp_dir, tmp_path, edit))
    bag_case, ev_case, bad_case = (run_case(s) for s in c.cases)
    assert bag_case["status"] == ev_case["status"] == "ok"
    for x, y in zip(bag_case["rows"], ev_case["rows"]):
        assert x["label"] == y["label"]
        assert y["transient"] == pytest.approx(x["transient"], rel=1e-12)
        assert y["bound"] == pytest.approx(x["bound"], rel=1e-12)
    assert bad_case["status"] == "failed" and "ev_bad.yaml: field 'channels'" in bad_case["error"]


def test_output_directory_problem_names_the_output_not_the_scheduler(camp_dir, tmp_path):
    """``-o`` below a regular file was reported as ``--scheduler none: [Errno 20] ...``."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    proc = _gmss("campaign", camp_dir / "campaign.yaml", "-o", blocker / "results", "--scheduler", "none", "-q",
                 cwd=tmp_path)
    line = _one_line(proc)
    assert "--scheduler" not in line and "Errno" not in line, line
    assert f"-o {blocker / 'results'}: cannot create the output directory" in line
    assert f"{blocker} is a file, not a directory" in line
