"""Regression tests of the offline inputs: wrong loads with exit 0 become a correct result or one line.

Item 1: make-bag matches columns by name (the shipped Galileo LV: a reordered ``time,n200_d3,n200_d1,n200_d2``
gave 0.08 g axial instead of 1.76 g; ``time,a,b,c`` passed).  Item 2: one value rule (finite, |F| <= 1e100) in
make-bag, table1, report, export, the campaign's cases and the nodes, the same reason everywhere, and an
analysis whose numbers overflow is an error, never a row.  Item 10: messages that named the wrong thing.
The truth for item 1 is the same event given in the LV's own order (canonical) and, independently, the
event's physical forces times the LV's phi_force summed by hand.
"""
from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

from gmss_ros.io.bag import read_force_bag
from gmss_ros.io.models import load_event, load_launch_vehicle
from offline_helpers import CONFIG, one_error_line, run_gmss, write_csv, write_unchecked_bag

#: 1 s of the shipped event at 5 kHz (longer than the lowest LV period, 0.83 s: no short-record warning)
N = 5000
LV_YAML = CONFIG / "galileo_lv.yaml"
#: The force-bag rule's value limit (N), written out: these tests must run (and fail) on the code before it
VALUE_LIMIT = 1e100


@pytest.fixture(scope="module")
def event():
    times, force, channels = load_event(CONFIG / "galileo_event.yaml")
    assert list(channels) == ["n200_d1", "n200_d2", "n200_d3"]
    return times[:N], force[:N], list(channels)


@pytest.fixture(scope="module")
def lv():
    return load_launch_vehicle(LV_YAML)


def _table1_json(bag) -> list:
    code, out, err = run_gmss("table1", "--bag", bag, "--json", "-q", "--dofs", "all")
    assert code == 0 and err == "", err
    return json.loads(out)


# ============================================================== item 1


def test_item1_reordered_force_columns_give_the_canonical_bag_and_table1(tmp_path, event, lv):
    """The issue's example: time,n200_d3,n200_d1,n200_d2 on the Galileo LV = the canonical order, bit for bit."""
    t, f, names = event
    canon = write_csv(tmp_path / "canon.csv", ["time", *names], np.column_stack([t, f]))
    perm = [2, 0, 1]
    reord = write_csv(tmp_path / "reord.csv", ["time", *[names[j] for j in perm]], np.column_stack([t, f[:, perm]]))
    for src, out in ((canon, "b_canon"), (reord, "b_reord")):
        code, _, err = run_gmss("make-bag", tmp_path / out, "--forces", src, "--phi-force", LV_YAML)
        assert code == 0, err
    a, b = read_force_bag(tmp_path / "b_canon"), read_force_bag(tmp_path / "b_reord")
    np.testing.assert_array_equal(b.modal_force, a.modal_force)
    np.testing.assert_array_equal(b.physical_force, f)
    assert b.physical_channels == names and b.channels == list(lv.mode_labels)
    # independent truth: F_l = sum_J Phi_Jl F_J, summed by hand
    by_hand = sum(f[:, [j]] * lv.phi_force[j][None, :] for j in range(3))
    np.testing.assert_allclose(b.modal_force, by_hand, rtol=1e-12, atol=1e-9 * np.abs(by_hand).max())
    assert _table1_json(tmp_path / "b_reord") == _table1_json(tmp_path / "b_canon")


def test_item1_a_bag_made_by_positional_mapping_is_refused_by_table1(tmp_path, event, lv):
    """Bags the old make-bag wrote from a reordered header (/lv/force named n200_d3,n200_d1,n200_d2, modal forces
    of the columns taken in the LV's row order): table1 refuses them instead of the wrong loads."""
    from gmss_ros.io.bag import write_force_bag

    t, f, names = event
    perm = [2, 0, 1]
    bag = write_force_bag(tmp_path / "old", t, f[:, perm] @ lv.phi_force, modal_channels=list(lv.mode_labels),
                          physical_force=f[:, perm], physical_channels=[names[j] for j in perm])
    line = one_error_line(*run_gmss("table1", "--bag", bag, "-q")[::2], "table1")
    assert "/lv/modal_force is not Phi_lJ F_J of the bag's /lv/force (forcing DOFs n200_d3, n200_d1, n200_d2 " \
           "matched by name)" in line and "remake it with 'gmss make-bag'" in line, line
    # the same physical forces with their modal forces by name: accepted (a reordered /lv/force is not an error)
    ok = write_force_bag(tmp_path / "ok", t, f @ lv.phi_force, modal_channels=list(lv.mode_labels),
                         physical_force=f[:, perm], physical_channels=[names[j] for j in perm])
    assert _table1_json(ok) == _table1_json(write_force_bag(tmp_path / "canon", t, f @ lv.phi_force,
                                                            modal_channels=list(lv.mode_labels)))


