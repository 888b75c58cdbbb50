"""The ``tot`` command line: one subcommand per module in tot.commands.

Exit codes: 0 success, 1 infeasible / failed solve, 2 bad input (spec or arguments).
"""
from __future__ import annotations

import argparse
import importlib
import sys

from .errors import SpecError, TotError

COMMANDS = ("model", "solve", "saturation", "animate", "sweep", "smooth", "simulate")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"tot.commands.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"tot.commands.{name}":
                raise
            continue
        mod.register(sub)
    return parser




def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SpecError as err:
        print(f"tot: error: {err}", file=sys.stderr)
        return 2
    except TotError as err:
        print(f"tot: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("tot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
