"""Implementation of ``tot smooth`` (see tot.commands.smooth)."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..output import JsonTarget, OutputDir, safe_name
from ..problem import Problem
from ..result import Result, Status, write_json
from ..solvers.base import get_solver
from ..spec import SpecError
from ..validate import check_rate_bound
from . import ui
from .common import certified, has_duration, load, problem_line, solver_status, spec_path, status_keys

BANG_GRID = 1000




def _rates(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise SpecError(f"--tension-rate: expected positive numbers separated by commas, got {text!r}") from None
    if not vals or not all(math.isfinite(v) and v > 0 for v in vals):
        raise SpecError(f"--tension-rate: rate bounds must be positive and finite, got {text!r}")
    return vals


def _bang_bang(problem: Problem) -> Result:
    ref = get_solver("reachability").solve(problem, grid=BANG_GRID)
    if ref.status != Status.OPTIMAL:
        alt = get_solver("collocation").solve(problem, grid=BANG_GRID)
        if alt.status == Status.OPTIMAL:
            return alt
    return ref


def _save_samples(res: Result, path: Path) -> None:
    """The keys of ``Result.save_samples`` plus the tension rates, torque rates and jerk."""
    np.savez_compressed(path, s=res.s, sdot=res.sdot, sddot=res.sddot, sddot_end=res.sddot_end, mvc=res.mvc, time=res.time, q=res.q,
                        qdot=res.qdot, qddot=res.qddot, tensions=res.tensions, saturation=res.saturation,
                        tension_rates=res.extra.get("tension_rates", np.zeros((0, 0))),
                        tau_rates=res.extra.get("tau_rates", np.zeros((0, 0))),
                        jerk=res.extra.get("jerk", np.zeros(0)))


def _info(problem: Problem, path: Path) -> dict:
    lo, hi = problem.tension_box() if problem.has_tendons else (np.zeros(0), np.zeros(0))
    return {"name": problem.name, "spec": str(path), "n": problem.model.n, "m": problem.model.m,
            "allocation": problem.allocation, "margin": problem.margin,
            "tension_bounds": [lo.tolist(), hi.tolist()], "tendons": list(problem.model.tendon_names)}


def _fail_line(r: Result) -> str:
    return f"{r.solver}: {problem_line(r)}"


def run(args) -> int:
    from ..smoothing import smooth

    # argument and spec checks before any model is built (a missing rate fails in well under a second)
    rates = _rates(args.tension_rate)
    if getattr(args, "export", None) and rates is not None and len(rates) > 1:
        raise SpecError("--export: one --tension-rate bound only (a sweep writes the trade-off curve)")
    js = JsonTarget(args.json)  # output locations are checked before any model is built
    path = spec_path(args.spec)
    spec = load(args.spec)
    check_rate_bound(rates, spec.limits.tension_rate, spec.limits.tau_rate)
    target = OutputDir(args.out, default=Path("tot_out") / safe_name(spec.name), owner="smooth")
    problem = Problem.from_spec(spec)
    problem.require_path()
    if js.stdout:
        ui.configure(data_on_stdout=True)
    with ui.status(f"bang-bang reference (reachability, N = {BANG_GRID})"):
        bang = _bang_bang(problem)
    if bang.status != Status.OPTIMAL:
        ui.warn(_fail_line(bang))
        bang_ref = None
    else:
        bang_ref = bang
    sweep = sorted(rates) if rates is not None and len(rates) > 1 else None
    bounds = sweep or ([rates[0]] if rates else [None])
    results = []
    prev = None  # a sweep starts each bound from the previous (smaller) bound's solution
    for R in bounds:
        with ui.status(f"smooth-{args.method} on {problem.name}, R = {R if R else 'spec'}"):
            r = smooth(problem, rate=R, knots=args.knots, method=args.method, free_ends=args.free_ends,
                       reference=bang_ref, warm_start=prev)
        if r.status == Status.OPTIMAL and r.certificate.ok:
            prev = r
        results.append((R, r))
        if r.status != Status.OPTIMAL or not r.certificate.ok:
            ui.warn(_fail_line(r))
    ui.print_table(*_table(results, bang, f"{problem.name}: smooth minimum time ({args.method})"))
    info = _info(problem, path)
    with target.staging() as out:
        _write(args, problem, info, results, bang, bang_ref, sweep, out)
    payload = _payload(info, results, bang, sweep)
    if js:
        js.write(payload)
    ui.say(f"results in {target.path}/")
    return 0 if all(r.status == Status.OPTIMAL and r.certificate.ok for _, r in results) else 1


def _payload(info, results, bang, sweep) -> dict:
    if sweep is None:
        R, r = results[0]
        return {"problem": info, "rate": R, **r.summary(), **status_keys(r),
                "bang_bang": {**bang.summary(), **status_keys(bang)}}
    return {"problem": info, "bang_bang": {**bang.summary(), **status_keys(bang)},
            "tradeoff": [dict(r.summary(), rate=R, **status_keys(r)) for R, r in results]}


def _write(args, problem, info, results, bang, bang_ref, sweep, out: Path) -> None:
    """Every file of the run into ``out`` (the staging directory)."""
    payload = _payload(info, results, bang, sweep)
    if sweep is None:
        R, r = results[0]
        write_json(out / "smooth.json", payload)
        if r.status == Status.OPTIMAL:
            _save_samples(r, out / f"samples_{r.solver}.npz")
        if bang.status == Status.OPTIMAL:
            bang.save_samples(out / f"samples_{bang.solver}.npz")
        if getattr(args, "export", None) and r.status == Status.OPTIMAL:
            _export(r, problem, args, out)
        if not args.no_plots and r.status == Status.OPTIMAL:
            from ..plots import smooth as ps

            ps.phase_plane(r, bang_ref, out / "smooth_phase_plane.png", f"{problem.name}: phase plane")
            if problem.has_tendons:
                ps.tensions(r, bang_ref, problem.model.tendon_names, problem.tension_box(),
                            out / "smooth_tensions.png", f"{problem.name}: smooth vs bang-bang tendon forces")
                ps.rates(r, problem.model.tendon_names, r.extra.get("rate_bound"), out / "tension_rates.png",
                         f"{problem.name}: tension rates ({r.solver})")
    else:
        rows = [_row(R, r) for R, r in results]
        with open(out / "smooth_tradeoff.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        write_json(out / "smooth_tradeoff.json", payload)
        if not args.no_plots:
            from ..plots import smooth as ps

            ps.tradeoff(np.array([row["rate"] for row in rows], float),
                        np.array([row["duration"] if row["certified"] else np.nan for row in rows], float),
                        bang.duration if bang.status == Status.OPTIMAL else math.nan,
                        out / "smooth_tradeoff.png", f"{problem.name}: minimum time against the tension-rate bound")


MAX_EXPORT = 2_000_000  # samples of --export


def _export(r: Result, problem: Problem, args, out: Path) -> None:
    """trajectory_<solver>.csv|json from the result's own representation (tot.smoothing.motion)."""
    if args.dt is not None and r.duration / args.dt > MAX_EXPORT:
        raise SpecError(f"--dt: {args.dt:g} s gives {r.duration / args.dt:.3g} samples over T = {r.duration:.4g} s; "
                        f"at most {MAX_EXPORT:.0e}")
    samples = r.trajectory(problem).resample(dt=args.dt)
    f = out / f"trajectory_{r.solver}.{args.export}"
    samples.write_csv(f) if args.export == "csv" else samples.write_json(f)
    ui.say(f"{r.solver}: {len(samples)} samples, dt = {samples.meta['dt']:.4g} s -> {f.name}")


