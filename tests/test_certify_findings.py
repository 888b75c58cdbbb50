"""Issue 10, wrong answers and diagnosis: each finding as a small hostile problem built here.

Rule: ``optimal`` only with a finite duration and a passing certificate; NaN anywhere fails the
certificate; paths that are not finite or stop are rejected before solving with the s; one
feasibility pre-check names the first infeasible s for every solver.
"""
from __future__ import annotations

import copy
import dataclasses
import json

import numpy as np
import pytest
import yaml

from tot.certify import certify, finish
from tot.cli import main
from tot.errors import SpecError
from tot.path import ExpressionPath
from tot.problem import Problem
from tot.result import Status
from tot.solvers.base import Profile, get_solver, solver_names
from tot.spec import parse_spec

N = 50
SOLVERS = solver_names()

PULLEY = {"name": "pulley_link", "gravity": [0, 0, 0],
          "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True,
                      "bars": [{"name": "link", "length": 0.8660254037844386, "mass": 1.0}]}],
          "tendon_defaults": {"f_y": 100},
          "tendons": [{"name": "t1", "pulleys": [{"joint": "arm.link", "radius": 0.1}]},
                      {"name": "t2", "pulleys": [{"joint": "arm.link", "radius": -0.1}]}],
          "path": {"type": "expression", "q": ["pi/6 + (pi/2) * s"]}}

ANCHORED = {**copy.deepcopy(PULLEY), "name": "anchored_link",
            "anchors": [{"name": "left", "position": [-0.5, 0, 0]}, {"name": "right", "position": [0.5, 0, 0]}],
            "tendons": [{"name": "t1", "nodes": ["left", "arm.link.tip"]},
                        {"name": "t2", "nodes": ["right", "arm.link.tip"]}]}


def spec(base=PULLEY, **changes) -> dict:
    d = copy.deepcopy(base)
    for key, val in changes.items():
        d[key] = val
    return d


def problem(d: dict) -> Problem:
    return Problem.from_spec(parse_spec(d))


def solve_all(p: Problem):
    return {name: get_solver(name).solve(p, grid=N) for name in SOLVERS}


def assert_never_uncertified_optimal(results):
    for name, r in results.items():
        if r.status == Status.OPTIMAL:
            assert r.certificate.ok and np.isfinite(r.duration), (name, r.message)


# -- wrong answers reported as optimal and certified ------------------------------------------------
def test_same_wound_pulleys_infeasible_for_every_solver():
    d = spec()
    d["tendons"][1]["pulleys"][0]["radius"] = 0.1  # both wound the same way: no deceleration
    res = solve_all(problem(d))
    for name, r in res.items():
        assert r.status == Status.INFEASIBLE, (name, r.status, r.message)
        assert r.fail_s == 1.0 and "cannot come to rest at s = 1" in r.message, (name, r.message)
        assert "t1, t2 at the lower bound" in r.message


def test_reversed_pulleys_cannot_start():
    d = spec()
    d["tendons"][0]["pulleys"][0]["radius"] = -0.1  # both pull backwards: no acceleration from rest
    r = get_solver("reachability").solve(problem(d), grid=N)
    assert r.status == Status.INFEASIBLE and r.fail_s == 0.0 and "cannot start from rest" in r.message


@pytest.mark.parametrize("expr, where", [("0.1/(s - 0.5)", 0.5), ("0.1/(s - 0.50001)", 0.5),
                                         ("sqrt(s - 0.25)", 0.0), ("tan(3*s)", np.pi / 6)])
def test_path_through_a_pole_rejected_with_its_s(expr, where):
    d = spec(path={"type": "expression", "q": [expr]})
    with pytest.raises(SpecError) as err:
        problem(d)
    msg = str(err.value)
    assert msg.startswith("path: ") and "\n" not in msg
    s_named = float(msg.split("s = ")[1].split()[0].rstrip(":,")) if "s = " in msg else float(
        msg.split("s in [")[1].split(",")[0])
    assert abs(s_named - where) < 2e-3, msg


