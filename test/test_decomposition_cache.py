"""The decomposition cache: warm starts read the file; a bad file is detected, never used, recomputed."""
import os
import sys
import warnings

import numpy as np
import pytest

from gmss_ros.dynamics import couple
from gmss_ros.dynamics import decomposition_cache as dc
from gmss_ros.dynamics.integrate import ModalDecomposition

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "bench"))
from synthetic import cla_force, cla_launch_vehicle, cla_spacecraft  # noqa: E402

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

DT = 1 / 2000


@pytest.fixture(scope="module")
def models():
    """The CLA-size generator at a reduced size: 60 SC modes + 6 + 50 LV modes = 116 coupled DOF (>= MIN_DOF),
    non-classical damping (c_ii, component modal damping)."""
    sc = cla_spacecraft(14, n_modes=60, n_out=30, n_members=6)
    lv = cla_launch_vehicle(14, n_elastic=50)
    return sc, lv, cla_force(400, DT)


@pytest.fixture(scope="module")
def fresh(models):
    """Accelerations of an integrator whose decomposition was computed (no cache)."""
    sc, lv, F_J = models
    return couple(lv, sc).integrator(DT).step(force=F_J).sc_acceleration(0)


def _run(models, cache_dir):
    sc, lv, F_J = models
    system = couple(lv, sc)
    assert system.n_dof >= dc.MIN_DOF
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        acc = system.integrator(DT, cache_dir=cache_dir).step(force=F_J).sc_acceleration(0)
    return acc, [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)], system


def _close(a, b):
    return np.abs(a - b).max() <= 1e-12 * np.abs(b).max()


def _files(d):
    return sorted(d.glob("decomposition-*.npz"))


def test_warm_start_reads_the_file_and_gives_the_same_response(models, fresh, tmp_path, monkeypatch):
    acc, notes, _ = _run(models, tmp_path)
    assert not notes and len(_files(tmp_path)) == 1 and _close(acc, fresh)
    computed = []
    monkeypatch.setattr(ModalDecomposition, "__init__", lambda *a, **k: computed.append(1) or (_ for _ in ()).throw(
        AssertionError("the decomposition was computed on a warm start")))
    acc2, notes2, system = _run(models, tmp_path)
    assert not computed and not notes2 and _close(acc2, fresh)
    # and it is the decomposition of this system: A_y V = V diag(mu), checked here independently of the cache
    dec = system.modal_decomposition()
    np.testing.assert_allclose(dec.Ay @ dec.V, dec.V * dec.mu[None, :], atol=1e-9 * np.abs(dec.Ay).max())


def _rewrite(path, **changes):
    """Rewrite a cache file with some arrays changed (and, with ``rehash``, a content hash that matches them)."""
    rehash = changes.pop("rehash", False)
    with np.load(path, allow_pickle=False) as f:
        data = {k: f[k] for k in f.files}
    data.update(changes)
    if rehash:
        arrays = {k: v for k, v in data.items() if k not in ("key", "content_hash")}
        data["content_hash"] = np.array(dc._content_hash(arrays))
    with open(path, "wb") as fh:
        np.savez(fh, **data)


