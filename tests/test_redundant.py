"""Redundant task paths: (x, y) tip path for a three-joint arm, min-norm velocity + posture."""
from pathlib import Path

import numpy as np
import pytest

import tot
from tot.errors import SpecError
from tot.spec import parse_spec

SPEC = Path(__file__).resolve().parent.parent / "problems" / "three_link_redundant.yaml"


@pytest.fixture(scope="module")
def problem():
    return tot.Problem.from_file(SPEC)


def test_path_follows_r_and_rule(problem):
    path, model = problem.path, problem.model
    s = np.linspace(0, 1, 41)
    q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
    k = model.node_names.index("arm.l3.tip")
    tip = np.array([np.asarray(model.nodes(qq))[:2, k] for qq in q])
    np.testing.assert_allclose(tip, np.c_[1.2 + 0.8 * s, 1.4 - 0.4 * np.sin(np.pi * s)], atol=1e-9)
    h = 1e-5
    fd1 = (path(s[1:-1] + h) - path(s[1:-1] - h)) / (2 * h)
    fd2 = (path(s[1:-1] + h, 1) - path(s[1:-1] - h, 1)) / (2 * h)
    np.testing.assert_allclose(fd1, qs[1:-1], atol=1e-7)
    np.testing.assert_allclose(fd2, qss[1:-1], atol=1e-6)
    # the rule: the null-space part of q' is k (I - J+ J)(q_p - q), the rest is J+ r_s
    sv, qv = 0.5, q[20]
    _, J, Jp, N, _ = (np.asarray(x) for x in path._err(qv, sv))
    np.testing.assert_allclose(N @ qs[20], path.gain * N @ (path.posture - qv), atol=1e-8)
    # q(0) is the configuration nearest the posture that reaches r(0): N (q_p - q0) = 0
    _, _, _, N0, _ = (np.asarray(x) for x in path._err(q[0], 0.0))
    assert np.max(np.abs(N0 @ (path.posture - q[0]))) < 1e-9


def _certificate_points(res):
    """The points where the certificate evaluates the path: nodes, midpoints, quarter points."""
    s = res.s
    ds = np.diff(s)
    return np.concatenate([s, s[:-1] + 0.5 * ds, s[:-1] + 0.25 * ds, s[:-1] + 0.75 * ds])


def test_q_at_certificate_points_is_scipys_dense_output(problem):
    """The vectorized dense output (_Dop853Table) is scipy's OdeSolution call bit for bit: on the
    certificate's points of an N = 1000 solve, unsorted, on the step times themselves (the
    segment choice at a boundary), outside [0, 1] (the clipped end segments), one point."""
    path = problem.path
    assert path._dense is not None  # the vectorized evaluation is the one used
    res = tot.solve(problem, solver="reachability", grid=1000)
    ts = path._sol.ts
    rng = np.random.default_rng(3)
    around_steps = np.r_[ts, np.nextafter(ts, -1), np.nextafter(ts, 2)]
    for s in (_certificate_points(res), rng.permutation(np.r_[rng.uniform(0, 1, 3000), around_steps]),
              np.array([-0.05, 1.05, 0.0, 1.0]), np.array([0.37])):
        assert np.array_equal(path(s, 0), path._sol(s).T)


def test_fk_and_derivatives_at_certificate_points(problem):
    """Independent oracle at the points the certificate uses (N = 1000, in the unsorted order of
    a batch): the tip's forward kinematics at q(s) is r(s); q' and q'' are the central
    differences of q and q'."""
    import casadi as ca

    path, model = problem.path, problem.model
    res = tot.solve(problem, solver="reachability", grid=1000)
    s = np.random.default_rng(4).permutation(_certificate_points(res))
    s = s[(s > 1e-4) & (s < 1 - 1e-4)]
    q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
    x = ca.SX.sym("q", model.n)
    tip = ca.Function("tip", [x], [model.nodes(x)[:2, model.node_names.index("arm.l3.tip")]]).map(len(s))
    r = np.asarray(tip(q.T)).T
    np.testing.assert_allclose(r, np.c_[1.2 + 0.8 * s, 1.4 - 0.4 * np.sin(np.pi * s)], atol=1e-9, rtol=0)
    h = 1e-5
    np.testing.assert_allclose((path(s + h) - path(s - h)) / (2 * h), qs, atol=1e-7, rtol=0)
    np.testing.assert_allclose((path(s + h, 1) - path(s - h, 1)) / (2 * h), qss, atol=1e-6, rtol=0)


def test_construction_numbers_are_the_plain_calls(problem):
    """The right-hand side on CasADi buffers is the plain DM call bit for bit, and the grid check
    (one mapped call, one batched SVD) gives the point-by-point loop's task error and cond(J)."""
    from tot.path.redundant import _buffered

    path = problem.path
    rhs = _buffered(path._f)
    rng = np.random.default_rng(5)
    for _ in range(200):
        q, sv = rng.normal(size=3) * 2, rng.uniform(-0.5, 1.5)
        assert np.array_equal(rhs(sv, q), np.asarray(path._f(q, sv)).ravel())
    grid = np.linspace(0.0, 1.0, 401)
    err_max, cond_max = 0.0, 0.0
    for sv, qv in zip(grid, path._sol(grid).T):
        e, J, _, _, _ = (np.asarray(x) for x in path._err(qv, sv))
        err_max = max(err_max, float(np.max(np.abs(e))))
        sing = np.linalg.svd(J, compute_uv=False)
        cond_max = max(cond_max, float(sing[0] / sing[-1]))
    assert path.task_error == err_max and path.cond_max == cond_max
    assert 1.0 < cond_max < 10.0 and err_max < 1e-9


def test_solves_certified(problem):
    res = tot.solve(problem, solver="reachability", grid=60)
    assert res.ok and 1.0 < res.duration < 1.4


def test_spec_keys_validated():
    import yaml

    data = yaml.safe_load(SPEC.read_text())
    data["path"]["posture_gain"] = -1
    with pytest.raises(SpecError, match="posture_gain"):
        parse_spec(data)
    data["path"]["posture_gain"] = 1.0
    data["path"]["posture"] = [0.0, 1.0]
    with pytest.raises(SpecError, match="path.posture: 2 values, expected 3"):
        tot.Problem.from_spec(parse_spec(data))
