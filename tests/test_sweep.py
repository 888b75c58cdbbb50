"""Design sweeps (issue 16): design space, worker evaluation, Dask runs with 1 and 2 workers and
on a cluster passed by address, resume after an interruption or a kill, outputs.

Tiny sweeps (N = 50, reachability). One LocalCluster (2 workers) is shared by the module; the
1- and 2-worker runs start their own, as ``tot sweep --workers W`` does."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tot.cli import main
from tot.spec import SpecError, parse_spec
from tot.sweep import TIMING, base_spec, candidate_key, candidates, evaluate, parse_param, run_sweep, strip_none
from tot.sweep.space import lhs_points

ROOT = Path(__file__).resolve().parent.parent
SYS2 = ROOT / "problems" / "fig2_system2.yaml"
GRID = 50
# 4 anchor distances x 3 margins: 7 optimal, 1 infeasible (rest not holdable at delta = 0.5), 4 invalid (delta > 1)
PARAMS = ["anchors.1.position.0,-anchors.0.position.0=0.05:1.5:4", "margin=0.5:1.1:3"]


def comparable(table) -> list[dict]:
    """Rows without the timing columns, NaN as None, in key order."""
    rows = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items() if k not in TIMING}
            for r in table.to_pylist()]
    return sorted(rows, key=lambda r: r["key"])


@pytest.fixture(scope="module")
def base():
    return base_spec(SYS2)


@pytest.fixture(scope="module")
def params():
    return [parse_param(p) for p in PARAMS]


@pytest.fixture(scope="module")
def reference(base, params, tmp_path_factory):
    """The sweep as a plain loop in this process."""
    return run_sweep(base, params, tmp_path_factory.mktemp("ref"), grid=GRID, workers=0)


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as lc, Client(lc) as client:
        yield lc, client


# ----------------------------------------------------------------------------- design space

def test_param_parsing_and_errors(base):
    p = parse_param("anchors.1.position.0,-anchors.0.position.0=0.1:0.5:5")
    assert p.n == 5 and [t.sign for t in p.targets] == [1.0, -1.0]
    assert p.targets[1].path == ("anchors", 0, "position", 0)
    for bad in ("margin", "margin=1:2", "margin=a:1:3", "margin=0:1:0", "margin=0:inf:3", "a..b=0:1:2"):
        with pytest.raises(SpecError):
            parse_param(bad)
    for key, msg in (("anchors.5.position.0", "no such list index"), ("tendons.0.colour", "no such key"),
                     ("tendons.0.name", "not a numeric entry"), ("bodies.0.bars.0", "not a numeric entry")):
        with pytest.raises(SpecError, match=msg):
            candidates(base, [parse_param(f"{key}=0:1:2")], "reachability", GRID)
    with pytest.raises(SpecError, match="set by both"):
        candidates(base, [parse_param("margin=0.5:1:2"), parse_param("margin,tendons.0.f_y=1:2:2")], "reachability", GRID)


def test_candidates_resolve_keys_and_defaults(base):
    # margin is not in the YAML (default 1.0) and tendons.1.f_y is unset (tendon_defaults): both sweepable
    cs = candidates(base, [parse_param("margin=0.5:1:2"), parse_param("tendons.1.f_y=50:150:3")], "reachability", GRID)
    assert len(cs) == 6 and cs[0].values == (0.5, 50.0) and cs[-1].values == (1.0, 150.0)
    assert cs[1].spec["tendons"][1]["f_y"] == 100.0 and cs[1].spec["margin"] == 0.5
    assert base["margin"] == 1.0 and base["tendons"][1]["f_y"] is None  # the base is not modified
    assert len({c.key for c in cs}) == 6
    # the key is a function of the resolved spec and the solver settings only
    assert cs[0].key == candidate_key(cs[0].spec, "reachability", GRID) != candidate_key(cs[0].spec, "reachability", 51)
    again = candidates(base_spec(SYS2), [parse_param("margin=0.5:1:2"), parse_param("tendons.1.f_y=50:150:3")],
                       "reachability", GRID)
    assert [c.key for c in again] == [c.key for c in cs]
    # design points that resolve to one spec are one candidate
    assert len(candidates(base, [parse_param("margin=1:1:3")], "reachability", GRID)) == 1


def test_latin_hypercube_is_seeded_and_stratified(params):
    a, b = lhs_points(params, 8, seed=3), lhs_points(params, 8, seed=3)
    assert (a == b).all() and not (a == lhs_points(params, 8, seed=4)).all()
    for j, p in enumerate(params):  # one point in each of the 8 strata of every parameter
        strata = sorted(int((x - p.lo) / (p.hi - p.lo) * 8) for x in a[:, j])
        assert strata == list(range(8))
    cs = candidates(base_spec(SYS2), params, "reachability", GRID, samples=8, seed=3)
    assert [c.values for c in cs] == [tuple(row) for row in a]


def test_evaluate_records_every_failure(base):
    bad = dict(base, margin=1.5)
    row = evaluate("k", bad, "reachability", GRID)
    assert row["status"] == "invalid" and "margin" in row["message"] and math.isnan(row["duration"])
    bodies = [dict(base["bodies"][0], bars=[dict(base["bodies"][0]["bars"][0], length=-1.0)])]
    assert evaluate("k", dict(base, bodies=bodies), "reachability", GRID)["status"] == "invalid"
    r = evaluate("k", dict(base, margin=0.5, anchors=[{"name": "left", "position": [-1.0, 0, 0]},
                                                       {"name": "right", "position": [1.0, 0, 0]}]), "reachability", GRID)
    assert r["status"] == "infeasible" and "s = 0" in r["message"] and "\n" not in r["message"]
    ok = evaluate("k", base, "reachability", GRID)
    assert ok["status"] == "optimal" and ok["certified"] and ok["total_yield"] == 200.0
    assert ok["peak_saturation"] == pytest.approx(1.0, abs=1e-9) and ok["min_gamma"] == pytest.approx(0.0, abs=1e-9)


def test_reference_sweep_keeps_every_candidate(reference):
    assert reference.complete and len(reference.table) == 12
    assert reference.counts == {"optimal": 7, "infeasible": 1, "failed": 0, "invalid": 4}
    rows = reference.table.to_pylist()
    assert [r["margin"] for r in rows[:3]] == [0.5, 0.8, 1.1]  # sorted by the parameters in --param order
    assert all(r["message"] for r in rows if r["status"] != "optimal")


# ----------------------------------------------------------------------------- Dask

def test_same_table_with_1_worker_2_workers_and_a_cluster_by_address(base, params, reference, cluster, tmp_path):
    """1 and 2 workers: the LocalCluster that run_sweep starts itself (``tot sweep --workers W``);
    by address: the module's LocalCluster (2 workers), started separately; both of its workers
    take part."""
    from dask.distributed import get_task_stream

    lc, client = cluster
    want = comparable(reference.table)
    for w in (1, 2):
        got = run_sweep(base, params, tmp_path / f"w{w}", grid=GRID, workers=w)
        assert got.complete and got.solved_now == 12 and comparable(got.table) == want, w
    with get_task_stream(client) as ts:
        got = run_sweep(base, params, tmp_path / "addr", grid=GRID, scheduler=lc.scheduler_address)
    assert got.complete and got.solved_now == 12 and comparable(got.table) == want
    assert len({t["worker"] for t in ts.data}) == 2


def test_interrupted_sweep_resumes_only_the_missing_candidates(base, params, reference, cluster, tmp_path):
    _, client = cluster
    first = run_sweep(base, params, tmp_path, grid=GRID, client=client, stop_after=5)
    assert not first.complete and first.solved_now == 5 and len(first.table) == 5
    again = run_sweep(base, params, tmp_path, grid=GRID, client=client)
    assert again.reused == 5 and again.solved_now == 7 and again.complete
    assert comparable(again.table) == comparable(reference.table)
    # a third run has nothing left to solve
    assert run_sweep(base, params, tmp_path, grid=GRID, client=client).solved_now == 0


def test_killed_sweep_resumes_to_the_uninterrupted_table(base, tmp_path):
    """SIGKILL a ``tot sweep --workers 0`` once part files appear, then re-run the same sweep."""
    ps = ["anchors.1.position.0,-anchors.0.position.0=0.1:1.5:5", "margin=0.6:1:2"]  # 10 candidates
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "tot.cli", "sweep", str(SYS2), *sum((["--param", p] for p in ps), []),
           "--grid", str(GRID), "--workers", "0", "--out", str(out), "--no-plots"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "table").glob("part-*.parquet"))) < 3 and time.monotonic() < deadline:
            if proc.poll() is not None:
                break
            time.sleep(0.02)
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    params = [parse_param(p) for p in ps]
    from tot.sweep.store import Store

    done = len(Store(out / "table").keys())
    assert 0 < done < 10, "the kill did not land midway"
    resumed = run_sweep(base, params, out, grid=GRID, workers=0)
    assert resumed.reused == done and resumed.solved_now == 10 - done and resumed.complete
    whole = run_sweep(base, params, tmp_path / "whole", grid=GRID, workers=0)
    assert comparable(resumed.table) == comparable(whole.table)


# ----------------------------------------------------------------------------- outputs and CLI

def test_cli_sweep_writes_table_plot_and_a_best_spec_that_tot_solve_accepts(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", str(SYS2), "--param", "anchors.1.position.0,-anchors.0.position.0=0.3:0.9:3",
            "--grid", str(GRID), "--workers", "0", "--out", str(out)]
    assert main(argv) == 0
    for f in ("results.parquet", "results.csv", "sweep.json", "pareto.png", "curve.png", "best.yaml"):
        assert (out / f).exists(), f
    assert len(list((out / "table").glob("part-*.parquet"))) >= 1
    best = yaml.safe_load((out / "best.yaml").read_text())
    assert best["anchors"][1]["position"][0] == 0.9 and best["anchors"][0]["position"][0] == -0.9
    import json

    summary = json.loads((out / "sweep.json").read_text())
    assert summary["best"]["params"] == {"anchors.1.position.0,-anchors.0.position.0": 0.9}
    assert main(["solve", str(out / "best.yaml"), "--solver", "reachability", "--grid", str(GRID),
                 "--no-plots", "--out", str(tmp_path / "solve")]) == 0
    solved = json.loads((tmp_path / "solve" / "summary.json").read_text())["results"][0]["duration"]
    assert solved == summary["best"]["duration"]
    capsys.readouterr()
    assert main(argv + ["--no-plots"]) == 0 and "(0 solved now, 3 reused): optimal 3" in capsys.readouterr().out


def test_stripped_best_spec_is_the_same_spec(base):
    assert parse_spec(strip_none(base)) == parse_spec(base)


def test_cli_rejects_bad_sweeps(tmp_path, capsys):
    assert main(["sweep", str(SYS2), "--grid", str(GRID), "--workers", "0", "--out", str(tmp_path)]) == 2
    assert main(["sweep", str(SYS2), "--param", "anchors.9.position.0=0:1:2", "--workers", "0",
                 "--out", str(tmp_path)]) == 2
    assert "anchors.9: no such list index" in capsys.readouterr().err
    assert main(["sweep", str(SYS2), "--param", "margin=0.5:1:2", "--solver", "nope", "--workers", "0",
                 "--out", str(tmp_path)]) == 2


def test_shipped_studies_resolve(tmp_path):
    from tot.sweep.study import load_study

    studies = sorted((ROOT / "problems" / "studies").glob("*.yaml"))
    assert {p.stem for p in studies} >= {"leverage", "plant1_anchors"}
    for path in studies:
        study = load_study(path)
        for sw in study.sweeps:
            cs = candidates(base_spec(path.parent / sw.spec), [parse_param(p) for p in sw.params],
                            study.solver, study.grid, sw.samples, sw.seed)
            assert len(cs) >= 5
