"""Solver interface and registry (cvxpy / qpsolvers style: each back-end declares what it supports).

A back-end implements ``profile(problem, grid, **options) -> Profile``: the optimal phase-plane
profile b(s) = sdot^2, raising InfeasibleError / TotError (with the s where it happens) on
failure. ``solve`` wraps it: profile, then tot.certify.finish (time samples, tensions,
certificate) into the one Result type; it never raises for an infeasible or failed problem.

Back-off (``backoff = True``: the grid solvers, which enforce their rows only at the start,
midpoint and end of every segment): where the certificate's bound over a segment exceeds a
tendon's box or a limit's cap, the problem is re-solved with that tendon's bound moved in by
BACKOFF_GAIN x the excess measured there plus its tolerance (the gain doubled in every further
round: a velocity cap moves the excess by ~0.7 of the tightening), and that cap scaled down
likewise, on that segment and BACKOFF_SPREAD neighbours each side only (a piecewise-constant
tot.problem.Backoff over s that the rows apply at their points; cumulative, at most
BACKOFF_ROUNDS re-solves; if they do not certify, one more re-solve with every bound's and
cap's largest amount applied along the whole path: extra["backoff_uniform"]); the returned
trajectory is that of the last solve, certified against the ORIGINAL problem. A grid too coarse for that (the back-off would
take more than BACKOFF_MAX of a box width or cap, or empty a box) fails with its certificate
and the advice to refine the grid. result.extra reports the rounds and the back-off used.

Back-ends are found in one place, :func:`solver_names`: the built-in modules in ``BUILTIN``
(tot.solvers.names, in display order) and any installed package that declares an entry point in the group
``tot.solvers`` (``name = "pkg.module:SolverClass"``). A class decorated with :func:`register`
is available at once (e.g. from a test or a notebook).
"""
from __future__ import annotations

import dataclasses
import time
from abc import ABC, abstractmethod
from importlib.util import find_spec

import numpy as np

from ..certify import finish
from ..constraints import FacetLimitError
from ..constraints.limits import LIMITS
from ..errors import InfeasibleError, TotError
from ..feasibility import precheck
from ..problem import Backoff, Problem
from ..result import Profile, Result, Status
from ..spec import ALLOCATIONS
from .names import BUILTIN, BUILTIN_NAMES

__all__ = ["Solver", "Profile", "register", "get_solver", "solver_names", "BUILTIN", "ALLOCATIONS"]

ENTRY_POINT_GROUP = "tot.solvers"
BACKOFF_ROUNDS = 3  # re-solves at most
BACKOFF_GAIN = 1.25  # a bound moves in by this x the measured excess (+ its tolerance), x 2 per round
BACKOFF_MAX = 0.05  # of a tendon's box width or a limit's cap: beyond, the grid is too coarse
BACKOFF_SPREAD = 0  # segments each side of one with an excess that get its whole back-off
BACKOFF_TAPER = 5  # then segments over which its back-off falls linearly to 0 (no step in the bound)


def _spread(x: np.ndarray) -> np.ndarray:
    """x (N, r) >= 0 per segment: the max over the segments nearby of x_k w(|j - k|), w = 1 up to
    BACKOFF_SPREAD segments away, falling linearly to 0 over the next BACKOFF_TAPER (a step in
    a bound makes the profile rejoin it at the step, where it exceeds it between grid points)."""
    out = x.copy()
    for k in range(1, BACKOFF_SPREAD + BACKOFF_TAPER + 1):
        w = min(1.0, 1.0 - (k - BACKOFF_SPREAD) / (BACKOFF_TAPER + 1))
        out[k:] = np.maximum(out[k:], w * x[:-k])
        out[:-k] = np.maximum(out[:-k], w * x[k:])
    return out


