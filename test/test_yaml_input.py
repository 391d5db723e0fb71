"""Every YAML file the package reads goes through one strict loader.

A duplicate key -- in a parameters file, a model file, an OP4 DOF map, a campaign file, a bag's
metadata.yaml -- is refused with one line naming the key and both line numbers (PyYAML's safe_load keeps
the last one and drops the first without a word: two payloads with one name ran one case).  Also the
wording of a quoted format_version and of a directory given where a file is expected (item 10).
"""
from __future__ import annotations

import shutil

import pytest
import yaml

from offline_helpers import CONFIG, REPO, one_error_line, run_gmss


def _duplicate(text: str, key: str) -> str:
    """``text`` with the first top-level line ``key: ...`` written twice (the copy at the end of the file)."""
    line = next(ln for ln in text.splitlines() if ln.startswith(f"{key}:"))
    return text.rstrip("\n") + "\n" + line + "\n"


# ------------------------------------------------------------------ the loader


def test_the_loader_refuses_a_duplicate_key_naming_it_its_parent_and_both_lines():
    from gmss_ros.io.yaml_input import DuplicateKeyError, UniqueKeyLoader, load_yaml

    text = "a: 1\npayloads:\n  nominal: sc.yaml\n  stiff: sc2.yaml\n  nominal: sc3.yaml\n"
    with pytest.raises(ValueError) as e:
        load_yaml(text, "camp.yaml")
    msg = str(e.value)
    assert msg.startswith("camp.yaml: duplicate key 'nominal' (in payloads) on lines 3 and 5"), msg
    assert "\n" not in msg
    # inside a list, in flow style, and an integer key written two ways
    with pytest.raises(DuplicateKeyError, match=r"duplicate key 'a' \(in l\[1\]\) twice on line 3"):
        yaml.load("l:\n - {a: 1}\n - {a: 1, a: 2}\n", Loader=UniqueKeyLoader)
    with pytest.raises(ValueError, match=r"duplicate key 6 \(in nodes\) on lines 2 and 3"):
        load_yaml("nodes:\n  6: [0, 1, 2]\n  0x6: [3, 4, 5]\n")


def test_the_loader_reads_what_safe_load_reads_and_merge_keys_are_not_duplicates():
    from gmss_ros.io.yaml_input import load_yaml

    text = "base: &b {zeta: 0.01, n: 3}\ncase:\n  <<: *b\n  zeta: 0.02\n'1': s\n1: i\nr: &r [1, *r]\n"
    got = load_yaml(text)
    assert got["case"] == {"zeta": 0.02, "n": 3} and got["1"] == "s" and got[1] == "i"
    for f in sorted(CONFIG.glob("*.yaml")):  # every shipped file reads exactly as with safe_load
        assert load_yaml(f.read_text(encoding="utf-8")) == yaml.safe_load(f.read_text(encoding="utf-8")), f
    with pytest.raises(ValueError, match=r"^f\.yaml: not valid YAML at line 2, column 1: .*flow sequence"):
        load_yaml("a: [1\n", "f.yaml")


# ------------------------------------------------------------------ every reader


def test_duplicate_key_in_a_params_file_is_refused_by_table1_and_by_the_node_start_up(tmp_path):
    from gmss_ros.nodes.launch import check_ros_args

    for f in ("galileo_sc.yaml", "galileo_sc.npz", "galileo_lv.yaml", "galileo_lv.npz"):
        shutil.copy(CONFIG / f, tmp_path / f)
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    spacecraft: galileo_sc.yaml\n    launch_vehicle: galileo_lv.yaml\n"
                      "    spacecraft: other_sc.yaml\n")
    code, _, err = run_gmss("table1", "--params", params, "-q")
    line = one_error_line(code, err, "table1")
    assert f"{params}: duplicate key 'spacecraft' (in /**.ros__parameters) on lines 3 and 5" in line, line
    msg = check_ros_args(["bounds", "--ros-args", "--params-file", str(params)])
    assert msg is not None and "duplicate key 'spacecraft'" in msg and "lines 3 and 5" in msg and str(params) in msg


def test_duplicate_key_in_a_model_file_is_refused(tmp_path):
    for f in ("galileo_sc.npz",):
        shutil.copy(CONFIG / f, tmp_path / f)
    text = (CONFIG / "galileo_sc.yaml").read_text(encoding="utf-8")
    first = 1 + next(i for i, ln in enumerate(text.splitlines()) if ln.startswith("name:"))
    bad = tmp_path / "galileo_sc.yaml"
    bad.write_text(_duplicate(text, "name"))
    last = len(bad.read_text().splitlines())
    code, _, err = run_gmss("check-model", bad)
    line = one_error_line(code, err, "check-model")
    assert f"duplicate key 'name' on lines {first} and {last}" in line and str(bad) in line, line


