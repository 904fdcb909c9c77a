"""The execution budget of a generated controller on a Cortex-M core: instructions, cycles, stack, size.

* Instructions: ``stepbench.c`` (the controller's source included, bare metal, the generated
  start-up and memory map) runs under ``qemu-system-arm`` with the ``insncount`` TCG plugin
  (``insncount.c``, built here with the host compiler), which records the instruction count each
  time the marker ``hinfgen_mark`` executes. Every run checks the plugin on a loop of a known count
  (2 n + 3 instructions) before it counts ``<p>_control_law``, ``<p>_step`` without and with every
  joint saturated, and one ``<p>_sincos``.
* Cycles: an estimate, ``instructions x CYCLES_PER_INSTRUCTION`` (1: no flash wait states, code
  and data in tightly coupled memory or cache; the M7 dual-issues some pairs, the M4F takes two
  cycles for an isolated load and 14 for a divide or square root, which the step does not use),
  at the core's typical clock (480 MHz M7, 168 MHz M4F), as a share of a 1 ms period. QEMU counts
  instructions, it does not model cycles (its DWT cycle counter reads 0).
* Stack: the worst case of ``<p>_step`` and of ``<p>_rt_cycle`` (with the example's SIL board
  adapter) from ``-fstack-usage`` and the call graph (:mod:`hinfgen.targets.stack`).
* Size: the code of ``<p>_step`` with its callees and the constants of ``<p>_hinf.c``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.resources
import json
import os
import re
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from ..util.cache import cache_root
from ..util.errors import HinfgenError
from . import cortexm, elf, stack
from .toolchain import HOST, compile_source

CYCLES_PER_INSTRUCTION = 1.0
PERIOD = 1e-3
#: The plugin's self-check: hinfgen_probe_loop(n) spans 2 n + 3 instructions between its marks.
PROBE_LOOPS = (10, 1000)
#: Functions of <p>_hinf.c that a step never calls.
NOT_CALLED_BY_STEP = ("mass_matrix", "coriolis_matrix", "init")


def _package_file(name: str) -> Path:
    path = importlib.resources.files("hinfgen.targets") / name
    if not path.is_file():
        raise HinfgenError(f"{path}: missing from the installation (package data of hinfgen.targets)")
    return Path(str(path))


def plugin() -> Path:
    """The insncount plugin as a shared object, built once per source and compiler (cached)."""
    source = _package_file("insncount.c")
    key = hashlib.sha256(source.read_bytes() + HOST.cc.encode()).hexdigest()[:20]
    built = cache_root() / "insncount" / f"insncount-{key}.so"
    if built.exists():
        return built
    built.parent.mkdir(parents=True, exist_ok=True)
    staging = built.with_name(built.name + ".tmp")
    command = [HOST.cc, "-O2", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror", str(source), "-o", str(staging)]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise HinfgenError(f"building the QEMU plugin failed:\n{' '.join(command)}\n{result.stderr[-3000:]}")
    staging.replace(built)
    return built


def run_with_counter(
    core: cortexm.Core, executable: Path, work: Path, marker: str = "hinfgen_mark", timeout: float = 300.0
) -> tuple[list[int], str]:
    """Run ``executable`` on ``core`` under the plugin; (the count at each mark, its stdout)."""
    symbols = {s.name: s.value for s in elf.ElfFile.read(executable).symbols() if s.kind in ("FUNC", "NOTYPE")}
    if marker not in symbols:
        raise HinfgenError(f"{executable}: no symbol {marker}")
    counts = work / "counts.txt"
    command = [
        *cortexm.qemu_command(
            core, "-plugin", f"{plugin()},marker={symbols[marker] & ~1:#x},out={counts}", "-d", "plugin"
        ),
        str(executable),
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    if result.returncode != 0 or not counts.exists():
        raise HinfgenError(f"{' '.join(command)}: exit status {result.returncode}\n{result.stderr[-3000:]}")
    lines = counts.read_text().splitlines()
    if not lines or not lines[-1].startswith("total "):
        raise HinfgenError(f"{counts}: the plugin's output is incomplete")
    return [int(v) for v in lines[:-1]], result.stdout


@dataclasses.dataclass(frozen=True)
class Budget:
    """Measured on one core and precision (module docstring)."""

    core: str
    precision: str
    compiler: str
    flags: tuple[str, ...]
    clock_hz: float
    law: int  # instructions of <p>_control_law
    step: int  # <p>_step, no joint saturated
    step_saturated: int  # <p>_step, every joint saturated
    saturated_joints: int  # in the saturated step
    sincos: int  # one <p>_sincos (0 when the robot has no revolute joint)
    sincos_calls: int  # in one control law
    stack_step: int
    stack_rt_cycle: int
    stack_path_step: tuple[tuple[str, int], ...]
    stack_path_rt_cycle: tuple[tuple[str, int], ...]
    code_step: int  # bytes: <p>_step and every function it can call
    constants: int  # bytes of .rodata of <p>_hinf.c

    def cycles(self, instructions: int) -> float:
        return instructions * CYCLES_PER_INSTRUCTION

    def share(self, instructions: int) -> float:
        """The estimated share of a 1 ms period."""
        return self.cycles(instructions) / (self.clock_hz * PERIOD)

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["share_step"] = self.share(self.step)
        data["share_step_saturated"] = self.share(self.step_saturated)
        return data


def _compile(core: cortexm.Core, source: Path, obj: Path, includes, defines=(), extra=()) -> Path:
    tc = core.toolchain()
    tc = dataclasses.replace(tc, flags=tc.flags + tuple(extra))
    return compile_source(tc, source, obj, list(includes), defines)


def _link(core: cortexm.Core, objects, script: Path, exe: Path) -> Path:
    tc = core.toolchain()
    command = [tc.cc, *tc.flags, *tc.link_flags, "-T", str(script), *map(str, objects), "-lm", "-o", str(exe)]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise HinfgenError(f"{core.name}: linking failed:\n{' '.join(command)}\n{result.stderr[-3000:]}")
    return exe


def count_instructions(directory: Path, p: str, core: cortexm.Core, work: Path) -> dict:
    """Run ``stepbench.c`` for the controller ``p`` in ``directory``; the counts (module docstring)."""
    source = (directory / f"{p}_hinf.c").read_text()
    has_sincos = f"void {p}_sincos(" in source
    defines = (f"HP={p}", f"HPU={p.upper()}") + (("HINFGEN_HAS_SINCOS",) if has_sincos else ())
    bench = _compile(core, _package_file("stepbench.c"), work / "stepbench.o", [directory], defines)
    startup = _compile(core, directory / cortexm.startup_file(p), work / "startup.o", [directory])
    exe = _link(core, [startup, bench], directory / cortexm.linker_script(p), work / "stepbench.elf")
    marks, stdout = run_with_counter(core, exe, work)
    pairs = [marks[i + 1] - marks[i] for i in range(0, len(marks) - 1, 2)]
    if len(marks) != 14:
        raise HinfgenError(f"stepbench: {len(marks)} marks recorded, expected 14")
    for n, got in zip(PROBE_LOOPS, pairs):
        if got != 2 * n + 3:
            raise HinfgenError(f"insncount: the probe loop of {n} iterations counted {got}, not {2 * n + 3}")
    match = re.search(r"stepbench (\d+) (-?\d+) (\d+) (-?\d+) (\d+)", stdout)
    if not match:
        raise HinfgenError(f"stepbench printed no summary:\n{stdout[-2000:]}")
    _, code, sat_normal, code_sat, sat_sat = map(int, match.groups())
    if code != 0 or code_sat != 0 or sat_normal != 0:
        raise HinfgenError(f"stepbench: unexpected step results {match.group(0)}")
    mark = pairs[2]
    return {
        "law": pairs[4] - mark,
        "step": pairs[5] - mark,
        "step_saturated": pairs[6] - mark,
        "saturated_joints": sat_sat,
        "sincos": pairs[3] - mark if has_sincos else 0,
        "sincos_calls": source.split(f"void {p}_control_law(", 1)[1].split("\n}\n", 1)[0].count(f"{p}_sincos("),
    }


EXAMPLE_SOURCES = (
    "{p}_hinf.c",
    "{p}_rt.c",
    "{p}_traj.c",
    "{p}_excite.c",
    "{p}_board_sil.c",
    "{p}_cortexm_main.c",
    "{p}_cortexm_startup.c",
)


def stack_bounds(
    directory: Path, p: str, core: cortexm.Core, work: Path, roots: tuple[str, ...] = ("step", "rt_cycle")
) -> dict[str, stack.StackBound]:
    """Worst-case stacks of ``<p>_<root>`` in the example program of ``directory`` (module docstring)."""
    objects, su, ci = [], [], []
    for name in EXAMPLE_SOURCES:
        source = directory / name.format(p=p)
        if not source.exists():
            continue  # only a build with --reference has <p>_excite.c
        obj = work / (source.stem + ".o")
        _compile(
            core,
            source,
            obj,
            [directory],
            extra=("-fstack-usage", "-fcallgraph-info=su", "-dumpbase", str(work / source.name)),
        )
        objects.append(obj)
        su.append(work / (source.name + ".su"))
        ci.append(work / (source.name + ".ci"))
    exe = _link(core, objects, directory / cortexm.linker_script(p), work / "example.elf")
    frames, calls = stack.read_su(su), stack.read_ci(ci)
    external = {callee for callees in calls.values() for callee in callees if callee not in frames}
    lib_frames, lib_calls, unbounded = stack.library_frames(stack.disassemble("arm-none-eabi-objdump", exe), external)
    frames = {**lib_frames, **frames}
    calls = {**lib_calls, **{k: v for k, v in calls.items() if k in frames and frames[k].origin == "su"}}
    return {root: stack.worst_case(f"{p}_{root}", frames, calls, unbounded) for root in roots}


def measure(directory, p: str, core: cortexm.Core, precision: str) -> Budget:
    """Instructions, stack and sizes of the generated Cortex-M controller ``p`` in ``directory``."""
    cortexm.require_tools()
    directory = Path(directory)
    with tempfile.TemporaryDirectory(prefix=f"hinfgen-budget-{core.name}-") as tmp:
        work = Path(tmp)
        (work / "count").mkdir()
        counts = count_instructions(directory, p, core, work / "count")
        (work / "stack").mkdir()
        bounds = stack_bounds(directory, p, core, work / "stack")
        obj = _compile(core, directory / f"{p}_hinf.c", work / "hinf.o", [directory])
        sizes = elf.object_sizes(obj, core.toolchain())
    others = {f"{p}_{name}" for name in NOT_CALLED_BY_STEP}
    tc = core.toolchain()
    return Budget(
        core.name,
        precision,
        compiler_version(tc.cc),
        tc.flags,
        core.clock_hz,
        **counts,
        stack_step=bounds["step"].bytes,
        stack_rt_cycle=bounds["rt_cycle"].bytes,
        stack_path_step=bounds["step"].path,
        stack_path_rt_cycle=bounds["rt_cycle"].path,
        code_step=sum(v for k, v in sizes.functions.items() if k not in others),
        constants=sizes.rodata,
    )


def compiler_version(cc: str) -> str:
    result = subprocess.run([cc, "-dumpfullversion"], capture_output=True, text=True)
    return f"{cc} {result.stdout.strip()}".strip()


#: Part of the cache key of :func:`header_figures`: bump it when what is stored changes.
HEADER_CACHE_FORMAT = "1"


@dataclasses.dataclass(frozen=True)
class HeaderFigures:
    """What the header of a Cortex-M controller states: measured without running anything."""

    compiler: str = ""
    flags: tuple[str, ...] = ()
    stack_step: int = 0
    stack_rt_cycle: int = 0
    stack_libm: int = 0  # of stack_step: the C library's functions on the deepest path
    code_step: int = 0
    constants: int = 0
    missing: str = ""

    @property
    def code_flags(self) -> tuple[str, ...]:
        return tuple(f for f in self.flags if not f.startswith(("-W", "-pedantic")))


def header_figures(prefix: str, files: dict[str, str], core: cortexm.Core) -> HeaderFigures:
    """Stack bounds and sizes of the rendered ``files`` on ``core`` (cached by their text)."""
    if cortexm.missing_tools():
        return HeaderFigures(
            missing=f"{cortexm.missing_tools()[0]} not found (apt-get install {' '.join(cortexm.APT_PACKAGES)})"
        )
    tc = core.toolchain()
    build = subprocess.run([tc.cc, "--version"], capture_output=True, text=True).stdout.splitlines()[:1]
    key = hashlib.sha256(
        "\0".join(
            [HEADER_CACHE_FORMAT, core.name, *build, *tc.flags, *(f"{k}\0{v}" for k, v in sorted(files.items()))]
        ).encode()
    ).hexdigest()
    cached = cache_root() / "cortexm" / f"{key}.json"
    if cached.exists():
        try:
            stored: dict[str, Any] = json.loads(cached.read_text())
            fields: dict[str, Any] = {k: tuple(v) if k == "flags" else v for k, v in stored.items()}
            return HeaderFigures(**fields)
        except (ValueError, TypeError):
            pass  # a damaged entry: measure again
    with tempfile.TemporaryDirectory(prefix=f"hinfgen-{core.name}-") as tmp:
        directory = Path(tmp) / "src"
        directory.mkdir()
        for name, text in files.items():
            (directory / name).write_text(text)
        (Path(tmp) / "stack").mkdir()
        bounds = stack_bounds(directory, prefix, core, Path(tmp) / "stack")
        obj = _compile(core, directory / f"{prefix}_hinf.c", Path(tmp) / "hinf.o", [directory])
        sizes = elf.object_sizes(obj, tc)
    others = {f"{prefix}_{name}" for name in NOT_CALLED_BY_STEP}
    step = bounds["step"]
    result = HeaderFigures(
        compiler_version(tc.cc),
        tc.flags,
        step.bytes,
        bounds["rt_cycle"].bytes,
        sum(b for name, b in step.path if not name.startswith(prefix)),
        sum(v for k, v in sizes.functions.items() if k not in others),
        sizes.rodata,
    )
    cached.parent.mkdir(parents=True, exist_ok=True)
    staging = cached.with_name(f"{key}.{os.getpid()}.tmp")
    staging.write_text(json.dumps(dataclasses.asdict(result), sort_keys=True))
    staging.replace(cached)
    return result
