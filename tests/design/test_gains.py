"""Gain synthesis (hinfgen.design.gains): closed form, the general algorithm of docs/theory.md §2, certificates.

Numbers checked against docs/theory.md §1, §2 and §7.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hinfgen.design.certificate import certify
from hinfgen.design.closed_form import particular_design, particular_matrices
from hinfgen.design.gains import _refuse
from hinfgen.design.general import _PidSolver, _general_core, general_design
from hinfgen.design.law import control_torque, gain_matrices, storage_matrix
from hinfgen.design.pd import pd_design
from hinfgen.design import general, search
from hinfgen.design.search import min_gamma_design
from hinfgen.util.errors import HinfgenError

W1, W2, W3, WU = 0.5, 1.0, 3.0, 0.4  # paper Table 2


# --------------------------------------------------------------------------- helpers

def e15(Q, R, Cbar, gamma, T, Pi):
    """Left side of eq. (15), computed here independently of hinfgen.design.gains."""
    CT = Cbar.T + T
    return Pi + Q + T.T @ T / gamma**2 - CT.T @ np.linalg.inv(R) @ CT


def pi_pid(Y, S, Zp):
    Z0 = np.zeros_like(Y)
    return np.block([[Z0, Y, S], [Y, S + S.T, Zp], [S.T, Zp, Z0]])


def T_of(d):
    return np.hstack([d.T1, d.T2, d.T3])


def random_spd(rng, n, low=0.2):
    X = rng.normal(size=(n, n))
    return X @ X.T / n + low * np.eye(n)


def exact_weights(rng, n, gamma, rho, cross=0.3, cbar=0.05):
    """Random full weights with cross terms that satisfy the (1,1) constraint exactly.

    Q1 := (ρI + C1)R⁻¹(ρI + C1)ᵀ − (ρ/γ)²I (docs/theory.md §2 step 1); the rest of WᵀW
    is built through its Schur complement so that Q − C̄R⁻¹C̄ᵀ > 0.
    """
    R = random_spd(rng, n, 0.5)
    R *= 0.8 * gamma**2 / np.linalg.eigvalsh(R).max()
    Ri = np.linalg.inv(R)
    A = Ri - np.eye(n) / gamma**2
    C = cbar * rng.normal(size=(3 * n, n))
    # keep the cross term of the (1,1) block below half of ρ²A, so that G11 > 0
    lim = 0.5 * rho**2 * np.linalg.eigvalsh(A).min()
    size = np.linalg.norm(rho * (C[:n] @ Ri + Ri @ C[:n].T), 2)
    if size > lim:
        C[:n] *= lim / size
    C1 = C[:n]
    G11 = rho**2 * A + rho * (C1 @ Ri + Ri @ C1.T)
    assert np.linalg.eigvalsh(G11).min() > 0
    G1r = cross * rng.normal(size=(n, 2 * n))
    Grr = random_spd(rng, 2 * n, 0.5) + G1r.T @ np.linalg.solve(G11, G1r)
    G = np.block([[G11, G1r], [G1r.T, Grr]])
    Q = G + C @ Ri @ C.T
    Q = (Q + Q.T) / 2
    Q1 = (rho * np.eye(n) + C1) @ Ri @ (rho * np.eye(n) + C1).T - (rho / gamma) ** 2 * np.eye(n)
    assert np.allclose(Q[:n, :n], Q1, atol=1e-12)
    return Q, R, C


def random_wtw(rng, n):
    """WᵀW from a random W (cross terms everywhere), partitioned (Q, C̄, R)."""
    W = rng.normal(size=(4 * n, 4 * n))
    WW = W.T @ W / (4 * n) + 0.3 * np.eye(4 * n)
    return WW[:3 * n, :3 * n], WW[3 * n:, 3 * n:], WW[:3 * n, 3 * n:]


def random_state(rng, n):
    M = random_spd(rng, n, 0.1)
    C = rng.normal(size=(n, n))
    G = rng.normal(size=n)
    q, qd, qr, qdr, qddr, ei = (rng.normal(size=n) for _ in range(6))
    return M, C, G, q, qd, qr, qdr, qddr, ei


# --------------------------------------------------------------------------- particular case (docs/theory.md §1)

def test_table2_closed_form_numbers():
    d = particular_design(6, W1, W2, W3, WU)
    assert (d.a, d.b, d.r) == (4.0, 6.0, 6.25)
    assert d.law == "pid" and d.case == "particular" and d.rho_rule == "closed-form"
    I = np.eye(6)
    np.testing.assert_allclose(d.Y, 1.0 * I, atol=1e-15)
    np.testing.assert_allclose(d.S, 1.5 * I, atol=1e-15)
    np.testing.assert_allclose(d.Z, 3.0 * I, atol=1e-15)
    np.testing.assert_allclose(d.Zp, 6.0 * I, atol=1e-15)
    eig = sorted(set(np.round(d.certificate.storage_eigenvalues, 3)))
    assert eig == [0.585, 6.415]
    poles = np.array(d.certificate.filter_poles)
    np.testing.assert_allclose(poles.real, -2.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(poles.imag), math.sqrt(2), atol=1e-12)
    # default γ = √2·wu, where γ·ρ = 2 w1 wu² = 0.16 is smallest (docs/theory.md §2)
    assert d.gamma == pytest.approx(math.sqrt(2) * WU)
    assert d.gamma_rho == pytest.approx(2 * W1 * WU**2) == pytest.approx(0.16)
    np.testing.assert_array_equal(d.a2, 4 * I)
    np.testing.assert_array_equal(d.a3, 6 * I)
    np.testing.assert_array_equal(d.ku, 6.25 * np.hstack([I, 4 * I, 6 * I]))
    assert d.certificate.passed
    assert d.certificate.residual < 1e-15


def test_table2_gain_formulas():
    d = particular_design(2, W1, W2, W3, WU)
    rng = np.random.default_rng(0)
    M, C = random_spd(rng, 2), rng.normal(size=(2, 2))
    KD, KP, KI = gain_matrices(d, M, C)
    I = np.eye(2)
    np.testing.assert_allclose(KD, 4 * M + C + 6.25 * I, atol=1e-13)
    np.testing.assert_allclose(KP, 6 * M + 4 * C + 25 * I, atol=1e-13)
    np.testing.assert_allclose(KI, 6 * C + 37.5 * I, atol=1e-13)


def test_gamma_rho_is_smallest_at_sqrt2_wu():
    import scipy.optimize
    res = scipy.optimize.minimize_scalar(
        lambda g: particular_design(1, W1, W2, W3, WU, gamma=g).gamma_rho,
        bounds=(WU * 1.0001, 5 * WU), method="bounded", options={"xatol": 1e-9})
    assert res.x == pytest.approx(math.sqrt(2) * WU, rel=1e-4)
    assert res.fun == pytest.approx(2 * W1 * WU**2, rel=1e-9)


@pytest.mark.parametrize("gamma", [0.4001, 0.45, math.sqrt(2) * 0.4, 1.0, 10.0])
def test_particular_gains_do_not_depend_on_gamma(gamma):
    ref = particular_design(3, W1, W2, W3, WU)
    d = particular_design(3, W1, W2, W3, WU, gamma=gamma)
    assert d.certificate.passed
    for name in ("a2", "a3", "ku", "Y", "S", "Z"):
        np.testing.assert_allclose(getattr(d, name), getattr(ref, name), rtol=1e-12, atol=1e-12)
    assert d.rho == pytest.approx(gamma * W1 * WU / math.sqrt(gamma**2 - WU**2))


@pytest.mark.parametrize("n,gamma", [(2, 0.41), (2, 0.5), (2, math.sqrt(2) * 0.4), (2, 1.0), (2, 4.0),
                                     (6, 0.7)])
def test_general_algorithm_reproduces_closed_form(n, gamma):
    closed = particular_design(n, W1, W2, W3, WU, gamma=gamma)
    Q, R, Cbar = particular_matrices(n, W1, W2, W3, WU)
    d = general_design(Q, R, Cbar, gamma)
    assert d.case == "general" and d.rho_rule == "exact"
    assert d.rho == pytest.approx(closed.rho, rel=1e-12)
    for name in ("T2", "T3", "S", "Y", "Zp", "a2", "a3", "ku"):
        np.testing.assert_allclose(getattr(d, name), getattr(closed, name), rtol=1e-10, atol=1e-10,
                                   err_msg=name)
    assert d.solver["admissible_roots"] == 1
    assert d.certificate.passed


def test_general_algorithm_is_gamma_independent_for_particular_weights():
    Q, R, Cbar = particular_matrices(2, W1, W2, W3, WU)
    designs = [general_design(Q, R, Cbar, g) for g in (0.42, 0.6, 2.0)]
    for d in designs[1:]:
        for name in ("a2", "a3", "ku"):
            np.testing.assert_allclose(getattr(d, name), getattr(designs[0], name), rtol=1e-10, atol=1e-10)


# --------------------------------------------------------------------------- general case (docs/theory.md §2)

@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 3), seed=st.integers(0, 2**31 - 1), gamma=st.floats(0.3, 3.0),
       rho=st.floats(0.5, 4.0))
def test_general_random_exact_weights_certified(n, seed, gamma, rho):
    rng = np.random.default_rng(seed)
    Q, R, Cbar = exact_weights(rng, n, gamma, rho)
    d = general_design(Q, R, Cbar, gamma)
    assert d.rho_rule == "exact"
    assert d.rho == pytest.approx(rho, rel=1e-9)
    T = T_of(d)
    E = e15(Q, R, Cbar, gamma, T, pi_pid(d.Y, d.S, d.Zp))
    scale = max(1.0, np.abs(Q).max(), np.abs(T.T @ np.linalg.solve(R, T)).max())
    assert np.abs(E).max() < 1e-9 * scale
    assert np.linalg.eigvalsh(d.P22).min() > 0  # V > 0
    F = np.block([[-d.a2, -d.a3], [np.eye(n), np.zeros((n, n))]])
    assert np.linalg.eigvals(F).real.max() < 0
    np.testing.assert_allclose(d.Y, d.Y.T, atol=1e-12)
    np.testing.assert_allclose(d.Zp, d.Zp.T, atol=1e-12)
    np.testing.assert_allclose(d.Z, d.Zp - 2 * d.S, atol=1e-12)
    # the contract with code generation
    np.testing.assert_allclose(d.a2, d.T2 / d.rho, rtol=1e-14)
    np.testing.assert_allclose(d.a3, d.T3 / d.rho, rtol=1e-14)
    np.testing.assert_allclose(d.ku, np.linalg.solve(R, Cbar.T + T) / d.rho, rtol=1e-12, atol=1e-12)
    assert d.certificate.passed


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 3), seed=st.integers(0, 2**31 - 1), factor=st.floats(1.05, 3.0))
def test_general_random_wtw_inflated_certified(n, seed, factor):
    """Random W, WᵀW partitioned; ρ by the inflation rule: HJ inequality E15(Q) ≤ 0 (docs/theory.md §2(c))."""
    rng = np.random.default_rng(seed)
    Q, R, Cbar = random_wtw(rng, n)
    gamma = factor * math.sqrt(np.linalg.eigvalsh(R).max())
    d = general_design(Q, R, Cbar, gamma, inflate=True)
    assert d.rho_rule == "inflated"
    T = T_of(d)
    Pi = pi_pid(d.Y, d.S, d.Zp)
    scale = max(1.0, np.abs(d.Q_solved).max(), np.abs(T.T @ np.linalg.solve(R, T)).max())
    assert np.abs(e15(d.Q_solved, R, Cbar, gamma, T, Pi)).max() < 1e-9 * scale
    dQ1 = d.Q_solved[:n, :n] - Q[:n, :n]
    assert np.linalg.eigvalsh(dQ1).min() > -1e-9 * scale  # Q1' ≥ Q1
    assert np.linalg.eigvalsh(e15(Q, R, Cbar, gamma, T, Pi)).max() < 1e-9 * scale
    # ρ is the smallest: a slightly smaller ρ no longer dominates Q1
    A = np.linalg.inv(R) - np.eye(n) / gamma**2
    C1, Ri = Cbar[:n], np.linalg.inv(R)
    r2 = d.rho * (1 - 1e-6)
    Q1p = r2**2 * A + r2 * (C1 @ Ri + Ri @ C1.T) + C1 @ Ri @ C1.T
    assert np.linalg.eigvalsh(Q1p - Q[:n, :n]).min() < 0
    assert np.linalg.eigvalsh(d.P22).min() > 0
    assert d.certificate.passed
    assert d.certificate.check("hj_inequality").passed


def test_dissipation_identity():
    """docs/theory.md §0: dV/dt + ½|z|² − γ²/2|d|² = −γ²/2 |d − γ⁻²Tx|² when (15) holds, u = u*."""
    rng = np.random.default_rng(3)
    n, gamma = 2, 0.9
    Q, R, Cbar = exact_weights(rng, n, gamma, 1.5)
    d = general_design(Q, R, Cbar, gamma)
    T = T_of(d)
    Pi = pi_pid(d.Y, d.S, d.Zp)
    WtW = np.block([[Q, Cbar], [Cbar.T, R]])
    for _ in range(20):
        x, dist = rng.normal(size=3 * n), rng.normal(size=n)
        u = -np.linalg.solve(R, (Cbar.T + T) @ x)  # u* (eq. 5)
        Vdot = 0.5 * x @ Pi @ x + (T @ x) @ (u + dist)  # along eq. (12)
        xu = np.concatenate([x, u])
        lhs = Vdot + 0.5 * xu @ WtW @ xu - 0.5 * gamma**2 * dist @ dist
        rhs = -0.5 * gamma**2 * np.sum((dist - T @ x / gamma**2) ** 2)
        assert lhs == pytest.approx(rhs, abs=1e-10 * max(1.0, abs(rhs)))


def test_printed_algorithm_is_incomplete_with_cross_terms():
    """Principal roots (U2 = U3 = I) leave skew(Rm12), skew(Rm23) ≠ 0 (docs/theory.md §2, example (iii))."""
    rng = np.random.default_rng(11)
    n, gamma = 2, 0.8
    Q, R, Cbar = exact_weights(rng, n, gamma, 1.0, cross=0.8, cbar=0.1)
    solver = _PidSolver(Q, R, Cbar, gamma, 1.0)
    res = solver.residual(np.eye(n), np.eye(n))
    assert np.abs(res).max() > 1e-3
    d = general_design(Q, R, Cbar, gamma)
    assert d.certificate.residual < 1e-12


def test_unique_admissible_root_among_several():
    rng = np.random.default_rng(5)
    Q, R, Cbar = random_wtw(rng, 2)
    gamma = 1.3 * math.sqrt(np.linalg.eigvalsh(R).max())
    d = general_design(Q, R, Cbar, gamma, inflate=True, starts=4)
    assert d.solver["roots_found"] >= 2
    assert d.solver["admissible_roots"] == 1


def test_general_n6_certified():
    rng = np.random.default_rng(7)
    Q, R, Cbar = exact_weights(rng, 6, 0.6, 2.0)
    d = general_design(Q, R, Cbar, 0.6)
    assert d.certificate.passed and d.certificate.residual < 1e-12
    assert d.a2.shape == (6, 6) and d.a3.shape == (6, 6) and d.ku.shape == (6, 18)


def test_designs_are_reproducible():
    rng = np.random.default_rng(2)
    Q, R, Cbar = random_wtw(rng, 2)
    gamma = 1.5 * math.sqrt(np.linalg.eigvalsh(R).max())
    d1 = general_design(Q, R, Cbar, gamma, inflate=True)
    d2 = general_design(Q, R, Cbar, gamma, inflate=True)
    np.testing.assert_array_equal(d1.ku, d2.ku)
    np.testing.assert_array_equal(d1.a2, d2.a2)


# --------------------------------------------------------------------------- smallest γ (docs/theory.md §2(c))

def test_min_gamma_bisection():
    rng = np.random.default_rng(0)
    Q, R, Cbar = random_wtw(rng, 2)
    bound = math.sqrt(np.linalg.eigvalsh(R).max())
    d = min_gamma_design(Q, R, Cbar, tol=1e-3)
    gs = d.gamma_search
    assert gs["bound"] == pytest.approx(bound)
    assert gs["lower"] < d.gamma == gs["upper"] <= gs["lower"] + 1e-3
    assert gs["lower"] >= bound
    assert d.gamma > bound and d.certificate.passed and d.rho_rule == "inflated"
    assert d.gamma_rho == pytest.approx(d.gamma * d.rho)
    # as γ approaches √λmax(R), ρ grows: a larger γ has a smaller ρ
    larger = general_design(Q, R, Cbar, 2 * bound, inflate=True)
    assert larger.rho < d.rho


def test_min_gamma_visits_uncertified_gammas(monkeypatch):
    """An admissible set (γ0, ∞) that starts strictly above √λmax(R): the reported bracket has an
    uncertified lower end above the bound and a certified upper end, within tol of γ0.

    Random weights whose own admissible set provably starts above the bound were not found (the
    scalar case was admissible down to 1.00001·√λmax(R) for 2000 random W); so the real solver is
    wrapped to refuse every γ ≤ γ0, as eq. (15) does when it has no admissible root."""
    rng = np.random.default_rng(0)
    Q, R, Cbar = random_wtw(rng, 2)
    bound = math.sqrt(np.linalg.eigvalsh(R).max())
    gamma0 = 1.37 * bound
    real_core = _general_core

    def core(Q, R, Cbar, gamma, **kwargs):
        if gamma <= gamma0:
            raise HinfgenError(f"design refused at γ = {gamma}: no admissible root (test: γ ≤ γ0)")
        return real_core(Q, R, Cbar, gamma, **kwargs)

    monkeypatch.setattr(search, "_general_core", core)  # min_gamma_design
    monkeypatch.setattr(general, "_general_core", core)  # general_design
    tol = 1e-3
    d = min_gamma_design(Q, R, Cbar, tol=tol)
    gs = d.gamma_search
    certified = {e["gamma"]: e["certified"] for e in gs["evaluations"]}
    assert gs["lower"] > bound and certified[gs["lower"]] is False  # the lower end was tried and refused
    assert certified[gs["upper"]] is True and d.gamma == gs["upper"] and d.certificate.passed
    assert gs["lower"] <= gamma0 < gs["upper"] <= gs["lower"] + tol
    assert any(not ok for g, ok in certified.items() if g > gamma0 - 0.1 * bound)  # refusals near γ0
    with pytest.raises(HinfgenError):
        general_design(Q, R, Cbar, gs["lower"], inflate=True)


def test_min_gamma_particular_weights_tends_to_wu():
    Q, R, Cbar = particular_matrices(1, W1, W2, W3, WU)
    d = min_gamma_design(Q, R, Cbar, tol=1e-4, gamma_hi=1.0)
    assert WU < d.gamma <= WU + 1e-4
    np.testing.assert_allclose(d.a2, [[4.0]], rtol=1e-9)
    np.testing.assert_allclose(d.a3, [[6.0]], rtol=1e-9)


def test_min_gamma_reports_progress():
    messages = []
    Q, R, Cbar = particular_matrices(1, W1, W2, W3, WU)
    min_gamma_design(Q, R, Cbar, tol=1e-2, progress=messages.append)
    assert messages and all(m.startswith("min-gamma: step") for m in messages)


# --------------------------------------------------------------------------- PD predecessor (docs/theory.md §7)

def test_pd_design():
    d = pd_design(2, W1, W2, WU)
    I, Z = np.eye(2), np.zeros((2, 2))
    assert d.law == "pd" and d.a == 2.0 and d.r == 6.25
    np.testing.assert_array_equal(d.a2, 2 * I)
    np.testing.assert_array_equal(d.a3, Z)
    np.testing.assert_array_equal(d.ku, 6.25 * np.hstack([I, 2 * I, Z]))
    np.testing.assert_allclose(d.Y, W1 * W2 * I)
    assert d.certificate.passed and d.certificate.residual < 1e-15
    assert min(d.certificate.storage_eigenvalues) > 0
    rng = np.random.default_rng(1)
    M, C = random_spd(rng, 2), rng.normal(size=(2, 2))
    KD, KP, KI = gain_matrices(d, M, C)
    np.testing.assert_allclose(KD, 2 * M + C + 6.25 * I, atol=1e-13)
    np.testing.assert_allclose(KP, 2 * (C + 6.25 * I), atol=1e-13)
    np.testing.assert_array_equal(KI, Z)


def test_pd_is_the_w3_to_zero_limit_of_pid():
    pd = pd_design(2, W1, W2, WU)
    pid = particular_design(2, W1, W2, 1e-5, WU)
    np.testing.assert_allclose(pid.a2, pd.a2, atol=1e-4)
    np.testing.assert_allclose(pid.a3, pd.a3, atol=1e-4)
    np.testing.assert_allclose(pid.ku, pd.ku, atol=1e-3)


# --------------------------------------------------------------------------- the contract with codegen

def _designs():
    rng = np.random.default_rng(4)
    Q, R, Cbar = exact_weights(rng, 3, 0.8, 1.2, cbar=0.1)
    return {
        "particular": particular_design(3, W1, W2, W3, WU),
        "pd": pd_design(3, W1, W2, WU),
        "general": general_design(Q, R, Cbar, 0.8),
    }


DESIGNS = _designs()


@pytest.mark.parametrize("kind", sorted(DESIGNS))
def test_factored_law_equals_section4_gains(kind):
    d = DESIGNS[kind]
    rng = np.random.default_rng(9)
    for _ in range(50):
        M, C, G, q, qd, qr, qdr, qddr, ei = random_state(rng, 3)
        KD, KP, KI = gain_matrices(d, M, C)
        e, ed = q - qr, qd - qdr
        tau_pid = M @ qddr + C @ qd + G - (KD @ ed + KP @ e + KI @ ei)
        tau = control_torque(d, M, C, G, q, qd, qr, qdr, qddr, ei)
        np.testing.assert_allclose(tau, tau_pid, rtol=0, atol=1e-12 * max(1.0, np.abs(tau_pid).max()))


@pytest.mark.parametrize("kind", ["particular", "general"])
def test_section4_gains_from_T(kind):
    """K_D = (1/ρ)(M T2 + C T1 + R⁻¹(C̄1ᵀ + T1)), etc. (paper section 4) with T1 = ρI."""
    d = DESIGNS[kind]
    n, rho = d.n, d.rho
    Ri = np.linalg.inv(d.R)
    C1, C2, C3 = d.Cbar[:n], d.Cbar[n:2 * n], d.Cbar[2 * n:]
    rng = np.random.default_rng(10)
    M, C = random_spd(rng, n), rng.normal(size=(n, n))
    KD = (M @ d.T2 + C @ d.T1 + Ri @ (C1.T + d.T1)) / rho
    KP = (M @ d.T3 + C @ d.T2 + Ri @ (C2.T + d.T2)) / rho
    KI = (C @ d.T3 + Ri @ (C3.T + d.T3)) / rho
    for mine, paper in zip(gain_matrices(d, M, C), (KD, KP, KI)):
        np.testing.assert_allclose(mine, paper, rtol=1e-12, atol=1e-12)


def test_storage_matrix_positive():
    d = DESIGNS["general"]
    rng = np.random.default_rng(12)
    Sigma = storage_matrix(d, random_spd(rng, 3))
    np.testing.assert_allclose(Sigma, Sigma.T, atol=1e-12)
    assert np.linalg.eigvalsh(Sigma).min() > 0


def test_to_dict_is_json_with_sorted_keys():
    import json
    for d in DESIGNS.values():
        out = d.to_dict()
        text = json.dumps(out)
        assert list(out) == sorted(out)
        assert list(out["certificate"]) == sorted(out["certificate"])
        back = json.loads(text)
        assert np.array(back["ku"]).shape == (d.n, 3 * d.n)
        assert back["certificate"]["passed"] is True


def test_design_is_frozen():
    d = DESIGNS["particular"]
    with pytest.raises(Exception):
        d.rho = 1.0
    with pytest.raises(ValueError):
        d.ku[0, 0] = 1.0


# --------------------------------------------------------------------------- refusals

@pytest.mark.parametrize("kwargs,match", [
    (dict(w1=0.0), "w1 must be a positive number"),
    (dict(w2=-1.0), "w2 must be a positive number"),
    (dict(w3=float("nan")), "w3 must be a positive number"),
    (dict(wu=float("inf")), "wu must be a positive number"),
    (dict(gamma=0.4), "γ must exceed w_u"),
    (dict(gamma=0.3), "γ must exceed w_u"),
    (dict(gamma=-1.0), "gamma must be a positive number"),
])
def test_particular_refusals(kwargs, match):
    args = dict(n=2, w1=W1, w2=W2, w3=W3, wu=WU, gamma=None)
    args.update(kwargs)
    with pytest.raises(HinfgenError, match=match):
        particular_design(**args)


def test_pd_refusals():
    with pytest.raises(HinfgenError, match="γ must exceed w_u"):
        pd_design(2, W1, W2, WU, gamma=0.39)
    with pytest.raises(HinfgenError, match="w3 weights the integral error"):
        particular_design(2, W1, W2, W3, WU, law="pd")
    with pytest.raises(HinfgenError, match="n .* positive integer"):
        pd_design(0, W1, W2, WU)


def _good(n=2):
    rng = np.random.default_rng(1)
    return exact_weights(rng, n, 0.7, 1.5)


def test_general_refusal_nonsymmetric_Q():
    Q, R, Cbar = _good()
    Q = Q.copy()
    Q[0, 3] += 0.1
    with pytest.raises(HinfgenError, match=r"Q\[0\]\[3\]: Q is not symmetric"):
        general_design(Q, R, Cbar, 0.7)


def test_general_refusal_nonsymmetric_R():
    Q, R, Cbar = _good()
    R = R.copy()
    R[0, 1] += 0.01
    with pytest.raises(HinfgenError, match=r"R\[0\]\[1\]: R is not symmetric"):
        general_design(Q, R, Cbar, 0.7)


def test_general_refusal_indefinite_R():
    Q, R, Cbar = _good()
    with pytest.raises(HinfgenError, match=r"R: must be positive definite .* smallest eigenvalue -"):
        general_design(Q, np.diag([0.3, -0.1]), Cbar, 0.7)


def test_general_refusal_indefinite_Q():
    Q, R, Cbar = _good()
    Q = Q.copy()
    Q[5, 5] = -1.0
    with pytest.raises(HinfgenError, match=r"Q − Cbar R⁻¹ Cbarᵀ must be positive definite"):
        general_design(Q, R, Cbar, 0.7)
    with pytest.raises(HinfgenError, match=r"Q must be positive definite"):
        general_design(Q, R, None, 0.7)


@pytest.mark.parametrize("which,shape,match", [
    ("Q", (5, 5), "Q: must be 6×6 for n = 2 joints, got 5×5"),
    ("R", (3, 3), "Q: must be 9×9 for n = 3 joints"),
    ("Cbar", (6, 3), "Cbar: must be 6×2 for n = 2 joints, got 6×3"),
])
def test_general_refusal_sizes(which, shape, match):
    Q, R, Cbar = _good()
    args = {"Q": Q, "R": R, "Cbar": Cbar}
    args[which] = np.eye(*shape)
    with pytest.raises(HinfgenError, match=match):
        general_design(args["Q"], args["R"], args["Cbar"], 0.7)


def test_general_refusal_gamma_too_small():
    Q, R, Cbar = _good()
    lam = np.linalg.eigvalsh(R).max()
    with pytest.raises(HinfgenError, match=r"γ² > λmax\(R\)"):
        general_design(Q, R, Cbar, math.sqrt(lam))
    with pytest.raises(HinfgenError, match="needs γ"):
        general_design(Q, R, Cbar, None)


def test_general_refusal_no_rho():
    """Fixed Q1, R not on the constraint line at this γ: no ρ (docs/theory.md §2 step 1)."""
    Q, R, Cbar = _good()
    with pytest.raises(HinfgenError, match=r"the weights admit no ρ at γ = 0.9.*max\|Q1'\(ρ\) − Q1\|"):
        general_design(Q, R, Cbar, 0.9)
    # the same weights are fine at their own γ, and at 0.9 with the inflation rule
    assert general_design(Q, R, Cbar, 0.7).certificate.passed
    assert general_design(Q, R, Cbar, 0.9, inflate=True).certificate.passed


def test_certificate_names_failed_condition():
    d = particular_design(2, W1, W2, W3, WU)
    bad = certify(law="pid", Q=d.Q, R=d.R, Cbar=d.Cbar, gamma=d.gamma, rho=d.rho, T2=d.T2,
                        T3=-d.T3, Y=d.Y, S=d.S, Zp=d.Zp)
    assert not bad.passed
    names = {c.name for c in bad.failures()}
    assert "eq15_residual" in names and "filter_hurwitz" in names
    with pytest.raises(HinfgenError, match="residual of eq. \\(15\\)"):
        _refuse(bad, "design")


# --------------------------------------------------------------------------- closed loop on the 2-link arm

def _closed_loop(robot, design, qr, dtau):
    """Exact-model closed loop: the factored law on the reference plant with a constant d_τ."""
    from hinfgen.dynamics import reference as ref
    n = robot.ndof
    zero = np.zeros(n)

    def rhs(t, y):
        q, qd, ei = y[:n], y[n:2 * n], y[2 * n:]
        M = ref.mass_matrix(robot, q)
        C = ref.coriolis_matrix(robot, q, qd)
        G = ref.gravity(robot, q)
        tau = control_torque(design, M, C, G, q, qd, qr, zero, zero, ei)
        qdd = ref.forward_dynamics(robot, q, qd, tau, external=dtau)
        return np.concatenate([qd, qdd, q - qr])
    return rhs


def _simulate(design, dtau, t_end):
    from scipy.integrate import solve_ivp

    from hinfgen.robot.robotfile import load_robot
    robot = load_robot("planar2")
    qr = np.array([0.3, -0.2])
    rhs = _closed_loop(robot, design, qr, dtau)
    y0 = np.concatenate([qr, np.zeros(2), np.zeros(2)])
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="LSODA", rtol=1e-7, atol=1e-9)
    assert sol.success
    return sol.y[:2, -1] - qr, sol.y[2:4, -1], sol.y[4:, -1]


@pytest.mark.parametrize("law", ["pd", "pid"])
def test_steady_state_equilibrium_and_local_stability_table2(law):
    """Table 2 weights: the predicted equilibrium is one, and it is locally stable (reference plant)."""
    from hinfgen.robot.robotfile import load_robot
    robot = load_robot("planar2")
    qr, dtau = np.array([0.3, -0.2]), np.array([1.0, -0.5])
    if law == "pd":
        d = pd_design(2, W1, W2, WU)
        e_ss, ei_ss = WU**2 * (W1 / W2) * dtau, np.zeros(2)  # docs/theory.md §7
        assert e_ss == pytest.approx(dtau / (d.a * d.r))
    else:
        d = particular_design(2, W1, W2, W3, WU)
        e_ss, ei_ss = np.zeros(2), dtau / (d.r * d.b)  # docs/theory.md §4
    rhs = _closed_loop(robot, d, qr, dtau)
    y = np.concatenate([qr + e_ss, np.zeros(2), ei_ss])
    f = rhs(0.0, y)
    np.testing.assert_allclose(f[:4], 0.0, atol=1e-12)  # q̇ = 0, q̈ = 0
    k = 4 if law == "pd" else 6  # the PD law does not feed ∫e back: leave it out
    J = np.empty((k, k))
    h = 1e-6
    for j in range(k):
        dy = np.zeros(6)
        dy[j] = h
        J[:, j] = (rhs(0.0, y + dy)[:k] - rhs(0.0, y - dy)[:k]) / (2 * h)
    assert np.linalg.eigvals(J).real.max() < -0.1


def test_pd_steady_state_error_and_pid_zero_error_simulated():
    """Constant d_τ on the 2-link arm: PD e_ss = wu² (w1/w2) d_τ (docs/theory.md §7); PID e_ss = 0."""
    # faster error filters than Table 2 (PD pole -4.24, PID double pole -3) keep the simulation short
    w1, w2, w3, wu = 1.0, 3 * math.sqrt(2), 9.0, 0.5
    dtau = np.array([0.4, -0.2])
    e, ed, _ = _simulate(pd_design(2, w1, w2, wu), dtau, 5.0)
    np.testing.assert_allclose(e, wu**2 * (w1 / w2) * dtau, atol=1e-6)
    np.testing.assert_allclose(ed, 0.0, atol=1e-6)
    pid = particular_design(2, w1, w2, w3, wu)
    e, ed, ei = _simulate(pid, dtau, 5.0)
    np.testing.assert_allclose(e, 0.0, atol=1e-6)
    np.testing.assert_allclose(ei, dtau / (pid.r * pid.b), atol=1e-6)


@pytest.mark.slow
def test_steady_state_errors_simulated_table2():
    dtau = np.array([1.0, -0.5])
    e, _, _ = _simulate(pd_design(2, W1, W2, WU), dtau, 12.0)
    np.testing.assert_allclose(e, WU**2 * (W1 / W2) * dtau, atol=1e-6)
    e, _, _ = _simulate(particular_design(2, W1, W2, W3, WU), dtau, 12.0)
    np.testing.assert_allclose(e, 0.0, atol=1e-6)
