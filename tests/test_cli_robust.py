"""CLI start-up, output locations and arguments (issue 10, "Environment and start-up" and
"Results that are lost or mixed"): fast --help/--version, lazy imports, --json -, -q,
outputs checked before solving, no stale files, names that cannot escape."""
from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tot.cli import COMMANDS, main

ROOT = Path(__file__).resolve().parent.parent
SYS2 = ROOT / "problems" / "fig2_system2.yaml"
HEAVY = ("numpy", "casadi", "numba", "scipy", "matplotlib", "toppra", "pydantic", "yaml", "rich")


def _py(code: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, **kw)


def _tot(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tot", *args], capture_output=True, text=True, timeout=300, **kw)


def test_parser_imports_nothing_heavy():
    """Every command module in COMMANDS registers its parser without numpy, CasADi, numba, ...;
    `tot --help` then answers in a fraction of a second (0.4 s on the 2-core CI box under load)."""
    res = _py("import sys; from tot.cli import build_parser; p = build_parser(); "
              f"print([m for m in {HEAVY!r} if m in sys.modules])")
    assert res.returncode == 0 and res.stdout.strip() == "[]", res.stdout + res.stderr
    t0 = time.perf_counter()
    res = _tot("--help")
    assert res.returncode == 0 and all(c in res.stdout for c in COMMANDS)
    assert time.perf_counter() - t0 < 3.0  # generous: the machine is shared; typically 0.2-0.5 s


def test_version(capsys):
    from tot import __version__

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"tot {__version__}"


def test_json_to_stdout_no_matplotlib_no_toppra(tmp_path):
    """`--json -` puts only the JSON on stdout (the table moves to stderr; no file named '-'), and
    the solve path with --no-plots and one solver imports neither matplotlib nor toppra."""
    code = ("import sys; from tot.cli import main; "
            f"rc = main(['solve', {str(SYS2)!r}, '--solver', 'integrator', '--grid', '40', '--no-plots', "
            f"'--out', {str(tmp_path / 'o')!r}, '--json', '-']); "
            "print('MODULES', rc, 'matplotlib' in sys.modules, 'toppra' in sys.modules, file=sys.stderr)")
    res = _py(code, cwd=tmp_path)
    assert "MODULES 0 False False" in res.stderr, res.stderr
    d = json.loads(res.stdout)  # nothing but the JSON on stdout
    assert d["results"][0]["status"] == "optimal" and not (tmp_path / "-").exists()
    assert "integrator" in res.stderr  # the table moved to stderr


def test_quiet_prints_nothing(tmp_path, capsys):
    assert main(["solve", str(SYS2), "-q", "--solver", "integrator", "--grid", "40", "--no-plots",
                 "--out", str(tmp_path / "o")]) == 0
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err == ""


@pytest.mark.parametrize("kind", ["out-is-file", "json-missing-dir", "json-is-dir", "out-under-file"])
def test_output_location_checked_before_solving(tmp_path, kind, capsys, monkeypatch):
    import tot.solvers.base as base

    monkeypatch.setattr(base.Solver, "solve", lambda *a, **k: pytest.fail("solved before checking outputs"))
    (tmp_path / "f").write_text("x")
    extra = {"out-is-file": ["--out", str(tmp_path / "f")],
             "json-missing-dir": ["--json", str(tmp_path / "no" / "s.json")],
             "json-is-dir": ["--json", str(tmp_path)],
             "out-under-file": ["--out", str(tmp_path / "f" / "o")]}[kind]
    args = ["solve", str(SYS2), "--solver", "integrator", "--grid", "40", "--no-plots"]
    if "--out" not in extra:
        args += ["--out", str(tmp_path / "o")]
    assert main(args + extra) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tot: error: --") and "Traceback" not in err


def test_rerun_leaves_no_stale_files(tmp_path):
    out = tmp_path / "o"
    common = [str(SYS2), "--grid", "40", "--no-plots", "--out", str(out), "-q"]
    assert main(["solve", *common, "--solver", "integrator"]) == 0
    assert (out / "samples_integrator.npz").exists()
    assert main(["solve", *common, "--solver", "reachability"]) == 0
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert names == ["samples_reachability.npz", "spec.yaml", "summary.json"]
    assert [p.name for p in tmp_path.iterdir()] == ["o"]  # no temporary directories left


def test_spec_name_cannot_escape(tmp_path, monkeypatch):
    d = yaml.safe_load(SYS2.read_text())
    d["name"] = "../../escaped_dir"
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    (work / "s.yaml").write_text(yaml.safe_dump(d))
    monkeypatch.chdir(work)
    # issue 29: a name is at most 64 characters of [A-Za-z0-9_.-], checked at validation
    assert main(["solve", "s.yaml", "-q", "--solver", "integrator", "--grid", "40", "--no-plots"]) == 2
    assert not (work / "tot_out").exists() and not (tmp_path / "escaped_dir").exists()


@pytest.mark.parametrize("theta, rc", [("0,0.5", 0), ("0,1e9", 2), ("5,x", 2), ("10,5", 2)])
def test_saturation_theta(tmp_path, theta, rc, capsys):
    t0 = time.perf_counter()
    assert main(["saturation", str(SYS2), "-q", "--theta", theta, "--points", "5", "--out", str(tmp_path / "o")]) == rc
    if rc == 2:
        assert time.perf_counter() - t0 < 5  # checked before any work (was a MemoryError after 45 s)
        assert capsys.readouterr().err.startswith("tot: error: --theta")


def test_every_spec_error_listed(tmp_path, capsys):
    d = yaml.safe_load(SYS2.read_text())
    d["gravity"] = [0, "x", 0]
    d["margin"] = 5
    d["colour"] = "red"
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    assert main(["model", str(f)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 3 and all(ln.startswith("tot: error: ") for ln in lines)
    assert {ln.split(": ")[3] for ln in lines} == {"gravity.1", "margin", "colour"}


def test_internal_error_is_one_line(monkeypatch, capsys):
    import tot.commands.model as model_cmd

    def boom(args):
        raise IndexError("list index out of range")

    monkeypatch.setattr(model_cmd, "run", boom)
    assert main(["model"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: IndexError" in err and "Traceback" not in err


def test_clamped_two_point_spline_no_traceback(tmp_path):
    """q' = 0 at both ends (two-point clamped spline): rejected or failed in one line per
    message, never a traceback (the path rule itself belongs to Problem, branch certify)."""
    d = yaml.safe_load(SYS2.read_text())
    d["path"] = {"type": "waypoints", "q": [[0.5], [1.5]], "bc": "clamped"}
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(d))
    res = _tot("solve", str(f), "--solver", "integrator", "--grid", "40", "--no-plots", "--out", str(tmp_path / "o"))
    assert res.returncode in (1, 2) and "Traceback" not in res.stderr + res.stdout
    assert all(ln.startswith(("tot", "integrator", "compiling tot's numba")) for ln in res.stderr.splitlines()), res.stderr


def test_numba_cache_dir_for_read_only_install(tmp_path):
    from tot import _numba_cache_dir

    ro_pkg = "/proc/self"  # not writable, even for root
    assert _numba_cache_dir(ro_pkg, {"NUMBA_CACHE_DIR": "/x"}) is None
    assert _numba_cache_dir(str(tmp_path), {}) is None  # a writable install: numba's default
    got = _numba_cache_dir(ro_pkg, {"XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert got == str(tmp_path / "cache" / "tot" / "numba") and os.path.isdir(got)
    (tmp_path / "file").write_text("x")
    got = _numba_cache_dir(ro_pkg, {"XDG_CACHE_HOME": str(tmp_path / "file" / "cache")})
    assert got is not None and "tot-numba-" in got and os.access(got, os.W_OK)  # no caching kept


def test_read_only_install_runs(tmp_path):
    """No writable package dir (os.access says so) and no writable home: tot picks a temporary
    numba cache and its compiled modules import (they died with 'cannot cache function')."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA")}
    (tmp_path / "file").write_text("not a directory")
    env.update(HOME=str(tmp_path / "file"), XDG_CACHE_HOME=str(tmp_path / "file"))
    code = ("import os; os.access = lambda *a, **k: False\n"
            "import tot, tot.allocation._simplex, tot.solvers.reachability\n"
            "print(os.environ['NUMBA_CACHE_DIR'])")
    res = _py(code, env=env, cwd=tmp_path)
    assert res.returncode == 0 and "tot-numba-" in res.stdout, res.stderr


def test_table_units_and_markup_in_names(tmp_path, capsys, monkeypatch):
    """Column units survive rich (it took "[s]" for a style tag); a spec name that looks like
    rich markup is printed as text, not parsed (a "[/x]" raised MarkupError). (COLUMNS=200: at
    80 the headers stack "duration" over "[s]", tests/test_cli_tables.py.)"""
    monkeypatch.setenv("COLUMNS", "200")
    d = yaml.safe_load(SYS2.read_text())
    d["name"] = "[/x] [bold]odd"  # issue 29: refused at validation (names reach file names)
    f = tmp_path / "odd.yaml"
    f.write_text(yaml.safe_dump(d))
    assert main(["solve", str(f), "--solver", "integrator", "--grid", "40", "--no-plots",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "name: a name is 1 to 64 characters" in err and "[/x] [bold]odd" in err
    d["name"] = "odd_name"
    f.write_text(yaml.safe_dump(d))
    assert main(["solve", str(f), "--solver", "integrator", "--grid", "40", "--no-plots",
                 "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "duration [s]" in out and "solve [s]" in out and "violation [N]" in out and "odd_name" in out


def test_cli_choices_match_the_library():
    from tot.commands.solve import ALLOCATION_CHOICES, SOLVER_CHOICES
    from tot.solvers.base import solver_names
    from tot.spec import ALLOCATIONS

    assert ALLOCATION_CHOICES == ALLOCATIONS
    assert list(SOLVER_CHOICES) == [*solver_names(), "all"]


def test_numba_first_compile_is_announced(capsys):
    """The note comes from numba's compile event: a tot kernel compiled now is announced (once);
    a kernel outside tot is not."""
    import numba
    import numpy as np

    from tot.commands import ui

    def other(x):
        return x + 1.0

    def kernel(x):
        return x * 2.0

    kernel.__module__ = "tot._fake_kernels"  # a tot kernel with no cache: compiled on first call
    ui.configure(quiet=False)
    ui._state["numba_said"] = False  # an earlier test in this process may have said it already
    ui.numba_notice()
    numba.njit(other)(np.ones(2))
    assert "compiling tot's numba kernels" not in capsys.readouterr().err
    numba.njit(kernel)(np.ones(2))
    numba.njit(kernel)(np.ones(3, dtype=np.int64))  # another compile: no second note
    assert capsys.readouterr().err.count("compiling tot's numba kernels") == 1


def test_numba_note_only_when_compiling(tmp_path):
    """A warm run (kernels in numba's on-disk cache) prints no compile note; the first run of a
    fresh cache directory does (the old check flagged kernels the command never calls)."""
    cache = tmp_path / "nb"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    args = ("solve", str(SYS2), "--solver", "reachability", "--grid", "20", "--no-plots")
    first = _tot(*args, "--out", str(tmp_path / "o1"), env=env)
    second = _tot(*args, "--out", str(tmp_path / "o2"), env=env)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert "compiling tot's numba kernels" in first.stderr
    assert "compiling tot's numba kernels" not in second.stderr, second.stderr
