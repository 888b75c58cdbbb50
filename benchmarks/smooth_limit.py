"""The large-R limit of tot smooth: the gap to bang-bang against R / R_0 (not a test).

    python benchmarks/smooth_limit.py [--out FILE.md] [--quick]

R_0 = max_j (hi_j - lo_j) / T_bb (tot.smoothing.rate_scale): a rest-to-rest motion meets every
R > 0, so the "smallest feasible bound" of issue 11 does not exist; R_0 is the scale. For each
R / R_0 the duration is computed at two resolutions (spline K = 80 / 160, time grid N = 200)
to separate the resolution error from the true rate-limited cost; fig2_system1 also against
its closed forms (static ends: T = Tj + sqrt(Tj^2 + 4 D / A), Tj = A / Jk; free ends:
T = 2 sqrt(tau^2 / 3 + D / A), tau = A / Jk).
"""
from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def fig2_closed_form(R, free_ends, r=0.1, J=0.25, D=math.pi / 2, f_y=100.0):
    A, Jk = r * f_y / J, 2 * r * R / J
    tau = A / Jk
    if free_ends:
        return 2 * math.sqrt(tau ** 2 / 3 + D / A)
    if D >= 2 * A ** 3 / Jk ** 2:
        return tau + math.sqrt(tau ** 2 + 4 * D / A)
    return 4 * (D / (2 * Jk)) ** (1 / 3)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "smooth_limit_results.md"))
    ap.add_argument("--quick", action="store_true", help="fig2_system1 only")
    args = ap.parse_args()
    from tot.problem import Problem
    from tot.smoothing import rate_scale, smooth
    from tot.smoothing.common import make_setup
    from tot.solvers.base import get_solver

    lines = ["# tot smooth: the gap to bang-bang as R grows", "",
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; load average {os.getloadavg()[0]:.1f}", "",
             "| problem | ends | R / R_0 | R [N/s] | closed form | spline K=80 | spline K=160 | time N=200 | "
             "gap K=80 | gap K=160 | gap time | gap closed form |", "|" + "---|" * 12]
    cases = [("fig2_system1", False), ("fig2_system1", True)]
    if not args.quick:
        cases += [("two_link_pulley", False), ("two_link_pulley", True)]
    for name, free in cases:
        p = Problem.from_file(ROOT / "problems" / f"{name}.yaml")
        bang = get_solver("reachability").solve(p, grid=1000)
        R0 = rate_scale(make_setup(p, 1.0, free), bang.duration)
        for ratio in (1, 3, 10, 30, 100):
            R = ratio * R0
            row = {}
            for key, kw in (("K80", dict(knots=80)), ("K160", dict(knots=160)), ("N200", dict(method="time", knots=200))):
                r = smooth(p, rate=R, free_ends=free, reference=bang, **kw)
                row[key] = r.duration if r.status.value == "optimal" and r.certificate.ok else math.nan
            cf = fig2_closed_form(R, free) if name == "fig2_system1" else math.nan
            gap = {k: v / bang.duration - 1 for k, v in row.items()}
            fmt = lambda x: "-" if not math.isfinite(x) else f"{x:.6f}"  # noqa: E731
            pct = lambda x: "-" if not math.isfinite(x) else f"{100 * x:.3f} %"  # noqa: E731
            lines.append(f"| {name} | {'free' if free else 'static'} | {ratio} | {R:.1f} | {fmt(cf)} | {fmt(row['K80'])} | "
                         f"{fmt(row['K160'])} | {fmt(row['N200'])} | {pct(gap['K80'])} | {pct(gap['K160'])} | "
                         f"{pct(gap['N200'])} | {pct(cf / bang.duration - 1)} |")
            print(lines[-1], flush=True)
        lines.append(f"| {name} | {'free' if free else 'static'} | R_0 = {R0:.2f} N/s, T_bb = {bang.duration:.6f} s |"
                     + " |" * 9)
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
