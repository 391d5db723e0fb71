"""GMSS mode-pair functions (Eqs. 14-23) against independent truth.

Truth = tiny physical models built here: a free-free spring-mass launch vehicle and a
spring-mass spacecraft reduced by Craig-Bampton (scipy), Eq. 12 projected onto one
(s, ℓ) pair *in modal coordinates (Q_ℓ, q_s)*, and its direct numerical solution with
``scipy.linalg.expm`` / ``scipy.linalg.eig``; analytic limits (undamped sup, rigid
translation).  No test re-types a formula of the module.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

from gmss_ros.dynamics import gmss_pair as gp

#: run again by .ci/run with another CPU's arithmetic (see pytest.ini, marker `numerics`)
pytestmark = pytest.mark.numerics


# --------------------------------------------------------------------------- truth models
def spring_network(rng, n, extra=2, k_range=(1e5, 1e6), m_range=(1.0, 10.0)):
    """Free-free 1-D spring network (chain + random extra springs)."""
    K = np.zeros((n, n))
    pairs = [(i, i + 1) for i in range(n - 1)]
    for _ in range(extra):
        i, j = sorted(rng.choice(n, 2, replace=False))
        pairs.append((int(i), int(j)))
    for i, j in pairs:
        k = rng.uniform(*k_range)
        K[i, i] += k
        K[j, j] += k
        K[i, j] -= k
        K[j, i] -= k
    M = np.diag(rng.uniform(*m_range, n))
    return M, K


def craig_bampton(M, K, b, n_keep, c_alpha=1e-5):
    """Interface modes (unit motion of each b DOF) + fixed-interface modes of (M, K)."""
    n = M.shape[0]
    o = np.setdiff1d(np.arange(n), b)
    psi = np.zeros((n, len(b)))
    psi[b, np.arange(len(b))] = 1.0
    psi[o] = -np.linalg.solve(K[np.ix_(o, o)], K[np.ix_(o, b)])
    w2, ph = sla.eigh(K[np.ix_(o, o)], M[np.ix_(o, o)])
    Phi = np.zeros((n, o.size))
    Phi[o] = ph
    m_ii = psi.T @ M @ psi
    k_ii = psi.T @ K @ psi
    m_is = (Phi.T @ M @ psi).T[:, :n_keep]
    return dict(m_ii=m_ii, m_is=m_is, k_ii=k_ii, c_ii=c_alpha * k_ii, omega_s=np.sqrt(w2[:n_keep]),
                m_ii_res=m_ii - m_is @ m_is.T, K_bb=K[np.ix_(b, b)], cond_K_oo=np.linalg.cond(K[np.ix_(o, o)]))


def free_free_lv(M, K, b):
    """Rigid translation (M_RR = total mass) + unit-mass elastic modes, shapes at b."""
    w2, ph = sla.eigh(K, M)
    n = M.shape[0]
    Phi = np.column_stack([np.ones(n), ph[:, 1:]])
    omega = np.concatenate([[0.0], np.sqrt(np.maximum(w2[1:], 0.0))])
    modal_mass = np.diag(np.concatenate([[M.trace()], np.ones(n - 1)]))
    return dict(modal_mass=modal_mass, omega=omega, phi_il=Phi[b])


def model(seed=0, n_sc=7, n_lv=8, n_b=2, n_keep=4, zeta_s=0.01, zeta_l=0.015, c_alpha=1e-5):
    rng = np.random.default_rng(seed)
    Ms, Ks = spring_network(rng, n_sc, k_range=(2e5, 2e6), m_range=(0.5, 5.0))
    sc = craig_bampton(Ms, Ks, np.arange(n_b), n_keep, c_alpha)
    Ml, Kl = spring_network(rng, n_lv, k_range=(1e5, 1e6), m_range=(2.0, 20.0))
    b_lv = rng.choice(n_lv, n_b, replace=False)
    lv = free_free_lv(Ml, Kl, b_lv)
    sc["zeta_s"] = np.full(n_keep, zeta_s)
    lv["zeta"] = np.full(lv["omega"].size, zeta_l)
    return sc, lv


def params(sc, lv, **kw):
    return gp.pair_parameters(sc["m_ii_res"], sc["m_is"], sc["k_ii"], sc["c_ii"], sc["omega_s"], sc["zeta_s"],
                              lv["modal_mass"], lv["omega"], lv["zeta"], lv["phi_il"], **kw)


def truth_pair(sc, lv, s, l, omega_s=None):
    """Eq. 12 projected on (Q_ℓ, q_s): returns M, C, K (2x2), M_sl and a = Φ_ℓi m_is[:, s]."""
    phi = lv["phi_il"][:, l]
    ms = sc["m_is"][:, s]
    Mll = lv["modal_mass"][l, l]
    w = lv["omega"][l]
    ws = sc["omega_s"][s] if omega_s is None else omega_s
    M = np.array([[Mll + phi @ (sc["m_ii_res"] + np.outer(ms, ms)) @ phi, phi @ ms], [phi @ ms, 1.0]])
    C = np.diag([2 * lv["zeta"][l] * w * Mll + phi @ sc["c_ii"] @ phi, 2 * sc["zeta_s"][s] * ws])
    K = np.diag([w**2 * Mll + phi @ sc["k_ii"] @ phi, ws**2])
    M_sl = Mll + phi @ sc["m_ii_res"] @ phi
    return M, C, K, M_sl, phi @ ms


def state(M, C, K):
    Mi = np.linalg.inv(M)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ C]])


def truth_response_X(sc, lv, s, l, t, *, v0=None, F0=None, omega_s=None):
    """Direct solution in (Q, q) on a uniform grid from 0 (``y_{k+1} = e^{AΔt} y_k``), converted to X;
    returns y_X (nt, 6): X, Ẋ, Ẍ."""
    M, C, K, M_sl, a = truth_pair(sc, lv, s, l, omega_s)
    A = state(M, C, K)
    if v0 is not None:
        y0 = np.array([0, 0, v0 / M_sl, 0.0])
    else:
        y0 = np.concatenate([[0, 0], np.linalg.solve(M, [F0, 0.0])])
    assert t[0] == 0 and np.allclose(np.diff(t), t[1] - t[0], rtol=1e-12)  # uniform grid: exact stepping
    E = sla.expm(A * (t[1] - t[0]))
    Y = np.empty((t.size, 4))
    Y[0] = y0
    for k in range(1, t.size):
        Y[k] = E @ Y[k - 1]
    Ydd = Y @ A.T
    scale = np.array([M_sl, M_sl / a])
    return np.column_stack([Y[:, :2] * scale, Y[:, 2:] * scale, Ydd[:, 2:] * scale])


def truth_peaks(sc, lv, s, l, *, v0=None, F0=None, ppc=100, decay=9.0):
    """max_t |X_ℓ|, |X_s|, |Ẍ_ℓ|, |Ẍ_s| by a dense grid over the decay window + bounded refinement;
    also the ratio (last sample / peak) showing that the window covered the decay."""
    M, C, K, M_sl, a = truth_pair(sc, lv, s, l)
    A = state(M, C, K)
    lam = np.linalg.eigvals(A)
    sig = np.min(-lam.real[np.abs(lam) > 1e-6 * np.abs(lam).max()])
    wmax = np.max(np.abs(lam))
    T = decay / sig
    dt = 2 * np.pi / (wmax * ppc)
    n = int(T / dt) + 2
    y0 = np.array([0, 0, v0 / M_sl, 0.0]) if v0 is not None else np.concatenate([[0, 0], np.linalg.solve(M, [F0, 0])])
    E = sla.expm(A * dt)
    Y = np.empty((n, 4))
    Y[0] = y0
    for k in range(1, n):
        Y[k] = E @ Y[k - 1]
    scale = np.array([M_sl, M_sl / a])
    full = np.column_stack([Y[:, :2] * scale, (Y @ A.T)[:, 2:] * scale])  # X_l, X_s, Xdd_l, Xdd_s
    peaks, tails = [], []
    for column in range(4):
        f = np.abs(full[:, column])
        k = int(np.argmax(f))

        def neg(tt):
            y = sla.expm(A * tt) @ y0
            yy = np.concatenate([y[:2] * scale, (A @ y)[2:] * scale])
            return -abs(yy[column])

        res = minimize_scalar(neg, bounds=(max(0.0, (k - 1) * dt), (k + 1) * dt), method="bounded",
                              options={"xatol": 1e-13 * max(1.0, k * dt)})
        peaks.append(max(-res.fun, f[k]))
        tails.append(f[-1] / max(f[k], 1e-300))
    return np.array(peaks), np.array(tails)


def sub(p, idx):
    return gp.PairParameters(*(np.asarray(x)[idx] for x in p))


# --------------------------------------------------------------------------- Eq. 14 / 15
@pytest.mark.parametrize("n_b", [1, 2, 3])
def test_pair_matrices_equal_projected_eq12_in_X_coordinates(n_b):
    """Corrected Eq. 14 (μ in the X_s row) = Eq. 12 pair under X_ℓ = M_sℓQ_ℓ, X_s = (M_sℓ/a)q_s."""
    sc, lv = model(seed=n_b, n_b=n_b)
    p = params(sc, lv)
    Mx, Cx, Kx = gp.pair_matrices(p)
    S, L = p.shape
    for s in range(S):
        for l in range(L):
            M, C, K, M_sl, a = truth_pair(sc, lv, s, l)
            D = np.diag([1 / M_sl, a / M_sl])
            for got, ref in ((Mx, M), (Cx, C), (Kx, K)):
                want = M_sl * D.T @ ref @ D
                np.testing.assert_allclose(got[s, l], want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    if n_b == 1:
        # Determinate interface: k_ii = K_bb - K_bo K_oo^-1 K_ob is 0 in theory, round-off in practice
        # (a difference of terms of size |K_bb|, amplified by cond(K_oo)).  k_ll = Φ_ℓi k_ii Φ_iℓ / M_sℓ is
        # therefore checked against the same product built from the terms |K_bb|, not against 0 bit for bit.
        K_terms = float(np.abs(sc["K_bb"]).max())
        phi = np.abs(lv["phi_il"])
        scale = (phi * phi).sum(axis=0) * K_terms / p.M_sl
        eps = np.finfo(float).eps
        assert np.all(np.abs(p.k_ll) <= 10 * eps * sc["cond_K_oo"] * scale)
        assert np.all(np.abs(p.k_ll) < 1e-9 * lv["omega"][1] ** 2)  # negligible beside ω_ℓ²


def test_coupled_frequencies_and_beta_match_eigenvalues():
    """Eq. 17: Ω_ℓ, Ω_s = undamped eigenfrequencies / ω_s; β = exact mean decay rate."""
    sc, lv = model(seed=3, n_b=2)
    p = params(sc, lv, tuning=[0.0, 0.05, -0.05])
    R = gp.coupled_roots(p)
    T, S, L = p.shape
    for k, tun in enumerate((0.0, 0.05, -0.05)):
        for s in range(S):
            ws = sc["omega_s"][s] * (1 + tun)
            for l in range(L):
                M, C, K, _, _ = truth_pair(sc, lv, s, l, omega_s=ws)
                w2 = np.sort(sla.eigh(K, M, eigvals_only=True))
                # compared as ω²: a rigid pair's zero root comes out of eigh as ±eps |K|/|M|, whose square
                # root (~1e-6 here) is round-off amplified, not a frequency error
                got2 = np.array([R.omega_0l[k, s, l], R.omega_0s[k, s, l]]) ** 2
                np.testing.assert_allclose(got2, w2, rtol=1e-9, atol=1e-12 * w2[1])
                lam = np.linalg.eigvals(state(M, C, K))
                np.testing.assert_allclose(R.beta[k, s, l], -lam.real.sum() / (4 * ws), rtol=1e-9)


def test_theta_is_first_order_decay_split():
    """σ_ℓ, σ_s (hence θ) agree with the exact damped eigenvalues to O(ξ²) when ΔΩ >> ξ."""
    sc, lv = model(seed=4, n_b=2, zeta_s=0.01, zeta_l=0.01)
    p = params(sc, lv)
    R = gp.coupled_roots(p)
    S, L = p.shape
    checked = 0
    for s in range(S):
        for l in range(1, L):  # elastic LV modes
            M, C, K, _, _ = truth_pair(sc, lv, s, l)
            lam = np.linalg.eigvals(state(M, C, K))
            lam = lam[lam.imag > 0]
            lam = lam[np.argsort(lam.imag)]
            if R.Delta_Omega[s, l] < 20 * R.beta[s, l]:
                continue
            checked += 1
            xi = max(R.xi_0l[s, l], R.xi_0s[s, l])
            np.testing.assert_allclose([R.sigma_l[s, l], R.sigma_s[s, l]], -lam.real, rtol=5 * xi)
            ws = p.omega_s[s, l]
            assert abs(R.theta[s, l] - (-lam[0].real + lam[1].real) / (2 * ws)) <= 5 * xi * R.beta[s, l]
    assert checked > 10


def test_theta_printed_formula_disagrees_with_eigenvalues():
    """Documents the θ correction: the OCR'd numerator Ω_ℓ² (not Ω_ℓ⁴) misses the exact split."""
    f = lambda x: np.array([x], float)  # noqa: E731
    mu, r, ws, xl, xs = 0.2, 0.9, 10.0, 0.001, 0.03
    p = gp.PairParameters(m_sl=f(mu), M_sl=f(1.0), mu_sl=f(mu), omega_l=f(r * ws), xi_l=f(xl), c_ll=f(0.0),
                          k_ll=f(0.0), omega_s=f(ws), xi_s=f(xs), sqrt_m_sl=f(np.sqrt(mu)))
    R = gp.coupled_roots(p)
    M, C, K = (x[0] for x in gp.pair_matrices(p))
    lam = np.linalg.eigvals(state(M, C, K))
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(lam.imag)]
    theta_exact = (-lam[0].real + lam[1].real) / (2 * ws)
    Ol = R.Omega_l[0]
    printed = ((xl * r * ws) * (1 - Ol**2) ** 2 + xs * ws * mu * Ol**2) / (ws * ((1 - Ol**2) ** 2 + mu)) - R.beta[0]
    assert abs(R.theta[0] - theta_exact) < 0.01 * abs(theta_exact)
    assert abs(printed - theta_exact) > 0.2 * abs(theta_exact)


