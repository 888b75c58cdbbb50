"""Benchmark of tot.smoothing.smooth() as a user calls it (not a test; asserts nothing).

    python benchmarks/smooth.py                 # default problem and Plant 1, K scaling, cross-check
    python benchmarks/smooth.py --out FILE.md

Timed: ``smooth(problem, rate=R)`` end to end (the bang-bang reachability reference at N = 1000
included, as in ``tot smooth``), after the problem is built (model and path are not timed).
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
    ap.add_argument("--rate", type=float, default=1000.0)
    args = ap.parse_args()
    from tot.problem import Problem

    lines = ["# tot smooth benchmark", ""]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    lines += [f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}; "
              f"commit {commit}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
              f"load average {os.getloadavg()[0]:.1f}", ""]
    R = args.rate
    rows = ["| problem | method | K | R [N/s] | duration [s] | bang-bang [s] | max rate / R | certified | wall [s] | CPU [s] |",
            "|---|---|---|---|---|---|---|---|---|---|"]

    def add(name, r, wall):
        rows.append(f"| {name} | {r.extra.get('method')} | {r.grid} | {R:g} | {r.duration:.6f} | "
                    f"{r.extra.get('bang_bang_duration', float('nan')):.6f} | {r.extra.get('max_rate', float('nan')):.7f} | "
                    f"{'yes' if r.certificate.ok else 'NO'} | {wall[0]:.2f} | {wall[1]:.2f} |")
        print(rows[-1], flush=True)

    results = {}
    for name in ("two_link_pulley", "plant1"):
        p = Problem.from_file(ROOT / "problems" / f"{name}.yaml")
        for method, Ks in (("spline", (10, 20, 40, 80) if name == "two_link_pulley" else (20, 40)),
                           ("time", (50, 100, 200) if name == "two_link_pulley" else (100,))):
            for K in Ks:
                r, wall = _timed(p, rate=R, knots=K, method=method)
                results[(name, method, K)] = (r, wall)
                add(name, r, wall)
    lines += rows + [""]
    d = results
    sp, tm = d[("two_link_pulley", "spline", 40)][0], d[("two_link_pulley", "time", 100)][0]
    lines.append(f"two_link_pulley, R = {R:g}: spline K = 40 vs time N = 100: {sp.duration / tm.duration - 1:+.3%}; "
                 f"K 40 -> 80: {d[('two_link_pulley', 'spline', 80)][0].duration / sp.duration - 1:+.3%}; "
                 f"N 100 -> 200: {d[('two_link_pulley', 'time', 200)][0].duration / tm.duration - 1:+.3%}")
    lines.append("")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()
