"""Paths at rest at an end (issue 29): a clamped two-point spline (q'(0) = q'(1) = 0, the
rest-to-rest primitive) is solved with sdot free at those ends (qdot = q' sdot = 0 for any sdot,
as in toppra) by every solver, against the bang-bang closed form; only an interior stop is refused."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import tot
from tot.errors import SpecError
from tot.path.paths import rest_ends
from tot.problem import Problem

from references import bang_bang

SYS1 = Path(__file__).resolve().parents[1] / "problems" / "fig2_system1.yaml"
TH0, DTH = np.pi / 6, np.pi / 2
J, R, F_Y = 0.8660254037844386**2 / 3, 0.1, 100.0  # fig2_system1: m = 1, J = m a^2 / 3


def _clamped(**extra) -> Problem:
    d = yaml.safe_load(SYS1.read_text())
    d["path"] = {"type": "waypoints", "q": [[TH0], [TH0 + DTH]], "bc": "clamped"}
    return Problem.from_dict({**d, **extra})


@pytest.fixture(scope="module")
def clamped() -> Problem:
    return _clamped()


def test_rest_ends_detected(clamped):
    assert rest_ends(clamped.path) == (True, True)
    assert clamped.path(np.array([0.0, 1.0]), 1).tolist() == [[0.0], [0.0]]  # exactly, both ends
    assert rest_ends(Problem.from_file(SYS1).path) == (False, False)


# oracle: theta(t) bang-bang with |tau| <= r f_y, T = 2 sqrt(J dtheta / (r f_y)) = 0.39633 s, whatever
# the parametrization of the same geometric path; at s = 0 tau = J q'' b (q' = 0), so the optimum
# starts on the MVC, b(0) = r f_y / (J q''(0)) with q''(0) = 6 dtheta (not at sdot = 0).
# Measured (reachability / collocation, N = 200): +3.6e-6 / +3.4e-6 relative; toppra (first order,
# N = 1000): +1.4e-4. Bounds below: 3x and 3.5x those.
@pytest.mark.parametrize("solver, grid, rtol", [("reachability", 200, 1e-5), ("collocation", 200, 1e-5),
                                                ("toppra", 1000, 5e-4)])
def test_clamped_two_point_spline_against_bang_bang(clamped, solver, grid, rtol):
    T = bang_bang(J, DTH, R, F_Y)
    res = tot.solve(clamped, solver=solver, grid=grid)
    assert res.ok, res.message  # certified
    assert res.certificate.boundary_error <= 1e-9
    assert 0.0 <= (res.duration - T) / T <= rtol, (res.duration, T)
    sdot0 = np.sqrt(R * F_Y / (J * 6 * DTH))
    assert abs(res.sdot[0] - sdot0) <= 1e-6 * sdot0 and abs(res.sdot[-1] - sdot0) <= 1e-6 * sdot0
    assert np.all(np.isfinite(res.qdot)) and np.max(np.abs(res.qdot[[0, -1]])) <= 1e-12  # at rest


def test_solvers_agree_and_converge(clamped):
    """reachability and collocation (both second order) give the same discrete optimum; the
    reachability error falls ~ 1 / N^2 (measured 1.36e-5, 3.57e-6, 8.4e-7 at N = 100, 200, 400)."""
    T = bang_bang(J, DTH, R, F_Y)
    r = tot.solve(clamped, solver="reachability", grid=200)
    c = tot.solve(clamped, solver="collocation", grid=200)
    assert abs(r.duration - c.duration) <= 1e-6 * T
    e1 = tot.solve(clamped, solver="reachability", grid=100).duration - T
    e2 = tot.solve(clamped, solver="reachability", grid=400).duration - T
    assert 0 < e2 < e1 / 8, (e1, e2)  # ~ 1/16 for a second-order scheme


def test_sdot_start_holds_trivially_at_an_end_at_rest():
    """sdot_start / sdot_end ask for qdot = q' sdot_start at s = 0, which is 0 at a rest end."""
    res = tot.solve(_clamped(sdot_start=0.7, sdot_end=0.3), solver="reachability", grid=200)
    assert res.ok and res.certificate.boundary_error <= 1e-9, res.message
    assert abs(res.duration - tot.solve(_clamped(), solver="reachability", grid=200).duration) <= 1e-12


