"""Motion files (waypoints, quintic between them), their validation, the limits check and the default motion."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hinfgen.robot import motion as mo
from hinfgen.robot.model import Limits
from hinfgen.robot.robotfile import builtin_names, load_robot
from hinfgen.util.errors import HinfgenError, InputFileError
from support.robot_strategies import robots

GOOD = """\
# joint positions in rad (revolute) or m (prismatic), times in s from the start of the run
waypoints:
  - {time: 0.0, q: [0, 0]}
  - {time: 1.5, q: [0.6, -0.3]}
  - {time: 3.0, q: [-0.4, 0.5]}
duration: 4.0   # optional
"""


def write(tmp_path, text, name="move.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def problems(tmp_path, text) -> list[str]:
    with pytest.raises(InputFileError) as err:
        mo.read_motion(write(tmp_path, text), 2)
    return [str(p).replace(f"{tmp_path}/", "") for p in err.value.problems]


def test_read_and_round_trip(tmp_path):
    m = mo.read_motion(write(tmp_path, GOOD), 2)
    assert m.times == (0.0, 1.5, 3.0) and m.points == ((0.0, 0.0), (0.6, -0.3), (-0.4, 0.5)) and m.duration == 4.0
    again = mo.read_motion(write(tmp_path, mo.motion_text(m), "again.yaml"), 2)
    assert again.same_as(m)
    odd = mo.Motion((0.0, 0.1 + 0.2, 7.25), ((1e-5, -0.0), (1 / 3, 2.0), (math.pi, -1e3)))
    back = mo.read_motion(write(tmp_path, mo.motion_text(odd), "odd.yaml"), 2)
    assert back.same_as(odd) and back.duration is None


def test_quintic_at_rest_at_every_waypoint_and_its_peak_velocity(tmp_path):
    m = mo.read_motion(write(tmp_path, GOOD), 2)
    for t, q in zip(m.times, m.points):
        pos, vel, acc = m.at(t)
        np.testing.assert_allclose(pos, q, atol=1e-15)
        np.testing.assert_allclose(vel, 0.0, atol=1e-15)
        np.testing.assert_allclose(acc, 0.0, atol=1e-12)
    np.testing.assert_allclose(m.at(-1.0)[0], m.points[0])
    np.testing.assert_allclose(m.at(10.0)[0], m.points[-1])
    times = np.linspace(0.0, 3.0, 30001)
    sampled = np.max(np.abs([m.at(t)[1] for t in times]), axis=0)
    np.testing.assert_allclose(m.peak_velocity(), sampled, rtol=1e-6)
    # velocity is the derivative of position (central differences)
    h = 1e-6
    for t in (0.4, 1.1, 2.2):
        np.testing.assert_allclose((m.at(t + h)[0] - m.at(t - h)[0]) / (2 * h), m.at(t)[1], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("old,new,expected", [
    ("waypoints:", "points:", ["move.yaml:3: points: unknown key; allowed: waypoints, duration",
                               "move.yaml:2: missing required field 'waypoints'"]),
    ("{time: 1.5, q: [0.6, -0.3]}", "{time: 1.5, q: [0.6]}",
     ["move.yaml:4: waypoints[1].q: must be a list of 2 finite numbers, one per joint (rad for a revolute joint, "
      "m for a prismatic one), got [0.6]"]),
    ("{time: 1.5, q: [0.6, -0.3]}", "{time: 1.5, q: [0.6, .nan]}", ["move.yaml:4: waypoints[1].q: must be a list"]),
    ("{time: 3.0,", "{time: 1.0,", ["move.yaml:5: waypoints[2].time: must be later than the previous waypoint's "
                                    "time 1.5 s, got 1.0"]),
    ("{time: 0.0,", "{time: -1,", ["move.yaml:3: waypoints[0].time: must be a number >= 0 (s from the start of the "
                                   "run), got -1"]),
    ("{time: 1.5, q:", "{t: 1.5, q:", ["move.yaml:4: waypoints[1].t: unknown key; allowed: time, q",
                                       "move.yaml:4: waypoints[1]: missing required field 'time'"]),
    ("duration: 4.0", "duration: 2.0",
     ["move.yaml:6: duration: must be at least the last waypoint's time 3 s, got 2.0"]),
    ("duration: 4.0", "duration: long", ["move.yaml:6: duration: must be a number (s)"]),
])
def test_bad_motion_files_name_the_field_line_and_what_is_allowed(tmp_path, old, new, expected):
    assert old in GOOD
    found = problems(tmp_path, GOOD.replace(old, new))
    for text in expected:
        assert any(p.startswith(text) for p in found), (text, found)


def test_one_waypoint_and_not_a_mapping(tmp_path):
    assert problems(tmp_path, "waypoints:\n  - {time: 0, q: [0, 0]}\n")[0].startswith(
        "move.yaml:2: waypoints: must be a list of at least 2 waypoints")
    assert problems(tmp_path, "- 1\n- 2\n")[0].startswith("move.yaml:1: must be a mapping with 'waypoints'")
    with pytest.raises(HinfgenError, match="no such motion file"):
        mo.read_motion(tmp_path / "absent.yaml", 2)


def test_motion_and_excitation_files_are_told_apart(tmp_path):
    assert mo.is_motion_file(write(tmp_path, GOOD))
    assert not mo.is_motion_file(write(tmp_path, "robot: planar2\nomega_f: 1.0\nq0: [0, 0]\na: [[0], [0]]\n"
                                                 "b: [[0], [0]]\n", "excite.yaml"))


def test_limit_problems_name_joint_value_and_range():
    robot = load_robot("planar2")  # [-3.14, 3.14] rad, 6 rad/s
    m = mo.Motion((0.0, 0.5, 2.0), ((0.0, 0.0), (0.5, 3.5), (0.5, 0.0)))
    found = mo.limit_problems(robot, m)
    assert found[0] == (f"waypoint 2 (t = 0.5 s): joint 2 ({robot.joints[1].name}): q = 3.5 rad is outside its range "
                        "[-3.14, 3.14] rad")
    # 15/8 x 3.5 / 0.5 = 13.1 rad/s on joint 2 between waypoints 1 and 2; 3.5 / 1.5 x 15/8 = 4.4 between 2 and 3
    assert len(found) == 2 and found[1].startswith(f"waypoints 1-2: joint 2 ({robot.joints[1].name}): the quintic "
                                                   "reaches |qd| = 13.12 rad/s, above its velocity limit 6 rad/s")
    with pytest.raises(HinfgenError, match="joint 2"):
        mo.check_motion(robot, m)
    with pytest.raises(HinfgenError, match="3 joint values per waypoint"):
        mo.check_motion(robot, mo.Motion((0.0, 1.0), ((0.0,) * 3, (0.0,) * 3)))


@pytest.mark.parametrize("name", builtin_names())
def test_the_builtins_keep_the_papers_motion(name):
    robot = load_robot(name)
    m = mo.default_motion(robot)
    assert m.same_as(mo.paper_motion(robot.ndof)) and mo.limit_problems(robot, m) == []


def scara():
    """An RRP arm whose prismatic joint's range [0.05, 0.3] m contains neither 0 nor the paper's -0.3."""
    base = load_robot("puma560")
    joints = list(base.joints[:3])
    joints[2] = dataclasses.replace(joints[2], kind="prismatic",
                                    limits=Limits(position=(0.05, 0.3), velocity=0.2, torque=200.0))
    return dataclasses.replace(base, joints=tuple(joints), name="scara")


def test_a_robot_the_papers_motion_does_not_fit_gets_one_inside_its_limits():
    robot = scara()
    assert mo.limit_problems(robot, mo.paper_motion(3))
    m = mo.default_motion(robot)
    assert mo.limit_problems(robot, m) == [] and not m.same_as(mo.paper_motion(3))
    low, high = 0.05, 0.3
    assert m.points[0][2] == pytest.approx(0.5 * (low + high))  # 0 is not in its range: it starts mid-range
    assert low + 0.1 * (high - low) - 1e-12 <= m.points[1][2] <= high - 0.1 * (high - low) + 1e-12
    assert m.peak_velocity()[2] <= 0.5 * 0.2 + 1e-12 and m.times[1] >= mo.PAPER_T
    assert "joint 3" in m.description and "does not fit" in m.description


@st.composite
def limited_robots(draw):
    robot = draw(robots(1, 7))
    joints = []
    for joint in robot.joints:
        low = draw(st.floats(-4.0, 3.0))
        high = low + draw(st.floats(0.01, 4.0))
        velocity = draw(st.floats(0.01, 5.0))
        limits = Limits(position=(low, high) if draw(st.booleans()) else None,
                        velocity=velocity if draw(st.booleans()) else None)
        joints.append(dataclasses.replace(joint, limits=limits))
    return dataclasses.replace(robot, joints=tuple(joints))


@settings(max_examples=60, deadline=None)
@given(limited_robots())
def test_default_motions_stay_inside_the_limits_of_random_robots(robot):
    m = mo.default_motion(robot)
    assert m.ndof == robot.ndof and mo.limit_problems(robot, m) == []
