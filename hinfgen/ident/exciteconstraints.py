"""The excitation's constraints for SLSQP (docs/theory.md §8): the limits at the instants of one
period and of the ramp-in, the nominal model's torques, and the start at rest.

Each is a ``scipy.optimize`` dict (``fun`` >= 0 or = 0, with its Jacobian). Positions, velocities
and accelerations are affine in the coefficients (``excitemaps``); the torques
Y(q, q̇, q̈) phi of the nominal model are not, and their Jacobian is CasADi's.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .excitemaps import StateMaps, rest_matrix
from .regressor import Regressor, standard_parameters


def _both_sides(matrix: np.ndarray, offset: np.ndarray, bound: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|matrix x + offset| <= bound as ``A x + b >= 0``."""
    return np.vstack([-matrix, matrix]), np.concatenate([bound - offset, bound + offset])


def limit_constraint(maps: StateMaps, ramp: StateMaps, limits, keep: float) -> dict:
    """Position, velocity and acceleration within ``keep`` times the limits, along the period and
    the ramp-in (positions of the ramp lie between the start and the excitation's)."""
    points, lo, hi = maps.points, limits.position[:, 0], limits.position[:, 1]
    span, centre = keep * (hi - lo) / 2, (hi + lo) / 2
    blocks = [_both_sides(maps.q, -np.tile(centre, points), np.tile(span, points))]
    for m, n_points in ((maps, points), (ramp, ramp.points)):
        zero = np.zeros(n_points * len(lo))
        velocity, acceleration = (
            np.tile(keep * limits.velocity, n_points),
            np.tile(keep * limits.acceleration, n_points),
        )
        blocks.append(_both_sides(m.qd, zero if m.offset_qd is None else m.offset_qd, velocity))
        blocks.append(_both_sides(m.qdd, zero if m.offset_qdd is None else m.offset_qdd, acceleration))
    matrix = np.vstack([a for a, _ in blocks])
    offset = np.concatenate([b for _, b in blocks])
    return {"type": "ineq", "fun": lambda x: matrix @ x + offset, "jac": lambda x: matrix}


def torque_constraint(reg: Regressor, robot, maps: StateMaps, torque_limit: np.ndarray, keep: float) -> dict:
    """|tau| within ``keep`` times the torque limits, tau of the nominal model (links through
    CasADi, armature and viscous friction linear, Coulomb at its larger side)."""
    n, points, nx = reg.ndof, maps.points, maps.q.shape[1]
    phi = standard_parameters(robot)
    q_s, qd_s, qdd_s = (ca.SX.sym(k, n) for k in ("q", "qd", "qdd"))
    tau_s = ca.mtimes(reg.function(q_s, qd_s, qdd_s), ca.DM(phi[: 10 * n]))
    value_map = ca.Function("torque", [q_s, qd_s, qdd_s], [tau_s]).map(points, "serial")
    jacobian_map = ca.Function(
        "torque_jacobian", [q_s, qd_s, qdd_s], [ca.jacobian(tau_s, ca.vertcat(q_s, qd_s, qdd_s))]
    ).map(points, "serial")
    stacked = np.stack([m.reshape(points, n, nx) for m in (maps.q, maps.qd, maps.qdd)], axis=2)  # (k, i, kind, x)
    drive_phi = phi[10 * n :].reshape(n, 4)
    drive_rows = (
        maps.qdd * np.tile(drive_phi[:, 0], points)[:, None] + maps.qd * np.tile(drive_phi[:, 1], points)[:, None]
    )
    bound = np.tile(keep * torque_limit - np.maximum(drive_phi[:, 2], -drive_phi[:, 3]), points)

    def states(x):
        return [(m @ x).reshape(points, n).T for m in (maps.q, maps.qd, maps.qdd)]

    def torque(x):
        return np.asarray(value_map(*states(x))).T.reshape(-1) + drive_rows @ x

    def jacobian(x):
        jac = np.asarray(jacobian_map(*states(x))).reshape(n, points, 3, n).transpose(1, 0, 2, 3)  # (k, i, kind, j)
        return np.einsum("kiaj,kjax->kix", jac, stacked).reshape(points * n, nx) + drive_rows

    def fun(x):
        tau = torque(x)
        return np.concatenate([bound - tau, bound + tau])

    def jac(x):
        d = jacobian(x)
        return np.vstack([-d, d])

    return {"type": "ineq", "fun": fun, "jac": jac}


def rest_constraint(n: int, harmonics: int) -> dict:
    rest = rest_matrix(n, harmonics)
    return {"type": "eq", "fun": lambda x: rest @ x, "jac": lambda x: rest}


def feasible(constraints: list[dict], x: np.ndarray) -> bool:
    return all(np.all(c["fun"](x) >= 0) for c in constraints if c["type"] == "ineq")
