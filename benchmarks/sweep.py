"""Throughput of design sweeps (issue 16): the Plant 1 anchor-position study
(problems/studies/plant1_anchors.yaml) as a plain loop in one process, on a LocalCluster with
1 worker and with 2 workers, and Dask's own per-task overhead (no-op tasks).

    python benchmarks/sweep.py [--quick] [--grid N] [--out benchmarks/sweep_results.md]

--quick: a 5 x 5 grid over the study's box instead of the study's 11 x 11. Workers are warmed
(tot imported, numba kernels loaded, one candidate solved) before the clock starts; the cluster
start and the warm-up are reported apart. Every run writes its own fresh Parquet dataset, so
the store's cost is in every number. Not a test: asserts nothing about speed. The machine is
shared: the load average is recorded with the numbers.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "problems" / "studies" / "plant1_anchors.yaml"


def _warm(client, base, solver, grid):
    from tot.sweep import candidate_key, evaluate

    key = candidate_key(base, solver, grid)
    futs = [client.submit(evaluate, key, base, solver, grid, pure=False, workers=[w])
            for w in client.scheduler_info()["workers"]]
    client.gather(futs)


def _noop(i):
    return i


def dask_noop_overhead(client, n: int) -> float:
    """Seconds per trivial task through submit + as_completed (scheduler round trip)."""
    from dask.distributed import as_completed

    t0 = time.perf_counter()
    futs = [client.submit(_noop, i, pure=False) for i in range(n)]
    for f in as_completed(futs):
        f.result()
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--grid", type=int, default=1000)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "sweep_results.md"))
    args = ap.parse_args()

    from dask.distributed import Client, LocalCluster

    from tot.sweep import base_spec, evaluate, parse_param, run_sweep
    from tot.sweep.study import load_study

    study = load_study(STUDY)
    sw = study.sweeps[0]
    base = base_spec(STUDY.parent / sw.spec)
    params = [parse_param(p) for p in sw.params]
    if args.quick:
        params = [parse_param(f"{p.name}={p.lo}:{p.hi}:5") for p in params]
    solver, grid = study.solver, args.grid
    load0 = os.getloadavg()
    rows = []

    # warm this process like the workers are warmed (imports, numba kernels)
    evaluate("warm", base, solver, grid)
    with tempfile.TemporaryDirectory() as tmp:
        o = run_sweep(base, params, Path(tmp) / "loop", solver=solver, grid=grid, workers=0)
        n = len(o.candidates)
        per = statistics.fmean(r["build_time_s"] + r["solve_time_s"] for r in o.table.to_pylist())
        rows.append(("plain loop, 1 process", n, o.wall_s, n / o.wall_s, per, (o.wall_s - n * per) / n, None, None))
        loop_wall = o.wall_s
        noop = None
        for w in (1, 2):
            t0 = time.perf_counter()
            cluster = LocalCluster(n_workers=w, threads_per_worker=1, dashboard_address=":0")
            client = Client(cluster)
            t_start = time.perf_counter() - t0
            t0 = time.perf_counter()
            _warm(client, base, solver, grid)
            t_warm = time.perf_counter() - t0
            o = run_sweep(base, params, Path(tmp) / f"dask{w}", solver=solver, grid=grid, client=client)
            per = statistics.fmean(r["build_time_s"] + r["solve_time_s"] for r in o.table.to_pylist())
            rows.append((f"Dask LocalCluster, {w} worker{'s' if w > 1 else ''}", n, o.wall_s, n / o.wall_s, per,
                         (w * o.wall_s - n * per) / n, t_start, t_warm))
            if w == 1:
                dask1_wall = o.wall_s
                noop = dask_noop_overhead(client, 200)
            client.close()
            cluster.close()
    load1 = os.getloadavg()
    overhead = (dask1_wall - loop_wall) / n

    lines = [
        "# Sweep throughput (benchmarks/sweep.py)",
        "",
        f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {platform.node()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}. Plant 1 anchor study ({STUDY.name}"
        f"{', --quick: 5 x 5' if args.quick else ''}): {n} candidates, {solver}, N = {grid}.",
        "",
        f"**The machine was shared** while this ran: load average {load0[0]:.1f} before, {load1[0]:.1f} after "
        "(on 2 cores); the absolute numbers are therefore pessimistic and noisy, the ratios less so.",
        "",
        "| executor | candidates | wall [s] | candidates/s | build + solve per candidate [s] | outside evaluate per candidate [ms] | cluster start [s] | warm-up [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, n_, wall, rate, per_, outside, ts, tw in rows:
        lines.append(f"| {name} | {n_} | {wall:.2f} | {rate:.2f} | {per_:.3f} | {1e3 * outside:.1f} | "
                     f"{'-' if ts is None else f'{ts:.2f}'} | {'-' if tw is None else f'{tw:.2f}'} |")
    lines += [
        "",
        f"Dask's per-candidate overhead against the plain loop (1 worker, warm): "
        f"({dask1_wall:.2f} - {loop_wall:.2f}) s / {n} = **{1e3 * overhead:.1f} ms** per candidate; "
        f"a no-op task through submit + as_completed costs {1e3 * noop:.2f} ms. "
        f"Speed-up of 2 workers over 1: {rows[1][2] / rows[2][2]:.2f}x.",
        "",
        "'Outside evaluate' is (workers x wall - sum of the in-worker build + solve times) / candidates: "
        "what the executor, the Parquet store and idle workers cost per candidate. It is less sensitive to "
        "other load than the difference of wall times, since a worker that gets less CPU also measures "
        "longer build + solve times. "
        "The wall times include writing the Parquet parts and the final table. Warm-up is the first "
        "candidate in each new worker (importing tot, loading the numba kernels); a cold `tot sweep` "
        "pays cluster start + warm-up once.",
        "",
    ]
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
