"""How building a model scales with bars and tendons (issue 29): time (wall and CPU) and peak
memory of parse + build_model + the symbolic derivation + the first path_coeffs on 201 points
(what every solver evaluates first; C compiled by tot.model.compiled below COMPILE_MAX
instructions, its compiler's CPU included; a second run finds it cached), each case in a fresh process.

    python benchmarks/model_scaling.py            # the table of docs/limits.md
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
import numpy as np
spec = json.loads(sys.stdin.read())
from tot.spec import parse_spec
from tot.problem import Problem
def cpu():  # this process and its children (the C compiler of tot.model.compiled)
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime
w0, c0 = time.perf_counter(), cpu()
p = Problem.from_spec(parse_spec(spec))
n_ins = p.model.path_coeffs.n_instructions()
w1, c1 = time.perf_counter(), cpu()
co = p.coeffs(np.linspace(0, 1, 201))
assert np.all(np.isfinite(co.G)) and np.all(np.isfinite(co.m_s))
w2, c2 = time.perf_counter(), cpu()
print(json.dumps({"n": p.model.n, "m": p.model.m, "instructions": n_ins, "build_wall": w1 - w0,
                  "build_cpu": c1 - c0, "coeffs_wall": w2 - w1, "coeffs_cpu": c2 - c1,
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def chain(nb: int, planar: bool = False, tendons: int | None = None) -> dict:
    per = 1 if planar else 2
    m = nb if tendons is None else tendons
    return {"name": f"chain{nb}", "gravity": [0, 0, -9.81],
            "bodies": [{"type": "chain", "name": "c", "base": [0, 0, 0], "planar": planar,
                        "bars": [{"name": f"b{i}", "length": 0.5 + 0.01 * i, "mass": 1.0 + 0.1 * i}
                                 for i in range(nb)]}],
            "anchors": [{"name": f"A{k}", "position": [math.cos(k), math.sin(k), 0.3 if not planar else 0.0]}
                        for k in range(max(1, min(m, 1000)))],
            "tendon_defaults": {"f_y": 100},
            "tendons": [{"name": f"t{k}", "nodes": [f"A{k % 1000}", f"c.b{k % nb}.tip"]} for k in range(m)],
            "path": {"type": "waypoints", "q": [[0.1] * (per * nb), [0.3] * (per * nb)]}}


def tensegrity(bars: int = 6, cables: int = 24) -> dict:
    """Free 3-D bars (5 DOF each) whose 2 x bars ends are joined by cables (each end to the ends of
    the next bars, round the ring), as a 6-bar (expanded octahedron) tensegrity's 24 cables."""
    ends = [f"fb{i}.{e}" for i in range(bars) for e in ("tail", "tip")]
    pairs = []
    for step in range(1, len(ends)):
        for i in range(len(ends)):
            j = (i + step) % len(ends)
            if ends[i].split(".")[0] != ends[j].split(".")[0] and (j, i) not in pairs and (i, j) not in pairs:
                pairs.append((i, j))
    pairs = pairs[:cables]
    q0 = []
    for i in range(bars):
        a = 2 * math.pi * i / bars
        q0 += [0.5 * math.cos(a), 0.5 * math.sin(a), 0.1 * i, a, 0.3]
    q1 = [x + 0.05 for x in q0]
    return {"name": f"tensegrity{bars}", "gravity": [0, 0, -9.81],
            "bodies": [{"type": "free_bar", "name": f"fb{i}", "planar": False, "length": 1.0, "mass": 0.5}
                       for i in range(bars)],
            "tendon_defaults": {"f_y": 100},
            "tendons": [{"name": f"c{k}", "nodes": [ends[i], ends[j]]} for k, (i, j) in enumerate(pairs)],
            "path": {"type": "waypoints", "q": [q0, q1]}}


CASES = ([(f"chain, {nb} bars (3-D), {nb} tendons", chain(nb)) for nb in (5, 10, 20, 50, 100)]
         + [(f"chain, 2 bars (planar), {m} tendons", chain(2, planar=True, tendons=m)) for m in (20, 200, 2000)]
         + [("tensegrity, 6 free bars (3-D), 24 cables", tensegrity(6, 24))])


def main() -> None:
    print("| case | n | m | path_coeffs instructions | build wall / CPU [s] | first coeffs (201 s) wall / CPU [s] | peak memory [MB] |")
    print("|---|---|---|---|---|---|---|")
    for name, spec in CASES:
        p = subprocess.run([sys.executable, "-c", CHILD], input=json.dumps(spec), capture_output=True, text=True,
                           timeout=3600)
        if p.returncode:
            print(f"| {name} | failed: {p.stderr.strip().splitlines()[-1][:120]} |||||")
            continue
        r = json.loads(p.stdout.splitlines()[-1])
        print(f"| {name} | {r['n']} | {r['m']} | {r['instructions']:,} | {r['build_wall']:.2f} / {r['build_cpu']:.2f} "
              f"| {r['coeffs_wall']:.2f} / {r['coeffs_cpu']:.2f} | {r['peak_mb']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
