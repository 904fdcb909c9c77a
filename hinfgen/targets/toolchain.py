"""The C toolchains a generated controller is built with: the host, sanitizers, the PowerPC 750.

Toolchains: ``apt-get install gcc-powerpc-linux-gnu
libc6-dev-powerpc-cross qemu-user`` gives ``powerpc-linux-gnu-gcc`` and ``qemu-ppc``. The 750 build
(the DS1103's processor family) is C89, pedantic, warnings as errors, ``-mcpu=750``, linked
``-static`` so that it runs under ``qemu-ppc`` without a PowerPC sysroot. :func:`compile_source`
runs one compile and turns a failure into a clear error.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import shutil
import subprocess
from pathlib import Path

from ..util.errors import HinfgenError

#: Debian packages that provide the PowerPC cross compiler, its static C library and qemu-ppc.
APT_PACKAGES = ("gcc-powerpc-linux-gnu", "libc6-dev-powerpc-cross", "qemu-user")


#: The embedded contract: C89, pedantic, every warning an error.
C_FLAGS = ("-O2", "-std=c89", "-pedantic", "-Wall", "-Wextra", "-Werror")


EM_PPC = 20


EM_X86_64 = 62


@dataclasses.dataclass(frozen=True)
class Toolchain:
    """A C compiler, its flags, and how to run what it links (``runner`` + executable)."""

    name: str  # shown in reports: 'x86-64', 'ppc750', ...
    cc: str
    flags: tuple[str, ...]  # compile flags (the link step gets them too)
    link_flags: tuple[str, ...] = ()
    runner: tuple[str, ...] = ()
    machine: int | None = None  # expected ELF e_machine of the objects
    env: tuple[tuple[str, str], ...] = ()  # extra environment of the run

    @property
    def emulated(self) -> bool:
        return bool(self.runner)


def _host_name() -> str:
    machine = platform.machine().lower()
    return {"x86_64": "x86-64", "amd64": "x86-64"}.get(machine, machine or "host")


HOST = Toolchain(
    _host_name(), os.environ.get("CC", "cc"), C_FLAGS, machine=EM_X86_64 if _host_name() == "x86-64" else None
)


PPC750 = Toolchain(
    "ppc750",
    "powerpc-linux-gnu-gcc",
    ("-mcpu=750", *C_FLAGS),
    link_flags=("-static",),
    runner=("qemu-ppc", "-cpu", "750"),
    machine=EM_PPC,
)


def sanitizer_toolchain(base: Toolchain = HOST) -> Toolchain:
    """``base`` with AddressSanitizer and UndefinedBehaviorSanitizer, every report fatal."""
    sanitize = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g")
    flags = tuple(f for f in base.flags if not f.startswith("-O")) + ("-O1", *sanitize)
    # LeakSanitizer is off: it needs ptrace, which containers often forbid, and the controller has
    # no heap (test_codegen checks that it calls nothing but libm)
    env = (
        ("ASAN_OPTIONS", "abort_on_error=0:detect_leaks=0:halt_on_error=1"),
        ("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1"),
    )
    return dataclasses.replace(
        base, name=f"{base.name}+asan+ubsan", flags=flags, link_flags=base.link_flags + sanitize, env=env
    )


def missing_tools(toolchain: Toolchain) -> list[str]:
    """The programs of ``toolchain`` that are not on PATH."""
    programs = [toolchain.cc] + ([toolchain.runner[0]] if toolchain.runner else [])
    return [p for p in programs if shutil.which(p) is None]


def require(toolchain: Toolchain) -> None:
    missing = missing_tools(toolchain)
    if missing:
        hint = f" (apt-get install {' '.join(APT_PACKAGES)})" if toolchain.emulated else ""
        raise HinfgenError(f"{toolchain.name}: {', '.join(missing)} not found{hint}")


def compile_source(toolchain: Toolchain, source: Path, obj: Path, includes: list[Path], defines=()) -> Path:
    command = [
        toolchain.cc,
        *toolchain.flags,
        *(f"-D{d}" for d in defines),
        *(f"-I{d}" for d in includes),
        "-c",
        str(source),
        "-o",
        str(obj),
    ]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise HinfgenError(
            f"{toolchain.name}: compiling {source.name} failed:\n{' '.join(command)}\n{result.stderr[:4000]}"
        )
    return obj
