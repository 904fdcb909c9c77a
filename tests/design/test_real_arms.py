"""The serial arms of example-robot-data: default design and controller at 1 ms, checked and simulated."""
from __future__ import annotations

import numpy as np
import pytest

from hinfgen.check.binding import load_controller
from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design import sampling
from hinfgen.design.synthesis import design_of_weights, synthesise
from hinfgen.design.weights import table2
from hinfgen.robot.robotfile import load_robot
from hinfgen.sim.loop import run_law
from support.small_motion import inside_ranges, small_motion
from support.urdf_data import robot_data

#: Every serial arm of example-robot-data: (URDF, base link, tip link).
ARMS = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "base_link", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "base_link", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_link0", "panda_link8"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_link_base", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_base", "link7"),
    "z1": ("z1_description/urdf/z1.urdf", "link00", "link06"),
    "so100": ("so_arm_description/urdf/so100.urdf", "base", "gripper"),
}


#: docs/sampled_data.md, README: the Table 2 design's sampled-data limit (s) and the default wu at 1 ms.
MEASURED = {"ur3": (2.49e-4, 1.2), "ur5": (5.01e-3, 0.4), "ur10": (1.61e-4, 1.5), "panda": (1.42e-3, 0.48),
            "kinova": (2.82e-5, 3.4), "xarm7": (4.3e-5, 2.8), "z1": (1.43e-4, 1.5), "so100": (1.32e-5, 5.0)}


def load_arm(name):
    path, base, tip = ARMS[name]
    return load_robot(robot_data(path), base=base, tip=tip)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ARMS))
def test_default_controller_is_stable_at_1ms_and_tracks(name, tmp_path):
    """generate's defaults at 1 ms pass the sampled-data check with margin 2 (the weights say why), and the
    generated controller follows a small motion inside the ranges with a bounded error."""
    robot = load_arm(name)
    synthesis = synthesise(robot, 1e-3)
    assert synthesis.sampled.margin >= sampling.WARN_MARGIN and not synthesis.warnings
    limit, wu = MEASURED[name]
    assert synthesis.design.weights["wu"] == wu
    table2_limit = sampling.check(robot, design_of_weights(robot.ndof, table2()), 1e-3).dt_limit
    assert table2_limit == pytest.approx(limit, rel=0.02)
    assert synthesis.choice.startswith(("Table 2 of the paper", "Table 2's error weights"))
    assert any("J_m G^2" in note for note in synthesis.notes)  # example-robot-data gives no rotor inertia
    spec = ControllerSpec(robot=robot, design=synthesis.design, dt=1e-3, synthesis=synthesis)
    out = codegen.write(codegen.render(spec), tmp_path / robot.name)
    assert "sampled-data check at dt = 0.001 s" in (out / f"{robot.name}_hinf.h").read_text()
    motion = small_motion(robot, 1e-3, duration=0.6, transition=0.4, fraction=0.02)
    run = run_law(robot, synthesis.design, motion, controller=load_controller(out))
    assert run.diverged_at is None and np.all(np.isfinite(run.e))
    assert np.max(np.abs(run.e)) < 1e-3 and not np.any(run.saturated)  # measured <= 8.5e-4 rad
    assert inside_ranges(robot, run.q)
