"""The joint-torque regressor: tau = Y(q, qd, qdd) phi, linear in every dynamic parameter.

The paper's eq. (6) plus the drives, ``M(q) qdd + V(q, qd) + G(q) + I_a qdd + tau_f(qd) = tau``,
is linear in the *standard parameters* ``phi`` (docs/theory.md §8):

* per link j, the ten parameters about the link origin of ``inertia.py`` (Khalil &
  Kleinfinger): ``m, mx, my, mz`` (first moment ``h = m c``) and ``Jxx, Jyy, Jzz, Jxy, Jxz,
  Jyz`` (inertia about the origin, link-frame axes);
* per joint i, four drive parameters: the armature ``Ia`` (link side, column ``qdd_i``),
  the viscous friction ``Fv`` (column ``qd_i``) and the asymmetric Coulomb friction as two
  parameters, ``Fc+`` with the column ``[qd_i > 0]`` and ``Fc-`` with the column
  ``[qd_i < 0]`` -- exactly ``model.Friction.coulomb = (Tc+, Tc-)``, Tc+ >= 0 >= Tc- (the
  friction torque while moving forwards / backwards); at ``qd_i = 0`` neither acts.

The link columns come from the symbolic first-moment Newton–Euler of ``kinematics.py``
(the same recursion the generated C runs): its torque is linear in the link parameters, so
the pass with the unit parameter e_k *is* column k, exactly. q, qd, qdd are CasADi
symbols, the unit parameters are numbers that fold away, and one CasADi function evaluates
the n x 10n block (upper block-triangular: joint i sees links j >= i only) at many states.
Static friction, the Stribeck curve and a dead zone are not in the model (not linear).
"""

from __future__ import annotations

import dataclasses
import functools

import casadi as ca
import numpy as np

from ..dynamics import kinematics
from ..dynamics.inertia import LinkInertia
from ..robot.model import Friction, Robot

LINK_PARAMETERS = ("m", "mx", "my", "mz", "Jxx", "Jyy", "Jzz", "Jxy", "Jxz", "Jyz")
DRIVE_PARAMETERS = ("Ia", "Fv", "Fc+", "Fc-")
_INERTIA_ENTRIES = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def parameter_names(robot: Robot) -> list[str]:
    """Names of the standard parameters, e.g. ``Jzz_3`` (link 3), ``Fc+_2`` (joint 2), 1-based."""
    n = robot.ndof
    return [f"{p}_{j + 1}" for j in range(n) for p in LINK_PARAMETERS] + [
        f"{p}_{i + 1}" for i in range(n) for p in DRIVE_PARAMETERS
    ]


def _link_vector(mass: float, first_moment, inertia) -> list[float]:
    return [float(mass), *[float(v) for v in first_moment], *[float(inertia[a][b]) for a, b in _INERTIA_ENTRIES]]


def standard_parameters(robot: Robot) -> np.ndarray:
    """phi of ``robot``: 10 link parameters per link, then 4 drive parameters per joint."""
    links = []
    for joint in robot.joints:
        c = np.asarray(joint.com, float)
        j_origin = joint.inertia + joint.mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
        links += _link_vector(joint.mass, joint.mass * c, j_origin)
    drives = []
    for joint in robot.joints:
        f = joint.friction
        drives += [joint.armature, f.viscous, f.coulomb[0], f.coulomb[1]]
    return np.array(links + drives, dtype=float)


def split_link(phi: np.ndarray, j: int) -> tuple[float, np.ndarray, np.ndarray]:
    """(m, h, J_O) of link j from phi."""
    v = np.asarray(phi[10 * j : 10 * j + 10], float)
    inertia = np.zeros((3, 3))
    for value, (a, b) in zip(v[4:], _INERTIA_ENTRIES):
        inertia[a, b] = inertia[b, a] = value
    return float(v[0]), v[1:4].copy(), inertia


MASS_FLOOR = 1e-12  # below it a link is massless: its centre of mass is put at the origin


def robot_with_parameters(robot: Robot, phi: np.ndarray) -> Robot:
    """``robot`` with every link's mass, com, inertia (about the COM) and every joint's
    armature, viscous and Coulomb friction taken from phi (static friction, Stribeck and
    dead zone kept)."""
    n = robot.ndof
    drive = np.asarray(phi[10 * n :], float).reshape(n, 4)
    joints = []
    for j, joint in enumerate(robot.joints):
        m, h, j_origin = split_link(phi, j)
        c = h / m if m > MASS_FLOOR else np.zeros(3)
        inertia_com = j_origin - m * (float(c @ c) * np.eye(3) - np.outer(c, c))
        friction = dataclasses.replace(
            joint.friction, viscous=float(drive[j, 1]), coulomb=(float(drive[j, 2]), float(drive[j, 3]))
        )
        joints.append(
            dataclasses.replace(
                joint,
                mass=m,
                com=c,
                inertia=(inertia_com + inertia_com.T) / 2,
                armature=float(drive[j, 0]),
                friction=friction,
            )
        )
    return dataclasses.replace(robot, joints=tuple(joints))


