"""What the MJCF and URDF writers share: exact numbers and the joint friction either format can hold.

Both formats know one viscous coefficient and one symmetric dry-friction level
per joint (MJCF ``damping``/``frictionloss``, URDF ``<dynamics damping friction>``).
``model.Friction`` is richer (docs/theory.md §6): asymmetric Coulomb ``(Tc+, Tc-)``,
static friction above it (stiction), a Stribeck velocity and an actuator dead
zone. The writers take the viscous coefficient as it is and the *mean* Coulomb
magnitude ``(Tc+ - Tc-)/2`` as the dry-friction level, and say so in a note for
every joint where that, or dropping the other terms, loses something.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..robot.model import Robot


def num(value) -> str:
    """A float as the shortest text that reads back as the same double."""
    return repr(float(value))


def nums(values) -> str:
    return " ".join(num(v) for v in np.ravel(values))


@dataclasses.dataclass(frozen=True)
class JointFriction:
    """Per joint: viscous coefficient, symmetric dry-friction level, and what was lost on the way."""

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    notes: tuple[str, ...]


def joint_friction(robot: Robot, fmt: str, keeps_pair: bool = False) -> JointFriction:
    """The robot file's friction in the form ``fmt`` (``'MJCF'`` or ``'URDF'``) can hold (module docstring);
    ``keeps_pair``: the writer keeps an asymmetric Coulomb pair in an extension element as well."""
    viscous, coulomb, notes = [], [], []
    for j in robot.joints:
        f = j.friction
        tc_plus, tc_minus = f.coulomb
        mean = (tc_plus - tc_minus) / 2.0
        viscous.append(float(f.viscous))
        coulomb.append(float(mean))
        if tc_plus != -tc_minus:
            kept = " (hinfgen:coulomb keeps the pair)" if keeps_pair else ""
            notes.append(
                f"joint {j.name}: Coulomb friction ({tc_plus:g}, {tc_minus:g}) is asymmetric; {fmt} has "
                f"one symmetric level: written as the mean magnitude {mean:g}{kept}"
            )
        stiction = f.static if f.static and f.static > max(tc_plus, -tc_minus) else None
        lost = [
            name
            for name, value in (
                ("static", stiction),
                ("stribeck_velocity", f.stribeck_velocity),
                ("dead_zone", f.dead_zone),
            )
            if value
        ]
        if lost:
            notes.append(f"joint {j.name}: {fmt} cannot express {', '.join(lost)} friction; left out")
    return JointFriction(tuple(viscous), tuple(coulomb), tuple(notes))
