"""Hypothesis strategies for random, valid serial robots, shared by the test files.

``robot_yamls()`` draws the text of a robot file (standard or modified DH,
revolute and prismatic joints, masses > 0, random COMs, random rotated inertia
tensors that are positive definite and satisfy the triangle inequality, random
DH parameters and gravity); ``robots()`` parses it with
``hinfgen.robot.robotfile.parse_robot``, so the DH front end is exercised as well.
``robot_states()`` adds a random joint state ``(q, qd, qdd)``. ``right_angles=True`` draws the DH
angles from 0, +-pi/2 and pi and makes a or d zero half the time: the parallel, perpendicular and
intersecting axes of real arms, whose exact zeros the symbolic derivation's special forms need.

Usage::

    from support.robot_strategies import robots, robot_states

    @given(robots(max_dof=4))
    def test_something(robot): ...
"""
from __future__ import annotations

import math

import numpy as np
import yaml
from hypothesis import strategies as st

from hinfgen.robot.robotfile import parse_robot

CONVENTIONS = ("standard_dh", "modified_dh")
JOINT_KINDS = ("revolute", "prismatic")


def _floats(low: float, high: float):
    return st.floats(low, high, allow_nan=False, allow_infinity=False, allow_subnormal=False)


@st.composite
def rotations(draw) -> np.ndarray:
    """A rotation matrix from a random (normalised) quaternion."""
    quat = np.array(draw(st.lists(_floats(-1.0, 1.0), min_size=4, max_size=4)))
    norm = float(np.linalg.norm(quat))
    if norm < 1e-3:
        return np.eye(3)
    w, x, y, z = quat / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


@st.composite
def inertia_tensors(draw, low: float = 5e-3, high: float = 0.5) -> list[list[float]]:
    """A physical inertia tensor about the COM (3x3 nested lists).

    Principal moments ``(b + c, a + c, a + b)`` with second moments
    ``a, b, c > 0`` are positive and satisfy the triangle inequality by
    construction; a random rotation makes the tensor non-diagonal.
    """
    a, b, c = (draw(_floats(low, high)) for _ in range(3))
    rot = draw(rotations())
    tensor = rot @ np.diag([b + c, a + c, a + b]) @ rot.T
    tensor = 0.5 * (tensor + tensor.T)
    return [[float(tensor[i, j]) if i <= j else float(tensor[j, i]) for j in range(3)] for i in range(3)]


RIGHT_ANGLES = (0.0, math.pi / 2, -math.pi / 2, math.pi)


@st.composite
def link_entries(draw, joint_kinds=JOINT_KINDS, right_angles: bool = False) -> dict:
    """One ``links[]`` entry of a robot file."""
    angle = st.sampled_from(RIGHT_ANGLES) if right_angles else _floats(-math.pi, math.pi)
    length = st.one_of(st.just(0.0), _floats(-1.0, 1.0)) if right_angles else _floats(-1.0, 1.0)
    return {
        "joint": draw(st.sampled_from(joint_kinds)),
        "alpha": draw(angle),
        "a": draw(length),
        "d": draw(length),
        "theta": draw(angle),
        "mass": draw(_floats(0.1, 10.0)),
        "com": [draw(_floats(-0.5, 0.5)) for _ in range(3)],
        "inertia": draw(inertia_tensors()),
    }


@st.composite
def robot_yamls(draw, min_dof: int = 1, max_dof: int = 7, conventions=CONVENTIONS,
                joint_kinds=JOINT_KINDS, model_reduction: str | None = None, right_angles: bool = False) -> str:
    """The YAML text of a random valid serial robot with min_dof..max_dof joints."""
    ndof = draw(st.integers(min_dof, max_dof))
    gravity = draw(st.one_of(
        st.just([0.0, 0.0, -9.81]),
        st.lists(_floats(-10.0, 10.0), min_size=3, max_size=3),
    ))
    data = {
        "name": "random_robot",
        "convention": draw(st.sampled_from(conventions)),
        "gravity": gravity,
        "links": [draw(link_entries(joint_kinds, right_angles)) for _ in range(ndof)],
    }
    if model_reduction is not None:
        data["model_reduction"] = model_reduction
    # safe_dump writes floats that YAML reads back as floats ('1.0e-05', not '1e-05').
    return yaml.safe_dump(data, sort_keys=False)


def robots(min_dof: int = 1, max_dof: int = 7, **kwargs):
    """Random robots, parsed (and validated) by ``parse_robot``."""
    return robot_yamls(min_dof, max_dof, **kwargs).map(lambda text: parse_robot(text, "<hypothesis robot>"))


def joint_vectors(n: int, bound: float = 2.0):
    return st.lists(_floats(-bound, bound), min_size=n, max_size=n).map(np.array)


@st.composite
def robot_states(draw, min_dof: int = 1, max_dof: int = 7, bound: float = 2.0, **kwargs):
    """``(robot, q, qd, qdd)`` for a random robot and a random joint state."""
    robot = draw(robots(min_dof, max_dof, **kwargs))
    vectors = joint_vectors(robot.ndof, bound)
    return robot, draw(vectors), draw(vectors), draw(vectors)
