"""The O(N) reachability solver solves the collocation NLP's discrete problem (both schemes): the
two must agree on every shipped problem; the analytic oracle; failures."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from tot.constraints import FACET_LIMIT, facet_count
from tot.problem import Problem
from tot.result import Status
from tot.solvers.base import get_solver

ROOT = Path(__file__).resolve().parent.parent


def _explicit(p):
    """Problems whose rows are explicit (reachability needs them)."""
    d = yaml.safe_load(p.read_text())
    return d.get("path") and not (d.get("allocation", "free") != "least_squares" and len(d.get("tendons", [])) > 30)


PROBLEMS = [p for p in sorted((ROOT / "problems").glob("*.yaml")) if _explicit(p)]


@pytest.mark.parametrize("spec", PROBLEMS, ids=lambda p: p.stem)
def test_matches_collocation(spec):
    """Default scheme ("linear"): collocation started from the other scheme's solution (not from
    the passes under test; a cold start finds the same optimum, plant2 in 49 s instead of 1.5 s)."""
    p = Problem.from_file(spec)
    if p.has_tendons and p.allocation != "least_squares" and facet_count(p.model.m, p.model.n) > FACET_LIMIT:
        pytest.skip("free allocation with too many facets for explicit rows")
    r = get_solver("reachability").solve(p, grid=200)
    start = get_solver("reachability").profile(p, 200, error_estimate=False, scheme="constant")
    c = get_solver("collocation").solve(p, grid=200, warm_start=start)
    assert r.status == Status.OPTIMAL and r.certificate.ok, r.message
    assert c.status == Status.OPTIMAL and c.certificate.ok, c.message
    # greedy is exact where the stage polygons are monotone; rows whose a-coefficient nearly
    # vanishes at a segment midpoint break that slightly (N = 200: robot6 2.0e-6, tangent_switch
    # 5.4e-7 above the NLP optimum; N = 1000: <= 4.5e-9, tests/test_accuracy.py); collocation is
    # never above it (IPOPT's tolerance, objective scaled: ~1e-10)
    # the discrete optima (before the back-off of tot.solvers.base, which tightens each
    # solver's bounds by its own measured between-point excess, and reachability's predicted one)
    Tr, Tc = (x.extra.get("duration_before_prediction", x.extra.get("duration_before_backoff", x.duration))
              for x in (r, c))
    assert Tc <= Tr * (1 + 1e-9)
    assert Tr - Tc <= 1e-5 * Tc
    assert np.max(np.abs(r.sdot - c.sdot)) <= 1e-3 * np.max(c.sdot)


@pytest.mark.parametrize("spec", [p for p in PROBLEMS if p.stem != "plant2"], ids=lambda p: p.stem)
def test_matches_collocation_constant_scheme(spec):
    """The first-order scheme (scheme="constant") kept: the same agreement, cold start (robot6:
    4.8e-6 relative above the NLP optimum at N = 200)."""
    p = Problem.from_file(spec)
    if p.has_tendons and p.allocation != "least_squares" and facet_count(p.model.m, p.model.n) > FACET_LIMIT:
        pytest.skip("free allocation with too many facets for explicit rows")
    r = get_solver("reachability").solve(p, grid=200, scheme="constant")
    c = get_solver("collocation").solve(p, grid=200, warm_start=None, scheme="constant")
    assert r.status == Status.OPTIMAL and r.certificate.ok, r.message
    Tr, Tc = (x.extra.get("duration_before_backoff", x.duration) for x in (r, c))  # the discrete optima
    assert abs(Tr - Tc) <= 1e-5 * Tc
    assert np.max(np.abs(r.sdot - c.sdot)) <= 1e-3 * np.max(c.sdot)


def test_bang_bang_exact():
    p = Problem.from_file(ROOT / "problems" / "fig2_system1.yaml")
    T = 2 * np.sqrt((0.8660254037844386**2 / 3) * (np.pi / 2) / (0.1 * 100))
    for N in (10, 1000):
        r = get_solver("reachability").solve(p, grid=N)
        assert r.ok and abs(r.duration - T) <= 1e-9 * T


@pytest.mark.parametrize("spec,where", [("infeasible_gravity.yaml", 0.0), ("rank_drop_needed.yaml", 0.5)])
def test_infeasible(spec, where):
    r = get_solver("reachability").solve(Problem.from_file(ROOT / "tests" / "data" / spec), grid=200)
    assert r.status == Status.INFEASIBLE and abs(r.fail_s - where) <= 0.01 and "s =" in r.message


def test_unreachable_speed_at_end():
    """A required end speed above the MVC: the controllable set is empty and says where."""
    p = Problem.from_file(ROOT / "problems" / "two_link_pulley.yaml").replace(sdot_end=50.0)
    r = get_solver("reachability").solve(p, grid=200)
    assert r.status == Status.INFEASIBLE and r.fail_s is not None