# --------------------------------------------------------------------------- Eq. 16
def test_eq16_is_the_velocity_initial_condition_undamped_exact():
    """Eq. 16 = X(0) = 0, Ẋ_ℓ(0) = v_0ℓ, Ẋ_s(0) = 0 (not the impulse) -- exact when undamped."""
    sc, lv = model(seed=5, n_b=2, zeta_s=0.0, zeta_l=0.0, c_alpha=0.0)
    p = params(sc, lv)
    v0 = 2.5
    for s, l in [(0, 1), (1, 2), (3, 4), (2, 6)]:
        ws = sc["omega_s"][s]
        t = np.linspace(0, 40 * 2 * np.pi / ws, 1201)
        y = truth_response_X(sc, lv, s, l, t, v0=v0)
        yi = truth_response_X(sc, lv, s, l, t, F0=v0)
        ps = sub(p, (s, l))
        for d in (0, 1, 2):
            Xl, Xs = gp.response_eq16(ps, v0, t, derivative=d)
            for got, col in ((Xl, 2 * d), (Xs, 2 * d + 1)):
                ref = y[:, col]
                assert np.max(np.abs(got - ref)) <= 1e-8 * np.max(np.abs(ref))
        Xl, Xs = gp.response_eq16(ps, v0, t)
        assert np.max(np.abs(Xs - yi[:, 1])) > 0.05 * np.max(np.abs(yi[:, 1]))  # impulse is different


