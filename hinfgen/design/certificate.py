"""The certificate of a design: the whole of eq. (15), the storage (14), ``R > 0``, ``Q − C̄R⁻¹C̄ᵀ > 0``, ``γ² > λmax(R)``, the error filter.

Notation (docs/theory.md §0, §2): ``x = [ė; e; ∫e]``, ``A = R⁻¹ − γ⁻² I``,
``Rm_ij = Q_ij − T_iᵀ A T_j − C̄_i R⁻¹ T_j − T_iᵀ R⁻¹ C̄_jᵀ − C̄_i R⁻¹ C̄_jᵀ``
(``C̄_i`` the i-th n×n block row of ``C̄``), so that eq. (15) reads
``Π + Rm = 0`` with ``Π = [[0, Y, S], [Y, S + Sᵀ, Zp], [Sᵀ, Zp, 0]]`` and
``Zp = Z + 2S``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from .linalg import _amax, _fmt, _sym

#: Largest accepted relative residual of eq. (15).
RESIDUAL_TOL = 1e-9


#: Relative margin for strict positivity tests (eigenvalues, poles).
STRICT_MARGIN = 1e-12


Law = Literal["pid", "pd"]


@dataclasses.dataclass(frozen=True)
class Check:
    """One checked quantity: ``value relation threshold`` and whether it holds."""

    name: str
    description: str
    value: float
    relation: str  # '<', '<=', '>', '>='
    threshold: float
    passed: bool

    def to_dict(self) -> dict:
        return {
            "description": self.description,
            "name": self.name,
            "passed": bool(self.passed),
            "relation": self.relation,
            "threshold": float(self.threshold),
            "value": float(self.value),
        }

    def __str__(self) -> str:
        return f"{self.description}: {_fmt(self.value)} (required {self.relation} {_fmt(self.threshold)})"


def _check(name: str, description: str, value: float, relation: str, threshold: float) -> Check:
    value, threshold = float(value), float(threshold)
    ok = {"<": value < threshold, "<=": value <= threshold, ">": value > threshold, ">=": value >= threshold}[relation]
    return Check(name, description, value, relation, threshold, bool(ok and math.isfinite(value)))


@dataclasses.dataclass(frozen=True)
class Certificate:
    """Every quantity checked for a design (docs/theory.md §2: "verify the whole of (15)").

    ``checks`` holds each test with its value, threshold and pass/fail. The
    other fields are the quantities a reader wants to see: the relative
    residual of eq. (15), the eigenvalues of the storage matrix ``P22`` of
    eq. (14) (``V > 0`` iff ``P22 > 0``, since ``T1 = ρI`` is invertible), the
    poles of the error filter ``[[-T2/ρ, -T3/ρ], [I, 0]]`` (PD: ``-T2/ρ``) and
    ``γ·ρ``, the physically meaningful bound (``d = ρ d_τ``, ``u = ρ τ_fb``).
    """

    law: str
    checks: tuple[Check, ...]
    residual: float
    residual_abs: float
    storage_eigenvalues: tuple[float, ...]
    filter_poles: tuple[complex, ...]
    gamma_rho: float
    hj_max_eig: float | None = None  # λmax(E15) for the given Q when Q1 was inflated

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def failures(self) -> tuple[Check, ...]:
        return tuple(c for c in self.checks if not c.passed)

    def check(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def to_dict(self) -> dict:
        return {
            "checks": [c.to_dict() for c in self.checks],
            "filter_poles": [[float(p.real), float(p.imag)] for p in self.filter_poles],
            "gamma_rho": float(self.gamma_rho),
            "hj_max_eig": None if self.hj_max_eig is None else float(self.hj_max_eig),
            "law": self.law,
            "passed": self.passed,
            "residual": float(self.residual),
            "residual_abs": float(self.residual_abs),
            "storage_eigenvalues": [float(v) for v in self.storage_eigenvalues],
        }


def _pi_matrix(law: str, Y, S=None, Zp=None) -> np.ndarray:
    """Π of docs/theory.md §0 (PID, 3n) or §7 (PD, 2n): ``dV/dt = ½ xᵀΠx + (Tx)ᵀ(u + d)``."""
    n = Y.shape[0]
    Z0 = np.zeros((n, n))
    if law == "pd":
        return np.block([[Z0, Y], [Y, Z0]])
    return np.block([[Z0, Y, S], [Y, S + S.T, Zp], [S.T, Zp, Z0]])


def _e15(Q, R, Cbar, gamma, T, Pi) -> tuple[np.ndarray, float]:
    """Left side of eq. (15) and the magnitude of its terms (for a relative residual)."""
    Ri = np.linalg.inv(R)
    CT = Cbar.T + T
    quad = CT.T @ Ri @ CT
    gam = T.T @ T / gamma**2
    E = Pi + Q + gam - quad
    scale = max(1.0, _amax(Q), _amax(quad), _amax(gam), _amax(Pi))
    return E, scale


def _filter_matrix(law: str, a2, a3) -> np.ndarray:
    n = a2.shape[0]
    if law == "pd":
        return -a2
    return np.block([[-a2, -a3], [np.eye(n), np.zeros((n, n))]])


def certify(
    *, law: Law, Q, R, Cbar, gamma: float, rho: float, T2, T3=None, Y, S=None, Zp=None, Q_solved=None
) -> Certificate:
    """Check a design numerically; never raises (see :attr:`Certificate.passed`).

    ``law='pid'``: x = [ė; e; ∫e], ``Q`` 3n×3n, ``C̄`` 3n×n, storage
    ``P22 = [[Y, S], [Sᵀ, Zp]]`` (docs/theory.md §0). ``law='pd'``: x = [ė; e], ``Q``
    2n×2n, ``C̄`` 2n×n, storage ``P22 = Y`` (docs/theory.md §7). ``Q_solved``, if given,
    is the inflated ``Q' = Q + diag(Q1' − Q1, 0, 0)`` that eq. (15) was solved
    for (docs/theory.md §2(c)); the residual is then that of ``Q'`` and the HJ
    inequality ``E15(Q) ≤ 0`` is checked for the given ``Q``.
    """
    Q, R, Cbar = (np.asarray(X, dtype=float) for X in (Q, R, Cbar))
    n = R.shape[0]
    I = np.eye(n)
    T = np.hstack([rho * I, T2] if law == "pd" else [rho * I, T2, T3])
    Pi = _pi_matrix(law, Y, S, Zp)
    P22 = Y if law == "pd" else np.block([[Y, S], [S.T, Zp]])
    checks = []

    Qs = Q if Q_solved is None else np.asarray(Q_solved, dtype=float)
    E, scale = _e15(Qs, R, Cbar, gamma, T, Pi)
    res_abs = _amax(E)
    residual = res_abs / scale
    which = "eq. (15)" if Q_solved is None else "eq. (15) with the inflated Q'"
    if law == "pd":
        which = which.replace("eq. (15)", "the 2n-state analogue of eq. (15)")
    checks.append(_check("eq15_residual", f"residual of {which}, max|E|/scale", residual, "<=", RESIDUAL_TOL))
    hj = None
    if Q_solved is not None:
        E_given, _ = _e15(Q, R, Cbar, gamma, T, Pi)
        hj = float(np.linalg.eigvalsh(_sym(E_given)).max())
        checks.append(
            _check(
                "hj_inequality",
                "HJ inequality E15(Q) <= 0 (docs/theory.md §2(c)), λmax/scale",
                hj / scale,
                "<=",
                RESIDUAL_TOL,
            )
        )

    checks.append(_check("rho_positive", "ρ > 0 (T1 = ρI)", rho, ">", 0.0))
    storage = np.linalg.eigvalsh(_sym(P22))
    checks.append(
        _check(
            "storage_positive",
            f"V > 0 (eq. 14): λmin({'Y' if law == 'pd' else 'P22'})",
            storage.min(),
            ">",
            STRICT_MARGIN * max(1.0, _amax(storage)),
        )
    )
    r_eig = np.linalg.eigvalsh(_sym(R))
    checks.append(_check("R_positive", "R > 0: λmin(R)", r_eig.min(), ">", STRICT_MARGIN * max(1.0, _amax(r_eig))))
    schur = _sym(Q - Cbar @ np.linalg.solve(R, Cbar.T))
    s_eig = np.linalg.eigvalsh(schur)
    checks.append(
        _check("schur_positive", "Q − C̄R⁻¹C̄ᵀ > 0: λmin", s_eig.min(), ">", STRICT_MARGIN * max(1.0, _amax(s_eig)))
    )
    checks.append(_check("gamma_bound", "γ² > λmax(R)", gamma**2, ">", r_eig.max()))
    a2 = T2 / rho
    a3 = np.zeros((n, n)) if law == "pd" else T3 / rho
    poles = np.linalg.eigvals(_filter_matrix(law, a2, a3))
    poles = np.array(sorted(poles, key=lambda p: (round(p.real, 12), round(p.imag, 12))))
    checks.append(
        _check(
            "filter_hurwitz",
            "error filter Hurwitz: max Re(pole)",
            poles.real.max(),
            "<",
            -STRICT_MARGIN * max(1.0, _amax(poles)),
        )
    )
    return Certificate(
        law=law,
        checks=tuple(checks),
        residual=residual,
        residual_abs=res_abs,
        storage_eigenvalues=tuple(float(v) for v in storage),
        filter_poles=tuple(complex(p) for p in poles),
        gamma_rho=float(gamma * rho),
        hj_max_eig=hj,
    )


def sampled_data_check(margin: float) -> Check:
    """The sampled-data check as a certificate row: ``dt_limit/dt > 1`` (``sampling.SampledCheck``)."""
    return _check("sampled_data", "zero-order-hold loop stable at dt: margin dt_limit/dt", margin, ">", 1.0)
