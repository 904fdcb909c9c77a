"""Base inertial parameters (inertia.py): the regrouped Newton–Euler gives the same torques."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import yaml
import pytest
from hypothesis import given, settings

from hinfgen.dynamics import graphs, inertia, kinematics as kin, reference
from hinfgen.robot.model import Joint, Robot
from hinfgen.robot.robotfile import load_robot, parse_robot
from support.robot_strategies import robots


def torque_function(robot: Robot, links) -> ca.Function:
    """(q, qd, v, qdd) -> M qdd + C(q, qd) v + G by the symbolic Newton–Euler on ``links``."""
    n = robot.ndof
    q, qd, v, qdd = (ca.SX.sym(name, n) for name in ("q", "qd", "v", "qdd"))
    entries = [[x[i] for i in range(n)] for x in (q, qd, v, qdd)]
    poses = kin.link_poses(robot, entries[0], ca.cos, ca.sin)
    tau = kin.newton_euler(robot, poses, links, (entries[1], entries[2]), entries[3], gravity=True)
    return ca.Function("tau", [q, qd, v, qdd], [ca.vertcat(*[ca.SX(t) for t in tau])])


def check_regrouping(robot: Robot, seed: int) -> None:
    rng = np.random.default_rng(seed)
    raw = torque_function(robot, inertia.link_inertias(robot))
    grouped = torque_function(robot, inertia.base_parameters(robot))
    for _ in range(3):
        q, qd, v, qdd = (rng.uniform(-2, 2, robot.ndof) for _ in range(4))
        a = np.asarray(grouped(q, qd, v, qdd)).ravel()
        b = np.asarray(raw(q, qd, v, qdd)).ravel()
        # with v = qd the pass is the plain inverse dynamics, which the NumPy RNEA gives independently
        plain = np.asarray(grouped(q, qd, qd, qdd)).ravel()
        want = reference.rnea(robot, q, qd, qdd)
        scale = max(1.0, float(np.max(np.abs(want))), float(np.max(np.abs(b))))
        assert np.max(np.abs(a - b)) / scale < 1e-12
        assert np.max(np.abs(plain - want)) / scale < 1e-12
        # and C(q, qd) v is the Christoffel product: M qdd + C v + G - (M qdd + G) = C(q, qd) v
        christoffel = reference.coriolis_matrix(robot, q, qd) @ v
        rest = np.asarray(grouped(q, np.zeros(robot.ndof), np.zeros(robot.ndof), qdd)).ravel()
        assert np.max(np.abs((a - rest) - christoffel)) / scale < 1e-10


@settings(max_examples=20, deadline=None)
@given(robots(min_dof=1, max_dof=6))
def test_regrouped_torques_equal_the_raw_ones_on_dh_robots(robot):
    check_regrouping(robot, robot.ndof)


@settings(max_examples=30, deadline=None)
@given(robots(min_dof=2, max_dof=7, right_angles=True))
def test_special_forms_on_right_angle_robots(robot):
    """Parallel and perpendicular axes (DH angles 0, +-pi/2, pi) take Newton-Euler's special forms:
    the spread angular velocities and the first axis projected along the chain."""
    check_regrouping(robot, robot.ndof)


def _right_angle_arm(convention: str, alphas: tuple, flip: int, seed: int) -> Robot:
    """A revolute arm with the DH twists ``alphas`` (random lengths, offsets, masses and rotated
    inertias) and joint ``flip``'s axis reversed (-z, as a URDF may have it)."""
    rng = np.random.default_rng(seed)
    links = []
    for alpha in alphas:
        rotation = _rotation(rng)
        links.append({"joint": "revolute", "alpha": float(alpha), "a": float(rng.uniform(-0.6, 0.6)),
                      "d": float(rng.uniform(-0.6, 0.6)), "theta": float(rng.choice([0.0, np.pi / 2])),
                      "mass": float(rng.uniform(0.5, 5.0)), "com": rng.uniform(-0.2, 0.2, 3).tolist(),
                      "inertia": (rotation @ np.diag(rng.uniform(0.05, 0.2, 3)) @ rotation.T).tolist()})
    robot = parse_robot(yaml.safe_dump({"name": "right_angles", "convention": convention,
                                        "gravity": [0.0, 1.0, -9.81], "links": links}), "<right_angles>")
    joints = list(robot.joints)
    joints[flip] = dataclasses.replace(joints[flip], axis=-np.asarray(joints[flip].axis))
    return dataclasses.replace(robot, joints=tuple(joints))


