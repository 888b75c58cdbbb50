"""``tot solve``: minimum-time path following with one or every solver (Sec. 5)."""
from __future__ import annotations

import math
from pathlib import Path

from ..errors import SpecError
from ..output import JsonTarget, OutputDir, safe_name
from . import ui
from .common import load, spec_path



class SolverChoices:
    """The registered back-ends plus "all", read from the registry only when argparse asks
    (checking a --solver value or printing ``tot solve --help``), never at start-up."""

    def __contains__(self, name) -> bool:
        from ..solvers.names import is_solver_name

        return name == "all" or is_solver_name(name)  # a built-in name imports no solver (nor numpy)

    def __iter__(self):
        from ..solvers.base import solver_names

        return iter([*solver_names(), "all"])


SOLVER_CHOICES = SolverChoices()
ALLOCATION_CHOICES = ("free", "minmax", "least_squares")  # = tot.spec.ALLOCATIONS (tested; spec.py is heavy)
MAX_GRID = 200_000


def register(sub) -> None:
    p = sub.add_parser("solve", help="time-optimal tensions along the spec's path")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator, Sec. 8)")
    p.add_argument("--solver", choices=SOLVER_CHOICES, default="all", metavar="SOLVER",
                   help="a back-end (%(choices)s; default all)")
    p.add_argument("--allocation", choices=ALLOCATION_CHOICES, help="override the spec's allocation mode")
    p.add_argument("--grid", type=int, default=1000, help="number of grid segments N (default 1000)")
    p.add_argument("--out", help="directory for result files and plots (default ./tot_out/<problem>); "
                   "replaced as a whole by each run")
    p.add_argument("--json", help="write {problem, results} summaries to FILE ('-': to stdout)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--format", choices=("png", "svg", "pdf"), default="png",
                   help="plot file format (default png, 150 dpi)")
    p.add_argument("--export", choices=("csv", "json"),
                   help="also write trajectory_<solver>.csv|json: the solution on a uniform time grid "
                        "(t, s, q, qdot, qddot, tau, tensions, S; names and units in the header)")
    p.add_argument("--dt", type=float,
                   help="time step of --export [s] (default: T / N, as many points as grid nodes)")
    p.set_defaults(func=run)


def _problem_info(problem, path: Path) -> dict:
    import numpy as np

    lo, hi = problem.tension_box() if problem.has_tendons else (np.zeros(0), np.zeros(0))
    return {"name": problem.name, "spec": str(path), "n": problem.model.n, "m": problem.model.m,
            "allocation": problem.allocation, "margin": problem.margin,
            "tension_bounds": [lo.tolist(), hi.tolist()], "tendons": list(problem.model.tendon_names)}


def _table(results, title: str):
    from rich.table import Table
    from rich.text import Text

    from ..result import Status

    ref = next((r for r in results if r.status == Status.OPTIMAL), None)
    t = Table(title=Text(title))
    for col in ("solver", "allocation", "N", "status", "duration [s]", "rel. diff", "solve [s]",
                "violation [N]", "certified", "switch points"):
        # Text, not markup: rich would take "[s]" for a style tag and print "duration", "solve"
        t.add_column(Text(col), justify="right" if col not in ("solver", "status", "allocation") else "left")
    for r in results:
        rel = (r.duration - ref.duration) / ref.duration if ref is not None and r.status == Status.OPTIMAL else math.nan
        c = r.certificate
        viol = max(c.max_violation, c.max_violation_bound)  # the bound over whole segments (tot.certify)
        t.add_row(r.solver, r.allocation, str(r.grid), r.status.value,
                  f"{r.duration:.7g}" if r.status == Status.OPTIMAL else "-",
                  f"{rel:+.2e}" if math.isfinite(rel) else "-",
                  f"{r.solve_time_s:.3f}",
                  f"{viol:.2e}" if math.isfinite(viol) else "-",
                  ("yes" if c.ok else "NO") if r.status == Status.OPTIMAL else "-",
                  ", ".join(f"{sp.s:.3f} ({sp.kind})" for sp in r.switch_points) or "-")
    return t


