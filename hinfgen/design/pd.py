"""The Feng-Postlethwaite H∞ PD, the predecessor without the integral term (docs/theory.md §7), from the 2n-state construction."""

from __future__ import annotations

import numpy as np

from ..util import exact
from .certificate import certify
from .gains import Design, _check_n, _closed_form_rho, _particular_gamma, _positive_scalar, _refuse
from .linalg import _block_diag


def pd_design(n: int, w1: float, w2: float, wu: float, gamma: float | None = None) -> Design:
    """The Feng-Postlethwaite predecessor without integral term (docs/theory.md §7).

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
    return Design(
        law="pd",
        case="particular",
        n=n,
        gamma=gamma,
        rho=rho,
        T1=rho * I,
        T2=T2,
        T3=Z0,
        S=None,
        Y=Y,
        Z=None,
        Zp=None,
        P22=Y,
        a2=a * I,
        a3=Z0,
        ku=np.hstack([r * I, exact.to_float(r_x * a_x) * I, Z0]),
        weights={"form": "particular", "w1": w1, "w2": w2, "wu": wu},
        certificate=cert,
        Q=Q2,
        R=R,
        Cbar=Cbar2,
        Q_solved=Q2,
        rho_rule="closed-form",
        a=a,
        b=0.0,
        r=r,
        gamma_note=note,
    )
