"""`tot solve` and `tot model` on every shipped problem; JSON contract; failures and exit codes."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tot.cli import main

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = sorted((ROOT / "problems").glob("*.yaml"))
WITH_PATH = [p for p in PROBLEMS if yaml.safe_load(p.read_text()).get("path")]
RESULT_KEYS = {"solver", "allocation", "grid", "status", "duration", "solve_time_s", "switch_points", "certificate"}


@pytest.mark.parametrize("spec", PROBLEMS, ids=lambda p: p.stem)
def test_model_every_problem(spec, tmp_path):
    out = tmp_path / "m.json"
    assert main(["model", str(spec), "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    for key in ("n", "m", "q", "qdot", "M", "V", "g", "G", "tendon_lengths", "nodes"):
        assert key in d
    assert len(d["M"]) == d["n"] and len(d["G"]) == d["n"] and len(d["tendon_lengths"]) == d["m"]


@pytest.mark.parametrize("spec", WITH_PATH, ids=lambda p: p.stem)
def test_solve_every_problem(spec, tmp_path):
    out = tmp_path / "s.json"
    rc = main(["solve", str(spec), "--solver", "collocation", "--grid", "100", "--out", str(tmp_path / "o"),
               "--json", str(out), "--no-plots"])
    d = json.loads(out.read_text())
    assert rc == 0, d["results"][0]["message"]
    assert set(d) >= {"problem", "results"}
    (r,) = d["results"]
    assert RESULT_KEYS <= set(r)
    assert r["status"] == "optimal" and r["certificate"]["ok"] and r["duration"] > 0
    assert {"max_violation", "ok"} <= set(r["certificate"])


def test_default_problem_all_solvers_and_plots(tmp_path):
    out = tmp_path / "o"
    assert main(["solve", "--grid", "200", "--out", str(out), "--json", str(tmp_path / "s.json")]) == 0
    d = json.loads((tmp_path / "s.json").read_text())
    assert d["problem"]["name"] == "two_link_pulley"
    # toppra may fail the certificate between its gridpoints (status 'failed', not fatal: exit 0)
    assert all(r["status"] == "optimal" or (r["solver"] == "toppra" and r.get("certificate_failed"))
               for r in d["results"])
    assert any(r["solver"] == "integrator" and r["status"] == "optimal" for r in d["results"])
    assert (out / "phase_plane.png").stat().st_size > 10_000 and (out / "tensions.png").exists()
    assert (out / "saturation.png").exists()
    assert (out / "summary.json").exists()


@pytest.mark.parametrize("spec", ["infeasible_gravity.yaml", "rank_drop_needed.yaml"])
def test_infeasible_exit_1_no_traceback(spec, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "tot.cli", "solve", str(ROOT / "tests" / "data" / spec),
                           "--grid", "100", "--out", str(tmp_path), "--no-plots", "--json", str(tmp_path / "s.json")],
                          capture_output=True, text=True)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr + proc.stdout
    d = json.loads((tmp_path / "s.json").read_text())
    for r in d["results"]:
        assert r["status"] == "infeasible" and r["fail_s"] is not None, r


def test_console_script_installed():
    proc = subprocess.run(["tot", "model"], capture_output=True, text=True)
    assert proc.returncode == 0 and "rank" in proc.stdout


@pytest.mark.parametrize("argv", [["solve", "--grid", "1"], ["model", "--q", "1,2,3"], ["model", "--q", "1,nan"],
                                  ["solve", "no_such_file.yaml"]])
def test_bad_arguments_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_unsupported_backends_do_not_fail_all(monkeypatch, tmp_path):
    """Free allocation beyond the explicit facet limit: reachability and toppra say they cannot
    pose it (status failed, unsupported), integrator (LP polygons) and collocation solve it, and
    `--solver all` exits 0; asking for an unsupported solver alone exits 1."""
    import tot.constraints.rows

    monkeypatch.setattr(tot.constraints.rows, "FACET_LIMIT", 1)
    spec = str(ROOT / "problems" / "two_link_pulley.yaml")
    out = tmp_path / "s.json"
    args = ["solve", spec, "--allocation", "free", "--grid", "100", "--no-plots", "--out", str(tmp_path)]
    assert main(args + ["--json", str(out)]) == 0
    res = {r["solver"]: r for r in json.loads(out.read_text())["results"]}
    for name in ("reachability", "toppra"):
        assert res[name]["status"] == "failed" and res[name]["unsupported"] and "facets" in res[name]["message"]
    for name in ("integrator", "collocation"):
        assert res[name]["status"] == "optimal" and res[name]["certificate"]["ok"]
    assert main(args + ["--solver", "reachability"]) == 1
