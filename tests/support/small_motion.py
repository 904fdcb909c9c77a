"""A small closed-loop motion inside every joint's limits, for the sampled-data and real-arm tests."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from hinfgen.sim.scenario import Scenario


def without_torque_limits(robot):
    """The robot with no torque limits: a saturated loop stays bounded even when it is unstable."""
    joints = tuple(dataclasses.replace(j, limits=dataclasses.replace(j.limits, torque=None)) for j in robot.joints)
    return dataclasses.replace(robot, joints=joints)


def start_and_goal(robot, fraction: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Start at the middle of each joint's range (0 without limits), move by ``fraction`` of it (±π, ±0.5 m)."""
    q0, qf = [], []
    for joint in robot.joints:
        lo, hi = joint.limits.position or ((-math.pi, math.pi) if joint.kind == "revolute" else (-0.5, 0.5))
        mid = 0.0 if lo < 0.0 < hi and joint.limits.position is None else 0.5 * (lo + hi)
        q0.append(mid)
        qf.append(mid + fraction * (hi - lo))
    return np.array(q0), np.array(qf)


def small_motion(robot, dt: float, duration: float = 0.6, transition: float = 0.4, fraction: float = 0.05):
    """A quintic from the middle of the ranges by ``fraction`` of each, then at rest."""
    q0, qf = start_and_goal(robot, fraction)
    return Scenario(duration=duration, dt=dt, transition=transition, q0=tuple(q0), qf=tuple(qf))


def inside_ranges(robot, q: np.ndarray) -> bool:
    """Every sample of every joint inside its position range (where it has one)."""
    for i, joint in enumerate(robot.joints):
        if joint.limits.position is not None:
            lo, hi = joint.limits.position
            if np.any(q[:, i] < lo) or np.any(q[:, i] > hi):
                return False
    return True
