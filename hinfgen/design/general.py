"""The general case at a given γ (paper section 3) by the complete algorithm of docs/theory.md §2: full ``Q``, ``R``, ``C̄``.

The paper's printed algorithm is incomplete (docs/theory.md §3 errata 9-11): the (1,1) block of eq. (15)
fixes ρ, the (3,3) and (2,2) blocks are drift-free quadratic matrix equations solved by completing
the square, S comes from (1,3), the symmetry of blocks (1,2) and (2,3) fixes the orthogonal
factors ``U2, U3 ∈ O(n)``, and the root with ``P22 > 0`` and a Hurwitz error filter is selected;
``polish`` refines it to 50 digits and rounds it once.
"""

from __future__ import annotations

import numpy as np

from ..util import exact
from ..util.errors import HinfgenError
from . import polish
from .certificate import _filter_matrix, certify
from .closed_form import _contract_from_T
from .gains import Design, _gamma_vs_R, _positive_scalar, _raise_problems, _refuse, weight_problems
from .linalg import (
    _amax,
    _expm_skew,
    _fmt,
    _inv_sqrtm_pd,
    _skew,
    _skew_basis,
    _skew_from_params,
    _skew_stack,
    _sqrt_divided_differences,
    _sqrtm_psd,
    _sym,
)

#: Relative tolerance for "Q1 satisfies the (1,1) constraint exactly".
RHO_MATCH_TOL = 1e-10


def _rho_inflated(Q1, A, B1, D1) -> float:
    """Smallest ρ > 0 with ``Q1'(ρ) = ρ²A + ρB1 + D1 ≥ Q1`` (docs/theory.md §2(c)).

    For each v, ``vᵀ(Q1'(ρ) − Q1)v`` is a quadratic in ρ with positive leading
    and negative constant coefficient (``A > 0``, ``Q1 − C̄1R⁻¹C̄1ᵀ > 0``), so
    the admissible set is ``[ρ*, ∞)`` and ``ρ*`` is the largest positive real
    eigenvalue of the quadratic eigenproblem ``det(ρ²A + ρB1 + D1 − Q1) = 0``.
    """
    n = A.shape[0]
    K = D1 - Q1
    I, Z0 = np.eye(n), np.zeros((n, n))
    import scipy.linalg  # imported here: it costs 0.3 s at start-up and only the general case needs it

    lam = scipy.linalg.eigvals(np.block([[Z0, I], [-K, -B1]]), np.block([[I, Z0], [Z0, A]]))
    lam = lam[np.isfinite(lam)]
    real = lam.real[(np.abs(lam.imag) <= 1e-8 * np.maximum(1.0, np.abs(lam))) & (lam.real > 0)]
    rho = float(real.max()) if real.size else 1.0
    L = lambda p: _sym(p * p * A + p * B1 + K)  # noqa: E731
    if np.linalg.eigvalsh(L(rho)).min() < 0:
        # round-off put ρ a hair below ρ*: step up until Q1' ≥ Q1, then bisect back down
        lo, step = rho, 1e-15
        hi = rho * (1 + step)
        while np.linalg.eigvalsh(L(hi)).min() < 0:
            lo, step = hi, step * 4
            hi = rho * (1 + step)
        for _ in range(100):
            mid = (lo + hi) / 2
            if mid in (lo, hi):
                break
            lo, hi = (mid, hi) if np.linalg.eigvalsh(L(mid)).min() < 0 else (lo, mid)
        rho = hi
    return rho


def _block11(Q, R, Cbar, gamma):
    """``(Q1, A, B1, D1)`` of the (1,1) block, ``Q1'(ρ) = ρ²A + ρB1 + D1`` (docs/theory.md §2, step 1)."""
    n = R.shape[0]
    Ri = np.linalg.inv(R)
    C1 = Cbar[:n]
    return Q[:n, :n], _sym(Ri - np.eye(n) / gamma**2), _sym(C1 @ Ri + Ri @ C1.T), _sym(C1 @ Ri @ C1.T)


