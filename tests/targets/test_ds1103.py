"""``targets/ds1103.py``: what a robot must satisfy to run on the DS1103 (generate --target ds1103)."""
from __future__ import annotations

import dataclasses
import math

import pytest

from hinfgen.robot.model import Limits
from hinfgen.robot.robotfile import load_robot
from hinfgen.targets import ds1103
from hinfgen.util.errors import HinfgenError


def test_counter_span_is_the_counter_range_over_the_lines_per_radian():
    lines = 4096 * 120 / (2 * math.pi)  # the RM-10's first joint: 78227.8 lines/rad
    assert ds1103.counter_span(1, lines) == pytest.approx(2**21 / lines) == pytest.approx(26.81, abs=0.01)
    assert ds1103.counter_span(6, lines) == pytest.approx(2**29 / lines)  # channel 6 counts 32 bits


def test_position_limits_beyond_the_counter_are_refused():
    robot = load_robot("planar2")
    lines = [1e6, 1e6]  # 2**21 / 1e6 = 2.1 rad: less than planar2's limits
    joint = dataclasses.replace(robot.joints[0], limits=Limits(position=(-3.0, 3.0)))
    with pytest.raises(HinfgenError, match=r"joint 1 \(joint1\): the DS1103 counter of channel 1 covers \+-2.097 rad"):
        ds1103.check(dataclasses.replace(robot, joints=(joint, robot.joints[1])), lines)
    within = dataclasses.replace(robot.joints[0], limits=Limits(position=(-2.0, 2.0)))
    free = dataclasses.replace(robot.joints[1], limits=Limits())
    ds1103.check(dataclasses.replace(robot, joints=(within, free)), lines)  # within the span, or no limits


def test_more_joints_than_encoder_channels_are_refused():
    robot = load_robot("planar2")
    seven = dataclasses.replace(robot, joints=robot.joints * 3 + robot.joints[:1])
    with pytest.raises(HinfgenError, match="7 joints; the DS1103 has 6 digital incremental-encoder channels"):
        ds1103.check(seven, [1.0] * 7)
