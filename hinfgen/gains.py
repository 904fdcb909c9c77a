"""Gain synthesis: the certified nonlinear H-infinity PID (and PD) designs.

Equation numbers are the paper's (``/work/shared/paper``); "notes §k" is
``notes/math.md``. Notation: ``x = [ė; e; ∫e]``, ``A = R⁻¹ − γ⁻² I``,
``Rm_ij = Q_ij − T_iᵀ A T_j − C̄_i R⁻¹ T_j − T_iᵀ R⁻¹ C̄_jᵀ − C̄_i R⁻¹ C̄_jᵀ``
(``C̄_i`` the i-th n×n block row of ``C̄``), so that eq. (15) reads
``Π + Rm = 0`` with ``Π = [[0, Y, S], [Y, S + Sᵀ, Zp], [Sᵀ, Zp, 0]]`` and
``Zp = Z + 2S`` (notes §0, §2).

Three designs are provided:

* :func:`particular_design` -- ``Q_i = w_i² I``, ``R = w_u² I``, no cross terms
  (paper section 4, notes §1): closed form ``a = √(w2² + 2 w1 w3)/w1``,
  ``b = w3/w1``, ``r = 1/w_u²``; the gains do not depend on γ.
* :func:`general_design` -- full ``Q`` (3n×3n), ``R`` (n×n), ``C̄`` (3n×n) at a
  given γ, by the *complete* algorithm of notes §2 (the paper's printed one is
  incomplete, notes §3 errata 9-11): the (1,1) block fixes ρ, the (3,3) and
  (2,2) blocks are drift-free quadratic matrix equations solved by completing
  the square, S comes from (1,3), the symmetry of blocks (1,2) and (2,3) fixes
  the orthogonal factors ``U2, U3 ∈ O(n)``, and the root with ``P22 > 0`` and a
  Hurwitz error filter is selected. :func:`min_gamma_design` bisects on γ with
  the inflation rule of notes §2(c).
* :func:`pd_design` -- the Feng-Postlethwaite predecessor without the integral
  term (notes §7), from the 2n-state construction.

Every design is certified numerically (:func:`certify`, the whole of eq. (15),
the storage (14), ``R > 0``, ``Q − C̄R⁻¹C̄ᵀ > 0``, ``γ² > λmax(R)``, the error
filter) and refused with :class:`~hinfgen.errors.HinfgenError` naming the
failed condition and its value.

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
(:func:`gain_matrices`).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Literal

import numpy as np

from . import exact, polish
from .errors import HinfgenError

__all__ = [
    "TABLE2",
    "RESIDUAL_TOL",
    "Check",
    "Certificate",
    "Design",
    "particular_design",
    "pd_design",
    "general_design",
    "min_gamma_design",
    "certify",
    "gain_matrices",
    "control_torque",
    "storage_matrix",
    "particular_matrices",
    "weight_problems",
]

#: The paper's Table 2 weights (RM-10 design).
TABLE2 = {"w1": 0.5, "w2": 1.0, "w3": 3.0, "wu": 0.4}
#: Largest accepted relative residual of eq. (15).
RESIDUAL_TOL = 1e-9
#: Relative tolerance for "Q1 satisfies the (1,1) constraint exactly".
RHO_MATCH_TOL = 1e-10
#: Relative margin for strict positivity tests (eigenvalues, poles).
STRICT_MARGIN = 1e-12
#: Relative tolerance for symmetry of Q and R.
SYMMETRY_TOL = 1e-10

Law = Literal["pid", "pd"]
Case = Literal["particular", "general"]


# ------------------------------------------------------------------ small linear algebra

def _block_diag(*blocks: np.ndarray) -> np.ndarray:
    size = sum(b.shape[0] for b in blocks)
    out = np.zeros((size, size))
    k = 0
    for b in blocks:
        out[k:k + b.shape[0], k:k + b.shape[0]] = b
        k += b.shape[0]
    return out


def _sym(X: np.ndarray) -> np.ndarray:
    return (X + X.T) / 2


def _skew(X: np.ndarray) -> np.ndarray:
    return (X - X.T) / 2


def _sqrtm_psd(X: np.ndarray) -> np.ndarray:
    """Symmetric square root of a symmetric PSD matrix (eigh; negatives clipped)."""
    w, V = np.linalg.eigh(_sym(X))
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def _inv_sqrtm_pd(X: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(_sym(X))
    return (V / np.sqrt(w)) @ V.T


def _expm_skew(K: np.ndarray) -> np.ndarray:
    """``expm(K)`` of a real skew matrix via the Hermitian eigendecomposition of iK."""
    w, V = np.linalg.eigh(1j * K)
    return ((V * np.exp(-1j * w)) @ V.conj().T).real


def _sqrt_divided_differences(w: np.ndarray) -> np.ndarray:
    """Daleckii-Krein matrix of f(w) = √max(w, 0): d f(D) = V (F ∘ VᵀdDV) Vᵀ."""
    f = np.sqrt(np.clip(w, 0.0, None))
    wi, wj = w[:, None], w[None, :]
    both = (wi > 0) & (wj > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        F = np.where(both, 1.0 / (f[:, None] + f[None, :]), (f[:, None] - f[None, :]) / (wi - wj))
    F[~np.isfinite(F)] = 0.0
    return F


def _skew_stack(X: np.ndarray) -> np.ndarray:
    return (X - np.swapaxes(X, -1, -2)) / 2


def _skew_basis(n: int) -> np.ndarray:
    """The (p, n, n) stack ``e_i e_jᵀ − e_j e_iᵀ``, i < j (row-major), p = n(n−1)/2."""
    iu = np.triu_indices(n, 1)
    B = np.zeros((len(iu[0]), n, n))
    for k, (i, j) in enumerate(zip(*iu)):
        B[k, i, j], B[k, j, i] = 1.0, -1.0
    return B


def _skew_from_params(theta: np.ndarray, n: int) -> np.ndarray:
    K = np.zeros((n, n))
    K[np.triu_indices(n, 1)] = theta
    return K - K.T


def _amax(X) -> float:
    X = np.asarray(X)
    return float(np.max(np.abs(X))) if X.size else 0.0


def _frozen(X) -> np.ndarray | None:
    if X is None:
        return None
    X = np.array(X, dtype=float)
    X.setflags(write=False)
    return X


def _fmt(v: float) -> str:
    return f"{v:.6g}"


# ------------------------------------------------------------------ certificate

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
        return {"description": self.description, "name": self.name, "passed": bool(self.passed),
                "relation": self.relation, "threshold": float(self.threshold), "value": float(self.value)}

    def __str__(self) -> str:
        return f"{self.description}: {_fmt(self.value)} (required {self.relation} {_fmt(self.threshold)})"


def _check(name: str, description: str, value: float, relation: str, threshold: float) -> Check:
    value, threshold = float(value), float(threshold)
    ok = {"<": value < threshold, "<=": value <= threshold,
          ">": value > threshold, ">=": value >= threshold}[relation]
    return Check(name, description, value, relation, threshold, bool(ok and math.isfinite(value)))


@dataclasses.dataclass(frozen=True)
class Certificate:
    """Every quantity checked for a design (notes §2: "verify the whole of (15)").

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
    """Π of notes §0 (PID, 3n) or §7 (PD, 2n): ``dV/dt = ½ xᵀΠx + (Tx)ᵀ(u + d)``."""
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


