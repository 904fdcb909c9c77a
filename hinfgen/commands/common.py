"""Arguments shared by several sub-commands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..design.compensation import DEFAULT_VELOCITY, FrictionCompensation
from ..ident.excitation import read_excitation
from ..robot.model import Robot
from ..robot.motion import check_motion, default_motion, is_motion_file, read_motion, sampled_problems
from ..robot.robotfile import builtin_names, load_robot
from ..util.errors import HinfgenError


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


def compensation_from_args(args: argparse.Namespace, robot: Robot) -> FrictionCompensation | None:
    compensation = FrictionCompensation.from_robot(robot, args.friction_compensation, args.friction_velocity)
    if compensation is None and args.friction_compensation > 0:
        print(
            f"warning: {robot.name} has no viscous or Coulomb friction in its robot file: "
            "--friction-compensation adds nothing",
            file=sys.stderr,
        )
    return compensation


def read_motion_file(path, robot: Robot):
    """``--motion FILE``: ``(Motion, None)`` for a motion file (``waypoints``), ``(None, Fourier)`` for an
    excitation file (``omega_f``, what ``--reference`` takes); either checked against the robot's limits."""
    path = Path(path)
    if not path.is_file():
        raise HinfgenError(f"{path}: no such motion file (waypoints, or an excitation file of hinfgen excite)")
    if is_motion_file(path):
        motion = read_motion(path, robot.ndof)
        check_motion(robot, motion, f"{path}")
        return motion, None
    fourier = read_excitation(path, robot.ndof, robot.name)
    times = np.linspace(0.0, fourier.period, 2001)
    q, qd, _ = fourier.evaluate(times)
    problems = sampled_problems(robot, times, q, qd)
    if problems:
        raise HinfgenError(f"the excitation of {path} leaves {robot.name}'s limits:\n  " + "\n  ".join(problems))
    return None, fourier


def motion_for(robot: Robot, motion):
    """The motion to run: ``motion`` if given, else ``motion.default_motion`` (its description says which)."""
    return default_motion(robot) if motion is None else motion
