"""Smooth minimum-time trajectories with bounded tendon-force rates (paper Sec. 8, eq. 9).

The bang-bang answer of ``tot solve`` makes the tensions jump at every switch point. Bounding
the tension rates |tdot_j| <= R_j (and optionally |taudot_i| <= tau_rate_i) gives a smooth
minimum-time trajectory, with tensions continuous and continuously differentiable in time.

    rates.py     eq. 9: tdot = theta(s) sdddot + lambda(s, sdot, sddot),
                 taudot = nu(s) sdddot + upsilon(s, sdot, sddot), by CasADi AD through the
                 allocation (least squares: G_pinv and P t_d; free: tensions G_pinv tau + P z(s)
                 with z(s) a smooth decision function)
    spline.py    after Constantinescu & Croft 2000 (the paper splines sdot(s); tot splines
                 b = sdot^2, linear in the tensions: docs/smoothing.md), b = w(s) beta(sigma(s))
                 with an end weight that handles sdot ~ t^2 at rest ends (see its docstring), IPOPT
    profile.py   the spline's curve b = w(s) beta(sigma(s)): end weight, knots, basis, evaluation
    timegrid.py  the cross-check: direct transcription in time with free final time
                 (states s, sdot, sddot; control sdddot, first-order hold), IPOPT
    motion.py    the result's own representation in time (Result.extra["motion"]): what
                 trajectory() and the exports evaluate
    common.py    bounds, end conditions, the rows of every registered limit
                 (tot.constraints.limits.LIMITS), certificate (rates on a 10x resampling), Result

Boundary conditions: by default the tensions start and end at the static allocation of q(0)
and q(1) (continuous with the robot held still before and after), which forces sddot = 0 at
rest ends; ``free_ends=True`` lets the optimizer choose the end tensions (and sddot there), as
the bang-bang answer does.

Entry point: :func:`smooth`.
"""
from __future__ import annotations

import time as _time

from ..errors import InfeasibleError
from ..problem import Problem
from ..result import Result, Status
import numpy as np

from .common import make_setup, rate_scale

METHODS = ("spline", "time")

__all__ = ["smooth", "rate_scale", "METHODS"]


def smooth(problem: Problem, rate=None, knots: int | None = None, method: str = "spline",
           free_ends: bool = False, reference: Result | None = None, warm_start: Result | None = None) -> Result:
    """Smooth minimum-time trajectory along the problem's path.

    rate: tension-rate bound R [N/s], one number or one per tendon (default: the spec's
    ``limits.tension_rate``); knots: K spline knots (method "spline") or time intervals
    (method "time"); reference: a bang-bang Result to warm start from and compare with
    (default: the reachability solver's on 1000 segments); warm_start: optionally a smooth
    Result of the same problem to start from instead (a sweep passes the solution for the
    previous, smaller bound: it is feasible for a larger one, so the durations fall monotonically).

    Returns a Result with solver "smooth-spline" or "smooth-time" (status optimal / infeasible /
    failed, never raises for an infeasible problem; bad arguments raise SpecError), samples on a
    dense s grid and extra keys max_rate, max_violation, bang_bang_duration, knots, method.
    """
    from ..spec import SpecError

    if method not in METHODS:
        raise SpecError(f"method: {method!r} is not one of {METHODS}")
    solver = f"smooth-{method}"
    t0 = _time.perf_counter()
    try:
        setup = make_setup(problem, rate, free_ends)
    except InfeasibleError as err:
        return Result(solver, problem.allocation, int(knots or 0), Status.INFEASIBLE, message=str(err),
                      fail_s=err.s, solve_time_s=_time.perf_counter() - t0)
    if reference is None:
        from ..solvers.base import get_solver

        reference = get_solver("reachability").solve(problem, grid=1000)
    if method == "spline":
        from .spline import solve_spline

        res = solve_spline(setup, knots, reference, warm=warm_start)
    else:
        from .timegrid import solve_time

        res = solve_time(setup, knots, reference, warm=warm_start)
    res.extra.setdefault("method", method)
    res.extra.setdefault("bang_bang_duration", float(reference.duration) if reference.status == Status.OPTIMAL
                         else float("nan"))
    res.extra.setdefault("knots", int(knots or res.grid))
    R0 = rate_scale(setup, res.extra["bang_bang_duration"])
    res.extra["rate_scale"] = R0  # R_0 (see rate_scale); rate_over_scale = min_j R_j / R_0
    res.extra["rate_over_scale"] = float(np.min(setup.rate) / R0) if setup.rate is not None and np.isfinite(R0) \
        else float("nan")
    return res
