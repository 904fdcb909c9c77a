"""CasADi SX graphs of the functions the generated C exports.

Every law hinfgen emits has the affine form

    tau = M(q) (qdd_r - Ka x) + C(q, qd) (qd - Kv x) + G(q) - Ku x,   x = [ed; e; ei],

with constant n x 3n matrices (``law.law_matrices``). The H-infinity laws are the
factored form of docs/theory.md §4 (paper, section 4), Ka = [A2, A3, 0], Kv = [I, A2, A3]:

    tau = M(q) a_r + C(q, qd) v + G(q) - Ku x,
    a_r = qdd_r - A2 ed - A3 e,   v = qd_r - A2 e - A3 ei,

with the constant matrices A2, A3, Ku of the design (``gains.Design``);
computed torque with a constant PID is Ka = [KD, KP, KI], Kv = Ku = 0. For the
full model, M a_r + C v + G is computed by Newton–Euler with no matrix at all: the
Christoffel C(q, qd) w is the symmetric bilinear form B(qd, w) with B(w, w) = V(q, w)
(the polarisation of the textbook identity
C(q, qd) w = V(q, (qd + w)/2) - V(q, (qd - w)/2)), so one Newton–Euler pass whose
velocity products P(w, w) become P(qd, w/2) + P(w/2, qd) gives M a_r + C v + G
(``kinematics.newton_euler``), on the regrouped base inertial parameters
(``inertia.base_parameters``).

The conditional integration of the step needs the sign of the law's integral column,
``integral_gain``: g_i = d tau_i / d ei_i, the diagonal of d tau / d ei = -(M Ka3 + C(q, qd) Kv3 + Ku3)
(the ei blocks of Ka, Kv, Ku; tau is affine in ei). For the factored law Ka3 = 0, so with a
diagonal A3 = Kv3 (the particular case: A3 = b I, Ku3 = r b I) g_i = -(C_ii(q, qd) A3_ii + Ku3_ii)
= -b (C_ii + r): no longer negative once C_ii < -r. The diagonal of the Christoffel C is
C_ii = Mdot_ii / 2 (N_ii = 0: N of eq. 10 is skew), the same expression as the
diagonal reduction's, so diagonal ei blocks need only M_ii and its directional derivative; full
blocks need row i of C against column i of Kv3: entry i of one Newton–Euler pass with the
polarised velocity Kv3 e_i and the acceleration Ka3 e_i per joint.

The model functions the C also exports (``mass_matrix``, ``coriolis_matrix``, ``gravity``) are
the graphs of ``dynamics.graphs``.
"""

from __future__ import annotations

from fractions import Fraction

import casadi as ca
import numpy as np

from ..dynamics import graphs, inertia
from ..dynamics import kinematics as kin
from ..robot.model import Robot
from ..util import exact


def _const_matvec(matrix: np.ndarray, vector: list) -> list:
    return [kin.dot([float(v) for v in row], vector) for row in matrix]


def _factors_through(ku: np.ndarray, gain: np.ndarray, kv: np.ndarray) -> bool:
    """Whether ``ku`` equals ``gain @ kv`` to 1e-15 relative, entry by entry; the product is
    exact (``exact.py``), so the choice of graph never depends on BLAS."""
    product = exact.matmul(exact.matrix(gain), exact.matrix(kv))
    return all(
        abs(exact.rational(k) - p) <= Fraction(1, 10**15) * abs(p)
        for k_row, p_row in zip(ku, product)
        for k, p in zip(k_row, p_row)
    )


def _friction_compensation(compensation, qdr: list) -> list:
    """F (B qd_r + Tc(sat(qd_r / v_s))) per joint (``compensation.FrictionCompensation``), branch-free:
    with u = |x + 1| - |x - 1| (twice x clamped to [-1, 1]) sat = u (3/4 - u^2/16), and
    Tc(s) = (Tc+ - Tc-)/2 s + (Tc+ + Tc-)/2 |s|."""
    out = []
    for w, viscous, (plus, minus), velocity in zip(
        qdr, compensation.viscous, compensation.coulomb, compensation.velocity
    ):
        f = compensation.fraction
        term = kin.mul(f * viscous, w)
        if plus or minus:
            x = kin.mul(1.0 / velocity, w)
            u = kin.sub(ca.fabs(kin.add(x, 1.0)), ca.fabs(kin.sub(x, 1.0)))  # twice the clamped x
            s = kin.mul(u, kin.sub(0.75, kin.mul(0.0625, kin.mul(u, u))))
            coulomb = kin.add(kin.mul(f * (plus - minus) / 2, s), kin.mul(f * (plus + minus) / 2, ca.fabs(s)))
            term = kin.add(term, coulomb)
        out.append(term)
    return out


