"""``gmss check-model`` mass properties on models that are not 3-D.

Truth: directly assembled physical models (a 1-D spring-mass chain, a planar truss, the Galileo spacecraft's
lumped masses from its example constants): their total mass, centre of gravity and inertia summed from the
nodal masses, never Eq. 7 again.  A 290 kg 1-D chain was reported as "total mass from m_ii (Eq. 7): 96.6667 kg"
(the mean of x 290, y 0, z 0), result OK.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from gmss_ros.dynamics import Spacecraft

pytestmark = pytest.mark.numerics

_SCRIPT = Path(sys.executable).with_name("gmss")
GMSS = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "gmss_ros.cli"]
CHAIN_MASS = (0.0, 100.0, 90.0, 100.0)  # kg: a massless interface node, then three masses (290 kg)


def _chain(k: float = 1.0e6, ground: float = 0.0):
    """(M, K) of a free 1-D chain of 4 nodes along x joined by springs ``k``; ``ground``: a spring from the tip
    to the ground (a stiffness that restrains the rigid motion)."""
    M = np.diag(CHAIN_MASS)
    K = np.zeros((4, 4))
    for a in range(3):
        K[a:a + 2, a:a + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    K[3, 3] += ground
    return M, K


def _chain_sc(components=(0,), ground=0.0) -> Spacecraft:
    M, K = _chain(ground=ground)
    return Spacecraft.from_physical(M, K, [0], interface_coords=[[0.0, 0.0, 0.0]],
                                    interface_components=list(components),
                                    labels=["n1_d1", "n2_d1", "n3_d1", "n4_d1"], name="chain")


#: Planar truss (x-y plane): node -> (x, y); masses; bars. Nodes 1, 2 are the interface (x and y each: Ī = 4, an
#: indeterminate interface in 2-D, 3 rigid-body motions).
PLANE_NODES = {1: (0.0, 0.0), 2: (2.0, 0.0), 3: (0.0, 1.5), 4: (2.0, 1.5), 5: (1.0, 3.0)}
PLANE_MASS = {1: 0.0, 2: 0.0, 3: 40.0, 4: 55.0, 5: 25.0}
PLANE_BARS = [(1, 3), (2, 4), (1, 4), (2, 3), (3, 4), (3, 5), (4, 5), (1, 2)]


def _plane(mass_x_only: float = 0.0):
    """(M, K, labels) of the planar truss, DOFs n<node>_d1 (x), n<node>_d2 (y); ``mass_x_only``: an extra mass on
    node 5's x DOF only (a mass missing in y: the model's rigid mass then differs between x and y)."""
    nodes = sorted(PLANE_NODES)
    idx = {(n, c): 2 * i + c for i, n in enumerate(nodes) for c in (0, 1)}
    K = np.zeros((2 * len(nodes),) * 2)
    EA = 2.0e8
    for a, b in PLANE_BARS:
        d = np.subtract(PLANE_NODES[b], PLANE_NODES[a])
        L = float(np.hypot(*d))
        c = np.outer(d / L, d / L) * EA / L
        ia, ib = [idx[(a, 0)], idx[(a, 1)]], [idx[(b, 0)], idx[(b, 1)]]
        K[np.ix_(ia, ia)] += c
        K[np.ix_(ib, ib)] += c
        K[np.ix_(ia, ib)] -= c
        K[np.ix_(ib, ia)] -= c
    m = np.zeros(2 * len(nodes))
    for n in nodes:
        m[idx[(n, 0)]] = m[idx[(n, 1)]] = PLANE_MASS[n]
    m[idx[(5, 0)]] += mass_x_only
    labels = [f"n{n}_d{c + 1}" for n in nodes for c in (0, 1)]
    return np.diag(m), K, labels


def _plane_sc(mass_x_only: float = 0.0) -> Spacecraft:
    M, K, labels = _plane(mass_x_only)
    iface = [0, 1, 2, 3]  # n1_d1, n1_d2, n2_d1, n2_d2
    coords = [[*PLANE_NODES[1], 0.0]] * 2 + [[*PLANE_NODES[2], 0.0]] * 2
    return Spacecraft.from_physical(M, K, iface, interface_coords=coords, interface_components=[0, 1, 0, 1],
                                    labels=labels, name="plane")


def test_a_1d_chain_has_its_total_mass_in_x_only():
    rep = _chain_sc().check()
    assert rep.ok, str(rep)
    total = sum(CHAIN_MASS)  # 290 kg, summed from the nodes
    assert rep.total_mass == pytest.approx(total, rel=1e-12)  # was the mean of (290, 0, 0): 96.67 kg
    assert rep.mass_xyz[0] == pytest.approx(total, rel=1e-12) and np.isnan(rep.mass_xyz[1:]).all()
    assert rep.directions == ("x",) and rep.n_rigid_free_free == 1 and rep.k_ii_rank == 0
    np.testing.assert_allclose(rep.physical_mass_xyz[0], total, rtol=1e-12)
    assert np.isnan(rep.cg).all() and np.isnan(rep.inertia_cg).all()  # no y, z or rotation: not determined
    assert not rep.warnings, rep.warnings  # (was: "< 90 % effective mass in y, z")
    text = str(rep)
    assert "total mass from m_ii (Eq. 7): 290 kg  (x 290; no y, z motion)" in text
    assert "free-free rigid-body modes: 1 (expect 1)" in text and "result: OK" in text
    # the effective masses of the three fixed-interface modes sum to the chain's mass in x (all modes kept)
    assert np.nansum(rep.effective_mass_fraction[:, 0]) == pytest.approx(1.0, rel=1e-10)
    d = rep.to_dict()
    json.dumps(d, allow_nan=False)  # no NaN in the JSON: null where not determined
    assert d["mass_xyz_kg"][1] is None and d["rigid_directions"] == ["x"]


def test_a_planar_truss_has_mass_cg_and_izz_of_its_nodes():
    rep = _plane_sc().check()
    assert rep.ok, str(rep)
    m = np.array([PLANE_MASS[n] for n in sorted(PLANE_NODES)])
    xy = np.array([PLANE_NODES[n] for n in sorted(PLANE_NODES)])
    total = m.sum()
    cg = (m[:, None] * xy).sum(0) / total
    izz = float((m * ((xy - cg) ** 2).sum(1)).sum())
    assert rep.directions == ("x", "y", "rz") and rep.n_rigid_free_free == 3 and rep.k_ii_rank == 4 - 3
    assert rep.total_mass == pytest.approx(total, rel=1e-12)
    np.testing.assert_allclose(rep.mass_xyz[:2], total, rtol=1e-12)
    assert np.isnan(rep.mass_xyz[2])
    np.testing.assert_allclose(rep.cg[:2], cg, rtol=0, atol=1e-12 * 3.0)
    assert np.isnan(rep.cg[2])  # the plane's z is not determined by x, y and rz motions
    assert rep.inertia_cg[2, 2] == pytest.approx(izz, rel=1e-10)
    assert np.isnan(rep.inertia_cg[0, 0]) and np.isnan(rep.inertia_cg[0, 1])
    text = str(rep)
    assert "(x 120, y 120; no z motion)" in text and "Izz " in text and "Ixx n/a" in text


def test_galileo_mass_cg_and_inertia_from_its_lumped_masses():
    from gmss_ros.io.models import load_spacecraft, resolve_model_path
    from tools.examples import galileo as g

    rep = load_spacecraft(resolve_model_path("galileo_sc.yaml")).check()
    assert rep.ok and rep.directions == ("x", "y", "z", "rx", "ry", "rz"), str(rep)
    sc = load_spacecraft(resolve_model_path("galileo_sc.yaml"))
    coords = {n: np.asarray(sc.interface_coords[3 * k]) for k, n in enumerate(g.INTERFACE_NODES)}
    coords.update({n: np.asarray(x) for n, x in g.SC_NODES.items()})
    m = {n: g.SC_MASS[n] for n in coords}
    total = sum(m.values())
    assert total == g.SC_TOTAL_MASS
    cg = sum(m[n] * coords[n] for n in m) / total
    I = np.zeros((3, 3))
    for n in m:
        r = coords[n] - cg
        I += m[n] * (r @ r * np.eye(3) - np.outer(r, r))
    for n, k in g.SC_ROLL_GYRATION.items():  # roll inertia of the bus nodes (about x)
        I[0, 0] += m[n] * k * k
    assert rep.total_mass == pytest.approx(total, rel=1e-9)
    np.testing.assert_allclose(rep.mass_xyz, total, rtol=1e-9)
    np.testing.assert_allclose(rep.physical_mass_xyz, total, rtol=1e-12)
    np.testing.assert_allclose(rep.cg, cg, rtol=0, atol=1e-9 * np.abs(cg).max())
    np.testing.assert_allclose(np.diag(rep.inertia_cg), np.diag(I), rtol=1e-9)


@pytest.mark.parametrize("make, needle", [
    (lambda: _plane_sc(mass_x_only=30.0), "rigid mass from m_ii (Eq. 7) differs between directions (x 150, y 120 kg)"),
    (lambda: _chain_sc(components=(1,)), "rigid mass from m_ii (Eq. 7) in y (290 kg) differs from the physical "
                                         "model's (n/a kg)"),
    (lambda: _chain_sc(ground=2.0e5), "rigid mass from m_ii (Eq. 7) in x"),
])
def test_eq7_rigid_mass_that_disagrees_with_the_model_fails(make, needle):
    """FAILED where Eq. 7 disagrees with the model: a mass on one direction only (the model's own masses differ:
    150 kg in x, 120 kg in y, summed from the nodes), an interface declared along y on an x chain, a chain
    grounded at its tip (the constraint mode is not a rigid motion: less than the 290 kg is moved)."""
    rep = make().check()
    assert not rep.ok and any(needle in e for e in rep.errors), rep.errors
    assert "result: FAILED" in str(rep)


def test_grounded_chain_eq7_mass_is_the_statically_moved_mass():
    """The grounded chain's Eq. 7 "mass" is the mass its constraint mode moves (the static deflection shape),
    below the 290 kg of the model: the check names both."""
    M, K = _chain(ground=2.0e5)
    shape = np.linalg.solve(K[1:, 1:], -K[1:, :1]).ravel()  # interior response to a unit interface motion
    moved = float(np.r_[1.0, shape] @ M @ np.r_[1.0, shape])
    assert moved < 290.0 - 1.0
    rep = _chain_sc(ground=2.0e5).check()
    assert rep.mass_xyz[0] == pytest.approx(moved, rel=1e-10) and rep.physical_mass_xyz[0] == pytest.approx(290.0)


def _write_chain_model(d: Path) -> Path:
    M, K = _chain()
    np.savez(d / "chain.npz", mass=M, stiffness=K)
    data = {"kind": "spacecraft", "format_version": 1, "name": "chain",
            "units": {"length": "m", "mass": "kg", "force": "N", "time": "s", "angle": "rad"},
            "representation": "physical", "matrices": "chain.npz", "damping": {"zeta_s": 0.01},
            "dofs": ["n1_d1", "n2_d1", "n3_d1", "n4_d1"], "interface": ["n1_d1"],
            "nodes": {1: [0.0, 0.0, 0.0], 2: [1.0, 0.0, 0.0], 3: [2.0, 0.0, 0.0], 4: [3.0, 0.0, 0.0]}}
    p = d / "chain.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_check_model_command_on_a_1d_chain(tmp_path):
    proc = subprocess.run([*GMSS, "check-model", str(_write_chain_model(tmp_path))], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "total mass from m_ii (Eq. 7): 290 kg  (x 290; no y, z motion)" in proc.stdout, proc.stdout
    assert "mass of the physical model (its mass matrix, each translation): x 290 kg" in proc.stdout
    assert proc.stdout.rstrip().endswith("result: OK") and proc.stderr == ""
    js = subprocess.run([*GMSS, "check-model", str(tmp_path / "chain.yaml"), "--json"], capture_output=True,
                        text=True, timeout=120)
    d = json.loads(js.stdout)
    assert js.returncode == 0 and d["total_mass_kg"] == pytest.approx(290.0, rel=1e-12)
    assert d["mass_xyz_kg"][1:] == [None, None] and d["cg_m"] == [None, None, None]
    assert math.isfinite(d["mass_xyz_kg"][0])
