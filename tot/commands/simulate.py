"""``tot simulate``: track a minimum-time (or smooth) reference on a perturbed plant (Sec. 6).

numpy, CasADi, pydantic and rich are imported inside the functions that use them (tot/cli.py:
the parser imports nothing heavy)."""
from __future__ import annotations

import math

CONTROLLER_CHOICES = ("open-loop", "nominal", "robust", "all")


def register(sub) -> None:
    p = sub.add_parser("simulate", help="closed-loop tracking under model error, disturbance and tendon bandwidth")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator, Sec. 8)")
    p.add_argument("--reference", choices=("bang-bang", "smooth"), default="bang-bang",
                   help="bang-bang: the minimum-time solution; smooth: tot.smoothing (rate-bounded)")
    p.add_argument("--solver", default="reachability", help="solver of the bang-bang reference (default reachability)")
    p.add_argument("--grid", type=int, default=1000, help="grid segments of the reference (default 1000)")
    p.add_argument("--margin", type=float, help="override the spec's margin delta for the reference")
    p.add_argument("--tension-rate", type=float, help="smooth reference: bound on |dt/dt| [N/s]")
    p.add_argument("--controller", choices=CONTROLLER_CHOICES, default="robust",
                   help="open-loop (the plan), nominal (k_d = 0), robust (Sec. 6), all (a comparison table)")
    p.add_argument("--allocator", choices=("least_squares", "minmax"),
                   help="null-space choice: eta_2 or eta_inf (default from the spec's allocation)")
    p.add_argument("--uncertainty", type=float, default=0.0, help="relative parameter error P of the plant")
    p.add_argument("--disturbance", type=float, default=0.0,
                   help="disturbance amplitude D, fraction of the peak planned |tau_i| per coordinate")
    p.add_argument("--disturbance-kind", choices=("constant", "sine", "noise"), default="sine")
    p.add_argument("--disturbance-freq", type=float, default=2.0, help="sine frequency / noise bandwidth [Hz]")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--bandwidth", type=float, help="tendon bandwidth [Hz]: T_a = 1 / (2 pi HZ) (default ideal)")
    g.add_argument("--tendon-lag", type=float, help="tendon time constant T_a [s] (0: ideal)")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz], zero-order hold; 0: continuous")
    p.add_argument("--kd", help="|k_d| [N or N m], or 'auto': --kd-factor times the bound of (5) (default)")
    p.add_argument("--kd-factor", type=float, default=1.5)
    p.add_argument("--lam", type=float, help="Lambda = LAM I [1/s] (default max(10, 5/T))")
    p.add_argument("--kr", type=float, help="K_r = KR diag(M_hat(q_d(0))) [1/s] (default max(10, 5/T))")
    p.add_argument("--eps", type=float, help="boundary layer of sat(r/eps) (default max(0.05, |k_d|/(5 k_r m_min)))")
    p.add_argument("--t-end", type=float, help="simulated time [s] (default reference duration + max(0.25 s, 25 %%))")
    p.add_argument("--seed", type=int, default=0, help="seed of the parameter error and the disturbance")
    p.add_argument("--out", help="directory for results and plots (default ./tot_out/<problem>)")
    p.add_argument("--json", help="write the summary to FILE")
    p.add_argument("--no-plots", action="store_true")
    p.set_defaults(func=run)


def reference_for(problem, kind: str, solver: str = "reachability", grid: int = 1000,
                  tension_rate: float | None = None):
    """The bang-bang (minimum-time) or smooth reference Result; TotError if it cannot be had."""
    from ..errors import SpecError, TotError
    from ..result import Status

    if kind == "smooth":
        from ..smoothing import smooth

        try:
            ref = smooth(problem, rate=tension_rate)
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
    from ..errors import SpecError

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
    from ..errors import SpecError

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


def table(sims, title: str):
    from rich.table import Table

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
    _check(args)
    kd = _kd(args.kd)
    from pathlib import Path

    import numpy as np
    from rich.console import Console

    from ..control import simulate
    from ..errors import SpecError
    from ..output import JsonTarget, OutputDir, safe_name
    from ..problem import Problem
    from ..result import write_json
    from .common import load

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
