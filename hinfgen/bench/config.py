"""What a benchmark run is given (``Config``: robots, rounds, output) and how it runs its tools: timed subprocesses, versions, errors."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time
from pathlib import Path

from ..util.errors import HinfgenError

ROOT = Path(__file__).resolve().parents[2]


KUKA7 = ROOT / "bench" / "robots" / "kuka7.yaml"


DEFAULT_ROBOTS = ("puma560", "rm10", str(KUKA7))


TABLE2 = (0.5, 1.0, 3.0, 0.4)  # w1, w2, w3, wu: a = 4, b = 6, r = 6.25


CFLAGS = ("-O2", "-std=c99")


PPC = ("powerpc-linux-gnu-gcc", "-mcpu=750", "-O2")


TOLERANCE = 1e-10


class BenchError(HinfgenError):
    """The benchmark could not be run, or a baseline disagreed with our C."""


@dataclasses.dataclass
class Config:
    robots: tuple[str, ...] = DEFAULT_ROBOTS
    out: Path | None = ROOT / "bench"
    sympy: bool = True
    sympy_timeout: float = 300.0
    pinocchio: bool | None = None  # None: when installed
    states: int = 64
    batches: int = 2000
    rounds: int = 20
    warmup: int = 50
    check_states: int = 16
    repeats: int = 3  # in-process derive/render timings and `hinfgen generate` runs
    generate_cli: bool = True  # time the `hinfgen generate` command (a fresh Python each run)
    seed: int = 20020721
    cpu: int | None = None  # pin the timed executable to this CPU (default: the last one)
    reduction: str | None = None
    base: str | None = None
    tip: str | None = None
    verbose: bool = True


def _say(config: Config, message: str) -> None:
    if config.verbose:
        print(message, file=sys.stderr, flush=True)


def _run(command: list[str], *, what: str, timeout: float | None = None, **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, **kwargs)
    if result.returncode != 0:
        raise BenchError(f"{what} failed ({result.returncode}):\n{' '.join(command)}\n{result.stdout}{result.stderr}")
    return result


def _timed(command: list[str], *, what: str, **kwargs) -> float:
    start = time.perf_counter()
    _run(command, what=what, **kwargs)
    return time.perf_counter() - start


def _timed_cpu(command: list[str], *, what: str) -> tuple[float, float]:
    """Wall and CPU (user + sys of the child) seconds of one command."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall = _timed(command, what=what)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _version(tool: str) -> str:
    try:
        return subprocess.run([tool, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        return "not found"
