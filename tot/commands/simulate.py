"""``tot simulate``: track a minimum-time (or smooth) reference on a perturbed plant (Sec. 6).

``--reference smooth`` bounds the tension rates by ``--tension-rate R``, else the spec's
limits.tension_rate / tau_rate, else the default R = DEFAULT_RATE_PER_FY f_y per second (a tendon
may swing over its whole range 0..f_y in a tenth of a second; printed when used).
``--control-rate`` is the control loop's rate (``--rate``, its former name, still works)."""
from __future__ import annotations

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


def run(args) -> int:
    """The implementation lives in tot.commands._simulate (heavy imports: loaded only when run)."""
    from ._simulate import run as _run

    return _run(args)
