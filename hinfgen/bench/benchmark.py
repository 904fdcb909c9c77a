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
import json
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
from ..robot.model import Robot
from ..robot.robotfile import load_robot
from ..util.errors import HinfgenError
from .config import (
    CFLAGS,
    DEFAULT_ROBOTS,
    PPC,
    ROOT,
    TOLERANCE,
    BenchError,
    Config,
    _run,
    _say,
    _timed,
    _timed_cpu,
    _version,
)
from .harness import (
    PIN_DEFINES,
    find_pinocchio,
    harness_sources,
    input_text,
    object_sizes,
    parse_check,
    parse_output,
    pinocchio_harness,
    random_states,
)
from .report import goals, markdown, write


# codegen, dynamics, design and reference are imported where they are used, so that
# registering ``hinfgen bench`` costs the other sub-commands nothing at start-up.
def portable(path: str) -> str:
    """A path as the results files record it: relative to the repository or the virtualenv
    (``<venv>/...``), so that no path of the machine that ran the benchmark is written."""
    resolved = Path(path).resolve()
    for base, label in ((Path(sys.prefix).resolve(), "<venv>"), (ROOT.resolve(), ".")):
        if resolved.is_relative_to(base):
            return str(Path(label) / resolved.relative_to(base))
    return str(path)


SYMPY_SCRIPT = """
import json, sys
from hinfgen.dynamics.symbolic import derive
from hinfgen.robot.robotfile import load_robot
robot = load_robot(sys.argv[1], base=sys.argv[3] or None, tip=sys.argv[4] or None)
if sys.argv[2]:
    robot = robot.with_reduction(sys.argv[2])
print(json.dumps({"seconds": derive(robot, "sympy").seconds}))
"""


