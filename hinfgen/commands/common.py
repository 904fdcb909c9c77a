"""Arguments shared by several sub-commands."""
from __future__ import annotations

import argparse
import sys

from ..model import Robot
from ..robotfile import builtin_names, load_robot


def add_robot_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("robot", help=f"robot file (.yaml or .urdf) or built-in model: {', '.join(builtin_names())}")
    parser.add_argument("--reduction", choices=["full", "diagonal"], default=None,
                        help="model reduction: 'diagonal' keeps only the diagonals of M and C (paper, section 5)")
    parser.add_argument("--base", metavar="LINK", default=None,
                        help="URDF only: the link the chain starts from (default: the root link)")
    parser.add_argument("--tip", metavar="LINK", default=None,
                        help="URDF only: the link the chain ends at "
                             "(default: the single leaf; needed when the tree branches)")


def robot_from_args(args: argparse.Namespace, *, show_warnings: bool = True) -> Robot:
    robot = load_robot(args.robot, base=getattr(args, "base", None), tip=getattr(args, "tip", None))
    if getattr(args, "reduction", None):
        robot = robot.with_reduction(args.reduction)
    if show_warnings:
        for warning in robot.warnings:
            print(f"warning: {warning}", file=sys.stderr)
    return robot
