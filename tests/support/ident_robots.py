"""Robots for the identification tests: built-in or third-party by name, random generic DH arms, and
any robot with nonzero armature and asymmetric friction on every joint."""
from __future__ import annotations

import dataclasses

import numpy as np
import yaml

from hinfgen.robot.model import Friction
from hinfgen.robot.robotfile import load_robot, parse_robot
from support.urdf_data import PANDA, UR5, robot_data


def third_party(relative, base, tip):
    from hinfgen.robot.urdf import load_urdf
    return load_urdf(robot_data(relative), base=base, tip=tip)


def named_robot(name):
    if name == "ur5":
        return third_party(UR5, "base_link", "tool0")
    if name == "panda":
        return third_party(PANDA, "panda_link0", "panda_link8")
    return load_robot(name)


def with_drives(robot, seed=0):
    """The robot with nonzero armature and asymmetric friction on every joint."""
    rng = np.random.default_rng(seed)
    return dataclasses.replace(robot, joints=tuple(
        dataclasses.replace(j, armature=float(rng.uniform(0.1, 1)), friction=Friction(
            viscous=float(rng.uniform(0.1, 2)), coulomb=(float(rng.uniform(0.1, 2)), -float(rng.uniform(0.1, 2)))))
        for j in robot.joints))


def generic_robot(kinds, seed, **geometry):
    """A robot with random (generic) DH geometry and inertias, or the geometry given."""
    rng = np.random.default_rng(seed)
    links = []
    for k, kind in enumerate(kinds):
        a = rng.normal(size=(3, 3))
        links.append({"joint": kind, "alpha": geometry.get("alpha", [rng.uniform(-3, 3)] * len(kinds))[k],
                      "a": geometry.get("a", rng.uniform(-1, 1, len(kinds)).tolist())[k],
                      "d": geometry.get("d", rng.uniform(-1, 1, len(kinds)).tolist())[k],
                      "mass": float(rng.uniform(0.5, 5)), "com": rng.uniform(-0.3, 0.3, 3).tolist(),
                      "inertia": (0.05 * (a @ a.T + np.eye(3))).tolist()})
    text = yaml.safe_dump({"name": "r", "convention": "standard_dh", "gravity": [0.0, 0.0, -9.81], "links": links})
    return parse_robot(text, "<generic>")
