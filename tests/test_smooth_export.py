"""A smooth result's trajectory() and exports evaluate its own representation (issue 27).

Oracle: finite differences of the exported tensions on uniform grids (1 ms down to 10 us) stay
within 1 % of R (measured: <= 1 + 1e-6 on both methods), the end tensions are the static 50/50 N
of fig2_system1, and at the result's samples the trajectory reproduces them. Before, the export
re-interpolated with constant acceleration per segment: rates up to 40 R in a 0.1 ms CSV.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tot.cli import main
from tot.problem import Problem
from tot.smoothing import smooth
from tot.solvers.base import get_solver
from tot.trajectory import read_json

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
R = 1000.0


@pytest.fixture(scope="module")
def fig2():
    return Problem.from_file(PROBLEMS / "fig2_system1.yaml")


@pytest.fixture(scope="module", params=["spline", "time"])
def result(request, fig2):
    bang = get_solver("reachability").solve(fig2, grid=400)
    r = smooth(fig2, rate=R, method=request.param, reference=bang)
    assert r.certificate.ok
    return r


@pytest.mark.parametrize("dt", [1e-3, 1e-4, 1e-5])
def test_export_rates_within_one_percent_of_R(fig2, result, dt):
    S = result.trajectory(fig2).resample(dt=dt)
    fd = np.diff(S.tensions, axis=0) / np.diff(S.t)[:, None]
    assert np.max(np.abs(fd)) <= 1.01 * R  # measured <= (1 + 1e-6) R
    lo, hi = fig2.tension_box()
    assert np.all(S.tensions <= hi + 1e-6 * 100) and np.all(S.tensions >= lo - 1e-6 * 100)
    assert S.meta["representation"] in ("SplineMotion", "TimeGridMotion")


def test_static_end_tensions_and_samples_reproduced(fig2, result):
    tr = result.trajectory(fig2)
    ends = tr(np.array([0.0, result.duration])).tensions
    assert np.allclose(ends, 50.0, atol=1e-9, rtol=0)
    at_nodes = tr(result.time)
    assert np.max(np.abs(at_nodes.s - result.s)) < 1e-12
    assert np.max(np.abs(at_nodes.tensions - result.tensions)) < 1e-9


def test_cli_smooth_export_json(tmp_path):
    out = tmp_path / "o"
    rc = main(["smooth", str(PROBLEMS / "fig2_system1.yaml"), "--tension-rate", "1000", "--knots", "20",
               "--export", "json", "--dt", "1e-4", "--out", str(out), "--no-plots"])
    assert rc == 0
    data, units = read_json(out / "trajectory_smooth-spline.json")
    assert units["tension:t1"] == "N"
    for k in ("tension:t1", "tension:t2"):
        assert data[k][0] == pytest.approx(50.0, abs=1e-9) and data[k][-1] == pytest.approx(50.0, abs=1e-9)
        assert np.max(np.abs(np.diff(data[k]) / np.diff(data["t"]))) <= 1.01 * R


def test_cli_dt_without_export_is_one_line_error(capsys):
    assert main(["smooth", str(PROBLEMS / "fig2_system1.yaml"), "--tension-rate", "1000", "--dt", "1e-3"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--dt" in err[0]
