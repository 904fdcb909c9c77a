"""Render a ``ControllerSpec`` into the C files of ``generated/<p>/`` (Jinja2 templates).

The context handed to the templates is plain data built from the spec alone:
the same spec always renders the same bytes (no dates, no paths, sorted
everything). The file list is explicit data, not a directory walk. Output is
written to a temporary directory beside the destination and moved into place
only when complete; a destination that hinfgen did not create is never touched.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import math
import textwrap
from pathlib import Path
from typing import Callable

import casadi as ca
import jinja2

from .. import __version__
from ..design.law import law_matrices
from ..dynamics.graphs import coriolis_matrix_function, gravity_function, mass_matrix_function
from ..robot import motion
from ..targets import budget, cortexm, ds1103, footprint
from ..util import exact, outdir
from ..util.cache import cache_root
from ..util.errors import HinfgenError, shown
from . import lawgraph, sincos
from .cprinter import OpCount, PrintedBody, literal, print_function
from .spec import ControllerSpec

MANIFEST = ".hinfgen-manifest"
PAPER_QF = motion.PAPER_QF
PAPER_T = motion.PAPER_T

#: Every --target; the Cortex-M ones get the host files and their bare-metal example.
CORTEX_M = tuple(cortexm.CORES)
ALL_TARGETS = ("host", "ds1103", *CORTEX_M)
# (template, output file name with {p} for the prefix, targets that get it)
FILES = (
    ("c/hinf.h.j2", "{p}_hinf.h", ALL_TARGETS),
    ("c/hinf.c.j2", "{p}_hinf.c", ALL_TARGETS),
    ("c/traj.h.j2", "{p}_traj.h", ALL_TARGETS),
    ("c/traj.c.j2", "{p}_traj.c", ALL_TARGETS),
    ("c/Makefile.j2", "Makefile", ALL_TARGETS),
    # the target-independent real-time step, its board-adapter interface and the host SIL harness
    ("rt/rt.h.j2", "{p}_rt.h", ALL_TARGETS),
    ("rt/rt.c.j2", "{p}_rt.c", ALL_TARGETS),
    ("rt/board.h.j2", "{p}_board.h", ALL_TARGETS),
    ("sil/board_sil.h.j2", "{p}_board_sil.h", ALL_TARGETS),
    ("sil/board_sil.c.j2", "{p}_board_sil.c", ALL_TARGETS),
    ("sil/sil_main.c.j2", "{p}_sil_main.c", ALL_TARGETS),
    # the hand-coded DS1103 application, its board adapter, and the RTLib declarations for the host check
    ("ds1103/board_ds1103.c.j2", "{p}_board_ds1103.c", ("ds1103",)),
    ("ds1103/ds1103_main.c.j2", "{p}_ds1103_main.c", ("ds1103",)),
    ("ds1103/rtlib_decl.h.j2", "ds1103_rtlib_decl.h", ("ds1103",)),
    # the bare-metal Cortex-M example: vector table and start-up, memory map, SysTick main
    ("cortexm/startup.c.j2", "{p}_cortexm_startup.c", CORTEX_M),
    ("cortexm/link.ld.j2", "{p}_cortexm.ld", CORTEX_M),
    ("cortexm/main.c.j2", "{p}_cortexm_main.c", CORTEX_M),
)
#: The excitation reference (``--reference``), for every target.
EXCITE_FILES = (
    ("c/excite.h.j2", "{p}_excite.h", ALL_TARGETS),
    ("c/excite.c.j2", "{p}_excite.c", ALL_TARGETS),
)

#: Default velocity-filter cutoff as a fraction of the sample rate (see the rt header).
VEL_CUTOFF_PER_RATE = 0.25
#: Default pass bounds of the SIL program: max |q - qr| over the run and at its end (rad or m).
SIL_E_MAX = 0.02
SIL_E_FINAL = 0.002
#: The SIL fails a run with joints saturated in more than this fraction of its periods (the rule of
#: ``sim/verdict.py``, which a later stage holds: a test keeps the two equal).
SIL_SATURATION_FRACTION = 0.5
#: The processor (and SysTick) clock of QEMU's mps2 boards, the Cortex-M example's default.
QEMU_SYSTICK_HZ = 25_000_000


@dataclasses.dataclass(frozen=True)
class FunctionBody:
    """One generated C function: its parameters (to mark as used), declarations, statements."""

    params: tuple[str, ...]
    declarations: tuple[str, ...]
    statements: tuple[str, ...]
    ops: OpCount
    uses_sincos: bool


@dataclasses.dataclass(frozen=True)
class Rendered:
    """Generated files (name -> text) and the figures worth showing a user."""

    prefix: str
    files: dict[str, str]
    ops: dict[str, OpCount]
    digest: str
    ppc750: footprint.Footprint | None = None  # measured for the DS1103 target


def _body(printed: PrintedBody, params: tuple[str, ...]) -> FunctionBody:
    return FunctionBody(
        params, tuple(printed.declarations), tuple(printed.statements), printed.ops, printed.uses_sincos
    )


def build_graphs(spec: ControllerSpec) -> dict[str, tuple[ca.Function, tuple[str, ...], tuple[str, ...]]]:
    """Symbolic graphs of the exported functions with their C parameter names."""
    robot = spec.robot
    law_params = ("q", "qd", "qr", "qdr", "qddr", "ei")
    matrices = law_matrices(spec.design)
    return {
        "control_law": (
            lawgraph.control_law_function(robot, *matrices, spec.friction_compensation),
            law_params,
            ("tau",),
        ),
        "integral_gain": (lawgraph.integral_gain_function(robot, *matrices), ("q", "qd"), ("gain",)),
        "mass_matrix": (mass_matrix_function(robot), ("q",), ("M",)),
        "coriolis_matrix": (coriolis_matrix_function(robot), ("q", "qd"), ("C",)),
        "gravity": (gravity_function(robot), ("q",), ("G",)),
    }


def build_functions(spec: ControllerSpec, graphs=None) -> dict[str, FunctionBody]:
    """The exported functions printed as C."""
    graphs = graphs or build_graphs(spec)
    upper, real = spec.prefix.upper(), f"{spec.prefix}_real"
    return {
        name: _body(
            print_function(fn, list(ins), list(outs), upper, real, spec.precision, sincos=f"{spec.prefix}_sincos"), ins
        )
        for name, (fn, ins, outs) in graphs.items()
    }


def inputs_reach_outputs(law: ca.Function) -> bool:
    """True when every entry of q, qd, qr, qdr, qddr reaches tau (q and qr also reach the integral).

    The law has no division, comparison or min/max, so a non-finite value anywhere in its
    inputs' paths stays non-finite up to tau: a structural dependency is enough."""
    if any(law.instruction_id(k) in (ca.OP_DIV, ca.OP_INV) for k in range(law.n_instructions())):
        return False
    inputs = law.sx_in()
    tau = law.call(inputs)[0]
    reaches = [ca.which_depends(tau, inputs[i], 1, True) for i in (1, 3, 4)]  # qd, qdr, qddr
    return all(all(flags) for flags in reaches)


