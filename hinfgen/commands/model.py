"""``hinfgen model``: derive a robot's dynamics and print a summary, or ``--check`` a robot file."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .. import api
from ..util import outdir
from .common import add_robot_argument, robot_from_args

#: The symbolic back ends (``dynamics.symbolic.BACKENDS``, not imported here: it loads CasADi).
BACKENDS = ("casadi", "sympy")


def register(subparsers) -> None:
    parser = subparsers.add_parser("model", help="derive M, G, Mdot, N, C and print a summary", description=__doc__)
    add_robot_argument(parser)
    parser.add_argument(
        "--check", action="store_true", help="only validate the robot file and print every problem found"
    )
    parser.add_argument("--backend", choices=BACKENDS, default="casadi", help="symbolic back end")
    parser.add_argument("--latex", metavar="FILE", help="write M, G and C as LaTeX (sympy back end)")
    parser.add_argument("--json", action="store_true", help="machine-readable summary")
    parser.set_defaults(func=run)


def run(args) -> int:
    robot = robot_from_args(args)
    if args.check:
        print(f"{args.robot}: valid ({robot.ndof} joints, {len(robot.warnings)} warnings)")
        return 0
    backend = "sympy" if args.latex else args.backend
    model = api.model(robot, backend=backend)
    dyn, ops = model.dynamics, model.op_counts
    if args.json:
        print(json.dumps(model.to_dict(), indent=2, sort_keys=True))
    else:
        print(f"robot {robot.name}: {robot.ndof} DOF ({', '.join(model.joints)}), model {robot.model_reduction}")
        if robot.description:
            print(f"  {robot.description}")
        if str(args.robot).lower().endswith(".urdf"):
            from ..robot.urdf import describe_chain

            print(describe_chain(args.robot, args.base, args.tip))
        print("  masses (kg): " + ", ".join(f"{m:g}" for m in robot.masses))
        print(f"  derived M, G, Mdot (eq. 9), N (eq. 10), C = Mdot/2 + N with {backend} in {dyn.seconds:.3f} s")
        print("  operations after CSE: " + ", ".join(f"{k} {v}" for k, v in ops.items()))
        for line in _drive_lines(robot):
            print(line)
    if args.latex:
        tex = dyn.latex()
        latex = Path(args.latex)
        text = "".join(f"% {k}\n\\[ {k} = {v} \\]\n" for k, v in tex.items())
        outdir.write_files(latex.parent, {latex.name: text})
        print(f"  LaTeX written to {args.latex}", file=sys.stderr)
    return 0


def _drive_lines(robot) -> list[str]:
    """Per joint: the drive (gear, rotor inertia, the armature on M's diagonal) and the plant's friction."""
    if not any(j.armature or not j.friction.is_zero or j.drive.rotor_inertia for j in robot.joints):
        return ["  drives: no armature, no friction in the robot file"]

    def g(v):
        return "-" if v is None else f"{v:.4g}"

    lines = [
        "  drives and friction (link side; the armature is on the diagonal of M, friction is the plant's):",
        "    joint    gear   rotor kg m^2  armature  viscous  coulomb +/-       static  stribeck  dead zone",
    ]
    for i, j in enumerate(robot.joints):
        f = j.friction
        lines.append(
            f"    {i + 1:5d} {j.drive.gear_ratio:7.4g} {g(j.drive.rotor_inertia):>13s} {j.armature:9.4g} "
            f"{f.viscous:8.4g}  {f.coulomb[0]:7.4g} / {f.coulomb[1]:<7.4g} {g(f.static):>7s} "
            f"{g(f.stribeck_velocity):>9s} {f.dead_zone:10.4g}"
        )
    return lines
