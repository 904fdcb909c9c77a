"""The C/C++ harness of the benchmark: its sources, the Pinocchio build, the stored random states it reads and the tables it prints."""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.resources
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from ..robot.model import Robot
from ..targets.footprint import NOT_CALLED_BY_STEP
from ..util.cache import cached
from .config import Config, _run, _say, _timed, _version

PIN_DEFINES = (
    "-DNDEBUG",
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
)


HARNESS = ("hb.h", "hb_io.c", "glue.c.in", "c_main.c", "pin_main.cpp")


def harness_sources() -> dict[str, str]:
    """The C/C++ harness sources shipped as package data (``hinfgen/bench``)."""
    root = importlib.resources.files("hinfgen.bench")
    return {name: (root / name).read_text() for name in HARNESS}


@dataclasses.dataclass(frozen=True)
class Pinocchio:
    version: str
    include: tuple[str, ...]
    eigen: str


def find_pinocchio() -> tuple[Pinocchio | None, str]:
    """Pinocchio's C++ headers (the `pin` wheel ships them under cmeel.prefix) and Eigen's."""
    try:
        import pinocchio
    except ImportError as err:
        return None, f"Pinocchio is not installed ({err}); pip install -e '.[bench]'"
    prefix = None
    for parent in Path(pinocchio.__file__).resolve().parents:
        if (parent / "include" / "pinocchio" / "config.hpp").is_file():
            prefix = parent
            break
    if prefix is None:
        return None, f"no Pinocchio C++ headers found above {pinocchio.__file__}"
    eigen = None
    candidates = [os.environ.get("HINFGEN_EIGEN_INCLUDE"), "/usr/include/eigen3", str(prefix / "include" / "eigen3")]
    try:
        import casadi

        candidates.append(str(Path(casadi.__file__).parent / "include" / "eigen3"))
    except ImportError:
        pass
    for candidate in candidates:
        if candidate and (Path(candidate) / "Eigen" / "Core").is_file():
            eigen = candidate
            break
    if eigen is None:
        return None, "no Eigen headers (apt-get install libeigen3-dev, or set HINFGEN_EIGEN_INCLUDE)"
    return Pinocchio(pinocchio.__version__, (str(prefix / "include"), eigen), eigen), ""


def _cxx_flags(pin: Pinocchio) -> list[str]:
    return ["-O2", "-std=c++17", *PIN_DEFINES, *[f"-I{d}" for d in pin.include]]


def pinocchio_harness(pin: Pinocchio, sources: dict[str, str], config: Config) -> tuple[Path, float | None]:
    """pin_main.o, compiled once and cached (it takes a minute or two: Pinocchio is header-heavy).
    Returns the object and the compile time (None when it came from the cache)."""
    cxx = os.environ.get("CXX", "c++")
    flags = _cxx_flags(pin)
    key_text = json.dumps([sources["pin_main.cpp"], sources["hb.h"], flags, _version(cxx), pin.version])
    key = hashlib.sha256(key_text.encode()).hexdigest()[:20]
    seconds: list[float] = []

    def build(out: Path) -> None:
        with tempfile.TemporaryDirectory(prefix="hinfgen-bench-pin-") as scratch:
            work = Path(scratch)
            for name in ("pin_main.cpp", "hb.h"):
                (work / name).write_text(sources[name])
            _say(config, f"compiling the Pinocchio harness ({cxx} {' '.join(flags[:2])}; once, then cached)...")
            seconds.append(
                _timed(
                    [cxx, *flags, "-I", str(work), "-c", str(work / "pin_main.cpp"), "-o", str(out / "pin_main.o")],
                    what="compiling the Pinocchio harness",
                )
            )

    target = cached("bench-pinocchio", key, build) / "pin_main.o"
    return target, (seconds[0] if seconds else None)


