"""``hinfgen bench``: time the generated controller for one robot (and Pinocchio, when installed)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import cast

from ..bench import benchmark
from ..bench import cortexm as cortexm_bench
from ..bench.report import markdown
from ..codegen.spec import Precision
from ..targets.cortexm import CORES, check_precision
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
  hinfgen bench rm10 --target cortex-m4f --precision float
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="benchmark the generated controller against Pinocchio",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common.add_robot_argument(parser)
    parser.add_argument(
        "--with-sympy", action="store_true", help="also time the SymPy derivation (slow: about 30 s for 6 joints)"
    )
    parser.add_argument("--out", default=None, metavar="DIR", help="also write results.md and results.json into DIR")
    parser.add_argument(
        "--target",
        choices=["host", *CORES],
        default="host",
        help="cortex-m7 or cortex-m4f: instructions per step under QEMU, a cycle estimate, the "
        "stack bound and the sizes on that core, instead of the host timing",
    )
    parser.add_argument(
        "--precision",
        choices=["double", "float"],
        default=None,
        help="with --target: the controller's precision (default double on the M7, float on the M4F)",
    )
    benchmark.add_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    common.robot_from_args(args)  # validate and show the robot file's warnings once, up front
    if args.target != "host":
        # a --precision choice, or the core's first precision: double or float either way
        precision = cast(Precision, args.precision or CORES[args.target].precisions[0])
        check_precision(args.target, precision)
        result = cortexm_bench.measure(args.robot, args.target, precision, base=args.base, tip=args.tip)
        if args.json:
            sys.stdout.write(json.dumps(result[1].to_dict(), indent=2, sort_keys=True) + "\n")
        else:
            sys.stdout.write("\n".join(cortexm_bench.rows([result])) + "\n")
        return 0
    config = benchmark.config_from_args(
        args,
        robots=(args.robot,),
        out=args.out,
        sympy=args.with_sympy,
        reduction=args.reduction,
        base=args.base,
        tip=args.tip,
    )
    results = benchmark.run(config)
    if args.json:
        sys.stdout.write(json.dumps(results, indent=2, sort_keys=True) + "\n")
    else:
        sys.stdout.write(markdown(results))
    return 0
