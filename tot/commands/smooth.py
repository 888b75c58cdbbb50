"""``tot smooth``: smooth minimum-time trajectories with bounded tension rates (Sec. 8, eq. 9).

One rate bound: the smooth result, the bang-bang one it is warm started from, samples and three
plots. Several bounds (``--rate R1,R2,...``): the trade-off curve of minimum time against the
bound, as CSV and plot. numpy, CasADi, pydantic and rich are imported inside the functions that
use them (tot/cli.py: the parser imports nothing heavy).
"""
from __future__ import annotations

import math

BANG_GRID = 1000  # segments of the bang-bang reference


def register(sub) -> None:
    p = sub.add_parser("smooth", help="smooth minimum-time trajectory with bounded tension rates")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator, Sec. 8)")
    p.add_argument("--rate", help="tension-rate bound R [N/s] (overrides limits.tension_rate); "
                                  "R1,R2,... computes the trade-off curve")
    p.add_argument("--knots", type=int, help="spline knots K (spline) or time intervals (time); "
                                             "default 80 / 100")
    p.add_argument("--method", choices=("spline", "time"), default="spline",
                   help="spline: b(s) as a cubic spline (the paper's method); time: direct transcription in time")
    p.add_argument("--free-ends", action="store_true",
                   help="let the optimizer choose the end tensions (default: the static allocation of q(0), q(1))")
    p.add_argument("--out", help="directory for result files and plots (default ./tot_out/<problem>)")
    p.add_argument("--json", help="write the summary to FILE")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run)


