"""The ``tot`` process as a whole: its exit code and output (tot.cli.process) and which modules a
kinematic-limits reachability solve loads."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROBOT6 = ROOT / "problems" / "robot6_vel_acc.yaml"

def _run(code: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=cwd)


def test_process_exit_code_and_output(tmp_path):
    """The console script's entry: main()'s exit code, the JSON on stdout, the files written; a
    bad spec exits 2 with one line."""
    out = tmp_path / "o"
    code = (f"import sys\nsys.argv = ['tot', 'solve', {str(ROBOT6)!r}, '--solver', 'reachability', '--grid', '50', "
            f"'--no-plots', '--out', {str(out)!r}, '--json', '-']\n"
            "from tot.cli import process\nprocess()\nprint('NOT REACHED')\n")
    res = _run(code, tmp_path)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["results"][0]["status"] == "optimal"
    assert (out / "summary.json").exists() and (out / "samples_reachability.npz").exists()
    code = "import sys\nsys.argv = ['tot', 'solve', 'missing.yaml', '--no-plots']\nfrom tot.cli import process\nprocess()\n"
    res = _run(code, tmp_path)
    assert res.returncode == 2 and res.stdout == "", res.stdout + res.stderr
    assert res.stderr.startswith("tot: error: missing.yaml: cannot read")


def test_process_leaves_gc_and_environment_alone(tmp_path):
    """A tot process keeps Python's garbage-collector thresholds and the user's environment."""
    code = ("import gc, os, sys\nsys.argv = ['tot', '--version']\nbefore = (gc.get_threshold(), dict(os.environ))\n"
            "from tot import cli\ncli.main = lambda: 0\n"
            "try:\n    cli.process()\nexcept SystemExit as e:\n"
            "    print('SAME', e.code, before == (gc.get_threshold(), dict(os.environ)))\n")
    res = _run(code, tmp_path)
    assert "SAME 0 True" in res.stdout, res.stdout + res.stderr


def test_process_broken_stdout_pipe_is_reported_as_python_does(tmp_path):
    """A closed stdout (tot solve ... | head -0): the flush fails, the exit is Python's own."""
    code = ("import os, sys\nr, w = os.pipe()\nos.close(r)\nos.dup2(w, 1)\n"
            f"sys.argv = ['tot', 'solve', {str(ROBOT6)!r}, '--solver', 'reachability', '--grid', '20', "
            f"'--no-plots', '--out', {str(tmp_path / 'o')!r}]\n"
            "from tot.cli import process\nprocess()\n")
    res = _run(code, tmp_path)
    assert res.returncode != 0 and "Traceback" not in res.stderr, res.stderr


def test_robot6_reachability_process_imports_no_casadi_no_highs(tmp_path):
    """The command issue 14 times (a spline path, kinematic limits only, no tendons): CasADi is
    never imported (the model's symbolic functions are derived on first use and this problem
    uses none), nor HiGHS (the precheck's end checks pass without an LP), nor rich's emoji
    table; argparse's --solver check imports no solver stack."""
    code = ("import sys\nfrom tot.cli import build_parser\n"
            f"build_parser('solve').parse_args(['solve', {str(ROBOT6)!r}, '--solver', 'reachability'])\n"
            "early = [m for m in ('numpy', 'pydantic', 'tot.solvers.base', 'tot.spec') if m in sys.modules]\n"
            "from tot.cli import main\n"
            f"rc = main(['solve', {str(ROBOT6)!r}, '--solver', 'reachability', '--grid', '50', '--no-plots', "
            f"'--out', {str(tmp_path / 'o')!r}])\n"
            "late = [m for m in ('casadi', 'highspy', 'rich._emoji_codes', 'tot.model.bodies') "
            "if m in sys.modules]\n"
            "print('RESULT', rc, early, late)\n")
    res = _run(code, tmp_path)
    assert "RESULT 0 [] []" in res.stdout, res.stdout + res.stderr


def test_a_problem_with_tendons_still_builds_casadi_at_once(tmp_path):
    """A plant with tendons is derived by build_model itself (its errors are spec errors)."""
    code = ("import sys\nfrom tot.problem import Problem\n"
            f"p = Problem.from_file({str(ROOT / 'problems' / 'plant1.yaml')!r})\n"
            "print('RESULT', 'casadi' in sys.modules, 'derived' in p.model._maps, p.model.m)\n")
    res = _run(code, tmp_path)
    assert "RESULT True True 6" in res.stdout, res.stdout + res.stderr


def test_lazy_model_of_a_plant_without_tendons():
    """robot6 (no tendons): nothing symbolic until used; then the same plant as ever (M
    symmetric positive definite, K = qdot' M qdot / 2, the names of the coordinates and nodes),
    derived once per model."""
    import numpy as np

    from tot.problem import Problem

    model = Problem.from_file(ROBOT6).model
    assert "derived" not in model._maps and (model.n, model.m) == (6, 0)
    q, qdot = np.linspace(-1, 1, 6), np.linspace(0.3, -0.7, 6)
    M = np.asarray(model.M(q))
    assert np.allclose(M, M.T, atol=1e-14) and np.all(np.linalg.eigvalsh(M) > 0)
    assert abs(float(model.K(q, qdot)) - 0.5 * qdot @ M @ qdot) < 1e-12
    assert model.coords == tuple(f"arm.b{i}.theta" for i in range(1, 7))
    assert model.node_names == (*(f"arm.b{i}.{end}" for i in range(1, 7) for end in ("tail", "tip")), "arm.base")
    derived = model._maps["derived"]
    assert model.g is derived["g"] and model._derived() is derived


def test_samples_file_round_trip(tmp_path):
    """Result.save_samples (uncompressed npz): every array read back bit for bit."""
    import numpy as np

    from tot.problem import Problem
    from tot.solvers.base import get_solver

    r = get_solver("reachability").solve(Problem.from_file(ROOT / "problems" / "plant1.yaml"), grid=60)
    r.save_samples(tmp_path / "x.npz")
    with np.load(tmp_path / "x.npz") as f:
        assert sorted(f.files) == sorted(["s", "sdot", "sddot", "sddot_end", "mvc", "time", "q", "qdot", "qddot",
                                          "tensions", "saturation"])
        for k in f.files:
            assert np.array_equal(f[k], getattr(r, k), equal_nan=True) and f[k].dtype == getattr(r, k).dtype, k
        assert f["tensions"].shape == r.tensions.shape and r.tensions.size > 0