def test_item1_unknown_extra_or_missing_force_columns_are_refused_by_name(tmp_path, event):
    t, f, names = event
    cases = {
        "abc": (["time", "a", "b", "c"], f,
                "columns 'a', 'b', 'c' are not forcing DOFs of launch vehicle galileo_lv; its forcing DOFs "
                "'n200_d1', 'n200_d2', 'n200_d3' have no column"),
        "missing": (["time", "n200_d1", "n200_d3"], f[:, [0, 2]], "its forcing DOF 'n200_d2' has no column"),
        "extra": (["time", *names, "n200_d4"], np.column_stack([f, f[:, 0]]),
                  "column 'n200_d4' is not a forcing DOF of launch vehicle galileo_lv"),
        "no_time": (["n200_d1", "n200_d2", "n200_d3", "n200_d4"], np.column_stack([f, f[:, 0]])[:, :4],
                    "no time column"),
    }
    for key, (header, values, want) in cases.items():
        cols = values if key == "no_time" else np.column_stack([t, values])
        src = write_csv(tmp_path / f"{key}.csv", header, cols)
        line = one_error_line(*run_gmss("make-bag", tmp_path / key, "--forces", src, "--phi-force", LV_YAML)[::2],
                              "make-bag")
        assert f"{src}: " in line and want in line, (key, line)
        assert not (tmp_path / key).exists()


def test_item1_headerless_csv_npy_and_modal_files_need_columns(tmp_path, event, lv):
    t, f, names = event
    bare = write_csv(tmp_path / "bare.csv", None, np.column_stack([t, f[:, [1, 2, 0]]]))
    line = one_error_line(*run_gmss("make-bag", tmp_path / "x", "--forces", bare, "--phi-force", LV_YAML)[::2],
                          "make-bag")
    assert "a CSV file without a header row: nothing names its columns" in line and "--columns" in line, line
    # --columns names them (here in another order than the model's): the canonical bag
    code, _, err = run_gmss("make-bag", tmp_path / "b1", "--forces", bare, "--phi-force", LV_YAML,
                            "--columns", "time,n200_d2,n200_d3,n200_d1")
    assert code == 0, err
    np.testing.assert_array_equal(read_force_bag(tmp_path / "b1").physical_force, f)
    # a .npy has no header at all; the modal forces are matched to the LV's mode labels just the same
    modal = f @ lv.phi_force
    np.save(tmp_path / "q.npy", modal[:, ::-1])
    line = one_error_line(*run_gmss("make-bag", tmp_path / "x", "--modal", tmp_path / "q.npy", "--sample-rate", 5000,
                                    "--lv", LV_YAML)[::2], "make-bag")
    assert "a .npy array (it has no header): nothing names its columns" in line, line
    code, _, err = run_gmss("make-bag", tmp_path / "b2", "--modal", tmp_path / "q.npy", "--sample-rate", 5000,
                            "--lv", LV_YAML, "--columns", ",".join(lv.mode_labels[::-1]))
    assert code == 0, err
    np.testing.assert_array_equal(read_force_bag(tmp_path / "b2").modal_force, modal)
    # a header row and --columns together: refused (which one would be right?)
    canon = write_csv(tmp_path / "canon.csv", ["time", *names], np.column_stack([t, f]))
    line = one_error_line(*run_gmss("make-bag", tmp_path / "x", "--forces", canon, "--phi-force", LV_YAML,
                                    "--columns", "model-order")[::2], "make-bag")
    assert "has a header row naming its columns; --columns is only for a file without one" in line, line
    assert not (tmp_path / "x").exists()


# ============================================================== item 2


def _spiked(event, lv, value):
    t, f, _ = event
    modal = f @ lv.phi_force
    modal[1000, 8] = value  # t = 0.2 s, mode N3
    return t, modal


