"""Link inertial parameters about the link origins, and their regrouping to base parameters.

The Newton–Euler equations (paper, eq. 6) are linear in the ten parameters of
each link taken about its frame origin O (Khalil & Kleinfinger's form): the mass
``m``, the first moment ``s = m c`` and the inertia ``J = I_c + m (|c|^2 I - c c^T)``.
Some parameter combinations never reach the joint torques; moving them to the
parent link leaves every torque unchanged and zeros entries that the symbolic
Newton–Euler then folds away (Gautier & Khalil's base parameters; W. Khalil,
E. Dombre, *Modeling, Identification and Control of Robots*, ch. 12):

* revolute joint j with unit axis u through O_j: the part of link j that is
  invariant under rotation about u -- the mass, the first moment along u and
  ``lam (I - u u^T)`` -- moves as if rigidly fixed to link j-1 (``lam`` zeros one
  diagonal entry when u is a coordinate axis);
* prismatic joint j: the whole inertia J moves (a pure couple inertia does not
  depend on where its frame is).

Links are regrouped from the tip to the base; what reaches the fixed base drops
out. The result is exact (a re-parametrisation, not an approximation), so every
torque, M, C and G equal the unregrouped ones to rounding; the tests check it
against the independent NumPy reference.

A joint's drive armature (``Joint.armature``, constant, on M's diagonal) is not a
link parameter: it is a base parameter of its own joint, never regrouped, and
``kinematics.newton_euler`` adds ``I_a,i qdd_i`` to tau_i.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .model import Robot


@dataclasses.dataclass(frozen=True)
class LinkInertia:
    """Inertial parameters of one link about its frame origin, link-frame axes."""

    mass: float
    first_moment: tuple  # 3, m c
    inertia: tuple  # 3x3 rows, about the link origin

    @classmethod
    def of(cls, mass: float, first_moment: np.ndarray, inertia: np.ndarray) -> "LinkInertia":
        inertia = (inertia + inertia.T) / 2.0
        return cls(float(mass), tuple(float(v) for v in first_moment),
                   tuple(tuple(float(v) for v in row) for row in inertia))


def _about_origin(mass: float, com: np.ndarray, inertia_com: np.ndarray) -> np.ndarray:
    return inertia_com + mass * (float(com @ com) * np.eye(3) - np.outer(com, com))


def link_inertias(robot: Robot) -> list[LinkInertia]:
    """(m, m c, J_O) of every link, straight from the robot model."""
    return [LinkInertia.of(j.mass, j.mass * j.com, _about_origin(j.mass, j.com, j.inertia))
            for j in robot.joints]


def _coordinate_axis(axis: np.ndarray) -> int | None:
    """Index k when the axis is +-e_k exactly, else None."""
    nonzero = np.flatnonzero(axis)
    return int(nonzero[0]) if nonzero.size == 1 else None


def _shift_to_parent(mass, first_moment, inertia, rotation, position):
    """Parameters of a body rigidly fixed at (rotation, position) in the parent frame,
    re-expressed about the parent origin (parallel-axis theorem with a first moment)."""
    s = rotation @ first_moment
    j = rotation @ inertia @ rotation.T
    p = position
    j = j + mass * (float(p @ p) * np.eye(3) - np.outer(p, p)) \
        + 2.0 * float(p @ s) * np.eye(3) - np.outer(p, s) - np.outer(s, p)
    return mass, s + mass * p, j


def base_parameters(robot: Robot) -> list[LinkInertia]:
    """The regrouped parameters described above, one ``LinkInertia`` per link."""
    mass = [float(j.mass) for j in robot.joints]
    first = [j.mass * np.array(j.com, float) for j in robot.joints]
    inertia = [_about_origin(j.mass, np.array(j.com, float), np.array(j.inertia, float))
               for j in robot.joints]
    for i in reversed(range(robot.ndof)):
        joint = robot.joints[i]
        u = np.array(joint.axis, float)
        if joint.kind == "revolute":
            k = _coordinate_axis(u)
            lam = inertia[i][(k + 1) % 3, (k + 1) % 3] if k is not None else 0.0
            moved = (mass[i], float(first[i] @ u) * u, lam * (np.eye(3) - np.outer(u, u)))
            mass[i] = 0.0
            first[i] = first[i] - moved[1]
            inertia[i] = inertia[i] - moved[2]
        else:
            moved = (0.0, np.zeros(3), inertia[i])
            inertia[i] = np.zeros((3, 3))
        if i == 0:
            continue  # the fixed base absorbs it
        m, s, j = _shift_to_parent(*moved, joint.origin[:3, :3], joint.origin[:3, 3])
        mass[i - 1] += m
        first[i - 1] = first[i - 1] + s
        inertia[i - 1] = inertia[i - 1] + j
    return [LinkInertia.of(m, s, j) for m, s, j in zip(mass, first, inertia)]
