"""Paths at rest at an end (issue 29): a clamped two-point spline (q'(0) = q'(1) = 0, the
rest-to-rest primitive) is solved with sdot free at those ends (qdot = q' sdot = 0 for any sdot,
as in toppra), against the bang-bang closed form; only an interior stop is refused."""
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


def test_integrator_says_it_does_not_handle_rest_ends(clamped):
    res = tot.solve(clamped, solver="integrator", grid=100)
    assert not res.ok and "\n" not in res.message and "at rest at s = 0" in res.message
    assert "reachability" in res.message and res.fail_s == 0.0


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
