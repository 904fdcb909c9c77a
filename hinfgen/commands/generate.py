"""``hinfgen generate``: derive, synthesise, render and write the embedded C controller."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import api
from ..targets import misra
from ..targets.cortexm import CORES
from . import common
from .gains import add_design_arguments, add_sampling_arguments, print_notes, synthesis_options


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "generate", help="write the C controller into generated/<robot>/", description=__doc__
    )
    common.add_robot_argument(parser)
    add_design_arguments(parser)
    parser.add_argument("--out", type=Path, default=None, help="output directory (default generated/<name>)")
    add_sampling_arguments(parser)
    parser.add_argument("--precision", choices=["double", "float"], default="double")
    parser.add_argument(
        "--target",
        choices=["host", "ds1103", *CORES],
        default="host",
        help="ds1103 adds the real-time main and its board adapter; cortex-m7 (double or "
        "float) and cortex-m4f (float only: its FPU is single precision) add a "
        "bare-metal example (vector table, linker script, SysTick main, make qemu)",
    )
    parser.add_argument(
        "--reference",
        type=Path,
        default=None,
        metavar="EXCITE.yaml",
        help="the real-time program follows this excitation file (hinfgen excite), ramped in "
        "from the starting posture, instead of the quintic",
    )
    parser.add_argument(
        "--motion",
        type=Path,
        default=None,
        metavar="FILE.yaml",
        help="the real-time and SIL programs' motion: waypoints {time: s, q: [rad or m]} with a "
        "quintic between them, or an excitation file (as --reference); default: the paper's "
        "motion where it fits the robot's limits, else one fitted inside them",
    )
    common.add_compensation_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    robot = common.robot_from_args(args)
    out = api.generate(
        robot,
        out=args.out,
        dt=args.dt,
        precision=args.precision,
        target=args.target,
        friction_compensation=args.friction_compensation,
        friction_velocity=args.friction_velocity,
        reference=args.reference,
        motion=args.motion,
        on_compile=lambda command: print(f"measuring the PowerPC 750 object size: {command} ...", file=sys.stderr),
        **synthesis_options(args),
    )
    prefix, synthesis = out.prefix, out.synthesis
    print(f"wrote {out.directory}/ ({', '.join(out.files)})")
    print(f"  spec {out.digest[:16]}, {args.precision}, dt = {args.dt:g} s, law {synthesis.design.law}")
    for line in synthesis.lines():
        print(f"  {line}")
    own = args.motion is None and args.reference is None
    print(f"  motion: {out.motion}" + (" (--motion FILE gives your own)" if own else ""))
    for name, ops in out.operations.items():
        print(f"  {prefix}_{'control_law' if name == 'law' else name}: {ops} operations")
    size = out.ppc750
    if size is not None and not size.missing:
        print(
            f"  PowerPC 750: {prefix}_step and its callees {size.step_total} bytes of code, "
            f"{size.constants} bytes of constants"
        )
    elif size is not None:
        print(f"warning: PowerPC 750 object size not measured: {size.missing}", file=sys.stderr)
    analysis = out.misra
    if analysis.missing:
        print(f"warning: MISRA C:2012 not checked: {analysis.missing}", file=sys.stderr)
    else:
        required = sum(1 for rule in analysis.counts if misra.category(rule) == "required")
        print(
            f"  MISRA C:2012 ({analysis.cppcheck}): {sum(analysis.counts.values())} findings of "
            f"{len(analysis.counts)} rules, {required} required rules deviated (MISRA.md)"
        )
        for problem in misra.problems(analysis):
            print(f"warning: MISRA C:2012: {problem}", file=sys.stderr)
    print_notes(out.notes, out.warnings)
    return 0
