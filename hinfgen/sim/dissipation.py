"""The H∞ property in continuous time (docs/theory.md §5): the dissipation inequality with the storage V of eq. (14), integral and pointwise.

:func:`run_continuous` is the test set-up of docs/theory.md §5: the generated C law ``<p>_control_law``
evaluated at every RK4 stage (continuous time, no hold), the integral state and the quadratures
inside the RK4; :func:`dissipation` checks ``∫|z|² ≤ γ² ∫|d|² + 2V(x0) − 2V(x(T))`` with the storage
``V = ½ xᵀ Σ(q) x`` of eq. (14), :func:`dissipation_rate` the same pointwise.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

import numpy as np

from ..design.closed_form import particular_design
from ..design.law import storage_matrix
from ..design.pd import pd_design
from ..dynamics import reference
from ..robot.model import Robot
from ..util.errors import HinfgenError
from .plant import make_plant
from .scenario import PAPER_TRANSITION, Scenario, joint_vector


@dataclasses.dataclass(eq=False)
class ContinuousRun:
    """A continuous-time run (law at every RK4 stage) with the quadratures of docs/theory.md §5.

    ``Jxx = ∫ x xᵀ dt`` (3n×3n, x = [ė; e; ∫e]) and ``Jd = ∫ |d_τ|² dt`` are
    integrated inside the RK4; with them ``∫|z|²`` and ``∫|d|²`` follow for any
    ρ (:func:`dissipation`). Samples every ``record_every`` steps are kept for
    the pointwise check.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    ei: np.ndarray
    qdd: np.ndarray
    qr: np.ndarray
    qdr: np.ndarray
    qddr: np.ndarray
    d_tau: np.ndarray
    Jxx: np.ndarray
    Jd: float
    x0: np.ndarray
    xT: np.ndarray
    q0: np.ndarray
    qT: np.ndarray
    wall_time: float


def worst_case_disturbance(design, gamma: float | None = None) -> Callable:
    """``d = γ⁻² T x`` (docs/theory.md §0), i.e. ``d_τ = d/ρ``: the disturbance that makes the inequality tight."""
    d = design if gamma is None else _at_gamma(design, gamma)
    T = np.hstack([d.T1, d.T2, d.T3])
    g2, rho = d.gamma**2, d.rho

    def worst(t, x):
        return (T @ x) / (rho * g2)

    worst.__name__ = f"worst_case_gamma_{d.gamma:g}"
    return worst


def _at_gamma(design, gamma: float):
    w = design.weights
    if design.case != "particular":
        raise HinfgenError("re-evaluating a design at another γ needs the particular case")
    if design.law == "pd":
        return pd_design(design.n, w["w1"], w["w2"], w["wu"], gamma)
    return particular_design(design.n, w["w1"], w["w2"], w["w3"], w["wu"], gamma)


def run_continuous(
    robot: Robot,
    design,
    controller,
    *,
    duration: float,
    h: float = 1e-3,
    disturbance: Callable | None = None,
    initial_error=None,
    q0=None,
    qf=None,
    transition: float = PAPER_TRANSITION,
    backend: str = "casadi",
    record_every: int = 10,
) -> ContinuousRun:
    """Notes §5 set-up: exact model, the generated C law at every RK4 stage, quadratures in the RK4.

    The plant is ``robot`` itself (the controller's model: the test of the
    certificate). ``disturbance(t, x)`` returns ``d_τ`` (x = [ė; e; ∫e]).
    No saturation and no hold: this is the continuous-time law the
    certificate is about (``<p>_control_law``, not ``<p>_step``).
    """
    start = time.perf_counter()
    n = robot.ndof
    plant = make_plant(robot, backend)
    qa, qb = Scenario(qf=qf, q0=q0).reference_postures(n)
    traj = controller.trajectory(qa.astype(controller.dtype), qb.astype(controller.dtype), transition)
    disturbance = disturbance or (lambda t, x: np.zeros(n))
    dtype = controller.dtype

    if dtype == np.float64:
        law = controller.control_law
    else:

        def law(*args):
            return controller.control_law(*(np.ascontiguousarray(v, dtype=dtype) for v in args)).astype(float)

    def stage(t, q, qd, ei):
        qr, qdr, qddr = traj(t)
        e, ed = q - qr, qd - qdr
        x = np.concatenate([ed, e, ei])
        d_tau = np.asarray(disturbance(t, x), dtype=float)
        qdd = plant.accel(q, qd, law(q, qd, qr, qdr, qddr, ei) + d_tau)
        return qdd, e, x[:, None] * x, float(d_tau @ d_tau), (qr, qdr, qddr, x, d_tau)

    steps = int(round(duration / h))
    q = qa + (np.zeros(n) if initial_error is None else joint_vector(initial_error, n, "initial_error"))
    qd, ei = np.zeros(n), np.zeros(n)
    Jxx, Jd = np.zeros((3 * n, 3 * n)), 0.0
    keep = {k: [] for k in ("t", "q", "qd", "ei", "qdd", "qr", "qdr", "qddr", "d_tau")}
    x0 = None
    for k in range(steps + 1):
        t = k * h
        a1, e1, X1, D1, info = stage(t, q, qd, ei)
        if x0 is None:
            x0, q_start = info[3], q.copy()
        if k % record_every == 0 or k == steps:
            for name, value in zip(keep, (t, q, qd, ei, a1, info[0], info[1], info[2], info[4])):
                keep[name].append(np.array(value, dtype=float))
        if k == steps:
            xT = info[3]
            break
        a2, e2, X2, D2, _ = stage(t + h / 2, q + h / 2 * qd, qd + h / 2 * a1, ei + h / 2 * e1)
        a3, e3, X3, D3, _ = stage(t + h / 2, q + h / 2 * (qd + h / 2 * a1), qd + h / 2 * a2, ei + h / 2 * e2)
        a4, e4, X4, D4, _ = stage(t + h, q + h * (qd + h / 2 * a2), qd + h * a3, ei + h * e3)
        q = q + h * qd + h**2 / 6 * (a1 + a2 + a3)
        qd = qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        ei = ei + h / 6 * (e1 + 2 * e2 + 2 * e3 + e4)
        Jxx = Jxx + h / 6 * (X1 + 2 * X2 + 2 * X3 + X4)
        Jd = Jd + h / 6 * (D1 + 2 * D2 + 2 * D3 + D4)
    arrays = {k: np.array(v) for k, v in keep.items()}
    return ContinuousRun(
        **arrays, Jxx=Jxx, Jd=Jd, x0=x0, xT=xT, q0=q_start, qT=q, wall_time=time.perf_counter() - start
    )


