"""CasADi SX graphs of the functions the generated C exports.

The control law is emitted in its factored form (notes §4, section 4 of the paper):

    tau = M(q) a_r + C(q, qd) v + G(q) - Ku x,
    a_r = qdd_r - A2 ed - A3 e,   v = qd_r - A2 e - A3 ei,   x = [ed; e; ei],

with the constant matrices A2, A3, Ku of the design (``gains.Design``). For the
full model, M a_r + C v + G is computed with two Newton–Euler passes and no
matrix at all: the Christoffel C(q, qd) w is the symmetric bilinear form B(qd, w)
with B(w, w) = V(q, w), so

    M a_r + C(q, qd) v + G = NE(q, (qd + v)/2, a_r, g) - NE(q, (qd - v)/2, 0, 0).

The same identity gives the columns of C for ``coriolis_matrix``. With the
diagonal model reduction the explicit diagonal M and C of ``dynamics`` are used.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from . import kinematics as kin
from .dynamics import derive
from .model import Robot


def _symbols(n: int, *names: str):
    return [ca.SX.sym(name, n) for name in names]


def _elements(vector: ca.SX) -> list:
    return [vector[i] for i in range(vector.shape[0])]


def _const_matvec(matrix: np.ndarray, vector: list) -> list:
    return [kin.dot([float(v) for v in row], vector) for row in matrix]


def _column(values: list) -> ca.SX:
    return ca.densify(ca.vertcat(*[ca.SX(v) for v in values]))


def _christoffel_product(robot: Robot, poses, qd: list, w: list, acceleration: list, gravity: bool) -> list:
    """M acceleration + C(q, qd) w (+ G) by two Newton–Euler passes (exact for the Christoffel C)."""
    plus = [kin.mul(0.5, kin.add(a, b)) for a, b in zip(qd, w)]
    minus = [kin.mul(0.5, kin.sub(a, b)) for a, b in zip(qd, w)]
    first = kin.newton_euler(robot, poses, plus, acceleration, gravity=gravity)
    second = kin.newton_euler(robot, poses, minus, [0.0] * robot.ndof, gravity=False)
    return [kin.sub(a, b) for a, b in zip(first, second)]


def control_law_function(robot: Robot, a2: np.ndarray, a3: np.ndarray, ku: np.ndarray) -> ca.Function:
    """(q, qd, qr, qdr, qddr, ei) -> tau, the factored law above."""
    n = robot.ndof
    symbols = _symbols(n, "q", "qd", "qr", "qdr", "qddr", "ei")
    q, qd, qr, qdr, qddr, ei = (_elements(s) for s in symbols)
    e = [kin.sub(a, b) for a, b in zip(q, qr)]
    ed = [kin.sub(a, b) for a, b in zip(qd, qdr)]
    a2_ed, a3_e = _const_matvec(a2, ed), _const_matvec(a3, e)
    a2_e, a3_ei = _const_matvec(a2, e), _const_matvec(a3, ei)
    a_ref = [kin.sub(kin.sub(r, x), y) for r, x, y in zip(qddr, a2_ed, a3_e)]
    v = [kin.sub(kin.sub(r, x), y) for r, x, y in zip(qdr, a2_e, a3_ei)]
    feedback = _const_matvec(ku, ed + e + ei)
    if robot.model_reduction == "full":
        poses = kin.link_poses(robot, q, ca.cos, ca.sin)
        model_part = _christoffel_product(robot, poses, qd, v, a_ref, gravity=True)
    else:
        dyn = derive(robot, "casadi")
        M, C, G = (ca.substitute(x, ca.vertcat(dyn.q, dyn.qd), ca.vertcat(symbols[0], symbols[1]))
                   for x in (dyn.M, dyn.C, dyn.G))
        model_part = _elements(ca.mtimes(M, _column(a_ref)) + ca.mtimes(C, _column(v)) + G)
    tau = [kin.sub(m, f) for m, f in zip(model_part, feedback)]
    return ca.Function("control_law", symbols, [_column(tau)])


def mass_matrix_function(robot: Robot) -> ca.Function:
    """q -> M(q), row-major n x n (symmetric entries are one node)."""
    dyn = derive(robot, "casadi")
    return ca.Function("mass_matrix", [dyn.q], [ca.reshape(dyn.M.T, -1, 1)])


def coriolis_matrix_function(robot: Robot) -> ca.Function:
    """(q, qd) -> C(q, qd) = Mdot/2 + N (eqs. 9, 10), row-major."""
    n = robot.ndof
    if robot.model_reduction != "full":
        dyn = derive(robot, "casadi")
        return ca.Function("coriolis_matrix", [dyn.q, dyn.qd], [ca.reshape(dyn.C.T, -1, 1)])
    q_sym, qd_sym = _symbols(n, "q", "qd")
    q, qd = _elements(q_sym), _elements(qd_sym)
    poses = kin.link_poses(robot, q, ca.cos, ca.sin)
    columns = []
    for j in range(n):
        unit = [1.0 if k == j else 0.0 for k in range(n)]
        columns.append(_christoffel_product(robot, poses, qd, unit, [0.0] * n, gravity=False))
    row_major = [columns[j][i] for i in range(n) for j in range(n)]
    return ca.Function("coriolis_matrix", [q_sym, qd_sym], [_column(row_major)])


def gravity_function(robot: Robot) -> ca.Function:
    """q -> G(q) by one Newton–Euler pass at rest."""
    (q_sym,) = _symbols(robot.ndof, "q")
    q = _elements(q_sym)
    poses = kin.link_poses(robot, q, ca.cos, ca.sin)
    zeros = [0.0] * robot.ndof
    return ca.Function("gravity", [q_sym], [_column(kin.newton_euler(robot, poses, zeros, zeros, gravity=True))])
