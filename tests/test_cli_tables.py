"""The CLI's tables and statuses (issue 26): tables fit the width (COLUMNS, the terminal, 80 when
piped) and never cut a duration or a name; units on every numeric column; the solver's own
verdict beside its certificate; messages without "s = None" or a zero violation; an
infeasibility found by the pre-check printed once."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tot.cli import main
from tot.commands import ui
from tot.result import Certificate, Result, Status

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parent.parent


def rows_of(text: str) -> dict[str, list[str]]:
    """Data rows of a rich table: first cell -> cells (continuation lines, first cell empty, skipped)."""
    rows = {}
    for line in text.splitlines():
        if line.startswith("│"):
            cells = [c.strip() for c in line.strip("│").split("│")]
            if cells[0]:
                rows[cells[0]] = cells
    return rows


def header_of(text: str) -> str:
    return " ".join(ln for ln in text.splitlines() if ln.startswith("┃"))


def check_solve_table(text: str, summary: dict, width: int) -> None:
    assert "…" not in text
    table = [ln for ln in text.splitlines() if not ln.startswith("results in ")]  # a path: never wrapped
    assert max(len(ln) for ln in table) <= width, text
    rows = rows_of(text)
    for r in summary["results"]:
        # keys added beside the existing ones (never renamed or dropped)
        assert {"status", "duration", "certificate", "message", "fail_s"} <= set(r)
        assert r["verdict"] in ("certified", "uncertified", "infeasible", "failed")
        assert r["certified"] == (r["verdict"] == "certified") and r["certificate"]["ok"] >= r["certified"]
        cells = rows[r["solver"]]  # the whole solver name is a cell
        if r["duration"] is not None and math.isfinite(r["duration"]):
            # the whole duration (7 significant digits) of summary.json, as one cell
            assert f"{r['duration']:.7g}" in cells, (r["solver"], cells)
    assert summary["results"][0]["allocation"] in text  # the allocation, whole (title when shared)


@pytest.mark.parametrize("columns", [80, 120])
def test_solve_table_fits_columns(columns, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", str(columns))
    js = tmp_path / "s.json"
    rc = main(["solve", "--grid", "100", "--no-plots", "--out", str(tmp_path / "o"), "--json", str(js)])
    out = capsys.readouterr().out
    summary = json.loads(js.read_text())
    assert rc == 0
    check_solve_table(out, summary, columns)
    if columns >= 120:  # everything fits: nothing left out, relative difference shown
        assert "left out" not in out and "rel. diff" in header_of(out)
    else:
        assert "left out at 80 columns" in out


def test_solve_table_piped_is_80_wide(tmp_path):
    """A pipe, no COLUMNS: 80 wide (it was a fixed 150), durations and names whole."""
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    js = tmp_path / "s.json"
    proc = subprocess.run([sys.executable, "-m", "tot", "solve", "--grid", "100", "--no-plots",
                           "--out", str(tmp_path / "o"), "--json", str(js)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr
    check_solve_table(proc.stdout, json.loads(js.read_text()), 80)
    assert max(len(ln) for ln in proc.stdout.splitlines()) > 60  # uses the width, not a narrow default


def test_console_width(monkeypatch):
    monkeypatch.setenv("COLUMNS", "97")
    ui.configure()
    assert ui.console().width == 97
    monkeypatch.delenv("COLUMNS")
    ui.configure()
    assert ui.console().width == 80  # pytest's stdout is not a terminal
    ui.configure()


def test_fit_table_stacks_then_drops():
    cols = [ui.Col("solver", right=False), ui.Col("duration", "s"), ui.Col("extra", "N", drop=1)]
    rows = [["reachability", "0.5641695", "1.0e-06"]]
    _, dropped = ui.fit_table("t", cols, rows, width=200)
    assert dropped == []
    _, dropped = ui.fit_table("t", cols, rows, width=40)  # stacked headers fit (12 + 9 + 7 + 10)
    assert dropped == []
    _, dropped = ui.fit_table("t", cols, rows, width=30)
    assert dropped == ["extra [N]"]


# ----------------------------------------------------------------------------- statuses

def _uncertified(**cert) -> Result:
    c = Certificate(samples=300, ok=False, **cert)
    return Result("toppra", "least_squares", 100, Status.FAILED, duration=0.5649754, solve_time_s=1.0,
                  message="certificate failed: tension violation 0 N at s = None", certificate=c,
                  extra={"certificate_failed": True, "external": True})


def test_uncertified_reference_keeps_its_duration():
    from tot.commands.common import problem_line, status_keys
    from tot.commands.solve import _table

    ok = Result("reachability", "least_squares", 100, Status.OPTIMAL, duration=0.5643419, solve_time_s=0.1,
                certificate=Certificate(samples=300, ok=True, max_violation=0.0, max_violation_rel=0.0))
    bad = _uncertified(max_violation=1.11e-4, max_violation_rel=1.11e-6, worst_s=0.8115000000000001,
                       worst_tendon="t1")
    title, cols, rows = _table([ok, bad], "p")
    heads = [c.header(False) for c in cols]
    row = dict(zip(heads, rows[1]))
    assert row["status"] == "optimal" and row["certified"] == "uncertified" and row["duration [s]"] == "0.5649754"
    assert row["violation [f_y]"] == "1.11e-06"
    assert dict(zip(heads, rows[0]))["certified"] == "yes"
    assert status_keys(bad) == {"solver_status": "optimal", "certified": False, "verdict": "uncertified"}
    line = problem_line(bad)
    assert "uncertified" in line and "0.5649754" in line and "s = 0.8115," in line and "t1" in line
    assert "1.1e-06 f_y" in line and "None" not in line


def test_no_tendons_limit_failure_names_the_limit():
    """robot6 (no tendons): its limit excess, not "tension violation 0 N at s = None"."""
    from tot.commands.common import problem_line

    line = problem_line(_uncertified(max_violation=0.0, max_violation_rel=0.0, limit_violation=6.08e-5,
                                     boundary_error=0.0))
    assert "limit exceeded by 6.08e-05" in line
    assert "None" not in line and " 0 N" not in line and "tension" not in line


def test_units_on_every_header():
    from tot.commands.simulate import TABLE_KEYS
    from tot.commands._smooth import _table as smooth_table
    from tot.commands.solve import _table as solve_table

    ok = Result("reachability", "free", 100, Status.OPTIMAL, duration=1.0, solve_time_s=0.1,
                certificate=Certificate(samples=3, ok=True, max_violation=0.0, max_violation_rel=0.0))
    text_cols = {"solver", "status", "certified", "controller", "allocator", "allocation"}
    _, cols, _ = solve_table([ok], "t")
    _, cols2, _ = smooth_table([(100.0, ok)], ok, "t")
    for c in [*cols, *cols2]:
        assert c.name in text_cols or c.unit, c
    assert all(unit for _, unit, _, _, _ in TABLE_KEYS)


def test_precheck_infeasibility_printed_once(tmp_path, capsys):
    rc = main(["solve", str(DATA / "infeasible_gravity.yaml"), "--grid", "100", "--no-plots",
               "--out", str(tmp_path / "o")])
    cap = capsys.readouterr()
    assert rc == 1
    assert cap.err.count("cannot start from rest") == 1, cap.err
    assert "pre-check" in cap.err
    rows = rows_of(cap.out)
    assert {r[1] for r in rows.values()} == {"infeasible"} and len(rows) >= 2
