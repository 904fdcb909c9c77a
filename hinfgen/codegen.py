"""Render a ``ControllerSpec`` into the C files of ``generated/<p>/`` (Jinja2 templates).

The context handed to the templates is plain data built from the spec alone:
the same spec always renders the same bytes (no dates, no paths, sorted
everything). The file list is explicit data, not a directory walk. Output is
written to a temporary directory beside the destination and moved into place
only when complete; a destination that hinfgen did not create is never touched.
"""
from __future__ import annotations

import dataclasses
import importlib.resources
import os
import shutil
import tempfile
from pathlib import Path

import jinja2

from . import __version__, lawgraph, sampling
from .cprinter import OpCount, PrintedBody, literal, print_function
from .errors import HinfgenError
from .spec import ControllerSpec

MANIFEST = ".hinfgen-manifest"
PAPER_QF = (0.6, -0.3, -0.3, 0.6, 0.6, 0.6)
PAPER_T = 4.3

# (template, output file name with {p} for the prefix, targets that get it)
FILES = (
    ("c/hinf.h.j2", "{p}_hinf.h", ("host", "ds1103")),
    ("c/hinf.c.j2", "{p}_hinf.c", ("host", "ds1103")),
    ("c/traj.h.j2", "{p}_traj.h", ("host", "ds1103")),
    ("c/traj.c.j2", "{p}_traj.c", ("host", "ds1103")),
    ("c/Makefile.j2", "Makefile", ("host", "ds1103")),
)


@dataclasses.dataclass(frozen=True)
class FunctionBody:
    """One generated C function: its parameters (to mark as used), declarations, statements."""

    params: tuple[str, ...]
    declarations: tuple[str, ...]
    statements: tuple[str, ...]
    ops: OpCount


@dataclasses.dataclass(frozen=True)
class Rendered:
    """Generated files (name -> text) and the figures worth showing a user."""

    prefix: str
    files: dict[str, str]
    ops: dict[str, OpCount]
    digest: str


def _body(printed: PrintedBody, params: tuple[str, ...]) -> FunctionBody:
    return FunctionBody(params, tuple(printed.declarations), tuple(printed.statements), printed.ops)


def build_functions(spec: ControllerSpec) -> dict[str, FunctionBody]:
    """Symbolic graphs of the exported functions, printed as C."""
    robot, design = spec.robot, spec.design
    upper, real = spec.prefix.upper(), f"{spec.prefix}_real"
    law_params = ("q", "qd", "qr", "qdr", "qddr", "ei")
    graphs = {
        "control_law": (lawgraph.control_law_function(robot, *lawgraph.law_matrices(design)), law_params,
                        ("tau",)),
        "mass_matrix": (lawgraph.mass_matrix_function(robot), ("q",), ("M",)),
        "coriolis_matrix": (lawgraph.coriolis_matrix_function(robot), ("q", "qd"), ("C",)),
        "gravity": (lawgraph.gravity_function(robot), ("q",), ("G",)),
    }
    return {name: _body(print_function(fn, list(ins), list(outs), upper, real), ins)
            for name, (fn, ins, outs) in graphs.items()}


def step_overhead(n: int) -> OpCount:
    """Arithmetic that step adds to the law: 7n finiteness tests and the integral update."""
    return OpCount(adds=7 * n + 2 * n, multiplies=n)


def design_summary(design) -> str:
    data = design.to_dict()
    keys = [k for k in ("law", "case", "gamma", "rho", "weights") if k in data]
    return ", ".join(f"{k}={data[k]}" for k in keys)


def render(spec: ControllerSpec) -> Rendered:
    """All files of the controller, as text."""
    robot, p = spec.robot, spec.prefix
    upper = p.upper()
    lit = f"{upper}_LIT"
    functions = build_functions(spec)
    n = robot.ndof
    ops = {"law": functions["control_law"].ops, "step": functions["control_law"].ops + step_overhead(n)}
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
        "precision": spec.precision,
        "dt_literal": literal(spec.dt, lit),
        "ops": {k: str(v) for k, v in ops.items()},
        "functions": functions,
        "has_torque_limits": limits is not None,
        "torque_limits": [literal(v, lit) for v in limits] if limits is not None else [],
        "paper": {"qf": [literal(v, lit) for v in paper_qf], "zero": [literal(0.0, lit)] * n,
                  "T_literal": literal(PAPER_T, lit)},
    }
    env = _environment()
    files = {}
    for template, output, targets in FILES:
        if spec.target in targets:
            files[output.format(p=p)] = env.get_template(template).render(context)
    files[MANIFEST] = _manifest(files, digest)
    return Rendered(p, files, {k: v for k, v in ops.items()}, digest)


def _environment() -> jinja2.Environment:
    root = importlib.resources.files("hinfgen.templates")
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(root)), undefined=jinja2.StrictUndefined,
                              autoescape=False, keep_trailing_newline=True, trim_blocks=True,
                              lstrip_blocks=True)


def _manifest(files: dict[str, str], digest: str) -> str:
    lines = [f"hinfgen {__version__}", f"spec {digest}"] + sorted(files)
    return "\n".join(lines) + "\n"


def write(rendered: Rendered, out: Path) -> Path:
    """Write the files to ``out`` atomically; refuse a directory hinfgen did not create."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not (out / MANIFEST).is_file())):
        raise HinfgenError(f"{out} exists and was not created by hinfgen (no {MANIFEST}); "
                           "refusing to overwrite it; choose another --out or remove it")
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        for name, text in sorted(rendered.files.items()):
            (staging / name).write_text(text)
        if out.exists():
            retired = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            os.rename(out, retired / "old")
            os.rename(staging, out)
            shutil.rmtree(retired)
        else:
            os.rename(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return out


def warnings(spec: ControllerSpec) -> list[str]:
    """What a user should know before running the generated controller."""
    out = []
    limit = sampling.dt_limit(spec.robot, spec.design)
    if spec.dt >= limit:
        out.append(f"dt = {spec.dt:g} s is above the estimated zero-order-hold stability limit "
                   f"{limit:.3g} s of the fast s-loop (notes section 6); expect an unstable closed loop")
    elif spec.dt > 0.5 * limit:
        out.append(f"dt = {spec.dt:g} s is more than half the estimated stability limit {limit:.3g} s")
    return out
