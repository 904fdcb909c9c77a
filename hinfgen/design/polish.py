"""A general design refined to 50 digits and rounded once (the same gains on every machine).

The general algorithm (``general.py``, docs/theory.md §2) finds ρ with LAPACK and the root
``(T2, T3)`` of eq. (15) with Levenberg-Marquardt on NumPy: its last digits
depend on the BLAS kernel. The exact ρ* and the exact root do not, so this
module computes them to ``exact.DIGITS`` digits (mpmath, ``exact.py``) from the
floating-point ones and rounds each number once:

* ρ* (docs/theory.md §2(c)) is the smallest ρ with ``L(ρ) = ρ²A + ρB1 + D1 − Q1 ≥ 0``;
  it is bracketed around the float ρ and bisected with a Cholesky test
  (robust to repeated eigenvalues), and the design uses the smallest double
  ``≥ ρ*``, so that ``Q1'(ρ) ≥ Q1`` holds exactly;
* the root solves the 2n² equations of eq. (15) that remain once S, Y and Zp
  are eliminated: ``Rm33 = 0``, ``Rm22 − Rm13 − Rm13ᵀ = 0`` (upper triangles)
  and ``skew(Rm12) = skew(Rm23) = 0`` (docs/theory.md §2 steps 2-5). Newton's method
  evaluates them at 50 digits; its Jacobian (central differences of the
  quadratic map in double) only sets the speed of convergence, not the limit;
* S, Y, Zp and the contract ``a2 = T2/ρ``, ``a3 = T3/ρ``, ``ku = R⁻¹(C̄ᵀ + T)/ρ``
  follow at 50 digits, with R⁻¹ exact (``exact.inverse``).

A number whose refined value lies within 10^-40 (relative) of a point halfway between
two doubles would round differently for different starting points; the design is then
refused rather than made machine dependent.
"""

from __future__ import annotations

import copy

import numpy as np

from ..util import exact
from ..util.errors import HinfgenError

#: Newton stops when the residual of eq. (15), relative to its scale, is below this.
RESIDUAL = 1e-45
#: Relative distance from a rounding boundary below which a refined number is refused.
TIE_MARGIN = 1e-40
MAX_NEWTON = 30


def _mp_array(values) -> np.ndarray:
    """Floats (read as the decimals they print as, ``exact.rational``) as an object array of mpf."""
    values = np.asarray(values, dtype=float)
    return np.array([exact.mp_value(v) for v in values.ravel()], dtype=object).reshape(values.shape)


def _from_float(values) -> np.ndarray:
    """The exact binary values of floats as mpf (for Newton corrections)."""
    ctx = exact.mp_context()
    values = np.asarray(values, dtype=float)
    return np.array([ctx.mpf(float(v)) for v in values.ravel()], dtype=object).reshape(values.shape)


def _rounded(value, what: str) -> float:
    ctx = exact.mp_context()
    x = ctx.mpf(value)
    out = float(x)
    if x != 0 and not float(x * (1 + ctx.mpf(TIE_MARGIN))) == out == float(x * (1 - ctx.mpf(TIE_MARGIN))):
        raise HinfgenError(
            f"the general design cannot be rounded reproducibly: {what} = {ctx.nstr(x, 45)} lies "
            "within 1e-40 of halfway between two doubles; change a weight in its last digit"
        )
    return out


def _rounded_array(values: np.ndarray, what: str) -> np.ndarray:
    return np.array([_rounded(v, what) for v in values.ravel()], dtype=float).reshape(values.shape)


def _positive_definite(L: np.ndarray) -> bool:
    """Cholesky at 50 digits: whether the symmetric ``L`` is positive definite."""
    ctx = exact.mp_context()
    n = L.shape[0]
    low = np.zeros((n, n), dtype=object)
    for j in range(n):
        d = L[j, j] - sum((low[j, k] ** 2 for k in range(j)), ctx.mpf(0))
        if d <= 0:
            return False
        low[j, j] = ctx.sqrt(d)
        for i in range(j + 1, n):
            low[i, j] = (L[i, j] - sum((low[i, k] * low[j, k] for k in range(j)), ctx.mpf(0))) / low[j, j]
    return True