def rho_min(Q, R, Cbar, gamma: float) -> float:
    """ρ of the inflation rule at γ (the smallest with ``Q1'(ρ) ≥ Q1``, docs/theory.md §2(c)); needs γ² > λmax(R)."""
    return _rho_inflated(*_block11(Q, R, Cbar, gamma))


class _PidSolver:
    """Blocks of eq. (15) for fixed ``Q``, ``R``, ``C̄``, γ, ρ (docs/theory.md §2 steps 1-5)."""

    def __init__(self, Q, R, Cbar, gamma, rho):
        n = R.shape[0]
        self.n = n
        I = np.eye(n)
        Ri = np.linalg.inv(R)
        Ri = _sym(Ri)
        A = _sym(Ri - I / gamma**2)
        self.A, self.Ri, self.rho = A, Ri, rho
        Ai = _sym(np.linalg.inv(A))
        self.Aih = _inv_sqrtm_pd(A)
        blk = lambda i, j: Q[i * n : (i + 1) * n, j * n : (j + 1) * n]  # noqa: E731
        self.Q12, self.Q13, self.Q23 = blk(0, 1), blk(0, 2), blk(1, 2)
        C1, C2, C3 = Cbar[:n], Cbar[n : 2 * n], Cbar[2 * n :]
        self.C1Ri, self.C2Ri = C1 @ Ri, C2 @ Ri
        self.C3 = C3
        self.C2 = C2
        # (3,3): T3ᵀAT3 − B3T3 − T3ᵀB3ᵀ − D3 = 0, B3 = −C3R⁻¹, D3 = Q3 − C3R⁻¹C3ᵀ
        B3 = -C3 @ Ri
        D3t = blk(2, 2) - C3 @ Ri @ C3.T + B3 @ Ai @ B3.T
        self.D3t_min = float(np.linalg.eigvalsh(_sym(D3t)).min())
        self.X03 = Ai @ B3.T
        self.D3h = _sqrtm_psd(D3t)
        # (1,3): S = −Rm13 = ρAT3 + C1R⁻¹T3 + s0
        self.SA = rho * A + self.C1Ri
        self.s0 = rho * Ri @ C3.T + self.C1Ri @ C3.T - self.Q13
        # (2,2): D̃2 = Q2 + S + Sᵀ − C2R⁻¹C2ᵀ + B2A⁻¹B2ᵀ, B2 = −C2R⁻¹
        B2 = -C2 @ Ri
        self.X02 = Ai @ B2.T
        self.base2 = blk(1, 1) - C2 @ Ri @ C2.T + B2 @ Ai @ B2.T
        # (1,2): Rm12 = Q12 − (ρA + C1R⁻¹)T2 − ρR⁻¹C2ᵀ − C1R⁻¹C2ᵀ
        self.m12 = self.Q12 - rho * Ri @ C2.T - self.C1Ri @ C2.T
        self.m23 = self.Q23 - self.C2Ri @ C3.T
        self.scale = max(1.0, _amax(Q), _amax(A) * rho**2)
        self.iu = np.triu_indices(n, 1)

    def blocks(self, U2, U3):
        """T2, T3, S, D̃2 eigenvalues, Rm12, Rm23 for orthogonal factors U2, U3."""
        T3 = self.X03 + self.Aih @ U3 @ self.D3h
        S = self.SA @ T3 + self.s0
        w, V = np.linalg.eigh(_sym(self.base2 + S + S.T))
        D2h = (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T
        T2 = self.X02 + self.Aih @ U2 @ D2h
        Rm12 = self.m12 - self.SA @ T2
        Rm23 = self.m23 - T2.T @ self.A @ T3 - self.C2Ri @ T3 - T2.T @ self.Ri @ self.C3.T
        return T2, T3, S, w, Rm12, Rm23

    def residual(self, U2, U3):
        _, _, _, w, Rm12, Rm23 = self.blocks(U2, U3)
        return np.concatenate([_skew(Rm12)[self.iu], _skew(Rm23)[self.iu], np.minimum(w, 0.0)]) / self.scale

    def residual_and_jacobian(self, U2, U3, basis):
        """Residual and its Jacobian for ``U2 → U2 expm(K2)``, ``U3 → U3 expm(K3)`` at K = 0.

        ``basis`` is the (p, n, n) stack of the skew basis matrices. The
        derivative of the symmetric square root ``D2h`` solves the Sylvester
        equation ``D2h X + X D2h = dD̃2``, done in the eigenbasis of ``D̃2``.
        """
        n, iu = self.n, self.iu
        A, Ri, Aih, SA = self.A, self.Ri, self.Aih, self.SA
        T3 = self.X03 + Aih @ U3 @ self.D3h
        S = SA @ T3 + self.s0
        w, V = np.linalg.eigh(_sym(self.base2 + S + S.T))
        sig = np.sqrt(np.clip(w, 0.0, None))
        D2h = (V * sig) @ V.T
        T2 = self.X02 + Aih @ U2 @ D2h
        Rm12 = self.m12 - SA @ T2
        Rm23 = self.m23 - T2.T @ A @ T3 - self.C2Ri @ T3 - T2.T @ Ri @ self.C3.T
        r = np.concatenate([_skew(Rm12)[iu], _skew(Rm23)[iu], np.minimum(w, 0.0)])
        tr = lambda X: np.swapaxes(X, -1, -2)  # noqa: E731
        AT3, RiC3T = A @ T3, Ri @ self.C3.T
        # directions in U2: only T2 moves
        dT2 = Aih @ (U2 @ basis) @ D2h
        dR12 = -SA @ dT2
        dR23 = -(tr(dT2) @ AT3) - tr(dT2) @ RiC3T
        J2 = np.concatenate(
            [_skew_stack(dR12)[:, iu[0], iu[1]], _skew_stack(dR23)[:, iu[0], iu[1]], np.zeros((basis.shape[0], n))],
            axis=1,
        )
        # directions in U3: T3, S, D̃2, its square root and T2 move
        dT3 = Aih @ (U3 @ basis) @ self.D3h
        dS = SA @ dT3
        dD = dS + tr(dS)
        dDe = tr(V) @ dD @ V if basis.shape[0] else dD
        dD2h = V @ (dDe * _sqrt_divided_differences(w)) @ V.T
        dT2 = Aih @ U2 @ dD2h
        dR12 = -SA @ dT2
        dR23 = -(tr(dT2) @ AT3) - T2.T @ A @ dT3 - self.C2Ri @ dT3 - tr(dT2) @ RiC3T
        dw = np.einsum("kii->ki", dDe) * (w < 0)[None, :]
        J3 = np.concatenate([_skew_stack(dR12)[:, iu[0], iu[1]], _skew_stack(dR23)[:, iu[0], iu[1]], dw], axis=1)
        J = np.concatenate([J2, J3], axis=0).T
        return r / self.scale, J / self.scale


def _reflection(n: int, sign: int) -> np.ndarray:
    E = np.eye(n)
    if sign < 0:
        E[0, 0] = -1.0
    return E


def _polar(U: np.ndarray) -> np.ndarray:
    """Nearest orthogonal matrix (removes round-off drift)."""
    W, _, Vt = np.linalg.svd(U)
    return W @ Vt


def _lm_orthogonal(solver: _PidSolver, U2, U3, basis, *, max_iter: int = 100):
    """Levenberg-Marquardt on O(n)×O(n): ``U → U expm(K)`` steps, analytic Jacobian."""
    p = basis.shape[0]
    r, J = solver.residual_and_jacobian(U2, U3, basis)
    cost = float(r @ r)
    mu = None
    history = [cost]
    for it in range(max_iter):
        if _amax(r) <= 1e-14 or p == 0:
            break
        # stagnation at a non-zero local minimum: < 1 % decrease over 8 iterations
        if it >= 8 and cost > 1e-24 and history[-9] - cost < 1e-2 * history[-9]:
            break
        JtJ, g = J.T @ J, J.T @ r
        if mu is None:
            mu = 1e-6 * max(1e-300, float(np.max(np.diag(JtJ))))
        if _amax(g) <= 1e-30:
            break
        accepted = False
        for _ in range(30):
            try:
                delta = -np.linalg.solve(JtJ + mu * np.eye(2 * p), g)
            except np.linalg.LinAlgError:
                mu *= 10
                continue
            V2 = _polar(U2 @ _expm_skew(_skew_from_params(delta[:p], solver.n)))
            V3 = _polar(U3 @ _expm_skew(_skew_from_params(delta[p:], solver.n)))
            r_new = solver.residual(V2, V3)
            c_new = float(r_new @ r_new)
            if c_new < cost:
                U2, U3 = V2, V3
                r, J = solver.residual_and_jacobian(U2, U3, basis)
                improvement = cost - c_new
                cost = c_new
                history.append(cost)
                mu = max(mu / 5, 1e-300)
                accepted = True
                break
            mu *= 4
        if not accepted or (improvement <= 1e-32 and cost > 0):
            break
    return U2, U3, r


def _solve_symmetry(solver: _PidSolver, *, starts: int, exhaustive: bool, warm=None, seed: int = 20020721):
    """Least squares over O(n)×O(n) for skew(Rm12) = skew(Rm23) = 0 (docs/theory.md §2 step 5).

    Both components of each O(n) are searched: starting points
    ``U = E·expm(K0)`` with ``E ∈ {I, diag(−1, 1, …)}``, ``K0 = 0`` first, then
    ``starts − 1`` seeded random skew ``K0`` per component pair (designs are
    reproducible). Each start is refined by :func:`_lm_orthogonal`, which also
    drives negative eigenvalues of ``D̃2`` to zero. Returns every distinct
    exact root found, in the order found, and counters.
    """
    n = solver.n
    p = n * (n - 1) // 2
    basis = _skew_basis(n)
    rng = np.random.default_rng(seed)
    roots: list[dict] = []
    stats = {"solves": 0, "exact": 0}
    plan = []
    if warm is not None:
        plan.append(warm)
    comps = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    for k in range(starts):
        for s2, s3 in comps:
            K2 = np.zeros(p) if k == 0 else rng.normal(0.0, 1.5, p)
            K3 = np.zeros(p) if k == 0 else rng.normal(0.0, 1.5, p)
            plan.append(
                (
                    _reflection(n, s2) @ _expm_skew(_skew_from_params(K2, n)),
                    _reflection(n, s3) @ _expm_skew(_skew_from_params(K3, n)),
                )
            )

    for U2, U3 in plan:
        stats["solves"] += 1
        U2, U3, res = _lm_orthogonal(solver, U2, U3, basis)
        if _amax(res) > 1e-11:
            continue
        stats["exact"] += 1
        T2, T3, S, w, Rm12, Rm23 = solver.blocks(U2, U3)
        if any(
            _amax(T2 - r["T2"]) <= 1e-7 * max(1.0, _amax(T2)) and _amax(T3 - r["T3"]) <= 1e-7 * max(1.0, _amax(T3))
            for r in roots
        ):
            continue
        Y, Zp = -_sym(Rm12), -_sym(Rm23)
        P22 = np.block([[Y, S], [S.T, Zp]])
        rho = solver.rho
        poles = np.linalg.eigvals(_filter_matrix("pid", T2 / rho, T3 / rho))
        p_min = float(np.linalg.eigvalsh(_sym(P22)).min())
        comp = (int(round(np.linalg.det(U2))), int(round(np.linalg.det(U3))))
        root = {
            "T2": T2,
            "T3": T3,
            "S": S,
            "Y": Y,
            "Zp": Zp,
            "P22": P22,
            "D2_min": float(w.min()),
            "P22_min": p_min,
            "max_re": float(poles.real.max()),
            "start": (U2, U3),
            "component": comp,
        }
        root["admissible"] = p_min > 0 and root["max_re"] < 0
        roots.append(root)
        if root["admissible"] and not exhaustive:
            break
    return roots, stats


def _general_core(Q, R, Cbar, gamma, *, inflate: bool, starts: int, exhaustive: bool, warm=None):
    """Solve eq. (15) at one γ; returns (design kwargs, root) or raises HinfgenError."""
    n = R.shape[0]
    _gamma_vs_R(gamma, R)
    Q1, A, B1, D1 = _block11(Q, R, Cbar, gamma)
    rho = _rho_inflated(Q1, A, B1, D1)
    Q1p = _sym(rho**2 * A + rho * B1 + D1)
    dQ1 = Q1p - Q1
    mismatch = _amax(dQ1)
    if inflate:
        Q_solved = Q.copy()
        Q_solved[:n, :n] = Q1p
        rule = "inflated"
    else:
        if mismatch > RHO_MATCH_TOL * max(1.0, _amax(Q1)):
            raise HinfgenError(
                f"the weights admit no ρ at γ = {_fmt(gamma)}: the (1,1) block of eq. (15) requires "
                f"Q1 = (ρI + C̄1)R⁻¹(ρI + C̄1)ᵀ − (ρ/γ)²I for some ρ > 0 (docs/theory.md §2, step 1), and the best "
                f"ρ = {_fmt(rho)} (the smallest with Q1'(ρ) ≥ Q1) leaves max|Q1'(ρ) − Q1| = {mismatch:.3g}. "
                f"Choose Q1 from that formula, or use --inflate (solve with Q1 raised to Q1'(ρ), "
                f"certifying the HJ inequality) or --min-gamma"
            )
        Q_solved = Q
        rule = "exact"
    solver = _PidSolver(Q_solved, R, Cbar, gamma, rho)
    roots, stats = _solve_symmetry(solver, starts=starts, exhaustive=exhaustive, warm=warm)
    admissible = [r for r in roots if r["admissible"]]
    if not admissible:
        if not roots:
            raise HinfgenError(
                f"design refused at γ = {_fmt(gamma)}: the symmetry conditions on blocks (1,2) and (2,3) "
                f"of eq. (15) (docs/theory.md §2, step 5) have no solution with D̃2 ≥ 0 found from "
                f"{stats['solves']} starts over O(n)×O(n)"
            )
        best = max(roots, key=lambda r: min(r["P22_min"], -r["max_re"]))
        raise HinfgenError(
            f"design refused at γ = {_fmt(gamma)}: none of the {len(roots)} roots of eq. (15) found has "
            f"V > 0 and a Hurwitz error filter (docs/theory.md §2); the best has λmin(P22) = {best['P22_min']:.6g} "
            f"(required > 0) and max Re(filter pole) = {best['max_re']:.6g} (required < 0)"
        )
    root = admissible[0]
    info = {
        "roots_found": len(roots),
        "admissible_roots": len(admissible),
        "solves": stats["solves"],
        "starts_per_component": starts,
        "exhaustive": exhaustive,
        "rho_mismatch": mismatch,
        "component": list(root["component"]),
    }
    return dict(gamma=gamma, rho=rho, Q_solved=Q_solved, rule=rule, info=info), root


def _validated(Q, R, Cbar):
    Q, R = (np.asarray(X, dtype=float) for X in (Q, R))
    if Cbar is None:
        Cbar = np.zeros((Q.shape[0] if Q.ndim == 2 else 0, R.shape[0] if R.ndim == 2 else 0))
    Cbar = np.asarray(Cbar, dtype=float)
    _raise_problems(weight_problems(Q, R, Cbar))
    return _sym(Q), _sym(R), Cbar


def _general_summary(Q, R, Cbar) -> dict:
    """What the header says about the weights (eigenvalues at 50 digits, rounded once: ``exact.py``)."""
    return {
        "form": "general",
        "Q_eigenvalues": [exact.to_float(v) for v in exact.eigenvalue_range(Q)],
        "R_eigenvalues": [exact.to_float(v) for v in exact.eigenvalue_range(R)],
        "Cbar_max_abs": _amax(Cbar),
    }


def _refined(Q, R, Cbar, core, root):
    """The selected root at 50 digits, rounded once (``polish.py``): the same design on every machine."""
    rho, Q_solved, values = polish.refine(
        Q, R, Cbar, core["gamma"], core["rho"], core["rule"] == "inflated", root["T2"], root["T3"]
    )
    P22 = np.block([[values["Y"], values["S"]], [values["S"].T, values["Zp"]]])
    return dict(core, rho=rho, Q_solved=Q_solved), dict(root, P22=P22, **values)


def _general_from_core(Q, R, Cbar, core, root, gamma_search=None) -> Design:
    n = R.shape[0]
    gamma, rho = core["gamma"], core["rho"]
    T2, T3, S, Y, Zp = root["T2"], root["T3"], root["S"], root["Y"], root["Zp"]
    inflated = core["rule"] == "inflated"
    cert = certify(
        law="pid",
        Q=Q,
        R=R,
        Cbar=Cbar,
        gamma=gamma,
        rho=rho,
        T2=T2,
        T3=T3,
        Y=Y,
        S=S,
        Zp=Zp,
        Q_solved=core["Q_solved"] if inflated else None,
    )
    _refuse(cert, f"design at γ = {_fmt(gamma)}")
    # refined designs (``_refined``) carry their contract; the bisection's trial designs compute it
    a2, a3, ku = (root["a2"], root["a3"], root["ku"]) if "ku" in root else _contract_from_T(rho, T2, T3, R, Cbar)
    return Design(
        law="pid",
        case="general",
        n=n,
        gamma=gamma,
        rho=rho,
        T1=rho * np.eye(n),
        T2=T2,
        T3=T3,
        S=S,
        Y=Y,
        Z=Zp - 2 * S,
        Zp=Zp,
        P22=root["P22"],
        a2=a2,
        a3=a3,
        ku=ku,
        weights=_general_summary(Q, R, Cbar),
        certificate=cert,
        Q=Q,
        R=R,
        Cbar=Cbar,
        Q_solved=core["Q_solved"],
        rho_rule=core["rule"],
        solver=core["info"],
        gamma_search=gamma_search,
    )


def general_design(Q, R, Cbar=None, gamma: float = None, *, inflate: bool = False, starts: int = 3) -> Design:
    """The complete general algorithm of docs/theory.md §2 at a given γ.

    1. (1,1) block: ``Q1 = (ρI + C̄1)R⁻¹(ρI + C̄1)ᵀ − (ρ/γ)²I`` is a constraint
       on the weights that fixes ρ (refused if no ρ > 0 satisfies it, unless
       ``inflate``: then ρ is the smallest with ``Q1'(ρ) ≥ Q1`` and (15) is
       solved for ``Q' = Q + diag(Q1' − Q1, 0, 0)``, which certifies the HJ
       inequality ``E15(Q) ≤ 0``, docs/theory.md §2(c)).
    2. (3,3): ``T3 = A⁻¹B3ᵀ + A^{-1/2} U3 D̃3^{1/2}`` (completing the square;
       symmetric square roots; no Riccati solver).
    3. (1,3): ``S = −Rm13`` (need not be symmetric).
    4. (2,2): ``T2 = A⁻¹B2ᵀ + A^{-1/2} U2 D̃2^{1/2}``, ``D̃2`` including ``S + Sᵀ``.
    5. (1,2), (2,3): ``Rm12``, ``Rm23`` symmetric, solved for ``U2, U3 ∈ O(n)``
       by least squares (both components, ``starts`` starts each);
       ``Y = −Rm12``, ``Zp = Z + 2S = −Rm23``.
    6. The root with ``P22 > 0`` and a Hurwitz error filter is selected, and the
       whole of (15) and every condition is verified (:func:`certify`).

    ``Cbar`` defaults to 0. Raises :class:`HinfgenError` naming the failed
    condition.
    """
    Q, R, Cbar = _validated(Q, R, Cbar)
    if gamma is None:
        raise HinfgenError("the general design needs γ (or use min_gamma_design / --min-gamma)")
    gamma = _positive_scalar("gamma", gamma)
    core, root = _general_core(Q, R, Cbar, gamma, inflate=inflate, starts=starts, exhaustive=True)
    return _general_from_core(Q, R, Cbar, *_refined(Q, R, Cbar, core, root))
