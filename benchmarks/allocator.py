"""Benchmark: real-time MinMaxAllocator versus a plain scipy.optimize.linprog call per case.

Run standalone from the repository root:  python benchmarks/allocator.py
Prints a table and writes benchmarks/allocator_results.md. Asserts nothing about speed.

Cases (seeded): Plant 1 (n = 4, m = 6, G(q) from problems/plant1.yaml) and a Plant 2 sized
random problem (n = 21, m = 40), each as
  * control loop: G and tau vary smoothly from call to call (the real-time use), and
  * independent: unrelated (G, tau) on every call (the worst case for warm starting).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linprog

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tot.allocation import MinMaxAllocator  # noqa: E402
from tot.model.build import build_model  # noqa: E402
from tot.spec import load_spec  # noqa: E402


def linprog_minmax(G, tau, t_min, t_max):
    """The plain LP: min s s.t. G t = tau, |D (t - t_d)| <= s (HiGHS via scipy)."""
    n, m = G.shape
    d = 2 / (t_max - t_min)
    td = (t_min + t_max) / 2
    one = np.ones((m, 1))
    I = np.diag(d)
    res = linprog(np.r_[np.zeros(m), 1.0], A_ub=np.block([[I, -one], [-I, -one]]),
                  b_ub=np.r_[d * td, -d * td], A_eq=np.c_[G, np.zeros((n, 1))], b_eq=tau,
                  bounds=[(None, None)] * m + [(0, None)], method="highs")
    return res.fun if res.status == 0 else np.inf


def plant1_cases(N, smooth, rng):
    model = build_model(load_spec(ROOT / "problems/plant1.yaml"))
    q0 = np.array(model.spec.q0)
    if smooth:
        s = np.linspace(0, 1, N)
        qs = q0 + np.outer(s, [0.3, -0.2, 0.25, 0.2])
        taus = np.c_[2.5 * np.sin(3 * s), 1.2 * np.cos(2 * s), -2 * s, np.sin(5 * s)]
    else:
        qs = q0 + rng.uniform(-0.3, 0.3, (N, 4))
        taus = rng.normal(size=(N, 4)) * 2.5
    Gs = [model.eval("G", q) for q in qs]
    return Gs, list(taus), model.t_min, model.t_max


def plant2_cases(N, smooth, rng, n=21, m=40):
    t_min = np.full(m, 5.0)
    t_max = np.full(m, 95.0)
    if smooth:
        G0, G1 = rng.normal(size=(n, m)), rng.normal(size=(n, m))
        tau0, tau1 = rng.normal(size=n) * 4, rng.normal(size=n) * 4
        s = np.linspace(0, 1, N)
        Gs = [G0 + 0.2 * np.sin(3 * x) * G1 for x in s]
        taus = [tau0 * np.cos(2 * x) + tau1 * x for x in s]
    else:
        Gs = [rng.normal(size=(n, m)) for _ in range(N)]
        taus = [rng.normal(size=n) * 4 for _ in range(N)]
    return Gs, taus, t_min, t_max


def bench(Gs, taus, t_min, t_max, n_lp):
    alloc = MinMaxAllocator(t_min, t_max)
    alloc(Gs[0], taus[0])                               # load the compiled kernels once
    alloc = MinMaxAllocator(t_min, t_max)
    t0 = time.perf_counter()
    out = [alloc(G, t) for G, t in zip(Gs, taus)]
    t_alloc = (time.perf_counter() - t0) / len(Gs)
    t0 = time.perf_counter()
    ref = [linprog_minmax(G, t, t_min, t_max) for G, t in zip(Gs[:n_lp], taus[:n_lp])]
    t_lp = (time.perf_counter() - t0) / n_lp
    err = max((abs(o.S - r) if np.isfinite(r) else (0.0 if not np.isfinite(o.S) else np.inf))
              for o, r in zip(out, ref))
    n_sat = sum(not o.feasible for o in out)
    return t_alloc, t_lp, err, n_sat, dict(alloc.stats)


def main():
    rng = np.random.default_rng(2003)
    N, n_lp = 2000, 400
    rows = []
    for plant, make in (("Plant 1 (n=4, m=6)", plant1_cases), ("Plant 2 size (n=21, m=40)", plant2_cases)):
        for smooth in (True, False):
            Gs, taus, lo, hi = make(N, smooth, rng)
            t_a, t_l, err, n_sat, st = bench(Gs, taus, lo, hi, n_lp)
            rows.append((plant, "control loop" if smooth else "independent", t_a * 1e6, t_l * 1e6,
                         t_l / t_a, err, n_sat, N, st))
    head = ("| problem | sequence | allocator [us/call] | linprog [us/call] | speed-up | "
            "max abs S diff | inadmissible cases | paths used (1d / reuse / fast / svd / highs) | "
            "HiGHS fallbacks | pivots/call |")
    lines = [head, "|" + "---|" * 10]
    for p, seq, ta, tl, ratio, err, ns, n, st in rows:
        lines.append(f"| {p} | {seq} | {ta:.1f} | {tl:.1f} | {ratio:.1f}x | {err:.1e} | {ns}/{n} | "
                     f"{st['1d']} / {st['reuse']} / {st['fast']} / {st['svd']} / {st['highs']} | "
                     f"{st['fallback']} | {st['pivots'] / n:.1f} |")
    import platform

    import highspy  # noqa: F401
    import scipy

    text = "\n".join([
        "# MinMaxAllocator benchmark", "",
        f"python benchmarks/allocator.py; {N} calls per row (linprog timed on the first {n_lp}); "
        f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"{platform.machine()}.", "",
        "control loop: G and tau vary smoothly between calls, the previous optimal basis is reused;",
        "independent: unrelated cases every call, the compiled dual simplex starts from a cold basis.",
        "paths: reuse = previous basis optimal without pivots, fast = dual simplex with pivots,",
        "svd = G ill-conditioned (rank by SVD), highs = HiGHS (only as fallback).", "",
        *lines, ""])
    print(text)
    (ROOT / "benchmarks" / "allocator_results.md").write_text(text)


if __name__ == "__main__":
    main()
