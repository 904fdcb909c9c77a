"""The Cortex-M7 and Cortex-M4F targets: arm-none-eabi-gcc, newlib, and QEMU's mps2 boards.

Toolchain and emulator: Debian's ``gcc-arm-none-eabi``, ``libnewlib-arm-none-eabi`` and
``qemu-system-arm``. The M7 (FPv5-D16) has double precision in hardware; the M4F (FPv4-SP-D16) has
single precision only, so a ``double`` controller would run on software floating point (many
times the instructions): hinfgen refuses it there (:func:`check_precision`). Programs are bare
metal (the generated ``<p>_cortexm_startup.c`` and ``<p>_cortexm.ld``), linked with newlib's
semihosting library (``--specs=rdimon.specs``): ``printf`` and ``fopen`` reach the host through
QEMU, and the program's exit status becomes QEMU's.

The clocks are those of typical parts (an STM32H7 M7 at 480 MHz, an STM32F4 M4F at 168 MHz); they
turn instruction counts into a cycle estimate (:mod:`hinfgen.targets.budget`), nothing else.
"""

from __future__ import annotations

import dataclasses
import shutil

from ..util.errors import HinfgenError
from .toolchain import C_FLAGS, Toolchain

#: Debian packages of the cross compiler, its C library and the emulator.
APT_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")

EM_ARM = 40

#: The embedded flags in C99: ISO mode keeps ``-ffp-contract=off`` (no fused multiply-add), as C89.
C99_FLAGS = tuple("-std=c99" if f == "-std=c89" else f for f in C_FLAGS)


#: Files of a generated Cortex-M directory that a bare-metal program links besides its own code.
def startup_file(prefix: str) -> str:
    return f"{prefix}_cortexm_startup.c"


def linker_script(prefix: str) -> str:
    return f"{prefix}_cortexm.ld"


@dataclasses.dataclass(frozen=True)
class Core:
    """One Cortex-M core: its compiler flags, the QEMU machine that models it, a typical clock."""

    name: str  # the --target value
    cpu_flags: tuple[str, ...]
    machine: str  # qemu-system-arm -M
    double_fpu: bool  # double precision in hardware
    clock_hz: float  # for the cycle estimate only
    part: str  # a typical part at that clock

    @property
    def precisions(self) -> tuple[str, ...]:
        return ("double", "float") if self.double_fpu else ("float",)

    def toolchain(self) -> Toolchain:
        """The embedded flags for this core (:data:`C_FLAGS`, C99 for the float functions ``sinf``,
        ``sqrtf``); its programs run under ``qemu-system-arm`` with semihosting (the executable
        follows ``-kernel``)."""
        return Toolchain(
            self.name,
            "arm-none-eabi-gcc",
            (*self.cpu_flags, *C99_FLAGS),
            link_flags=("--specs=rdimon.specs", "-nostartfiles"),
            runner=qemu_command(self),
            machine=EM_ARM,
        )


CORTEX_M7 = Core(
    "cortex-m7",
    ("-mcpu=cortex-m7", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv5-d16"),
    "mps2-an500",
    True,
    480e6,
    "STM32H7",
)
CORTEX_M4F = Core(
    "cortex-m4f",
    ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"),
    "mps2-an386",
    False,
    168e6,
    "STM32F4",
)
CORES = {core.name: core for core in (CORTEX_M7, CORTEX_M4F)}


def core(name: str) -> Core:
    try:
        return CORES[name]
    except KeyError:
        raise HinfgenError(f"unknown Cortex-M target {name!r}; allowed: {', '.join(CORES)}") from None


def check_precision(target: str, precision: str) -> None:
    """Refuse a double controller on a core without a double-precision FPU."""
    if target in CORES and precision not in CORES[target].precisions:
        raise HinfgenError(
            f"--target {target} with --precision {precision}: the {target}'s FPU (FPv4-SP-D16) is single "
            "precision only, so every double operation would be a call into the software floating-point "
            "library, many times the instructions of the hardware operation; use --precision float, or "
            "--target cortex-m7 (FPv5-D16, double in hardware)"
        )


def qemu_command(target: Core, *extra: str) -> tuple[str, ...]:
    """``qemu-system-arm`` for ``target`` with semihosting; the ELF file follows."""
    return (
        "qemu-system-arm",
        "-M",
        target.machine,
        "-nographic",
        "-monitor",
        "none",
        "-serial",
        "none",
        "-semihosting-config",
        "enable=on,target=native",
        *extra,
        "-kernel",
    )


def missing_tools() -> list[str]:
    return [p for p in ("arm-none-eabi-gcc", "qemu-system-arm") if shutil.which(p) is None]


def require_tools() -> None:
    missing = missing_tools()
    if missing:
        raise HinfgenError(f"{', '.join(missing)} not found (apt-get install {' '.join(APT_PACKAGES)})")
