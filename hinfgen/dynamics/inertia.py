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
from fractions import Fraction

from ..robot.model import Robot
from ..util import exact


@dataclasses.dataclass(frozen=True)
class LinkInertia:
    """Inertial parameters of one link about its frame origin, link-frame axes."""

    mass: float
    first_moment: tuple  # 3, m c
    inertia: tuple  # 3x3 rows, about the link origin

    @classmethod
    def of(cls, mass, first_moment, inertia) -> "LinkInertia":
        """Round exact parameters (``exact.py``) once to floats; the inertia is symmetrised."""
        inertia = exact.scale(Fraction(1, 2), exact.add(exact.matrix(inertia), exact.transpose(exact.matrix(inertia))))
        return cls(
            exact.to_float(mass),
            tuple(exact.to_array(first_moment).tolist()),
            tuple(tuple(row) for row in exact.to_array(inertia).tolist()),
        )


# The arithmetic below is exact (Fractions, ``exact.py``) and rounded once in ``LinkInertia.of``:
# these parameters are constants of the generated C, which must not depend on BLAS.


def _about_origin(mass, com, inertia_com) -> list:
    """J_O = I_c + m (|c|^2 I - c c^T)."""
    m, c = exact.rational(mass), exact.vector(com)
    shift = exact.sub(exact.scale(exact.dot(c, c), exact.identity(3)), exact.outer(c, c))
    return exact.add(exact.matrix(inertia_com), exact.scale(m, shift))


def link_inertias(robot: Robot) -> list[LinkInertia]:
    """(m, m c, J_O) of every link, straight from the robot model."""
    return [
        LinkInertia.of(
            j.mass, exact.scale(exact.rational(j.mass), exact.vector(j.com)), _about_origin(j.mass, j.com, j.inertia)
        )
        for j in robot.joints
    ]


def _coordinate_axis(axis) -> int | None:
    """Index k when the axis is +-e_k exactly, else None."""
    nonzero = [k for k, v in enumerate(axis) if v != 0]
    return nonzero[0] if len(nonzero) == 1 else None


def _shift_to_parent(mass, first_moment, inertia, rotation, position):
    """Parameters of a body rigidly fixed at (rotation, position) in the parent frame,
    re-expressed about the parent origin (parallel-axis theorem with a first moment)."""
    rotation, p = exact.matrix(rotation), exact.vector(position)
    s = exact.matvec(rotation, first_moment)
    j = exact.matmul(exact.matmul(rotation, inertia), exact.transpose(rotation))
    eye = exact.identity(3)
    j = exact.add(j, exact.scale(mass, exact.sub(exact.scale(exact.dot(p, p), eye), exact.outer(p, p))))
    j = exact.sub(exact.add(j, exact.scale(2 * exact.dot(p, s), eye)), exact.add(exact.outer(p, s), exact.outer(s, p)))
    return mass, exact.add(s, exact.scale(mass, p)), j


def base_parameters(robot: Robot) -> list[LinkInertia]:
    """The regrouped parameters described above, one ``LinkInertia`` per link."""
    mass = [exact.rational(j.mass) for j in robot.joints]
    first = [exact.scale(m, exact.vector(j.com)) for m, j in zip(mass, robot.joints)]
    inertia = [_about_origin(j.mass, j.com, j.inertia) for j in robot.joints]
    for i in reversed(range(robot.ndof)):
        joint = robot.joints[i]
        u = exact.vector(joint.axis)
        if joint.kind == "revolute":
            k = _coordinate_axis(u)
            lam = inertia[i][(k + 1) % 3][(k + 1) % 3] if k is not None else Fraction(0)
            moved = (
                mass[i],
                exact.scale(exact.dot(first[i], u), u),
                exact.scale(lam, exact.sub(exact.identity(3), exact.outer(u, u))),
            )
            mass[i] = Fraction(0)
            first[i] = exact.sub(first[i], moved[1])
            inertia[i] = exact.sub(inertia[i], moved[2])
        else:
            moved = (Fraction(0), [Fraction(0)] * 3, inertia[i])
            inertia[i] = exact.zeros(3, 3)
        if i == 0:
            continue  # the fixed base absorbs it
        origin = exact.matrix(joint.origin)
        m, s, j = _shift_to_parent(*moved, [row[:3] for row in origin[:3]], [row[3] for row in origin[:3]])
        mass[i - 1] += m
        first[i - 1] = exact.add(first[i - 1], s)
        inertia[i - 1] = exact.add(inertia[i - 1], j)
    return [LinkInertia.of(m, s, j) for m, s, j in zip(mass, first, inertia)]