@pytest.mark.parametrize("ic", ["velocity", "impulse"])
def test_response_exact_matches_direct_solution(ic):
    sc, lv = model(seed=6, n_b=3, c_alpha=3e-5)
    p = params(sc, lv)
    kw = {"v0": 1.7} if ic == "velocity" else {"F0": 1.7}
    kx = {"v_0l": 1.7} if ic == "velocity" else {"F_0l": 1.7}
    for s, l in [(0, 0), (0, 1), (1, 3), (3, 5), (2, 7)]:
        t = np.linspace(0, 30 * 2 * np.pi / sc["omega_s"][s], 601)
        y = truth_response_X(sc, lv, s, l, t, **kw)
        for d in (0, 1, 2):
            Xl, Xs = gp.response_exact(sub(p, (s, l)), t, derivative=d, **kx)
            for got, col in ((Xl, 2 * d), (Xs, 2 * d + 1)):
                ref = y[:, col]
                # rigid mode, velocity IC: X_s, Ẍ ~ 0 -- compare to the natural scale v0 ω_s^(d-1)
                scale = max(np.max(np.abs(ref)), 1.7 * sc["omega_s"][s] ** (d - 1))
                assert np.max(np.abs(got - ref)) <= 1e-6 * scale, (s, l, d, col)