def test_integrator_on_a_clamped_spline_against_bang_bang(clamped):
    """The integrator starts at the largest b the rows admit at s = 0 (A = M q' = 0 there) and
    decelerates into s = 1 from its own: its exact profile is the continuous optimum, measured
    +1.8e-13 relative to the closed form (bound 1e-10); its grid profile (N = 1000) is above it,
    measured +1.4e-4 (bound 5e-4). Reachability at N = 1000 is above the integrator by 6.0e-8
    (bound 2e-7, 3x)."""
    T = bang_bang(J, DTH, R, F_Y)
    sdot0 = np.sqrt(R * F_Y / (J * 6 * DTH))
    res = tot.solve(clamped, solver="integrator", grid=1000)
    assert res.ok, res.message  # certified
    assert res.certificate.boundary_error <= 1e-9
    assert abs(res.duration - T) <= 1e-10 * T, (res.duration, T)
    assert abs(res.sdot[0] - sdot0) <= 1e-9 * sdot0 and abs(res.sdot[-1] - sdot0) <= 1e-9 * sdot0
    assert np.all(np.isfinite(res.qdot)) and np.max(np.abs(res.qdot[[0, -1]])) <= 1e-12  # at rest
    reach = tot.solve(clamped, solver="reachability", grid=1000).duration
    assert 0 < reach - res.duration <= 2e-7 * T, (reach, res.duration)
    g = tot.solve(clamped, solver="integrator", grid=1000, output="grid")
    assert g.ok and 0 < (g.duration - T) / T <= 5e-4, (g.duration, T)
    free = tot.solve(_clamped(sdot_start=0.7, sdot_end=0.3), solver="integrator", grid=100)
    assert free.ok and abs(free.duration - res.duration) <= 1e-10 * T  # sdot_start / sdot_end hold trivially


def test_integrator_two_link_clamped_against_reachability_richardson():
    """two_link_pulley (gravity, 2 DOF) clamped: the integrator's exact optimum against reachability
    extrapolated from N = 500 and 1000 (Richardson, second order): measured 1.4e-10 relative
    (bound 1e-8); reachability at N = 1000 above it by 2.0e-7 (bound 6e-7)."""
    d = yaml.safe_load((SYS1.parent / "two_link_pulley.yaml").read_text())
    d["path"] = {"type": "waypoints", "q": [[0.2, 0.3], [1.0, 1.5]], "bc": "clamped"}
    p = Problem.from_dict(d)
    res = tot.solve(p, solver="integrator", grid=400)
    assert res.ok, res.message
    r1, r2 = (tot.solve(p, solver="reachability", grid=n).duration for n in (500, 1000))
    assert abs(res.duration - (4 * r2 - r1) / 3) <= 1e-8 * r2, (res.duration, r1, r2)
    assert 0 < r2 - res.duration <= 6e-7 * r2


def test_only_an_interior_stop_is_refused():
    d = yaml.safe_load(SYS1.read_text())
    d["path"] = {"type": "waypoints", "q": [[TH0], [TH0 + DTH], [TH0]], "bc": "natural"}  # 0 -> 1 -> 0
    with pytest.raises(SpecError, match=r"q'\(s\) = 0 at s = 0\.5 ") as e:
        Problem.from_dict(d)
    assert "\n" not in str(e.value)


def test_two_link_with_gravity_clamped_solvers_agree():
    """two_link_pulley (gravity, 2 DOF) on a clamped two-point spline: reachability and collocation
    certified and within 1e-6 (measured 7e-8 at N = 400); both schemes of reachability."""
    d = yaml.safe_load((SYS1.parent / "two_link_pulley.yaml").read_text())
    d["path"] = {"type": "waypoints", "q": [[0.2, 0.3], [1.0, 1.5]], "bc": "clamped"}
    p = Problem.from_dict(d)
    r = tot.solve(p, solver="reachability", grid=400)
    c = tot.solve(p, solver="collocation", grid=400)
    assert r.ok and c.ok, (r.message, c.message)
    assert abs(r.duration - c.duration) <= 1e-6 * r.duration
    r1 = tot.solve(p, solver="reachability", grid=400, scheme="constant")  # first order: above, within 1e-2
    assert r1.ok and 0 <= r1.duration - r.duration <= 1e-2 * r.duration
