"""``tot smooth``: smooth minimum-time trajectories with bounded tension rates (Sec. 8, eq. 9).

One rate bound: the smooth result, the bang-bang one it is warm started from, samples and three
plots. Several bounds (``--tension-rate R1,R2,...``): the trade-off curve of minimum time against
the bound, as CSV and plot. (``--rate`` is the former name of ``--tension-rate``: still accepted,
with a deprecation note.)
"""
from __future__ import annotations

def register(sub) -> None:
    p = sub.add_parser("smooth", help="smooth minimum-time trajectory with bounded tension rates")
    p.add_argument("spec", nargs="?", help="YAML problem spec (default: built-in two-link manipulator, Sec. 8)")
    p.add_argument("--tension-rate", metavar="R", help="tension-rate bound |dt/dt| <= R [N/s] (overrides "
                   "limits.tension_rate); R1,R2,... computes the trade-off curve")
    from .common import deprecated_alias

    deprecated_alias(p, "--rate", "--tension-rate")
    p.add_argument("--knots", type=int, help="spline knots K (spline) or time intervals (time); "
                                             "default 80 / 100")
    p.add_argument("--method", choices=("spline", "time"), default="spline",
                   help="spline: b = sdot^2 as a cubic spline in s (after the paper's sdot(s) spline); "
                        "time: direct transcription in time")
    p.add_argument("--free-ends", action="store_true",
                   help="let the optimizer choose the end tensions (default: the static allocation of q(0), q(1))")
    p.add_argument("--export", choices=("csv", "json"),
                   help="also write trajectory_<solver>.csv|json: the smooth result on a uniform time grid, "
                        "evaluated from its own representation (|dt/dt| <= R between samples too)")
    p.add_argument("--dt", type=float, help="time step of --export [s] (default: T / N, as many points as samples)")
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


def run(args) -> int:
    """Arguments and the spec's rate limits are checked first (a missing rate bound fails in
    well under a second); the implementation lives in tot.commands._smooth (heavy imports)."""
    from ..errors import SpecError
    from ..validate import NO_RATE, check_knots

    check_knots(args.knots)
    import math

    if args.dt is not None and not (args.dt > 0 and math.isfinite(args.dt)):
        raise SpecError(f"--dt: need a positive time step, got {args.dt}")
    if args.dt is not None and not args.export:
        raise SpecError("--dt: only with --export csv|json")
    if args.tension_rate is None and _no_rate_in_spec(args.spec):
        raise SpecError(NO_RATE)
    from ._smooth import run as _run

    return _run(args)