def _no_rate_in_spec(spec: str | None) -> bool:
    """A light pre-check (yaml only; no pydantic, casadi or model): True when the spec file (the
    built-in default problem when omitted) has neither limits.tension_rate nor limits.tau_rate.
    Anything unexpected returns False and leaves the verdict to the full spec loader."""
    try:
        from pathlib import Path

        import yaml

        if spec is None:
            path = Path(__file__).resolve().parent.parent.parent / "problems" / "two_link_pulley.yaml"
            if not path.exists():
                from importlib.resources import files

                path = Path(str(files("tot.problems").joinpath("two_link_pulley.yaml")))
        else:
            path = Path(spec)
        if not path.is_file() or path.stat().st_size > 1_000_000:
            return False
        data = yaml.load(path.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        limits = data.get("limits") if isinstance(data, dict) else None
        if limits is None:
            return isinstance(data, dict)
        return isinstance(limits, dict) and limits.get("tension_rate") is None and limits.get("tau_rate") is None
    except Exception:  # noqa: BLE001 - the full loader reports every problem with the spec
        return False


def _rates(text: str | None) -> list[float] | None:
    from ..errors import SpecError

    if text is None:
        return None
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise SpecError(f"--rate: expected positive numbers separated by commas, got {text!r}") from None
    if not vals or not all(math.isfinite(v) and v > 0 for v in vals):
        raise SpecError(f"--rate: rate bounds must be positive and finite, got {text!r}")
    return vals


def _bang_bang(problem):
    from ..result import Status
    from ..solvers.base import get_solver

    ref = get_solver("reachability").solve(problem, grid=BANG_GRID)
    if ref.status != Status.OPTIMAL:
        alt = get_solver("collocation").solve(problem, grid=BANG_GRID)
        if alt.status == Status.OPTIMAL:
            return alt
    return ref


def _save_samples(res, path) -> None:
    """The keys of ``Result.save_samples`` plus the tension rates, torque rates and jerk."""
    import numpy as np

    np.savez_compressed(path, s=res.s, sdot=res.sdot, sddot=res.sddot, sddot_end=res.sddot_end, mvc=res.mvc, time=res.time, q=res.q,
                        qdot=res.qdot, qddot=res.qddot, tensions=res.tensions, saturation=res.saturation,
                        tension_rates=res.extra.get("tension_rates", np.zeros((0, 0))),
                        tau_rates=res.extra.get("tau_rates", np.zeros((0, 0))),
                        jerk=res.extra.get("jerk", np.zeros(0)))


def _info(problem, path) -> dict:
    import numpy as np

    lo, hi = problem.tension_box() if problem.has_tendons else (np.zeros(0), np.zeros(0))
    return {"name": problem.name, "spec": str(path), "n": problem.model.n, "m": problem.model.m,
            "allocation": problem.allocation, "margin": problem.margin,
            "tension_bounds": [lo.tolist(), hi.tolist()], "tendons": list(problem.model.tendon_names)}


def _fail_line(r) -> str:
    where = f" (at s = {r.fail_s:.4g})" if r.fail_s is not None and "s =" not in r.message else ""
    return f"{r.solver}: {r.status.value}: {r.message}{where}"


def run(args) -> int:
    """Arguments and the spec's rate limits are checked before anything heavy is imported (a
    missing rate bound fails in well under a second), the output locations before any model is
    built."""
    from ..errors import SpecError

    rates = _rates(args.rate)
    if args.knots is not None and args.knots < 4:
        raise SpecError(f"--knots: need at least 4, got {args.knots}")
    if rates is None and _no_rate_in_spec(args.spec):
        raise SpecError("no rate bound: give --rate R or limits.tension_rate / limits.tau_rate in the spec")
    from pathlib import Path

    from rich.console import Console

    from ..output import JsonTarget, OutputDir, safe_name
    from ..problem import Problem
    from ..result import Status
    from ..smoothing import smooth
    from .common import load, spec_path

    js = JsonTarget(args.json)
    path = spec_path(args.spec)
    spec = load(args.spec)
    if rates is None and spec.limits.tension_rate is None and spec.limits.tau_rate is None:
        raise SpecError("no rate bound: give --rate R or limits.tension_rate / limits.tau_rate in the spec")
    target = OutputDir(args.out, default=Path("tot_out") / safe_name(spec.name), owner="smooth")
    problem = Problem.from_spec(spec)
    problem.require_path()
    console = Console(stderr=js.stdout)
    if not console.is_terminal:
        console = Console(width=150, stderr=js.stdout)
    with console.status(f"bang-bang reference (reachability, N = {BANG_GRID})"):
        bang = _bang_bang(problem)
    if bang.status != Status.OPTIMAL:
        console.print(f"[yellow]{_fail_line(bang)}[/yellow]")
        bang_ref = None
    else:
        bang_ref = bang
    sweep = sorted(rates) if rates is not None and len(rates) > 1 else None
    bounds = sweep or ([rates[0]] if rates else [None])
    results = []
    prev = None  # a sweep starts each bound from the previous (smaller) bound's solution
    for R in bounds:
        with console.status(f"[bold]smooth-{args.method}[/bold] on {problem.name}, R = {R if R else 'spec'}"):
            r = smooth(problem, rate=R, knots=args.knots, method=args.method, free_ends=args.free_ends,
                       reference=bang_ref, warm_start=prev)
        if r.status == Status.OPTIMAL and r.certificate.ok:
            prev = r
        results.append((R, r))
        if r.status != Status.OPTIMAL or not r.certificate.ok:
            console.print(f"[yellow]{_fail_line(r)}[/yellow]")
    console.print(_table(results, bang, f"{problem.name}: smooth minimum time ({args.method})"))
    info = _info(problem, path)
    with target.staging() as out:
        _write(args, problem, info, results, bang, bang_ref, sweep, out)
    payload = _payload(info, results, bang, sweep)
    if js:
        js.write(payload)
    console.print(f"results in {target.path}/")
    return 0 if all(r.status == Status.OPTIMAL and r.certificate.ok for _, r in results) else 1


def _payload(info, results, bang, sweep) -> dict:
    if sweep is None:
        R, r = results[0]
        return {"problem": info, "rate": R, **r.summary(), "bang_bang": bang.summary()}
    return {"problem": info, "bang_bang": bang.summary(),
            "tradeoff": [dict(r.summary(), rate=R) for R, r in results]}


def _write(args, problem, info, results, bang, bang_ref, sweep, out) -> None:
    """Every file of the run into ``out`` (the staging directory)."""
    import csv

    import numpy as np

    from ..result import Status, write_json

    payload = _payload(info, results, bang, sweep)
    if sweep is None:
        R, r = results[0]
        write_json(out / "smooth.json", payload)
        if r.status == Status.OPTIMAL:
            _save_samples(r, out / f"samples_{r.solver}.npz")
        if bang.status == Status.OPTIMAL:
            bang.save_samples(out / f"samples_{bang.solver}.npz")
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


def _row(R, r) -> dict:
    from ..result import Status

    return {"rate": R, "duration": r.duration if r.status == Status.OPTIMAL else float("nan"),
            "bang_bang_duration": r.extra.get("bang_bang_duration", float("nan")),
            "max_rate": r.extra.get("max_rate", float("nan")), "max_violation": r.extra.get("max_violation", float("nan")),
            "status": r.status.value, "certified": bool(r.certificate.ok), "method": r.extra.get("method", ""),
            "knots": r.grid, "solve_time_s": r.solve_time_s}


def _table(results, bang, title: str):
    from rich.table import Table

    from ..result import Status

    t = Table(title=title)
    for col in ("rate R [N/s]", "status", "duration [s]", "vs bang-bang", "max rate / R", "violation [N]",
                "certified", "solve [s]"):
        t.add_column(col, justify="left" if col == "status" else "right")
    for R, r in results:
        ok = r.status == Status.OPTIMAL
        rel = (r.duration / bang.duration - 1) if ok and bang.status == Status.OPTIMAL else math.nan
        t.add_row(f"{R:g}" if R else "spec", r.status.value, f"{r.duration:.6g}" if ok else "-",
                  f"{rel:+.2%}" if math.isfinite(rel) else "-",
                  f"{r.extra.get('max_rate', math.nan):.7f}" if ok else "-",
                  f"{r.certificate.max_violation:.2e}" if ok else "-", ("yes" if r.certificate.ok else "NO") if ok else "-",
                  f"{r.solve_time_s:.2f}")
    return t
