"""The toppra adapter against closed forms, against collocation, and on failure modes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("toppra")

from tot.problem import Problem  # noqa: E402
from tot.result import Status  # noqa: E402
from tot.solvers import toppra_adapter  # noqa: E402
from tot.solvers.base import get_solver  # noqa: E402
from tot.spec import SpecError, parse_spec  # noqa: E402

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
N = 1000


def _problem(name: str) -> Problem:
    return Problem.from_file(PROBLEMS / f"{name}.yaml")


def _edited(name: str, **changes) -> Problem:
    data = yaml.safe_load((PROBLEMS / f"{name}.yaml").read_text())
    for key, value in changes.items():
        node = data
        *head, last = key.split(".")
        for k in head:
            node = node[k]
        node[last] = value
    return Problem.from_spec(parse_spec(data))


def _served(res) -> bool:
    """toppra returned a profile: optimal, or failed only by the certificate between its
    gridpoints (where it does not enforce the constraints; issue 10: then it is not 'optimal')."""
    return res.status == Status.OPTIMAL or bool(res.extra.get("certificate_failed"))


@pytest.fixture(scope="module")
def toppra():
    return get_solver("toppra")


@pytest.fixture(scope="module")
def collocation():
    return get_solver("collocation")


def _node_torques(problem, res):
    """tau = M qddot + V qdot + g at every node with both adjacent segment accelerations."""
    s, a, b = res.s, res.sddot, res.sdot**2
    ss = np.concatenate([s[:-1], s[1:]])
    aa = np.concatenate([a, a])
    bb = np.concatenate([b[:-1], b[1:]])
    q, qs, qss = problem.path(ss, 0), problem.path(ss, 1), problem.path(ss, 2)
    qdot = qs * np.sqrt(bb)[:, None]
    qddot = qs * aa[:, None] + qss * bb[:, None]
    tau, _ = problem.model.inverse_dynamics.map(len(ss))(q.T, qdot.T, qddot.T)
    return np.asarray(tau).T, qddot


def test_path_wrapper_matches_problem_path():
    problem = _problem("robot6_vel_acc")
    gp = toppra_adapter._geometric_path_class()(problem.path)
    ss = np.linspace(0, 1, 7)
    assert gp.dof == 6 and list(gp.path_interval) == [0.0, 1.0]
    for order in (0, 1, 2):
        np.testing.assert_array_equal(gp(ss, order), problem.path(ss, order))
        np.testing.assert_array_equal(gp(0.3, order), problem.path(0.3, order)[0])


@pytest.mark.parametrize("allocation", ["free", "least_squares"])
def test_bang_bang_closed_form(toppra, allocation):
    """Single link, two antagonistic pulley tendons: T = 2 sqrt(J dtheta / (r f_y))."""
    J, dtheta, r, f_y = 0.25, np.pi / 2, 0.1, 100.0
    T = 2 * np.sqrt(J * dtheta / (r * f_y))
    problem = _problem("fig2_system1").replace(allocation=allocation)
    res = toppra.solve(problem, grid=N)
    assert res.status == Status.OPTIMAL, res.message
    assert res.duration == pytest.approx(T, rel=1e-3)
    # independent check of the tension bound: |tau| <= r f_y (zonotope of G = r [1, -1])
    tau, _ = _node_torques(problem, res)
    assert np.max(np.abs(tau)) <= r * f_y * (1 + 1e-6)
    if allocation == "least_squares":
        assert res.certificate.ok, res.message


@pytest.mark.parametrize("name", ["fig2_system2", "robot6_vel_acc"])
def test_agrees_with_collocation(toppra, collocation, name):
    problem = _problem(name)
    ref = collocation.solve(problem, grid=N)
    res = toppra.solve(problem, grid=N)
    assert ref.status == Status.OPTIMAL and _served(res), (ref.message, res.message)
    assert res.duration == pytest.approx(ref.duration, rel=5e-3)
    # toppra's Interpolation scheme errs high, never below the true optimum by more than noise
    assert res.duration >= ref.duration * (1 - 1e-4)


def test_robot6_limits_hold_at_nodes_incl_s1(toppra):
    """Interpolation keeps |qddot| <= 3 at both ends of every segment (incl. s = 1) and
    |qdot| <= 2 at every node."""
    problem = _problem("robot6_vel_acc")
    res = toppra.solve(problem, grid=N)
    assert _served(res), res.message
    _, qddot = _node_torques(problem, res)
    assert np.max(np.abs(qddot)) <= 3.0 * (1 + 1e-9)
    assert np.max(np.abs(res.qdot)) <= 2.0 * (1 + 1e-9)
    assert res.sdot[0] == 0.0 and res.sdot[-1] == 0.0


def test_least_squares_not_faster_than_free(toppra):
    problem = _problem("fig2_system2")
    free = toppra.solve(problem.replace(allocation="free"), grid=300)
    minmax = toppra.solve(problem.replace(allocation="minmax"), grid=300)
    ls = toppra.solve(problem.replace(allocation="least_squares"), grid=300)
    assert free.status == ls.status == minmax.status == Status.OPTIMAL
    assert minmax.duration == pytest.approx(free.duration, rel=1e-12)
    assert ls.duration >= free.duration * (1 - 1e-9)
    assert ls.duration > 1.05 * free.duration  # system 2: least squares wastes tendon capacity
    assert free.certificate.ok and ls.certificate.ok, (free.message, ls.message)


def test_infeasible_at_start(toppra):
    """Tendons too weak to hold the link against gravity at s = 0 (f_y = 30: r f_y = 3 N m
    < m g a_c cos(30 deg) = 3.68 N m): starting from rest is impossible."""
    problem = _edited("fig2_system1", gravity=[0.0, -9.81, 0.0], **{"tendon_defaults.f_y": 30.0})
    res = toppra.solve(problem, grid=200)
    assert res.status == Status.INFEASIBLE, res.message
    assert res.fail_s == 0.0
    assert "cannot start from rest at s = 0" in res.message  # the pre-check, before toppra runs


def test_infeasible_inside(toppra):
    """Gravity wins mid-path (f_y = 20, rising from hanging to 30 deg above horizontal): the
    motion stalls near s = 0.49; toppra's backward pass would name where it stopped, the
    result names the first s (tot's forward sweep)."""
    problem = _edited("fig2_system1", gravity=[0.0, -9.81, 0.0], **{"tendon_defaults.f_y": 20.0},
                      **{"path.q": ["-pi/2 + 2*pi/3*s"]})
    res = toppra.solve(problem, grid=200)
    assert res.status == Status.INFEASIBLE, res.message
    assert 0.45 < res.fail_s < 0.5
    assert f"s = {res.fail_s:.6g}" in res.message


def test_path_that_stops_rejected_before_solving():
    """A path with q' = 0 at s = 1/2 (it turns back there) is rejected when the problem is
    built, with the s (issue 10)."""
    with pytest.raises(SpecError, match=r"q'\(s\) = 0 at s = 0.5 "):
        _edited("fig2_system1", **{"path.q": ["pi/6 + (pi/2) * (2*s - 1)^2"]})


def test_too_many_facets_free_out_of_reach_least_squares_served(toppra, monkeypatch):
    """Where the zonotope has too many facets (Plant 2: n = 21, m ~ 40) free is refused with the
    count; least_squares (2m rows) is still served."""
    monkeypatch.setattr(toppra_adapter, "FACET_LIMIT", 1)
    problem = _problem("fig2_system2")
    res = toppra.solve(problem.replace(allocation="free"), grid=100)
    assert res.status == Status.FAILED
    assert "out of" in res.message and "2 facets" in res.message and "least_squares" in res.message
    ls = toppra.solve(problem.replace(allocation="least_squares"), grid=100)
    assert ls.status == Status.OPTIMAL and ls.certificate.ok
