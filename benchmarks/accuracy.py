"""Issue 13: error against N for every solver, on references built without tot's solvers.

    python benchmarks/accuracy.py [--quick] [--out benchmarks/accuracy_results.md]

References: 1-DOF closed form / quadrature cases of tests/references.py (exact); for the shipped
problems the integrator's continuous optimum (``duration_optimum``) and, independently, the
Richardson extrapolation 2 T(2N) - T(N) of the reachability solver at its two largest N.
For each grid solver: relative error at every N, the observed order log2(e(N/2) / e(N)), the
``duration_error_estimate`` relative to the true error, certificate, time. Integrator: its
optimum's error, the end time of its exact trajectory (output="exact") against its duration,
independence of --grid, time (``Solver.profile``; the machine is shared, times vary).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from references import CASES  # noqa: E402
from tot.problem import Problem  # noqa: E402
from tot.solvers.base import get_solver  # noqa: E402

SHIPPED = ("fig2_system1", "fig2_system2", "tangent_switch", "singular_switch", "robot6_vel_acc",
           "two_link_pulley", "plant1", "plant2")
REF_CASES = ("pulley_free", "pulley_ls", "anchors_free", "anchors_ls")


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "accuracy_results.md"))
    ap.add_argument("--only", nargs="*")
    args = ap.parse_args()
    Ns = (250, 500, 1000) if args.quick else (250, 500, 1000, 2000, 4000)
    Ncol = (250, 500, 1000)
    rows, irows = [], []
    cases = [(n, CASES[n].problem(), CASES[n].duration, "quadrature") for n in REF_CASES]
    cases += [(n, Problem.from_file(ROOT / "problems" / f"{n}.yaml"), None, "") for n in SHIPPED]
    if args.only:
        cases = [c for c in cases if c[0] in args.only]
    integ = get_solver("integrator")
    for name, p, ref, kind in cases:
        prof, t_int = _timed(lambda: integ.profile(p, 1000))
        T_int = prof.extra["duration_optimum"]
        T37 = integ.profile(p, 37).extra["duration_optimum"]
        ex = integ.profile(p, 100, output="exact", max_samples=0)
        res = {}
        for solver, grid in (("reachability", Ns), ("collocation", Ncol)):
            for N in grid:
                r, el = _timed(lambda: get_solver(solver).solve(p, grid=N))
                res[solver, N] = (r, el)
        if ref is None:
            r1, r2 = res["reachability", Ns[-2]][0].duration, res["reachability", Ns[-1]][0].duration
            ref, kind = 2 * r2 - r1, "Richardson (reachability)"
        irows.append((name, kind, ref, T_int / ref - 1, abs(T37 / T_int - 1), abs(ex.time[-1] - ex.duration)
                      / ex.duration, len(ex.s), t_int))
        for (solver, N), (r, el) in res.items():
            err = r.duration / ref - 1
            prev = res.get((solver, N // 2))
            order = (math.log2((prev[0].duration / ref - 1) / err) if prev and err > 0 and
                     prev[0].duration / ref - 1 > 0 else float("nan"))
            est = r.extra.get("duration_error_estimate", float("nan")) / ref
            rows.append((name, solver, N, err, order, est, r.certificate.ok, el))
        print(name, "done", flush=True)
    lines = ["# Accuracy (issue 13): error against N", "",
             f"Machine: this shared 2-core box (load ~10 during the run); command `python benchmarks/accuracy.py"
             f"{' --quick' if args.quick else ''}`.", "",
             "## Integrator (continuous optimum)", "",
             "| problem | reference | T_ref [s] | integrator error | grid 37 vs 1000 | exact trajectory: end time - duration (rel.) | samples (exact, grid 100) | time [s] |",
             "|---|---|---|---|---|---|---|---|"]
    for n, kind, ref, e, g, d, ns, t in irows:
        lines.append(f"| {n} | {kind} | {ref:.12g} | {e:+.2e} | {g:.1e} | {d:.1e} | {ns} | {t:.2f} |")
    lines += ["", "## Grid solvers", "",
              "error = T(N) / T_ref - 1 (certified trajectories: never below the optimum); order = log2(e(N/2) / e(N)); "
              "estimate = duration_error_estimate / T_ref (from N and N/2).", "",
              "| problem | solver | N | error | order | estimate | certified | time [s] |", "|---|---|---|---|---|---|---|---|"]
    for n, s, N, e, o, est, ok, t in rows:
        lines.append(f"| {n} | {s} | {N} | {e:+.2e} | {o:.2f} | {est:+.2e} | {'yes' if ok else 'NO'} | {t:.2f} |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
