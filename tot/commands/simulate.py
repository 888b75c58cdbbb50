"""``tot simulate``: track a minimum-time (or smooth) reference on a perturbed plant (Sec. 6).

``--reference smooth`` bounds the tension rates by ``--tension-rate R``, else the spec's
limits.tension_rate / tau_rate, else the default R = DEFAULT_RATE_PER_FY f_y per second (a tendon
may swing over its whole range 0..f_y in a tenth of a second; printed when used).
``--control-rate`` is the control loop's rate (``--rate``, its former name, still works)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import SpecError, TotError
from ..output import JsonTarget, OutputDir, safe_name
from ..validate import check_grid
from . import ui
from .common import load

if TYPE_CHECKING:
    from ..problem import Problem

CONTROLLER_CHOICES = ("open-loop", "nominal", "robust", "all")
DEFAULT_RATE_PER_FY = 10.0  # default tension-rate bound of --reference smooth: R = 10 max(f_y) per second


def register(sub) -> None:
    p = sub.add_parser("simulate", help="closed-loop tracking under model error, disturbance and tendon bandwidth")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator, Sec. 8)")
    p.add_argument("--reference", choices=("bang-bang", "smooth"), default="bang-bang",
                   help="bang-bang: the minimum-time solution; smooth: tot.smoothing (rate-bounded)")
    p.add_argument("--solver", default="reachability", help="solver of the bang-bang reference (default reachability)")
    p.add_argument("--grid", type=int, default=1000, help="grid segments of the reference (default 1000)")
    p.add_argument("--margin", type=float, help="override the spec's margin delta for the reference")
    p.add_argument("--tension-rate", type=float, metavar="R",
                   help="smooth reference: |dt/dt| <= R [N/s] (default: the spec's limits, else "
                        f"{DEFAULT_RATE_PER_FY:g} f_y per second)")
    p.add_argument("--controller", choices=CONTROLLER_CHOICES, default="robust",
                   help="open-loop (the plan), nominal (k_d = 0), robust (Sec. 6), all (a comparison table)")
    p.add_argument("--allocator", choices=("least_squares", "minmax"),
                   help="null-space choice: eta_2 or eta_inf (default from the spec's allocation)")
    p.add_argument("--uncertainty", type=float, default=0.0, help="relative parameter error P of the plant")
    p.add_argument("--disturbance", type=float, default=0.0,
                   help="disturbance amplitude D, fraction of the peak planned |tau_i| per coordinate")
    p.add_argument("--disturbance-kind", choices=("constant", "sine", "noise"), default="sine",
                   help="disturbance shape: constant, sine at --disturbance-freq (default), or band-limited noise")
    p.add_argument("--disturbance-freq", type=float, default=2.0, help="sine frequency / noise bandwidth [Hz]")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--bandwidth", type=float, help="tendon bandwidth [Hz]: T_a = 1 / (2 pi HZ) (default ideal)")
    g.add_argument("--tendon-lag", type=float, help="tendon time constant T_a [s] (0: ideal)")
    p.add_argument("--control-rate", type=float, default=1000.0, metavar="HZ",
                   help="control loop rate [Hz] (default 1000; what is held: --hold); 0: continuous")
    from .common import deprecated_alias

    deprecated_alias(p, "--rate", "--control-rate", type=float)
    p.add_argument("--hold", choices=("average", "sample"), default="average",
                   help="held over a control period: the plan's exact average there plus the feedback at t_k "
                        "(default), or the plan's value at t_k (sample)")
    p.add_argument("--no-lag-feedforward", action="store_true",
                   help="with a tendon lag: hold the plan itself, not its lag inverse t + T_a dt/dt")
    p.add_argument("--no-lag-headroom", action="store_true",
                   help="--reference smooth with a tendon lag: plan in the spec's box, not in the box shrunk by "
                        "T_a R that keeps the lag inverse inside it")
    p.add_argument("--initial-error", type=float, metavar="Z0",
                   help="start the plant off the reference: q(0) = q_d(0) + Z0 in every coordinate [rad or m]")
    p.add_argument("--robust-term", choices=("sat", "sign"), default="sat",
                   help="u_r = k_d G_pinv sat(r / eps) (default) or the paper's discontinuous k_d G_pinv sgn(r)")
    p.add_argument("--kd", help="|k_d| [N or N m], or 'auto': --kd-factor times the a-priori bound of (5) "
                                "from P and D (default)")
    p.add_argument("--kd-factor", type=float, default=1.5,
                   help="with --kd auto: |k_d| = this factor times the a-priori bound of (5) (default 1.5)")
    p.add_argument("--lam", type=float, help="Lambda = LAM I [1/s] (default max(10, 5/T))")
    p.add_argument("--kr", type=float, help="K_r = KR diag(M_hat(q_d(0))) [1/s] (default max(10, 5/T))")
    p.add_argument("--eps", type=float, help="boundary layer of sat(r/eps) [rad/s or m/s] (default 0.05, "
                                             "independent of |k_d|)")
    p.add_argument("--t-end", type=float, help="simulated time [s] (default reference duration + max(0.25 s, 25 %%))")
    p.add_argument("--seed", type=int, default=0, help="seed of the parameter error and the disturbance")
    p.add_argument("--out", help="directory for results and plots (default ./tot_out/<problem>)")
    p.add_argument("--json", help="write the summary to FILE")
    p.add_argument("--no-plots", action="store_true")
    p.set_defaults(func=run)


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
    from ..result import Status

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
    import numpy as np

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
    import numpy as np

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
    """Check the flags (no heavy import yet), then build, simulate and write (imported here)."""
    import numpy as np

    from ..control import simulate
    from ..problem import Problem
    from ..result import write_json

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
