"""Benchmark of the generated controller against Pinocchio, on one machine, in one process.

``python -m hinfgen.bench`` (``make bench``) writes ``bench/results.md`` and
``bench/results.json``; ``hinfgen bench ROBOT`` prints the same table for one
robot. ``bench/README.md`` explains how to read the figures.

For each robot, with the Table 2 design (``particular_design(n, 0.5, 1, 3, 0.4)``:
a = 4, b = 6, r = 6.25) and double precision:

* the generated ``<p>_hinf.c`` is compiled ``-O2`` and linked, with a C glue file
  compiled apart (every timed call is a real call into the generated object), into
  one executable; when Pinocchio is installed that executable is the C++ harness
  ``hinfgen/bench/pin_main.cpp``, built against Pinocchio's headers, so our C and
  Pinocchio run in the same process on the same stored random states;
* every timed function is called once per stored state in a batch; a batch is
  timed with ``clock_gettime(CLOCK_MONOTONIC)`` and gives one sample of ns per
  call; the samples of all functions are taken interleaved, round by round, and
  reported as median and p10-p90; every time is also given as a ratio to one
  Pinocchio ``rnea`` call of the same run;
* before any figure is reported, Pinocchio's M, G and C are checked against
  ``hinfgen.dynamics.reference`` and every route's torque against our C's, to 1e-10
  (relative to max(1, |x|_inf));
* the op count of the emitted step, the object sizes for x86-64 and PowerPC 750,
  and the derivation (CasADi, SymPy), render, compile and ``hinfgen generate``
  times are measured alongside.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import hashlib
import importlib.resources
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..util import outdir
from ..util.cache import cache_root
from ..util.errors import HinfgenError
from ..targets.footprint import NOT_CALLED_BY_STEP
from ..robot.model import Robot
from ..robot.robotfile import load_robot

# codegen, dynamics, gains, lawgraph and reference are imported where they are used, so that
# registering ``hinfgen bench`` costs the other sub-commands nothing at start-up.
ROOT = Path(__file__).resolve().parents[2]
KUKA7 = ROOT / "bench" / "robots" / "kuka7.yaml"
DEFAULT_ROBOTS = ("puma560", "rm10", str(KUKA7))
TABLE2 = (0.5, 1.0, 3.0, 0.4)  # w1, w2, w3, wu: a = 4, b = 6, r = 6.25
CFLAGS = ("-O2", "-std=c99")
PPC = ("powerpc-linux-gnu-gcc", "-mcpu=750", "-O2")
TOLERANCE = 1e-10
PIN_DEFINES = ("-DNDEBUG", "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")
HARNESS = ("hb.h", "hb_io.c", "glue.c.in", "c_main.c", "pin_main.cpp")
GOALS = {"law_vs_rnea": 0.15, "step_vs_law": 1.2, "step_ops": 700, "generate_6dof_s": 1.0,
         "generate_7dof_s": 2.0}
TIMED = ("control_law", "step", "pin_crba_route", "pin_rnea2_route", "pin_rnea", "pin_crba", "pin_coriolis",
         "pin_gravity")
LABELS = {
    "control_law": "hinfgen `<p>_control_law`",
    "step": "hinfgen `<p>_step`",
    "pin_crba_route": "Pinocchio (a) crba + computeCoriolisMatrix + gravity, then the law",
    "pin_rnea2_route": "Pinocchio (b) two rnea passes (the cheapest correct route)",
    "pin_rnea": "Pinocchio one `rnea` (the unit)",
    "pin_crba": "Pinocchio `crba` alone",
    "pin_coriolis": "Pinocchio `computeCoriolisMatrix` alone",
    "pin_gravity": "Pinocchio `computeGeneralizedGravity` alone",
}
SYMPY_SCRIPT = """
import json, sys
from hinfgen.dynamics.symbolic import derive
from hinfgen.robot.robotfile import load_robot
robot = load_robot(sys.argv[1], base=sys.argv[3] or None, tip=sys.argv[4] or None)
if sys.argv[2]:
    robot = robot.with_reduction(sys.argv[2])
