"""``tot sweep``: design sweeps over numeric spec entries, solved and certified on Dask (Sec. 9)."""
from __future__ import annotations

from pathlib import Path

from ..errors import SpecError
from .common import spec_path


def register(sub) -> None:
    p = sub.add_parser("sweep", help="minimum time over a grid or Latin hypercube of design parameters",
                       description="Sweep numeric spec entries (KEY=LO:HI:N, dotted keys with list indices, "
                                   "e.g. anchors.0.position.1, tendons.2.f_y, bodies.0.bars.1.length, margin; "
                                   "KEY1,-KEY2 sets both, the second negated). Re-running the same command "
                                   "solves only the candidates missing from OUT/table/.")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator)")
    p.add_argument("--param", action="append", default=[], metavar="KEY=LO:HI:N",
                   help="a design parameter; repeat for several (full grid over all of them)")
    p.add_argument("--samples", type=int, help="Latin hypercube of K points in the parameter box instead of the grid")
    p.add_argument("--seed", type=int, default=0, help="seed of the Latin hypercube (default 0)")
    p.add_argument("--solver", default="reachability", help="solver for every candidate (default reachability)")
    p.add_argument("--grid", type=int, default=1000, help="grid segments N per candidate (default 1000)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="LocalCluster worker processes, 1 thread each (default: "
                                                   "the cores available); 0: a plain loop in this process")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--study", metavar="FILE", help="run a study file (problems/studies/*.yaml) instead of SPEC/--param")
    p.add_argument("--out", help="output directory (default ./tot_out/<problem>/sweep)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..sweep import base_spec, parse_param, run_sweep, write_outputs
    from . import ui

    console = ui.console()  # the width of the terminal or COLUMNS (80 when piped); quiet with -q
    if args.workers is not None and args.workers < 0:
        raise SpecError(f"--workers: need 0 or more, got {args.workers}")
    if args.scheduler:
        from ..sweep.cluster import probe

        probe(args.scheduler)  # first: a bad address fails in seconds (tot.sweep.cluster)
    if args.study:
        if args.spec or args.param or args.samples is not None:
            raise SpecError("--study: give the study file alone (its sweeps name their specs and parameters)")
        from ..sweep.study import load_study, run_study

        from ..output import safe_name

        name = load_study(args.study).name
        out = Path(args.out) if args.out else Path("tot_out") / "studies" / safe_name(name)
        run_study(args.study, out, workers=args.workers, scheduler=args.scheduler, progress=console.is_terminal,
                  plots=not args.no_plots)
        console.print(f"study {name}: results in {out}/ (study.md)")
        return 0
    if not args.param:
        raise SpecError("--param: give at least one parameter KEY=LO:HI:N")
    from ..solvers.base import solver_names

    if args.solver not in solver_names():
        raise SpecError(f"--solver: {args.solver!r} is not one of {', '.join(solver_names())}")
    params = [parse_param(x) for x in args.param]
    path = spec_path(args.spec)
    base = base_spec(path)
    from ..output import OutputDir, safe_name

    target = OutputDir(args.out, default=Path("tot_out") / safe_name(base["name"]) / "sweep", owner="sweep")
    out = target.claim(["table"])  # marked before the first part file lands in OUT/table/
    outcome = run_sweep(base, params, out, solver=args.solver, grid=args.grid, samples=args.samples,
                        seed=args.seed, workers=args.workers, scheduler=args.scheduler, progress=console.is_terminal)
    meta = {"name": base["name"], "spec": str(path), "solver": args.solver, "grid": args.grid,
            "samples": args.samples, "seed": args.seed}
    summary = write_outputs(outcome, out, meta, plots=not args.no_plots)
    counts = ", ".join(f"{k} {v}" for k, v in outcome.counts.items() if v)
    console.print(f"{base['name']}: {len(outcome.candidates)} candidates ({outcome.solved_now} solved now, "
                  f"{outcome.reused} reused): {counts}", soft_wrap=True)
    best = summary["best"]
    if best:
        console.print(f"best: T = {best['duration']:.7g} s at "
                      + ", ".join(f"{k} = {v:.6g}" for k, v in best["params"].items()) + f" -> {target.path / 'best.yaml'}",
                      soft_wrap=True)
    else:
        console.print("[yellow]no candidate was solved and certified[/yellow]")
    console.print(f"results in {target.path}/ (results.parquet, results.csv, sweep.json)", soft_wrap=True)
    return 0 if best else 1