def step_overhead(n: int) -> OpCount:
    """Arithmetic that a normal step adds to the law: 2n finiteness tests and the integral update."""
    return OpCount(adds=2 * n + 2 * n, multiplies=n)


def design_summary(design) -> str:
    data = design.to_dict()
    keys = [k for k in ("law", "case", "gamma", "rho", "weights") if k in data]
    return ", ".join(f"{k}={data[k]}" for k in keys)


def synthesis_lines(synthesis) -> list[str]:
    """The header's lines on the weights' choice and the sampled-data check (none without a synthesis)."""
    if synthesis is None:
        return []
    out = []
    for line in synthesis.lines():
        indent = len(line) - len(line.lstrip())
        out += textwrap.wrap(line, width=100, initial_indent=" " * indent, subsequent_indent=" " * (indent + 2))
    return out


def _realtime_context(spec: ControllerSpec, lit: str) -> dict:
    """Drive, limit and default-tuning data of the real-time step, the board adapters and the SIL."""
    robot, dt = spec.robot, spec.dt
    for i, joint in enumerate(robot.joints):
        for field in ("encoder_lines", "gear_ratio", "torque_full_scale"):
            value = getattr(joint.drive, field)
            if not (math.isfinite(value) and value > 0):
                raise HinfgenError(
                    f"joint {i + 1} ({joint.name}): drive {field} must be a positive number, got {shown(value)}"
                )
    lines_per_unit = [
        exact.to_float(exact.rational(j.drive.encoder_lines) * exact.rational(j.drive.gear_ratio) / (2 * exact.pi()))
        for j in robot.joints
    ]
    if spec.target == "ds1103":
        ds1103.check(robot, lines_per_unit)
    big = 1e30  # 'no limit' in the C tables
    joints = []
    for i, (joint, lines) in enumerate(zip(robot.joints, lines_per_unit)):
        drive, limits = joint.drive, joint.limits
        unit = "rad" if joint.kind == "revolute" else "m"
        span = ds1103.counter_span(i + 1, lines)
        q_min, q_max = limits.position if limits.position is not None else (-big, big)
        tau_ref = limits.torque if limits.torque is not None else drive.torque_full_scale
        joints.append(
            {
                "index": i,
                "name": joint.name,
                "kind": joint.kind,
                "unit": unit,
                "channel": i + 1,
                "encoder_lines": f"{drive.encoder_lines:g}",
                "gear_ratio": f"{drive.gear_ratio:g}",
                "lines_per_unit": literal(lines, ""),
                "lines_per_unit_text": f"{lines:.6g}",
                "counts_per_unit": literal(4 * lines, lit),
                "counter_span": f"{span:.4g}",
                "full_scale": literal(drive.torque_full_scale, lit),
                "full_scale_text": f"{drive.torque_full_scale:g}",
                "q_min": literal(q_min, lit),
                "q_max": literal(q_max, lit),
                "qd_max": literal(limits.velocity if limits.velocity is not None else big, lit),
                "e_max": literal(0.25 if joint.kind == "revolute" else 0.05, lit),
                "tau_ref": literal(tau_ref, lit),
            }
        )
    alpha = exact.to_float(1 - exact.exp(-2 * exact.pi() * exact.rational(VEL_CUTOFF_PER_RATE)))
    ka, kv, ku = (m.reshape(-1).tolist() for m in law_matrices(spec.design))
    return {
        "joints": joints,
        "names_c": ", ".join(_c_string(j["name"]) for j in joints),
        "units_c": ", ".join(_c_string(j["unit"]) for j in joints),
        "dt_text": f"{dt:g}",
        "vel_alpha": literal(alpha, lit),
        "vel_alpha_text": f"{alpha:.4g}",
        "vel_cutoff_text": f"{VEL_CUTOFF_PER_RATE / dt:.4g}",
        "turnaround_max": literal(float(f"{0.9 * dt:.12g}"), lit),
        "watchdog": literal(float(f"{5 * dt:.12g}"), lit),
        "gains": {
            name: [literal(v, lit, spec.precision) for v in values]
            for name, values in (("ka", ka), ("kv", kv), ("ku", ku))
        },
        "sil": {
            "e_max": literal(SIL_E_MAX, ""),
            "e_max_text": f"{SIL_E_MAX:g}",
            "e_final": literal(SIL_E_FINAL, ""),
            "e_final_text": f"{SIL_E_FINAL:g}",
            "saturation": literal(SIL_SATURATION_FRACTION, ""),
            "saturation_text": f"{100 * SIL_SATURATION_FRACTION:g}",
        },
    }


