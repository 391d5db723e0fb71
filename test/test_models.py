"""gmss_ros.io.models: loading the shipped model files, round trips, and every bad input."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
import yaml

from gmss_ros.dynamics.launch_vehicle import LaunchVehicle
from gmss_ros.dynamics.spacecraft import Spacecraft
from gmss_ros.io import models

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

CONFIG = Path(__file__).resolve().parents[1] / "config"
FILES = ("galileo.yaml", "galileo_sc.yaml", "galileo_sc.npz", "galileo_lv.yaml", "galileo_lv.npz",
         "galileo_event.yaml", "galileo_event.npz")


@pytest.fixture()
def cfg(tmp_path) -> Path:
    """A private copy of the shipped config files."""
    d = tmp_path / "cfg"
    d.mkdir()
    for name in FILES:
        shutil.copy(CONFIG / name, d / name)
    return d


def _edit_yaml(path: Path, fn) -> None:
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    fn(data)
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(data, fh, sort_keys=False)


def _edit_npz(path: Path, fn) -> None:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    fn(arrays)
    np.savez(path, **arrays)


def _raises(fn, *fragments):
    with pytest.raises(ValueError) as info:
        fn()
    msg = str(info.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return msg


# ------------------------------------------------------------------ round trips
def test_load_spacecraft_matches_direct_construction():
    sc = models.load_spacecraft(CONFIG / "galileo_sc.yaml")
    with open(CONFIG / "galileo_sc.yaml", encoding="utf-8") as fh:
        meta = yaml.safe_load(fh)
    with np.load(CONFIG / "galileo_sc.npz") as z:
        M, K, C = z["mass"], z["stiffness"], z["member_coefficients"]
    idx = [meta["dofs"].index(lab) for lab in meta["interface"]]
    ref = Spacecraft.from_physical(M, K, idx, zeta=0.01, n_modes=12)
    for name in ("m_ii", "m_is", "k_ii", "omega_s", "zeta_s", "phi_ai", "phi_as", "m_ii_res"):
        # the loader runs the same reduction on the same matrices: equal to round-off (not bit for bit:
        # BLAS results may depend on array alignment)
        want = getattr(ref, name)
        np.testing.assert_allclose(getattr(sc, name), want, rtol=0, atol=1e-13 * np.abs(want).max(), err_msg=name)
    assert sc.labels == tuple(meta["dofs"]) and sc.labels[0] == "n1_d1"
    assert sc.interface_labels == tuple(meta["interface"])
    assert sc.member_labels == tuple(m["label"] for m in meta["members"])
    np.testing.assert_array_equal(sc.member_coefficients, C)
    # interface geometry from the node table: Eq. 7 rigid mass = SC mass properties
    m_aa = sc.rigid_mass()
    np.testing.assert_allclose(np.diag(m_aa)[:3], 0.144e6, rtol=1e-12)
    np.testing.assert_allclose(sc.interface_coords[0], meta["nodes"][6])
    assert sc.interface_components.tolist() == [0, 1, 2] * 3
    # the physical model's own fixed-interface solution
    o = np.setdiff1d(np.arange(21), idx)
    w2 = sla.eigh(K[np.ix_(o, o)], M[np.ix_(o, o)], eigvals_only=True)
    np.testing.assert_allclose(sc.omega_s, np.sqrt(w2), rtol=1e-12)


def test_load_launch_vehicle_matches_npz():
    lv = models.load_launch_vehicle(CONFIG / "galileo_lv.yaml")
    assert isinstance(lv, LaunchVehicle)
    with np.load(CONFIG / "galileo_lv.npz") as z:
        np.testing.assert_array_equal(lv.modal_mass, z["modal_mass"])
        np.testing.assert_array_equal(lv.omega, z["omega"])
        np.testing.assert_array_equal(lv.phi_interface, z["phi_interface"])
        np.testing.assert_array_equal(lv.phi_force, z["phi_force"])
    assert lv.n_modes == 63 and lv.n_rigid == 6
    np.testing.assert_array_equal(lv.zeta[:6], 0.0)
    np.testing.assert_array_equal(lv.zeta[6:], 0.01)
    assert lv.mode_labels[:7] == ("R1", "R2", "R3", "R4", "R5", "R6", "N1")
    assert lv.force_labels == ("n200_d1", "n200_d2", "n200_d3")
    assert models.launch_vehicle_interface_labels(CONFIG / "galileo_lv.yaml")[0] == "n6_d1"


def test_load_event():
    t, f, ch = models.load_event(CONFIG / "galileo_event.yaml")
    assert t.shape == (20001,) and f.shape == (20001, 3)
    assert ch == ("n200_d1", "n200_d2", "n200_d3")
    assert t.dtype == f.dtype == np.float64


def test_model_set_resolves_paths_relative_to_the_file(cfg, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not the config directory
    ms = models.load_model_set(cfg / "galileo.yaml")
    assert ms.files["spacecraft"] == cfg / "galileo_sc.yaml"
    assert ms.files["event"] == cfg / "galileo_event.yaml"
    assert ms.interface_labels == ms.spacecraft.interface_labels
    assert ms.parameters["launch_vehicle"] == "galileo_lv.yaml"
    assert ms.event[1].shape == (20001, 3)
    # a named node section is read too; the event is optional
    with open(cfg / "galileo.yaml", encoding="utf-8") as fh:
        params = yaml.safe_load(fh)["/**"]["ros__parameters"]
    params.pop("event")
    with open(cfg / "coupling.yaml", "w", encoding="utf-8") as fh:
        yaml.safe_dump({"coupling": {"ros__parameters": params}}, fh)
    ms2 = models.load_model_set(cfg / "coupling.yaml", node="coupling")
    assert ms2.event is None


def test_resolve_model_path_falls_back_to_the_source_config():
    p = models.resolve_model_path("galileo_sc.yaml", base_dir="/nonexistent")
    assert p == CONFIG / "galileo_sc.yaml"
    assert models.resolve_model_path("/abs/x.yaml") == Path("/abs/x.yaml")


def test_craig_bampton_file_round_trip(tmp_path):
    sc = models.load_spacecraft(CONFIG / "galileo_sc.yaml")
    np.savez(tmp_path / "cb.npz", m_ii=sc.m_ii, m_is=sc.m_is, k_ii=sc.k_ii, omega_s=sc.omega_s,
             phi_ai=sc.phi_ai, phi_as=sc.phi_as, member_coefficients=sc.member_coefficients)
    with open(CONFIG / "galileo_sc.yaml", encoding="utf-8") as fh:
        meta = yaml.safe_load(fh)
    cb = {k: meta[k] for k in ("kind", "format_version", "name", "units", "interface", "dofs", "nodes", "members")}
    cb.update(representation="craig_bampton", matrices="cb.npz", damping={"zeta_s": 0.01})
    with open(tmp_path / "cb.yaml", "w", encoding="utf-8") as fh:
        yaml.safe_dump(cb, fh)
    sc2 = models.load_spacecraft(tmp_path / "cb.yaml")
    for name in ("m_ii", "m_is", "k_ii", "omega_s", "zeta_s", "phi_ai", "phi_as", "m_ii_res", "member_coefficients"):
        np.testing.assert_allclose(getattr(sc2, name), getattr(sc, name), rtol=0,
                                   atol=1e-12 * max(np.abs(getattr(sc, name)).max(), 1e-300), err_msg=name)
    assert sc2.labels == sc.labels and sc2.interface_labels == sc.interface_labels
    # without output DOFs: phi_ai defaults to the interface itself
    np.savez(tmp_path / "cb2.npz", m_ii=sc.m_ii, m_is=sc.m_is, k_ii=sc.k_ii, omega_s=sc.omega_s)
    for key in ("dofs", "members"):
        cb.pop(key)
    cb["matrices"] = "cb2.npz"
    with open(tmp_path / "cb2.yaml", "w", encoding="utf-8") as fh:
        yaml.safe_dump(cb, fh)
    sc3 = models.load_spacecraft(tmp_path / "cb2.yaml")
    np.testing.assert_array_equal(sc3.phi_ai, np.eye(9))
    assert sc3.labels == sc.interface_labels


def test_parse_dof_label():
    assert models.parse_dof_label("n12_d3") == (12, 2)
    for bad in ("n1_d7", "x1_d1", "n1d1", 5):
        with pytest.raises(ValueError, match="n<node>_d<1..6>"):
            models.parse_dof_label(bad)


# ------------------------------------------------------------------ bad inputs: spacecraft
SC_YAML_CASES = [
    ("missing dofs", lambda d: d.pop("dofs"), "'dofs'"),
    ("missing interface", lambda d: d.pop("interface"), "'interface'"),
    ("missing units", lambda d: d.pop("units"), "'units'"),
    ("missing matrices", lambda d: d.pop("matrices"), "'matrices'"),
    ("missing representation", lambda d: d.pop("representation"), "'representation'"),
    ("missing damping", lambda d: d.pop("damping"), "'damping.zeta_s'"),
    ("unknown unit", lambda d: d["units"].update(length="mm"), "'units.length'"),
    ("unknown quantity", lambda d: d["units"].update(temperature="K"), "'units.temperature'"),
    ("partial units: time only", lambda d: d.update(units={"time": "s"}), "'units.length': not declared"),
    ("partial units: no angle", lambda d: d["units"].pop("angle"), "'units.angle': not declared"),
    ("partial units: no mass", lambda d: d["units"].pop("mass"), "missing: mass"),
    ("wrong kind", lambda d: d.update(kind="launch_vehicle"), "'kind'"),
    ("wrong version", lambda d: d.update(format_version=7), "'format_version'"),
    ("bad representation", lambda d: d.update(representation="guyan"), "'representation'"),
    ("interface not in dofs", lambda d: d["interface"].__setitem__(0, "n9_d1"), "'interface'"),
    ("duplicate dof", lambda d: d["dofs"].__setitem__(1, "n1_d1"), "'dofs'"),
    ("bad label", lambda d: d["dofs"].__setitem__(0, "node1_x"), "'dofs'"),
    ("too few dofs", lambda d: d["dofs"].pop(0), "'mass'"),
    ("damping out of range", lambda d: d["damping"].update(zeta_s=1.5), "'damping.zeta_s'"),
    ("damping wrong length", lambda d: d["damping"].update(zeta_s=[0.01] * 5), "'damping.zeta_s'"),
    ("damping not a number", lambda d: d["damping"].update(zeta_s="one percent"), "'damping.zeta_s'"),
    ("n_modes too large", lambda d: d.update(n_modes=13), "'n_modes'"),
    ("n_modes not integer", lambda d: d.update(n_modes=2.5), "'n_modes'"),
    ("member unit", lambda d: d["members"][0].update(units="kN"), "'members[0].units'"),
    ("member count", lambda d: d["members"].pop(), "'member_coefficients'"),
    ("node not a triple", lambda d: d["nodes"].update({6: [0.0, 1.6]}), "'nodes.6'"),
    ("interface node missing", lambda d: d["nodes"].pop(8), "'interface'"),
]


@pytest.mark.parametrize("case, edit, field", SC_YAML_CASES, ids=[c[0] for c in SC_YAML_CASES])
def test_spacecraft_yaml_errors_name_file_and_field(cfg, case, edit, field):
    path = cfg / "galileo_sc.yaml"
    _edit_yaml(path, edit)
    msg = _raises(lambda: models.load_spacecraft(path), field)
    assert "galileo_sc" in msg


def _set(key, value):
    return lambda z: z.__setitem__(key, value)


def _nan(key):
    def fn(z):
        a = z[key].copy()
        a.flat[7] = np.nan
        z[key] = a
    return fn


SC_NPZ_CASES = [
    ("missing stiffness", lambda z: z.pop("stiffness"), "'stiffness'"),
    ("wrong shape", lambda z: z.__setitem__("mass", z["mass"][:20]), "'mass'"),
    ("nan", _nan("stiffness"), "'stiffness'"),
    ("int dtype", lambda z: z.__setitem__("mass", z["mass"].astype(np.int64)), "'mass'"),
    ("string dtype", _set("mass", np.array(["a"] * 21)), "'mass'"),
    ("complex dtype", lambda z: z.__setitem__("stiffness", z["stiffness"].astype(complex)), "'stiffness'"),
    ("member shape", lambda z: z.__setitem__("member_coefficients", z["member_coefficients"][:, :20]),
     "'member_coefficients'"),
    ("unsymmetric mass", lambda z: z.__setitem__("mass", z["mass"] + np.triu(np.ones((21, 21)), 1)), "mass"),
    ("mechanism", lambda z: z.__setitem__("stiffness", np.zeros((21, 21))), "stiffness"),
]


@pytest.mark.parametrize("case, edit, field", SC_NPZ_CASES, ids=[c[0] for c in SC_NPZ_CASES])
def test_spacecraft_npz_errors_name_file_and_field(cfg, case, edit, field):
    _edit_npz(cfg / "galileo_sc.npz", edit)
    msg = _raises(lambda: models.load_spacecraft(cfg / "galileo_sc.yaml"), field)
    assert "galileo_sc" in msg


def test_missing_files(cfg):
    _raises(lambda: models.load_spacecraft(cfg / "nope.yaml"), "nope.yaml", "not found")
    (cfg / "galileo_sc.npz").unlink()
    _raises(lambda: models.load_spacecraft(cfg / "galileo_sc.yaml"), "galileo_sc.yaml", "galileo_sc.npz", "not found")
    (cfg / "galileo_lv.npz").write_bytes(b"not a zip")
    _raises(lambda: models.load_launch_vehicle(cfg / "galileo_lv.yaml"), "galileo_lv.npz")
    (cfg / "broken.yaml").write_text("a: [1, 2\n")
    _raises(lambda: models.load_event(cfg / "broken.yaml"), "broken.yaml", "YAML")
    (cfg / "list.yaml").write_text("- 1\n- 2\n")
    _raises(lambda: models.load_event(cfg / "list.yaml"), "list.yaml", "mapping")


def test_object_arrays_are_refused(cfg):
    with np.load(cfg / "galileo_sc.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["mass"] = np.array([None] * 3, dtype=object)
    np.savez(cfg / "galileo_sc.npz", **arrays)
    _raises(lambda: models.load_spacecraft(cfg / "galileo_sc.yaml"), "galileo_sc.npz")


# ------------------------------------------------------------------ bad inputs: launch vehicle
LV_CASES = [
    ("yaml missing modes", "yaml", lambda d: d.pop("modes"), "'modes'"),
    ("yaml missing interface", "yaml", lambda d: d.pop("interface"), "'interface'"),
    ("yaml missing elastic damping", "yaml", lambda d: d["damping"].pop("elastic"), "'damping.elastic'"),
    ("yaml rigid damping", "yaml", lambda d: d["damping"].update(rigid=0.02), "'damping.rigid'"),
    ("yaml n_rigid", "yaml", lambda d: d.update(n_rigid=5), "'n_rigid'"),
    ("yaml n_elastic", "yaml", lambda d: d.update(n_elastic=50), "'n_elastic'"),
    ("yaml unit", "yaml", lambda d: d["units"].update(force="lbf"), "'units.force'"),
    ("yaml partial units", "yaml", lambda d: d.update(units={"time": "s"}), "missing: length, mass, force, angle"),
    ("yaml representation", "yaml", lambda d: d.update(representation="physical"), "'representation'"),
    ("yaml too many modes", "yaml", lambda d: d["modes"].append("N58"), "'modal_mass'"),
    ("yaml forcing count", "yaml", lambda d: d["forcing"].pop(), "'phi_force'"),
    ("npz omega shape", "npz", lambda z: z.__setitem__("omega", z["omega"][:62]), "'omega'"),
    ("npz phi_interface shape", "npz", lambda z: z.__setitem__("phi_interface", z["phi_interface"][:8]),
     "'phi_interface'"),
    ("npz nan", "npz", _nan("phi_interface"), "'phi_interface'"),
    ("npz missing modal_mass", "npz", lambda z: z.pop("modal_mass"), "'modal_mass'"),
    ("npz negative omega", "npz", lambda z: z.__setitem__("omega", -z["omega"]), "omega"),
    ("npz unnormalised", "npz", lambda z: z.__setitem__("modal_mass", 2.0 * z["modal_mass"]), "modal_mass"),
]


def _broken(cfg, stem: str, which: str, edit):
    """``cfg/<stem>.yaml`` after ``edit`` of its YAML (``which="yaml"``) or of its ``.npz``."""
    if which == "yaml":
        _edit_yaml(cfg / f"{stem}.yaml", edit)
    else:
        _edit_npz(cfg / f"{stem}.npz", edit)
    return cfg / f"{stem}.yaml"


@pytest.mark.parametrize("case, which, edit, field", LV_CASES, ids=[c[0] for c in LV_CASES])
def test_launch_vehicle_errors_name_file_and_field(cfg, case, which, edit, field):
    path = _broken(cfg, "galileo_lv", which, edit)
    assert "galileo_lv" in _raises(lambda: models.load_launch_vehicle(path), field)


# ------------------------------------------------------------------ bad inputs: event
def _times_not_increasing(z):
    t = z["times"].copy()
    t[10] = t[9]
    z["times"] = t


EVENT_CASES = [
    ("yaml missing channels", "yaml", lambda d: d.pop("channels"), "'channels'"),
    ("yaml missing data", "yaml", lambda d: d.pop("data"), "'data'"),
    ("yaml time unit", "yaml", lambda d: d["units"].update(time="ms"), "'units.time'"),
    ("yaml force unit undeclared", "yaml", lambda d: d["units"].pop("force"), "'units.force': not declared"),
    ("yaml wrong rate", "yaml", lambda d: d.update(sample_rate_hz=4000.0), "'sample_rate_hz'"),
    ("yaml extra channel", "yaml", lambda d: d["channels"].append("n200_d4"), "'force'"),
    ("npz times not increasing", "npz", _times_not_increasing, "'times'"),
    ("npz force shape", "npz", lambda z: z.__setitem__("force", z["force"][:-1]), "'force'"),
    ("npz nan", "npz", _nan("force"), "'force'"),
    ("npz 2-D times", "npz", lambda z: z.__setitem__("times", z["times"][:, None]), "'times'"),
    ("npz int times", "npz", lambda z: z.__setitem__("times", np.arange(z["times"].size)), "'times'"),
]


@pytest.mark.parametrize("case, which, edit, field", EVENT_CASES, ids=[c[0] for c in EVENT_CASES])
def test_event_errors_name_file_and_field(cfg, case, which, edit, field):
    path = _broken(cfg, "galileo_event", which, edit)
    assert "galileo_event" in _raises(lambda: models.load_event(path), field)


# ------------------------------------------------------------------ bad inputs: model set
def test_model_set_errors(cfg):
    params = cfg / "galileo.yaml"

    def edit(fn):
        _edit_yaml(params, lambda d: fn(d["/**"]["ros__parameters"]))

    edit(lambda p: p.pop("spacecraft"))
    _raises(lambda: models.load_model_set(params), "galileo.yaml", "'ros__parameters.spacecraft'")
    edit(lambda p: p.update(spacecraft=3))
    _raises(lambda: models.load_model_set(params), "galileo.yaml", "'ros__parameters.spacecraft'")
    edit(lambda p: p.update(spacecraft="missing_sc.yaml"))
    _raises(lambda: models.load_model_set(params), "missing_sc.yaml", "not found")
    edit(lambda p: p.update(spacecraft="galileo_sc.yaml"))
    # interface order differs between the SC and the LV
    _edit_yaml(cfg / "galileo_lv.yaml", lambda d: d.update(interface=d["interface"][3:] + d["interface"][:3]))
    _raises(lambda: models.load_model_set(params), "galileo.yaml", "interface", "galileo_sc.yaml", "galileo_lv.yaml")
    shutil.copy(CONFIG / "galileo_lv.yaml", cfg / "galileo_lv.yaml")
    # event channels differ from the LV forcing DOFs
    _edit_yaml(cfg / "galileo_event.yaml", lambda d: d.update(channels=["n201_d1", "n201_d2", "n201_d3"]))
    _raises(lambda: models.load_model_set(params), "galileo_event.yaml", "channels")
    # not a parameters file / no such node section
    _raises(lambda: models.load_model_set(cfg / "galileo_sc.yaml"), "galileo_sc.yaml", "ros__parameters")
    _raises(lambda: models.load_model_set(params, node="bounds"), "galileo.yaml", "bounds")


# ------------------------------------------------------------------ interface labels, one check
def test_launch_vehicle_carries_its_interface_labels_and_one_check_compares_them(cfg):
    """The LV file's ``interface`` list is on the loaded model; check_interfaces compares it with the SC's."""
    meta = yaml.safe_load((CONFIG / "galileo_lv.yaml").read_text(encoding="utf-8"))
    lv = models.load_launch_vehicle(CONFIG / "galileo_lv.yaml")
    sc = models.load_spacecraft(CONFIG / "galileo_sc.yaml")
    assert lv.interface_labels == tuple(meta["interface"])
    assert lv.interface_labels == models.launch_vehicle_interface_labels(CONFIG / "galileo_lv.yaml")
    assert models.check_interfaces(sc, lv) == tuple(meta["interface"])
    # the same labels in another order: rows of phi_interface would be taken for the wrong DOFs
    _edit_yaml(cfg / "galileo_lv.yaml", lambda d: d.update(interface=d["interface"][3:] + d["interface"][:3]))
    lv_perm = models.load_launch_vehicle(cfg / "galileo_lv.yaml")
    _raises(lambda: models.check_interfaces(sc, lv_perm, where="P", sc_source="S.yaml", lv_source="L.yaml"),
            "P: interface DOFs differ between S.yaml", "and L.yaml", meta["interface"][3], "same order required")
    # an LV built without labels is checked by its number of interface rows only
    bare = LaunchVehicle(lv.modal_mass, lv.omega, lv.zeta, lv.phi_interface)
    assert bare.interface_labels == ()
    assert models.check_interfaces(sc, bare) == sc.interface_labels
    short = LaunchVehicle(lv.modal_mass, lv.omega, lv.zeta, lv.phi_interface[:6])
    _raises(lambda: models.check_interfaces(sc, short), "interface DOFs differ", "6 unlabelled rows")
    _raises(lambda: LaunchVehicle(lv.modal_mass, lv.omega, lv.zeta, lv.phi_interface, interface_labels=["n6_d1"]),
            "interface_labels", "expected 9")


# ------------------------------------------------------------------ package data, one lookup
def test_package_data_lookup_source_tree_then_installed_prefixes(tmp_path, monkeypatch):
    from gmss_ros import _paths

    monkeypatch.setattr(_paths.sys, "prefix", str(tmp_path / "no_prefix"))  # an installed copy must not interfere
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert _paths.find_data("config", "galileo.yaml", kind="file") == CONFIG / "galileo.yaml"
    assert _paths.find_data("config", kind="file") is None  # a directory is not a file
    assert _paths.shipped_bag() == CONFIG.parent / "bags" / "galileo_liftoff"
    # an ament/colcon prefix: <prefix>/share/gmss_ros/config is searched after the source tree
    prefix = tmp_path / "install"
    share_cfg = prefix / "share" / "gmss_ros" / "config"
    share_cfg.mkdir(parents=True)
    (share_cfg / "only_installed.yaml").write_text("x: 1\n", encoding="utf-8")
    (share_cfg / "galileo.yaml").write_text("x: 1\n", encoding="utf-8")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    assert _paths.share_dirs()[0] == CONFIG.parent
    assert _paths.share_dirs()[-1] == prefix / "share" / "gmss_ros"
    assert _paths.share_dirs(installed_first=True)[-1] == CONFIG.parent
    assert models.resolve_model_path("only_installed.yaml") == share_cfg / "only_installed.yaml"
    assert models.resolve_model_path("galileo.yaml") == CONFIG / "galileo.yaml"  # source tree first
    assert _paths.find_data("config", "galileo.yaml", installed_first=True) == share_cfg / "galileo.yaml"
    # not found anywhere: the first candidate, so that the error names it
    assert models.resolve_model_path("nope.yaml", base_dir=tmp_path) == tmp_path / "nope.yaml"
