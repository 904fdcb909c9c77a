"""The PowerPC 750 object size in the header of a DS1103 controller (footprint.py)."""
from __future__ import annotations

import dataclasses
import re
import shutil

import pytest

from hinfgen.codegen import render as codegen
from hinfgen.check import driver
from hinfgen.targets import elf, footprint, toolchain
from hinfgen.design.closed_form import particular_design
from hinfgen.robot.robotfile import load_robot
from hinfgen.codegen.spec import ControllerSpec


def ds1103_spec(name: str = "planar2") -> ControllerSpec:
    robot = load_robot(name)
    return ControllerSpec(robot, particular_design(robot.ndof, 0.5, 1.0, 3.0, 0.4), target="ds1103")


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HINFGEN_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_header_states_the_measured_size(fresh_cache, tmp_path):
    if shutil.which(toolchain.PPC750.cc) is None:
        pytest.fail(f"{toolchain.PPC750.cc} is not installed (.ci/run installs it)")
    compiles = []
    rendered = codegen.render(ds1103_spec(), on_compile=compiles.append)
    assert len(compiles) == 1
    out = codegen.write(rendered, tmp_path / "planar2")
    header = (out / "planar2_hinf.h").read_text()
    # an independent compile of the written files gives the numbers the header states
    sizes = elf.object_sizes(driver.compile_object(out, tmp_path / "obj", toolchain.PPC750), toolchain.PPC750)
    stated = re.search(r"planar2_step with everything it calls (\d+) bytes of code\s+\*\s+"
                       r"\(planar2_control_law (\d+), planar2_step (\d+)\), plus (\d+) bytes of constants", header)
    assert stated, header[:2500]
    total, law, step, constants = map(int, stated.groups())
    assert law == sizes.function("planar2_control_law") > 0
    assert step == sizes.function("planar2_step") > 0
    assert constants == sizes.rodata
    assert law + step < total == sum(v for k, v in sizes.functions.items()
                                     if k not in {"planar2_mass_matrix", "planar2_coriolis_matrix", "planar2_init"})
    assert "-mcpu=750 -O2 -std=c89" in header and rendered.ppc750.compiler in header
    # the same controller again: the cached result, the same bytes, no compile
    again = codegen.render(ds1103_spec(), on_compile=compiles.append)
    assert len(compiles) == 1 and again.files == rendered.files


def test_missing_cross_compiler_is_stated_not_fatal(fresh_cache, monkeypatch):
    monkeypatch.setattr(footprint, "PPC750", dataclasses.replace(toolchain.PPC750, cc="no-such-powerpc-gcc"))
    rendered = codegen.render(ds1103_spec())
    header = rendered.files["planar2_hinf.h"]
    assert "PowerPC 750: not measured (no-such-powerpc-gcc not found (apt-get install gcc-powerpc-linux-gnu))" in header
    assert rendered.ppc750.missing and not fresh_cache.exists()


def test_host_target_does_not_compile(fresh_cache):
    spec = dataclasses.replace(ds1103_spec(), target="host")
    rendered = codegen.render(spec, on_compile=lambda command: pytest.fail(f"compiled: {command}"))
    assert rendered.ppc750 is None and "PowerPC 750" not in rendered.files["planar2_hinf.h"]


def test_damaged_cache_entry_is_measured_again(fresh_cache):
    if shutil.which(toolchain.PPC750.cc) is None:
        pytest.fail(f"{toolchain.PPC750.cc} is not installed (.ci/run installs it)")
    first = codegen.render(ds1103_spec())
    for entry in (fresh_cache / "ppc750").glob("*/footprint.json"):
        entry.write_text("{not json")
    compiles = []
    again = codegen.render(ds1103_spec(), on_compile=compiles.append)
    assert len(compiles) == 1 and again.files == first.files
