"""Certificates fail closed (issue 30): tolerance per tendon relative to its box width (with an
absolute floor), the verdict on a bound over whole segments of the returned trajectory, and the
grid solvers' back-off (tot.solvers.base) that turns their three-point rows into a certified
trajectory, or says that the grid is too coarse.

Oracles: the closed form of fig2_system1 on a 1e-9 N wide box, and the returned trajectory
sampled densely (50 points per segment) through Result.trajectory(), independently of the
certificate's own sample points."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tot.allocation.box import FLOOR_ULPS, TOL_REL, TensionBox
from tot.certify import certify
from tot.segment_bound import segment_bound as _bound
from tot.problem import Problem
from tot.solvers.base import get_solver, solver_names

PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"

SOLVERS = [s for s in ("integrator", "reachability", "collocation", "toppra") if s in solver_names()]
DENSE = 50  # points per segment of the dense check


def _dense(res, side="right"):
    """The returned trajectory at DENSE points per segment (equally spaced in time)."""
    t = res.time
    tt = np.concatenate([np.linspace(t[k], t[k + 1], DENSE, endpoint=False) for k in range(len(t) - 1)] + [t[-1:]])
    return res.trajectory()(tt, side=side)


@pytest.fixture(scope="module")
def pulley():
    return Problem.from_file(PROBLEMS_DIR / "two_link_pulley.yaml")


@pytest.fixture(scope="module")
def robot6():
    return Problem.from_file(PROBLEMS_DIR / "robot6_vel_acc.yaml")


# ---------------------------------------------------------------------- the rule


def test_tolerance_per_tendon_relative_to_width_with_floor():
    box = TensionBox([0.0, 10.0, 99.999999999], [100.0, 10.5, 100.0])
    floor = FLOOR_ULPS * np.finfo(float).eps * 100.0
    assert box.floor == pytest.approx(floor, rel=1e-12)
    np.testing.assert_allclose(box.tolerance, [TOL_REL * 100.0, TOL_REL * 0.5, floor], rtol=1e-12)
    # the floor is 9.1e-11 N at a 100 N scale: 9 % of a 1e-9 N box, far above rounding of tau
    assert 1e-11 < floor < 1e-10


def test_bound_exact_for_a_quadratic_and_above_the_samples():
    u = np.linspace(0, 1, 5)
    # f = 1 - 16 (u - 0.4)^2 (max 1 at u = 0.4, between the samples 0.25 and 0.5): bound >= 1
    f = 1 - 16 * (u - 0.4) ** 2
    B = _bound(f[None, :, None])[0, 0]
    assert f.max() < 1.0 <= B <= 1.0 + 2 * 16 * 0.25 ** 2 / 8  # at most SAFETY x the remainder
    # a smooth function sampled at 5 points: the bound holds its true maximum
    rng = np.random.default_rng(3)
    for _ in range(200):
        c = rng.standard_normal(4)
        x = np.linspace(0, 1, 401)
        g = lambda v: c[0] * np.sin(2.0 * v + c[1]) + c[2] * v ** 2 + c[3] * v  # noqa: E731
        assert _bound(g(u)[None, :, None])[0, 0] >= g(x).max() - 1e-12
    # a convex kink between samples (a bang-bang switch inside a segment: the min-max value
    # dips and comes back) needs no remainder: the bound is the samples' maximum
    v = np.abs(u - 0.5) - 0.5
    assert _bound(v[None, :, None])[0, 0] == 0.0
    # NaN is never read as inside
    assert _bound(np.array([[[0.0], [np.nan], [0.0], [0.0], [0.0]]]))[0, 0] == np.inf


def test_between_point_excess_fails_the_certificate(pulley):
    """The old rule certified reachability's own N = 200 profile (7e-15 N at the enforced
    points) while the trajectory reaches 95.039 N; the profile without back-off now fails, and
    the bound covers what the dense trajectory shows."""
    solver = get_solver("reachability")
    prof = solver.profile(pulley, 200)
    v = np.sqrt(prof.b)
    c = certify(pulley, prof.s, prof.a, v * v, a_end=prof.a_end)
    assert c.max_violation < 1e-9  # at the enforced points: inside
    assert not c.ok and c.violation_ratio > 100  # measured 0.039 N / 9e-5 N = 430
    assert c.max_violation_bound >= 0.03 and c.bound_s is not None and c.bound_tendon is not None
    assert c.samples_per_segment == 5 and c.tolerance_floor > 0


# ---------------------------------------------------------------------- oracle: the 1e-9 N box


def test_thin_box_matches_closed_form_or_fails(problems_dir, tmp_path):
    """fig2_system1 with t_min = 99.999999999 (box 1e-9 N wide): the optimum is the closed form
    2 sqrt(J dtheta / (r dt)); collocation used to be certified at 72,167 s (42 % too fast)."""
    text = (problems_dir / "fig2_system1.yaml").read_text().replace("t_min: 0}", "t_min: 99.999999999}")
    spec = tmp_path / "thin.yaml"
    spec.write_text(text)
    p = Problem.from_file(spec)
    width = float(p.box.hi[0] - p.box.lo[0])
    J, dtheta, r = 1.0 * 0.8660254037844386 ** 2 / 3, np.pi / 2, 0.1
    T = 2 * np.sqrt(J * dtheta / (r * width))  # 125,332 s
    for name in SOLVERS:
        res = get_solver(name).solve(p, 100)
        if name == "integrator":  # exact: measured 3e-8 relative
            assert res.ok and res.duration == pytest.approx(T, rel=1e-6), res
        if res.ok:  # toppra N = 100: measured 2.5e-4 relative
            assert res.duration == pytest.approx(T, rel=2e-3), (name, res.duration, T)
            X = _dense(res)
            exc = np.max(np.maximum(X.tensions - p.box.hi, p.box.lo - X.tensions))
            assert exc <= p.box.tolerance.max(), (name, exc)
        else:
            assert "certificate failed" in res.message or res.status.value != "optimal", (name, res.message)


# ---------------------------------------------------------------------- dense oracle, default problem


@pytest.mark.parametrize("N", [8, 200, 1000])
@pytest.mark.parametrize("name", SOLVERS)
def test_certified_trajectory_stays_in_the_box(pulley, name, N):
    res = get_solver(name).solve(pulley, N)
    if N == 1000 and name != "toppra":  # users expect certified answers from tot solve
        assert res.ok, res.message
    if N == 8 and name == "reachability":  # needs 19 % of the width: too coarse, and says so
        assert not res.ok and "refine the grid" in res.message
    if not res.ok:
        return
    tol = pulley.box.tolerance
    for side in ("right", "left"):
        X = _dense(res, side)
        exc = np.max(np.maximum(X.tensions - pulley.box.hi, pulley.box.lo - X.tensions) / tol)
        assert exc <= 1.0, (name, N, side, exc)  # measured <= 0.03 (integrator), < 0 (back-off)
    assert res.duration == res.time[-1] == res.trajectory().duration
    if name in ("reachability", "collocation"):  # backed off: after the certificate, or where
        ex = res.extra  # tot.solvers.predict predicts the excess (reachability)
        assert ex.get("backoff_rounds", 0) + ex.get("predicted_rounds", 0) >= 1
        assert ex.get("backoff_tension_N", 0.0) + ex.get("predicted_tension_N", 0.0) > 0
        assert res.duration >= ex.get("duration_before_prediction", ex.get("duration_before_backoff"))


def test_backoff_cost_in_duration(pulley):
    """N = 1000: the back-off (2.7e-3 N) costs 2.3e-5 of the duration (measured); the result is
    within 1e-4 of the integrator's optimum (measured 2.7e-5)."""
    ref = get_solver("integrator").solve(pulley, 1000)
    res = get_solver("reachability").solve(pulley, 1000)
    assert ref.ok and res.ok
    assert res.extra.get("backoff_tension_N", 0.0) + res.extra.get("predicted_tension_N", 0.0) < 0.01
    assert ref.duration <= res.duration <= ref.duration * (1 + 1e-4)


