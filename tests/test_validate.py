"""Validation once (issue 23): Solver.solve, the entry point every path reaches, checks its
arguments by tot.validate; tot.solve, the commands and a sweep use the same rules."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import tot
from tot.errors import SpecError
from tot.problem import Problem
from tot.solvers.base import get_solver
from tot.validate import MAX_GRID, NO_RATE, check_grid

SYS1 = Path(__file__).resolve().parent.parent / "problems" / "fig2_system1.yaml"


@pytest.fixture(scope="module")
def fig2():
    return Problem.from_file(SYS1)


@pytest.mark.parametrize("grid", [1, 0, -5, True, 2.5, "100", None, MAX_GRID + 1])
def test_solver_solve_rejects_a_bad_grid(fig2, grid):
    with pytest.raises(SpecError, match="grid: need an integer number of segments from 2 to"):
        get_solver("reachability").solve(fig2, grid=grid)
    with pytest.raises(ValueError, match="grid"):  # tot.solve: the same rule (SpecError is a ValueError)
        tot.solve(fig2, solver="reachability", grid=grid)


def test_grid_rule_accepts_integers_of_any_kind():
    assert check_grid(2) == 2 and check_grid(np.int64(40)) == 40 and check_grid(MAX_GRID) == MAX_GRID
    with pytest.raises(SpecError, match="^--grid: "):
        check_grid(1, "--grid")


def test_solver_solve_checks_problem_and_options(fig2):
    with pytest.raises(TypeError, match="tot.Problem"):
        get_solver("reachability").solve(str(SYS1), grid=10)
    with pytest.raises(TypeError, match="unknown option 'nope'"):
        get_solver("reachability").solve(fig2, grid=10, nope=1)
    assert get_solver("reachability").solve(fig2, grid=np.int64(20)).grid == 20


def test_cli_grid_and_rate_use_the_same_rule(tmp_path, capsys):
    from tot.cli import main

    assert main(["solve", str(SYS1), "--grid", str(MAX_GRID + 1), "--no-plots", "--out", str(tmp_path / "o")]) == 2
    assert "--grid: need an integer number of segments from 2 to" in capsys.readouterr().err
    spec = tmp_path / "norate.yaml"
    spec.write_text(SYS1.read_text())
    assert main(["smooth", str(spec), "--out", str(tmp_path / "s")]) == 2
    assert NO_RATE in capsys.readouterr().err


def test_smooth_without_a_rate_bound(fig2):
    from tot.smoothing import smooth

    assert fig2.tension_rate is None and fig2.tau_rate is None
    with pytest.raises(SpecError, match="^no rate bound"):
        smooth(fig2)


def test_knots_rule(tmp_path, capsys):
    from tot.cli import main
    from tot.validate import check_knots

    assert check_knots(None) is None and check_knots(4) == 4
    for bad in (3, 0, True, 4.5):
        with pytest.raises(SpecError, match="^--knots: need at least 4"):
            check_knots(bad)
    assert main(["smooth", str(SYS1), "--knots", "3", "--tension-rate", "100", "--out", str(tmp_path / "s")]) == 2
    assert "--knots: need at least 4, got 3" in capsys.readouterr().err
