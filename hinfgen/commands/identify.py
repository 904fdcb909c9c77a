"""``hinfgen identify``: a robot's dynamic parameters from measured motion, as a new robot file."""

from __future__ import annotations

import argparse
import importlib.resources
import sys
import tempfile
from pathlib import Path

from ..ident.identfile import identified_yaml
from ..ident.identify import identify
from ..ident.identreport import figure, figure_path, table
from ..ident.identurdf import identified_urdf
from ..ident.measurements import read_measurement
from ..robot.robotfile import BUILTIN_ALIASES, parse_robot
from ..robot.urdf import load_urdf
from ..util.errors import HinfgenError
from ..util.outdir import check_writable, write_files
from . import common

DESCRIPTION = """\
Identify the link masses, centres of mass and inertias and the joints' armature and friction
(viscous, asymmetric Coulomb) from measurement CSV files (columns time, q1..qn, tau1..taun,
optional qd1..qdn, qdd1..qddn): zero-phase filtering and differentiation with parallel filtering
of the torques, OLS and WLS of the base parameters with relative standard deviations, then the
physically consistent robot (an SDP). Writes the identified robot file (YAML in, YAML out; URDF in,
URDF out: <inertial>, <dynamics> and hinfgen's extension elements replaced, docs/urdf.md) and,
beside it, <out>_report.png (e.g. rm10_identified_report.png).
"""

EPILOG = """\
examples:
  hinfgen identify rm10 build/excite.csv --out rm10_identified.yaml --validate other.csv
  hinfgen identify my_robot.yaml run1.csv run2.csv --out my_robot_identified.yaml --cutoff 5
  hinfgen identify ur5.urdf --base base_link --tip tool0 run1.csv --out ur5_identified.urdf
"""
METHOD = (
    "zero-phase Butterworth (order 4) at {cutoff:g} Hz, 4th-order central differences, parallel "
    "filtering of tau and the Coulomb columns; base parameters by Gautier's QR; WLS; physically "
    "consistent standard parameters by SDP (pseudo-inertia >= 0, armature and friction >= 0, Clarabel)"
)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "identify",
        help="identify the dynamic parameters from measured motion",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common.add_robot_argument(parser)
    parser.add_argument("data", nargs="+", metavar="CSV", help="measurement file(s), one per experiment")
    parser.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="the identified robot file (.yaml for a YAML or built-in robot, .urdf for a URDF)",
    )
    parser.add_argument(
        "--validate",
        nargs="+",
        default=[],
        metavar="CSV",
        help="other measurement file(s) whose torques the identified robot predicts",
    )
    parser.add_argument(
        "--cutoff",
        type=float,
        default=10.0,
        metavar="HZ",
        help="cut-off of the zero-phase low-pass filter (default 10 Hz; 5-10 x the excitation's highest frequency)",
    )
    parser.add_argument(
        "--torque-offset",
        action="store_true",
        help="the torques carry a constant offset per joint (motor currents times gains): identify "
        "it (reported, not written into the robot; the Coulomb pair's asymmetry is then not "
        "separable from it)",
    )
    parser.add_argument(
        "--keep-prior",
        action="store_true",
        help="leave armature and friction that no data can separate from the link inertias at the "
        "input file's values (default: regroup them into the link parameters, value 0)",
    )
    parser.set_defaults(func=run)


def _source_text(spec: str) -> tuple[str, str]:
    path = Path(spec)
    if path.is_file():
        return path.read_text(), spec
    name = BUILTIN_ALIASES.get(spec, (spec,))[0]
    return (importlib.resources.files("hinfgen.robot.builtin") / f"{name}.yaml").read_text(), f"<built-in {name}>"


def _is_urdf(spec: str) -> bool:
    return Path(spec).suffix.lower() == ".urdf"


def _identified_file(args, result, method: str) -> str | bytes:
    """The identified robot file's contents, checked to load as a normal robot file before anything
    is written."""
    if _is_urdf(args.robot):
        data = identified_urdf(args.robot, args.base, args.tip, result, method)
        with tempfile.TemporaryDirectory(prefix="hinfgen-identify-") as scratch:
            check = Path(scratch) / Path(args.out).name
            check.write_bytes(data)
            load_urdf(check, args.base, args.tip)
        return data
    text, source = _source_text(args.robot)
    yaml_text = identified_yaml(text, source, result, method)
    parse_robot(yaml_text, args.out)
    return yaml_text


def run(args) -> int:
    out = Path(args.out)
    allowed = (".urdf",) if _is_urdf(args.robot) else (".yaml", ".yml")
    if out.suffix.lower() not in allowed:
        raise HinfgenError(
            f"--out {out}: the identified robot file of {args.robot} must be "
            f"{' or '.join(allowed)} (the same format as the input)"
        )
    report = figure_path(out)
    for path in (out, report):  # before the long computation
        check_writable(path)
    robot = common.robot_from_args(args)
    data = [read_measurement(f, robot.ndof) for f in args.data]
    checks = [read_measurement(f, robot.ndof) for f in args.validate]

    def progress(message):
        print(f"identify: {message}", file=sys.stderr, flush=True)

    result = identify(
        robot, data, args.cutoff, checks, progress, torque_offset=args.torque_offset, keep_prior=args.keep_prior
    )
    for note in result.notes:
        progress(note)
    robot_file = _identified_file(args, result, METHOD.format(cutoff=args.cutoff))
    shown = result.validations[0] if result.validations else None
    measured, predicted = (shown.measured, shown.predicted) if shown else (result.measured, result.predicted)
    title = f"validation on {shown.file}" if shown else "fit on the identification data (no --validate)"
    write_files(out.parent, {report.name: figure(result, measured, predicted, title), out.name: robot_file})
    print(table(result))
    unexcited = result.unexcited()
    if unexcited:
        print(
            f"NOT EXCITED by the data (left out of the fit; the consistent estimate takes them from the input "
            f"file): {'; '.join(unexcited)}"
        )
    print(
        f"{len(result.consistent.from_prior)} standard parameters are (partly) set by the input file's values, "
        "the data do not determine them: " + ", ".join(result.base.names[k] for k in result.consistent.from_prior)
    )
    for line in result.inseparable_report():
        print(f"INSEPARABLE {line}")
    if result.torque_offset is not None:
        print("torque offset per joint: " + ", ".join(f"{v:.4g}" for v in result.torque_offset))
    print(f"identified in {result.seconds:.2f} s; wrote {out} and {report}")
    return 0
