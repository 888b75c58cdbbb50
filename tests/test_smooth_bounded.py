"""Every IPOPT call of tot.smoothing ends within MAX_WALL_S (issue 29: `tot smooth
problems/plant1.yaml --tension-rate 1000 --knots 6` was reported to run past 10 min; on this
code it finished in 11-24 s native, 112 s with NUMBA_CPU_NAME=generic, loaded 2-core box).
A solve that hits the limit fails with one line: IPOPT's reason, the worst tendon and s."""
from __future__ import annotations

from pathlib import Path

import tot.smoothing.common as common
from tot.problem import Problem
from tot.result import Status
from tot.smoothing import smooth

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def test_wall_time_limit_fails_in_one_line(monkeypatch):
    assert common.IPOPT_OPTIONS["ipopt.max_wall_time"] == common.MAX_WALL_S
    monkeypatch.setitem(common.IPOPT_OPTIONS, "ipopt.max_wall_time", 1e-3)
    p = Problem.from_file(PROBLEMS / "fig2_system1.yaml")
    for method in ("spline", "time"):
        r = smooth(p, rate=1000.0, knots=12 if method == "spline" else None, method=method)
        assert r.status == Status.FAILED
        assert "WallTime" in r.message and "near s =" in r.message and "\n" not in r.message