def certify(*, law: Law, Q, R, Cbar, gamma: float, rho: float, T2, T3=None, Y, S=None, Zp=None,
            Q_solved=None) -> Certificate:
    """Check a design numerically; never raises (see :attr:`Certificate.passed`).

    ``law='pid'``: x = [ė; e; ∫e], ``Q`` 3n×3n, ``C̄`` 3n×n, storage
    ``P22 = [[Y, S], [Sᵀ, Zp]]`` (notes §0). ``law='pd'``: x = [ė; e], ``Q``
    2n×2n, ``C̄`` 2n×n, storage ``P22 = Y`` (notes §7). ``Q_solved``, if given,
    is the inflated ``Q' = Q + diag(Q1' − Q1, 0, 0)`` that eq. (15) was solved
    for (notes §2(c)); the residual is then that of ``Q'`` and the HJ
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
    checks.append(_check("eq15_residual", f"residual of {which}, max|E|/scale", residual, "<=",
                         RESIDUAL_TOL))
    hj = None
    if Q_solved is not None:
        E_given, _ = _e15(Q, R, Cbar, gamma, T, Pi)
        hj = float(np.linalg.eigvalsh(_sym(E_given)).max())
        checks.append(_check("hj_inequality", "HJ inequality E15(Q) <= 0 (notes §2(c)), λmax/scale",
                             hj / scale, "<=", RESIDUAL_TOL))

    checks.append(_check("rho_positive", "ρ > 0 (T1 = ρI)", rho, ">", 0.0))
    storage = np.linalg.eigvalsh(_sym(P22))
    checks.append(_check("storage_positive", f"V > 0 (eq. 14): λmin({'Y' if law == 'pd' else 'P22'})",
                         storage.min(), ">",
                         STRICT_MARGIN * max(1.0, _amax(storage))))
    r_eig = np.linalg.eigvalsh(_sym(R))
    checks.append(_check("R_positive", "R > 0: λmin(R)", r_eig.min(), ">",
                         STRICT_MARGIN * max(1.0, _amax(r_eig))))
    schur = _sym(Q - Cbar @ np.linalg.solve(R, Cbar.T))
    s_eig = np.linalg.eigvalsh(schur)
    checks.append(_check("schur_positive", "Q − C̄R⁻¹C̄ᵀ > 0: λmin", s_eig.min(), ">",
                         STRICT_MARGIN * max(1.0, _amax(s_eig))))
    checks.append(_check("gamma_bound", "γ² > λmax(R)", gamma**2, ">", r_eig.max()))
    a2 = T2 / rho
    a3 = np.zeros((n, n)) if law == "pd" else T3 / rho
    poles = np.linalg.eigvals(_filter_matrix(law, a2, a3))
    poles = np.array(sorted(poles, key=lambda p: (round(p.real, 12), round(p.imag, 12))))
    checks.append(_check("filter_hurwitz", "error filter Hurwitz: max Re(pole)", poles.real.max(), "<",
                         -STRICT_MARGIN * max(1.0, _amax(poles))))
    return Certificate(law=law, checks=tuple(checks), residual=residual, residual_abs=res_abs,
                       storage_eigenvalues=tuple(float(v) for v in storage),
                       filter_poles=tuple(complex(p) for p in poles),
                       gamma_rho=float(gamma * rho), hj_max_eig=hj)


# ------------------------------------------------------------------ the design object

@dataclasses.dataclass(frozen=True, eq=False)
class Design:
    """A certified design. Matrices are read-only NumPy arrays.

    ``T1 = ρI``, ``T2``, ``T3`` (n×n; ``T3 = 0`` for the PD law) form ``T`` of
    eq. (11); ``Y``, ``S``, ``Z`` are the matrices of eq. (14)/(15) with
    ``Zp = Z + 2S`` (notes §2; ``S``, ``Z``, ``Zp`` are ``None`` for PD) and
    ``P22`` the storage matrix. ``a2``, ``a3``, ``ku`` are the code-generation
    contract (module docstring). ``a``, ``b``, ``r`` are the particular-case
    scalars (``None`` in the general case). ``rho_rule`` says how ρ was fixed:
    ``'closed-form'`` (notes §1), ``'exact'`` (the (1,1) block holds as an
    equality) or ``'inflated'`` (notes §2(c); ``Q_solved`` is then ``Q'``).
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
        for name in ("T1", "T2", "T3", "S", "Y", "Z", "Zp", "P22", "a2", "a3", "ku", "Q", "R", "Cbar",
                     "Q_solved"):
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


# ------------------------------------------------------------------ validation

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
            out.append((name, f"must be {shape[0]}×{shape[1]} for n = {n} joints, got "
                              f"{'×'.join(map(str, X.shape)) or 'a scalar'}"))
        elif not np.all(np.isfinite(X)):
            out.append((name, "has non-finite entries"))
    if out:
        return out
    for name, X in (("Q", Q), ("R", R)):
        asym = _amax(X - X.T)
        if asym > SYMMETRY_TOL * max(1.0, _amax(X)):
            i, j = np.unravel_index(np.argmax(np.abs(X - X.T)), X.shape)
            out.append((f"{name}[{i}][{j}]", f"{name} is not symmetric: {name}[{i}][{j}] = {X[i, j]:.6g} but "
                                             f"{name}[{j}][{i}] = {X[j, i]:.6g}"))
    if out:
        return out
    # the same margin as the certificate (STRICT_MARGIN relative to the largest eigenvalue)
    r_eig = np.linalg.eigvalsh(_sym(R))
    r_min = float(r_eig.min())
    if r_min <= STRICT_MARGIN * max(1.0, _amax(r_eig)):
        out.append(("R", f"must be positive definite (R > 0), smallest eigenvalue {r_min:.6g}"
                         + (" (numerically singular)" if r_min > 0 else "")))
        return out
    schur = _sym(Q) - Cbar @ np.linalg.solve(_sym(R), Cbar.T)
    s_eig = np.linalg.eigvalsh(_sym(schur))
    s_min = float(s_eig.min())
    if s_min <= STRICT_MARGIN * max(1.0, _amax(s_eig)):
        field = "Q" if not np.any(Cbar) else "Q, Cbar"
        what = "Q" if not np.any(Cbar) else "Q − Cbar R⁻¹ Cbarᵀ"
        out.append((field, f"{what} must be positive definite (WᵀW > 0, paper section 2), "
                           f"smallest eigenvalue {s_min:.6g}" + (" (numerically singular)" if s_min > 0 else "")))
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
        raise HinfgenError(f"γ must satisfy γ² > {label} (paper eq. (4), notes §2): γ = {_fmt(gamma)}, "
                           f"γ² = {_fmt(gamma**2)}, {label} = {_fmt(lam)}, so γ must exceed "
                           f"{_fmt(math.sqrt(lam))}")


# ------------------------------------------------------------------ particular case (notes §1)

def particular_matrices(n: int, w1: float, w2: float, w3: float, wu: float):
    """``(Q, R, C̄)`` of the particular case: ``diag(w1²I, w2²I, w3²I)``, ``wu²I``, 0."""
    I = np.eye(n)
    Q = _block_diag(w1**2 * I, w2**2 * I, w3**2 * I)
    return Q, wu**2 * I, np.zeros((3 * n, n))


def _contract_from_T(rho, T2, T3, R, Cbar):
    """``a2 = T2/ρ``, ``a3 = T3/ρ``, ``ku = R⁻¹(C̄ᵀ + T)/ρ`` (module docstring)."""
    n = R.shape[0]
    T = np.hstack([rho * np.eye(n), T2, T3])
    return T2 / rho, T3 / rho, np.linalg.solve(R, Cbar.T + T) / rho


def particular_design(n: int, w1: float, w2: float, w3: float | None, wu: float,
                      gamma: float | None = None, law: Law = "pid") -> Design:
    """Closed-form design for ``Q_i = w_i² I``, ``R = w_u² I``, no cross terms (notes §1).

    ``a = √(w2² + 2 w1 w3)/w1``, ``b = w3/w1``, ``r = 1/w_u²``; ``ρ = γ w1 wu/√(γ² − wu²)``,
    ``T2 = aρI``, ``T3 = bρI``, ``S = w1 w3 I``, ``Y = w1² a I``, ``Zp = Z + 2S = w1² ab I``
    (the root ``s2 = s3 = +1``, the only one with ``P22 > 0``). The gains (paper
    section 4) are ``K_D = aM + C + rI``, ``K_P = bM + a(C + rI)``,
    ``K_I = b(C + rI)``, independent of γ. Every γ > w_u is admissible; the
    default γ = √2·w_u is where ``γ·ρ = 2 w1 wu²`` is smallest (notes §2).
    Each number is computed exactly from the weights (``exact.py``) and rounded once.
    ``law='pd'`` delegates to :func:`pd_design` (``w3`` must then be ``None``).
    """
    if law == "pd":
        if w3 is not None:
            raise HinfgenError("w3 weights the integral error, which the PD law (notes §7) does not have")
        return pd_design(n, w1, w2, wu, gamma)
    if law != "pid":
        raise HinfgenError(f"law must be 'pid' or 'pd', got {law!r}")
    n = _check_n(n)
    w1, w2, w3, wu = (_positive_scalar(k, v) for k, v in (("w1", w1), ("w2", w2), ("w3", w3), ("wu", wu)))
    gamma, note = _particular_gamma(gamma, wu)
    w1x, w2x, w3x, wux = (exact.rational(w) for w in (w1, w2, w3, wu))
    rho_x = _closed_form_rho(w1, wu, gamma)
    root = exact.sqrt(w2x**2 + 2 * w1x * w3x)
    a_x, b_x, r_x = root / w1x, w3x / w1x, 1 / wux**2
    rho, a, b, r = (exact.to_float(v) for v in (rho_x, a_x, b_x, r_x))
    I = np.eye(n)
    T2, T3 = exact.to_float(a_x * rho_x) * I, exact.to_float(b_x * rho_x) * I
    S, Y, Zp = (exact.to_float(v) * I for v in (w1x * w3x, w1x * root, w3x * root))
    Q, R, Cbar = particular_matrices(n, w1, w2, w3, wu)
    cert = certify(law="pid", Q=Q, R=R, Cbar=Cbar, gamma=gamma, rho=rho, T2=T2, T3=T3, Y=Y, S=S, Zp=Zp)
    _refuse(cert, "design")
    ku = np.hstack([exact.to_float(v) * I for v in (r_x, r_x * a_x, r_x * b_x)])
    return Design(law="pid", case="particular", n=n, gamma=gamma, rho=rho, T1=rho * I, T2=T2, T3=T3,
                  S=S, Y=Y, Z=exact.to_float(w3x * root - 2 * w1x * w3x) * I, Zp=Zp,
                  P22=np.block([[Y, S], [S.T, Zp]]), a2=a * I, a3=b * I, ku=ku, weights={"form": "particular", "w1": w1, "w2": w2, "w3": w3, "wu": wu},
                  certificate=cert, Q=Q, R=R, Cbar=Cbar, Q_solved=Q, rho_rule="closed-form",
                  a=a, b=b, r=r, gamma_note=note)


def _closed_form_rho(w1, wu, gamma):
    """``ρ = w1/√(1/w_u² − 1/γ²)`` (notes §1), exact before its one rounding (``exact.py``)."""
    return exact.rational(w1) / exact.sqrt(1 / exact.rational(wu) ** 2 - 1 / exact.rational(gamma) ** 2)


def _particular_gamma(gamma, wu):
    if gamma is None:
        return exact.to_float(exact.sqrt(2) * exact.rational(wu)), "default √2·w_u: γ·ρ is smallest there, notes §2"
    gamma = _positive_scalar("gamma", gamma)
    if not gamma > wu:
        raise HinfgenError(f"γ must exceed w_u (γ² > λmax(R) = w_u², notes §1): γ = {_fmt(gamma)}, "
                           f"w_u = {_fmt(wu)}")
    return gamma, ""


def pd_design(n: int, w1: float, w2: float, wu: float, gamma: float | None = None) -> Design:
    """The Feng-Postlethwaite predecessor without integral term (notes §7).

    2n-state construction: ``x = [ė; e]``, ``T = [ρI, T2]``, ``Π = [[0, Y], [Y, 0]]``,
    ``Q = diag(w1²I, w2²I)``, ``R = wu²I``. ``ρ`` as in the PID case,
    ``T2 = ρ (w2/w1) I``, ``Y = w1 w2 I``; gains ``K_D = (w2/w1)M + C + rI``,
    ``K_P = (w2/w1)(C + rI)``, ``K_I = 0`` (contract: ``a2 = (w2/w1)I``,
    ``a3 = 0``, ``ku = r[I, (w2/w1)I, 0]``). Predicted steady-state error under
    a constant torque disturbance: ``e_ss = wu² (w1/w2) d_τ``.
    """
    n = _check_n(n)
    w1, w2, wu = (_positive_scalar(k, v) for k, v in (("w1", w1), ("w2", w2), ("wu", wu)))
    gamma, note = _particular_gamma(gamma, wu)
    w1x, w2x, wux = (exact.rational(w) for w in (w1, w2, wu))
    rho_x = _closed_form_rho(w1, wu, gamma)
    a_x, r_x = w2x / w1x, 1 / wux**2
    rho, a, r = (exact.to_float(v) for v in (rho_x, a_x, r_x))
    I, Z0 = np.eye(n), np.zeros((n, n))
    T2 = exact.to_float(a_x * rho_x) * I
    Y = exact.to_float(w1x * w2x) * I
    Q2 = _block_diag(w1**2 * I, w2**2 * I)
    R = wu**2 * I
    Cbar2 = np.zeros((2 * n, n))
    cert = certify(law="pd", Q=Q2, R=R, Cbar=Cbar2, gamma=gamma, rho=rho, T2=T2, Y=Y)
    _refuse(cert, "PD design")
    return Design(law="pd", case="particular", n=n, gamma=gamma, rho=rho, T1=rho * I, T2=T2, T3=Z0,
                  S=None, Y=Y, Z=None, Zp=None, P22=Y, a2=a * I, a3=Z0,
                  ku=np.hstack([r * I, exact.to_float(r_x * a_x) * I, Z0]),
                  weights={"form": "particular", "w1": w1, "w2": w2, "wu": wu},
                  certificate=cert, Q=Q2, R=R, Cbar=Cbar2, Q_solved=Q2, rho_rule="closed-form",
                  a=a, b=0.0, r=r, gamma_note=note)


# ------------------------------------------------------------------ general case (notes §2)

def _rho_inflated(Q1, A, B1, D1) -> float:
    """Smallest ρ > 0 with ``Q1'(ρ) = ρ²A + ρB1 + D1 ≥ Q1`` (notes §2(c)).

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
    """``(Q1, A, B1, D1)`` of the (1,1) block, ``Q1'(ρ) = ρ²A + ρB1 + D1`` (notes §2, step 1)."""
    n = R.shape[0]
    Ri = np.linalg.inv(R)
    C1 = Cbar[:n]
    return Q[:n, :n], _sym(Ri - np.eye(n) / gamma**2), _sym(C1 @ Ri + Ri @ C1.T), _sym(C1 @ Ri @ C1.T)


def rho_min(Q, R, Cbar, gamma: float) -> float:
    """ρ of the inflation rule at γ (the smallest with ``Q1'(ρ) ≥ Q1``, notes §2(c)); needs γ² > λmax(R)."""
    return _rho_inflated(*_block11(Q, R, Cbar, gamma))


class _PidSolver:
    """Blocks of eq. (15) for fixed ``Q``, ``R``, ``C̄``, γ, ρ (notes §2 steps 1-5)."""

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
        blk = lambda i, j: Q[i * n:(i + 1) * n, j * n:(j + 1) * n]  # noqa: E731
        self.Q12, self.Q13, self.Q23 = blk(0, 1), blk(0, 2), blk(1, 2)
        C1, C2, C3 = Cbar[:n], Cbar[n:2 * n], Cbar[2 * n:]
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
        J2 = np.concatenate([_skew_stack(dR12)[:, iu[0], iu[1]], _skew_stack(dR23)[:, iu[0], iu[1]],
                             np.zeros((basis.shape[0], n))], axis=1)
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
        J3 = np.concatenate([_skew_stack(dR12)[:, iu[0], iu[1]], _skew_stack(dR23)[:, iu[0], iu[1]], dw],
                            axis=1)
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
    """Least squares over O(n)×O(n) for skew(Rm12) = skew(Rm23) = 0 (notes §2 step 5).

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
            plan.append((_reflection(n, s2) @ _expm_skew(_skew_from_params(K2, n)),
                         _reflection(n, s3) @ _expm_skew(_skew_from_params(K3, n))))

    for U2, U3 in plan:
        stats["solves"] += 1
        U2, U3, res = _lm_orthogonal(solver, U2, U3, basis)
        if _amax(res) > 1e-11:
            continue
        stats["exact"] += 1
        T2, T3, S, w, Rm12, Rm23 = solver.blocks(U2, U3)
        if any(_amax(T2 - r["T2"]) <= 1e-7 * max(1.0, _amax(T2)) and
               _amax(T3 - r["T3"]) <= 1e-7 * max(1.0, _amax(T3)) for r in roots):
            continue
        Y, Zp = -_sym(Rm12), -_sym(Rm23)
        P22 = np.block([[Y, S], [S.T, Zp]])
        rho = solver.rho
        poles = np.linalg.eigvals(_filter_matrix("pid", T2 / rho, T3 / rho))
        p_min = float(np.linalg.eigvalsh(_sym(P22)).min())
        comp = (int(round(np.linalg.det(U2))), int(round(np.linalg.det(U3))))
        root = {"T2": T2, "T3": T3, "S": S, "Y": Y, "Zp": Zp, "P22": P22, "D2_min": float(w.min()),
                "P22_min": p_min, "max_re": float(poles.real.max()), "start": (U2, U3),
                "component": comp}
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
                f"Q1 = (ρI + C̄1)R⁻¹(ρI + C̄1)ᵀ − (ρ/γ)²I for some ρ > 0 (notes §2, step 1), and the best "
                f"ρ = {_fmt(rho)} (the smallest with Q1'(ρ) ≥ Q1) leaves max|Q1'(ρ) − Q1| = {mismatch:.3g}. "
                f"Choose Q1 from that formula, or use --inflate (solve with Q1 raised to Q1'(ρ), "
                f"certifying the HJ inequality) or --min-gamma")
        Q_solved = Q
        rule = "exact"
    solver = _PidSolver(Q_solved, R, Cbar, gamma, rho)
    roots, stats = _solve_symmetry(solver, starts=starts, exhaustive=exhaustive, warm=warm)
    admissible = [r for r in roots if r["admissible"]]
    if not admissible:
        if not roots:
            raise HinfgenError(
                f"design refused at γ = {_fmt(gamma)}: the symmetry conditions on blocks (1,2) and (2,3) "
                f"of eq. (15) (notes §2, step 5) have no solution with D̃2 ≥ 0 found from "
                f"{stats['solves']} starts over O(n)×O(n)")
        best = max(roots, key=lambda r: min(r["P22_min"], -r["max_re"]))
        raise HinfgenError(
            f"design refused at γ = {_fmt(gamma)}: none of the {len(roots)} roots of eq. (15) found has "
            f"V > 0 and a Hurwitz error filter (notes §2); the best has λmin(P22) = {best['P22_min']:.6g} "
            f"(required > 0) and max Re(filter pole) = {best['max_re']:.6g} (required < 0)")
    root = admissible[0]
    info = {"roots_found": len(roots), "admissible_roots": len(admissible), "solves": stats["solves"],
            "starts_per_component": starts, "exhaustive": exhaustive,
            "rho_mismatch": mismatch, "component": list(root["component"])}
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
    return {"form": "general", "Q_eigenvalues": [exact.to_float(v) for v in exact.eigenvalue_range(Q)],
            "R_eigenvalues": [exact.to_float(v) for v in exact.eigenvalue_range(R)], "Cbar_max_abs": _amax(Cbar)}


def _refined(Q, R, Cbar, core, root):
    """The selected root at 50 digits, rounded once (``polish.py``): the same design on every machine."""
    rho, Q_solved, values = polish.refine(Q, R, Cbar, core["gamma"], core["rho"], core["rule"] == "inflated",
                                          root["T2"], root["T3"])
    P22 = np.block([[values["Y"], values["S"]], [values["S"].T, values["Zp"]]])
    return dict(core, rho=rho, Q_solved=Q_solved), dict(root, P22=P22, **values)


def _general_from_core(Q, R, Cbar, core, root, gamma_search=None) -> Design:
    n = R.shape[0]
    gamma, rho = core["gamma"], core["rho"]
    T2, T3, S, Y, Zp = root["T2"], root["T3"], root["S"], root["Y"], root["Zp"]
    inflated = core["rule"] == "inflated"
    cert = certify(law="pid", Q=Q, R=R, Cbar=Cbar, gamma=gamma, rho=rho, T2=T2, T3=T3, Y=Y, S=S, Zp=Zp,
                   Q_solved=core["Q_solved"] if inflated else None)
    _refuse(cert, f"design at γ = {_fmt(gamma)}")
    # refined designs (``_refined``) carry their contract; the bisection's trial designs compute it
    a2, a3, ku = (root["a2"], root["a3"], root["ku"]) if "ku" in root else _contract_from_T(rho, T2, T3, R, Cbar)
    return Design(law="pid", case="general", n=n, gamma=gamma, rho=rho, T1=rho * np.eye(n), T2=T2,
                  T3=T3, S=S, Y=Y, Z=Zp - 2 * S, Zp=Zp, P22=root["P22"], a2=a2, a3=a3, ku=ku,
                  weights=_general_summary(Q, R, Cbar), certificate=cert, Q=Q, R=R, Cbar=Cbar,
                  Q_solved=core["Q_solved"], rho_rule=core["rule"], solver=core["info"],
                  gamma_search=gamma_search)


def general_design(Q, R, Cbar=None, gamma: float = None, *, inflate: bool = False, starts: int = 3) -> Design:
    """The complete general algorithm of notes §2 at a given γ.

    1. (1,1) block: ``Q1 = (ρI + C̄1)R⁻¹(ρI + C̄1)ᵀ − (ρ/γ)²I`` is a constraint
       on the weights that fixes ρ (refused if no ρ > 0 satisfies it, unless
       ``inflate``: then ρ is the smallest with ``Q1'(ρ) ≥ Q1`` and (15) is
       solved for ``Q' = Q + diag(Q1' − Q1, 0, 0)``, which certifies the HJ
       inequality ``E15(Q) ≤ 0``, notes §2(c)).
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


