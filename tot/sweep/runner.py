"""Run a sweep: candidates -> Dask (or a plain loop) -> Parquet parts -> the final table.

The executor is a dask.distributed Client: by default on a LocalCluster of W worker processes
with one thread each (the solvers are single-threaded and hold the GIL in CasADi and numba
code), private to this process (TLS with temporary certificates, 127.0.0.1, no dashboard:
:mod:`.cluster`), or on an existing scheduler by address (probed first, bounded in time). Futures are consumed with ``as_completed``;
finished rows are written as one part file per batch (a batch closes after ``batch`` rows or
``flush_s`` seconds), so an interrupted sweep keeps all but the last few seconds of work and a
re-run solves only the keys missing from OUT/table/. ``workers=0`` evaluates in this process
without Dask (the baseline of benchmarks/sweep.py).
"""
from __future__ import annotations

import math
import os
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa

from ..validate import check_grid
from .cluster import open_client, probe
from .evaluate import COLUMNS, STATUSES, _row, evaluate
from .space import SweepPoint, Param, candidates
from .store import RESULT_SCHEMA, Store, write_table_atomic


@dataclass
class Outcome:
    """What a sweep run did: the design, how many candidates it solved now, the final table."""

    candidates: list[SweepPoint]
    params: list[Param]
    solved_now: int
    reused: int
    complete: bool
    table: pa.Table | None = None
    wall_s: float = math.nan
    counts: dict = field(default_factory=dict)


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def final_table(cands: list[SweepPoint], params: list[Param], rows: dict[str, dict]) -> pa.Table:
    """One row per candidate of this design that has a result, sorted by the parameter values
    (in --param order) and then the key: independent of completion order and worker count."""
    have = [c for c in cands if c.key in rows]
    have.sort(key=lambda c: (c.values, c.key))
    cols: dict[str, pa.Array] = {}
    for i, p in enumerate(params):
        cols[p.name] = pa.array([c.values[i] for c in have], type=pa.float64())
    for c in COLUMNS:
        cols[c] = pa.array([rows[x.key][c] for x in have], type=RESULT_SCHEMA.field(c).type)
    return pa.table(cols)


def _progress(enabled: bool, total: int, done: int):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    prog = Progress(TextColumn("[bold]sweep[/bold]"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TimeRemainingColumn(), TextColumn("{task.fields[counts]}"), disable=not enabled,
                    transient=False)
    task = prog.add_task("sweep", total=total, completed=done, counts="")
    return prog, task


def run_sweep(base: dict, params: list[Param], out: str | Path, *, solver: str = "reachability",
              grid: int = 1000, samples: int | None = None, seed: int = 0, workers: int | None = None,
              scheduler: str | None = None, client=None, batch: int | None = None, flush_s: float = 2.0,
              progress: bool = False, stop_after: int | None = None) -> Outcome:
    """Solve every candidate of the design that OUT/table/ lacks, then return the final table.

    ``client``: an existing dask.distributed Client (takes precedence over ``scheduler`` and
    ``workers``). ``stop_after``: a test hook, stop after that many newly finished candidates
    (written), cancel the rest and return with ``complete=False``, like a killed run.
    """
    from ..solvers.base import get_solver

    check_grid(grid, "--grid")
    if scheduler and client is None:
        probe(scheduler)  # nothing there speaks Dask: a SpecError within seconds, before OUT/ is made
    get_solver(solver)  # unknown or unavailable solver: fail here, not in every worker
    t0 = time.perf_counter()
    cands = candidates(base, params, solver, grid, samples, seed)
    store = Store(Path(out) / "table")
    done = store.keys()
    todo = [c for c in cands if c.key not in done]
    names = [p.name for p in params]
    batch = batch or max(1, min(64, math.ceil(len(todo) / 20)))
    prog, task = _progress(progress, len(cands), len(cands) - len(todo))
    counts = {s: 0 for s in STATUSES}
    pending: list[dict] = []
    last_flush = time.monotonic()
    solved = 0
    stopped = False

    def flush():
        nonlocal pending, last_flush
        store.append(pending, names)
        pending, last_flush = [], time.monotonic()

    def take(c: SweepPoint, row: dict) -> bool:
        nonlocal solved
        row["params"] = list(c.values)
        pending.append(row)
        solved += 1
        counts[row["status"]] = counts.get(row["status"], 0) + 1
        prog.update(task, advance=1, counts=" ".join(f"{k} {v}" for k, v in counts.items() if v))
        if len(pending) >= batch or time.monotonic() - last_flush >= flush_s:
            flush()
        return stop_after is not None and solved >= stop_after

    with ExitStack() as stack:
        stack.enter_context(prog)
        stack.callback(flush)  # also on KeyboardInterrupt: keep what finished
        if todo and workers == 0 and client is None and scheduler is None:
            for c in todo:
                if take(c, evaluate(c.key, c.spec, solver, grid)):
                    stopped = True
                    break
        elif todo:
            from dask.distributed import as_completed

            if client is None:
                client = open_client(stack, workers or default_workers(), scheduler)
            futures = {client.submit(evaluate, c.key, c.spec, solver, grid, key=f"tot-sweep-{c.key}",
                                     pure=False): c for c in todo}
            stack.callback(client.cancel, list(futures))  # nothing left running after we return
            for fut in as_completed(futures):
                c = futures[fut]
                try:
                    row = fut.result()
                except Exception as err:  # noqa: BLE001 - a dead worker fails the candidate, recorded
                    row = _row(c.key, "failed", f"worker: {type(err).__name__}: {err}")
                if take(c, row):
                    stopped = True
                    break
    rows = store.rows()
    table = final_table(cands, params, rows)
    counts = {s: table.column("status").to_pylist().count(s) for s in STATUSES}
    return Outcome(cands, params, solved, len(cands) - len(todo), not stopped and len(table) == len(cands),
                   table, time.perf_counter() - t0, counts)
