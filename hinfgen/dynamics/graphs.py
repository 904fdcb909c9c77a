"""CasADi SX graphs of the model the law is built on: M(q), C(q, q̇) = Ṁ/2 + N (eqs. 9, 10), G(q).

Each is one Newton–Euler pass (``kinematics.newton_euler``) on the regrouped base inertial
parameters (``inertia.base_parameters``): the columns of M are Newton–Euler at rest with unit
accelerations; C(q, q̇) w is the symmetric bilinear form B(q̇, w) with B(w, w) = V(q, w) (the
polarised velocity products of ``christoffel_product``). With the diagonal model reduction (the
paper's section 5) M_ii comes from those columns and C_ii = Ṁ_ii / 2 from its exact directional
derivative (N_ii = 0). The control law of ``codegen.lawgraph`` and the simulated plant use them.
"""

from __future__ import annotations

import casadi as ca

from ..robot.model import Robot
from . import inertia
from . import kinematics as kin


def symbols(n: int, *names: str):
    return [ca.SX.sym(name, n) for name in names]


def elements(vector: ca.SX) -> list:
    return [vector[i] for i in range(vector.shape[0])]


def casadi_function(name: str, inputs: list, output: ca.SX) -> ca.Function:
    """A CasADi function of one output after a final common-subexpression pass (nodes built
    twice, e.g. cos(q) by differentiation, become one)."""
    return ca.Function(name, inputs, [ca.cse(output)])


def column(values: list) -> ca.SX:
    return ca.densify(ca.vertcat(*[ca.SX(v) for v in values]))


def christoffel_product(robot: Robot, poses, links, qd: list, w: list, acceleration: list, gravity: bool) -> list:
    """M acceleration + C(q, qd) w (+ G): one Newton–Euler pass with the bilinear velocity terms
    on the link parameters ``links`` (``inertia.base_parameters``)."""
    return kin.newton_euler(robot, poses, links, (qd, w), acceleration, gravity=gravity)


def _mass_columns(robot: Robot, q: list) -> list[list]:
    """Column j of M(q): Newton–Euler at rest with qdd = e_j and no gravity."""
    n = robot.ndof
    poses = kin.link_poses(robot, q, ca.cos, ca.sin)
    links = inertia.base_parameters(robot)
    return [
        kin.newton_euler(robot, poses, links, None, [1.0 if k == j else 0.0 for k in range(n)], gravity=False)
        for j in range(n)
    ]


def diagonal_model(robot: Robot, q_sym: ca.SX, qd_sym: ca.SX) -> tuple[list, list, list]:
    """Diagonal reduction (paper, section 5): M_ii, C_ii = Mdot_ii / 2 (eq. 9; N_ii = 0) and G."""
    n = robot.ndof
    q = elements(q_sym)
    columns = _mass_columns(robot, q)
    mass = [columns[i][i] for i in range(n)]
    mass_dot = elements(ca.jtimes(column(mass), q_sym, qd_sym))  # sum_k dM_ii/dq_k qd_k
    poses = kin.link_poses(robot, q, ca.cos, ca.sin)
    grav = kin.newton_euler(robot, poses, inertia.base_parameters(robot), None, [0.0] * n, gravity=True)
    return mass, [kin.mul(0.5, md) for md in mass_dot], grav


def mass_matrix_function(robot: Robot) -> ca.Function:
    """q -> M(q), row-major n x n: column j is Newton–Euler at rest with qdd = e_j, no gravity;
    each symmetric pair of entries is one node. The diagonal reduction keeps the diagonal."""
    n = robot.ndof
    (q_sym,) = symbols(n, "q")
    columns = _mass_columns(robot, elements(q_sym))
    keep_all = robot.model_reduction == "full"
    row_major = [columns[max(i, j)][min(i, j)] if keep_all or i == j else 0.0 for i in range(n) for j in range(n)]
    return casadi_function("mass_matrix", [q_sym], column(row_major))


def coriolis_matrix_function(robot: Robot) -> ca.Function:
    """(q, qd) -> C(q, qd) = Mdot/2 + N (eqs. 9, 10), row-major."""
    n = robot.ndof
    q_sym, qd_sym = symbols(n, "q", "qd")
    if robot.model_reduction != "full":
        _, coriolis, _ = diagonal_model(robot, q_sym, qd_sym)
        row_major = [coriolis[i] if i == j else 0.0 for i in range(n) for j in range(n)]
        return casadi_function("coriolis_matrix", [q_sym, qd_sym], column(row_major))
    q, qd = elements(q_sym), elements(qd_sym)
    poses = kin.link_poses(robot, q, ca.cos, ca.sin)
    links = inertia.base_parameters(robot)
    columns = []
    for j in range(n):
        unit = [1.0 if k == j else 0.0 for k in range(n)]
        columns.append(christoffel_product(robot, poses, links, qd, unit, [0.0] * n, gravity=False))
    row_major = [columns[j][i] for i in range(n) for j in range(n)]
    return casadi_function("coriolis_matrix", [q_sym, qd_sym], column(row_major))


def gravity_function(robot: Robot) -> ca.Function:
    """q -> G(q) by one Newton–Euler pass at rest."""
    (q_sym,) = symbols(robot.ndof, "q")
    q = elements(q_sym)
    poses = kin.link_poses(robot, q, ca.cos, ca.sin)
    zeros = [0.0] * robot.ndof
    torque = kin.newton_euler(robot, poses, inertia.base_parameters(robot), None, zeros, gravity=True)
    return casadi_function("gravity", [q_sym], column(torque))
