"""``hinfgen gains``: synthesise and certify the H-infinity PID (or PD) gains."""

from __future__ import annotations

import argparse
import json
import sys
import time

from .. import api
from ..design.report import format_design
from . import common

DESCRIPTION = """\
Synthesise and certify the nonlinear H-infinity PID (or PD) gains of the paper.
Prints a, b, r (particular case) or T1 = rho I, T2, T3, S, Y, Z (general case),
the gains K_D, K_P, K_I in terms of M and C, and a certificate: the residual of
eq. (15), V > 0 (eq. 14), R > 0, Q - Cbar R^-1 Cbar^T > 0, gamma^2 > lambda_max(R),
the error-filter poles, gamma*rho and the sampled-data check at --dt (the
zero-order-hold loop's worst spectral radius over postures and velocities inside
the limits: the largest stable dt and the margin). A design that fails any check
is refused (exit code 2). Without weight options the weights are Table 2 where
it is stable sampled with margin, else Table 2's error weights with the smallest
wu that is; the output says which and why. The weights file format is described
in hinfgen/design/weights.py.
"""

EPILOG = """\
examples:
  hinfgen gains rm10                                   # the paper's Table 2 weights
  hinfgen gains my_arm.yaml --dt 0.001                 # the default weights for that robot and sample time
  hinfgen gains rm10 --w1 0.5 --w2 1 --w3 3 --wu 0.4   # particular case (section 4)
  hinfgen gains rm10 --weights design.yaml --gamma 0.6 # general case: full Q, R, Cbar
  hinfgen gains rm10 --weights design.yaml --min-gamma # smallest certified gamma
  hinfgen gains rm10 --weights design.yaml --min-gamma-rho # the gamma minimising gamma*rho
  hinfgen gains rm10 --law pd                          # no integral term (Feng-Postlethwaite)
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "gains",
        help="synthesise the certified nonlinear H-infinity PID gains",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common.add_robot_argument(parser)
    add_design_arguments(parser)
    add_sampling_arguments(parser)
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def add_design_arguments(parser: argparse.ArgumentParser) -> None:
    """The weights, gamma and law options, shared with ``generate``, ``verify`` and ``simulate``."""
    w = parser.add_argument_group("particular-case weights (Q_i = w_i^2 I, R = wu^2 I; defaults: Table 2)")
    for name, helptext in (
        ("w1", "speed-error weight"),
        ("w2", "position-error weight"),
        ("w3", "integral-error weight (PID only)"),
        ("wu", "control-effort weight"),
    ):
        w.add_argument(f"--{name}", type=float, default=None, metavar="W", help=helptext)
    parser.add_argument(
        "--weights",
        metavar="FILE",
        help="weights file (YAML): w1, w2, w3, wu or full Q, R, Cbar (see hinfgen.design.weights)",
    )
    g = parser.add_mutually_exclusive_group()
    g.add_argument(
        "--gamma",
        type=float,
        default=None,
        help="attenuation level (default: the file's gamma; particular case sqrt(2)*wu)",
    )
    g.add_argument(
        "--min-gamma",
        action="store_true",
        help="smallest certified gamma by bisection (general algorithm, inflation rule)",
    )
    g.add_argument(
        "--min-gamma-rho",
        action="store_true",
        help="the gamma minimising gamma*rho, the bound from d_tau to z (golden section, inflation rule)",
    )
    parser.add_argument(
        "--inflate",
        action="store_true",
        help="general case at a fixed gamma: raise Q1 to the smallest admissible Q1'(rho) "
        "and certify the HJ inequality (docs/theory.md §2(c))",
    )
    parser.add_argument(
        "--tol", type=float, default=1e-4, help="--min-gamma, --min-gamma-rho: tolerance on gamma (default 1e-4)"
    )
    parser.add_argument(
        "--gamma-hi",
        type=float,
        default=None,
        help="--min-gamma, --min-gamma-rho: upper end of the search (default: found by doubling, "
        "or where gamma*rho has risen again)",
    )
    parser.add_argument(
        "--law", choices=["pid", "pd"], default=None, help="pid (default) or pd, the predecessor without integral term"
    )


def progress_printer():
    """A ``progress`` callback that prints on stderr once the work has taken 1.5 s (the γ searches)."""
    start = time.perf_counter()

    def say(message: str) -> None:
        if time.perf_counter() - start > 1.5:
            print(message, file=sys.stderr, flush=True)

    return say


def add_sampling_arguments(parser: argparse.ArgumentParser, dt: bool = True) -> None:
    """``--dt`` (if asked) and ``--allow-unstable``, shared with ``generate`` and ``simulate``."""
    if dt:
        parser.add_argument(
            "--dt",
            type=float,
            default=1e-3,
            help="sample time in seconds (default 1e-3): the design is checked for the zero-order-hold loop at it",
        )
    parser.add_argument(
        "--allow-unstable",
        action="store_true",
        help="go on with weights or a dt that the sampled-data check finds unstable (for a study "
        "of the failure; the outputs say so)",
    )


def synthesis_options(args) -> dict:
    """The keyword arguments of ``hinfgen.api.synthesise`` (and ``generate``) from the command line."""
    return {
        **common.design_options(args),
        "allow_unstable": getattr(args, "allow_unstable", False),
        "progress": progress_printer(),
    }


def print_notes(notes, warnings) -> None:
    """Notes and warnings on stderr."""
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)


def dumps(obj, indent: int = 0) -> str:
    """JSON with sorted keys, one matrix row (or vector) per line."""
    pad, inner = "  " * indent, "  " * (indent + 1)
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{inner}{json.dumps(str(k))}: {dumps(obj[k], indent + 1)}" for k in sorted(obj)]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, list):
        if all(not isinstance(v, (dict, list)) for v in obj):
            return json.dumps(obj)
        return "[\n" + ",\n".join(inner + dumps(v, indent + 1) for v in obj) + "\n" + pad + "]"
    return json.dumps(obj)


def run(args: argparse.Namespace) -> int:
    robot = common.robot_from_args(args, show_warnings=not args.json)
    synthesis = api.synthesise(robot, dt=args.dt, **synthesis_options(args))
    design = synthesis.design
    if args.json:
        out = design.to_dict()
        out["robot"] = {"name": robot.name, "ndof": robot.ndof, "digest": robot.digest()}
        out["synthesis"] = synthesis.to_dict()
        sys.stdout.write(dumps(out) + "\n")
    else:
        print(f"weights: {synthesis.choice}")
        sys.stdout.write(format_design(design, robot.name, synthesis.sampled))
        print_notes(synthesis.notes, synthesis.warnings)
    return 0