def control_law_function(
    robot: Robot, ka: np.ndarray, kv: np.ndarray, ku: np.ndarray, compensation=None
) -> ca.Function:
    """(q, qd, qr, qdr, qddr, ei) -> tau, the affine law above, plus the feed-forward friction
    compensation of the reference velocity when ``compensation`` is given (``compensation.py``)."""
    n = robot.ndof
    symbols = graphs.symbols(n, "q", "qd", "qr", "qdr", "qddr", "ei")
    q, qd, qr, qdr, qddr, ei = (graphs.elements(s) for s in symbols)
    e = [kin.sub(a, b) for a, b in zip(q, qr)]
    ed = [kin.sub(a, b) for a, b in zip(qd, qdr)]
    x = ed + e + ei
    a_ref = [kin.sub(r, k) for r, k in zip(qddr, _const_matvec(ka, x))]
    if np.array_equal(kv[:, :n], np.eye(n)):  # qd - ed = qd_r exactly: skip 2n operations
        v = [kin.sub(r, k) for r, k in zip(qdr, _const_matvec(kv[:, n:], e + ei))]
    else:
        v = [kin.sub(r, k) for r, k in zip(qd, _const_matvec(kv, x))]
    velocity_gain = ku[:, :n]
    if _factors_through(ku, velocity_gain, kv):  # Ku x = K (qd - v), e.g. r s
        feedback = _const_matvec(velocity_gain, [kin.sub(a, b) for a, b in zip(qd, v)])
    else:
        feedback = _const_matvec(ku, x)
    if robot.model_reduction == "full":
        poses = kin.link_poses(robot, q, ca.cos, ca.sin)
        model_part = graphs.christoffel_product(
            robot, poses, inertia.base_parameters(robot), qd, v, a_ref, gravity=True
        )
    else:
        mass, coriolis, grav = graphs.diagonal_model(robot, symbols[0], symbols[1])
        model_part = [
            kin.add(kin.add(kin.mul(m, a), kin.mul(c, w)), g) for m, c, a, w, g in zip(mass, coriolis, a_ref, v, grav)
        ]
    tau = [kin.sub(m, f) for m, f in zip(model_part, feedback)]
    if compensation is not None:
        tau = [kin.add(t, c) for t, c in zip(tau, _friction_compensation(compensation, qdr))]
    return graphs.casadi_function("control_law", symbols, graphs.column(tau))


def _is_diagonal(matrix: np.ndarray) -> bool:
    return not np.any(matrix - np.diag(np.diag(matrix)))


def integral_gain_function(robot: Robot, ka: np.ndarray, kv: np.ndarray, ku: np.ndarray) -> ca.Function:
    """(q, qd) -> g, g_i = d tau_i / d ei_i of the affine law (module docstring)."""
    n = robot.ndof
    q_sym, qd_sym = graphs.symbols(n, "q", "qd")
    ka3, kv3, ku3 = (np.asarray(m, float)[:, 2 * n :] for m in (ka, kv, ku))
    if robot.model_reduction != "full" or (_is_diagonal(ka3) and _is_diagonal(kv3)):
        mass, coriolis, _ = graphs.diagonal_model(robot, q_sym, qd_sym)
        products = [
            kin.add(kin.mul(float(ka3[i, i]), mass[i]), kin.mul(float(kv3[i, i]), coriolis[i])) for i in range(n)
        ]
    else:
        q, qd = graphs.elements(q_sym), graphs.elements(qd_sym)
        poses = kin.link_poses(robot, q, ca.cos, ca.sin)
        links = inertia.base_parameters(robot)
        products = [
            graphs.christoffel_product(
                robot, poses, links, qd, [float(v) for v in kv3[:, i]], [float(v) for v in ka3[:, i]], gravity=False
            )[i]
            for i in range(n)
        ]
    gain = [kin.sub(-float(ku3[i, i]), p) for i, p in enumerate(products)]
    return graphs.casadi_function("integral_gain", [q_sym, qd_sym], graphs.column(gain))