@pytest.mark.parametrize("value, reason", [
    (1e200, "|value| 1e+200 at t=0.2 s, channel 'N3' exceeds 1e+100 (no physical load is that large; the integration "
            "would overflow)"),
    (np.nan, "1 NaN/Inf value (first at t=0.2 s, channel 'N3')"),
])
def test_item2_make_bag_table1_report_export_campaign_and_nodes_refuse_alike(tmp_path, event, lv, value, reason):
    """A spike the force-bag rule refuses: every offline tool and the nodes say the same reason, nothing is OK."""
    from gmss_ros.io.blocks import encode_block
    from gmss_ros.nodes.stream import StreamChecker

    t, modal = _spiked(event, lv, value)
    # make-bag (modal CSV): refused at the line and column of the value, with the same reason
    if np.isfinite(value):
        src = write_csv(tmp_path / "q.csv", ["time", *lv.mode_labels], np.column_stack([t, modal]))
        line = one_error_line(*run_gmss("make-bag", tmp_path / "m", "--modal", src, "--lv", LV_YAML)[::2], "make-bag")
        assert f"{src}: line 1002, column 10 ('N3'): {reason}" in line, line
        assert not (tmp_path / "m").exists()
    # a bag another tool wrote with that spike
    bag = write_unchecked_bag(tmp_path / "bad", t, modal, list(lv.mode_labels), block_size=100)
    for argv, prog in ((("table1", "--bag", bag, "-q"), "table1"),
                       (("report", bag, "-o", tmp_path / "rep", "-q"), "report"),
                       (("export", bag, "-o", tmp_path / "x.mcap"), "export")):
        line = one_error_line(*run_gmss(*argv)[::2], prog)
        assert "/lv/modal_force message 10" in line and line.endswith(reason), (prog, line)
    assert not (tmp_path / "rep" / "index.html").exists() and not (tmp_path / "x.mcap").exists()
    # the nodes' block check: the block is rejected with the same reason
    b = read_force_bag(CONFIG.parent / "bags" / "galileo_liftoff")  # a good bag: the reader refuses the bad one
    chk = StreamChecker("/lv/modal_force", list(lv.mode_labels), 1 / 5000.0)
    k = 10
    v = chk.check(encode_block(t[k * 100:(k + 1) * 100], modal[k * 100:(k + 1) * 100], list(lv.mode_labels)))
    assert not v.accepted and v.message.endswith(f"rejected: {reason}"), v.message
    assert b.n_samples > 0
    # a campaign case over that bag: failed with that reason, no row, nothing OK
    camp = tmp_path / "camp.yaml"
    camp.write_text(f"kind: campaign\nformat_version: 1\nname: spike\nlaunch_vehicle: {LV_YAML}\n"
                    f"payloads:\n  nominal: {CONFIG / 'galileo_sc.yaml'}\nevents:\n  - {{bag: {bag}}}\n"
                    "gmss: {tunings: [0.0]}\noutputs: [acceleration]\n")
    code, out, err = run_gmss("campaign", camp, "-o", tmp_path / "out", "--scheduler", "none")
    assert code == 1 and "Traceback" not in err and "warning" not in err, (code, err)
    result = json.loads(next((tmp_path / "out" / "cases").glob("*.json")).read_text())
    assert result["status"] == "failed" and result["rows"] == [] and result["error"].endswith(reason), result


def test_item2_huge_physical_forces_are_refused_by_make_bag_without_a_numpy_warning(tmp_path, event):
    t, f, names = event
    huge = f.copy()
    huge[:, 1] = 1e308  # finite, but F @ phi overflows: the matmul warned, then a message about -inf
    src = write_csv(tmp_path / "huge.csv", ["time", *names], np.column_stack([t, huge]))
    line = one_error_line(*run_gmss("make-bag", tmp_path / "b", "--forces", src, "--phi-force", LV_YAML)[::2],
                          "make-bag")
    assert f"{src}: line 2, column 3 ('n200_d2'): |value| 1e+308 at t=0 s, channel 'n200_d2' exceeds 1e+100" in line
    # a value under the limit whose modal force is over it: named as such
    big = f.copy()
    assert np.abs(load_launch_vehicle(LV_YAML).phi_force[1]).max() > 1.2  # (rz lever arm: 60 m)
    big[5, 1] = 0.9 * VALUE_LIMIT
    src = write_csv(tmp_path / "big.csv", ["time", *names], np.column_stack([t, big]))
    line = one_error_line(*run_gmss("make-bag", tmp_path / "b", "--forces", src, "--phi-force", LV_YAML)[::2],
                          "make-bag")
    assert f"{src}: line 7: the modal force F_l = Phi_lJ F_J of these forces" in line and "exceeds 1e+100" in line
    assert not (tmp_path / "b").exists()