class _Problem:
    """Eq. (15) at 50 digits for fixed Q, R, C̄, γ (docs/theory.md §2; ``certificate`` module docstring)."""

    def __init__(self, Q, R, Cbar, gamma):
        ctx = exact.mp_context()
        n = R.shape[0]
        self.n = n
        self.Q = _mp_array(Q)
        self.Ri = np.array([[exact.mp_value(v) for v in row] for row in exact.inverse(exact.matrix(R))], dtype=object)
        self.C = _mp_array(Cbar)
        eye = np.array([[ctx.mpf(int(i == j)) for j in range(n)] for i in range(n)], dtype=object)
        self.eye = eye
        self.A = self.Ri - eye / exact.mp_value(gamma) ** 2
        C1 = self.C[:n]
        C1Ri = C1 @ self.Ri
        self.B1 = C1Ri + C1Ri.T
        self.D1 = C1Ri @ C1.T

    def in_double(self) -> "_Problem":
        """The same equations in double (for Newton's Jacobian only)."""
        twin = copy.copy(self)
        for name in ("Q", "Ri", "C", "eye", "A", "B1", "D1"):
            setattr(twin, name, np.array(getattr(self, name), dtype=float))
        return twin

    def block(self, X, i, j):
        n = self.n
        return X[i * n : (i + 1) * n, j * n : (j + 1) * n]

    def inflation(self, rho) -> np.ndarray:
        """``L(ρ) = ρ²A + ρB1 + D1 − Q1``."""
        return rho * rho * self.A + rho * self.B1 + self.D1 - self.block(self.Q, 0, 0)

    def rho_star(self, rho_float: float) -> float:
        """The smallest double ≥ ρ*, from the float ρ of ``general._rho_inflated``."""
        ctx = exact.mp_context()
        lo = hi = ctx.mpf(rho_float)
        step = ctx.mpf(2) ** -40
        for _ in range(200):
            if self._pd(hi):
                break
            hi, step = hi * (1 + step), step * 2
        else:
            raise HinfgenError("the general design: no ρ with Q1'(ρ) ≥ Q1 near the computed one (docs/theory.md §2(c))")
        step = ctx.mpf(2) ** -40
        for _ in range(200):
            if not self._pd(lo):
                break
            lo, step = lo * (1 - min(step, ctx.mpf(0.5))), step * 2
        else:
            raise HinfgenError("the general design: Q1'(ρ) ≥ Q1 for every ρ tried (docs/theory.md §2(c))")
        while hi - lo > hi * ctx.mpf(10) ** -(exact.DIGITS - 2):
            mid = (lo + hi) / 2
            lo, hi = (lo, mid) if self._pd(mid) else (mid, hi)
        up_hi, up_lo = _round_up(hi), _round_up(lo)
        if up_hi != up_lo:
            raise HinfgenError(
                f"the general design cannot be rounded reproducibly: ρ* = {ctx.nstr(hi, 45)} lies "
                "within 1e-48 of a double; change a weight in its last digit"
            )
        return up_hi

    def _pd(self, rho) -> bool:
        return _positive_definite(self.inflation(rho))

    def solved_weights(self, rho, inflated: bool) -> np.ndarray:
        """Q' = Q with Q1 raised to Q1'(ρ) (docs/theory.md §2(c)), or Q."""
        Q = self.Q.copy()
        if inflated:
            n = self.n
            Q[:n, :n] = self.inflation(rho) + self.block(self.Q, 0, 0)
        return Q

    def remainder(self, Q, rho, T2, T3):
        """The blocks Rm_ij of eq. (15) (module docstring of ``certificate``) as a function (i, j) -> n×n."""
        n = self.n
        T = [rho * self.eye, T2, T3]
        C = [self.C[k * n : (k + 1) * n] for k in range(3)]

        def rm(i, j):
            return (
                self.block(Q, i, j)
                - T[i].T @ self.A @ T[j]
                - C[i] @ self.Ri @ T[j]
                - T[i].T @ self.Ri @ C[j].T
                - C[i] @ self.Ri @ C[j].T
            )

        return rm

    def equations(self, Q, rho, T2, T3) -> np.ndarray:
        rm = self.remainder(Q, rho, T2, T3)
        n = self.n
        upper, strict = np.triu_indices(n), np.triu_indices(n, 1)
        r13 = rm(0, 2)
        e22 = rm(1, 1) - r13 - r13.T
        r12, r23 = rm(0, 1), rm(1, 2)
        return np.concatenate([rm(2, 2)[upper], e22[upper], (r12 - r12.T)[strict], (r23 - r23.T)[strict]])


