"""``targets/ds1103.py``: what a robot must satisfy to run on the DS1103 (generate --target ds1103);
and the DS1103 application of a robot with a motion, run against the RTLib test double."""
from __future__ import annotations

import dataclasses
import math
import os
import subprocess
from pathlib import Path

import pytest

from support.cbuild import STRICT
from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design.closed_form import particular_design
from hinfgen.robot.model import Limits
from hinfgen.robot.motion import Motion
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


RTLIB_DOUBLE = Path(__file__).resolve().parents[1] / "c" / "ds1103_rtlib_double.c"
TIMES = (0.0, 1.0, 2.0)
WITHIN = ((0.0,) * 6, (0.2, -0.2, 0.2, 0.3, 0.3, 0.3), (0.1, -0.1, 0.3, 0.0, 0.4, -0.2))
OUTSIDE = ((0.0,) * 6, (0.2, -0.2, 2.8, 0.3, 0.3, 0.3), (0.1, -0.1, 0.3, 0.0, 0.4, -0.2))  # joint 3: [-2.36, 2.71]


def _c_array(values) -> str:
    return "{" + ", ".join(_c_array(v) if isinstance(v, tuple) else repr(float(v)) for v in values) + "}"


def ds1103_motion_program(tmp: Path, points, *defines: str) -> Path:
    """The generated DS1103 main and adapter of the RM-10 with a motion, linked against the RTLib double;
    the waypoints reach the double from this file, not from the generated tables."""
    robot = load_robot("rm10")
    spec = ControllerSpec(robot, particular_design(6, 0.5, 1.0, 3.0, 0.4), target="ds1103",
                          motion=Motion(TIMES, points))
    directory = codegen.write(codegen.render(spec), tmp / "rm10")
    lines = [j.drive.encoder_lines * j.drive.gear_ratio / (2 * math.pi) for j in robot.joints]
    scale = [j.drive.torque_full_scale for j in robot.joints]
    exe = tmp / "ds1103_motion"
    sources = [RTLIB_DOUBLE] + [directory / f"rm10_{n}.c" for n in ("ds1103_main", "board_ds1103", "rt", "hinf",
                                                                     "traj")]
    command = ["gcc", "-std=c89", "-O1", *STRICT, "-DHINFGEN_HOST_CHECK", "-DHP=rm10", "-DHPU=RM10",
               f"-DLINES_PER_UNIT={_c_array(lines)}", f"-DFULL_SCALE={_c_array(scale)}",
               f"-DMOTION_TIME={_c_array(TIMES)}", f"-DMOTION_Q={_c_array(points)}", *defines,
               "-I", str(directory), *map(str, sources), "-lm", "-o", str(exe)]
    build = subprocess.run(command, capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[:3000]
    return exe


def run_scenario(exe: Path, scenario: str) -> str:
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, HINFGEN_DS1103_SCENARIO=scenario))
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    return run.stdout.strip().splitlines()[-1]


def test_the_operators_start_request_runs_the_motion(tmp_path):
    """rm10_motion_request = 1: the reference passes through every waypoint at its time and rests at
    the last; a second request while moving is refused (rm10_motion_status)."""
    last = run_scenario(ds1103_motion_program(tmp_path, WITHIN), "motion")
    assert last.endswith(" passed, 0 failed") and int(last.split()[0]) > 3 * 2100, last


def test_a_motion_outside_the_limits_is_refused_naming_waypoint_and_joint(tmp_path):
    """Waypoint 1 (0-based) puts joint 2 (0-based) past its limit: the request is refused,
    rm10_motion_bad_point/_bad_joint say which, and nothing moves."""
    exe = ds1103_motion_program(tmp_path, OUTSIDE, "-DBAD_POINT=1", "-DBAD_JOINT=2")
    last = run_scenario(exe, "motion_outside")
    assert last.endswith(" passed, 0 failed") and int(last.split()[0]) > 3 * 400, last
