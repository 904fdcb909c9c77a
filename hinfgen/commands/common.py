"""Arguments shared by several sub-commands."""

from __future__ import annotations

import argparse
import sys

from ..design.compensation import DEFAULT_VELOCITY
from ..robot.model import Robot
from ..robot.robotfile import builtin_names, load_robot


def add_robot_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", help=f"robot file (.yaml or .urdf) or built-in model: {', '.join(builtin_names())}")
    parser.add_argument(
        "--reduction",
        choices=["full", "diagonal"],
        default=None,
        help="model reduction: 'diagonal' keeps only the diagonals of M and C (paper, section 5)",
    )
    parser.add_argument(
        "--base",
        metavar="LINK",
        default=None,
        help="URDF only: the link the chain starts from (default: the root link)",
    )
    parser.add_argument(
        "--tip",
        metavar="LINK",
        default=None,
        help="URDF only: the link the chain ends at (default: the single leaf; needed when the tree branches)",
    )


def robot_from_args(args: argparse.Namespace, *, show_warnings: bool = True) -> Robot:
    robot = load_robot(args.robot, base=getattr(args, "base", None), tip=getattr(args, "tip", None))
    if getattr(args, "reduction", None):
        robot = robot.with_reduction(args.reduction)
    if show_warnings:
        for warning in robot.warnings:
            print(f"warning: {warning}", file=sys.stderr)
    return robot


def design_options(args: argparse.Namespace) -> dict:
    """The keyword arguments of ``hinfgen.api.gains`` from the options of ``gains.add_design_arguments``."""
    search = "min-gamma" if args.min_gamma else "min-gamma-rho" if args.min_gamma_rho else None
    return {
        "weights": args.weights,
        "w1": args.w1,
        "w2": args.w2,
        "w3": args.w3,
        "wu": args.wu,
        "gamma": args.gamma,
        "law": args.law,
        "inflate": args.inflate,
        "search": search,
        "tol": args.tol,
        "gamma_hi": args.gamma_hi,
    }


def add_compensation_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--friction-compensation",
        type=float,
        default=0.0,
        metavar="F",
        help="add F (0 <= F <= 1) times the robot file's viscous and Coulomb friction at the "
        "reference velocity to tau, a feed-forward (default 0: none)",
    )
    parser.add_argument(
        "--friction-velocity",
        type=float,
        default=None,
        metavar="VS",
        help="v_s of the smooth Coulomb saturation for joints without stribeck_velocity "
        f"(default {DEFAULT_VELOCITY:g} rad/s or m/s)",
    )
