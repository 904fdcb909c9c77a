"""The Cortex-M budget: the QEMU instruction-count plugin on a loop of known count, and the RM-10's step."""
from __future__ import annotations

import pytest

from hinfgen.bench import cortexm as cortexm_bench
from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design.closed_form import particular_design
from hinfgen.robot.robotfile import load_robot
from hinfgen.targets import budget, cortexm


def require_tools():
    if cortexm.missing_tools():
        pytest.fail(f"missing {cortexm.missing_tools()}: apt-get install {' '.join(cortexm.APT_PACKAGES)}")


@pytest.mark.slow
def test_plugin_counts_a_loop_of_known_length(tmp_path):
    """hinfgen_probe_loop(n) executes, between its two marks, 2 n + 3 instructions (stepbench.c)."""
    require_tools()
    core = cortexm.CORTEX_M4F
    spec = ControllerSpec(load_robot("planar2"), particular_design(2, 0.5, 1.0, 3.0, 0.4), precision="float",
                          target=core.name)
    directory = codegen.write(codegen.render(spec), tmp_path / "planar2")
    work = tmp_path / "work"
    work.mkdir()
    bench = budget._compile(core, budget._package_file("stepbench.c"), work / "stepbench.o", [directory],
                            ("HP=planar2", "HPU=PLANAR2"))
    startup = budget._compile(core, directory / "planar2_cortexm_startup.c", work / "startup.o", [directory])
    exe = budget._link(core, [startup, bench], directory / "planar2_cortexm.ld", work / "stepbench.elf")
    marks, _ = budget.run_with_counter(core, exe, work)
    assert marks[1] - marks[0] == 2 * 10 + 3
    assert marks[3] - marks[2] == 2 * 1000 + 3


#: README, "Cortex-M7 and Cortex-M4F": instructions of the RM-10's step.
README_STEP = {"cortex-m4f": 1040, "cortex-m7": 1099}


@pytest.mark.slow
@pytest.mark.parametrize("target,precision", [("cortex-m4f", "float"), ("cortex-m7", "double")])
def test_rm10_step_within_the_instruction_goal(target, precision):
    require_tools()
    _, b = cortexm_bench.measure("rm10", target, precision)
    # README: 1040 (M4F float) and 1099 (M7 double) instructions, goal 2000; the count is exact for one
    # compiler, 2 % leaves room for another release of arm-none-eabi-gcc
    assert b.step == pytest.approx(README_STEP[target], rel=0.02) and b.step <= cortexm_bench.GOAL
    assert b.law < b.step < b.step_saturated and b.saturated_joints == 6
    # four sin/cos calls, as the header's op count says (an axisymmetric last link needs none of its angle)
    assert b.sincos_calls == 4 and 0 < b.sincos * b.sincos_calls < b.law / 3
    assert b.stack_step < b.stack_rt_cycle < 4096


@pytest.mark.slow
def test_header_states_the_measured_stack_bound(tmp_path):
    require_tools()
    core = cortexm.CORTEX_M4F
    spec = ControllerSpec(load_robot("rm10"), particular_design(6, 0.5, 1.0, 3.0, 0.4), precision="float",
                          target=core.name)
    directory = codegen.write(codegen.render(spec), tmp_path / "rm10")
    (tmp_path / "work").mkdir()
    bounds = budget.stack_bounds(directory, "rm10", core, tmp_path / "work")
    header = (directory / "rm10_hinf.h").read_text()
    assert f"rm10_step at most\n *   {bounds['step'].bytes} bytes" in header
    assert f"SIL board {bounds['rt_cycle'].bytes} bytes" in header
    # the step's own frames come from gcc; the deepest path runs through rm10_control_law
    assert [name for name, _ in bounds["step"].path[:2]] == ["rm10_step", "rm10_control_law"]
    assert bounds["rt_cycle"].bytes > bounds["step"].bytes
