"""Actuator lag handled (issue 27): the smooth reference planned in the box shrunk by T_a R
(``lag_margin``) keeps the fed-forward lag inverse u = t + T_a tdot inside the spec's box.

Two-link arm, R = 1000 N/s, 1 kHz, robust law. Measured (docs/feedback.md): exact plant, 20 ms
tendons: max |z| 9.9e-7 rad with no clipped step (planned in the spec's box: 5.4e-4 rad, 66
clipped); P = D = 2 %, seed 0, 20 ms: smooth 6.4e-4 rad against 4.8e-3 for the bang-bang
reference slowed to the same duration (7.5x; the issue asks 3x).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from tot.control import simulate
from tot.control.reference import lag_margin, slowed
from tot.errors import TotError
from tot.problem import Problem
from tot.solvers.base import get_solver

smoothing = pytest.importorskip("tot.smoothing")
PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
R, T_A = 1000.0, 0.020


@pytest.fixture(scope="module")
def two_link():
    return Problem.from_file(PROBLEMS / "two_link_pulley.yaml")


@pytest.fixture(scope="module")
def plans(two_link):
    lagged = two_link.replace(margin=lag_margin(two_link, T_A, R))
    sm = smoothing.smooth(lagged, rate=R, reference=get_solver("reachability").solve(lagged, grid=1000))
    assert sm.ok, sm.message
    return sm, slowed(get_solver("reachability").solve(two_link, grid=1000), sm.duration)


def test_lag_margin_is_the_box_shrunk_by_Ta_R(two_link):
    # box 5..95 N (f_y = 100, margin 0.9): half-width 45 N, less T_a R = 20 N: 25 N, margin 0.5
    assert lag_margin(two_link, T_A, R) == pytest.approx(0.5)
    lo, hi = two_link.replace(margin=lag_margin(two_link, T_A, R)).tension_box()
    assert lo == pytest.approx([25.0] * 4) and hi == pytest.approx([75.0] * 4)
    with pytest.raises(TotError, match="headroom"):
        lag_margin(two_link, 0.05, R)  # 50 N > 45 N


def test_exact_plant_with_lag_tracks_without_clipping(two_link, plans):
    s = simulate(two_link, plans[0], controller="robust", T_a=T_A).stats
    assert s["clipped_steps"] == 0 and s["max_tracking_error"] < 1e-5  # measured 0, 9.9e-7


def test_smooth_beats_equal_duration_bang_bang_3x(two_link, plans):
    sm, slow = plans
    kw = dict(controller="robust", uncertainty=0.02, disturbance=0.02, T_a=T_A, seed=0)
    a = simulate(two_link, sm, **kw).stats
    b = min(simulate(two_link, slow, **kw).stats["max_tracking_error"],
            simulate(two_link, slow, lag_feedforward=False, **kw).stats["max_tracking_error"])
    assert a["clipped_steps"] == 0
    assert b > 3 * a["max_tracking_error"]  # measured 7.5x


def test_cli_plans_the_smooth_reference_with_lag_headroom(tmp_path):
    import json

    from tot.cli import main

    args = ["simulate", "--reference", "smooth", "--tension-rate", "1000", "--tendon-lag", "0.02",
            "--no-plots", "--t-end", "0.2"]
    assert main([*args, "--out", str(tmp_path / "a"), "--json", str(tmp_path / "a.json")]) == 0
    cfg = json.loads((tmp_path / "a.json").read_text())["config"]
    assert cfg["lag_headroom"] is True and cfg["plan_margin"] == pytest.approx(0.5)
    assert main([*args, "--tendon-lag", "0.05", "--out", str(tmp_path / "b")]) == 1  # needs 50 N > 45 N: TotError
    assert not (tmp_path / "b").exists()
