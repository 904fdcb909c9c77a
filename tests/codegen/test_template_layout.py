"""Template layout: the struct members' comments align for any prefix length."""
from __future__ import annotations

import dataclasses
import re

import pytest

from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design.closed_form import particular_design
from hinfgen.robot.robotfile import load_robot


@pytest.mark.parametrize("name", ["a", "arm", "rm10", "a_very_long_robot_name"])
def test_struct_comments_align_for_any_prefix(name):
    robot = dataclasses.replace(load_robot("planar2"), name=name)
    files = codegen.render(ControllerSpec(robot, particular_design(2, 0.5, 1.0, 3.0, 0.4), target="ds1103")).files
    structs = 0
    for file in (f"{name}_hinf.h", f"{name}_rt.h", f"{name}_traj.h"):
        for body in re.findall(r"typedef struct \{\n(.*?)\n\}", files[file], re.S):
            columns = {line.index("/*") for line in body.splitlines() if "/*" in line}
            assert len(columns) == 1, (file, body)
            assert all(not line.endswith(" ") for line in body.splitlines())
            structs += 1
    assert structs == 4