def _c_string(text: str) -> str:
    """A C string literal of printable ASCII ``text`` (others as octal escapes)."""
    out = []
    for ch in text:
        if ch in '"\\?':
            out.append("\\" + ch)
        elif " " <= ch <= "~":
            out.append(ch)
        else:
            out.extend(f"\\{b:03o}" for b in ch.encode())
    return '"' + "".join(out) + '"'


def _motion_context(spec: ControllerSpec, lit: str) -> dict | None:
    """Tables of the motion the real-time program runs (``robot/motion.py``); None for the paper's motion
    (the files are then those of the paper's experiment) and with ``--reference``."""
    if spec.motion is None or spec.reference is not None:
        return None
    m = spec.motion
    duration = float(_run_seconds(spec))
    return {
        "points": len(m.times),
        "time": [literal(t, lit) for t in m.times],
        "q": [[literal(v, lit) for v in q] for q in m.points],
        "duration": literal(duration, lit),
        "duration_text": f"{duration:g}",
        "end_text": f"{m.end_time:g}",
    }


def _run_seconds(spec: ControllerSpec):
    """The run time of the SIL and Cortex-M programs (exact): the motion's (its ``duration``, else its last
    waypoint and one second of holding), or the paper's quintic and one second of holding."""
    motion = spec.motion if spec.reference is None else None
    if motion is None:
        return exact.rational(PAPER_T) + 1
    return exact.rational(motion.run_time(motion.end_time + 1.0))


