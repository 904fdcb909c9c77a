"""``hinfgen bench``: time the generated controller for one robot (and Pinocchio, when installed)."""
from __future__ import annotations

import argparse
import json
import sys

from ..bench import benchmark
from ..bench.report import markdown
from . import common

EPILOG = """\
prints ns per call of <p>_control_law and <p>_step (compiled -O2, timed in C), the same torque
computed by Pinocchio in the same process (pip install 'hinfgen[bench]'; its C++ harness is compiled
once, a minute or two, then cached), every time as a ratio to one Pinocchio rnea, the op count, the
object sizes for x86-64 and PowerPC 750, and the derivation, generation and compile times.
The design is the paper's Table 2 (a = 4, b = 6, r = 6.25). See bench/README.md.

examples:
  hinfgen bench puma560
  hinfgen bench myarm.urdf --tip tool0 --skip-pinocchio
  hinfgen bench rm10 --with-sympy --json
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser("bench", help="benchmark the generated controller against Pinocchio",
                                   description=__doc__, epilog=EPILOG,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    common.add_robot_argument(parser)
    parser.add_argument("--with-sympy", action="store_true",
                        help="also time the SymPy derivation (slow: about 30 s for 6 joints)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="also write results.md and results.json into DIR")
    benchmark.add_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    common.robot_from_args(args)  # validate and show the robot file's warnings once, up front
    config = benchmark.config_from_args(args, robots=(args.robot,), out=args.out, sympy=args.with_sympy,
                                    reduction=args.reduction, base=args.base, tip=args.tip)
    results = benchmark.run(config)
    if args.json:
        sys.stdout.write(json.dumps(results, indent=2, sort_keys=True) + "\n")
    else:
        sys.stdout.write(markdown(results))
    return 0
