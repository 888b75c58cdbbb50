"""Shipped design studies: a YAML file naming one or more sweeps and how to plot them together.

    name: leverage
    description: ...
    solver: reachability        # defaults for every sweep
    grid: 1000
    xlabel: "e = b/a"           # the curve plot's x axis
    sweeps:
      - name: system2
        spec: ../fig2_system2.yaml          # relative to the study file
        params: ["anchors.1.position.0,-anchors.0.position.0=0.0866:1.732:21"]
        samples: null                        # or K (Latin hypercube) with seed
        x_scale: 0.8660254037844386          # curve x = parameter / x_scale
        label: "system 2: tensegrity, e = b/a"

Each sweep runs into OUT/<sweep name>/ like ``tot sweep``; the study then solves every
sweep's base spec as given (marked on the curve), and writes OUT/curve.png (sweeps with one
parameter) and OUT/study.md, a table of the sweeps' best candidates and base specs.
"""
from __future__ import annotations

import os
from contextlib import ExitStack
from pathlib import Path
from typing import Optional

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..errors import SpecError
from .evaluate import evaluate
from .outputs import write_outputs
from .runner import run_sweep
from .space import _walk, candidate_key, parse_param


class SweepEntry(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    spec: str
    params: list[str] = Field(min_length=1)
    samples: Optional[int] = None
    seed: int = 0
    solver: Optional[str] = None
    grid: Optional[int] = None
    x_scale: float = 1.0
    label: Optional[str] = None


class StudySpec(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    description: str = ""
    solver: str = "reachability"
    grid: int = 1000
    xlabel: str = ""
    sweeps: list[SweepEntry] = Field(min_length=1)


def load_study(path: str | Path) -> StudySpec:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
        return StudySpec.model_validate(data)
    except OSError as err:
        raise SpecError(f"{path}: cannot read ({err.strerror})") from None
    except (yaml.YAMLError, ValidationError) as err:
        raise SpecError(f"{path}: not a study file ({' '.join(str(err).split())[:200]})") from None


def run_study(path: str | Path, out: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              client=None, progress: bool = False, plots: bool = True, grid: int | None = None) -> dict:
    """Run every sweep of the study (resumable like ``tot sweep``), then the combined outputs."""
    from . import base_spec

    from ..output import OutputDir, safe_name

    path = Path(path)
    study = load_study(path)
    if scheduler and client is None and workers != 0:
        from .cluster import probe

        probe(scheduler)  # nothing there speaks Dask: a SpecError within seconds, before OUT/ is claimed
    target = OutputDir(out, owner="study")
    out = target.claim()  # marked before the sweeps' folders appear in it
    for sw in study.sweeps:  # every sweep's folder checked before any work
        OutputDir(out / safe_name(sw.name), owner="sweep")
    series, marks, lines = [], [], []
    stack = ExitStack()
    if client is None and workers != 0:
        from .cluster import open_client
        from .runner import default_workers

        with ExitStack() as opening:  # a cluster that fails half-way is closed again
            client = open_client(opening, workers or default_workers(), scheduler)
            stack = opening.pop_all()
    try:
        for sw in study.sweeps:
            spec_path = (path.parent / sw.spec).resolve()
            base = base_spec(spec_path)
            params = [parse_param(p) for p in sw.params]
            solver, n = sw.solver or study.solver, grid or sw.grid or study.grid
            o = run_sweep(base, params, out / safe_name(sw.name), solver=solver, grid=n, samples=sw.samples, seed=sw.seed,
                          workers=workers, client=client, progress=progress)
            meta = {"name": f"{study.name}/{sw.name}", "spec": os.path.relpath(spec_path), "solver": solver, "grid": n,
                    "samples": sw.samples, "seed": sw.seed}
            summary = write_outputs(o, out / safe_name(sw.name), meta, plots=plots)
            ref = evaluate(candidate_key(base, solver, n), base, solver, n)  # the spec as shipped
            label = sw.label or sw.name
            if len(params) == 1:
                series.append((label, o.table.to_pylist(), params[0].name, sw.x_scale))
                t = params[0].targets[0]
                node, seg = _walk(base, t.path, params[0].name)
                if node[seg] is not None and ref["status"] == "optimal":
                    marks.append((f"{sw.name} as shipped", t.sign * node[seg] / sw.x_scale, ref["duration"]))
            lines.append(_md_row(sw.name, spec_path.name, summary, ref))
    finally:
        stack.close()
    md = [f"# Study {study.name}", "", " ".join(study.description.split()), "",
          f"Solver {study.solver}, N = {grid or study.grid} (unless a sweep says otherwise). "
          "Every sweep's full table is in its folder (results.csv).", "",
          "| sweep | spec | candidates | optimal | infeasible | failed | invalid | T as shipped [s] | best T [s] | best parameters |",
          "|---|---|---|---|---|---|---|---|---|---|", *lines, ""]
    with target.staging() as d:
        (d / "study.md").write_text("\n".join(md))
        if plots and series:
            from ..plots import sweep as plotting_sweep

            plotting_sweep.curves(series, d / "curve.png", f"{study.name}: minimum time", study.xlabel, marks)
    return {"name": study.name, "out": str(target.path)}


def _md_row(name: str, spec: str, summary: dict, ref: dict) -> str:
    c = summary["counts"]
    best = summary["best"]
    t_ref = f"{ref['duration']:.6g}" if ref["status"] == "optimal" else ref["status"]
    t_best = f"{best['duration']:.6g}" if best else "-"
    pb = ", ".join(f"{k} = {v:.6g}" for k, v in best["params"].items()) if best else "-"
    return (f"| {name} | {spec} | {summary['candidates']} | {c.get('optimal', 0)} | {c.get('infeasible', 0)} "
            f"| {c.get('failed', 0)} | {c.get('invalid', 0)} | {t_ref} | {t_best} | {pb} |")


__all__ = ["StudySpec", "load_study", "run_study"]
