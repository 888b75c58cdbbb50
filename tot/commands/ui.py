"""Terminal output shared by the subcommands (rich is imported on first use, not at start-up).

- ``console()``: the requested output (tables) on stdout; empty with ``-q``. When stdout carries
  data (``--json -``), call ``configure(data_on_stdout=True)`` and the console moves to stderr.
- ``say(msg)``: a line of normal output on the same stream as ``console()``.
- ``note(msg)``: progress and remarks on stderr; hidden with ``-q``.
- ``warn(msg)``: solver messages and warnings on stderr (shown even with ``-q``).
- ``status(text)``: (plain text) a rich spinner on stderr for anything that may take over a second (only
  on a terminal, never with ``-q``); with ``-v`` the elapsed time is printed afterwards.
- ``numba_notice()``: one note when one of tot's numba kernels is compiled (a cache miss).
- ``Col`` / ``fit_table(title, cols, rows)``: a table that fits the console's width (the
  terminal's, or COLUMNS; 80 when piped): headers stack their unit under the name, then the
  least important columns are dropped (and named in a note) until it fits; cells are never cut.
"""
from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass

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
    # width: COLUMNS when set (rich reads it), else the terminal's; 80 when not a terminal (rich
    # would take the width of a terminal on stdin: `tot solve | cat` prints for a file, not a screen)
    c = Console(stderr=stderr, quiet=bool(_state["quiet"]) and quiet_ok, highlight=False, emoji=False)
    if not c.is_terminal and not os.environ.get("COLUMNS", "").strip().isdigit():
        c = Console(stderr=stderr, quiet=bool(_state["quiet"]) and quiet_ok, width=80, highlight=False,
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
    console().print(msg, markup=False, highlight=False, soft_wrap=True)


def note(msg: str) -> None:
    err_console().print(msg, markup=False, soft_wrap=True)  # one message, one line (the terminal wraps)


def warn(msg: str, markup: bool = False) -> None:
    err_console(quiet_ok=False).print(msg, markup=markup, soft_wrap=True)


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


@dataclass(frozen=True)
class Col:
    """A table column: ``name`` and ``unit`` (the header reads "name [unit]"; "" for none, e.g. a
    solver's name), ``right`` justified, ``drop`` the order in which it goes when the table is too
    wide (0: never; the highest goes first)."""

    name: str
    unit: str = ""
    right: bool = True
    drop: int = 0

    def header(self, stacked: bool) -> str:
        if not self.unit:
            return self.name
        return f"{self.name}\n[{self.unit}]" if stacked else f"{self.name} [{self.unit}]"


def _width(text: str) -> int:
    return max((len(line) for line in text.splitlines()), default=0)


def fit_table(title: str, cols: list[Col], rows: list[list[str]], width: int | None = None):
    """A rich Table of ``rows`` (cells: plain strings, lines stacked with newlines) no wider than
    ``width`` (default: the output console's). Returns (table, names of the dropped columns)."""
    from rich.table import Table
    from rich.text import Text

    width = console().width if width is None else width

    def need(keep, stacked):  # rich's heavy-head box: "| a | b |" = sum(w) + 3 n + 1
        return sum(max(_width(cols[i].header(stacked)), *(_width(r[i]) for r in rows), 1) for i in keep) \
            + 3 * len(keep) + 1

    keep = list(range(len(cols)))
    stacked = need(keep, False) > width
    for level in sorted({c.drop for c in cols if c.drop}, reverse=True):
        if need(keep, stacked) <= width:
            break
        keep = [i for i in keep if cols[i].drop != level]
    # Text, not markup: rich would take "[s]" for a style tag; fold, never "…", if still too narrow
    t = Table(title=Text(title))
    for i in keep:
        t.add_column(Text(cols[i].header(stacked)), justify="right" if cols[i].right else "left",
                     overflow="fold")
    for r in rows:
        t.add_row(*(Text(r[i]) for i in keep))
    return t, [cols[i].header(False) for i in range(len(cols)) if i not in keep]


def print_table(title: str, cols: list[Col], rows: list[list[str]]) -> None:
    """fit_table on the output console, with a line naming the columns left out."""
    t, dropped = fit_table(title, cols, rows)
    console().print(t)
    if dropped:
        console().print(f"(left out at {console().width} columns: {', '.join(dropped)}; in the JSON "
                        "output, or with a wider terminal / COLUMNS)", markup=False, highlight=False)