def _compensation_context(compensation) -> dict | None:
    """The header's table of the feed-forward friction compensation (``compensation.py``)."""
    if compensation is None:
        return None
    return {
        "fraction": f"{compensation.fraction:g}",
        "joints": [
            {"index": i + 1, "viscous": f"{b:g}", "plus": f"{c[0]:g}", "minus": f"{c[1]:g}", "velocity": f"{v:g}"}
            for i, (b, c, v) in enumerate(zip(compensation.viscous, compensation.coulomb, compensation.velocity))
        ],
    }


def _excite_context(reference, lit: str, precision: str) -> dict | None:
    """Constants of ``<p>_excite.c``: the excitation file's values, each rounded once (``excitation.py``)."""
    if reference is None:
        return None

    def text(value: float) -> str:
        return literal(value, lit, precision)

    harmonics = reference.harmonics
    period = exact.to_float(2 * exact.pi() / exact.rational(reference.omega_f))
    return {
        "harmonics": harmonics,
        "omega": text(reference.omega_f),
        "omega_text": f"{reference.omega_f:.6g}",
        "period": text(period),
        "period_text": f"{period:.6g}",
        "q0": [text(v) for v in reference.q0],
        "a": [[text(v) for v in row] for row in reference.a],
        "b": [[text(v) for v in row] for row in reference.b],
        "one": [text(1.0)] * len(reference.q0),
    }


def _horner(coefficients: list[str]) -> str:
    """c0 + z * (c1 + z * (...)) as C text."""
    text = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        text = f"({c} + z * {text})"
    return text


def _sincos_context(lit: str, precision: str) -> dict:
    """Literals of the generated ``<p>_sincos`` (``sincos.py``), in the code's precision."""
    values = sincos.constants(precision)

    def text(value: float) -> str:
        return literal(value, lit, precision)

    return {
        "segments": sincos.SEGMENTS,
        "half_turn": sincos.SEGMENTS // 2,
        "limit": text(values["limit"]),
        "limit_value": f"{values['limit']:g}",
        "shift_exponent": int(values["round_shift"] / 1.5).bit_length() - 1,
        "round_shift": text(values["round_shift"]),
        "inverse_step": text(values["inverse_step"]),
        "c1": text(values["c1"]),
        "c2": text(values["c2"]),
        "sin_poly": _horner([text(v) for v in values["sin_taylor"]]),
        "cos_poly": _horner([text(v) for v in values["cos_taylor"]]),
        "table": [(text(s), text(c)) for s, c in values["table"]],
    }


