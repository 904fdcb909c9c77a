"""``hinfgen export``: the robot model as MJCF (MuJoCo) or URDF (ROS, Pinocchio, Drake, ...)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import api
from ..util.errors import HinfgenError
from . import common

EPILOG = """\
examples:
  hinfgen export rm10 --mjcf build/rm10.xml     # bodies, inertias, joints, armature, damping, frictionloss, limits
  hinfgen export rm10 --urdf build/rm10.urdf
  hinfgen export ur5.urdf --base base_link --tip tool0 --mjcf build/ur5.xml
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "export",
        help="write the robot model as MJCF or URDF",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common.add_robot_argument(parser)
    parser.add_argument("--mjcf", type=Path, metavar="FILE", help="MuJoCo model file to write")
    parser.add_argument("--urdf", type=Path, metavar="FILE", help="URDF file to write")
    parser.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    if args.mjcf is None and args.urdf is None:
        raise HinfgenError("give --mjcf FILE and/or --urdf FILE")
    for exported in api.export_robot(common.robot_from_args(args), mjcf=args.mjcf, urdf=args.urdf):
        for note in exported.notes:
            print(f"note: {note}", file=sys.stderr)
        print(f"wrote {exported.path}")
    return 0