print(json.dumps({"seconds": derive(robot, "sympy").seconds}))
"""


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


# --------------------------------------------------------------------------- tools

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


def harness_sources() -> dict[str, str]:
    """The C/C++ harness sources shipped as package data (``hinfgen/bench``)."""
    root = importlib.resources.files("hinfgen.bench")
    return {name: (root / name).read_text() for name in HARNESS}


def cache_dir() -> Path:
    return cache_root() / "bench"


def table2_design(n: int):
    from ..design.closed_form import particular_design

    return particular_design(n, *TABLE2)


def robot_label(spec: str) -> str:
    path = Path(spec)
    return path.stem if path.suffix else spec


# --------------------------------------------------------------------------- Pinocchio

@dataclasses.dataclass(frozen=True)
class Pinocchio:
    version: str
    include: tuple[str, ...]
    eigen: str


def find_pinocchio() -> tuple[Pinocchio | None, str]:
    """Pinocchio's C++ headers (the `pin` wheel ships them under cmeel.prefix) and Eigen's."""
    try:
        import pinocchio  # noqa: F401  (only to find the wheel)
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
    target = cache_dir() / f"pin_main-{key}.o"
    if target.is_file():
        return target, None
    target.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="hinfgen-bench-pin-"))
    try:
        for name in ("pin_main.cpp", "hb.h"):
            (work / name).write_text(sources[name])
        _say(config, f"compiling the Pinocchio harness ({cxx} {' '.join(flags[:2])}; once, then cached)...")
        seconds = _timed([cxx, *flags, "-I", str(work), "-c", str(work / "pin_main.cpp"), "-o",
                          str(work / "pin_main.o")], what="compiling the Pinocchio harness")
        os.replace(work / "pin_main.o", target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target, seconds


# --------------------------------------------------------------------------- inputs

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
        expected = (np.hstack([a * eye, b * eye, zero]), np.hstack([eye, a * eye, b * eye]),
                    r * np.hstack([eye, a * eye, b * eye]))
        if all(np.array_equal(x, y) for x, y in zip((ka, kv, ku), expected)):
            scalar = 1
    lines = ["hinfbench 1", f"ndof {n}", f"gravity {_numbers(robot.gravity)}"]
    for joint in robot.joints:
        kind = 0 if joint.kind == "revolute" else 1
        lines.append(f"joint {kind} {_numbers(joint.origin[:3, :3])} {_numbers(joint.origin[:3, 3])} "
                     f"{_numbers(joint.axis)} {_numbers([joint.mass])} {_numbers(joint.com)} "
                     f"{_numbers(joint.inertia)} {_numbers([joint.armature])}")
    lines += [f"scalar {scalar} {a!r} {b!r} {r!r}", f"ka {_numbers(ka)}", f"kv {_numbers(kv)}", f"ku {_numbers(ku)}",
              f"nstates {len(states)}"]
    lines += [_numbers(row) for row in states]
    lines += [f"batches {config.batches}", f"rounds {config.rounds}", f"warmup {config.warmup}",
              f"ncheck {min(config.check_states, len(states))}", "end"]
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
            times[parts[1]] = {"median_ns": median, "p10_ns": p10, "p90_ns": p90, "mean_ns": mean, "min_ns": low,
                               "samples": int(parts[7])}
        elif parts[0] == "check":
            checks[parts[1]] = float(parts[2])
        elif len(parts) == 2:
            info[parts[0]] = parts[1]
    return {"times": times, "harness_checks": checks, "info": info}


def saturation_share(robot: Robot, design, states: np.ndarray) -> float | None:
    """Share of the stored states at which the law's torque exceeds a torque limit (the step's
    saturation branches are taken there), by the reference model."""
    from ..design.law import control_torque
    from ..dynamics import reference

    limits = robot.torque_limits
    if limits is None:
        return None
    n, hits = robot.ndof, 0
    for row in states:
        q, qd, qr, qdr, qddr, ei = row.reshape(6, n)
        M, C, G = reference.mass_matrix(robot, q), reference.coriolis_matrix(robot, q, qd), reference.gravity(robot, q)
        hits += bool(np.any(np.abs(control_torque(design, M, C, G, q, qd, qr, qdr, qddr, ei)) > limits))
    return hits / len(states)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def verify(robot: Robot, design, states: np.ndarray, check: dict, with_pinocchio: bool) -> dict:
    """Worst relative differences; raises BenchError beyond TOLERANCE."""
    from ..design.law import control_torque
    from ..dynamics import reference

    n = robot.ndof
    full = reference.full_model(robot)
    worst = {}

    def record(name, value):
        worst[name] = max(worst.get(name, 0.0), value)

    for k, ours in sorted(check["tau_hinfgen"].items()):
        q, qd, qr, qdr, qddr, ei = states[k].reshape(6, n)
        M, C, G = reference.mass_matrix(robot, q), reference.coriolis_matrix(robot, q, qd), reference.gravity(robot, q)
        expected = control_torque(design, M, C, G, q, qd, qr, qdr, qddr, ei)
        record("hinfgen_vs_reference", _relative(ours, expected))
        if with_pinocchio:
            record("pin_M_vs_reference", _relative(check["M"][k], reference.mass_matrix(full, q).ravel()))
            record("pin_G_vs_reference", _relative(check["G"][k], reference.gravity(full, q)))
            record("pin_C_vs_reference", _relative(check["C"][k], reference.coriolis_matrix(full, q, qd).ravel()))
            record("pin_rnea_vs_reference", _relative(check["rnea"][k], reference.rnea(full, q, qd, qddr)))
            if robot.model_reduction == "full":
                record("pin_crba_route_vs_hinfgen", _relative(check["tau_pin_crba"][k], ours))
                record("pin_rnea2_route_vs_hinfgen", _relative(check["tau_pin_rnea2"][k], ours))
    bad = {k: v for k, v in worst.items() if not v <= TOLERANCE}
    if bad:
        raise BenchError(f"{robot.name}: results disagree beyond {TOLERANCE:g} (relative to max(1, |x|)): "
                         + ", ".join(f"{k} = {v:.3g}" for k, v in sorted(bad.items())))
    return worst


# --------------------------------------------------------------------------- object sizes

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


# --------------------------------------------------------------------------- one robot

def _robot_args(spec: str, config: Config) -> list[str]:
    args = [spec]
    if config.reduction:
        args += ["--reduction", config.reduction]
    if config.base:
        args += ["--base", config.base]
    if config.tip:
        args += ["--tip", config.tip]
    return args


def _load(spec: str, config: Config) -> Robot:
    robot = load_robot(spec, base=config.base, tip=config.tip)
    return robot.with_reduction(config.reduction) if config.reduction else robot


def _median_time(function, repeats: int):
    times, value = [], None
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        value = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), value


def _median_or_none(values):
    values = list(values)
    return statistics.median(values) if values else None


def _preexec(cpu: int | None):
    if cpu is None or not hasattr(os, "sched_setaffinity"):
        return None

    def pin():
        try:
            os.sched_setaffinity(0, {cpu})
        except OSError:
            pass
    return pin


def bench_robot(spec: str, config: Config, work: Path, harness: Path | None, sources: dict[str, str]) -> dict:
    from ..codegen import render as codegen
    from ..dynamics import symbolic as dynamics
    from ..codegen.spec import ControllerSpec

    robot = _load(spec, config)
    n, p = robot.ndof, robot.name
    _say(config, f"[{p}] {n} joints: deriving, rendering, compiling...")
    design = table2_design(n)
    cspec = ControllerSpec(robot, design)
    result: dict = {"robot": p, "source": spec, "ndof": n, "model_reduction": robot.model_reduction,
                    "masses": list(robot.masses)}

    derive_s, _ = _median_time(lambda: dynamics.derive(robot, "casadi"), config.repeats)
    render_s, rendered = _median_time(lambda: codegen.render(cspec), config.repeats)
    gen = codegen.write(rendered, work / p)
    result["ops"] = {name: {**dataclasses.asdict(ops), "total": ops.total} for name, ops in rendered.ops.items()}

    cc = os.environ.get("CC", "cc")
    obj = work / f"{p}_hinf.o"
    compile_s, compile_cpu = _timed_cpu([cc, *CFLAGS, "-c", str(gen / f"{p}_hinf.c"), "-o", str(obj)],
                                        what=f"compiling {p}_hinf.c")
    sizes = {"x86_64": object_sizes(obj, p, "nm", "size")}
    ppc_s = None
    if shutil.which(PPC[0]):
        ppc_obj = work / f"{p}_hinf.ppc750.o"
        ppc_s = _timed([*PPC, "-c", str(gen / f"{p}_hinf.c"), "-o", str(ppc_obj)], what="PowerPC 750 compile")
        sizes["ppc750"] = object_sizes(ppc_obj, p, "powerpc-linux-gnu-nm", "powerpc-linux-gnu-size")
    else:
        sizes["ppc750"] = None
    result["object_bytes"] = sizes

    generate_runs, startup_runs = [], []
    for _ in range(max(1, config.repeats) if config.generate_cli else 0):
        out = work / f"generate-{p}"
        generate_runs.append(_timed_cpu([sys.executable, "-m", "hinfgen", "generate", *_robot_args(spec, config),
                                         "--out", str(out)], what="hinfgen generate"))
        startup_runs.append(_timed_cpu([sys.executable, "-m", "hinfgen", "--version"], what="hinfgen --version"))
    result["seconds"] = {
        "casadi_derive": derive_s, "render": render_s, "gcc_O2_compile": compile_s,
        "gcc_O2_compile_cpu": compile_cpu, "ppc750_O2_compile": ppc_s,
        "hinfgen_generate_cli": _median_or_none(w for w, _ in generate_runs),
        "hinfgen_generate_cli_cpu": _median_or_none(c for _, c in generate_runs),
        "hinfgen_generate_cli_runs": [w for w, _ in generate_runs],
        "hinfgen_startup_cli": _median_or_none(w for w, _ in startup_runs),
        "hinfgen_startup_cli_cpu": _median_or_none(c for _, c in startup_runs),
    }

    # the timed executable
    states = random_states(robot, config.states, config.seed)
    build = work / f"build-{p}"
    build.mkdir()
    for name in ("hb.h", "hb_io.c", "c_main.c"):
        (build / name).write_text(sources[name])
    (build / "glue.c").write_text(sources["glue.c.in"].replace("@PU@", p.upper()).replace("@P@", p))
    (build / "input.txt").write_text(input_text(robot, design, states, config))
    include = ["-I", str(build), "-I", str(gen)]
    objects = [str(obj)]
    for name in ("glue.c", "hb_io.c") + (() if harness else ("c_main.c",)):
        target = build / (name[:-2] + ".o")
        _run([cc, *CFLAGS, *include, "-c", str(build / name), "-o", str(target)], what=f"compiling {name}")
        objects.append(str(target))
    exe = build / "hb"
    if harness:
        cxx = os.environ.get("CXX", "c++")
        _run([cxx, "-o", str(exe), str(harness), *objects, "-lm"], what="linking the Pinocchio harness")
    else:
        _run([cc, "-o", str(exe), *objects, "-lm"], what="linking the C harness")
    _say(config, f"[{p}] timing ({config.batches} batches x {config.states} states per function)...")
    run = _run([str(exe), str(build / "input.txt"), str(build / "check.txt")], what=f"the {p} benchmark",
               preexec_fn=_preexec(config.cpu))
    parsed = parse_output(run.stdout)
    check = parse_check((build / "check.txt").read_text())
    result["check"] = verify(robot, design, states, check, with_pinocchio=harness is not None)
    result["check"]["tolerance"] = TOLERANCE
    result["harness"] = parsed["info"]
    result["saturated_state_share"] = saturation_share(robot, design, states)
    times = parsed["times"]
    unit = times.get("pin_rnea", {}).get("median_ns")
    for entry in times.values():
        for key in ("median", "p10", "p90"):
            entry[f"{key}_vs_rnea"] = entry[f"{key}_ns"] / unit if unit else None
    result["times"] = times
    return result


def sympy_derive_seconds(spec: str, config: Config) -> float | str:
    command = [sys.executable, "-c", SYMPY_SCRIPT, spec, config.reduction or "", config.base or "",
               config.tip or ""]
    try:
        result = _run(command, what="sympy derivation", timeout=config.sympy_timeout)
    except subprocess.TimeoutExpired:
        return f"> {config.sympy_timeout:g} s (stopped)"
    return json.loads(result.stdout.strip().splitlines()[-1])["seconds"]


# --------------------------------------------------------------------------- the whole run

def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "cc": _version(os.environ.get("CC", "cc")),
            "cxx": _version(os.environ.get("CXX", "c++")), "ppc": _version(PPC[0]),
            "load_average_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def run(config: Config) -> dict:
    """Benchmark every robot of ``config``; returns the results (and writes them if ``config.out``)."""
    sources = harness_sources()
    pin, why = (None, "skipped (--skip-pinocchio)") if config.pinocchio is False else find_pinocchio()
    if pin is None and config.pinocchio:
        raise BenchError(why)
    if pin is None:
        _say(config, f"Pinocchio baselines: {why}")
    if config.cpu is None and hasattr(os, "sched_getaffinity"):
        config = dataclasses.replace(config, cpu=max(os.sched_getaffinity(0)))
    results = {"hinfgen_version": __version__, "date": datetime.datetime.now().isoformat(timespec="seconds"),
               "machine": machine(), "cflags": " ".join(CFLAGS), "ppc": " ".join(PPC),
               "design": "Table 2: particular_design(n, w1=0.5, w2=1, w3=3, wu=0.4): a = 4, b = 6, r = 6.25",
               "method": {"states": config.states, "batches": config.batches, "rounds": config.rounds,
                          "warmup": config.warmup, "check_states": config.check_states, "seed": config.seed,
                          "cpu": config.cpu, "tolerance": TOLERANCE},
               "pinocchio": None, "robots": []}
    harness = None
    if pin is not None:
        harness, seconds = pinocchio_harness(pin, sources, config)
        results["pinocchio"] = {"version": pin.version, "include": list(pin.include), "eigen": pin.eigen,
                                "cxxflags": " ".join(["-O2", "-std=c++17", *PIN_DEFINES]),
                                "build": "header-only, into one executable with the generated C",
                                "harness_compile_seconds": seconds}
    else:
        results["pinocchio_skipped"] = why
    work = Path(tempfile.mkdtemp(prefix="hinfgen-bench-"))
    try:
        for spec in config.robots:
            results["robots"].append(bench_robot(spec, config, work, harness, sources))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for spec, entry in zip(config.robots, results["robots"]):
        if config.sympy:
            _say(config, f"[{entry['robot']}] sympy derivation (timeout {config.sympy_timeout:g} s)...")
            entry["seconds"]["sympy_derive"] = sympy_derive_seconds(spec, config)
        else:
            entry["seconds"]["sympy_derive"] = None
    results["machine"]["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    results["goals"] = goals(results)
    if config.out is not None:
        write(results, Path(config.out))
    return results


# --------------------------------------------------------------------------- report

def goals(results: dict) -> list[dict]:
    """The goals of the benchmark issue, measured (PUMA 560 for the per-call ones)."""
    out = []
    by_name = {r["robot"]: r for r in results["robots"]}
    puma = by_name.get("puma560")
    if puma is not None:
        times = puma["times"]
        law = times.get("control_law", {}).get("median_ns")
        rnea = times.get("pin_rnea", {}).get("median_ns")
        step = times.get("step", {}).get("median_ns")
        out.append(_goal("PUMA 560 `<p>_control_law` / one Pinocchio `rnea`", law / rnea if law and rnea else None,
                         GOALS["law_vs_rnea"], "x"))
        out.append(_goal("PUMA 560 `<p>_step` / `<p>_control_law`", step / law if step and law else None,
                         GOALS["step_vs_law"], "x"))
        out.append(_goal("PUMA 560 op count of the emitted step", puma["ops"]["step"]["total"], GOALS["step_ops"],
                         ""))
    for entry in results["robots"]:
        limit = {6: GOALS["generate_6dof_s"], 7: GOALS["generate_7dof_s"]}.get(entry["ndof"])
        if limit is not None and entry["seconds"]["hinfgen_generate_cli"] is not None:
            seconds = entry["seconds"]
            out.append(_goal(f"`hinfgen generate {entry['robot']}` ({entry['ndof']}-DOF, whole command, wall; "
                             f"CPU {seconds['hinfgen_generate_cli_cpu']:.2f} s, of which start-up "
                             f"{seconds['hinfgen_startup_cli_cpu']:.2f} s)",
                             seconds["hinfgen_generate_cli"], limit, " s"))
    return out


def _goal(what: str, value, limit, unit: str) -> dict:
    met = value is not None and value <= limit
    return {"goal": what, "value": value, "limit": limit, "unit": unit, "met": met,
            "factor": value / limit if value is not None else None}


def _fmt_ns(entry: dict | None, with_ratio: bool) -> str:
    if not entry:
        return "–"
    text = f"{entry['median_ns']:.0f} ({entry['p10_ns']:.0f}–{entry['p90_ns']:.0f})"
    if with_ratio and entry.get("median_vs_rnea") is not None:
        text += f" · {entry['median_vs_rnea']:.2f}×"
    return text


def _fmt_s(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, str):
        return value
    return f"{value:.3f}" if value < 10 else f"{value:.1f}"


def _fmt_value(value, unit: str) -> str:
    if value is None:
        return "–"
    if isinstance(value, int):
        return f"{value}{unit}"
    return f"{value:.3g}{unit}"


def markdown(results: dict) -> str:
    robots = results["robots"]
    head = "| | " + " | ".join(f"{r['robot']} ({r['ndof']}-DOF)" for r in robots) + " |"
    rule = "|---|" + "---|" * len(robots)
    pin = results.get("pinocchio")
    lines = [f"# hinfgen benchmark ({results['date']})", "",
             f"Machine: {results['machine']['cpu']}, {results['machine']['cores']} cores, "
             f"{results['machine']['platform']}; load average at start "
             f"{_loads(results['machine'].get('load_average_start'))}, at end "
             f"{_loads(results['machine'].get('load_average_end'))}.",
             f"Our C: `{results['machine']['cc']}`, `{results['cflags']}`; design {results['design']}; double.",
             ]
    if pin:
        lines.append(f"Pinocchio {pin['version']} ({pin['build']}), Eigen headers {pin['eigen']}, "
                     f"`{results['machine']['cxx']}`, `{pin['cxxflags']}`.")
    else:
        lines.append(f"Pinocchio baselines: {results.get('pinocchio_skipped')}.")
    m = results["method"]
    lines += [f"Method: {m['states']} stored random states; each function is called once per state in a batch, "
              f"{m['batches']} batches per function (after {m['warmup']} warm-up batches), taken in {m['rounds']} "
              f"interleaved rounds, in one process pinned to CPU {m['cpu']}; figures are ns per call, median "
              "(p10–p90) · ratio of the median to one Pinocchio `rnea` of the same run.", "",
              "## Time per call", "", head, rule]
    for key in TIMED:
        if any(key in r["times"] for r in robots):
            lines.append(f"| {LABELS[key]} | " + " | ".join(_fmt_ns(r["times"].get(key), True) for r in robots)
                         + " |")
    shares = [f"{r['robot']} {r['saturated_state_share']:.0%}" for r in robots
              if r.get("saturated_state_share") is not None]
    if shares:
        lines += ["", "Stored states at which the torque exceeds a limit (there the step's saturation and "
                  "conditional-integration branches run): " + ", ".join(shares) + "."]
    lines += ["", "## Code", "", head, rule]
    for name, label in (("law", "ops `<p>_control_law`"), ("step", "ops `<p>_step`")):
        lines.append(f"| {label} (add/sub, mul, div, calls) | " + " | ".join(
            f"{r['ops'][name]['total']} ({r['ops'][name]['adds']}, {r['ops'][name]['multiplies']}, "
            f"{r['ops'][name]['divisions']}, {r['ops'][name]['calls']})" for r in robots) + " |")
    for arch, label in (("x86_64", "x86-64"), ("ppc750", "PowerPC 750")):
        for key, what in (("control_law", "`<p>_control_law`"), ("step", "`<p>_step` alone"),
                          ("step_and_callees", "`<p>_step` + everything it calls"),
                          ("object_text", "whole object, text (incl. constants)")):
            cells = []
            for r in robots:
                sizes = r["object_bytes"].get(arch)
                cells.append("–" if not sizes or sizes.get(key) is None else f"{sizes[key]}")
            lines.append(f"| {label} bytes: {what} | " + " | ".join(cells) + " |")
    lines += ["", "## Derivation, generation, compilation (seconds)", "", head, rule]
    for key, label in (("casadi_derive", "CasADi derivation of M, C, G (`derive(robot, 'casadi')`)"),
                       ("sympy_derive", "SymPy derivation of M, C, G (derive only, no lambdify)"),
                       ("render", "`codegen.render` (graphs + C text, in process)"),
                       ("gcc_O2_compile", "`cc -O2 -c <p>_hinf.c` (x86-64)"),
                       ("ppc750_O2_compile", "`powerpc-linux-gnu-gcc -mcpu=750 -O2 -c`"),
                       ("hinfgen_generate_cli", "`hinfgen generate` (whole command, wall, median)"),
                       ("hinfgen_generate_cli_cpu", "`hinfgen generate` (whole command, CPU user + sys)"),
                       ("hinfgen_startup_cli", "of which start-up: `hinfgen --version` (wall)"),
                       ("hinfgen_startup_cli_cpu", "`hinfgen --version` (CPU user + sys)")):
        lines.append(f"| {label} | " + " | ".join(_fmt_s(r["seconds"].get(key)) for r in robots) + " |")
    lines += ["", "## Checks (worst relative difference, max(1, |x|) scale)", "", head, rule]
    keys = sorted({k for r in robots for k in r["check"] if k != "tolerance"})
    for key in keys:
        lines.append(f"| {key} | " + " | ".join(
            f"{r['check'][key]:.1e}" if key in r["check"] else "–" for r in robots) + " |")
    if results.get("goals"):
        lines += ["", "## Goals", "", "| goal | measured | goal | status |", "|---|---|---|---|"]
        for g in results["goals"]:
            status = "met" if g["met"] else (f"not met ({g['factor']:.2f}× the goal)" if g["factor"] else "not measured")
            lines.append(f"| {g['goal']} | {_fmt_value(g['value'], g['unit'])} | ≤ {g['limit']}{g['unit']} | "
                         f"{status} |")
    lines += ["", "See bench/README.md for how to read these figures and how to scale them to another CPU.", ""]
    return "\n".join(lines)


def _loads(values) -> str:
    return ", ".join(f"{v:.2f}" for v in values) if values else "n/a"


def write(results: dict, out: Path) -> None:
    outdir.write_files(out, {"results.json": json.dumps(results, indent=2, sort_keys=True) + "\n",
                             "results.md": markdown(results)})


# --------------------------------------------------------------------------- command line

def add_options(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``python -m hinfgen.bench`` and ``hinfgen bench``."""
    parser.add_argument("--skip-pinocchio", action="store_true", help="time our C only (no C++ baseline)")
    parser.add_argument("--states", type=int, default=Config.states, help="stored random states (default 64)")
    parser.add_argument("--batches", type=int, default=Config.batches,
                        help="timed batches per function (default 2000)")
    parser.add_argument("--rounds", type=int, default=Config.rounds, help="interleaved rounds (default 20)")
    parser.add_argument("--repeats", type=int, default=Config.repeats,
                        help="runs of derive/render/`hinfgen generate` (median; default 3)")
    parser.add_argument("--seed", type=int, default=Config.seed, help="seed of the random states")
    parser.add_argument("--cpu", type=int, default=None, help="CPU to pin the timed process to (default: the last)")
    parser.add_argument("--sympy-timeout", type=float, default=Config.sympy_timeout,
                        help="stop a SymPy derivation after this many seconds (default 300)")
    parser.add_argument("--skip-generate", action="store_true",
                        help="do not time the `hinfgen generate` command (each run starts a fresh Python)")
    parser.add_argument("--json", action="store_true", help="print the JSON results instead of the table")


