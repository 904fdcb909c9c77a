"""The ``hinfgen`` command: thin wiring of the stages, one module per sub-command."""

from __future__ import annotations

import argparse
import importlib
import re
import sys

from .. import __version__
from ..util.errors import HinfgenError

#: Every sub-command: name -> (its module in ``hinfgen.commands``, the one-line help of ``--help``).
#: ``main`` imports only the module of the command given, so ``hinfgen --help`` and ``--version``
#: load no numerical library (``tests/commands/test_cli.py`` checks this table against the modules).
COMMANDS: dict[str, tuple[str, str]] = {
    "model": ("model", "derive M, G, Mdot, N, C and print a summary"),
    "gains": ("gains", "synthesise the certified nonlinear H-infinity PID gains"),
    "generate": ("generate", "write the C controller into generated/<robot>/"),
    "verify": ("verify", "compare the generated C with the NumPy reference"),
    "bench": ("bench", "benchmark the generated controller against Pinocchio"),
    "simulate": ("simulate", "closed-loop simulation of the generated C controller (figures 2-4 of the paper)"),
    "export": ("export", "write the robot model as MJCF or URDF"),
    "excite": ("excite", "optimised excitation trajectory for identification"),
    "identify": ("identify", "identify the dynamic parameters from measured motion"),
    "campaign": ("campaign", "robustness campaign: the controller against perturbed robots (Dask)"),
    "falsify": (
        "falsify",
        "search d_tau(t) for the largest ||z||/||d_tau|| against the bound gamma*rho (CMA-ES, Dask)",
    ),
}


class Parser(argparse.ArgumentParser):
    """argparse, with every negative number a value rather than an option: ``--dt -1e-3`` as well
    as ``--dt -0.001`` (argparse's own pattern misses the exponent). Sub-command parsers are made
    of the same class."""

    NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = self.NEGATIVE_NUMBER


def command_module(name: str):
    """The module of sub-command ``name`` (imported now)."""
    return importlib.import_module(f"{__package__}.{COMMANDS[name][0]}")


def _command_in(argv: list[str]) -> str | None:
    """The sub-command ``argv`` names: the first word that is not an option (the top level has no
    option that takes a value)."""
    return next((word for word in argv if not word.startswith("-")), None)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser, with the full arguments of ``command`` only (every other sub-command is listed
    with its help but not imported)."""
    parser = Parser(prog="hinfgen", description=__doc__)
    parser.add_argument("--version", action="version", version=f"hinfgen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (_, helptext) in COMMANDS.items():
        if name == command:
            command_module(name).register(sub)
        else:
            sub.add_parser(name, help=helptext, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(_command_in(argv)).parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except HinfgenError as err:
        print(f"hinfgen {args.command}: error: {err}", file=sys.stderr)
        return err.exit_code
    except OSError as err:  # e.g. an unusable HINFGEN_CACHE; output directories say more (outdir.py)
        where = f"{err.filename}: " if err.filename else ""
        print(f"hinfgen {args.command}: error: {where}{err.strerror or err}", file=sys.stderr)
        return HinfgenError.exit_code


if __name__ == "__main__":
    sys.exit(main())
