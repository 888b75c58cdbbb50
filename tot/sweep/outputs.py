"""What a finished sweep leaves in OUT/: results.parquet and results.csv (the final table),
best.yaml (the fastest certified candidate's spec, accepted by ``tot solve`` unchanged),
sweep.json (the design and the counts) and the plots (through tot/plots/sweep.py): pareto.png,
and curve.png (one parameter) or map.png (two parameters)."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import yaml

from ..result import write_json
from .runner import Outcome
from .store import write_table_atomic


def strip_none(data):
    """Drop mapping entries whose value is None (every optional spec entry defaults to None)."""
    if isinstance(data, dict):
        return {k: strip_none(v) for k, v in data.items() if v is not None}
    if isinstance(data, list):
        return [strip_none(v) for v in data]
    return data


def best_key(outcome: Outcome) -> str | None:
    """The certified optimal candidate of least duration (ties: the first in table order)."""
    best, best_t = None, math.inf
    for row in outcome.table.to_pylist():
        if row["status"] == "optimal" and row["certified"] and row["duration"] < best_t:
            best, best_t = row["key"], row["duration"]
    return best


def _csv(table, path: Path) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(table.column_names)
        for row in table.to_pylist():
            w.writerow(["" if isinstance(v, float) and math.isnan(v) else
                        (f"{v:.10g}" if isinstance(v, float) else v) for v in row.values()])


def write_outputs(outcome: Outcome, out: str | Path, meta: dict, plots: bool = True) -> dict:
    """Write the final table, best.yaml, sweep.json and (``plots``) pareto.png; return sweep.json.
    All through tot.output: staged beside OUT and exchanged with it in one step (OUT/table/
    kept), so a killed run leaves the previous summary files or the new ones, never a mix."""
    from ..output import OutputDir

    with OutputDir(out, owner="sweep").staging(keep=("table",)) as d:
        return _write(outcome, d, meta, plots)


def _write(outcome: Outcome, out: Path, meta: dict, plots: bool) -> dict:
    write_table_atomic(outcome.table, out / "results.parquet")
    _csv(outcome.table, out / "results.csv")
    key = best_key(outcome)
    best = None
    if key is not None:
        cand = next(c for c in outcome.candidates if c.key == key)
        row = next(r for r in outcome.table.to_pylist() if r["key"] == key)
        text = yaml.safe_dump(strip_none(cand.spec), sort_keys=False, default_flow_style=None, width=100)
        header = (f"# best candidate of a tot sweep: key {key}, duration {row['duration']:.9g} s "
                  f"({meta.get('solver')}, N = {meta.get('grid')})\n"
                  + "".join(f"# {p.name} = {v:.9g}\n" for p, v in zip(outcome.params, cand.values)))
        (out / "best.yaml").write_text(header + text)
        best = {"key": key, "duration": row["duration"], "params": dict(zip([p.name for p in outcome.params], cand.values))}
    summary = {**meta, "params": [{"name": p.name, "lo": p.lo, "hi": p.hi, "n": p.n} for p in outcome.params],
               "candidates": len(outcome.candidates), "rows": len(outcome.table), "complete": outcome.complete,
               "solved_now": outcome.solved_now, "reused": outcome.reused, "counts": outcome.counts,
               "wall_s": outcome.wall_s, "best": best}
    write_json(out / "sweep.json", summary)
    if plots and len(outcome.table):
        from ..plots import sweep as plotting_sweep

        plotting_sweep.pareto(outcome.table.to_pylist(), out / "pareto.png", f"{meta.get('name', '')}: sweep",
                              best=key)
        if len(outcome.params) == 1:
            p = outcome.params[0]
            plotting_sweep.curves([(meta.get("name", ""), outcome.table.to_pylist(), p.name, 1.0)],
                                  out / "curve.png", f"{meta.get('name', '')}: minimum time", p.name)
        elif len(outcome.params) == 2:
            x, y = (p.name for p in outcome.params)
            plotting_sweep.grid_map(outcome.table.to_pylist(), x, y, out / "map.png",
                                    f"{meta.get('name', '')}: minimum time")
    return summary
