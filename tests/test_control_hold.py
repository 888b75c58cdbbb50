"""Sampled-data tracking (issue 27): over each control period the hold applies what the plan
means there (its exact average), not its value at the period's start.

Oracle: the exact model (P = 0, D = 0, ideal tendons) at 1 kHz must reproduce the bang-bang plan
of the two-link arm; measured max |z| = 2.4e-6 rad with the average (test: 1e-5, 4x margin),
4.3e-4 rad with the plan sampled at t_k (the former hold).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tot.cli import main
from tot.control import simulate
from tot.control.simulate import held_plan, planned_tensions
from tot.control.reference import Reference
from tot.problem import Problem
from tot.solvers.base import get_solver

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


@pytest.fixture(scope="module")
def two_link():
    return Problem.from_file(PROBLEMS / "two_link_pulley.yaml")


@pytest.fixture(scope="module")
def bang(two_link):
    return get_solver("reachability").solve(two_link, grid=1000)


def test_exact_model_at_1kHz_tracks_to_1e_5_rad(two_link, bang):
    avg = simulate(two_link, bang, controller="robust", rate=1000.0)
    assert avg.stats["max_tracking_error"] < 1e-5
    assert avg.stats["hold"].startswith("plan average")
    sampled = simulate(two_link, bang, controller="robust", rate=1000.0, hold="sample")
    assert sampled.stats["max_tracking_error"] > 30 * avg.stats["max_tracking_error"]
    assert sampled.stats["hold"] == "sample"


def test_held_plan_is_the_exact_average(two_link, bang):
    """Against scipy's adaptive quadrature (QUADPACK, told where the plan jumps)."""
    from scipy.integrate import quad

    ref = Reference(bang)
    times = np.arange(0, 6) * 0.05
    got = held_plan(two_link, ref, times, "least_squares")
    for k in (0, 2, 4):
        a, b = times[k], times[k + 1]
        nodes = ref.time[(ref.time > a) & (ref.time < b)]
        f = lambda t: planned_tensions(two_link, ref, np.array([t]), "least_squares")[0, 0]  # noqa: E731
        want = quad(f, a, b, points=nodes, limit=4 * len(nodes) + 50, epsabs=1e-10)[0] / (b - a)
        assert got[k, 0] == pytest.approx(want, abs=1e-7)
    T_a = 0.01
    lag = held_plan(two_link, ref, times, "least_squares", T_a)
    ends = planned_tensions(two_link, ref, np.r_[times[:-1] + 1e-12, times[1:] - 1e-12], "least_squares")
    assert np.allclose(lag - got, T_a * (ends[5:] - ends[:5]) / 0.05, atol=1e-6)


def test_cli_json_says_what_was_held(tmp_path):
    out = tmp_path / "s.json"
    assert main(["simulate", "--grid", "100", "--t-end", "0.1", "--no-plots", "--out", str(tmp_path),
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["hold"].startswith("plan average") and data["config"]["hold_mode"] == "average"