@pytest.mark.parametrize("damage, reason", [
    ("truncate", "unreadable"),
    ("flip", ("content hash mismatch", "Bad CRC")),  # the zip's own CRC may see it first
    ("edit", "content hash mismatch"),
    ("edit_rehash", "numerical check failed: V^-1 V != I"),
    ("mu_rehash", "numerical check failed: A_y V != V diag(mu)"),
    ("other_key", "key mismatch"),
    ("garbage", "unreadable"),
])
def test_a_damaged_file_is_detected_never_used_and_replaced(models, fresh, tmp_path, damage, reason):
    _run(models, tmp_path)
    (path,) = _files(tmp_path)
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "flip":  # one byte inside the largest array (uncompressed npz: its bytes are in the file)
        k = len(raw) // 2
        path.write_bytes(raw[:k] + bytes([raw[k] ^ 0x10]) + raw[k + 1:])
    elif damage == "garbage":
        path.write_bytes(b"not a cache file")
    else:
        with np.load(path, allow_pickle=False) as f:
            V, mu = f["V"].copy(), f["mu"].copy()
        V[:, 5] *= 1.001  # a wrong mode shape
        mu[5] *= 1.0 + 1e-4  # a wrong eigenvalue
        if damage == "edit":
            _rewrite(path, V=V)
        elif damage == "edit_rehash":  # consistent hash, wrong content: the numerical probe catches it
            _rewrite(path, V=V, rehash=True)
        elif damage == "mu_rehash":
            _rewrite(path, mu=mu, rehash=True)
        else:
            _rewrite(path, key=np.array("0" * 64))
    acc, notes, system = _run(models, tmp_path)
    reasons = (reason,) if isinstance(reason, str) else reason
    assert len(notes) == 1 and str(path) in notes[0] and "recomputed" in notes[0], notes
    assert any(r in notes[0] for r in reasons), notes
    assert _close(acc, fresh)  # the damaged content was not used
    # the file was written again and is good: the next start reads it without a notice
    acc2, notes2, _ = _run(models, tmp_path)
    assert not notes2 and _close(acc2, fresh)


def test_any_model_change_is_another_key(models, tmp_path):
    sc, lv, F_J = models
    system = couple(lv, sc)
    key = dc.system_key(system.mass, system.damping, system.stiffness, system.input_matrix, system.n_rigid)
    K = system.stiffness.copy()
    K[7, 7] *= 1.0 + 1e-15 * 8  # a few ulps
    assert dc.system_key(system.mass, system.damping, K, system.input_matrix, system.n_rigid) != key
    C = system.damping.copy()
    C[0, 1] = C[1, 0] = C[0, 1] * (1.0 + 1e-15)
    assert dc.system_key(system.mass, C, system.stiffness, system.input_matrix, system.n_rigid) != key
    assert dc.system_key(system.mass, system.damping, system.stiffness, system.input_matrix, None) != key
    # a stiffer spacecraft mode: the cached file of the first model is not used for the second
    _run(models, tmp_path)
    sc2 = type(sc).from_craig_bampton(sc.m_ii, sc.m_is, sc.k_ii, sc.omega_s * 1.001, sc.zeta_s, c_ii=sc.c_ii,
                                      m_ii_res=sc.m_ii_res, phi_ai=sc.phi_ai, phi_as=sc.phi_as)
    acc_cached, notes, _ = _run((sc2, lv, F_J), tmp_path)
    assert not notes and len(_files(tmp_path)) == 2
    acc_fresh = couple(lv, sc2).integrator(DT).step(force=F_J).sc_acceleration(0)
    assert _close(acc_cached, acc_fresh)


def test_small_systems_and_no_cache_dir_write_nothing(tmp_path):
    sc = cla_spacecraft(14, n_modes=10, n_out=30, n_members=6)
    lv = cla_launch_vehicle(14, n_elastic=20)
    assert couple(lv, sc).n_dof < dc.MIN_DOF
    couple(lv, sc).integrator(DT, cache_dir=tmp_path)
    couple(lv, sc).integrator(DT, cache_dir="")
    assert not list(tmp_path.iterdir())


def test_an_unwritable_directory_is_a_notice_not_an_error(models, fresh, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache directory should be")
    acc, notes, _ = _run(models, blocker / "cache")
    assert len(notes) == 1 and "cannot write" in notes[0] and _close(acc, fresh)


def test_old_files_are_pruned(models, tmp_path, monkeypatch):
    monkeypatch.setattr(dc, "MAX_FILES", 2)
    for k in range(4):
        (tmp_path / f"decomposition-old{k}.npz").write_bytes(b"x")
        os.utime(tmp_path / f"decomposition-old{k}.npz", (1000 + k, 1000 + k))
    _run(models, tmp_path)
    names = [p.name for p in _files(tmp_path)]
    assert len(names) == 2 and "decomposition-old3.npz" in names


def test_default_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert dc.default_cache_dir() == tmp_path / "gmss_ros"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert dc.default_cache_dir() == tmp_path / ".cache" / "gmss_ros"
