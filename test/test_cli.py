"""The ``gmss`` command through its real entry points (console script and ``python -m``).

Every run is a subprocess; forces are a short slice (first 0.7 s) of the Galileo event
written to a temporary bag, so the offline analysis stays around a second.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from gmss_ros.dynamics import table1
from gmss_ros.io.bag import write_force_bag

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"
SLICE_S = 0.7  # the peaks of the Galileo example at nodes 1-3 occur before 0.7 s
COMMANDS = ("demo", "table1", "report", "check-model", "frequencies", "make-bag")
_SCRIPT = Path(sys.executable).with_name("gmss")
GMSS = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "gmss_ros.cli"]


def _env() -> dict:
    env = dict(os.environ)
    env.update(MPLBACKEND="Agg", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(REPO / "log" / "ros"), PYTHONWARNINGS="ignore::DeprecationWarning")
    return env


def gmss(*args, cwd: Path | None = None, cmd: list | None = None) -> subprocess.CompletedProcess:
    """Run ``gmss args...`` and return the completed process (text output)."""
    return subprocess.run([*(cmd or GMSS), *map(str, args)], capture_output=True, text=True, env=_env(),
                          cwd=cwd or REPO, timeout=120)


def one_line_error(proc: subprocess.CompletedProcess, command: str) -> str:
    """The single stderr line of a failed run, checked to be ``gmss <command>: error: ...``."""
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"gmss {command}: error: "), lines[0]
    assert "Traceback" not in proc.stderr
    return lines[0]


@pytest.fixture(scope="module")
def short(models, tmp_path_factory):
    """First SLICE_S of the Galileo event as a force bag, with its modal forces."""
    t, f, ch = models.event
    n = int(round(SLICE_S / (t[1] - t[0]))) + 1
    lv = models.launch_vehicle
    modal = lv.modal_force_from(f[:n])
    path = write_force_bag(tmp_path_factory.mktemp("bags") / "galileo_1s", t[:n], modal,
                           modal_channels=list(lv.mode_labels), physical_force=f[:n], physical_channels=list(ch),
                           metadata={"source": "test slice of the Galileo event"})
    return {"bag": path, "times": t[:n], "modal": modal, "dt": float(t[1] - t[0])}


# ------------------------------------------------------------------ help
def test_main_help_lists_every_command():
    proc = gmss("--help")
    assert proc.returncode == 0, proc.stderr
    for c in COMMANDS:
        assert re.search(rf"^\s+{re.escape(c)}\b", proc.stdout, re.M), c
    assert "quick start" in proc.stdout and "gmss table1" in proc.stdout


@pytest.mark.parametrize("command", COMMANDS)
def test_command_help_has_usage_and_examples(command):
    proc = gmss(command, "--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"usage: gmss {command}")
    assert "examples:" in proc.stdout
    assert f"gmss {command}" in proc.stdout.split("examples:")[1]


def test_python_m_entry_point_and_version():
    proc = gmss("--version", cmd=[sys.executable, "-m", "gmss_ros.cli"])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("gmss ")
    proc = gmss("table1", "--help", cmd=[sys.executable, "-m", "gmss_ros.cli"])
    assert proc.returncode == 0 and "--tunings" in proc.stdout


def test_gmss_option_choices_are_those_of_bound_options():
    """--method/--bound list exactly the Literal choices of BoundOptions, and build one."""
    from gmss_ros.cli import build_parser
    from gmss_ros.cli.common import bound_options
    from gmss_ros.dynamics.options import BOUND_RULES, METHODS, BoundOptions

    parser = build_parser("table1")
    sub = next(a for a in parser._actions if a.dest == "command").choices["table1"]
    acts = {a.dest: a for a in sub._actions}
    assert tuple(acts["method"].choices) == METHODS and tuple(acts["bound_rule"].choices) == BOUND_RULES
    args = parser.parse_args(["table1", "--method", "exact", "--tunings=-0.1,0", "--bound", "min"])
    assert bound_options(args) == BoundOptions(tunings=(-0.1, 0.0), method="exact", bound_rule="min")
    assert bound_options(parser.parse_args(["table1"])) == BoundOptions()


def test_sc_and_lv_files_with_other_interface_order_are_refused(tmp_path, capsys):
    """The one interface check: --sc/--lv whose interface labels differ in order fail naming both files."""
    from gmss_ros.cli import main

    for name in ("galileo_lv.yaml", "galileo_lv.npz"):
        shutil.copy(CONFIG / name, tmp_path / name)
    lv_file = tmp_path / "galileo_lv.yaml"
    data = yaml.safe_load(lv_file.read_text(encoding="utf-8"))
    data["interface"] = data["interface"][3:] + data["interface"][:3]
    lv_file.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    code = main(["frequencies", "--sc", str(CONFIG / "galileo_sc.yaml"), "--lv", str(lv_file)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("gmss frequencies: error: interface DOFs differ between"), err
    assert "galileo_sc.yaml" in err and str(lv_file.name) in err and "same order required" in err


def test_no_command_is_a_usage_error():
    proc = gmss()
    assert proc.returncode == 2
    assert proc.stderr.startswith("gmss: error: missing command") and proc.stderr.count("\n") == 1


# ------------------------------------------------------------------ table1
def test_table1_json_schema_and_values(short, models):
    proc = gmss("table1", "--bag", short["bag"], "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert isinstance(rows, list) and len(rows) == 9
    assert [(r["node"], r["dof"]) for r in rows] == [(n, d) for n in (1, 2, 3) for d in (1, 2, 3)]
    for r in rows:
        for key in ("transient_g", "bound_g", "ratio", "eq31_g", "eq32_g"):
            assert isinstance(r[key], float) and np.isfinite(r[key]), (r, key)
        assert r["transient_g"] > 0
        assert r["bound_g"] >= r["transient_g"], r  # the GMSS bound is conservative on the example
        assert r["ratio"] == pytest.approx(r["bound_g"] / r["transient_g"], rel=1e-12)
    # same numbers as the library on the same forces (the CLI streams blocks, table1 runs batch)
    with pytest.warns(RuntimeWarning, match="shorter than one period"):
        ref = table1(models.spacecraft, models.launch_vehicle, short["modal"], short["dt"],
                     dofs=[f"n{n}_d{d}" for n in (1, 2, 3) for d in (1, 2, 3)])
    for r, q in zip(rows, ref.rows):
        assert r["label"] == q["label"]
        assert r["transient_g"] == pytest.approx(q["transient_g"], rel=1e-9)
        assert r["bound_g"] == pytest.approx(q["bound_g"], rel=1e-9)


def test_table1_text_and_options(short):
    proc = gmss("table1", "--bag", short["bag"], "--tunings", "-0.05,0,0.05", "--method", "eq23", "--dofs",
                "n1_d1,n3_d2", "-q")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "Transient" in out and "Shock spectra" in out and "Ratio" in out
    assert "galileo_1s" in out and "method eq23" in out and "-5 %" in out
    rows = [ln.split() for ln in out.splitlines() if re.match(r"^\s*\d*\s+\d\s+\d+\.\d\d\s", ln)]
    assert len(rows) == 2, out
    assert "%|" not in proc.stderr  # --quiet: no progress bar
    # the record is shorter than the lowest LV period (1.2 Hz): one warning line says so
    assert [ln for ln in proc.stderr.splitlines() if ln] == [
        ln for ln in proc.stderr.splitlines() if ln.startswith("gmss table1: warning: ")]


def test_table1_from_the_event_of_a_params_file(tmp_path, models):
    """Without --bag the event named by the parameters file is analysed."""
    t, f, ch = models.event
    n = int(round(SLICE_S / (t[1] - t[0]))) + 1
    np.savez(tmp_path / "ev.npz", times=t[:n], force=f[:n])
    ev = yaml.safe_load((CONFIG / "galileo_event.yaml").read_text())
    ev.update(data="ev.npz", duration=float(t[n - 1]))
    (tmp_path / "ev.yaml").write_text(yaml.safe_dump(ev))
    params = {"/**": {"ros__parameters": {"spacecraft": str(CONFIG / "galileo_sc.yaml"),
                                          "launch_vehicle": str(CONFIG / "galileo_lv.yaml"), "event": "ev.yaml"}}}
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(params))
    proc = gmss("table1", "--params", tmp_path / "p.yaml", "--json", "-q")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert len(rows) == 9 and all(r["bound_g"] >= r["transient_g"] for r in rows)


# ------------------------------------------------------------------ report
def test_report_writes_html_with_existing_pngs(short, tmp_path):
    """From a 'gmss demo' run directory (run.json naming the bag; its recording is missing)."""
    out = tmp_path / "rep"
    src = tmp_path / "run"
    src.mkdir()
    (src / "run.json").write_text(json.dumps({"bag": str(short["bag"]), "params": str(CONFIG / "galileo.yaml"),
                                              "record": "record", "state": "final"}))
    proc = gmss("report", src, "-o", out, "-q")
    assert proc.returncode == 0, proc.stderr
    assert "index.html" in proc.stdout
    assert "gmss report: warning:" in proc.stderr and "recording not found" in proc.stderr
    assert "ROS 2 run" in (out / "index.html").read_text(encoding="utf-8")
    page = (out / "index.html").read_text(encoding="utf-8")
    srcs = re.findall(r'<img[^>]*\ssrc="([^"]+)"', page)
    assert len(srcs) >= 4
    for s in srcs:
        assert not re.match(r"^[a-z]+://", s), s  # nothing fetched at view time
        p = out / s
        assert p.is_file(), s
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, s
    for href in re.findall(r'href="([^"]+)"', page):
        assert (out / href).is_file(), href
    assert "Table 1" in page and "Coupled modes" in page and "galileo_sc" in page
    assert json.loads((out / "table1.json").read_text())[0]["label"] == "n1_d1"


# ------------------------------------------------------------------ check-model
def test_check_model_ok_text_and_json():
    proc = gmss("check-model", "config/galileo_sc.yaml")
    assert proc.returncode == 0, proc.stderr
    assert "result: OK" in proc.stdout and "total mass" in proc.stdout
    proc = gmss("check-model", "config/galileo_sc.yaml", "--json")
    assert proc.returncode == 0
    data = json.loads(proc.stdout)
    assert data["ok"] is True and data["n_rigid_free_free"] == 6


def test_check_model_failure_exits_1(tmp_path, models):
    """A Craig-Bampton model without interface stiffness: 9 free-free rigid modes, not 6."""
    sc = models.spacecraft
    np.savez(tmp_path / "bad.npz", m_ii=sc.m_ii, m_is=sc.m_is, k_ii=np.zeros_like(sc.k_ii), omega_s=sc.omega_s)
    src = yaml.safe_load((CONFIG / "galileo_sc.yaml").read_text())
    doc = {"kind": "spacecraft", "format_version": 1, "name": "bad_cb", "units": src["units"],
           "representation": "craig_bampton", "matrices": "bad.npz", "damping": {"zeta_s": 0.01},
           "interface": src["interface"], "nodes": src["nodes"]}
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(doc))
    proc = gmss("check-model", tmp_path / "bad.yaml")
    assert proc.returncode == 1
    assert "result: FAILED" in proc.stdout
    line = one_line_error(proc, "check-model")
    assert "bad.yaml" in line and "rigid-body modes" in line


# ------------------------------------------------------------------ bad input
@pytest.fixture(scope="module")
def sc_missing_field(tmp_path_factory):
    """galileo_sc.yaml without its 'interface' field (matrices copied next to it)."""
    d = tmp_path_factory.mktemp("badsc")
    shutil.copy(CONFIG / "galileo_sc.npz", d / "galileo_sc.npz")
    doc = yaml.safe_load((CONFIG / "galileo_sc.yaml").read_text())
    del doc["interface"]
    (d / "sc.yaml").write_text(yaml.safe_dump(doc))
    return d / "sc.yaml"


@pytest.fixture(scope="module")
def foreign_bag(tmp_path_factory):
    """A valid force bag with 5 modal channels (made for another launch vehicle)."""
    t = np.arange(200) / 1000.0
    return write_force_bag(tmp_path_factory.mktemp("foreign") / "five", t, np.zeros((200, 5)))


#: Bad-input cases run through the console script; the others call main() in-process.
SUBPROCESS_CASES = {"missing_bag", "missing_params", "missing_sc_field_table1", "tunings", "method",
                    "report_missing_input"}


def in_process(capsys, *args) -> subprocess.CompletedProcess:
    """``gmss.cli.main(args)`` in this process, returned like a finished subprocess."""
    from gmss_ros.cli import main

    capsys.readouterr()
    code = main([str(a) for a in args])
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(["gmss", *map(str, args)], code, cap.out, cap.err)


@pytest.mark.parametrize("case", [
    "missing_bag", "missing_params", "missing_sc_field_check", "missing_sc_field_table1", "tunings",
    "tunings_text", "method", "sc_without_lv", "params_and_sc", "foreign_bag", "corrupt_bag", "lv_in_check_model",
    "report_missing_input", "report_without_output", "run_without_bag", "unknown_option", "unknown_dof",
])
def test_bad_input_gives_one_line_error(case, tmp_path, sc_missing_field, foreign_bag, short, capsys):
    run_no_bag = tmp_path / "run"
    run_no_bag.mkdir()
    (run_no_bag / "run.json").write_text('{"state": "failed"}')
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "corrupt.mcap").write_bytes(b"\x89MCAP0\r\nnot really an mcap file")
    cases = {  # args, exit code (2: bad input, usage or file), text the message must contain
        "missing_bag": (["table1", "--bag", tmp_path / "nope"], 2, ["nope", "bag not found"]),
        "missing_params": (["table1", "--params", tmp_path / "nope.yaml"], 2, ["nope.yaml", "not found"]),
        "missing_sc_field_check": (["check-model", sc_missing_field], 2, ["sc.yaml", "interface"]),
        "missing_sc_field_table1": (["table1", "--sc", sc_missing_field, "--lv", CONFIG / "galileo_lv.yaml"], 2,
                                    ["sc.yaml", "interface"]),
        "tunings": (["table1", "--tunings", "-1.5"], 2, ["--tunings", "-1.5", "> -1"]),
        "tunings_text": (["table1", "--tunings", "0,five"], 2, ["--tunings", "five"]),
        "method": (["table1", "--method", "eq99"], 2, ["--method", "eq99", "eq22"]),
        "sc_without_lv": (["table1", "--sc", CONFIG / "galileo_sc.yaml"], 2, ["--sc and --lv"]),
        "params_and_sc": (["frequencies", "--params", CONFIG / "galileo.yaml", "--sc", "x.yaml"], 2, ["--params"]),
        "foreign_bag": (["table1", "--bag", foreign_bag], 2, ["five", "5 modal-force channels", "63 modes"]),
        "corrupt_bag": (["table1", "--bag", corrupt], 2, ["corrupt"]),
        "lv_in_check_model": (["check-model", CONFIG / "galileo_lv.yaml"], 2, ["galileo_lv.yaml", "kind"]),
        "report_missing_input": (["report", tmp_path / "nope", "-o", tmp_path / "out"], 2, ["nope", "not found"]),
        "report_without_output": (["report"], 2, ["-o/--output"]),
        "run_without_bag": (["report", run_no_bag, "-o", tmp_path / "out"], 2, ["run.json", "'bag'"]),
        "unknown_option": (["table1", "--frobnicate"], 2, ["--frobnicate"]),
        "unknown_dof": (["table1", "--bag", short["bag"], "--dofs", "n9_d9"], 2, ["n9_d9", "galileo_sc"]),
    }
    args, code, needles = cases[case]
    if case in SUBPROCESS_CASES:
        proc = gmss(*args)
    else:  # the same main() in-process (saves an interpreter start per case)
        proc = in_process(capsys, *args)
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    line = one_line_error(proc, args[0])
    for n in needles:
        assert n in line, (n, line)


@pytest.mark.parametrize("args, usage", [
    (["table1", "--frobnicate"], True),                       # argparse's errors
    (["table1", "--method", "eq99"], True),
    (["report"], True),
    (["table1", "--sc", CONFIG / "galileo_sc.yaml"], True),   # options that do not go together
    (["frequencies", "--params", CONFIG / "galileo.yaml", "--sc", "x.yaml"], True),
    (["table1", "--bag", "nope"], False),                     # a file or field that is missing or wrong
    (["table1", "--params", "nope.yaml"], False),
    (["check-model", CONFIG / "galileo_lv.yaml"], False),
    (["report", "nope", "-o", "out"], False),
])
def test_help_hint_only_for_usage_errors(args, usage, tmp_path, capsys, monkeypatch):
    """'(see 'gmss <cmd> --help')' ends a usage error only: a bad file is named, the options were right."""
    monkeypatch.chdir(tmp_path)
    proc = in_process(capsys, *args)
    assert proc.returncode == 2, proc.stderr
    line = one_line_error(proc, args[0])
    assert line.endswith(f" (see 'gmss {args[0]} --help')") == usage, line


def test_python_m_campaign_bad_file_is_bad_input(tmp_path):
    """``python -m gmss_ros.cli campaign`` with a missing file: one line, exit 2 (was an internal error, exit 1,
    when the campaign raised the CLIError of a second copy of the cli module)."""
    proc = gmss("campaign", tmp_path / "nope.yaml", "--scheduler", "none", cmd=[sys.executable, "-m", "gmss_ros.cli"])
    assert proc.returncode == 2, proc.stderr
    line = one_line_error(proc, "campaign")
    assert "nope.yaml: campaign file not found" in line and "internal error" not in line


def test_help_builds_no_heavy_import():
    """Building any verb's parser, and ``gmss --help``, imports neither numpy nor the package's libraries."""
    code = ("import sys; from gmss_ros.cli import build_parser; build_parser(); "
            "heavy = ('numpy', 'yaml', 'rclpy', 'gmss_ros.dynamics', 'gmss_ros.io.bag', 'gmss_ros.report'); "
            "print(sorted(m for m in heavy if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(), timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", (proc.stdout, proc.stderr)
    for verb in ("table1", "report", "check-model", "frequencies", "stand", "demo", "campaign", "export",
                 "import-op4"):
        proc = subprocess.run([sys.executable, "-c", code.replace("build_parser()", f"build_parser({verb!r})")],
                              capture_output=True, text=True, env=_env(), timeout=60)
        assert proc.returncode == 0 and proc.stdout.strip() == "[]", (verb, proc.stdout, proc.stderr)


def test_debug_shows_the_traceback(tmp_path):
    proc = gmss("table1", "--bag", tmp_path / "nope", "--debug")
    assert proc.returncode != 0
    assert "Traceback (most recent call last)" in proc.stderr
    assert "bag not found" in proc.stderr


def test_debug_before_the_command_raises(tmp_path):
    from gmss_ros.cli import CLIError, main
    from gmss_ros.inputs import InputError

    with pytest.raises(InputError, match="bag not found"):
        main(["--debug", "table1", "--bag", str(tmp_path / "nope")])
    with pytest.raises(CLIError, match="--sc and --lv go together"):
        main(["--debug", "table1", "--sc", str(tmp_path / "sc.yaml")])


def test_frequencies_table(models):
    proc = gmss("frequencies", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    lv, sc = models.launch_vehicle, models.spacecraft
    assert len(data["coupled_hz"]) == lv.n_modes + sc.n_modes
    assert data["spacecraft_fixed_interface_hz"] == pytest.approx(list(sc.frequencies_hz))
    assert sum(f < 1e-3 for f in data["coupled_hz"]) == 6  # free-free: 6 rigid-body modes


def test_make_bag_is_delegated(tmp_path):
    np.save(tmp_path / "modal.npy", np.zeros((50, 63)))
    proc = gmss("make-bag", tmp_path / "bag", "--modal", tmp_path / "modal.npy", "--sample-rate", 1000,
                "--lv", CONFIG / "galileo_lv.yaml", "--columns", "model-order")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "bag" / "metadata.yaml").is_file() and "50 samples" in proc.stdout
    proc = gmss("make-bag", tmp_path / "bag2", "--modal", tmp_path / "missing.npy", "--sample-rate", 1000)
    assert proc.returncode == 2
    assert "missing.npy" in one_line_error(proc, "make-bag")