def test_eq16_damped_error_is_order_xi():
    """With damping Eq. 16 (modal damping, cosines dropped) is off by O(ξ) of the peak."""
    for zeta in (0.005, 0.02):
        sc, lv = model(seed=7, n_b=2, zeta_s=zeta, zeta_l=zeta, c_alpha=0.0)
        p = params(sc, lv)
        errs = []
        for s, l in [(0, 1), (1, 2), (2, 4), (3, 6)]:
            t = np.linspace(0, 30 * 2 * np.pi / sc["omega_s"][s], 901)
            ref = truth_response_X(sc, lv, s, l, t, v0=1.0)[:, 1]
            _, Xs = gp.response_eq16(sub(p, (s, l)), 1.0, t)
            errs.append(np.max(np.abs(Xs - ref)) / np.max(np.abs(ref)))
        assert max(errs) <= 3 * zeta
        assert max(errs) > 1e-3 * zeta  # but not exact


def test_d1d2_approximates_eq16_near_tuning():
    """Eqs. 18-19: v_0ℓω_e(D_1 + D_2) reproduces Eq. 16 near tuning, to O(θτ)² + O(ξ)."""
    rng = np.random.default_rng(8)
    n = 40
    mu = 10 ** rng.uniform(-3, -1, n)
    r = rng.uniform(0.9, 1.1, n)
    xi_l, xi_s = rng.uniform(0.002, 0.01, n), rng.uniform(0.002, 0.01, n)
    ws = rng.uniform(10, 100, n)
    p = gp.PairParameters(m_sl=mu, M_sl=np.ones(n), mu_sl=mu, omega_l=r * ws, xi_l=xi_l, c_ll=np.zeros(n),
                          k_ll=np.zeros(n), omega_s=ws, xi_s=xi_s, sqrt_m_sl=np.sqrt(mu))
    errs = []
    for i in range(n):
        pi = sub(p, i)
        R = gp.coupled_roots(pi)
        t = np.linspace(0, 1.0 / (R.beta * ws[i]), 2001)
        _, X16 = gp.response_eq16(pi, 1.0, t)
        Xd, D1, D2 = gp.response_d1d2(pi, 1.0, t)
        tau_end = ws[i] * t[-1]
        thmax = abs(R.theta) * tau_end
        # neglected: e^{∓θτ} beyond first order, and the phase drift of a common ξ_0 in ρ
        tol = thmax**2 + tau_end * abs(R.xi_0l**2 - R.xi_0s**2) + 3 * max(xi_l[i], xi_s[i]) ** 2
        errs.append(np.max(np.abs(Xd - X16)) / np.max(np.abs(X16)) / tol)
        assert np.max(np.abs(Xd - X16)) <= tol * np.max(np.abs(X16)) + 1e-12


# --------------------------------------------------------------------------- Eqs. 20-23
def test_eq21_root_is_first_maximum_of_eq20():
    """τ̄ of Eq. 21 = first local maximum (over τ) of the Eq. 20 expressions, found by brute force."""
    rng = np.random.default_rng(9)
    n = 60
    mu = 10 ** rng.uniform(-4, -0.5, n)
    r = np.exp(rng.uniform(-1.5, 1.5, n))
    p = gp.PairParameters(m_sl=mu, M_sl=np.ones(n), mu_sl=mu, omega_l=r * 20, xi_l=rng.uniform(0, 0.05, n),
                          c_ll=rng.uniform(0, 2, n), k_ll=np.zeros(n), omega_s=np.full(n, 20.0),
                          xi_s=rng.uniform(0, 0.05, n), sqrt_m_sl=np.sqrt(mu))
    R = gp.coupled_roots(p)
    B = gp.gmss_bound(p, 1.0, roots=R)
    for i in range(n):
        rl, rs, th, be, ws = R.rho_l[i], R.rho_s[i], R.theta[i], R.beta[i], 20.0
        for rho, other, tau_bar, Dm, first in ((rl, rs, B.tau_1[i], B.D1_max[i], True),
                                               (rs, rl, B.tau_2[i], B.D2_max[i], False)):
            if first:
                D = lambda tt: (rs / rl - th * tt) / (2 * ws**2 * rs) * np.exp(-be * tt) * np.sin(rl * tt)  # noqa: E731
            else:
                D = lambda tt: (rl / rs - th * tt) / (2 * ws**2 * rl) * np.exp(-be * tt) * np.sin(rs * tt)  # noqa: E731
            tt = np.linspace(0, np.pi / rho, 20001)[1:]
            dv = D(tt)
            k = np.flatnonzero((dv[1:-1] >= dv[:-2]) & (dv[1:-1] >= dv[2:]))[0] + 1
            res = minimize_scalar(lambda x: -D(x), bounds=(tt[k - 1], tt[k + 1]), method="bounded",
                                  options={"xatol": 1e-12})
            np.testing.assert_allclose(tau_bar, res.x, rtol=1e-6)
            np.testing.assert_allclose(Dm, -res.fun, rtol=1e-9)


def test_eq23_is_eq22_with_theta_zero():
    """θ = 0: D_2max > D_1max and Eq. 22 = Eq. 23 up to the neglected sqrt(1 - ξ_0²)."""
    sc, lv = model(seed=10, n_b=2, zeta_s=0.02, zeta_l=0.03, c_alpha=2e-5)
    p = params(sc, lv, tuning=[0.0, 0.05, -0.05])
    R = gp.coupled_roots(p)
    b22 = gp.gmss_bound(p, 1.0, roots=R, theta=np.zeros(p.shape))
    b23 = gp.gmss_bound_eq23(p, 1.0, roots=R)
    el = p.omega_e > 0
    assert np.all(b22.D2_max[el] > b22.D1_max[el])
    xi0 = 0.5 * (R.xi_0l + R.xi_0s)
    rel = np.abs(b22.X_s - b23.X_s)[el] / b23.X_s[el]
    assert np.all(rel <= xi0[el] ** 2 + 1e-12)
    assert rel.max() > 0  # the two are different formulas
    np.testing.assert_allclose(b22.Q_sl[el] / b22.X_s[el], np.sqrt(p.mu_sl / p.M_sl)[el], rtol=1e-12)


