"""Terminal output shared by the subcommands (rich is imported on first use, not at start-up).

- ``console()``: the requested output (tables) on stdout; empty with ``-q``. When stdout carries
  data (``--json -``), call ``configure(data_on_stdout=True)`` and the console moves to stderr.
- ``say(msg)``: a line of normal output on the same stream as ``console()``.
- ``note(msg)``: progress and remarks on stderr; hidden with ``-q``.
- ``warn(msg)``: solver messages and warnings on stderr (shown even with ``-q``).
- ``status(text)``: (plain text) a rich spinner on stderr for anything that may take over a second (only
  on a terminal, never with ``-q``); with ``-v`` the elapsed time is printed afterwards.
- ``numba_notice()``: one note when tot's numba kernels are not compiled yet (first run).
"""
from __future__ import annotations

import contextlib
import sys
import time

_state = {"quiet": False, "verbose": 0, "data_on_stdout": False}
_consoles: dict = {}


def configure(quiet: bool | None = None, verbose: int | None = None, data_on_stdout: bool | None = None) -> None:
    for k, v in (("quiet", quiet), ("verbose", verbose), ("data_on_stdout", data_on_stdout)):
        if v is not None:
            _state[k] = v
    _consoles.clear()


def quiet() -> bool:
    return bool(_state["quiet"])


def verbose() -> int:
    return int(_state["verbose"])


def _make(stderr: bool, quiet_ok: bool):
    from rich.console import Console

    c = Console(stderr=stderr, quiet=bool(_state["quiet"]) and quiet_ok, highlight=False)
    if not c.is_terminal:
        c = Console(stderr=stderr, quiet=bool(_state["quiet"]) and quiet_ok, width=150, highlight=False)
    return c


def console():
    """Console for the command's main human-readable output (stdout, or stderr when stdout is data)."""
    key = "out"
    if key not in _consoles:
        _consoles[key] = _make(stderr=bool(_state["data_on_stdout"]), quiet_ok=True)
    return _consoles[key]


def err_console(quiet_ok: bool = True):
    key = f"err{quiet_ok}"
    if key not in _consoles:
        _consoles[key] = _make(stderr=True, quiet_ok=quiet_ok)
    return _consoles[key]


def say(msg: str) -> None:
    """A line of the command's normal output (stdout; stderr when stdout carries data; none with -q)."""
    console().print(msg, markup=False, highlight=False)


def note(msg: str) -> None:
    err_console().print(msg, markup=False)


def warn(msg: str, markup: bool = False) -> None:
    err_console(quiet_ok=False).print(msg, markup=markup)


@contextlib.contextmanager
def status(text: str):
    t0 = time.perf_counter()
    c = err_console()
    if c.is_terminal and not _state["quiet"]:
        from rich.markup import escape

        with c.status(escape(text)):  # plain text: a spec name like "[/x]" is not markup
            yield
    else:
        yield
    if _state["verbose"]:
        note(f"{text}: {time.perf_counter() - t0:.2f} s")


def numba_notice() -> None:
    """Say so when tot's numba kernels have no on-disk cache yet (the first run compiles them)."""
    if not _uncached_kernels():
        return
    note("compiling tot's numba kernels (first run after install; 10-30 s, cached afterwards)")


def _uncached_kernels() -> list[str]:
    import os

    if "numba" not in sys.modules:
        return []
    out = []
    for name, mod in list(sys.modules.items()):
        if not name.startswith("tot.") or mod is None:
            continue
        for attr, obj in list(vars(mod).items()):
            cache = getattr(obj, "_cache", None)
            index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
            if index is not None and not getattr(obj, "signatures", ()) and not os.path.exists(index):
                out.append(f"{name}.{attr}")
    return out
