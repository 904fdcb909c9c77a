"""``hinfgen excite``: an optimised periodic excitation trajectory for identification."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..ident.excitation import write_excitation
from ..ident.excite import limits_of, optimise
from ..util.errors import HinfgenError
from ..util.outdir import check_writable
from . import common

DESCRIPTION = """\
Optimise a periodic Fourier excitation (Swevers' form) that minimises the condition number of the
base regressor with unit-norm columns (independent of the parameters' units; the plain one is
reported beside it) over one period, from several seeds (SLSQP), within the robot file's position,
velocity and torque limits and an acceleration limit, starting at rest, along the period and along
the ramp-in from the starting posture. Writes the excitation file (YAML: robot, period, omega_f,
harmonics, q0, a, b, condition_number, scaled_condition_number, margins).
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "excite",
        help="optimised excitation trajectory for identification",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common.add_robot_argument(parser)
    parser.add_argument("--out", required=True, metavar="FILE.yaml", help="the excitation file")
    parser.add_argument("--period", type=float, default=10.0, metavar="S", help="period (default 10 s)")
    parser.add_argument("--harmonics", type=int, default=5, metavar="L", help="harmonics (default 5)")
    parser.add_argument("--seeds", type=int, default=3, help="SLSQP starts (default 3)")
    parser.add_argument(
        "--max-velocity",
        type=float,
        default=None,
        metavar="V",
        help="velocity limit for every joint (default: the robot file's limits.velocity)",
    )
    parser.add_argument(
        "--max-acceleration",
        type=float,
        default=None,
        metavar="A",
        help="acceleration limit for every joint (default: 2/s x the velocity limit)",
    )
    parser.add_argument(
        "--start",
        type=posture,
        default=None,
        metavar="Q1,Q2,...",
        help="the posture the generated program ramps in from (rad or m; default: the "
        "excitation's own start): the ramp-in keeps the velocity and acceleration limits",
    )
    parser.set_defaults(func=run)


def posture(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated numbers, got {text!r}") from None


def run(args) -> int:
    if args.period <= 0 or args.harmonics < 2 or args.seeds < 1:
        raise HinfgenError("--period must be > 0, --harmonics >= 2 (two are needed to start at rest), --seeds >= 1")
    check_writable(args.out)  # before the optimisation
    robot = common.robot_from_args(args)
    limits = limits_of(robot, args.max_velocity, args.max_acceleration)
    if limits.torque is None:
        print("excite: warning: the robot file gives no torque limits; torques are not constrained", file=sys.stderr)

    def progress(message):
        print(f"excite: {message}", file=sys.stderr, flush=True)

    result = optimise(robot, limits, args.period, args.harmonics, args.seeds, progress=progress, start=args.start)
    write_excitation(
        Path(args.out),
        robot.name,
        result.fourier,
        result.condition_number,
        result.margins,
        result.scaled_condition_number,
    )
    print(
        f"{robot.name}: scaled cond(W_b D) = {result.scaled_condition_number:.4g} (unit-norm columns), "
        f"plain cond(W_b) = {result.condition_number:.4g} (period {args.period:g} s, "
        f"{args.harmonics} harmonics, {result.seconds:.1f} s); wrote {args.out}"
    )
    for kind, values in result.margins.items():
        print(f"  margin to the {kind} limits: " + ", ".join(f"{v:.3g}" for v in values))
    return 0
