"""The grid solvers' back-off is local (tot.solvers.base, tot.problem.Backoff): a bound moves in
only on the segments where the certificate measured an excess (tapered over a few neighbours),
so a few between-point excesses do not slow the whole path.

Oracles: the switching-point integrator's duration (the continuous optimum, independent of the
grid), a closed form of the piecewise-constant profile at points, and the returned trajectory
sampled densely (50 points per segment) through Result.trajectory()."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tot.allocation.box import TOL_REL
from tot.constraints.limits import QdotLimit
from tot.problem import Backoff, Problem
from tot.solvers.base import get_solver

PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"
DENSE = 50


@pytest.fixture(scope="module")
def robot6():
    return Problem.from_file(PROBLEMS_DIR / "robot6_vel_acc.yaml")


@pytest.fixture(scope="module")
def optimum6(robot6):
    res = get_solver("integrator").solve(robot6, 1000)
    assert res.certificate.ok
    return res.duration  # 7.645709 (the continuous optimum to ~1e-9)


def test_profile_at_points_takes_the_larger_side_on_an_edge():
    bo = Backoff(np.array([0.0, 0.25, 0.5, 1.0]), np.zeros((3, 0)), np.zeros((3, 0)),
                 {"qdot": np.array([[0.0, 0.1], [0.2, 0.0], [0.0, 0.0]])})
    f = bo.cap("qdot", [0.0, 0.1, 0.25, 0.3, 0.5, 0.7, 1.0])
    np.testing.assert_allclose(f, 1.0 - np.array([[0, .1], [0, .1], [.2, .1], [.2, 0], [.2, 0], [0, 0], [0, 0]]))
    assert bo.cap("tau", [0.5]) is None


def test_backed_off_cap_enters_b_max_only_on_its_segments(robot6):
    s = np.linspace(0.0, 1.0, 11)
    by = np.zeros((10, robot6.model.n))
    by[3] = 0.01  # segment [0.3, 0.4]

    tight = dataclasses.replace(robot6, backoff=Backoff(s, np.zeros((10, 0)), np.zeros((10, 0)), {"qdot": by}))
    pts = np.array([0.25, 0.3, 0.35, 0.4, 0.45])
    c = robot6.coeffs(pts)
    b0, b1 = QdotLimit().b_max(robot6, c), QdotLimit().b_max(tight, c)
    # b_max = min_i (qdot_max_i / |q'_i|)^2 scales by (1 - 0.01)^2 at 0.3, 0.35, 0.4 only
    np.testing.assert_allclose(b1 / b0, [1.0, 0.99 ** 2, 0.99 ** 2, 0.99 ** 2, 1.0], rtol=1e-12)


@pytest.mark.parametrize("name", ["reachability", "collocation"])
def test_robot6_local_backoff_certified_and_accurate(robot6, optimum6, name):
    res = get_solver(name).solve(robot6, 1000)
    assert res.certificate.ok, res.message
    ex = res.extra
    # the grid profile exceeds qdot between points (6.6e-4 at s = 0.02): backed off after the
    # certificate (collocation) or where tot.solvers.predict predicts it (reachability: 3 re-solves)
    assert ex.get("backoff_rounds", 0) + ex.get("predicted_rounds", 0) >= 1
    # measured +1.26e-4 over the continuous optimum (the grid optimum itself is +4.2e-5); a
    # uniform back-off of the caps over the whole path gave +2.05e-3: margin 3x, 5x below it
    assert res.duration - optimum6 < 4e-4, (res.duration, optimum6)
    assert res.duration >= ex.get("duration_before_backoff", ex.get("duration_before_prediction")) - 1e-12
    # the speed cap is exceeded near 6 points: backed off on 98 of 1000 segments in both
    # solvers (each excess and 5 tapered neighbours each side, 3 rounds; uniform: all 1000;
    # predicted: 102); the acceleration cap's 2e-5 excesses lie on 36 % of the path (366 / 357
    # segments), 42 % in all (predicted: 43 %)
    assert ex.get("backoff_segments_qdot", ex.get("predicted_segments_b_max")) <= 150, ex
    assert ex.get("backoff_segments_rel", ex.get("predicted_segments_rel")) <= 0.6, ex
    X = res.trajectory()(np.concatenate([np.linspace(res.time[k], res.time[k + 1], DENSE, endpoint=False)
                                         for k in range(len(res.time) - 1)] + [res.time[-1:]]))
    assert np.max(np.abs(X.qdot) / robot6.qdot_max) <= 1 + TOL_REL
    assert np.max(np.abs(X.qddot) / robot6.qddot_max) <= 1 + TOL_REL


@pytest.mark.parametrize("allocation", ["least_squares", "free", "minmax"])
@pytest.mark.parametrize("name", ["reachability", "collocation"])
def test_pulley_local_backoff_costs_little(name, allocation):
    """Least squares: per-point rows with t_d kept; free / minmax: the zonotope's per-point
    support (reachability) and collocation's per-point tension-variable bounds."""
    p = Problem.from_file(PROBLEMS_DIR / "two_link_pulley.yaml")
    p = p if allocation == p.allocation else p.replace(allocation=allocation)
    ref = get_solver("integrator").solve(p, 1000)
    res = get_solver(name).solve(p, 1000)
    assert ref.certificate.ok and res.certificate.ok, res.message
    ex = res.extra
    assert ex.get("backoff_rounds", 0) + ex.get("predicted_rounds", 0) >= 1
    # measured +4.1e-6 over the integrator's 0.5641672 in all six (grid optimum +2.3e-6;
    # uniform back-off +1.5e-5): margin 2.4x
    assert res.duration - ref.duration < 1e-5, (res.duration, ref.duration)
    # measured 280 .. 317 (uniform: all; predicted, least squares: 320)
    assert ex.get("backoff_segments_tension", ex.get("predicted_segments")) < 0.5 * 1000
