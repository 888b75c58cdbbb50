"""Before/after check of the speed work: every computed number stays the same.

    python benchmarks/compare.py --save before.json      (on the old code)
    python benchmarks/compare.py --compare before.json   (on the new code)

For every shipped problem with a path and each grid solver (reachability, integrator,
collocation) at a small and a medium grid: the duration, every certificate field, and the
node samples (q, qdot, qddot, tensions, saturation); also ``certify`` of one fixed profile.
``--compare`` prints the largest relative difference per problem and fails (exit 1) above
the tolerance (1e-12, relative to max(1, |value|)). Where the worst tension excess itself is
roundoff (at most 1e-12 of max f_y), its place (worst_s, worst_tendon) is not compared.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from dataclasses import asdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tot.certify import certify  # noqa: E402
from tot.problem import Problem  # noqa: E402
from tot.solvers.base import get_solver  # noqa: E402

SOLVERS = ("reachability", "integrator", "collocation")
GRIDS = (50, 400)
TOL = 1e-12


def _arr(x):
    x = np.asarray(x, dtype=float)
    return [None if not math.isfinite(v) else v for v in x.ravel().tolist()]


def collect(problems=None, solvers=SOLVERS) -> dict:
    out = {}
    for path in sorted((ROOT / "problems").glob("*.yaml")):
        if problems and path.stem not in problems:
            continue
        problem = Problem.from_file(path)
        if problem.path is None:
            continue
        for solver in solvers:
            for N in GRIDS:
                if solver == "collocation" and N > 200 and problem.model.n > 10:
                    continue
                res = get_solver(solver).solve(problem, grid=N)
                key = f"{problem.name}/{solver}/{N}"
                rec = {"status": res.status.value, "duration": res.duration, "message": res.message,
                       "certificate": asdict(res.certificate)}
                if res.status.value == "optimal":
                    for f in ("sdot", "time", "q", "qdot", "qddot", "tensions", "saturation"):
                        rec[f] = _arr(getattr(res, f))
                    if solver == "reachability":
                        c = certify(problem, res.s, res.sddot, res.sdot**2)
                        rec["certify"] = asdict(c)
                out[key] = rec
                print(f"{key:45s} {res.status.value:10s} {res.duration:.12g} ok={res.certificate.ok}", flush=True)
    return out


def _diff(a, b) -> float:
    """Largest relative difference between two JSON values (inf if their kinds differ)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return math.inf
        return max([_diff(a[k], b[k]) for k in a] + [0.0])
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return math.inf
        return max([_diff(x, y) for x, y in zip(a, b)] + [0.0])
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or a is None or b is None:
        return 0.0 if a == b else math.inf
    a, b = float(a), float(b)
    if math.isnan(a) and math.isnan(b):
        return 0.0
    if a == b:
        return 0.0
    return abs(a - b) / max(1.0, abs(a))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", type=Path)
    g.add_argument("--compare", type=Path)
    ap.add_argument("--problems", nargs="*", help="only these problems (compare: only these keys)")
    ap.add_argument("--solvers", nargs="*", default=list(SOLVERS))
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    now = collect(args.problems, args.solvers)
    if args.save:
        args.save.write_text(json.dumps(now))
        return 0
    before = json.loads(args.compare.read_text())
    if args.problems or args.solvers != list(SOLVERS):
        before = {k: v for k, v in before.items() if k in now}
    now = json.loads(json.dumps(now))  # same float round trip as the saved file
    worst = 0.0
    for key in sorted(set(before) | set(now)):
        if key not in before:  # a problem added since: nothing to compare with
            print(f"{key}: new (not in the saved file)")
            continue
        if key not in now:
            print(f"{key}: only in the saved file")
            worst = math.inf
            continue
        for rec in (before[key], now[key]):  # where the worst "violation" is roundoff (<= 1e-12
            for f in ("certificate", "certify"):  # of max f_y), its place is arbitrary: not compared
                c = rec.get(f)
                if c and c["max_violation_rel"] is not None and c["max_violation_rel"] <= TOL:
                    c["worst_s"] = c["worst_tendon"] = "roundoff"
        d = {f: _diff(before[key][f], now[key].get(f)) for f in before[key]}
        w = max(d.values())
        worst = max(worst, w)
        bad = {f: v for f, v in d.items() if v > TOL}
        print(f"{key:45s} max rel diff {w:.2e}" + (f"  ABOVE {TOL:g}: {bad}" if bad else ""))
    print(f"worst relative difference {worst:.3e} (tolerance {TOL:g}):", "PASS" if worst <= TOL else "FAIL")
    return 0 if worst <= TOL else 1


if __name__ == "__main__":
    raise SystemExit(main())
