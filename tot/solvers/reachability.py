"""Reachability solver: the collocation discretization solved in O(N) (TOPP-RA style) by the
reachable-set sweeps of tot.solvers.stages (the scheme "linear" by default, "constant" as
toppra's), certified with the back-off of tot.solvers.base."""
from __future__ import annotations

from ..problem import Problem
from .base import Profile, Solver, register
from .stages import estimate, first_infeasible, sweep_profile  # noqa: F401 (first_infeasible: re-exported)


@register
class ReachabilitySolver(Solver):
    name = "reachability"
    backoff = True  # enforces its rows at three points per segment: tot.solvers.base back-off
    deferred_estimate = True  # the N/2 estimate once, on the problem of the certified solve

    predictive = True  # solve() moves the rows in where the certificate's excess is predicted

    def profile(self, problem: Problem, grid: int, error_estimate: bool = True, scheme: str = "linear",
                predict: bool = False, **_):
        """The discrete optimum on N = grid segments by ``scheme`` ("linear": a linear on each
        segment, second order, the default; "constant": constant a, first order, the scheme of
        toppra and of earlier versions); with ``error_estimate`` also on N/2, for
        duration_error_estimate (Richardson with the scheme's order: T(N) - T* ~ c / N^order);
        ``predict`` (solve()'s default; scheme "linear"): with the rows moved in where the
        certificate's excess between the nodes is predicted (tot.solvers.predict)."""
        return sweep_profile(problem, grid, error_estimate, scheme, predict=predict)

    def estimate(self, problem: Problem, grid: int, prof: Profile, scheme: str = "linear", **_) -> dict:
        """The error-estimate keys of ``prof`` (:func:`tot.solvers.stages.estimate`)."""
        return estimate(problem, int(grid), prof, scheme)
