"""Validation once: the rules for what a caller passes to a solve, shared by ``Solver.solve``
(the entry point every path reaches: tot.solve, the commands, a sweep's workers) and by the
commands that check their arguments before any model is built.

Light on purpose (tot.errors only): the commands call it before importing numpy or CasADi.
"""
from __future__ import annotations

import numbers

from .errors import SpecError

MAX_GRID = 200_000  # segments: more is a mistyped argument, not a finer solution (memory ~ N)
NO_RATE = "no rate bound: give --tension-rate R or limits.tension_rate / limits.tau_rate in the spec"


def check_grid(grid, flag: str = "grid") -> int:
    """The number of segments N of the s grid: an integer, 2 <= N <= MAX_GRID (SpecError, a
    ValueError, naming ``flag`` otherwise)."""
    if isinstance(grid, bool) or not isinstance(grid, numbers.Integral) or not 2 <= grid <= MAX_GRID:
        raise SpecError(f"{flag}: need an integer number of segments from 2 to {MAX_GRID}, got {grid!r}")
    return int(grid)


_NOT_OPTIONS = {"self", "problem", "grid"}


def solver_options(solver) -> list[str]:
    """The keyword options a Solver instance accepts beyond ``grid`` (its ``profile`` signature)."""
    import inspect

    params = inspect.signature(type(solver).profile).parameters.values()
    return [p.name for p in params if p.name not in _NOT_OPTIONS
            and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def check_options(solver, options: dict) -> None:
    """TypeError naming the valid options if ``options`` has a key the Solver ``solver`` ignores
    (a programming error, not a spec error)."""
    if not options:  # nothing to check (inspect.signature costs milliseconds per solve)
        return
    valid = solver_options(solver)
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise TypeError(f"{solver.name}: unknown option{'s' if len(unknown) > 1 else ''} "
                        f"{', '.join(map(repr, unknown))}; valid options: {', '.join(valid) or '(none)'}")


def check_knots(knots, flag: str = "--knots") -> int | None:
    """Smoothing's resolution: None (the method's default) or an integer >= 4."""
    if knots is None:
        return None
    if isinstance(knots, bool) or not isinstance(knots, numbers.Integral) or knots < 4:
        raise SpecError(f"{flag}: need at least 4, got {knots!r}")
    return int(knots)


def check_solve(solver, problem, grid, options: dict) -> int:
    """What ``Solver.solve`` checks before any work: a Problem, a valid grid (returned as int),
    options the solver knows."""
    from .problem import Problem

    if not isinstance(problem, Problem):
        raise TypeError(f"problem: need a tot.Problem (tot.Problem.from_file(path)), got {type(problem).__name__}")
    grid = check_grid(grid)
    check_options(solver, options)
    return grid


def check_rate_bound(rate, tension_rate, tau_rate) -> None:
    """Smoothing needs a rate bound: ``rate`` (--tension-rate) or the spec's limits."""
    if rate is None and tension_rate is None and tau_rate is None:
        raise SpecError(NO_RATE)
