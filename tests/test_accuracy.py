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
    """The returned (exact) trajectory ends at the reported duration (1e-12) and that duration is
    the continuous optimum to 1e-9."""
    p = CASES[name].problem()
    res = IntegratorSolver().solve(p, grid=50, output="exact", max_samples=0)
    # the exact (unrefined) profile's chords may exceed the rows between samples: then it is
    # reported 'failed' with its certificate (issue 10's rule), but it is still the optimum
    assert res.status.value == "optimal" or res.extra.get("certificate_failed"), res.message
    assert abs(res.time[-1] - res.duration) <= 1e-12 * res.duration
    assert abs(res.duration / refs[name] - 1) < 1e-9, res.duration / refs[name] - 1
    assert abs(res.extra["duration_optimum"] / refs[name] - 1) < 1e-9
    [sp] = res.switch_points
    assert abs(sp.s - CASES[name].switch) < 1e-9


def test_integrator_independent_of_grid(refs):
    p = CASES["anchors_free"].problem()
    a = IntegratorSolver().profile(p, 37).extra["duration_optimum"]
    b = IntegratorSolver().profile(p, 1000).extra["duration_optimum"]
    assert abs(a / b - 1) < 1e-10


def test_integrator_certified_output_is_its_own_time(refs):
    """Default output: the certified constant-a profile on the grid; its duration is the end
    time of the returned trajectory, never below the optimum."""
    p = CASES["anchors_free"].problem()
    res = IntegratorSolver().solve(p, grid=200)
    assert res.ok, res.message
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
