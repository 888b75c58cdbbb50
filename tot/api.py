"""The one-call Python entry point: ``tot.solve(problem, solver=..., grid=...)``."""
from __future__ import annotations

import inspect

from .problem import Problem
from .result import Result

_NOT_OPTIONS = {"self", "problem", "grid"}


def solve_options(solver) -> list[str]:
    """The keyword options a solver accepts beyond ``grid`` (from its ``profile`` signature).

    ``solver`` is a name ("integrator", ...) or a Solver instance."""
    from .solvers.base import get_solver

    if isinstance(solver, str):
        solver = get_solver(solver)
    params = inspect.signature(type(solver).profile).parameters.values()
    return [p.name for p in params if p.name not in _NOT_OPTIONS
            and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def check_options(solver, options: dict) -> None:
    """Raise TypeError naming the valid options if ``options`` has a key the solver ignores."""
    if not options:  # nothing to check (inspect.signature costs milliseconds per solve)
        return
    valid = solve_options(solver)
    unknown = sorted(set(options) - set(valid))
    if unknown:
        name = solver if isinstance(solver, str) else solver.name
        raise TypeError(f"{name}: unknown option{'s' if len(unknown) > 1 else ''} "
                        f"{', '.join(map(repr, unknown))}; valid options: {', '.join(valid) or '(none)'}")


def solve(problem: Problem | str, solver: str = "integrator", grid: int = 1000, **options) -> Result:
    """Solve ``problem`` (a Problem, or a path to a YAML spec) with one solver and return its
    certified Result (never raises for an infeasible or failed problem: see ``result.status``).

    solver: "integrator" (default; the grid-independent reference), "reachability" (fast),
    "collocation" (IPOPT) or "toppra" (external cross-check); ``tot.solver_names()`` lists them.
    grid: number of segments N of the s grid. Further keyword options are passed to the solver;
    unknown ones raise TypeError with the list of valid ones (``tot.solve_options(solver)``).
    The result keeps the problem, so ``result.trajectory()`` needs no argument.
    """
    from .solvers.base import get_solver

    if not isinstance(problem, Problem):
        problem = Problem.from_file(problem)
    if not isinstance(grid, int) or isinstance(grid, bool) or grid < 2:
        raise ValueError(f"grid: need an integer number of segments >= 2, got {grid!r}")
    s = get_solver(solver)
    check_options(s, options)
    res = s.solve(problem, grid=grid, **options)
    res.problem = problem
    return res