def min_gamma_design(Q, R, Cbar=None, tol: float = 1e-4, gamma_hi: float | None = None, *,
                     starts: int = 3, progress: Callable[[str], None] | None = None) -> Design:
    """Smallest certified γ by bisection on ``(√λmax(R), γ_hi]`` (notes §2(c)).

    At each γ, ρ is chosen by the inflation rule and eq. (15) is solved for the
    inflated ``Q'``; γ is admissible when a root with ``P22 > 0`` and a Hurwitz
    filter exists and the certificate passes. Bisection assumes admissibility
    is closed upward (notes §2(a) shows it for fixed T; in general it is
    [NOT verified]). ``tol`` is absolute on γ; the returned design is at the
    upper end of the final bracket, with ``gamma_search`` recording the
    bracket, the tolerance and the evaluations. Without ``gamma_hi`` the upper
    end is found by doubling from ``2·√λmax(R)``. Note that as γ approaches
    √λmax(R), ρ grows without bound; ``γ·ρ`` (the physical bound) is reported.
    """
    Q, R, Cbar = _validated(Q, R, Cbar)
    tol = _positive_scalar("tol", tol)
    lo = math.sqrt(float(np.linalg.eigvalsh(R).max()))
    say = progress or (lambda msg: None)
    evaluations = []

    def attempt(g, warm=None):
        try:
            core, root = _general_core(Q, R, Cbar, g, inflate=True, starts=starts, exhaustive=False,
                                       warm=warm)
            d = _general_from_core(Q, R, Cbar, core, root)
        except HinfgenError as err:
            evaluations.append({"gamma": g, "certified": False, "reason": str(err).splitlines()[0]})
            return None, None
        evaluations.append({"gamma": g, "certified": True, "rho": d.rho, "gamma_rho": d.gamma_rho})
        return d, root["start"]

    if gamma_hi is not None:
        hi = _positive_scalar("gamma_hi", gamma_hi)
        if hi <= lo:
            raise HinfgenError(f"gamma_hi = {_fmt(hi)} must exceed √λmax(R) = {_fmt(lo)}")
        best, warm = attempt(hi)
        if best is None:
            raise HinfgenError(f"no certified design at gamma_hi = {_fmt(hi)}: {evaluations[-1]['reason']}")
    else:
        # doubling from 2·√λmax(R); the last uncertified γ becomes the lower end
        hi, best = 2 * lo, None
        for _ in range(40):
            best, warm = attempt(hi)
            if best is not None:
                break
            lo, hi = hi, hi * 2
        if best is None:
            raise HinfgenError(f"no certified γ up to {_fmt(hi)}: {evaluations[-1]['reason']}")
    bound = math.sqrt(float(np.linalg.eigvalsh(R).max()))
    steps = max(0, math.ceil(math.log2(max((hi - lo) / tol, 1.0))))
    k = 0
    while hi - lo > tol:
        k += 1
        mid = (lo + hi) / 2
        d, start = attempt(mid, warm)
        if d is None:
            lo = mid
        else:
            hi, best, warm = mid, d, start
        say(f"min-gamma: step {k}/{steps}: γ ∈ ({lo:.6g}, {hi:.6g}], γ·ρ = {best.gamma_rho:.6g} at γ = {hi:.6g}")
    # final design at hi with the full multi-start search (unique root selection)
    core, root = _general_core(Q, R, Cbar, hi, inflate=True, starts=starts, exhaustive=True, warm=warm)
    search = {"lower": lo, "upper": hi, "tol": tol, "bound": bound, "iterations": k,
              "evaluations": evaluations}
    return _general_from_core(Q, R, Cbar, *_refined(Q, R, Cbar, core, root), gamma_search=search)