def table2_design(n: int):
    """The Table 2 design for every robot, so that the op counts compare (``synthesis.design_of_weights``)."""
    from ..design.synthesis import design_of_weights
    from ..design.weights import table2

    return design_of_weights(n, table2())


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
        raise BenchError(
            f"{robot.name}: results disagree beyond {TOLERANCE:g} (relative to max(1, |x|)): "
            + ", ".join(f"{k} = {v:.3g}" for k, v in sorted(bad.items()))
        )
    return worst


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
    from ..codegen.spec import ControllerSpec
    from ..dynamics import symbolic as dynamics

    robot = _load(spec, config)
    n, p = robot.ndof, robot.name
    _say(config, f"[{p}] {n} joints: deriving, rendering, compiling...")
    design = table2_design(n)
    cspec = ControllerSpec(robot, design)
    result: dict = {
        "robot": p,
        "source": portable(spec) if Path(spec).is_file() else spec,
        "ndof": n,
        "model_reduction": robot.model_reduction,
        "masses": list(robot.masses),
    }

    derive_s, _ = _median_time(lambda: dynamics.derive(robot, "casadi"), config.repeats)
    render_s, rendered = _median_time(lambda: codegen.render(cspec), config.repeats)
    gen = codegen.write(rendered, work / p)
    result["ops"] = {name: {**dataclasses.asdict(ops), "total": ops.total} for name, ops in rendered.ops.items()}

    cc = os.environ.get("CC", "cc")
    obj = work / f"{p}_hinf.o"
    compile_s, compile_cpu = _timed_cpu(
        [cc, *CFLAGS, "-c", str(gen / f"{p}_hinf.c"), "-o", str(obj)], what=f"compiling {p}_hinf.c"
    )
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
        generate_runs.append(
            _timed_cpu(
                [sys.executable, "-m", "hinfgen", "generate", *_robot_args(spec, config), "--out", str(out)],
                what="hinfgen generate",
            )
        )
        startup_runs.append(_timed_cpu([sys.executable, "-m", "hinfgen", "--version"], what="hinfgen --version"))
    result["seconds"] = {
        "casadi_derive": derive_s,
        "render": render_s,
        "gcc_O2_compile": compile_s,
        "gcc_O2_compile_cpu": compile_cpu,
        "ppc750_O2_compile": ppc_s,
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
    run = _run(
        [str(exe), str(build / "input.txt"), str(build / "check.txt")],
        what=f"the {p} benchmark",
        preexec_fn=_preexec(config.cpu),
    )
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
    command = [sys.executable, "-c", SYMPY_SCRIPT, spec, config.reduction or "", config.base or "", config.tip or ""]
    try:
        result = _run(command, what="sympy derivation", timeout=config.sympy_timeout)
    except subprocess.TimeoutExpired:
        return f"> {config.sympy_timeout:g} s (stopped)"
    return json.loads(result.stdout.strip().splitlines()[-1])["seconds"]


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cc": _version(os.environ.get("CC", "cc")),
        "cxx": _version(os.environ.get("CXX", "c++")),
        "ppc": _version(PPC[0]),
        "load_average_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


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
    results = {
        "hinfgen_version": __version__,
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "machine": machine(),
        "cflags": " ".join(CFLAGS),
        "ppc": " ".join(PPC),
        "design": "Table 2: particular_design(n, w1=0.5, w2=1, w3=3, wu=0.4): a = 4, b = 6, r = 6.25",
        "method": {
            "states": config.states,
            "batches": config.batches,
            "rounds": config.rounds,
            "warmup": config.warmup,
            "check_states": config.check_states,
            "seed": config.seed,
            "cpu": config.cpu,
            "tolerance": TOLERANCE,
        },
        "pinocchio": None,
        "robots": [],
    }
    harness = None
    if pin is not None:
        harness, seconds = pinocchio_harness(pin, sources, config)
        results["pinocchio"] = {
            "version": pin.version,
            "include": [portable(p) for p in pin.include],
            "eigen": portable(pin.eigen),
            "cxxflags": " ".join(["-O2", "-std=c++17", *PIN_DEFINES]),
            "build": "header-only, into one executable with the generated C",
            "harness_compile_seconds": seconds,
        }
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


def add_options(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``python -m hinfgen.bench`` and ``hinfgen bench``."""
    parser.add_argument("--skip-pinocchio", action="store_true", help="time our C only (no C++ baseline)")
    parser.add_argument("--states", type=int, default=Config.states, help="stored random states (default 64)")
    parser.add_argument("--batches", type=int, default=Config.batches, help="timed batches per function (default 2000)")
    parser.add_argument("--rounds", type=int, default=Config.rounds, help="interleaved rounds (default 20)")
    parser.add_argument(
        "--repeats",
        type=int,
        default=Config.repeats,
        help="runs of derive/render/`hinfgen generate` (median; default 3)",
    )
    parser.add_argument("--seed", type=int, default=Config.seed, help="seed of the random states")
    parser.add_argument("--cpu", type=int, default=None, help="CPU to pin the timed process to (default: the last)")
    parser.add_argument(
        "--sympy-timeout",
        type=float,
        default=Config.sympy_timeout,
        help="stop a SymPy derivation after this many seconds (default 300)",
    )
    parser.add_argument(
        "--skip-generate",
        action="store_true",
        help="do not time the `hinfgen generate` command (each run starts a fresh Python)",
    )
    parser.add_argument("--json", action="store_true", help="print the JSON results instead of the table")


def config_from_args(args: argparse.Namespace, **overrides) -> Config:
    values = dict(
        pinocchio=False if args.skip_pinocchio else None,
        states=args.states,
        batches=args.batches,
        rounds=args.rounds,
        repeats=args.repeats,
        seed=args.seed,
        cpu=args.cpu,
        sympy_timeout=args.sympy_timeout,
        generate_cli=not args.skip_generate,
        verbose=not args.json,
    )
    values.update(overrides)
    if values["states"] < 1 or values["batches"] < 1 or values["rounds"] < 1:
        raise BenchError("--states, --batches and --rounds must be at least 1")
    return Config(**values)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hinfgen.bench", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--robots",
        nargs="+",
        default=list(DEFAULT_ROBOTS),
        metavar="ROBOT",
        help="built-in names or robot files (default: puma560 rm10 bench/robots/kuka7.yaml)",
    )
    parser.add_argument(
        "--out", type=Path, default=ROOT / "bench", help="directory for results.md and results.json (default bench/)"
    )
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