def render(spec: ControllerSpec, on_compile: Callable[[str], None] | None = None) -> Rendered:
    """All files of the controller, as text. For the DS1103 target the header also states the
    PowerPC 750 object size, measured by compiling the controller (``footprint``; ``on_compile``
    is told when that compiler runs)."""
    robot, p = spec.robot, spec.prefix
    cortexm.check_precision(spec.target, spec.precision)
    upper = p.upper()
    lit = f"{upper}_LIT"
    graphs = build_graphs(spec)
    functions = build_functions(spec, graphs)
    n = robot.ndof
    ops = {"law": functions["control_law"].ops, "step": functions["control_law"].ops + step_overhead(n)}
    if robot.torque_limits is not None:  # called by a step only when a joint saturates
        ops["integral_gain"] = functions["integral_gain"].ops
    limits = robot.torque_limits
    paper_qf = [PAPER_QF[i] if i < len(PAPER_QF) else 0.0 for i in range(n)]
    kinds = sorted({j.kind for j in robot.joints})
    digest = spec.digest()
    context = {
        "p": p,
        "P": upper,
        "version": __version__,
        "digest": digest,
        "ndof": n,
        "joint_kinds": ", ".join(kinds),
        "reduction": robot.model_reduction,
        "design_summary": design_summary(spec.design),
        "synthesis_lines": synthesis_lines(spec.synthesis),
        "compensation": _compensation_context(spec.friction_compensation),
        "precision": spec.precision,
        "dt_literal": literal(spec.dt, lit),
        "ops": {k: str(v) for k, v in ops.items()},
        "functions": functions,
        "sincos": _sincos_context(lit, spec.precision) if any(f.uses_sincos for f in functions.values()) else None,
        "inputs_reach_outputs": inputs_reach_outputs(graphs["control_law"][0]),
        "has_torque_limits": limits is not None,
        "torque_limits": [literal(v, lit) for v in limits] if limits is not None else [],
        "paper": {
            "qf": [literal(v, lit) for v in paper_qf],
            "zero": [literal(0.0, lit)] * n,
            "T_literal": literal(PAPER_T, lit),
        },
        "target": spec.target,
        "rt": _realtime_context(spec, lit),
        "excite": _excite_context(spec.reference, lit, spec.precision),
        "motion": _motion_context(spec, lit),
        "ppc750": None,
        "core": cortexm.CORES.get(spec.target),
        "cortexm_figures": None,
        "core_hz_text": f"{QEMU_SYSTICK_HZ:,}".replace(",", " "),
        "period_cycles": int(exact.rational(spec.dt) * QEMU_SYSTICK_HZ + exact.rational(0.5)),
        "run_periods": int(_run_seconds(spec) / exact.rational(spec.dt) + exact.rational(0.5)),
    }
    env = _environment()

    def render_files() -> dict[str, str]:
        return {
            output.format(p=p): env.get_template(template).render(context)
            for template, output, targets in FILES + (EXCITE_FILES if spec.reference is not None else ())
            if spec.target in targets
        }

    files = render_files()
    if spec.target == "ds1103":  # the size is a comment: the measured code is the final code
        context["ppc750"] = footprint.measure(p, files, on_compile)
        files = render_files()
    elif spec.target in CORTEX_M:  # the stack bound likewise
        context["cortexm_figures"] = budget.header_figures(p, files, cortexm.CORES[spec.target])
        files = render_files()
    files[MANIFEST] = _manifest(files, digest)
    return Rendered(p, files, {k: v for k, v in ops.items()}, digest, context["ppc750"])


@functools.lru_cache(maxsize=None)
def _environment() -> jinja2.Environment:
    root = importlib.resources.files("hinfgen.templates")
    compiled = cache_root() / "jinja"  # compiled templates: parsing them costs more than rendering
    compiled.mkdir(parents=True, exist_ok=True)
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(root)),
        undefined=jinja2.StrictUndefined,
        bytecode_cache=jinja2.FileSystemBytecodeCache(str(compiled)),
        autoescape=False,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def with_file(rendered: Rendered, name: str, text: str) -> Rendered:
    """``rendered`` with one more file (a report made from the others, e.g. ``MISRA.md``)."""
    files = {k: v for k, v in rendered.files.items() if k != MANIFEST}
    files[name] = text
    files[MANIFEST] = _manifest(files, rendered.digest)
    return dataclasses.replace(rendered, files=files)


def _manifest(files: dict[str, str], digest: str) -> str:
    lines = [f"hinfgen {__version__}", f"spec {digest}"] + sorted(files)
    return "\n".join(lines) + "\n"


def check_destination(out: Path) -> None:
    """Refuse ``out`` before the rendering (and the PowerPC compile) when :func:`write` would."""
    outdir.check_destination(Path(out), MANIFEST, "hinfgen generate")


def write(rendered: Rendered, out: Path) -> Path:
    """Write the files to ``out`` atomically; refuse a directory hinfgen did not create."""

    def fill(staging: Path) -> None:
        for name, text in sorted(rendered.files.items()):
            (staging / name).write_text(text)

    return outdir.replace_directory(out, MANIFEST, "hinfgen generate", fill)


def warnings(spec: ControllerSpec) -> list[str]:
    """What a user should know before running the generated controller (the synthesis's warnings)."""
    return [] if spec.synthesis is None else list(spec.synthesis.warnings)
