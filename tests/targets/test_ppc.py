"""The PowerPC 750 build: C89 -mcpu=750 -static, run under qemu-ppc, equal to the host build.

Needs ``apt-get install gcc-powerpc-linux-gnu libc6-dev-powerpc-cross qemu-user`` (.ci/run).
"""
from __future__ import annotations

import math
import shutil
import subprocess

import pytest

from hinfgen.codegen import render as codegen
from hinfgen.targets import elf, toolchain
from hinfgen.check import driver
from hinfgen.design.closed_form import particular_design
from hinfgen.check.compare import compare
from hinfgen.check.outputs import controller_outputs, driver_outputs, reference_outputs
from hinfgen.check.testvectors import make_vectors
from hinfgen.check.verify import verify_controller
from hinfgen.check.binding import load_controller
from hinfgen.robot.robotfile import load_robot
from hinfgen.codegen.spec import ControllerSpec

def require_toolchain():
    """The toolchain is a requirement of the test suite: missing tools fail, they do not skip."""
    missing = toolchain.missing_tools(toolchain.PPC750) + (["powerpc-linux-gnu-nm"] if not shutil.which("powerpc-linux-gnu-nm")
                                                  else [])
    if missing:
        pytest.fail(f"missing {', '.join(missing)}: apt-get install {' '.join(toolchain.APT_PACKAGES)} (.ci/run does)")


def table2(robot):
    return particular_design(robot.ndof, 0.5, 1.0, 3.0, 0.4)


def generate(tmp, name, precision="double"):
    robot = load_robot(name)
    return codegen.write(codegen.render(ControllerSpec(robot, table2(robot), precision=precision)),
                         tmp / f"{name}_{precision}")


# --------------------------------------------------------------------------- the mffs patch

def mffs_word(frt: int, ra: int = 0, frb: int = 0, rc: int = 0) -> int:
    return (63 << 26) | (frt << 21) | (ra << 16) | (frb << 11) | (583 << 1) | rc


def test_isa3_mffs_forms_are_recognised():
    assert not elf.is_isa3_mffs(mffs_word(1))  # plain mffs f1
    assert not elf.is_isa3_mffs(mffs_word(31, rc=1))  # mffs. f31
    for ra, frb in ((1, 0), (24, 0), (22, 5), (20, 3), (23, 0), (21, 0)):  # mffsce, mffsl, mffscrn, ...
        word = mffs_word(7, ra, frb)
        assert elf.is_isa3_mffs(word)
        assert word & ~elf.MFFS_RA_B_MASK == mffs_word(7)
    assert not elf.is_isa3_mffs((63 << 26) | (1 << 21) | (2 << 16) | (3 << 11) | (21 << 1))  # fadd f1,f2,f3
    assert not elf.is_isa3_mffs((31 << 26) | (1 << 16) | (583 << 1))  # another primary opcode


PROBE = r"""
#include <math.h>
#include <stdio.h>
int main(void)
{
    volatile double x = 0.5, y = -1.25;
    printf("%.17g %.17g %.17g %.17g\n", sin(x), cos(y), sqrt(x), atan2(x, y));
    return 0;
}
"""


