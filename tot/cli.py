"""The ``tot`` command line: one subcommand per module in tot.commands.

Exit codes: 0 success, 1 infeasible / failed solve, 2 bad input (spec or arguments).

Start-up is kept light: the parser is built from the command modules, which import nothing
heavy at module level (numpy, CasADi, scipy, numba, matplotlib, toppra, pydantic are imported
inside ``run``), so ``tot --help`` and ``tot --version`` answer at once. tests/test_cli_startup.py
checks this for every name in COMMANDS.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .errors import SpecError, TotError

COMMANDS = ("model", "solve", "saturation", "animate", "sweep", "smooth", "simulate")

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
    parser = argparse.ArgumentParser(prog="tot", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"tot {__version__}")
    _add_verbosity(parser, None)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS if only is None else (only,):
        try:
            mod = importlib.import_module(f"tot.commands.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"tot.commands.{name}":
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


class _LightBlas:
    """sys.meta_path entry of a ``tot`` process: numba's start-up imports scipy.linalg.cython_blas
    (its BLAS check), which runs scipy/linalg/__init__ (a third of a second of imports tot's
    commands mostly do not need). When numba is first imported, the extension module is loaded
    from its file instead, without its package; a later ``import scipy.linalg`` runs the package
    as usual and gets the same module as its attribute. Anything unexpected: numba imports it
    the usual way."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname == "numba" and "scipy.linalg" not in sys.modules:
            _preload_cython_blas()
        elif fullname == "scipy.linalg":
            sys.meta_path.remove(self)
            mod = sys.modules.get("scipy.linalg.cython_blas")
            if mod is None:
                return None
            import importlib.util

            spec = importlib.util.find_spec(fullname)
            if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
                return spec
            run = spec.loader.exec_module

            def exec_module(module):
                module.cython_blas = mod
                run(module)

            spec.loader.exec_module = exec_module
            return spec
        return None


def _preload_cython_blas() -> None:
    name = "scipy.linalg.cython_blas"
    if name in sys.modules:
        return
    try:
        import importlib.machinery
        import importlib.util
        import os

        import scipy

        folder = os.path.join(os.path.dirname(scipy.__file__), "linalg")
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            file = os.path.join(folder, "cython_blas" + suffix)
            if os.path.exists(file):
                break
        else:
            return
        spec = importlib.util.spec_from_file_location(name, file)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del sys.modules[name]
            raise
    except Exception:  # noqa: BLE001 - numba then imports it the usual way
        pass


def main(argv: list[str] | None = None) -> int:
    if argv is None and not any(isinstance(f, _LightBlas) for f in sys.meta_path):
        sys.meta_path.insert(0, _LightBlas())  # a tot process only (not main() called by a library)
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
    """The ``tot`` process (the console script, ``python -m tot``, ``python -m tot.cli``): main(),
    then exit without Python's interpreter teardown. Finalizing the modules of a solve (numpy,
    CasADi, numba's LLVM, HiGHS, ...) costs a few tenths of a second of every ``tot`` command and
    does nothing a finished command needs: the output streams are flushed and the atexit
    handlers run (weakref finalizers, logging, multiprocessing, coverage) as at a normal exit.
    A normal exit instead when other threads still run, under a profiler or tracer
    (``python -m cProfile``), or when flushing fails (a closed pipe: Python reports it as usual).

    pydantic plugins (observability hooks found through package entry points) are off in a tot
    process unless PYDANTIC_DISABLE_PLUGINS is set: tot's spec models need none, and looking
    for them reads the metadata of every installed distribution (15 ms of each command).

    The cyclic garbage collector's young generation collects every 50 000 net allocations instead
    of 700: start-up (importing numpy, pydantic and building the spec models, numba) allocates
    millions of objects that are no garbage, and collecting after every 700 of them cost ~0.2 s
    CPU of a robot6 `tot solve` (median of 9 interleaved runs, load 2); cycles are still freed."""
    import gc
    import os

    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    gc.set_threshold(50_000, *gc.get_threshold()[1:])
    rc = main()
    _exit(rc)


def _exit(rc) -> None:
    import threading

    if sys.getprofile() is not None or sys.gettrace() is not None or threading.active_count() > 1:
        sys.exit(rc)
    try:
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
    except Exception:  # noqa: BLE001 - the interpreter's own exit reports it
        sys.exit(rc)
    import atexit
    import os

    atexit._run_exitfuncs()
    if threading.active_count() > 1:  # an atexit handler started one
        sys.exit(rc)
    try:
        for stream in (sys.stdout, sys.stderr):  # what the handlers printed
            if stream is not None:
                stream.flush()
    except Exception:  # noqa: BLE001
        sys.exit(rc)
    os._exit(rc if isinstance(rc, int) else 1)


if __name__ == "__main__":
    process()