def test_duplicate_key_in_an_op4_dof_map_is_refused_naming_the_map(tmp_path):
    m = tmp_path / "sc_map.yaml"
    m.write_text("kind: spacecraft\nformat: op4\nformat_version: 1\nop4: sc.op4\n"
                 "interface: [n6_d1]\ndamping: {zeta_s: 0.01}\ninterface: [n7_d1]\n")
    code, _, err = run_gmss("import-op4", m, "-o", tmp_path / "out.yaml")
    line = one_error_line(code, err, "import-op4")
    assert f"{m}: duplicate key 'interface' on lines 5 and 7" in line, line
    assert "out.yaml" not in line


def test_duplicate_payload_in_a_campaign_file_is_refused_before_any_case(tmp_path):
    from campaign_helpers import small_campaign

    camp = small_campaign(tmp_path / "c", n_events=1)
    text = camp.read_text()
    assert "  nominal: galileo_sc.yaml\n" in text
    camp.write_text(text.replace("  nominal: galileo_sc.yaml\n", "  nominal: galileo_sc.yaml\n"
                                 "  nominal: models/galileo_sc_k+10.yaml\n"))
    lines = camp.read_text().splitlines()
    a, b = (i + 1 for i, ln in enumerate(lines) if ln.startswith("  nominal:"))
    code, _, err = run_gmss("campaign", camp, "-o", tmp_path / "out", "--scheduler", "none")
    line = one_error_line(code, err, "campaign")
    assert f"duplicate key 'nominal' (in payloads) on lines {a} and {b}" in line, line
    assert not (tmp_path / "out" / "cases").exists() or not any((tmp_path / "out" / "cases").iterdir())


def test_duplicate_key_in_a_bag_metadata_file_is_refused(tmp_path):
    bag = tmp_path / "bag"
    shutil.copytree(REPO / "bags" / "galileo_liftoff", bag)
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    assert text.splitlines()[1] == "  compression_format: ''"
    meta.write_text(text.replace("  compression_format: ''\n", "  compression_format: ''\n  compression_format: zstd\n", 1))
    code, _, err = run_gmss("table1", "--bag", bag, "-q")
    line = one_error_line(code, err, "table1")
    assert f"{meta}: duplicate key 'compression_format' (in rosbag2_bagfile_information) on lines 2 and 3" in line, line


# ------------------------------------------------------------------ wording (item 10)


def test_a_quoted_format_version_is_said_to_be_a_string(tmp_path):
    shutil.copy(CONFIG / "galileo_sc.npz", tmp_path / "galileo_sc.npz")
    text = (CONFIG / "galileo_sc.yaml").read_text(encoding="utf-8")
    assert "\nformat_version: 1\n" in text
    bad = tmp_path / "galileo_sc.yaml"
    bad.write_text(text.replace("\nformat_version: 1\n", "\nformat_version: '1'\n"))
    code, _, err = run_gmss("check-model", bad)
    line = one_error_line(code, err, "check-model")
    assert "field 'format_version': '1' is a string; write the number without quotes: format_version: 1" in line
    assert "this reader knows 1" not in line
    bad.write_text(text.replace("\nformat_version: 1\n", "\nformat_version: 2\n"))
    line = one_error_line(*run_gmss("check-model", bad)[::2], "check-model")
    assert "unsupported version 2: this reader knows version 1 only" in line, line


def test_a_directory_given_as_a_file_is_said_to_be_a_directory(tmp_path):
    d = tmp_path / "lv.yaml"
    d.mkdir()
    f = tmp_path / "f.csv"
    f.write_text("time,n200_d1,n200_d2,n200_d3\n0,0,0,0\n0.001,0,0,0\n")
    params = tmp_path / "p.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    spacecraft: {CONFIG / 'galileo_sc.yaml'}\n"
                      f"    launch_vehicle: {d}\n")
    cases = [
        (("table1", "--params", params, "-q"), "table1", f"{d}: launch-vehicle model file is a directory, not a file"),
        (("make-bag", tmp_path / "b", "--forces", d, "--phi-force", CONFIG / "galileo_lv.yaml"), "make-bag",
         f"{d}: --forces file is a directory, not a file"),
        (("make-bag", tmp_path / "b", "--modal", tmp_path, "--lv", CONFIG / "galileo_lv.yaml"), "make-bag",
         f"{tmp_path}: --modal file is a directory, not a file"),
        (("make-bag", tmp_path / "b", "--forces", f, "--phi-force", d), "make-bag",
         f"{d}: launch-vehicle model file is a directory, not a file"),
        (("make-bag", tmp_path / "b", "--forces", f, "--phi-force", tmp_path,
          "--lv", CONFIG / "galileo_lv.yaml"), "make-bag", f"{tmp_path}: --phi-force file is a directory, not a file"),
        (("import-op4", d, "-o", tmp_path / "o.yaml"), "import-op4", f"{d}: DOF map is a directory, not a file"),
        (("campaign", d, "-o", tmp_path / "out", "--scheduler", "none"), "campaign",
         f"{d}: campaign file is a directory, not a file"),
    ]
    for argv, prog, want in cases:
        line = one_error_line(*run_gmss(*argv)[::2], prog)
        assert want in line and "not found" not in line, (argv, line)
