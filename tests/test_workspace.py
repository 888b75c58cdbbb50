"""Issue 23's reusable workspace (tot.solvers.stages.workspace): a repeated solve of the same
problem on the same grid keeps its path coefficients, rows, stage-row arrays and MVC, so the
solver part of the second solve allocates (almost) nothing beyond its outputs (the profile's
arrays, N + 1 values each). Measured with tracemalloc (allocations, not timing); numba's arrays
are traced too (its allocator reports to tracemalloc)."""
from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from tot.problem import Problem
from tot.solvers.base import get_solver

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
N = 1000


def _peak(fn) -> int:
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        out = fn()
        return tracemalloc.get_traced_memory()[1], out
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("name", ["plant1", "robot6_vel_acc", "two_link_pulley"])
def test_second_profile_allocates_almost_nothing(name):
    """profile() (the discrete optimum and its N/2 error estimate): measured 2.8-3.7 MB the
    first time, 106 kB the second (of which the outputs: ~10 arrays of N + 1 floats = 80 kB);
    bound 200 kB (margin 1.9x) and 1/10 of the first (measured 1/27 .. 1/35)."""
    solver = get_solver("reachability")
    warm = Problem.from_file(PROBLEMS / f"{name}.yaml")
    solver.profile(warm, N)  # the kernels compiled / loaded: not what is measured
    p = Problem.from_file(PROBLEMS / f"{name}.yaml")
    first, a = _peak(lambda: solver.profile(p, N))
    second, b = _peak(lambda: solver.profile(p, N))
    assert np.array_equal(a.b, b.b) and a.extra == b.extra  # the same numbers from the workspace
    assert second <= 200_000 and second <= first / 10, (first, second)


@pytest.mark.parametrize("name, bound", [("plant1", 400_000), ("robot6_vel_acc", 2_000_000)])
def test_second_predicted_profile_allocates_little(name, bound):
    """With solve()'s prediction (tot.solvers.predict): plant1 moves nothing (measured 210 kB the
    second time: the predicted bounds, N x rows), robot6 re-solves 3 times with its rows moved
    in (measured 989 kB of 3.6 MB: the moved rows of each round); bounds 1.9x and 2x that."""
    solver = get_solver("reachability")
    p = Problem.from_file(PROBLEMS / f"{name}.yaml")
    solver.profile(p, N, predict=True)
    first, a = _peak(lambda: solver.profile(Problem.from_file(PROBLEMS / f"{name}.yaml"), N, predict=True))
    second, b = _peak(lambda: solver.profile(p, N, predict=True))
    assert np.array_equal(a.b, b.b)
    assert second <= bound and second <= 0.5 * first, (first, second)


def test_workspace_follows_the_problem_not_its_copies():
    """A changed problem (replace) gets its own workspace; the back-off's copies share the path
    coefficients only (the rows of a backed-off problem are never kept)."""
    from tot.solvers.stages import workspace

    p = Problem.from_file(PROBLEMS / "robot6_vel_acc.yaml")
    get_solver("reachability").profile(p, 100)
    q = p.replace(qddot_max=0.5 * p.qddot_max)
    assert workspace(q) is not workspace(p) and not workspace(q)
    slow = get_solver("reachability").profile(q, 100)
    fast = get_solver("reachability").profile(p, 100)
    assert slow.duration > fast.duration  # q's own rows, not p's kept ones


@pytest.mark.parametrize("name", ["robot6_vel_acc", "two_link_pulley"])
def test_windowed_resolve_is_the_full_solve(name):
    """A re-solve with rows moved on a window of stages (tot.solvers.stages._Passes: the passes
    rerun only where they change) gives the numbers of a full solve on a fresh problem, bit for
    bit: rows moved in on two windows, then moved back (the problem's own rows), then the
    start moved (every stage)."""
    from tot.constraints import Canonical
    from tot.constraints.discretization import grid_nodes
    from tot.solvers.stages import linear_canonical, solve_linear

    def moved(can, lo, hi, by):
        C = can.C.copy()
        C[lo:hi] += by * np.maximum(np.abs(can.C[lo:hi]), 1e-3)
        return Canonical(can.s, can.A, can.B, C, can.b_max, can.labels)

    p = Problem.from_file(PROBLEMS / f"{name}.yaml")
    s = grid_nodes(p, 400)
    can = linear_canonical(p, s)
    seq = [can, moved(can, 301, 420, 1e-3), moved(can, 100, 140, 2e-3), can]
    warm = [solve_linear(p, s, c) for c in seq]
    for c, w in zip(seq, warm):
        fresh = Problem.from_file(PROBLEMS / f"{name}.yaml")  # its own workspace: full passes
        f = solve_linear(fresh, s, Canonical(c.s, c.A.copy(), c.B.copy(), c.C.copy(), c.b_max.copy(), c.labels))
        for x, y in ((w.b, f.b), (w.a, f.a), (w.a_end, f.a_end)):
            assert np.array_equal(x, y)
    assert not np.array_equal(warm[1].b, warm[0].b)  # the moved rows moved the profile
