"""The design object the syntheses return (gains ``a2``, ``a3``, ``ku`` of the factored law, certificate) and their shared input checks.

Equation numbers are the paper's; "docs/theory.md §k" is the project's theory document.
Three syntheses make a :class:`Design`: ``closed_form.particular_design`` (paper section 4,
docs/theory.md §1), ``general.general_design`` (section 3, the complete algorithm of docs/theory.md §2; with
``search.min_gamma_design`` bisecting on γ) and ``pd.pd_design`` (the Feng-Postlethwaite
predecessor, docs/theory.md §7). Every design is certified (``certificate.certify``) and refused with
:class:`~hinfgen.util.errors.HinfgenError` naming the failed condition and its value.
``synthesis.synthesise`` is the one place that picks among them for a robot and a sample time
(default weights, γ searches) and adds the sampled-data check (``sampling``).

The contract with code generation
---------------------------------
Every :class:`Design` carries constant matrices ``a2`` (n×n), ``a3`` (n×n) and
``ku`` (n×3n) such that the control law is ::

    tau = M(q) (qdd_r − a2 ė − a3 e) + C(q,qd) (qd_r − a2 e − a3 ∫e) + G(q) − ku x

with ``x = [ė; e; ∫e]``. With ``T1 = ρI`` this is exactly the paper's
section-4 law ``τ* = M q̈_r + V + G − (1/ρ)(M [T2 T3 0] + C T + R⁻¹(C̄ᵀ + T)) x``
(``V = C q̇`` and ``C q̇ − C ė = C q̇_r``): ``a2 = T2/ρ``, ``a3 = T3/ρ``,
``ku = R⁻¹(C̄ᵀ + T)/ρ``. The section-4 gains are then
``K_D = M a2 + C + ku_D``, ``K_P = M a3 + C a2 + ku_P``, ``K_I = C a3 + ku_I``
(``law.gain_matrices``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..util import exact
from ..util.errors import HinfgenError
from .certificate import STRICT_MARGIN, Certificate
from .linalg import _amax, _fmt, _frozen, _sym

#: The paper's Table 2 weights (RM-10 design).
TABLE2 = {"w1": 0.5, "w2": 1.0, "w3": 3.0, "wu": 0.4}


#: Relative tolerance for symmetry of Q and R.
SYMMETRY_TOL = 1e-10


@dataclasses.dataclass(frozen=True, eq=False)
class Design:
    """A certified design. Matrices are read-only NumPy arrays.

    ``T1 = ρI``, ``T2``, ``T3`` (n×n; ``T3 = 0`` for the PD law) form ``T`` of
    eq. (11); ``Y``, ``S``, ``Z`` are the matrices of eq. (14)/(15) with
    ``Zp = Z + 2S`` (docs/theory.md §2; ``S``, ``Z``, ``Zp`` are ``None`` for PD) and
    ``P22`` the storage matrix. ``a2``, ``a3``, ``ku`` are the code-generation
    contract (module docstring). ``a``, ``b``, ``r`` are the particular-case
    scalars (``None`` in the general case). ``rho_rule`` says how ρ was fixed:
    ``'closed-form'`` (docs/theory.md §1), ``'exact'`` (the (1,1) block holds as an
    equality) or ``'inflated'`` (docs/theory.md §2(c); ``Q_solved`` is then ``Q'``).
    """

    law: str
    case: str
    n: int
    gamma: float
    rho: float
    T1: np.ndarray
    T2: np.ndarray
    T3: np.ndarray
    S: np.ndarray | None
    Y: np.ndarray
    Z: np.ndarray | None
    Zp: np.ndarray | None
    P22: np.ndarray
    a2: np.ndarray
    a3: np.ndarray
    ku: np.ndarray
    weights: dict
    certificate: Certificate
    Q: np.ndarray
    R: np.ndarray
    Cbar: np.ndarray
    Q_solved: np.ndarray
    rho_rule: str
    a: float | None = None
    b: float | None = None
    r: float | None = None
    gamma_note: str = ""
    solver: dict = dataclasses.field(default_factory=dict)
    gamma_search: dict | None = None

    def __post_init__(self):
        for name in ("T1", "T2", "T3", "S", "Y", "Z", "Zp", "P22", "a2", "a3", "ku", "Q", "R", "Cbar", "Q_solved"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    @property
    def gamma_rho(self) -> float:
        return self.gamma * self.rho

    def to_dict(self) -> dict:
        """JSON-serialisable content, keys sorted at every level."""

        def conv(v):
            if isinstance(v, np.ndarray):
                return v.tolist()
            if isinstance(v, (np.floating, np.integer)):
                return v.item()
            if isinstance(v, dict):
                return {k: conv(v[k]) for k in sorted(v)}
            if isinstance(v, (list, tuple)):
                return [conv(x) for x in v]
            return v

        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["certificate"] = self.certificate.to_dict()
        out["gamma_rho"] = self.gamma_rho
        return conv(out)


def _positive_scalar(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise HinfgenError(f"{name} must be a positive number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise HinfgenError(f"{name} must be a positive number, got {_fmt(v)}")
    return v


def _check_n(n) -> int:
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise HinfgenError(f"n (number of joints) must be a positive integer, got {n!r}")
    return int(n)


def weight_problems(Q, R, Cbar, n: int | None = None, blocks: int = 3) -> list[tuple[str, str]]:
    """What is wrong with a full weight set, as ``(field, message)`` pairs.

    Sizes (``Q`` blocks·n square, ``R`` n×n, ``C̄`` blocks·n × n), finiteness,
    symmetry of ``Q`` and ``R``, ``R > 0`` and ``Q − C̄R⁻¹C̄ᵀ > 0`` (paper
    section 2, i.e. ``WᵀW > 0``). Used by :func:`general_design` and by the
    weights-file reader (which adds the line).
    """
    out = []
    Q, R, Cbar = (np.asarray(X, dtype=float) for X in (Q, R, Cbar))
    if R.ndim != 2 or R.shape[0] != R.shape[1]:
        return [("R", f"must be a square n×n matrix, got shape {R.shape}")]
    if n is None:
        n = R.shape[0]
    m = blocks * n
    for name, X, shape in (("R", R, (n, n)), ("Q", Q, (m, m)), ("Cbar", Cbar, (m, n))):
        if X.shape != shape:
            out.append(
                (
                    name,
                    f"must be {shape[0]}×{shape[1]} for n = {n} joints, got "
                    f"{'×'.join(map(str, X.shape)) or 'a scalar'}",
                )
            )
        elif not np.all(np.isfinite(X)):
            out.append((name, "has non-finite entries"))
    if out:
        return out
    for name, X in (("Q", Q), ("R", R)):
        asym = _amax(X - X.T)
        if asym > SYMMETRY_TOL * max(1.0, _amax(X)):
            i, j = np.unravel_index(np.argmax(np.abs(X - X.T)), X.shape)
            out.append(
                (
                    f"{name}[{i}][{j}]",
                    f"{name} is not symmetric: {name}[{i}][{j}] = {X[i, j]:.6g} but {name}[{j}][{i}] = {X[j, i]:.6g}",
                )
            )
    if out:
        return out
    # the same margin as the certificate (STRICT_MARGIN relative to the largest eigenvalue)
    r_eig = np.linalg.eigvalsh(_sym(R))
    r_min = float(r_eig.min())
    if r_min <= STRICT_MARGIN * max(1.0, _amax(r_eig)):
        out.append(
            (
                "R",
                f"must be positive definite (R > 0), smallest eigenvalue {r_min:.6g}"
                + (" (numerically singular)" if r_min > 0 else ""),
            )
        )
        return out
    schur = _sym(Q) - Cbar @ np.linalg.solve(_sym(R), Cbar.T)
    s_eig = np.linalg.eigvalsh(_sym(schur))
    s_min = float(s_eig.min())
    if s_min <= STRICT_MARGIN * max(1.0, _amax(s_eig)):
        field = "Q" if not np.any(Cbar) else "Q, Cbar"
        what = "Q" if not np.any(Cbar) else "Q − Cbar R⁻¹ Cbarᵀ"
        out.append(
            (
                field,
                f"{what} must be positive definite (WᵀW > 0, paper section 2), "
                f"smallest eigenvalue {s_min:.6g}" + (" (numerically singular)" if s_min > 0 else ""),
            )
        )
    return out


def _raise_problems(problems: list[tuple[str, str]]) -> None:
    if problems:
        raise HinfgenError("; ".join(f"{f}: {m}" for f, m in problems))


def _refuse(cert: Certificate, what: str) -> None:
    if not cert.passed:
        lines = [f"{what} refused: the certificate fails"]
        lines += [f"  {c}" for c in cert.failures()]
        raise HinfgenError("\n".join(lines))


def _gamma_vs_R(gamma: float, R: np.ndarray, label: str = "λmax(R)") -> None:
    lam = float(np.linalg.eigvalsh(_sym(R)).max())
    if not gamma**2 > lam:
        raise HinfgenError(
            f"γ must satisfy γ² > {label} (paper eq. (4), docs/theory.md §2): γ = {_fmt(gamma)}, "
            f"γ² = {_fmt(gamma**2)}, {label} = {_fmt(lam)}, so γ must exceed "
            f"{_fmt(math.sqrt(lam))}"
        )


def _closed_form_rho(w1, wu, gamma):
    """``ρ = w1/√(1/w_u² − 1/γ²)`` (docs/theory.md §1), exact before its one rounding (``exact.py``)."""
    return exact.rational(w1) / exact.sqrt(1 / exact.rational(wu) ** 2 - 1 / exact.rational(gamma) ** 2)


def _particular_gamma(gamma, wu):
    if gamma is None:
        return exact.to_float(
            exact.sqrt(2) * exact.rational(wu)
        ), "default √2·w_u: γ·ρ is smallest there, docs/theory.md §2"
    gamma = _positive_scalar("gamma", gamma)
    if not gamma > wu:
        raise HinfgenError(
            f"γ must exceed w_u (γ² > λmax(R) = w_u², docs/theory.md §1): γ = {_fmt(gamma)}, w_u = {_fmt(wu)}"
        )
    return gamma, ""
