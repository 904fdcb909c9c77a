"""The ``hinfgen`` command: thin wiring of the stages, one module per sub-command."""
from __future__ import annotations

import argparse
import sys

from . import __version__
from .commands import COMMANDS
from .errors import HinfgenError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hinfgen", description=__doc__)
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
