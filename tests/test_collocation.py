"""Collocation (IPOPT) against analytic oracles, across allocation modes, and its failures."""
from pathlib import Path

import numpy as np
import pytest

from tot.problem import Problem
from tot.result import Status
from tot.solvers.base import get_solver


def bang_bang_time(J, dtheta, r, f_y):
    """Rest-to-rest rotation with |torque| <= r f_y: T = 2 sqrt(J dtheta / (r f_y))."""
    return 2 * np.sqrt(J * dtheta / (r * f_y))


PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def fig2_1():
    return Problem.from_file(PROBLEMS / "fig2_system1.yaml")


@pytest.mark.parametrize("mode", ["free", "minmax", "least_squares"])
def test_bang_bang_analytic(fig2_1, mode):
    r = get_solver("collocation").solve(fig2_1.replace(allocation=mode), grid=1000)
    T = bang_bang_time(J=1.0 * 0.8660254037844386**2 / 3, dtheta=np.pi / 2, r=0.1, f_y=100.0)
    assert r.status == Status.OPTIMAL
    assert r.certificate.ok
    assert abs(r.duration - T) / T < 1e-3
    # the optimum is bang-bang: t = (f_y, 0) then (0, f_y)
    assert np.allclose(r.tensions[5], [100, 0], atol=1e-3)
    assert np.allclose(r.tensions[-5], [0, 100], atol=1e-3)


def test_free_equals_minmax_and_least_squares_slower():
    p = Problem.from_file(PROBLEMS / "fig2_system2.yaml")
    sol = get_solver("collocation")
    T = {mode: sol.solve(p.replace(allocation=mode), grid=400).duration for mode in ("free", "minmax", "least_squares")}
    assert abs(T["free"] - T["minmax"]) <= 1e-6 * T["free"]
    assert T["least_squares"] > T["free"] * (1 + 1e-3)  # strictly slower on system 2


def test_default_problem_symmetry():
    """Sec. 8: least-squares tensions on the pulley network satisfy t2 = f_y - t1, t4 = f_y - t3."""
    p = Problem.from_file(PROBLEMS / "two_link_pulley.yaml")
    assert p.allocation == "least_squares"
    lo, hi = p.tension_box()
    assert np.allclose(lo, 5) and np.allclose(hi, 95)
    r = get_solver("collocation").solve(p, grid=300)
    assert r.ok
    t, f_y = r.tensions, p.model.t_max
    assert np.allclose(t[:, 1], f_y[0] - t[:, 0], atol=1e-9)
    assert np.allclose(t[:, 3], f_y[2] - t[:, 2], atol=1e-9)
    assert np.all(t >= 5 - 1e-6) and np.all(t <= 95 + 1e-6)
    # the tension bounds are active somewhere (it is a minimum-time solution), less the back-off
    # that keeps the trajectory inside between the rows (N = 300: max tension 94.9959 N, back-off
    # up to 0.0275 N on one tendon, measured)
    assert np.max(t) > 95 - 1e-2 and r.extra["backoff_tension_N"] < 0.1


def test_gap_shrinks_with_grid():
    """On a smooth non-trivial path the grid error decreases as N grows."""
    p = Problem.from_file(PROBLEMS / "fig2_system2.yaml")
    sol = get_solver("collocation")
    T = [sol.solve(p, grid=N).duration for N in (100, 400, 1600)]
    assert abs(T[1] - T[2]) < abs(T[0] - T[2])


@pytest.mark.parametrize("spec,where", [("infeasible_gravity.yaml", 0.0), ("rank_drop_needed.yaml", 0.5)])
def test_infeasible_reported_with_s(spec, where):
    p = Problem.from_file(DATA / spec)
    r = get_solver("collocation").solve(p, grid=200)
    assert r.status == Status.INFEASIBLE
    assert r.fail_s is not None and abs(r.fail_s - where) <= 0.01
    assert "s =" in r.message


@pytest.mark.parametrize("name", ["two_link_pulley.yaml", "robot6_vel_acc.yaml"])
def test_lazy_rows_same_optimum(name):
    """Warm start + lazy rows (the default) and the cold full NLP reach the same optimum, and the
    lazy solve keeps every row satisfied."""
    p = Problem.from_file(PROBLEMS / name)
    sol = get_solver("collocation")
    warm = sol.solve(p, grid=200)
    cold = sol.solve(p, grid=200, warm_start=None)
    assert warm.extra["warm_started"] and warm.extra["rows_used"] < warm.extra["rows_total"]
    assert not cold.extra["warm_started"] and cold.extra["rows_used"] == cold.extra["rows_total"]
    assert warm.certificate.ok and cold.certificate.ok
    assert abs(warm.duration - cold.duration) <= 1e-6 * cold.duration


def test_interior_warm_start_few_iterations_same_optimum():
    """The warm start shrunk into the interior (collocation.WARM_SHRINK) converges to the same
    discrete optimum as reachability and as IPOPT's default start, in fewer iterations (robot6,
    N = 1000: 12 against 28 measured)."""
    import tot.solvers.collocation as col

    p = Problem.from_file(PROBLEMS / "robot6_vel_acc.yaml")
    sol = get_solver("collocation")
    exact = get_solver("reachability").profile(p, 1000, error_estimate=False).duration
    new = sol.profile(p, 1000)
    saved = col.WARM_SHRINK, col.WARM_IPOPT
    try:
        col.WARM_SHRINK, col.WARM_IPOPT = 0.0, {}  # IPOPT's default start from the same warm start
        old = sol.profile(p, 1000)
    finally:
        col.WARM_SHRINK, col.WARM_IPOPT = saved
    assert abs(new.duration - exact) <= 1e-7 * exact and abs(old.duration - exact) <= 1e-7 * exact
    assert new.extra["ipopt_iterations"] <= 20 < old.extra["ipopt_iterations"]