def _absurd_member_model(tmp_path, scale=1e250):
    """The Galileo SC with member coefficients x 1e250 (finite, loadable, absurd): its loads overflow float64."""
    import yaml

    z = dict(np.load(CONFIG / "galileo_sc.npz"))
    z["member_coefficients"] = z["member_coefficients"] * scale
    np.savez(tmp_path / "sc.npz", **z)
    doc = yaml.safe_load((CONFIG / "galileo_sc.yaml").read_text())
    doc["matrices"] = "sc.npz"
    (tmp_path / "sc.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path / "sc.yaml"


def test_item2_an_analysis_that_overflows_is_an_error_never_a_row(tmp_path, event, lv):
    """Forces the rule accepts (9e99 N) on a model whose member loads overflow: one line, exit 2, no row."""
    t, f, _ = event
    modal = f @ lv.phi_force
    modal *= 9e99 / np.abs(modal).max()
    assert np.abs(modal).max() <= VALUE_LIMIT  # within the force-bag rule
    bag = write_unchecked_bag(tmp_path / "big", t, modal, list(lv.mode_labels))
    sc = _absurd_member_model(tmp_path)
    for q in ("member_load", "acceleration"):
        code, out, err = run_gmss("table1", "--bag", bag, "--sc", sc, "--lv", LV_YAML, "--quantity", q, "-q")
        line = one_error_line(code, err, "table1")
        assert "the analysis is not finite (floating-point overflow in dynamics/" in line, line
        assert "no load is shown from numbers that overflowed" in line and out == ""
    code, out, err = run_gmss("report", bag, "--sc", sc, "--lv", LV_YAML, "-o", tmp_path / "rep", "-q")
    assert "the analysis is not finite" in one_error_line(code, err, "report")
    # the same forces on the shipped model are within float64 all the way: linear, so 9e99/peak x the normal rows
    rows = _table1_json(bag)
    assert all(np.isfinite(r["transient_g"]) and np.isfinite(r["bound_g"]) for r in rows)


def test_item2_the_offline_driver_refuses_forces_beyond_the_rule(event, lv):
    """run_analysis (table1, report, the campaign) applies the rule itself, whatever the caller read."""
    from gmss_ros.io.models import load_spacecraft
    from gmss_ros.report import run_analysis

    t, modal = _spiked(event, lv, 1e200)
    sc = load_spacecraft(CONFIG / "galileo_sc.yaml")
    with pytest.raises(ValueError, match=r"^rec: modal force: \|value\| 1e\+200 at t=0\.2 s, channel 'N3' exceeds"):
        run_analysis(sc, lv, t, modal, source="rec", keep_history=False)


# ============================================================== item 10


def test_item10_make_bag_messages_name_its_options(tmp_path, event):
    t, f, names = event
    src = write_csv(tmp_path / "f.csv", ["time", *names], np.column_stack([t, f]))
    line = one_error_line(*run_gmss("make-bag", tmp_path / "b", "--forces", src, "--phi-force", LV_YAML,
                                    "--sample-rate", 5000)[::2], "make-bag")
    assert "but --sample-rate was also given" in line and "sample_rate" not in line, line
    assert run_gmss("make-bag", tmp_path / "b", "--forces", src, "--phi-force", LV_YAML)[0] == 0
    line = one_error_line(*run_gmss("make-bag", tmp_path / "b", "--forces", src, "--phi-force", LV_YAML)[::2],
                          "make-bag")
    assert "exists already (--overwrite replaces it" in line and "overwrite=True" not in line, line
    line = one_error_line(*run_gmss("make-bag", tmp_path / "c", "--forces", src, "--phi-force", LV_YAML,
                                    "--block-size", 0)[::2], "make-bag")
    assert "--block-size must be an integer >= 1" in line and "block_size" not in line, line


@pytest.mark.parametrize("length", [236, 250])
def test_item10_a_legal_long_bag_name_is_written_and_a_too_long_one_named(tmp_path, event, length):
    t, f, names = event
    src = write_csv(tmp_path / "f.csv", ["time", *names], np.column_stack([t[:50], f[:50]]))
    name = tmp_path / ("b" * length)
    code, _, err = run_gmss("make-bag", name, "--forces", src, "--phi-force", LV_YAML)
    assert code == 0, err
    assert read_force_bag(name).n_samples == 50
    too = tmp_path / ("c" * 251)
    line = one_error_line(*run_gmss("make-bag", too, "--forces", src, "--phi-force", LV_YAML)[::2], "make-bag")
    assert "the bag name is 251 bytes long; at most 250" in line and ".partial" not in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["f.csv", name.name])  # nothing hidden left


