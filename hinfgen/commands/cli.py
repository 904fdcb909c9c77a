"""The ``hinfgen`` command: thin wiring of the stages, one module per sub-command."""
from __future__ import annotations

import argparse
import re
import sys

from .. import __version__
from . import COMMANDS
from ..util.errors import HinfgenError


class Parser(argparse.ArgumentParser):
    """argparse, with every negative number a value rather than an option: ``--dt -1e-3`` as well
    as ``--dt -0.001`` (argparse's own pattern misses the exponent). Sub-command parsers are made
    of the same class."""

    NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = self.NEGATIVE_NUMBER


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hinfgen", description=__doc__)
    parser.add_argument("--version", action="version", version=f"hinfgen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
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
