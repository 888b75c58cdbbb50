"""The ``tot`` command line: one subcommand per module in tot.commands.

Exit codes: 0 success, 1 infeasible / failed solve, 2 bad input (spec or arguments).

Start-up is kept light: the parser is built from the command modules, which import nothing
heavy at module level (numpy, CasADi, scipy, numba, matplotlib, toppra, pydantic are imported
inside ``run``), so ``tot --help`` and ``tot --version`` answer at once. tests/test_cli_robust.py
checks this for every name in COMMANDS.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .errors import SpecError, TotError

COMMANDS = ("model", "solve", "saturation", "animate", "sweep", "smooth", "simulate", "export", "import", "replay")
MODULES = {"import": "import_"}  # a command whose module name differs (``import`` is a Python keyword)

DESCRIPTION = ("Minimum-time motion along a path for tendon-driven robots: solve it with several solvers, "
               "each answer certified, then smooth, simulate, sweep or animate it. Start with 'tot solve' "
               "(the built-in two-link arm) or 'tot solve my_arm.yaml'.")
MAX_MESSAGE = 2000  # characters of an error message printed (never the whole input)


def _add_verbosity(p: argparse.ArgumentParser, default) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", default=default,
                   help="print only errors and the requested output")
    g.add_argument("-v", "--verbose", action="count", default=default,
                   help="more detail (-v: timings and notes; -vv: tracebacks of internal errors)")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The full parser, or with ``only`` just that subcommand's (so ``tot model`` never imports
    another command's module)."""
    parser = argparse.ArgumentParser(prog="tot", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"tot {__version__}")
    _add_verbosity(parser, None)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS if only is None else (only,):
        try:
            mod = importlib.import_module(f"tot.commands.{MODULES.get(name, name)}")
        except ModuleNotFoundError as err:
            if err.name != f"tot.commands.{MODULES.get(name, name)}":
                raise
            continue
        mod.register(sub)
    for p in sub.choices.values():  # -q / -v after the subcommand too (tot solve -q)
        if not any(a.dest in ("quiet", "verbose") for a in p._actions):
            _add_verbosity(p, argparse.SUPPRESS)
    return parser


def _lines(err: BaseException) -> list[str]:
    text = str(err)
    if len(text) > MAX_MESSAGE:
        text = text[:MAX_MESSAGE] + " ... (message cut)"
    return [ln for ln in text.splitlines() if ln.strip()] or [type(err).__name__]


def _run(args) -> int:
    import warnings

    with warnings.catch_warnings():
        if not args.verbose:  # numeric RuntimeWarnings are noise for a CLI user; -v shows them
            warnings.simplefilter("ignore")
        return int(args.func(args) or 0)


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else list(argv)
    first = next((w for w in words if not w.startswith("-")), None)
    parser = build_parser(first if first in COMMANDS else None)
    args = parser.parse_args(words)
    args.quiet = bool(getattr(args, "quiet", None))
    args.verbose = int(getattr(args, "verbose", None) or 0)
    from .commands import ui

    ui.configure(quiet=args.quiet, verbose=args.verbose)
    try:
        return _run(args)
    except SpecError as err:
        for line in _lines(err):
            print(f"tot: error: {line}", file=sys.stderr)
        return 2
    except TotError as err:
        print(f"tot: {' '.join(_lines(err))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("tot: interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # a bug in tot: one line, the traceback only on request
        if args.verbose >= 2:
            import traceback

            traceback.print_exc()
        first = _lines(err)[0][:300]
        print(f"tot: internal error: {type(err).__name__}: {first} (tot -vv {args.command} ... shows "
              "the traceback; please report it)", file=sys.stderr)
        return 1


def process() -> None:
    """The ``tot`` process (the console script, ``python -m tot``, ``python -m tot.cli``): exits
    with main()'s code."""
    sys.exit(main())


if __name__ == "__main__":
    process()
