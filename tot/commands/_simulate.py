"""Implementation of ``tot simulate`` (see tot.commands.simulate)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from ..errors import SpecError, TotError
from ..output import JsonTarget, OutputDir, safe_name
from ..problem import Problem
from ..result import Status, write_json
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


def _check(args) -> None:
    for flag, v, lo in (("--uncertainty", args.uncertainty, 0), ("--disturbance", args.disturbance, 0),
                        ("--rate", args.rate, 0)):
        if not math.isfinite(v) or v < lo:
            raise SpecError(f"{flag}: must be a finite number >= {lo}, got {v}")
    if args.uncertainty >= 1:
        raise SpecError(f"--uncertainty: must be below 1, got {args.uncertainty}")
    if args.bandwidth is not None and not (args.bandwidth > 0 and math.isfinite(args.bandwidth)):
        raise SpecError(f"--bandwidth: must be positive, got {args.bandwidth}")
    if args.tendon_lag is not None and not (args.tendon_lag >= 0 and math.isfinite(args.tendon_lag)):
        raise SpecError(f"--tendon-lag: must be >= 0, got {args.tendon_lag}")
    if args.grid < 2:
        raise SpecError(f"--grid: need at least 2 segments, got {args.grid}")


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


TABLE_KEYS = (("max |z|", "max_tracking_error", ".3g"), ("final |z|", "final_tracking_error", ".3g"),
              ("clipped", "clipped_steps", "d"), ("min gamma [N]", "min_margin", ".3g"),
              ("max S", "max_saturation", ".3f"), ("|k_d|", "kd", ".3g"), ("(5) ratio", "gain_condition", ".3g"),
              ("V1 incr.", "lyapunov_increase", ".2g"), ("max dt/dt [N/s]", "max_tension_rate", ".3g"))


def table(sims, title: str) -> Table:
    t = Table(title=title)
    t.add_column("controller")
    t.add_column("allocator")
    for head, _, _ in TABLE_KEYS:
        t.add_column(head, justify="right")
    for s in sims:
        row = []
        for _, key, fmt in TABLE_KEYS:
            v = s.stats[key]
            row.append("-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt))
        t.add_row(s.controller, s.allocator, *row)
    return t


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
    console = Console(stderr=js.stdout)
    if not console.is_terminal:
        console = Console(width=160, stderr=js.stdout)
    with console.status(f"{args.reference} reference for {problem.name}"):
        ref = reference_for(problem, args.reference, args.solver, args.grid, args.tension_rate)
    kinds = ("open-loop", "nominal", "robust") if args.controller == "all" else (args.controller,)
    sims = []
    for kind in kinds:
        with console.status(f"simulating {kind} on {problem.name}"):
            sims.append(simulate(problem, ref, controller=kind, allocator=args.allocator,
                                 uncertainty=args.uncertainty, disturbance=args.disturbance,
                                 disturbance_kind=args.disturbance_kind, disturbance_freq=args.disturbance_freq,
                                 T_a=T_a, seed=args.seed, rate=args.rate or None, t_end=args.t_end,
                                 lam=args.lam, k_r=args.kr, eps=args.eps, kd=kd, kd_factor=args.kd_factor))
    console.print(table(sims, f"{problem.name}: {args.reference} reference, P = {args.uncertainty}, "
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
    console.print(f"results in {target.path}/")
    return 0
