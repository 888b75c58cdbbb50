"""Benchmark of tot.smoothing.smooth() as a user calls it (not a test; asserts nothing).

    python benchmarks/smooth.py                 # default problem and Plant 1 at R = 1000, 3000 N/s:
                                                # K = 20..160 (K doubling, time against K), time grid
    python benchmarks/smooth.py --out FILE.md

Timed: ``smooth(problem, rate=R)`` end to end (the bang-bang reachability reference at N = 1000
included, as in ``tot smooth``), after the problem is built (model and path are not timed) and
after one untimed warm-up call per problem (the first call of a process also loads tot's numba
kernels, about 1 s; ``tot smooth`` pays that once).
One run per configuration (the solves take seconds; this machine is shared, so the CPU time of
this process is reported beside the wall time: under load the wall time is several times larger).
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _timed(problem, **kw):
    from tot.smoothing import smooth

    t0, c0 = time.perf_counter(), time.process_time()
    r = smooth(problem, **kw)
    return r, (time.perf_counter() - t0, time.process_time() - c0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "smooth_results.md"))
    ap.add_argument("--rates", default="1000,3000", help="rate bounds [N/s], comma-separated")
    args = ap.parse_args()
    from tot.problem import Problem

    lines = ["# tot smooth benchmark", ""]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    lines += [f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}; "
              f"commit {commit}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
              f"load average {os.getloadavg()[0]:.1f}", ""]
    rows = ["| problem | method | K | R [N/s] | duration [s] | bang-bang [s] | max rate / R | certified | wall [s] | CPU [s] |",
            "|---|---|---|---|---|---|---|---|---|---|"]

    def add(name, R, r, wall):
        rows.append(f"| {name} | {r.extra.get('method')} | {r.grid} | {R:g} | {r.duration:.6f} | "
                    f"{r.extra.get('bang_bang_duration', float('nan')):.6f} | {r.extra.get('max_rate', float('nan')):.7f} | "
                    f"{'yes' if r.certificate.ok else 'NO'} | {wall[0]:.2f} | {wall[1]:.2f} |")
        print(rows[-1], flush=True)

    d = {}
    rates = [float(x) for x in args.rates.split(",")]
    for name in ("two_link_pulley", "plant1"):
        p = Problem.from_file(ROOT / "problems" / f"{name}.yaml")
        _timed(p, rate=rates[0], knots=8)  # first call: numba kernels loaded, CasADi warmed up (not reported)
        for R in rates:
            for method, Ks in (("spline", (20, 40, 80, 160)), ("time", (100, 200))):
                for K in Ks:
                    r, wall = _timed(p, rate=R, knots=K, method=method)
                    d[(name, R, method, K)] = (r, wall)
                    add(name, R, r, wall)
    lines += rows + [""]
    for name in ("two_link_pulley", "plant1"):
        for R in rates:
            T = {K: d[(name, R, "spline", K)][0].duration for K in (20, 40, 80, 160)}
            tm = d[(name, R, "time", 200)][0].duration
            lines.append(f"{name}, R = {R:g}: K 20 -> 40 {T[40] / T[20] - 1:+.3%}, 40 -> 80 {T[80] / T[40] - 1:+.3%}, "
                         f"80 -> 160 {T[160] / T[80] - 1:+.3%}; spline K = 80 vs time N = 200 {T[80] / tm - 1:+.3%}; "
                         f"N 100 -> 200 {tm / d[(name, R, 'time', 100)][0].duration - 1:+.3%}")
            lines.append("")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
