"""Implementation of ``tot simulate`` (see tot.commands.simulate)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import SpecError, TotError
from ..output import JsonTarget, OutputDir, safe_name
from ..problem import Problem
from ..result import Status, write_json
from ..validate import check_grid
from . import ui
from .common import load

CONTROLLER_CHOICES = ("open-loop", "nominal", "robust", "all")




def _smoothing():
    try:
        from ..smoothing import smooth  # lazy: tot.smoothing comes with issue 11 (branch smooth)
    except ImportError as err:
        if err.name not in ("tot.smoothing", "tot"):
            raise
        raise TotError("--reference smooth needs tot.smoothing (issue 11), which this installation "
                       "does not have; use --reference bang-bang") from None
    return smooth


def reference_for(problem: Problem, kind: str, solver: str = "reachability", grid: int = 1000,
                  tension_rate: float | None = None):
    """The bang-bang (minimum-time) or smooth reference Result; TotError if it cannot be had."""
    if kind == "smooth":
        tension_rate = default_tension_rate(problem, tension_rate)
        try:
            ref = _smoothing()(problem, rate=tension_rate)
        except SpecError as err:
            if tension_rate is None and "rate" in str(err):
                raise SpecError("--reference smooth: no tension-rate bound; give --tension-rate R [N/s] "
                                "or limits.tension_rate in the spec") from None
            raise
    else:
        from ..solvers.base import get_solver

        ref = get_solver(solver).solve(problem, grid=grid)
    if ref.status != Status.OPTIMAL:
        raise TotError(f"{problem.name}: {kind} reference {ref.status.value}: {ref.message}")
    return ref


def default_tension_rate(problem: Problem, given: float | None) -> float | None:
    """``given``, else None when the spec bounds the rates, else the documented default
    DEFAULT_RATE_PER_FY max(f_y) [N/s] (printed)."""
    from .simulate import DEFAULT_RATE_PER_FY

    if given is not None or problem.tension_rate is not None or problem.tau_rate is not None:
        return given
    if not problem.has_tendons:
        return None  # no tendons: the spec's tau_rate is needed (the error below says so)
    R = DEFAULT_RATE_PER_FY * float(np.max(problem.model.t_max))
    ui.note(f"--reference smooth: tension rates |dt/dt| <= {R:.4g} N/s (the default {DEFAULT_RATE_PER_FY:g} "
            "f_y per second; --tension-rate R or limits.tension_rate to choose)")
    return R


def _lag_plan(problem: Problem, args, T_a: float):
    """The problem to plan a smooth reference in: with a tendon lag whose inverse is fed forward,
    the box shrunk by T_a R (``tot.control.reference.lag_margin``), so the commands
    u = t + T_a tdot stay inside the spec's box (printed); else the problem itself. Returns
    (problem to plan, the --tension-rate to plan with)."""
    from ..control.reference import lag_margin

    feeds = T_a > 0 and not args.no_lag_feedforward and args.hold == "average" and args.control_rate > 0
    if args.reference != "smooth" or not feeds or args.no_lag_headroom:
        return problem, args.tension_rate
    rate = default_tension_rate(problem, args.tension_rate)
    bound = rate if rate is not None else problem.tension_rate
    if bound is None:
        ui.note("--reference smooth: no tension-rate bound, so no headroom for the lag inverse is reserved")
        return problem, rate
    delta = lag_margin(problem, T_a, bound)
    ui.note(f"--reference smooth: planned with margin {delta:.4g} (the box shrunk by T_a R = "
            f"{T_a * float(np.max(bound)):.4g} N each side) so that the lag inverse t + T_a tdot stays inside it "
            "(--no-lag-headroom: plan in the spec's box)")
    return problem.replace(margin=delta), rate


def _check(args) -> None:
    for flag, v, lo in (("--uncertainty", args.uncertainty, 0), ("--disturbance", args.disturbance, 0),
                        ("--control-rate", args.control_rate, 0)):
        if not math.isfinite(v) or v < lo:
            raise SpecError(f"{flag}: must be a finite number >= {lo}, got {v}")
    if args.uncertainty >= 1:
        raise SpecError(f"--uncertainty: must be below 1, got {args.uncertainty}")
    if args.bandwidth is not None and not (args.bandwidth > 0 and math.isfinite(args.bandwidth)):
        raise SpecError(f"--bandwidth: must be positive, got {args.bandwidth}")
    if args.tendon_lag is not None and not (args.tendon_lag >= 0 and math.isfinite(args.tendon_lag)):
        raise SpecError(f"--tendon-lag: must be >= 0, got {args.tendon_lag}")
    if args.initial_error is not None and not math.isfinite(args.initial_error):
        raise SpecError(f"--initial-error: must be a finite number, got {args.initial_error}")
    if args.eps is not None and not (args.eps > 0 and math.isfinite(args.eps)):
        raise SpecError(f"--eps: must be positive, got {args.eps}")
    check_grid(args.grid, "--grid")


def _kd(text):
    if text is None or text == "auto":
        return "auto"
    try:
        v = float(text)
    except ValueError:
        raise SpecError(f"--kd: a number or 'auto', got {text!r}") from None
    if not (v >= 0 and math.isfinite(v)):
        raise SpecError(f"--kd: must be >= 0, got {text!r}")
    return v


# (name, unit, stats key, format, drop order when the terminal is narrow; 0: never)
TABLE_KEYS = (("max |z|", "rad|m", "max_tracking_error", ".3g", 0),
              ("final |z|", "rad|m", "final_tracking_error", ".3g", 0),
              ("clipped", "samples", "clipped_steps", "d", 2), ("min gamma", "N", "min_margin", ".3g", 1),
              ("max S", "-", "max_saturation", ".3f", 0), ("|k_d|", "N|N m", "kd", ".3g", 3),
              ("(5) ratio", "-", "gain_condition", ".3g", 3), ("V1 incr.", "J", "lyapunov_increase", ".2g", 4),
              ("max dt/dt", "N/s", "max_tension_rate", ".3g", 2))


def table(sims, title: str):
    """(title, columns, rows) for ui.print_table: every column with its unit (|z| in the units
    of the coordinates: rad, or m for free bars; gamma the smallest tension margin)."""
    from .ui import Col

    cols = [Col("controller", right=False), Col("allocator", right=False),
            *(Col(name, unit, drop=d) for name, unit, _, _, d in TABLE_KEYS)]
    rows = []
    for s in sims:
        row = [s.controller, s.allocator]
        for _, _, key, fmt, _ in TABLE_KEYS:
            v = s.stats[key]
            row.append("-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt))
        rows.append(row)
    return title, cols, rows


def run(args) -> int:
    from ..control import simulate

    _check(args)
    kd = _kd(args.kd)
    if args.reference == "smooth":
        _smoothing()
    js = JsonTarget(args.json)  # output locations are checked before any model is built
    spec = load(args.spec)
    target = OutputDir(args.out, default=Path("tot_out") / safe_name(spec.name), owner="simulate")
    problem = Problem.from_spec(spec)
    problem.require_path()
    if args.margin is not None:
        if not (0 < args.margin <= 1):
            raise SpecError(f"--margin: must be in (0, 1], got {args.margin}")
        problem = problem.replace(margin=args.margin)
    T_a = args.tendon_lag if args.tendon_lag is not None else (
        1.0 / (2 * math.pi * args.bandwidth) if args.bandwidth else 0.0)
    if js.stdout:
        ui.configure(data_on_stdout=True)
    plan, rate = _lag_plan(problem, args, T_a)
    with ui.status(f"{args.reference} reference for {problem.name}"):
        ref = reference_for(plan, args.reference, args.solver, args.grid, rate)
    kinds = ("open-loop", "nominal", "robust") if args.controller == "all" else (args.controller,)
    sims = []
    for kind in kinds:
        with ui.status(f"simulating {kind} on {problem.name}"):
            sims.append(simulate(problem, ref, controller=kind, allocator=args.allocator,
                                 uncertainty=args.uncertainty, disturbance=args.disturbance,
                                 disturbance_kind=args.disturbance_kind, disturbance_freq=args.disturbance_freq,
                                 T_a=T_a, seed=args.seed, rate=args.control_rate or None, t_end=args.t_end,
                                 lam=args.lam, k_r=args.kr, eps=args.eps, kd=kd, kd_factor=args.kd_factor,
                                 hold=args.hold, lag_feedforward=not args.no_lag_feedforward,
                                 q0_offset=args.initial_error, robust_term=args.robust_term))
    for s in sims:
        s.config["plan_margin"] = plan.margin
        s.config["lag_headroom"] = bool(plan is not problem)
        if s.stats["kd_source"].startswith("tension headroom"):
            ui.note(f"{s.controller}: condition (5) cannot hold a priori (g_bar bound "
                    f"{s.stats['g_bar_apriori']:.3g} >= 1); |k_d| = {s.stats['kd']:.4g} from the tension "
                    "headroom of the plan (--kd to choose)")
    ui.print_table(*table(sims, f"{problem.name}: {args.reference} reference, P = {args.uncertainty}, "
                                f"D = {args.disturbance}, T_a = {T_a * 1e3:.3g} ms"))
    if len(sims) == 1:
        payload = sims[0].summary()
    else:
        payload = {"problem": problem.name, "reference": args.reference, "runs": [s.summary() for s in sims]}
    with target.staging() as out:
        write_json(out / "simulate.json", payload)
        for s in sims:
            np.savez_compressed(out / f"sim_{s.controller}.npz", time=s.time, q=s.q, q_d=s.q_d, z=s.z, r=s.r,
                                V1=s.V1, t_cmd=s.t_cmd, t_applied=s.t_applied, t_plan=s.t_plan, S=s.S,
                                gamma=s.gamma)
        if not args.no_plots:
            from ..plots import control as pc

            for s in sims:
                pc.all_plots(s, problem.model, out, prefix=f"sim_{s.controller}_")
            if len(sims) > 1:
                pc.comparison(sims, out / "sim_comparison.png", f"{problem.name}: tracking error")
                pc.saturation(sims, out / "sim_saturation.png", f"{problem.name}: percent saturation")
    if js:
        js.write(payload)
    ui.say(f"results in {target.path}/")
    return 0