# ---------------------------------------------------------------------- kinematic limits


@pytest.mark.parametrize("N", [8, 200, 1000])
@pytest.mark.parametrize("name", [s for s in SOLVERS if s != "integrator"])
def test_robot6_limits_hold_between_points(robot6, name, N):
    """robot6 exceeded qddot by 35.6 % (N = 8) and 0.19 % (N = 200) while certified."""
    res = get_solver(name).solve(robot6, N)
    if N == 1000 and name != "toppra":
        assert res.ok, res.message
    if not res.ok:
        return
    for side in ("right", "left"):
        X = _dense(res, side)
        assert np.max(np.abs(X.qddot) / robot6.qddot_max) <= 1 + TOL_REL, (name, N, side)
        assert np.max(np.abs(X.qdot) / robot6.qdot_max) <= 1 + TOL_REL, (name, N, side)


@pytest.mark.parametrize("N", [100, 1000])
def test_minmax_allocation_is_bounded_by_its_value(pulley, N):
    """Allocation free (m - n = 2): the min-max tensions need not be unique nor continuous
    along s, so the certificate bounds their value V = max_j excess_j / w_j (= S - delta,
    continuous) instead of each tendon; the integrator stays certified (bound 3.4e-6 N =
    0.037 x tolerance, measured) and collocation's backed-off trajectory stays inside."""
    p = pulley.replace(allocation="free")
    for name in ("integrator", "collocation"):
        res = get_solver(name).solve(p, N)
        assert res.ok, (name, res.message)
        X = _dense(res)
        exc = np.max(np.maximum(X.tensions - p.box.hi, p.box.lo - X.tensions) / p.box.tolerance)
        assert exc <= 1.0, (name, exc)  # measured 0.03 (integrator), < 0 (collocation)
