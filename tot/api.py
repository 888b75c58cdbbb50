"""The one-call Python entry point: ``tot.solve(problem, solver=..., grid=...)``."""
from __future__ import annotations

from .problem import Problem
from .result import Result


def solve_options(solver) -> list[str]:
    """The keyword options a solver accepts beyond ``grid`` (from its ``profile`` signature).

    ``solver`` is a name ("integrator", ...) or a Solver instance."""
    from .solvers.base import get_solver
    from .validate import solver_options

    return solver_options(get_solver(solver) if isinstance(solver, str) else solver)


def check_options(solver, options: dict) -> None:
    """Raise TypeError naming the valid options if ``options`` has a key the solver (a name or a
    Solver instance) ignores."""
    from .solvers.base import get_solver
    from .validate import check_options as check

    if options:
        check(get_solver(solver) if isinstance(solver, str) else solver, options)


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
    res = get_solver(solver).solve(problem, grid=grid, **options)  # validated there (tot.validate)
    res.problem = problem
    return res
