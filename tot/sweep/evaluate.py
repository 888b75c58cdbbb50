"""One candidate, evaluated where it runs (a Dask worker or this process).

parse_spec -> Problem.from_spec -> solve -> certificate, from the resolved spec dict alone
(plain data, what is shipped to a worker). Nothing raises out of :func:`evaluate`: every
candidate gives one row, with status

- ``optimal``: solved; ``certified`` says whether the certificate holds;
- ``invalid``: the spec does not validate or the model cannot be built (SpecError);
- ``infeasible``: no admissible tensions somewhere on the path (the message names s);
- ``failed``: the solver or the model failed otherwise (TotError or an unexpected exception).

Row columns (besides the parameters, which the caller adds): ``key``, ``status``, ``message``
(one line), ``duration`` [s], ``peak_saturation`` (max over the samples of S = ||D (t - t_d)||_inf,
eq. 3, a fraction), ``min_gamma`` [N] (smallest saturation margin gamma of Corollary 1 over the
samples, against the unshrunk bounds), ``total_yield`` [N] (sum of the tendons' upper bounds),
``max_violation`` [N] (certificate), ``certified``, ``build_time_s``, ``solve_time_s``.
"""
from __future__ import annotations

import math
import time

import numpy as np

STATUSES = ("optimal", "infeasible", "failed", "invalid")
COLUMNS = ("key", "status", "message", "duration", "peak_saturation", "min_gamma", "total_yield",
           "max_violation", "certified", "build_time_s", "solve_time_s")
TIMING = ("build_time_s", "solve_time_s")  # measurements: they differ between runs of one sweep
MESSAGE_CHARS = 300


def one_line(text: str) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= MESSAGE_CHARS else line[: MESSAGE_CHARS - 3] + "..."


def _row(key: str, status: str, message: str = "", **values) -> dict:
    row = {c: math.nan for c in COLUMNS}
    row.update(key=key, status=status, message=one_line(message), certified=False)
    row.update(values)
    return row


def evaluate(key: str, spec: dict, solver: str, grid: int) -> dict:
    """Validate, build, solve and certify one candidate; always return one row (see module doc)."""
    from ..errors import InfeasibleError, SpecError, TotError
    from ..problem import Problem
    from ..result import Status
    from ..solvers.base import get_solver
    from ..spec import parse_spec

    t0 = time.perf_counter()
    try:
        problem = Problem.from_spec(parse_spec(spec, "candidate"))
        problem.require_path()
        total_yield = float(np.sum(problem.model.t_max)) if problem.has_tendons else math.nan
    except SpecError as err:
        return _row(key, "invalid", str(err), build_time_s=time.perf_counter() - t0)
    except InfeasibleError as err:
        return _row(key, "infeasible", str(err), build_time_s=time.perf_counter() - t0)
    except TotError as err:
        return _row(key, "invalid", str(err), build_time_s=time.perf_counter() - t0)
    except Exception as err:  # noqa: BLE001 - a sweep records every failure, never drops one
        return _row(key, "failed", f"{type(err).__name__}: {err}", build_time_s=time.perf_counter() - t0)
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        res = get_solver(solver).solve(problem, grid=grid)
    except Exception as err:  # noqa: BLE001 - solve() should not raise; record it if it does
        return _row(key, "failed", f"{type(err).__name__}: {err}", total_yield=total_yield,
                    build_time_s=build, solve_time_s=time.perf_counter() - t1)
    solve = time.perf_counter() - t1
    common = dict(total_yield=total_yield, build_time_s=build, solve_time_s=solve)
    if res.status != Status.OPTIMAL:
        msg = res.message + (f" (at s = {res.fail_s:.6g})" if res.fail_s is not None and "s =" not in res.message else "")
        return _row(key, res.status.value, msg, **common)
    peak, gam = math.nan, math.nan
    if problem.has_tendons and res.tensions.size:
        peak = float(np.max(res.saturation))
        gam = float(np.min(problem.box.gamma(res.tensions)))  # against t_min, f_y: unshrunk
    return _row(key, "optimal", res.message, duration=float(res.duration), peak_saturation=peak,
                min_gamma=float(gam), max_violation=float(res.certificate.max_violation),
                certified=bool(res.certificate.ok), **common)