def test_undamped_bounds_equal_analytic_supremum():
    """Undamped: sup|X_s| = |C|(1/ω_0ℓ + 1/ω_0s) from the numerical eigenfrequencies; Eqs. 22, 23
    and the Eq. 16 amplitude bound all equal it."""
    sc, lv = model(seed=11, n_b=2, zeta_s=0.0, zeta_l=0.0, c_alpha=0.0)
    p = params(sc, lv)
    b22, b23, rb = gp.gmss_bound(p, 1.0), gp.gmss_bound_eq23(p, 1.0), gp.response_bounds(p, 1.0)
    S, L = p.shape
    for s in range(S):
        for l in range(1, L):
            M, C, K, M_sl, a = truth_pair(sc, lv, s, l)
            w = np.sqrt(np.sort(sla.eigh(K, M, eigvals_only=True)))
            we2 = K[0, 0] / M_sl  # (ω_ℓ² + k_ℓℓ) of the pair
            sup = we2 / (w[1] ** 2 - w[0] ** 2) * (1 / w[0] + 1 / w[1])  # X_s of the v_0 IC (X units)
            for got in (b22.X_s[s, l], b23.X_s[s, l], rb.X_s[s, l]):
                np.testing.assert_allclose(got, sup, rtol=1e-9)
            np.testing.assert_allclose(rb.Xdd_s[s, l], we2 / (w[1] ** 2 - w[0] ** 2) * (w[0] + w[1]), rtol=1e-9)


def _near_tuned_pairs(seed, n, xi_max):
    rng = np.random.default_rng(seed)
    mu = 10 ** rng.uniform(-3, np.log10(0.05), n)
    r = rng.uniform(0.9, 1.1, n)
    ws = rng.uniform(10, 300, n)
    return gp.PairParameters(m_sl=mu, M_sl=np.ones(n), mu_sl=mu, omega_l=r * ws,
                             xi_l=rng.uniform(0.001, xi_max, n), c_ll=np.zeros(n), k_ll=np.zeros(n), omega_s=ws,
                             xi_s=rng.uniform(0.001, xi_max, n), sqrt_m_sl=np.sqrt(mu))


def test_eq22_eq23_against_exact_peak_within_stated_approximation():
    """Near tuning (|r - 1| <= 0.1, μ <= 0.05, θ < β) the paper's approximation holds.  Measured over
    seeds 12, 30, 31 (300 pairs each): Eq. 22 within [-0.5 %, +1.5 %] for ξ <= 0.005 and
    [-5.5 %, +1.3 %] for ξ <= 0.02 (Eq. 23 similar); asserted with margin: 2.5 % and 8 %.  Wide band
    (0.2 <= r <= 5, ξ <= 0.05; carrier and beat not separated): measured [0.95, 1.17], asserted
    [0.85, 1.25]."""
    for xi_max, tol in ((0.005, 0.025), (0.02, 0.08)):
        p = _near_tuned_pairs(12, 300, xi_max)
        R = gp.coupled_roots(p)
        assert np.all(np.abs(R.theta) < R.beta)  # the paper's θ < β
        pk = gp.exact_peak(p, v_0l=1.0)
        assert pk.converged.all()
        for b in (gp.gmss_bound(p, 1.0), gp.gmss_bound_eq23(p, 1.0)):
            e = b.Q_sl / pk.q_value - 1
            assert np.max(np.abs(e)) <= tol
        pa = gp.exact_peak(p, v_0l=1.0, quantity="Xdd_s")
        e = gp.gmss_bound(p, 1.0).Xdd_s / pa.value - 1
        assert np.max(np.abs(e)) <= 1.2 * tol
    rng = np.random.default_rng(13)
    n = 300
    mu = 10 ** rng.uniform(-4, np.log10(0.3), n)
    r = np.exp(rng.uniform(np.log(0.2), np.log(5), n))
    p = gp.PairParameters(m_sl=mu, M_sl=np.ones(n), mu_sl=mu, omega_l=r * 50, xi_l=rng.uniform(0.001, 0.05, n),
                          c_ll=np.zeros(n), k_ll=np.zeros(n), omega_s=np.full(n, 50.0),
                          xi_s=rng.uniform(0.001, 0.05, n), sqrt_m_sl=np.sqrt(mu))
    pk = gp.exact_peak(p, v_0l=1.0)
    for b in (gp.gmss_bound(p, 1.0), gp.gmss_bound_eq23(p, 1.0)):
        ratio = b.X_s / pk.value
        assert 0.85 <= ratio.min() and ratio.max() <= 1.25


def test_response_bounds_bound_exact_peaks():
    """The Eq. 16 amplitude bounds are >= the exact peaks (light damping) for all four quantities."""
    p = _near_tuned_pairs(14, 120, 0.01)
    rb = gp.response_bounds(p, 1.0)
    for q in ("X_l", "Xdd_l", "X_s", "Xdd_s"):
        pk = gp.exact_peak(p, v_0l=1.0, quantity=q)
        assert np.all(getattr(rb, q) >= pk.value * (1 - 1e-9)), q
    np.testing.assert_allclose(rb.Q_l, rb.X_l / p.M_sl)
    np.testing.assert_allclose(rb.Q_s, rb.X_s * np.sqrt(p.mu_sl / p.M_sl))


