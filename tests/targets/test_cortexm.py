"""The Cortex-M7 and Cortex-M4F targets: files, the refused double M4F, the vectors and the closed loop under QEMU.

Needs ``apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm`` (.ci/run): a
missing tool fails, it does not skip.
"""
from __future__ import annotations

import pytest

from hinfgen.check.closedloop import parse_output
from hinfgen.check.verify import verify_controller
from hinfgen.codegen import render as codegen
from hinfgen.codegen.spec import ControllerSpec
from hinfgen.design.closed_form import particular_design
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