def _round_up(x) -> float:
    """The smallest double ≥ x."""
    out = float(x)
    return out if out >= x else float(np.nextafter(out, np.inf))


def refine(Q, R, Cbar, gamma: float, rho: float, inflated: bool, T2, T3):
    """(ρ, Q', T2, T3, S, Y, Zp, a2, a3, ku): the design at ρ* rounded up and the root of eq. (15)
    nearest to ``(T2, T3)``, all rounded once from 50 digits."""
    problem = _Problem(Q, R, Cbar, gamma)
    n = problem.n
    rho = problem.rho_star(rho)
    rho_mp = exact.mp_context().mpf(rho)
    Q_mp = problem.solved_weights(rho_mp, inflated)
    Q_float = np.array([[float(v) for v in row] for row in Q_mp], dtype=float)
    x = np.concatenate([np.ravel(T2), np.ravel(T3)]).astype(float)
    x_mp = _from_float(x)
    twin = problem.in_double()

    def split(v):
        return v[: n * n].reshape(n, n), v[n * n :].reshape(n, n)

    def residual(v, weights, r):
        return (problem if v.dtype == object else twin).equations(weights, r, *split(v))

    scale = max(
        1.0,
        float(np.max(np.abs(Q_float))),
        float(np.max(np.abs(x))) ** 2 * float(np.max(np.abs(np.array(problem.A, dtype=float)))),
    )
    h = 1e-4 * max(1.0, float(np.max(np.abs(x))))
    jacobian = np.column_stack(
        [(residual(x + h * e, Q_float, rho) - residual(x - h * e, Q_float, rho)) / (2 * h) for e in np.eye(x.size)]
    )
    for _ in range(MAX_NEWTON):
        f = residual(x_mp, Q_mp, rho_mp)
        size = max(abs(v) for v in f) / scale
        if size <= RESIDUAL:
            break
        try:
            delta = np.linalg.solve(jacobian, np.array([float(v) for v in f]))
        except np.linalg.LinAlgError:
            delta = None
        if delta is None or not np.all(np.isfinite(delta)):
            raise HinfgenError(
                "the general design cannot be refined: the root of eq. (15) is degenerate "
                "(singular Newton system for T2, T3)"
            )
        x_mp = x_mp - _from_float(delta)
    else:
        raise HinfgenError(
            f"the general design cannot be refined to {exact.DIGITS} digits: Newton's method "
            f"stalled at a relative residual {float(size):.3g} of eq. (15)"
        )
    T2_mp, T3_mp = split(x_mp)
    rm = problem.remainder(Q_mp, rho_mp, T2_mp, T3_mp)
    S = -rm(0, 2)
    Y, Zp = -(rm(0, 1) + rm(0, 1).T) / 2, -(rm(1, 2) + rm(1, 2).T) / 2
    T = np.hstack([rho_mp * problem.eye, T2_mp, T3_mp])
    ku = problem.Ri @ (problem.C.T + T) / rho_mp
    names = {"T2": T2_mp, "T3": T3_mp, "S": S, "Y": Y, "Zp": Zp, "a2": T2_mp / rho_mp, "a3": T3_mp / rho_mp, "ku": ku}
    out = {name: _rounded_array(value, name) for name, value in names.items()}
    return rho, Q_float, out