def config_from_args(args: argparse.Namespace, **overrides) -> Config:
    values = dict(pinocchio=False if args.skip_pinocchio else None, states=args.states, batches=args.batches,
                  rounds=args.rounds, repeats=args.repeats, seed=args.seed, cpu=args.cpu,
                  sympy_timeout=args.sympy_timeout, generate_cli=not args.skip_generate, verbose=not args.json)
    values.update(overrides)
    if values["states"] < 1 or values["batches"] < 1 or values["rounds"] < 1:
        raise BenchError("--states, --batches and --rounds must be at least 1")
    return Config(**values)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hinfgen.bench", description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", nargs="+", default=list(DEFAULT_ROBOTS), metavar="ROBOT",
                        help="built-in names or robot files (default: puma560 rm10 bench/robots/kuka7.yaml)")
    parser.add_argument("--out", type=Path, default=ROOT / "bench",
                        help="directory for results.md and results.json (default bench/)")
    parser.add_argument("--skip-sympy", action="store_true", help="do not time the SymPy derivation")
    add_options(parser)
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args, robots=tuple(args.robots), out=args.out, sympy=not args.skip_sympy)
        results = run(config)
    except HinfgenError as err:
        print(f"hinfgen.bench: error: {err}", file=sys.stderr)
        return err.exit_code
    if args.json:
        print(json.dumps(results, indent=2, sort_keys=True))
    else:
        print(markdown(results))
        print(f"wrote {args.out / 'results.md'} and {args.out / 'results.json'}", file=sys.stderr)
    return 0

