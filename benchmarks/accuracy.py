"""Issue 13: error against N for every solver, on references built without tot's solvers.

    python benchmarks/accuracy.py [--quick] [--out benchmarks/accuracy_results.md]

References: 1-DOF closed form / quadrature cases of tests/references.py (exact); for the shipped
problems the integrator's continuous optimum (``duration_optimum``, an independent method) and,
as a check on it, the second-order Richardson extrapolation T(4000) + (T(4000) - T(2000)) / 3 of
reachability's default scheme. For each grid solver and scheme ("linear": second order, the
default; "constant": first order, the former scheme): relative error at every N, the observed
order log2(e(N/2) / e(N)), the ``duration_error_estimate`` relative to T_ref, certificate, time.
Integrator: its optimum's error, the end time of its exact trajectory (output="exact") against
its duration, independence of --grid, time (``Solver.profile``; the machine is shared, times
vary). Also: reachability against collocation on the same discrete problem at N = 1000.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import numpy as np  # noqa: E402
from references import CASES  # noqa: E402
from tot.problem import Problem  # noqa: E402
from tot.solvers.base import get_solver  # noqa: E402

SHIPPED = ("fig2_system1", "fig2_system2", "tangent_switch", "singular_switch", "robot6_vel_acc",
           "two_link_pulley", "three_link_redundant", "plant1", "plant2")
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
    rows, irows, agree = [], [], []
    cases = [(n, CASES[n].problem(), CASES[n].duration, "quadrature") for n in REF_CASES]
    exact = {"fig2_system1": (CASES["pulley_free"].duration, "closed form"),
             "fig2_system2": (CASES["fig2_system2"].duration, "quadrature")}
    cases += [(n, Problem.from_file(ROOT / "problems" / f"{n}.yaml"), *exact.get(n, (None, ""))) for n in SHIPPED]
    if args.only:
        cases = [c for c in cases if c[0] in args.only]
    integ = get_solver("integrator")
    for name, p, ref, kind in cases:
        prof, t_int = _timed(lambda: integ.profile(p, 1000))
        T_int = prof.extra["duration_optimum"]
        T37 = integ.profile(p, 37).extra["duration_optimum"]
        ex = integ.solve(p, grid=100, output="exact", max_samples=0)
        res = {}
        for solver, scheme, grid in (("reachability", "linear", Ns), ("reachability", "constant", Ns),
                                     ("collocation", "linear", Ncol), ("collocation", "constant", Ncol[:2])):
            for N in grid:
                r = get_solver(solver).solve(p, grid=N, scheme=scheme)
                res[solver, scheme, N] = (r, r.solve_time_s)
        t2, t4 = (res["reachability", "linear", N][0].duration for N in Ns[-2:])
        rich = t4 + (t4 - t2) / 3  # second order
        if ref is None:
            ref, kind = T_int, "integrator"
        irows.append((name, kind, ref, T_int / ref - 1, rich / ref - 1, abs(T37 / T_int - 1),
                      abs(ex.time[-1] - ex.duration) / ex.duration, ex.certificate.max_violation_rel, len(ex.s), t_int))
        for (solver, scheme, N), (r, el) in res.items():
            err = r.duration / ref - 1
            prev = res.get((solver, scheme, N // 2))
            order = (math.log2((prev[0].duration / ref - 1) / err) if prev and err > 0 and
                     prev[0].duration / ref - 1 > 0 else float("nan"))
            est = r.extra.get("duration_error_estimate", float("nan")) / ref
            rows.append((name, solver, scheme, N, err, order, est, r.certificate.ok, el))
        rl, cl = res["reachability", "linear", 1000][0], res["collocation", "linear", 1000][0]
        agree.append((name, cl.duration / rl.duration - 1, float(np.max(np.abs(cl.sdot - rl.sdot)) / np.max(rl.sdot))))
        print(name, "done", flush=True)
    lines = ["# Accuracy (issue 13): error against N", "",
             f"Machine: this shared 2-core box (load {os.getloadavg()[0]:.1f} at the end of the run); command "
             f"`python benchmarks/accuracy.py{' --quick' if args.quick else ''}`.", "",
             "## Integrator (continuous optimum) and the references", "",
             "T_ref: the closed form / quadrature where there is one, else the integrator's duration_optimum. "
             "`integrator error`: duration_optimum / T_ref - 1; `Richardson`: reachability (scheme linear) "
             f"extrapolated from N = {Ns[-2]}, {Ns[-1]} (second order), / T_ref - 1; `grid 37 vs 1000`: |T(37) / T(1000) - 1|; "
             "`exact output`: output=\"exact\" at grid 100 (no certificate refinement): |end time - duration| / duration, "
             "the certificate's tension excess / f_y on its chords, and its sample count; time: Solver.profile at grid 1000.", "",
             "| problem | reference | T_ref [s] | integrator error | Richardson | grid 37 vs 1000 | exact output: end time vs duration | exact output: chord excess / f_y | samples | time [s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for n, kind, ref, e, ri, g, d, v, ns, t in irows:
        lines.append(f"| {n} | {kind} | {ref:.12g} | {e:+.2e} | {ri:+.2e} | {g:.1e} | {d:.1e} | {v:.1e} | {ns} | {t:.2f} |")
    lines += ["", "## Grid solvers", "",
              "scheme `linear` (default): a linear on each segment, b quadratic, second order; `constant`: constant a, "
              "b linear, first order (the former scheme; toppra's). Rows at start, middle and end of every segment in both. "
              "error = T(N) / T_ref - 1 (certified trajectories: never below the optimum); order = log2(e(N/2) / e(N)); "
              "estimate = duration_error_estimate / T_ref (from N and N/2, with the scheme's order); time: solve_time_s "
              "(Solver.profile, includes the N/2 solve; collocation includes its reachability warm start).", "",
              "| problem | solver | scheme | N | error | order | estimate | certified | time [s] |", "|---|---|---|---|---|---|---|---|---|"]
    for n, s, sc, N, e, o, est, ok, t in rows:
        lines.append(f"| {n} | {s} | {sc} | {N} | {e:+.2e} | {o:.2f} | {est:+.2e} | {'yes' if ok else 'NO'} | {t:.2f} |")
    worst = {}
    for n, s, sc, N, e, o, est, ok, t in rows:
        if N == 1000:
            worst.setdefault((s, sc), []).append((e, n))
    lines += ["", "## At N = 1000: worst error over all cases", "", "| solver | scheme | worst error | on | all certified |",
              "|---|---|---|---|---|"]
    for (s, sc), es in worst.items():
        e, n = max(es)
        oks = all(r[7] for r in rows if r[1] == s and r[2] == sc)
        lines.append(f"| {s} | {sc} | {e:+.2e} | {n} | {'yes' if oks else 'NO'} |")
    lines += ["", "## Reachability against collocation on the same discrete problem (scheme linear, N = 1000)", "",
              "T_collocation / T_reachability - 1 (IPOPT at its default tol 1e-9, objective scaled) and max |sdot difference| / max sdot.", "",
              "| problem | duration | sdot |", "|---|---|---|"]
    for n, d, v in agree:
        lines.append(f"| {n} | {d:+.2e} | {v:.1e} |")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
