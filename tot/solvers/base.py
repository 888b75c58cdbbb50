"""Solver interface and registry (cvxpy / qpsolvers style: each back-end declares what it supports).

A back-end implements ``profile(problem, grid, **options) -> Profile``: the optimal phase-plane
profile b(s) = sdot^2, raising InfeasibleError / TotError (with the s where it happens) on
failure. ``solve`` wraps it: profile, then tot.certify.finish (time samples, tensions,
certificate) into the one Result type; it never raises for an infeasible or failed problem.

Back-ends are found in one place, :func:`solver_names`: the built-in modules in ``BUILTIN``
(in display order) and any installed package that declares an entry point in the group
``tot.solvers`` (``name = "pkg.module:SolverClass"``). A class decorated with :func:`register`
is available at once (e.g. from a test or a notebook).
"""
from __future__ import annotations

import time
from abc import ABC, abstractmethod
from importlib.util import find_spec

from ..certify import finish
from ..constraints import FacetLimitError
from ..errors import InfeasibleError, TotError
from ..feasibility import precheck
from ..problem import Problem
from ..result import Profile, Result, Status
from ..spec import ALLOCATIONS
from .names import BUILTIN_NAMES, is_solver_name  # noqa: F401 (is_solver_name: re-exported)

__all__ = ["Solver", "Profile", "register", "get_solver", "solver_names", "BUILTIN", "ALLOCATIONS"]

BUILTIN = ("integrator", "reachability", "collocation", "toppra_adapter")  # modules, display order
ENTRY_POINT_GROUP = "tot.solvers"


class Solver(ABC):
    name: str = ""
    allocations: tuple[str, ...] = ALLOCATIONS
    requires: tuple[str, ...] = ()  # importable modules this back-end needs (optional extras)
    external: bool = False  # an outside reference: its certificate is reported, not enforced

    @classmethod
    def available(cls) -> bool:
        return all(find_spec(m) is not None for m in cls.requires)

    def solve(self, problem: Problem, grid: int = 1000, **options) -> Result:
        """Profile, certify, and never raise for an infeasible or failed problem (an unknown
        option is a programming error: TypeError naming the valid ones)."""
        from ..api import check_options

        check_options(self, options)
        if problem.allocation not in self.allocations:
            return Result(self.name, problem.allocation, grid, Status.FAILED, extra={"unsupported": True},
                          message=f"{self.name} does not support allocation {problem.allocation!r}")
        t0 = time.perf_counter()
        diag = None
        try:
            diag = precheck(problem)  # necessary conditions, the same verdict for every solver
            prof = self.profile(problem, grid, **options)
        except InfeasibleError as err:
            msg = str(err)
            if diag is not None and diag.static:
                msg += f"; {diag.static}"
            return Result(self.name, problem.allocation, grid, Status.INFEASIBLE, message=msg,
                          fail_s=err.s, solve_time_s=time.perf_counter() - t0)
        except FacetLimitError as err:  # this back-end cannot pose the problem; others can
            return Result(self.name, problem.allocation, grid, Status.FAILED, message=str(err),
                          solve_time_s=time.perf_counter() - t0, extra={"unsupported": True})
        except TotError as err:
            return Result(self.name, problem.allocation, grid, Status.FAILED, message=str(err),
                          fail_s=err.s, solve_time_s=time.perf_counter() - t0)
        elapsed = time.perf_counter() - t0
        res = finish(problem, self.name, grid, prof, elapsed)
        res.extra["external"] = self.external
        res.problem = problem  # for result.trajectory()
        return res

    @abstractmethod
    def profile(self, problem: Problem, grid: int, **options) -> Profile:
        """Return the optimal profile or raise InfeasibleError / TotError."""


REGISTRY: dict[str, type[Solver]] = {}


def register(cls: type[Solver]) -> type[Solver]:
    """Class decorator: make a back-end available under ``cls.name``."""
    REGISTRY[cls.name] = cls
    return cls


def get_solver(name: str) -> Solver:
    if name not in REGISTRY:
        _load_builtin(name)  # only the module that defines it (start-up: tot solve --solver X)
    if name not in REGISTRY:
        _load_all()
    if name not in REGISTRY:
        raise TotError(f"unknown solver {name!r}; available: {', '.join(solver_names())}")
    cls = REGISTRY[name]
    if not cls.available():
        raise TotError(f"solver {name!r} needs {', '.join(cls.requires)}, which is not installed")
    return cls()


def solver_names() -> list[str]:
    """Available back-ends: built-ins in display order, then the others by name."""
    _load_all()
    def rank(name: str):
        mod = REGISTRY[name].__module__
        builtin = mod.startswith("tot.solvers.") and mod.rsplit(".", 1)[-1] in BUILTIN
        return (0, BUILTIN.index(mod.rsplit(".", 1)[-1]), name) if builtin else (1, 0, name)

    names = sorted(REGISTRY, key=rank)
    return [n for n in names if REGISTRY[n].available()]


def _load_builtin(name: str) -> None:
    import importlib

    if name in BUILTIN_NAMES:
        importlib.import_module(f"tot.solvers.{BUILTIN_NAMES[name][0]}")


_LOADED = False


def _load_all() -> None:
    global _LOADED
    if _LOADED:
        return
    import importlib
    from importlib.metadata import entry_points

    for mod in BUILTIN:
        try:
            importlib.import_module(f"tot.solvers.{mod}")
        except ModuleNotFoundError as err:
            if err.name != f"tot.solvers.{mod}":
                raise
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        register(ep.load())
    _LOADED = True
