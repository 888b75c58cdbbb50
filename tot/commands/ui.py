"""Terminal output shared by the subcommands (rich is imported on first use, not at start-up).

- ``console()``: the requested output (tables) on stdout; empty with ``-q``. When stdout carries
  data (``--json -``), call ``configure(data_on_stdout=True)`` and the console moves to stderr.
- ``say(msg)``: a line of normal output on the same stream as ``console()``.
- ``note(msg)``: progress and remarks on stderr; hidden with ``-q``.
- ``warn(msg)``: solver messages and warnings on stderr (shown even with ``-q``).
- ``status(text)``: (plain text) a rich spinner on stderr for anything that may take over a second (only
  on a terminal, never with ``-q``); with ``-v`` the elapsed time is printed afterwards.
- ``numba_notice()``: one note when one of tot's numba kernels is compiled (a cache miss).
"""
from __future__ import annotations

import contextlib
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

    # emoji=False: tot prints names and paths, never emoji codes (":x:" stays ":x:"; rich's table
    # of 4000 codes is not loaded)
    c = Console(stderr=stderr, quiet=bool(_state["quiet"]) and quiet_ok, highlight=False, emoji=False)
    if not c.is_terminal:
        c = Console(stderr=stderr, quiet=bool(_state["quiet"]) and quiet_ok, width=150, highlight=False,
                    emoji=False)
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


NUMBA_NOTE = "compiling tot's numba kernels (first run after install; 10-30 s, cached afterwards)"


def numba_notice() -> None:
    """Say so (once) when one of tot's numba kernels is really being compiled: numba's
    "numba:compile" event, which fires on a cache miss only (a kernel loaded from the on-disk
    cache says nothing). Imports numba (the solve that follows needs it anyway)."""
    if _state.get("numba_listening"):
        return
    _state["numba_listening"] = True
    from numba.core import event

    class _Note(event.Listener):
        def on_start(self, ev):
            disp = (ev.data or {}).get("dispatcher")
            mod = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
            if not _state.get("numba_said") and mod.startswith("tot."):
                _state["numba_said"] = True  # once per process
                note(NUMBA_NOTE)

        def on_end(self, ev):
            pass

    event.register("numba:compile", _Note())