# ------------------------------------------------------------------ using a design

def gain_matrices(design: Design, M, C):
    """``(K_D, K_P, K_I)`` of paper section 4 at one state (M = M(q), C = C(q, q̇)).

    ``K_D = (1/ρ)(M T2 + C T1 + R⁻¹(C̄1ᵀ + T1)) = M a2 + C + ku_D``,
    ``K_P = M a3 + C a2 + ku_P``, ``K_I = C a3 + ku_I``, with the columns of
    ``ku = [ku_D, ku_P, ku_I]``.
    """
    M, C = np.asarray(M, dtype=float), np.asarray(C, dtype=float)
    n = design.n
    ku = design.ku
    KD = M @ design.a2 + C + ku[:, :n]
    KP = M @ design.a3 + C @ design.a2 + ku[:, n:2 * n]
    KI = C @ design.a3 + ku[:, 2 * n:]
    return KD, KP, KI


def control_torque(design: Design, M, C, G, q, qd, qr, qdr, qddr, ei):
    """The factored control law (the code-generation contract).

    ``tau = M (q̈_r − a2 ė − a3 e) + C (q̇_r − a2 e − a3 ∫e) + G − ku x``,
    ``x = [ė; e; ∫e]``, ``e = q − q_r``, ``ė = q̇ − q̇_r``, ``ei = ∫e``.
    """
    q, qd, qr, qdr, qddr, ei, G = (np.asarray(v, dtype=float) for v in (q, qd, qr, qdr, qddr, ei, G))
    M, C = np.asarray(M, dtype=float), np.asarray(C, dtype=float)
    e, ed = q - qr, qd - qdr
    x = np.concatenate([ed, e, ei])
    a2, a3 = design.a2, design.a3
    return M @ (qddr - a2 @ ed - a3 @ e) + C @ (qdr - a2 @ e - a3 @ ei) + G - design.ku @ x


def storage_matrix(design: Design, M) -> np.ndarray:
    """The matrix Σ(q) of ``V = ½ xᵀ Σ x`` (eq. (14), notes §0), x = [ė; e; ∫e].

    ``Σ = TᵀMT + diag(0, P22)`` (3n×3n); for the PD law the ∫e rows/columns
    are zero.
    """
    M = np.asarray(M, dtype=float)
    n = design.n
    T = np.hstack([design.T1, design.T2, design.T3])
    Sigma = T.T @ M @ T
    k = design.P22.shape[0]
    Sigma[n:n + k, n:n + k] += design.P22
    return Sigma