class Solver(ABC):
    name: str = ""
    allocations: tuple[str, ...] = ALLOCATIONS
    requires: tuple[str, ...] = ()  # importable modules this back-end needs (optional extras)
    external: bool = False  # an outside reference: its certificate is reported, not enforced
    backoff: bool = False  # re-solve with tightened bounds until the trajectory is certified
    deferred_estimate: bool = False  # profile(error_estimate=False), then estimate() once, on the last solve
    predictive: bool = False  # solve() passes predict=True (the back-end's own back-off before the certificate)

    @classmethod
    def available(cls) -> bool:
        return all(find_spec(m) is not None for m in cls.requires)

    def solve(self, problem: Problem, grid: int = 1000, **options) -> Result:
        """Profile, certify, and never raise for an infeasible or failed problem (an unknown
        option is a programming error: TypeError naming the valid ones)."""
        from ..validate import check_solve

        grid = check_solve(self, problem, grid, options)  # validation once (tot.validate)
        if problem.allocation not in self.allocations:
            return Result(self.name, problem.allocation, grid, Status.FAILED, extra={"unsupported": True},
                          message=f"{self.name} does not support allocation {problem.allocation!r}")
        t0 = time.perf_counter()
        diag = None
        try:
            diag = precheck(problem)  # necessary conditions, the same verdict for every solver
            prof = self.profile(problem, grid, **self._round_options(options))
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
        last = (problem, prof)  # the problem (backed off or not) and profile of the returned result
        if self.backoff and not res.certificate.ok and np.isfinite(res.duration):
            res, last = self._back_off(problem, grid, options, res, t0, last)
        if self.deferred_estimate and options.get("error_estimate", True):
            res.extra.update(self.estimate(last[0], grid, last[1], **options))
            res.solve_time_s = time.perf_counter() - t0
        res.extra["external"] = self.external
        res.problem = problem  # for result.trajectory()
        return res

    def _round_options(self, options: dict) -> dict:
        """The options of every solve of solve() and its back-off rounds: the error estimate
        deferred to :meth:`estimate` (once, on the last solve) where the back-end allows it,
        ``predict`` on by default where the back-end predicts its excess (``predictive``)."""
        out = {**options, "error_estimate": False} if self.deferred_estimate else dict(options)
        if self.predictive:
            out.setdefault("predict", True)
        return out

    def estimate(self, problem: Problem, grid: int, prof: Profile, **options) -> dict:
        """With ``deferred_estimate``: the error-estimate keys of the profile ``prof`` of
        ``problem`` (duration_error_estimate, duration_extrapolated), {} if there is none."""
        return {}

    def _back_off(self, problem: Problem, grid: int, options: dict, res: Result, t0: float,
                  last: tuple) -> tuple[Result, tuple]:
        """Re-solve with the tendon bounds and limit caps moved in, on the segments (and
        BACKOFF_SPREAD neighbours each side) where the certificate measured an excess, by what
        it measured there (module docstring); the final result is certified against
        ``problem``. Stops at the first certified result, after BACKOFF_ROUNDS, or when the
        back-off would exceed BACKOFF_MAX (the grid is too coarse: the last result, failed,
        says so)."""
        box = problem.box
        m = problem.model.m
        d = getattr(res.certificate, "excess_detail", None)
        edges = None if d is None else np.asarray(d.get("s"))
        N = 0 if edges is None else len(edges) - 1
        lo_by, hi_by = np.zeros((N, m)), np.zeros((N, m))
        caps = {lim.name: np.zeros((N, lim.components(problem))) for lim in LIMITS if lim.components(problem)}
        first = res.duration
        discrete = res.extra.get("duration_before_prediction")  # the first solve's, before its rows moved
        rounds, why = 0, ""
        while not res.certificate.ok and rounds <= BACKOFF_ROUNDS:
            # the rounds back off locally; if they do not certify, one last round takes every
            # bound's and cap's largest amount along the whole path (the uniform back-off)
            uniform = rounds == BACKOFF_ROUNDS
            c = res.certificate
            d = getattr(c, "excess_detail", None)
            if d is None or not d["rest_ok"] or not np.isfinite(c.violation_ratio):
                why = "the certificate fails on more than the bounds"
                break
            if len(d["s"]) != N + 1 or not np.array_equal(d["s"], edges):
                why = "the grid changed between back-off rounds"
                break
            tol = d["tolerance"]
            gain = BACKOFF_GAIN * 2.0 ** rounds  # doubled each round: a bound that moves the excess less than 1:1
            lo_new, hi_new = lo_by.copy(), hi_by.copy()
            caps_new = {k: v.copy() for k, v in caps.items()}
            moved = False
            if m:
                for by, e in ((hi_new, d["tension_hi_seg"]), (lo_new, d["tension_lo_seg"])):
                    over = e > 0.5 * tol
                    by += _spread(np.where(over, gain * e + tol, 0.0))
                    moved |= bool(np.any(over))
            for name, e in d["limits_seg"].items():
                if name in caps_new:
                    over = e > 0.5 * c.tolerance
                    caps_new[name] += _spread(np.where(over, gain * e + c.tolerance, 0.0))
                    moved |= bool(np.any(over))
            if uniform:
                lo_new[:], hi_new[:] = lo_new.max(axis=0, initial=0.0), hi_new.max(axis=0, initial=0.0)
                for v in caps_new.values():
                    v[:] = v.max(axis=0, initial=0.0)
            width = box.hi - box.lo
            worst = max([0.0] + ([float(np.max((lo_new + hi_new) / width, initial=0.0))] if m else [])
                        + [float(np.max(v)) for v in caps_new.values() if v.size])
            if not moved:
                why = "nothing to back off"
                break
            if worst > BACKOFF_MAX:
                why = (f"certifying it would take a back-off of {worst:.3g} of a box width or cap (more "
                       f"than {BACKOFF_MAX:g}): the grid is too coarse, or the box too narrow, for this "
                       f"solver; refine the grid")
                break
            lo_by, hi_by, caps = lo_new, hi_new, caps_new
            tight = self._tightened(problem, edges, lo_by, hi_by, caps)
            rounds += 1
            try:
                prof = self.profile(tight, grid, **self._round_options(options))
            except TotError as err:
                why = f"the backed-off problem (round {rounds}) failed: {err}"
                rounds -= 1
                break
            res = finish(problem, self.name, grid, prof, time.perf_counter() - t0)
            last = (tight, prof)
            res.extra["backoff_uniform"] = uniform
        res.solve_time_s = time.perf_counter() - t0
        touched = np.zeros(N, dtype=bool)
        for v in [lo_by, hi_by] + list(caps.values()):
            if v.size:
                touched |= np.any(v > 0, axis=1)
        res.extra["backoff_rounds"] = rounds
        res.extra["backoff_tension_N"] = float(np.max(np.maximum(lo_by, hi_by), initial=0.0))
        res.extra["backoff_tension_rel"] = (float(np.max((lo_by + hi_by) / (box.hi - box.lo), initial=0.0))
                                            if m else 0.0)
        res.extra["backoff_limit_rel"] = max([0.0] + [float(np.max(v)) for v in caps.values() if v.size])
        res.extra["backoff_segments"] = int(np.sum(touched))  # segments with any back-off, of N
        res.extra["backoff_segments_rel"] = float(np.mean(touched)) if N else 0.0
        if m:
            res.extra["backoff_segments_tension"] = int(np.sum(np.any((lo_by > 0) | (hi_by > 0), axis=1)))
        for name, v in caps.items():
            res.extra[f"backoff_segments_{name}"] = int(np.sum(np.any(v > 0, axis=1)))
        res.extra["duration_before_backoff"] = float(first)
        if discrete is not None:
            res.extra["duration_before_prediction"] = discrete
        if not res.certificate.ok:
            res.message += f" (after {rounds} back-off round{'s' if rounds != 1 else ''}"
            res.message += f": {why})" if why else ")"
        return res, last

    @staticmethod
    def _tightened(problem: Problem, edges, lo_by, hi_by, caps: dict) -> Problem:
        """``problem`` with the local back-off (tot.problem.Backoff): per segment of ``edges``
        the box [lo + lo_by, hi - hi_by] and the caps scaled by (1 - by); the box and caps
        themselves unchanged (every consumer applies it at its points)."""
        tight = dataclasses.replace(problem, backoff=Backoff(np.asarray(edges, dtype=float), lo_by, hi_by, dict(caps)))
        if "_workspace" in problem.__dict__:  # what does not depend on the back-off (tot.solvers.stages)
            object.__setattr__(tight, "_workspace", problem.__dict__["_workspace"])
        return tight

    @abstractmethod
    def profile(self, problem: Problem, grid: int, **options) -> Profile:
        """Return the optimal profile or raise InfeasibleError / TotError."""


REGISTRY: dict[str, type[Solver]] = {}


def end_sets(problem: Problem) -> tuple[tuple[float, float], tuple[float, float]]:
    """[lo, hi] of b = sdot^2 at s = 0 and at s = 1: sdot_start^2 (sdot_end^2), or [0, inf] at
    an end where q' = 0 (tot.path.paths.rest_ends: qdot = 0 for any sdot, the MVC bounds it)."""
    from ..path.paths import rest_ends

    rest = rest_ends(problem.require_path())
    b0, b1 = problem.sdot_start ** 2, problem.sdot_end ** 2
    return (0.0, np.inf) if rest[0] else (b0, b0), (0.0, np.inf) if rest[1] else (b1, b1)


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
        sub = mod.split(".")[2] if mod.startswith("tot.solvers.") else ""  # (a package: tot.solvers.integrator)
        return (0, BUILTIN.index(sub), name) if sub in BUILTIN else (1, 0, name)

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
