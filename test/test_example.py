"""The shipped Galileo example (config/galileo_*) against the paper's numbers and its generator.

Truth here is independent of the core library: frequencies, masses and ranks are
recomputed from the committed physical matrices with scipy; only the last tests use
``gmss_ros.dynamics`` (coupled transient) as a consumer of the files.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
import yaml

from tools.examples import galileo

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics

CONFIG = Path(__file__).resolve().parents[1] / "config"
G0 = 9.80665


def _yaml(name: str) -> dict:
    with open(CONFIG / name, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def _npz(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _sig4(x: float) -> float:
    """Round to 4 significant digits."""
    return float(f"{x:.4g}")


def _rigid(labels, nodes, ref=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Rigid-body transformation written out here (independent of gmss_ros.dynamics.rigid)."""
    phi = np.zeros((len(labels), 6))
    a = np.asarray(ref, dtype=float)
    for row, lab in enumerate(labels):
        node, comp = lab[1:].split("_d")
        x, y, z = np.asarray(nodes[int(node)], dtype=float) - a
        c = int(comp) - 1
        phi[row, c] = 1.0
        if c == 0:
            phi[row, 4], phi[row, 5] = z, -y
        elif c == 1:
            phi[row, 3], phi[row, 5] = -z, x
        elif c == 2:
            phi[row, 3], phi[row, 4] = y, -x
    return phi


@pytest.fixture(scope="module")
def sc_files():
    return _yaml("galileo_sc.yaml"), _npz(CONFIG / "galileo_sc.npz")


@pytest.fixture(scope="module")
def lv_files():
    return _yaml("galileo_lv.yaml"), _npz(CONFIG / "galileo_lv.npz")


@pytest.fixture(scope="module")
def event_files():
    return _yaml("galileo_event.yaml"), _npz(CONFIG / "galileo_event.npz")


