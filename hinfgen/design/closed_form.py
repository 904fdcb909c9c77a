"""The particular case in closed form (paper section 4, docs/theory.md §1): ``Q_i = w_i² I``, ``R = w_u² I``, no cross terms.

``a = √(w2² + 2 w1 w3)/w1``, ``b = w3/w1``, ``r = 1/w_u²``; the gains do not depend on γ.
"""

from __future__ import annotations

import numpy as np

from ..util import exact
from ..util.errors import HinfgenError
from .certificate import Law, certify
from .gains import Design, _check_n, _closed_form_rho, _particular_gamma, _positive_scalar, _refuse
from .linalg import _block_diag
from .pd import pd_design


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


def particular_design(
    n: int, w1: float, w2: float, w3: float | None, wu: float, gamma: float | None = None, law: Law = "pid"
) -> Design:
    """Closed-form design for ``Q_i = w_i² I``, ``R = w_u² I``, no cross terms (docs/theory.md §1).

    ``a = √(w2² + 2 w1 w3)/w1``, ``b = w3/w1``, ``r = 1/w_u²``; ``ρ = γ w1 wu/√(γ² − wu²)``,
    ``T2 = aρI``, ``T3 = bρI``, ``S = w1 w3 I``, ``Y = w1² a I``, ``Zp = Z + 2S = w1² ab I``
    (the root ``s2 = s3 = +1``, the only one with ``P22 > 0``). The gains (paper
    section 4) are ``K_D = aM + C + rI``, ``K_P = bM + a(C + rI)``,
    ``K_I = b(C + rI)``, independent of γ. Every γ > w_u is admissible; the
    default γ = √2·w_u is where ``γ·ρ = 2 w1 wu²`` is smallest (docs/theory.md §2).
    Each number is computed exactly from the weights (``exact.py``) and rounded once.
    ``law='pd'`` delegates to :func:`pd_design` (``w3`` must then be ``None``).
    """
    if law == "pd":
        if w3 is not None:
            raise HinfgenError("w3 weights the integral error, which the PD law (docs/theory.md §7) does not have")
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
    return Design(
        law="pid",
        case="particular",
        n=n,
        gamma=gamma,
        rho=rho,
        T1=rho * I,
        T2=T2,
        T3=T3,
        S=S,
        Y=Y,
        Z=exact.to_float(w3x * root - 2 * w1x * w3x) * I,
        Zp=Zp,
        P22=np.block([[Y, S], [S.T, Zp]]),
        a2=a * I,
        a3=b * I,
        ku=ku,
        weights={"form": "particular", "w1": w1, "w2": w2, "w3": w3, "wu": wu},
        certificate=cert,
        Q=Q,
        R=R,
        Cbar=Cbar,
        Q_solved=Q,
        rho_rule="closed-form",
        a=a,
        b=b,
        r=r,
        gamma_note=note,
    )
