"""The PowerPC 750 object size of a generated controller, for its header (the DS1103 target).

The DS1103's processor is a PowerPC 750. ``measure`` compiles the rendered
``<p>_hinf.c`` with the cross compiler of ``cross.PPC750`` (``-mcpu=750``, the
embedded flags) and reads the code sizes from the object (``cross.object_sizes``):
``<p>_step`` with everything it calls (the law, the gravity of the safe torque,
the helpers; not the model matrices or ``<p>_init``) and the constants. The
numbers are those of that compiler version, which the header names with them.
Results are cached under ``cache_root()/ppc750``, keyed by the source text and the
compiler, so regenerating the same controller does not compile again.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Callable

from . import cross
from .binding import cache_root

#: Functions of the object that the step never calls.
NOT_CALLED_BY_STEP = ("mass_matrix", "coriolis_matrix", "init")


@dataclasses.dataclass(frozen=True)
class Footprint:
    """Measured PowerPC 750 sizes in bytes, or why they are missing."""

    compiler: str = ""  # first line of ``<cc> --version``
    flags: tuple[str, ...] = ()
    step_total: int = 0  # <p>_step and every function it can call
    step: int = 0
    control_law: int = 0
    constants: int = 0  # read-only data: the sin/cos table, torque limits, literals
    missing: str = ""  # set when nothing was measured

    @property
    def code_flags(self) -> tuple[str, ...]:
        """The flags that shape the code (not the warning options)."""
        return tuple(f for f in self.flags if not f.startswith(("-W", "-pedantic")))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _compiler_version(cc: str) -> str:
    result = subprocess.run([cc, "--version"], capture_output=True, text=True)
    return result.stdout.splitlines()[0].strip() if result.returncode == 0 and result.stdout else cc


def measure(prefix: str, files: dict[str, str], on_compile: Callable[[str], None] | None = None) -> Footprint:
    """Sizes of ``<prefix>_hinf.c`` (with its header) from ``files`` (name -> text)."""
    toolchain = dataclasses.replace(cross.PPC750, runner=())
    missing = cross.missing_tools(toolchain)
    if missing:
        return Footprint(missing=f"{missing[0]} not found (apt-get install {cross.APT_PACKAGES[0]})")
    compiler = _compiler_version(toolchain.cc)
    source, header = files[f"{prefix}_hinf.c"], files[f"{prefix}_hinf.h"]
    key = hashlib.sha256("\0".join([compiler, *toolchain.flags, source, header]).encode()).hexdigest()
    cached = cache_root() / "ppc750" / f"{key}.json"
    if cached.exists():
        return Footprint(**{k: tuple(v) if k == "flags" else v for k, v in json.loads(cached.read_text()).items()})
    if on_compile:
        on_compile(f"{toolchain.cc} {' '.join(toolchain.flags)}")
    with tempfile.TemporaryDirectory(prefix="hinfgen-ppc750-") as work:
        directory = Path(work)
        (directory / f"{prefix}_hinf.c").write_text(source)
        (directory / f"{prefix}_hinf.h").write_text(header)
        sizes = cross.object_sizes(cross.compile_object(directory, directory, toolchain), toolchain)
    others = {f"{prefix}_{name}" for name in NOT_CALLED_BY_STEP}
    result = Footprint(compiler=compiler, flags=toolchain.flags,
                       step_total=sum(v for k, v in sizes.functions.items() if k not in others),
                       step=sizes.function(f"{prefix}_step"), control_law=sizes.function(f"{prefix}_control_law"),
                       constants=sizes.rodata)
    cached.parent.mkdir(parents=True, exist_ok=True)
    staging = cached.with_name(f"{key}.{os.getpid()}.tmp")
    staging.write_text(json.dumps(result.to_dict(), sort_keys=True))
    staging.replace(cached)
    return result
