"""``tot smooth``: smooth minimum-time trajectories with bounded tension rates (Sec. 8, eq. 9).

One rate bound: the smooth result, the bang-bang one it is warm started from, samples and three
plots. Several bounds (``--rate R1,R2,...``): the trade-off curve of minimum time against the
bound, as CSV and plot.
"""
from __future__ import annotations

def register(sub) -> None:
    p = sub.add_parser("smooth", help="smooth minimum-time trajectory with bounded tension rates")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator, Sec. 8)")
    p.add_argument("--rate", help="tension-rate bound R [N/s] (overrides limits.tension_rate); "
                                  "R1,R2,... computes the trade-off curve")
    p.add_argument("--knots", type=int, help="spline knots K (spline) or time intervals (time); "
                                             "default 40 / 100")
    p.add_argument("--method", choices=("spline", "time"), default="spline",
                   help="spline: b(s) as a cubic spline (the paper's method); time: direct transcription in time")
    p.add_argument("--free-ends", action="store_true",
                   help="let the optimizer choose the end tensions (default: the static allocation of q(0), q(1))")
    p.add_argument("--out", help="directory for result files and plots (default ./tot_out/<problem>)")
    p.add_argument("--json", help="write the summary to FILE")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run)


def run(args) -> int:
    """The implementation lives in tot.commands._smooth (heavy imports: loaded only when run)."""
    from ._smooth import run as _run

    return _run(args)
