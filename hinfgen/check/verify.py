"""Equivalence of the generated C with the independent NumPy reference (``hinfgen verify``).

For one robot and design, :func:`verify_controller` generates the controller (into a temporary
directory unless ``out`` is given), builds it with cffi, and compares, on reproducible random
test vectors (:func:`make_vectors`):

* ``M``, ``C``, ``G`` and ``control_law`` at ``states`` random states with
  :mod:`hinfgen.dynamics.reference` and :func:`hinfgen.design.law.control_torque`;
* ``steps`` consecutive ``<p>_step`` calls from ``<p>_init`` (tau, the integral after each step,
  the return code and the saturated-joint count) with :class:`hinfgen.check.stepref.StepReference`.
  The sequence follows a smooth reference with a tracking error, has a burst of large
  accelerations in its middle fifth (so a robot with torque limits saturates and the conditional
  integration acts), and, when it has 100 steps or more, a non-finite input at the start of its
  last 1 % (so the latched fault and the safe torque are compared too).

Error measure, per sample: ``‖got − ref‖₂ / max(1, ‖ref‖₂)`` (Frobenius norm for M and C); each
row of the report gives the worst sample. Tolerances: :data:`TOLERANCE` (double 1e-13, float
1e-5: about 3× and 7× the worst errors measured on the built-in models, README "What it measures",
and tight enough that constants printed with 12 significant digits fail). The float build is
also compared with the double build on the same (float-representable) vectors: the precision
lost by float. With ``target='ppc750'`` the controller is cross-compiled
for the PowerPC 750 with the vector driver (:mod:`hinfgen.check.driver`), run under ``qemu-ppc`` and
compared with the reference and with the same driver built for the host with the same flags
(:data:`PPC_HOST_TOLERANCE`).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

from ..codegen import render as codegen
from ..codegen.spec import ControllerSpec
from ..robot.model import Robot
from ..targets import cortexm, elf, toolchain
from ..util.errors import HinfgenError
from . import closedloop, driver
from .binding import DEFAULT_FLAGS, load_controller
from .compare import PPC_HOST_TOLERANCE, TOLERANCE, Report, Row, compare
from .outputs import Outputs, Progress, _quiet, controller_outputs, driver_outputs, reference_outputs
from .testvectors import Vectors, make_vectors

#: ``target`` values of :func:`verify_controller`.
TARGETS = ("host", "ppc750", *cortexm.CORES)
#: The Cortex-M cores and the host agree exactly (both IEEE 754 binary64/binary32 with correctly
#: rounded +, -, *, no fused multiply-add in ISO C mode, and the same source): any difference fails.
CORTEXM_HOST_TOLERANCE = {"double": 0.0, "float": 0.0}


def _generate(
    robot: Robot, design, dt: float, precision: str, base: Path, compensation=None, target: str = "host"
) -> Path:
    spec = ControllerSpec(
        robot=robot, design=design, dt=dt, precision=precision, target=target, friction_compensation=compensation
    )
    return codegen.write(codegen.render(spec), base / f"{robot.name}_{precision}")


def verify_controller(
    robot: Robot,
    design,
    *,
    states: int = 1000,
    steps: int = 1000,
    precision: str = "double",
    target: str = "host",
    seed: int = 0,
    dt: float = 1e-3,
    out=None,
    jobs: int = 1,
    flags: tuple[str, ...] = DEFAULT_FLAGS,
    sizes: bool = False,
    vectors: Vectors | None = None,
    reference: Outputs | None = None,
    progress: Progress = _quiet,
    compensation=None,
    tolerance: float | None = None,
    closed_loop: bool = True,
) -> Report:
    """Generate, build and compare (module docstring); never raises on a mismatch, see
    :attr:`Report.passed`.

    ``precision='double'`` checks the double build; ``'float'`` checks the float build and the
    double build and compares the two. ``target='ppc750'`` adds the PowerPC 750 builds under
    qemu. ``out``: keep the generated controllers in ``out/<name>_<precision>`` (default: a
    temporary directory). ``flags``: the compile flags of the cffi build. ``sizes``: report the
    object code sizes (always done for ppc750). ``vectors``/``reference``: reuse precomputed ones
    (they must belong to this robot and design). ``compensation``: the friction compensation
    of the spec (``compensation.FrictionCompensation``), in the C and in the reference.
    ``tolerance``: the bound against the reference in place of :data:`TOLERANCE` (a robot whose
    numbers span many orders of magnitude rounds more than the built-in models).
    ``target='cortex-m7'`` or ``'cortex-m4f'``: the vectors on the emulated core (:func:`_run_on_core`);
    with ``precision='float'`` and ``closed_loop`` also the generated example (the paper's experiment)
    in float on the core against double on the M7 (:mod:`hinfgen.check.closedloop`).
    """
    if precision not in ("double", "float"):
        raise HinfgenError(f"precision must be 'double' or 'float', got {precision!r}")
    if target not in TARGETS:
        raise HinfgenError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
    start = time.perf_counter()
    closed = None  # the Cortex-M float run against double, when made
    core = cortexm.CORES.get(target)
    if core is not None:
        cortexm.check_precision(target, precision)
        cortexm.require_tools()
    if target == "ppc750":
        missing = toolchain.missing_tools(toolchain.PPC750)
        if missing:
            raise HinfgenError(
                f"--target ppc750 needs {', '.join(missing)} (apt-get install {' '.join(toolchain.APT_PACKAGES)})"
            )
    if vectors is None:
        vectors = make_vectors(robot, states, steps, seed, dt)
    if vectors.ndof != robot.ndof:
        raise HinfgenError(f"the vectors have {vectors.ndof} joints, the robot {robot.ndof}")
    if reference is None:
        progress(f"reference: {len(vectors.states)} states, {len(vectors.steps)} steps")
        reference = reference_outputs(robot, design, vectors, jobs=jobs, progress=progress, compensation=compensation)
    if tolerance is not None and not (0.0 < tolerance < 1.0):
        raise HinfgenError(f"the tolerance must be a relative error in (0, 1), got {tolerance!r}")
    against_reference = dict(TOLERANCE) if tolerance is None else {"double": tolerance, "float": tolerance}
    builds = ["float", "double"] if precision == "float" else ["double"]
    host = toolchain.HOST.name
    rows: list[Row] = []
    report = Report(
        robot.name,
        robot.ndof,
        robot.model_reduction,
        design.law,
        precision,
        target,
        vectors.seed,
        len(vectors.states),
        len(vectors.steps),
        vectors.dt,
        rows,
        reference.sequence_summary(),
    )
    with tempfile.TemporaryDirectory(prefix=f"hinfgen-verify-{robot.name}-") as tmp:
        tmp = Path(tmp)
        base = Path(out) if out is not None else tmp / "generated"
        host_out: dict[str, Outputs] = {}
        directories: dict[str, Path] = {}
        for prec in builds:
            progress(f"generating and compiling the {prec} controller")
            on_core = core is not None and prec in core.precisions
            directory = _generate(
                robot, design, vectors.dt, prec, base, compensation, target=target if on_core else "host"
            )
            directories[prec] = directory
            if out is not None:
                report.directories[prec] = str(directory)
            progress(f"running the {prec} controller on the vectors")
            host_out[prec] = controller_outputs(load_controller(directory, flags=flags), vectors)
            rows += compare(
                host_out[prec],
                reference,
                build=f"{prec} {host}",
                against="reference",
                tolerance=against_reference[prec],
            )
        if "float" in host_out:
            rows += compare(
                host_out["float"],
                host_out["double"],
                build=f"float {host}",
                against="double build",
                tolerance=TOLERANCE["float"],
            )
        if target == "ppc750":
            for prec in builds:
                directory, work = directories[prec], tmp / f"ppc-{prec}"
                progress(f"cross-compiling the {prec} controller for the PowerPC 750")
                ppc_build = driver.build_driver(directory, work, toolchain.PPC750)
                native = driver.build_driver(directory, work, toolchain.HOST)
                progress(f"running the {prec} controller under qemu-ppc")
                ppc = driver_outputs(ppc_build, vectors)
                native_out = driver_outputs(native, vectors)
                rows += compare(
                    ppc, reference, build=f"{prec} ppc750", against="reference", tolerance=against_reference[prec]
                )
                rows += compare(
                    ppc, native_out, build=f"{prec} ppc750", against=f"{host} build", tolerance=PPC_HOST_TOLERANCE[prec]
                )
                report.patched_words[f"{prec} ppc750"] = ppc_build.patched_words
                report.sizes[f"{prec} {host}"] = native.sizes()
                report.sizes[f"{prec} ppc750"] = ppc_build.sizes()
        elif core is not None:
            _run_on_core(
                core,
                [prec for prec in builds if prec in core.precisions],
                directories,
                vectors,
                reference,
                against_reference,
                tmp,
                rows,
                report,
                progress,
            )
            if precision == "float" and closed_loop:
                double = (
                    directories["double"]
                    if core.double_fpu
                    else _generate(
                        robot,
                        design,
                        vectors.dt,
                        "double",
                        base / cortexm.CORTEX_M7.name,
                        compensation,
                        target=cortexm.CORTEX_M7.name,
                    )
                )
                progress(
                    f"closed loop: the paper's experiment in float on the {core.name} and in double on the "
                    f"{cortexm.CORTEX_M7.name}"
                )
                closed = closedloop.compare_runs(
                    closedloop.run_example(directories["float"], core),
                    closedloop.run_example(double, cortexm.CORTEX_M7),
                )
        elif sizes:
            for prec in builds:
                obj = driver.compile_object(directories[prec], tmp / f"sizes-{prec}", toolchain.HOST)
                report.sizes[f"{prec} {host}"] = elf.object_sizes(obj, toolchain.HOST)
    return dataclasses.replace(report, seconds=time.perf_counter() - start, closed_loop=closed)


def _run_on_core(
    core, precisions, directories, vectors, reference, against_reference, tmp, rows, report, progress
) -> None:
    """The vectors on the emulated Cortex-M core: against the reference, and against the same
    driver built for the host in the same C standard with the same flags, which must agree bit
    for bit (:data:`CORTEXM_HOST_TOLERANCE`)."""
    target = core.toolchain()
    host = dataclasses.replace(toolchain.HOST, name=f"{toolchain.HOST.name}-c99", flags=cortexm.C99_FLAGS)
    for prec in precisions:
        directory, work = directories[prec], tmp / f"{core.name}-{prec}"
        progress(f"cross-compiling the {prec} controller for the {core.name}")
        build = driver.build_driver(directory, work, target)
        native = driver.build_driver(directory, work, host)
        progress(f"running the {prec} controller under qemu-system-arm -M {core.machine}")
        on_core = driver_outputs(build, vectors)
        rows += compare(
            on_core, reference, build=f"{prec} {core.name}", against="reference", tolerance=against_reference[prec]
        )
        rows += compare(
            on_core,
            driver_outputs(native, vectors),
            build=f"{prec} {core.name}",
            against=f"{host.name} build",
            tolerance=CORTEXM_HOST_TOLERANCE[prec],
        )
        report.sizes[f"{prec} {core.name}"] = build.sizes()