# --------------------------------------------------------------------------- exact peak
@pytest.mark.parametrize("ic", ["velocity", "impulse"])
def test_exact_peak_matches_dense_numerical_peak(ic):
    sc, lv = model(seed=15, n_b=2, zeta_s=0.02, zeta_l=0.02, c_alpha=2e-5)
    p = params(sc, lv)
    kw = {"v0": 1.0} if ic == "velocity" else {"F0": 1.0}
    kx = {"v_0l": 1.0} if ic == "velocity" else {"F_0l": 1.0}
    pairs = [(0, 1), (1, 2), (2, 5), (3, 3), (0, 7)]
    idx = tuple(np.array(x) for x in zip(*pairs))
    ps = sub(p, idx)
    truth = [truth_peaks(sc, lv, s, l, **kw) for s, l in pairs]
    for col, q in enumerate(("X_l", "X_s", "Xdd_l", "Xdd_s")):
        pk = gp.exact_peak(ps, quantity=q, **kx)
        assert pk.converged.all()
        for j, (s, l) in enumerate(pairs):
            ref, tail = truth[j][0][col], truth[j][1][col]
            assert tail < 1e-3
            np.testing.assert_allclose(pk.value[j], ref, rtol=1e-6, err_msg=f"{q} {(s, l)}")
            _, _, _, M_sl, a = truth_pair(sc, lv, s, l)  # back to modal units (Q_ℓ, q_s) of Eq. 12
            q_ref = ref / (M_sl if col % 2 == 0 else abs(M_sl / a))
            np.testing.assert_allclose(pk.q_value[j], q_ref, rtol=1e-6)


# --------------------------------------------------------------------------- special cases
def test_rigid_lv_mode():
    """ω = 0: k_ℓℓ = 0, Ω_ℓ = 0; velocity IC translates rigidly (X_s ≡ 0, zero bounds, X_ℓ peak inf),
    the impulse excites the SC at sqrt(1+μ)ω_s; everything finite."""
    sc, lv = model(seed=16, n_b=2, c_alpha=0.0)
    p = params(sc, lv)
    assert lv["omega"][0] == 0
    np.testing.assert_array_equal(p.k_ll[:, 0], 0.0)
    R = gp.coupled_roots(p)
    np.testing.assert_array_equal(R.Omega_l[:, 0], 0.0)
    np.testing.assert_allclose(R.Omega_s[:, 0], np.sqrt(1 + p.mu_sl[:, 0]), rtol=1e-12)
    for b in (gp.gmss_bound(p, 1.0), gp.gmss_bound_eq23(p, 1.0), gp.response_bounds(p, 1.0)):
        for x in b:
            if x is not None:
                assert np.all(np.isfinite(x))
    np.testing.assert_array_equal(gp.gmss_bound(p, 1.0).Q_sl[:, 0], 0.0)
    np.testing.assert_array_equal(gp.gmss_bound_eq23(p, 1.0).Q_sl[:, 0], 0.0)
    ps = sub(p, (np.arange(p.shape[0]), np.zeros(p.shape[0], int)))
    pk = gp.exact_peak(ps, v_0l=1.0)
    np.testing.assert_array_equal(pk.value, 0.0)
    assert np.all(np.isinf(gp.exact_peak(ps, v_0l=1.0, quantity="X_l").value))
    t = np.linspace(0, 1.0, 301)
    for s in range(p.shape[0]):
        y = truth_response_X(sc, lv, s, 0, t, v0=1.0)
        np.testing.assert_allclose(y[:, 0], t, rtol=1e-9, atol=1e-12)  # X_l = v0 t
        assert np.max(np.abs(y[:, 1])) < 1e-9 * t[-1]
        Xl16, Xs16 = gp.response_eq16(sub(p, (s, 0)), 1.0, t)
        np.testing.assert_allclose(Xl16, t, rtol=1e-12)
        np.testing.assert_array_equal(Xs16, 0.0)
    pki = gp.exact_peak(ps, F_0l=1.0)
    assert pki.converged.all()
    for s in range(p.shape[0]):
        ref, _ = truth_peaks(sc, lv, s, 0, F0=1.0)
        np.testing.assert_allclose(pki.value[s], ref[1], rtol=1e-6)


def test_uncoupled_pair_mu_zero_and_exact_tuning():
    """μ = 0 (Φ_ℓi m_is = 0) at exact tuning ω_e = ω_s: finite everything, zero q bounds."""
    sc, lv = model(seed=17, n_b=2)
    lv = dict(lv)
    sc = dict(sc, m_is=sc["m_is"].copy())
    sc["m_is"][0, 0] = 0.0
    phi = lv["phi_il"].copy()
    phi[:, 3] = [1.0, 0.0]  # Φ_ℓi m_is[:, 0] = 0 exactly
    lv["phi_il"] = phi
    p0 = params(sc, lv)
    sc["omega_s"] = sc["omega_s"].copy()
    sc["omega_s"][0] = p0.omega_e[0, 3]  # exact tuning of the uncoupled pair
    p = params(sc, lv)
    assert p.mu_sl[0, 3] == 0.0
    R = gp.coupled_roots(p)
    np.testing.assert_allclose(R.Omega_e[0, 3], 1.0, rtol=1e-9)
    outs = [R, gp.gmss_bound(p, 1.0), gp.gmss_bound_eq23(p, 1.0), gp.response_bounds(p, 1.0)]
    for o in outs:
        for x in o:
            if x is not None:
                assert np.all(np.isfinite(x))
    assert gp.gmss_bound(p, 1.0).Q_sl[0, 3] == 0.0
    assert gp.gmss_bound_eq23(p, 1.0).Q_sl[0, 3] == 0.0
    assert gp.response_bounds(p, 1.0).Q_s[0, 3] == 0.0
    pk = gp.exact_peak(sub(p, (0, 3)), v_0l=1.0)
    assert pk.q_value == 0.0 and np.isfinite(pk.value)
    t = np.linspace(0, 2, 50)
    for f in (lambda: gp.response_eq16(sub(p, (0, 3)), 1.0, t), lambda: gp.response_exact(sub(p, (0, 3)), t, v_0l=1.0)):
        assert all(np.all(np.isfinite(x)) for x in f())


