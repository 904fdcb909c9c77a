"""Each condition of the certificate (design/certificate.py) refuses a design that fails it alone.

A design is built that passes every check but one, and the certificate must name exactly that
one, and the refusal must say it: a check made to always pass (or to test the wrong quantity)
fails its test here. Most designs are the paper's Table 2 design with one thing changed and,
where the change touches eq. (15), Q re-solved from eq. (15) so that the residual stays zero:
``Q = (C̄ᵀ+T)ᵀR⁻¹(C̄ᵀ+T) − TᵀT/γ² − Π`` (docs/theory.md §0, §2).

The storage condition V > 0 (eq. 14) and the filter's stability are implied by the others: on
``s = Tx = 0`` eq. (15) reads ``d/dt (zᵀP22 z) = −xᵀ(Q − C̄R⁻¹C̄ᵀ)x`` along the error filter, so a
Hurwitz filter and a positive Schur complement make P22 positive (and a positive P22 makes the
filter Hurwitz). A design failing only V > 0 therefore sits on the edge of the certificate's
strict margins: P22 whose smallest eigenvalue is below the margin while the Schur complement's is
just above it (the construction below, from the Lyapunov equation of the filter). The filter
cannot fail alone even there (the Schur complement fails with it: ``test_filter_hurwitz``). The
margins are this test's own numbers (1e-12 of max(1, |λ|max)).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from hinfgen.design.certificate import certify
from hinfgen.design.closed_form import particular_design
from hinfgen.design.gains import _refuse
from hinfgen.util.errors import HinfgenError

W1, W2, W3, WU = 0.5, 1.0, 3.0, 0.4  # paper Table 2
MARGIN = 1e-12  # the strict-positivity margin the README and docs state, relative to max(1, |λ|max)


@dataclasses.dataclass(frozen=True)
class Inputs:
    """The arguments of ``certify`` (PID law)."""

    Q: np.ndarray
    R: np.ndarray
    Cbar: np.ndarray
    gamma: float
    rho: float
    T2: np.ndarray
    T3: np.ndarray
    Y: np.ndarray
    S: np.ndarray
    Zp: np.ndarray

    def certify(self, **extra):
        return certify(law="pid", **dataclasses.asdict(self), **extra)

    def solved(self, **changes) -> "Inputs":
        """The inputs with ``changes`` and Q re-solved from eq. (15) (module docstring)."""
        new = dataclasses.replace(self, **changes)
        n = new.R.shape[0]
        T = np.hstack([new.rho * np.eye(n), new.T2, new.T3])
        CT = new.Cbar.T + T
        zero = np.zeros((n, n))
        Pi = np.block([[zero, new.Y, new.S], [new.Y, new.S + new.S.T, new.Zp], [new.S.T, new.Zp, zero]])
        Q = CT.T @ np.linalg.solve(new.R, CT) - T.T @ T / new.gamma**2 - Pi
        return dataclasses.replace(new, Q=(Q + Q.T) / 2)


def table2(n: int = 2) -> Inputs:
    d = particular_design(n, W1, W2, W3, WU)
    return Inputs(d.Q, d.R, d.Cbar, d.gamma, d.rho, d.T2, d.T3, d.Y, d.S, d.Zp)


def assert_refused_for(cert, name: str, words: str) -> None:
    assert [c.name for c in cert.failures()] == [name], [str(c) for c in cert.failures()]
    with pytest.raises(HinfgenError, match=words) as refused:
        _refuse(cert, "design")
    assert len(str(refused.value).splitlines()) == 2  # the heading and this one condition


def test_table2_passes_every_check():
    base = table2()
    assert base.certify().passed and base.solved().certify().passed


def test_eq15_residual():
    base = table2()
    assert_refused_for(dataclasses.replace(base, Q=base.Q + 1e-6 * np.eye(6)).certify(), "eq15_residual",
                       r"residual of eq. \(15\)")


def test_hj_inequality():
    """Q' solved, the given Q not below it: E15(Q) = Q − Q' has a positive eigenvalue."""
    base = table2()
    bigger = dataclasses.replace(base, Q=base.Q + 1e-6 * np.eye(6))
    assert_refused_for(bigger.certify(Q_solved=base.Q), "hj_inequality", r"HJ inequality E15\(Q\) <= 0")


def test_rho_positive():
    """T → −T leaves eq. (15) (C̄ = 0), the storage and the filter T2/ρ, T3/ρ as they are."""
    base = table2()
    flipped = dataclasses.replace(base, rho=-base.rho, T2=-base.T2, T3=-base.T3)
    assert_refused_for(flipped.certify(), "rho_positive", r"ρ > 0")


def test_storage_positive():
    """On the edge (module docstring): the filter's poles -1 and -2, L'QL on s = 0 positive but for
    η along the filter's eigenvector of pole -1, so that λmin(P22) ≈ 0.85e-12 < the margin while
    λmin(Q − C̄R⁻¹C̄ᵀ) ≈ 1.13e-12 (4/3 of it, the most a pole allows) passes it; every
    eigenvalue below 1, so both margins are 1e-12 absolute."""
    pole = -1.0
    a2, a3 = 3.0, 2.0  # s² + 3s + 2 = (s + 1)(s + 2)
    rho, r, gamma, eta = 0.2, 0.8, 1.2, 1.7e-12
    F = np.array([[-a2, -a3], [1.0, 0.0]])
    u = np.array([1.0, -pole]) / np.hypot(1.0, pole)  # orthogonal to the eigenvector (pole, 1)
    P22 = scipy.linalg.solve_continuous_lyapunov(F.T, -(0.3 * np.outer(u, u) + eta * np.eye(2)))
    P22 = (P22 + P22.T) / 2
    one = np.ones((1, 1))
    edge = Inputs(np.zeros((3, 3)), r * one, np.zeros((3, 1)), gamma, rho, a2 * rho * one, a3 * rho * one,
                  P22[:1, :1], P22[:1, 1:], P22[1:, 1:]).solved()
    assert 0 < np.linalg.eigvalsh(P22)[0] < MARGIN < np.linalg.eigvalsh(edge.Q)[0] and np.abs(edge.Q).max() < 1
    assert_refused_for(edge.certify(), "storage_positive", r"V > 0 \(eq. 14\)")
    # and clearly off the edge: a P22 that is not positive at all is refused for it too (with the others)
    bad = table2().solved(Y=-np.eye(2))
    assert "storage_positive" in {c.name for c in bad.certify().failures()}


def test_R_positive():
    """R = diag(r, −r) with C̄ᵀ = K T, K = diag(0, −1): then Q − C̄R⁻¹C̄ᵀ = Tᵀ(I + 2K)R⁻¹T − TᵀT/γ² − Π
    is the Table 2 one (the sign of R's second entry and of I + 2K cancel), eq. (15) is re-solved,
    and γ² > λmax(R) = r still holds: only R > 0 fails."""
    base = table2()
    r = base.R[0, 0]
    T = np.hstack([base.rho * np.eye(2), base.T2, base.T3])
    K = np.diag([0.0, -1.0])
    indefinite = base.solved(R=np.diag([r, -r]), Cbar=(K @ T).T)
    assert_refused_for(indefinite.certify(), "R_positive", r"R > 0")


def test_schur_positive():
    """A larger Y keeps P22 positive; Q re-solved loses positivity of Q − C̄R⁻¹C̄ᵀ."""
    base = table2()
    assert_refused_for(base.solved(Y=base.Y + 2.0 * np.eye(2)).certify(), "schur_positive",
                       r"Q − C̄R⁻¹C̄ᵀ > 0")


def test_gamma_bound():
    """γ = w_u (γ² = λmax(R)); C̄ = 3Tᵀ keeps Q − C̄R⁻¹C̄ᵀ positive with A = R⁻¹ − γ⁻² = 0."""
    base = table2()
    n = 2
    T = np.hstack([base.rho * np.eye(n), base.T2, base.T3])
    at_bound = base.solved(gamma=float(np.sqrt(base.R[0, 0])), Cbar=3.0 * T.T)
    assert at_bound.gamma**2 == base.R[0, 0]
    assert_refused_for(at_bound.certify(), "gamma_bound", r"γ² > λmax\(R\)")


def test_filter_hurwitz():
    """T3 slightly negative (s² + a2 s + a3 has a positive root), eq. (15) re-solved, P22 as it was.
    The filter cannot fail alone: with eq. (15), V > 0 and Q − C̄R⁻¹C̄ᵀ > 0, zᵀP22 z would be a
    Lyapunov function of the filter (module docstring); so Q − C̄R⁻¹C̄ᵀ fails with it, and exactly
    these two."""
    base = table2()
    cert = base.solved(T3=-0.01 * base.T3).certify()
    assert [c.name for c in cert.failures()] == ["schur_positive", "filter_hurwitz"]
    with pytest.raises(HinfgenError, match=r"error filter Hurwitz: max Re\(pole\): 0.0149"):
        _refuse(cert, "design")
