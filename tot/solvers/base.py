"""Solver interface and registry (cvxpy-style: each back-end declares what it supports).

Every back-end turns a Problem into a phase-plane profile b(s) = sdot^2 on a grid; the shared
``finish`` turns that into the one Result type: time samples, tensions, certificate.
"""
from __future__ import annotations

import time
from abc import ABC, abstractmethod
from importlib.util import find_spec

import numpy as np

from ..constraints import FacetLimitError
from ..errors import InfeasibleError, TotError
from ..problem import Problem
from ..result import Result, Status, SwitchPoint


class Solver(ABC):
    name: str = ""
    allocations: tuple[str, ...] = ("free", "minmax", "least_squares")
    requires: tuple[str, ...] = ()  # importable modules this back-end needs
    external: bool = False  # an outside reference: its certificate is reported, not enforced

    @classmethod
    def available(cls) -> bool:
        return all(find_spec(m) is not None for m in cls.requires)

    def solve(self, problem: Problem, grid: int = 1000, **options) -> Result:
        """Solve, certify, and never raise for an infeasible or failed problem."""
        from ..certify import finish

        if problem.allocation not in self.allocations:
            return Result(self.name, problem.allocation, grid, Status.FAILED, extra={"unsupported": True},
                          message=f"{self.name} does not support allocation {problem.allocation!r}")
        t0 = time.perf_counter()
        try:
            prof = self._solve(problem, grid, **options)
        except InfeasibleError as err:
            return Result(self.name, problem.allocation, grid, Status.INFEASIBLE, message=str(err),
                          fail_s=err.s, solve_time_s=time.perf_counter() - t0)
        except FacetLimitError as err:  # this back-end cannot pose the problem; others can
            return Result(self.name, problem.allocation, grid, Status.FAILED, message=str(err),
                          solve_time_s=time.perf_counter() - t0, extra={"unsupported": True})
        except TotError as err:
            return Result(self.name, problem.allocation, grid, Status.FAILED, message=str(err),
                          fail_s=getattr(err, "s", None), solve_time_s=time.perf_counter() - t0)
        elapsed = time.perf_counter() - t0
        res = finish(problem, self.name, grid, prof, elapsed)
        res.extra["external"] = self.external
        return res

    @abstractmethod
    def _solve(self, problem: Problem, grid: int, **options) -> "Profile":
        """Return the optimal profile or raise InfeasibleError / TotError."""


class Profile:
    """What a back-end returns: grid s (K,), b = sdot^2 (K,), optional a per segment (K-1,),
    MVC b values on s, switch points, extra diagnostics."""

    def __init__(self, s, b, a=None, mvc_b=None, switch_points=(), **extra):
        self.s = np.asarray(s, dtype=float)
        self.b = np.maximum(np.asarray(b, dtype=float), 0.0)
        ds = np.diff(self.s)
        self.a = np.diff(self.b) / (2 * ds) if a is None else np.asarray(a, dtype=float)
        self.mvc_b = None if mvc_b is None else np.asarray(mvc_b, dtype=float)
        self.switch_points: list[SwitchPoint] = list(switch_points)
        self.extra = extra

    @property
    def duration(self) -> float:
        """sum 2 ds / (sqrt b_k + sqrt b_k+1): exact for constant a on each segment."""
        v = np.sqrt(self.b)
        return float(np.sum(2 * np.diff(self.s) / (v[:-1] + v[1:])))


REGISTRY: dict[str, type[Solver]] = {}


def register(cls: type[Solver]) -> type[Solver]:
    REGISTRY[cls.name] = cls
    return cls


def get_solver(name: str) -> Solver:
    _load_all()
    if name not in REGISTRY:
        raise TotError(f"unknown solver {name!r}; available: {', '.join(sorted(REGISTRY))}")
    cls = REGISTRY[name]
    if not cls.available():
        raise TotError(f"solver {name!r} needs {', '.join(cls.requires)}, which is not installed")
    return cls()


def solver_names() -> list[str]:
    _load_all()
    order = ["integrator", "reachability", "collocation", "toppra"]
    names = [n for n in order if n in REGISTRY] + sorted(set(REGISTRY) - set(order))
    return [n for n in names if REGISTRY[n].available()]


def _load_all() -> None:
    import importlib

    for mod in ("collocation", "integrator", "reachability", "toppra_adapter"):
        try:
            importlib.import_module(f"tot.solvers.{mod}")
        except ModuleNotFoundError as err:
            if err.name != f"tot.solvers.{mod}":
                raise