def add_duration_gaps(results: list[Result]) -> None:
    """duration_gap (relative) of every other optimal result against the integrator's
    continuous optimum (its duration_optimum), when the integrator ran and solved."""
    from ..result import Status

    ref = next((r for r in results if r.solver == "integrator" and r.status == Status.OPTIMAL), None)
    if ref is None:
        return
    T = float(ref.extra.get("duration_optimum", ref.duration))
    for r in results:
        if r is not ref and r.status == Status.OPTIMAL and math.isfinite(T) and T > 0:
            r.extra["duration_gap"] = float(r.duration / T - 1)
    ref.extra["duration_gap"] = float(ref.duration / T - 1)  # its certified grid profile vs its optimum


def run(args) -> int:
    if not 2 <= args.grid <= MAX_GRID:
        raise SpecError(f"--grid: need 2 to {MAX_GRID} segments, got {args.grid}")
    if args.dt is not None and not (args.dt > 0 and math.isfinite(args.dt)):
        raise SpecError(f"--dt: need a positive time step, got {args.dt}")
    if args.dt is not None and not args.export:
        raise SpecError("--dt: only with --export csv|json")
    js = JsonTarget(args.json)  # output locations are checked before anything is solved
    if js.stdout:
        ui.configure(data_on_stdout=True)
    path = spec_path(args.spec)
    spec = load(args.spec)
    out = OutputDir(args.out, default=Path("tot_out") / safe_name(spec.name))
    with ui.status(f"building the model of {spec.name}"):
        from ..problem import Problem
        from ..result import Result, Status
        from ..solvers.base import get_solver, solver_names

        problem = Problem.from_spec(spec)
        problem.require_path()
        if args.allocation:
            problem = problem.replace(allocation=args.allocation)
        names = solver_names() if args.solver == "all" else [args.solver]
        solvers = [get_solver(name) for name in names]
    ui.numba_notice()
    console = ui.console()
    results: list[Result] = []
    for solver in solvers:
        name = solver.name
        with ui.status(f"{name} on {problem.name} (N = {args.grid}, {problem.allocation})"):
            r = solver.solve(problem, grid=args.grid)
        results.append(r)
        if r.status != Status.OPTIMAL or not r.certificate.ok:
            note = (" (toppra enforces its constraints at the gridpoints only; reported, not fatal)"
                    if solver.external and r.extra.get("certificate_failed") else "")
            where = f" (at s = {r.fail_s:.6g})" if r.fail_s is not None and "s =" not in r.message else ""
            ui.warn(f"{name}: {r.status.value}: {r.message}{note}{where}")
    add_duration_gaps(results)
    console.print(_table(results, f"{problem.name}: minimum time along the path"))

    payload = {"problem": _problem_info(problem, path), "results": [r.summary() for r in results]}
    ok = [r for r in results if r.status == Status.OPTIMAL]
    with ui.status("writing results"), out.staging() as d:
        from ..result import write_json

        write_json(d / "summary.json", payload)
        import shutil

        shutil.copyfile(path, d / "spec.yaml")  # so the directory alone rebuilds the problem (tot animate)
        for r in ok:
            r.save_samples(d / f"samples_{r.solver}.npz")
            if args.export:
                samples = r.trajectory(problem).resample(dt=args.dt)
                f = d / f"trajectory_{r.solver}.{args.export}"
                samples.write_csv(f) if args.export == "csv" else samples.write_json(f)
                ui.say(f"{r.solver}: {len(samples)} samples, dt = {samples.meta['dt']:.4g} s -> "
                       f"{out.path / f.name}")
        if not args.no_plots and ok:
            from .. import plotting

            ext = args.format
            plotting.phase_plane(ok, d / f"phase_plane.{ext}", f"{problem.name}: phase plane")
            if problem.has_tendons:
                best = ok[0]
                plotting.tensions(best, problem.model.tendon_names, problem.tension_box(), d / f"tensions.{ext}",
                                  f"{problem.name}: tendon forces ({best.solver}, {best.allocation})",
                                  problem=problem)
                plotting.saturation(ok, d / f"saturation.{ext}", f"{problem.name}: percent saturation",
                                    problem.margin, problem=problem)
    js.write(payload)
    ui.say(f"results in {out.path}/")
    # with --solver all, a back-end that cannot pose this problem (too many facets) is reported
    # but does not fail the run as long as another solver solved it
    considered = [r for r in results if not (len(results) > 1 and r.extra.get("unsupported"))]
    all_ok = bool(considered) and all(
        r.status == Status.OPTIMAL or (r.extra.get("external") and r.extra.get("certificate_failed"))
        for r in considered)
    return 0 if all_ok else 1
