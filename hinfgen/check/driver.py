"""Build a generated controller with the test-vector driver (``vectors.c``) for a toolchain and run it.

The host build may run under AddressSanitizer and UndefinedBehaviorSanitizer; the PowerPC 750 build
runs under ``qemu-ppc`` after its objects are checked for, and its linked binary cleared of, the
ISA 3.0 ``mffs`` forms the 750 does not have (``targets.elf``).
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import os
import resource
import signal
import subprocess
from pathlib import Path

from ..targets import cortexm
from ..targets.elf import ElfFile, ObjectSizes, find_isa3_mffs, object_sizes, patch_isa3_mffs
from ..targets.toolchain import EM_PPC, HOST, Toolchain, compile_source, require
from ..util.errors import HinfgenError
from .binding import read_prefix


def driver_source() -> Path:
    """The test-vector driver ``hinfgen/check/vectors.c``."""
    path = importlib.resources.files("hinfgen.check") / "vectors.c"
    if not path.is_file():
        raise HinfgenError(
            f"{path}: the vector driver is missing from the installation (package data of hinfgen.check)"
        )
    return Path(str(path))


def compile_object(directory, work, toolchain: Toolchain = HOST) -> Path:
    """Compile ``<p>_hinf.c`` of a generated controller with ``toolchain``; the object's path."""
    require(dataclasses.replace(toolchain, runner=()))
    directory, work = Path(directory), Path(work)
    p, _, _ = read_prefix(directory)
    work.mkdir(parents=True, exist_ok=True)
    return compile_source(toolchain, directory / f"{p}_hinf.c", work / f"{p}_hinf.{toolchain.name}.o", [directory])


@dataclasses.dataclass(frozen=True)
class DriverBuild:
    """A linked driver executable and what went into it."""

    toolchain: Toolchain
    executable: Path
    controller_object: Path
    driver_object: Path
    patched_words: int  # ISA 3.0 mffs words cleared in the linked binary (PowerPC only)

    def sizes(self) -> ObjectSizes:
        return object_sizes(self.controller_object, self.toolchain)


def build_driver(directory, work, toolchain: Toolchain = HOST) -> DriverBuild:
    """Compile the controller in ``directory`` and the vector driver with ``toolchain``, link them
    into ``work``; for the PowerPC, check the objects and patch the binary (module docstring)."""
    require(toolchain)
    directory, work = Path(directory), Path(work)
    p, _, _ = read_prefix(directory)
    bare_metal = toolchain.machine == cortexm.EM_ARM
    controller = compile_object(directory, work, toolchain)
    defines = (f"HP={p}", f"HPU={p.upper()}") + ((f'HINFGEN_VECTORS_FILE="{VECTORS_FILE}"',) if bare_metal else ())
    driver = compile_source(
        toolchain, driver_source(), work / f"vectors.{toolchain.name}.o", [directory], defines=defines
    )
    extra: list[str] = []
    if bare_metal:  # the generated start-up and memory map of the Cortex-M example
        startup = compile_source(
            toolchain, directory / cortexm.startup_file(p), work / f"startup.{toolchain.name}.o", [directory]
        )
        extra = [str(startup), "-T", str(directory / cortexm.linker_script(p))]
    if toolchain.machine is not None:
        for obj in (controller, driver):
            machine = ElfFile.read(obj).machine
            if machine != toolchain.machine:
                raise HinfgenError(f"{obj}: ELF machine {machine}, expected {toolchain.machine}")
    patched = 0
    if toolchain.machine == EM_PPC:
        for obj in (controller, driver):
            found = find_isa3_mffs(obj)
            if found:
                raise HinfgenError(
                    f"{obj}: contains {len(found)} ISA 3.0 mffs instruction(s) (first "
                    f"0x{found[0][2]:08x} in {found[0][0]}), which a PowerPC 750 does not have"
                )
    exe = work / f"vectors-{p}.{toolchain.name}"
    command = [
        toolchain.cc,
        *toolchain.flags,
        *toolchain.link_flags,
        *extra,
        str(driver),
        str(controller),
        "-lm",
        "-o",
        str(exe),
    ]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise HinfgenError(f"{toolchain.name}: linking failed:\n{' '.join(command)}\n{result.stderr[:4000]}")
    if toolchain.machine == EM_PPC:
        patched = patch_isa3_mffs(exe)
    return DriverBuild(toolchain, exe, controller, driver, patched)


#: The input file of a bare-metal driver, in its executable's directory (QEMU runs there).
VECTORS_FILE = "vectors.txt"


def _no_core_dumps() -> None:
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def run_driver(build: DriverBuild, vectors: str, timeout: float = 600.0) -> str:
    """Run the driver on the text ``vectors``; its standard output. Raises on any failure,
    including any output on standard error (a sanitizer report)."""
    command = [*build.toolchain.runner, str(build.executable)]
    env = dict(os.environ, **dict(build.toolchain.env))
    text_input: str | None = vectors
    stdin: int | None = None
    cwd: Path | None = None
    if build.toolchain.machine == cortexm.EM_ARM:  # semihosting reads the vectors from a host file
        (build.executable.parent / VECTORS_FILE).write_text(vectors)
        text_input, stdin, cwd = None, subprocess.DEVNULL, build.executable.parent
    try:
        result = subprocess.run(
            command,
            input=text_input,
            stdin=stdin,
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            preexec_fn=_no_core_dumps,
        )
    except subprocess.TimeoutExpired as err:
        raise HinfgenError(f"{build.toolchain.name}: {' '.join(command)} timed out after {timeout:g} s") from err
    if result.returncode != 0 or result.stderr.strip():
        code = result.returncode
        why = f"exit status {code}"
        if code < 0 or code > 128:
            number = -code if code < 0 else code - 128
            try:
                why = f"killed by {signal.Signals(number).name}"
            except ValueError:
                pass
            if number == signal.SIGILL and build.toolchain.emulated:
                why += " (an instruction the emulated processor does not have; see hinfgen.targets.elf)"
        raise HinfgenError(f"{build.toolchain.name}: {' '.join(command)}: {why}\n{result.stderr[-4000:]}")
    return result.stdout
