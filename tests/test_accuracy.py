"""Issue 13: the integrator's exact optimum against references built without tot's solvers
(tests/references.py: closed form and quadrature), its trajectory's own time, grid
independence; the grid solvers' certified error (second-order scheme "linear": within 2e-5 at
N = 1000, never below the optimum, error ratio ~4 when N doubles), its estimate, the duration
gap, and reachability against collocation on the same discrete problem."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from references import CASES, closed_form
from tot.commands.solve import add_duration_gaps
from tot.problem import Problem
from tot.solvers.base import get_solver
from tot.solvers.integrator import IntegratorSolver

ONE_DOF = ("pulley_free", "pulley_ls", "anchors_free", "anchors_ls")
ROOT = Path(__file__).resolve().parent.parent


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


@pytest.mark.parametrize("name", ONE_DOF + ("fig2_system2",))
def test_reachability_within_2e5_at_1000(name):
    """The default (second-order) scheme: certified, above the quadrature optimum, within 2e-5
    (measured: 5e-8 .. 7e-8 on the position-dependent cases; the constant-a scheme: 4.5e-4 ..
    8.8e-4)."""
    ref = CASES[name].duration
    res = get_solver("reachability").solve(CASES[name].problem(), grid=1000)
    assert res.ok, res.message
    assert -1e-12 <= res.duration / ref - 1 < 2e-5, res.duration / ref - 1


@pytest.mark.parametrize("name", ("anchors_free", "anchors_ls"))
def test_second_order(name):
    """Doubling N divides the error by ~4 (measured 3.7 .. 4.0 from N = 250 to 2000) and the
    estimate from N and N/2 uses that order; the first-order scheme stays available."""
    ref, p = CASES[name].duration, CASES[name].problem()
    sol = get_solver("reachability")
    err = {N: sol.profile(p, N, error_estimate=False).duration / ref - 1 for N in (250, 500, 1000)}
    assert 3.5 < err[250] / err[500] < 4.5 and 3.5 < err[500] / err[1000] < 4.5, err
    const = {N: sol.profile(p, N, error_estimate=False, scheme="constant").duration / ref - 1 for N in (500, 1000)}
    assert 1.8 < const[500] / const[1000] < 2.2, const
    prof = sol.profile(p, 1000)
    assert 0.8 * err[1000] <= prof.extra["duration_error_estimate"] / ref <= 1.2 * err[1000]


@pytest.mark.parametrize("N", (7, 20, 61, 250))
def test_never_below_the_optimum_on_coarse_grids(N):
    """Certified (rows at start, middle and end of every segment, the representation's own a and
    b) and never below the continuous optimum, also where the segments are long. Collocation's
    rows hold to IPOPT's constr_viol_tol (1e-9 N here, far inside the certificate's 1e-6 f_y):
    on pulley_ls, whose discrete optimum is the continuous one, that is worth up to 7e-12."""
    for name in ("anchors_free", "anchors_ls", "pulley_ls"):
        ref = CASES[name].duration
        for solver, slack in (("reachability", 1e-12), ("collocation", 1e-10)):
            res = get_solver(solver).solve(CASES[name].problem(), grid=N)
            assert res.ok, (name, solver, res.message)
            assert res.duration >= ref * (1 - slack), (name, solver, N, res.duration / ref - 1)


SHIPPED = ROOT / "problems"


@pytest.mark.parametrize("name", ("tangent_switch", "singular_switch", "robot6_vel_acc", "plant1"))
def test_shipped_within_2e5_of_the_integrator(name):
    """Shipped multi-DOF problems: the grid solver at N = 1000 against the integrator's continuous
    optimum (an independent method: it agrees with the second-order Richardson extrapolation of
    reachability at N = 2000, 4000 to 2e-7 on these); measured errors 7e-8 .. 5.3e-6."""
    p = Problem.from_file(SHIPPED / f"{name}.yaml")
    T_int = IntegratorSolver().profile(p, 1000).extra["duration_optimum"]
    res = get_solver("reachability").solve(p, grid=1000)
    assert res.ok, res.message
    assert -1e-6 < res.duration / T_int - 1 < 2e-5, res.duration / T_int - 1


@pytest.mark.parametrize("name", ("anchors_free", "tangent_switch", "robot6_vel_acc"))
def test_reachability_is_the_discrete_optimum(name):
    """The two passes against IPOPT on the same discrete problem (scheme "linear", N = 1000):
    collocation never finds a shorter profile by more than 1e-8 (greedy is exact where the stage
    polygons are monotone; where a row's a-coefficient nearly vanishes at a midpoint it is not:
    measured 4.5e-9 on tangent_switch, 3.3e-9 on robot6), nor a longer one by more than 1e-9
    (IPOPT's tolerance)."""
    p = CASES[name].problem() if name in CASES else Problem.from_file(SHIPPED / f"{name}.yaml")
    r = get_solver("reachability").profile(p, 1000, error_estimate=False)
    c = get_solver("collocation").profile(p, 1000)
    assert c.extra["ipopt_status"] == "Solve_Succeeded"
    assert -1e-8 <= c.duration / r.duration - 1 <= 1e-9, c.duration / r.duration - 1
    assert np.max(np.abs(c.b - r.b)) <= 1e-6 * np.max(r.b)


def test_duration_gap_against_the_integrator(refs):
    p = CASES["pulley_free"].problem()
    results = [IntegratorSolver().solve(p, grid=100), get_solver("reachability").solve(p, grid=100)]
    add_duration_gaps(results)
    gap = results[1].extra["duration_gap"]
    assert abs(gap - (results[1].duration / refs["pulley_free"] - 1)) < 1e-9
    assert "duration_gap" in results[1].summary() and "duration_error_estimate" in results[1].summary()