# ------------------------------------------------------------------ reproducibility
def _assert_close_tree(a, b, where=""):
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), where
        for k in a:
            _assert_close_tree(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            _assert_close_tree(x, y, f"{where}[{k}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), where
    else:
        assert a == b, where


def test_generator_reproduces_committed_files(tmp_path):
    paths = galileo.write_model_files(tmp_path)
    committed = sorted(p.name for p in CONFIG.glob("galileo*"))
    assert sorted(paths) == committed
    # LV mode shapes: apply the documented sign rule to both before comparing
    lv_yaml = _yaml("galileo_lv.yaml")
    trans = np.array([int(lab.split("_d")[1]) <= 3 for lab in lv_yaml["dofs"]])
    for name in committed:
        if name.endswith(".yaml"):
            with open(tmp_path / name, encoding="utf-8") as fh:
                fresh = yaml.safe_load(fh)
            _assert_close_tree(fresh, _yaml(name), name)
            continue
        new, old = _npz(tmp_path / name), _npz(CONFIG / name)
        assert sorted(new) == sorted(old), name
        if name == "galileo_lv.npz":
            for z in (new, old):
                phi = galileo.normalise_signs(z["phi"][:, 6:], rows=np.flatnonzero(trans))
                flip = np.sign(np.sum(phi * z["phi"][:, 6:], axis=0))
                for key in ("phi", "phi_interface", "phi_force"):
                    z[key] = z[key].copy()
                    z[key][:, 6:] *= flip
        for key in old:
            a, b = new[key], old[key]
            assert a.shape == b.shape and a.dtype == b.dtype, (name, key)
            if name == "galileo_lv.npz" and key in ("phi", "phi_interface", "phi_force", "omega"):
                continue  # eigen-solution: per-mode tolerance from its conditioning, below
            # Assembly, static condensation and the Φᵀ M Φ products are sums of a few hundred terms:
            # round-off differs between CPUs (BLAS kernels, FMA, summation order) by ~1e-16 of the
            # largest entry (measured: <= 2e-16); 1e-12 leaves a wide margin.
            scale = max(float(np.max(np.abs(b))), 1e-300)
            assert float(np.max(np.abs(a - b))) <= 1e-12 * scale, (name, key)
        if name == "galileo_lv.npz":
            _assert_modes_within_conditioning(new, old)


def _assert_modes_within_conditioning(new: dict, old: dict) -> None:
    """Regenerated LV modes equal the committed ones within what their conditioning guarantees.

    A backward-stable symmetric-definite eigensolver returns the eigenpairs of (K + E, M) with
    ``||E|| ~ eps ||K||``.  In the mass metric the eigenvector of mode j then turns by at most
    ``||E|| / gap_j`` (Davis-Kahan): ``eps * lambda_max / min_k |lambda_j - lambda_k|``, relative to the
    unit-mass vector, for every component (so the interface and forcing rows too).  The eigenvalue moves
    by at most ``eps * lambda_max`` (Weyl), i.e. omega_j by ``eps * lambda_max / (2 omega_j)``.  Different
    CPUs (BLAS kernels, SIMD width, FMA) are different E, so this is what may differ between machines;
    the stiff LV model (lambda_max / lambda_N1 ~ 1e7) makes the low modes the sensitive ones (measured
    across CPUs: up to 1e-9 on N1, N2 against 1e-14 on the high modes).  A constant of 100 covers the
    solver's norm constants.
    """
    lam = sla.eigh(old["stiffness"], old["mass"], eigvals_only=True)
    lam_max = float(lam[-1])
    eps = np.finfo(float).eps
    n_modes = old["omega"].size
    lam_kept = old["omega"] ** 2
    n_rigid = int(np.sum(old["omega"] == 0.0))
    np.testing.assert_array_equal(new["omega"][:n_rigid], 0.0)  # rigid modes are defined as exactly 0
    # the rigid-body modes are the exact rigid transformation: assembled, not solved for
    for key in ("phi", "phi_interface", "phi_force"):
        np.testing.assert_allclose(new[key][:, :n_rigid], old[key][:, :n_rigid], rtol=0,
                                   atol=1e-12 * np.abs(old[key][:, :n_rigid]).max(), err_msg=key)
    for j in range(n_rigid, n_modes):
        others = np.delete(lam, j)  # the full spectrum: the gap to the first dropped mode counts too
        gap = float(np.min(np.abs(others - lam_kept[j])))
        turn = 100 * eps * lam_max / gap
        unit = float(np.sqrt(old["phi"][:, j] @ old["mass"] @ old["phi"][:, j]))  # = 1 (unit mass)
        for key in ("phi", "phi_interface", "phi_force"):
            err = float(np.max(np.abs(new[key][:, j] - old[key][:, j])))
            # components of a unit-mass vector are bounded by 1 / sqrt(m_min): use the largest |phi|
            bound = turn * max(unit, float(np.max(np.abs(old["phi"][:, j]))))
            assert err <= bound, (key, j, err, bound)
        assert abs(new["omega"][j] - old["omega"][j]) <= 100 * eps * lam_max / (2 * old["omega"][j]), j


def test_tuned_constants_are_the_roots():
    """The committed factors are the root-find results (the design step is reproducible).

    The LV root is only defined to ~1e-9: the lowest eigenvalues of its stiff full model
    carry round-off of ~eps * lambda_max.
    """
    s, p = galileo.tune_spacecraft()
    assert s == pytest.approx(galileo.SC_STIFFNESS_SCALE, rel=1e-10)
    assert p == pytest.approx(galileo.SC_AXIAL_FACTOR, rel=1e-10)
    # (a bracket of +-20 % around the design value keeps the LV root find short)
    k0 = galileo.LV_JOINT_FACTOR
    s, k = galileo.tune_launch_vehicle((0.8 * k0, 1.2 * k0))
    assert s == pytest.approx(galileo.LV_STIFFNESS_SCALE, rel=1e-8)
    assert k == pytest.approx(galileo.LV_JOINT_FACTOR, rel=1e-8)


def test_cli_writes_the_files(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_galileo", CONFIG.parent / "tools" / "make_galileo.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--out", str(tmp_path)]) == 0
    for p in CONFIG.glob("galileo*"):
        assert (tmp_path / p.name).is_file()
    with pytest.raises(SystemExit):
        mod.main([])


# ------------------------------------------------------------------ spacecraft
def _sc_partitions(sc_files):
    meta, z = sc_files
    dofs = meta["dofs"]
    i = np.array([dofs.index(lab) for lab in meta["interface"]])
    o = np.setdiff1d(np.arange(len(dofs)), i)
    return meta, z, i, o


def test_sc_fixed_interface_frequencies_match_paper(sc_files):
    meta, z, i, o = _sc_partitions(sc_files)
    M, K = z["mass"], z["stiffness"]
    assert M.shape == K.shape == (21, 21)
    assert o.size == 12 and i.size == 9
    w2 = sla.eigh(K[np.ix_(o, o)], M[np.ix_(o, o)], eigvals_only=True)
    f = np.sqrt(w2) / (2 * math.pi)
    assert f.size == 12
    assert _sig4(f[0]) == 23.78
    assert _sig4(f[-1]) == 267.3
    assert f[0] == pytest.approx(23.78, rel=1e-9) and f[-1] == pytest.approx(267.3, rel=1e-9)
    # distinct modes (no degenerate pairs: mode shapes are well defined)
    assert np.min(np.diff(f) / f[1:]) > 1e-3


def test_sc_physical_matrices_are_sound(sc_files):
    meta, z, i, o = _sc_partitions(sc_files)
    M, K = z["mass"], z["stiffness"]
    np.testing.assert_array_equal(M, M.T)
    np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.all(np.linalg.eigvalsh(M) >= 0)
    # free-free: exactly 6 rigid-body modes, spanned by the rigid-body transformation
    phi_r = _rigid(meta["dofs"], meta["nodes"])
    assert np.abs(K @ phi_r).max() <= 1e-9 * np.abs(K).max()
    lam = np.linalg.eigvalsh(K)
    assert np.sum(np.abs(lam) < 1e-9 * lam[-1]) == 6


def test_sc_total_mass_and_roll_inertias(sc_files):
    meta, z, _, _ = _sc_partitions(sc_files)
    M = z["mass"]
    phi_r = _rigid(meta["dofs"], meta["nodes"])
    m_rr = phi_r.T @ M @ phi_r
    np.testing.assert_allclose(np.diag(m_rr)[:3], 0.144e6, rtol=1e-14)
    # interior nodes carry M_x = M_y = M_z and a roll inertia I_x (DOF 4) only
    for n in (1, 2, 3):
        d = [meta["dofs"].index(f"n{n}_d{k}") for k in (1, 2, 3, 4)]
        mx, my, mz, ix = (M[k, k] for k in d)
        assert mx == my == mz > 0
        r_g = math.sqrt(ix / mx)
        assert 1.0 < r_g < 2.5  # plausible roll radius of gyration, m
    assert M[np.ix_(range(21), range(21))].trace() > 0


def test_sc_k_ii_rank_is_three(sc_files):
    """Guyan interface stiffness: 9 interface DOFs - 6 rigid-body modes = rank 3 (indeterminate)."""
    meta, z, i, o = _sc_partitions(sc_files)
    K = z["stiffness"]
    k_ii = K[np.ix_(i, i)] - K[np.ix_(i, o)] @ np.linalg.solve(K[np.ix_(o, o)], K[np.ix_(o, i)])
    sv = np.linalg.svd(k_ii, compute_uv=False)
    assert int(np.sum(sv > 1e-9 * sv[0])) == 3
    phi_ir = _rigid(meta["interface"], meta["nodes"])
    assert np.abs(k_ii @ phi_ir).max() <= 1e-9 * sv[0]


def test_sc_member_coefficients(sc_files):
    meta, z, _, _ = _sc_partitions(sc_files)
    C = z["member_coefficients"]
    assert C.shape == (len(meta["members"]), 21)
    # rigid-body motion loads no member; each member is loaded by some deformation
    phi_r = _rigid(meta["dofs"], meta["nodes"])
    assert np.abs(C @ phi_r).max() <= 1e-9 * np.abs(C).max()
    assert np.all(np.abs(C).max(axis=1) > 0)
    # a static 1 g push-down of the interior against the held interface: the three legs
    # carry the weight (sum of their vertical components = interior weight), compression
    M, K = z["mass"], z["stiffness"]
    dofs = meta["dofs"]
    i = np.array([dofs.index(lab) for lab in meta["interface"]])
    o = np.setdiff1d(np.arange(21), i)
    f = np.zeros(21)
    x_dofs = [k for k in o if dofs[k].endswith("_d1")]
    f[x_dofs] = -np.diag(M)[x_dofs] * G0
    u = np.zeros(21)
    u[o] = np.linalg.solve(K[np.ix_(o, o)], f[o])
    loads = dict(zip([m["label"] for m in meta["members"]], C @ u))
    interior_weight = np.diag(M)[x_dofs].sum() * G0
    # the interface reactions carry the weight; the inclined legs (beams, pinned at the
    # fittings) carry it mostly axially, in compression
    reaction = K[np.ix_(i, o)] @ u[o]
    x_if = [k for k, lab in enumerate(meta["interface"]) if lab.endswith("_d1")]
    assert -reaction[x_if].sum() == pytest.approx(-interior_weight, rel=1e-9)
    for n in (6, 7, 8):
        assert -0.5 * interior_weight < loads[f"leg{n}_axial"] < -0.2 * interior_weight
    # upper bus carries node 1, lower bus nodes 1 + 2 (compression)
    m1 = M[dofs.index("n1_d1"), dofs.index("n1_d1")]
    m2 = M[dofs.index("n2_d1"), dofs.index("n2_d1")]
    assert loads["bus12_axial"] == pytest.approx(-m1 * G0, rel=1e-9)
    assert loads["bus23_axial"] == pytest.approx(-(m1 + m2) * G0, rel=1e-9)


def test_sc_effective_mass_fractions(sc_files):
    """Kept modes carry all the interior mass in each translation (interface fittings excluded)."""
    meta, z, i, o = _sc_partitions(sc_files)
    M, K = z["mass"], z["stiffness"]
    _, vec = sla.eigh(K[np.ix_(o, o)], M[np.ix_(o, o)])
    psi = _rigid(meta["dofs"], meta["nodes"])
    part = vec.T @ M[o] @ psi
    frac = (part**2).sum(axis=0) / np.diag(psi.T @ M @ psi)
    interior = np.diag(M)[[k for k in o if meta["dofs"][k].endswith("_d1")]].sum()
    np.testing.assert_allclose(frac[:3], interior / 0.144e6, rtol=1e-10)
    assert np.all(frac[:3] >= 0.9)


# ------------------------------------------------------------------ launch vehicle
def test_lv_free_free_modes_match_paper(lv_files):
    meta, z = lv_files
    M, K = z["mass"], z["stiffness"]
    w2 = sla.eigh(K, M, eigvals_only=True)
    f = np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * math.pi)
    rigid = np.abs(f) < 1e-6 * f[-1]
    assert rigid.sum() == 6 and np.all(rigid[:6])
    elastic = f[6:63]
    assert _sig4(elastic[0]) == 1.2 and _sig4(elastic[-1]) == 193.0
    assert elastic[0] == pytest.approx(1.2, rel=1e-9) and elastic[-1] == pytest.approx(193.0, rel=1e-9)
    # the committed modal model keeps exactly these 6 + 57 modes
    omega = z["omega"]
    assert omega.shape == (63,) and np.all(omega[:6] == 0)
    # (low eigenvalues of the full model are accurate to ~eps * lambda_max only)
    np.testing.assert_allclose(omega[6:] / (2 * math.pi), elastic, rtol=1e-7)
    assert meta["n_rigid"] == 6 and meta["n_elastic"] == 57


def test_lv_mode_shapes_and_modal_mass(lv_files):
    meta, z = lv_files
    M, K, phi, mm, omega = z["mass"], z["stiffness"], z["phi"], z["modal_mass"], z["omega"]
    assert phi.shape == (len(meta["dofs"]), 63)
    scale = np.abs(K).max()
    # eigen-residual of the elastic modes, exact rigid-body modes about the reference point
    res = K @ phi - M @ phi * omega**2
    assert np.abs(res).max() <= 1e-8 * scale * np.abs(phi).max()
    phi_r = _rigid(meta["dofs"], meta["nodes"], meta["rigid_modes"]["reference_point"])
    np.testing.assert_allclose(phi[:, :6], phi_r, rtol=0, atol=1e-14)
    # modal mass: blockdiag(M_RR, I) with the full 6x6 M_RR of Eq. 9
    np.testing.assert_allclose(phi.T @ M @ phi, mm, rtol=0, atol=1e-9 * np.abs(mm).max())
    np.testing.assert_allclose(mm[6:, 6:], np.eye(57), atol=1e-12)
    assert np.all(mm[:6, 6:] == 0)
    m_rr = mm[:6, :6]
    np.testing.assert_allclose(np.diag(m_rr)[:3], 1.615e6, rtol=1e-13)
    assert abs(m_rr[1, 5]) > 1e6  # translation-rotation coupling: CG far below the reference point
    # partitions are rows of the full shapes
    dofs = meta["dofs"]
    np.testing.assert_array_equal(z["phi_interface"], phi[[dofs.index(lab) for lab in meta["interface"]]])
    np.testing.assert_array_equal(z["phi_force"], phi[[dofs.index(lab) for lab in meta["forcing"]]])


def test_lv_sign_rule(lv_files):
    meta, z = lv_files
    phi = z["phi"][:, 6:]
    trans = np.flatnonzero([int(lab.split("_d")[1]) <= 3 for lab in meta["dofs"]])
    sub = np.abs(phi[trans])
    for j in range(phi.shape[1]):
        first = trans[np.flatnonzero(sub[:, j] >= (1 - 1e-9) * sub[:, j].max())[0]]
        assert phi[first, j] > 0, j
    np.testing.assert_array_equal(galileo.normalise_signs(phi, rows=trans), phi)


def test_interface_dofs_shared_and_forcing_at_base(sc_files, lv_files):
    sc_meta, _ = sc_files
    lv_meta, _ = lv_files
    expected = [f"n{n}_d{k}" for n in (6, 7, 8) for k in (1, 2, 3)]
    assert sc_meta["interface"] == lv_meta["interface"] == expected
    for n in (6, 7, 8):
        np.testing.assert_array_equal(sc_meta["nodes"][n], lv_meta["nodes"][n])
    assert lv_meta["forcing"] == ["n200_d1", "n200_d2", "n200_d3"]
    xs = [c[0] for c in lv_meta["nodes"].values()]
    assert lv_meta["nodes"][200][0] == min(xs)  # J at the base
    assert max(xs) == 0.0  # the interface at the top
    # the SC sits above the separation plane
    assert min(c[0] for n, c in sc_meta["nodes"].items() if n in (1, 2, 3)) > 0


# ------------------------------------------------------------------ forcing
def test_event_sampling_and_determinism(event_files, lv_files):
    meta, z = event_files
    t, F = z["times"], z["force"]
    assert F.shape == (t.size, 3) and meta["channels"] == lv_files[0]["forcing"]
    dt = np.diff(t)
    np.testing.assert_allclose(dt, 1.0 / meta["sample_rate_hz"], rtol=1e-9)
    assert t[0] == 0.0 and 4.0 <= t[-1] <= 6.0
    # >= 10 points per cycle of the highest SC and LV modes
    assert meta["sample_rate_hz"] >= 10 * 267.3
    t2, F2 = galileo.liftoff_forcing()
    # Regenerated forcing = committed forcing to round-off, not bit for bit: numpy's sin/cos/exp are
    # vectorised per CPU (AVX2, AVX-512, SSE) and may differ by an ulp or two; each sample is a sum of
    # <= 8 such terms of magnitude <= ~1.05 (times the channel scale), and the largest argument,
    # 2 pi 131 Hz x 4 s ~ 3.3e3 rad, is the same value on every machine (one correctly rounded product).
    # Measured between CPUs: 2.3e-16 of the channel maximum; bound: 64 eps.
    np.testing.assert_allclose(t2, t, rtol=0, atol=4 * np.finfo(float).eps * t[-1])
    for k in range(F.shape[1]):
        np.testing.assert_allclose(F2[:, k], F[:, k], rtol=0, atol=64 * np.finfo(float).eps * np.abs(F[:, k]).max())
    # shapes: thrust ramps to ~30 MN with an overshoot, laterals are transients
    assert F[0].tolist() == [0.0, 0.0, 0.0]
    assert 29e6 < F[t > 3.0, 0].mean() < 31e6
    assert F[:, 0].max() > F[t > 3.0, 0].mean()
    for k in (1, 2):
        assert 0.5e6 < np.abs(F[:, k]).max() < 3e6
        assert np.abs(F[t > 3.5, k]).max() < 0.05 * np.abs(F[:, k]).max()


def test_rigid_body_quasi_static_acceleration(sc_files, lv_files, event_files):
    """Coupled rigid-body acceleration under the thrust: ~1.7-1.8 g (no core library used)."""
    sc_meta, sc = sc_files
    lv_meta, lv = lv_files
    _, ev = event_files
    ref = lv_meta["rigid_modes"]["reference_point"]
    phi_sc = _rigid(sc_meta["dofs"], sc_meta["nodes"], ref)
    m_total = lv["modal_mass"][:6, :6] + phi_sc.T @ sc["mass"] @ phi_sc
    np.testing.assert_allclose(np.diag(m_total)[:3], 1.615e6 + 0.144e6, rtol=1e-13)
    a_rigid = np.linalg.solve(m_total, (ev["force"] @ lv["phi_force"][:, :6]).T).T  # (n, 6)
    late = ev["times"] > 3.0
    a_x = a_rigid[late, 0].mean() / G0
    assert 1.7 <= a_x <= 1.8


def test_coupled_response_is_liftoff_like():
    """Consumer check through the core library: 75 coupled modes, Table-1-like peak levels."""
    from gmss_ros.dynamics import coupling
    from gmss_ros.io.models import load_model_set

    ms = load_model_set(CONFIG / "galileo.yaml")
    sys_ = coupling.couple(ms.launch_vehicle, ms.spacecraft)
    f = sys_.frequencies_hz()
    assert f.size == 75 and np.sum(f < 1e-3) == 6
    times, force, _ = ms.event
    res = sys_.transient(ms.launch_vehicle.modal_force_from(force), times[1] - times[0])
    labels = ms.spacecraft.labels
    acc = np.abs(res.sc_acceleration(0)) / G0
    peak = {lab: acc[:, k].max() for k, lab in enumerate(labels)}
    for n in (1, 2, 3):
        assert 1.75 < peak[f"n{n}_d1"] < 2.0
    lateral = [peak[f"n{n}_d{k}"] for n in (1, 2, 3) for k in (2, 3)]
    assert 0.2 <= max(lateral) <= 0.45
    assert min(lateral) > 0.05
    assert 5000.0 >= 10 * f.max()


# ------------------------------------------------------------------ shipped bag
BAG = CONFIG.parent / "bags" / "galileo_liftoff"


def test_shipped_bag_holds_the_event_and_its_modal_forces(lv_files, event_files):
    bag_mod = pytest.importorskip("gmss_ros.io.bag")
    if not BAG.is_dir():
        pytest.fail(f"{BAG} missing: run python tools/make_galileo.py --bag bags/galileo_liftoff")
    lv_meta, lv = lv_files
    ev_meta, ev = event_files
    b = bag_mod.read_force_bag(BAG)
    np.testing.assert_allclose(b.times, ev["times"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(b.physical_force, ev["force"])
    assert list(b.physical_channels) == ev_meta["channels"] == lv_meta["forcing"]
    assert list(b.channels) == lv_meta["modes"]
    expected = ev["force"] @ lv["phi_force"]  # F_l = Phi_lJ F_J (Eq. 15)
    scale = np.abs(expected).max(axis=0)
    assert np.all(np.abs(b.modal_force - expected) <= 1e-12 * scale)
    assert b.sample_rate == pytest.approx(ev_meta["sample_rate_hz"])
    assert b.metadata["model_set"] == "config/galileo.yaml"


def test_params_file_is_a_ros2_parameters_file():
    """rclpy's own parser reads config/galileo.yaml (what --params-file feeds the nodes)."""
    rclpy_parameter = pytest.importorskip("rclpy.parameter")
    params = rclpy_parameter.parameter_dict_from_yaml_file(str(CONFIG / "galileo.yaml"), use_wildcard=True)
    values = {k: v.value.string_value for k, v in params.items()}
    assert values == {"spacecraft": "galileo_sc.yaml", "launch_vehicle": "galileo_lv.yaml",
                      "event": "galileo_event.yaml"}
    for name in values.values():
        assert (CONFIG / name).is_file()