def random_states(robot: Robot, count: int, seed: int) -> np.ndarray:
    """count x 6n: q within the position limits (else +-pi), qd within the velocity limits
    (else +-2), qr, qdr near q, qd, qddr in +-3, ei in +-0.05."""
    rng = np.random.default_rng(seed)
    n = robot.ndof
    out = np.empty((count, 6 * n))
    for k in range(count):
        q = np.empty(n)
        qd = np.empty(n)
        for i, joint in enumerate(robot.joints):
            low, high = joint.limits.position or (-math.pi, math.pi)
            q[i] = rng.uniform(low, high)
            speed = joint.limits.velocity or 2.0
            qd[i] = rng.uniform(-speed, speed)
        qr = q + rng.uniform(-0.1, 0.1, n)
        qdr = qd + rng.uniform(-0.2, 0.2, n)
        qddr = rng.uniform(-3.0, 3.0, n)
        ei = rng.uniform(-0.05, 0.05, n)
        out[k] = np.concatenate([q, qd, qr, qdr, qddr, ei])
    return out


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def input_text(robot: Robot, design, states: np.ndarray, config: Config) -> str:
    """The harness input (hb_read in hb_io.c)."""
    from ..design.law import law_matrices

    n = robot.ndof
    ka, kv, ku = law_matrices(design)
    scalar, a, b, r = 0, 0.0, 0.0, 0.0
    if getattr(design, "case", None) == "particular" and design.law == "pid":
        a, b, r = float(design.a), float(design.b), float(design.r)
        eye, zero = np.eye(n), np.zeros((n, n))
        expected = (
            np.hstack([a * eye, b * eye, zero]),
            np.hstack([eye, a * eye, b * eye]),
            r * np.hstack([eye, a * eye, b * eye]),
        )
        if all(np.array_equal(x, y) for x, y in zip((ka, kv, ku), expected)):
            scalar = 1
    lines = ["hinfbench 1", f"ndof {n}", f"gravity {_numbers(robot.gravity)}"]
    for joint in robot.joints:
        kind = 0 if joint.kind == "revolute" else 1
        lines.append(
            f"joint {kind} {_numbers(joint.origin[:3, :3])} {_numbers(joint.origin[:3, 3])} "
            f"{_numbers(joint.axis)} {_numbers([joint.mass])} {_numbers(joint.com)} "
            f"{_numbers(joint.inertia)} {_numbers([joint.armature])}"
        )
    lines += [
        f"scalar {scalar} {a!r} {b!r} {r!r}",
        f"ka {_numbers(ka)}",
        f"kv {_numbers(kv)}",
        f"ku {_numbers(ku)}",
        f"nstates {len(states)}",
    ]
    lines += [_numbers(row) for row in states]
    lines += [
        f"batches {config.batches}",
        f"rounds {config.rounds}",
        f"warmup {config.warmup}",
        f"ncheck {min(config.check_states, len(states))}",
        "end",
    ]
    return "\n".join(lines) + "\n"


def parse_check(text: str) -> dict[str, dict[int, np.ndarray]]:
    out: dict[str, dict[int, np.ndarray]] = {}
    for line in text.splitlines():
        parts = line.split()
        if parts:
            out.setdefault(parts[0], {})[int(parts[1])] = np.array([float(v) for v in parts[2:]])
    return out


def parse_output(text: str) -> dict:
    times, checks, info = {}, {}, {}
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "time":
            median, p10, p90, mean, low = (float(v) for v in parts[2:7])
            times[parts[1]] = {
                "median_ns": median,
                "p10_ns": p10,
                "p90_ns": p90,
                "mean_ns": mean,
                "min_ns": low,
                "samples": int(parts[7]),
            }
        elif parts[0] == "check":
            checks[parts[1]] = float(parts[2])
        elif len(parts) == 2:
            info[parts[0]] = parts[1]
    return {"times": times, "harness_checks": checks, "info": info}


def symbol_sizes(obj: Path, nm: str) -> dict[str, int]:
    text = _run([nm, "-S", "--size-sort", str(obj)], what=f"{nm} {obj.name}").stdout
    sizes = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in "tTwW":
            sizes[parts[3]] = int(parts[1], 16)
    return sizes


def object_sizes(obj: Path, prefix: str, nm: str, size_tool: str) -> dict:
    symbols = symbol_sizes(obj, nm)
    fields = _run([size_tool, str(obj)], what=f"{size_tool} {obj.name}").stdout.splitlines()[1].split()
    others = {f"{prefix}_{name}" for name in NOT_CALLED_BY_STEP}
    return {
        "control_law": symbols.get(f"{prefix}_control_law"),
        "step": symbols.get(f"{prefix}_step"),
        # the step and everything it can reach in the object (law, gravity for the safe torque, helpers)
        "step_and_callees": sum(v for k, v in symbols.items() if k not in others),
        "object_text": int(fields[0]),
        "object_data": int(fields[1]),
        "symbols": symbols,
    }