def test_exact_tuning_with_coupling():
    """ω_e = ω_s: ΔΩ = sqrt(μ) and Ω_ℓΩ_s = 1 (analytic), matching the numerical eigenfrequencies."""
    sc, lv = model(seed=18, n_b=2)
    p0 = params(sc, lv)
    s, l = 1, 2
    ws = np.sqrt(p0.omega_e[s, l] ** 2)
    sc2 = dict(sc)
    sc2["omega_s"] = sc["omega_s"].copy()
    sc2["omega_s"][s] = ws
    p = params(sc2, lv)
    R = gp.coupled_roots(p)
    np.testing.assert_allclose(R.Delta_Omega[s, l], np.sqrt(p.mu_sl[s, l]), rtol=1e-12)
    M, C, K, _, _ = truth_pair(sc2, lv, s, l)
    w = np.sqrt(np.sort(sla.eigh(K, M, eigvals_only=True)))
    np.testing.assert_allclose(w / ws, [R.Omega_l[s, l], R.Omega_s[s, l]], rtol=1e-9)
    np.testing.assert_allclose(w[0] * w[1] / ws**2, 1.0, rtol=1e-9)


def test_tuning_broadcasting():
    sc, lv = model(seed=19, n_b=2)
    tun = np.array([0.0, 0.05, -0.05])
    p = params(sc, lv, tuning=tun)
    S, L = sc["m_is"].shape[1], lv["omega"].size
    assert p.shape == (3, S, L)
    for k, d in enumerate(tun):
        sc2 = dict(sc, omega_s=sc["omega_s"] * (1 + d))
        pk = params(sc2, lv)
        for a, b in zip(p, pk):  # same arithmetic, other array shapes: equal to round-off (matmul order)
            b = np.asarray(b)
            np.testing.assert_allclose(np.asarray(a)[k], b, rtol=1e-13, atol=1e-13 * np.abs(b).max())
    R = gp.coupled_roots(p)
    assert R.beta.shape == (3, S, L)
    b = gp.gmss_bound(p, np.linspace(1, 2, L))  # v_0ℓ per LV mode broadcasts
    assert b.Q_sl.shape == (3, S, L)
    p2 = params(sc, lv, tuning=np.zeros((2, 2)))
    assert p2.shape == (2, 2, S, L)
    sp = gp.gmss_spectra(p, np.linspace(1, 2, L), block_size=7)
    np.testing.assert_allclose(sp["eq22"].Q_sl, b.Q_sl, rtol=1e-13, atol=0)
    np.testing.assert_allclose(sp["eq23"].Q_sl, gp.gmss_bound_eq23(p, np.linspace(1, 2, L)).Q_sl, rtol=1e-13)


def test_pair_parameters_from_objects():
    sc, lv = model(seed=20, n_b=2)
    sco = SimpleNamespace(**sc)
    lvo = SimpleNamespace(modal_mass=lv["modal_mass"], omega=lv["omega"], zeta=lv["zeta"],
                          phi_interface=lv["phi_il"], rigid=lv["omega"] == 0)
    a = gp.pair_parameters_from(sco, lvo, tuning=[0.0, 0.05])
    b = params(sc, lv, tuning=[0.0, 0.05])
    for x, y in zip(a, b):  # the same function on the same numbers: equal to round-off
        y = np.asarray(y)
        np.testing.assert_allclose(x, y, rtol=1e-13, atol=1e-13 * np.abs(y).max())
    with pytest.raises(TypeError, match="spacecraft: missing attribute"):
        gp.pair_parameters_from(SimpleNamespace(), lvo)


def test_pair_parameters_from_package_classes():
    from gmss_ros.dynamics import LaunchVehicle, Spacecraft

    sc, lv = model(seed=21, n_b=2)
    sco = Spacecraft.from_craig_bampton(sc["m_ii"], sc["m_is"], sc["k_ii"], sc["omega_s"], sc["zeta_s"],
                                        c_ii=sc["c_ii"], m_ii_res=sc["m_ii_res"])
    lvo = LaunchVehicle(lv["modal_mass"], lv["omega"], lv["zeta"], lv["phi_il"])
    a = gp.pair_parameters_from(sco, lvo)
    b = params(dict(sc, m_is=sco.m_is, omega_s=sco.omega_s, zeta_s=sco.zeta_s, m_ii_res=sco.m_ii_res,
                    c_ii=sco.c_ii, k_ii=sco.k_ii), lv)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=0)