@pytest.mark.parametrize("convention", ["standard_dh", "modified_dh"])
@pytest.mark.parametrize("flip", [0, 1, 2])
def test_special_forms_on_parallel_and_perpendicular_axes(convention, flip):
    """Every sign of the chain of parallel joints after a perpendicular one (the spread angular
    velocities, the first axis projected along the chain): twists of +-pi/2, then 0 or pi."""
    half = np.pi / 2
    for seed, alphas in enumerate([(half, 0.0, 0.0, -half, half, 0.0), (-half, np.pi, 0.0, half, -half, 0.0),
                                   (half, 0.0, np.pi, 0.0, half, -half), (0.0, half, 0.0, 0.0, -half, 0.0)]):
        robot = _right_angle_arm(convention, alphas, flip, seed)
        check_regrouping(robot, seed)
        check_model_functions(robot, seed)


def check_model_functions(robot: Robot, seed: int) -> None:
    """M (Newton-Euler without velocities), C and G as the generated C gets them, against the reference."""
    rng = np.random.default_rng(seed)
    q, qd = rng.uniform(-2, 2, robot.ndof), rng.uniform(-2, 2, robot.ndof)
    n = robot.ndof
    for function, args, want in [
        (graphs.mass_matrix_function(robot), (q,), reference.mass_matrix(robot, q)),
        (graphs.coriolis_matrix_function(robot), (q, qd), reference.coriolis_matrix(robot, q, qd)),
        (graphs.gravity_function(robot), (q,), reference.gravity(robot, q)),
    ]:
        got = np.asarray(function(*args)).reshape(np.shape(want) if np.ndim(want) == 2 else (n,))
        assert np.max(np.abs(got - want)) / max(1.0, float(np.max(np.abs(want)))) < 1e-12


@pytest.mark.parametrize("name", ["puma560", "rm10", "planar2"])
def test_builtin_arms(name):
    check_regrouping(load_robot(name), 5)


def _unit(rng) -> np.ndarray:
    axis = rng.normal(size=3)
    return axis / np.linalg.norm(axis)


def _rotation(rng) -> np.ndarray:
    quaternion = rng.normal(size=4)
    w, x, y, z = quaternion / np.linalg.norm(quaternion)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_regrouped_torques_equal_the_raw_ones_for_arbitrary_axes():
    """Joint axes that are not coordinate axes, rotated origins, both joint kinds."""
    rng = np.random.default_rng(7)
    joints = []
    for i, kind in enumerate(("revolute", "prismatic", "revolute", "revolute", "prismatic", "revolute")):
        origin = np.eye(4)
        origin[:3, :3] = _rotation(rng)
        origin[:3, 3] = rng.uniform(-0.5, 0.5, 3)
        principal = rng.uniform(0.05, 0.2, 3)
        rotation = _rotation(rng)
        joints.append(Joint(f"j{i}", kind, origin, _unit(rng), float(rng.uniform(0.5, 5.0)),
                            rng.uniform(-0.2, 0.2, 3), rotation @ np.diag(principal) @ rotation.T))
    robot = Robot("arbitrary_axes", tuple(joints), np.array([0.0, 0.0, -9.81]))
    check_regrouping(robot, 3)


def test_revolute_chain_moves_every_mass_to_the_base():
    robot = Robot("three", tuple(
        Joint(f"j{i}", "revolute", np.eye(4) if i == 0 else np.array(
            [[1, 0, 0, 0.3], [0, 0, -1, 0], [0, 1, 0, 0.1], [0, 0, 0, 1]], float),
            np.array([0.0, 0.0, 1.0]), 2.0 + i, np.array([0.1, 0.05, 0.2]), np.diag([0.1, 0.2, 0.3]))
        for i in range(3)), np.array([0.0, 0.0, -9.81]))
    grouped = inertia.base_parameters(robot)
    assert all(link.mass == 0.0 for link in grouped)
    # the first moment along each (z) axis and one diagonal inertia entry are regrouped away
    assert all(link.first_moment[2] == 0.0 and link.inertia[0][0] == 0.0 for link in grouped)
    check_regrouping(robot, 1)