def test_two_point_clamped_spline_solved_by_every_solver(tmp_path):
    """Once refused (issue 29): q' = 0 at both ends is a rest end, sdot free there (as toppra);
    the oracles are in tests/test_rest_ends.py."""
    d = spec(path={"type": "waypoints", "q": [[0.5], [1.5]], "bc": "clamped"})
    problem(d)
    f = tmp_path / "clamped.yaml"
    f.write_text(yaml.safe_dump(d))
    for solver in ("reachability", "collocation"):
        assert main(["solve", str(f), "--solver", solver, "--grid", "200", "--out", str(tmp_path / solver), "--no-plots"]) == 0
    # the integrator's curves out of this rest end are stiff: bounded work, one line naming the others
    r = get_solver("integrator").solve(problem(d), grid=200)
    assert r.status == Status.FAILED and "\n" not in r.message and "reachability" in r.message, r.message


@pytest.mark.parametrize("expr, where", [("(s - 0.3)**2 + s", None), ("(s - 0.3)**2", 0.3),
                                         ("(s - 0.30001)**3", 0.30001), ("0.7", 0.0)])
def test_path_that_stops_rejected(expr, where):
    d = spec(path={"type": "expression", "q": [expr]})
    if where is None:
        problem(d)  # q' = 2 (s - 0.3) + 1 > 0: fine
        return
    with pytest.raises(SpecError, match=r"q'|does not move"):
        problem(d)


def test_nan_fails_the_certificate():
    p = problem(spec())
    bad = dataclasses.replace(p, path=ExpressionPath(["pi/6 + sqrt(s - 0.5)"]))  # NaN for s < 0.5, past the check
    s = np.linspace(0, 1, 11)
    b = np.r_[0.0, np.full(9, 1.0), 0.0]
    cert = certify(bad, s, np.diff(b) / (2 * np.diff(s)), b)
    assert not cert.ok and cert.max_violation == np.inf
    res = finish(bad, "test", 10, Profile(s, b), 0.0)
    assert res.status != Status.OPTIMAL and not res.certificate.ok
    cert = certify(p, s, np.full(10, np.nan), b)
    assert not cert.ok


def test_optimal_needs_finite_duration_and_passing_certificate():
    p = problem(spec())
    s = np.linspace(0, 1, 11)
    never = finish(p, "test", 10, Profile(s, np.zeros(11)), 0.0)  # sdot = 0 throughout
    assert never.status == Status.FAILED and "not finite" in never.message and never.fail_s == 0.0
    fast = finish(p, "test", 10, Profile(s, np.r_[0.0, np.full(9, 1e6), 0.0]), 0.0)
    assert fast.status == Status.FAILED and "certificate failed" in fast.message and not fast.ok


def test_sdot_end_unreachable_infeasible_at_the_end():
    res = solve_all(problem(spec(sdot_end=1e6)))
    for name, r in res.items():
        assert r.status == Status.INFEASIBLE, (name, r.message)
        assert r.fail_s == 1.0 and "sdot_end = 1e+06 cannot be reached" in r.message, (name, r.message)


