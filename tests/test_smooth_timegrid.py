"""The time-grid method certified within 0.1 % of the closed form at every R it accepts, and
a one-line refusal beyond (issue 27).

fig2_system1 (closed form: tests/test_smoothing.py), R_0 = 252.3 N/s. The default N is
PER_SWING R / R_0 (at least 100, at most MAX_INTERVALS = 800, i.e. R <= 10 R_0 = 2523 N/s).
Measured against the closed form: +0.018 % (R = 50, 200; N = 100), +0.039 % (1000, N = 318),
+0.007 % (2000, N = 635), +0.033 % (2500, N = 793); before, N = 100 gave +0.12 % at 1000,
+0.21 % at 2000 and failed its certificate at 5000.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from tot.cli import main
from tot.errors import SpecError
from tot.problem import Problem
from tot.smoothing import smooth
from tot.solvers.base import get_solver

from test_smoothing import closed_form

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


@pytest.fixture(scope="module")
def fig2():
    return Problem.from_file(PROBLEMS / "fig2_system1.yaml")


@pytest.fixture(scope="module")
def bang(fig2):
    return get_solver("reachability").solve(fig2, grid=400)


@pytest.mark.parametrize("R", [200.0, 1000.0, 2000.0])
def test_certified_within_0_1_percent(fig2, bang, R):
    r = smooth(fig2, rate=R, method="time", reference=bang)
    assert r.ok and r.certificate.ok, r.message
    T = closed_form(R)[0]
    assert T * (1 - 1e-6) <= r.duration <= T * (1 + 1e-3)  # measured <= +0.04 %


@pytest.mark.parametrize("R,knots", [(5000.0, None), (1000.0, 100)])
def test_declines_what_it_cannot_resolve(fig2, bang, R, knots):
    with pytest.raises(SpecError, match="intervals") as err:
        smooth(fig2, rate=R, method="time", knots=knots, reference=bang)
    assert "\n" not in str(err.value) and "--method spline" in str(err.value)


def test_cli_declines_in_one_line(tmp_path, capsys):
    rc = main(["smooth", str(PROBLEMS / "fig2_system1.yaml"), "--tension-rate", "5000", "--method", "time",
               "--out", str(tmp_path / "o"), "--no-plots"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "800" in err[0]
    assert not (tmp_path / "o").exists()