def _z_matrix(d) -> np.ndarray:
    """``|z|² = xᵀ Z x`` for ``u = u* = −R⁻¹(C̄ᵀ + T)x = −ρ Ku x`` (docs/theory.md §5).

    ``z = W[x; u]`` with ``WᵀW = [[Q, C̄], [C̄ᵀ, R]]``, so ``|z|² = xᵀQx + 2xᵀC̄u + uᵀRu``
    and ``Z = Q + C̄K + KᵀC̄ᵀ + KᵀRK`` with ``K = −ρ Ku``.
    """
    ku = np.asarray(d.ku)
    Q, R, Cbar = np.asarray(d.Q), np.asarray(d.R), np.asarray(d.Cbar)
    m = Q.shape[0]
    ku = ku[:, :m]
    K = -d.rho * ku  # u = K x
    return Q + Cbar @ K + K.T @ Cbar.T + K.T @ R @ K


def _storage(d, robot: Robot, q, x) -> float:
    Sigma = storage_matrix(d, reference.mass_matrix(robot, q, full=True))
    m = len(x)
    return 0.5 * float(x @ Sigma[:m, :m] @ x)


def dissipation(design, run: ContinuousRun, robot: Robot, gamma: float | None = None) -> dict:
    """The integral check of docs/theory.md §5 at ``γ`` (default: the design's).

    ``∫|z|² ≤ γ² ∫|d|² + 2V(x0) − 2V(x(T))`` with ``d = ρ d_τ``, ``u = −ρ Ku x``
    and ``V = ½ xᵀ Σ(q) x`` (eq. 14, ``storage_matrix``). The law must
    not depend on γ (particular case: it does not), so one run serves every γ.
    Returns the terms, the ``margin`` (right side minus left side, ≥ 0 when
    the inequality holds) and ``ratio = √(∫|z|²/∫|d|²)``.
    """
    d = design if gamma is None else _at_gamma(design, gamma)
    m = d.Q.shape[0]
    z2 = float(np.sum(_z_matrix(d) * run.Jxx[:m, :m]))
    d2 = d.rho**2 * run.Jd
    V0 = _storage(d, robot, run.q0, run.x0[:m])
    VT = _storage(d, robot, run.qT, run.xT[:m])
    rhs = d.gamma**2 * d2 + 2 * V0 - 2 * VT
    return {
        "gamma": d.gamma,
        "rho": d.rho,
        "z2": z2,
        "d2": d2,
        "V0": V0,
        "VT": VT,
        "rhs": rhs,
        "margin": rhs - z2,
        "ratio": math.sqrt(z2 / d2) if d2 > 0 else math.inf,
    }


def dissipation_rate(design, robot: Robot, q, qd, qdd, qr, qdr, qddr, ei, d_tau) -> tuple[float, float]:
    """Pointwise check of docs/theory.md §5: ``D = dV/dt + ½|z|² − ½γ²|d|²`` and the identity ``−½γ²|d − γ⁻²Tx|²``.

    ``dV/dt = xᵀΣẋ + ½xᵀΣ̇x`` from the simulated plant acceleration (``ẋ = [q̈ −
    q̈_r; ė; e]``, ``Σ̇ = TᵀṀT`` with ``Ṁ`` from ``reference``), not from the
    identity. Returns ``(D, identity)``; they agree for the exact model.
    """
    d = design
    e, ed = q - qr, qd - qdr
    x = np.concatenate([ed, e, ei])
    xdot = np.concatenate([qdd - qddr, ed, e])
    T = np.hstack([d.T1, d.T2, d.T3])
    M = reference.mass_matrix(robot, q, full=True)
    Mdot = reference.mass_matrix_derivative(robot, q, qd, full=True)
    Sigma = storage_matrix(d, M)
    m = d.Q.shape[0]
    x, xdot, Sigma = x[:m], xdot[:m], Sigma[:m, :m]
    Sigma_dot = (T.T @ Mdot @ T)[:m, :m]
    Vdot = float(x @ Sigma @ xdot + 0.5 * x @ Sigma_dot @ x)
    dd = d.rho * np.asarray(d_tau, dtype=float)
    z2 = float(x @ _z_matrix(d) @ x)
    D = Vdot + 0.5 * z2 - 0.5 * d.gamma**2 * float(dd @ dd)
    gap = dd - (T[:, :m] @ x) / d.gamma**2
    return D, -0.5 * d.gamma**2 * float(gap @ gap)