def test_libm_probe_runs_under_qemu_after_the_patch(tmp_path):
    """glibc's static libm has ISA 3.0 mffs forms (qemu-ppc 7.2: SIGILL); patched, the probe runs and
    prints the correctly rounded values. gcc -mcpu=750 output itself never has them."""
    require_toolchain()
    source = tmp_path / "probe.c"
    source.write_text(PROBE)
    obj, exe = tmp_path / "probe.o", tmp_path / "probe"
    subprocess.run(["powerpc-linux-gnu-gcc", *toolchain.PPC750.flags, "-c", str(source), "-o", str(obj)], check=True)
    subprocess.run(["powerpc-linux-gnu-gcc", *toolchain.PPC750.flags, "-static", str(obj), "-lm", "-o", str(exe)],
                   check=True)
    linked = elf.ElfFile.read(exe)
    assert (linked.bits, linked.endian, linked.machine) == (32, ">", toolchain.EM_PPC)
    assert elf.find_isa3_mffs(obj) == []
    found = elf.find_isa3_mffs(exe)
    assert found and all(name in {".text", "__libc_freeres_fn"} for name, _, _ in found)
    assert elf.patch_isa3_mffs(exe) == len(found)
    assert elf.find_isa3_mffs(exe) == [] and elf.patch_isa3_mffs(exe) == 0
    result = subprocess.run(list(toolchain.PPC750.runner) + [str(exe)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    values = [float(v) for v in result.stdout.split()]
    assert values == [math.sin(0.5), math.cos(-1.25), math.sqrt(0.5), math.atan2(0.5, -1.25)]


# --------------------------------------------------------------------------- ELF reading

def nm_sizes(nm: str, path) -> dict[str, int]:
    out = subprocess.run([nm, "-S", "--defined-only", str(path)], capture_output=True, text=True, check=True).stdout
    sizes = {}
    for line in out.splitlines():
        fields = line.split()
        if len(fields) == 4 and fields[2] in "tT":
            sizes[fields[3]] = int(fields[1], 16)
    return sizes


def test_elf_reader_agrees_with_nm(tmp_path):
    require_toolchain()
    directory = generate(tmp_path, "planar2")
    for chain, nm in ((toolchain.HOST, "nm"), (toolchain.PPC750, "powerpc-linux-gnu-nm")):
        obj = driver.compile_object(directory, tmp_path / chain.name, chain)
        sizes = elf.object_sizes(obj, chain)
        assert {k: v for k, v in sizes.functions.items() if v} == nm_sizes(nm, obj)
        assert sizes.function("planar2_step") > 0 and sizes.function("planar2_control_law") > 0
        assert sizes.data == 0 and sizes.bss == 0  # no variables in the controller
        assert elf.ElfFile.read(obj).machine == chain.machine


# --------------------------------------------------------------------------- the controller

@pytest.fixture(scope="module")
def planar2_case():
    robot = load_robot("planar2")
    vectors = make_vectors(robot, 30, 200, seed=11)
    return robot, vectors, reference_outputs(robot, table2(robot), vectors, jobs=2)


def test_planar2_on_ppc750_matches_host_and_reference(planar2_case):
    require_toolchain()
    robot, vectors, ref = planar2_case
    report = verify_controller(robot, table2(robot), target="ppc750", vectors=vectors, reference=ref)
    assert report.passed, report.table()
    ppc_host = [r for r in report.rows if r.build == "double ppc750" and r.against.endswith(" build")]
    assert len(ppc_host) == 7 and all(r.worst <= 1e-12 for r in ppc_host)
    assert report.patched_words["double ppc750"] > 0
    sizes = report.sizes
    assert set(sizes) == {"double ppc750", f"double {toolchain.HOST.name}"}
    for s in sizes.values():
        assert s.function("planar2_step") > 0 and s.function("planar2_control_law") > 0
    assert "-mcpu=750" in sizes["double ppc750"].flags and "-std=c89" in sizes["double ppc750"].flags


def test_native_driver_equals_cffi_build(planar2_case, tmp_path):
    """The C89 vector driver on the host gives what the cffi binding gives (double, same source)."""
    robot, vectors, _ = planar2_case
    directory = generate(tmp_path, "planar2")
    native = driver_outputs(driver.build_driver(directory, tmp_path / "host", toolchain.HOST), vectors)
    binding = controller_outputs(load_controller(directory), vectors)
    for row in compare(native, binding, build="driver", against="cffi", tolerance=1e-12):
        assert row.passed, row


def test_driver_rejects_a_wrong_robot(tmp_path):
    directory = generate(tmp_path, "planar2")
    build = driver.build_driver(directory, tmp_path / "host", toolchain.HOST)
    wrong = make_vectors(load_robot("rm10"), 1, 1)
    with pytest.raises(Exception, match="6 joints"):
        driver_outputs(build, wrong)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["rm10", "puma560", "rm10_diagonal"])
def test_models_on_ppc750_double_and_float(name):
    require_toolchain()
    robot = load_robot(name)
    report = verify_controller(robot, table2(robot), states=300, steps=1000, precision="float",
                                      target="ppc750", jobs=2)
    print(report.table())
    assert report.passed, report.table()
    host = f"{toolchain.HOST.name} build"
    assert report.worst("M", "double ppc750", host) <= 1e-12
    assert report.worst("step tau", "double ppc750", host) <= 1e-12
