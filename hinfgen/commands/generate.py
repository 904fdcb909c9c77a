"""``hinfgen generate``: derive, synthesise, render and write the embedded C controller."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..codegen import render as codegen
from ..codegen.spec import ControllerSpec
from ..ident.excitation import read_excitation
from ..robot.motion import paper_motion
from ..targets import misra
from ..targets.cortexm import CORES
from ..util.errors import HinfgenError
from . import common
from .gains import add_design_arguments, add_sampling_arguments, print_notes, synthesis_from_args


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


def spec_from_args(args: argparse.Namespace) -> ControllerSpec:
    robot = common.robot_from_args(args)
    if not (args.dt > 0 and args.dt < 1.0):
        raise HinfgenError(f"--dt must be a sample time in seconds in (0, 1), got {args.dt}")
    reference = None if args.reference is None else read_excitation(args.reference, robot.ndof, robot.name)
    motion = None
    if args.motion is not None:
        if reference is not None:
            raise HinfgenError("give either --motion or --reference, not both")
        motion, reference = common.read_motion_file(args.motion, robot)
    if reference is None:
        motion = common.motion_for(robot, motion)
        if motion.same_as(paper_motion(robot.ndof)):
            motion = None  # the paper's experiment: its files are unchanged
    synthesis = synthesis_from_args(args, robot, args.dt)  # after the files are checked: it takes seconds
    return ControllerSpec(
        robot=robot,
        design=synthesis.design,
        dt=args.dt,
        precision=args.precision,
        target=args.target,
        friction_compensation=common.compensation_from_args(args, robot),
        reference=reference,
        motion=motion,
        synthesis=synthesis,
    )


def run(args: argparse.Namespace) -> int:
    spec = spec_from_args(args)
    out = args.out or Path("generated") / spec.prefix
    codegen.check_destination(out)  # before the rendering and the PowerPC compile
    rendered = codegen.render(
        spec, on_compile=lambda command: print(f"measuring the PowerPC 750 object size: {command} ...", file=sys.stderr)
    )
    analysis = misra.analyse(rendered.files)
    rendered = codegen.with_file(rendered, "MISRA.md", misra.markdown(spec.prefix, spec.target, analysis))
    codegen.write(rendered, out)
    print(f"wrote {out}/ ({', '.join(sorted(n for n in rendered.files if not n.startswith('.')))})")
    print(f"  spec {rendered.digest[:16]}, {spec.precision}, dt = {spec.dt:g} s, law {spec.design.law}")
    for line in spec.synthesis.lines():
        print(f"  {line}")
    if spec.reference is not None:
        print("  motion: the excitation (ramped in from the starting posture)")
    else:
        motion = spec.motion or paper_motion(spec.robot.ndof)
        print(f"  motion: {motion.description}" + ("" if args.motion else " (--motion FILE gives your own)"))
    for name, ops in sorted(rendered.ops.items()):
        print(f"  {spec.prefix}_{'control_law' if name == 'law' else name}: {ops} operations")
    size = rendered.ppc750
    if size is not None and not size.missing:
        print(
            f"  PowerPC 750: {spec.prefix}_step and its callees {size.step_total} bytes of code, "
            f"{size.constants} bytes of constants"
        )
    elif size is not None:
        print(f"warning: PowerPC 750 object size not measured: {size.missing}", file=sys.stderr)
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
    print_notes(spec.synthesis)
    return 0