def test_rigid_principal_axes_cg():
    """A full 6x6 M_RR about an offset point: 'cg' gives mass, mass, mass, principal inertias."""
    rng = np.random.default_rng(22)
    m = rng.uniform(1, 5, 6)
    x = rng.normal(size=(6, 3)) + np.array([1.0, -2.0, 0.5])
    # rigid-body modes of the point masses about the origin: u_a = u + θ × x_a
    Phi = np.zeros((18, 6))
    for a in range(6):
        Phi[3 * a:3 * a + 3, :3] = np.eye(3)
        X = x[a]
        Phi[3 * a:3 * a + 3, 3:] = -np.array([[0, -X[2], X[1]], [X[2], 0, -X[0]], [-X[1], X[0], 0]])
    Mrr = Phi.T @ np.diag(np.repeat(m, 3)) @ Phi
    modal_mass = sla.block_diag(Mrr, np.eye(2))
    omega = np.array([0.0] * 6 + [10.0, 20.0])
    phi_il = np.column_stack([Phi[:3], rng.normal(size=(3, 2))])
    Mp, phip, T = gp.rigid_principal_axes(modal_mass, omega, phi_il)
    np.testing.assert_allclose(T.T @ modal_mass @ T, Mp, atol=1e-10 * Mp.max())
    np.testing.assert_allclose(phip, phi_il @ T)
    cg = (m[:, None] * x).sum(0) / m.sum()
    d = x - cg
    J = sum(mi * (di @ di * np.eye(3) - np.outer(di, di)) for mi, di in zip(m, d))
    np.testing.assert_allclose(np.diag(Mp)[:3], m.sum(), rtol=1e-12)
    np.testing.assert_allclose(np.sort(np.diag(Mp)[3:6]), np.sort(np.linalg.eigvalsh(J)), rtol=1e-10)
    Mp_e, _, _ = gp.rigid_principal_axes(modal_mass, omega, phi_il, method="eig")
    np.testing.assert_allclose(np.sort(np.diag(Mp_e)[:6]), np.sort(np.linalg.eigvalsh(Mrr)), rtol=1e-10)
    sc = dict(m_ii_res=np.eye(3), m_is=rng.normal(size=(3, 2)), k_ii=np.zeros((3, 3)), c_ii=np.zeros((3, 3)),
              omega_s=np.array([30.0, 60.0]), zeta_s=0.01)
    with pytest.raises(ValueError, match="modal_mass: not diagonal.*rigid_principal_axes"):
        gp.pair_parameters(sc["m_ii_res"], sc["m_is"], sc["k_ii"], sc["c_ii"], sc["omega_s"], 0.01, modal_mass,
                           omega, 0.01, phi_il)
    p = gp.pair_parameters(sc["m_ii_res"], sc["m_is"], sc["k_ii"], sc["c_ii"], sc["omega_s"], 0.01, Mp, omega,
                           0.01, phip)
    assert p.shape == (2, 8)


# --------------------------------------------------------------------------- validation
def test_bad_input_raises_value_error_naming_argument():
    sc, lv = model(seed=23, n_b=2)
    base = dict(m_ii_res=sc["m_ii_res"], m_is=sc["m_is"], k_ii=sc["k_ii"], c_ii=sc["c_ii"],
                omega_s=sc["omega_s"], zeta_s=sc["zeta_s"], modal_mass=lv["modal_mass"], omega=lv["omega"],
                zeta=lv["zeta"], phi_il=lv["phi_il"])

    def call(**kw):
        return gp.pair_parameters(**{**base, **kw})

    cases = [
        (dict(omega_s=-sc["omega_s"]), "omega_s"),
        (dict(omega_s=sc["omega_s"][:-1]), "omega_s"),
        (dict(zeta_s=1.5), "zeta_s"),
        (dict(zeta=-lv["zeta"]), "zeta"),
        (dict(omega=-lv["omega"]), "omega"),
        (dict(phi_il=lv["phi_il"][:, :-1]), "phi_il"),
        (dict(k_ii=sc["k_ii"] + np.eye(2) * 1e3), "k_ii: resists rigid LV mode 0"),
        (dict(k_ii=-sc["k_ii"]), "k_ii"),
        (dict(m_ii_res=-1e6 * np.eye(2)), "m_ii_res"),
        (dict(m_is=np.full_like(sc["m_is"], np.nan)), "m_is"),
        (dict(c_ii=np.array([[1.0, 2.0], [0.0, 1.0]])), "c_ii"),
    ]
    for kw, msg in cases:
        with pytest.raises(ValueError, match=msg):
            call(**kw)
    with pytest.raises(ValueError, match="tuning"):
        call(tuning=[-1.0])
    p = call()
    with pytest.raises(ValueError, match="v_0l, F_0l"):
        gp.response_exact(p, [0.0], v_0l=1.0, F_0l=1.0)
    with pytest.raises(ValueError, match="v_0l"):
        gp.gmss_bound(p, np.ones(3))
    with pytest.raises(ValueError, match="t: times"):
        gp.response_eq16(p, 1.0, [-1.0])
    with pytest.raises(ValueError, match="quantity"):
        gp.exact_peak(p, v_0l=1.0, quantity="q")
    with pytest.raises(ValueError, match="derivative"):
        gp.response_eq16(p, 1.0, [0.0], derivative=3)
    with pytest.raises(ValueError, match="methods"):
        gp.gmss_spectra(p, 1.0, methods=("eq99",))


def test_non_unit_elastic_modal_mass_is_a_rescaling():
    """Scaling an elastic LV mode (Φ → cΦ, M_ℓℓ → c²M_ℓℓ, Q̇ → Q̇/c) changes no physical result:
    coupled frequencies and the q_s bounds for the same physical initial velocity."""
    sc, lv = model(seed=24, n_b=2)
    c = 3.7
    lv2 = dict(lv, modal_mass=lv["modal_mass"].copy(), phi_il=lv["phi_il"].copy())
    lv2["modal_mass"][2, 2] *= c**2
    lv2["phi_il"][:, 2] *= c
    p, p2 = params(sc, lv), params(sc, lv2)
    R, R2 = gp.coupled_roots(p), gp.coupled_roots(p2)
    np.testing.assert_allclose(R2.omega_0l[:, 2], R.omega_0l[:, 2], rtol=1e-12)
    np.testing.assert_allclose(R2.sigma_l[:, 2], R.sigma_l[:, 2], rtol=1e-12)
    for s in range(p.shape[0]):
        M, C, K, _, _ = truth_pair(sc, lv2, s, 2)
        w = np.sqrt(np.sort(sla.eigh(K, M, eigvals_only=True)))
        np.testing.assert_allclose([R2.omega_0l[s, 2], R2.omega_0s[s, 2]], w, rtol=1e-10)
    qdot = 0.3  # physical LV modal velocity of the unscaled mode; v_0l = M_sl Q̇_ℓ(0)
    b = gp.gmss_bound(p, p.M_sl * qdot)
    b2 = gp.gmss_bound(p2, p2.M_sl * qdot / c)
    np.testing.assert_allclose(b2.Q_sl[:, 2], b.Q_sl[:, 2], rtol=1e-12)