def without_drives(robot: Robot) -> Robot:
    """The rigid bodies alone: zero armature and friction (the drive columns are separate)."""
    return dataclasses.replace(
        robot, joints=tuple(dataclasses.replace(j, armature=0.0, friction=Friction()) for j in robot.joints)
    )


def _unit_links(ndof: int, j: int, k: int) -> list[LinkInertia]:
    zero = LinkInertia(0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3)
    vector = np.zeros(10)
    vector[k] = 1.0
    links = [zero] * ndof
    _, h, inertia = split_link(vector, 0)
    links[j] = LinkInertia.of(vector[0], h, inertia)
    return links


@dataclasses.dataclass(frozen=True, eq=False)
class Regressor:
    """Y(q, qd, qdd) of one robot: ``evaluate`` gives the stacked rows at many states."""

    robot: Robot
    function: ca.Function  # (q, qd, qdd) -> n x 10n link block

    @property
    def ndof(self) -> int:
        return self.robot.ndof

    @property
    def names(self) -> list[str]:
        return parameter_names(self.robot)

    @functools.cached_property
    def _batch(self):
        return {}

    def link_block(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """(N, n, 10n) link columns at N states (arrays of shape (N, n))."""
        q, qd, qdd = (np.atleast_2d(np.asarray(x, float)) for x in (q, qd, qdd))
        count, n = q.shape
        if count not in self._batch:
            self._batch[count] = self.function.map(count, "serial")
        out = np.asarray(self._batch[count](q.T, qd.T, qdd.T))  # n x (10n N)
        return out.reshape(n, count, 10 * n).transpose(1, 0, 2)

    def evaluate(self, q, qd, qdd, coulomb=None) -> np.ndarray:
        """(N, n, 14n) rows of Y at N states: link columns, then the drive columns
        (``coulomb``, (N, n, 2), replaces [qd > 0], [qd < 0], e.g. by their filtered values)."""
        q, qd, qdd = (np.atleast_2d(np.asarray(x, float)) for x in (q, qd, qdd))
        links = self.link_block(q, qd, qdd)
        return np.concatenate([links, drive_columns(qd, qdd, coulomb)], axis=2)

    def stacked(self, q, qd, qdd, coulomb=None) -> np.ndarray:
        """(N n, 14n): the rows of all states, state by state."""
        y = self.evaluate(q, qd, qdd, coulomb)
        return y.reshape(-1, y.shape[2])


def coulomb_columns(qd: np.ndarray) -> np.ndarray:
    """(N, n, 2): [qd_i > 0] and [qd_i < 0]."""
    return np.stack([qd > 0, qd < 0], axis=2).astype(float)


def drive_columns(qd: np.ndarray, qdd: np.ndarray, coulomb=None) -> np.ndarray:
    """(N, n, 4n) armature and friction columns (block diagonal: joint i's own four)."""
    qd, qdd = np.atleast_2d(qd), np.atleast_2d(qdd)
    count, n = qd.shape
    coulomb = coulomb_columns(qd) if coulomb is None else coulomb
    out = np.zeros((count, n, 4 * n))
    for i in range(n):
        out[:, i, 4 * i : 4 * i + 4] = np.stack([qdd[:, i], qd[:, i], coulomb[:, i, 0], coulomb[:, i, 1]], axis=1)
    return out


def build_regressor(robot: Robot) -> Regressor:
    """The symbolic link columns of Y, one Newton–Euler pass per unit parameter."""
    n = robot.ndof
    rigid = without_drives(robot)
    q, qd, qdd = (ca.SX.sym(name, n) for name in ("q", "qd", "qdd"))
    qs, qds, qdds = ([x[i] for i in range(n)] for x in (q, qd, qdd))
    poses = kinematics.link_poses(rigid, qs, ca.cos, ca.sin)
    columns = []
    for j in range(n):
        for k in range(10):
            tau = kinematics.newton_euler(rigid, poses, _unit_links(n, j, k), (qds, qds), qdds, gravity=True)
            columns.append(ca.vertcat(*[ca.SX(t) if not isinstance(t, ca.SX) else t for t in tau]))
    block = ca.densify(ca.horzcat(*columns))
    if hasattr(ca, "cse"):
        block = ca.cse(block)
    return Regressor(robot, ca.Function("regressor", [q, qd, qdd], [block]))
