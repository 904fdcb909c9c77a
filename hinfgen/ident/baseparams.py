"""Base parameters, two ways (docs/theory.md §8).

* Numeric (Gautier 1990): stack the regressor (``regressor.py``) at random states, QR with
  column pivoting ``W P = Q R``; the rank r is the number of diagonal entries of R above
  ``RANK_TOLERANCE`` times the largest, the first r pivoted columns are independent and the
  base parameters are ``theta_b = phi_1 + R11^-1 R12 phi_2 = K phi``. This catches every
  dependency, the special geometries too (parallel axes, planar arms, ...).
* Symbolic (Khalil's regrouping, ``inertia.base_parameters``): the general rules only. It
  is linear in the link parameters; ``regrouping_matrix`` reads its matrix column by
  column (regrouping phi + e_k minus regrouping phi, exact up to rounding).

The test shows the two agree: the numeric base parameters are functions of the regrouped
ones, with equal count for a general robot and fewer for special geometries.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from ..dynamics import inertia
from ..robot.model import Robot
from .regressor import Regressor, robot_with_parameters, standard_parameters

RANK_TOLERANCE = 1e-10
STATES_PER_PARAMETER = 10


@dataclasses.dataclass(frozen=True, eq=False)
class BaseParameters:
    """theta_b = K phi; ``independent`` are the standard parameters W_b's columns belong to."""

    names: list[str]  # of the standard parameters
    independent: np.ndarray  # r indices into phi
    K: np.ndarray  # r x p
    scale: np.ndarray  # (r,) RMS of each base column at the random states: its typical size

    @property
    def rank(self) -> int:
        return len(self.independent)

    def labels(self, tolerance: float = 1e-9) -> list[str]:
        """Each base parameter as the combination it stands for, e.g. ``Jzz_1 + 0.0625 m_2``."""
        out = []
        for row in self.K:
            terms = []
            for k in np.flatnonzero(np.abs(row) > tolerance):
                c = row[k]
                terms.append(self.names[k] if abs(c - 1) <= tolerance else f"{c:.4g} {self.names[k]}")
            out.append(" + ".join(terms).replace("+ -", "- "))
        return out


def inseparable(base: BaseParameters, indices, tolerance: float = 1e-6) -> dict[int, list[str]]:
    """The standard parameters among ``indices`` that no data can separate from others: e_k is not
    in the row space of K (theta_b = K phi). Each with the base parameters it is part of."""
    projector = np.linalg.pinv(base.K) @ base.K
    labels = base.labels()
    out = {}
    for k in indices:
        if np.linalg.norm(projector[:, k] - np.eye(len(base.names))[:, k]) > tolerance:
            out[int(k)] = [labels[r] for r in np.flatnonzero(np.abs(base.K[:, k]) > 1e-9)]
    return out


def random_states(robot: Robot, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``count`` states: q uniform over the position limits (else [-pi, pi], [-1, 1] m for prismatic),
    qd and qdd standard normal; seeded, so always the same."""
    rng = np.random.default_rng(seed)
    low, high = [], []
    for joint in robot.joints:
        default = (-np.pi, np.pi) if joint.kind == "revolute" else (-1.0, 1.0)
        lo, hi = joint.limits.position or default
        low.append(lo)
        high.append(hi)
    q = rng.uniform(low, high, size=(count, robot.ndof))
    return q, rng.normal(size=q.shape), rng.normal(size=q.shape)


def from_matrix(w: np.ndarray, names: list[str]) -> BaseParameters:
    """Gautier's QR with column pivoting of a stacked regressor W (rows x p)."""
    _, r, pivot = scipy.linalg.qr(w, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(r))
    rank = int(np.sum(diagonal > RANK_TOLERANCE * diagonal[0])) if diagonal.size and diagonal[0] > 0 else 0
    k = np.zeros((rank, w.shape[1]))
    k[:, pivot[:rank]] = np.eye(rank)
    k[:, pivot[rank:]] = scipy.linalg.solve_triangular(r[:rank, :rank], r[:rank, rank:])
    order = np.argsort(pivot[:rank])  # base parameters in the order of phi
    independent = pivot[:rank][order]
    return BaseParameters(names, independent, k[order], np.sqrt(np.mean(w[:, independent] ** 2, axis=0)))


def offset_columns(rows: int, ndof: int) -> np.ndarray:
    """(rows, n): a constant torque on each joint, for rows ordered state by state."""
    return np.tile(np.eye(ndof), (rows // ndof, 1))


def numeric(regressor: Regressor, seed: int = 0, offsets: bool = False) -> BaseParameters:
    """The base parameters of the whole model (link and drive columns, and with ``offsets`` a
    constant torque offset per joint, ``offset_i``) from random states."""
    robot = regressor.robot
    count = max(50, STATES_PER_PARAMETER * len(regressor.names) // robot.ndof)
    w, names = regressor.stacked(*random_states(robot, count, seed)), list(regressor.names)
    if offsets:
        w = np.hstack([w, offset_columns(w.shape[0], robot.ndof)])
        names += [f"offset_{i + 1}" for i in range(robot.ndof)]
    return from_matrix(w, names)


def regrouping_matrix(robot: Robot) -> np.ndarray:
    """The 10n x 10n matrix of ``inertia.base_parameters`` acting on the link parameters."""
    n = robot.ndof
    phi = standard_parameters(robot)
    phi[0 : 10 * n : 10] += 1.0  # any point will do (linear); positive masses keep com = h / m defined

    def regrouped(vector):
        out = []
        for link in inertia.base_parameters(robot_with_parameters(robot, vector)):
            j = np.array(link.inertia)
            out += [link.mass, *link.first_moment, j[0, 0], j[1, 1], j[2, 2], j[0, 1], j[0, 2], j[1, 2]]
        return np.array(out)

    start = regrouped(phi)
    columns = []
    for k in range(10 * n):
        shifted = phi.copy()
        shifted[k] += 1.0
        columns.append(regrouped(shifted) - start)
    return np.array(columns).T
