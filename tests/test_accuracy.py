"""Issue 13: the integrator's exact optimum against references built without tot's solvers
(tests/references.py: closed form and quadrature), its trajectory's own time, grid
independence; the grid solvers' certified error, its estimate and the duration gap."""
from __future__ import annotations

import numpy as np
import pytest

from references import CASES, closed_form
from tot.commands.solve import add_duration_gaps
from tot.solvers.base import get_solver
from tot.solvers.integrator import IntegratorSolver

ONE_DOF = ("pulley_free", "pulley_ls", "anchors_free", "anchors_ls")


@pytest.fixture(scope="module")
def refs():
    return {name: CASES[name].duration for name in ONE_DOF}


def test_references_agree_with_the_closed_form(refs):
    for name in ("pulley_free", "pulley_ls"):
        assert abs(refs[name] / closed_form(name) - 1) < 1e-13
    assert abs(refs["anchors_free"] - 0.4490098) < 1e-7  # the quadrature value


@pytest.mark.parametrize("name", ONE_DOF)
def test_integrator_exact_on_quadrature_cases(refs, name):
    """The returned trajectory is the exact profile (Hermite segments with the exact one-sided
    accelerations): certified, it ends at the reported duration (1e-12), and that duration is
    the continuous optimum to 1e-9."""
    p = CASES[name].problem()
    res = IntegratorSolver().solve(p, grid=50)
    assert res.ok, res.message
    assert abs(res.time[-1] - res.duration) <= 1e-12 * res.duration
    assert abs(res.duration / refs[name] - 1) < 1e-9, res.duration / refs[name] - 1
    assert abs(res.extra["duration_optimum"] / refs[name] - 1) < 1e-9
    traj = res.trajectory()
    assert abs(traj.duration - res.duration) <= 1e-12 * res.duration
    [sp] = res.switch_points
    assert abs(sp.s - CASES[name].switch) < 1e-9


def test_integrator_independent_of_grid(refs):
    p = CASES["anchors_free"].problem()
    a = IntegratorSolver().solve(p, grid=200)
    b = IntegratorSolver().solve(p, grid=2000)
    assert a.ok and b.ok
    assert abs(a.duration / b.duration - 1) < 1e-10
    assert abs(IntegratorSolver().profile(p, 37).extra["duration_optimum"] / b.duration - 1) < 1e-10


def test_integrator_grid_output_is_its_own_time(refs):
    """output="grid": the largest certified constant-a profile on the grid under the exact one;
    its duration is the end time of the returned trajectory, never below the optimum."""
    p = CASES["anchors_free"].problem()
    res = IntegratorSolver().solve(p, grid=200, output="grid")
    assert res.ok, res.message
    assert not np.any(res.sddot_end != res.sddot)
    assert abs(res.time[-1] - res.duration) <= 1e-12 * res.duration
    assert res.duration >= refs["anchors_free"] * (1 - 1e-12)


@pytest.mark.parametrize("name", ("anchors_free", "anchors_ls"))
def test_reachability_certified_above_optimum_with_error_estimate(refs, name):
    p = CASES[name].problem()
    res = get_solver("reachability").solve(p, grid=1000)
    assert res.ok, res.message
    err = res.duration - refs[name]
    assert err >= -1e-9 * refs[name]  # never below the continuous optimum
    est = res.extra["duration_error_estimate"]
    assert 0.8 * err <= est <= 1.2 * err, (err, est)
    assert abs(res.extra["duration_extrapolated"] / refs[name] - 1) < 1e-4


@pytest.mark.xfail(strict=True, reason="issue 13 target not met: the constant-a three-point scheme "
                   "is first order (about 0.72/N on this case, 7.2e-4 at N = 1000)")
def test_reachability_within_2e5_at_1000(refs):
    p = CASES["anchors_free"].problem()
    res = get_solver("reachability").solve(p, grid=1000)
    assert res.duration / refs["anchors_free"] - 1 < 2e-5


def test_duration_gap_against_the_integrator(refs):
    p = CASES["pulley_free"].problem()
    results = [IntegratorSolver().solve(p, grid=100), get_solver("reachability").solve(p, grid=100)]
    add_duration_gaps(results)
    gap = results[1].extra["duration_gap"]
    assert abs(gap - (results[1].duration / refs["pulley_free"] - 1)) < 1e-9
    assert "duration_gap" in results[1].summary() and "duration_error_estimate" in results[1].summary()