@pytest.mark.parametrize("expr, cross", [("pi/2 + pi * s", 0.5), ("pi/2 + 1.0003 * pi * s", 0.5 / 1.0003)])
def test_G_vanishing_on_the_path_coasted_through(expr, cross):
    """The link passes theta = pi between the anchors (both tendons along the bar: G = 0), on a
    grid point and between grid points. No gravity: the path needs no force there (a = 0), so it
    is feasible (issue 30, tests/test_rank_drop.py): every solver solves it and they agree. The
    grid solvers get the rank drop as a node (tot.constraints.discretization.grid_nodes; without
    it the second case needed 58,875 N between the nodes), the integrator pins its limit rows
    there. Margins measured (N = 50): certificate ratio integrator <= 0.045, reachability
    3e-8, collocation 4.9e-6, toppra 3.6e-10; the integrator (the continuous optimum) 1.2e-4
    below the second-order grid solvers' discrete optimum in both cases."""
    from tot.feasibility import rank_drops

    p = problem(spec(ANCHORED, path={"type": "expression", "q": [expr]}))
    assert len(rank_drops(p)) == 1 and abs(rank_drops(p)[0] - cross) < 1e-15  # found between grid points too
    res = solve_all(p)
    assert_never_uncertified_optimal(res)
    for name in SOLVERS:
        assert res[name].status == Status.OPTIMAL and res[name].certificate.ok, (name, res[name].message)
        assert res[name].certificate.violation_ratio <= 0.2, (name, res[name].certificate)
        assert np.min(np.abs(res[name].s - rank_drops(p)[0])) == 0.0, name  # a node at the rank drop
    T = res["reachability"].duration
    assert abs(res["collocation"].duration - T) <= 1e-6 * T
    assert abs(res["toppra"].duration - T) <= 1e-2 * T  # first order at N = 50: 4.8e-3 measured
    assert 0 < T - res["integrator"].duration <= 3e-4 * T  # second order at N = 50: 1.2e-4 measured


# -- diagnosis that names the cause -------------------------------------------------------------------
GRAVITY = dict(gravity=[0, -9.81, 0])


def test_cannot_hold_at_start_named_with_S_and_tendon():
    d = spec(tendon_defaults={"f_y": 1.0}, path={"type": "expression", "q": ["-0.5 + s"]}, **GRAVITY)
    res = solve_all(problem(d))
    for name, r in res.items():
        assert r.status == Status.INFEASIBLE and r.fail_s == 0.0, (name, r.fail_s, r.message)
        assert "cannot start from rest at s = 0" in r.message
        assert "S = 37.28 (> delta = 1, tendon t1)" in r.message, r.message


def test_gravity_wins_mid_path_same_first_s_for_every_solver():
    d = spec(tendon_defaults={"f_y": 20.0}, path={"type": "expression", "q": ["-pi/2 + 2*pi/3*s"]}, **GRAVITY)
    res = solve_all(problem(d))
    fail = {name: r.fail_s for name, r in res.items()}
    for name, r in res.items():
        assert r.status == Status.INFEASIBLE, (name, r.message)
        assert "cannot hold the path at rest from s = 0.235" in r.message, r.message
    assert max(fail.values()) - min(fail.values()) <= 2.5 / N, fail  # the stall point, within the grid
    assert all(0.4 < x < 0.5 for x in fail.values()), fail


def test_precheck_passes_shipped_problems(problems_dir):
    from tot.feasibility import precheck

    for f in sorted(problems_dir.glob("*.yaml")):
        if f.stem == "plant2":  # the slowest; solved (so pre-checked) in test_plants
            continue
        p = Problem.from_file(f)
        if p.path is not None:
            precheck(p)


def test_ipopt_iteration_cap_has_a_clear_message():
    r = get_solver("collocation").solve(problem(spec()), grid=N, warm_start=None, max_iter=3)
    assert r.status == Status.FAILED
    assert "iteration cap (3 iterations)" in r.message and "reachability" in r.message


def test_solver_messages_go_to_stderr(tmp_path, capsys):
    d = spec(sdot_end=1e6)
    f = tmp_path / "fast_end.yaml"
    f.write_text(yaml.safe_dump(d))
    out = tmp_path / "s.json"
    rc = main(["solve", str(f), "--solver", "reachability", "--grid", "20", "--out", str(tmp_path / "o"),
               "--no-plots", "--json", str(out)])
    cap = capsys.readouterr()
    assert rc == 1
    assert "reachability: infeasible" in cap.err and "cannot be reached" in cap.err
    assert "cannot be reached" not in cap.out
    (r,) = json.loads(out.read_text())["results"]
    assert r["status"] == "infeasible" and r["fail_s"] == 1.0
