"""``hinfgen verify``: generate, compile and compare the C controller with the NumPy reference."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from .. import api
from ..check.verify import TARGETS
from . import common
from .gains import add_design_arguments

DESCRIPTION = """\
Generate the controller into a temporary directory (or --out), build it with cffi and compare
M, C, G, control_law and consecutive step calls (integral, saturation, faults) with the
independent NumPy reference (hinfgen.dynamics.reference, hinfgen.check.stepref) on reproducible random vectors.
Error per sample: ||got - ref||_2 / max(1, ||ref||_2); tolerance 1e-13 (double), 1e-5 (float),
or --tolerance (a robot whose numbers span many orders of magnitude rounds more).
--precision float also checks the double build and reports what float loses against it.
--target ppc750 cross-compiles for the PowerPC 750 (C89, -mcpu=750, static) and runs the same
vectors under qemu-ppc (apt-get install gcc-powerpc-linux-gnu libc6-dev-powerpc-cross qemu-user).
--target cortex-m7 or cortex-m4f builds them bare metal for the core and runs them under
qemu-system-arm (mps2-an500, mps2-an386) with semihosting; the core must agree bit for bit with
the same driver built for the host (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi
qemu-system-arm). The cortex-m4f has a single-precision FPU: use --precision float there.
Exit status 0 when every check passes, 1 when one fails, 2 on a usage or input error.
"""

EPILOG = """\
examples:
  hinfgen verify rm10
  hinfgen verify my_robot.yaml --states 10000 --precision float
  hinfgen verify rm10 --target ppc750
  hinfgen verify rm10 --target cortex-m7
  hinfgen verify rm10 --target cortex-m4f --precision float
  hinfgen verify puma560 --json > verify.json
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "verify",
        help="compare the generated C with the NumPy reference",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common.add_robot_argument(parser)
    add_design_arguments(parser)
    parser.add_argument(
        "--states", type=int, default=1000, metavar="N", help="random states for M, C, G and control_law (default 1000)"
    )
    parser.add_argument("--steps", type=int, default=1000, metavar="K", help="consecutive step calls (default 1000)")
    parser.add_argument(
        "--precision",
        choices=["double", "float"],
        default="double",
        help="build to check; float also checks double and compares the two",
    )
    parser.add_argument(
        "--target",
        choices=list(TARGETS),
        default="host",
        help="ppc750: also cross-compile and run under qemu-ppc; cortex-m7 (double or float), "
        "cortex-m4f (float): under qemu-system-arm with semihosting",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the random vectors (default 0)")
    parser.add_argument("--dt", type=float, default=1e-3, help="sample time in seconds (default 1e-3)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="keep the generated controllers in OUT/<name>_<precision> (default: a temporary "
        "directory, removed afterwards)",
    )
    parser.add_argument(
        "--jobs", type=int, default=None, help="processes for the reference dynamics (default: the number of CPUs)"
    )
    parser.add_argument(
        "--sizes", action="store_true", help="report the object code sizes (always done with --target ppc750)"
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        default=None,
        metavar="REL",
        help="relative bound against the reference (default 1e-13 double, 1e-5 float)",
    )
    parser.add_argument("--json", action="store_true", help="machine-readable report on stdout")
    common.add_compensation_arguments(parser)
    parser.set_defaults(func=run)


def _progress_printer():
    """Stage messages on stderr once the run has taken a second; counters at most every 2 s."""
    start = time.perf_counter()
    last = [0.0]

    def say(message: str) -> None:
        now = time.perf_counter() - start
        counter = message.startswith("reference dynamics")
        if now < 1.0 or (counter and now - last[0] < 2.0):
            return
        last[0] = now
        print(f"verify [{now:5.0f} s] {message}", file=sys.stderr, flush=True)

    return say


def run(args: argparse.Namespace) -> int:
    robot = common.robot_from_args(args, show_warnings=not args.json)
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    report = api.verify(
        robot,
        api.gains(robot, **common.design_options(args), dt=None),  # the C against the maths, stable or not
        states=args.states,
        steps=args.steps,
        precision=args.precision,
        target=args.target,
        seed=args.seed,
        dt=args.dt,
        out=args.out,
        jobs=jobs,
        sizes=args.sizes,
        progress=_progress_printer(),
        friction_compensation=args.friction_compensation,
        friction_velocity=args.friction_velocity,
        tolerance=args.tolerance,
        warn=lambda message: print(f"warning: {message}", file=sys.stderr),
    )
    if args.json:
        sys.stdout.write(json.dumps(report.to_dict(), indent=2, sort_keys=True) + "\n")
    else:
        sys.stdout.write(report.table())
    return 0 if report.passed else 1
