"""gmss_ros.inputs: paths -> the offline analysis inputs, and its errors (ValueErrors naming the file or field)."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from gmss_ros import inputs
from gmss_ros.io.bag import write_force_bag

CONFIG = Path(__file__).resolve().parents[1] / "config"
SC, LV, PARAMS = CONFIG / "galileo_sc.yaml", CONFIG / "galileo_lv.yaml", CONFIG / "galileo.yaml"


def test_event_of_a_parameters_file_gives_phi_lj_f_j():
    """The event's modal forces are F_J Phi_Jl of its physical forces (the npz and the LV's matrix read here)."""
    inp = inputs.load_inputs(params=PARAMS)
    raw = np.load(CONFIG / "galileo_event.npz")
    lv_doc = yaml.safe_load(LV.read_text(encoding="utf-8"))
    phi_jl = np.load(CONFIG / lv_doc["matrices"])["phi_force"]
    expected = raw["force"] @ phi_jl
    assert inp.modal_force.shape == expected.shape and inp.modal_channels is None
    np.testing.assert_allclose(inp.modal_force, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)))
    np.testing.assert_array_equal(inp.times, raw["times"])
    assert inp.example and inp.source.startswith("event ") and "20001 samples" in inp.source


def test_bag_and_model_files():
    t, f, ch = inputs.load_models(params=PARAMS).event
    lv = inputs.load_models(sc=SC, lv=LV).launch_vehicle
    inp = inputs.load_inputs(sc=SC, lv=LV, bag=CONFIG.parent / "bags" / "galileo_liftoff")
    assert inp.model_files["spacecraft"].endswith("galileo_sc.yaml") and inp.example
    assert inp.modal_channels == list(lv.mode_labels) and inp.physical_channels == list(ch)
    np.testing.assert_array_equal(inp.physical_force, f)


@pytest.mark.parametrize("kw, text", [
    ({"params": PARAMS, "sc": SC}, "--params and --sc/--lv are alternatives"),
    ({"sc": SC}, "--sc and --lv go together"),
    ({"lv": LV}, "--sc and --lv go together"),
])
def test_options_that_do_not_go_together(kw, text):
    with pytest.raises(inputs.OptionError, match=text):
        inputs.load_inputs(**kw)


def test_missing_files_are_named(tmp_path):
    # the bag is checked before the models: its error, not the missing model file's
    with pytest.raises(inputs.InputError, match=rf"{tmp_path / 'nope'}: bag not found") as exc:
        inputs.load_inputs(sc=tmp_path / "sc.yaml", lv=LV, bag=tmp_path / "nope")
    assert not isinstance(exc.value, inputs.OptionError)
    with pytest.raises(inputs.InputError, match=r"sc\.yaml: spacecraft model file not found"):
        inputs.load_inputs(sc=tmp_path / "sc.yaml", lv=LV)
    with pytest.raises(inputs.InputError, match=r"nope\.yaml: parameters file not found"):
        inputs.load_models(params=tmp_path / "nope.yaml")
    with pytest.raises(inputs.InputError, match=r"run\.json: missing field 'bag'"):
        inputs.run_bag(tmp_path, {"state": "final"})


def test_a_bag_for_other_models_is_refused(tmp_path):
    bag = write_force_bag(tmp_path / "five", np.arange(200) / 1000.0, np.zeros((200, 5)))
    with pytest.raises(inputs.BagMismatch, match=r"five .*5 modal-force channels.*other models"):
        inputs.load_inputs(sc=SC, lv=LV, bag=bag)


def test_an_event_case_needs_the_forcing_dofs_in_order(tmp_path):
    """A campaign's event case: channels other than the LV's forcing DOFs (here reordered) are refused by name."""
    shutil.copy(CONFIG / "galileo_event.npz", tmp_path / "galileo_event.npz")
    doc = yaml.safe_load((CONFIG / "galileo_event.yaml").read_text(encoding="utf-8"))
    doc["launch_vehicle"] = str(LV)
    (tmp_path / "ok.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    inp = inputs.load_event_inputs(SC, LV, tmp_path / "ok.yaml")
    np.testing.assert_array_equal(inp.modal_force, inputs.load_inputs(params=PARAMS).modal_force)
    doc["channels"] = doc["channels"][::-1]
    (tmp_path / "swapped.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    with pytest.raises(inputs.InputError, match=r"swapped\.yaml: field 'channels'.*same order required"):
        inputs.load_event_inputs(SC, LV, tmp_path / "swapped.yaml")