def _row(R, r: Result) -> dict:
    return {"rate": R, "duration": r.duration if r.status == Status.OPTIMAL else float("nan"),
            "bang_bang_duration": r.extra.get("bang_bang_duration", float("nan")),
            "max_rate": r.extra.get("max_rate", float("nan")), "max_violation": r.extra.get("max_violation", float("nan")),
            "status": r.status.value, "certified": bool(r.certificate.ok), "method": r.extra.get("method", ""),
            "knots": r.grid, "solve_time_s": r.solve_time_s}


def _table(results, bang: Result, title: str):
    """(title, columns, rows) for ui.print_table: the solver's verdict beside its certificate."""
    from .ui import Col

    cols = [Col("rate R", "N/s"), Col("status", right=False), Col("duration", "s"), Col("certified", right=False),
            Col("vs bang-bang", "%", drop=1), Col("max rate / R", "-", drop=2), Col("violation", "N", drop=3),
            Col("solve", "s", drop=2)]
    rows = []
    for R, r in results:
        ok = has_duration(r)
        rel = (r.duration / bang.duration - 1) if ok and bang.status == Status.OPTIMAL else math.nan
        rows.append([f"{R:g}" if R else "spec", solver_status(r), f"{r.duration:.7g}" if ok else "-",
                     ("yes" if certified(r) else "uncertified") if ok else "-",
                     f"{100 * rel:+.2f}" if math.isfinite(rel) else "-",
                     f"{r.extra.get('max_rate', math.nan):.7f}" if ok else "-",
                     f"{r.certificate.max_violation:.2e}" if ok else "-", f"{r.solve_time_s:.2f}"])
    return title, cols, rows
