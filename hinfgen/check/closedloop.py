"""The paper's experiment on an emulated Cortex-M core: the generated bare-metal example, float against double.

The example of a Cortex-M target (``<p>_cortexm_main.c``) runs ``<p>_rt_cycle`` in a SysTick
interrupt every DT against the SIL board's simulated robot (controller and plant in the build's
precision) along the paper's quintic (section 5) and one second of holding, and prints the
tracking error of the true plant position per joint. :func:`run_example` builds it with the
generated Makefile and runs it under ``qemu-system-arm -icount shift=0,sleep=off`` (one
instruction per nanosecond of virtual time, so SysTick and the run are deterministic);
:func:`compare_runs` gives what float changes against double in the closed loop.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
from pathlib import Path

from ..targets import cortexm
from ..util.errors import HinfgenError
from .binding import read_prefix

#: QEMU's deterministic clock: one instruction per ns of virtual time, no waiting for real time when idle.
ICOUNT = ("-icount", "shift=0,sleep=off")

_HEADER = re.compile(r"^CORTEXM (\w+): (\S+), (\w+), (\d+) periods")
_ROW = re.compile(r"^(\d+)\s+(\S+)\s+(\S+)$")
_VERDICT = re.compile(r"^CORTEXM \w+: (PASS|FAIL.*)$")


@dataclasses.dataclass(frozen=True)
class ExampleRun:
    """What the example printed: per joint max |e| and the final e (rad or m), and its verdict."""

    core: str
    precision: str
    periods: int
    e_max: tuple[float, ...]
    e_final: tuple[float, ...]
    verdict: str

    @property
    def passed(self) -> bool:
        return self.verdict == "PASS"

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def parse_output(text: str) -> ExampleRun:
    header, rows, verdict = None, [], None
    for line in text.splitlines():
        line = line.strip()
        header = header or _HEADER.match(line)
        row, end = _ROW.match(line), _VERDICT.match(line)
        if row:
            rows.append((float(row.group(2)), float(row.group(3))))
        if end:
            verdict = end.group(1)
    if header is None or verdict is None or not rows:
        raise HinfgenError(f"the Cortex-M example printed no summary:\n{text[-2000:]}")
    return ExampleRun(
        header.group(2),
        header.group(3),
        int(header.group(4)),
        tuple(r[0] for r in rows),
        tuple(r[1] for r in rows),
        verdict,
    )


def build_example(directory, core: cortexm.Core) -> Path:
    """``make <core>`` in a generated Cortex-M directory; the ELF file."""
    directory = Path(directory)
    p, _, _ = read_prefix(directory)
    result = subprocess.run(["make", "-s", "-C", str(directory), core.name], capture_output=True, text=True)
    if result.returncode != 0:
        raise HinfgenError(f"{core.name}: building the example in {directory} failed:\n{result.stderr[-4000:]}")
    return directory / f"{p}_cortexm.elf"


def run_example(directory, core: cortexm.Core, timeout: float = 600.0) -> ExampleRun:
    """Build and run the example of ``directory`` on ``core`` under QEMU."""
    elf = build_example(directory, core)
    command = [*cortexm.qemu_command(core, *ICOUNT), str(elf)]
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as err:
        raise HinfgenError(f"{core.name}: the example did not finish in {timeout:g} s") from err
    run = parse_output(result.stdout)
    if (result.returncode == 0) != run.passed:
        raise HinfgenError(
            f"{core.name}: exit status {result.returncode} with verdict {run.verdict!r}:\n{result.stderr[-2000:]}"
        )
    return run


def compare_runs(got: ExampleRun, ref: ExampleRun) -> dict:
    """Per joint: max |e| of both runs and their difference; the largest difference."""
    if len(got.e_max) != len(ref.e_max) or got.periods != ref.periods:
        raise HinfgenError("the two closed-loop runs do not belong to the same robot and duration")
    diff = [abs(a - b) for a, b in zip(got.e_max, ref.e_max)]
    final = [abs(a - b) for a, b in zip(got.e_final, ref.e_final)]
    return {
        "build": f"{got.precision} {got.core}",
        "against": f"{ref.precision} {ref.core}",
        "periods": got.periods,
        "e_max": list(got.e_max),
        "e_max_against": list(ref.e_max),
        "e_max_difference": diff,
        "largest_e_max_difference": max(diff),
        "largest_e_final_difference": max(final),
        "largest_e_max": max(ref.e_max),
        "passed": got.passed and ref.passed,
        "verdicts": [got.verdict, ref.verdict],
    }
