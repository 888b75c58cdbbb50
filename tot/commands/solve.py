"""``tot solve``: minimum-time path following with one or every solver (Sec. 5)."""
from __future__ import annotations

import math
from pathlib import Path

from ..errors import SpecError
from ..output import JsonTarget, OutputDir, safe_name
from ..validate import check_grid
from . import ui
from .common import load, spec_path



class SolverChoices:
    """The registered back-ends plus "all", read from the registry only when argparse asks
    (checking a --solver value or printing ``tot solve --help``), never at start-up."""

    def __contains__(self, name) -> bool:
        from ..solvers.names import builtin_available

        known = builtin_available(name)  # a built-in name imports no solver (nor numpy)
        if known is None:
            from ..solvers.base import solver_names

            known = name in solver_names()
        return name == "all" or known

    def __iter__(self):
        from ..solvers.base import solver_names

        return iter([*solver_names(), "all"])


SOLVER_CHOICES = SolverChoices()
ALLOCATION_CHOICES = ("free", "minmax", "least_squares")  # = tot.spec.ALLOCATIONS (tested; spec.py is heavy)


def register(sub) -> None:
    p = sub.add_parser("solve", help="time-optimal tensions along the spec's path")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator, Sec. 8)")
    p.add_argument("--solver", choices=SOLVER_CHOICES, default="all", metavar="SOLVER",
                   help="a back-end (%(choices)s; default all)")
    p.add_argument("--allocation", choices=ALLOCATION_CHOICES, help="override the spec's allocation mode")
    p.add_argument("--grid", type=int, default=1000, help="number of grid segments N (default 1000)")
    p.add_argument("--out", help="directory for result files and plots (default ./tot_out/<problem>): "
                   "new, empty or tot's own (marked .tot-output); the previous solve's files are replaced")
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


def _table(results, title: str, tendons: bool = True):
    """The comparison table: the solver's own verdict and, beside it, its certificate (worst
    tension violation relative to f_y); N and the allocation go to the title when shared."""
    from .common import certified, has_duration, solver_status
    from .ui import Col

    ref = next((r for r in results if certified(r)), None)
    cols = [Col("solver", right=False), Col("status", right=False), Col("duration", "s"),
            Col("certified", right=False), Col("violation", "f_y", drop=1), Col("rel. diff", "-", drop=3),
            Col("solve", "s", drop=2), Col("violation", "N", drop=4), Col("switch points", "s", right=False, drop=5)]
    shared = len({(r.allocation, r.grid) for r in results}) <= 1
    if shared and results:
        title = f"{title} (N = {results[0].grid}, {results[0].allocation})"
    else:
        cols[1:1] = [Col("allocation", right=False), Col("N", "-", drop=6)]

    def num(x, fmt):
        return format(x, fmt) if x is not None and math.isfinite(x) else "-"

    rows = []
    for r in results:
        c, timed = r.certificate, has_duration(r)
        rel = (r.duration - ref.duration) / ref.duration if ref is not None and timed else math.nan
        row = [r.solver, solver_status(r), f"{r.duration:.7g}" if timed else "-",
               ("yes" if certified(r) else "uncertified") if timed else "-",
               num(c.max_violation_rel, ".2e") if timed and tendons else "-", num(rel, "+.2e"),
               f"{r.solve_time_s:.3f}", num(c.max_violation, ".2e") if timed and tendons else "-",
               "\n".join(f"{sp.s:.3f} {sp.kind}" for sp in r.switch_points) or "-"]
        if not shared:
            row[1:1] = [r.allocation, str(r.grid)]
        rows.append(row)
    return title, cols, rows


def _report(problem, results, solvers) -> None:
    """One line per result that is not certified; the same message (an infeasibility the
    pre-check found: every solver says it) once, naming the solvers."""
    from ..errors import InfeasibleError, TotError
    from ..feasibility import precheck
    from .common import problem_line, verdict

    pre = None
    try:
        precheck(problem)  # cached on the problem: the solvers ran the same check
    except InfeasibleError as err:
        pre = str(err)
    except TotError:  # another problem: the solvers' own messages say it
        pass
    external = {s.name for s in solvers if s.external}
    lines: dict[str, list[str]] = {}
    for r in results:
        if verdict(r) == "certified":
            continue
        if pre is not None and r.status.value == "infeasible" and r.message.startswith(pre):
            continue
        note = ("" if r.solver not in external else " (an external reference: toppra enforces its constraints at "
                "its grid points only; reported, not fatal)" if r.solver == "toppra" else
                " (an external reference: reported, not fatal)")
        lines.setdefault(problem_line(r, note), []).append(r.solver)
    if pre is not None:
        ui.warn(f"{problem.name}: infeasible (pre-check, before any solver): {pre}")
    for text, names in lines.items():
        ui.warn(f"{', '.join(names)}: {text}")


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
    check_grid(args.grid, "--grid")
    if args.dt is not None and not (args.dt > 0 and math.isfinite(args.dt)):
        raise SpecError(f"--dt: need a positive time step, got {args.dt}")
    if args.dt is not None and not args.export:
        raise SpecError("--dt: only with --export csv|json")
    js = JsonTarget(args.json)  # output locations are checked before anything is solved
    if js.stdout:
        ui.configure(data_on_stdout=True)
    path = spec_path(args.spec)
    spec = load(args.spec)
    out = OutputDir(args.out, default=Path("tot_out") / safe_name(spec.name), owner="solve")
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
    results: list[Result] = []
    for solver in solvers:
        name = solver.name
        with ui.status(f"{name} on {problem.name} (N = {args.grid}, {problem.allocation})"):
            r = solver.solve(problem, grid=args.grid)
        results.append(r)
    _report(problem, results, solvers)
    add_duration_gaps(results)
    ui.print_table(*_table(results, f"{problem.name}: minimum time along the path", problem.has_tendons))

    from ..saved import spec_digest
    from .common import status_keys

    # spec_sha256: of the spec as read (copied to spec.yaml below), checked by tot.load_result
    payload = {"problem": {**_problem_info(problem, path), "spec_sha256": spec_digest(spec)},
               "results": [{**r.summary(), **status_keys(r)} for r in results]}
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
            from ..plots import solve as plotting

            ext = args.format
            plotting.phase_plane(results, d / f"phase_plane.{ext}", f"{problem.name}: phase plane")
            if problem.has_tendons:
                best = ok[0]
                plotting.tensions(best, problem.model.tendon_names, problem.tension_box(), d / f"tensions.{ext}",
                                  f"{problem.name}: tendon forces ({best.solver}, {best.allocation})",
                                  problem=problem)
                plotting.saturation(results, d / f"saturation.{ext}", f"{problem.name}: percent saturation",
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