def test_item10_import_op4_map_errors_name_the_map(tmp_path):
    """A bad label in the DOF map: the message names the map (what to fix), not the output file."""
    import yaml
    from pyyeti.nastran import op4

    from gmss_ros.io.models import load_model_set

    sc = load_model_set(CONFIG / "galileo.yaml").spacecraft
    ni, s = sc.n_interface, sc.n_modes
    maa = np.block([[sc.m_ii, sc.m_is], [sc.m_is.T, np.eye(s)]])
    kaa = np.block([[sc.k_ii, np.zeros((ni, s))], [np.zeros((s, ni)), np.diag(sc.omega_s ** 2)]])
    op4.write(str(tmp_path / "sc.op4"), ["MAA", "KAA", "DTM"], [maa, kaa, np.hstack([sc.phi_ai, sc.phi_as])])
    base = {"kind": "spacecraft", "format": "op4", "format_version": 1, "op4": "sc.op4",
            "units": {"length": "m", "mass": "kg", "force": "N", "time": "s", "angle": "rad"},
            "interface": list(sc.interface_labels), "dofs": list(sc.labels), "damping": {"zeta_s": 0.01}}
    for field, value, want in (("interface", ["n6_x1", *sc.interface_labels[1:]], "field 'interface': DOF label 'n6_x1'"),
                               ("damping", {"zeta_s": 2.0}, "field 'damping.zeta_s': damping ratios must be")):
        m = tmp_path / f"map_{field}.yaml"
        m.write_text(yaml.safe_dump({**base, field: value}))
        out = tmp_path / "out" / "sc.yaml"
        line = one_error_line(*run_gmss("import-op4", m, "-o", out)[::2], "import-op4")
        assert line.startswith(f"gmss import-op4: error: {m}: {want}") and str(out) not in line, line
        assert not out.exists()


def test_item10_the_crc_error_of_export_gives_offsets_not_epoch_seconds(tmp_path, event, lv):
    """A recording stamped with wall-clock log times (1.798e9 s): the chunk is named by its offset and date."""
    _, f, _ = event
    t = 1.798e9 + np.arange(N) * 2.0 ** -10  # a 1024-Hz recording in wall-clock time (exact in float64)
    rec = write_unchecked_bag(tmp_path / "rec", t, f @ lv.phi_force, list(lv.mode_labels), block_size=100)
    mcap = next(rec.glob("*.mcap"))
    raw = bytearray(mcap.read_bytes())
    k = len(raw) // 3
    raw[k] ^= 0xFF  # one byte inside a chunk's records
    mcap.write_bytes(bytes(raw))
    line = one_error_line(*run_gmss("export", rec, "-o", tmp_path / "x.mcap")[::2], "export")
    assert "fails its CRC" in line and "e+09" not in line, line
    assert "s from the first message, recorded 2026-" in line, line


def test_item2_time_bases_float64_or_a_bag_cannot_hold_are_one_line(tmp_path, event):
    """Found while trying the rule as an adversary: --t0 1e12 was an internal OverflowError (the bag's int64 ns log
    time), --t0 1e308 (no room for the steps) was blamed on the LV model file."""
    t, f, names = event
    src = write_csv(tmp_path / "f.csv", names, f[:20])
    line = one_error_line(*run_gmss("make-bag", tmp_path / "b", "--forces", src, "--phi-force", LV_YAML,
                                    "--sample-rate", 1, "--t0", 1e12)[::2], "make-bag")
    assert "the record ends at t=1e+12 s, beyond what a bag's log time (int64 ns, 9.223e+09 s) holds" in line, line
    line = one_error_line(*run_gmss("make-bag", tmp_path / "b", "--forces", src, "--phi-force", LV_YAML,
                                    "--sample-rate", 5000, "--t0", 1e12)[::2], "make-bag")
    assert "--sample-rate 5000.0 Hz with --t0 1000000000000.0 s: time step not uniform" in line, line
    line = one_error_line(*run_gmss("make-bag", tmp_path / "b", "--forces", src, "--phi-force", LV_YAML,
                                    "--sample-rate", 5000, "--t0", 1e308)[::2], "make-bag")
    assert f"{src}: --sample-rate 5000.0 Hz with --t0 1e+308 s: times must be strictly increasing" in line, line
    assert str(LV_YAML) not in line
    both = write_csv(tmp_path / "w.csv", ["time", *names], np.array([[-1e308, 0, 0, 0], [1e308, 0, 0, 0]]))
    line = one_error_line(*run_gmss("make-bag", tmp_path / "b", "--forces", both, "--phi-force", LV_YAML)[::2],
                          "make-bag")
    assert "the time span -1e+308 s to 1e+308 s of 2 samples gives no finite sample rate" in line, line
    assert not (tmp_path / "b").exists()
