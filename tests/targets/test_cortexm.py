"""The Cortex-M7 and Cortex-M4F targets: files, the refused double M4F, the vectors and the closed loop under QEMU.

Needs ``apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm`` (.ci/run): a
missing tool fails, it does not skip.
"""
from __future__ import annotations

import dataclasses

import pytest

from hinfgen.check.closedloop import compare_runs, parse_output, run_example
from hinfgen.check.verify import verify_controller
from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design.closed_form import particular_design
from hinfgen.robot.motion import Motion
from hinfgen.robot.robotfile import load_robot
from hinfgen.targets import cortexm
from hinfgen.util.errors import HinfgenError

EXAMPLE = {"{p}_cortexm_startup.c", "{p}_cortexm.ld", "{p}_cortexm_main.c"}


def table2(n: int):
    return particular_design(n, 0.5, 1.0, 3.0, 0.4)


def require_tools():
    if cortexm.missing_tools():
        pytest.fail(f"missing {', '.join(cortexm.missing_tools())}: apt-get install {' '.join(cortexm.APT_PACKAGES)}")


@pytest.mark.parametrize("target,precision", [("cortex-m7", "double"), ("cortex-m7", "float"),
                                              ("cortex-m4f", "float")])
def test_cortexm_files_add_the_bare_metal_example(target, precision):
    robot = load_robot("planar2")
    host = codegen.render(ControllerSpec(robot, table2(2), precision=precision))
    core = codegen.render(ControllerSpec(robot, table2(2), precision=precision, target=target))
    assert set(core.files) == set(host.files) | {name.format(p="planar2") for name in EXAMPLE}
    assert not any("ds1103" in name for name in core.files)
    main = core.files["planar2_cortexm_main.c"]
    assert "void SysTick_Handler(void)" in main and "planar2_rt_cycle(" in main
    startup = core.files["planar2_cortexm_startup.c"]
    assert "0xE000ED88UL" in startup and "(0xFUL << 20)" in startup  # CPACR: CP10 and CP11 enabled
    assert " ".join(cortexm.CORES[target].cpu_flags) in core.files["Makefile"]


@pytest.mark.slow
def test_the_example_runs_the_programs_motion_on_the_core(tmp_path):
    """With a motion (``--motion``, or the default one of a robot the paper's does not fit) the example
    starts the simulated robot at its first waypoint and runs it for its whole run time, as the SIL does."""
    require_tools()
    robot = load_robot("planar2")
    motion = Motion((0.0, 0.8, 1.5), ((0.2, -0.1), (0.5, 0.3), (0.4, -0.2)))
    spec = ControllerSpec(robot, table2(2), precision="float", target="cortex-m4f", motion=motion)
    directory = codegen.write(codegen.render(spec), tmp_path / "planar2")
    main = (directory / "planar2_cortexm_main.c").read_text()
    assert "planar2_rt_start_motion(" in main and "planar2_paper_qf" not in main
    run = run_example(directory, cortexm.CORTEX_M4F)
    assert run.passed and run.periods == 2500  # 1.5 s of motion + 1 s of holding at 1 ms
    # tracked from the first waypoint (had it run the paper's move from q = 0, |e| would start at 0.2 rad);
    # measured 9.2e-4 rad at most and 2.6e-4 at the end, with the SIL board's encoder velocity estimate
    assert max(run.e_max) < 1.2e-3 and max(map(abs, run.e_final)) < 4e-4
    double = dataclasses.replace(spec, precision="double", target="cortex-m7")
    reference = run_example(codegen.write(codegen.render(double), tmp_path / "m7"), cortexm.CORTEX_M7)
    assert reference.passed and max(reference.e_max) < 1.2e-3
    # float against double: measured 5.1e-5 rad (the light planar2 amplifies the velocity estimate's rounding)
    assert compare_runs(run, reference)["largest_e_max_difference"] < 8e-5


def test_cortex_m4f_refuses_double_and_says_why():
    with pytest.raises(HinfgenError, match="single precision only.*--precision float"):
        codegen.render(ControllerSpec(load_robot("planar2"), table2(2), target="cortex-m4f"))


def test_parse_output_reads_the_summary_and_rejects_garbage():
    text = ("CORTEXM x: cortex-m4f, float, 10 periods of DT = 0.001 s\njoint max|e| final e\n"
            "1 1.5e-04 -2.0e-05\n2 3.0e-05 1.0e-06\nCORTEXM x: FAIL (the plant fell behind)\n")
    run = parse_output(text)
    assert run.e_max == (1.5e-4, 3e-5) and run.e_final == (-2e-5, 1e-6) and not run.passed
    with pytest.raises(HinfgenError):
        parse_output("semihosting: nothing\n")


@pytest.mark.slow
def test_cortex_m7_double_is_bit_identical_to_the_host():
    require_tools()
    robot = load_robot("rm10")
    report = verify_controller(robot, table2(6), states=20, steps=200, target="cortex-m7", jobs=1)
    assert report.passed, report.table()
    on_core = [r for r in report.rows if r.build == "double cortex-m7"]
    assert {r.against for r in on_core} == {"reference", "x86-64-c99 build"}
    assert all(r.worst == 0.0 for r in on_core if r.against != "reference")
    assert report.sizes["double cortex-m7"].function("rm10_step") > 0


@pytest.mark.slow
def test_cortex_m4f_float_vectors_and_the_closed_loop_against_double():
    require_tools()
    robot = load_robot("rm10")
    report = verify_controller(robot, table2(6), states=20, steps=200, precision="float", target="cortex-m4f",
                               jobs=1)
    assert report.passed, report.table()
    assert report.worst("step tau", "float cortex-m4f") < 1e-5
    assert all(r.worst == 0.0 for r in report.rows if r.build == "float cortex-m4f" and r.against != "reference"
               and r.against != "double build")
    loop = report.closed_loop
    assert loop["verdicts"] == ["PASS", "PASS"] and loop["periods"] == 5300
    # README: the largest max|e| 1.38e-4 rad; float moves a joint's by at most 2.9e-6 rad, its final e by 2.5e-5
    assert max(loop["e_max_against"]) == pytest.approx(1.38e-4, abs=0.005e-4)
    assert 0.0 < loop["largest_e_max_difference"] < 3.5e-6
    assert 0.0 < loop["largest_e_final_difference"] < 3e-5
